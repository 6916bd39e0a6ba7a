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

/// A language-model role of the planner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LlmRole {
    /// Proposes K alternative plans (§3.1).
    Proposer,
    /// Rates new nodes: reward r(n) and executability (§3.1).
    Evaluator,
    /// Recognises failure / new object / revaluation after a step and decides whether to replan (§3.3).
    Advisor,
    /// Edits the tree from the advisor's suggestion (§3.3).
    Arborist,
}

impl LlmRole {
    pub const ALL: [LlmRole; 4] = [
        LlmRole::Proposer,
        LlmRole::Evaluator,
        LlmRole::Advisor,
        LlmRole::Arborist,
    ];

    /// The role's name: the request label, the schema name and the key of per-role statistics.
    pub fn as_str(self) -> &'static str {
        match self {
            LlmRole::Proposer => "proposer",
            LlmRole::Evaluator => "evaluator",
            LlmRole::Advisor => "advisor",
            LlmRole::Arborist => "arborist",
        }
    }

    /// The role named `s`, as found in a request's schema name.
    pub fn from_name(s: &str) -> Option<LlmRole> {
        LlmRole::ALL.into_iter().find(|r| r.as_str() == s)
    }
}

impl fmt::Display for LlmRole {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Why an episode ended. In files it is the sentence its [`fmt::Display`] writes ("goal reached",
/// "planner gave up: no executable plan after 3 proposals in a row"); a sentence this version does not
/// write (a recording from another one) is read back as [`EndReason::Other`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum EndReason {
    /// The robot stands on the goal.
    GoalReached,
    /// The task's primitive budget is spent.
    BudgetExhausted,
    /// The language model could not be reached (calls kept failing).
    ModelUnavailable,
    /// The method does not replan and its one plan is used up.
    NoPlanLeft,
    /// This many proposals in a row left no executable plan.
    GaveUp { proposals: u32 },
    /// The environment reported a fault ([`arbornav_core::Environment::fault`]): its message.
    EnvironmentFailed(String),
    /// A reason written by another version of arbornav, as written.
    Other(String),
}

impl EndReason {
    /// Whether the episode ended on the goal.
    pub fn is_goal(&self) -> bool {
        *self == EndReason::GoalReached
    }
}

const GAVE_UP: (&str, &str) = (
    "planner gave up: no executable plan after ",
    " proposals in a row",
);
const ENVIRONMENT_FAILED: &str = "environment failed: ";

impl fmt::Display for EndReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EndReason::GoalReached => f.write_str("goal reached"),
            EndReason::BudgetExhausted => f.write_str("primitive budget exhausted"),
            EndReason::ModelUnavailable => f.write_str("the language model is unavailable"),
            EndReason::NoPlanLeft => f.write_str("no plan left and the method does not replan"),
            EndReason::GaveUp { proposals } => write!(f, "{}{proposals}{}", GAVE_UP.0, GAVE_UP.1),
            EndReason::EnvironmentFailed(fault) => write!(f, "{ENVIRONMENT_FAILED}{fault}"),
            EndReason::Other(text) => f.write_str(text),
        }
    }
}

impl From<&str> for EndReason {
    /// The reason a sentence names (the inverse of [`fmt::Display`]); any other sentence is
    /// [`EndReason::Other`].
    fn from(s: &str) -> Self {
        let fixed = [
            EndReason::GoalReached,
            EndReason::BudgetExhausted,
            EndReason::ModelUnavailable,
            EndReason::NoPlanLeft,
        ];
        if let Some(r) = fixed.into_iter().find(|r| r.to_string() == s) {
            return r;
        }
        if let Some(n) = s
            .strip_prefix(GAVE_UP.0)
            .and_then(|rest| rest.strip_suffix(GAVE_UP.1))
            .and_then(|n| n.parse().ok())
        {
            return EndReason::GaveUp { proposals: n };
        }
        match s.strip_prefix(ENVIRONMENT_FAILED) {
            Some(fault) => EndReason::EnvironmentFailed(fault.to_string()),
            None => EndReason::Other(s.to_string()),
        }
    }
}

impl Serialize for EndReason {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for EndReason {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = std::borrow::Cow::<str>::deserialize(d)?;
        Ok(EndReason::from(text.as_ref()))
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
    pub role: LlmRole,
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
    /// Why the episode ended.
    pub end_reason: EndReason,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn end_reasons_read_back_as_written() {
        let all = [
            EndReason::GoalReached,
            EndReason::BudgetExhausted,
            EndReason::ModelUnavailable,
            EndReason::NoPlanLeft,
            EndReason::GaveUp { proposals: 3 },
            EndReason::EnvironmentFailed("camera unplugged".into()),
            EndReason::Other("stopped by the operator".into()),
        ];
        for reason in all {
            let json = serde_json::to_string(&reason).unwrap();
            assert_eq!(json, serde_json::to_string(&reason.to_string()).unwrap());
            assert_eq!(serde_json::from_str::<EndReason>(&json).unwrap(), reason);
        }
        assert_eq!(
            EndReason::from("planner gave up: no executable plan after x proposals in a row"),
            EndReason::Other(
                "planner gave up: no executable plan after x proposals in a row".into()
            )
        );
        assert_eq!(
            serde_json::to_string(&LlmRole::Arborist).unwrap(),
            "\"arborist\""
        );
    }
}
