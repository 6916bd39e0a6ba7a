//! The crate's error type.
//!
//! No variant ever carries an API key: HTTP errors keep only the status and a short excerpt of the body
//! (with anything that looks like a bearer token redacted), and configuration errors name the variable,
//! never its value.

use crate::model::Usage;
use std::path::PathBuf;
use std::time::Duration;

/// Everything that can go wrong talking to a model. Never contains an API key.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LlmError {
    /// The answer was not valid JSON, or broke the schema, even after the repair turn (or the repair turn
    /// itself failed). `raw` keeps what the model actually said; `usage` is what the server billed for
    /// every turn of the call, so that a rejected answer is paid for in the ledger like an accepted one.
    #[error(
        "the model's answer is invalid ({reason}) after {attempts} attempt(s); it said: {raw:.200}"
    )]
    InvalidAnswer {
        reason: String,
        raw: String,
        attempts: u32,
        usage: Usage,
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
    /// `usage` is what the server billed, when the body still reports it (or an earlier turn of the call
    /// was billed).
    #[error("malformed server response: {reason}; body starts: {body_excerpt}")]
    MalformedResponse {
        reason: String,
        body_excerpt: String,
        usage: Option<Usage>,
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

    /// The tokens a server billed for a call that still failed: every turn of an invalid answer, and a
    /// malformed body that reports usage. `None` when nothing is known to have been billed.
    pub fn billed_usage(&self) -> Option<&Usage> {
        match self {
            LlmError::InvalidAnswer { usage, .. } => Some(usage),
            LlmError::MalformedResponse { usage, .. } => usage.as_ref(),
            _ => None,
        }
    }
}

/// Keys shorter than this are redacted only where they stand as a whole token: a short key would
/// otherwise match inside ordinary words of an answer and corrupt it.
#[cfg_attr(not(feature = "http"), allow(dead_code))]
const MIN_SUBSTRING_KEY_CHARS: usize = 8;

/// The placeholder that replaces a secret.
pub(crate) const REDACTED: &str = "[redacted]";

/// Removes one configured secret (the API key) from every text that enters the crate from a server:
/// answers, model ids, error bodies, transport messages. Applied where a response is parsed, before
/// anything else sees it, so that records, ledgers, logs and error messages downstream never hold it.
#[derive(Clone, Default)]
#[cfg_attr(not(feature = "http"), allow(dead_code))]
pub(crate) struct Redactor {
    key: Option<String>,
}

impl std::fmt::Debug for Redactor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Redactor([redacted])")
    }
}

#[cfg_attr(not(feature = "http"), allow(dead_code))]
impl Redactor {
    /// A redactor for `key`; an empty or all-blank key redacts nothing.
    pub(crate) fn new(key: Option<&str>) -> Self {
        Self {
            key: key.filter(|k| !k.trim().is_empty()).map(str::to_owned),
        }
    }

    /// Whether `text` holds the key (as [`Redactor::text`] would find it).
    pub(crate) fn finds(&self, text: &str) -> bool {
        self.text(text) != text
    }

    /// `text` with every occurrence of the key replaced by `[redacted]`.
    pub(crate) fn text(&self, text: &str) -> String {
        let Some(key) = &self.key else {
            return text.to_owned();
        };
        if key.chars().count() >= MIN_SUBSTRING_KEY_CHARS {
            return text.replace(key.as_str(), REDACTED);
        }
        // A short key: only where it is a whole token (not inside a longer word).
        fn is_token_char(c: char) -> bool {
            c.is_alphanumeric() || c == '-' || c == '_' || c == '.'
        }
        let mut out = String::with_capacity(text.len());
        let mut last = 0;
        for (at, _) in text.match_indices(key.as_str()) {
            if at < last {
                continue;
            }
            let end = at + key.len();
            let before = text.get(..at).and_then(|s| s.chars().next_back());
            let after = text.get(end..).and_then(|s| s.chars().next());
            if before.is_some_and(is_token_char) || after.is_some_and(is_token_char) {
                continue;
            }
            out.push_str(text.get(last..at).unwrap_or(""));
            out.push_str(REDACTED);
            last = end;
        }
        out.push_str(text.get(last..).unwrap_or(""));
        out
    }

    /// Replaces the key in every string (and object key) of `value`; returns whether anything changed.
    pub(crate) fn value(&self, value: &mut serde_json::Value) -> bool {
        use serde_json::Value;
        if self.key.is_none() {
            return false;
        }
        // Iterative, so that no nesting depth can overflow the stack.
        let mut changed = false;
        let mut stack = vec![value];
        while let Some(v) = stack.pop() {
            match v {
                Value::String(s) => {
                    let clean = self.text(s);
                    if clean != *s {
                        *s = clean;
                        changed = true;
                    }
                }
                Value::Array(items) => stack.extend(items.iter_mut()),
                Value::Object(map) => {
                    if map.keys().any(|k| self.finds(k)) {
                        let old = std::mem::take(map);
                        *map = old.into_iter().map(|(k, v)| (self.text(&k), v)).collect();
                        changed = true;
                    }
                    stack.extend(map.values_mut());
                }
                _ => {}
            }
        }
        changed
    }

    /// An answer's text without the key. When the key is hidden in the answer's JSON behind escapes
    /// (`\u0073k-…`), the text becomes the redacted JSON value, so that text and parsed JSON agree.
    pub(crate) fn answer(&self, text: &str) -> String {
        let clean = self.text(text);
        if self.key.is_none() {
            return clean;
        }
        if let Some(mut v) = crate::schema::extract_json(&clean)
            && self.value(&mut v)
        {
            return v.to_string();
        }
        clean
    }

    /// [`excerpt`] of a body with the key removed first (so that the cut cannot leave half a key).
    pub(crate) fn excerpt(&self, bytes: &[u8], max_chars: usize) -> String {
        let text = String::from_utf8_lossy(bytes);
        excerpt(self.text(&text).as_bytes(), max_chars)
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
    fn the_redactor_removes_the_configured_key_everywhere() {
        let r = Redactor::new(Some("local-secret-0123"));
        assert_eq!(
            r.text("key=local-secret-0123; xlocal-secret-0123y"),
            "key=[redacted]; x[redacted]y"
        );
        let mut v = serde_json::json!({"a": ["local-secret-0123"], "local-secret-0123": 1});
        assert!(r.value(&mut v));
        assert_eq!(v, serde_json::json!({"a": ["[redacted]"], "[redacted]": 1}));
        // Hidden behind a JSON escape: the text is rewritten from the redacted value.
        assert_eq!(
            r.answer(r#"{"note": "\u006cocal-secret-0123"}"#),
            r#"{"note":"[redacted]"}"#
        );
        // Cut inside the key: the excerpt never shows its start.
        let e = r.excerpt(b"0123456789 local-secret-0123", 14);
        assert!(!e.contains("local-"), "{e}");
        // A short key only as a whole token.
        let r = Redactor::new(Some("abc"));
        assert_eq!(
            r.text("abc, abcd, xabc, (abc)"),
            "[redacted], abcd, xabc, ([redacted])"
        );
        assert_eq!(Redactor::new(None).text("abc"), "abc");
        assert_eq!(Redactor::new(Some(" ")).text("a b"), "a b");
    }

    #[test]
    fn excerpt_truncates_and_survives_invalid_utf8() {
        let e = excerpt(&[0xff, 0xfe, b'a', b'\n', b'b'], 3);
        assert_eq!(e, "\u{fffd}\u{fffd}a…");
    }
}
