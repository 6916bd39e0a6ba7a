//! Typed identifiers.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::sync::Arc;

/// Identifies an object of the scene (a box, the platform, a wall) by the name the scenario gives it.
///
/// Names, not numbers, because language models refer to objects by name ("red_box") and the name is what
/// appears in prompts, recordings and error messages.
///
/// The name is shared, not copied, between clones (`Arc<str>`): the planner's search clones its scene model,
/// every object's id with it, for each state it tries (a `String` each was a few per cent of a search's time
/// in allocation). Equality, order and hashing are the name's.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct ObjectId(Arc<str>);

impl ObjectId {
    /// Makes an id from a name.
    pub fn new(name: impl Into<String>) -> Self {
        Self(Arc::from(name.into()))
    }

    /// The name.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for ObjectId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl From<&str> for ObjectId {
    fn from(s: &str) -> Self {
        Self::new(s)
    }
}

impl From<String> for ObjectId {
    fn from(s: String) -> Self {
        Self(Arc::from(s))
    }
}
