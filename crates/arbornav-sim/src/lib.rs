//! # arbornav-sim
//!
//! The simulated world of arbornav, the perfect-controller setting of the paper's section 4.1.
//!
//! - [`Scenario`]: a TOML scenario file (world bounds, feasible area, goal platform, robot, objects with
//!   hidden ground truth, perception settings), validated with every problem reported; the four scenarios
//!   of the paper are built in ([`Scenario::builtin`]).
//! - [`World`]: the ground truth, mirrored in a Rapier world for ray casts.
//! - [`Perception`]: egocentric sensing with range, field of view, occlusion and seeded size noise that
//!   shrinks with distance, plus the robot's memory (see `docs/perception.md`).
//! - [`SimEnv`]: the simulated [`arbornav_core::Environment`] (task, world, perception, clock, the
//!   seen-objects-only guard), written once over a pluggable [`Controller`].
//! - [`PerfectEnv`] = `SimEnv<`[`PerfectController`]`>`: primitives are checked on ground truth by the one
//!   implementation of the skill rules ([`arbornav_rules::SceneModel`]) and their effect is set directly in
//!   the world (`arbornav_skills::PhysicsEnv` is the same environment over the policies in physics).
//! - [`reference_plan`]: the full-information shortest plan.
//!
//! Depends on rapier3d; a planner that only needs the vocabulary depends on `arbornav-core` alone.
//!
//! ```
//! use arbornav_core::{Environment, FailureReason, Primitive, Side, Target};
//! use arbornav_sim::{PerfectEnv, Scenario, reference_plan};
//!
//! let scenario = Scenario::builtin("s1").unwrap();
//! let mut env = PerfectEnv::new(&scenario, 7);
//! let first = env.observe();
//! // The robot sees the platform (over the low wall) and both corridor boxes; movability is unknown.
//! assert!(first.object(&"platform".into()).is_some());
//! assert!(first.object(&"blue_box".into()).is_some());
//! // The nearer blue box does not move: the world is unchanged and the robot now knows it.
//! let out = env.execute(&Primitive::push_to("blue_box", Target::point(5.5, 5.0)));
//! assert_eq!(out.failure, Some(FailureReason::Immovable));
//! assert!(env.observe().revised_objects.contains(&"blue_box".into()));
//! // The reference planner knows the truth: three primitives, with the red box as the stair.
//! let best = &reference_plan(&scenario).plans[0];
//! for p in &best.primitives {
//!     assert!(env.execute(p).is_success());
//! }
//! assert!(env.goal_reached());
//! ```

mod env;
mod error;
pub mod generate;
mod locomotion;
mod perception;
mod perfect;
mod reference;
mod scenario;
mod world;

pub use env::{ControlOutcome, Controller, SimEnv, SimState};
pub use error::{Problem, ScenarioError};
pub use locomotion::{Locomotion, LocomotionLimits, StepReport, VelocityCommand};
pub use perception::{GLIMPSE_SPACING_M, Perception, Sighting};
pub use perfect::{PerfectController, PerfectEnv};
pub use reference::{
    REFERENCE_MAX_EVALUATIONS, REFERENCE_TIME_LIMIT, Reference, reference_budget, reference_plan,
    reference_plan_within,
};
pub use scenario::{
    DEFAULT_BOX_MASS_KG, DEFAULT_FRICTION, DEFAULT_MAX_PRIMITIVES, DEFAULT_SENSOR_HEIGHT_M,
    MAX_WORLD_EXTENT_M, MIN_EXTENT_M, ObjectSpec, PerceptionConfig, Scenario, StartPose,
    builtin_names,
};
pub use world::{TruthObject, World};
