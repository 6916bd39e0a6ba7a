//! Reading an episode back from its MCAP file: metadata, scenario, and the events of the arbornav channels.
//!
//! Reads sequentially, so a file without a footer (a process killed mid-episode) gives every complete
//! chunk; the first broken record ends the read with a note, and [`Integrity`] says what the file lacks:
//! nothing, only its index (every message is there), its end (cut), or a damaged record (corrupt).
//! Never panics on any input.

use crate::RecordError;
use crate::meta::{METADATA_NAME, RecordingMeta};
use crate::timeline::timeline_line;
use crate::topics::*;
use arbornav_core::{Primitive, SkillOutcome, TaskSpec};
use arbornav_llm::{ChatRequest, ChatResponse};
use arbornav_trace::{EpisodeEvent, EpisodeSummary, LlmCallRecord, TimedEvent};
use arbornav_trace::{NodeId, WorldSnapshot};
use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One executed primitive as recorded on `/primitives`.
#[derive(Clone, Debug, PartialEq)]
pub struct ExecutedPrimitive {
    pub time_s: f64,
    pub step: u32,
    pub node: Option<NodeId>,
    pub primitive: Primitive,
    pub outcome: SkillOutcome,
    pub world: Option<WorldSnapshot>,
}

/// What state a recording's bytes are in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integrity {
    /// Every record, the footer and the closing magic are there and check.
    Complete,
    /// The data section is complete (its end record was read: every message is there), but what
    /// follows it (summary, index, footer, closing magic) is cut or damaged. Foxglove and the official
    /// readers may refuse the file; replay and rerun work.
    IndexIncomplete,
    /// The file ends inside the data section (a process killed mid-episode): every complete chunk was
    /// read, later events are missing.
    Truncated,
    /// A record inside the file is damaged (bad chunk CRC, a chunk that does not decompress, a record
    /// that does not parse): reading stopped there, later events are missing.
    Corrupt,
}

impl Integrity {
    pub fn as_str(self) -> &'static str {
        match self {
            Integrity::Complete => "complete",
            Integrity::IndexIncomplete => "index incomplete",
            Integrity::Truncated => "truncated",
            Integrity::Corrupt => "corrupt",
        }
    }

    /// Whether every recorded message was read (the file may still lack its index).
    pub fn data_complete(self) -> bool {
        matches!(self, Integrity::Complete | Integrity::IndexIncomplete)
    }
}

impl std::fmt::Display for Integrity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// An episode as read back from its recording.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedEpisode {
    /// The metadata, with `scenario_text` from the attachment.
    pub meta: RecordingMeta,
    /// The episode's events in recorded order, exactly as recorded, rebuilt from the arbornav JSON
    /// channels (`/log` is a readable view only).
    pub events: Vec<TimedEvent>,
    /// Every language-model call, in order.
    pub llm_calls: Vec<LlmCallRecord>,
    /// Every executed primitive with its outcome, in order.
    pub primitives: Vec<ExecutedPrimitive>,
    /// The result, `None` if the episode did not finish (or the file was cut before it).
    pub summary: Option<EpisodeSummary>,
    /// Messages read per topic.
    pub message_counts: BTreeMap<String, u64>,
    /// Some messages may be missing: the file was cut inside its data section or a record in it is
    /// damaged ([`Integrity::Truncated`] or [`Integrity::Corrupt`]); only what came before was read.
    pub truncated: bool,
    /// What state the file is in (complete, index incomplete, truncated, corrupt).
    pub integrity: Integrity,
    /// What was skipped or odd (a message that did not decode, where the file broke off).
    pub notes: Vec<String>,
}

impl RecordedEpisode {
    /// The task of the episode, from its `started` event.
    pub fn task(&self) -> Option<&TaskSpec> {
        self.events.iter().find_map(|e| match &e.event {
            EpisodeEvent::Started { task, .. } => Some(task),
            _ => None,
        })
    }

    /// (request, response) of every call that got an answer, in call order: what a replay model needs
    /// to answer the planner the same way again. Failed calls have no response and are left out (a replay
    /// without an answer for a request fails, as the original call did).
    pub fn replay_pairs(&self) -> Vec<(ChatRequest, ChatResponse)> {
        self.llm_calls
            .iter()
            .filter_map(|c| c.response.as_ref().map(|r| (c.request.clone(), r.clone())))
            .collect()
    }

    /// One line per event ("    3.20 s  step 2 push_to red_box -> ...: ok, ..."), then one per note.
    pub fn timeline(&self) -> Vec<String> {
        let mut lines: Vec<String> = self.events.iter().map(timeline_line).collect();
        match self.integrity {
            Integrity::Complete => {}
            Integrity::IndexIncomplete => lines.push(
                "(recording's index is incomplete: every message is present, the footer is missing or damaged)"
                    .to_string(),
            ),
            Integrity::Truncated => {
                lines.push("(recording truncated: the episode's end is missing)".to_string())
            }
            Integrity::Corrupt => lines.push(
                "(recording corrupt: reading stopped at a damaged record; later events are missing)"
                    .to_string(),
            ),
        }
        lines.extend(self.notes.iter().map(|n| format!("note: {n}")));
        lines
    }
}

/// Reads an episode recording. A truncated file is read up to its last complete chunk (`truncated` set).
///
/// Fails if the file cannot be read, is not MCAP, or has no `arbornav` metadata.
pub fn read_episode(path: impl AsRef<Path>) -> Result<RecordedEpisode, RecordError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|error| RecordError::Io {
        action: "read",
        path: path.to_path_buf(),
        error,
    })?;
    read_episode_bytes(&bytes, path)
}

/// [`read_episode`] from bytes in memory; `path` only names the source in errors.
pub fn read_episode_bytes(
    bytes: &[u8],
    path: impl AsRef<Path>,
) -> Result<RecordedEpisode, RecordError> {
    let path = path.as_ref().to_path_buf();
    let mut scan = Scan::default();
    let (offset, broke) = walk_records(bytes, &mut |record| scan.record(record));
    if !scan.header_seen {
        let reason = broke.map_or_else(|| "no header record".to_string(), |(why, _)| why);
        return Err(RecordError::NotMcap { path, reason });
    }
    let integrity = match &broke {
        None if scan.footer_seen => Integrity::Complete,
        // Every record up to the data section's end was read: only the index part is missing.
        _ if scan.data_end_seen => Integrity::IndexIncomplete,
        Some((_, false)) => Integrity::Corrupt,
        _ => Integrity::Truncated,
    };
    if let Some((why, _)) = &broke {
        scan.notes.push(format!(
            "reading stopped near byte {offset} of {}: {why}",
            bytes.len()
        ));
    } else if !scan.footer_seen {
        scan.notes
            .push("the file ends without a footer".to_string());
    }
    scan.finish(path, integrity)
}

/// One message as stored, decompressed: its topic, log time and payload bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RawMessage {
    pub topic: String,
    pub log_time_ns: u64,
    pub data: Vec<u8>,
}

/// Every message of an MCAP file in file order, decompressed from its chunks, for checks over the bytes
/// a recording actually holds (e.g. that no secret is in any of them). Reads sequentially up to the first
/// broken record, like [`read_episode_bytes`]; fails only when the bytes are not MCAP at all.
pub fn read_messages(bytes: &[u8], path: impl AsRef<Path>) -> Result<Vec<RawMessage>, RecordError> {
    let mut channels: BTreeMap<u16, String> = BTreeMap::new();
    let mut out = Vec::new();
    let mut header_seen = false;
    let (_, broke) = walk_records(bytes, &mut |record| match record {
        Record::Header(_) => header_seen = true,
        Record::Channel(c) => {
            channels.insert(c.id, c.topic);
        }
        Record::Message { header, data } => out.push(RawMessage {
            topic: channels
                .get(&header.channel_id)
                .cloned()
                .unwrap_or_default(),
            log_time_ns: header.log_time,
            data: data.into_owned(),
        }),
        _ => {}
    });
    match broke {
        Some((reason, _)) if !header_seen => Err(RecordError::NotMcap {
            path: path.as_ref().to_path_buf(),
            reason,
        }),
        _ => Ok(out),
    }
}

/// Reads the records of `bytes` in file order, those inside chunks included, and hands each to `visit`.
/// Returns how many bytes were consumed and, if reading stopped at a
/// broken record, why and whether because the bytes ran out (a cut) rather than a damaged record.
///
/// Chunks are taken whole from the MCAP reader and decompressed and read here, within the sizes their
/// headers give (found by the `fuzz/` target `mcap_reader`): mcap 0.26's reader subtracts a record's length
/// from what is left of an uncompressed chunk without a check, so a record claiming more than its chunk
/// holds overflowed (a panic in a debug build, reading past the chunk in a release one), and its chunk
/// reader allocates whatever length a damaged record in a compressed chunk claims. A chunk's records are
/// only visited once the whole chunk has read and passed its CRC, as the reader's CRC pre-validation did.
fn walk_records(
    bytes: &[u8],
    visit: &mut dyn FnMut(Record<'_>),
) -> (usize, Option<(String, bool)>) {
    // Decompressed chunks may be larger than the file; a corrupt size must not allocate without bound.
    let limit = bytes.len().saturating_mul(64).max(64 << 20);
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_record_length_limit(limit),
    );
    let mut rest = bytes;
    let mut broke: Option<(String, bool)> = None;
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let n = need.min(rest.len());
                let (head, tail) = rest.split_at(n);
                reader.insert(n).copy_from_slice(head);
                reader.notify_read(n);
                rest = tail;
            }
            Ok(LinearReadEvent::Record { opcode, data }) => {
                let record = match mcap::parse_record(opcode, data) {
                    Ok(Record::Chunk { header, data }) => match chunk_records(header, &data, limit)
                    {
                        Ok(records) => {
                            records.into_iter().for_each(&mut *visit);
                            continue;
                        }
                        Err(why) => {
                            broke = Some((why, false));
                            break;
                        }
                    },
                    Ok(record) => record,
                    Err(e) => {
                        broke = Some((
                            format!("record with opcode {opcode:#04x} does not parse: {e}"),
                            false,
                        ));
                        break;
                    }
                };
                visit(record);
            }
            Err(e) => {
                let cut = matches!(e, mcap::McapError::UnexpectedEof);
                broke = Some((e.to_string(), cut));
                break;
            }
        }
    }
    (bytes.len() - rest.len(), broke)
}

/// The records of one chunk, or why it cannot be read (a bad CRC, a record that does not fit, a size
/// over `limit`).
fn chunk_records(
    header: mcap::records::ChunkHeader,
    data: &[u8],
    limit: usize,
) -> Result<Vec<Record<'static>>, String> {
    let too_large = |size: u64| usize::try_from(size).map_or(true, |s| s > limit);
    if too_large(header.uncompressed_size) {
        return Err(format!(
            "a chunk claims {} bytes uncompressed, more than a file of this size can hold",
            header.uncompressed_size
        ));
    }
    // Within `limit`, checked above.
    let size = usize::try_from(header.uncompressed_size).unwrap_or(usize::MAX);
    let plain: std::borrow::Cow<'_, [u8]> = match header.compression.as_str() {
        "" => data.into(),
        // Decompressed here into at most the size the header gives (mcap's own chunk reader allocates
        // whatever length a damaged record inside claims).
        "zstd" => zstd::bulk::decompress(data, size)
            .map_err(|e| format!("a zstd chunk does not decompress: {e}"))?
            .into(),
        "lz4" => {
            use std::io::Read;
            let mut out = Vec::new();
            lz4::Decoder::new(data)
                .and_then(|d| {
                    d.take(header.uncompressed_size.saturating_add(1))
                        .read_to_end(&mut out)
                })
                .map_err(|e| format!("an lz4 chunk does not decompress: {e}"))?;
            out.into()
        }
        other => return Err(format!("chunk compression `{other}` is not supported")),
    };
    if plain.len() != size {
        return Err(format!(
            "a chunk holds {} bytes of records, its header says {size}",
            plain.len()
        ));
    }
    if header.uncompressed_crc != 0 {
        let calculated = crc32fast::hash(&plain);
        if calculated != header.uncompressed_crc {
            return Err(format!(
                "bad chunk CRC: saved {:#010x}, calculated {calculated:#010x}",
                header.uncompressed_crc
            ));
        }
    }
    let mut records = Vec::new();
    let mut rest: &[u8] = &plain;
    while !rest.is_empty() {
        let Some((&[opcode, l0, l1, l2, l3, l4, l5, l6, l7], body)) = rest.split_first_chunk::<9>()
        else {
            return Err(format!(
                "a record in a chunk is cut in its opcode and length ({} bytes left)",
                rest.len()
            ));
        };
        let len = u64::from_le_bytes([l0, l1, l2, l3, l4, l5, l6, l7]);
        let Some((record, tail)) = usize::try_from(len)
            .ok()
            .and_then(|len| body.split_at_checked(len))
        else {
            return Err(format!(
                "a record with opcode {opcode:#04x} in a chunk claims {len} bytes, the chunk has {} left",
                body.len()
            ));
        };
        let record = mcap::parse_record(opcode, record).map_err(|e| {
            format!("record with opcode {opcode:#04x} in a chunk does not parse: {e}")
        })?;
        records.push(record.into_owned());
        rest = tail;
    }
    Ok(records)
}

#[derive(Default)]
struct Scan {
    header_seen: bool,
    data_end_seen: bool,
    footer_seen: bool,
    channels: BTreeMap<u16, String>,
    metadata: Option<BTreeMap<String, String>>,
    attachments: Vec<(String, Vec<u8>)>,
    events: Vec<TimedEvent>,
    counts: BTreeMap<String, u64>,
    notes: Vec<String>,
}

/// The `event` tag of the events each arbornav JSON topic carries.
fn tag_of(topic: &str) -> Option<&'static str> {
    Some(match topic {
        TOPIC_TASK => "started",
        TOPIC_BELIEFS_JSON => "observed",
        TOPIC_LLM => "llm_call",
        TOPIC_TREE => "tree",
        TOPIC_ADVISOR => "advice",
        TOPIC_ARBORIST => "arborist",
        TOPIC_REPLANS => "replanned",
        TOPIC_PRIMITIVES => "executed",
        TOPIC_SUMMARY => "finished",
        TOPIC_LOG_JSON => "log",
        _ => return None,
    })
}

impl Scan {
    fn record(&mut self, record: Record<'_>) {
        match record {
            Record::Header(_) => self.header_seen = true,
            Record::Footer(_) => self.footer_seen = true,
            Record::DataEnd(_) => self.data_end_seen = true,
            Record::Channel(c) => {
                self.channels.insert(c.id, c.topic);
            }
            Record::Metadata(m) if m.name == METADATA_NAME => self.metadata = Some(m.metadata),
            Record::Attachment { header, data, .. } => {
                self.attachments.push((header.name, data.into_owned()))
            }
            Record::Message { header, data } => {
                let Some(topic) = self.channels.get(&header.channel_id).cloned() else {
                    self.notes.push(format!(
                        "a message names unknown channel {}",
                        header.channel_id
                    ));
                    return;
                };
                let n = self.counts.entry(topic.clone()).or_insert(0);
                *n += 1;
                let index = *n;
                if topic == TOPIC_MOTION {
                    match decode_motion_frame(&data) {
                        Ok(m) => self.motion_frame(m),
                        Err(e) => self
                            .notes
                            .push(format!("{topic} message {index} skipped: {e}")),
                    }
                } else if let Some(tag) = tag_of(&topic) {
                    match decode_json_event(&data, tag) {
                        Ok(event) => self.events.push(event),
                        Err(e) => self
                            .notes
                            .push(format!("{topic} message {index} skipped: {e}")),
                    }
                }
            }
            _ => {}
        }
    }

    /// Appends a `/motion` frame to the motion event it belongs to: the last event, if it is the motion
    /// of the same step started at the same time (the recorder writes a motion's frames one after the
    /// other), else a new motion event.
    fn motion_frame(&mut self, m: MotionFrame) {
        if let Some(TimedEvent {
            time_s,
            event: EpisodeEvent::Motion { step, frames },
        }) = self.events.last_mut()
            && *step == m.step
            && time_s.to_bits() == m.start_s.to_bits()
        {
            frames.push(m.frame);
            return;
        }
        self.events.push(TimedEvent {
            time_s: m.start_s,
            event: EpisodeEvent::Motion {
                step: m.step,
                frames: vec![m.frame],
            },
        });
    }

    fn finish(
        mut self,
        path: PathBuf,
        integrity: Integrity,
    ) -> Result<RecordedEpisode, RecordError> {
        let Some(metadata) = self.metadata.take() else {
            return Err(RecordError::NotAnEpisode {
                path,
                reason: format!("no `{METADATA_NAME}` metadata record"),
            });
        };
        let mut meta = RecordingMeta::from_metadata(&metadata)
            .map_err(|reason| RecordError::NotAnEpisode { path, reason })?;
        let attachment = match &meta.scenario_file_name {
            Some(name) => self.attachments.iter().find(|(n, _)| n == name),
            None => self.attachments.first(),
        };
        if let Some((name, data)) = attachment {
            match String::from_utf8(data.clone()) {
                Ok(text) => {
                    meta.scenario_file_name = Some(name.clone());
                    meta.scenario_text = Some(text);
                }
                Err(_) => self
                    .notes
                    .push(format!("attachment {name} is not UTF-8 text")),
            }
        }
        let mut llm_calls = Vec::new();
        let mut primitives = Vec::new();
        let mut summary = None;
        for e in &self.events {
            match &e.event {
                EpisodeEvent::LlmCall(c) => llm_calls.push(c.clone()),
                EpisodeEvent::Executed {
                    step,
                    node,
                    primitive,
                    outcome,
                    world,
                } => primitives.push(ExecutedPrimitive {
                    time_s: e.time_s,
                    step: *step,
                    node: *node,
                    primitive: primitive.clone(),
                    outcome: outcome.clone(),
                    world: world.clone(),
                }),
                EpisodeEvent::Finished(s) => summary = Some(s.clone()),
                _ => {}
            }
        }
        Ok(RecordedEpisode {
            meta,
            events: self.events,
            llm_calls,
            primitives,
            summary,
            message_counts: self.counts,
            truncated: !integrity.data_complete(),
            integrity,
            notes: self.notes,
        })
    }
}

/// One message of `/motion`.
struct MotionFrame {
    step: u32,
    start_s: f64,
    frame: WorldSnapshot,
}

fn decode_motion_frame(data: &[u8]) -> Result<MotionFrame, String> {
    let mut value: Value = serde_json::from_slice(data).map_err(|e| format!("not JSON: {e}"))?;
    let step = value
        .get("step")
        .and_then(Value::as_u64)
        .and_then(|s| u32::try_from(s).ok())
        .ok_or("no integer `step`")?;
    let start_s = value
        .get("start_s")
        .and_then(Value::as_f64)
        .ok_or("no numeric `start_s`")?;
    let frame = value
        .get_mut("frame")
        .map(Value::take)
        .ok_or("no `frame`")?;
    let frame: WorldSnapshot =
        serde_json::from_value(frame).map_err(|e| format!("not a motion frame: {e}"))?;
    Ok(MotionFrame {
        step,
        start_s,
        frame,
    })
}

fn decode_json_event(data: &[u8], tag: &str) -> Result<TimedEvent, String> {
    let mut value: Value = serde_json::from_slice(data).map_err(|e| format!("not JSON: {e}"))?;
    let Value::Object(map) = &mut value else {
        return Err("not a JSON object".to_string());
    };
    let time_s = map
        .remove("time_s")
        .and_then(|t| t.as_f64())
        .ok_or("no numeric `time_s`")?;
    map.insert("event".to_string(), Value::from(tag));
    let event: EpisodeEvent =
        serde_json::from_value(value).map_err(|e| format!("not a `{tag}` event: {e}"))?;
    Ok(TimedEvent { time_s, event })
}
