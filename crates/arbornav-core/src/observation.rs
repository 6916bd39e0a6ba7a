//! What the robot perceives after each step.

use crate::{ObjectId, PerceivedObject, Vec3};
use serde::{Deserialize, Serialize};

/// Where the robot is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotState {
    /// Centre of the footprint (x, y) and height of the surface it stands on (z), metres.
    pub position_m: Vec3,
    /// Heading, radians, counter-clockwise from +x.
    pub yaw_rad: f64,
    /// The object the robot stands on, `None` on the ground.
    pub standing_on: Option<ObjectId>,
}

/// A pose the robot looked from on its way during a primitive (docs/perception.md, "Seeing on the way"):
/// the body's centre with the height of the surface it stood on, and its heading.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewPose {
    pub position_m: Vec3,
    /// Heading, radians, counter-clockwise from +x.
    pub yaw_rad: f64,
}

/// An egocentric observation: the robot's state and every object it has seen so far (its memory), with
/// what changed since the previous observation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// 0 for the first observation, then one more after each executed primitive.
    pub step: u32,
    /// Simulated time since the start of the episode, seconds.
    pub time_s: f64,
    pub robot: RobotState,
    /// Every object seen so far, sorted by id; `visible` tells which are in view now.
    pub objects: Vec<PerceivedObject>,
    /// Objects seen for the first time in this observation, sorted.
    pub new_objects: Vec<ObjectId>,
    /// Objects whose estimated size, position or movability changed noticeably since the last observation,
    /// sorted (the triggers of the paper's "revaluation").
    pub revised_objects: Vec<ObjectId>,
    /// The poses the robot looked from on its way since the previous observation, in the order it passed
    /// them (empty when it does not see on the way): with `robot`, every pose this observation's memory was
    /// updated from, so that a planner can tell which parts of the area have been seen.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub seen_on_the_way: Vec<ViewPose>,
}

impl Observation {
    pub fn object(&self, id: &ObjectId) -> Option<&PerceivedObject> {
        self.objects.iter().find(|o| &o.id == id)
    }
}
