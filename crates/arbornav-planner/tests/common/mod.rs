//! A tiny perfect-controller environment for the planner's tests: ground truth is a core `SceneModel`
//! (the same skill rules as the simulator's perfect controller), perception is "within range and not
//! hidden behind something at least as tall". No physics engine.

#![allow(dead_code)]

use arbornav_core::{
    Environment, FailureReason, Movability, ObjectId, ObjectKind, Observation, PerceivedObject,
    Primitive, Rect, RobotSpec, RobotState, SkillOutcome, TaskSpec, Vec2, Vec3,
};
use arbornav_rules::{ModelObject, SceneModel};
use std::collections::{BTreeMap, BTreeSet};

pub struct ModelEnv {
    pub truth: SceneModel,
    pub task: TaskSpec,
    seen: BTreeSet<ObjectId>,
    learned: BTreeMap<ObjectId, Movability>,
    step: u32,
    time_s: f64,
    pub executed: Vec<(Primitive, Option<FailureReason>)>,
}

fn colour_of(id: &str) -> String {
    id.split('_').next().unwrap_or("grey").to_owned()
}

impl ModelEnv {
    pub fn new(name: &str, truth: SceneModel) -> Self {
        let task = TaskSpec {
            name: name.to_owned(),
            instruction: "Climb onto the top of the platform.".into(),
            goal_object: "platform".into(),
            bounds: truth.bounds,
            area: truth.area.clone(),
            robot: truth.robot_spec.clone(),
            max_primitives: 10,
        };
        Self {
            truth,
            task,
            seen: BTreeSet::new(),
            learned: BTreeMap::new(),
            step: 0,
            time_s: 0.0,
            executed: Vec::new(),
        }
    }

    fn visible(&self, o: &ModelObject) -> bool {
        let from = self.truth.robot.position_m.xy();
        if o.footprint.distance_to_point(from) > self.truth.robot_spec.sensing_range_m {
            return false;
        }
        // Visible if a ray from the eye (robot level + body height) to the centre or a point near a corner of
        // the object's top passes above everything else.
        let eye_z = self.truth.robot.position_m.z + self.truth.robot_spec.height_m;
        let inner = o.footprint.inflate(-0.05);
        let targets = [
            o.center(),
            inner.min,
            inner.max,
            Vec2::new(inner.min.x, inner.max.y),
            Vec2::new(inner.max.x, inner.min.y),
        ];
        targets.iter().any(|&to| {
            let n = (from.distance(to) / 0.05).ceil() as usize;
            !self
                .truth
                .objects
                .iter()
                .filter(|b| b.id != o.id && Some(&b.id) != self.truth.robot.standing_on.as_ref())
                .any(|b| {
                    (1..n).any(|i| {
                        let f = i as f64 / n as f64;
                        let p = from + (to - from) * f;
                        let ray_z = eye_z + (o.top_m() - eye_z) * f;
                        b.footprint.contains(p) && !o.footprint.contains(p) && b.top_m() >= ray_z
                    })
                })
        })
    }
}

impl Environment for ModelEnv {
    fn task(&self) -> &TaskSpec {
        &self.task
    }

    fn observe(&mut self) -> Observation {
        let mut new_objects = Vec::new();
        let visible: Vec<ObjectId> = self
            .truth
            .objects
            .iter()
            .filter(|o| self.visible(o))
            .map(|o| o.id.clone())
            .collect();
        for id in &visible {
            if self.seen.insert(id.clone()) {
                new_objects.push(id.clone());
            }
        }
        let objects = self
            .truth
            .objects
            .iter()
            .filter(|o| self.seen.contains(&o.id))
            .map(|o| {
                let s = o.footprint.size();
                PerceivedObject {
                    id: o.id.clone(),
                    kind: o.kind,
                    colour: colour_of(o.id.as_str()),
                    size_m: Vec3::new(s.x, s.y, o.height_m),
                    position_m: Vec3::new(o.center().x, o.center().y, o.base_z_m),
                    size_sigma_m: 0.0,
                    position_sigma_m: 0.0,
                    movable: match o.kind {
                        ObjectKind::Box => self
                            .learned
                            .get(&o.id)
                            .copied()
                            .unwrap_or(Movability::Unknown),
                        _ => Movability::Immovable,
                    },
                    visible: visible.contains(&o.id),
                    last_seen_step: self.step,
                }
            })
            .collect();
        Observation {
            step: self.step,
            time_s: self.time_s,
            robot: self.truth.robot.clone(),
            objects,
            new_objects,
            revised_objects: Vec::new(),
            seen_on_the_way: Vec::new(),
        }
    }

    fn execute(&mut self, p: &Primitive) -> SkillOutcome {
        self.step += 1;
        if let Some(unknown) = p.objects().into_iter().find(|o| !self.seen.contains(*o)) {
            self.executed
                .push((p.clone(), Some(FailureReason::UnknownObject)));
            return SkillOutcome::failed(
                FailureReason::UnknownObject,
                format!("{unknown} has not been seen"),
                0.0,
            );
        }
        let outcome = match self.truth.apply(p) {
            Ok(e) => {
                if let Primitive::PushTo { object, .. } = p {
                    self.learned.insert(object.clone(), Movability::Movable);
                }
                SkillOutcome::succeeded(e.detail, e.duration_s)
            }
            Err(e) => {
                if let (Primitive::PushTo { object, .. }, FailureReason::Immovable) = (p, e.reason)
                {
                    self.learned.insert(object.clone(), Movability::Immovable);
                }
                SkillOutcome::failed(e.reason, e.detail, e.duration_s)
            }
        };
        self.time_s += outcome.duration_s;
        self.executed.push((p.clone(), outcome.failure));
        outcome
    }

    fn goal_reached(&self) -> bool {
        self.truth.goal_reached(&self.task.goal_object)
    }
}

pub fn room(w: f64, h: f64) -> Vec<Vec2> {
    vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(w, 0.0),
        Vec2::new(w, h),
        Vec2::new(0.0, h),
    ]
}

pub fn model(w: f64, h: f64, x: f64, y: f64, objects: Vec<ModelObject>) -> SceneModel {
    SceneModel::new(
        room(w, h),
        Rect {
            min: Vec2::new(0.0, 0.0),
            max: Vec2::new(w, h),
        },
        RobotSpec {
            sensing_range_m: 8.0,
            ..RobotSpec::default()
        },
        RobotState {
            position_m: Vec3::new(x, y, 0.0),
            yaw_rad: 0.0,
            standing_on: None,
        },
        objects,
    )
}

pub fn wall(id: &str, x: f64, y: f64, sx: f64, sy: f64, h: f64) -> ModelObject {
    ModelObject::new_wall(id, Rect::from_center(Vec2::new(x, y), sx, sy), h)
}

pub fn cube(id: &str, x: f64, y: f64, h: f64, movable: bool) -> ModelObject {
    ModelObject::new_box(id, Vec2::new(x, y), Vec3::new(0.6, 0.6, h), movable)
}

pub fn platform(x: f64, y: f64) -> ModelObject {
    ModelObject::new_platform("platform", Vec2::new(x, y), Vec3::new(2.0, 2.0, 0.40))
}

/// Scenario 1 of `assets/scenarios/s1.toml`: the nearer box (blue) is immovable.
pub fn s1() -> ModelEnv {
    ModelEnv::new(
        "S1",
        model(
            10.0,
            6.0,
            1.0,
            3.6,
            vec![
                wall("wall_north", 4.5, 5.7, 1.0, 0.6, 1.0),
                wall("wall_middle", 4.5, 3.0, 1.0, 3.2, 0.30),
                wall("wall_south", 4.5, 0.3, 1.0, 0.6, 1.0),
                cube("blue_box", 4.5, 5.0, 0.21, false),
                cube("red_box", 4.5, 1.0, 0.18, true),
                cube("green_box", 6.2, 4.9, 0.20, true),
                platform(8.0, 3.0),
            ],
        ),
    )
}

/// Scenario 2: a green box hidden behind a screen already stands beside the platform.
pub fn s2() -> ModelEnv {
    ModelEnv::new(
        "S2",
        model(
            10.0,
            6.0,
            1.0,
            4.5,
            vec![
                wall("screen_wall", 3.15, 4.5, 0.3, 1.8, 1.0),
                cube("red_box", 4.0, 1.5, 0.18, true),
                cube("blue_box", 4.6, 2.6, 0.21, true),
                cube("green_box", 6.1, 3.2, 0.20, true),
                platform(7.5, 2.5),
            ],
        ),
    )
}

/// Scenario 3: a passage blocked by two tall boxes; the green box appears behind them.
pub fn s3() -> ModelEnv {
    ModelEnv::new(
        "S3",
        model(
            10.0,
            6.0,
            0.8,
            3.0,
            vec![
                wall("passage_north", 2.0, 3.9, 4.0, 0.6, 1.0),
                wall("passage_south", 2.0, 2.1, 4.0, 0.6, 1.0),
                cube("purple_box", 4.3, 2.7, 0.35, true),
                cube("orange_box", 4.3, 3.3, 0.35, true),
                cube("green_box", 8.0, 3.9, 0.20, true),
                platform(8.0, 2.5),
            ],
        ),
    )
}
