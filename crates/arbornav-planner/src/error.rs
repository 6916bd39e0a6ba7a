//! The crate's error type.

use arbornav_core::NodeId;

/// What can go wrong building a planner or editing a tree.
///
/// Invalid answers during an episode are not errors of the episode: they are counted in the summary and
/// handled by a repair turn or a fallback. An episode returns an error for a misconfigured planner, a
/// broken invariant, or a model that could not be reached at all (its result would say nothing about the
/// method).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlannerError {
    /// A builder field is missing or out of range.
    #[error("invalid planner configuration: {field}: {reason}")]
    Config { field: &'static str, reason: String },
    /// A node id that the tree does not contain.
    #[error("node {0} does not exist in the tree")]
    UnknownNode(NodeId),
    /// An executed node (history) or the root cannot be pruned.
    #[error("node {0} is executed and cannot be pruned")]
    NotPrunable(NodeId),
    /// The operation needs a pending node.
    #[error("node {0} is not pending")]
    NotPending(NodeId),
    /// The node does not lie below the current node.
    #[error("node {0} is not below the current node")]
    NotBelowCurrent(NodeId),
    /// A reward that is NaN or infinite.
    #[error("reward of node {0} is not a finite number")]
    NonFiniteReward(NodeId),
    /// Calls kept failing for a reason other than their answer (transport, HTTP status, timeout, quota, a
    /// replay miss) after the client's retries: three in a row. The episode's result would not be a result
    /// of the method.
    #[error("the language model is unavailable ({role} call failed: {error})")]
    ModelUnavailable { role: String, error: String },
    /// The task the environment gave cannot be planned for.
    #[error("invalid task `{task}`: {reason}")]
    Task { task: String, reason: String },
}
