//! How fast a landmark map goes stale while the networks train: the question behind
//! `planner.refresh_every` (reuse a map for K episodes instead of rebuilding it each time).
//!
//! From the latest checkpoint of a run (`BENCH_RUN=<run folder>`: its config and checkpoint are
//! copied, its replay shards hard-linked, into a temporary folder, so the run is not touched)
//! or, without one, a fresh run of `EXPERIMENT`'s paper config trained `WARM` episodes, it
//! builds one map, then trains `BENCH_EPISODES` more episodes (default 20) one at a time and
//! after each recomputes the network's distances between the same landmarks. Per episode since
//! the map: the share of landmark pairs whose edge changed side of τ against the first map and
//! against the previous episode's, the share of routes whose first hop changed, and the mean
//! relative change of the finite distances.
//!
//! `cargo test --bench map_drift [-- EXPERIMENT]` (default `antmaze`; ignored with `BENCH_RUN`).
//! One thread.
use std::path::Path;

use indicatif::ProgressBar;
use landmark::config::ExperimentConfig;
use landmark::map::planner::{build_map, connect, landmark_estimates};
use landmark::map::{ShortestPaths, Weights};
use landmark::stages::train::Trainer;

mod common;

/// Episodes a fresh run trains before its map is built (past the planner's warm-up).
const WARM: u64 = 25;

/// A copy of `run` in `to` that a trainer can resume: the config, the latest checkpoint, and
/// hard links to the replay shards.
fn copy_run(run: &Path, to: &Path) {
    std::fs::create_dir_all(to.join("checkpoints")).expect("the copy's folders");
    std::fs::copy(run.join("config.toml"), to.join("config.toml")).expect("the run's config");
    let mut ckpts: Vec<_> = std::fs::read_dir(run.join("checkpoints"))
        .expect("the run's checkpoints")
        .map(|e| e.expect("a checkpoint entry").path())
        .filter(|p| p.join("trainer.json").exists())
        .collect();
    ckpts.sort();
    let last = ckpts.pop().expect("the run has a checkpoint");
    let dest = to.join("checkpoints").join(last.file_name().expect("a checkpoint name"));
    std::fs::create_dir_all(&dest).expect("the checkpoint copy");
    for f in std::fs::read_dir(&last).expect("the checkpoint's files") {
        let f = f.expect("a checkpoint file").path();
        std::fs::copy(&f, dest.join(f.file_name().expect("a file name"))).expect("copying a checkpoint file");
    }
    std::fs::create_dir_all(to.join("replay")).expect("the replay folder");
    for f in std::fs::read_dir(run.join("replay")).expect("the run's replay") {
        let f = f.expect("a replay entry").path();
        std::fs::hard_link(&f, to.join("replay").join(f.file_name().expect("a shard name")))
            .expect("linking a replay shard");
    }
}

/// The share of ordered pairs `i ≠ j` whose kept edge (finite after the τ clip) differs.
fn flipped(a: &Weights, b: &Weights) -> f64 {
    let n = a.n();
    let mut count = 0usize;
    for i in 0..n {
        for j in (0..n).filter(|&j| j != i) {
            count += usize::from(a.get(i, j).is_finite() != b.get(i, j).is_finite());
        }
    }
    count as f64 / (n * n.saturating_sub(1)).max(1) as f64
}

/// The share of ordered pairs `i ≠ j` whose route's first hop differs.
fn rerouted(a: &ShortestPaths, b: &ShortestPaths) -> f64 {
    let (ha, hb) = (a.next_hops(), b.next_hops());
    let n = ha.nrows();
    let mut count = 0usize;
    for i in 0..n {
        for j in (0..n).filter(|&j| j != i) {
            count += usize::from(ha[(i, j)] != hb[(i, j)]);
        }
    }
    count as f64 / (n * n.saturating_sub(1)).max(1) as f64
}

/// The mean of `|b − a| / a` over the pairs finite and positive in both.
fn relative_change(a: &Weights, b: &Weights) -> f64 {
    let n = a.n();
    let (mut sum, mut count) = (0.0, 0usize);
    for i in 0..n {
        for j in (0..n).filter(|&j| j != i) {
            let (x, y) = (a.get(i, j), b.get(i, j));
            if x.is_finite() && y.is_finite() && x > 0.0 {
                sum += f64::from((y - x).abs() / x);
                count += 1;
            }
        }
    }
    sum / count.max(1) as f64
}

fn main() {
    println!("{}", common::machine());
    tch::set_num_threads(1);
    let episodes: u64 =
        std::env::var("BENCH_EPISODES").ok().and_then(|v| v.parse().ok()).unwrap_or(common::sized(20, 1));
    let dir = tempfile::tempdir().expect("a temporary run folder");
    let run = dir.path().join("run");
    let bar = ProgressBar::hidden();
    let (mut trainer, config) = match std::env::var_os("BENCH_RUN") {
        Some(src) => {
            let src = Path::new(&src);
            copy_run(src, &run);
            let mut config = ExperimentConfig::load_resolved(&run).expect("the run's config");
            let mut trainer = Trainer::open(&config, &run, true).expect("resuming the copy");
            // Room for the measured episodes, whatever budget the run had.
            config.train.episodes = trainer.progress().episode + episodes;
            drop(trainer);
            trainer = Trainer::open(&config, &run, true).expect("resuming the copy with the longer budget");
            println!("{}: from {} at episode {}", config.env, src.display(), trainer.progress().episode);
            (trainer, config)
        }
        None => {
            let name = std::env::args().skip(1).find(|a| !a.starts_with('-')).unwrap_or("antmaze".into());
            let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../experiments/{name}.toml"));
            let warm = common::sized(WARM, 3);
            let mut sets = vec![
                format!("train.episodes={}", warm + episodes),
                format!("train.eval_every={}", warm + episodes),
                format!("train.checkpoint_every={}", warm + episodes),
                "train.keep_every=0".to_string(),
                "train.threads=1".to_string(),
                format!("planner.warmup_episodes={}", warm.min(2)),
            ];
            if common::smoke() {
                let tiny = [
                    "train.updates_per_episode=2",
                    "train.eval_episodes=1",
                    "planner.eval_maps=1",
                    "planner.landmarks=8",
                ];
                sets.extend(tiny.map(String::from));
            }
            let config = ExperimentConfig::load(&path, "paper", &sets).expect("the bench overrides");
            let mut trainer = Trainer::open(&config, &run, false).expect("a trainer");
            trainer.run(Some(warm), &bar).expect("warm-up episodes");
            println!("{name}: a fresh run after {warm} episodes");
            (trainer, config)
        }
    };
    let cfg = &config.planner;
    let metric = landmark::env::make(&config.env, &config.env_config).expect("the env").goal_metric();
    let mut r = landmark::rng::rng(config.train.seed, 0xd21f7);
    let map =
        build_map(trainer.store(), trainer.agent(), cfg, config.distance, &metric, &mut r).expect("a map");
    println!(
        "{} landmarks, τ {}, {} updates per episode; {} of {} pairs kept in the first map",
        map.k,
        cfg.tau,
        config.train.updates_per_episode,
        (0..map.k)
            .flat_map(|i| (0..map.k).map(move |j| (i, j)))
            .filter(|&(i, j)| i != j && map.kept.get(i, j).is_finite())
            .count(),
        map.k * map.k.saturating_sub(1)
    );
    println!(
        "| episodes since the map | edges across τ vs first map | vs previous episode | first hops changed vs first map | mean relative change of d |"
    );
    println!("|---:|---:|---:|---:|---:|");
    let mut previous = map.kept.clone();
    for e in 1..=episodes {
        trainer.run(Some(1), &bar).expect("a training episode");
        let est =
            landmark_estimates(trainer.agent(), map.k, &map.obs, &map.goals, config.distance, cfg.precision)
                .expect("the landmarks' distances");
        let (kept, paths) = connect(&est, cfg).expect("the graph");
        println!(
            "| {e} | {:.2}% | {:.2}% | {:.2}% | {:.2}% |",
            100.0 * flipped(&map.kept, &kept),
            100.0 * flipped(&previous, &kept),
            100.0 * rerouted(&map.paths, &paths),
            100.0 * relative_change(&map.estimates, &est)
        );
        previous = kept;
    }
}
