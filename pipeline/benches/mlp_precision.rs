//! What bfloat16 could buy a gradient update: forward and backward of one 3 × 256 ReLU MLP
//! (input 40, output 1, batch 256, the AntMaze critic's shape) with `f32` weights, computed in
//! `f32` and with weights and activations cast to bfloat16 (`f32` master weights, the loss in
//! `f32`), on one thread. The learners' updates stay `f32`: this measures the headroom only
//! (BENCHMARKS.md, trainer throughput).
//!
//! `cargo test --bench mlp_precision`.
use std::time::Instant;

use tch::{Device, Kind, Tensor};

mod common;

fn main() {
    println!("{}", common::machine());
    tch::set_num_threads(1);
    let (batch, input, hidden) = (256i64, 40i64, 256i64);
    let shapes = [(input, hidden), (hidden, hidden), (hidden, hidden), (hidden, 1)];
    for kind in [Kind::Float, Kind::BFloat16] {
        let weights: Vec<Tensor> = shapes
            .iter()
            .map(|&(i, o)| Tensor::randn([o, i], (Kind::Float, Device::Cpu)).set_requires_grad(true))
            .collect();
        let x = Tensor::randn([batch, input], (Kind::Float, Device::Cpu));
        let step = || {
            let mut y = x.to_kind(kind);
            for (n, w) in weights.iter().enumerate() {
                y = y.matmul(&w.to_kind(kind).tr());
                if n + 1 < weights.len() {
                    y = y.relu();
                }
            }
            y.to_kind(Kind::Float).square().mean(None).backward();
            for w in &weights {
                let _ = w.grad().zero_();
            }
        };
        let (warm, n) = common::sized((20, 500), (1, 1));
        for _ in 0..warm {
            step();
        }
        let t = Instant::now();
        for _ in 0..n {
            step();
        }
        let ms = t.elapsed().as_secs_f64() * 1e3 / f64::from(n);
        println!("{kind:?}: {ms:.3} ms per forward + backward");
    }
}
