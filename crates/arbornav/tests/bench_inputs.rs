//! What `bench` refuses before it runs anything: scenarios that would be merged into one row.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_arbornav")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("arbornav-bi-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

fn s1_text() -> String {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/scenarios/s1.toml"
    );
    std::fs::read_to_string(path).expect("assets/scenarios/s1.toml")
}

/// Two different files with one `name` were merged into one table row (30/30 from three files), and
/// would share their episode seeds: refused, naming both files, before any episode runs.
#[test]
fn two_files_with_one_name_are_refused() {
    let dir = scratch("dup");
    let a = dir.join("a.toml");
    let b = dir.join("b.toml");
    let text = s1_text();
    std::fs::write(&a, &text).expect("write a");
    // Same name, another file (a comment added, so the files really differ).
    std::fs::write(&b, format!("{text}\n# an edited copy\n")).expect("write b");
    let out = dir.join("results");
    let run = Command::new(bin())
        .args(["bench", "--runs", "1", "--quiet", "--scenarios"])
        .arg(format!("{},{}", a.display(), b.display()))
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run arbornav");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        !run.status.success(),
        "bench accepted two scenarios of one name:\n{stderr}"
    );
    assert!(
        stderr.contains("two scenarios are named `S1`")
            && stderr.contains("a.toml")
            && stderr.contains("b.toml"),
        "{stderr}"
    );
    assert!(
        !out.join("episodes.jsonl").exists(),
        "nothing may run before the refusal"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Distinct names run side by side, each its own row.
#[test]
fn renamed_copies_are_separate_rows() {
    let dir = scratch("renamed");
    let text = s1_text();
    let a = dir.join("a.toml");
    let b = dir.join("b.toml");
    std::fs::write(&a, &text).expect("write a");
    std::fs::write(&b, text.replacen("name = \"S1\"", "name = \"S1-copy\"", 1)).expect("write b");
    let out = dir.join("results");
    let run = Command::new(bin())
        .args([
            "bench",
            "--runs",
            "1",
            "--quiet",
            "--methods",
            "tree",
            "--scenarios",
        ])
        .arg(format!("{},{}", a.display(), b.display()))
        .arg("--out")
        .arg(&out)
        .output()
        .expect("run arbornav");
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    let table = std::fs::read_to_string(out.join("table.csv")).expect("table.csv");
    assert!(table.contains("S1-copy"), "{table}");
    let _ = std::fs::remove_dir_all(&dir);
}
