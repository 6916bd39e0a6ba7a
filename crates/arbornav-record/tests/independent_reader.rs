//! The recording, read by an independent implementation: the official MCAP Python reader with
//! mcap-protobuf-support (`scripts/check_mcap.py`), compared with counts derived from the trace.
//!
//! Needs the checker's venv (`bash scripts/check-mcap.sh --setup`). Without it the test is skipped loudly,
//! except under `CI=true`, where it fails.

#![allow(clippy::unwrap_used)] // test helpers outside #[test] functions

mod common;

use arbornav_record::McapRecorder;
use arbornav_trace::EventSink;
use common::*;
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The venv's python, if it can import `mcap`.
fn checker_python() -> Option<PathBuf> {
    let cache = std::env::var_os("ARBORNAV_CACHE")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache/arbornav")))?;
    let python = cache.join("mcap-venv/bin/python");
    let ok = Command::new(&python)
        .args(["-c", "import mcap, mcap_protobuf"])
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    ok.then_some(python)
}

fn checker_or_skip() -> Option<PathBuf> {
    let python = checker_python();
    if python.is_none() {
        let msg = "the MCAP checker venv is missing: run `bash scripts/check-mcap.sh --setup`";
        if std::env::var("CI").as_deref() == Ok("true") {
            panic!("{msg} (required under CI=true)");
        }
        eprintln!("SKIPPED independent MCAP reader check: {msg}");
    }
    python
}

fn run_checker(python: &Path, args: &[&std::ffi::OsStr]) -> (bool, String) {
    let out = Command::new(python)
        .arg(repo_root().join("scripts/check_mcap.py"))
        .args(args)
        .output()
        .expect("run check_mcap.py");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), text)
}

fn write_expectation(path: &Path, trace: &[arbornav_trace::TimedEvent], truncated: bool) {
    let expect = serde_json::json!({
        "topics": expected_counts(trace),
        "metadata": {"arbornav": {
            "format": "arbornav-episode/1", "scenario": "S1", "method": "tree", "seed": "3",
            "backend": "offline", "model": "arbornav-offline-1", "scenario_file": "S1.toml",
            "version.arbornav": "0.1.0",
        }},
        "attachments": ["S1.toml"],
        "truncated": truncated,
    });
    std::fs::write(path, serde_json::to_vec_pretty(&expect).unwrap()).unwrap();
}

#[test]
fn the_official_python_reader_decodes_every_message_with_the_expected_counts() {
    let Some(python) = checker_or_skip() else {
        return;
    };
    let path = scratch("independent");
    let trace = trace();
    let mut rec = McapRecorder::create(&path, &meta()).unwrap();
    for e in &trace {
        rec.on_event(e);
    }
    rec.finish().unwrap();
    let expect = path.with_extension("expect.json");
    write_expectation(&expect, &trace, false);
    let report = path.with_extension("report.json");
    let (ok, text) = run_checker(
        &python,
        &[
            path.as_os_str(),
            "--expect-json".as_ref(),
            expect.as_os_str(),
            "--json-out".as_ref(),
            report.as_os_str(),
        ],
    );
    assert!(ok, "check_mcap.py failed:\n{text}");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(report["complete"], true);
    assert_eq!(report["schemas"]["/scene"], "foxglove.SceneUpdate");
    assert_eq!(report["schemas"]["/llm"], "arbornav.LlmCall");

    // The checker must fail when the expectation is wrong (it is not a test that cannot fail).
    let mut wrong = expected_counts(&trace);
    *wrong.get_mut("/llm").unwrap() += 1;
    std::fs::write(
        &expect,
        serde_json::to_vec(&serde_json::json!({"topics": wrong})).unwrap(),
    )
    .unwrap();
    let (ok, text) = run_checker(
        &python,
        &[
            path.as_os_str(),
            "--expect-json".as_ref(),
            expect.as_os_str(),
        ],
    );
    assert!(!ok, "a wrong expectation must fail:\n{text}");
    assert!(text.contains("topic /llm: expected"), "{text}");
}

#[test]
fn the_official_python_reader_reads_a_truncated_file() {
    let Some(python) = checker_or_skip() else {
        return;
    };
    let path = scratch("independent-cut-source");
    let trace = trace();
    let mut rec = McapRecorder::create(&path, &meta()).unwrap();
    for e in &trace {
        rec.on_event(e);
    }
    rec.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let cut = scratch("independent-cut");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();

    let (ok, text) = run_checker(&python, &[cut.as_os_str()]);
    assert!(!ok, "a truncated file fails unless allowed:\n{text}");
    let report = cut.with_extension("report.json");
    let (ok, text) = run_checker(
        &python,
        &[
            cut.as_os_str(),
            "--allow-truncated".as_ref(),
            "--json-out".as_ref(),
            report.as_os_str(),
        ],
    );
    assert!(ok, "{text}");
    // The Python reader and ours agree on what survived.
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let ours = arbornav_record::read_episode(&cut).unwrap();
    // Two thirds of the file may end inside the data (truncated) or inside the summary after it (every
    // message there, the index cut): either way not complete.
    assert_ne!(ours.integrity, arbornav_record::Integrity::Complete);
    let theirs: std::collections::BTreeMap<String, u64> =
        serde_json::from_value(report["topics"].clone()).unwrap();
    assert_eq!(theirs, ours.message_counts);
}

#[test]
fn the_official_python_reader_sees_the_motion_at_50_hz() {
    let Some(python) = checker_or_skip() else {
        return;
    };
    let path = scratch("independent-motion");
    let trace = trace_with_motion();
    let mut rec = McapRecorder::create(&path, &meta().with_executor("physics")).unwrap();
    for e in &trace {
        rec.on_event(e);
    }
    rec.finish().unwrap();
    let spans = motion_spans(&trace);
    assert_eq!(spans.len(), 2);
    let rates = |min_hz: f64| -> Vec<serde_json::Value> {
        spans
            .iter()
            .flat_map(|&(_, from, to)| {
                ["/scene", "/tf", "/robot/pose", "/motion"].map(|topic| {
                    serde_json::json!({"topic": topic, "from_s": from, "to_s": to, "min_hz": min_hz})
                })
            })
            .collect()
    };
    let expect = path.with_extension("expect.json");
    let report = path.with_extension("report.json");
    std::fs::write(
        &expect,
        serde_json::to_vec(&serde_json::json!({
            "topics": expected_counts(&trace),
            "metadata": {"arbornav": {"executor": "physics"}},
            "rates": rates(30.0),
        }))
        .unwrap(),
    )
    .unwrap();
    let (ok, text) = run_checker(
        &python,
        &[
            path.as_os_str(),
            "--expect-json".as_ref(),
            expect.as_os_str(),
            "--json-out".as_ref(),
            report.as_os_str(),
        ],
    );
    assert!(ok, "check_mcap.py failed:\n{text}");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(report["schemas"]["/motion"], "arbornav.MotionFrame");
    let measured = report["rates"].as_array().unwrap();
    assert_eq!(measured.len(), 8);
    for r in measured {
        let hz = r["mean_hz"].as_f64().unwrap();
        assert!((hz - 50.0).abs() < 0.5, "{r}");
        assert!(r["max_gap_s"].as_f64().unwrap() <= 0.0201, "{r}");
    }

    // The rate check can fail: 60 Hz is more than these frames give.
    std::fs::write(
        &expect,
        serde_json::to_vec(&serde_json::json!({"rates": rates(60.0)})).unwrap(),
    )
    .unwrap();
    let (ok, text) = run_checker(
        &python,
        &[
            path.as_os_str(),
            "--expect-json".as_ref(),
            expect.as_os_str(),
        ],
    );
    assert!(!ok, "a rate above the frames' must fail:\n{text}");
    assert!(text.contains("rate of /scene"), "{text}");
}
