//! arbornav-llm (in progress: see issue 3)
mod error;
mod model;
pub use error::LlmError;
pub use model::{BackendInfo, ChatModel, ChatRequest, ChatResponse, JsonSchema, Message, Role, Usage, UsageSource};
