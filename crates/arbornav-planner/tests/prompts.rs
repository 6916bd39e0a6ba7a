//! Prompt snapshots, one per role and prompt version: the exact system message, facts block and answer
//! schema the planner sends in the first calls of a scenario-1 episode (tree method, offline backend). A
//! change to any prompt shows up here as a diff to review.

#![allow(clippy::unwrap_used)]

mod common;

use arbornav_planner::{
    EpisodeEvent, LlmCallRecord, Method, OfflineModel, Planner, PromptVersion, VecSink,
};
use std::collections::BTreeMap;
use std::sync::Arc;

async fn first_calls(version: PromptVersion) -> BTreeMap<String, LlmCallRecord> {
    let planner = Planner::builder()
        .method(Method::Tree)
        .model(Arc::new(OfflineModel::new()))
        .seed(11)
        .prompts(version)
        .reasoning(version == PromptVersion::V2)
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
    for version in PromptVersion::ALL {
        let calls = first_calls(version).await;
        for role in ["proposer", "evaluator", "advisor", "arborist"] {
            let c = calls.get(role).unwrap_or_else(|| panic!("no {role} call"));
            assert_eq!(c.request.prompt_version.as_deref(), Some(version.as_str()));
            insta::assert_snapshot!(format!("{version}_{role}"), render(c));
        }
    }
}

#[tokio::test]
async fn requests_are_deterministic() {
    let a = first_calls(PromptVersion::V2).await;
    let b = first_calls(PromptVersion::V2).await;
    for (role, c) in &a {
        assert_eq!(c.request, b[role].request, "{role}");
        assert_eq!(
            c.response.as_ref().unwrap().text,
            b[role].response.as_ref().unwrap().text,
            "{role}"
        );
    }
}

/// docs/planner.md shows the system messages of the default prompts whole: each role's text and the
/// shared frame are there verbatim, so the page cannot drift from what a model is sent.
#[test]
fn the_docs_show_the_default_system_prompts_verbatim() {
    use arbornav_planner::LlmRole;
    let docs = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/planner.md"
    ))
    .unwrap();
    for role in LlmRole::ALL {
        let prompt = role.system_prompt_for(PromptVersion::default(), true);
        let (own, frame) = prompt.split_once("\n\nWORLD.").unwrap();
        assert!(
            docs.contains(own),
            "docs/planner.md lacks the v2 {role} prompt"
        );
        assert!(
            docs.contains(&format!("WORLD.{frame}")),
            "docs/planner.md lacks the v2 frame"
        );
    }
}
