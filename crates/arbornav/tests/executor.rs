//! The executor choice: `--executor` on the command line, in `episodes.jsonl` and in recordings; a
//! resumed benchmark never mixes the results of two executors.

#![allow(clippy::unwrap_used)] // test helpers outside #[test] functions

use arbornav::bench::BenchConfig;
use arbornav::llm::{ChatModel, Pricing};
use arbornav::planner::{Method, OfflineModel};
use arbornav::sim::Scenario;
use arbornav::{Executor, ExecutorKind, PlannerOptions};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("arbornav-exec-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn config(out: &Path, resume: bool) -> BenchConfig {
    BenchConfig {
        scenarios: vec![Arc::new(Scenario::builtin("S1").unwrap())],
        methods: vec![Method::Tree],
        runs: 2,
        seed: 4,
        jobs: 1,
        cost_cap_usd: None,
        resume,
        out_dir: out.to_path_buf(),
        record: false,
        pace: None,
        planner: PlannerOptions::with_pricing(Pricing::embedded().unwrap()),
        executor: Executor::Perfect,
        references: Default::default(),
    }
}

async fn bench(cfg: &BenchConfig) -> anyhow::Result<arbornav::BenchOutcome> {
    let model: Arc<dyn ChatModel> = Arc::new(OfflineModel::new());
    let (_tx, rx) = tokio::sync::watch::channel(false);
    arbornav::run_benchmark(
        cfg,
        model,
        Arc::from(arbornav::progress_for_stdout(true)),
        rx,
    )
    .await
}

#[tokio::test]
async fn a_resumed_run_with_another_executor_is_refused_and_the_file_left_alone() {
    let out = scratch("resume");
    let done = bench(&config(&out, false)).await.unwrap();
    assert_eq!(done.lines.len(), 2);
    assert!(
        done.lines
            .iter()
            .all(|l| l.executor == ExecutorKind::Perfect)
    );
    assert!(done.table.caption.contains("executor: perfect controller"));
    let jsonl = out.join("episodes.jsonl");
    let text = std::fs::read_to_string(&jsonl).unwrap();
    assert_eq!(text.matches("\"executor\":\"perfect\"").count(), 2);

    // The same executor resumes: nothing left to run.
    let again = bench(&config(&out, true)).await.unwrap();
    assert_eq!(again.resumed, 2);

    // Lines of the physics executor (as a physics run writes them) are not mixed with perfect ones.
    let physics = text.replace("\"executor\":\"perfect\"", "\"executor\":\"physics\"");
    std::fs::write(&jsonl, &physics).unwrap();
    let err = bench(&config(&out, true)).await.unwrap_err().to_string();
    assert!(
        err.contains("physics executor") && err.contains("this run uses perfect"),
        "{err}"
    );
    assert!(err.contains("episodes.jsonl"), "{err}");
    assert_eq!(std::fs::read_to_string(&jsonl).unwrap(), physics);

    // A file written before executors existed holds perfect-controller lines.
    let old: String = text
        .lines()
        .map(|l| format!("{}\n", l.replace(",\"executor\":\"perfect\"", "")))
        .collect();
    assert!(!old.contains("executor"));
    std::fs::write(&jsonl, &old).unwrap();
    let resumed = bench(&config(&out, true)).await.unwrap();
    assert_eq!(resumed.resumed, 2);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn an_unknown_executor_is_a_usage_error_naming_the_choices() {
    for cmd in [&["bench"][..], &["run"], &[]] {
        let out = Command::new(env!("CARGO_BIN_EXE_arbornav"))
            .args(cmd)
            .args(["--executor", "teleport"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{cmd:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("unknown executor `teleport` (expected perfect or physics)"),
            "{cmd:?}: {err}"
        );
    }
}

#[test]
fn executor_names_round_trip() {
    for k in ExecutorKind::ALL {
        assert_eq!(k.as_str().parse::<ExecutorKind>(), Ok(k));
        assert_eq!(
            serde_json::to_value(k).unwrap(),
            serde_json::json!(k.as_str())
        );
    }
    assert_eq!(ExecutorKind::default(), ExecutorKind::Perfect);
    assert_eq!(Executor::default().kind(), ExecutorKind::Perfect);
}

#[test]
fn policies_that_do_not_load_are_a_clear_error_not_a_panic() {
    let missing = scratch("no-policies");
    let out_dir = missing.join("out");
    let out_arg = out_dir.to_str().unwrap();
    let cases: [&[&str]; 3] = [
        &["run", "--executor", "physics"],
        &[
            "bench",
            "--runs",
            "1",
            "--executor",
            "physics",
            "--out",
            out_arg,
        ],
        &["--executor", "physics", "--out", out_arg],
    ];
    for cmd in cases {
        let out = Command::new(env!("CARGO_BIN_EXE_arbornav"))
            .args(cmd)
            .env("ARBORNAV_POLICIES", &missing)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{cmd:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("cannot load the skill policies of the physics executor")
                && err.contains("walk_to.json"),
            "{cmd:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        // Nothing was run, so nothing was written.
        assert!(!out_dir.join("episodes.jsonl").exists());
    }
}
