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
            out.entry(c.role.to_string()).or_insert(c);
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

/// docs/planner.md shows the system messages of prompts v5 (the newest) whole: each role's text and the
/// shared frame are there verbatim, so the page cannot drift from what a model is sent.
#[test]
fn the_docs_show_the_v5_system_prompts_verbatim() {
    use arbornav_planner::LlmRole;
    let docs = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/planner.md"
    ))
    .unwrap();
    for role in LlmRole::ALL {
        let prompt = arbornav_planner::system_prompt(role, PromptVersion::V5, true);
        let (own, frame) = prompt.split_once("\n\nWORLD.").unwrap();
        assert!(
            docs.contains(own),
            "docs/planner.md lacks the v5 {role} prompt"
        );
        assert!(
            docs.contains(&format!("WORLD.{frame}")),
            "docs/planner.md lacks the v5 frame"
        );
    }
}

/// Prompts v4 give the proposer and the arborist the looks: walks the belief can execute that end facing
/// unseen cells, best first by what they reveal per second; the evaluator and the advisor do without.
#[tokio::test]
async fn v4_facts_list_looks_for_the_roles_that_write_plans() {
    let calls = first_calls(PromptVersion::V4).await;
    let facts = |role: &str| -> serde_json::Value {
        let c = calls.get(role).unwrap_or_else(|| panic!("no {role} call"));
        let user = c.request.messages.last().unwrap();
        serde_json::from_str(&user.content).unwrap()
    };
    let proposer = facts("proposer");
    let looks = proposer["looks"]
        .as_array()
        .expect("the proposer's facts list looks");
    assert!(!looks.is_empty() && looks.len() <= 4, "{looks:?}");
    let unseen = proposer["unseen_m"].as_array().unwrap().len();
    let rate = |l: &serde_json::Value| {
        let reveals = l["reveals"].as_u64().unwrap();
        let near = l["near_goal"].as_u64().unwrap_or(0);
        assert!(near <= reveals && reveals as usize <= unseen, "{l}");
        (reveals + 2 * near) as f64 / (l["s"].as_f64().unwrap() + 5.0)
    };
    for pair in looks.windows(2) {
        // Rounded seconds: ties within rounding may come in either order.
        assert!(rate(&pair[0]) >= rate(&pair[1]) - 0.05, "{pair:?}");
    }
    assert!(looks[0]["near_goal"].as_u64().unwrap_or(0) > 0, "{looks:?}");
    for role in ["evaluator", "advisor"] {
        assert!(facts(role).get("looks").is_none(), "{role}");
    }
    assert!(facts("arborist").get("looks").is_some());
}

/// Prompts v5 give every role one list of unseen cells: the evaluator rates the proposer's plans on the
/// state the proposer saw, and gets the same `unseen_m` (under v4 it got the centre rule's, shorter list),
/// without the cell the robot stands in.
#[tokio::test]
async fn v5_gives_every_role_the_same_unseen_cells() {
    let unseen = |calls: &BTreeMap<String, LlmCallRecord>, role: &str| -> serde_json::Value {
        let c = calls.get(role).unwrap_or_else(|| panic!("no {role} call"));
        let facts: serde_json::Value =
            serde_json::from_str(&c.request.messages.last().unwrap().content).unwrap();
        facts["unseen_m"].clone()
    };
    let v4 = first_calls(PromptVersion::V4).await;
    assert_ne!(unseen(&v4, "proposer"), unseen(&v4, "evaluator"));
    let v5 = first_calls(PromptVersion::V5).await;
    let cells = unseen(&v5, "proposer");
    assert_eq!(cells, unseen(&v5, "evaluator"));
    let facts: serde_json::Value =
        serde_json::from_str(&v5["proposer"].request.messages.last().unwrap().content).unwrap();
    let at = &facts["robot"]["at_m"];
    let (x, y) = (at[0].as_f64().unwrap(), at[1].as_f64().unwrap());
    let stood_in = |c: &serde_json::Value| {
        (c[0].as_f64().unwrap() - x).abs() <= 0.5 && (c[1].as_f64().unwrap() - y).abs() <= 0.5
    };
    assert!(!cells.as_array().unwrap().iter().any(stood_in), "{cells}");
    let v4_cells = unseen(&v4, "proposer");
    assert!(
        v4_cells.as_array().unwrap().iter().any(stood_in),
        "{v4_cells}"
    );
}

/// What the robot saw on its way counts as seen: an observation's `seen_on_the_way` poses join the poses
/// `unseen_m` is worked out from. Here the environment reports, with the first observation, looks from
/// every corner of a 2 m grid in each of four headings: nothing is left unseen, where the start pose alone
/// leaves most of S1's room unseen.
#[tokio::test]
async fn cells_seen_on_the_way_are_not_listed_unseen() {
    use arbornav_core::{
        Environment, Observation, Primitive, SkillOutcome, TaskSpec, Vec3, ViewPose,
    };
    struct LooksOnTheWay(common::ModelEnv);
    impl Environment for LooksOnTheWay {
        fn task(&self) -> &TaskSpec {
            self.0.task()
        }
        fn observe(&mut self) -> Observation {
            let mut obs = self.0.observe();
            let b = self.0.task.bounds;
            let mut x = b.min.x;
            while x <= b.max.x {
                let mut y = b.min.y;
                while y <= b.max.y {
                    for k in 0..4 {
                        obs.seen_on_the_way.push(ViewPose {
                            position_m: Vec3::new(x, y, 0.0),
                            yaw_rad: f64::from(k) * std::f64::consts::FRAC_PI_2,
                        });
                    }
                    y += 2.0;
                }
                x += 2.0;
            }
            obs
        }
        fn execute(&mut self, primitive: &Primitive) -> SkillOutcome {
            self.0.execute(primitive)
        }
        fn goal_reached(&self) -> bool {
            self.0.goal_reached()
        }
    }
    let plain = first_unseen(&mut common::s1()).await;
    assert!(plain > 10, "{plain}");
    assert_eq!(first_unseen(&mut LooksOnTheWay(common::s1())).await, 0);
}

/// How many cells the first proposer request of an episode in `env` lists in `unseen_m` (prompts v3).
async fn first_unseen(env: &mut dyn arbornav_core::Environment) -> usize {
    let planner = Planner::builder()
        .method(Method::Tree)
        .model(Arc::new(OfflineModel::new()))
        .seed(11)
        .prompts(PromptVersion::V3)
        .build()
        .unwrap();
    let mut sink = VecSink::default();
    planner.run_episode(env, &mut sink).await.unwrap();
    let first = sink
        .0
        .into_iter()
        .find_map(|e| match e.event {
            EpisodeEvent::LlmCall(c) if c.role.to_string() == "proposer" => Some(c),
            _ => None,
        })
        .unwrap();
    let facts: serde_json::Value =
        serde_json::from_str(&first.request.messages.last().unwrap().content).unwrap();
    facts["unseen_m"].as_array().map_or(0, Vec::len)
}
