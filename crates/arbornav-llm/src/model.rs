//! The `ChatModel` trait and its wire-independent request and response types.
//!
//! This interface is shared by every backend (OpenAI-compatible HTTP, replay, the planner's offline
//! backend). Changing it changes every caller: extend, do not break.

use serde::{Deserialize, Serialize};
use std::time::Duration;

/// Who speaks a message.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    System,
    User,
    Assistant,
}

/// One chat message.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Message {
    pub role: Role,
    pub content: String,
}

impl Message {
    pub fn system(content: impl Into<String>) -> Self {
        Self {
            role: Role::System,
            content: content.into(),
        }
    }
    pub fn user(content: impl Into<String>) -> Self {
        Self {
            role: Role::User,
            content: content.into(),
        }
    }
    pub fn assistant(content: impl Into<String>) -> Self {
        Self {
            role: Role::Assistant,
            content: content.into(),
        }
    }
}

/// A named JSON Schema the answer must satisfy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JsonSchema {
    /// Name sent to the server (`[a-zA-Z0-9_-]`, ≤ 64 chars), e.g. "proposer".
    pub name: String,
    pub schema: serde_json::Value,
}

/// The largest request seed: `i64::MAX`, what servers that validate `seed` as a signed 64-bit integer
/// accept.
pub const MAX_SEED: u64 = i64::MAX as u64;

/// A chat-completion request.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChatRequest {
    pub messages: Vec<Message>,
    /// If set, the answer must be JSON satisfying this schema.
    pub schema: Option<JsonSchema>,
    pub temperature: Option<f32>,
    /// Sampling seed. Servers validate it as a signed 64-bit integer (vLLM answers HTTP 400 above
    /// 2^63 − 1), so [`ChatRequest::with_seed`] keeps it in 0..=[`MAX_SEED`].
    pub seed: Option<u64>,
    pub max_tokens: Option<u32>,
    /// A label for accounting ("proposer", "advisor", ...). Not sent to the server and not part of the
    /// request's identity for replay.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// Which prompts the request was written with (the planner's `v1`, `v2`), so that a cassette entry
    /// or a recording says what its answer answered. Not sent, not part of the request's identity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prompt_version: Option<String>,
}

impl ChatRequest {
    pub fn new(messages: Vec<Message>) -> Self {
        Self {
            messages,
            schema: None,
            temperature: None,
            seed: None,
            max_tokens: None,
            label: None,
            prompt_version: None,
        }
    }
    pub fn with_schema(mut self, name: impl Into<String>, schema: serde_json::Value) -> Self {
        self.schema = Some(JsonSchema {
            name: name.into(),
            schema,
        });
        self
    }
    pub fn with_temperature(mut self, t: f32) -> Self {
        self.temperature = Some(t);
        self
    }
    /// Sets the seed, masked to its low 63 bits so that every server accepts it (see [`MAX_SEED`]).
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = Some(seed & MAX_SEED);
        self
    }
    pub fn with_max_tokens(mut self, n: u32) -> Self {
        self.max_tokens = Some(n);
        self
    }
    pub fn with_prompt_version(mut self, version: impl Into<String>) -> Self {
        self.prompt_version = Some(version.into());
        self
    }
    pub fn with_label(mut self, label: impl Into<String>) -> Self {
        self.label = Some(label.into());
        self
    }
}

/// Where token counts come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum UsageSource {
    /// The server reported them.
    #[default]
    Reported,
    /// The server reported none; they were counted locally with a tokenizer.
    Counted,
}

/// Token usage of one call.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Usage {
    pub prompt_tokens: u32,
    /// Of `prompt_tokens`, how many were served from the server's prompt cache.
    #[serde(default)]
    pub cached_prompt_tokens: u32,
    pub completion_tokens: u32,
    #[serde(default)]
    pub source: UsageSource,
}

/// A chat-completion response.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChatResponse {
    /// The assistant's text as received.
    pub text: String,
    /// The parsed JSON value when the request had a schema (validated against it).
    pub json: Option<serde_json::Value>,
    /// Usage summed over every attempt of this call (repair turns included).
    pub usage: Usage,
    /// The model id the server says answered.
    pub model: String,
    /// Wall time of the whole call, retries included.
    #[serde(with = "duration_ms")]
    pub latency: Duration,
    /// HTTP attempts made (1 when the first one succeeded).
    pub attempts: u32,
}

mod duration_ms {
    use serde::{Deserialize, Deserializer, Serializer};
    use std::time::Duration;
    pub fn serialize<S: Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_f64(d.as_secs_f64() * 1e3)
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Duration, D::Error> {
        let ms = f64::deserialize(d)?;
        Ok(Duration::from_secs_f64((ms.max(0.0) / 1e3).min(1e9)))
    }
}

/// What a backend is, for records and tables.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct BackendInfo {
    /// "openai", "replay", "offline", ...
    pub backend: String,
    /// The model id requests are made for.
    pub model: String,
    /// Base URL for HTTP backends (never with credentials).
    pub endpoint: Option<String>,
}

/// A language model. Implementations are shared by many tasks at once (`Arc<dyn ChatModel>`).
#[async_trait::async_trait]
pub trait ChatModel: Send + Sync {
    /// Answers one request.
    async fn complete(&self, request: &ChatRequest) -> Result<ChatResponse, crate::LlmError>;

    /// What this backend is.
    fn info(&self) -> BackendInfo;
}

/// A shared model is a model: wrappers such as the cassette recorder can take an `Arc<dyn ChatModel>`.
#[async_trait::async_trait]
impl<T: ChatModel + ?Sized> ChatModel for std::sync::Arc<T> {
    async fn complete(&self, request: &ChatRequest) -> Result<ChatResponse, crate::LlmError> {
        (**self).complete(request).await
    }

    fn info(&self) -> BackendInfo {
        (**self).info()
    }
}
