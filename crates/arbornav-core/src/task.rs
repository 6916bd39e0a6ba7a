//! What the robot is asked to do and what it is: the static part of an episode.

use crate::{ObjectId, Rect, Vec2};
use serde::{Deserialize, Serialize};

/// The body and limits of the robot. Defaults are a Unitree-Go2-class quadruped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotSpec {
    /// Body length along its heading, metres.
    pub length_m: f64,
    /// Body width, metres.
    pub width_m: f64,
    /// Standing height, metres.
    pub height_m: f64,
    /// Highest step the robot can climb, metres (the paper: 0.25).
    pub max_climb_m: f64,
    /// Radius within which objects can be seen, metres.
    pub sensing_range_m: f64,
    /// Horizontal field of view, degrees, centred on the heading.
    pub fov_deg: f64,
    /// Walking speed used to estimate durations, metres per second.
    pub walk_speed_m_s: f64,
    /// Pushing speed used to estimate durations, metres per second.
    pub push_speed_m_s: f64,
    /// How far (robot centre to an object's footprint) the robot may be to count as beside it, metres.
    pub reach_m: f64,
}

impl Default for RobotSpec {
    fn default() -> Self {
        Self {
            length_m: 0.70,
            width_m: 0.31,
            height_m: 0.40,
            max_climb_m: 0.25,
            sensing_range_m: 6.0,
            fov_deg: 120.0,
            walk_speed_m_s: 0.8,
            push_speed_m_s: 0.3,
            reach_m: 0.6,
        }
    }
}

impl RobotSpec {
    /// Radius of the disc the planner treats the robot as when it checks clearance, metres.
    pub fn clearance_radius_m(&self) -> f64 {
        self.width_m / 2.0 + 0.05
    }
}

/// The static description of an episode's task, as the planner may see it (no ground truth).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskSpec {
    /// Scenario name, e.g. "S1".
    pub name: String,
    /// The user's instruction in words.
    pub instruction: String,
    /// The object whose top is the goal (the platform).
    pub goal_object: ObjectId,
    /// The world bounds.
    pub bounds: Rect,
    /// The feasible area (simple polygon, counter-clockwise or clockwise) the robot must stay inside.
    pub area: Vec<Vec2>,
    pub robot: RobotSpec,
    /// An episode ends unsuccessfully after this many executed primitives (the paper: 10).
    pub max_primitives: u32,
}
