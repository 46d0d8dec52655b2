//! The report's opening table: one row per paper experiment with the paper's claim or number,
//! ours by one stated statistic (seeds, budget, spread) and a verdict.
//!
//! The verdict rules are fixed here, not per experiment, so a reader can check them:
//! - a claim that the planner beats HER alone is **reproduced** when every planner seed's
//!   statistic is above every HER seed's (rliable's probability of improvement is 1) and, where
//!   both sides have a final-checkpoint `evaluate`, the planner's is higher there too;
//! - a Table 1 row is **reproduced** when, at every mark of the table, the mean over at least
//!   [`TABLE1_SEEDS`] seeds of the test-pair evaluation is at or above the paper's number; it is
//!   **not reproduced** as soon as one evaluated mark is below it, and **on track** while every
//!   evaluated mark is at or above it but marks or seeds are missing;
//! - a comparison of the map's distances with the network's (Fig. 2b, 2c) is **reproduced**
//!   when the map is better in every seed;
//! - an experiment without its inputs is **not run**, one whose comparison is missing
//!   **incomplete**; a figure the paper states no comparison
//!   for that a number can decide is shown in its section and judged there by eye (**figure**).
use std::fmt;

use rand_chacha::ChaCha8Rng;

use crate::summary::{self, MIN_SEEDS_FOR_INTERVAL, RESAMPLES};
use crate::text::TextTable;

/// Seeds a Table 1 row needs before it can be called reproduced: the paper does not say how
/// many seeds its table averages; three is the fewest that show a spread.
pub const TABLE1_SEEDS: usize = 3;

/// The verdict of one row.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// Ours meets the paper's claim or number by the rule of the module docs.
    Reproduced,
    /// Ours falls short, and why.
    NotReproduced(String),
    /// At or above the paper so far, with what is still missing.
    OnTrack(String),
    /// Ours ran, but what it is compared with did not.
    Incomplete(String),
    /// The experiment's inputs are not in the runs folder.
    NotRun,
    /// Shown in its section, judged by eye.
    Figure,
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Verdict::Reproduced => write!(f, "**reproduced**"),
            Verdict::NotReproduced(why) => write!(f, "**not reproduced**: {why}"),
            Verdict::OnTrack(why) => write!(f, "**on track**: {why}"),
            Verdict::Incomplete(why) => write!(f, "**incomplete**: {why}"),
            Verdict::NotRun => write!(f, "not run"),
            Verdict::Figure => write!(f, "figure, judged in its section"),
        }
    }
}

/// One row of the answer table.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The paper's experiment and where it is (e.g. "PointMaze (Fig. 4e)").
    pub experiment: String,
    /// The paper's claim or numbers.
    pub paper: String,
    /// Ours: the statistic, seeds and budget.
    pub ours: String,
    /// The verdict.
    pub verdict: Verdict,
}

/// The rows as a table (Markdown in the report and the README, CSV beside).
pub fn table(rows: &[Row]) -> TextTable {
    let mut t = TextTable::new(["paper experiment", "the paper", "ours", "verdict"]);
    for r in rows {
        t.push([r.experiment.clone(), r.paper.clone(), r.ours.clone(), r.verdict.to_string()]);
    }
    t
}

/// "0.55 (3 seeds: 0.45–0.61, too few for an interval)": the mean over seeds of `per_seed`
/// with its spread. From [`MIN_SEEDS_FOR_INTERVAL`] seeds on, a 95% hierarchical bootstrap
/// interval over seeds and `within` (each seed's values behind its statistic).
pub fn spread(per_seed: &[f64], within: &[Vec<f64>], rng: &mut ChaCha8Rng) -> String {
    let m = summary::mean(per_seed);
    match per_seed.len() {
        0 => "—".to_string(),
        1 => format!("{m:.2} (1 seed)"),
        n if n < MIN_SEEDS_FOR_INTERVAL => {
            let lo = per_seed.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = per_seed.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            format!("{m:.2} ({n} seeds: {lo:.2}–{hi:.2}, too few for an interval)")
        }
        n => {
            let (lo, hi) = summary::hierarchical_ci(within, RESAMPLES, rng);
            format!("{m:.2} [{lo:.2}, {hi:.2}] ({n} seeds, 95% hierarchical bootstrap)")
        }
    }
}

/// The verdict on "the planner beats HER alone" from each side's per-seed statistic and, where
/// both have one, the mean final-checkpoint evaluation `(planner, her)`.
pub fn beats_her(planner: &[f64], her: &[f64], final_eval: Option<(f64, f64)>) -> Verdict {
    match (planner.is_empty(), her.is_empty()) {
        (true, _) => return Verdict::NotRun,
        (false, true) => return Verdict::Incomplete("no HER-alone runs to compare with".into()),
        _ => {}
    }
    let p = summary::probability_of_improvement(planner, her);
    if p < 1.0 {
        let pairs = planner.len() * her.len();
        let above = planner.iter().flat_map(|a| her.iter().map(move |b| a > b)).filter(|&x| x).count();
        return Verdict::NotReproduced(format!(
            "the planner is above HER alone in {above} of {pairs} seed pairs"
        ));
    }
    match final_eval {
        Some((a, b)) if a <= b => Verdict::NotReproduced(format!(
            "above HER alone in training, not at the final evaluation ({a:.2} against {b:.2})"
        )),
        _ => Verdict::Reproduced,
    }
}

/// The verdict on a Table 1 row from ours at each mark, `(mark, mean, seeds)` for the marks
/// evaluated, against the paper's `(mark, number)` for every mark of the table.
pub fn table1(ours: &[(f64, f64, usize)], paper: &[(f64, f64)]) -> Verdict {
    if ours.is_empty() {
        return Verdict::NotRun;
    }
    let label = |mark: f64| crate::text::steps(mark);
    let below: Vec<String> = ours
        .iter()
        .filter_map(|&(mark, mean, _)| {
            let (_, want) = paper.iter().find(|(m, _)| (m - mark).abs() < 0.5)?;
            (mean < *want).then(|| format!("{mean:.2} against {want:.2} at {}", label(mark)))
        })
        .collect();
    if !below.is_empty() {
        return Verdict::NotReproduced(below.join(", "));
    }
    let missing: Vec<String> = paper
        .iter()
        .filter(|(m, _)| !ours.iter().any(|(o, _, n)| (o - m).abs() < 0.5 && *n >= TABLE1_SEEDS))
        .map(|(m, _)| label(*m))
        .collect();
    if missing.is_empty() {
        Verdict::Reproduced
    } else {
        Verdict::OnTrack(format!(
            "at or above the paper where evaluated; {} not yet evaluated over {TABLE1_SEEDS} seeds",
            missing.join(", ")
        ))
    }
}

/// The verdict on "the map's estimate is better than the network's" from each seed's pair
/// `(map, network)` of one metric; `lower` where lower is better (the MDE).
pub fn map_beats_network(per_seed: &[(f64, f64)], lower: bool) -> Verdict {
    if per_seed.is_empty() {
        return Verdict::NotRun;
    }
    let better = per_seed.iter().filter(|(m, n)| if lower { m < n } else { m > n }).count();
    if better == per_seed.len() {
        Verdict::Reproduced
    } else {
        Verdict::NotReproduced(format!("the map is better in {better} of {} seeds", per_seed.len()))
    }
}

/// The line opening README's generated block for runs folder `runs` (`<!-- answer: runs -->`);
/// [`BLOCK_END`] closes it. `report --runs RUNS --readme README.md` rewrites what lies between,
/// and a test checks that it equals the answer rendered from `RUNS`.
pub fn block_start(runs: &str) -> String {
    format!("<!-- answer: {runs} -->")
}

/// The line closing a generated block.
pub const BLOCK_END: &str = "<!-- /answer -->";

/// Every generated block of `text`: its runs folder and what lies between its markers.
pub fn blocks(text: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("<!-- answer: ") {
        let after = &rest[i + "<!-- answer: ".len()..];
        let Some(close) = after.find(" -->") else { break };
        let runs = after[..close].to_string();
        let body = &after[close + " -->".len()..];
        let Some(end) = body.find(BLOCK_END) else { break };
        out.push((runs, body[..end].trim_matches('\n').to_string()));
        rest = &body[end + BLOCK_END.len()..];
    }
    out
}

/// `text` with the generated block of `runs` holding `content`, or `None` where `text` has no
/// such block.
pub fn replace_block(text: &str, runs: &str, content: &str) -> Option<String> {
    let start = block_start(runs);
    let i = text.find(&start)? + start.len();
    let end = i + text[i..].find(BLOCK_END)?;
    Some(format!("{}\n{}\n{}", &text[..i], content.trim_matches('\n'), &text[end..]))
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng as _;

    use super::*;

    #[test]
    fn beats_her_needs_every_seed_pair_and_the_final_evaluation() {
        assert_eq!(beats_her(&[0.9, 1.0], &[0.2, 0.5], None), Verdict::Reproduced);
        assert_eq!(beats_her(&[0.9, 1.0], &[0.2, 0.5], Some((0.9, 0.3))), Verdict::Reproduced);
        assert_eq!(
            beats_her(&[0.9, 0.4], &[0.2, 0.5], None),
            Verdict::NotReproduced("the planner is above HER alone in 3 of 4 seed pairs".into())
        );
        assert!(matches!(beats_her(&[0.9], &[0.2], Some((0.3, 0.3))), Verdict::NotReproduced(_)));
        // A tie is not "above".
        assert!(matches!(beats_her(&[0.5], &[0.5], None), Verdict::NotReproduced(_)));
        assert!(matches!(beats_her(&[0.9], &[], None), Verdict::Incomplete(_)));
        assert_eq!(beats_her(&[], &[0.9], None), Verdict::NotRun);
    }

    #[test]
    fn table1_rows_are_judged_at_every_mark_over_enough_seeds() {
        let paper = [(0.5e6, 0.0), (1e6, 0.3), (2e6, 0.5)];
        assert_eq!(table1(&[], &paper), Verdict::NotRun);
        assert_eq!(
            table1(&[(0.5e6, 0.1, 1), (1e6, 0.15, 1)], &paper),
            Verdict::NotReproduced("0.15 against 0.30 at 1M".into())
        );
        let on_track = table1(&[(0.5e6, 0.1, 3), (1e6, 0.35, 2)], &paper);
        assert_eq!(
            on_track,
            Verdict::OnTrack(
                "at or above the paper where evaluated; 1M, 2M not yet evaluated over 3 seeds".into()
            )
        );
        assert_eq!(table1(&[(0.5e6, 0.0, 3), (1e6, 0.3, 3), (2e6, 0.6, 4)], &paper), Verdict::Reproduced);
    }

    #[test]
    fn map_against_network_by_direction() {
        assert_eq!(map_beats_network(&[(1.0, 2.0), (0.5, 3.0)], true), Verdict::Reproduced);
        assert_eq!(
            map_beats_network(&[(1.0, 2.0), (0.5, 3.0)], false),
            Verdict::NotReproduced("the map is better in 0 of 2 seeds".into())
        );
        assert_eq!(map_beats_network(&[], true), Verdict::NotRun);
    }

    #[test]
    fn readme_blocks_are_found_and_replaced() {
        let text = "intro\n<!-- answer: results/paper -->\n| a |\n<!-- /answer -->\nmid\n<!-- answer: results/quick -->\nold\n<!-- /answer -->\nend\n";
        assert_eq!(
            blocks(text),
            vec![
                ("results/paper".to_string(), "| a |".to_string()),
                ("results/quick".to_string(), "old".to_string())
            ]
        );
        let new = replace_block(text, "results/quick", "| b |\n").unwrap();
        assert_eq!(blocks(&new)[1], ("results/quick".to_string(), "| b |".to_string()));
        assert!(
            new.starts_with("intro\n<!-- answer: results/paper -->\n| a |")
                && new.ends_with("<!-- /answer -->\nend\n")
        );
        assert_eq!(replace_block(text, "results/other", "x"), None);
    }

    #[test]
    fn spread_states_too_few_seeds_and_intervals_beyond() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert_eq!(spread(&[], &[], &mut rng), "—");
        assert_eq!(spread(&[0.5], &[vec![0.5]], &mut rng), "0.50 (1 seed)");
        assert_eq!(
            spread(&[0.4, 0.6, 0.5], &[vec![0.4], vec![0.6], vec![0.5]], &mut rng),
            "0.50 (3 seeds: 0.40–0.60, too few for an interval)"
        );
        let within: Vec<Vec<f64>> = (0..5).map(|_| vec![0.0, 1.0]).collect();
        let s = spread(&[0.5; 5], &within, &mut rng);
        assert!(s.starts_with("0.50 [") && s.ends_with("(5 seeds, 95% hierarchical bootstrap)"), "{s}");
    }
}
