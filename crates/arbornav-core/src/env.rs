//! The interface between a planner and the world it acts in.

use crate::{Observation, Primitive, SkillOutcome, TaskSpec};

/// A world the planner can drive: a simulator, a perfect controller, or a real robot stack.
///
/// The planner only ever sees [`Environment::task`] and the [`Observation`]s; ground truth stays inside. A
/// simulator that can show its ground truth for a recording says so through `arbornav_trace::GroundTruth`,
/// which the code that runs the episode (not the planner) reads.
pub trait Environment {
    /// The static task description.
    fn task(&self) -> &TaskSpec;

    /// Perceives the world from the robot's current pose and returns the updated memory.
    fn observe(&mut self) -> Observation;

    /// Executes one primitive. A failed primitive leaves the world as it was (perfect controller) or as the
    /// failed attempt left it (physics), and says why.
    fn execute(&mut self, primitive: &Primitive) -> SkillOutcome;

    /// Whether the robot stands in the goal region.
    fn goal_reached(&self) -> bool;

    /// Why the environment cannot go on, once its controller or perception has failed (an embedder's
    /// `execute` or `observe` raised an error): the planner then ends the episode as a failure with this
    /// message instead of acting on a world it can no longer see. `None` while the environment works.
    fn fault(&self) -> Option<String> {
        None
    }
}
