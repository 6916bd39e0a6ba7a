//! Costs of the perfect-controller environment: one observation, one primitive, building an episode, and
//! the reference search. Run briefly: `cargo bench -p arbornav-sim --bench env -- --warm-up-time 1 --measurement-time 2`.

use arbornav_core::{Environment, Primitive, Side, Target};
use arbornav_sim::{PerfectEnv, Scenario, reference_plan};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let s1 = Scenario::builtin("S1").expect("built-in S1");
    let s4 = Scenario::builtin("S4").expect("built-in S4");

    c.bench_function("new_episode_s1", |b| {
        b.iter(|| black_box(PerfectEnv::new(&s1, 7)))
    });

    let mut env = PerfectEnv::new(&s1, 7);
    c.bench_function("observe_s1_start", |b| b.iter(|| black_box(env.observe())));

    let push = Primitive::push_to("red_box", Target::beside("platform", Side::West));
    c.bench_function("execute_push_s1", |b| {
        b.iter_batched(
            || {
                let mut e = PerfectEnv::new(&s1, 7);
                e.observe();
                e
            },
            |mut e| black_box(e.execute(&push)),
            BatchSize::SmallInput,
        )
    });

    let climb = Primitive::climb_onto("red_box");
    c.bench_function("execute_climb_s1", |b| {
        b.iter_batched(
            || {
                let mut e = PerfectEnv::new(&s1, 7);
                e.observe();
                e.execute(&push);
                e.observe();
                e
            },
            |mut e| black_box(e.execute(&climb)),
            BatchSize::SmallInput,
        )
    });

    c.bench_function("reference_plan_s4", |b| {
        b.iter(|| black_box(reference_plan(&s4)))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
