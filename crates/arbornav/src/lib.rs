//! arbornav facade (in progress)
pub use arbornav_core as core;
