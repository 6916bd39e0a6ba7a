//! How well the physics executor pushes boxes of other shapes than the push policy was trained on: success
//! rate of `push_to` by box footprint (along × across the push), closed loop in Rapier with the committed
//! policies (or `ARBORNAV_POLICIES`).
//!
//! ```sh
//! cargo run --release -p arbornav-skills --example push_range [-- --trials 20 --seed 1]
//! ```
//!
//! Each trial: a 14 × 14 m empty room, one 0.25 m high box of the cell's footprint, mass and friction in the
//! middle, a push along one of the four axes by 0.5-2.0 m, the robot 1.0-1.6 m behind the box facing it.
//! Success: the executor reports success and the box's centre is within 0.1 m of the target. The table is
//! printed as Markdown (training/README.md keeps a copy).

use arbornav_core::{Environment, Primitive, Target, Vec2};
use arbornav_sim::Scenario;
use arbornav_skills::{PhysicsEnv, PolicyController, PolicySet};

/// (along the push, across it) metres, mass kg, friction.
const CELLS: [(f64, f64, f64, f64); 15] = [
    (0.6, 0.6, 8.0, 0.6),
    (0.4, 0.4, 8.0, 0.6),
    (0.3, 0.5, 8.0, 0.6),
    (0.6, 0.9, 8.0, 0.6),
    (0.9, 0.6, 8.0, 0.6),
    (1.0, 1.0, 8.0, 0.6),
    (0.6, 1.4, 8.0, 0.6),
    (1.4, 0.6, 8.0, 0.6),
    (0.6, 2.0, 8.0, 0.6),
    (2.0, 0.6, 8.0, 0.6),
    (1.2, 1.2, 8.0, 0.6),
    (0.6, 0.6, 2.0, 0.3),
    (0.6, 0.6, 14.0, 0.8),
    (1.4, 0.6, 14.0, 0.8),
    (0.6, 0.6, 25.0, 0.6),
];

/// A tiny deterministic generator (SplitMix64, `arbornav_core::seed`), enough for trial layouts.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        use arbornav_core::seed::{GOLDEN_GAMMA, mix64};
        self.0 = self.0.wrapping_add(GOLDEN_GAMMA);
        (mix64(self.0) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn scenario(
    size: (f64, f64),
    mass_friction: (f64, f64),
    at: Vec2,
    start: Vec2,
    yaw_deg: f64,
) -> Scenario {
    let text = format!(
        r#"name = "push-range"
instruction = "Push the box."
area = [[0.0, 0.0], [14.0, 0.0], [14.0, 14.0], [0.0, 14.0]]
[bounds]
min = [0.0, 0.0]
max = [14.0, 14.0]
[goal]
object = "platform"
[robot]
start = {{ x = {sx}, y = {sy}, yaw_deg = {yaw_deg} }}
[[objects]]
id = "box"
kind = "box"
colour = "orange"
size_m = [{bx}, {by}, 0.25]
position_m = [{ax}, {ay}]
mass_kg = {mass}
friction = {friction}
[[objects]]
id = "platform"
kind = "platform"
colour = "grey"
size_m = [1.0, 1.0, 0.4]
position_m = [13.0, 13.0]
"#,
        sx = start.x,
        sy = start.y,
        bx = size.0,
        by = size.1,
        ax = at.x,
        ay = at.y,
        mass = mass_friction.0,
        friction = mass_friction.1,
    );
    Scenario::from_toml_str(&text, "push-range").unwrap_or_else(|e| panic!("{e}"))
}

fn main() {
    let mut trials = 20usize;
    let mut seed = 1u64;
    let args: Vec<String> = std::env::args().skip(1).collect();
    for w in args.windows(2) {
        match w[0].as_str() {
            "--trials" => trials = w[1].parse().expect("--trials N"),
            "--seed" => seed = w[1].parse().expect("--seed N"),
            _ => {}
        }
    }
    let policies = PolicySet::builtin().unwrap_or_else(|e| panic!("{e}"));
    println!(
        "| box along × across the push (m) | aspect | mass (kg) | friction | success | box error when it failed (m, mean) |"
    );
    println!("|---|---|---|---|---|---|");
    let mut total = (0, 0);
    for (cell, &(along, across, mass, friction)) in CELLS.iter().enumerate() {
        let mut rng = Rng(seed ^ (cell as u64).wrapping_mul(0x1000_0000_01b3));
        let mut ok = 0;
        let mut miss = Vec::new();
        for _ in 0..trials {
            let axis = (rng.next() * 4.0).floor() as usize % 4;
            let dir = [
                Vec2::new(1.0, 0.0),
                Vec2::new(0.0, 1.0),
                Vec2::new(-1.0, 0.0),
                Vec2::new(0.0, -1.0),
            ][axis];
            let size = if axis.is_multiple_of(2) {
                (along, across)
            } else {
                (across, along)
            };
            let at = Vec2::new(7.0, 7.0) + dir * -1.5;
            let dist = rng.uniform(0.5, 2.0);
            let target = at + dir * dist;
            let back = along / 2.0 + 0.35 + rng.uniform(0.65, 1.25);
            let lateral = Vec2::new(-dir.y, dir.x) * rng.uniform(-0.3, 0.3);
            let start = at - dir * back + lateral;
            let yaw_deg = dir.y.atan2(dir.x).to_degrees();
            let sc = scenario(size, (mass, friction), at, start, yaw_deg);
            let mut env =
                PhysicsEnv::with_controller(&sc, seed, PolicyController::new(policies.clone()));
            env.observe();
            let out = env.execute(&Primitive::push_to(
                "box",
                Target::point(target.x, target.y),
            ));
            let b = env
                .world()
                .object(&"box".into())
                .map_or(at, |o| o.position_m);
            let err = b.distance(target);
            if out.is_success() && err <= 0.1 {
                ok += 1;
            } else {
                miss.push(err);
            }
        }
        total.0 += ok;
        total.1 += trials;
        let mean_miss = if miss.is_empty() {
            "—".to_string()
        } else {
            format!("{:.2}", miss.iter().sum::<f64>() / miss.len() as f64)
        };
        println!(
            "| {along:.1} × {across:.1} | {:.2} | {mass:.0} | {friction:.1} | {ok}/{trials} | {mean_miss} |",
            along.max(across) / along.min(across)
        );
    }
    println!("\nall cells: {}/{}", total.0, total.1);
}
