//! What each skill policy sees and what counts as done: the one definition that the training environments,
//! the policy loader and the physics executor share.
//!
//! Every observation is in the robot's body frame (x forward, y left), metres, metres per second and
//! radians. Box poses come from ground truth: at the close range where a skill acts, a real robot tracks the
//! object it touches with its depth camera far more precisely than the planner's far-away estimates, and this
//! module stands in for that tracker. The planner never sees these values.

use crate::SkillError;
use arbornav_core::{ObjectId, SkillKind, Vec2, Vec3, wrap_angle};
use arbornav_sim::{Locomotion, VelocityCommand, World};
use serde::{Deserialize, Serialize};

/// Policy (control) rate, hertz.
pub const CONTROL_HZ: f64 = 10.0;
/// Physics rate, hertz.
pub const PHYSICS_HZ: f64 = 50.0;
/// Physics steps per policy action.
pub const SUBSTEPS: u32 = 5;
/// A policy's action `a` (clipped to `[-1, 1]`) commands `a * ACTION_SCALE` = (forward m/s, lateral m/s,
/// yaw rate rad/s).
pub const ACTION_SCALE: [f64; 3] = [1.0, 0.4, 1.5];
/// The velocity command of a policy action: clipped to [-1, 1] (non-finite values read as 0), scaled.
pub fn command_of_action(a: &[f32]) -> VelocityCommand {
    let part = |k: usize| {
        let x = f64::from(a.get(k).copied().unwrap_or(0.0));
        let x = if x.is_finite() {
            x.clamp(-1.0, 1.0)
        } else {
            0.0
        };
        x * ACTION_SCALE[k]
    };
    VelocityCommand::new(part(0), part(1), part(2))
}

/// Names of the action entries.
pub const ACTION_NAMES: [&str; 3] = ["forward_m_s", "lateral_m_s", "yaw_rate_rad_s"];
/// Number of range rays of walk_to, evenly spaced around the body, the first straight ahead.
pub const RAYS: usize = 16;
/// Range of a ray, metres (farther obstacles read as this).
pub const RAY_RANGE_M: f64 = 2.0;
/// Height of the rays above the robot's feet, metres (low enough to see every box).
pub const RAY_HEIGHT_M: f64 = 0.1;
/// Relative targets farther than this are clipped to it, metres.
const TARGET_CLIP_M: f64 = 4.0;

/// walk_to is done within this of its target, metres ...
pub const WALK_TOLERANCE_M: f64 = 0.12;
/// ... and facing within this of the target heading, radians.
pub const WALK_YAW_TOLERANCE_RAD: f64 = 0.3;
/// push_to is done when the box centre is within this of its target, metres.
pub const PUSH_TOLERANCE_M: f64 = 0.1;
/// ... and the box slides slower than this, metres per second.
pub const PUSH_REST_M_S: f64 = 0.1;
/// climb_onto is done when the robot stands on the object with its centre at least this far inside the
/// top's edges, metres.
pub const CLIMB_INSET_M: f64 = 0.08;

/// The goal of one skill execution.
#[derive(Clone, Debug, PartialEq)]
pub enum SkillGoal {
    /// Stand at `target` facing `yaw_rad`.
    Walk { target: Vec2, yaw_rad: f64 },
    /// Push `object` until its footprint centre is at `target`.
    Push { object: ObjectId, target: Vec2 },
    /// Stand on top of `object`.
    Climb { object: ObjectId },
}

/// The layout of a skill's observation and action vectors (the contract with the trained policy files).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SkillLayout {
    pub skill: SkillKind,
    pub observation_names: Vec<String>,
    pub action_names: Vec<String>,
    pub action_scale: Vec<f64>,
    pub control_hz: f64,
    pub physics_hz: f64,
    /// Longest training episode, policy steps.
    pub max_episode_steps: u32,
}

impl SkillLayout {
    pub fn of(skill: SkillKind) -> Self {
        let names: Vec<String> = match skill {
            SkillKind::WalkTo => {
                let mut n: Vec<String> = [
                    "target_x_m",
                    "target_y_m",
                    "target_dist_m",
                    "heading_err_sin",
                    "heading_err_cos",
                    "vel_forward_m_s",
                    "vel_lateral_m_s",
                    "yaw_rate_rad_s",
                ]
                .iter()
                .map(|s| s.to_string())
                .collect();
                n.extend((0..RAYS).map(|k| format!("ray_{k:02}_m")));
                n
            }
            SkillKind::PushTo => [
                "box_x_m",
                "box_y_m",
                "goal_x_m",
                "goal_y_m",
                "goal_dist_m",
                "box_half_x_m",
                "box_half_y_m",
                "vel_forward_m_s",
                "vel_lateral_m_s",
                "yaw_rate_rad_s",
                "box_vel_x_m_s",
                "box_vel_y_m_s",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect(),
            SkillKind::ClimbOnto => [
                "top_x_m",
                "top_y_m",
                "rise_m",
                "top_half_x_m",
                "top_half_y_m",
                "vel_forward_m_s",
                "vel_lateral_m_s",
                "yaw_rate_rad_s",
                "on_top",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect(),
        };
        Self {
            skill,
            observation_names: names,
            action_names: ACTION_NAMES.iter().map(|s| s.to_string()).collect(),
            action_scale: ACTION_SCALE.to_vec(),
            control_hz: CONTROL_HZ,
            physics_hz: PHYSICS_HZ,
            max_episode_steps: max_episode_steps(skill),
        }
    }

    pub fn obs_dim(&self) -> usize {
        self.observation_names.len()
    }
}

/// Whether the gait of a skill steps up onto what it meets (Rapier's autostep, at most the step limit).
/// Only `climb_onto` does: a walk or a push keeps its feet on the level it starts on, so that a walk
/// brushing a low box slides along it instead of stepping half onto it (and falling, or standing on it
/// when the next skill starts), and the robot never climbs the box it pushes. The same definition serves
/// training and the executor.
pub fn gait_steps_up(skill: SkillKind) -> bool {
    skill == SkillKind::ClimbOnto
}

/// Longest training episode of a skill, policy steps.
pub fn max_episode_steps(skill: SkillKind) -> u32 {
    match skill {
        SkillKind::WalkTo => 200,
        SkillKind::PushTo => 250,
        SkillKind::ClimbOnto => 120,
    }
}

/// A world-frame vector in the body frame of a robot with heading `yaw`.
pub(crate) fn to_body(v: Vec2, yaw: f64) -> Vec2 {
    let (s, c) = yaw.sin_cos();
    Vec2::new(c * v.x + s * v.y, -s * v.x + c * v.y)
}

fn clip_vec(v: Vec2, max: f64) -> Vec2 {
    let l = v.length();
    if l > max && l > 0.0 { v * (max / l) } else { v }
}

impl SkillGoal {
    pub fn skill(&self) -> SkillKind {
        match self {
            SkillGoal::Walk { .. } => SkillKind::WalkTo,
            SkillGoal::Push { .. } => SkillKind::PushTo,
            SkillGoal::Climb { .. } => SkillKind::ClimbOnto,
        }
    }

    fn object<'w>(
        world: &'w World,
        id: &ObjectId,
    ) -> Result<&'w arbornav_sim::TruthObject, SkillError> {
        world
            .object(id)
            .ok_or_else(|| SkillError::UnknownObject(id.to_string()))
    }

    /// The observation vector of this skill now (layout: [`SkillLayout::of`]).
    pub fn observe(&self, world: &World, loco: &Locomotion) -> Result<Vec<f32>, SkillError> {
        let r = world.robot();
        let yaw = r.yaw_rad;
        let here = r.position_m.xy();
        let vel = loco.velocity;
        let vel_parts = [vel.forward_m_s, vel.lateral_m_s, vel.yaw_rate_rad_s];
        let out: Vec<f64> = match self {
            SkillGoal::Walk { target, yaw_rad } => {
                let rel = to_body(*target - here, yaw);
                let dist = rel.length();
                let rel = clip_vec(rel, TARGET_CLIP_M);
                let err = wrap_angle(*yaw_rad - yaw);
                let mut o = vec![rel.x, rel.y, dist.min(TARGET_CLIP_M), err.sin(), err.cos()];
                o.extend(vel_parts);
                o.extend(range_rays(world));
                o
            }
            SkillGoal::Push { object, target } => {
                let b = Self::object(world, object)?;
                let (centre, size) = pushed_box_as_trained(b.position_m, b.size_m, here);
                let rel_box = clip_vec(to_body(centre - here, yaw), TARGET_CLIP_M);
                // The box's displacement to its target: the same for the box as the policy sees it.
                let goal = *target - b.position_m;
                let goal_dist = goal.length();
                let goal = clip_vec(to_body(goal, yaw), TARGET_CLIP_M);
                let (hx, hy) = half_extents_in_body(size, yaw);
                let bv = to_body(
                    world
                        .object_velocity_m_s(object)
                        .unwrap_or(Vec2::new(0.0, 0.0)),
                    yaw,
                );
                let mut o = vec![
                    rel_box.x,
                    rel_box.y,
                    goal.x,
                    goal.y,
                    goal_dist.min(TARGET_CLIP_M),
                    hx,
                    hy,
                ];
                o.extend(vel_parts);
                o.extend([bv.x, bv.y]);
                o
            }
            SkillGoal::Climb { object } => {
                let b = Self::object(world, object)?;
                let rel = clip_vec(to_body(b.position_m - here, yaw), TARGET_CLIP_M);
                let rise = b.top_m() - r.position_m.z;
                let (hx, hy) = half_extents_in_body(b.size_m, yaw);
                let on_top = if r.standing_on.as_ref() == Some(object) {
                    1.0
                } else {
                    0.0
                };
                let mut o = vec![rel.x, rel.y, rise, hx, hy];
                o.extend(vel_parts);
                o.push(on_top);
                o
            }
        };
        Ok(out
            .into_iter()
            .map(|x| if x.is_finite() { x as f32 } else { 0.0 })
            .collect())
    }

    /// A distance to done (0 when done, larger when farther), for shaping rewards and for measuring
    /// progress: metres, with the heading error of walk_to counted as 0.3 m per radian and the rise still
    /// to climb counted twice.
    pub fn distance(&self, world: &World) -> Result<f64, SkillError> {
        let r = world.robot();
        let here = r.position_m.xy();
        Ok(match self {
            SkillGoal::Walk { target, yaw_rad } => {
                here.distance(*target) + 0.3 * wrap_angle(*yaw_rad - r.yaw_rad).abs()
            }
            SkillGoal::Push { object, target } => {
                Self::object(world, object)?.position_m.distance(*target)
            }
            SkillGoal::Climb { object } => {
                let b = Self::object(world, object)?;
                let rise = (b.top_m() - r.position_m.z).max(0.0);
                here.distance(b.position_m) + 2.0 * rise
            }
        })
    }

    /// Whether the skill has done what it was asked.
    pub fn reached(&self, world: &World) -> Result<bool, SkillError> {
        let r = world.robot();
        let here = r.position_m.xy();
        Ok(match self {
            SkillGoal::Walk { target, yaw_rad } => {
                here.distance(*target) <= WALK_TOLERANCE_M
                    && wrap_angle(*yaw_rad - r.yaw_rad).abs() <= WALK_YAW_TOLERANCE_RAD
            }
            SkillGoal::Push { object, target } => {
                // At rest, too: a box still sliding ends somewhere else.
                let speed = world
                    .object_velocity_m_s(object)
                    .map_or(0.0, |v| v.length());
                Self::object(world, object)?.position_m.distance(*target) <= PUSH_TOLERANCE_M
                    && speed <= PUSH_REST_M_S
            }
            SkillGoal::Climb { object } => {
                let b = Self::object(world, object)?;
                r.standing_on.as_ref() == Some(object)
                    && b.footprint().inflate(-CLIMB_INSET_M).contains(here)
            }
        })
    }
}

/// Half extents of an axis-aligned box along the body's x and y axes, metres.
/// Half extents of the boxes push_to was trained on (`train.rs`: sides 0.5-0.75 m, the other side 0.9-1.1
/// times the first), metres.
pub const PUSH_TRAINED_HALF_M: (f64, f64) = (0.225, 0.4125);

/// The box push_to's policy is shown: the real box where its half extents lie within
/// [`PUSH_TRAINED_HALF_M`] (every box it was trained on, bit for bit), else a box of the trained range that
/// shares the face on the robot's side and the centre line across it. Boxes slide without turning (their
/// rotations are locked), so a box pushed at its near face moves as the smaller or larger box the policy
/// knows would; a 0.6 × 1.4 m box pushed along its length is otherwise a box whose centre lies farther
/// ahead than any the policy has seen, and it stopped 0.2-0.5 m short. Returns (footprint centre, size).
pub fn pushed_box_as_trained(centre: Vec2, size: Vec3, robot: Vec2) -> (Vec2, Vec3) {
    let (lo, hi) = PUSH_TRAINED_HALF_M;
    let (hx, hy) = (size.x / 2.0, size.y / 2.0);
    let (cx, cy) = (hx.clamp(lo, hi), hy.clamp(lo, hi));
    if cx == hx && cy == hy {
        return (centre, size);
    }
    let rel = robot - centre;
    let mut c = centre;
    // The face on the robot's side, with the footprint's extents taken into account.
    if rel.x.abs() / hx >= rel.y.abs() / hy {
        c.x += rel.x.signum() * (hx - cx);
    } else {
        c.y += rel.y.signum() * (hy - cy);
    }
    (c, Vec3::new(2.0 * cx, 2.0 * cy, size.z))
}

fn half_extents_in_body(size: Vec3, yaw: f64) -> (f64, f64) {
    let (s, c) = yaw.sin_cos();
    let (a, b) = (size.x / 2.0, size.y / 2.0);
    ((c * a).abs() + (s * b).abs(), (s * a).abs() + (c * b).abs())
}

/// Distances to the first obstacle along [`RAYS`] horizontal rays from the body centre at
/// [`RAY_HEIGHT_M`] above the feet, the first straight ahead, counter-clockwise, capped at [`RAY_RANGE_M`].
pub fn range_rays(world: &World) -> Vec<f64> {
    let r = world.robot();
    let from = Vec3::new(
        r.position_m.x,
        r.position_m.y,
        r.position_m.z + RAY_HEIGHT_M,
    );
    (0..RAYS)
        .map(|k| {
            let a = r.yaw_rad + std::f64::consts::TAU * k as f64 / RAYS as f64;
            let to = Vec3::new(
                from.x + RAY_RANGE_M * a.cos(),
                from.y + RAY_RANGE_M * a.sin(),
                from.z,
            );
            world
                .first_hit(from, to)
                .map_or(RAY_RANGE_M, |(_, d)| d.min(RAY_RANGE_M))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn body_frame_rotation() {
        let v = to_body(Vec2::new(1.0, 0.0), std::f64::consts::FRAC_PI_2);
        assert!((v.x).abs() < 1e-12 && (v.y + 1.0).abs() < 1e-12);
    }

    /// Boxes of the trained range are shown as they are, bit for bit; others as a trained-size box that
    /// keeps the face the robot pushes.
    #[test]
    fn pushed_boxes_are_shown_in_the_trained_range() {
        let c = Vec2::new(5.0, 5.0);
        let square = Vec3::new(0.6, 0.6, 0.2);
        assert_eq!(
            pushed_box_as_trained(c, square, Vec2::new(3.0, 5.2)),
            (c, square)
        );
        // 1.4 m along x, pushed east from the west: the west face stays at x = 4.3.
        let long = Vec3::new(1.4, 0.6, 0.2);
        let (vc, vs) = pushed_box_as_trained(c, long, Vec2::new(3.5, 5.1));
        assert!((vc.x - vs.x / 2.0 - 4.3).abs() < 1e-12, "{vc:?} {vs:?}");
        assert_eq!(vc.y, 5.0);
        assert_eq!(vs.x, 2.0 * PUSH_TRAINED_HALF_M.1);
        // The same box pushed north from the south: narrow across (0.3 half length is kept) and long
        // across the push, so only its width is clamped and the centre stays.
        let (vc, vs) = pushed_box_as_trained(c, long, Vec2::new(5.0, 4.0));
        assert_eq!(vc, c);
        assert_eq!((vs.x, vs.y), (2.0 * PUSH_TRAINED_HALF_M.1, 0.6));
        // A small box pushed west from the east keeps its east face at x = 5.15.
        let small = Vec3::new(0.3, 0.3, 0.2);
        let (vc, vs) = pushed_box_as_trained(c, small, Vec2::new(6.0, 5.0));
        assert!((vc.x + vs.x / 2.0 - 5.15).abs() < 1e-12, "{vc:?} {vs:?}");
    }

    #[test]
    fn layouts_have_distinct_names() {
        for s in SkillKind::ALL {
            let l = SkillLayout::of(s);
            let mut n = l.observation_names.clone();
            n.sort();
            n.dedup();
            assert_eq!(n.len(), l.obs_dim());
        }
        assert_eq!(SkillLayout::of(SkillKind::WalkTo).obs_dim(), 8 + RAYS);
    }
}
