//! Timing of the feasibility checks and the shortest-plan search on models of the paper's four scenarios.
//!
//! `cargo bench -p arbornav-rules --bench search -- --warm-up-time 1 --measurement-time 2`

use arbornav_core::{ObjectId, Primitive, Side, Target};
use arbornav_rules::{SearchLimits, shortest_plans};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

#[path = "../tests/common/scenes.rs"]
mod scenes;

fn bench(c: &mut Criterion) {
    let goal = ObjectId::new("platform");
    let all = [
        ("s1", scenes::s1()),
        ("s2", scenes::s2()),
        ("s3", scenes::s3()),
        ("s4", scenes::s4()),
    ];
    for (name, m) in &all {
        c.bench_function(&format!("reference/{name}"), |b| {
            b.iter(|| shortest_plans(black_box(m), &goal, &SearchLimits::default()))
        });
    }
    for (name, m) in &all {
        let belief = scenes::as_belief(m.clone());
        c.bench_function(&format!("quick_belief/{name}"), |b| {
            b.iter(|| shortest_plans(black_box(&belief), &goal, &SearchLimits::quick()))
        });
    }
    // what the planner's offline backend asks: one primitive of slack for alternatives
    let slack = SearchLimits {
        max_len: 10,
        max_plans: 8,
        max_expansions: 3_000,
        slack_len: 1,
    };
    let belief_s1 = scenes::as_belief(scenes::s1());
    c.bench_function("slack1_belief/s1", |b| {
        b.iter(|| shortest_plans(black_box(&belief_s1), &goal, &slack))
    });
    // both corridors closed by immovable boxes, a movable box to play with: proven impossible
    let mut closed = scenes::s1();
    for o in &mut closed.objects {
        if o.id.as_str() == "red_box" {
            o.movable = false;
        }
    }
    closed
        .objects
        .push(scenes::cube("toy_box", 2.0, 2.0, 0.2, true));
    closed.objects.sort_by(|a, b| a.id.cmp(&b.id));
    c.bench_function("infeasible/s1_closed", |b| {
        b.iter(|| shortest_plans(black_box(&closed), &goal, &SearchLimits::default()))
    });
    let s1 = scenes::s1();
    let walk = Primitive::walk_to(Target::beside("platform", Side::West));
    c.bench_function("check/walk_s1", |b| b.iter(|| black_box(&s1).check(&walk)));
    let push = Primitive::push_to("red_box", Target::beside("platform", Side::West));
    c.bench_function("check/push_l_s1", |b| {
        b.iter(|| black_box(&s1).check(&push))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
