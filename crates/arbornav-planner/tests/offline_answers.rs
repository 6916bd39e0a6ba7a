//! The offline backend's answers to requests recorded from real episodes (`tests/fixtures/`): what it proposes
//! from exactly the prompt a model saw.

#![allow(clippy::unwrap_used)]

use arbornav_llm::ChatRequest;
use arbornav_planner::OfflineModel;
use serde_json::Value;

fn request(name: &str) -> ChatRequest {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

/// The plans of a proposer answer, each as its steps' `skill` and `object` (or target).
fn plans(answer: &Value) -> Vec<Vec<(String, String)>> {
    answer["plans"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            p["steps"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| {
                    let what = s
                        .get("object")
                        .map_or_else(|| s["target"].to_string(), Value::to_string);
                    (s["skill"].as_str().unwrap().to_owned(), what)
                })
                .collect()
        })
        .collect()
}

/// The offline proposer's answer to the recorded request `name`, and its plans (at least one).
fn proposed(name: &str) -> (Value, Vec<Vec<(String, String)>>) {
    let answer = OfflineModel::new().answer(&request(name)).unwrap();
    let plans = plans(&answer);
    assert!(!plans.is_empty(), "{answer}");
    (answer, plans)
}

/// A step as [`plans`] shows it: the skill and the object's id in JSON.
fn step(skill: &str, object: &str) -> (String, String) {
    (skill.to_owned(), format!("\"{object}\""))
}

/// Physics, `l1-s2026-035`, the proposal after the fourth primitive: the push the rules had planned proved
/// impossible for the body (no room behind the box), every cell the robot can still see from somewhere has
/// been seen, and the stair that is left takes five primitives, which the proposer's usual 600 expansions do
/// not reach (777 do). The proposer searches longer and offers that stair; before, it offered walks beside
/// the platform, and the robot walked between its west and south sides until its primitives ran out.
#[test]
fn with_nothing_left_to_see_the_proposer_searches_longer() {
    let (answer, plans) = proposed("l1-s2026-035-physics-proposer.json");
    for plan in &plans {
        assert_eq!(
            plan.last(),
            Some(&step("climb_onto", "platform")),
            "{answer}"
        );
        assert!(plan.len() <= 5, "{answer}");
    }
}

/// Perfect controller, `l2-s2026-013`, the proposal after the sixth primitive: the only box that makes a
/// first step, green_box, is 0.25 m high, exactly the climb limit, and from 0.3 m away it was estimated
/// 0.26 m. The proposer plans with a centimetre's tolerance on the limit (the executor climbs on the real
/// heights) and offers the stair; before, it planned around the climb as impossible and walked to look at
/// places it had seen, until its primitives ran out.
#[test]
fn a_rise_estimated_just_over_the_limit_is_tried() {
    let (answer, plans) = proposed("l2-s2026-013-perfect-proposer.json");
    for plan in &plans {
        assert!(plan.contains(&step("climb_onto", "green_box")), "{answer}");
        assert_eq!(
            plan.last(),
            Some(&step("climb_onto", "platform")),
            "{answer}"
        );
    }
}

/// Perfect controller, `l2-s2026-011`, the proposal after the third primitive: blue_box stands in the only
/// gap of the barrier, and its push north was blocked at the target. A push that failed from here bars every
/// push of that box from here, so nothing was left to offer, and the planner gave up with seven primitives
/// left. With nothing to offer under every ban, the proposer offers what only the failure itself does not
/// bar: another push of blue_box.
#[test]
fn with_nothing_else_to_offer_a_box_whose_push_failed_is_pushed_elsewhere() {
    let (answer, plans) = proposed("l2-s2026-011-perfect-proposer.json");
    let push = step("push_to", "blue_box");
    assert!(plans.iter().all(|p| p.first() == Some(&push)), "{answer}");
    let failed = r#"{"type":"point","x":3.6,"y":6.8}"#;
    assert!(
        !answer.to_string().contains(failed),
        "the push that failed is not offered again: {answer}"
    );
}

/// Perfect controller, `l2-s2026-037`, the third proposal: every box the stair needs is in view, but the stair
/// takes three pushes (a low box out of the way, the step box lined up with a 0.8 m gap, then through it),
/// beyond the proposer's usual 600 expansions. Walks would still show unseen cells; the proposer searches
/// longer first and offers the stair; before, it walked to look around until its primitives ran out.
#[test]
fn a_search_cut_short_is_searched_longer_before_exploring() {
    let (answer, plans) = proposed("l2-s2026-037-perfect-proposer.json");
    for plan in &plans {
        assert_eq!(
            plan.last(),
            Some(&step("climb_onto", "platform")),
            "{answer}"
        );
    }
}
