//! # arbornav-rules
//!
//! The skill rules of arbornav's world, written once: [`SceneModel`] checks and applies a primitive (walk
//! to a target, push a box to a target, climb onto an object) on a model of the scene, ground truth or
//! beliefs alike; a walking occupancy grid gives its paths; and [`shortest_plans`] searches primitive
//! sequences over it.
//!
//! Four callers share them: the perfect controller (on ground truth), the reference planner (on ground
//! truth, exhaustively), the offline backend and the prompts' computed facts (on the robot's beliefs), and
//! the physics executor (on its map, to resolve targets and plan paths). The vocabulary they speak is
//! `arbornav-core`'s.
//!
//! ```
//! use arbornav_core::{Primitive, Rect, RobotSpec, RobotState, Side, Target, Vec2, Vec3};
//! use arbornav_rules::{ModelObject, SceneModel};
//!
//! let area = vec![Vec2::new(0.0, 0.0), Vec2::new(6.0, 0.0), Vec2::new(6.0, 4.0), Vec2::new(0.0, 4.0)];
//! let bounds = Rect { min: Vec2::new(0.0, 0.0), max: Vec2::new(6.0, 4.0) };
//! let robot = RobotState { position_m: Vec3::new(0.5, 2.0, 0.0), yaw_rad: 0.0, standing_on: None };
//! let objects = vec![
//!     ModelObject::new_box("red_box", Vec2::new(2.0, 2.0), Vec3::new(0.6, 0.6, 0.2), true),
//!     ModelObject::new_platform("platform", Vec2::new(5.0, 2.0), Vec3::new(1.0, 2.0, 0.4)),
//! ];
//! let model = SceneModel::new(area, bounds, RobotSpec::default(), robot, objects);
//! // The platform is too high to climb from the ground...
//! assert!(model.check(&Primitive::climb_onto("platform")).is_err());
//! // ...but the box can be pushed beside it.
//! let push = Primitive::push_to("red_box", Target::beside("platform", Side::West));
//! assert!(model.check(&push).is_ok());
//! ```

mod feasibility;
mod grid;
mod search;

pub use feasibility::{
    BESIDE_MARGIN_M, CLIMB_DURATION_S, Effect, Infeasible, ModelObject, NOISE_OVERLAP_M,
    PUSH_ATTEMPT_S, PUSH_GAP_M, SceneModel, WALK_CELL_M,
};
pub use search::{
    Plan, SearchBudget, SearchLimits, SearchResult, SearchStop, candidate_primitives,
    shortest_plans, shortest_plans_within,
};
