//! Top-down maps as SVG: a scenario as written (`scenario show --svg`) and an episode as it went (the
//! report): feasible area, walls, platform, boxes where they started and ended, the robot's path, each pushed
//! box's path, the robot's beliefs beside the truth, and the field of view at each primitive.

use super::svg::{colour_hex, esc, num, points};
use arbornav_core::{ObjectKind, PerceivedObject, Rect, TaskSpec, Vec2};
use arbornav_planner::EpisodeEvent;
use arbornav_record::RecordedEpisode;
use arbornav_sim::Scenario;
use arbornav_trace::{BodySnapshot, WorldSnapshot};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// One object on the map.
#[derive(Clone, Debug, PartialEq)]
pub struct MapBody {
    pub id: String,
    pub kind: ObjectKind,
    pub colour: String,
    pub center: Vec2,
    pub size_x_m: f64,
    pub size_y_m: f64,
    pub height_m: f64,
    pub yaw_rad: f64,
}

impl MapBody {
    fn from_snapshot(b: &BodySnapshot) -> Self {
        Self {
            id: b.id.to_string(),
            kind: b.kind,
            colour: b.colour.clone(),
            center: b.center_m.xy(),
            size_x_m: b.size_m.x,
            size_y_m: b.size_m.y,
            height_m: b.size_m.z,
            yaw_rad: b.yaw_rad,
        }
    }

    fn from_belief(o: &PerceivedObject) -> Self {
        Self {
            id: o.id.to_string(),
            kind: o.kind,
            colour: o.colour.clone(),
            center: o.center_xy(),
            size_x_m: o.size_m.x,
            size_y_m: o.size_m.y,
            height_m: o.top_m(),
            yaw_rad: 0.0,
        }
    }
}

/// Where the robot looked from before a primitive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    pub step: u32,
    pub position: Vec2,
    pub yaw_rad: f64,
}

/// Everything a map shows. Build it with [`MapScene::from_scenario`] or [`MapScene::from_episode`].
#[derive(Clone, Debug, PartialEq)]
pub struct MapScene {
    pub bounds: Rect,
    pub area: Vec<Vec2>,
    pub goal: String,
    pub robot_length_m: f64,
    pub robot_width_m: f64,
    pub fov_deg: f64,
    pub sensing_range_m: f64,
    /// Bodies where they started.
    pub start: Vec<MapBody>,
    /// Bodies where they ended (absent for a scenario file).
    pub end: Option<Vec<MapBody>>,
    /// The robot's pose at the start and at the end.
    pub robot_start: Option<(Vec2, f64)>,
    pub robot_end: Option<(Vec2, f64)>,
    pub robot_path: Vec<Vec2>,
    /// Boxes that moved, with their colour and path.
    pub box_paths: Vec<(String, Vec<Vec2>)>,
    /// The robot's last beliefs.
    pub beliefs: Vec<MapBody>,
    pub views: Vec<View>,
}

impl MapScene {
    fn empty(task: &TaskSpec) -> Self {
        Self {
            bounds: task.bounds,
            area: task.area.clone(),
            goal: task.goal_object.to_string(),
            robot_length_m: task.robot.length_m,
            robot_width_m: task.robot.width_m,
            fov_deg: task.robot.fov_deg,
            sensing_range_m: task.robot.sensing_range_m,
            start: Vec::new(),
            end: None,
            robot_start: None,
            robot_end: None,
            robot_path: Vec::new(),
            box_paths: Vec::new(),
            beliefs: Vec::new(),
            views: Vec::new(),
        }
    }

    /// The scenario as written: objects, the start pose and the field of view there.
    pub fn from_scenario(s: &Scenario) -> Self {
        let mut scene = Self::empty(&s.task());
        scene.start = s
            .objects
            .iter()
            .map(|o| MapBody {
                id: o.id.to_string(),
                kind: o.kind,
                colour: o.colour.clone(),
                center: o.position_m,
                size_x_m: o.size_m.x,
                size_y_m: o.size_m.y,
                height_m: o.size_m.z,
                yaw_rad: 0.0,
            })
            .collect();
        scene.robot_start = Some((s.start.position_m, s.start.yaw_rad));
        scene.views.push(View {
            step: 0,
            position: s.start.position_m,
            yaw_rad: s.start.yaw_rad,
        });
        scene
    }

    /// An episode from its recording; `scenario` (from the recording's attachment) fills in the objects
    /// when the recording has no ground-truth snapshots. `None` without a task (the `started` event).
    pub fn from_episode(ep: &RecordedEpisode, scenario: Option<&Scenario>) -> Option<Self> {
        let task = ep.task()?;
        let mut scene = Self::empty(task);
        let mut worlds: Vec<&WorldSnapshot> = Vec::new();
        let mut last_beliefs: Option<&[PerceivedObject]> = None;
        for e in &ep.events {
            match &e.event {
                EpisodeEvent::Observed { observation, world } => {
                    if let Some(w) = world {
                        worlds.push(w);
                    }
                    // One view per primitive: the observation a step's decision was made on.
                    if scene
                        .views
                        .last()
                        .is_none_or(|v| v.step != observation.step)
                    {
                        scene.views.push(View {
                            step: observation.step,
                            position: observation.robot.position_m.xy(),
                            yaw_rad: observation.robot.yaw_rad,
                        });
                    }
                    if scene.robot_path.is_empty() && world.is_none() {
                        scene.robot_path.push(observation.robot.position_m.xy());
                    }
                    last_beliefs = Some(&observation.objects);
                }
                EpisodeEvent::Motion { frames, .. } => worlds.extend(frames.iter()),
                EpisodeEvent::Executed { world: Some(w), .. } => worlds.push(w),
                _ => {}
            }
        }
        if let (Some(first), Some(last)) = (worlds.first(), worlds.last()) {
            scene.start = first.bodies.iter().map(MapBody::from_snapshot).collect();
            scene.end = Some(last.bodies.iter().map(MapBody::from_snapshot).collect());
            scene.robot_start = Some((first.robot_center_m.xy(), first.robot_yaw_rad));
            scene.robot_end = Some((last.robot_center_m.xy(), last.robot_yaw_rad));
            scene.robot_path = dedup(worlds.iter().map(|w| w.robot_center_m.xy()));
            let mut paths: BTreeMap<String, (String, Vec<Vec2>)> = BTreeMap::new();
            for w in &worlds {
                for b in w.bodies.iter().filter(|b| b.kind == ObjectKind::Box) {
                    paths
                        .entry(b.id.to_string())
                        .or_insert_with(|| (b.colour.clone(), Vec::new()))
                        .1
                        .push(b.center_m.xy());
                }
            }
            scene.box_paths = paths
                .into_values()
                .map(|(c, p)| (c, dedup(p.into_iter())))
                .filter(|(_, p)| p.len() > 1)
                .collect();
        } else if let Some(s) = scenario {
            let from = Self::from_scenario(s);
            scene.start = from.start;
            scene.robot_start = from.robot_start;
        }
        if let Some(b) = last_beliefs {
            scene.beliefs = b.iter().map(MapBody::from_belief).collect();
        }
        Some(scene)
    }
}

/// Points with consecutive near-duplicates (under 1 cm apart) removed.
fn dedup(pts: impl Iterator<Item = Vec2>) -> Vec<Vec2> {
    let mut out: Vec<Vec2> = Vec::new();
    for p in pts.filter(|p| p.is_finite()) {
        if out.last().is_none_or(|q| q.distance(p) >= 0.01) {
            out.push(p);
        }
    }
    out
}

/// Pixels per metre and margin of a map.
const MARGIN_PX: f64 = 14.0;

struct Frame {
    scale: f64,
    min: Vec2,
    max: Vec2,
}

impl Frame {
    fn x(&self, x: f64) -> f64 {
        MARGIN_PX + (x - self.min.x) * self.scale
    }
    fn y(&self, y: f64) -> f64 {
        MARGIN_PX + (self.max.y - y) * self.scale
    }
    fn p(&self, v: Vec2) -> (f64, f64) {
        (self.x(v.x), self.y(v.y))
    }
}

/// The corners of a (possibly rotated) footprint, world frame.
fn corners(b: &MapBody) -> Vec<Vec2> {
    let (c, s) = (b.yaw_rad.cos(), b.yaw_rad.sin());
    let (hx, hy) = (b.size_x_m / 2.0, b.size_y_m / 2.0);
    [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
        .iter()
        .map(|(x, y)| Vec2 {
            x: b.center.x + x * c - y * s,
            y: b.center.y + x * s + y * c,
        })
        .collect()
}

fn robot_shape(f: &Frame, out: &mut String, pos: Vec2, yaw: f64, l: f64, w: f64, class: &str) {
    let body = MapBody {
        id: String::new(),
        kind: ObjectKind::Box,
        colour: String::new(),
        center: pos,
        size_x_m: l,
        size_y_m: w,
        height_m: 0.0,
        yaw_rad: yaw,
    };
    let pts: Vec<(f64, f64)> = corners(&body).into_iter().map(|p| f.p(p)).collect();
    let nose = Vec2 {
        x: pos.x + yaw.cos() * l * 0.8,
        y: pos.y + yaw.sin() * l * 0.8,
    };
    let (x0, y0) = f.p(pos);
    let (x1, y1) = f.p(nose);
    let _ = write!(
        out,
        "<g class=\"{class}\"><polygon points=\"{}\"/><line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\"/></g>",
        points(&pts),
        num(x0),
        num(y0),
        num(x1),
        num(y1)
    );
}

/// Renders the map. `id` becomes the root element's id (and prefixes nothing else, so several maps can share a
/// page); `scale_px_per_m` sets the size.
pub fn render_map(scene: &MapScene, id: &str, title: &str, scale_px_per_m: f64) -> String {
    let scale = if scale_px_per_m.is_finite() && scale_px_per_m > 1.0 {
        scale_px_per_m
    } else {
        50.0
    };
    let b = scene.bounds;
    let (w_m, h_m) = (
        (b.max.x - b.min.x).abs().max(0.5),
        (b.max.y - b.min.y).abs().max(0.5),
    );
    let f = Frame {
        scale,
        min: b.min,
        max: b.max,
    };
    let (w, h) = (w_m * scale + 2.0 * MARGIN_PX, h_m * scale + 2.0 * MARGIN_PX);
    let (legend_svg, legend_h) = legend(h, w, scene.end.is_some());
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" id=\"{}\" class=\"map\" viewBox=\"0 0 {} {}\" width=\"{}\" height=\"{}\" font-family=\"sans-serif\" font-size=\"10\">",
        esc(id),
        num(w),
        num(h + legend_h),
        num(w),
        num(h + legend_h)
    );
    let _ = write!(s, "<title>{}</title>", esc(title));
    s.push_str(
        "<style>.fov{fill:#f5c542;fill-opacity:.035;stroke:#d9a400;stroke-opacity:.25;stroke-width:.6}\
         .ghost{fill-opacity:.18;stroke-dasharray:3 2}.belief{fill:none;stroke:#333;stroke-width:1.2;stroke-dasharray:2 2}\
         .rpath{fill:none;stroke:#222;stroke-width:1.6;stroke-linejoin:round}.bpath{fill:none;stroke-width:1.4;stroke-dasharray:4 2}\
         .rstart polygon{fill:#fff;stroke:#222;stroke-width:1.2}.rend polygon{fill:#222;stroke:#222}.rstart line,.rend line{stroke:#c00;stroke-width:1.6}\
         .lbl{paint-order:stroke;stroke:#fff;stroke-width:2.5px;stroke-linejoin:round}</style>",
    );
    // Outside the feasible area: grey; inside: white with a 1 m grid.
    let _ = write!(
        s,
        "<rect x=\"0\" y=\"0\" width=\"{}\" height=\"{}\" fill=\"#d6d6d6\"/>",
        num(w),
        num(h)
    );
    let area: Vec<(f64, f64)> = if scene.area.len() >= 3 {
        scene.area.iter().map(|p| f.p(*p)).collect()
    } else {
        vec![
            f.p(b.min),
            f.p(Vec2 {
                x: b.max.x,
                y: b.min.y,
            }),
            f.p(b.max),
            f.p(Vec2 {
                x: b.min.x,
                y: b.max.y,
            }),
        ]
    };
    let _ = write!(
        s,
        "<polygon points=\"{}\" fill=\"#fff\" stroke=\"#888\" stroke-width=\"1\"/>",
        points(&area)
    );
    let mut grid = String::new();
    let (x0, x1) = (b.min.x.ceil() as i64, b.max.x.floor() as i64);
    let (y0, y1) = (b.min.y.ceil() as i64, b.max.y.floor() as i64);
    if x1 - x0 < 200 && y1 - y0 < 200 {
        for x in x0..=x1 {
            let _ = write!(
                grid,
                "M{} {}V{}",
                num(f.x(x as f64)),
                num(f.y(b.min.y)),
                num(f.y(b.max.y))
            );
        }
        for y in y0..=y1 {
            let _ = write!(
                grid,
                "M{} {}H{}",
                num(f.x(b.min.x)),
                num(f.y(y as f64)),
                num(f.x(b.max.x))
            );
        }
        let _ = write!(
            s,
            "<path d=\"{grid}\" stroke=\"#000\" stroke-opacity=\".07\" stroke-width=\"1\"/>"
        );
        for x in (x0..=x1).filter(|x| x % 2 == 0) {
            let _ = write!(
                s,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" fill=\"#777\" font-size=\"8\">{x}</text>",
                num(f.x(x as f64)),
                num(h - 3.0)
            );
        }
        for y in (y0..=y1).filter(|y| y % 2 == 0) {
            let _ = write!(
                s,
                "<text x=\"2\" y=\"{}\" fill=\"#777\" font-size=\"8\">{y}</text>",
                num(f.y(y as f64) + 3.0)
            );
        }
    }
    // Field of view before each primitive.
    let half = (scene.fov_deg.clamp(1.0, 359.0) / 2.0).to_radians();
    let range = scene.sensing_range_m.clamp(0.1, 100.0);
    for v in &scene.views {
        let mut pts = vec![f.p(v.position)];
        for i in 0..=12 {
            let a = v.yaw_rad - half + 2.0 * half * f64::from(i) / 12.0;
            pts.push(f.p(Vec2 {
                x: v.position.x + a.cos() * range,
                y: v.position.y + a.sin() * range,
            }));
        }
        let _ = write!(
            s,
            "<polygon class=\"fov\" points=\"{}\"><title>field of view before step {}</title></polygon>",
            points(&pts),
            v.step
        );
    }
    // Bodies: where they started (faded when the episode moved them) and where they ended.
    let moved = |b: &MapBody| -> bool {
        scene.end.as_ref().is_some_and(|end| {
            end.iter()
                .find(|e| e.id == b.id)
                .is_none_or(|e| e.center.distance(b.center) > 0.02)
        })
    };
    for body in &scene.start {
        let ghost = moved(body);
        draw_body(&f, &mut s, body, ghost, &scene.goal, !ghost);
    }
    if let Some(end) = &scene.end {
        for body in end {
            let started_here = scene
                .start
                .iter()
                .any(|b| b.id == body.id && b.center.distance(body.center) <= 0.02);
            if !started_here {
                draw_body(&f, &mut s, body, false, &scene.goal, true);
            }
        }
    }
    for (colour, path) in &scene.box_paths {
        let pts: Vec<(f64, f64)> = path.iter().map(|p| f.p(*p)).collect();
        let _ = write!(
            s,
            "<polyline class=\"bpath\" stroke=\"{}\" points=\"{}\"/>",
            colour_hex(colour),
            points(&pts)
        );
    }
    for belief in &scene.beliefs {
        let pts: Vec<(f64, f64)> = corners(belief).into_iter().map(|p| f.p(p)).collect();
        let _ = write!(
            s,
            "<polygon class=\"belief\" points=\"{}\"><title>belief: {} top {:.2} m</title></polygon>",
            points(&pts),
            esc(&belief.id),
            belief.height_m
        );
    }
    if scene.robot_path.len() > 1 {
        let pts: Vec<(f64, f64)> = scene.robot_path.iter().map(|p| f.p(*p)).collect();
        let _ = write!(s, "<polyline class=\"rpath\" points=\"{}\"/>", points(&pts));
    }
    for v in &scene.views {
        let (x, y) = f.p(v.position);
        let _ = write!(
            s,
            "<circle cx=\"{}\" cy=\"{}\" r=\"2.2\" fill=\"#d9a400\"/>",
            num(x),
            num(y)
        );
    }
    if let Some((p, yaw)) = scene.robot_start {
        robot_shape(
            &f,
            &mut s,
            p,
            yaw,
            scene.robot_length_m,
            scene.robot_width_m,
            "rstart",
        );
    }
    if let Some((p, yaw)) = scene.robot_end {
        robot_shape(
            &f,
            &mut s,
            p,
            yaw,
            scene.robot_length_m,
            scene.robot_width_m,
            "rend",
        );
    }
    // Labels last, so that nothing covers them.
    let labelled = scene.end.as_ref().unwrap_or(&scene.start);
    for body in labelled.iter().filter(|b| b.kind != ObjectKind::Wall) {
        let (x, y) = f.p(body.center);
        let _ = write!(
            s,
            "<text class=\"lbl\" x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text><text class=\"lbl\" x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"8\">{:.2} m</text>",
            num(x),
            num(y - 1.0),
            esc(&body.id),
            num(x),
            num(y + 8.0),
            body.height_m
        );
    }
    s.push_str(&legend_svg);
    s.push_str("</svg>");
    s
}

fn draw_body(f: &Frame, s: &mut String, b: &MapBody, ghost: bool, goal: &str, tip: bool) {
    let pts: Vec<(f64, f64)> = corners(b).into_iter().map(|p| f.p(p)).collect();
    let (fill, stroke, width) = match b.kind {
        ObjectKind::Wall => ("#555".to_string(), "#333", 1.0),
        ObjectKind::Platform => (colour_hex(&b.colour), "#000", 2.0),
        ObjectKind::Box => (colour_hex(&b.colour), "#222", 1.0),
    };
    let class = if ghost { " class=\"ghost\"" } else { "" };
    let what = if b.id == goal {
        "goal platform"
    } else {
        b.kind.as_str()
    };
    let _ = write!(
        s,
        "<polygon{class} points=\"{}\" fill=\"{fill}\" stroke=\"{stroke}\" stroke-width=\"{width}\">",
        points(&pts)
    );
    if tip {
        let _ = write!(
            s,
            "<title>{} ({what}, {}): {:.2} × {:.2} × {:.2} m at ({:.2}, {:.2})</title>",
            esc(&b.id),
            esc(&b.colour),
            b.size_x_m,
            b.size_y_m,
            b.height_m,
            b.center.x,
            b.center.y
        );
    } else {
        let _ = write!(s, "<title>{} where it started</title>", esc(&b.id));
    }
    s.push_str("</polygon>");
}

/// The legend under the map, wrapped to the map's width; returns the SVG and its height.
fn legend(y0: f64, w: f64, episode: bool) -> (String, f64) {
    let mut items: Vec<(&str, &str, f64)> = vec![
        (
            "<rect x=\"0\" y=\"-5\" width=\"12\" height=\"9\" fill=\"#555\"/>",
            "wall",
            48.0,
        ),
        (
            "<rect x=\"0\" y=\"-5\" width=\"12\" height=\"9\" fill=\"#ccc\" stroke=\"#000\" stroke-width=\"2\"/>",
            "platform",
            66.0,
        ),
        (
            "<polygon class=\"fov\" points=\"0,0 12,-6 12,6\"/>",
            "field of view",
            90.0,
        ),
        (
            "<rect x=\"1\" y=\"-3\" width=\"10\" height=\"6\" fill=\"#fff\" stroke=\"#222\"/>",
            "robot start",
            82.0,
        ),
    ];
    if episode {
        items.extend([
            ("<rect x=\"1\" y=\"-3\" width=\"10\" height=\"6\" fill=\"#222\"/>", "robot end", 76.0),
            ("<line x1=\"0\" y1=\"0\" x2=\"12\" y2=\"0\" class=\"rpath\"/>", "robot path", 80.0),
            ("<line x1=\"0\" y1=\"0\" x2=\"12\" y2=\"0\" class=\"bpath\" stroke=\"#8c5e33\"/>", "pushed box", 82.0),
            ("<rect x=\"0\" y=\"-5\" width=\"12\" height=\"9\" fill=\"#8c5e33\" class=\"ghost\" stroke=\"#222\"/>", "box start", 74.0),
            ("<rect x=\"0\" y=\"-5\" width=\"12\" height=\"9\" class=\"belief\"/>", "belief", 60.0),
        ]);
    }
    let mut s = String::new();
    let (mut x, mut row) = (8.0, 0.0);
    for (shape, label, width) in items {
        if x + width > w && x > 8.0 {
            x = 8.0;
            row += 1.0;
        }
        let _ = write!(
            s,
            "<g transform=\"translate({},{})\">{shape}<text x=\"16\" y=\"4\">{}</text></g>",
            num(x),
            num(y0 + 14.0 + row * 16.0),
            esc(label)
        );
        x += width;
    }
    (s, 24.0 + row * 16.0)
}
