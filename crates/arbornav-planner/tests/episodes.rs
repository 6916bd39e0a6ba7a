//! Whole episodes with the offline backend in a small perfect-controller environment (no simulator).

#![allow(clippy::unwrap_used)]

mod common;

use arbornav_planner::{EpisodeEvent, EpisodeSummary, Method, OfflineModel, Planner, VecSink};
use std::sync::Arc;

async fn run(method: Method, env: &mut common::ModelEnv, seed: u64) -> (EpisodeSummary, VecSink) {
    let planner = Planner::builder()
        .method(method)
        .model(Arc::new(OfflineModel::new()))
        .seed(seed)
        .build()
        .unwrap();
    let mut sink = VecSink::default();
    let summary = planner.run_episode(env, &mut sink).await.unwrap();
    (summary, sink)
}

fn trace(env: &common::ModelEnv) -> String {
    env.executed
        .iter()
        .map(|(p, f)| match f {
            None => format!("{p}"),
            Some(r) => format!("{p} [FAILED {r}]"),
        })
        .collect::<Vec<_>>()
        .join("\n  ")
}

#[tokio::test]
async fn dev_overview() {
    for (name, make) in [
        ("S1", common::s1 as fn() -> common::ModelEnv),
        ("S2", common::s2),
        ("S3", common::s3),
    ] {
        for method in Method::ALL {
            let mut env = make();
            let (s, sink) = run(method, &mut env, 1).await;
            let calls = sink
                .0
                .iter()
                .filter(|e| matches!(e.event, EpisodeEvent::LlmCall(_)))
                .count();
            println!(
                "{name} {method}: success={} len={} replans={} calls={calls} cost={:.4} end={}\n  {}",
                s.success,
                s.plan_length,
                s.replans,
                s.cost_usd,
                s.end_reason,
                trace(&env)
            );
            for (role, st) in &s.roles {
                println!(
                    "    {role}: {} calls, {} in, {} out, invalid {}",
                    st.calls, st.prompt_tokens, st.completion_tokens, st.invalid_answers
                );
            }
        }
    }
}

#[tokio::test]
async fn dev_prompt_sizes() {
    let mut env = common::s1();
    let (_, sink) = run(Method::Tree, &mut env, 1).await;
    let mut seen = std::collections::BTreeSet::new();
    for e in &sink.0 {
        if let EpisodeEvent::LlmCall(c) = &e.event {
            if !seen.insert(c.role.clone()) {
                continue;
            }
            let m = "gpt-4o-2024-05-13";
            let sys = arbornav_llm::count_tokens(m, &c.request.messages[0].content);
            let user = arbornav_llm::count_tokens(m, &c.request.messages[1].content);
            let schema = arbornav_llm::count_tokens(
                m,
                &serde_json::to_string(&c.request.schema.as_ref().unwrap().schema).unwrap(),
            );
            let out = c.response.as_ref().unwrap().usage.completion_tokens;
            println!(
                "{}: system {sys} user {user} schema {schema} out {out}\n{}\n{}",
                c.role,
                c.request.messages[1].content,
                c.response.as_ref().unwrap().text
            );
        }
    }
}
