//! Fetch: `fetch-push` (gymnasium-robotics' FetchPush-v4) and `fetch-reach-blocked` (the
//! paper's BlockedFetchReach: FetchReach-v4 with two blocks in the workspace), on the
//! gymnasium-robotics Fetch models from the assets folder.
//!
//! What follows gymnasium-robotics (`MujocoFetchEnv`) step by step:
//! - Setup, once per env: the mocap weld's relative pose reset to the identity, the task's
//!   `initial_qpos`, the mocap put at the grip site plus `(−0.498, 0.005, −0.431 + extra height)` with
//!   orientation `(1, 0, 1, 0)`, then 10 × 20 physics steps for the gripper to settle; the
//!   settled grip position (and for push the block's height) anchor the start and goal
//!   distributions, and the settled state is what every episode starts from.
//! - Reset: `mj_resetData`, the settled time/qpos/qvel; push puts the block at the settled
//!   gripper's `(x, y)` plus uniform `±0.15`, redrawn until 0.1 away from it.
//! - Action `(dx, dy, dz, grip) ∈ [−1, 1]⁴`: the mocap is moved onto the gripper body, then by
//!   `0.05·(dx, dy, dz)`, its quaternion offset by `(1, 0, 1, 0)`; 20 physics steps (n_substeps);
//!   the gripper is blocked (both tasks), so `grip` has no effect and the fingers are reset to 0.
//! - Observation: grip position, [block position, block − grip, ] finger positions, [block
//!   Euler angles, block linear velocity relative to the grip, block angular velocity, ] grip
//!   linear velocity, finger velocities, velocities times the env step (0.04 s): 10 values for
//!   reach, 25 for push. Achieved goal: the grip position (reach) or the block position (push).
//! - Goals: the settled grip position plus uniform `±0.15` per axis; push puts the goal at the
//!   block's height on the table. Train and test modes share these distributions. δ = 0.05
//!   (success at distance ≤ δ, where gymnasium uses `<`); horizon 50.
//!
//! BlockedFetchReach adds [`BLOCKS`]: two thin walls standing on the table, 15 cm tall, one
//! across the goal region in front of the gripper and one along its side, so that about a sixth
//! of the goals sit behind a wall and are reached by lifting the gripper over it. Goals inside
//! a block or within [`BLOCK_MARGIN`] of it are redrawn. The arm settles from a pose that cuts
//! through the walls, so it settles without them and the settled state moves into the model
//! with them.
use rand::Rng as _;

use super::sim::{Assets, Clock, Sim, clipped_action, object_id};
use super::{Action, ActionSpace, BoxSpace, EnvConfig, EnvSpec, GoalEnv, Mode, Observation, Step};
use crate::error::{Error, Result};
use crate::rng::Rng;
use mujoco_rs::prelude::*;

/// The Fetch models' folder inside the assets folder.
pub const FETCH_DIR: &str = "gymnasium_robotics/envs/assets/fetch";
/// A mesh the Fetch models load, checked up front so a missing one names `make setup`.
const FETCH_MESH: &str = "gymnasium_robotics/envs/assets/stls/fetch/base_link_collision.stl";
/// Physics steps per env step.
pub const N_SUBSTEPS: usize = 20;
/// Settling: env steps' worth of physics before the first episode.
const SETTLE_STEPS: usize = 10;
/// Largest mocap move per step and action unit.
pub const MAX_MOVE: f64 = 0.05;
/// Half-width of the goal box around the settled grip position.
pub const TARGET_RANGE: f64 = 0.15;
/// Half-width of the block's start box around the settled grip position (push).
pub const OBJECT_RANGE: f64 = 0.15;
/// The block starts at least this far (in x, y) from the gripper (push).
pub const OBJECT_MIN_OFFSET: f64 = 0.1;
/// Success threshold.
pub const DELTA: f32 = 0.05;
/// Episode length in both modes.
pub const HORIZON: u32 = 50;
/// The gripper's fixed orientation, as gymnasium-robotics writes it.
const GRIPPER_ROTATION: [f64; 4] = [1.0, 0.0, 1.0, 0.0];
/// Goals of BlockedFetchReach keep this distance from the blocks.
pub const BLOCK_MARGIN: f64 = 0.03;

/// An axis-aligned box added to the Fetch workspace.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Block {
    /// Centre (world coordinates, metres).
    pub center: [f64; 3],
    /// Half extents.
    pub half_size: [f64; 3],
}

impl Block {
    /// Whether `p` is inside the block grown by `margin`.
    pub fn contains(&self, p: [f64; 3], margin: f64) -> bool {
        (0..3).all(|k| (p[k] - self.center[k]).abs() <= self.half_size[k] + margin)
    }
}

/// BlockedFetchReach's blocks, standing on the table top (z = 0.4), 15 cm tall and 2 cm thick.
/// The gripper settles at about (1.342, 0.749, 0.535), fingertips below the walls' top and 6 cm
/// from both; goals fill that ±0.15.
/// - Front wall across the whole goal region's width, x ∈ [1.40, 1.42]: goals beyond it (with
///   the margin, x > 1.45) and below its top (z < 0.55) are reached over the wall.
/// - Side wall from the goal region's near edge to the front wall, y ∈ [0.67, 0.69]: goals on
///   its far side (y < 0.64) below its top are reached over it.
///
/// About a sixth of the goals are behind a wall.
pub const BLOCKS: [Block; 2] = [
    Block { center: [1.41, 0.75, 0.475], half_size: [0.01, 0.15, 0.075] },
    Block { center: [1.295, 0.68, 0.475], half_size: [0.105, 0.01, 0.075] },
];

/// What sets the Fetch tasks apart.
#[derive(Clone, Debug)]
pub struct FetchTask {
    /// Registry name.
    pub name: &'static str,
    /// Model file inside [`FETCH_DIR`].
    pub model: &'static str,
    /// Joint positions set before settling (gymnasium-robotics' `initial_qpos`).
    pub initial_qpos: Vec<(&'static str, Vec<f64>)>,
    /// Height of the settled gripper above its default target.
    pub gripper_extra_height: f64,
    /// Whether there is a block to push (the achieved goal is then the block's position).
    pub has_object: bool,
    /// Boxes added to the workspace.
    pub blocks: Vec<Block>,
}

impl FetchTask {
    /// BlockedFetchReach: FetchReach-v4 plus [`BLOCKS`].
    pub fn reach_blocked() -> Self {
        FetchTask {
            name: "fetch-reach-blocked",
            model: "reach.xml",
            initial_qpos: vec![
                ("robot0:slide0", vec![0.4049]),
                ("robot0:slide1", vec![0.48]),
                ("robot0:slide2", vec![0.0]),
            ],
            gripper_extra_height: 0.2,
            has_object: false,
            blocks: BLOCKS.to_vec(),
        }
    }

    /// FetchPush-v4.
    pub fn push() -> Self {
        FetchTask {
            name: "fetch-push",
            model: "push.xml",
            initial_qpos: vec![
                ("robot0:slide0", vec![0.405]),
                ("robot0:slide1", vec![0.48]),
                ("robot0:slide2", vec![0.0]),
                ("object0:joint", vec![1.25, 0.53, 0.4, 1.0, 0.0, 0.0, 0.0]),
            ],
            gripper_extra_height: 0.0,
            has_object: true,
            blocks: Vec::new(),
        }
    }
}

/// Model indices the env reads each step.
#[derive(Clone, Copy, Debug)]
struct Ids {
    grip: usize,
    gripper_body: usize,
    mocap: usize,
    /// qpos and qvel addresses of the right and left fingers (gymnasium's joint order).
    fingers: [(usize, usize); 2],
    /// The block's site and its joint's qpos address (push only).
    object: Option<(usize, usize)>,
}

/// The state every episode starts from.
#[derive(Clone, Debug)]
struct Settled {
    time: f64,
    qpos: Vec<f64>,
    qvel: Vec<f64>,
    grip: [f64; 3],
    /// The block's resting height (push).
    object_z: f64,
}

/// A Fetch env (see the module docs).
pub struct Fetch {
    spec: EnvSpec,
    sim: Sim,
    ids: Ids,
    settled: Settled,
    blocks: Vec<Block>,
    goal: [f32; 3],
    clock: Clock,
}

fn qpos_address(model: &MjModel, joint: &str) -> Result<usize> {
    Ok(model.jnt_qposadr()[object_id(model, MjtObjBase::mjOBJ_JOINT, joint)?] as usize)
}

fn dof_address(model: &MjModel, joint: &str) -> Result<usize> {
    Ok(model.jnt_dofadr()[object_id(model, MjtObjBase::mjOBJ_JOINT, joint)?] as usize)
}

/// gymnasium-robotics' `mat2euler` of a row-major rotation matrix.
fn mat2euler(m: &[f64; 9]) -> [f64; 3] {
    let at = |r: usize, c: usize| m[3 * r + c];
    let cy = at(2, 2).hypot(at(1, 2));
    if cy > 4.0 * f64::EPSILON {
        [-at(1, 2).atan2(at(2, 2)), -(-at(0, 2)).atan2(cy), -at(0, 1).atan2(at(0, 0))]
    } else {
        [0.0, -(-at(0, 2)).atan2(cy), -(-at(1, 0)).atan2(at(1, 1))]
    }
}

impl Fetch {
    /// The env of `task` with the Fetch models from `assets`.
    pub fn with_assets(task: FetchTask, assets: &Assets, config: &EnvConfig) -> Result<Self> {
        let path = assets.file(&format!("{FETCH_DIR}/{}", task.model))?;
        assets.file(FETCH_MESH)?;
        // The arm settles from a pose that cuts through the blocks, so it settles in the model
        // without them (exactly FetchReach's) and the state moves into the blocked model, whose
        // coordinates are the same (the blocks are static).
        let mut sim = Self::load(&path, &[])?;
        let ids = Self::ids(sim.model(), task.has_object)?;
        let settled = Self::settle(&mut sim, &task, &ids)?;
        if !task.blocks.is_empty() {
            sim = Self::load(&path, &task.blocks)?;
        }
        let obs_dim = if task.has_object { 25 } else { 10 };
        let spec = EnvSpec {
            name: task.name.to_string(),
            observation: BoxSpace::uniform(obs_dim, f32::NEG_INFINITY, f32::INFINITY),
            goal: BoxSpace::uniform(3, f32::NEG_INFINITY, f32::INFINITY),
            action: ActionSpace::Continuous(BoxSpace::uniform(4, -1.0, 1.0)),
            train_horizon: HORIZON,
            test_horizon: HORIZON,
            delta: DELTA,
            reward: config.reward,
        };
        Ok(Fetch { spec, sim, ids, settled, blocks: task.blocks, goal: [0.0; 3], clock: Clock::default() })
    }

    /// The model at `path` with `blocks` added to its world and the mocap weld's relative pose
    /// reset to the identity (gymnasium-robotics' `reset_mocap_welds`).
    fn load(path: &std::path::Path, blocks: &[Block]) -> Result<Sim> {
        let mut spec = MjSpec::from_xml(path)
            .map_err(|e| Error::runtime(format!("MuJoCo could not parse {}: {e}", path.display())))?;
        for (k, b) in blocks.iter().enumerate() {
            spec.world_body_mut()
                .add_geom()
                .with_name(&format!("block{k}"))
                .with_type(MjtGeomBase::mjGEOM_BOX)
                .with_pos(b.center)
                .with_size(b.half_size)
                .with_contype(1)
                .with_conaffinity(1)
                .with_rgba([0.6, 0.3, 0.2, 1.0]);
        }
        let model =
            spec.compile().map_err(|e| Error::runtime(format!("MuJoCo rejected {}: {e}", path.display())))?;
        let mut sim = MjData::new(Box::new(model));
        let welds: Vec<usize> = (0..sim.model().eq_type().len())
            .filter(|&i| sim.model().eq_type()[i] == MjtEq::mjEQ_WELD)
            .collect();
        // SAFETY: only values change (no size, index or address table of the model does), and a
        // weld's data are plain numbers (anchor, relative pose) for which the identity is valid.
        let eq_data = unsafe { sim.model_mut().eq_data_mut() };
        for i in welds {
            eq_data[i][..7].copy_from_slice(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        }
        Ok(sim)
    }

    fn ids(m: &MjModel, has_object: bool) -> Result<Ids> {
        let mocap_body = object_id(m, MjtObjBase::mjOBJ_BODY, "robot0:mocap")?;
        let mocap = usize::try_from(m.body_mocapid()[mocap_body])
            .map_err(|_| Error::runtime("robot0:mocap is not a mocap body"))?;
        let finger = |name: &str| Ok::<_, Error>((qpos_address(m, name)?, dof_address(m, name)?));
        let object = if has_object {
            Some((object_id(m, MjtObjBase::mjOBJ_SITE, "object0")?, qpos_address(m, "object0:joint")?))
        } else {
            None
        };
        Ok(Ids {
            grip: object_id(m, MjtObjBase::mjOBJ_SITE, "robot0:grip")?,
            gripper_body: object_id(m, MjtObjBase::mjOBJ_BODY, "robot0:gripper_link")?,
            mocap,
            fingers: [finger("robot0:r_gripper_finger_joint")?, finger("robot0:l_gripper_finger_joint")?],
            object,
        })
    }

    /// gymnasium-robotics' `_env_setup` after the weld reset: initial joints, gripper settling.
    fn settle(sim: &mut Sim, task: &FetchTask, ids: &Ids) -> Result<Settled> {
        for (joint, value) in &task.initial_qpos {
            let at = qpos_address(sim.model(), joint)?;
            sim.qpos_mut()[at..at + value.len()].copy_from_slice(value);
        }
        sim.forward();
        let grip = sim.site_xpos()[ids.grip];
        let offset = [-0.498, 0.005, -0.431 + task.gripper_extra_height];
        sim.mocap_pos_mut()[ids.mocap] = std::array::from_fn(|k| grip[k] + offset[k]);
        sim.mocap_quat_mut()[ids.mocap] = GRIPPER_ROTATION;
        for _ in 0..SETTLE_STEPS * N_SUBSTEPS {
            sim.step();
        }
        Ok(Settled {
            time: sim.time(),
            qpos: sim.qpos().to_vec(),
            qvel: sim.qvel().to_vec(),
            grip: sim.site_xpos()[ids.grip],
            object_z: ids.object.map_or(0.0, |(site, _)| sim.site_xpos()[site][2]),
        })
    }

    /// The simulation (e.g. to time raw physics steps on the same model).
    pub fn sim(&self) -> &Sim {
        &self.sim
    }

    /// The settled grip position, centre of the goal distribution.
    pub fn initial_grip(&self) -> [f64; 3] {
        self.settled.grip
    }

    /// The grip site's position.
    pub fn grip(&self) -> [f64; 3] {
        self.sim.site_xpos()[self.ids.grip]
    }

    /// The block's position (push).
    pub fn object(&self) -> Option<[f64; 3]> {
        self.ids.object.map(|(site, _)| self.sim.site_xpos()[site])
    }

    /// The blocks in the workspace.
    pub fn blocks(&self) -> &[Block] {
        &self.blocks
    }

    /// The episode's goal.
    pub fn goal(&self) -> [f32; 3] {
        self.goal
    }

    /// Start an episode in `mode` towards `goal`, with the block (push) at `(x, y)` `object`.
    pub fn reset_to(&mut self, mode: Mode, object: Option<[f64; 2]>, goal: [f32; 3]) -> Observation {
        let s = &self.settled;
        self.sim.reset();
        self.sim.set_time(s.time);
        self.sim.qpos_mut().copy_from_slice(&s.qpos);
        self.sim.qvel_mut().copy_from_slice(&s.qvel);
        if let (Some((_, at)), Some(xy)) = (self.ids.object, object) {
            self.sim.qpos_mut()[at..at + 2].copy_from_slice(&xy);
        }
        self.sim.forward();
        self.goal = goal;
        self.clock.start(mode);
        self.observe()
    }

    fn sample_goal(&self, rng: &mut Rng) -> [f32; 3] {
        loop {
            let mut g = self.settled.grip.map(|c| c + rng.random_range(-TARGET_RANGE..TARGET_RANGE));
            if self.ids.object.is_some() {
                g[2] = self.settled.object_z;
            }
            if !self.blocks.iter().any(|b| b.contains(g, BLOCK_MARGIN)) {
                return g.map(|v| v as f32);
            }
        }
    }

    fn sample_object(&self, rng: &mut Rng) -> [f64; 2] {
        let [gx, gy, _] = self.settled.grip;
        loop {
            let xy = [gx, gy].map(|c| c + rng.random_range(-OBJECT_RANGE..OBJECT_RANGE));
            if (xy[0] - gx).hypot(xy[1] - gy) >= OBJECT_MIN_OFFSET {
                return xy;
            }
        }
    }

    fn observe(&self) -> Observation {
        let sim = &self.sim;
        let dt = N_SUBSTEPS as f64 * sim.model().opt().timestep;
        let grip = sim.site_xpos()[self.ids.grip];
        let grip_vel = sim.object_velocity(MjtObjBase::mjOBJ_SITE, self.ids.grip, false);
        let grip_velp: [f64; 3] = std::array::from_fn(|k| grip_vel[3 + k] * dt);
        let fingers = || self.ids.fingers.iter().map(|&(q, _)| sim.qpos()[q]);
        let mut obs: Vec<f32> = Vec::with_capacity(self.spec.obs_dim());
        let mut put = |values: &mut dyn Iterator<Item = f64>| obs.extend(values.map(|v| v as f32));
        put(&mut grip.into_iter());
        let mut achieved = grip;
        if let Some((site, _)) = self.ids.object {
            let pos = sim.site_xpos()[site];
            let v = sim.object_velocity(MjtObjBase::mjOBJ_SITE, site, false);
            achieved = pos;
            put(&mut pos.into_iter());
            put(&mut (0..3).map(|k| pos[k] - grip[k]));
            put(&mut fingers());
            put(&mut mat2euler(&sim.site_xmat()[site]).into_iter());
            put(&mut (0..3).map(|k| v[3 + k] * dt - grip_velp[k]));
            put(&mut (0..3).map(|k| v[k] * dt));
        } else {
            put(&mut fingers());
        }
        put(&mut grip_velp.into_iter());
        put(&mut self.ids.fingers.iter().map(|&(_, v)| sim.qvel()[v] * dt));
        Observation {
            obs,
            achieved_goal: achieved.map(|v| v as f32).to_vec(),
            desired_goal: self.goal.to_vec(),
        }
    }
}

impl GoalEnv for Fetch {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, mode: Mode, rng: &mut Rng) -> Observation {
        let object = self.ids.object.map(|_| self.sample_object(rng));
        let goal = self.sample_goal(rng);
        self.reset_to(mode, object, goal)
    }

    fn step(&mut self, action: Action<'_>) -> Step {
        let mut a = [0.0f32; 4];
        clipped_action(&self.spec, action, &mut a);
        let truncated = self.clock.tick(&self.spec);
        let (mocap, body) = (self.ids.mocap, self.ids.gripper_body);
        let (pos, quat) = (self.sim.xpos()[body], self.sim.xquat()[body]);
        self.sim.mocap_pos_mut()[mocap] = std::array::from_fn(|k| pos[k] + MAX_MOVE * f64::from(a[k]));
        self.sim.mocap_quat_mut()[mocap] = std::array::from_fn(|k| quat[k] + GRIPPER_ROTATION[k]);
        for _ in 0..N_SUBSTEPS {
            self.sim.step();
        }
        // The gripper is blocked: fingers back to closed, derived quantities recomputed.
        for &(q, _) in &self.ids.fingers {
            self.sim.qpos_mut()[q] = 0.0;
        }
        self.sim.forward();
        Step::scored(self, self.observe(), truncated)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{RewardKind, make};
    use crate::rng::rng;

    fn env(task: FetchTask) -> Fetch {
        Fetch::with_assets(task, &Assets::from_env().unwrap(), &EnvConfig::default()).unwrap()
    }

    fn push(env: &mut Fetch, a: [f32; 4], steps: usize) -> Vec<Step> {
        (0..steps).map(|_| env.step(Action::Continuous(&a))).collect()
    }

    #[test]
    fn specs_and_registry() {
        for (name, obs) in [("fetch-reach-blocked", 10), ("fetch-push", 25)] {
            let e = make(name, &EnvConfig { reward: RewardKind::Dense, ..Default::default() }).unwrap();
            let s = e.spec();
            assert_eq!((s.name.as_str(), s.obs_dim(), s.goal_dim(), s.action.dim()), (name, obs, 3, 4));
            assert_eq!(
                (s.train_horizon, s.test_horizon, s.delta, s.reward),
                (50, 50, 0.05, RewardKind::Dense)
            );
            assert_eq!(s.action, ActionSpace::Continuous(BoxSpace::uniform(4, -1.0, 1.0)));
        }
        let empty = tempfile::tempdir().unwrap();
        let err =
            Fetch::with_assets(FetchTask::push(), &Assets::at(empty.path()).unwrap(), &EnvConfig::default())
                .err()
                .unwrap();
        assert!(matches!(err, Error::Input(_)) && err.to_string().contains("make setup"), "{err}");
    }

    #[test]
    fn settles_where_gymnasium_robotics_does() {
        // The settled positions of gymnasium-robotics' procedure on these models (MuJoCo 3.17).
        let reach = env(FetchTask::reach_blocked());
        let g = reach.initial_grip();
        for (got, want) in g.iter().zip([1.34181, 0.74910, 0.53472]) {
            assert!((got - want).abs() < 1e-4, "reach grip {g:?}");
        }
        let p = env(FetchTask::push());
        let g = p.initial_grip();
        for (got, want) in g.iter().zip([1.36285, 0.74910, 0.41601]) {
            assert!((got - want).abs() < 1e-4, "push grip {g:?}");
        }
        assert!((p.settled.object_z - 0.42489).abs() < 1e-4, "{}", p.settled.object_z);
        // The blocks touch nothing in the settled state.
        assert!(!reach.blocks().iter().any(|b| b.contains(reach.initial_grip(), 0.05)));
        let mut reach = reach;
        reach.reset(Mode::Train, &mut rng(0, 0));
        let m = reach.sim.model();
        let blocks: Vec<i32> = (0..2)
            .map(|k| object_id(m, MjtObjBase::mjOBJ_GEOM, &format!("block{k}")).unwrap() as i32)
            .collect();
        assert!(!reach.sim.contact().iter().any(|c| c.geom.iter().any(|g| blocks.contains(g))));
    }

    #[test]
    fn resets_follow_the_standard_distributions_and_are_seeded() {
        let mut reach = env(FetchTask::reach_blocked());
        let mut p = env(FetchTask::push());
        let mut r = rng(2, 0);
        let mut behind = 0;
        for i in 0..400 {
            let mode = if i % 2 == 0 { Mode::Train } else { Mode::Test };
            let o = reach.reset(mode, &mut r);
            let c = reach.initial_grip();
            let goal = reach.goal().map(f64::from);
            assert!((0..3).all(|k| (goal[k] - c[k]).abs() <= TARGET_RANGE + 1e-6));
            assert!(!BLOCKS.iter().any(|b| b.contains(goal, BLOCK_MARGIN)), "goal {goal:?} in a block");
            behind += usize::from((goal[0] > 1.42 || goal[1] < 0.67) && goal[2] < 0.55);
            assert_eq!(o.obs.len(), 10);
            assert_eq!(&o.obs[..3], &o.achieved_goal[..]);
            let o = p.reset(mode, &mut r);
            let obj = p.object().unwrap();
            let c = p.initial_grip();
            assert!((obj[0] - c[0]).hypot(obj[1] - c[1]) >= OBJECT_MIN_OFFSET);
            assert!((0..2).all(|k| (obj[k] - c[k]).abs() <= OBJECT_RANGE));
            assert!((f64::from(p.goal()[2]) - p.settled.object_z).abs() < 1e-6);
            assert_eq!(&o.obs[3..6], &o.achieved_goal[..]);
            for k in 0..3 {
                assert!((o.obs[6 + k] - (o.obs[3 + k] - o.obs[k])).abs() < 1e-6);
            }
        }
        assert!((40..100).contains(&behind), "{behind} of 400 goals are behind a wall");
        let run = |seed: u64| {
            let mut e = env(FetchTask::push());
            let mut r = rng(seed, 0);
            let mut trace = vec![e.reset(Mode::Train, &mut r)];
            for _ in 0..10 {
                let a: [f32; 4] = std::array::from_fn(|_| r.random_range(-1.0..=1.0));
                trace.push(e.step(Action::Continuous(&a)).observation);
            }
            trace
        };
        assert_eq!(run(1), run(1));
        assert_ne!(run(1), run(2));
    }

    #[test]
    fn actions_move_the_gripper_by_at_most_five_centimetres() {
        let mut e = env(FetchTask::reach_blocked());
        e.reset_to(Mode::Train, None, [1.3, 0.75, 0.55]);
        let start = e.grip();
        let steps = push(&mut e, [0.0, 0.0, 1.0, 1.0], 3);
        let z = e.grip()[2] - start[2];
        assert!(z > 0.05 && z <= 0.15 + 1e-3, "moved {z}");
        // Blocked fingers stay closed whatever the gripper action.
        assert_eq!(&steps[2].observation.obs[3..5], &[0.0, 0.0]);
        assert!(!steps[2].truncated);
        assert!(push(&mut e, [0.0; 4], 47).last().unwrap().truncated);
    }

    #[test]
    fn blocks_stop_the_gripper() {
        let mut blocked = env(FetchTask::reach_blocked());
        let mut open = env(FetchTask { blocks: Vec::new(), ..FetchTask::reach_blocked() });
        let front = BLOCKS[0].center[0] - BLOCKS[0].half_size[0];
        for (e, stopped) in [(&mut blocked, true), (&mut open, false)] {
            e.reset_to(Mode::Train, None, [1.5, 0.75, 0.5]);
            let xs: Vec<f64> = (0..20)
                .map(|_| {
                    e.step(Action::Continuous(&[1.0, 0.0, 0.0, 0.0]));
                    e.grip()[0]
                })
                .collect();
            let x = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            if stopped {
                assert!(x < front, "the grip went through the wall: {x} ≥ {front}");
            } else {
                assert!(x > front + 0.05, "without the wall the grip reaches {x}");
            }
        }
        // The table stops the push gripper.
        let mut p = env(FetchTask::push());
        p.reset_to(Mode::Train, Some([1.2, 0.6]), [1.3, 0.75, 0.42]);
        let lowest = (0..20)
            .map(|_| {
                p.step(Action::Continuous(&[0.0, 0.0, -1.0, 0.0]));
                p.grip()[2]
            })
            .fold(f64::INFINITY, f64::min);
        assert!(lowest > 0.39, "the grip went into the table: {lowest}");
    }

    #[test]
    fn goals_behind_a_wall_are_reached_over_it() {
        let mut e = env(FetchTask::reach_blocked());
        let goal = [1.47f32, 0.75, 0.45];
        // A proportional controller towards `target`, one action unit per 5 cm.
        let towards = |target: [f64; 3], g: [f64; 3]| -> [f32; 4] {
            std::array::from_fn(|k| if k < 3 { ((target[k] - g[k]) / MAX_MOVE) as f32 } else { 0.0 })
        };
        // Up over the front wall, across, down behind it.
        e.reset_to(Mode::Test, None, goal);
        let waypoints = [[1.342, 0.75, 0.62], [1.47, 0.75, 0.62], goal.map(f64::from)];
        let (mut w, mut success) = (0, false);
        for _ in 0..HORIZON {
            let g = e.grip();
            if w + 1 < waypoints.len() && (0..3).all(|k| (waypoints[w][k] - g[k]).abs() < 0.01) {
                w += 1;
            }
            if e.step(Action::Continuous(&towards(waypoints[w], g))).is_success {
                success = true;
                break;
            }
        }
        assert!(success, "goal {goal:?} not reached, grip at {:?}", e.grip());
        // Straight at it, the wall is in the way.
        e.reset_to(Mode::Test, None, goal);
        let direct = (0..HORIZON).any(|_| {
            let a = towards(goal.map(f64::from), e.grip());
            e.step(Action::Continuous(&a)).is_success
        });
        assert!(!direct);
    }

    #[test]
    fn matches_gymnasium_robotics_step_for_step() {
        // Observations of gymnasium-robotics 1.4.2 (FetchReach-v4, FetchPush-v4 with the block
        // put at (1.2, 0.6)) on MuJoCo 3.17 after five actions (sin t, cos t, 0.2·t − 0.5, 0.3).
        let reach = [
            1.3808983, 0.733037, 0.5169241, 0.0, 0.0, -0.0200337, -0.0142712, 0.0076186, 0.0003236, 0.0006716,
        ];
        let push = [
            1.3902037, 0.7146949, 0.4320813, 1.2, 0.6, 0.4248922, -0.1902037, -0.1146949, -0.0071891, 0.0,
            0.0, 0.0, 0.0, 0.0, 0.0199981, 0.0142232, -0.0076529, 0.0, 0.0, 0.0, -0.0199981, -0.0142232,
            0.0076529, 0.0038889, 0.0026946,
        ];
        let check = |task: FetchTask, object: Option<[f64; 2]>, expected: &[f32]| {
            let mut e = env(task);
            e.reset_to(Mode::Train, object, [0.0; 3]);
            let mut obs = Vec::new();
            for t in 0..5 {
                let t = t as f32;
                obs = e.step(Action::Continuous(&[t.sin(), t.cos(), 0.2 * t - 0.5, 0.3])).observation.obs;
            }
            for (i, (got, want)) in obs.iter().zip(expected).enumerate() {
                assert!((got - want).abs() < 1e-6, "obs[{i}] = {got}, gymnasium-robotics has {want}");
            }
        };
        check(FetchTask { blocks: Vec::new(), ..FetchTask::reach_blocked() }, None, &reach);
        check(FetchTask::push(), Some([1.2, 0.6]), &push);
    }

    #[test]
    fn success_exactly_at_the_threshold() {
        let mut e = env(FetchTask::reach_blocked());
        assert!(e.is_success(&[0.0, 0.0, 0.0], &[0.05, 0.0, 0.0]));
        assert!(!e.is_success(&[0.0, 0.0, 0.0], &[0.050001, 0.0, 0.0]));
        // An episode whose goal is the grip itself succeeds on a null action.
        let grip = e.initial_grip().map(|v| v as f32);
        e.reset_to(Mode::Test, None, grip);
        let s = e.step(Action::Continuous(&[0.0; 4]));
        assert!(s.is_success && s.reward == 0.0);
    }

    #[test]
    fn euler_angles_of_simple_rotations() {
        let identity = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        assert_eq!(mat2euler(&identity), [0.0, 0.0, 0.0]);
        // A rotation by a about z: gymnasium's convention gives (0, 0, a).
        let a: f64 = 0.3;
        let rz = [a.cos(), -a.sin(), 0.0, a.sin(), a.cos(), 0.0, 0.0, 0.0, 1.0];
        let e = mat2euler(&rz);
        assert!(e[0].abs() < 1e-12 && e[1].abs() < 1e-12 && (e[2] - a).abs() < 1e-12, "{e:?}");
    }
}
