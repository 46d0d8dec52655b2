//! Summaries on synthetic tables with known answers.
use std::path::Path;

use landmark_analysis::summary::*;
use polars::prelude::*;
use rand::SeedableRng as _;
use rand_chacha::ChaCha8Rng;

const P: &str = "synthetic.parquet";

#[test]
fn bootstrap_band_contains_true_mean() {
    // Ten seeds around a true mean of 0.5 (deterministic offsets summing to zero).
    let values: Vec<f64> = (0..10).map(|i| 0.5 + 0.05 * (i as f64 - 4.5)).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (lo, hi) = bootstrap_ci(&values, 2000, &mut rng);
    assert!(lo < 0.5 && 0.5 < hi, "band [{lo}, {hi}] misses the mean");
    assert!(hi - lo < 0.2, "band [{lo}, {hi}] is too wide for 10 seeds");
    // Constant values give a degenerate band; one value gives no band.
    assert_eq!(bootstrap_ci(&[0.3; 5], 100, &mut rng), (0.3, 0.3));
    assert_eq!(bootstrap_ci(&[0.7], 100, &mut rng), (0.7, 0.7));
}

#[test]
fn band_by_index_means_and_goes_on_past_the_shortest_seed() {
    let a = vec![(100.0, 0.0), (200.0, 0.5), (300.0, 1.0)];
    let b = vec![(120.0, 0.2), (220.0, 0.7)];
    let band = band_by_index(&[a.clone(), b], 500, 1);
    assert_eq!(band.seeds, 2);
    assert_eq!(band.x, vec![110.0, 210.0, 300.0]);
    assert_eq!(band.n, vec![2, 2, 1]);
    assert!((band.mean[0] - 0.1).abs() < 1e-12 && (band.mean[1] - 0.6).abs() < 1e-12);
    assert!(band.lo[1] >= 0.5 - 1e-12 && band.hi[1] <= 0.7 + 1e-12 && band.lo[1] <= band.hi[1]);
    // Past the shorter seed: the longer seed alone, without spread.
    assert_eq!((band.mean[2], band.lo[2], band.hi[2]), (1.0, 1.0, 1.0));
    // "Final" is the last point both seeds reached, not the longer seed's last.
    assert_eq!(band.full_len(), 2);
    assert_eq!(band.last(), Some((210.0, band.mean[1])));
    let one = band_by_index(&[a], 500, 1);
    assert!(!one.has_band());
    assert_eq!(one.lo, one.mean);
    assert_eq!(one.last(), Some((300.0, 1.0)));
    // Same seed, same band.
    let c = vec![(1.0, 0.1), (2.0, 0.9)];
    let d = vec![(1.0, 0.4), (2.0, 0.2)];
    assert_eq!(band_by_index(&[c.clone(), d.clone()], 300, 9), band_by_index(&[c, d], 300, 9));
    assert_eq!(band_by_index(&[], 300, 9).last(), None);
}

#[test]
fn metric_points_filter_phase_and_metric() {
    let df = df![
        "env_steps" => [10u64, 20, 20, 30],
        "episode" => [1u64, 2, 2, 3],
        "wall_s" => [0.0f64, 1.0, 1.0, 2.0],
        "phase" => ["eval", "train", "eval", "eval"],
        "metric" => ["success_rate", "success_rate", "mde", "success_rate"],
        "value" => [0.1f64, 0.9, 3.0, 0.4],
    ]
    .unwrap();
    let pts = metric_points(&df, Path::new(P), "eval", "success_rate").unwrap();
    assert_eq!(pts, vec![(10.0, 0.1), (30.0, 0.4)]);
    assert_eq!(max_env_steps(&df).unwrap(), Some(30.0));
}

#[test]
fn value_at_marks_uses_last_eval_at_or_before() {
    let pts = [(100.0, 0.1), (250.0, 0.3), (400.0, 0.6)];
    assert_eq!(value_at(&pts, 400.0, 300.0), Some(0.3));
    assert_eq!(value_at(&pts, 400.0, 400.0), Some(0.6));
    assert_eq!(value_at(&pts, 400.0, 50.0), None);
    assert_eq!(value_at(&pts, 400.0, 500.0), None, "run did not get that far");
}

fn ablation() -> DataFrame {
    df![
        "tau" => [1.0f32, 1.0, 2.0, 2.0, 1.0, 1.0],
        "n_landmarks" => [10u32, 20, 10, 20, 10, 10],
        "sampler" => ["fps", "fps", "fps", "fps", "uniform", "fps"],
        "seed" => [1u64, 1, 1, 1, 1, 2],
        "episodes" => [10u32; 6],
        "success_rate" => [0.2f64, 0.4, 0.6, 0.8, 0.0, 0.4],
        "mean_steps" => [10.0f64, 20.0, 30.0, 40.0, 50.0, 30.0],
        "trained_env_steps" => [100u64; 6],
    ]
    .unwrap()
}

#[test]
fn tau_landmarks_pivot_shape_and_values() {
    let grid = tau_landmarks(&ablation(), Path::new(P)).unwrap();
    assert_eq!(grid.taus, vec![1.0, 2.0]);
    assert_eq!(grid.landmarks, vec![10, 20]);
    // τ=1, 10 landmarks: mean of 0.2, 0.0, 0.4 (samplers pooled).
    assert!((grid.cells[0][0].unwrap() - 0.2).abs() < 1e-12);
    assert_eq!(grid.cells[0][1], Some(0.4));
    assert_eq!(grid.cells[1], vec![Some(0.6), Some(0.8)]);
    // A missing combination stays empty.
    let sparse = ablation().slice(0, 3);
    let g = tau_landmarks(&sparse, Path::new(P)).unwrap();
    assert_eq!(g.cells[1], vec![Some(0.6), None]);
}

#[test]
fn sampler_comparison_groups_by_sampler_and_landmarks() {
    let rows = sampler_comparison(&ablation(), Path::new(P), "n_landmarks").unwrap();
    let key: Vec<(&str, u64, u64)> = rows.iter().map(|r| (r.sampler.as_str(), r.key, r.rows)).collect();
    assert_eq!(key, vec![("fps", 10, 3), ("fps", 20, 2), ("uniform", 10, 1)]);
    assert!((rows[0].success_rate - 0.4).abs() < 1e-12);
    assert!((rows[1].mean_steps - 30.0).abs() < 1e-12);
    assert_eq!(rows[2].success_rate, 0.0);
}

#[test]
fn sampler_comparison_over_checkpoints_groups_by_env_steps() {
    // Two checkpoints' sweeps stacked: the same cells at 100 and at 500 env steps.
    let mut later = ablation();
    later.with_column(Column::new("trained_env_steps".into(), [500u64; 6])).unwrap();
    later.with_column(Column::new("success_rate".into(), [1.0f64; 6])).unwrap();
    let both = ablation().vstack(&later).unwrap();
    let rows = sampler_comparison(&both, Path::new(P), "trained_env_steps").unwrap();
    let key: Vec<(&str, u64, u64)> = rows.iter().map(|r| (r.sampler.as_str(), r.key, r.rows)).collect();
    assert_eq!(key, vec![("fps", 100, 5), ("fps", 500, 5), ("uniform", 100, 1), ("uniform", 500, 1)]);
    // fps at 100: landmark counts pooled, mean of 0.2, 0.4, 0.6, 0.8, 0.4.
    assert!((rows[0].success_rate - 0.48).abs() < 1e-12);
    assert_eq!((rows[1].success_rate, rows[3].success_rate), (1.0, 1.0));
}

#[test]
fn levels_success_and_steps() {
    let df = df![
        "episode" => [0u64, 1, 2, 3, 4, 5],
        "planner" => [true, true, true, false, false, true],
        "success" => [true, false, true, false, false, true],
        "steps" => [10u32, 30, 20, 500, 400, 7],
        "level" => [Some(1u8), Some(1), Some(2), Some(1), Some(1), None],
        "trained_env_steps" => [1000u64; 6],
    ]
    .unwrap();
    let rows = levels(&df, Path::new(P)).unwrap();
    let key: Vec<(bool, u8, u64)> = rows.iter().map(|r| (r.planner, r.level, r.episodes)).collect();
    assert_eq!(key, vec![(false, 1, 2), (true, 1, 2), (true, 2, 1)]);
    assert_eq!((rows[0].success_rate, rows[0].mean_steps), (0.0, 450.0));
    assert_eq!((rows[1].success_rate, rows[1].mean_steps), (0.5, 20.0));
    let by = eval_by_planner(&df, Path::new(P)).unwrap();
    assert!(by[1].0);
    assert_eq!(by[1].1, 4);
    assert!((by[1].2 - 0.75).abs() < 1e-12);
}
