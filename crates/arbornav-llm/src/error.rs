//! The crate's error type.

/// Everything that can go wrong talking to a model. Never contains an API key.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LlmError {
    /// The answer was not valid JSON, or broke the schema, even after the repair turn. `raw` keeps what the
    /// model actually said.
    #[error("the model's answer is invalid ({reason}) after {attempts} attempt(s); it said: {raw:.200}")]
    InvalidAnswer { reason: String, raw: String, attempts: u32 },
    /// Any other failure (transport, HTTP status, replay miss, configuration).
    #[error("{0}")]
    Other(String),
}
