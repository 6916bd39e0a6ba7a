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

/// The offline arborist's answer to the recorded request `name`, and the branches it adds (at least one),
/// each as [`plans`] shows a plan.
fn edited(name: &str) -> (Value, Vec<Vec<(String, String)>>) {
    let answer = OfflineModel::new().answer(&request(name)).unwrap();
    let branches = plans(&serde_json::json!({"plans": answer["add"]}));
    assert!(!branches.is_empty(), "{answer}");
    (answer, branches)
}

/// Perfect controller, `l4-s2026-035`, the edit after the first walk: fifteen objects are new and three
/// one-box stairs are equally short. Two of them leave the last rise at the limit on the estimates
/// (green_box_2 and red_box_3, 0.16 m, below a platform estimated 0.41 m), the third has two centimetres
/// to spare (blue_box_2, 0.18 m). All three were added, the tree took the quickest, green_box_2, and the
/// platform proved 0.42 m: the robot was stranded on the box in every run. Only the surest stair is added.
#[test]
fn of_equally_short_stairs_the_surest_is_added() {
    let (answer, branches) = edited("l4-s2026-035-perfect-arborist.json");
    for b in &branches {
        assert!(b.contains(&step("climb_onto", "blue_box_2")), "{answer}");
        for risky in ["green_box_2", "red_box_3"] {
            assert!(!b.contains(&step("climb_onto", risky)), "{answer}");
        }
    }
}

/// Perfect controller, `l2-s2026-011`, the edit after the first walk failed: blue_box (0.42 m on the
/// estimates) stands in the only gap, and every stair onto the 0.67 m platform climbs it, with a last rise
/// at the limit. The stairs with yellow_box_2 (0.17 m) below it have a second rise at the limit, those
/// with black_box (0.23 m) one well within it. All were added alike, the tree took a quicker one with
/// yellow_box_2, and its rise proved 0.26 m. Only stairs with black_box are added now.
#[test]
fn a_stair_with_one_rise_at_the_limit_beats_one_with_two() {
    let (answer, branches) = edited("l2-s2026-011-perfect-arborist.json");
    for b in &branches {
        assert!(b.contains(&step("climb_onto", "black_box")), "{answer}");
        assert!(!b.contains(&step("climb_onto", "yellow_box_2")), "{answer}");
    }
}

/// Perfect controller, `l3-s2026-015`, the fourth proposal: the goal is unseen behind a low barrier whose
/// only gap blue_box closes (0.30 m to the barrier on either side), 4 m from the robot; nothing the robot
/// can walk to shows anything new. The clearing pushes were those of the three boxes nearest the robot,
/// each followed by a walk towards the middle of the area, where the robot already stood: it pushed them to
/// and fro until its primitives ran out. The box that closes a passage is pushed first, and the walk after
/// it goes towards what is unseen.
#[test]
fn the_box_that_closes_the_only_gap_is_pushed_to_explore() {
    let (answer, plans) = proposed("l3-s2026-015-perfect-proposer.json");
    let push = step("push_to", "blue_box");
    assert!(plans.iter().all(|p| p.first() == Some(&push)), "{answer}");
}
