//! The scale figures of issue 11 on the 100-box, 30 × 30 m field (`arbornav_sim::generate::hundred_box_field`):
//! the reference plan within its budget, one episode of the full method (offline backend, perfect
//! controller) and the peak memory of the process. Not criterion: each figure is one run, printed.
//!
//! `cargo bench -p arbornav --bench field` (seeds 1..=3; `-- SEED...` for others)

use arbornav::PlannerOptions;
use arbornav::llm::Pricing;
use arbornav::planner::{Method, OfflineModel};
use arbornav::sim::generate::hundred_box_field;
use arbornav::sim::{Reference, reference_plan};
use std::sync::Arc;
use std::time::Instant;

/// Peak resident memory of this process so far (Linux), MB.
fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn main() -> anyhow::Result<()> {
    let seeds: Vec<u64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let seeds = if seeds.is_empty() {
        vec![1, 2, 3]
    } else {
        seeds
    };
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let opts = PlannerOptions::with_pricing(Pricing::embedded()?);
    let model: Arc<dyn arbornav::llm::ChatModel> = Arc::new(OfflineModel::new());
    for seed in seeds {
        let g = hundred_box_field(seed)?;
        let s = &g.scenario;
        let boxes = s
            .objects
            .iter()
            .filter(|o| o.kind == arbornav::core::ObjectKind::Box)
            .count();
        let t0 = Instant::now();
        let r = reference_plan(s);
        let search_s = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let ep = rt.block_on(arbornav::run_episode(
            s,
            Method::Tree,
            seed,
            model.clone(),
            &opts,
            &arbornav::Executor::Perfect,
            None,
        ))?;
        let episode_s = t1.elapsed().as_secs_f64();
        println!(
            "{}: {:.0} x {:.0} m, {boxes} boxes | reference plan: opt {} ({} evaluations, {search_s:.2} s{}) | \
             episode (tree, offline, perfect): {} after {} primitives, {episode_s:.2} s wall | peak RSS {:.0} MB",
            s.name,
            s.bounds.size().x,
            s.bounds.size().y,
            Reference::of(&r).short(),
            r.evaluations,
            r.stopped
                .map(|st| format!(", stopped by its {}", st.as_str()))
                .unwrap_or_default(),
            if ep.success { "success" } else { "failure" },
            ep.plan_length,
            peak_rss_mb().unwrap_or(f64::NAN),
        );
    }
    Ok(())
}
