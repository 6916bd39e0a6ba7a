//! The motion of a physics executor in the event stream: `GroundTruth::take_motion` frames become, through
//! `arbornav_trace::witness` around the planner, one `Motion` event per executed primitive, just before its `Executed`
//! event, stamped with the primitive's start; frames outside the primitive's span or out of order are
//! dropped with a warning. The planner itself never sees them.

#![allow(clippy::unwrap_used)]

mod common;

use arbornav_core::{Environment, Observation, Primitive, SkillOutcome, TaskSpec};
use arbornav_planner::{EpisodeEvent, LogLevel, Method, OfflineModel, Planner, VecSink};
use arbornav_trace::WorldSnapshot;
use arbornav_trace::{GroundTruth, witness};
use std::sync::Arc;

/// The small perfect-controller world, with frames sampled at `hz` over each primitive's duration, as a
/// physics executor would return them; `bad` adds frames that must be dropped.
struct MotionEnv {
    inner: common::ModelEnv,
    clock_s: f64,
    /// Frames per second; `None`: none at all (a perfect controller).
    hz: Option<f64>,
    bad: bool,
    frames: Vec<WorldSnapshot>,
}

impl MotionEnv {
    fn new(inner: common::ModelEnv, hz: Option<f64>, bad: bool) -> Self {
        Self {
            inner,
            clock_s: 0.0,
            hz,
            bad,
            frames: Vec::new(),
        }
    }

    fn frame(&self, time_s: f64) -> WorldSnapshot {
        let p = self.inner.truth.robot.position_m;
        WorldSnapshot {
            time_s,
            robot_center_m: arbornav_core::Vec3::new(p.x, p.y, p.z + 0.2),
            robot_yaw_rad: self.inner.truth.robot.yaw_rad,
            bodies: Vec::new(),
        }
    }
}

impl Environment for MotionEnv {
    fn task(&self) -> &TaskSpec {
        self.inner.task()
    }
    fn observe(&mut self) -> Observation {
        self.inner.observe()
    }
    fn execute(&mut self, primitive: &Primitive) -> SkillOutcome {
        let start = self.clock_s;
        let outcome = self.inner.execute(primitive);
        self.clock_s += outcome.duration_s;
        let Some(hz) = self.hz else {
            return outcome;
        };
        let n = (outcome.duration_s * hz).floor() as usize;
        self.frames = (0..=n).map(|k| self.frame(start + k as f64 / hz)).collect();
        if self.bad {
            let mut late = self.frame(self.clock_s + 1.0);
            late.time_s = self.clock_s + 1.0;
            self.frames.insert(1, self.frame(f64::NAN));
            self.frames.insert(2, self.frame(start - 1.0));
            self.frames.push(self.frame(start)); // goes back
            self.frames.push(late);
        }
        outcome
    }
    fn goal_reached(&self) -> bool {
        self.inner.goal_reached()
    }
}

impl GroundTruth for MotionEnv {
    fn snapshot(&self) -> Option<WorldSnapshot> {
        None
    }
    fn take_motion(&mut self) -> Vec<WorldSnapshot> {
        std::mem::take(&mut self.frames)
    }
}

async fn episode(sim: &mut MotionEnv) -> VecSink {
    let planner = Planner::builder()
        .method(Method::Tree)
        .model(Arc::new(OfflineModel::new()))
        .seed(1)
        .build()
        .unwrap();
    let mut events = VecSink::default();
    let (mut env, mut sink) = witness(sim, &mut events);
    let summary = planner.run_episode(&mut env, &mut sink).await.unwrap();
    assert!(summary.success, "{}", summary.end_reason);
    events
}

#[tokio::test]
async fn every_primitive_with_frames_gets_a_motion_event_before_its_executed_event() {
    let mut env = MotionEnv::new(common::s1(), Some(50.0), false);
    let sink = episode(&mut env).await;
    let events = &sink.0;
    let mut checked = 0;
    for (i, e) in events.iter().enumerate() {
        let EpisodeEvent::Executed { step, outcome, .. } = &e.event else {
            continue;
        };
        let before = &events[i - 1];
        let EpisodeEvent::Motion {
            step: motion_step,
            frames,
        } = &before.event
        else {
            // A primitive of zero duration still has its one frame at its start.
            panic!("step {step}: no motion event before it: {:?}", before.event);
        };
        assert_eq!(motion_step, step);
        let start = before.time_s;
        let end = e.time_s;
        assert!((end - start - outcome.duration_s.max(0.0)).abs() < 1e-9);
        assert!(!frames.is_empty());
        assert_eq!(frames[0].time_s, start);
        assert!(frames.windows(2).all(|w| w[0].time_s < w[1].time_s));
        assert!(frames.iter().all(|f| f.time_s >= start && f.time_s <= end));
        // 50 Hz over the whole primitive
        assert_eq!(
            frames.len(),
            (outcome.duration_s * 50.0).floor() as usize + 1
        );
        checked += 1;
    }
    assert!(checked >= 3, "only {checked} executed primitives");
    // Simulated time never runs backwards in the stream.
    assert!(events.windows(2).all(|w| w[0].time_s <= w[1].time_s));
    // No warnings: every frame was within its span.
    assert!(!events.iter().any(|e| matches!(
        &e.event,
        EpisodeEvent::Log { level: LogLevel::Warning, message } if message.contains("motion")
    )));
}

#[tokio::test]
async fn frames_out_of_span_or_order_are_dropped_with_a_warning() {
    let mut env = MotionEnv::new(common::s1(), Some(50.0), true);
    let sink = episode(&mut env).await;
    let mut motions = 0;
    for (i, e) in sink.0.iter().enumerate() {
        if let EpisodeEvent::Motion { frames, .. } = &e.event {
            motions += 1;
            assert!(frames.iter().all(|f| f.time_s.is_finite()));
            assert!(frames.windows(2).all(|w| w[0].time_s < w[1].time_s));
            let EpisodeEvent::Executed { outcome, .. } = &sink.0[i + 1].event else {
                // the warning comes between the motion and the executed primitive
                let EpisodeEvent::Log { level, message } = &sink.0[i + 1].event else {
                    panic!("{:?}", sink.0[i + 1].event);
                };
                assert_eq!(*level, LogLevel::Warning);
                assert!(message.contains("4 of"), "{message}");
                assert!(message.contains("dropped"), "{message}");
                let end = sink.0[i + 1].time_s;
                assert!(
                    frames
                        .iter()
                        .all(|f| f.time_s >= e.time_s && f.time_s <= end)
                );
                continue;
            };
            panic!("no warning before executed ({outcome:?})");
        }
    }
    assert!(motions >= 3);
}

#[tokio::test]
async fn an_environment_without_motion_emits_no_motion_event() {
    let mut env = MotionEnv::new(common::s1(), None, false);
    let sink = episode(&mut env).await;
    assert!(
        !sink
            .0
            .iter()
            .any(|e| matches!(e.event, EpisodeEvent::Motion { .. }))
    );
}
