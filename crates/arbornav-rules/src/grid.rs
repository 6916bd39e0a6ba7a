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
//!
//! It stays one file (about 720 lines): the area grid, the occupancy over it and the searches share one
//! cell indexing and one packed priority key, and a change to either must be read against both searches.

use arbornav_core::{Rect, Vec2};
use std::cell::RefCell;
use std::collections::BinaryHeap;
use std::rc::Rc;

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
    /// Row stride of the storage: the cells are framed by a border of never-free cells, so that a free
    /// cell's 8 neighbours are always valid indices.
    stride: usize,
    inside: Vec<bool>,
    area: Vec<Vec2>,
    /// A convex area holds a disc moving along a segment iff it holds the disc at both ends.
    convex: bool,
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
            return Self::empty(cell_m, radius_m);
        }
        let mut min = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut max = Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in area {
            min = Vec2::new(min.x.min(p.x), min.y.min(p.y));
            max = Vec2::new(max.x.max(p.x), max.y.max(p.y));
        }
        let (w, h) = (max.x - min.x, max.y - min.y);
        if !(w.is_finite() && h.is_finite()) {
            return Self::empty(cell_m, radius_m);
        }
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
            stride: nx + 2,
            inside: vec![false; (nx + 2) * (ny + 2)],
            area: area.to_vec(),
            convex: is_convex(area),
            radius_m,
        };
        for j in 0..ny {
            for i in 0..nx {
                let c = grid.centre(i, j);
                let ok = grid.disc_in_area(c);
                if let Some(slot) = grid.inside.get_mut((j + 1) * (nx + 2) + i + 1) {
                    *slot = ok;
                }
            }
        }
        grid
    }

    /// A grid without any free cell.
    fn empty(cell_m: f64, radius_m: f64) -> Self {
        Self {
            origin: Vec2::default(),
            cell_m,
            nx: 0,
            ny: 0,
            stride: 2,
            inside: Vec::new(),
            area: Vec::new(),
            convex: false,
            radius_m,
        }
    }

    /// [`AreaGrid::new`] through a per-thread cache of the last few grids, keyed by the exact bits of the
    /// area, the cell size and the radius (so a hit is the grid `new` would build).
    pub(crate) fn cached(area: &[Vec2], cell_m: f64, radius_m: f64) -> Rc<AreaGrid> {
        const KEEP: usize = 4;
        thread_local! {
            static GRIDS: RefCell<Vec<(Vec<u64>, Rc<AreaGrid>)>> = const { RefCell::new(Vec::new()) };
        }
        let mut key: Vec<u64> = Vec::with_capacity(2 * area.len() + 2);
        key.push(cell_m.to_bits());
        key.push(radius_m.to_bits());
        for p in area {
            key.push(p.x.to_bits());
            key.push(p.y.to_bits());
        }
        GRIDS.with(|cell| {
            let mut grids = cell.borrow_mut();
            if let Some(pos) = grids.iter().position(|(k, _)| *k == key) {
                let hit = grids.remove(pos);
                let grid = Rc::clone(&hit.1);
                grids.insert(0, hit);
                return grid;
            }
            let grid = Rc::new(AreaGrid::new(area, cell_m, radius_m));
            grids.insert(0, (key, Rc::clone(&grid)));
            grids.truncate(KEEP);
            grid
        })
    }

    fn centre(&self, i: usize, j: usize) -> Vec2 {
        Vec2::new(
            self.origin.x + (i as f64 + 0.5) * self.cell_m,
            self.origin.y + (j as f64 + 0.5) * self.cell_m,
        )
    }

    fn centre_of(&self, idx: usize) -> Vec2 {
        let (i, j) = (idx % self.stride, idx / self.stride);
        self.centre(i.saturating_sub(1), j.saturating_sub(1))
    }

    /// Whether the robot's clearance disc centred at `p` lies inside the feasible area.
    pub(crate) fn disc_in_area(&self, p: Vec2) -> bool {
        match polygon_probe(p, &self.area) {
            Some((true, d2)) => d2.sqrt() + TOUCH_EPS_M >= self.radius_m,
            _ => false,
        }
    }

    /// Whether the clearance disc stays inside the area all along the segment `a`–`b` (exact for a convex
    /// area; sampled every cell otherwise).
    pub(crate) fn disc_sweep_in_area(&self, a: Vec2, b: Vec2) -> bool {
        if !(self.disc_in_area(a) && self.disc_in_area(b)) {
            return false;
        }
        if self.convex {
            return true;
        }
        let steps = (dist(a, b) / self.cell_m).ceil().clamp(1.0, 1e6) as usize;
        (1..steps).all(|k| self.disc_in_area(a + (b - a) * (k as f64 / steps as f64)))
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
            .then(|| (j as usize + 1) * self.stride + i as usize + 1)
    }

    /// Storage offsets of the 8 neighbours, with for diagonals the two orthogonal ones it must not cut.
    fn offsets(&self) -> [(isize, isize, isize); 8] {
        let w = self.stride as isize;
        [
            (1, 0, 0),
            (-1, 0, 0),
            (w, 0, 0),
            (-w, 0, 0),
            (w + 1, 1, w),
            (w - 1, -1, w),
            (-w + 1, 1, -w),
            (-w - 1, -1, -w),
        ]
    }
}

/// Even-odd membership of `p` in `poly` (points on an edge count as inside) and the squared distance to
/// the boundary; `None` for a degenerate polygon or a non-finite point. Squared distances keep this free of
/// `hypot`, which dominated the search's profile.
pub(crate) fn polygon_probe(p: Vec2, poly: &[Vec2]) -> Option<(bool, f64)> {
    let n = poly.len();
    if n < 3 || !p.is_finite() {
        return None;
    }
    let mut inside = false;
    let mut d2 = f64::INFINITY;
    let mut prev = poly[n - 1];
    for &b in poly {
        let a = prev;
        prev = b;
        let q = arbornav_core::nearest_on_segment(p, a, b).0 - p;
        d2 = d2.min(q.dot(q));
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if p.x < x {
                inside = !inside;
            }
        }
    }
    Some((inside || d2 < 1e-18, d2))
}

/// Whether `p` lies inside `poly` or on its boundary.
pub(crate) fn point_in_area(p: Vec2, poly: &[Vec2]) -> bool {
    matches!(polygon_probe(p, poly), Some((true, _)))
}

/// Euclidean distance without `hypot` (which is slow and was prominent in the search's profile).
fn dist(a: Vec2, b: Vec2) -> f64 {
    let d = a - b;
    d.dot(d).sqrt()
}

/// Whether a simple polygon is convex (all turns the same way).
fn is_convex(poly: &[Vec2]) -> bool {
    let n = poly.len();
    let (mut pos, mut neg) = (false, false);
    for k in 0..n {
        let (a, b, c) = (poly[k], poly[(k + 1) % n], poly[(k + 2) % n]);
        let t = (b - a).cross(c - b);
        pos |= t > 1e-12;
        neg |= t < -1e-12;
    }
    !(pos && neg)
}

/// Calls `f` with every cell whose centre lies strictly inside `r`.
fn for_cells_inside(grid: &AreaGrid, r: &Rect, mut f: impl FnMut(usize)) {
    if !(r.min.is_finite() && r.max.is_finite()) {
        return;
    }
    let (i0, j0) = grid.cell_coords(r.min);
    let (i1, j1) = grid.cell_coords(r.max);
    for j in j0.max(0)..=j1 {
        for i in i0.max(0)..=i1 {
            if let Some(idx) = grid.index(i, j)
                && strictly_inside(r, grid.centre_of(idx))
            {
                f(idx);
            }
        }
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

/// Path costs are integers of this many units per metre: exact, platform-independent arithmetic, and
/// heap keys that pack into one `u64`. A diagonal step costs `round(√2 · cell)` units.
const UNITS_PER_M: f64 = 10_000.0;
const INF: u32 = u32::MAX;

fn units(d_m: f64) -> u32 {
    let u = (d_m * UNITS_PER_M).round();
    if u.is_finite() && u >= 0.0 && u < f64::from(INF / 2) {
        u as u32
    } else {
        INF / 2
    }
}

fn metres(u: u64) -> f64 {
    u as f64 / UNITS_PER_M
}

fn pack(key: u32, idx: usize) -> std::cmp::Reverse<u64> {
    std::cmp::Reverse((u64::from(key) << 32) | idx as u64)
}

fn unpack(v: std::cmp::Reverse<u64>) -> (u32, usize) {
    ((v.0 >> 32) as u32, (v.0 & 0xffff_ffff) as usize)
}

/// A distance field from one start point over an [`Occupancy`], grown lazily: a query settles cells
/// (Dijkstra) only until the cells it needs are final.
#[derive(Clone, Debug)]
pub(crate) struct Field {
    start: Vec2,
    dist: Vec<u32>,
    settled: Vec<bool>,
    heap: BinaryHeap<std::cmp::Reverse<u64>>,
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

impl<'g> Occupancy<'g> {
    /// `obstacles` are footprints already inflated by the clearance radius.
    pub(crate) fn new(grid: &'g AreaGrid, obstacles: Vec<Rect>) -> Self {
        let mut free = grid.inside.clone();
        for r in &obstacles {
            for_cells_inside(grid, r, |idx| {
                if let Some(slot) = free.get_mut(idx) {
                    *slot = false;
                }
            });
        }
        Self {
            grid,
            free,
            obstacles,
        }
    }

    /// The same configuration with obstacle `k` replaced by `inflated`: only the two rectangles' cells are
    /// recomputed.
    pub(crate) fn with_moved(&self, k: usize, inflated: Rect) -> Self {
        let mut out = self.clone();
        let Some(old) = out.obstacles.get(k).copied() else {
            return out;
        };
        if let Some(slot) = out.obstacles.get_mut(k) {
            *slot = inflated;
        }
        let grid = self.grid;
        let obstacles = &out.obstacles;
        let free = &mut out.free;
        for_cells_inside(grid, &old, |idx| {
            let c = grid.centre_of(idx);
            let ok = grid.inside.get(idx).copied().unwrap_or(false)
                && !obstacles.iter().any(|r| strictly_inside(r, c));
            if let Some(slot) = free.get_mut(idx) {
                *slot = ok;
            }
        });
        for_cells_inside(grid, &inflated, |idx| {
            if let Some(slot) = free.get_mut(idx) {
                *slot = false;
            }
        });
        out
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
                    out.push((idx, dist(p, c)));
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

    /// The neighbour of free cell `c` at storage offset `off`, if free and (diagonally) not cutting the
    /// corner between the orthogonal neighbours at offsets `a` and `b`.
    fn step(&self, c: usize, off: isize, a: isize, b: isize) -> Option<usize> {
        let m = c.checked_add_signed(off)?;
        if !self.is_free(m) {
            return None;
        }
        if a != 0
            && !(self.is_free(c.checked_add_signed(a)?) && self.is_free(c.checked_add_signed(b)?))
        {
            return None;
        }
        Some(m)
    }

    fn step_costs(&self) -> (u32, u32) {
        let cell = self.grid.cell_m;
        (units(cell), units(cell * std::f64::consts::SQRT_2))
    }

    /// Centres of every free cell connected to `start` (flood fill).
    pub(crate) fn reachable_centres(&self, start: Vec2) -> Vec<Vec2> {
        let mut out = Vec::new();
        self.flood(start, &mut vec![false; self.free.len()], |c| {
            out.push(self.grid.centre_of(c));
        });
        out
    }

    /// Marks in `seen` (one flag per cell) every free cell connected to `start` and not marked yet, and
    /// calls `visit` with each of them.
    fn flood(&self, start: Vec2, seen: &mut [bool], mut visit: impl FnMut(usize)) {
        let ignore = self.start_ignore(start);
        let mut stack: Vec<usize> = Vec::new();
        for (idx, _) in self.connections(start, &ignore) {
            if let Some(s) = seen.get_mut(idx)
                && !*s
            {
                *s = true;
                stack.push(idx);
            }
        }
        let offs = self.grid.offsets();
        while let Some(c) = stack.pop() {
            visit(c);
            for (off, a, b) in offs {
                let Some(m) = self.step(c, off, a, b) else {
                    continue;
                };
                if let Some(s) = seen.get_mut(m)
                    && !*s
                {
                    *s = true;
                    stack.push(m);
                }
            }
        }
    }

    /// Which free cells connect to one of `starts` (one flag per cell, the grid's order).
    pub(crate) fn reachable_mask(&self, starts: &[Vec2]) -> Vec<bool> {
        let mut seen = vec![false; self.free.len()];
        for s in starts {
            self.flood(*s, &mut seen, |_| {});
        }
        seen
    }

    /// Whether any cell of `mask` (as [`Self::reachable_mask`] gives it) has its centre inside `r`.
    pub(crate) fn mask_meets(&self, mask: &[bool], r: &Rect) -> bool {
        let mut met = false;
        for_cells_inside(self.grid, r, |idx| {
            met |= mask.get(idx).copied().unwrap_or(false);
        });
        met
    }

    /// A lazily grown Dijkstra field from `start`.
    pub(crate) fn field(&self, start: Vec2) -> Field {
        let n = self.free.len();
        let mut dist = vec![INF; n];
        let ignore = self.start_ignore(start);
        let mut heap = BinaryHeap::new();
        for (idx, d) in self.connections(start, &ignore) {
            let d = units(d);
            if let Some(slot) = dist.get_mut(idx)
                && d < *slot
            {
                *slot = d;
                heap.push(pack(d, idx));
            }
        }
        Field {
            start,
            dist,
            settled: vec![false; n],
            heap,
            ignore,
        }
    }

    /// Settles cells of the field until `idx` is final or the free space is exhausted.
    fn settle_until(&self, f: &mut Field, idx: usize) {
        let (orth, diag) = self.step_costs();
        let offs = self.grid.offsets();
        while !f.settled.get(idx).copied().unwrap_or(true) {
            let Some(top) = f.heap.pop() else { return };
            let (key, c) = unpack(top);
            if f.settled.get(c).copied().unwrap_or(true)
                || key > f.dist.get(c).copied().unwrap_or(INF)
            {
                continue;
            }
            if let Some(s) = f.settled.get_mut(c) {
                *s = true;
            }
            for (off, a, b) in offs {
                let Some(m) = self.step(c, off, a, b) else {
                    continue;
                };
                let nd = key.saturating_add(if a != 0 { diag } else { orth });
                if let Some(slot) = f.dist.get_mut(m)
                    && nd < *slot
                {
                    *slot = nd;
                    f.heap.push(pack(nd, m));
                }
            }
        }
    }

    /// Length of the shortest path from the field's start to `target`, which the caller has checked free.
    pub(crate) fn field_distance(&self, f: &mut Field, target: Vec2) -> Option<f64> {
        let mut best = u64::MAX;
        let direct = dist(f.start, target);
        if direct <= 1.5 * self.grid.cell_m && self.segment_clear(f.start, target, &f.ignore) {
            best = u64::from(units(direct));
        }
        for (idx, d) in self.connections(target, &[]) {
            self.settle_until(f, idx);
            let at = f.dist.get(idx).copied().unwrap_or(INF);
            if at != INF {
                best = best.min(u64::from(at) + u64::from(units(d)));
            }
        }
        (best != u64::MAX).then(|| metres(best))
    }

    /// A* from `start` to `goal` (which the caller has checked free): the length and the waypoints (start,
    /// cell centres with collinear runs merged, goal). Same cost model as [`Occupancy::field_distance`].
    pub(crate) fn path(&self, start: Vec2, goal: Vec2) -> Option<(f64, Vec<Vec2>)> {
        let ignore = self.start_ignore(start);
        let mut best = u64::MAX;
        let direct = dist(start, goal);
        if direct <= 1.5 * self.grid.cell_m && self.segment_clear(start, goal, &ignore) {
            best = u64::from(units(direct));
        }
        let goal_links: Vec<(usize, u32)> = self
            .connections(goal, &[])
            .into_iter()
            .map(|(c, d)| (c, units(d)))
            .collect();
        if goal_links.is_empty() && best == u64::MAX {
            return None;
        }
        ASTAR.with(|scratch| {
            let mut scratch = scratch.borrow_mut();
            let found = self.astar(start, goal, &ignore, best, &goal_links, &mut scratch);
            scratch.reset();
            found
        })
    }

    /// The search of [`Occupancy::path`] on reused buffers (`best`: the direct segment's length, or
    /// `u64::MAX`).
    fn astar(
        &self,
        start: Vec2,
        goal: Vec2,
        ignore: &[usize],
        mut best: u64,
        goal_links: &[(usize, u32)],
        scratch: &mut AStarScratch,
    ) -> Option<(f64, Vec<Vec2>)> {
        let n = self.free.len();
        let mut best_cell: Option<usize> = None;
        scratch.fit(n);
        let AStarScratch {
            dist,
            parent,
            touched,
            heap,
        } = scratch;
        // admissible: a little below the straight-line distance, which grid steps never beat by more
        let h = |idx: usize| {
            let d = self.grid.centre_of(idx) - goal;
            units(d.dot(d).sqrt() * 0.9998)
        };
        for (idx, d) in self.connections(start, ignore) {
            let d = units(d);
            if let Some(slot) = dist.get_mut(idx)
                && d < *slot
            {
                *slot = d;
                touched.push(idx);
                heap.push(pack(d.saturating_add(h(idx)), idx));
            }
        }
        let (orth, diag) = self.step_costs();
        let offs = self.grid.offsets();
        while let Some(top) = heap.pop() {
            let (key, idx) = unpack(top);
            if u64::from(key) >= best {
                break;
            }
            let g = dist.get(idx).copied().unwrap_or(INF);
            if g == INF || key > g.saturating_add(h(idx)) {
                continue;
            }
            if let Some((_, d)) = goal_links.iter().find(|(c, _)| *c == idx)
                && u64::from(g) + u64::from(*d) < best
            {
                best = u64::from(g) + u64::from(*d);
                best_cell = Some(idx);
            }
            for (off, a, b) in offs {
                let Some(m) = self.step(idx, off, a, b) else {
                    continue;
                };
                let nd = g.saturating_add(if a != 0 { diag } else { orth });
                if let Some(slot) = dist.get_mut(m)
                    && nd < *slot
                {
                    *slot = nd;
                    touched.push(m);
                    if let Some(p) = parent.get_mut(m) {
                        *p = idx as u32;
                    }
                    heap.push(pack(nd.saturating_add(h(m)), m));
                }
            }
        }
        if best == u64::MAX {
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
        Some((metres(best), simplify(pts)))
    }
}

/// The buffers of one A* search ([`Occupancy::path`]), kept between searches on a thread: a walk is checked
/// thousands of times per plan search, and allocating and filling two arrays of every grid cell per walk
/// cost more than the search itself on a large area.
#[derive(Default)]
struct AStarScratch {
    /// Cost to each cell, `INF` where not reached; only the `touched` cells differ from `INF`.
    dist: Vec<u32>,
    /// Each reached cell's predecessor, `NO_PARENT` outside `touched`.
    parent: Vec<u32>,
    /// Cells whose `dist` or `parent` was written since the last reset (repeats allowed).
    touched: Vec<usize>,
    heap: BinaryHeap<std::cmp::Reverse<u64>>,
}

impl AStarScratch {
    /// Makes room for `n` cells, each unreached.
    fn fit(&mut self, n: usize) {
        if self.dist.len() < n {
            self.dist.resize(n, INF);
            self.parent.resize(n, NO_PARENT);
        }
    }

    /// Every cell unreached again, the heap empty.
    fn reset(&mut self) {
        for &idx in &self.touched {
            if let Some(d) = self.dist.get_mut(idx) {
                *d = INF;
            }
            if let Some(p) = self.parent.get_mut(idx) {
                *p = NO_PARENT;
            }
        }
        self.touched.clear();
        self.heap.clear();
    }
}

thread_local! {
    static ASTAR: RefCell<AStarScratch> = RefCell::new(AStarScratch::default());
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
        let mut f = occ.field(a);
        let d = occ.field_distance(&mut f, b).unwrap();
        assert!((d - len).abs() < 1e-6, "{d} vs {len}");
        for w in pts.windows(2) {
            assert!(!segment_hits_rect(w[0], w[1], &wall));
        }
    }
}
