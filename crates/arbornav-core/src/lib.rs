//! # arbornav-core
//!
//! The shared vocabulary of arbornav: typed ids, objects as the robot perceives them, the typed primitive
//! skills (walk to a target, push an object to a target, climb onto an object) and their targets,
//! observations, skill outcomes, and the [`Environment`] trait that a planner drives.
//!
//! It is vocabulary only: the skill rules that decide whether a primitive is feasible, the walking grid
//! and the shortest-plan search over them are in `arbornav-rules`.
//!
//! This crate depends on nothing heavy (serde and thiserror), so that a robot stack can embed the planner
//! without a physics engine or an async runtime.
//!
//! ```
//! use arbornav_core::{Primitive, Side, Target};
//!
//! // "Push the red box next to the platform's west side, then climb it."
//! let plan = vec![
//!     Primitive::push_to("red_box", Target::beside("platform", Side::West)),
//!     Primitive::walk_to(Target::beside("red_box", Side::West)),
//!     Primitive::climb_onto("red_box"),
//!     Primitive::climb_onto("platform"),
//! ];
//! assert_eq!(plan[2].to_string(), "climb_onto red_box");
//! // Plans travel as JSON, the same form a language model writes.
//! let json = serde_json::to_string(&plan[0]).unwrap();
//! let back: Primitive = serde_json::from_str(&json).unwrap();
//! assert_eq!(back, plan[0]);
//! ```

mod env;
mod geometry;
mod ids;
mod object;
mod observation;
mod outcome;
mod primitive;
pub mod seed;
mod task;

pub use env::Environment;
pub use geometry::{
    Rect, Side, Vec2, Vec3, compass, distance_to_polygon_boundary, distance_to_segment,
    half_extent_along, nearest_on_segment, point_in_polygon, wrap_angle,
};
pub use ids::ObjectId;
pub use object::{COLOUR_NAMES, Movability, ObjectKind, PerceivedObject, colour_rgb, parse_colour};
pub use observation::{Observation, RobotState, ViewPose};
pub use outcome::{FailureReason, SkillOutcome};
pub use primitive::{Primitive, PrimitiveError, SkillKind, TARGET_GRID_M, Target};
pub use task::{RobotSpec, TaskSpec};
