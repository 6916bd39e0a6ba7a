//! `arbornav replay` on recordings that are complete, cut inside their index, cut inside their data,
//! damaged, or not files at all: what it says and its exit status. And the flags the shipped pricing
//! table tells users about exist.
#![allow(clippy::unwrap_used)]

use arbornav::PlannerOptions;
use arbornav::llm::Pricing;
use arbornav::planner::{Method, OfflineModel};
use arbornav::sim::Scenario;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;

fn arbornav(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_arbornav"))
        .args(args)
        .output()
        .unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn scratch(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("arbornav-cli-replay-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

async fn record(path: &Path) {
    let opts = PlannerOptions::with_pricing(Pricing::embedded().unwrap());
    arbornav::run_episode(
        &Scenario::builtin("S1").unwrap(),
        Method::Tree,
        5,
        Arc::new(OfflineModel::new()),
        &opts,
        &arbornav::Executor::Perfect,
        Some(path),
    )
    .await
    .unwrap();
}

#[tokio::test]
async fn replay_tells_complete_index_cut_truncated_and_corrupt_files_apart() {
    let dir = scratch("integrity");
    let full = dir.join("full.mcap");
    record(&full).await;
    let bytes = std::fs::read(&full).unwrap();
    let write = |name: &str, data: &[u8]| {
        let p = dir.join(name);
        std::fs::write(&p, data).unwrap();
        p.to_str().unwrap().to_owned()
    };

    let o = arbornav(&["replay", full.to_str().unwrap(), "--rerun"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("all decisions reproduce"), "{}", text(&o));

    // Missing its last byte, and cut inside the footer: every message is there, a rerun works.
    for cut in [1, 20] {
        let p = write("index.mcap", &bytes[..bytes.len() - cut]);
        let o = arbornav(&["replay", &p, "--rerun"]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(0), "{t}");
        assert!(
            t.contains("index is incomplete") && !t.contains("truncated"),
            "{t}"
        );
        assert!(t.contains("all decisions reproduce"), "{t}");
    }

    // Cut inside the data: truncated (exit 3); a rerun is refused.
    let p = write("cut.mcap", &bytes[..bytes.len() / 2]);
    let o = arbornav(&["replay", &p]);
    assert_eq!(o.status.code(), Some(3), "{}", text(&o));
    assert!(text(&o).contains("truncated"), "{}", text(&o));
    let o = arbornav(&["replay", &p, "--rerun"]);
    assert!(!o.status.success(), "{}", text(&o));

    // One damaged byte in the middle of the file: corrupt (exit 4), not truncated.
    let mut damaged = bytes.clone();
    let middle = damaged.len() / 2;
    for b in &mut damaged[middle..middle + 16] {
        *b ^= 0xa5;
    }
    let p = write("corrupt.mcap", &damaged);
    let o = arbornav(&["replay", &p]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(4), "{t}");
    assert!(t.contains("corrupt") && !t.contains("truncated"), "{t}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn replay_of_a_folder_says_why_once() {
    let dir = scratch("folder");
    let o = arbornav(&["replay", dir.to_str().unwrap()]);
    let t = text(&o);
    assert!(!o.status.success(), "{t}");
    assert_eq!(t.matches("Is a directory").count(), 1, "{t}");
    assert_eq!(t.matches("cannot read").count(), 1, "{t}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_flag_the_pricing_table_names_exists() {
    let help = text(&arbornav(&["bench", "--help"]));
    let table = arbornav::llm::DEFAULT_PRICING_TOML;
    let mut flags = Vec::new();
    for (i, _) in table.match_indices("--") {
        let name: String = table[i + 2..]
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '-')
            .collect();
        if !name.is_empty() {
            flags.push(format!("--{name}"));
        }
    }
    assert!(!flags.is_empty());
    for flag in flags {
        assert!(
            help.contains(&format!("{flag} ")) || help.contains(&format!("{flag}\n")),
            "assets/pricing.toml names {flag}, which `arbornav bench` does not have"
        );
    }
}
