//! The perfect controller: feasibility on ground truth, failures that change nothing, state set directly
//! and mirrored in the Rapier world.

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use arbornav_core::{Environment, FailureReason, ObjectId, Primitive, Side, Target, Vec3};
use arbornav_sim::{PerfectEnv, Scenario};
use arbornav_trace::GroundTruth;

fn id(s: &str) -> ObjectId {
    ObjectId::new(s)
}

/// An open room: the robot, a blue box (0.21 m) and the platform (0.40 m), nothing in between.
fn open_room() -> Scenario {
    Scenario::from_toml_str(
        r#"
name = "open"
instruction = "Climb onto the platform."
[bounds]
min = [0.0, 0.0]
max = [10.0, 6.0]
[goal]
object = "platform"
[robot]
start = { x = 1.0, y = 3.0, yaw_deg = 0.0 }
sensing_range_m = 10.0
[[objects]]
id = "blue_box"
kind = "box"
colour = "blue"
size_m = [0.6, 0.6, 0.21]
position_m = [4.0, 3.0]
[[objects]]
id = "platform"
kind = "platform"
colour = "white"
size_m = [2.0, 2.0, 0.40]
position_m = [8.0, 3.0]
"#,
        "open.toml",
    )
    .unwrap()
}

#[test]
fn s1_blue_box_is_immovable_and_the_failed_push_changes_nothing() {
    let s = Scenario::builtin("S1").unwrap();
    let mut env = PerfectEnv::new(&s, 0);
    env.observe();
    let before = env.snapshot().unwrap();
    let hash = env.world().state_hash();
    let out = env.execute(&Primitive::push_to("blue_box", Target::point(5.5, 5.0)));
    assert_eq!(
        out.failure,
        Some(FailureReason::Immovable),
        "{}",
        out.detail
    );
    let after = env.snapshot().unwrap();
    assert_eq!(before.bodies, after.bodies);
    assert_eq!(before.robot_center_m, after.robot_center_m);
    assert_eq!(hash, env.world().state_hash());
    assert!(out.duration_s > 0.0, "trying to push takes time");
    assert!((env.time_s() - out.duration_s).abs() < 1e-12);
    assert_eq!(env.executed(), 1);
}

#[test]
fn climbing_the_platform_from_the_ground_fails_and_a_box_then_the_platform_works() {
    let s = open_room();
    let mut env = PerfectEnv::new(&s, 0);
    env.observe();
    assert!(
        env.execute(&Primitive::walk_to(Target::beside("platform", Side::West)))
            .is_success()
    );
    let out = env.execute(&Primitive::climb_onto("platform"));
    assert_eq!(out.failure, Some(FailureReason::TooHigh), "{}", out.detail);
    assert!(!env.goal_reached());

    let mut env = PerfectEnv::new(&s, 0);
    env.observe();
    let out = env.execute(&Primitive::push_to(
        "blue_box",
        Target::beside("platform", Side::West),
    ));
    assert!(out.is_success(), "{}", out.detail);
    assert!(env.execute(&Primitive::climb_onto("blue_box")).is_success());
    assert_eq!(env.observe().robot.standing_on, Some(id("blue_box")));
    let out = env.execute(&Primitive::climb_onto("platform"));
    assert!(out.is_success(), "{}", out.detail);
    assert!(env.goal_reached());
    let r = env.observe().robot;
    assert!((r.position_m.z - 0.40).abs() < 1e-9);
    assert_eq!(env.executed(), 3);
}

#[test]
fn rapier_follows_the_ground_truth_after_every_primitive() {
    let s = open_room();
    let mut env = PerfectEnv::new(&s, 0);
    env.observe();
    let out = env.execute(&Primitive::push_to(
        "blue_box",
        Target::beside("platform", Side::West),
    ));
    assert!(out.is_success(), "{}", out.detail);
    let w = env.world();
    let truth = w.object(&id("blue_box")).unwrap().center_m();
    let rapier = w.rapier_center_m(&id("blue_box")).unwrap();
    assert!(
        (truth.x - rapier.x).abs() < 1e-5 && (truth.y - rapier.y).abs() < 1e-5,
        "{truth:?} {rapier:?}"
    );
    // Scene queries see the box where it now is (the BVH was refreshed), and no longer where it was.
    let hit = w.first_hit(Vec3::new(truth.x, 0.3, 0.1), Vec3::new(truth.x, 5.7, 0.1));
    assert_eq!(hit.and_then(|(h, _)| h.cloned()), Some(id("blue_box")));
    let old = w.first_hit(Vec3::new(4.0, 0.3, 0.1), Vec3::new(4.0, 5.7, 0.1));
    assert_eq!(old.and_then(|(h, _)| h.cloned()), None);
    // The robot's body too.
    env.execute(&Primitive::climb_onto("blue_box"));
    let robot = env.world().rapier_robot_center_m().unwrap();
    assert!((robot.z - (0.21 + 0.20)).abs() < 1e-5, "{robot:?}");
}

#[test]
fn unseen_objects_cannot_be_used_and_ground_truth_model_knows_everything() {
    let s = Scenario::builtin("S2").unwrap();
    let mut env = PerfectEnv::new(&s, 0);
    let o = env.observe();
    assert!(o.object(&id("green_box")).is_none());
    let out = env.execute(&Primitive::climb_onto("green_box"));
    assert_eq!(out.failure, Some(FailureReason::UnknownObject));
    let out = env.execute(&Primitive::climb_onto("no_such_box"));
    assert_eq!(out.failure, Some(FailureReason::UnknownObject));
    let m = env.ground_truth_model();
    assert_eq!(m.objects.len(), s.objects.len());
    assert!(m.object(&id("green_box")).is_some());
    assert_eq!(env.task().name, "S2");
    assert_eq!(env.task().max_primitives, 10);
}

#[test]
fn the_reference_plans_run_in_the_perfect_env() {
    // Where every object of the best plan is seen before it is used, the plan executes as computed.
    for name in ["S1", "S3", "S4"] {
        let s = Scenario::builtin(name).unwrap();
        let r = arbornav_sim::reference_plan(&s);
        let mut env = PerfectEnv::new(&s, 1);
        for p in &r.plans[0].primitives {
            env.observe();
            let out = env.execute(p);
            assert!(out.is_success(), "{name}: {p}: {}", out.detail);
        }
        assert!(env.goal_reached(), "{name}");
    }
}

#[test]
fn failure_messages_do_not_name_objects_the_robot_has_not_seen() {
    let s = Scenario::from_toml_str(
        r#"
name = "ghost"
instruction = "Climb onto the platform."
[bounds]
min = [0.0, 0.0]
max = [10.0, 6.0]
[goal]
object = "platform"
[robot]
start = { x = 1.0, y = 3.0, yaw_deg = 0.0 }
sensing_range_m = 10.0
[perception]
# What is tested is the outcome's wording for what the robot has not seen: not seeing on the way keeps
# the box unseen until the walk meets it.
sees_on_the_way = false
[[objects]]
id = "screen"
kind = "wall"
colour = "grey"
size_m = [0.2, 0.8, 1.0]
position_m = [3.1, 3.0]
[[objects]]
id = "ghost_box"
kind = "box"
colour = "green"
size_m = [0.6, 0.6, 0.20]
position_m = [5.0, 3.0]
[[objects]]
id = "platform"
kind = "platform"
colour = "white"
size_m = [2.0, 2.0, 0.40]
position_m = [8.0, 1.2]
"#,
        "ghost.toml",
    )
    .unwrap();
    let mut env = PerfectEnv::new(&s, 0);
    assert!(env.observe().object(&id("ghost_box")).is_none());
    let out = env.execute(&Primitive::walk_to(Target::point(5.0, 3.0)));
    assert_eq!(out.failure, Some(FailureReason::Blocked), "{}", out.detail);
    assert!(!out.detail.contains("ghost_box"), "{}", out.detail);
    assert!(out.detail.contains("an unseen obstacle"), "{}", out.detail);
}

#[test]
fn extreme_but_valid_scenarios_load_and_run() {
    let s = Scenario::from_toml_str(
        r##"
name = "extreme"
instruction = "Climb onto the platform."
[bounds]
min = [-50.0, -50.0]
max = [50.0, 50.0]
[goal]
object = "platform"
[robot]
start = { x = 0.0, y = 0.0, yaw_deg = 720.0 }
fov_deg = 360.0
sensing_range_m = 1000.0
[[objects]]
id = "speck"
kind = "box"
colour = "#e0b0ff" # mauve: since issue 11 (class 7) an unknown name is an error, a hex triplet is not
size_m = [0.01, 0.01, 0.01]
position_m = [1.0, 0.0]
[[objects]]
id = "platform"
kind = "platform"
colour = "white"
size_m = [100.0, 0.5, 0.40]
position_m = [0.0, 49.75]
"##,
        "extreme.toml",
    )
    .unwrap();
    let mut env = PerfectEnv::new(&s, u64::MAX);
    let o = env.observe();
    assert!(o.object(&id("speck")).is_some());
    assert!(o.object(&id("speck")).unwrap().size_m.z >= 0.01);
    let out = env.execute(&Primitive::climb_onto("platform"));
    assert!(!out.is_success());
    assert!(!s.describe().is_empty());
}

/// A robot that is stopped by an obstacle it had not seen has met it: the obstacle is named to the planner
/// only as "an unseen obstacle", and is in memory (reported as new) from the next observation on.
#[test]
fn the_unseen_obstacle_that_blocks_a_walk_is_met() {
    // A 1 m screen hides a green box that stands where the robot wants to go: beside the platform's west side.
    let s = Scenario::from_toml_str(
        r#"
name = "hidden"
instruction = "Climb onto the platform."
[bounds]
min = [0.0, 0.0]
max = [10.0, 6.0]
[goal]
object = "platform"
[robot]
start = { x = 1.0, y = 3.0, yaw_deg = 0.0 }
sensing_range_m = 10.0
[perception]
# Meeting an unseen box, alone: seeing on the way would show it before the walk meets it.
sees_on_the_way = false
[[objects]]
id = "screen"
kind = "wall"
colour = "grey"
size_m = [0.3, 1.0, 1.0]
position_m = [4.5, 3.0]
[[objects]]
id = "green_box"
kind = "box"
colour = "green"
size_m = [0.6, 0.6, 0.20]
position_m = [6.68, 3.0]
[[objects]]
id = "platform"
kind = "platform"
colour = "white"
size_m = [2.0, 2.0, 0.40]
position_m = [8.0, 3.0]
"#,
        "hidden.toml",
    )
    .unwrap();
    let mut env = PerfectEnv::new(&s, 2);
    let first = env.observe();
    assert!(
        first.object(&id("green_box")).is_none(),
        "green starts hidden"
    );
    assert!(
        first.object(&id("platform")).is_some(),
        "the platform is seen over the screen"
    );
    let walk = env.execute(&Primitive::walk_to(Target::beside("platform", Side::West)));
    assert_eq!(walk.failure, Some(FailureReason::Blocked), "{walk:?}");
    assert!(
        walk.detail.contains("an unseen obstacle") && !walk.detail.contains("green_box"),
        "{}",
        walk.detail
    );
    // The robot walked the way it believed free until the box was in its way, and stopped short of it
    // (it used to stay at the start, the primitive lost whole): from there it sees the box.
    let next = env.observe();
    assert_eq!(next.new_objects, vec![id("green_box")]);
    assert!(walk.detail.starts_with("walked "), "{}", walk.detail);
    let at = next.robot.position_m;
    assert!(at.x > 5.0 && at.x < 6.38 - 0.2, "stopped at {at:?}");
    assert!(walk.duration_s > 4.0 / 0.8 - 1e-9, "{walk:?}");
    assert!(next.object(&id("green_box")).is_some_and(|g| g.visible));
    // Now the box is known: the same walk is refused at once, and the robot stays where it stopped.
    let again = env.execute(&Primitive::walk_to(Target::beside("platform", Side::West)));
    assert_eq!(again.failure, Some(FailureReason::Blocked), "{again:?}");
    assert!(!again.detail.starts_with("walked "), "{}", again.detail);
    assert_eq!(env.observe().robot.position_m, at);
}

/// A crate whose straight push to the south-east hits a kerb the robot knows, whose push south-then-east hits
/// a post it knows, and whose push east-then-south (the way the robot believes free) hits a box out of its
/// sensing range.
fn crate_between(movable: bool) -> Scenario {
    Scenario::from_toml_str(
        &format!(
            r#"
name = "crate"
instruction = "Climb onto the platform."
[bounds]
min = [0.0, 0.0]
max = [10.0, 6.0]
[goal]
object = "platform"
[robot]
start = {{ x = 1.0, y = 3.0, yaw_deg = 0.0 }}
fov_deg = 360.0
sensing_range_m = 4.0
[[objects]]
id = "crate"
kind = "box"
colour = "red"
size_m = [0.6, 0.6, 0.20]
position_m = [3.0, 3.0]
movable = {movable}
[[objects]]
id = "kerb"
kind = "wall"
colour = "grey"
size_m = [0.3, 0.3, 0.5]
position_m = [4.5, 2.25]
[[objects]]
id = "post"
kind = "wall"
colour = "grey"
size_m = [0.3, 0.3, 0.5]
position_m = [3.0, 2.0]
[[objects]]
id = "far_box"
kind = "box"
colour = "green"
size_m = [0.6, 0.6, 0.20]
position_m = [5.5, 3.0]
[[objects]]
id = "platform"
kind = "platform"
colour = "white"
size_m = [1.0, 1.0, 0.40]
position_m = [9.0, 5.0]
"#
        ),
        "crate.toml",
    )
    .unwrap()
}

/// Issue 11, class 4: a push that fails names what blocks the route the robot takes, not the straight one's
/// obstacle, and the unseen blocker is met (in the next observation), so the robot's picture changes.
#[test]
fn a_push_fails_on_the_route_the_robot_takes_and_meets_its_unseen_blocker() {
    let s = crate_between(true);
    let mut env = PerfectEnv::new(&s, 0);
    let o = env.observe();
    assert!(o.object(&id("kerb")).is_some() && o.object(&id("post")).is_some());
    assert!(o.object(&id("far_box")).is_none());
    let out = env.execute(&Primitive::push_to("crate", Target::point(6.0, 1.5)));
    assert_eq!(out.failure, Some(FailureReason::Blocked), "{}", out.detail);
    assert!(
        out.detail
            .contains("would hit an unseen obstacle on its way east"),
        "{}",
        out.detail
    );
    assert!(!out.detail.contains("kerb"), "{}", out.detail);
    assert!(env.observe().object(&id("far_box")).is_some());
}

/// An immovable box does not move, so what stands on its way does not matter: the robot walks to the side it
/// pushes from, pushes, and finds it immovable (and remembers it).
#[test]
fn an_immovable_box_is_found_immovable_however_full_its_way() {
    let s = crate_between(false);
    let mut env = PerfectEnv::new(&s, 0);
    env.observe();
    let out = env.execute(&Primitive::push_to("crate", Target::point(6.0, 1.5)));
    assert_eq!(
        out.failure,
        Some(FailureReason::Immovable),
        "{}",
        out.detail
    );
    assert!(out.duration_s > 0.0);
    let o = env.observe();
    assert_eq!(
        o.object(&id("crate")).unwrap().movable,
        arbornav_core::Movability::Immovable
    );
}
