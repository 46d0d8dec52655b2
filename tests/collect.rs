//! End-to-end tests of the `collect` binary: the tables it writes, the dynamics they record,
//! and the exit codes for bad input. The binary runs with an empty environment, which also
//! proves that no library path is needed at run time.
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use arrow::datatypes::DataType;
use landmark::replay::{self, Actions, Episode};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

fn bin(name: &str) -> Command {
    let path = match name {
        "collect" => env!("CARGO_BIN_EXE_collect"),
        "train" => env!("CARGO_BIN_EXE_train"),
        "build-map" => env!("CARGO_BIN_EXE_build-map"),
        "evaluate" => env!("CARGO_BIN_EXE_evaluate"),
        "ablate" => env!("CARGO_BIN_EXE_ablate"),
        other => panic!("no binary {other}"),
    };
    let mut cmd = Command::new(path);
    cmd.env_clear();
    cmd
}

fn collect(args: &[&str]) -> Output {
    bin("collect").args(args).output().expect("run collect")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn run_dir() -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().expect("tempdir");
    let run = tmp.path().join("R");
    (tmp, run)
}

fn ok(out: &Output) {
    assert!(out.status.success(), "collect failed: {}", stderr(out));
}

fn episodes(run: &Path) -> Vec<Episode> {
    replay::read_replay(&replay::replay_dir(run)).expect("read replay").1
}

/// The arrow schema and the key-value metadata of a Parquet file.
fn schema_and_meta(path: &Path) -> (HashMap<String, DataType>, HashMap<String, String>) {
    let file = std::fs::File::open(path).expect("open shard");
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).expect("parquet");
    let types = builder.schema().fields().iter().map(|f| (f.name().clone(), f.data_type().clone())).collect();
    let meta = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .map(|kv| kv.iter().map(|k| (k.key.clone(), k.value.clone().unwrap_or_default())).collect())
        .unwrap_or_default();
    (types, meta)
}

fn is_vector(t: &DataType, width: i32) -> bool {
    matches!(t, DataType::FixedSizeList(item, w) if *w == width && item.data_type() == &DataType::Float32)
}

#[test]
fn reach2d_replay_has_the_documented_columns_metadata_and_dynamics() {
    let (_tmp, run) = run_dir();
    let run_s = run.to_str().unwrap();
    ok(&collect(&["--env", "reach2d", "--episodes", "20", "--seed", "1", "--out", run_s]));

    let shard = run.join("replay/part-00000.parquet");
    let (types, meta) = schema_and_meta(&shard);
    for col in ["obs", "achieved_goal", "desired_goal", "action", "next_obs", "next_achieved_goal"] {
        assert!(is_vector(&types[col], 2), "{col}: {:?}", types[col]);
    }
    assert_eq!(types["episode"], DataType::UInt64);
    assert_eq!(types["t"], DataType::UInt32);
    assert_eq!(types["reward"], DataType::Float32);
    assert_eq!(types["is_success"], DataType::Boolean);
    assert_eq!(meta["landmark.schema"], "replay/1");
    assert_eq!(meta["landmark.env"], "reach2d");
    assert_eq!(meta["obs_dim"], "2");
    assert_eq!(meta["goal_dim"], "2");
    assert_eq!(meta["action_dim"], "2");

    let eps = episodes(&run);
    assert_eq!(eps.len(), 20);
    let inside_obstacle = |p: &[f32]| p[0] > 0.0 && p[0] < 10.0 && p[1] > 5.0 && p[1] < 10.0;
    for (i, ep) in eps.iter().enumerate() {
        assert_eq!(ep.id, i as u64);
        assert_eq!(ep.len(), 50, "train horizon");
        assert_eq!(ep.obs(0), &[2.5, 2.5], "fixed train start");
        let Actions::Continuous(actions) = &ep.actions else { panic!("continuous actions") };
        for t in 0..ep.len() {
            let (p, q) = (ep.obs(t), ep.obs(t + 1));
            let a = &actions[2 * t..2 * t + 2];
            assert!(a.iter().all(|v| (-1.0..=1.0).contains(v)), "action {a:?}");
            // The move is the action scaled by the first-contact fraction, in [0, 1].
            for k in 0..2 {
                let moved = q[k] - p[k];
                assert!(moved.abs() <= a[k].abs() + 1e-5, "moved {moved} for action {}", a[k]);
                assert!(moved == 0.0 || moved.signum() == a[k].signum());
            }
            assert!(q.iter().all(|v| (0.0..=15.0).contains(v)), "left the plane: {q:?}");
            assert!(!inside_obstacle(q), "inside the obstacle: {q:?}");
            assert_eq!(ep.achieved_goal(t + 1), q, "achieved goal is the position");
            let g = ep.desired_goal(t);
            let d = ((q[0] - g[0]).powi(2) + (q[1] - g[1]).powi(2)).sqrt();
            assert_eq!(ep.is_success[t], d <= 1.0);
            assert_eq!(ep.reward[t], if d <= 1.0 { 0.0 } else { -1.0 });
        }
    }
}

#[test]
fn fourroom_actions_are_int32_and_moves_are_single_cells() {
    let (_tmp, run) = run_dir();
    ok(&collect(&["--env", "fourroom", "--episodes", "3", "--seed", "7", "--out", run.to_str().unwrap()]));
    let (types, meta) = schema_and_meta(&run.join("replay/part-00000.parquet"));
    assert_eq!(types["action"], DataType::Int32);
    assert!(is_vector(&types["obs"], 169));
    assert_eq!(meta["action_dim"], "4");
    let cell = |v: &[f32]| {
        let i = v.iter().position(|x| *x == 1.0).expect("one-hot");
        (i / 13) as i32 * 100 + (i % 13) as i32
    };
    for ep in episodes(&run) {
        assert_eq!(ep.len(), 200);
        for t in 0..ep.len() {
            let step = (cell(ep.obs(t + 1)) - cell(ep.obs(t))).abs();
            assert!([0, 1, 100].contains(&step), "moved {step}");
        }
    }
}

#[test]
fn same_seed_gives_the_same_replay_and_append_continues_it() {
    let (_tmp, run) = run_dir();
    let other = run.with_file_name("S");
    let args = |out: &Path| {
        ["--env", "push2d", "--episodes", "5", "--seed", "3", "--shard-episodes", "2", "--out"]
            .iter()
            .map(|s| s.to_string())
            .chain([out.to_str().unwrap().to_string()])
            .collect::<Vec<_>>()
    };
    let a = args(&run);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    ok(&collect(&a));
    let b = args(&other);
    let b: Vec<&str> = b.iter().map(String::as_str).collect();
    ok(&collect(&b));
    assert_eq!(episodes(&run), episodes(&other));
    assert_eq!(replay::list_shards(&replay::replay_dir(&run)).unwrap().len(), 3, "5 episodes, 2 per shard");

    // A second collect into the same run is refused without --append ...
    let again = collect(&a);
    assert_eq!(again.status.code(), Some(2));
    assert!(stderr(&again).contains("--append"), "{}", stderr(&again));
    // ... and continues the episode numbering with it.
    let mut appended = a.clone();
    appended.push("--append");
    ok(&collect(&appended));
    let ids: Vec<u64> = episodes(&run).iter().map(|e| e.id).collect();
    assert_eq!(ids, (0..10).collect::<Vec<_>>());
}

#[test]
fn collect_beside_another_writer_is_refused_naming_it() {
    let (_tmp, run) = run_dir();
    let out = run.to_str().unwrap();
    ok(&collect(&["--env", "reach2d", "--episodes", "2", "--seed", "1", "--out", out]));
    // A trainer (here: this test, holding its lock) writes the folder: collect waits for no one.
    let lock =
        landmark::run::lock::RunLock::acquire(&run, "train", landmark::run::lock::Access::Exclusive).unwrap();
    let refused = collect(&["--env", "reach2d", "--episodes", "2", "--seed", "1", "--out", out, "--append"]);
    assert_eq!(refused.status.code(), Some(2), "{}", stderr(&refused));
    assert!(stderr(&refused).contains("train"), "{}", stderr(&refused));
    assert_eq!(episodes(&run).len(), 2, "nothing appended");
    // The control: once the lock is released the same command appends.
    drop(lock);
    ok(&collect(&["--env", "reach2d", "--episodes", "2", "--seed", "1", "--out", out, "--append"]));
    assert_eq!(episodes(&run).len(), 4);
}

#[test]
fn appending_another_env_is_rejected() {
    let (_tmp, run) = run_dir();
    let r = run.to_str().unwrap();
    ok(&collect(&["--env", "reach2d", "--episodes", "1", "--seed", "1", "--out", r]));
    let out = collect(&["--env", "push2d", "--episodes", "1", "--seed", "1", "--out", r, "--append"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
}

#[test]
fn bad_input_exits_2_with_a_message() {
    let (tmp, run) = run_dir();
    let r = run.to_str().unwrap();
    let unknown = collect(&["--env", "moon", "--episodes", "1", "--seed", "1", "--out", r]);
    assert_eq!(unknown.status.code(), Some(2));
    assert!(
        stderr(&unknown).contains("invalid value 'moon'") && stderr(&unknown).contains("reach2d"),
        "{}",
        stderr(&unknown)
    );

    let not_a_number = collect(&["--env", "reach2d", "--episodes", "many", "--seed", "1", "--out", r]);
    assert_eq!(not_a_number.status.code(), Some(2));

    let zero = collect(&["--env", "reach2d", "--episodes", "0", "--seed", "1", "--out", r]);
    assert_eq!(zero.status.code(), Some(2));
    assert!(stderr(&zero).contains("--episodes"));

    // A run folder below a regular file cannot be created (root ignores permission bits).
    let file = tmp.path().join("file");
    std::fs::write(&file, b"x").unwrap();
    let blocked = file.join("run");
    let unwritable =
        collect(&["--env", "reach2d", "--episodes", "1", "--seed", "1", "--out", blocked.to_str().unwrap()]);
    assert_eq!(unwritable.status.code(), Some(2));
    assert!(stderr(&unwritable).contains("cannot write"), "{}", stderr(&unwritable));
    for out in [&unknown, &not_a_number, &zero, &unwritable] {
        assert!(!stderr(out).contains("panicked"), "{}", stderr(out));
    }
}

#[test]
fn a_corrupt_shard_is_reported_not_panicked_on() {
    let (_tmp, run) = run_dir();
    let r = run.to_str().unwrap();
    ok(&collect(&["--env", "reach2d", "--episodes", "2", "--seed", "1", "--out", r]));
    let shard = run.join("replay/part-00000.parquet");
    let bytes = std::fs::read(&shard).unwrap();
    std::fs::write(&shard, &bytes[..bytes.len() / 2]).unwrap();
    let out = collect(&["--env", "reach2d", "--episodes", "1", "--seed", "1", "--out", r, "--append"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("part-00000.parquet"), "{}", stderr(&out));
}

#[test]
fn bad_stage_flags_are_usage_errors() {
    let bad = bin("evaluate").args(["--run", "R", "--planner", "sometimes"]).output().unwrap();
    assert_eq!(bad.status.code(), Some(2));
    let bad = bin("ablate")
        .args(["--run", "R", "--taus", "2", "--landmarks", "10", "--samplers", "grid"])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    // A run folder that does not exist is bad input too.
    let out =
        bin("ablate").args(["--run", "no/such/run", "--taus", "2", "--landmarks", "10"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "stderr: {}", stderr(&out));
}

#[test]
fn threads_do_not_change_the_replay_and_env_options_apply() {
    let (_tmp, run) = run_dir();
    let two = run.with_file_name("two");
    let args = |out: &Path, extra: &[&str]| {
        let mut a: Vec<String> =
            ["--env", "reach2d", "--episodes", "6", "--seed", "4", "--shard-episodes", "4"]
                .iter()
                .map(|s| s.to_string())
                .collect();
        a.extend(["--out".to_string(), out.to_str().unwrap().to_string()]);
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let run_with = |out: &Path, extra: &[&str]| {
        let a = args(out, extra);
        collect(&a.iter().map(String::as_str).collect::<Vec<_>>())
    };
    ok(&run_with(&run, &["--threads", "1"]));
    ok(&run_with(&two, &["--threads", "2"]));
    assert_eq!(episodes(&run), episodes(&two));

    // Dense reward: minus the goal distance, never the sparse 0 / −1 alone.
    let dense = run.with_file_name("dense");
    ok(&run_with(&dense, &["--set", "env_config.reward=\"dense\""]));
    let rewards: Vec<f32> = episodes(&dense).iter().flat_map(|e| e.reward.clone()).collect();
    assert!(rewards.iter().all(|r| *r <= 0.0) && rewards.iter().any(|r| *r != 0.0 && *r != -1.0));

    // Keys outside env_config, or unknown ones, are bad input.
    let bad = run_with(&run.with_file_name("bad"), &["--set", "train.seed=1"]);
    assert_eq!(bad.status.code(), Some(2), "{}", stderr(&bad));
    assert!(stderr(&bad).contains("only env_config.*"), "{}", stderr(&bad));
    let unknown = run_with(&run.with_file_name("bad2"), &["--set", "env_config.gravity=1"]);
    assert_eq!(unknown.status.code(), Some(2), "{}", stderr(&unknown));
}
