//! The fixed layouts of the envs, for the envs themselves and for anything that draws or
//! measures them without running one (the report's figures): the 2-D planes' arenas and
//! constants ([`plane`]), and the facts of each MuJoCo maze task ([`MazeTask`]), including
//! a user's own layout ([`LayoutSpec`], [`MazeOptions`]).
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::maze::{Layout, Maze};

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

/// A maze layout given as data (`env_config.layout`): rows of text in this project's cells
/// (`1` wall, `0` free, `r` the start, `g` a test goal), gymnasium-robotics' `maze_map` (lists of
/// `1`, `0`, `"r"`, `"g"`), or the path of a text file of rows (`#` starts a comment line).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum LayoutSpec {
    /// Rows of text, e.g. `["11111", "1r001", "11101", "1g001", "11111"]`.
    Rows(Vec<String>),
    /// gymnasium-robotics' `maze_map`, e.g. `[[1, 1, 1], [1, "r", 1], …]`.
    MazeMap(Vec<Vec<MapCell>>),
    /// A text file of rows, relative to the current folder (`make reproduce` runs from the
    /// repository root); configs store its rows instead ([`LayoutSpec::resolved`]).
    File(String),
}

/// One cell of a gymnasium-robotics `maze_map`: `1`, `0`, `"r"` or `"g"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum MapCell {
    /// `1` (wall) or `0` (free).
    Number(i64),
    /// `"r"`, `"g"` (or `"1"`, `"0"`).
    Text(String),
}

impl LayoutSpec {
    /// The spec with a file read into its rows, so a run's config holds the layout itself.
    pub fn resolved(&self) -> Result<LayoutSpec> {
        match self {
            LayoutSpec::File(path) => {
                let text = std::fs::read_to_string(path)
                    .map_err(|e| Error::input(format!("maze layout file `{path}`: {e}")))?;
                let rows = text
                    .lines()
                    .map(str::trim)
                    .filter(|l| !l.is_empty() && !l.starts_with('#'))
                    .map(str::to_string)
                    .collect();
                Ok(LayoutSpec::Rows(rows))
            }
            other => Ok(other.clone()),
        }
    }

    /// The parsed layout ([`Layout::parse`]; a file is read first).
    pub fn layout(&self) -> Result<Layout> {
        match self.resolved()? {
            LayoutSpec::Rows(rows) => Layout::parse(&rows.iter().map(String::as_str).collect::<Vec<_>>()),
            LayoutSpec::MazeMap(cells) => {
                let mut rows = Vec::with_capacity(cells.len());
                for (i, row) in cells.iter().enumerate() {
                    let mut text = String::with_capacity(row.len());
                    for (j, cell) in row.iter().enumerate() {
                        text.push(match cell {
                            MapCell::Number(1) => '1',
                            MapCell::Number(0) => '0',
                            MapCell::Text(t) if matches!(t.as_str(), "1" | "0" | "r" | "g") => {
                                t.chars().next().unwrap_or('?')
                            }
                            other => {
                                return Err(Error::input(format!(
                                    "maze layout: maze_map cell (row {i}, column {j}) is {other:?}; cells are 1, 0, \"r\" or \"g\""
                                )));
                            }
                        });
                    }
                    rows.push(text);
                }
                Layout::parse(&rows.iter().map(String::as_str).collect::<Vec<_>>())
            }
            LayoutSpec::File(_) => unreachable!("resolved reads files"),
        }
    }
}

/// A benchmark maze of another suite, as a layout in this project's cells with a start `r` and
/// a test goal `g`, and the defaults its AntMaze uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Preset {
    /// The name `env_config.preset` takes.
    pub name: &'static str,
    /// The layout; `r` and `g` where the suite's evaluation starts and ends.
    pub rows: &'static [&'static str],
    /// The suite's AntMaze cell side.
    pub ant_scale: f32,
    /// The suite's AntMaze success radius.
    pub ant_delta: f32,
    /// The suite's AntMaze episode length (train and test).
    pub ant_horizon: u32,
    /// Where the layout and defaults come from.
    pub source: &'static str,
}

/// The benchmark mazes: gymnasium-robotics' U, medium and large maps (`maze_map`s of
/// `gymnasium_robotics/envs/maze/maps.py`, the D4RL mazes), with the start and goal cells of
/// D4RL's AntMaze evaluation, D4RL's AntMaze `maze_size_scaling` 4 and `max_episode_steps`
/// 700 / 1000 / 1000, and gymnasium-robotics' success radius 0.45 (D4RL's is 0.5); and
/// OGBench's medium, large and giant maps (`ogbench/locomaze/maze.py`: the first two are the
/// D4RL mazes again), each with its `task1` start and goal, OGBench's `maze_unit` 4, the ant's
/// `goal_tol` 0.5 and `max_episode_steps` 1000 (OGBench evaluates five start–goal tasks per
/// maze; a preset marks the first). PointMaze keeps its own cell side, δ and horizons with a
/// preset: gymnasium's point is a ball of radius 0.1 in cells of side 1, ours has radius 0.5.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "gymnasium-u",
        rows: &["11111", "1r001", "11101", "1g001", "11111"],
        ant_scale: 4.0,
        ant_delta: 0.45,
        ant_horizon: 700,
        source: "gymnasium-robotics U_MAZE (AntMaze_UMaze)",
    },
    Preset {
        name: "gymnasium-medium",
        rows: &[
            "11111111", "1r011001", "10010001", "11000111", "10010001", "10100101", "100010g1", "11111111",
        ],
        ant_scale: 4.0,
        ant_delta: 0.45,
        ant_horizon: 1000,
        source: "gymnasium-robotics MEDIUM_MAZE (AntMaze_Medium; D4RL antmaze-medium)",
    },
    Preset {
        name: "gymnasium-large",
        rows: &[
            "111111111111",
            "1r0001000001",
            "101101010101",
            "100000010001",
            "101111011101",
            "100101000001",
            "110101010111",
            "100100010g01",
            "111111111111",
        ],
        ant_scale: 4.0,
        ant_delta: 0.45,
        ant_horizon: 1000,
        source: "gymnasium-robotics LARGE_MAZE (AntMaze_Large; D4RL antmaze-large)",
    },
    Preset {
        name: "ogbench-medium",
        rows: &[
            "11111111", "1r011001", "10010001", "11000111", "10010001", "10100101", "100010g1", "11111111",
        ],
        ant_scale: 4.0,
        ant_delta: 0.5,
        ant_horizon: 1000,
        source: "OGBench antmaze-medium-v0 (locomaze/maze.py `medium`, task1 (1, 1) → (6, 6))",
    },
    Preset {
        name: "ogbench-large",
        rows: &[
            "111111111111",
            "1r0001000001",
            "101101010101",
            "100000010001",
            "101111011101",
            "100101000001",
            "110101010111",
            "1001000100g1",
            "111111111111",
        ],
        ant_scale: 4.0,
        ant_delta: 0.5,
        ant_horizon: 1000,
        source: "OGBench antmaze-large-v0 (locomaze/maze.py `large`, task1 (1, 1) → (7, 10))",
    },
    Preset {
        name: "ogbench-giant",
        rows: &[
            "1111111111111111",
            "1r10000001100001",
            "1010110101001101",
            "1000100100010001",
            "1011101111110101",
            "1000100010000101",
            "1110101001010111",
            "1000100100010001",
            "1010101111110101",
            "1011100010001101",
            "10000010001000g1",
            "1111111111111111",
        ],
        ant_scale: 4.0,
        ant_delta: 0.5,
        ant_horizon: 1000,
        source: "OGBench antmaze-giant-v0 (locomaze/maze.py `giant`, task1 (1, 1) → (10, 14))",
    },
];

/// The preset named `name`.
pub fn preset(name: &str) -> Result<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name).ok_or_else(|| {
        let names: Vec<&str> = PRESETS.iter().map(|p| p.name).collect();
        Error::input(format!(
            "`env_config.preset` = {name:?} is not a preset; the presets are: {}",
            names.join(", ")
        ))
    })
}

/// The `env_config` keys that reshape a maze task: a preset, its layout, cell side, success
/// radius δ and test horizon (each `None` keeps the preset's or the task's own).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MazeOptions<'a> {
    /// A benchmark maze ([`PRESETS`]): its layout and, for AntMaze, its defaults.
    pub preset: Option<&'a str>,
    /// The layout instead of the task's.
    pub layout: Option<&'a LayoutSpec>,
    /// The cell side.
    pub scale: Option<f32>,
    /// The success radius δ.
    pub delta: Option<f32>,
    /// Steps of a test episode.
    pub test_horizon: Option<u32>,
}

impl MazeTask {
    /// The task registered under `name` (`pointmaze`, `antmaze`, `antmaze-large`,
    /// `antmaze-complex`), `None` for other names.
    pub fn by_name(name: &str) -> Option<MazeTask> {
        Some(match name {
            "pointmaze" => MazeTask::pointmaze(),
            "antmaze" => MazeTask::antmaze(),
            "antmaze-large" => MazeTask::antmaze_large(),
            "antmaze-complex" => MazeTask::antmaze_complex(),
            _ => return None,
        })
    }

    /// The task with `options` applied. `clearance` is the agent's distance from the walls
    /// (the cell side must exceed twice it). Out-of-range values are bad input naming the key.
    pub fn with_options(mut self, options: &MazeOptions, clearance: f32) -> Result<MazeTask> {
        let key = |k: &str, msg: String| Error::input(format!("`env_config.{k}` {msg}"));
        let (mut preset_layout, mut preset_scale) = (None, None);
        if let Some(name) = options.preset {
            if options.layout.is_some() {
                return Err(key("preset", "and `env_config.layout` both give a layout; give one".into()));
            }
            let p = preset(name)?;
            preset_layout = Some(LayoutSpec::Rows(p.rows.iter().map(|r| r.to_string()).collect()));
            if self.name.starts_with("antmaze") {
                preset_scale = Some(p.ant_scale);
                self.delta = p.ant_delta;
                (self.train_horizon, self.test_horizon) = (p.ant_horizon, p.ant_horizon);
            }
        }
        let options = MazeOptions { layout: options.layout.or(preset_layout.as_ref()), ..options.clone() };
        if let Some(d) = options.delta {
            if !(d.is_finite() && d > 0.0) {
                return Err(key("delta", format!("= {d} is out of range; it must be positive")));
            }
            self.delta = d;
        }
        if let Some(h) = options.test_horizon {
            if h == 0 {
                return Err(key("test_horizon", "= 0 is out of range; it must be at least 1".into()));
            }
            self.test_horizon = h;
        }
        let scale = options.scale.or(preset_scale);
        if let Some(s) = scale
            && !(s.is_finite() && s > 2.0 * clearance)
        {
            return Err(key(
                "scale",
                format!(
                    "= {s} is out of range; it must exceed {} (twice the agent's clearance)",
                    2.0 * clearance
                ),
            ));
        }
        if options.layout.is_some() || scale.is_some() {
            let layout = match options.layout {
                Some(spec) => spec.layout()?,
                None => self.maze.layout().clone(),
            };
            self.maze = Maze::new(layout, scale.unwrap_or(self.maze.scale()));
        }
        Ok(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// gymnasium-robotics' medium maze, with a start and a goal marked.
    const MEDIUM_ROWS: [&str; 8] =
        ["11111111", "1r011001", "10010001", "11000111", "10010001", "10100101", "100010g1", "11111111"];

    #[test]
    fn a_maze_map_reads_as_the_same_rows() {
        let mut map: Vec<Vec<MapCell>> = MEDIUM_ROWS
            .iter()
            .map(|row| {
                row.chars()
                    .map(|c| match c {
                        '1' => MapCell::Number(1),
                        '0' => MapCell::Number(0),
                        other => MapCell::Text(other.to_string()),
                    })
                    .collect()
            })
            .collect();
        let rows = LayoutSpec::Rows(MEDIUM_ROWS.iter().map(|r| r.to_string()).collect());
        let layout = rows.layout().unwrap();
        assert_eq!((layout.start(), layout.goals()), ((1, 1), &[(6, 6)][..]));
        assert_eq!(LayoutSpec::MazeMap(map.clone()).layout().unwrap(), layout);
        map[2][2] = MapCell::Number(2);
        let err = LayoutSpec::MazeMap(map).layout().unwrap_err().to_string();
        assert!(err.contains("maze_map cell (row 2, column 2) is Number(2)"), "{err}");
    }

    #[test]
    fn layout_files_and_options() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("u.txt");
        std::fs::write(&path, "# the U-maze\n11111\n1r001\n11101\n\n1g001\n11111\n").unwrap();
        let file = LayoutSpec::File(path.display().to_string());
        let rows = file.resolved().unwrap();
        assert_eq!(
            rows,
            LayoutSpec::Rows(vec![
                "11111".into(),
                "1r001".into(),
                "11101".into(),
                "1g001".into(),
                "11111".into()
            ])
        );
        assert!(
            LayoutSpec::File("/no/such/maze.txt".into())
                .layout()
                .unwrap_err()
                .to_string()
                .contains("/no/such/maze.txt")
        );
        // Options: a layout at a scale, δ and the test horizon; the task's own otherwise.
        let options = MazeOptions {
            layout: Some(&file),
            scale: Some(2.0),
            delta: Some(0.5),
            test_horizon: Some(300),
            ..Default::default()
        };
        let t = MazeTask::pointmaze().with_options(&options, 0.5).unwrap();
        assert_eq!(
            (t.delta, t.test_horizon, t.maze.scale(), t.maze.test_goal()),
            (0.5, 300, 2.0, [0.0, 4.0])
        );
        let same = MazeTask::antmaze().with_options(&MazeOptions::default(), 1.0).unwrap();
        assert_eq!((same.maze.scale(), same.delta), (4.0, 2.5));
        let scaled = MazeTask::antmaze()
            .with_options(&MazeOptions { scale: Some(8.0), ..Default::default() }, 1.0)
            .unwrap();
        assert_eq!(scaled.maze.test_goal(), MazeTask::antmaze_large().maze.test_goal());
        for (bad, key) in [
            (
                MazeOptions { scale: Some(1.5), ..Default::default() },
                "env_config.scale` = 1.5 is out of range; it must exceed 2",
            ),
            (MazeOptions { delta: Some(0.0), ..Default::default() }, "env_config.delta` = 0"),
            (MazeOptions { delta: Some(f32::NAN), ..Default::default() }, "env_config.delta` = NaN"),
            (MazeOptions { test_horizon: Some(0), ..Default::default() }, "env_config.test_horizon` = 0"),
        ] {
            let err = MazeTask::antmaze().with_options(&bad, 1.0).unwrap_err().to_string();
            assert!(err.contains(key), "{err}");
        }
        assert!(MazeTask::by_name("antmaze-large").is_some() && MazeTask::by_name("reach2d").is_none());
    }

    #[test]
    fn presets_are_valid_layouts_with_their_suites_defaults() {
        for p in PRESETS {
            let layout = Layout::parse(p.rows).unwrap_or_else(|e| panic!("{}: {e}", p.name));
            assert_eq!(layout.goals().len(), 1, "{}", p.name);
        }
        // The U preset is this project's U-maze with the far end marked.
        assert_eq!(Layout::parse(preset("gymnasium-u").unwrap().rows).unwrap().start(), (1, 1));
        let large = MazeOptions { preset: Some("gymnasium-large"), ..Default::default() };
        let ant = MazeTask::antmaze().with_options(&large, 1.0).unwrap();
        assert_eq!(
            (ant.maze.scale(), ant.delta, ant.train_horizon, ant.test_horizon),
            (4.0, 0.45, 1000, 1000)
        );
        assert_eq!((ant.maze.layout().rows(), ant.maze.layout().cols()), (9, 12));
        // D4RL's large goal, 6 rows down and 8 columns right of the start, at scale 4.
        assert_eq!(ant.maze.test_goal(), [32.0, 24.0]);
        // Explicit keys win over the preset's; PointMaze keeps its own scale, δ and horizons.
        let over = MazeOptions {
            preset: Some("gymnasium-large"),
            delta: Some(1.0),
            scale: Some(3.0),
            ..Default::default()
        };
        let ant = MazeTask::antmaze().with_options(&over, 1.0).unwrap();
        assert_eq!((ant.maze.scale(), ant.delta, ant.test_horizon), (3.0, 1.0, 1000));
        let point = MazeTask::pointmaze().with_options(&large, 0.51).unwrap();
        assert_eq!((point.maze.scale(), point.delta, point.test_horizon), (4.0, 2.5, 500));
        assert_eq!(point.maze.layout(), ant.maze.layout());
        // Both a preset and a layout, or an unknown preset: refused.
        let rows = LayoutSpec::Rows(vec!["r".into()]);
        let both = MazeOptions { preset: Some("gymnasium-u"), layout: Some(&rows), ..Default::default() };
        assert!(MazeTask::antmaze().with_options(&both, 1.0).unwrap_err().to_string().contains("give one"));
        let err = preset("ogbench-huge").unwrap_err().to_string();
        assert!(
            err.contains("the presets are: gymnasium-u, gymnasium-medium, gymnasium-large, ogbench-medium"),
            "{err}"
        );
        // OGBench's giant maze and its task1 goal, 9 rows down and 13 columns right of the start.
        let giant = MazeOptions { preset: Some("ogbench-giant"), ..Default::default() };
        let ant = MazeTask::antmaze().with_options(&giant, 1.0).unwrap();
        assert_eq!((ant.maze.layout().rows(), ant.maze.layout().cols()), (12, 16));
        assert_eq!((ant.delta, ant.test_horizon), (0.5, 1000));
        assert_eq!(ant.maze.test_goal(), [52.0, 36.0]);
    }
}
