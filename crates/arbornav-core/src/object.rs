//! Objects as the robot perceives them.

use crate::{ObjectId, Rect, Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// What an object is, as far as planning cares.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectKind {
    /// A box that may be pushed and climbed.
    Box,
    /// The goal platform.
    Platform,
    /// A fixed wall: never movable, never climbable.
    Wall,
}

impl ObjectKind {
    pub fn as_str(self) -> &'static str {
        match self {
            ObjectKind::Box => "box",
            ObjectKind::Platform => "platform",
            ObjectKind::Wall => "wall",
        }
    }
}

/// What the robot knows about whether an object can be pushed.
///
/// Boxes start `Unknown`: the paper's robot learns movability only by trying to push.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, Default,
)]
#[serde(rename_all = "snake_case")]
pub enum Movability {
    #[default]
    Unknown,
    Movable,
    Immovable,
}

/// An object the robot has seen, with its estimated geometry.
///
/// Positions and sizes are estimates: they carry an error that shrinks as the robot gets closer, so a later
/// observation of the same object can revise them (the paper's "revaluation").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PerceivedObject {
    pub id: ObjectId,
    pub kind: ObjectKind,
    /// Colour name as a person would say it ("blue"); see [`colour_rgb`].
    pub colour: String,
    /// Estimated extents along x, y, z, metres.
    pub size_m: Vec3,
    /// Estimated centre of the footprint (x, y) and height of the object's base (z), metres.
    pub position_m: Vec3,
    /// One standard deviation of the size estimate at the distance of the last sighting, metres.
    pub size_sigma_m: f64,
    /// One standard deviation of the footprint-centre estimate (x and y each) at the distance of the last
    /// sighting, metres (0 in recordings made before it was recorded).
    #[serde(default)]
    pub position_sigma_m: f64,
    pub movable: Movability,
    /// Whether the object is in view in the observation that carries it.
    pub visible: bool,
    /// Index of the observation in which it was last seen.
    pub last_seen_step: u32,
}

impl PerceivedObject {
    /// Estimated height of the top surface above the ground, metres.
    pub fn top_m(&self) -> f64 {
        self.position_m.z + self.size_m.z
    }

    /// Estimated footprint.
    pub fn footprint(&self) -> Rect {
        Rect::from_center(self.position_m.xy(), self.size_m.x, self.size_m.y)
    }

    /// Centre of the footprint.
    pub fn center_xy(&self) -> Vec2 {
        self.position_m.xy()
    }
}

/// The colour names arbornav knows (case-insensitive); a scenario may also write `#rrggbb`.
pub const COLOUR_NAMES: [&str; 11] = [
    "blue", "red", "green", "yellow", "orange", "purple", "brown", "white", "black", "grey", "gray",
];

/// RGB in 0..=1 of a colour name of [`COLOUR_NAMES`] (any case) or a `#rrggbb` hex triplet; `None` for
/// anything else (scenario validation rejects it, naming the known colours).
///
/// ```
/// use arbornav_core::parse_colour;
/// assert_eq!(parse_colour("Red"), Some([0.85, 0.15, 0.15]));
/// assert_eq!(parse_colour("#00ffff"), Some([0.0, 1.0, 1.0]));
/// assert_eq!(parse_colour("cyan"), None);
/// ```
pub fn parse_colour(name: &str) -> Option<[f32; 3]> {
    let name = name.trim();
    if let Some(hex) = name.strip_prefix('#') {
        if hex.len() != 6 || !hex.chars().all(|c| c.is_ascii_hexdigit()) {
            return None;
        }
        let channel = |i: usize| {
            hex.get(i..i + 2)
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .map(|v| f32::from(v) / 255.0)
        };
        return Some([channel(0)?, channel(2)?, channel(4)?]);
    }
    Some(match name.to_ascii_lowercase().as_str() {
        "blue" => [0.15, 0.35, 0.85],
        "red" => [0.85, 0.15, 0.15],
        "green" => [0.15, 0.7, 0.25],
        "yellow" => [0.95, 0.85, 0.2],
        "orange" => [0.95, 0.55, 0.1],
        "purple" => [0.55, 0.25, 0.75],
        "brown" => [0.55, 0.37, 0.2],
        "white" => [0.95, 0.95, 0.95],
        "black" => [0.1, 0.1, 0.1],
        "grey" | "gray" => [0.55, 0.55, 0.55],
        _ => return None,
    })
}

/// RGB in 0..=1 of a colour ([`parse_colour`]); grey for an unknown one, which a validated scenario never
/// holds (a perceived object's colour comes from its scenario).
pub fn colour_rgb(name: &str) -> [f32; 3] {
    parse_colour(name).unwrap_or([0.6, 0.6, 0.6])
}
