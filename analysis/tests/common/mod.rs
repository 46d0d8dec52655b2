//! A tiny synthetic runs folder written with the pipeline's own table writers.
#![allow(dead_code)]
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{
    ArrayRef, BooleanArray, Float32Array, Float64Array, StringArray, UInt8Array, UInt32Array, UInt64Array,
};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use landmark::metrics::{MetricsLog, Phase};
use landmark::table::{TableMeta, vector_array, vector_field, write_table};

pub fn run_dir(root: &Path, exp: &str, seed: u64, env: &str, planner: bool, episodes: u64) -> PathBuf {
    let dir = root.join(exp).join(format!("seed-{seed}"));
    std::fs::create_dir_all(&dir).unwrap();
    let config = format!(
        "env = \"{env}\"\nalgo = \"ddpg\"\n[train]\nepisodes = {episodes}\nseed = {seed}\n[planner]\nenabled = {planner}\nlandmarks = 8\ntau = 4.0\nsampler = \"fps\"\n"
    );
    std::fs::write(dir.join("config.toml"), config).unwrap();
    dir
}

/// Eval points `(env_steps, value)` of `metric`, plus a train loss row.
pub fn metrics(dir: &Path, env: &str, series: &[(&str, &[(u64, f64)])]) {
    let mut log = MetricsLog::new(env);
    for (i, (metric, points)) in series.iter().enumerate() {
        for (j, &(steps, value)) in points.iter().enumerate() {
            log.record(steps, (j as u64 + 1) * 10, j as f64, Phase::Eval, metric, value);
            if i == 0 {
                log.record(steps, (j as u64 + 1) * 10, j as f64, Phase::Train, "critic_loss", 0.1);
            }
        }
    }
    log.write(&dir.join("metrics.parquet")).unwrap();
}

fn batch(fields: Vec<Field>, columns: Vec<ArrayRef>) -> RecordBatch {
    RecordBatch::try_new(Arc::new(Schema::new(fields)), columns).unwrap()
}

/// A map of `n` landmarks on a circle in `dir` (landmarks + edges; every edge i→i+1 kept).
pub fn map(dir: &Path, env: &str, n: u32, center: [f32; 2], radius: f32) {
    std::fs::create_dir_all(dir).unwrap();
    let mut goals = Vec::new();
    for i in 0..n {
        let a = i as f32 / n as f32 * std::f32::consts::TAU;
        goals.extend([center[0] + radius * a.cos(), center[1] + radius * a.sin()]);
    }
    let lm = batch(
        vec![
            Field::new("landmark", DataType::UInt32, false),
            vector_field("obs", 2),
            vector_field("achieved_goal", 2),
            Field::new("episode", DataType::UInt64, false),
            Field::new("t", DataType::UInt32, false),
        ],
        vec![
            Arc::new(UInt32Array::from((0..n).collect::<Vec<_>>())),
            Arc::new(vector_array(&goals, 2)),
            Arc::new(vector_array(&goals, 2)),
            Arc::new(UInt64Array::from(vec![0u64; n as usize])),
            Arc::new(UInt32Array::from(vec![0u32; n as usize])),
        ],
    );
    write_table(&dir.join("landmarks.parquet"), &lm, &TableMeta::new("landmarks/1", env)).unwrap();
    let (mut src, mut dst, mut kept) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        for j in 0..n {
            if i != j {
                src.push(i);
                dst.push(j);
                kept.push(j == (i + 1) % n);
            }
        }
    }
    let m = src.len();
    let edges = batch(
        vec![
            Field::new("src", DataType::UInt32, false),
            Field::new("dst", DataType::UInt32, false),
            Field::new("distance", DataType::Float32, false),
            Field::new("kept", DataType::Boolean, false),
        ],
        vec![
            Arc::new(UInt32Array::from(src)),
            Arc::new(UInt32Array::from(dst)),
            Arc::new(Float32Array::from(vec![1.0f32; m])),
            Arc::new(BooleanArray::from(kept)),
        ],
    );
    write_table(&dir.join("edges.parquet"), &edges, &TableMeta::new("edges/1", env)).unwrap();
}

/// Eval rows: `(planner, level, success, steps)`, all at `trained` env steps.
pub fn eval(dir: &Path, env: &str, rows: &[(bool, Option<u8>, bool, u32)], trained: u64) {
    let n = rows.len();
    let zeros = vec![0f32; 2 * n];
    let b = batch(
        vec![
            Field::new("episode", DataType::UInt64, false),
            Field::new("planner", DataType::Boolean, false),
            vector_field("start", 2),
            vector_field("goal", 2),
            Field::new("success", DataType::Boolean, false),
            Field::new("steps", DataType::UInt32, false),
            Field::new("final_distance", DataType::Float32, false),
            Field::new("oracle_distance", DataType::Float32, true),
            Field::new("level", DataType::UInt8, true),
            Field::new("trained_env_steps", DataType::UInt64, false),
        ],
        vec![
            Arc::new(UInt64Array::from((0..n as u64).collect::<Vec<_>>())),
            Arc::new(BooleanArray::from(rows.iter().map(|r| r.0).collect::<Vec<_>>())),
            Arc::new(vector_array(&zeros, 2)),
            Arc::new(vector_array(&zeros, 2)),
            Arc::new(BooleanArray::from(rows.iter().map(|r| r.2).collect::<Vec<_>>())),
            Arc::new(UInt32Array::from(rows.iter().map(|r| r.3).collect::<Vec<_>>())),
            Arc::new(Float32Array::from(vec![0.5f32; n])),
            Arc::new(Float32Array::from(vec![None::<f32>; n])),
            Arc::new(UInt8Array::from(rows.iter().map(|r| r.1).collect::<Vec<_>>())),
            Arc::new(UInt64Array::from(vec![trained; n])),
        ],
    );
    write_table(&dir.join("eval.parquet"), &b, &TableMeta::new("eval/1", env)).unwrap();
}

/// Ablation rows `(tau, n_landmarks, sampler, seed, success_rate)`.
pub fn ablation(dir: &Path, env: &str, rows: &[(f32, u32, &str, u64, f64)]) {
    let n = rows.len();
    let b = batch(
        vec![
            Field::new("tau", DataType::Float32, false),
            Field::new("n_landmarks", DataType::UInt32, false),
            Field::new("sampler", DataType::Utf8, false),
            Field::new("seed", DataType::UInt64, false),
            Field::new("episodes", DataType::UInt32, false),
            Field::new("success_rate", DataType::Float64, false),
            Field::new("mean_steps", DataType::Float64, false),
            Field::new("trained_env_steps", DataType::UInt64, false),
        ],
        vec![
            Arc::new(Float32Array::from(rows.iter().map(|r| r.0).collect::<Vec<_>>())),
            Arc::new(UInt32Array::from(rows.iter().map(|r| r.1).collect::<Vec<_>>())),
            Arc::new(StringArray::from(rows.iter().map(|r| r.2).collect::<Vec<_>>())),
            Arc::new(UInt64Array::from(rows.iter().map(|r| r.3).collect::<Vec<_>>())),
            Arc::new(UInt32Array::from(vec![10u32; n])),
            Arc::new(Float64Array::from(rows.iter().map(|r| r.4).collect::<Vec<_>>())),
            Arc::new(Float64Array::from(rows.iter().map(|r| 100.0 * (1.0 - r.4)).collect::<Vec<_>>())),
            Arc::new(UInt64Array::from(vec![8000u64; n])),
        ],
    );
    write_table(&dir.join("ablation.parquet"), &b, &TableMeta::new("ablation/1", env)).unwrap();
}

/// The whole synthetic runs folder the report and notebook tests use.
pub fn synthetic_runs(root: &Path) {
    let curve = |scale: f64| -> Vec<(u64, f64)> {
        (1..=5).map(|i| (i * 1000, (scale * i as f64 / 5.0).min(1.0))).collect()
    };
    for seed in [1, 2] {
        let d = run_dir(root, "reach2d", seed, "reach2d", true, 50);
        let c = curve(0.8 + 0.1 * seed as f64);
        let nop = curve(0.5);
        metrics(&d, "reach2d", &[("success_rate", &c), ("success_rate_no_planner", &nop)]);
        map(&d.join("map"), "reach2d", 12, [12.5, 7.5], 2.0);
        map(&d.join("maps").join("ckpt-20"), "reach2d", 6, [7.5, 2.5], 1.5);
    }
    let d = run_dir(root, "reach2d-her", 1, "reach2d", false, 50);
    metrics(&d, "reach2d", &[("success_rate", &curve(0.3))]);
    let d = run_dir(root, "pointmaze", 1, "pointmaze", true, 50);
    metrics(&d, "pointmaze", &[("success_rate", &curve(0.6))]);
    map(&d.join("map"), "pointmaze", 10, [4.0, 4.0], 3.0);
    let d = run_dir(root, "fourroom", 1, "fourroom", true, 50);
    let down = |a: f64| -> Vec<(u64, f64)> { (1..=5).map(|i| (i * 500, a / i as f64)).collect() };
    metrics(
        &d,
        "fourroom",
        &[
            ("success_rate", &curve(0.9)),
            ("mde", &down(2.0)),
            ("mde_network", &down(4.0)),
            ("max_distance", &down(10.0)),
            ("max_distance_network", &down(6.0)),
        ],
    );
    let marks: Vec<(u64, f64)> = (1..=8).map(|i| (i * 250_000, i as f64 / 10.0)).collect();
    let d = run_dir(root, "antmaze-large", 1, "antmaze-large", true, 4000);
    metrics(&d, "antmaze-large", &[("success_rate", &marks)]);
    let d = run_dir(root, "antmaze-large-dense", 1, "antmaze-large", true, 2000);
    metrics(&d, "antmaze-large", &[("success_rate", &marks[..4])]);
    let d = run_dir(root, "antmaze-levels", 1, "antmaze", true, 100);
    let mut rows = Vec::new();
    for level in 1..=6u8 {
        for k in 0..4u8 {
            rows.push((true, Some(level), k + level < 7, 50 * level as u32));
            rows.push((false, Some(level), k + level < 5, 80 * level as u32));
        }
    }
    eval(&d, "antmaze", &rows, 20_000);
    let d = run_dir(root, "antmaze-fps", 1, "antmaze", true, 100);
    let mut rows = Vec::new();
    for n in [50u32, 100] {
        for seed in [1u64, 2] {
            rows.push((4.0, n, "fps", seed, 0.6 + 0.1 * seed as f64));
            rows.push((4.0, n, "uniform", seed, 0.2));
        }
    }
    ablation(&d, "antmaze", &rows);
    let d = run_dir(root, "reach2d-heatmap", 1, "reach2d", true, 100);
    let mut rows = Vec::new();
    for tau in [2.0f32, 4.0, 8.0] {
        for n in [25u32, 50, 100] {
            rows.push((tau, n, "fps", 1, (tau as f64 / 8.0) * (n as f64 / 100.0)));
        }
    }
    ablation(&d, "reach2d", &rows);
}
