//! The committed cassettes (`assets/cassettes/NAME.jsonl`: a capable model's answers, recorded through
//! `--backend manual`) replay to the table their run printed (`NAME.table.md`), with the benchmark flags
//! of `NAME.args`. A change to the prompts they answered makes the planner ask what the cassette has no
//! answer for, and this test fails: a prompt change needs a new measurement (or a new prompt version).
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn cassette_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/cassettes")
}

/// The rows of a table.md (the caption names the backend, which differs between the run and its replay).
fn rows(table: &str) -> Vec<&str> {
    // a scene's rows: S1..S4 by name, a suite scene (`L1-s2026-024`) by its level
    table
        .lines()
        .filter(|l| l.starts_with("| S") || l.starts_with("| L"))
        .collect()
}

#[test]
fn committed_cassettes_replay_to_their_tables() {
    let mut cassettes: Vec<PathBuf> = std::fs::read_dir(cassette_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "jsonl"))
        .collect();
    cassettes.sort();
    assert!(!cassettes.is_empty(), "no cassette in assets/cassettes");
    for cassette in cassettes {
        let args = std::fs::read_to_string(cassette.with_extension("args")).unwrap();
        let expected = std::fs::read_to_string(cassette.with_extension("table.md")).unwrap();
        let out = std::env::temp_dir().join(format!(
            "arbornav-cassette-{}-{}",
            cassette.file_stem().unwrap().to_string_lossy(),
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&out);
        // `.args` name suite scenes by their path from the workspace root
        let status = Command::new(env!("CARGO_BIN_EXE_arbornav"))
            .current_dir(cassette_dir().join("../.."))
            .arg("bench")
            .args(args.split_whitespace())
            .args(["--backend", "replay", "--cassette"])
            .arg(&cassette)
            .args(["--jobs", "1", "--no-report", "-q", "--out"])
            .arg(&out)
            .status()
            .unwrap();
        assert!(status.success(), "{}: bench failed", cassette.display());
        let table = std::fs::read_to_string(out.join("table.md")).unwrap();
        assert_eq!(
            rows(&table),
            rows(&expected),
            "{} does not replay to its table",
            cassette.display()
        );
        assert!(!rows(&expected).is_empty());
        let _ = std::fs::remove_dir_all(&out);
    }
}
