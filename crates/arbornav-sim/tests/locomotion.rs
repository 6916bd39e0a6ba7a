//! The robot body in physics: velocity tracking, the 0.25 m step limit, bounded pushing.

use arbornav_core::{ObjectId, Vec2};
use arbornav_sim::{Locomotion, Scenario, VelocityCommand, World};

/// A 10 x 4 m hall, the robot at (1, 2) facing east, and one object `thing` ahead of it.
fn hall(thing: &str) -> Scenario {
    let text = format!(
        r#"
name = "hall"
instruction = "test"
[bounds]
min = [0.0, 0.0]
max = [10.0, 4.0]
[goal]
object = "platform"
[robot]
start = {{ x = 1.0, y = 2.0, yaw_deg = 0.0 }}
[[objects]]
id = "platform"
kind = "platform"
colour = "white"
size_m = [0.5, 0.5, 0.4]
position_m = [9.7, 3.7]
{thing}
"#
    );
    Scenario::from_toml_str(&text, "test").expect("valid test scenario")
}

fn drive(world: &mut World, loco: &mut Locomotion, cmd: VelocityCommand, seconds: f64) {
    let steps = (seconds * 50.0).round() as usize;
    for _ in 0..steps {
        world.step_robot(loco, cmd, 0.02);
    }
}

fn step_scene(height: f64) -> Scenario {
    hall(&format!(
        "[[objects]]\nid = \"thing\"\nkind = \"box\"\ncolour = \"red\"\nsize_m = [1.0, 1.0, {height}]\nposition_m = [3.0, 2.0]\nmovable = false\n"
    ))
}

#[test]
fn velocity_is_tracked_within_limits() {
    let mut world = World::new(&step_scene(0.2));
    let mut loco = Locomotion::default();
    drive(
        &mut world,
        &mut loco,
        VelocityCommand::new(5.0, 0.0, 0.0),
        0.2,
    );
    // Accelerating at 2 m/s² for 0.2 s: at most 0.2 m/s, well short of the 1 m/s limit.
    assert!(loco.velocity.forward_m_s <= 0.4 + 1e-9);
    let x0 = world.robot().position_m.x;
    drive(
        &mut world,
        &mut loco,
        VelocityCommand::new(0.0, 0.0, 1.0),
        1.0,
    );
    assert!(
        world.robot().yaw_rad > 0.7,
        "turned {}",
        world.robot().yaw_rad
    );
    assert!(world.robot().position_m.x > x0);
}

#[test]
fn steps_up_onto_a_box_of_0_20_m() {
    let mut world = World::new(&step_scene(0.20));
    let mut loco = Locomotion::default();
    drive(
        &mut world,
        &mut loco,
        VelocityCommand::new(0.6, 0.0, 0.0),
        4.0,
    );
    let r = world.robot();
    assert_eq!(r.standing_on, Some(ObjectId::from("thing")), "robot {r:?}");
    assert!(
        (r.position_m.z - 0.20).abs() < 0.05,
        "feet at {}",
        r.position_m.z
    );
}

#[test]
fn cannot_climb_0_30_m() {
    let mut world = World::new(&step_scene(0.30));
    let mut loco = Locomotion::default();
    drive(
        &mut world,
        &mut loco,
        VelocityCommand::new(0.6, 0.0, 0.0),
        5.0,
    );
    let r = world.robot();
    assert_eq!(r.standing_on, None);
    assert!(r.position_m.z < 0.05, "feet at {}", r.position_m.z);
    // Stopped at the face of the box (x = 2.5), the body is 0.70 m long.
    assert!(r.position_m.x < 2.5 - 0.3, "robot at x {}", r.position_m.x);
}

fn push_distance(mass_kg: f64, movable: bool) -> f64 {
    let scenario = hall(&format!(
        "[[objects]]\nid = \"thing\"\nkind = \"box\"\ncolour = \"red\"\nsize_m = [0.6, 0.6, 0.3]\nposition_m = [2.0, 2.0]\nmass_kg = {mass_kg}\nmovable = {movable}\n"
    ));
    let mut world = World::new(&scenario);
    let mut loco = Locomotion::default();
    drive(
        &mut world,
        &mut loco,
        VelocityCommand::new(0.4, 0.0, 0.0),
        5.0,
    );
    let b = world.object(&"thing".into()).expect("box").position_m;
    b.distance(Vec2::new(2.0, 2.0))
}

#[test]
fn pushes_a_light_box_through_contact() {
    let d = push_distance(8.0, true);
    assert!(d > 1.0, "the 8 kg box moved {d} m in 5 s at 0.4 m/s");
}

#[test]
fn a_heavy_box_does_not_move_under_the_bounded_force() {
    // 40 kg at friction 0.6 needs 235 N to slide; the body pushes with at most 120 N.
    let d = push_distance(40.0, true);
    assert!(d < 0.05, "the 40 kg box moved {d} m");
}

#[test]
fn an_anchored_box_does_not_move() {
    let d = push_distance(8.0, false);
    assert!(d < 1e-6, "the fixed box moved {d} m");
}

#[test]
fn dynamics_are_deterministic() {
    let run = || {
        let mut world = World::new(&step_scene(0.2));
        let mut loco = Locomotion::default();
        drive(
            &mut world,
            &mut loco,
            VelocityCommand::new(0.7, 0.1, 0.3),
            3.0,
        );
        world.state_hash()
    };
    assert_eq!(run(), run());
}

/// Two 0.30 m boxes meeting at an inside corner, as S4's brown and yellow boxes once stood, and the
/// robot in front of the corner: however it is driven into the corner, it stays on the ground (Rapier's
/// autostep alone once lifted it 0.26 m there and slid it onto one of them).
#[test]
fn cannot_climb_0_30_m_boxes_from_the_corner_between_them() {
    let text = r#"
name = "corner"
instruction = "test"
[bounds]
min = [0.0, 0.0]
max = [10.0, 5.0]
[goal]
object = "platform"
[robot]
start = { x = 4.09, y = 2.0, yaw_deg = -20.6 }
[[objects]]
id = "platform"
kind = "platform"
colour = "white"
size_m = [0.5, 0.5, 0.4]
position_m = [9.7, 4.7]
[[objects]]
id = "brown"
kind = "box"
colour = "brown"
size_m = [0.6, 0.6, 0.3]
position_m = [3.94, 2.58]
mass_kg = 12.0
[[objects]]
id = "yellow"
kind = "box"
colour = "yellow"
size_m = [0.6, 0.6, 0.3]
position_m = [4.70, 2.25]
mass_kg = 10.0
"#;
    let scenario = Scenario::from_toml_str(text, "test").expect("valid test scenario");
    let mut highest: f64 = 0.0;
    for (k, (forward, lateral, yaw_rate)) in [
        (0.3, 0.0, 0.0),
        (0.3, 0.2, 0.4),
        (0.2, -0.2, -0.4),
        (0.5, 0.1, 0.8),
        (0.1, 0.3, -0.8),
        (0.4, -0.1, 1.2),
    ]
    .into_iter()
    .enumerate()
    {
        let mut world = World::new(&scenario);
        let mut loco = Locomotion::default();
        for i in 0..400 {
            // Into the corner (north-east), turning back and forth.
            let sway = if (i / 50) % 2 == 0 { 1.0 } else { -1.0 };
            world.step_robot(
                &mut loco,
                VelocityCommand::new(forward, lateral * sway, yaw_rate * sway),
                0.02,
            );
            let r = world.robot();
            highest = highest.max(r.position_m.z);
            assert!(
                r.standing_on.is_none(),
                "drive {k}, step {i}: the robot got onto {:?} at {:?}",
                r.standing_on,
                r.position_m
            );
        }
    }
    assert!(highest < 0.27, "the feet rose to {highest:.3} m");
}

/// Whether the body, driven straight at `forward` m/s for `seconds`, ever stands on `thing`.
fn climbs(scenario: &Scenario, forward: f64, seconds: f64) -> bool {
    let mut world = World::new(scenario);
    let mut loco = Locomotion::default();
    let steps = (seconds * 50.0).round() as usize;
    (0..steps).any(|_| {
        world.step_robot(&mut loco, VelocityCommand::new(forward, 0.0, 0.0), 0.02);
        world.robot().standing_on == Some(ObjectId::from("thing"))
    })
}

/// The step limit is exact: a top 0.25 m above the feet is climbed, one 0.255 m or more is not, at a
/// slow and a fast walk, from the ground and from a lower box (Rapier's autostep lifts by its height
/// plus the 1 cm skin, and the guard once allowed 2 cm over: 0.26 and 0.27 m were climbed).
#[test]
fn the_step_limit_is_exact() {
    let from_box = |low: f64, high: f64| {
        hall(&format!(
            "[[objects]]\nid = \"low\"\nkind = \"box\"\ncolour = \"blue\"\nsize_m = [1.0, 1.0, {low}]\nposition_m = [3.0, 2.0]\nmovable = false\n\
             [[objects]]\nid = \"thing\"\nkind = \"box\"\ncolour = \"red\"\nsize_m = [1.0, 1.0, {high}]\nposition_m = [4.0, 2.0]\nmovable = false\n"
        ))
    };
    for forward in [0.3, 0.6, 1.0] {
        assert!(
            climbs(&step_scene(0.25), forward, 8.0),
            "0.25 m at {forward} m/s"
        );
        assert!(
            climbs(&from_box(0.2, 0.45), forward, 10.0),
            "0.20 -> 0.45 m at {forward} m/s"
        );
        for h in [0.255, 0.26, 0.27] {
            assert!(
                !climbs(&step_scene(h), forward, 8.0),
                "{h} m at {forward} m/s"
            );
            assert!(
                !climbs(&from_box(0.2, 0.2 + h), forward, 10.0),
                "0.20 -> {} m at {forward} m/s",
                0.2 + h
            );
        }
    }
}
