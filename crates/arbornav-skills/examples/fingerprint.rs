//! Prints the fingerprint of the current simulator for each skill (what training writes into each
//! sidecar, `training.simulator_fingerprint`).
//!
//! `cargo run --release -p arbornav-skills --example fingerprint`
use arbornav_core::SkillKind;

fn main() {
    for skill in SkillKind::ALL {
        match arbornav_skills::simulator_fingerprint(skill) {
            Ok(f) => println!("{} {f}", skill.as_str()),
            Err(e) => {
                eprintln!("fingerprint of {}: {e}", skill.as_str());
                std::process::exit(1);
            }
        }
    }
}
