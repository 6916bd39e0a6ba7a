//! The reference search on hand-built models of the paper's four scenarios (ground truth, full
//! information; see `common/scenes.rs` for how they relate to the shipped scenario files).

mod common;

use arbornav_core::{ObjectId, Primitive};
use arbornav_rules::{SceneModel, SearchLimits, shortest_plans};
use common::scenes;

fn solve(m: &SceneModel) -> arbornav_rules::SearchResult {
    let r = shortest_plans(m, &ObjectId::new("platform"), &SearchLimits::default());
    assert!(r.complete, "expanded {}", r.expanded);
    for p in &r.plans {
        let mut w = m.clone();
        let mut cost_s = 0.0;
        for step in &p.primitives {
            let e = w
                .apply(step)
                .unwrap_or_else(|e| panic!("{} fails at {step}: {e}", p.key()));
            cost_s += e.duration_s;
        }
        // the search prices walks from distance fields, apply runs A*: the same grid costs
        assert!(
            (cost_s - p.cost_s).abs() < 1e-6,
            "{}: {cost_s} vs {}",
            p.key(),
            p.cost_s
        );
        assert!(w.goal_reached(&ObjectId::new("platform")), "{}", p.key());
    }
    r
}

fn first_push(p: &arbornav_rules::Plan) -> Option<&str> {
    p.primitives.iter().find_map(|s| match s {
        Primitive::PushTo { object, .. } => Some(object.as_str()),
        _ => None,
    })
}

#[test]
fn s1_pushes_the_red_box_beside_the_platform() {
    let r = solve(&scenes::s1());
    let best = &r.plans[0];
    assert_eq!(best.len(), 3, "{}", best.key());
    assert!(
        r.plans.iter().all(|p| first_push(p) != Some("blue_box")),
        "the blue box is immovable"
    );
}

#[test]
fn s2_walks_to_the_green_box() {
    let r = solve(&scenes::s2());
    assert_eq!(
        r.plans[0].key(),
        "walk_to beside green_box (west side) ; climb_onto green_box ; climb_onto platform",
        "{:?}",
        r.plans.iter().map(|p| p.key()).collect::<Vec<_>>()
    );
}

#[test]
fn s3_clears_the_passage_then_uses_the_green_box() {
    let r = solve(&scenes::s3());
    let best = &r.plans[0];
    assert_eq!(best.len(), 4, "{}", best.key());
    assert!(
        matches!(first_push(best), Some("purple_box" | "orange_box")),
        "{}",
        best.key()
    );
    assert!(
        best.key()
            .ends_with("climb_onto green_box ; climb_onto platform"),
        "{}",
        best.key()
    );
}

#[test]
fn s4_clears_the_corridor_and_brings_the_green_box() {
    let r = solve(&scenes::s4());
    let best = &r.plans[0];
    assert_eq!(best.len(), 4, "{}", best.key());
    assert!(
        best.key().starts_with("push_to brown_box"),
        "{}",
        best.key()
    );
    assert!(best.key().contains("push_to green_box"), "{}", best.key());
}

#[test]
fn belief_searches_with_unknown_movability_stay_quick_and_complete() {
    for (name, m) in [
        ("s1", scenes::s1()),
        ("s2", scenes::s2()),
        ("s3", scenes::s3()),
        ("s4", scenes::s4()),
    ] {
        let m = scenes::as_belief(m);
        let r = shortest_plans(&m, &ObjectId::new("platform"), &SearchLimits::quick());
        assert!(
            !r.plans.is_empty(),
            "{name}: no plan, expanded {}",
            r.expanded
        );
        assert!(r.complete, "{name}: expanded {}", r.expanded);
    }
}

#[test]
fn s1_with_both_corridors_closed_is_proven_impossible_at_once() {
    // both corridor boxes immovable; a movable box to play with on the robot's side
    let mut m = scenes::s1();
    for o in &mut m.objects {
        if o.id.as_str() == "red_box" {
            o.movable = false;
        }
    }
    m.objects.push(scenes::cube("toy_box", 2.0, 2.0, 0.2, true));
    m.objects.sort_by(|a, b| a.id.cmp(&b.id));
    let r = shortest_plans(&m, &ObjectId::new("platform"), &SearchLimits::default());
    assert!(r.complete && r.plans.is_empty(), "{r:?}");
    assert!(
        r.expanded < 20,
        "the relaxation proves it without searching: expanded {}",
        r.expanded
    );
}
