//! # arbornav
//!
//! Interactive navigation for quadruped robots with language-model task planning: the facade over the
//! arbornav crates, and the benchmark that reproduces Table 1 of the paper.
//!
//! | re-export | what it is |
//! |---|---|
//! | [`core`] | shared vocabulary: primitives, observations, outcomes, the task, the `Environment` trait |
//! | [`rules`] | the skill rules (`SceneModel`: feasibility and effect of a primitive), walking paths, plan search |
//! | [`sim`] | scenario files, the Rapier world, perception, the perfect-controller environment |
//! | [`planner`] | the primitive tree, the LLM roles, the five methods, the offline backend |
//! | [`trace`] | an episode's events and summary, the sinks, ground truth and the `witness` that adds it |
//! | [`llm`] | the `ChatModel` trait, the OpenAI-compatible client, pricing, cassettes |
//! | [`record`] | MCAP recording for Foxglove and reading recordings back |
//! | [`skills`] | the learned skill policies (ONNX) and the physics executor `PhysicsEnv` |
//!
//! ```no_run
//! use arbornav::{PlannerOptions, planner::{Method, OfflineModel}, sim::Scenario, llm::Pricing};
//! use std::sync::Arc;
//!
//! # async fn demo() -> anyhow::Result<()> {
//! let scenario = Scenario::builtin("S1")?;
//! let opts = PlannerOptions::with_pricing(Pricing::embedded()?);
//! let executor = arbornav::Executor::load(arbornav::ExecutorKind::Perfect)?; // or Physics
//! let summary = arbornav::run_episode(&scenario, Method::Tree, 7, Arc::new(OfflineModel::new()), &opts, &executor, None).await?;
//! println!("success: {}, {} primitives, {:.4} USD", summary.success, summary.plan_length, summary.cost_usd);
//! # Ok(()) }
//! ```

pub mod backend;
pub mod bench;
mod episode;
pub mod live;
pub mod options;
mod paper;
mod progress;
pub mod replay;
pub mod report;
pub mod results;
pub mod table;

pub use arbornav_core as core;
pub use arbornav_llm as llm;
pub use arbornav_planner as planner;
pub use arbornav_record as record;
pub use arbornav_rules as rules;
pub use arbornav_sim as sim;
pub use arbornav_skills as skills;
pub use arbornav_trace as trace;

pub use bench::{BenchConfig, BenchOutcome, Ending, Progress, Totals, run_benchmark};
pub use episode::{
    EpisodeRun, Executor, ExecutorKind, PlannerOptions, optimal_length, recording_meta,
    reference_label, run_episode, run_witnessed,
};
pub use paper::{PaperRow, paper_row, paper_table1};
pub use progress::progress_for_stdout;
