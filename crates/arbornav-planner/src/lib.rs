//! # arbornav-planner
//!
//! Language-model task planning for interactive navigation, after §3 of "Interactive Navigation of
//! Quadruped Robots in Challenging Environments using Large Language Models": a **primitive tree** grown
//! from K proposed plans, rated by an **evaluator** and backed up with eq. (1), a greedy **skeleton**, and
//! **cognition-based replanning** in which an **advisor** recognises failure / new objects / revaluation
//! after each step and an **arborist** edits the tree. The five methods of the paper's Table 1 share one
//! episode loop ([`Method`]).
//!
//! The planner drives any [`arbornav_core::Environment`] (a simulator, or your robot stack) and any
//! [`arbornav_llm::ChatModel`] (a remote model, a replay, or the embedded [`OfflineModel`], a symbolic
//! stand-in that answers every prompt from its facts block). It depends on no physics engine and no HTTP
//! client. Every event of an episode (observations, tree snapshots, LLM calls, primitives, outcomes) streams
//! into an [`EventSink`] (the types of `arbornav-trace`, re-exported here). The planner never reads ground
//! truth: a simulator's snapshots and motion join the stream through `arbornav_trace::witness`.
//!
//! ```
//! use arbornav_core::{Primitive, Side, Target};
//! use arbornav_planner::{Aggregator, BackupParams, NodeId, PrimitiveTree};
//!
//! // Two proposals sharing their first step merge into one branch.
//! let push = Primitive::push_to("red_box", Target::beside("platform", Side::West));
//! let mut tree = PrimitiveTree::new("platform".into());
//! tree.merge_plans(PrimitiveTree::ROOT, &[
//!     vec![push.clone(), Primitive::climb_onto("red_box"), Primitive::climb_onto("platform")],
//!     vec![push, Primitive::walk_to(Target::beside("red_box", Side::West)), Primitive::climb_onto("red_box")],
//! ]).unwrap();
//! assert_eq!(tree.len(), 1 + 5);
//! for id in tree.unevaluated() {
//!     tree.set_evaluation(id, -0.1, true).unwrap(); // the evaluator's r(n)
//! }
//! tree.backup(&BackupParams { gamma: 0.9, aggregator: Aggregator::Sum, ..BackupParams::paper() });
//! // The branch that reaches the goal (terminal bonus) is the skeleton.
//! assert_eq!(tree.select(), vec![NodeId(1), NodeId(2), NodeId(3)]);
//! ```
//!
//! Running an episode is `Planner::builder()...build()?.run_episode(&mut env, &mut sink).await`; see
//! `examples/custom_environment.rs` for a complete embedding with an environment written from scratch.

mod error;
mod facts;
mod looks;
mod offline;
mod planner;
mod roles;
mod tree;

pub use error::{PlannerError, Spent};
// The trace is the planner's output: its types are re-exported so that an embedder needs one import.
pub use arbornav_trace::{
    AdvisorDecision, ArboristEdit, Branch, Cognition, EndReason, EpisodeEvent, EpisodeSummary,
    EventSink, LlmCallRecord, LlmRole, LogLevel, Method, NodeId, NodeSnapshot, NodeStatus,
    NullSink, RoleStats, TimedEvent, TreeSnapshot, VecSink,
};
pub use facts::{
    AdvisorFacts, ArboristFacts, CellRule, DerivedFacts, EvaluatorFacts, FailedFact, GapFact,
    LastStep, LookFact, NodeFact, ObjectFacts, ProposerFacts, RobotFacts, SceneFacts,
};
pub use offline::{OFFLINE_MODEL_ID, OfflineModel};
pub use planner::{Planner, PlannerBuilder, PlannerConfig, ProposalMode};
pub use roles::{PromptVersion, REASONING_FIELD, system_prompt};
pub use tree::{Aggregator, BackupParams, MergeReport, OpenEnd, PrimitiveTree, TreeNode};
