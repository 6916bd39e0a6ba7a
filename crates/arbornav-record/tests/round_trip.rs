//! Record a synthetic episode, read it back, and check what a replay and Foxglove rely on.

#![allow(clippy::unwrap_used)] // test helpers outside #[test] functions

mod common;

use arbornav_record::{McapRecorder, RecordError, read_episode, read_episode_bytes};
use arbornav_trace::{EpisodeEvent, EventSink, LogLevel, TimedEvent};
use common::*;
use foxglove::messages::SceneUpdate;
use prost::Message as _;

fn record(name: &str) -> (std::path::PathBuf, Vec<TimedEvent>) {
    let path = scratch(name);
    let trace = trace();
    let mut rec = McapRecorder::create(&path, &meta()).unwrap();
    for e in &trace {
        rec.on_event(e);
    }
    let stats = rec.finish().unwrap();
    assert_eq!(stats.events, trace.len() as u64);
    assert_eq!(stats.messages, expected_counts(&trace));
    (path, trace)
}

#[test]
fn round_trip_gives_back_every_event_llm_call_and_primitive() {
    let (path, trace) = record("round-trip");
    let ep = read_episode(&path).unwrap();
    assert!(!ep.truncated, "{:?}", ep.notes);
    assert!(ep.notes.is_empty(), "{:?}", ep.notes);
    assert_eq!(ep.meta, meta());
    assert_eq!(ep.events, trace);

    let calls: Vec<_> = trace
        .iter()
        .filter_map(|e| match &e.event {
            EpisodeEvent::LlmCall(c) => Some(c.clone()),
            _ => None,
        })
        .collect();
    assert_eq!(ep.llm_calls, calls);
    assert!(calls.len() >= 8);
    let answered = calls.iter().filter(|c| c.response.is_some()).count();
    assert!(answered < calls.len(), "the trace has a failed call");
    let pairs = ep.replay_pairs();
    assert_eq!(pairs.len(), answered);
    assert_eq!(
        pairs[0].0.messages[0].content,
        "You are the proposer of a quadruped robot planner."
    );

    let executed: Vec<_> = trace
        .iter()
        .filter_map(|e| match &e.event {
            EpisodeEvent::Executed {
                step,
                primitive,
                outcome,
                ..
            } => Some((*step, primitive.clone(), outcome.clone())),
            _ => None,
        })
        .collect();
    let read: Vec<_> = ep
        .primitives
        .iter()
        .map(|p| (p.step, p.primitive.clone(), p.outcome.clone()))
        .collect();
    assert_eq!(read, executed);
    assert_eq!(
        ep.summary.as_ref().map(|s| &s.end_reason),
        Some(&arbornav_trace::EndReason::GoalReached)
    );
    assert_eq!(ep.task().map(|t| t.name.as_str()), Some("S1"));
    assert_eq!(ep.message_counts, expected_counts(&trace));

    let timeline = ep.timeline();
    assert_eq!(timeline.len(), trace.len());
    assert!(
        timeline
            .iter()
            .any(|l| l.contains("step 2 push_to blue_box") && l.contains("FAILED (immovable)")),
        "{timeline:#?}"
    );
    assert!(timeline.last().unwrap().contains("finished: SUCCESS"));
}

#[test]
fn scene_messages_draw_bodies_robot_area_and_beliefs() {
    let (path, _) = record("scene");
    let bytes = std::fs::read(&path).unwrap();
    let mut scenes = Vec::new();
    let mut beliefs = Vec::new();
    let mut last_ns = std::collections::BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let last = last_ns.entry(m.channel.topic.clone()).or_insert(0u64);
        assert!(m.log_time >= *last, "time goes back on {}", m.channel.topic);
        *last = m.log_time;
        match m.channel.topic.as_str() {
            "/scene" => scenes.push(SceneUpdate::decode(&*m.data).unwrap()),
            "/beliefs" => beliefs.push(SceneUpdate::decode(&*m.data).unwrap()),
            _ => {}
        }
    }
    // The first scene (at the start) has only the static part.
    let ids = |u: &SceneUpdate| u.entities.iter().map(|e| e.id.clone()).collect::<Vec<_>>();
    assert_eq!(ids(&scenes[0]), ["ground", "area"]);
    let full = &scenes[1];
    for id in [
        "ground",
        "area",
        "body/platform",
        "body/red_box",
        "body/wall",
        "robot",
        "robot/sensing",
    ] {
        assert!(
            ids(full).contains(&id.to_string()),
            "{id} missing from {:?}",
            ids(full)
        );
    }
    assert!(
        scenes.iter().all(|s| s.deletions.len() == 1),
        "every scene replaces the previous one"
    );
    let red = full
        .entities
        .iter()
        .find(|e| e.id == "body/red_box")
        .unwrap();
    let c = red.cubes[0].color.unwrap();
    assert!(c.r > 0.8 && c.g < 0.2, "red box is red: {c:?}");
    let robot = full.entities.iter().find(|e| e.id == "robot").unwrap();
    let size = robot.cubes[0].size.unwrap();
    assert_eq!((size.x, size.y, size.z), (0.70, 0.31, 0.40));
    let wedge = &full
        .entities
        .iter()
        .find(|e| e.id == "robot/sensing")
        .unwrap()
        .lines[0];
    let far = wedge
        .points
        .iter()
        .map(|p| p.x.hypot(p.y))
        .fold(0.0, f64::max);
    assert!((far - 6.0).abs() < 1e-9, "sensing range 6 m, got {far}");
    let b = &beliefs[0];
    assert_eq!(
        ids(b),
        ["belief/blue_box", "belief/platform", "belief/red_box"]
    );
    let red_belief = b
        .entities
        .iter()
        .find(|e| e.id == "belief/red_box")
        .unwrap();
    assert!(
        red_belief.texts[0].text.contains("unknown"),
        "{}",
        red_belief.texts[0].text
    );
    assert!(
        red_belief.cubes[0].color.unwrap().a < 0.5,
        "beliefs are translucent"
    );
    let later = beliefs
        .iter()
        .rev()
        .find(|u| !u.entities.is_empty())
        .unwrap();
    let red_later = later
        .entities
        .iter()
        .find(|e| e.id == "belief/red_box")
        .unwrap();
    assert!(
        red_later
            .metadata
            .iter()
            .any(|kv| kv.key == "movable" && kv.value == "movable")
    );
}

#[test]
fn creating_over_an_existing_file_fails_and_leaves_it_alone() {
    let path = scratch("exists");
    std::fs::write(&path, b"precious").unwrap();
    let err = McapRecorder::create(&path, &meta()).unwrap_err();
    assert!(matches!(err, RecordError::FileExists { .. }), "{err:?}");
    assert!(
        err.to_string().contains(&path.display().to_string()),
        "{err}"
    );
    assert_eq!(std::fs::read(&path).unwrap(), b"precious");
}

#[test]
fn a_file_cut_mid_way_gives_its_complete_chunks() {
    let (path, trace) = record("truncated-source");
    let bytes = std::fs::read(&path).unwrap();
    let full = read_episode_bytes(&bytes, &path).unwrap();
    let mut seen_partial = false;
    // Cuts inside the data section, which ends where the footer says the summary starts (a cut after
    // it, in the index, loses no message: tests/integrity.rs).
    let footer = bytes.len() - 8 - 29;
    let data_len = u64::from_le_bytes(bytes[footer + 9..footer + 17].try_into().unwrap()) as f64;
    for fraction in [0.35, 0.5, 0.8, 0.97] {
        let cut = &bytes[..(data_len * fraction) as usize];
        let cut_path = scratch(&format!("truncated-{}", (fraction * 100.0) as u32));
        std::fs::write(&cut_path, cut).unwrap();
        let ep = read_episode(&cut_path).unwrap();
        assert!(ep.truncated, "cut at {fraction}");
        assert!(
            ep.notes.iter().any(|n| n.contains("reading stopped")),
            "{:?}",
            ep.notes
        );
        assert_eq!(ep.meta, meta(), "metadata and scenario come first");
        // Whatever was read is a prefix of the full episode.
        assert!(ep.events.len() <= trace.len());
        assert_eq!(ep.events[..], full.events[..ep.events.len()]);
        assert_eq!(ep.llm_calls[..], full.llm_calls[..ep.llm_calls.len()]);
        if !ep.events.is_empty() && ep.events.len() < trace.len() {
            seen_partial = true;
        }
        assert!(ep.timeline().iter().any(|l| l.contains("truncated")));
    }
    assert!(seen_partial, "some cut keeps part of the episode");
}

#[test]
fn a_killed_writer_leaves_a_readable_file() {
    // A recorder that is never finished nor dropped (the process died): what was flushed is readable.
    let path = scratch("killed");
    let trace = trace();
    let mut rec = McapRecorder::create(&path, &meta()).unwrap();
    let executed_at = trace
        .iter()
        .position(|e| matches!(e.event, EpisodeEvent::Executed { .. }))
        .unwrap();
    for e in &trace[..=executed_at] {
        rec.on_event(e);
    }
    let ep = read_episode(&path).unwrap();
    std::mem::forget(rec);
    assert!(ep.truncated);
    assert_eq!(ep.events, trace[..=executed_at]);
    assert_eq!(ep.primitives.len(), 1);
}

#[test]
fn garbage_is_an_error_not_a_panic() {
    let path = scratch("garbage");
    std::fs::write(&path, b"").unwrap();
    assert!(matches!(
        read_episode(&path),
        Err(RecordError::NotMcap { .. })
    ));
    assert!(matches!(
        read_episode(scratch("missing")),
        Err(RecordError::Io { .. })
    ));
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for len in [1usize, 7, 8, 64, 4096] {
        let random: Vec<u8> = (0..len).map(|_| next() as u8).collect();
        assert!(
            read_episode_bytes(&random, "random").is_err(),
            "random bytes of length {len}"
        );
    }
    // Valid magic, then garbage: not an episode.
    let mut fake = b"\x89MCAP0\r\n".to_vec();
    fake.extend((0..512).map(|_| next() as u8));
    assert!(read_episode_bytes(&fake, "fake").is_err());
    // A real MCAP that is not an arbornav episode.
    let other = scratch("not-an-episode");
    {
        let ctx = foxglove::Context::new();
        let w = ctx.mcap_writer().create_new_buffered_file(&other).unwrap();
        w.close().unwrap();
    }
    assert!(matches!(
        read_episode(&other),
        Err(RecordError::NotAnEpisode { .. })
    ));
    // Corrupted bytes of a real recording: an error or a partial read, never a panic.
    let (good, _) = record("corrupt-source");
    let bytes = std::fs::read(&good).unwrap();
    for _ in 0..200 {
        let mut b = bytes.clone();
        for _ in 0..1 + next() % 8 {
            let i = (next() as usize) % b.len();
            b[i] = next() as u8;
        }
        if let Ok(ep) = read_episode_bytes(&b, "corrupt") {
            assert!(ep.events.len() <= 100);
        }
    }
}

#[test]
fn finish_is_idempotent_and_events_after_it_are_ignored() {
    let path = scratch("idempotent");
    let mut rec = McapRecorder::create(&path, &meta()).unwrap();
    let event = TimedEvent {
        time_s: 1.0,
        event: EpisodeEvent::Log {
            level: LogLevel::Error,
            message: "x".into(),
        },
    };
    rec.on_event(&event);
    let first = rec.finish().unwrap();
    rec.on_event(&event);
    assert_eq!(rec.finish().unwrap(), first);
    assert!(rec.is_finished());
    let ep = read_episode(&path).unwrap();
    assert_eq!(ep.events, vec![event]);
}

#[test]
fn dropping_the_recorder_closes_the_file() {
    let path = scratch("dropped");
    {
        let mut rec = McapRecorder::create(&path, &meta()).unwrap();
        for e in trace().iter().take(10) {
            rec.on_event(e);
        }
    }
    let ep = read_episode(&path).unwrap();
    assert!(!ep.truncated);
    assert_eq!(ep.events.len(), 10);
}

#[test]
fn times_that_go_back_or_are_not_finite_keep_log_times_monotonic() {
    let path = scratch("clock");
    let mut rec = McapRecorder::create(&path, &meta()).unwrap();
    for t in [2.0, 1.0, f64::NAN, -3.0, f64::INFINITY, 2.5] {
        rec.on_event(&TimedEvent {
            time_s: t,
            event: EpisodeEvent::Replanned {
                step: 1,
                reason: "r".into(),
            },
        });
    }
    rec.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let times: Vec<u64> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/replans")
        .map(|m| m.log_time)
        .collect();
    assert_eq!(
        times,
        [
            2_000_000_000,
            2_000_000_000,
            2_000_000_000,
            2_000_000_000,
            2_000_000_000,
            2_500_000_000
        ]
    );
}

#[test]
fn recorders_in_parallel_do_not_mix() {
    let handles: Vec<_> = (0..3)
        .map(|i| {
            std::thread::spawn(move || {
                let path = scratch(&format!("parallel-{i}"));
                let mut rec = McapRecorder::create(&path, &meta()).unwrap();
                for k in 0..=i {
                    rec.on_event(&TimedEvent {
                        time_s: f64::from(k),
                        event: EpisodeEvent::Replanned {
                            step: k,
                            reason: format!("recorder {i}"),
                        },
                    });
                }
                rec.finish().unwrap();
                path
            })
        })
        .collect();
    for (i, h) in handles.into_iter().enumerate() {
        let ep = read_episode(h.join().unwrap()).unwrap();
        assert_eq!(ep.events.len(), i + 1);
        assert!(ep.events.iter().all(|e| matches!(&e.event, EpisodeEvent::Replanned { reason, .. } if *reason == format!("recorder {i}"))));
    }
}

#[test]
fn recorder_is_a_send_event_sink() {
    fn sink<T: EventSink + Send + 'static>() {}
    sink::<McapRecorder>();
}

/// Log times (ns) of `topic`'s messages, in file order.
fn log_times(bytes: &[u8], topic: &str) -> Vec<u64> {
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic)
        .map(|m| m.log_time)
        .collect()
}

#[test]
fn motion_frames_play_back_at_their_own_times_at_50_hz() {
    let path = scratch("motion");
    let trace = trace_with_motion();
    let mut rec = McapRecorder::create(&path, &meta().with_executor("physics")).unwrap();
    for e in &trace {
        rec.on_event(e);
    }
    let stats = rec.finish().unwrap();
    let counts = expected_counts(&trace);
    assert_eq!(stats.messages, counts);
    // 126 frames for each of the two primitives with motion (2.5 s at 50 Hz, both ends included).
    assert_eq!(counts["/motion"], 252);
    assert_eq!(
        counts["/scene"],
        expected_counts(&common::trace())["/scene"] + 252
    );

    // Read back: the same events, motion included, and the executor.
    let ep = read_episode(&path).unwrap();
    assert!(ep.notes.is_empty(), "{:?}", ep.notes);
    assert_eq!(ep.events, trace);
    assert_eq!(ep.meta.executor, "physics");
    assert_eq!(ep.message_counts, counts);
    let timeline = ep.timeline();
    assert!(
        timeline
            .iter()
            .any(|l| l.contains("motion of step 3: 126 frame(s) over 2.50 s (50 Hz)")),
        "{timeline:#?}"
    );

    // During each primitive, /scene, /tf and /robot/pose come at >= 30 Hz (here 50 Hz), strictly
    // increasing, from the primitive's start to its end.
    let bytes = std::fs::read(&path).unwrap();
    let spans = motion_spans(&trace);
    assert_eq!(spans.len(), 2);
    let motion_times = log_times(&bytes, "/motion");
    for topic in ["/motion", "/scene", "/tf", "/robot/pose"] {
        let times = log_times(&bytes, topic);
        assert!(times.windows(2).all(|w| w[0] <= w[1]), "{topic} goes back");
        for &(step, start, end) in &spans {
            let (a, b) = ((start * 1e9).round() as u64, (end * 1e9).round() as u64);
            let in_span = |t: &&u64| (a..=b).contains(*t);
            let motion: Vec<u64> = motion_times.iter().filter(in_span).copied().collect();
            assert!(
                motion.windows(2).all(|w| w[0] < w[1]),
                "step {step}: frame times not strictly increasing"
            );
            // The scene of the executed primitive shares the last frame's time; otherwise every
            // message in the span is a frame's.
            let mut during: Vec<u64> = times.iter().filter(in_span).copied().collect();
            during.dedup();
            assert_eq!(during, motion, "{topic} step {step}");
            let first = *during.first().unwrap();
            let last = *during.last().unwrap();
            assert_eq!((first, last), (a, b), "{topic} step {step}");
            let max_gap_s = during
                .windows(2)
                .map(|w| (w[1] - w[0]) as f64 / 1e9)
                .fold(0.0, f64::max);
            let hz = (during.len() - 1) as f64 / (end - start);
            assert!(
                max_gap_s <= 1.0 / 30.0 && hz >= 30.0,
                "{topic} step {step}: {hz:.1} Hz, largest gap {max_gap_s:.4} s"
            );
            assert!((hz - 50.0).abs() < 0.5, "{topic} step {step}: {hz:.1} Hz");
        }
    }

    // The scene moves with the frames: the robot drawn in the middle of the push is halfway.
    let (_, start, end) = spans[1];
    let mid = ((start + end) / 2.0 * 1e9).round() as u64;
    let scene = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/scene" && m.log_time >= mid)
        .map(|m| SceneUpdate::decode(&*m.data).unwrap())
        .next()
        .unwrap();
    let x_of = |id: &str| {
        scene
            .entities
            .iter()
            .find(|e| e.id == id)
            .and_then(|e| e.cubes.first())
            .and_then(|c| c.pose.as_ref())
            .and_then(|p| p.position.as_ref())
            .map(|p| p.x)
            .unwrap()
    };
    assert!((x_of("robot") - 2.0).abs() < 0.05, "{}", x_of("robot"));
    assert!((x_of("body/red_box") - 2.875).abs() < 0.05);
}

#[test]
fn motion_frames_out_of_order_or_before_the_event_are_not_recorded() {
    let path = scratch("motion-odd");
    let mut frames = motion_frames(2.0, 2.1, 50.0, (0.0, 0.1), (2.0, 2.0));
    let good: Vec<_> = frames.clone();
    let mut early = good[0].clone();
    early.time_s = 1.5;
    let mut nan = good[0].clone();
    nan.time_s = f64::NAN;
    frames.insert(0, early);
    frames.insert(2, nan);
    frames.insert(3, good[0].clone()); // same time again
    frames.push(good[2].clone()); // back in time
    let trace = vec![
        TimedEvent {
            time_s: 2.0,
            event: EpisodeEvent::Log {
                level: LogLevel::Info,
                message: "before".into(),
            },
        },
        TimedEvent {
            time_s: 2.0,
            event: EpisodeEvent::Motion { step: 1, frames },
        },
        // An empty motion records nothing but its timeline line.
        TimedEvent {
            time_s: 2.1,
            event: EpisodeEvent::Motion {
                step: 2,
                frames: Vec::new(),
            },
        },
    ];
    let mut rec = McapRecorder::create(&path, &meta()).unwrap();
    for e in &trace {
        rec.on_event(e);
    }
    let stats = rec.finish().unwrap();
    assert_eq!(stats.messages, expected_counts(&trace));
    assert_eq!(stats.messages["/motion"], good.len() as u64);
    assert_eq!(stats.messages["/log"], 3);
    let ep = read_episode(&path).unwrap();
    assert!(ep.notes.is_empty(), "{:?}", ep.notes);
    assert_eq!(ep.events.len(), 2);
    assert_eq!(
        ep.events[1],
        TimedEvent {
            time_s: 2.0,
            event: EpisodeEvent::Motion {
                step: 1,
                frames: good
            },
        }
    );
    assert_eq!(ep.meta.executor, "perfect");
}
