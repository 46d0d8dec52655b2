//! The module layering of docs/DESIGN.md §8 holds in the code: every top-level module of the
//! two library crates (`landmark-core`, then `landmark`) uses (`crate::<module>`) only modules of
//! lower layers, the core's modules are all below the pipeline's, so there is no import cycle
//! and the picture in the design document is the code's; and neither `landmark-analysis` nor
//! `landmark-core` depends on libtorch, MuJoCo or the pipeline.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The layers of the design document's ```layers block: module name → layer.
fn layers() -> BTreeMap<String, usize> {
    let doc = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/DESIGN.md");
    let text = std::fs::read_to_string(&doc).expect("docs/DESIGN.md");
    let block = text.split("```layers\n").nth(1).expect("a ```layers block in docs/DESIGN.md");
    let block = block.split("```").next().unwrap();
    let mut out = BTreeMap::new();
    for line in block.lines().filter(|l| !l.trim().is_empty()) {
        let mut words = line.split_whitespace();
        let layer: usize = words.next().unwrap().parse().expect("a layer number first");
        // Module names are the lower-case words before the description's double space.
        let names = line
            .trim_start()
            .split("  ")
            .map(str::trim)
            .find(|w| !w.is_empty() && w.parse::<usize>().is_err());
        for name in names.expect("module names").split_whitespace() {
            assert!(out.insert(name.to_string(), layer).is_none(), "{name} is listed twice");
        }
    }
    out
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The `crate::<module>` names used in `text`, outside comments.
fn uses(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in text.lines().map(str::trim_start).filter(|l| !l.starts_with("//")) {
        for (i, _) in line.match_indices("crate::") {
            if line[..i].ends_with('$') || line[..i].ends_with(|c: char| c.is_alphanumeric() || c == '_') {
                continue;
            }
            let name: String =
                line[i + 7..].chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
            out.push(name);
        }
    }
    out
}

/// The library crates whose modules the table places, lowest first, with their `src` folders.
fn crates() -> [(&'static str, PathBuf); 2] {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    [("landmark-core", root.join("core/src")), ("landmark", root.join("pipeline/src"))]
}

#[test]
fn every_module_uses_only_lower_layers() {
    let layers = layers();
    let mut seen = std::collections::BTreeSet::new();
    let mut violations = Vec::new();
    // The highest layer of a core module and the lowest of a pipeline one: core must be below.
    let (mut core_top, mut pipeline_bottom) = (0, usize::MAX);
    for (krate, src) in crates() {
        let mut files = Vec::new();
        rust_files(&src, &mut files);
        for file in &files {
            let rel = file.strip_prefix(&src).unwrap();
            let first = rel.components().next().unwrap().as_os_str().to_str().unwrap();
            if first == "bin" || first == "lib.rs" {
                continue;
            }
            let module = first.trim_end_matches(".rs");
            let Some(&own) = layers.get(module) else {
                violations.push(format!(
                    "{krate} {}: module `{module}` is not in docs/DESIGN.md §8",
                    rel.display()
                ));
                continue;
            };
            seen.insert((module.to_string(), krate));
            if krate == "landmark-core" {
                core_top = core_top.max(own);
            } else {
                pipeline_bottom = pipeline_bottom.min(own);
            }
            for used in uses(&std::fs::read_to_string(file).unwrap()) {
                if used == module || used == "Error" || used == "Result" {
                    continue;
                }
                match layers.get(&used) {
                    Some(&l) if l < own => {}
                    Some(&l) => violations.push(format!(
                        "{krate} {}: `{module}` (layer {own}) uses `{used}` (layer {l})",
                        rel.display()
                    )),
                    None => violations
                        .push(format!("{krate} {}: uses `{used}`, which §8 does not list", rel.display())),
                }
            }
        }
    }
    assert!(violations.is_empty(), "layering broken:\n{}", violations.join("\n"));
    assert!(core_top < pipeline_bottom, "a landmark-core module sits at or above a landmark one in §8");
    let modules: std::collections::BTreeSet<String> = seen.iter().map(|(m, _)| m.clone()).collect();
    let listed: std::collections::BTreeSet<String> = layers.keys().cloned().collect();
    assert_eq!(modules, listed, "§8 lists modules the crates do not have, or misses some");
    let in_both = |m: &&String| {
        seen.contains(&((*m).clone(), "landmark-core")) && seen.contains(&((*m).clone(), "landmark"))
    };
    let both: Vec<&String> = modules.iter().filter(in_both).collect();
    assert!(both.is_empty(), "modules defined in both crates: {both:?}");
}

#[test]
fn the_check_sees_a_use_of_a_higher_layer() {
    // The control: the scanner finds `crate::` paths in code and skips them in comments.
    let found = uses(
        "use crate::map::planner::Planner;\n// crate::stages in a comment\nlet x = crate::run::map_dir(p);",
    );
    assert_eq!(found, vec!["map".to_string(), "run".to_string()]);
}

#[test]
fn the_analysis_crate_links_neither_libtorch_nor_mujoco() {
    // `cargo tree` over the lock file, dev-dependencies included: what `cargo tree -p` shows.
    let tree = |krate: &str| -> Vec<String> {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
        let out = std::process::Command::new(cargo)
            .args(["tree", "--offline", "--prefix", "none", "-e", "normal,build,dev", "-p", krate])
            .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
            .output()
            .expect("cargo tree runs");
        assert!(out.status.success(), "cargo tree -p {krate}: {}", String::from_utf8_lossy(&out.stderr));
        let text = String::from_utf8_lossy(&out.stdout);
        text.lines().filter_map(|l| l.split_whitespace().next()).map(str::to_string).collect()
    };
    let natives = ["tch", "torch-sys", "mujoco-rs", "landmark"];
    // The control: the pipeline's own tree holds them, so the names are read right.
    let pipeline = tree("landmark");
    assert!(natives[..3].iter().all(|n| pipeline.iter().any(|p| p == n)), "{pipeline:?}");
    for krate in ["landmark-analysis", "landmark-core"] {
        let names = tree(krate);
        assert!(names.iter().any(|n| n == krate), "{krate} is not in its own tree: {names:?}");
        for native in natives {
            assert!(!names.iter().any(|n| n == native), "{krate} depends on {native}: {names:?}");
        }
    }
}
