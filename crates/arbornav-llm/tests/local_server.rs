//! Integration tests against a real OpenAI-compatible server (llama-cpp-python + Gemma 3 270M, started by
//! `scripts/local-llm.sh`). They are `#[ignore]`d in a plain `cargo test`; `scripts/ci-llm.sh` runs them
//! with `--ignored`:
//!
//! - `live_*` need `ARBORNAV_LOCAL_LLM_URL` (the server's base URL). Without it they skip with a message,
//!   except under `CI=true`, where a missing URL is a failure.
//! - `live_2_record_cassette` records a cassette and the live answers into `ARBORNAV_LLM_ARTIFACTS`.
//! - `replay_recorded_cassette` (run after the server is stopped) replays that cassette and checks that
//!   every answer is identical to the live one.
#![cfg(feature = "http")]
#![allow(clippy::unwrap_used)]

use arbornav_llm::{
    Cassette, ChatModel, ChatRequest, ChatResponse, CostLedger, EndpointLimits, Message,
    OpenAiConfig, OpenAiModel, Pricing, RecordingModel, ReplayModel, RetryPolicy, StructuredMode,
    StructuredPolicy, UsageSource,
};
use std::path::PathBuf;
use std::time::{Duration, Instant};

fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v == "true" || v == "1")
}

/// The server URL, or `None` (after saying so) when the test should skip.
fn server_url(test: &str) -> Option<String> {
    match std::env::var("ARBORNAV_LOCAL_LLM_URL")
        .ok()
        .filter(|v| !v.is_empty())
    {
        Some(url) => Some(url),
        None if in_ci() => panic!(
            "{test}: ARBORNAV_LOCAL_LLM_URL is not set under CI=true; run `bash scripts/ci-llm.sh`, \
             which starts the local server and sets it"
        ),
        None => {
            eprintln!(
                "SKIPPED {test}: ARBORNAV_LOCAL_LLM_URL is not set. Start a server with \
                 `scripts/local-llm.sh start` and export its URL, or run `bash scripts/ci-llm.sh`."
            );
            None
        }
    }
}

fn artifacts_dir(test: &str) -> Option<PathBuf> {
    match std::env::var("ARBORNAV_LLM_ARTIFACTS")
        .ok()
        .filter(|v| !v.is_empty())
    {
        Some(dir) => Some(PathBuf::from(dir)),
        None if in_ci() => panic!(
            "{test}: ARBORNAV_LLM_ARTIFACTS is not set under CI=true (scripts/ci-llm.sh sets it)"
        ),
        None => {
            eprintln!(
                "SKIPPED {test}: ARBORNAV_LLM_ARTIFACTS is not set (scripts/ci-llm.sh sets it)."
            );
            None
        }
    }
}

const MODEL: &str = "gemma-3-270m";

fn client(url: &str, policy: StructuredPolicy) -> OpenAiModel {
    // The key comes from OPENAI_API_KEY (ci-llm.sh sets a fake one, to check that it never reaches a file).
    let config = OpenAiConfig::from_env_with(Some(url.to_owned()), Some(MODEL.to_owned()), None)
        .unwrap()
        .with_structured(policy)
        .with_retry(RetryPolicy {
            max_retries: 2,
            request_timeout: Duration::from_secs(120),
            backoff_base: Duration::from_millis(200),
            ..RetryPolicy::default()
        })
        // The server computes one answer at a time.
        .with_limits(EndpointLimits {
            max_concurrency: 1,
            ..EndpointLimits::default()
        });
    OpenAiModel::new(config).unwrap()
}

fn primitive_schema() -> serde_json::Value {
    serde_json::json!({
        "type": "object",
        "properties": {
            "skill": {"type": "string", "enum": ["walk_to", "push_to", "climb_onto"]},
            "object": {"type": "string", "enum": ["red_box", "blue_box", "platform"]}
        },
        "required": ["skill", "object"],
        "additionalProperties": false
    })
}

fn requests() -> Vec<ChatRequest> {
    let system =
        Message::system("You control a quadruped robot. Answer with the next primitive as JSON.");
    vec![
        ChatRequest::new(vec![
            system.clone(),
            Message::user("The platform is 0.40 m high. A red box is nearby. Next?"),
        ])
        .with_schema("primitive", primitive_schema())
        .with_temperature(0.0)
        .with_seed(7)
        .with_max_tokens(48)
        .with_label("proposer"),
        ChatRequest::new(vec![
            system,
            Message::user("You stand on the red box next to the platform. Next?"),
        ])
        .with_schema("primitive", primitive_schema())
        .with_temperature(0.0)
        .with_seed(7)
        .with_max_tokens(48)
        .with_label("advisor"),
        ChatRequest::new(vec![Message::user("Say hello in three words.")])
            .with_temperature(0.0)
            .with_seed(7)
            .with_max_tokens(16)
            .with_label("chat"),
    ]
}

#[tokio::test]
#[ignore = "needs a local LLM server: bash scripts/ci-llm.sh"]
async fn live_1_structured_output_usage_and_fallback() {
    let Some(url) = server_url("live_1_structured_output_usage_and_fallback") else {
        return;
    };
    let model = client(&url, StructuredPolicy::Auto);
    let request = requests().remove(0);
    // Tests run in name order under --test-threads 1, so this one normally meets the endpoint first.
    let mode_before = model.current_mode();
    let start = Instant::now();
    let r = model.complete(&request).await.unwrap();
    let first_latency = start.elapsed();
    let json = r.json.clone().expect("a schema request gives JSON");
    arbornav_llm::validate_json(&primitive_schema(), &json).unwrap();
    assert_eq!(
        r.usage.source,
        UsageSource::Reported,
        "llama.cpp reports usage"
    );
    assert!(
        r.usage.prompt_tokens > 10 && r.usage.completion_tokens > 0,
        "{:?}",
        r.usage
    );
    assert!(!r.model.is_empty());
    // llama-cpp-python's server only takes `json_object` with a schema: the client must have learned that.
    let mode = model.current_mode();
    eprintln!(
        "live call: {:.2} s, {} attempt(s), usage {:?}, mode now {}, answer {}",
        first_latency.as_secs_f64(),
        r.attempts,
        r.usage,
        mode.as_str(),
        r.text
    );
    assert_ne!(
        mode,
        StructuredMode::JsonSchema,
        "expected the server to refuse json_schema"
    );
    if mode_before == StructuredMode::JsonSchema {
        assert!(r.attempts >= 2, "the refusal costs one attempt");
    }

    // The learned mode is used directly by the next call.
    let again = model.complete(&requests().remove(1)).await.unwrap();
    assert_eq!(again.attempts, 1, "{again:?}");
    assert!(again.json.is_some());

    // Plain text, no schema.
    let text = model.complete(&requests().remove(2)).await.unwrap();
    // A 270M base model may end its turn at once: the text may be empty, the accounting may not.
    assert!(
        text.json.is_none() && text.usage.prompt_tokens > 0,
        "{text:?}"
    );
    eprintln!("plain text answer: {:?}", text.text);
    assert!(text.usage.completion_tokens <= 16 + 1, "{:?}", text.usage);

    // Prompt-only fallback (no response_format at all): the request must go through and be accounted;
    // a 270M base model may or may not produce valid JSON without a grammar, so both outcomes are checked.
    let text_mode = client(&url, StructuredPolicy::Fixed(StructuredMode::Text));
    match text_mode.complete(&requests().remove(0)).await {
        Ok(r) => {
            arbornav_llm::validate_json(&primitive_schema(), r.json.as_ref().unwrap()).unwrap();
            eprintln!("text mode answered valid JSON: {}", r.text);
        }
        Err(arbornav_llm::LlmError::InvalidAnswer {
            raw,
            attempts,
            reason,
            usage,
        }) => {
            assert_eq!(attempts, 2, "one repair turn");
            assert!(usage.completion_tokens > 0, "the rejected answer is billed");
            eprintln!("text mode: invalid after repair ({reason}); said {raw:.120}");
        }
        Err(e) => panic!("text mode failed with a non-answer error: {e}"),
    }
}

#[tokio::test]
#[ignore = "needs a local LLM server: bash scripts/ci-llm.sh"]
async fn live_2_record_cassette() {
    let Some(url) = server_url("live_2_record_cassette") else {
        return;
    };
    let Some(dir) = artifacts_dir("live_2_record_cassette") else {
        return;
    };
    std::fs::create_dir_all(&dir).unwrap();
    let cassette = Cassette::create(dir.join("local.cassette.jsonl")).unwrap();
    let model = RecordingModel::new(client(&url, StructuredPolicy::Auto), cassette);
    let ledger = CostLedger::new(Pricing::embedded().unwrap());
    let mut live: Vec<(ChatRequest, ChatResponse)> = Vec::new();
    for request in requests() {
        let response = model.complete(&request).await.unwrap();
        let label = request.label.clone().unwrap_or_default();
        let cost = ledger
            .record(&label, &response, "gpt-4o-2024-05-13")
            .unwrap();
        // By hand: $5 per million prompt tokens, $15 per million completion tokens.
        let by_hand = (f64::from(response.usage.prompt_tokens) * 5.0
            + f64::from(response.usage.completion_tokens) * 15.0)
            / 1e6;
        assert!((cost - by_hand).abs() < 1e-12, "{cost} vs {by_hand}");
        eprintln!(
            "recorded {label}: {:.2} s, {:?}, priced as gpt-4o-2024-05-13: {cost:.6} USD",
            response.latency.as_secs_f64(),
            response.usage
        );
        live.push((request, response));
    }
    std::fs::write(
        dir.join("live-responses.json"),
        serde_json::to_string_pretty(&live).unwrap(),
    )
    .unwrap();
    std::fs::write(dir.join("server-url.txt"), &url).unwrap();
    std::fs::write(
        dir.join("ledger.json"),
        serde_json::to_string_pretty(&ledger.by_label()).unwrap(),
    )
    .unwrap();
    assert_eq!(
        Cassette::read(&dir.join("local.cassette.jsonl"))
            .unwrap()
            .len(),
        live.len()
    );
}

#[tokio::test]
#[ignore = "replays what live_2_record_cassette recorded: bash scripts/ci-llm.sh"]
async fn replay_recorded_cassette() {
    let Some(dir) = artifacts_dir("replay_recorded_cassette") else {
        return;
    };
    let live_path = dir.join("live-responses.json");
    let live: Vec<(ChatRequest, ChatResponse)> = match std::fs::read_to_string(&live_path) {
        Ok(text) => serde_json::from_str(&text).unwrap(),
        Err(e) if in_ci() => panic!(
            "{}: {e}; live_2_record_cassette must run first",
            live_path.display()
        ),
        Err(e) => {
            eprintln!(
                "SKIPPED replay_recorded_cassette: {}: {e}",
                live_path.display()
            );
            return;
        }
    };
    // The server must be gone: the replay is offline.
    let url = std::fs::read_to_string(dir.join("server-url.txt")).unwrap();
    let authority = url
        .trim()
        .trim_start_matches("http://")
        .split('/')
        .next()
        .unwrap()
        .to_owned();
    let addr: std::net::SocketAddr = authority.parse().unwrap();
    assert!(
        std::net::TcpStream::connect_timeout(&addr, Duration::from_millis(300)).is_err(),
        "the server at {url} still answers; stop it before replaying"
    );
    let replay = ReplayModel::from_file(&dir.join("local.cassette.jsonl"))
        .unwrap()
        .with_model(MODEL);
    assert_eq!(live.len(), 3);
    for (request, response) in &live {
        let replayed = replay.complete(request).await.unwrap();
        assert_eq!(
            &replayed, response,
            "replay differs for {:?}",
            request.label
        );
    }
    // A request that was never recorded is a clear miss.
    let unrecorded = ChatRequest::new(vec![Message::user("never asked")]);
    assert!(matches!(
        replay.complete(&unrecorded).await,
        Err(arbornav_llm::LlmError::ReplayMiss { .. })
    ));
}
