//! Finding run folders and reading their resolved configs.
//!
//! A run is any folder holding a `config.toml`; its experiment is the name of the folder above
//! `seed-<n>/` (or the folder's own name when it is not a `seed-<n>` folder).
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::{Error, Result};

/// The parts of a resolved experiment config the report uses.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunConfig {
    /// Env registry name (`env`).
    pub env: String,
    /// Learner (`algo`).
    pub algo: String,
    /// Training budget in episodes (`train.episodes`), if set.
    pub episodes: Option<u64>,
    /// Whether the planner is used (`planner.enabled`; without it, true unless the experiment
    /// name ends in `-her`).
    pub planner: bool,
    /// `planner.landmarks`, if set.
    pub landmarks: Option<u64>,
    /// `planner.tau`, if set.
    pub tau: Option<f64>,
    /// `planner.sampler`, if set.
    pub sampler: Option<String>,
    /// `planner.rule` (`paper` or `ours`; `ours` when absent, the default).
    pub rule: String,
    /// `train.escape_stuck` (false when absent, the default).
    pub escape_stuck: bool,
    /// The git revision the run's trainer was built from (`# landmark.revision = …`, with
    /// ` (dirty)` where tracked files differed), if the config records it.
    pub revision: Option<String>,
    /// The whole config but its seed (`train.seed`), to compare the seeds of one experiment.
    pub settings: toml::Table,
}

impl RunConfig {
    /// Parse a resolved config (TOML text); `experiment` decides the planner default.
    pub fn parse(text: &str, experiment: &str, path: &Path) -> Result<Self> {
        let value: toml::Table =
            text.parse().map_err(|e| Error::table(path, format!("invalid TOML: {e}")))?;
        let str_at = |k: &str| value.get(k).and_then(|v| v.as_str()).map(str::to_string);
        let env = str_at("env").ok_or_else(|| Error::table(path, "config has no `env` string"))?;
        let sub = |t: &str, k: &str| value.get(t).and_then(|t| t.get(k)).cloned();
        let int =
            |t: &str, k: &str| sub(t, k).and_then(|v| v.as_integer()).and_then(|i| u64::try_from(i).ok());
        let float =
            |t: &str, k: &str| sub(t, k).and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)));
        let comment = |key: &str| {
            text.lines().find_map(|l| l.strip_prefix(&format!("# landmark.{key} = ")).map(str::to_string))
        };
        let revision = comment("revision")
            .map(|r| if comment("dirty").as_deref() == Some("true") { format!("{r} (dirty)") } else { r });
        let mut settings = value.clone();
        if let Some(toml::Value::Table(train)) = settings.get_mut("train") {
            train.remove("seed");
        }
        Ok(RunConfig {
            revision,
            settings,
            env,
            algo: str_at("algo").unwrap_or_default(),
            episodes: int("train", "episodes"),
            planner: sub("planner", "enabled")
                .and_then(|v| v.as_bool())
                .unwrap_or(!experiment.ends_with("-her")),
            landmarks: int("planner", "landmarks"),
            tau: float("planner", "tau"),
            sampler: sub("planner", "sampler").and_then(|v| v.as_str().map(str::to_string)),
            rule: sub("planner", "rule")
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or("ours".into()),
            escape_stuck: sub("train", "escape_stuck").and_then(|v| v.as_bool()).unwrap_or(false),
        })
    }
}

pub use landmark_core::check::differing_keys;

/// One run folder.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// The folder.
    pub dir: PathBuf,
    /// Experiment name (`fourroom`, `reach2d-her`, ...).
    pub experiment: String,
    /// Seed from the `seed-<n>` folder name, if it has one.
    pub seed: Option<u64>,
    /// The resolved config.
    pub config: RunConfig,
}

impl Run {
    /// A file of the run, e.g. `metrics.parquet`.
    pub fn file(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// The seed as text ("?" when the folder has no `seed-<n>` name).
    pub fn seed_label(&self) -> String {
        self.seed.map_or_else(|| "?".to_string(), |s| s.to_string())
    }

    /// The run's map folders: `("ckpt-N", maps/ckpt-N/)` by N as a number (the trainer writes
    /// N unpadded, so `ckpt-50` comes before `ckpt-100`), then `("final", map/)`; only folders
    /// holding both `landmarks.parquet` and `edges.parquet`.
    pub fn map_dirs(&self) -> Vec<(String, PathBuf)> {
        let complete = |d: &Path| d.join("landmarks.parquet").is_file() && d.join("edges.parquet").is_file();
        let mut out = Vec::new();
        let mut ckpts: Vec<(u64, PathBuf)> = std::fs::read_dir(self.dir.join("maps"))
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|e| {
                let name = e.file_name().to_string_lossy().to_string();
                let n = name.strip_prefix("ckpt-")?.parse().ok()?;
                Some((n, e.path()))
            })
            .filter(|(_, p)| complete(p))
            .collect();
        ckpts.sort();
        out.extend(ckpts.into_iter().map(|(n, p)| (format!("ckpt-{n}"), p)));
        let map = self.dir.join("map");
        if complete(&map) {
            out.push(("final".to_string(), map));
        }
        out
    }
}

/// Folders never searched for runs: run contents that can be large.
const SKIP: &[&str] = &["replay", "checkpoints", "map", "maps", "target", "node_modules"];

/// Every run under `root` (a folder holding `config.toml`), sorted by experiment then seed.
/// A missing `root` is bad input; unreadable configs are reported as table errors.
pub fn discover(root: &Path) -> Result<Vec<Run>> {
    if !root.is_dir() {
        return Err(Error::input(format!(
            "{}: no such runs folder (run `make reproduce` first)",
            root.display()
        )));
    }
    let mut runs = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let config = dir.join("config.toml");
        if config.is_file() {
            runs.push(read_run(&dir, &config)?);
            continue;
        }
        let entries = std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))?;
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().to_string();
            if entry.path().is_dir() && !name.starts_with('.') && !SKIP.contains(&name.as_str()) {
                stack.push(entry.path());
            }
        }
    }
    runs.sort_by(|a, b| (&a.experiment, a.seed, &a.dir).cmp(&(&b.experiment, b.seed, &b.dir)));
    Ok(runs)
}

fn read_run(dir: &Path, config: &Path) -> Result<Run> {
    let name = dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
    let seed = name.strip_prefix("seed-").and_then(|s| s.parse().ok());
    let experiment = match seed {
        Some(_) => {
            dir.parent().and_then(|p| p.file_name()).map(|n| n.to_string_lossy().to_string()).unwrap_or(name)
        }
        None => name,
    };
    let text = std::fs::read_to_string(config).map_err(|e| Error::io(config, e))?;
    let config = RunConfig::parse(&text, &experiment, config)?;
    Ok(Run { dir: dir.to_path_buf(), experiment, seed, config })
}

/// Runs grouped by experiment name.
pub fn by_experiment(runs: &[Run]) -> BTreeMap<String, Vec<Run>> {
    let mut map: BTreeMap<String, Vec<Run>> = BTreeMap::new();
    for run in runs {
        map.entry(run.experiment.clone()).or_default().push(run.clone());
    }
    map
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn provenance_and_settings_compare_the_seeds_of_an_experiment() {
        let config = |head: &str, seed: u64, tau: &str| {
            let text = format!("{head}env = \"reach2d\"\n[train]\nseed = {seed}\n[planner]\n{tau}");
            RunConfig::parse(&text, "reach2d", Path::new("c.toml")).unwrap()
        };
        let a = config("# landmark.dirty = true\n# landmark.revision = abc123\n", 1, "tau = 4.0\n");
        assert_eq!(a.revision.as_deref(), Some("abc123 (dirty)"));
        let b = config("# landmark.revision = def456\n# landmark.dirty = false\n", 2, "tau = 4.0\n");
        assert_eq!(b.revision.as_deref(), Some("def456"));
        // The seed alone is no difference; another τ, or a key one side lacks, is.
        assert!(differing_keys(&a.settings, &b.settings).is_empty());
        let c = config("", 3, "tau = 6.0\nstall_steps = 20\n");
        assert_eq!(c.revision, None);
        assert_eq!(differing_keys(&a.settings, &c.settings), ["planner.stall_steps", "planner.tau"]);
    }

    #[test]
    fn config_fields_and_defaults() {
        let text = "env = \"reach2d\"\nalgo = \"ddpg\"\n[train]\nepisodes = 400\n[planner]\nenabled = false\nlandmarks = 100\ntau = 4\nsampler = \"fps\"\n";
        let c = RunConfig::parse(text, "reach2d", Path::new("c.toml")).unwrap();
        assert_eq!(c.env, "reach2d");
        assert_eq!(c.episodes, Some(400));
        assert!(!c.planner);
        assert_eq!(c.tau, Some(4.0));
        let c = RunConfig::parse("env = \"x\"", "x-her", Path::new("c.toml")).unwrap();
        assert!(!c.planner);
        assert!(RunConfig::parse("algo = 1", "x", Path::new("c.toml")).unwrap_err().exit_code() == 2);
    }

    #[test]
    fn discovers_seed_folders() {
        let tmp = tempfile::tempdir().unwrap();
        for (exp, seed) in [("a", 2), ("a", 1), ("b-her", 1)] {
            let d = tmp.path().join(exp).join(format!("seed-{seed}"));
            std::fs::create_dir_all(d.join("replay")).unwrap();
            std::fs::write(d.join("config.toml"), "env = \"reach2d\"").unwrap();
        }
        let runs = discover(tmp.path()).unwrap();
        let names: Vec<_> = runs.iter().map(|r| (r.experiment.as_str(), r.seed)).collect();
        assert_eq!(names, [("a", Some(1)), ("a", Some(2)), ("b-her", Some(1))]);
        assert!(runs[0].config.planner && !runs[2].config.planner);
        assert_eq!(discover(&tmp.path().join("nope")).unwrap_err().exit_code(), 2);
    }

    #[test]
    fn map_dirs_order_stages_by_episode_then_final() {
        use landmark_core::layout::{map_dir, stage_map_dir};
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("seed-1");
        let touch = |d: &Path, files: &[&str]| {
            std::fs::create_dir_all(d).unwrap();
            for f in files {
                std::fs::write(d.join(f), b"").unwrap();
            }
        };
        let both = ["landmarks.parquet", "edges.parquet"];
        // Where the trainer puts them (unpadded N), written out of order.
        for episode in [100, 50, 1000, 5] {
            touch(&stage_map_dir(&dir, episode), &both);
        }
        touch(&map_dir(&dir), &both);
        touch(&stage_map_dir(&dir, 20), &["landmarks.parquet"]); // incomplete: skipped
        touch(&dir.join("maps").join("ckpt-x"), &both); // not a stage: skipped
        let run =
            Run { dir: dir.clone(), experiment: "a".into(), seed: Some(1), config: RunConfig::default() };
        let got: Vec<(String, PathBuf)> = run.map_dirs();
        let stages: Vec<&str> = got.iter().map(|(s, _)| s.as_str()).collect();
        assert_eq!(stages, ["ckpt-5", "ckpt-50", "ckpt-100", "ckpt-1000", "final"]);
        assert_eq!(got[1].1, stage_map_dir(&dir, 50));
        assert_eq!(got[4].1, map_dir(&dir));
        // No map at all: nothing.
        let bare = Run { dir: tmp.path().join("none"), ..run };
        assert!(bare.map_dirs().is_empty());
    }
}
