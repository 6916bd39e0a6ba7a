//! push_to in physics: the route (straight or L, chosen again before each leg), the approach to the
//! side the box is pushed from, each leg pushed with the policy, and what stopped a box that did not move.

use super::*;

impl Attempt<'_> {
    pub(super) fn push(&mut self, primitive: &Primitive) -> Result<String, Failure> {
        let Primitive::PushTo { object, .. } = primitive else {
            return Err(failure(FailureReason::InvalidTarget, "not a push"));
        };
        let map = self.map();
        let effect = map
            .check(primitive)
            .map_err(|e| failure(e.reason, e.detail))?;
        let start = self.box_position(object)?;
        let mut legs = self.choose_route(object, start, &effect.box_path);
        // Legs are pushed one by one; before each, the route is chosen again from where the box is (it
        // may have stopped off its corner, or been nudged while the robot walked round it).
        for _ in 0..5 {
            let Some(to) = legs.first().copied() else {
                break;
            };
            let from = self.box_position(object)?;
            let Some(dir) = (to - from).normalized() else {
                legs.remove(0);
                continue;
            };
            self.approach_box(object, dir)?;
            let now = self.box_position(object)?;
            if now.distance(from) > REROUTE_M {
                legs = self.reroute(object, now, &legs);
                continue;
            }
            self.push_along(object, to, dir)?;
            legs.remove(0);
            if legs.is_empty() {
                break;
            }
            self.back_off();
            let now = self.box_position(object)?;
            legs = self.reroute(object, now, &legs);
        }
        if !legs.is_empty() {
            return Err(failure(
                FailureReason::Stuck,
                format!("{object} could not be pushed along its route: it kept being moved off it"),
            ));
        }
        let end = self.box_position(object)?;
        self.s.perception.note_pushed(object, &self.s.world);
        self.s
            .perception
            .learn_movability(object, Movability::Movable);
        Ok(format!(
            "{object} moved {:.2} m to ({:.2}, {:.2})",
            end.distance(start),
            end.x,
            end.y
        ))
    }

    /// The rest of a push route, chosen again from the box's position `now`.
    fn reroute(&self, object: &ObjectId, now: Vec2, legs: &[Vec2]) -> Vec<Vec2> {
        let mut path = vec![now];
        path.extend(legs.iter().copied());
        self.choose_route(object, now, &path)
    }

    /// Where the robot stands to push a box of `size` at `at` along `dir`.
    fn approach_pose(&self, size: arbornav_core::Vec3, at: Vec2, dir: Vec2) -> Vec2 {
        let half_along = half_extent_along(size.x, size.y, dir);
        at - dir * (half_along + self.s.task.robot.length_m / 2.0 + APPROACH_GAP_M)
    }

    /// The legs (box waypoints after the start) of a push.
    ///
    /// The rules plan a box's route with a 2 cm gap to what it passes, and a push stops within 10 cm of
    /// its target: a leg that slides the box along a face that close catches the face's corner. So the
    /// candidates are the route the rules chose, then the two L-shaped routes and the straight one, each
    /// to the target and to ends moved by up to 6 cm (within the push tolerance). Routes whose box keeps
    /// [`SWEEP_CLEARANCE_M`] from everything it passes come first, fewest legs first (each leg is a walk
    /// round the box), in that order; then the rest, most clearance first. The first of them that the
    /// robot's body (longer than the disc the rules plan with) can push, and whose legs the rules accept,
    /// is taken.
    fn choose_route(&self, object: &ObjectId, start: Vec2, planned: &[Vec2]) -> Vec<Vec2> {
        let Some(&end) = planned.last() else {
            return Vec::new();
        };
        let planned_legs: Vec<Vec2> = planned.iter().skip(1).copied().collect();
        let Some(size) = self.s.world.object(object).map(|o| o.size_m) else {
            return planned_legs;
        };
        let mut candidates = vec![planned_legs.clone()];
        for (dx, dy) in END_OFFSETS_M {
            let e = end + Vec2::new(dx, dy);
            let d = e - start;
            // A leg shorter than the push tolerance would be done before it starts.
            if d.x.abs() >= MIN_LEG_M && d.y.abs() >= MIN_LEG_M {
                candidates.push(vec![start + Vec2::new(d.x, 0.0), e]);
                candidates.push(vec![start + Vec2::new(0.0, d.y), e]);
            }
            candidates.push(vec![e]);
        }
        // Routes that keep the box SWEEP_CLEARANCE_M from what it passes come first, fewest legs first
        // (every leg is a walk round the box); then the others, most clearance first.
        let others: Vec<Rect> = self
            .s
            .world
            .objects()
            .filter(|o| o.id != *object && self.s.perception.knows(&o.id))
            .map(|o| o.footprint())
            .collect();
        let mut ranked: Vec<(bool, f64, usize, usize)> = candidates
            .iter()
            .enumerate()
            .map(|(i, legs)| {
                let c = sweep_clearance(&others, size, start, legs);
                (c >= SWEEP_CLEARANCE_M, c, legs.len(), i)
            })
            .collect();
        ranked.sort_by(|a, b| {
            b.0.cmp(&a.0).then(if a.0 {
                a.2.cmp(&b.2).then(a.3.cmp(&b.3))
            } else {
                b.1.total_cmp(&a.1).then(a.2.cmp(&b.2)).then(a.3.cmp(&b.3))
            })
        });
        let robot_half = self.s.task.robot.length_m / 2.0;
        let feasible = |legs: &[Vec2]| {
            let mut at = start;
            let mut robot = self.s.world.robot().position_m.xy();
            for e in legs {
                let Some(dir) = (*e - at).normalized() else {
                    continue;
                };
                let map = self.map_with(Some((object, at)), 0.0);
                let leg =
                    Primitive::push_to(object.clone(), arbornav_core::Target::point(e.x, e.y));
                if map.check(&leg).is_err() {
                    return false;
                }
                let approach = self.approach_pose(size, at, dir);
                if map.walk_path(robot, approach).is_none() {
                    return false;
                }
                let half_along = half_extent_along(size.x, size.y, dir);
                robot = *e - dir * (half_along + robot_half);
                at = *e;
            }
            true
        };
        ranked
            .iter()
            .map(|r| &candidates[r.3])
            .find(|legs| feasible(legs))
            .cloned()
            .unwrap_or(planned_legs)
    }

    fn box_position(&self, id: &ObjectId) -> Result<Vec2, Failure> {
        self.s
            .world
            .object(id)
            .map(|o| o.position_m)
            .ok_or_else(|| failure(FailureReason::UnknownObject, format!("no object `{id}`")))
    }

    /// Walks to the approach pose behind the box for a push along `dir`.
    pub(super) fn approach_box(&mut self, object: &ObjectId, dir: Vec2) -> Result<(), Failure> {
        let (size, at) = match self.s.world.object(object) {
            Some(o) => (o.size_m, o.position_m),
            None => {
                return Err(failure(
                    FailureReason::UnknownObject,
                    format!("no `{object}`"),
                ));
            }
        };
        let approach = self.approach_pose(size, at, dir);
        let yaw = dir.y.atan2(dir.x);
        let side = side_facing(dir * -1.0);
        let here = self.s.world.robot().position_m.xy();
        // Round the box with room for the 0.70 m body to turn (a body brushing past it would shove it off
        // its corner), then straight in to the approach pose; if there is no such room, the plain path.
        let pre = approach - dir * APPROACH_RUN_IN_M;
        let roomy = self
            .map_with(Some((object, at)), BOX_CLEARANCE_M)
            .walk_path(here, pre)
            .map(|mut p| {
                p.push(approach);
                p
            });
        let path = roomy
            .or_else(|| self.map().walk_path(here, approach))
            .ok_or_else(|| {
                failure(
                    FailureReason::Unreachable,
                    format!("no path to the {side} side of {object}, where the push starts"),
                )
            })?;
        let what = format!("the {side} side of {object}");
        self.follow(&path, yaw, &what)
    }

    /// Turns the body on the spot to heading `yaw` within `within_rad` (at most 4 s).
    pub(super) fn turn_to(&mut self, yaw: f64, within_rad: f64) {
        self.c.loco.step_up = true;
        let max = self.c.loco.limits.max_yaw_rate_rad_s;
        for _ in 0..40 {
            let err = arbornav_core::wrap_angle(yaw - self.s.world.robot().yaw_rad);
            if err.abs() <= within_rad {
                break;
            }
            // Slow down into the heading: the yaw rate tracks 2 rad/s per radian of error.
            let rate = (2.0 * err).clamp(-max, max);
            self.physics_steps(VelocityCommand::new(0.0, 0.0, rate), SUBSTEPS, None);
        }
        self.settle();
    }

    /// Backs the body 0.3 m away from the box it has just pushed (before walking round it to push in
    /// another direction, so that turning does not shove the box off its corner).
    fn back_off(&mut self) {
        let back = VelocityCommand::new(-0.3, 0.0, 0.0);
        self.c.loco.step_up = false;
        for _ in 0..10 {
            self.physics_steps(back, SUBSTEPS, None);
        }
        self.settle();
    }

    /// Pushes the box along `dir` to `to` with the push policy, from the approach pose.
    fn push_along(&mut self, object: &ObjectId, to: Vec2, dir: Vec2) -> Result<(), Failure> {
        let at = self.box_position(object)?;
        let side = side_facing(dir * -1.0);
        let goal = SkillGoal::Push {
            object: object.clone(),
            target: to,
        };
        let leg_m = at.distance(to);
        let timeout_s = leg_m / 0.1 + 8.0;
        let start_s = self.s.time_s;
        let mut best = f64::INFINITY;
        let mut best_at = self.s.time_s;
        let mut contact_s = 0.0;
        let mut moved_since_contact = at;
        let level_z = self.s.world.robot().position_m.z;
        loop {
            if goal.reached(&self.s.world)? {
                return Ok(());
            }
            self.check_safety(level_z)?;
            let b = self.box_position(object)?;
            let d = b.distance(to);
            if d < best - 0.05 {
                best = d;
                best_at = self.s.time_s;
            }
            let pressed = self.control_step(SkillKind::PushTo, &goal, &goal)?;
            let b_now = self.box_position(object)?;
            if pressed.contains(object) {
                contact_s += 1.0 / crate::CONTROL_HZ;
            }
            if b_now.distance(moved_since_contact) > 0.03 {
                moved_since_contact = b_now;
                contact_s = 0.0;
            }
            if contact_s >= self.c.config.immovable_after_s {
                // A box jammed against another object does not move either; the robot sees what it
                // touches, so that is not taken for an immovable box.
                if let Some(other) = self.jammed_against(object, dir) {
                    return Err(failure(
                        FailureReason::Blocked,
                        format!(
                            "pushed {object} {} but it is jammed against {other}",
                            arbornav_core::compass(dir)
                        ),
                    ));
                }
                // A box that has moved (in this push, an earlier one, or from where it stood) is movable:
                // what holds it now is a jam, named by what touches it.
                if self.has_moved(object, at) {
                    self.s
                        .perception
                        .learn_movability(object, Movability::Movable);
                    let held_by = self
                        .touching(object)
                        .unwrap_or_else(|| "something it is wedged against".to_string());
                    return Err(failure(
                        FailureReason::Blocked,
                        format!(
                            "pushed {object} {} but it stopped moving {d:.2} m short of its target: it is \
                             movable (it has moved) and held by {held_by}",
                            arbornav_core::compass(dir)
                        ),
                    ));
                }
                self.s
                    .perception
                    .learn_movability(object, Movability::Immovable);
                return Err(failure(
                    FailureReason::Immovable,
                    format!(
                        "pushed {object} {} from its {side} side for {:.0} s but it did not move: it is immovable",
                        arbornav_core::compass(dir),
                        self.c.config.immovable_after_s
                    ),
                ));
            }
            if self.s.time_s - best_at > self.c.config.stuck_after_s {
                self.meet_unseen_near_robot();
                return Err(failure(
                    FailureReason::Stuck,
                    format!(
                        "{object} stopped {:.2} m short of its target (no progress for {:.0} s)",
                        d, self.c.config.stuck_after_s
                    ),
                ));
            }
            if self.s.time_s - start_s > timeout_s {
                return Err(failure(
                    FailureReason::Timeout,
                    format!("{object} did not reach its target within {timeout_s:.0} s"),
                ));
            }
        }
    }

    /// The object that the box `id`, pushed along `dir`, runs into: one
    /// within 3 cm of its leading face and overlapping it across the push, if any. An object touching the
    /// box from the side does not hold it (box rotations are locked, and a side contact pushes across
    /// the push, not against it).
    pub(super) fn jammed_against(&self, id: &ObjectId, dir: Vec2) -> Option<String> {
        let b = self.s.world.object(id)?.footprint();
        let along_x = dir.x.abs() >= dir.y.abs();
        let forward = if along_x { dir.x } else { dir.y } >= 0.0;
        self.s
            .world
            .objects()
            .filter(|o| o.id != *id)
            .find(|o| {
                let f = o.footprint();
                let (lead, face) = match (along_x, forward) {
                    (true, true) => (b.max.x, f.min.x),
                    (true, false) => (-b.min.x, -f.max.x),
                    (false, true) => (b.max.y, f.min.y),
                    (false, false) => (-b.min.y, -f.max.y),
                };
                let s = b.separation(&f);
                let across = if along_x { s.y } else { s.x };
                across < 0.0 && (-0.05..0.03).contains(&(face - lead))
            })
            .map(|o| o.id.to_string())
    }

    /// Whether box `id` is known to move: it has moved more than 3 cm from `push_from` (where this push
    /// started), from where it stood at the start of the episode, or a push has moved it before.
    fn has_moved(&self, id: &ObjectId, push_from: Vec2) -> bool {
        let Some(now) = self.s.world.object(id).map(|o| o.position_m) else {
            return false;
        };
        now.distance(push_from) > 0.03
            || self
                .c
                .box_starts
                .get(id)
                .is_some_and(|start| now.distance(*start) > 0.03)
            || self
                .s
                .perception
                .remembered(id)
                .is_some_and(|m| m.movable == Movability::Movable)
    }
}

/// The smallest side gap, metres, between a box of `size` pushed from `start` along `legs` and the
/// footprints `others` that it passes, sampled every 5 cm. Footprints are axis-aligned, so a leg runs along
/// its main axis: at each sample, an object whose extent along that axis overlaps the box's counts with
/// the gap across it (negative where they overlap across it too: a corner the box would catch). An
/// object ahead that the box stops short of does not count: a box pushed beside an object ends close to
/// it on purpose.
fn sweep_clearance(others: &[Rect], size: arbornav_core::Vec3, start: Vec2, legs: &[Vec2]) -> f64 {
    let mut clearance = f64::INFINITY;
    let mut at = start;
    for &e in legs {
        let d = e - at;
        if d.length() < 1e-9 {
            continue;
        }
        let along_x = d.x.abs() >= d.y.abs();
        let samples = ((d.length() / 0.05).ceil() as usize).max(1);
        for k in 1..=samples {
            let b = Rect::from_center(at + d * (k as f64 / samples as f64), size.x, size.y);
            for o in others {
                let s = b.separation(o);
                let (s_along, s_across) = if along_x { (s.x, s.y) } else { (s.y, s.x) };
                // Overlapping along the push by more than a millimetre: the box is beside it.
                if s_along < -1e-3 {
                    clearance = clearance.min(s_across);
                }
            }
        }
        at = e;
    }
    clearance
}
