//! One episode: a scenario in the perfect-controller environment, a planner, an optional recording.

use anyhow::{Context, Result};
use arbornav_llm::{BackendInfo, ChatModel, CostLedger, Pricing};
use arbornav_planner::{Aggregator, EpisodeSummary, EventSink, Method, NullSink, Planner};
use arbornav_record::{McapRecorder, RecordingMeta};
use arbornav_sim::{PerfectEnv, Scenario};
use std::path::Path;
use std::sync::Arc;

/// Planner settings shared by every episode of a run.
#[derive(Clone, Debug)]
pub struct PlannerOptions {
    /// Plans proposed per expansion by the tree method.
    pub k: u32,
    pub gamma: f64,
    pub aggregator: Aggregator,
    pub temperature: f32,
    pub pricing: Pricing,
    /// The model id tokens are priced as.
    pub pricing_model: String,
}

impl PlannerOptions {
    /// The defaults of the benchmark, with the embedded pricing table.
    pub fn with_pricing(pricing: Pricing) -> Self {
        let pricing_model = pricing
            .paper_pricing_model()
            .unwrap_or(arbornav_llm::DEFAULT_PRICING_MODEL)
            .to_string();
        Self {
            k: 3,
            gamma: 0.9,
            aggregator: Aggregator::Sum,
            temperature: 0.7,
            pricing,
            pricing_model,
        }
    }

    /// The table caption: which model answered and how its tokens were priced.
    pub fn caption(&self, info: BackendInfo) -> String {
        format!(
            "Model: {} ({}); cost priced as {} per the pricing table; K = {}, γ = {}, {:?} backup. \
             SR = successes/runs (goal within 10 primitives); plan length over successful runs; \
             mean ± sample std.",
            info.model, info.backend, self.pricing_model, self.k, self.gamma, self.aggregator
        )
    }

    /// A planner for one method and episode seed.
    pub fn planner(&self, method: Method, seed: u64, model: Arc<dyn ChatModel>) -> Result<Planner> {
        Planner::builder()
            .method(method)
            .model(model)
            .ledger(CostLedger::new(self.pricing.clone()))
            .k(self.k)
            .gamma(self.gamma)
            .aggregator(self.aggregator)
            .temperature(self.temperature)
            .pricing_model(self.pricing_model.clone())
            .seed(seed)
            .build()
            .context("invalid planner settings")
    }
}

/// Runs one episode of `scenario` with `method` and `seed`, recording it to `mcap` when given. A stale
/// recording at that path (left by an interrupted run) is replaced.
pub async fn run_episode(
    scenario: &Scenario,
    method: Method,
    seed: u64,
    model: Arc<dyn ChatModel>,
    opts: &PlannerOptions,
    mcap: Option<&Path>,
) -> Result<EpisodeSummary> {
    let planner = opts.planner(method, seed, model.clone())?;
    let mut env = PerfectEnv::new(scenario, seed);
    match mcap {
        None => Ok(planner.run_episode(&mut env, &mut NullSink).await?),
        Some(path) => {
            if path.exists() {
                std::fs::remove_file(path)
                    .with_context(|| format!("cannot replace {}", path.display()))?;
            }
            let mut recorder =
                McapRecorder::create(path, &recording_meta(scenario, &planner, &model.info()))?;
            let result = planner
                .run_episode(&mut env, &mut recorder as &mut dyn EventSink)
                .await;
            let stats = recorder.finish();
            let summary = result?;
            stats.with_context(|| format!("recording {} failed", path.display()))?;
            Ok(summary)
        }
    }
}

/// The metadata of a recording of an episode of `scenario` run by `planner`.
pub fn recording_meta(scenario: &Scenario, planner: &Planner, info: &BackendInfo) -> RecordingMeta {
    let config = planner.config();
    // Built-in scenarios have an origin like `builtin:S1`, which is no file name.
    let file_name = Path::new(&scenario.origin)
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .filter(|f| f.ends_with(".toml"))
        .unwrap_or_else(|| format!("{}.toml", scenario.name));
    let meta = RecordingMeta::new(scenario.name.clone(), config.method, config.seed, info)
        .with_scenario_file(file_name, scenario.source_text())
        .with_version("arbornav", env!("CARGO_PKG_VERSION"));
    match serde_json::to_string(config) {
        Ok(json) => meta.with_planner_config(json),
        Err(_) => meta,
    }
}

/// Length of the shortest plan of the full-information reference planner, `None` if none exists within the
/// scenario's primitive budget.
pub fn optimal_length(scenario: &Scenario) -> Option<usize> {
    arbornav_sim::reference_plan(scenario)
        .plans
        .first()
        .map(|p| p.primitives.len())
}
