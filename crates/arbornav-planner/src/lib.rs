//! arbornav-planner (in progress: see issue 4)
mod error;
mod events;
mod facts;
mod offline;
mod planner;
mod roles;
mod tree;

pub use error::PlannerError;
pub use events::*;
pub use facts::{
    AdvisorFacts, ArboristFacts, EvaluatorFacts, FailedFact, LastStep, NodeFact, ObjectFacts,
    ProposerFacts, RobotFacts, SceneFacts,
};
pub use offline::{OFFLINE_MODEL_ID, OfflineModel};
pub use planner::{Planner, PlannerBuilder, PlannerConfig, ProposalMode};
pub use roles::LlmRole;
pub use tree::{Aggregator, BackupParams, MergeReport, PrimitiveTree, TreeNode};
