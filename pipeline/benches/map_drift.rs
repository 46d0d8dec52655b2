//! How fast a landmark map goes stale while the networks train: the question behind
//! `planner.refresh_every` (reuse a map for K episodes instead of rebuilding it each time).
//!
//! From the latest checkpoint of a run (`BENCH_RUN=<run folder>`: forked into a temporary
//! folder with `landmark::run::fork`, replay hard-linked, so the run is not touched)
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
            // A fork of the run at its latest checkpoint (replay hard-linked), with room for
            // the measured episodes whatever budget the run had.
            let src = Path::new(&src);
            let (_, ckpt) = landmark::run::latest_checkpoint(src).expect("the run's latest checkpoint");
            let at = landmark::run::read_progress(&ckpt).expect("its counters").episode;
            let budget = format!("train.episodes={}", at + episodes);
            let config = ExperimentConfig::load_resolved_with(src, &[budget]).expect("the run's config");
            landmark::run::fork::fork(src, None, &run, &config).expect("a fork of the run");
            let trainer = Trainer::open(&config, &run, true).expect("resuming the fork");
            println!("{}: from {} at episode {at}", config.env, src.display());
            (trainer, config)
        }
        None => {
            let name = std::env::args().skip(1).find(|a| !a.starts_with('-')).unwrap_or("antmaze".into());
            let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../experiments/{name}.toml"));
            let warm = common::sized(WARM, 3);
            let mut sets = common::fresh_run_overrides(warm + episodes);
            sets.push(format!("planner.warmup_episodes={}", warm.min(2)));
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
        let est = landmark_estimates(
            trainer.agent(),
            map.k,
            &map.obs,
            &map.goals,
            config.distance,
            cfg.precision,
            None,
        )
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
