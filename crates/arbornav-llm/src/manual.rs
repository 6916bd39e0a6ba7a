//! A language model played by a person or by any program: every request is written to a folder and the
//! answer is read back from a file.
//!
//! For request number `n` (counted from 1 by this model, across every episode it serves) the model writes
//!
//! - `NNNNN-ROLE.prompt.md`: the request as a model sees it — every message, then the answer schema;
//! - `NNNNN-ROLE.request.json`: the same request as JSON ([`ChatRequest`]);
//!
//! and waits for `NNNNN-ROLE.answer.json` (the assistant's text: JSON, optionally inside prose or a code
//! fence). Write the answer to another name first and rename it, so that a half-written file is never
//! read. An answer that is not JSON or breaks the schema is an [`LlmError::InvalidAnswer`]; its reason is
//! also written to `NNNNN-ROLE.rejected.txt`, and the planner's own repair turn, if any, comes as the next
//! request. No answer within the timeout is an [`LlmError::Timeout`].
//!
//! Tokens are counted locally with the tokenizer of the model the calls are priced as (the schema's text
//! included, as a server with structured output would bill it), so a manual episode's cost is what the
//! same prompts and answers would cost from that model.
//!
//! ```no_run
//! use arbornav_llm::ManualModel;
//! use std::time::Duration;
//! let model = ManualModel::new("requests/").with_timeout(Duration::from_secs(900));
//! // pass `Arc::new(model)` to the planner; answer each `*.prompt.md` with an `*.answer.json`.
//! ```

use crate::{
    BackendInfo, ChatModel, ChatRequest, ChatResponse, LlmError, Role, counted_usage, extract_json,
    validate_json,
};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// The model id a manual backend reports (the person or program behind it is not known).
pub const MANUAL_MODEL_ID: &str = "manual";

/// How often the answer file is looked for.
const POLL: Duration = Duration::from_millis(200);

/// A [`ChatModel`] whose answers are written into files by someone else. See the module docs.
#[derive(Debug)]
pub struct ManualModel {
    dir: PathBuf,
    timeout: Duration,
    token_model: String,
    model_id: String,
    next: AtomicU64,
}

impl ManualModel {
    /// Requests go to `dir` (created when the first request is written). Default timeout: 30 minutes.
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        Self {
            dir: dir.into(),
            timeout: Duration::from_secs(1800),
            token_model: crate::DEFAULT_PRICING_MODEL.to_owned(),
            model_id: MANUAL_MODEL_ID.to_owned(),
            next: AtomicU64::new(1),
        }
    }

    /// How long to wait for each answer.
    pub fn with_timeout(mut self, timeout: Duration) -> Self {
        self.timeout = timeout;
        self
    }

    /// The model whose tokenizer counts the tokens (default: the default pricing model).
    pub fn with_token_model(mut self, model: impl Into<String>) -> Self {
        self.token_model = model.into();
        self
    }

    /// The model id reported in responses and records (default `manual`): name who answered, e.g.
    /// `manual:claude` — it goes into cassettes and recordings.
    pub fn with_model_id(mut self, id: impl Into<String>) -> Self {
        self.model_id = id.into();
        self
    }

    /// Numbering starts after the highest request number already in the folder, so that a second run
    /// into the same folder never overwrites (or reads) the files of the first.
    fn first_free_number(&self) -> u64 {
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return 1;
        };
        entries
            .filter_map(Result::ok)
            .filter_map(|e| {
                let name = e.file_name();
                let name = name.to_str()?;
                name.split('-').next()?.parse::<u64>().ok()
            })
            .max()
            .map_or(1, |n| n + 1)
    }

    fn stem(&self, request: &ChatRequest) -> String {
        // The first request also skips past files left by an earlier run.
        let _ = self
            .next
            .fetch_update(Ordering::SeqCst, Ordering::SeqCst, |n| {
                (n == 1).then(|| self.first_free_number())
            });
        let n = self.next.fetch_add(1, Ordering::SeqCst);
        let label: String = request
            .label
            .as_deref()
            .or(request.schema.as_ref().map(|s| s.name.as_str()))
            .unwrap_or("request")
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        format!("{n:05}-{label}")
    }

    fn path(&self, stem: &str, suffix: &str) -> PathBuf {
        self.dir.join(format!("{stem}.{suffix}"))
    }
}

/// The request as a model reads it, in Markdown.
pub fn prompt_markdown(request: &ChatRequest) -> String {
    let mut out = String::new();
    for m in &request.messages {
        let who = match m.role {
            Role::System => "system",
            Role::User => "user",
            Role::Assistant => "assistant (your earlier answer)",
        };
        let _ = write!(out, "## {who}\n\n{}\n\n", m.content);
    }
    if let Some(schema) = &request.schema {
        let text = serde_json::to_string(&schema.schema).unwrap_or_default();
        let _ = write!(
            out,
            "## answer schema `{}`\n\nAnswer with one JSON object that satisfies this schema:\n\n```json\n{text}\n```\n",
            schema.name
        );
    }
    out
}

fn write_atomic(path: &Path, text: &str) -> Result<(), LlmError> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| {
            LlmError::Other(format!(
                "manual backend: cannot write {}: {e}",
                path.display()
            ))
        })
}

#[async_trait::async_trait]
impl ChatModel for ManualModel {
    async fn complete(&self, request: &ChatRequest) -> Result<ChatResponse, LlmError> {
        let started = Instant::now();
        std::fs::create_dir_all(&self.dir).map_err(|e| {
            LlmError::Other(format!(
                "manual backend: cannot create {}: {e}",
                self.dir.display()
            ))
        })?;
        let stem = self.stem(request);
        let request_json = serde_json::to_string_pretty(request)
            .map_err(|e| LlmError::Other(format!("manual backend: {e}")))?;
        write_atomic(&self.path(&stem, "request.json"), &request_json)?;
        write_atomic(&self.path(&stem, "prompt.md"), &prompt_markdown(request))?;
        let answer_path = self.path(&stem, "answer.json");
        let text = loop {
            match std::fs::read_to_string(&answer_path) {
                Ok(t) => break t,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => {
                    return Err(LlmError::Other(format!(
                        "manual backend: cannot read {}: {e}",
                        answer_path.display()
                    )));
                }
            }
            if started.elapsed() >= self.timeout {
                return Err(LlmError::Timeout {
                    timeout: self.timeout,
                    attempts: 1,
                });
            }
            tokio::time::sleep(POLL).await;
        };
        let usage = counted_usage(&self.token_model, request, &text, true);
        let json = match &request.schema {
            None => extract_json(&text),
            Some(schema) => {
                let checked = extract_json(&text)
                    .ok_or_else(|| "the answer contains no JSON value".to_owned())
                    .and_then(|v| validate_json(&schema.schema, &v).map(|()| v));
                match checked {
                    Ok(v) => Some(v),
                    Err(reason) => {
                        let _ = write_atomic(&self.path(&stem, "rejected.txt"), &reason);
                        return Err(LlmError::InvalidAnswer {
                            reason,
                            raw: text,
                            attempts: 1,
                            usage,
                        });
                    }
                }
            }
        };
        Ok(ChatResponse {
            text,
            json,
            usage,
            model: self.model_id.clone(),
            latency: started.elapsed(),
            attempts: 1,
        })
    }

    fn info(&self) -> BackendInfo {
        BackendInfo {
            backend: "manual".into(),
            model: self.model_id.clone(),
            endpoint: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Message;
    use serde_json::json;

    fn request() -> ChatRequest {
        ChatRequest::new(vec![Message::system("plan"), Message::user("{\"k\":1}")])
            .with_schema("proposer", json!({"type": "object", "required": ["plans"]}))
            .with_label("proposer")
            .with_seed(3)
    }

    /// Answers the first prompt that appears in `dir` with `answer`.
    fn answer_when_asked(dir: PathBuf, answer: &'static str) -> std::thread::JoinHandle<PathBuf> {
        std::thread::spawn(move || {
            loop {
                if let Some(p) = std::fs::read_dir(&dir).ok().and_then(|d| {
                    d.filter_map(Result::ok)
                        .map(|e| e.path())
                        .find(|p| p.to_string_lossy().ends_with(".prompt.md"))
                }) {
                    let stem = p
                        .to_string_lossy()
                        .trim_end_matches(".prompt.md")
                        .to_owned();
                    let target = PathBuf::from(format!("{stem}.answer.json"));
                    let tmp = PathBuf::from(format!("{stem}.answer.partial"));
                    std::fs::write(&tmp, answer).unwrap();
                    std::fs::rename(&tmp, &target).unwrap();
                    return p;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        })
    }

    fn block_on<F: std::future::Future>(f: F) -> F::Output {
        tokio::runtime::Builder::new_current_thread()
            .enable_time()
            .build()
            .unwrap()
            .block_on(f)
    }

    #[test]
    fn a_written_answer_is_read_back_and_counted() {
        let dir = tempdir();
        let helper = answer_when_asked(dir.clone(), "Here: {\"plans\": []}");
        let model = ManualModel::new(&dir).with_model_id("manual:test");
        let response = block_on(model.complete(&request())).unwrap();
        let prompt = helper.join().unwrap();
        assert_eq!(response.json, Some(json!({"plans": []})));
        assert_eq!(response.model, "manual:test");
        assert!(response.usage.prompt_tokens > 0 && response.usage.completion_tokens > 0);
        let md = std::fs::read_to_string(&prompt).unwrap();
        assert!(md.contains("## system\n\nplan") && md.contains("answer schema `proposer`"));
        assert!(
            prompt
                .file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("00001-proposer")
        );
        let req: ChatRequest = serde_json::from_str(
            &std::fs::read_to_string(dir.join("00001-proposer.request.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(req, request());
    }

    #[test]
    fn an_answer_that_breaks_the_schema_is_invalid_and_says_why() {
        let dir = tempdir();
        let helper = answer_when_asked(dir.clone(), "{\"plan\": 1}");
        let err = block_on(ManualModel::new(&dir).complete(&request())).unwrap_err();
        helper.join().unwrap();
        assert!(err.is_invalid_answer(), "{err}");
        assert!(err.billed_usage().is_some());
        let why = std::fs::read_to_string(dir.join("00001-proposer.rejected.txt")).unwrap();
        assert!(why.contains("plans"), "{why}");
    }

    #[test]
    fn no_answer_is_a_timeout_and_numbering_continues_after_earlier_files() {
        let dir = tempdir();
        std::fs::write(dir.join("00007-advisor.prompt.md"), "old").unwrap();
        let model = ManualModel::new(&dir).with_timeout(Duration::from_millis(300));
        let err = block_on(model.complete(&request())).unwrap_err();
        assert!(matches!(err, LlmError::Timeout { .. }), "{err}");
        assert!(dir.join("00008-proposer.prompt.md").exists());
    }

    fn tempdir() -> PathBuf {
        static N: AtomicU64 = AtomicU64::new(0);
        let dir = std::env::temp_dir().join(format!(
            "arbornav-manual-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::SeqCst)
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }
}
