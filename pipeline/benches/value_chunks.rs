//! The chunk size of the learners' batched value calls (`agent::CHUNK_ROWS`). A 400-landmark
//! AntMaze map refresh asks for `V(s_i, g_j)` on 160,000 rows: `Q(s, π(s, g), g)` through the
//! AntMaze actor and critic (untrained, 3 × 256, obs 30 / goal 2 / action 8), inputs
//! normalised, as `Agent::values` computes them. This times those rows in chunks of 256 to
//! 16,384 (the size before 1,024) on one thread in `f32`, and checks that every chunk size
//! gives the same bits as chunks of 16,384.
//!
//! `cargo test --bench value_chunks` (needs `make setup` for the ant model).
use std::time::Instant;

use landmark::agent::Precision;
use landmark::agent::ddpg::Ddpg;
use landmark::config::ExperimentConfig;
use landmark::env::{self, Mode, random_action};
use landmark::rng::rng;

mod common;

const ROWS: usize = 160_000;
const CHUNKS: [usize; 7] = [256, 512, 1_024, 2_048, 4_096, 8_192, 16_384];

fn main() {
    println!("{}", common::machine());
    tch::set_num_threads(1);
    let (rows, repeats) = common::sized((ROWS, 5), (4_096, 1));
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../experiments/antmaze.toml");
    let config = ExperimentConfig::load(&path, "paper", &[]).expect("antmaze config");
    let mut env = env::make("antmaze", &config.env_config).expect("antmaze (run `make setup`)");
    let ddpg = config.ddpg.as_ref().expect("antmaze is a DDPG experiment");
    let agent = Ddpg::new(ddpg, env.spec(), config.train.gamma, tch::Device::Cpu).expect("learner");
    // States and goals the ant really visits: one random-action episode, its rows repeated.
    let (mut obs, mut goals) = (Vec::new(), Vec::new());
    let space = env.spec().action.clone();
    let mut r = rng(1, 0);
    let mut s = env.reset(Mode::Train, &mut r);
    while obs.len() < rows * s.obs.len() {
        obs.extend(&s.obs);
        goals.extend(&s.achieved_goal);
        s = env.step(random_action(&space, &mut r).as_action()).observation;
    }
    let reference = agent.values_in_chunks(&obs, &goals, Precision::F32, 16_384).expect("values");
    println!("{rows} rows of Q(s, pi(s, g), g), one thread, f32: median of {repeats} (min)");
    for chunk in CHUNKS {
        let mut times: Vec<f64> = (0..repeats)
            .map(|_| {
                let t = Instant::now();
                let v = agent.values_in_chunks(&obs, &goals, Precision::F32, chunk).expect("values");
                let ms = t.elapsed().as_secs_f64() * 1e3;
                assert!(
                    v.iter().zip(&reference).all(|(a, b)| a.to_bits() == b.to_bits()),
                    "chunks of {chunk} changed the values"
                );
                ms
            })
            .collect();
        times.sort_by(|a, b| a.partial_cmp(b).expect("finite times"));
        println!(
            "chunk {chunk:>6}: {:>6.0} ms ({:>6.0}), values bit-equal",
            times[times.len() / 2],
            times[0]
        );
    }
}
