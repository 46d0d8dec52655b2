//! The fixed layouts of the envs, for the envs themselves and for anything that draws or
//! measures them without running one (the report's figures): the 2-D planes' arenas and
//! constants ([`plane`]), and the facts of each MuJoCo maze task ([`MazeTask`]).
use crate::maze::Maze;

/// The plane of 2DReach and 2DPush (`[0, 15]²` with the U's obstacle) and of `plane-open`.
pub mod plane {
    use crate::geometry::{Arena, Point, Rect};

    /// Side of the square plane of reach2d and push2d.
    pub const SIZE: f32 = 15.0;
    /// The agent's start in both modes (centre of the lower-left arm).
    pub const START: Point = [2.5, 2.5];
    /// The test goal (centre of the upper-left arm): reaching it means going round the U.
    pub const TEST_GOAL: Point = [2.5, 12.5];
    /// Push2d's test start of the block B (lower arm, in front of the agent).
    pub const PUSH_TEST_BLOCK: Point = [7.5, 2.5];
    /// Push2d: B moves with A once they are at most this far apart at the start of a step.
    pub const ATTACH_RADIUS: f32 = 0.5;
    /// Success threshold δ of reach2d and push2d.
    pub const DELTA: f32 = 1.0;

    /// Side of the square plane of `plane-open`.
    pub const OPEN_SIZE: f32 = 5.0;
    /// `plane-open`'s test start (near the lower-left corner).
    pub const OPEN_TEST_START: Point = [0.5, 0.5];
    /// `plane-open`'s test goal (near the upper-right corner).
    pub const OPEN_TEST_GOAL: Point = [4.5, 4.5];
    /// `plane-open`'s success threshold δ.
    pub const OPEN_DELTA: f32 = 0.5;
    /// `plane-open`'s episode length in both modes.
    pub const OPEN_HORIZON: u32 = 20;

    /// The U-shaped arena of both envs.
    pub fn u_arena() -> Arena {
        Arena::new(Rect::new([0.0, 0.0], [SIZE, SIZE]), vec![Rect::new([0.0, 5.0], [10.0, 10.0])])
    }

    /// The arena of `plane-open`: the square `[0, 5]²` without obstacles.
    pub fn open_arena() -> Arena {
        Arena::new(Rect::new([0.0, 0.0], [OPEN_SIZE, OPEN_SIZE]), Vec::new())
    }
}

/// The facts that tell the maze envs apart.
#[derive(Clone, Debug)]
pub struct MazeTask {
    /// Registry name.
    pub name: &'static str,
    /// The maze.
    pub maze: Maze,
    /// Episode length in train mode.
    pub train_horizon: u32,
    /// Episode length in test mode.
    pub test_horizon: u32,
    /// Success threshold δ.
    pub delta: f32,
}

impl MazeTask {
    /// PointMaze: U-maze at scale 4 (12×12), horizons 200 / 500, δ 2.5.
    pub fn pointmaze() -> Self {
        MazeTask {
            name: "pointmaze",
            maze: Maze::u_maze(4.0),
            train_horizon: 200,
            test_horizon: 500,
            delta: 2.5,
        }
    }

    /// AntMaze: U-maze at scale 4, horizons 200 / 500, δ 2.5.
    pub fn antmaze() -> Self {
        MazeTask {
            name: "antmaze",
            maze: Maze::u_maze(4.0),
            train_horizon: 200,
            test_horizon: 500,
            delta: 2.5,
        }
    }

    /// Large AntMaze: U-maze at scale 8 (24×24), horizons 500 / 500, δ 5.
    pub fn antmaze_large() -> Self {
        MazeTask {
            name: "antmaze-large",
            maze: Maze::u_maze(8.0),
            train_horizon: 500,
            test_horizon: 500,
            delta: 5.0,
        }
    }

    /// Complex AntMaze: [`Maze::complex`] (56×56), horizons 500 / 1500, δ 5.
    pub fn antmaze_complex() -> Self {
        MazeTask {
            name: "antmaze-complex",
            maze: Maze::complex(),
            train_horizon: 500,
            test_horizon: 1500,
            delta: 5.0,
        }
    }
}
