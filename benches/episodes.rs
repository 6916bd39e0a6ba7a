//! One episode per scenario with the offline backend and the perfect controller, per method.
//!
//! `cargo bench -p arbornav --bench episodes`

use arbornav::PlannerOptions;
use arbornav::llm::Pricing;
use arbornav::planner::{Method, OfflineModel};
use arbornav::sim::Scenario;
use criterion::{Criterion, criterion_group, criterion_main};
use std::sync::Arc;
use std::time::Duration;

fn episodes(c: &mut Criterion) {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("runtime");
    let opts = PlannerOptions::with_pricing(Pricing::embedded().expect("embedded pricing"));
    let model: Arc<dyn arbornav::llm::ChatModel> = Arc::new(OfflineModel::new());
    let executor = arbornav::Executor::Perfect;
    let mut group = c.benchmark_group("episode");
    group
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(20);
    for name in ["S1", "S2", "S3", "S4"] {
        let scenario = Scenario::builtin(name).expect("built-in scenario");
        for method in [Method::Tree, Method::StepBased] {
            let mut seed = 0u64;
            group.bench_function(format!("{name}/{method}"), |b| {
                b.iter(|| {
                    seed += 1;
                    rt.block_on(arbornav::run_episode(
                        &scenario,
                        method,
                        seed,
                        model.clone(),
                        &opts,
                        &executor,
                        None,
                    ))
                    .expect("episode")
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, episodes);
criterion_main!(benches);
