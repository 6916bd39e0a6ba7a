//! Rerunning a recorded episode against the answers recorded in it, and checking that every decision
//! reproduces; and the `arbornav replay` command around it.
//!
//! The rerun answers the planner's calls in recorded order, each from the *text* the model said (the
//! JSON recorded beside it must agree with that text, or the recording is reported as inconsistent).
//! The first request that is not the recorded one is the first divergence: it is reported as such,
//! and the rerun stops asking there.

use anyhow::{Context, Result, bail};
use arbornav_llm::{
    ChatResponse, CostLedger, OrderedReplayModel, Pricing, RecordedError, Usage, extract_json,
    request_hash,
};
use arbornav_planner::{EpisodeEvent, LlmCallRecord, Planner, PlannerConfig, VecSink};
use arbornav_record::{Integrity, RecordedEpisode, read_episode};
use arbornav_sim::Scenario;
use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;

/// Exit status of `arbornav replay` for a recording whose end is missing (cut mid-episode).
pub const EXIT_TRUNCATED: u8 = 3;
/// Exit status of `arbornav replay` for a recording with a damaged record.
pub const EXIT_CORRUPT: u8 = 4;

/// `arbornav replay FILE [--rerun]`: prints the recording's timeline and result, and with `rerun`
/// reruns it. Exit status: 0 when every message was read (the file is complete, or only its index is
/// cut) and, with `rerun`, every decision reproduced; 1 when a decision diverged; [`EXIT_TRUNCATED`]
/// for a file cut inside its data; [`EXIT_CORRUPT`] for a damaged file. A file that cannot be read at
/// all, and a rerun of a truncated or corrupt file, are errors.
pub fn command(file: &Path, rerun: bool) -> Result<ExitCode> {
    // The reader's error names the file and the OS reason already.
    let recorded = read_episode(file)?;
    let m = &recorded.meta;
    println!(
        "{}: {} / {} / seed {} / {} {} / {} executor",
        file.display(),
        m.scenario,
        m.method,
        m.seed,
        m.backend,
        m.model,
        m.executor
    );
    for line in recorded.timeline() {
        println!("{line}");
    }
    match &recorded.summary {
        Some(s) => println!(
            "\nresult: {} after {} primitives, {} replans, {} LLM calls, {:.5} USD",
            if s.success { "success" } else { "failure" },
            s.plan_length,
            s.replans,
            recorded.llm_calls.len(),
            s.cost_usd
        ),
        None => println!("\nresult: not recorded (the episode did not finish)"),
    }
    println!("file: {}", recorded.integrity);
    let status = match recorded.integrity {
        Integrity::Complete | Integrity::IndexIncomplete => ExitCode::SUCCESS,
        Integrity::Truncated => ExitCode::from(EXIT_TRUNCATED),
        Integrity::Corrupt => ExitCode::from(EXIT_CORRUPT),
    };
    if !rerun {
        return Ok(status);
    }
    match recorded.integrity {
        Integrity::Complete | Integrity::IndexIncomplete => {}
        Integrity::Truncated => {
            bail!("cannot rerun a truncated recording: its later answers are missing")
        }
        Integrity::Corrupt => {
            bail!("cannot rerun a corrupt recording: the answers after its damaged record are lost")
        }
    }
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let report = rt.block_on(self::rerun(&recorded, Pricing::embedded()?))?;
    if report.reproduced() {
        println!(
            "rerun: all decisions reproduce ({} LLM calls, {} primitives)",
            report.llm_calls, report.primitives
        );
        Ok(ExitCode::SUCCESS)
    } else {
        println!(
            "rerun: {} divergence(s), the first:",
            report.divergences.len()
        );
        for d in &report.divergences {
            println!("  {d}");
        }
        Ok(ExitCode::FAILURE)
    }
}

/// What a rerun found.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayReport {
    /// Language-model calls compared (request identity and answer).
    pub llm_calls: usize,
    /// Executed primitives compared (primitive and outcome).
    pub primitives: usize,
    /// Every difference, the first divergence first; empty when everything reproduced. Inconsistent
    /// recorded answers (text and JSON that disagree) come before anything the rerun found.
    pub divergences: Vec<String>,
}

impl ReplayReport {
    pub fn reproduced(&self) -> bool {
        self.divergences.is_empty()
    }

    /// The first difference, if any.
    pub fn first_divergence(&self) -> Option<&str> {
        self.divergences.first().map(String::as_str)
    }
}

/// Recorded answers whose text and parsed JSON disagree: the planner decides on the JSON, the text is
/// what the model said, so an edit to one of them alone must not pass unseen.
pub fn inconsistent_answers(recorded: &RecordedEpisode) -> Vec<String> {
    let mut out = Vec::new();
    for (i, call) in recorded.llm_calls.iter().enumerate() {
        let Some(response) = &call.response else {
            continue;
        };
        if call.request.schema.is_none() && response.json.is_none() {
            continue;
        }
        let from_text = extract_json(&response.text);
        if from_text != response.json {
            let show = |v: &Option<serde_json::Value>| {
                v.as_ref()
                    .map_or_else(|| "nothing".to_owned(), |v| excerpt(&v.to_string(), 120))
            };
            out.push(format!(
                "LLM call {} ({}): the recorded answer's text and its parsed JSON disagree: the text \
                 parses to {}, the JSON is {}",
                i + 1,
                call.role,
                show(&from_text),
                show(&response.json)
            ));
        }
    }
    out
}

/// At most `max` characters of `text`, with `…` when cut.
fn excerpt(text: &str, max: usize) -> String {
    let mut out: String = text.chars().take(max).collect();
    if text.chars().nth(max).is_some() {
        out.push('…');
    }
    out
}

/// What a recorded call answered, for a replay in order: the JSON taken from the answer's text (the
/// text is what the model said), a failure as the original call returned it.
fn recorded_answer(call: &LlmCallRecord) -> Result<ChatResponse, RecordedError> {
    match (&call.response, &call.error) {
        (Some(r), _) => {
            let mut r = r.clone();
            if call.request.schema.is_some() || r.json.is_some() {
                r.json = extract_json(&r.text);
            }
            Ok(r)
        }
        // The recording keeps a failure's message only: an invalid answer replays as one (the planner
        // counts it as the model's failure, not the endpoint's), anything else as a failure.
        (None, Some(e)) if e.starts_with("the model's answer is invalid") => {
            Err(RecordedError::InvalidAnswer {
                reason: e.clone(),
                raw: String::new(),
                attempts: 0,
                usage: Usage::default(),
            })
        }
        (None, e) => Err(RecordedError::Failed {
            message: e
                .clone()
                .unwrap_or_else(|| "(no message recorded)".to_owned()),
        }),
    }
}

/// Reruns `recorded` with the executor named in its metadata (`perfect` when it names none; `physics`
/// loads the committed policies) and the planner configuration stored in the recording, answering every
/// language-model request from the recorded answers.
pub async fn rerun(recorded: &RecordedEpisode, pricing: Pricing) -> Result<ReplayReport> {
    let meta = &recorded.meta;
    let kind: crate::ExecutorKind = meta
        .executor
        .parse()
        .map_err(|e: String| anyhow::anyhow!("the recording's executor: {e}"))?;
    let executor = crate::Executor::load(kind)?;
    rerun_with(recorded, pricing, &executor).await
}

/// [`rerun`] with a given executor (its kind must be the recording's).
pub async fn rerun_with(
    recorded: &RecordedEpisode,
    pricing: Pricing,
    executor: &crate::Executor,
) -> Result<ReplayReport> {
    let meta = &recorded.meta;
    if executor.kind().as_str() != meta.executor {
        bail!(
            "the recording was made with the {} executor, not {}",
            meta.executor,
            executor.kind()
        );
    }
    let text = meta
        .scenario_text
        .as_deref()
        .context("the recording has no scenario attachment")?;
    let origin = meta
        .scenario_file_name
        .clone()
        .unwrap_or_else(|| format!("{}.toml", meta.scenario));
    let scenario =
        Scenario::from_toml_str(text, &origin).context("the recorded scenario does not load")?;
    let config_json = meta
        .planner_config
        .as_deref()
        .context("the recording has no planner configuration")?;
    let config: PlannerConfig = serde_json::from_str(config_json)
        .context("the recorded planner configuration does not parse")?;
    if config.method != meta.method || config.seed != meta.seed {
        bail!("the recording's metadata and planner configuration disagree on method or seed");
    }
    let mut divergences = inconsistent_answers(recorded);
    let model = Arc::new(OrderedReplayModel::new(
        meta.model.clone(),
        recorded
            .llm_calls
            .iter()
            .map(|c| (c.request.clone(), recorded_answer(c))),
    ));
    let planner = Planner::builder()
        .config(config.clone())
        .model(model.clone())
        .ledger(CostLedger::new(pricing))
        .build()
        .context("the recorded planner configuration is invalid")?;
    let mut env = executor.environment(&scenario, config.seed);
    let mut sink = VecSink::default();
    let result = crate::episode::run_witnessed(&planner, env.as_mut(), &mut sink).await;
    if let Some(first) = model.first_divergence() {
        // The rerun left the recorded path here; what it did after (its planner may have given up
        // for lack of answers) says nothing more.
        divergences.push(first);
        return Ok(ReplayReport {
            llm_calls: recorded.llm_calls.len(),
            primitives: recorded.primitives.len(),
            divergences,
        });
    }
    let summary = result?;

    let calls: Vec<_> = sink
        .0
        .iter()
        .filter_map(|e| match &e.event {
            EpisodeEvent::LlmCall(c) => Some(c),
            _ => None,
        })
        .collect();
    let model_id = meta.model.as_str();
    for (i, (old, new)) in recorded.llm_calls.iter().zip(calls.iter()).enumerate() {
        if request_hash(model_id, &old.request) != request_hash(model_id, &new.request) {
            divergences.push(format!(
                "LLM call {} ({}): the request differs",
                i + 1,
                old.role
            ));
        } else if old.response.as_ref().map(|r| &r.text) != new.response.as_ref().map(|r| &r.text) {
            divergences.push(format!(
                "LLM call {} ({}): the answer differs",
                i + 1,
                old.role
            ));
        }
    }
    if recorded.llm_calls.len() != calls.len() {
        divergences.push(format!(
            "{} LLM calls recorded, {} made on rerun",
            recorded.llm_calls.len(),
            calls.len()
        ));
    }
    let executed: Vec<_> = sink
        .0
        .iter()
        .filter_map(|e| match &e.event {
            EpisodeEvent::Executed {
                step,
                primitive,
                outcome,
                ..
            } => Some((*step, primitive, outcome)),
            _ => None,
        })
        .collect();
    for (old, (step, p, o)) in recorded.primitives.iter().zip(executed.iter()) {
        if old.step != *step || &old.primitive != *p || old.outcome.failure != o.failure {
            divergences.push(format!(
                "step {}: recorded `{}` ({}), rerun `{p}` ({})",
                old.step,
                old.primitive,
                old.outcome.failure.map_or("ok", |f| f.as_str()),
                o.failure.map_or("ok", |f| f.as_str())
            ));
        }
    }
    if recorded.primitives.len() != executed.len() {
        divergences.push(format!(
            "{} primitives recorded, {} executed on rerun",
            recorded.primitives.len(),
            executed.len()
        ));
    }
    if let Some(old) = &recorded.summary
        && (old.success, old.plan_length, old.replans)
            != (summary.success, summary.plan_length, summary.replans)
    {
        divergences.push(format!(
                "result: recorded success={} length={} replans={}, rerun success={} length={} replans={}",
                old.success, old.plan_length, old.replans, summary.success, summary.plan_length, summary.replans
            ));
    }
    Ok(ReplayReport {
        llm_calls: recorded.llm_calls.len(),
        primitives: recorded.primitives.len(),
        divergences,
    })
}
