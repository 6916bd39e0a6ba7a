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
        self.brace(object)?;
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
                self.centre_on(object)?;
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

    /// From the ground, climbs a box towards what stands beside it: walks round to the side opposite the
    /// object within [`BRACE_GAP_M`] of one of its faces (the highest such object, the next step of a
    /// stair, first; then the nearest), so that the body presses the box against it instead of shoving it
    /// across the floor. A box pushed beside the platform from one side and then climbed from that side
    /// slid away under the climbing body: 2.7 m out of the feasible area (`l1-s2026-030`), or 1.5 m away
    /// from the box it was to be climbed from (`l2-s2026-027`). Nothing to do on a top, for what is not a
    /// box, when nothing known stands beside it, or when the robot already climbs towards it. When there is
    /// no way round, the climb starts from where the robot is; a walk round that stops farther than
    /// [`CLIMB_START_MAX_M`] from the box fails the climb with the walk's reason.
    fn brace(&mut self, object: &ObjectId) -> Result<(), Failure> {
        if self.s.world.robot().standing_on.is_some() {
            return Ok(());
        }
        let Some(b) = self
            .s
            .world
            .object(object)
            .filter(|o| o.kind == ObjectKind::Box)
        else {
            return Ok(());
        };
        let (fp, at, size, top) = (b.footprint(), b.position_m, b.size_m, b.top_m());
        // Each known object beside one face (overlapping it along the face by 10 cm or more): the direction
        // towards it, whether it is higher, and the gap.
        let mut beside: Vec<(bool, f64, Vec2, ObjectId)> = self
            .s
            .world
            .objects()
            .filter(|o| o.id != *object && self.s.perception.knows(&o.id))
            .filter_map(|o| {
                let f = o.footprint();
                let s = fp.separation(&f);
                let c = f.center() - fp.center();
                let dir = if s.y <= -BRACE_OVERLAP_M && (0.0..=BRACE_GAP_M).contains(&s.x) {
                    Vec2::new(c.x.signum(), 0.0)
                } else if s.x <= -BRACE_OVERLAP_M && (0.0..=BRACE_GAP_M).contains(&s.y) {
                    Vec2::new(0.0, c.y.signum())
                } else {
                    return None;
                };
                Some((o.top_m() > top + 0.02, s.x.max(s.y), dir, o.id.clone()))
            })
            .collect();
        beside.sort_by(|a, b| {
            b.0.cmp(&a.0)
                .then(a.1.total_cmp(&b.1))
                .then_with(|| a.3.cmp(&b.3))
        });
        let Some(&(_, _, dir, _)) = beside.first() else {
            return Ok(());
        };
        let rel = self.s.world.robot().position_m.xy() - at;
        let from = side_facing(Vec2::new(rel.x / size.x, rel.y / size.y));
        if from.normal().dot(dir) < -0.5 {
            return Ok(());
        }
        // A walk round that found no way did not move the robot: the climb starts from where it is.
        self.approach_box(object, dir).or_else(|e| {
            let near = self.s.world.object(object).is_some_and(|o| {
                o.footprint()
                    .distance_to_point(self.s.world.robot().position_m.xy())
                    <= CLIMB_START_MAX_M
            });
            if near { Ok(()) } else { Err(e) }
        })
    }

    /// After a climb, walks to the middle of the top, where the skill rules put a climbing robot and plans
    /// are made from: the climb policy stops as soon as the body is on the top, 8 cm inside an edge, and a
    /// 0.95 m box climbed from its far side left the robot 0.92 m from the next step, beyond the reach the
    /// plan counted on (`l2-s2026-027`). A walk that stops short with the robot still on the top keeps the
    /// climb a success.
    fn centre_on(&mut self, object: &ObjectId) -> Result<(), Failure> {
        let Some(centre) = self.s.world.object(object).map(|o| o.position_m) else {
            return Ok(());
        };
        let r = self.s.world.robot();
        let (here, yaw) = (r.position_m.xy(), r.yaw_rad);
        if here.distance(centre) <= CLIMB_CENTRE_M {
            return Ok(());
        }
        let what = format!("the middle of {object}");
        match self.follow(&[here, centre], yaw, &what) {
            Err(e) if self.s.world.robot().standing_on.as_ref() != Some(object) => Err(e),
            _ => Ok(()),
        }
    }
}
