//! `arbornav run --live`: a WebSocket client speaking the Foxglove protocol (`foxglove.sdk.v1`) connects, subscribes to every
//! advertised channel, and receives `foxglove.SceneUpdate`s on `/scene` while the episode runs, a primitive-tree
//! message on `/tree`, and the episode's summary; then the server closes the connection cleanly.

use futures::{SinkExt, StreamExt};
use std::collections::BTreeMap;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("no free port")
        .port()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn live_view_serves_scene_and_tree_while_the_episode_runs() {
    watch(
        &[
            "run",
            "--scenario",
            "S4",
            "--method",
            "tree",
            "--pace-ms",
            "300",
        ],
        None,
    )
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bench_live_replays_each_finished_episode() {
    let out = tempfile::tempdir().unwrap();
    let out_arg = out.path().join("r").display().to_string();
    let args = [
        "bench",
        "--runs",
        "1",
        "--scenarios",
        "S2",
        "--methods",
        "tree",
        "--quiet",
        "--pace-ms",
        "100",
        "--out",
    ];
    watch(&args, Some(&out_arg)).await;
    assert!(
        out.path().join("r/mcap/S2-tree-00.mcap").is_file(),
        "--live implies --record"
    );
}

/// Runs arbornav with `args` (then `last`, then `--live 127.0.0.1:PORT`) and watches the live view.
#[allow(clippy::unwrap_used)]
async fn watch(args: &[&str], last: Option<&str>) {
    let port = free_port();
    let mut child = Command::new(env!("CARGO_BIN_EXE_arbornav"))
        .args(args)
        .args(last)
        .arg("--live")
        .arg(format!("127.0.0.1:{port}"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let url = format!("ws://127.0.0.1:{port}");
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut ws = loop {
        let mut request = url.as_str().into_client_request().unwrap();
        request
            .headers_mut()
            .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
        match tokio_tungstenite::connect_async(request).await {
            Ok((ws, _)) => break ws,
            Err(e) => {
                assert!(Instant::now() < deadline, "cannot connect to {url}: {e}");
                assert!(
                    child.try_wait().unwrap().is_none(),
                    "arbornav exited before serving"
                );
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        }
    };
    // channel id -> (topic, schema name); subscription id -> channel id
    let mut channels: BTreeMap<u64, (String, String)> = BTreeMap::new();
    let mut subscriptions: BTreeMap<u32, u64> = BTreeMap::new();
    // What arrived, in order: (topic, payload).
    let mut arrived: Vec<(String, Vec<u8>)> = Vec::new();
    // Until the summary arrives, or the server closes the connection after it.
    while !arrived.iter().any(|(t, _)| t == "/summary") {
        let left = deadline.saturating_duration_since(Instant::now());
        let Some(msg) = tokio::time::timeout(left, ws.next())
            .await
            .expect("timed out waiting for live messages")
        else {
            break;
        };
        match msg.unwrap() {
            Message::Text(text) => {
                let v: serde_json::Value = serde_json::from_str(&text).unwrap();
                if v["op"] == "advertise" {
                    let mut subs = Vec::new();
                    for c in v["channels"].as_array().unwrap() {
                        let id = c["id"].as_u64().unwrap();
                        channels.insert(
                            id,
                            (
                                c["topic"].as_str().unwrap().to_string(),
                                c["schemaName"].as_str().unwrap_or("").to_string(),
                            ),
                        );
                        let sub = subscriptions.len() as u32 + 1;
                        subscriptions.insert(sub, id);
                        subs.push(serde_json::json!({"id": sub, "channelId": id}));
                    }
                    let req = serde_json::json!({"op": "subscribe", "subscriptions": subs});
                    ws.send(Message::Text(req.to_string().into()))
                        .await
                        .unwrap();
                }
            }
            Message::Binary(bytes) => {
                // opcode 1 = message data: u32 subscription id, u64 log time, payload.
                if bytes.first() != Some(&1) || bytes.len() < 13 {
                    continue;
                }
                let sub = u32::from_le_bytes(bytes[1..5].try_into().unwrap());
                let Some((topic, schema)) = subscriptions.get(&sub).and_then(|c| channels.get(c))
                else {
                    continue;
                };
                if topic == "/scene" {
                    assert_eq!(schema, "foxglove.SceneUpdate");
                }
                arrived.push((topic.clone(), bytes[13..].to_vec()));
            }
            Message::Close(_) => break,
            _ => {}
        }
    }
    let topics: Vec<&str> = arrived.iter().map(|(t, _)| t.as_str()).collect();
    // The episode waits at its start for a subscriber, so the client sees the scene change while the episode
    // runs: several scene updates before the summary, not one replayed after it.
    let summary_at = topics.iter().position(|t| *t == "/summary");
    let scenes_before = topics[..summary_at.unwrap_or(topics.len())]
        .iter()
        .filter(|t| **t == "/scene")
        .count();
    assert!(
        scenes_before >= 2,
        "scene updates before the summary: {topics:?}"
    );
    // The tree channel appears after the start; a client subscribing to it then is sent its last message.
    let tree = arrived
        .iter()
        .find(|(t, _)| t == "/tree")
        .unwrap_or_else(|| panic!("no tree arrived: {topics:?}"));
    let payload: serde_json::Value = serde_json::from_slice(&tree.1).unwrap();
    assert!(payload["nodes"].is_array(), "{payload}");
    assert!(summary_at.is_some(), "no summary arrived: {topics:?}");
    let status = child.wait().unwrap();
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        use std::io::Read as _;
        e.read_to_string(&mut err).unwrap();
    }
    assert!(
        status.code() == Some(0) || status.code() == Some(2),
        "{status}: {err}"
    );
    assert!(
        err.contains("live view: ws://127.0.0.1:") || args[0] == "bench",
        "{err}"
    );
}
