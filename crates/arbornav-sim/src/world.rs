//! The ground truth of an episode, mirrored in a Rapier world for scene queries.
//!
//! The ground truth (where every object and the robot really are) lives here in f64 and is the authority;
//! the Rapier bodies follow it. After every change the bodies are teleported and the broad phase is
//! refreshed (`detect_collisions`), because Rapier's query BVH only changes during collision detection: a
//! ray cast right after a teleport would otherwise still see the old poses. No dynamics are integrated (the
//! perfect controller sets states directly), so nothing drifts.
//! This module must never expose ground truth to a planner: only the perception reads it.

use crate::scenario::{ObjectSpec, Scenario};
use arbornav_core::{
    BodySnapshot, ObjectId, ObjectKind, Rect, RobotState, Vec2, Vec3, WorldSnapshot,
};
use rapier3d::prelude::{
    ColliderBuilder, ColliderHandle, PhysicsWorld, Pose, QueryFilter, Ray, RigidBodyBuilder,
    RigidBodyHandle, Vector,
};
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, HashMap};

/// Thickness of the ground slab under z = 0, metres.
const GROUND_THICKNESS_M: f64 = 0.5;

/// An object in ground truth.
#[derive(Clone, Debug, PartialEq)]
pub struct TruthObject {
    pub id: ObjectId,
    pub kind: ObjectKind,
    pub colour: String,
    /// Extents along x, y, z, metres.
    pub size_m: Vec3,
    /// Centre of the footprint, metres (every object stands on the ground).
    pub position_m: Vec2,
    pub mass_kg: f64,
    pub friction: f64,
    pub movable: bool,
    pub height_bias_per_m: f64,
    /// Bumped whenever the object is moved, so that the perception knows an old estimate is stale.
    pub pose_version: u32,
}

impl TruthObject {
    fn from_spec(o: &ObjectSpec) -> Self {
        Self {
            id: o.id.clone(),
            kind: o.kind,
            colour: o.colour.clone(),
            size_m: o.size_m,
            position_m: o.position_m,
            mass_kg: o.mass_kg,
            friction: o.friction,
            movable: o.movable,
            height_bias_per_m: o.height_bias_per_m,
            pose_version: 0,
        }
    }

    pub fn footprint(&self) -> Rect {
        Rect::from_center(self.position_m, self.size_m.x, self.size_m.y)
    }

    pub fn top_m(&self) -> f64 {
        self.size_m.z
    }

    /// Centre of the body (not of the footprint), metres.
    pub fn center_m(&self) -> Vec3 {
        Vec3::new(self.position_m.x, self.position_m.y, self.size_m.z / 2.0)
    }
}

#[derive(Clone, Copy, Debug)]
struct Handles {
    body: RigidBodyHandle,
}

/// The ground truth plus its Rapier mirror.
pub struct World {
    physics: PhysicsWorld,
    /// Sorted by id.
    objects: BTreeMap<ObjectId, TruthObject>,
    handles: BTreeMap<ObjectId, Handles>,
    /// Lookup only, never iterated (so its order cannot leak into output).
    by_collider: HashMap<ColliderHandle, ObjectId>,
    robot: RobotState,
    robot_handles: Handles,
    robot_size_m: Vec3,
}

fn v(x: f64, y: f64, z: f64) -> Vector {
    Vector::new(x as f32, y as f32, z as f32)
}

impl World {
    /// Builds the world of a (validated) scenario: a ground slab, a fixed body per wall, platform and
    /// immovable box, a dynamic body per movable box, and a kinematic body for the robot.
    pub fn new(scenario: &Scenario) -> Self {
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        let b = scenario.bounds;
        let c = b.center();
        let s = b.size();
        physics.insert(
            RigidBodyBuilder::fixed().translation(v(c.x, c.y, -GROUND_THICKNESS_M / 2.0)),
            ColliderBuilder::cuboid(
                (s.x / 2.0 + 1.0) as f32,
                (s.y / 2.0 + 1.0) as f32,
                (GROUND_THICKNESS_M / 2.0) as f32,
            )
            .friction(crate::scenario::DEFAULT_FRICTION as f32),
        );
        let mut objects = BTreeMap::new();
        let mut handles = BTreeMap::new();
        let mut by_collider = HashMap::new();
        for spec in &scenario.objects {
            let o = TruthObject::from_spec(spec);
            let centre = o.center_m();
            let body = if o.movable {
                RigidBodyBuilder::dynamic()
            } else {
                RigidBodyBuilder::fixed()
            }
            .translation(v(centre.x, centre.y, centre.z));
            let collider = ColliderBuilder::cuboid(
                (o.size_m.x / 2.0) as f32,
                (o.size_m.y / 2.0) as f32,
                (o.size_m.z / 2.0) as f32,
            )
            .mass(o.mass_kg as f32)
            .friction(o.friction as f32);
            let (bh, ch) = physics.insert(body, collider);
            handles.insert(o.id.clone(), Handles { body: bh });
            by_collider.insert(ch, o.id.clone());
            objects.insert(o.id.clone(), o);
        }
        let r = &scenario.robot;
        let robot_size_m = Vec3::new(r.length_m, r.width_m, r.height_m);
        let robot = RobotState {
            position_m: Vec3::new(
                scenario.start.position_m.x,
                scenario.start.position_m.y,
                0.0,
            ),
            yaw_rad: scenario.start.yaw_rad,
            standing_on: None,
        };
        let (rb, _robot_collider) = physics.insert(
            RigidBodyBuilder::kinematic_position_based(),
            ColliderBuilder::cuboid(
                (r.length_m / 2.0) as f32,
                (r.width_m / 2.0) as f32,
                (r.height_m / 2.0) as f32,
            )
            .mass(15.0),
        );
        let mut world = World {
            physics,
            objects,
            handles,
            by_collider,
            robot,
            robot_handles: Handles { body: rb },
            robot_size_m,
        };
        world.sync_robot();
        world.refresh();
        world
    }

    /// Every object, sorted by id.
    pub fn objects(&self) -> impl Iterator<Item = &TruthObject> {
        self.objects.values()
    }

    pub fn object(&self, id: &ObjectId) -> Option<&TruthObject> {
        self.objects.get(id)
    }

    pub fn robot(&self) -> &RobotState {
        &self.robot
    }

    /// Body extents of the robot, metres.
    pub fn robot_size_m(&self) -> Vec3 {
        self.robot_size_m
    }

    /// Places the robot (teleport) and refreshes the scene queries.
    pub fn set_robot(&mut self, robot: RobotState) {
        self.robot = robot;
        self.sync_robot();
        self.refresh();
    }

    /// Moves an object's footprint centre (teleport) and refreshes the scene queries. Returns false for an
    /// unknown id (nothing changes).
    pub fn move_object(&mut self, id: &ObjectId, position_m: Vec2) -> bool {
        let Some(o) = self.objects.get_mut(id) else {
            return false;
        };
        o.position_m = position_m;
        o.pose_version = o.pose_version.wrapping_add(1);
        let centre = o.center_m();
        if let Some(h) = self.handles.get(id)
            && let Some(body) = self.physics.bodies.get_mut(h.body)
        {
            body.set_translation(v(centre.x, centre.y, centre.z), false);
            body.set_linvel(Vector::ZERO, false);
            body.set_angvel(Vector::ZERO, false);
        }
        self.refresh();
        true
    }

    fn sync_robot(&mut self) {
        let p = self.robot.position_m;
        let z = p.z + self.robot_size_m.z / 2.0;
        if let Some(body) = self.physics.bodies.get_mut(self.robot_handles.body) {
            body.set_position(
                Pose::new(
                    v(p.x, p.y, z),
                    Vector::new(0.0, 0.0, self.robot.yaw_rad as f32),
                ),
                false,
            );
        }
    }

    /// Makes the query pipeline see the current poses (collision detection without integration).
    fn refresh(&mut self) {
        self.physics.detect_collisions(&(), &());
    }

    /// The object hit first by the segment `from` → `to` (the robot's own body excluded), with the distance
    /// along the segment, metres. `None` when the segment is free.
    pub fn first_hit(&self, from: Vec3, to: Vec3) -> Option<(Option<&ObjectId>, f64)> {
        let d = Vec3::new(to.x - from.x, to.y - from.y, to.z - from.z);
        let len = (d.x * d.x + d.y * d.y + d.z * d.z).sqrt();
        if !(len.is_finite() && len > 1e-9) {
            return None;
        }
        let ray = Ray::new(
            v(from.x, from.y, from.z),
            v(d.x / len, d.y / len, d.z / len),
        );
        let filter = QueryFilter::default().exclude_rigid_body(self.robot_handles.body);
        self.physics
            .cast_ray(&ray, len as f32, true, filter)
            .map(|(handle, toi)| (self.by_collider.get(&handle), f64::from(toi)))
    }

    /// The pose Rapier holds for an object's body centre (for checking that it follows the ground truth).
    pub fn rapier_center_m(&self, id: &ObjectId) -> Option<Vec3> {
        let h = self.handles.get(id)?;
        let t = self.physics.bodies.get(h.body)?.translation();
        Some(Vec3::new(f64::from(t.x), f64::from(t.y), f64::from(t.z)))
    }

    /// The pose Rapier holds for the robot's body centre.
    pub fn rapier_robot_center_m(&self) -> Option<Vec3> {
        let t = self
            .physics
            .bodies
            .get(self.robot_handles.body)?
            .translation();
        Some(Vec3::new(f64::from(t.x), f64::from(t.y), f64::from(t.z)))
    }

    /// Ground truth for visualisation.
    pub fn snapshot(&self, time_s: f64) -> WorldSnapshot {
        let r = &self.robot;
        WorldSnapshot {
            time_s,
            robot_center_m: Vec3::new(
                r.position_m.x,
                r.position_m.y,
                r.position_m.z + self.robot_size_m.z / 2.0,
            ),
            robot_yaw_rad: r.yaw_rad,
            bodies: self
                .objects
                .values()
                .map(|o| BodySnapshot {
                    id: o.id.clone(),
                    kind: o.kind,
                    colour: o.colour.clone(),
                    size_m: o.size_m,
                    center_m: o.center_m(),
                    yaw_rad: 0.0,
                })
                .collect(),
        }
    }

    /// A SHA-256 of the ground truth and of the Rapier poses, rounded to 0.1 mm so that the value is stable
    /// across platforms (golden tests compare it with a committed value).
    pub fn state_hash(&self) -> String {
        let mut text = String::new();
        let q = |x: f64| (x * 1e4).round() as i64;
        let r = &self.robot;
        text.push_str(&format!(
            "robot {} {} {} {} {:?}\n",
            q(r.position_m.x),
            q(r.position_m.y),
            q(r.position_m.z),
            q(r.yaw_rad),
            r.standing_on.as_ref().map(ObjectId::as_str)
        ));
        if let Some(c) = self.rapier_robot_center_m() {
            text.push_str(&format!("rapier robot {} {} {}\n", q(c.x), q(c.y), q(c.z)));
        }
        for o in self.objects.values() {
            text.push_str(&format!(
                "{} {} {} {} {} {} {} {}\n",
                o.id,
                o.kind.as_str(),
                q(o.position_m.x),
                q(o.position_m.y),
                q(o.size_m.x),
                q(o.size_m.y),
                q(o.size_m.z),
                o.movable
            ));
            if let Some(c) = self.rapier_center_m(&o.id) {
                text.push_str(&format!(
                    "rapier {} {} {} {}\n",
                    o.id,
                    q(c.x),
                    q(c.y),
                    q(c.z)
                ));
            }
        }
        let digest = Sha256::digest(text.as_bytes());
        digest.iter().map(|b| format!("{b:02x}")).collect()
    }
}
