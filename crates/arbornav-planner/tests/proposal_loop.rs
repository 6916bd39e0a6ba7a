//! The proposal loop: what a repair turn says when an answer has no plan, and when the planner gives up.

#![allow(clippy::unwrap_used)]

mod common;

use arbornav_llm::{BackendInfo, ChatModel, ChatRequest, ChatResponse, LlmError, Role, Usage};
use arbornav_planner::{EndReason, EpisodeEvent, Method, OfflineModel, Planner, VecSink};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Answers the proposer from `answer(n)` (n-th proposer call, 0-based; `None`: ask the offline backend) and
/// keeps every proposer request it was sent.
struct Scripted {
    inner: OfflineModel,
    answer: fn(u32) -> Option<String>,
    proposer_requests: Mutex<Vec<ChatRequest>>,
}

impl Scripted {
    fn new(answer: fn(u32) -> Option<String>) -> Self {
        Self {
            inner: OfflineModel::new(),
            answer,
            proposer_requests: Mutex::new(Vec::new()),
        }
    }
}

#[async_trait::async_trait]
impl ChatModel for Scripted {
    async fn complete(&self, request: &ChatRequest) -> Result<ChatResponse, LlmError> {
        let role = request.schema.as_ref().unwrap().name.clone();
        if role != "proposer" {
            return self.inner.complete(request).await;
        }
        let n = {
            let mut seen = self.proposer_requests.lock().unwrap();
            seen.push(request.clone());
            seen.len() as u32 - 1
        };
        match (self.answer)(n) {
            None => self.inner.complete(request).await,
            Some(text) => Ok(ChatResponse {
                json: serde_json::from_str(&text).ok(),
                text,
                usage: Usage {
                    prompt_tokens: 100,
                    completion_tokens: 10,
                    ..Usage::default()
                },
                model: "scripted".into(),
                latency: Duration::ZERO,
                attempts: 1,
            }),
        }
    }
    fn info(&self) -> BackendInfo {
        BackendInfo {
            backend: "scripted".into(),
            model: "scripted".into(),
            endpoint: None,
        }
    }
}

/// A proposer that answers `{"plans": []}` proposes nothing from here: that is its answer, taken once.
/// It used to get a repair turn with an empty reason ("Rejected: . Answer again…"), a second call that
/// could say nothing new, counted as an invalid answer.
#[tokio::test]
async fn an_empty_plan_list_is_an_answer_not_a_repair() {
    let model = Arc::new(Scripted::new(|n| {
        (n == 0).then(|| r#"{"plans": []}"#.to_owned())
    }));
    let planner = Planner::builder()
        .method(Method::Tree)
        .model(model.clone())
        .seed(5)
        .build()
        .unwrap();
    let mut env = common::s3();
    let mut sink = VecSink::default();
    let summary = planner.run_episode(&mut env, &mut sink).await.unwrap();
    let requests = model.proposer_requests.lock().unwrap();
    for (i, r) in requests.iter().enumerate() {
        for m in &r.messages {
            assert!(
                !m.content.contains("Rejected: ."),
                "request {i} carries an empty rejection: {}",
                m.content
            );
        }
    }
    // The next proposer call is a fresh proposal (system + facts), not a repair of the empty answer.
    let next = requests
        .get(1)
        .expect("a second proposal after the empty one");
    assert_eq!(next.messages.len(), 2, "{:?}", next.messages);
    assert_eq!(next.messages[1].role, Role::User);
    assert_eq!(summary.roles["proposer"].invalid_answers, 0, "{summary:?}");
    assert!(summary.success, "{summary:?}");
    assert!(
        summary.replans >= 1,
        "the empty proposal left no plan: a replan"
    );
}

/// Exploring plans that run to their end are proposals that gave an executable plan: they do not count
/// towards "no executable plan after 3 proposals". Here every proposal is one walk that succeeds; the
/// episode used to end after four of them with "planner gave up: no executable plan after 3 proposals".
#[tokio::test]
async fn exploring_plans_that_run_are_not_stalls() {
    let model = Arc::new(Scripted::new(|n| {
        let (x, y) = if n % 2 == 0 { (2.0, 3.6) } else { (1.0, 2.0) };
        Some(format!(
            r#"{{"plans":[{{"steps":[{{"skill":"walk_to","target":{{"type":"point","x":{x},"y":{y}}}}}]}}]}}"#
        ))
    }));
    let planner = Planner::builder()
        .method(Method::FailureBased)
        .model(model.clone())
        .seed(5)
        .build()
        .unwrap();
    let mut env = common::s1();
    let mut sink = VecSink::default();
    let summary = planner.run_episode(&mut env, &mut sink).await.unwrap();
    let walks = sink
        .0
        .iter()
        .filter(
            |e| matches!(&e.event, EpisodeEvent::Executed { outcome, .. } if outcome.is_success()),
        )
        .count();
    assert_eq!(
        summary.end_reason,
        EndReason::BudgetExhausted,
        "after {walks} successful walks"
    );
    assert_eq!(summary.plan_length, 10);
}

/// Proposals that leave nothing executable still end the episode after `max_stalls` of them in a row,
/// with a message that says so.
#[tokio::test]
async fn proposals_without_an_executable_plan_end_the_episode() {
    let model = Arc::new(Scripted::new(|_| {
        Some(r#"{"plans":[{"steps":[{"skill":"climb_onto","object":"no_such_box"}]}]}"#.to_owned())
    }));
    let planner = Planner::builder()
        .method(Method::FailureBased)
        .model(model.clone())
        .seed(5)
        .build()
        .unwrap();
    let mut env = common::s1();
    let mut sink = VecSink::default();
    let summary = planner.run_episode(&mut env, &mut sink).await.unwrap();
    assert_eq!(summary.end_reason, EndReason::GaveUp { proposals: 3 });
    assert_eq!(
        summary.end_reason.to_string(),
        "planner gave up: no executable plan after 3 proposals in a row"
    );
    assert_eq!(summary.plan_length, 0);
}
