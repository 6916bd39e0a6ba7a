//! The binary carries what it needs: a copy in an empty folder, far from the source tree and without
//! `ARBORNAV_POLICIES`, runs the physics executor on the committed policies built into it, and says so.
//! (That the variable still overrides them: `executor.rs`, `policies_that_do_not_load_are_a_clear_error_not_a_panic`.)

#![allow(clippy::unwrap_used)]

use std::process::Command;

#[test]
fn a_copied_binary_runs_the_physics_executor_on_its_embedded_policies() {
    let dir = tempfile::Builder::new()
        .prefix("arbornav-portable-")
        .tempdir()
        .unwrap();
    let bin = dir.path().join("arbornav");
    std::fs::copy(env!("CARGO_BIN_EXE_arbornav"), &bin).unwrap();
    let work = dir.path().join("empty");
    std::fs::create_dir(&work).unwrap();
    let t0 = std::time::Instant::now();
    let out = Command::new(&bin)
        .args([
            "bench",
            "--executor",
            "physics",
            "--scenarios",
            "S1",
            "--methods",
            "tree",
            "--runs",
            "1",
            "--quiet",
            "--no-report",
            "--out",
            "results",
        ])
        .current_dir(&work)
        .env_remove("ARBORNAV_POLICIES")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!(
        "one S1 physics episode from a copied binary: {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert!(
        stderr.contains("skill policies: embedded:policies"),
        "the binary does not say it runs its embedded policies:\n{stderr}"
    );
    let lines = std::fs::read_to_string(work.join("results/episodes.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 1, "{lines}");
    assert!(lines.contains("\"executor\":\"physics\""), "{lines}");
}
