//! # arbornav-llm
//!
//! One async trait, [`ChatModel`], for every language model the planner talks to, and what a benchmark
//! needs around it:
//!
//! - an OpenAI-compatible HTTP backend ([`OpenAiModel`], feature `http`, on by default) for OpenAI, vLLM,
//!   llama.cpp and Ollama: structured output with fallbacks, timeouts, retries with backoff and jitter,
//!   `Retry-After`, concurrency and rate limits, one repair turn for invalid answers, size-limited bodies;
//! - token counting with tiktoken ([`count_tokens`], [`count_chat_tokens`]);
//! - a pricing table ([`Pricing`], default `assets/pricing.toml`) and a thread-safe [`CostLedger`];
//! - record and replay ([`Cassette`], [`RecordingModel`], [`ReplayModel`]) keyed by [`request_hash`],
//!   so that a costly recorded benchmark reruns offline, identically;
//! - answer validation against the JSON Schema subset our prompts use ([`validate_json`]).
//!
//! This crate knows nothing about robots. It never prints, logs, records or returns an API key.
//!
//! ```
//! use arbornav_llm::{ChatModel, ChatRequest, ChatResponse, CostLedger, Message, Pricing, ReplayModel, Usage};
//! use std::time::Duration;
//!
//! let request = ChatRequest::new(vec![Message::user("Say {\"ok\": true}")])
//!     .with_schema("ok", serde_json::json!({"type": "object", "required": ["ok"]}))
//!     .with_seed(1)
//!     .with_label("proposer");
//! let recorded = ChatResponse {
//!     text: "{\"ok\": true}".into(),
//!     json: Some(serde_json::json!({"ok": true})),
//!     usage: Usage { prompt_tokens: 1_000, completion_tokens: 100, ..Usage::default() },
//!     model: "gpt-4o-2024-05-13".into(),
//!     latency: Duration::from_millis(800),
//!     attempts: 1,
//! };
//! let model = ReplayModel::from_pairs([(request.clone(), recorded.clone())]).with_model("gpt-4o");
//! let answer = futures_lite_block_on(model.complete(&request)).unwrap();
//! assert_eq!(answer, recorded);
//!
//! let ledger = CostLedger::new(Pricing::embedded().unwrap());
//! let cost = ledger.record("proposer", &answer, "gpt-4o-2024-05-13").unwrap();
//! assert!((cost - (1_000.0 * 5.0 + 100.0 * 15.0) / 1e6).abs() < 1e-12);
//! # fn futures_lite_block_on<F: std::future::Future>(f: F) -> F::Output {
//! #     tokio::runtime::Builder::new_current_thread().build().unwrap().block_on(f)
//! # }
//! ```
//!
//! ## Features
//! - `manual` (default): [`ManualModel`], a backend whose answers are written into files by a person or any
//!   program (tokio timers, no network).
//! - `http` (default): the OpenAI-compatible backend (reqwest, tokio). Without it the crate has no network
//!   code and still offers the trait, validation, tokens, pricing, the ledger and replay.
//! - `tokens` (default, implied by `manual` and `http`): local token counting with tiktoken. Without it
//!   (`default-features = false`) the crate is the message types, the trait, validation, pricing, the
//!   ledger and replay: what a crate that only reads recordings needs (`arbornav-trace`).

mod cassette;
mod error;
mod ledger;
mod model;
mod pricing;
mod schema;
#[cfg(feature = "tokens")]
mod tokens;

pub use cassette::{
    CASSETTE_VERSION, Cassette, CassetteEntry, OrderedReplayModel, RecordedError, RecordingModel,
    ReplayModel, canonical_request_json, request_hash,
};
pub use error::LlmError;
pub use ledger::{CostLedger, LedgerEntry, LedgerTotals};
pub use model::{
    BackendInfo, ChatModel, ChatRequest, ChatResponse, JsonSchema, MAX_SEED, Message, Role, Usage,
    UsageSource,
};
pub use pricing::{DEFAULT_PRICING_MODEL, DEFAULT_PRICING_TOML, ModelPrice, Pricing};
pub use schema::{extract_json, validate as validate_json};
#[cfg(feature = "tokens")]
pub use tokens::{count_chat_tokens, count_tokens, counted_usage, tokenizer_name};

#[cfg(feature = "manual")]
mod manual;
#[cfg(feature = "manual")]
pub use manual::{MANUAL_MODEL_ID, ManualModel, prompt_markdown};

#[cfg(feature = "http")]
mod http;
#[cfg(feature = "http")]
pub use http::{
    ApiKey, DEFAULT_BASE_URL, ENV_API_KEY, ENV_BASE_URL, ENV_MODEL, EndpointLimits, OpenAiConfig,
    OpenAiModel, RetryPolicy, StructuredMode, StructuredPolicy,
};
