//! The crate's error type.
//!
//! No variant ever carries an API key: HTTP errors keep only the status and a short excerpt of the body
//! (with anything that looks like a bearer token redacted), and configuration errors name the variable,
//! never its value.

use std::path::PathBuf;
use std::time::Duration;

/// Everything that can go wrong talking to a model. Never contains an API key.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LlmError {
    /// The answer was not valid JSON, or broke the schema, even after the repair turn. `raw` keeps what the
    /// model actually said.
    #[error(
        "the model's answer is invalid ({reason}) after {attempts} attempt(s); it said: {raw:.200}"
    )]
    InvalidAnswer {
        reason: String,
        raw: String,
        attempts: u32,
    },
    /// Any other failure that has no specific variant.
    #[error("{0}")]
    Other(String),
    /// No complete response within the per-request timeout, on every attempt.
    #[error("no response within {timeout:?} after {attempts} attempt(s)")]
    Timeout { timeout: Duration, attempts: u32 },
    /// The server answered with an error status (after retries, where the status is retryable).
    #[error("HTTP {status} after {attempts} attempt(s): {body_excerpt}")]
    Http {
        status: u16,
        body_excerpt: String,
        attempts: u32,
    },
    /// HTTP 429 with error code `insufficient_quota`: retrying cannot help, the account has no credit.
    #[error("the account has no quota left (HTTP 429 insufficient_quota): {body_excerpt}")]
    InsufficientQuota { body_excerpt: String },
    /// Connection refused, reset, closed mid-body, DNS, TLS.
    #[error("transport error after {attempts} attempt(s): {message}")]
    Transport { message: String, attempts: u32 },
    /// The response body exceeded the configured size limit; reading stopped there.
    #[error("response body exceeds the limit of {limit_bytes} bytes")]
    BodyTooLarge { limit_bytes: usize },
    /// The HTTP body was not a chat-completion response (not JSON, not UTF-8, no choices, wrong types).
    #[error("malformed server response: {reason}; body starts: {body_excerpt}")]
    MalformedResponse {
        reason: String,
        body_excerpt: String,
    },
    /// A replay backend has no recorded answer for this request.
    #[error(
        "replay miss: no recorded answer for request hash {hash} (model {model}); record it first"
    )]
    ReplayMiss { hash: String, model: String },
    /// Invalid configuration (missing base URL or model, bad flag value). Names settings, never secrets.
    #[error("configuration error: {0}")]
    Config(String),
    /// The pricing table could not be read or is invalid.
    #[error("pricing table {}: {reason}", path.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "(embedded)".to_owned()))]
    Pricing {
        path: Option<PathBuf>,
        reason: String,
    },
    /// The ledger was asked to price a model the pricing table does not list.
    #[error("no price for model {model:?} in the pricing table")]
    UnknownPrice { model: String },
    /// A cassette file could not be read or written.
    #[error("cassette {path}: {reason}")]
    Cassette { path: PathBuf, reason: String },
    /// A cassette line is not a valid record.
    #[error("cassette {path} line {line}: {reason}")]
    CassetteLine {
        path: PathBuf,
        line: usize,
        reason: String,
    },
}

impl LlmError {
    /// Whether the caller should count this as a planning failure of the model (as opposed to an
    /// infrastructure failure): the model answered, but not with what was asked.
    pub fn is_invalid_answer(&self) -> bool {
        matches!(self, LlmError::InvalidAnswer { .. })
    }
}

/// A printable excerpt of an untrusted body: at most `max_chars` characters, lossily decoded, control
/// characters replaced, and bearer tokens / `sk-` keys redacted.
#[cfg_attr(not(feature = "http"), allow(dead_code))]
pub(crate) fn excerpt(bytes: &[u8], max_chars: usize) -> String {
    let text = String::from_utf8_lossy(bytes);
    let mut out: String = text
        .chars()
        .take(max_chars)
        .map(|c| if c.is_control() && c != ' ' { ' ' } else { c })
        .collect();
    if text.chars().nth(max_chars).is_some() {
        out.push('…');
    }
    redact_keys(&out)
}

/// Replaces anything shaped like an OpenAI key (`sk-…` starting a word) or a bearer token by `[redacted]`.
#[cfg_attr(not(feature = "http"), allow(dead_code))]
pub(crate) fn redact_keys(text: &str) -> String {
    fn is_token_char(c: char) -> bool {
        c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.'
    }
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    let mut prev_is_word = false;
    while let Some(c) = rest.chars().next() {
        let starts_key = !prev_is_word && rest.starts_with("sk-");
        if starts_key || rest.starts_with("Bearer ") {
            let skip = if starts_key { 0 } else { "Bearer ".len() };
            out.push_str(rest.get(..skip).unwrap_or(""));
            let after = rest.get(skip..).unwrap_or("");
            let token_len = after
                .find(|c: char| !is_token_char(c))
                .unwrap_or(after.len());
            out.push_str("[redacted]");
            rest = after.get(token_len..).unwrap_or("");
            prev_is_word = true;
            continue;
        }
        out.push(c);
        prev_is_word = c.is_alphanumeric();
        rest = rest.get(c.len_utf8()..).unwrap_or("");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn redacts_keys_and_bearer_tokens() {
        let s = redact_keys("bad key sk-test-abc_123 and Authorization: Bearer xyz.789 end");
        assert_eq!(
            s,
            "bad key [redacted] and Authorization: Bearer [redacted] end"
        );
        assert_eq!(redact_keys("no secrets"), "no secrets");
        assert_eq!(redact_keys("Bearer "), "Bearer [redacted]");
        assert_eq!(
            redact_keys("task-planning risk-free"),
            "task-planning risk-free"
        );
    }

    #[test]
    fn excerpt_truncates_and_survives_invalid_utf8() {
        let e = excerpt(&[0xff, 0xfe, b'a', b'\n', b'b'], 3);
        assert_eq!(e, "\u{fffd}\u{fffd}a…");
    }
}
