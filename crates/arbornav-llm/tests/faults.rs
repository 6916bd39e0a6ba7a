//! Fault injection: a loopback HTTP/1.1 server that answers each request with the next scripted reply.
//! Every test checks the result (recovery or the right typed error), the number of attempts the policy
//! allows, and that the call ends within a bound.
#![cfg(feature = "http")]
#![allow(clippy::unwrap_used)]

use arbornav_llm::{
    ApiKey, ChatModel, ChatRequest, EndpointLimits, LlmError, Message, OpenAiConfig, OpenAiModel,
    RetryPolicy, StructuredMode, StructuredPolicy, UsageSource, count_chat_tokens, count_tokens,
};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

const FAKE_KEY: &str = "sk-test-faults-0123456789";

#[derive(Clone)]
enum Reply {
    /// Bytes written as they are, then the connection is closed.
    Raw(Vec<u8>),
    /// Waits, then writes.
    Slow(Duration, Vec<u8>),
    /// Headers announcing a long body, a few bytes of it, then close.
    CutMidBody,
    /// A 200 with a body of `bytes` bytes, announced by Content-Length or not.
    Huge { bytes: usize, content_length: bool },
    /// Chooses by the request body.
    By(fn(&str) -> Reply),
}

struct Server {
    url: String,
    requests: Arc<Mutex<Vec<String>>>,
    headers: Arc<Mutex<Vec<String>>>,
    max_in_flight: Arc<AtomicUsize>,
}

impl Server {
    async fn start(script: Vec<Reply>) -> Server {
        let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
        let url = format!("http://{}/v1", listener.local_addr().unwrap());
        let requests = Arc::new(Mutex::new(Vec::new()));
        let headers = Arc::new(Mutex::new(Vec::new()));
        let in_flight = Arc::new(AtomicUsize::new(0));
        let max_in_flight = Arc::new(AtomicUsize::new(0));
        let (r, h, inf, maxf) = (
            requests.clone(),
            headers.clone(),
            in_flight,
            max_in_flight.clone(),
        );
        let script = Arc::new(script);
        tokio::spawn(async move {
            loop {
                let Ok((stream, _)) = listener.accept().await else {
                    return;
                };
                let (r, h, inf, maxf, script) = (
                    r.clone(),
                    h.clone(),
                    inf.clone(),
                    maxf.clone(),
                    script.clone(),
                );
                tokio::spawn(async move {
                    let now = inf.fetch_add(1, Ordering::SeqCst) + 1;
                    maxf.fetch_max(now, Ordering::SeqCst);
                    serve(stream, &r, &h, &script).await;
                    inf.fetch_sub(1, Ordering::SeqCst);
                });
            }
        });
        Server {
            url,
            requests,
            headers,
            max_in_flight,
        }
    }

    fn requests(&self) -> Vec<String> {
        self.requests.lock().unwrap().clone()
    }
}

async fn serve(
    mut stream: TcpStream,
    requests: &Mutex<Vec<String>>,
    headers: &Mutex<Vec<String>>,
    script: &[Reply],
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
    let head = String::from_utf8_lossy(&buf[..head_end]).to_string();
    let content_length = head
        .lines()
        .find_map(|l| {
            l.to_ascii_lowercase()
                .strip_prefix("content-length:")
                .map(|v| v.trim().parse::<usize>().unwrap())
        })
        .unwrap_or(0);
    while buf.len() < head_end + content_length {
        match stream.read(&mut chunk).await {
            Ok(0) | Err(_) => return,
            Ok(n) => buf.extend_from_slice(&chunk[..n]),
        }
    }
    let body = String::from_utf8_lossy(&buf[head_end..head_end + content_length]).to_string();
    let index = {
        let mut r = requests.lock().unwrap();
        r.push(body.clone());
        headers.lock().unwrap().push(head);
        r.len() - 1
    };
    let mut reply = script[index.min(script.len() - 1)].clone();
    if let Reply::By(choose) = reply {
        reply = choose(&body);
    }
    match reply {
        Reply::Raw(bytes) => {
            let _ = stream.write_all(&bytes).await;
        }
        Reply::Slow(delay, bytes) => {
            tokio::time::sleep(delay).await;
            let _ = stream.write_all(&bytes).await;
        }
        Reply::CutMidBody => {
            let _ = stream
                .write_all(b"HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: 1000\r\n\r\n{\"choices\":[")
                .await;
            let _ = stream.flush().await;
        }
        Reply::Huge {
            bytes,
            content_length,
        } => {
            let head = if content_length {
                format!(
                    "HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: {bytes}\r\nConnection: close\r\n\r\n"
                )
            } else {
                "HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nConnection: close\r\n\r\n"
                    .to_owned()
            };
            if stream.write_all(head.as_bytes()).await.is_err() {
                return;
            }
            let block = vec![b' '; 64 * 1024];
            let mut sent = 0;
            while sent < bytes {
                if stream.write_all(&block).await.is_err() {
                    return;
                }
                sent += block.len();
            }
        }
        Reply::By(_) => {}
    }
    let _ = stream.shutdown().await;
}

fn http(status: &str, extra_headers: &str, body: &str) -> Vec<u8> {
    format!(
        "HTTP/1.1 {status}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n{extra_headers}\r\n{body}",
        body.len()
    )
    .into_bytes()
}

fn completion(content: &str, usage: bool) -> Vec<u8> {
    let mut v = serde_json::json!({
        "id": "c1", "object": "chat.completion", "model": "test-model-0001",
        "choices": [{"index": 0, "message": {"role": "assistant", "content": content}, "finish_reason": "stop"}],
    });
    if usage {
        v["usage"] =
            serde_json::json!({"prompt_tokens": 11, "completion_tokens": 7, "total_tokens": 18});
    }
    http("200 OK", "", &v.to_string())
}

fn ok() -> Reply {
    Reply::Raw(completion(r#"{"skill":"walk_to"}"#, true))
}

fn status(line: &str) -> Reply {
    Reply::Raw(http(
        line,
        "",
        r#"{"error":{"message":"try later","type":"server_error"}}"#,
    ))
}

fn schema_request() -> ChatRequest {
    ChatRequest::new(vec![
        Message::system("You plan."),
        Message::user("Next primitive?"),
    ])
    .with_schema(
        "primitive",
        serde_json::json!({
            "type": "object",
            "properties": {"skill": {"enum": ["walk_to", "push_to", "climb_onto"]}},
            "required": ["skill"]
        }),
    )
    .with_seed(1)
    .with_temperature(0.0)
}

fn config(url: &str) -> OpenAiConfig {
    OpenAiConfig::new(url, "test-model")
        .with_api_key(ApiKey::new(FAKE_KEY))
        .with_structured(StructuredPolicy::Fixed(StructuredMode::JsonSchema))
        .with_retry(RetryPolicy {
            max_retries: 3,
            backoff_base: Duration::from_millis(10),
            backoff_max: Duration::from_millis(40),
            retry_after_cap: Duration::from_secs(3),
            request_timeout: Duration::from_millis(300),
            connect_timeout: Duration::from_millis(300),
        })
}

/// Runs one call with a hard bound on its duration.
async fn call(
    config: OpenAiConfig,
    request: &ChatRequest,
) -> (Result<arbornav_llm::ChatResponse, LlmError>, Duration) {
    let model = OpenAiModel::new(config).unwrap();
    let start = Instant::now();
    let result = tokio::time::timeout(Duration::from_secs(10), model.complete(request))
        .await
        .expect("call not bounded");
    (result, start.elapsed())
}

fn assert_no_key(text: &str) {
    assert!(!text.contains(FAKE_KEY), "API key leaked: {text}");
}

#[tokio::test]
async fn retry_after_in_seconds_is_honoured() {
    let s = Server::start(vec![
        Reply::Raw(http("429 Too Many Requests", "Retry-After: 1\r\n", "{}")),
        ok(),
    ])
    .await;
    let (r, took) = call(config(&s.url), &schema_request()).await;
    let r = r.unwrap();
    assert_eq!(r.attempts, 2);
    assert_eq!(s.requests().len(), 2);
    assert!(took >= Duration::from_millis(950), "{took:?}");
    assert!(took < Duration::from_secs(3), "{took:?}");
}

#[tokio::test]
async fn retry_after_as_http_date_is_honoured() {
    let when = httpdate::fmt_http_date(std::time::SystemTime::now() + Duration::from_secs(2));
    let s = Server::start(vec![
        Reply::Raw(http(
            "429 Too Many Requests",
            &format!("Retry-After: {when}\r\n"),
            "{}",
        )),
        ok(),
    ])
    .await;
    let (r, took) = call(config(&s.url), &schema_request()).await;
    assert_eq!(r.unwrap().attempts, 2);
    // The date has one-second resolution: the wait is between 1 and 2 s.
    assert!(took >= Duration::from_millis(900), "{took:?}");
    assert!(took < Duration::from_secs(4), "{took:?}");
}

#[tokio::test]
async fn retry_after_is_capped() {
    let s = Server::start(vec![
        Reply::Raw(http(
            "503 Service Unavailable",
            "Retry-After: 3600\r\n",
            "{}",
        )),
        ok(),
    ])
    .await;
    let mut c = config(&s.url);
    c.retry.retry_after_cap = Duration::from_millis(100);
    let (r, took) = call(c, &schema_request()).await;
    assert_eq!(r.unwrap().attempts, 2);
    assert!(took < Duration::from_secs(2), "{took:?}");
}

#[tokio::test]
async fn rate_limited_without_retry_after_backs_off_with_jitter() {
    let s = Server::start(vec![
        status("429 Too Many Requests"),
        status("429 Too Many Requests"),
        ok(),
    ])
    .await;
    let (r, took) = call(config(&s.url), &schema_request()).await;
    assert_eq!(r.unwrap().attempts, 3);
    assert!(took < Duration::from_secs(1), "{took:?}");
}

#[tokio::test]
async fn insufficient_quota_is_not_retried() {
    let body = r#"{"error":{"message":"You exceeded your current quota","type":"insufficient_quota","code":"insufficient_quota"}}"#;
    let s = Server::start(vec![
        Reply::Raw(http("429 Too Many Requests", "Retry-After: 1\r\n", body)),
        ok(),
    ])
    .await;
    let (r, took) = call(config(&s.url), &schema_request()).await;
    let e = r.unwrap_err();
    assert!(matches!(e, LlmError::InsufficientQuota { .. }), "{e}");
    assert_eq!(s.requests().len(), 1);
    assert!(took < Duration::from_millis(500), "{took:?}");
}

#[tokio::test]
async fn server_errors_500_recover_then_exhaust_the_retries() {
    let s = Server::start(vec![status("500 Internal Server Error"), ok()]).await;
    let (r, _) = call(config(&s.url), &schema_request()).await;
    assert_eq!(r.unwrap().attempts, 2);

    let s = Server::start(vec![status("500 Internal Server Error")]).await;
    let (r, took) = call(config(&s.url), &schema_request()).await;
    let e = r.unwrap_err();
    assert!(
        matches!(
            e,
            LlmError::Http {
                status: 500,
                attempts: 4,
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(s.requests().len(), 4, "1 attempt + max_retries 3");
    assert!(took < Duration::from_secs(1), "{took:?}");
}

#[tokio::test]
async fn server_errors_503_are_retried() {
    let s = Server::start(vec![
        status("503 Service Unavailable"),
        status("503 Service Unavailable"),
        ok(),
    ])
    .await;
    let (r, _) = call(config(&s.url), &schema_request()).await;
    assert_eq!(r.unwrap().attempts, 3);
    assert_eq!(s.requests().len(), 3);
}

#[tokio::test]
async fn other_client_errors_are_not_retried() {
    for line in ["400 Bad Request", "401 Unauthorized", "404 Not Found"] {
        let s = Server::start(vec![status(line), ok()]).await;
        let (r, _) = call(config(&s.url), &schema_request()).await;
        let e = r.unwrap_err();
        assert!(
            matches!(e, LlmError::Http { attempts: 1, .. }),
            "{line}: {e}"
        );
        assert_eq!(s.requests().len(), 1, "{line}");
    }
    for line in ["408 Request Timeout", "409 Conflict"] {
        let s = Server::start(vec![status(line), ok()]).await;
        let (r, _) = call(config(&s.url), &schema_request()).await;
        assert_eq!(r.unwrap().attempts, 2, "{line}");
    }
}

#[tokio::test]
async fn a_response_slower_than_the_timeout() {
    let slow = Reply::Slow(
        Duration::from_secs(5),
        completion(r#"{"skill":"walk_to"}"#, true),
    );
    let s = Server::start(vec![slow.clone(), ok()]).await;
    let (r, took) = call(config(&s.url), &schema_request()).await;
    assert_eq!(r.unwrap().attempts, 2);
    assert!(took < Duration::from_secs(2), "{took:?}");

    let s = Server::start(vec![slow]).await;
    let (r, took) = call(config(&s.url), &schema_request()).await;
    let e = r.unwrap_err();
    assert!(matches!(e, LlmError::Timeout { attempts: 4, .. }), "{e}");
    // 4 × 300 ms + backoff ≤ 3 × 40 ms.
    assert!(took < Duration::from_secs(3), "{took:?}");
}

#[tokio::test]
async fn a_connection_closed_mid_body() {
    let s = Server::start(vec![Reply::CutMidBody, ok()]).await;
    let (r, _) = call(config(&s.url), &schema_request()).await;
    assert_eq!(r.unwrap().attempts, 2);

    let s = Server::start(vec![Reply::CutMidBody]).await;
    let (r, _) = call(config(&s.url), &schema_request()).await;
    let e = r.unwrap_err();
    assert!(matches!(e, LlmError::Transport { attempts: 4, .. }), "{e}");
}

#[tokio::test]
async fn connection_refused_is_a_transport_error_after_retries() {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}/v1", listener.local_addr().unwrap());
    drop(listener);
    let (r, took) = call(config(&url), &schema_request()).await;
    let e = r.unwrap_err();
    assert!(matches!(e, LlmError::Transport { attempts: 4, .. }), "{e}");
    assert!(took < Duration::from_secs(2), "{took:?}");
    assert_no_key(&e.to_string());
}

#[tokio::test]
async fn a_body_that_is_not_json_or_hostile() {
    let deep = format!("{{\"choices\":{}", "[".repeat(50_000));
    let bodies: Vec<Vec<u8>> = vec![
        http("200 OK", "", "<html>gateway says hi</html>"),
        http("200 OK", "", &deep),
        http("200 OK", "", r#"{"choices":[{"message":{"content":42}}]}"#),
        http("200 OK", "", r#"{"choices":"many"}"#),
        http("200 OK", "", r#"{"choices":[]}"#),
        {
            let mut b =
                b"HTTP/1.1 200 OK\r\nContent-Length: 6\r\nConnection: close\r\n\r\n".to_vec();
            b.extend_from_slice(&[b'{', 0xff, 0xfe, 0xfd, b'"', b'}']);
            b
        },
    ];
    for body in bodies {
        let s = Server::start(vec![Reply::Raw(body)]).await;
        let (r, _) = call(config(&s.url), &schema_request()).await;
        let e = r.unwrap_err();
        assert!(matches!(e, LlmError::MalformedResponse { .. }), "{e}");
        assert_eq!(s.requests().len(), 1, "a malformed 200 is not retried");
    }
}

#[tokio::test]
async fn a_completion_that_is_not_json_gets_one_repair_turn() {
    let s = Server::start(vec![
        Reply::Raw(completion("I would walk to the box.", true)),
        ok(),
    ])
    .await;
    let (r, _) = call(config(&s.url), &schema_request()).await;
    let r = r.unwrap();
    assert_eq!(r.attempts, 2);
    assert_eq!(r.json, Some(serde_json::json!({"skill": "walk_to"})));
    assert_eq!(r.usage.prompt_tokens, 22, "usage sums both turns");
    let reqs = s.requests();
    assert!(
        reqs[1].contains("I would walk to the box.") && reqs[1].contains("no JSON value"),
        "{}",
        reqs[1]
    );

    let s = Server::start(vec![Reply::Raw(completion("still prose", true))]).await;
    let (r, _) = call(config(&s.url), &schema_request()).await;
    match r.unwrap_err() {
        LlmError::InvalidAnswer { raw, attempts, .. } => {
            assert_eq!(raw, "still prose");
            assert_eq!(attempts, 2);
        }
        e => panic!("wrong error {e}"),
    }
    assert_eq!(s.requests().len(), 2);
}

#[tokio::test]
async fn a_completion_that_breaks_the_schema_once_then_twice() {
    let s = Server::start(vec![
        Reply::Raw(completion(r#"{"skill":"jump"}"#, true)),
        ok(),
    ])
    .await;
    let (r, _) = call(config(&s.url), &schema_request()).await;
    assert_eq!(r.unwrap().attempts, 2);
    let reqs = s.requests();
    assert!(
        reqs[1].contains("is not one of"),
        "the repair turn carries the validation error: {}",
        reqs[1]
    );

    let s = Server::start(vec![Reply::Raw(completion(r#"{"skill":"jump"}"#, true))]).await;
    let (r, _) = call(config(&s.url), &schema_request()).await;
    let e = r.unwrap_err();
    assert!(e.is_invalid_answer(), "{e}");
    assert!(
        matches!(&e, LlmError::InvalidAnswer { reason, attempts: 2, .. } if reason.contains("$.skill")),
        "{e}"
    );
}

#[tokio::test]
async fn missing_usage_is_counted_locally() {
    let s = Server::start(vec![Reply::Raw(completion(
        r#"{"skill":"walk_to"}"#,
        false,
    ))])
    .await;
    let request = schema_request();
    let (r, _) = call(config(&s.url), &request).await;
    let r = r.unwrap();
    assert_eq!(r.usage.source, UsageSource::Counted);
    assert_eq!(
        r.usage.prompt_tokens,
        count_chat_tokens("test-model", &request.messages)
    );
    assert_eq!(
        r.usage.completion_tokens,
        count_tokens("test-model", r#"{"skill":"walk_to"}"#)
    );
    assert_eq!(r.model, "test-model-0001");
}

#[tokio::test]
async fn a_20_mb_body_is_cut_at_the_limit() {
    for content_length in [true, false] {
        let s = Server::start(vec![Reply::Huge {
            bytes: 20 * 1024 * 1024,
            content_length,
        }])
        .await;
        let (r, took) = call(
            config(&s.url).with_max_body_bytes(1024 * 1024),
            &schema_request(),
        )
        .await;
        let e = r.unwrap_err();
        assert!(
            matches!(
                e,
                LlmError::BodyTooLarge {
                    limit_bytes: 1_048_576
                }
            ),
            "{e}"
        );
        assert_eq!(s.requests().len(), 1);
        assert!(took < Duration::from_secs(2), "{took:?}");
    }
    // The default limit (8 MiB), read chunk by chunk from a body without Content-Length.
    let s = Server::start(vec![Reply::Huge {
        bytes: 20 * 1024 * 1024,
        content_length: false,
    }])
    .await;
    let mut c = config(&s.url);
    c.retry.request_timeout = Duration::from_secs(8);
    let (r, _) = call(c, &schema_request()).await;
    let e = r.unwrap_err();
    assert!(
        matches!(e, LlmError::BodyTooLarge { limit_bytes } if limit_bytes == 8 * 1024 * 1024),
        "{e}"
    );
    assert_eq!(s.requests().len(), 1);
}

fn refuse_json_schema(body: &str) -> Reply {
    if body.contains("\"json_schema\"") {
        Reply::Raw(http(
            "422 Unprocessable Entity",
            "",
            r#"{"detail":[{"loc":["body","response_format","type"],"msg":"Input should be 'text' or 'json_object'"}]}"#,
        ))
    } else {
        ok()
    }
}

fn refuse_any_response_format(body: &str) -> Reply {
    if body.contains("response_format") {
        Reply::Raw(http(
            "400 Bad Request",
            "",
            r#"{"error":{"message":"response_format is not supported"}}"#,
        ))
    } else {
        ok()
    }
}

#[tokio::test]
async fn structured_output_falls_back_and_remembers_the_endpoint() {
    let s = Server::start(vec![Reply::By(refuse_json_schema)]).await;
    let c = config(&s.url).with_structured(StructuredPolicy::Auto);
    let model = OpenAiModel::new(c.clone()).unwrap();
    assert_eq!(model.current_mode(), StructuredMode::JsonSchema);
    let r = model.complete(&schema_request()).await.unwrap();
    assert_eq!(r.attempts, 2);
    assert_eq!(model.current_mode(), StructuredMode::JsonObject);
    // Another client of the same endpoint starts where the first one learned.
    let other = OpenAiModel::new(c).unwrap();
    assert_eq!(other.complete(&schema_request()).await.unwrap().attempts, 1);
    let reqs = s.requests();
    assert_eq!(reqs.len(), 3);
    assert!(reqs[0].contains("\"json_schema\""));
    assert!(reqs[1].contains("\"json_object\"") && reqs[2].contains("\"json_object\""));

    let s = Server::start(vec![Reply::By(refuse_any_response_format)]).await;
    let model = OpenAiModel::new(config(&s.url).with_structured(StructuredPolicy::Auto)).unwrap();
    let r = model.complete(&schema_request()).await.unwrap();
    assert_eq!(r.attempts, 3);
    assert_eq!(model.current_mode(), StructuredMode::Text);
    assert!(
        s.requests()[2].contains("JSON Schema"),
        "the schema moved into the prompt"
    );

    // A fixed mode is not changed behind the user's back.
    let s = Server::start(vec![Reply::By(refuse_json_schema)]).await;
    let (r, _) = call(config(&s.url), &schema_request()).await;
    assert!(matches!(
        r.unwrap_err(),
        LlmError::Http {
            status: 422,
            attempts: 1,
            ..
        }
    ));
}

#[tokio::test]
async fn concurrency_limit_is_shared_by_clients_of_one_endpoint() {
    let slow_ok = Reply::Slow(
        Duration::from_millis(100),
        completion(r#"{"skill":"walk_to"}"#, true),
    );
    let s = Server::start(vec![slow_ok]).await;
    let c = config(&s.url).with_limits(EndpointLimits {
        max_concurrency: 2,
        ..EndpointLimits::default()
    });
    let (a, b) = (
        OpenAiModel::new(c.clone()).unwrap(),
        OpenAiModel::new(c).unwrap(),
    );
    let request = schema_request();
    let calls: Vec<_> = (0..6)
        .map(|i| {
            let m = if i % 2 == 0 { a.clone() } else { b.clone() };
            let r = request.clone();
            tokio::spawn(async move { m.complete(&r).await })
        })
        .collect();
    for c in calls {
        assert_eq!(c.await.unwrap().unwrap().attempts, 1);
    }
    assert_eq!(s.requests().len(), 6);
    assert!(
        s.max_in_flight.load(Ordering::SeqCst) <= 2,
        "{}",
        s.max_in_flight.load(Ordering::SeqCst)
    );
}

fn echo_headers(_body: &str) -> Reply {
    // A hostile server echoing the request's Authorization header back in its error.
    Reply::Raw(http(
        "401 Unauthorized",
        "",
        &format!(r#"{{"error":{{"message":"bad key Bearer {FAKE_KEY}"}}}}"#),
    ))
}

#[tokio::test]
async fn the_api_key_is_sent_but_never_echoed_in_errors_or_debug() {
    let s = Server::start(vec![Reply::By(echo_headers)]).await;
    let model = OpenAiModel::new(config(&s.url)).unwrap();
    let e = model.complete(&schema_request()).await.unwrap_err();
    assert!(s.headers.lock().unwrap()[0].contains(&format!("Bearer {FAKE_KEY}")));
    assert_no_key(&e.to_string());
    assert_no_key(&format!("{e:?}"));
    assert_no_key(&format!("{model:?}"));
    assert_no_key(&format!("{:?}", model.info()));
}

fn completion_billed(content: &str, prompt_tokens: u32, completion_tokens: u32) -> Vec<u8> {
    let v = serde_json::json!({
        "id": "c1", "object": "chat.completion", "model": "test-model-0001",
        "choices": [{"index": 0, "message": {"role": "assistant", "content": content}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": prompt_tokens, "completion_tokens": completion_tokens,
                  "total_tokens": prompt_tokens + completion_tokens},
    });
    http("200 OK", "", &v.to_string())
}

#[tokio::test]
async fn a_rejected_answer_carries_what_the_server_billed() {
    // Both turns break the schema and are billed 1000 + 100 tokens each.
    let s = Server::start(vec![Reply::Raw(completion_billed(
        r#"{"skill":"jump"}"#,
        1000,
        100,
    ))])
    .await;
    let (r, _) = call(config(&s.url), &schema_request()).await;
    let e = r.unwrap_err();
    assert!(e.is_invalid_answer(), "{e}");
    let usage = *e.billed_usage().expect("a rejected answer is billed");
    assert_eq!((usage.prompt_tokens, usage.completion_tokens), (2000, 200));
    assert_eq!(usage.source, UsageSource::Reported);

    // The repair turn fails after the first, billed, answer: still an invalid answer, still billed.
    let s = Server::start(vec![
        Reply::Raw(completion_billed(r#"{"skill":"jump"}"#, 1000, 100)),
        status("400 Bad Request"),
    ])
    .await;
    let (r, _) = call(config(&s.url), &schema_request()).await;
    let e = r.unwrap_err();
    assert!(
        matches!(&e, LlmError::InvalidAnswer { reason, raw, attempts: 2, .. }
            if reason.contains("repair turn failed") && raw.contains("jump")),
        "{e}"
    );
    assert_eq!(e.billed_usage().map(|u| u.prompt_tokens), Some(1000));

    // A 2xx that is not a chat completion but reports usage is billed too.
    let s = Server::start(vec![Reply::Raw(http(
        "200 OK",
        "",
        r#"{"choices":[],"usage":{"prompt_tokens":30,"completion_tokens":4}}"#,
    ))])
    .await;
    let (r, _) = call(config(&s.url), &schema_request()).await;
    let e = r.unwrap_err();
    assert!(matches!(e, LlmError::MalformedResponse { .. }), "{e}");
    assert_eq!(e.billed_usage().map(|u| u.completion_tokens), Some(4));
}

/// A key that no pattern recognises: only the configured key itself can be redacted.
const PLAIN_KEY: &str = "local-key-7f3a9c2e51";

fn plain_config(url: &str) -> OpenAiConfig {
    let mut c = config(url);
    c.api_key = Some(ApiKey::new(PLAIN_KEY));
    c
}

#[tokio::test]
async fn an_echoed_key_is_redacted_from_answers_invalid_answers_and_errors() {
    // In a valid answer (text, parsed JSON, model id), also behind a JSON escape.
    let content = format!(r#"{{"skill":"walk_to","note":"you sent {PLAIN_KEY}"}}"#);
    let body = http(
        "200 OK",
        "",
        &serde_json::json!({
            "model": PLAIN_KEY,
            "choices": [{"index": 0, "message": {"role": "assistant", "content": content}}],
            "usage": {"prompt_tokens": 5, "completion_tokens": 5},
        })
        .to_string(),
    );
    let escaped = format!(
        r#"{{"skill":"walk_to","note":"\u006c{}"}}"#,
        &PLAIN_KEY[1..]
    );
    for reply in [body, completion_billed(&escaped, 5, 5)] {
        let s = Server::start(vec![Reply::Raw(reply)]).await;
        let (r, _) = call(plain_config(&s.url), &schema_request()).await;
        let r = r.unwrap();
        let all = format!("{} {:?} {} {r:?}", r.text, r.json, r.model);
        assert!(!all.contains(PLAIN_KEY), "key leaked: {all}");
        assert!(r.text.contains("[redacted]"), "{}", r.text);
        assert_eq!(
            r.json,
            arbornav_llm::extract_json(&r.text),
            "text and JSON agree"
        );
    }
    // In an invalid answer: its raw text and its reason (which quotes the value).
    let s = Server::start(vec![Reply::Raw(completion_billed(
        &format!(r#"{{"skill":"{PLAIN_KEY}"}}"#),
        5,
        5,
    ))])
    .await;
    let (r, _) = call(plain_config(&s.url), &schema_request()).await;
    let e = r.unwrap_err();
    assert!(e.is_invalid_answer(), "{e}");
    let all = format!("{e} {e:?}");
    assert!(!all.contains(PLAIN_KEY), "key leaked: {all}");
    // The repair turn sent back carries no key either.
    assert!(!s.requests()[1].contains(PLAIN_KEY), "{}", s.requests()[1]);
    // In error bodies, retried and not.
    for line in ["500 Internal Server Error", "401 Unauthorized"] {
        let s = Server::start(vec![Reply::Raw(http(
            line,
            "",
            &format!(r#"{{"error":{{"message":"bad key {PLAIN_KEY}"}}}}"#),
        ))])
        .await;
        let (r, _) = call(plain_config(&s.url), &schema_request()).await;
        let e = r.unwrap_err();
        let all = format!("{e} {e:?}");
        assert!(!all.contains(PLAIN_KEY), "key leaked: {all}");
    }
    // In a malformed 2xx body.
    let s = Server::start(vec![Reply::Raw(http(
        "200 OK",
        "",
        &format!(r#"{{"echo":"{PLAIN_KEY}","choices":[]}}"#),
    ))])
    .await;
    let (r, _) = call(plain_config(&s.url), &schema_request()).await;
    let e = r.unwrap_err();
    assert!(!format!("{e} {e:?}").contains(PLAIN_KEY), "{e}");
}

#[tokio::test]
async fn a_deeply_nested_answer_is_reported_as_such() {
    let deep = "[".repeat(100_000);
    let s = Server::start(vec![Reply::Raw(completion(&deep, true))]).await;
    let (r, _) = call(config(&s.url), &schema_request()).await;
    match r.unwrap_err() {
        LlmError::InvalidAnswer { reason, .. } => {
            assert!(reason.contains("nested too deeply"), "{reason}");
            assert!(reason.len() < 200, "{reason}");
        }
        e => panic!("wrong error {e}"),
    }
}

#[tokio::test]
async fn a_huge_number_is_reported_compactly() {
    let request = ChatRequest::new(vec![Message::user("x?")])
        .with_schema(
            "x",
            serde_json::json!({"type": "object", "properties": {"x": {"type": "number", "maximum": 10}}}),
        )
        .with_seed(1);
    let s = Server::start(vec![Reply::Raw(completion(r#"{"x": 1e308}"#, true))]).await;
    let (r, _) = call(config(&s.url), &request).await;
    match r.unwrap_err() {
        LlmError::InvalidAnswer { reason, .. } => {
            assert!(reason.contains("1e308"), "{reason}");
            assert!(reason.len() < 100, "{reason}");
        }
        e => panic!("wrong error {e}"),
    }
}
