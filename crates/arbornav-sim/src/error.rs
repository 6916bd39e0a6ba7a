//! The one error type of the crate: what can go wrong when a scenario is read.
//!
//! Execution never errors (a primitive that cannot be done is a [`arbornav_core::SkillOutcome`] failure, not an
//! error), so every variant here is about turning a file into a [`crate::Scenario`].

use std::fmt;

/// One thing wrong with a scenario: where (the field, and the line when known) and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Problem {
    /// Path of the offending field, e.g. `objects[2].size_m` or `robot.fov_deg`.
    pub field: String,
    /// 1-based line in the file, when the parser or the layout of the file gives it.
    pub line: Option<usize>,
    /// Why it is wrong, in words.
    pub reason: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "line {line}: `{}`: {}", self.field, self.reason),
            None => write!(f, "`{}`: {}", self.field, self.reason),
        }
    }
}

/// Why a scenario could not be loaded. Every message starts with the name of the file (or of the built-in
/// scenario) it is about.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read at all.
    #[error("{origin}: cannot read the scenario file: {source}")]
    Io {
        origin: String,
        #[source]
        source: std::io::Error,
    },
    /// The file is empty or holds only whitespace and comments.
    #[error(
        "{origin}: the scenario file is empty (expected a TOML table with `name`, `robot`, `objects`, ...)"
    )]
    Empty { origin: String },
    /// The file is not UTF-8 text (a binary file, or another encoding).
    #[error(
        "{origin}: not a text file: byte {byte_offset} is not valid UTF-8 (a scenario is a UTF-8 TOML file)"
    )]
    NotText { origin: String, byte_offset: usize },
    /// The text is not valid TOML, or does not have the shape of a scenario (unknown field, missing field,
    /// wrong type).
    #[error("{origin}:{line}:{column}: field `{field}`: {reason}\n  {line} | {source_line}")]
    Parse {
        origin: String,
        line: usize,
        column: usize,
        /// The key the error is about (as far as it can be told), or `(document)`.
        field: String,
        reason: String,
        /// The text of the offending line, as it is in the file.
        source_line: String,
    },
    /// The file parses, but its content is inconsistent: every problem found, not just the first.
    #[error("{origin}: invalid scenario ({} problem{}):\n{}", problems.len(), if problems.len() == 1 { "" } else { "s" }, list(problems))]
    Invalid {
        origin: String,
        problems: Vec<Problem>,
    },
    /// `Scenario::builtin` was asked for a name that is not built in.
    #[error("no built-in scenario `{name}` (built in: {known})")]
    UnknownBuiltin { name: String, known: String },
}

fn list(problems: &[Problem]) -> String {
    problems
        .iter()
        .map(|p| format!("  - {p}"))
        .collect::<Vec<_>>()
        .join("\n")
}

impl ScenarioError {
    /// The problems of an [`ScenarioError::Invalid`] error (empty for the other kinds).
    pub fn problems(&self) -> &[Problem] {
        match self {
            ScenarioError::Invalid { problems, .. } => problems,
            _ => &[],
        }
    }
}
