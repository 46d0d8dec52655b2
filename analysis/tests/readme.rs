//! README's results tables are the answer rendered from the committed `results/` tables: a
//! result edited by hand, or a table changed without `make report-results`, fails here.
use std::path::Path;

use landmark_analysis::{answer, report};

#[test]
fn readme_results_match_the_committed_tables() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let folders: Vec<String> = answer::blocks(&readme).into_iter().map(|(runs, _)| runs).collect();
    assert_eq!(folders, ["results/paper", "results/quick"], "README's generated blocks");
    let stale = report::readme_drift(&readme, &root).unwrap();
    assert!(
        stale.is_empty(),
        "README's blocks for {stale:?} differ from the tables: run `make report-results`"
    );

    // The control: one number of a block edited by hand is caught.
    let (_, body) = &answer::blocks(&readme)[1];
    let edited_body = body.replacen("1.00", "0.99", 1);
    assert_ne!(&edited_body, body, "the quick results hold a 1.00 to edit");
    let edited = readme.replacen(body.as_str(), &edited_body, 1);
    assert_eq!(report::readme_drift(&edited, &root).unwrap(), ["results/quick"]);
}
