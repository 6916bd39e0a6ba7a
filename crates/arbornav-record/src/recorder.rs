//! `McapRecorder`: an `EventSink` that writes one MCAP file per episode.
//!
//! Never panics inside `on_event`: errors are kept and reported by `finish`. Never overwrites a file.

use crate::RecordError;
use crate::clock::Clock;
use crate::meta::{METADATA_NAME, RecordingMeta, media_type};
use crate::scene::{RobotPose, beliefs_update, robot_pose, scene_update, timestamp, transforms};
use crate::timeline::{describe_event, level_of};
use crate::topics::*;
use arbornav_core::TaskSpec;
use arbornav_trace::{EpisodeEvent, EventSink, LogLevel, TimedEvent};
use foxglove::messages::{FrameTransforms, Log, PoseInFrame, SceneUpdate, log};
use foxglove::{
    Channel, ChannelBuilder, Context, FoxgloveError, McapAttachment, McapCompression,
    McapWriteOptions, McapWriterHandle, PartialMetadata, RawChannel, Schema,
};
use serde_json::Value;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What a finished recording holds.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RecordingStats {
    pub path: PathBuf,
    /// Events received.
    pub events: u64,
    /// Messages written per topic (topics with none are absent).
    pub messages: BTreeMap<String, u64>,
    /// Size of the closed file.
    pub bytes: u64,
}

/// Records an episode's events as an MCAP file that Foxglove opens directly.
///
/// One file and one foxglove [`Context`] per recorder, so that episodes recorded in parallel never mix.
/// The file is flushed (a complete chunk is written) after the start, after every language-model call and
/// every executed primitive, so a process killed mid-episode leaves a readable file (see
/// [`crate::read_episode`]). Call [`McapRecorder::finish`] to write the footer and learn about errors;
/// dropping the recorder closes the file too, but can only log errors.
pub struct McapRecorder {
    path: PathBuf,
    state: State,
}

enum State {
    Open(Box<Open>),
    Finished(Result<RecordingStats, String>),
}

/// One channel of a recording: its topic, message encoding and schema, as written to the file.
#[derive(Clone, Debug)]
pub struct ChannelSpec {
    pub topic: String,
    pub message_encoding: String,
    pub schema: Option<Schema>,
}

struct Open {
    writer: McapWriterHandle<BufWriter<File>>,
    scene: Channel<SceneUpdate>,
    beliefs: Channel<SceneUpdate>,
    tf: Channel<FrameTransforms>,
    pose: Channel<PoseInFrame>,
    log: Channel<Log>,
    json: BTreeMap<&'static str, Arc<RawChannel>>,
    task: Option<TaskSpec>,
    clock: Clock,
    events: u64,
    messages: BTreeMap<&'static str, u64>,
    first_error: Option<RecordError>,
    error_count: usize,
    // Last, so that channels are closed before their context goes.
    _context: Arc<Context>,
}

const JSON_TOPICS: [&str; 11] = [
    TOPIC_TASK,
    TOPIC_BELIEFS_JSON,
    TOPIC_TREE,
    TOPIC_LLM,
    TOPIC_PRIMITIVES,
    TOPIC_MOTION,
    TOPIC_ADVISOR,
    TOPIC_ARBORIST,
    TOPIC_REPLANS,
    TOPIC_SUMMARY,
    TOPIC_LOG_JSON,
];

fn writer_error(action: &'static str, path: &Path, source: FoxgloveError) -> RecordError {
    match source {
        FoxgloveError::IoError(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            RecordError::FileExists {
                path: path.to_path_buf(),
            }
        }
        FoxgloveError::IoError(error) => RecordError::Io {
            action,
            path: path.to_path_buf(),
            error,
        },
        error => RecordError::Writer {
            action,
            path: path.to_path_buf(),
            error,
        },
    }
}

impl McapRecorder {
    /// Creates `path` (and its folder) and writes the metadata and the scenario attachment.
    ///
    /// Fails with [`RecordError::FileExists`] if anything is already at `path`.
    pub fn create(path: impl AsRef<Path>, meta: &RecordingMeta) -> Result<Self, RecordError> {
        let path = path.as_ref().to_path_buf();
        if path.symlink_metadata().is_ok() {
            return Err(RecordError::FileExists { path });
        }
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(|error| RecordError::Io {
                action: "create the folder of",
                path: path.clone(),
                error,
            })?;
        }
        let context = Context::new();
        let options = McapWriteOptions::new().compression(Some(McapCompression::Zstd));
        let writer = context
            .mcap_writer_with_options(options)
            .create_new_buffered_file(&path)
            .map_err(|e| writer_error("create", &path, e))?;
        writer
            .write_metadata(METADATA_NAME, meta.to_metadata())
            .map_err(|e| writer_error("write the metadata of", &path, e))?;
        if let (Some(text), Some(name)) = (&meta.scenario_text, meta.attachment_name()) {
            let attachment = McapAttachment {
                log_time: 0,
                create_time: 0,
                media_type: media_type(&name).to_string(),
                name,
                data: Cow::Borrowed(text.as_bytes()),
            };
            writer
                .attach(&attachment)
                .map_err(|e| writer_error("attach the scenario to", &path, e))?;
        }
        writer
            .flush()
            .map_err(|e| writer_error("flush", &path, e))?;

        let typed = |topic: &str| ChannelBuilder::new(topic).context(&context);
        let mut json = BTreeMap::new();
        for topic in JSON_TOPICS {
            let schema = json_schema(topic).unwrap_or(Value::Null);
            let name = TOPICS
                .iter()
                .find(|t| t.topic == topic)
                .map_or("", |t| t.schema_name);
            let bytes = serde_json::to_vec(&schema)
                .map_err(|error| RecordError::Encode { topic, error })?;
            let channel = typed(topic)
                .message_encoding("json")
                .schema(Schema::new(name, "jsonschema", bytes))
                .build_raw()
                .map_err(|e| writer_error("open a channel in", &path, e))?;
            json.insert(topic, channel);
        }
        let open = Open {
            scene: typed(TOPIC_SCENE).build(),
            beliefs: typed(TOPIC_BELIEFS).build(),
            tf: typed(TOPIC_TF).build(),
            pose: typed(TOPIC_ROBOT_POSE).build(),
            log: typed(TOPIC_LOG).build(),
            json,
            writer,
            task: None,
            clock: Clock::default(),
            events: 0,
            messages: BTreeMap::new(),
            first_error: None,
            error_count: 0,
            _context: context,
        };
        Ok(Self {
            path,
            state: State::Open(Box::new(open)),
        })
    }

    /// Every channel the recording can write, by topic, whether or not a message has been written on it yet
    /// (an MCAP file holds a channel's record only from its first message). A live view advertises these at
    /// the start, so that a client can subscribe to everything before the episode goes on. Empty once
    /// finished.
    pub fn channels(&self) -> Vec<ChannelSpec> {
        let State::Open(open) = &self.state else {
            return Vec::new();
        };
        let spec = |topic: &str, encoding: &str, schema: Option<&Schema>| ChannelSpec {
            topic: topic.to_string(),
            message_encoding: encoding.to_string(),
            schema: schema.cloned(),
        };
        let mut all = vec![
            spec(
                open.scene.topic(),
                open.scene.message_encoding(),
                open.scene.schema(),
            ),
            spec(
                open.beliefs.topic(),
                open.beliefs.message_encoding(),
                open.beliefs.schema(),
            ),
            spec(
                open.tf.topic(),
                open.tf.message_encoding(),
                open.tf.schema(),
            ),
            spec(
                open.pose.topic(),
                open.pose.message_encoding(),
                open.pose.schema(),
            ),
            spec(
                open.log.topic(),
                open.log.message_encoding(),
                open.log.schema(),
            ),
        ];
        all.extend(
            open.json
                .values()
                .map(|c| spec(c.topic(), c.message_encoding(), c.schema())),
        );
        all.sort_by(|a, b| a.topic.cmp(&b.topic));
        all
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether `finish` has run.
    pub fn is_finished(&self) -> bool {
        matches!(self.state, State::Finished(_))
    }

    /// Writes the summary section and footer and closes the file. Idempotent: later calls return the
    /// first call's result. Fails if writing failed at any point of the episode (the file is closed anyway).
    pub fn finish(&mut self) -> Result<RecordingStats, RecordError> {
        let state = std::mem::replace(&mut self.state, State::Finished(Err("finishing".into())));
        let result = match state {
            State::Finished(done) => {
                self.state = State::Finished(done.clone());
                return done.map_err(|message| RecordError::AlreadyFailed {
                    path: self.path.clone(),
                    message,
                });
            }
            State::Open(open) => open.close(&self.path),
        };
        self.state = State::Finished(
            result
                .as_ref()
                .map(Clone::clone)
                .map_err(ToString::to_string),
        );
        result
    }
}

impl Open {
    fn close(self, path: &Path) -> Result<RecordingStats, RecordError> {
        let Open {
            writer,
            messages,
            events,
            first_error,
            error_count,
            ..
        } = self;
        let closed = writer.close().map_err(|e| writer_error("close", path, e));
        let closed = closed.and_then(|mut w| {
            std::io::Write::flush(&mut w).map_err(|error| RecordError::Io {
                action: "flush",
                path: path.to_path_buf(),
                error,
            })
        });
        if let Some(first) = first_error {
            return Err(RecordError::Recording {
                path: path.to_path_buf(),
                count: error_count,
                first: first.to_string(),
            });
        }
        closed?;
        let bytes = std::fs::metadata(path)
            .map_err(|error| RecordError::Io {
                action: "measure",
                path: path.to_path_buf(),
                error,
            })?
            .len();
        Ok(RecordingStats {
            path: path.to_path_buf(),
            events,
            messages: messages
                .into_iter()
                .map(|(k, v)| (k.to_string(), v))
                .collect(),
            bytes,
        })
    }

    fn fail(&mut self, error: RecordError) {
        self.error_count += 1;
        if self.first_error.is_none() {
            self.first_error = Some(error);
        }
    }

    /// Simulated seconds → nanoseconds, never decreasing (non-finite or negative times repeat the last).
    fn clock(&mut self, time_s: f64) -> u64 {
        self.clock.event(time_s)
    }

    fn count(&mut self, topic: &'static str) {
        *self.messages.entry(topic).or_insert(0) += 1;
    }

    /// The event's own fields, with `time_s` added and the `event` tag removed (the topic says it).
    fn json(&mut self, topic: &'static str, event: &TimedEvent, ns: u64) {
        let body = serde_json::to_value(&event.event).and_then(|mut v| {
            if let Value::Object(map) = &mut v {
                map.remove("event");
                map.insert("time_s".into(), Value::from(event.time_s));
            }
            serde_json::to_vec(&v)
        });
        match (body, self.json.get(topic)) {
            (Ok(bytes), Some(channel)) => {
                channel.log_with_meta(&bytes, PartialMetadata { log_time: Some(ns) });
                self.count(topic);
            }
            (Err(error), _) => self.fail(RecordError::Encode { topic, error }),
            (Ok(_), None) => {}
        }
    }

    /// One frame of a motion event on `/motion`, at the frame's own time.
    fn motion_frame(
        &mut self,
        start_s: f64,
        step: u32,
        frame: &arbornav_trace::WorldSnapshot,
        ns: u64,
    ) {
        let body = serde_json::to_vec(&serde_json::json!({
            "time_s": frame.time_s,
            "step": step,
            "start_s": start_s,
            "frame": frame,
        }));
        match (body, self.json.get(TOPIC_MOTION)) {
            (Ok(bytes), Some(channel)) => {
                channel.log_with_meta(&bytes, PartialMetadata { log_time: Some(ns) });
                self.count(TOPIC_MOTION);
            }
            (Err(error), _) => self.fail(RecordError::Encode {
                topic: TOPIC_MOTION,
                error,
            }),
            (Ok(_), None) => {}
        }
    }

    fn log_line(&mut self, level: LogLevel, message: String, name: &str, ns: u64) {
        let level = match level {
            LogLevel::Debug => log::Level::Debug,
            LogLevel::Info => log::Level::Info,
            LogLevel::Warning => log::Level::Warning,
            LogLevel::Error => log::Level::Error,
        };
        let msg = Log {
            timestamp: Some(timestamp(ns)),
            level: level as i32,
            message,
            name: name.to_string(),
            file: String::new(),
            line: 0,
        };
        self.log.log_with_time(&msg, ns);
        self.count(TOPIC_LOG);
    }

    fn scene(
        &mut self,
        world: Option<&arbornav_trace::WorldSnapshot>,
        robot: Option<RobotPose>,
        ns: u64,
    ) {
        let update = scene_update(self.task.as_ref(), world, robot, ns);
        self.scene.log_with_time(&update, ns);
        self.count(TOPIC_SCENE);
        if let Some(r) = robot {
            self.tf.log_with_time(&transforms(r, ns), ns);
            self.count(TOPIC_TF);
            self.pose.log_with_time(&robot_pose(r, ns), ns);
            self.count(TOPIC_ROBOT_POSE);
        }
    }

    fn flush(&mut self, path: &Path) {
        if let Err(e) = self.writer.flush() {
            self.fail(writer_error("flush", path, e));
        }
    }

    fn record(&mut self, event: &TimedEvent, path: &Path) {
        self.events += 1;
        let ns = self.clock(event.time_s);
        let mut flush = false;
        match &event.event {
            EpisodeEvent::Started { task, .. } => {
                self.task = Some(task.clone());
                self.json(TOPIC_TASK, event, ns);
                self.scene(None, None, ns);
                flush = true;
            }
            EpisodeEvent::Observed { observation, world } => {
                self.json(TOPIC_BELIEFS_JSON, event, ns);
                self.beliefs
                    .log_with_time(&beliefs_update(observation, ns), ns);
                self.count(TOPIC_BELIEFS);
                let spec = self
                    .task
                    .as_ref()
                    .map(|t| t.robot.clone())
                    .unwrap_or_default();
                let robot = match world {
                    Some(w) => RobotPose::from_world(w),
                    None => RobotPose::from_observation(observation, &spec),
                };
                self.scene(world.as_ref(), Some(robot), ns);
            }
            EpisodeEvent::LlmCall(_) => {
                self.json(TOPIC_LLM, event, ns);
                flush = true;
            }
            EpisodeEvent::Tree(_) => self.json(TOPIC_TREE, event, ns),
            EpisodeEvent::Advice(_) => self.json(TOPIC_ADVISOR, event, ns),
            EpisodeEvent::Arborist(_) => self.json(TOPIC_ARBORIST, event, ns),
            EpisodeEvent::Replanned { .. } => self.json(TOPIC_REPLANS, event, ns),
            EpisodeEvent::Executed { world, .. } => {
                self.json(TOPIC_PRIMITIVES, event, ns);
                if let Some(w) = world {
                    self.scene(Some(w), Some(RobotPose::from_world(w)), ns);
                }
                flush = true;
            }
            EpisodeEvent::Motion { step, frames } => {
                // Each frame at its own time, as an executed world snapshot is drawn, so that Foxglove
                // plays the motion back; frames out of order or before the event are not recorded.
                for (i, frame_ns) in self.clock.motion(frames) {
                    if let Some(frame) = frames.get(i) {
                        self.motion_frame(event.time_s, *step, frame, frame_ns);
                        self.scene(Some(frame), Some(RobotPose::from_world(frame)), frame_ns);
                    }
                }
                flush = true;
            }
            EpisodeEvent::Log { level, message } => {
                self.json(TOPIC_LOG_JSON, event, ns);
                self.log_line(*level, message.clone(), LOG_NAME_PLANNER, ns);
            }
            EpisodeEvent::Finished(_) => {
                self.json(TOPIC_SUMMARY, event, ns);
                flush = true;
            }
        }
        if !matches!(
            event.event,
            EpisodeEvent::Log { .. } | EpisodeEvent::Tree(_)
        ) {
            self.log_line(
                level_of(&event.event),
                describe_event(&event.event),
                LOG_NAME_TIMELINE,
                ns,
            );
        }
        if flush {
            self.flush(path);
        }
    }
}

impl EventSink for McapRecorder {
    /// Records one event. Events after [`McapRecorder::finish`] are ignored.
    fn on_event(&mut self, event: &TimedEvent) {
        if let State::Open(open) = &mut self.state {
            open.record(event, &self.path);
        }
    }
}

impl Drop for McapRecorder {
    fn drop(&mut self) {
        if let State::Open(_) = self.state
            && let Err(e) = self.finish()
        {
            tracing::warn!("closing the recording on drop: {e}");
        }
    }
}

impl std::fmt::Debug for McapRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapRecorder")
            .field("path", &self.path)
            .field("finished", &self.is_finished())
            .finish_non_exhaustive()
    }
}
