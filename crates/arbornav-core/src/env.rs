//! The interface between a planner and the world it acts in.

use crate::{ObjectId, ObjectKind, Observation, Primitive, SkillOutcome, TaskSpec, Vec3};
use serde::{Deserialize, Serialize};

/// A world the planner can drive: a simulator, a perfect controller, or a real robot stack.
///
/// The planner only ever sees [`Environment::task`] and the [`Observation`]s; ground truth stays inside.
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

    /// Ground truth for visualisation and recording only, never for planning. `None` if unavailable.
    fn snapshot(&self) -> Option<WorldSnapshot> {
        None
    }

    /// The motion of the last executed primitive as ground-truth frames, oldest first, each taken once:
    /// a physics executor returns the frames it sampled while a skill ran (at 30 Hz or more), so that a
    /// recording plays the motion back; an executor that sets states directly returns none. For
    /// visualisation and recording only, never for planning.
    fn take_motion(&mut self) -> Vec<WorldSnapshot> {
        Vec::new()
    }

    /// Why the environment cannot go on, once its controller or perception has failed (an embedder's
    /// `execute` or `observe` raised an error): the planner then ends the episode as a failure with this
    /// message instead of acting on a world it can no longer see. `None` while the environment works.
    fn fault(&self) -> Option<String> {
        None
    }
}

/// A body of the world in ground truth, for visualisation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodySnapshot {
    pub id: ObjectId,
    pub kind: ObjectKind,
    pub colour: String,
    /// Extents along x, y, z, metres.
    pub size_m: Vec3,
    /// Centre of the body (not of its footprint), metres.
    pub center_m: Vec3,
    /// Rotation about z, radians.
    pub yaw_rad: f64,
}

/// The whole world in ground truth at one instant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldSnapshot {
    pub time_s: f64,
    /// Robot body centre, metres.
    pub robot_center_m: Vec3,
    pub robot_yaw_rad: f64,
    /// Every body, sorted by id.
    pub bodies: Vec<BodySnapshot>,
}
