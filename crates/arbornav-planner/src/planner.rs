//! The planner: configuration, the builder, and the state of a running episode; the episode loop shared by
//! the five methods is in `planner/episode.rs`, the LLM call plumbing in `planner/calls.rs`.
//!
//! One loop serves every method of Table 1: propose, (evaluate, back up,) select, execute the next primitive,
//! observe, (advise, edit or replan,) and again, until the goal is reached or the primitive budget is spent.
//! The methods differ only in the decisions marked in parentheses, see [`Method`].

use crate::PlannerError;
use crate::facts::{
    AdvisorFacts, ArboristFacts, EvaluatorFacts, FailedFact, LastStep, NodeFact, ProposerFacts,
    SceneFacts, skill_library,
};
use crate::roles::{
    AnswerChecker, PromptVersion, SchemaOptions, answer_schema_with, check_advice, check_edit,
    check_proposals, check_ratings,
};
use crate::tree::{Aggregator, BackupParams, PrimitiveTree};
use arbornav_core::{
    Environment, FailureReason, Movability, ObjectId, Observation, Primitive, SkillKind,
    SkillOutcome, TaskSpec,
};
use arbornav_llm::{ChatModel, ChatRequest, ChatResponse, CostLedger, LlmError, Message, Pricing};
use arbornav_trace::{
    AdvisorDecision, ArboristEdit, Cognition, EpisodeEvent, EpisodeSummary, EventSink,
    LlmCallRecord, LogLevel, Method, RoleStats, TimedEvent,
};
use arbornav_trace::{EndReason, LlmRole, NodeId};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;
use std::time::Instant;

// The episode loop (`episode.rs`) and the language-model calls of the four roles (`calls.rs`) are methods
// of `Episode`, defined here so that both see its state.
mod calls;
mod episode;

/// How the proposer is asked for K plans.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ProposalMode {
    /// One request asking for K plans (the facts are sent once: cheapest).
    #[default]
    Batched,
    /// K concurrent requests asking for one plan each, with different seeds (lower latency, K× the prompt
    /// tokens).
    Parallel,
}

/// Everything that shapes a planner's behaviour. Built and validated by [`PlannerBuilder`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannerConfig {
    pub method: Method,
    /// Plans the proposer is asked for by the tree method (the single-plan methods always ask for one).
    pub k: u32,
    pub backup: BackupParams,
    /// Seeds every request (each request gets its own seed derived from this and its index).
    pub seed: u64,
    /// Sampling temperature sent with every request.
    pub temperature: f32,
    /// The model id calls are priced as (not necessarily the model that answers).
    pub pricing_model: String,
    /// The skill library the plans may use.
    pub skills: Vec<SkillKind>,
    /// Ask the advisor after every step. Off (the default), a step that succeeded without new or revised
    /// objects is judged "none" without a call: there is nothing for the advisor to recognise.
    pub advise_every_step: bool,
    /// Repair turns after an answer that fails validation (the rejected reasons are sent back).
    pub max_repairs: u32,
    /// Consecutive proposals that leave no executable plan before the planner gives up.
    pub max_stalls: u32,
    pub proposal_mode: ProposalMode,
    /// Completion-token caps per request, by role.
    pub max_tokens: BTreeMap<String, u32>,
    /// Which prompts are sent (recorded with every call; a configuration recorded before versions
    /// existed reads as v1).
    #[serde(default = "prompts_v1")]
    pub prompts: PromptVersion,
    /// Prompts v2: every answer schema starts with a required reasoning string (counted in tokens, kept
    /// in the trace and the recording).
    #[serde(default)]
    pub reasoning: bool,
}

fn prompts_v1() -> PromptVersion {
    PromptVersion::V1
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            method: Method::Tree,
            k: 3,
            backup: BackupParams::default(),
            seed: 0,
            temperature: 0.7,
            pricing_model: arbornav_llm::DEFAULT_PRICING_MODEL.to_owned(),
            skills: SkillKind::ALL.to_vec(),
            advise_every_step: false,
            max_repairs: 1,
            max_stalls: 3,
            proposal_mode: ProposalMode::Batched,
            max_tokens: [
                ("proposer", 2000),
                ("evaluator", 1200),
                ("advisor", 600),
                ("arborist", 2000),
            ]
            .into_iter()
            .map(|(k, v)| (k.to_owned(), v))
            .collect(),
            prompts: PromptVersion::V3,
            reasoning: true,
        }
    }
}

/// Builds a [`Planner`]; every setting is checked in [`PlannerBuilder::build`].
///
/// ```
/// # use std::sync::Arc;
/// use arbornav_planner::{Aggregator, Method, OfflineModel, Planner};
/// let planner = Planner::builder()
///     .method(Method::Tree)
///     .model(Arc::new(OfflineModel::new()))
///     .k(3)
///     .gamma(0.9)
///     .aggregator(Aggregator::Sum)
///     .seed(7)
///     .build()
///     .unwrap();
/// assert_eq!(planner.config().k, 3);
/// ```
#[derive(Default)]
pub struct PlannerBuilder {
    config: PlannerConfig,
    model: Option<Arc<dyn ChatModel>>,
    ledger: Option<CostLedger>,
}

impl PlannerBuilder {
    pub fn method(mut self, method: Method) -> Self {
        self.config.method = method;
        self
    }
    /// The language model (or the offline backend) every role asks.
    pub fn model(mut self, model: Arc<dyn ChatModel>) -> Self {
        self.model = Some(model);
        self
    }
    /// Where calls are priced and recorded. Default: a fresh ledger over the embedded pricing table.
    pub fn ledger(mut self, ledger: CostLedger) -> Self {
        self.ledger = Some(ledger);
        self
    }
    pub fn k(mut self, k: u32) -> Self {
        self.config.k = k;
        self
    }
    pub fn gamma(mut self, gamma: f64) -> Self {
        self.config.backup.gamma = gamma;
        self
    }
    pub fn aggregator(mut self, aggregator: Aggregator) -> Self {
        self.config.backup.aggregator = aggregator;
        self
    }
    pub fn terminal_bonus(mut self, bonus: f64) -> Self {
        self.config.backup.terminal_bonus = bonus;
        self
    }
    pub fn seed(mut self, seed: u64) -> Self {
        self.config.seed = seed;
        self
    }
    pub fn temperature(mut self, t: f32) -> Self {
        self.config.temperature = t;
        self
    }
    pub fn pricing_model(mut self, model: impl Into<String>) -> Self {
        self.config.pricing_model = model.into();
        self
    }
    pub fn skills(mut self, skills: impl IntoIterator<Item = SkillKind>) -> Self {
        self.config.skills = skills.into_iter().collect();
        self
    }
    pub fn advise_every_step(mut self, on: bool) -> Self {
        self.config.advise_every_step = on;
        self
    }
    pub fn max_repairs(mut self, n: u32) -> Self {
        self.config.max_repairs = n;
        self
    }
    /// Which prompts to send (default v2).
    pub fn prompts(mut self, version: PromptVersion) -> Self {
        self.config.prompts = version;
        self
    }

    /// Prompts v2: ask for a reasoning field first in every answer (default on).
    pub fn reasoning(mut self, on: bool) -> Self {
        self.config.reasoning = on;
        self
    }

    /// The whole backup (γ, aggregator, terminal bonus, step cost, reward cap); [`BackupParams::paper`]
    /// is eq. (1) as written.
    pub fn backup(mut self, backup: BackupParams) -> Self {
        self.config.backup = backup;
        self
    }

    pub fn proposal_mode(mut self, mode: ProposalMode) -> Self {
        self.config.proposal_mode = mode;
        self
    }
    /// Replaces the whole configuration (e.g. one read from a file); the model and ledger stay.
    pub fn config(mut self, config: PlannerConfig) -> Self {
        self.config = config;
        self
    }

    /// Checks the settings and builds the planner.
    pub fn build(self) -> Result<Planner, PlannerError> {
        let c = self.config;
        let bad = |field: &'static str, reason: String| Err(PlannerError::Config { field, reason });
        let model = match self.model {
            Some(m) => m,
            None => {
                return bad(
                    "model",
                    "no model given (use OfflineModel::new() to plan offline)".into(),
                );
            }
        };
        if !(1..=8).contains(&c.k) {
            return bad("k", format!("{} is outside 1..=8", c.k));
        }
        if !(c.backup.gamma.is_finite() && (0.0..=1.0).contains(&c.backup.gamma)) {
            return bad("gamma", format!("{} is outside [0, 1]", c.backup.gamma));
        }
        if !(c.backup.terminal_bonus.is_finite()
            && (0.0..=100.0).contains(&c.backup.terminal_bonus))
        {
            return bad(
                "terminal_bonus",
                format!("{} is outside [0, 100]", c.backup.terminal_bonus),
            );
        }
        if !(c.backup.step_cost.is_finite() && (0.0..=1.0).contains(&c.backup.step_cost)) {
            return bad(
                "step_cost",
                format!("{} is outside [0, 1]", c.backup.step_cost),
            );
        }
        if !(c.backup.max_reward.is_finite() && (-1.0..=1.0).contains(&c.backup.max_reward)) {
            return bad(
                "max_reward",
                format!("{} is outside [-1, 1]", c.backup.max_reward),
            );
        }
        if c.reasoning && c.prompts == PromptVersion::V1 {
            return bad(
                "reasoning",
                "prompts v1 have no reasoning field: use prompts v2 or turn reasoning off".into(),
            );
        }
        if !(c.temperature.is_finite() && (0.0..=2.0).contains(&c.temperature)) {
            return bad(
                "temperature",
                format!("{} is outside [0, 2]", c.temperature),
            );
        }
        if c.skills.is_empty() {
            return bad("skills", "the skill library is empty".into());
        }
        if c.max_stalls == 0 {
            return bad("max_stalls", "must be at least 1".into());
        }
        let ledger = match self.ledger {
            Some(l) => l,
            None => CostLedger::new(Pricing::embedded().map_err(|e| PlannerError::Config {
                field: "ledger",
                reason: e.to_string(),
            })?),
        };
        if ledger.pricing().price(&c.pricing_model).is_none() {
            return bad(
                "pricing_model",
                format!("{:?} is not in the pricing table", c.pricing_model),
            );
        }
        let mut skills = c.skills.clone();
        skills.sort();
        skills.dedup();
        Ok(Planner {
            config: PlannerConfig { skills, ..c },
            model,
            ledger,
        })
    }
}

/// Plans and executes episodes with one method, one model and one configuration.
///
/// A planner is cheap to share: run many episodes concurrently with one planner (`&self`), each with its own
/// environment and sink.
pub struct Planner {
    config: PlannerConfig,
    model: Arc<dyn ChatModel>,
    ledger: CostLedger,
}

impl std::fmt::Debug for Planner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Planner")
            .field("config", &self.config)
            .field("backend", &self.model.info())
            .finish()
    }
}

impl Planner {
    pub fn builder() -> PlannerBuilder {
        PlannerBuilder::default()
    }

    pub fn config(&self) -> &PlannerConfig {
        &self.config
    }

    /// The ledger every call of every episode is priced in.
    pub fn ledger(&self) -> &CostLedger {
        &self.ledger
    }

    /// The same planner with another seed (for repeated runs of one configuration).
    pub fn with_seed(&self, seed: u64) -> Planner {
        Planner {
            config: PlannerConfig {
                seed,
                ..self.config.clone()
            },
            model: Arc::clone(&self.model),
            ledger: self.ledger.clone(),
        }
    }

    /// Runs one episode in `env`, streaming its trace into `sink`.
    ///
    /// Deterministic for a deterministic environment and model: the requests depend only on the task, the
    /// observations, the answers and the seed (no clock, no hash order), so rerunning against recorded
    /// answers reproduces the episode. Language-model failures are counted and handled by a repair turn or
    /// a fallback; an error is returned only for a task that cannot be planned for.
    pub async fn run_episode<E: Environment + ?Sized>(
        &self,
        env: &mut E,
        sink: &mut dyn EventSink,
    ) -> Result<EpisodeSummary, PlannerError> {
        let task = env.task().clone();
        check_task(&task)?;
        let started = Instant::now();
        let mut ep = Episode {
            planner: self,
            sink,
            tree: PrimitiveTree::new(task.goal_object.clone()),
            learned: BTreeMap::new(),
            failed: Vec::new(),
            roles: BTreeMap::new(),
            time_s: 0.0,
            executed: 0,
            replans: 0,
            requests: 0,
            cost_usd: 0.0,
            obs: None,
            last: None,
            model_failures_in_a_row: 0,
            last_model_failure: None,
            model_failure: None,
            proposal_rejected: Vec::new(),
            poses: Vec::new(),
            task,
        };
        ep.emit(EpisodeEvent::Started {
            task: ep.task.clone(),
            method: self.config.method,
            seed: self.config.seed,
            backend: self.model.info(),
        });
        let end_reason = match ep.run(env).await {
            Ok(reason) => reason,
            Err(error) => {
                return Err(PlannerError::Aborted {
                    error: Box::new(error),
                    spent: ep.spent(),
                });
            }
        };
        let success =
            env.fault().is_none() && env.goal_reached() && ep.executed <= ep.task.max_primitives;
        // Unavailable: calls kept failing, or the planner gave up while its last calls were failing.
        let gave_up_on_failures = !success && ep.model_failures_in_a_row > 0;
        if let Some((role, error)) = ep
            .model_failure
            .take()
            .or_else(|| ep.last_model_failure.take().filter(|_| gave_up_on_failures))
        {
            return Err(PlannerError::ModelUnavailable {
                role,
                error,
                spent: ep.spent(),
            });
        }
        let summary = EpisodeSummary {
            scenario: ep.task.name.clone(),
            method: self.config.method,
            seed: self.config.seed,
            success,
            plan_length: ep.executed,
            replans: ep.replans,
            roles: ep.roles.clone(),
            cost_usd: ep.cost_usd,
            sim_time_s: ep.time_s,
            wall_time_s: started.elapsed().as_secs_f64(),
            end_reason,
        };
        ep.emit(EpisodeEvent::Finished(summary.clone()));
        Ok(summary)
    }
}

fn check_task(task: &TaskSpec) -> Result<(), PlannerError> {
    let bad = |reason: String| {
        Err(PlannerError::Task {
            task: task.name.clone(),
            reason,
        })
    };
    if task.area.len() < 3 {
        return bad(format!(
            "the feasible area has {} vertices, at least 3 needed",
            task.area.len()
        ));
    }
    if task.area.iter().any(|v| !v.is_finite()) {
        return bad("the feasible area has non-finite vertices".into());
    }
    if task.max_primitives == 0 {
        return bad("max_primitives is 0".into());
    }
    if task.goal_object.as_str().is_empty() {
        return bad("no goal object".into());
    }
    Ok(())
}

/// A request seed from the episode seed and the request's index (splitmix64), so that every request of an
/// episode samples differently and reproducibly; within 0..=2^63 − 1, which every server accepts.
fn request_seed(seed: u64, index: u64) -> u64 {
    use arbornav_core::seed::{GOLDEN_GAMMA, mix64};
    mix64(seed ^ index.wrapping_mul(GOLDEN_GAMMA)) & arbornav_llm::MAX_SEED
}

/// The end reason of an episode whose environment failed ([`Environment::fault`]).
fn environment_failed(fault: &str) -> EndReason {
    EndReason::EnvironmentFailed(fault.to_owned())
}

/// The reward the planner assumes for a node the evaluator did not rate.
fn prior_reward(p: &Primitive) -> f64 {
    match p.skill() {
        SkillKind::WalkTo => -0.1,
        SkillKind::ClimbOnto => -0.2,
        SkillKind::PushTo => -0.4,
    }
}

/// The state of one running episode.
struct Episode<'p, 's> {
    planner: &'p Planner,
    sink: &'s mut dyn EventSink,
    task: TaskSpec,
    tree: PrimitiveTree,
    /// Movability learned by pushing.
    learned: BTreeMap<ObjectId, Movability>,
    /// Failed primitives with the node the robot was at when they failed.
    failed: Vec<(NodeId, Primitive, FailureReason)>,
    roles: BTreeMap<String, RoleStats>,
    time_s: f64,
    executed: u32,
    replans: u32,
    requests: u64,
    cost_usd: f64,
    obs: Option<Observation>,
    /// What the last executed primitive did.
    last: Option<LastStep>,
    /// Calls in a row that failed for a reason other than their answer (transport, HTTP status, timeout,
    /// quota, replay miss), after the client's own retries.
    model_failures_in_a_row: u32,
    /// Set once [`MODEL_FAILURES_TO_GIVE_UP`] calls in a row failed so: the model is unavailable.
    /// The latest such failure (role, error).
    last_model_failure: Option<(String, String)>,
    model_failure: Option<(String, String)>,
    /// Why the latest proposal's answers were refused (prompts v2 shows them to the next proposal).
    proposal_rejected: Vec<String>,
    /// Every pose an observation was made from (footprint centre with level, heading): what the robot
    /// has looked at (prompts v3 and v4).
    poses: Vec<(arbornav_core::Vec3, f64)>,
}

/// An isolated failed call is survived (a fallback or the next call saves the episode); this many in a
/// row mean the model is unavailable and the episode is an error, not a result.
const MODEL_FAILURES_TO_GIVE_UP: u32 = 3;

enum Replan {
    /// The tree still has a plan.
    Done,
    /// Nothing executable is left.
    Empty,
}
