//! Planar geometry for the 2-D envs: axis-aligned rectangular obstacles inside a rectangular
//! border, first-contact motion, segment visibility and exact shortest paths; and the
//! [`DistanceOracle`] every env's ground truth implements.
//!
//! Conventions. Obstacles are *open* sets: a point on an obstacle's boundary is free, so bodies
//! may touch faces and slide along them under their own motion. The border is closed: points on
//! it are free. Positions are `f32` (they go into tables), arithmetic is `f64`, and whenever a
//! move is stopped by a face the stopped coordinate is set to that face's value exactly, so
//! rounding never leaves a body inside an obstacle or outside the border.
use rand::Rng as _;

use crate::rng::Rng;

/// A point (or a displacement) in the plane.
pub type Point = [f32; 2];

/// Ground-truth distances in goal space, for evaluation (MDE, difficulty levels) and tests.
pub trait DistanceOracle: Send + Sync {
    /// Shortest feasible distance from goal-space point `from` to `to` (`f32::INFINITY` when
    /// unreachable). The unit is the env's own (documented per env).
    fn distance(&self, from: &[f32], to: &[f32]) -> f32;

    /// Whether [`DistanceOracle::distance`] counts env steps (grid BFS), so that it can be
    /// compared with learned distances, which are in steps (the distortion error). Path lengths
    /// in the plane or a maze are not: an agent covers a varying length per step.
    fn counts_steps(&self) -> bool;
}

/// Interior overlaps shorter than this (as a fraction of the segment) do not block visibility:
/// they can only come from rounding in segments that graze a corner.
const VISIBILITY_EPS: f64 = 1e-9;

/// An axis-aligned rectangle `[min.x, max.x] × [min.y, max.y]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// Lower-left corner.
    pub min: Point,
    /// Upper-right corner.
    pub max: Point,
}

/// The open parameter interval `(enter, exit)` over which a line `p + s·d` is strictly inside a
/// rectangle, and the axes whose faces it crosses last on the way in (both when it enters
/// exactly through a corner).
#[derive(Clone, Copy, Debug)]
struct Span {
    enter: f64,
    exit: f64,
    axes: [bool; 2],
}

impl Rect {
    /// The rectangle with corners `min` and `max`.
    ///
    /// Panics unless both corners are finite and `min < max` on both axes (rectangles are
    /// fixed env data, so a bad one is a programming error).
    pub fn new(min: Point, max: Point) -> Self {
        assert!(
            min.iter().chain(&max).all(|v| v.is_finite()) && min[0] < max[0] && min[1] < max[1],
            "invalid rectangle {min:?}..{max:?}"
        );
        Rect { min, max }
    }

    /// Whether `p` is strictly inside (boundary excluded).
    pub fn contains_open(&self, p: Point) -> bool {
        (0..2).all(|k| self.min[k] < p[k] && p[k] < self.max[k])
    }

    /// Whether `p` is inside or on the boundary.
    pub fn contains_closed(&self, p: Point) -> bool {
        (0..2).all(|k| self.min[k] <= p[k] && p[k] <= self.max[k])
    }

    /// The four corners, counter-clockwise from `min`.
    pub fn corners(&self) -> [Point; 4] {
        [self.min, [self.max[0], self.min[1]], self.max, [self.min[0], self.max[1]]]
    }

    /// Area.
    pub fn area(&self) -> f32 {
        (self.max[0] - self.min[0]) * (self.max[1] - self.min[1])
    }

    /// Slab test of the line `p + s·d` against the open interior; `None` when it misses.
    /// A line lying in a face's plane (`d[k] = 0` with `p[k]` on the face) misses: moving along
    /// a face never enters the interior.
    fn interior_span(&self, p: [f64; 2], d: [f64; 2]) -> Option<Span> {
        let mut enter = f64::NEG_INFINITY;
        let mut exit = f64::INFINITY;
        let mut axes = [false; 2];
        for k in 0..2 {
            let lo = f64::from(self.min[k]);
            let hi = f64::from(self.max[k]);
            if d[k] == 0.0 {
                if !(lo < p[k] && p[k] < hi) {
                    return None;
                }
            } else {
                let a = (lo - p[k]) / d[k];
                let b = (hi - p[k]) / d[k];
                let (s0, s1) = if a < b { (a, b) } else { (b, a) };
                if s0 > enter {
                    enter = s0;
                    axes = [false; 2];
                    axes[k] = true;
                } else if s0 == enter {
                    axes[k] = true;
                }
                exit = exit.min(s1);
            }
        }
        (enter < exit).then_some(Span { enter, exit, axes })
    }

    /// The face a line moving with `d` enters through on `axis`.
    fn entry_face(&self, axis: usize, d: [f64; 2]) -> f32 {
        if d[axis] > 0.0 { self.min[axis] } else { self.max[axis] }
    }
}

/// Where a single body's move stops: the fraction `t ∈ [0, 1]` of the displacement it can
/// travel, and the face values to set exactly on the axes that stop it at `t`.
#[derive(Clone, Copy, Debug)]
struct Contact {
    t: f64,
    snap: [Option<f32>; 2],
}

impl Contact {
    fn consider(&mut self, t: f64, axis: usize, face: Option<f32>) {
        if t < self.t {
            self.t = t;
            self.snap = [None, None];
            self.snap[axis] = face;
        } else if t == self.t && face.is_some() {
            self.snap[axis] = face;
        }
    }

    /// The position after travelling `t·d` from `p`. Snaps apply only when `t` is this body's
    /// own contact fraction (otherwise the body stops short of the face).
    fn position(&self, p: Point, d: [f64; 2], t: f64) -> Point {
        let mut q = [0.0f32; 2];
        for k in 0..2 {
            q[k] = match self.snap[k] {
                Some(face) if t == self.t => face,
                _ => (f64::from(p[k]) + t * d[k]) as f32,
            };
        }
        q
    }
}

/// A rectangular border with axis-aligned rectangular obstacles inside, plus the precomputed
/// visibility graph over obstacle corners used by [`Arena::shortest_path`].
#[derive(Clone, Debug)]
pub struct Arena {
    bounds: Rect,
    obstacles: Vec<Rect>,
    /// Obstacle corners strictly inside the border and free: the only places a shortest path
    /// can bend (corners on the border are convex corners of free space, never needed).
    nodes: Vec<Point>,
    /// All-pairs shortest path lengths between `nodes` (row-major, `nodes.len()²`).
    node_dist: Vec<f64>,
}

impl Arena {
    /// An arena with the given border and obstacles (obstacles may overlap each other or the
    /// border).
    pub fn new(bounds: Rect, obstacles: Vec<Rect>) -> Self {
        let mut arena = Arena { bounds, obstacles, nodes: Vec::new(), node_dist: Vec::new() };
        let inside = |p: Point| (0..2).all(|k| bounds.min[k] < p[k] && p[k] < bounds.max[k]);
        let nodes: Vec<Point> = arena
            .obstacles
            .iter()
            .flat_map(Rect::corners)
            .filter(|&c| inside(c) && arena.is_free(c))
            .collect();
        // Floyd–Warshall over a handful of corners: cheap, once.
        let n = nodes.len();
        let mut dist = vec![f64::INFINITY; n * n];
        for i in 0..n {
            dist[i * n + i] = 0.0;
            for j in i + 1..n {
                if arena.visible(nodes[i], nodes[j]) {
                    let l = length(nodes[i], nodes[j]);
                    dist[i * n + j] = l;
                    dist[j * n + i] = l;
                }
            }
        }
        for k in 0..n {
            for i in 0..n {
                for j in 0..n {
                    let via = dist[i * n + k] + dist[k * n + j];
                    if via < dist[i * n + j] {
                        dist[i * n + j] = via;
                    }
                }
            }
        }
        arena.nodes = nodes;
        arena.node_dist = dist;
        arena
    }

    /// The border.
    pub fn bounds(&self) -> &Rect {
        &self.bounds
    }

    /// The obstacles.
    pub fn obstacles(&self) -> &[Rect] {
        &self.obstacles
    }

    /// Whether `p` is finite, inside the (closed) border and outside every obstacle's open
    /// interior.
    pub fn is_free(&self, p: Point) -> bool {
        p.iter().all(|v| v.is_finite())
            && self.bounds.contains_closed(p)
            && !self.obstacles.iter().any(|o| o.contains_open(p))
    }

    /// First contact of one body at `p` moving by `d`.
    fn first_contact(&self, p: Point, d: [f64; 2]) -> Contact {
        let pf = [f64::from(p[0]), f64::from(p[1])];
        let mut c = Contact { t: 1.0, snap: [None, None] };
        for k in 0..2 {
            let face = if d[k] > 0.0 {
                self.bounds.max[k]
            } else if d[k] < 0.0 {
                self.bounds.min[k]
            } else {
                continue;
            };
            // max(0) keeps an (invalid) body outside the border from moving backwards.
            let t = ((f64::from(face) - pf[k]) / d[k]).max(0.0);
            c.consider(t, k, Some(face));
        }
        for o in &self.obstacles {
            let Some(span) = o.interior_span(pf, d) else {
                continue;
            };
            if span.exit <= 0.0 || span.enter > 1.0 {
                continue; // the interior is behind the body or beyond the move
            }
            if span.enter >= 0.0 {
                for k in (0..2).filter(|&k| span.axes[k]) {
                    c.consider(span.enter, k, Some(o.entry_face(k, d)));
                }
            } else {
                c.consider(0.0, 0, None); // already inside (never happens): do not move
            }
        }
        c
    }

    /// The fraction `t ∈ [0, 1]` of the displacement `d` a body at `p` can travel before it
    /// would enter an obstacle's interior or leave the border.
    pub fn contact_fraction(&self, p: Point, d: Point) -> f64 {
        self.first_contact(p, [f64::from(d[0]), f64::from(d[1])]).t
    }

    /// Move rigidly linked bodies by the same displacement `t·d`, where `t` is the smallest of
    /// their contact fractions: the move stops at the first contact of any of them, without
    /// sliding. Bodies stopped by a face land exactly on it. Returns `t`.
    ///
    /// If rounding would leave any body outside free space (only possible for a move that
    /// grazes a face within an `f32` ulp), no body moves and the result is `0`.
    pub fn move_bodies<const N: usize>(&self, bodies: &mut [Point; N], d: Point) -> f64 {
        let df = [f64::from(d[0]), f64::from(d[1])];
        let contacts = bodies.map(|p| self.first_contact(p, df));
        let t = contacts.iter().map(|c| c.t).fold(1.0, f64::min);
        let mut moved = *bodies;
        for (q, c) in moved.iter_mut().zip(&contacts) {
            *q = c.position(*q, df, t);
        }
        if moved.iter().all(|&q| self.is_free(q)) {
            *bodies = moved;
            t
        } else {
            0.0
        }
    }

    /// Whether the segment `a`–`b` avoids every obstacle's open interior (touching or running
    /// along a face is fine). The border is not checked: segments between free points stay
    /// inside it.
    pub fn visible(&self, a: Point, b: Point) -> bool {
        let p = [f64::from(a[0]), f64::from(a[1])];
        let d = [f64::from(b[0]) - p[0], f64::from(b[1]) - p[1]];
        self.obstacles.iter().all(|o| match o.interior_span(p, d) {
            Some(s) => s.exit.min(1.0) - s.enter.max(0.0) <= VISIBILITY_EPS,
            None => true,
        })
    }

    /// Length of the shortest obstacle-avoiding path from `a` to `b` (exact: a shortest path
    /// is a polyline bending only at obstacle corners, found on the visibility graph).
    /// `f32::INFINITY` when either point is not free.
    pub fn shortest_path(&self, a: Point, b: Point) -> f32 {
        if !self.is_free(a) || !self.is_free(b) {
            return f32::INFINITY;
        }
        if self.visible(a, b) {
            return length(a, b) as f32;
        }
        let n = self.nodes.len();
        if n == 0 {
            return f32::INFINITY; // no corner to go round: the obstacles cut `a` off from `b`
        }
        let reach = |p: Point| -> Vec<f64> {
            self.nodes
                .iter()
                .map(|&c| if self.visible(p, c) { length(p, c) } else { f64::INFINITY })
                .collect()
        };
        let from_a = reach(a);
        let from_b = reach(b);
        let mut best = f64::INFINITY;
        for (da, row) in from_a.iter().zip(self.node_dist.chunks_exact(n)) {
            for (dn, db) in row.iter().zip(&from_b) {
                best = best.min(da + dn + db);
            }
        }
        best as f32
    }

    /// A point drawn uniformly from free space (rejection sampling over the border box).
    ///
    /// Panics if a million draws all land in obstacles (an arena with no free area).
    pub fn sample_free(&self, rng: &mut Rng) -> Point {
        let (lo, hi) = (self.bounds.min, self.bounds.max);
        for _ in 0..1_000_000 {
            let p = [rng.random_range(lo[0]..hi[0]), rng.random_range(lo[1]..hi[1])];
            if self.is_free(p) {
                return p;
            }
        }
        panic!("arena has no free space to sample from");
    }
}

/// Euclidean distance, in `f64`.
fn length(a: Point, b: Point) -> f64 {
    let dx = f64::from(a[0]) - f64::from(b[0]);
    let dy = f64::from(a[1]) - f64::from(b[1]);
    dx.hypot(dy)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's plane: 15×15 with the obstacle x∈[0,10], y∈[5,10].
    fn u() -> Arena {
        Arena::new(Rect::new([0.0, 0.0], [15.0, 15.0]), vec![Rect::new([0.0, 5.0], [10.0, 10.0])])
    }

    fn step(arena: &Arena, p: Point, d: Point) -> (Point, f64) {
        let mut b = [p];
        let t = arena.move_bodies(&mut b, d);
        (b[0], t)
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-5
    }

    #[test]
    fn rect_membership_is_open_and_closed() {
        let r = Rect::new([0.0, 5.0], [10.0, 10.0]);
        assert!(r.contains_open([5.0, 7.0]));
        assert!(!r.contains_open([5.0, 5.0]));
        assert!(!r.contains_open([10.0, 7.0]));
        assert!(r.contains_closed([10.0, 10.0]));
        assert!(!r.contains_closed([10.1, 10.0]));
        assert_eq!(r.area(), 50.0);
    }

    #[test]
    #[should_panic(expected = "invalid rectangle")]
    fn degenerate_rect_panics() {
        Rect::new([1.0, 1.0], [1.0, 2.0]);
    }

    #[test]
    fn free_space_of_the_u() {
        let a = u();
        assert!(a.is_free([2.5, 2.5]));
        assert!(a.is_free([5.0, 5.0])); // on the face
        assert!(a.is_free([10.0, 7.0])); // on the right face
        assert!(a.is_free([15.0, 15.0])); // on the border
        assert!(!a.is_free([5.0, 7.0]));
        assert!(!a.is_free([15.01, 3.0]));
        assert!(!a.is_free([-0.01, 3.0]));
        assert!(!a.is_free([f32::NAN, 3.0]));
    }

    #[test]
    fn moving_into_the_inner_wall_stops_exactly_on_it() {
        let a = u();
        let (p, t) = step(&a, [5.0, 4.5], [0.0, 1.0]);
        assert_eq!(p, [5.0, 5.0]);
        assert_eq!(t, 0.5);
        // Pushing on again goes nowhere.
        let (p, t) = step(&a, p, [0.0, 1.0]);
        assert_eq!(p, [5.0, 5.0]);
        assert_eq!(t, 0.0);
        // From the top arm, moving down onto the upper face.
        let (p, t) = step(&a, [3.0, 10.3], [0.0, -1.0]);
        assert_eq!(p, [3.0, 10.0]);
        assert!(close(t, 0.3));
    }

    #[test]
    fn inexact_approach_still_lands_exactly_on_the_face() {
        let a = u();
        // 4.7 + 0.3 is not exactly 5 in floating point; the face value is set exactly.
        let (p, _) = step(&a, [5.0, 4.7], [0.0, 0.7]);
        assert_eq!(p, [5.0, 5.0]);
        let (p, _) = step(&a, [3.1, 4.9], [0.37, 0.31]);
        assert_eq!(p[1], 5.0);
        assert!(a.is_free(p));
    }

    #[test]
    fn moving_along_a_face_is_free() {
        let a = u();
        let (p, t) = step(&a, [5.0, 5.0], [1.0, 0.0]);
        assert_eq!((p, t), ([6.0, 5.0], 1.0));
        let (p, t) = step(&a, [5.0, 10.0], [-1.0, 0.0]);
        assert_eq!((p, t), ([4.0, 10.0], 1.0));
        let (p, t) = step(&a, [10.0, 6.0], [0.0, 1.0]);
        assert_eq!((p, t), ([10.0, 7.0], 1.0));
        // Leaving a face is free too.
        let (p, _) = step(&a, [5.0, 5.0], [0.5, -1.0]);
        assert_eq!(p, [5.5, 4.0]);
        // But moving into it from the face is not, and nothing slides.
        let (p, t) = step(&a, [5.0, 5.0], [1.0, 1.0]);
        assert_eq!((p, t), ([5.0, 5.0], 0.0));
    }

    #[test]
    fn diagonal_into_the_corner() {
        let a = u();
        // From outside the corner (10,5), heading straight at it.
        let (p, t) = step(&a, [10.5, 4.5], [-1.0, 1.0]);
        assert_eq!(p, [10.0, 5.0]);
        assert_eq!(t, 0.5);
        // Further into the obstacle: blocked.
        assert_eq!(step(&a, p, [-1.0, 1.0]), ([10.0, 5.0], 0.0));
        // Along either face from the corner, or away from it: free.
        assert_eq!(step(&a, p, [-1.0, 0.0]), ([9.0, 5.0], 1.0));
        assert_eq!(step(&a, p, [0.0, 1.0]), ([10.0, 6.0], 1.0));
        assert_eq!(step(&a, p, [-1.0, -1.0]), ([9.0, 4.0], 1.0));
        // A diagonal through the corner point only touches the boundary: it passes.
        assert_eq!(step(&a, [9.5, 4.5], [1.0, 1.0]), ([10.5, 5.5], 1.0));
        // Entering the right face at a slant stops on the face.
        let (p, t) = step(&a, [10.5, 7.0], [-1.0, 0.5]);
        assert_eq!(p, [10.0, 7.25]);
        assert_eq!(t, 0.5);
    }

    #[test]
    fn border_contacts() {
        let a = u();
        let (p, t) = step(&a, [14.5, 2.0], [1.0, 0.0]);
        assert_eq!((p, t), ([15.0, 2.0], 0.5));
        // Both axes would cross: the earlier one wins (y at 0.2, x at 0.5).
        let (p, t) = step(&a, [14.5, 14.8], [1.0, 1.0]);
        assert!(close(t, 0.2));
        assert_eq!(p[1], 15.0);
        assert!(close(f64::from(p[0]), 14.7));
        // A tie lands exactly in the corner.
        assert_eq!(step(&a, [14.5, 14.5], [1.0, 1.0]), ([15.0, 15.0], 0.5));
        // Lower-left border.
        assert_eq!(step(&a, [0.25, 2.0], [-1.0, -0.5]), ([0.0, 1.875], 0.25));
        // On the border: along it is free, out of it is blocked (no sliding).
        assert_eq!(step(&a, [15.0, 2.0], [0.0, 1.0]), ([15.0, 3.0], 1.0));
        assert_eq!(step(&a, [15.0, 2.0], [1.0, 1.0]), ([15.0, 2.0], 0.0));
        // A move that ends exactly on a face lands on it exactly (contact at t = 1).
        assert_eq!(step(&a, [10.5, 4.0], [-1.0, 1.0]), ([9.5, 5.0], 1.0));
    }

    #[test]
    fn obstacle_before_border() {
        let a = Arena::new(Rect::new([0.0, 0.0], [10.0, 10.0]), vec![Rect::new([2.0, 2.0], [3.0, 3.0])]);
        // Heading right at y=2.5 from x=1.5 by 2: obstacle face at x=2 (t=0.25).
        assert_eq!(step(&a, [1.5, 2.5], [2.0, 0.0]), ([2.0, 2.5], 0.25));
        // Heading left from x=3.5: face x=3 (t=0.25), border far away.
        assert_eq!(step(&a, [3.5, 2.5], [-2.0, 0.0]), ([3.0, 2.5], 0.25));
    }

    #[test]
    fn linked_bodies_stop_together_and_keep_their_offset() {
        let a = u();
        // The second body hits the inner wall first (t=0.4); the first stops 0.4 below it.
        let mut b = [[5.0, 4.2], [5.0, 4.6]];
        let t = a.move_bodies(&mut b, [0.0, 1.0]);
        assert!(close(t, 0.4));
        assert_eq!(b[1], [5.0, 5.0]);
        assert!(close(f64::from(b[1][1] - b[0][1]), 0.4));
        assert_eq!(b[0][0], 5.0);
    }

    #[test]
    fn random_walk_never_leaves_free_space() {
        let a = u();
        let mut rng = crate::rng::rng(7, 0);
        let mut p = [2.5, 2.5];
        for i in 0..50_000 {
            // Bias the walk towards the obstacle so contacts are frequent.
            let d = [rng.random_range(-1.0..1.0f32), rng.random_range(-1.0..1.0f32)];
            let d = if i % 3 == 0 { [d[0] - 0.5, d[1] + 0.5] } else { d };
            let (q, t) = step(&a, p, d);
            assert!((0.0..=1.0).contains(&t));
            assert!(a.is_free(q), "step {i}: {p:?} + {d:?} -> {q:?}");
            assert!(q[0] <= 15.0 && q[1] <= 15.0 && q[0] >= 0.0 && q[1] >= 0.0);
            p = q;
        }
    }

    #[test]
    fn visibility() {
        let a = u();
        assert!(a.visible([2.5, 2.5], [12.5, 2.5]));
        assert!(!a.visible([2.5, 2.5], [2.5, 12.5]));
        assert!(a.visible([2.0, 5.0], [8.0, 5.0])); // along the lower face
        assert!(a.visible([10.0, 5.0], [10.0, 10.0])); // along the right face
        assert!(a.visible([2.5, 2.5], [10.0, 5.0])); // ends at the corner
        assert!(a.visible([9.5, 4.5], [10.5, 5.5])); // grazes the corner
        assert!(!a.visible([0.0, 5.0], [10.0, 10.0])); // the obstacle's diagonal
        assert!(!a.visible([2.5, 2.5], [12.5, 12.5]));
    }

    #[test]
    fn shortest_paths_in_the_u() {
        let a = u();
        let path = |p: Point, q: Point| f64::from(a.shortest_path(p, q));
        // Visible: straight line.
        assert!(close(path([2.5, 2.5], [12.5, 4.5]), 104f64.sqrt()));
        assert_eq!(path([2.5, 2.5], [2.5, 2.5]), 0.0);
        // (12.5,7.5) is hidden behind the corner (10,5): the line crosses x=10 at y=6.25.
        let leg = 62.5f64.sqrt(); // |(2.5,2.5)-(10,5)|
        assert!(close(path([2.5, 2.5], [12.5, 7.5]), leg + 12.5f64.sqrt()));
        // Around one corner: (2.5,2.5) → (10,5) → (12.5,12.5).
        assert!(close(path([2.5, 2.5], [12.5, 12.5]), 2.0 * leg));
        // Around both corners: |(2.5,2.5)-(10,5)| + 5 + |(10,10)-(2.5,12.5)|.
        let around = 2.0 * leg + 5.0;
        assert!(close(path([2.5, 2.5], [2.5, 12.5]), around));
        assert!(close(path([2.5, 12.5], [2.5, 2.5]), around));
        // From a point on the lower face to the one above it on the upper face.
        assert!(close(path([5.0, 5.0], [5.0, 10.0]), 15.0));
        // Not free → infinity.
        assert_eq!(path([5.0, 7.0], [2.5, 2.5]), f64::INFINITY);
        assert_eq!(path([2.5, 2.5], [16.0, 2.5]), f64::INFINITY);
    }

    #[test]
    fn shortest_path_through_two_walls() {
        // Wall A rises from the floor to y=7 at x∈[3,4]; wall B hangs from the ceiling down
        // to y=3 at x∈[6,7]. (1,1)→(9,9) goes over A and under B:
        // (1,1)→(3,7)→(4,7)→(6,3)→(7,3)→(9,9) = √40 + 1 + √20 + 1 + √40.
        let a = Arena::new(
            Rect::new([0.0, 0.0], [10.0, 10.0]),
            vec![Rect::new([3.0, 0.0], [4.0, 7.0]), Rect::new([6.0, 3.0], [7.0, 10.0])],
        );
        let expected = 2.0 * 40f64.sqrt() + 20f64.sqrt() + 2.0;
        assert!(close(f64::from(a.shortest_path([1.0, 1.0], [9.0, 9.0])), expected));
        // Only corners strictly inside the border are graph nodes.
        assert_eq!(a.nodes.len(), 4);
    }

    #[test]
    fn a_full_height_wall_disconnects() {
        // All four corners of the wall are on the border, so there is no way round.
        let a = Arena::new(Rect::new([0.0, 0.0], [10.0, 10.0]), vec![Rect::new([4.0, 0.0], [6.0, 10.0])]);
        assert_eq!(a.shortest_path([1.0, 1.0], [9.0, 1.0]), f32::INFINITY);
        assert_eq!(a.shortest_path([1.0, 1.0], [4.0, 9.0]), 3.0f32.hypot(8.0));
    }

    #[test]
    fn samples_are_free_and_cover_the_u() {
        let a = u();
        let mut rng = crate::rng::rng(3, 1);
        let (mut upper, mut right) = (0, 0);
        let n = 20_000;
        for _ in 0..n {
            let p = a.sample_free(&mut rng);
            assert!(a.is_free(p));
            assert!(!a.obstacles()[0].contains_open(p));
            upper += usize::from(p[1] > 10.0);
            right += usize::from(p[0] > 10.0);
        }
        // Uniform over 175 units of free area: the upper arm (y > 10) and the right strip
        // (x > 10) each hold 15·5 = 75 of them.
        let frac = |k: usize| k as f64 / n as f64;
        assert!((frac(upper) - 75.0 / 175.0).abs() < 0.02);
        assert!((frac(right) - 75.0 / 175.0).abs() < 0.02);
    }
}
