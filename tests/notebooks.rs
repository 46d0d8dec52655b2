//! The notebooks in analysis/notebooks run headless (nbclient, via notebooks/run.py) on a tiny
//! synthetic runs folder named by LANDMARK_RUNS.
mod fixtures;

use std::path::Path;
use std::process::Command;

#[test]
fn notebooks_execute_on_synthetic_runs() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let python = crate_dir.join("../.venv/bin/python");
    assert!(
        python.is_file(),
        "{} is missing: run `make setup` (it installs polars, matplotlib and nbclient)",
        python.display()
    );
    let tmp = tempfile::tempdir().unwrap();
    let runs = tmp.path().join("quick");
    fixtures::synthetic_runs(&runs);
    let notebooks = crate_dir.join("../analysis/notebooks");
    let out = Command::new(&python)
        .arg(notebooks.join("run.py"))
        .arg(notebooks.join("success_curves.ipynb"))
        .arg(notebooks.join("map.ipynb"))
        .env("LANDMARK_RUNS", &runs)
        .env("MPLBACKEND", "Agg")
        .output()
        .unwrap();
    let log = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "notebooks failed:\n{log}");
    assert_eq!(log.matches(": ok").count(), 2, "{log}");
}
