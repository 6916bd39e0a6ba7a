//! The fingerprint of the simulator the skill policies are trained on and run in.
//!
//! A policy is only as good as the match between the simulator it learned in and the one that runs it: a
//! change to the physics (the step limit, the push force, the character controller, Rapier itself), to
//! the observations, to the action scaling or to the training scenes changes what a policy meets, and the
//! committed policies then no longer reproduce from `training/train_all.sh` nor necessarily work. The
//! fingerprint makes such a change visible: training writes its skill's fingerprint into every sidecar
//! (`training.simulator_fingerprint`), and a test (`tests/fingerprint.rs`, run by CI) fails when the
//! current simulator's fingerprint differs from the committed policies'.
//!
//! It is *behavioural*, not a hash of source text: the constants of the interface (control and physics
//! rates, action scale and names, observation layouts, episode lengths, locomotion limits) followed by
//! the exact bits of what the skill's training environment returns (observations, rewards, ends) over
//! a fixed scripted rollout. A refactor, a comment or a new unrelated feature leaves it alone; anything
//! that changes what a policy sees or how the world answers it changes it (unless the change never
//! shows in the rollout). Rapier is bit-deterministic on one kind of machine (x86_64 Linux here), which
//! is what the fingerprint relies on.

use crate::SkillError;
use crate::skill::{
    ACTION_NAMES, ACTION_SCALE, CONTROL_HZ, PHYSICS_HZ, SUBSTEPS, SkillLayout, gait_steps_up,
    max_episode_steps,
};
use crate::train::SkillVecEnv;
use arbornav_core::SkillKind;
use arbornav_sim::LocomotionLimits;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};

/// Environments per skill in the fingerprint's rollout.
const ENVS: usize = 16;
/// Control steps per skill (several episodes per environment: starts, contacts, climbs, resets).
const STEPS: usize = 300;
/// Seed of the scenes and of the scripted actions.
const SEED: u64 = 0xF1E6_2026;

/// The fingerprint of the current simulator as `skill`'s policy meets it: `sha256:` and the first 16 hex
/// digits of the digest of the shared interface constants and of that skill's layout, episode length and
/// scripted rollout. Per skill, so that a change to one skill's training scenes asks for that skill's
/// retraining only. About 0.25 s a skill in a release build.
pub fn simulator_fingerprint(skill: SkillKind) -> Result<String, SkillError> {
    let mut h = Sha256::new();
    let put = |h: &mut Sha256, s: &str| {
        h.update(s.as_bytes());
        h.update(b"\n");
    };
    put(&mut h, "arbornav-simulator-fingerprint/1");
    put(
        &mut h,
        &format!("control_hz {CONTROL_HZ:?} physics_hz {PHYSICS_HZ:?} substeps {SUBSTEPS}"),
    );
    put(
        &mut h,
        &format!("action {ACTION_NAMES:?} scale {ACTION_SCALE:?}"),
    );
    put(&mut h, &format!("{:?}", LocomotionLimits::default()));
    let layout = SkillLayout::of(skill);
    put(
        &mut h,
        &format!(
            "{} {layout:?} max_steps {} steps_up {}",
            skill.as_str(),
            max_episode_steps(skill),
            gait_steps_up(skill)
        ),
    );
    let mut env = SkillVecEnv::new(skill, ENVS, SEED)?;
    let mut rng = ChaCha8Rng::seed_from_u64(SEED ^ skill as u64);
    let mut bytes: Vec<u8> = Vec::new();
    for x in env.reset()? {
        bytes.extend(x.to_le_bytes());
    }
    for _ in 0..STEPS {
        // Mostly forward with some turning and sidestepping: reaches boxes, steps and walls.
        let actions: Vec<f32> = (0..ENVS)
            .flat_map(|_| {
                [
                    rng.random_range(0.2f32..1.0),
                    rng.random_range(-0.5f32..0.5),
                    rng.random_range(-0.6f32..0.6),
                ]
            })
            .collect();
        let b = env.step(&actions)?;
        for x in b.obs.iter().chain(&b.reward) {
            bytes.extend(x.to_le_bytes());
        }
        for flags in [&b.terminated, &b.truncated, &b.success] {
            bytes.extend(flags.iter().map(|&f| u8::from(f)));
        }
    }
    h.update(&bytes);
    let digest = h.finalize();
    let hex: String = digest[..8].iter().map(|b| format!("{b:02x}")).collect();
    Ok(format!("sha256:{hex}"))
}
