//! The report (`landmark-analysis`) over a tiny synthetic runs folder written by this crate's own
//! table writers: every figure and CSV is written and linked, and bad tables are bad input.
mod fixtures;

use landmark_analysis::report::write_report;

#[test]
fn report_writes_and_links_every_file() {
    let tmp = tempfile::tempdir().unwrap();
    let runs = tmp.path().join("runs").join("quick");
    fixtures::synthetic_runs(&runs);
    // LANDMARK_KEEP_REPORT=DIR keeps the synthetic report for a look at the figures.
    let out = std::env::var_os("LANDMARK_KEEP_REPORT").map_or_else(|| tmp.path().join("report"), Into::into);
    let report = write_report(&runs, &out).unwrap();
    let index = std::fs::read_to_string(&report.index).unwrap();
    let names: Vec<String> =
        report.files.iter().map(|p| p.file_name().unwrap().to_string_lossy().to_string()).collect();
    for expected in [
        "success-reach2d.png",
        "success-reach2d.csv",
        "success-pointmaze.png",
        "success-fourroom.png",
        "success-antmaze-large.png",
        "large-antmaze.csv",
        "evaluations.csv",
        "levels-success.png",
        "levels-steps.png",
        "levels.csv",
        "fps-vs-uniform.png",
        "fps-vs-uniform.csv",
        "fps-vs-uniform-checkpoints.png",
        "fps-vs-uniform-checkpoints.csv",
        "tau-landmarks-reach2d-heatmap.png",
        "tau-landmarks-reach2d-heatmap.csv",
        "tau-landmarks-antmaze.png",
        "tau-landmarks-antmaze.csv",
        "fourroom-mde.png",
        "fourroom-max-distance.png",
        "map-reach2d-seed-1-final.png",
        "map-reach2d-seed-1-ckpt-20.png",
        "map-reach2d-seed-1-ckpt-100.png",
        "map-reach2d-seed-2-final.png",
        "map-pointmaze-seed-1-final.png",
    ] {
        assert!(names.iter().any(|n| n == expected), "{expected} not written: {names:?}");
    }
    let mut pngs: Vec<(String, Vec<u8>)> = Vec::new();
    for (path, name) in report.files.iter().zip(&names) {
        let meta = std::fs::metadata(path).unwrap();
        assert!(meta.len() > 0, "{name} is empty");
        assert!(index.contains(&format!("({name})")), "index.md does not link {name}");
        if name.ends_with(".png") {
            let bytes = std::fs::read(path).unwrap();
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{name} is not a PNG");
            // A drawn figure: the IHDR chunk's width and height (big-endian, bytes 16–23) are
            // those of a plot, and its image data is more than a blank canvas compresses to.
            let (w, h) = (
                u32::from_be_bytes(bytes[16..20].try_into().unwrap()),
                u32::from_be_bytes(bytes[20..24].try_into().unwrap()),
            );
            assert!(w >= 200 && h >= 150, "{name} is {w} × {h}");
            assert!(bytes.len() > 5_000, "{name} is {} bytes: nothing drawn?", bytes.len());
            pngs.push((name.clone(), bytes));
        }
    }
    // Figures of different data differ.
    for (i, (a, x)) in pngs.iter().enumerate() {
        for (b, y) in &pngs[i + 1..] {
            assert_ne!(x, y, "{a} and {b} are the same image");
        }
    }
    // Expected experiments that are absent are reported with the command producing them.
    assert!(report.missing.iter().any(|m| m.contains("push2d")), "{:?}", report.missing);
    assert!(report.missing.iter().any(|m| m.contains("pointmaze-her")));
    let listed = index.find("## Missing inputs").expect("a Missing inputs section");
    assert!(index[listed..].contains("push2d") && index[listed..].contains("make reproduce PROFILE=quick"));
    assert_eq!(
        index.matches("produce it with").count(),
        report.missing.len(),
        "each listed once, at the end"
    );
    // The paper's Table 1 sits beside ours; the dense run stopped at 1M so later marks are "—".
    assert!(
        index.contains("Paper: Ours Dense | 0.00 | 0.09 | 0.45 | 0.50 | 0.70 | 0.80 | 0.90 |"),
        "{index}"
    );
    assert!(index.contains("| 0.20 | 0.30 | 0.40 | — | — | — | — |"), "{index}");
    // AntMaze's checkpoint sweeps: FPS vs uniform by the checkpoints' env steps (the shard not
    // counted), and the heatmap of its checkpoint.
    assert!(index.contains("| fps | 100000 | 1 | 0.300 | 70.0 |"), "{index}");
    assert!(index.contains("| uniform | 200000 | 1 | 0.300 | 70.0 |"), "{index}");
    assert!(
        index.contains("| 48 | 0.50 | 1.00 |") && index.contains("trained for 200000 env steps"),
        "{index}"
    );
    // Stage maps in episode order (numeric: 20 before 100), then the final map.
    let at = |name: &str| index.find(&format!("({name})")).unwrap_or_else(|| panic!("{name} not linked"));
    assert!(at("map-reach2d-seed-1-ckpt-20.png") < at("map-reach2d-seed-1-ckpt-100.png"));
    assert!(at("map-reach2d-seed-1-ckpt-100.png") < at("map-reach2d-seed-1-final.png"));
    // Edge counts as the pipeline writes them: k² rows, self-loops not counted as edges.
    assert!(index.contains("map final (50 episodes): 12 landmarks, 12 kept of 132 edges"), "{index}");
    assert!(index.contains("map after 100 training episodes: 8 landmarks, 8 kept of 56 edges"), "{index}");
    // Budgets and seeds under the figures.
    assert!(index.contains("budget: 50 episodes, 5k env steps") && index.contains("seeds: 1, 2 (2)"));
    assert!(index.contains("One seed only, so no band"));
    // One statistic for every method of a figure, each seed's mean of its last evaluations:
    // reach2d's two seeds against HER alone's one, each side's rules named.
    assert!(index.contains("`reach2d`, per seed, the mean of its last 10 evaluations: seed 1 0.54 (5 evaluations to 5k), seed 2 0.60 (5 evaluations to 5k)."), "{index}");
    assert!(index.contains("`reach2d` (planner rule ours, escape_stuck off) 0.57 (2 seeds: 0.54–0.60, too few for an interval); `reach2d-her` (no planner, escape_stuck off) 0.18 (1 seed)"), "{index}");
    assert!(index.contains("P(planner > HER alone) = 1.00, 95% CI [1.00, 1.00]"), "{index}");
    assert!(!index.contains("final success"), "no method is quoted by its last evaluation alone");
    // Seeds of different lengths: the mean over both to the shorter seed's end, then the longer
    // seed alone; each seed's statistic over the evaluations it has.
    assert!(index.contains("pointmaze (planner) after 3k"), "{index}");
    assert!(index.contains("`pointmaze`, per seed, the mean of its last 10 evaluations: seed 1 0.36 (5 evaluations to 5k), seed 2 0.36 (3 evaluations to 3k)."), "{index}");
    assert!(index.contains("the runs stopped at different budgets, 3k to 5k env steps"), "{index}");
    assert!(index.contains("Final-checkpoint `evaluate` (`eval.parquet`, mean over seeds, per seed success of its episodes): `pointmaze` 0.50 (0.50 of 2); `pointmaze (same agent, no planner)` 0.00 (0.00 of 1)."), "{index}");
    // The report opens with the answer: a row per paper experiment with its verdict.
    let answer = index.find("## The answer, per paper experiment").expect("the answer section");
    assert!(answer < index.find("## Provenance").unwrap(), "the answer comes first");
    assert!(index.contains("| 2DReach (Fig. 4a) | the planner above HER alone | planner 0.57 (2 seeds: 0.54–0.60, too few for an interval), HER alone 0.18 (1 seed): mean of each seed's last 10 trainer evaluations, to 5k env steps | **reproduced** |"), "{index}");
    assert!(index.contains("| FourRoom (Fig. 2b) | the map's mean distance error is \"much lower at the very beginning\" than the network's | `mde` 0.91 against the network's `mde_network` 1.83"), "{index}");
    assert!(index.contains("| 2DPush (Fig. 4b) | the planner above HER alone | — | not run |"), "{index}");
    assert!(index.contains("| FourRoom (Fig. 2d) | the planner above DQN+HER alone | planner 0.54 (1 seed): mean of each seed's last 10 trainer evaluations, to 5k env steps | **incomplete**: no HER-alone runs to compare with |"), "{index}");
    let csv = std::fs::read_to_string(out.join("success-pointmaze.csv")).unwrap();
    assert!(
        csv.contains("pointmaze (planner),2,3000,0.4500")
            && csv.contains("pointmaze (planner),4,5000,0.6000,0.6000,0.6000,1"),
        "{csv}"
    );
    // `evaluate` tables ordered by checkpoint (`-5` at 500 before `-30` at 3k, though not by
    // name), without the rule ablation's eval-rule-* tables.
    // Settings come from a table's metadata (threads left out), a dash where it has none.
    let old = "— (predates recorded settings)";
    let early = index
        .find(&format!("| pointmaze | 1 | `eval-far50-test-5.parquet` | 500 | {old} | on | 1 | 0.00 | 50 |"))
        .expect(&index);
    let far = index
        .find("| pointmaze | 1 | `eval-far50-test-30.parquet` | 3k | pairs far:50 (seed 2), checkpoint 30, maps 5, planner.tau=24 | on | 1 | 1.00 | 20 |")
        .expect(&index);
    let last = index
        .find(&format!("| pointmaze | 1 | `eval.parquet` | 5k | {old} | on | 2 | 0.50 | 20 |"))
        .expect(&index);
    assert!(
        early < far
            && far < last
            && index
                .contains(&format!("| pointmaze | 1 | `eval.parquet` | 5k | {old} | off | 1 | 0.00 | 30 |"))
    );
    assert!(!index.contains("| `eval-rule-"), "{index}");
    // The rule ablation: ours wins on validation (1.00 against 0.50) and is reported on test.
    assert!(index.contains("| paper | 0.50 | 0.50 [0.50, 0.50] | 1.00 [1.00, 1.00] | 2 |"), "{index}");
    assert!(
        index.contains("| ours (chosen) | 1.00 | 0.75 [0.75, 0.75] | 1.00 [1.00, 1.00] | 2 |"),
        "{index}"
    );
    assert!(index.contains("| HER alone | — | 0.25 [0.25, 0.25] | — | 1 |"), "{index}");
    assert!(
        index.contains("**The seeds were evaluated at different training budgets:** seed 2 at 4k, seed 1 at 5k; the rows pool them."),
        "{index}"
    );
    // The planner run's agent without its planner is a reference row, never the chosen rule.
    assert!(
        index.contains("| same agent, planner off | — | 0.25 [0.25, 0.25] | 0.50 [0.50, 0.50] | 1 |"),
        "{index}"
    );
}

#[test]
fn a_rule_table_of_the_wrong_split_is_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let runs = tmp.path().join("quick");
    let d = fixtures::run_dir(&runs, "reach2d", 1, "reach2d", true, 10);
    let rows = [(true, None, true, 10), (true, None, false, 10)];
    let test_table_of = |pairs_seed: &str| {
        let settings = [("pairs", "far:2"), ("pairs_seed", pairs_seed)];
        fixtures::eval_with(&d, "eval-rule-ours-test.parquet", "reach2d", &rows, 500, &settings);
    };
    // Recorded pairs that agree with the name are read as before.
    test_table_of("2");
    write_report(&runs, &tmp.path().join("out")).unwrap();
    // Validation pairs under a test name: refused, naming the table.
    test_table_of("1");
    let err = write_report(&runs, &tmp.path().join("out")).unwrap_err();
    assert_eq!(err.exit_code(), 2, "{err}");
    assert!(
        err.to_string().contains("eval-rule-ours-test.parquet")
            && err.to_string().contains("records pairs seed 1"),
        "{err}"
    );
}

#[test]
fn corrupt_table_is_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let runs = tmp.path().join("quick");
    let d = fixtures::run_dir(&runs, "reach2d", 1, "reach2d", true, 10);
    std::fs::write(d.join("metrics.parquet"), b"not parquet").unwrap();
    let err = write_report(&runs, &tmp.path().join("out")).unwrap_err();
    assert_eq!(err.exit_code(), 2, "{err}");
    assert!(err.to_string().contains("metrics.parquet"));

    // A table with a column of the wrong type.
    std::fs::remove_file(d.join("metrics.parquet")).unwrap();
    fixtures::ablation(&d, "reach2d", &[(1.0, 5, landmark::map::Sampler::Fps, 1, 0.5)]);
    std::fs::rename(d.join("ablation.parquet"), d.join("metrics.parquet")).unwrap();
    let err = write_report(&runs, &tmp.path().join("out")).unwrap_err();
    assert_eq!(err.exit_code(), 2);
    assert!(err.to_string().contains("missing column `env_steps`"), "{err}");
}
