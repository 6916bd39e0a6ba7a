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

/// Physics, `l1-s2026-035`, the proposal after the fourth primitive: the push the rules had planned proved
/// impossible for the body (no room behind the box), every cell the robot can still see from somewhere has
/// been seen, and the stair that is left takes five primitives, which the proposer's usual 600 expansions do
/// not reach (777 do). The proposer searches longer and offers that stair; before, it offered walks beside
/// the platform, and the robot walked between its west and south sides until its primitives ran out.
#[test]
fn with_nothing_left_to_see_the_proposer_searches_longer() {
    let answer = OfflineModel::new()
        .answer(&request("l1-s2026-035-physics-proposer.json"))
        .unwrap();
    let plans = plans(&answer);
    assert!(!plans.is_empty(), "{answer}");
    for plan in &plans {
        assert_eq!(
            plan.last(),
            Some(&("climb_onto".to_owned(), "\"platform\"".to_owned())),
            "every plan reaches the platform: {answer}"
        );
        assert!(plan.len() <= 5, "{answer}");
    }
}
