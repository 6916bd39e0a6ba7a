//! Small planar and spatial geometry, in metres, world frame: x east, y north, z up.
//!
//! Deliberately tiny and dependency-free, so that embedding the planner pulls in no maths library.

use serde::{Deserialize, Serialize};

/// A point or vector in the ground plane, metres.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Vec2 {
    pub x: f64,
    pub y: f64,
}

impl Vec2 {
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }
    /// Euclidean length. `sqrt(x² + y²)` rather than `hypot`: libm's `hypot` guards against overflow that
    /// metre-scale coordinates never reach, and it was the largest single item in the search's profile.
    pub fn length(self) -> f64 {
        self.dot(self).sqrt()
    }
    pub fn distance(self, other: Vec2) -> f64 {
        (self - other).length()
    }
    pub fn dot(self, other: Vec2) -> f64 {
        self.x * other.x + self.y * other.y
    }
    pub fn cross(self, other: Vec2) -> f64 {
        self.x * other.y - self.y * other.x
    }
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
    /// The unit vector, or `None` for a (near) zero vector.
    pub fn normalized(self) -> Option<Vec2> {
        let l = self.length();
        (l > 1e-12 && l.is_finite()).then(|| Vec2::new(self.x / l, self.y / l))
    }
}

impl std::ops::Add for Vec2 {
    type Output = Vec2;
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}
impl std::ops::Sub for Vec2 {
    type Output = Vec2;
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}
impl std::ops::Mul<f64> for Vec2 {
    type Output = Vec2;
    fn mul(self, s: f64) -> Vec2 {
        Vec2::new(self.x * s, self.y * s)
    }
}

/// A point or vector in space, metres.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Vec3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Vec3 {
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Self { x, y, z }
    }
    /// The ground-plane part.
    pub fn xy(self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }
}

/// A side of an axis-aligned object, named by the compass direction its outward normal points to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// +y
    North,
    /// -y
    South,
    /// +x
    East,
    /// -x
    West,
}

impl Side {
    pub const ALL: [Side; 4] = [Side::North, Side::South, Side::East, Side::West];

    /// The outward unit normal of this side.
    pub fn normal(self) -> Vec2 {
        match self {
            Side::North => Vec2::new(0.0, 1.0),
            Side::South => Vec2::new(0.0, -1.0),
            Side::East => Vec2::new(1.0, 0.0),
            Side::West => Vec2::new(-1.0, 0.0),
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Side::North => "north",
            Side::South => "south",
            Side::East => "east",
            Side::West => "west",
        }
    }
}

impl std::fmt::Display for Side {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// An axis-aligned rectangle in the ground plane.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rect {
    pub min: Vec2,
    pub max: Vec2,
}

impl Rect {
    /// The rectangle of a footprint of `size` (x, y extents) centred at `center`.
    pub fn from_center(center: Vec2, size_x: f64, size_y: f64) -> Self {
        let h = Vec2::new(size_x / 2.0, size_y / 2.0);
        Self {
            min: center - h,
            max: center + h,
        }
    }
    pub fn center(&self) -> Vec2 {
        (self.min + self.max) * 0.5
    }
    pub fn size(&self) -> Vec2 {
        self.max - self.min
    }
    pub fn contains(&self, p: Vec2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }
    /// Grows (or, negative, shrinks) the rectangle by `margin` on every side.
    pub fn inflate(&self, margin: f64) -> Rect {
        Rect {
            min: self.min - Vec2::new(margin, margin),
            max: self.max + Vec2::new(margin, margin),
        }
    }
    /// Whether the interiors overlap by more than `tolerance` along both axes.
    pub fn overlaps(&self, o: &Rect, tolerance: f64) -> bool {
        self.min.x < o.max.x - tolerance
            && o.min.x < self.max.x - tolerance
            && self.min.y < o.max.y - tolerance
            && o.min.y < self.max.y - tolerance
    }
    /// Euclidean distance from a point to the rectangle (0 inside).
    pub fn distance_to_point(&self, p: Vec2) -> f64 {
        let dx = (self.min.x - p.x).max(0.0).max(p.x - self.max.x);
        let dy = (self.min.y - p.y).max(0.0).max(p.y - self.max.y);
        Vec2::new(dx, dy).length()
    }
    /// Where the segment from `a` to `b` first enters the rectangle (its boundary included), as a fraction
    /// of its length; `None` when it misses it (slab method).
    pub fn segment_entry(&self, a: Vec2, b: Vec2) -> Option<f64> {
        let d = b - a;
        let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
        for (p, dp, lo, hi) in [
            (a.x, d.x, self.min.x, self.max.x),
            (a.y, d.y, self.min.y, self.max.y),
        ] {
            if dp.abs() < 1e-12 {
                if p < lo || p > hi {
                    return None;
                }
            } else {
                let (mut ta, mut tb) = ((lo - p) / dp, (hi - p) / dp);
                if ta > tb {
                    std::mem::swap(&mut ta, &mut tb);
                }
                t0 = t0.max(ta);
                t1 = t1.min(tb);
                if t0 > t1 {
                    return None;
                }
            }
        }
        Some(t0)
    }
    /// Euclidean distance from the segment `a`–`b` to the rectangle (0 where the segment touches or
    /// crosses it).
    pub fn distance_to_segment(&self, a: Vec2, b: Vec2) -> f64 {
        let crosses = self.segment_entry(a, b).is_some();
        if crosses {
            return 0.0;
        }
        let corners = [
            self.min,
            Vec2::new(self.max.x, self.min.y),
            self.max,
            Vec2::new(self.min.x, self.max.y),
        ];
        corners
            .iter()
            .map(|c| distance_to_segment(*c, a, b))
            .chain([self.distance_to_point(a), self.distance_to_point(b)])
            .fold(f64::INFINITY, f64::min)
    }
    /// Separation from `o` along each axis: the gap between their extents where positive, the overlap
    /// (negated) where not.
    pub fn separation(&self, o: &Rect) -> Vec2 {
        Vec2::new(
            (o.min.x - self.max.x).max(self.min.x - o.max.x),
            (o.min.y - self.max.y).max(self.min.y - o.max.y),
        )
    }
    /// Euclidean gap between two rectangles (0 if they touch or overlap).
    pub fn gap(&self, o: &Rect) -> f64 {
        let dx = (self.min.x - o.max.x).max(0.0).max(o.min.x - self.max.x);
        let dy = (self.min.y - o.max.y).max(0.0).max(o.min.y - self.max.y);
        Vec2::new(dx, dy).length()
    }
}

/// The angle in (-π, π] (0 for a non-finite angle).
pub fn wrap_angle(a: f64) -> f64 {
    if !a.is_finite() {
        return 0.0;
    }
    // `%` keeps an angle already in range bit for bit (the robot's heading is integrated through this).
    let tau = std::f64::consts::TAU;
    let mut r = a % tau;
    if r > std::f64::consts::PI {
        r -= tau;
    } else if r <= -std::f64::consts::PI {
        r += tau;
    }
    r
}

/// Whether `p` lies inside the simple polygon `poly` (even-odd rule; points on an edge count as inside).
pub fn point_in_polygon(p: Vec2, poly: &[Vec2]) -> bool {
    let n = poly.len();
    if n < 3 {
        return false;
    }
    let mut inside = false;
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        if distance_to_segment(p, a, b) < 1e-9 {
            return true;
        }
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if p.x < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// The point of the segment `a`–`b` nearest to `p`, and where it lies on it (0 at `a`, 1 at `b`; 0 for a
/// segment of no length).
pub fn nearest_on_segment(p: Vec2, a: Vec2, b: Vec2) -> (Vec2, f64) {
    let ab = b - a;
    let len2 = ab.dot(ab);
    let t = if len2 > 0.0 {
        ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t, t)
}

/// Distance from `p` to the segment `a`–`b`.
pub fn distance_to_segment(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    p.distance(nearest_on_segment(p, a, b).0)
}

/// Distance from `p` to the boundary of the polygon `poly`.
pub fn distance_to_polygon_boundary(p: Vec2, poly: &[Vec2]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| distance_to_segment(p, poly[i], poly[(i + 1) % n]))
        .fold(f64::INFINITY, f64::min)
}

/// Half the extent along the unit direction `u` of an axis-aligned footprint `size_x` × `size_y` (its
/// support distance), metres: how far the footprint reaches from its centre towards `u`.
pub fn half_extent_along(size_x: f64, size_y: f64, u: Vec2) -> f64 {
    (u.x.abs() * size_x + u.y.abs() * size_y) / 2.0
}

/// Compass words for a direction (eight points; within about 11° of an axis it is that axis): the one
/// wording of directions in every failure and success detail, whichever controller writes it.
pub fn compass(u: Vec2) -> &'static str {
    let (ax, ay) = (u.x.abs(), u.y.abs());
    if ay < 0.2 * ax {
        if u.x > 0.0 { "east" } else { "west" }
    } else if ax < 0.2 * ay {
        if u.y > 0.0 { "north" } else { "south" }
    } else {
        match (u.x > 0.0, u.y > 0.0) {
            (true, true) => "north-east",
            (true, false) => "south-east",
            (false, true) => "north-west",
            (false, false) => "south-west",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_is_in_the_half_open_range() {
        use std::f64::consts::PI;
        for a in [-10.0, -3.2, -PI, 0.0, 3.2, PI, 10.0] {
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            assert!(
                ((w - a) / std::f64::consts::TAU).fract().abs() < 1e-9
                    || ((w - a) / std::f64::consts::TAU).fract().abs() > 1.0 - 1e-9
            );
        }
        assert_eq!(wrap_angle(f64::NAN), 0.0);
        assert_eq!(wrap_angle(f64::INFINITY), 0.0);
    }

    #[test]
    fn polygon_membership() {
        let sq = [
            Vec2::new(0.0, 0.0),
            Vec2::new(2.0, 0.0),
            Vec2::new(2.0, 2.0),
            Vec2::new(0.0, 2.0),
        ];
        assert!(point_in_polygon(Vec2::new(1.0, 1.0), &sq));
        assert!(point_in_polygon(Vec2::new(0.0, 1.0), &sq));
        assert!(!point_in_polygon(Vec2::new(3.0, 1.0), &sq));
        assert!((distance_to_polygon_boundary(Vec2::new(1.0, 0.5), &sq) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn rect_separation_per_axis() {
        let a = Rect::from_center(Vec2::new(0.0, 0.0), 2.0, 2.0);
        let b = Rect::from_center(Vec2::new(3.0, 0.5), 2.0, 2.0);
        assert_eq!(a.separation(&b), Vec2::new(1.0, -1.5));
        assert_eq!(b.separation(&a), a.separation(&b));
    }

    #[test]
    fn rect_gap_and_distance() {
        let a = Rect::from_center(Vec2::new(0.0, 0.0), 1.0, 1.0);
        let b = Rect::from_center(Vec2::new(2.0, 0.0), 1.0, 1.0);
        assert!((a.gap(&b) - 1.0).abs() < 1e-12);
        assert!(!a.overlaps(&b, 0.0));
        assert!((a.distance_to_point(Vec2::new(0.5, 2.5)) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn segment_to_rect_distance() {
        let r = Rect::from_center(Vec2::new(0.0, 0.0), 2.0, 2.0);
        // Crossing, touching, inside: 0.
        assert_eq!(
            r.distance_to_segment(Vec2::new(-3.0, 0.0), Vec2::new(3.0, 0.0)),
            0.0
        );
        assert_eq!(
            r.distance_to_segment(Vec2::new(-3.0, 1.0), Vec2::new(3.0, 1.0)),
            0.0
        );
        assert_eq!(
            r.distance_to_segment(Vec2::new(0.1, 0.1), Vec2::new(0.2, 0.2)),
            0.0
        );
        // Passing above: the gap to the top edge.
        let d = r.distance_to_segment(Vec2::new(-3.0, 1.5), Vec2::new(3.0, 1.5));
        assert!((d - 0.5).abs() < 1e-12, "{d}");
        // Ending short of it: the gap from the end point.
        let d = r.distance_to_segment(Vec2::new(-5.0, 0.0), Vec2::new(-2.0, 0.0));
        assert!((d - 1.0).abs() < 1e-12, "{d}");
        // Passing a corner diagonally (the line x + y = 5): the corner (1, 1) is 3 / √2 from it.
        let d = r.distance_to_segment(Vec2::new(2.0, 3.0), Vec2::new(3.0, 2.0));
        assert!((d - 3.0 / 2.0_f64.sqrt()).abs() < 1e-9, "{d}");
    }
}
