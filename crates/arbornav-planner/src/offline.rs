//! The offline planning backend: a symbolic stand-in for a language model.
//!
//! [`OfflineModel`] implements [`ChatModel`], so the planner cannot tell it from a remote model. It reads the
//! JSON facts block of each prompt (and nothing else: it never sees a simulator or ground truth), rebuilds a
//! belief [`SceneModel`] from it (untried boxes assumed movable, estimated sizes at face value), and answers
//! each role with real JSON text whose tokens are counted with the GPT-4o tokenizer, so cost accounting is
//! the same as for a remote model.
//!
//! * **proposer**: the shortest plans of [`shortest_plans`] on the belief; the best one first, then K − 1
//!   sampled (seeded by the request's `seed`) among the near-best, so the K proposals differ but the first
//!   guess is always the obvious one. When no plan reaches the goal on the belief: on a top, a walk within
//!   it that opens the next climb; a stair just over the climb limit at the estimates makes it look at its
//!   uncertain boxes from closer; otherwise it explores: walks beside the goal (pushing one box out of the
//!   way first if needed) and walks that end facing the cells no observation has covered (`unseen_m`),
//!   rated alike by what they reveal per second. When none of those would show anything new and the
//!   search ran out of budget, it searches again with five times the budget.
//! * **evaluator**: r(n) = progress − difficulty (push 0.25, climb 0.1, walk 0.05, plus 0.01 per second the
//!   primitive takes in the belief model; a climb earns 0.3 × its rise / goal height), and executable =
//!   [`SceneModel::check`] in the belief state the node's ancestors leave.
//! * **advisor**: the three cognitions as rules: a failed step → failure, replan; a new object → replan if a
//!   plan using it is shorter than the rest of the current plan (or the current plan no longer works);
//!   revised objects → revaluation, replan if the rest of the plan became infeasible on the belief.
//! * **arborist**: prunes every pending node that is infeasible on the belief state its path leaves (an
//!   immovable box prunes every push of it), and adds the new best plans from the current node.
//!
//! It is not a language model: it does not read the instruction's words, and it plans only with the
//! candidate primitives of [`shortest_plans`]. It exists so that the whole system runs offline and
//! deterministically, and as a strong, cheap baseline for the planner's machinery.
//!
//! [`shortest_plans`]: arbornav_rules::shortest_plans
//!
//! It stays one file (about 1,150 lines before its tests): the four roles' answers are one belief model
//! and one set of helpers (exploration, clearing plans, ratings from the same search), and a change to how
//! the proposer explores must be read against how the evaluator rates the same steps.

use crate::facts::CellRule;
use crate::facts::{
    AdvisorFacts, ArboristFacts, EvaluatorFacts, FailedFact, ObjectFacts, ProposerFacts, SceneFacts,
};
use crate::looks::{LOOK_MIN_CELLS, LOOK_OVERHEAD_S, grid_points, look_walks, revealed, weighted};
use arbornav_core::{FailureReason, ObjectId, Primitive, Side, SkillKind, Target, Vec2};
use arbornav_llm::{
    BackendInfo, ChatModel, ChatRequest, ChatResponse, LlmError, Role, counted_usage,
};
use arbornav_rules::{
    Plan, SceneModel, SearchBudget, SearchLimits, SearchStop, candidate_primitives,
    shortest_plans_within,
};
use arbornav_trace::LlmRole;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use std::collections::{BTreeMap, BTreeSet};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// The model id the offline backend reports.
pub const OFFLINE_MODEL_ID: &str = "arbornav-offline";

/// The offline planning backend. See the [module docs](self) for what it does and does not do.
#[derive(Clone, Debug)]
pub struct OfflineModel {
    token_model: String,
    limits: SearchLimits,
    count_schema_tokens: bool,
    /// Search results by belief state (the search is a pure function of it), shared by clones: the same
    /// belief recurs across roles of one step and across episodes of one scenario.
    cache: Arc<Mutex<SearchCache>>,
}

/// Most states the proposer's search expands when nothing is left to explore ([`SearchLimits::max_expansions`]
/// is 600 otherwise): five times the budget, spent only where a walk would show nothing new.
const DEEP_SEARCH_EXPANSIONS: usize = 3_000;

/// Most primitives one search evaluates (walks and pushes, about 2–3 µs each on this project's 2-core
/// machine: 0.2–0.3 s), the deep search's too. In a field of a hundred boxes a state has thousands of pushes:
/// unbounded, the 600 expansions of a search that found nothing took 6.3 million evaluations and 9.5 s, three
/// times in one episode of `l5-s2026-018` (28 of its 29 s). On one run of the suite's labelled scenes 4 of
/// the 213 searches that found a plan took more (the 95th percentile took 35 000), and the searches stopped
/// early took 98 % of all search time.
const SEARCH_BUDGET: SearchBudget = SearchBudget {
    max_evaluations: Some(400_000),
    time_limit: None,
};

/// The deep search's budget: as much evaluation as a plain search, for the states a plain search's 600
/// expansions did not reach on a scene where states have few primitives. A plain search that stopped on
/// this budget has evaluated what the deep one would (it expands the same states in the same order), so
/// the deep search runs only after a plain search stopped on its expansions with evaluations to spare.
const DEEP_SEARCH_BUDGET: SearchBudget = SearchBudget {
    max_evaluations: Some(100_000),
    time_limit: None,
};

/// The budget of the search that asks whether a stair is there if the robot climbed a little higher
/// ([`OfflineModel::hopeful_boxes`]): it only chooses which boxes to look at from closer (a primitive at
/// most), and it runs after every plain search that found nothing. On one run of the suite's labelled
/// scenes (full method, perfect controller) the 19 of its 117 searches that found a stair took at most
/// 90 000 evaluations, and the 98 that found nothing took 7.2 s, a third of the run's search time, most
/// of them on the full budget.
const HOPEFUL_SEARCH_BUDGET: SearchBudget = SearchBudget {
    max_evaluations: Some(150_000),
    time_limit: None,
};

/// Search results by the JSON of (belief, goal, limits, budget).
type SearchCache = BTreeMap<String, Searched>;

/// What one search found: the plans, what stopped it early (`None`: it was complete, so an empty list
/// proves there is no plan within the limits), and how many primitives it evaluated.
#[derive(Clone, Debug)]
struct Searched {
    plans: Vec<Plan>,
    stopped: Option<SearchStop>,
    evaluations: u64,
}

impl Searched {
    /// Whether the deep search would get further than this plain one: it stopped on its expansions with
    /// evaluations to spare under [`DEEP_SEARCH_BUDGET`] (both expand the same states in the same order).
    fn deeper(&self) -> bool {
        self.stopped == Some(SearchStop::Expansions)
            && DEEP_SEARCH_BUDGET
                .max_evaluations
                .is_none_or(|most| self.evaluations < most)
    }
}

/// Most belief states whose search results are kept; the cache is emptied when it is full.
const SEARCH_CACHE_ENTRIES: usize = 4096;

/// How much higher than it can the robot is assumed to climb when the offline backend asks whether a stair
/// would be there if the estimates were a little off ([`OfflineModel::hopeful_boxes`]), metres: about two
/// standard deviations of a rise between two heights each estimated from about 2 m (a height is within
/// ±(0.5 cm + 0.6 cm per metre) at one standard deviation).
const HOPEFUL_CLIMB_M: f64 = 0.05;

/// How many standard deviations of its rise a climb of a hopeful stair may be over the limit
/// ([`OfflineModel::hopeful_boxes`]): one deviation over, the rise is within the limit with a chance of
/// about 16 %. (On the 15 episodes of five suite scenes where the bounds disagree, half a deviation
/// reached the goal in 7, one in 11, two in 13; but two made S3's plans longer, the full method's 4.8
/// primitives 5.2.)
const HOPEFUL_DEVIATIONS: f64 = 1.0;

/// How far over the robot's climb limit an estimated rise may be and still be planned as a climb, metres:
/// about one standard deviation of a height estimated from nearby (0.5 cm + 0.6 cm per metre: 0.8 cm at
/// 0.5 m, 1.1 cm at 1 m). The executor climbs on the real heights, so such a climb either works or fails
/// with the robot still on its level; planned around as impossible, a box at the limit that happened to
/// look a centimetre higher was never used (`l2-s2026-013`: a 0.25 m box estimated 0.26 m from 0.3 m away,
/// the only first step; `l2-s2026-035`: a 0.24 m box estimated 0.21 m below a 0.47 m one). One run of the
/// suite, perfect controller: 2 cm reached the goal in 3 fewer episodes than 1 cm.
const CLIMB_TOLERANCE_M: f64 = 0.01;

/// How many standard deviations of its estimate a climb's rise must be within the limit for the climb to
/// count as sure ([`surest`]): beyond it, plans are not told apart by their margins. Half a deviation: the
/// rise is then over the limit with a chance of about 30 % or less. With one deviation, S4 (seed 8) took a
/// plan pushing two boxes of unknown movability over one pushing one box with 0.9 deviations to spare on its
/// first climb, and one box was immovable (7 primitives instead of 5).
const SURE_CLIMB_DEVIATIONS: f64 = 0.5;

/// The share of the surest plan's chance that another plan's must reach to be offered too ([`surest`]).
const SURE_CHANCE_BAND: f64 = 0.9;

/// The smallest standard deviation a rise's estimate is taken to have ([`surest`]), metres: a height
/// estimated from nearby is within about 0.8 cm.
const MIN_RISE_SIGMA_M: f64 = 0.008;

/// How far inside a top's edge a walk on it ends, metres ([`OfflineModel::walk_on_top`]).
const TOP_EDGE_M: f64 = 0.05;

/// How much shorter the robot's reach is in the belief plans are searched on, metres (see
/// [`OfflineModel::planning`]): about two standard deviations of a position estimate from nearby.
const PLAN_REACH_MARGIN_M: f64 = 0.1;

impl Default for OfflineModel {
    fn default() -> Self {
        Self::new()
    }
}

impl OfflineModel {
    /// Counts tokens as GPT-4o (o200k_base) would, schema included, and searches plans of up to 10
    /// primitives with one primitive of slack for alternatives.
    pub fn new() -> Self {
        Self {
            token_model: arbornav_llm::DEFAULT_PRICING_MODEL.to_owned(),
            limits: SearchLimits {
                max_len: 10,
                max_plans: 8,
                max_expansions: 600,
                slack_len: 0,
            },
            count_schema_tokens: true,
            cache: Arc::default(),
        }
    }

    /// Counts tokens with the tokenizer of `model` instead.
    pub fn with_token_model(mut self, model: impl Into<String>) -> Self {
        self.token_model = model.into();
        self
    }

    /// Replaces the search limits (plan length is further capped by each prompt's `max_steps`).
    pub fn with_search_limits(mut self, limits: SearchLimits) -> Self {
        self.limits = limits;
        self
    }

    /// Whether the answer schema's tokens count as prompt tokens (they do with OpenAI's structured output,
    /// which puts the schema into the prompt). On by default.
    pub fn with_schema_tokens(mut self, on: bool) -> Self {
        self.count_schema_tokens = on;
        self
    }

    /// Answers one request: the JSON answer for the role named by the request's schema.
    pub fn answer(&self, request: &ChatRequest) -> Result<Value, LlmError> {
        let name = request
            .schema
            .as_ref()
            .map(|s| s.name.as_str())
            .unwrap_or_default();
        let role = LlmRole::from_name(name).ok_or_else(|| {
            LlmError::Other(format!(
                "offline backend: unknown role {name:?} (schema name must be a planner role)"
            ))
        })?;
        let facts = request
            .messages
            .iter()
            .find(|m| m.role == Role::User)
            .map(|m| m.content.as_str())
            .ok_or_else(|| {
                LlmError::Other("offline backend: the request has no user message".into())
            })?;
        let bad = |e: serde_json::Error| {
            LlmError::Other(format!(
                "offline backend: cannot read the {role} facts: {e}"
            ))
        };
        let mut rng = ChaCha8Rng::seed_from_u64(request.seed.unwrap_or(0));
        let schema = request.schema.as_ref().map(|s| &s.schema);
        // The evaluator's scale is read from its schema, as a model reads it: r ≤ 0 means costs.
        let costs = schema
            .and_then(|s| s.pointer("/properties/nodes/items/properties/r/maximum"))
            .and_then(Value::as_f64)
            .is_some_and(|m| m <= 0.0);
        // How the facts' unseen cells were computed: prompts v4 and later count a cell seen when all of
        // it was covered, earlier prompts when its centre was; what a look reveals is counted by the same
        // rule.
        let rule = match request.prompt_version.as_deref() {
            Some("v1" | "v2" | "v3") | None => CellRule::Centre,
            Some(_) => CellRule::Whole,
        };
        let mut answer = match role {
            LlmRole::Proposer => {
                self.propose(&serde_json::from_str(facts).map_err(bad)?, &mut rng, rule)
            }
            LlmRole::Evaluator => evaluate(&serde_json::from_str(facts).map_err(bad)?, costs),
            LlmRole::Advisor => self.advise(&serde_json::from_str(facts).map_err(bad)?),
            LlmRole::Arborist => {
                self.edit(&serde_json::from_str(facts).map_err(bad)?, &mut rng, rule)
            }
        };
        let wants_reasoning = schema
            .and_then(|s| s.get("required"))
            .and_then(Value::as_array)
            .is_some_and(|r| r.iter().any(|f| f == crate::REASONING_FIELD));
        if wants_reasoning && let Some(obj) = answer.as_object_mut() {
            obj.insert(
                crate::REASONING_FIELD.into(),
                Value::from(reasoning(role, obj)),
            );
        }
        Ok(answer)
    }

    fn belief(scene: &SceneFacts, max_steps: u32) -> SceneModel {
        Self::tolerant(SceneModel::from_observation(
            &scene.to_task(max_steps),
            &scene.to_observation(),
        ))
    }

    /// The belief with the climb limit [`CLIMB_TOLERANCE_M`] higher: a rise estimated just over the limit
    /// is tried (the executor climbs on the real heights), not planned around as impossible.
    fn tolerant(mut belief: SceneModel) -> SceneModel {
        belief.robot_spec.max_climb_m += CLIMB_TOLERANCE_M;
        belief
    }

    /// The belief, made more cautious by what failed from here: each walk or push that found no way
    /// (unreachable, or a walk blocked) means free space is smaller than estimated, so the robot's clearance
    /// grows by 5 cm (at most 15 cm).
    fn cautious_belief(
        scene: &SceneFacts,
        max_steps: u32,
        failed: &[FailedFact],
        bans: Bans,
    ) -> SceneModel {
        let mut task = scene.to_task(max_steps);
        let n = failed
            .iter()
            .filter(|f| {
                f.here
                    && (f.why == FailureReason::Unreachable
                        || (f.why == FailureReason::Blocked
                            && f.primitive.skill() == SkillKind::WalkTo))
            })
            .count()
            .min(3);
        task.robot.width_m += 0.1 * n as f64;
        let mut model =
            Self::tolerant(SceneModel::from_observation(&task, &scene.to_observation()));
        // A box that could not be pushed from here is not pushed again from here (see `is_banned`): the
        // search must know, or its few best plans may all push it.
        for o in &mut model.objects {
            let probe = Primitive::push_to(o.id.clone(), Target::point(0.0, 0.0));
            if is_banned_by(&probe, failed, bans) {
                o.movable = false;
            }
        }
        model
    }

    /// The belief plans are searched on: as `belief`, with the robot's reach [`PLAN_REACH_MARGIN_M`]
    /// shorter, so that no plan climbs from a box whose estimated distance to the next top is just inside
    /// the reach (a revised estimate then refutes the last climb with the robot already on the box).
    /// Plans already in the tree are checked on the belief itself, and it is searched too when this
    /// finds nothing.
    fn planning(mut belief: SceneModel) -> SceneModel {
        belief.robot_spec.reach_m = (belief.robot_spec.reach_m - PLAN_REACH_MARGIN_M).max(0.0);
        belief
    }

    fn limits(&self, max_steps: u32) -> SearchLimits {
        SearchLimits {
            max_len: self.limits.max_len.min(max_steps as usize),
            ..self.limits.clone()
        }
    }

    /// `shortest_plans` on the belief, memoized.
    fn search(&self, belief: &SceneModel, goal: &ObjectId, max_steps: u32) -> Vec<Plan> {
        self.search_with(belief, goal, &self.limits(max_steps), &SEARCH_BUDGET)
            .plans
    }

    /// `shortest_plans_within` on the belief with these limits and budget, memoized.
    fn search_with(
        &self,
        belief: &SceneModel,
        goal: &ObjectId,
        limits: &SearchLimits,
        budget: &SearchBudget,
    ) -> Searched {
        let key = serde_json::to_string(&(belief, goal, limits, budget)).unwrap_or_default();
        let lock = |c: &Mutex<SearchCache>| {
            // A poisoned cache only means another episode panicked mid-insert: the data is still plain.
            c.lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .get(&key)
                .cloned()
        };
        if !key.is_empty()
            && let Some(hit) = lock(&self.cache)
        {
            return hit;
        }
        let result = shortest_plans_within(belief, goal, limits, budget);
        let found = Searched {
            plans: result.plans,
            stopped: result.stopped,
            evaluations: result.evaluations,
        };
        if !key.is_empty() {
            let mut c = self
                .cache
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            if c.len() >= SEARCH_CACHE_ENTRIES {
                c.clear();
            }
            c.insert(key, found.clone());
        }
        found
    }

    /// A plan that starts with a walk within the top the robot stands on, towards an object higher than it
    /// (nearest first), and goes on as the search from there finds it; `None` on the ground or when no such
    /// walk opens a plan. The skill rules put a climbing robot at the top's centre, and plans are searched
    /// from there; a real body stops where it stops (in physics, 0.2 m off the centre of a box that a jammed
    /// push had left 0.2 m short of the platform), and from there the climb the plan needs is out of reach.
    ///
    /// A plan whose later steps failed from here is no such plan: walking within the top changes where the
    /// robot stands, not how high it is, and a climb refused as too high from here was tried again after a
    /// walk of 0.34 m on the same box (`l1-s2026-006`), a primitive lost twice.
    fn walk_on_top(
        &self,
        belief: &SceneModel,
        goal: &ObjectId,
        max_steps: u32,
        failed: &[FailedFact],
        allowed: &dyn Fn(&Plan) -> bool,
    ) -> Option<Plan> {
        let on = belief.robot.standing_on.as_ref()?;
        let top = belief.object(on)?;
        let inner = top.footprint.inflate(-TOP_EDGE_M);
        let here = belief.robot.position_m.xy();
        let mut higher: Vec<(f64, &ObjectId, Vec2)> = belief
            .objects
            .iter()
            .filter(|o| {
                &o.id != on
                    && o.kind != arbornav_core::ObjectKind::Wall
                    && o.top_m() > top.top_m() + 0.02
            })
            .map(|o| {
                let c = o.center();
                let to = Vec2::new(
                    c.x.clamp(inner.min.x, inner.max.x),
                    c.y.clamp(inner.min.y, inner.max.y),
                );
                (o.footprint.distance_to_point(here), &o.id, to)
            })
            .filter(|(_, _, to)| to.distance(here) >= 0.05)
            .collect();
        higher.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(b.1)));
        higher.into_iter().find_map(|(_, _, to)| {
            let walk = Primitive::walk_to(Target::point(to.x, to.y)).normalized();
            let mut m = belief.clone();
            let e = m.apply(&walk).ok()?;
            let rest = self
                .search(&m, goal, max_steps.saturating_sub(1))
                .into_iter()
                .find(|r| !r.primitives.iter().any(|p| is_banned(p, failed)))?;
            let plan = Plan {
                cost_s: e.duration_s + rest.cost_s,
                primitives: std::iter::once(walk).chain(rest.primitives).collect(),
            };
            allowed(&plan).then_some(plan)
        })
    }

    /// The `uncertain` boxes at either end of the climbs over the limit (in their order) of a plan that
    /// would reach the goal if the robot climbed [`HOPEFUL_CLIMB_M`] higher: a stair whose rises are just
    /// over the limit at the estimates, which a closer look may show to be within it (or refute). Looking
    /// at them from closer is then the exploring step: without it, the robot walked on to see more with
    /// such a stair in view, and the next box whose estimate from afar made a stair was pushed and climbed
    /// without a closer look.
    ///
    /// Empty on a top, when nothing is uncertain, when one of those climbs is over by more than
    /// [`HOPEFUL_DEVIATIONS`] standard deviations of its rise (`sigma_m` of the facts), or when none has an
    /// uncertain end: a box the plan only pushes out of the way is no reason to look closer, nor one much
    /// too high (with any rise within [`HOPEFUL_CLIMB_M`] allowed, in S3, step-based, seed 0, the robot
    /// looked closer at a 0.30 m box 3.7 m away before pushing the other one aside: a primitive lost).
    fn hopeful_boxes(
        &self,
        belief: &SceneModel,
        facts: &[ObjectFacts],
        goal: &ObjectId,
        max_steps: u32,
        uncertain: &[ObjectId],
        allowed: &dyn Fn(&Plan) -> bool,
    ) -> Vec<ObjectId> {
        if uncertain.is_empty() || belief.robot.standing_on.is_some() {
            return Vec::new();
        }
        let mut hope = Self::planning(belief.clone());
        hope.robot_spec.max_climb_m += HOPEFUL_CLIMB_M;
        let Some(plan) = self
            .search_with(&hope, goal, &self.limits(max_steps), &HOPEFUL_SEARCH_BUDGET)
            .plans
            .into_iter()
            .find(|p| allowed(p))
        else {
            return Vec::new();
        };
        // The climbs of that plan over the real limit, and the uncertain objects at either end of them. Each
        // must be over by at most HOPEFUL_DEVIATIONS standard deviations of its rise (the two heights'
        // estimates together): a stair that needs a rise much lower than it looks is not worth a primitive.
        let sigma = |id: &ObjectId| {
            facts
                .iter()
                .find(|o| &o.id == id)
                .map_or(0.0, |o| o.sigma_m)
        };
        let limit = belief.robot_spec.max_climb_m + 1e-9;
        let mut used: Vec<ObjectId> = Vec::new();
        let mut m = hope;
        for p in &plan.primitives {
            if let Primitive::ClimbOnto { object } = p
                && let Some(o) = m.object(object)
                && o.top_m() - m.robot.position_m.z > limit
            {
                let from = m.robot.standing_on.clone();
                let from_sigma = from.as_ref().map_or(0.0, sigma);
                let deviation = (from_sigma.powi(2) + sigma(object).powi(2)).sqrt();
                if o.top_m() - m.robot.position_m.z - limit > HOPEFUL_DEVIATIONS * deviation {
                    return Vec::new();
                }
                for id in std::iter::once(object).chain(from.as_ref()) {
                    if uncertain.contains(id) && !used.contains(id) {
                        used.push(id.clone());
                    }
                }
            }
            if m.apply(p).is_err() {
                break;
            }
        }
        used
    }

    /// `found` (plans on `belief`, best first) without those that may strand the robot on a box, when
    /// there are others: a plan strands it when a climb after its first climbs from a top with a rise over
    /// the robot's limit, within [`CLIMB_TOLERANCE_M`] only. Trying such a rise from the ground costs a
    /// primitive at most; from a box the robot climbed for it, a refusal leaves it on that box with no way
    /// down (`l2-s2026-011`: 0.16 m below 0.43 m, estimated 0.258 m; every run stranded). When every plan
    /// found is such, the search runs again with the limit itself, and its plans serve if it finds any.
    fn without_stranding(
        &self,
        belief: &SceneModel,
        goal: &ObjectId,
        max_steps: u32,
        found: Vec<Plan>,
        allowed: &dyn Fn(&Plan) -> bool,
    ) -> Vec<Plan> {
        let limit = belief.robot_spec.max_climb_m - CLIMB_TOLERANCE_M;
        let strands = |plan: &Plan| {
            let mut m = belief.clone();
            let mut climbs = 0;
            for p in &plan.primitives {
                if let Primitive::ClimbOnto { object } = p {
                    let over = m
                        .object(object)
                        .is_some_and(|o| o.top_m() - m.robot.position_m.z > limit + 1e-9);
                    if climbs > 0 && m.robot.standing_on.is_some() && over {
                        return true;
                    }
                    climbs += 1;
                }
                if m.apply(p).is_err() {
                    return false;
                }
            }
            false
        };
        if !found.iter().any(strands) {
            return found;
        }
        let safe: Vec<Plan> = found.iter().filter(|p| !strands(p)).cloned().collect();
        if !safe.is_empty() {
            return safe;
        }
        let mut strict = belief.clone();
        strict.robot_spec.max_climb_m = limit;
        let again: Vec<Plan> = self
            .search_with(&strict, goal, &self.limits(max_steps), &SEARCH_BUDGET)
            .plans
            .into_iter()
            .filter(|p| allowed(p))
            .collect();
        if again.is_empty() { found } else { again }
    }

    /// Plans from the belief's current state that reach the goal, best first (none: the search found none
    /// within its budget): the searches of [`Self::plans`] without its exploring fallbacks.
    fn reaching_plans(
        &self,
        belief: &SceneModel,
        scene: &SceneFacts,
        max_steps: u32,
        failed: &[FailedFact],
        bans: Bans,
    ) -> Vec<Plan> {
        let goal = &scene.goal;
        let allowed = |p: &Plan| allowed_first(p, failed, bans);
        // With a margin on the reach; on the belief itself too when that finds nothing and the robot stands
        // on a box already (a little farther from the next top than the margin allows, it must still climb
        // on; from the ground, a second search would double the cost of every exploring step).
        let plain = belief.robot.standing_on.is_some().then_some(belief);
        let searched = [Self::planning(belief.clone())];
        let searched: Vec<&SceneModel> = searched.iter().chain(plain).collect();
        // The beliefs whose search stopped on its expansions with evaluations to spare: a deeper search may
        // still find a plan there.
        let mut cut_short: Vec<&SceneModel> = Vec::new();
        for b in &searched {
            let searched = self.search_with(b, goal, &self.limits(max_steps), &SEARCH_BUDGET);
            let deeper = searched.deeper();
            let found: Vec<Plan> = searched.plans.into_iter().filter(allowed).collect();
            if !found.is_empty() {
                let found = self.without_stranding(b, goal, max_steps, found, &allowed);
                return surest(belief, &scene.objects, found);
            }
            if deeper {
                cut_short.push(b);
            }
        }
        // On a top from which no plan leaves (the body stopped short of where the climb would have put it, or
        // a push left the box farther from the next top than planned): walk within the top towards a higher
        // object first.
        if let Some(plan) = self.walk_on_top(belief, goal, max_steps, failed, &allowed) {
            return vec![plan];
        }
        // The search ran out of budget before it proved there is no plan: search longer before exploring
        // (in physics, `l1-s2026-035`: once the push the rules had planned proved impossible, the
        // five-primitive plan took 777 expansions, and the robot walked between two sides of the platform
        // until its primitives ran out; `l2-s2026-037`: a stair of three pushes, every box in view, and the
        // robot walked to look at unseen cells instead).
        if !cut_short.is_empty() {
            let deep = SearchLimits {
                max_expansions: DEEP_SEARCH_EXPANSIONS,
                ..self.limits(max_steps)
            };
            for b in cut_short {
                let found: Vec<Plan> = self
                    .search_with(b, goal, &deep, &DEEP_SEARCH_BUDGET)
                    .plans
                    .into_iter()
                    .filter(allowed)
                    .collect();
                if !found.is_empty() {
                    return surest(belief, &scene.objects, found);
                }
            }
        }
        Vec::new()
    }

    /// Plans from the belief's current state, best first; exploration plans if none reaches the goal.
    fn plans(
        &self,
        belief: &SceneModel,
        scene: &SceneFacts,
        max_steps: u32,
        failed: &[FailedFact],
        rule: CellRule,
        bans: Bans,
    ) -> Vec<Plan> {
        let found = self.reaching_plans(belief, scene, max_steps, failed, bans);
        if !found.is_empty() {
            return found;
        }
        let goal = &scene.goal;
        let allowed = |p: &Plan| allowed_first(p, failed, bans);
        // Boxes whose estimates are uncertain, nearest first: looking at them from closer may reveal a stair.
        let here = belief.robot.position_m.xy();
        let mut uncertain: Vec<(f64, ObjectId)> = scene
            .objects
            .iter()
            .filter(|o| {
                o.kind == arbornav_core::ObjectKind::Box
                    && o.sigma_m >= 0.02
                    && o.movable != Some(arbornav_core::Movability::Immovable)
                    && !is_banned_object(&o.id, failed)
            })
            .map(|o| (Vec2::new(o.at_m[0], o.at_m[1]).distance(here), o.id.clone()))
            .filter(|(d, _)| *d > 1.5)
            .collect();
        uncertain.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
        let mut uncertain: Vec<ObjectId> = uncertain.into_iter().map(|(_, id)| id).collect();
        // Would a stair be there if the estimates were a little off? Then its uncertain boxes come first, and
        // looking at them from closer is the exploring step.
        let hopeful = self.hopeful_boxes(
            belief,
            &scene.objects,
            goal,
            max_steps,
            &uncertain,
            &allowed,
        );
        if !hopeful.is_empty() {
            uncertain.retain(|u| !hopeful.contains(u));
            uncertain.splice(0..0, hopeful.iter().cloned());
        }
        let unseen: Vec<Vec2> = scene
            .unseen_m
            .iter()
            .map(|c| Vec2::new(c[0], c[1]))
            .collect();
        let fits = |p: &Plan| allowed(p) && p.len() <= max_steps as usize;
        explore(
            belief,
            goal,
            &uncertain,
            !hopeful.is_empty(),
            &unseen,
            &fits,
            rule,
        )
    }

    fn propose(&self, f: &ProposerFacts, rng: &mut ChaCha8Rng, rule: CellRule) -> Value {
        // With nothing to offer under every ban, only what failed itself stays banned: a push that was
        // blocked from here bars every push of that box from here, and with the box in the only gap and its
        // one push blocked at the target (`l2-s2026-011`) the robot gave up with seven primitives left.
        let mut plans = self.offered(f, rule, Bans::All);
        if plans.is_empty() {
            plans = self.offered(f, rule, Bans::Failed);
        }
        let chosen = pick(&plans, f.k as usize, rng);
        json!({"plans": chosen.iter().map(|p| json!({"steps": p.primitives})).collect::<Vec<_>>()})
    }

    /// The plans the proposer may offer under `bans`, best first.
    fn offered(&self, f: &ProposerFacts, rule: CellRule, bans: Bans) -> Vec<Plan> {
        let belief = Self::cautious_belief(&f.scene, f.max_steps, &f.failed, bans);
        // The tree holds each primitive in its normal form (metric targets on the 5 cm grid), and that is
        // what the evaluator rates and the executor runs: a plan is offered only if that form still works
        // on the belief (checked for the first few, those `pick` draws from). A look point 2 cm from an
        // obstacle's clearance can round into it, and a plan the evaluator rates not executable would be
        // offered again at every proposal.
        self.plans(&belief, &f.scene, f.max_steps, &f.failed, rule, bans)
            .into_iter()
            .take(4 * f.k.max(1) as usize)
            .filter_map(|p| {
                let primitives: Vec<Primitive> =
                    p.primitives.iter().map(Primitive::normalized).collect();
                run_plan(&belief, &primitives, &f.scene.goal)
                    .0
                    .then_some(Plan {
                        primitives,
                        cost_s: p.cost_s,
                    })
            })
            .collect()
    }

    fn advise(&self, f: &AdvisorFacts) -> Value {
        let answer = |cognition: &str, replan: bool, suggestion: String| json!({"cognition": cognition, "replan": replan, "suggestion": suggestion});
        if let Some(why) = f.last.failed {
            let suggestion = match (&f.last.primitive, why) {
                (Primitive::PushTo { object, .. }, FailureReason::Immovable) => {
                    format!(
                        "{object} is immovable: prune every branch that pushes it and plan with other boxes"
                    )
                }
                (p, why) => format!(
                    "{p} failed ({why}): prune the branches that need it and plan around it"
                ),
            };
            return answer("failure", true, suggestion);
        }
        let belief = Self::belief(&f.scene, f.steps_left);
        let (plan_works, plan_reaches) = run_plan(&belief, &f.plan, &f.scene.goal);
        if !f.new_objects.is_empty() {
            let names = join_ids(&f.new_objects);
            // A plan that no longer works is replanned whatever the new objects offer.
            if !plan_works {
                return answer(
                    "new_object",
                    true,
                    format!("{names} is new and the rest of the plan no longer works: replan"),
                );
            }
            // Worth a replan: a plan that reaches the goal with a new object, shorter than the rest of the
            // plan where that reaches the goal too. Only such plans are searched for (up to one primitive
            // shorter than the plan); exploring is the proposer's business.
            let most = if plan_reaches {
                f.plan.len().saturating_sub(1)
            } else {
                f.steps_left as usize
            };
            let most = u32::try_from(most).unwrap_or(u32::MAX).min(f.steps_left);
            let uses_new = |p: &Plan| {
                p.primitives
                    .iter()
                    .any(|s| s.objects().iter().any(|o| f.new_objects.contains(o)))
            };
            let best = if most == 0 {
                None
            } else {
                self.reaching_plans(&belief, &f.scene, most, &[], Bans::All)
                    .into_iter()
                    .next()
            };
            return match best {
                Some(b) if uses_new(&b) => answer(
                    "new_object",
                    true,
                    format!(
                        "{names} is new: a plan using it takes {} steps instead of {}; add it",
                        b.len(),
                        f.plan.len()
                    ),
                ),
                _ => answer(
                    "new_object",
                    false,
                    format!("{names} is new but does not shorten the plan"),
                ),
            };
        }
        if !f.revised.is_empty() {
            let names = join_ids(&f.revised);
            return if plan_works {
                answer(
                    "revaluation",
                    false,
                    format!("{names} revised; the plan still works"),
                )
            } else {
                answer(
                    "revaluation",
                    true,
                    format!(
                        "{names} revised: the rest of the plan is no longer feasible; prune it and replan"
                    ),
                )
            };
        }
        if !plan_works || (!plan_reaches && !f.plan.is_empty()) {
            return answer(
                "revaluation",
                true,
                "the rest of the plan does not reach the goal: replan".into(),
            );
        }
        answer("none", false, "continue".into())
    }

    fn edit(&self, f: &ArboristFacts, rng: &mut ChaCha8Rng, rule: CellRule) -> Value {
        let belief = Self::cautious_belief(&f.scene, f.max_steps, &f.failed, Bans::All);
        // Belief state after each node (ids grow with depth, so parents come first); None = infeasible.
        let mut states: BTreeMap<u32, Option<SceneModel>> = BTreeMap::new();
        let mut paths: BTreeMap<u32, Vec<String>> = BTreeMap::new();
        let mut prune = Vec::new();
        let mut nodes = f.nodes.clone();
        nodes.sort_by_key(|n| n.id);
        for n in &nodes {
            let parent_state = if n.parent == f.current {
                Some(Some(belief.clone()))
            } else {
                states.get(&n.parent.0).cloned()
            };
            let mut path = paths.get(&n.parent.0).cloned().unwrap_or_default();
            path.push(n.primitive.key());
            paths.insert(n.id.0, path);
            match parent_state {
                // The parent is pruned (or unknown): the node goes with it.
                Some(None) | None => {
                    states.insert(n.id.0, None);
                }
                Some(Some(mut m)) => {
                    let banned = n.parent == f.current && is_banned(&n.primitive, &f.failed);
                    if !banned && m.apply(&n.primitive).is_ok() {
                        states.insert(n.id.0, Some(m));
                    } else {
                        prune.push(n.id.0);
                        states.insert(n.id.0, None);
                    }
                }
            }
        }
        // A node left without any of its children, all pruned now, is a dead end unless it ends on the goal
        // itself: a stair whose last climb was refuted is not worth its first steps (a climb onto a box that
        // turned out too low strands the robot there). Deepest first, so that a chain goes at once.
        let reaches_goal = |m: &SceneModel| m.robot.standing_on.as_ref() == Some(&f.scene.goal);
        for n in nodes.iter().rev() {
            let alive = states.get(&n.id.0).and_then(Option::as_ref);
            let mut children = nodes.iter().filter(|c| c.parent == n.id).peekable();
            let orphaned = children.peek().is_some()
                && children.all(|c| states.get(&c.id.0).is_none_or(Option::is_none));
            if alive.is_some_and(|m| orphaned && !reaches_goal(m)) {
                prune.push(n.id.0);
                states.insert(n.id.0, None);
            }
        }
        let existing: BTreeSet<String> = paths
            .iter()
            .filter(|(id, _)| states.get(id).is_some_and(Option::is_some))
            .map(|(_, p)| p.join(" ; "))
            .collect();
        let plans: Vec<Plan> = self
            .plans(&belief, &f.scene, f.max_steps, &f.failed, rule, Bans::All)
            .into_iter()
            .filter(|p| !existing.contains(&p.key()))
            .collect();
        let add: Vec<Value> = pick(&plans, f.k as usize, rng)
            .iter()
            .map(|p| json!({"parent": f.current, "steps": p.primitives}))
            .collect();
        json!({"prune": prune, "add": add})
    }
}

/// Whether a plan may be offered: it has a first step, and that step is not banned under `bans`.
fn allowed_first(p: &Plan, failed: &[FailedFact], bans: Bans) -> bool {
    !p.is_empty()
        && p.primitives
            .first()
            .is_some_and(|f| !is_banned_by(f, failed, bans))
}

/// Whether pushes of `id` are banned from here (see [`is_banned`]).
fn is_banned_object(id: &ObjectId, failed: &[FailedFact]) -> bool {
    is_banned(
        &Primitive::push_to(id.clone(), Target::point(0.0, 0.0)),
        failed,
    )
}

/// Whether a primitive should not be tried from here: it already failed from here, or it pushes a box
/// that could not be pushed from here (its way blocked or unreachable), or a box that did not move when
/// pushed from anywhere (immovable is a property of the box, not of where the robot stood), or the very
/// push that was blocked from anywhere (what blocks a box's way does not depend on where the robot stood).
fn is_banned(p: &Primitive, failed: &[FailedFact]) -> bool {
    is_banned_by(p, failed, Bans::All)
}

/// Which failures bar a primitive (see [`is_banned`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Bans {
    /// Every rule of [`is_banned`].
    All,
    /// Only what failed itself: the same primitive from here, the same blocked push or walk from anywhere,
    /// and any push of a box that proved immovable. A push that failed from here no longer bars the box's
    /// other pushes from here.
    Failed,
}

/// [`is_banned`] under `bans`.
fn is_banned_by(p: &Primitive, failed: &[FailedFact], bans: Bans) -> bool {
    let anywhere = |f: &FailedFact| match (&f.primitive, p) {
        (Primitive::PushTo { object: a, .. }, Primitive::PushTo { object: b, .. }) => {
            (a == b && f.why == FailureReason::Immovable)
                || (f.why == FailureReason::Blocked && f.primitive.key() == p.key())
        }
        // A walk refused as blocked could not stand where it goes (its target is too close to an object):
        // that does not depend on where the robot starts (a walk whose path was closed is `unreachable`).
        (Primitive::WalkTo { .. }, Primitive::WalkTo { .. }) => {
            f.why == FailureReason::Blocked && f.primitive.key() == p.key()
        }
        _ => false,
    };
    failed.iter().any(anywhere)
        || failed.iter().filter(|f| f.here).any(|f| {
            f.primitive.key() == p.key()
                || bans == Bans::All
                    && match (&f.primitive, p) {
                        (
                            Primitive::PushTo { object: a, .. },
                            Primitive::PushTo { object: b, .. },
                        ) => {
                            a == b
                                && matches!(
                                    f.why,
                                    FailureReason::Immovable
                                        | FailureReason::Blocked
                                        | FailureReason::Unreachable
                                )
                        }
                        _ => false,
                    }
        })
}

fn join_ids(ids: &[ObjectId]) -> String {
    ids.iter()
        .map(ObjectId::as_str)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Whether `plan` runs on the belief, and whether it ends on the goal.
fn run_plan(belief: &SceneModel, plan: &[Primitive], goal: &ObjectId) -> (bool, bool) {
    let mut m = belief.clone();
    for p in plan {
        if m.apply(p).is_err() {
            return (false, false);
        }
    }
    (true, m.goal_reached(goal))
}

/// The best plan first, then up to k − 1 others drawn among the near-best (at most one primitive longer,
/// at most 1.5 × the best's time + 10 s), favouring better-ranked ones.
fn pick<'a>(plans: &'a [Plan], k: usize, rng: &mut ChaCha8Rng) -> Vec<&'a Plan> {
    let Some((best, rest)) = plans.split_first() else {
        return Vec::new();
    };
    let mut near: Vec<&Plan> = rest
        .iter()
        .filter(|p| p.len() <= best.len() + 1 && p.cost_s <= best.cost_s * 1.5 + 10.0)
        .collect();
    let mut out = vec![best];
    while out.len() < k && !near.is_empty() {
        let weights: Vec<f64> = (0..near.len()).map(|i| 1.0 / (i as f64 + 1.0)).collect();
        let total: f64 = weights.iter().sum();
        let mut x = rng.random::<f64>() * total;
        let mut chosen = near.len() - 1;
        for (i, w) in weights.iter().enumerate() {
            if x < *w {
                chosen = i;
                break;
            }
            x -= w;
        }
        out.push(near.remove(chosen));
    }
    out
}

/// The share of the best look's rate (cells per second) that another look must reach to be offered too.
const LOOK_RATE_BAND: f64 = 0.8;

/// Plans that do not reach the goal but move the robot to see more.
///
/// When a stair would be there if the estimates of some uncertain boxes were a little off (`hopeful`, see
/// `OfflineModel::hopeful_boxes`): walk to look at the first of them from closer, and only that. Otherwise
/// the plans of [`explore_around`] (walks around the goal, a push to clear the way, a walk towards the
/// middle), the looks closer at an uncertain box when the robot stands beside the goal, and [`look_walks`]
/// (a walk that ends facing cells of the area no observation has covered yet, `unseen`), all rated by how
/// many unseen cells their end pose covers per second; when no plan would reveal [`LOOK_MIN_CELLS`] cells
/// (or nothing is unseen) the order of [`explore_around`] stands. The walks towards the middle of the area
/// (the goal not seen yet) and a push that clears the way to the goal come first, and alone, as long as
/// one of them reveals anything.
fn explore(
    belief: &SceneModel,
    goal: &ObjectId,
    uncertain: &[ObjectId],
    hopeful: bool,
    unseen: &[Vec2],
    allowed: &dyn Fn(&Plan) -> bool,
    rule: CellRule,
) -> Vec<Plan> {
    let closer: Vec<Plan> = look_closer(belief, goal, uncertain, hopeful)
        .into_iter()
        .filter(allowed)
        .collect();
    if hopeful && !closer.is_empty() {
        return closer;
    }
    let (around, cleared) = explore_around(belief, goal, allowed);
    let around: Vec<Plan> = around.into_iter().filter(allowed).chain(closer).collect();
    if unseen.is_empty() || belief.robot.standing_on.is_some() {
        return around;
    }
    let unseen = &weighted(belief, goal, unseen);
    let mut rated: Vec<(usize, Plan)> = around
        .into_iter()
        .map(|p| {
            let gain = end_state(belief, &p).map_or(0, |m| revealed(&m, unseen, rule));
            (gain, p)
        })
        .collect();
    // First, while one of them reveals something, and only those that do: the goal unseen, the walks
    // towards the middle of the area; the goal seen, a push that clears the way to it and the walk there
    // (progress as well as a view). A plain walk beside the goal has no first place: it competes with the
    // looks elsewhere by what it reveals per second. Given the first place, a walk beside the goal that
    // promised a cell or two there was taken after every look at a box (the robot walked goal, box, goal,
    // box … until its primitives ran out, `l3-s2026-014`), and the boxes a stair needs often stand away
    // from the goal.
    let goal_seen = belief.object(goal).is_some();
    let first =
        |p: &Plan| !goal_seen || p.primitives.iter().any(|q| q.skill() == SkillKind::PushTo);
    if rated
        .iter()
        .any(|(gain, p)| *gain >= LOOK_MIN_CELLS && first(p))
    {
        let first: Vec<Plan> = rated
            .into_iter()
            .filter(|(gain, p)| *gain >= LOOK_MIN_CELLS && first(p))
            .map(|(_, p)| p)
            .collect();
        return first;
    }
    rated.extend(
        look_walks(belief, unseen, rule)
            .into_iter()
            .map(|(gain, p, _)| (gain, p))
            .filter(|(_, p)| allowed(p)),
    );
    if !cleared
        && belief.object(goal).is_none()
        && rated.iter().all(|(gain, _)| *gain < LOOK_MIN_CELLS)
    {
        // Nothing reachable shows anything new and the goal has not been seen: the rest of the area is
        // closed off, perhaps by a box in a gap. Clearing it, then walking out, may show what the walks
        // cannot (without this the robot walked to and fro where it had already looked).
        // Walking on after the push towards what is unseen (the middle of those cells), not the middle of
        // the area: the robot may stand there already, and a walk back to it from the gap it opened faces
        // away from what the push opened (`l3-s2026-015`).
        let total: usize = unseen.iter().map(|(_, w)| *w).sum();
        let towards = unseen
            .iter()
            .fold(Vec2::default(), |acc, (c, w)| acc + *c * (*w as f64))
            * (1.0 / total.max(1) as f64);
        rated.extend(
            clearing_plans(belief, towards, allowed)
                .into_iter()
                .map(|p| {
                    let gain = end_state(belief, &p).map_or(0, |m| revealed(&m, unseen, rule));
                    (gain, p)
                }),
        );
    }
    if rated.iter().all(|(gain, _)| *gain < LOOK_MIN_CELLS) {
        return rated.into_iter().map(|(_, p)| p).collect();
    }
    // Again only what reveals something (see above), and of that only what reveals nearly as much per
    // second as the best: the tree takes the quickest plan it is offered, so a quick walk that shows a
    // few cells must not be offered beside one that shows many.
    rated.retain(|(gain, _)| *gain >= LOOK_MIN_CELLS);
    let rate = |(gain, p): &(usize, Plan)| *gain as f64 / (p.cost_s.max(0.0) + LOOK_OVERHEAD_S);
    let best = rated.iter().map(rate).fold(0.0, f64::max);
    rated.retain(|r| rate(r) >= LOOK_RATE_BAND * best);
    rated.sort_by(|a, b| {
        rate(b)
            .total_cmp(&rate(a))
            .then(a.1.len().cmp(&b.1.len()))
            .then(a.1.cost_s.total_cmp(&b.1.cost_s))
            .then_with(|| a.1.key().cmp(&b.1.key()))
    });
    let mut out: Vec<Plan> = Vec::with_capacity(rated.len());
    for (_, p) in rated {
        if !out.iter().any(|q| q.key() == p.key()) {
            out.push(p);
        }
    }
    out
}

/// The belief after `plan`, if every step of it runs on the belief.
fn end_state(belief: &SceneModel, plan: &Plan) -> Option<SceneModel> {
    let mut m = belief.clone();
    for p in &plan.primitives {
        m.apply(p).ok()?;
    }
    Some(m)
}

/// Beside the goal, or `hopeful` (the first of `uncertain` would complete a stair if its estimate were a
/// little off), and still no plan: walks to look closer at the first uncertain box that has a reachable
/// side, by time. Empty otherwise.
fn look_closer(
    belief: &SceneModel,
    goal: &ObjectId,
    uncertain: &[ObjectId],
    hopeful: bool,
) -> Vec<Plan> {
    let here = belief.robot.position_m.xy();
    let mut out: Vec<Plan> = Vec::new();
    let beside_goal = belief
        .object(goal)
        .is_some_and(|g| g.footprint.distance_to_point(here) <= belief.robot_spec.reach_m);
    if !(beside_goal || hopeful) || belief.robot.standing_on.is_some() {
        return out;
    }
    for id in uncertain {
        out.extend(Side::ALL.iter().filter_map(|s| {
            let w = Primitive::walk_to(Target::beside(id.clone(), *s));
            belief.check(&w).ok().map(|e| Plan {
                primitives: vec![w],
                cost_s: e.duration_s,
            })
        }));
        if !out.is_empty() {
            break;
        }
    }
    out.sort_by(|a, b| {
        a.cost_s
            .total_cmp(&b.cost_s)
            .then_with(|| a.key().cmp(&b.key()))
    });
    out
}

/// Walk beside the goal (a side it is not already at), or push one box out of the way first; when the goal
/// has not been seen at all, walk towards the middle of the area, or when no such walk is found, the
/// [`clearing_plans`]. Sorted by (length, time, key); with whether the clearing plans were tried (so that
/// [`explore`] does not try them again).
fn explore_around(
    belief: &SceneModel,
    goal: &ObjectId,
    allowed: &dyn Fn(&Plan) -> bool,
) -> (Vec<Plan>, bool) {
    let here = belief.robot.position_m.xy();
    let moves_away = |e: &arbornav_rules::Effect| e.robot.position_m.xy().distance(here) > 0.3;
    let mut out: Vec<Plan> = Vec::new();
    if belief.object(goal).is_none() {
        if belief.robot.standing_on.is_some() {
            return (out, false);
        }
        let middle = area_middle(belief);
        if here.distance(middle) <= 1.0 {
            // Already by the middle: what the robot has not seen decides where it looks next (the
            // clearing pushes below are for a robot that cannot get there).
            return (out, false);
        }
        out.extend(walk_towards(belief, middle, 1.0, 24, allowed));
        if out.is_empty() {
            // Nothing towards the middle can be reached: a box may close the way there (a gap in a barrier).
            return (clearing_plans(belief, middle, allowed), true);
        }
        return (out, false);
    }
    let walks: Vec<Primitive> = Side::ALL
        .iter()
        .map(|s| Primitive::walk_to(Target::beside(goal.clone(), *s)))
        .collect();
    // The points beside the goal the robot cannot walk to now.
    let mut shut: Vec<Vec2> = Vec::new();
    for w in &walks {
        match belief.check(w) {
            Ok(e) if moves_away(&e) => out.push(Plan {
                primitives: vec![w.clone()],
                cost_s: e.duration_s,
            }),
            Ok(_) => {}
            Err(_) => shut.extend(w.target().and_then(|t| belief.resolve_target(t, None).ok())),
        }
    }
    if out.is_empty() && belief.robot.standing_on.is_none() {
        // One push of a box that stands between the robot and a side it cannot walk to now (the search's
        // candidates of the boxes of `boxes_between`: no other push can open that walk), then a walk to
        // one of the two goal sides nearest the robot after the push. Every push of every box was tried
        // here before: in a field of a hundred boxes, thousands of pushes each followed by two walk
        // searches that failed across the whole area (21 of the 25 s of one episode, `l5-s2026-016`).
        let between = belief.boxes_between(&shut);
        let pushes = pushes(belief).filter(|p| p.objects().iter().any(|o| between.contains(o)));
        out.extend(push_then_walk(belief, pushes, |m| {
            let at = m.robot.position_m.xy();
            let dist = |w: &Primitive| {
                w.target()
                    .and_then(|t| m.resolve_target(t, None).ok())
                    .map_or(f64::INFINITY, |p| p.distance(at))
            };
            let mut sides: Vec<&Primitive> = walks.iter().collect();
            sides.sort_by(|a, b| dist(a).total_cmp(&dist(b)));
            sides.into_iter().take(2).find_map(|w| {
                m.check(w).ok().map(|e| Plan {
                    primitives: vec![w.clone()],
                    cost_s: e.duration_s,
                })
            })
        }));
    }
    out.sort_by(|a, b| {
        a.len()
            .cmp(&b.len())
            .then(a.cost_s.total_cmp(&b.cost_s))
            .then_with(|| a.key().cmp(&b.key()))
    });
    if out.is_empty()
        && belief.robot.standing_on.is_none()
        && let Some(g) = belief.object(goal)
    {
        // Nothing beside the goal is reachable: get as close to it as the belief allows (nearest first).
        out.extend(walk_towards(belief, g.center(), 0.5, 30, allowed));
    }
    (out, false)
}

/// The centre of the area's corners: where a robot that has not seen the goal walks towards.
fn area_middle(belief: &SceneModel) -> Vec2 {
    let n = belief.area.len().max(1) as f64;
    belief.area.iter().fold(Vec2::default(), |acc, v| acc + *v) * (1.0 / n)
}

/// One push of a box that closes a passage ([`closes_passage`]) or of one of the boxes nearest the robot,
/// then a walk towards `towards` (as [`walk_towards`] finds it in the belief the push leaves): how a robot
/// shut in by a box that closes a gap gets out. Tried: the [`CLEARING_PUSHES`] nearest of the search's push
/// candidates, and, for every movable box that closes a passage and for the [`CLEARING_BOXES`] nearest
/// others, its pushes straight along x or y ([`straight_pushes`]): a field holds hundreds of candidates,
/// each try is a path search that fails across the whole reachable area, and the nearest box's pushes to
/// beside every other object would otherwise fill the budget (a box 4 m away in the gap was never tried
/// while one 2 m away was pushed beside each of six boxes; `l3-s2026-015`: the one box in the only gap of a
/// low barrier stood 4 m away, and the robot pushed the three boxes nearest it to and fro until its
/// primitives ran out). Sorted by (time, key).
fn clearing_plans(
    belief: &SceneModel,
    towards: Vec2,
    allowed: &dyn Fn(&Plan) -> bool,
) -> Vec<Plan> {
    let here = belief.robot.position_m.xy();
    let distance = |p: &Primitive| {
        p.objects()
            .first()
            .and_then(|id| belief.object(id))
            .map_or(f64::INFINITY, |o| o.footprint.distance_to_point(here))
    };
    let mut nearest: Vec<(f64, Primitive)> = pushes(belief).map(|p| (distance(&p), p)).collect();
    nearest.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.key().cmp(&b.1.key())));
    nearest.truncate(CLEARING_PUSHES);
    let mut boxes: Vec<(f64, &arbornav_rules::ModelObject)> = belief
        .objects
        .iter()
        .filter(|b| b.is_pushable() && (b.base_z_m - belief.robot.position_m.z).abs() <= 0.02)
        .map(|b| (b.footprint.distance_to_point(here), b))
        .collect();
    boxes.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.id.cmp(&b.1.id)));
    let (plugs, others): (Vec<_>, Vec<_>) = boxes
        .into_iter()
        .partition(|(_, b)| closes_passage(belief, b));
    for (d, b) in plugs
        .into_iter()
        .chain(others.into_iter().take(CLEARING_BOXES))
    {
        nearest.extend(straight_pushes(b).map(|p| (d, p)));
    }
    let mut seen = BTreeSet::new();
    let first = nearest
        .into_iter()
        .map(|(_, p)| p)
        .filter(|p| seen.insert(p.key()));
    // `allowed` judges the whole plan too: with one primitive left, a push and a walk do not fit (offered
    // anyway, the answer was refused three times and the episode gave up, `l5-s2026-037`, seed 1).
    let mut out: Vec<Plan> =
        push_then_walk(belief, first, |m| walk_towards(m, towards, 1.0, 4, allowed))
            .into_iter()
            .filter(|p| allowed(p))
            .collect();
    out.sort_by(|a, b| {
        a.cost_s
            .total_cmp(&b.cost_s)
            .then_with(|| a.key().cmp(&b.key()))
    });
    out
}

/// Whether box `b` closes a passage: on two opposite sides of it something (another object facing it, or
/// the edge of the area's bounds) is nearer than the robot surely passes (`2 × clearance radius` and one
/// cell of the walk grid, [`arbornav_rules::WALK_CELL_M`]: a walk finds its way through a gap only where a
/// cell's centre is clear), so that the gap the box stands in is closed to the robot until the box is
/// moved (the box in a gap of a barrier: `l3-s2026-015`, 0.44 m estimated on one side and no walk through).
fn closes_passage(belief: &SceneModel, b: &arbornav_rules::ModelObject) -> bool {
    let pass = 2.0 * belief.robot_spec.clearance_radius_m() + arbornav_rules::WALK_CELL_M;
    let f = &b.footprint;
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for v in &belief.area {
        (x0, y0, x1, y1) = (x0.min(v.x), y0.min(v.y), x1.max(v.x), y1.max(v.y));
    }
    // West, east, south, north.
    let mut closed = [
        f.min.x - x0 < pass,
        x1 - f.max.x < pass,
        f.min.y - y0 < pass,
        y1 - f.max.y < pass,
    ];
    for o in belief.objects.iter().filter(|o| o.id != b.id) {
        let g = &o.footprint;
        if g.min.y.max(f.min.y) < g.max.y.min(f.max.y) {
            closed[0] |= g.max.x <= f.min.x + 1e-9 && f.min.x - g.max.x < pass;
            closed[1] |= g.min.x >= f.max.x - 1e-9 && g.min.x - f.max.x < pass;
        }
        if g.min.x.max(f.min.x) < g.max.x.min(f.max.x) {
            closed[2] |= g.max.y <= f.min.y + 1e-9 && f.min.y - g.max.y < pass;
            closed[3] |= g.min.y >= f.max.y - 1e-9 && g.min.y - f.max.y < pass;
        }
    }
    (closed[0] && closed[1]) || (closed[2] && closed[3])
}

/// The pushes among the search's candidate primitives.
fn pushes(belief: &SceneModel) -> impl Iterator<Item = Primitive> {
    candidate_primitives(belief)
        .into_iter()
        .filter(|p| p.skill() == SkillKind::PushTo)
}

/// Of `plans` (best first), those whose climbs are about as likely to be within the robot's limit as the
/// surest's, in their order. A climb's margin is the limit less the rise, both on the belief, in standard
/// deviations of the rise's estimate (the `sigma_m` of the two heights together, at least
/// [`MIN_RISE_SIGMA_M`]); its chance is the normal distribution's at that margin, relative to the chance at
/// [`SURE_CLIMB_DEVIATIONS`] (a climb with more to spare counts as sure); a plan's chance is the product
/// of its climbs'. Plans within [`SURE_CHANCE_BAND`] of the best chance are kept. Among stairs equally
/// short, a box whose estimated top leaves the last rise right at the limit was taken over one with two
/// centimetres to spare, because its push was quicker, and the rise proved a centimetre over
/// (`l4-s2026-035`: a 0.16 m box below a 0.42 m platform estimated 0.41 m; the robot was stranded on the
/// box); and of two stairs that share a rise at the limit, the one with a second rise at the limit was as
/// likely to be taken as the one with a second rise well within it (`l2-s2026-011`).
fn surest(belief: &SceneModel, facts: &[ObjectFacts], plans: Vec<Plan>) -> Vec<Plan> {
    let sigma = |id: &ObjectId| {
        facts
            .iter()
            .find(|o| &o.id == id)
            .map_or(0.0, |o| o.sigma_m)
    };
    let limit = belief.robot_spec.max_climb_m - CLIMB_TOLERANCE_M;
    // The logistic approximation of the standard normal distribution function (within 0.01).
    let phi = |z: f64| 1.0 / (1.0 + (-1.702 * z).exp());
    let log_chance = |plan: &Plan| {
        let mut m = belief.clone();
        let mut total = 0.0;
        for p in &plan.primitives {
            if let Primitive::ClimbOnto { object } = p
                && let Some(o) = m.object(object)
            {
                let rise = o.top_m() - m.robot.position_m.z;
                let from = m.robot.standing_on.as_ref().map_or(0.0, sigma);
                let deviation = (from.powi(2) + sigma(object).powi(2))
                    .sqrt()
                    .max(MIN_RISE_SIGMA_M);
                let z = ((limit - rise) / deviation).min(SURE_CLIMB_DEVIATIONS);
                total += (phi(z) / phi(SURE_CLIMB_DEVIATIONS)).ln();
            }
            if m.apply(p).is_err() {
                break;
            }
        }
        total
    };
    let rated: Vec<(f64, Plan)> = plans.into_iter().map(|p| (log_chance(&p), p)).collect();
    let best = rated
        .iter()
        .map(|(s, _)| *s)
        .fold(f64::NEG_INFINITY, f64::max);
    rated
        .into_iter()
        .filter(|(s, _)| *s >= best + SURE_CHANCE_BAND.ln() - 1e-9)
        .map(|(_, p)| p)
        .collect()
}

/// Two-step plans: each of `pushes` that runs on the belief, then the one-walk plan `walk` finds in the
/// belief it leaves (pushes after which it finds none are left out). Which pushes run is judged first on
/// one distance field from the robot ([`SceneModel::feasible_each`]); only those are applied, each with its
/// walks searched in full (applying every candidate ran A* to its approach side: 6 % of the time of the
/// suite's levels 3–5, in the pushes that clear the way).
fn push_then_walk(
    belief: &SceneModel,
    pushes: impl Iterator<Item = Primitive>,
    walk: impl Fn(&SceneModel) -> Option<Plan>,
) -> Vec<Plan> {
    let pushes: Vec<Primitive> = pushes.collect();
    let runs = belief.feasible_each(&pushes);
    pushes
        .into_iter()
        .zip(runs)
        .filter(|(_, runs)| *runs)
        .filter_map(|(push, _)| {
            let mut m = belief.clone();
            let e = m.apply(&push).ok()?;
            let w = walk(&m)?;
            Some(Plan {
                cost_s: e.duration_s + w.cost_s,
                primitives: std::iter::once(push).chain(w.primitives).collect(),
            })
        })
        .collect()
}

/// Most of the search's push candidates tried to clear the way towards the middle of the area while the
/// goal is unseen (nearest boxes first).
const CLEARING_PUSHES: usize = 12;

/// Boxes, nearest first, whose [`straight_pushes`] are tried to clear the way as well.
const CLEARING_BOXES: usize = 3;

/// How far, in the box's own extents along the push, [`straight_pushes`] push a box: the search's candidates
/// go one and two extents, which can leave a box that closed a gap in a long barrier still across its end.
const CLEARING_PUSH_EXTENTS: [f64; 4] = [1.0, 2.0, 3.0, 4.0];

/// Pushes of box `b` straight along x or y by [`CLEARING_PUSH_EXTENTS`] of its size (targets on the 5 cm
/// grid): what clears a passage when the box stands in a gap or a corridor.
fn straight_pushes(b: &arbornav_rules::ModelObject) -> impl Iterator<Item = Primitive> + '_ {
    let snap = |v: f64| (v / arbornav_core::TARGET_GRID_M).round() * arbornav_core::TARGET_GRID_M;
    let c = b.center();
    let s = b.footprint.size();
    CLEARING_PUSH_EXTENTS.iter().flat_map(move |k| {
        [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)]
            .into_iter()
            .map(move |(dx, dy)| {
                Primitive::push_to(
                    b.id.clone(),
                    Target::point(snap(c.x + dx * k * s.x), snap(c.y + dy * k * s.y)),
                )
            })
    })
}

/// A walk to the reachable point of a `step_m` grid nearest to `towards` (at least `step_m` from the robot,
/// and at least half of `step_m` nearer to `towards` than the robot is) that `allowed` lets through (a walk
/// that failed from here is not tried again, and the next point serves), nearest first, giving up after
/// `tries` points it cannot reach: an exploration fallback. A banned point, or one the robot cannot stand
/// at (refused before any path search), uses no try: near a wall every point nearest the middle can be
/// such, and a push that opened the way was then offered no walk through it.
fn walk_towards(
    belief: &SceneModel,
    towards: Vec2,
    step_m: f64,
    tries: usize,
    allowed: &dyn Fn(&Plan) -> bool,
) -> Option<Plan> {
    let here = belief.robot.position_m.xy();
    let mut points = grid_points(belief, step_m);
    // A walk "towards" a point must bring the robot closer to it: a robot already by the point would
    // otherwise be sent to the next grid point over, and back again at the next proposal (on a generated
    // scene it walked between two points by the middle of the area for eight primitives).
    let left_m = here.distance(towards) - step_m / 2.0;
    points.retain(|p| p.distance(here) > step_m && p.distance(towards) <= left_m);
    points.sort_by(|a, b| {
        a.distance(towards)
            .total_cmp(&b.distance(towards))
            .then(a.x.total_cmp(&b.x))
            .then(a.y.total_cmp(&b.y))
    });
    // The ban first: it costs no path search. Then every walk left is judged on one distance field from
    // the robot (`SceneModel::check_while`): a point it cannot reach costs no search of its own (each such
    // point was an A* search over the whole reachable area, half the time of an episode in a 100-box
    // field after a clearing push).
    let walks: Vec<Primitive> = points
        .into_iter()
        .map(|p| Primitive::walk_to(Target::point(p.x, p.y)))
        .filter(|w| {
            allowed(&Plan {
                primitives: vec![w.clone()],
                cost_s: 0.0,
            })
        })
        .collect();
    if tries == 0 {
        return None;
    }
    let mut left = tries;
    let mut found = None;
    belief.check_while(&walks, |w, verdict| {
        match verdict {
            Ok(duration_s) => {
                found = Some(Plan {
                    primitives: vec![w.clone()],
                    cost_s: duration_s,
                });
            }
            Err(FailureReason::Blocked | FailureReason::OutsideArea) => {}
            Err(_) => left -= 1,
        }
        found.is_none() && left > 0
    });
    found
}

/// What the offline backend says it did, for the reasoning field: how it reached the answer, not a
/// narrative (it has none).
fn reasoning(role: LlmRole, answer: &serde_json::Map<String, Value>) -> String {
    let len = |k: &str| answer.get(k).and_then(Value::as_array).map_or(0, Vec::len);
    match role {
        LlmRole::Proposer => format!(
            "belief search over the estimates (untried boxes assumed movable): {} plan(s)",
            len("plans")
        ),
        LlmRole::Evaluator => format!(
            "each chain simulated on the estimates: {} node(s) rated",
            len("nodes")
        ),
        LlmRole::Advisor => "cognition read from the last step and the observation".to_owned(),
        LlmRole::Arborist => format!(
            "tree checked on the estimates: {} pruned, {} branch(es) added",
            len("prune"),
            len("add")
        ),
    }
}

fn difficulty(skill: SkillKind) -> f64 {
    match skill {
        SkillKind::WalkTo => 0.05,
        SkillKind::ClimbOnto => 0.1,
        SkillKind::PushTo => 0.25,
    }
}

/// Ratings from the belief: executability by [`SceneModel::check`] in the state the ancestors leave. With
/// `costs` (the evaluator asked for r in [-1, 0]) progress is not rated, only difficulty and duration.
fn evaluate(f: &EvaluatorFacts, costs: bool) -> Value {
    let belief = OfflineModel::belief(&f.scene, 10);
    let goal_top = belief
        .object(&f.scene.goal)
        .map_or(0.4, |g| g.top_m())
        .max(1e-3);
    let mut nodes = f.nodes.clone();
    nodes.sort_by_key(|n| n.id);
    let rate: BTreeSet<u32> = f.rate.iter().map(|id| id.0).collect();
    let mut states: BTreeMap<u32, Option<SceneModel>> = BTreeMap::new();
    let mut out = Vec::new();
    for n in &nodes {
        let parent = if n.parent == f.current {
            Some(belief.clone())
        } else {
            states.get(&n.parent.0).cloned().flatten()
        };
        let (state, rating) = match parent {
            None => (None, (-1.0, false)),
            Some(mut m) => {
                let z0 = m.robot.position_m.z;
                match m.apply(&n.primitive) {
                    Ok(e) => {
                        let rise = (m.robot.position_m.z - z0).max(0.0);
                        let progress = if costs { 0.0 } else { 0.3 * rise / goal_top };
                        let r = progress
                            - difficulty(n.primitive.skill())
                            - 0.01 * e.duration_s.max(0.0);
                        let max = if costs { 0.0 } else { 1.0 };
                        (Some(m), (crate::facts::cm(r.clamp(-1.0, max)), true))
                    }
                    Err(_) => (None, (-1.0, false)),
                }
            }
        };
        states.insert(n.id.0, state);
        if rate.contains(&n.id.0) {
            out.push(json!({"id": n.id, "r": rating.0, "executable": rating.1}));
        }
    }
    json!({"nodes": out})
}

#[async_trait::async_trait]
impl ChatModel for OfflineModel {
    async fn complete(&self, request: &ChatRequest) -> Result<ChatResponse, LlmError> {
        let started = Instant::now();
        let json = self.answer(request)?;
        let text = serde_json::to_string(&json)
            .map_err(|e| LlmError::Other(format!("offline backend: {e}")))?;
        let usage = counted_usage(&self.token_model, request, &text, self.count_schema_tokens);
        Ok(ChatResponse {
            text,
            json: Some(json),
            usage,
            model: OFFLINE_MODEL_ID.to_owned(),
            latency: started.elapsed(),
            attempts: 1,
        })
    }

    fn info(&self) -> BackendInfo {
        BackendInfo {
            backend: "offline".into(),
            model: OFFLINE_MODEL_ID.into(),
            endpoint: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arbornav_core::{Rect, RobotSpec, RobotState, Vec3};
    use arbornav_rules::ModelObject;

    /// A rectangular room `size` wide and deep with `objects`, the robot at `at` (on `on`, if any).
    fn room(size: [f64; 2], at: Vec3, on: Option<&str>, objects: Vec<ModelObject>) -> SceneModel {
        SceneModel::new(
            Vec::new(),
            Rect {
                min: Vec2::new(0.0, 0.0),
                max: Vec2::new(size[0], size[1]),
            },
            RobotSpec::default(),
            RobotState {
                position_m: at,
                yaw_rad: 0.0,
                standing_on: on.map(ObjectId::from),
            },
            objects,
        )
    }

    fn failed(p: Primitive, why: FailureReason, here: bool) -> FailedFact {
        FailedFact {
            primitive: p,
            why,
            here,
        }
    }

    /// Issue 11, failure class 3: what failed is remembered by what failed and why, not by where the robot
    /// stood. A blocked push stays banned after the robot has moved (what blocks a box's way does not depend
    /// on the robot), an immovable box is not pushed anywhere, a walk to where the robot cannot stand is not
    /// tried again, while a walk whose path was closed elsewhere may be tried again from here.
    #[test]
    fn failures_are_remembered_by_what_failed_and_why() {
        let box_a = ObjectId::from("a_box");
        let push = Primitive::push_to(box_a.clone(), Target::point(3.0, 4.0));
        let other_push = Primitive::push_to(box_a.clone(), Target::point(5.0, 1.0));
        let walk = Primitive::walk_to(Target::point(1.0, 1.0));
        let blocked = [failed(push.clone(), FailureReason::Blocked, false)];
        assert!(is_banned(&push, &blocked));
        assert!(!is_banned(&other_push, &blocked));
        let immovable = [failed(push.clone(), FailureReason::Immovable, false)];
        assert!(is_banned(&other_push, &immovable));
        assert!(is_banned_object(&box_a, &immovable));
        let walked = [failed(walk.clone(), FailureReason::Unreachable, false)];
        assert!(!is_banned(&walk, &walked));
        // A walk whose target the robot cannot stand at is not tried again from anywhere.
        let stood = [failed(walk.clone(), FailureReason::Blocked, false)];
        assert!(is_banned(&walk, &stood));
        let walked_here = [failed(walk.clone(), FailureReason::Blocked, true)];
        assert!(is_banned(&walk, &walked_here));
        // A push blocked from here bars the box's other pushes from here, unless only what failed is barred
        // (the proposer's last resort); the push itself stays barred either way.
        let blocked_here = [failed(push.clone(), FailureReason::Blocked, true)];
        assert!(is_banned(&other_push, &blocked_here));
        assert!(!is_banned_by(&other_push, &blocked_here, Bans::Failed));
        assert!(is_banned_by(&push, &blocked_here, Bans::Failed));
        assert!(is_banned_by(&other_push, &immovable, Bans::Failed));
    }

    /// Issue 11, class 6 (physics): the body stopped 0.2 m off the centre of the box it climbed, a box a
    /// jammed push had left 0.2 m short of the platform, and from there the platform is out of reach (the
    /// skill rules put a climbing robot at the top's centre, so the plan had held). No plan was found from
    /// there and the planner gave up (`S4` with the physics executor, one seed of ten). Now the plan walks
    /// within the top towards the platform first, then climbs.
    #[test]
    fn a_robot_off_the_centre_of_a_top_walks_within_it_to_climb_on() {
        let platform = ObjectId::from("platform");
        let on_box = |x: f64, y: f64| {
            room(
                [12.0, 8.0],
                Vec3::new(x, y, 0.3),
                Some("brown_box"),
                vec![
                    ModelObject::new_box(
                        "brown_box",
                        Vec2::new(9.4, 4.5),
                        Vec3::new(0.6, 0.6, 0.3),
                        true,
                    ),
                    ModelObject::new_platform(
                        platform.clone(),
                        Vec2::new(10.0, 6.0),
                        Vec3::new(2.0, 2.0, 0.4),
                    ),
                ],
            )
        };
        let model = OfflineModel::new();
        let anything = |_: &Plan| true;
        let off_centre = on_box(9.57, 4.30);
        let climb = Primitive::climb_onto(platform.clone());
        assert!(
            off_centre.check(&climb).is_err(),
            "the platform is out of reach"
        );
        assert!(model.search(&off_centre, &platform, 10).is_empty());
        let plan = model
            .walk_on_top(&off_centre, &platform, 10, &[], &anything)
            .expect("a walk within the top opens the climb");
        assert_eq!(plan.primitives.len(), 2, "{}", plan.key());
        assert!(matches!(plan.primitives[0], Primitive::WalkTo { .. }));
        assert_eq!(plan.primitives[1], climb);
        assert!(run_plan(&off_centre, &plan.primitives, &platform).1);
        // A climb refused as too high from here is not tried again after a walk on the same top.
        let too_high = [failed(climb.clone(), FailureReason::TooHigh, true)];
        assert!(
            model
                .walk_on_top(&off_centre, &platform, 10, &too_high, &anything)
                .is_none()
        );
        // On the ground there is no top to walk on.
        let mut ground = on_box(8.0, 4.0);
        ground.robot.position_m.z = 0.0;
        ground.robot.standing_on = None;
        assert!(
            model
                .walk_on_top(&ground, &platform, 10, &[], &anything)
                .is_none()
        );
    }

    /// A stair whose one rise is 2 cm over the limit at the estimates is worth a closer look at its box when
    /// that is within a standard deviation of the rise; farther over, or a box that is not uncertain, is
    /// not. Without this, a robot with no plan on the belief
    /// walked on to see more while such a stair stood in view, and a box seen from 4 m made the next stair:
    /// pushed and climbed, it left the robot 0.26 m below the platform (`l1-s2026-006`).
    #[test]
    fn a_stair_just_over_the_limit_makes_its_uncertain_box_worth_a_closer_look() {
        let platform = ObjectId::from("platform");
        let teal = ObjectId::from("teal_box");
        let scene = |box_height: f64| {
            room(
                [10.0, 8.0],
                Vec3::new(1.0, 4.0, 0.0),
                None,
                vec![
                    ModelObject::new_box(
                        teal.clone(),
                        Vec2::new(4.0, 2.0),
                        Vec3::new(0.6, 0.6, box_height),
                        true,
                    ),
                    ModelObject::new_platform(
                        platform.clone(),
                        Vec2::new(8.0, 4.0),
                        Vec3::new(1.6, 1.6, 0.52),
                    ),
                ],
            )
        };
        let facts = |sigma_m: f64| {
            vec![ObjectFacts {
                id: teal.clone(),
                kind: arbornav_core::ObjectKind::Box,
                colour: String::new(),
                size_m: [0.6, 0.6, 0.25],
                at_m: [4.0, 2.0],
                z_m: 0.0,
                movable: None,
                sigma_m,
                sigma_xy_m: 0.0,
                derived: None,
            }]
        };
        let model = OfflineModel::new();
        let anything = |_: &Plan| true;
        let uncertain = [teal.clone()];
        // 2 cm over, with a deviation of 5 cm: worth a look.
        let just_over = scene(0.25);
        assert!(
            model
                .search(&OfflineModel::planning(just_over.clone()), &platform, 10)
                .is_empty()
        );
        let hopeful = |m: &SceneModel, sigma_m: f64, uncertain: &[ObjectId]| {
            model.hopeful_boxes(m, &facts(sigma_m), &platform, 10, uncertain, &anything)
        };
        assert_eq!(hopeful(&just_over, 0.05, &uncertain), vec![teal.clone()]);
        assert!(hopeful(&just_over, 0.05, &[]).is_empty());
        // 2 cm over with a deviation of 1 cm, or 4 cm over with 3 cm: not worth a primitive.
        assert!(hopeful(&just_over, 0.01, &uncertain).is_empty());
        assert!(hopeful(&scene(0.23), 0.03, &uncertain).is_empty());
        // 15 cm over: no stair even as if the robot climbed higher.
        assert!(hopeful(&scene(0.12), 0.2, &uncertain).is_empty());
    }

    /// The advisor on a new object: a replan when a plan with it is shorter than the rest of the plan, none
    /// when it is only as short, and a replan without asking when the rest of the plan no longer works.
    #[test]
    fn a_new_object_is_worth_a_replan_only_when_it_shortens_a_plan_that_works() {
        let object = |id: &str, kind, size_m: [f64; 3], at_m: [f64; 2]| ObjectFacts {
            id: ObjectId::from(id),
            kind,
            colour: String::new(),
            size_m,
            at_m,
            z_m: 0.0,
            movable: None,
            sigma_m: 0.0,
            sigma_xy_m: 0.0,
            derived: None,
        };
        use arbornav_core::ObjectKind::{Box as Crate, Platform};
        let scene = SceneFacts {
            goal: ObjectId::from("platform"),
            area_m: vec![[0.0, 0.0], [10.0, 0.0], [10.0, 8.0], [0.0, 8.0]],
            robot: crate::facts::RobotFacts {
                at_m: [1.0, 4.0, 0.0],
                on: None,
                size_m: [0.7, 0.31, 0.4],
                max_climb_m: 0.25,
                reach_m: 0.6,
                walk_m_s: 0.8,
                push_m_s: 0.3,
                heading_deg: None,
                sensing_range_m: None,
                fov_deg: None,
                passes_gap_m: None,
                climbable_now: Vec::new(),
            },
            objects: vec![
                object("blue_box", Crate, [0.6, 0.6, 0.2], [8.0, 5.15]),
                object("platform", Platform, [1.6, 1.6, 0.4], [8.0, 4.0]),
                object("red_box", Crate, [0.6, 0.6, 0.2], [3.0, 4.0]),
            ],
            goal_top_m: Some(0.4),
            goal_seen: true,
            gaps: Vec::new(),
            unseen_m: Vec::new(),
            looks: Vec::new(),
        };
        let (red, blue, platform) = (
            ObjectId::from("red_box"),
            ObjectId::from("blue_box"),
            ObjectId::from("platform"),
        );
        let advise = |plan: Vec<Primitive>| {
            let facts = AdvisorFacts {
                scene: scene.clone(),
                last: crate::facts::LastStep {
                    primitive: Primitive::walk_to(Target::point(1.0, 4.0)),
                    failed: None,
                    detail: String::new(),
                },
                new_objects: vec![blue.clone()],
                revised: Vec::new(),
                plan,
                steps_left: 10,
                alternatives: Vec::new(),
            };
            let a = OfflineModel::new().advise(&facts);
            (
                a["replan"].as_bool(),
                a["cognition"].as_str().map(str::to_owned),
            )
        };
        let climbs = |first: &ObjectId| {
            vec![
                Primitive::climb_onto(first.clone()),
                Primitive::climb_onto(platform.clone()),
            ]
        };
        // The red stair after a step west: push the red box beside the platform, climb (4 primitives). The
        // blue box stands beside the platform already: 3 primitives, shorter.
        let mut red_stair = vec![
            Primitive::walk_to(Target::point(2.0, 4.0)),
            Primitive::push_to(red.clone(), Target::beside(platform.clone(), Side::West)),
        ];
        red_stair.extend(climbs(&red));
        let new_object = Some("new_object".to_owned());
        assert_eq!(advise(red_stair.clone()), (Some(true), new_object.clone()));
        // The red stair without the step: as short as the blue one, no replan.
        assert_eq!(
            advise(red_stair[1..].to_vec()),
            (Some(false), new_object.clone())
        );
        // A plan that no longer works (the platform is too high to climb from the ground): replan.
        assert_eq!(
            advise(vec![Primitive::climb_onto(platform.clone())]),
            (Some(true), new_object)
        );
    }

    /// A field of a hundred boxes: the plain search stops on its evaluation budget (unbounded, its 600
    /// expansions took 6.3 million evaluations and 9.5 s there, `l5-s2026-018`), and the deep search, which
    /// would evaluate the same primitives again and stop sooner, is not run after it. After a plain search
    /// that ran out of expansions with evaluations to spare, it is.
    #[test]
    fn a_search_in_a_field_of_boxes_stops_on_its_budget_and_is_not_repeated_deeper() {
        let platform = ObjectId::from("platform");
        let mut objects: Vec<ModelObject> = (0..100)
            .map(|k| {
                let (i, j) = ((k % 10) as f64, (k / 10) as f64);
                ModelObject::new_box(
                    format!("box_{k}"),
                    Vec2::new(2.0 + 1.5 * i, 2.0 + 1.5 * j),
                    Vec3::new(0.5, 0.5, 0.2 * ((k % 3 + 1) as f64)),
                    true,
                )
            })
            .collect();
        objects.push(ModelObject::new_platform(
            platform.clone(),
            Vec2::new(18.8, 18.8),
            Vec3::new(1.6, 1.6, 0.8),
        ));
        let field = room([20.0, 20.0], Vec3::new(0.8, 0.8, 0.0), None, objects);
        let model = OfflineModel::new();
        let plain = model.search_with(&field, &platform, &model.limits(10), &SEARCH_BUDGET);
        assert_eq!(plain.stopped, Some(SearchStop::Evaluations));
        assert_eq!(Some(plain.evaluations), SEARCH_BUDGET.max_evaluations);
        assert!(!plain.deeper());
        let spare = Searched {
            plans: Vec::new(),
            stopped: Some(SearchStop::Expansions),
            evaluations: 20_000,
        };
        assert!(spare.deeper());
        let spent = Searched {
            evaluations: 100_000,
            ..spare.clone()
        };
        assert!(!spent.deeper());
        let complete = Searched {
            stopped: None,
            ..spare
        };
        assert!(!complete.deeper());
    }

    /// A robot by the middle of an empty room, sent "towards the middle", was sent to the next grid point
    /// over and back again at every proposal (eight walks on `l2-s2026-002` of the standard suite). A walk
    /// towards a point now brings the robot nearer to it, or is not offered.
    #[test]
    fn a_walk_towards_a_point_brings_the_robot_nearer() {
        let room = |x: f64, y: f64| room([8.0, 10.0], Vec3::new(x, y, 0.0), None, Vec::new());
        let middle = Vec2::new(4.0, 5.0);
        let anything = |_: &Plan| true;
        for (x, y) in [(3.5, 4.5), (4.5, 5.5)] {
            assert!(
                walk_towards(&room(x, y), middle, 1.0, 24, &anything).is_none(),
                "from ({x}, {y})"
            );
        }
        let far = walk_towards(&room(1.0, 1.0), middle, 1.0, 24, &anything).expect("a walk");
        let Primitive::WalkTo {
            target: Target::Point { x, y },
        } = &far.primitives[0]
        else {
            panic!("{far:?}");
        };
        assert!(Vec2::new(*x, *y).distance(middle) < 1.0, "{far:?}");
    }
}
