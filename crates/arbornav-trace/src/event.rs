//! The events of an episode, the summary that ends it, and the tree snapshots and decisions they carry.
//!
//! This is an interface between crates and the schema of recordings already on disk: add variants and
//! fields (with `#[serde(default)]`), do not rename or remove them.

use crate::WorldSnapshot;
use arbornav_core::{Observation, Primitive, SkillOutcome, TaskSpec};
use arbornav_llm::{BackendInfo, ChatRequest, ChatResponse};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;

/// Identifies a node of a primitive tree. Unique within one tree for its whole life (never reused after
/// pruning), so that an id an LLM saw in a prompt still means the same node when its answer comes back.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct NodeId(pub u32);

impl fmt::Display for NodeId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "n{}", self.0)
    }
}

/// The five planning methods of the paper's Table 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// One plan, executed as proposed.
    WithoutReplan,
    /// A new single plan after every executed step.
    StepBased,
    /// A new single plan after a failed step.
    FailureBased,
    /// The advisor decides when to replan; a new single plan, no tree.
    CognitionBased,
    /// The full method: primitive tree + advisor + arborist ("Ours").
    Tree,
}

impl Method {
    pub const ALL: [Method; 5] = [
        Method::WithoutReplan,
        Method::StepBased,
        Method::FailureBased,
        Method::CognitionBased,
        Method::Tree,
    ];

    /// Short name used on the command line and in files.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::WithoutReplan => "without_replan",
            Method::StepBased => "step_based",
            Method::FailureBased => "failure_based",
            Method::CognitionBased => "cognition_based",
            Method::Tree => "tree",
        }
    }

    /// The row label of the paper's Table 1.
    pub fn paper_label(self) -> &'static str {
        match self {
            Method::WithoutReplan => "w/o replan",
            Method::StepBased => "Step-based replan",
            Method::FailureBased => "Failure-based replan",
            Method::CognitionBased => "Cognition-based replan",
            Method::Tree => "Ours",
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Method::ALL
            .into_iter()
            .find(|m| m.as_str() == s || (s == "ours" && *m == Method::Tree))
            .ok_or_else(|| {
                format!(
                    "unknown method `{s}` (expected one of: {})",
                    Method::ALL.map(|m| m.as_str()).join(", ")
                )
            })
    }
}

/// Status of a tree node.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NodeStatus {
    Pending,
    Executed,
    Failed,
    Pruned,
}

/// One node of a tree snapshot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NodeSnapshot {
    pub id: NodeId,
    pub parent: Option<NodeId>,
    /// `None` for the root (the state the tree was grown from).
    pub primitive: Option<Primitive>,
    pub status: NodeStatus,
    /// Immediate reward r(n).
    pub r: f64,
    /// Cumulative reward Q(n) after the last backup.
    pub q: f64,
    /// Whether the evaluator judged it executable.
    pub executable: bool,
    /// Whether the plan through this leaf is believed to reach the goal (terminal bonus applied).
    pub terminal: bool,
}

/// The primitive tree at one instant (for the single-plan methods, a chain).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TreeSnapshot {
    /// Nodes sorted by id.
    pub nodes: Vec<NodeSnapshot>,
    /// The node the robot is at (the last executed one, or the root).
    pub current: NodeId,
    /// The selected skeleton: node ids from `current`'s first child down to a leaf.
    pub selected: Vec<NodeId>,
    /// Why this snapshot was taken ("proposed", "evaluated", "executed n4", "arborist", ...).
    pub reason: String,
}

/// What the advisor recognised after a step (§3.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cognition {
    Failure,
    NewObject,
    Revaluation,
    None,
}

/// The advisor's decision after an executed primitive.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdvisorDecision {
    pub step: u32,
    pub cognition: Cognition,
    pub replan: bool,
    pub suggestion: String,
}

/// Branches the arborist adds under a node.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Branch {
    pub parent: NodeId,
    pub primitives: Vec<Primitive>,
}

/// The arborist's edit of the tree, after validation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArboristEdit {
    pub prune: Vec<NodeId>,
    pub add: Vec<Branch>,
    /// Parts of the answer that were rejected, and why (unknown node id, unknown object, ...).
    pub rejected: Vec<String>,
}

/// One language-model call as the planner made it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LlmCallRecord {
    /// "proposer", "evaluator", "advisor" or "arborist".
    pub role: String,
    pub request: ChatRequest,
    /// `None` when the call failed.
    pub response: Option<ChatResponse>,
    /// The error, when it failed.
    pub error: Option<String>,
    pub cost_usd: f64,
}

/// Per-role accounting.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct RoleStats {
    pub calls: u32,
    pub prompt_tokens: u64,
    pub completion_tokens: u64,
    pub cost_usd: f64,
    /// Answers rejected by validation (after the client's own repair turn).
    pub invalid_answers: u32,
}

/// The result of one episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeSummary {
    pub scenario: String,
    pub method: Method,
    pub seed: u64,
    /// Goal reached within the primitive budget.
    pub success: bool,
    /// Executed primitives (failed ones included).
    pub plan_length: u32,
    pub replans: u32,
    /// Per role, sorted by role name.
    pub roles: BTreeMap<String, RoleStats>,
    pub cost_usd: f64,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    /// Why the episode ended ("goal reached", "primitive budget exhausted", "planner gave up: ...").
    pub end_reason: String,
}

/// One event of an episode's trace.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum EpisodeEvent {
    Started {
        task: TaskSpec,
        method: Method,
        seed: u64,
        backend: BackendInfo,
    },
    Observed {
        observation: Observation,
        /// Ground truth at the observation, added by a [`crate::witness`] (the planner sends `None`).
        world: Option<WorldSnapshot>,
    },
    LlmCall(LlmCallRecord),
    Tree(TreeSnapshot),
    Advice(AdvisorDecision),
    Arborist(ArboristEdit),
    Replanned {
        step: u32,
        reason: String,
    },
    /// The motion of the primitive about to be reported by the next `Executed` event, as ground-truth
    /// frames sampled by a physics executor ([`crate::GroundTruth::take_motion`]). Stamped with the
    /// primitive's start; each frame carries its own simulated time, strictly increasing and within the
    /// primitive's time span (the [`crate::witness`] that adds this event drops frames that are not).
    /// Only emitted when the environment returned frames: a perfect controller has none. For
    /// visualisation and recording only; the planner never sends it.
    Motion {
        /// The step of the `Executed` event that follows.
        step: u32,
        frames: Vec<WorldSnapshot>,
    },
    Executed {
        step: u32,
        node: Option<NodeId>,
        primitive: Primitive,
        outcome: SkillOutcome,
        /// Ground truth after the primitive, added by a [`crate::witness`] (the planner sends `None`).
        world: Option<WorldSnapshot>,
    },
    Log {
        level: LogLevel,
        message: String,
    },
    Finished(EpisodeSummary),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LogLevel {
    Debug,
    Info,
    Warning,
    Error,
}

/// An event stamped with the episode's simulated time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimedEvent {
    /// Simulated time since the episode started, seconds.
    pub time_s: f64,
    pub event: EpisodeEvent,
}
