//! Maze layouts for the MuJoCo maze envs: cells as data, their continuous geometry, the MJCF
//! walls, start/goal sampling in free space, the ground-truth distance oracle and the
//! difficulty levels of the paper's multi-level evaluation (Fig. 5).
//!
//! Coordinates follow the authors (HIRO): with `(i0, j0)` the start cell and `s` the scale, cell
//! `(i, j)` (row `i`, column `j` of the layout) is the square of side `s` centred at
//! `((j − j0)·s, (i − i0)·s)`. So the start cell is centred at the origin, and row `i` of the
//! text lies at `y = (i − i0)·s`: the text is the maze drawn with `y` pointing down.
//!
//! Geometry. Free space is the union of the free cells' squares; walls are the wall cells'
//! squares (closed sets, as in [`geometry`](crate::geometry): a point on a wall face is free).
//! For the planar computations the wall cells are merged into maximal horizontal runs plus
//! vertical runs of two or more cells, so that no two wall rectangles merely share a face (a
//! path along such a seam would pass between two wall cells). The oracle is exact: the length
//! of the shortest path in free space, from the visibility graph over wall corners (a lattice
//! BFS would only approximate it).
use std::fmt::Write as _;

use crate::error::{Error, Result};
use crate::geometry::{Arena, DistanceOracle, Point, Rect};
use crate::rng::Rng;

/// The U-maze of PointMaze and AntMaze (`1` wall, `0` free, `r` start): the start is the
/// upper-left arm's end, the far end of the U is two rows below it.
pub const U_MAZE: [&str; 5] = ["11111", "1r001", "11101", "10001", "11111"];

/// Our complex maze (the paper's 56×56 Complex AntMaze does not publish its layout): 7×7
/// interior cells, at scale 8 a 56×56 interior. It is a 4×4 grid of rooms (the odd cells)
/// joined by passages, with one loop (two corridors between the middle and the right side) and
/// three dead ends, the start among them; the farthest free cell from the start is 18 cells
/// away, in the dead-end pocket at row 3, column 5.
pub const COMPLEX_MAZE: [&str; 9] = [
    "111111111",
    "1r1000001",
    "101011101",
    "101010001",
    "101011101",
    "100000101",
    "111110101",
    "100000001",
    "111111111",
];

/// Scale of the complex maze (cell side).
pub const COMPLEX_SCALE: f32 = 8.0;

/// Number of difficulty levels of the multi-level evaluation.
pub const LEVELS: u8 = 6;

/// A layout cell `(row, column)`.
pub type Cell = (usize, usize);

/// A rectangular grid of wall and free cells with one start cell and optional test-goal cells.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Layout {
    rows: usize,
    cols: usize,
    wall: Vec<bool>,
    start: Cell,
    goals: Vec<Cell>,
}

impl Layout {
    /// Parse rows of `1` (wall), `0` (free), `r` (the start, free) and `g` (a test goal, free):
    /// rectangular, exactly one start, and every free cell reachable from the start (through
    /// free cells sharing a side), so that no train or test goal is unreachable. Errors name
    /// the row and column (from 0, row 0 at the top of the text).
    pub fn parse(rows: &[&str]) -> Result<Self> {
        let bad = |msg: String| Error::input(format!("maze layout: {msg}"));
        let cols = rows.first().map_or(0, |r| r.chars().count());
        if rows.is_empty() || cols == 0 {
            return Err(bad("is empty".into()));
        }
        let mut wall = Vec::with_capacity(rows.len() * cols);
        let (mut starts, mut goals) = (Vec::new(), Vec::new());
        for (i, row) in rows.iter().enumerate() {
            let n = row.chars().count();
            if n != cols {
                return Err(bad(format!("row {i} has {n} cells, row 0 has {cols}: a layout is rectangular")));
            }
            for (j, c) in row.chars().enumerate() {
                match c {
                    '1' => wall.push(true),
                    '0' => wall.push(false),
                    'r' | 'g' => {
                        wall.push(false);
                        if c == 'r' { &mut starts } else { &mut goals }.push((i, j));
                    }
                    _ => {
                        return Err(bad(format!(
                            "cell (row {i}, column {j}) is `{c}`; cells are 1, 0, r or g"
                        )));
                    }
                }
            }
        }
        let start = match starts[..] {
            [start] => start,
            _ => {
                let at: Vec<String> = starts.iter().map(|(i, j)| format!("(row {i}, column {j})")).collect();
                return Err(bad(format!(
                    "needs exactly one start `r`, found {}{}",
                    starts.len(),
                    if at.is_empty() { String::new() } else { format!(" at {}", at.join(", ")) }
                )));
            }
        };
        let layout = Layout { rows: rows.len(), cols, wall, start, goals };
        let reached = layout.reachable();
        if let Some((i, j)) = layout.free_cells().find(|c| !reached[c.0 * cols + c.1]) {
            let what = if layout.goals.contains(&(i, j)) { "the test goal `g`" } else { "free" };
            return Err(bad(format!(
                "cell (row {i}, column {j}) is {what} but not reachable from the start at (row {}, column {}): connect it or make it a wall",
                start.0, start.1
            )));
        }
        Ok(layout)
    }

    /// Which cells the start reaches through free cells sharing a side, row-major.
    fn reachable(&self) -> Vec<bool> {
        let mut seen = vec![false; self.rows * self.cols];
        let mut stack = vec![self.start];
        seen[self.start.0 * self.cols + self.start.1] = true;
        while let Some((i, j)) = stack.pop() {
            let next = [(i.wrapping_sub(1), j), (i + 1, j), (i, j.wrapping_sub(1)), (i, j + 1)];
            for c in next {
                if !self.is_wall(c) && !seen[c.0 * self.cols + c.1] {
                    seen[c.0 * self.cols + c.1] = true;
                    stack.push(c);
                }
            }
        }
        seen
    }

    /// The test-goal cells (`g`), row-major; empty where the layout names none.
    pub fn goals(&self) -> &[Cell] {
        &self.goals
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// The start cell.
    pub fn start(&self) -> Cell {
        self.start
    }

    /// Whether `(i, j)` is a wall (cells outside the grid are walls).
    pub fn is_wall(&self, (i, j): Cell) -> bool {
        i >= self.rows || j >= self.cols || self.wall[i * self.cols + j]
    }

    /// All cells, row-major.
    pub fn cells(&self) -> impl Iterator<Item = Cell> + '_ {
        (0..self.rows).flat_map(move |i| (0..self.cols).map(move |j| (i, j)))
    }

    /// The free cells, row-major.
    pub fn free_cells(&self) -> impl Iterator<Item = Cell> + '_ {
        self.cells().filter(|&c| !self.is_wall(c))
    }

    /// The wall cells, row-major.
    pub fn wall_cells(&self) -> impl Iterator<Item = Cell> + '_ {
        self.cells().filter(|&c| self.is_wall(c))
    }
}

/// A layout at a scale: its continuous geometry and exact shortest-path oracle.
///
/// As a [`DistanceOracle`] it takes goal-space points `(x, y)` and returns the length of the
/// shortest path between them through free space, in maze units (`f32::INFINITY` for points in
/// a wall, outside the maze or not 2-vectors).
#[derive(Clone, Debug)]
pub struct Maze {
    layout: Layout,
    scale: f32,
    /// Free space with no clearance: the oracle's geometry.
    arena: Arena,
    /// Start cell → farthest free cell centre, the top of the difficulty scale.
    max_distance: f32,
    farthest: Point,
    /// The test goal: the farthest `g` cell's centre, else [`Maze::farthest_cell_center`].
    test_goal: Point,
}

/// The continuous geometry of a layout at a scale.
#[derive(Clone, Copy)]
struct Geometry<'a> {
    layout: &'a Layout,
    scale: f32,
}

impl Geometry<'_> {
    fn cell_center(self, (i, j): Cell) -> Point {
        let (i0, j0) = self.layout.start;
        [(j as f32 - j0 as f32) * self.scale, (i as f32 - i0 as f32) * self.scale]
    }

    fn cell_rect(self, cell: Cell) -> Rect {
        let [x, y] = self.cell_center(cell);
        let h = 0.5 * self.scale;
        Rect::new([x - h, y - h], [x + h, y + h])
    }

    fn bounds(self) -> Rect {
        let l = self.layout;
        Rect::new(self.cell_rect((0, 0)).min, self.cell_rect((l.rows - 1, l.cols - 1)).max)
    }

    /// The wall runs, grown by `clearance`: horizontal runs of any length and vertical runs of
    /// two or more cells, so every face shared by two wall cells lies inside some run.
    fn space(self, clearance: f32) -> Arena {
        let l = self.layout;
        let run = |a: Cell, b: Cell| {
            let (lo, hi) = (self.cell_rect(a).min, self.cell_rect(b).max);
            Rect::new([lo[0] - clearance, lo[1] - clearance], [hi[0] + clearance, hi[1] + clearance])
        };
        let mut walls = Vec::new();
        for i in 0..l.rows {
            let mut j = 0;
            while j < l.cols {
                let len = (j..l.cols).take_while(|&k| l.is_wall((i, k))).count();
                if len > 0 {
                    walls.push(run((i, j), (i, j + len - 1)));
                }
                j += len.max(1);
            }
        }
        for j in 0..l.cols {
            let mut i = 0;
            while i < l.rows {
                let len = (i..l.rows).take_while(|&k| l.is_wall((k, j))).count();
                if len > 1 {
                    walls.push(run((i, j), (i + len - 1, j)));
                }
                i += len.max(1);
            }
        }
        Arena::new(self.bounds(), walls)
    }
}

impl Maze {
    /// The maze of `layout` with cells of side `scale` (> 0).
    pub fn new(layout: Layout, scale: f32) -> Self {
        assert!(scale.is_finite() && scale > 0.0, "maze scale must be positive, got {scale}");
        let g = Geometry { layout: &layout, scale };
        let arena = g.space(0.0);
        let origin = g.cell_center(layout.start);
        let farthest_of = |cells: &mut dyn Iterator<Item = Cell>| {
            cells
                .map(|c| g.cell_center(c))
                .map(|p| (p, arena.shortest_path(origin, p)))
                .fold((origin, 0.0), |best, (p, d)| if d.is_finite() && d > best.1 { (p, d) } else { best })
        };
        let (farthest, max_distance) = farthest_of(&mut layout.free_cells());
        let test_goal =
            if layout.goals.is_empty() { farthest } else { farthest_of(&mut layout.goals.iter().copied()).0 };
        Maze { layout, scale, arena, max_distance, farthest, test_goal }
    }

    fn geometry(&self) -> Geometry<'_> {
        Geometry { layout: &self.layout, scale: self.scale }
    }

    /// The U-maze ([`U_MAZE`]) at `scale`: 4 for PointMaze/AntMaze (12×12 interior), 8 for the
    /// large AntMaze (24×24).
    pub fn u_maze(scale: f32) -> Self {
        Self::new(Layout::parse(&U_MAZE).expect("U_MAZE is a valid layout"), scale)
    }

    /// The complex maze ([`COMPLEX_MAZE`] at [`COMPLEX_SCALE`], 56×56 interior).
    pub fn complex() -> Self {
        Self::new(Layout::parse(&COMPLEX_MAZE).expect("COMPLEX_MAZE is a valid layout"), COMPLEX_SCALE)
    }

    /// The layout.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The cell side.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// The centre of cell `(i, j)`.
    pub fn cell_center(&self, cell: Cell) -> Point {
        self.geometry().cell_center(cell)
    }

    /// The square of cell `(i, j)`.
    pub fn cell_rect(&self, cell: Cell) -> Rect {
        self.geometry().cell_rect(cell)
    }

    /// The box of the whole layout, outer walls included.
    pub fn bounds(&self) -> Rect {
        self.geometry().bounds()
    }

    /// Free space shrunk by `clearance` (`0 ≤ clearance < scale / 2`): where a body whose
    /// footprint reaches `clearance` from its centre (in x and in y) can put its centre without
    /// overlapping a wall. Walls grow by `clearance` in x and y, a square (conservative) stand-in
    /// for a round body's footprint.
    pub fn free_space(&self, clearance: f32) -> Arena {
        assert!((0.0..0.5 * self.scale).contains(&clearance), "clearance {clearance} out of range");
        self.geometry().space(clearance)
    }

    /// Free space with no clearance (the oracle's geometry).
    pub fn arena(&self) -> &Arena {
        &self.arena
    }

    /// Length of the shortest free path from `a` to `b` (`f32::INFINITY` if either is not free).
    pub fn shortest_path(&self, a: Point, b: Point) -> f32 {
        self.arena.shortest_path(a, b)
    }

    /// The free cell centre farthest (by shortest path) from the start.
    pub fn farthest_cell_center(&self) -> Point {
        self.farthest
    }

    /// The test goal: the centre of the layout's `g` cell farthest from the start, or of the
    /// farthest free cell where the layout names no goal.
    pub fn test_goal(&self) -> Point {
        self.test_goal
    }

    /// Shortest-path distance from the start to [`Maze::farthest_cell_center`].
    pub fn max_distance(&self) -> f32 {
        self.max_distance
    }

    /// The difficulty level of a goal for an agent at the start (the origin), by
    /// [`difficulty_level`] of its oracle distance; `None` for goals not in free space.
    pub fn level(&self, goal: Point) -> Option<u8> {
        difficulty_level(self.shortest_path([0.0, 0.0], goal), self.max_distance)
    }

    /// A goal of difficulty `level` (1..=[`LEVELS`]), uniform over the part of `space` (e.g.
    /// [`Maze::free_space`] with the agent's clearance) at that level; `None` if 100 000 draws
    /// find none (an empty level).
    pub fn sample_level_goal(&self, level: u8, space: &Arena, rng: &mut Rng) -> Option<Point> {
        (0..100_000).map(|_| space.sample_free(rng)).find(|&g| self.level(g) == Some(level))
    }

    /// MJCF `<geom>` elements for the walls, one box per wall cell, `height` tall, standing on
    /// `z = 0`. They collide with everything (`contype` and `conaffinity` 1), whatever the
    /// defaults of the model they go into.
    pub fn walls_mjcf(&self, height: f32) -> String {
        let mut xml = String::new();
        let (h, z) = (0.5 * self.scale, 0.5 * height);
        for (i, j) in self.layout.wall_cells() {
            let [x, y] = self.cell_center((i, j));
            writeln!(
                xml,
                r#"<geom name="wall_{i}_{j}" type="box" pos="{x} {y} {z}" size="{h} {h} {z}" contype="1" conaffinity="1" condim="3" rgba="0.45 0.45 0.5 1"/>"#
            )
            .expect("writing to a String cannot fail");
        }
        xml
    }
}

impl DistanceOracle for Maze {
    fn distance(&self, from: &[f32], to: &[f32]) -> f32 {
        match (<[f32; 2]>::try_from(from), <[f32; 2]>::try_from(to)) {
            (Ok(a), Ok(b)) => self.shortest_path(a, b),
            _ => f32::INFINITY,
        }
    }

    fn counts_steps(&self) -> bool {
        false
    }
}

/// The difficulty level (1..=[`LEVELS`]) of a goal at oracle distance `distance` when the
/// hardest goal is `max_distance` away: the distance range `[0, max_distance]` is cut into
/// [`LEVELS`] equal bins, level `k` holding `((k−1)/6, k/6]·max_distance` (distance 0 is level
/// 1, anything beyond `max_distance` level 6). `None` for a non-finite or negative distance or
/// a non-positive `max_distance`.
pub fn difficulty_level(distance: f32, max_distance: f32) -> Option<u8> {
    if !(distance.is_finite() && distance >= 0.0 && max_distance > 0.0) {
        return None;
    }
    let bin = (distance / max_distance * f32::from(LEVELS)).ceil();
    Some(bin.clamp(1.0, f32::from(LEVELS)) as u8)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::rng;

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-4
    }

    #[test]
    fn bad_layouts_are_refused_naming_the_cell() {
        let err = |rows: &[&str]| Layout::parse(rows).unwrap_err().to_string();
        assert!(err(&["111", "1r1", "11"]).contains("row 2 has 2 cells, row 0 has 3"));
        assert!(err(&["111", "1r1", "1x1"]).contains("cell (row 2, column 1) is `x`"));
        assert!(err(&["111", "101", "111"]).contains("needs exactly one start `r`, found 0"));
        assert!(err(&["1111", "1rr1", "1111"]).contains("found 2 at (row 1, column 1), (row 1, column 2)"));
        // A free pocket and a goal cut off from the start.
        let e = err(&["11111", "1r101", "11111"]);
        assert!(
            e.contains(
                "cell (row 1, column 3) is free but not reachable from the start at (row 1, column 1)"
            ),
            "{e}"
        );
        let e = err(&["11111", "1r1g1", "11111"]);
        assert!(e.contains("cell (row 1, column 3) is the test goal `g` but not reachable"), "{e}");
        // Diagonal neighbours do not connect (the corner between two walls is not a passage).
        let e = err(&["1111", "1r11", "1101", "1111"]);
        assert!(e.contains("(row 2, column 2)"), "{e}");
    }

    #[test]
    fn goal_cells_set_the_test_goal_else_the_farthest_cell() {
        let m = Maze::new(Layout::parse(&["11111", "1r001", "11101", "1g001", "11111"]).unwrap(), 4.0);
        assert_eq!(m.layout().goals(), [(3, 1)]);
        assert_eq!(m.test_goal(), m.cell_center((3, 1)));
        assert_eq!(m.test_goal(), Maze::u_maze(4.0).farthest_cell_center(), "the U's far end");
        // Two goals: the farther one from the start is the test goal; none: the farthest cell.
        let m = Maze::new(Layout::parse(&["11111", "1rg01", "11101", "1g001", "11111"]).unwrap(), 1.0);
        assert_eq!(m.test_goal(), m.cell_center((3, 1)));
        assert_eq!(Maze::u_maze(4.0).test_goal(), Maze::u_maze(4.0).farthest_cell_center());
    }

    /// The shortest free path by an independent method: Dijkstra over a visibility graph of the
    /// wall cells' corners, a segment being free when none of its pieces between grid lines
    /// runs through a wall cell's interior or along a seam between two wall cells.
    fn naive_shortest_path(m: &Maze, a: Point, b: Point) -> f32 {
        let (l, s) = (m.layout(), m.scale());
        let (i0, j0) = l.start();
        // Grid coordinates: column u = x/s + j0 + 0.5, row v = y/s + i0 + 0.5 (cell (i, j) is
        // [j, j+1] × [i, i+1]).
        let grid =
            |p: Point| [p[0] as f64 / s as f64 + j0 as f64 + 0.5, p[1] as f64 / s as f64 + i0 as f64 + 0.5];
        let wall = |u: f64, v: f64| u < 0.0 || v < 0.0 || l.is_wall((v.floor() as usize, u.floor() as usize));
        let on_line = |x: f64| (x - x.round()).abs() < 1e-9;
        let free_segment = |p: [f64; 2], q: [f64; 2]| {
            let mut ts = vec![0.0, 1.0];
            for k in 0..2 {
                let (lo, hi) = (p[k].min(q[k]), p[k].max(q[k]));
                for line in (lo.ceil() as i64)..=(hi.floor() as i64) {
                    if (q[k] - p[k]).abs() > 1e-12 {
                        ts.push((line as f64 - p[k]) / (q[k] - p[k]));
                    }
                }
            }
            ts.sort_by(f64::total_cmp);
            ts.windows(2).filter(|w| w[1] - w[0] > 1e-9).all(|w| {
                let t = 0.5 * (w[0] + w[1]);
                let (u, v) = (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]));
                match (on_line(u), on_line(v)) {
                    (false, false) => !wall(u, v),
                    // Along a vertical grid line: free unless both cells beside it are walls.
                    (true, false) => !(wall(u.round() - 0.5, v) && wall(u.round() + 0.5, v)),
                    (false, true) => !(wall(u, v.round() - 0.5) && wall(u, v.round() + 0.5)),
                    (true, true) => true,
                }
            })
        };
        let (ga, gb) = (grid(a), grid(b));
        if wall(ga[0], ga[1]) && !(on_line(ga[0]) || on_line(ga[1]))
            || wall(gb[0], gb[1]) && !(on_line(gb[0]) || on_line(gb[1]))
        {
            return f32::INFINITY;
        }
        let mut nodes = vec![ga, gb];
        for (i, j) in l.wall_cells() {
            for (di, dj) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                let c = [(j + dj) as f64, (i + di) as f64];
                if !nodes.contains(&c) {
                    nodes.push(c);
                }
            }
        }
        let n = nodes.len();
        let mut dist = vec![f64::INFINITY; n];
        let mut done = vec![false; n];
        dist[0] = 0.0;
        for _ in 0..n {
            let Some(k) = (0..n)
                .filter(|&k| !done[k] && dist[k].is_finite())
                .min_by(|&x, &y| dist[x].total_cmp(&dist[y]))
            else {
                break;
            };
            done[k] = true;
            for t in 0..n {
                if !done[t] && free_segment(nodes[k], nodes[t]) {
                    let d = dist[k]
                        + ((nodes[k][0] - nodes[t][0]).powi(2) + (nodes[k][1] - nodes[t][1]).powi(2)).sqrt();
                    dist[t] = dist[t].min(d);
                }
            }
        }
        (dist[1] * s as f64) as f32
    }

    #[test]
    fn the_oracle_on_user_layouts_equals_an_independent_shortest_path() {
        // A loop around a central block, two dead ends, a goal cell; and the complex maze.
        let looped = ["1111111", "1r00001", "1011101", "1010001", "1000101", "111g111", "1111111"];
        for (m, label) in [
            (Maze::new(Layout::parse(&looped).unwrap(), 2.0), "loop"),
            (Maze::complex(), "complex"),
            (Maze::u_maze(4.0), "u"),
        ] {
            let centers: Vec<Point> = m.layout().free_cells().map(|c| m.cell_center(c)).collect();
            let mut r = rng(7, 0);
            let space = m.free_space(0.0);
            let mut points = centers.clone();
            points.extend((0..6).map(|_| space.sample_free(&mut r)));
            for (k, &a) in points.iter().enumerate() {
                for &b in &points[k + 1..] {
                    let (got, want) = (m.shortest_path(a, b), naive_shortest_path(&m, a, b));
                    assert!(
                        (got - want).abs() <= 1e-3 * want.max(1.0),
                        "{label}: {a:?} → {b:?}: oracle {got}, naive {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn layouts_parse_and_reject() {
        let u = Layout::parse(&U_MAZE).unwrap();
        assert_eq!((u.rows(), u.cols(), u.start()), (5, 5, (1, 1)));
        assert_eq!(u.free_cells().count(), 7);
        assert_eq!(u.wall_cells().count(), 18);
        assert!(u.is_wall((0, 0)) && !u.is_wall((3, 1)) && u.is_wall((9, 9)));
        for bad in [&["11", "1"][..], &["11", "11"], &["1r", "r1"], &["1x", "r1"], &[]] {
            assert!(matches!(Layout::parse(bad), Err(Error::Input(_))), "{bad:?}");
        }
    }

    #[test]
    fn hiro_coordinates() {
        let m = Maze::u_maze(4.0);
        assert_eq!(m.cell_center((1, 1)), [0.0, 0.0]);
        assert_eq!(m.cell_center((1, 3)), [8.0, 0.0]);
        assert_eq!(m.cell_center((3, 1)), [0.0, 8.0]);
        assert_eq!(m.bounds(), Rect::new([-6.0, -6.0], [14.0, 14.0]));
        // The interior (free cells' bounding box) is 12×12.
        let a = m.arena();
        assert!(a.is_free([-2.0, -2.0]) && a.is_free([10.0, 10.0]) && a.is_free([-2.0, 10.0]));
        assert!(!a.is_free([-2.1, 0.0]) && !a.is_free([10.1, 0.0]) && !a.is_free([0.0, 4.0]));
        assert!(!a.is_free([0.0, 0.0 - 2.5]));
        assert_eq!(Maze::u_maze(8.0).cell_center((3, 1)), [0.0, 16.0]);
    }

    #[test]
    fn seams_between_wall_cells_are_not_free() {
        let m = Maze::u_maze(4.0);
        let a = m.arena();
        // Between the inner wall cells (2,1) and (2,2), and between outer cells (1,0) and (2,0).
        assert!(!a.is_free([2.0, 4.0]));
        assert!(!a.is_free([-4.0, 2.0]));
        // A path along the seam x = 2 from below the inner wall to above it does not exist: the
        // way round is the U.
        assert!(m.shortest_path([2.0, 2.0], [2.0, 6.0]) > 10.0);
        let c = Maze::complex();
        for (i, j) in c.layout().wall_cells() {
            for (di, dj) in [(0usize, 1usize), (1, 0)] {
                if i + di < 9 && j + dj < 9 && c.layout().is_wall((i + di, j + dj)) {
                    let [x0, y0] = c.cell_center((i, j));
                    let [x1, y1] = c.cell_center((i + di, j + dj));
                    let mid = [0.5 * (x0 + x1), 0.5 * (y0 + y1)];
                    assert!(!c.arena().is_free(mid), "seam at {mid:?}");
                }
            }
        }
    }

    #[test]
    fn oracle_agrees_with_hand_counted_u_maze_distances() {
        let m = Maze::u_maze(4.0);
        let d = |a: Point, b: Point| m.distance(&a, &b);
        assert_eq!(d([0.0, 0.0], [0.0, 0.0]), 0.0);
        // Along the first corridor: straight.
        assert!(close(d([0.0, 0.0], [8.0, 0.0]), 8.0));
        // Into the right arm: around the inner wall's corner (6, 2).
        let leg = 40f32.sqrt(); // |(0,0)−(6,2)|
        assert!(close(d([0.0, 0.0], [8.0, 8.0]), 2.0 * leg));
        // The test pair (0,0) → (0,8): corners (6,2) and (6,6).
        assert!(close(d([0.0, 0.0], [0.0, 8.0]), 2.0 * leg + 4.0));
        assert!(close(d([0.0, 8.0], [0.0, 0.0]), 2.0 * leg + 4.0));
        // Inner-wall faces: (0,2) to (0,6) is 2·|(0,2)−(6,2)| + 4 = 16.
        assert!(close(d([0.0, 2.0], [0.0, 6.0]), 16.0));
        // Walls, outside, malformed: infinity.
        assert_eq!(d([0.0, 4.0], [0.0, 0.0]), f32::INFINITY);
        assert_eq!(d([0.0, 0.0], [20.0, 0.0]), f32::INFINITY);
        assert_eq!(m.distance(&[0.0], &[0.0, 0.0]), f32::INFINITY);
        // The far end of the U is the farthest cell and the top of the level scale.
        assert_eq!(m.farthest_cell_center(), [0.0, 8.0]);
        assert!(close(m.max_distance(), 2.0 * leg + 4.0));
        assert_eq!(Maze::u_maze(8.0).farthest_cell_center(), [0.0, 16.0]);
        assert!(close(Maze::u_maze(8.0).max_distance(), 2.0 * (160f32).sqrt() + 8.0));
    }

    #[test]
    fn oracle_is_monotone_along_the_u() {
        let m = Maze::u_maze(4.0);
        // Hugging the inner wall, (0,2) → (6,2) → (6,6) → (0,6): the geodesic from the origin to
        // each of these points is known in closed form and grows along the way.
        let mut last = -1.0;
        for k in 0..=180 {
            let s = k as f32 * 0.1;
            let (p, exact) = if s <= 6.0 {
                ([s, 2.0], s.hypot(2.0))
            } else if s <= 10.0 {
                ([6.0, s - 4.0], 40f32.sqrt() + (s - 6.0))
            } else {
                ([16.0 - s, 6.0], 40f32.sqrt() + 4.0 + (s - 10.0))
            };
            let d = m.shortest_path([0.0, 0.0], p);
            assert!(close(d, exact), "distance to {p:?} is {d}, expected {exact}");
            assert!(d > last, "distance to {p:?} is {d}, not above {last}");
            last = d;
        }
        // Symmetric and obeying the triangle inequality on random free points.
        let mut r = rng(4, 0);
        for _ in 0..200 {
            let (a, b, c) =
                (m.arena().sample_free(&mut r), m.arena().sample_free(&mut r), m.arena().sample_free(&mut r));
            let (ab, ba) = (m.shortest_path(a, b), m.shortest_path(b, a));
            assert!((ab - ba).abs() < 1e-3);
            assert!(ab <= m.shortest_path(a, c) + m.shortest_path(c, b) + 1e-3);
        }
    }

    #[test]
    fn clearance_keeps_samples_away_from_walls() {
        for (m, c) in [(Maze::u_maze(4.0), 0.51), (Maze::complex(), 1.0)] {
            let space = m.free_space(c);
            let walls: Vec<Rect> = m.layout().wall_cells().map(|w| m.cell_rect(w)).collect();
            let mut r = rng(8, 1);
            for _ in 0..2000 {
                let p = space.sample_free(&mut r);
                for w in &walls {
                    let dx = (w.min[0] - p[0]).max(p[0] - w.max[0]);
                    let dy = (w.min[1] - p[1]).max(p[1] - w.max[1]);
                    assert!(dx.max(dy) >= c - 1e-5, "{p:?} is within {c} of wall {w:?}");
                }
                assert!(m.arena().is_free(p));
            }
        }
    }

    #[test]
    fn samples_cover_every_free_cell_uniformly() {
        let m = Maze::u_maze(4.0);
        let space = m.free_space(0.5);
        let mut r = rng(2, 0);
        let n = 14_000;
        let mut counts = std::collections::HashMap::new();
        for _ in 0..n {
            let [x, y] = space.sample_free(&mut r);
            let cell = (((y / 4.0).round() + 1.0) as usize, ((x / 4.0).round() + 1.0) as usize);
            *counts.entry(cell).or_insert(0usize) += 1;
        }
        assert_eq!(counts.len(), 7);
        // Corner cells lose less area to the clearance band than corridor cells, so allow ±30%.
        for (cell, k) in counts {
            assert!((k as f64 - 2000.0).abs() < 600.0, "cell {cell:?} drew {k}");
        }
    }

    #[test]
    fn complex_maze_is_one_connected_multi_corridor_maze() {
        let m = Maze::complex();
        let l = m.layout();
        assert_eq!(l.free_cells().count(), 32);
        // 56×56 interior: the free cells span 7 cells of side 8.
        assert_eq!(m.bounds(), Rect::new([-12.0, -12.0], [60.0, 60.0]));
        for c in l.free_cells() {
            assert!(m.shortest_path([0.0, 0.0], m.cell_center(c)).is_finite(), "{c:?} unreachable");
        }
        let neighbours = |(i, j): Cell| {
            [(i + 1, j), (i.wrapping_sub(1), j), (i, j + 1), (i, j.wrapping_sub(1))]
                .into_iter()
                .filter(|&n| !l.is_wall(n))
                .count()
        };
        let dead_ends = l.free_cells().filter(|&c| neighbours(c) == 1).count();
        assert_eq!(dead_ends, 3);
        // One loop: free-cell adjacencies = cells − 1 + 1.
        let edges: usize = l.free_cells().map(neighbours).sum::<usize>() / 2;
        assert_eq!(edges, 32);
        assert_eq!(m.farthest_cell_center(), m.cell_center((3, 5)));
        assert!(m.max_distance() > 100.0);
    }

    #[test]
    fn difficulty_levels() {
        assert_eq!(difficulty_level(0.0, 12.0), Some(1));
        assert_eq!(difficulty_level(2.0, 12.0), Some(1));
        assert_eq!(difficulty_level(2.01, 12.0), Some(2));
        assert_eq!(difficulty_level(6.0, 12.0), Some(3));
        assert_eq!(difficulty_level(11.99, 12.0), Some(6));
        assert_eq!(difficulty_level(12.0, 12.0), Some(6));
        assert_eq!(difficulty_level(30.0, 12.0), Some(6));
        assert_eq!(difficulty_level(f32::INFINITY, 12.0), None);
        assert_eq!(difficulty_level(-1.0, 12.0), None);
        assert_eq!(difficulty_level(1.0, 0.0), None);
        let m = Maze::u_maze(4.0);
        assert_eq!(m.level([0.0, 0.0]), Some(1));
        assert_eq!(m.level([8.0, 0.0]), Some(3)); // 8 / 16.65 · 6 = 2.88
        assert_eq!(m.level([0.0, 8.0]), Some(6));
        assert_eq!(m.level([0.0, 4.0]), None);
        let space = m.free_space(0.5);
        let mut r = rng(1, 0);
        for level in 1..=LEVELS {
            let g = m.sample_level_goal(level, &space, &mut r).unwrap();
            assert_eq!(m.level(g), Some(level));
            assert!(space.is_free(g));
        }
    }
}
