//! Plumbing shared by the simulated envs: where the agent assets live, loading MuJoCo models
//! with errors a user can act on, continuous-action parsing and the episode clock.
//!
//! Assets (the gymnasium ant and the gymnasium-robotics Fetch models) are never committed;
//! `make setup` unpacks them into `.deps/assets`. The folder is found from the `LANDMARK_ASSETS`
//! environment variable at run time, else from the same variable at compile time (which
//! `.cargo/config.toml` sets for every cargo build).
use std::path::{Path, PathBuf};

use mujoco_rs::prelude::*;

use super::{Action, ActionSpace, EnvSpec, Mode};
use crate::error::{Error, Result};

/// Environment variable naming the assets folder (read at run time, and at compile time for
/// the default).
pub const ASSETS_VAR: &str = "LANDMARK_ASSETS";

/// The simulation state of one env: a MuJoCo model owned by its data, built once per env.
pub type Sim = MjData<Box<MjModel>>;

/// A checked assets folder.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Assets {
    root: PathBuf,
}

impl Assets {
    /// The folder named by `LANDMARK_ASSETS` at run time, else at compile time.
    pub fn from_env() -> Result<Self> {
        let runtime = std::env::var_os(ASSETS_VAR).filter(|v| !v.is_empty()).map(PathBuf::from);
        let compiled = option_env!("LANDMARK_ASSETS").map(PathBuf::from);
        match runtime.or(compiled) {
            Some(root) => Self::at(root),
            None => Err(Error::input(format!(
                "no agent assets folder: {ASSETS_VAR} is not set; run `make setup` (it unpacks the \
                 assets into .deps/assets) or point {ASSETS_VAR} at such a folder"
            ))),
        }
    }

    /// The assets folder `root`; it must exist.
    pub fn at(root: impl Into<PathBuf>) -> Result<Self> {
        let root = root.into();
        if root.is_dir() {
            Ok(Assets { root })
        } else {
            Err(Error::input(format!(
                "agent assets folder {} does not exist; run `make setup` to unpack the assets, or \
                 point {ASSETS_VAR} at the folder that holds them",
                root.display()
            )))
        }
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The asset file at `relative` (a path inside the folder); it must exist.
    pub fn file(&self, relative: &str) -> Result<PathBuf> {
        let path = self.root.join(relative);
        if path.is_file() {
            Ok(path)
        } else {
            Err(Error::input(format!(
                "agent asset {} is missing; run `make setup` to unpack the assets",
                path.display()
            )))
        }
    }

    /// The text of the asset file at `relative`.
    pub fn read(&self, relative: &str) -> Result<String> {
        let path = self.file(relative)?;
        std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))
    }
}

/// Compile MJCF text into a fresh simulation; `what` names the model in errors.
pub(crate) fn compile_xml(xml: &str, what: &str) -> Result<Sim> {
    let model = MjModel::from_xml_string(xml)
        .map_err(|e| Error::runtime(format!("MuJoCo rejected the {what} model: {e}")))?;
    Ok(MjData::new(Box::new(model)))
}

/// The id of the named object; a missing name is an error in the asset, reported as such.
pub(crate) fn object_id(model: &MjModel, kind: MjtObjBase, name: &str) -> Result<usize> {
    model
        .name_to_id(kind, name)
        .ok_or_else(|| Error::runtime(format!("the MuJoCo model has no {kind:?} named `{name}`")))
}

/// Copy the continuous `action` into `out` (whose length is the action dimension), clipped to
/// the env's action box. Anything else panics: a wrong action is a programming error (see
/// [`super::GoalEnv::step`]).
pub(crate) fn clipped_action(spec: &EnvSpec, action: Action<'_>, out: &mut [f32]) {
    let Action::Continuous(a) = action else {
        panic!("{} takes continuous actions, got {action:?}", spec.name);
    };
    assert_eq!(a.len(), out.len(), "{} takes {}-d actions, got {} values", spec.name, out.len(), a.len());
    assert!(a.iter().all(|x| x.is_finite()), "{}: non-finite action {a:?}", spec.name);
    out.copy_from_slice(a);
    if let ActionSpace::Continuous(b) = &spec.action {
        b.clamp(out);
    }
}

/// Episode bookkeeping: the mode and the number of steps taken.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Clock {
    mode: Option<Mode>,
    steps: u32,
}

impl Clock {
    /// Start an episode in `mode`.
    pub(crate) fn start(&mut self, mode: Mode) {
        *self = Clock { mode: Some(mode), steps: 0 };
    }

    /// Count one step; whether the episode has reached its horizon. Panics before a reset.
    pub(crate) fn tick(&mut self, spec: &EnvSpec) -> bool {
        let mode = self.mode.expect("step called before reset");
        self.steps += 1;
        self.steps >= spec.horizon(mode)
    }

    /// Steps taken in this episode.
    pub(crate) fn steps(&self) -> u32 {
        self.steps
    }
}

/// The version of the MuJoCo library this process loaded, e.g. `3.17.0`.
pub fn mujoco_version() -> String {
    // SAFETY: mj_versionString takes nothing and returns a pointer to a static NUL-terminated
    // string owned by the library.
    let s = unsafe { std::ffi::CStr::from_ptr(mujoco_rs::mujoco_c::mj_versionString()) };
    s.to_string_lossy().into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_assets_folder_says_to_run_setup() {
        let err = Assets::at("/nonexistent/landmark-assets").unwrap_err();
        assert!(matches!(err, Error::Input(_)));
        let msg = err.to_string();
        assert!(msg.contains("make setup") && msg.contains("/nonexistent/landmark-assets"), "{msg}");
        assert_eq!(err.exit_code(), 2);
    }

    #[test]
    fn missing_asset_file_says_to_run_setup() {
        let dir = tempfile::tempdir().unwrap();
        let assets = Assets::at(dir.path()).unwrap();
        let err = assets.file("gymnasium/envs/mujoco/assets/ant.xml").unwrap_err();
        assert!(matches!(err, Error::Input(_)));
        assert!(err.to_string().contains("make setup"), "{err}");
        assert!(assets.read("nothing.xml").is_err());
    }

    #[test]
    fn the_default_assets_folder_holds_the_agents() {
        let assets = Assets::from_env().expect("make setup has unpacked the assets");
        assert!(assets.file("gymnasium/envs/mujoco/assets/ant.xml").is_ok());
        assert!(assets.file("gymnasium_robotics/envs/assets/fetch/reach.xml").is_ok());
    }

    #[test]
    fn every_registered_env_builds_resets_and_steps() {
        for &name in crate::env::NAMES {
            let mut env = crate::env::make(name, &crate::env::EnvConfig::default()).unwrap();
            assert_eq!(env.spec().name, name);
            let mut r = crate::rng::rng(0, 0);
            for mode in [Mode::Train, Mode::Test] {
                let o = env.reset(mode, &mut r);
                assert_eq!(o.obs.len(), env.spec().obs_dim(), "{name}");
                let a = crate::env::random_action(&env.spec().action, &mut r);
                let s = env.step(a.as_action());
                assert_eq!(s.observation.desired_goal, o.desired_goal, "{name}");
                assert!(s.observation.obs.iter().all(|v| v.is_finite()), "{name}");
            }
        }
    }

    #[test]
    fn bad_xml_is_an_error_not_a_panic() {
        let err = compile_xml("<mujoco><worldbody><geom type='nope'/></worldbody></mujoco>", "test")
            .expect_err("invalid model");
        assert!(err.to_string().contains("test model"), "{err}");
    }
}
