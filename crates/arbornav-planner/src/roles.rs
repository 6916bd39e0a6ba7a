//! The four language-model roles: prompt templates, answer schemas, and validation of answers.
//!
//! Each prompt is a short system message in prose (stable across calls, so a server's prompt cache can
//! serve it) and one user message holding the facts as compact JSON. Every answer is checked against the
//! facts before it touches the tree: unknown node ids, unknown objects, skills outside the library, targets
//! outside the area and non-finite or out-of-range numbers are rejected with a reason.
//!
//! It stays one file (about 750 lines): the prompt, the answer schema and the validation of each role are
//! one contract per role, and the four share the schema options and the checker.

use crate::facts::SceneFacts;
use crate::tree::PrimitiveTree;
use arbornav_core::{ObjectId, Primitive, SkillKind};
use arbornav_trace::{ArboristEdit, Branch, Cognition};
use arbornav_trace::{LlmRole, NodeId};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use std::collections::{BTreeMap, BTreeSet};
use std::sync::LazyLock;

/// Which prompts the planner sends. Recorded in every recording's metadata and every cassette entry, so
/// that an answer can be traced to the prompt it answered.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, Default,
)]
#[serde(rename_all = "snake_case")]
pub enum PromptVersion {
    /// The first prompts: centres and sizes only, one uncertainty, every plan ends on the goal.
    V1,
    /// Prompts v2: geometry computed from the estimates, the skill rules stated exactly from the
    /// executor's constants, separate position and size uncertainties, the goal's estimated top, the
    /// budget and what failures cost, plans that explore, earlier rejections, the advisor's view of the
    /// alternatives, and an optional reasoning field.
    V2,
    /// Prompts v3 (the default): v2 plus the cells of the area no observation has covered yet
    /// (`unseen_m`), and the movability values as the facts write them.
    #[default]
    V3,
    /// Prompts v4 (`--prompts v4`, for real models; measured with a capable model, docs/planner.md): v3
    /// with unseen cells counted seen only as a whole, plus `looks`, the walks that would end facing unseen
    /// cells and how many each would reveal (computed as the offline backend rates its own looks), which L
    /// a push takes, how a walk's path runs, and how far heights seen from far can be off. Not yet the
    /// default: with a capable model it has done as well as v3 so far, not better (docs/planner.md).
    V4,
    /// Prompts v5 (`--prompts v5`): v4 with one `unseen_m` for every role (v4 gave the evaluator and the
    /// advisor the cells by the centre rule, the plan writers by the whole-cell rule, and a capable model
    /// found the lists of one state disagreeing), the cells the robot stood in when it observed left out
    /// of it (what it stood in is not unexplored, and v4 kept the cell under a robot listed, its far
    /// corners being behind it), and the rule that decides a cell is seen stated in the frame.
    V5,
}

impl PromptVersion {
    pub const ALL: [PromptVersion; 5] = [
        PromptVersion::V1,
        PromptVersion::V2,
        PromptVersion::V3,
        PromptVersion::V4,
        PromptVersion::V5,
    ];

    /// The version's name: `v1`, `v2`.
    pub fn as_str(self) -> &'static str {
        match self {
            PromptVersion::V1 => "v1",
            PromptVersion::V2 => "v2",
            PromptVersion::V3 => "v3",
            PromptVersion::V4 => "v4",
            PromptVersion::V5 => "v5",
        }
    }
}

impl std::fmt::Display for PromptVersion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for PromptVersion {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        PromptVersion::ALL
            .into_iter()
            .find(|v| v.as_str() == s)
            .ok_or_else(|| format!("unknown prompt version `{s}` (expected v1, v2, v3, v4 or v5)"))
    }
}

/// The system message of `role` in prompts `version`. `costs`: the evaluator is asked for ratings as costs
/// in [-1, 0] (the default backup, [`crate::BackupParams::rates_costs`]) rather than in [-1, 1].
pub fn system_prompt(role: LlmRole, version: PromptVersion, costs: bool) -> &'static str {
    match version {
        PromptVersion::V1 => match role {
            LlmRole::Proposer => PROPOSER_SYSTEM,
            LlmRole::Evaluator => EVALUATOR_SYSTEM,
            LlmRole::Advisor => ADVISOR_SYSTEM,
            LlmRole::Arborist => ARBORIST_SYSTEM,
        },
        PromptVersion::V2 => V2_PROMPTS.of(role, costs),
        PromptVersion::V3 => V3_PROMPTS.of(role, costs),
        PromptVersion::V4 => V4_PROMPTS.of(role, costs),
        PromptVersion::V5 => V5_PROMPTS.of(role, costs),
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

/// What every v2 and v3 prompt says about the world, the facts and the skills. The numbers are the
/// executor's own constants (arbornav-core's feasibility rules), so the prompt cannot drift from what is
/// checked. v3 differs in two sentences: the movability values as the facts write them, and the unseen
/// cells; v4 explains the looks (which only the roles that write plans get), says which L a push takes, how a
/// walk's path runs, and how far heights seen from far can be off; v5 states when a cell counts as seen.
fn v2_frame(version: PromptVersion) -> String {
    let v3 = version >= PromptVersion::V3;
    let v4 = version >= PromptVersion::V4;
    let v5 = version >= PromptVersion::V5;
    let movable_rule = if v3 {
        "a box becomes immovable after a push that did not move it, movable after one that did; walk_sides is \
left out when no side can be reached now."
    } else {
        "a box becomes false after a push that did not move it."
    };
    let unseen = if v5 {
        format!(
            " unseen_m lists the centres of the 1 m cells of area_m that no observation has covered whole yet (a \
cell counts as seen once its centre and the four points {off} m from it in both x and y have each been in view; \
worked out from the robot's past poses, robot.sensing_range_m, robot.fov_deg and the estimated heights of what \
stands in between; cells inside known objects and the cells the robot stood in when it observed are left out): \
what has not been found may be there.",
            off = crate::facts::CELL_SAMPLE_OFFSET * crate::facts::UNSEEN_CELL_M
        )
    } else if v3 {
        " unseen_m lists the centres of the 1 m cells of area_m that no observation has covered yet (worked out \
from the robot's past poses, robot.sensing_range_m, robot.fov_deg and the estimated heights of what stands in \
between; cells inside known objects are left out): what has not been found may be there."
            .to_owned()
    } else {
        String::new()
    };
    let looks = if v4 {
        format!(
            " looks (in the facts of the roles that write plans) lists the walks (computed on the estimates) that would end facing unseen cells, best first: \
walk_to is the point target of the walk, facing_deg the heading it would end in, reveals how many cells of \
unseen_m would come into view (counted so that they still would if it ended {slack} degrees turned either way), \
near_goal how many of those lie within {near} m of the goal's footprint, s the walk's seconds; ranked by cells \
per second of walking plus {over} s, those near the goal counted {w} times. To explore, a look is one walk_to; it \
is absent while the robot stands on an object or no walk would reveal {min} cells (one near the goal counts \
as {w}).",
            min = crate::looks::LOOK_MIN_CELLS,
            slack = crate::looks::LOOK_YAW_SLACK_RAD.to_degrees().round(),
            near = crate::looks::GOAL_SURROUNDINGS_M,
            over = crate::looks::LOOK_OVERHEAD_S,
            w = crate::looks::GOAL_SURROUNDINGS_WEIGHT,
        )
    } else {
        String::new()
    };
    use arbornav_rules::{BESIDE_MARGIN_M, PUSH_ATTEMPT_S, PUSH_GAP_M};
    format!(
        "\n\nWORLD. x east, y north, z up, metres; headings in degrees counter-clockwise from east. area_m is \
the polygon the robot and every box must stay inside. Objects are axis-aligned boxes: at_m footprint centre, size_m \
extents x, y, z, z_m base height if not 0; computed from these: edges_m [west x, east x, south y, north y], top_m, \
dist_m (robot centre to the footprint), rise_m (top above the robot's level), goal_rise_m (the goal's top above \
this box's top), walk_sides (sides the robot can walk to now without pushing anything). gaps lists free gaps \
narrower than 1.2 m between facing footprints; the robot walks through gaps of at least robot.passes_gap_m. \
robot.climbable_now lists what it could climb from where it stands. Everything is an estimate: sigma_xy_m \
(position) and sigma_m (each size and the height) are one standard deviation, and estimates made from far away can \
be off by more, heights especially ({far}); they improve as the robot comes closer (revised objects). Keep a margin of about 2 sigma from a limit, or see \
a box from nearby before a climb that depends on its height. Estimated footprints may seem to touch or overlap by a \
few centimetres: that is noise. movable: unknown = never tried; {movable_rule} The robot sees \
objects within robot.sensing_range_m and robot.fov_deg around its heading, when each primitive ends (walls and \
objects about as tall as the robot, robot.size_m[2], hide what is behind them); an object not listed has not been seen, and no step may name it \
(goal_seen false: the goal itself has not been seen yet). An unseen object in the way of a push stops it: the step \
fails and the object is then listed. To look at a part of the area, end a walk_to facing it.{unseen}{looks} Numbers in the instruction are \
nominal; the facts are what the robot measured.\n\nSKILLS (the robot carries these out in the real world, not on \
the estimates: a step that looks possible on the estimates can still fail).\n- walk_to target: walks a collision-free path on the robot's level, keeping its centre \
robot.passes_gap_m/2 from every footprint, and ends facing along the last leg of its path ({path}). On top of an object it can only walk within that top (climbing down \
is not a skill).\n- push_to object target: a movable box on the robot's level; the robot must be on the ground. The \
robot walks by itself to the box's side opposite the push direction (that spot must be reachable; no walk_to is \
needed first), then pushes the box {route}; the box's swept footprint, the robot's path behind it and the final spot must be free and inside area_m. \
The robot ends behind the box, its centre robot.passes_gap_m/2 + {margin} m from the face it pushed, facing along \
the last leg. Pushing an immovable box fails after \
{attempt} s.\n- climb_onto object: does not walk first: the robot's centre must already be \
within robot.reach_m of the object's footprint (dist_m); its top must be 0.02 m to robot.max_climb_m above the \
robot's level (rise_m) and at least robot.size_m[1] wide in x and in y; walls cannot be climbed. The robot ends at \
the centre of the top, on that level; from there it can climb onto a higher object whose footprint is within \
robot.reach_m.\n- Targets: {{\"type\":\"beside\",\"object\":ID,\"side\":\"north|south|east|west\"}} or \
{{\"type\":\"point\",\"x\":X,\"y\":Y}} inside area_m (points are rounded to {grid} m). walk_to beside O S: the robot's centre ends \
robot.passes_gap_m/2 + {margin} m out from O's S face, centred on it. push_to beside O S: the box ends touching O's \
S face ({gap} m gap), centred on it.\n- Budget: every executed primitive, failed or not, uses one of the episode's \
remaining steps (max_steps or steps_left in the facts). A failed primitive leaves the robot and the boxes where they were (with physical skills, nearly so).\n\nANSWER with \
the JSON object only. If the answer schema has a _reasoning field, write your reasoning there first, briefly: the \
numbers that decide.",
        far = if v4 {
            "some rooms give estimates a hidden bias that grows with distance, a few centimetres per metre: a \
height seen from 10 m can be 0.3 m off, far more than sigma_m"
        } else {
            "an object seen from far can look several centimetres higher or lower than it is"
        },
        route = if v4 {
            "straight to the target if that route is clear, otherwise along whichever L-shaped route (along x then \
y, or y then x) is clear and quicker"
        } else {
            "straight to the target or, if that is blocked, L-shaped (along x then y, or y then x)"
        },
        path = if v4 {
            format!(
                "on the ground the path runs between the centres of a {cell} m grid in the eight compass \
directions, so a walk can end facing up to 45 degrees off the straight line to its target; the looks give the \
heading each of them would end in; on top of an object it is a straight line",
                cell = arbornav_rules::WALK_CELL_M
            )
        } else {
            "a straight line from where it starts when nothing is in the way".to_owned()
        },
        attempt = PUSH_ATTEMPT_S,
        margin = BESIDE_MARGIN_M,
        grid = arbornav_core::TARGET_GRID_M,
        gap = PUSH_GAP_M,
    )
}

const PROPOSER_TEXT: &str = "You plan for a quadruped robot that must stand on top of the goal object. It climbs at \
most robot.max_climb_m, so it may have to push boxes next to the goal, or onto each other's sides as stairs, and \
climb them as steps. Propose k different plans, most promising first (your order breaks ties), each a list of at \
most max_steps primitives. A plan that reaches the goal ends with climb_onto the goal. While the goal or a box a plan \
needs has not been seen, or no plan can reach the goal yet, a plan may instead end after exploring (walk_to a point \
from which an unseen part of the area comes into view) or clearing the way; the robot replans after it. Use as few \
steps as the task allows: every step uses budget and can fail. Do not repeat a failed primitive marked here (here: \
it failed from the robot's current state). rejected: why earlier answers to this request were refused; do not \
send them again.";

const ADVISOR_TEXT: &str = "You monitor a quadruped robot executing a plan towards the top of the goal object. After \
the last step (last), say which cognition applies: failure (the step failed), new_object (a newly seen object may \
give a better plan), revaluation (revised estimates change whether the plan works), or none. plan is the rest of \
the current plan; alternatives are the other plans already in the tree that the tree editor can switch to. Set \
replan only if plan is no longer the best way to the goal, and give a one-sentence suggestion for the tree editor \
(which plan to keep, prune or add).";

const ARBORIST_TEXT: &str = "You edit a primitive tree for a quadruped robot after the advisor's suggestion. nodes \
are the pending primitives below current (each runs after its parent); skeleton is the plan being executed. prune: \
ids of nodes that cannot succeed (their subtrees go with them). add: at most k new branches {parent: current or an \
id in nodes, steps: at most max_steps primitives}, each ending with climb_onto the goal, or, while the goal cannot \
be reached yet, with exploring or clearing steps. Prefer short branches. Do not repeat a failed primitive marked \
here.";

const EVALUATOR_COSTS: &str = "in [-1, 0], minus the node's difficulty and risk (0: certain and quick; -0.3: a long \
walk or a push with little room; -1: likely to fail). Do not rate progress: a plan that reaches the goal earns +1 at \
its end and every node costs 0.1, so the shortest plan that surely works is worth most.";

const EVALUATOR_SIGNED: &str = "in [-1, 1], the node's contribution to reaching the goal minus its difficulty \
(pushing is harder than walking, long moves cost more). Node values add up along a plan (discounted by 0.9 per \
step) and a plan that reaches the goal earns +1 at its end.";

fn evaluator_v2(scale: &str, version: PromptVersion) -> String {
    format!(
        "You rate nodes of a primitive tree for a quadruped robot. A node's primitive runs after its parent's \
(its plan is the chain from current down to it); current is where the robot is now. For every id in rate give \
executable: whether it can succeed in the state its ancestors leave, by the skill rules on the estimates (say false \
only when it surely cannot), and r: {scale}{frame}",
        frame = v2_frame(version)
    )
}

/// The v2 to v5 system messages of each role (built once: they are byte-stable).
struct SystemPrompts {
    proposer: String,
    evaluator_costs: String,
    evaluator_signed: String,
    advisor: String,
    arborist: String,
}

impl SystemPrompts {
    fn new(version: PromptVersion) -> Self {
        Self {
            proposer: PROPOSER_TEXT.to_owned() + &v2_frame(version),
            evaluator_costs: evaluator_v2(EVALUATOR_COSTS, version),
            evaluator_signed: evaluator_v2(EVALUATOR_SIGNED, version),
            advisor: ADVISOR_TEXT.to_owned() + &v2_frame(version),
            arborist: ARBORIST_TEXT.to_owned() + &v2_frame(version),
        }
    }

    fn of(&self, role: LlmRole, costs: bool) -> &str {
        match role {
            LlmRole::Proposer => &self.proposer,
            LlmRole::Evaluator if costs => &self.evaluator_costs,
            LlmRole::Evaluator => &self.evaluator_signed,
            LlmRole::Advisor => &self.advisor,
            LlmRole::Arborist => &self.arborist,
        }
    }
}

static V2_PROMPTS: LazyLock<SystemPrompts> =
    LazyLock::new(|| SystemPrompts::new(PromptVersion::V2));
static V3_PROMPTS: LazyLock<SystemPrompts> =
    LazyLock::new(|| SystemPrompts::new(PromptVersion::V3));
static V4_PROMPTS: LazyLock<SystemPrompts> =
    LazyLock::new(|| SystemPrompts::new(PromptVersion::V4));
static V5_PROMPTS: LazyLock<SystemPrompts> =
    LazyLock::new(|| SystemPrompts::new(PromptVersion::V5));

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

/// How an answer schema is shaped beyond the role: a reasoning field first, and the evaluator's scale.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct SchemaOptions {
    pub reasoning: bool,
    pub costs: bool,
}

/// The answer schema of a role, with the options of prompts v2: a required `reasoning` string as the
/// first property (servers generate properties in order, so the reasoning comes before the decision), and
/// ratings in [-1, 0] when they are costs.
pub(crate) fn answer_schema_with(
    role: LlmRole,
    skills: &[SkillKind],
    max_steps: u32,
    options: SchemaOptions,
) -> Value {
    let mut schema = answer_schema(role, skills, max_steps);
    if options.costs && role == LlmRole::Evaluator {
        schema["properties"]["nodes"]["items"]["properties"]["r"]["maximum"] = json!(0);
    }
    if options.reasoning
        && let Some(props) = schema.get_mut("properties").and_then(Value::as_object_mut)
    {
        let mut with = serde_json::Map::new();
        with.insert(
            REASONING_FIELD.into(),
            json!({"type": "string", "maxLength": MAX_REASONING_CHARS}),
        );
        with.extend(std::mem::take(props));
        *props = with;
        if let Some(required) = schema.get_mut("required").and_then(Value::as_array_mut) {
            required.insert(0, json!(REASONING_FIELD));
        }
    }
    schema
}

/// The name of the reasoning field. JSON objects are sent with their keys sorted, and servers with
/// structured output generate properties in the schema's order: the leading underscore puts the
/// reasoning before every other property, so the model reasons before it decides.
pub const REASONING_FIELD: &str = "_reasoning";

/// Longest reasoning accepted in an answer, characters.
pub(crate) const MAX_REASONING_CHARS: usize = 4000;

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
