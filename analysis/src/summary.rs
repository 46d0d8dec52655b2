//! The paper's summaries over run tables: curves with seed bootstrap bands, values at env-step
//! marks, sampler and τ × landmarks ablations, and per-level evaluation.
use std::path::Path;

use polars::prelude::*;
use rand::{Rng as _, SeedableRng as _};
use rand_chacha::ChaCha8Rng;

use crate::tables::{bools, f64s, polars_error, strings};
use crate::{Error, Result};

/// Bootstrap resamples used by the report.
pub const RESAMPLES: usize = 2000;
/// Seed of the bootstrap RNG used by the report (fixed, so reports are reproducible).
pub const BOOTSTRAP_SEED: u64 = 20191208;

/// `(env_steps, value)` of every row of `metric` in `phase`, in recording order.
pub fn metric_points(metrics: &DataFrame, path: &Path, phase: &str, metric: &str) -> Result<Vec<(f64, f64)>> {
    let df = metrics
        .clone()
        .lazy()
        .filter(col("phase").eq(lit(phase)).and(col("metric").eq(lit(metric))))
        .select([col("env_steps"), col("value")])
        .collect()
        .map_err(polars_error(path))?;
    let x = f64s(&df, "env_steps")?;
    let y = f64s(&df, "value")?;
    Ok(x.into_iter().zip(y).filter_map(|(x, y)| Some((x?, y?))).collect())
}

/// The largest `env_steps` in a metrics table (how far the run trained), if any rows.
pub fn max_env_steps(metrics: &DataFrame) -> Result<Option<f64>> {
    column_max(metrics, "env_steps")
}

/// The largest value of a numeric column, if any row has one.
pub fn column_max(df: &DataFrame, column: &str) -> Result<Option<f64>> {
    Ok(f64s(df, column)?.into_iter().flatten().reduce(f64::max))
}

/// A mean curve across seeds with a 95% bootstrap band.
#[derive(Clone, Debug, PartialEq)]
pub struct Band {
    /// Mean env steps of the seeds at each point.
    pub x: Vec<f64>,
    /// Mean value across seeds.
    pub mean: Vec<f64>,
    /// Lower end of the band (equal to `mean` with one seed).
    pub lo: Vec<f64>,
    /// Upper end of the band (equal to `mean` with one seed).
    pub hi: Vec<f64>,
    /// Number of seeds.
    pub seeds: usize,
    /// Seeds that reached each point: `seeds` up to the shortest seed's last evaluation, fewer
    /// after it (the curve goes on with the seeds still training).
    pub n: Vec<usize>,
}

impl Band {
    /// Whether there is a band at all (two or more seeds).
    pub fn has_band(&self) -> bool {
        self.seeds > 1
    }

    /// One series of `(x, value)` points, as one seed's curve (no spread).
    pub fn points(points: &[(f64, f64)]) -> Band {
        let (x, mean): (Vec<f64>, Vec<f64>) = points.iter().copied().unzip();
        Band { lo: mean.clone(), hi: mean.clone(), n: vec![1; x.len()], x, mean, seeds: 1 }
    }

    /// How many leading points every seed reached.
    pub fn full_len(&self) -> usize {
        self.n.iter().take_while(|&&k| k == self.seeds).count()
    }

    /// The mean at the last point every seed reached, if any.
    pub fn last(&self) -> Option<(f64, f64)> {
        let i = self.full_len().checked_sub(1)?;
        Some((self.x[i], self.mean[i]))
    }
}

/// Percentile bootstrap of the mean: resample `values` with replacement `resamples` times and
/// return the 2.5% and 97.5% quantiles of the resampled means. One value gives `(v, v)`.
pub fn bootstrap_ci(values: &[f64], resamples: usize, rng: &mut ChaCha8Rng) -> (f64, f64) {
    match values.len() {
        0 => return (f64::NAN, f64::NAN),
        1 => return (values[0], values[0]),
        _ => {}
    }
    let n = values.len();
    let mut means: Vec<f64> = (0..resamples.max(1))
        .map(|_| (0..n).map(|_| values[rng.random_range(0..n)]).sum::<f64>() / n as f64)
        .collect();
    means.sort_by(f64::total_cmp);
    (quantile(&means, 0.025), quantile(&means, 0.975))
}

/// Interquartile mean, as rliable computes it (`scipy.stats.trim_mean(x, 0.25)`): the mean after
/// dropping ⌊n/4⌋ values from each end of the sorted values (so the plain mean below 4 values).
pub fn iqm(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let cut = sorted.len() / 4;
    mean(&sorted[cut..sorted.len() - cut])
}

/// rliable's probability of improvement of `x` over `y` on one task: the share of pairs
/// `(x_i, y_j)` with `x_i > y_j`, ties counting half (the Mann–Whitney U statistic over n·m).
pub fn probability_of_improvement(x: &[f64], y: &[f64]) -> f64 {
    let mut wins = 0.0;
    for a in x {
        for b in y {
            wins += if a > b {
                1.0
            } else if a == b {
                0.5
            } else {
                0.0
            };
        }
    }
    wins / (x.len() * y.len()) as f64
}

/// Percentile 95% interval of `stat(x*, y*)` over `resamples` stratified bootstrap resamples:
/// `x` and `y` (two methods' per-seed scores) are each resampled with replacement on their own.
pub fn bootstrap_pair_ci(
    x: &[f64],
    y: &[f64],
    stat: impl Fn(&[f64], &[f64]) -> f64,
    resamples: usize,
    rng: &mut ChaCha8Rng,
) -> (f64, f64) {
    let draw = |v: &[f64], rng: &mut ChaCha8Rng| -> Vec<f64> {
        (0..v.len()).map(|_| v[rng.random_range(0..v.len())]).collect()
    };
    let mut stats: Vec<f64> = (0..resamples.max(1))
        .map(|_| {
            let (a, b) = (draw(x, rng), draw(y, rng));
            stat(&a, &b)
        })
        .collect();
    stats.sort_by(f64::total_cmp);
    (quantile(&stats, 0.025), quantile(&stats, 0.975))
}

/// Linear-interpolated quantile `q` of sorted values.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let pos = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let (i, frac) = (pos.floor() as usize, pos.fract());
    if i + 1 < sorted.len() { sorted[i] * (1.0 - frac) + sorted[i + 1] * frac } else { sorted[i] }
}

/// Mean across seeds with bootstrap bands, aligning seeds by evaluation index: point `i` is each
/// seed's `i`-th evaluation, its x the seeds' mean env steps there. Seeds evaluate at the same
/// episode counts, but their env steps differ (episodes end early on success), so aligning by
/// index compares equal training episodes. Past the shortest seed the curve goes on over the
/// seeds that reached each point; [`Band::n`] says how many, [`Band::full_len`] where all did.
pub fn band_by_index(per_seed: &[Vec<(f64, f64)>], resamples: usize, rng_seed: u64) -> Band {
    let len = per_seed.iter().map(Vec::len).max().unwrap_or(0);
    let mut rng = ChaCha8Rng::seed_from_u64(rng_seed);
    let mut band = Band {
        x: Vec::new(),
        mean: Vec::new(),
        lo: Vec::new(),
        hi: Vec::new(),
        seeds: per_seed.len(),
        n: Vec::new(),
    };
    for i in 0..len {
        let (xs, ys): (Vec<f64>, Vec<f64>) = per_seed.iter().filter_map(|s| s.get(i).copied()).unzip();
        let (lo, hi) = bootstrap_ci(&ys, resamples, &mut rng);
        band.x.push(mean(&xs));
        band.mean.push(mean(&ys));
        band.lo.push(lo);
        band.hi.push(hi);
        band.n.push(ys.len());
    }
    band
}

/// Trainer evaluations each run is summarised by in every success figure and in the answer
/// table ([`recent_mean`]): the same statistic for the planner, the same agent without it and
/// HER alone.
pub const RECENT_EVALS: usize = 10;

/// The mean of the last `k` values of a curve (all of them where it has fewer), `None` for none.
pub fn recent_mean(points: &[(f64, f64)], k: usize) -> Option<f64> {
    let recent: Vec<f64> = points.iter().rev().take(k).map(|p| p.1).collect();
    (!recent.is_empty()).then(|| mean(&recent))
}

/// Seeds from which a bootstrap interval over seeds is quoted; below it the report gives the
/// range over seeds instead (3 seeds have only 10 distinct resamples).
pub const MIN_SEEDS_FOR_INTERVAL: usize = 5;

/// Hierarchical percentile bootstrap (95%) of the mean of seed means: each resample draws seeds
/// with replacement, then each drawn seed's values (its evaluations or episodes) with
/// replacement. `groups` holds each seed's values; empty groups are skipped.
pub fn hierarchical_ci(groups: &[Vec<f64>], resamples: usize, rng: &mut ChaCha8Rng) -> (f64, f64) {
    let groups: Vec<&Vec<f64>> = groups.iter().filter(|g| !g.is_empty()).collect();
    if groups.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = groups.len();
    let mut means: Vec<f64> = (0..resamples.max(1))
        .map(|_| {
            (0..n)
                .map(|_| {
                    let g = groups[rng.random_range(0..n)];
                    (0..g.len()).map(|_| g[rng.random_range(0..g.len())]).sum::<f64>() / g.len() as f64
                })
                .sum::<f64>()
                / n as f64
        })
        .collect();
    means.sort_by(f64::total_cmp);
    (quantile(&means, 0.025), quantile(&means, 0.975))
}

/// Arithmetic mean (NaN for none).
pub fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// The value of the last point at or before `mark` env steps, or `None` when the run did not
/// train that far (`reached < mark`) or has no point by then.
pub fn value_at(points: &[(f64, f64)], reached: f64, mark: f64) -> Option<f64> {
    if reached < mark {
        return None;
    }
    points.iter().filter(|(x, _)| *x <= mark).max_by(|a, b| a.0.total_cmp(&b.0)).map(|p| p.1)
}

/// One row of the FPS-vs-uniform comparison.
#[derive(Clone, Debug, PartialEq)]
pub struct SamplerRow {
    /// `fps` or `uniform`.
    pub sampler: String,
    /// The value of the column grouped by: landmarks (`n_landmarks`) or the checkpoint's env
    /// steps (`trained_env_steps`).
    pub key: u64,
    /// Ablation rows (map seeds × runs) averaged.
    pub rows: u64,
    /// Mean success rate.
    pub success_rate: f64,
    /// Mean episode length.
    pub mean_steps: f64,
}

/// Mean success and steps grouped by sampler × `by` (`n_landmarks` or `trained_env_steps`),
/// sorted by both.
pub fn sampler_comparison(ablation: &DataFrame, path: &Path, by: &str) -> Result<Vec<SamplerRow>> {
    let df = ablation
        .clone()
        .lazy()
        .group_by([col("sampler"), col(by)])
        .agg([
            len().alias("rows"),
            col("success_rate").mean().alias("success_rate"),
            col("mean_steps").mean().alias("mean_steps"),
        ])
        .sort(["sampler", by], SortMultipleOptions::default())
        .collect()
        .map_err(polars_error(path))?;
    let sampler = strings(&df, "sampler")?;
    let key = f64s(&df, by)?;
    let rows = f64s(&df, "rows")?;
    let success = f64s(&df, "success_rate")?;
    let steps = f64s(&df, "mean_steps")?;
    Ok((0..df.height())
        .map(|i| SamplerRow {
            sampler: sampler[i].clone(),
            key: key[i].unwrap_or(0.0) as u64,
            rows: rows[i].unwrap_or(0.0) as u64,
            success_rate: success[i].unwrap_or(f64::NAN),
            mean_steps: steps[i].unwrap_or(f64::NAN),
        })
        .collect())
}

/// A τ × landmarks grid of mean success rates.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// Row keys: τ values, ascending.
    pub taus: Vec<f64>,
    /// Column keys: numbers of landmarks, ascending.
    pub landmarks: Vec<u64>,
    /// `cells[r][c]`: mean success at `taus[r]`, `landmarks[c]`; `None` where not measured.
    pub cells: Vec<Vec<Option<f64>>>,
}

/// Pivot an ablation table to mean success rate by τ (rows) × number of landmarks (columns).
pub fn tau_landmarks(ablation: &DataFrame, path: &Path) -> Result<Grid> {
    let df = ablation
        .clone()
        .lazy()
        .group_by([col("tau"), col("n_landmarks")])
        .agg([col("success_rate").mean().alias("success_rate")])
        .collect()
        .map_err(polars_error(path))?;
    let tau: Vec<f64> = f64s(&df, "tau")?.into_iter().map(|v| v.unwrap_or(f64::NAN)).collect();
    let n: Vec<u64> = f64s(&df, "n_landmarks")?.into_iter().map(|v| v.unwrap_or(0.0) as u64).collect();
    let success = f64s(&df, "success_rate")?;
    let mut taus = tau.clone();
    taus.sort_by(f64::total_cmp);
    taus.dedup();
    let mut landmarks = n.clone();
    landmarks.sort();
    landmarks.dedup();
    let mut cells = vec![vec![None; landmarks.len()]; taus.len()];
    for i in 0..df.height() {
        let r = taus.iter().position(|t| t.total_cmp(&tau[i]).is_eq()).expect("tau is a key");
        let c = landmarks.binary_search(&n[i]).expect("n is a key");
        cells[r][c] = success[i];
    }
    Ok(Grid { taus, landmarks, cells })
}

/// Success and episode length for one difficulty level.
#[derive(Clone, Debug, PartialEq)]
pub struct LevelRow {
    /// Env steps of the evaluated model.
    pub trained_env_steps: u64,
    /// Whether the planner was used.
    pub planner: bool,
    /// Difficulty level (1 = easiest).
    pub level: u8,
    /// Episodes evaluated.
    pub episodes: u64,
    /// Fraction of episodes that reached the goal.
    pub success_rate: f64,
    /// Mean episode length (steps until success or the horizon).
    pub mean_steps: f64,
}

/// Per-level success and steps of an eval table, grouped by trained env steps × planner ×
/// level; rows without a level are ignored.
pub fn levels(eval: &DataFrame, path: &Path) -> Result<Vec<LevelRow>> {
    let df = eval
        .clone()
        .lazy()
        .filter(col("level").is_not_null())
        .group_by([col("trained_env_steps"), col("planner"), col("level")])
        .agg([
            len().alias("episodes"),
            col("success").cast(DataType::Float64).mean().alias("success_rate"),
            col("steps").cast(DataType::Float64).mean().alias("mean_steps"),
        ])
        .sort(["trained_env_steps", "planner", "level"], SortMultipleOptions::default())
        .collect()
        .map_err(polars_error(path))?;
    let trained = f64s(&df, "trained_env_steps")?;
    let planner = bools(&df, "planner")?;
    let level = f64s(&df, "level")?;
    let episodes = f64s(&df, "episodes")?;
    let success = f64s(&df, "success_rate")?;
    let steps = f64s(&df, "mean_steps")?;
    let get =
        |v: &[Option<f64>], i: usize| v[i].ok_or_else(|| Error::table(path, "unexpected null in summary"));
    (0..df.height())
        .map(|i| {
            Ok(LevelRow {
                trained_env_steps: get(&trained, i)? as u64,
                planner: planner[i],
                level: get(&level, i)? as u8,
                episodes: get(&episodes, i)? as u64,
                success_rate: get(&success, i)?,
                mean_steps: get(&steps, i)?,
            })
        })
        .collect()
}

/// Success rate and mean steps of an eval table per planner setting (all rows).
pub fn eval_by_planner(eval: &DataFrame, path: &Path) -> Result<Vec<(bool, u64, f64, f64)>> {
    let df = eval
        .clone()
        .lazy()
        .group_by([col("planner")])
        .agg([
            len().alias("episodes"),
            col("success").cast(DataType::Float64).mean().alias("success_rate"),
            col("steps").cast(DataType::Float64).mean().alias("mean_steps"),
        ])
        .sort(["planner"], SortMultipleOptions::default())
        .collect()
        .map_err(polars_error(path))?;
    let planner = bools(&df, "planner")?;
    let episodes = f64s(&df, "episodes")?;
    let success = f64s(&df, "success_rate")?;
    let steps = f64s(&df, "mean_steps")?;
    Ok((0..df.height())
        .map(|i| {
            let v = |c: &[Option<f64>]| c[i].unwrap_or(f64::NAN);
            (planner[i], v(&episodes) as u64, v(&success), v(&steps))
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iqm_trims_a_quarter_from_each_end() {
        assert_eq!(iqm(&[0.2, 0.9, 0.5]), (0.2 + 0.9 + 0.5) / 3.0, "below 4 values: the mean");
        // 8 values: drop 2 from each end, average the middle 4.
        assert_eq!(iqm(&[9.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0, -9.0]), 2.5);
    }

    #[test]
    fn probability_of_improvement_counts_pairs_and_half_ties() {
        assert_eq!(probability_of_improvement(&[1.0, 1.0], &[0.0, 0.0]), 1.0);
        assert_eq!(probability_of_improvement(&[0.0], &[1.0]), 0.0);
        // 0.9 > 0.5 (1), 0.9 = 0.9 (½), 0.5 = 0.5 (½), 0.5 < 0.9 (0): 2 of 4 pairs.
        assert_eq!(probability_of_improvement(&[0.9, 0.5], &[0.5, 0.9]), 0.5);
        assert_eq!(probability_of_improvement(&[1.0, 0.8, 0.6], &[0.7]), 2.0 / 3.0);
    }

    #[test]
    fn recent_mean_averages_the_last_k_points() {
        let pts = [(1.0, 0.0), (2.0, 1.0), (3.0, 0.5), (4.0, 0.0)];
        assert_eq!(recent_mean(&pts, 2), Some(0.25));
        assert_eq!(recent_mean(&pts, 10), Some(0.375), "fewer than k: all of them");
        assert_eq!(recent_mean(&[], 3), None);
    }

    #[test]
    fn hierarchical_interval_widens_with_spread_within_seeds() {
        let mut rng = ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
        // Seeds that agree on every value: no spread at either level.
        assert_eq!(hierarchical_ci(&[vec![0.5; 4], vec![0.5; 3]], 200, &mut rng), (0.5, 0.5));
        // Equal seed means, but values that vary within seeds: a plain bootstrap over the seed
        // means would collapse to a point, the hierarchical one does not.
        let groups = [vec![0.0, 1.0], vec![1.0, 0.0], vec![0.0, 1.0, 0.5], vec![0.5], vec![1.0, 0.0]];
        let (lo, hi) = hierarchical_ci(&groups, RESAMPLES, &mut rng);
        assert!(lo < 0.5 && 0.5 < hi && lo >= 0.0 && hi <= 1.0, "{lo} {hi}");
        let means: Vec<f64> = groups.iter().map(|g| mean(g)).collect();
        assert_eq!(bootstrap_ci(&means, RESAMPLES, &mut rng), (0.5, 0.5));
        assert!(hierarchical_ci(&[vec![]], 10, &mut rng).0.is_nan());
    }

    #[test]
    fn stratified_intervals_contain_the_estimate_and_collapse_without_spread() {
        let mut rng = ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
        let (x, y) = ([1.0, 0.9, 0.8, 1.0], [0.1, 0.4, 0.0, 0.2]);
        let (lo, hi) = bootstrap_pair_ci(&x, &y, probability_of_improvement, RESAMPLES, &mut rng);
        assert_eq!((lo, hi), (1.0, 1.0), "every resample has x above y");
        let (x, y) = ([1.0, 0.2, 0.6], [0.5, 0.7, 0.3]);
        let p = probability_of_improvement(&x, &y);
        let (lo, hi) = bootstrap_pair_ci(&x, &y, probability_of_improvement, RESAMPLES, &mut rng);
        assert!(lo < p && p < hi && lo >= 0.0 && hi <= 1.0, "{lo} {p} {hi}");
        let (lo, hi) = bootstrap_pair_ci(&[0.5; 3], &[0.5; 3], |a, _| iqm(a), 50, &mut rng);
        assert_eq!((lo, hi), (0.5, 0.5));
    }
}
