//! Foxglove 3D messages built from the episode's ground truth and the robot's beliefs.
//!
//! Every scene message is complete (it deletes all entities, then redraws), so that Foxglove shows the
//! right scene after a seek, which only replays the latest message of a topic.

use arbornav_core::{Movability, ObjectKind, Observation, RobotSpec, TaskSpec, Vec3, colour_rgb};
use arbornav_trace::WorldSnapshot;
use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, FrameTransform, FrameTransforms, KeyValuePair,
    LinePrimitive, Point3, Pose, PoseInFrame, Quaternion, SceneEntity, SceneEntityDeletion,
    SceneUpdate, TextPrimitive, Timestamp, Vector3, line_primitive, scene_entity_deletion,
};

/// The fixed frame everything is drawn in.
pub const WORLD_FRAME: &str = "world";
/// The robot's body frame (origin at the body centre, x forward).
pub const ROBOT_FRAME: &str = "robot";

/// Where the robot is, from ground truth or from its own state estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RobotPose {
    /// Body centre, metres.
    pub center_m: Vec3,
    pub yaw_rad: f64,
}

impl RobotPose {
    pub fn from_world(world: &WorldSnapshot) -> Self {
        Self {
            center_m: world.robot_center_m,
            yaw_rad: world.robot_yaw_rad,
        }
    }
    /// The observation gives the footprint centre and the standing level; the body centre is half a body
    /// height above that.
    pub fn from_observation(obs: &Observation, robot: &RobotSpec) -> Self {
        let p = obs.robot.position_m;
        Self {
            center_m: Vec3::new(p.x, p.y, p.z + robot.height_m / 2.0),
            yaw_rad: obs.robot.yaw_rad,
        }
    }
}

pub(crate) fn timestamp(ns: u64) -> Timestamp {
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    let nsec = u32::try_from(ns % 1_000_000_000).unwrap_or(0);
    Timestamp::new_checked(sec, nsec).unwrap_or(Timestamp::MAX)
}

fn finite(v: f64) -> f64 {
    if v.is_finite() { v } else { 0.0 }
}

fn v3(x: f64, y: f64, z: f64) -> Vector3 {
    Vector3 {
        x: finite(x),
        y: finite(y),
        z: finite(z),
    }
}

fn p3(x: f64, y: f64, z: f64) -> Point3 {
    Point3 {
        x: finite(x),
        y: finite(y),
        z: finite(z),
    }
}

fn yaw_quat(yaw_rad: f64) -> Quaternion {
    let h = finite(yaw_rad) / 2.0;
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: h.sin(),
        w: h.cos(),
    }
}

fn pose(x: f64, y: f64, z: f64, yaw_rad: f64) -> Pose {
    Pose {
        position: Some(v3(x, y, z)),
        orientation: Some(yaw_quat(yaw_rad)),
    }
}

fn color(rgb: [f32; 3], a: f64) -> Color {
    Color {
        r: f64::from(rgb[0]),
        g: f64::from(rgb[1]),
        b: f64::from(rgb[2]),
        a,
    }
}

fn kv(key: &str, value: impl ToString) -> KeyValuePair {
    KeyValuePair {
        key: key.to_string(),
        value: value.to_string(),
    }
}

fn entity(id: String, ns: u64) -> SceneEntity {
    SceneEntity {
        timestamp: Some(timestamp(ns)),
        frame_id: WORLD_FRAME.to_string(),
        id,
        ..Default::default()
    }
}

fn label(text: String, x: f64, y: f64, z: f64, rgb: [f32; 3]) -> TextPrimitive {
    TextPrimitive {
        pose: Some(pose(x, y, z, 0.0)),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: Some(color(rgb, 1.0)),
        text,
    }
}

fn clear_all(ns: u64) -> SceneEntityDeletion {
    SceneEntityDeletion {
        timestamp: Some(timestamp(ns)),
        r#type: scene_entity_deletion::Type::All as i32,
        id: String::new(),
    }
}

/// Ground, feasible area, bodies (when ground truth is known), robot and its sensing wedge.
pub(crate) fn scene_update(
    task: Option<&TaskSpec>,
    world: Option<&WorldSnapshot>,
    robot: Option<RobotPose>,
    ns: u64,
) -> SceneUpdate {
    let mut entities = Vec::new();
    let spec = task.map(|t| t.robot.clone()).unwrap_or_default();
    if let Some(task) = task {
        let c = task.bounds.center();
        let s = task.bounds.size();
        let mut ground = entity("ground".into(), ns);
        ground.cubes.push(CubePrimitive {
            pose: Some(pose(c.x, c.y, -0.01, 0.0)),
            size: Some(v3(s.x.abs(), s.y.abs(), 0.02)),
            color: Some(color([0.82, 0.82, 0.80], 1.0)),
        });
        ground.metadata.push(kv("scenario", &task.name));
        ground.metadata.push(kv("instruction", &task.instruction));
        entities.push(ground);
        if task.area.len() >= 2 {
            let mut area = entity("area".into(), ns);
            area.lines.push(LinePrimitive {
                r#type: line_primitive::Type::LineLoop as i32,
                pose: Some(pose(0.0, 0.0, 0.0, 0.0)),
                thickness: 0.03,
                scale_invariant: false,
                points: task.area.iter().map(|p| p3(p.x, p.y, 0.005)).collect(),
                color: Some(color([0.95, 0.7, 0.05], 1.0)),
                ..Default::default()
            });
            area.metadata.push(kv("what", "feasible area"));
            entities.push(area);
        }
    }
    let goal = task.map(|t| t.goal_object.as_str());
    for body in world.map(|w| w.bodies.as_slice()).unwrap_or_default() {
        let mut e = entity(format!("body/{}", body.id), ns);
        let rgb = colour_rgb(&body.colour);
        let (c, s) = (body.center_m, body.size_m);
        e.cubes.push(CubePrimitive {
            pose: Some(pose(c.x, c.y, c.z, body.yaw_rad)),
            size: Some(v3(s.x, s.y, s.z)),
            color: Some(color(rgb, 1.0)),
        });
        let is_goal = goal == Some(body.id.as_str());
        let text = if is_goal {
            format!("{} (goal)", body.id)
        } else {
            body.id.to_string()
        };
        e.texts.push(label(
            text,
            c.x,
            c.y,
            c.z + s.z / 2.0 + 0.15,
            [0.1, 0.1, 0.1],
        ));
        e.metadata.push(kv("kind", body.kind.as_str()));
        e.metadata.push(kv("colour", &body.colour));
        e.metadata.push(kv(
            "size_m",
            format!("{:.3} x {:.3} x {:.3}", s.x, s.y, s.z),
        ));
        e.metadata
            .push(kv("top_m", format!("{:.3}", c.z + s.z / 2.0)));
        if is_goal {
            e.metadata.push(kv("goal", "true"));
        }
        entities.push(e);
    }
    if let Some(r) = robot {
        entities.push(robot_entity(&spec, r, ns));
        entities.push(sensing_entity(&spec, r, ns));
    }
    SceneUpdate {
        deletions: vec![clear_all(ns)],
        entities,
    }
}

fn robot_entity(spec: &RobotSpec, r: RobotPose, ns: u64) -> SceneEntity {
    let c = r.center_m;
    let mut e = entity("robot".into(), ns);
    e.cubes.push(CubePrimitive {
        pose: Some(pose(c.x, c.y, c.z, r.yaw_rad)),
        size: Some(v3(spec.length_m, spec.width_m, spec.height_m)),
        color: Some(color([0.2, 0.2, 0.25], 1.0)),
    });
    e.arrows.push(ArrowPrimitive {
        pose: Some(pose(c.x, c.y, c.z + spec.height_m / 2.0 + 0.05, r.yaw_rad)),
        shaft_length: spec.length_m * 0.6,
        shaft_diameter: 0.04,
        head_length: 0.12,
        head_diameter: 0.1,
        color: Some(color([0.95, 0.95, 0.95], 1.0)),
    });
    e.metadata
        .push(kv("level_m", format!("{:.3}", c.z - spec.height_m / 2.0)));
    e.metadata.push(kv(
        "yaw_deg",
        format!("{:.1}", finite(r.yaw_rad).to_degrees()),
    ));
    e
}

/// The sensing range as a wedge of the field of view (a full circle when the view is all around).
fn sensing_entity(spec: &RobotSpec, r: RobotPose, ns: u64) -> SceneEntity {
    let c = r.center_m;
    let z = c.z - spec.height_m / 2.0 + 0.01;
    let range = finite(spec.sensing_range_m).max(0.0);
    let fov = finite(spec.fov_deg).clamp(0.0, 360.0).to_radians();
    let yaw = finite(r.yaw_rad);
    const SEGMENTS: usize = 48;
    let arc = |i: usize, from: f64, span: f64| {
        let a = from + span * (i as f64) / (SEGMENTS as f64);
        p3(c.x + range * a.cos(), c.y + range * a.sin(), z)
    };
    let full_circle = fov >= std::f64::consts::TAU - 1e-9;
    let line = if full_circle {
        LinePrimitive {
            r#type: line_primitive::Type::LineLoop as i32,
            points: (0..SEGMENTS)
                .map(|i| arc(i, 0.0, std::f64::consts::TAU))
                .collect(),
            ..Default::default()
        }
    } else {
        let mut points = vec![p3(c.x, c.y, z)];
        points.extend((0..=SEGMENTS).map(|i| arc(i, yaw - fov / 2.0, fov)));
        points.push(p3(c.x, c.y, z));
        LinePrimitive {
            r#type: line_primitive::Type::LineStrip as i32,
            points,
            ..Default::default()
        }
    };
    let mut e = entity("robot/sensing".into(), ns);
    e.lines.push(LinePrimitive {
        pose: Some(pose(0.0, 0.0, 0.0, 0.0)),
        thickness: 0.02,
        color: Some(color([0.3, 0.6, 0.95], 0.8)),
        ..line
    });
    e.metadata.push(kv("sensing_range_m", range));
    e.metadata.push(kv("fov_deg", finite(spec.fov_deg)));
    e
}

pub(crate) fn movability_str(m: Movability) -> &'static str {
    match m {
        Movability::Unknown => "unknown",
        Movability::Movable => "movable",
        Movability::Immovable => "immovable",
    }
}

/// The perceived objects: translucent cubes of the estimated size (fainter when remembered but not in
/// view), outlined in the colour of what is known about their movability, with a label.
pub(crate) fn beliefs_update(obs: &Observation, ns: u64) -> SceneUpdate {
    let mut entities = Vec::with_capacity(obs.objects.len());
    for o in &obs.objects {
        let (p, s) = (o.position_m, o.size_m);
        let cz = p.z + s.z / 2.0;
        let mut e = entity(format!("belief/{}", o.id), ns);
        let alpha = if o.visible { 0.35 } else { 0.15 };
        e.cubes.push(CubePrimitive {
            pose: Some(pose(p.x, p.y, cz, 0.0)),
            size: Some(v3(s.x, s.y, s.z)),
            color: Some(color(colour_rgb(&o.colour), alpha)),
        });
        let outline = match (o.kind, o.movable) {
            (ObjectKind::Wall, _) | (_, Movability::Immovable) => [0.9, 0.1, 0.1],
            (_, Movability::Movable) => [0.1, 0.8, 0.2],
            (_, Movability::Unknown) => [0.95, 0.8, 0.1],
        };
        e.lines.push(box_edges(p.x, p.y, cz, s, outline));
        let movable = movability_str(o.movable);
        let text = format!(
            "{} · {} · {} · {:.2}×{:.2}×{:.2} m ±{:.2}{}",
            o.id,
            o.kind.as_str(),
            movable,
            s.x,
            s.y,
            s.z,
            o.size_sigma_m,
            if o.visible { "" } else { " (not in view)" }
        );
        e.texts
            .push(label(text, p.x, p.y, p.z + s.z + 0.3, [0.15, 0.15, 0.15]));
        e.metadata.push(kv("kind", o.kind.as_str()));
        e.metadata.push(kv("movable", movable));
        e.metadata.push(kv("visible", o.visible));
        e.metadata
            .push(kv("size_sigma_m", format!("{:.3}", o.size_sigma_m)));
        e.metadata.push(kv("last_seen_step", o.last_seen_step));
        entities.push(e);
    }
    SceneUpdate {
        deletions: vec![clear_all(ns)],
        entities,
    }
}

/// The 12 edges of an axis-aligned box centred at (x, y, z).
fn box_edges(x: f64, y: f64, z: f64, s: Vec3, rgb: [f32; 3]) -> LinePrimitive {
    let (hx, hy, hz) = (s.x / 2.0, s.y / 2.0, s.z / 2.0);
    let corner = |i: u32| {
        let sx = if i & 1 == 0 { -hx } else { hx };
        let sy = if i & 2 == 0 { -hy } else { hy };
        let sz = if i & 4 == 0 { -hz } else { hz };
        p3(x + sx, y + sy, z + sz)
    };
    let mut points = Vec::with_capacity(24);
    for a in 0..8u32 {
        for bit in [1u32, 2, 4] {
            if a & bit == 0 {
                points.push(corner(a));
                points.push(corner(a | bit));
            }
        }
    }
    LinePrimitive {
        r#type: line_primitive::Type::LineList as i32,
        pose: Some(pose(0.0, 0.0, 0.0, 0.0)),
        thickness: 0.015,
        points,
        color: Some(color(rgb, 1.0)),
        ..Default::default()
    }
}

pub(crate) fn transforms(r: RobotPose, ns: u64) -> FrameTransforms {
    let c = r.center_m;
    FrameTransforms {
        transforms: vec![FrameTransform {
            timestamp: Some(timestamp(ns)),
            parent_frame_id: WORLD_FRAME.to_string(),
            child_frame_id: ROBOT_FRAME.to_string(),
            translation: Some(v3(c.x, c.y, c.z)),
            rotation: Some(yaw_quat(r.yaw_rad)),
        }],
    }
}

pub(crate) fn robot_pose(r: RobotPose, ns: u64) -> PoseInFrame {
    let c = r.center_m;
    PoseInFrame {
        timestamp: Some(timestamp(ns)),
        frame_id: WORLD_FRAME.to_string(),
        pose: Some(pose(c.x, c.y, c.z, r.yaw_rad)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_outline_has_twelve_edges() {
        let l = box_edges(0.0, 0.0, 0.5, Vec3::new(1.0, 2.0, 1.0), [1.0, 0.0, 0.0]);
        assert_eq!(l.points.len(), 24);
        for pair in l.points.chunks(2) {
            let d = [
                (pair[0].x - pair[1].x).abs(),
                (pair[0].y - pair[1].y).abs(),
                (pair[0].z - pair[1].z).abs(),
            ];
            assert_eq!(
                d.iter().filter(|v| **v > 0.0).count(),
                1,
                "an edge changes one coordinate"
            );
        }
    }

    #[test]
    fn timestamps_split_seconds_and_nanoseconds() {
        let t = timestamp(12_500_000_001);
        assert_eq!((t.sec(), t.nsec()), (12, 500_000_001));
        assert_eq!(timestamp(u64::MAX).sec(), u32::MAX);
    }

    #[test]
    fn yaw_quaternion_is_unit() {
        let q = yaw_quat(1.0);
        assert!((q.z * q.z + q.w * q.w - 1.0).abs() < 1e-12);
        assert_eq!(yaw_quat(f64::NAN).w, 1.0);
    }
}
