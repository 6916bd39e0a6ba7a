//! arbornav-planner (in progress: see issue 4)
mod events;
pub use events::*;
