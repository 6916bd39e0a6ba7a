//! Record and replay: a JSON Lines cassette of calls, a recording wrapper and a replay backend.
//!
//! Format (one JSON object per line, documented in `docs/cassette.md`): see [`CassetteEntry`]. A replay
//! backend answers a request by its [`request_hash`]; a request it has no answer for is a
//! [`LlmError::ReplayMiss`], never a guess. Cassettes hold requests and answers, never credentials.

use crate::error::LlmError;
use crate::model::{BackendInfo, ChatModel, ChatRequest, ChatResponse, Usage};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};

/// Version of the cassette line format written by this crate.
pub const CASSETTE_VERSION: u32 = 1;

/// Writes `v` as JSON with object keys sorted at every level, whatever serde_json's map order.
fn write_canonical(v: &Value, out: &mut String) {
    match v {
        Value::Object(map) => {
            let mut keys: Vec<&String> = map.keys().collect();
            keys.sort();
            out.push('{');
            for (i, k) in keys.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&Value::String((*k).clone()).to_string());
                out.push(':');
                if let Some(child) = map.get(*k) {
                    write_canonical(child, out);
                }
            }
            out.push('}');
        }
        Value::Array(items) => {
            out.push('[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                write_canonical(item, out);
            }
            out.push(']');
        }
        scalar => out.push_str(&scalar.to_string()),
    }
}

/// The canonical JSON text a request is hashed from: model, messages, schema (name and body), temperature
/// (as its shortest decimal text) and seed. Not the label, not `max_tokens`.
pub fn canonical_request_json(model: &str, request: &ChatRequest) -> String {
    let messages: Vec<Value> = request
        .messages
        .iter()
        .map(|m| serde_json::json!({"role": serde_json::to_value(m.role).unwrap_or(Value::Null), "content": m.content}))
        .collect();
    let value = serde_json::json!({
        "model": model,
        "messages": messages,
        "schema": request.schema.as_ref().map(|s| serde_json::json!({"name": s.name, "schema": s.schema})),
        "temperature": request.temperature.map(|t| t.to_string()),
        "seed": request.seed,
    });
    let mut out = String::new();
    write_canonical(&value, &mut out);
    out
}

/// A stable identity of a request made to `model`: lowercase hex SHA-256 of [`canonical_request_json`].
pub fn request_hash(model: &str, request: &ChatRequest) -> String {
    let digest = Sha256::digest(canonical_request_json(model, request).as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// How a recorded call failed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RecordedError {
    /// The model answered, but not valid JSON for the schema (replayed as [`LlmError::InvalidAnswer`]).
    /// `usage` is what the server billed for it (absent in cassettes written before it was kept: zero).
    InvalidAnswer {
        reason: String,
        raw: String,
        attempts: u32,
        #[serde(default)]
        usage: Usage,
    },
    /// Any other failure, replayed as [`LlmError::Other`] with the same message.
    Failed { message: String },
}

impl RecordedError {
    fn from_error(e: &LlmError) -> Self {
        match e {
            LlmError::InvalidAnswer {
                reason,
                raw,
                attempts,
                usage,
            } => RecordedError::InvalidAnswer {
                reason: reason.clone(),
                raw: raw.clone(),
                attempts: *attempts,
                usage: *usage,
            },
            other => RecordedError::Failed {
                message: other.to_string(),
            },
        }
    }

    fn to_error(&self) -> LlmError {
        match self {
            RecordedError::InvalidAnswer {
                reason,
                raw,
                attempts,
                usage,
            } => LlmError::InvalidAnswer {
                reason: reason.clone(),
                raw: raw.clone(),
                attempts: *attempts,
                usage: *usage,
            },
            RecordedError::Failed { message } => {
                LlmError::Other(format!("replayed failure: {message}"))
            }
        }
    }
}

/// One recorded call (one line of a cassette).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CassetteEntry {
    pub version: u32,
    /// [`request_hash`] of (`model`, `request`).
    pub hash: String,
    /// The backend that answered ("openai", ...), its configured model and endpoint.
    pub backend: BackendInfo,
    /// The model id the request was made for (the hash's model).
    pub model: String,
    pub request: ChatRequest,
    /// The answer (text, JSON, usage, latency, attempts, answering model); `None` when the call failed.
    pub response: Option<ChatResponse>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<RecordedError>,
}

/// An append-only cassette file. Cloning shares the same file.
#[derive(Clone, Debug)]
pub struct Cassette {
    path: PathBuf,
    file: Arc<Mutex<File>>,
}

impl Cassette {
    /// Opens `path` for appending (creating it and its parent directory if needed).
    pub fn append(path: impl Into<PathBuf>) -> Result<Self, LlmError> {
        let path = path.into();
        let err = |e: std::io::Error| LlmError::Cassette {
            path: path.clone(),
            reason: e.to_string(),
        };
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(err)?;
        }
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(err)?;
        Ok(Self {
            path,
            file: Arc::new(Mutex::new(file)),
        })
    }

    /// Creates (or truncates) `path`.
    pub fn create(path: impl Into<PathBuf>) -> Result<Self, LlmError> {
        let path = path.into();
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(|e| LlmError::Cassette {
                path: path.clone(),
                reason: e.to_string(),
            })?;
        }
        File::create(&path).map_err(|e| LlmError::Cassette {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        Self::append(path)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one entry as one line, flushed before returning.
    pub fn write(&self, entry: &CassetteEntry) -> Result<(), LlmError> {
        let err = |reason: String| LlmError::Cassette {
            path: self.path.clone(),
            reason,
        };
        let mut line = serde_json::to_string(entry).map_err(|e| err(e.to_string()))?;
        line.push('\n');
        let mut file = self.file.lock().unwrap_or_else(PoisonError::into_inner);
        file.write_all(line.as_bytes())
            .map_err(|e| err(e.to_string()))?;
        file.flush().map_err(|e| err(e.to_string()))
    }

    /// Reads every entry of a cassette file, in order. Blank lines are skipped; a bad line is an error
    /// naming its line number.
    pub fn read(path: &Path) -> Result<Vec<CassetteEntry>, LlmError> {
        let file = File::open(path).map_err(|e| LlmError::Cassette {
            path: path.to_owned(),
            reason: e.to_string(),
        })?;
        let mut entries = Vec::new();
        for (i, line) in BufReader::new(file).lines().enumerate() {
            let line_no = i + 1;
            let line = line.map_err(|e| LlmError::CassetteLine {
                path: path.to_owned(),
                line: line_no,
                reason: e.to_string(),
            })?;
            if line.trim().is_empty() {
                continue;
            }
            let entry: CassetteEntry =
                serde_json::from_str(&line).map_err(|e| LlmError::CassetteLine {
                    path: path.to_owned(),
                    line: line_no,
                    reason: e.to_string(),
                })?;
            if entry.version > CASSETTE_VERSION {
                return Err(LlmError::CassetteLine {
                    path: path.to_owned(),
                    line: line_no,
                    reason: format!(
                        "format version {} is newer than this reader ({CASSETTE_VERSION})",
                        entry.version
                    ),
                });
            }
            entries.push(entry);
        }
        Ok(entries)
    }
}

/// A [`ChatModel`] wrapper that appends every call (answer or failure) to a cassette.
pub struct RecordingModel<M> {
    inner: M,
    cassette: Cassette,
}

impl<M: ChatModel> RecordingModel<M> {
    pub fn new(inner: M, cassette: Cassette) -> Self {
        Self { inner, cassette }
    }

    pub fn inner(&self) -> &M {
        &self.inner
    }
}

#[async_trait::async_trait]
impl<M: ChatModel> ChatModel for RecordingModel<M> {
    async fn complete(&self, request: &ChatRequest) -> Result<ChatResponse, LlmError> {
        let result = self.inner.complete(request).await;
        let backend = self.inner.info();
        let model = backend.model.clone();
        let entry = CassetteEntry {
            version: CASSETTE_VERSION,
            hash: request_hash(&model, request),
            model,
            backend,
            request: request.clone(),
            response: result.as_ref().ok().cloned(),
            error: result.as_ref().err().map(RecordedError::from_error),
        };
        // A recording failure must not hide the answer the caller paid for, nor be silent.
        if let Err(e) = self.cassette.write(&entry) {
            tracing::error!(error = %e, "could not append the call to the cassette");
        }
        result
    }

    fn info(&self) -> BackendInfo {
        self.inner.info()
    }
}

type Answer = Result<ChatResponse, RecordedError>;

/// A recorded call: the model it was made to (`None`: the replay model's), the request, the answer.
#[derive(Debug)]
struct Recorded {
    model: Option<String>,
    request: ChatRequest,
    answer: Answer,
}

/// A [`ChatModel`] that answers from recorded calls, by [`request_hash`]. Identical requests recorded
/// several times are answered in recording order; past the last one, the last answer repeats.
#[derive(Debug)]
pub struct ReplayModel {
    model: String,
    recorded: Vec<Recorded>,
    /// Hash → indices into `recorded`, in recording order.
    by_hash: BTreeMap<String, Vec<usize>>,
    cursors: Mutex<BTreeMap<String, usize>>,
}

impl ReplayModel {
    fn build(model: String, recorded: Vec<Recorded>) -> Self {
        let mut by_hash: BTreeMap<String, Vec<usize>> = BTreeMap::new();
        for (i, r) in recorded.iter().enumerate() {
            let hash = request_hash(r.model.as_deref().unwrap_or(&model), &r.request);
            by_hash.entry(hash).or_default().push(i);
        }
        Self {
            model,
            recorded,
            by_hash,
            cursors: Mutex::new(BTreeMap::new()),
        }
    }

    /// Answers from a cassette file. Each entry is keyed with the model it was recorded for; incoming
    /// requests are hashed with the model of the file's first entry (override with
    /// [`ReplayModel::with_model`]).
    pub fn from_file(path: &Path) -> Result<Self, LlmError> {
        Ok(Self::from_entries(Cassette::read(path)?))
    }

    /// Answers from cassette entries (see [`ReplayModel::from_file`]).
    pub fn from_entries(entries: impl IntoIterator<Item = CassetteEntry>) -> Self {
        let mut model = None;
        let mut recorded = Vec::new();
        for e in entries {
            model.get_or_insert_with(|| e.model.clone());
            let answer = match (e.response, e.error) {
                (Some(r), _) => Ok(r),
                (None, Some(err)) => Err(err),
                (None, None) => Err(RecordedError::Failed {
                    message: "recorded call has neither response nor error".into(),
                }),
            };
            recorded.push(Recorded {
                model: Some(e.model),
                request: e.request,
                answer,
            });
        }
        Self::build(model.unwrap_or_default(), recorded)
    }

    /// Answers from (request, response) pairs (e.g. rebuilt from a recorded episode). They count as made
    /// to the replay model's id: set it with [`ReplayModel::with_model`] to the model the calls were made
    /// for (the default is the empty id).
    pub fn from_pairs(pairs: impl IntoIterator<Item = (ChatRequest, ChatResponse)>) -> Self {
        let recorded = pairs
            .into_iter()
            .map(|(request, response)| Recorded {
                model: None,
                request,
                answer: Ok(response),
            })
            .collect();
        Self::build(String::new(), recorded)
    }

    /// Hashes incoming requests (and recorded pairs without a model of their own) as made to `model`.
    pub fn with_model(self, model: impl Into<String>) -> Self {
        Self::build(model.into(), self.recorded)
    }

    /// Number of distinct recorded requests.
    pub fn len(&self) -> usize {
        self.by_hash.len()
    }

    pub fn is_empty(&self) -> bool {
        self.by_hash.is_empty()
    }
}

#[async_trait::async_trait]
impl ChatModel for ReplayModel {
    async fn complete(&self, request: &ChatRequest) -> Result<ChatResponse, LlmError> {
        let hash = request_hash(&self.model, request);
        let Some(indices) = self.by_hash.get(&hash) else {
            return Err(LlmError::ReplayMiss {
                hash,
                model: self.model.clone(),
            });
        };
        let index = {
            let mut cursors = self.cursors.lock().unwrap_or_else(PoisonError::into_inner);
            let cursor = cursors.entry(hash.clone()).or_insert(0);
            let index = (*cursor).min(indices.len().saturating_sub(1));
            *cursor = cursor.saturating_add(1);
            index
        };
        match indices
            .get(index)
            .and_then(|i| self.recorded.get(*i))
            .map(|r| &r.answer)
        {
            Some(Ok(response)) => Ok(response.clone()),
            Some(Err(recorded)) => Err(recorded.to_error()),
            None => Err(LlmError::ReplayMiss {
                hash,
                model: self.model.clone(),
            }),
        }
    }

    fn info(&self) -> BackendInfo {
        BackendInfo {
            backend: "replay".into(),
            model: self.model.clone(),
            endpoint: None,
        }
    }
}

/// Answers calls with recorded ones **in recorded order**, for a rerun that must follow its recording
/// call by call: call n is answered with recording n when it is the same request (by
/// [`request_hash`]). The first call that is not the recorded one is noted as the first divergence,
/// in words (which message differs, where), and answered, like every call after it, with
/// [`LlmError::ReplayMiss`]. Never touches the network.
pub struct OrderedReplayModel {
    model: String,
    calls: Vec<(ChatRequest, Result<ChatResponse, RecordedError>)>,
    state: Mutex<OrderedState>,
}

#[derive(Default)]
struct OrderedState {
    next: usize,
    first_divergence: Option<String>,
}

impl OrderedReplayModel {
    /// Calls made to `model` (the id requests are hashed with), with what each returned.
    pub fn new(
        model: impl Into<String>,
        calls: impl IntoIterator<Item = (ChatRequest, Result<ChatResponse, RecordedError>)>,
    ) -> Self {
        Self {
            model: model.into(),
            calls: calls.into_iter().collect(),
            state: Mutex::new(OrderedState::default()),
        }
    }

    /// The first call that was not the recorded one, described; `None` while every call matched.
    pub fn first_divergence(&self) -> Option<String> {
        self.state
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .first_divergence
            .clone()
    }

    /// Calls answered or refused so far.
    pub fn calls_made(&self) -> usize {
        self.state
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .next
    }
}

/// At most `max` characters of `text`, with `…` when cut.
fn clip(text: &str, max: usize) -> String {
    let mut out: String = text.chars().take(max).collect();
    if text.chars().nth(max).is_some() {
        out.push('…');
    }
    out
}

/// Where two requests first differ, in words.
fn request_difference(recorded: &ChatRequest, rerun: &ChatRequest) -> String {
    for (i, (a, b)) in recorded.messages.iter().zip(&rerun.messages).enumerate() {
        if a == b {
            continue;
        }
        if a.role != b.role {
            return format!("message {} is from another role", i + 1);
        }
        let at = a
            .content
            .chars()
            .zip(b.content.chars())
            .take_while(|(x, y)| x == y)
            .count();
        let from = at.saturating_sub(20);
        let around = |s: &str| clip(&s.chars().skip(from).collect::<String>(), 60);
        return format!(
            "message {} differs from character {}: recorded \"{}\", rerun \"{}\"",
            i + 1,
            at + 1,
            around(&a.content),
            around(&b.content)
        );
    }
    if recorded.messages.len() != rerun.messages.len() {
        return format!(
            "{} message(s) recorded, {} asked",
            recorded.messages.len(),
            rerun.messages.len()
        );
    }
    "the schema, temperature or seed differs".to_owned()
}

#[async_trait::async_trait]
impl ChatModel for OrderedReplayModel {
    async fn complete(&self, request: &ChatRequest) -> Result<ChatResponse, LlmError> {
        let hash = request_hash(&self.model, request);
        let mut state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        let index = state.next;
        state.next += 1;
        let miss = LlmError::ReplayMiss {
            hash: hash.clone(),
            model: self.model.clone(),
        };
        if state.first_divergence.is_some() {
            return Err(miss);
        }
        let label = |r: &ChatRequest| r.label.clone().unwrap_or_else(|| "unlabelled".into());
        match self.calls.get(index) {
            None => {
                state.first_divergence = Some(format!(
                    "LLM call {} ({}): the rerun asks more than the {} call(s) recorded",
                    index + 1,
                    label(request),
                    self.calls.len()
                ));
                Err(miss)
            }
            Some((recorded, _)) if request_hash(&self.model, recorded) != hash => {
                state.first_divergence = Some(format!(
                    "LLM call {} ({}): the rerun asks something else than the recording ({}), so a \
                     decision before it differs",
                    index + 1,
                    label(recorded),
                    request_difference(recorded, request)
                ));
                Err(miss)
            }
            Some((_, Ok(response))) => Ok(response.clone()),
            Some((_, Err(recorded))) => Err(recorded.to_error()),
        }
    }

    fn info(&self) -> BackendInfo {
        BackendInfo {
            backend: "replay".into(),
            model: self.model.clone(),
            endpoint: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Message, Usage};
    use std::time::Duration;

    fn request(text: &str) -> ChatRequest {
        ChatRequest::new(vec![Message::system("plan"), Message::user(text)])
            .with_schema("answer", serde_json::json!({"type": "object"}))
            .with_temperature(0.2)
            .with_seed(7)
    }

    fn response(text: &str) -> ChatResponse {
        ChatResponse {
            text: text.into(),
            json: serde_json::from_str(text).ok(),
            usage: Usage {
                prompt_tokens: 10,
                completion_tokens: 3,
                ..Usage::default()
            },
            model: "m".into(),
            latency: Duration::from_millis(12),
            attempts: 1,
        }
    }

    #[test]
    fn hash_is_stable_and_ignores_the_label_and_max_tokens() {
        let a = request("go");
        let b = request("go").with_label("proposer").with_max_tokens(5);
        assert_eq!(request_hash("m", &a), request_hash("m", &b));
        assert_ne!(request_hash("m", &a), request_hash("other", &a));
        assert_ne!(request_hash("m", &a), request_hash("m", &request("stop")));
        assert_ne!(
            request_hash("m", &a),
            request_hash("m", &request("go").with_seed(8))
        );
        // Pinned: a change of this value breaks every recorded cassette.
        assert_eq!(
            canonical_request_json("m", &a),
            r#"{"messages":[{"content":"plan","role":"system"},{"content":"go","role":"user"}],"model":"m","schema":{"name":"answer","schema":{"type":"object"}},"seed":7,"temperature":"0.2"}"#
        );
        assert_eq!(request_hash("m", &a), request_hash("m", &a.clone()));
        assert_eq!(request_hash("m", &a).len(), 64);
    }

    #[tokio::test]
    async fn replay_in_order_then_repeat_last_and_miss_clearly() {
        let r = ReplayModel::from_pairs(vec![
            (request("go"), response("{\"n\":1}")),
            (request("go"), response("{\"n\":2}")),
        ])
        .with_model("m");
        assert_eq!(r.info().model, "m");
        assert_eq!(r.complete(&request("go")).await.unwrap().text, "{\"n\":1}");
        assert_eq!(r.complete(&request("go")).await.unwrap().text, "{\"n\":2}");
        assert_eq!(r.complete(&request("go")).await.unwrap().text, "{\"n\":2}");
        let miss = r.complete(&request("other")).await.unwrap_err();
        assert!(matches!(miss, LlmError::ReplayMiss { .. }), "{miss}");
        // Pairs have no model of their own: they follow the replay model's id.
        let other = ReplayModel::from_pairs(vec![(request("go"), response("{}"))]).with_model("m2");
        assert!(other.complete(&request("go")).await.is_ok());
        assert!(
            other
                .with_model("m3")
                .complete(&request("go"))
                .await
                .is_ok()
        );
    }

    #[tokio::test]
    async fn ordered_replay_names_the_first_request_that_differs() {
        let model = OrderedReplayModel::new(
            "m",
            [
                (request("go").with_label("proposer"), Ok(response("{}"))),
                (request("then this"), Ok(response("{}"))),
            ],
        );
        assert!(model.complete(&request("go")).await.is_ok());
        let e = model.complete(&request("then that")).await.unwrap_err();
        assert!(matches!(e, LlmError::ReplayMiss { .. }), "{e}");
        let first = model.first_divergence().unwrap();
        assert!(
            first.starts_with("LLM call 2 (unlabelled)") && first.contains("character 8"),
            "{first}"
        );
        // Stopped there: even the recorded request is not answered any more.
        assert!(model.complete(&request("then this")).await.is_err());
        assert_eq!(model.calls_made(), 3);
    }

    struct Fixed;
    #[async_trait::async_trait]
    impl ChatModel for Fixed {
        async fn complete(&self, request: &ChatRequest) -> Result<ChatResponse, LlmError> {
            match request.messages.last().map(|m| m.content.as_str()) {
                Some("bad") => Err(LlmError::InvalidAnswer {
                    reason: "not JSON".into(),
                    raw: "oops".into(),
                    attempts: 2,
                    usage: Usage {
                        prompt_tokens: 1000,
                        completion_tokens: 100,
                        ..Usage::default()
                    },
                }),
                _ => Ok(response("{\"ok\":true}")),
            }
        }
        fn info(&self) -> BackendInfo {
            BackendInfo {
                backend: "fixed".into(),
                model: "m".into(),
                endpoint: None,
            }
        }
    }

    #[tokio::test]
    async fn record_then_replay_from_file() {
        let dir =
            std::env::temp_dir().join(format!("arbornav-llm-cassette-{}", std::process::id()));
        let path = dir.join("c.jsonl");
        let rec = RecordingModel::new(Fixed, Cassette::create(&path).unwrap());
        let ok = rec
            .complete(&request("go").with_label("proposer"))
            .await
            .unwrap();
        assert!(rec.complete(&request("bad")).await.is_err());
        let entries = Cassette::read(&path).unwrap();
        assert_eq!(entries.len(), 2);
        assert_eq!(entries[0].request.label.as_deref(), Some("proposer"));
        let replay = ReplayModel::from_file(&path).unwrap();
        assert_eq!(replay.info().model, "m");
        assert_eq!(replay.complete(&request("go")).await.unwrap(), ok);
        // Cassette entries keep the model they were recorded for: asking as another model misses.
        let as_other = ReplayModel::from_file(&path)
            .unwrap()
            .with_model("other-model");
        assert!(matches!(
            as_other.complete(&request("go")).await,
            Err(LlmError::ReplayMiss { .. })
        ));
        let e = replay.complete(&request("bad")).await.unwrap_err();
        assert!(
            matches!(e, LlmError::InvalidAnswer { attempts: 2, .. }),
            "{e}"
        );
        // A rejected answer replays with what it was billed.
        assert_eq!(
            e.billed_usage()
                .map(|u| (u.prompt_tokens, u.completion_tokens)),
            Some((1000, 100))
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_lines_are_reported_with_their_number() {
        let dir =
            std::env::temp_dir().join(format!("arbornav-llm-cassette-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.jsonl");
        std::fs::write(&path, "\n{not json}\n").unwrap();
        let e = Cassette::read(&path).unwrap_err();
        assert!(matches!(e, LlmError::CassetteLine { line: 2, .. }), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
