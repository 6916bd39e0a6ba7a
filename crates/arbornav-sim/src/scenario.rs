//! Scenario files: the TOML format, its validation, and the built-in scenarios S1–S4.
//!
//! A scenario is read in two passes: serde turns the text into raw tables (syntax, unknown fields, missing
//! fields and types are its errors, with the line TOML gives), then [`Scenario::validate`] checks the
//! content and reports every problem it finds. Nothing in here may panic on any input.
//! The format is documented field by field in `docs/scenarios.md`.
//! It stays one file (about 1,070 lines before its tests): the raw tables, their validation and the
//! description share the private raw types, and every validation message points at a field of them.

use crate::ScenarioError;
use crate::error::Problem;
use arbornav_core::{
    ObjectId, ObjectKind, Rect, RobotSpec, TaskSpec, Vec2, Vec3, point_in_polygon,
};
use serde::Deserialize;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::Path;
use toml::Spanned;

/// Default number of primitives after which an episode ends unsuccessfully (the paper's 10 steps).
pub const DEFAULT_MAX_PRIMITIVES: u32 = 10;
/// Default height of the robot's sensor above the surface it stands on, metres.
pub const DEFAULT_SENSOR_HEIGHT_M: f64 = 0.38;
/// Default mass of a box, kilograms.
pub const DEFAULT_BOX_MASS_KG: f64 = 10.0;
/// Default friction coefficient of every body.
pub const DEFAULT_FRICTION: f64 = 0.6;
/// Largest world extent accepted, metres: planning walks a 0.1 m grid over the area.
pub const MAX_WORLD_EXTENT_M: f64 = 100.0;
/// Smallest object extent accepted, metres.
pub const MIN_EXTENT_M: f64 = 0.01;
/// Two footprints may share an edge, but may not overlap by more than this, metres.
const OVERLAP_TOLERANCE_M: f64 = 1e-6;

/// Where and how the robot starts.
#[derive(Clone, Debug, PartialEq)]
pub struct StartPose {
    /// Centre of the robot's footprint, metres.
    pub position_m: Vec2,
    /// Heading, radians counter-clockwise from +x (east).
    pub yaw_rad: f64,
}

/// Parameters of the simulated perception (see `docs/perception.md`).
///
/// The standard deviation of an estimate seen from distance `d` is `base + per_m * d`: close objects are seen
/// well, far ones poorly. The parameters do not depend on the episode seed; the seed picks the draws.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerceptionConfig {
    /// Size error standard deviation at distance 0, metres.
    pub size_sigma_base_m: f64,
    /// Growth of the size error standard deviation per metre of distance.
    pub size_sigma_per_m: f64,
    /// Position error standard deviation at distance 0, metres.
    pub position_sigma_base_m: f64,
    /// Growth of the position error standard deviation per metre of distance.
    pub position_sigma_per_m: f64,
    /// A size estimate that changes by more than this (any extent), metres, counts as a revision and is
    /// reported in `Observation::revised_objects`.
    pub revision_threshold_m: f64,
    /// A position estimate that changes by more than this (either coordinate), metres, counts as a revision.
    pub position_revision_threshold_m: f64,
    /// Walls are perceived with their exact geometry (a map would give them).
    pub exact_walls: bool,
    /// The robot also sees from the poses it passes during a primitive on the ground, every
    /// [`crate::GLIMPSE_SPACING_M`] (see [`crate::Perception::glimpse`]); off, it sees only where a
    /// primitive ends.
    pub sees_on_the_way: bool,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        Self {
            size_sigma_base_m: 0.005,
            size_sigma_per_m: 0.006,
            position_sigma_base_m: 0.01,
            position_sigma_per_m: 0.01,
            revision_threshold_m: 0.03,
            position_revision_threshold_m: 0.15,
            exact_walls: true,
            sees_on_the_way: true,
        }
    }
}

/// One object of a scenario, in ground truth.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectSpec {
    pub id: ObjectId,
    pub kind: ObjectKind,
    pub colour: String,
    /// Extents along x, y, z, metres (axis-aligned, standing on the ground).
    pub size_m: Vec3,
    /// Centre of the footprint, metres.
    pub position_m: Vec2,
    pub mass_kg: f64,
    pub friction: f64,
    /// Hidden from the robot until it tries to push. Only boxes may be movable.
    pub movable: bool,
    /// Systematic error of the height estimate per metre of distance (negative: looks lower from afar).
    /// Hidden from the robot; models a box that looks climbable from far away but is not.
    pub height_bias_per_m: f64,
}

impl ObjectSpec {
    /// The footprint in ground truth.
    pub fn footprint(&self) -> Rect {
        Rect::from_center(self.position_m, self.size_m.x, self.size_m.y)
    }
}

/// A validated scenario: the world, the robot, the task, and the text it was read from.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    pub name: String,
    /// The user's instruction, in words.
    pub instruction: String,
    /// How the scenario was built and why (what the paper says, what was chosen).
    pub description: String,
    pub max_primitives: u32,
    pub bounds: Rect,
    /// The feasible area, a simple polygon; defaults to the bounds rectangle.
    pub area: Vec<Vec2>,
    /// The object whose top is the goal (a platform).
    pub goal: ObjectId,
    pub robot: RobotSpec,
    pub start: StartPose,
    /// Height of the sensor above the surface the robot stands on, metres.
    pub sensor_height_m: f64,
    pub perception: PerceptionConfig,
    /// In file order.
    pub objects: Vec<ObjectSpec>,
    /// The file name (or `builtin:S1`) that errors and recordings refer to.
    pub origin: String,
    source: String,
    /// Line of each table or field as far as the parser told (`robot`, `objects[3]`, ...).
    lines: BTreeMap<String, usize>,
}

// ---- raw TOML shape -------------------------------------------------------------------------------------

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: String,
    instruction: String,
    #[serde(default)]
    description: String,
    #[serde(default)]
    max_primitives: Option<Spanned<i64>>,
    bounds: Spanned<RawBounds>,
    #[serde(default)]
    area: Option<Spanned<Vec<[f64; 2]>>>,
    goal: Spanned<RawGoal>,
    robot: Spanned<RawRobot>,
    #[serde(default)]
    perception: Option<Spanned<PerceptionConfig>>,
    objects: Vec<Spanned<RawObject>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBounds {
    min: [f64; 2],
    max: [f64; 2],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGoal {
    object: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPose {
    x: f64,
    y: f64,
    #[serde(default)]
    yaw_deg: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    start: RawPose,
    length_m: Option<f64>,
    width_m: Option<f64>,
    height_m: Option<f64>,
    max_climb_m: Option<f64>,
    sensing_range_m: Option<f64>,
    fov_deg: Option<f64>,
    walk_speed_m_s: Option<f64>,
    push_speed_m_s: Option<f64>,
    reach_m: Option<f64>,
    sensor_height_m: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObject {
    id: String,
    kind: ObjectKind,
    colour: String,
    size_m: [f64; 3],
    position_m: [f64; 2],
    mass_kg: Option<f64>,
    friction: Option<f64>,
    movable: Option<bool>,
    height_bias_per_m: Option<f64>,
}

// ---- built-in scenarios ---------------------------------------------------------------------------------

const BUILTINS: [(&str, &str); 4] = [
    ("S1", include_str!("../../../assets/scenarios/s1.toml")),
    ("S2", include_str!("../../../assets/scenarios/s2.toml")),
    ("S3", include_str!("../../../assets/scenarios/s3.toml")),
    ("S4", include_str!("../../../assets/scenarios/s4.toml")),
];

/// Names of the built-in scenarios, in order.
pub fn builtin_names() -> Vec<&'static str> {
    BUILTINS.iter().map(|(n, _)| *n).collect()
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn from_path(path: &Path) -> Result<Scenario, ScenarioError> {
        let origin = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| ScenarioError::Io {
            origin: origin.clone(),
            source,
        })?;
        Self::from_bytes(&bytes, &origin)
    }

    /// Validates a scenario from raw bytes (rejects binary data with a clear error).
    pub fn from_bytes(bytes: &[u8], origin: &str) -> Result<Scenario, ScenarioError> {
        let text = std::str::from_utf8(bytes).map_err(|e| ScenarioError::NotText {
            origin: origin.to_string(),
            byte_offset: e.valid_up_to(),
        })?;
        if text.contains('\0') {
            let byte_offset = text.find('\0').unwrap_or(0);
            return Err(ScenarioError::NotText {
                origin: origin.to_string(),
                byte_offset,
            });
        }
        Self::from_toml_str(text, origin)
    }

    /// Parses and validates scenario text; `origin` names it in errors (a file name).
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        let origin = origin.to_string();
        let meaningful = text.lines().any(|l| {
            let t = l.trim();
            !t.is_empty() && !t.starts_with('#')
        });
        if !meaningful {
            return Err(ScenarioError::Empty { origin });
        }
        // Editors on Windows may start a UTF-8 file with a byte-order mark, which TOML does not allow.
        let body = text.strip_prefix('\u{feff}').unwrap_or(text);
        let raw: RawScenario = toml::from_str(body).map_err(|e| parse_error(&origin, body, &e))?;
        let mut scenario = Self::from_raw(raw, body, origin);
        scenario.source = text.to_string();
        scenario.validate()?;
        Ok(scenario)
    }

    /// A built-in scenario by name (`S1`..`S4`, case-insensitive). Embedded in the binary, so it works from any
    /// directory.
    pub fn builtin(name: &str) -> Result<Scenario, ScenarioError> {
        let (canonical, text) = BUILTINS
            .iter()
            .find(|(n, _)| n.eq_ignore_ascii_case(name.trim()))
            .ok_or_else(|| ScenarioError::UnknownBuiltin {
                name: name.to_string(),
                known: builtin_names().join(", "),
            })?;
        Self::from_toml_str(text, &format!("builtin:{canonical}"))
    }

    /// The original text of the file, byte for byte (to record as an attachment).
    pub fn source_text(&self) -> &str {
        &self.source
    }

    /// The static task the planner sees.
    pub fn task(&self) -> TaskSpec {
        TaskSpec {
            name: self.name.clone(),
            instruction: self.instruction.clone(),
            goal_object: self.goal.clone(),
            bounds: self.bounds,
            area: self.area.clone(),
            robot: self.robot.clone(),
            max_primitives: self.max_primitives,
        }
    }

    /// The object with this id.
    pub fn object(&self, id: &ObjectId) -> Option<&ObjectSpec> {
        self.objects.iter().find(|o| &o.id == id)
    }

    fn from_raw(raw: RawScenario, text: &str, origin: String) -> Scenario {
        let mut lines = BTreeMap::new();
        let line_of = |span: std::ops::Range<usize>| line_col(text, span.start).0;
        lines.insert("bounds".to_string(), line_of(raw.bounds.span()));
        lines.insert("goal".to_string(), line_of(raw.goal.span()));
        lines.insert("robot".to_string(), line_of(raw.robot.span()));
        let max_primitives = match &raw.max_primitives {
            Some(m) => {
                lines.insert("max_primitives".to_string(), line_of(m.span()));
                u32::try_from(*m.get_ref()).unwrap_or(0)
            }
            None => DEFAULT_MAX_PRIMITIVES,
        };
        let bounds_raw = raw.bounds.into_inner();
        let bounds = Rect {
            min: Vec2::new(bounds_raw.min[0], bounds_raw.min[1]),
            max: Vec2::new(bounds_raw.max[0], bounds_raw.max[1]),
        };
        let area = match raw.area {
            Some(a) => {
                lines.insert("area".to_string(), line_of(a.span()));
                a.into_inner()
                    .iter()
                    .map(|p| Vec2::new(p[0], p[1]))
                    .collect()
            }
            None => vec![
                bounds.min,
                Vec2::new(bounds.max.x, bounds.min.y),
                bounds.max,
                Vec2::new(bounds.min.x, bounds.max.y),
            ],
        };
        let perception = match raw.perception {
            Some(p) => {
                lines.insert("perception".to_string(), line_of(p.span()));
                p.into_inner()
            }
            None => PerceptionConfig::default(),
        };
        let r = raw.robot.into_inner();
        let d = RobotSpec::default();
        let robot = RobotSpec {
            length_m: r.length_m.unwrap_or(d.length_m),
            width_m: r.width_m.unwrap_or(d.width_m),
            height_m: r.height_m.unwrap_or(d.height_m),
            max_climb_m: r.max_climb_m.unwrap_or(d.max_climb_m),
            sensing_range_m: r.sensing_range_m.unwrap_or(d.sensing_range_m),
            fov_deg: r.fov_deg.unwrap_or(d.fov_deg),
            walk_speed_m_s: r.walk_speed_m_s.unwrap_or(d.walk_speed_m_s),
            push_speed_m_s: r.push_speed_m_s.unwrap_or(d.push_speed_m_s),
            reach_m: r.reach_m.unwrap_or(d.reach_m),
        };
        let start = StartPose {
            position_m: Vec2::new(r.start.x, r.start.y),
            yaw_rad: r.start.yaw_deg.to_radians(),
        };
        let objects = raw
            .objects
            .into_iter()
            .enumerate()
            .map(|(i, o)| {
                lines.insert(format!("objects[{i}]"), line_of(o.span()));
                let o = o.into_inner();
                let movable_default = o.kind == ObjectKind::Box;
                ObjectSpec {
                    id: ObjectId::new(o.id),
                    kind: o.kind,
                    colour: o.colour,
                    size_m: Vec3::new(o.size_m[0], o.size_m[1], o.size_m[2]),
                    position_m: Vec2::new(o.position_m[0], o.position_m[1]),
                    mass_kg: o.mass_kg.unwrap_or(DEFAULT_BOX_MASS_KG),
                    friction: o.friction.unwrap_or(DEFAULT_FRICTION),
                    movable: o.movable.unwrap_or(movable_default),
                    height_bias_per_m: o.height_bias_per_m.unwrap_or(0.0),
                }
            })
            .collect();
        Scenario {
            name: raw.name,
            instruction: raw.instruction,
            description: raw.description,
            max_primitives,
            bounds,
            area,
            goal: ObjectId::new(raw.goal.into_inner().object),
            robot,
            start,
            sensor_height_m: r.sensor_height_m.unwrap_or(DEFAULT_SENSOR_HEIGHT_M),
            perception,
            objects,
            origin,
            source: text.to_string(),
            lines,
        }
    }

    /// Checks the content and reports every problem found (not only the first), each with its field and,
    /// where the file tells, its line.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let mut v = Validator {
            scenario: self,
            problems: Vec::new(),
        };
        v.run();
        if v.problems.is_empty() {
            Ok(())
        } else {
            Err(ScenarioError::Invalid {
                origin: self.origin.clone(),
                problems: v.problems,
            })
        }
    }

    /// The line of a field, e.g. `objects[2].size_m`: the line of the field itself when it is written as
    /// `key = ...` inside the table the parser located, otherwise the line of that table.
    fn field_line(&self, field: &str) -> Option<usize> {
        if let Some(l) = self.lines.get(field) {
            return Some(*l);
        }
        let (table, key) = match field.rsplit_once('.') {
            Some((t, k)) => (t.to_string(), k),
            None => (String::new(), field),
        };
        let key = key.split('[').next().unwrap_or(key);
        let table_line = if table.is_empty() {
            Some(1)
        } else {
            self.field_line(&table)
        };
        let start = table_line.unwrap_or(1);
        for (i, l) in self
            .source
            .lines()
            .enumerate()
            .skip(start.saturating_sub(1))
        {
            let t = l.trim_start();
            if i + 1 > start && t.starts_with('[') {
                break;
            }
            if let Some(rest) = t.strip_prefix(key)
                && rest.trim_start().starts_with('=')
            {
                return Some(i + 1);
            }
            // inline tables: `robot = { start = {...}, fov_deg = 120 }`
            if i + 1 == start && l.contains(&format!("{key} =")) {
                return Some(i + 1);
            }
        }
        table_line
    }

    /// The layout in words, for `arbornav scenario show`.
    pub fn describe(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "{} ({})", self.name, self.origin);
        let _ = writeln!(s, "Instruction: {}", self.instruction);
        let about = self
            .description
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        if !about.is_empty() {
            let _ = writeln!(s, "About: {about}");
        }
        let b = self.bounds;
        let _ = writeln!(
            s,
            "World: {:.2} x {:.2} m (x {:.2}..{:.2}, y {:.2}..{:.2}); x east, y north, z up.",
            b.max.x - b.min.x,
            b.max.y - b.min.y,
            b.min.x,
            b.max.x,
            b.min.y,
            b.max.y
        );
        let pts: Vec<String> = self
            .area
            .iter()
            .map(|p| format!("({:.2}, {:.2})", p.x, p.y))
            .collect();
        let _ = writeln!(
            s,
            "Feasible area: {} corners: {}.",
            self.area.len(),
            pts.join(", ")
        );
        let r = &self.robot;
        let _ = writeln!(
            s,
            "Robot: starts at ({:.2}, {:.2}) facing {:.0} deg ({}); body {:.2} x {:.2} x {:.2} m; climbs up to {:.2} m; sees {:.1} m over a {:.0} deg field of view from {:.2} m up.",
            self.start.position_m.x,
            self.start.position_m.y,
            self.start.yaw_rad.to_degrees(),
            compass(self.start.yaw_rad),
            r.length_m,
            r.width_m,
            r.height_m,
            r.max_climb_m,
            r.sensing_range_m,
            r.fov_deg,
            self.sensor_height_m
        );
        let goal_h = self
            .object(&self.goal)
            .map(|o| o.size_m.z)
            .unwrap_or(f64::NAN);
        let _ = writeln!(
            s,
            "Goal: stand on top of `{}` ({:.2} m high) within {} primitives.",
            self.goal, goal_h, self.max_primitives
        );
        let _ = writeln!(s, "Objects ({}):", self.objects.len());
        let mut objs: Vec<&ObjectSpec> = self.objects.iter().collect();
        objs.sort_by(|a, b| a.id.cmp(&b.id));
        for o in objs {
            let fp = o.footprint();
            let hidden = match o.kind {
                ObjectKind::Box => {
                    let m = if o.movable { "movable" } else { "immovable" };
                    let bias = if o.height_bias_per_m != 0.0 {
                        format!(
                            ", looks {:+.3} m per metre of distance in height",
                            o.height_bias_per_m
                        )
                    } else {
                        String::new()
                    };
                    format!(
                        "; {:.1} kg, friction {:.2}; hidden truth: {m}{bias}",
                        o.mass_kg, o.friction
                    )
                }
                _ => String::new(),
            };
            let _ = writeln!(
                s,
                "  - {:<14} {:<8} {:<7} {:.2} x {:.2} x {:.2} m, centre ({:.2}, {:.2}), spans x {:.2}..{:.2}, y {:.2}..{:.2}{}",
                o.id.as_str(),
                o.kind.as_str(),
                o.colour,
                o.size_m.x,
                o.size_m.y,
                o.size_m.z,
                o.position_m.x,
                o.position_m.y,
                fp.min.x,
                fp.max.x,
                fp.min.y,
                fp.max.y,
                hidden
            );
        }
        s
    }
}

/// The compass word of a heading: the one wording of directions ([`arbornav_core::compass`]).
fn compass(yaw_rad: f64) -> &'static str {
    arbornav_core::compass(Vec2::new(yaw_rad.cos(), yaw_rad.sin()))
}

/// 1-based line and column of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let col = before
        .rsplit('\n')
        .next()
        .map(|l| l.chars().count())
        .unwrap_or(0)
        + 1;
    (line, col)
}

fn parse_error(origin: &str, text: &str, e: &toml::de::Error) -> ScenarioError {
    let span = e.span().unwrap_or(0..0);
    let (line, column) = line_col(text, span.start);
    let source_line = text
        .lines()
        .nth(line.saturating_sub(1))
        .unwrap_or("")
        .to_string();
    let reason = e.message().trim().to_string();
    // The field: named in the message for unknown and missing fields, else the key of the offending line.
    let named = reason
        .split('`')
        .nth(1)
        .filter(|_| reason.contains("field `"))
        .map(str::to_string);
    let field = named.unwrap_or_else(|| {
        let t = source_line.trim();
        if let Some(h) = t.strip_prefix('[') {
            h.trim_matches(|c| c == '[' || c == ']').trim().to_string()
        } else if let Some((k, _)) = t.split_once('=') {
            k.trim().to_string()
        } else {
            "(document)".to_string()
        }
    });
    ScenarioError::Parse {
        origin: origin.to_string(),
        line,
        column,
        field,
        reason,
        source_line,
    }
}

// ---- validation -----------------------------------------------------------------------------------------

struct Validator<'a> {
    scenario: &'a Scenario,
    problems: Vec<Problem>,
}

fn finite2(p: Vec2) -> bool {
    p.is_finite()
}

impl Validator<'_> {
    fn problem(&mut self, field: impl Into<String>, reason: impl Into<String>) {
        let field = field.into();
        let line = self.scenario.field_line(&field);
        self.problems.push(Problem {
            field,
            line,
            reason: reason.into(),
        });
    }

    fn positive(&mut self, field: &str, value: f64) -> bool {
        if !value.is_finite() {
            self.problem(field, format!("must be a finite number, got {value}"));
            false
        } else if value <= 0.0 {
            self.problem(field, format!("must be greater than 0, got {value}"));
            false
        } else {
            true
        }
    }

    fn run(&mut self) {
        let s = self.scenario;
        if s.name.trim().is_empty() {
            self.problem("name", "must not be empty");
        }
        if s.instruction.trim().is_empty() {
            self.problem("instruction", "must not be empty");
        }
        if s.max_primitives == 0 || s.max_primitives > 1000 {
            self.problem(
                "max_primitives",
                format!("must be between 1 and 1000, got {}", s.max_primitives),
            );
        }
        let bounds_ok = self.check_bounds();
        // The default area is the bounds rectangle: with broken bounds there is nothing more to say about it.
        let area_given = self.scenario.lines.contains_key("area");
        let area_ok = (area_given || bounds_ok) && self.check_area(bounds_ok);
        self.check_robot(bounds_ok, area_ok);
        self.check_perception();
        let valid_objects = self.check_objects(bounds_ok, area_ok);
        self.check_overlaps(&valid_objects);
        self.check_goal();
        self.check_start_clear(&valid_objects);
    }

    fn check_bounds(&mut self) -> bool {
        let b = self.scenario.bounds;
        if !finite2(b.min) || !finite2(b.max) {
            self.problem("bounds", "corners must be finite numbers");
            return false;
        }
        if b.min.x >= b.max.x || b.min.y >= b.max.y {
            self.problem(
                "bounds",
                format!(
                    "`min` must be smaller than `max` on both axes, got min ({}, {}) max ({}, {})",
                    b.min.x, b.min.y, b.max.x, b.max.y
                ),
            );
            return false;
        }
        let size = b.size();
        if size.x > MAX_WORLD_EXTENT_M || size.y > MAX_WORLD_EXTENT_M {
            self.problem(
                "bounds",
                format!(
                    "the world may be at most {MAX_WORLD_EXTENT_M} m across (planning walks a 0.1 m grid), got {} x {} m",
                    size.x, size.y
                ),
            );
            return false;
        }
        true
    }

    fn check_area(&mut self, bounds_ok: bool) -> bool {
        let area = &self.scenario.area;
        if area.len() < 3 {
            self.problem(
                "area",
                format!("a polygon needs at least 3 points, got {}", area.len()),
            );
            return false;
        }
        if let Some(i) = area.iter().position(|p| !p.is_finite()) {
            self.problem(format!("area[{i}]"), "coordinates must be finite numbers");
            return false;
        }
        let n = area.len();
        let mut ok = true;
        for i in 0..n {
            let (a, b) = (area[i], area[(i + 1) % n]);
            if a.distance(b) < 1e-9 {
                self.problem(
                    format!("area[{i}]"),
                    "repeats the next point (zero-length edge)",
                );
                ok = false;
            }
        }
        if !ok {
            return false;
        }
        if let Some((i, j)) = self_intersection(area) {
            self.problem(
                "area",
                format!(
                    "the polygon is self-intersecting: edge {i}->{} crosses edge {j}->{}",
                    (i + 1) % n,
                    (j + 1) % n
                ),
            );
            return false;
        }
        let twice_area: f64 = (0..n).map(|i| area[i].cross(area[(i + 1) % n])).sum();
        if twice_area.abs() < 1e-9 {
            self.problem("area", "the polygon has zero area");
            return false;
        }
        if bounds_ok {
            let b = self.scenario.bounds.inflate(1e-9);
            for (i, p) in area.iter().enumerate() {
                if !b.contains(*p) {
                    self.problem(
                        format!("area[{i}]"),
                        format!("point ({}, {}) lies outside the bounds", p.x, p.y),
                    );
                    ok = false;
                }
            }
        }
        ok
    }

    fn check_robot(&mut self, bounds_ok: bool, area_ok: bool) {
        let s = self.scenario;
        let r = &s.robot;
        self.positive("robot.length_m", r.length_m);
        self.positive("robot.width_m", r.width_m);
        self.positive("robot.height_m", r.height_m);
        if self.positive("robot.max_climb_m", r.max_climb_m) && r.max_climb_m > 2.0 {
            self.problem(
                "robot.max_climb_m",
                format!(
                    "{} m is not a plausible step height (max 2 m)",
                    r.max_climb_m
                ),
            );
        }
        self.positive("robot.sensing_range_m", r.sensing_range_m);
        if !(r.fov_deg.is_finite() && r.fov_deg > 0.0 && r.fov_deg <= 360.0) {
            self.problem(
                "robot.fov_deg",
                format!("must be in (0, 360] degrees, got {}", r.fov_deg),
            );
        }
        self.positive("robot.walk_speed_m_s", r.walk_speed_m_s);
        self.positive("robot.push_speed_m_s", r.push_speed_m_s);
        self.positive("robot.reach_m", r.reach_m);
        self.positive("robot.sensor_height_m", s.sensor_height_m);
        let p = s.start.position_m;
        if !p.is_finite() {
            self.problem("robot.start", "x and y must be finite numbers");
            return;
        }
        if !s.start.yaw_rad.is_finite() {
            self.problem("robot.start.yaw_deg", "must be a finite number");
        }
        if bounds_ok && !s.bounds.contains(p) {
            self.problem(
                "robot.start",
                format!("({}, {}) lies outside the bounds", p.x, p.y),
            );
        } else if area_ok && !point_in_polygon(p, &s.area) {
            self.problem(
                "robot.start",
                format!("({}, {}) lies outside the feasible area", p.x, p.y),
            );
        }
    }

    fn check_perception(&mut self) {
        let c = &self.scenario.perception;
        for (name, v) in [
            ("perception.size_sigma_base_m", c.size_sigma_base_m),
            ("perception.size_sigma_per_m", c.size_sigma_per_m),
            ("perception.position_sigma_base_m", c.position_sigma_base_m),
            ("perception.position_sigma_per_m", c.position_sigma_per_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                self.problem(name, format!("must be a finite number >= 0, got {v}"));
            }
        }
        self.positive("perception.revision_threshold_m", c.revision_threshold_m);
        self.positive(
            "perception.position_revision_threshold_m",
            c.position_revision_threshold_m,
        );
    }

    /// Returns the indices of objects whose geometry is valid (for the pairwise checks).
    fn check_objects(&mut self, bounds_ok: bool, area_ok: bool) -> Vec<usize> {
        let s = self.scenario;
        if s.objects.is_empty() {
            self.problem("objects", "a scenario needs at least the goal platform");
        }
        let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
        let mut valid = Vec::new();
        for (i, o) in s.objects.iter().enumerate() {
            let f = |k: &str| format!("objects[{i}].{k}");
            let id = o.id.as_str();
            if id.is_empty() {
                self.problem(f("id"), "must not be empty");
            } else if !id
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            {
                self.problem(
                    f("id"),
                    format!("`{id}` may use only ASCII letters, digits, `_` and `-`"),
                );
            } else if let Some(first) = seen.get(id) {
                self.problem(
                    f("id"),
                    format!("duplicate id `{id}` (already used by objects[{first}])"),
                );
            } else {
                seen.insert(id, i);
            }
            if o.colour.trim().is_empty() {
                self.problem(f("colour"), "must not be empty");
            } else if arbornav_core::parse_colour(&o.colour).is_none() {
                self.problem(
                    f("colour"),
                    format!(
                        "unknown colour `{}` of `{id}`: use one of {} or a hex triplet `#rrggbb`",
                        o.colour,
                        arbornav_core::COLOUR_NAMES.join(", ")
                    ),
                );
            }
            let mut geometry_ok = true;
            for (axis, v) in [("x", o.size_m.x), ("y", o.size_m.y), ("z", o.size_m.z)] {
                if !v.is_finite() {
                    self.problem(
                        f("size_m"),
                        format!("{axis} extent of `{id}` must be a finite number, got {v}"),
                    );
                    geometry_ok = false;
                } else if v <= 0.0 {
                    self.problem(
                        f("size_m"),
                        format!("{axis} extent of `{id}` must be greater than 0, got {v}"),
                    );
                    geometry_ok = false;
                } else if v < MIN_EXTENT_M {
                    self.problem(
                        f("size_m"),
                        format!(
                            "{axis} extent of `{id}` must be at least {MIN_EXTENT_M} m, got {v}"
                        ),
                    );
                    geometry_ok = false;
                }
            }
            if !o.position_m.is_finite() {
                self.problem(
                    f("position_m"),
                    format!("position of `{id}` must be finite numbers"),
                );
                geometry_ok = false;
            }
            if geometry_ok && bounds_ok {
                let fp = o.footprint();
                let b = s.bounds.inflate(1e-9);
                if !(b.contains(fp.min) && b.contains(fp.max)) {
                    self.problem(
                        f("position_m"),
                        format!(
                            "`{id}` (x {:.3}..{:.3}, y {:.3}..{:.3}) extends outside the bounds",
                            fp.min.x, fp.max.x, fp.min.y, fp.max.y
                        ),
                    );
                    geometry_ok = false;
                }
            }
            if geometry_ok && area_ok && o.kind != ObjectKind::Wall {
                let fp = o.footprint().inflate(-1e-6);
                let corners = [
                    fp.min,
                    Vec2::new(fp.max.x, fp.min.y),
                    fp.max,
                    Vec2::new(fp.min.x, fp.max.y),
                    fp.center(),
                ];
                if corners.iter().any(|c| !point_in_polygon(*c, &s.area)) {
                    self.problem(
                        f("position_m"),
                        format!("{} `{id}` is not inside the feasible area", o.kind.as_str()),
                    );
                }
            }
            if !(o.mass_kg.is_finite() && o.mass_kg > 0.0) {
                self.problem(
                    f("mass_kg"),
                    format!("must be a finite number greater than 0, got {}", o.mass_kg),
                );
            }
            if !(o.friction.is_finite() && o.friction >= 0.0) {
                self.problem(
                    f("friction"),
                    format!("must be a finite number >= 0, got {}", o.friction),
                );
            }
            if o.movable && o.kind != ObjectKind::Box {
                self.problem(
                    f("movable"),
                    format!("only boxes can be movable; `{id}` is a {}", o.kind.as_str()),
                );
            }
            if !o.height_bias_per_m.is_finite() {
                self.problem(f("height_bias_per_m"), "must be a finite number");
            }
            if geometry_ok {
                valid.push(i);
            }
        }
        valid
    }

    fn check_overlaps(&mut self, valid: &[usize]) {
        let objs = &self.scenario.objects;
        for (k, &i) in valid.iter().enumerate() {
            for &j in valid.iter().skip(k + 1) {
                let (a, b) = (&objs[i], &objs[j]);
                if a.footprint().overlaps(&b.footprint(), OVERLAP_TOLERANCE_M) {
                    self.problem(
                        format!("objects[{j}].position_m"),
                        format!("`{}` overlaps `{}` (objects[{i}])", b.id, a.id),
                    );
                }
            }
        }
    }

    fn check_goal(&mut self) {
        let s = self.scenario;
        match s.objects.iter().find(|o| o.id == s.goal) {
            None => {
                let ids: BTreeSet<&str> = s.objects.iter().map(|o| o.id.as_str()).collect();
                let known = ids.into_iter().collect::<Vec<_>>().join(", ");
                self.problem(
                    "goal.object",
                    format!("no object `{}` (objects: {known})", s.goal),
                );
            }
            Some(o) if o.kind != ObjectKind::Platform => {
                self.problem(
                    "goal.object",
                    format!(
                        "the goal must be on top of a platform, but `{}` is a {}",
                        o.id,
                        o.kind.as_str()
                    ),
                );
            }
            Some(_) => {}
        }
    }

    fn check_start_clear(&mut self, valid: &[usize]) {
        let s = self.scenario;
        let p = s.start.position_m;
        if !(p.is_finite() && s.robot.width_m.is_finite() && s.robot.width_m > 0.0) {
            return;
        }
        let r = s.robot.clearance_radius_m();
        for &i in valid {
            let o = &s.objects[i];
            let d = o.footprint().distance_to_point(p);
            if d < r - 1e-9 {
                let how = if d <= 0.0 { "inside" } else { "too close to" };
                self.problem(
                    "robot.start",
                    format!(
                        "({}, {}) is {how} `{}` (the robot needs {:.3} m of clearance, has {:.3} m)",
                        p.x, p.y, o.id, r, d
                    ),
                );
            }
        }
    }
}

fn orient(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    (b - a).cross(c - a)
}

fn on_segment(a: Vec2, b: Vec2, p: Vec2) -> bool {
    p.x >= a.x.min(b.x) - 1e-12
        && p.x <= a.x.max(b.x) + 1e-12
        && p.y >= a.y.min(b.y) - 1e-12
        && p.y <= a.y.max(b.y) + 1e-12
}

fn segments_intersect(p1: Vec2, p2: Vec2, q1: Vec2, q2: Vec2) -> bool {
    let (d1, d2, d3, d4) = (
        orient(q1, q2, p1),
        orient(q1, q2, p2),
        orient(p1, p2, q1),
        orient(p1, p2, q2),
    );
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    (d1 == 0.0 && on_segment(q1, q2, p1))
        || (d2 == 0.0 && on_segment(q1, q2, p2))
        || (d3 == 0.0 && on_segment(p1, p2, q1))
        || (d4 == 0.0 && on_segment(p1, p2, q2))
}

/// The first pair of non-adjacent edges that touch or cross, if any.
fn self_intersection(poly: &[Vec2]) -> Option<(usize, usize)> {
    let n = poly.len();
    for i in 0..n {
        for j in (i + 1)..n {
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            if adjacent {
                continue;
            }
            if segments_intersect(poly[i], poly[(i + 1) % n], poly[j], poly[(j + 1) % n]) {
                return Some((i, j));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_are_one_based() {
        assert_eq!(line_col("a\nbc\nd", 3), (2, 2));
        assert_eq!(line_col("", 5), (1, 1));
    }

    #[test]
    fn bowtie_is_self_intersecting_and_square_is_not() {
        let sq = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ];
        assert_eq!(self_intersection(&sq), None);
        let bow = [
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 1.0),
        ];
        assert!(self_intersection(&bow).is_some());
    }

    #[test]
    fn compass_names() {
        assert_eq!(compass(0.0), "east");
        assert_eq!(compass(std::f64::consts::FRAC_PI_2), "north");
        assert_eq!(compass(-std::f64::consts::FRAC_PI_2), "south");
    }
}
