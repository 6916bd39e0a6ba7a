//! The ground truth of an episode, mirrored in a Rapier world for scene queries.
//!
//! The ground truth (where every object and the robot really are) lives here in f64 and is the authority;
//! the Rapier bodies follow it. After every change the bodies are teleported and the broad phase is
//! refreshed (`detect_collisions`), because Rapier's query BVH only changes during collision detection: a
//! ray cast right after a teleport would otherwise still see the old poses. No dynamics are integrated (the
//! perfect controller sets states directly), so nothing drifts.
//! This module must never expose ground truth to a planner: only the perception reads it.
//! It stays one file (about 720 lines): the ground truth and its Rapier mirror are changed only together,
//! through the methods here, which is what keeps the mirror exact.

use crate::locomotion::{Locomotion, StepReport, VelocityCommand};
use crate::scenario::{ObjectSpec, Scenario};
use arbornav_core::{ObjectId, ObjectKind, Rect, RobotState, TaskSpec, Vec2, Vec3, wrap_angle};
use arbornav_rules::{ModelObject, SceneModel};
use arbornav_trace::{BodySnapshot, WorldSnapshot};
use rapier3d::control::{
    CharacterAutostep, CharacterCollision, CharacterLength, KinematicCharacterController,
};
use rapier3d::prelude::{
    ColliderBuilder, ColliderHandle, InteractionGroups, PhysicsWorld, Pose, QueryFilter, Ray,
    RigidBodyBuilder, RigidBodyHandle, SharedShape, Vector,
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

    /// The object as the skill rules model it, from ground truth.
    pub fn model(&self) -> ModelObject {
        match self.kind {
            ObjectKind::Box => {
                ModelObject::new_box(self.id.clone(), self.position_m, self.size_m, self.movable)
            }
            ObjectKind::Platform => {
                ModelObject::new_platform(self.id.clone(), self.position_m, self.size_m)
            }
            ObjectKind::Wall => {
                ModelObject::new_wall(self.id.clone(), self.footprint(), self.size_m.z)
            }
        }
    }

    pub fn top_m(&self) -> f64 {
        self.size_m.z
    }

    /// Centre of the body (not of the footprint), metres.
    pub fn center_m(&self) -> Vec3 {
        Vec3::new(self.position_m.x, self.position_m.y, self.size_m.z / 2.0)
    }
}

/// The ground truth plus its Rapier mirror.
pub struct World {
    physics: PhysicsWorld,
    /// Sorted by id.
    objects: BTreeMap<ObjectId, TruthObject>,
    /// The Rapier body of each object.
    object_bodies: BTreeMap<ObjectId, RigidBodyHandle>,
    /// Lookup only, never iterated (so its order cannot leak into output).
    by_collider: HashMap<ColliderHandle, ObjectId>,
    robot: RobotState,
    robot_body: RigidBodyHandle,
    robot_size_m: Vec3,
    robot_shape: SharedShape,
    /// Physics steps integrated so far (0 in the perfect-controller setting, which never integrates).
    physics_steps: u64,
    /// Where each movable box was when its `pose_version` last changed (dynamics bump the version only
    /// when a box has really moved, so that the perception does not treat every micro-slide as news).
    version_anchor: BTreeMap<ObjectId, Vec2>,
}

/// Largest move of a box, metres, that does not count as a new pose for the perception.
const POSE_VERSION_STEP_M: f64 = 0.02;
/// Skin of the character controller: the body's feet hover this far above what they stand on, metres.
const CHARACTER_OFFSET_M: f64 = 0.01;
/// Autostep lifts the body when its front meets a step, before it is over it: the tops a rise may land
/// on are those within this of the body's footprint, metres.
const STEP_REACH_M: f64 = 0.1;
/// How far a top may lie above the feet and still count as what they stand on, or below them and
/// still count as what they landed on, metres (float slack of the controller's lifts and snaps).
const LANDING_TOLERANCE_M: f64 = 0.02;
/// Slack of the step limit itself, metres: a rise may exceed the limit by this much and no more, so
/// a top 0.25 m up is climbed and one 0.26 m up is not (float slack of the f32 physics state).
const STEP_LIMIT_SLACK_M: f64 = 0.003;
/// The robot stands on a surface when its feet are within this of it, metres.
const SUPPORT_TOLERANCE_M: f64 = 0.06;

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
        let mut object_bodies = BTreeMap::new();
        let mut by_collider = HashMap::new();
        for spec in &scenario.objects {
            let o = TruthObject::from_spec(spec);
            let centre = o.center_m();
            // Boxes slide but do not tip or turn: the planner's world model is axis-aligned (docs/robot.md).
            // They never sleep: Rapier 0.36.1's island manager asserts when a contact between sleeping
            // boxes (touching at the start, as in S3) starts or stops, and a scene has only a few boxes.
            let body = if o.movable {
                RigidBodyBuilder::dynamic()
                    .lock_rotations()
                    .can_sleep(false)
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
            object_bodies.insert(o.id.clone(), bh);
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
        let robot_shape = SharedShape::cuboid(
            (r.length_m / 2.0) as f32,
            (r.width_m / 2.0) as f32,
            (r.height_m / 2.0) as f32,
        );
        // The body exerts forces only through the locomotion layer's bounded impulses: its collider takes
        // part in no contact pair (a kinematic body in the solver would push boxes with unbounded force).
        let (rb, _robot_collider) = physics.insert(
            RigidBodyBuilder::kinematic_position_based().can_sleep(false),
            ColliderBuilder::new(robot_shape.clone())
                .mass(15.0)
                .collision_groups(InteractionGroups::none()),
        );
        let version_anchor = objects
            .values()
            .filter(|o: &&TruthObject| o.movable)
            .map(|o| (o.id.clone(), o.position_m))
            .collect();
        let mut world = World {
            physics,
            objects,
            object_bodies,
            by_collider,
            robot,
            robot_body: rb,
            robot_size_m,
            robot_shape,
            physics_steps: 0,
            version_anchor,
        };
        world.sync_robot();
        world.refresh();
        world
    }

    /// Every object, sorted by id.
    pub fn objects(&self) -> impl Iterator<Item = &TruthObject> {
        self.objects.values()
    }

    /// The skill rules' model of `task` in this world: the robot as it is now, and `objects` (the ground
    /// truth's [`TruthObject::model`]s, or what an executor's controller knows of them).
    pub fn scene_model(&self, task: &TaskSpec, objects: Vec<ModelObject>) -> SceneModel {
        SceneModel::new(
            task.area.clone(),
            task.bounds,
            task.robot.clone(),
            self.robot().clone(),
            objects,
        )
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
        if let Some(a) = self.version_anchor.get_mut(id) {
            *a = position_m;
        }
        let centre = o.center_m();
        if let Some(h) = self.object_bodies.get(id)
            && let Some(body) = self.physics.bodies.get_mut(*h)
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
        if let Some(body) = self.physics.bodies.get_mut(self.robot_body) {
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
        let filter = QueryFilter::default().exclude_rigid_body(self.robot_body);
        self.physics
            .cast_ray(&ray, len as f32, true, filter)
            .map(|(handle, toi)| (self.by_collider.get(&handle), f64::from(toi)))
    }

    /// The pose Rapier holds for an object's body centre (for checking that it follows the ground truth).
    pub fn rapier_center_m(&self, id: &ObjectId) -> Option<Vec3> {
        let h = self.object_bodies.get(id)?;
        let t = self.physics.bodies.get(*h)?.translation();
        Some(Vec3::new(f64::from(t.x), f64::from(t.y), f64::from(t.z)))
    }

    /// The pose Rapier holds for the robot's body centre.
    pub fn rapier_robot_center_m(&self) -> Option<Vec3> {
        let t = self.physics.bodies.get(self.robot_body)?.translation();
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

/// Whether the body's footprint (centre, heading `yaw`, half extents `half`) overlaps `rect` by more than
/// `margin` (separating axes: the rectangle's two and the body's two).
fn body_overlaps(centre: Vec2, yaw: f64, half: Vec2, rect: &Rect, margin: f64) -> bool {
    let (s, c) = yaw.sin_cos();
    let fwd = Vec2::new(c, s);
    let left = Vec2::new(-s, c);
    let body: [Vec2; 4] = [
        centre + fwd * half.x + left * half.y,
        centre + fwd * half.x - left * half.y,
        centre - fwd * half.x + left * half.y,
        centre - fwd * half.x - left * half.y,
    ];
    let rc: [Vec2; 4] = [
        rect.min,
        Vec2::new(rect.max.x, rect.min.y),
        rect.max,
        Vec2::new(rect.min.x, rect.max.y),
    ];
    let span = |pts: &[Vec2; 4], axis: Vec2| {
        pts.iter()
            .map(|p| p.dot(axis))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), d| {
                (lo.min(d), hi.max(d))
            })
    };
    [Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0), fwd, left]
        .into_iter()
        .all(|axis| {
            let (a0, a1) = span(&body, axis);
            let (b0, b1) = span(&rc, axis);
            a0 < b1 - margin && b0 < a1 - margin
        })
}

/// The character controller of the robot body: absolute autostep at the climb limit (none when the gait
/// does not step up), 1 cm skin, slides. Rapier's autostep lifts the body by its `max_height` plus the
/// skin, so the height it is given is the limit less the skin: the body then steps up exactly the limit.
fn character_controller(max_step_m: f64, step_up: bool) -> KinematicCharacterController {
    KinematicCharacterController {
        up: Vector::Z,
        offset: CharacterLength::Absolute(CHARACTER_OFFSET_M as f32),
        slide: true,
        autostep: step_up.then_some(CharacterAutostep {
            max_height: CharacterLength::Absolute((max_step_m - CHARACTER_OFFSET_M) as f32),
            min_width: CharacterLength::Absolute(0.05),
            include_dynamic_bodies: true,
        }),
        snap_to_ground: Some(CharacterLength::Absolute(0.05)),
        ..KinematicCharacterController::default()
    }
}

/// Physics: the robot moved by the locomotion layer, boxes integrated by Rapier (used by the physics
/// executor and the training environments; the perfect controller never calls these).
impl World {
    /// Integrates one physics step of `dt_s` seconds: the locomotion layer tracks `command`, the character
    /// controller moves the body (sliding, stepping up at most `max_step_m`, falling under gravity), the
    /// body pushes the dynamic boxes it touches with a bounded force, and Rapier integrates the boxes. The
    /// ground truth (robot pose, what it stands on, box positions) follows the Rapier state afterwards.
    pub fn step_robot(
        &mut self,
        loco: &mut Locomotion,
        command: VelocityCommand,
        dt_s: f64,
    ) -> StepReport {
        let dt_s = if dt_s.is_finite() {
            dt_s.clamp(1e-4, 0.1)
        } else {
            0.02
        };
        if self.physics_steps == 0 {
            // Rapier's character controller needs the world stepped once before the first move.
            self.physics.integration_parameters.dt = dt_s as f32;
            self.physics.step();
        }
        self.physics.integration_parameters.dt = dt_s as f32;
        let v = loco.track(command, dt_s);
        let yaw = self.robot.yaw_rad + v.yaw_rate_rad_s * dt_s;
        let (s, c) = yaw.sin_cos();
        let dx = (v.forward_m_s * c - v.lateral_m_s * s) * dt_s;
        let dy = (v.forward_m_s * s + v.lateral_m_s * c) * dt_s;
        loco.vertical_m_s = (loco.vertical_m_s - 9.81 * dt_s).max(-10.0);
        let desired = v3(dx, dy, loco.vertical_m_s * dt_s);
        let controller = character_controller(loco.limits.max_step_m, loco.step_up);
        let Some(start) = self
            .physics
            .bodies
            .get(self.robot_body)
            .map(|b| *b.position())
        else {
            return StepReport {
                grounded: false,
                moved_m: 0.0,
                blocked: false,
                pressed: Vec::new(),
            };
        };
        let pose = Pose::new(start.translation, Vector::new(0.0, 0.0, yaw as f32));
        let mut collisions: Vec<CharacterCollision> = Vec::new();
        let movement = {
            let filter = QueryFilter::default().exclude_rigid_body(self.robot_body);
            let queries = self.physics.broad_phase.as_query_pipeline(
                self.physics.narrow_phase.query_dispatcher(),
                &self.physics.bodies,
                &self.physics.colliders,
                filter,
            );
            controller.move_shape(
                dt_s as f32,
                &queries,
                self.robot_shape.as_ref(),
                &pose,
                desired,
                |c| collisions.push(c),
            )
        };
        let mut movement = movement;
        if !self.rise_within_step(&start, yaw, &movement.translation, loco.limits.max_step_m) {
            // The body is stopped where it is for this step, like one blocked by the box it ran into.
            movement.translation = Vector::new(0.0, 0.0, movement.translation.z.min(0.0));
        }
        if movement.grounded {
            loco.vertical_m_s = 0.0;
        }
        let body_velocity = v3(dx / dt_s, dy / dt_s, 0.0);
        let mut pressed: Vec<ObjectId> = collisions
            .iter()
            .filter(|c| {
                let n = -c.hit.normal1;
                let nh = (n.x * n.x + n.y * n.y).sqrt();
                nh >= 0.5 && body_velocity.dot(Vector::new(n.x / nh, n.y / nh, 0.0)) > 0.05
            })
            .filter_map(|c| self.by_collider.get(&c.handle).cloned())
            .collect();
        pressed.sort();
        pressed.dedup();
        self.push_touched_boxes(&collisions, body_velocity, loco, dt_s);
        let mut next = pose;
        next.translation += movement.translation;
        if let Some(body) = self.physics.bodies.get_mut(self.robot_body) {
            body.set_next_kinematic_position(next);
        }
        self.physics.step();
        self.physics_steps += 1;
        self.sync_from_physics(yaw);
        let moved = movement.translation;
        let moved_m = f64::from((moved.x * moved.x + moved.y * moved.y).sqrt());
        let wanted_m = (dx * dx + dy * dy).sqrt();
        StepReport {
            grounded: movement.grounded,
            moved_m,
            blocked: !collisions.is_empty() && moved_m + 1e-4 < wanted_m * 0.9,
            pressed,
        }
    }

    /// Whether a move of the body from `start` (turned to `yaw`) by `translation` may stand: a move that
    /// does not rise may; a rise may lift the feet at most `max_step_m` above the highest top at or below
    /// them (the ground, or an object under or just ahead of the body's footprint). Rapier's autostep
    /// alone does not ensure that: a body wedged between two 0.30 m boxes was lifted 0.26 m, onto
    /// neither, then slid up the last 4 cm onto one of them.
    fn rise_within_step(
        &self,
        start: &Pose,
        yaw: f64,
        translation: &Vector,
        max_step_m: f64,
    ) -> bool {
        let rise = f64::from(translation.z);
        if rise <= 1e-3 {
            return true;
        }
        let half = Vec3::new(
            self.robot_size_m.x / 2.0,
            self.robot_size_m.y / 2.0,
            self.robot_size_m.z / 2.0,
        );
        // Feet (less the controller's 1 cm skin) before and after the move.
        let feet_before = f64::from(start.translation.z) - half.z - CHARACTER_OFFSET_M;
        let feet_after = feet_before + rise;
        let centre = Vec2::new(
            f64::from(start.translation.x + translation.x),
            f64::from(start.translation.y + translation.y),
        );
        let (s, c) = yaw.sin_cos();
        let ext = Vec2::new(
            (half.x * c).abs() + (half.y * s).abs(),
            (half.x * s).abs() + (half.y * c).abs(),
        );
        let body = Rect {
            min: centre - ext,
            max: centre + ext,
        };
        let tops: Vec<f64> = self
            .objects
            .values()
            .filter(|o| o.footprint().overlaps(&body.inflate(STEP_REACH_M), 0.0))
            .map(TruthObject::top_m)
            .collect();
        // The top the body rises from: the highest one at or below its feet (the ground if none).
        let from = tops
            .iter()
            .copied()
            .filter(|t| *t <= feet_before + LANDING_TOLERANCE_M)
            .fold(0.0, f64::max);
        // A rise that leaves the feet below the top of an object the body overlaps puts it inside that
        // object (autostep lifted it the step limit, not onto the box's top).
        let inside = self.objects.values().any(|o| {
            o.top_m() > feet_after + LANDING_TOLERANCE_M
                && body_overlaps(centre, yaw, Vec2::new(half.x, half.y), &o.footprint(), 0.01)
        });
        !inside && feet_after <= from + max_step_m + STEP_LIMIT_SLACK_M
    }

    /// Pushes the dynamic boxes the body ran into. Per box and step, the body applies along the contact
    /// normal the impulse that brings the box to the body's own speed along that normal (plus what ground
    /// friction takes during the step), capped at `max_push_force_n * dt`: a light box is pushed at the
    /// body's speed, one whose friction exceeds the cap does not move. (Rapier's
    /// `solve_character_collision_impulses` transfers only the blocked remainder of the move, which leaves a
    /// pushed box at about half the body's speed; docs/robot.md.)
    fn push_touched_boxes(
        &mut self,
        collisions: &[CharacterCollision],
        body_velocity: Vector,
        loco: &Locomotion,
        dt_s: f64,
    ) {
        let mut done: Vec<RigidBodyHandle> = Vec::new();
        for c in collisions {
            let Some(co) = self.physics.colliders.get(c.handle) else {
                continue;
            };
            let Some(parent) = co.parent() else {
                continue;
            };
            let friction = f64::from(co.friction());
            if done.contains(&parent) {
                continue;
            }
            // `normal1` is the obstacle's outward normal at the contact: the push goes the other way.
            let n = -c.hit.normal1;
            let nh = (n.x * n.x + n.y * n.y).sqrt();
            if nh < 0.5 {
                // A floor or a top under the feet, not a face to push.
                continue;
            }
            let n = Vector::new(n.x / nh, n.y / nh, 0.0);
            let Some(b) = self.physics.bodies.get_mut(parent) else {
                continue;
            };
            if !b.is_dynamic() {
                continue;
            }
            done.push(parent);
            let vn = f64::from(body_velocity.dot(n));
            if vn <= 0.0 {
                continue;
            }
            let mass = f64::from(b.mass());
            if mass <= 0.0 {
                continue;
            }
            let vb = f64::from(b.linvel().dot(n));
            let ground = (friction + crate::scenario::DEFAULT_FRICTION) / 2.0;
            let need = mass * (vn - vb) + ground * mass * 9.81 * dt_s;
            let impulse = need.clamp(0.0, loco.limits.max_push_force_n * dt_s);
            let dv = n * (impulse / mass) as f32;
            let v = b.linvel();
            b.set_linvel(v + dv, true);
        }
    }

    /// Makes the ground truth follow Rapier after a step: box positions (with a new pose version when a box
    /// has moved noticeably), the robot's pose and the surface it stands on.
    fn sync_from_physics(&mut self, yaw_rad: f64) {
        for (id, h) in &self.object_bodies {
            let Some(o) = self.objects.get_mut(id) else {
                continue;
            };
            if !o.movable {
                continue;
            }
            let Some(b) = self.physics.bodies.get(*h) else {
                continue;
            };
            let t = b.translation();
            let p = Vec2::new(f64::from(t.x), f64::from(t.y));
            if p.is_finite() {
                o.position_m = p;
            }
            if let Some(a) = self.version_anchor.get_mut(id)
                && a.distance(p) > POSE_VERSION_STEP_M
            {
                *a = p;
                o.pose_version = o.pose_version.wrapping_add(1);
            }
        }
        let Some(t) = self
            .physics
            .bodies
            .get(self.robot_body)
            .map(|b| b.translation())
        else {
            return;
        };
        let centre = Vec3::new(f64::from(t.x), f64::from(t.y), f64::from(t.z));
        // The controller keeps the body its 1 cm skin above what it stands on: the feet are on the surface.
        let feet_z = centre.z - self.robot_size_m.z / 2.0 - CHARACTER_OFFSET_M;
        self.robot.position_m = Vec3::new(centre.x, centre.y, feet_z);
        self.robot.yaw_rad = wrap_angle(yaw_rad);
        self.robot.standing_on = self
            .support_under(centre)
            .and_then(|(id, top)| ((feet_z - top).abs() <= SUPPORT_TOLERANCE_M).then_some(id));
    }

    /// The object straight under the robot's centre and the height of its top, if the first thing under
    /// the body is an object (not the ground).
    fn support_under(&self, centre: Vec3) -> Option<(ObjectId, f64)> {
        let ray = Ray::new(v(centre.x, centre.y, centre.z), Vector::new(0.0, 0.0, -1.0));
        let filter = QueryFilter::default().exclude_rigid_body(self.robot_body);
        let (handle, toi) = self.physics.cast_ray(&ray, 5.0, true, filter)?;
        let id = self.by_collider.get(&handle)?;
        Some((id.clone(), centre.z - f64::from(toi)))
    }

    /// Planar velocity of an object's body, metres per second (zero for fixed bodies).
    pub fn object_velocity_m_s(&self, id: &ObjectId) -> Option<Vec2> {
        let h = self.object_bodies.get(id)?;
        let v = self.physics.bodies.get(*h)?.linvel();
        Some(Vec2::new(f64::from(v.x), f64::from(v.y)))
    }

    /// Physics steps integrated so far.
    pub fn physics_steps(&self) -> u64 {
        self.physics_steps
    }
}

fn v3(x: f64, y: f64, z: f64) -> Vector {
    v(x, y, z)
}
