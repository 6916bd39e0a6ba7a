//! Costs of the physics skills: one policy step (the fixed-order graph interpreter) per skill, and 5 s of simulated time in
//! the S1-S4 scenes (50 control periods of the walk policy heading for the platform: observation, inference,
//! 5 physics steps each), on one core. Real-time factor = 5 s / the measured time.
//! Run: `cargo bench -p arbornav-skills --bench skills -- --warm-up-time 1 --measurement-time 3`.

use arbornav_core::{SkillKind, Vec2};
use arbornav_sim::{Locomotion, Scenario, World};
use arbornav_skills::train::command_of_action;
use arbornav_skills::{PHYSICS_HZ, PolicySet, SUBSTEPS, SkillGoal, SkillLayout};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn policy_step(c: &mut Criterion) {
    let set = PolicySet::builtin().expect("committed policies");
    let mut g = c.benchmark_group("policy_step");
    for skill in SkillKind::ALL {
        let p = set.get(skill);
        let obs: Vec<f32> = (0..SkillLayout::of(skill).obs_dim())
            .map(|k| (k as f32 * 0.37).sin())
            .collect();
        g.bench_function(skill.as_str(), |b| {
            b.iter(|| black_box(p.act(black_box(&obs)).expect("act")))
        });
    }
    g.finish();
}

fn five_seconds(c: &mut Criterion) {
    let set = PolicySet::builtin().expect("committed policies");
    let mut g = c.benchmark_group("simulate_5s");
    g.sample_size(20);
    for name in ["S1", "S2", "S3", "S4"] {
        let scenario = Scenario::builtin(name).expect("builtin");
        let goal_at = scenario
            .object(&scenario.goal)
            .map(|o| o.position_m)
            .unwrap_or(Vec2::new(0.0, 0.0));
        let goal = SkillGoal::Walk {
            target: goal_at,
            yaw_rad: 0.0,
        };
        g.bench_function(name, |b| {
            b.iter_batched(
                || (World::new(&scenario), Locomotion::default()),
                |(mut world, mut loco)| {
                    for _ in 0..50 {
                        let obs = goal.observe(&world, &loco).expect("observe");
                        let a = set.walk_to.act(&obs).expect("act");
                        let cmd = command_of_action(&a);
                        for _ in 0..SUBSTEPS {
                            world.step_robot(&mut loco, cmd, 1.0 / PHYSICS_HZ);
                        }
                    }
                    black_box(world.robot().position_m)
                },
                BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

criterion_group!(benches, policy_step, five_seconds);
criterion_main!(benches);
