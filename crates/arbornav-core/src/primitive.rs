//! The typed primitive skills the planner composes, and their targets.

use crate::{ObjectId, Side, Vec2};
use serde::{Deserialize, Serialize};
use std::fmt;

/// Where a primitive should go.
///
/// Targets can be metric points, or relative to an object, because language models are poor at metric
/// geometry: "beside the platform, west side" is easier to get right than a coordinate. The environment
/// resolves relative targets against what it knows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Target {
    /// A point in the ground plane, world frame, metres.
    Point { x: f64, y: f64 },
    /// Next to a side of an object: for walking, where the robot stands facing that side; for pushing, where
    /// the pushed box ends up touching that side, centred along it.
    Beside { object: ObjectId, side: Side },
}

impl Target {
    pub fn point(x: f64, y: f64) -> Self {
        Target::Point { x, y }
    }
    pub fn beside(object: impl Into<ObjectId>, side: Side) -> Self {
        Target::Beside {
            object: object.into(),
            side,
        }
    }
    /// The object this target refers to, if any.
    pub fn object(&self) -> Option<&ObjectId> {
        match self {
            Target::Point { .. } => None,
            Target::Beside { object, .. } => Some(object),
        }
    }
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Target::Point { x, y } => write!(f, "({}, {})", Coord(*x), Coord(*y)),
            Target::Beside { object, side } => write!(f, "beside {object} ({side} side)"),
        }
    }
}

/// A coordinate in messages: metres with two decimals, in scientific notation from 1e9 m on, so that a
/// hostile `1e308` is not spelled out in 309 digits (in-range values print exactly as `{:.2}`).
struct Coord(f64);

impl fmt::Display for Coord {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.abs() < 1e9 || !self.0.is_finite() {
            write!(f, "{:.2}", self.0)
        } else {
            write!(f, "{:.2e}", self.0)
        }
    }
}

/// The skills of the library, without their parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SkillKind {
    WalkTo,
    PushTo,
    ClimbOnto,
}

impl SkillKind {
    pub const ALL: [SkillKind; 3] = [SkillKind::WalkTo, SkillKind::PushTo, SkillKind::ClimbOnto];

    pub fn as_str(self) -> &'static str {
        match self {
            SkillKind::WalkTo => "walk_to",
            SkillKind::PushTo => "push_to",
            SkillKind::ClimbOnto => "climb_onto",
        }
    }
}

/// One primitive skill with its parameters: one node of a primitive tree, one step of a plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "skill", rename_all = "snake_case")]
pub enum Primitive {
    /// Walk on the current level to a target, avoiding obstacles.
    WalkTo { target: Target },
    /// Push a box (on the robot's level) so that it ends at the target.
    PushTo { object: ObjectId, target: Target },
    /// Climb from beside an object onto its top.
    ClimbOnto { object: ObjectId },
}

/// Metric targets are compared on this grid, metres, so that plans proposing "the same" point merge.
pub const TARGET_GRID_M: f64 = 0.05;

impl Primitive {
    pub fn walk_to(target: Target) -> Self {
        Primitive::WalkTo { target }
    }
    pub fn push_to(object: impl Into<ObjectId>, target: Target) -> Self {
        Primitive::PushTo {
            object: object.into(),
            target,
        }
    }
    pub fn climb_onto(object: impl Into<ObjectId>) -> Self {
        Primitive::ClimbOnto {
            object: object.into(),
        }
    }

    pub fn skill(&self) -> SkillKind {
        match self {
            Primitive::WalkTo { .. } => SkillKind::WalkTo,
            Primitive::PushTo { .. } => SkillKind::PushTo,
            Primitive::ClimbOnto { .. } => SkillKind::ClimbOnto,
        }
    }

    /// The target, for the skills that have one.
    pub fn target(&self) -> Option<&Target> {
        match self {
            Primitive::WalkTo { target } | Primitive::PushTo { target, .. } => Some(target),
            Primitive::ClimbOnto { .. } => None,
        }
    }

    /// Every object the primitive refers to: the acted-on object first, then the target's.
    pub fn objects(&self) -> Vec<&ObjectId> {
        let mut v = Vec::with_capacity(2);
        match self {
            Primitive::WalkTo { target } => v.extend(target.object()),
            Primitive::PushTo { object, target } => {
                v.push(object);
                v.extend(target.object());
            }
            Primitive::ClimbOnto { object } => v.push(object),
        }
        v
    }

    /// The primitive with metric targets snapped to [`TARGET_GRID_M`] (and `-0` made `0`): equal actions
    /// have equal normal forms, which is what merging plans into a tree compares.
    pub fn normalized(&self) -> Primitive {
        fn snap(v: f64) -> f64 {
            let s = (v / TARGET_GRID_M).round() * TARGET_GRID_M;
            // round to 1e-6 so that 0.1+0.2 and 0.3 print and compare the same
            let s = (s * 1e6).round() / 1e6;
            if s == 0.0 { 0.0 } else { s }
        }
        fn norm_target(t: &Target) -> Target {
            match t {
                Target::Point { x, y } => Target::Point {
                    x: snap(*x),
                    y: snap(*y),
                },
                other => other.clone(),
            }
        }
        match self {
            Primitive::WalkTo { target } => Primitive::WalkTo {
                target: norm_target(target),
            },
            Primitive::PushTo { object, target } => Primitive::PushTo {
                object: object.clone(),
                target: norm_target(target),
            },
            Primitive::ClimbOnto { object } => Primitive::ClimbOnto {
                object: object.clone(),
            },
        }
    }

    /// A canonical text key of the normal form; equal keys mean the same action.
    pub fn key(&self) -> String {
        self.normalized().to_string()
    }

    /// Checks the parameters against what is known: every referenced object must be known, metric targets
    /// finite and inside the feasible area. `known` answers whether an object id is known.
    pub fn validate(
        &self,
        known: impl Fn(&ObjectId) -> bool,
        area: &[Vec2],
    ) -> Result<(), PrimitiveError> {
        for id in self.objects() {
            if !known(id) {
                return Err(PrimitiveError::UnknownObject(id.clone()));
            }
        }
        if let Some(Target::Point { x, y }) = self.target() {
            let p = Vec2::new(*x, *y);
            if !p.is_finite() {
                return Err(PrimitiveError::NonFiniteTarget);
            }
            if !area.is_empty() && !crate::point_in_polygon(p, area) {
                return Err(PrimitiveError::OutsideArea { x: *x, y: *y });
            }
        }
        Ok(())
    }
}

impl fmt::Display for Primitive {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Primitive::WalkTo { target } => write!(f, "walk_to {target}"),
            Primitive::PushTo { object, target } => write!(f, "push_to {object} -> {target}"),
            Primitive::ClimbOnto { object } => write!(f, "climb_onto {object}"),
        }
    }
}

/// Why a primitive's parameters are invalid before anything is tried.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PrimitiveError {
    #[error("unknown object `{0}`")]
    UnknownObject(ObjectId),
    #[error("target coordinates are not finite numbers")]
    NonFiniteTarget,
    #[error("target ({}, {}) is outside the feasible area", Coord(*x), Coord(*y))]
    OutsideArea { x: f64, y: f64 },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn huge_coordinates_print_compactly() {
        let p = Primitive::walk_to(Target::point(1e308, -2.5));
        assert_eq!(p.to_string(), "walk_to (1.00e308, -2.50)");
        let e = PrimitiveError::OutsideArea {
            x: -1e308,
            y: 0.125,
        };
        assert_eq!(
            e.to_string(),
            "target (-1.00e308, 0.12) is outside the feasible area"
        );
        assert_eq!(
            Target::point(3.456, 999_999_999.0).to_string(),
            "(3.46, 999999999.00)"
        );
    }

    #[test]
    fn equal_actions_share_a_key() {
        let a = Primitive::walk_to(Target::point(1.01, 2.0));
        let b = Primitive::walk_to(Target::point(0.99, 2.02));
        assert_eq!(a.key(), b.key());
        let c = Primitive::walk_to(Target::point(1.2, 2.0));
        assert_ne!(a.key(), c.key());
        let d = Primitive::push_to("red_box", Target::beside("platform", Side::West));
        assert_eq!(d.key(), d.clone().normalized().key());
    }

    #[test]
    fn json_form_is_stable() {
        let p = Primitive::push_to("red_box", Target::beside("platform", Side::West));
        let s = serde_json::to_string(&p).unwrap();
        assert_eq!(
            s,
            r#"{"skill":"push_to","object":"red_box","target":{"type":"beside","object":"platform","side":"west"}}"#
        );
        let back: Primitive = serde_json::from_str(&s).unwrap();
        assert_eq!(back, p);
        let w: Primitive =
            serde_json::from_str(r#"{"skill":"walk_to","target":{"type":"point","x":1,"y":2}}"#)
                .unwrap();
        assert_eq!(w, Primitive::walk_to(Target::point(1.0, 2.0)));
    }

    #[test]
    fn validation_rejects_unknown_objects_and_bad_targets() {
        let area = [
            Vec2::new(0.0, 0.0),
            Vec2::new(5.0, 0.0),
            Vec2::new(5.0, 5.0),
            Vec2::new(0.0, 5.0),
        ];
        let known = |id: &ObjectId| id.as_str() == "platform";
        assert!(
            Primitive::climb_onto("platform")
                .validate(known, &area)
                .is_ok()
        );
        assert_eq!(
            Primitive::climb_onto("ghost").validate(known, &area),
            Err(PrimitiveError::UnknownObject("ghost".into()))
        );
        assert!(matches!(
            Primitive::walk_to(Target::point(9.0, 1.0)).validate(known, &area),
            Err(PrimitiveError::OutsideArea { .. })
        ));
        assert_eq!(
            Primitive::walk_to(Target::point(f64::NAN, 1.0)).validate(known, &area),
            Err(PrimitiveError::NonFiniteTarget)
        );
    }
}
