//! Bad answers are rejected, counted, and survived: a model that lies at chosen calls (the offline backend
//! answers every other call).

#![allow(clippy::unwrap_used)]

mod common;

use arbornav_llm::{BackendInfo, ChatModel, ChatRequest, ChatResponse, LlmError, Usage};
use arbornav_planner::{EpisodeEvent, LlmRole, Method, OfflineModel, Planner, VecSink};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Replaces the answer of the n-th call (0-based) of a role by a fixed text, or by an error.
struct Liar {
    inner: OfflineModel,
    script: BTreeMap<(String, u32), Option<String>>,
    counts: Mutex<BTreeMap<String, u32>>,
}

impl Liar {
    fn new(script: &[(&str, u32, Option<&str>)]) -> Self {
        Self {
            inner: OfflineModel::new(),
            script: script
                .iter()
                .map(|(r, n, t)| ((r.to_string(), *n), t.map(str::to_owned)))
                .collect(),
            counts: Mutex::new(BTreeMap::new()),
        }
    }
}

#[async_trait::async_trait]
impl ChatModel for Liar {
    async fn complete(&self, request: &ChatRequest) -> Result<ChatResponse, LlmError> {
        let role = request.schema.as_ref().unwrap().name.clone();
        let n = {
            let mut c = self.counts.lock().unwrap();
            let e = c.entry(role.clone()).or_default();
            *e += 1;
            *e - 1
        };
        match self.script.get(&(role, n)) {
            None => self.inner.complete(request).await,
            Some(None) => Err(LlmError::Other("connection reset (scripted)".into())),
            Some(Some(text)) => Ok(ChatResponse {
                text: text.clone(),
                json: serde_json::from_str(text).ok(),
                usage: Usage {
                    prompt_tokens: 100,
                    completion_tokens: 10,
                    ..Usage::default()
                },
                model: "liar".into(),
                latency: Duration::ZERO,
                attempts: 1,
            }),
        }
    }
    fn info(&self) -> BackendInfo {
        BackendInfo {
            backend: "liar".into(),
            model: "liar".into(),
            endpoint: None,
        }
    }
}

async fn run(liar: Liar, method: Method) -> (arbornav_planner::EpisodeSummary, VecSink) {
    let planner = Planner::builder()
        .method(method)
        .model(Arc::new(liar))
        .seed(3)
        .build()
        .unwrap();
    let mut env = common::s3();
    let mut sink = VecSink::default();
    let s = planner.run_episode(&mut env, &mut sink).await.unwrap();
    (s, sink)
}

fn arborist_edits(sink: &VecSink) -> Vec<arbornav_planner::ArboristEdit> {
    sink.0
        .iter()
        .filter_map(|e| match &e.event {
            EpisodeEvent::Arborist(a) => Some(a.clone()),
            _ => None,
        })
        .collect()
}

#[tokio::test]
async fn arborist_edits_naming_missing_nodes_are_rejected() {
    let bad = r#"{"prune":[99,0],"add":[{"parent":77,"steps":[{"skill":"climb_onto","object":"platform"}]}]}"#;
    let (s, sink) = run(Liar::new(&[("arborist", 0, Some(bad))]), Method::Tree).await;
    let edits = arborist_edits(&sink);
    let first = &edits[0];
    assert!(
        first
            .rejected
            .iter()
            .any(|r| r.contains("prune n99: no such node")),
        "{:?}",
        first.rejected
    );
    assert!(
        first.rejected.iter().any(|r| r.contains("prune n0")),
        "the root is not pending: {:?}",
        first.rejected
    );
    assert!(
        first.rejected.iter().any(|r| r.contains("parent n77")),
        "{:?}",
        first.rejected
    );
    assert!(s.roles["arborist"].invalid_answers >= 1);
    // the repair turn (answered by the offline backend) saves the episode
    assert!(s.success, "{}", s.end_reason);
}

#[tokio::test]
async fn unknown_objects_skills_and_areas_are_rejected_and_the_repair_turn_saves_the_plan() {
    let bad = r#"{"plans":[
        {"steps":[{"skill":"climb_onto","object":"ghost_box"}]},
        {"steps":[{"skill":"jump","object":"platform"}]},
        {"steps":[{"skill":"walk_to","target":{"type":"point","x":55.0,"y":1.0}}]}]}"#;
    let (s, sink) = run(Liar::new(&[("proposer", 0, Some(bad))]), Method::Tree).await;
    let logs: Vec<String> = sink
        .0
        .iter()
        .filter_map(|e| match &e.event {
            EpisodeEvent::Log { message, .. } => Some(message.clone()),
            _ => None,
        })
        .collect();
    let all = logs.join("\n");
    assert!(all.contains("unknown object `ghost_box`"), "{all}");
    assert!(all.contains("not a primitive"), "{all}");
    assert!(all.contains("outside the feasible area"), "{all}");
    assert_eq!(s.roles["proposer"].invalid_answers, 1);
    assert!(s.success, "{}", s.end_reason);
}

#[tokio::test]
async fn out_of_range_rewards_and_unasked_ids_fall_back_to_priors() {
    // Both attempts (first and repair) are bad: the planner uses prior rewards and goes on.
    let bad =
        r#"{"nodes":[{"id":1,"r":7.5,"executable":true},{"id":42,"r":0.1,"executable":true}]}"#;
    let (s, _) = run(
        Liar::new(&[("evaluator", 0, Some(bad)), ("evaluator", 1, Some(bad))]),
        Method::Tree,
    )
    .await;
    assert_eq!(s.roles["evaluator"].invalid_answers, 2);
    assert!(s.success, "{}", s.end_reason);
}

#[tokio::test]
async fn transport_errors_and_non_json_answers_do_not_end_the_episode() {
    let script = [
        ("proposer", 0, None),
        ("advisor", 0, Some("I think you should replan.")),
        ("advisor", 1, None),
    ];
    let (s, sink) = run(Liar::new(&script), Method::CognitionBased).await;
    assert!(s.success, "{}", s.end_reason);
    assert!(s.roles["advisor"].invalid_answers >= 1);
    let errors = sink
        .0
        .iter()
        .filter(|e| matches!(&e.event, EpisodeEvent::LlmCall(c) if c.error.is_some()))
        .count();
    assert_eq!(errors, 2);
    // the advisor's fallback decided by rule
    assert!(sink.0.iter().any(
        |e| matches!(&e.event, EpisodeEvent::Advice(a) if a.suggestion.starts_with("fallback"))
    ));
}

#[test]
fn role_names_round_trip() {
    for r in LlmRole::ALL {
        assert_eq!(LlmRole::from_name(r.as_str()), Some(r));
    }
}
