//! Grid worlds: a point agent on the free cells of a rectangular layout of walls.
//!
//! [`GridWorld`] is the env for any layout; `fourroom` ([`FourRoom`](super::fourroom::FourRoom))
//! and `grid-open` ([`GridWorld::open`]) are registered instances. Observations and goals are
//! one-hot vectors over all cells, walls included (index `row·cols + col`, row 0 at the top).
//! Four actions move one cell (0 up, 1 down, 2 left, 3 right); a move into a wall, or off the
//! grid, leaves the agent in place. Success means being on the goal cell (δ = 0). The goal
//! distance is the Euclidean distance between the decoded cells, so dense rewards are
//! informative; the oracle ([`GridOracle`]) gives BFS step counts.
use std::collections::VecDeque;

use rand::Rng as _;

use super::{
    Action, ActionSpace, BoxSpace, DistanceOracle, EnvConfig, EnvSpec, GoalEnv, GoalMetric, Mode,
    Observation, Step,
};
use crate::error::{Error, Result};
use crate::rng::Rng;

/// A grid cell `(row, col)`.
pub type Cell = (usize, usize);

/// Number of actions of every grid world.
pub const ACTIONS: usize = 4;

/// The `grid-open` layout: a 7×7 room (49 free cells) inside a wall border, 9×9 in all.
pub const OPEN_LAYOUT: [&str; 9] = [
    "#########",
    "#.......#",
    "#.......#",
    "#.......#",
    "#.......#",
    "#.......#",
    "#.......#",
    "#.......#",
    "#########",
];

/// Episode length of `grid-open` in both modes.
pub const OPEN_HORIZON: u32 = 30;

/// A grid of walls and free cells, parsed from rows of `#` (wall) and `.` (free).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GridLayout {
    rows: usize,
    cols: usize,
    /// `free[row·cols + col]`: whether the cell is free.
    free: Vec<bool>,
}

impl GridLayout {
    /// Parse `layout`, row 0 first.
    ///
    /// Panics unless the rows are non-empty, all the same length and made only of `#` and `.`
    /// (layouts are fixed env data, so a bad one is a programming error).
    pub fn parse(layout: &[&str]) -> Self {
        let cols = layout.first().map_or(0, |r| r.len());
        assert!(cols > 0, "grid layout has no cells");
        let mut free = Vec::with_capacity(layout.len() * cols);
        for (r, row) in layout.iter().enumerate() {
            assert_eq!(row.len(), cols, "grid layout row {r} has {} cells, row 0 has {cols}", row.len());
            for (c, b) in row.bytes().enumerate() {
                free.push(match b {
                    b'.' => true,
                    b'#' => false,
                    _ => panic!("grid layout cell ({r}, {c}) is {:?}, not `#` or `.`", char::from(b)),
                });
            }
        }
        GridLayout { rows: layout.len(), cols, free }
    }

    /// Height, walls included.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Width, walls included.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Number of cells, walls included: the length of the one-hot vectors.
    pub fn cells(&self) -> usize {
        self.rows * self.cols
    }

    /// Whether `(row, col)` is a free cell (false outside the grid).
    pub fn is_free(&self, (row, col): Cell) -> bool {
        row < self.rows && col < self.cols && self.free[row * self.cols + col]
    }

    /// The free cells, in row-major order.
    pub fn free_cells(&self) -> Vec<Cell> {
        (0..self.rows)
            .flat_map(|r| (0..self.cols).map(move |c| (r, c)))
            .filter(|&c| self.is_free(c))
            .collect()
    }

    /// The one-hot vector of cell `(row, col)`. Panics outside the grid.
    pub fn one_hot(&self, (row, col): Cell) -> Vec<f32> {
        let (rows, cols) = (self.rows, self.cols);
        assert!(row < rows && col < cols, "cell ({row}, {col}) is outside the {rows}×{cols} grid");
        let mut v = vec![0.0; self.cells()];
        v[row * cols + col] = 1.0;
        v
    }

    /// The cell a one-hot vector encodes: `Some` when `v` has one entry per cell of which
    /// exactly one is ≥ 0.5 (tolerating small noise around 0 and 1). Wall cells decode too.
    pub fn cell_of(&self, v: &[f32]) -> Option<Cell> {
        if v.len() != self.cells() {
            return None;
        }
        let mut hot = v.iter().enumerate().filter(|(_, x)| **x >= 0.5);
        match (hot.next(), hot.next()) {
            (Some((i, _)), None) => Some((i / self.cols, i % self.cols)),
            _ => None,
        }
    }

    /// Euclidean distance between the cells `a` and `b` encode (in cells); vectors that do not
    /// decode fall back to the Euclidean distance between the raw vectors.
    pub fn cell_distance(&self, a: &[f32], b: &[f32]) -> f32 {
        match (self.cell_of(a), self.cell_of(b)) {
            (Some((ra, ca)), Some((rb, cb))) => (ra as f32 - rb as f32).hypot(ca as f32 - cb as f32),
            _ => super::euclidean(a, b),
        }
    }

    /// The dynamics: the cell reached from `cell` with `action` (0 up, 1 down, 2 left,
    /// 3 right); the same cell when the move hits a wall or leaves the grid. Panics on an
    /// action ≥ 4.
    pub fn next_cell(&self, cell: Cell, action: usize) -> Cell {
        let (r, c) = cell;
        // Saturating keeps moves off the top or left edge in place (row 0 and column 0 move
        // onto themselves); moves off the other edges land outside, which is not free.
        let next = match action {
            0 => (r.saturating_sub(1), c),
            1 => (r + 1, c),
            2 => (r, c.saturating_sub(1)),
            3 => (r, c + 1),
            _ => panic!("grid worlds have {ACTIONS} actions, got action {action}"),
        };
        if self.is_free(next) { next } else { cell }
    }
}

/// Ground truth for a grid world: the number of steps between two cells (BFS over free cells),
/// with goals given as one-hot vectors. All pairs are tabulated at construction.
#[derive(Clone, Debug)]
pub struct GridOracle {
    layout: GridLayout,
    free: Vec<Cell>,
    /// `index[row·cols + col]`: position of the cell in `free`, if it is free.
    index: Vec<Option<usize>>,
    /// `steps[i·n + j]`: BFS distance from `free[i]` to `free[j]` (`u32::MAX` if unreachable).
    steps: Vec<u32>,
}

impl GridOracle {
    /// Tabulate the all-pairs BFS distances of `layout`.
    pub fn new(layout: GridLayout) -> Self {
        let free = layout.free_cells();
        let cols = layout.cols();
        let mut index = vec![None; layout.cells()];
        for (i, &(r, c)) in free.iter().enumerate() {
            index[r * cols + c] = Some(i);
        }
        let n = free.len();
        let mut steps = vec![u32::MAX; n * n];
        let mut queue = VecDeque::new();
        for src in 0..n {
            let row = &mut steps[src * n..(src + 1) * n];
            row[src] = 0;
            queue.push_back(free[src]);
            while let Some(cell) = queue.pop_front() {
                let d = row[index[cell.0 * cols + cell.1].expect("queued cells are free")];
                for action in 0..ACTIONS {
                    let next = layout.next_cell(cell, action);
                    let j = index[next.0 * cols + next.1].expect("moves stay on free cells");
                    if row[j] == u32::MAX {
                        row[j] = d + 1;
                        queue.push_back(next);
                    }
                }
            }
        }
        GridOracle { layout, free, index, steps }
    }

    /// The layout the distances are measured in.
    pub fn layout(&self) -> &GridLayout {
        &self.layout
    }

    /// The free cells, in row-major order.
    pub fn free_cells(&self) -> &[Cell] {
        &self.free
    }

    /// Fewest steps from `from` to `to`; `None` if either is not a free cell or `to` is
    /// unreachable from `from`.
    pub fn steps(&self, from: Cell, to: Cell) -> Option<u32> {
        let at =
            |c: Cell| if self.layout.is_free(c) { self.index[c.0 * self.layout.cols() + c.1] } else { None };
        let (i, j) = (at(from)?, at(to)?);
        let d = self.steps[i * self.free.len() + j];
        (d != u32::MAX).then_some(d)
    }
}

impl DistanceOracle for GridOracle {
    /// BFS steps between the cells the one-hot vectors encode; `f32::INFINITY` for vectors
    /// that do not decode, cells that are walls and unreachable cells.
    fn distance(&self, from: &[f32], to: &[f32]) -> f32 {
        match (self.layout.cell_of(from), self.layout.cell_of(to)) {
            (Some(a), Some(b)) => self.steps(a, b).map_or(f32::INFINITY, |d| d as f32),
            _ => f32::INFINITY,
        }
    }

    fn counts_steps(&self) -> bool {
        true
    }
}

/// A grid-world env. Train and test modes both draw the start and the goal uniformly over
/// free cells, with goal ≠ start (the goal may be unreachable if the layout is disconnected).
#[derive(Clone, Debug)]
pub struct GridWorld {
    spec: EnvSpec,
    oracle: GridOracle,
    pos: Cell,
    goal: Cell,
    mode: Option<Mode>,
    steps: u32,
    /// The layout's cell metric, built once: rewards are scored with it on every relabel.
    metric: GoalMetric,
}

impl GridWorld {
    /// The env registered as `name` on `layout` (see [`GridLayout::parse`]), with `horizon`
    /// steps in both modes and `config`'s reward kind.
    ///
    /// Panics if `layout` does not parse or has fewer than two free cells.
    pub fn new(name: &str, layout: &[&str], horizon: u32, config: &EnvConfig) -> Self {
        let layout = GridLayout::parse(layout);
        let free = layout.free_cells();
        assert!(free.len() >= 2, "grid world `{name}` needs at least two free cells, has {}", free.len());
        let spec = EnvSpec {
            name: name.to_string(),
            observation: BoxSpace::uniform(layout.cells(), 0.0, 1.0),
            goal: BoxSpace::uniform(layout.cells(), 0.0, 1.0),
            action: ActionSpace::Discrete(ACTIONS),
            train_horizon: horizon,
            test_horizon: horizon,
            delta: 0.0,
            reward: config.reward,
        };
        let (pos, goal) = (free[0], free[1]);
        let cells = layout.clone();
        let metric = GoalMetric::new(move |a, b| cells.cell_distance(a, b));
        GridWorld { spec, oracle: GridOracle::new(layout), pos, goal, mode: None, steps: 0, metric }
    }

    /// `grid-open`: the open 7×7 room [`OPEN_LAYOUT`], horizon [`OPEN_HORIZON`].
    pub fn open(config: &EnvConfig) -> Self {
        Self::new("grid-open", &OPEN_LAYOUT, OPEN_HORIZON, config)
    }

    /// The layout.
    pub fn layout(&self) -> &GridLayout {
        self.oracle.layout()
    }

    /// The free cells, in row-major order.
    pub fn free_cells(&self) -> &[Cell] {
        self.oracle.free_cells()
    }

    /// The agent's cell.
    pub fn position(&self) -> Cell {
        self.pos
    }

    /// The episode's goal cell.
    pub fn goal(&self) -> Cell {
        self.goal
    }

    /// Start an episode in `mode` from `start` towards `goal` (both free cells; they may be
    /// equal).
    pub fn reset_to(&mut self, mode: Mode, start: Cell, goal: Cell) -> Result<Observation> {
        for (what, cell) in [("start", start), ("goal", goal)] {
            if !self.layout().is_free(cell) {
                let (name, (r, c)) = (&self.spec.name, cell);
                return Err(Error::input(format!("{name} {what} ({r}, {c}) is not a free cell")));
            }
        }
        self.pos = start;
        self.goal = goal;
        self.mode = Some(mode);
        self.steps = 0;
        Ok(self.observe())
    }

    fn observe(&self) -> Observation {
        let pos = self.layout().one_hot(self.pos);
        Observation { obs: pos.clone(), achieved_goal: pos, desired_goal: self.layout().one_hot(self.goal) }
    }
}

impl GoalEnv for GridWorld {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    /// `start` and `goal` are one-hot cell vectors.
    fn reset_pair(&mut self, mode: Mode, start: &[f32], goal: &[f32], _: &mut Rng) -> Result<Observation> {
        let cell = |what: &str, v: &[f32]| {
            self.layout().cell_of(v).ok_or_else(|| {
                Error::input(format!("{} {what} is not a one-hot cell vector", self.spec.name))
            })
        };
        let (start, goal) = (cell("start", start)?, cell("goal", goal)?);
        self.reset_to(mode, start, goal)
    }

    fn reset(&mut self, mode: Mode, rng: &mut Rng) -> Observation {
        // Both modes use the same distribution: uniform start, uniform goal among the others.
        let n = self.free_cells().len();
        let s = rng.random_range(0..n);
        let mut g = rng.random_range(0..n - 1);
        if g >= s {
            g += 1;
        }
        self.pos = self.free_cells()[s];
        self.goal = self.free_cells()[g];
        self.mode = Some(mode);
        self.steps = 0;
        self.observe()
    }

    fn step(&mut self, action: Action<'_>) -> Step {
        let Action::Discrete(a) = action else {
            panic!("{} takes discrete actions, got {action:?}", self.spec.name);
        };
        let mode = self.mode.expect("step called before reset");
        self.pos = self.layout().next_cell(self.pos, a);
        self.steps += 1;
        let truncated = self.steps >= self.spec.horizon(mode);
        Step::scored(self, self.observe(), truncated)
    }

    /// [`GridLayout::cell_distance`]: one-hot goals are all √2 apart as raw vectors.
    fn goal_metric(&self) -> GoalMetric {
        self.metric.clone()
    }

    fn oracle(&self) -> Option<&dyn DistanceOracle> {
        Some(&self.oracle)
    }
}

#[cfg(test)]
mod tests {
    use std::collections::HashSet;

    use landmark_core::landmarks;
    use rand::Rng as _;

    use super::*;
    use crate::env::{RewardKind, make};
    use crate::rng::rng;

    const UP: usize = 0;
    const DOWN: usize = 1;
    const LEFT: usize = 2;
    const RIGHT: usize = 3;

    fn open(reward: RewardKind) -> GridWorld {
        GridWorld::open(&EnvConfig { reward, ..Default::default() })
    }

    fn go(env: &mut GridWorld, a: usize) -> Cell {
        env.step(Action::Discrete(a));
        env.position()
    }

    #[test]
    fn open_layout_is_a_walled_7_by_7_room() {
        let e = open(RewardKind::Sparse);
        let l = e.layout();
        assert_eq!((l.rows(), l.cols(), l.cells()), (9, 9, 81));
        assert_eq!(e.free_cells().len(), 49);
        for r in 0..9 {
            for c in 0..9 {
                let border = r == 0 || r == 8 || c == 0 || c == 8;
                assert_eq!(l.is_free((r, c)), !border, "cell ({r}, {c})");
            }
        }
        assert!(!l.is_free((9, 1)) && !l.is_free((1, 9)));
    }

    #[test]
    fn open_spec_and_registry() {
        let e = open(RewardKind::Dense);
        let s = e.spec();
        assert_eq!(s.name, "grid-open");
        assert_eq!((s.obs_dim(), s.goal_dim()), (81, 81));
        assert_eq!(s.observation, BoxSpace::uniform(81, 0.0, 1.0));
        assert_eq!(s.action, ActionSpace::Discrete(4));
        assert_eq!((s.train_horizon, s.test_horizon, s.delta), (30, 30, 0.0));
        assert_eq!(s.reward, RewardKind::Dense);
        let m = make("grid-open", &EnvConfig::default()).unwrap();
        assert_eq!(m.spec(), &open(RewardKind::Sparse).spec);
        assert!(m.oracle().is_some());
    }

    #[test]
    fn open_resets_are_free_distinct_and_seeded() {
        let mut a = open(RewardKind::Sparse);
        let mut b = open(RewardKind::Sparse);
        let (mut ra, mut rb) = (rng(4, 2), rng(4, 2));
        for mode in [Mode::Train, Mode::Test] {
            let (mut starts, mut goals) = (HashSet::new(), HashSet::new());
            for _ in 0..1000 {
                let o = a.reset(mode, &mut ra);
                assert_eq!(o, b.reset(mode, &mut rb));
                let (s, g) = (a.position(), a.goal());
                assert!(a.layout().is_free(s) && a.layout().is_free(g));
                assert_ne!(s, g);
                assert_eq!(o.obs, a.layout().one_hot(s));
                assert_eq!(o.achieved_goal, o.obs);
                assert_eq!(o.desired_goal, a.layout().one_hot(g));
                starts.insert(s);
                goals.insert(g);
            }
            assert_eq!((starts.len(), goals.len()), (49, 49), "{mode:?}: random starts and goals");
        }
        let first: Vec<_> = (0..5).map(|_| a.reset(Mode::Train, &mut rng(5, 2))).collect();
        let mut r = rng(4, 2);
        let other: Vec<_> = (0..5).map(|_| a.reset(Mode::Train, &mut r)).collect();
        assert_ne!(first, other);
    }

    #[test]
    fn open_walls_block_at_the_border_only() {
        let mut e = open(RewardKind::Sparse);
        e.reset_to(Mode::Train, (1, 1), (7, 7)).unwrap();
        assert_eq!(go(&mut e, UP), (1, 1));
        assert_eq!(go(&mut e, LEFT), (1, 1));
        assert_eq!(go(&mut e, RIGHT), (1, 2));
        assert_eq!(go(&mut e, DOWN), (2, 2));
        e.reset_to(Mode::Train, (7, 7), (1, 1)).unwrap();
        assert_eq!(go(&mut e, DOWN), (7, 7));
        assert_eq!(go(&mut e, RIGHT), (7, 7));
        assert_eq!(go(&mut e, UP), (6, 7));
        assert!(e.reset_to(Mode::Test, (0, 3), (1, 1)).is_err());
        assert!(e.reset_to(Mode::Test, (1, 1), (8, 8)).is_err());
    }

    #[test]
    fn open_oracle_is_the_manhattan_distance() {
        let e = open(RewardKind::Sparse);
        let o = e.oracle().unwrap();
        let l = e.layout();
        let d = |a: Cell, b: Cell| o.distance(&l.one_hot(a), &l.one_hot(b));
        // Corner to corner: 6 down + 6 right.
        assert_eq!(d((1, 1), (7, 7)), 12.0);
        assert_eq!(d((7, 1), (1, 7)), 12.0);
        assert_eq!(d((1, 1), (1, 1)), 0.0);
        assert_eq!(d((4, 4), (1, 4)), 3.0);
        assert_eq!(d((0, 0), (1, 1)), f32::INFINITY);
        assert_eq!(o.distance(&[0.0; 81], &l.one_hot((1, 1))), f32::INFINITY);
        let oracle = GridOracle::new(GridLayout::parse(&OPEN_LAYOUT));
        for &a in oracle.free_cells() {
            for &b in oracle.free_cells() {
                assert_eq!(oracle.steps(a, b), Some((a.0.abs_diff(b.0) + a.1.abs_diff(b.1)) as u32));
            }
        }
    }

    #[test]
    fn open_episode_reaches_the_goal_and_truncates() {
        let mut e = open(RewardKind::Sparse);
        e.reset_to(Mode::Test, (1, 1), (7, 7)).unwrap();
        for i in 1..=12 {
            let s = e.step(Action::Discrete(if i % 2 == 0 { DOWN } else { RIGHT }));
            assert_eq!(
                (s.is_success, s.reward),
                if i == 12 { (true, 0.0) } else { (false, -1.0) },
                "step {i}"
            );
        }
        assert_eq!(e.position(), (7, 7));
        for mode in [Mode::Train, Mode::Test] {
            e.reset(mode, &mut rng(0, 0));
            for i in 1..=30 {
                assert_eq!(e.step(Action::Discrete(i % 4)).truncated, i == 30, "step {i}");
            }
        }
        let d = open(RewardKind::Dense);
        assert_eq!(d.compute_reward(&d.layout().one_hot((1, 1)), &d.layout().one_hot((4, 5))), -5.0);
    }

    #[test]
    fn custom_layouts_without_border_walls_or_connectivity() {
        // No border walls, and the right column is cut off by the wall column.
        let l = GridLayout::parse(&["..#.", "..#."]);
        assert_eq!((l.rows(), l.cols()), (2, 4));
        assert_eq!(l.next_cell((0, 0), UP), (0, 0));
        assert_eq!(l.next_cell((0, 0), LEFT), (0, 0));
        assert_eq!(l.next_cell((1, 1), DOWN), (1, 1));
        assert_eq!(l.next_cell((1, 1), RIGHT), (1, 1));
        assert_eq!(l.next_cell((1, 3), RIGHT), (1, 3));
        let o = GridOracle::new(l.clone());
        assert_eq!(o.steps((0, 0), (1, 1)), Some(2));
        assert_eq!(o.steps((0, 3), (1, 3)), Some(1));
        assert_eq!(o.steps((0, 0), (0, 3)), None);
        assert_eq!(o.distance(&l.one_hot((0, 0)), &l.one_hot((0, 3))), f32::INFINITY);
        let e = GridWorld::new("tiny", &["..#.", "..#."], 7, &EnvConfig::default());
        assert_eq!((e.spec().name.as_str(), e.spec().obs_dim(), e.spec().train_horizon), ("tiny", 8, 7));
        assert_eq!(e.free_cells(), &[(0, 0), (0, 1), (0, 3), (1, 0), (1, 1), (1, 3)]);
    }

    #[test]
    #[should_panic(expected = "row 1 has 2 cells")]
    fn ragged_layout_panics() {
        GridLayout::parse(&["...", ".."]);
    }

    #[test]
    #[should_panic(expected = "not `#` or `.`")]
    fn unknown_layout_char_panics() {
        GridLayout::parse(&["..", ".x"]);
    }

    #[test]
    #[should_panic(expected = "at least two free cells")]
    fn layout_with_one_free_cell_panics() {
        GridWorld::new("one", &["#.#"], 5, &EnvConfig::default());
    }

    #[test]
    fn fps_spreads_one_hot_goals_under_the_cell_metric() {
        // Five cells of a corridor, one-hot: every raw pair is √2 apart, so Euclidean FPS takes
        // the lowest indices after its first draw; the cell metric takes the corridor's ends.
        let layout = GridLayout::parse(&["#######", "#.....#", "#######"]);
        let cells: Vec<f32> = (1..=5).flat_map(|c| layout.one_hot((1, c))).collect();
        let dim = layout.cells();
        let mut seed = 0;
        while rng(seed, 0).random_range(0..5usize) != 2 {
            seed += 1;
        }
        let by_cells = landmarks::farthest_point_sampling(
            &cells,
            dim,
            |a, b| layout.cell_distance(a, b),
            3,
            &mut rng(seed, 0),
        );
        assert_eq!(by_cells.unwrap(), vec![2, 0, 4], "middle, then both ends");
        let raw =
            landmarks::farthest_point_sampling(&cells, dim, crate::env::euclidean, 3, &mut rng(seed, 0))
                .unwrap();
        assert_eq!(raw, vec![2, 0, 1], "ties everywhere: index order");
        let r =
            landmarks::covering_radius(&cells, dim, |a, b| layout.cell_distance(a, b), &[2, 0, 4]).unwrap();
        assert_eq!(r, 1.0);
    }
}
