//! # arbornav-skills
//!
//! The skills of arbornav executed in physics (the paper's §3.2): walk_to, push_to and climb_onto as small
//! ONNX policies, trained offline with PPO in this crate's own vectorized environments ([`train`]), run
//! at [`CONTROL_HZ`] on the robot's locomotion layer in Rapier (`arbornav_sim::Locomotion`). The graphs
//! are run in one fixed order of f32 operations, so a policy acts the same bits on every CPU (tract's
//! kernels, chosen by CPU, did not; tract-onnx still reads the file).
//!
//! - [`SkillGoal`] / [`SkillLayout`]: what each policy observes and when its skill is done, the one
//!   definition shared by training, loading and execution.
//! - [`train::SkillVecEnv`]: randomized scenes of one skill, many at once, for a PPO trainer.
//! - [`Policy`] / [`PolicySet`]: an ONNX graph and its JSON sidecar (`docs/policies.md`), checked at load
//!   time; [`PolicySet::builtin`] loads the committed `policies/`, built into the binary (or the folder
//!   named by `ARBORNAV_POLICIES`).
//! - [`PhysicsEnv`]: the physics executor, an [`arbornav_core::Environment`] (and an
//!   [`arbornav_trace::GroundTruth`] for recordings) like the perfect controller,
//!   whose primitives are run closed loop by the policies and fail for physical reasons (`docs/robot.md`).
//!
//! ```
//! use arbornav_core::{Environment, FailureReason, Primitive, Target};
//! use arbornav_trace::GroundTruth;
//! use arbornav_sim::Scenario;
//! use arbornav_skills::{PhysicsEnv, PolicyController, PolicySet};
//!
//! let scenario = Scenario::builtin("S1").unwrap();
//! let mut env = PhysicsEnv::with_controller(&scenario, 0, PolicyController::new(PolicySet::builtin().unwrap()));
//! env.observe();
//! // The blue box is anchored: pushing it fails, and physics says why.
//! let out = env.execute(&Primitive::push_to("blue_box", Target::point(5.7, 5.0)));
//! assert_eq!(out.failure, Some(FailureReason::Immovable));
//! // The red box leaves its corridor: the robot walks behind it and pushes it 1.2 m east.
//! let out = env.execute(&Primitive::push_to("red_box", Target::point(5.7, 1.0)));
//! assert!(out.is_success(), "{out:?}");
//! let red = env.world().object(&"red_box".into()).unwrap().position_m;
//! assert!((red.x - 5.7).abs() <= 0.1 && (red.y - 1.0).abs() <= 0.1);
//! // The motion of the skill, 50 frames a second, for the recorder.
//! assert!(env.take_motion().len() as f64 >= 30.0 * out.duration_s);
//! ```
mod error;
mod executor;
mod fingerprint;
mod graph;
mod policy;
mod skill;
pub mod train;

pub use error::SkillError;
pub use executor::{PhysicsConfig, PhysicsEnv, PolicyController};
pub use fingerprint::simulator_fingerprint;
pub use policy::{
    ActionSpec, EMBEDDED_POLICIES, Evaluation, ObservationSpec, Policy, PolicySet, SIDECAR_FORMAT,
    Sidecar,
};
pub use skill::{
    ACTION_NAMES, ACTION_SCALE, CLIMB_INSET_M, CONTROL_HZ, PHYSICS_HZ, PUSH_REST_M_S,
    PUSH_TOLERANCE_M, RAY_HEIGHT_M, RAY_RANGE_M, RAYS, SUBSTEPS, SkillGoal, SkillLayout,
    WALK_TOLERANCE_M, WALK_YAW_TOLERANCE_RAD, gait_steps_up, max_episode_steps, range_rays,
};
