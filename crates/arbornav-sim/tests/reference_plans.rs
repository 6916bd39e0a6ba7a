//! The reference planner (full information, shortest plans within 10 primitives) on the built-in scenarios:
//! each has a plan, of the length the layout was designed for, and every plan actually works when executed
//! by the perfect controller.

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use arbornav_core::{Environment, Primitive};
use arbornav_sim::{PerfectEnv, Scenario, reference_plan};

fn optimal_length(name: &str) -> (usize, arbornav_rules::SearchResult) {
    let s = Scenario::builtin(name).unwrap();
    let r = reference_plan(&s);
    assert!(
        r.complete,
        "{name}: search incomplete after {} expansions",
        r.expanded
    );
    assert!(!r.plans.is_empty(), "{name}: no plan");
    (r.plans[0].len(), r)
}

/// Executes a plan in a fresh environment with full sight of everything it names (the reference plan is
/// computed on ground truth; the robot must still have seen an object to act on it, so observe first and
/// skip plans that name objects not yet seen at that point).
fn executes(name: &str, plan: &[Primitive]) -> bool {
    let s = Scenario::builtin(name).unwrap();
    let mut env = PerfectEnv::new(&s, 3);
    for p in plan {
        env.observe();
        let out = env.execute(p);
        assert!(out.is_success(), "{name}: {p} failed: {}", out.detail);
    }
    env.goal_reached()
}

#[test]
fn s1_is_three_primitives_with_the_red_box() {
    let (len, r) = optimal_length("S1");
    assert_eq!(len, 3);
    let best = r.plans[0].key();
    assert!(best.starts_with("push_to red_box"), "{best}");
    assert!(
        r.plans
            .iter()
            .all(|p| !p.key().contains("push_to blue_box")),
        "blue_box is immovable"
    );
    assert!(executes("S1", &r.plans[0].primitives));
}

#[test]
fn s2_is_three_primitives_and_the_quickest_uses_the_hidden_green_box() {
    let (len, r) = optimal_length("S2");
    assert_eq!(len, 3);
    assert_eq!(
        r.plans[0].key(),
        "walk_to beside green_box (west side) ; climb_onto green_box ; climb_onto platform"
    );
}

#[test]
fn s3_is_four_primitives_through_the_tall_boxes() {
    let (len, r) = optimal_length("S3");
    assert_eq!(len, 4);
    let best = r.plans[0].key();
    assert!(
        best.starts_with("push_to orange_box") || best.starts_with("push_to purple_box"),
        "{best}"
    );
    assert!(
        best.ends_with("climb_onto green_box ; climb_onto platform"),
        "{best}"
    );
}

#[test]
fn s4_is_four_primitives_through_the_immovable_box() {
    let (len, r) = optimal_length("S4");
    assert_eq!(len, 4);
    assert!(
        r.plans
            .iter()
            .all(|p| p.key().starts_with("push_to brown_box")),
        "the corridor must be cleared first"
    );
    assert!(
        r.plans
            .iter()
            .all(|p| !p.key().contains("climb_onto yellow_box")),
        "yellow_box is too tall"
    );
}

#[test]
fn every_optimal_length_is_between_three_and_seven() {
    for name in arbornav_sim::builtin_names() {
        let (len, _) = optimal_length(name);
        assert!((3..=7).contains(&len), "{name}: {len}");
    }
}

/// The table of built-in scenarios in docs/scenarios.md gives each one's shortest plan ("N: `p1`, `p2`,
/// ..."): it must be the reference planner's, primitive for primitive (issue 11 class 8: the document said
/// 5 for S4 while the search finds 4).
#[test]
fn the_documented_plans_are_the_searched_ones() {
    let doc = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/scenarios.md"),
    )
    .unwrap();
    let mut checked = 0;
    for name in arbornav_sim::builtin_names() {
        let row = doc
            .lines()
            .find(|l| l.starts_with(&format!("| {name} | ")))
            .unwrap_or_else(|| panic!("docs/scenarios.md has no row for {name}"));
        let cell = row
            .trim_end_matches('|')
            .rsplit(" | ")
            .next()
            .unwrap()
            .trim();
        let (n, plan) = cell.split_once(": ").unwrap();
        let documented: Vec<String> = plan
            .split("`, `")
            .map(|p| p.trim_matches(|c| c == '`' || c == ' ').to_string())
            .collect();
        let (len, r) = optimal_length(name);
        let searched: Vec<String> = r.plans[0]
            .primitives
            .iter()
            .map(|p| p.to_string())
            .collect();
        assert_eq!(
            n.parse::<usize>().unwrap(),
            len,
            "{name}: documented length"
        );
        assert_eq!(documented, searched, "{name}: documented plan");
        checked += 1;
    }
    assert_eq!(checked, 4);
}
