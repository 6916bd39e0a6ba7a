//! # arbornav-trace
//!
//! The trace of an arbornav episode, shared by whoever makes one and whoever keeps or shows it: the
//! [`EpisodeEvent`]s a planner emits (observations, language-model calls, tree snapshots, advice, tree
//! edits, executed primitives), the [`EpisodeSummary`] that ends an episode, the [`Method`] that ran it,
//! and the [`EventSink`]s that receive the events.
//!
//! The planner emits its decisions only. Ground truth — a simulator's [`WorldSnapshot`]s and the motion
//! frames of a physics executor — comes from the simulation itself, through [`GroundTruth`], and a
//! [`witness`] adds it to the same stream: the planner never sees it. A recorder depends on this crate,
//! not on the planner.
//!
//! ```
//! use arbornav_trace::{EpisodeEvent, EventSink, LogLevel, Method, TimedEvent, VecSink};
//!
//! let mut sink = VecSink::default();
//! sink.on_event(&TimedEvent {
//!     time_s: 1.5,
//!     event: EpisodeEvent::Log { level: LogLevel::Info, message: "hello".into() },
//! });
//! // Events travel as JSON, tagged by kind: the form episodes.jsonl and recordings keep.
//! let json = serde_json::to_string(&sink.0[0]).unwrap();
//! assert_eq!(json, r#"{"time_s":1.5,"event":{"event":"log","level":"info","message":"hello"}}"#);
//! assert_eq!("ours".parse::<Method>(), Ok(Method::Tree));
//! ```

mod event;
mod sink;
mod truth;

pub use event::*;
pub use sink::{EventSink, NullSink, VecSink};
pub use truth::{
    BodySnapshot, GroundTruth, Simulation, WitnessSink, WitnessedEnv, WorldSnapshot, witness,
};
