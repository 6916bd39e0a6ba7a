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
                state.time_s += infeasible.duration_s;
                let met = if infeasible.blockers.is_empty() {
                    unseen_on_the_way(state, primitive)
                } else {
                    infeasible.blockers
                };
                ControlOutcome::failed(infeasible.reason, infeasible.detail, infeasible.duration_s)
                    .met(met)
            }
            Ok(effect) => {
                if let Some((id, to)) = &effect.moved {
                    let from = state.world.object(id).map(|o| o.position_m);
                    state.world.move_object(id, *to);
                    if let Some(from) = from {
                        state.perception.note_pushed(id, *to - from, &state.world);
                    }
                    state.perception.learn_movability(id, Movability::Movable);
                }
                state.world.set_robot(effect.robot.clone());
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
