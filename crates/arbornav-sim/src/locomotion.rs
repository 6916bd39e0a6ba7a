//! The robot's locomotion layer in physics: it tracks planar velocity commands like a quadruped's
//! velocity-tracking controller (paper §3.2's lowest layer) and moves the robot body through the Rapier world.
//!
//! The body is a kinematic character (a 0.70 × 0.31 × 0.40 m cuboid of 15 kg) driven by Rapier's
//! `KinematicCharacterController`: it slides along walls, steps up onto surfaces at most
//! [`LocomotionLimits::max_step_m`] higher (absolute autostep) and physically cannot climb more, falls under
//! gravity when it walks off an edge, and pushes dynamic boxes through contact impulses whose horizontal part
//! is capped by [`LocomotionLimits::max_push_force_n`], so that a heavy box does not move and an anchored
//! (fixed) one cannot. Why a character and not a dynamic body or a legged multibody: `docs/robot.md`.
//!
//! This module must never give a skill more than a real robot's controller has: it moves the body, it does
//! not teleport it.

use serde::{Deserialize, Serialize};

/// Limits of the velocity-tracking layer, those of a Unitree-Go2-class quadruped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LocomotionLimits {
    /// Fastest forward speed, metres per second.
    pub max_forward_m_s: f64,
    /// Fastest backward speed, metres per second.
    pub max_backward_m_s: f64,
    /// Fastest sideways speed, metres per second.
    pub max_lateral_m_s: f64,
    /// Fastest turn, radians per second.
    pub max_yaw_rate_rad_s: f64,
    /// Largest change of planar speed, metres per second squared.
    pub max_accel_m_s2: f64,
    /// Largest change of yaw rate, radians per second squared.
    pub max_yaw_accel_rad_s2: f64,
    /// Highest step the body climbs, metres (the paper: 0.25).
    pub max_step_m: f64,
    /// Largest horizontal force the body exerts on a box it pushes, newtons.
    pub max_push_force_n: f64,
    /// Mass of the body, kilograms.
    pub mass_kg: f64,
}

impl Default for LocomotionLimits {
    fn default() -> Self {
        Self {
            max_forward_m_s: 1.0,
            max_backward_m_s: 0.5,
            max_lateral_m_s: 0.4,
            max_yaw_rate_rad_s: 1.5,
            max_accel_m_s2: 2.0,
            max_yaw_accel_rad_s2: 6.0,
            max_step_m: 0.25,
            max_push_force_n: 120.0,
            mass_kg: 15.0,
        }
    }
}

/// A planar velocity command in the body frame (x forward, y left).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VelocityCommand {
    pub forward_m_s: f64,
    pub lateral_m_s: f64,
    pub yaw_rate_rad_s: f64,
}

impl VelocityCommand {
    pub fn new(forward_m_s: f64, lateral_m_s: f64, yaw_rate_rad_s: f64) -> Self {
        Self {
            forward_m_s,
            lateral_m_s,
            yaw_rate_rad_s,
        }
    }

    /// The command with non-finite parts replaced by zero and every part inside the limits.
    pub fn clamped(self, limits: &LocomotionLimits) -> Self {
        let f = |x: f64| if x.is_finite() { x } else { 0.0 };
        Self {
            forward_m_s: f(self.forward_m_s)
                .clamp(-limits.max_backward_m_s, limits.max_forward_m_s),
            lateral_m_s: f(self.lateral_m_s).clamp(-limits.max_lateral_m_s, limits.max_lateral_m_s),
            yaw_rate_rad_s: f(self.yaw_rate_rad_s)
                .clamp(-limits.max_yaw_rate_rad_s, limits.max_yaw_rate_rad_s),
        }
    }
}

/// The state of the locomotion layer: the velocity it currently tracks and the body's fall speed.
#[derive(Clone, Debug, PartialEq)]
pub struct Locomotion {
    pub limits: LocomotionLimits,
    /// The velocity the body moves with now (the command, after the acceleration limits).
    pub velocity: VelocityCommand,
    /// Vertical speed, metres per second (negative: falling).
    pub vertical_m_s: f64,
    /// Whether the gait steps up onto what the body runs into (walking, climbing). Pushing turns it off:
    /// a robot pushing a low box must not climb onto it.
    pub step_up: bool,
}

impl Default for Locomotion {
    fn default() -> Self {
        Self::new(LocomotionLimits::default())
    }
}

impl Locomotion {
    pub fn new(limits: LocomotionLimits) -> Self {
        Self {
            limits,
            velocity: VelocityCommand::default(),
            vertical_m_s: 0.0,
            step_up: true,
        }
    }

    /// Moves the tracked velocity towards `command` for `dt_s` seconds, within the speed and acceleration
    /// limits, and returns it.
    pub fn track(&mut self, command: VelocityCommand, dt_s: f64) -> VelocityCommand {
        let target = command.clamped(&self.limits);
        let dv = self.limits.max_accel_m_s2 * dt_s;
        let dw = self.limits.max_yaw_accel_rad_s2 * dt_s;
        let step = |from: f64, to: f64, max: f64| from + (to - from).clamp(-max, max);
        // The planar acceleration limit applies to the speed vector, not to each axis alone.
        let ex = target.forward_m_s - self.velocity.forward_m_s;
        let ey = target.lateral_m_s - self.velocity.lateral_m_s;
        let e = (ex * ex + ey * ey).sqrt();
        let scale = if e > dv && e > 0.0 { dv / e } else { 1.0 };
        self.velocity = VelocityCommand {
            forward_m_s: self.velocity.forward_m_s + ex * scale,
            lateral_m_s: self.velocity.lateral_m_s + ey * scale,
            yaw_rate_rad_s: step(self.velocity.yaw_rate_rad_s, target.yaw_rate_rad_s, dw),
        };
        self.velocity
    }

    /// Stops at once (used when a skill ends: the next skill starts from rest).
    pub fn halt(&mut self) {
        self.velocity = VelocityCommand::default();
    }
}

/// What one physics step did to the robot.
#[derive(Clone, Debug, PartialEq)]
pub struct StepReport {
    /// The body rests on a surface.
    pub grounded: bool,
    /// Horizontal distance the body moved, metres.
    pub moved_m: f64,
    /// The body touched something that stopped part of its motion.
    pub blocked: bool,
    /// The objects whose faces the body pressed against (moving into them faster than 5 cm/s), sorted.
    pub pressed: Vec<arbornav_core::ObjectId>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracking_respects_the_acceleration_limit() {
        let mut l = Locomotion::default();
        let v = l.track(VelocityCommand::new(1.0, 0.0, 0.0), 0.02);
        assert!((v.forward_m_s - 0.04).abs() < 1e-12);
        for _ in 0..100 {
            l.track(VelocityCommand::new(5.0, 5.0, 9.0), 0.02);
        }
        assert_eq!(l.velocity.forward_m_s, 1.0);
        assert_eq!(l.velocity.lateral_m_s, 0.4);
        assert_eq!(l.velocity.yaw_rate_rad_s, 1.5);
    }

    #[test]
    fn non_finite_commands_become_zero() {
        let c = VelocityCommand::new(f64::NAN, f64::INFINITY, -f64::INFINITY)
            .clamped(&LocomotionLimits::default());
        assert_eq!(c, VelocityCommand::new(0.0, 0.0, 0.0));
    }
}
