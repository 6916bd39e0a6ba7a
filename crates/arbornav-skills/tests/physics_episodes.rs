//! The physics executor: the full method with the offline backend reaches the platform of S1-S4 with the
//! trained policies in Rapier, and pushing S1's immovable blue box fails with the right reason in time.

use arbornav_core::{Environment, FailureReason, Primitive, SkillOutcome, Target};
use arbornav_planner::{EpisodeEvent, Method, OfflineModel, Planner, VecSink};
use arbornav_sim::Scenario;
use arbornav_skills::{PhysicsEnv, PolicyController, PolicySet};
use arbornav_trace::witness;
use std::sync::Arc;

fn policies() -> Arc<PolicySet> {
    PolicySet::builtin().expect("committed policies load")
}

async fn full_method(name: &str, seed: u64) -> (bool, Vec<(Primitive, SkillOutcome)>, usize) {
    let scenario = Scenario::builtin(name).expect("builtin");
    let mut env = PhysicsEnv::with_controller(&scenario, seed, PolicyController::new(policies()));
    let planner = Planner::builder()
        .method(Method::Tree)
        .model(Arc::new(OfflineModel::new()))
        .seed(seed)
        .build()
        .expect("planner");
    let mut events = VecSink::default();
    // The planner never sees ground truth: the witness adds the executor's motion to its events.
    let (mut witnessed, mut sink) = witness(&mut env, &mut events);
    let summary = planner
        .run_episode(&mut witnessed, &mut sink)
        .await
        .expect("episode runs");
    let mut executed = Vec::new();
    let mut frames = 0;
    for e in &events.0 {
        match &e.event {
            EpisodeEvent::Executed {
                primitive, outcome, ..
            } => executed.push((primitive.clone(), outcome.clone())),
            EpisodeEvent::Motion { frames: f, .. } => frames += f.len(),
            _ => {}
        }
    }
    (summary.success && env.goal_reached(), executed, frames)
}

fn show(executed: &[(Primitive, SkillOutcome)]) -> String {
    executed
        .iter()
        .map(|(p, o)| match o.failure {
            None => format!("{p} ok ({:.1} s)", o.duration_s),
            Some(f) => format!("{p} FAILED {f}: {}", o.detail),
        })
        .collect::<Vec<_>>()
        .join("\n  ")
}

async fn check(name: &str) {
    let (success, executed, frames) = full_method(name, 0).await;
    assert!(
        success,
        "{name}: the full method did not reach the platform:\n  {}",
        show(&executed)
    );
    let sim_s: f64 = executed.iter().map(|(_, o)| o.duration_s).sum();
    // Motion frames at 50 Hz over every primitive's run.
    assert!(
        frames as f64 >= 30.0 * sim_s,
        "{name}: {frames} frames for {sim_s:.1} s of motion"
    );
    eprintln!(
        "{name}: {} primitives, {sim_s:.1} s simulated\n  {}",
        executed.len(),
        show(&executed)
    );
}

#[tokio::test]
async fn full_method_reaches_the_platform_of_s1_in_physics() {
    check("S1").await;
}

#[tokio::test]
async fn full_method_reaches_the_platform_of_s2_in_physics() {
    check("S2").await;
}

#[tokio::test]
async fn full_method_reaches_the_platform_of_s3_in_physics() {
    check("S3").await;
}

#[tokio::test]
async fn full_method_reaches_the_platform_of_s4_in_physics() {
    check("S4").await;
}

#[test]
fn pushing_the_immovable_blue_box_of_s1_fails_as_immovable_in_time() {
    let scenario = Scenario::builtin("S1").expect("builtin");
    let mut env = PhysicsEnv::with_controller(&scenario, 0, PolicyController::new(policies()));
    env.observe();
    let blue = env
        .world()
        .object(&"blue_box".into())
        .expect("blue")
        .position_m;
    let out = env.execute(&Primitive::push_to(
        "blue_box",
        Target::point(blue.x + 1.2, blue.y),
    ));
    assert_eq!(out.failure, Some(FailureReason::Immovable), "{out:?}");
    assert!(
        out.detail.contains("blue_box") && out.detail.contains("immovable"),
        "{}",
        out.detail
    );
    // The walk to the box's west side (about 3.5 m) plus the 2 s pushing window, well inside the
    // push timeout; the box has not moved.
    assert!(out.duration_s < 25.0, "took {} s", out.duration_s);
    let after = env
        .world()
        .object(&"blue_box".into())
        .expect("blue")
        .position_m;
    assert!(after.distance(blue) < 1e-6);
    let obs = env.observe();
    assert_eq!(
        obs.object(&"blue_box".into()).map(|o| o.movable),
        Some(arbornav_core::Movability::Immovable)
    );
}

/// A walk on the ground is not a push. In `l1-s2026-034` the first look walk ends where a box stands that
/// the robot has not seen (at (4.45, 2.35)): the body used to shove it 0.54 m south, and the walk beside it
/// that followed shoved it 1.2 m more, off the platform its stair needed. Now the walk stops once the box
/// has moved 0.15 m, fails `blocked`, and the box is met.
#[test]
fn a_walk_that_runs_into_a_box_stops_instead_of_shoving_it() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/suites/standard/l1-s2026-034.toml");
    let scenario = Scenario::from_path(&path).expect("suite scene");
    let mut env = PhysicsEnv::with_controller(
        &scenario,
        8412875994527556851,
        PolicyController::new(policies()),
    );
    let brown = arbornav_core::ObjectId::from("brown_box");
    assert!(
        env.observe().object(&brown).is_none(),
        "the box starts unseen"
    );
    let start = env.world().object(&brown).expect("box").position_m;
    let out = env.execute(&Primitive::walk_to(Target::point(4.5, 2.5)));
    assert_eq!(out.failure, Some(FailureReason::Blocked), "{out:?}");
    // The robot sees the box on its way (docs/perception.md, "Seeing on the way"), so the outcome names it;
    // the box stands on the walk's target, so no way round it is left and the body goes on into it.
    assert!(out.detail.contains("ran into brown_box"), "{}", out.detail);
    let moved = env
        .world()
        .object(&brown)
        .expect("box")
        .position_m
        .distance(start);
    assert!(moved < 0.2, "the walk shoved the box {moved:.2} m");
    assert!(env.observe().object(&brown).is_some(), "the box is known");
}

/// A box climbed from the ground is climbed towards what stands beside it, and the climb ends in the middle
/// of its top. In `l1-s2026-030` purple_box (7 kg) is pushed east to beside the platform's north side, which
/// leaves the robot west of it: climbed from there, the body shoved it 2.7 m east, off the feasible area, and
/// the stair was gone. Now the robot walks round to its north side and climbs south, pressing it against the
/// platform, and ends where the plan's next climb starts from.
#[test]
fn a_box_beside_the_platform_is_climbed_towards_it_and_stays_put() {
    use arbornav_core::{ObjectId, Side};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/suites/standard/l1-s2026-030.toml");
    let scenario = Scenario::from_path(&path).expect("suite scene");
    let mut env = PhysicsEnv::with_controller(
        &scenario,
        10893243903146423531,
        PolicyController::new(policies()),
    );
    let purple = ObjectId::from("purple_box");
    let platform = ObjectId::from("platform");
    // The episode's first step: a look walk through the gap (stuck short of it) shows the platform.
    let _ = env.observe();
    let _ = env.execute(&Primitive::walk_to(Target::point(4.5, 2.5)));
    assert!(
        env.observe().object(&platform).is_some(),
        "the platform is seen"
    );
    let out = env.execute(&Primitive::push_to(
        purple.clone(),
        Target::beside(platform.clone(), Side::North),
    ));
    assert_eq!(out.failure, None, "{out:?}");
    let pushed = env.world().object(&purple).expect("box").position_m;
    let robot = env.world().robot().position_m.xy();
    assert!(
        robot.x < pushed.x - 0.5,
        "the push leaves the robot west of the box: {robot:?}, box {pushed:?}"
    );
    let out = env.execute(&Primitive::climb_onto(purple.clone()));
    assert_eq!(out.failure, None, "{out:?}");
    let box_now = env.world().object(&purple).expect("box").position_m;
    let moved = box_now.distance(pushed);
    assert!(moved < 0.3, "the climb shoved the box {moved:.2} m");
    // At most pressed against the platform: nearer it than before, not away from it.
    let gap = |at: arbornav_core::Vec2| {
        let p = env.world().object(&platform).expect("platform").footprint();
        let b = env.world().object(&purple).expect("box").footprint();
        let d = at - b.center();
        arbornav_core::Rect {
            min: b.min + d,
            max: b.max + d,
        }
        .gap(&p)
    };
    assert!(
        gap(box_now) <= gap(pushed) + 0.02,
        "the box moved away from the platform: {:.2} m → {:.2} m",
        gap(pushed),
        gap(box_now)
    );
    let r = env.world().robot();
    assert_eq!(r.standing_on.as_ref(), Some(&purple));
    let off = r.position_m.xy().distance(box_now);
    assert!(
        off <= 0.15,
        "the climb ended {off:.2} m from the middle of the top"
    );
    let out = env.execute(&Primitive::climb_onto(platform.clone()));
    assert_eq!(out.failure, None, "{out:?}");
}

/// A walk that stalls near its end finishes it. In `l3-s2026-032` (seed 2710247009873068655) the first look
/// walk ends south of a screen, and the second, to (9.50, 5.50) north of it, went round the screen's end and
/// held still 0.39 m short, its heading 0.7 rad off the way to the end: `stuck`, and three more walks of the
/// episode stuck so. Now a walk stalled within 0.6 m of its end, with a straight way there, finishes under a
/// plain controller.
#[test]
fn a_walk_that_stalls_near_its_end_finishes_it() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/suites/standard/l3-s2026-032.toml");
    let scenario = Scenario::from_path(&path).expect("suite scene");
    let mut env = PhysicsEnv::with_controller(
        &scenario,
        2710247009873068655,
        PolicyController::new(policies()),
    );
    env.observe();
    let first = env.execute(&Primitive::walk_to(Target::point(9.5, 4.5)));
    assert_eq!(first.failure, None, "{first:?}");
    env.observe();
    let out = env.execute(&Primitive::walk_to(Target::point(9.5, 5.5)));
    assert_eq!(out.failure, None, "{out:?}");
    let at = env.world().robot().position_m.xy();
    assert!(
        at.distance(arbornav_core::Vec2::new(9.5, 5.5)) <= 0.25,
        "ended at {at:?}"
    );
}
