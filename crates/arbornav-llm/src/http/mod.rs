//! The OpenAI-compatible chat-completions backend (feature `http`).
//!
//! One call = up to two turns (the request, then one repair turn if the answer is not valid JSON for the
//! schema); each turn = up to `max_retries + 1` HTTP attempts. The key goes only into the `Authorization`
//! header, marked sensitive; error texts are redacted excerpts of bodies.

mod config;
mod endpoint;
mod retry;
mod wire;

pub use config::{
    ApiKey, DEFAULT_BASE_URL, ENV_API_KEY, ENV_BASE_URL, ENV_MODEL, EndpointLimits, OpenAiConfig,
    RetryPolicy, StructuredMode, StructuredPolicy,
};

use crate::error::{LlmError, Redactor, redact_keys};
use crate::model::{
    BackendInfo, ChatModel, ChatRequest, ChatResponse, Message, Usage, UsageSource,
};
use crate::schema::{extract_json, no_json_reason, validate};
use crate::tokens::{count_chat_tokens, count_tokens};
use endpoint::EndpointState;
use retry::{Backoff, is_retryable_status, parse_retry_after};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};

/// Characters of a body kept in an error message.
const EXCERPT_CHARS: usize = 300;

/// An OpenAI-compatible chat-completions client (OpenAI, vLLM, llama.cpp, Ollama). Cheap to clone; clones
/// and other clients of the same base URL share the endpoint's limits and learned structured-output mode.
#[derive(Clone)]
pub struct OpenAiModel {
    inner: Arc<Inner>,
}

impl std::fmt::Debug for OpenAiModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OpenAiModel")
            .field("endpoint", &self.inner.public_endpoint)
            .field("config", &self.inner.config)
            .field("mode", &self.current_mode())
            .finish()
    }
}

struct Inner {
    config: OpenAiConfig,
    url: String,
    /// `url` without credentials, for error messages.
    public_url: String,
    /// The base URL without credentials, for records.
    public_endpoint: String,
    client: reqwest::Client,
    endpoint: Arc<EndpointState>,
    backoff: Backoff,
    /// Removes the key from everything the server sends back (a server may echo it).
    redactor: Redactor,
}

/// What one HTTP exchange (with retries) produced.
struct Exchange {
    body: Vec<u8>,
    attempts: u32,
}

enum TurnError {
    /// The server refused our `response_format`.
    FormatRefused {
        status: u16,
        body: Vec<u8>,
        attempts: u32,
    },
    Fatal(LlmError),
}

/// One attempt's failure, classified.
enum AttemptError {
    Retryable {
        error: LlmError,
        retry_after: Option<Duration>,
    },
    Fatal(LlmError),
    FormatRefused {
        status: u16,
        body: Vec<u8>,
    },
}

impl OpenAiModel {
    /// Builds a client. Fails on an invalid base URL or limit.
    pub fn new(config: OpenAiConfig) -> Result<Self, LlmError> {
        let base = config.base_url.trim_end_matches('/').to_owned();
        let parsed = reqwest::Url::parse(&base)
            .map_err(|e| LlmError::Config(format!("invalid base URL: {e}")))?;
        if !matches!(parsed.scheme(), "http" | "https") {
            return Err(LlmError::Config(format!(
                "base URL scheme must be http or https, not {:?}",
                parsed.scheme()
            )));
        }
        if config.model.trim().is_empty() {
            return Err(LlmError::Config("empty model id".into()));
        }
        if config.limits.max_concurrency == 0 {
            return Err(LlmError::Config("max_concurrency must be ≥ 1".into()));
        }
        // Credentials in a URL are dropped from anything we record or print.
        let public_endpoint = config::strip_credentials(&base);
        install_crypto_provider();
        let client = reqwest::Client::builder()
            .connect_timeout(config.retry.connect_timeout)
            .timeout(config.retry.request_timeout)
            .build()
            .map_err(|e| {
                LlmError::Config(format!(
                    "cannot build the HTTP client: {}",
                    redact_keys(&e.to_string())
                ))
            })?;
        let endpoint = endpoint::endpoint_state(&public_endpoint, &config.limits);
        let backoff = Backoff::new(config.jitter_seed);
        let redactor = Redactor::new(config.api_key.as_ref().map(ApiKey::expose));
        Ok(Self {
            inner: Arc::new(Inner {
                url: format!("{base}/chat/completions"),
                public_url: format!("{public_endpoint}/chat/completions"),
                public_endpoint,
                client,
                endpoint,
                backoff,
                redactor,
                config,
            }),
        })
    }

    /// [`OpenAiModel::new`] from [`OpenAiConfig::from_env`].
    pub fn from_env() -> Result<Self, LlmError> {
        Self::new(OpenAiConfig::from_env()?)
    }

    pub fn config(&self) -> &OpenAiConfig {
        &self.inner.config
    }

    /// The structured-output mode the next schema request will use.
    pub fn current_mode(&self) -> StructuredMode {
        match self.inner.config.structured {
            StructuredPolicy::Fixed(mode) => mode,
            StructuredPolicy::Auto => self
                .inner
                .endpoint
                .learned_mode()
                .unwrap_or(StructuredMode::JsonSchema),
        }
    }
}

/// reqwest is built without a default crypto provider (so that no C toolchain is needed for aws-lc);
/// this installs ring's, once per process, unless the embedding program installed one already.
/// (rustls deprecates ring's provider for lacking post-quantum key exchange; an embedder who wants that
/// installs aws-lc-rs's provider before building a client.)
#[allow(deprecated)]
fn install_crypto_provider() {
    if rustls::crypto::CryptoProvider::get_default().is_none() {
        // Err means another thread installed one in between, which is just as good.
        let _already_installed = rustls::crypto::ring::default_provider().install_default();
    }
}

fn saturating_u32(n: u64) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

/// Removes `user:password@` after every `://` in a text (URLs inside error messages).
fn strip_userinfo(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(pos) = rest.find("://") {
        let (head, tail) = rest.split_at(pos + 3);
        out.push_str(head);
        let authority_end = tail
            .find(|c: char| c == '/' || c == '?' || c == '#' || c.is_whitespace() || c == ')')
            .unwrap_or(tail.len());
        let authority = tail.get(..authority_end).unwrap_or("");
        match authority.rfind('@') {
            Some(at) => {
                out.push_str(authority.get(at + 1..).unwrap_or(""));
            }
            None => out.push_str(authority),
        }
        rest = tail.get(authority_end..).unwrap_or("");
    }
    out.push_str(rest);
    out
}

/// The error chain of a transport failure, with the request URL replaced by its credential-free form
/// and anything key-shaped redacted (proxies may echo headers).
fn transport_message(e: &reqwest::Error, url: &str, public_url: &str) -> String {
    let mut msg = e.to_string();
    let mut source = std::error::Error::source(e);
    while let Some(s) = source {
        msg.push_str(": ");
        msg.push_str(&s.to_string());
        source = s.source();
    }
    if url != public_url {
        msg = msg.replace(url, public_url);
    }
    redact_keys(&strip_userinfo(&msg))
}

impl Inner {
    /// Sends one body with retries and returns the successful response body.
    async fn exchange(&self, body: &[u8], token_estimate: u64) -> Result<Exchange, TurnError> {
        let policy = &self.config.retry;
        let mut attempts = 0u32;
        loop {
            attempts += 1;
            let outcome = {
                let _permit = self.endpoint.acquire(token_estimate).await.map_err(|_| {
                    TurnError::Fatal(LlmError::Other("endpoint limiter closed".into()))
                })?;
                match tokio::time::timeout(policy.request_timeout, self.attempt(body)).await {
                    Ok(result) => result,
                    Err(_) => Err(AttemptError::Retryable {
                        error: LlmError::Timeout {
                            timeout: policy.request_timeout,
                            attempts,
                        },
                        retry_after: None,
                    }),
                }
            };
            let (error, retry_after) = match outcome {
                Ok(body) => return Ok(Exchange { body, attempts }),
                Err(AttemptError::Fatal(e)) => {
                    return Err(TurnError::Fatal(with_attempts(e, attempts)));
                }
                Err(AttemptError::FormatRefused { status, body }) => {
                    return Err(TurnError::FormatRefused {
                        status,
                        body,
                        attempts,
                    });
                }
                Err(AttemptError::Retryable { error, retry_after }) => (error, retry_after),
            };
            if attempts > policy.max_retries {
                return Err(TurnError::Fatal(with_attempts(error, attempts)));
            }
            let wait = match retry_after {
                Some(d) => d.min(policy.retry_after_cap),
                None => self.backoff.delay(policy, attempts),
            };
            tracing::warn!(attempt = attempts, wait_ms = wait.as_millis() as u64, error = %error, "retrying");
            tokio::time::sleep(wait).await;
        }
    }

    /// One HTTP attempt: send, check the status, read the body within the size limit.
    async fn attempt(&self, body: &[u8]) -> Result<Vec<u8>, AttemptError> {
        let mut request = self
            .client
            .post(&self.url)
            .header(reqwest::header::CONTENT_TYPE, "application/json")
            .header(reqwest::header::ACCEPT, "application/json")
            .body(body.to_vec());
        if let Some(key) = &self.config.api_key {
            let mut value =
                reqwest::header::HeaderValue::from_str(&format!("Bearer {}", key.expose()))
                    .map_err(|_| {
                        AttemptError::Fatal(LlmError::Config(
                            "the API key contains characters not allowed in a header".into(),
                        ))
                    })?;
            value.set_sensitive(true);
            request = request.header(reqwest::header::AUTHORIZATION, value);
        }
        let mut response = request
            .send()
            .await
            .map_err(|e| self.classify_transport(&e))?;
        let status = response.status().as_u16();
        let retry_after = response
            .headers()
            .get(reqwest::header::RETRY_AFTER)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| parse_retry_after(v, SystemTime::now()));
        let body = self.read_body(&mut response).await?;
        if (200..300).contains(&status) {
            return Ok(body);
        }
        let body_excerpt = self.redactor.excerpt(&body, EXCERPT_CHARS);
        if status == 429 && wire::error_code(&body).as_deref() == Some("insufficient_quota") {
            return Err(AttemptError::Fatal(LlmError::InsufficientQuota {
                body_excerpt,
            }));
        }
        if is_retryable_status(status) && !wire::is_response_format_refusal(status, &body) {
            return Err(AttemptError::Retryable {
                error: LlmError::Http {
                    status,
                    body_excerpt,
                    attempts: 0,
                },
                retry_after,
            });
        }
        if wire::is_response_format_refusal(status, &body) {
            return Err(AttemptError::FormatRefused { status, body });
        }
        Err(AttemptError::Fatal(LlmError::Http {
            status,
            body_excerpt,
            attempts: 0,
        }))
    }

    fn classify_transport(&self, e: &reqwest::Error) -> AttemptError {
        if e.is_timeout() {
            return AttemptError::Retryable {
                error: LlmError::Timeout {
                    timeout: self.config.retry.request_timeout,
                    attempts: 0,
                },
                retry_after: None,
            };
        }
        if e.is_builder() {
            return AttemptError::Fatal(LlmError::Config(self.redactor.text(&transport_message(
                e,
                &self.url,
                &self.public_url,
            ))));
        }
        AttemptError::Retryable {
            error: LlmError::Transport {
                message: self
                    .redactor
                    .text(&transport_message(e, &self.url, &self.public_url)),
                attempts: 0,
            },
            retry_after: None,
        }
    }

    /// Reads the body chunk by chunk and stops as soon as it exceeds the limit.
    async fn read_body(&self, response: &mut reqwest::Response) -> Result<Vec<u8>, AttemptError> {
        let limit = self.config.max_body_bytes;
        if response.content_length().is_some_and(|n| n > limit as u64) {
            return Err(AttemptError::Fatal(LlmError::BodyTooLarge {
                limit_bytes: limit,
            }));
        }
        let mut body = Vec::new();
        while let Some(chunk) = response
            .chunk()
            .await
            .map_err(|e| self.classify_transport(&e))?
        {
            if body.len() + chunk.len() > limit {
                return Err(AttemptError::Fatal(LlmError::BodyTooLarge {
                    limit_bytes: limit,
                }));
            }
            body.extend_from_slice(&chunk);
        }
        Ok(body)
    }
}

/// Puts the final attempt count into errors that carry one.
fn with_attempts(e: LlmError, n: u32) -> LlmError {
    match e {
        LlmError::Timeout { timeout, .. } => LlmError::Timeout {
            timeout,
            attempts: n,
        },
        LlmError::Http {
            status,
            body_excerpt,
            ..
        } => LlmError::Http {
            status,
            body_excerpt,
            attempts: n,
        },
        LlmError::Transport { message, .. } => LlmError::Transport {
            message,
            attempts: n,
        },
        other => other,
    }
}

/// The parsed answer of one turn.
struct Turn {
    text: String,
    model: Option<String>,
    usage: Option<Usage>,
}

/// Parses one 2xx body. Every text taken from it passes through `redactor` here, where the answer
/// enters the crate: nothing downstream (parsed JSON, records, errors, logs) can hold an echoed key.
fn parse_turn(body: &[u8], redactor: &Redactor) -> Result<Turn, LlmError> {
    let malformed = |reason: String| LlmError::MalformedResponse {
        reason: redactor.text(&reason),
        body_excerpt: redactor.excerpt(body, EXCERPT_CHARS),
        usage: billed_usage_of(body),
    };
    // serde_json checks UTF-8 and stops at nesting depth 128.
    let wire: wire::WireResponse =
        serde_json::from_slice(body).map_err(|e| malformed(e.to_string()))?;
    let choice = wire
        .choices
        .into_iter()
        .next()
        .ok_or_else(|| malformed("no choices".into()))?;
    let text = match (choice.message.content, choice.message.refusal) {
        (Some(c), _) => redactor.answer(&c),
        (None, Some(refusal)) => format!("(refusal) {}", redactor.text(&refusal)),
        (None, None) => String::new(),
    };
    if choice.finish_reason.as_deref() == Some("length") {
        tracing::debug!("the answer was cut at max_tokens");
    }
    let usage = wire.usage.and_then(reported_usage);
    Ok(Turn {
        text,
        model: wire.model.map(|m| redactor.text(&m)),
        usage,
    })
}

fn reported_usage(u: wire::WireUsage) -> Option<Usage> {
    Some(Usage {
        prompt_tokens: saturating_u32(u.prompt_tokens?),
        completion_tokens: saturating_u32(u.completion_tokens?),
        cached_prompt_tokens: saturating_u32(
            u.prompt_tokens_details
                .and_then(|d| d.cached_tokens)
                .unwrap_or(0),
        ),
        source: UsageSource::Reported,
    })
}

/// The usage a 2xx body reports even though it is not a chat completion (a server that bills an answer
/// it then fails to deliver): read leniently from a top-level `usage` object.
fn billed_usage_of(body: &[u8]) -> Option<Usage> {
    #[derive(serde::Deserialize)]
    struct UsageOnly {
        usage: Option<wire::WireUsage>,
    }
    serde_json::from_slice::<UsageOnly>(body)
        .ok()?
        .usage
        .and_then(reported_usage)
}

/// Text → JSON value valid for the schema, or the reason why not.
fn check_answer(text: &str, schema: &serde_json::Value) -> Result<serde_json::Value, String> {
    let value = extract_json(text).ok_or_else(|| no_json_reason(text))?;
    validate(schema, &value).map(|()| value)
}

fn add_usage(total: &mut Usage, turn: &Usage) {
    total.prompt_tokens = total.prompt_tokens.saturating_add(turn.prompt_tokens);
    total.cached_prompt_tokens = total
        .cached_prompt_tokens
        .saturating_add(turn.cached_prompt_tokens);
    total.completion_tokens = total
        .completion_tokens
        .saturating_add(turn.completion_tokens);
    if turn.source == UsageSource::Counted {
        total.source = UsageSource::Counted;
    }
}

#[async_trait::async_trait]
impl ChatModel for OpenAiModel {
    async fn complete(&self, request: &ChatRequest) -> Result<ChatResponse, LlmError> {
        let inner = &self.inner;
        let cfg = &inner.config;
        let start = Instant::now();
        let mut messages: Vec<Message> = request.messages.clone();
        let mut attempts = 0u32;
        let mut usage = Usage::default();
        // The rejected first answer while its repair turn is in flight: if that turn fails, the call
        // is still an invalid answer, and its billed tokens stay with it.
        let mut rejected: Option<(String, String)> = None;
        let mut mode = self.current_mode();
        loop {
            let body = wire::request_body(&cfg.model, &messages, request, mode, cfg.strict_schema);
            let bytes = serde_json::to_vec(&body)
                .map_err(|e| LlmError::Other(format!("cannot encode the request: {e}")))?;
            let prompt_estimate = count_chat_tokens(&cfg.model, &messages);
            let token_estimate =
                u64::from(prompt_estimate) + u64::from(request.max_tokens.unwrap_or(0));
            let exchange = match inner.exchange(&bytes, token_estimate).await {
                Ok(x) => x,
                Err(TurnError::FormatRefused {
                    status,
                    body,
                    attempts: n,
                }) => {
                    attempts += n;
                    let next = match (cfg.structured, mode.fallback(), request.schema.is_some()) {
                        (StructuredPolicy::Auto, Some(next), true) => next,
                        _ => {
                            let e = LlmError::Http {
                                status,
                                body_excerpt: inner.redactor.excerpt(&body, EXCERPT_CHARS),
                                attempts,
                            };
                            return Err(after_billed_turns(e, &usage, rejected, attempts));
                        }
                    };
                    tracing::info!(from = mode.as_str(), to = next.as_str(), endpoint = %inner.public_endpoint, "server refused the response_format; falling back");
                    inner.endpoint.learn_mode(next);
                    mode = next;
                    continue;
                }
                Err(TurnError::Fatal(e)) => {
                    let n = attempt_count(&e);
                    attempts += n;
                    let e = with_attempts(e, attempts);
                    return Err(after_billed_turns(e, &usage, rejected, attempts));
                }
            };
            attempts += exchange.attempts;
            let turn = match parse_turn(&exchange.body, &inner.redactor) {
                Ok(turn) => turn,
                Err(e) => return Err(after_billed_turns(e, &usage, rejected, attempts)),
            };
            let turn_usage = turn.usage.unwrap_or_else(|| Usage {
                prompt_tokens: prompt_estimate,
                cached_prompt_tokens: 0,
                completion_tokens: count_tokens(&cfg.model, &turn.text),
                source: UsageSource::Counted,
            });
            add_usage(&mut usage, &turn_usage);
            let model = turn.model.unwrap_or_else(|| cfg.model.clone());
            let json = match &request.schema {
                None => None,
                Some(schema) => match check_answer(&turn.text, &schema.schema) {
                    Ok(v) => Some(v),
                    Err(reason) if cfg.repair_turn && rejected.is_none() => {
                        tracing::debug!(%reason, "invalid answer; sending one repair turn");
                        rejected = Some((reason.clone(), turn.text.clone()));
                        messages.push(Message::assistant(turn.text.clone()));
                        messages.push(Message::user(format!(
                            "Your answer is invalid: {reason}. Reply again with only the corrected JSON value, \
                             satisfying the schema {:?}.",
                            schema.name
                        )));
                        continue;
                    }
                    Err(reason) => {
                        return Err(LlmError::InvalidAnswer {
                            reason,
                            raw: turn.text,
                            attempts,
                            usage,
                        });
                    }
                },
            };
            return Ok(ChatResponse {
                text: turn.text,
                json,
                usage,
                model,
                latency: start.elapsed(),
                attempts,
            });
        }
    }

    fn info(&self) -> BackendInfo {
        BackendInfo {
            backend: "openai".into(),
            model: self.inner.config.model.clone(),
            endpoint: Some(self.inner.public_endpoint.clone()),
        }
    }
}

/// A call's failure with what its earlier turns were billed. Without an earlier billed turn, `e` as it is.
/// When the repair turn of a rejected answer fails, the call is that invalid answer (the model did
/// answer), its reason saying why the repair is missing, and its usage every billed turn.
fn after_billed_turns(
    e: LlmError,
    billed: &Usage,
    rejected: Option<(String, String)>,
    attempts: u32,
) -> LlmError {
    let mut usage = *billed;
    if let Some(u) = e.billed_usage() {
        add_usage(&mut usage, u);
    }
    match rejected {
        Some((reason, raw)) => LlmError::InvalidAnswer {
            reason: format!("{reason}; the repair turn failed: {e}"),
            raw,
            attempts,
            usage,
        },
        None => e,
    }
}

/// The attempts an error of one turn already counts (0 for errors without a count).
fn attempt_count(e: &LlmError) -> u32 {
    match e {
        LlmError::Timeout { attempts, .. }
        | LlmError::Http { attempts, .. }
        | LlmError::Transport { attempts, .. } => *attempts,
        _ => 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_usage_and_tolerates_missing_fields() {
        let t = parse_turn(br#"{"model":"m1","choices":[{"message":{"content":"{}"}}],"usage":{"prompt_tokens":5,"completion_tokens":2,"prompt_tokens_details":{"cached_tokens":1}}}"#, &Redactor::default()).unwrap();
        assert_eq!(t.text, "{}");
        assert_eq!(t.model.as_deref(), Some("m1"));
        let u = t.usage.unwrap();
        assert_eq!(
            (u.prompt_tokens, u.completion_tokens, u.cached_prompt_tokens),
            (5, 2, 1)
        );
        let t = parse_turn(
            br#"{"choices":[{"message":{"content":null}}]}"#,
            &Redactor::default(),
        )
        .unwrap();
        assert!(t.usage.is_none() && t.text.is_empty());
        for bad in [
            &b"not json"[..],
            br#"{"choices":[]}"#,
            br#"{"choices":[{"message":{"content":5}}]}"#,
            &[0xff, 0xfe][..],
        ] {
            assert!(matches!(
                parse_turn(bad, &Redactor::default()),
                Err(LlmError::MalformedResponse { .. })
            ));
        }
        let deep = "[".repeat(100_000);
        assert!(matches!(
            parse_turn(deep.as_bytes(), &Redactor::default()),
            Err(LlmError::MalformedResponse { .. })
        ));
    }

    #[test]
    fn userinfo_is_stripped_from_messages() {
        assert_eq!(
            strip_userinfo(
                "error sending request for url (http://u:p@h:1/v1/chat) and https://x/y"
            ),
            "error sending request for url (http://h:1/v1/chat) and https://x/y"
        );
        assert_eq!(strip_userinfo("no url"), "no url");
    }

    #[test]
    fn rejects_bad_configuration_without_echoing_secrets() {
        let e = OpenAiModel::new(OpenAiConfig::new("ftp://x", "m")).unwrap_err();
        assert!(matches!(e, LlmError::Config(_)));
        let m = OpenAiModel::new(
            OpenAiConfig::new("http://user:sk-inurl@127.0.0.1:9/v1", "m")
                .with_api_key(ApiKey::new("sk-test-k")),
        )
        .unwrap();
        let info = format!("{:?} {:?}", m.info(), m);
        assert!(
            !info.contains("sk-inurl") && !info.contains("sk-test-k"),
            "{info}"
        );
    }
}
