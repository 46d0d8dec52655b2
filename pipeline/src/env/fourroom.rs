//! FourRoom: the classic four-rooms grid world (13×13 including walls, 104 free cells), a
//! [`GridWorld`] on [`LAYOUT`].
//!
//! Observations and goals are one-hot vectors over all 169 cells (index `row·13 + col`, row 0
//! at the top). Four actions move one cell (0 up, 1 down, 2 left, 3 right); a move into a wall
//! leaves the agent in place. Success means being on the goal cell (δ = 0). The goal distance
//! is the Euclidean distance between the decoded cells, so dense rewards are informative; the
//! oracle gives BFS step counts. See [`grid`](super::grid) for the shared machinery.
use std::ops::{Deref, DerefMut};
use std::sync::LazyLock;

pub use super::grid::Cell;
use super::grid::{GridLayout, GridOracle, GridWorld};
use super::{Action, DistanceOracle, EnvConfig, EnvSpec, GoalEnv, GoalMetric, Mode, Observation, Step};
use crate::error::Result;
use crate::rng::Rng;

/// Grid height (rows), walls included.
pub const ROWS: usize = 13;
/// Grid width (columns), walls included.
pub const COLS: usize = 13;
/// Number of cells, the length of the one-hot vectors.
pub const CELLS: usize = ROWS * COLS;
/// Episode length in both modes.
pub const HORIZON: u32 = 200;

/// The layout, row 0 at the top: `#` wall, `.` free.
pub const LAYOUT: [&str; ROWS] = [
    "#############",
    "#.....#.....#",
    "#.....#.....#",
    "#...........#",
    "#.....#.....#",
    "#.....#.....#",
    "##.####.....#",
    "#.....###.###",
    "#.....#.....#",
    "#.....#.....#",
    "#...........#",
    "#.....#.....#",
    "#############",
];

/// The parsed [`LAYOUT`], for the layout-level helpers of [`FourRoom`].
fn layout() -> &'static GridLayout {
    static FOUR_ROOMS: LazyLock<GridLayout> = LazyLock::new(|| GridLayout::parse(&LAYOUT));
    &FOUR_ROOMS
}

/// Ground truth for FourRoom: a [`GridOracle`] on [`LAYOUT`] (BFS steps between cells, with
/// goals given as one-hot vectors). Derefs to the [`GridOracle`] for its queries.
#[derive(Clone, Debug)]
pub struct FourRoomOracle(GridOracle);

impl Default for FourRoomOracle {
    fn default() -> Self {
        Self::new()
    }
}

impl FourRoomOracle {
    /// Tabulate the all-pairs BFS distances of the layout.
    pub fn new() -> Self {
        FourRoomOracle(GridOracle::new(layout().clone()))
    }
}

impl Deref for FourRoomOracle {
    type Target = GridOracle;

    fn deref(&self) -> &GridOracle {
        &self.0
    }
}

impl DistanceOracle for FourRoomOracle {
    fn distance(&self, from: &[f32], to: &[f32]) -> f32 {
        self.0.distance(from, to)
    }

    fn counts_steps(&self) -> bool {
        true
    }
}

/// The four-rooms env: a [`GridWorld`] named `fourroom` on [`LAYOUT`] with horizon
/// [`HORIZON`]. Train and test modes both draw the start and the goal uniformly over free
/// cells, with goal ≠ start. Derefs to the [`GridWorld`] for its inherent methods
/// ([`GridWorld::reset_to`], [`GridWorld::position`], ...).
#[derive(Clone, Debug)]
pub struct FourRoom(GridWorld);

impl FourRoom {
    /// The env with `config`'s reward kind.
    pub fn new(config: &EnvConfig) -> Self {
        FourRoom(GridWorld::new("fourroom", &LAYOUT, HORIZON, config))
    }

    /// Whether `(row, col)` is a free cell of [`LAYOUT`] (false outside the grid).
    pub fn is_free(row: usize, col: usize) -> bool {
        layout().is_free((row, col))
    }

    /// The one-hot vector of cell `(row, col)`. Panics outside the grid.
    pub fn one_hot(row: usize, col: usize) -> Vec<f32> {
        layout().one_hot((row, col))
    }

    /// The cell a one-hot vector encodes: `Some` when `v` has 169 entries of which exactly one
    /// is ≥ 0.5 (tolerating small noise around 0 and 1). Wall cells decode too.
    pub fn cell_of(v: &[f32]) -> Option<Cell> {
        layout().cell_of(v)
    }

    /// The dynamics: the cell reached from `cell` with `action` (0 up, 1 down, 2 left,
    /// 3 right); the same cell when the move hits a wall. Panics on an action ≥ 4.
    pub fn next_cell(cell: Cell, action: usize) -> Cell {
        layout().next_cell(cell, action)
    }
}

impl Deref for FourRoom {
    type Target = GridWorld;

    fn deref(&self) -> &GridWorld {
        &self.0
    }
}

impl DerefMut for FourRoom {
    fn deref_mut(&mut self) -> &mut GridWorld {
        &mut self.0
    }
}

impl GoalEnv for FourRoom {
    fn spec(&self) -> &EnvSpec {
        self.0.spec()
    }

    fn reset(&mut self, mode: Mode, rng: &mut Rng) -> Observation {
        self.0.reset(mode, rng)
    }

    fn step(&mut self, action: Action<'_>) -> Step {
        self.0.step(action)
    }

    fn goal_metric(&self) -> GoalMetric {
        self.0.goal_metric()
    }

    fn reset_pair(&mut self, mode: Mode, start: &[f32], goal: &[f32], rng: &mut Rng) -> Result<Observation> {
        self.0.reset_pair(mode, start, goal, rng)
    }

    fn oracle(&self) -> Option<&dyn DistanceOracle> {
        self.0.oracle()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{ActionSpace, RewardKind, make};
    use crate::rng::rng;

    const UP: usize = 0;
    const DOWN: usize = 1;
    const LEFT: usize = 2;
    const RIGHT: usize = 3;

    fn env(reward: RewardKind) -> FourRoom {
        FourRoom::new(&EnvConfig { reward, ..Default::default() })
    }

    fn go(env: &mut FourRoom, a: usize) -> Cell {
        env.step(Action::Discrete(a));
        env.position()
    }

    #[test]
    fn layout_has_104_free_cells_and_four_doorways() {
        let e = env(RewardKind::Sparse);
        assert_eq!(e.free_cells().len(), 104);
        assert!(LAYOUT.iter().all(|row| row.len() == COLS));
        // The border is all wall.
        for i in 0..13 {
            assert!(!FourRoom::is_free(0, i) && !FourRoom::is_free(12, i));
            assert!(!FourRoom::is_free(i, 0) && !FourRoom::is_free(i, 12));
        }
        // Rooms: 25 + 30 + 25 + 20 cells, plus the doorways (3,6), (6,2), (7,9), (10,6).
        let room = |r0: usize, r1: usize, c0: usize, c1: usize| {
            e.free_cells().iter().filter(|&&(r, c)| (r0..=r1).contains(&r) && (c0..=c1).contains(&c)).count()
        };
        assert_eq!(room(1, 5, 1, 5), 25);
        assert_eq!(room(1, 6, 7, 11), 30);
        assert_eq!(room(7, 11, 1, 5), 25);
        assert_eq!(room(8, 11, 7, 11), 20);
        for (r, c) in [(3, 6), (6, 2), (7, 9), (10, 6)] {
            assert!(FourRoom::is_free(r, c), "doorway ({r}, {c})");
        }
        assert!(!FourRoom::is_free(13, 1));
    }

    #[test]
    fn one_hot_round_trip() {
        for r in 0..ROWS {
            for c in 0..COLS {
                let v = FourRoom::one_hot(r, c);
                assert_eq!(v.len(), 169);
                assert_eq!(v.iter().sum::<f32>(), 1.0);
                assert_eq!(v[r * 13 + c], 1.0);
                assert_eq!(FourRoom::cell_of(&v), Some((r, c)));
            }
        }
        assert_eq!(FourRoom::cell_of(&[0.0; CELLS]), None);
        assert_eq!(FourRoom::cell_of(&[1.0; 4]), None);
        let mut two = FourRoom::one_hot(1, 1);
        two[2] = 1.0;
        assert_eq!(FourRoom::cell_of(&two), None);
        let mut noisy = FourRoom::one_hot(4, 7);
        noisy[4 * 13 + 7] = 0.98;
        noisy[0] = 0.01;
        assert_eq!(FourRoom::cell_of(&noisy), Some((4, 7)));
    }

    #[test]
    fn walls_block_and_doorways_pass() {
        let mut e = env(RewardKind::Sparse);
        e.reset_to(Mode::Train, (1, 1), (11, 11)).unwrap();
        // Corner of the top-left room: up and left are walls.
        assert_eq!(go(&mut e, UP), (1, 1));
        assert_eq!(go(&mut e, LEFT), (1, 1));
        assert_eq!(go(&mut e, RIGHT), (1, 2));
        assert_eq!(go(&mut e, DOWN), (2, 2));
        // East wall of the room at (2,6): blocked from (2,5).
        e.reset_to(Mode::Train, (2, 5), (11, 11)).unwrap();
        assert_eq!(go(&mut e, RIGHT), (2, 5));
        // The doorway (3,6) leads into the top-right room.
        assert_eq!(go(&mut e, DOWN), (3, 5));
        assert_eq!(go(&mut e, RIGHT), (3, 6));
        assert_eq!(go(&mut e, UP), (3, 6)); // the doorway's sides are walls
        assert_eq!(go(&mut e, DOWN), (3, 6));
        assert_eq!(go(&mut e, RIGHT), (3, 7));
        // The doorway (6,2) leads down into the bottom-left room.
        e.reset_to(Mode::Train, (5, 2), (11, 11)).unwrap();
        assert_eq!(go(&mut e, DOWN), (6, 2));
        assert_eq!(go(&mut e, LEFT), (6, 2));
        assert_eq!(go(&mut e, RIGHT), (6, 2));
        assert_eq!(go(&mut e, DOWN), (7, 2));
        // (5,3) → down is the wall (6,3).
        e.reset_to(Mode::Train, (5, 3), (11, 11)).unwrap();
        assert_eq!(go(&mut e, DOWN), (5, 3));
        // The doorway (7,9) between the right rooms; (7,8) beside it is wall.
        e.reset_to(Mode::Train, (6, 9), (11, 11)).unwrap();
        assert_eq!(go(&mut e, DOWN), (7, 9));
        assert_eq!(go(&mut e, DOWN), (8, 9));
        e.reset_to(Mode::Train, (6, 8), (11, 11)).unwrap();
        assert_eq!(go(&mut e, DOWN), (6, 8));
        // Pure dynamics agree.
        assert_eq!(FourRoom::next_cell((10, 5), RIGHT), (10, 6));
        assert_eq!(FourRoom::next_cell((11, 11), DOWN), (11, 11));
    }

    #[test]
    fn observations_are_one_hot() {
        let mut e = env(RewardKind::Sparse);
        let o = e.reset_to(Mode::Test, (3, 4), (9, 9)).unwrap();
        assert_eq!(o.obs, FourRoom::one_hot(3, 4));
        assert_eq!(o.achieved_goal, o.obs);
        assert_eq!(o.desired_goal, FourRoom::one_hot(9, 9));
        let s = e.step(Action::Discrete(RIGHT));
        assert_eq!(FourRoom::cell_of(&s.observation.obs), Some((3, 5)));
        assert_eq!(FourRoom::cell_of(&s.observation.desired_goal), Some((9, 9)));
        assert!(e.reset_to(Mode::Test, (0, 0), (9, 9)).is_err());
        assert!(e.reset_to(Mode::Test, (1, 1), (6, 1)).is_err());
    }

    #[test]
    fn spec_and_registry() {
        let e = env(RewardKind::Dense);
        let s = e.spec();
        assert_eq!(s.name, "fourroom");
        assert_eq!((s.obs_dim(), s.goal_dim()), (169, 169));
        assert_eq!(s.action, ActionSpace::Discrete(4));
        assert_eq!((s.train_horizon, s.test_horizon, s.delta), (200, 200, 0.0));
        assert_eq!(s.reward, RewardKind::Dense);
        let m = make("fourroom", &EnvConfig::default()).unwrap();
        assert_eq!(m.spec().name, "fourroom");
        assert!(m.oracle().is_some());
    }

    #[test]
    fn resets_are_free_distinct_and_seeded() {
        let mut a = env(RewardKind::Sparse);
        let mut b = env(RewardKind::Sparse);
        let (mut ra, mut rb) = (rng(9, 2), rng(9, 2));
        let mut starts = std::collections::HashSet::new();
        for i in 0..2000 {
            let mode = if i % 2 == 0 { Mode::Train } else { Mode::Test };
            let oa = a.reset(mode, &mut ra);
            assert_eq!(oa, b.reset(mode, &mut rb));
            let (s, g) = (a.position(), a.goal());
            assert!(FourRoom::is_free(s.0, s.1) && FourRoom::is_free(g.0, g.1));
            assert_ne!(s, g);
            starts.insert(s);
        }
        assert_eq!(starts.len(), 104, "every free cell is a possible start");
        let mut c = env(RewardKind::Sparse);
        let first: Vec<_> = (0..5).map(|_| c.reset(Mode::Train, &mut rng(10, 2))).collect();
        let other: Vec<_> = {
            let mut r = rng(9, 2);
            (0..5).map(|_| c.reset(Mode::Train, &mut r)).collect()
        };
        assert_ne!(first, other);
    }

    #[test]
    fn truncates_at_the_horizon() {
        let mut e = env(RewardKind::Sparse);
        for mode in [Mode::Train, Mode::Test] {
            e.reset(mode, &mut rng(0, 0));
            for i in 1..=200 {
                let s = e.step(Action::Discrete(i % 4));
                assert_eq!(s.truncated, i == 200, "step {i}");
            }
        }
    }

    #[test]
    fn rewards_and_success() {
        let mut e = env(RewardKind::Sparse);
        e.reset_to(Mode::Train, (1, 1), (1, 2)).unwrap();
        let s = e.step(Action::Discrete(DOWN));
        assert_eq!((s.reward, s.is_success), (-1.0, false));
        let s = e.step(Action::Discrete(UP));
        assert_eq!((s.reward, s.is_success), (-1.0, false));
        let s = e.step(Action::Discrete(RIGHT));
        assert_eq!((s.reward, s.is_success), (0.0, true));
        let (a, b) = (FourRoom::one_hot(1, 1), FourRoom::one_hot(4, 5));
        assert_eq!(e.goal_distance(&a, &b), 5.0);
        assert_eq!(e.goal_distance(&a, &a), 0.0);
        assert!(e.is_success(&b, &b));
        assert_eq!(e.compute_reward(&a, &b), -1.0);
        assert_eq!(e.compute_reward(&b, &b), 0.0);
        let d = env(RewardKind::Dense);
        assert_eq!(d.compute_reward(&a, &b), -5.0);
        assert_eq!(d.compute_reward(&b, &b), 0.0);
        // Undecodable vectors fall back to the raw Euclidean distance.
        assert_eq!(d.goal_distance(&[0.0; CELLS], &a), 1.0);
        let mut out = [9.0; 2];
        let ach = [a.clone(), b.clone()].concat();
        let des = [b.clone(), b.clone()].concat();
        e.compute_rewards(&ach, &des, &mut out);
        assert_eq!(out, [-1.0, 0.0]);
    }

    #[test]
    fn oracle_bfs_distances() {
        let e = env(RewardKind::Sparse);
        let o = e.oracle().unwrap();
        let d = |a: Cell, b: Cell| o.distance(&FourRoom::one_hot(a.0, a.1), &FourRoom::one_hot(b.0, b.1));
        assert_eq!(d((1, 1), (1, 1)), 0.0);
        assert_eq!(d((1, 1), (1, 2)), 1.0);
        assert_eq!(d((1, 1), (5, 5)), 8.0);
        // Across the wall to the top-right room via the doorway (3,6):
        // (1,1)→(3,6) is 2 + 5 = 7 steps, (3,6)→(1,7) is 2 + 1 = 3.
        assert_eq!(d((1, 1), (1, 7)), 10.0);
        // (2,5) and (2,7) are adjacent across the wall but 4 steps apart through (3,6).
        assert_eq!(d((2, 5), (2, 7)), 4.0);
        // Diagonal rooms, either way round: (1,1)→(6,2)→(10,6)→(11,11) = 6 + 8 + 6 = 20.
        assert_eq!(d((1, 1), (11, 11)), 20.0);
        assert_eq!(d((11, 11), (1, 1)), 20.0);
        // Walls and malformed vectors: infinity.
        assert_eq!(d((0, 0), (1, 1)), f32::INFINITY);
        assert_eq!(d((1, 1), (6, 3)), f32::INFINITY);
        assert_eq!(o.distance(&[0.0; CELLS], &FourRoom::one_hot(1, 1)), f32::INFINITY);
        assert_eq!(o.distance(&[1.0], &[1.0]), f32::INFINITY);
        // Symmetric, at least the Manhattan distance, and finite everywhere.
        let oracle = FourRoomOracle::new();
        for &a in oracle.free_cells() {
            for &b in oracle.free_cells() {
                let s = oracle.steps(a, b).unwrap();
                assert_eq!(Some(s), oracle.steps(b, a));
                assert!(s as usize >= a.0.abs_diff(b.0) + a.1.abs_diff(b.1));
            }
        }
        assert_eq!(oracle.steps((1, 1), (20, 20)), None);
    }

    #[test]
    #[should_panic(expected = "discrete actions")]
    fn continuous_action_panics() {
        let mut e = env(RewardKind::Sparse);
        e.reset(Mode::Train, &mut rng(0, 0));
        e.step(Action::Continuous(&[0.0]));
    }

    #[test]
    #[should_panic(expected = "4 actions")]
    fn out_of_range_action_panics() {
        let mut e = env(RewardKind::Sparse);
        e.reset(Mode::Train, &mut rng(0, 0));
        e.step(Action::Discrete(4));
    }

    #[test]
    #[should_panic(expected = "before reset")]
    fn step_before_reset_panics() {
        env(RewardKind::Sparse).step(Action::Discrete(0));
    }
}
