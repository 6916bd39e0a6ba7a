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

/// A scene of the committed suite (`assets/suites/standard/`).
fn suite_scene(file: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/suites/standard")
        .join(file);
    Scenario::from_path(&path).unwrap()
}

/// Successes of the full method over seeds 0..10, and every episode's steps.
async fn successes(s: &Scenario) -> (u32, Vec<Vec<(Primitive, Option<FailureReason>)>>) {
    let mut ok = 0;
    let mut all = Vec::new();
    for seed in 0..10 {
        let (summary, executed) = run(s, seed).await;
        ok += u32::from(summary.success);
        all.push(executed);
    }
    (ok, all)
}

/// Exploration that does not walk back and forth: the box the stair needs stands behind the platform, and
/// each walk around it must show something new. Before, the robot walked between two sides of the platform
/// whose views it had already seen (the tree takes the quickest plan it is offered, and the quickest walk
/// showed nothing) until the budget ran out.
#[tokio::test]
async fn exploring_never_walks_back_to_a_view_already_seen() {
    let (ok, episodes) = successes(&suite_scene("l1-s2026-008.toml")).await;
    for executed in &episodes {
        let walks: Vec<String> = executed
            .iter()
            .filter(|(p, _)| matches!(p, Primitive::WalkTo { .. }))
            .map(|(p, _)| p.key())
            .collect();
        assert!(
            !walks.windows(3).any(|w| w[0] == w[2] && w[0] != w[1]),
            "back and forth between two places: {executed:?}"
        );
    }
    assert!(ok >= 9, "{ok}/10 episodes reached the goal");
}

/// Class 4 for walks: the robot starts behind a barrier whose far end it has not seen, and the only gap is
/// closed by a box. A walk past the barrier finds no path; what closed the way (the unseen end of the
/// barrier) is met, so the next plan pushes the box out of the gap instead of trying one unreachable point
/// after another (before: every episode gave up after a few failed walks, or a failed walk left no other
/// plan at all).
#[tokio::test]
async fn a_walk_that_finds_no_path_meets_the_unseen_wall_that_closed_it() {
    let (ok, episodes) = successes(&suite_scene("l2-s2026-013.toml")).await;
    for executed in &episodes {
        let unreachable = executed
            .iter()
            .filter(|(_, f)| *f == Some(FailureReason::Unreachable))
            .count();
        assert!(
            unreachable <= 1,
            "{unreachable} walks found no path: {executed:?}"
        );
    }
    // Steps lost to walks into what was not seen yet (the platform itself, behind the barrier) still cost
    // some episodes their budget.
    assert!(ok >= 5, "{ok}/10 episodes reached the goal");
}

/// The goal is hidden behind a barrier as high as the robot's eye, and the barrier's one gap is closed by a
/// box: nothing towards the middle of the area can be reached. Exploring clears the way first (one push,
/// then the walk); before, the proposer found no plan at all and the episode ended before its first step.
#[tokio::test]
async fn an_unseen_goal_behind_a_closed_gap_is_reached_by_clearing_the_gap() {
    let (ok, episodes) = successes(&suite_scene("l3-s2026-024.toml")).await;
    for executed in &episodes {
        assert!(!executed.is_empty(), "gave up before the first step");
    }
    assert!(ok >= 9, "{ok}/10 episodes reached the goal");
}

/// The offline proposer offers plans in the form the tree holds them (metric targets on the 5 cm grid):
/// in a 100-box field, a look point 2 cm off the grid rounded into an obstacle's clearance, the evaluator
/// rated the plan not executable, and the same plan was offered at every proposal until the episode gave
/// up after 3 primitives (`l5-s2026-037`, seed 1). Since a perfect-controller walk that an unseen object
/// closes walks up to it, this episode has one primitive left when nothing it could do in one step shows
/// anything (a clearing plan is a push and a walk): giving up then loses nothing, giving up earlier does.
#[tokio::test]
async fn proposals_are_offered_as_the_tree_holds_them() {
    let (summary, executed) = run(&suite_scene("l5-s2026-037.toml"), 1).await;
    assert!(
        !matches!(
            summary.end_reason,
            arbornav::planner::EndReason::GaveUp { .. }
        ) || executed.len() >= 9,
        "{}: {executed:?}",
        summary.end_reason
    );
    assert!(executed.len() > 3, "{executed:?}");
    for (p, _) in &executed {
        assert_eq!(*p, p.normalized(), "{p} is not on the target grid");
    }
}

/// A look may end in an unseen cell. The robot starts north of a barrier with two gaps, facing east; the
/// platform and the box its stair needs lie south of the barrier, outside the field of view, and the walks
/// that would face them end beyond a gap, in cells not yet seen. While looks kept to cells already seen
/// the robot walked to and fro north of the barrier (0 of 10 episodes reached the goal, all out of steps);
/// now the first walk goes through the gap to (2.5, 3.5) and faces both.
#[tokio::test]
async fn a_look_may_end_in_what_has_not_been_seen() {
    let (ok, episodes) = successes(&suite_scene("l2-s2026-000.toml")).await;
    assert!(ok >= 9, "{ok}/10 episodes reached the goal: {episodes:?}");
}

/// A gap closed by a box must be cleared far enough to walk round the box: the robot starts west of a
/// 1.7 m thick barrier whose one gap holds a box it cannot see from the start
/// (`tests/scenes/box-in-the-gap.toml`).
/// A push of one or two box lengths (the search's candidates) leaves the box across the gap's mouth, so
/// after meeting it the proposer found nothing and the robot walked to and fro where it had already looked
/// (0 of 10). Now a push of up to four box lengths, then the walk out, is tried once nothing reachable
/// would show anything new.
#[tokio::test]
async fn a_box_in_a_long_gap_is_pushed_out_far_enough_to_walk_round() {
    let s = scene("box-in-the-gap.toml");
    let mut ok = 0;
    for seed in 0..10 {
        let (summary, executed) = run(&s, seed).await;
        ok += u32::from(summary.success);
        assert!(
            executed
                .iter()
                .any(|(p, f)| f.is_none() && p.objects().iter().any(|o| o.as_str() == "plug")),
            "seed {seed}: the plug was never pushed: {executed:?}"
        );
    }
    assert!(ok >= 9, "{ok}/10 episodes reached the goal");
}

/// The box that closes the gap need not be the nearest: in `l4-s2026-027` it stands 4 m from the robot, in
/// the one gap of a barrier, while a box 2 m away could be pushed beside each of six others. The clearing
/// pushes were the 12 nearest candidates, all of that nearer box, so none opened the gap and the planner
/// gave up after three walks in every seed; now each of the three nearest boxes is also tried straight
/// along the axes. And a walk through a gap a push has opened was not found when the points nearest the
/// middle of the area were all banned or too close to a wall (`l4-s2026-036`: the planner gave up after
/// two primitives); such points no longer use up the walk's tries.
#[tokio::test]
async fn the_box_in_the_gap_is_found_among_nearer_ones_and_the_walk_through_it_is_offered() {
    let s = suite_scene("l4-s2026-027.toml");
    for seed in 0..3 {
        let (summary, executed) = run(&s, seed).await;
        assert!(
            summary.success,
            "seed {seed}: {}: {executed:?}",
            summary.end_reason
        );
    }
    let (summary, executed) = run(&suite_scene("l4-s2026-036.toml"), 0).await;
    assert!(
        !matches!(
            summary.end_reason,
            arbornav::planner::EndReason::GaveUp { .. }
        ),
        "{}: {executed:?}",
        summary.end_reason
    );
}

/// Once the goal is seen, a walk beside it has no first place over the looks elsewhere. In `l3-s2026-014`
/// the robot walks beside the platform first; beside the goal it looked at an uncertain box from closer,
/// and away from the goal a walk back beside it came first as long as it promised a cell or two there: the
/// robot shuttled platform, box, platform, box … until its ten primitives ran out (0 of 10 episodes). Now
/// those walks are rated with the rest by what they reveal per second.
#[tokio::test]
async fn exploring_does_not_shuttle_between_the_goal_and_a_box() {
    let (ok, episodes) = successes(&suite_scene("l3-s2026-014.toml")).await;
    for executed in &episodes {
        let beside_goal = |p: &Primitive| {
            matches!(p, Primitive::WalkTo { target: arbornav_core::Target::Beside { object, .. } }
                if object.as_str() == "platform")
        };
        let beside_box = |p: &Primitive| {
            matches!(p, Primitive::WalkTo { target: arbornav_core::Target::Beside { object, .. } }
                if object.as_str() != "platform")
        };
        assert!(
            !executed
                .windows(3)
                .any(|w| beside_goal(&w[0].0) && beside_box(&w[1].0) && beside_goal(&w[2].0)),
            "goal, box, goal: {executed:?}"
        );
    }
    assert!(ok >= 9, "{ok}/10 episodes reached the goal");
}
