//! The gaits of the skills: only climb_onto steps up (issue 11: a walk brushing a 0.20 m box stepped half
//! onto it, and the climb that followed failed as "the top is not above the robot").

use arbornav_core::SkillKind;
use arbornav_sim::{Locomotion, Scenario, VelocityCommand, World};
use arbornav_skills::gait_steps_up;

/// A hall with a 0.20 m box the robot walks into at `yaw_deg` off its face.
fn low_box(yaw_deg: f64) -> Scenario {
    let text = format!(
        r#"
name = "low-box"
instruction = "test"
[bounds]
min = [0.0, 0.0]
max = [10.0, 5.0]
[goal]
object = "platform"
[robot]
start = {{ x = 1.5, y = 2.0, yaw_deg = {yaw_deg} }}
[[objects]]
id = "platform"
kind = "platform"
colour = "white"
size_m = [0.5, 0.5, 0.4]
position_m = [9.7, 4.7]
[[objects]]
id = "low"
kind = "box"
colour = "red"
size_m = [1.0, 1.0, 0.2]
position_m = [3.5, 2.5]
movable = false
"#
    );
    Scenario::from_toml_str(&text, "test").expect("valid test scenario")
}

/// Drives the body with the gait of `skill` into the box (straight and at angles, as a walk that cuts
/// a corner does) and returns the highest its feet rose.
fn highest_feet(skill: SkillKind, yaw_deg: f64) -> f64 {
    let mut world = World::new(&low_box(yaw_deg));
    let mut loco = Locomotion {
        step_up: gait_steps_up(skill),
        ..Locomotion::default()
    };
    let mut top: f64 = 0.0;
    for _ in 0..300 {
        world.step_robot(&mut loco, VelocityCommand::new(0.6, 0.0, 0.0), 0.02);
        top = top.max(world.robot().position_m.z);
    }
    top
}

#[test]
fn walks_and_pushes_stay_on_the_ground_beside_a_low_box() {
    for yaw_deg in [0.0, 20.0, 40.0] {
        for skill in [SkillKind::WalkTo, SkillKind::PushTo] {
            let top = highest_feet(skill, yaw_deg);
            assert!(
                top < 0.02,
                "{skill:?} at {yaw_deg} deg: the feet rose to {top:.3} m"
            );
        }
    }
}

#[test]
fn the_climb_gait_steps_onto_the_same_box() {
    let top = highest_feet(SkillKind::ClimbOnto, 20.0);
    assert!((top - 0.2).abs() < 0.03, "the feet rose to {top:.3} m");
}
