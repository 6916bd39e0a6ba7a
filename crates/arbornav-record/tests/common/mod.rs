//! A synthetic but realistic episode trace, built by hand from the core types (no simulator, no planner),
//! and the per-topic message counts the recording of it must have, derived from the trace alone.

#![allow(dead_code, clippy::unwrap_used)]

use arbornav_core::{
    FailureReason, Movability, ObjectKind, Observation, PerceivedObject, Primitive, Rect,
    RobotSpec, RobotState, Side, SkillOutcome, Target, TaskSpec, Vec2, Vec3,
};
use arbornav_llm::{BackendInfo, ChatRequest, ChatResponse, Message, Usage, UsageSource};
use arbornav_record::RecordingMeta;
use arbornav_trace::{
    AdvisorDecision, ArboristEdit, Branch, Cognition, EpisodeEvent, EpisodeSummary, LlmCallRecord,
    LogLevel, Method, NodeSnapshot, NodeStatus, RoleStats, TimedEvent, TreeSnapshot,
};
use arbornav_trace::{BodySnapshot, NodeId, WorldSnapshot};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

pub const SCENARIO_TOML: &str = "name = \"S1\"\ninstruction = \"Stand on the platform\"\n\n[[object]]\nid = \"platform\"\nkind = \"platform\"\n";

pub fn backend() -> BackendInfo {
    BackendInfo {
        backend: "offline".into(),
        model: "arbornav-offline-1".into(),
        endpoint: None,
    }
}

pub fn meta() -> RecordingMeta {
    RecordingMeta::new("S1", Method::Tree, 3, &backend())
        .with_scenario_file("S1.toml", SCENARIO_TOML)
        .with_version("arbornav", "0.1.0")
}

/// A fresh path in the test's scratch folder (the file does not exist).
pub fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("arbornav-record-tests");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}-{}.mcap", std::process::id()));
    let _ = std::fs::remove_file(&path);
    path
}

pub fn task() -> TaskSpec {
    TaskSpec {
        name: "S1".into(),
        instruction: "Stand on the platform".into(),
        goal_object: "platform".into(),
        bounds: Rect {
            min: Vec2::new(-1.0, -2.0),
            max: Vec2::new(6.0, 2.0),
        },
        area: vec![
            Vec2::new(-1.0, -2.0),
            Vec2::new(6.0, -2.0),
            Vec2::new(6.0, 2.0),
            Vec2::new(-1.0, 2.0),
        ],
        robot: RobotSpec::default(),
        max_primitives: 10,
    }
}

fn body(id: &str, kind: ObjectKind, colour: &str, size: Vec3, center: Vec3) -> BodySnapshot {
    BodySnapshot {
        id: id.into(),
        kind,
        colour: colour.into(),
        size_m: size,
        center_m: center,
        yaw_rad: 0.0,
    }
}

pub fn world(time_s: f64, robot: Vec3, red_box_x: f64) -> WorldSnapshot {
    WorldSnapshot {
        time_s,
        robot_center_m: robot,
        robot_yaw_rad: 0.0,
        bodies: vec![
            body(
                "blue_box",
                ObjectKind::Box,
                "blue",
                Vec3::new(0.5, 0.5, 0.21),
                Vec3::new(1.5, 1.2, 0.105),
            ),
            body(
                "platform",
                ObjectKind::Platform,
                "grey",
                Vec3::new(1.0, 1.0, 0.4),
                Vec3::new(4.5, 0.0, 0.2),
            ),
            body(
                "red_box",
                ObjectKind::Box,
                "red",
                Vec3::new(0.5, 0.5, 0.18),
                Vec3::new(red_box_x, 0.0, 0.09),
            ),
            body(
                "wall",
                ObjectKind::Wall,
                "grey",
                Vec3::new(0.2, 1.8000000000000003, 1.0),
                Vec3::new(3.0, -1.2, 0.5),
            ),
        ],
    }
}

fn perceived(
    id: &str,
    kind: ObjectKind,
    colour: &str,
    size: Vec3,
    pos: Vec3,
    movable: Movability,
    step: u32,
) -> PerceivedObject {
    PerceivedObject {
        id: id.into(),
        kind,
        colour: colour.into(),
        size_m: size,
        position_m: pos,
        size_sigma_m: 0.02,
        position_sigma_m: 0.0,
        movable,
        visible: step.is_multiple_of(2) || id != "blue_box",
        last_seen_step: step,
    }
}

pub fn observation(
    step: u32,
    time_s: f64,
    robot: Vec3,
    movable_red: Movability,
    new: &[&str],
) -> Observation {
    Observation {
        step,
        time_s,
        robot: RobotState {
            position_m: robot,
            yaw_rad: 0.0,
            standing_on: None,
        },
        objects: vec![
            perceived(
                "blue_box",
                ObjectKind::Box,
                "blue",
                Vec3::new(0.52, 0.49, 0.2),
                Vec3::new(1.5, 1.2, 0.0),
                Movability::Unknown,
                step,
            ),
            perceived(
                "platform",
                ObjectKind::Platform,
                "grey",
                Vec3::new(1.0, 1.0, 0.41),
                Vec3::new(4.5, 0.0, 0.0),
                Movability::Immovable,
                step,
            ),
            perceived(
                "red_box",
                ObjectKind::Box,
                "red",
                Vec3::new(0.5, 0.5, 0.18),
                Vec3::new(2.0, 0.0, 0.0),
                movable_red,
                step,
            ),
        ],
        new_objects: new.iter().map(|s| (*s).into()).collect(),
        revised_objects: vec![],
        seen_on_the_way: Vec::new(),
    }
}

pub fn llm(role: &str, answer: &str, ok: bool, ms: u64) -> LlmCallRecord {
    let request = ChatRequest::new(vec![
        Message::system(format!("You are the {role} of a quadruped robot planner.")),
        Message::user(format!(
            "Scene: red_box, blue_box, platform. Answer as {role} JSON."
        )),
    ])
    .with_schema(
        role,
        serde_json::json!({"type": "object", "properties": {"plans": {"type": "array"}}}),
    )
    .with_temperature(0.0)
    .with_seed(3)
    .with_max_tokens(512)
    .with_label(role);
    let response = ok.then(|| ChatResponse {
        text: answer.to_string(),
        json: serde_json::from_str(answer).ok(),
        usage: Usage {
            prompt_tokens: 800,
            cached_prompt_tokens: 0,
            completion_tokens: 60,
            source: UsageSource::Reported,
        },
        model: "arbornav-offline-1".into(),
        latency: Duration::from_millis(ms),
        attempts: 1,
    });
    LlmCallRecord {
        role: arbornav_trace::LlmRole::from_name(role).expect("a role name"),
        request,
        response,
        error: (!ok).then(|| "HTTP 503 Service Unavailable after 3 attempts".to_string()),
        cost_usd: if ok { 0.0031 } else { 0.0 },
    }
}

fn node(
    id: u32,
    parent: Option<u32>,
    p: Option<Primitive>,
    status: NodeStatus,
    q: f64,
) -> NodeSnapshot {
    NodeSnapshot {
        id: NodeId(id),
        parent: parent.map(NodeId),
        primitive: p,
        status,
        // Values the default serde_json float parser reads 1 ulp off (seen in real planner traces).
        r: if id == 1 { -0.45 } else { 0.5 },
        q: if id == 2 {
            0.9390000000000001
        } else if id == 1 {
            0.39510000000000006
        } else {
            q
        },
        executable: true,
        terminal: id == 4,
    }
}

pub fn tree(reason: &str, current: u32, executed: u32) -> TreeSnapshot {
    let st = |id: u32| {
        if id <= executed {
            NodeStatus::Executed
        } else {
            NodeStatus::Pending
        }
    };
    TreeSnapshot {
        nodes: vec![
            node(0, None, None, NodeStatus::Executed, 2.0),
            node(
                1,
                Some(0),
                Some(Primitive::push_to(
                    "red_box",
                    Target::beside("platform", Side::West),
                )),
                st(1),
                1.5,
            ),
            node(
                2,
                Some(1),
                Some(Primitive::walk_to(Target::beside("red_box", Side::West))),
                st(2),
                1.0,
            ),
            node(
                3,
                Some(2),
                Some(Primitive::climb_onto("red_box")),
                st(3),
                0.75,
            ),
            node(
                4,
                Some(3),
                Some(Primitive::climb_onto("platform")),
                st(4),
                0.5,
            ),
        ],
        current: NodeId(current),
        selected: ((current + 1)..=4).map(NodeId).collect(),
        reason: reason.into(),
    }
}

/// 43 events of a tree-method episode on S1: a proposal, an evaluation, a failed LLM call, a failed
/// push, advisor and arborist, a replan, and success on the platform. Times and latencies are not round
/// decimals (2.6 s steps sum to 7.800000000000001), so exact round trips of floats are tested.
pub fn trace() -> Vec<TimedEvent> {
    let mut ev = Vec::new();
    let mut push = |t: f64, e: EpisodeEvent| {
        ev.push(TimedEvent {
            time_s: t,
            event: e,
        })
    };
    let ground = |x: f64| Vec3::new(x, 0.0, 0.0);
    let centre = |x: f64, level: f64| Vec3::new(x, 0.0, level + 0.2);
    push(
        0.0,
        EpisodeEvent::Started {
            task: task(),
            method: Method::Tree,
            seed: 3,
            backend: backend(),
        },
    );
    push(
        0.0,
        EpisodeEvent::Log {
            level: LogLevel::Info,
            message: "planning with the tree method".into(),
        },
    );
    push(
        0.0,
        EpisodeEvent::Observed {
            observation: observation(
                0,
                0.0,
                ground(0.0),
                Movability::Unknown,
                &["blue_box", "platform", "red_box"],
            ),
            world: Some(world(0.0, centre(0.0, 0.0), 2.0)),
        },
    );
    push(
        0.0,
        EpisodeEvent::LlmCall(llm(
            "proposer",
            r#"{"plans":[["push_to red_box"]]}"#,
            true,
            1187,
        )),
    );
    push(0.0, EpisodeEvent::Tree(tree("proposed", 0, 0)));
    push(
        0.0,
        EpisodeEvent::LlmCall(llm("evaluator", r#"{"scores":[0.5]}"#, true, 500)),
    );
    push(0.0, EpisodeEvent::Tree(tree("evaluated", 0, 0)));
    let steps: [(u32, Primitive, Option<FailureReason>, f64); 6] = [
        (
            1,
            Primitive::walk_to(Target::beside("red_box", Side::West)),
            None,
            1.0,
        ),
        (
            2,
            Primitive::push_to("blue_box", Target::beside("platform", Side::West)),
            Some(FailureReason::Immovable),
            1.0,
        ),
        (
            3,
            Primitive::push_to("red_box", Target::beside("platform", Side::West)),
            None,
            3.0,
        ),
        (
            4,
            Primitive::walk_to(Target::beside("red_box", Side::West)),
            None,
            3.0,
        ),
        (5, Primitive::climb_onto("red_box"), None, 3.5),
        (6, Primitive::climb_onto("platform"), None, 4.5),
    ];
    let mut t = 0.0;
    for (step, primitive, failure, robot_x) in steps {
        t += 2.6;
        let red_x = if step >= 3 { 3.75 } else { 2.0 };
        let level = match step {
            5 => 0.18,
            6 => 0.4,
            _ => 0.0,
        };
        let outcome = match failure {
            None => SkillOutcome::succeeded(format!("{primitive} done"), 2.5),
            Some(f) => SkillOutcome::failed(f, "blue_box did not move", 2.5),
        };
        // One executed primitive without ground truth, as an environment without snapshots gives.
        let world_now = (step != 4).then(|| world(t, centre(robot_x, level), red_x));
        push(
            t,
            EpisodeEvent::Executed {
                step,
                node: Some(NodeId(step.min(4))),
                primitive,
                outcome: outcome.clone(),
                world: world_now,
            },
        );
        push(
            t,
            EpisodeEvent::Tree(tree(
                &format!("executed n{}", step.min(4)),
                step.min(4),
                step.min(4),
            )),
        );
        let red = if step >= 3 {
            Movability::Movable
        } else {
            Movability::Unknown
        };
        let world_obs = (step != 5).then(|| world(t, centre(robot_x, level), red_x));
        push(
            t,
            EpisodeEvent::Observed {
                observation: observation(step, t, Vec3::new(robot_x, 0.0, level), red, &[]),
                world: world_obs,
            },
        );
        let cognition = if failure.is_some() {
            Cognition::Failure
        } else {
            Cognition::None
        };
        push(
            t,
            EpisodeEvent::LlmCall(llm(
                "advisor",
                r#"{"replan":false}"#,
                step != 4,
                117 + u64::from(step),
            )),
        );
        push(
            t,
            EpisodeEvent::Advice(AdvisorDecision {
                step,
                cognition,
                replan: failure.is_some(),
                suggestion: if failure.is_some() {
                    "push the red box instead".into()
                } else {
                    String::new()
                },
            }),
        );
        if failure.is_some() {
            push(
                t,
                EpisodeEvent::LlmCall(llm("arborist", r#"{"prune":[1]}"#, true, 750)),
            );
            push(
                t,
                EpisodeEvent::Arborist(ArboristEdit {
                    prune: vec![NodeId(1)],
                    add: vec![Branch {
                        parent: NodeId(0),
                        primitives: vec![Primitive::push_to(
                            "red_box",
                            Target::beside("platform", Side::West),
                        )],
                    }],
                    rejected: vec!["node n9 does not exist".into()],
                }),
            );
            push(t, EpisodeEvent::Tree(tree("arborist", 1, 1)));
            push(
                t,
                EpisodeEvent::Replanned {
                    step,
                    reason: "blue_box is immovable".into(),
                },
            );
            push(
                t,
                EpisodeEvent::Log {
                    level: LogLevel::Warning,
                    message: "blue_box is immovable".into(),
                },
            );
        }
    }
    let mut roles = BTreeMap::new();
    roles.insert(
        "advisor".to_string(),
        RoleStats {
            calls: 6,
            prompt_tokens: 4000,
            completion_tokens: 300,
            cost_usd: 0.0155,
            invalid_answers: 0,
        },
    );
    roles.insert(
        "proposer".to_string(),
        RoleStats {
            calls: 1,
            prompt_tokens: 800,
            completion_tokens: 60,
            cost_usd: 0.0031,
            invalid_answers: 1,
        },
    );
    push(
        t,
        EpisodeEvent::Finished(EpisodeSummary {
            scenario: "S1".into(),
            method: Method::Tree,
            seed: 3,
            success: true,
            plan_length: 6,
            replans: 1,
            roles,
            cost_usd: 0.0248,
            sim_time_s: t,
            wall_time_s: 4.25,
            end_reason: "goal reached".into(),
        }),
    );
    ev
}

pub fn expected_counts(trace: &[TimedEvent]) -> BTreeMap<String, u64> {
    arbornav_record::expected_message_counts(trace)
}

/// Frames of a physics executor's motion at `hz` over `[start_s, end_s]`: the robot walks from `from_x`
/// to `to_x`, the red box from `red_from` to `red_to`.
pub fn motion_frames(
    start_s: f64,
    end_s: f64,
    hz: f64,
    (from_x, to_x): (f64, f64),
    (red_from, red_to): (f64, f64),
) -> Vec<WorldSnapshot> {
    let n = ((end_s - start_s) * hz).round() as usize;
    (0..=n)
        .map(|k| {
            let a = k as f64 / n.max(1) as f64;
            let t = if k == n {
                end_s
            } else {
                start_s + k as f64 / hz
            };
            let x = from_x + (to_x - from_x) * a;
            world(
                t,
                Vec3::new(x, 0.0, 0.2),
                red_from + (red_to - red_from) * a,
            )
        })
        .collect()
}

/// [`trace`] with the motion of a physics executor at 50 Hz for steps 1 (a walk) and 3 (a push): a
/// `Motion` event just before each one's `Executed` event, stamped with the primitive's start.
pub fn trace_with_motion() -> Vec<TimedEvent> {
    let mut out = Vec::new();
    for e in trace() {
        if let EpisodeEvent::Executed { step, outcome, .. } = &e.event {
            let start = e.time_s - outcome.duration_s;
            let frames = match step {
                1 => Some(motion_frames(start, e.time_s, 50.0, (0.0, 1.0), (2.0, 2.0))),
                3 => Some(motion_frames(
                    start,
                    e.time_s,
                    50.0,
                    (1.0, 3.0),
                    (2.0, 3.75),
                )),
                _ => None,
            };
            if let Some(frames) = frames {
                out.push(TimedEvent {
                    time_s: start,
                    event: EpisodeEvent::Motion {
                        step: *step,
                        frames,
                    },
                });
            }
        }
        out.push(e);
    }
    out
}

/// The primitive spans `(start_s, end_s)` of the motion events of a trace.
pub fn motion_spans(trace: &[TimedEvent]) -> Vec<(u32, f64, f64)> {
    trace
        .iter()
        .filter_map(|e| match &e.event {
            EpisodeEvent::Motion { step, frames } => Some((
                *step,
                e.time_s,
                frames.last().map_or(e.time_s, |f| f.time_s),
            )),
            _ => None,
        })
        .collect()
}
