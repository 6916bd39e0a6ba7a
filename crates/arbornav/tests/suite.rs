//! The committed suite `assets/suites/standard` (docs/scenarios.md, "Generating scenes"): its index lists
//! every file, `scenario check` accepts every file, and the generator writes scenes of it again byte for
//! byte (a few of each level: labelling the large ones takes seconds each; `scripts/gen-suite.sh`
//! regenerates them all).

#![allow(clippy::unwrap_used)]

use arbornav::sim::generate::{SuiteEntry, SuiteIndex, SuiteSpec, generate_one};
use std::path::{Path, PathBuf};
use std::process::Command;

fn suite_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/suites/standard")
}

#[test]
fn the_index_lists_every_file_over_five_levels() {
    let index = SuiteIndex::load(&suite_dir()).unwrap();
    let spec = SuiteSpec::named("standard").unwrap();
    assert_eq!((index.name.as_str(), index.seed), (spec.name, spec.seed));
    assert!(index.scenes.len() >= 200, "{} scenes", index.scenes.len());
    let mut listed: Vec<&str> = index.scenes.iter().map(|s| s.file.as_str()).collect();
    listed.sort_unstable();
    let mut on_disk: Vec<String> = std::fs::read_dir(suite_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|f| f.ends_with(".toml") && f != "suite.toml")
        .collect();
    on_disk.sort();
    assert_eq!(listed, on_disk);
    for level in 1..=5 {
        let n = index.scenes.iter().filter(|s| s.level == level).count();
        assert_eq!(n, spec.per_level, "level {level}");
    }
    // the ladder holds scenes of every kind of label somewhere
    for kind in ["optimum", "infeasible"] {
        assert!(
            index.scenes.iter().any(|s| s.reference == kind),
            "no {kind} scene"
        );
    }
}

#[test]
fn scenario_check_accepts_every_file() {
    let index = SuiteIndex::load(&suite_dir()).unwrap();
    let files: Vec<PathBuf> = index
        .scenes
        .iter()
        .map(|s| suite_dir().join(&s.file))
        .collect();
    let out = Command::new(env!("CARGO_BIN_EXE_arbornav"))
        .args(["scenario", "check"])
        .args(&files)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}");
    assert_eq!(
        stdout.lines().filter(|l| l.starts_with("ok ")).count(),
        files.len()
    );
}

#[test]
fn the_generator_writes_the_committed_scenes_again() {
    let index = SuiteIndex::load(&suite_dir()).unwrap();
    let spec = SuiteSpec::named("standard").unwrap();
    // the first scenes of each level (level 5's labels take longest: one of it)
    for (level, count) in [(1, 3), (2, 3), (3, 2), (4, 1), (5, 1)] {
        for i in 0..count {
            let g = generate_one(spec.seed, level, i).unwrap();
            let committed = std::fs::read_to_string(suite_dir().join(&g.file_name)).unwrap();
            assert!(
                g.text == committed,
                "{} differs from the generator's output: rerun scripts/gen-suite.sh",
                g.file_name
            );
            let entry = index.scenes.iter().find(|s| s.file == g.file_name).unwrap();
            assert_eq!(entry, &SuiteEntry::of(&g), "{}", g.file_name);
            assert_eq!(entry.label(), g.reference, "{}", g.file_name);
        }
    }
}

#[test]
fn bench_runs_only_the_levels_and_labels_asked_for() {
    let index = SuiteIndex::load(&suite_dir()).unwrap();
    let wanted: Vec<&SuiteEntry> = index
        .scenes
        .iter()
        .filter(|s| s.level == 2 && s.reference == "infeasible")
        .collect();
    assert!(!wanted.is_empty());
    let out_dir =
        std::env::temp_dir().join(format!("arbornav-suite-filter-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out_dir);
    let run = |extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_arbornav"))
            .current_dir(suite_dir().join("../../.."))
            .args([
                "bench",
                "--suite",
                "standard",
                "--methods",
                "tree",
                "--runs",
                "1",
            ])
            .args(["--no-report", "-q", "--out"])
            .arg(&out_dir)
            .args(extra)
            .output()
            .unwrap()
    };
    let out = run(&["--levels", "2", "--labels", "infeasible"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines = std::fs::read_to_string(out_dir.join("episodes.jsonl")).unwrap();
    let mut ran: Vec<String> = lines
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["scenario"]
                .as_str()
                .unwrap()
                .to_owned()
        })
        .collect();
    ran.sort();
    let mut names: Vec<String> = wanted
        .iter()
        .map(|s| {
            arbornav::sim::Scenario::from_path(&suite_dir().join(&s.file))
                .unwrap()
                .name
        })
        .collect();
    names.sort();
    assert_eq!(ran, names);
    // a filter that leaves nothing is an error that says what was asked
    let out = run(&["--levels", "1", "--labels", "infeasible"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no scene of level 1 with label infeasible"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&out_dir);
}
