//! Landmark selection (paper §5.3): draw `n_candidates` states uniformly from the replay, then
//! reduce them to `k` landmarks by farthest point sampling (FPS), or, for the ablation, by a
//! uniform draw.
//!
//! Points are rows of a flat row-major `&[f32]`, `dim` values each. Every function returns
//! indices into the rows it was given, so the caller maps them back to replay transitions.
//! All randomness comes from the caller's [`Rng`], so a seed fixes the selection.
use rand::Rng as _;

use crate::error::{Error, Result};
use crate::rng::Rng;

/// `amount` distinct indices drawn uniformly from `0..pool`, in ascending order (ascending keeps
/// replay reads local; the order carries no information since FPS starts at a random pick).
/// Asking for at least `pool` indices returns all of them.
///
/// The authors draw with replacement (`np.random.choice`); drawing without replacement avoids
/// duplicate candidates, which FPS would never pick twice anyway.
pub fn sample_candidates(pool: usize, amount: usize, rng: &mut Rng) -> Vec<usize> {
    if amount >= pool {
        return (0..pool).collect();
    }
    let mut picked = rand::seq::index::sample(rng, pool, amount).into_vec();
    picked.sort_unstable();
    picked
}

/// The ablation's sampler: `k` of the `n` candidates uniformly at random, without replacement,
/// ascending (all of them when `k ≥ n`).
pub fn uniform_landmarks(n: usize, k: usize, rng: &mut Rng) -> Vec<usize> {
    sample_candidates(n, k, rng)
}

/// Farthest point sampling of `k` rows of `points` (`dim` values per row) under the goal-space
/// `metric` (the env's goal metric, `landmark::env::GoalEnv::goal_metric`); see
/// [`farthest_point_sampling_with`] for the order of picks and ties.
///
/// Under the Euclidean metric this picks what the authors' squared-L2 FPS picks (the square is
/// monotone); under FourRoom's cell metric it spreads over the grid, where raw one-hot vectors
/// are all √2 apart and would make FPS a draw in index order. Fails with [`Error::Input`] when
/// `dim` is 0 or does not divide `points.len()`, and [`Error::NonFinite`] on NaN coordinates.
pub fn farthest_point_sampling(
    points: &[f32],
    dim: usize,
    metric: impl Fn(&[f32], &[f32]) -> f32,
    k: usize,
    rng: &mut Rng,
) -> Result<Vec<usize>> {
    let n = rows(points, dim)?;
    if points.iter().any(|x| x.is_nan()) {
        return Err(Error::NonFinite("NaN coordinate in FPS candidates".into()));
    }
    farthest_point_sampling_with(n, k, rng, |chosen, out| {
        distances_from(points, dim, &metric, chosen, out);
        Ok(())
    })
}

/// Farthest point sampling of `k` of `n` candidates under a caller-supplied metric.
///
/// `distances(c, out)` must fill `out[j] = d(c, j)` for every candidate `j` (one batched call
/// per pick, so a learned metric costs `k` network batches of `n` rows). The first pick is a
/// uniform random index; every later pick is the candidate with the largest distance to the
/// chosen set, `max_j min_{c chosen} d(c, j)`, the lowest index winning ties. A running
/// minimum per candidate makes this `O(k · n)` plus the `k` metric calls.
///
/// With an asymmetric metric the distance *from* the chosen landmark *to* the candidate is
/// used: for a learned `d(s, g)` (steps from `s` to reach `g`) a candidate is far when no
/// landmark reaches it quickly. A caller wanting the other direction swaps the arguments
/// inside its closure.
///
/// Returns `min(k, n)` distinct indices in pick order, so the first `k' < k` of them are what
/// `k'` would have returned with the same RNG state. Distances may be `+∞` (never reached);
/// a NaN fails with [`Error::NonFinite`], and an error from `distances` is passed on.
pub fn farthest_point_sampling_with<F>(
    n: usize,
    k: usize,
    rng: &mut Rng,
    mut distances: F,
) -> Result<Vec<usize>>
where
    F: FnMut(usize, &mut [f32]) -> Result<()>,
{
    let k = k.min(n);
    let mut picked = Vec::with_capacity(k);
    if k == 0 {
        return Ok(picked);
    }
    // `nearest[j]`: distance from the chosen set to candidate j; a chosen candidate is marked
    // with −∞ so it can never be picked again, even under a metric with d(c, c) > 0.
    let mut nearest = vec![f32::INFINITY; n];
    let mut scratch = vec![0.0f32; n];
    let mut next = rng.random_range(0..n);
    loop {
        picked.push(next);
        nearest[next] = f32::NEG_INFINITY;
        if picked.len() == k {
            return Ok(picked);
        }
        distances(next, &mut scratch)?;
        if scratch.iter().any(|d| d.is_nan()) {
            return Err(Error::NonFinite(format!("NaN distance from FPS candidate {next}")));
        }
        for (m, &d) in nearest.iter_mut().zip(&scratch) {
            *m = m.min(d);
        }
        // Strict `>` keeps the lowest index among equal maxima.
        let mut best = 0;
        for (j, &m) in nearest.iter().enumerate() {
            if m > nearest[best] {
                best = j;
            }
        }
        next = best;
    }
}

/// The covering radius of `chosen` over all rows of `points`: the largest `metric` distance
/// from a row to its nearest chosen row (`+∞` when `chosen` is empty and there are rows).
/// FPS keeps this within twice the best possible radius for the same number of landmarks.
pub fn covering_radius(
    points: &[f32],
    dim: usize,
    metric: impl Fn(&[f32], &[f32]) -> f32,
    chosen: &[usize],
) -> Result<f32> {
    let n = rows(points, dim)?;
    if let Some(&bad) = chosen.iter().find(|&&c| c >= n) {
        return Err(Error::input(format!("landmark index {bad} is out of range for {n} candidates")));
    }
    let mut nearest = vec![f32::INFINITY; n];
    let mut scratch = vec![0.0f32; n];
    for &c in chosen {
        distances_from(points, dim, &metric, c, &mut scratch);
        for (m, &d) in nearest.iter_mut().zip(&scratch) {
            *m = m.min(d);
        }
    }
    Ok(nearest.iter().fold(0.0f32, |acc, &d| acc.max(d)))
}

/// The number of rows in `points`, checking the shape.
fn rows(points: &[f32], dim: usize) -> Result<usize> {
    if dim == 0 {
        return Err(Error::input("landmark candidates must have at least one coordinate (dim = 0)"));
    }
    if !points.len().is_multiple_of(dim) {
        return Err(Error::input(format!(
            "{} candidate coordinates do not split into rows of {dim}",
            points.len()
        )));
    }
    Ok(points.len() / dim)
}

/// `out[j] = metric(points[c], points[j])` for every row `j`.
fn distances_from(
    points: &[f32],
    dim: usize,
    metric: impl Fn(&[f32], &[f32]) -> f32,
    c: usize,
    out: &mut [f32],
) {
    let centre = &points[c * dim..(c + 1) * dim];
    for (o, row) in out.iter_mut().zip(points.chunks_exact(dim)) {
        *o = metric(centre, row);
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::rng::rng;

    fn euclidean(a: &[f32], b: &[f32]) -> f32 {
        a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f32>().sqrt()
    }

    #[test]
    fn candidates_are_distinct_sorted_and_in_range() {
        let mut r = rng(3, 0);
        let c = sample_candidates(1000, 100, &mut r);
        assert_eq!(c.len(), 100);
        assert!(c.windows(2).all(|w| w[0] < w[1]), "ascending and distinct");
        assert!(c.iter().all(|&i| i < 1000));
        assert_eq!(sample_candidates(5, 9, &mut r), vec![0, 1, 2, 3, 4]);
        assert!(sample_candidates(0, 3, &mut r).is_empty());
    }

    #[test]
    fn candidates_are_deterministic_under_the_seed() {
        let a = sample_candidates(10_000, 50, &mut rng(7, 1));
        let b = sample_candidates(10_000, 50, &mut rng(7, 1));
        let c = sample_candidates(10_000, 50, &mut rng(8, 1));
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(uniform_landmarks(10_000, 50, &mut rng(7, 1)), a);
    }

    #[test]
    fn candidates_cover_the_pool_uniformly() {
        // 4000 draws of 10 from 20: each index is drawn ~2000 times (sd ≈ 32).
        let mut counts = [0u32; 20];
        let mut r = rng(11, 0);
        for _ in 0..4000 {
            for i in sample_candidates(20, 10, &mut r) {
                counts[i] += 1;
            }
        }
        assert!(counts.iter().all(|&c| (1800..2200).contains(&c)), "{counts:?}");
    }

    /// Five points on a line: 0, 1, 2, 10, 11.
    const LINE: [f32; 5] = [0.0, 1.0, 2.0, 10.0, 11.0];

    #[test]
    fn fps_first_pick_is_the_rng_draw_then_the_farthest() {
        // The first pick is the same draw `random_range(0..n)` makes on a fresh copy of the RNG.
        for seed in 0..20 {
            let first = rng(seed, 0).random_range(0..5usize);
            let picks = farthest_point_sampling(&LINE, 1, euclidean, 3, &mut rng(seed, 0)).unwrap();
            assert_eq!(picks[0], first);
            let expected: &[usize] = match first {
                // From 0, 1 or 2 the farthest is 11 (index 4); from 10 or 11 it is 0. The third pick is
                // the farthest from both, the lowest index on ties (from 1, three points tie at 1).
                0 => &[0, 4, 2],
                1 => &[1, 4, 0],
                2 => &[2, 4, 0],
                3 => &[3, 0, 2],
                4 => &[4, 0, 2],
                _ => unreachable!(),
            };
            assert_eq!(picks, expected, "seed {seed}");
        }
    }

    #[test]
    fn fps_breaks_ties_by_lowest_index() {
        // A square's corners in 2-D, starting from corner 0 at (0, 0): the opposite corner
        // (1, 1) is farthest; after it, corners 1 and 2 tie and the lower index wins.
        let square = [0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let mut seed = 0;
        while rng(seed, 0).random_range(0..4usize) != 0 {
            seed += 1;
        }
        let picks = farthest_point_sampling(&square, 2, euclidean, 4, &mut rng(seed, 0)).unwrap();
        assert_eq!(picks, vec![0, 3, 1, 2]);
    }

    #[test]
    fn fps_with_duplicates_never_repeats_and_caps_at_n() {
        let same = [1.0f32; 6];
        let picks = farthest_point_sampling(&same, 2, euclidean, 10, &mut rng(0, 0)).unwrap();
        let mut sorted = picks.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, vec![0, 1, 2]);
        assert!(farthest_point_sampling(&same, 2, euclidean, 0, &mut rng(0, 0)).unwrap().is_empty());
        assert!(farthest_point_sampling(&[], 2, euclidean, 3, &mut rng(0, 0)).unwrap().is_empty());
    }

    #[test]
    fn fps_uses_the_distance_from_the_chosen_point() {
        // An asymmetric metric on 3 candidates: d(a, b) = table[a][b].
        let table = [[0.0, 5.0, 1.0], [1.0, 0.0, 1.0], [9.0, 2.0, 0.0]];
        let mut seed = 0;
        while rng(seed, 0).random_range(0..3usize) != 0 {
            seed += 1;
        }
        let picks = farthest_point_sampling_with(3, 2, &mut rng(seed, 0), |c, out| {
            out.copy_from_slice(&table[c]);
            Ok(())
        })
        .unwrap();
        // From 0: d(0, 1) = 5 > d(0, 2) = 1; the reverse direction would have chosen 2.
        assert_eq!(picks, vec![0, 1]);
    }

    #[test]
    fn fps_rejects_bad_input() {
        assert!(matches!(
            farthest_point_sampling(&[1.0, 2.0, 3.0], 2, euclidean, 1, &mut rng(0, 0)),
            Err(Error::Input(_))
        ));
        assert!(matches!(
            farthest_point_sampling(&[1.0], 0, euclidean, 1, &mut rng(0, 0)),
            Err(Error::Input(_))
        ));
        let nan = farthest_point_sampling(&[0.0, f32::NAN], 1, euclidean, 2, &mut rng(0, 0));
        assert!(matches!(nan, Err(Error::NonFinite(_))));
        let nan_metric = farthest_point_sampling_with(3, 3, &mut rng(0, 0), |_, out| {
            out.fill(f32::NAN);
            Ok(())
        });
        assert!(matches!(nan_metric, Err(Error::NonFinite(_))));
        let failing = farthest_point_sampling_with(3, 3, &mut rng(0, 0), |_, _| Err(Error::runtime("net")));
        assert!(matches!(failing, Err(Error::Runtime { .. })));
    }

    #[test]
    fn covering_radius_of_the_line() {
        assert_eq!(covering_radius(&LINE, 1, euclidean, &[0, 4]).unwrap(), 2.0);
        assert_eq!(covering_radius(&LINE, 1, euclidean, &[0, 1, 2, 3, 4]).unwrap(), 0.0);
        assert_eq!(covering_radius(&LINE, 1, euclidean, &[]).unwrap(), f32::INFINITY);
        assert!(covering_radius(&LINE, 1, euclidean, &[5]).is_err());
    }

    /// The best covering radius over all `k`-subsets (the k-center optimum), for tiny inputs.
    fn optimal_radius(points: &[f32], dim: usize, k: usize) -> f32 {
        let n = points.len() / dim;
        let mut best = f32::INFINITY;
        for mask in 0u32..(1 << n) {
            if mask.count_ones() as usize == k {
                let chosen: Vec<usize> = (0..n).filter(|i| mask & (1 << i) != 0).collect();
                best = best.min(covering_radius(points, dim, euclidean, &chosen).unwrap());
            }
        }
        best
    }

    fn cloud(max_n: usize) -> impl Strategy<Value = (usize, Vec<f32>)> {
        (1usize..=3, 1..=max_n)
            .prop_flat_map(|(dim, n)| (Just(dim), prop::collection::vec(-10.0f32..10.0, n * dim)))
    }

    proptest! {
        #[test]
        fn fps_radius_never_grows_and_prefixes_agree((dim, pts) in cloud(60), seed in 0u64..1000) {
            let n = pts.len() / dim;
            let all = farthest_point_sampling(&pts, dim, euclidean, n, &mut rng(seed, 0)).unwrap();
            let mut distinct = all.clone();
            distinct.sort_unstable();
            distinct.dedup();
            prop_assert_eq!(distinct.len(), n);
            let mut last = f32::INFINITY;
            for k in 1..=n {
                let picks = farthest_point_sampling(&pts, dim, euclidean, k, &mut rng(seed, 0)).unwrap();
                prop_assert_eq!(&picks[..], &all[..k]);
                let r = covering_radius(&pts, dim, euclidean, &picks).unwrap();
                prop_assert!(r <= last, "radius grew from {} to {} at k = {}", last, r, k);
                last = r;
            }
            prop_assert_eq!(last, 0.0);
        }

        #[test]
        fn fps_is_within_twice_the_optimal_radius((dim, pts) in cloud(9), k in 1usize..4, seed in 0u64..1000) {
            let n = pts.len() / dim;
            let k = k.min(n);
            let picks = farthest_point_sampling(&pts, dim, euclidean, k, &mut rng(seed, 0)).unwrap();
            let r = covering_radius(&pts, dim, euclidean, &picks).unwrap();
            let opt = optimal_radius(&pts, dim, k);
            prop_assert!(r <= 2.0 * opt + 1e-4, "FPS radius {} vs optimum {}", r, opt);
        }
    }
}
