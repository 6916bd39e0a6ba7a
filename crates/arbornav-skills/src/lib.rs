//! # arbornav-skills
//!
//! The skills of arbornav executed in physics (the paper's §3.2): walk_to, push_to and climb_onto as small
//! ONNX policies, trained offline with PPO in this crate's own vectorized environments ([`train`]), run
//! with tract at [`CONTROL_HZ`] on the robot's locomotion layer in Rapier (`arbornav_sim::Locomotion`).
//!
//! - [`SkillGoal`] / [`SkillLayout`]: what each policy observes and when its skill is done, the one
//!   definition shared by training, loading and execution.
//! - [`train::SkillVecEnv`]: randomized scenes of one skill, many at once, for a PPO trainer.
mod error;
mod executor;
mod policy;
mod skill;
pub mod train;

pub use error::SkillError;
pub use executor::{PhysicsConfig, PhysicsEnv};
pub use policy::{
    ActionSpec, Evaluation, ObservationSpec, Policy, PolicySet, SIDECAR_FORMAT, Sidecar,
};
pub use skill::{
    ACTION_NAMES, ACTION_SCALE, CLIMB_INSET_M, CONTROL_HZ, PHYSICS_HZ, PUSH_TOLERANCE_M,
    RAY_HEIGHT_M, RAY_RANGE_M, RAYS, SUBSTEPS, SkillGoal, SkillLayout, WALK_TOLERANCE_M,
    WALK_YAW_TOLERANCE_RAD, max_episode_steps, range_rays,
};
