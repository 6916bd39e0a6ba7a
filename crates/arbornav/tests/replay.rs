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
