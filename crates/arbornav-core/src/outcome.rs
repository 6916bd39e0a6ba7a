//! What happened when a primitive was executed.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Why a primitive failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureReason {
    /// The box does not move when pushed.
    Immovable,
    /// No collision-free path reaches the place the skill must start from or go to.
    Unreachable,
    /// The height difference exceeds what the robot can climb.
    TooHigh,
    /// The way (the box's sweep, or the target) is occupied.
    Blocked,
    /// The target, or the motion, leaves the feasible area.
    OutsideArea,
    /// The primitive names an object that does not exist or has not been seen.
    UnknownObject,
    /// The target cannot be resolved or makes no sense for this skill (non-finite, pushing a wall, ...).
    InvalidTarget,
    /// The robot is not beside the object it should climb.
    NotBeside,
    /// The top of the object has no room for the robot.
    NoRoom,
    /// The object is not on the robot's level (e.g. pushing from on top of a box).
    WrongLevel,
    /// Physics execution made no progress.
    Stuck,
    /// The robot fell.
    Fell,
    /// The skill ran out of time.
    Timeout,
}

impl FailureReason {
    pub fn as_str(self) -> &'static str {
        match self {
            FailureReason::Immovable => "immovable",
            FailureReason::Unreachable => "unreachable",
            FailureReason::TooHigh => "too_high",
            FailureReason::Blocked => "blocked",
            FailureReason::OutsideArea => "outside_area",
            FailureReason::UnknownObject => "unknown_object",
            FailureReason::InvalidTarget => "invalid_target",
            FailureReason::NotBeside => "not_beside",
            FailureReason::NoRoom => "no_room",
            FailureReason::WrongLevel => "wrong_level",
            FailureReason::Stuck => "stuck",
            FailureReason::Fell => "fell",
            FailureReason::Timeout => "timeout",
        }
    }
}

impl fmt::Display for FailureReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The result of executing one primitive.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SkillOutcome {
    /// `None` on success.
    pub failure: Option<FailureReason>,
    /// A sentence for people and for the advisor ("red_box moved 2.1 m east", "blue_box did not move").
    pub detail: String,
    /// Simulated time the attempt took, seconds.
    pub duration_s: f64,
}

impl SkillOutcome {
    pub fn succeeded(detail: impl Into<String>, duration_s: f64) -> Self {
        Self {
            failure: None,
            detail: detail.into(),
            duration_s,
        }
    }
    pub fn failed(reason: FailureReason, detail: impl Into<String>, duration_s: f64) -> Self {
        Self {
            failure: Some(reason),
            detail: detail.into(),
            duration_s,
        }
    }
    pub fn is_success(&self) -> bool {
        self.failure.is_none()
    }
}
