//! Planner latency with the AntMaze DDPG networks (3 × 256, obs 30 / goal 2 / action 8) at 100,
//! 200 and 400 landmarks: a map refresh (2,000 replay candidates, FPS, the k² batched distance
//! call, the τ clip, Floyd–Warshall with next hops), a new goal (k rows and the O(k²) goal
//! column) and a step (k + 1 rows and the O(k) scan). Milliseconds, median of several runs, on
//! 1 and 2 threads, with the distance calls in `f32` and in bfloat16 (`planner.precision`).
//!
//! By default the networks are untrained. A refresh and a new goal cost the same whatever the
//! weights, but a step does not: its route search stops early by how the learned distances
//! rank the landmarks, and untrained distances (all ≈ 0) make it stop at once. For step figures
//! that mean something, set `PLANNER_BENCH_RUN` to a trained run folder: its config, latest
//! checkpoint and replay are used instead (its own network sizes and env).
//!
//! First it prints how far the bfloat16 landmark-pair distances are from the `f32` ones (only
//! meaningful for a trained run).
//!
//! `cargo test --bench planner_latency` (needs `make setup` for the ant model), or
//! `PLANNER_BENCH_RUN=runs/quick/pointmaze/seed-1 cargo test --bench planner_latency`.
use std::path::Path;
use std::time::Instant;

use landmark::agent::Agent;

use landmark::agent::Precision;
use landmark::config::ExperimentConfig;
use landmark::env::random_action;
use landmark::env::{self, EnvConfig, GoalEnv, GoalMetric, Mode};
use landmark::map::PlannerConfig;
use landmark::map::planner::{Planner, build_map};
use landmark::replay::{ReplaySpec, ReplayStore};
use landmark::rng::rng;
use landmark::rollout::run_episode;
use landmark::run as train;

mod common;

const LANDMARKS: [usize; 3] = [100, 200, 400];
const EPISODES: u64 = 40;

/// The landmark counts measured (one small count under `BENCH_SMOKE`).
fn landmark_counts() -> &'static [usize] {
    common::sized(&LANDMARKS[..], &[8])
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).expect("finite times"));
    v[v.len() / 2]
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// The learner, env and replay to plan with.
struct Setup {
    config: ExperimentConfig,
    env: Box<dyn GoalEnv>,
    store: ReplayStore,
    agent: Box<dyn Agent>,
}

/// Untrained AntMaze networks over a replay of random episodes.
fn untrained_antmaze() -> Setup {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../experiments/antmaze.toml");
    let config = ExperimentConfig::load(&path, "paper", &[]).expect("antmaze config");
    let mut env = env::make("antmaze", &EnvConfig::default()).expect("antmaze (run `make setup`)");
    let mut store = ReplayStore::new(ReplaySpec::from_env(env.spec()), 1_000_000).expect("store");
    let space = env.spec().action.clone();
    for id in 0..common::sized(EPISODES, 4) {
        let ep =
            run_episode(env.as_mut(), Mode::Train, id, &mut rng(1, id), |_, r| Ok(random_action(&space, r)))
                .expect("episode");
        store.push(ep).expect("push");
    }
    let agent = landmark::agent::build(config.learner(), env.spec(), config.train.gamma, tch::Device::Cpu, 0)
        .expect("agent");
    Setup { config, env, store, agent }
}

/// A trained run's learner (latest checkpoint) and replay.
fn trained(run: &Path) -> Setup {
    let config = ExperimentConfig::load_resolved(run).expect("the run's config");
    let env = env::make(&config.env, &config.env_config).expect("the run's env");
    let (_, ckpt) = train::latest_checkpoint(run).expect("a checkpoint");
    let progress = train::read_progress(&ckpt).expect("its progress");
    let agent = train::load_agent(&config, env.as_ref(), Some(&ckpt)).expect("the learner");
    let store =
        train::load_replay(&config, env.as_ref(), run, Some(progress.replay_shards)).expect("the replay");
    Setup { config, env, store, agent }
}

/// How far bfloat16 landmark-pair distances are from `f32` ones on the same landmarks: mean and
/// largest absolute difference in steps, and how many pairs change side of the τ clip.
fn bf16_agreement(config: &ExperimentConfig, store: &ReplayStore, agent: &dyn Agent, metric: &GoalMetric) {
    println!("landmarks pairs mean_abs_diff max_abs_diff tau_flips");
    for &k in landmark_counts() {
        let [exact, low] = [Precision::F32, Precision::Bf16].map(|precision| {
            let cfg = PlannerConfig { landmarks: k, precision, ..config.planner.clone() };
            build_map(store, agent, &cfg, config.distance, metric, &mut rng(3, k as u64)).expect("map")
        });
        let tau = config.planner.tau as f32;
        let (mut sum, mut max, mut flips, mut pairs) = (0.0f64, 0.0f32, 0, 0);
        for i in 0..exact.k {
            for j in (0..exact.k).filter(|&j| j != i) {
                let (a, b) = (exact.estimates.get(i, j), low.estimates.get(i, j));
                if !(a.is_finite() && b.is_finite()) {
                    continue;
                }
                sum += f64::from((a - b).abs());
                max = max.max((a - b).abs());
                flips += usize::from((a <= tau) != (b <= tau));
                pairs += 1;
            }
        }
        println!("{} {pairs} {:.3} {max:.3} {flips}", exact.k, sum / pairs as f64);
    }
}

fn main() {
    println!("{}", common::machine());
    let Setup { config, mut env, store, agent } = match std::env::var_os("PLANNER_BENCH_RUN") {
        Some(run) => trained(Path::new(&run)),
        None => untrained_antmaze(),
    };
    let hidden = config.ddpg.as_ref().map(|d| d.hidden.clone()).unwrap_or_default();
    println!("env {} (obs {}), DDPG hidden layers {hidden:?}", config.env, env.spec().obs_dim());
    bf16_agreement(&config, &store, agent.as_ref(), &env.goal_metric());
    println!("landmarks threads precision refresh_ms goal_ms step_ms");
    let settings = [1, 2].into_iter().flat_map(|t| [Precision::F32, Precision::Bf16].map(|p| (t, p)));
    for (threads, precision) in settings {
        tch::set_num_threads(threads);
        let (candidates, repeats) = common::sized((2000, 3), (50, 1));
        for &k in landmark_counts() {
            let cfg = PlannerConfig { landmarks: k, candidates, precision, ..config.planner.clone() };
            let mut r = rng(2, k as u64);
            let (mut refresh, mut goal, mut step) = (Vec::new(), Vec::new(), Vec::new());
            let mut planner = None;
            for _ in 0..repeats {
                let t = Instant::now();
                let map =
                    build_map(&store, agent.as_ref(), &cfg, config.distance, &env.goal_metric(), &mut r)
                        .expect("map");
                refresh.push(ms(t));
                planner = Some(Planner::new(map, &cfg, config.distance, env.goal_metric(), env.spec().delta));
            }
            let mut planner = planner.expect("a planner");
            let mut obs = env.reset(Mode::Test, &mut r);
            for _ in 0..common::sized(20, 1) {
                let t = Instant::now();
                planner.set_goal(agent.as_ref(), &obs.desired_goal).expect("goal");
                goal.push(ms(t));
                for _ in 0..10 {
                    let t = Instant::now();
                    planner.subgoal(agent.as_ref(), &obs.obs, &obs.achieved_goal, &mut r).expect("subgoal");
                    step.push(ms(t));
                }
                obs = env.reset(Mode::Train, &mut r);
            }
            println!(
                "{k} {threads} {precision:?} {:.1} {:.2} {:.3}",
                median(refresh),
                median(goal),
                median(step)
            );
        }
    }
}
