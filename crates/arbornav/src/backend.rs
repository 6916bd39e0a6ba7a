//! Choosing the language-model backend from command-line flags.

use anyhow::{Context, Result, bail};
use arbornav_llm::{
    Cassette, ChatModel, EndpointLimits, ManualModel, OpenAiConfig, OpenAiModel, RecordingModel,
    ReplayModel, RetryPolicy, StructuredPolicy,
};
use arbornav_planner::OfflineModel;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

/// Which backend answers the planner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendKind {
    /// The embedded symbolic stand-in (no network, deterministic). The default.
    Offline,
    /// Any OpenAI-compatible chat-completions endpoint (OpenAI, vLLM, llama.cpp, Ollama).
    Openai,
    /// Answers from a cassette recorded earlier (`--cassette`); fails on a request it has no answer for.
    Replay,
    /// A person or any program plays the model: each request is written to `--manual-dir` as a prompt
    /// and the answer is read back from a file (docs/llm.md, "Playing the model").
    Manual,
}

/// The model flags shared by `bench` and `run`.
#[derive(Clone, Debug, clap::Args)]
pub struct ModelArgs {
    /// Language-model backend.
    #[arg(long, value_enum, default_value_t = BackendKind::Offline)]
    pub backend: BackendKind,
    /// Base URL of the OpenAI-compatible endpoint (default: $OPENAI_BASE_URL, else the OpenAI API). The key
    /// is read from $OPENAI_API_KEY only, never from a flag.
    #[arg(long)]
    pub base_url: Option<String>,
    /// Model id (default: $ARBORNAV_MODEL).
    #[arg(long)]
    pub model: Option<String>,
    /// Structured-output mode: auto (learned from the server's refusals), json_schema, json_object, text.
    #[arg(long, default_value = "auto")]
    pub structured: StructuredPolicy,
    /// Per-request timeout, seconds (`--backend manual`: how long to wait for each answer).
    #[arg(long, default_value_t = 120.0)]
    pub timeout_secs: f64,
    /// Retries after a failed attempt.
    #[arg(long, default_value_t = 4)]
    pub max_retries: u32,
    /// Requests in flight at once to the endpoint.
    #[arg(long, default_value_t = 8)]
    pub max_concurrency: usize,
    /// Requests per minute limit shared by all episodes.
    #[arg(long)]
    pub rpm: Option<u32>,
    /// Tokens per minute limit shared by all episodes.
    #[arg(long)]
    pub tpm: Option<u32>,
    /// Cassette to answer from (`--backend replay`).
    #[arg(long)]
    pub cassette: Option<PathBuf>,
    /// Append every call to this cassette (any backend), to rerun it later with `--backend replay`.
    #[arg(long)]
    pub record_cassette: Option<PathBuf>,
    /// Folder the manual backend writes requests to and reads answers from.
    #[arg(long, default_value = "manual")]
    pub manual_dir: PathBuf,
}

/// Builds the backend the flags describe.
pub fn build_model(args: &ModelArgs) -> Result<Arc<dyn ChatModel>> {
    let inner: Arc<dyn ChatModel> = match args.backend {
        BackendKind::Offline => Arc::new(OfflineModel::new()),
        BackendKind::Replay => {
            let Some(path) = &args.cassette else {
                bail!("--backend replay needs --cassette FILE")
            };
            Arc::new(
                ReplayModel::from_file(path)
                    .with_context(|| format!("cannot load cassette {}", path.display()))?,
            )
        }
        BackendKind::Manual => {
            if !(args.timeout_secs.is_finite() && args.timeout_secs > 0.0) {
                bail!("--timeout-secs must be a positive number of seconds");
            }
            let mut model = ManualModel::new(&args.manual_dir)
                .with_timeout(Duration::from_secs_f64(args.timeout_secs.min(1e9)));
            if let Some(id) = &args.model {
                model = model.with_model_id(format!("manual:{id}"));
            }
            eprintln!(
                "manual backend: answer each {}/NNNNN-ROLE.prompt.md with NNNNN-ROLE.answer.json (timeout {} s each)",
                args.manual_dir.display(),
                args.timeout_secs
            );
            Arc::new(model)
        }
        BackendKind::Openai => {
            if !(args.timeout_secs.is_finite() && args.timeout_secs > 0.0) {
                bail!("--timeout-secs must be a positive number of seconds");
            }
            let structured = args.structured;
            let config =
                OpenAiConfig::from_env_with(args.base_url.clone(), args.model.clone(), None)?
                    .with_structured(structured)
                    .with_retry(RetryPolicy {
                        max_retries: args.max_retries,
                        request_timeout: Duration::from_secs_f64(args.timeout_secs),
                        ..RetryPolicy::default()
                    })
                    .with_limits(EndpointLimits {
                        max_concurrency: args.max_concurrency.max(1),
                        requests_per_minute: args.rpm,
                        tokens_per_minute: args.tpm,
                    });
            Arc::new(OpenAiModel::new(config)?)
        }
    };
    Ok(match &args.record_cassette {
        None => inner,
        Some(path) => {
            let cassette = Cassette::append(path)
                .with_context(|| format!("cannot open cassette {}", path.display()))?;
            Arc::new(RecordingModel::new(inner, cassette))
        }
    })
}
