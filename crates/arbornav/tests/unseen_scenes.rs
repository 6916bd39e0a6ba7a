//! Scenes written apart from S1–S4 (`tests/scenes/`), each a failure class of issue 11, run with the full
//! method and the offline backend through the perfect controller.

#![allow(clippy::unwrap_used)]

use arbornav_core::{FailureReason, Primitive};
use arbornav_planner::{EpisodeEvent, EpisodeSummary, Method, OfflineModel, Planner, VecSink};
use arbornav_sim::{PerfectEnv, Scenario};
use std::path::Path;
use std::sync::Arc;

fn scene(name: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/scenes")
        .join(name);
    Scenario::from_path(&path).unwrap()
}

async fn run(
    scenario: &Scenario,
    seed: u64,
) -> (EpisodeSummary, Vec<(Primitive, Option<FailureReason>)>) {
    let mut env = PerfectEnv::new(scenario, seed);
    let planner = Planner::builder()
        .method(Method::Tree)
        .model(Arc::new(OfflineModel::new()))
        .seed(seed)
        .build()
        .unwrap();
    let mut sink = VecSink::default();
    let summary = planner.run_episode(&mut env, &mut sink).await.unwrap();
    let executed = sink
        .0
        .iter()
        .filter_map(|e| match &e.event {
            EpisodeEvent::Executed {
                primitive, outcome, ..
            } => Some((primitive.clone(), outcome.failure)),
            _ => None,
        })
        .collect();
    (summary, executed)
}

/// Class 1: the usable box stands behind the robot, the boxes in view are immovable. The robot must turn
/// its view there (a walk that ends facing the unseen part of the area) instead of circling the platform.
/// Class 3 on the same scene: a box found immovable is never pushed again, from wherever the robot stands.
#[tokio::test]
async fn a_box_behind_the_robot_is_found_and_immovable_boxes_are_not_pushed_twice() {
    let s = scene("box-behind-the-robot.toml");
    let mut successes = 0;
    for seed in 0..10 {
        let (summary, executed) = run(&s, seed).await;
        successes += u32::from(summary.success);
        let mut immovable: Vec<&arbornav_core::ObjectId> = Vec::new();
        for (p, failure) in &executed {
            if let Primitive::PushTo { object, .. } = p {
                assert!(
                    !immovable.contains(&object),
                    "seed {seed}: {object} pushed again after it proved immovable: {executed:?}"
                );
                if *failure == Some(FailureReason::Immovable) {
                    immovable.push(object);
                }
            }
        }
    }
    assert!(successes >= 9, "{successes}/10 episodes reached the goal");
}

/// Class 2: a box that looked like a stair from afar is revised to too low after it was pushed beside the
/// platform. The whole branch that needed it goes, not only its last climb: the robot never climbs the low
/// box to be stranded there.
#[tokio::test]
async fn a_revised_stair_prunes_its_whole_branch() {
    let s = scene("low-box-looks-high.toml");
    let mut successes = 0;
    for seed in 0..10 {
        let (summary, executed) = run(&s, seed).await;
        successes += u32::from(summary.success);
        assert!(
            summary.success
                || !executed.iter().any(
                    |(p, f)| matches!(p, Primitive::ClimbOnto { object } if object.as_str() == "teal_box")
                        && f.is_none()
                ),
            "seed {seed}: stranded on the low box: {executed:?}"
        );
    }
    assert!(successes >= 9, "{successes}/10 episodes reached the goal");
}
