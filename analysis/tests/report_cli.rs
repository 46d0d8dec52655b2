//! The `report` binary's exit codes: 2 for a missing runs folder or a bad flag, 0 with the
//! index and a figure written for a run whose metrics table comes from `landmark-core`'s writer.
use std::path::Path;
use std::process::Command;

use landmark_core::metrics::{MetricsLog, Phase};

/// `root/reach2d/seed-1` with a config and two evaluation points of `success_rate`.
fn tiny_run(root: &Path) {
    let dir = root.join("reach2d").join("seed-1");
    std::fs::create_dir_all(&dir).unwrap();
    let config =
        "env = \"reach2d\"\nalgo = \"ddpg\"\n[train]\nepisodes = 10\nseed = 1\n[planner]\nenabled = true\n";
    std::fs::write(dir.join("config.toml"), config).unwrap();
    let mut log = MetricsLog::new("reach2d");
    log.record(100, 10, 1.0, Phase::Eval, "success_rate", 0.5);
    log.record(200, 20, 2.0, Phase::Eval, "success_rate", 1.0);
    log.write(&dir.join("metrics.parquet")).unwrap();
}

#[test]
fn binary_exit_codes() {
    let tmp = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_report");
    let missing = Command::new(bin)
        .args(["--runs"])
        .arg(tmp.path().join("nope"))
        .arg("--out")
        .arg(tmp.path().join("o"))
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("no such runs folder"));

    let runs = tmp.path().join("quick");
    tiny_run(&runs);
    let ok =
        Command::new(bin).arg("--runs").arg(&runs).arg("--out").arg(tmp.path().join("o")).output().unwrap();
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    assert!(tmp.path().join("o/index.md").is_file() && tmp.path().join("o/success-reach2d.png").is_file());

    let bad = Command::new(bin).arg("--bogus").output().unwrap();
    assert_eq!(bad.status.code(), Some(2));
}
