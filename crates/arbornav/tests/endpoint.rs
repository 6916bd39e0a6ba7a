//! The planner against a loopback OpenAI-compatible server that behaves like a hostile or costly one:
//! rejected answers that are billed are paid for (episode cost, cost cap), and a key the server echoes
//! back is never recorded (cassette, every decompressed MCAP message) nor printed. Like vLLM, the server
//! refuses a `seed` outside the signed 64-bit range (HTTP 400).
#![allow(clippy::unwrap_used)]

use arbornav::bench::BenchConfig;
use arbornav::llm::{
    ApiKey, Cassette, ChatModel, ChatRequest, Message, OpenAiConfig, OpenAiModel, Pricing,
    RecordingModel, RetryPolicy, Role, StructuredMode, StructuredPolicy,
};
use arbornav::planner::{Method, OfflineModel};
use arbornav::sim::Scenario;
use arbornav::{Executor, PlannerOptions};
use serde_json::{Value, json};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

/// A key no pattern would recognise: only the configured key itself can find it.
const KEY: &str = "loopback-secret-5d1e8a03b7";

/// Given the index of a request and its body, the assistant's text and the usage billed for it; `None`
/// answers 503 Service Unavailable (billed nothing).
type Answer = fn(usize, &Value) -> Option<(String, u32, u32)>;

struct Server {
    url: String,
    requests: Arc<AtomicUsize>,
    billed: Arc<Mutex<(u64, u64)>>,
}

impl Server {
    async fn start(answer: Answer) -> Server {
        let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
        let url = format!("http://{}/v1", listener.local_addr().unwrap());
        let requests = Arc::new(AtomicUsize::new(0));
        let billed = Arc::new(Mutex::new((0, 0)));
        let (r, b) = (requests.clone(), billed.clone());
        tokio::spawn(async move {
            while let Ok((stream, _)) = listener.accept().await {
                let (r, b) = (r.clone(), b.clone());
                tokio::spawn(async move { serve(stream, answer, &r, &b).await });
            }
        });
        Server {
            url,
            requests,
            billed,
        }
    }
}

async fn serve(
    mut stream: TcpStream,
    answer: Answer,
    requests: &AtomicUsize,
    billed: &Mutex<(u64, u64)>,
) {
    let mut buf = Vec::new();
    let mut chunk = [0u8; 8192];
    let head_end = loop {
        if let Some(p) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            break p + 4;
        }
        match stream.read(&mut chunk).await {
            Ok(0) | Err(_) => return,
            Ok(n) => buf.extend_from_slice(&chunk[..n]),
        }
    };
    let head = String::from_utf8_lossy(&buf[..head_end]).to_ascii_lowercase();
    let length: usize = head
        .lines()
        .find_map(|l| l.strip_prefix("content-length:"))
        .map_or(0, |v| v.trim().parse().unwrap());
    while buf.len() < head_end + length {
        match stream.read(&mut chunk).await {
            Ok(0) | Err(_) => return,
            Ok(n) => buf.extend_from_slice(&chunk[..n]),
        }
    }
    let body: Value = serde_json::from_slice(&buf[head_end..head_end + length]).unwrap();
    let index = requests.fetch_add(1, Ordering::SeqCst);
    // Like vLLM, which validates `seed` as a signed 64-bit integer and answers 400 otherwise.
    if body.get("seed").is_some_and(|s| s.as_i64().is_none()) {
        let reply = r#"{"object":"error","message":"seed: Input should be less than or equal to 9223372036854775807","code":400}"#;
        return error_reply(stream, "400 Bad Request", reply).await;
    }
    let Some((text, prompt, completion)) = answer(index, &body) else {
        let reply = r#"{"error":{"message":"overloaded","type":"server_error"}}"#;
        return error_reply(stream, "503 Service Unavailable", reply).await;
    };
    {
        let mut b = billed.lock().unwrap();
        b.0 += u64::from(prompt);
        b.1 += u64::from(completion);
    }
    let reply = json!({
        "id": format!("c{index}"), "object": "chat.completion",
        // A server that echoes the key even in its model id.
        "model": format!("echo {KEY}"),
        "choices": [{"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": prompt, "completion_tokens": completion, "total_tokens": prompt + completion},
    })
    .to_string();
    let response = format!(
        "HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{reply}",
        reply.len()
    );
    let _ = stream.write_all(response.as_bytes()).await;
    let _ = stream.shutdown().await;
}

/// Answers with an error status and a JSON body, then closes.
async fn error_reply(mut stream: TcpStream, status: &str, body: &str) {
    let response = format!(
        "HTTP/1.1 {status}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    let _ = stream.write_all(response.as_bytes()).await;
    let _ = stream.shutdown().await;
}

fn model(url: &str) -> OpenAiModel {
    OpenAiModel::new(
        OpenAiConfig::new(url, "gpt-4o-2024-05-13")
            .with_api_key(ApiKey::new(KEY))
            .with_structured(StructuredPolicy::Fixed(StructuredMode::JsonSchema))
            .with_retry(RetryPolicy {
                max_retries: 1,
                backoff_base: Duration::from_millis(5),
                backoff_max: Duration::from_millis(10),
                retry_after_cap: Duration::from_millis(10),
                request_timeout: Duration::from_secs(10),
                connect_timeout: Duration::from_secs(2),
            }),
    )
    .unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("arbornav-endpoint-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// One episode (seed 1, perfect executor, not recorded) against `server`.
async fn episode(
    server: &Server,
    scenario: &Scenario,
    method: Method,
    opts: &PlannerOptions,
) -> anyhow::Result<arbornav::planner::EpisodeSummary> {
    arbornav::run_episode(
        scenario,
        method,
        1,
        Arc::new(model(&server.url)),
        opts,
        &Executor::Perfect,
        None,
    )
    .await
}

/// A benchmark of `runs` episodes of one scenario and method against `server`, one at a time, under a
/// cost cap.
async fn bench(
    server: &Server,
    scenario: Scenario,
    method: Method,
    runs: u32,
    cost_cap_usd: f64,
    planner: PlannerOptions,
    out: &std::path::Path,
) -> arbornav::BenchOutcome {
    let cfg = BenchConfig {
        scenarios: vec![Arc::new(scenario)],
        methods: vec![method],
        runs,
        seed: 0,
        jobs: 1,
        cost_cap_usd: Some(cost_cap_usd),
        resume: false,
        out_dir: out.to_owned(),
        record: false,
        pace: None,
        planner,
        executor: Executor::Perfect,
        references: Default::default(),
    };
    let (_tx, rx) = tokio::sync::watch::channel(false);
    arbornav::run_benchmark(
        &cfg,
        Arc::new(model(&server.url)),
        Arc::from(arbornav::progress_for_stdout(true)),
        rx,
    )
    .await
    .unwrap()
}

/// Schema-breaking JSON, billed 1000 prompt + 100 completion tokens.
fn rejected_but_billed(_index: usize, _body: &Value) -> Option<(String, u32, u32)> {
    Some((r#"{"unexpected": true}"#.to_owned(), 1000, 100))
}

/// USD of `prompt` + `completion` tokens at gpt-4o-2024-05-13's prices (5 / 15 per million).
fn usd(prompt: u64, completion: u64) -> f64 {
    (prompt as f64 * 5.0 + completion as f64 * 15.0) / 1e6
}

#[tokio::test]
async fn billed_rejected_answers_are_counted_and_stop_the_cost_cap() {
    let server = Server::start(rejected_but_billed).await;
    let opts = PlannerOptions::with_pricing(Pricing::embedded().unwrap());
    let scenario = Scenario::builtin("S1").unwrap();
    let summary = episode(&server, &scenario, Method::Tree, &opts)
        .await
        .unwrap();
    let (prompt, completion) = *server.billed.lock().unwrap();
    assert!(prompt > 0);
    let expected = usd(prompt, completion);
    assert!(
        (summary.cost_usd - expected).abs() < 1e-9,
        "the episode cost {} USD, the server billed {expected} USD",
        summary.cost_usd
    );
    let by_role: u64 = summary.roles.values().map(|r| r.prompt_tokens).sum();
    assert_eq!(
        by_role, prompt,
        "per-role tokens include the rejected answers"
    );

    // The cost cap sees that cost: after the first episode (≥ 0.01 USD) no other starts.
    let server = Server::start(rejected_but_billed).await;
    let out = scratch("cap");
    let outcome = bench(&server, scenario, Method::Tree, 3, 0.01, opts, &out).await;
    assert_eq!(
        outcome.lines.len(),
        1,
        "the cost cap stops the run after one episode"
    );
    assert!(outcome.lines[0].summary.cost_usd >= 0.01);
    let _ = std::fs::remove_dir_all(&out);
}

/// The request a wire body was made from (messages, schema and seed are what the offline backend reads).
fn request_of(body: &Value) -> ChatRequest {
    let messages = body["messages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            let content = m["content"].as_str().unwrap_or_default().to_owned();
            match m["role"].as_str() {
                Some("system") => Message::system(content),
                Some("assistant") => Message::assistant(content),
                _ => Message::user(content),
            }
        })
        .collect();
    let format = &body["response_format"]["json_schema"];
    let mut request = ChatRequest::new(messages).with_schema(
        format["name"].as_str().unwrap_or_default(),
        format["schema"].clone(),
    );
    if let Some(seed) = body["seed"].as_u64() {
        request = request.with_seed(seed);
    }
    request
}

/// Sensible answers (the offline backend's) that echo the key wherever text goes: the advisor's
/// suggestion, an extra plan naming the key as an object, and a first proposal that is not JSON at all.
fn echoing(index: usize, body: &Value) -> Option<(String, u32, u32)> {
    if index < 2 {
        return Some((format!("I cannot plan; your key is {KEY}."), 50, 10));
    }
    let request = request_of(body);
    assert!(request.messages.iter().any(|m| m.role == Role::User));
    let mut answer = OfflineModel::new().answer(&request).unwrap();
    if let Some(s) = answer.get_mut("suggestion") {
        *s = Value::from(format!(
            "{} (the key is {KEY})",
            s.as_str().unwrap_or_default()
        ));
    }
    if let Some(Value::Array(plans)) = answer.get_mut("plans") {
        plans.push(json!({"steps": [{"skill": "climb_onto", "object": KEY}]}));
    }
    Some((answer.to_string(), 100, 20))
}

#[tokio::test]
async fn an_echoed_key_is_in_no_cassette_and_no_mcap_message() {
    let server = Server::start(echoing).await;
    let dir = scratch("echo");
    let cassette = dir.join("calls.jsonl");
    let mcap = dir.join("S1.mcap");
    let recording = RecordingModel::new(model(&server.url), Cassette::create(&cassette).unwrap());
    let model: Arc<dyn ChatModel> = Arc::new(recording);
    let opts = PlannerOptions::with_pricing(Pricing::embedded().unwrap());
    let summary = arbornav::run_episode(
        &Scenario::builtin("S1").unwrap(),
        Method::Tree,
        2,
        model,
        &opts,
        &Executor::Perfect,
        Some(&mcap),
    )
    .await
    .unwrap();
    assert!(server.requests.load(Ordering::SeqCst) > 3);
    assert!(!format!("{summary:?}").contains(KEY));

    let text = std::fs::read_to_string(&cassette).unwrap();
    assert!(!text.contains(KEY), "the cassette holds the key");
    assert!(
        text.contains("[redacted]"),
        "the server's echo reached the cassette redacted"
    );

    let bytes = std::fs::read(&mcap).unwrap();
    let messages = arbornav::record::read_messages(&bytes, &mcap).unwrap();
    assert!(messages.len() > 10);
    let mut redacted_topics = std::collections::BTreeSet::new();
    for m in &messages {
        let payload = String::from_utf8_lossy(&m.data);
        assert!(
            !payload.contains(KEY),
            "{} holds the key: {payload:.300}",
            m.topic
        );
        if payload.contains("[redacted]") {
            redacted_topics.insert(m.topic.clone());
        }
    }
    // The messages really carried the echo (so the check above checked something).
    for topic in ["/llm", "/log", "/advisor"] {
        assert!(
            redacted_topics.contains(topic),
            "{topic}: {redacted_topics:?}"
        );
    }
    // Nor in the file's uncompressed parts (metadata, attachments, schemas).
    assert!(!bytes.windows(KEY.len()).any(|w| w == KEY.as_bytes()));

    // What `replay` prints of it.
    let recorded = arbornav::record::read_episode(&mcap).unwrap();
    for line in recorded.timeline() {
        assert!(!line.contains(KEY), "{line}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The offline backend's answer to the request in `body`, as a server would send it.
fn offline_answer(body: &Value) -> String {
    OfflineModel::new()
        .answer(&request_of(body))
        .unwrap()
        .to_string()
}

/// Good answers billed 1000 + 100 tokens for the first `BILLED_CALLS` requests, then 503 for good.
const BILLED_CALLS: usize = 4;
fn billed_then_unavailable(index: usize, body: &Value) -> Option<(String, u32, u32)> {
    (index < BILLED_CALLS).then(|| (offline_answer(body), 1000, 100))
}

/// Unavailable from the first request on.
fn unavailable(_index: usize, _body: &Value) -> Option<(String, u32, u32)> {
    None
}

/// An episode that ends because the model became unavailable after billed calls carries what they cost,
/// and the benchmark counts it in its totals and for the cost cap.
#[tokio::test]
async fn an_episode_cut_short_by_an_unavailable_model_is_paid_for() {
    let opts = PlannerOptions::with_pricing(Pricing::embedded().unwrap());
    let scenario = Scenario::builtin("S4").unwrap();
    let server = Server::start(billed_then_unavailable).await;
    let err = episode(&server, &scenario, Method::StepBased, &opts)
        .await
        .unwrap_err();
    let expected = usd(BILLED_CALLS as u64 * 1000, BILLED_CALLS as u64 * 100);
    let planner_error = err
        .downcast_ref::<arbornav::planner::PlannerError>()
        .unwrap();
    assert!(
        matches!(
            planner_error,
            arbornav::planner::PlannerError::ModelUnavailable { .. }
        ),
        "{err:#}"
    );
    let spent = planner_error.spent().unwrap();
    assert!(
        (spent.cost_usd - expected).abs() < 1e-9,
        "the error carries {} USD, the server billed {expected} USD",
        spent.cost_usd
    );
    let prompt: u64 = spent.roles.values().map(|r| r.prompt_tokens).sum();
    assert_eq!(prompt, BILLED_CALLS as u64 * 1000);
    assert!(format!("{err:#}").contains("USD before"), "{err:#}");

    // The benchmark: the episode did not run, its cost is in the totals and reaches the cap.
    let server = Server::start(billed_then_unavailable).await;
    let out = scratch("unavailable");
    let outcome = bench(
        &server,
        scenario,
        Method::StepBased,
        2,
        expected / 2.0,
        opts,
        &out,
    )
    .await;
    assert!(outcome.lines.is_empty());
    assert_eq!(outcome.errors.len(), 1, "{:?}", outcome.errors);
    assert!(
        (outcome.totals.cost_usd - expected).abs() < 1e-9,
        "the run's total is {} USD, the server billed {expected} USD",
        outcome.totals.cost_usd
    );
    assert!((outcome.totals.not_run_cost_usd - expected).abs() < 1e-9);
    assert_eq!(outcome.ending, arbornav::Ending::CostCapReached);
    let _ = std::fs::remove_dir_all(&out);
}

/// Three failed calls in a row make the model unavailable, and the episode makes no call after them:
/// neither from the start nor after billed calls, for every method (without_replan gives up after its
/// two proposal attempts, before a third call).
#[tokio::test]
async fn no_call_after_the_model_is_declared_unavailable() {
    let opts = PlannerOptions::with_pricing(Pricing::embedded().unwrap());
    let scenario = Scenario::builtin("S4").unwrap();
    // Each failed call is tried twice by the client (`model`: one retry).
    let attempts_per_call = 2;
    for (answer, good) in [
        (unavailable as Answer, 0),
        (billed_then_unavailable as Answer, BILLED_CALLS),
    ] {
        for method in Method::ALL {
            if good > 0 && matches!(method, Method::WithoutReplan | Method::FailureBased) {
                // They ask again only after a failed step, and S4 may not need one: nothing to test.
                continue;
            }
            let server = Server::start(answer).await;
            let err = episode(&server, &scenario, method, &opts)
                .await
                .unwrap_err();
            let spent = err
                .downcast_ref::<arbornav::planner::PlannerError>()
                .and_then(|e| e.spent())
                .unwrap_or_else(|| panic!("{method}: {err:#}"));
            let requests = server.requests.load(Ordering::SeqCst);
            let failed = if method == Method::WithoutReplan && good == 0 {
                2
            } else {
                3
            };
            assert_eq!(
                (spent.calls(), requests),
                ((good + failed) as u64, good + failed * attempts_per_call),
                "{method} after {good} good calls: calls made, HTTP requests the server saw"
            );
        }
    }
}
