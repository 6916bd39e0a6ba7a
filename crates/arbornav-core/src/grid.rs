//! The walking occupancy grid behind [`crate::SceneModel`]: which robot-centre positions are free on the
//! ground, distance fields and shortest paths over them.
//!
//! Cells are squares of `cell_m` over the bounding box of the feasible area. A cell is free when its centre
//! keeps the robot's clearance disc inside the area and lies outside every obstacle footprint inflated by the
//! clearance radius. Moves go to the 8 neighbours; a diagonal move needs both orthogonal neighbours free (no
//! corner cutting), which makes every grid step collision-free against the inflated rectangles (they are
//! wider than a cell). Exact start and goal points are joined to nearby free cell centres by straight
//! segments checked against the inflated rectangles.
//!
//! This module never allocates per cell more than a distance and a parent, and never panics on odd input:
//! non-finite areas give a grid with no free cell.

use crate::{Rect, Vec2, distance_to_polygon_boundary, point_in_polygon};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Tolerance for "touching is allowed", metres.
pub(crate) const TOUCH_EPS_M: f64 = 1e-6;
/// The grid never has more cells than this: the cell grows for huge areas.
const MAX_CELLS: usize = 1 << 20;
const NO_PARENT: u32 = u32::MAX;

/// The part of the grid that depends only on the area and the robot: built once per model, shared by every
/// state a search visits.
#[derive(Clone, Debug)]
pub(crate) struct AreaGrid {
    origin: Vec2,
    cell_m: f64,
    nx: usize,
    ny: usize,
    inside: Vec<bool>,
    area: Vec<Vec2>,
    radius_m: f64,
}

impl AreaGrid {
    pub(crate) fn new(area: &[Vec2], cell_m: f64, radius_m: f64) -> Self {
        let cell_m = if cell_m.is_finite() && cell_m > 1e-3 {
            cell_m
        } else {
            crate::WALK_CELL_M
        };
        let radius_m = if radius_m.is_finite() && radius_m >= 0.0 {
            radius_m
        } else {
            0.0
        };
        let finite = area.len() >= 3 && area.iter().all(|p| p.is_finite());
        if !finite {
            return Self {
                origin: Vec2::default(),
                cell_m,
                nx: 0,
                ny: 0,
                inside: Vec::new(),
                area: Vec::new(),
                radius_m,
            };
        }
        let mut min = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut max = Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in area {
            min = Vec2::new(min.x.min(p.x), min.y.min(p.y));
            max = Vec2::new(max.x.max(p.x), max.y.max(p.y));
        }
        let (w, h) = (max.x - min.x, max.y - min.y);
        let mut cell = cell_m;
        let count = |c: f64| ((w / c).ceil().max(1.0), (h / c).ceil().max(1.0));
        let (mut fx, mut fy) = count(cell);
        while fx * fy > MAX_CELLS as f64 {
            cell *= 2.0;
            (fx, fy) = count(cell);
        }
        let (nx, ny) = (fx as usize, fy as usize);
        let mut grid = Self {
            origin: min,
            cell_m: cell,
            nx,
            ny,
            inside: vec![false; nx * ny],
            area: area.to_vec(),
            radius_m,
        };
        for j in 0..ny {
            for i in 0..nx {
                let c = grid.centre(i, j);
                let ok = grid.disc_in_area(c);
                if let Some(slot) = grid.inside.get_mut(j * nx + i) {
                    *slot = ok;
                }
            }
        }
        grid
    }

    pub(crate) fn cell_m(&self) -> f64 {
        self.cell_m
    }

    fn centre(&self, i: usize, j: usize) -> Vec2 {
        Vec2::new(
            self.origin.x + (i as f64 + 0.5) * self.cell_m,
            self.origin.y + (j as f64 + 0.5) * self.cell_m,
        )
    }

    fn centre_of(&self, idx: usize) -> Vec2 {
        self.centre(idx % self.nx.max(1), idx / self.nx.max(1))
    }

    /// Whether the robot's clearance disc centred at `p` lies inside the feasible area.
    pub(crate) fn disc_in_area(&self, p: Vec2) -> bool {
        p.is_finite()
            && point_in_polygon(p, &self.area)
            && distance_to_polygon_boundary(p, &self.area) + TOUCH_EPS_M >= self.radius_m
    }

    /// The cell containing `p` (clamped to the grid), as signed indices.
    fn cell_coords(&self, p: Vec2) -> (i64, i64) {
        let fx = ((p.x - self.origin.x) / self.cell_m).floor();
        let fy = ((p.y - self.origin.y) / self.cell_m).floor();
        let clamp = |v: f64, n: usize| {
            if v.is_finite() {
                v.clamp(-1.0, n as f64) as i64
            } else {
                -1
            }
        };
        (clamp(fx, self.nx), clamp(fy, self.ny))
    }

    fn index(&self, i: i64, j: i64) -> Option<usize> {
        (i >= 0 && j >= 0 && (i as usize) < self.nx && (j as usize) < self.ny)
            .then(|| j as usize * self.nx + i as usize)
    }
}

/// Whether `p` lies strictly inside `r` (touching the boundary is allowed).
pub(crate) fn strictly_inside(r: &Rect, p: Vec2) -> bool {
    p.x > r.min.x + TOUCH_EPS_M
        && p.x < r.max.x - TOUCH_EPS_M
        && p.y > r.min.y + TOUCH_EPS_M
        && p.y < r.max.y - TOUCH_EPS_M
}

/// Whether the segment `a`–`b` passes through the interior of `r` (touching is allowed).
pub(crate) fn segment_hits_rect(a: Vec2, b: Vec2, r: &Rect) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    let lo = r.min + Vec2::new(TOUCH_EPS_M, TOUCH_EPS_M);
    let hi = r.max - Vec2::new(TOUCH_EPS_M, TOUCH_EPS_M);
    for (p, q) in [
        (-d.x, a.x - lo.x),
        (d.x, hi.x - a.x),
        (-d.y, a.y - lo.y),
        (d.y, hi.y - a.y),
    ] {
        if p.abs() < 1e-15 {
            if q <= 0.0 {
                return false;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
            if t0 >= t1 {
                return false;
            }
        }
    }
    t1 - t0 > 1e-12
}

/// A distance field from one start point over an [`Occupancy`].
#[derive(Clone, Debug)]
pub(crate) struct Field {
    start: Vec2,
    dist: Vec<f64>,
    /// Obstacles that contained the start (ignored when leaving it).
    ignore: Vec<usize>,
}

/// Free cells of one configuration of obstacles.
#[derive(Clone, Debug)]
pub(crate) struct Occupancy<'g> {
    grid: &'g AreaGrid,
    free: Vec<bool>,
    /// Inflated obstacle footprints, in the order of the model's objects.
    obstacles: Vec<Rect>,
}

#[derive(Clone, Copy, PartialEq)]
struct HeapItem {
    key: f64,
    idx: u32,
}
impl Eq for HeapItem {}
impl Ord for HeapItem {
    fn cmp(&self, o: &Self) -> Ordering {
        // reversed: BinaryHeap is a max-heap
        o.key
            .total_cmp(&self.key)
            .then_with(|| o.idx.cmp(&self.idx))
    }
}
impl PartialOrd for HeapItem {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

const NEIGHBOURS: [(i64, i64); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];

impl<'g> Occupancy<'g> {
    /// `obstacles` are footprints already inflated by the clearance radius.
    pub(crate) fn new(grid: &'g AreaGrid, obstacles: Vec<Rect>) -> Self {
        let mut free = grid.inside.clone();
        for r in &obstacles {
            if !(r.min.is_finite() && r.max.is_finite()) {
                continue;
            }
            let (i0, j0) = grid.cell_coords(r.min);
            let (i1, j1) = grid.cell_coords(r.max);
            for j in j0.max(0)..=j1 {
                for i in i0.max(0)..=i1 {
                    if let Some(idx) = grid.index(i, j)
                        && strictly_inside(r, grid.centre_of(idx))
                        && let Some(slot) = free.get_mut(idx)
                    {
                        *slot = false;
                    }
                }
            }
        }
        Self {
            grid,
            free,
            obstacles,
        }
    }

    fn is_free(&self, idx: usize) -> bool {
        self.free.get(idx).copied().unwrap_or(false)
    }

    /// Index (in the model's object order) of the first obstacle whose inflated footprint contains `p`.
    pub(crate) fn containing(&self, p: Vec2) -> Option<usize> {
        self.obstacles.iter().position(|r| strictly_inside(r, p))
    }

    /// Whether the robot may stand at `p`.
    pub(crate) fn point_free(&self, p: Vec2) -> bool {
        self.grid.disc_in_area(p) && self.containing(p).is_none()
    }

    fn segment_clear(&self, a: Vec2, b: Vec2, ignore: &[usize]) -> bool {
        self.obstacles
            .iter()
            .enumerate()
            .all(|(k, r)| ignore.contains(&k) || !segment_hits_rect(a, b, r))
    }

    /// Free cells a point connects to by a clear straight segment, with the segment lengths. A point that is
    /// not free itself (a start the model believes too close to an object) may leave the obstacles that
    /// contain it, within a radius of one clearance radius and a cell.
    fn connections(&self, p: Vec2, ignore: &[usize]) -> Vec<(usize, f64)> {
        let mut out = Vec::new();
        if !p.is_finite() {
            return out;
        }
        let (ci, cj) = self.grid.cell_coords(p);
        let reach = if ignore.is_empty() && self.grid.disc_in_area(p) {
            1
        } else {
            ((self.grid.radius_m + self.grid.cell_m) / self.grid.cell_m).ceil() as i64 + 1
        };
        for j in cj - reach..=cj + reach {
            for i in ci - reach..=ci + reach {
                let Some(idx) = self.grid.index(i, j) else {
                    continue;
                };
                if !self.is_free(idx) {
                    continue;
                }
                let c = self.grid.centre_of(idx);
                if self.segment_clear(p, c, ignore) {
                    out.push((idx, p.distance(c)));
                }
            }
        }
        out
    }

    fn start_ignore(&self, start: Vec2) -> Vec<usize> {
        self.obstacles
            .iter()
            .enumerate()
            .filter(|(_, r)| strictly_inside(r, start))
            .map(|(k, _)| k)
            .collect()
    }

    fn step_ok(&self, i: i64, j: i64, di: i64, dj: i64) -> Option<usize> {
        let n = self.grid.index(i + di, j + dj)?;
        if !self.is_free(n) {
            return None;
        }
        if di != 0 && dj != 0 {
            let a = self.grid.index(i + di, j)?;
            let b = self.grid.index(i, j + dj)?;
            if !(self.is_free(a) && self.is_free(b)) {
                return None;
            }
        }
        Some(n)
    }

    /// Dijkstra from `start` over the whole free space.
    pub(crate) fn field(&self, start: Vec2) -> Field {
        let n = self.free.len();
        let mut dist = vec![f64::INFINITY; n];
        let ignore = self.start_ignore(start);
        let mut heap = BinaryHeap::new();
        for (idx, d) in self.connections(start, &ignore) {
            if let Some(slot) = dist.get_mut(idx)
                && d < *slot
            {
                *slot = d;
                heap.push(HeapItem {
                    key: d,
                    idx: idx as u32,
                });
            }
        }
        let cell = self.grid.cell_m;
        let diag = cell * std::f64::consts::SQRT_2;
        let nx = self.grid.nx as i64;
        while let Some(HeapItem { key, idx }) = heap.pop() {
            let idx = idx as usize;
            if key > dist.get(idx).copied().unwrap_or(f64::NEG_INFINITY) {
                continue;
            }
            let (i, j) = ((idx as i64) % nx, (idx as i64) / nx);
            for (di, dj) in NEIGHBOURS {
                let Some(m) = self.step_ok(i, j, di, dj) else {
                    continue;
                };
                let nd = key + if di != 0 && dj != 0 { diag } else { cell };
                if let Some(slot) = dist.get_mut(m)
                    && nd < *slot
                {
                    *slot = nd;
                    heap.push(HeapItem {
                        key: nd,
                        idx: m as u32,
                    });
                }
            }
        }
        Field {
            start,
            dist,
            ignore,
        }
    }

    /// Length of the shortest path from the field's start to `target`, which the caller has checked free.
    pub(crate) fn field_distance(&self, field: &Field, target: Vec2) -> Option<f64> {
        let direct = field.start.distance(target);
        let mut best = f64::INFINITY;
        if direct <= 1.5 * self.grid.cell_m
            && self.segment_clear(field.start, target, &field.ignore)
        {
            best = direct;
        }
        for (idx, d) in self.connections(target, &[]) {
            let via = field.dist.get(idx).copied().unwrap_or(f64::INFINITY) + d;
            best = best.min(via);
        }
        best.is_finite().then_some(best)
    }

    /// A* from `start` to `goal` (which the caller has checked free): the length and the waypoints (start,
    /// cell centres with collinear runs merged, goal).
    pub(crate) fn path(&self, start: Vec2, goal: Vec2) -> Option<(f64, Vec<Vec2>)> {
        let direct = start.distance(goal);
        let ignore = self.start_ignore(start);
        let mut best = f64::INFINITY;
        let mut best_cell: Option<usize> = None;
        if direct <= 1.5 * self.grid.cell_m && self.segment_clear(start, goal, &ignore) {
            best = direct;
        }
        let goal_links = self.connections(goal, &[]);
        if goal_links.is_empty() && !best.is_finite() {
            return None;
        }
        let n = self.free.len();
        let mut dist = vec![f64::INFINITY; n];
        let mut parent = vec![NO_PARENT; n];
        let mut heap = BinaryHeap::new();
        let h = |idx: usize| self.grid.centre_of(idx).distance(goal);
        for (idx, d) in self.connections(start, &ignore) {
            if let Some(slot) = dist.get_mut(idx)
                && d < *slot
            {
                *slot = d;
                heap.push(HeapItem {
                    key: d + h(idx),
                    idx: idx as u32,
                });
            }
        }
        let cell = self.grid.cell_m;
        let diag = cell * std::f64::consts::SQRT_2;
        let nx = self.grid.nx as i64;
        while let Some(HeapItem { key, idx }) = heap.pop() {
            if key >= best - 1e-12 {
                break;
            }
            let idx = idx as usize;
            let g = dist.get(idx).copied().unwrap_or(f64::INFINITY);
            if key > g + h(idx) + 1e-9 {
                continue;
            }
            if let Some((_, d)) = goal_links.iter().find(|(c, _)| *c == idx)
                && g + d < best
            {
                best = g + d;
                best_cell = Some(idx);
            }
            let (i, j) = ((idx as i64) % nx, (idx as i64) / nx);
            for (di, dj) in NEIGHBOURS {
                let Some(m) = self.step_ok(i, j, di, dj) else {
                    continue;
                };
                let nd = g + if di != 0 && dj != 0 { diag } else { cell };
                if let Some(slot) = dist.get_mut(m)
                    && nd < *slot
                {
                    *slot = nd;
                    if let Some(p) = parent.get_mut(m) {
                        *p = idx as u32;
                    }
                    heap.push(HeapItem {
                        key: nd + h(m),
                        idx: m as u32,
                    });
                }
            }
        }
        if !best.is_finite() {
            return None;
        }
        let mut cells = Vec::new();
        let mut cur = best_cell;
        while let Some(c) = cur {
            cells.push(self.grid.centre_of(c));
            cur = parent
                .get(c)
                .copied()
                .filter(|&p| p != NO_PARENT)
                .map(|p| p as usize);
            if cells.len() > n {
                break;
            }
        }
        cells.reverse();
        let mut pts = Vec::with_capacity(cells.len() + 2);
        pts.push(start);
        pts.extend(cells);
        pts.push(goal);
        Some((best, simplify(pts)))
    }
}

/// Drops waypoints that lie on the straight line between their neighbours.
fn simplify(pts: Vec<Vec2>) -> Vec<Vec2> {
    let mut out: Vec<Vec2> = Vec::with_capacity(pts.len());
    for p in pts {
        if let Some(last) = out.last()
            && last.distance(p) < 1e-9
        {
            continue;
        }
        while out.len() >= 2 {
            let (a, b) = (out[out.len() - 2], out[out.len() - 1]);
            if (b - a).cross(p - b).abs() < 1e-9 && (b - a).dot(p - b) > 0.0 {
                out.pop();
            } else {
                break;
            }
        }
        out.push(p);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(s: f64) -> Vec<Vec2> {
        vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(s, 0.0),
            Vec2::new(s, s),
            Vec2::new(0.0, s),
        ]
    }

    #[test]
    fn segment_rect_interior_test() {
        let r = Rect {
            min: Vec2::new(1.0, 1.0),
            max: Vec2::new(2.0, 2.0),
        };
        assert!(segment_hits_rect(
            Vec2::new(0.0, 1.5),
            Vec2::new(3.0, 1.5),
            &r
        ));
        assert!(
            !segment_hits_rect(Vec2::new(0.0, 2.0), Vec2::new(3.0, 2.0), &r),
            "touching is allowed"
        );
        assert!(!segment_hits_rect(
            Vec2::new(0.0, 0.0),
            Vec2::new(0.9, 3.0),
            &r
        ));
        assert!(
            segment_hits_rect(Vec2::new(1.5, 1.5), Vec2::new(1.5, 1.5), &r),
            "a point inside"
        );
    }

    #[test]
    fn path_and_field_agree_around_a_wall() {
        let grid = AreaGrid::new(&square(4.0), 0.1, 0.2);
        let wall = Rect {
            min: Vec2::new(1.9, 0.0),
            max: Vec2::new(2.1, 3.0),
        }
        .inflate(0.2);
        let occ = Occupancy::new(&grid, vec![wall]);
        let (a, b) = (Vec2::new(1.0, 1.0), Vec2::new(3.0, 1.0));
        let (len, pts) = occ.path(a, b).unwrap();
        assert!(len > 4.0, "must go around the wall's north end, got {len}");
        assert!(pts.iter().any(|p| p.y > 3.2));
        let f = occ.field(a);
        let d = occ.field_distance(&f, b).unwrap();
        assert!((d - len).abs() < 1e-6, "{d} vs {len}");
        for w in pts.windows(2) {
            assert!(!segment_hits_rect(w[0], w[1], &wall));
        }
    }
}
