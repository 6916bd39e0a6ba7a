//! Each committed policy does its skill in at least 90 % of 50 randomized trials (scenes, start poses,
//! box sizes, masses and frictions drawn with seeds the training did not use).

use arbornav_core::SkillKind;
use arbornav_skills::{PolicySet, train::evaluate};
use std::path::Path;

fn check(skill: SkillKind) {
    let set = PolicySet::load_dir(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../policies"))
        .expect("committed policies load");
    let (ok, n) = evaluate(set.get(skill), 50, 0xA5B0_2026).expect("evaluation runs");
    eprintln!("{}: {ok}/{n}", skill.as_str());
    assert!(
        ok * 10 >= n * 9,
        "{}: {ok}/{n} successes, below 90 %",
        skill.as_str()
    );
}

#[test]
fn walk_to_succeeds_in_90_percent_of_50_trials() {
    check(SkillKind::WalkTo);
}

#[test]
fn push_to_succeeds_in_90_percent_of_50_trials() {
    check(SkillKind::PushTo);
}

#[test]
fn climb_onto_succeeds_in_90_percent_of_50_trials() {
    check(SkillKind::ClimbOnto);
}
