//! All-pairs shortest paths on random dense graphs: our Floyd–Warshall (faer storage, column
//! update, next hops) on 1 and 2 rayon threads, a naive triple loop over `Vec<Vec<f32>>`
//! (distances only), and the authors' soft min-plus (20 rounds). Milliseconds, best of a few
//! runs; a method is skipped at a size where its time, extrapolated as n³ from the previous
//! size, would exceed 30 s.
//!
//! `cargo test --bench floyd_warshall` (a harness-free bench runs its `main` under `cargo test`,
//! in the workspace's one optimised profile).
use std::time::Instant;

use landmark::map::{ShortestPath, Weights};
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

/// The textbook loop, as it is usually first written.
fn naive(w: &Weights) -> Vec<Vec<f32>> {
    let n = w.n();
    let mut d: Vec<Vec<f32>> = (0..n).map(|i| (0..n).map(|j| w.get(i, j)).collect()).collect();
    for k in 0..n {
        for i in 0..n {
            for j in 0..n {
                let c = d[i][k] + d[k][j];
                if c < d[i][j] {
                    d[i][j] = c;
                }
            }
        }
    }
    d
}

/// Whether a method that took `last` ms at `last_n` nodes would stay under the limit at `n`.
fn affordable(last: Option<(usize, f64)>, n: usize) -> bool {
    last.is_none_or(|(m, ms)| ms * (n as f64 / m as f64).powi(3) <= SKIP_ABOVE_S * 1e3)
}

fn cell(ms: Option<f64>) -> String {
    ms.map_or_else(|| "skipped".to_string(), |ms| format!("{ms:.1}"))
}

fn main() {
    let pool = |threads| rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("rayon pool");
    let (one, two) = (pool(1), pool(2));
    let soft = ShortestPath::AUTHORS_SOFT;
    let mut last_naive = None;
    let mut last_soft = None;
    println!(
        "| N | FW 1 thread (ms) | FW 2 threads (ms) | relaxations/ns (1 thread) | naive Vec<Vec> (ms) | soft 1 thread (ms) | soft 2 threads (ms) |"
    );
    println!("|---|---|---|---|---|---|---|");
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
        let (fw1, sp) = time(reps, || one.install(|| w.shortest_paths(ShortestPath::Exact)));
        let (fw2, _) = time(reps, || two.install(|| w.shortest_paths(ShortestPath::Exact)));
        let naive_ms = affordable(last_naive, n).then(|| {
            let (ms, d) = time(if n <= 400 { 3 } else { 1 }, || naive(&w));
            // Same operations in the same order: the results must agree to the bit.
            for (i, row) in d.iter().enumerate() {
                for (j, &x) in row.iter().enumerate() {
                    assert_eq!(x, sp.distance(i, j), "naive and Floyd–Warshall disagree at {i} → {j}");
                }
            }
            last_naive = Some((n, ms));
            ms
        });
        let soft_ms = affordable(last_soft, n).then(|| {
            let (ms1, _) = time(1, || one.install(|| w.shortest_paths(soft)));
            let (ms2, _) = time(1, || two.install(|| w.shortest_paths(soft)));
            last_soft = Some((n, ms1.min(ms2)));
            (ms1, ms2)
        });
        let rate = (n as f64).powi(3) / (fw1 * 1e6);
        let (soft1, soft2) = (soft_ms.map(|s| s.0), soft_ms.map(|s| s.1));
        println!(
            "| {n} | {fw1:.1} | {fw2:.1} | {rate:.2} | {} | {} | {} |",
            cell(naive_ms),
            cell(soft1),
            cell(soft2)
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
