//! # arbornav-sim
//!
//! The simulated world of arbornav, the perfect-controller setting of the paper's section 4.1.
//!
//! - [`Scenario`]: a TOML scenario file (world bounds, feasible area, goal platform, robot, objects with
//!   hidden ground truth, perception settings), validated with every problem reported; the four scenarios
//!   of the paper are built in ([`Scenario::builtin`]).
//! - [`World`]: the ground truth, mirrored in a Rapier world for ray casts.
//! - [`Perception`]: egocentric sensing with range, field of view, occlusion and seeded size noise that
//!   shrinks with distance, plus the robot's memory.
//!
//! ```
//! use arbornav_sim::{Perception, Scenario, World};
//!
//! let scenario = Scenario::builtin("s1").unwrap();
//! assert_eq!(scenario.name, "S1");
//! let world = World::new(&scenario);
//! let mut perception = Perception::new(&scenario, 7);
//! let first = perception.observe(&world, 0, 0.0);
//! // The robot sees the platform (over the low wall) and the blue box in the nearer corridor.
//! assert!(first.object(&"platform".into()).is_some());
//! assert!(first.object(&"blue_box".into()).is_some());
//! ```

mod env;
mod error;
mod perception;
mod scenario;
mod world;

pub use env::{PerfectEnv, reference_plan};
pub use error::{Problem, ScenarioError};
pub use perception::{Perception, Sighting};
pub use scenario::{
    DEFAULT_BOX_MASS_KG, DEFAULT_FRICTION, DEFAULT_MAX_PRIMITIVES, DEFAULT_SENSOR_HEIGHT_M,
    ObjectSpec, PerceptionConfig, Scenario, StartPose, builtin_names,
};
pub use world::{TruthObject, World};
