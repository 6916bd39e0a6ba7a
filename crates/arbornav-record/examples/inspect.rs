//! Prints what a recording holds: metadata, per-topic counts and the timeline.
//!
//! `cargo run -p arbornav-record --example inspect -- FILE.mcap`

use arbornav_record::read_episode;
use std::process::ExitCode;

fn main() -> ExitCode {
    let Some(path) = std::env::args_os().nth(1) else {
        eprintln!("usage: inspect FILE.mcap");
        return ExitCode::from(2);
    };
    let episode = match read_episode(&path) {
        Ok(e) => e,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::FAILURE;
        }
    };
    let m = &episode.meta;
    println!(
        "{} · {} · seed {} · {} / {} · versions {:?}{}",
        m.scenario,
        m.method,
        m.seed,
        m.backend,
        m.model,
        m.versions,
        if episode.truncated {
            " · TRUNCATED"
        } else {
            ""
        }
    );
    for (topic, n) in &episode.message_counts {
        println!("  {topic:<14} {n:>5}");
    }
    println!(
        "{} LLM call(s), {} primitive(s), {} replay pair(s)",
        episode.llm_calls.len(),
        episode.primitives.len(),
        episode.replay_pairs().len()
    );
    for line in episode.timeline() {
        println!("{line}");
    }
    ExitCode::SUCCESS
}
