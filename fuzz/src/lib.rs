//! The fuzz harnesses of arbornav: what each target does with its input, as plain functions, so that the
//! targets (`fuzz_targets/`) stay one line each and a crash found by one can be replayed from a test.
//!
//! Every harness feeds untrusted bytes to the code that reads them in a real run and asserts only what
//! must hold for any input: no panic, and (where cheap) that an accepted value's own invariants hold.
//! Inputs come from files, model answers and recordings, so none of them may panic the reader.

use arbornav_core::Environment;
use arbornav_llm::{
    BackendInfo, ChatModel, ChatRequest, ChatResponse, LlmError, Usage, UsageSource,
};
use arbornav_planner::{EventSink, Method, OfflineModel, Planner, TimedEvent};
use arbornav_sim::{PerfectEnv, Scenario};
use serde_json::Value;
use std::path::Path;
use std::sync::{Mutex, OnceLock};

/// Separates the answers of one planner input (ASCII record separator).
pub const ANSWER_SEPARATOR: u8 = 0x1e;
/// An answer that starts with this byte is a failed call (a transport error), not a text.
pub const FAILED_CALL: u8 = 0x15;
/// The model id calls are counted as.
const TOKEN_MODEL: &str = "gpt-4o-2024-05-13";

/// A scenario file: parsed and validated, then, when accepted, described, turned into its task, and
/// built into a perfect-controller world that is observed once (the world builder must take whatever
/// the validator accepts).
pub fn scenario(data: &[u8]) {
    let Ok(scenario) = Scenario::from_bytes(data, "fuzz.toml") else {
        return;
    };
    let _ = scenario.describe();
    let _ = scenario.task();
    let mut env = PerfectEnv::new(&scenario, 0);
    let obs = env.observe();
    assert!(obs.time_s.is_finite());
    let _ = env.snapshot();
    let _ = env.goal_reached();
}

/// One answer text as the OpenAI-compatible client reads it: the JSON value in it (bare, fenced, after a
/// preamble), validated against every role's answer schema, and its tokens counted (as for a server that
/// reports no usage).
pub fn llm_answer(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    if let Some(value) = arbornav_llm::extract_json(&text) {
        for schema in role_schemas() {
            let _ = arbornav_llm::validate_json(schema, &value);
        }
    }
    let _ = arbornav_llm::count_tokens(TOKEN_MODEL, &text);
}

/// A whole episode planned on answers taken from the input. Byte 0 picks the scenario (S1..S4), byte 1
/// the method, byte 2 the planner's seed (bits 1-7) and whether answers are checked against the schema
/// first (bit 0: as the HTTP client does) or handed to the planner as parsed (as a hand-edited cassette
/// would be). The rest are the answers of the
/// episode's calls in order, separated by [`ANSWER_SEPARATOR`]; when they run out every call fails, so the
/// episode ends after three failed calls in a row. Every event is serialized and described, as the
/// recorder and `replay` do.
pub fn planner_answers(data: &[u8]) {
    let [scenario_byte, method_byte, flags, rest @ ..] = data else {
        return;
    };
    let names = arbornav_sim::builtin_names();
    let Some(name) = names.get(usize::from(*scenario_byte) % names.len().max(1)) else {
        return;
    };
    let Ok(scenario) = Scenario::builtin(name) else {
        return;
    };
    let method = Method::ALL[usize::from(*method_byte) % Method::ALL.len()];
    let model = ScriptedModel {
        answers: Mutex::new(
            rest.split(|b| *b == ANSWER_SEPARATOR)
                .map(<[u8]>::to_vec)
                .collect(),
        ),
        validate: flags & 1 == 1,
    };
    let Ok(planner) = Planner::builder()
        .method(method)
        .model(std::sync::Arc::new(model))
        .seed(u64::from(*flags >> 1))
        .build()
    else {
        return;
    };
    let mut env = PerfectEnv::new(&scenario, 0);
    let mut sink = DescribingSink;
    let result = futures::executor::block_on(planner.run_episode(&mut env, &mut sink));
    if let Ok(summary) = result {
        assert!(summary.plan_length <= scenario.max_primitives);
        assert!(summary.cost_usd.is_finite() && summary.cost_usd >= 0.0);
    }
}

/// A recording's bytes as `replay` and the report read them: the episode (metadata, events, integrity),
/// its timeline and replay pairs, and every raw message.
pub fn mcap_reader(data: &[u8]) {
    let path = Path::new("fuzz.mcap");
    if let Ok(episode) = arbornav_record::read_episode_bytes(data, path) {
        let _ = episode.timeline();
        let _ = episode.replay_pairs();
        let _ = episode.task();
    }
    let _ = arbornav_record::read_messages(data, path);
}

/// The answer schemas the planner sends, one per role that was asked, captured once from offline episodes.
pub fn role_schemas() -> &'static [Value] {
    static SCHEMAS: OnceLock<Vec<Value>> = OnceLock::new();
    SCHEMAS.get_or_init(|| {
        let mut schemas: Vec<Value> = offline_calls()
            .iter()
            .filter_map(|(request, _)| request.schema.as_ref().map(|s| s.schema.clone()))
            .collect();
        schemas.sort_by_key(Value::to_string);
        schemas.dedup();
        schemas
    })
}

/// Every call of the offline backend in one episode of each built-in scenario and method: the requests and
/// the answer texts. Seeds the corpora (real answers are the best start for mutation).
pub fn offline_calls() -> Vec<(ChatRequest, String)> {
    let mut calls = Vec::new();
    for name in arbornav_sim::builtin_names() {
        for method in Method::ALL {
            calls.extend(offline_episode(name, method));
        }
    }
    calls
}

/// The calls of one offline episode (seed 0) of the built-in scenario `name` with `method`, in order.
fn offline_episode(name: &str, method: Method) -> Vec<(ChatRequest, String)> {
    let Ok(scenario) = Scenario::builtin(name) else {
        return Vec::new();
    };
    let capture = Capture::default();
    let log = capture.calls.clone();
    let Ok(planner) = Planner::builder()
        .method(method)
        .model(std::sync::Arc::new(capture))
        .seed(0)
        .build()
    else {
        return Vec::new();
    };
    let mut env = PerfectEnv::new(&scenario, 0);
    let _ =
        futures::executor::block_on(planner.run_episode(&mut env, &mut arbornav_planner::NullSink));
    log.lock()
        .map(|mut l| std::mem::take(&mut *l))
        .unwrap_or_default()
}

/// The offline backend, keeping each request and answer text.
#[derive(Default)]
struct Capture {
    inner: OfflineModel,
    calls: std::sync::Arc<Mutex<Vec<(ChatRequest, String)>>>,
}

#[async_trait::async_trait]
impl ChatModel for Capture {
    async fn complete(&self, request: &ChatRequest) -> Result<ChatResponse, LlmError> {
        let response = self.inner.complete(request).await?;
        if let Ok(mut calls) = self.calls.lock() {
            calls.push((request.clone(), response.text.clone()));
        }
        Ok(response)
    }
    fn info(&self) -> BackendInfo {
        self.inner.info()
    }
}

/// Answers each call with the next scripted text.
struct ScriptedModel {
    answers: Mutex<std::collections::VecDeque<Vec<u8>>>,
    validate: bool,
}

#[async_trait::async_trait]
impl ChatModel for ScriptedModel {
    async fn complete(&self, request: &ChatRequest) -> Result<ChatResponse, LlmError> {
        let next = self.answers.lock().ok().and_then(|mut a| a.pop_front());
        let Some(bytes) = next else {
            return Err(LlmError::Other("no more scripted answers".into()));
        };
        if bytes.first() == Some(&FAILED_CALL) {
            return Err(LlmError::Other("scripted transport failure".into()));
        }
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let usage = Usage {
            prompt_tokens: 100,
            cached_prompt_tokens: 0,
            completion_tokens: arbornav_llm::count_tokens(TOKEN_MODEL, &text),
            source: UsageSource::Reported,
        };
        let json = arbornav_llm::extract_json(&text);
        if self.validate
            && let Some(schema) = &request.schema
        {
            let checked = match &json {
                Some(v) => arbornav_llm::validate_json(&schema.schema, v),
                None => Err("no JSON value".to_owned()),
            };
            if let Err(reason) = checked {
                return Err(LlmError::InvalidAnswer {
                    reason,
                    raw: text,
                    attempts: 1,
                    usage,
                });
            }
        }
        Ok(ChatResponse {
            text,
            json,
            usage,
            model: "fuzz".into(),
            latency: std::time::Duration::ZERO,
            attempts: 1,
        })
    }
    fn info(&self) -> BackendInfo {
        BackendInfo {
            backend: "fuzz".into(),
            model: "fuzz".into(),
            endpoint: None,
        }
    }
}

/// Serializes and describes every event, as the recorder and the timeline do.
struct DescribingSink;

impl EventSink for DescribingSink {
    fn on_event(&mut self, event: &TimedEvent) {
        let _ = serde_json::to_string(event);
        let _ = arbornav_record::timeline_line(event);
    }
}

/// Run once before a target's first input: with `ARBORNAV_FUZZ_WRITE_SEEDS=DIR` set, writes the seed
/// corpora under DIR ([`write_seeds`]) — from the instrumented target, so that no uninstrumented build of
/// the whole tree is needed for it — and exits.
pub fn init() {
    if let Some(dir) = std::env::var_os("ARBORNAV_FUZZ_WRITE_SEEDS") {
        match write_seeds(Path::new(&dir)) {
            Ok(n) => {
                println!("{n} seed files under {}", Path::new(&dir).display());
                std::process::exit(0);
            }
            Err(e) => {
                eprintln!("cannot write seeds: {e}");
                std::process::exit(1);
            }
        }
    }
}

/// Writes the seed corpora under `root/<target>/`: the built-in scenarios, the offline backend's answers
/// (one file each for `llm_answer`, one episode's worth each for `planner_answers`) and a recording of one
/// offline episode per scenario. Returns how many files it wrote.
pub fn write_seeds(root: &Path) -> std::io::Result<usize> {
    let mut written = 0;
    let mut put = |target: &str, name: String, bytes: &[u8]| -> std::io::Result<()> {
        let dir = root.join(target);
        std::fs::create_dir_all(&dir)?;
        std::fs::write(dir.join(name), bytes)?;
        written += 1;
        Ok(())
    };
    for name in arbornav_sim::builtin_names() {
        if let Ok(s) = Scenario::builtin(name) {
            put(
                "scenario",
                format!("{name}.toml"),
                s.source_text().as_bytes(),
            )?;
        }
    }
    let calls = offline_calls();
    let mut texts: Vec<&str> = calls.iter().map(|(_, t)| t.as_str()).collect();
    texts.sort_unstable();
    texts.dedup();
    for (i, text) in texts.iter().enumerate().take(64) {
        put("llm_answer", format!("answer-{i:03}"), text.as_bytes())?;
    }
    // One episode's answers per scenario and method, in the order they were asked.
    for (s, name) in arbornav_sim::builtin_names().iter().enumerate() {
        for (m, method) in Method::ALL.iter().enumerate() {
            let texts: Vec<Vec<u8>> = offline_episode(name, *method)
                .into_iter()
                .map(|(_, t)| t.into_bytes())
                .collect();
            let mut bytes = vec![s as u8, m as u8, 1];
            bytes.extend(texts.join(&ANSWER_SEPARATOR));
            put("planner_answers", format!("{name}-{method}"), &bytes)?;
        }
    }
    for name in arbornav_sim::builtin_names() {
        let Ok(scenario) = Scenario::builtin(name) else {
            continue;
        };
        let model = OfflineModel::new();
        let info = model.info();
        let Ok(planner) = Planner::builder()
            .method(Method::Tree)
            .model(std::sync::Arc::new(model))
            .seed(0)
            .build()
        else {
            continue;
        };
        let file = std::env::temp_dir().join(format!(
            "arbornav-fuzz-seed-{name}-{}.mcap",
            std::process::id()
        ));
        let _ = std::fs::remove_file(&file);
        let meta = arbornav_record::RecordingMeta::new(name, Method::Tree, 0, &info)
            .with_scenario_file(format!("{name}.toml"), scenario.source_text());
        let Ok(mut recorder) = arbornav_record::McapRecorder::create(&file, &meta) else {
            continue;
        };
        let mut env = PerfectEnv::new(&scenario, 0);
        let _ = futures::executor::block_on(planner.run_episode(&mut env, &mut recorder));
        if recorder.finish().is_ok() {
            let bytes = std::fs::read(&file)?;
            put("mcap_reader", format!("{name}-tree.mcap"), &bytes)?;
            if let Some(plain) = plain_copy(&bytes) {
                put("mcap_reader", format!("{name}-tree-plain.mcap"), &plain)?;
            }
        }
        let _ = std::fs::remove_file(&file);
    }
    Ok(written)
}

/// The recording `bytes` rewritten record by record with uncompressed 16 KiB chunks and no CRCs (both
/// allowed by the MCAP format, and read by the same code): `None` if it cannot be read or written.
fn plain_copy(bytes: &[u8]) -> Option<Vec<u8>> {
    use mcap::records::Record;
    let options = mcap::WriteOptions::new()
        .compression(None)
        .chunk_size(Some(16 << 10))
        .calculate_chunk_crcs(false)
        .calculate_data_section_crc(false)
        .calculate_summary_section_crc(false)
        .calculate_attachment_crcs(false);
    let mut writer = options.create(std::io::Cursor::new(Vec::new())).ok()?;
    for record in mcap::read::ChunkFlattener::new(bytes).ok()? {
        match record.ok()? {
            Record::Schema { header, data } => {
                writer
                    .add_schema_with_id(header.id, &header.name, &header.encoding, &data)
                    .ok()?;
            }
            Record::Channel(c) => {
                writer
                    .add_channel_with_id(
                        c.id,
                        c.schema_id,
                        &c.topic,
                        &c.message_encoding,
                        &c.metadata,
                    )
                    .ok()?;
            }
            Record::Message { header, data } => {
                writer.write_to_known_channel(&header, &data).ok()?
            }
            Record::Metadata(m) => writer.write_metadata(&m).ok()?,
            Record::Attachment { header, data, .. } => writer
                .attach(&mcap::Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name,
                    media_type: header.media_type,
                    data,
                })
                .ok()?,
            _ => {}
        }
    }
    writer.finish().ok()?;
    Some(writer.into_inner().into_inner())
}
