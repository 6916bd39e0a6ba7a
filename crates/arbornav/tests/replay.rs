//! A recorded episode reruns against its recorded answers with every decision reproduced.

use arbornav::PlannerOptions;
use arbornav::llm::Pricing;
use arbornav::planner::{Method, OfflineModel};
use arbornav::sim::Scenario;
use std::sync::Arc;

#[tokio::test]
async fn recorded_episodes_reproduce() {
    let opts = PlannerOptions::with_pricing(Pricing::embedded().unwrap());
    for (name, method) in [
        ("S1", Method::Tree),
        ("S2", Method::CognitionBased),
        ("S4", Method::StepBased),
    ] {
        let scenario = Scenario::builtin(name).unwrap();
        let path = std::env::temp_dir().join(format!(
            "arbornav-replay-{name}-{}.mcap",
            std::process::id()
        ));
        let _ = std::fs::remove_file(&path);
        let summary = arbornav::run_episode(
            &scenario,
            method,
            5,
            Arc::new(OfflineModel::new()),
            &opts,
            &arbornav::Executor::Perfect,
            Some(&path),
        )
        .await
        .unwrap();
        let recorded = arbornav::record::read_episode(&path).unwrap();
        assert_eq!(
            recorded.summary.as_ref().map(|s| s.plan_length),
            Some(summary.plan_length)
        );
        let report = arbornav::replay::rerun(&recorded, Pricing::embedded().unwrap())
            .await
            .unwrap();
        assert!(
            report.reproduced(),
            "{name}/{method}: {:?}",
            report.divergences
        );
        assert!(report.llm_calls > 0 && report.primitives > 0);

        // A tampered answer is noticed: the rerun cannot find it, or decides differently.
        let mut tampered = recorded.clone();
        if let Some(r) = tampered
            .llm_calls
            .first_mut()
            .and_then(|c| c.response.as_mut())
        {
            r.text = "{}".into();
            r.json = Some(serde_json::json!({}));
        }
        let report = arbornav::replay::rerun(&tampered, Pricing::embedded().unwrap()).await;
        assert!(
            report.map(|r| !r.reproduced()).unwrap_or(true),
            "{name}: a tampered answer went unnoticed"
        );
        let _ = std::fs::remove_file(&path);
    }
}

#[tokio::test]
async fn an_edited_answer_is_seen_and_the_first_divergence_reported() {
    let opts = PlannerOptions::with_pricing(Pricing::embedded().unwrap());
    let path =
        std::env::temp_dir().join(format!("arbornav-replay-edit-{}.mcap", std::process::id()));
    let _ = std::fs::remove_file(&path);
    arbornav::run_episode(
        &Scenario::builtin("S1").unwrap(),
        Method::Tree,
        5,
        Arc::new(OfflineModel::new()),
        &opts,
        &arbornav::Executor::Perfect,
        Some(&path),
    )
    .await
    .unwrap();
    let recorded = arbornav::record::read_episode(&path).unwrap();
    let _ = std::fs::remove_file(&path);

    // The raw text edited, its parsed JSON left alone: the two no longer agree.
    let mut edited = recorded.clone();
    let answer = edited.llm_calls[0].response.as_mut().unwrap();
    answer.text = "{}".into();
    let report = arbornav::replay::rerun(&edited, Pricing::embedded().unwrap())
        .await
        .unwrap();
    assert!(!report.reproduced(), "an edited text went unnoticed");
    let first = report.first_divergence().unwrap();
    assert!(
        first.starts_with("LLM call 1 (proposer)") && first.contains("disagree"),
        "{first}"
    );

    // Text and JSON edited alike, so that a decision changes: the report names the first call that
    // left the recorded path (not "the language model is unavailable").
    let mut edited = recorded.clone();
    let answer = edited.llm_calls[0].response.as_mut().unwrap();
    answer.text = "{}".into();
    answer.json = Some(serde_json::json!({}));
    let report = arbornav::replay::rerun(&edited, Pricing::embedded().unwrap())
        .await
        .expect("a divergence is a report, not an error");
    let first = report.first_divergence().unwrap();
    assert!(
        first.starts_with("LLM call 2 (") && first.contains("asks something else"),
        "{first}"
    );
    assert_eq!(report.divergences.len(), 1, "{:?}", report.divergences);
}
