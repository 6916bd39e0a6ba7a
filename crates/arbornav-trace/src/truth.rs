//! Ground truth: what a simulator can show of its world for a recording, and the [`witness`] that adds it
//! to the planner's events without the planner ever seeing it.

use crate::{EpisodeEvent, EventSink, LogLevel, TimedEvent};
use arbornav_core::{
    Environment, ObjectId, ObjectKind, Observation, Primitive, SkillOutcome, TaskSpec, Vec3,
};
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex, PoisonError};

/// A body of the world in ground truth, for visualisation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodySnapshot {
    pub id: ObjectId,
    pub kind: ObjectKind,
    pub colour: String,
    /// Extents along x, y, z, metres.
    pub size_m: Vec3,
    /// Centre of the body (not of its footprint), metres.
    pub center_m: Vec3,
    /// Rotation about z, radians.
    pub yaw_rad: f64,
}

/// The whole world in ground truth at one instant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldSnapshot {
    pub time_s: f64,
    /// Robot body centre, metres.
    pub robot_center_m: Vec3,
    pub robot_yaw_rad: f64,
    /// Every body, sorted by id.
    pub bodies: Vec<BodySnapshot>,
}

/// The ground truth of a simulated world, for visualisation and recording only, never for planning: the
/// planner drives an [`Environment`] and never calls these; a [`witness`] does.
pub trait GroundTruth {
    /// The whole world now. `None` if unavailable.
    fn snapshot(&self) -> Option<WorldSnapshot>;

    /// The motion of the last executed primitive as ground-truth frames, oldest first, each taken once:
    /// a physics executor returns the frames it sampled while a skill ran (at 30 Hz or more), so that a
    /// recording plays the motion back; an executor that sets states directly returns none.
    fn take_motion(&mut self) -> Vec<WorldSnapshot> {
        Vec::new()
    }
}

/// An environment that can also show its ground truth: what a simulator is. Implemented for every type
/// that is both, so that `Box<dyn Simulation + Send>` holds either executor.
pub trait Simulation: Environment + GroundTruth {}

impl<T: Environment + GroundTruth + ?Sized> Simulation for T {}

/// What the witnessed environment saw last, waiting for the planner's event that reports it.
#[derive(Default)]
struct Seen {
    /// Ground truth right after the last observation, for its `Observed` event.
    observed: Option<Option<WorldSnapshot>>,
    /// Ground truth right after the last executed primitive, and its motion, for its `Executed` event.
    executed: Option<(Option<WorldSnapshot>, Vec<WorldSnapshot>)>,
}

/// Adds a simulation's ground truth to the events of an episode, so that the planner emits its decisions
/// only: returns an environment to hand the planner in place of `sim`, and a sink to hand it in place of
/// `sink`. The environment takes the ground truth after each observation and
/// each primitive; the sink fills it into the `Observed` and `Executed` events that report them, and sends
/// a primitive's motion frames as a `Motion` event just before its `Executed` one, stamped with the time
/// of the event before (the primitive's start). Frames that are not finite, not strictly increasing, or
/// outside the primitive's span are dropped with a warning.
///
/// ```
/// use arbornav_core::*;
/// use arbornav_trace::{EpisodeEvent, EventSink, GroundTruth, TimedEvent, VecSink, WorldSnapshot, witness};
///
/// /// A world in which nothing moves, with a clock.
/// struct Sim { task: TaskSpec, time_s: f64 }
/// impl Environment for Sim {
///     fn task(&self) -> &TaskSpec { &self.task }
///     fn observe(&mut self) -> Observation {
///         let robot = RobotState { position_m: Vec3::new(1.0, 1.0, 0.0), yaw_rad: 0.0, standing_on: None };
///         Observation {
///             step: 0, time_s: self.time_s, robot, objects: vec![], new_objects: vec![],
///             revised_objects: vec![], seen_on_the_way: vec![],
///         }
///     }
///     fn execute(&mut self, _: &Primitive) -> SkillOutcome {
///         self.time_s += 2.0;
///         SkillOutcome::succeeded("walked", 2.0)
///     }
///     fn goal_reached(&self) -> bool { false }
/// }
/// impl GroundTruth for Sim {
///     fn snapshot(&self) -> Option<WorldSnapshot> {
///         let robot_center_m = Vec3::new(1.0, 1.0, 0.2);
///         Some(WorldSnapshot { time_s: self.time_s, robot_center_m, robot_yaw_rad: 0.0, bodies: vec![] })
///     }
/// }
///
/// let area = vec![Vec2::new(0.0, 0.0), Vec2::new(4.0, 0.0), Vec2::new(4.0, 4.0), Vec2::new(0.0, 4.0)];
/// let task = TaskSpec {
///     name: "empty".into(), instruction: "stand still".into(), goal_object: "platform".into(),
///     bounds: Rect { min: Vec2::new(0.0, 0.0), max: Vec2::new(4.0, 4.0) }, area,
///     robot: RobotSpec::default(), max_primitives: 10,
/// };
/// let mut sim = Sim { task, time_s: 0.0 };
/// let mut events = VecSink::default();
/// let (mut env, mut sink) = witness(&mut sim, &mut events);
/// // What a planner does: observe, and report the observation without ground truth.
/// let observation = env.observe();
/// sink.on_event(&TimedEvent { time_s: 0.0, event: EpisodeEvent::Observed { observation, world: None } });
/// // The witness filled it in.
/// let EpisodeEvent::Observed { world, .. } = &events.0[0].event else { unreachable!() };
/// assert_eq!(world.as_ref().map(|w| w.robot_center_m.z), Some(0.2));
/// ```
pub fn witness<'a, E, S>(
    sim: &'a mut E,
    sink: &'a mut S,
) -> (WitnessedEnv<'a, E>, WitnessSink<'a, S>)
where
    E: Simulation + ?Sized,
    S: EventSink + ?Sized,
{
    let seen = Arc::new(Mutex::new(Seen::default()));
    (
        WitnessedEnv {
            sim,
            seen: Arc::clone(&seen),
        },
        WitnessSink {
            sink,
            seen,
            last_time_s: 0.0,
        },
    )
}

fn lock(seen: &Mutex<Seen>) -> std::sync::MutexGuard<'_, Seen> {
    // `Seen` holds plain data: a panic elsewhere cannot leave it half-written.
    seen.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The simulation as the planner drives it: an [`Environment`] that keeps the ground truth of what it did
/// for its [`WitnessSink`].
pub struct WitnessedEnv<'a, E: ?Sized> {
    sim: &'a mut E,
    seen: Arc<Mutex<Seen>>,
}

impl<E: Simulation + ?Sized> Environment for WitnessedEnv<'_, E> {
    fn task(&self) -> &TaskSpec {
        self.sim.task()
    }

    fn observe(&mut self) -> Observation {
        let observation = self.sim.observe();
        lock(&self.seen).observed = Some(self.sim.snapshot());
        observation
    }

    fn execute(&mut self, primitive: &Primitive) -> SkillOutcome {
        let outcome = self.sim.execute(primitive);
        let motion = self.sim.take_motion();
        lock(&self.seen).executed = Some((self.sim.snapshot(), motion));
        outcome
    }

    fn goal_reached(&self) -> bool {
        self.sim.goal_reached()
    }

    fn fault(&self) -> Option<String> {
        self.sim.fault()
    }
}

/// The sink the planner sends its events to: fills in the ground truth its [`WitnessedEnv`] kept, adds
/// the motion, and hands every event on.
pub struct WitnessSink<'a, S: ?Sized> {
    sink: &'a mut S,
    seen: Arc<Mutex<Seen>>,
    /// The time of the last event handed on: a primitive's start when its `Executed` event comes.
    last_time_s: f64,
}

impl<S: EventSink + ?Sized> EventSink for WitnessSink<'_, S> {
    fn on_event(&mut self, event: &TimedEvent) {
        match &event.event {
            EpisodeEvent::Observed {
                observation,
                world: None,
            } => {
                let world = lock(&self.seen).observed.take().flatten();
                self.forward(TimedEvent {
                    time_s: event.time_s,
                    event: EpisodeEvent::Observed {
                        observation: observation.clone(),
                        world,
                    },
                });
            }
            EpisodeEvent::Executed {
                step,
                node,
                primitive,
                outcome,
                world: None,
            } => {
                let (world, motion) = lock(&self.seen).executed.take().unwrap_or_default();
                self.motion(*step, motion, event.time_s);
                self.forward(TimedEvent {
                    time_s: event.time_s,
                    event: EpisodeEvent::Executed {
                        step: *step,
                        node: *node,
                        primitive: primitive.clone(),
                        outcome: outcome.clone(),
                        world,
                    },
                });
            }
            _ => self.forward(event.clone()),
        }
    }
}

impl<S: EventSink + ?Sized> WitnessSink<'_, S> {
    fn forward(&mut self, event: TimedEvent) {
        self.last_time_s = event.time_s;
        self.sink.on_event(&event);
    }

    /// The `Motion` event of primitive `step`, which ended at `end_s`, and a warning for frames dropped.
    fn motion(&mut self, step: u32, motion: Vec<WorldSnapshot>, end_s: f64) {
        if motion.is_empty() {
            return;
        }
        let started_s = self.last_time_s;
        let sampled = motion.len();
        let frames = frames_within(motion, started_s, end_s);
        let kept = frames.len();
        if kept > 0 {
            // Stamped with the start, without moving `last_time_s`: it is the start already.
            self.sink.on_event(&TimedEvent {
                time_s: started_s,
                event: EpisodeEvent::Motion { step, frames },
            });
        }
        if kept < sampled {
            self.forward(TimedEvent {
                time_s: end_s,
                event: EpisodeEvent::Log {
                    level: LogLevel::Warning,
                    message: format!(
                        "step {step}: {} of {sampled} motion frame(s) dropped (time not finite, not \
                         increasing, or outside {started_s:.3}-{end_s:.3} s)",
                        sampled - kept,
                    ),
                },
            });
        }
    }
}

/// Frames whose simulated time lies within `[start_s, end_s]` (a microsecond of rounding allowed, then
/// clamped), strictly increasing, in their order; the others are dropped.
fn frames_within(frames: Vec<WorldSnapshot>, start_s: f64, end_s: f64) -> Vec<WorldSnapshot> {
    const SLACK_S: f64 = 1e-6;
    let mut kept: Vec<WorldSnapshot> = Vec::with_capacity(frames.len());
    for mut f in frames {
        if !f.time_s.is_finite() || f.time_s < start_s - SLACK_S || f.time_s > end_s + SLACK_S {
            continue;
        }
        f.time_s = f.time_s.clamp(start_s, end_s);
        if kept.last().is_some_and(|last| f.time_s <= last.time_s) {
            continue;
        }
        kept.push(f);
    }
    kept
}
