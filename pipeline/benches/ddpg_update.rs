//! DDPG update throughput: the same update as bench/ddpg_update.py (3 × 256 ReLU actor and
//! critic, batch 256, obs 10 / goal 3 / action 4), timed as the best of 3 runs of 500 updates.
//!
//! `cargo bench --bench ddpg_update [-- THREADS]` (default 2 threads). The update also runs in
//! mixed bfloat16 (`ddpg.update_precision = "bf16"`) beside it, where the CPU has bfloat16
//! natively (or always with `BENCH_BF16=1`).
use std::time::Instant;

use landmark::agent::{Agent, ddpg::Ddpg};
use landmark::agent::{DdpgConfig, Precision};
use landmark::env::{ActionSpace, BoxSpace, EnvSpec, RewardKind};
use landmark::replay::{ActionKind, Batch, BatchActions};
use rand::Rng as _;

mod common;

const OBS: usize = 10;
const GOAL: usize = 3;
const ACT: usize = 4;
const BATCH: usize = 256;
const WARMUP: usize = 50;
const UPDATES: usize = 500;

fn main() {
    println!("{}", common::machine());
    let threads: i32 = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(2);
    tch::set_num_threads(threads);
    let spec = EnvSpec {
        name: "bench".into(),
        observation: BoxSpace::uniform(OBS, -10.0, 10.0),
        goal: BoxSpace::uniform(GOAL, -10.0, 10.0),
        action: ActionSpace::Continuous(BoxSpace::uniform(ACT, -1.0, 1.0)),
        train_horizon: 50,
        test_horizon: 50,
        delta: 0.05,
        reward: RewardKind::Sparse,
    };
    let mut precisions = vec![Precision::F32];
    if Precision::Auto.on_this_cpu() == Precision::Bf16 || std::env::var_os("BENCH_BF16").is_some() {
        precisions.push(Precision::Bf16);
    }
    for precision in precisions {
        // Normalisation is off in the Python reference, so it is off here too.
        let cfg = DdpgConfig {
            hidden: vec![256, 256, 256],
            normalize: false,
            update_precision: precision,
            ..DdpgConfig::default()
        };
        let best = time_updates(&cfg, &spec);
        let label = match precision {
            Precision::F32 => String::new(),
            p => format!(", {p:?} updates"),
        };
        println!(
            "rust-tch threads={threads}{label}: {:.3} ms/update (best of 3 x {})",
            best * 1e3,
            common::sized(UPDATES, 2)
        );
    }
}

/// Seconds per update of a learner with `cfg` on a fixed random batch: best of 3 runs.
fn time_updates(cfg: &DdpgConfig, spec: &EnvSpec) -> f64 {
    tch::manual_seed(0);
    let mut agent = Ddpg::new(cfg, spec, 0.98, tch::Device::Cpu).expect("ddpg");

    let mut r = landmark::rng::rng(0, 0);
    let mut noise = |n: usize| (0..n).map(|_| r.random_range(-1.0f32..1.0)).collect::<Vec<_>>();
    let mut batch = Batch::empty(OBS, GOAL, ActionKind::Continuous { dim: ACT });
    batch.obs = noise(BATCH * OBS);
    batch.next_obs = noise(BATCH * OBS);
    batch.goal = noise(BATCH * GOAL);
    batch.action = BatchActions::Continuous(noise(BATCH * ACT));
    batch.reward = noise(BATCH).iter().map(|x| if *x > -0.8 { -1.0 } else { 0.0 }).collect();

    let (warmup, updates) = common::sized((WARMUP, UPDATES), (1, 2));
    for _ in 0..warmup {
        agent.update(&batch).expect("update");
    }
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t0 = Instant::now();
        for _ in 0..updates {
            agent.update(&batch).expect("update");
        }
        best = best.min(t0.elapsed().as_secs_f64() / updates as f64);
    }
    best
}
