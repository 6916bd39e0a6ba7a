//! Rerunning a recorded episode against the answers recorded in it, and checking that every decision
//! reproduces.

use anyhow::{Context, Result, bail};
use arbornav_llm::{CostLedger, Pricing, ReplayModel, request_hash};
use arbornav_planner::{EpisodeEvent, Planner, PlannerConfig, VecSink};
use arbornav_record::RecordedEpisode;
use arbornav_sim::Scenario;
use std::sync::Arc;

/// What a rerun found.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayReport {
    /// Language-model calls compared (request identity and answer).
    pub llm_calls: usize,
    /// Executed primitives compared (primitive and outcome).
    pub primitives: usize,
    /// Every difference, in order; empty when everything reproduced.
    pub divergences: Vec<String>,
}

impl ReplayReport {
    pub fn reproduced(&self) -> bool {
        self.divergences.is_empty()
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
    let model = ReplayModel::from_pairs(recorded.replay_pairs()).with_model(meta.model.clone());
    let planner = Planner::builder()
        .config(config.clone())
        .model(Arc::new(model))
        .ledger(CostLedger::new(pricing))
        .build()
        .context("the recorded planner configuration is invalid")?;
    let mut env = executor.environment(&scenario, config.seed);
    let mut sink = VecSink::default();
    let summary = planner.run_episode(env.as_mut(), &mut sink).await?;

    let mut divergences = Vec::new();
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
