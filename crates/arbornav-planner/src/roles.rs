//! The four language-model roles: prompt templates, answer schemas, and validation of answers.
//!
//! Each prompt is a short system message in prose (stable across calls, so a server's prompt cache can
//! serve it) and one user message holding the facts as compact JSON. Every answer is checked against the
//! facts before it touches the tree: unknown node ids, unknown objects, skills outside the library, targets
//! outside the area and non-finite or out-of-range numbers are rejected with a reason.

use crate::events::{ArboristEdit, Branch, Cognition};
use crate::facts::SceneFacts;
use crate::tree::PrimitiveTree;
use arbornav_core::{NodeId, ObjectId, Primitive, SkillKind};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use std::collections::{BTreeMap, BTreeSet};

/// A language-model role of the planner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LlmRole {
    /// Proposes K alternative plans (§3.1).
    Proposer,
    /// Rates new nodes: reward r(n) and executability (§3.1).
    Evaluator,
    /// Recognises failure / new object / revaluation after a step and decides whether to replan (§3.3).
    Advisor,
    /// Edits the tree from the advisor's suggestion (§3.3).
    Arborist,
}

impl LlmRole {
    pub const ALL: [LlmRole; 4] = [
        LlmRole::Proposer,
        LlmRole::Evaluator,
        LlmRole::Advisor,
        LlmRole::Arborist,
    ];

    /// The role's name: the request label, the schema name and the key of per-role statistics.
    pub fn as_str(self) -> &'static str {
        match self {
            LlmRole::Proposer => "proposer",
            LlmRole::Evaluator => "evaluator",
            LlmRole::Advisor => "advisor",
            LlmRole::Arborist => "arborist",
        }
    }

    /// The role named `s`, as found in a request's schema name.
    pub fn from_name(s: &str) -> Option<LlmRole> {
        LlmRole::ALL.into_iter().find(|r| r.as_str() == s)
    }

    /// The system message of the role.
    pub fn system_prompt(self) -> &'static str {
        match self {
            LlmRole::Proposer => PROPOSER_SYSTEM,
            LlmRole::Evaluator => EVALUATOR_SYSTEM,
            LlmRole::Advisor => ADVISOR_SYSTEM,
            LlmRole::Arborist => ARBORIST_SYSTEM,
        }
    }
}

impl std::fmt::Display for LlmRole {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

// The system prompts are assembled at compile time so that they are `&'static str` and byte-stable.
macro_rules! system_prompt {
    ($body:expr) => {
        concat!($body, " ", "World frame: x east, y north, z up, metres. Target: {\"type\":\"beside\",\"object\":ID,\
\"side\":\"north|south|east|west\"} (next to that side; a pushed box ends touching it) or \
{\"type\":\"point\",\"x\":X,\"y\":Y} inside area_m. Objects are axis-aligned boxes: at_m footprint centre, size_m \
extents, z_m base height if not 0, all estimates (sigma_m: uncertainty); movable unknown = untried. Answer JSON only.")
    };
}

const PROPOSER_SYSTEM: &str = system_prompt!(
    "You plan for a quadruped robot that must stand on top of the goal object. \
It climbs at most max_climb_m, so it may have to push boxes next to the goal and climb them as steps. Propose k \
different plans, most promising first, each a list of at most max_steps primitives from skills that ends with \
climb_onto the goal. Do not repeat a failed primitive marked here."
);
const EVALUATOR_SYSTEM: &str = system_prompt!(
    "You rate nodes of a primitive tree for a quadruped robot. A node's \
primitive runs after its parent's; current is where the robot is now. For every id in rate give r in [-1, 1], \
the node's contribution to reaching the goal minus its difficulty (pushing is harder than walking, long moves \
cost more), and executable: whether it can succeed in the state its ancestors leave, within the skill limits \
(climb at most max_climb_m above the robot's level, push only movable boxes on the robot's level, stay in the \
area)."
);
const ADVISOR_SYSTEM: &str = system_prompt!(
    "You monitor a quadruped robot executing a plan towards the top of the goal \
object. After the last step, say which cognition applies: failure (the step failed), new_object (a newly seen \
object may give a better plan), revaluation (revised estimates change whether the plan works), or none. Set \
replan only if the rest of the plan is no longer the best way to the goal, and give a one-sentence suggestion \
for the tree editor."
);
const ARBORIST_SYSTEM: &str = system_prompt!(
    "You edit a primitive tree for a quadruped robot after the advisor's \
suggestion. nodes are the pending primitives below current (each runs after its parent). prune: ids of nodes \
that cannot succeed (their subtrees go with them). add: at most k new branches {parent: current or an id in \
nodes, steps: at most max_steps primitives ending with climb_onto the goal}. Do not repeat a failed primitive \
marked here."
);

/// The `$defs` of the plan schemas: one primitive (restricted to the library's skills) and its target.
/// Object ids are plain strings: listing them as enums would repeat every id three times per schema, and
/// validation rejects unknown ids anyway.
fn plan_defs(skills: &[SkillKind]) -> Value {
    let obj = json!({"type": "string"});
    let target = json!({"anyOf": [
        {"type": "object", "properties": {"type": {"enum": ["beside"]}, "object": obj,
            "side": {"enum": ["north", "south", "east", "west"]}},
         "required": ["type", "object", "side"], "additionalProperties": false},
        {"type": "object", "properties": {"type": {"enum": ["point"]}, "x": {"type": "number"}, "y": {"type": "number"}},
         "required": ["type", "x", "y"], "additionalProperties": false}
    ]});
    let t = json!({"$ref": "#/$defs/target"});
    let variants: Vec<Value> = skills
        .iter()
        .map(|s| {
            let skill = json!({"enum": [s.as_str()]});
            match s {
                SkillKind::WalkTo => json!({"type": "object", "properties": {"skill": skill, "target": t},
                    "required": ["skill", "target"], "additionalProperties": false}),
                SkillKind::PushTo => json!({"type": "object", "properties": {"skill": skill, "object": obj, "target": t},
                    "required": ["skill", "object", "target"], "additionalProperties": false}),
                SkillKind::ClimbOnto => json!({"type": "object", "properties": {"skill": skill, "object": obj},
                    "required": ["skill", "object"], "additionalProperties": false}),
            }
        })
        .collect();
    json!({"target": target, "step": {"anyOf": variants}})
}

/// The answer schema of a role.
pub(crate) fn answer_schema(role: LlmRole, skills: &[SkillKind], max_steps: u32) -> Value {
    let steps = json!({"type": "array", "items": {"$ref": "#/$defs/step"}, "minItems": 1, "maxItems": max_steps.max(1)});
    match role {
        LlmRole::Proposer => {
            json!({"type": "object", "properties": {"plans": {"type": "array", "minItems": 1,
            "items": {"type": "object", "properties": {"steps": steps}, "required": ["steps"],
                      "additionalProperties": false}}},
            "required": ["plans"], "additionalProperties": false, "$defs": plan_defs(skills)})
        }
        LlmRole::Evaluator => json!({"type": "object", "properties": {"nodes": {"type": "array",
            "items": {"type": "object", "properties": {"id": {"type": "integer"},
                "r": {"type": "number", "minimum": -1, "maximum": 1}, "executable": {"type": "boolean"}},
                "required": ["id", "r", "executable"], "additionalProperties": false}}},
            "required": ["nodes"], "additionalProperties": false}),
        LlmRole::Advisor => json!({"type": "object", "properties": {
                "cognition": {"enum": ["failure", "new_object", "revaluation", "none"]},
                "replan": {"type": "boolean"}, "suggestion": {"type": "string"}},
            "required": ["cognition", "replan", "suggestion"], "additionalProperties": false}),
        LlmRole::Arborist => json!({"type": "object", "properties": {
                "prune": {"type": "array", "items": {"type": "integer"}},
                "add": {"type": "array", "items": {"type": "object",
                    "properties": {"parent": {"type": "integer"}, "steps": steps},
                    "required": ["parent", "steps"], "additionalProperties": false}}},
            "required": ["prune", "add"], "additionalProperties": false, "$defs": plan_defs(skills)}),
    }
}

/// Longest suggestion accepted from the advisor, characters (one sentence is asked for).
pub(crate) const MAX_SUGGESTION_CHARS: usize = 600;

/// Checks answers against the facts they were asked from.
pub(crate) struct AnswerChecker<'a> {
    pub scene: &'a SceneFacts,
    pub skills: &'a [SkillKind],
    pub max_steps: usize,
}

impl AnswerChecker<'_> {
    fn known(&self, id: &ObjectId) -> bool {
        self.scene.object(id).is_some()
    }

    /// One primitive from its JSON form.
    pub fn primitive(&self, v: &Value) -> Result<Primitive, String> {
        let p: Primitive =
            serde_json::from_value(v.clone()).map_err(|e| format!("not a primitive ({e}): {v}"))?;
        if !self.skills.contains(&p.skill()) {
            return Err(format!(
                "skill {} is not in the library",
                p.skill().as_str()
            ));
        }
        p.validate(|id| self.known(id), &self.scene.area())
            .map_err(|e| format!("{p}: {e}"))?;
        if let Primitive::PushTo { object, target } = &p
            && target.object() == Some(object)
        {
            return Err(format!("{p}: a box cannot be pushed beside itself"));
        }
        Ok(p)
    }

    /// A plan (list of primitives).
    pub fn plan(&self, v: &Value) -> Result<Vec<Primitive>, String> {
        let steps = v
            .as_array()
            .ok_or_else(|| format!("steps is not a list: {v}"))?;
        if steps.is_empty() {
            return Err("empty plan".to_owned());
        }
        if steps.len() > self.max_steps {
            return Err(format!(
                "plan of {} steps exceeds the {} left",
                steps.len(),
                self.max_steps
            ));
        }
        steps.iter().map(|s| self.primitive(s)).collect()
    }
}

/// A validated proposer answer.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Proposals {
    pub plans: Vec<Vec<Primitive>>,
    pub rejected: Vec<String>,
    /// The answer was an empty plans list: the model proposes nothing from here. That is an answer, not
    /// a malformed one: it is not repaired (a repair turn would have no reason to give).
    pub declined: bool,
}

pub(crate) fn check_proposals(answer: &Value, checker: &AnswerChecker<'_>, k: usize) -> Proposals {
    let mut out = Proposals::default();
    let Some(plans) = answer.get("plans").and_then(Value::as_array) else {
        out.rejected
            .push(format!("no plans list in the answer: {answer:.200}"));
        return out;
    };
    if plans.is_empty() {
        out.declined = true;
        return out;
    }
    for (i, plan) in plans.iter().enumerate() {
        if out.plans.len() >= k {
            out.rejected
                .push(format!("plan {i}: more than the {k} plans asked for"));
            continue;
        }
        match plan
            .get("steps")
            .ok_or_else(|| "no steps".to_owned())
            .and_then(|s| checker.plan(s))
        {
            Ok(p) => out.plans.push(p),
            Err(e) => out.rejected.push(format!("plan {i}: {e}")),
        }
    }
    out
}

/// A validated evaluator answer: (r, executable) per rated node.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Ratings {
    pub ratings: BTreeMap<NodeId, (f64, bool)>,
    pub missing: Vec<NodeId>,
    pub rejected: Vec<String>,
}

fn node_id(v: &Value) -> Option<NodeId> {
    v.as_u64().and_then(|n| u32::try_from(n).ok()).map(NodeId)
}

pub(crate) fn check_ratings(answer: &Value, asked: &[NodeId]) -> Ratings {
    let mut out = Ratings::default();
    let asked_set: BTreeSet<NodeId> = asked.iter().copied().collect();
    match answer.get("nodes").and_then(Value::as_array) {
        None => out
            .rejected
            .push(format!("no nodes list in the answer: {answer:.200}")),
        Some(nodes) => {
            for n in nodes {
                let Some(id) = n.get("id").and_then(node_id) else {
                    out.rejected.push(format!("entry without a valid id: {n}"));
                    continue;
                };
                if !asked_set.contains(&id) {
                    out.rejected.push(format!("node {id} was not asked for"));
                    continue;
                }
                let r = n.get("r").and_then(Value::as_f64);
                let exe = n.get("executable").and_then(Value::as_bool);
                match (r, exe) {
                    (Some(r), Some(e)) if r.is_finite() && (-1.0..=1.0).contains(&r) => {
                        if out.ratings.insert(id, (r, e)).is_some() {
                            out.rejected
                                .push(format!("node {id} rated twice (last kept)"));
                        }
                    }
                    (Some(r), Some(_)) => out
                        .rejected
                        .push(format!("node {id}: r = {r} is outside [-1, 1]")),
                    _ => out
                        .rejected
                        .push(format!("node {id}: r or executable missing or mistyped")),
                }
            }
        }
    }
    out.missing = asked
        .iter()
        .copied()
        .filter(|id| !out.ratings.contains_key(id))
        .collect();
    out
}

/// The advisor's answer as parsed (before it becomes an [`crate::AdvisorDecision`]).
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub(crate) struct Advice {
    pub cognition: Cognition,
    pub replan: bool,
    pub suggestion: String,
}

pub(crate) fn check_advice(answer: &Value) -> Result<Advice, String> {
    let advice: Advice =
        serde_json::from_value(answer.clone()).map_err(|e| format!("{e}: {answer:.200}"))?;
    if advice.suggestion.chars().count() > MAX_SUGGESTION_CHARS {
        return Err(format!(
            "suggestion longer than {MAX_SUGGESTION_CHARS} characters"
        ));
    }
    Ok(advice)
}

/// Validates an arborist answer against the tree: prunes must name pending nodes below the current one,
/// branches must hang from the current node or such a node, and their steps must be valid primitives.
pub(crate) fn check_edit(
    answer: &Value,
    tree: &PrimitiveTree,
    checker: &AnswerChecker<'_>,
    k: usize,
) -> ArboristEdit {
    let mut edit = ArboristEdit {
        prune: Vec::new(),
        add: Vec::new(),
        rejected: Vec::new(),
    };
    if !answer.is_object() {
        edit.rejected
            .push(format!("answer is not an object: {answer:.200}"));
        return edit;
    }
    for v in answer
        .get("prune")
        .and_then(Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or_default()
    {
        match node_id(v) {
            Some(id) if tree.is_editable(id) => {
                if !edit.prune.contains(&id) {
                    edit.prune.push(id);
                }
            }
            Some(id) if tree.node(id).is_some() => edit.rejected.push(format!(
                "prune {id}: not a pending node below the current node"
            )),
            Some(id) => edit.rejected.push(format!("prune {id}: no such node")),
            None => edit.rejected.push(format!("prune {v}: not a node id")),
        }
    }
    for (i, b) in answer
        .get("add")
        .and_then(Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or_default()
        .iter()
        .enumerate()
    {
        if edit.add.len() >= k {
            edit.rejected
                .push(format!("branch {i}: more than the {k} branches allowed"));
            continue;
        }
        let parent = match b.get("parent").and_then(node_id) {
            Some(id) if id == tree.current() || tree.is_editable(id) => id,
            Some(id) if tree.node(id).is_some() => {
                edit.rejected.push(format!(
                    "branch {i}: parent {id} is not the current node or pending below it"
                ));
                continue;
            }
            Some(id) => {
                edit.rejected
                    .push(format!("branch {i}: parent {id}: no such node"));
                continue;
            }
            None => {
                edit.rejected
                    .push(format!("branch {i}: no valid parent id"));
                continue;
            }
        };
        if edit
            .prune
            .iter()
            .any(|p| tree.is_descendant_or_self(parent, *p))
        {
            edit.rejected.push(format!(
                "branch {i}: parent {parent} is pruned by the same edit"
            ));
            continue;
        }
        match b
            .get("steps")
            .ok_or_else(|| "no steps".to_owned())
            .and_then(|s| checker.plan(s))
        {
            Ok(primitives) => edit.add.push(Branch { parent, primitives }),
            Err(e) => edit.rejected.push(format!("branch {i}: {e}")),
        }
    }
    edit
}
