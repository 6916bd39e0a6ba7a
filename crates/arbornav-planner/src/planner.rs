//! The planner: configuration, the episode loop shared by the five methods, and the LLM call plumbing.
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
    AnswerChecker, LlmRole, PromptVersion, SchemaOptions, answer_schema_with, check_advice,
    check_edit, check_proposals, check_ratings,
};
use crate::tree::{Aggregator, BackupParams, PrimitiveTree};
use arbornav_core::{
    Environment, FailureReason, Movability, ObjectId, Observation, Primitive, SkillKind,
    SkillOutcome, TaskSpec,
};
use arbornav_llm::{ChatModel, ChatRequest, ChatResponse, CostLedger, LlmError, Message, Pricing};
use arbornav_trace::NodeId;
use arbornav_trace::{
    AdvisorDecision, ArboristEdit, Cognition, EpisodeEvent, EpisodeSummary, EventSink,
    LlmCallRecord, LogLevel, Method, RoleStats, TimedEvent,
};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;
use std::time::Instant;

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
fn environment_failed(fault: &str) -> String {
    format!("environment failed: {fault}")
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

impl Episode<'_, '_> {
    fn cfg(&self) -> &PlannerConfig {
        &self.planner.config
    }

    fn spent(&self) -> crate::Spent {
        crate::Spent {
            cost_usd: self.cost_usd,
            roles: self.roles.clone(),
        }
    }

    fn emit(&mut self, event: EpisodeEvent) {
        self.sink.on_event(&TimedEvent {
            time_s: self.time_s,
            event,
        });
    }

    fn log(&mut self, level: LogLevel, message: String) {
        self.emit(EpisodeEvent::Log { level, message });
    }

    fn snapshot(&mut self, reason: &str) {
        let s = self.tree.snapshot(reason);
        self.emit(EpisodeEvent::Tree(s));
    }

    fn observe<E: Environment + ?Sized>(&mut self, env: &mut E) {
        let obs = env.observe();
        if obs.time_s.is_finite() {
            self.time_s = obs.time_s;
        }
        self.poses.push((obs.robot.position_m, obs.robot.yaw_rad));
        self.emit(EpisodeEvent::Observed {
            observation: obs.clone(),
            world: None,
        });
        self.obs = Some(obs);
    }

    fn scene(&self, role: LlmRole) -> SceneFacts {
        let empty;
        let obs = match &self.obs {
            Some(obs) => obs,
            None => {
                empty = empty_observation();
                &empty
            }
        };
        match self.cfg().prompts {
            PromptVersion::V1 => SceneFacts::new(&self.task, obs, &self.learned),
            PromptVersion::V2 => SceneFacts::new_v2(&self.task, obs, &self.learned),
            // The looks go to the roles that write plans.
            PromptVersion::V4 if matches!(role, LlmRole::Proposer | LlmRole::Arborist) => {
                SceneFacts::new_v4(&self.task, obs, &self.learned, &self.poses)
            }
            PromptVersion::V3 | PromptVersion::V4 => {
                SceneFacts::new_v3(&self.task, obs, &self.learned, &self.poses)
            }
            // One unseen_m for every role; the looks again only for the roles that write plans.
            PromptVersion::V5 => SceneFacts::new_v5(
                &self.task,
                obs,
                &self.learned,
                &self.poses,
                matches!(role, LlmRole::Proposer | LlmRole::Arborist),
            ),
        }
    }

    /// Prompts v2 or later.
    fn v2(&self) -> bool {
        self.cfg().prompts >= PromptVersion::V2
    }

    /// The role's system message in the configured prompts.
    fn system(&self, role: LlmRole) -> &'static str {
        role.system_prompt_for(self.cfg().prompts, self.cfg().backup.rates_costs())
    }

    /// The role's answer schema in the configured prompts.
    fn schema(&self, role: LlmRole) -> Value {
        let options = SchemaOptions {
            reasoning: self.cfg().reasoning,
            costs: self.v2() && self.cfg().backup.rates_costs(),
        };
        answer_schema_with(role, &self.cfg().skills, self.steps_left(), options)
    }

    fn steps_left(&self) -> u32 {
        self.task.max_primitives.saturating_sub(self.executed)
    }

    fn failed_facts(&self) -> Vec<FailedFact> {
        let current = self.tree.current();
        self.failed
            .iter()
            .map(|(at, p, why)| FailedFact {
                p: p.clone(),
                why: *why,
                here: *at == current,
            })
            .collect()
    }

    /// The whole loop; returns why the episode ended.
    async fn run<E: Environment + ?Sized>(&mut self, env: &mut E) -> Result<String, PlannerError> {
        let method = self.cfg().method;
        self.observe(env);
        if let Some(fault) = env.fault() {
            return Ok(environment_failed(&fault));
        }
        let k = if method == Method::Tree {
            self.cfg().k
        } else {
            1
        };
        // Proposals in a row that left no executable plan; a proposal that gave one (an exploring plan
        // that ran to its end included) starts the count again.
        let mut stalls = 0;
        if let Replan::Empty = self.grow(k, None).await? {
            stalls += 1;
        }
        loop {
            // Once the model is unavailable no call can help: end now rather than after the episode's
            // remaining calls have failed too (each one a full round of the client's retries).
            if self.model_failure.is_some() {
                return Ok("the language model is unavailable".into());
            }
            if env.goal_reached() {
                return Ok("goal reached".into());
            }
            if self.executed >= self.task.max_primitives {
                return Ok("primitive budget exhausted".into());
            }
            let skeleton = self.tree.select();
            let Some(&next) = skeleton.first() else {
                if method == Method::WithoutReplan {
                    return Ok("no plan left and the method does not replan".into());
                }
                if stalls >= self.cfg().max_stalls {
                    return Ok(format!(
                        "planner gave up: no executable plan after {stalls} proposals in a row"
                    ));
                }
                self.replanned("no executable plan left");
                match self.grow(k, None).await? {
                    Replan::Empty => stalls += 1,
                    Replan::Done => stalls = 0,
                }
                continue;
            };
            let outcome = self.execute(env, next)?;
            if let Some(fault) = env.fault() {
                return Ok(environment_failed(&fault));
            }
            if env.goal_reached() {
                return Ok("goal reached".into());
            }
            if self.executed >= self.task.max_primitives {
                return Ok("primitive budget exhausted".into());
            }
            self.observe(env);
            if let Some(fault) = env.fault() {
                return Ok(environment_failed(&fault));
            }
            let replanned = match method {
                Method::WithoutReplan => false,
                Method::StepBased => {
                    self.replanned("step-based: new plan after every step");
                    self.single_replan(None).await?;
                    true
                }
                Method::FailureBased => {
                    if !outcome.is_success() {
                        self.replanned("failure-based: the step failed");
                        self.single_replan(None).await?;
                    }
                    !outcome.is_success()
                }
                Method::CognitionBased => {
                    let advice = self.advise(&outcome).await;
                    if advice.replan {
                        self.replanned(&format!("advisor: {}", advice.suggestion));
                        self.single_replan(Some(advice.suggestion)).await?;
                    }
                    advice.replan
                }
                Method::Tree => {
                    let advice = self.advise(&outcome).await;
                    if advice.replan {
                        self.replanned(&format!("advisor: {}", advice.suggestion));
                        self.arborist(&advice.suggestion).await?;
                    }
                    advice.replan
                }
            };
            if replanned && !self.tree.select().is_empty() {
                stalls = 0;
            }
        }
    }

    fn replanned(&mut self, reason: &str) {
        self.replans += 1;
        let step = self.executed;
        self.emit(EpisodeEvent::Replanned {
            step,
            reason: reason.to_owned(),
        });
    }

    /// Executes the pending node `id` (a child of the current node).
    fn execute<E: Environment + ?Sized>(
        &mut self,
        env: &mut E,
        id: NodeId,
    ) -> Result<SkillOutcome, PlannerError> {
        let primitive = self
            .tree
            .node(id)
            .and_then(|n| n.primitive.clone())
            .ok_or(PlannerError::UnknownNode(id))?;
        let from = self.tree.current();
        let outcome = env.execute(&primitive);
        self.executed += 1;
        if outcome.duration_s.is_finite() && outcome.duration_s > 0.0 {
            self.time_s += outcome.duration_s;
        }
        if let Primitive::PushTo { object, .. } = &primitive {
            match outcome.failure {
                None => {
                    self.learned.insert(object.clone(), Movability::Movable);
                }
                // A box that has moved is movable: a later push that does not move it was held by
                // something (a jam), which does not make the box immovable.
                Some(FailureReason::Immovable)
                    if self.learned.get(object) != Some(&Movability::Movable) =>
                {
                    self.learned.insert(object.clone(), Movability::Immovable);
                }
                Some(_) => {}
            }
        }
        match outcome.failure {
            None => self.tree.mark_executed(id)?,
            Some(why) => {
                self.tree.mark_failed(id)?;
                self.failed.push((from, primitive.clone(), why));
            }
        }
        self.tree.backup(&self.planner.config.backup);
        let step = self.executed;
        self.last = Some(LastStep {
            p: primitive.clone(),
            failed: outcome.failure,
            detail: outcome.detail.clone(),
        });
        self.emit(EpisodeEvent::Executed {
            step,
            node: Some(id),
            primitive,
            outcome: outcome.clone(),
            world: None,
        });
        let reason = format!("executed {id}");
        self.snapshot(&reason);
        Ok(outcome)
    }
}

fn empty_observation() -> Observation {
    Observation {
        step: 0,
        time_s: 0.0,
        robot: arbornav_core::RobotState {
            position_m: arbornav_core::Vec3::default(),
            yaw_rad: 0.0,
            standing_on: None,
        },
        objects: Vec::new(),
        new_objects: Vec::new(),
        revised_objects: Vec::new(),
    }
}

/// A parsed answer with the raw text it came from.
struct Answer {
    json: Value,
    raw: String,
}

/// What a role's check made of an answer.
struct Checked<T> {
    value: T,
    rejected: Vec<String>,
    /// Whether the answer is good enough that a repair turn would not help.
    complete: bool,
}

impl Episode<'_, '_> {
    fn request(&mut self, role: LlmRole, messages: Vec<Message>, schema: Value) -> ChatRequest {
        let seed = request_seed(self.cfg().seed, self.requests);
        self.requests += 1;
        let mut request = ChatRequest::new(messages)
            .with_schema(role.as_str(), schema)
            .with_temperature(self.cfg().temperature)
            .with_seed(seed)
            .with_label(role.as_str())
            .with_prompt_version(self.cfg().prompts.as_str());
        if let Some(n) = self.cfg().max_tokens.get(role.as_str()) {
            request = request.with_max_tokens(*n);
        }
        request
    }

    /// Accounts for one finished call and emits its record; returns the answer's JSON.
    fn record(
        &mut self,
        role: LlmRole,
        request: ChatRequest,
        result: Result<ChatResponse, LlmError>,
    ) -> Result<Answer, String> {
        let name = role.as_str();
        match result {
            Ok(response) => {
                self.model_failures_in_a_row = 0;
                let cost_usd = match self.planner.ledger.record(
                    name,
                    &response,
                    &self.planner.config.pricing_model,
                ) {
                    Ok(c) => c,
                    Err(e) => {
                        self.log(LogLevel::Warning, format!("{name} call not priced: {e}"));
                        0.0
                    }
                };
                self.cost_usd += cost_usd;
                let stats = self.roles.entry(name.to_owned()).or_default();
                stats.calls += 1;
                stats.prompt_tokens += u64::from(response.usage.prompt_tokens);
                stats.completion_tokens += u64::from(response.usage.completion_tokens);
                stats.cost_usd += cost_usd;
                let json = response
                    .json
                    .clone()
                    .or_else(|| arbornav_llm::extract_json(&response.text));
                if json.is_none() {
                    stats.invalid_answers += 1;
                }
                let raw = response.text.clone();
                self.emit(EpisodeEvent::LlmCall(LlmCallRecord {
                    role: name.to_owned(),
                    request,
                    response: Some(response),
                    error: None,
                    cost_usd,
                }));
                json.map(|json| Answer { json, raw })
                    .ok_or_else(|| "the answer contains no JSON".to_owned())
            }
            Err(e) => {
                // A call can fail after the server billed it (a rejected answer): it is paid for,
                // and the episode's cost (which the cost cap reads) includes it.
                let cost_usd = match self.planner.ledger.record_failed(
                    name,
                    &e,
                    &self.planner.config.pricing_model,
                ) {
                    Ok(c) => c,
                    Err(pe) => {
                        self.log(LogLevel::Warning, format!("{name} call not priced: {pe}"));
                        0.0
                    }
                };
                self.cost_usd += cost_usd;
                let stats = self.roles.entry(name.to_owned()).or_default();
                stats.calls += 1;
                if let Some(usage) = e.billed_usage() {
                    stats.prompt_tokens += u64::from(usage.prompt_tokens);
                    stats.completion_tokens += u64::from(usage.completion_tokens);
                }
                stats.cost_usd += cost_usd;
                let error = e.to_string();
                if e.is_invalid_answer() {
                    stats.invalid_answers += 1;
                } else {
                    self.model_failures_in_a_row += 1;
                    self.last_model_failure = Some((name.to_owned(), error.clone()));
                    if self.model_failures_in_a_row >= MODEL_FAILURES_TO_GIVE_UP
                        && self.model_failure.is_none()
                    {
                        self.model_failure = self.last_model_failure.clone();
                    }
                }
                self.emit(EpisodeEvent::LlmCall(LlmCallRecord {
                    role: name.to_owned(),
                    request,
                    response: None,
                    error: Some(error.clone()),
                    cost_usd,
                }));
                Err(error)
            }
        }
    }

    /// Asks `role`, checks the answer, and runs up to `max_repairs` repair turns that send the rejected
    /// reasons back. Returns the last usable value (`None` if no answer was usable) and every reason
    /// rejected along the way, prefixed by its attempt.
    async fn ask_checked<T>(
        &mut self,
        role: LlmRole,
        facts: String,
        schema: Value,
        check: impl Fn(&Self, &Value) -> Checked<T>,
    ) -> (Option<T>, Vec<String>) {
        let mut messages = vec![Message::system(self.system(role)), Message::user(facts)];
        let mut best = None;
        let mut all_rejected = Vec::new();
        for attempt in 0..=self.cfg().max_repairs {
            if self.model_failure.is_some() {
                break;
            }
            let request = self.request(role, messages.clone(), schema.clone());
            let planner = self.planner;
            let result = planner.model.complete(&request).await;
            let answer = match self.record(role, request, result) {
                Ok(a) => a,
                Err(e) => {
                    self.log(
                        LogLevel::Warning,
                        format!("{role} call {attempt} failed: {e}"),
                    );
                    if e.contains("contains no JSON") {
                        // Whatever came back is not usable; say so once and ask again.
                        messages.push(Message::user(
                            "Your answer was not JSON. Answer with the JSON object only.",
                        ));
                    }
                    continue;
                }
            };
            let checked = check(self, &answer.json);
            if !checked.rejected.is_empty() {
                if let Some(stats) = self.roles.get_mut(role.as_str()) {
                    stats.invalid_answers += 1;
                }
                self.log(
                    LogLevel::Warning,
                    format!(
                        "{role} answer partly rejected: {}",
                        checked.rejected.join("; ")
                    ),
                );
            }
            let complete = checked.complete;
            // An incomplete answer always says why, so that the repair turn carries a reason.
            let rejected = if checked.rejected.is_empty() {
                "the answer gave nothing usable".to_owned()
            } else {
                checked.rejected.join("; ")
            };
            all_rejected.extend(
                checked
                    .rejected
                    .iter()
                    .map(|r| format!("attempt {}: {r}", attempt + 1)),
            );
            best = Some(checked.value);
            if complete {
                break;
            }
            messages.push(Message::assistant(answer.raw));
            messages.push(Message::user(format!(
                "Rejected: {rejected}. Answer again with the whole JSON object, fixing only these points."
            )));
        }
        (best, all_rejected)
    }

    /// The pending plans below the current node other than the selected one, best first (at most 4):
    /// what the advisor of prompts v2 sees besides the plan being executed.
    fn alternatives(&self) -> Vec<Vec<Primitive>> {
        let skeleton = self.tree.select();
        let pending = self.tree.pending();
        let mut leaves: Vec<&crate::tree::TreeNode> = pending
            .iter()
            .copied()
            .filter(|n| !pending.iter().any(|c| c.parent == Some(n.id)))
            .filter(|n| skeleton.last() != Some(&n.id))
            .collect();
        leaves.sort_by(|a, b| b.q.total_cmp(&a.q).then(a.id.cmp(&b.id)));
        leaves
            .into_iter()
            .take(4)
            .filter_map(|n| self.tree.path_from_current(n.id).ok())
            .map(|path| path.into_iter().cloned().collect())
            .collect()
    }

    fn node_fact(&self, id: NodeId) -> Option<NodeFact> {
        let n = self.tree.node(id)?;
        Some(NodeFact {
            id,
            parent: n.parent?,
            p: n.primitive.clone()?,
        })
    }

    fn checker<'a>(&'a self, scene: &'a SceneFacts) -> AnswerChecker<'a> {
        AnswerChecker {
            scene,
            skills: &self.planner.config.skills,
            max_steps: self.steps_left() as usize,
        }
    }

    /// Proposes `k` plans from the current node, merges them, evaluates (tree method) and backs up.
    async fn grow(&mut self, k: u32, suggestion: Option<String>) -> Result<Replan, PlannerError> {
        let plans = self.propose(k, suggestion).await;
        let current = self.tree.current();
        for plan in &plans {
            let report = self.tree.merge_plan(current, plan)?;
            if let Some(cut) = report.cut {
                self.log(LogLevel::Info, format!("proposed plan cut short: {cut}"));
            }
        }
        self.snapshot("proposed");
        let new = self.tree.unevaluated();
        if self.cfg().method == Method::Tree {
            self.evaluate(new).await?;
        } else {
            // The single-plan methods execute a plan as proposed: no evaluator.
            for id in new {
                self.tree.set_evaluation(id, 0.0, true)?;
            }
        }
        self.tree.backup(&self.planner.config.backup);
        self.snapshot("evaluated");
        Ok(if self.tree.select().is_empty() {
            Replan::Empty
        } else {
            Replan::Done
        })
    }

    /// The single-plan methods' replan: forget the rest of the plan, ask for a new one.
    async fn single_replan(&mut self, suggestion: Option<String>) -> Result<Replan, PlannerError> {
        self.tree.prune_pending();
        self.grow(1, suggestion).await
    }

    async fn propose(&mut self, k: u32, suggestion: Option<String>) -> Vec<Vec<Primitive>> {
        let scene = self.scene(LlmRole::Proposer);
        let max_steps = self.steps_left();
        let schema = self.schema(LlmRole::Proposer);
        let rejected = if self.v2() {
            std::mem::take(&mut self.proposal_rejected)
        } else {
            Vec::new()
        };
        let facts = |k: u32| ProposerFacts {
            instruction: self.task.instruction.clone(),
            k,
            max_steps,
            skills: skill_library(&self.task.robot, &self.cfg().skills, self.cfg().prompts),
            scene: scene.clone(),
            failed: self.failed_facts(),
            suggestion: suggestion.clone(),
            rejected: rejected.clone(),
        };
        let check = |ep: &Self, v: &Value, k: u32| {
            let p = check_proposals(v, &ep.checker(&scene), k as usize);
            let complete = !p.plans.is_empty() || p.declined;
            Checked {
                value: p.plans,
                rejected: p.rejected,
                complete,
            }
        };
        if self.model_failure.is_some() {
            return Vec::new();
        }
        if self.cfg().proposal_mode == ProposalMode::Parallel && k > 1 {
            let text = to_json(&facts(1));
            let requests: Vec<ChatRequest> = (0..k)
                .map(|_| {
                    let messages = vec![
                        Message::system(self.system(LlmRole::Proposer)),
                        Message::user(text.clone()),
                    ];
                    self.request(LlmRole::Proposer, messages, schema.clone())
                })
                .collect();
            let planner = self.planner;
            let results =
                futures::future::join_all(requests.iter().map(|r| planner.model.complete(r))).await;
            let mut plans = Vec::new();
            for (request, result) in requests.into_iter().zip(results) {
                match self.record(LlmRole::Proposer, request, result) {
                    Ok(answer) => {
                        let checked = check(self, &answer.json, 1);
                        if !checked.rejected.is_empty() {
                            if let Some(stats) = self.roles.get_mut("proposer") {
                                stats.invalid_answers += 1;
                            }
                            self.remember_rejections(&checked.rejected);
                            let why = checked.rejected.join("; ");
                            self.log(
                                LogLevel::Warning,
                                format!("proposer answer rejected: {why}"),
                            );
                        }
                        plans.extend(checked.value);
                    }
                    Err(e) => self.log(LogLevel::Warning, format!("proposer call failed: {e}")),
                }
            }
            return plans;
        }
        let text = to_json(&facts(k));
        let (plans, rejected) = self
            .ask_checked(LlmRole::Proposer, text, schema, |ep, v| check(ep, v, k))
            .await;
        self.remember_rejections(&rejected);
        plans.unwrap_or_default()
    }

    /// Keeps the latest proposal rejections (at most 6, without repeats) for the next proposal's facts.
    fn remember_rejections(&mut self, rejected: &[String]) {
        for r in rejected {
            // "attempt 2: plan 0: ..." → "plan 0: ...": the attempt number means nothing to a new request.
            let r = r
                .split_once(": ")
                .filter(|(a, _)| a.starts_with("attempt "))
                .map_or(r.as_str(), |(_, r)| r);
            let r: String = r.chars().take(300).collect();
            if !self.proposal_rejected.contains(&r) {
                self.proposal_rejected.push(r);
            }
        }
        let n = self.proposal_rejected.len();
        if n > 6 {
            self.proposal_rejected.drain(..n - 6);
        }
    }

    /// Rates `ids` in one request and prunes the non-executable ones.
    async fn evaluate(&mut self, ids: Vec<NodeId>) -> Result<(), PlannerError> {
        if ids.is_empty() {
            return Ok(());
        }
        let current = self.tree.current();
        let mut shown = BTreeSet::new();
        for &id in &ids {
            let mut at = id;
            while at != current && shown.insert(at) {
                match self.tree.node(at).and_then(|n| n.parent) {
                    Some(p) => at = p,
                    None => break,
                }
            }
        }
        let nodes: Vec<NodeFact> = shown.iter().filter_map(|id| self.node_fact(*id)).collect();
        let scene = self.scene(LlmRole::Evaluator);
        let schema = self.schema(LlmRole::Evaluator);
        let text = to_json(&EvaluatorFacts {
            scene,
            current,
            nodes,
            rate: ids.clone(),
            steps_left: self.v2().then(|| self.steps_left()),
        });
        let asked = ids.clone();
        let ratings = self
            .ask_checked(LlmRole::Evaluator, text, schema, |_, v| {
                let r = check_ratings(v, &asked);
                let mut rejected = r.rejected;
                if !r.missing.is_empty() {
                    let missing: Vec<String> =
                        r.missing.iter().map(|id| id.0.to_string()).collect();
                    rejected.push(format!("nodes {} not rated", missing.join(", ")));
                }
                Checked {
                    complete: r.missing.is_empty(),
                    value: r.ratings,
                    rejected,
                }
            })
            .await
            .0
            .unwrap_or_default();
        let mut defaulted = Vec::new();
        for id in ids {
            let (r, executable) = match ratings.get(&id) {
                Some(&rating) => rating,
                None => {
                    defaulted.push(id.to_string());
                    (
                        self.tree
                            .node(id)
                            .and_then(|n| n.primitive.as_ref())
                            .map_or(0.0, prior_reward),
                        true,
                    )
                }
            };
            self.tree.set_evaluation(id, r, executable)?;
        }
        if !defaulted.is_empty() {
            let list = defaulted.join(", ");
            self.log(
                LogLevel::Warning,
                format!("evaluator gave no rating for {list}: prior reward, assumed executable"),
            );
        }
        Ok(())
    }

    /// The advisor's decision after a step (or the obvious one without a call when nothing happened).
    async fn advise(&mut self, outcome: &SkillOutcome) -> AdvisorDecision {
        let step = self.executed;
        let (new_objects, revised) = self
            .obs
            .as_ref()
            .map(|o| (o.new_objects.clone(), o.revised_objects.clone()))
            .unwrap_or_default();
        let decision = if outcome.is_success()
            && new_objects.is_empty()
            && revised.is_empty()
            && !self.cfg().advise_every_step
        {
            AdvisorDecision {
                step,
                cognition: Cognition::None,
                replan: false,
                suggestion: "not asked: the step succeeded and nothing new was observed".into(),
            }
        } else {
            let Some(last) = self.last.clone() else {
                return AdvisorDecision {
                    step,
                    cognition: Cognition::None,
                    replan: false,
                    suggestion: String::new(),
                };
            };
            let plan: Vec<Primitive> = self
                .tree
                .select()
                .iter()
                .filter_map(|id| self.tree.node(*id)?.primitive.clone())
                .collect();
            let scene = self.scene(LlmRole::Advisor);
            let schema = self.schema(LlmRole::Advisor);
            let alternatives = if self.v2() {
                self.alternatives()
            } else {
                Vec::new()
            };
            let facts = AdvisorFacts {
                scene,
                last,
                new_objects: new_objects.clone(),
                revised: revised.clone(),
                plan,
                steps_left: self.steps_left(),
                alternatives,
            };
            let text = to_json(&facts);
            let advice = self
                .ask_checked(LlmRole::Advisor, text, schema, |_, v| {
                    match check_advice(v) {
                        Ok(a) => Checked {
                            value: Some(a),
                            rejected: Vec::new(),
                            complete: true,
                        },
                        Err(e) => Checked {
                            value: None,
                            rejected: vec![e],
                            complete: false,
                        },
                    }
                })
                .await
                .0
                .flatten();
            match advice {
                Some(a) => AdvisorDecision {
                    step,
                    cognition: a.cognition,
                    replan: a.replan,
                    suggestion: a.suggestion,
                },
                None => {
                    // Fallback: the cognition the facts show, and replan on anything but "none".
                    let cognition = if !outcome.is_success() {
                        Cognition::Failure
                    } else if !new_objects.is_empty() {
                        Cognition::NewObject
                    } else if !revised.is_empty() {
                        Cognition::Revaluation
                    } else {
                        Cognition::None
                    };
                    self.log(
                        LogLevel::Warning,
                        "advisor gave no usable answer: decided by rule".into(),
                    );
                    AdvisorDecision {
                        step,
                        cognition,
                        replan: cognition != Cognition::None,
                        suggestion: "fallback rule: replan on any new cognition".into(),
                    }
                }
            }
        };
        self.emit(EpisodeEvent::Advice(decision.clone()));
        decision
    }

    /// The arborist's edit from the advisor's suggestion, then evaluation of what it added, and backup.
    async fn arborist(&mut self, suggestion: &str) -> Result<(), PlannerError> {
        let Some(last) = self.last.clone() else {
            return Ok(());
        };
        let scene = self.scene(LlmRole::Arborist);
        let current = self.tree.current();
        let nodes: Vec<NodeFact> = self
            .tree
            .pending()
            .iter()
            .filter_map(|n| self.node_fact(n.id))
            .collect();
        let k = self.cfg().k;
        let schema = self.schema(LlmRole::Arborist);
        let facts = ArboristFacts {
            scene: scene.clone(),
            last,
            suggestion: suggestion.to_owned(),
            current,
            nodes,
            skeleton: self.tree.select(),
            k,
            max_steps: self.steps_left(),
            failed: self.failed_facts(),
        };
        let text = to_json(&facts);
        let (edit, rejected) = self
            .ask_checked(LlmRole::Arborist, text, schema, |ep, v| {
                let edit = check_edit(v, &ep.tree, &ep.checker(&scene), k as usize);
                let complete =
                    edit.rejected.is_empty() || !(edit.prune.is_empty() && edit.add.is_empty());
                let rejected = edit.rejected.clone();
                Checked {
                    value: edit,
                    rejected,
                    complete,
                }
            })
            .await;
        let Some(mut edit) = edit else {
            self.log(
                LogLevel::Warning,
                "arborist gave no usable answer: tree left as it was".into(),
            );
            self.emit(EpisodeEvent::Arborist(ArboristEdit {
                prune: Vec::new(),
                add: Vec::new(),
                rejected,
            }));
            return Ok(());
        };
        // Report what every attempt had rejected, not only the last one.
        edit.rejected = rejected;
        for id in edit.prune.clone() {
            if let Err(e) = self.tree.prune(id) {
                edit.rejected.push(format!("prune {id}: {e}"));
            }
        }
        for branch in &edit.add {
            match self.tree.merge_plan(branch.parent, &branch.primitives) {
                Ok(report) => {
                    if let Some(cut) = report.cut {
                        edit.rejected
                            .push(format!("branch under {}: cut short: {cut}", branch.parent));
                    }
                }
                Err(e) => edit
                    .rejected
                    .push(format!("branch under {}: {e}", branch.parent)),
            }
        }
        self.emit(EpisodeEvent::Arborist(edit));
        let new = self.tree.unevaluated();
        self.evaluate(new).await?;
        self.tree.backup(&self.planner.config.backup);
        self.snapshot("arborist");
        Ok(())
    }
}

/// Compact JSON of a facts block. Serializing these plain structs cannot fail; an empty object stands in
/// if it ever did, and the model's answer is then rejected by validation like any other bad answer.
fn to_json<T: Serialize>(facts: &T) -> String {
    serde_json::to_string(facts).unwrap_or_else(|_| "{}".to_owned())
}
