//! Prompt snapshots, one per role: the exact system message, facts block and answer schema the planner
//! sends in the first calls of a scenario-1 episode (tree method, offline backend). A change to any prompt
//! shows up here as a diff to review.

#![allow(clippy::unwrap_used)]

mod common;

use arbornav_planner::{EpisodeEvent, LlmCallRecord, Method, OfflineModel, Planner, VecSink};
use std::collections::BTreeMap;
use std::sync::Arc;

async fn first_calls() -> BTreeMap<String, LlmCallRecord> {
    let planner = Planner::builder()
        .method(Method::Tree)
        .model(Arc::new(OfflineModel::new()))
        .seed(11)
        .build()
        .unwrap();
    let mut env = common::s1();
    let mut sink = VecSink::default();
    planner.run_episode(&mut env, &mut sink).await.unwrap();
    let mut out = BTreeMap::new();
    for e in sink.0 {
        if let EpisodeEvent::LlmCall(c) = e.event {
            out.entry(c.role.clone()).or_insert(c);
        }
    }
    out
}

fn render(c: &LlmCallRecord) -> String {
    let mut s = String::new();
    for m in &c.request.messages {
        s.push_str(&format!("--- {:?}\n{}\n", m.role, m.content));
    }
    let schema = c.request.schema.as_ref().unwrap();
    s.push_str(&format!(
        "--- schema {}\n{}\n",
        schema.name,
        serde_json::to_string(&schema.schema).unwrap()
    ));
    let r = c.response.as_ref().unwrap();
    s.push_str(&format!(
        "--- answer ({} prompt + {} completion tokens)\n{}\n",
        r.usage.prompt_tokens, r.usage.completion_tokens, r.text
    ));
    s
}

#[tokio::test]
async fn prompts_per_role() {
    let calls = first_calls().await;
    for role in ["proposer", "evaluator", "advisor", "arborist"] {
        let c = calls.get(role).unwrap_or_else(|| panic!("no {role} call"));
        insta::assert_snapshot!(role, render(c));
    }
}

#[tokio::test]
async fn requests_are_deterministic() {
    let a = first_calls().await;
    let b = first_calls().await;
    for (role, c) in &a {
        assert_eq!(c.request, b[role].request, "{role}");
        assert_eq!(
            c.response.as_ref().unwrap().text,
            b[role].response.as_ref().unwrap().text,
            "{role}"
        );
    }
}
