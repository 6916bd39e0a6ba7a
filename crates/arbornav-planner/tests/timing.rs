//! Timing of whole offline episodes (ignored by default: run with `--ignored --nocapture`).

#![allow(clippy::unwrap_used)]

mod common;

use arbornav_llm::{Message, count_chat_tokens};
use arbornav_planner::{Method, NullSink, OfflineModel, Planner};
use std::sync::Arc;
use std::time::Instant;

#[tokio::test]
#[ignore]
async fn episode_wall_time() {
    let model = Arc::new(OfflineModel::new());
    let t0 = Instant::now();
    let mut n = 0;
    for (name, make) in [
        ("S1", common::s1 as fn() -> common::ModelEnv),
        ("S2", common::s2),
        ("S3", common::s3),
    ] {
        for method in Method::ALL {
            let t = Instant::now();
            for seed in 0..10 {
                let planner = Planner::builder()
                    .method(method)
                    .model(model.clone())
                    .seed(seed)
                    .build()
                    .unwrap();
                let mut env = make();
                planner.run_episode(&mut env, &mut NullSink).await.unwrap();
                n += 1;
            }
            println!(
                "{name} {method}: {:.2} ms/episode",
                t.elapsed().as_secs_f64() * 100.0
            );
        }
    }
    println!("total {n} episodes in {:.3} s", t0.elapsed().as_secs_f64());
    let text = "{\"goal\":\"platform\",\"area_m\":[[0,0],[10,0],[10,6],[0,6]]}".repeat(20);
    let msgs = vec![Message::system("You plan.".repeat(40)), Message::user(text)];
    count_chat_tokens("gpt-4o-2024-05-13", &msgs);
    let t = Instant::now();
    let mut tokens = 0;
    for _ in 0..1000 {
        tokens = count_chat_tokens("gpt-4o-2024-05-13", &msgs);
    }
    println!(
        "count_chat_tokens of {tokens} tokens: {:.1} µs",
        t.elapsed().as_secs_f64() * 1e3
    );
}
