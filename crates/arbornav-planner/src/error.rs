//! The crate's error type.

use arbornav_trace::NodeId;
use arbornav_trace::RoleStats;
use std::collections::BTreeMap;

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
    #[error("the language model is unavailable ({role} call failed: {error}){}", spent.note())]
    ModelUnavailable {
        role: String,
        error: String,
        /// What the episode's calls had cost until then: billed all the same.
        spent: Spent,
    },
    /// An episode that had started ended in another error (a broken invariant); `error` says which.
    #[error("{error}{}", spent.note())]
    Aborted {
        error: Box<PlannerError>,
        /// What the episode's calls had cost until then.
        spent: Spent,
    },
    /// The task the environment gave cannot be planned for.
    #[error("invalid task `{task}`: {reason}")]
    Task { task: String, reason: String },
}

impl PlannerError {
    /// What an episode that ended in this error had spent on its calls (`None` for an error raised before
    /// any call: a configuration or a task that cannot be planned for). A caller that totals costs or
    /// enforces a cost cap adds it: the provider bills those calls although the episode has no result.
    pub fn spent(&self) -> Option<&Spent> {
        match self {
            PlannerError::ModelUnavailable { spent, .. } | PlannerError::Aborted { spent, .. } => {
                Some(spent)
            }
            _ => None,
        }
    }
}

/// The calls an episode had made when it ended in an error, priced as in its summary.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Spent {
    pub cost_usd: f64,
    /// Calls, tokens and cost by role, as in [`crate::EpisodeSummary::roles`].
    pub roles: BTreeMap<String, RoleStats>,
}

impl Spent {
    /// Calls made, over every role.
    pub fn calls(&self) -> u64 {
        self.roles.values().map(|r| u64::from(r.calls)).sum()
    }

    /// `"; 6 calls billed 0.0123 USD before"`, or nothing when no call was made.
    fn note(&self) -> String {
        match self.calls() {
            0 => String::new(),
            n => format!(
                "; {n} call{} billed {:.4} USD before",
                if n == 1 { "" } else { "s" },
                self.cost_usd
            ),
        }
    }
}
