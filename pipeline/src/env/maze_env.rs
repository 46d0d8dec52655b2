//! The MuJoCo maze envs: `pointmaze`, `antmaze`, `antmaze-large` and `antmaze-complex`.
//!
//! One generic env, [`MazeEnv`], holds what they share: the [`Maze`] (walls, sampling, the
//! exact distance oracle), the start/goal distributions, horizons, δ and the observation
//! bookkeeping. An agent ([`PointAgent`] or [`AntAgent`], behind [`MazeAgent`]) owns its MuJoCo
//! simulation, built once per env from MJCF our code writes, and supplies placement, the
//! effect of an action and the observation. The achieved goal is the agent's `(x, y)`; goals
//! are `(x, y)` points; distances are Euclidean in maze units.
//!
//! Train mode draws the start and the goal uniformly over free space with the agent's clearance
//! (so the body fits wherever its centre is put and every goal is a reachable centre). Test
//! mode starts at the origin (the start cell's centre) and aims at the free cell centre
//! farthest from it by the oracle: the far end of the U for the U-mazes, `(32, 16)` for the
//! complex maze.
use rand::Rng as _;
use rand_distr::StandardNormal;

use super::geometry::{Arena, Point};
use super::maze::{LEVELS, Maze};
use super::sim::{Assets, Clock, Sim, clipped_action, compile_xml, object_id};
use super::{
    ActionSpace, AntModel, BoxSpace, DistanceOracle, EnvConfig, EnvSpec, GoalEnv, Mode, Observation, Step,
};
use crate::error::{Error, Result};
use crate::rng::Rng;
use mujoco_rs::prelude::*;

/// Multiplier of the episode step in the observation's time feature (HIRO's `t·1e-3`).
pub const TIME_SCALE: f32 = 1e-3;

/// An agent living in a maze: its simulation, placement, action and observation.
pub trait MazeAgent: Send {
    /// How far the agent's body reaches from its centre along x and y: starts and goals keep
    /// this clearance from the walls.
    const CLEARANCE: f32;

    /// Length of the observation, the time feature included.
    const OBS_DIM: usize;

    /// The action box.
    fn action_space(&self) -> ActionSpace;

    /// Reset the simulation with the centre at `at`, drawing the agent's reset noise from `rng`.
    fn place(&mut self, at: Point, rng: &mut Rng);

    /// Apply one action (already clipped to the action box) and advance the simulation.
    fn act(&mut self, action: &[f32]);

    /// The simulation (e.g. to time raw physics steps on the same model).
    fn sim(&self) -> &Sim;

    /// The centre's `(x, y)`: the first two position coordinates.
    fn position(&self) -> Point {
        let q = self.sim().qpos();
        [q[0] as f32, q[1] as f32]
    }

    /// Append the state part of the observation (everything but the time feature) to `out`:
    /// positions, then velocities.
    fn observe(&self, out: &mut Vec<f32>) {
        out.extend(self.sim().qpos().iter().chain(self.sim().qvel()).map(|&v| v as f32));
    }
}

pub use landmark_core::tasks::MazeTask;

/// A goal-reaching env for agent `A` in a maze.
pub struct MazeEnv<A: MazeAgent> {
    spec: EnvSpec,
    maze: Maze,
    /// Free space with the agent's clearance: where starts and goals are drawn.
    space: Arena,
    agent: A,
    goal: Point,
    clock: Clock,
    /// Reused for the clipped action, so a step allocates only its observation.
    action: Vec<f32>,
    /// Train episodes use the test start and goal.
    fixed_start: bool,
    /// Difficulty level of test goals, when set.
    level: Option<u8>,
}

/// PointMaze.
pub type PointMaze = MazeEnv<PointAgent>;
/// The AntMaze family.
pub type AntMaze = MazeEnv<AntAgent>;

impl PointMaze {
    /// The `pointmaze` env.
    pub fn pointmaze(config: &EnvConfig) -> Result<Self> {
        let task = MazeTask::pointmaze().with_options(&config.maze_options(), PointAgent::CLEARANCE)?;
        let agent = PointAgent::new(&task.maze)?;
        Ok(MazeEnv::new(task, agent, config))
    }
}

impl AntMaze {
    /// The ant in `task`'s maze, with the ant model from `assets`.
    pub fn with_assets(task: MazeTask, assets: &Assets, config: &EnvConfig) -> Result<Self> {
        let agent = AntAgent::new(&task.maze, assets, config.ant.unwrap_or_default())?;
        Ok(MazeEnv::new(task, agent, config))
    }
}

impl<A: MazeAgent> MazeEnv<A> {
    /// The env of `task` with `agent` (whose simulation must hold `task`'s maze).
    pub fn new(task: MazeTask, agent: A, config: &EnvConfig) -> Self {
        let b = task.maze.bounds();
        let train_horizon = config.train_horizon.unwrap_or(task.train_horizon);
        let horizon = train_horizon.max(task.test_horizon) as f32;
        let mut obs = BoxSpace::uniform(A::OBS_DIM, f32::NEG_INFINITY, f32::INFINITY);
        // Position within the maze, time within the longest episode; the rest is unbounded.
        (obs.low[0], obs.high[0], obs.low[1], obs.high[1]) = (b.min[0], b.max[0], b.min[1], b.max[1]);
        (obs.low[A::OBS_DIM - 1], obs.high[A::OBS_DIM - 1]) = (0.0, horizon * TIME_SCALE);
        let action = agent.action_space();
        let spec = EnvSpec {
            name: task.name.to_string(),
            observation: obs,
            goal: BoxSpace { low: b.min.to_vec(), high: b.max.to_vec() },
            action: action.clone(),
            train_horizon,
            test_horizon: task.test_horizon,
            delta: task.delta,
            reward: config.reward,
        };
        MazeEnv {
            spec,
            space: task.maze.free_space(A::CLEARANCE),
            maze: task.maze,
            agent,
            goal: [0.0; 2],
            clock: Clock::default(),
            action: vec![0.0; action.dim()],
            fixed_start: config.fixed_start,
            level: None,
        }
    }

    /// The maze.
    pub fn maze(&self) -> &Maze {
        &self.maze
    }

    /// Free space with the agent's clearance, where starts and goals are drawn.
    pub fn space(&self) -> &Arena {
        &self.space
    }

    /// The agent.
    pub fn agent(&self) -> &A {
        &self.agent
    }

    /// The agent's `(x, y)`.
    pub fn position(&self) -> Point {
        self.agent.position()
    }

    /// The episode's goal.
    pub fn goal(&self) -> Point {
        self.goal
    }

    /// The test pair: the origin and the maze's test goal (its `g` cell, else the free cell
    /// centre farthest from the start).
    pub fn test_pair(&self) -> (Point, Point) {
        ([0.0, 0.0], self.maze.test_goal())
    }

    /// Start an episode in `mode` from `start` towards `goal`; both must lie in free space with
    /// the agent's clearance ([`MazeEnv::space`]). The agent's reset noise comes from `rng`.
    pub fn reset_to(&mut self, mode: Mode, start: Point, goal: Point, rng: &mut Rng) -> Result<Observation> {
        for (what, p) in [("start", start), ("goal", goal)] {
            if !self.space.is_free(p) {
                return Err(Error::input(format!(
                    "{}: {what} {p:?} is not in free space at clearance {} from the walls",
                    self.spec.name,
                    A::CLEARANCE
                )));
            }
        }
        Ok(self.start(mode, start, goal, rng))
    }

    fn start(&mut self, mode: Mode, start: Point, goal: Point, rng: &mut Rng) -> Observation {
        self.agent.place(start, rng);
        self.goal = goal;
        self.clock.start(mode);
        self.observe()
    }

    fn observe(&self) -> Observation {
        let mut obs = Vec::with_capacity(A::OBS_DIM);
        self.agent.observe(&mut obs);
        obs.push(self.clock.steps() as f32 * TIME_SCALE);
        debug_assert_eq!(obs.len(), A::OBS_DIM);
        Observation { obs, achieved_goal: self.agent.position().to_vec(), desired_goal: self.goal.to_vec() }
    }
}

impl<A: MazeAgent> GoalEnv for MazeEnv<A> {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset_pair(&mut self, mode: Mode, start: &[f32], goal: &[f32], rng: &mut Rng) -> Result<Observation> {
        self.reset_to(mode, [start[0], start[1]], [goal[0], goal[1]], rng)
    }

    fn reset(&mut self, mode: Mode, rng: &mut Rng) -> Observation {
        let (start, goal) = match (mode, self.level) {
            (Mode::Train, _) if self.fixed_start => self.test_pair(),
            (Mode::Train, _) => {
                let start = self.space.sample_free(rng);
                (start, self.space.sample_free(rng))
            }
            (Mode::Test, None) => self.test_pair(),
            (Mode::Test, Some(level)) => {
                // set_test_level checked that the level has free space.
                let goal = self.maze.sample_level_goal(level, &self.space, rng).unwrap_or(self.test_pair().1);
                ([0.0, 0.0], goal)
            }
        };
        self.start(mode, start, goal, rng)
    }

    fn test_levels(&self) -> u8 {
        LEVELS
    }

    fn goal_level(&self, goal: &[f32]) -> Option<u8> {
        self.maze.level([goal[0], goal[1]])
    }

    fn set_test_level(&mut self, level: Option<u8>) -> Result<()> {
        if let Some(l) = level {
            let probe = &mut crate::rng::rng(0, 0);
            if !(1..=LEVELS).contains(&l) || self.maze.sample_level_goal(l, &self.space, probe).is_none() {
                return Err(Error::input(format!(
                    "{}: no difficulty level {l} (levels 1..={LEVELS})",
                    self.spec.name
                )));
            }
        }
        self.level = level;
        Ok(())
    }

    fn step(&mut self, action: super::Action<'_>) -> Step {
        clipped_action(&self.spec, action, &mut self.action);
        let truncated = self.clock.tick(&self.spec);
        self.agent.act(&self.action);
        Step::scored(self, self.observe(), truncated)
    }

    fn oracle(&self) -> Option<&dyn DistanceOracle> {
        Some(&self.maze)
    }
}

/// Radius of the point agent's sphere.
pub const POINT_RADIUS: f32 = 0.5;
/// Distance the point moves per unit of `forward`.
pub const POINT_SPEED: f32 = 0.2;
/// The point's turn limit per step (radians).
pub const POINT_MAX_TURN: f32 = 0.25;

/// The point agent (as in the rllab/HIRO point the authors used): a sphere of radius
/// [`POINT_RADIUS`] on slide-x, slide-y and hinge-z joints, in our own MJCF. Action
/// `(forward ∈ [−1, 1], turn ∈ [−0.25, 0.25])`: the heading turns by `turn`, then the centre
/// moves by `0.2·forward·(cos, sin)(heading)`, resolved against the walls (it stops at the first
/// contact and slides along the wall with what is left of the move), then the physics steps
/// once. The move keeps the sphere 0.01 off the walls, so contacts never fire and the physics
/// cannot push it anywhere; the observation is `qpos (x, y, heading) + qvel (3)` (heading
/// wrapped into `(−π, π]`). Reset: heading uniform, velocities zero.
pub struct PointAgent {
    sim: Sim,
    space: Arena,
}

impl PointAgent {
    /// The point in `maze`.
    pub fn new(maze: &Maze) -> Result<Self> {
        let b = maze.bounds();
        let (cx, cy) = (0.5 * (b.min[0] + b.max[0]), 0.5 * (b.min[1] + b.max[1]));
        let walls = maze.walls_mjcf(maze.scale());
        let xml = format!(
            r#"<mujoco model="pointmaze">
  <compiler angle="radian"/>
  <option timestep="0.02" gravity="0 0 0"/>
  <worldbody>
    <geom name="floor" type="plane" pos="{cx} {cy} 0" size="{sx} {sy} 0.1" contype="0" conaffinity="0" rgba="0.8 0.9 0.8 1"/>
    {walls}
    <body name="point" pos="0 0 {POINT_RADIUS}">
      <joint name="slide_x" type="slide" axis="1 0 0" damping="1"/>
      <joint name="slide_y" type="slide" axis="0 1 0" damping="1"/>
      <joint name="hinge_z" type="hinge" axis="0 0 1" damping="1"/>
      <geom name="ball" type="sphere" size="{POINT_RADIUS}" mass="1" contype="1" conaffinity="0" rgba="0.2 0.4 0.9 1"/>
    </body>
  </worldbody>
</mujoco>"#,
            sx = 0.5 * (b.max[0] - b.min[0]),
            sy = 0.5 * (b.max[1] - b.min[1]),
        );
        Ok(PointAgent { sim: compile_xml(&xml, "pointmaze")?, space: maze.free_space(Self::CLEARANCE) })
    }

    /// Move the centre from `p` by `d` in the clearance space: stop at the first contact, then
    /// spend what is left of the move along each axis separately (sliding along the wall).
    fn slide(&self, p: Point, d: Point) -> Point {
        let mut body = [p];
        let t = self.space.move_bodies(&mut body, d);
        let rest = (1.0 - t) as f32;
        for axis in 0..2 {
            let mut along = [0.0; 2];
            along[axis] = rest * d[axis];
            if along[axis] != 0.0 {
                self.space.move_bodies(&mut body, along);
            }
        }
        body[0]
    }
}

/// Wrap an angle into `(−π, π]`.
fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::PI;
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w == -PI { PI } else { w }
}

impl MazeAgent for PointAgent {
    /// The radius plus a 0.01 skin, so the sphere never touches a wall.
    const CLEARANCE: f32 = POINT_RADIUS + 0.01;
    const OBS_DIM: usize = 7;

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Continuous(BoxSpace {
            low: vec![-1.0, -POINT_MAX_TURN],
            high: vec![1.0, POINT_MAX_TURN],
        })
    }

    fn place(&mut self, at: Point, rng: &mut Rng) {
        self.sim.reset();
        let heading = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        self.sim.qpos_mut().copy_from_slice(&[f64::from(at[0]), f64::from(at[1]), heading]);
        self.sim.forward();
    }

    fn act(&mut self, action: &[f32]) {
        let q = self.sim.qpos();
        let heading = wrap_angle(q[2] + f64::from(action[1]));
        let step = f64::from(POINT_SPEED * action[0]);
        let d = [(step * heading.cos()) as f32, (step * heading.sin()) as f32];
        let p = self.slide([q[0] as f32, q[1] as f32], d);
        self.sim.qpos_mut().copy_from_slice(&[f64::from(p[0]), f64::from(p[1]), heading]);
        self.sim.step();
    }

    fn sim(&self) -> &Sim {
        &self.sim
    }
}

/// Where the gymnasium ant model lives inside the assets folder.
pub const ANT_ASSET: &str = "gymnasium/envs/mujoco/assets/ant.xml";
/// Physics steps per env step for the ant.
pub const ANT_FRAME_SKIP: usize = 5;
/// Scale of the ant's reset noise (gymnasium's and HIRO's `reset_noise_scale`).
pub const ANT_RESET_NOISE: f64 = 0.1;

/// The gymnasium `ant.xml` agent with the maze's walls added to its world, its motors and physics
/// step as [`AntModel`] says (HIRO's by default). Actions are the 8 motor controls in the asset's
/// control range `[−1, 1]`; each env step holds them for [`ANT_FRAME_SKIP`] physics steps.
/// Reset: the model's reference pose with uniform noise of ±0.1 on every joint coordinate but the
/// centre's `(x, y)`, Gaussian velocity noise of scale 0.1 (as gymnasium and HIRO). Observation: `qpos (15) + qvel (14)`. Walls stop the ant through
/// physics contacts.
pub struct AntAgent {
    sim: Sim,
}

impl AntAgent {
    /// The ant of `assets` in `maze`, as `model`.
    pub fn new(maze: &Maze, assets: &Assets, model: AntModel) -> Result<Self> {
        let mut xml = assets.read(ANT_ASSET)?;
        let walls = format!("{}</worldbody>", maze.walls_mjcf(0.5 * maze.scale()));
        xml = replace_exactly(&xml, "</worldbody>", &walls, 1)?;
        if model == AntModel::Hiro {
            // HIRO's ant: twice gymnasium's physics step, a fifth of its motor strength.
            xml = replace_exactly(&xml, r#"timestep="0.01""#, r#"timestep="0.02""#, 1)?;
            xml = replace_exactly(&xml, r#"gear="150""#, r#"gear="30""#, 8)?;
        }
        let sim = compile_xml(&xml, "ant maze")?;
        let m = sim.model();
        object_id(m, MjtObjBase::mjOBJ_BODY, "torso")?;
        let (nq, nv, nu) = (m.ffi().nq, m.ffi().nv, m.ffi().nu);
        if (nq, nv, nu) != (15, 14, 8) {
            return Err(Error::runtime(format!(
                "{ANT_ASSET}: expected nq 15, nv 14, nu 8, found {nq}, {nv}, {nu}"
            )));
        }
        Ok(AntAgent { sim })
    }
}

/// `xml` with each of the `count` occurrences of `from` replaced by `to`; an asset of another
/// shape (another count) is an error rather than a silently different model.
fn replace_exactly(xml: &str, from: &str, to: &str, count: usize) -> Result<String> {
    let found = xml.matches(from).count();
    if found != count {
        return Err(Error::runtime(format!("{ANT_ASSET}: expected {from} {count} time(s), found {found}")));
    }
    Ok(xml.replace(from, to))
}

impl MazeAgent for AntAgent {
    /// Legs span about ±0.9 along x and y at the reset pose (hips at ±45° from the axes).
    const CLEARANCE: f32 = 1.0;
    const OBS_DIM: usize = 30;

    fn action_space(&self) -> ActionSpace {
        let range = self.sim.model().actuator_ctrlrange();
        ActionSpace::Continuous(BoxSpace {
            low: range.iter().map(|r| r[0] as f32).collect(),
            high: range.iter().map(|r| r[1] as f32).collect(),
        })
    }

    fn place(&mut self, at: Point, rng: &mut Rng) {
        self.sim.reset();
        let qpos = self.sim.qpos_mut();
        qpos[..2].copy_from_slice(&[f64::from(at[0]), f64::from(at[1])]);
        for q in &mut qpos[2..] {
            *q += rng.random_range(-ANT_RESET_NOISE..ANT_RESET_NOISE);
        }
        for v in self.sim.qvel_mut() {
            *v = ANT_RESET_NOISE * rng.sample::<f64, _>(StandardNormal);
        }
        self.sim.forward();
    }

    fn act(&mut self, action: &[f32]) {
        for (c, a) in self.sim.ctrl_mut().iter_mut().zip(action) {
            *c = f64::from(*a);
        }
        for _ in 0..ANT_FRAME_SKIP {
            self.sim.step();
        }
    }

    fn sim(&self) -> &Sim {
        &self.sim
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{Action, RewardKind, make};
    use crate::rng::rng;

    fn point() -> PointMaze {
        PointMaze::pointmaze(&EnvConfig::default()).unwrap()
    }

    fn ant(task: MazeTask) -> AntMaze {
        AntMaze::with_assets(task, &Assets::from_env().unwrap(), &EnvConfig::default()).unwrap()
    }

    /// L∞ distance from `p` to the nearest wall cell of `maze`.
    fn wall_gap(maze: &Maze, p: Point) -> f32 {
        maze.layout()
            .wall_cells()
            .map(|c| {
                let w = maze.cell_rect(c);
                let dx = (w.min[0] - p[0]).max(p[0] - w.max[0]);
                let dy = (w.min[1] - p[1]).max(p[1] - w.max[1]);
                dx.max(dy)
            })
            .fold(f32::INFINITY, f32::min)
    }

    fn random_actions(env: &mut dyn GoalEnv, r: &mut Rng, n: usize) -> Vec<Observation> {
        let ActionSpace::Continuous(b) = env.spec().action.clone() else { unreachable!() };
        (0..n)
            .map(|_| {
                let a: Vec<f32> = b.low.iter().zip(&b.high).map(|(l, h)| r.random_range(*l..=*h)).collect();
                env.step(Action::Continuous(&a)).observation
            })
            .collect()
    }

    #[test]
    fn specs_and_registry() {
        let p = point();
        let s = p.spec();
        assert_eq!((s.name.as_str(), s.obs_dim(), s.goal_dim(), s.action.dim()), ("pointmaze", 7, 2, 2));
        assert_eq!((s.train_horizon, s.test_horizon, s.delta), (200, 500, 2.5));
        assert_eq!(
            s.action,
            ActionSpace::Continuous(BoxSpace { low: vec![-1.0, -0.25], high: vec![1.0, 0.25] })
        );
        assert_eq!(s.goal, BoxSpace { low: vec![-6.0, -6.0], high: vec![14.0, 14.0] });
        let expected = [
            ("antmaze", 200, 500, 2.5, [0.0, 8.0]),
            ("antmaze-large", 500, 500, 5.0, [0.0, 16.0]),
            ("antmaze-complex", 500, 1500, 5.0, [32.0, 16.0]),
        ];
        for (name, train, test, delta, goal) in expected {
            let env = make(name, &EnvConfig { reward: RewardKind::Dense, ..Default::default() }).unwrap();
            let s = env.spec();
            assert_eq!((s.name.as_str(), s.obs_dim(), s.goal_dim(), s.action.dim()), (name, 30, 2, 8));
            assert_eq!(
                (s.train_horizon, s.test_horizon, s.delta, s.reward),
                (train, test, delta, RewardKind::Dense)
            );
            assert_eq!(s.action, ActionSpace::Continuous(BoxSpace::uniform(8, -1.0, 1.0)));
            assert!(env.oracle().is_some());
            let mut env = env;
            let o = env.reset(Mode::Test, &mut rng(0, 0));
            assert_eq!(o.desired_goal, goal.to_vec(), "{name}");
            assert_eq!(o.achieved_goal, vec![0.0, 0.0], "{name}");
        }
        assert_eq!(make("pointmaze", &EnvConfig::default()).unwrap().spec().name, "pointmaze");
        // The ant model is a key of the AntMaze envs only.
        let gymnasium = EnvConfig { ant: Some(AntModel::Gymnasium), ..Default::default() };
        assert!(matches!(make("pointmaze", &gymnasium), Err(Error::Input(_))));
        assert!(make("antmaze-large", &gymnasium).is_ok());
    }

    #[test]
    fn train_horizon_shortens_training_episodes_only() {
        let short = EnvConfig { train_horizon: Some(200), ..Default::default() };
        let mut env = make("pointmaze", &short).unwrap();
        assert_eq!((env.spec().horizon(Mode::Train), env.spec().horizon(Mode::Test)), (200, 500));
        // The episode ends (truncated) at the 200th training step and not before.
        env.reset(Mode::Train, &mut rng(0, 0));
        let ends: Vec<bool> = (0..200).map(|_| env.step(Action::Continuous(&[0.0, 0.0])).truncated).collect();
        assert_eq!(ends.iter().position(|&e| e), Some(199));
        let long = EnvConfig { train_horizon: Some(700), ..Default::default() };
        let env = make("pointmaze", &long).unwrap();
        // The time feature's bound follows the longest episode.
        assert_eq!(env.spec().observation.high[6], 700.0 * TIME_SCALE);
        assert!(matches!(make("reach2d", &short), Err(Error::Input(_))));
        let zero = EnvConfig { train_horizon: Some(0), ..Default::default() };
        assert!(matches!(make("antmaze", &zero), Err(Error::Input(_))));
    }

    #[test]
    fn level_goals_and_fixed_starts() {
        let mut p = point();
        assert_eq!(p.test_levels(), LEVELS);
        for level in 1..=LEVELS {
            p.set_test_level(Some(level)).unwrap();
            for seed in 0..5 {
                let o = p.reset(Mode::Test, &mut rng(seed, 0));
                assert_eq!(o.achieved_goal, vec![0.0, 0.0]);
                assert_eq!(p.goal_level(&o.desired_goal), Some(level), "goal {:?}", o.desired_goal);
            }
        }
        assert!(matches!(p.set_test_level(Some(0)), Err(Error::Input(_))));
        assert!(matches!(p.set_test_level(Some(LEVELS + 1)), Err(Error::Input(_))));
        // Back to the usual test goal: the farthest cell, the top level.
        p.set_test_level(None).unwrap();
        let o = p.reset(Mode::Test, &mut rng(0, 0));
        assert_eq!((o.desired_goal.clone(), p.goal_level(&o.desired_goal)), (vec![0.0, 8.0], Some(LEVELS)));

        let fixed = EnvConfig { fixed_start: true, ..Default::default() };
        let mut f = make("pointmaze", &fixed).unwrap();
        for seed in 0..3 {
            let o = f.reset(Mode::Train, &mut rng(seed, 0));
            assert_eq!((o.achieved_goal, o.desired_goal), (vec![0.0, 0.0], vec![0.0, 8.0]));
        }
        assert!(matches!(make("reach2d", &fixed), Err(Error::Input(_))));
        assert!(matches!(
            make("reach2d", &EnvConfig::default()).unwrap().set_test_level(Some(1)),
            Err(Error::Input(_))
        ));
    }

    #[test]
    fn a_missing_ant_asset_says_to_run_setup() {
        let empty = tempfile::tempdir().unwrap();
        let assets = Assets::at(empty.path()).unwrap();
        let err = AntMaze::with_assets(MazeTask::antmaze(), &assets, &EnvConfig::default()).err().unwrap();
        assert!(matches!(err, Error::Input(_)), "{err}");
        assert!(err.to_string().contains("make setup"), "{err}");
    }

    #[test]
    fn resets_land_in_free_space() {
        let mut p = point();
        let mut a = ant(MazeTask::antmaze_complex());
        let mut r = rng(3, 0);
        for env in [&mut p as &mut dyn GoalEnv, &mut a] {
            for _ in 0..300 {
                let o = env.reset(Mode::Train, &mut r);
                assert_eq!(&o.obs[..2], &o.achieved_goal[..]);
                assert_eq!(*o.obs.last().unwrap(), 0.0);
                // Start and goal are both in free space and connected.
                assert!(env.oracle().unwrap().distance(&o.achieved_goal, &o.desired_goal).is_finite());
            }
        }
        for _ in 0..300 {
            p.reset(Mode::Train, &mut r);
            assert!(wall_gap(p.maze(), p.position()) >= PointAgent::CLEARANCE - 1e-5);
            assert!(wall_gap(p.maze(), p.goal()) >= PointAgent::CLEARANCE - 1e-5);
            a.reset(Mode::Train, &mut r);
            assert!(wall_gap(a.maze(), a.position()) >= AntAgent::CLEARANCE - 1e-5);
            assert!(wall_gap(a.maze(), a.goal()) >= AntAgent::CLEARANCE - 1e-5);
        }
        let o = p.reset(Mode::Test, &mut r);
        assert_eq!((o.achieved_goal, o.desired_goal), (vec![0.0, 0.0], vec![0.0, 8.0]));
        assert!(p.reset_to(Mode::Train, [0.0, 4.0], [0.0, 0.0], &mut r).is_err());
        assert!(p.reset_to(Mode::Train, [0.0, 1.6], [0.0, 0.0], &mut r).is_err()); // within the clearance
        assert!(p.reset_to(Mode::Train, [0.0, 1.4], [0.0, 0.0], &mut r).is_ok());
    }

    #[test]
    fn deterministic_under_a_seed() {
        for make_env in [|| Box::new(point()) as Box<dyn GoalEnv>, || Box::new(ant(MazeTask::antmaze())) as _]
        {
            let run = |seed: u64| {
                let mut env = make_env();
                let mut r = rng(seed, 0);
                let first = env.reset(Mode::Train, &mut r);
                let mut trace = random_actions(env.as_mut(), &mut r, 50);
                trace.insert(0, first);
                trace
            };
            assert_eq!(run(7), run(7));
            assert_ne!(run(7), run(8));
        }
    }

    #[test]
    fn the_point_stops_at_walls_and_slides_along_them() {
        let mut env = point();
        let mut r = rng(0, 0);
        env.reset_to(Mode::Train, [0.0, 0.0], [8.0, 8.0], &mut r).unwrap();
        // Face +y (the wall above the start corridor is at y = 2) and drive forward.
        env.agent.sim.qpos_mut()[2] = std::f64::consts::FRAC_PI_2;
        for _ in 0..20 {
            let s = env.step(Action::Continuous(&[1.0, 0.0]));
            assert!(s.observation.obs[1] <= 2.0 - PointAgent::CLEARANCE + 1e-6);
        }
        assert!((env.position()[1] - (2.0 - PointAgent::CLEARANCE)).abs() < 1e-5);
        assert!(env.position()[0].abs() < 1e-6);
        // Heading diagonally into the wall: the blocked y stays, x keeps moving (sliding).
        env.agent.sim.qpos_mut()[2] = std::f64::consts::FRAC_PI_4;
        let before = env.position();
        let s = env.step(Action::Continuous(&[1.0, 0.0]));
        assert!((s.observation.obs[0] - before[0] - 0.2 * std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-5);
        assert_eq!(s.observation.obs[1], before[1]);
        // Velocities stay zero: the physics never sees a contact.
        assert_eq!(&s.observation.obs[3..6], &[0.0, 0.0, 0.0]);
        // A long random walk never brings the sphere closer to a wall than its radius.
        env.reset(Mode::Train, &mut r);
        for o in random_actions(&mut env, &mut r, 5000) {
            assert!(wall_gap(env.maze(), [o.obs[0], o.obs[1]]) >= POINT_RADIUS, "{:?}", o.obs);
            assert!(o.obs[2].abs() <= std::f32::consts::PI);
        }
    }

    #[test]
    fn the_point_moves_as_specified() {
        let mut env = point();
        env.reset_to(Mode::Train, [0.0, 0.0], [8.0, 0.0], &mut rng(0, 0)).unwrap();
        env.agent.sim.qpos_mut()[2] = 0.0;
        // Turn limits clip to ±0.25 and forward to ±1.
        let s = env.step(Action::Continuous(&[5.0, 1.0]));
        let h = 0.25f32;
        assert!((s.observation.obs[2] - h).abs() < 1e-6);
        assert!((s.observation.obs[0] - 0.2 * h.cos()).abs() < 1e-6);
        assert!((s.observation.obs[1] - 0.2 * h.sin()).abs() < 1e-6);
        assert!((s.observation.obs[6] - 1e-3).abs() < 1e-9);
        assert_eq!(s.observation.achieved_goal, s.observation.obs[..2].to_vec());
    }

    #[test]
    fn the_ant_is_stopped_by_walls() {
        let mut env = ant(MazeTask::antmaze());
        let mut r = rng(5, 0);
        // Start in the first corridor under the inner wall (y = 2), pushed hard towards +y.
        env.reset_to(Mode::Train, [2.0, 0.0], [8.0, 8.0], &mut r).unwrap();
        let torso = object_id(env.agent.sim.model(), MjtObjBase::mjOBJ_BODY, "torso").unwrap();
        let mut closest = f32::INFINITY;
        for _ in 0..200 {
            env.agent.sim.xfrc_applied_mut()[torso][1] = 50.0;
            let a: Vec<f32> = (0..8).map(|_| r.random_range(-1.0..=1.0)).collect();
            let s = env.step(Action::Continuous(&a));
            let p = [s.observation.obs[0], s.observation.obs[1]];
            closest = closest.min(wall_gap(env.maze(), p));
        }
        // The torso sphere (radius 0.25) reached the wall and stayed outside it.
        assert!(closest < 0.6, "never reached the wall: {closest}");
        assert!(closest > 0.15, "the torso went into the wall: {closest}");
        // Random behaviour anywhere never puts the torso inside a wall.
        for _ in 0..3 {
            env.reset(Mode::Train, &mut r);
            for o in random_actions(&mut env, &mut r, 200) {
                assert!(wall_gap(env.maze(), [o.obs[0], o.obs[1]]) > 0.15);
            }
        }
    }

    fn ant_as(model: AntModel) -> AntMaze {
        let config = EnvConfig { ant: Some(model), ..Default::default() };
        AntMaze::with_assets(MazeTask::antmaze(), &Assets::from_env().unwrap(), &config).unwrap()
    }

    #[test]
    fn the_ant_models_differ_in_motors_and_physics_step() {
        for (model, timestep, gear) in [(AntModel::Hiro, 0.02, 30.0), (AntModel::Gymnasium, 0.01, 150.0)] {
            let env = ant_as(model);
            let m = env.agent.sim.model();
            assert_eq!(m.opt().timestep, timestep, "{model:?}");
            assert_eq!(m.actuator_gear().len(), 8);
            assert!(m.actuator_gear().iter().all(|g| g[0] == gear), "{model:?}");
            // Controls stay in [−1, 1] for both: only the torque per unit of control differs.
            assert_eq!(env.spec().action, ActionSpace::Continuous(BoxSpace::uniform(8, -1.0, 1.0)));
        }
        // Unset means HIRO's, the paper's ant.
        assert_eq!(ant(MazeTask::antmaze()).agent.sim.model().opt().timestep, 0.02);
    }

    /// How many of `episodes` 500-step episodes of uniformly random controls, from random train
    /// starts, put the ant on its back (torso up-axis pointing down) at some step.
    fn flipped_episodes(model: AntModel, episodes: usize) -> usize {
        let mut env = ant_as(model);
        let mut r = rng(11, 0);
        (0..episodes)
            .filter(|_| {
                env.reset(Mode::Train, &mut r);
                // qpos[3..7] is the torso quaternion (w, x, y, z); its up-axis z is 1 − 2(x² + y²).
                random_actions(&mut env, &mut r, 500)
                    .iter()
                    .any(|o| 1.0 - 2.0 * (o.obs[4].powi(2) + o.obs[5].powi(2)) < 0.0)
            })
            .count()
    }

    #[test]
    fn random_controls_flip_gymnasiums_ant_but_not_hiros() {
        // Measured over 40 free-space episodes: HIRO's ant never flipped, gymnasium's ended on its
        // back in 65% of them under HER's exploration and more under uniform controls.
        assert_eq!(flipped_episodes(AntModel::Hiro, 10), 0);
        let gymnasium = flipped_episodes(AntModel::Gymnasium, 10);
        assert!(gymnasium >= 3, "gymnasium's ant flipped in only {gymnasium} of 10 episodes");
    }

    #[test]
    fn success_exactly_at_the_threshold() {
        let mut env = point();
        let mut r = rng(0, 0);
        env.reset_to(Mode::Train, [0.0, 0.0], [2.5, 0.0], &mut r).unwrap();
        let s = env.step(Action::Continuous(&[0.0, 0.0]));
        assert_eq!(env.position(), [0.0, 0.0]);
        assert!(s.is_success);
        assert_eq!(s.reward, 0.0);
        env.reset_to(Mode::Train, [0.0, 0.0], [2.5001, 0.0], &mut r).unwrap();
        let s = env.step(Action::Continuous(&[0.0, 0.0]));
        assert!(!s.is_success);
        assert_eq!(s.reward, -1.0);
        let a = ant(MazeTask::antmaze_large());
        assert!(a.is_success(&[0.0, 0.0], &[3.0, 4.0]));
        assert!(!a.is_success(&[0.0, 0.0], &[3.0, 4.001]));
        assert_eq!(a.compute_reward(&[0.0, 0.0], &[3.0, 4.0]), 0.0);
    }

    #[test]
    fn horizons_and_oracle() {
        let mut env = point();
        for (mode, horizon) in [(Mode::Train, 200), (Mode::Test, 500)] {
            env.reset(mode, &mut rng(0, 0));
            for i in 1..=horizon {
                let s = env.step(Action::Continuous(&[0.5, 0.1]));
                assert_eq!(s.truncated, i == horizon);
                assert!((s.observation.obs[6] - i as f32 * 1e-3).abs() < 1e-6);
            }
        }
        let o = env.oracle().unwrap();
        assert!((o.distance(&[0.0, 0.0], &[0.0, 8.0]) - (2.0 * 40f32.sqrt() + 4.0)).abs() < 1e-4);
    }

    #[test]
    #[should_panic(expected = "2-d actions")]
    fn wrong_action_length_panics() {
        let mut env = point();
        env.reset(Mode::Train, &mut rng(0, 0));
        env.step(Action::Continuous(&[0.0; 8]));
    }

    #[test]
    fn walls_mjcf_has_one_box_per_wall_cell_and_compiles() {
        let m = Maze::u_maze(4.0);
        let walls = m.walls_mjcf(2.0);
        assert_eq!(walls.matches("<geom").count(), 18);
        assert!(walls.contains(r#"name="wall_2_2" type="box" pos="4 4 1" size="2 2 1""#), "{walls}");
        let xml = format!("<mujoco><worldbody>{walls}</worldbody></mujoco>");
        let sim = compile_xml(&xml, "walls").unwrap();
        assert_eq!(sim.model().ffi().ngeom, 18);
    }
}
