//! The simulated environment's own duties, whatever the controller: the seen-objects-only guard, objects
//! met as data, names of unseen objects hidden, motion frames per primitive, one step per primitive.
//! The controller here is a test double that reports what a real controller cannot be made to report
//! on demand (an unseen object that stopped it, named in its sentence).

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use arbornav_core::{Environment, FailureReason, ObjectId, Primitive, Target};
use arbornav_sim::{ControlOutcome, Controller, Scenario, SimEnv, SimState};
use arbornav_trace::GroundTruth;

/// The robot at (2, 3) facing east with a 120° view: the blue box ahead is seen, the grey box behind it
/// is not.
fn room() -> Scenario {
    Scenario::from_toml_str(
        r#"
name = "room"
instruction = "Climb onto the platform."
[bounds]
min = [0.0, 0.0]
max = [10.0, 6.0]
[goal]
object = "platform"
[robot]
start = { x = 2.0, y = 3.0, yaw_deg = 0.0 }
fov_deg = 120.0
[[objects]]
id = "blue_box"
kind = "box"
colour = "blue"
size_m = [0.6, 0.6, 0.21]
position_m = [4.0, 3.0]
[[objects]]
id = "grey_box"
kind = "box"
colour = "grey"
size_m = [0.6, 0.6, 0.21]
position_m = [0.6, 3.0]
[[objects]]
id = "platform"
kind = "platform"
colour = "white"
size_m = [2.0, 2.0, 0.40]
position_m = [8.0, 3.0]
"#,
        "room",
    )
    .unwrap()
}

/// Fails every primitive, blaming both boxes by name and as data, after two motion frames.
#[derive(Default)]
struct Blames {
    runs: u32,
    started: bool,
}

impl Controller for Blames {
    fn start(&mut self, _state: &SimState) {
        self.started = true;
    }

    fn run(&mut self, state: &mut SimState, _primitive: &Primitive) -> ControlOutcome {
        self.runs += 1;
        state.time_s += 1.5;
        for _ in 0..2 {
            state.motion.push(state.world.snapshot(state.time_s));
        }
        ControlOutcome::failed(
            FailureReason::Stuck,
            "stuck between grey_box and blue_box (grey_box_2 is no id here)",
            1.5,
        )
        .met(vec![ObjectId::from("grey_box"), ObjectId::from("blue_box")])
    }
}

#[test]
fn what_stopped_the_robot_is_met_and_unseen_names_stay_hidden() {
    let mut env = SimEnv::with_controller(&room(), 0, Blames::default());
    assert!(env.controller().started);
    let first = env.observe();
    assert!(first.object(&"blue_box".into()).is_some());
    assert!(first.object(&"grey_box".into()).is_none());

    // An unseen object cannot be acted on: the controller is not asked, the step still counts.
    let out = env.execute(&Primitive::push_to("grey_box", Target::point(1.0, 1.0)));
    assert_eq!(out.failure, Some(FailureReason::UnknownObject));
    assert_eq!(env.controller().runs, 0);
    assert_eq!(env.executed(), 1);
    assert!(env.take_motion().is_empty());

    let out = env.execute(&Primitive::walk_to(Target::point(5.0, 3.0)));
    assert_eq!(out.failure, Some(FailureReason::Stuck));
    assert_eq!(
        out.detail,
        "stuck between an unseen obstacle and blue_box (grey_box_2 is no id here)"
    );
    assert_eq!(out.duration_s, 1.5);
    assert_eq!(env.take_motion().len(), 2);
    assert!(env.take_motion().is_empty(), "frames are taken once");
    assert_eq!(env.time_s(), 1.5);

    // The grey box was met: it is in memory from the next observation on, reported as new.
    let next = env.observe();
    assert_eq!(next.step, 2);
    assert_eq!(next.new_objects, vec![ObjectId::from("grey_box")]);
    let out = env.execute(&Primitive::walk_to(Target::point(5.0, 3.0)));
    assert!(
        out.detail
            .starts_with("stuck between grey_box and blue_box"),
        "{out:?}"
    );
}
