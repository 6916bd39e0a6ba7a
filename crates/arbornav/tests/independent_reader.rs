//! Real episodes (simulator + planner + offline backend), recorded and read back by an independent reader:
//! the official MCAP Python package with mcap-protobuf-support (`scripts/check_mcap.py`), which decodes
//! every message with its schema; the per-topic counts are compared with the episodes' traces.
//!
//! Needs `bash scripts/check-mcap.sh --setup`. Without it the test is skipped loudly, except under
//! `CI=true`, where it fails.

use arbornav::PlannerOptions;
use arbornav::llm::{ChatModel, Pricing};
use arbornav::planner::{EventSink, Method, OfflineModel, TimedEvent, VecSink};
use arbornav::record::{McapRecorder, expected_message_counts};
use arbornav::sim::{PerfectEnv, Scenario};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;

struct Tee(VecSink, McapRecorder);
impl EventSink for Tee {
    fn on_event(&mut self, event: &TimedEvent) {
        self.0.on_event(event);
        self.1.on_event(event);
    }
}

fn checker_python() -> Option<PathBuf> {
    let cache = std::env::var_os("ARBORNAV_CACHE")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache/arbornav")))?;
    let python = cache.join("mcap-venv/bin/python");
    let ok = Command::new(&python)
        .args(["-c", "import mcap, mcap_protobuf"])
        .status()
        .is_ok_and(|s| s.success());
    ok.then_some(python)
}

#[tokio::test]
async fn official_reader_decodes_real_episodes_with_the_traced_counts() {
    let Some(python) = checker_python() else {
        let msg = "the MCAP checker venv is missing: run `bash scripts/check-mcap.sh --setup`";
        assert_ne!(
            std::env::var("CI").as_deref(),
            Ok("true"),
            "{msg} (required under CI=true)"
        );
        eprintln!("SKIPPED: {msg}");
        return;
    };
    let opts = PlannerOptions::with_pricing(Pricing::embedded().unwrap());
    let model: Arc<dyn ChatModel> = Arc::new(OfflineModel::new());
    let dir = std::env::temp_dir().join(format!("arbornav-indep-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        ("S1", Method::Tree),
        ("S2", Method::CognitionBased),
        ("S3", Method::FailureBased),
        ("S4", Method::StepBased),
    ];
    for (name, method) in cases {
        let scenario = Scenario::builtin(name).unwrap();
        let planner = opts.planner(method, 3, model.clone()).unwrap();
        let path = dir.join(format!("{name}-{method}.mcap"));
        let _ = std::fs::remove_file(&path);
        let recorder = McapRecorder::create(
            &path,
            &arbornav::recording_meta(
                &scenario,
                &planner,
                &model.info(),
                &arbornav::Executor::Perfect,
            ),
        )
        .unwrap();
        let mut sink = Tee(VecSink::default(), recorder);
        let mut env = PerfectEnv::new(&scenario, 3);
        // As every command runs an episode: the simulation's ground truth joins the planner's events.
        arbornav::run_witnessed(&planner, &mut env, &mut sink)
            .await
            .unwrap();
        sink.1.finish().unwrap();

        let expect = serde_json::json!({
            "topics": expected_message_counts(&sink.0.0),
            "metadata": {"arbornav": {"scenario": name, "method": method.as_str(), "seed": "3", "backend": "offline"}},
            "attachments": [format!("{name}.toml")],
            "truncated": false,
        });
        let expect_path = path.with_extension("expect.json");
        std::fs::write(&expect_path, serde_json::to_vec_pretty(&expect).unwrap()).unwrap();
        let out = Command::new(&python)
            .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/check_mcap.py"))
            .arg(&path)
            .arg("--expect-json")
            .arg(&expect_path)
            .output()
            .unwrap();
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            out.status.success(),
            "{name}/{method}: the independent reader disagrees:\n{text}"
        );
        assert!(text.contains("OK"), "{text}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
