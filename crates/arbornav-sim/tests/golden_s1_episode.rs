//! Golden test: a fixed S1 episode (seed 7, a fixed primitive sequence including a failure) must leave the
//! world and the observations exactly as committed. A change here means the simulator's behaviour changed:
//! update the constants only on purpose, and say why in the commit.

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use arbornav_core::{Environment, Observation, Primitive, Side, Target};
use arbornav_sim::{PerfectEnv, Scenario};
use sha2::{Digest, Sha256};

/// Observations as text, rounded to 1 µm, so the hash does not depend on the last bits of libm.
fn observation_text(o: &Observation) -> String {
    let q = |x: f64| (x * 1e6).round() as i64;
    let mut t = format!(
        "step {} time {} robot {} {} {} {} {:?}\n",
        o.step,
        q(o.time_s),
        q(o.robot.position_m.x),
        q(o.robot.position_m.y),
        q(o.robot.position_m.z),
        q(o.robot.yaw_rad),
        o.robot.standing_on
    );
    for p in &o.objects {
        t.push_str(&format!(
            "{} {} {} {} {} {} {} {:?} {} {}\n",
            p.id,
            q(p.size_m.x),
            q(p.size_m.y),
            q(p.size_m.z),
            q(p.position_m.x),
            q(p.position_m.y),
            q(p.size_sigma_m),
            p.movable,
            p.visible,
            p.last_seen_step
        ));
    }
    t.push_str(&format!(
        "new {:?} revised {:?}\n",
        o.new_objects, o.revised_objects
    ));
    t
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[test]
fn s1_episode_seed_7_is_unchanged() {
    let s = Scenario::builtin("S1").unwrap();
    let mut env = PerfectEnv::new(&s, 7);
    let plan = [
        Primitive::push_to("blue_box", Target::point(5.5, 5.0)),
        Primitive::push_to("red_box", Target::beside("platform", Side::West)),
        Primitive::climb_onto("red_box"),
        Primitive::climb_onto("platform"),
    ];
    let mut text = observation_text(&env.observe());
    for p in &plan {
        let out = env.execute(p);
        text.push_str(&format!("{p}: {:?} {}\n", out.failure, out.detail));
        text.push_str(&observation_text(&env.observe()));
    }
    assert!(env.goal_reached());
    let observations = hex(&Sha256::digest(text.as_bytes()));
    let world = env.world().state_hash();
    assert_eq!(world, GOLDEN_WORLD, "world state changed");
    assert_eq!(
        observations, GOLDEN_OBSERVATIONS,
        "observations changed:\n{text}"
    );
}

const GOLDEN_WORLD: &str = "ed0823838f99b6dc76ee2309f864eabfb03975800e9a48dec47411fbd47ae52d";
// 2026-12-25: the robot sees on its way (docs/perception.md, "Seeing on the way"): the looks along the
// L-shaped push of red_box change the estimates the observations after it hold.
const GOLDEN_OBSERVATIONS: &str =
    "3afa7cb01a5354391acdf60a38c47f00a04a33e027f02543a092960123d70de4";
