//! Hand-built scene models in the spirit of the paper's four scenarios (ground truth), shared by the tests
//! and the search bench. S1 and S2 follow `assets/scenarios/s1.toml` and `s2.toml`; S3 and S4 are earlier
//! drafts of those files, kept because they exercise the search well. The shipped scenarios themselves are
//! tested through the simulator (`crates/arbornav-sim/tests/reference_plans.rs`).

#![allow(dead_code)]

use arbornav_core::{Rect, RobotSpec, RobotState, Vec2, Vec3};
use arbornav_rules::{ModelObject, SceneModel};

pub fn room(w: f64, h: f64) -> Vec<Vec2> {
    vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(w, 0.0),
        Vec2::new(w, h),
        Vec2::new(0.0, h),
    ]
}

pub fn robot_at(x: f64, y: f64) -> RobotState {
    RobotState {
        position_m: Vec3::new(x, y, 0.0),
        yaw_rad: 0.0,
        standing_on: None,
    }
}

pub fn model(w: f64, h: f64, robot: RobotState, objects: Vec<ModelObject>) -> SceneModel {
    SceneModel::new(
        room(w, h),
        Rect {
            min: Vec2::new(0.0, 0.0),
            max: Vec2::new(w, h),
        },
        RobotSpec::default(),
        robot,
        objects,
    )
}

/// A wall of footprint `size` (x, y) centred at (x, y).
pub fn wall(id: &str, x: f64, y: f64, sx: f64, sy: f64, h: f64) -> ModelObject {
    ModelObject::new_wall(id, Rect::from_center(Vec2::new(x, y), sx, sy), h)
}

pub fn cube(id: &str, x: f64, y: f64, h: f64, movable: bool) -> ModelObject {
    ModelObject::new_box(id, Vec2::new(x, y), Vec3::new(0.6, 0.6, h), movable)
}

pub fn platform(x: f64, y: f64) -> ModelObject {
    ModelObject::new_platform("platform", Vec2::new(x, y), Vec3::new(2.0, 2.0, 0.40))
}

pub fn s1() -> SceneModel {
    model(
        10.0,
        6.0,
        robot_at(1.0, 3.6),
        vec![
            wall("wall_north", 4.5, 5.7, 1.0, 0.6, 1.0),
            wall("wall_middle", 4.5, 3.0, 1.0, 3.2, 0.30),
            wall("wall_south", 4.5, 0.3, 1.0, 0.6, 1.0),
            cube("blue_box", 4.5, 5.0, 0.21, false),
            cube("red_box", 4.5, 1.0, 0.18, true),
            cube("green_box", 6.2, 4.9, 0.20, true),
            platform(8.0, 3.0),
        ],
    )
}

pub fn s2() -> SceneModel {
    model(
        10.0,
        6.0,
        robot_at(1.0, 4.5),
        vec![
            wall("screen_wall", 3.15, 4.5, 0.3, 1.8, 1.0),
            cube("red_box", 4.0, 1.5, 0.18, true),
            cube("blue_box", 4.6, 2.6, 0.21, true),
            cube("green_box", 6.1, 3.2, 0.20, true),
            ModelObject::new_platform("platform", Vec2::new(7.5, 2.5), Vec3::new(2.0, 2.0, 0.40)),
        ],
    )
}

pub fn s3() -> SceneModel {
    model(
        10.0,
        6.0,
        robot_at(0.8, 3.0),
        vec![
            wall("passage_north", 2.0, 3.9, 4.0, 0.6, 1.0),
            wall("passage_south", 2.0, 2.1, 4.0, 0.6, 1.0),
            cube("purple_box", 4.3, 2.7, 0.30, true),
            cube("orange_box", 4.3, 3.3, 0.30, true),
            cube("green_box", 7.5, 3.9, 0.20, true),
            ModelObject::new_platform("platform", Vec2::new(7.5, 2.5), Vec3::new(2.0, 2.0, 0.40)),
        ],
    )
}

pub fn s4() -> SceneModel {
    model(
        12.0,
        8.0,
        robot_at(1.5, 4.0),
        vec![
            wall("barrier_south", 4.3, 1.8, 0.6, 3.6, 0.30),
            wall("barrier_north", 4.3, 6.2, 0.6, 3.6, 0.30),
            cube("brown_box", 4.3, 4.0, 0.30, true),
            cube("yellow_box", 8.6, 6.0, 0.30, true),
            cube("blue_box", 10.0, 4.1, 0.21, false),
            cube("green_box", 7.0, 1.5, 0.20, true),
            ModelObject::new_platform("platform", Vec2::new(10.0, 6.0), Vec3::new(2.0, 2.0, 0.40)),
        ],
    )
}

/// The belief a robot with perfect perception would hold: every box's movability unknown, so movable.
pub fn as_belief(mut m: SceneModel) -> SceneModel {
    for o in &mut m.objects {
        if o.kind == arbornav_core::ObjectKind::Box {
            o.movable = true;
        }
    }
    m
}
