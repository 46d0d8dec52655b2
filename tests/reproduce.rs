//! `scripts/reproduce.sh` over stand-in stage binaries (shell scripts that log their calls):
//! a run whose `train` dies by a signal is reported FAILED and the script exits 1; a re-run
//! resumes every such run (`train --resume`, then its map and evaluation) and exits 0; a third
//! run does nothing again. `scripts/keep-results.sh` copies a run tree's small tables only.
//! `scripts/rule-ablation.sh` evaluates each variant on both splits, or the part asked for.
//! `scripts/checkpoint-sweeps.sh` sweeps every kept checkpoint and the heatmap's nearest one.
//! `scripts/eval-snapshot.sh` evaluates a checkpoint on a copy holding the replay it saw.
//! `scripts/table1-point.sh` chooses the rule on validation pairs and scores it once on test draws.
use std::path::Path;
use std::process::{Command, Output};

const TRAIN: &str = r#"#!/bin/bash
out=""; resume=0
while [ $# -gt 0 ]; do case $1 in --out) out=$2; shift;; --resume) resume=1;; esac; shift; done
echo "train resume=$resume $out" >> "$CALLS"
if [ $resume = 0 ]; then echo x > "$out/config.toml"; kill -SEGV $$; fi
mkdir -p "$out/checkpoints/ckpt-00000010"
printf '{\n  "episode": 10,\n  "env_steps": 2000\n}\n' > "$out/checkpoints/ckpt-00000010/trainer.json"
"#;
const EVALUATE: &str = "#!/bin/bash\necho \"evaluate $2\" >> \"$CALLS\"\ntouch \"$2/eval.parquet\"\n";
const OTHER: &str = "#!/bin/bash\necho \"$(basename $0) $2\" >> \"$CALLS\"\n";

fn reproduce(dir: &Path) -> Output {
    Command::new("bash")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/reproduce.sh"))
        .arg("quick")
        .env("CARGO_TARGET_DIR", dir.join("target"))
        .env("RUNS", dir.join("runs"))
        .env("REPORT", dir.join("report"))
        .env("CALLS", dir.join("calls.txt"))
        .output()
        .unwrap()
}

/// Writes the stand-in stage binaries (name, script) as `DIR/target/debug/NAME`, executable.
fn stand_ins(dir: &Path, scripts: &[(&str, &str)]) {
    use std::os::unix::fs::PermissionsExt;
    let bin = dir.join("target/debug");
    std::fs::create_dir_all(&bin).unwrap();
    for (name, text) in scripts {
        std::fs::write(bin.join(name), text).unwrap();
        std::fs::set_permissions(bin.join(name), std::fs::Permissions::from_mode(0o755)).unwrap();
    }
}

fn calls(dir: &Path, prefix: &str) -> usize {
    let text = std::fs::read_to_string(dir.join("calls.txt")).unwrap_or_default();
    text.lines().filter(|l| l.starts_with(prefix)).count()
}

#[test]
fn a_crashed_run_is_failed_and_resumed_by_the_next_reproduce() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    stand_ins(
        dir,
        &[
            ("train", TRAIN),
            ("evaluate", EVALUATE),
            ("build-map", OTHER),
            ("ablate", LOGGED),
            ("report", OTHER),
        ],
    );

    let first = reproduce(dir);
    let err = String::from_utf8_lossy(&first.stderr);
    let out = String::from_utf8_lossy(&first.stdout);
    // Every run of the quick profile, exactly: its seeds per experiment and the HER twins.
    let mut started: Vec<String> = out
        .lines()
        .filter_map(|l| l.split("] start ").nth(1))
        .map(|p| p.rsplit('/').take(2).collect::<Vec<_>>().into_iter().rev().collect::<Vec<_>>().join("/"))
        .collect();
    started.sort();
    let mut expected = Vec::new();
    for (name, seeds, her) in [
        ("reach2d", 3, true),
        ("fourroom", 3, false),
        ("push2d", 2, true),
        ("pointmaze", 1, true),
        ("antmaze", 1, true),
        ("antmaze-complex", 1, true),
        ("acrobot", 1, true),
        ("fetch-reach-blocked", 1, true),
        ("fetch-push", 1, true),
        ("antmaze-large", 1, false),
        ("antmaze-large-dense", 1, false),
        ("antmaze-large-hiro", 1, false),
        ("antmaze-large-hiro-dense", 1, false),
        ("antmaze-large-hac", 1, false),
        ("antmaze-levels", 1, false),
        ("antmaze-fps", 1, false),
        ("reach2d-heatmap", 1, false),
    ] {
        for seed in 1..=seeds {
            expected.push(format!("{name}/seed-{seed}"));
            if her {
                expected.push(format!("{name}-her/seed-{seed}"));
            }
        }
    }
    expected.sort();
    assert_eq!(started, expected, "{out}");
    let runs = started.len();
    assert_eq!(first.status.code(), Some(1), "{out}\n{err}");
    assert_eq!(err.lines().filter(|l| l.contains("FAILED")).count(), runs, "every crash is counted: {err}");
    assert_eq!(calls(dir, "train resume=0"), runs);
    assert_eq!(calls(dir, "evaluate"), 0, "no evaluation after a crashed train");
    assert_eq!(calls(dir, "report"), 1, "the report is written all the same");

    let second = reproduce(dir);
    assert_eq!(second.status.code(), Some(0), "{}", String::from_utf8_lossy(&second.stderr));
    assert_eq!((calls(dir, "train resume=0"), calls(dir, "train resume=1")), (runs, runs));
    assert_eq!(calls(dir, "evaluate"), runs);
    // AntMaze's checkpoint sweeps after its run: FPS vs uniform, then the heatmap.
    let antmaze = dir.join("runs/antmaze/seed-1");
    let logged = std::fs::read_to_string(dir.join("calls.txt")).unwrap();
    let logged: Vec<String> = logged.lines().map(str::to_string).collect();
    let run = format!("--run {} --checkpoint 10", antmaze.display());
    assert!(
        has(&logged, &[&run, "--samplers fps,uniform", "--out ablation-samplers-10.parquet"]),
        "{logged:#?}"
    );
    assert!(has(&logged, &[&run, "--samplers fps", "--out ablation-heatmap.parquet"]), "{logged:#?}");

    let third = reproduce(dir);
    assert_eq!(third.status.code(), Some(0));
    assert_eq!((calls(dir, "train"), calls(dir, "evaluate")), (2 * runs, runs), "finished runs are skipped");
}

#[test]
fn keep_results_copies_the_small_tables_and_nothing_else() {
    let tmp = tempfile::tempdir().unwrap();
    let (runs, dest) = (tmp.path().join("runs"), tmp.path().join("results"));
    let write = |rel: &str, text: &str| {
        let p = runs.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    };
    write("pointmaze/seed-1/config.toml", "a");
    write("pointmaze/seed-1/metrics.parquet", "m1");
    write("pointmaze/seed-1/eval.parquet", "e1");
    write("pointmaze/seed-1/replay/part-00000.parquet", "big");
    write("pointmaze/seed-1/checkpoints/ckpt-00000050/config.toml", "c");
    write("pointmaze/seed-1/map/landmarks.parquet", "l");
    write("pointmaze/seed-1/ablation-heatmap.parquet", "h");
    write("pointmaze/seed-1/ablation-samplers-500.parquet", "s");
    write("pointmaze/seed-1/ablation-samplers-500-1-of-4.parquet", "shard");
    write("pointmaze-her/seed-2/config.toml", "b");
    write("pointmaze-her/seed-2/metrics.parquet", "m2");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/keep-results.sh");
    let o = Command::new("bash").arg(&script).arg(&runs).arg(&dest).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("2 run(s)"));
    let mut kept: Vec<String> =
        walk(&dest).iter().map(|p| p.strip_prefix(&dest).unwrap().display().to_string()).collect();
    kept.sort();
    assert_eq!(
        kept,
        [
            "pointmaze-her/seed-2/config.toml",
            "pointmaze-her/seed-2/metrics.parquet",
            "pointmaze/seed-1/ablation-heatmap.parquet",
            "pointmaze/seed-1/ablation-samplers-500.parquet",
            "pointmaze/seed-1/config.toml",
            "pointmaze/seed-1/eval.parquet",
            "pointmaze/seed-1/metrics.parquet",
        ]
    );
    assert_eq!(std::fs::read_to_string(dest.join("pointmaze/seed-1/metrics.parquet")).unwrap(), "m1");
    // Again after the run grew: the copies follow.
    write("pointmaze/seed-1/metrics.parquet", "m1 longer");
    assert!(Command::new("bash").arg(&script).arg(&runs).arg(&dest).status().unwrap().success());
    assert_eq!(std::fs::read_to_string(dest.join("pointmaze/seed-1/metrics.parquet")).unwrap(), "m1 longer");
    let missing =
        Command::new("bash").arg(&script).arg(tmp.path().join("nowhere")).arg(&dest).output().unwrap();
    assert_eq!(missing.status.code(), Some(2));
}

/// A stand-in stage that logs all its arguments.
const LOGGED: &str = "#!/bin/bash\necho \"$(basename $0) $*\" >> \"$CALLS\"\n";

#[test]
fn checkpoint_sweeps_cover_every_kept_checkpoint_and_the_heatmap_nearest_its_mark() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    stand_ins(dir, &[("ablate", LOGGED)]);
    let run = dir.join("run");
    for (episode, steps) in [(500u64, 100_000u64), (2500, 500_000), (4000, 800_000), (4050, 810_000)] {
        let ckpt = run.join(format!("checkpoints/ckpt-{episode:08}"));
        std::fs::create_dir_all(&ckpt).unwrap();
        let json =
            format!("{{\n  \"episode\": {episode},\n  \"env_steps\": {steps},\n  \"updates\": 1\n}}\n");
        std::fs::write(ckpt.join("trainer.json"), json).unwrap();
    }
    let sweep = |args: &[&str], env: &[(&str, &str)]| script_calls(dir, "checkpoint-sweeps.sh", args, env);
    let r = run.to_str().unwrap();
    let (o, calls) = sweep(&["paper", r], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(calls.len(), 5, "four checkpoints and the heatmap: {calls:#?}");
    for episode in [500, 2500, 4000, 4050] {
        let (at, out) =
            (format!("--checkpoint {episode} "), format!("--out ablation-samplers-{episode}.parquet"));
        assert!(has(&calls, &[&at, "--samplers fps,uniform --taus 48 --landmarks 400", &out]), "{calls:#?}");
    }
    // The heatmap goes last, on the checkpoint nearest 0.8M env steps.
    assert!(calls[4].contains("--checkpoint 4000 --samplers fps --taus 12,24,48,96,192"), "{calls:#?}");
    assert!(calls[4].ends_with("--out ablation-heatmap.parquet"), "{calls:#?}");
    let (_, calls) = sweep(&["smoke", r], &[("HEATMAP_STEPS", "250000")]);
    assert!(calls[4].contains("--checkpoint 500 --samplers fps --taus 24,48"), "{calls:#?}");
    // Bad input exits 2 before any sweep.
    std::fs::create_dir_all(dir.join("bare")).unwrap();
    for args in [vec!["fast", r], vec!["paper"], vec!["paper", dir.join("bare").to_str().unwrap()]] {
        let (o, calls) = sweep(&args, &[]);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(calls.is_empty(), "{args:?}: {calls:#?}");
    }
}

/// A stand-in `evaluate` that logs its arguments and prints what the real one prints.
const EVALUATE_LOGGED: &str =
    "#!/bin/bash\necho \"$*\" >> \"$CALLS\"\necho 'success rate: 0.500 over 2 episode(s)'\necho wrote\n";

#[test]
fn rule_ablation_evaluates_every_variant_on_both_splits_or_the_part_asked_for() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    stand_ins(dir, &[("evaluate", EVALUATE_LOGGED)]);
    let planner = dir.join("runs/reach2d/seed-1");
    let her = dir.join("runs/reach2d-her/seed-1");
    for (run, enabled) in [(&planner, true), (&her, false)] {
        std::fs::create_dir_all(run).unwrap();
        std::fs::write(run.join("config.toml"), format!("[planner]\nenabled = {enabled}\n")).unwrap();
    }
    let runs = [planner.to_str().unwrap(), her.to_str().unwrap()];
    let ablate = |env: &[(&str, &str)]| script_calls(dir, "rule-ablation.sh", &runs, env);
    let (o, calls) = ablate(&[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The planner run: the agent alone, the paper's rule, ours and 5 additions, on 2 splits; HER: 2.
    assert_eq!(calls.len(), 2 * 8 + 2, "{calls:#?}");
    assert!(has(
        &calls,
        &["seed-1 --planner off --pairs far:50 --pairs-seed 2 --out eval-rule-agent-test.parquet"]
    ));
    assert!(has(
        &calls,
        &["reach2d-her/seed-1 --planner off", "--pairs-seed 1 --out eval-rule-her-validation.parquet"]
    ));
    assert!(has(
        &calls,
        &[
            "--maps 5 --set planner.rule=ours --set planner.min_edge=1 --set planner.best_incoming=false",
            "--out eval-rule-paper+min_edge-validation.parquet",
        ]
    ));
    assert!(has(&calls, &["--set planner.rule=paper --out eval-rule-paper-test.parquet"]));
    // Each evaluation's first line, prefixed with its run, variant and split.
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("reach2d/seed-1 ours test: success rate: 0.500"), "{out}");
    assert!(!out.contains("wrote"), "{out}");

    let (o, calls) = ablate(&[("SPLITS", "test"), ("VARIANTS", "agent ours"), ("N", "7"), ("MAPS", "2")]);
    assert!(o.status.success());
    assert_eq!(calls.len(), 3, "agent and ours on the planner run, HER alone: {calls:#?}");
    assert!(calls.iter().all(|c| c.contains("far:7 --pairs-seed 2")));
    assert!(has(&calls, &["--maps 2 --set planner.rule=ours --out eval-rule-ours-test.parquet"]));

    // Unknown names are refused before any evaluation.
    for env in [("VARIANTS", "ours paper+typo"), ("VARIANTS", "best"), ("SPLITS", "test train")] {
        let (o, calls) = ablate(&[env]);
        assert_eq!(o.status.code(), Some(2), "{env:?}");
        assert!(calls.is_empty(), "{env:?}: {calls:#?}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("rule-ablation: unknown"), "{env:?}");
    }
}

/// Runs `scripts/NAME ARGS...` with `env` over the stand-ins in `dir`: its output and the calls
/// the stand-ins logged (afresh for each run).
fn script_calls(dir: &Path, name: &str, args: &[&str], env: &[(&str, &str)]) -> (Output, Vec<String>) {
    let _ = std::fs::remove_file(dir.join("calls.txt"));
    let o = Command::new("bash")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts").join(name))
        .args(args)
        .env("CARGO_TARGET_DIR", dir.join("target"))
        .env("CALLS", dir.join("calls.txt"))
        .envs(env.iter().copied())
        .output()
        .unwrap();
    let text = std::fs::read_to_string(dir.join("calls.txt")).unwrap_or_default();
    (o, text.lines().map(str::to_string).collect())
}

/// Whether one of the logged calls holds every piece of `want`.
fn has(calls: &[String], want: &[&str]) -> bool {
    calls.iter().any(|c| want.iter().all(|w| c.contains(w)))
}

/// Every file under `dir`.
fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() { files.extend(walk(&path)) } else { files.push(path) }
    }
    files
}

/// A run folder `DIR/run` as the evaluation scripts see it: a config, the checkpoint of
/// `episode` holding `trainer_json`, and `shards` stand-in replay shards.
fn fake_run(dir: &Path, episode: u32, trainer_json: &str, shards: usize) -> std::path::PathBuf {
    let run = dir.join("run");
    let ckpt = run.join(format!("checkpoints/ckpt-{episode:08}"));
    std::fs::create_dir_all(&ckpt).unwrap();
    std::fs::write(ckpt.join("trainer.json"), trainer_json).unwrap();
    std::fs::write(run.join("config.toml"), "env = \"reach2d\"\n").unwrap();
    std::fs::create_dir_all(run.join("replay")).unwrap();
    for i in 0..shards {
        std::fs::write(run.join(format!("replay/part-{i:05}.parquet")), i.to_string()).unwrap();
    }
    run
}

#[test]
fn eval_snapshot_evaluates_a_checkpoint_on_a_copy_with_the_replay_it_saw() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    stand_ins(dir, &[("evaluate", LOGGED)]);
    let json =
        "{\n  \"episode\": 20,\n  \"env_steps\": 400,\n  \"replay_shards\": 2,\n  \"wall_s\": 1.5\n}\n";
    // A third shard, written after the checkpoint, must stay behind.
    let run = fake_run(dir, 20, json, 3);
    let (r, snap) = (run.to_str().unwrap(), dir.join("snap"));
    let s = snap.to_str().unwrap();
    let (o, calls) = script_calls(dir, "eval-snapshot.sh", &[r, "20", s, "--planner", "off"], &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(calls, vec![format!("evaluate --run {s} --checkpoint 20 --planner off")]);
    let mut shards: Vec<String> = std::fs::read_dir(snap.join("replay"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    shards.sort();
    assert_eq!(shards, ["part-00000.parquet", "part-00001.parquet"]);
    assert_eq!(std::fs::read_to_string(snap.join("checkpoints/ckpt-00000020/trainer.json")).unwrap(), json);
    assert!(snap.join("config.toml").is_file());
    // Bad input exits 2 and evaluates nothing: a snapshot folder in use, a checkpoint the run does
    // not have, a replay shard the checkpoint counts but the run lacks, a bad episode, no SNAP.
    let fresh = dir.join("fresh");
    let f = fresh.to_str().unwrap();
    let cases: [Vec<&str>; 4] = [vec![r, "20", s], vec![r, "30", f], vec![r, "x", f], vec![r, "20"]];
    for args in &cases {
        let (o, calls) = script_calls(dir, "eval-snapshot.sh", args, &[]);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(calls.is_empty(), "{args:?}: {calls:#?}");
    }
    std::fs::remove_file(run.join("replay/part-00001.parquet")).unwrap();
    let (o, calls) = script_calls(dir, "eval-snapshot.sh", &[r, "20", f], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(calls.is_empty() && String::from_utf8_lossy(&o.stderr).contains("part-00001"), "{calls:#?}");
}

/// A stand-in `train` that records its start, trains "for a minute", and on SIGTERM records a
/// checkpoint and exits 130 as the real one does.
const SLOW_TRAIN: &str = r#"#!/bin/bash
out=""
while [ $# -gt 0 ]; do case $1 in --out) out=$2; shift;; esac; shift; done
trap 'echo "checkpoint $out" >> "$CALLS"; exit 130' TERM
echo "train $out" >> "$CALLS"
sleep 60 &
wait $!
"#;

#[test]
fn a_slurm_task_requeues_itself_on_usr1_ahead_of_its_time_limit() {
    use std::io::Read as _;
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    stand_ins(
        dir,
        &[
            ("train", SLOW_TRAIN),
            ("evaluate", EVALUATE),
            ("build-map", OTHER),
            ("scontrol", "#!/bin/bash\necho \"scontrol $*\" >> \"$CALLS\"\n"),
        ],
    );
    let path = format!("{}:{}", dir.join("target/debug").display(), std::env::var("PATH").unwrap());
    let task = |slurm: bool| {
        let mut cmd = Command::new("bash");
        cmd.arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/reproduce.sh"))
            .args(["quick", "--task", "0"])
            .env("CARGO_TARGET_DIR", dir.join("target"))
            .env("RUNS", dir.join("runs"))
            .env("CALLS", dir.join("calls.txt"))
            .env("PATH", &path)
            .env_remove("SLURM_JOB_ID")
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped());
        if slurm {
            cmd.env("SLURM_JOB_ID", "121").env("SLURM_ARRAY_JOB_ID", "120").env("SLURM_ARRAY_TASK_ID", "0");
        }
        cmd.spawn().unwrap()
    };
    let wait_for_train = |n: usize| {
        let t0 = std::time::Instant::now();
        while calls(dir, "train") < n {
            assert!(t0.elapsed().as_secs() < 30, "train never started");
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
    };
    let usr1 = |pid: u32| assert_eq!(unsafe { libc::kill(pid as i32, libc::SIGUSR1) }, 0);

    // Under Slurm: USR1 (sent by --signal=B:USR1@120 to the batch shell) stops train (which
    // checkpoints), requeues the array task by its array id and ends the task with status 0,
    // at once rather than after train's minute, and no later stage runs.
    let mut child = task(true);
    wait_for_train(1);
    let t0 = std::time::Instant::now();
    usr1(child.id());
    let status = child.wait().unwrap();
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    assert_eq!(status.code(), Some(0), "{err}");
    assert!(t0.elapsed().as_secs() < 30, "the task waited for train to end by itself");
    assert_eq!(calls(dir, "checkpoint"), 1, "train was stopped by SIGTERM: {err}");
    assert_eq!(calls(dir, "scontrol requeue 120_0"), 1, "{err}");
    let log = std::fs::read_to_string(dir.join("calls.txt")).unwrap();
    assert!(
        log.find("checkpoint").unwrap() < log.find("scontrol").unwrap(),
        "requeued after the checkpoint: {log}"
    );
    assert_eq!(calls(dir, "evaluate") + calls(dir, "build-map"), 0, "the chain stopped at train: {log}");

    // The control: outside Slurm there is no trap, so USR1 kills the task (bash's default), and
    // nothing is requeued.
    let mut child = task(false);
    wait_for_train(2);
    usr1(child.id());
    let status = child.wait().unwrap();
    use std::os::unix::process::ExitStatusExt as _;
    assert_eq!(status.signal(), Some(libc::SIGUSR1), "{status:?}");
    assert_eq!(calls(dir, "scontrol"), 1, "no second requeue");
}

/// A stand-in `evaluate` that logs its call and prints the success line `evaluate` prints,
/// its rate set by the rule's τ (16 best, then 38, 24; without the planner 0.02).
const SCORED: &str = r#"#!/bin/bash
echo "evaluate $*" >> "$CALLS"
rate=0.02; mode=without
case "$*" in *"--planner on"*|*"--planner both"*) mode=with; rate=0.10;; esac
case "$*" in *planner.tau=16*) rate=0.46;; *planner.tau=38*) rate=0.44;; *planner.tau=24*) rate=0.38;; esac
echo "success rate $mode planner: $rate over 50 episode(s) (at the last step: $rate)"
"#;

#[test]
fn table1_point_chooses_the_rule_on_validation_and_scores_it_once_on_the_test_draws() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    stand_ins(dir, &[("evaluate", SCORED)]);
    let run = fake_run(dir, 1000, "{\n  \"episode\": 1000,\n  \"replay_shards\": 1\n}\n", 1);
    let r = run.to_str().unwrap();
    let (o, calls) = script_calls(dir, "table1-point.sh", &[r, "1000"], &[]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("chosen on validation: tau16s"), "{out}");
    let snap = format!("{r}-snap-1000");
    // Validation: every rule once on the 50 validation far pairs (pairs seed 1).
    for rule in ["off", "tau24s", "tau16s", "tau38s-reach2.5"] {
        let table = format!("eval-far50-validation-1000-{rule}.parquet");
        assert!(has(&calls, &["--pairs far:50", "--pairs-seed 1", &table]), "{rule}: {calls:#?}");
    }
    // Test, once, with the chosen rule's flags only: the test pair ×20 and the far test pairs.
    assert!(
        has(
            &calls,
            &[&snap, "--planner both", "--episodes 20", "eval-test20-1000-tau16s.parquet", "planner.tau=16"]
        ),
        "{calls:#?}"
    );
    assert!(
        has(&calls, &["--pairs-seed 2", "eval-far50-test-1000-tau16s.parquet", "planner.tau=16"]),
        "{calls:#?}"
    );
    assert!(
        has(&calls, &["--pairs-seed 2", "--planner off", "eval-far50-test-1000-off.parquet"]),
        "{calls:#?}"
    );
    let test_calls = calls.iter().filter(|c| c.contains("--pairs-seed 2") || c.contains("test20")).count();
    assert_eq!(test_calls, 3, "the test draws are scored once: {calls:#?}");
    assert!(
        !calls.iter().any(|c| c.contains("--pairs-seed 2") && c.contains("planner.tau=24")),
        "{calls:#?}"
    );
    // A tie keeps the first rule listed; bad usage exits 2 and evaluates nothing.
    let tie = "off=\ntau38s=--set planner.tau=38\nalso38=--set planner.tau=38 --set planner.stall_steps=20";
    let (o, _) = script_calls(dir, "table1-point.sh", &[r, "1000"], &[("RULES", tie)]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("chosen on validation: tau38s"), "{:?}", o);
    let (o, calls) = script_calls(dir, "table1-point.sh", &[r], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(calls.is_empty(), "{calls:#?}");
}

#[test]
fn table1_point_scores_a_hierarchical_run_once_without_the_planner() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    stand_ins(dir, &[("evaluate", SCORED)]);
    let run = fake_run(dir, 1000, "{\n  \"episode\": 1000,\n  \"replay_shards\": 1\n}\n", 1);
    std::fs::write(run.join("config.toml"), "env = \"antmaze-large\"\nalgo = \"hiro\"\n").unwrap();
    let r = run.to_str().unwrap();
    let (o, calls) = script_calls(dir, "table1-point.sh", &[r, "1000"], &[]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Past the snapshot's check: the far test pairs and the test pair ×20, both without the
    // planner, and nothing on validation pairs, with maps or with a planner setting.
    let scored: Vec<&String> = calls.iter().filter(|c| !c.contains("eval-snapshot-check")).collect();
    assert_eq!(scored.len(), 2, "{calls:#?}");
    assert!(
        has(&calls, &["--pairs-seed 2", "--planner off", "eval-far50-test-1000-off.parquet"]),
        "{calls:#?}"
    );
    assert!(has(&calls, &["--planner off", "--episodes 20", "eval-test20-1000-off.parquet"]), "{calls:#?}");
    assert!(!calls.iter().any(|c| c.contains("--maps") || c.contains("--pairs-seed 1")), "{calls:#?}");
    assert!(out.contains("test pair, off: success rate without planner"), "{out}");
}
