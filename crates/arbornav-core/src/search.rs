//! Shortest plans over primitive sequences on a [`SceneModel`].
//!
//! # Candidate set
//!
//! The search composes primitives from a finite set built for each state ([`candidate_primitives`]):
//!
//! * `walk_to beside(X, S)` for every climbable object X (box or platform) and side S;
//! * `push_to B -> beside(O, S)` for every movable box B on the robot's level, every other box or platform O
//!   and side S; and `push_to B -> point` for eight "clear the way" points: B's centre shifted along ±x by one
//!   and two footprint widths and along ±y by one and two footprint depths, snapped to the 0.05 m grid;
//! * `climb_onto X` for every box and platform.
//!
//! Walls are never targets: nothing is pushed beside a wall and the robot never walks beside one.
//!
//! # Shape of the plans
//!
//! Every returned plan has the form `push_to* walk_to? climb_onto+`. No shorter plan exists outside that form:
//! a push walks to its own approach point (so a walk before a push is never needed), a walk is only useful
//! right before the first climb, climbing down is not a skill (so nothing but climbs follows a climb), and
//! walking on top of an object is not needed by the candidate set. A walk is used only when the robot is not
//! already beside the object it climbs first.
//!
//! The search is a breadth-first search over push sequences with state deduplication (robot position and
//! level, box positions, rounded to 1 mm). In every state it closes the plan analytically: it tries every
//! climb chain (a DAG, since every climb goes up) from where the robot stands or from a walk beside the first
//! object. Layers stop as soon as no deeper push sequence can give a plan within the best length found plus
//! [`SearchLimits::slack_len`] (each finishing needs at least ⌈goal height / max climb⌉ climbs), or within
//! [`SearchLimits::max_len`]. Before searching, a height check proves infeasibility cheaply when no chain of
//! object heights leads from the robot's level to the goal's top.
//!
//! Plans are sorted by (length, cost in seconds, primitive keys); `complete` says the search was not cut by
//! [`SearchLimits::max_expansions`], which makes the first plan a proven shortest one within the candidate
//! set and an empty list a proof that no plan of at most `max_len` primitives exists in it.

use crate::feasibility::{Evaluator, WalkMemo};
use crate::{ObjectId, ObjectKind, Primitive, SceneModel, Side, TARGET_GRID_M, Target, Vec2};
use serde::{Deserialize, Serialize};
use std::collections::HashSet;

/// How far and how long [`shortest_plans`] may search.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SearchLimits {
    /// Longest plan considered, primitives (the paper's episode limit: 10).
    pub max_len: usize,
    /// Most plans returned.
    pub max_plans: usize,
    /// Most states expanded before giving up (the result is then not `complete`).
    pub max_expansions: usize,
    /// Plans up to this many primitives longer than the shortest are also collected.
    pub slack_len: usize,
}

impl Default for SearchLimits {
    /// The reference search: plans of up to 10 primitives, exhaustive within a generous budget.
    fn default() -> Self {
        Self {
            max_len: 10,
            max_plans: 8,
            max_expansions: 20_000,
            slack_len: 0,
        }
    }
}

impl SearchLimits {
    /// A quick search for planning on beliefs: plans of up to 7 primitives, a small budget.
    pub fn quick() -> Self {
        Self {
            max_len: 7,
            max_plans: 8,
            max_expansions: 300,
            slack_len: 0,
        }
    }
}

/// A plan: primitives to execute in order, and what they cost in the model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub primitives: Vec<Primitive>,
    /// Sum of the primitives' durations in the model, seconds.
    pub cost_s: f64,
}

impl Plan {
    pub fn len(&self) -> usize {
        self.primitives.len()
    }
    pub fn is_empty(&self) -> bool {
        self.primitives.is_empty()
    }
    /// The primitives' keys joined by " ; ": equal keys mean the same plan.
    pub fn key(&self) -> String {
        self.primitives
            .iter()
            .map(Primitive::key)
            .collect::<Vec<_>>()
            .join(" ; ")
    }
}

/// What [`shortest_plans`] found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SearchResult {
    /// Sorted by (length, cost, key), at most [`SearchLimits::max_plans`].
    pub plans: Vec<Plan>,
    /// Whether the search covered everything it had to (see the module docs): then `plans[0]` is a
    /// shortest plan, and an empty `plans` proves there is none within `max_len`.
    pub complete: bool,
    /// States expanded.
    pub expanded: usize,
}

fn snap(v: f64) -> f64 {
    let s = (v / TARGET_GRID_M).round() * TARGET_GRID_M;
    let s = (s * 1e6).round() / 1e6;
    if s == 0.0 { 0.0 } else { s }
}

fn push_candidates(model: &SceneModel, out: &mut Vec<Primitive>) {
    let level = model.robot.position_m.z;
    for b in &model.objects {
        if !b.is_pushable() || (b.base_z_m - level).abs() > 0.02 {
            continue;
        }
        for o in &model.objects {
            if o.id == b.id || o.kind == ObjectKind::Wall {
                continue;
            }
            for side in Side::ALL {
                out.push(Primitive::push_to(
                    b.id.clone(),
                    Target::beside(o.id.clone(), side),
                ));
            }
        }
        let c = b.center();
        let s = b.footprint.size();
        for (dx, dy) in [
            (1.0, 0.0),
            (-1.0, 0.0),
            (2.0, 0.0),
            (-2.0, 0.0),
            (0.0, 1.0),
            (0.0, -1.0),
            (0.0, 2.0),
            (0.0, -2.0),
        ] {
            let p = Vec2::new(snap(c.x + dx * s.x), snap(c.y + dy * s.y));
            out.push(Primitive::push_to(b.id.clone(), Target::point(p.x, p.y)));
        }
    }
}

/// The finite action set of the search in the model's current state, in a fixed order: walks beside every
/// side of every climbable object, pushes (see the module docs), climbs onto every box and platform.
pub fn candidate_primitives(model: &SceneModel) -> Vec<Primitive> {
    let mut out = Vec::new();
    for o in model.objects.iter().filter(|o| o.is_climbable()) {
        for side in Side::ALL {
            out.push(Primitive::walk_to(Target::beside(o.id.clone(), side)));
        }
    }
    push_candidates(model, &mut out);
    for o in model.objects.iter().filter(|o| o.is_climbable()) {
        out.push(Primitive::climb_onto(o.id.clone()));
    }
    out
}

struct Node {
    model: SceneModel,
    parent: Option<usize>,
    step: Option<Primitive>,
    cost_s: f64,
    depth: usize,
}

fn state_key(m: &SceneModel) -> Vec<i64> {
    let q = |v: f64| {
        if v.is_finite() {
            (v * 1000.0).round() as i64
        } else {
            i64::MIN
        }
    };
    let p = m.robot.position_m;
    let on = m
        .robot
        .standing_on
        .as_ref()
        .and_then(|id| m.objects.iter().position(|o| &o.id == id));
    let mut k = vec![q(p.x), q(p.y), q(p.z), on.map_or(-1, |i| i as i64)];
    for o in m.objects.iter().filter(|o| o.kind == ObjectKind::Box) {
        let c = o.center();
        k.push(q(c.x));
        k.push(q(c.y));
    }
    k
}

/// Every climb chain from the model's state to the goal, of at most `max_steps` climbs.
fn climb_chains(
    model: &SceneModel,
    goal: &ObjectId,
    prefix: &mut Vec<Primitive>,
    cost_s: f64,
    max_steps: usize,
    out: &mut Vec<(Vec<Primitive>, f64)>,
) {
    if model.goal_reached(goal) {
        out.push((prefix.clone(), cost_s));
        return;
    }
    if max_steps == 0 {
        return;
    }
    for o in model.objects.iter().filter(|o| o.is_climbable()) {
        if let Ok(e) = model.climb(&o.id) {
            let mut next = model.clone();
            next.apply_effect(&e);
            prefix.push(Primitive::climb_onto(o.id.clone()));
            climb_chains(
                &next,
                goal,
                prefix,
                cost_s + e.duration_s,
                max_steps - 1,
                out,
            );
            prefix.pop();
        }
    }
}

/// Every way to finish from this state without pushing: `[walk_to beside(X)] climb_onto X ... climb_onto goal`.
fn finishes(
    ev: &mut Evaluator<'_, '_, '_>,
    model: &SceneModel,
    goal: &ObjectId,
    max_steps: usize,
) -> Vec<(Vec<Primitive>, f64)> {
    let mut out = Vec::new();
    if max_steps == 0 {
        return out;
    }
    if model.robot.standing_on.is_some() {
        climb_chains(model, goal, &mut Vec::new(), 0.0, max_steps, &mut out);
        return out;
    }
    for o in model.objects.iter().filter(|o| o.is_climbable()) {
        let climb = Primitive::climb_onto(o.id.clone());
        if let Ok(e) = model.climb(&o.id) {
            let mut next = model.clone();
            next.apply_effect(&e);
            climb_chains(
                &next,
                goal,
                &mut vec![climb],
                e.duration_s,
                max_steps - 1,
                &mut out,
            );
            continue;
        }
        if max_steps < 2 {
            continue;
        }
        for side in Side::ALL {
            let walk = Primitive::walk_to(Target::beside(o.id.clone(), side));
            let Ok(w) = ev.evaluate(&walk) else { continue };
            let mut beside = model.clone();
            beside.apply_effect(&w);
            let Ok(c) = beside.climb(&o.id) else { continue };
            beside.apply_effect(&c);
            climb_chains(
                &beside,
                goal,
                &mut vec![walk, climb.clone()],
                w.duration_s + c.duration_s,
                max_steps - 2,
                &mut out,
            );
        }
    }
    out
}

/// Whether some chain of object tops, each at most one climb above the last, leads from `level` to the
/// goal's top (positions ignored): a cheap proof of infeasibility when it fails.
fn heights_allow(model: &SceneModel, goal: &ObjectId) -> bool {
    let Some(g) = model.object(goal) else {
        return false;
    };
    let max = model.robot_spec.max_climb_m + 1e-9;
    let mut tops: Vec<f64> = model
        .objects
        .iter()
        .filter(|o| {
            o.is_climbable()
                && o.footprint.size().x >= model.robot_spec.width_m
                && o.footprint.size().y >= model.robot_spec.width_m
        })
        .map(|o| o.top_m())
        .collect();
    tops.sort_by(f64::total_cmp);
    let mut reached = model.robot.position_m.z;
    for t in tops {
        if t > reached + max {
            break;
        }
        reached = reached.max(t);
    }
    g.top_m() <= reached + 1e-9
}

/// The shortest plans (fewest primitives, then least time) that bring the robot onto `goal` in the model,
/// within `limits`. See the module docs for the candidate set, the plan shape and what `complete` proves.
pub fn shortest_plans(model: &SceneModel, goal: &ObjectId, limits: &SearchLimits) -> SearchResult {
    let mut result = SearchResult {
        plans: Vec::new(),
        complete: true,
        expanded: 0,
    };
    if model.goal_reached(goal) {
        result.plans.push(Plan {
            primitives: Vec::new(),
            cost_s: 0.0,
        });
        return result;
    }
    if limits.max_len == 0 || limits.max_plans == 0 || !heights_allow(model, goal) {
        return result;
    }
    let Some(goal_obj) = model.object(goal) else {
        return result;
    };
    let climb = model.robot_spec.max_climb_m.max(1e-3);
    let min_finish = (((goal_obj.top_m() - model.robot.position_m.z) / climb) - 1e-9)
        .ceil()
        .max(1.0) as usize;

    let grid = model.area_grid();
    let mut memo = WalkMemo::new();
    let mut nodes = vec![Node {
        model: model.clone(),
        parent: None,
        step: None,
        cost_s: 0.0,
        depth: 0,
    }];
    let mut seen: HashSet<Vec<i64>> = HashSet::new();
    seen.insert(state_key(model));
    let mut layer = vec![0usize];
    let mut found: Vec<(usize, Vec<Primitive>, f64)> = Vec::new();
    let mut best_len: Option<usize> = None;
    let bound = |best: Option<usize>| {
        best.map_or(limits.max_len, |b| {
            (b + limits.slack_len).min(limits.max_len)
        })
    };
    let mut depth = 0usize;
    'layers: while !layer.is_empty() {
        if depth + min_finish > bound(best_len) {
            break;
        }
        // pass 1: close every state of the layer
        let mut expandable = Vec::new();
        for &idx in &layer {
            if result.expanded >= limits.max_expansions {
                result.complete = false;
                break 'layers;
            }
            result.expanded += 1;
            let node_model = &nodes[idx].model;
            let mut ev = Evaluator::for_search(node_model, &grid, &mut memo);
            let remaining = bound(best_len).saturating_sub(depth);
            for (prims, cost) in finishes(&mut ev, node_model, goal, remaining) {
                let len = depth + prims.len();
                if len <= bound(best_len) {
                    best_len = Some(best_len.map_or(len, |b| b.min(len)));
                    found.push((idx, prims, cost));
                }
            }
            if node_model.robot.standing_on.is_none() {
                expandable.push(idx);
            }
        }
        if depth + 1 + min_finish > bound(best_len) {
            break;
        }
        // pass 2: push to the next layer
        let mut next = Vec::new();
        let mut cands = Vec::new();
        for idx in expandable {
            cands.clear();
            push_candidates(&nodes[idx].model, &mut cands);
            if cands.is_empty() {
                continue;
            }
            let mut children = Vec::new();
            {
                let node_model = &nodes[idx].model;
                let mut ev = Evaluator::for_search(node_model, &grid, &mut memo);
                for p in &cands {
                    if let Ok(e) = ev.evaluate(p) {
                        if e.duration_s <= 0.0 {
                            continue;
                        }
                        let mut child = node_model.clone();
                        child.apply_effect(&e);
                        children.push((child, p.clone(), e.duration_s));
                    }
                }
            }
            for (child, p, dur) in children {
                if seen.insert(state_key(&child)) {
                    let cost_s = nodes[idx].cost_s + dur;
                    nodes.push(Node {
                        model: child,
                        parent: Some(idx),
                        step: Some(p),
                        cost_s,
                        depth: depth + 1,
                    });
                    next.push(nodes.len() - 1);
                }
            }
        }
        layer = next;
        depth += 1;
    }

    let final_bound = bound(best_len);
    let mut plans: Vec<Plan> = Vec::new();
    for (idx, finish, cost) in found {
        let Some(node) = nodes.get(idx) else { continue };
        if node.depth + finish.len() > final_bound {
            continue;
        }
        let mut prims = Vec::with_capacity(node.depth + finish.len());
        let mut cur = Some(idx);
        while let Some(c) = cur {
            let Some(n) = nodes.get(c) else { break };
            if let Some(s) = &n.step {
                prims.push(s.clone());
            }
            cur = n.parent;
        }
        prims.reverse();
        prims.extend(finish);
        plans.push(Plan {
            primitives: prims,
            cost_s: node.cost_s + cost,
        });
    }
    let mut keyed: Vec<(String, Plan)> = plans.into_iter().map(|p| (p.key(), p)).collect();
    keyed.sort_by(|a, b| {
        a.1.len()
            .cmp(&b.1.len())
            .then(a.1.cost_s.total_cmp(&b.1.cost_s))
            .then(a.0.cmp(&b.0))
    });
    keyed.dedup_by(|a, b| a.0 == b.0);
    result.plans = keyed
        .into_iter()
        .take(limits.max_plans)
        .map(|(_, p)| p)
        .collect();
    result
}
