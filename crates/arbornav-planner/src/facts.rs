//! The facts block: the one JSON object each prompt carries, and from which the offline backend answers.
//!
//! Everything a role needs and nothing more, compactly: numbers rounded to centimetres, vectors as arrays,
//! defaults omitted. The same types parse the block back (the offline backend does), so the block is the
//! whole contract between the planner and a model: a backend that answers from it alone cannot cheat.
//!
//! It stays one file (about 880 lines before its tests): the facts types are the prompts' schema, and the
//! versions (v1 to v5) derive from one another's fields; one file shows what each version adds.

use arbornav_core::{
    FailureReason, Movability, ObjectId, ObjectKind, Observation, PerceivedObject, Primitive, Rect,
    RobotSpec, RobotState, Side, Target, TaskSpec, Vec2, Vec3,
};
use arbornav_rules::SceneModel;
use arbornav_trace::NodeId;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Rounds to centimetres (and `-0` to `0`), so that prompts are short and stable.
pub(crate) fn cm(v: f64) -> f64 {
    let r = (v * 100.0).round() / 100.0;
    if r == 0.0 { 0.0 } else { r }
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// A number as short as JSON allows: whole numbers without ".0" (one token less each, and prompts are
/// mostly numbers).
fn num(v: f64) -> serde_json::Value {
    if v.fract() == 0.0 && v.abs() < 1e12 {
        serde_json::Value::from(v as i64)
    } else {
        serde_json::Value::from(v)
    }
}

fn compact<S: serde::Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    num(*v).serialize(s)
}

fn compact_opt<S: serde::Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
    v.map(num).serialize(s)
}

fn compact_arr<S: serde::Serializer, const N: usize>(
    v: &[f64; N],
    s: S,
) -> Result<S::Ok, S::Error> {
    v.iter().map(|x| num(*x)).collect::<Vec<_>>().serialize(s)
}

fn compact_polygon<S: serde::Serializer>(v: &[[f64; 2]], s: S) -> Result<S::Ok, S::Error> {
    v.iter()
        .map(|[x, y]| [num(*x), num(*y)])
        .collect::<Vec<_>>()
        .serialize(s)
}

/// The robot: where it is and the limits that matter for planning.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotFacts {
    /// Footprint centre x, y and the height of the surface it stands on, metres.
    #[serde(serialize_with = "compact_arr")]
    pub at_m: [f64; 3],
    /// The object it stands on, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub on: Option<ObjectId>,
    /// Length, width, height, metres.
    #[serde(serialize_with = "compact_arr")]
    pub size_m: [f64; 3],
    #[serde(serialize_with = "compact")]
    pub max_climb_m: f64,
    /// How far the robot may stand from an object's footprint to climb it, metres.
    #[serde(serialize_with = "compact")]
    pub reach_m: f64,
    #[serde(serialize_with = "compact")]
    pub walk_m_s: f64,
    #[serde(serialize_with = "compact")]
    pub push_m_s: f64,
    /// Prompts v2: heading, degrees counter-clockwise from east (+x).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "compact_opt"
    )]
    pub heading_deg: Option<f64>,
    /// Prompts v2: objects are seen within this distance of the robot, metres...
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "compact_opt"
    )]
    pub sensing_range_m: Option<f64>,
    /// ...and within this horizontal field of view centred on the heading, degrees.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "compact_opt"
    )]
    pub fov_deg: Option<f64>,
    /// Prompts v2: the narrowest gap the robot walks through, metres (twice its clearance radius).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "compact_opt"
    )]
    pub passes_gap_m: Option<f64>,
    /// Objects it could climb onto from where it stands now, without walking first (computed from the
    /// estimates).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub climbable_now: Vec<ObjectId>,
}

/// One perceived object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectFacts {
    pub id: ObjectId,
    pub kind: ObjectKind,
    /// Colour name; omitted when the id already starts with it ("red_box").
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub colour: String,
    /// Estimated extents x, y, z, metres.
    #[serde(serialize_with = "compact_arr")]
    pub size_m: [f64; 3],
    /// Estimated footprint centre x, y, metres.
    #[serde(serialize_with = "compact_arr")]
    pub at_m: [f64; 2],
    /// Height of the object's base above the ground, metres (omitted on the ground).
    #[serde(default, skip_serializing_if = "is_zero", serialize_with = "compact")]
    pub z_m: f64,
    /// Boxes only (walls and the platform never move).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub movable: Option<Movability>,
    /// One standard deviation of the size estimate, metres (omitted when below 1 cm).
    #[serde(default, skip_serializing_if = "is_small", serialize_with = "compact")]
    pub sigma_m: f64,
    /// One standard deviation of the position estimate (x and y each), metres (omitted below 1 cm).
    #[serde(default, skip_serializing_if = "is_small", serialize_with = "compact")]
    pub sigma_xy_m: f64,
    /// Geometry computed from the estimates (prompts v2), so that a model need not do the arithmetic.
    #[serde(default, flatten, skip_serializing_if = "Option::is_none")]
    pub derived: Option<DerivedFacts>,
}

/// What the planner computes for one object from the estimates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DerivedFacts {
    /// Footprint edges: west x, east x, south y, north y, metres.
    #[serde(serialize_with = "compact_arr")]
    pub edges_m: [f64; 4],
    /// Height of the top above the ground, metres.
    #[serde(serialize_with = "compact")]
    pub top_m: f64,
    /// Distance from the robot's centre to the footprint, metres (0 when standing on it).
    #[serde(serialize_with = "compact")]
    pub dist_m: f64,
    /// How far the top is above the robot's level, metres (negative: below).
    #[serde(serialize_with = "compact")]
    pub rise_m: f64,
    /// How far the goal's top is above this object's top, metres (boxes only, once the goal is seen).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_rise_m: Option<f64>,
    /// The sides the robot can walk to now (`walk_to beside`) without pushing anything.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub walk_sides: Vec<Side>,
}

/// A narrow free gap between two objects' footprints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GapFact {
    pub between: [ObjectId; 2],
    /// The axis the gap is measured along ("x": the objects are side by side east-west).
    pub along: String,
    #[serde(serialize_with = "compact")]
    pub gap_m: f64,
}

/// Gaps wider than this are not listed, metres.
const MAX_LISTED_GAP_M: f64 = 1.2;

fn is_small(v: &f64) -> bool {
    *v < 0.005
}

/// The scene as the robot believes it: what every role shares.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneFacts {
    /// The object whose top is the goal.
    pub goal: ObjectId,
    /// The feasible area, a polygon of x, y vertices, metres (the world bounds are its bounding box).
    #[serde(serialize_with = "compact_polygon")]
    pub area_m: Vec<[f64; 2]>,
    pub robot: RobotFacts,
    /// Every object seen so far, sorted by id.
    pub objects: Vec<ObjectFacts>,
    /// The estimated height of the goal's top, metres (prompts v2; absent while the goal is unseen).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_top_m: Option<f64>,
    /// Whether the goal has been seen (prompts v2 says so explicitly when it has not).
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub goal_seen: bool,
    /// Free gaps narrower than 1.2 m between neighbouring footprints (prompts v2).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gaps: Vec<GapFact>,
    /// Prompts v3: centres of the 1 m cells of the area that no observation has covered yet.
    #[serde(
        default,
        skip_serializing_if = "Vec::is_empty",
        serialize_with = "compact_polygon"
    )]
    pub unseen_m: Vec<[f64; 2]>,
    /// Prompts v4: walks that would end facing unseen cells, best first ([`SceneFacts::new_v4`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub looks: Vec<LookFact>,
}

/// Prompts v4: a walk that would end facing cells of `unseen_m`, as the offline backend rates its own looks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LookFact {
    /// The point target of the walk, metres.
    pub walk_to: [f64; 2],
    /// The heading the walk would end in (along its last leg), degrees.
    pub facing_deg: f64,
    /// How many cells of `unseen_m` would come into view.
    pub reveals: usize,
    /// How many of those lie near the goal (omitted when none).
    #[serde(default, skip_serializing_if = "is_zero_count")]
    pub near_goal: usize,
    /// The walk's estimated time, seconds.
    pub s: f64,
}

fn is_zero_count(n: &usize) -> bool {
    *n == 0
}

fn yes() -> bool {
    true
}

fn is_true(b: &bool) -> bool {
    *b
}

impl SceneFacts {
    /// The facts of an observation. `learned` overrides perceived movability where the episode has learned
    /// it by pushing (a failed push says immovable, a successful one movable).
    pub fn new(
        task: &TaskSpec,
        obs: &Observation,
        learned: &BTreeMap<ObjectId, Movability>,
    ) -> Self {
        let r = &task.robot;
        let p = obs.robot.position_m;
        Self {
            goal: task.goal_object.clone(),
            area_m: task.area.iter().map(|v| [cm(v.x), cm(v.y)]).collect(),
            robot: RobotFacts {
                at_m: [cm(p.x), cm(p.y), cm(p.z)],
                on: obs.robot.standing_on.clone(),
                size_m: [cm(r.length_m), cm(r.width_m), cm(r.height_m)],
                max_climb_m: cm(r.max_climb_m),
                reach_m: cm(r.reach_m),
                walk_m_s: cm(r.walk_speed_m_s),
                push_m_s: cm(r.push_speed_m_s),
                heading_deg: None,
                sensing_range_m: None,
                fov_deg: None,
                passes_gap_m: None,
                climbable_now: Vec::new(),
            },
            objects: {
                let mut objects: Vec<ObjectFacts> = obs
                    .objects
                    .iter()
                    .map(|o| ObjectFacts {
                        id: o.id.clone(),
                        kind: o.kind,
                        colour: if o.id.as_str().starts_with(o.colour.as_str()) {
                            String::new()
                        } else {
                            o.colour.clone()
                        },
                        size_m: [cm(o.size_m.x), cm(o.size_m.y), cm(o.size_m.z)],
                        at_m: [cm(o.position_m.x), cm(o.position_m.y)],
                        z_m: cm(o.position_m.z),
                        movable: (o.kind == ObjectKind::Box).then(|| {
                            match (o.movable, learned.get(&o.id)) {
                                (Movability::Unknown, Some(m)) => *m,
                                (m, _) => m,
                            }
                        }),
                        sigma_m: cm(o.size_sigma_m),
                        sigma_xy_m: 0.0,
                        derived: None,
                    })
                    .collect();
                objects.sort_by(|a, b| a.id.cmp(&b.id));
                objects
            },
            goal_top_m: None,
            goal_seen: true,
            gaps: Vec::new(),
            unseen_m: Vec::new(),
            looks: Vec::new(),
        }
    }

    /// The facts of prompts version 2: [`SceneFacts::new`] plus what the planner computes from the
    /// estimates (edges, tops, rises, distances, reachable sides, narrow gaps, what can be climbed now),
    /// the robot's heading and sensing, position uncertainty, and the goal's estimated top.
    pub fn new_v2(
        task: &TaskSpec,
        obs: &Observation,
        learned: &BTreeMap<ObjectId, Movability>,
    ) -> Self {
        Self::with_geometry(task, obs, learned).0
    }

    /// The facts of prompts version 3: [`SceneFacts::new_v2`] plus `unseen_m`, the cells of the area no
    /// pose in `poses` (every pose an observation was made from) has covered ([`unseen_cells`]).
    pub fn new_v3(
        task: &TaskSpec,
        obs: &Observation,
        learned: &BTreeMap<ObjectId, Movability>,
        poses: &[(Vec3, f64)],
    ) -> Self {
        let (mut facts, belief) = Self::with_geometry(task, obs, learned);
        facts.unseen_m = unseen_cells(&task.area, poses, &belief, &task.robot, CellRule::Centre);
        facts
    }

    /// The facts of prompts version 4: [`SceneFacts::new_v3`] plus `looks`, at most [`MAX_LOOKS`] walks that
    /// would end facing cells of `unseen_m`, best first, rated as the offline backend rates its own looks
    /// (`looks.rs`) on the belief these facts describe.
    pub fn new_v4(
        task: &TaskSpec,
        obs: &Observation,
        learned: &BTreeMap<ObjectId, Movability>,
        poses: &[(Vec3, f64)],
    ) -> Self {
        let (mut facts, belief) = Self::with_geometry(task, obs, learned);
        facts.unseen_m = unseen_cells(&task.area, poses, &belief, &task.robot, CellRule::Whole);
        facts.add_looks(&belief);
        facts
    }

    /// The facts of prompts version 5: `unseen_m` by [`CellRule::Whole`] for every role, without the
    /// cells the robot stood in at any pose of `poses` ([`without_cells_stood_in`]); `looks` (as in
    /// [`SceneFacts::new_v4`]) when `with_looks`, for the roles that write plans.
    pub fn new_v5(
        task: &TaskSpec,
        obs: &Observation,
        learned: &BTreeMap<ObjectId, Movability>,
        poses: &[(Vec3, f64)],
        with_looks: bool,
    ) -> Self {
        let (mut facts, belief) = Self::with_geometry(task, obs, learned);
        facts.unseen_m = without_cells_stood_in(
            unseen_cells(&task.area, poses, &belief, &task.robot, CellRule::Whole),
            poses,
        );
        if with_looks {
            facts.add_looks(&belief);
        }
        facts
    }

    /// Fills `looks` from `unseen_m`, on the belief these facts describe.
    fn add_looks(&mut self, belief: &SceneModel) {
        let unseen: Vec<Vec2> = self
            .unseen_m
            .iter()
            .map(|c| Vec2::new(c[0], c[1]))
            .collect();
        self.looks = crate::looks::ranked_looks(belief, &self.goal, &unseen, MAX_LOOKS)
            .into_iter()
            .map(|l| LookFact {
                walk_to: [cm(l.to.x), cm(l.to.y)],
                facing_deg: cm(l.end.yaw_rad.to_degrees()).round(),
                reveals: l.cells,
                near_goal: l.near_goal,
                s: (l.duration_s * 10.0).round() / 10.0,
            })
            .collect();
    }

    /// The v2 facts and the belief model they were computed on.
    fn with_geometry(
        task: &TaskSpec,
        obs: &Observation,
        learned: &BTreeMap<ObjectId, Movability>,
    ) -> (Self, SceneModel) {
        let mut facts = Self::new(task, obs, learned);
        let r = &task.robot;
        facts.robot.heading_deg = Some(cm(obs.robot.yaw_rad.to_degrees()).round());
        facts.robot.sensing_range_m = Some(cm(r.sensing_range_m));
        facts.robot.fov_deg = Some(cm(r.fov_deg));
        facts.robot.passes_gap_m = Some(cm(2.0 * r.clearance_radius_m()));
        for o in &mut facts.objects {
            if let Some(p) = obs.objects.iter().find(|p| p.id == o.id) {
                o.sigma_xy_m = cm(p.position_sigma_m);
            }
        }
        // The geometry is computed on the very numbers the prompt shows (rounded), so that a model that
        // checks it by hand agrees.
        let belief = SceneModel::from_observation(
            &facts.to_task(task.max_primitives),
            &facts.to_observation(),
        );
        let level = belief.robot.position_m.z;
        let here = belief.robot.position_m.xy();
        let goal_top = belief.object(&facts.goal).map(|g| g.top_m());
        facts.goal_seen = goal_top.is_some();
        facts.goal_top_m = goal_top.map(cm);
        // Every walk beside an object and every climb, checked on the one belief at once: per object in
        // order, its four walks (on the ground, not for a wall), then its climb.
        let on_ground = belief.robot.standing_on.is_none();
        let walks_beside = |o: &ObjectFacts| on_ground && o.kind != ObjectKind::Wall;
        let mut checks = Vec::new();
        for o in facts
            .objects
            .iter()
            .filter(|o| belief.object(&o.id).is_some())
        {
            if walks_beside(o) {
                checks.extend(Side::ALL.into_iter().map(|side| Primitive::WalkTo {
                    target: Target::Beside {
                        object: o.id.clone(),
                        side,
                    },
                }));
            }
            checks.push(Primitive::ClimbOnto {
                object: o.id.clone(),
            });
        }
        let mut ok = belief.feasible_each(&checks).into_iter();
        for o in &mut facts.objects {
            let Some(m) = belief.object(&o.id) else {
                continue;
            };
            let f = &m.footprint;
            let on_it = belief.robot.standing_on.as_ref() == Some(&o.id);
            let walk_sides: Vec<Side> = if walks_beside(o) {
                Side::ALL
                    .into_iter()
                    .filter(|_| ok.next() == Some(true))
                    .collect()
            } else {
                Vec::new()
            };
            let climbable = ok.next() == Some(true);
            o.derived = Some(DerivedFacts {
                edges_m: [cm(f.min.x), cm(f.max.x), cm(f.min.y), cm(f.max.y)],
                top_m: cm(m.top_m()),
                dist_m: if on_it {
                    0.0
                } else {
                    cm(f.distance_to_point(here))
                },
                rise_m: cm(m.top_m() - level),
                goal_rise_m: match (o.kind, goal_top) {
                    (ObjectKind::Box, Some(g)) => Some(cm(g - m.top_m())),
                    _ => None,
                },
                walk_sides,
            });
            if climbable {
                facts.robot.climbable_now.push(o.id.clone());
            }
        }
        facts.gaps = gaps(&belief.objects);
        (facts, belief)
    }

    pub fn object(&self, id: &ObjectId) -> Option<&ObjectFacts> {
        self.objects.iter().find(|o| &o.id == id)
    }

    pub fn area(&self) -> Vec<Vec2> {
        self.area_m.iter().map(|[x, y]| Vec2::new(*x, *y)).collect()
    }

    /// The task these facts describe, rebuilt (for a belief model). Fields the facts do not carry get the
    /// defaults of [`RobotSpec`]; they do not matter for planning.
    pub fn to_task(&self, max_primitives: u32) -> TaskSpec {
        let [l, w, h] = self.robot.size_m;
        let xs = self.area_m.iter().map(|v| v[0]);
        let ys = self.area_m.iter().map(|v| v[1]);
        let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        let (y0, y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
        TaskSpec {
            name: String::new(),
            instruction: String::new(),
            goal_object: self.goal.clone(),
            bounds: Rect {
                min: Vec2::new(x0, y0),
                max: Vec2::new(x1, y1),
            },
            area: self.area(),
            robot: RobotSpec {
                length_m: l,
                width_m: w,
                height_m: h,
                max_climb_m: self.robot.max_climb_m,
                reach_m: self.robot.reach_m,
                walk_speed_m_s: self.robot.walk_m_s,
                push_speed_m_s: self.robot.push_m_s,
                ..RobotSpec::default()
            },
            max_primitives,
        }
    }

    /// The observation these facts describe, rebuilt (for a belief model): every object visible, estimates
    /// taken at face value.
    pub fn to_observation(&self) -> Observation {
        let [x, y, z] = self.robot.at_m;
        Observation {
            step: 0,
            time_s: 0.0,
            robot: RobotState {
                position_m: Vec3::new(x, y, z),
                yaw_rad: 0.0,
                standing_on: self.robot.on.clone(),
            },
            objects: self
                .objects
                .iter()
                .map(|o| PerceivedObject {
                    id: o.id.clone(),
                    kind: o.kind,
                    colour: if o.colour.is_empty() {
                        o.id.as_str()
                            .split('_')
                            .next()
                            .unwrap_or_default()
                            .to_owned()
                    } else {
                        o.colour.clone()
                    },
                    size_m: Vec3::new(o.size_m[0], o.size_m[1], o.size_m[2]),
                    position_m: Vec3::new(o.at_m[0], o.at_m[1], o.z_m),
                    size_sigma_m: o.sigma_m,
                    position_sigma_m: o.sigma_xy_m,
                    movable: o.movable.unwrap_or(if o.kind == ObjectKind::Box {
                        Movability::Unknown
                    } else {
                        Movability::Immovable
                    }),
                    visible: true,
                    last_seen_step: 0,
                })
                .collect(),
            new_objects: Vec::new(),
            revised_objects: Vec::new(),
            seen_on_the_way: Vec::new(),
        }
    }
}

/// Side of the cells of [`unseen_cells`], metres.
pub const UNSEEN_CELL_M: f64 = 1.0;
/// Most looks listed in the facts of prompts v4.
pub const MAX_LOOKS: usize = 4;

/// Height above the ground of the lowest thing worth seeing (a low box's top), metres: a cell counts as
/// seen when a line from the robot's eye to this height over the cell's centre passes over everything in
/// between.
const SEEN_TARGET_Z_M: f64 = 0.1;

/// The centres of the [`UNSEEN_CELL_M`] cells of `area` (inside the polygon) that no pose in `poses`
/// (footprint centre with level, heading) has covered: within `spec.sensing_range_m` and `spec.fov_deg`
/// and not hidden behind an object of `belief` whose estimated top is above the line from the eye (the
/// robot's height above its level) to a low object over the cell. Cells whose centre lies inside a known
/// footprint are left out. Sorted by y, then x.
pub fn unseen_cells(
    area: &[Vec2],
    poses: &[(Vec3, f64)],
    belief: &SceneModel,
    spec: &RobotSpec,
    rule: CellRule,
) -> Vec<[f64; 2]> {
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for v in area {
        (x0, y0, x1, y1) = (x0.min(v.x), y0.min(v.y), x1.max(v.x), y1.max(v.y));
    }
    if !(x0.is_finite() && y0.is_finite() && x1.is_finite() && y1.is_finite()) {
        return Vec::new();
    }
    let half_fov = spec.fov_deg.to_radians() / 2.0;
    let nx = ((x1 - x0) / UNSEEN_CELL_M).ceil().clamp(0.0, 200.0) as usize;
    let ny = ((y1 - y0) / UNSEEN_CELL_M).ceil().clamp(0.0, 200.0) as usize;
    let mut out = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let c = Vec2::new(
                x0 + (i as f64 + 0.5) * UNSEEN_CELL_M,
                y0 + (j as f64 + 0.5) * UNSEEN_CELL_M,
            );
            if !arbornav_core::point_in_polygon(c, area)
                || belief.objects.iter().any(|o| o.footprint.contains(c))
            {
                continue;
            }
            let seen = rule.points(c, area, belief).all(|p| {
                poses
                    .iter()
                    .any(|pose| covers(*pose, p, belief, spec, half_fov))
            });
            if !seen {
                out.push([cm(c.x), cm(c.y)]);
            }
        }
    }
    out
}

/// `cells` (centres of [`UNSEEN_CELL_M`] cells, as [`unseen_cells`] gives them) without those the robot's
/// centre stood in at one of `poses` (prompts v5): the robot has been there, and under
/// [`CellRule::Whole`] the corners of the cell behind it, outside the field of view, kept it listed as
/// unexplored, so a model was offered to look at where it stood.
pub fn without_cells_stood_in(mut cells: Vec<[f64; 2]>, poses: &[(Vec3, f64)]) -> Vec<[f64; 2]> {
    let half = UNSEEN_CELL_M / 2.0;
    cells.retain(|c| {
        !poses
            .iter()
            .any(|(p, _)| (p.x - c[0]).abs() <= half && (p.y - c[1]).abs() <= half)
    });
    cells
}

/// How much of a cell of [`unseen_cells`] observations must cover for it to count as seen.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellRule {
    /// Its centre (prompts v3).
    Centre,
    /// Its centre and the four points [`CELL_SAMPLE_OFFSET`] of a side from it along both axes (prompts
    /// v4), each by some pose; points inside a known footprint or outside the area need no covering. With
    /// the centre alone, a 0.6 m box standing off a cell's centre, at the edge of the field of view, stayed
    /// unseen in a cell counted seen, and no look went back to it (S3, with a capable model).
    Whole,
}

/// How far from a cell's centre, in each axis and as a share of its side, [`CellRule::Whole`] samples it.
pub const CELL_SAMPLE_OFFSET: f64 = 0.3;

impl CellRule {
    /// The points of the cell centred at `c` that must be covered.
    pub(crate) fn points<'a>(
        self,
        c: Vec2,
        area: &'a [Vec2],
        belief: &'a SceneModel,
    ) -> impl Iterator<Item = Vec2> + 'a {
        let d = CELL_SAMPLE_OFFSET * UNSEEN_CELL_M;
        let offsets: &[(f64, f64)] = match self {
            CellRule::Centre => &[(0.0, 0.0)],
            CellRule::Whole => &[
                (0.0, 0.0),
                (-1.0, -1.0),
                (1.0, -1.0),
                (-1.0, 1.0),
                (1.0, 1.0),
            ],
        };
        offsets
            .iter()
            .map(move |(i, j)| Vec2::new(c.x + i * d, c.y + j * d))
            .enumerate()
            .filter(move |(k, p)| {
                *k == 0
                    || (arbornav_core::point_in_polygon(*p, area)
                        && !belief.objects.iter().any(|o| o.footprint.contains(*p)))
            })
            .map(|(_, p)| p)
    }
}

/// Whether a pose (footprint centre with level, heading) covers the point `c`: within the sensing range and
/// the field of view (`half_fov`, radians), and not hidden behind an object of `belief` whose estimated top
/// is above the line from the eye to a low object over `c` (the rule of [`unseen_cells`]).
pub fn covers(
    (p, yaw): (Vec3, f64),
    c: Vec2,
    belief: &SceneModel,
    spec: &RobotSpec,
    half_fov: f64,
) -> bool {
    let from = p.xy();
    let d = c - from;
    let dist = d.length();
    if dist > spec.sensing_range_m {
        return false;
    }
    if dist > 1e-6 && half_fov < std::f64::consts::PI - 1e-9 {
        let bearing = arbornav_core::wrap_angle(d.y.atan2(d.x) - yaw);
        if bearing.abs() > half_fov {
            return false;
        }
    }
    let eye = p.z + spec.height_m;
    !belief.objects.iter().any(|o| {
        !o.footprint.contains(from)
            && o.footprint
                .segment_entry(from, c)
                .is_some_and(|t| o.top_m() > eye - (eye - SEEN_TARGET_Z_M) * t)
    })
}

/// Free gaps narrower than [`MAX_LISTED_GAP_M`] between footprints that face each other (their extents
/// overlap across the gap), sorted by the objects' ids.
fn gaps(objects: &[arbornav_rules::ModelObject]) -> Vec<GapFact> {
    let mut out = Vec::new();
    for (i, a) in objects.iter().enumerate() {
        for b in &objects[i + 1..] {
            let (fa, fb) = (&a.footprint, &b.footprint);
            let overlap_y = fa.min.y.max(fb.min.y) < fa.max.y.min(fb.max.y);
            let overlap_x = fa.min.x.max(fb.min.x) < fa.max.x.min(fb.max.x);
            let gap = |lo_a: f64, hi_a: f64, lo_b: f64, hi_b: f64| (lo_b - hi_a).max(lo_a - hi_b);
            let candidates = [
                (overlap_y, "x", gap(fa.min.x, fa.max.x, fb.min.x, fb.max.x)),
                (overlap_x, "y", gap(fa.min.y, fa.max.y, fb.min.y, fb.max.y)),
            ];
            for (faces, along, g) in candidates {
                if faces && (0.0..MAX_LISTED_GAP_M).contains(&g) {
                    out.push(GapFact {
                        between: [a.id.clone(), b.id.clone()],
                        along: along.to_owned(),
                        gap_m: cm(g),
                    });
                }
            }
        }
    }
    out
}

/// A primitive that failed, and why.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FailedFact {
    /// The primitive (`p` in the prompt's JSON, to keep the facts block short).
    #[serde(rename = "p")]
    pub primitive: Primitive,
    pub why: FailureReason,
    /// Whether it failed from the robot's current state (so repeating it now would fail again).
    #[serde(default, skip_serializing_if = "is_false")]
    pub here: bool,
}

/// One tree node as a prompt shows it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NodeFact {
    pub id: NodeId,
    pub parent: NodeId,
    /// The node's primitive (`p` in the prompt's JSON).
    #[serde(rename = "p")]
    pub primitive: Primitive,
}

/// The proposer's facts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProposerFacts {
    pub instruction: String,
    /// How many alternative plans to propose.
    pub k: u32,
    /// Most primitives a plan may have (what is left of the episode's budget).
    pub max_steps: u32,
    /// The skill library: name → parameters and limits.
    pub skills: BTreeMap<String, String>,
    #[serde(flatten)]
    pub scene: SceneFacts,
    /// Primitives that failed so far this episode.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub failed: Vec<FailedFact>,
    /// The advisor's suggestion, when this is a replan it asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub suggestion: Option<String>,
    /// Prompts v2: why the previous proposal's answers were refused.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rejected: Vec<String>,
}

/// The evaluator's facts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvaluatorFacts {
    #[serde(flatten)]
    pub scene: SceneFacts,
    /// The node the robot is at.
    pub current: NodeId,
    /// The nodes to rate and their pending ancestors below `current`, sorted by id.
    pub nodes: Vec<NodeFact>,
    /// The ids to rate.
    pub rate: Vec<NodeId>,
    /// Prompts v2: primitives the episode may still execute.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps_left: Option<u32>,
}

/// What the last executed primitive did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LastStep {
    /// The primitive (`p` in the prompt's JSON).
    #[serde(rename = "p")]
    pub primitive: Primitive,
    /// `None` on success.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failed: Option<FailureReason>,
    pub detail: String,
}

/// The advisor's facts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdvisorFacts {
    #[serde(flatten)]
    pub scene: SceneFacts,
    pub last: LastStep,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub new_objects: Vec<ObjectId>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub revised: Vec<ObjectId>,
    /// The rest of the current plan, in order.
    pub plan: Vec<Primitive>,
    /// Primitives the episode may still execute.
    pub steps_left: u32,
    /// Prompts v2: the other pending plans in the tree, best first.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub alternatives: Vec<Vec<Primitive>>,
}

/// The arborist's facts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArboristFacts {
    #[serde(flatten)]
    pub scene: SceneFacts,
    pub last: LastStep,
    /// The advisor's suggestion.
    pub suggestion: String,
    pub current: NodeId,
    /// Every pending node below `current`, sorted by id.
    pub nodes: Vec<NodeFact>,
    /// The selected skeleton before the edit.
    pub skeleton: Vec<NodeId>,
    /// Most branches to add.
    pub k: u32,
    pub max_steps: u32,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub failed: Vec<FailedFact>,
}

/// The skill library as the proposer sees it, with the robot's limits filled in. Prompts v2 state the
/// rules in the system message, so the library lists only each skill's parameters.
pub(crate) fn skill_library(
    robot: &RobotSpec,
    skills: &[arbornav_core::SkillKind],
    version: crate::PromptVersion,
) -> BTreeMap<String, String> {
    use arbornav_core::SkillKind;
    skills
        .iter()
        .map(|s| {
            let text = match s {
                _ if version >= crate::PromptVersion::V2 => match s {
                    SkillKind::WalkTo => "target",
                    SkillKind::PushTo => "object,target",
                    SkillKind::ClimbOnto => "object",
                }
                .to_owned(),
                SkillKind::WalkTo => "target; walks around obstacles on the current level".to_owned(),
                SkillKind::PushTo => "object,target; movable box, robot on the ground, free path and spot; robot \
                                      ends behind the box"
                    .to_owned(),
                SkillKind::ClimbOnto => format!(
                    "object; robot within {} m of it, rise 0..{} m, top at least {} m wide; not walls",
                    num(cm(robot.reach_m)),
                    num(cm(robot.max_climb_m)),
                    num(cm(robot.width_m))
                ),
            };
            (s.as_str().to_owned(), text)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 10 × 4 m room, the robot at (1, 2) facing east, a wall 1 m tall across x 4..4.4, y 1..3: the
    /// cells right in front are seen, those behind the wall and those behind the robot are not; a look
    /// from beyond the wall covers them.
    #[test]
    fn unseen_cells_follow_range_field_of_view_and_what_hides_them() {
        use arbornav_core::RobotState;
        use arbornav_rules::ModelObject;
        let area = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(10.0, 0.0),
            Vec2::new(10.0, 4.0),
            Vec2::new(0.0, 4.0),
        ];
        let spec = RobotSpec::default();
        let wall = ModelObject::new_wall(
            "wall",
            Rect {
                min: Vec2::new(4.0, 1.0),
                max: Vec2::new(4.4, 3.0),
            },
            1.0,
        );
        let belief = SceneModel::new(
            area.clone(),
            Rect {
                min: Vec2::new(0.0, 0.0),
                max: Vec2::new(10.0, 4.0),
            },
            spec.clone(),
            RobotState {
                position_m: Vec3::new(1.0, 2.0, 0.0),
                yaw_rad: 0.0,
                standing_on: None,
            },
            vec![wall],
        );
        let unseen =
            |poses: &[(Vec3, f64)]| unseen_cells(&area, poses, &belief, &spec, CellRule::Centre);
        let here = [(Vec3::new(1.0, 2.0, 0.0), 0.0)];
        let cells = unseen(&here);
        assert!(!cells.contains(&[2.5, 2.5]), "in front, in view: {cells:?}");
        assert!(
            cells.contains(&[6.5, 1.5]) && cells.contains(&[6.5, 2.5]),
            "behind the wall"
        );
        assert!(
            cells.contains(&[0.5, 0.5]),
            "behind the robot, outside the field of view"
        );
        let beyond = [here[0], (Vec3::new(5.0, 2.0, 0.0), 0.0)];
        let after = unseen(&beyond);
        assert!(
            !after.contains(&[6.5, 2.5]),
            "seen from beyond the wall: {after:?}"
        );
        assert!(after.len() < cells.len());
        // no poses: every cell outside a footprint is unseen
        assert_eq!(unseen(&[]).len(), 40);
    }

    /// The cells a pose stood in leave the list (on a boundary, both neighbours do); others stay.
    #[test]
    fn cells_stood_in_are_not_unseen() {
        let cells = vec![[0.5, 0.5], [1.5, 0.5], [2.5, 0.5], [1.5, 1.5]];
        let poses = [
            (Vec3::new(1.2, 0.7, 0.0), 0.0),
            (Vec3::new(2.0, 1.4, 0.2), 1.0),
        ];
        assert_eq!(
            without_cells_stood_in(cells.clone(), &poses),
            vec![[0.5, 0.5], [2.5, 0.5]]
        );
        assert_eq!(without_cells_stood_in(cells.clone(), &[]), cells);
    }

    #[test]
    fn rounding_is_to_centimetres_without_negative_zero() {
        assert_eq!(cm(1.234_9), 1.23);
        assert_eq!(cm(-0.001), 0.0);
        assert!(cm(-0.001).is_sign_positive());
        assert_eq!(cm(0.1 + 0.2), 0.3);
    }

    /// A corridor's exit, after the box that closed it was pushed out north-east: the robot faces north,
    /// and the cell north-east of it has its centre in view and its east part (where a box beside the
    /// platform's north side stands) out of the field of view. Counted by its centre (prompts v3) the cell is
    /// seen and no walk goes back to it (S3 with a capable model: no looks at the exit, the episode
    /// explored elsewhere until its steps ran out); counted whole (v4) it is unseen, and the looks, which
    /// may end in unseen cells, offer walks that face it.
    #[test]
    fn at_a_corridor_exit_the_looks_face_what_the_centre_rule_called_seen() {
        use arbornav_core::RobotState;
        use arbornav_rules::ModelObject;
        let area = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(10.0, 0.0),
            Vec2::new(10.0, 6.0),
            Vec2::new(0.0, 6.0),
        ];
        let spec = RobotSpec {
            sensing_range_m: 8.0,
            ..RobotSpec::default()
        };
        let wall = |id: &str, y: f64| {
            ModelObject::new_wall(id, Rect::from_center(Vec2::new(2.0, y), 4.0, 0.6), 1.0)
        };
        let objects = vec![
            wall("passage_north", 3.9),
            wall("passage_south", 2.1),
            ModelObject::new_box(
                "orange_box",
                Vec2::new(5.3, 3.67),
                Vec3::new(0.61, 0.59, 0.3),
                true,
            ),
            ModelObject::new_box(
                "purple_box",
                Vec2::new(4.26, 2.69),
                Vec3::new(0.57, 0.63, 0.3),
                true,
            ),
            ModelObject::new_platform(
                "platform",
                Vec2::new(7.52, 2.56),
                Vec3::new(1.97, 1.96, 0.36),
            ),
        ];
        let bounds = Rect {
            min: Vec2::new(0.0, 0.0),
            max: Vec2::new(10.0, 6.0),
        };
        let robot = RobotState {
            position_m: Vec3::new(5.3, 3.1, 0.0),
            yaw_rad: std::f64::consts::FRAC_PI_2,
            standing_on: None,
        };
        let belief = SceneModel::new(area.clone(), bounds, spec.clone(), robot, objects);
        let poses = [
            (Vec3::new(0.6, 3.0, 0.0), 0.0),
            (Vec3::new(5.3, 3.1, 0.0), std::f64::consts::FRAC_PI_2),
        ];
        let centre = unseen_cells(&area, &poses, &belief, &spec, CellRule::Centre);
        let whole = unseen_cells(&area, &poses, &belief, &spec, CellRule::Whole);
        assert!(!centre.contains(&[7.5, 4.5]), "{centre:?}");
        assert!(whole.contains(&[7.5, 4.5]), "{whole:?}");
        assert!(
            centre.iter().all(|c| whole.contains(c)),
            "whole counts no more as seen"
        );
        let unseen: Vec<Vec2> = whole.iter().map(|c| Vec2::new(c[0], c[1])).collect();
        let looks =
            crate::looks::ranked_looks(&belief, &ObjectId::from("platform"), &unseen, MAX_LOOKS);
        assert!(!looks.is_empty(), "no looks at the exit");
        assert!(
            looks.iter().any(|l| l.near_goal > 0),
            "a look reveals the platform's surroundings: {looks:?}"
        );
    }
}
