//! The live view: `--live [ADDR]` serves a running episode over the Foxglove WebSocket protocol, so that
//! Foxglove (Open connection → Foxglove WebSocket) shows the scene, the tree and the log as it happens.
//!
//! What is served is exactly what is recorded: the episode is recorded as usual (to the `--record` file, or to
//! a temporary file), and each time the recorder completes a chunk (after the start, every language-model
//! call, every primitive and the end) the new messages are read back and published on channels with the
//! recording's topics, schemas and encodings. There is no second mapping from events to messages that could
//! drift from the recording's. `--pace-ms` sleeps after each executed primitive so that a person can watch.
//!
//! Never panics: a server that cannot bind is an error before the episode starts; a read-back that fails is
//! logged and the episode goes on.

use anyhow::{Context as _, Result};
use arbornav_planner::{EpisodeEvent, EventSink, TimedEvent};
use arbornav_record::McapRecorder;
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The default address of `--live`.
pub const DEFAULT_LIVE_ADDR: &str = "127.0.0.1:8765";

/// The last message published on a channel.
struct Latched {
    channel: Arc<RawChannel>,
    data: Vec<u8>,
    log_time: u64,
}

/// Notes that some client subscribed to something, and latches every channel: a client that subscribes
/// late (Foxglove connected in the middle of an episode, or a panel added later) is sent the channel's last
/// message at once, so that it sees the current scene, tree and task instead of nothing until the next
/// change.
#[derive(Default)]
struct Subscribed {
    any: AtomicBool,
    last: std::sync::Mutex<BTreeMap<u64, Latched>>,
}

impl Subscribed {
    /// Publishes `data` on `channel` and keeps it as the channel's last message. The lock is held while
    /// publishing, so a subscriber is sent either this message live or it latched, never an older one
    /// after it.
    fn publish(&self, channel: &Arc<RawChannel>, data: &[u8], log_time: u64) {
        let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        channel.log_with_meta(
            data,
            PartialMetadata {
                log_time: Some(log_time),
            },
        );
        last.insert(
            u64::from(channel.id()),
            Latched {
                channel: channel.clone(),
                data: data.to_vec(),
                log_time,
            },
        );
    }
}

impl ServerListener for Subscribed {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        // The server has added the subscription before calling this, so the latched message reaches it.
        let last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(l) = last.get(&u64::from(channel.id())) {
            l.channel.log_with_meta_to_sink(
                &l.data,
                PartialMetadata {
                    log_time: Some(l.log_time),
                },
                client.sink_id(),
            );
        }
        drop(last);
        self.any.store(true, Ordering::SeqCst);
    }
}

/// A Foxglove WebSocket server on its own runtime.
pub struct LiveServer {
    context: Arc<Context>,
    /// `None` once stopped.
    handle: Option<foxglove::WebSocketServerHandle>,
    subscribed: Arc<Subscribed>,
    addr: String,
}

impl LiveServer {
    /// Binds `addr` (`host:port`; port 0 picks one). Call outside async code: the server starts its own
    /// runtime.
    pub fn start(addr: &str) -> Result<Self> {
        let (host, port) = addr
            .rsplit_once(':')
            .with_context(|| format!("--live address `{addr}` is not HOST:PORT"))?;
        let port: u16 = port
            .parse()
            .with_context(|| format!("--live address `{addr}`: `{port}` is not a port number"))?;
        let host = host
            .trim_start_matches('[')
            .trim_end_matches(']')
            .to_string();
        let context = Context::new();
        let subscribed = Arc::new(Subscribed::default());
        let handle = WebSocketServer::new()
            .name("arbornav")
            .bind(host.clone(), port)
            .context(&context)
            .listener(subscribed.clone())
            .start_blocking()
            .with_context(|| format!("cannot serve the live view on {addr}"))?;
        let addr = format!("{host}:{}", handle.port());
        Ok(Self {
            context,
            handle: Some(handle),
            subscribed,
            addr,
        })
    }

    /// `ws://host:port`.
    pub fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }

    /// Connected clients.
    pub fn clients(&self) -> usize {
        self.handle.as_ref().map_or(0, |h| h.client_count())
    }

    /// Stops serving: clients are sent a close frame, and given up to two seconds to answer it, instead of
    /// seeing their connection reset.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        let Some(handle) = self.handle.take() else {
            return;
        };
        let shutdown = handle.stop();
        let (done, wait) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            shutdown.wait_blocking();
            let _ = done.send(());
        });
        let _ = wait.recv_timeout(Duration::from_secs(2));
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// A live channel like the recording's `spec`.
fn live_channel(
    context: &Arc<Context>,
    spec: &arbornav_record::ChannelSpec,
) -> Result<Arc<RawChannel>, String> {
    let mut builder = ChannelBuilder::new(spec.topic.clone())
        .context(context)
        .message_encoding(spec.message_encoding.clone());
    if let Some(s) = &spec.schema {
        builder = builder.schema(s.clone());
    }
    builder
        .build_raw()
        .map_err(|e| format!("{}: {e}", spec.topic))
}

/// An [`EventSink`] that records an episode and publishes each completed part of the recording live.
pub struct LiveSink {
    recorder: McapRecorder,
    path: PathBuf,
    context: Arc<Context>,
    subscribed: Arc<Subscribed>,
    /// Live channels by topic: every channel of the recording, advertised from the start.
    channels: BTreeMap<String, Arc<RawChannel>>,
    /// Messages of the recording already published.
    published: usize,
    pace: Option<Duration>,
    /// How long to wait at the start for a client to subscribe.
    wait_for_client: Duration,
    waited: bool,
    /// The first read-back error (later ones are not repeated).
    error: Option<String>,
    _temp: Option<tempfile::TempDir>,
}

impl LiveSink {
    /// Publishes `recorder`'s file (at `path`) on `server` as it grows. `temp` keeps a temporary folder
    /// alive for as long as the sink.
    pub fn new(
        server: &LiveServer,
        recorder: McapRecorder,
        pace: Option<Duration>,
        wait_for_client: Duration,
        temp: Option<tempfile::TempDir>,
    ) -> Self {
        let mut channels = BTreeMap::new();
        let mut error = None;
        for spec in recorder.channels() {
            match live_channel(&server.context, &spec) {
                Ok(c) => {
                    channels.insert(spec.topic, c);
                }
                Err(e) => {
                    error.get_or_insert(e);
                }
            }
        }
        Self {
            path: recorder.path().to_path_buf(),
            recorder,
            context: server.context.clone(),
            subscribed: server.subscribed.clone(),
            channels,
            published: 0,
            pace,
            wait_for_client,
            waited: false,
            error,
            _temp: temp,
        }
    }

    /// A temporary recording file for a live view without `--record`.
    pub fn temp_recording() -> Result<(tempfile::TempDir, PathBuf)> {
        let dir = tempfile::Builder::new()
            .prefix("arbornav-live-")
            .tempdir()
            .context("cannot create a temporary folder for the live view")?;
        let path = dir.path().join("live.mcap");
        Ok((dir, path))
    }

    /// The recorder, to finish it.
    pub fn recorder_mut(&mut self) -> &mut McapRecorder {
        &mut self.recorder
    }

    /// The first problem publishing, if any.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// Reads the recording and publishes the messages not yet published.
    fn publish_new(&mut self) {
        if let Err(e) = self.try_publish_new() {
            self.error.get_or_insert(e);
        }
    }

    fn try_publish_new(&mut self) -> Result<(), String> {
        let bytes =
            std::fs::read(&self.path).map_err(|e| format!("{}: {e}", self.path.display()))?;
        let stream = mcap::MessageStream::new(&bytes).map_err(|e| e.to_string())?;
        // The file is still being written: the stream ends with an error where the open part begins.
        for (i, message) in stream.enumerate() {
            let Ok(message) = message else { break };
            if i < self.published {
                continue;
            }
            self.published = i + 1;
            let channel = match self.channels.get(&message.channel.topic) {
                Some(c) => c.clone(),
                None => {
                    let c = &message.channel;
                    let spec = arbornav_record::ChannelSpec {
                        topic: c.topic.clone(),
                        message_encoding: c.message_encoding.clone(),
                        schema: c.schema.as_ref().map(|s| {
                            Schema::new(s.name.clone(), s.encoding.clone(), s.data.to_vec())
                        }),
                    };
                    let raw = live_channel(&self.context, &spec)?;
                    self.channels.insert(c.topic.clone(), raw.clone());
                    raw
                }
            };
            self.subscribed
                .publish(&channel, &message.data, message.log_time);
        }
        Ok(())
    }

    fn wait_for_subscriber(&mut self) {
        if self.waited {
            return;
        }
        self.waited = true;
        let until = Instant::now() + self.wait_for_client;
        while !self.subscribed.any.load(Ordering::SeqCst) && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl EventSink for LiveSink {
    fn on_event(&mut self, event: &TimedEvent) {
        self.recorder.on_event(event);
        // The recorder completes a chunk after these (see McapRecorder): what they wrote can be read back.
        let completes_chunk = matches!(
            event.event,
            EpisodeEvent::Started { .. }
                | EpisodeEvent::LlmCall(_)
                | EpisodeEvent::Executed { .. }
                | EpisodeEvent::Motion { .. }
                | EpisodeEvent::Finished(_)
        );
        if completes_chunk {
            self.publish_new();
        }
        if matches!(event.event, EpisodeEvent::Started { .. }) {
            self.wait_for_subscriber();
        }
        if let (EpisodeEvent::Executed { .. }, Some(p)) = (&event.event, self.pace) {
            std::thread::sleep(p);
        }
    }
}

/// `bench --live`: a [`crate::Progress`] that, as each episode finishes, replays its recording to the live
/// view (events in order through a [`LiveSink`], so that the messages are the recording's own), pausing
/// `pace` after each primitive. The benchmark's own progress output goes on as before.
pub struct LiveReplay {
    inner: Arc<dyn crate::Progress>,
    server: LiveServer,
    out_dir: PathBuf,
    pace: Option<Duration>,
    wait_for_client: Duration,
    first: AtomicBool,
}

impl LiveReplay {
    pub fn new(
        inner: Arc<dyn crate::Progress>,
        server: LiveServer,
        out_dir: PathBuf,
        pace: Option<Duration>,
        wait_for_client: Duration,
    ) -> Self {
        Self {
            inner,
            server,
            out_dir,
            pace,
            wait_for_client,
            first: AtomicBool::new(true),
        }
    }

    fn replay(&self, rel: &str) -> Result<()> {
        let recorded = arbornav_record::read_episode(self.out_dir.join(rel))?;
        let (temp, path) = LiveSink::temp_recording()?;
        let recorder = McapRecorder::create(&path, &recorded.meta)?;
        let wait = if self.first.swap(false, Ordering::SeqCst) {
            self.wait_for_client
        } else {
            Duration::ZERO
        };
        let mut sink = LiveSink::new(&self.server, recorder, self.pace, wait, Some(temp));
        for event in &recorded.events {
            sink.on_event(event);
        }
        sink.recorder_mut().finish()?;
        if let Some(e) = sink.error() {
            anyhow::bail!("{e}");
        }
        Ok(())
    }
}

impl crate::Progress for LiveReplay {
    fn start(&self, total: u64, already_done: u64) {
        self.inner.start(total, already_done);
        self.inner.message(&format!(
            "live view: {} (Foxglove: Open connection → Foxglove WebSocket); each episode is replayed there as it finishes",
            self.server.url()
        ));
    }

    fn episode_done(&self, line: &crate::results::EpisodeLine, totals: &crate::Totals) {
        self.inner.episode_done(line, totals);
        if let Some(rel) = &line.mcap
            && let Err(e) = self.replay(rel)
        {
            self.inner
                .message(&format!("live view: {} not shown: {e:#}", line.key.stem()));
        }
    }

    fn message(&self, text: &str) {
        self.inner.message(text);
    }

    fn finish(&self) {
        self.inner.finish();
    }
}
