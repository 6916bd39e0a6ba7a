//! The simulated environment: one [`Environment`] over a pluggable [`Controller`].
//!
//! What every simulated episode shares is written here once: the task, the ground truth in a Rapier
//! [`World`], egocentric [`Perception`], the clock, the step count, the guard that the robot acts only on
//! objects it has seen, what the robot meets when something it has not seen stops it, and the rule that
//! the outcome never names an object it has not seen. A controller carries out the primitives: the
//! perfect controller of the paper's section 4.1 ([`crate::PerfectController`]) sets their effect directly;
//! `arbornav_skills::PolicyController` runs the skill policies in physics. A controller reports what
//! stopped the robot as data ([`ControlOutcome::met`]), not in prose.

use crate::perception::Perception;
use crate::scenario::Scenario;
use crate::world::World;
use arbornav_core::{
    Environment, FailureReason, ObjectId, Observation, Primitive, SkillOutcome, TaskSpec,
};
use arbornav_rules::SceneModel;
use arbornav_trace::{GroundTruth, WorldSnapshot};

/// What a controller acts on while it carries out a primitive: the ground truth, the robot's memory and
/// the clock. The controller moves the world and advances the clock; the environment owns the step count.
pub struct SimState {
    /// The static task (feasible area, robot, goal).
    pub task: TaskSpec,
    /// The ground truth.
    pub world: World,
    /// The robot's perception and memory: a controller records there what an attempt taught (a box is
    /// (im)movable, a box was pushed).
    pub perception: Perception,
    /// Simulated time since the start, seconds.
    pub time_s: f64,
    /// Frames of the ground truth while the current primitive runs, for recordings (a controller that
    /// integrates motion adds them; the environment clears them before each primitive).
    pub motion: Vec<WorldSnapshot>,
}

impl SimState {
    /// The full-information model of the world as it is now.
    pub fn ground_truth_model(&self) -> SceneModel {
        crate::perfect::ground_truth_model(&self.task, &self.world)
    }
}

/// What a controller reports of one primitive.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlOutcome {
    /// `None` on success.
    pub failure: Option<FailureReason>,
    /// A sentence for people and for the advisor. It may name any object by its id: the environment
    /// hides the names of those the robot has not seen.
    pub detail: String,
    /// Simulated time the attempt took, seconds.
    pub duration_s: f64,
    /// The objects that stopped the robot, seen or not: the ones it had not seen it has now met (they are
    /// in its memory from the next observation on).
    pub met: Vec<ObjectId>,
}

impl ControlOutcome {
    pub fn succeeded(detail: impl Into<String>, duration_s: f64) -> Self {
        Self {
            failure: None,
            detail: detail.into(),
            duration_s,
            met: Vec::new(),
        }
    }

    pub fn failed(reason: FailureReason, detail: impl Into<String>, duration_s: f64) -> Self {
        Self {
            failure: Some(reason),
            detail: detail.into(),
            duration_s,
            met: Vec::new(),
        }
    }

    /// The same outcome, with the objects that stopped the robot.
    pub fn met(mut self, met: Vec<ObjectId>) -> Self {
        self.met = met;
        self
    }
}

/// Carries out primitives in a [`SimState`]: the part of a simulated environment that differs between
/// the perfect controller and the policies in physics.
pub trait Controller {
    /// Called once, on the state of the episode's start.
    fn start(&mut self, _state: &SimState) {}

    /// Carries out `primitive`, whose objects the robot has all seen. A failed primitive leaves the world
    /// as the attempt left it.
    fn run(&mut self, state: &mut SimState, primitive: &Primitive) -> ControlOutcome;
}

/// A simulated [`Environment`] (and [`GroundTruth`] for recordings): a scenario's world, perceived by the
/// robot, acted on by a [`Controller`].
///
/// * The robot can only act on objects it has seen (`UnknownObject` otherwise), and outcome details never
///   name objects it has not seen.
/// * Every executed primitive counts as a step, failed or not. The environment does not stop at
///   `TaskSpec::max_primitives`: the episode runner does.
/// * It expects a validated scenario (every `Scenario` constructor validates; after editing the public
///   fields of one, call [`Scenario::validate`]).
pub struct SimEnv<C> {
    state: SimState,
    controller: C,
    /// Primitives executed so far (successful or not): the step index of the next observation.
    executed: u32,
}

impl<C: Controller> SimEnv<C> {
    /// A fresh episode of `scenario` carried out by `controller`; `seed` picks the perception noise (same
    /// seed, same observations).
    pub fn with_controller(scenario: &Scenario, seed: u64, mut controller: C) -> Self {
        let state = SimState {
            task: scenario.task(),
            world: World::new(scenario),
            perception: Perception::new(scenario, seed),
            time_s: 0.0,
            motion: Vec::new(),
        };
        controller.start(&state);
        Self {
            state,
            controller,
            executed: 0,
        }
    }

    /// The full-information model of the world as it is now (for the reference planner and for checking
    /// primitives; never hand it to a planner under test).
    pub fn ground_truth_model(&self) -> SceneModel {
        self.state.ground_truth_model()
    }

    /// The ground truth (read-only).
    pub fn world(&self) -> &World {
        &self.state.world
    }

    /// The robot's perception and memory (read-only).
    pub fn perception(&self) -> &Perception {
        &self.state.perception
    }

    /// The controller (read-only).
    pub fn controller(&self) -> &C {
        &self.controller
    }

    /// The state and the controller, mutable: to stage a scene (place the robot, move a box) in a test or
    /// a tool. It bypasses perception and the clock's bookkeeping; never hand it to a planner under test.
    pub fn parts_mut(&mut self) -> (&mut SimState, &mut C) {
        (&mut self.state, &mut self.controller)
    }

    /// Primitives executed so far, failed ones included.
    pub fn executed(&self) -> u32 {
        self.executed
    }

    /// Simulated time since the start, seconds.
    pub fn time_s(&self) -> f64 {
        self.state.time_s
    }

    fn carry_out(&mut self, primitive: &Primitive) -> SkillOutcome {
        // The robot can only act on what it has seen: an unseen object is unknown to it even if it exists.
        for id in primitive.objects() {
            if !self.state.perception.knows(id) {
                return SkillOutcome::failed(
                    FailureReason::UnknownObject,
                    format!("the robot has not seen any object called `{id}`"),
                    0.0,
                );
            }
        }
        let outcome = self.controller.run(&mut self.state, primitive);
        let detail = hide_unseen(&self.state, &outcome.detail);
        // What stopped the robot, it has now met: it is in memory from the next observation on.
        let state = &mut self.state;
        let met: Vec<ObjectId> = state
            .world
            .objects()
            .map(|o| o.id.clone())
            .filter(|id| !state.perception.knows(id) && outcome.met.contains(id))
            .collect();
        for id in met {
            state
                .perception
                .encounter(&id, &state.world, self.executed.saturating_add(1));
        }
        SkillOutcome {
            failure: outcome.failure,
            detail,
            duration_s: outcome.duration_s,
        }
    }
}

impl<C: Controller> Environment for SimEnv<C> {
    fn task(&self) -> &TaskSpec {
        &self.state.task
    }

    fn observe(&mut self) -> Observation {
        self.state
            .perception
            .observe(&self.state.world, self.executed, self.state.time_s)
    }

    fn execute(&mut self, primitive: &Primitive) -> SkillOutcome {
        self.state.motion.clear();
        let outcome = self.carry_out(primitive);
        self.executed = self.executed.saturating_add(1);
        outcome
    }

    fn goal_reached(&self) -> bool {
        self.state.world.robot().standing_on.as_ref() == Some(&self.state.task.goal_object)
    }
}

impl<C: Controller> GroundTruth for SimEnv<C> {
    fn snapshot(&self) -> Option<WorldSnapshot> {
        Some(self.state.world.snapshot(self.state.time_s))
    }

    fn take_motion(&mut self) -> Vec<WorldSnapshot> {
        std::mem::take(&mut self.state.motion)
    }
}

/// A controller explains outcomes with object ids ("would overlap green_box"); an object the robot has not
/// seen must not leak to the planner that way, so its name becomes "an unseen obstacle".
fn hide_unseen(state: &SimState, detail: &str) -> String {
    let mut unseen: Vec<&str> = state
        .world
        .objects()
        .map(|o| o.id.as_str())
        .filter(|id| !state.perception.knows(&(*id).into()))
        .collect();
    // Longest first, so that `box_10` is replaced before `box_1` could match inside it.
    unseen.sort_by(|a, b| b.len().cmp(&a.len()).then(a.cmp(b)));
    let mut text = detail.to_string();
    for id in unseen {
        text = replace_word(&text, id, "an unseen obstacle");
    }
    text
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
