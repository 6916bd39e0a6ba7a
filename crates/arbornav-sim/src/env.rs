//! The perfect-controller executor of the paper's section 4.1.
//!
//! A primitive's feasibility is decided on ground truth by the one implementation of the skill rules,
//! [`arbornav_rules::SceneModel`] (the FEASIBILITY rules), and a feasible primitive's outcome is set directly
//! in the world (robot pose, moved box): "we assume a perfect low-level motion controller and directly set
//! the robot and environment state". The planner sees only [`Environment::task`] and the observations.

use crate::perception::Perception;
use crate::scenario::Scenario;
use crate::world::{TruthObject, World};
use arbornav_core::{
    Environment, FailureReason, Movability, ObjectId, Observation, Primitive, SkillOutcome,
    TaskSpec,
};
use arbornav_rules::{
    Infeasible, SceneModel, SearchBudget, SearchLimits, SearchResult, SearchStop,
    shortest_plans_within,
};
use arbornav_trace::{GroundTruth, WorldSnapshot};

/// The perfect-controller environment: ground truth in a Rapier [`World`], egocentric [`Perception`], and
/// feasibility from [`SceneModel`] on ground truth.
///
/// * The robot can only act on objects it has seen (`UnknownObject` otherwise), and outcome details never
///   name objects it has not seen.
/// * A failed primitive changes nothing but the clock (a failed push on an immovable box teaches the robot
///   that it is immovable); a successful one sets the robot and the moved box directly.
/// * Every executed primitive counts as a step, failed or not. The environment does not stop at
///   `TaskSpec::max_primitives`: the episode runner does.
/// * It expects a validated scenario (every `Scenario` constructor validates; after editing the public
///   fields of one, call [`Scenario::validate`]).
pub struct PerfectEnv {
    task: TaskSpec,
    world: World,
    perception: Perception,
    /// Primitives executed so far (successful or not): the step index of the next observation.
    executed: u32,
    time_s: f64,
}

impl PerfectEnv {
    /// A fresh episode of `scenario`; `seed` picks the perception noise (same seed, same observations).
    pub fn new(scenario: &Scenario, seed: u64) -> Self {
        Self {
            task: scenario.task(),
            world: World::new(scenario),
            perception: Perception::new(scenario, seed),
            executed: 0,
            time_s: 0.0,
        }
    }

    /// The full-information model of the world as it is now (for the reference planner and for checking
    /// primitives; never hand it to a planner under test).
    pub fn ground_truth_model(&self) -> SceneModel {
        ground_truth_model(&self.task, &self.world)
    }

    /// The ground truth (read-only).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The robot's perception and memory (read-only).
    pub fn perception(&self) -> &Perception {
        &self.perception
    }

    /// Primitives executed so far, failed ones included.
    pub fn executed(&self) -> u32 {
        self.executed
    }

    /// Simulated time since the start, seconds.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    fn run(&mut self, primitive: &Primitive) -> SkillOutcome {
        // The robot can only act on what it has seen: an unseen object is unknown to it even if it exists.
        for id in primitive.objects() {
            if !self.perception.knows(id) {
                return SkillOutcome::failed(
                    FailureReason::UnknownObject,
                    format!("the robot has not seen any object called `{id}`"),
                    0.0,
                );
            }
        }
        let model = self.ground_truth_model();
        match model.check(primitive) {
            Err(infeasible) => {
                let infeasible = self.as_the_robot_meets_it(&model, primitive, infeasible);
                if infeasible.reason == FailureReason::Immovable
                    && let Primitive::PushTo { object, .. } = primitive
                {
                    self.perception
                        .learn_movability(object, Movability::Immovable);
                }
                self.time_s += infeasible.duration_s;
                let detail = self.hide_unseen(&infeasible.detail);
                // What stopped the robot, it has now met: it is in memory from the next observation on.
                let mut met: Vec<ObjectId> = self
                    .world
                    .objects()
                    .map(|o| o.id.clone())
                    .filter(|id| !self.perception.knows(id))
                    .filter(|id| infeasible.blockers.contains(id))
                    .collect();
                if infeasible.blockers.is_empty() {
                    met = self.unseen_on_the_way(primitive);
                }
                for id in met {
                    self.perception
                        .encounter(&id, &self.world, self.executed.saturating_add(1));
                }
                SkillOutcome::failed(infeasible.reason, detail, infeasible.duration_s)
            }
            Ok(effect) => {
                if let Some((id, to)) = &effect.moved {
                    let from = self.world.object(id).map(|o| o.position_m);
                    self.world.move_object(id, *to);
                    if let Some(from) = from {
                        self.perception.note_pushed(id, *to - from, &self.world);
                    }
                    self.perception.learn_movability(id, Movability::Movable);
                }
                self.world.set_robot(effect.robot.clone());
                self.time_s += effect.duration_s;
                let detail = self.hide_unseen(&effect.detail);
                SkillOutcome::succeeded(detail, effect.duration_s)
            }
        }
    }

    /// How a primitive the ground truth refuses fails for a robot that knows only what it has seen. When
    /// the objects it knows already refuse it, the robot refuses at once, for those reasons (it meets
    /// nothing new). Otherwise it tries the way it believes free: a push on the route it would choose,
    /// failing as that route fails (an immovable box is found immovable however full the way behind it;
    /// a blocked L-route names what blocks it, not what blocks the straight one).
    fn as_the_robot_meets_it(
        &self,
        truth: &SceneModel,
        primitive: &Primitive,
        infeasible: Infeasible,
    ) -> Infeasible {
        match self.known_part(truth, &[]).check(primitive) {
            Err(refused) => refused,
            Ok(effect) => match primitive {
                Primitive::PushTo { object, target } => truth
                    .check_push_along(object, target, &effect.box_path)
                    .err()
                    .unwrap_or(infeasible),
                _ => infeasible,
            },
        }
    }

    /// The ground truth with only the objects the robot knows (and `also`): the world as the robot's
    /// controller can plan in it.
    fn known_part(&self, truth: &SceneModel, also: &[ObjectId]) -> SceneModel {
        let mut known = truth.clone();
        known
            .objects
            .retain(|o| self.perception.knows(&o.id) || also.contains(&o.id));
        known
    }

    /// A primitive that failed with no object to blame (no path for the walk, no way to the side a push
    /// starts from) but would run if the objects the robot has not seen were not there: the unseen objects
    /// the robot meets trying, as a robot that walks the way it believes free and meets what closes it
    /// (within its half width and 0.1 m of its path), then tries the next way, until none is left. Empty
    /// when the failure does not depend on unseen objects.
    fn unseen_on_the_way(&self, primitive: &Primitive) -> Vec<ObjectId> {
        let truth = self.ground_truth_model();
        let clearance = self.task.robot.width_m / 2.0 + 0.1;
        let mut met: Vec<ObjectId> = Vec::new();
        while let Ok(effect) = self.known_part(&truth, &met).check(primitive) {
            let near_path = |o: &crate::world::TruthObject| {
                let footprint = o.footprint();
                effect
                    .robot_path
                    .windows(2)
                    .any(|w| footprint.distance_to_segment(w[0], w[1]) <= clearance)
            };
            let more: Vec<ObjectId> = self
                .world
                .objects()
                .filter(|o| !self.perception.knows(&o.id) && !met.contains(&o.id))
                .filter(|o| near_path(o))
                .map(|o| o.id.clone())
                .collect();
            if more.is_empty() {
                break;
            }
            met.extend(more);
        }
        met.sort();
        met
    }

    /// The ground-truth rules explain failures with object names ("would overlap green_box"); an object the
    /// robot has not seen must not leak to the planner that way, so its name becomes "an unseen obstacle".
    fn hide_unseen(&self, detail: &str) -> String {
        let mut unseen: Vec<&str> = self
            .world
            .objects()
            .map(|o| o.id.as_str())
            .filter(|id| !self.perception.knows(&(*id).into()))
            .collect();
        // Longest first, so that `box_10` is replaced before `box_1` could match inside it.
        unseen.sort_by(|a, b| b.len().cmp(&a.len()).then(a.cmp(b)));
        let mut text = detail.to_string();
        for id in unseen {
            text = replace_word(&text, id, "an unseen obstacle");
        }
        text
    }
}

impl Environment for PerfectEnv {
    fn task(&self) -> &TaskSpec {
        &self.task
    }

    fn observe(&mut self) -> Observation {
        self.perception
            .observe(&self.world, self.executed, self.time_s)
    }

    fn execute(&mut self, primitive: &Primitive) -> SkillOutcome {
        let outcome = self.run(primitive);
        self.executed = self.executed.saturating_add(1);
        outcome
    }

    fn goal_reached(&self) -> bool {
        self.world.robot().standing_on.as_ref() == Some(&self.task.goal_object)
    }
}

impl GroundTruth for PerfectEnv {
    fn snapshot(&self) -> Option<WorldSnapshot> {
        Some(self.world.snapshot(self.time_s))
    }
}

fn ground_truth_model(task: &TaskSpec, world: &World) -> SceneModel {
    world.scene_model(task, world.objects().map(TruthObject::model).collect())
}

/// Primitive evaluations the reference planner may spend ([`SearchBudget::max_evaluations`]): the
/// deterministic bound of [`reference_plan`], the same on every machine. The paper's scenarios need at most
/// a few thousand; a 100-box field reaches it within a few seconds of a release build.
pub const REFERENCE_MAX_EVALUATIONS: u64 = 200_000;

/// Wall time the reference planner may spend, a safety net behind [`REFERENCE_MAX_EVALUATIONS`] (a result
/// it stopped says so: [`SearchStop::Time`]).
pub const REFERENCE_TIME_LIMIT: std::time::Duration = std::time::Duration::from_secs(5);

/// The budget of [`reference_plan`]: [`REFERENCE_MAX_EVALUATIONS`] evaluations, [`REFERENCE_TIME_LIMIT`].
pub fn reference_budget() -> SearchBudget {
    SearchBudget {
        max_evaluations: Some(REFERENCE_MAX_EVALUATIONS),
        time_limit: Some(REFERENCE_TIME_LIMIT),
    }
}

/// The full-information shortest plans of a scenario from its start (at most
/// [`SearchLimits::default`]'s 10 primitives), or, when `plans` is empty and `complete` is true, the proof
/// that none exists; within [`reference_budget`] (a result that ran out is not `complete`: see
/// [`Reference::of`]). This is the yardstick the planners are measured against.
pub fn reference_plan(scenario: &Scenario) -> SearchResult {
    reference_plan_within(scenario, &reference_budget())
}

/// [`reference_plan`] within another budget (the scenario generator labels its scenes with evaluations
/// only, so that a label never depends on the machine's speed).
pub fn reference_plan_within(scenario: &Scenario, budget: &SearchBudget) -> SearchResult {
    let world = World::new(scenario);
    let task = scenario.task();
    let model = ground_truth_model(&task, &world);
    shortest_plans_within(&model, &task.goal_object, &SearchLimits::default(), budget)
}

/// What the reference planner established about a scenario: its label in tables and suites.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reference {
    /// A shortest plan of this many primitives (proven: every shorter length was searched in full).
    Optimum { length: usize },
    /// No plan of at most the search's length exists (proven).
    Infeasible,
    /// The budget ran out first: no plan is shorter than `lower_bound`; `found` is the length of a plan it
    /// found anyway that is longer than the bound (none so far: `None`).
    Unproven {
        lower_bound: usize,
        found: Option<usize>,
        stopped: SearchStop,
    },
}

impl Reference {
    /// The label of a search result.
    pub fn of(result: &SearchResult) -> Reference {
        match result.plans.first() {
            Some(p) if result.length_proven() => Reference::Optimum { length: p.len() },
            None if result.complete => Reference::Infeasible,
            first => Reference::Unproven {
                lower_bound: result.lower_bound,
                found: first.map(|p| p.len()),
                stopped: result.stopped.unwrap_or(SearchStop::Expansions),
            },
        }
    }

    /// The proven optimum's length, if there is one.
    pub fn optimum(&self) -> Option<usize> {
        match self {
            Reference::Optimum { length } => Some(*length),
            _ => None,
        }
    }

    /// Whether a plan is known to exist (proven optimum, or a plan found within the budget).
    pub fn solvable(&self) -> Option<bool> {
        match self {
            Reference::Optimum { .. } | Reference::Unproven { found: Some(_), .. } => Some(true),
            Reference::Infeasible => Some(false),
            Reference::Unproven { found: None, .. } => None,
        }
    }

    /// The short form tables print after "opt": `4`, `none` (proven infeasible), `≥5?` (unproven, nothing
    /// found), `5..7?` (unproven, a plan of 7 found).
    pub fn short(&self) -> String {
        match self {
            Reference::Optimum { length } => length.to_string(),
            Reference::Infeasible => "none".to_string(),
            Reference::Unproven {
                lower_bound,
                found: None,
                ..
            } => format!("≥{lower_bound}?"),
            Reference::Unproven {
                lower_bound,
                found: Some(n),
                ..
            } => format!("{lower_bound}..{n}?"),
        }
    }
}

/// Replaces whole-word occurrences of `word` (an object id: letters, digits, `_`, `-`).
fn replace_word(text: &str, word: &str, with: &str) -> String {
    if word.is_empty() {
        return text.to_string();
    }
    let is_id_char = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find(word) {
        let (before, after) = rest.split_at(i);
        let tail = &after[word.len()..];
        let starts_word = !before.chars().next_back().is_some_and(is_id_char);
        let ends_word = !tail.chars().next().is_some_and(is_id_char);
        out.push_str(before);
        out.push_str(if starts_word && ends_word { with } else { word });
        rest = tail;
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::replace_word;

    #[test]
    fn only_whole_ids_are_replaced() {
        assert_eq!(
            replace_word("box_1 hits box_10", "box_1", "X"),
            "X hits box_10"
        );
        assert_eq!(replace_word("(green_box)", "green_box", "X"), "(X)");
        assert_eq!(replace_word("", "a", "X"), "");
    }
}
