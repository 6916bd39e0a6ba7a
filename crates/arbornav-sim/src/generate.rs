//! Seeded procedural scenes in the scenario format (`docs/scenarios.md`, "Generating scenes"), and the
//! suites built from them.
//!
//! A scene is drawn from knobs, not templates: the area's size and shape (a rectangle, or an L- or U-shaped
//! polygon), barriers across it with gaps (open, or closed by a box) and thick barriers whose gaps are
//! corridors, tall occluding walls, boxes of mixed sizes, heights (some above the climb limit), masses and
//! movability, estimate biases (a tall box that looks low from afar), the start position and heading (the
//! goal and the useful boxes may lie behind the robot), the goal's height (directly climbable, or a stair
//! of one to three boxes), and a share of scenes that cannot be solved. Each level ([`LEVELS`]) sets the
//! ranges the knobs are drawn from; the canonical layout (start west, goal east) is then turned by one of
//! the eight rotations and mirrors that keep boxes axis-aligned.
//!
//! Every scene is validated by [`Scenario::from_toml_str`] (what `scenario check` runs) and labelled with
//! the reference planner ([`crate::reference_plan_within`]) within [`LABEL_BUDGET_EVALUATIONS`] primitive
//! evaluations and no time limit, so that the label, like every byte of the file, depends on the seed alone:
//! the same `(seed, level, index)` gives the same text on every machine.
//!
//! ```
//! use arbornav_sim::generate::{generate, generate_one};
//! use arbornav_sim::Reference;
//!
//! let scenes = generate(7, 1, 2).unwrap();
//! assert_eq!(scenes.len(), 2);
//! let first = &scenes[0];
//! assert_eq!(first.file_name, "l1-s7-000.toml");
//! // The file is a valid scenario, and it carries its reference label in its description.
//! let parsed = arbornav_sim::Scenario::from_toml_str(&first.text, &first.file_name).unwrap();
//! assert_eq!(parsed.name, "L1-s7-000");
//! assert!(matches!(first.reference, Reference::Optimum { .. } | Reference::Infeasible | Reference::Unproven { .. }));
//! // Deterministic: the same seed, level and index give the same bytes.
//! assert_eq!(generate_one(7, 1, 0).unwrap().text, first.text);
//! ```
//!
//! It stays one file (about 1,250 lines before its tests): the knobs, the drawing of one scene and the
//! labelling of a suite form one seeded sequence of draws, and moving any draw changes every committed
//! suite, which `tests/suite.rs` regenerates byte for byte.

use crate::reference::Reference;
use crate::scenario::Scenario;
use arbornav_core::{Rect, Vec2};
use arbornav_rules::SearchBudget;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// The difficulty levels, easiest first.
pub const LEVELS: std::ops::RangeInclusive<u32> = 1..=5;

/// Draws of one scene before the generator gives up on fitting its objects (never reached by the levels).
const MAX_DRAWS: usize = 100;

/// Most scenes one call generates.
pub const MAX_COUNT: usize = 10_000;

/// Primitive evaluations the reference planner may spend on a label (deterministic; no time limit). The
/// same number as [`crate::REFERENCE_MAX_EVALUATIONS`], so that `scenario show` and `bench` agree with the
/// label unless their time limit cuts them first.
pub const LABEL_BUDGET_EVALUATIONS: u64 = crate::reference::REFERENCE_MAX_EVALUATIONS;

/// The robot's highest step in every generated scene (the default robot's).
const CLIMB_M: f64 = 0.25;
/// Colours of boxes, in the order their ids are handed out (all known to `arbornav_core::colour_rgb`).
const BOX_COLOURS: [&str; 9] = [
    "red", "blue", "green", "yellow", "orange", "purple", "brown", "black", "white",
];

/// Why nothing was generated.
#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    #[error("level {0} does not exist (levels: 1 to 5)")]
    UnknownLevel(u32),
    #[error("--count must be between 1 and {MAX_COUNT}, got {0}")]
    Count(usize),
    #[error("unknown suite `{name}` (suites: {known})")]
    UnknownSuite { name: String, known: String },
    /// A generated scene failed validation: a bug of the generator, reported rather than written.
    #[error("generated scene {name} is invalid (a generator bug): {source}")]
    Invalid {
        name: String,
        #[source]
        source: Box<crate::ScenarioError>,
    },
    #[error("scene {name}: its objects did not fit in {MAX_DRAWS} draws")]
    Crowded { name: String },
    #[error("{path}: {reason}")]
    Index { path: String, reason: String },
}

/// One generated scene.
#[derive(Clone, Debug)]
pub struct Generated {
    /// `l{level}-s{seed}-{index:03}.toml`.
    pub file_name: String,
    /// The scenario file, byte for byte.
    pub text: String,
    pub scenario: Scenario,
    pub level: u32,
    pub seed: u64,
    pub index: usize,
    /// The reference planner's label (within [`LABEL_BUDGET_EVALUATIONS`]).
    pub reference: Reference,
    /// Whether the generator meant the scene to be unsolvable (the label is what counts).
    pub meant_unsolvable: bool,
}

/// `count` scenes of `level` from `seed`: scene `i` is [`generate_one`]`(seed, level, i)`.
pub fn generate(seed: u64, level: u32, count: usize) -> Result<Vec<Generated>, GenerateError> {
    if !(1..=MAX_COUNT).contains(&count) {
        return Err(GenerateError::Count(count));
    }
    (0..count).map(|i| generate_one(seed, level, i)).collect()
}

/// Scene `index` of `level` from `seed`, validated and labelled.
pub fn generate_one(seed: u64, level: u32, index: usize) -> Result<Generated, GenerateError> {
    let knobs = Knobs::of(level).ok_or(GenerateError::UnknownLevel(level))?;
    let name = format!("L{level}-s{seed}-{index:03}");
    let file_name = format!("l{level}-s{seed}-{index:03}.toml");
    let how = format!(
        "`arbornav scenario generate --seed {seed} --level {level} --count {} --out DIR`",
        index + 1
    );
    generate_with(&knobs, name, file_name, how, (seed, level, index))
}

/// The scale scene of issue 11: a level-5 scene of exactly 30 × 30 m with 100 boxes (stair boxes, boxes in
/// gaps and the others together), named `F100-s{seed}`; what `cargo bench -p arbornav --bench field` times.
pub fn hundred_box_field(seed: u64) -> Result<Generated, GenerateError> {
    let mut knobs = Knobs::of(5).ok_or(GenerateError::UnknownLevel(5))?;
    knobs.width_m = (30.0, 30.0);
    knobs.depth_m = (30.0, 30.0);
    knobs.boxes = (100, 100);
    let name = format!("F100-s{seed}");
    let file_name = format!("f100-s{seed}.toml");
    let how = format!("`arbornav_sim::generate::hundred_box_field({seed})`");
    generate_with(&knobs, name, file_name, how, (seed, 5, 0))
}

/// One scene drawn with `knobs` from the stream of `(seed, level, index)`; `how` is the command that
/// regenerates it (written into the file's first comment).
fn generate_with(
    knobs: &Knobs,
    name: String,
    file_name: String,
    how: String,
    (seed, level, index): (u64, u32, usize),
) -> Result<Generated, GenerateError> {
    let mut rng = ChaCha8Rng::seed_from_u64(scene_seed(seed, level, index));
    let mut g = Gen { rng: &mut rng };
    // A draw whose random placements do not fit is drawn again from the same stream: still deterministic.
    let layout = (0..MAX_DRAWS)
        .find_map(|_| g.layout(knobs))
        .ok_or_else(|| GenerateError::Crowded { name: name.clone() })?;
    let unlabelled = layout.to_toml(&name, &how, level, None);
    let scenario = Scenario::from_toml_str(&unlabelled, &file_name).map_err(|source| {
        GenerateError::Invalid {
            name: name.clone(),
            source: Box::new(source),
        }
    })?;
    let budget = SearchBudget {
        max_evaluations: Some(LABEL_BUDGET_EVALUATIONS),
        time_limit: None,
    };
    let result = crate::reference::reference_plan_within(&scenario, &budget);
    let reference = Reference::of(&result);
    let text = layout.to_toml(
        &name,
        &how,
        level,
        Some(&label_sentence(&reference, &result)),
    );
    let scenario =
        Scenario::from_toml_str(&text, &file_name).map_err(|source| GenerateError::Invalid {
            name: name.clone(),
            source: Box::new(source),
        })?;
    Ok(Generated {
        file_name,
        text,
        scenario,
        level,
        seed,
        index,
        reference,
        meant_unsolvable: layout.meant_unsolvable,
    })
}

fn label_sentence(reference: &Reference, result: &arbornav_rules::SearchResult) -> String {
    match reference {
        Reference::Optimum { length } => {
            let plan = result
                .plans
                .first()
                .map(|p| {
                    p.primitives
                        .iter()
                        .map(|q| format!("`{q}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                })
                .unwrap_or_default();
            format!("Reference planner: proven optimum of {length} primitives: {plan}.")
        }
        Reference::Infeasible => {
            "Reference planner: proven infeasible (no plan of at most 10 primitives).".to_string()
        }
        Reference::Unproven {
            lower_bound, found, ..
        } => format!(
            "Reference planner: unproven within {LABEL_BUDGET_EVALUATIONS} evaluations: no plan is shorter \
             than {lower_bound} primitives{}.",
            found.map_or_else(String::new, |n| format!("; a plan of {n} was found"))
        ),
    }
}

/// The seed of one scene: SplitMix64's finaliser over (seed, level, index).
fn scene_seed(seed: u64, level: u32, index: usize) -> u64 {
    use arbornav_core::seed::{GOLDEN_GAMMA, mix64};
    mix64(
        seed ^ u64::from(level).wrapping_mul(GOLDEN_GAMMA)
            ^ (index as u64)
                .wrapping_mul(0xBF58_476D_1CE4_E5B9)
                .rotate_left(17),
    )
}

// ---- knobs ----------------------------------------------------------------------------------------------

/// The ranges one level draws from.
#[derive(Clone, Debug)]
struct Knobs {
    width_m: (f64, f64),
    depth_m: (f64, f64),
    /// Chance of an L- or U-shaped area instead of a rectangle.
    non_convex: f64,
    /// Barriers across the area (drawn uniformly from the range).
    barriers: (usize, usize),
    /// Chance that a barrier is thick (its gaps are corridors).
    thick: f64,
    /// Chance that a gap is closed by a box.
    blocked_gap: f64,
    /// Tall walls that hide what is behind them.
    occluders: (usize, usize),
    /// Boxes besides the stair, before the 100-box cap.
    boxes: (usize, usize),
    immovable: f64,
    too_tall: f64,
    /// Chance that a too-tall box looks lower from afar.
    biased: f64,
    /// Boxes the stair needs: drawn from this list.
    stairs: &'static [usize],
    unsolvable: f64,
    /// Chance that the start heading is drawn over the full circle rather than towards the goal.
    any_heading: f64,
    sensing_m: (f64, f64),
}

impl Knobs {
    fn of(level: u32) -> Option<Knobs> {
        Some(match level {
            1 => Knobs {
                width_m: (8.0, 10.0),
                depth_m: (5.0, 7.0),
                non_convex: 0.0,
                barriers: (0, 1),
                thick: 0.0,
                blocked_gap: 0.0,
                occluders: (0, 0),
                boxes: (1, 3),
                immovable: 0.1,
                too_tall: 0.2,
                biased: 0.0,
                stairs: &[0, 1, 1, 1],
                unsolvable: 0.0,
                any_heading: 0.2,
                sensing_m: (8.0, 10.0),
            },
            2 => Knobs {
                width_m: (9.0, 12.0),
                depth_m: (6.0, 9.0),
                non_convex: 0.3,
                barriers: (1, 1),
                thick: 0.0,
                blocked_gap: 0.4,
                occluders: (0, 1),
                boxes: (2, 6),
                immovable: 0.25,
                too_tall: 0.25,
                biased: 0.2,
                stairs: &[1, 1, 2],
                unsolvable: 0.05,
                any_heading: 0.5,
                sensing_m: (7.0, 10.0),
            },
            3 => Knobs {
                width_m: (12.0, 16.0),
                depth_m: (8.0, 12.0),
                non_convex: 0.5,
                barriers: (1, 2),
                thick: 0.3,
                blocked_gap: 0.6,
                occluders: (1, 2),
                boxes: (4, 12),
                immovable: 0.3,
                too_tall: 0.3,
                biased: 0.3,
                stairs: &[1, 2, 2],
                unsolvable: 0.1,
                any_heading: 0.8,
                sensing_m: (6.0, 9.0),
            },
            4 => Knobs {
                width_m: (16.0, 22.0),
                depth_m: (12.0, 18.0),
                non_convex: 0.5,
                barriers: (1, 2),
                thick: 0.3,
                blocked_gap: 0.6,
                occluders: (2, 4),
                boxes: (10, 30),
                immovable: 0.3,
                too_tall: 0.3,
                biased: 0.3,
                stairs: &[1, 2, 3],
                unsolvable: 0.1,
                any_heading: 1.0,
                sensing_m: (6.0, 8.0),
            },
            5 => Knobs {
                width_m: (22.0, 30.0),
                depth_m: (20.0, 30.0),
                non_convex: 0.5,
                barriers: (1, 2),
                thick: 0.3,
                blocked_gap: 0.7,
                occluders: (3, 6),
                boxes: (30, 100),
                immovable: 0.35,
                too_tall: 0.3,
                biased: 0.3,
                stairs: &[2, 3],
                unsolvable: 0.1,
                any_heading: 1.0,
                sensing_m: (6.0, 8.0),
            },
            _ => return None,
        })
    }
}

// ---- drawing ----------------------------------------------------------------------------------------------

struct Gen<'a> {
    rng: &'a mut ChaCha8Rng,
}

/// Snaps to a grid of `step` metres (and never writes -0).
fn snap(v: f64, step: f64) -> f64 {
    let s = (v / step).round() * step;
    let s = (s * 1e6).round() / 1e6;
    if s == 0.0 { 0.0 } else { s }
}

impl Gen<'_> {
    fn unit(&mut self) -> f64 {
        (self.rng.random::<u64>() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, (a, b): (f64, f64)) -> f64 {
        a + (b - a) * self.unit()
    }
    fn int(&mut self, (a, b): (usize, usize)) -> usize {
        a + ((self.unit() * (b - a + 1) as f64) as usize).min(b - a)
    }
    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    fn pick<T: Copy>(&mut self, items: &[T]) -> Option<T> {
        if items.is_empty() {
            return None;
        }
        items
            .get(((self.unit() * items.len() as f64) as usize).min(items.len() - 1))
            .copied()
    }

    fn colour(&mut self) -> String {
        self.pick(&BOX_COLOURS).unwrap_or("red").to_string()
    }

    /// One layout, or `None` when a placement that must succeed did not fit (the caller draws again).
    fn layout(&mut self, k: &Knobs) -> Option<Layout> {
        let w = snap(self.range(k.width_m), 0.5);
        let d = snap(self.range(k.depth_m), 0.5);
        let mut l = Layout::new(w, d);
        let n_barriers = self.int(k.barriers);
        // barrier lines split the floor west (start) to east (goal)
        // (centre x, thickness) of each barrier; one too close to the previous one is left out
        let mut bars: Vec<(f64, f64)> = Vec::new();
        for i in 0..n_barriers {
            let lo = w * (0.3 + 0.4 * i as f64 / n_barriers as f64);
            let hi = w * (0.3 + 0.4 * (i + 1) as f64 / n_barriers as f64) - 0.5;
            let x = snap(self.range((lo, hi.max(lo))), 0.1);
            let t = if self.chance(k.thick) {
                snap(self.range((1.0, 2.0)), 0.1)
            } else {
                snap(self.range((0.2, 0.4)), 0.1)
            };
            if bars
                .last()
                .is_none_or(|&(px, pt)| x - t / 2.0 >= px + pt / 2.0 + 1.5)
            {
                bars.push((x, t));
            }
        }
        let xs: Vec<f64> = bars.iter().map(|b| b.0).collect();
        let start_edge = xs.first().copied().unwrap_or(w * 0.45);
        let goal_edge = xs.last().copied().unwrap_or(w * 0.55);
        // non-convex area: a notch on the start side or the goal side that no barrier crosses
        if self.chance(k.non_convex) {
            let on_goal_side = self.chance(0.5);
            let (x0, x1) = if on_goal_side {
                let room = w - goal_edge - 1.5;
                let nw = snap(self.range((room * 0.3, room * 0.6)), 0.5);
                (w - nw, w)
            } else {
                let room = start_edge - 1.5;
                let nw = snap(self.range((room * 0.3, room * 0.6)), 0.5);
                (0.0, nw)
            };
            if x1 - x0 >= 1.0 {
                let nd = snap(self.range((d * 0.25, d * 0.45)), 0.5).max(1.0);
                let u_shape = self.chance(0.4);
                let (y0, y1) = if u_shape {
                    let y0 = snap(self.range((d * 0.3, d - nd - d * 0.3 + 1e-9)), 0.5);
                    (y0, y0 + nd)
                } else if self.chance(0.5) {
                    (0.0, nd)
                } else {
                    (d - nd, d)
                };
                l.cut_notch(Rect {
                    min: Vec2::new(x0, y0),
                    max: Vec2::new(x1, y1),
                });
            }
        }
        // barriers with gaps; a gap may be closed by a box
        let mut blockers = Vec::new();
        for (bi, &(x, t)) in bars.iter().enumerate() {
            let tall = self.chance(0.4);
            let h = if tall {
                1.0
            } else {
                snap(self.range((0.3, 0.5)), 0.01)
            };
            let n_gaps = self.int((1, 2));
            let mut gaps: Vec<(f64, f64)> = Vec::new();
            for _ in 0..n_gaps {
                let gw = snap(self.range((0.8, 1.2)), 0.1);
                let y = snap(self.range((0.8, d - 0.8 - gw)), 0.1);
                if gaps.iter().all(|&(a, b)| y + gw + 1.0 < a || y > b + 1.0) {
                    gaps.push((y, y + gw));
                }
            }
            gaps.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut y = 0.0;
            let mut part = 0;
            let letter = char::from(b'a' + (bi as u8 % 26));
            for &(a, b) in gaps.iter().chain(std::iter::once(&(d, d))) {
                if a - y >= 0.1 {
                    part += 1;
                    l.push_wall(
                        format!("barrier_{letter}{part}"),
                        Rect {
                            min: Vec2::new(x - t / 2.0, y),
                            max: Vec2::new(x + t / 2.0, a),
                        },
                        h,
                    );
                }
                if b < d {
                    l.reserve(Rect {
                        min: Vec2::new(x - t / 2.0 - 0.8, a),
                        max: Vec2::new(x + t / 2.0 + 0.8, b),
                    });
                    if self.chance(k.blocked_gap) {
                        blockers.push(Vec2::new(x, (a + b) / 2.0));
                    }
                }
                y = b;
            }
        }
        // the goal platform, east of the last barrier
        let stair = self.pick(k.stairs).unwrap_or(1);
        let unsolvable = stair > 0 && self.chance(k.unsolvable);
        let step_hi = CLIMB_M * (stair + 1) as f64;
        let step_lo = (CLIMB_M * stair as f64 + 0.03).max(if unsolvable { 0.40 } else { 0.15 });
        let goal_h = snap(self.range((step_lo, step_hi - 0.01)), 0.01);
        let ps = snap(self.range((1.5, 2.5)), 0.1);
        let psy = snap(ps * self.range((0.8, 1.2)), 0.1);
        let region_goal = Rect {
            min: Vec2::new(goal_edge + 0.6, 0.6),
            max: Vec2::new(w - 0.6, d - 0.6),
        };
        let platform = self.place(&l, region_goal, ps, psy, 0.6, 200)?;
        l.push_object(ObjectDraft {
            id: "platform".to_string(),
            kind: "platform",
            colour: "white".to_string(),
            size: [ps, psy, goal_h],
            pos: platform,
            mass: Some(200.0),
            movable: None,
            bias: None,
        });
        // the start, west of the first barrier, and its clearance
        let region_start = Rect {
            min: Vec2::new(0.6, 0.6),
            max: Vec2::new(start_edge - 0.6, d - 0.6),
        };
        let start = self.place(&l, region_start, 0.8, 0.8, 0.3, 200)?;
        let start = Vec2::new(start.x, start.y);
        l.reserve(Rect::from_center(start, 1.2, 1.2));
        let towards_goal = (platform.y - start.y)
            .atan2(platform.x - start.x)
            .to_degrees();
        let yaw = if self.chance(k.any_heading) {
            self.range((-180.0, 180.0))
        } else {
            towards_goal + self.range((-50.0, 50.0))
        };
        l.start = start;
        l.yaw_deg = snap(yaw, 1.0);
        l.sensing_m = snap(self.range(k.sensing_m), 0.5);
        // the stair: heights in even steps below the goal; the top step is left out of an unsolvable scene
        let steps: Vec<f64> = (1..=stair)
            .map(|i| goal_h * i as f64 / (stair + 1) as f64)
            .map(|h| snap(h, 0.01))
            .collect();
        let kept = if unsolvable { stair - 1 } else { stair };
        let whole = Rect {
            min: Vec2::new(0.6, 0.6),
            max: Vec2::new(w - 0.6, d - 0.6),
        };
        // the box beside the platform is sometimes already in place
        for (i, &h) in steps.iter().take(kept).enumerate() {
            let s = snap(self.range((0.55, 0.8)), 0.05);
            let pos = if i + 1 == kept && self.chance(0.2) {
                let side = self.int((0, 3));
                let off = match side {
                    0 => Vec2::new(-(ps + s) / 2.0 - 0.05, 0.0),
                    1 => Vec2::new((ps + s) / 2.0 + 0.05, 0.0),
                    2 => Vec2::new(0.0, -(psy + s) / 2.0 - 0.05),
                    _ => Vec2::new(0.0, (psy + s) / 2.0 + 0.05),
                };
                let p = Vec2::new(
                    snap(platform.x + off.x, 0.05),
                    snap(platform.y + off.y, 0.05),
                );
                if l.fits(Rect::from_center(p, s, s), 0.0) {
                    p
                } else {
                    self.place(&l, whole, s, s, 0.3, 200)?
                }
            } else if self.chance(0.5) {
                // on the goal's side of every barrier: no corridor to push it through
                match self.place(&l, region_goal, s, s, 0.3, 200) {
                    Some(p) => p,
                    None => self.place(&l, whole, s, s, 0.3, 200)?,
                }
            } else {
                self.place(&l, whole, s, s, 0.3, 200)?
            };
            let colour = self.colour();
            let id = l.box_id(&colour);
            l.push_object(ObjectDraft {
                id,
                kind: "box",
                colour,
                size: [s, s, h],
                pos,
                mass: Some(snap(self.range((6.0, 14.0)), 0.5)),
                movable: None,
                bias: None,
            });
        }
        // In an unsolvable scene no other box has a height that would close the gap in the stair: every
        // top is at most the highest kept step (or 0.12 m) or above the goal.
        let top_kept = if kept == 0 { 0.0 } else { steps[kept - 1] };
        let low_max = top_kept.max(0.12);
        let fix = |g: &mut Gen<'_>, h: f64, tall: bool| {
            if unsolvable && h > low_max && h <= goal_h {
                if tall {
                    snap(goal_h + g.range((0.02, 0.3)), 0.01)
                } else {
                    snap(g.range((0.05, low_max)), 0.01)
                }
            } else {
                h
            }
        };
        // boxes in the gaps
        for b in blockers {
            let s = 0.6;
            let tall = self.chance(0.5);
            let h = if tall {
                snap(self.range((0.27, 0.5)), 0.01)
            } else {
                snap(self.range((0.1, 0.24)), 0.01)
            };
            let h = fix(self, h, tall);
            let movable = !self.chance(k.immovable);
            let r = Rect::from_center(b, s, s);
            if l.fits_ignoring_reserved(r) {
                let colour = self.colour();
                let id = l.box_id(&colour);
                l.push_object(ObjectDraft {
                    id,
                    kind: "box",
                    colour,
                    size: [s, s, h],
                    pos: b,
                    mass: Some(if movable {
                        snap(self.range((6.0, 14.0)), 0.5)
                    } else {
                        snap(self.range((40.0, 80.0)), 1.0)
                    }),
                    movable: (!movable).then_some(false),
                    bias: None,
                });
            }
        }
        // occluding walls
        for i in 0..self.int(k.occluders) {
            let len = snap(self.range((1.0, 3.0)), 0.1);
            let (sx, sy) = if self.chance(0.5) {
                (0.2, len)
            } else {
                (len, 0.2)
            };
            if let Some(p) = self.place(&l, whole, sx, sy, 0.5, 50) {
                l.push_wall(
                    format!("screen_{}", i + 1),
                    Rect::from_center(p, sx, sy),
                    1.0,
                );
            }
        }
        // the other boxes
        let total = self.int(k.boxes).min(100usize.saturating_sub(l.boxes));
        for _ in 0..total {
            let sx = snap(self.range((0.4, 0.9)), 0.05);
            let sy = snap(sx * self.range((0.8, 1.25)), 0.05);
            let tall = self.chance(k.too_tall);
            let h = if tall {
                snap(self.range((0.27, 0.6)), 0.01)
            } else {
                snap(self.range((0.08, 0.25)), 0.01)
            };
            let h = fix(self, h, tall);
            let Some(pos) = self.place(&l, whole, sx, sy, 0.15, 30) else {
                continue;
            };
            let movable = !self.chance(k.immovable);
            let bias = (h > CLIMB_M && self.chance(k.biased))
                .then(|| snap(-self.range((0.01, 0.03)), 0.005));
            let colour = self.colour();
            let id = l.box_id(&colour);
            l.push_object(ObjectDraft {
                id,
                kind: "box",
                colour,
                size: [sx, sy, h],
                pos,
                mass: Some(if movable {
                    snap(self.range((6.0, 14.0)), 0.5)
                } else {
                    snap(self.range((40.0, 80.0)), 1.0)
                }),
                movable: (!movable).then_some(false),
                bias,
            });
        }
        l.goal_h = goal_h;
        l.stair = stair;
        l.meant_unsolvable = unsolvable;
        l.transform = self.int((0, 7)) as u8;
        Some(l)
    }

    /// A free spot for an `sx` × `sy` footprint inside `region`, `margin` from everything placed; `None`
    /// after `tries` misses.
    fn place(
        &mut self,
        l: &Layout,
        region: Rect,
        sx: f64,
        sy: f64,
        margin: f64,
        tries: usize,
    ) -> Option<Vec2> {
        if region.max.x - region.min.x < sx || region.max.y - region.min.y < sy {
            return None;
        }
        for _ in 0..tries {
            let x = snap(
                self.range((region.min.x + sx / 2.0, region.max.x - sx / 2.0)),
                0.05,
            );
            let y = snap(
                self.range((region.min.y + sy / 2.0, region.max.y - sy / 2.0)),
                0.05,
            );
            let p = Vec2::new(x, y);
            if l.fits(Rect::from_center(p, sx, sy), margin) {
                return Some(p);
            }
        }
        None
    }
}

// ---- the layout and its file ------------------------------------------------------------------------------

#[derive(Clone, Debug)]
struct ObjectDraft {
    id: String,
    kind: &'static str,
    colour: String,
    size: [f64; 3],
    pos: Vec2,
    mass: Option<f64>,
    movable: Option<bool>,
    bias: Option<f64>,
}

/// A scene in the canonical frame (start west, goal east), before its rotation or mirror.
#[derive(Clone, Debug)]
struct Layout {
    width: f64,
    depth: f64,
    area: Vec<Vec2>,
    notch: Option<Rect>,
    objects: Vec<ObjectDraft>,
    /// Footprints nothing else may overlap (gaps and their approaches, the start).
    reserved: Vec<Rect>,
    start: Vec2,
    yaw_deg: f64,
    sensing_m: f64,
    goal_h: f64,
    stair: usize,
    boxes: usize,
    colours_used: Vec<(String, usize)>,
    meant_unsolvable: bool,
    /// 0..8: bit 0 mirrors x, bit 1 mirrors y, bit 2 swaps the axes.
    transform: u8,
}

impl Layout {
    fn new(width: f64, depth: f64) -> Layout {
        Layout {
            width,
            depth,
            area: vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(width, 0.0),
                Vec2::new(width, depth),
                Vec2::new(0.0, depth),
            ],
            notch: None,
            objects: Vec::new(),
            reserved: Vec::new(),
            start: Vec2::new(0.0, 0.0),
            yaw_deg: 0.0,
            sensing_m: 8.0,
            goal_h: 0.4,
            stair: 1,
            boxes: 0,
            colours_used: Vec::new(),
            meant_unsolvable: false,
            transform: 0,
        }
    }

    /// Cuts an axis-aligned notch out of the rectangle: at a corner (an L) or in the middle of the west or
    /// east side (a U). The polygon runs counter-clockwise.
    fn cut_notch(&mut self, n: Rect) {
        let (w, d) = (self.width, self.depth);
        let p = |x: f64, y: f64| Vec2::new(x, y);
        let west = n.min.x <= 0.0;
        let south = n.min.y <= 0.0;
        let north = n.max.y >= d;
        self.area = match (west, south, north) {
            (true, true, _) => vec![
                p(n.max.x, 0.0),
                p(w, 0.0),
                p(w, d),
                p(0.0, d),
                p(0.0, n.max.y),
                p(n.max.x, n.max.y),
            ],
            (true, false, true) => vec![
                p(0.0, 0.0),
                p(w, 0.0),
                p(w, d),
                p(n.max.x, d),
                p(n.max.x, n.min.y),
                p(0.0, n.min.y),
            ],
            (true, false, false) => vec![
                p(0.0, 0.0),
                p(w, 0.0),
                p(w, d),
                p(0.0, d),
                p(0.0, n.max.y),
                p(n.max.x, n.max.y),
                p(n.max.x, n.min.y),
                p(0.0, n.min.y),
            ],
            (false, true, _) => vec![
                p(0.0, 0.0),
                p(n.min.x, 0.0),
                p(n.min.x, n.max.y),
                p(w, n.max.y),
                p(w, d),
                p(0.0, d),
            ],
            (false, false, true) => vec![
                p(0.0, 0.0),
                p(w, 0.0),
                p(w, n.min.y),
                p(n.min.x, n.min.y),
                p(n.min.x, d),
                p(0.0, d),
            ],
            (false, false, false) => vec![
                p(0.0, 0.0),
                p(w, 0.0),
                p(w, n.min.y),
                p(n.min.x, n.min.y),
                p(n.min.x, n.max.y),
                p(w, n.max.y),
                p(w, d),
                p(0.0, d),
            ],
        };
        self.notch = Some(n);
    }

    fn reserve(&mut self, r: Rect) {
        self.reserved.push(r);
    }

    fn footprints(&self) -> impl Iterator<Item = Rect> + '_ {
        self.objects
            .iter()
            .map(|o| Rect::from_center(o.pos, o.size[0], o.size[1]))
    }

    fn inside_area(&self, r: Rect) -> bool {
        let inside_bounds =
            r.min.x >= 0.0 && r.min.y >= 0.0 && r.max.x <= self.width && r.max.y <= self.depth;
        inside_bounds && self.notch.is_none_or(|n| !n.overlaps(&r, 1e-9))
    }

    /// Whether a footprint lies inside the area, `margin` clear of every object and clear of every
    /// reserved rectangle.
    fn fits(&self, r: Rect, margin: f64) -> bool {
        self.inside_area(r)
            && self.reserved.iter().all(|q| !q.overlaps(&r, 1e-9))
            && self
                .footprints()
                .all(|f| !f.inflate(margin).overlaps(&r, 1e-9))
    }

    /// Like [`Layout::fits`] without the reserved rectangles or a margin (a box placed in a gap).
    fn fits_ignoring_reserved(&self, r: Rect) -> bool {
        self.inside_area(r) && self.footprints().all(|f| !f.overlaps(&r, 1e-9))
    }

    fn push_wall(&mut self, id: String, r: Rect, h: f64) {
        self.objects.push(ObjectDraft {
            id,
            kind: "wall",
            colour: "grey".to_string(),
            size: [r.size().x, r.size().y, h],
            pos: r.center(),
            mass: None,
            movable: None,
            bias: None,
        });
    }

    fn push_object(&mut self, o: ObjectDraft) {
        if o.kind == "box" {
            self.boxes += 1;
        }
        self.objects.push(o);
    }

    /// `red_box`, then `red_box_2`, ...
    fn box_id(&mut self, colour: &str) -> String {
        let n = match self.colours_used.iter_mut().find(|(c, _)| c == colour) {
            Some((_, n)) => {
                *n += 1;
                *n
            }
            None => {
                self.colours_used.push((colour.to_string(), 1));
                1
            }
        };
        if n == 1 {
            format!("{colour}_box")
        } else {
            format!("{colour}_box_{n}")
        }
    }

    /// The canonical point in the transformed frame.
    fn tp(&self, p: Vec2) -> Vec2 {
        let mut q = p;
        if self.transform & 1 != 0 {
            q.x = self.width - q.x;
        }
        if self.transform & 2 != 0 {
            q.y = self.depth - q.y;
        }
        if self.transform & 4 != 0 {
            q = Vec2::new(q.y, q.x);
        }
        Vec2::new(snap(q.x, 0.01), snap(q.y, 0.01))
    }

    fn tsize(&self, s: [f64; 3]) -> [f64; 3] {
        if self.transform & 4 != 0 {
            [s[1], s[0], s[2]]
        } else {
            s
        }
    }

    fn tyaw(&self, yaw: f64) -> f64 {
        let mut a = yaw;
        if self.transform & 1 != 0 {
            a = 180.0 - a;
        }
        if self.transform & 2 != 0 {
            a = -a;
        }
        if self.transform & 4 != 0 {
            a = 90.0 - a;
        }
        let a = (a + 180.0).rem_euclid(360.0) - 180.0;
        snap(a, 1.0)
    }

    fn shape_words(&self) -> &'static str {
        match (self.notch, self.area.len()) {
            (None, _) => "rectangular",
            (Some(_), 6) => "L-shaped",
            _ => "U-shaped",
        }
    }

    fn to_toml(&self, name: &str, how: &str, level: u32, label: Option<&str>) -> String {
        let (bw, bd) = if self.transform & 4 != 0 {
            (self.depth, self.width)
        } else {
            (self.width, self.depth)
        };
        let walls = self.objects.iter().filter(|o| o.kind == "wall").count();
        let barriers = self
            .objects
            .iter()
            .filter(|o| o.id.starts_with("barrier_"))
            .count();
        let boxes: Vec<&ObjectDraft> = self.objects.iter().filter(|o| o.kind == "box").collect();
        let immovable = boxes.iter().filter(|o| o.movable == Some(false)).count();
        let tall = boxes.iter().filter(|o| o.size[2] > CLIMB_M).count();
        let biased = boxes.iter().filter(|o| o.bias.is_some()).count();
        let stair = match self.stair {
            0 => "the platform can be climbed directly".to_string(),
            1 => "a stair needs one box".to_string(),
            n => format!("a stair needs {n} boxes of rising heights"),
        };
        let mut t = String::new();
        let _ = writeln!(
            t,
            "# Generated (level {level}; docs/scenarios.md, \"Generating scenes\"). Regenerate it with\n# {how}."
        );
        let _ = writeln!(t, "name = \"{name}\"");
        let _ = writeln!(
            t,
            "instruction = \"Climb onto the top of the platform. The platform is {:.2} m high; you can climb at most {CLIMB_M:.2} m.\"",
            self.goal_h
        );
        let mut desc = format!(
            "Generated scene (level {level}): a {bw:.1} x {bd:.1} m {} floor, {} wall pieces ({} of them \
             barrier segments around gaps), {} boxes ({immovable} immovable, {tall} above the climb limit, \
             {biased} that look lower from afar); {stair}.",
            self.shape_words(),
            walls,
            barriers,
            boxes.len()
        );
        if let Some(label) = label {
            desc.push(' ');
            desc.push_str(label);
        }
        let _ = writeln!(t, "description = \"\"\"\n{}\n\"\"\"", wrap(&desc, 110));
        let _ = writeln!(t, "max_primitives = 10");
        let pts: Vec<String> = self
            .area
            .iter()
            .map(|p| {
                let q = self.tp(*p);
                format!("[{:.2}, {:.2}]", q.x, q.y)
            })
            .collect();
        let _ = writeln!(t, "area = [{}]", pts.join(", "));
        let _ = writeln!(t, "\n[bounds]\nmin = [0.0, 0.0]\nmax = [{bw:.2}, {bd:.2}]");
        let _ = writeln!(t, "\n[goal]\nobject = \"platform\"");
        let s = self.tp(self.start);
        let _ = writeln!(
            t,
            "\n[robot]\nstart = {{ x = {:.2}, y = {:.2}, yaw_deg = {:.1} }}\nsensing_range_m = {:.1}\nfov_deg = 120.0",
            s.x,
            s.y,
            self.tyaw(self.yaw_deg),
            self.sensing_m
        );
        for o in &self.objects {
            let p = self.tp(o.pos);
            let sz = self.tsize(o.size);
            let _ = writeln!(t, "\n[[objects]]");
            let _ = writeln!(t, "id = \"{}\"", o.id);
            let _ = writeln!(t, "kind = \"{}\"", o.kind);
            let _ = writeln!(t, "colour = \"{}\"", o.colour);
            let _ = writeln!(t, "size_m = [{:.2}, {:.2}, {:.2}]", sz[0], sz[1], sz[2]);
            let _ = writeln!(t, "position_m = [{:.2}, {:.2}]", p.x, p.y);
            if let Some(m) = o.mass {
                let _ = writeln!(t, "mass_kg = {m:.1}");
            }
            if let Some(m) = o.movable {
                let _ = writeln!(t, "movable = {m}");
            }
            if let Some(b) = o.bias {
                let _ = writeln!(t, "height_bias_per_m = {b:.3}");
            }
        }
        t
    }
}

/// Greedy word wrap at `width` characters.
fn wrap(text: &str, width: usize) -> String {
    let mut out = String::new();
    let mut line = 0usize;
    for word in text.split_whitespace() {
        if line > 0 && line + 1 + word.chars().count() > width {
            out.push('\n');
            line = 0;
        } else if line > 0 {
            out.push(' ');
            line += 1;
        }
        out.push_str(word);
        line += word.chars().count();
    }
    out
}

// ---- suites -----------------------------------------------------------------------------------------------

/// A named suite: which scenes it holds.
#[derive(Clone, Debug, PartialEq)]
pub struct SuiteSpec {
    pub name: &'static str,
    pub seed: u64,
    pub levels: std::ops::RangeInclusive<u32>,
    pub per_level: usize,
}

/// The suites `scenario generate --suite NAME` knows.
pub const SUITES: [SuiteSpec; 2] = [
    SuiteSpec {
        name: "standard",
        seed: 2026,
        levels: 1..=5,
        per_level: 40,
    },
    SuiteSpec {
        name: "smoke",
        seed: 1,
        levels: 1..=5,
        per_level: 2,
    },
];

impl SuiteSpec {
    /// The suite called `name`.
    pub fn named(name: &str) -> Result<SuiteSpec, GenerateError> {
        SUITES
            .iter()
            .find(|s| s.name == name)
            .cloned()
            .ok_or_else(|| GenerateError::UnknownSuite {
                name: name.to_string(),
                known: SUITES.iter().map(|s| s.name).collect::<Vec<_>>().join(", "),
            })
    }

    /// Every scene of the suite, level by level, and the text of its index (`suite.toml`).
    pub fn generate(&self) -> Result<(Vec<Generated>, String), GenerateError> {
        let mut scenes = Vec::new();
        for level in self.levels.clone() {
            scenes.extend(generate(self.seed, level, self.per_level)?);
        }
        let index = SuiteIndex {
            name: self.name.to_string(),
            seed: self.seed,
            scenes: scenes.iter().map(SuiteEntry::of).collect(),
        };
        Ok((scenes, index.to_toml()))
    }
}

/// One scene of a suite's index.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteEntry {
    pub file: String,
    pub level: u32,
    /// `optimum`, `infeasible` or `unproven`.
    pub reference: String,
    /// The proven optimal length (`optimum` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub optimum: Option<usize>,
    /// No plan is shorter (`unproven` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lower_bound: Option<usize>,
    /// Length of a plan found within the budget (`unproven` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub found: Option<usize>,
    /// The budget that stopped the search (`unproven` only): `evaluations` or `expansions`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stopped: Option<arbornav_rules::SearchStop>,
}

impl SuiteEntry {
    /// The index entry of a generated scene.
    pub fn of(g: &Generated) -> SuiteEntry {
        let (reference, optimum, lower_bound, found, stopped) = match g.reference {
            Reference::Optimum { length } => ("optimum", Some(length), None, None, None),
            Reference::Infeasible => ("infeasible", None, None, None, None),
            Reference::Unproven {
                lower_bound,
                found,
                stopped,
            } => ("unproven", None, Some(lower_bound), found, Some(stopped)),
        };
        SuiteEntry {
            file: g.file_name.clone(),
            level: g.level,
            reference: reference.to_string(),
            optimum,
            lower_bound,
            found,
            stopped,
        }
    }

    /// The label as the tables show it (an unproven label stopped by evaluations: the generator's budget).
    pub fn label(&self) -> Reference {
        match (self.reference.as_str(), self.optimum) {
            ("optimum", Some(length)) => Reference::Optimum { length },
            ("infeasible", _) => Reference::Infeasible,
            _ => Reference::Unproven {
                lower_bound: self.lower_bound.unwrap_or(0),
                found: self.found,
                stopped: self
                    .stopped
                    .unwrap_or(arbornav_rules::SearchStop::Evaluations),
            },
        }
    }
}

/// A suite's `suite.toml`: its name, seed and scenes with their levels and labels.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteIndex {
    pub name: String,
    pub seed: u64,
    pub scenes: Vec<SuiteEntry>,
}

impl SuiteIndex {
    /// Reads `DIR/suite.toml`.
    pub fn load(dir: &Path) -> Result<SuiteIndex, GenerateError> {
        let path = dir.join("suite.toml");
        let err = |reason: String| GenerateError::Index {
            path: path.display().to_string(),
            reason,
        };
        let text = std::fs::read_to_string(&path).map_err(|e| err(e.to_string()))?;
        let index: SuiteIndex = toml::from_str(&text).map_err(|e| err(e.to_string()))?;
        for s in &index.scenes {
            let plain = !s.file.is_empty()
                && s.file.ends_with(".toml")
                && s.file
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.');
            if !plain || s.file.contains("..") {
                return Err(err(format!(
                    "scene file `{}` is not a plain file name in the suite's folder",
                    s.file
                )));
            }
            if !["optimum", "infeasible", "unproven"].contains(&s.reference.as_str()) {
                return Err(err(format!(
                    "scene `{}`: reference `{}` is not optimum, infeasible or unproven",
                    s.file, s.reference
                )));
            }
        }
        Ok(index)
    }

    fn to_toml(&self) -> String {
        let mut t = format!(
            "# The index of suite `{}`: generated with `arbornav scenario generate --suite {} --out DIR`\n\
             # (docs/scenarios.md, \"Generating scenes\"); do not edit, regenerate.\n",
            self.name, self.name
        );
        let _ = writeln!(t, "name = \"{}\"\nseed = {}", self.name, self.seed);
        for s in &self.scenes {
            let _ = write!(
                t,
                "\n[[scenes]]\nfile = \"{}\"\nlevel = {}\nreference = \"{}\"\n",
                s.file, s.level, s.reference
            );
            for (k, v) in [
                ("optimum", s.optimum),
                ("lower_bound", s.lower_bound),
                ("found", s.found),
            ] {
                if let Some(v) = v {
                    let _ = writeln!(t, "{k} = {v}");
                }
            }
            if let Some(st) = s.stopped {
                let word = match st {
                    arbornav_rules::SearchStop::Expansions => "expansions",
                    arbornav_rules::SearchStop::Evaluations => "evaluations",
                    arbornav_rules::SearchStop::Time => "time",
                };
                let _ = writeln!(t, "stopped = \"{word}\"");
            }
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scene_seeds_differ_by_level_and_index() {
        assert_ne!(scene_seed(1, 1, 0), scene_seed(1, 2, 0));
        assert_ne!(scene_seed(1, 1, 0), scene_seed(1, 1, 1));
        assert_ne!(scene_seed(1, 1, 0), scene_seed(2, 1, 0));
    }

    #[test]
    fn bad_requests_are_errors() {
        assert!(matches!(
            generate(0, 0, 1),
            Err(GenerateError::UnknownLevel(0))
        ));
        assert!(matches!(
            generate(0, 6, 1),
            Err(GenerateError::UnknownLevel(6))
        ));
        assert!(matches!(generate(0, 1, 0), Err(GenerateError::Count(0))));
        assert!(SuiteSpec::named("nope").is_err());
    }

    #[test]
    fn transforms_keep_the_yaw_pointing_at_the_same_thing() {
        let mut l = Layout::new(10.0, 6.0);
        for t in 0..8u8 {
            l.transform = t;
            // a robot at (1, 1) facing (2, 2): 45 degrees
            let a = l.tp(Vec2::new(1.0, 1.0));
            let b = l.tp(Vec2::new(2.0, 2.0));
            let want = (b.y - a.y).atan2(b.x - a.x).to_degrees();
            let got = l.tyaw(45.0);
            let diff = (want - got + 540.0).rem_euclid(360.0) - 180.0;
            assert!(diff.abs() < 1e-6, "transform {t}: want {want}, got {got}");
        }
    }
}
