//! The tables in README.md (perfect controller) and docs/robot.md (physics executor) are what the
//! benchmark prints today: each test runs the documented command with the binary and compares its
//! `table.md` with the block between the document's markers, so that the numbers cannot drift.
//!
//! After a change that moves the numbers, refresh both documents with one command:
//! `scripts/update-tables.sh` (it reruns these tests with `ARBORNAV_UPDATE_TABLES=1`, which rewrites the
//! blocks instead of comparing them).

#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `table.md` of `arbornav bench ARGS` (seed 0, every default), run in a scratch folder.
fn bench_table(args: &[&str]) -> String {
    let dir = tempfile::Builder::new()
        .prefix("arbornav-doc-table-")
        .tempdir()
        .unwrap();
    let t0 = std::time::Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_arbornav"))
        .arg("bench")
        .args(args)
        .args(["--quiet", "--no-report", "--out"])
        .arg(dir.path())
        .env_remove("ARBORNAV_POLICIES")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "arbornav bench {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!(
        "arbornav bench {args:?}: {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    std::fs::read_to_string(dir.path().join("table.md")).unwrap()
}

/// The text between `<!-- table: NAME -->` and `<!-- /table -->` in `doc`, and where it lies.
fn block(doc: &str, name: &str) -> Option<(usize, usize)> {
    let open = format!("<!-- table: {name} -->\n");
    let start = doc.find(&open)? + open.len();
    let end = start + doc[start..].find("<!-- /table -->")?;
    Some((start, end))
}

/// Compares the block `name` of the document `file` with `table`, or rewrites it when
/// `ARBORNAV_UPDATE_TABLES` is set.
fn check(file: &str, name: &str, table: &str) {
    let path = repo().join(file);
    let doc = std::fs::read_to_string(&path).unwrap();
    let (start, end) = block(&doc, name).unwrap_or_else(|| {
        panic!("{file} has no block `<!-- table: {name} -->` … `<!-- /table -->`")
    });
    if std::env::var_os("ARBORNAV_UPDATE_TABLES").is_some() {
        assert!(
            std::env::var_os("CI").is_none(),
            "ARBORNAV_UPDATE_TABLES rewrites the documents: CI checks them instead"
        );
        let updated = format!("{}{table}{}", &doc[..start], &doc[end..]);
        std::fs::write(&path, updated).unwrap();
        eprintln!("{file}: table `{name}` rewritten");
        return;
    }
    let written = &doc[start..end];
    if written != table {
        let first = written
            .lines()
            .zip(table.lines())
            .find(|(a, b)| a != b)
            .map_or_else(
                || "the tables differ in length".to_owned(),
                |(a, b)| format!("first difference:\n  {file}: {a}\n  bench:   {b}"),
            );
        panic!(
            "the `{name}` table in {file} is not what the benchmark prints today; {first}\n\
             Refresh it with scripts/update-tables.sh (and say in the commit why the numbers moved)."
        );
    }
}

#[test]
fn the_readme_table_is_the_offline_benchmarks() {
    check("README.md", "offline", &bench_table(&[]));
}

#[test]
fn the_robot_md_table_is_the_physics_benchmarks() {
    check(
        "docs/robot.md",
        "physics",
        &bench_table(&["--executor", "physics"]),
    );
}
