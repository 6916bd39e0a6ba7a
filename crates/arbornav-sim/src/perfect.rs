//! The perfect controller of the paper's section 4.1.
//!
//! A primitive's feasibility is decided on ground truth by the one implementation of the skill rules,
//! [`arbornav_rules::SceneModel`] (the FEASIBILITY rules), and a feasible primitive's outcome is set directly
//! in the world (robot pose, moved box): "we assume a perfect low-level motion controller and directly set
//! the robot and environment state". The planner sees only the task and the observations.

use crate::env::{ControlOutcome, Controller, SimEnv, SimState};
use crate::scenario::Scenario;
use crate::world::{TruthObject, World};
use arbornav_core::{FailureReason, Movability, ObjectId, Primitive, TaskSpec};
use arbornav_rules::{Infeasible, SceneModel};

/// The perfect controller: feasibility from [`SceneModel`] on ground truth, the effect set directly.
///
/// A failed primitive changes nothing but the clock (a failed push on an immovable box teaches the robot
/// that it is immovable); a successful one sets the robot and the moved box directly.
#[derive(Clone, Copy, Debug, Default)]
pub struct PerfectController;

/// The perfect-controller environment of the paper's section 4.1.
pub type PerfectEnv = SimEnv<PerfectController>;

impl SimEnv<PerfectController> {
    /// A fresh episode of `scenario` with the perfect controller; `seed` picks the perception noise (same
    /// seed, same observations).
    pub fn new(scenario: &Scenario, seed: u64) -> Self {
        Self::with_controller(scenario, seed, PerfectController)
    }
}

impl Controller for PerfectController {
    fn run(&mut self, state: &mut SimState, primitive: &Primitive) -> ControlOutcome {
        let model = state.ground_truth_model();
        match model.check(primitive) {
            Err(infeasible) => {
                let infeasible = as_the_robot_meets_it(state, &model, primitive, infeasible);
                if infeasible.reason == FailureReason::Immovable
                    && let Primitive::PushTo { object, .. } = primitive
                {
                    state
                        .perception
                        .learn_movability(object, Movability::Immovable);
                }
                let met = if infeasible.blockers.is_empty() {
                    unseen_on_the_way(state, primitive)
                } else {
                    infeasible.blockers.clone()
                };
                let mut duration_s = infeasible.duration_s;
                let mut detail = infeasible.detail;
                if let Some((robot, walked_m, walked)) = walk_until_met(state, &model, primitive) {
                    let speed = state.task.robot.walk_speed_m_s.max(1e-3);
                    duration_s += walked_m / speed;
                    detail = format!(
                        "walked {walked_m:.2} m to ({:.2}, {:.2}) and stopped: {detail}",
                        robot.position_m.x, robot.position_m.y
                    );
                    let z = robot.position_m.z;
                    state.world.set_robot(robot);
                    state.perception.glimpse_along(&state.world, &walked, z);
                }
                state.time_s += duration_s;
                ControlOutcome::failed(infeasible.reason, detail, duration_s).met(met)
            }
            Ok(effect) => {
                if let Some((id, to)) = &effect.moved {
                    state.world.move_object(id, *to);
                    state.perception.note_pushed(id, &state.world);
                    state.perception.learn_movability(id, Movability::Movable);
                }
                let on_ground = state.world.robot().standing_on.is_none();
                state.world.set_robot(effect.robot.clone());
                if on_ground && effect.robot.standing_on.is_none() {
                    // What the robot saw on its way (a climb's path is a step, not a way).
                    state.perception.glimpse_along(
                        &state.world,
                        &effect.robot_path,
                        effect.robot.position_m.z,
                    );
                }
                state.time_s += effect.duration_s;
                ControlOutcome::succeeded(effect.detail, effect.duration_s)
            }
        }
    }
}

/// How a primitive the ground truth refuses fails for a robot that knows only what it has seen. When
/// the objects it knows already refuse it, the robot refuses at once, for those reasons (it meets
/// nothing new). Otherwise it tries the way it believes free: a push on the route it would choose,
/// failing as that route fails (an immovable box is found immovable however full the way behind it;
/// a blocked L-route names what blocks it, not what blocks the straight one).
fn as_the_robot_meets_it(
    state: &SimState,
    truth: &SceneModel,
    primitive: &Primitive,
    infeasible: Infeasible,
) -> Infeasible {
    match known_part(state, truth, &[]).check(primitive) {
        Err(refused) => refused,
        Ok(effect) => match primitive {
            Primitive::PushTo { object, target } => truth
                .check_push_along(object, target, &effect.box_path)
                .err()
                .unwrap_or(infeasible),
            _ => infeasible,
        },
    }
}

/// Spacing of the points at which [`walk_until_met`] checks the way, metres.
const WALK_PROBE_M: f64 = 0.05;

/// A ground walk the robot believed free that the ground truth refuses because of objects it has not seen
/// (its end point or every way there closed by them): the robot walks the path it planned on what it knows
/// until it would come within its clearance of one of them, and stops at the last point short of that, as
/// a body in physics does; the robot there and the metres walked. `None` when what the robot knows
/// already refuses the walk, on a top, or when the walk meets them before it has gone [`WALK_PROBE_M`].
/// Without this a look walk that ended in an unseen box was lost whole: the robot stayed where it was.
/// Also the way walked, from the start to the point it stopped at.
fn walk_until_met(
    state: &SimState,
    truth: &SceneModel,
    primitive: &Primitive,
) -> Option<(arbornav_core::RobotState, f64, Vec<arbornav_core::Vec2>)> {
    if !matches!(primitive, Primitive::WalkTo { .. }) || truth.robot.standing_on.is_some() {
        return None;
    }
    let believed = known_part(state, truth, &[]).check(primitive).ok()?;
    let r = truth.robot_spec.clearance_radius_m();
    let unseen: Vec<arbornav_core::Rect> = truth
        .objects
        .iter()
        .filter(|o| !state.perception.knows(&o.id))
        .map(|o| o.footprint.inflate(r))
        .collect();
    let free = |p: arbornav_core::Vec2| !unseen.iter().any(|f| f.distance_to_point(p) <= 0.0);
    // The last free probe before the first one that is not, and how far along the path it lies.
    let mut last: Option<(arbornav_core::Vec2, arbornav_core::Vec2, f64, usize)> = None;
    let mut along = 0.0;
    'path: for (i, w) in believed.robot_path.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let len = a.distance(b);
        let steps = (len / WALK_PROBE_M).ceil().max(1.0) as usize;
        for k in 0..=steps {
            let t = k as f64 / steps as f64;
            let p = a + (b - a) * t;
            if !free(p) {
                break 'path;
            }
            last = Some((p, b - a, along + len * t, i));
        }
        along += len;
    }
    let (at, dir, walked_m, i) = last?;
    if walked_m < WALK_PROBE_M {
        return None;
    }
    let mut robot = truth.robot.clone();
    robot.position_m = arbornav_core::Vec3::new(at.x, at.y, truth.robot.position_m.z);
    if let Some(u) = dir.normalized() {
        robot.yaw_rad = u.y.atan2(u.x);
    }
    let mut walked = believed.robot_path[..=i].to_vec();
    walked.push(at);
    Some((robot, walked_m, walked))
}

/// The ground truth with only the objects the robot knows (and `also`): the world as the robot's
/// controller can plan in it.
fn known_part(state: &SimState, truth: &SceneModel, also: &[ObjectId]) -> SceneModel {
    let mut known = truth.clone();
    known
        .objects
        .retain(|o| state.perception.knows(&o.id) || also.contains(&o.id));
    known
}

/// A primitive that failed with no object to blame (no path for the walk, no way to the side a push
/// starts from) but would run if the objects the robot has not seen were not there: the unseen objects
/// the robot meets trying, as a robot that walks the way it believes free and meets what closes it
/// (within its half width and 0.1 m of its path), then tries the next way, until none is left. Empty
/// when the failure does not depend on unseen objects.
fn unseen_on_the_way(state: &SimState, primitive: &Primitive) -> Vec<ObjectId> {
    let truth = state.ground_truth_model();
    let clearance = state.task.robot.width_m / 2.0 + 0.1;
    let mut met: Vec<ObjectId> = Vec::new();
    while let Ok(effect) = known_part(state, &truth, &met).check(primitive) {
        let near_path = |o: &TruthObject| {
            let footprint = o.footprint();
            effect
                .robot_path
                .windows(2)
                .any(|w| footprint.distance_to_segment(w[0], w[1]) <= clearance)
        };
        let more: Vec<ObjectId> = state
            .world
            .objects()
            .filter(|o| !state.perception.knows(&o.id) && !met.contains(&o.id))
            .filter(|o| near_path(o))
            .map(|o| o.id.clone())
            .collect();
        if more.is_empty() {
            break;
        }
        met.extend(more);
    }
    met.sort();
    met
}

/// The skill rules' model of a world: every object as the rules see it.
pub(crate) fn ground_truth_model(task: &TaskSpec, world: &World) -> SceneModel {
    world.scene_model(task, world.objects().map(TruthObject::model).collect())
}
