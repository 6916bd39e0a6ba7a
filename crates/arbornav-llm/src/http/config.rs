//! Configuration of the OpenAI-compatible backend: endpoint, credentials, structured-output mode, fault
//! policy and limits.

use crate::error::LlmError;
use std::fmt;
use std::time::Duration;

/// Environment variable holding the base URL (e.g. `http://127.0.0.1:8080/v1`).
pub const ENV_BASE_URL: &str = "OPENAI_BASE_URL";
/// Environment variable holding the API key.
pub const ENV_API_KEY: &str = "OPENAI_API_KEY";
/// Environment variable holding the model id.
pub const ENV_MODEL: &str = "ARBORNAV_MODEL";
/// Base URL used when none is given.
pub const DEFAULT_BASE_URL: &str = "https://api.openai.com/v1";

/// An API key. It has no `Display`, its `Debug` prints `[redacted]`, and it is only ever written into the
/// `Authorization` header (marked sensitive).
#[derive(Clone, PartialEq, Eq)]
pub struct ApiKey(String);

impl ApiKey {
    pub fn new(key: impl Into<String>) -> Self {
        Self(key.into())
    }

    pub(crate) fn expose(&self) -> &str {
        &self.0
    }
}

impl fmt::Debug for ApiKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("ApiKey([redacted])")
    }
}

/// How the answer's JSON Schema is conveyed to the server.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum StructuredMode {
    /// `response_format: {"type": "json_schema", "json_schema": {name, schema, strict}}` (OpenAI,
    /// llama.cpp's `llama-server`, vLLM).
    JsonSchema,
    /// `response_format: {"type": "json_object", "schema": {...}}` (llama-cpp-python's server, Ollama),
    /// plus the schema in the system prompt.
    JsonObject,
    /// No `response_format`: the schema goes into the system prompt and the first JSON value of the text is
    /// taken.
    Text,
}

impl StructuredMode {
    /// The next weaker mode, if any.
    pub fn fallback(self) -> Option<Self> {
        match self {
            StructuredMode::JsonSchema => Some(StructuredMode::JsonObject),
            StructuredMode::JsonObject => Some(StructuredMode::Text),
            StructuredMode::Text => None,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            StructuredMode::JsonSchema => "json_schema",
            StructuredMode::JsonObject => "json_object",
            StructuredMode::Text => "text",
        }
    }
}

impl std::str::FromStr for StructuredMode {
    type Err = LlmError;
    fn from_str(s: &str) -> Result<Self, LlmError> {
        match s {
            "json_schema" => Ok(StructuredMode::JsonSchema),
            "json_object" => Ok(StructuredMode::JsonObject),
            "text" => Ok(StructuredMode::Text),
            other => Err(LlmError::Config(format!(
                "unknown structured-output mode {other:?} (json_schema, json_object, text)"
            ))),
        }
    }
}

/// The structured-output policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StructuredPolicy {
    /// Start with `json_schema`; on the server's first refusal of a `response_format`, fall back one step
    /// (then again if refused), and remember the accepted mode for the endpoint.
    Auto,
    /// Always use this mode.
    Fixed(StructuredMode),
}

impl std::str::FromStr for StructuredPolicy {
    type Err = LlmError;
    /// `auto`, or a fixed mode: `json_schema`, `json_object` or `text`.
    fn from_str(s: &str) -> Result<Self, LlmError> {
        match s {
            "auto" => Ok(StructuredPolicy::Auto),
            mode => mode.parse().map(StructuredPolicy::Fixed).map_err(|_| {
                LlmError::Config(format!(
                    "unknown structured-output mode {mode:?} (auto, json_schema, json_object, text)"
                ))
            }),
        }
    }
}

/// Retries, backoff and timeouts.
#[derive(Clone, Debug, PartialEq)]
pub struct RetryPolicy {
    /// Retries after the first attempt (so at most `max_retries + 1` HTTP attempts per turn).
    pub max_retries: u32,
    /// First backoff ceiling; attempt n waits a uniform random time in [0, min(max, base × 2^(n-1))]
    /// ("full jitter").
    pub backoff_base: Duration,
    pub backoff_max: Duration,
    /// Longest `Retry-After` honoured; a longer one is cut to this.
    pub retry_after_cap: Duration,
    /// Limit for one HTTP attempt (connect, send, and read the whole body).
    pub request_timeout: Duration,
    /// Limit for establishing a connection.
    pub connect_timeout: Duration,
}

impl Default for RetryPolicy {
    fn default() -> Self {
        Self {
            max_retries: 4,
            backoff_base: Duration::from_millis(500),
            backoff_max: Duration::from_secs(30),
            retry_after_cap: Duration::from_secs(60),
            request_timeout: Duration::from_secs(120),
            connect_timeout: Duration::from_secs(10),
        }
    }
}

/// Limits shared by every client of one endpoint (base URL) in the process.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EndpointLimits {
    /// Requests in flight at once.
    pub max_concurrency: usize,
    /// Requests per rolling minute.
    pub requests_per_minute: Option<u32>,
    /// Tokens (prompt estimate + `max_tokens`) per rolling minute.
    pub tokens_per_minute: Option<u32>,
}

impl Default for EndpointLimits {
    fn default() -> Self {
        Self {
            max_concurrency: 8,
            requests_per_minute: None,
            tokens_per_minute: None,
        }
    }
}

/// `url` without user name and password (for records, logs and `Debug`).
pub(crate) fn strip_credentials(url: &str) -> String {
    match reqwest::Url::parse(url) {
        Ok(mut parsed) => {
            let _user_cleared = parsed.set_username("");
            let _password_cleared = parsed.set_password(None);
            parsed.as_str().trim_end_matches('/').to_owned()
        }
        // Not a URL: print nothing of it that could be a credential.
        Err(_) => "(invalid URL)".to_owned(),
    }
}

/// Configuration of an [`OpenAiModel`](crate::OpenAiModel).
#[derive(Clone)]
pub struct OpenAiConfig {
    /// Base URL up to and including the API version, e.g. `https://api.openai.com/v1`; requests go to
    /// `{base_url}/chat/completions`.
    pub base_url: String,
    pub model: String,
    pub api_key: Option<ApiKey>,
    pub structured: StructuredPolicy,
    /// Send `strict: true` with `json_schema` (OpenAI then requires every property to be required and
    /// `additionalProperties: false`).
    pub strict_schema: bool,
    pub retry: RetryPolicy,
    pub limits: EndpointLimits,
    /// Largest response body read; larger ones fail with [`LlmError::BodyTooLarge`].
    pub max_body_bytes: usize,
    /// Give an invalid answer one repair turn carrying the validation error.
    pub repair_turn: bool,
    /// Seed of the backoff jitter (deterministic runs).
    pub jitter_seed: u64,
}

impl fmt::Debug for OpenAiConfig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("OpenAiConfig")
            .field("base_url", &strip_credentials(&self.base_url))
            .field("model", &self.model)
            .field("api_key", &self.api_key)
            .field("structured", &self.structured)
            .field("strict_schema", &self.strict_schema)
            .field("retry", &self.retry)
            .field("limits", &self.limits)
            .field("max_body_bytes", &self.max_body_bytes)
            .field("repair_turn", &self.repair_turn)
            .field("jitter_seed", &self.jitter_seed)
            .finish()
    }
}

impl OpenAiConfig {
    /// A configuration with defaults for everything but the endpoint and model.
    pub fn new(base_url: impl Into<String>, model: impl Into<String>) -> Self {
        Self {
            base_url: base_url.into(),
            model: model.into(),
            api_key: None,
            structured: StructuredPolicy::Auto,
            strict_schema: true,
            retry: RetryPolicy::default(),
            limits: EndpointLimits::default(),
            max_body_bytes: 8 * 1024 * 1024,
            repair_turn: true,
            jitter_seed: 0,
        }
    }

    /// Reads `OPENAI_BASE_URL` (default `https://api.openai.com/v1`), `OPENAI_API_KEY` (optional: local
    /// servers need none) and `ARBORNAV_MODEL`; explicit values (from flags) win over the environment.
    pub fn from_env_with(
        base_url: Option<String>,
        model: Option<String>,
        api_key: Option<ApiKey>,
    ) -> Result<Self, LlmError> {
        let env = |name: &str| std::env::var(name).ok().filter(|v| !v.trim().is_empty());
        let base_url = base_url
            .or_else(|| env(ENV_BASE_URL))
            .unwrap_or_else(|| DEFAULT_BASE_URL.to_owned());
        let model = model.or_else(|| env(ENV_MODEL)).ok_or_else(|| {
            LlmError::Config(format!("no model: pass --model or set {ENV_MODEL}"))
        })?;
        let api_key = api_key.or_else(|| env(ENV_API_KEY).map(ApiKey::new));
        Ok(Self {
            api_key,
            ..Self::new(base_url, model)
        })
    }

    /// [`OpenAiConfig::from_env_with`] without flags.
    pub fn from_env() -> Result<Self, LlmError> {
        Self::from_env_with(None, None, None)
    }

    pub fn with_api_key(mut self, key: ApiKey) -> Self {
        self.api_key = Some(key);
        self
    }

    pub fn with_structured(mut self, policy: StructuredPolicy) -> Self {
        self.structured = policy;
        self
    }

    pub fn with_retry(mut self, retry: RetryPolicy) -> Self {
        self.retry = retry;
        self
    }

    pub fn with_limits(mut self, limits: EndpointLimits) -> Self {
        self.limits = limits;
        self
    }

    pub fn with_max_body_bytes(mut self, bytes: usize) -> Self {
        self.max_body_bytes = bytes;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_debug_is_redacted() {
        let c = OpenAiConfig::new("http://x/v1", "m").with_api_key(ApiKey::new("sk-secret-123"));
        let dbg = format!("{c:?}");
        assert!(!dbg.contains("sk-secret-123"), "{dbg}");
        assert!(dbg.contains("[redacted]"));
    }

    #[test]
    fn modes_parse_and_fall_back() {
        assert_eq!(
            "json_object".parse::<StructuredMode>().unwrap(),
            StructuredMode::JsonObject
        );
        assert!("xml".parse::<StructuredMode>().is_err());
        assert_eq!(
            StructuredMode::JsonSchema.fallback(),
            Some(StructuredMode::JsonObject)
        );
        assert_eq!(StructuredMode::Text.fallback(), None);
    }
}
