//! An environment that can no longer go on (`Environment::fault`, e.g. an embedder's `execute` raised):
//! the planner ends the episode as a failure with the fault's message, right after the call that failed,
//! and still finishes its event stream.

#![allow(clippy::unwrap_used)]

mod common;

use arbornav_core::{Environment, FailureReason, Observation, Primitive, SkillOutcome, TaskSpec};
use arbornav_planner::{EndReason, EpisodeEvent, Method, OfflineModel, Planner, VecSink};
use std::sync::Arc;

/// The small perfect-controller world whose controller breaks at its `fail_at`-th execute call (or whose
/// perception breaks at its `fail_at`-th observe call).
struct Breaking {
    inner: common::ModelEnv,
    in_observe: bool,
    fail_at: u32,
    calls: u32,
    fault: Option<String>,
}

impl Environment for Breaking {
    fn task(&self) -> &TaskSpec {
        self.inner.task()
    }
    fn observe(&mut self) -> Observation {
        if self.in_observe {
            self.calls += 1;
            if self.calls >= self.fail_at {
                self.fault = Some("camera unplugged".into());
            }
        }
        self.inner.observe()
    }
    fn execute(&mut self, primitive: &Primitive) -> SkillOutcome {
        if !self.in_observe {
            self.calls += 1;
            if self.calls >= self.fail_at {
                self.fault = Some("motor 3 overheated".into());
                return SkillOutcome::failed(FailureReason::Stuck, "motor 3 overheated", 0.0);
            }
        }
        self.inner.execute(primitive)
    }
    fn goal_reached(&self) -> bool {
        self.inner.goal_reached()
    }
    fn fault(&self) -> Option<String> {
        self.fault.clone()
    }
}

async fn run(in_observe: bool, fail_at: u32) -> (arbornav_planner::EpisodeSummary, VecSink) {
    let planner = Planner::builder()
        .method(Method::Tree)
        .model(Arc::new(OfflineModel::new()))
        .seed(1)
        .build()
        .unwrap();
    let mut env = Breaking {
        inner: common::s1(),
        in_observe,
        fail_at,
        calls: 0,
        fault: None,
    };
    let mut sink = VecSink::default();
    let summary = planner.run_episode(&mut env, &mut sink).await.unwrap();
    (summary, sink)
}

fn executed(sink: &VecSink) -> usize {
    sink.0
        .iter()
        .filter(|e| matches!(e.event, EpisodeEvent::Executed { .. }))
        .count()
}

#[tokio::test]
async fn a_fault_in_execute_ends_the_episode_after_that_primitive() {
    let (summary, sink) = run(false, 2).await;
    assert!(!summary.success);
    assert_eq!(
        summary.end_reason,
        EndReason::EnvironmentFailed("motor 3 overheated".into())
    );
    assert_eq!(summary.plan_length, 2);
    assert_eq!(executed(&sink), 2);
    assert!(matches!(
        sink.0.last().unwrap().event,
        EpisodeEvent::Finished(_)
    ));
}

#[tokio::test]
async fn a_fault_in_observe_ends_the_episode_at_once() {
    let (first, _) = run(true, 1).await;
    assert_eq!(
        first.end_reason,
        EndReason::EnvironmentFailed("camera unplugged".into())
    );
    assert_eq!(first.plan_length, 0);
    let (later, sink) = run(true, 3).await;
    assert!(!later.success);
    assert_eq!(
        later.end_reason,
        EndReason::EnvironmentFailed("camera unplugged".into())
    );
    assert_eq!(later.plan_length, 2);
    assert_eq!(executed(&sink), 2);
}
