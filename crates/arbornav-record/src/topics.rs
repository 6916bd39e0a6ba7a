//! Topic names and the JSON Schemas of the arbornav-specific channels.
//!
//! Topic names are a public contract (Foxglove layouts, `scripts/check_mcap.py`, docs/recording.md): add
//! topics, never rename them. Schemas are inlined (no `$ref`) so that every JSON Schema consumer, Foxglove's
//! included, sees the field types.

use serde_json::{Value, json};

/// Ground truth 3D scene (`foxglove.SceneUpdate`).
pub const TOPIC_SCENE: &str = "/scene";
/// World → robot transform (`foxglove.FrameTransforms`).
pub const TOPIC_TF: &str = "/tf";
/// Robot pose in the world frame (`foxglove.PoseInFrame`).
pub const TOPIC_ROBOT_POSE: &str = "/robot/pose";
/// What the robot believes: perceived objects with estimated sizes (`foxglove.SceneUpdate`).
pub const TOPIC_BELIEFS: &str = "/beliefs";
/// The observation as JSON (`arbornav.Observed`).
pub const TOPIC_BELIEFS_JSON: &str = "/beliefs/json";
/// The episode's start: task, method, seed, backend (`arbornav.Started`).
pub const TOPIC_TASK: &str = "/task";
/// The primitive tree after every change (`arbornav.TreeSnapshot`).
pub const TOPIC_TREE: &str = "/tree";
/// Every language-model call (`arbornav.LlmCall`).
pub const TOPIC_LLM: &str = "/llm";
/// Every executed primitive and its outcome (`arbornav.Executed`).
pub const TOPIC_PRIMITIVES: &str = "/primitives";
/// The motion of a physics executor, one ground-truth frame per message at the frame's own time
/// (`arbornav.MotionFrame`).
pub const TOPIC_MOTION: &str = "/motion";
/// The advisor's decisions (`arbornav.AdvisorDecision`).
pub const TOPIC_ADVISOR: &str = "/advisor";
/// The arborist's tree edits (`arbornav.ArboristEdit`).
pub const TOPIC_ARBORIST: &str = "/arborist";
/// Replanning decisions (`arbornav.Replanned`).
pub const TOPIC_REPLANS: &str = "/replans";
/// Planner log lines and a readable timeline (`foxglove.Log`).
pub const TOPIC_LOG: &str = "/log";
/// The planner's own log events as JSON (`arbornav.Log`), exact for replays.
pub const TOPIC_LOG_JSON: &str = "/log/json";
/// The episode's result (`arbornav.EpisodeSummary`).
pub const TOPIC_SUMMARY: &str = "/summary";

/// `foxglove.Log::name` of log lines that came from the planner's `Log` events.
pub const LOG_NAME_PLANNER: &str = "arbornav.planner";
/// `foxglove.Log::name` of the timeline lines the recorder writes for other events.
pub const LOG_NAME_TIMELINE: &str = "arbornav.timeline";

/// One channel of a recording, for documentation and tools.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TopicInfo {
    pub topic: &'static str,
    /// MCAP message encoding: `protobuf` or `json`.
    pub encoding: &'static str,
    pub schema_name: &'static str,
    /// Which events produce a message on it.
    pub written_on: &'static str,
}

/// Every topic a recording can contain, in the order of docs/recording.md.
pub const TOPICS: &[TopicInfo] = &[
    TopicInfo {
        topic: TOPIC_SCENE,
        encoding: "protobuf",
        schema_name: "foxglove.SceneUpdate",
        written_on: "started; observed; executed with a world snapshot; every recorded motion frame",
    },
    TopicInfo {
        topic: TOPIC_TF,
        encoding: "protobuf",
        schema_name: "foxglove.FrameTransforms",
        written_on: "observed; executed with a world snapshot; every recorded motion frame",
    },
    TopicInfo {
        topic: TOPIC_ROBOT_POSE,
        encoding: "protobuf",
        schema_name: "foxglove.PoseInFrame",
        written_on: "observed; executed with a world snapshot; every recorded motion frame",
    },
    TopicInfo {
        topic: TOPIC_BELIEFS,
        encoding: "protobuf",
        schema_name: "foxglove.SceneUpdate",
        written_on: "observed",
    },
    TopicInfo {
        topic: TOPIC_BELIEFS_JSON,
        encoding: "json",
        schema_name: "arbornav.Observed",
        written_on: "observed",
    },
    TopicInfo {
        topic: TOPIC_TASK,
        encoding: "json",
        schema_name: "arbornav.Started",
        written_on: "started",
    },
    TopicInfo {
        topic: TOPIC_TREE,
        encoding: "json",
        schema_name: "arbornav.TreeSnapshot",
        written_on: "tree",
    },
    TopicInfo {
        topic: TOPIC_LLM,
        encoding: "json",
        schema_name: "arbornav.LlmCall",
        written_on: "llm_call",
    },
    TopicInfo {
        topic: TOPIC_PRIMITIVES,
        encoding: "json",
        schema_name: "arbornav.Executed",
        written_on: "executed",
    },
    TopicInfo {
        topic: TOPIC_MOTION,
        encoding: "json",
        schema_name: "arbornav.MotionFrame",
        written_on: "motion: one message per recorded frame (finite time, not before the event, strictly increasing)",
    },
    TopicInfo {
        topic: TOPIC_ADVISOR,
        encoding: "json",
        schema_name: "arbornav.AdvisorDecision",
        written_on: "advice",
    },
    TopicInfo {
        topic: TOPIC_ARBORIST,
        encoding: "json",
        schema_name: "arbornav.ArboristEdit",
        written_on: "arborist",
    },
    TopicInfo {
        topic: TOPIC_REPLANS,
        encoding: "json",
        schema_name: "arbornav.Replanned",
        written_on: "replanned",
    },
    TopicInfo {
        topic: TOPIC_LOG,
        encoding: "protobuf",
        schema_name: "foxglove.Log",
        written_on: "every event except tree (the planner's log events and a timeline line for the others)",
    },
    TopicInfo {
        topic: TOPIC_LOG_JSON,
        encoding: "json",
        schema_name: "arbornav.Log",
        written_on: "log",
    },
    TopicInfo {
        topic: TOPIC_SUMMARY,
        encoding: "json",
        schema_name: "arbornav.EpisodeSummary",
        written_on: "finished",
    },
];

/// The JSON Schema (draft 2020-12) of a JSON topic, `None` for the protobuf ones.
pub fn json_schema(topic: &str) -> Option<Value> {
    let body = match topic {
        TOPIC_TASK => started(),
        TOPIC_BELIEFS_JSON => observed(),
        TOPIC_TREE => tree(),
        TOPIC_LLM => llm_call(),
        TOPIC_PRIMITIVES => executed(),
        TOPIC_MOTION => motion_frame(),
        TOPIC_ADVISOR => advisor(),
        TOPIC_ARBORIST => arborist(),
        TOPIC_REPLANS => replanned(),
        TOPIC_SUMMARY => summary(),
        TOPIC_LOG_JSON => log(),
        _ => return None,
    };
    let name = TOPICS
        .iter()
        .find(|t| t.topic == topic)
        .map(|t| t.schema_name)
        .unwrap_or_default();
    let (properties, required) = body;
    let mut props = serde_json::Map::new();
    props.insert(
        "time_s".into(),
        num("Simulated time since the episode started, seconds"),
    );
    let mut req = vec![json!("time_s")];
    for (k, v) in properties {
        props.insert(k.to_string(), v);
    }
    req.extend(required.iter().map(|k| json!(k)));
    Some(json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": name,
        "type": "object",
        "properties": props,
        "required": req,
    }))
}

type Body = (Vec<(&'static str, Value)>, Vec<&'static str>);

fn num(description: &str) -> Value {
    json!({"type": "number", "description": description})
}
fn nullable_num(description: &str) -> Value {
    json!({"type": ["number", "null"], "description": description})
}
fn int() -> Value {
    json!({"type": "integer", "minimum": 0})
}
fn string() -> Value {
    json!({"type": "string"})
}
fn nullable(mut schema: Value) -> Value {
    if let Some(Value::String(t)) = schema.get("type").cloned() {
        schema["type"] = json!([t, "null"]);
    }
    schema
}
fn object(properties: Vec<(&str, Value)>) -> Value {
    let required: Vec<&str> = properties.iter().map(|(k, _)| *k).collect();
    let props: serde_json::Map<String, Value> = properties
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
    json!({"type": "object", "properties": props, "required": required})
}
fn array(items: Value) -> Value {
    json!({"type": "array", "items": items})
}
fn vec2() -> Value {
    object(vec![("x", num("metres")), ("y", num("metres"))])
}
fn vec3() -> Value {
    object(vec![
        ("x", num("metres")),
        ("y", num("metres")),
        ("z", num("metres")),
    ])
}
fn side() -> Value {
    json!({"type": "string", "enum": ["north", "south", "east", "west"]})
}
fn kind() -> Value {
    json!({"type": "string", "enum": ["box", "platform", "wall"]})
}
fn target() -> Value {
    json!({
        "type": "object",
        "description": "{type: point, x, y} or {type: beside, object, side}",
        "properties": {
            "type": {"type": "string", "enum": ["point", "beside"]},
            "x": {"type": "number"}, "y": {"type": "number"},
            "object": {"type": "string"}, "side": side(),
        },
        "required": ["type"],
    })
}
fn primitive() -> Value {
    json!({
        "type": "object",
        "description": "walk_to {target} | push_to {object, target} | climb_onto {object}",
        "properties": {
            "skill": {"type": "string", "enum": ["walk_to", "push_to", "climb_onto"]},
            "object": {"type": "string"},
            "target": target(),
        },
        "required": ["skill"],
    })
}
fn outcome() -> Value {
    object(vec![
        (
            "failure",
            json!({"type": ["string", "null"], "description": "null on success, else the failure reason (immovable, unreachable, too_high, ...)"}),
        ),
        ("detail", string()),
        ("duration_s", num("simulated seconds the attempt took")),
    ])
}
fn world() -> Value {
    nullable(object(vec![
        ("time_s", num("seconds")),
        ("robot_center_m", vec3()),
        ("robot_yaw_rad", num("radians")),
        (
            "bodies",
            array(object(vec![
                ("id", string()),
                ("kind", kind()),
                ("colour", string()),
                ("size_m", vec3()),
                ("center_m", vec3()),
                ("yaw_rad", num("radians")),
            ])),
        ),
    ]))
}
fn observation() -> Value {
    let mut o = object(vec![
        ("step", int()),
        ("time_s", num("seconds")),
        (
            "robot",
            object(vec![
                ("position_m", vec3()),
                ("yaw_rad", num("radians")),
                ("standing_on", json!({"type": ["string", "null"]})),
            ]),
        ),
        (
            "objects",
            array(object(vec![
                ("id", string()),
                ("kind", kind()),
                ("colour", string()),
                ("size_m", vec3()),
                ("position_m", vec3()),
                (
                    "size_sigma_m",
                    num("one standard deviation of the size estimate, metres"),
                ),
                (
                    "movable",
                    json!({"type": "string", "enum": ["unknown", "movable", "immovable"]}),
                ),
                ("visible", json!({"type": "boolean"})),
                ("last_seen_step", int()),
            ])),
        ),
        ("new_objects", array(string())),
        ("revised_objects", array(string())),
    ]);
    // Written only when the robot saw on its way (older recordings have none).
    o["properties"]["seen_on_the_way"] = array(object(vec![
        ("position_m", vec3()),
        ("yaw_rad", num("radians")),
    ]));
    o
}

fn started() -> Body {
    let robot = object(vec![
        ("length_m", num("metres")),
        ("width_m", num("metres")),
        ("height_m", num("metres")),
        ("max_climb_m", num("metres")),
        ("sensing_range_m", num("metres")),
        ("fov_deg", num("degrees")),
        ("walk_speed_m_s", num("m/s")),
        ("push_speed_m_s", num("m/s")),
        ("reach_m", num("metres")),
    ]);
    let task = object(vec![
        ("name", string()),
        ("instruction", string()),
        ("goal_object", string()),
        ("bounds", object(vec![("min", vec2()), ("max", vec2())])),
        ("area", array(vec2())),
        ("robot", robot),
        ("max_primitives", int()),
    ]);
    let backend = object(vec![
        ("backend", string()),
        ("model", string()),
        ("endpoint", json!({"type": ["string", "null"]})),
    ]);
    (
        vec![
            ("task", task),
            (
                "method",
                json!({"type": "string", "enum": ["without_replan", "step_based", "failure_based", "cognition_based", "tree"]}),
            ),
            ("seed", int()),
            ("backend", backend),
        ],
        vec!["task", "method", "seed", "backend"],
    )
}

fn observed() -> Body {
    (
        vec![
            ("observation", observation()),
            ("world", {
                let mut w = world();
                w["description"] =
                    json!("ground truth when the observation was made (never seen by the planner)");
                w
            }),
        ],
        vec!["observation", "world"],
    )
}

fn tree() -> Body {
    let node = object(vec![
        ("id", int()),
        ("parent", json!({"type": ["integer", "null"]})),
        ("primitive", nullable(primitive())),
        (
            "status",
            json!({"type": "string", "enum": ["pending", "executed", "failed", "pruned"]}),
        ),
        (
            "r",
            nullable_num("immediate reward r(n) (null if not finite)"),
        ),
        (
            "q",
            nullable_num("cumulative reward Q(n) after the last backup (null if not finite)"),
        ),
        ("executable", json!({"type": "boolean"})),
        ("terminal", json!({"type": "boolean"})),
    ]);
    (
        vec![
            ("nodes", array(node)),
            ("current", int()),
            (
                "selected",
                json!({"type": "array", "items": {"type": "integer"}, "description": "the selected path, from current's child to a leaf"}),
            ),
            ("reason", string()),
        ],
        vec!["nodes", "current", "selected", "reason"],
    )
}

fn llm_call() -> Body {
    let message = object(vec![
        (
            "role",
            json!({"type": "string", "enum": ["system", "user", "assistant"]}),
        ),
        ("content", string()),
    ]);
    let request = json!({
        "type": "object",
        "properties": {
            "messages": array(message),
            "schema": {"type": ["object", "null"], "properties": {"name": string(), "schema": {"type": "object"}}},
            "temperature": {"type": ["number", "null"]},
            "seed": {"type": ["integer", "null"]},
            "max_tokens": {"type": ["integer", "null"]},
            "label": {"type": "string"},
        },
        "required": ["messages", "schema", "temperature", "seed", "max_tokens"],
    });
    let usage = json!({
        "type": "object",
        "properties": {
            "prompt_tokens": int(), "cached_prompt_tokens": int(), "completion_tokens": int(),
            "source": {"type": "string", "enum": ["reported", "counted"]},
        },
        "required": ["prompt_tokens", "completion_tokens"],
    });
    let response = nullable(object(vec![
        (
            "text",
            json!({"type": "string", "description": "the answer as received"}),
        ),
        (
            "json",
            json!({"description": "the parsed answer when the request had a schema"}),
        ),
        ("usage", usage),
        ("model", string()),
        ("latency", num("wall time of the call, milliseconds")),
        ("attempts", int()),
    ]));
    (
        vec![
            (
                "role",
                json!({"type": "string", "description": "proposer, evaluator, advisor or arborist"}),
            ),
            ("request", request),
            ("response", response),
            ("error", json!({"type": ["string", "null"]})),
            ("cost_usd", num("US dollars")),
        ],
        vec!["role", "request", "response", "error", "cost_usd"],
    )
}

fn executed() -> Body {
    (
        vec![
            ("step", int()),
            ("node", json!({"type": ["integer", "null"]})),
            ("primitive", primitive()),
            ("outcome", outcome()),
            ("world", world()),
        ],
        vec!["step", "node", "primitive", "outcome", "world"],
    )
}

fn motion_frame() -> Body {
    let mut frame = world();
    frame["type"] = json!("object");
    frame["description"] = json!("ground truth at this instant (never seen by the planner)");
    (
        vec![
            ("step", {
                let mut s = int();
                s["description"] =
                    json!("the step of the executed primitive this motion belongs to");
                s
            }),
            (
                "start_s",
                num("simulated time the primitive started (the motion event's time), seconds"),
            ),
            ("frame", frame),
        ],
        vec!["step", "start_s", "frame"],
    )
}

fn advisor() -> Body {
    (
        vec![
            ("step", int()),
            (
                "cognition",
                json!({"type": "string", "enum": ["failure", "new_object", "revaluation", "none"]}),
            ),
            ("replan", json!({"type": "boolean"})),
            ("suggestion", string()),
        ],
        vec!["step", "cognition", "replan", "suggestion"],
    )
}

fn arborist() -> Body {
    (
        vec![
            (
                "prune",
                json!({"type": "array", "items": {"type": "integer"}}),
            ),
            (
                "add",
                array(object(vec![
                    ("parent", int()),
                    ("primitives", array(primitive())),
                ])),
            ),
            ("rejected", array(string())),
        ],
        vec!["prune", "add", "rejected"],
    )
}

fn replanned() -> Body {
    (
        vec![("step", int()), ("reason", string())],
        vec!["step", "reason"],
    )
}

fn log() -> Body {
    (
        vec![
            (
                "level",
                json!({"type": "string", "enum": ["debug", "info", "warning", "error"]}),
            ),
            ("message", string()),
        ],
        vec!["level", "message"],
    )
}

fn summary() -> Body {
    let stats = object(vec![
        ("calls", int()),
        ("prompt_tokens", int()),
        ("completion_tokens", int()),
        ("cost_usd", num("US dollars")),
        ("invalid_answers", int()),
    ]);
    (
        vec![
            ("scenario", string()),
            ("method", string()),
            ("seed", int()),
            ("success", json!({"type": "boolean"})),
            ("plan_length", int()),
            ("replans", int()),
            (
                "roles",
                json!({"type": "object", "additionalProperties": stats}),
            ),
            ("cost_usd", num("US dollars")),
            ("sim_time_s", num("seconds")),
            ("wall_time_s", num("seconds")),
            ("end_reason", string()),
        ],
        vec![
            "scenario",
            "method",
            "seed",
            "success",
            "plan_length",
            "replans",
            "roles",
            "cost_usd",
            "sim_time_s",
            "wall_time_s",
            "end_reason",
        ],
    )
}

/// How many messages the recorder writes on each topic for a trace: the rules of `docs/recording.md` as
/// code, so that an independent reader's counts can be checked against the episode's trace.
pub fn expected_message_counts(
    trace: &[arbornav_trace::TimedEvent],
) -> std::collections::BTreeMap<String, u64> {
    use arbornav_trace::EpisodeEvent;
    let mut c: std::collections::BTreeMap<String, u64> = std::collections::BTreeMap::new();
    let mut add = |topic: &str, n: u64| {
        if n > 0 {
            *c.entry(topic.to_string()).or_insert(0) += n;
        }
    };
    // Which motion frames are recorded depends on the log times before them.
    let mut clock = crate::clock::Clock::default();
    for e in trace {
        clock.event(e.time_s);
        match &e.event {
            EpisodeEvent::Started { .. } => {
                add(TOPIC_TASK, 1);
                add(TOPIC_SCENE, 1);
            }
            EpisodeEvent::Observed { .. } => {
                for t in [
                    TOPIC_BELIEFS_JSON,
                    TOPIC_BELIEFS,
                    TOPIC_SCENE,
                    TOPIC_TF,
                    TOPIC_ROBOT_POSE,
                ] {
                    add(t, 1);
                }
            }
            EpisodeEvent::LlmCall(_) => add(TOPIC_LLM, 1),
            EpisodeEvent::Tree(_) => add(TOPIC_TREE, 1),
            EpisodeEvent::Advice(_) => add(TOPIC_ADVISOR, 1),
            EpisodeEvent::Arborist(_) => add(TOPIC_ARBORIST, 1),
            EpisodeEvent::Replanned { .. } => add(TOPIC_REPLANS, 1),
            EpisodeEvent::Executed { world, .. } => {
                add(TOPIC_PRIMITIVES, 1);
                if world.is_some() {
                    for t in [TOPIC_SCENE, TOPIC_TF, TOPIC_ROBOT_POSE] {
                        add(t, 1);
                    }
                }
            }
            EpisodeEvent::Motion { frames, .. } => {
                let n = clock.motion(frames).len() as u64;
                for t in [TOPIC_MOTION, TOPIC_SCENE, TOPIC_TF, TOPIC_ROBOT_POSE] {
                    add(t, n);
                }
            }
            EpisodeEvent::Log { .. } => add(TOPIC_LOG_JSON, 1),
            EpisodeEvent::Finished(_) => add(TOPIC_SUMMARY, 1),
        }
        // Every event but the tree gives one /log line (the planner's own or a timeline line).
        if !matches!(e.event, EpisodeEvent::Tree(_)) {
            add(TOPIC_LOG, 1);
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_json_topic_has_a_schema_naming_time_s_required() {
        for t in TOPICS {
            let schema = json_schema(t.topic);
            assert_eq!(schema.is_some(), t.encoding == "json", "{}", t.topic);
            if let Some(s) = schema {
                assert_eq!(s["title"], t.schema_name);
                let required = s["required"].as_array().unwrap();
                assert_eq!(required[0], "time_s");
                for key in required {
                    assert!(
                        s["properties"].get(key.as_str().unwrap()).is_some(),
                        "{} {key}",
                        t.topic
                    );
                }
            }
        }
        assert!(json_schema("/nowhere").is_none());
    }
}
