//! What a look would reveal: the unseen cells of the area a pose covers, and the walks that end facing
//! them. One piece of code serves the offline backend's exploring plans and the `looks` fact of prompts v4,
//! so the prompt tells a model what the offline backend itself would weigh.

use crate::facts::CellRule;
use arbornav_core::{ObjectId, Primitive, RobotState, Target, Vec2, point_in_polygon};
use arbornav_rules::{Plan, SceneModel};

/// Fewest unseen cells an exploring plan must bring into view for what it would reveal to decide.
pub(crate) const LOOK_MIN_CELLS: usize = 3;
/// Most look walks checked on the belief per proposal (each check is a path search).
pub(crate) const LOOK_CHECKS: usize = 8;
/// Most candidate points scored for a look (the grid is coarsened to stay under it).
pub(crate) const LOOK_POINTS: f64 = 400.0;
/// Seconds added to a plan's duration when rating what it reveals per second (so that a look of a few
/// cells right here does not outrank a wide one a little farther).
pub(crate) const LOOK_OVERHEAD_S: f64 = 5.0;

/// How far the heading a walk really ends in may differ from the one the belief predicts, radians: the
/// real path goes around what the belief does not know, and the estimates move the waypoints.
pub(crate) const LOOK_YAW_SLACK_RAD: f64 = 0.35;

/// How many of the `unseen` cells the robot of `m` covers from where it stands, facing where it faces, or
/// [`LOOK_YAW_SLACK_RAD`] to either side, whichever covers fewest: a look counts for what it reveals even if
/// the walk ends turned a little (a prediction that holds only for the exact heading makes the robot walk
/// back and forth between two places that each promise what they never show).
pub(crate) fn revealed(m: &SceneModel, unseen: &[(Vec2, usize)], rule: CellRule) -> usize {
    revealed_at(m, unseen, &m.robot, rule)
}

/// [`revealed`] for the robot state `robot` among the objects of `m`.
pub(crate) fn revealed_at(
    m: &SceneModel,
    unseen: &[(Vec2, usize)],
    robot: &RobotState,
    rule: CellRule,
) -> usize {
    [-LOOK_YAW_SLACK_RAD, 0.0, LOOK_YAW_SLACK_RAD]
        .iter()
        .map(|d| seen_from(m, unseen, (robot.position_m, robot.yaw_rad + d), rule))
        .min()
        .unwrap_or(0)
}

/// The weights of the `unseen` cells a robot at `pose` would cover (by `rule`, as a whole cell or its centre).
pub(crate) fn seen_from(
    m: &SceneModel,
    unseen: &[(Vec2, usize)],
    pose: (arbornav_core::Vec3, f64),
    rule: CellRule,
) -> usize {
    let half_fov = m.robot_spec.fov_deg.to_radians() / 2.0;
    unseen
        .iter()
        .filter(|(c, _)| {
            rule.points(*c, &m.area, m)
                .all(|p| crate::facts::covers(pose, p, m, &m.robot_spec, half_fov))
        })
        .map(|(_, w)| w)
        .sum()
}

/// How far from the goal's footprint an unseen cell counts as the goal's surroundings, metres.
pub(crate) const GOAL_SURROUNDINGS_M: f64 = 2.0;
/// The weight of an unseen cell in the goal's surroundings (others weigh 1): a box standing by the goal is
/// the cheapest stair, and what hides behind the goal is hidden from most places.
pub(crate) const GOAL_SURROUNDINGS_WEIGHT: usize = 3;

/// The unseen cells with their weights.
pub(crate) fn weighted(
    belief: &SceneModel,
    goal: &ObjectId,
    unseen: &[Vec2],
) -> Vec<(Vec2, usize)> {
    let goal = belief.object(goal);
    unseen
        .iter()
        .map(|c| {
            let near =
                goal.is_some_and(|g| g.footprint.distance_to_point(*c) <= GOAL_SURROUNDINGS_M);
            (*c, if near { GOAL_SURROUNDINGS_WEIGHT } else { 1 })
        })
        .collect()
}

/// Walks that end facing unseen cells: points of a grid over the area, rated first by the cells a robot
/// there would cover facing the way it walked (a straight line from here), then the best
/// [`LOOK_CHECKS`] checked on the belief and rated by the pose the walk really ends in (a path ends facing
/// along its last leg). Each with the (weighted) number of cells it reveals, at least [`LOOK_MIN_CELLS`],
/// and the robot state the walk ends in. A walk may end in an unseen cell: from a corridor's exit or
/// from past an occluding wall, the walks that face the unseen part of the area end in it. (Keeping to
/// seen cells, as the offline backend once did so that a walk would not run into what has not been
/// seen, left it walking back and forth behind a tall barrier on generated scenes: 68.6 % against
/// 74.4 % of the standard suite's solvable episodes, docs/offline-backend.md.)
pub(crate) fn look_walks(
    belief: &SceneModel,
    unseen: &[(Vec2, usize)],
    rule: CellRule,
) -> Vec<(usize, Plan, RobotState)> {
    let here = belief.robot.position_m;
    let (lo, hi) = (belief.bounds.min, belief.bounds.max);
    let step = (((hi.x - lo.x) * (hi.y - lo.y)).max(0.0) / LOOK_POINTS)
        .sqrt()
        .max(1.0);
    let speed = belief.robot_spec.walk_speed_m_s.max(0.1);
    let points: Vec<Vec2> = grid_points(belief, step)
        .into_iter()
        .filter(|p| {
            p.distance(here.xy()) > 1.0 && !belief.objects.iter().any(|o| o.footprint.contains(*p))
        })
        .collect();
    let mut candidates: Vec<(f64, Vec2)> = points
        .into_iter()
        .filter_map(|p| {
            let d = p - here.xy();
            let pose = (arbornav_core::Vec3::new(p.x, p.y, here.z), d.y.atan2(d.x));
            let gain = seen_from(belief, unseen, pose, rule);
            (gain >= LOOK_MIN_CELLS)
                .then(|| (gain as f64 / (d.length() / speed + LOOK_OVERHEAD_S), p))
        })
        .collect();
    candidates.sort_by(|a, b| {
        b.0.total_cmp(&a.0)
            .then(a.1.x.total_cmp(&b.1.x))
            .then(a.1.y.total_cmp(&b.1.y))
    });
    let walks: Vec<Primitive> = candidates
        .into_iter()
        .take(LOOK_CHECKS)
        .map(|(_, p)| Primitive::walk_to(Target::point(p.x, p.y)))
        .collect();
    // Which walks the robot can make, judged on one distance field first: A* to a point it cannot reach
    // searches the whole reachable area, and in a field of a hundred boxes that was a quarter of an
    // episode's time. A* then gives the path of each walk left, and so the heading it ends in.
    let feasible = belief.feasible_each(&walks);
    walks
        .into_iter()
        .zip(feasible)
        .filter(|(_, ok)| *ok)
        .filter_map(|(walk, _)| {
            // A walk moves no object: the objects of the belief hide what they hide from its end too.
            let e = belief.check(&walk).ok()?;
            let gain = revealed_at(belief, unseen, &e.robot, rule);
            (gain >= LOOK_MIN_CELLS).then(|| {
                (
                    gain,
                    Plan {
                        primitives: vec![walk],
                        cost_s: e.duration_s,
                    },
                    e.robot,
                )
            })
        })
        .collect()
}

/// Points of a grid of `step_m` inside the area, row by row, each on the 5 cm grid of targets (the
/// form the tree holds and the evaluator checks: see `propose`).
pub(crate) fn grid_points(belief: &SceneModel, step_m: f64) -> Vec<Vec2> {
    let (lo, hi) = (belief.bounds.min, belief.bounds.max);
    let snap = |v: f64| (v / arbornav_core::TARGET_GRID_M).round() * arbornav_core::TARGET_GRID_M;
    let mut points = Vec::new();
    let mut y = lo.y + step_m / 2.0;
    while y < hi.y {
        let mut x = lo.x + step_m / 2.0;
        while x < hi.x {
            let p = Vec2::new(snap(x), snap(y));
            if point_in_polygon(p, &belief.area) {
                points.push(p);
            }
            x += step_m;
        }
        y += step_m;
    }
    points
}

/// A walk that would end facing unseen cells, as [`ranked_looks`] rates it.
#[derive(Clone, Debug)]
pub(crate) struct Look {
    /// The walk's point target.
    pub to: Vec2,
    /// Where the walk ends and which way the robot then faces (on the belief).
    pub end: RobotState,
    /// The walk's time on the belief, seconds.
    pub duration_s: f64,
    /// How many of the unseen cells it brings into view (each cell once), and how many of those lie
    /// within [`GOAL_SURROUNDINGS_M`] of the goal's footprint.
    pub cells: usize,
    pub near_goal: usize,
}

/// The look walks of [`look_walks`] best first, at most `most`: by what they reveal per second (cells by
/// the goal weighted [`GOAL_SURROUNDINGS_WEIGHT`], [`LOOK_OVERHEAD_S`] added to the time), then by the
/// point. Empty when the robot stands on an object (it can only walk within that top) or nothing is unseen.
pub(crate) fn ranked_looks(
    belief: &SceneModel,
    goal: &ObjectId,
    unseen: &[Vec2],
    most: usize,
) -> Vec<Look> {
    if unseen.is_empty() || belief.robot.standing_on.is_some() {
        return Vec::new();
    }
    let w = weighted(belief, goal, unseen);
    let ones: Vec<(Vec2, usize)> = unseen.iter().map(|c| (*c, 1)).collect();
    let near: Vec<(Vec2, usize)> = w
        .iter()
        .filter(|(_, k)| *k == GOAL_SURROUNDINGS_WEIGHT)
        .map(|(c, _)| (*c, 1))
        .collect();
    let mut rated: Vec<(f64, Look)> = look_walks(belief, &w, CellRule::Whole)
        .into_iter()
        .filter_map(|(gain, plan, end)| {
            let Primitive::WalkTo {
                target: Target::Point { x, y },
            } = plan.primitives.first()?
            else {
                return None;
            };
            let look = Look {
                to: Vec2::new(*x, *y),
                cells: revealed_at(belief, &ones, &end, CellRule::Whole),
                near_goal: revealed_at(belief, &near, &end, CellRule::Whole),
                end,
                duration_s: plan.cost_s,
            };
            Some((gain as f64 / (plan.cost_s.max(0.0) + LOOK_OVERHEAD_S), look))
        })
        .collect();
    rated.sort_by(|a, b| {
        b.0.total_cmp(&a.0)
            .then(a.1.to.x.total_cmp(&b.1.to.x))
            .then(a.1.to.y.total_cmp(&b.1.to.y))
    });
    rated.into_iter().take(most).map(|(_, l)| l).collect()
}
