//! climb_onto in physics: turning to face the step, the climb policy, and the checks of where the robot
//! ended.

use super::*;

impl Attempt<'_> {
    pub(super) fn climb(&mut self, primitive: &Primitive) -> Result<String, Failure> {
        let Primitive::ClimbOnto { object } = primitive else {
            return Err(failure(FailureReason::InvalidTarget, "not a climb"));
        };
        // The rules refuse what a controller would refuse at once (not beside it, no room on top, a wall);
        // whether the body can step up is left to physics.
        // The climb policy starts from up to a metre away (it was trained from 5-40 cm gaps behind a 0.35 m
        // half body), a little farther than the rules' reach.
        let near = self.s.world.object(object).is_some_and(|o| {
            o.footprint()
                .distance_to_point(self.s.world.robot().position_m.xy())
                <= CLIMB_START_MAX_M
        });
        if let Err(e) = self.map().check(primitive)
            && e.reason != FailureReason::TooHigh
            && !(e.reason == FailureReason::NotBeside && near)
        {
            return Err(failure(e.reason, e.detail));
        }
        let goal = SkillGoal::Climb {
            object: object.clone(),
        };
        // The level the climb starts from is the lower of the levels before and after any turn: turning on
        // the spot beside a higher top can half-lift the body onto its edge (sliding back from there is no
        // fall), and a body half on a box's edge can slide off it while it turns (it then starts from the
        // ground).
        let level_before_turn = self.s.world.robot().position_m.z;
        // The climb policy was trained facing the side of what it climbs (within 0.5 rad on the ground,
        // 0.3 rad from a step): a robot facing farther off, as after climbing one box from another
        // side, turns on the spot first.
        if let Some(o) = self.s.world.object(object) {
            let r = self.s.world.robot();
            let rel = r.position_m.xy() - o.position_m;
            // The side the robot is beside, with the footprint's extents taken into account.
            let side = side_facing(Vec2::new(rel.x / o.size_m.x, rel.y / o.size_m.y));
            let facing = side.normal() * -1.0;
            let limit = if r.standing_on.is_some() {
                CLIMB_FACING_STEP_RAD
            } else {
                CLIMB_FACING_GROUND_RAD
            };
            let yaw = facing.y.atan2(facing.x);
            if arbornav_core::wrap_angle(yaw - r.yaw_rad).abs() > limit {
                self.turn_to(yaw, CLIMB_TURN_TO_RAD);
            }
        }
        let start_z = level_before_turn.min(self.s.world.robot().position_m.z);
        let start_s = self.s.time_s;
        let timeout_s = 15.0;
        let mut best = f64::INFINITY;
        let mut best_at = self.s.time_s;
        loop {
            if goal.reached(&self.s.world)? {
                let top = self.s.world.object(object).map_or(0.0, |o| o.top_m());
                return Ok(format!("climbed onto {object} ({top:.2} m)"));
            }
            self.check_safety(start_z)?;
            let d = goal.distance(&self.s.world)?;
            if d < best - 0.05 {
                best = d;
                best_at = self.s.time_s;
            }
            let stalled = self.s.time_s - best_at > self.c.config.stuck_after_s;
            if stalled || self.s.time_s - start_s > timeout_s {
                let r = self.s.world.robot();
                let top = self.s.world.object(object).map_or(0.0, |o| o.top_m());
                let rise = top - r.position_m.z;
                if r.standing_on.as_ref() != Some(object) && rise > self.c.loco.limits.max_step_m {
                    return Err(failure(
                        FailureReason::TooHigh,
                        format!(
                            "could not step up onto {object}: its top is {rise:.2} m above the robot's feet, more than it can climb"
                        ),
                    ));
                }
                return Err(if stalled {
                    failure(
                        FailureReason::Stuck,
                        format!("the robot got stuck climbing onto {object}"),
                    )
                } else {
                    failure(
                        FailureReason::Timeout,
                        format!("the robot did not get onto {object} within {timeout_s:.0} s"),
                    )
                });
            }
            self.control_step(SkillKind::ClimbOnto, &goal, &goal)?;
        }
    }
}
