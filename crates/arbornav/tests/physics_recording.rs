//! One episode of S1 with the full method, the offline backend and the physics executor (the committed
//! skill policies in Rapier), recorded: the recording names the executor, plays the motion back at 30 Hz
//! or more during every primitive, and `replay --rerun` reproduces it with the same executor.

use arbornav::llm::{ChatModel, Pricing};
use arbornav::planner::{EpisodeEvent, Method, OfflineModel};
use arbornav::sim::Scenario;
use arbornav::{Executor, ExecutorKind, PlannerOptions};
use std::sync::Arc;

/// The venv's python of `scripts/check-mcap.sh`, if it can import `mcap`.
fn checker_python() -> Option<std::path::PathBuf> {
    let cache = std::env::var_os("ARBORNAV_CACHE")
        .map(std::path::PathBuf::from)
        .or_else(|| {
            std::env::var_os("HOME").map(|h| std::path::PathBuf::from(h).join(".cache/arbornav"))
        })?;
    let python = cache.join("mcap-venv/bin/python");
    let ok = std::process::Command::new(&python)
        .args(["-c", "import mcap, mcap_protobuf"])
        .status()
        .is_ok_and(|s| s.success());
    ok.then_some(python)
}

#[tokio::test]
async fn a_physics_episode_records_its_motion_at_30_hz_or_more_and_reruns_the_same() {
    let executor = Executor::load(ExecutorKind::Physics)
        .unwrap_or_else(|e| panic!("the committed policies must load: {e:#}"));
    let scenario = Scenario::builtin("S1").unwrap();
    let opts = PlannerOptions::with_pricing(Pricing::embedded().unwrap());
    let model: Arc<dyn ChatModel> = Arc::new(OfflineModel::new());
    let path = std::env::temp_dir().join(format!("arbornav-physics-{}.mcap", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let t0 = std::time::Instant::now();
    let summary = arbornav::run_episode(
        &scenario,
        Method::Tree,
        3,
        model,
        &opts,
        &executor,
        Some(&path),
    )
    .await
    .unwrap();
    eprintln!(
        "S1 tree physics seed 3: success {} after {} primitives, {:.1} s simulated, {:.2} s wall ({})",
        summary.success,
        summary.plan_length,
        summary.sim_time_s,
        t0.elapsed().as_secs_f64(),
        summary.end_reason
    );

    let rec = arbornav::record::read_episode(&path).unwrap();
    assert!(!rec.truncated && rec.notes.is_empty(), "{:?}", rec.notes);
    assert_eq!(rec.meta.executor, "physics");
    assert_eq!(rec.summary.as_ref(), Some(&summary));

    // Every executed primitive that took time has its motion just before it, in its span, >= 30 Hz.
    let mut primitives_with_motion = 0;
    let mut frames_total = 0;
    let mut spans = Vec::new();
    for (i, e) in rec.events.iter().enumerate() {
        let EpisodeEvent::Executed { step, outcome, .. } = &e.event else {
            continue;
        };
        if outcome.duration_s < 0.1 {
            continue;
        }
        let Some(EpisodeEvent::Motion {
            step: motion_step,
            frames,
        }) = i.checked_sub(1).map(|j| &rec.events[j].event)
        else {
            panic!(
                "step {step} ({:.2} s) has no motion before it",
                outcome.duration_s
            );
        };
        assert_eq!(motion_step, step);
        let start = rec.events[i - 1].time_s;
        let end = e.time_s;
        let times: Vec<f64> = frames.iter().map(|f| f.time_s).collect();
        assert!(times.windows(2).all(|w| w[0] < w[1]), "step {step}");
        assert!(
            times.iter().all(|&t| t >= start && t <= end),
            "step {step}: frames outside {start}-{end}"
        );
        // From the start of the primitive to its end, no gap longer than 1/30 s.
        let gaps = std::iter::once(times[0] - start)
            .chain(times.windows(2).map(|w| w[1] - w[0]))
            .chain(std::iter::once(end - times[times.len() - 1]));
        let max_gap = gaps.fold(0.0, f64::max);
        assert!(
            max_gap <= 1.0 / 30.0 + 1e-9,
            "step {step}: largest gap between frames {max_gap:.4} s"
        );
        primitives_with_motion += 1;
        frames_total += frames.len();
        spans.push((start, end));
    }
    assert!(primitives_with_motion >= 2, "{primitives_with_motion}");

    // Every frame is on /scene, /tf, /robot/pose and /motion: the counts follow from the events read back.
    let all_frames: usize = rec
        .events
        .iter()
        .map(|e| match &e.event {
            EpisodeEvent::Motion { frames, .. } => frames.len(),
            _ => 0,
        })
        .sum();
    assert!(all_frames >= frames_total);
    assert_eq!(rec.message_counts["/motion"], all_frames as u64);
    assert_eq!(
        rec.message_counts,
        arbornav::record::expected_message_counts(&rec.events)
    );
    let bytes = std::fs::metadata(&path).unwrap().len();
    eprintln!(
        "{all_frames} motion frames over {:.1} s simulated, {} /scene messages, {bytes} bytes",
        summary.sim_time_s, rec.message_counts["/scene"]
    );

    // The independent reader sees /scene at >= 30 Hz during every primitive with motion.
    if let Some(python) = checker_python() {
        let rates: Vec<serde_json::Value> = spans
            .iter()
            .map(|&(from, to)| {
                serde_json::json!({"topic": "/scene", "from_s": from, "to_s": to, "min_hz": 30})
            })
            .collect();
        let expect = path.with_extension("expect.json");
        std::fs::write(
            &expect,
            serde_json::to_vec(&serde_json::json!({
                "topics": rec.message_counts,
                "metadata": {"arbornav": {"executor": "physics", "scenario": "S1"}},
                "rates": rates,
            }))
            .unwrap(),
        )
        .unwrap();
        let out = std::process::Command::new(&python)
            .arg(
                std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("../../scripts/check_mcap.py"),
            )
            .arg(&path)
            .arg("--expect-json")
            .arg(&expect)
            .arg("--quiet")
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "the independent reader disagrees:\n{text}"
        );
        let _ = std::fs::remove_file(&expect);
    } else {
        assert_ne!(
            std::env::var("CI").as_deref(),
            Ok("true"),
            "the MCAP checker venv is missing (bash scripts/check-mcap.sh --setup)"
        );
        eprintln!("SKIPPED the independent reader's rate check: no checker venv");
    }

    // The rerun uses the recorded executor and reproduces every decision.
    let report = arbornav::replay::rerun(&rec, Pricing::embedded().unwrap())
        .await
        .unwrap();
    assert!(report.reproduced(), "{:?}", report.divergences);
    let wrong =
        arbornav::replay::rerun_with(&rec, Pricing::embedded().unwrap(), &Executor::Perfect)
            .await
            .unwrap_err()
            .to_string();
    assert!(wrong.contains("physics executor"), "{wrong}");
    let _ = std::fs::remove_file(&path);
}

/// `run --record` writes the recording `bench --record` writes: with the executor and the digest of each
/// policy that ran the skills (run shares bench's episode runner).
#[test]
fn run_records_the_policy_digests_as_bench_does() {
    let dir = tempfile::Builder::new()
        .prefix("arbornav-run-record-")
        .tempdir()
        .unwrap();
    let file = dir.path().join("run.mcap");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_arbornav"))
        .args([
            "run",
            "--executor",
            "physics",
            "--scenario",
            "S1",
            "--seed",
            "3",
        ])
        .arg("--record")
        .arg(&file)
        .env_remove("ARBORNAV_POLICIES")
        .output()
        .unwrap();
    // 0: the goal reached, 2: not reached; either way the episode ran and was recorded.
    assert!(
        matches!(out.status.code(), Some(0 | 2)),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rec = arbornav::record::read_episode(&file).unwrap();
    assert_eq!(rec.meta.executor, "physics");
    let policies = arbornav::skills::PolicySet::embedded().unwrap();
    for skill in arbornav::core::SkillKind::ALL {
        let key = format!("policy/{}", skill.as_str());
        assert_eq!(
            rec.meta.versions.get(&key).map(String::as_str),
            Some(policies.get(skill).digest()),
            "{key} in {:?}",
            rec.meta.versions
        );
    }
}
