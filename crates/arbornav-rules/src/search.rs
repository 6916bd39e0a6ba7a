//! Shortest plans over primitive sequences on a [`SceneModel`]: [`shortest_plans`] (the candidate set and the
//! algorithm are documented there, where rustdoc shows them).
//!
//! It stays one file (about 1,000 lines before its tests): the candidate generator, the state key, the
//! iteratively deepened expansion and its budget share one private state type, and the pruning rules
//! that keep the search within its budget are only correct together.

use crate::feasibility::{StateCheck, WalkMemo, climb_rule};
use crate::{CLIMB_DURATION_S, SceneModel};
use arbornav_core::{ObjectId, ObjectKind, Primitive, Rect, Side, TARGET_GRID_M, Target, Vec2};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::collections::HashMap;
use std::rc::Rc;
use std::time::{Duration, Instant};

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
    /// Plans up to this many primitives longer than the shortest are also collected (best effort: only
    /// when the shortest plans do not fill `max_plans`, within at most twice the expansions that proving
    /// the shortest length took, at least 200).
    pub slack_len: usize,
}

impl Default for SearchLimits {
    /// The reference search: plans of up to 10 primitives, exhaustive within 5 000 expansions (about 0.2 ms
    /// of CPU each: the paper's scenarios need under 100, a random cluttered room rarely hits the cap).
    fn default() -> Self {
        Self {
            max_len: 10,
            max_plans: 8,
            max_expansions: 5_000,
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

/// A bound on the work of one search beyond [`SearchLimits`], for [`shortest_plans_within`]: how many
/// primitives it may evaluate against the rules (walks and pushes, the expensive part: each plans a path on
/// the area grid) and, as a safety net, how long it may run.
///
/// The evaluation count is deterministic (the same scene stops at the same point on every machine); the time
/// limit is not, so a result stopped by it says so ([`SearchStop::Time`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SearchBudget {
    /// Most primitive evaluations; `None`: unbounded (only [`SearchLimits::max_expansions`] applies).
    pub max_evaluations: Option<u64>,
    /// Most wall time; `None`: unbounded.
    pub time_limit: Option<Duration>,
}

/// Why a search stopped before it had covered everything ([`SearchResult::stopped`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SearchStop {
    /// [`SearchLimits::max_expansions`] states were expanded.
    Expansions,
    /// [`SearchBudget::max_evaluations`] primitives were evaluated.
    Evaluations,
    /// [`SearchBudget::time_limit`] passed.
    Time,
}

impl SearchStop {
    /// The budget that ran out, in words ("expansion limit", ...).
    pub fn as_str(self) -> &'static str {
        match self {
            SearchStop::Expansions => "expansion limit",
            SearchStop::Evaluations => "evaluation budget",
            SearchStop::Time => "time limit",
        }
    }
}

/// Counts evaluations against a [`SearchBudget`].
struct Meter {
    evaluations: u64,
    max_evaluations: u64,
    deadline: Option<Instant>,
    stopped: Option<SearchStop>,
}

impl Meter {
    fn new(budget: &SearchBudget) -> Self {
        Self {
            evaluations: 0,
            max_evaluations: budget.max_evaluations.unwrap_or(u64::MAX),
            deadline: budget
                .time_limit
                .and_then(|t| Instant::now().checked_add(t)),
            stopped: None,
        }
    }

    /// Accounts for one evaluation; `false` once the budget is spent (then nothing more may be evaluated).
    fn tick(&mut self) -> bool {
        if self.stopped.is_some() {
            return false;
        }
        if self.evaluations >= self.max_evaluations {
            self.stopped = Some(SearchStop::Evaluations);
            return false;
        }
        if self.deadline.is_some_and(|d| Instant::now() >= d) {
            self.stopped = Some(SearchStop::Time);
            return false;
        }
        self.evaluations += 1;
        true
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
    /// Whether the search covered everything it had to (see [`shortest_plans`]): then `plans[0]` is a
    /// shortest plan, and an empty `plans` proves there is none within `max_len`.
    pub complete: bool,
    /// States processed (closed and, unless in the last layer, expanded), summed over the deepening runs:
    /// what [`SearchLimits::max_expansions`] bounds.
    pub expanded: usize,
    /// Primitives evaluated against the rules (walks and pushes): what [`SearchBudget::max_evaluations`]
    /// bounds.
    #[serde(default)]
    pub evaluations: u64,
    /// A proven lower bound on the length of any plan: no plan of fewer primitives exists in the candidate
    /// set. With `complete` and a plan, its length; with `complete` and no plan, `max_len + 1`; when the
    /// search stopped early, the first bound it did not finish (a plan it found anyway has exactly this
    /// length: every shorter bound was searched in full).
    #[serde(default)]
    pub lower_bound: usize,
    /// Which budget stopped the search when it is not `complete`.
    #[serde(default)]
    pub stopped: Option<SearchStop>,
}

impl SearchResult {
    /// Whether the first plan is proven to be of the shortest length: the search was complete, or it stopped
    /// in the bound of the plan's length after every shorter bound was searched in full.
    pub fn length_proven(&self) -> bool {
        self.plans
            .first()
            .is_some_and(|p| self.complete || p.len() <= self.lower_bound)
    }
}

fn snap(v: f64) -> f64 {
    let s = (v / TARGET_GRID_M).round() * TARGET_GRID_M;
    let s = (s * 1e6).round() / 1e6;
    if s == 0.0 { 0.0 } else { s }
}

fn push_candidates(model: &SceneModel, out: &mut Vec<Primitive>) {
    let level = model.robot.position_m.z;
    let gaps = fixed_gaps(model);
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
        for p in lined_up(b, &gaps) {
            out.push(Primitive::push_to(b.id.clone(), Target::point(p.x, p.y)));
        }
    }
}

/// Gaps wider than a box by more than this are not lined up with ([`lined_up`]), metres.
const LINE_UP_SLACK_M: f64 = 1.0;

/// A free gap between two fixed objects whose footprints face each other: along `axis` (0: x, the objects
/// side by side east-west; 1: y) it spans `lo..hi`; across it, `across_lo..across_hi` (where both face).
struct FixedGap {
    axis: usize,
    lo: f64,
    hi: f64,
    across_lo: f64,
    across_hi: f64,
}

/// The gaps between the objects a push cannot move (walls, platforms, boxes known immovable), in object order.
fn fixed_gaps(model: &SceneModel) -> Vec<FixedGap> {
    let fixed: Vec<&Rect> = model
        .objects
        .iter()
        .filter(|o| !o.is_pushable())
        .map(|o| &o.footprint)
        .collect();
    let mut out = Vec::new();
    for (i, a) in fixed.iter().enumerate() {
        for b in &fixed[i + 1..] {
            for axis in 0..2 {
                let (al, ah, bl, bh) = match axis {
                    0 => (a.min.x, a.max.x, b.min.x, b.max.x),
                    _ => (a.min.y, a.max.y, b.min.y, b.max.y),
                };
                let (cl, ch) = match axis {
                    0 => (a.min.y.max(b.min.y), a.max.y.min(b.max.y)),
                    _ => (a.min.x.max(b.min.x), a.max.x.min(b.max.x)),
                };
                let (lo, hi) = if ah <= bl { (ah, bl) } else { (bh, al) };
                if cl < ch && lo < hi {
                    out.push(FixedGap {
                        axis,
                        lo,
                        hi,
                        across_lo: cl,
                        across_hi: ch,
                    });
                }
            }
        }
    }
    out
}

/// The points that line box `b` up with a gap it fits through ([`fixed_gaps`], with [`crate::PUSH_GAP_M`] to
/// spare on either side and at most [`LINE_UP_SLACK_M`] more): its centre moved sideways onto the gap's
/// middle line, on the 0.05 m grid, when it stands off that line and outside the gap. A box that is to go
/// through a gap a little wider than itself must be in line with it first: the other targets line it up
/// only by chance (a stair box 1.5 cm off a 1.0 m gap's reach, `l1-s2026-024`).
fn lined_up(b: &crate::ModelObject, gaps: &[FixedGap]) -> Vec<Vec2> {
    let c = b.center();
    let size = b.footprint.size();
    let mut out: Vec<Vec2> = Vec::new();
    for g in gaps {
        let (width, along, across, across_c) = match g.axis {
            0 => (size.x, c.x, size.y, c.y),
            _ => (size.y, c.y, size.x, c.x),
        };
        let free = g.hi - g.lo;
        if free < width + 2.0 * crate::PUSH_GAP_M || free > width + LINE_UP_SLACK_M {
            continue;
        }
        // already in the gap's span across: it is in the gap, or beyond it
        if across_c + across / 2.0 > g.across_lo && across_c - across / 2.0 < g.across_hi {
            continue;
        }
        let middle = snap((g.lo + g.hi) / 2.0);
        if (middle - along).abs() < TARGET_GRID_M / 2.0 {
            continue;
        }
        let p = match g.axis {
            0 => Vec2::new(middle, snap(c.y)),
            _ => Vec2::new(snap(c.x), middle),
        };
        if !out.contains(&p) {
            out.push(p);
        }
    }
    out
}

/// The finite action set of the search in the model's current state, in a fixed order: walks beside every
/// side of every climbable object, pushes (see [`shortest_plans`]), climbs onto every box and platform.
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

/// The model's objects with one box possibly moved: the state a push would leave, without building it.
struct Hypothesis<'a> {
    model: &'a SceneModel,
    moved: Option<(usize, Rect)>,
}

impl Hypothesis<'_> {
    fn footprint(&self, k: usize) -> Option<Rect> {
        match self.moved {
            Some((mk, r)) if mk == k => Some(r),
            _ => self.model.objects.get(k).map(|o| o.footprint),
        }
    }
}

/// Climb chains (object indices) that take the robot at `here`, on `level`, standing on `on`, to the goal
/// in at most `max` climbs; stops after `limit` chains.
#[allow(clippy::too_many_arguments)]
fn chains(
    h: &Hypothesis<'_>,
    goal: usize,
    here: Vec2,
    level: f64,
    on: Option<usize>,
    max: usize,
    prefix: &mut Vec<usize>,
    out: &mut Vec<Vec<usize>>,
    limit: usize,
) {
    let mut walk = ChainWalk {
        h,
        goal,
        limit,
        prefix,
        out,
        dead: vec![0usize; h.model.objects.len()],
        near: None,
    };
    walk.from(here, level, on, max);
}

/// Which objects a climb can reach at all, in one model's objects (see [`ChainWalk::from`]): `first`, the
/// climbable objects whose rise from `level` and whose top pass the climb rule wherever the robot stands,
/// by the west edge of their footprint (`first_x`, the same order); `near[k]`, the climbable objects within
/// the robot's reach of the middle of object `k`'s top. With one box moved ([`Hypothesis`]), what concerns
/// that box is not taken from here.
struct ClimbReach {
    first: Vec<usize>,
    first_x: Vec<f64>,
    /// The widest footprint of `first` along x, metres.
    first_w: f64,
    near: Vec<Vec<usize>>,
}

impl ClimbReach {
    fn new(m: &SceneModel, level: f64) -> Self {
        let spec = &m.robot_spec;
        let climbable: Vec<usize> = (0..m.objects.len())
            .filter(|&k| m.objects[k].is_climbable())
            .collect();
        let mut first: Vec<usize> = climbable
            .iter()
            .copied()
            .filter(|&k| {
                let o = &m.objects[k];
                climb_rule(
                    spec,
                    o.kind,
                    &o.footprint,
                    o.top_m(),
                    o.footprint.center(),
                    level,
                    false,
                )
                .is_none()
            })
            .collect();
        let west = |k: usize| {
            m.objects
                .get(k)
                .map_or(f64::INFINITY, |o| o.footprint.min.x)
        };
        first.sort_by(|&a, &b| west(a).total_cmp(&west(b)).then(a.cmp(&b)));
        let first_x: Vec<f64> = first.iter().map(|&k| west(k)).collect();
        let first_w = first
            .iter()
            .filter_map(|&k| m.objects.get(k))
            .map(|o| o.footprint.size().x)
            .fold(0.0, f64::max);
        let near = m
            .objects
            .iter()
            .map(|o| {
                let c = o.footprint.center();
                climbable
                    .iter()
                    .copied()
                    .filter(|&j| m.objects[j].footprint.distance_to_point(c) <= spec.reach_m)
                    .collect()
            })
            .collect();
        Self {
            first,
            first_x,
            first_w,
            near,
        }
    }

    /// The objects of `first` whose footprint may be within `reach_m` of `here` (by their extent along x;
    /// the climb rule judges the rest).
    fn first_near(&self, here: Vec2, reach_m: f64) -> &[usize] {
        let lo = here.x - reach_m - self.first_w - 1e-6;
        let hi = here.x + reach_m + 1e-6;
        let a = self.first_x.partition_point(|&x| x < lo);
        let b = self.first_x.partition_point(|&x| x <= hi).max(a);
        self.first.get(a..b).unwrap_or(&[])
    }
}

/// Whether [`chain_exists`] from the ground at any of `ends` (on the level `reach` was made for), looking
/// only at the objects `reach` leaves (and the moved box), and with one memory of the dead ends for all of
/// them (what follows a climb onto an object does not depend on where the robot stood before it): the
/// same answer, without a scan of every object per climb nor the same dead ends searched again per end.
fn chain_exists_from_any(
    h: &Hypothesis<'_>,
    reach: &ClimbReach,
    goal: usize,
    ends: &[Vec2],
    level: f64,
    max: usize,
) -> bool {
    let mut out = Vec::new();
    let mut walk = ChainWalk {
        h,
        goal,
        limit: 1,
        prefix: &mut Vec::new(),
        out: &mut out,
        dead: vec![0usize; h.model.objects.len()],
        near: Some(reach),
    };
    ends.iter().any(|e| {
        walk.from(*e, level, None, max);
        !walk.out.is_empty()
    })
}

/// The depth-first walk of [`chains`], with `dead[k] = m + 1` once standing on object `k` with `m` climbs
/// left is known to lead to no chain (what follows a climb onto `k` depends on `k` alone, not on the way
/// there): such a state is not searched again, which keeps a field of many low boxes from making the search
/// exponential. Exact: a skipped state has no chain to contribute. With `near`, only the objects it
/// leaves are tried (the others would fail the climb rule), in another order: for a yes-or-no answer.
struct ChainWalk<'h, 'm, 'o> {
    h: &'h Hypothesis<'m>,
    goal: usize,
    limit: usize,
    prefix: &'o mut Vec<usize>,
    out: &'o mut Vec<Vec<usize>>,
    dead: Vec<usize>,
    near: Option<&'h ClimbReach>,
}

impl ChainWalk<'_, '_, '_> {
    fn from(&mut self, here: Vec2, level: f64, on: Option<usize>, max: usize) {
        if on == Some(self.goal) {
            self.out.push(self.prefix.clone());
            return;
        }
        if max == 0 || self.out.len() >= self.limit {
            return;
        }
        let h = self.h;
        let spec = &h.model.robot_spec;
        // Each climb rises at most the climb limit: a goal higher than `max` of them is out of reach.
        if h.model
            .objects
            .get(self.goal)
            .is_some_and(|g| g.top_m() - level > max as f64 * (spec.max_climb_m + 1e-9) + 1e-9)
        {
            return;
        }
        let moved = h.moved.map(|(k, _)| k);
        let near = self.near;
        let listed: Option<&[usize]> = match (near, on) {
            (Some(r), None) => Some(r.first_near(here, spec.reach_m)),
            (Some(r), Some(k)) if Some(k) != moved => r.near.get(k).map(Vec::as_slice),
            _ => None,
        };
        match listed {
            // From the ground: the moved box is judged where it stands now, whether or not its old place
            // was near.
            Some(list) if on.is_none() => {
                for &k in list {
                    if Some(k) != moved {
                        self.try_climb(k, here, level, on, max);
                    }
                }
                if let Some(b) = moved {
                    self.try_climb(b, here, level, on, max);
                }
            }
            Some(list) => {
                for &k in list {
                    self.try_climb(k, here, level, on, max);
                }
                if let Some(b) = moved
                    && !list.contains(&b)
                {
                    self.try_climb(b, here, level, on, max);
                }
            }
            None => {
                for k in 0..h.model.objects.len() {
                    self.try_climb(k, here, level, on, max);
                }
            }
        }
    }

    /// One climb of [`Self::from`]: onto object `k`, if the climb rule allows it, and on from there.
    fn try_climb(&mut self, k: usize, here: Vec2, level: f64, on: Option<usize>, max: usize) {
        let h = self.h;
        let Some(o) = h.model.objects.get(k) else {
            return;
        };
        if !o.is_climbable() || self.out.len() >= self.limit {
            return;
        }
        if self.dead.get(k).is_some_and(|&d| d >= max) {
            return; // max - 1 climbs left from k: known to lead nowhere
        }
        let Some(fp) = h.footprint(k) else { return };
        let top = o.top_m();
        if climb_rule(
            &h.model.robot_spec,
            o.kind,
            &fp,
            top,
            here,
            level,
            on == Some(k),
        )
        .is_none()
        {
            let before = self.out.len();
            self.prefix.push(k);
            self.from(fp.center(), top, Some(k), max - 1);
            self.prefix.pop();
            if self.out.len() == before
                && let Some(d) = self.dead.get_mut(k)
            {
                *d = (*d).max(max);
            }
        }
    }
}

fn chain_exists(
    h: &Hypothesis<'_>,
    goal: usize,
    here: Vec2,
    level: f64,
    on: Option<usize>,
    max: usize,
) -> bool {
    let mut out = Vec::new();
    chains(h, goal, here, level, on, max, &mut Vec::new(), &mut out, 1);
    !out.is_empty()
}

fn climbs(m: &SceneModel, chain: &[usize]) -> Vec<Primitive> {
    chain
        .iter()
        .filter_map(|&k| m.objects.get(k))
        .map(|o| Primitive::climb_onto(o.id.clone()))
        .collect()
}

/// Every way (up to `limit`) to finish from this state in at most `r` primitives without pushing:
/// `[walk_to beside(X)] climb_onto X ... climb_onto goal`, with its cost.
fn finishes(
    ev: &mut StateCheck<'_, '_, '_>,
    meter: &mut Meter,
    m: &SceneModel,
    goal: usize,
    r: usize,
    limit: usize,
) -> Vec<(Vec<Primitive>, f64)> {
    let mut out = Vec::new();
    let h = Hypothesis {
        model: m,
        moved: None,
    };
    let here = m.robot.position_m.xy();
    let level = m.robot.position_m.z;
    let on = m.robot.standing_on.as_ref().and_then(|id| m.index_of(id));
    if m.robot.standing_on.is_some() && on.is_none() {
        return out;
    }
    let mut found = Vec::new();
    chains(
        &h,
        goal,
        here,
        level,
        on,
        r,
        &mut Vec::new(),
        &mut found,
        limit,
    );
    for c in &found {
        out.push((climbs(m, c), c.len() as f64 * CLIMB_DURATION_S));
    }
    if on.is_some() || r < 2 {
        return out;
    }
    let spec = &m.robot_spec;
    for (k, o) in m.objects.iter().enumerate() {
        if !o.is_climbable() || out.len() >= limit {
            continue;
        }
        let fp = o.footprint;
        // climbable from right here: walking first is only a longer variant
        if climb_rule(spec, o.kind, &fp, o.top_m(), here, level, false).is_none() {
            continue;
        }
        // from beside it (distance 0 stands for "beside"), and onwards to the goal
        if climb_rule(spec, o.kind, &fp, o.top_m(), fp.center(), level, false).is_some()
            || !chain_exists(&h, goal, fp.center(), o.top_m(), Some(k), r - 2)
        {
            continue;
        }
        for side in Side::ALL {
            let walk = Primitive::walk_to(Target::beside(o.id.clone(), side));
            if !meter.tick() {
                return out;
            }
            let Ok(w) = ev.evaluate(&walk) else { continue };
            let at = w.robot.position_m.xy();
            if climb_rule(spec, o.kind, &fp, o.top_m(), at, level, false).is_some() {
                continue;
            }
            let mut rest = Vec::new();
            chains(
                &h,
                goal,
                fp.center(),
                o.top_m(),
                Some(k),
                r - 2,
                &mut Vec::new(),
                &mut rest,
                limit,
            );
            for c in rest {
                let mut prims = vec![walk.clone(), Primitive::climb_onto(o.id.clone())];
                prims.extend(climbs(m, &c));
                out.push((
                    prims,
                    w.duration_s + (1 + c.len()) as f64 * CLIMB_DURATION_S,
                ));
            }
        }
    }
    out
}

/// A state reached by one push.
#[derive(Clone)]
struct Child {
    model: SceneModel,
    key: Vec<i64>,
    step: Primitive,
    duration_s: f64,
}

/// The pushes from a state. With `climbs_only = Some(r)`, only those after which the robot could climb to
/// the goal in at most `r` climbs without walking (the last layer of a bound).
/// `None` when the meter ran out before every push was evaluated.
fn push_children(
    ev: &mut StateCheck<'_, '_, '_>,
    meter: &mut Meter,
    m: &SceneModel,
    goal: usize,
    climbs_only: Option<usize>,
) -> Option<Vec<Child>> {
    let mut cands = Vec::new();
    push_candidates(m, &mut cands);
    let level = m.robot.position_m.z;
    // Which objects a chain from where a push leaves the robot can climb, found once for every push.
    let reach = climbs_only.map(|_| ClimbReach::new(m, level));
    let mut out = Vec::new();
    for p in cands {
        if let (Some(r), Primitive::PushTo { object, target }) = (climbs_only, &p) {
            // the climb-chain check of a last-layer push is work too: one evaluation
            if !meter.tick() {
                return None;
            }
            let Some(bi) = m.index_of(object) else {
                continue;
            };
            let Ok(to) = m.resolve_target(target, Some(object)) else {
                continue;
            };
            let Some(size) = m.objects.get(bi).map(|o| o.footprint.size()) else {
                continue;
            };
            let h = Hypothesis {
                model: m,
                moved: Some((bi, Rect::from_center(to, size.x, size.y))),
            };
            let Some(reach) = reach.as_ref() else {
                continue;
            };
            let ends = m.push_end_candidates(bi, to);
            if !chain_exists_from_any(&h, reach, goal, &ends, level, r) {
                continue;
            }
        }
        if !meter.tick() {
            return None;
        }
        let Ok(e) = ev.evaluate(&p) else { continue };
        if e.duration_s <= 0.0 {
            continue;
        }
        let mut model = m.clone();
        model.apply_effect(&e);
        let key = state_key(&model);
        out.push(Child {
            model,
            key,
            step: p,
            duration_s: e.duration_s,
        });
    }
    Some(out)
}

struct Node {
    model: SceneModel,
    parent: Option<usize>,
    step: Option<Primitive>,
    cost_s: f64,
    depth: usize,
}

/// What one bounded run needs across bounds.
struct Search<'a> {
    goal: usize,
    min_finish: usize,
    limits: &'a SearchLimits,
    grid: std::rc::Rc<crate::grid::AreaGrid>,
    memo: WalkMemo,
    /// Every push from a state, by state key (shared: a child's model is cloned only when it becomes a
    /// node of this bound's run).
    expansions: HashMap<Vec<i64>, Rc<Vec<Child>>>,
    expanded: usize,
    /// `expanded` may not exceed this.
    budget: usize,
    meter: Meter,
}

impl Search<'_> {
    /// All plans of at most `bound` primitives; `None` when the expansion budget ran out first (with the
    /// plans found so far).
    fn bounded(&mut self, root: &SceneModel, bound: usize) -> (Vec<Plan>, bool) {
        let limit = self.limits.max_plans.saturating_mul(4).max(8);
        let mut nodes = vec![Node {
            model: root.clone(),
            parent: None,
            step: None,
            cost_s: 0.0,
            depth: 0,
        }];
        // state key -> node index
        let mut seen: HashMap<Vec<i64>, usize> = HashMap::new();
        seen.insert(state_key(root), 0);
        let mut layer = vec![0usize];
        let mut found: Vec<(usize, Vec<Primitive>, f64)> = Vec::new();
        let mut within_budget = true;
        let mut depth = 0usize;
        'layers: while !layer.is_empty() && depth + self.min_finish <= bound {
            let mut next = Vec::new();
            for &idx in &layer {
                if self.expanded >= self.budget || self.meter.stopped.is_some() {
                    within_budget = false;
                    break 'layers;
                }
                self.expanded += 1;
                let Some(node) = nodes.get(idx) else { continue };
                let mut ev = StateCheck::for_search(&node.model, &self.grid, &mut self.memo);
                let meter = &mut self.meter;
                for (prims, cost) in
                    finishes(&mut ev, meter, &node.model, self.goal, bound - depth, limit)
                {
                    found.push((idx, prims, cost));
                }
                if meter.stopped.is_some() {
                    within_budget = false;
                    break 'layers;
                }
                if node.model.robot.standing_on.is_some() || depth + 1 + self.min_finish > bound {
                    continue;
                }
                let r_child = bound - depth - 1;
                let key = state_key(&node.model);
                let children = if let Some(all) = self.expansions.get(&key) {
                    Some(Rc::clone(all))
                } else if r_child > self.min_finish {
                    let all =
                        push_children(&mut ev, meter, &node.model, self.goal, None).map(Rc::new);
                    if let Some(all) = &all {
                        self.expansions.insert(key, Rc::clone(all));
                    }
                    all
                } else {
                    push_children(&mut ev, meter, &node.model, self.goal, Some(r_child))
                        .map(Rc::new)
                };
                let Some(children) = children else {
                    within_budget = false;
                    break 'layers;
                };
                let (cost_s, parent_depth) = (node.cost_s, node.depth);
                // Children this run alone holds (the last layer's) are moved into nodes; those the memo
                // shares are cloned only when they become or replace a node.
                let shared;
                let children: Box<dyn Iterator<Item = Cow<'_, Child>>> =
                    match Rc::try_unwrap(children) {
                        Ok(own) => Box::new(own.into_iter().map(Cow::Owned)),
                        Err(all) => {
                            shared = all;
                            Box::new(shared.iter().map(Cow::Borrowed))
                        }
                    };
                for c in children {
                    let child_cost = cost_s + c.duration_s;
                    match seen.get(&c.key).copied() {
                        None => {
                            let c = c.into_owned();
                            seen.insert(c.key, nodes.len());
                            nodes.push(Node {
                                model: c.model,
                                parent: Some(idx),
                                step: Some(c.step),
                                cost_s: child_cost,
                                depth: parent_depth + 1,
                            });
                            next.push(nodes.len() - 1);
                        }
                        // the same state again in the next layer (not expanded yet): keep the cheaper way
                        Some(k) => {
                            if let Some(n) = nodes.get_mut(k)
                                && n.depth == parent_depth + 1
                                && child_cost < n.cost_s - 1e-9
                            {
                                let c = c.into_owned();
                                n.model = c.model;
                                n.parent = Some(idx);
                                n.step = Some(c.step);
                                n.cost_s = child_cost;
                            }
                        }
                    }
                }
            }
            layer = next;
            depth += 1;
        }
        let mut plans = Vec::with_capacity(found.len());
        for (idx, finish, cost) in found {
            let Some(node) = nodes.get(idx) else { continue };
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
        (plans, within_budget)
    }
}

/// A relaxation that proves infeasibility when the robot can never get near enough to the goal, whatever it
/// pushes: the robot's ground positions all lie in `R`, the free space of the start with every pushable box
/// removed (removing obstacles only adds room); a box can be pushed only if `R` comes within an approach
/// distance of it, and a pushed box's centre then stays within an approach distance of `R`. On that
/// over-approximation of where every object can be, it looks for a climb chain (tops within one climb of
/// each other, footprints within reach) from `R` to the goal; none means no plan at all. Distances to `R`
/// get a slack of 0.3 m for the grid's discretisation.
fn relaxed_unreachable(model: &SceneModel, grid: &crate::grid::AreaGrid, goal: usize) -> bool {
    const SLACK_M: f64 = 0.3;
    if model.robot.standing_on.is_some() {
        return false;
    }
    let spec = &model.robot_spec;
    let r = spec.clearance_radius_m();
    let fixed_obstacles: Vec<Rect> = model
        .objects
        .iter()
        .filter(|o| !o.is_pushable())
        .map(|o| o.footprint.inflate(r))
        .collect();
    let occ = crate::grid::Occupancy::new(grid, fixed_obstacles);
    let region = occ.reachable_centres(model.robot.position_m.xy());
    if region.is_empty() {
        return false; // let the search say what it finds
    }
    let to_region = |rect: &Rect| {
        region
            .iter()
            .map(|q| rect.distance_to_point(*q))
            .fold(f64::INFINITY, f64::min)
    };
    struct Relaxed {
        climbable: bool,
        mobile: bool,
        /// how far a pushed centre can be from the region, plus half the footprint's diagonal
        spread_m: f64,
        to_region_m: f64,
    }
    let objs: Vec<Relaxed> = model
        .objects
        .iter()
        .map(|o| {
            let s = o.footprint.size();
            let to_region_m = to_region(&o.footprint);
            let mobile = o.is_pushable()
                && to_region_m <= r * std::f64::consts::SQRT_2 + crate::BESIDE_MARGIN_M + SLACK_M;
            let approach = (s.x / 2.0 + r).hypot(s.y / 2.0 + r) + crate::BESIDE_MARGIN_M;
            Relaxed {
                climbable: o.is_climbable() && s.x >= spec.width_m && s.y >= spec.width_m,
                mobile,
                spread_m: approach + (s.x / 2.0).hypot(s.y / 2.0),
                to_region_m,
            }
        })
        .collect();
    let level = model.robot.position_m.z;
    let step_ok = |from_top: f64, to_top: f64| {
        let rise = to_top - from_top;
        rise > 0.0 && rise <= spec.max_climb_m + 1e-9
    };
    // objects the robot may stand on, grown from the ground
    let n = model.objects.len();
    let mut on = vec![false; n];
    let mut frontier: Vec<usize> = Vec::new();
    for (k, (o, x)) in model.objects.iter().zip(&objs).enumerate() {
        if x.climbable
            && step_ok(level, o.top_m())
            && (x.mobile || x.to_region_m <= spec.reach_m + SLACK_M)
        {
            on[k] = true;
            frontier.push(k);
        }
    }
    while let Some(a) = frontier.pop() {
        let (Some(oa), Some(xa)) = (model.objects.get(a), objs.get(a)) else {
            continue;
        };
        for (b, (ob, xb)) in model.objects.iter().zip(&objs).enumerate() {
            if on[b] || !xb.climbable || !step_ok(oa.top_m(), ob.top_m()) {
                continue;
            }
            let near = match (xa.mobile, xb.mobile) {
                (true, true) => true,
                (false, false) => oa.footprint.gap(&ob.footprint) <= spec.reach_m,
                (true, false) => xb.to_region_m <= spec.reach_m + xa.spread_m + SLACK_M,
                (false, true) => xa.to_region_m <= spec.reach_m + xb.spread_m + SLACK_M,
            } || oa.footprint.gap(&ob.footprint) <= spec.reach_m;
            if near {
                on[b] = true;
                frontier.push(b);
            }
        }
    }
    !on.get(goal).copied().unwrap_or(false)
}

/// Whether some chain of object tops, each at most one climb above the last, leads from the robot's level to
/// the goal's top (positions ignored): a cheap proof of infeasibility when it fails.
fn heights_allow(model: &SceneModel, goal: &ObjectId) -> bool {
    let Some(g) = model.object(goal) else {
        return false;
    };
    let max = model.robot_spec.max_climb_m + 1e-9;
    let w = model.robot_spec.width_m;
    let mut tops: Vec<f64> = model
        .objects
        .iter()
        .filter(|o| o.is_climbable() && o.footprint.size().x >= w && o.footprint.size().y >= w)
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

fn sorted(plans: Vec<Plan>, max_plans: usize) -> Vec<Plan> {
    let mut keyed: Vec<(String, Plan)> = plans.into_iter().map(|p| (p.key(), p)).collect();
    keyed.sort_by(|a, b| {
        a.1.len()
            .cmp(&b.1.len())
            .then(a.1.cost_s.total_cmp(&b.1.cost_s))
            .then(a.0.cmp(&b.0))
    });
    keyed.dedup_by(|a, b| a.0 == b.0);
    keyed.into_iter().take(max_plans).map(|(_, p)| p).collect()
}

/// The shortest plans (fewest primitives, then least time) that bring the robot onto `goal` in the model,
/// within `limits`.
///
/// # Candidate set
///
/// The search composes primitives from a finite set built for each state ([`candidate_primitives`]):
///
/// * `walk_to beside(X, S)` for every climbable object X (box or platform) and side S;
/// * `push_to B -> beside(O, S)` for every movable box B on the robot's level, every other box or platform O
///   and side S; and `push_to B -> point` for eight "clear the way" points: B's centre shifted along ±x by one
///   and two footprint widths and along ±y by one and two footprint depths, snapped to the 0.05 m grid; and
///   the points that line B up with a gap between two objects no push moves (walls, platforms, immovable
///   boxes) that B fits through: B moved sideways onto the gap's middle line (a box that must go through a
///   gap a little wider than itself has to be in line with it first);
/// * `climb_onto X` for every box and platform.
///
/// Walls are never targets: nothing is pushed beside a wall and the robot never walks beside one.
///
/// # Shape of the plans
///
/// Every returned plan has the form `push_to* walk_to? climb_onto+`. No shorter plan exists outside that form:
/// a push walks to its own approach point (so a walk before a push is never needed), a walk is only useful
/// right before the first climb, climbing down is not a skill (so nothing but climbs follows a climb), and
/// walking on top of an object is not needed by the candidate set. A walk is used only when the robot is not
/// already beside the object it climbs first.
///
/// The search deepens a bound on the plan length (iterative deepening from ⌈goal height / max climb⌉, the
/// fewest climbs any plan needs, up to [`SearchLimits::max_len`]). Within one bound it runs a breadth-first
/// search over push sequences with state deduplication (robot position and level, box positions, rounded to
/// 1 mm; of two ways into a state within one layer the cheaper is kept), and closes every state
/// analytically: every climb chain (a DAG, since every climb goes up) from where the robot stands, or after
/// one walk beside the first object of the chain. Pruning that keeps the
/// result exact: a walk is tried only towards an object from whose top a climb chain reaches the goal; the
/// pushes of the last layer of a bound (after which only climbs fit) are tried only when the robot's
/// predicted end behind the box starts a climb chain to the goal; a state's pushes are computed once and
/// reused by deeper bounds; the walks re-approaching a box in an L-shaped push are memoised by
/// configuration. The first bound with a plan gives the shortest length; with a positive
/// [`SearchLimits::slack_len`] one more run collects plans up to that many primitives longer. Before
/// searching, a height check proves infeasibility at once when no chain of object heights leads from the
/// robot's level to the goal's top; and when the two cheapest bounds found nothing, a relaxation (every
/// pushable box removed from the free space, pushed boxes anywhere near the robot's region) proves it when
/// the robot can never get a climb chain near the goal, whatever it pushes (a robot shut in, corridors
/// closed by immovable boxes).
///
/// Plans are sorted by (length, cost in seconds, primitive keys); `complete` says the search was not cut by
/// [`SearchLimits::max_expansions`], which makes the first plan a proven shortest one within the candidate
/// set and an empty list a proof that no plan of at most `max_len` primitives exists in it.
///
/// An unknown goal gives no plan (complete: the model holds none); a goal already reached, one empty plan.
///
/// ```
/// use arbornav_core::*;
/// use arbornav_rules::*;
///
/// // A 0.18 m box west of a 0.40 m platform: push it beside the platform, climb it, climb the platform.
/// let robot = RobotState { position_m: Vec3::new(1.0, 1.0, 0.0), yaw_rad: 0.0, standing_on: None };
/// let objects = vec![
///     ModelObject::new_box("red_box", Vec2::new(2.5, 3.5), Vec3::new(0.6, 0.6, 0.18), true),
///     ModelObject::new_platform("platform", Vec2::new(6.0, 2.5), Vec3::new(2.0, 2.0, 0.40)),
/// ];
/// let bounds = Rect { min: Vec2::new(0.0, 0.0), max: Vec2::new(8.0, 5.0) };
/// let mut model = SceneModel::new(Vec::new(), bounds, RobotSpec::default(), robot, objects);
/// let goal = ObjectId::new("platform");
/// assert_eq!(model.check(&Primitive::climb_onto("platform")).unwrap_err().reason, FailureReason::NotBeside);
///
/// let result = shortest_plans(&model, &goal, &SearchLimits::default());
/// assert!(result.complete);
/// let best = &result.plans[0];
/// assert_eq!(best.len(), 3);
/// for p in &best.primitives {
///     model.apply(p).unwrap();
/// }
/// assert!(model.goal_reached(&goal));
/// ```
pub fn shortest_plans(model: &SceneModel, goal: &ObjectId, limits: &SearchLimits) -> SearchResult {
    shortest_plans_within(model, goal, limits, &SearchBudget::default())
}

/// [`shortest_plans`] with a [`SearchBudget`] on top of the limits: when the budget runs out the result is
/// not `complete`, says why in [`SearchResult::stopped`] and carries a proven
/// [`SearchResult::lower_bound`] and the plans found so far (valid, but not proven cheapest). With the
/// default (unbounded) budget it is exactly [`shortest_plans`].
///
/// ```
/// use arbornav_core::*;
/// use arbornav_rules::*;
///
/// let robot = RobotState { position_m: Vec3::new(1.0, 1.0, 0.0), yaw_rad: 0.0, standing_on: None };
/// let objects = vec![
///     ModelObject::new_box("red_box", Vec2::new(2.5, 3.5), Vec3::new(0.6, 0.6, 0.18), true),
///     ModelObject::new_platform("platform", Vec2::new(6.0, 2.5), Vec3::new(2.0, 2.0, 0.40)),
/// ];
/// let bounds = Rect { min: Vec2::new(0.0, 0.0), max: Vec2::new(8.0, 5.0) };
/// let model = SceneModel::new(Vec::new(), bounds, RobotSpec::default(), robot, objects);
/// let goal = ObjectId::new("platform");
/// // One evaluation is not enough to find the three-primitive plan: unproven, with a lower bound.
/// let tight = SearchBudget { max_evaluations: Some(1), time_limit: None };
/// let r = shortest_plans_within(&model, &goal, &SearchLimits::default(), &tight);
/// assert!(!r.complete && r.plans.is_empty());
/// assert_eq!(r.stopped, Some(SearchStop::Evaluations));
/// // Two primitives were searched in full (no plan: the box is not beside the platform), three were not.
/// assert_eq!(r.lower_bound, 3);
/// ```
pub fn shortest_plans_within(
    model: &SceneModel,
    goal: &ObjectId,
    limits: &SearchLimits,
    budget: &SearchBudget,
) -> SearchResult {
    let mut result = SearchResult {
        plans: Vec::new(),
        complete: true,
        expanded: 0,
        evaluations: 0,
        lower_bound: limits.max_len.saturating_add(1),
        stopped: None,
    };
    if model.goal_reached(goal) {
        result.plans.push(Plan {
            primitives: Vec::new(),
            cost_s: 0.0,
        });
        result.lower_bound = 0;
        return result;
    }
    if limits.max_len == 0 || limits.max_plans == 0 || !heights_allow(model, goal) {
        return result;
    }
    let (Some(goal_idx), Some(goal_obj)) = (model.index_of(goal), model.object(goal)) else {
        return result;
    };
    let climb = model.robot_spec.max_climb_m.max(1e-3);
    let rise = goal_obj.top_m() - model.robot.position_m.z;
    let min_finish = ((rise / climb) - 1e-9).ceil().max(1.0) as usize;
    let mut search = Search {
        goal: goal_idx,
        min_finish,
        limits,
        grid: model.area_grid(),
        memo: WalkMemo::new(),
        expansions: HashMap::new(),
        expanded: 0,
        budget: limits.max_expansions,
        meter: Meter::new(budget),
    };
    for bound in min_finish..=limits.max_len {
        // once the cheap bounds found nothing, try to prove that nothing exists at all
        if bound == min_finish + 2 && relaxed_unreachable(model, &search.grid, goal_idx) {
            break;
        }
        let (plans, ok) = search.bounded(model, bound);
        if !ok {
            // out of budget: what was found is valid but not proven shortest; every shorter bound was
            // searched in full
            result.complete = false;
            result.lower_bound = bound;
            result.stopped = Some(search.meter.stopped.unwrap_or(SearchStop::Expansions));
            result.plans = sorted(plans, limits.max_plans);
            break;
        }
        if plans.is_empty() {
            continue;
        }
        let mut plans = sorted(plans, limits.max_plans);
        let wider = (bound + limits.slack_len).min(limits.max_len);
        // Near-best plans: only when the shortest ones do not fill `max_plans` already (longer plans sort
        // after them), and on a budget of its own so that alternatives never cost more than a few times
        // the proof of the shortest length.
        if wider > bound && plans.len() < limits.max_plans {
            let used = search.expanded;
            search.budget = limits.max_expansions.min(used + used.max(100) * 2);
            let (more, _) = search.bounded(model, wider);
            plans.extend(more);
            plans = sorted(plans, limits.max_plans);
        }
        result.lower_bound = plans.first().map_or(bound, Plan::len);
        result.plans = plans;
        break;
    }
    result.expanded = search.expanded;
    result.evaluations = search.meter.evaluations;
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ModelObject;
    use arbornav_core::{RobotSpec, RobotState, Vec3};

    /// A tiny deterministic generator (no rand in core).
    struct Lcg(u64);
    impl Lcg {
        fn unit(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, a: f64, b: f64) -> f64 {
            a + (b - a) * self.unit()
        }
    }

    fn random_scene(g: &mut Lcg) -> SceneModel {
        let mut objects = vec![ModelObject::new_platform(
            "platform",
            Vec2::new(g.range(5.5, 7.0), g.range(1.5, 4.5)),
            Vec3::new(2.0, 2.0, 0.40),
        )];
        // a wall across the room with a gap somewhere, sometimes closed by an immovable box
        let gap_y = g.range(1.0, 5.0);
        objects.push(ModelObject::new_wall(
            "wall_s",
            Rect {
                min: Vec2::new(3.0, 0.0),
                max: Vec2::new(3.3, gap_y - 0.4),
            },
            1.0,
        ));
        objects.push(ModelObject::new_wall(
            "wall_n",
            Rect {
                min: Vec2::new(3.0, gap_y + 0.4),
                max: Vec2::new(3.3, 6.0),
            },
            1.0,
        ));
        for k in 0..(g.unit() * 4.0) as usize {
            let (x, y) = if g.unit() < 0.3 {
                (3.15, gap_y)
            } else {
                (g.range(0.5, 7.5), g.range(0.5, 5.5))
            };
            let movable = g.unit() < 0.7;
            let h = [0.18, 0.20, 0.21, 0.30][(g.unit() * 4.0) as usize % 4];
            objects.push(ModelObject::new_box(
                format!("box_{k}"),
                Vec2::new(x, y),
                Vec3::new(0.6, 0.6, h),
                movable,
            ));
        }
        let area = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(8.0, 0.0),
            Vec2::new(8.0, 6.0),
            Vec2::new(0.0, 6.0),
        ];
        let robot = RobotState {
            position_m: Vec3::new(g.range(0.4, 2.5), g.range(0.4, 5.6), 0.0),
            yaw_rad: 0.0,
            standing_on: None,
        };
        SceneModel::new(
            area,
            Rect {
                min: Vec2::new(0.0, 0.0),
                max: Vec2::new(8.0, 6.0),
            },
            RobotSpec::default(),
            robot,
            objects,
        )
    }

    /// `ClimbReach::first_near` leaves out only objects out of reach: every object of `first` within the
    /// robot's reach of a point is among those it returns, on random scenes and points (also outside the
    /// area), and it returns fewer than all of them somewhere.
    #[test]
    fn the_first_climbs_near_a_point_hold_every_object_within_reach() {
        let mut g = Lcg(11);
        let mut pruned = 0usize;
        for _ in 0..60 {
            let m = random_scene(&mut g);
            let reach = ClimbReach::new(&m, 0.0);
            let r = m.robot_spec.reach_m;
            for _ in 0..40 {
                let here = Vec2::new(g.range(-1.0, 9.0), g.range(-1.0, 7.0));
                let near = reach.first_near(here, r);
                for &k in &reach.first {
                    let d = m.objects[k].footprint.distance_to_point(here);
                    assert!(
                        d > r || near.contains(&k),
                        "object {k} at {d:.3} m of {here:?} is within reach but was left out"
                    );
                }
                pruned += reach.first.len() - near.len();
            }
        }
        assert!(pruned > 0, "the index should leave out far objects");
    }

    #[test]
    fn the_relaxation_never_rules_out_a_scene_with_a_plan() {
        let mut g = Lcg(7);
        let goal = ObjectId::new("platform");
        let (mut proofs, mut solved) = (0, 0);
        for _ in 0..60 {
            let m = random_scene(&mut g);
            let Some(goal_idx) = m.index_of(&goal) else {
                continue;
            };
            let grid = m.area_grid();
            let limits = SearchLimits {
                max_len: 6,
                max_plans: 1,
                max_expansions: 400,
                slack_len: 0,
            };
            let mut search = Search {
                goal: goal_idx,
                min_finish: 2,
                limits: &limits,
                grid: grid.clone(),
                memo: WalkMemo::new(),
                expansions: HashMap::new(),
                expanded: 0,
                budget: limits.max_expansions,
                meter: Meter::new(&SearchBudget::default()),
            };
            let found = (2..=6).any(|b| !search.bounded(&m, b).0.is_empty());
            let ruled_out = relaxed_unreachable(&m, &grid, goal_idx);
            assert!(
                !(found && ruled_out),
                "the relaxation ruled out a solvable scene: {m}"
            );
            proofs += usize::from(ruled_out);
            solved += usize::from(found);
        }
        assert!(
            proofs > 0 && solved > 0,
            "the sample should hold both kinds: {proofs} proofs, {solved} solved"
        );
    }
}
