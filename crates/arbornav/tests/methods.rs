//! The five methods of Table 1 on scenarios S1–S4 with the offline backend, through the perfect-controller
//! environment of arbornav-sim: the behaviours the paper reports, asserted.

#![allow(clippy::unwrap_used)]

use arbornav_core::Primitive;
use arbornav_planner::{EpisodeEvent, EpisodeSummary, Method, OfflineModel, Planner, VecSink};
use arbornav_sim::{PerfectEnv, Scenario};
use std::sync::Arc;

struct Run {
    summary: EpisodeSummary,
    cognitions: Vec<arbornav_planner::Cognition>,
    executed: Vec<(Primitive, Option<arbornav_core::FailureReason>)>,
    pruned_after_failure: bool,
}

async fn run(scenario: &str, method: Method, seed: u64) -> Run {
    let scenario = Scenario::builtin(scenario).unwrap();
    let mut env = PerfectEnv::new(&scenario, seed);
    let planner = Planner::builder()
        .method(method)
        .model(Arc::new(OfflineModel::new()))
        .seed(seed)
        .build()
        .unwrap();
    let mut sink = VecSink::default();
    let summary = planner.run_episode(&mut env, &mut sink).await.unwrap();
    let mut executed = Vec::new();
    let mut failed_seen = false;
    let mut pruned_after_failure = false;
    let mut cognitions = Vec::new();
    for e in &sink.0 {
        match &e.event {
            EpisodeEvent::Advice(a) => cognitions.push(a.cognition),
            EpisodeEvent::Executed {
                primitive, outcome, ..
            } => {
                executed.push((primitive.clone(), outcome.failure));
                failed_seen |= !outcome.is_success();
            }
            EpisodeEvent::Arborist(edit) if failed_seen && !edit.prune.is_empty() => {
                pruned_after_failure = true
            }
            _ => {}
        }
    }
    Run {
        summary,
        cognitions,
        executed,
        pruned_after_failure,
    }
}

fn show(r: &Run) -> String {
    let steps: Vec<String> = r
        .executed
        .iter()
        .map(|(p, f)| match f {
            None => p.to_string(),
            Some(why) => format!("{p} [failed: {why}]"),
        })
        .collect();
    format!(
        "{} ({})\n  {}",
        r.summary.end_reason,
        r.summary.plan_length,
        steps.join("\n  ")
    )
}

fn pushes(r: &Run, object: &str) -> Vec<bool> {
    r.executed
        .iter()
        .filter_map(|(p, ok)| match p {
            Primitive::PushTo { object: o, .. } if o.as_str() == object => Some(ok.is_none()),
            _ => None,
        })
        .collect()
}

fn climbs(r: &Run, object: &str) -> bool {
    r.executed.iter().any(|(p, f)| {
        f.is_none() && matches!(p, Primitive::ClimbOnto { object: o } if o.as_str() == object)
    })
}

#[tokio::test]
async fn every_method_runs_on_every_scenario() {
    for scenario in ["S1", "S2", "S3", "S4"] {
        for method in Method::ALL {
            let r = run(scenario, method, 1).await;
            let s = &r.summary;
            assert!(s.plan_length <= 10, "{scenario} {method}: {}", show(&r));
            assert!(s.roles.contains_key("proposer"), "{scenario} {method}");
            assert!(s.cost_usd > 0.0);
            assert_eq!(
                s.roles.values().map(|x| x.invalid_answers).sum::<u32>(),
                0,
                "{scenario} {method}"
            );
        }
    }
}

/// The full method over 10 seeds per scenario (perception noise differs by seed) succeeds every time with
/// the offline backend, as the benchmark's Done-when asks (10/10 on S1–S4).
#[tokio::test]
async fn the_full_method_succeeds_on_every_scenario() {
    for (scenario, at_least) in [("S1", 10), ("S2", 10), ("S3", 10), ("S4", 10)] {
        let mut ok = 0;
        for seed in 0..10 {
            ok += u32::from(run(scenario, Method::Tree, seed).await.summary.success);
        }
        assert!(ok >= at_least, "{scenario}: tree succeeded in {ok}/10");
    }
}

#[tokio::test]
async fn s1_full_method_recovers_from_the_immovable_blue_box_by_pruning_and_pushing_red() {
    for seed in [1, 2, 3] {
        let r = run("S1", Method::Tree, seed).await;
        assert!(r.summary.success, "{}", show(&r));
        // The nearer blue box is the first guess, and pushing it fails (immovable, or its way blocked by the
        // green box the robot has not seen yet).
        assert_eq!(
            pushes(&r, "blue_box").first(),
            Some(&false),
            "tries the nearer blue box first: {}",
            show(&r)
        );
        assert_eq!(
            pushes(&r, "blue_box").len(),
            1,
            "never pushes blue again: {}",
            show(&r)
        );
        assert!(
            r.pruned_after_failure,
            "prunes after the failure: {}",
            show(&r)
        );
        assert_eq!(pushes(&r, "red_box").last(), Some(&true), "{}", show(&r));
        assert!(climbs(&r, "red_box"), "{}", show(&r));
    }
}

#[tokio::test]
async fn s1_without_replanning_fails() {
    for seed in [1, 2, 3] {
        let r = run("S1", Method::WithoutReplan, seed).await;
        assert!(!r.summary.success, "{}", show(&r));
        assert_eq!(r.summary.replans, 0);
    }
}

/// In the S2 layout of `assets/scenarios/s2.toml` the green box comes into view only after the first push,
/// which already places a stair beside the platform: the advisor recognises the new object, and rightly
/// keeps the shorter plan it has (see the report: the layout cannot show a switch).
#[tokio::test]
async fn s2_full_method_recognises_the_green_box_when_seen() {
    for seed in [1, 2, 3] {
        let r = run("S2", Method::Tree, seed).await;
        assert!(r.summary.success, "{}", show(&r));
        assert!(
            r.cognitions
                .contains(&arbornav_planner::Cognition::NewObject),
            "{:?} {}",
            r.cognitions,
            show(&r)
        );
    }
}

/// The whole grid, 10 seeds each, printed as a table (ignored: `cargo test -p arbornav --test methods --
/// --ignored --nocapture`).
#[tokio::test]
#[ignore]
async fn table_of_all_methods() {
    println!("scenario method           SR     len  replans  cost_usd  calls  ms/episode");
    for scenario in ["S1", "S2", "S3", "S4"] {
        for method in Method::ALL {
            let t = std::time::Instant::now();
            let (mut ok, mut len, mut replans, mut cost, mut calls) = (0, 0, 0, 0.0, 0);
            for seed in 0..10 {
                let r = run(scenario, method, seed).await;
                ok += u32::from(r.summary.success);
                len += r.summary.plan_length;
                replans += r.summary.replans;
                cost += r.summary.cost_usd;
                calls += r.summary.roles.values().map(|s| s.calls).sum::<u32>();
            }
            println!(
                "{scenario:8} {:17} {ok:2}/10 {:4.1} {:8.1} {:9.4} {:6.1} {:11.1}",
                method.as_str(),
                f64::from(len) / 10.0,
                f64::from(replans) / 10.0,
                cost / 10.0,
                f64::from(calls) / 10.0,
                t.elapsed().as_secs_f64() * 100.0
            );
        }
    }
}

#[tokio::test]
#[ignore]
async fn profile_s4_offline_answers() {
    let scenario = Scenario::builtin("S4").unwrap();
    let mut env = PerfectEnv::new(&scenario, 0);
    let model = OfflineModel::new();
    let planner = Planner::builder()
        .method(Method::Tree)
        .model(Arc::new(model.clone()))
        .seed(0)
        .build()
        .unwrap();
    let mut sink = VecSink::default();
    planner.run_episode(&mut env, &mut sink).await.unwrap();
    for e in &sink.0 {
        if let EpisodeEvent::LlmCall(c) = &e.event {
            let t = std::time::Instant::now();
            let _ = model.answer(&c.request);
            let answer_ms = t.elapsed().as_secs_f64() * 1e3;
            println!(
                "{:9} answer {answer_ms:7.2} ms  total latency {:7.2} ms",
                c.role,
                c.response
                    .as_ref()
                    .map_or(0.0, |r| r.latency.as_secs_f64() * 1e3)
            );
        }
    }
}

/// A model that cannot be reached: every call fails as the HTTP client reports a refused connection.
struct Unreachable;

#[async_trait::async_trait]
impl arbornav_llm::ChatModel for Unreachable {
    async fn complete(
        &self,
        _: &arbornav_llm::ChatRequest,
    ) -> Result<arbornav_llm::ChatResponse, arbornav_llm::LlmError> {
        Err(arbornav_llm::LlmError::Transport {
            message: "connection refused".into(),
            attempts: 5,
        })
    }
    fn info(&self) -> arbornav_llm::BackendInfo {
        arbornav_llm::BackendInfo {
            backend: "test".into(),
            model: "unreachable".into(),
            endpoint: None,
        }
    }
}

/// An unreachable model is an error of the episode, not an unsuccessful episode: its result would say
/// nothing about the method.
#[tokio::test]
async fn an_unreachable_model_is_an_error_not_a_failed_episode() {
    let scenario = Scenario::builtin("S1").unwrap();
    for method in Method::ALL {
        let mut env = PerfectEnv::new(&scenario, 0);
        let planner = Planner::builder()
            .method(method)
            .model(Arc::new(Unreachable))
            .seed(0)
            .build()
            .unwrap();
        let err = planner
            .run_episode(&mut env, &mut VecSink::default())
            .await
            .unwrap_err();
        assert!(
            matches!(err, arbornav_planner::PlannerError::ModelUnavailable { ref error, .. } if error.contains("connection refused")),
            "{method}: {err}"
        );
    }
}
