//! SIGINT in the middle of a benchmark leaves readable recordings and a JSON Lines file that `--resume`
//! completes into the same table as an uninterrupted run.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_arbornav")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("arbornav-it-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn bench_args(out: &Path) -> Vec<String> {
    [
        "bench",
        "--scenarios",
        "S1,S3",
        "--runs",
        "3",
        "--seed",
        "11",
        "--record",
        "--quiet",
        "--jobs",
        "2",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([out.display().to_string()])
    .collect()
}

fn lines(path: &Path) -> usize {
    std::fs::read_to_string(path)
        .map(|s| s.lines().filter(|l| !l.trim().is_empty()).count())
        .unwrap_or(0)
}

#[test]
fn interrupted_then_resumed_equals_uninterrupted() {
    let full = scratch("full");
    let status = Command::new(bin())
        .args(bench_args(&full))
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success(), "uninterrupted run failed: {status}");
    let expected = std::fs::read_to_string(full.join("table.csv")).unwrap();
    assert_eq!(lines(&full.join("episodes.jsonl")), 30);

    // The same benchmark, paced so that it can be interrupted midway.
    let part = scratch("part");
    let mut child = Command::new(bin())
        .args(bench_args(&part))
        .args(["--pace-ms", "150"])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let jsonl = part.join("episodes.jsonl");
    let t0 = Instant::now();
    while lines(&jsonl) < 6 {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "the paced run made no progress"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    assert_eq!(
        status.code(),
        Some(130),
        "an interrupted run exits with 130"
    );
    let done = lines(&jsonl);
    assert!((6..30).contains(&done), "interrupted after {done} episodes");

    // Every recording left behind is readable, finished ones and cancelled ones alike.
    let mut files = 0;
    for entry in std::fs::read_dir(part.join("mcap")).unwrap() {
        let path = entry.unwrap().path();
        let rec = arbornav::record::read_episode(&path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(!rec.events.is_empty(), "{} holds no events", path.display());
        files += 1;
    }
    assert!(
        files >= done,
        "{files} recordings for {done} finished episodes"
    );

    let status = Command::new(bin())
        .args(bench_args(&part))
        .arg("--resume")
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success(), "resumed run failed: {status}");
    assert_eq!(lines(&jsonl), 30);
    assert_eq!(
        std::fs::read_to_string(part.join("table.csv")).unwrap(),
        expected
    );
    let _ = std::fs::remove_dir_all(&full);
    let _ = std::fs::remove_dir_all(&part);
}
