//! The `build-map` and `evaluate` stages: the map tables round-trip to the map that was built,
//! the eval table has one row per episode and setting, and missing inputs exit 2 with a message.
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use arrow::array::{Array, Float32Array, UInt32Array};
use arrow::datatypes::{DataType, UInt32Type, UInt64Type};
use indicatif::ProgressBar;
use landmark::config::ExperimentConfig;
use landmark::map::planner::LandmarkMap;
use landmark::map::tables;
use landmark::run::{self as train, map_dir, stage_map_dir};
use landmark::stages::build_map::{BuildMapOptions, build_run_map};
use landmark::stages::evaluate;
use landmark::stages::train::Trainer;
use landmark::table::{ColumnType, TableFile};

fn experiment(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../experiments").join(format!("{name}.toml"))
}

/// A config from `experiments/NAME.toml` with small-budget overrides.
fn config(name: &str, overrides: &[&str]) -> ExperimentConfig {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    ExperimentConfig::load(&experiment(name), "quick", &o).expect("config")
}

fn tiny() -> ExperimentConfig {
    tiny_for(6)
}

/// The tiny budget of these tests (checkpoints and evaluations every 6 episodes).
const TINY: [&str; 9] = [
    "ddpg.hidden=[32, 32]",
    "train.warmup_episodes=1",
    "train.updates_per_episode=3",
    "train.batch_size=32",
    "train.eval_every=6",
    "train.eval_episodes=2",
    "train.checkpoint_every=6",
    "planner.landmarks=20",
    "planner.candidates=100",
];

/// The tiny config trained for `episodes` episodes.
fn tiny_for(episodes: u64) -> ExperimentConfig {
    let episodes = format!("train.episodes={episodes}");
    let mut sets = vec!["env=plane-open", episodes.as_str()];
    sets.extend(TINY);
    config("reach2d", &sets)
}

fn bin(exe: &str, args: &[&str]) -> Output {
    Command::new(exe).env_clear().args(args).output().expect("run stage binary")
}

fn build_map_bin(args: &[&str]) -> Output {
    bin(env!("CARGO_BIN_EXE_build-map"), args)
}

fn evaluate_bin(args: &[&str]) -> Output {
    bin(env!("CARGO_BIN_EXE_evaluate"), args)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn assert_exit(o: &Output, code: i32, needle: &str) {
    assert_eq!(o.status.code(), Some(code), "stderr: {}", stderr(o));
    assert!(stderr(o).contains(needle), "expected `{needle}` in stderr: {}", stderr(o));
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn assert_same_map(a: &LandmarkMap, b: &LandmarkMap) {
    assert_eq!((a.k, a.obs_dim, a.goal_dim), (b.k, b.obs_dim, b.goal_dim));
    assert_eq!(bits(&a.obs), bits(&b.obs), "landmark observations differ");
    assert_eq!(bits(&a.goals), bits(&b.goals), "landmark goals differ");
    assert_eq!(a.sources, b.sources);
    for i in 0..a.k {
        for j in 0..a.k {
            assert_eq!(a.estimates.get(i, j).to_bits(), b.estimates.get(i, j).to_bits(), "estimate {i}→{j}");
            assert_eq!(a.kept.get(i, j).to_bits(), b.kept.get(i, j).to_bits(), "kept {i}→{j}");
            assert_eq!(a.paths.distance(i, j).to_bits(), b.paths.distance(i, j).to_bits(), "path {i}→{j}");
            assert_eq!(a.paths.next_hop(i, j), b.paths.next_hop(i, j), "next hop {i}→{j}");
        }
    }
}

fn check_meta(file: &TableFile, k: usize, obs_dim: usize, goal_dim: usize, tau: f64) {
    let m = file.meta();
    assert_eq!(m.env(), "plane-open");
    assert_eq!(file.meta_parse::<usize>("k").unwrap(), k);
    assert_eq!(file.meta_parse::<usize>("obs_dim").unwrap(), obs_dim);
    assert_eq!(file.meta_parse::<usize>("goal_dim").unwrap(), goal_dim);
    assert_eq!(file.meta_parse::<f64>("tau").unwrap(), tau);
    assert_eq!(m.get("sampler"), Some("uniform"));
    assert_eq!(m.get("shortest_path"), Some("exact"));
}

#[test]
fn build_map_and_evaluate_write_consistent_tables() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let cfg = tiny();
    Trainer::open(&cfg, &run, false).unwrap().run(None, &ProgressBar::hidden()).unwrap();
    let r = run.to_str().unwrap();
    // The trainer kept the map of its evaluation at the checkpoint (episode 6).
    let stage = stage_map_dir(&run, 6);
    for name in ["landmarks.parquet", "edges.parquet", "distances.parquet"] {
        assert!(stage.join(name).is_file(), "{name} missing from {}", stage.display());
    }
    let f = TableFile::open(&stage.join("landmarks.parquet"), tables::LANDMARKS_SCHEMA).unwrap();
    assert_eq!(f.meta_parse::<usize>("k").unwrap(), cfg.planner.landmarks);

    // Before build-map: the planned setting needs the map, the plain one does not.
    let o = evaluate_bin(&["--run", r, "--episodes", "2"]);
    assert_exit(&o, 2, "build-map");
    let o = evaluate_bin(&["--run", r, "--planner", "off", "--episodes", "2"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    // With --maps it builds its own maps from the checkpoint and replay: 3 maps for 4 episodes.
    let o = evaluate_bin(&["--run", r, "--planner", "on", "--episodes", "4", "--maps", "3"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("with planner"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert_eq!(TableFile::open(&run.join(evaluate::FILE), evaluate::SCHEMA).unwrap().num_rows(), 4);
    let o = evaluate_bin(&["--run", r, "--episodes", "2", "--maps", "0"]);
    assert_exit(&o, 2, "--maps");

    let o = build_map_bin(&["--run", r, "--landmarks", "12", "--tau", "3.5", "--sampler", "uniform"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("12 landmarks") && out.contains("kept edges"), "{out}");
    assert!(out.contains("strongly connected") && out.contains("unreachable"), "{out}");

    // The tables: columns, types, metadata.
    let spec = landmark::env::make(&cfg.env, &cfg.env_config).unwrap().spec().clone();
    let (k, od, gd) = (12, spec.obs_dim(), spec.goal_dim());
    let f = TableFile::open(&tables::landmarks_path(&map_dir(&run)), tables::LANDMARKS_SCHEMA).unwrap();
    check_meta(&f, k, od, gd, 3.5);
    let t = f
        .read(&[
            ("landmark", ColumnType::Exact(DataType::UInt32)),
            ("obs", ColumnType::vector(od)),
            ("achieved_goal", ColumnType::vector(gd)),
            ("episode", ColumnType::Exact(DataType::UInt64)),
            ("t", ColumnType::Exact(DataType::UInt32)),
        ])
        .unwrap();
    assert_eq!(t.primitive::<UInt32Type>("landmark").unwrap(), (0..k as u32).collect::<Vec<_>>());
    assert!(t.primitive::<UInt64Type>("episode").unwrap().iter().all(|e| *e < 6));

    let f = TableFile::open(&tables::edges_path(&map_dir(&run)), tables::EDGES_SCHEMA).unwrap();
    check_meta(&f, k, od, gd, 3.5);
    let edges = f
        .read(&[
            ("src", ColumnType::Exact(DataType::UInt32)),
            ("dst", ColumnType::Exact(DataType::UInt32)),
            ("distance", ColumnType::Exact(DataType::Float32)),
            ("kept", ColumnType::Exact(DataType::Boolean)),
        ])
        .unwrap();
    assert_eq!(edges.num_rows(), k * k);

    let f = TableFile::open(&tables::distances_path(&map_dir(&run)), tables::DISTANCES_SCHEMA).unwrap();
    check_meta(&f, k, od, gd, 3.5);
    let dist = f
        .read(&[
            ("src", ColumnType::Exact(DataType::UInt32)),
            ("dst", ColumnType::Exact(DataType::UInt32)),
            ("distance", ColumnType::Exact(DataType::Float32)),
            ("next_hop", ColumnType::Exact(DataType::UInt32)),
        ])
        .unwrap();
    assert_eq!(dist.num_rows(), k * k);
    assert!(dist.batch().schema().field_with_name("next_hop").unwrap().is_nullable());

    // read_map gives back the map the binary built, which equals the library's own build.
    let planner = tables::map_planner_config(&map_dir(&run), &cfg.planner).unwrap();
    assert_eq!((planner.landmarks, planner.tau), (k, 3.5));
    let read = tables::read_map(&map_dir(&run), &planner).unwrap();
    let overrides = BuildMapOptions {
        landmarks: Some(k),
        tau: Some(3.5),
        sampler: Some(landmark::map::Sampler::Uniform),
        ..BuildMapOptions::default()
    };
    let built = build_run_map(&run, &overrides).unwrap();
    assert_same_map(&built.map, &read);
    assert_same_map(&built.map, &tables::read_map(&map_dir(&run), &planner).unwrap());
    // The distances table is the in-memory graph's shortest paths.
    let d = dist.column("distance").unwrap().as_any().downcast_ref::<Float32Array>().unwrap().clone();
    let hops = dist.column("next_hop").unwrap().as_any().downcast_ref::<UInt32Array>().unwrap().clone();
    let (src, dst) =
        (dist.primitive::<UInt32Type>("src").unwrap(), dist.primitive::<UInt32Type>("dst").unwrap());
    for row in 0..k * k {
        let (i, j) = (src[row] as usize, dst[row] as usize);
        assert_eq!(d.value(row).to_bits(), read.paths.distance(i, j).to_bits());
        let hop = if hops.is_null(row) { None } else { Some(hops.value(row) as usize) };
        assert_eq!(hop, read.paths.next_hop(i, j));
    }

    // evaluate: N rows per setting.
    let o = evaluate_bin(&["--run", r, "--episodes", "3"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("with planner") && out.contains("without planner"), "{out}");
    let f = TableFile::open(&run.join(evaluate::FILE), evaluate::SCHEMA).unwrap();
    assert_eq!(f.meta().env(), "plane-open");
    let e = f
        .read(&[
            ("episode", ColumnType::Exact(DataType::UInt64)),
            ("planner", ColumnType::Exact(DataType::Boolean)),
            ("start", ColumnType::vector(gd)),
            ("goal", ColumnType::vector(gd)),
            ("success", ColumnType::Exact(DataType::Boolean)),
            ("final_success", ColumnType::Exact(DataType::Boolean)),
            ("steps", ColumnType::Exact(DataType::UInt32)),
            ("final_distance", ColumnType::Exact(DataType::Float32)),
            ("oracle_distance", ColumnType::Exact(DataType::Float32)),
            ("level", ColumnType::Exact(DataType::UInt8)),
            ("trained_env_steps", ColumnType::Exact(DataType::UInt64)),
        ])
        .unwrap();
    assert_eq!(e.num_rows(), 6);
    let planner_flags = e.bools("planner").unwrap();
    assert_eq!(planner_flags.iter().filter(|p| **p).count(), 3);
    // Within δ at the last step means within δ at some step.
    let (success, last) = (e.bools("success").unwrap(), e.bools("final_success").unwrap());
    assert!(success.iter().zip(&last).all(|(s, l)| *s || !*l), "{success:?} {last:?}");
    assert_eq!(e.primitive::<UInt64Type>("episode").unwrap(), vec![0, 1, 2, 0, 1, 2]);
    let progress = train::read_progress(&train::latest_checkpoint(&run).unwrap().1).unwrap();
    assert!(e.primitive::<UInt64Type>("trained_env_steps").unwrap().iter().all(|s| *s == progress.env_steps));
    assert_eq!(e.column("level").unwrap().null_count(), 6);
    // Both settings see the same starts and goals.
    let goals = e.vectors("goal", gd).unwrap();
    assert_eq!(bits(&goals[..3 * gd]), bits(&goals[3 * gd..]));
    let o = evaluate_bin(&["--run", r, "--planner", "on", "--hops", "hops.parquet"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    let n = TableFile::open(&run.join(evaluate::FILE), evaluate::SCHEMA).unwrap().num_rows();
    assert_eq!(n, cfg.train.eval_episodes as usize);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains(": reached"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    // The hops of each planned episode cover its steps, which run to the horizon, and are
    // numbered from 0 in order.
    let h = TableFile::open(&run.join("hops.parquet"), evaluate::HOPS_SCHEMA)
        .unwrap()
        .read(&[
            ("episode", ColumnType::Exact(DataType::UInt64)),
            ("hop", ColumnType::Exact(DataType::UInt32)),
            ("subgoal", ColumnType::vector(gd)),
            ("to_goal", ColumnType::Exact(DataType::Boolean)),
            ("oracle_length", ColumnType::Exact(DataType::Float32)),
            ("steps", ColumnType::Exact(DataType::UInt32)),
            ("reached", ColumnType::Exact(DataType::Boolean)),
        ])
        .unwrap();
    let (episodes, hop, steps) = (
        h.primitive::<UInt64Type>("episode").unwrap(),
        h.primitive::<UInt32Type>("hop").unwrap(),
        h.primitive::<UInt32Type>("steps").unwrap(),
    );
    let horizon = landmark::env::make("plane-open", &Default::default())
        .unwrap()
        .spec()
        .horizon(landmark::env::Mode::Test);
    for e in 0..n as u64 {
        let of: Vec<usize> = (0..episodes.len()).filter(|&i| episodes[i] == e).collect();
        assert_eq!(of.iter().map(|&i| hop[i]).collect::<Vec<_>>(), (0..of.len() as u32).collect::<Vec<_>>());
        assert_eq!(of.iter().map(|&i| steps[i]).sum::<u32>(), horizon, "episode {e}");
    }
    // Both tables name what shaped them, and where they came from.
    for name in ["hops.parquet", evaluate::FILE] {
        let f = TableFile::open(
            &run.join(name),
            if name == evaluate::FILE { evaluate::SCHEMA } else { evaluate::HOPS_SCHEMA },
        )
        .unwrap();
        let m = f.meta();
        assert_eq!(m.get("checkpoint_env_steps"), Some(progress.env_steps.to_string().as_str()), "{name}");
        assert_eq!((m.get("pairs"), m.get("maps")), (Some("test setting"), Some("RUN/map")), "{name}");
        let planner: serde_json::Value = serde_json::from_str(m.get("planner").unwrap()).unwrap();
        assert_eq!(planner["tau"].as_f64(), Some(cfg.planner.tau), "{name}");
        assert!(m.get("landmark.command").unwrap().contains("--hops hops.parquet"), "{name}");
        assert_eq!(m.get("landmark.revision"), Some(landmark_core::provenance::REVISION), "{name}");
        assert!(m.get("landmark.libtorch").is_some_and(|v| v.starts_with("2.")), "{name}");
        assert!(m.get("landmark.mujoco").is_some_and(|v| v.starts_with('3')), "{name}");
    }
    let resolved = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(
        resolved.starts_with("# landmark.command = ") && resolved.contains("# landmark.revision = "),
        "{resolved}"
    );
    let o = evaluate_bin(&["--run", r, "--planner", "on", "--hops", "eval.parquet"]);
    assert_exit(&o, 2, "--hops eval.parquet");

    // A map with a file missing is rejected, pointing at build-map.
    std::fs::remove_file(tables::distances_path(&map_dir(&run))).unwrap();
    let o = evaluate_bin(&["--run", r, "--planner", "on"]);
    assert_exit(&o, 2, "build-map");

    // Without the replay, build-map has nothing to sample landmarks from.
    std::fs::remove_dir_all(run.join("replay")).unwrap();
    let o = build_map_bin(&["--run", r]);
    assert_exit(&o, 2, "replay");
}

#[test]
fn missing_config_or_checkpoint_exits_2() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("empty");
    std::fs::create_dir_all(&run).unwrap();
    let r = run.to_str().unwrap();
    let o = build_map_bin(&["--run", r]);
    assert_exit(&o, 2, "config.toml");
    let o = evaluate_bin(&["--run", r]);
    assert_exit(&o, 2, "config.toml");

    tiny().save_resolved(&run).unwrap();
    let o = build_map_bin(&["--run", r]);
    assert_exit(&o, 2, "no checkpoint");
    let o = evaluate_bin(&["--run", r, "--planner", "off"]);
    assert_exit(&o, 2, "no checkpoint");
    let o = build_map_bin(&["--run", r, "--landmarks", "0"]);
    assert_exit(&o, 2, "--landmarks");
}

fn ablate_bin(args: &[&str]) -> Output {
    bin(env!("CARGO_BIN_EXE_ablate"), args)
}

#[test]
fn ablate_resumes_and_shards_partition_the_grid() {
    use landmark::map::Sampler;
    use landmark::stages::ablate::{self, AblateOptions, Grid, Shard};
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    Trainer::open(&tiny(), &run, false).unwrap().run(None, &ProgressBar::hidden()).unwrap();
    let grid = Grid {
        taus: vec![2.0, 6.0],
        landmarks: vec![8],
        samplers: vec![Sampler::Fps, Sampler::Uniform],
        seeds: vec![3],
    };
    let two = AblateOptions { episodes: Some(2), ..AblateOptions::default() };
    let full = ablate::ablate(&run, &grid, &two, |_| {}).unwrap();
    assert_eq!((full.ran, full.rows.len()), (4, 4));
    let cells: Vec<_> = full.rows.iter().map(|r| r.cell).collect();
    assert_eq!(cells, grid.cells());
    // Two episodes a cell: each rate is a count of successes over them.
    assert!(
        full.rows.iter().all(|r| r.episodes == 2 && [0.0, 0.5, 1.0].contains(&r.success_rate)),
        "{:?}",
        full.rows
    );
    assert_eq!(ablate::read_rows(&run.join(ablate::FILE)).unwrap(), (full.rows.clone(), Vec::new()));
    // The two τ of one draw share its map: two distance calls (one per sampler), not four, and
    // the second τ's rows equal those of a sweep that builds its map for that τ alone.
    assert_eq!(full.maps_built, 2);
    let alone = AblateOptions { out: Some("ablation-tau6.parquet".into()), ..two.clone() };
    let tau6 = ablate::ablate(&run, &Grid { taus: vec![6.0], ..grid.clone() }, &alone, |_| {}).unwrap();
    assert_eq!(tau6.maps_built, 2);
    assert_eq!(tau6.rows, full.rows.iter().filter(|r| r.cell.tau == 6.0).cloned().collect::<Vec<_>>());

    // Run again: nothing is redone.
    let again = ablate::ablate(&run, &grid, &two, |_| panic!("a done cell ran again")).unwrap();
    assert_eq!((again.ran, again.rows), (0, full.rows.clone()));
    // A larger grid runs only its new cells.
    let wider = Grid { seeds: vec![3, 4], ..grid.clone() };
    let mut ran = Vec::new();
    let grown = ablate::ablate(&run, &wider, &two, |r| ran.push(r.cell.seed)).unwrap();
    assert_eq!((grown.ran, ran), (4, vec![4; 4]));

    // Shards split the grid; an unsharded call merges them without running anything, and the
    // cells equal those of the unsharded sweep (each cell depends on its seed only).
    std::fs::remove_file(run.join(ablate::FILE)).unwrap();
    let (a, b) = (Shard::parse("1/2").unwrap(), Shard::parse("2/2").unwrap());
    let first =
        ablate::ablate(&run, &grid, &AblateOptions { shard: Some(a), ..two.clone() }, |_| {}).unwrap();
    let second =
        ablate::ablate(&run, &grid, &AblateOptions { shard: Some(b), ..two.clone() }, |_| {}).unwrap();
    assert_eq!((first.ran, second.ran), (2, 2));
    assert!(first.path.ends_with("ablation-1-of-2.parquet"));
    let merged = ablate::ablate(&run, &grid, &two, |_| panic!("a shard's cell ran again")).unwrap();
    assert_eq!(merged.rows, full.rows);

    // A sweep into a table of its own (--out) leaves ablation.parquet alone, and only its own
    // shards merge into it (and none of its shards into ablation.parquet).
    let own = AblateOptions { out: Some("ablation-fps.parquet".into()), ..two.clone() };
    let part = ablate::ablate(&run, &grid, &AblateOptions { shard: Some(a), ..own.clone() }, |_| {}).unwrap();
    assert!(part.path.ends_with("ablation-fps-1-of-2.parquet"));
    let whole = ablate::ablate(&run, &grid, &own, |_| {}).unwrap();
    assert_eq!((whole.ran, &whole.rows), (2, &full.rows), "its shard 1/2 merged, the other half run");
    assert!(whole.path.ends_with("ablation-fps.parquet"));
    let default = ablate::ablate(&run, &grid, &two, |_| panic!("a done cell ran again")).unwrap();
    assert_eq!(default.rows, full.rows);
    assert_eq!(ablate::read_rows(&run.join(ablate::FILE)).unwrap().0, full.rows);

    // The binary: a bad shard or grid value exits 2; a run without a checkpoint too.
    let r = run.to_str().unwrap();
    let o = ablate_bin(&["--run", r, "--taus", "2", "--landmarks", "8", "--shard", "3/2"]);
    assert_exit(&o, 2, "--shard");
    let o = ablate_bin(&["--run", r, "--taus", "-1", "--landmarks", "8"]);
    assert_exit(&o, 2, "--taus");
    let o = ablate_bin(&["--run", r, "--taus", "2", "--landmarks", "8", "--out", "../x.parquet"]);
    assert_exit(&o, 2, "expected a file name");
    let o = ablate_bin(&[
        "--run",
        r,
        "--taus",
        "2,6",
        "--landmarks",
        "8",
        "--samplers",
        "fps,uniform",
        "--seeds",
        "3",
        "--episodes",
        "2",
    ]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("0 cell(s) run, 4 in the table"));
    let empty = tmp.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    tiny().save_resolved(&empty).unwrap();
    let o = ablate_bin(&["--run", empty.to_str().unwrap(), "--taus", "2", "--landmarks", "8"]);
    assert_exit(&o, 2, "no checkpoint");
}

/// The `(episode, env_steps)` a run's `map/` records as the checkpoint it was built from.
fn map_built_from(run: &Path) -> (u64, u64) {
    let c = tables::map_checkpoint(&map_dir(run)).unwrap().expect("the map records its checkpoint");
    (c.episode, c.env_steps)
}

#[test]
fn a_map_older_than_the_learner_is_refused_until_rebuilt() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let r = run.to_str().unwrap();
    let cfg = tiny_for(12);
    // Interrupted after its first checkpoint (episode 6); the map is built from that one.
    Trainer::open(&cfg, &run, false).unwrap().run(Some(6), &ProgressBar::hidden()).unwrap();
    assert_eq!(build_map_bin(&["--run", r]).status.code(), Some(0));
    let at_6 = train::read_progress(&train::latest_checkpoint(&run).unwrap().1).unwrap();
    assert_eq!(map_built_from(&run), (6, at_6.env_steps));
    let o = evaluate_bin(&["--run", r, "--episodes", "2"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));

    // Resumed to the end: the learner moved on, the map did not.
    Trainer::open(&cfg, &run, true).unwrap().run(None, &ProgressBar::hidden()).unwrap();
    let o = evaluate_bin(&["--run", r, "--episodes", "2"]);
    assert_exit(&o, 2, &format!("episode 6 ({} env steps)", at_6.env_steps));
    assert!(stderr(&o).contains("episode 12") && stderr(&o).contains("build-map --run"), "{}", stderr(&o));
    // Without the planner, or with maps built afresh, no stored map is read.
    assert_eq!(evaluate_bin(&["--run", r, "--planner", "off", "--episodes", "2"]).status.code(), Some(0));
    assert_eq!(evaluate_bin(&["--run", r, "--maps", "1", "--episodes", "2"]).status.code(), Some(0));

    assert_eq!(build_map_bin(&["--run", r]).status.code(), Some(0));
    assert_eq!(map_built_from(&run).0, 12);
    let o = evaluate_bin(&["--run", r, "--episodes", "2"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    // The trainer's stage maps record their checkpoints too.
    let f = TableFile::open(&stage_map_dir(&run, 12).join("edges.parquet"), tables::EDGES_SCHEMA).unwrap();
    assert_eq!(f.meta_parse::<u64>("checkpoint_episode").unwrap(), 12);
}

/// A child process that is killed when dropped.
struct KillOnDrop(std::process::Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn a_second_writer_on_a_run_folder_is_refused_at_once() {
    use std::time::{Duration, Instant};
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let r = run.to_str().unwrap();
    let cfg = experiment("reach2d");
    let c = cfg.to_str().unwrap();
    let mut args = vec!["--config", c, "--out", r];
    for set in [
        "env=plane-open",
        "planner.enabled=false",
        "train.episodes=100000",
        "train.warmup_episodes=1",
        "train.updates_per_episode=5",
        "train.checkpoint_every=2",
        "train.eval_every=50000",
    ] {
        args.extend(["--set", set]);
    }
    // Killed on drop as well, so a failed assertion leaves no endless run behind.
    let mut child = KillOnDrop(
        Command::new(env!("CARGO_BIN_EXE_train"))
            .env_clear()
            .env("LANDMARK_LOG", "warn")
            .args(&args)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let deadline = Instant::now() + Duration::from_secs(120);
    while train::checkpoints(&run).map(|c| c.len()).unwrap_or(0) < 2 {
        assert!(
            Instant::now() < deadline && child.0.try_wait().unwrap().is_none(),
            "no checkpoints from train"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let holder = format!("pid {} (train)", child.0.id());
    let mut resumed = args.clone();
    resumed.push("--resume");
    let shards_before = landmark::replay::list_shards(&landmark::replay::replay_dir(&run)).unwrap();
    let second = bin(env!("CARGO_BIN_EXE_train"), &resumed);
    assert_exit(&second, 2, &holder);
    assert_exit(&build_map_bin(&["--run", r]), 2, &holder);
    assert_exit(&evaluate_bin(&["--run", r, "--planner", "off"]), 2, &holder);
    assert_exit(&ablate_bin(&["--run", r, "--taus", "4", "--landmarks", "8", "--shard", "1/2"]), 2, &holder);
    // The refused writer removed nothing of the first one's replay.
    let shards_after = landmark::replay::list_shards(&landmark::replay::replay_dir(&run)).unwrap();
    assert!(shards_before.iter().all(|s| shards_after.contains(s)), "{shards_before:?} vs {shards_after:?}");

    // kill -9 leaves no stale lock: the kernel released it with the process.
    child.0.kill().unwrap();
    child.0.wait().unwrap();
    let o = evaluate_bin(&["--run", r, "--planner", "off", "--episodes", "1"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    assert!(std::fs::read_to_string(run.join(landmark::run::lock::FILE)).unwrap().ends_with(" evaluate\n"));
}

/// A column of the eval table of `run`, as Float32 values (null as NaN).
fn eval_f32(run: &Path, column: &str) -> Vec<f32> {
    let f = TableFile::open(&run.join(evaluate::FILE), evaluate::SCHEMA).unwrap();
    let t = f.read(&[(column, ColumnType::Exact(DataType::Float32))]).unwrap();
    let a = t.batch().column(0).as_any().downcast_ref::<Float32Array>().unwrap().clone();
    (0..a.len()).map(|i| if a.is_null(i) { f32::NAN } else { a.value(i) }).collect()
}

#[test]
fn evaluate_runs_given_and_drawn_pairs_and_refuses_bad_ones() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let r = run.to_str().unwrap();
    let mut cfg = tiny();
    cfg.env = "reach2d".into();
    Trainer::open(&cfg, &run, false).unwrap().run(None, &ProgressBar::hidden()).unwrap();
    assert_eq!(build_map_bin(&["--run", r]).status.code(), Some(0));
    let write = |name: &str, text: &str| {
        let p = tmp.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };

    // Two pairs of the user's, both settings: four rows, in the order planner off then on.
    let good = write("good.csv", "start_0,start_1,goal_0,goal_1\n2.5,2.5,2.5,12.5\n12.5,2.5,2.5,2.5\n");
    let o = evaluate_bin(&["--run", r, "--pairs", &good]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let planned = eval_f32(&run, "planned_distance");
    assert_eq!(planned.len(), 4);
    assert!(planned[..2].iter().all(|d| d.is_nan()), "no planned distance without the planner");
    assert!(planned[2..].iter().all(|d| !d.is_nan() && *d >= 0.0), "{planned:?}");
    let oracle = eval_f32(&run, "oracle_distance");
    // The far arm round the U (≈ 20 along the corridor) and straight along the bottom (10).
    assert!(oracle[0] > 15.0 && (oracle[1] - 10.0).abs() < 0.5, "{oracle:?}");

    // Bad pairs are refused before any episode runs, naming the row.
    for (text, needle) in [
        ("start_0,start_1,goal_0,goal_1\n2.5,2.5,2.5,12.5\n2.5,2.5,5,7.5\n", "pair row 2"),
        ("start_0,start_1,goal_0,goal_1\n2.5,2.5,nan,12.5\n", "row 1: non-finite"),
        ("start_0,goal_0\n2.5,12.5\n", "no column `start_1`"),
    ] {
        let bad = write("bad.csv", text);
        assert_exit(&evaluate_bin(&["--run", r, "--pairs", &bad]), 2, needle);
    }
    assert_exit(&evaluate_bin(&["--run", r, "--pairs", "random:2", "--episodes", "3"]), 2, "--pairs");
    assert_exit(&evaluate_bin(&["--run", r, "--pairs", "pairs.txt"]), 2, "expected random:N");

    // Drawn pairs: far ones are farther by the oracle than random ones, and follow the seed.
    let draw = |spec: &str, seed: &str| {
        let o = evaluate_bin(&["--run", r, "--planner", "off", "--pairs", spec, "--pairs-seed", seed]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        eval_f32(&run, "oracle_distance")
    };
    let (random, far) = (draw("random:12", "3"), draw("far:12", "3"));
    assert_eq!((random.len(), far.len()), (12, 12));
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    assert!(mean(&far) > mean(&random), "far {far:?} vs random {random:?}");
    assert_eq!(draw("far:12", "3"), far);
    let other = draw("far:12", "4");
    assert_ne!(other, far);

    // Another rule on fresh maps, into its own table; the last eval.parquet stays as it was.
    let args = [
        "--run",
        r,
        "--pairs",
        &good,
        "--maps",
        "2",
        "--set",
        "planner.rule=paper",
        "--out",
        "eval-paper.parquet",
    ];
    let o = evaluate_bin(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let f = TableFile::open(&run.join("eval-paper.parquet"), evaluate::SCHEMA).unwrap();
    assert_eq!(f.num_rows(), 4);
    assert_eq!(eval_f32(&run, "oracle_distance"), other);
    for (args, needle) in [
        (vec!["--set", "planner.rule=paper"], "add --maps M"),
        (vec!["--set", "ddpg.hidden=[8]", "--maps", "1"], "only planner.*"),
        (vec!["--set", "planner.rule=best", "--maps", "1"], "planner.rule"),
        (vec!["--out", "../elsewhere.parquet"], "expected a file name"),
    ] {
        let mut all = vec!["--run", r, "--pairs", good.as_str()];
        all.extend(args);
        assert_exit(&evaluate_bin(&all), 2, needle);
    }
}

#[test]
fn checkpoints_at_multiples_of_keep_every_outlive_the_latest_few() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let mut cfg = tiny_for(14);
    (cfg.train.checkpoint_every, cfg.train.keep_checkpoints, cfg.train.keep_every) = (2, 2, 4);
    Trainer::open(&cfg, &run, false).unwrap().run(None, &ProgressBar::hidden()).unwrap();
    let kept: Vec<u64> = train::checkpoints(&run).unwrap().into_iter().map(|(e, _)| e).collect();
    assert_eq!(kept, [4, 8, 12, 14], "multiples of 4, and the latest two (12, 14)");
    // Without keep_every only the latest two remain.
    let plain = tmp.path().join("plain");
    cfg.train.keep_every = 0;
    Trainer::open(&cfg, &plain, false).unwrap().run(None, &ProgressBar::hidden()).unwrap();
    let kept: Vec<u64> = train::checkpoints(&plain).unwrap().into_iter().map(|(e, _)| e).collect();
    assert_eq!(kept, [12, 14]);
}

#[test]
fn stages_take_a_checkpoint_overrides_and_threads() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let r = run.to_str().unwrap();
    let mut cfg = tiny_for(12);
    cfg.train.keep_checkpoints = 3;
    Trainer::open(&cfg, &run, false).unwrap().run(None, &ProgressBar::hidden()).unwrap();
    let at = |e: u64| train::read_progress(&train::checkpoint(&run, Some(e)).unwrap().1).unwrap().env_steps;
    let (at_6, at_12) = (at(6), at(12));
    assert!(at_6 < at_12);

    // build-map and evaluate at an older checkpoint agree with each other ...
    let o = build_map_bin(&["--run", r, "--checkpoint", "6", "--threads", "2"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    assert_eq!(map_built_from(&run), (6, at_6));
    let o = evaluate_bin(&["--run", r, "--episodes", "2", "--checkpoint", "6", "--out", "eval-6.parquet"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    let f = TableFile::open(&run.join("eval-6.parquet"), evaluate::SCHEMA).unwrap();
    let t = f.read(&[("trained_env_steps", ColumnType::Exact(DataType::UInt64))]).unwrap();
    assert!(t.primitive::<UInt64Type>("trained_env_steps").unwrap().iter().all(|&s| s == at_6));
    // ... and the latest learner refuses that map.
    assert_exit(&evaluate_bin(&["--run", r, "--episodes", "2"]), 2, "episode 6");
    // A checkpoint the run does not keep is named with the ones it does.
    assert_exit(
        &evaluate_bin(&["--run", r, "--checkpoint", "7"]),
        2,
        "no checkpoint at episode 7 (it keeps: 6, 12)",
    );
    assert_exit(&build_map_bin(&["--run", r, "--checkpoint", "7"]), 2, "no checkpoint at episode 7");

    // --set reaches the planner settings; the learner's keys are refused.
    let o = build_map_bin(&["--run", r, "--set", "planner.landmarks=8"]);
    assert_eq!(o.status.code(), Some(0), "stderr: {}", stderr(&o));
    let f = TableFile::open(&tables::landmarks_path(&map_dir(&run)), tables::LANDMARKS_SCHEMA).unwrap();
    assert_eq!(f.meta_parse::<usize>("k").unwrap(), 8);
    assert_exit(&build_map_bin(&["--run", r, "--set", "train.seed=3"]), 2, "only planner.*");
    assert_exit(&build_map_bin(&["--run", r, "--set", "planner.nope=1"]), 2, "unknown key");
    assert_exit(&build_map_bin(&["--run", r, "--threads", "0"]), 2, "train.threads");

    // ablate: --set applies to every cell and is part of what makes a row done.
    let sweep = |extra: &[&str]| {
        let mut args = vec!["--run", r, "--taus", "4", "--landmarks", "8", "--episodes", "1"];
        args.extend_from_slice(extra);
        ablate_bin(&args)
    };
    assert_exit(&sweep(&["--set", "planner.tau=3"]), 2, "the grid sets");
    let o = sweep(&["--checkpoint", "6", "--set", "planner.min_edge=0"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("1 cell(s) run"), "{}", stderr(&o));
    let (rows, overrides) = landmark::stages::ablate::read_rows(&run.join("ablation.parquet")).unwrap();
    assert_eq!((rows[0].trained_env_steps, overrides), (at_6, vec!["planner.min_edge=0".to_string()]));
    let same = sweep(&["--checkpoint", "6", "--set", "planner.min_edge=0"]);
    assert!(String::from_utf8_lossy(&same.stdout).contains("0 cell(s) run"), "{}", stderr(&same));
    let other = sweep(&["--checkpoint", "6"]);
    assert!(String::from_utf8_lossy(&other.stdout).contains("1 cell(s) run"), "{}", stderr(&other));
}

/// A maze nobody wrote into the code, a loop and two dead ends, with its test goal marked.
const USER_LAYOUT: &str = r#"["1111111", "1r00001", "1011101", "1010001", "1000101", "111g111", "1111111"]"#;

#[test]
fn a_user_layout_trains_maps_plans_and_evaluates_through_every_stage() {
    let tmp = tempfile::tempdir().unwrap();
    let layout_file = tmp.path().join("loop.txt");
    let rows: Vec<String> = serde_json::from_str(USER_LAYOUT).unwrap();
    std::fs::write(&layout_file, format!("# a loop, two dead ends\n{}\n", rows.join("\n"))).unwrap();
    let layout = format!("env_config.layout=\"{}\"", layout_file.display());
    let run = tmp.path().join("run");
    let r = run.to_str().unwrap();
    let cfg = config(
        "pointmaze",
        &[
            &[
                layout.as_str(),
                "env_config.scale=3",
                "env_config.test_horizon=60",
                "env_config.train_horizon=30",
                "train.episodes=6",
                "planner.warmup_episodes=1",
            ][..],
            &TINY,
        ]
        .concat(),
    );
    // The file is read into the config: the run holds the layout itself.
    assert_eq!(
        cfg.env_config.layout,
        Some(landmark::env::maze_task::LayoutSpec::Rows(rows.clone())),
        "the layout file's rows, comments dropped"
    );
    Trainer::open(&cfg, &run, false).unwrap().run(None, &ProgressBar::hidden()).unwrap();
    let saved = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(saved.contains(&format!("layout = {USER_LAYOUT}")), "{saved}");
    std::fs::remove_file(&layout_file).unwrap();

    // Map, plan and evaluate from the run alone: the test pair, far pairs and levels.
    assert_eq!(build_map_bin(&["--run", r]).status.code(), Some(0));
    let o = evaluate_bin(&["--run", r, "--episodes", "2"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // The test goal is the `g` cell (row 5, column 3), not the free cell farthest from the
    // start: the episodes' oracle distances are the maze's from the start to that cell.
    let rows_str: Vec<&str> = rows.iter().map(String::as_str).collect();
    let maze = landmark::env::maze::Maze::new(landmark::env::maze::Layout::parse(&rows_str).unwrap(), 3.0);
    let to_goal = maze.shortest_path([0.0, 0.0], maze.cell_center((5, 3)));
    assert!((to_goal - maze.max_distance()).abs() > 1.0, "the g cell is not the farthest cell");
    let oracle = eval_f32(&run, "oracle_distance");
    assert!(oracle.len() == 4 && oracle.iter().all(|d| (d - to_goal).abs() < 0.5), "{oracle:?} vs {to_goal}");
    let o = evaluate_bin(&["--run", r, "--pairs", "far:4", "--maps", "1"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(eval_f32(&run, "oracle_distance").len(), 8, "four far pairs, with and without the planner");
    let o = evaluate_bin(&["--run", r, "--levels", "--episodes", "1", "--planner", "off"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));

    // Bad layouts: exit 2 naming the cell, before anything is written.
    let train = |set: &str| {
        Command::new(env!("CARGO_BIN_EXE_train"))
            .env_clear()
            .args(["--config", experiment("pointmaze").to_str().unwrap(), "--profile", "smoke"])
            .args(["--set", set, "--out", tmp.path().join("bad").to_str().unwrap()])
            .output()
            .unwrap()
    };
    for (set, needle) in [
        (
            r#"env_config.layout=["11111", "1r101", "11111"]"#,
            "cell (row 1, column 3) is free but not reachable",
        ),
        (r#"env_config.layout=["1111", "1r1", "1111"]"#, "row 1 has 3 cells, row 0 has 4"),
        (r#"env_config.layout=["111", "1x1", "1r1", "111"]"#, "cell (row 1, column 1) is `x`"),
        (r#"env_config.layout=["111", "101", "111"]"#, "needs exactly one start"),
        (
            r#"env_config.layout=[[1, 1, 1], [1, "r", 1], [1, 2, 1], [1, 1, 1]]"#,
            "maze_map cell (row 2, column 1)",
        ),
        ("env_config.scale=0.5", "`env_config.scale` = 0.5 is out of range"),
    ] {
        assert_exit(&train(set), 2, needle);
        assert!(!tmp.path().join("bad").exists(), "{set}: nothing written");
    }
    assert_exit(&train("env_config.preset=\"d4rl-giant\""), 2, "the presets are: gymnasium-u");

    // A benchmark maze by name: its layout, start and goal, and its suite's AntMaze defaults.
    let cfg = config("antmaze", &["env_config.preset=\"gymnasium-large\""]);
    let mut env = landmark::env::make(&cfg.env, &cfg.env_config).unwrap();
    let spec = env.spec();
    assert_eq!((spec.delta, spec.train_horizon, spec.test_horizon), (0.45, 1000, 1000));
    // D4RL's large-maze goal: 6 rows down and 8 columns right of the start, cells of side 4.
    let test = env.reset(landmark::env::Mode::Test, &mut landmark::rng::rng(0, 0));
    assert_eq!(test.desired_goal, [32.0, 24.0]);
}
