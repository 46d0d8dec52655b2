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
    let executed = tmp.path().join("executed");
    let out = Command::new(&python)
        .arg(notebooks.join("run.py"))
        .arg("--out")
        .arg(&executed)
        .arg(notebooks.join("success_curves.ipynb"))
        .arg(notebooks.join("map.ipynb"))
        .env("LANDMARK_RUNS", &runs)
        .env("MPLBACKEND", "Agg")
        .output()
        .unwrap();
    let log = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "notebooks failed:\n{log}");
    assert_eq!(log.matches(": ok").count(), 2, "{log}");
    // What they printed and drew, from the executed notebooks: every experiment of the
    // synthetic runs drawn, every map folder read with its landmarks and kept edges.
    let (text, figures) = outputs(&executed.join("success_curves.ipynb"));
    let experiments = ["antmaze", "antmaze-large", "antmaze-large-dense", "fourroom", "pointmaze", "reach2d"];
    assert!(text.contains(&format!("{} experiments drawn", experiments.len())), "{text}");
    assert_eq!(figures, experiments.len(), "one figure per experiment (with its -her twin): {text}");
    let (text, figures) = outputs(&executed.join("map.ipynb"));
    assert!(text.contains("6 map folders"), "{text}");
    assert_eq!(figures, 6, "{text}");
    // The fixture's maps as the report counts them (self-loops are not edges), in stage order.
    let at = |s: &str| text.find(s).unwrap_or_else(|| panic!("{s} not printed: {text}"));
    assert!(
        at("reach2d/seed-1/maps/ckpt-20: 6 landmarks, 6 kept edges")
            < at("reach2d/seed-1/maps/ckpt-100: 8 landmarks")
    );
    assert!(at("reach2d/seed-1/maps/ckpt-100") < at("reach2d/seed-1/map: 12 landmarks, 12 kept edges"));
}

/// The printed text (streams and plain-text results) and the count of PNG figures of an
/// executed notebook (the map notebook prints each figure's title).
fn outputs(path: &Path) -> (String, usize) {
    let nb: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut text = String::new();
    let mut figures = 0;
    for cell in nb["cells"].as_array().unwrap() {
        for out in cell["outputs"].as_array().into_iter().flatten() {
            let joined = |v: &serde_json::Value| match v {
                serde_json::Value::Array(lines) => {
                    lines.iter().filter_map(|l| l.as_str()).collect::<String>()
                }
                other => other.as_str().unwrap_or_default().to_string(),
            };
            text.push_str(&joined(&out["text"]));
            text.push_str(&joined(&out["data"]["text/plain"]));
            figures += usize::from(out["data"].get("image/png").is_some());
        }
    }
    (text, figures)
}
