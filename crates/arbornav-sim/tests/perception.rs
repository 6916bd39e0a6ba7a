//! Egocentric perception: occlusion, range, field of view, noise that shrinks with distance, revaluation,
//! movability learned only by pushing, and determinism.

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use arbornav_core::{
    Environment, Movability, ObjectId, Primitive, RobotState, Side, Target, Vec2, Vec3,
};
use arbornav_sim::{Perception, PerfectEnv, Scenario, World};

fn id(s: &str) -> ObjectId {
    ObjectId::new(s)
}

fn place(world: &mut World, x: f64, y: f64, yaw_deg: f64) {
    world.set_robot(RobotState {
        position_m: Vec3::new(x, y, 0.0),
        yaw_rad: yaw_deg.to_radians(),
        standing_on: None,
    });
}

/// An open 12 x 6 m room with one box and the platform; `robot` holds extra `[robot]` lines.
fn open_room(robot: &str) -> Scenario {
    let text = format!(
        r#"
name = "open"
instruction = "Climb onto the platform."
[bounds]
min = [0.0, 0.0]
max = [12.0, 6.0]
[goal]
object = "platform"
[robot]
start = {{ x = 1.0, y = 3.0, yaw_deg = 0.0 }}
{robot}
[[objects]]
id = "blue_box"
kind = "box"
colour = "blue"
size_m = [0.6, 0.6, 0.21]
position_m = [6.0, 3.0]
[[objects]]
id = "platform"
kind = "platform"
colour = "white"
size_m = [2.0, 2.0, 0.40]
position_m = [10.5, 3.0]
"#
    );
    Scenario::from_toml_str(&text, "open.toml").unwrap()
}

#[test]
fn s2_green_box_is_hidden_by_the_screen_at_the_start_and_seen_after_moving() {
    let s = Scenario::builtin("S2").unwrap();
    // Within range and field of view from the start: only occlusion can hide it.
    let green = s.object(&id("green_box")).unwrap();
    let d = s.start.position_m.distance(green.position_m);
    let bearing = (green.position_m.y - s.start.position_m.y)
        .atan2(green.position_m.x - s.start.position_m.x);
    assert!(d < s.robot.sensing_range_m, "{d}");
    assert!((bearing - s.start.yaw_rad).abs().to_degrees() < s.robot.fov_deg / 2.0);

    let mut env = PerfectEnv::new(&s, 1);
    let first = env.observe();
    assert!(
        first.object(&id("green_box")).is_none(),
        "green seen at the start"
    );
    assert!(first.object(&id("red_box")).is_some());
    assert!(first.object(&id("platform")).is_some());
    // Acting on an unseen object is refused, even though it exists.
    let out = env.execute(&Primitive::walk_to(Target::beside("green_box", Side::West)));
    assert_eq!(
        out.failure,
        Some(arbornav_core::FailureReason::UnknownObject),
        "{}",
        out.detail
    );
    // Going to push the red box brings the robot past the screen.
    let out = env.execute(&Primitive::push_to(
        "red_box",
        Target::beside("platform", Side::West),
    ));
    assert!(out.is_success(), "{}", out.detail);
    let later = env.observe();
    assert_eq!(later.new_objects, vec![id("green_box")]);
    assert!(later.object(&id("green_box")).unwrap().visible);
}

#[test]
fn s3_green_box_comes_into_view_once_through_the_passage() {
    let s = Scenario::builtin("S3").unwrap();
    let mut env = PerfectEnv::new(&s, 2);
    let first = env.observe();
    assert!(first.object(&id("green_box")).is_none());
    assert!(
        first.object(&id("platform")).is_some(),
        "the platform is seen over the tall boxes"
    );
    let out = env.execute(&Primitive::push_to("orange_box", Target::point(4.9, 3.3)));
    assert!(out.is_success(), "{}", out.detail);
    let obs = env.observe();
    assert!(
        obs.new_objects.contains(&id("green_box")),
        "{:?}",
        obs.new_objects
    );
}

#[test]
fn objects_beyond_the_sensing_range_are_not_seen() {
    let s = open_room("sensing_range_m = 3.0\nfov_deg = 360.0");
    let mut world = World::new(&s);
    let p = Perception::new(&s, 0);
    // From (1, 3) the box is 4.7 m away.
    assert!(p.visible(&world).iter().all(|v| v.id != id("blue_box")));
    place(&mut world, 3.5, 3.0, 0.0);
    assert!(p.visible(&world).iter().any(|v| v.id == id("blue_box")));
}

#[test]
fn objects_outside_the_field_of_view_are_not_seen() {
    let s = open_room("fov_deg = 90.0");
    let mut world = World::new(&s);
    let p = Perception::new(&s, 0);
    assert!(p.visible(&world).iter().any(|v| v.id == id("blue_box")));
    place(&mut world, 1.0, 3.0, 180.0);
    assert!(p.visible(&world).is_empty(), "{:?}", p.visible(&world));
    place(&mut world, 1.0, 3.0, 50.0); // box at bearing -50 deg: outside +-45
    assert!(p.visible(&world).iter().all(|v| v.id != id("blue_box")));
    place(&mut world, 1.0, 3.0, 40.0);
    assert!(p.visible(&world).iter().any(|v| v.id == id("blue_box")));
}

#[test]
fn estimate_error_shrinks_with_distance() {
    let s = open_room("sensing_range_m = 12.0");
    let truth = 0.21;
    let mut far = Vec::new();
    let mut near = Vec::new();
    for seed in 0..200 {
        let mut world = World::new(&s);
        let mut p = Perception::new(&s, seed);
        let o = p.observe(&world, 0, 0.0);
        let b = o.object(&id("blue_box")).unwrap();
        far.push((b.size_m.z - truth).abs());
        assert!((b.size_sigma_m - p.size_sigma_m(4.7)).abs() < 1e-9);
        place(&mut world, 5.0, 3.0, 0.0);
        let o = p.observe(&world, 1, 0.0);
        let b = o.object(&id("blue_box")).unwrap();
        near.push((b.size_m.z - truth).abs());
        assert!(b.size_sigma_m < p.size_sigma_m(4.7));
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (mf, mn) = (mean(&far), mean(&near));
    assert!(mf > 2.0 * mn, "far {mf} near {mn}");
    // sigma(d) = a + b d, so the mean absolute error is about 0.8 sigma.
    assert!((mf / p_sigma(&s, 4.7) - 0.8).abs() < 0.2, "{mf}");
}

fn p_sigma(s: &Scenario, d: f64) -> f64 {
    s.perception.size_sigma_base_m + s.perception.size_sigma_per_m * d
}

#[test]
fn s4_yellow_box_looks_climbable_from_afar_and_is_revised_up_close() {
    let s = Scenario::builtin("S4").unwrap();
    for seed in 0..20 {
        let mut world = World::new(&s);
        let mut p = Perception::new(&s, seed);
        let first = p.observe(&world, 0, 0.0);
        let far = first.object(&id("yellow_box")).unwrap().size_m.z;
        assert!(
            far <= 0.25,
            "seed {seed}: yellow looks {far} m from the start"
        );
        place(&mut world, 7.6, 6.0, 0.0);
        let close = p.observe(&world, 1, 0.0);
        let near = close.object(&id("yellow_box")).unwrap().size_m.z;
        assert!(near > 0.25, "seed {seed}: yellow looks {near} m up close");
        assert!(
            close.revised_objects.contains(&id("yellow_box")),
            "seed {seed}: {far} -> {near}: {:?}",
            close.revised_objects
        );
    }
}

#[test]
fn walls_are_exact_and_boxes_start_with_unknown_movability() {
    let s = Scenario::builtin("S1").unwrap();
    let world = World::new(&s);
    let mut p = Perception::new(&s, 5);
    let o = p.observe(&world, 0, 0.0);
    let wall = o.object(&id("wall_middle")).unwrap();
    assert_eq!(wall.size_m, Vec3::new(1.0, 3.2, 0.30));
    assert_eq!(wall.movable, Movability::Immovable);
    assert_eq!(
        o.object(&id("blue_box")).unwrap().movable,
        Movability::Unknown
    );
    assert_eq!(
        o.object(&id("platform")).unwrap().movable,
        Movability::Immovable
    );
}

#[test]
fn movability_is_learned_by_pushing_and_reported_as_a_revision() {
    let s = Scenario::builtin("S1").unwrap();
    let mut env = PerfectEnv::new(&s, 4);
    env.observe();
    let out = env.execute(&Primitive::push_to("blue_box", Target::point(5.5, 5.0)));
    assert_eq!(
        out.failure,
        Some(arbornav_core::FailureReason::Immovable),
        "{}",
        out.detail
    );
    let o = env.observe();
    assert_eq!(
        o.object(&id("blue_box")).unwrap().movable,
        Movability::Immovable
    );
    assert!(o.revised_objects.contains(&id("blue_box")));
    let out = env.execute(&Primitive::push_to(
        "red_box",
        Target::beside("platform", Side::West),
    ));
    assert!(out.is_success(), "{}", out.detail);
    let o = env.observe();
    assert_eq!(
        o.object(&id("red_box")).unwrap().movable,
        Movability::Movable
    );
    assert!(o.revised_objects.contains(&id("red_box")));
    // The remembered position follows the push.
    let red = o.object(&id("red_box")).unwrap();
    let truth = env.world().object(&id("red_box")).unwrap().position_m;
    assert!(
        red.position_m.xy().distance(truth) < 0.1,
        "{:?} vs {truth:?}",
        red.position_m
    );
}

fn run(seed: u64) -> Vec<arbornav_core::Observation> {
    let s = Scenario::builtin("S1").unwrap();
    let mut env = PerfectEnv::new(&s, seed);
    let plan = [
        Primitive::push_to("blue_box", Target::point(5.5, 5.0)),
        Primitive::push_to("red_box", Target::beside("platform", Side::West)),
        Primitive::climb_onto("red_box"),
        Primitive::climb_onto("platform"),
    ];
    let mut obs = vec![env.observe()];
    for p in &plan {
        env.execute(p);
        obs.push(env.observe());
    }
    assert!(env.goal_reached());
    obs
}

#[test]
fn same_seed_gives_the_same_observations_and_another_seed_does_not() {
    let a = run(9);
    let b = run(9);
    assert_eq!(a, b);
    let c = run(10);
    assert_ne!(a, c);
    // Observing twice in the same step draws the same noise.
    let s = Scenario::builtin("S1").unwrap();
    let mut env = PerfectEnv::new(&s, 9);
    assert_eq!(env.observe().objects, env.observe().objects);
}

/// The robot sees as it walks ([`Perception::glimpse_along`]): a box out of range both where a walk
/// starts and where it ends, but passed within range half way, is in memory after the walk and reported
/// new, not visible, with the estimate of the distance it was seen from. Before, a walk showed only what
/// was in view at its end, and an exploring walk past a box taught nothing.
#[test]
fn what_the_robot_passes_on_a_walk_is_seen() {
    let text = r#"
name = "pass"
instruction = "Climb onto the platform."
[bounds]
min = [0.0, 0.0]
max = [12.0, 7.0]
[goal]
object = "platform"
[robot]
start = { x = 1.0, y = 3.0, yaw_deg = 0.0 }
sensing_range_m = 3.0
fov_deg = 360.0
[[objects]]
id = "side_box"
kind = "box"
colour = "blue"
size_m = [0.4, 0.4, 0.21]
position_m = [4.0, 5.2]
[[objects]]
id = "platform"
kind = "platform"
colour = "white"
size_m = [1.0, 1.0, 0.40]
position_m = [11.0, 1.0]
"#;
    let s = Scenario::from_toml_str(text, "pass.toml").unwrap();
    let mut env = PerfectEnv::new(&s, 3);
    assert!(env.observe().objects.is_empty());
    let out = env.execute(&Primitive::walk_to(Target::point(7.0, 1.5)));
    assert!(out.is_success(), "{out:?}");
    assert!(
        env.perception().visible(env.world()).is_empty(),
        "nothing is in range at the end"
    );
    let obs = env.observe();
    assert_eq!(obs.new_objects, vec![id("side_box")]);
    let seen = obs.objects.iter().find(|o| o.id == id("side_box")).unwrap();
    assert!(!seen.visible);
    assert!(seen.size_sigma_m < p_sigma(&s, 3.0), "{seen:?}");
    // The observation says where the robot looked from on its way: every 0.5 m of the walk, on the
    // ground, facing along it, short of where it ends (it observes there anyway).
    let along = &obs.seen_on_the_way;
    assert!(along.len() >= 10, "{along:?}");
    for w in along.windows(2) {
        let step = w[1].position_m.xy().distance(w[0].position_m.xy());
        assert!(step <= arbornav_sim::GLIMPSE_SPACING_M + 1e-6, "{along:?}");
    }
    for v in along {
        assert!(v.position_m.z.abs() < 1e-9, "{v:?}");
        assert!(
            v.position_m.xy().distance(Vec2::new(7.0, 1.5)) > 1e-3,
            "{v:?}"
        );
    }
    // The next observation reports it no more, nor those poses.
    let next = env.observe();
    assert!(next.new_objects.is_empty());
    assert!(next.seen_on_the_way.is_empty());
}

/// The remembered position of a pushed box follows it once, however often the robot saw it on the way:
/// seen again between the two legs of an L-shaped push (as the robot walks round it to the second side),
/// then noted as pushed, it is remembered where it ends. Before, the whole push's displacement was added
/// to the estimate made half way, so the box was believed a leg farther on (S1 in physics: red_box
/// believed 2.2 m past the platform it had been pushed beside).
#[test]
fn a_box_seen_between_the_legs_of_a_push_is_remembered_where_it_ends() {
    let s = open_room("fov_deg = 360.0");
    let mut world = World::new(&s);
    let mut p = Perception::new(&s, 1);
    p.observe(&world, 0, 0.0);
    let b = id("blue_box");
    world.move_object(&b, arbornav_core::Vec2::new(6.0, 4.0));
    p.glimpse(
        &world,
        Vec3::new(6.0, 2.5, 0.0),
        std::f64::consts::FRAC_PI_2,
        None,
    );
    let half_way = p.remembered(&b).unwrap().position_m.xy();
    assert!(
        half_way.distance(arbornav_core::Vec2::new(6.0, 4.0)) < 0.1,
        "seen again half way: {half_way:?}"
    );
    world.move_object(&b, arbornav_core::Vec2::new(7.5, 4.0));
    p.note_pushed(&b, &world);
    let at = p.remembered(&b).unwrap().position_m.xy();
    assert!(
        at.distance(arbornav_core::Vec2::new(7.5, 4.0)) < 0.1,
        "{at:?}"
    );
}
