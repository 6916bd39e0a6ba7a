//! The skill-feasibility rules of the perfect-controller world: [`SceneModel`] (the rules are documented
//! there, where rustdoc shows them).
//!
//! It stays one file (about 1,300 lines): the walk, push and climb rules are one contract read and
//! changed together, and they share the model's private helpers (the occupancy of the level, the push
//! routes that a walk's and a climb's checks also consult, the blocker lists); the walking grid is apart,
//! in `grid.rs`.

use crate::grid::{AreaGrid, Field, Occupancy, TOUCH_EPS_M, point_in_area, segment_hits_rect};
use arbornav_core::{
    FailureReason, Movability, ObjectId, ObjectKind, Observation, Primitive, Rect, RobotSpec,
    RobotState, Target, TaskSpec, Vec2, Vec3, compass,
};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fmt;

/// Default size of the walking grid's cells, metres.
pub const WALK_CELL_M: f64 = 0.1;
/// Extra distance between a walk-beside point (or a push approach point) and the object, beyond the
/// clearance radius, metres.
pub const BESIDE_MARGIN_M: f64 = 0.05;
/// Gap between a box pushed beside an object and that object, metres.
pub const PUSH_GAP_M: f64 = 0.02;
/// Time a climb takes, seconds.
pub const CLIMB_DURATION_S: f64 = 3.0;
/// Time spent pushing a box that does not move before giving up, seconds.
pub const PUSH_ATTEMPT_S: f64 = 2.0;
/// Two heights closer than this are the same level, metres.
const LEVEL_TOL_M: f64 = 0.02;
/// Apparent overlaps between a pushed box and a neighbour below this are perception noise, metres (about
/// three standard deviations of the difference of two position estimates at sensing range).
pub const NOISE_OVERLAP_M: f64 = 0.15;
/// A push shorter than this is no push, metres.
const MIN_PUSH_M: f64 = 1e-3;

/// An object of a [`SceneModel`]: an axis-aligned box with what planning needs to know about it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelObject {
    pub id: ObjectId,
    pub kind: ObjectKind,
    pub footprint: Rect,
    /// Height of the object's base above the ground, metres.
    pub base_z_m: f64,
    /// Height of the object, metres.
    pub height_m: f64,
    /// Whether pushing moves it. Walls and the platform never move, whatever this says.
    pub movable: bool,
}

impl ModelObject {
    /// A box on the ground with its footprint centred at `center` and extents `size_m`.
    pub fn new_box(id: impl Into<ObjectId>, center: Vec2, size_m: Vec3, movable: bool) -> Self {
        Self {
            id: id.into(),
            kind: ObjectKind::Box,
            footprint: Rect::from_center(center, size_m.x, size_m.y),
            base_z_m: 0.0,
            height_m: size_m.z,
            movable,
        }
    }

    /// A platform on the ground.
    pub fn new_platform(id: impl Into<ObjectId>, center: Vec2, size_m: Vec3) -> Self {
        Self {
            id: id.into(),
            kind: ObjectKind::Platform,
            footprint: Rect::from_center(center, size_m.x, size_m.y),
            base_z_m: 0.0,
            height_m: size_m.z,
            movable: false,
        }
    }

    /// A wall on the ground.
    pub fn new_wall(id: impl Into<ObjectId>, footprint: Rect, height_m: f64) -> Self {
        Self {
            id: id.into(),
            kind: ObjectKind::Wall,
            footprint,
            base_z_m: 0.0,
            height_m,
            movable: false,
        }
    }

    /// Height of the top surface above the ground, metres.
    pub fn top_m(&self) -> f64 {
        self.base_z_m + self.height_m
    }

    pub fn center(&self) -> Vec2 {
        self.footprint.center()
    }

    /// Whether the robot may ever climb it (boxes and platforms).
    pub fn is_climbable(&self) -> bool {
        self.kind != ObjectKind::Wall
    }

    /// Whether it is a box that pushing moves.
    pub fn is_pushable(&self) -> bool {
        self.kind == ObjectKind::Box && self.movable
    }

    /// Half the footprint's extent along the unit direction `u` (its support distance).
    pub fn half_extent_along(&self, u: Vec2) -> f64 {
        let s = self.footprint.size();
        arbornav_core::half_extent_along(s.x, s.y, u)
    }
}

/// What a successful primitive did (or, from [`SceneModel::check`], would do).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Effect {
    /// The robot afterwards.
    pub robot: RobotState,
    /// The pushed box and the new centre of its footprint.
    pub moved: Option<(ObjectId, Vec2)>,
    /// Simulated time the primitive takes, seconds.
    pub duration_s: f64,
    /// A sentence for people and for the advisor.
    pub detail: String,
    /// The robot's waypoints in the ground plane, start first (empty where a search did not ask for them).
    pub robot_path: Vec<Vec2>,
    /// For a push: the box centre's waypoints, start first (two points for a straight push, three for an
    /// L-shaped one); empty otherwise. A physics executor pushes leg by leg along them.
    #[serde(default)]
    pub box_path: Vec<Vec2>,
}

/// Why a primitive is infeasible in a [`SceneModel`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, thiserror::Error)]
#[error("{reason}: {detail}")]
pub struct Infeasible {
    pub reason: FailureReason,
    /// A sentence for people and for the advisor ("blue_box did not move: it is immovable").
    pub detail: String,
    /// Time the failed attempt took, seconds: 0 when the controller refuses at once, the approach walk and
    /// the pushing attempt for an immovable box.
    pub duration_s: f64,
    /// The objects that stood in the way, as data (sorted, no repeats): what a pushed box would hit or
    /// overlap, what is in the robot's way or too close to where it must stand; exactly those the detail
    /// names (for a push refused on every route, those of every route). Whoever
    /// shows the failure decides what to tell of them (an environment hides the names of unseen ones, and
    /// remembers them as met).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub blockers: Vec<ObjectId>,
}

impl Infeasible {
    pub fn new(reason: FailureReason, detail: impl Into<String>) -> Self {
        Self {
            reason,
            detail: detail.into(),
            duration_s: 0.0,
            blockers: Vec::new(),
        }
    }

    /// The same failure, with `id` among what stood in the way.
    pub fn blocked_by(mut self, id: &ObjectId) -> Self {
        self.blockers.push(id.clone());
        self.blockers.sort();
        self.blockers.dedup();
        self
    }
}

fn fail<T>(reason: FailureReason, detail: impl Into<String>) -> Result<T, Infeasible> {
    Err(Infeasible::new(reason, detail))
}

/// [`fail`], naming `by` as what stood in the way.
fn fail_by<T>(
    reason: FailureReason,
    detail: impl Into<String>,
    by: &ObjectId,
) -> Result<T, Infeasible> {
    Err(Infeasible::new(reason, detail).blocked_by(by))
}

/// Whether failures go unexplained: the search's checks (search mode of [`StateCheck`]) read only whether
/// a primitive runs and why not, never the sentence, and formatting the sentences of the pushes it refuses
/// was about 6 % of its time on the suite.
#[derive(Clone, Copy)]
struct Quiet(bool);

impl Quiet {
    /// `detail()`, or nothing when quiet.
    fn say(self, detail: impl FnOnce() -> String) -> String {
        if self.0 { String::new() } else { detail() }
    }
}

/// The failure of a push that no route allows: every route's reason, the straight one's first (its reason
/// is the failure's), and everything that stood in the way on any of them.
fn refused_on_every_route(
    object: &ObjectId,
    to: Vec2,
    d: Vec2,
    errs: Vec<(usize, Infeasible)>,
    quiet: Quiet,
) -> Infeasible {
    let name = |k: usize| match k {
        0 => "straight".to_string(),
        1 => format!(
            "{} then {}",
            compass(Vec2::new(d.x, 0.0)),
            compass(Vec2::new(0.0, d.y))
        ),
        _ => format!(
            "{} then {}",
            compass(Vec2::new(0.0, d.y)),
            compass(Vec2::new(d.x, 0.0))
        ),
    };
    let mut errs = errs.into_iter();
    let Some((k0, mut first)) = errs.next() else {
        return Infeasible::new(
            FailureReason::Blocked,
            format!("{object} cannot be pushed to {}", fmt_pt(to)),
        );
    };
    let rest: Vec<(usize, Infeasible)> = errs.collect();
    if rest.is_empty() {
        return first;
    }
    if quiet.0 {
        for (_, e) in rest {
            first.blockers.extend(e.blockers);
        }
        first.blockers.sort();
        first.blockers.dedup();
        return first;
    }
    let mut detail = format!(
        "no route pushes {object} to {}: {}: {}",
        fmt_pt(to),
        name(k0),
        first.detail
    );
    for (k, e) in rest {
        detail.push_str(&format!("; {}: {}", name(k), e.detail));
        first.blockers.extend(e.blockers);
    }
    first.blockers.sort();
    first.blockers.dedup();
    first.detail = detail;
    first
}

/// A world of axis-aligned objects, a feasible area and a robot, on which primitives can be checked and
/// applied: the skill-feasibility rules of the perfect-controller world (the paper's §4.1), implemented once.
///
/// A [`SceneModel`] is a world of axis-aligned boxes, a platform and walls, a feasible area and a robot. It is
/// used three ways: the simulator's perfect controller applies primitives to ground truth, the reference
/// planner searches over it with full information ([`crate::shortest_plans`]), and the planner's offline
/// backend searches over the robot's *beliefs* ([`SceneModel::from_observation`]). All three therefore agree
/// on what a primitive does.
///
/// # Rules
///
/// * **walk_to**: on the ground, the robot (a disc of [`RobotSpec::clearance_radius_m`]) walks a shortest
///   8-connected path on an occupancy grid of [`SceneModel::walk_cell_m`] cells; every object footprint
///   inflated by the clearance radius is an obstacle and the disc must stay inside the feasible area. The
///   target must be free ([`FailureReason::Blocked`] if an object is too close, `OutsideArea` if the disc
///   leaves the area) and connected ([`FailureReason::Unreachable`]). Standing on an object, the robot may
///   only walk within that object's top (climbing down is not a skill). Duration: path length / walk speed
///   (grid steps of one cell or √2 cells; exact start and goal points join the nearest free cell centres by
///   straight segments). A start that the model believes too close to an object (perception noise in a
///   belief model) may step out of that object's clearance zone.
/// * **push_to**: only boxes (walls and the platform give `InvalidTarget`), from the ground, on the robot's
///   level (`WrongLevel`). The box's final footprint must lie inside the area (`OutsideArea`) and overlap
///   nothing (`Blocked`). The box moves along a straight line (any direction) if it can, else along an L of
///   two axis-aligned segments (x first or y first, the faster one), the robot re-approaching between them.
///   For every segment the box's swept hull must stay inside the area and hit no other object, the robot's
///   clearance disc following behind it must hit no other object, and the robot must reach the approach
///   point behind the box (for an axis-aligned push: half extent along the push + clearance + 0.05 m from
///   the centre; diagonally, where the ray leaves the inflated footprint, + 0.05 m). After a success the
///   robot stands behind the box at that distance. The robot's approach point must be free
///   (`Unreachable`), and sweep failures (`Blocked`, `OutsideArea`) are reported before walking ones.
///   A box with `movable == false` fails with `Immovable` only when the push would otherwise succeed: the
///   robot has to get there and try to find out, so the failure's duration counts the approach walk.
///   A neighbour that seems to overlap the box by less than [`NOISE_OVERLAP_M`] at the start (noise in a
///   belief) counts as touching it: the box may move away from it, not into it.
/// * **climb_onto**: not walls (`InvalidTarget`); the object's top must be above the robot's level
///   (`WrongLevel`), the robot's centre within [`RobotSpec::reach_m`] of the footprint (`NotBeside`), the
///   rise at most [`RobotSpec::max_climb_m`] (`TooHigh`) and the top at least as wide as the robot in both
///   directions (`NoRoom`). The robot ends at the top's centre.
///
/// A failed primitive never changes the model. Everything is deterministic: objects are kept sorted by id
/// and no hash-map order reaches a result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneModel {
    /// The feasible area (simple polygon) the robot's clearance disc and every box must stay inside.
    pub area: Vec<Vec2>,
    pub bounds: Rect,
    pub robot_spec: RobotSpec,
    pub robot: RobotState,
    /// Sorted by id.
    pub objects: Vec<ModelObject>,
    /// Cell size of the walking grid, metres ([`WALK_CELL_M`] by default).
    pub walk_cell_m: f64,
}

fn fmt_pt(p: Vec2) -> String {
    format!("({:.2}, {:.2})", p.x, p.y)
}

fn corners(r: &Rect) -> [Vec2; 4] {
    [
        r.min,
        Vec2::new(r.max.x, r.min.y),
        r.max,
        Vec2::new(r.min.x, r.max.y),
    ]
}

/// Convex hull (counter-clockwise, no collinear points) of a few points.
fn convex_hull(mut pts: Vec<Vec2>) -> Vec<Vec2> {
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup_by(|a, b| a.distance(*b) < 1e-12);
    if pts.len() < 3 {
        return pts;
    }
    let mut lower: Vec<Vec2> = Vec::new();
    for &p in &pts {
        while lower.len() >= 2
            && (lower[lower.len() - 1] - lower[lower.len() - 2]).cross(p - lower[lower.len() - 1])
                <= 1e-12
        {
            lower.pop();
        }
        lower.push(p);
    }
    let mut upper: Vec<Vec2> = Vec::new();
    for &p in pts.iter().rev() {
        while upper.len() >= 2
            && (upper[upper.len() - 1] - upper[upper.len() - 2]).cross(p - upper[upper.len() - 1])
                <= 1e-12
        {
            upper.pop();
        }
        upper.push(p);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// Whether the convex polygon `hull` and the rectangle overlap by more than the touch tolerance (SAT).
fn convex_overlaps_rect(hull: &[Vec2], r: &Rect) -> bool {
    let rc = corners(r);
    // Separating axes: the rectangle's two, then each hull edge's normal. No list of them is built: this
    // runs for every object beside every push the search tries (a `Vec` per call was a tenth of a search's
    // time in allocation alone).
    let separates = |ax: Vec2| {
        let (mut a0, mut a1) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in hull {
            let t = p.dot(ax);
            a0 = a0.min(t);
            a1 = a1.max(t);
        }
        let (mut b0, mut b1) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in rc {
            let t = p.dot(ax);
            b0 = b0.min(t);
            b1 = b1.max(t);
        }
        a1 <= b0 + TOUCH_EPS_M || b1 <= a0 + TOUCH_EPS_M
    };
    if separates(Vec2::new(1.0, 0.0)) || separates(Vec2::new(0.0, 1.0)) {
        return false;
    }
    let edges = hull.iter().zip(hull.iter().cycle().skip(1));
    !edges
        .filter_map(|(a, b)| {
            let e = *b - *a;
            Vec2::new(-e.y, e.x).normalized()
        })
        .any(separates)
}

/// Beliefs are noisy: a box may appear to overlap its neighbour by a few centimetres. For the sweep check
/// such an `other` (overlapping the pushed box's start footprint by less than
/// [`NOISE_OVERLAP_M`]) is shrunk until they just touch, so that the box can be pushed away from it but
/// not into it. Ground truth never overlaps, so there it changes nothing.
fn tolerated(other: &Rect, start: &Rect) -> Rect {
    let ox = other.max.x.min(start.max.x) - other.min.x.max(start.min.x);
    let oy = other.max.y.min(start.max.y) - other.min.y.max(start.min.y);
    let pen = ox.min(oy);
    if pen > 0.0 && pen < NOISE_OVERLAP_M {
        other.inflate(-(pen + 2.0 * TOUCH_EPS_M))
    } else {
        *other
    }
}

/// Whether `p` lies strictly inside the convex polygon `hull` (counter-clockwise).
fn strictly_inside_convex(p: Vec2, hull: &[Vec2]) -> bool {
    hull.len() >= 3
        && (0..hull.len())
            .all(|k| (hull[(k + 1) % hull.len()] - hull[k]).cross(p - hull[k]) > TOUCH_EPS_M)
}

/// Whether a convex shape lies inside the area: its vertices inside, and no area vertex inside it.
fn convex_in_area(hull: &[Vec2], area: &[Vec2]) -> bool {
    hull.iter().all(|p| point_in_area(*p, area))
        && !area.iter().any(|v| strictly_inside_convex(*v, hull))
}

/// How far behind a box's centre the robot stands to push it along the unit direction `u`: where the ray
/// from the centre against `u` leaves the box's footprint inflated by the clearance radius `r`, plus
/// [`BESIDE_MARGIN_M`]. Along an axis that is half the extent + `r` + the margin.
pub(crate) fn approach_distance(b: &ModelObject, u: Vec2, r: f64) -> f64 {
    let s = b.footprint.size();
    let exit = |h: f64, c: f64| {
        if c.abs() > 1e-9 {
            (h + r) / c.abs()
        } else {
            f64::INFINITY
        }
    };
    let t = exit(s.x / 2.0, u.x).min(exit(s.y / 2.0, u.y));
    let t = if t.is_finite() {
        t
    } else {
        b.half_extent_along(u) + r
    };
    t + BESIDE_MARGIN_M
}

/// A memo of walks in the configurations a push passes through, shared by the states of one search.
pub(crate) type WalkMemo = HashMap<Vec<i64>, Option<f64>>;

fn round_key(v: f64) -> i64 {
    if v.is_finite() {
        (v * 1000.0).round() as i64
    } else {
        i64::MIN
    }
}

/// Evaluates primitives on one state of a model. Exact mode (public API) runs A* and records paths; search
/// mode answers walks from a precomputed distance field, memoises the re-approach walks of L pushes and
/// leaves the sentences of successful walks and pushes empty (the search never reads them).
pub(crate) struct StateCheck<'m, 'g, 'c> {
    model: &'m SceneModel,
    grid: &'g AreaGrid,
    /// The current configuration's free cells, built on first need.
    occ: Option<Occupancy<'g>>,
    /// Search mode: walks from the robot are answered from one distance field, built on first need.
    field: Option<Field>,
    memo: Option<&'c mut WalkMemo>,
}

struct Route {
    duration_s: f64,
    first_walk_s: f64,
    robot_end: Vec2,
    dir_end: Vec2,
    path: Vec<Vec2>,
}

impl<'m, 'g, 'c> StateCheck<'m, 'g, 'c> {
    pub(crate) fn exact(model: &'m SceneModel, grid: &'g AreaGrid) -> Self {
        Self {
            model,
            grid,
            occ: None,
            field: None,
            memo: None,
        }
    }

    pub(crate) fn for_search(
        model: &'m SceneModel,
        grid: &'g AreaGrid,
        memo: &'c mut WalkMemo,
    ) -> Self {
        Self {
            model,
            grid,
            occ: None,
            field: None,
            memo: Some(memo),
        }
    }

    fn occ(&mut self) -> &Occupancy<'g> {
        let (model, grid) = (self.model, self.grid);
        self.occ
            .get_or_insert_with(|| Occupancy::new(grid, model.inflated_obstacles(None)))
    }

    pub(crate) fn evaluate(&mut self, p: &Primitive) -> Result<Effect, Infeasible> {
        match p {
            Primitive::WalkTo { target } => self.walk(target),
            Primitive::PushTo { object, target } => self.push(object, target),
            Primitive::ClimbOnto { object } => self.model.climb(object),
        }
    }

    /// Walking cost from the robot to a free point of the current configuration, with the path if exact.
    fn robot_walk(&mut self, goal: Vec2) -> Option<(f64, Vec<Vec2>)> {
        let (model, grid) = (self.model, self.grid);
        let start = model.robot.position_m.xy();
        let occ = self
            .occ
            .get_or_insert_with(|| Occupancy::new(grid, model.inflated_obstacles(None)));
        // Search mode: one lazily grown distance field answers every walk from this state (measured: faster
        // than A* per query, which explores the whole component for an unreachable target).
        if self.memo.is_some() {
            let field = self.field.get_or_insert_with(|| occ.field(start));
            occ.field_distance(field, goal).map(|d| (d, Vec::new()))
        } else {
            occ.path(start, goal)
        }
    }

    fn walk(&mut self, target: &Target) -> Result<Effect, Infeasible> {
        let m = self.model;
        let quiet = Quiet(self.memo.is_some());
        let goal = m.resolve_target(target, None)?;
        let start = m.robot.position_m.xy();
        let speed = m.robot_spec.walk_speed_m_s.max(1e-3);
        if let Some(on) = &m.robot.standing_on {
            let Some(top) = m.object(on) else {
                return fail(
                    FailureReason::WrongLevel,
                    format!("the robot stands on `{on}`, which the model does not know"),
                );
            };
            if !top.footprint.contains(goal) {
                return fail(
                    FailureReason::Unreachable,
                    format!(
                        "{} is off the top of {on}, and climbing down is not a skill",
                        fmt_pt(goal)
                    ),
                );
            }
            let d = start.distance(goal);
            let mut robot = m.robot.clone();
            robot.position_m = Vec3::new(goal.x, goal.y, m.robot.position_m.z);
            if let Some(u) = (goal - start).normalized() {
                robot.yaw_rad = u.y.atan2(u.x);
            }
            return Ok(Effect {
                robot,
                moved: None,
                duration_s: d / speed,
                detail: format!("walked {d:.2} m on top of {on} to {}", fmt_pt(goal)),
                robot_path: vec![start, goal],
                box_path: Vec::new(),
            });
        }
        if !self.grid.disc_in_area(goal) {
            return fail(
                FailureReason::OutsideArea,
                quiet.say(|| format!("the robot does not fit inside the area at {}", fmt_pt(goal))),
            );
        }
        if let Some(k) = self.occ().containing(goal) {
            let by = m.objects.get(k).map(|o| o.id.clone());
            let id = by.as_ref().map_or("an object", ObjectId::as_str);
            let e = Infeasible::new(
                FailureReason::Blocked,
                quiet.say(|| {
                    format!(
                        "{} is too close to {id} for the robot to stand there",
                        fmt_pt(goal)
                    )
                }),
            );
            return Err(match &by {
                Some(by) => e.blocked_by(by),
                None => e,
            });
        }
        let Some((len, path)) = self.robot_walk(goal) else {
            return fail(
                FailureReason::Unreachable,
                quiet.say(|| {
                    format!(
                        "no collision-free path from {} to {}",
                        fmt_pt(start),
                        fmt_pt(goal)
                    )
                }),
            );
        };
        let mut robot = m.robot.clone();
        robot.position_m = Vec3::new(goal.x, goal.y, m.robot.position_m.z);
        let last_dir = match path.len() {
            n if n >= 2 => path[n - 1] - path[n - 2],
            _ => goal - start,
        };
        if let Some(u) = last_dir.normalized() {
            robot.yaw_rad = u.y.atan2(u.x);
        }
        Ok(Effect {
            robot,
            moved: None,
            duration_s: len / speed,
            detail: if self.memo.is_some() {
                String::new()
            } else {
                format!("walked {len:.2} m to {}", fmt_pt(goal))
            },
            robot_path: path,
            box_path: Vec::new(),
        })
    }

    fn push(&mut self, object: &ObjectId, target: &Target) -> Result<Effect, Infeasible> {
        self.push_along(object, target, None)
    }

    /// [`Self::push`], on the one route whose box waypoints are `along` when it is one of the routes (what
    /// a robot tries when the way it believed free is closed by what it had not seen); on every route
    /// otherwise.
    fn push_along(
        &mut self,
        object: &ObjectId,
        target: &Target,
        along: Option<&[Vec2]>,
    ) -> Result<Effect, Infeasible> {
        let m = self.model;
        let quiet = Quiet(self.memo.is_some());
        let Some(bi) = m.index_of(object) else {
            return fail(
                FailureReason::UnknownObject,
                format!("no object `{object}` is known"),
            );
        };
        let b = &m.objects[bi];
        match b.kind {
            ObjectKind::Box => {}
            ObjectKind::Wall => {
                return fail(
                    FailureReason::InvalidTarget,
                    format!("{object} is a wall: only boxes can be pushed"),
                );
            }
            ObjectKind::Platform => {
                return fail(
                    FailureReason::InvalidTarget,
                    format!("{object} is the platform: only boxes can be pushed"),
                );
            }
        }
        if let Some(on) = &m.robot.standing_on {
            return fail(
                FailureReason::WrongLevel,
                format!("the robot stands on {on}: it can only push from the ground"),
            );
        }
        if (b.base_z_m - m.robot.position_m.z).abs() > LEVEL_TOL_M {
            return fail(
                FailureReason::WrongLevel,
                format!("{object} is not on the robot's level"),
            );
        }
        let to = m.resolve_target(target, Some(object))?;
        let from = b.center();
        let size = b.footprint.size();
        let final_rect = Rect::from_center(to, size.x, size.y);
        if !convex_in_area(&corners(&final_rect), &m.area) {
            return fail(
                FailureReason::OutsideArea,
                quiet.say(|| format!("{object} would not fit inside the area at {}", fmt_pt(to))),
            );
        }
        if let Some(o) = m
            .objects
            .iter()
            .enumerate()
            .find(|(k, o)| *k != bi && o.footprint.overlaps(&final_rect, TOUCH_EPS_M))
        {
            return fail_by(
                FailureReason::Blocked,
                quiet.say(|| format!("{object} would overlap {} at {}", o.1.id, fmt_pt(to))),
                &o.1.id,
            );
        }
        let d = to - from;
        if d.length() < MIN_PUSH_M {
            return Ok(Effect {
                robot: m.robot.clone(),
                moved: Some((object.clone(), from)),
                duration_s: 0.0,
                detail: format!("{object} is already at {}", fmt_pt(to)),
                robot_path: Vec::new(),
                box_path: Vec::new(),
            });
        }
        let mut routes = vec![vec![d]];
        if d.x.abs() > MIN_PUSH_M && d.y.abs() > MIN_PUSH_M {
            routes.push(vec![Vec2::new(d.x, 0.0), Vec2::new(0.0, d.y)]);
            routes.push(vec![Vec2::new(0.0, d.y), Vec2::new(d.x, 0.0)]);
        }
        let only = along.and_then(|pts| {
            let segs: Vec<Vec2> = pts.windows(2).map(|w| w[1] - w[0]).collect();
            routes.iter().position(|r| {
                r.len() == segs.len() && r.iter().zip(&segs).all(|(a, b)| a.distance(*b) < 1e-6)
            })
        });
        // An immovable box does not move, so nothing on its way matters: the robot walks to the side it
        // pushes from, pushes, and finds out.
        let moves = b.movable;
        let mut errs: Vec<(usize, Infeasible)> = Vec::new();
        let mut best: Option<(Route, usize)> = None;
        for (k, segs) in routes.iter().enumerate() {
            if only.is_some_and(|o| o != k) {
                continue;
            }
            if k == 1 && best.is_some() {
                break;
            }
            match self.route(bi, from, segs, moves) {
                Ok(r) => {
                    if best
                        .as_ref()
                        .is_none_or(|(b, _)| r.duration_s < b.duration_s - 1e-9)
                    {
                        best = Some((r, k));
                    }
                }
                Err(e) => errs.push((k, e)),
            }
        }
        let Some((route, k)) = best else {
            return Err(refused_on_every_route(object, to, d, errs, quiet));
        };
        let first_dir = routes
            .get(k)
            .and_then(|s| s.first())
            .and_then(|s| s.normalized())
            .unwrap_or(Vec2::new(1.0, 0.0));
        if !b.movable {
            let side = compass(first_dir * -1.0);
            return Err(Infeasible {
                reason: FailureReason::Immovable,
                detail: format!(
                    "pushed {object} {} from its {side} side but it did not move: it is immovable",
                    compass(first_dir)
                ),
                duration_s: route.first_walk_s + PUSH_ATTEMPT_S,
                blockers: Vec::new(),
            });
        }
        let mut robot = m.robot.clone();
        robot.position_m = Vec3::new(route.robot_end.x, route.robot_end.y, m.robot.position_m.z);
        robot.yaw_rad = route.dir_end.y.atan2(route.dir_end.x);
        // The search throws the sentence away: it is not written there (formatting was a few per cent of
        // a search's time).
        let detail = if self.memo.is_some() {
            String::new()
        } else {
            let how = match k {
                0 => String::new(),
                1 => format!(
                    " (L-shaped: {} then {})",
                    compass(Vec2::new(d.x, 0.0)),
                    compass(Vec2::new(0.0, d.y))
                ),
                _ => format!(
                    " (L-shaped: {} then {})",
                    compass(Vec2::new(0.0, d.y)),
                    compass(Vec2::new(d.x, 0.0))
                ),
            };
            format!(
                "{object} moved {:.2} m {} to {}{how}",
                d.length(),
                compass(d * (1.0 / d.length())),
                fmt_pt(to)
            )
        };
        Ok(Effect {
            robot,
            moved: Some((object.clone(), to)),
            duration_s: route.duration_s,
            detail,
            robot_path: route.path,
            box_path: {
                let mut pts = vec![from];
                let mut at = from;
                for seg in routes.get(k).map(Vec::as_slice).unwrap_or(&[]) {
                    at = at + *seg;
                    pts.push(at);
                }
                pts
            },
        })
    }

    /// Checks one route of a push (one or two segments) and prices it. With `moves` false (an immovable
    /// box) only the walk to the side the first leg pushes from is checked: the box stays where it is.
    fn route(
        &mut self,
        bi: usize,
        from: Vec2,
        segs: &[Vec2],
        moves: bool,
    ) -> Result<Route, Infeasible> {
        let m = self.model;
        let quiet = Quiet(self.memo.is_some());
        let Some(b) = m.objects.get(bi) else {
            return fail(FailureReason::UnknownObject, "the pushed object vanished");
        };
        let r = m.robot_spec.clearance_radius_m();
        let size = b.footprint.size();
        let grid = self.grid;
        struct Leg {
            box_at: Vec2,
            approach: Vec2,
            robot_end: Vec2,
            u: Vec2,
            len: f64,
        }
        let mut legs = Vec::with_capacity(segs.len());
        let mut pos = from;
        // cheap geometry first: sweeps of the box and of the robot behind it
        for s in segs {
            let Some(u) = s.normalized() else { continue };
            let dir = compass(u);
            let back = approach_distance(b, u, r);
            let end = pos + *s;
            let approach = pos - u * back;
            let robot_end = end - u * back;
            if moves {
                let mut pts = corners(&Rect::from_center(pos, size.x, size.y)).to_vec();
                pts.extend(corners(&Rect::from_center(end, size.x, size.y)));
                let hull = convex_hull(pts);
                if !convex_in_area(&hull, &m.area) {
                    return fail(
                        FailureReason::OutsideArea,
                        quiet.say(|| format!("{} would leave the area on its way {dir}", b.id)),
                    );
                }
                if let Some(o) = m.objects.iter().enumerate().find(|(k, o)| {
                    *k != bi && convex_overlaps_rect(&hull, &tolerated(&o.footprint, &b.footprint))
                }) {
                    return fail_by(
                        FailureReason::Blocked,
                        quiet.say(|| format!("{} would hit {} on its way {dir}", b.id, o.1.id)),
                        &o.1.id,
                    );
                }
            }
            if !grid.disc_in_area(approach) {
                return fail(
                    FailureReason::Unreachable,
                    quiet.say(|| {
                        format!("no room inside the area behind {} to push it {dir}", b.id)
                    }),
                );
            }
            if let Some(o) = m.objects.iter().enumerate().find(|(k, o)| {
                *k != bi && crate::grid::strictly_inside(&o.footprint.inflate(r), approach)
            }) {
                return fail_by(
                    FailureReason::Unreachable,
                    quiet.say(|| {
                        format!(
                            "no room behind {} to push it {dir}: {} is in the way",
                            b.id, o.1.id
                        )
                    }),
                    &o.1.id,
                );
            }
            if moves {
                if let Some(o) = m.objects.iter().enumerate().find(|(k, o)| {
                    *k != bi && segment_hits_rect(approach, robot_end, &o.footprint.inflate(r))
                }) {
                    return fail_by(
                        FailureReason::Blocked,
                        quiet.say(|| {
                            format!(
                                "the robot would hit {} while pushing {} {dir}",
                                o.1.id, b.id
                            )
                        }),
                        &o.1.id,
                    );
                }
                if !grid.disc_sweep_in_area(approach, robot_end) {
                    return fail(
                        FailureReason::OutsideArea,
                        quiet.say(|| {
                            format!(
                                "the robot would leave the area while pushing {} {dir}",
                                b.id
                            )
                        }),
                    );
                }
            }
            legs.push(Leg {
                box_at: pos,
                approach,
                robot_end: if moves { robot_end } else { approach },
                u,
                len: if moves { s.length() } else { 0.0 },
            });
            if !moves {
                break;
            }
            pos = end;
        }
        // then the walks to the approach points
        let walk_speed = m.robot_spec.walk_speed_m_s.max(1e-3);
        let push_speed = m.robot_spec.push_speed_m_s.max(1e-3);
        let mut robot = m.robot.position_m.xy();
        let mut total_s = 0.0;
        let mut first_walk_s = 0.0;
        let mut path = Vec::new();
        for (k, leg) in legs.iter().enumerate() {
            let dir = compass(leg.u);
            let side = compass(leg.u * -1.0);
            let unreachable = || {
                Infeasible::new(
                    FailureReason::Unreachable,
                    quiet.say(|| {
                        format!(
                            "the robot cannot reach the {side} side of {} to push it {dir}",
                            b.id
                        )
                    }),
                )
            };
            let walked = if k == 0 {
                self.robot_walk(leg.approach).ok_or_else(unreachable)?
            } else {
                self.walk_with_box_at(bi, leg.box_at, robot, leg.approach)
                    .ok_or_else(unreachable)?
            };
            let walk_s = walked.0 / walk_speed;
            if k == 0 {
                first_walk_s = walk_s;
            }
            total_s += walk_s + leg.len / push_speed;
            if self.memo.is_none() {
                if walked.1.is_empty() {
                    path.push(robot);
                    path.push(leg.approach);
                } else {
                    path.extend(walked.1);
                }
                path.push(leg.robot_end);
            }
            robot = leg.robot_end;
        }
        let last = legs.last().map(|l| l.u).unwrap_or(Vec2::new(1.0, 0.0));
        Ok(Route {
            duration_s: total_s,
            first_walk_s,
            robot_end: robot,
            dir_end: last,
            path,
        })
    }

    /// A walk in the configuration where box `bi` stands at `box_at` instead of its current place.
    fn walk_with_box_at(
        &mut self,
        bi: usize,
        box_at: Vec2,
        from: Vec2,
        to: Vec2,
    ) -> Option<(f64, Vec<Vec2>)> {
        let m = self.model;
        let size = m.objects.get(bi)?.footprint.size();
        let moved = Rect::from_center(box_at, size.x, size.y);
        let key = self.memo.as_ref().map(|_| {
            let mut key: Vec<i64> = Vec::with_capacity(2 * m.objects.len() + 4);
            for (k, o) in m.objects.iter().enumerate() {
                let c = if k == bi { box_at } else { o.center() };
                key.push(round_key(c.x));
                key.push(round_key(c.y));
            }
            key.extend([
                round_key(from.x),
                round_key(from.y),
                round_key(to.x),
                round_key(to.y),
            ]);
            key
        });
        if let (Some(memo), Some(key)) = (self.memo.as_ref(), key.as_ref())
            && let Some(hit) = memo.get(key)
        {
            return hit.map(|d| (d, Vec::new()));
        }
        let occ = self
            .occ()
            .with_moved(bi, moved.inflate(m.robot_spec.clearance_radius_m()));
        let result = if occ.point_free(to) {
            occ.path(from, to)
        } else {
            None
        };
        match (self.memo.as_mut(), key) {
            (Some(memo), Some(key)) => {
                let d = result.as_ref().map(|r| r.0);
                memo.insert(key, d);
                d.map(|d| (d, Vec::new()))
            }
            _ => result,
        }
    }
}

impl SceneModel {
    /// A model; objects are sorted by id, and an area with fewer than three corners becomes the bounds.
    pub fn new(
        area: Vec<Vec2>,
        bounds: Rect,
        robot_spec: RobotSpec,
        robot: RobotState,
        mut objects: Vec<ModelObject>,
    ) -> Self {
        objects.sort_by(|a, b| a.id.cmp(&b.id));
        let area = if area.len() >= 3 {
            area
        } else {
            corners(&bounds).to_vec()
        };
        Self {
            area,
            bounds,
            robot_spec,
            robot,
            objects,
            walk_cell_m: WALK_CELL_M,
        }
    }

    /// The belief model of what the robot perceived: every object of the observation's memory with its
    /// estimated footprint and height at face value; boxes whose movability is still
    /// [`Movability::Unknown`] are assumed movable (the robot learns otherwise only by trying).
    pub fn from_observation(task: &TaskSpec, obs: &Observation) -> Self {
        let objects = obs
            .objects
            .iter()
            .map(|o| ModelObject {
                id: o.id.clone(),
                kind: o.kind,
                footprint: o.footprint(),
                base_z_m: o.position_m.z,
                height_m: o.size_m.z,
                movable: o.kind == ObjectKind::Box && o.movable != Movability::Immovable,
            })
            .collect();
        Self::new(
            task.area.clone(),
            task.bounds,
            task.robot.clone(),
            obs.robot.clone(),
            objects,
        )
    }

    pub fn object(&self, id: &ObjectId) -> Option<&ModelObject> {
        self.objects.iter().find(|o| &o.id == id)
    }

    pub(crate) fn index_of(&self, id: &ObjectId) -> Option<usize> {
        self.objects.iter().position(|o| &o.id == id)
    }

    /// The walking grid of this model's area, shared through a small per-thread cache: the simulator and
    /// the planner check many primitives in the same area.
    pub(crate) fn area_grid(&self) -> std::rc::Rc<AreaGrid> {
        AreaGrid::cached(
            &self.area,
            self.walk_cell_m,
            self.robot_spec.clearance_radius_m(),
        )
    }

    /// Footprints inflated by the clearance radius, in object order; `moved` replaces one footprint.
    pub(crate) fn inflated_obstacles(&self, moved: Option<(usize, Rect)>) -> Vec<Rect> {
        let r = self.robot_spec.clearance_radius_m();
        self.objects
            .iter()
            .enumerate()
            .map(|(k, o)| match moved {
                Some((mk, rect)) if mk == k => rect.inflate(r),
                _ => o.footprint.inflate(r),
            })
            .collect()
    }

    /// Resolves a target to a point in the ground plane.
    ///
    /// With `pushed == None` it is where the robot should stand: a `Point` as given, `Beside{O, S}` at
    /// (half extent of O along S's normal + clearance radius + [`BESIDE_MARGIN_M`]) from O's centre along
    /// the normal. With `pushed == Some(box)` it is where the box's footprint centre should end: `Beside`
    /// places the box touching O's side S with a gap of [`PUSH_GAP_M`], centred along that side.
    ///
    /// Errors: `UnknownObject` for an unknown id, `InvalidTarget` for non-finite coordinates or a box beside
    /// itself, `OutsideArea` for a point outside the feasible area.
    pub fn resolve_target(
        &self,
        target: &Target,
        pushed: Option<&ObjectId>,
    ) -> Result<Vec2, Infeasible> {
        let p = match target {
            Target::Point { x, y } => {
                let p = Vec2::new(*x, *y);
                if !p.is_finite() {
                    return fail(
                        FailureReason::InvalidTarget,
                        "target coordinates are not finite numbers",
                    );
                }
                p
            }
            Target::Beside { object, side } => {
                let Some(o) = self.object(object) else {
                    return fail(
                        FailureReason::UnknownObject,
                        format!("no object `{object}` is known"),
                    );
                };
                let n = side.normal();
                let offset = match pushed {
                    Some(b) if b == object => {
                        return fail(
                            FailureReason::InvalidTarget,
                            format!("{b} cannot be pushed beside itself"),
                        );
                    }
                    Some(b) => {
                        let Some(bo) = self.object(b) else {
                            return fail(
                                FailureReason::UnknownObject,
                                format!("no object `{b}` is known"),
                            );
                        };
                        o.half_extent_along(n) + PUSH_GAP_M + bo.half_extent_along(n)
                    }
                    None => {
                        o.half_extent_along(n)
                            + self.robot_spec.clearance_radius_m()
                            + BESIDE_MARGIN_M
                    }
                };
                o.center() + n * offset
            }
        };
        if !point_in_area(p, &self.area) {
            return fail(
                FailureReason::OutsideArea,
                format!("target {} is outside the feasible area", fmt_pt(p)),
            );
        }
        Ok(p)
    }

    /// What the primitive would do, without changing the model.
    pub fn check(&self, p: &Primitive) -> Result<Effect, Infeasible> {
        if let Primitive::ClimbOnto { object } = p {
            return self.climb(object);
        }
        let grid = self.area_grid();
        StateCheck::exact(self, &grid).evaluate(p)
    }

    /// Whether [`Self::check`] would accept each primitive, on this same state, in order. One area grid, one
    /// occupancy grid and one distance field from the robot answer them all, as in the search (checking the
    /// walks beside every object one by one rebuilt the grids and ran A* each time; the field has the same
    /// cost model, so it accepts exactly the walks A* finds). Pushes are judged as the search judges them
    /// (their re-approach walks memoised on positions rounded to the millimetre).
    pub fn feasible_each<'p>(
        &self,
        primitives: impl IntoIterator<Item = &'p Primitive>,
    ) -> Vec<bool> {
        let grid = self.area_grid();
        let mut memo = WalkMemo::new();
        let mut ev = StateCheck::for_search(self, &grid, &mut memo);
        primitives
            .into_iter()
            .map(|p| ev.evaluate(p).is_ok())
            .collect()
    }

    /// [`Self::feasible_each`] with the verdicts, as long as `go_on` wants more: it is given each
    /// primitive's verdict in order (the seconds it takes, or why it fails) and returns whether to judge
    /// the next. One area grid, one occupancy grid and one distance field from the robot answer them all: a
    /// walk to a point the robot cannot reach costs no search of its own.
    pub fn check_while<'p>(
        &self,
        primitives: impl IntoIterator<Item = &'p Primitive>,
        mut go_on: impl FnMut(&'p Primitive, Result<f64, FailureReason>) -> bool,
    ) {
        let grid = self.area_grid();
        let mut memo = WalkMemo::new();
        let mut ev = StateCheck::for_search(self, &grid, &mut memo);
        for p in primitives {
            let verdict = ev.evaluate(p).map(|e| e.duration_s).map_err(|e| e.reason);
            if !go_on(p, verdict) {
                break;
            }
        }
    }

    /// What pushing `object` to `target` would do on the one route whose box waypoints are `box_path` (an
    /// [`Effect::box_path`] computed on another model of the same scene): what a controller meets when it
    /// takes the way it believed free. Every route is tried when `box_path` is none of this push's routes.
    pub fn check_push_along(
        &self,
        object: &ObjectId,
        target: &Target,
        box_path: &[Vec2],
    ) -> Result<Effect, Infeasible> {
        let grid = self.area_grid();
        StateCheck::exact(self, &grid).push_along(object, target, Some(box_path))
    }

    /// Applies the primitive: on success the model changes as the [`Effect`] says; on failure it does not
    /// change at all.
    pub fn apply(&mut self, p: &Primitive) -> Result<Effect, Infeasible> {
        let effect = self.check(p)?;
        self.apply_effect(&effect);
        Ok(effect)
    }

    /// Where the robot may end after pushing box `bi` to `to`: behind it for the straight push and for the
    /// two L-shaped ones (empty for no motion). A cheap prediction for the search's pruning.
    pub(crate) fn push_end_candidates(&self, bi: usize, to: Vec2) -> Vec<Vec2> {
        let Some(b) = self.objects.get(bi) else {
            return Vec::new();
        };
        let r = self.robot_spec.clearance_radius_m();
        let d = to - b.center();
        let mut ends = Vec::with_capacity(3);
        if d.length() < MIN_PUSH_M {
            return ends;
        }
        if let Some(u) = d.normalized() {
            ends.push(to - u * approach_distance(b, u, r));
        }
        if d.x.abs() > MIN_PUSH_M && d.y.abs() > MIN_PUSH_M {
            for u in [Vec2::new(0.0, d.y.signum()), Vec2::new(d.x.signum(), 0.0)] {
                ends.push(to - u * approach_distance(b, u, r));
            }
        }
        ends
    }

    /// Puts an effect computed on this model into it.
    pub(crate) fn apply_effect(&mut self, e: &Effect) {
        self.robot = e.robot.clone();
        if let Some((id, c)) = &e.moved
            && let Some(o) = self.objects.iter_mut().find(|o| &o.id == id)
        {
            let s = o.footprint.size();
            o.footprint = Rect::from_center(*c, s.x, s.y);
        }
    }

    /// Whether the robot stands on top of `goal`.
    pub fn goal_reached(&self, goal: &ObjectId) -> bool {
        self.robot.standing_on.as_ref() == Some(goal)
    }

    /// The pushable boxes on the robot's level whose push may open a walk to one of `targets` that the
    /// robot cannot walk to now, in object order: those whose footprint, grown by the clearance radius and
    /// one walk cell, holds both a cell the robot can walk to and a cell connected to a target (or the
    /// target itself). Pushing a box frees only the cells its footprint blocked, so a walk that runs after
    /// the push through cells that were not connected to a target must enter them through that footprint;
    /// and the robot must reach the box to push it. Every other box's push leaves each target as
    /// unreachable as it was. Empty on a top (a push is a ground skill).
    pub fn boxes_between(&self, targets: &[Vec2]) -> Vec<ObjectId> {
        if self.robot.standing_on.is_some() || targets.is_empty() {
            return Vec::new();
        }
        let grid = self.area_grid();
        let occ = Occupancy::new(&grid, self.inflated_obstacles(None));
        let robot = occ.reachable_mask(&[self.robot.position_m.xy()]);
        let beyond = occ.reachable_mask(targets);
        let grow = self.robot_spec.clearance_radius_m() + self.walk_cell_m;
        let level = self.robot.position_m.z;
        self.objects
            .iter()
            .filter(|o| o.is_pushable() && (o.base_z_m - level).abs() <= LEVEL_TOL_M)
            .filter(|o| {
                let around = o.footprint.inflate(grow);
                occ.mask_meets(&robot, &around)
                    && (occ.mask_meets(&beyond, &around)
                        || targets.iter().any(|t| around.contains(*t)))
            })
            .map(|o| o.id.clone())
            .collect()
    }

    /// A collision-free walking path on the robot's current level, start first; `None` if there is none.
    /// On the ground it is a grid path (see [`SceneModel`]); on top of an object, a straight line within
    /// that object's top.
    pub fn walk_path(&self, from: Vec2, to: Vec2) -> Option<Vec<Vec2>> {
        if !(from.is_finite() && to.is_finite()) {
            return None;
        }
        if let Some(on) = &self.robot.standing_on {
            let top = self.object(on)?;
            return (top.footprint.contains(from) && top.footprint.contains(to))
                .then(|| vec![from, to]);
        }
        let grid = self.area_grid();
        let occ = Occupancy::new(&grid, self.inflated_obstacles(None));
        if !occ.point_free(to) {
            return None;
        }
        occ.path(from, to).map(|(_, p)| p)
    }

    /// Climbing needs no grid: the rules of [`SceneModel`].
    pub(crate) fn climb(&self, object: &ObjectId) -> Result<Effect, Infeasible> {
        let Some(o) = self.object(object) else {
            return fail(
                FailureReason::UnknownObject,
                format!("no object `{object}` is known"),
            );
        };
        let level = self.robot.position_m.z;
        let here = self.robot.position_m.xy();
        let spec = &self.robot_spec;
        let already_on = self.robot.standing_on.as_ref() == Some(object);
        let rise = o.top_m() - level;
        if let Some(reason) = climb_rule(
            spec,
            o.kind,
            &o.footprint,
            o.top_m(),
            here,
            level,
            already_on,
        ) {
            let s = o.footprint.size();
            let detail = match reason {
                FailureReason::InvalidTarget if already_on => {
                    format!("the robot already stands on {object}")
                }
                FailureReason::InvalidTarget => {
                    format!("{object} is a wall: walls cannot be climbed")
                }
                FailureReason::WrongLevel => format!(
                    "the top of {object} ({:.2} m) is not above the robot ({level:.2} m)",
                    o.top_m()
                ),
                FailureReason::NotBeside => format!(
                    "the robot is {:.2} m from {object}; it must be within {:.2} m to climb",
                    o.footprint.distance_to_point(here),
                    spec.reach_m
                ),
                FailureReason::TooHigh => format!(
                    "{object} is {rise:.2} m above the robot; it can climb at most {:.2} m",
                    spec.max_climb_m
                ),
                _ => format!(
                    "the top of {object} ({:.2} x {:.2} m) is too small for the robot",
                    s.x, s.y
                ),
            };
            return fail(reason, detail);
        }
        let c = o.center();
        let mut robot = self.robot.clone();
        if let Some(u) = (c - here).normalized() {
            robot.yaw_rad = u.y.atan2(u.x);
        }
        robot.position_m = Vec3::new(c.x, c.y, o.top_m());
        robot.standing_on = Some(object.clone());
        Ok(Effect {
            robot,
            moved: None,
            duration_s: CLIMB_DURATION_S,
            detail: format!("climbed {rise:.2} m onto {object}"),
            robot_path: vec![here, c],
            box_path: Vec::new(),
        })
    }
}

/// The climbing rule without messages: `None` when a robot at `here` on `level` (standing on that very
/// object if `already_on`) may climb onto an object of this kind, footprint and top height; else the
/// first rule it breaks, in the order of the rules on [`SceneModel`].
pub(crate) fn climb_rule(
    spec: &RobotSpec,
    kind: ObjectKind,
    footprint: &Rect,
    top_m: f64,
    here: Vec2,
    level: f64,
    already_on: bool,
) -> Option<FailureReason> {
    if kind == ObjectKind::Wall || already_on {
        return Some(FailureReason::InvalidTarget);
    }
    let rise = top_m - level;
    if rise.is_nan() || rise <= LEVEL_TOL_M {
        return Some(FailureReason::WrongLevel);
    }
    let dist = footprint.distance_to_point(here);
    if dist.is_nan() || dist > spec.reach_m {
        return Some(FailureReason::NotBeside);
    }
    if rise > spec.max_climb_m + 1e-9 {
        return Some(FailureReason::TooHigh);
    }
    let s = footprint.size();
    if s.x < spec.width_m || s.y < spec.width_m {
        return Some(FailureReason::NoRoom);
    }
    None
}

impl fmt::Display for SceneModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = self.robot.position_m;
        write!(f, "robot at ({:.2}, {:.2}, {:.2})", p.x, p.y, p.z)?;
        if let Some(on) = &self.robot.standing_on {
            write!(f, " on {on}")?;
        }
        for o in &self.objects {
            let c = o.center();
            write!(
                f,
                "; {} {} at ({:.2}, {:.2}) top {:.2}",
                o.kind.as_str(),
                o.id,
                c.x,
                c.y,
                o.top_m()
            )?;
            if o.kind == ObjectKind::Box && !o.movable {
                write!(f, " immovable")?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Rect {
        Rect {
            min: Vec2::new(x0, y0),
            max: Vec2::new(x1, y1),
        }
    }

    /// The sweep of a box pushed diagonally (a hexagon) against rectangles: separated along x or y, along a
    /// diagonal edge's normal only (inside the bounding box but clear of the sweep), touching (allowed), and
    /// overlapping.
    #[test]
    fn a_diagonal_sweep_overlaps_only_what_it_crosses() {
        let mut pts = corners(&rect(0.0, 0.0, 1.0, 1.0)).to_vec();
        pts.extend(corners(&rect(3.0, 3.0, 4.0, 4.0)));
        let hull = convex_hull(pts);
        assert_eq!(hull.len(), 6);
        assert!(!convex_overlaps_rect(&hull, &rect(5.0, 0.0, 6.0, 1.0)));
        assert!(!convex_overlaps_rect(&hull, &rect(0.0, 5.0, 1.0, 6.0)));
        // In the sweep's bounding box, but below its lower diagonal edge (from (1, 0) to (4, 3)).
        assert!(!convex_overlaps_rect(&hull, &rect(3.0, 0.0, 4.0, 0.5)));
        // Touching the sweep's west side (x = 0) exactly: allowed.
        assert!(!convex_overlaps_rect(&hull, &rect(-1.0, -1.0, 0.0, 0.5)));
        assert!(convex_overlaps_rect(&hull, &rect(1.5, 1.5, 2.0, 2.0)));
        assert!(convex_overlaps_rect(&hull, &rect(2.5, 1.0, 3.5, 1.6)));
    }

    /// A room split by a wall at x = 4–4.3 with one gap (y = 2.4–3.6) that box `plug` closes: of the boxes
    /// only the plug stands between the robot (west) and a point east of the wall. A box on the robot's
    /// side and one east of the wall (out of the robot's reach) are not, no target needs no box, and the
    /// plug pushed through the gap opens the far side.
    #[test]
    fn only_the_box_in_the_gap_stands_between_the_robot_and_the_far_side() {
        use arbornav_core::{RobotSpec, RobotState, Vec3};
        let area = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(8.0, 0.0),
            Vec2::new(8.0, 6.0),
            Vec2::new(0.0, 6.0),
        ];
        let objects = vec![
            ModelObject::new_wall("wall_s", rect(4.0, 0.0, 4.3, 2.4), 1.0),
            ModelObject::new_wall("wall_n", rect(4.0, 3.6, 4.3, 6.0), 1.0),
            ModelObject::new_box("plug", Vec2::new(4.15, 3.0), Vec3::new(0.6, 1.2, 0.2), true),
            ModelObject::new_box("west", Vec2::new(2.0, 1.0), Vec3::new(0.6, 0.6, 0.2), true),
            ModelObject::new_box("east", Vec2::new(6.0, 1.0), Vec3::new(0.6, 0.6, 0.2), true),
        ];
        let robot = RobotState {
            position_m: Vec3::new(1.0, 3.0, 0.0),
            yaw_rad: 0.0,
            standing_on: None,
        };
        let m = SceneModel::new(
            area,
            rect(0.0, 0.0, 8.0, 6.0),
            RobotSpec::default(),
            robot,
            objects,
        );
        let far = Vec2::new(6.5, 4.5);
        assert!(m.walk_path(m.robot.position_m.xy(), far).is_none());
        assert_eq!(m.boxes_between(&[far]), vec![ObjectId::new("plug")]);
        // The far side is empty of targets here: nothing opens a walk to nothing.
        assert!(m.boxes_between(&[]).is_empty());
        // Pushed through the gap, the plug opens it: the far side is reachable.
        let mut open = m.clone();
        open.apply(&Primitive::push_to("plug", Target::point(5.5, 3.0)))
            .expect("the plug can be pushed east out of the gap");
        assert!(open.walk_path(open.robot.position_m.xy(), far).is_some());
    }
}
