//! `scripts/reproduce.sh` over stand-in stage binaries (shell scripts that log their calls):
//! a run whose `train` dies by a signal is reported FAILED and the script exits 1; a re-run
//! resumes every such run (`train --resume`, then its map and evaluation) and exits 0; a third
//! run does nothing again. `scripts/keep-results.sh` copies a run tree's small tables only.
use std::path::Path;
use std::process::{Command, Output};

const TRAIN: &str = r#"#!/bin/bash
out=""; resume=0
while [ $# -gt 0 ]; do case $1 in --out) out=$2; shift;; --resume) resume=1;; esac; shift; done
echo "train resume=$resume $out" >> "$CALLS"
if [ $resume = 0 ]; then echo x > "$out/config.toml"; kill -SEGV $$; fi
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

fn calls(dir: &Path, prefix: &str) -> usize {
    let text = std::fs::read_to_string(dir.join("calls.txt")).unwrap_or_default();
    text.lines().filter(|l| l.starts_with(prefix)).count()
}

#[test]
fn a_crashed_run_is_failed_and_resumed_by_the_next_reproduce() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let bin = dir.join("target/debug");
    std::fs::create_dir_all(&bin).unwrap();
    for (name, text) in
        [("train", TRAIN), ("evaluate", EVALUATE), ("build-map", OTHER), ("ablate", OTHER), ("report", OTHER)]
    {
        std::fs::write(bin.join(name), text).unwrap();
        std::fs::set_permissions(bin.join(name), std::fs::Permissions::from_mode(0o755)).unwrap();
    }

    let first = reproduce(dir);
    let err = String::from_utf8_lossy(&first.stderr);
    let out = String::from_utf8_lossy(&first.stdout);
    let runs = out.lines().filter(|l| l.contains("] start ")).count();
    assert!(runs >= 20, "{out}");
    assert_eq!(first.status.code(), Some(1), "{out}\n{err}");
    assert_eq!(err.lines().filter(|l| l.contains("FAILED")).count(), runs, "every crash is counted: {err}");
    assert_eq!(calls(dir, "train resume=0"), runs);
    assert_eq!(calls(dir, "evaluate"), 0, "no evaluation after a crashed train");
    assert_eq!(calls(dir, "report"), 1, "the report is written all the same");

    let second = reproduce(dir);
    assert_eq!(second.status.code(), Some(0), "{}", String::from_utf8_lossy(&second.stderr));
    assert_eq!((calls(dir, "train resume=0"), calls(dir, "train resume=1")), (runs, runs));
    assert_eq!(calls(dir, "evaluate"), runs);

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

/// Every file under `dir`.
fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() { files.extend(walk(&path)) } else { files.push(path) }
    }
    files
}
