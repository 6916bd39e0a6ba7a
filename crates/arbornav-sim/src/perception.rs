//! Egocentric perception: what the robot sees from where it stands, and what it remembers.
//!
//! An object is seen when at least one of a few sample points on it (the top centre, the four top corners,
//! the middle of each side face) lies inside the sensing range and the horizontal field of view and the
//! ray from the sensor to it reaches the object before any other collider (ray casts through Rapier's
//! query pipeline). Its estimated size and position carry a seeded Gaussian error of standard deviation
//! `base + per_m * d` at distance `d`, so estimates improve as the robot closes in. Movability is never
//! seen: it is learned by pushing. Same seed, same observations. See `docs/perception.md`.
//! This module reads ground truth and must hand out only estimates.

use crate::scenario::{PerceptionConfig, Scenario};
use crate::world::{TruthObject, World};
use arbornav_core::{
    Movability, ObjectId, ObjectKind, Observation, PerceivedObject, RobotSpec, Vec2, Vec3,
    ViewPose, wrap_angle,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::{BTreeMap, BTreeSet};

/// Estimated extents never go below this, metres.
const MIN_ESTIMATED_EXTENT_M: f64 = 0.01;
/// A walking robot sees from a pose this far apart along its way, metres ([`Perception::glimpse_along`]).
pub const GLIMPSE_SPACING_M: f64 = 0.5;
/// Sample points are pulled this far into the object, so that a ray aimed at one surely enters it, metres.
const SAMPLE_INSET_M: f64 = 0.02;

/// A sighting of one object from the current pose.
#[derive(Clone, Debug, PartialEq)]
pub struct Sighting {
    pub id: ObjectId,
    /// Horizontal distance from the sensor to the object's footprint, metres (0 when above it).
    pub distance_m: f64,
    /// How many of the sample points were visible.
    pub visible_samples: usize,
}

#[derive(Clone, Debug)]
struct Memory {
    object: PerceivedObject,
    /// The ground-truth pose version the estimate was made at (stale after a push).
    pose_version: u32,
    /// Where the object truly stood when the estimate was made (or last moved on by
    /// [`Perception::note_pushed`]): what a push the robot made has moved it since.
    seen_at: Vec2,
}

/// The robot's perception and memory of one episode.
#[derive(Clone, Debug)]
pub struct Perception {
    config: PerceptionConfig,
    robot: RobotSpec,
    sensor_height_m: f64,
    seed: u64,
    memory: BTreeMap<ObjectId, Memory>,
    /// The memory as the last observation reported it, to tell what changed.
    last_reported: BTreeMap<ObjectId, PerceivedObject>,
    /// Objects whose movability was learned since the last observation.
    learned: BTreeSet<ObjectId>,
    /// Objects first met by running into them (see [`Perception::encounter`]) or first seen on the way
    /// (see [`Perception::glimpse`]), to report as new.
    encountered: BTreeSet<ObjectId>,
    /// The step of the last observation: what is seen during a primitive is seen in the next one's.
    last_step: u32,
    /// The poses of the glimpses since the last observation, reported with the next one.
    glimpsed_from: Vec<ViewPose>,
}

impl Perception {
    pub fn new(scenario: &Scenario, seed: u64) -> Self {
        Self {
            config: scenario.perception.clone(),
            robot: scenario.robot.clone(),
            sensor_height_m: scenario.sensor_height_m,
            seed,
            memory: BTreeMap::new(),
            last_reported: BTreeMap::new(),
            learned: BTreeSet::new(),
            encountered: BTreeSet::new(),
            last_step: 0,
            glimpsed_from: Vec::new(),
        }
    }

    /// Standard deviation of a size estimate seen from `distance_m`, metres.
    pub fn size_sigma_m(&self, distance_m: f64) -> f64 {
        self.config.size_sigma_base_m + self.config.size_sigma_per_m * distance_m.max(0.0)
    }

    /// Standard deviation of a position estimate seen from `distance_m`, metres.
    pub fn position_sigma_m(&self, distance_m: f64) -> f64 {
        self.config.position_sigma_base_m + self.config.position_sigma_per_m * distance_m.max(0.0)
    }

    /// Whether the robot has ever seen this object.
    pub fn knows(&self, id: &ObjectId) -> bool {
        self.memory.contains_key(id)
    }

    /// What the robot remembers about an object.
    pub fn remembered(&self, id: &ObjectId) -> Option<&PerceivedObject> {
        self.memory.get(id).map(|m| &m.object)
    }

    /// Every remembered object, sorted by id.
    pub fn memory(&self) -> impl Iterator<Item = &PerceivedObject> {
        self.memory.values().map(|m| &m.object)
    }

    /// Position of the sensor in the world, metres.
    pub fn sensor_m(&self, world: &World) -> Vec3 {
        let r = world.robot();
        Vec3::new(
            r.position_m.x,
            r.position_m.y,
            r.position_m.z + self.sensor_height_m,
        )
    }

    /// The objects in view from the robot's current pose, sorted by id.
    pub fn visible(&self, world: &World) -> Vec<Sighting> {
        let r = world.robot();
        self.visible_from(world, r.position_m, r.yaw_rad, r.standing_on.as_ref())
    }

    /// The objects in view for a robot at `at_m` facing `yaw_rad` (standing on `standing_on`), sorted by
    /// id; the robot's own body never hides anything.
    fn visible_from(
        &self,
        world: &World,
        at_m: Vec3,
        yaw_rad: f64,
        standing_on: Option<&ObjectId>,
    ) -> Vec<Sighting> {
        let sensor = Vec3::new(at_m.x, at_m.y, at_m.z + self.sensor_height_m);
        let yaw = yaw_rad;
        let half_fov = self.robot.fov_deg.to_radians() / 2.0;
        let range = self.robot.sensing_range_m;
        let mut out = Vec::new();
        for o in world.objects() {
            if standing_on == Some(&o.id) {
                // The surface underfoot is known by touch.
                out.push(Sighting {
                    id: o.id.clone(),
                    distance_m: 0.0,
                    visible_samples: 1,
                });
                continue;
            }
            let mut count = 0;
            for p in sample_points(o) {
                let dx = p.x - sensor.x;
                let dy = p.y - sensor.y;
                let dz = p.z - sensor.z;
                let dist = (dx * dx + dy * dy + dz * dz).sqrt();
                if dist > range {
                    continue;
                }
                if half_fov < std::f64::consts::PI - 1e-12 {
                    let bearing = wrap_angle(dy.atan2(dx) - yaw);
                    if bearing.abs() > half_fov {
                        continue;
                    }
                }
                let unoccluded = match world.first_hit(sensor, p) {
                    None => true,
                    Some((hit, _)) => hit == Some(&o.id),
                };
                if unoccluded {
                    count += 1;
                }
            }
            if count > 0 {
                let distance_m = o.footprint().distance_to_point(sensor.xy());
                out.push(Sighting {
                    id: o.id.clone(),
                    distance_m,
                    visible_samples: count,
                });
            }
        }
        out
    }

    /// The seeded estimate of an object seen from `distance_m` in observation `step`.
    /// Returns (size, footprint centre, size sigma, position sigma).
    fn estimate(&self, o: &TruthObject, distance_m: f64, step: u32) -> (Vec3, Vec2, f64, f64) {
        if o.kind == ObjectKind::Wall && self.config.exact_walls {
            return (o.size_m, o.position_m, 0.0, 0.0);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(stream_seed(self.seed, o.id.as_str(), step));
        let s_sigma = self.size_sigma_m(distance_m);
        let p_sigma = self.position_sigma_m(distance_m);
        let mut n = || gaussian(&mut rng);
        let sx = (o.size_m.x + s_sigma * n()).max(MIN_ESTIMATED_EXTENT_M);
        let sy = (o.size_m.y + s_sigma * n()).max(MIN_ESTIMATED_EXTENT_M);
        let sz = (o.size_m.z + o.height_bias_per_m * distance_m + s_sigma * n())
            .max(MIN_ESTIMATED_EXTENT_M);
        let px = o.position_m.x + p_sigma * n();
        let py = o.position_m.y + p_sigma * n();
        (Vec3::new(sx, sy, sz), Vec2::new(px, py), s_sigma, p_sigma)
    }

    /// What the robot believes about `o` after seeing it from `distance_m` in observation `step`.
    fn perceived(
        &self,
        o: &TruthObject,
        distance_m: f64,
        step: u32,
        visible: bool,
    ) -> PerceivedObject {
        let (size_m, position_m, sigma, position_sigma_m) = self.estimate(o, distance_m, step);
        PerceivedObject {
            id: o.id.clone(),
            kind: o.kind,
            colour: o.colour.clone(),
            size_m,
            position_m: Vec3::new(position_m.x, position_m.y, 0.0),
            size_sigma_m: sigma,
            position_sigma_m,
            movable: if o.kind == ObjectKind::Box {
                Movability::Unknown
            } else {
                Movability::Immovable
            },
            visible,
            last_seen_step: step,
        }
    }

    /// Perceives from the current pose: updates the memory and returns the observation for `step`.
    pub fn observe(&mut self, world: &World, step: u32, time_s: f64) -> Observation {
        self.last_step = step;
        let sightings = self.visible(world);
        let visible_ids: BTreeSet<&ObjectId> = sightings.iter().map(|s| &s.id).collect();
        let mut new_objects = Vec::new();
        for s in &sightings {
            if self.remember(world, s, step) {
                new_objects.push(s.id.clone());
            }
        }
        for (id, m) in self.memory.iter_mut() {
            if !visible_ids.contains(id) {
                m.object.visible = false;
            }
        }
        let threshold = self.config.revision_threshold_m;
        let position_threshold = self.config.position_revision_threshold_m;
        let mut revised = Vec::new();
        for (id, m) in &self.memory {
            let Some(before) = self.last_reported.get(id) else {
                continue;
            };
            let now = &m.object;
            let beyond = |a: f64, b: f64, t: f64| (a - b).abs() > t;
            let changed = beyond(now.size_m.x, before.size_m.x, threshold)
                || beyond(now.size_m.y, before.size_m.y, threshold)
                || beyond(now.size_m.z, before.size_m.z, threshold)
                || beyond(now.position_m.x, before.position_m.x, position_threshold)
                || beyond(now.position_m.y, before.position_m.y, position_threshold)
                || now.movable != before.movable
                || self.learned.contains(id)
                || crosses(before.size_m.z, now.size_m.z, self.robot.max_climb_m);
            if changed {
                revised.push(id.clone());
            }
        }
        self.learned.clear();
        for id in std::mem::take(&mut self.encountered) {
            if !new_objects.contains(&id) {
                new_objects.push(id);
            }
        }
        new_objects.sort();
        self.last_reported = self
            .memory
            .iter()
            .map(|(k, m)| (k.clone(), m.object.clone()))
            .collect();
        let objects: Vec<PerceivedObject> =
            self.memory.values().map(|m| m.object.clone()).collect();
        Observation {
            step,
            time_s,
            robot: world.robot().clone(),
            objects,
            new_objects,
            revised_objects: revised,
            seen_on_the_way: std::mem::take(&mut self.glimpsed_from),
        }
    }

    /// Updates the memory with one sighting made in observation `step` (a closer look replaces the
    /// estimate, and so does any look after the object was moved); whether the object was new.
    fn remember(&mut self, world: &World, s: &Sighting, step: u32) -> bool {
        let Some(o) = world.object(&s.id) else {
            return false;
        };
        let fresh = self.perceived(o, s.distance_m, step, true);
        let sigma = fresh.size_sigma_m;
        match self.memory.get_mut(&s.id) {
            None => {
                self.memory.insert(
                    s.id.clone(),
                    Memory {
                        object: fresh,
                        pose_version: o.pose_version,
                        seen_at: o.position_m,
                    },
                );
                true
            }
            Some(m) => {
                let better = sigma < m.object.size_sigma_m - 1e-9;
                let stale = m.pose_version != o.pose_version;
                let movable = m.object.movable;
                if better || stale {
                    m.object = PerceivedObject { movable, ..fresh };
                    m.pose_version = o.pose_version;
                    m.seen_at = o.position_m;
                } else {
                    m.object.visible = true;
                    m.object.last_seen_step = step;
                }
                false
            }
        }
    }

    /// Sees from a pose the robot passed through during a primitive (a camera does not close while the
    /// robot walks): at `at_m` (the body's position) facing `yaw_rad`, on the ground or on `standing_on`.
    /// What it sees goes into the memory as in [`Perception::observe`], with the noise of the next
    /// observation's step; an object seen for the first time is reported as new there. Returns the objects
    /// seen for the first time, sorted by id. Nothing, when the scenario's perception does not see on the
    /// way (`PerceptionConfig::sees_on_the_way`).
    pub fn glimpse(
        &mut self,
        world: &World,
        at_m: Vec3,
        yaw_rad: f64,
        standing_on: Option<&ObjectId>,
    ) -> Vec<ObjectId> {
        let step = self.last_step.saturating_add(1);
        let mut new = Vec::new();
        if !self.config.sees_on_the_way {
            return new;
        }
        self.glimpsed_from.push(ViewPose {
            position_m: at_m,
            yaw_rad,
        });
        for s in self.visible_from(world, at_m, yaw_rad, standing_on) {
            if self.remember(world, &s, step) {
                self.encountered.insert(s.id.clone());
                new.push(s.id);
            }
        }
        new
    }

    /// [`Perception::glimpse`] every [`GLIMPSE_SPACING_M`] along a ground path the robot walked (at height
    /// `z_m`, facing along the path), past its first point and short of its last (the robot observes
    /// there anyway). Returns the objects seen for the first time, sorted by id.
    pub fn glimpse_along(&mut self, world: &World, path: &[Vec2], z_m: f64) -> Vec<ObjectId> {
        let mut new = Vec::new();
        let mut next_m = GLIMPSE_SPACING_M;
        let mut along_m = 0.0;
        let total_m: f64 = path.windows(2).map(|w| w[0].distance(w[1])).sum();
        for w in path.windows(2) {
            let (a, b) = (w[0], w[1]);
            let len = a.distance(b);
            let Some(u) = (b - a).normalized() else {
                continue;
            };
            let yaw = u.y.atan2(u.x);
            while next_m <= along_m + len && next_m < total_m - 1e-6 {
                let p = a + u * (next_m - along_m);
                new.extend(self.glimpse(world, Vec3::new(p.x, p.y, z_m), yaw, None));
                next_m += GLIMPSE_SPACING_M;
            }
            along_m += len;
        }
        new.sort();
        new.dedup();
        new
    }

    /// Remembers an object the robot ran into while trying a skill (the unseen obstacle that blocked a walk
    /// or a push): a robot sees what stops it, even where its view from the start pose was occluded. The
    /// estimate is made from the robot's current distance, with the usual seeded error; the object is
    /// reported as new in the next observation. Nothing happens for an object already in memory.
    pub fn encounter(&mut self, id: &ObjectId, world: &World, step: u32) {
        if self.memory.contains_key(id) {
            return;
        }
        let Some(o) = world.object(id) else {
            return;
        };
        let distance_m = o.footprint().distance_to_point(self.sensor_m(world).xy());
        let object = self.perceived(o, distance_m, step, false);
        self.memory.insert(
            id.clone(),
            Memory {
                object,
                pose_version: o.pose_version,
                seen_at: o.position_m,
            },
        );
        self.encountered.insert(id.clone());
    }

    /// Records what a push taught: the box is (im)movable.
    pub fn learn_movability(&mut self, id: &ObjectId, movable: Movability) {
        if let Some(m) = self.memory.get_mut(id)
            && m.object.movable != movable
        {
            m.object.movable = movable;
            self.learned.insert(id.clone());
        }
    }

    /// Records that the robot itself moved a box (it knows where it pushed it): the remembered position
    /// moves by as much as the box has moved since the estimate was made, and the change is not reported
    /// as a revision (the robot expected it). Measured from the estimate, not from where the push began:
    /// the robot may have seen the box again on its way between the legs of an L-shaped push.
    pub fn note_pushed(&mut self, id: &ObjectId, world: &World) {
        let (Some(m), Some(o)) = (self.memory.get_mut(id), world.object(id)) else {
            return;
        };
        let moved = o.position_m - m.seen_at;
        m.object.position_m.x += moved.x;
        m.object.position_m.y += moved.y;
        m.pose_version = o.pose_version;
        m.seen_at = o.position_m;
        if let Some(r) = self.last_reported.get_mut(id) {
            r.position_m = m.object.position_m;
        }
    }
}

/// Whether a height estimate moved across the robot's climb limit (climbable from the ground before, not
/// after, or the other way): always a revision, however small the change.
fn crosses(before_m: f64, now_m: f64, max_climb_m: f64) -> bool {
    (before_m <= max_climb_m) != (now_m <= max_climb_m)
}

/// Sample points on an object: top centre, top corners, middle of each side face; inset so rays enter it.
fn sample_points(o: &TruthObject) -> Vec<Vec3> {
    let c = o.position_m;
    let hx = (o.size_m.x / 2.0 - SAMPLE_INSET_M).max(o.size_m.x / 4.0);
    let hy = (o.size_m.y / 2.0 - SAMPLE_INSET_M).max(o.size_m.y / 4.0);
    let top = (o.size_m.z - SAMPLE_INSET_M).max(o.size_m.z * 0.75);
    let mid = o.size_m.z / 2.0;
    let mut pts = vec![
        Vec3::new(c.x, c.y, top),
        Vec3::new(c.x - hx, c.y - hy, top),
        Vec3::new(c.x + hx, c.y - hy, top),
        Vec3::new(c.x + hx, c.y + hy, top),
        Vec3::new(c.x - hx, c.y + hy, top),
        Vec3::new(c.x - hx, c.y, mid),
        Vec3::new(c.x + hx, c.y, mid),
        Vec3::new(c.x, c.y - hy, mid),
        Vec3::new(c.x, c.y + hy, mid),
    ];
    // Long objects (walls): more points along the long side, so that a partly hidden wall is still seen.
    let long = o.size_m.x.max(o.size_m.y);
    let extra = ((long / 1.0).floor() as usize).min(16);
    for k in 1..extra {
        let t = k as f64 / extra as f64 - 0.5;
        if o.size_m.x >= o.size_m.y {
            pts.push(Vec3::new(c.x + t * 2.0 * hx, c.y, top));
        } else {
            pts.push(Vec3::new(c.x, c.y + t * 2.0 * hy, top));
        }
    }
    pts
}

/// A seed for the noise of one object in one observation: SplitMix64 over the episode seed, the id's
/// FNV-1a hash and the step, so every (seed, object, step) has its own reproducible stream.
fn stream_seed(seed: u64, id: &str, step: u32) -> u64 {
    use arbornav_core::seed::{fnv1a64, splitmix64};
    splitmix64(splitmix64(seed ^ fnv1a64(id.bytes())) ^ u64::from(step))
}

/// A standard normal draw (Box–Muller; `rand` without `rand_distr`).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    let u1 = u1.max(f64::MIN_POSITIVE);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_wrap_into_minus_pi_pi() {
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-9);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn streams_differ_by_object_and_step() {
        assert_ne!(stream_seed(1, "red_box", 0), stream_seed(1, "blue_box", 0));
        assert_ne!(stream_seed(1, "red_box", 0), stream_seed(1, "red_box", 1));
        assert_eq!(stream_seed(7, "red_box", 3), stream_seed(7, "red_box", 3));
    }

    #[test]
    fn gaussian_has_roughly_unit_variance() {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let xs: Vec<f64> = (0..4000).map(|_| gaussian(&mut rng)).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        assert!(mean.abs() < 0.06, "mean {mean}");
        assert!((var - 1.0).abs() < 0.08, "var {var}");
    }
}
