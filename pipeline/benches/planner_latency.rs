//! Planner latency with the AntMaze DDPG networks (3 × 256, obs 30 / goal 2 / action 8) at 100,
//! 200 and 400 landmarks: a map refresh (2,000 replay candidates, FPS, the k² batched distance
//! call, the τ clip, Floyd–Warshall with next hops), a new goal (k rows and the O(k²) goal
//! column) and a step (k + 1 rows and the O(k) scan). Milliseconds, median of several runs, on
//! 1 and 2 threads. The networks are untrained: the cost does not depend on the weights.
//!
//! `cargo test --bench planner_latency` (needs `make setup` for the ant model).
use std::time::Instant;

use landmark::config::{DistanceKind, ExperimentConfig, PlannerConfig};
use landmark::env::{self, EnvConfig, Mode};
use landmark::map::planner::{Planner, build_map};
use landmark::replay::{ReplaySpec, ReplayStore};
use landmark::rng::rng;
use landmark::rollout::{random_action, run_episode};

const LANDMARKS: [usize; 3] = [100, 200, 400];
const EPISODES: u64 = 40;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).expect("finite times"));
    v[v.len() / 2]
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../experiments/antmaze.toml");
    let config = ExperimentConfig::load(&path, "paper", &[]).expect("antmaze config");
    let mut env = env::make("antmaze", &EnvConfig::default()).expect("antmaze (run `make setup`)");
    let mut store = ReplayStore::new(ReplaySpec::from_env(env.spec()), 1_000_000).expect("store");
    let space = env.spec().action.clone();
    for id in 0..EPISODES {
        let ep =
            run_episode(env.as_mut(), Mode::Train, id, &mut rng(1, id), |_, r| Ok(random_action(&space, r)))
                .expect("episode");
        store.push(ep).expect("push");
    }
    let agent = landmark::agent::build(&config, env.spec(), tch::Device::Cpu, 0).expect("agent");
    println!("landmarks threads refresh_ms goal_ms step_ms");
    for threads in [1, 2] {
        tch::set_num_threads(threads);
        for k in LANDMARKS {
            let cfg = PlannerConfig { landmarks: k, candidates: 2000, ..config.planner.clone() };
            let mut r = rng(2, k as u64);
            let (mut refresh, mut goal, mut step) = (Vec::new(), Vec::new(), Vec::new());
            let mut planner = None;
            for _ in 0..3 {
                let t = Instant::now();
                let map = build_map(&store, agent.as_ref(), &cfg, DistanceKind::NegV, &mut r).expect("map");
                refresh.push(ms(t));
                planner = Some(Planner::new(map, &cfg, DistanceKind::NegV, env.spec().delta));
            }
            let mut planner = planner.expect("a planner");
            let mut obs = env.reset(Mode::Test, &mut r);
            for _ in 0..20 {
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
            println!("{k} {threads} {:.1} {:.2} {:.3}", median(refresh), median(goal), median(step));
        }
    }
}
