//! All-pairs shortest paths on random dense graphs, in one run: our Floyd–Warshall (blocked,
//! bit-exact, next hops; `landmark_core::floyd_warshall`) on 1 and 2 rayon threads beside a
//! plain triple loop over a flat row-major slice (distances only, the textbook loop as one
//! would write it in C) and the textbook loop with next hops, plus the authors' soft min-plus
//! (20 rounds). Milliseconds, best of a few runs; a method is skipped at a size where its
//! time, extrapolated as n³ from the previous size, would exceed 30 s.
//!
//! `cargo test --bench floyd_warshall` (a harness-free bench runs its `main` under `cargo test`,
//! in the workspace's one optimised profile).
use std::time::Instant;

use landmark::map::{ShortestPath, Weights};
use landmark_core::floyd_warshall::{Isa, textbook};
use rand::Rng as _;

mod common;

const SIZES: [usize; 5] = [100, 200, 400, 1000, 2000];
const SKIP_ABOVE_S: f64 = 30.0;

/// Best wall time in ms of `reps` runs of `f`, and the last result.
fn time<T>(reps: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..reps {
        let t0 = Instant::now();
        let r = f();
        best = best.min(t0.elapsed().as_secs_f64() * 1e3);
        out = Some(r);
    }
    (best, out.expect("at least one run"))
}

/// The plain loop: `d[i][j] ← min(d[i][j], d[i][k] + d[k][j])` over a flat row-major slice,
/// distances only (row `k` does not change in step `k`, so it is read from a copy).
fn plain(n: usize, d: &mut [f32]) {
    let mut row_k = vec![0.0f32; n];
    for k in 0..n {
        row_k.copy_from_slice(&d[k * n..(k + 1) * n]);
        for i in 0..n {
            let dik = d[i * n + k];
            for (x, &y) in d[i * n..(i + 1) * n].iter_mut().zip(&row_k) {
                let c = dik + y;
                if c < *x {
                    *x = c;
                }
            }
        }
    }
}

/// `w` as a flat row-major slice.
fn row_major(w: &Weights) -> Vec<f32> {
    let n = w.n();
    (0..n * n).map(|x| w.get(x / n, x % n)).collect()
}

/// Whether a method that took `last` ms at `last_n` nodes would stay under the limit at `n`.
fn affordable(last: Option<(usize, f64)>, n: usize) -> bool {
    last.is_none_or(|(m, ms)| ms * (n as f64 / m as f64).powi(3) <= SKIP_ABOVE_S * 1e3)
}

fn cell(ms: Option<f64>) -> String {
    ms.map_or_else(|| "skipped".to_string(), |ms| format!("{ms:.1}"))
}

fn main() {
    println!("{}; kernels: {:?}", common::machine(), Isa::best());
    let pool = |threads| rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("rayon pool");
    let (one, two) = (pool(1), pool(2));
    let soft = ShortestPath::AUTHORS_SOFT;
    let (mut last_plain, mut last_textbook, mut last_soft) = (None, None, None);
    println!(
        "| N | ours 1 thread (ms) | ours 2 threads (ms) | relaxations/ns (1 thread) | plain flat loop, distances only (ms) | ours / plain | textbook with next hops (ms) | soft 1 thread (ms) | soft 2 threads (ms) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for n in common::sized(&SIZES[..], &SIZES[..1]).iter().copied() {
        let mut r = landmark::rng::rng(n as u64, 0);
        let w = Weights::from_fn(n, |_, _| r.random_range(1.0f32..100.0)).expect("weights");
        let reps = if n <= 400 {
            5
        } else if n <= 1000 {
            3
        } else {
            2
        };
        let (ours1, sp) = time(reps, || one.install(|| w.shortest_paths(ShortestPath::Exact)));
        let (ours2, _) = time(reps, || two.install(|| w.shortest_paths(ShortestPath::Exact)));
        let plain_ms = affordable(last_plain, n).then(|| {
            let (ms, d) = time(if n <= 400 { 3 } else { 1 }, || {
                let mut d = row_major(&w);
                plain(n, &mut d);
                d
            });
            // The same sums in the same order: the distances must agree to the bit.
            for (x, &got) in d.iter().enumerate() {
                assert_eq!(got.to_bits(), sp.distance(x / n, x % n).to_bits(), "plain loop vs ours at {x}");
            }
            last_plain = Some((n, ms));
            ms
        });
        let textbook_ms = affordable(last_textbook, n).then(|| {
            let hops = landmark_core::floyd_warshall::initial_hops(w.as_mat());
            let (ms, h) = time(1, || {
                let (mut d, mut h) =
                    (row_major(&w), (0..n * n).map(|x| hops[(x / n, x % n)]).collect::<Vec<_>>());
                textbook(n, &mut d, &mut h);
                h
            });
            for (x, &got) in h.iter().enumerate() {
                assert_eq!(got, sp.next_hops()[(x / n, x % n)], "textbook next hop vs ours at {x}");
            }
            last_textbook = Some((n, ms));
            ms
        });
        let soft_ms = affordable(last_soft, n).then(|| {
            let (ms1, _) = time(1, || one.install(|| w.shortest_paths(soft)));
            let (ms2, _) = time(1, || two.install(|| w.shortest_paths(soft)));
            last_soft = Some((n, ms1.min(ms2)));
            (ms1, ms2)
        });
        let rate = (n as f64).powi(3) / (ours1 * 1e6);
        let ratio = plain_ms.map_or_else(|| "–".to_string(), |p| format!("{:.2}", ours1 / p));
        println!(
            "| {n} | {ours1:.1} | {ours2:.1} | {rate:.2} | {} | {ratio} | {} | {} | {} |",
            cell(plain_ms),
            cell(textbook_ms),
            cell(soft_ms.map(|s| s.0)),
            cell(soft_ms.map(|s| s.1))
        );
    }

    // A map as the planner sees it: landmarks spread over a plane, distance ∝ Euclidean, τ
    // keeping each landmark's near neighbours only.
    let n = common::sized(1000, 100);
    let mut r = landmark::rng::rng(7, 0);
    let pts: Vec<[f32; 2]> =
        (0..n).map(|_| [r.random_range(0.0f32..100.0), r.random_range(0.0f32..100.0)]).collect();
    let w = Weights::from_fn(n, |i, j| {
        ((pts[i][0] - pts[j][0]).powi(2) + (pts[i][1] - pts[j][1]).powi(2)).sqrt()
    })
    .expect("weights");
    let clipped = w.clip(10.0, true).expect("clip");
    let (ms, sp) = time(common::sized(3, 1), || one.install(|| clipped.shortest_paths(ShortestPath::Exact)));
    let unreachable = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .filter(|&(i, j)| !sp.distance(i, j).is_finite())
        .count();
    println!(
        "\nplanar map, τ-clipped, N = {n} ({} of {} edges kept, {unreachable} unreachable pairs): Floyd–Warshall 1 thread {ms:.1} ms",
        clipped.edge_count(),
        n * (n - 1)
    );
}
