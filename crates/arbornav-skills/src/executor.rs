//! The physics executor: the [`PolicyController`] of the simulated environment ([`arbornav_sim::SimEnv`]),
//! whose primitives are carried out by the skill policies in Rapier, closed loop, at
//! [`CONTROL_HZ`](crate::CONTROL_HZ) over [`PHYSICS_HZ`] physics.
//!
//! Each primitive is turned into skill goals the way a robot's mission layer would do it, from the robot's
//! own map (the objects it has perceived, at the poses its close-range tracking gives):
//!
//! - `walk_to`: the target is resolved and a path is planned on the map (0.1 m grid of
//!   [`arbornav_rules::SceneModel`]); the walk policy follows a carrot 0.8 m ahead on it, avoiding what its
//!   range rays see, and ends at the target pose.
//! - `push_to`: the box's route (straight or L-shaped, from the same rules) is split into straight legs; for
//!   each, the robot walks to the approach pose behind the box and the push policy pushes it to the leg's end.
//! - `climb_onto`: the climb policy, from beside the object, until the robot stands on its top.
//!
//! A skill ends with success, or with the reason physics gave: an immovable box (no progress while the body
//! pushes against it), stuck (no progress), fell (lower than the level it started on, when it should not
//! be), left the feasible area, too high (the body could not step up), or timeout. A failed primitive leaves
//! the world as the attempt left it. The planner sees only the task and the observations.

use crate::skill::{SUBSTEPS, SkillGoal, command_of_action, gait_steps_up};
use crate::{PHYSICS_HZ, PolicySet, SkillError};
use arbornav_core::half_extent_along;
use arbornav_core::{
    FailureReason, Movability, ObjectId, ObjectKind, Primitive, Rect, SkillKind, Vec2,
    point_in_polygon,
};
use arbornav_rules::{ModelObject, SceneModel};
use arbornav_sim::{
    ControlOutcome, Controller, GLIMPSE_SPACING_M, Locomotion, SimEnv, SimState, VelocityCommand,
};
use std::sync::Arc;

// A push (approach, legs, reroutes, jams) and a climb (alignment, step up) are long enough to read apart;
// both are methods of `Attempt`, next to the walk and the controller loop they share.
mod climb;
mod push;

/// Limits of the physics executor's skill monitoring.
#[derive(Clone, Debug, PartialEq)]
pub struct PhysicsConfig {
    /// Rate of the motion frames kept for recording, hertz (at most the physics rate).
    pub frame_hz: f64,
    /// A skill that has not come 5 cm closer to done in this long is stuck, seconds.
    pub stuck_after_s: f64,
    /// A box that has not moved 3 cm while the body pushes against it for this long is immovable, seconds.
    pub immovable_after_s: f64,
    /// Carrot distance along a walking path, metres.
    pub carrot_m: f64,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        Self {
            frame_hz: 50.0,
            stuck_after_s: 4.0,
            immovable_after_s: 2.0,
            carrot_m: 0.8,
        }
    }
}

/// Gap between the robot's front and the box at the approach pose of a push, metres.
const APPROACH_GAP_M: f64 = 0.05;

/// A walk that stalls this close to its end pose (metres, radians) for this long (seconds) is done.
const NEAR_END_M: f64 = 0.25;
const NEAR_END_YAW_RAD: f64 = 0.4;
const NEAR_END_STALL_S: f64 = 1.5;
/// A walk on the ground that stalls this close to its end (metres) for this long (seconds), with a straight
/// way there on the map, finishes under a plain controller: turn towards the end, walk straight to it,
/// turn to the end heading. The walk policy holds still there at times, 0.3-0.4 m short, most often when
/// the end heading is far from the heading it arrives with (`l3-s2026-032`, physics: three walks stuck
/// 0.27-0.39 m short in one episode, four in another).
const FINISH_M: f64 = 0.6;
const FINISH_AFTER_S: f64 = 2.0;
/// The finishing controller: heading error (radians) above which it turns on the spot, and its speeds.
const FINISH_TURN_RAD: f64 = 0.35;
const FINISH_MAX_M_S: f64 = 0.3;
const FINISH_MIN_M_S: f64 = 0.06;
/// How far a walk may push a box before it stops (a walk that brushes a box moves it a few centimetres).
/// Without the stop, a look walk whose end point lay in a box the robot had not seen shoved it 0.5 m, and the
/// walk beside it that followed shoved it 1.2 m more, away from the platform its stair needed
/// (`l1-s2026-034`, physics).
const WALK_SHOVE_M: f64 = 0.15;
/// A box this close to the body (beyond half its length) when a walk begins is one it touches: leaving it may
/// nudge it, and that does not stop the walk.
const WALK_TOUCH_M: f64 = 0.1;

/// Extra clearance a walk on the ground keeps from what it passes when it can, metres: with it the 0.70 m
/// body has room to turn at the corners of its path (the planner's clearance, half its width and 5 cm,
/// does not: in `l3-s2026-032`, physics, a walk round the end of a screen through a 0.5 m gap got stuck
/// at the gap's mouth three times in a row, the body's end against the wall as it turned).
const WALK_ROOM_M: f64 = 0.15;
/// The roomy way is taken when it is at most this much longer than the plain one (times, plus metres).
const WALK_ROOM_DETOUR: (f64, f64) = (1.5, 2.0);

/// Extra clearance kept round a box the robot walks round to push, metres, and the straight run-in to
/// the approach pose from outside it.
const BOX_CLEARANCE_M: f64 = 0.25;
const APPROACH_RUN_IN_M: f64 = 0.35;

/// A push route whose box passes every other object this far away is safe from catching a corner,
/// metres (the push policy holds a box's line within a few centimetres).
const SWEEP_CLEARANCE_M: f64 = 0.04;

/// Offsets, metres, of the ends a push route may be moved to (within the push tolerance of 0.1 m) to
/// give the box room; no offset first.
const END_OFFSETS_M: [(f64, f64); 13] = [
    (0.0, 0.0),
    (0.03, 0.0),
    (-0.03, 0.0),
    (0.0, 0.03),
    (0.0, -0.03),
    (0.06, 0.0),
    (-0.06, 0.0),
    (0.0, 0.06),
    (0.0, -0.06),
    (0.04, 0.04),
    (0.04, -0.04),
    (-0.04, 0.04),
    (-0.04, -0.04),
];

/// The shortest leg of an L-shaped push route the executor makes up, metres (more than the push
/// tolerance of 0.1 m, or the leg would be done before it starts).
const MIN_LEG_M: f64 = 0.15;

/// A box that moved more than this while the robot walked to push it gets its route chosen again, metres.
const REROUTE_M: f64 = 0.08;

/// A climb from the ground (from a step) facing farther than this from the side it climbs turns first,
/// to within `CLIMB_TURN_TO_RAD`, radians (the climb policy's training ranges: 0.5 and 0.3).
const CLIMB_FACING_GROUND_RAD: f64 = 0.5;
const CLIMB_FACING_STEP_RAD: f64 = 0.3;
const CLIMB_TURN_TO_RAD: f64 = 0.15;

/// How far inside the nearest edge of the feasible area a robot that ended outside it walks back to, metres.
const RETURN_INSIDE_M: f64 = 0.3;

/// Farthest the robot's centre may be from an object's footprint for climb_onto to start, metres.
const CLIMB_START_MAX_M: f64 = 0.9;

/// A box climbed from the ground is climbed towards an object standing within this gap of one of its faces
/// (`Attempt::brace`), metres: about what a push "beside" something leaves, with room for a box that
/// stopped short.
const BRACE_GAP_M: f64 = 0.3;
/// How far such an object must overlap the face along it to hold the box, metres.
const BRACE_OVERLAP_M: f64 = 0.1;
/// A climb that ends farther than this from the middle of the top walks there (`Attempt::centre_on`),
/// metres.
const CLIMB_CENTRE_M: f64 = 0.1;

/// Why a skill stopped short.
struct Failure {
    reason: FailureReason,
    detail: String,
}

fn failure(reason: FailureReason, detail: impl Into<String>) -> Failure {
    Failure {
        reason,
        detail: detail.into(),
    }
}

impl From<SkillError> for Failure {
    fn from(e: SkillError) -> Self {
        // A policy that cannot run leaves the robot where it is: to the planner, the skill is stuck.
        failure(
            FailureReason::Stuck,
            format!("the skill could not run: {e}"),
        )
    }
}

/// The policy controller: primitives carried out closed loop by the skill policies in physics, on the
/// robot's locomotion layer.
pub struct PolicyController {
    loco: Locomotion,
    policies: Arc<PolicySet>,
    config: PhysicsConfig,
    steps_since_frame: u32,
    /// Set while the robot walks back into the feasible area (the area guard would stop it at once).
    guard_area_off: bool,
    /// Where each box stood at the start of the episode: a box that has left it is known to be movable.
    box_starts: std::collections::BTreeMap<ObjectId, Vec2>,
}

/// The physics environment: the simulated environment (ground truth in a Rapier [`arbornav_sim::World`]
/// that integrates dynamics, egocentric perception) over the [`PolicyController`].
///
/// ```no_run
/// # use arbornav_skills::{PhysicsEnv, PolicyController, PolicySet};
/// # let scenario = arbornav_sim::Scenario::builtin("S1").unwrap();
/// let env = PhysicsEnv::with_controller(&scenario, 0, PolicyController::new(PolicySet::builtin().unwrap()));
/// ```
pub type PhysicsEnv = SimEnv<PolicyController>;

impl PolicyController {
    /// The controller of `policies`, with the default monitoring limits.
    pub fn new(policies: Arc<PolicySet>) -> Self {
        Self::with_config(policies, PhysicsConfig::default())
    }

    pub fn with_config(policies: Arc<PolicySet>, config: PhysicsConfig) -> Self {
        Self {
            loco: Locomotion::default(),
            policies,
            config,
            steps_since_frame: 0,
            guard_area_off: false,
            box_starts: Default::default(),
        }
    }
}

impl Controller for PolicyController {
    fn start(&mut self, state: &SimState) {
        self.box_starts = state
            .world
            .objects()
            .filter(|o| o.kind == ObjectKind::Box)
            .map(|o| (o.id.clone(), o.position_m))
            .collect();
    }

    fn run(&mut self, state: &mut SimState, primitive: &Primitive) -> ControlOutcome {
        Attempt {
            s: state,
            c: self,
            met: Vec::new(),
        }
        .run(primitive)
    }
}

/// One primitive being carried out: the simulation's state, the controller, and the objects the robot
/// has not seen that it ran into.
struct Attempt<'a> {
    s: &'a mut SimState,
    c: &'a mut PolicyController,
    met: Vec<ObjectId>,
}

impl Attempt<'_> {
    /// The robot's map: the objects it has perceived, at their tracked poses, with the movability it has
    /// learned (unknown counts as movable: it has to try).
    fn map(&self) -> SceneModel {
        self.map_with(None, 0.0)
    }

    /// The map with one box placed elsewhere (to check the legs of a push before doing them) and grown by
    /// `grow_m` on every side (to walk round it with room to turn).
    fn map_with(&self, moved: Option<(&ObjectId, Vec2)>, grow_m: f64) -> SceneModel {
        let objects = self
            .s
            .world
            .objects()
            .filter(|o| self.s.perception.knows(&o.id))
            .map(|o| match o.kind {
                ObjectKind::Box => {
                    let movable = self
                        .s
                        .perception
                        .remembered(&o.id)
                        .is_none_or(|m| m.movable != Movability::Immovable);
                    let (at, size) = match moved {
                        Some((id, at)) if *id == o.id => (
                            at,
                            arbornav_core::Vec3::new(
                                o.size_m.x + 2.0 * grow_m,
                                o.size_m.y + 2.0 * grow_m,
                                o.size_m.z,
                            ),
                        ),
                        _ => (o.position_m, o.size_m),
                    };
                    ModelObject::new_box(o.id.clone(), at, size, movable)
                }
                ObjectKind::Platform | ObjectKind::Wall => o.model(),
            })
            .collect();
        self.s.world.scene_model(&self.s.task, objects)
    }

    /// The way a walk on the ground takes from `here` to `end`: on the map with every object grown by
    /// [`WALK_ROOM_M`] (but those already that close to `here` or `end`, which would close them), when that
    /// way exists and is at most [`WALK_ROOM_DETOUR`] longer than the plain one; else the plain way of the
    /// map (the one the rules checked). `None` when the map has no way at all.
    fn walk_route(&self, here: Vec2, end: Vec2) -> Option<Vec<Vec2>> {
        let plain = self.map().walk_path(here, end)?;
        if self.s.world.robot().standing_on.is_some() {
            return Some(plain);
        }
        let room = self.s.task.robot.clearance_radius_m() + WALK_ROOM_M;
        let mut roomy = self.map();
        for o in &mut roomy.objects {
            let near = |p: Vec2| o.footprint.distance_to_point(p) <= room;
            if !near(here) && !near(end) {
                o.footprint = o.footprint.inflate(WALK_ROOM_M);
            }
        }
        let length = |p: &[Vec2]| p.windows(2).map(|w| w[0].distance(w[1])).sum::<f64>();
        let (times, plus) = WALK_ROOM_DETOUR;
        match roomy.walk_path(here, end) {
            Some(r) if length(&r) <= times * length(&plain) + plus => Some(r),
            _ => Some(plain),
        }
    }

    /// One control period of `skill` towards `goal`: observe, act, five physics steps. Returns the
    /// objects the body pressed against in any of them.
    /// The period ends early, at the physics step where `done` is reached (so that a fast robot does not
    /// overshoot a small box top).
    fn control_step(
        &mut self,
        skill: SkillKind,
        goal: &SkillGoal,
        done: &SkillGoal,
    ) -> Result<Vec<ObjectId>, SkillError> {
        self.c.loco.step_up = gait_steps_up(skill);
        let obs = goal.observe(&self.s.world, &self.c.loco)?;
        let action = self.c.policies.get(skill).act(&obs)?;
        let cmd = command_of_action(&action);
        Ok(self.physics_steps(cmd, SUBSTEPS, Some(done)))
    }

    fn physics_steps(
        &mut self,
        cmd: VelocityCommand,
        n: u32,
        done: Option<&SkillGoal>,
    ) -> Vec<ObjectId> {
        let dt = 1.0 / PHYSICS_HZ;
        let every = (PHYSICS_HZ / self.c.config.frame_hz.clamp(1.0, PHYSICS_HZ)).round() as u32;
        let mut pressed: Vec<ObjectId> = Vec::new();
        for _ in 0..n {
            for id in self.s.world.step_robot(&mut self.c.loco, cmd, dt).pressed {
                if !pressed.contains(&id) {
                    pressed.push(id);
                }
            }
            self.s.time_s += dt;
            self.c.steps_since_frame += 1;
            if self.c.steps_since_frame >= every.max(1) {
                self.c.steps_since_frame = 0;
                self.s.motion.push(self.s.world.snapshot(self.s.time_s));
            }
            if done.is_some_and(|g| g.reached(&self.s.world).unwrap_or(false)) {
                break;
            }
        }
        pressed
    }

    /// Stops the body where it is when a skill ends (the locomotion layer's stand command; braking within
    /// the acceleration limit would carry a robot at walking speed a quarter metre on, off a box top).
    fn settle(&mut self) {
        self.c.loco.halt();
    }

    /// Whether the robot's centre is inside the feasible area.
    fn inside_area(&self) -> bool {
        point_in_polygon(self.s.world.robot().position_m.xy(), &self.s.task.area)
    }

    /// Brings a robot that stands outside the feasible area (a walk that ended a few centimetres past its
    /// edge: nothing physical marks the edge) back in: a straight walk to a point `RETURN_INSIDE_M` inside
    /// the nearest edge. Returns what it did, or the failure if it could not.
    fn return_inside(&mut self) -> Result<Option<String>, Failure> {
        if self.inside_area() {
            return Ok(None);
        }
        let here = self.s.world.robot().position_m.xy();
        let outside = || {
            failure(
                FailureReason::OutsideArea,
                format!(
                    "the robot is outside the feasible area at ({:.2}, {:.2}) and found no way back in",
                    here.x, here.y
                ),
            )
        };
        let edge = nearest_on_polygon(&self.s.task.area, here).ok_or_else(outside)?;
        let inward = (edge - here).normalized().ok_or_else(outside)?;
        let target = [RETURN_INSIDE_M, RETURN_INSIDE_M / 2.0, 0.05]
            .iter()
            .map(|d| edge + inward * *d)
            .find(|p| point_in_polygon(*p, &self.s.task.area))
            .ok_or_else(outside)?;
        let yaw = self.s.world.robot().yaw_rad;
        self.follow_unguarded(&[here, target], yaw, "the feasible area")?;
        if !self.inside_area() {
            return Err(outside());
        }
        let p = self.s.world.robot().position_m;
        Ok(Some(format!(
            "walked back into the feasible area from ({:.2}, {:.2}) to ({:.2}, {:.2})",
            here.x, here.y, p.x, p.y
        )))
    }

    /// Checks the things a skill must end on: still inside the area, not below its level.
    fn check_safety(&self, level_z: f64) -> Result<(), Failure> {
        let r = self.s.world.robot();
        if !self.c.guard_area_off && !point_in_polygon(r.position_m.xy(), &self.s.task.area) {
            return Err(failure(
                FailureReason::OutsideArea,
                format!(
                    "the robot left the feasible area at ({:.2}, {:.2})",
                    r.position_m.x, r.position_m.y
                ),
            ));
        }
        if r.position_m.z < level_z - 0.1 {
            return Err(failure(
                FailureReason::Fell,
                format!(
                    "the robot fell from {:.2} m to {:.2} m",
                    level_z, r.position_m.z
                ),
            ));
        }
        Ok(())
    }

    /// [`Self::follow`] without the feasible-area guard (to walk back into the area).
    fn follow_unguarded(&mut self, path: &[Vec2], yaw_rad: f64, what: &str) -> Result<(), Failure> {
        self.c.guard_area_off = true;
        let result = self.follow(path, yaw_rad, what);
        self.c.guard_area_off = false;
        result
    }

    /// Walks along `path` to its end, facing `yaw_rad` there.
    fn follow(&mut self, path: &[Vec2], yaw_rad: f64, what: &str) -> Result<(), Failure> {
        self.follow_minding(path, yaw_rad, what, false)
    }

    /// [`Self::follow`]; with `no_shoving` (a walk on the ground), the walk stops as soon as the body has
    /// pushed a box [`WALK_SHOVE_M`] from where it stood when the walk began (a walk is not a push: the body
    /// would shove a box it had not seen, or one whose estimate was off, out of the place a plan counts
    /// on), and a walk that sees on its way an object that closes the path it follows plans the rest of the
    /// way again on what it now knows (when the map leaves a way).
    ///
    /// On the ground, the robot sees as it goes: every [`GLIMPSE_SPACING_M`] ([`arbornav_sim::Perception::glimpse`]).
    fn follow_minding(
        &mut self,
        path: &[Vec2],
        yaw_rad: f64,
        what: &str,
        no_shoving: bool,
    ) -> Result<(), Failure> {
        let Some(&end) = path.last() else {
            return Ok(());
        };
        let mut path = path.to_vec();
        let mut glimpsed_at = self.s.world.robot().position_m.xy();
        // The boxes a shove stops the walk for, where they stand now; those the body already touches may be
        // nudged as it leaves them.
        let start = self.s.world.robot().position_m.xy();
        let touching = self.s.task.robot.length_m / 2.0 + WALK_TOUCH_M;
        let boxes_at: Vec<(ObjectId, Vec2)> = if no_shoving {
            self.s
                .world
                .objects()
                .filter(|o| o.kind == arbornav_core::ObjectKind::Box)
                .filter(|o| o.footprint().distance_to_point(start) > touching)
                .map(|o| (o.id.clone(), o.position_m))
                .collect()
        } else {
            Vec::new()
        };
        let length: f64 = path.windows(2).map(|w| w[0].distance(w[1])).sum();
        let timeout_s = length / 0.3 + 10.0;
        let level_z = self.s.world.robot().position_m.z;
        let final_goal = SkillGoal::Walk {
            target: end,
            yaw_rad,
        };
        let start_s = self.s.time_s;
        let mut best = f64::INFINITY;
        let mut best_at = self.s.time_s;
        let mut seg = 0usize;
        let mut finishing = false;
        loop {
            if final_goal.reached(&self.s.world)? {
                return Ok(());
            }
            self.check_safety(level_z)?;
            let here = self.s.world.robot().position_m.xy();
            if here.distance(glimpsed_at) >= GLIMPSE_SPACING_M
                && self.s.world.robot().standing_on.is_none()
            {
                glimpsed_at = here;
                let r = self.s.world.robot().clone();
                let seen = self
                    .s
                    .perception
                    .glimpse(&self.s.world, r.position_m, r.yaw_rad, None);
                // With no way left on the map (which keeps the planner's clearance), the body goes on
                // the way it follows: it may still pass, or it meets what stops it.
                if no_shoving
                    && self.closes(&seen, here, &path[seg.min(path.len() - 1)..])
                    && let Some(again) = self.walk_route(here, end)
                {
                    path = again;
                    seg = 0;
                    best = f64::INFINITY;
                    best_at = self.s.time_s;
                }
            }
            let (carrot, carrot_yaw, remaining) =
                carrot_on(&path, &mut seg, here, self.c.config.carrot_m);
            let goal = if carrot.distance(end) < 1e-6 {
                final_goal.clone()
            } else {
                SkillGoal::Walk {
                    target: carrot,
                    yaw_rad: carrot_yaw,
                }
            };
            let yaw_err = arbornav_core::wrap_angle(yaw_rad - self.s.world.robot().yaw_rad).abs();
            let d = remaining + here.distance(carrot).min(self.c.config.carrot_m) + 0.3 * yaw_err;
            if d < best - 0.05 {
                best = d;
                best_at = self.s.time_s;
            }
            // Close to the end, in among obstacles, the walk policy may hold still a little short of the
            // pose: close enough for the skill that follows (push_to and climb_onto were trained from up to
            // 0.5 m and 0.5 rad off), so the walk counts as done.
            let close = here.distance(end) <= NEAR_END_M && yaw_err <= NEAR_END_YAW_RAD;
            if close && self.s.time_s - best_at > NEAR_END_STALL_S {
                return Ok(());
            }
            if no_shoving
                && !finishing
                && here.distance(end) <= FINISH_M
                && self.s.time_s - best_at > FINISH_AFTER_S
                && self.map().walk_path(here, end).is_some_and(|p| {
                    // about straight: the grid's way is no longer than the line by more than a cell or two
                    let length: f64 = p.windows(2).map(|w| w[0].distance(w[1])).sum();
                    length <= 1.15 * here.distance(end) + 0.1
                })
            {
                finishing = true;
                best_at = self.s.time_s;
            }
            if self.s.time_s - best_at > self.c.config.stuck_after_s {
                self.meet_unseen_near_robot();
                return Err(failure(
                    FailureReason::Stuck,
                    format!(
                        "the robot got stuck {:.2} m short of {what} (no progress for {:.0} s)",
                        here.distance(end),
                        self.c.config.stuck_after_s
                    ),
                ));
            }
            if self.s.time_s - start_s > timeout_s {
                return Err(failure(
                    FailureReason::Timeout,
                    format!("the robot did not reach {what} within {timeout_s:.0} s"),
                ));
            }
            let pressed = if finishing {
                self.c.loco.step_up = gait_steps_up(SkillKind::WalkTo);
                let cmd = self.finishing_command(end, yaw_rad);
                self.physics_steps(cmd, SUBSTEPS, Some(&final_goal))
            } else {
                self.control_step(SkillKind::WalkTo, &goal, &final_goal)?
            };
            if let Some((id, moved)) = self.shoved(&boxes_at, &pressed) {
                if !self.s.perception.knows(&id) {
                    self.met.push(id.clone());
                }
                let here = self.s.world.robot().position_m.xy();
                return Err(failure(
                    FailureReason::Blocked,
                    format!(
                        "the robot ran into {id} {:.2} m short of {what} and stopped, having pushed it {:.2} m",
                        here.distance(end),
                        moved
                    ),
                ));
            }
        }
    }

    /// The finishing controller's command towards the end pose (`end`, `yaw_rad`; see [`FINISH_M`]): turn on
    /// the spot towards the end while it is off by more than [`FINISH_TURN_RAD`], walk straight to within
    /// [`NEAR_END_M`] of it (slowing into it), then turn to the end heading.
    fn finishing_command(&self, end: Vec2, yaw_rad: f64) -> VelocityCommand {
        let r = self.s.world.robot();
        let here = r.position_m.xy();
        let max_yaw = self.c.loco.limits.max_yaw_rate_rad_s;
        let turn = |err: f64| (2.0 * err).clamp(-max_yaw, max_yaw);
        let to_end = end - here;
        let d = to_end.length();
        // Within NEAR_END_M the position is close enough (the walk then ends once the heading is too,
        // see `follow_minding`): a walk beside an object may end where the body's front meets it.
        if d > 0.8 * NEAR_END_M {
            let err = arbornav_core::wrap_angle(to_end.y.atan2(to_end.x) - r.yaw_rad);
            if err.abs() > FINISH_TURN_RAD {
                return VelocityCommand::new(0.0, 0.0, turn(err));
            }
            let v = (0.8 * d).clamp(FINISH_MIN_M_S, FINISH_MAX_M_S);
            return VelocityCommand::new(v, 0.0, turn(err));
        }
        VelocityCommand::new(
            0.0,
            0.0,
            turn(arbornav_core::wrap_angle(yaw_rad - r.yaw_rad)),
        )
    }

    /// Whether one of the objects `seen` comes within the robot's clearance of the way left: from `here`
    /// along `rest` (the path from the segment the robot is on).
    fn closes(&self, seen: &[ObjectId], here: Vec2, rest: &[Vec2]) -> bool {
        let r = self.s.task.robot.clearance_radius_m();
        let way: Vec<Vec2> = std::iter::once(here)
            .chain(rest.iter().skip(1).copied())
            .collect();
        seen.iter()
            .filter_map(|id| self.s.world.object(id))
            .any(|o| {
                let f = o.footprint().inflate(r);
                way.windows(2)
                    .any(|w| f.distance_to_segment(w[0], w[1]) <= 0.0)
            })
    }

    /// The first box of `pressed` (what the body pressed against in the last control step) that stands
    /// [`WALK_SHOVE_M`] or more from where `boxes_at` says it stood, with how far it moved.
    fn shoved(
        &self,
        boxes_at: &[(ObjectId, Vec2)],
        pressed: &[ObjectId],
    ) -> Option<(ObjectId, f64)> {
        pressed.iter().find_map(|id| {
            let (_, at) = boxes_at.iter().find(|(b, _)| b == id)?;
            let moved = self.s.world.object(id)?.position_m.distance(*at);
            (moved >= WALK_SHOVE_M).then(|| (id.clone(), moved))
        })
    }

    fn walk(&mut self, primitive: &Primitive) -> Result<String, Failure> {
        let map = self.map();
        let effect = map
            .check(primitive)
            .map_err(|e| failure(e.reason, e.detail))?;
        let here = self.s.world.robot().position_m.xy();
        let end = effect.robot.position_m.xy();
        let path = self
            .walk_route(here, end)
            .unwrap_or_else(|| vec![here, end]);
        let what = match primitive.target() {
            Some(t) => t.to_string(),
            None => "the target".to_string(),
        };
        // On a top, the body is above the boxes beside it; what it presses there is not in its way.
        let on_ground = self.s.world.robot().standing_on.is_none();
        self.follow_minding(&path, effect.robot.yaw_rad, &what, on_ground)?;
        let p = self.s.world.robot().position_m;
        Ok(format!("walked to ({:.2}, {:.2})", p.x, p.y))
    }

    /// The nearest object whose footprint is within 3 cm of box `id`'s, if any: what holds a movable box
    /// that no longer moves.
    fn touching(&self, id: &ObjectId) -> Option<String> {
        let b = self.s.world.object(id)?.footprint();
        self.s
            .world
            .objects()
            .filter(|o| o.id != *id)
            .map(|o| {
                let s = b.separation(&o.footprint());
                (s.x.max(s.y), o)
            })
            .filter(|(gap, _)| *gap < 0.03)
            .min_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.id.cmp(&b.1.id)))
            .map(|(_, o)| o.id.to_string())
    }

    /// The objects the robot has not seen that are within reach of its body now (what stopped it): met.
    fn meet_unseen_near_robot(&mut self) {
        let here = self.s.world.robot().position_m.xy();
        let reach = self.s.task.robot.length_m / 2.0 + 0.3;
        let met: Vec<ObjectId> = self
            .s
            .world
            .objects()
            .filter(|o| !self.s.perception.knows(&o.id))
            .filter(|o| o.footprint().distance_to_point(here) < reach)
            .map(|o| o.id.clone())
            .collect();
        self.met.extend(met);
    }

    fn run(mut self, primitive: &Primitive) -> ControlOutcome {
        let start_s = self.s.time_s;
        // A robot left outside the feasible area (by a walk that ended just past its edge) walks back in
        // first; every skill would otherwise fail at once, with no way back.
        let result = self.return_inside().and_then(|back| {
            let done = match primitive {
                Primitive::WalkTo { .. } => self.walk(primitive),
                Primitive::PushTo { .. } => self.push(primitive),
                Primitive::ClimbOnto { .. } => self.climb(primitive),
            }?;
            // A skill that ends past the edge brings the robot back, so that it ends inside.
            let after = self.return_inside()?;
            Ok(match (back, after) {
                (None, None) => done,
                (b, a) => [b, Some(done), a]
                    .into_iter()
                    .flatten()
                    .collect::<Vec<_>>()
                    .join("; "),
            })
        });
        self.settle();
        let duration_s = self.s.time_s - start_s;
        match result {
            Ok(detail) => ControlOutcome::succeeded(detail, duration_s),
            Err(f) => ControlOutcome::failed(f.reason, f.detail, duration_s),
        }
        .met(self.met)
    }
}

/// The point `ahead_m` along `path` past the point of the path nearest to `here` (searching from segment
/// `seg` on, which advances), its heading, and the path length left after it.
fn carrot_on(path: &[Vec2], seg: &mut usize, here: Vec2, ahead_m: f64) -> (Vec2, f64, f64) {
    let n = path.len();
    let last = path.last().copied().unwrap_or(here);
    if n < 2 {
        return (last, 0.0, 0.0);
    }
    // Nearest point on the path from the current segment on (a few segments ahead at most).
    let mut best = (f64::INFINITY, *seg, 0.0);
    for k in *seg..(n - 1).min(*seg + 30) {
        let (p, t) = arbornav_core::nearest_on_segment(here, path[k], path[k + 1]);
        let d = p.distance(here);
        if d < best.0 {
            best = (d, k, t);
        }
    }
    *seg = best.1;
    let (mut k, t) = (best.1, best.2);
    let mut at = path[k] + (path[k + 1] - path[k]) * t;
    let mut left = ahead_m;
    loop {
        let next = path[k + 1];
        let d = at.distance(next);
        if d >= left {
            let u = (next - at).normalized().unwrap_or(Vec2::new(1.0, 0.0));
            let carrot = at + u * left;
            let rest: f64 = carrot.distance(next)
                + path[k + 1..]
                    .windows(2)
                    .map(|w| w[0].distance(w[1]))
                    .sum::<f64>();
            return (carrot, u.y.atan2(u.x), rest);
        }
        left -= d;
        at = next;
        k += 1;
        if k + 1 >= n {
            let u = (path[n - 1] - path[n - 2])
                .normalized()
                .unwrap_or(Vec2::new(1.0, 0.0));
            return (last, u.y.atan2(u.x), 0.0);
        }
    }
}

/// The point of the boundary of `polygon` nearest to `p` (`None` for fewer than two vertices).
fn nearest_on_polygon(polygon: &[Vec2], p: Vec2) -> Option<Vec2> {
    let n = polygon.len();
    if n < 2 {
        return None;
    }
    (0..n)
        .map(|k| arbornav_core::nearest_on_segment(p, polygon[k], polygon[(k + 1) % n]).0)
        .min_by(|x, y| x.distance(p).total_cmp(&y.distance(p)))
}

/// The side of a box whose outward normal is closest to `outward`.
fn side_facing(outward: Vec2) -> arbornav_core::Side {
    arbornav_core::Side::ALL
        .iter()
        .copied()
        .max_by(|a, b| outward.dot(a.normal()).total_cmp(&outward.dot(b.normal())))
        .unwrap_or(arbornav_core::Side::West)
}

#[cfg(test)]
mod tests {
    use super::*;
    use arbornav_core::Environment;
    use arbornav_sim::Scenario;

    fn physics(scenario: &Scenario) -> PhysicsEnv {
        let policies = PolicySet::builtin().expect("policies");
        PhysicsEnv::with_controller(scenario, 0, PolicyController::new(policies))
    }

    /// The environment's state and controller as one attempt, to stage a scene or call a step directly.
    fn attempt(env: &mut PhysicsEnv) -> Attempt<'_> {
        let (s, c) = env.parts_mut();
        Attempt {
            s,
            c,
            met: Vec::new(),
        }
    }

    #[test]
    fn carrot_moves_along_the_path() {
        let path = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 2.0),
        ];
        let mut seg = 0;
        let (c, yaw, rest) = carrot_on(&path, &mut seg, Vec2::new(0.5, 0.1), 0.8);
        assert!(
            (c.x - 1.0).abs() < 1e-9 && (c.y - 0.3).abs() < 1e-9,
            "{c:?}"
        );
        assert!((yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        assert!((rest - 1.7).abs() < 1e-9);
        assert_eq!(seg, 0);
        let (c, _, rest) = carrot_on(&path, &mut seg, Vec2::new(1.0, 1.9), 0.8);
        assert_eq!((c, rest), (Vec2::new(1.0, 2.0), 0.0));
        assert_eq!(seg, 1);
    }

    fn scene(objects: &str) -> Scenario {
        let text = format!(
            "name = \"t\"\ninstruction = \"test\"\n[bounds]\nmin = [0.0, 0.0]\nmax = [10.0, 6.0]\n\
             [goal]\nobject = \"platform\"\n[robot]\nstart = {{ x = 1.0, y = 3.0, yaw_deg = 0.0 }}\n\
             [[objects]]\nid = \"platform\"\nkind = \"platform\"\ncolour = \"white\"\n\
             size_m = [1.0, 1.0, 0.4]\nposition_m = [9.3, 5.3]\n{objects}"
        );
        Scenario::from_toml_str(&text, "test").expect("scenario")
    }

    fn object(id: &str, kind: &str, size: [f64; 3], at: [f64; 2]) -> String {
        format!(
            "[[objects]]\nid = \"{id}\"\nkind = \"{kind}\"\ncolour = \"red\"\n\
             size_m = [{}, {}, {}]\nposition_m = [{}, {}]\n",
            size[0], size[1], size[2], at[0], at[1]
        )
    }

    fn place_robot(env: &mut PhysicsEnv, x: f64, y: f64, z: f64, yaw_rad: f64) {
        let mut a = attempt(env);
        a.s.world.set_robot(arbornav_core::RobotState {
            position_m: arbornav_core::Vec3::new(x, y, z),
            yaw_rad,
            standing_on: None,
        });
        // Settle: one physics step at rest, so that the robot stands on what is below it.
        a.physics_steps(VelocityCommand::default(), 5, None);
    }

    /// The robot sees as it walks: a screen outside its view at the start, across the straight way to the
    /// target, comes into view once it has turned and set off, and the walk goes round it. Before, the body
    /// followed the way planned at the start into the screen and got stuck there (a `walk_to` of suite scene
    /// `l4-s2026-004` got stuck 1.1 m short of a point behind an unseen screen, twice in one episode).
    #[test]
    fn a_walk_goes_round_what_it_sees_on_its_way() {
        let text = "name = \"t\"\ninstruction = \"test\"\n[bounds]\nmin = [0.0, 0.0]\nmax = [8.0, 7.0]\n\
             [goal]\nobject = \"platform\"\n[robot]\nstart = { x = 1.0, y = 1.0, yaw_deg = 0.0 }\n\
             fov_deg = 60.0\n[[objects]]\nid = \"platform\"\nkind = \"platform\"\ncolour = \"white\"\n\
             size_m = [1.0, 1.0, 0.4]\nposition_m = [7.3, 6.3]\n[[objects]]\nid = \"screen\"\n\
             kind = \"wall\"\ncolour = \"grey\"\nsize_m = [2.0, 0.2, 1.0]\nposition_m = [2.5, 3.5]\n";
        let mut env = physics(&Scenario::from_toml_str(text, "test").expect("scenario"));
        let screen = ObjectId::new("screen");
        assert!(!env.observe().objects.iter().any(|o| o.id == screen));
        let out = env.execute(&Primitive::walk_to(arbornav_core::Target::point(3.0, 5.0)));
        assert!(out.is_success(), "{out:?}");
        let p = env.world().robot().position_m.xy();
        assert!(p.distance(Vec2::new(3.0, 5.0)) < 0.3, "{p:?}");
        let seen = env.observe();
        assert!(seen.new_objects.contains(&screen), "{seen:?}");
    }

    /// A walk that ended 2 cm past the edge of the area (nothing physical marks it) left every later
    /// primitive failing at once with `outside_area`. The robot now walks back in first.
    #[test]
    fn a_robot_outside_the_area_walks_back_in_before_its_next_skill() {
        let mut env = physics(&scene(""));
        place_robot(&mut env, 10.02, 3.0, 0.0, std::f64::consts::PI);
        assert!(!point_in_polygon(
            env.world().robot().position_m.xy(),
            &env.task().area
        ));
        env.observe();
        let out = env.execute(&Primitive::walk_to(arbornav_core::Target::point(8.0, 3.0)));
        assert!(out.is_success(), "{out:?}");
        assert!(
            out.detail.contains("walked back into the feasible area"),
            "{out:?}"
        );
        assert!(point_in_polygon(
            env.world().robot().position_m.xy(),
            &env.task().area
        ));
        let p = env.world().robot().position_m;
        assert!(p.x < 8.3, "{p:?}");
    }

    /// A box that has moved is movable: wedged after it moved, it is `blocked` by what holds it, never
    /// re-marked `immovable` (which threw away the only stair).
    #[test]
    fn a_box_that_has_moved_is_blocked_not_immovable() {
        // A slot 1 cm narrower than the box, behind the robot (not seen: the rules do not refuse the push).
        let walls = format!(
            "{}{}",
            object("slot_north", "wall", [2.0, 0.7, 1.0], [3.0, 3.645]),
            object("slot_south", "wall", [2.0, 0.7, 1.0], [3.0, 2.355]),
        );
        let boxed = object("pushed", "box", [0.6, 0.6, 0.2], [6.5, 3.0]);
        let mut env = physics(&scene(&format!("{walls}{boxed}")));
        place_robot(&mut env, 5.3, 3.0, 0.0, 0.0);
        env.observe();
        let id = ObjectId::from("pushed");
        let first = env.execute(&Primitive::push_to(
            "pushed",
            arbornav_core::Target::point(7.5, 3.0),
        ));
        assert!(first.is_success(), "{first:?}");
        // Wedged in the slot (as after a long push into a corner): side contacts hold it, nothing is
        // ahead of its leading face.
        assert!(
            env.parts_mut()
                .0
                .world
                .move_object(&id, Vec2::new(3.0, 3.0))
        );
        let out = env.execute(&Primitive::push_to(
            "pushed",
            arbornav_core::Target::point(2.4, 3.0),
        ));
        assert_eq!(out.failure, Some(FailureReason::Blocked), "{out:?}");
        assert!(out.detail.contains("it has moved"), "{out:?}");
        let seen = env.observe();
        let m = seen.objects.iter().find(|o| o.id == id).expect("seen");
        assert_eq!(m.movable, Movability::Movable);
    }

    /// Turning on a box to face the next top can half-lift the body onto the edge of a higher box beside
    /// it; the climb's start level was read after the turn, so sliding back to the box it stood on was
    /// reported as "fell from 0.40 m to 0.20 m".
    #[test]
    fn a_turn_before_a_climb_does_not_raise_the_level_it_starts_from() {
        let tops = format!(
            "{}{}{}",
            object("low", "box", [1.2, 1.2, 0.2], [4.0, 3.0]),
            object("high", "box", [1.0, 0.6, 0.4], [4.0, 3.9]),
            object("step", "box", [0.6, 0.6, 0.35], [4.9, 3.0]),
        );
        for (x, yaw) in [(4.1, 1.9), (3.9, 2.6)] {
            let mut env = physics(&scene(&tops));
            // See the tops, then stand on the low box near the high one, facing away from the step.
            place_robot(&mut env, x, 3.0, 0.21, 0.0);
            env.observe();
            place_robot(&mut env, x, 3.4, 0.21, yaw);
            assert_eq!(
                env.world().robot().standing_on.as_ref().map(|o| o.as_str()),
                Some("low")
            );
            let out = env.execute(&Primitive::climb_onto("step"));
            assert_ne!(out.failure, Some(FailureReason::Fell), "{x} {yaw}: {out:?}");
        }
    }

    /// A 0.6 × 1.4 m box pushed along its length stopped 0.2-0.5 m short (the push policy was trained on
    /// near-square boxes of 0.5-0.75 m); it now reaches its target, along and across its length.
    #[test]
    fn long_boxes_are_pushed_to_their_target() {
        for (size, to) in [([1.4, 0.6], [4.6, 3.0]), ([0.6, 1.4], [3.0, 4.4])] {
            let boxed = object("long", "box", [size[0], size[1], 0.25], [3.2, 3.0]);
            let mut env = physics(&scene(&boxed));
            env.observe();
            let out = env.execute(&Primitive::push_to(
                "long",
                arbornav_core::Target::point(to[0], to[1]),
            ));
            let at = env
                .world()
                .object(&ObjectId::from("long"))
                .expect("box")
                .position_m;
            assert!(out.is_success(), "{size:?}: {out:?}");
            assert!(
                at.distance(Vec2::new(to[0], to[1])) <= 0.1,
                "{size:?}: {at:?}"
            );
        }
    }

    /// A box is jammed by what its leading face runs into, not by what touches it from the side.
    #[test]
    fn a_box_is_jammed_only_by_what_is_ahead_of_it() {
        let boxed = |id: &str, x: f64, y: f64| {
            format!(
                "[[objects]]\nid = \"{id}\"\nkind = \"box\"\ncolour = \"red\"\nsize_m = [0.6, 0.6, 0.2]\nposition_m = [{x}, {y}]\n"
            )
        };
        let text = format!(
            "name = \"jam\"\ninstruction = \"test\"\n[bounds]\nmin = [0.0, 0.0]\nmax = [10.0, 6.0]\n\
             [goal]\nobject = \"platform\"\n[robot]\nstart = {{ x = 1.0, y = 1.0, yaw_deg = 0.0 }}\n\
             [[objects]]\nid = \"platform\"\nkind = \"platform\"\ncolour = \"white\"\n\
             size_m = [1.0, 1.0, 0.4]\nposition_m = [9.0, 5.0]\n{}{}{}",
            boxed("pushed", 4.0, 3.0),
            boxed("east", 4.61, 3.1),
            boxed("north", 3.8, 3.61),
        );
        let scenario = Scenario::from_toml_str(&text, "test").expect("scenario");
        let mut env = physics(&scenario);
        let id = ObjectId::from("pushed");
        assert!(
            attempt(&mut env)
                .jammed_against(&id, Vec2::new(1.0, 0.0))
                .is_some()
        );
        assert!(
            attempt(&mut env)
                .jammed_against(&id, Vec2::new(0.0, 1.0))
                .is_some()
        );
        assert!(
            attempt(&mut env)
                .jammed_against(&id, Vec2::new(-1.0, 0.0))
                .is_none()
        );
        assert!(
            attempt(&mut env)
                .jammed_against(&id, Vec2::new(0.0, -1.0))
                .is_none()
        );
    }
}
