//! One episode: a scenario in an executor's environment (the perfect controller or the physics with the
//! learned skills), a planner, an optional recording.

use anyhow::{Context, Result};
use arbornav_llm::{BackendInfo, ChatModel, CostLedger, Pricing};
use arbornav_planner::{
    Aggregator, BackupParams, EpisodeSummary, EventSink, Method, NullSink, OpenEnd, Planner,
    PromptVersion,
};
use arbornav_record::{McapRecorder, RecordingMeta};
use arbornav_sim::{PerfectEnv, Scenario};
use arbornav_skills::{PhysicsEnv, PolicyController, PolicySet};
use arbornav_trace::{Simulation, witness};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

/// Which executor runs the planner's primitives: the name on the command line (`--executor`), in
/// `episodes.jsonl` and in a recording's metadata.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum ExecutorKind {
    /// The perfect controller: the skill rules applied to the ground truth, states set directly (the
    /// paper's Table 1 setting).
    #[default]
    Perfect,
    /// The skill policies (ONNX, `policies/`) driving the robot closed-loop in Rapier.
    Physics,
}

impl ExecutorKind {
    pub const ALL: [ExecutorKind; 2] = [ExecutorKind::Perfect, ExecutorKind::Physics];

    /// `perfect` or `physics`.
    pub fn as_str(self) -> &'static str {
        match self {
            ExecutorKind::Perfect => "perfect",
            ExecutorKind::Physics => "physics",
        }
    }

    /// A few words for captions.
    pub fn description(self) -> &'static str {
        match self {
            ExecutorKind::Perfect => "perfect controller",
            ExecutorKind::Physics => "physics (learned skill policies in Rapier)",
        }
    }
}

impl std::fmt::Display for ExecutorKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for ExecutorKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        ExecutorKind::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| format!("unknown executor `{s}` (expected perfect or physics)"))
    }
}

/// The executor of a run, ready to build one environment per episode. The physics executor holds the
/// skill policies, loaded once per run and shared by its episodes.
#[derive(Clone, Default)]
pub enum Executor {
    #[default]
    Perfect,
    Physics(Arc<PolicySet>),
}

impl std::fmt::Debug for Executor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Executor::{}", self.kind())
    }
}

impl Executor {
    /// The executor of `kind`; for `physics`, loads the committed policies (`PolicySet::builtin`).
    /// A policy that does not load is an error that names it.
    pub fn load(kind: ExecutorKind) -> Result<Self> {
        match kind {
            ExecutorKind::Perfect => Ok(Executor::Perfect),
            ExecutorKind::Physics => PolicySet::builtin()
                .map(Executor::Physics)
                .context("cannot load the skill policies of the physics executor"),
        }
    }

    /// Where the physics executor's policies come from, for a line on the terminal (`None` for the
    /// perfect controller, which runs none).
    pub fn policy_source(&self) -> Option<String> {
        match self {
            Executor::Perfect => None,
            Executor::Physics(p) if p.source() == Path::new(arbornav_skills::EMBEDDED_POLICIES) => {
                Some(format!(
                    "{} (the committed policies/, built into the binary; ARBORNAV_POLICIES=DIR loads others)",
                    arbornav_skills::EMBEDDED_POLICIES
                ))
            }
            Executor::Physics(p) => Some(format!("{} (ARBORNAV_POLICIES)", p.source().display())),
        }
    }

    pub fn kind(&self) -> ExecutorKind {
        match self {
            Executor::Perfect => ExecutorKind::Perfect,
            Executor::Physics(_) => ExecutorKind::Physics,
        }
    }

    /// A fresh environment for one episode of `scenario` with `seed`.
    pub fn environment(&self, scenario: &Scenario, seed: u64) -> Box<dyn Simulation + Send> {
        match self {
            Executor::Perfect => Box::new(PerfectEnv::new(scenario, seed)),
            Executor::Physics(policies) => Box::new(PhysicsEnv::with_controller(
                scenario,
                seed,
                PolicyController::new(policies.clone()),
            )),
        }
    }
}

/// Planner settings shared by every episode of a run.
#[derive(Clone, Debug)]
pub struct PlannerOptions {
    /// Plans proposed per expansion by the tree method.
    pub k: u32,
    pub gamma: f64,
    pub aggregator: Aggregator,
    /// Cost of every node in the backup (0 with the paper's eq. (1)); see [`BackupParams`].
    pub step_cost: f64,
    /// Ratings above this count as this (0: ratings are costs, the default; 1: eq. (1) as written).
    pub max_reward: f64,
    /// What the backup counts after a plan that ends without reaching the goal; see [`OpenEnd`].
    pub open_end: OpenEnd,
    /// Which prompts the planner sends.
    pub prompts: PromptVersion,
    /// Prompts v2: a reasoning field first in every answer.
    pub reasoning: bool,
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
            step_cost: BackupParams::default().step_cost,
            max_reward: BackupParams::default().max_reward,
            open_end: BackupParams::default().open_end,
            prompts: PromptVersion::default(),
            reasoning: true,
            temperature: 0.7,
            pricing,
            pricing_model,
        }
    }

    /// The table caption: which model answered, how its tokens were priced, which executor ran the
    /// primitives.
    pub fn caption(&self, info: BackendInfo, executor: ExecutorKind) -> String {
        format!(
            "Model: {} ({}); cost priced as {} per the pricing table; prompts {}{}; K = {}, γ = {}, {:?} \
             backup{}; executor: {}. SR = successes/runs (goal within 10 primitives); plan length over \
             successful runs; mean ± sample std.",
            info.model,
            info.backend,
            self.pricing_model,
            self.prompts,
            if self.reasoning {
                " with reasoning"
            } else {
                ""
            },
            self.k,
            self.gamma,
            self.aggregator,
            if self.step_cost == 0.0 && self.max_reward >= 1.0 {
                " (eq. (1) as written)".to_owned()
            } else {
                format!(
                    " with step cost {}, ratings capped at {}{}",
                    self.step_cost,
                    self.max_reward,
                    match self.open_end {
                        OpenEnd::BestPlan => " and the best goal plan counted after open plans",
                        OpenEnd::Nothing => " and nothing counted after open plans",
                    }
                )
            },
            executor.description()
        )
    }

    /// A planner for one method and episode seed.
    pub fn planner(&self, method: Method, seed: u64, model: Arc<dyn ChatModel>) -> Result<Planner> {
        Planner::builder()
            .method(method)
            .model(model)
            .ledger(CostLedger::new(self.pricing.clone()))
            .k(self.k)
            .backup(BackupParams {
                gamma: self.gamma,
                aggregator: self.aggregator,
                step_cost: self.step_cost,
                max_reward: self.max_reward,
                open_end: self.open_end,
                ..BackupParams::default()
            })
            .prompts(self.prompts)
            .reasoning(self.reasoning && self.prompts >= PromptVersion::V2)
            .temperature(self.temperature)
            .pricing_model(self.pricing_model.clone())
            .seed(seed)
            .build()
            .context("invalid planner settings")
    }
}

/// One episode set up the way every command runs it (`bench`, `run`, the library's [`run_episode`]): its
/// planner, a fresh environment of the executor, and the metadata its recording carries (the executor
/// and, for physics, the digests of the policies that ran the skills).
pub struct EpisodeRun {
    planner: Planner,
    env: Box<dyn Simulation + Send>,
    meta: RecordingMeta,
}

impl EpisodeRun {
    /// Builds the planner for `method` and `seed` and the executor's environment of `scenario`.
    pub fn new(
        scenario: &Scenario,
        method: Method,
        seed: u64,
        model: Arc<dyn ChatModel>,
        opts: &PlannerOptions,
        executor: &Executor,
    ) -> Result<Self> {
        let info = model.info();
        let planner = opts.planner(method, seed, model)?;
        let meta = recording_meta(scenario, &planner, &info, executor);
        Ok(Self {
            planner,
            env: executor.environment(scenario, seed),
            meta,
        })
    }

    /// An episode in an embedder's own environment (a Python simulator, a robot stack) with the planner for
    /// `method` and `seed`; its recording names the task as its scenario and `executor` as its executor,
    /// and carries no scenario file.
    pub fn with_environment(
        env: Box<dyn Simulation + Send>,
        method: Method,
        seed: u64,
        model: Arc<dyn ChatModel>,
        opts: &PlannerOptions,
        executor: &str,
    ) -> Result<Self> {
        let info = model.info();
        let planner = opts.planner(method, seed, model)?;
        let config = planner.config();
        let mut meta =
            RecordingMeta::new(env.task().name.clone(), config.method, config.seed, &info)
                .with_version("arbornav", env!("CARGO_PKG_VERSION"))
                .with_executor(executor);
        if let Ok(json) = serde_json::to_string(config) {
            meta = meta.with_planner_config(json);
        }
        Ok(Self { planner, env, meta })
    }

    /// The metadata of this episode's recording.
    pub fn meta(&self) -> &RecordingMeta {
        &self.meta
    }

    pub fn planner(&self) -> &Planner {
        &self.planner
    }

    /// Runs the episode, streaming its events into `sink` (a recorder made with [`EpisodeRun::meta`], a
    /// printer, or both).
    pub async fn run(
        mut self,
        sink: &mut dyn EventSink,
    ) -> Result<EpisodeSummary, arbornav_planner::PlannerError> {
        run_witnessed(&self.planner, self.env.as_mut(), sink).await
    }

    /// Runs the episode, recording it to `mcap` when given (a stale file at that path, left by an
    /// interrupted run, is replaced) and streaming its events into `sink` as well. The recording is closed
    /// whatever happens, so that it stays readable.
    pub async fn run_recorded(
        self,
        mcap: Option<&Path>,
        sink: &mut dyn EventSink,
    ) -> Result<EpisodeSummary> {
        match mcap {
            None => Ok(self.run(sink).await?),
            Some(path) => {
                if path.exists() {
                    std::fs::remove_file(path)
                        .with_context(|| format!("cannot replace {}", path.display()))?;
                }
                let mut recorder = McapRecorder::create(path, self.meta())?;
                let mut tee = Tee(&mut recorder, sink);
                let result = self.run(&mut tee).await;
                let stats = recorder.finish();
                let summary = result?;
                stats.with_context(|| format!("recording {} failed", path.display()))?;
                Ok(summary)
            }
        }
    }
}

/// Runs `planner` on `sim`, with the simulation's ground truth (world snapshots, motion) added to the
/// events `sink` receives by a [`witness`](arbornav_trace::witness): the planner itself sees only observations and outcomes.
pub async fn run_witnessed(
    planner: &Planner,
    sim: &mut (dyn Simulation + Send),
    sink: &mut dyn EventSink,
) -> Result<EpisodeSummary, arbornav_planner::PlannerError> {
    let (mut env, mut sink) = witness(sim, sink);
    planner.run_episode(&mut env, &mut sink).await
}

/// Hands every event to two sinks, in order.
struct Tee<'a, 'b>(&'a mut McapRecorder, &'b mut dyn EventSink);

impl EventSink for Tee<'_, '_> {
    fn on_event(&mut self, event: &arbornav_planner::TimedEvent) {
        self.0.on_event(event);
        self.1.on_event(event);
    }
}

/// Runs one episode of `scenario` with `method` and `seed` in `executor`'s environment, recording it to
/// `mcap` when given. A stale recording at that path (left by an interrupted run) is replaced.
pub async fn run_episode(
    scenario: &Scenario,
    method: Method,
    seed: u64,
    model: Arc<dyn ChatModel>,
    opts: &PlannerOptions,
    executor: &Executor,
    mcap: Option<&Path>,
) -> Result<EpisodeSummary> {
    EpisodeRun::new(scenario, method, seed, model, opts, executor)?
        .run_recorded(mcap, &mut NullSink)
        .await
}

/// The metadata of a recording of an episode of `scenario` run by `planner` with `executor`: for the
/// physics executor with the digest of every policy that ran the skills (a rerun with other files would
/// diverge).
pub fn recording_meta(
    scenario: &Scenario,
    planner: &Planner,
    info: &BackendInfo,
    executor: &Executor,
) -> RecordingMeta {
    let config = planner.config();
    // Built-in scenarios have an origin like `builtin:S1`, which is no file name.
    let file_name = Path::new(&scenario.origin)
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .filter(|f| f.ends_with(".toml"))
        .unwrap_or_else(|| format!("{}.toml", scenario.name));
    let mut meta = RecordingMeta::new(scenario.name.clone(), config.method, config.seed, info)
        .with_scenario_file(file_name, scenario.source_text())
        .with_version("arbornav", env!("CARGO_PKG_VERSION"))
        .with_executor(executor.kind().as_str());
    if let Executor::Physics(policies) = executor {
        for skill in arbornav_core::SkillKind::ALL {
            let p = policies.get(skill);
            meta = meta.with_version(format!("policy/{}", skill.as_str()), p.digest());
        }
    }
    match serde_json::to_string(config) {
        Ok(json) => meta.with_planner_config(json),
        Err(_) => meta,
    }
}

/// Length of the shortest plan of the full-information reference planner, `None` if none exists within the
/// scenario's primitive budget or the search could not prove one within its budget ([`reference_label`]
/// tells which).
pub fn optimal_length(scenario: &Scenario) -> Option<usize> {
    reference_label(scenario).optimum()
}

/// What the full-information reference planner establishes about the scenario within its budget
/// (`arbornav_sim::reference_budget`): a proven optimum, proven infeasibility, or a lower bound.
pub fn reference_label(scenario: &Scenario) -> arbornav_sim::Reference {
    arbornav_sim::Reference::of(&arbornav_sim::reference_plan(scenario))
}
