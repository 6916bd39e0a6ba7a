//! Whole episodes with the offline backend in a small perfect-controller environment (no simulator).

#![allow(clippy::unwrap_used)]

mod common;

use arbornav_planner::{
    Aggregator, EpisodeEvent, EpisodeSummary, LlmRole, Method, OfflineModel, Planner,
    PlannerBuilder, PlannerError, ProposalMode, VecSink,
};
use std::sync::Arc;

fn builder(method: Method, seed: u64) -> PlannerBuilder {
    Planner::builder()
        .method(method)
        .model(Arc::new(OfflineModel::new()))
        .seed(seed)
}

async fn run(planner: Planner, env: &mut common::ModelEnv) -> (EpisodeSummary, VecSink) {
    let mut sink = VecSink::default();
    let summary = planner.run_episode(env, &mut sink).await.unwrap();
    (summary, sink)
}

#[tokio::test]
async fn the_tree_method_solves_the_small_scenes_with_both_aggregators() {
    for aggregator in [Aggregator::Sum, Aggregator::Max] {
        for make in [
            common::s1 as fn() -> common::ModelEnv,
            common::s2,
            common::s3,
        ] {
            let mut env = make();
            let (s, sink) = run(
                builder(Method::Tree, 1)
                    .aggregator(aggregator)
                    .build()
                    .unwrap(),
                &mut env,
            )
            .await;
            assert!(s.success, "{} {aggregator:?}: {}", s.scenario, s.end_reason);
            assert!(s.plan_length <= 10);
            // the trace opens and closes the episode, and every executed primitive is in it
            assert!(matches!(
                sink.0.first().unwrap().event,
                EpisodeEvent::Started { .. }
            ));
            assert!(matches!(
                sink.0.last().unwrap().event,
                EpisodeEvent::Finished(_)
            ));
            let executed = sink
                .0
                .iter()
                .filter(|e| matches!(e.event, EpisodeEvent::Executed { .. }))
                .count();
            assert_eq!(executed as u32, s.plan_length);
            // simulated time never runs backwards
            assert!(sink.0.windows(2).all(|w| w[0].time_s <= w[1].time_s));
        }
    }
}

#[tokio::test]
async fn parallel_proposals_ask_k_requests() {
    let mut env = common::s1();
    let planner = builder(Method::Tree, 2)
        .proposal_mode(ProposalMode::Parallel)
        .k(3)
        .build()
        .unwrap();
    let (s, sink) = run(planner, &mut env).await;
    assert!(s.success, "{}", s.end_reason);
    let first_proposals = sink
        .0
        .iter()
        .take_while(|e| !matches!(e.event, EpisodeEvent::Executed { .. }))
        .filter(|e| matches!(&e.event, EpisodeEvent::LlmCall(c) if c.role == LlmRole::Proposer))
        .count();
    assert_eq!(first_proposals, 3);
}

#[tokio::test]
async fn single_plan_methods_never_call_the_evaluator_and_without_replan_never_replans() {
    for method in [
        Method::WithoutReplan,
        Method::StepBased,
        Method::FailureBased,
        Method::CognitionBased,
    ] {
        let mut env = common::s3();
        let (s, _) = run(builder(method, 1).build().unwrap(), &mut env).await;
        assert!(!s.roles.contains_key("evaluator"), "{method}");
        assert!(!s.roles.contains_key("arborist"), "{method}");
        if method == Method::WithoutReplan {
            assert_eq!(s.replans, 0);
            assert_eq!(s.roles["proposer"].calls, 1);
        }
    }
}

#[test]
fn configuration_errors_name_the_field() {
    let err = |b: PlannerBuilder| match b.build() {
        Err(PlannerError::Config { field, .. }) => field,
        other => panic!("expected a config error, got {other:?}"),
    };
    assert_eq!(err(Planner::builder()), "model");
    assert_eq!(err(builder(Method::Tree, 0).k(0)), "k");
    assert_eq!(err(builder(Method::Tree, 0).gamma(1.5)), "gamma");
    assert_eq!(err(builder(Method::Tree, 0).gamma(f64::NAN)), "gamma");
    assert_eq!(
        err(builder(Method::Tree, 0).temperature(9.0)),
        "temperature"
    );
    assert_eq!(err(builder(Method::Tree, 0).skills([])), "skills");
    assert_eq!(
        err(builder(Method::Tree, 0).pricing_model("no-such-model")),
        "pricing_model"
    );
}

#[tokio::test]
async fn a_task_without_area_is_an_error_not_a_panic() {
    let mut env = common::s1();
    env.task.area.clear();
    let mut sink = VecSink::default();
    let r = builder(Method::Tree, 0)
        .build()
        .unwrap()
        .run_episode(&mut env, &mut sink)
        .await;
    assert!(matches!(r, Err(PlannerError::Task { .. })), "{r:?}");
}

/// vLLM validates `seed` as a signed 64-bit integer and refuses larger ones with HTTP 400: every request
/// of every method, over many episode seeds, stays within 0..=2^63 − 1.
#[tokio::test]
async fn every_request_seed_fits_a_signed_64_bit_integer() {
    let mut requests = 0;
    for method in Method::ALL {
        for seed in [0, 1, u64::MAX, 0x8000_0000_0000_0000, 12_345_678_901] {
            for make in [common::s1 as fn() -> common::ModelEnv, common::s3] {
                let mut env = make();
                let (_, sink) = run(builder(method, seed).build().unwrap(), &mut env).await;
                for e in &sink.0 {
                    if let EpisodeEvent::LlmCall(call) = &e.event {
                        let s = call.request.seed.expect("every request is seeded");
                        assert!(
                            i64::try_from(s).is_ok(),
                            "{method:?} seed {seed}: request seed {s}"
                        );
                        requests += 1;
                    }
                }
            }
        }
    }
    assert!(requests > 100, "{requests} requests checked");
}
