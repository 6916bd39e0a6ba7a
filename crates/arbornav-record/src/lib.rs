//! # arbornav-record
//!
//! Records arbornav episodes as [MCAP](https://mcap.dev) files that [Foxglove](https://foxglove.dev) opens
//! directly, and reads them back for `arbornav replay`.
//!
//! An [`McapRecorder`] is an [`arbornav_trace::EventSink`]: hand it to the planner and every event of the
//! episode lands in one file — the ground-truth 3D scene (`/scene`, `/tf`, `/robot/pose`), the robot's
//! beliefs (`/beliefs`, `/beliefs/json`), the primitive tree (`/tree`), every language-model call (`/llm`),
//! the executed primitives (`/primitives`), the motion of a physics executor frame by frame (`/motion`, with
//! `/scene`, `/tf` and `/robot/pose` at every frame), the advisor and arborist (`/advisor`, `/arborist`,
//! `/replans`), a readable log (`/log`) and the summary (`/summary`). The file's `arbornav` metadata
//! record names scenario, method, seed, backend, model and versions; the scenario file is attached.
//! [`TOPICS`] lists every topic; docs/recording.md explains them.
//!
//! [`read_episode`] gives the episode back ([`RecordedEpisode`]): its events, LLM calls (with
//! [`RecordedEpisode::replay_pairs`] for a replay model), primitives and summary. It also reads a file
//! whose writer was killed: complete chunks are kept and [`RecordedEpisode::truncated`] says so.
//!
//! ```
//! use arbornav_llm::BackendInfo;
//! use arbornav_trace::{EpisodeEvent, EventSink, LogLevel, Method, TimedEvent};
//! use arbornav_record::{McapRecorder, RecordingMeta, read_episode};
//!
//! let path = std::env::temp_dir().join(format!("arbornav-record-doctest-{}.mcap", std::process::id()));
//! # let _ = std::fs::remove_file(&path);
//! let backend = BackendInfo { backend: "offline".into(), model: "planner".into(), endpoint: None };
//! let meta = RecordingMeta::new("S1", Method::Tree, 3, &backend)
//!     .with_scenario_file("S1.toml", "name = \"S1\"\n");
//! let mut recorder = McapRecorder::create(&path, &meta)?;
//! recorder.on_event(&TimedEvent {
//!     time_s: 0.5,
//!     event: EpisodeEvent::Log { level: LogLevel::Info, message: "hello".into() },
//! });
//! let stats = recorder.finish()?;
//! assert_eq!(stats.messages["/log"], 1);
//!
//! let episode = read_episode(&path)?;
//! assert_eq!(episode.meta.seed, 3);
//! assert_eq!(episode.meta.scenario_text.as_deref(), Some("name = \"S1\"\n"));
//! assert_eq!(episode.events.len(), 1);
//! assert!(!episode.truncated);
//! # std::fs::remove_file(&path).unwrap();
//! # Ok::<(), arbornav_record::RecordError>(())
//! ```

mod clock;
mod error;
mod meta;
mod reader;
mod recorder;
mod scene;
mod timeline;
mod topics;

pub use error::RecordError;
pub use meta::{DEFAULT_EXECUTOR, FORMAT, METADATA_NAME, RecordingMeta};
pub use reader::{
    ExecutedPrimitive, Integrity, RawMessage, RecordedEpisode, read_episode, read_episode_bytes,
    read_messages,
};
pub use recorder::{ChannelSpec, McapRecorder, RecordingStats};
pub use scene::{ROBOT_FRAME, WORLD_FRAME};
pub use timeline::{describe_event, timeline_line};
pub use topics::*;
