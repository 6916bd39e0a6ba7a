//! Vectorized training environments of the skills: the same Rapier world, locomotion layer and skill
//! definitions as the physics executor, in randomized scenes (start poses, targets, obstacles, box sizes,
//! masses and frictions), stepped in lockstep for a PPO trainer (exposed to Python by `crates/arbornav-py`).
//!
//! Deterministic: environment `i` of a vector created with `seed` draws its episodes from its own ChaCha8
//! stream seeded by `(seed, i)`, so the same seed and the same actions give the same observations and
//! rewards, whatever the number of threads of the trainer.

/// The command of an action, as the executor turns it: defined once in the skill definitions.
pub use crate::skill::command_of_action;
use crate::skill::{SUBSTEPS, SkillGoal, SkillLayout, gait_steps_up, max_episode_steps};
use crate::{ACTION_SCALE, PHYSICS_HZ, Policy, SkillError};
use arbornav_core::half_extent_along;
use arbornav_core::{ObjectId, ObjectKind, RobotSpec, RobotState, SkillKind, Vec2, Vec3};
use arbornav_sim::{Locomotion, ObjectSpec, Scenario, StartPose, VelocityCommand, World};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// The room every training scene is built in (an empty 10 x 10 m hall with a platform in a corner, which
/// a scenario must have).
const HALL_TOML: &str = r#"
name = "training-hall"
instruction = "Train a skill."
area = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]
[bounds]
min = [0.0, 0.0]
max = [10.0, 10.0]
[goal]
object = "platform"
[robot]
start = { x = 1.0, y = 1.0, yaw_deg = 0.0 }
[[objects]]
id = "platform"
kind = "platform"
colour = "white"
size_m = [0.6, 0.6, 0.4]
position_m = [9.6, 9.6]
"#;

/// The object a push or climb episode is about.
const SUBJECT: &str = "subject";

/// One batch of steps of every environment of a [`SkillVecEnv`].
#[derive(Clone, Debug, PartialEq)]
pub struct StepBatch {
    /// `num_envs * obs_dim`, row-major; for an environment whose episode ended, the first observation of
    /// its next episode.
    pub obs: Vec<f32>,
    pub reward: Vec<f32>,
    /// The episode ended: success or failure.
    pub terminated: Vec<bool>,
    /// The episode ran out of time.
    pub truncated: Vec<bool>,
    /// The episode ended with the skill done.
    pub success: Vec<bool>,
}

/// A skill in randomized scenes, `num_envs` at once.
pub struct SkillVecEnv {
    skill: SkillKind,
    layout: SkillLayout,
    hall: Scenario,
    envs: Vec<Episode>,
}

struct Episode {
    rng: ChaCha8Rng,
    world: World,
    loco: Locomotion,
    goal: SkillGoal,
    steps: u32,
    last_distance: f64,
    /// Shaping term of push_to: how far the robot is from touching the box.
    last_contact_gap: f64,
}

impl SkillVecEnv {
    /// `num_envs` environments of `skill` (1 to 4096), seeded with `seed`.
    pub fn new(skill: SkillKind, num_envs: usize, seed: u64) -> Result<Self, SkillError> {
        if num_envs == 0 || num_envs > 4096 {
            return Err(SkillError::Input(format!(
                "num_envs must be between 1 and 4096, got {num_envs}"
            )));
        }
        let hall = Scenario::from_toml_str(HALL_TOML, "builtin:training-hall")
            .map_err(|e| SkillError::Input(format!("the training hall does not load: {e}")))?;
        let mut envs = Vec::with_capacity(num_envs);
        for i in 0..num_envs {
            let stream = seed
                .wrapping_mul(arbornav_core::seed::GOLDEN_GAMMA)
                .wrapping_add(i as u64);
            let mut rng = ChaCha8Rng::seed_from_u64(stream);
            envs.push(Episode::sample(skill, &hall, &mut rng)?.with_rng(rng));
        }
        Ok(Self {
            skill,
            layout: SkillLayout::of(skill),
            hall,
            envs,
        })
    }

    pub fn skill(&self) -> SkillKind {
        self.skill
    }
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }
    pub fn obs_dim(&self) -> usize {
        self.layout.obs_dim()
    }
    pub fn act_dim(&self) -> usize {
        ACTION_SCALE.len()
    }
    pub fn max_episode_steps(&self) -> u32 {
        max_episode_steps(self.skill)
    }
    pub fn layout(&self) -> SkillLayout {
        self.layout.clone()
    }

    /// Starts a new episode in every environment and returns the observations.
    pub fn reset(&mut self) -> Result<Vec<f32>, SkillError> {
        let mut obs = Vec::with_capacity(self.envs.len() * self.obs_dim());
        for e in &mut self.envs {
            e.restart(self.skill, &self.hall)?;
            obs.extend(e.observe()?);
        }
        Ok(obs)
    }

    /// Applies one action per environment (`num_envs * 3` values, row-major, each clipped to [-1, 1]) for
    /// one control period and returns what happened. Environments whose episode ended restart at once.
    pub fn step(&mut self, actions: &[f32]) -> Result<StepBatch, SkillError> {
        let n = self.envs.len();
        let a_dim = self.act_dim();
        if actions.len() != n * a_dim {
            return Err(SkillError::Input(format!(
                "expected {n} x {a_dim} = {} actions, got {}",
                n * a_dim,
                actions.len()
            )));
        }
        let mut batch = StepBatch {
            obs: Vec::with_capacity(n * self.obs_dim()),
            reward: Vec::with_capacity(n),
            terminated: Vec::with_capacity(n),
            truncated: Vec::with_capacity(n),
            success: Vec::with_capacity(n),
        };
        for (e, a) in self.envs.iter_mut().zip(actions.chunks_exact(a_dim)) {
            let (reward, terminated, truncated, success) = e.advance(a)?;
            if terminated || truncated {
                e.restart(self.skill, &self.hall)?;
            }
            batch.obs.extend(e.observe()?);
            batch.reward.push(reward as f32);
            batch.terminated.push(terminated);
            batch.truncated.push(truncated);
            batch.success.push(success);
        }
        Ok(batch)
    }
}

/// Success of a policy over the first episode of each of `episodes` randomized environments of its skill
/// drawn with `seed`: (successes, episodes). Deterministic.
pub fn evaluate(policy: &Policy, episodes: usize, seed: u64) -> Result<(usize, usize), SkillError> {
    let mut env = SkillVecEnv::new(policy.skill(), episodes, seed)?;
    let dim = env.obs_dim();
    let mut obs = env.reset()?;
    let mut outcome: Vec<Option<bool>> = vec![None; episodes];
    for _ in 0..env.max_episode_steps() {
        let mut actions = Vec::with_capacity(episodes * 3);
        for o in obs.chunks_exact(dim) {
            actions.extend(policy.act(o)?);
        }
        let b = env.step(&actions)?;
        for (k, slot) in outcome.iter_mut().enumerate() {
            if slot.is_none() && (b.terminated[k] || b.truncated[k]) {
                *slot = Some(b.success[k]);
            }
        }
        if outcome.iter().all(Option::is_some) {
            break;
        }
        obs = b.obs;
    }
    let successes = outcome.iter().filter(|o| **o == Some(true)).count();
    Ok((successes, episodes))
}

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

fn polar(angle: f64) -> Vec2 {
    Vec2::new(angle.cos(), angle.sin())
}

fn wall(id: &str, centre: Vec2, size: Vec3) -> ObjectSpec {
    ObjectSpec {
        kind: ObjectKind::Wall,
        colour: "grey".to_string(),
        ..boxed(id, centre, size, false, 1.0, 0.6)
    }
}

fn boxed(
    id: &str,
    centre: Vec2,
    size: Vec3,
    movable: bool,
    mass_kg: f64,
    friction: f64,
) -> ObjectSpec {
    ObjectSpec {
        id: ObjectId::from(id),
        kind: ObjectKind::Box,
        colour: "orange".to_string(),
        size_m: size,
        position_m: centre,
        mass_kg,
        friction,
        movable,
        height_bias_per_m: 0.0,
    }
}

impl Episode {
    fn with_rng(mut self, rng: ChaCha8Rng) -> Self {
        self.rng = rng;
        self
    }

    /// A random scene of `skill`; tries a few layouts until one validates.
    fn sample(
        skill: SkillKind,
        hall: &Scenario,
        rng: &mut ChaCha8Rng,
    ) -> Result<Episode, SkillError> {
        for _ in 0..50 {
            let mut s = hall.clone();
            let (goal, teleport) = match skill {
                SkillKind::WalkTo => walk_scene(&mut s, rng),
                SkillKind::PushTo => push_scene(&mut s, rng),
                SkillKind::ClimbOnto => climb_scene(&mut s, rng),
            };
            if s.validate().is_err() {
                continue;
            }
            let mut world = World::new(&s);
            if let Some(robot) = teleport {
                world.set_robot(robot);
            }
            // Only the climbing gait steps up (the executor does the same).
            let mut loco = Locomotion {
                step_up: gait_steps_up(skill),
                ..Locomotion::default()
            };
            // Settle: one step at rest, so that the robot stands on what it starts on.
            world.step_robot(&mut loco, VelocityCommand::default(), 1.0 / PHYSICS_HZ);
            let last_distance = goal.distance(&world)?;
            let mut e = Episode {
                rng: ChaCha8Rng::seed_from_u64(0),
                world,
                loco,
                goal,
                steps: 0,
                last_distance,
                last_contact_gap: 0.0,
            };
            e.last_contact_gap = e.contact_gap();
            return Ok(e);
        }
        Err(SkillError::Input(format!(
            "no valid {} training scene in 50 draws",
            skill.as_str()
        )))
    }

    fn restart(&mut self, skill: SkillKind, hall: &Scenario) -> Result<(), SkillError> {
        let rng = std::mem::replace(&mut self.rng, ChaCha8Rng::seed_from_u64(0));
        let mut rng = rng;
        let fresh = Episode::sample(skill, hall, &mut rng)?;
        *self = fresh.with_rng(rng);
        Ok(())
    }

    fn observe(&self) -> Result<Vec<f32>, SkillError> {
        self.goal.observe(&self.world, &self.loco)
    }

    /// How far the robot's centre is from touching the pushed box (push_to's approach shaping), metres.
    fn contact_gap(&self) -> f64 {
        let SkillGoal::Push { object, .. } = &self.goal else {
            return 0.0;
        };
        let Some(b) = self.world.object(object) else {
            return 0.0;
        };
        let here = self.world.robot().position_m.xy();
        (b.footprint().distance_to_point(here) - 0.36).max(0.0)
    }

    /// One control period: returns (reward, terminated, truncated, success).
    fn advance(&mut self, action: &[f32]) -> Result<(f64, bool, bool, bool), SkillError> {
        let cmd = command_of_action(action);
        let mut blocked = 0u32;
        for _ in 0..SUBSTEPS {
            let r = self.world.step_robot(&mut self.loco, cmd, 1.0 / PHYSICS_HZ);
            if r.blocked {
                blocked += 1;
            }
        }
        self.steps += 1;
        let d = self.goal.distance(&self.world)?;
        let progress = self.last_distance - d;
        self.last_distance = d;
        let gap = self.contact_gap();
        let approach = self.last_contact_gap - gap;
        self.last_contact_gap = gap;
        let success = self.goal.reached(&self.world)?;
        let here = self.world.robot().position_m;
        let mut reward = -0.005;
        let mut failed = false;
        match &self.goal {
            SkillGoal::Walk { .. } => {
                reward += 3.0 * progress - 0.01 * f64::from(blocked);
                if success {
                    reward += 3.0;
                }
            }
            SkillGoal::Push { .. } => {
                reward += 4.0 * progress + 1.0 * approach;
                if success {
                    reward += 5.0;
                }
                if gap > 2.0 {
                    failed = true;
                }
            }
            SkillGoal::Climb { .. } => {
                reward += 2.0 * progress;
                if success {
                    reward += 5.0;
                }
            }
        }
        // Left the hall or fell through: a broken episode, never a success.
        if !here.is_finite()
            || here.z < -0.5
            || here.x < 0.0
            || here.y < 0.0
            || here.x > 10.0
            || here.y > 10.0
        {
            failed = true;
        }
        if failed && !success {
            reward -= 1.0;
        }
        let terminated = success || failed;
        let truncated = !terminated && self.steps >= max_episode_steps(self.goal.skill());
        Ok((reward, terminated, truncated, success && !failed))
    }
}

/// walk_to: a start and a target pose 0.5-3.5 m apart, with up to four obstacles, one of them often in the
/// way.
fn walk_scene(s: &mut Scenario, rng: &mut ChaCha8Rng) -> (SkillGoal, Option<RobotState>) {
    let start = Vec2::new(uniform(rng, 2.0, 8.0), uniform(rng, 2.0, 8.0));
    let start_yaw = uniform(rng, -PI, PI);
    let dir = uniform(rng, -PI, PI);
    let dist = uniform(rng, 0.5, 3.5);
    let target = start + polar(dir) * dist;
    let target = Vec2::new(target.x.clamp(1.0, 9.0), target.y.clamp(1.0, 9.0));
    // Half the targets are docked: right in front of an object's face, facing it, as the executor's
    // approach poses of a push (5 cm from the box) and the poses beside an object are.
    let docked = rng.random::<f64>() < 0.5;
    let yaw = if docked {
        (rng.random::<f64>() * 4.0).floor() * PI / 2.0 + uniform(rng, -0.1, 0.1)
    } else {
        uniform(rng, -PI, PI)
    };
    s.start = StartPose {
        position_m: start,
        yaw_rad: start_yaw,
    };
    // A third of the docked targets lie at the end of a passage, as the approach poses of boxes that
    // close a corridor's exit do: walls along the approach on one or both sides, 8-45 cm from the body's
    // side, and the robot starting inside (a walk policy that had only met open docks stopped 0.3-0.4 m
    // short of them, as "stuck"). Walls and approaches are axis-aligned, as the objects are.
    let passage = docked && rng.random::<f64>() < 1.0 / 3.0;
    if passage {
        let axis = (yaw / (PI / 2.0)).round() * PI / 2.0;
        let u = polar(axis);
        let n = polar(axis + PI / 2.0);
        let length = uniform(rng, 1.5, 3.5);
        let sides: &[f64] = if rng.random::<f64>() < 0.5 {
            &[-1.0, 1.0]
        } else if rng.random::<f64>() < 0.5 {
            &[-1.0]
        } else {
            &[1.0]
        };
        let half_width = RobotSpec::default().width_m / 2.0;
        let mut free = [0.45_f64, 0.45]; // body-side clearance to the right (-n) and left (+n)
        for (k, side) in sides.iter().enumerate() {
            let gap = half_width + uniform(rng, 0.08, 0.45);
            free[usize::from(*side > 0.0)] = gap - half_width;
            let centre = target + n * (side * (gap + 0.1)) - u * (length / 2.0 - 0.3);
            let along_x = u.x.abs() > 0.5;
            let size = if along_x {
                Vec3::new(length, 0.2, 1.0)
            } else {
                Vec3::new(0.2, length, 1.0)
            };
            s.objects.push(wall(&format!("passage_{k}"), centre, size));
        }
        let lateral = uniform(rng, -free[0].min(0.2), free[1].min(0.2));
        s.start = StartPose {
            position_m: target - u * uniform(rng, 1.0, length - 0.3) + n * lateral,
            yaw_rad: axis + uniform(rng, -0.6, 0.6),
        };
    }
    let start = s.start.position_m;
    if docked {
        let u = polar(yaw);
        let size = Vec3::new(
            uniform(rng, 0.4, 1.2),
            uniform(rng, 0.4, 1.2),
            uniform(rng, 0.15, 1.0),
        );
        let half_along = half_extent_along(size.x, size.y, u);
        let centre = target + u * (0.35 + uniform(rng, 0.03, 0.35) + half_along);
        let fp = arbornav_core::Rect::from_center(centre, size.x, size.y);
        if fp.distance_to_point(start) > 0.6 {
            let movable = rng.random::<f64>() < 0.5;
            s.objects
                .push(boxed("dock", centre, size, movable, 10.0, 0.6));
        }
    }
    // Obstacles in the open (none in a passage, which they would close).
    let n = if passage {
        0
    } else {
        (rng.random::<f64>() * 5.0) as usize
    };
    for k in 0..n {
        let size = Vec3::new(
            uniform(rng, 0.3, 1.0),
            uniform(rng, 0.3, 1.0),
            uniform(rng, 0.2, 1.0),
        );
        let centre = if k == 0 && dist > 1.6 && rng.random::<f64>() < 0.6 {
            let mid = start + (target - start) * uniform(rng, 0.4, 0.6);
            mid + polar(dir + PI / 2.0) * uniform(rng, -0.3, 0.3)
        } else {
            Vec2::new(uniform(rng, 1.0, 9.0), uniform(rng, 1.0, 9.0))
        };
        let fp = arbornav_core::Rect::from_center(centre, size.x, size.y);
        if fp.distance_to_point(start) < 0.6 || fp.distance_to_point(target) < 0.6 {
            continue;
        }
        let movable = rng.random::<f64>() < 0.3;
        s.objects.push(boxed(
            &format!("obstacle_{k}"),
            centre,
            size,
            movable,
            12.0,
            0.6,
        ));
    }
    (
        SkillGoal::Walk {
            target,
            yaw_rad: yaw,
        },
        None,
    )
}

/// push_to: a box of random size, mass and friction, a target 0.4-2.5 m away in any direction, and the robot
/// behind the box, roughly facing the push direction.
fn push_scene(s: &mut Scenario, rng: &mut ChaCha8Rng) -> (SkillGoal, Option<RobotState>) {
    let centre = Vec2::new(uniform(rng, 3.5, 6.5), uniform(rng, 3.5, 6.5));
    let side = uniform(rng, 0.5, 0.75);
    let size = Vec3::new(
        side,
        side * uniform(rng, 0.9, 1.1),
        uniform(rng, 0.18, 0.32),
    );
    let mass = uniform(rng, 4.0, 14.0);
    let friction = uniform(rng, 0.4, 0.8);
    // Mostly along the axes (the planner's L-shaped pushes), sometimes any direction.
    let dir = if rng.random::<f64>() < 0.6 {
        (rng.random::<f64>() * 4.0).floor() * PI / 2.0
    } else {
        uniform(rng, -PI, PI)
    };
    let u = polar(dir);
    let dist = uniform(rng, 0.4, 2.5);
    let target = centre + u * dist;
    let half_along = half_extent_along(size.x, size.y, u);
    let back = half_along + 0.36 + uniform(rng, 0.03, 0.5);
    let lateral = uniform(rng, -0.15, 0.15);
    let start = centre - u * back + polar(dir + PI / 2.0) * lateral;
    s.start = StartPose {
        position_m: start,
        yaw_rad: dir + uniform(rng, -0.4, 0.4),
    };
    s.objects
        .push(boxed(SUBJECT, centre, size, true, mass, friction));
    (
        SkillGoal::Push {
            object: ObjectId::from(SUBJECT),
            target,
        },
        None,
    )
}

/// climb_onto: a box or step 0.1-0.25 m high, the robot beside it on the ground facing it; in a third of
/// the episodes the robot starts on a lower step next to it (as when it climbs from a box onto the platform).
fn climb_scene(s: &mut Scenario, rng: &mut ChaCha8Rng) -> (SkillGoal, Option<RobotState>) {
    let centre = Vec2::new(5.0, 5.0);
    let size_xy = Vec2::new(uniform(rng, 0.6, 2.0), uniform(rng, 0.6, 2.0));
    let dir = (rng.random::<f64>() * 4.0).floor() * PI / 2.0 + uniform(rng, -0.15, 0.15);
    let u = polar(dir + PI); // from the object towards the robot
    let half_along = half_extent_along(size_xy.x, size_xy.y, u);
    let half_across = (u.y.abs() * size_xy.x + u.x.abs() * size_xy.y) / 2.0;
    let lateral = uniform(rng, -1.0, 1.0) * (half_across - 0.2).max(0.0) * 0.7;
    let across = polar(dir + PI / 2.0);
    if rng.random::<f64>() < 0.33 {
        let step_h = uniform(rng, 0.15, 0.25);
        let top_h = (step_h + uniform(rng, 0.05, 0.22)).min(0.45);
        let ped = uniform(rng, 0.6, 0.9);
        let ped_centre = centre + u * (half_along + ped / 2.0) + across * lateral;
        s.objects.push(boxed(
            SUBJECT,
            centre,
            Vec3::new(size_xy.x, size_xy.y, top_h),
            false,
            50.0,
            0.6,
        ));
        s.objects.push(boxed(
            "step",
            ped_centre,
            Vec3::new(ped, ped, step_h),
            false,
            50.0,
            0.6,
        ));
        // The scenario start must be clear: start far away, then stand the robot on the step.
        s.start = StartPose {
            position_m: Vec2::new(1.0, 1.0),
            yaw_rad: 0.0,
        };
        let robot = RobotState {
            position_m: Vec3::new(ped_centre.x, ped_centre.y, step_h),
            yaw_rad: dir + uniform(rng, -0.3, 0.3),
            standing_on: Some(ObjectId::from("step")),
        };
        return (
            SkillGoal::Climb {
                object: ObjectId::from(SUBJECT),
            },
            Some(robot),
        );
    }
    let h = uniform(rng, 0.1, 0.25);
    // Half of the boxes climbed are light and movable, like the stairs of the scenarios.
    let movable = rng.random::<f64>() < 0.5;
    let mass = if movable {
        uniform(rng, 6.0, 12.0)
    } else {
        50.0
    };
    s.objects.push(boxed(
        SUBJECT,
        centre,
        Vec3::new(size_xy.x, size_xy.y, h),
        movable,
        mass,
        0.6,
    ));
    let start = centre + u * (half_along + 0.36 + uniform(rng, 0.05, 0.4)) + across * lateral;
    s.start = StartPose {
        position_m: start,
        yaw_rad: dir + uniform(rng, -0.5, 0.5),
    };
    (
        SkillGoal::Climb {
            object: ObjectId::from(SUBJECT),
        },
        None,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// About a sixth of the walk scenes dock the target at the end of a passage, and those scenes are
    /// valid: the walls inside the hall, the robot inside the passage, clear of every object.
    #[test]
    fn some_walk_targets_are_docked_at_the_end_of_a_passage() {
        let hall = Scenario::from_toml_str(HALL_TOML, "training-hall").expect("hall");
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut passages, mut valid) = (0, 0);
        for _ in 0..600 {
            let mut s = hall.clone();
            walk_scene(&mut s, &mut rng);
            if s.objects
                .iter()
                .any(|o| o.id.as_str().starts_with("passage"))
            {
                passages += 1;
                if s.validate().is_ok() {
                    valid += 1;
                    let start = s.start.position_m;
                    assert!(
                        s.objects
                            .iter()
                            .all(|o| o.footprint().distance_to_point(start) > 0.15),
                        "the robot starts inside an object: {:?}",
                        s.start
                    );
                }
            }
        }
        assert!(
            (60..=140).contains(&passages),
            "{passages} passages in 600 scenes"
        );
        assert!(
            valid * 10 >= passages * 6,
            "{valid} of {passages} passage scenes are valid"
        );
    }

    fn run(skill: SkillKind, seed: u64, steps: usize) -> (Vec<f32>, f64, usize) {
        let mut env = SkillVecEnv::new(skill, 4, seed).expect("env");
        let mut obs = env.reset().expect("reset");
        assert_eq!(obs.len(), 4 * env.obs_dim());
        let mut total = 0.0;
        let mut ends = 0;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for _ in 0..steps {
            let a: Vec<f32> = (0..12)
                .map(|_| uniform(&mut rng, -1.0, 1.0) as f32)
                .collect();
            let b = env.step(&a).expect("step");
            assert!(b.obs.iter().all(|x| x.is_finite()));
            assert!(b.reward.iter().all(|x| x.is_finite()));
            total += b.reward.iter().map(|r| f64::from(*r)).sum::<f64>();
            ends += b
                .terminated
                .iter()
                .zip(&b.truncated)
                .filter(|(a, b)| **a || **b)
                .count();
            obs = b.obs;
        }
        (obs, total, ends)
    }

    #[test]
    fn every_skill_steps_and_restarts() {
        for skill in SkillKind::ALL {
            let steps = max_episode_steps(skill) as usize + 5;
            let (_, _, ends) = run(skill, 3, steps);
            assert!(
                ends >= 4,
                "{skill:?}: only {ends} episodes ended in {steps} steps"
            );
        }
    }

    #[test]
    fn same_seed_same_episodes() {
        for skill in SkillKind::ALL {
            assert_eq!(run(skill, 11, 30), run(skill, 11, 30));
            assert_ne!(run(skill, 11, 30).0, run(skill, 12, 30).0);
        }
    }

    #[test]
    fn wrong_action_count_is_an_error() {
        let mut env = SkillVecEnv::new(SkillKind::WalkTo, 2, 0).expect("env");
        env.reset().expect("reset");
        let e = env.step(&[0.0; 5]).expect_err("5 actions for 2 envs");
        assert!(
            e.to_string().contains("expected 2 x 3 = 6 actions, got 5"),
            "{e}"
        );
        assert!(SkillVecEnv::new(SkillKind::WalkTo, 0, 0).is_err());
    }
}
