//! Errors of arbornav-skills.

use std::path::PathBuf;

/// What can go wrong loading or running a skill.
#[derive(Debug, thiserror::Error)]
pub enum SkillError {
    /// A policy file (ONNX graph or sidecar) cannot be read, parsed or run, or does not fit its skill.
    #[error("policy {path}: {reason}")]
    Policy { path: PathBuf, reason: String },
    /// A skill refers to an object the world does not have.
    #[error("no object `{0}` in the world")]
    UnknownObject(String),
    /// Bad arguments from a caller (sizes, counts, skill names).
    #[error("{0}")]
    Input(String),
}

impl SkillError {
    pub(crate) fn policy(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        SkillError::Policy {
            path: path.into(),
            reason: reason.into(),
        }
    }
}
