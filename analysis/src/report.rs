//! The report: every summary and figure of the run folder, linked from `index.md`.
//!
//! [`write_report`] discovers runs under a folder (`runs/<profile>`), writes figures (PNG) and
//! tables (Markdown inline, CSV beside) into the output folder and an `index.md` linking them.
//! Under every figure it states the budget (episodes, env steps), the seeds and the paper's own
//! statement ([`crate::paper`]). An input that is missing is a line saying what is missing and
//! which command produces it; a table that is present but unreadable is an error (exit code 2).
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use polars::prelude::*;
use rand::SeedableRng as _;

use crate::plot::{self, Axes, Line, MapFigure};
use crate::runs::{self, Run};
use crate::summary::{self, BOOTSTRAP_SEED, Band, MIN_SEEDS_FOR_INTERVAL, RECENT_EVALS, RESAMPLES};
use crate::tables::{self, polars_error};
use crate::text::{TextTable, num, steps};
use crate::{Error, Result, answer, paper};

/// Experiments with success curves the report expects, each compared with `<name>-her` where
/// the paper has a HER baseline.
pub const CURVES: &[&str] = &[
    "fourroom",
    "reach2d",
    "push2d",
    "pointmaze",
    "antmaze",
    "antmaze-complex",
    "acrobot",
    "fetch-reach-blocked",
    "fetch-push",
    "antmaze-large",
    "antmaze-large-dense",
];
/// Experiments without a HER twin yet; their setting variants (`<exp>-<variant>`) have none
/// either. (Large AntMaze's HER-alone run is issue 34's; drop these once it lands.)
const NO_HER: &[&str] = &["antmaze-large", "antmaze-large-dense"];

/// Whether experiment `name` has a HER-alone twin `<name>-her` to draw beside it.
fn has_her_twin(name: &str) -> bool {
    !NO_HER.iter().any(|b| is_variant_of(name, b))
}

/// Whether `name` is experiment `base` or one of its setting variants `<base>-<variant>`.
fn is_variant_of(name: &str, base: &str) -> bool {
    name.strip_prefix(base).is_some_and(|rest| rest.is_empty() || rest.starts_with('-'))
}
/// Experiments that only feed their own sections.
const SPECIAL: &[&str] = &["antmaze-levels", "antmaze-fps", "reach2d-heatmap"];

/// What [`write_report`] produced.
#[derive(Clone, Debug, Default)]
pub struct Report {
    /// The index file.
    pub index: PathBuf,
    /// Every figure and CSV written (paths inside the output folder).
    pub files: Vec<PathBuf>,
    /// One line per missing input.
    pub missing: Vec<String>,
    /// The answer table's rows (what README's results block for these runs holds).
    pub answer: Vec<answer::Row>,
}

struct Writer<'a> {
    out: &'a Path,
    profile: String,
    /// The runs folder as given, for naming missing inputs.
    root: String,
    /// Whether the folder is a kept `results/<profile>` copy rather than the runs themselves.
    kept: bool,
    md: String,
    report: Report,
}

impl Writer<'_> {
    fn section(&mut self, title: &str) {
        let _ = write!(self.md, "\n## {title}\n\n");
    }

    fn para(&mut self, text: &str) {
        let _ = write!(self.md, "{text}\n\n");
    }

    /// Records a missing input for the list at the end, with a short line where it is missed.
    fn missing(&mut self, what: &str, command: &str) {
        self.missing_quietly(what, command);
        self.para("_Not run yet: the inputs are listed under \"Missing inputs\" at the end._");
    }

    /// Records a missing input for the list at the end only.
    fn missing_quietly(&mut self, what: &str, command: &str) {
        let line = format!("{what} — produce it with {command}");
        if !self.report.missing.contains(&line) {
            self.report.missing.push(line);
        }
    }

    fn file(&mut self, name: &str) -> PathBuf {
        let path = self.out.join(name);
        self.report.files.push(path.clone());
        path
    }

    fn figure(&mut self, name: &str, alt: &str, caption: &[String]) {
        let _ = writeln!(self.md, "![{alt}]({name})\n");
        for line in caption {
            let _ = writeln!(self.md, "{line}  ");
        }
        self.md.push('\n');
    }

    /// A table inline in Markdown, with its CSV `name` beside it.
    fn table(&mut self, name: &str, table: &TextTable) -> Result<()> {
        self.md.push_str(&table.to_markdown());
        self.md.push('\n');
        self.csv(name, table)
    }

    fn csv(&mut self, name: &str, table: &TextTable) -> Result<()> {
        let path = self.file(name);
        table.write_csv(&path)?;
        let _ = write!(self.md, "CSV: [{name}]({name})\n\n");
        Ok(())
    }

    fn reproduce(&self, experiment: &str) -> String {
        let made = format!(
            "`make reproduce PROFILE={p}` (trains, maps and evaluates `runs/{p}/{experiment}/seed-<n>`)",
            p = self.profile
        );
        if self.kept {
            format!(
                "{made}, then `make results RUNS=runs/{}` (README, Results kept in the repository)",
                self.profile
            )
        } else {
            made
        }
    }
}

/// Loaded metrics of one run.
struct Metrics {
    run: Run,
    path: PathBuf,
    df: DataFrame,
}

fn load_metrics(runs: &[Run]) -> Result<Vec<Metrics>> {
    let mut out = Vec::new();
    for run in runs {
        let path = run.file("metrics.parquet");
        if path.is_file() {
            let df = tables::read(&path, tables::METRICS)?;
            out.push(Metrics { run: run.clone(), path, df });
        }
    }
    Ok(out)
}

fn seeds(runs: &[&Run]) -> String {
    let list: Vec<String> = runs.iter().map(|r| r.seed_label()).collect();
    format!("seeds: {} ({})", list.join(", "), runs.len())
}

/// The smallest and largest env steps the runs trained to (`None` when none recorded any).
fn reached_range<'m>(metrics: impl Iterator<Item = &'m Metrics>) -> Result<Option<(f64, f64)>> {
    let mut range: Option<(f64, f64)> = None;
    for m in metrics {
        if let Some(s) = summary::max_env_steps(&m.df)? {
            range = Some(range.map_or((s, s), |(lo, hi)| (lo.min(s), hi.max(s))));
        }
    }
    Ok(range)
}

/// "budget: E episodes, S env steps" with ranges over seeds.
fn budget(metrics: &[&Metrics]) -> Result<String> {
    let episodes: Vec<u64> = metrics.iter().filter_map(|m| m.run.config.episodes).collect();
    let range = |lo: f64, hi: f64, f: &dyn Fn(f64) -> String| {
        if (hi - lo).abs() < 0.5 { f(lo) } else { format!("{}–{}", f(lo), f(hi)) }
    };
    let ep = match (episodes.iter().min(), episodes.iter().max()) {
        (Some(&a), Some(&b)) => format!("{} episodes", range(a as f64, b as f64, &|v| format!("{v:.0}"))),
        _ => "episodes not set".to_string(),
    };
    let st = match reached_range(metrics.iter().copied())? {
        None => "no env steps recorded".to_string(),
        Some((lo, hi)) => format!("{} env steps", range(lo, hi, &|v| steps(v))),
    };
    Ok(format!("budget: {ep}, {st} (trained, per seed)"))
}

/// Mean curve of `metric` [eval] across the runs, aligned by evaluation index.
fn metric_band(metrics: &[&Metrics], metric: &str) -> Result<Option<Band>> {
    let mut per_seed = Vec::new();
    for m in metrics {
        let pts = summary::metric_points(&m.df, &m.path, "eval", metric)?;
        if !pts.is_empty() {
            per_seed.push(pts);
        }
    }
    Ok((!per_seed.is_empty()).then(|| summary::band_by_index(&per_seed, RESAMPLES, BOOTSTRAP_SEED)))
}

/// The rules a group of runs planned and evaluated with, e.g. "planner rule ours, escape_stuck off".
fn rules(group: &[&Metrics]) -> String {
    let mut seen: Vec<String> = group
        .iter()
        .map(|m| {
            let c = &m.run.config;
            let escape = if c.escape_stuck { "on" } else { "off" };
            if c.planner {
                format!("planner rule {}, escape_stuck {escape}", c.rule)
            } else {
                format!("no planner, escape_stuck {escape}")
            }
        })
        .collect();
    seen.sort();
    seen.dedup();
    seen.join(" / ")
}

/// The figure's one statistic for the planner and HER-alone runs, compared: each side's mean
/// over seeds of [`summary::recent_mean`] with its spread ([`answer::spread`]) and rules, and
/// rliable's probability that the planner beats HER alone with its stratified bootstrap interval.
fn final_stats(name: &str, planner: &[&Metrics], baseline: &[&Metrics]) -> Result<Option<String>> {
    let values = |g: &[&Metrics]| -> Result<(Vec<f64>, Vec<Vec<f64>>)> {
        Ok(seed_stats(g, "success_rate", false)?.into_iter().unzip())
    };
    let ((x, xw), (y, yw)) = (values(planner)?, values(baseline)?);
    if x.is_empty() {
        return Ok(None);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
    let mut s = format!(
        "The figure's statistic, the mean of each seed's last {RECENT_EVALS} evaluations: `{name}` ({}) {}",
        rules(planner),
        answer::spread(&x, &xw, &mut rng)
    );
    if !y.is_empty() {
        let _ = write!(s, "; `{name}-her` ({}) {}", rules(baseline), answer::spread(&y, &yw, &mut rng));
        let p = summary::probability_of_improvement(&x, &y);
        let (lo, hi) =
            summary::bootstrap_pair_ci(&x, &y, summary::probability_of_improvement, RESAMPLES, &mut rng);
        let _ = write!(
            s,
            "; P(planner > HER alone) = {p:.2}, 95% CI [{lo:.2}, {hi:.2}] (rliable's probability of improvement, ties half; stratified percentile bootstrap over seeds, {RESAMPLES} resamples)"
        );
    }
    if let Some((lo, hi)) = reached_range(planner.iter().chain(baseline).copied())?
        && hi - lo > 0.5
    {
        let _ = write!(
            s,
            " (the runs stopped at different budgets, {} to {} env steps: see per seed above)",
            steps(lo),
            steps(hi)
        );
    }
    s.push('.');
    Ok(Some(s))
}

/// The final-checkpoint `evaluate` of each side where its runs have one (`eval.parquet`):
/// planned episodes for the planner (and its unplanned ones for the same agent alone),
/// unplanned for HER alone; per seed, with the episodes behind each.
fn final_eval_line(name: &str, planner: &[&Metrics], baseline: &[&Metrics]) -> Result<Option<String>> {
    let mut parts = Vec::new();
    for (label, group, planned) in [
        (name.to_string(), planner, true),
        (format!("{name} (same agent, no planner)"), planner, false),
        (format!("{name}-her"), baseline, false),
    ] {
        let v = final_evals(group, planned)?;
        if !v.is_empty() {
            let per: Vec<String> = v.iter().map(|(r, n)| format!("{r:.2} of {n}")).collect();
            let rates: Vec<f64> = v.iter().map(|x| x.0).collect();
            parts.push(format!("`{label}` {:.2} ({})", summary::mean(&rates), per.join(", ")));
        }
    }
    Ok((!parts.is_empty()).then(|| {
        format!(
            "Final-checkpoint `evaluate` (`eval.parquet`, mean over seeds, per seed success of its episodes): {}.",
            parts.join("; ")
        )
    }))
}

/// Runs of a group whose config records no revision: trained before the trainer drew fresh
/// evaluation episodes at every evaluation was certain (the revision came later), so their
/// curves may replay the same few episode streams.
fn fixed_stream_note(label: &str, group: &[&Metrics]) -> Option<String> {
    let old: Vec<String> =
        group.iter().filter(|m| m.run.config.revision.is_none()).map(|m| m.run.seed_label()).collect();
    (!old.is_empty()).then(|| {
        format!(
            "`{label}` seeds {} record no revision: they may predate 2026-12-18, before which the trainer's evaluations replayed the same episode streams at every evaluation (later runs draw fresh ones).",
            old.join(", ")
        )
    })
}

fn band_note(lines: &[Line]) -> String {
    let one: Vec<&str> = lines.iter().filter(|l| !l.band.has_band()).map(|l| l.label.as_str()).collect();
    let mut s = "Seeds aligned by evaluation index (the i-th evaluation of every seed; x is their mean env steps); band: 95% percentile bootstrap over seeds".to_string();
    let _ = write!(s, " ({RESAMPLES} resamples, fixed RNG seed {BOOTSTRAP_SEED}).");
    if !one.is_empty() {
        let _ = write!(s, " One seed only, so no band: {}.", one.join(", "));
    }
    let partial: Vec<String> = lines
        .iter()
        .filter(|l| l.band.full_len() < l.band.x.len())
        .map(|l| format!("{} after {}", l.label, steps(l.band.x[l.band.full_len().saturating_sub(1)])))
        .collect();
    if !partial.is_empty() {
        let _ = write!(
            s,
            " Thin pale lines go on past the shortest seed over the seeds that trained further, so their mean is over fewer seeds: {}.",
            partial.join(", ")
        );
    }
    s
}

/// "`label`, per seed, …: seed 1 0.92 (10 evaluations to 1M), …": each run's mean of its last
/// [`RECENT_EVALS`] evaluations of `metric`, or `None` without any.
fn per_seed(label: &str, group: &[&Metrics], metric: &str) -> Result<Option<String>> {
    let mut parts = Vec::new();
    for m in group {
        let pts = summary::metric_points(&m.df, &m.path, "eval", metric)?;
        if let (Some(v), Some(&(x, _))) = (summary::recent_mean(&pts, RECENT_EVALS), pts.last()) {
            let k = pts.len().min(RECENT_EVALS);
            parts.push(format!("seed {} {v:.2} ({k} evaluations to {})", m.run.seed_label(), steps(x)));
        }
    }
    Ok((!parts.is_empty()).then(|| {
        format!("`{label}`, per seed, the mean of its last {RECENT_EVALS} evaluations: {}.", parts.join(", "))
    }))
}

fn curves_csv(lines: &[Line]) -> TextTable {
    let mut t = TextTable::new(["series", "point", "env_steps", "mean", "lo", "hi", "seeds"]);
    for l in lines {
        let b = &l.band;
        for i in 0..b.x.len() {
            t.push([
                l.label.clone(),
                i.to_string(),
                format!("{:.0}", b.x[i]),
                format!("{:.4}", b.mean[i]),
                format!("{:.4}", b.lo[i]),
                format!("{:.4}", b.hi[i]),
                b.n[i].to_string(),
            ]);
        }
    }
    t
}

/// Write the whole report for the runs under `runs_root` into `out` (created if needed).
pub fn write_report(runs_root: &Path, out: &Path) -> Result<Report> {
    let all = runs::discover(runs_root)?;
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let profile =
        runs_root.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_else(|| "quick".into());
    let by_exp = runs::by_experiment(&all);
    let mut metrics: BTreeMap<String, Vec<Metrics>> = BTreeMap::new();
    for (name, runs) in &by_exp {
        metrics.insert(name.clone(), load_metrics(runs)?);
    }
    // A `results/<profile>` folder holds tables copied from runs elsewhere (keep-results.sh).
    let kept = runs_root.parent().and_then(Path::file_name).is_some_and(|n| n == "results");
    let root = runs_root.display().to_string();
    let mut w = Writer { out, profile, root, kept, md: String::new(), report: Report::default() };
    let _ = write!(
        w.md,
        "# Landmark report\n\nRuns: `{}` ({} runs in {} experiments). Paper: Huang, Liu, Su, *Mapping State Space using Landmarks for Universal Goal Reaching*, NeurIPS 2019. The paper states numbers only in Table 1; elsewhere it gives figures, so beside ours we quote its claim, never a number read off a plot.\n",
        runs_root.display(),
        all.len(),
        by_exp.len()
    );

    let checkpoints = checkpoint_index(&by_exp)?;
    let rows = answer_rows(&by_exp, &metrics, &checkpoints)?;
    answer_section(&mut w, &rows)?;
    w.report.answer = rows;
    provenance(&mut w, &by_exp);
    success_curves(&mut w, &metrics)?;
    large_antmaze(&mut w, &metrics, &checkpoints)?;
    large_antmaze_checkpoints(&mut w, &checkpoints)?;
    multi_level(&mut w, by_exp.get("antmaze-levels").map(Vec::as_slice).unwrap_or(&[]))?;
    let runs_of = |name: &str| by_exp.get(name).map(Vec::as_slice).unwrap_or(&[]);
    fps_vs_uniform(&mut w, runs_of("antmaze-fps"))?;
    fps_over_checkpoints(&mut w, runs_of("antmaze"))?;
    for source in HEATMAPS {
        heatmap(&mut w, source, runs_of(source.experiment))?;
    }
    fourroom(&mut w, metrics.get("fourroom").map(Vec::as_slice).unwrap_or(&[]))?;
    evaluations(&mut w, &all)?;
    rule_ablation(&mut w, &by_exp)?;
    maps(&mut w, &all)?;
    missing_inputs(&mut w);

    let index = out.join("index.md");
    std::fs::write(&index, &w.md).map_err(|e| Error::io(&index, e))?;
    w.report.index = index;
    Ok(w.report)
}

/// The answer table's rows for the runs under `runs_root` ([`answer`]): what the report opens
/// with and what README's results blocks hold.
pub fn answer_for(runs_root: &Path) -> Result<Vec<answer::Row>> {
    let all = runs::discover(runs_root)?;
    let by_exp = runs::by_experiment(&all);
    let mut metrics: BTreeMap<String, Vec<Metrics>> = BTreeMap::new();
    for (name, runs) in &by_exp {
        metrics.insert(name.clone(), load_metrics(runs)?);
    }
    answer_rows(&by_exp, &metrics, &checkpoint_index(&by_exp)?)
}

/// Rewrites the answer block of `runs` (as given, e.g. `results/paper`) in the Markdown file
/// `readme` with `rows`, the answer rendered from `runs` ([`Report::answer`];
/// [`answer::replace_block`]).
pub fn update_readme(readme: &Path, runs: &Path, rows: &[answer::Row]) -> Result<()> {
    let text = std::fs::read_to_string(readme).map_err(|e| Error::io(readme, e))?;
    let label = runs.display().to_string();
    let table = answer::table(rows).to_markdown();
    let new = answer::replace_block(&text, &label, &table).ok_or_else(|| {
        Error::table(readme, format!("no `{}` … `{}` block", answer::block_start(&label), answer::BLOCK_END))
    })?;
    let tmp = readme.with_extension("md.tmp");
    std::fs::write(&tmp, new).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, readme).map_err(|e| Error::io(readme, e))
}

/// The generated blocks of a README `text` that differ from the answer rendered from their
/// runs folders (resolved against `root`), by folder; empty when the README is current.
pub fn readme_drift(text: &str, root: &Path) -> Result<Vec<String>> {
    let mut stale = Vec::new();
    for (runs, body) in answer::blocks(text) {
        let rendered = answer::table(&answer_for(&root.join(&runs))?).to_markdown();
        if body.trim() != rendered.trim() {
            stale.push(runs);
        }
    }
    Ok(stale)
}

fn answer_section(w: &mut Writer, rows: &[answer::Row]) -> Result<()> {
    w.section("The answer, per paper experiment");
    w.para(&format!(
        "One row per experiment of the paper. Success figures are judged by one statistic for every method: the mean of each seed's last {RECENT_EVALS} trainer evaluations (the env's test setting), with the final-checkpoint `evaluate` (`eval.parquet`) beside it where both sides have one; Table 1 by the test pair (20 episodes over 5 fresh maps) at each mark's own checkpoint, with the planner rule chosen on validation pairs. Below {MIN_SEEDS_FOR_INTERVAL} seeds the range over seeds is given instead of an interval. The verdict rules are in the `landmark_analysis::answer` docs: a planner-beats-HER claim needs every planner seed above every HER seed; a Table 1 row at or above the paper at every mark over {} seeds. The sections below show each in full.",
        answer::TABLE1_SEEDS
    ));
    w.table("answer.csv", &answer::table(rows))
}

/// The missing inputs, once, with the commands producing them.
fn missing_inputs(w: &mut Writer) {
    w.section("Missing inputs");
    if w.report.missing.is_empty() {
        w.para("None: every input the report looks for is present.");
        return;
    }
    let list: Vec<String> = w.report.missing.iter().map(|m| format!("- {m}")).collect();
    let _ = writeln!(w.md, "{}", list.join("\n"));
}

/// Each seed's [`summary::recent_mean`] of `metric` (or its first [`RECENT_EVALS`] with
/// `first`), with the values behind it.
fn seed_stats(group: &[&Metrics], metric: &str, first: bool) -> Result<Vec<(f64, Vec<f64>)>> {
    let mut out = Vec::new();
    for m in group {
        let mut pts = summary::metric_points(&m.df, &m.path, "eval", metric)?;
        if first {
            pts.reverse();
        }
        let values: Vec<f64> = pts.iter().rev().take(RECENT_EVALS).map(|p| p.1).collect();
        if let Some(v) = summary::recent_mean(&pts, RECENT_EVALS) {
            out.push((v, values));
        }
    }
    Ok(out)
}

/// Each run's final-checkpoint `evaluate` (`eval.parquet`): success of its planned episodes
/// (`planned`) or its unplanned ones, and the episodes.
fn final_evals(group: &[&Metrics], planned: bool) -> Result<Vec<(f64, u64)>> {
    let mut out = Vec::new();
    for m in group {
        let path = m.run.file("eval.parquet");
        if path.is_file() {
            let df = tables::read(&path, tables::EVAL)?;
            if let Some(&(_, n, rate, _)) =
                summary::eval_by_planner(&df, &path)?.iter().find(|r| r.0 == planned)
            {
                out.push((rate, n));
            }
        }
    }
    Ok(out)
}

/// "to 400k env steps" (or a range over seeds).
fn trained_to(group: &[&Metrics]) -> Result<String> {
    Ok(match reached_range(group.iter().copied())? {
        None => "no env steps recorded".to_string(),
        Some((lo, hi)) if hi - lo < 0.5 => format!("to {} env steps", steps(hi)),
        Some((lo, hi)) => format!("to {}–{} env steps", steps(lo), steps(hi)),
    })
}

fn answer_rows(
    by_exp: &BTreeMap<String, Vec<Run>>,
    metrics: &BTreeMap<String, Vec<Metrics>>,
    checkpoints: &CheckpointIndex,
) -> Result<Vec<answer::Row>> {
    let group =
        |name: &str| -> Vec<&Metrics> { metrics.get(name).map(|v| v.iter().collect()).unwrap_or_default() };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
    let mut rows = Vec::new();
    for e in paper::EXPERIMENTS {
        let (mut ours, verdict) = match e.claim {
            paper::Claim::BeatsHer => {
                let (planner, her) = (group(e.name), group(&format!("{}-her", e.name)));
                let (p, h) =
                    (seed_stats(&planner, "success_rate", false)?, seed_stats(&her, "success_rate", false)?);
                let (pf, hf) = (final_evals(&planner, true)?, final_evals(&her, false)?);
                let values =
                    |v: &[(f64, Vec<f64>)]| -> (Vec<f64>, Vec<Vec<f64>>) { v.iter().cloned().unzip() };
                let ((pv, pw), (hv, hw)) = (values(&p), values(&h));
                let both_final =
                    !pf.is_empty() && pf.len() == planner.len() && hf.len() == her.len() && !hf.is_empty();
                let mean_of = |v: &[(f64, u64)]| summary::mean(&v.iter().map(|x| x.0).collect::<Vec<_>>());
                let final_eval = both_final.then(|| (mean_of(&pf), mean_of(&hf)));
                let mut text = String::new();
                if !pv.is_empty() {
                    let _ = write!(text, "planner {}", answer::spread(&pv, &pw, &mut rng));
                    if !hv.is_empty() {
                        let _ = write!(text, ", HER alone {}", answer::spread(&hv, &hw, &mut rng));
                    }
                    let _ = write!(
                        text,
                        ": mean of each seed's last {RECENT_EVALS} trainer evaluations, {}",
                        trained_to(&planner.iter().chain(&her).copied().collect::<Vec<_>>())?
                    );
                    if let Some((a, b)) = final_eval {
                        let n: u64 = pf.iter().chain(&hf).map(|x| x.1).min().unwrap_or(0);
                        let _ = write!(
                            text,
                            "; final `evaluate` {a:.2} against {b:.2} (≥ {n} episodes per seed)"
                        );
                    }
                }
                (text, answer::beats_her(&pv, &hv, final_eval))
            }
            paper::Claim::Table1(row) => {
                let runs = checkpoints.runs.get(e.name).map(Vec::as_slice).unwrap_or(&[]);
                let chosen: Vec<Vec<(f64, f64, u64)>> =
                    runs.iter().map(|(_, s)| chosen_test_pair(s)).collect();
                let (mut at, mut cells) = (Vec::new(), Vec::new());
                for &mark in &paper::LARGE_ANTMAZE_MARKS {
                    let evals: Vec<(f64, u64)> = chosen
                        .iter()
                        .filter_map(|c| c.iter().find(|p| (p.0 - mark).abs() < 0.5).map(|p| (p.1, p.2)))
                        .collect();
                    if evals.is_empty() {
                        continue;
                    }
                    let rates: Vec<f64> = evals.iter().map(|e| e.0).collect();
                    // Each seed's episodes as 0/1 outcomes, for the interval within seeds.
                    let episodes: Vec<Vec<f64>> = evals
                        .iter()
                        .map(|&(r, n)| {
                            let hits = (r * n as f64).round() as u64;
                            (0..n).map(|i| if i < hits { 1.0 } else { 0.0 }).collect()
                        })
                        .collect();
                    at.push((mark, summary::mean(&rates), rates.len()));
                    cells.push(format!("{} {}", steps(mark), answer::spread(&rates, &episodes, &mut rng)));
                }
                let text = if cells.is_empty() {
                    String::new()
                } else {
                    format!("test pair ×20, rule chosen on validation: {}", cells.join("; "))
                };
                let paper_row: Vec<(f64, f64)> =
                    paper::LARGE_ANTMAZE_MARKS.iter().copied().zip(paper::LARGE_ANTMAZE[row].1).collect();
                (text, answer::table1(&at, &paper_row))
            }
            paper::Claim::MapBeatsNetwork { map, network, lower, first } => {
                let planner = group(e.name);
                let (m, n) = (seed_stats(&planner, map, first)?, seed_stats(&planner, network, first)?);
                let pairs: Vec<(f64, f64)> = m.iter().zip(&n).map(|(a, b)| (a.0, b.0)).collect();
                let text = if pairs.is_empty() {
                    String::new()
                } else {
                    let (a, b): (Vec<f64>, Vec<f64>) = pairs.iter().copied().unzip();
                    format!(
                        "`{map}` {:.2} against the network's `{network}` {:.2}: mean of each seed's {} {RECENT_EVALS} evaluations, {} seed{} {}",
                        summary::mean(&a),
                        summary::mean(&b),
                        if first { "first" } else { "last" },
                        pairs.len(),
                        if pairs.len() == 1 { "" } else { "s" },
                        trained_to(&planner)?
                    )
                };
                (text, answer::map_beats_network(&pairs, lower))
            }
            paper::Claim::Figure => {
                let present = match e.name {
                    "map" => by_exp.values().flatten().any(|r| !r.map_dirs().is_empty()),
                    "antmaze" => by_exp.get("antmaze").is_some_and(|runs| {
                        runs.iter().any(|r| r.file("ablation-heatmap.parquet").is_file())
                    }),
                    name => by_exp.contains_key(name),
                };
                (String::new(), if present { answer::Verdict::Figure } else { answer::Verdict::NotRun })
            }
        };
        if ours.is_empty() {
            ours =
                if verdict == answer::Verdict::Figure { "shown in its section".into() } else { "—".into() };
        }
        let paper_text = match e.claim {
            paper::Claim::Table1(row) => {
                let v: Vec<String> = paper::LARGE_ANTMAZE[row].1.iter().map(|v| format!("{v:.2}")).collect();
                format!("{} at 0.5M, 0.75M, …, 2M", v.join(", "))
            }
            _ => e.claim_text.to_string(),
        };
        rows.push(answer::Row { experiment: e.label.to_string(), paper: paper_text, ours, verdict });
    }
    Ok(rows)
}

/// Where the seeds of one experiment came from: a warning for each experiment whose seeds were
/// trained by different revisions or with different configs (beyond the seed), and the runs
/// whose config records no revision (trained before provenance was written).
fn provenance(w: &mut Writer, by_exp: &BTreeMap<String, Vec<Run>>) {
    w.section("Provenance of the runs");
    let mut warnings = Vec::new();
    let mut unrecorded = Vec::new();
    for (name, runs) in by_exp {
        let revisions: std::collections::BTreeSet<&str> =
            runs.iter().filter_map(|r| r.config.revision.as_deref()).collect();
        let missing: Vec<String> =
            runs.iter().filter(|r| r.config.revision.is_none()).map(|r| r.seed_label()).collect();
        if !missing.is_empty() {
            unrecorded.push(format!("`{name}` (seeds {})", missing.join(", ")));
        }
        if revisions.len() > 1 {
            let list: Vec<String> =
                revisions.iter().map(|r| format!("`{}`", &r[..r.len().min(12)])).collect();
            warnings.push(format!(
                "`{name}`: its seeds were trained by {} revisions: {}",
                list.len(),
                list.join(", ")
            ));
        }
        if let Some((first, rest)) = runs.split_first() {
            for r in rest {
                let keys = runs::differing_keys(&first.config.settings, &r.config.settings);
                if !keys.is_empty() {
                    let keys: Vec<String> = keys.iter().map(|k| format!("`{k}`")).collect();
                    warnings.push(format!(
                        "`{name}`: seed {} differs from seed {} in {}",
                        r.seed_label(),
                        first.seed_label(),
                        keys.join(", ")
                    ));
                }
            }
        }
    }
    if warnings.is_empty() {
        w.para(
            "Every experiment's seeds share one config (beyond the seed) and, where recorded, one revision.",
        );
    } else {
        w.para(&format!("**Warning:** {}.", warnings.join("; ")));
    }
    if !unrecorded.is_empty() {
        w.para(&format!(
            "No revision recorded (trained before tables and configs carried their provenance): {}.",
            unrecorded.join(", ")
        ));
    }
}

fn success_curves(w: &mut Writer, metrics: &BTreeMap<String, Vec<Metrics>>) -> Result<()> {
    w.section("Success rate vs env steps (planner vs HER)");
    w.para(&format!("Test-mode success rate (`success_rate`, phase eval) of the planner runs `<exp>` and the HER-alone runs `<exp>-her`; where the planner run also logs `success_rate_no_planner`, the same agent evaluated without its planner is drawn too. Every method of a figure is summarised by one statistic, the mean of each seed's last {RECENT_EVALS} evaluations, and by the final-checkpoint `evaluate` where its runs have one. Experiments without runs are listed under \"Missing inputs\"."));
    let mut names: Vec<String> = CURVES.iter().map(|s| s.to_string()).collect();
    for name in metrics.keys() {
        let base = name.trim_end_matches("-her").to_string();
        if !names.contains(&base) && !SPECIAL.contains(&base.as_str()) {
            names.push(base);
        }
    }
    for name in names {
        let her = format!("{name}-her");
        let planner: Vec<&Metrics> = metrics.get(&name).map(|v| v.iter().collect()).unwrap_or_default();
        let baseline: Vec<&Metrics> = metrics.get(&her).map(|v| v.iter().collect()).unwrap_or_default();
        let mut lines = Vec::new();
        if let Some(b) = metric_band(&planner, "success_rate")? {
            lines.push(Line { label: format!("{name} (planner)"), band: b });
        } else {
            w.missing_quietly(
                &format!("`{}/{name}/seed-*/metrics.parquet` (success_rate, eval)", w.root),
                &w.reproduce(&name),
            );
        }
        if let Some(b) = metric_band(&planner, "success_rate_no_planner")? {
            lines.push(Line { label: format!("{name} (same agent, no planner)"), band: b });
        }
        if has_her_twin(&name) {
            if let Some(b) = metric_band(&baseline, "success_rate")? {
                lines.push(Line { label: format!("{her} (HER alone)"), band: b });
            } else {
                w.missing_quietly(
                    &format!("`{}/{her}/seed-*/metrics.parquet` (HER baseline)", w.root),
                    &format!(
                        "{} (the `{name}` config with `--set planner.enabled=false`)",
                        w.reproduce(&her)
                    ),
                );
            }
        }
        if lines.is_empty() {
            continue;
        }
        let _ = write!(w.md, "### {name}\n\n");
        let file = format!("success-{name}.png");
        let axes = Axes {
            title: format!("{name}: success rate"),
            x: "env steps".into(),
            y: "success rate".into(),
            y_range: Some((0.0, 1.0)),
        };
        let path = w.file(&file);
        plot::line_chart(&path, &axes, &lines)?;
        let mut caption = Vec::new();
        for (label, group) in [(name.as_str(), &planner), (her.as_str(), &baseline)] {
            if !group.is_empty() {
                caption.push(format!(
                    "`{label}`: {}; {}.",
                    budget(group)?,
                    seeds(&group.iter().map(|m| &m.run).collect::<Vec<_>>())
                ));
            }
        }
        for (label, group, metric) in [
            (name.clone(), &planner, "success_rate"),
            (format!("{name} (same agent, no planner)"), &planner, "success_rate_no_planner"),
            (her.clone(), &baseline, "success_rate"),
        ] {
            if let Some(line) = per_seed(&label, group, metric)? {
                caption.push(line);
            }
        }
        for (label, group) in [(name.as_str(), &planner), (her.as_str(), &baseline)] {
            caption.extend(fixed_stream_note(label, group));
        }
        caption.push(band_note(&lines));
        if let Some(stats) = final_stats(&name, &planner, &baseline)? {
            caption.push(stats);
        }
        caption.extend(final_eval_line(&name, &planner, &baseline)?);
        if let Some(r) = paper::reference(&name) {
            caption.push(r.to_string());
        }
        w.figure(&file, &format!("success rate of {name}"), &caption);
        w.csv(&format!("success-{name}.csv"), &curves_csv(&lines))?;
    }
    Ok(())
}

fn large_antmaze(
    w: &mut Writer,
    metrics: &BTreeMap<String, Vec<Metrics>>,
    checkpoints: &CheckpointIndex,
) -> Result<()> {
    w.section("Large AntMaze: success at 0.5M–2M env steps (paper Table 1)");
    w.para("Ours: the mean over seeds of the trainer's own last evaluation at or before each mark (a few test-pair episodes with the config's planner rule; — where no seed trained that far; `(k/n)` where only k of n seeds did). A `test pair ×20` row is the 20-episode evaluation at the mark's own checkpoint with the rule chosen on validation (the ✓ rows of the next section), over the seeds evaluated there. Paper rows are Table 1 of the paper.");
    let marks = paper::LARGE_ANTMAZE_MARKS;
    let mut header = vec!["".to_string()];
    header.extend(marks.iter().map(|m| format!("{}M", m / 1e6)));
    let mut t = TextTable::new(header);
    let mut any = false;
    let names: Vec<&str> = metrics.keys().map(String::as_str).collect();
    for (label, name) in large_antmaze_rows(&names) {
        let group: Vec<&Metrics> = metrics.get(&name).map(|v| v.iter().collect()).unwrap_or_default();
        if group.is_empty() {
            w.missing(&format!("`{}/{name}/seed-*/metrics.parquet`", w.root), &w.reproduce(&name));
            continue;
        }
        any = true;
        let mut row =
            vec![format!("{label} (`{name}`, {})", seeds(&group.iter().map(|m| &m.run).collect::<Vec<_>>()))];
        let mut per_seed = Vec::new();
        for m in &group {
            let pts = summary::metric_points(&m.df, &m.path, "eval", "success_rate")?;
            per_seed.push((pts, summary::max_env_steps(&m.df)?.unwrap_or(0.0)));
        }
        // The mean over seeds, with `(k/n)` where only k of the n seeds have a value.
        let cell = |vals: Vec<f64>, n: usize| match vals.len() {
            0 => "—".to_string(),
            k if k < n => format!("{:.2} ({k}/{n})", summary::mean(&vals)),
            _ => format!("{:.2}", summary::mean(&vals)),
        };
        for &mark in &marks {
            let vals =
                per_seed.iter().filter_map(|(p, reached)| summary::value_at(p, *reached, mark)).collect();
            row.push(cell(vals, group.len()));
        }
        t.push(row);
        let runs = checkpoints.runs.get(&name).map(Vec::as_slice).unwrap_or(&[]);
        let chosen: Vec<_> = runs.iter().map(|(_, scores)| chosen_test_pair(scores)).collect();
        if chosen.iter().any(|c| !c.is_empty()) {
            let mut row = vec![format!("{label}, test pair ×20, rule chosen on validation (`{name}`)")];
            for &mark in &marks {
                // A checkpoint at the mark itself: these evaluations are not carried forward.
                let vals = chosen
                    .iter()
                    .filter_map(|c| c.iter().find(|p| (p.0 - mark).abs() < 0.5).map(|p| p.1))
                    .collect();
                row.push(cell(vals, runs.len()));
            }
            t.push(row);
        }
        let _ = writeln!(w.md, "`{name}`: {}  ", budget(&group)?);
    }
    for (label, values) in paper::LARGE_ANTMAZE {
        let mut row = vec![format!("Paper: {label}")];
        row.extend(values.iter().map(|v| num(Some(*v), 2)));
        t.push(row);
    }
    w.md.push('\n');
    w.md.push_str(&t.to_markdown());
    w.md.push('\n');
    if any {
        w.csv("large-antmaze.csv", &t)?;
    }
    Ok(())
}

/// Table 1's hierarchical baselines as this repo trains them: label and experiment.
const TABLE1_BASELINES: [(&str, &str); 3] = [
    ("This repo, HIRO sparse", "antmaze-large-hiro"),
    ("This repo, HIRO dense", "antmaze-large-hiro-dense"),
    ("This repo, HAC sparse", "antmaze-large-hac"),
];

/// The Large AntMaze table's rows of ours: the sparse and dense experiments, each followed by
/// its setting variants among the experiments run (a dense run is not a sparse variant, nor is
/// a baseline or its variants), then the HIRO and HAC baselines.
fn large_antmaze_rows(names: &[&str]) -> Vec<(String, String)> {
    const DENSE: &str = "antmaze-large-dense";
    let baseline = |name: &str| TABLE1_BASELINES.iter().any(|(_, b)| is_variant_of(name, b));
    let mut rows = Vec::new();
    for (label, base) in [("This repo, sparse", "antmaze-large"), ("This repo, dense", DENSE)] {
        rows.push((label.to_string(), base.to_string()));
        for &name in names {
            let variant =
                name != base && is_variant_of(name, base) && !name.ends_with("-her") && !baseline(name);
            if variant && (base == DENSE || !is_variant_of(name, DENSE)) {
                rows.push((format!("{label}, variant"), name.to_string()));
            }
        }
    }
    rows.extend(TABLE1_BASELINES.iter().map(|(l, n)| (l.to_string(), n.to_string())));
    rows
}

/// A checkpoint evaluation's file name `eval-<kind>-<E><rule>.parquet` split into the checkpoint
/// episode E and the rule suffix (`""` for the config's rule, `-off`, `-tau24-stall20`, ...):
/// how tables written before evaluations recorded their settings are placed.
fn checkpoint_eval(name: &str, kind: &str) -> Option<(u64, String)> {
    let rest = name.strip_prefix("eval-")?.strip_prefix(kind)?.strip_prefix('-')?.strip_suffix(".parquet")?;
    let digits = rest.find(|c: char| !c.is_ascii_digit()).unwrap_or(rest.len());
    let episode = rest[..digits].parse().ok()?;
    Some((episode, rest[digits..].to_string()))
}

/// Which pairs a checkpoint evaluation scored.
#[derive(Clone, Copy, Debug, PartialEq)]
enum EvalKind {
    /// Far pairs of the validation draw (pairs seed 1), where rules are chosen.
    Validation,
    /// The env's test setting (its fixed pair).
    TestPair,
    /// Far pairs of the test draw (pairs seed 2).
    FarTest,
}

/// Where a checkpoint evaluation belongs: its checkpoint episode, pairs and rule (the
/// `--set` overrides it ran with, `""` for the config's own rule), and whether they were read
/// from its file name because the table predates recorded settings.
#[derive(Clone, Debug, PartialEq)]
struct EvalSettings {
    episode: u64,
    kind: EvalKind,
    rule: String,
    from_name: bool,
}

/// The `--set` overrides an `evaluate` table records (`overrides`), but the thread count, which
/// shapes no result.
fn overrides(meta: &landmark_core::table::TableMeta) -> Vec<&str> {
    meta.get("overrides")
        .unwrap_or("")
        .split_whitespace()
        .filter(|o| !o.starts_with("train.threads="))
        .collect()
}

/// An `evaluate` table's [`EvalSettings`] from its metadata (`checkpoint_episode`, `pairs`,
/// `pairs_seed`, `overrides`), else from its file name; `None` for a table that is not a
/// checkpoint evaluation of these kinds (e.g. random pairs, the final `eval.parquet`).
fn eval_settings(file: &str, meta: &landmark_core::table::TableMeta) -> Option<EvalSettings> {
    if let (Some(episode), Some(pairs)) = (meta.get("checkpoint_episode"), meta.get("pairs")) {
        let kind = match (pairs, meta.get("pairs_seed")) {
            ("test setting", _) => EvalKind::TestPair,
            (p, Some("1")) if p.starts_with("far:") => EvalKind::Validation,
            (p, Some("2")) if p.starts_with("far:") => EvalKind::FarTest,
            _ => return None,
        };
        let rule: Vec<&str> =
            overrides(meta).into_iter().map(|o| o.strip_prefix("planner.").unwrap_or(o)).collect();
        return Some(EvalSettings {
            episode: episode.parse().ok()?,
            kind,
            rule: rule.join(" "),
            from_name: false,
        });
    }
    [
        ("far50-validation", EvalKind::Validation),
        ("test20", EvalKind::TestPair),
        ("far50-test", EvalKind::FarTest),
    ]
    .into_iter()
    .find_map(|(k, kind)| {
        checkpoint_eval(file, k).map(|(episode, tag)| EvalSettings {
            episode,
            kind,
            rule: tag.trim_start_matches('-').to_string(),
            from_name: true,
        })
    })
}

/// The three evaluations of one rule at one checkpoint, each `(success, episodes)`.
#[derive(Default)]
struct RuleScores {
    trained: Option<f64>,
    validation: Option<(f64, u64)>,
    test_pair: Option<(f64, u64)>,
    far_test: Option<(f64, u64)>,
}

/// The rules chosen at one checkpoint from its `(rule, scores)`: the planner rules scored on the
/// test with the best validation success (all where tied), and `true`; where none of them was
/// validated there, `carried` (the last validated checkpoint's choice) and `false`. Planner off
/// and rules never scored on the test are not candidates.
fn chosen_rules(at: &[(&String, &RuleScores)], carried: &[String]) -> (Vec<String>, bool) {
    let tested: Vec<&(&String, &RuleScores)> =
        at.iter().filter(|(rule, s)| *rule != "off" && s.test_pair.is_some()).collect();
    match tested.iter().filter_map(|(_, s)| s.validation.map(|v| v.0)).reduce(f64::max) {
        Some(best) => (
            tested
                .iter()
                .filter(|(_, s)| s.validation.is_some_and(|v| v.0 == best))
                .map(|(r, _)| (*r).clone())
                .collect(),
            true,
        ),
        None => (carried.iter().filter(|r| tested.iter().any(|(t, _)| t == r)).cloned().collect(), false),
    }
}

/// One run's checkpoint evaluations by `(E, rule)`.
type CheckpointScores = BTreeMap<(u64, String), RuleScores>;

/// Per Large AntMaze experiment, each run with its [`CheckpointScores`]: read once, for the
/// Table 1 comparison and the per-checkpoint table; and how many of the tables predate
/// recorded settings (placed by their file names).
struct CheckpointIndex<'a> {
    runs: BTreeMap<String, Vec<(&'a Run, CheckpointScores)>>,
    by_name: usize,
}

fn checkpoint_index(by_exp: &BTreeMap<String, Vec<Run>>) -> Result<CheckpointIndex<'_>> {
    let mut index = CheckpointIndex { runs: BTreeMap::new(), by_name: 0 };
    for (name, runs) in by_exp.iter().filter(|(n, _)| is_variant_of(n, "antmaze-large")) {
        let mut scored = Vec::new();
        for run in runs {
            let (scores, by_name) = checkpoint_scores(run)?;
            index.by_name += by_name;
            scored.push((run, scores));
        }
        index.runs.insert(name.clone(), scored);
    }
    Ok(index)
}

/// A run's checkpoint evaluations by `(E, rule)` ([`eval_settings`]); planner-off rows of every
/// table count as the rule `off`. Also how many tables were placed by their file names.
fn checkpoint_scores(run: &Run) -> Result<(CheckpointScores, usize)> {
    let mut scores = CheckpointScores::new();
    let mut by_name = 0;
    for (file, path) in eval_tables(run) {
        let meta = landmark_core::table::read_meta(&path)?;
        let Some(settings) = eval_settings(&file, &meta) else {
            continue;
        };
        by_name += usize::from(settings.from_name);
        let df = tables::read(&path, tables::EVAL)?;
        let trained = summary::column_max(&df, "trained_env_steps")?;
        for (planner, episodes, rate, _) in summary::eval_by_planner(&df, &path)? {
            // Planner-off rows of every rule's table are the same agent alone.
            let rule =
                if !planner || settings.rule == "off" { "off".to_string() } else { settings.rule.clone() };
            let entry = scores.entry((settings.episode, rule)).or_default();
            entry.trained = entry.trained.or(trained);
            let slot = match settings.kind {
                EvalKind::Validation => &mut entry.validation,
                EvalKind::TestPair => &mut entry.test_pair,
                EvalKind::FarTest => &mut entry.far_test,
            };
            slot.get_or_insert((rate, episodes));
        }
    }
    Ok((scores, by_name))
}

/// The rules of checkpoint `episode` with their scores.
fn rules_at(scores: &CheckpointScores, episode: u64) -> Vec<(&String, &RuleScores)> {
    scores.iter().filter(|(k, _)| k.0 == episode).map(|(k, v)| (&k.1, v)).collect()
}

/// Per checkpoint, in order, the rules chosen there ([`chosen_rules`]) and whether they were
/// validated there (else carried from the last validated checkpoint).
fn checkpoint_choices(scores: &CheckpointScores) -> Vec<(u64, Vec<String>, bool)> {
    let episodes: std::collections::BTreeSet<u64> = scores.keys().map(|k| k.0).collect();
    let mut carried: Vec<String> = Vec::new();
    let mut out = Vec::new();
    for episode in episodes {
        let (chosen, validated) = chosen_rules(&rules_at(scores, episode), &carried);
        if validated {
            carried = chosen.clone();
        }
        out.push((episode, chosen, validated));
    }
    out
}

/// Per checkpoint with a chosen rule, `(trained env steps, test-pair success, episodes)`: the
/// mean over the chosen rules (more than one only where validation tied).
fn chosen_test_pair(scores: &CheckpointScores) -> Vec<(f64, f64, u64)> {
    let mut out = Vec::new();
    for (episode, chosen, _) in checkpoint_choices(scores) {
        let picked: Vec<&RuleScores> =
            chosen.iter().filter_map(|r| scores.get(&(episode, r.clone()))).collect();
        let tests: Vec<(f64, u64)> = picked.iter().filter_map(|s| s.test_pair).collect();
        if let (Some(trained), false) = (picked.iter().find_map(|s| s.trained), tests.is_empty()) {
            let rates: Vec<f64> = tests.iter().map(|t| t.0).collect();
            out.push((trained, summary::mean(&rates), tests[0].1));
        }
    }
    out
}

/// Large AntMaze's checkpoint evaluations side by side: per run, checkpoint and rule, success on
/// the validation far pairs (where the rule is chosen), the test pair and the far test pairs.
/// The row with the best validation success among the planner's rules is marked as the chosen one.
fn large_antmaze_checkpoints(w: &mut Writer, checkpoints: &CheckpointIndex) -> Result<()> {
    w.section("Large AntMaze: rules chosen on validation, scored on the test pair at each checkpoint");
    w.para("Per checkpoint E (`eval-<kind>-E<rule>.parquet`, 5 maps built afresh from the checkpoint's replay): success on 50 far validation pairs (`--pairs far:50 --pairs-seed 1`), where the rule is chosen; then, once, on the env's test pair (20 episodes) and on 50 far test pairs (`--pairs-seed 2`). `config` is the config's rule (τ and stall from `config.toml`), `off` the same agent without the planner. ✓ marks the planner rule with the best validation success among those scored on the test (all of them where tied); its test figures are the ones to quote. At a checkpoint without its own validation, `✓ (carried)` marks the rule chosen at the last validated one. A table's checkpoint, pairs and rule (its `--set` overrides, `planner.` dropped) come from its metadata.");
    if checkpoints.by_name > 0 {
        w.para(&format!(
            "{} of these tables predate evaluations recording their settings: for those the checkpoint, pairs and rule are read from the file name (`eval-far50-validation-E<rule>`, `eval-test20-E<rule>`, `eval-far50-test-E<rule>`), the rule as its name's suffix.",
            checkpoints.by_name
        ));
    }
    let mut t = TextTable::new([
        "experiment",
        "seed",
        "checkpoint",
        "trained env steps",
        "rule",
        "validation far pairs",
        "test pair",
        "far test pairs",
    ]);
    let cell = |v: Option<(f64, u64)>| v.map_or("—".to_string(), |(r, n)| format!("{r:.2} of {n}"));
    for (name, runs) in &checkpoints.runs {
        for (run, scores) in runs {
            for (episode, chosen, validated) in checkpoint_choices(scores) {
                let mark = if validated { " ✓" } else { " ✓ (carried)" };
                for (rule, s) in rules_at(scores, episode) {
                    let chosen = chosen.contains(rule);
                    let label = match rule.as_str() {
                        "" => "config".to_string(),
                        r => r.to_string(),
                    };
                    t.push([
                        name.clone(),
                        run.seed_label(),
                        episode.to_string(),
                        s.trained.map_or("—".to_string(), steps),
                        if chosen { format!("{label}{mark}") } else { label },
                        cell(s.validation),
                        cell(s.test_pair),
                        cell(s.far_test),
                    ]);
                }
            }
        }
    }
    if t.rows.is_empty() {
        w.para("No Large AntMaze run has checkpoint evaluations yet (BENCHMARKS.md gives the commands).");
        return Ok(());
    }
    w.table("large-antmaze-checkpoints.csv", &t)
}

fn multi_level(w: &mut Writer, runs: &[Run]) -> Result<()> {
    w.section("Multi-level AntMaze: success and steps per difficulty level (paper Fig. 5)");
    let mut rows: Vec<(Run, summary::LevelRow)> = Vec::new();
    for run in runs {
        let path = run.file("eval.parquet");
        if path.is_file() {
            let df = tables::read(&path, tables::EVAL)?;
            rows.extend(summary::levels(&df, &path)?.into_iter().map(|r| (run.clone(), r)));
        }
    }
    if rows.is_empty() {
        w.missing(
            &format!("`{}/antmaze-levels/seed-*/eval.parquet` with a `level` column filled", w.root),
            &w.reproduce("antmaze-levels"),
        );
        return Ok(());
    }
    let mut full = TextTable::new([
        "seed",
        "trained_env_steps",
        "planner",
        "level",
        "episodes",
        "success_rate",
        "mean_steps",
    ]);
    for (run, r) in &rows {
        full.push([
            run.seed_label(),
            r.trained_env_steps.to_string(),
            r.planner.to_string(),
            r.level.to_string(),
            r.episodes.to_string(),
            format!("{:.4}", r.success_rate),
            format!("{:.2}", r.mean_steps),
        ]);
    }
    // Per seed, its latest evaluated model; then level curves across seeds.
    let mut latest: BTreeMap<String, u64> = BTreeMap::new();
    for (run, r) in &rows {
        let e = latest.entry(run.dir.display().to_string()).or_default();
        *e = (*e).max(r.trained_env_steps);
    }
    let mut md = TextTable::new(["planner", "level", "seeds", "episodes", "success rate", "mean steps"]);
    let (mut success_lines, mut steps_lines) = (Vec::new(), Vec::new());
    for planner in [true, false] {
        let mut per_seed_s: Vec<Vec<(f64, f64)>> = Vec::new();
        let mut per_seed_t: Vec<Vec<(f64, f64)>> = Vec::new();
        for run in runs {
            let key = run.dir.display().to_string();
            let mine: Vec<&summary::LevelRow> = rows
                .iter()
                .filter(|(r, l)| {
                    r.dir == run.dir && l.planner == planner && Some(&l.trained_env_steps) == latest.get(&key)
                })
                .map(|(_, l)| l)
                .collect();
            if !mine.is_empty() {
                per_seed_s.push(mine.iter().map(|l| (l.level as f64, l.success_rate)).collect());
                per_seed_t.push(mine.iter().map(|l| (l.level as f64, l.mean_steps)).collect());
            }
        }
        if per_seed_s.is_empty() {
            continue;
        }
        let label = if planner { "planner" } else { "no planner" };
        let s = summary::band_by_index(&per_seed_s, RESAMPLES, BOOTSTRAP_SEED);
        let t = summary::band_by_index(&per_seed_t, RESAMPLES, BOOTSTRAP_SEED);
        for i in 0..s.x.len() {
            let episodes: u64 = rows
                .iter()
                .filter(|(r, l)| {
                    l.planner == planner
                        && l.level as f64 == s.x[i]
                        && Some(&l.trained_env_steps) == latest.get(&r.dir.display().to_string())
                })
                .map(|(_, l)| l.episodes)
                .sum();
            md.push([
                label.to_string(),
                format!("{:.0}", s.x[i]),
                s.n[i].to_string(),
                episodes.to_string(),
                format!("{:.2}", s.mean[i]),
                format!("{:.1}", t.mean[i]),
            ]);
        }
        success_lines.push(Line { label: label.into(), band: s });
        steps_lines.push(Line { label: label.into(), band: t });
    }
    let trained: Vec<String> = latest.values().map(|v| steps(*v as f64)).collect();
    let run_refs: Vec<&Run> = runs.iter().collect();
    let caption = vec![
        format!(
            "Evaluated models at {} env steps (latest per seed); {}.",
            trained.join(", "),
            seeds(&run_refs)
        ),
        paper::reference("antmaze-levels").unwrap_or_default().to_string(),
    ];
    let level_axes = |title: &str, y: &str, range| Axes {
        title: title.into(),
        x: "level".into(),
        y: y.into(),
        y_range: range,
    };
    let path = w.file("levels-success.png");
    plot::line_chart(
        &path,
        &level_axes("AntMaze: success rate per level", "success rate", Some((0.0, 1.0))),
        &success_lines,
    )?;
    w.figure("levels-success.png", "success per level", &caption);
    let path = w.file("levels-steps.png");
    plot::line_chart(&path, &level_axes("AntMaze: mean steps per level", "steps", None), &steps_lines)?;
    w.figure("levels-steps.png", "steps per level", &caption);
    w.md.push_str(&md.to_markdown());
    w.md.push('\n');
    w.csv("levels.csv", &full)?;
    Ok(())
}

/// The ablation tables of the runs whose file name `wanted` accepts, stacked, with the runs they
/// came from (for the caption); `None` when no run has one. Shards are left out: the unsharded
/// table they merge into holds their rows.
fn load_ablation<'r>(
    runs: &'r [Run],
    wanted: &dyn Fn(&str) -> bool,
) -> Result<Option<(DataFrame, PathBuf, Vec<&'r Run>)>> {
    let cols: Vec<&str> = tables::ABLATION.iter().map(|c| c.0).collect();
    let mut df: Option<DataFrame> = None;
    let mut used = Vec::new();
    let mut first = None;
    for run in runs {
        let entries = std::fs::read_dir(&run.dir).map_err(|e| Error::io(&run.dir, e))?;
        let mut names: Vec<String> = entries
            .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().to_string()))
            .filter(|n| n.ends_with(".parquet") && landmark_core::table::shard_of(n).is_none() && wanted(n))
            .collect();
        names.sort();
        for name in &names {
            let path = run.file(name);
            let table =
                tables::read(&path, tables::ABLATION)?.select(cols.clone()).map_err(polars_error(&path))?;
            match df.as_mut() {
                Some(all) => {
                    all.vstack_mut(&table).map_err(polars_error(&path))?;
                }
                None => df = Some(table),
            }
            first.get_or_insert(path);
        }
        if !names.is_empty() {
            used.push(run);
        }
    }
    Ok(df.zip(first).map(|(df, path)| (df, path, used)))
}

/// A success line per sampler over `rows`' key (landmarks or env steps, the x axis), drawn as
/// `file.png` under `title`, with its table (`file.csv`).
fn sampler_figure(
    w: &mut Writer,
    rows: &[summary::SamplerRow],
    key: &str,
    file: &str,
    title: &str,
) -> Result<()> {
    let axes =
        Axes { title: title.into(), x: key.into(), y: "success rate".into(), y_range: Some((0.0, 1.0)) };
    let mut t = TextTable::new(["sampler", key, "rows", "success rate", "mean steps"]);
    let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for r in rows {
        t.push([
            r.sampler.clone(),
            r.key.to_string(),
            r.rows.to_string(),
            format!("{:.3}", r.success_rate),
            format!("{:.1}", r.mean_steps),
        ]);
        match series.iter_mut().find(|(label, _)| *label == r.sampler) {
            Some((_, points)) => points.push((r.key as f64, r.success_rate)),
            None => series.push((r.sampler.clone(), vec![(r.key as f64, r.success_rate)])),
        }
    }
    let lines: Vec<Line> =
        series.into_iter().map(|(label, points)| Line { label, band: Band::points(&points) }).collect();
    plot::line_chart(&w.file(&format!("{file}.png")), &axes, &lines)?;
    w.table(&format!("{file}.csv"), &t)
}

fn fps_vs_uniform(w: &mut Writer, runs: &[Run]) -> Result<()> {
    w.section("FPS vs uniform landmark sampling (paper Fig. 6b)");
    let Some((df, path, used)) = load_ablation(runs, &|n| n == "ablation.parquet")? else {
        w.missing(
            &format!("`{}/antmaze-fps/seed-*/ablation.parquet`", w.root),
            &format!("{} (its `ablate --samplers fps,uniform` step)", w.reproduce("antmaze-fps")),
        );
        return Ok(());
    };
    let rows = summary::sampler_comparison(&df, &path, "n_landmarks")?;
    let map_seeds = f64s_range(&df, "seed")?;
    let caption = vec![
        format!(
            "Mean success over the ablation rows (map seeds {map_seeds}) of {}; no band (rows are not independent seeds of training).",
            seeds(&used)
        ),
        paper::reference("antmaze-fps").unwrap_or_default().to_string(),
    ];
    w.figure("fps-vs-uniform.png", "FPS vs uniform", &caption);
    sampler_figure(w, &rows, "landmarks", "fps-vs-uniform", "FPS vs uniform sampling")
}

/// FPS against uniform landmarks on the AntMaze agent's kept checkpoints
/// (`scripts/checkpoint-sweeps.sh`: `ablation-samplers-<episode>.parquet`).
fn fps_over_checkpoints(w: &mut Writer, runs: &[Run]) -> Result<()> {
    w.section("FPS vs uniform over the AntMaze agent's checkpoints (paper Fig. 6b)");
    let Some((df, path, used)) = load_ablation(runs, &|n| n.starts_with("ablation-samplers-"))? else {
        w.missing(
            &format!("`{}/antmaze/seed-*/ablation-samplers-*.parquet`", w.root),
            &format!("{} (its `scripts/checkpoint-sweeps.sh` step)", w.reproduce("antmaze")),
        );
        return Ok(());
    };
    let rows = summary::sampler_comparison(&df, &path, "trained_env_steps")?;
    let caption = vec![
        format!(
            "Test success of each checkpoint's planner with landmarks from FPS or drawn uniformly (τ {}, landmarks {}, map seeds {}; {}), mean over the ablation rows; no band.",
            f64s_range(&df, "tau")?,
            f64s_range(&df, "n_landmarks")?,
            f64s_range(&df, "seed")?,
            seeds(&used)
        ),
        "The agent was trained with FPS landmarks from random starts; both samplers plan over its checkpoints. The paper instead trains one fixed-start agent per sampler, so its figure also shows what FPS does for exploration (see the fixed-start section above).".to_string(),
        paper::reference("antmaze-fps").unwrap_or_default().to_string(),
    ];
    w.figure("fps-vs-uniform-checkpoints.png", "FPS vs uniform over checkpoints", &caption);
    sampler_figure(
        w,
        &rows,
        "env steps",
        "fps-vs-uniform-checkpoints",
        "AntMaze: FPS vs uniform over training",
    )
}

/// Planner variants of `scripts/rule-ablation.sh`, in table order (the paper's rule first).
const RULE_VARIANTS: &[&str] = &[
    "paper",
    "paper+min_edge",
    "paper+best_incoming",
    "paper+replan_stuck",
    "paper+follow_route",
    "paper+nearest_fallback",
    "ours",
];

/// A run's `evaluate` tables as `(file name, path)`: `eval.parquet` and `eval-<name>.parquet`,
/// but not the rule ablation's `eval-rule-*` (its own section).
fn eval_tables(run: &Run) -> Vec<(String, PathBuf)> {
    std::fs::read_dir(&run.dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| (e.file_name().to_string_lossy().to_string(), e.path()))
        .filter(|(name, _)| {
            name.starts_with("eval") && name.ends_with(".parquet") && !name.starts_with("eval-rule-")
        })
        .collect()
}

/// "pairs far:50 (seed 2), checkpoint 1000, maps 5, tau=24": what an `evaluate` table records
/// of its settings, or a dash where it predates recording them.
fn recorded_settings(meta: &landmark_core::table::TableMeta) -> String {
    let Some(pairs) = meta.get("pairs") else {
        return "— (predates recorded settings)".to_string();
    };
    let mut parts = vec![match meta.get("pairs_seed") {
        Some(seed) => format!("pairs {pairs} (seed {seed})"),
        None => format!("pairs {pairs}"),
    }];
    for (key, label) in [("checkpoint_episode", "checkpoint"), ("maps", "maps")] {
        if let Some(v) = meta.get(key) {
            parts.push(format!("{label} {v}"));
        }
    }
    let set = overrides(meta);
    if !set.is_empty() {
        parts.push(set.join(" "));
    }
    parts.join(", ")
}

/// Every run's `evaluate` tables, a row per table and planner setting: the checkpoint's env
/// steps, episodes and success. These are the larger, fresh-map evaluations (e.g. 20 test
/// episodes over 5 maps, or 50 far pairs) beside the training curves' 5-episode evaluations.
fn evaluations(w: &mut Writer, all: &[Run]) -> Result<()> {
    w.section("Evaluations of trained checkpoints (`evaluate` tables)");
    w.para("Each run's `eval*.parquet` written by `evaluate`, by checkpoint. A table's settings column is what its metadata records (pairs and their seed, checkpoint, maps, `--set` overrides); for tables written before that, the name says what it holds: `eval.parquet` and `eval-test20-E.parquet` the env's test setting (the latter at the checkpoint of episode E), `eval-far50-test[-E].parquet` 50 far pairs of the test draw (`--pairs far:50 --pairs-seed 2`), `eval-far50-validation-E.parquet` those of the validation draw (pairs seed 1, where rules are chosen), and a `-stallW` suffix the rule `planner.stall_steps = W`. The commands are in BENCHMARKS.md. Success is over the table's episodes (its uncertainty is binomial), not over seeds.");
    let mut t = TextTable::new([
        "experiment",
        "seed",
        "table",
        "trained env steps",
        "settings (from the table's metadata)",
        "planner",
        "episodes",
        "success rate",
        "mean steps",
    ]);
    for run in all {
        let mut tables_of_run = Vec::new();
        for (name, path) in eval_tables(run) {
            let df = tables::read(&path, tables::EVAL)?;
            let trained = summary::column_max(&df, "trained_env_steps")?;
            let described = recorded_settings(&landmark_core::table::read_meta(&path)?);
            tables_of_run.push((
                trained.unwrap_or(f64::NAN),
                name,
                described,
                summary::eval_by_planner(&df, &path)?,
            ));
        }
        tables_of_run.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
        for (trained, name, described, settings) in tables_of_run {
            for (planner, episodes, rate, mean_steps) in settings {
                t.push([
                    run.experiment.clone(),
                    run.seed_label(),
                    format!("`{name}`"),
                    if trained.is_finite() { steps(trained) } else { "—".to_string() },
                    described.clone(),
                    if planner { "on" } else { "off" }.to_string(),
                    episodes.to_string(),
                    format!("{rate:.2}"),
                    format!("{mean_steps:.0}"),
                ]);
            }
        }
    }
    if t.rows.is_empty() {
        w.para("No run has an `evaluate` table yet (`evaluate --run RUN`).");
        return Ok(());
    }
    w.table("evaluations.csv", &t)
}

/// The reference row beside the rules: the planner run's own agent with its planner off, which
/// separates what the planner adds at evaluation from what it changed in training.
const AGENT_ALONE: &str = "agent";

/// Success rate of each run's `eval-rule-<variant>-<split>.parquet` (planned rows, or unplanned
/// ones for `her` and `agent`), the runs that have one.
fn rule_success(runs: &[Run], variant: &str, split: &str) -> Result<Vec<f64>> {
    let mut out = Vec::new();
    for run in runs {
        let path = run.file(&format!("eval-rule-{variant}-{split}.parquet"));
        if !path.exists() {
            continue;
        }
        let df = tables::read(&path, tables::EVAL)?;
        // A table that records its pairs must hold the split its name says (seed 1 validation,
        // 2 test): a table renamed into the wrong split would be a result on the wrong pairs.
        let want = if split == "validation" { "1" } else { "2" };
        if let Some(seed) = landmark_core::table::read_meta(&path)?.get("pairs_seed")
            && seed != want
        {
            return Err(Error::table(
                &path,
                format!("named as the {split} split (pairs seed {want}) but records pairs seed {seed}"),
            ));
        }
        let planned = variant != "her" && variant != AGENT_ALONE;
        if let Some(&(_, _, rate, _)) = summary::eval_by_planner(&df, &path)?.iter().find(|r| r.0 == planned)
        {
            out.push(rate);
        }
    }
    Ok(out)
}

/// "seed 1 at 310k, seeds 2, 3 at 400k" where the runs' `eval-rule-*` tables were evaluated at
/// different training budgets (their checkpoints' env steps), `None` where they share one.
fn rule_budgets(runs: &[Run]) -> Result<Option<String>> {
    let mut at: BTreeMap<u64, Vec<String>> = BTreeMap::new();
    for run in runs {
        let mut trained = None;
        for entry in std::fs::read_dir(&run.dir).into_iter().flatten().flatten() {
            let name = entry.file_name().to_string_lossy().to_string();
            if name.starts_with("eval-rule-") && name.ends_with(".parquet") {
                let df = tables::read(&entry.path(), tables::EVAL)?;
                trained = trained.or(summary::column_max(&df, "trained_env_steps")?);
            }
        }
        if let Some(t) = trained {
            at.entry(t as u64).or_default().push(run.seed_label());
        }
    }
    Ok((at.len() > 1).then(|| {
        at.iter()
            .map(|(t, seeds)| {
                let s = if seeds.len() == 1 { "seed" } else { "seeds" };
                format!("{s} {} at {}", seeds.join(", "), steps(*t as f64))
            })
            .collect::<Vec<_>>()
            .join(", ")
    }))
}

/// The rule ablation on held-out far pairs: per experiment, each planner variant's success on the
/// validation pairs (where the rule is chosen) and on the disjoint test pairs (where it is
/// reported), with intervals over training seeds and the probability of beating HER alone.
fn rule_ablation(w: &mut Writer, by_exp: &BTreeMap<String, Vec<Run>>) -> Result<()> {
    w.section("Planner rules on held-out far pairs");
    w.para("`scripts/rule-ablation.sh RUN...` evaluates each trained run on far start–goal pairs (`evaluate --pairs far:N`): the paper's rule, each addition of ours alone on top of it, all of ours (`ours`), the same agent with its planner off (what the planner adds at evaluation, apart from what it changed in training), and HER alone on the `-her` runs. The rule is chosen among the planner variants by mean validation success (pairs seed 1) and reported on disjoint test pairs (pairs seed 2).");
    let mut any = false;
    for (name, runs) in by_exp.iter().filter(|(n, _)| !n.ends_with("-her")) {
        let her = by_exp.get(&format!("{name}-her")).map(Vec::as_slice).unwrap_or(&[]);
        let baseline = rule_success(her, "her", "test")?;
        let mut rows = Vec::new();
        for variant in RULE_VARIANTS {
            let (val, test) =
                (rule_success(runs, variant, "validation")?, rule_success(runs, variant, "test")?);
            if !val.is_empty() || !test.is_empty() {
                rows.push((*variant, val, test));
            }
        }
        if rows.is_empty() {
            continue;
        }
        any = true;
        let chosen = rows
            .iter()
            .filter(|(_, v, _)| !v.is_empty())
            .fold(None::<(&str, f64)>, |best, (variant, v, _)| {
                let m = summary::mean(v);
                if best.is_none_or(|(_, b)| m > b) { Some((variant, m)) } else { best }
            })
            .map(|(v, _)| v);
        let agent =
            (rule_success(runs, AGENT_ALONE, "validation")?, rule_success(runs, AGENT_ALONE, "test")?);
        if !agent.0.is_empty() || !agent.1.is_empty() {
            rows.push((AGENT_ALONE, agent.0, agent.1));
        }
        let _ = write!(w.md, "### {name}\n\n");
        let mut t = TextTable::new([
            "variant",
            "validation success",
            "test success (mean, 95% CI)",
            "P(> HER alone) on test (95% CI)",
            "seeds",
        ]);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
        for (variant, val, test) in &rows {
            let (lo, hi) = summary::bootstrap_ci(test, RESAMPLES, &mut rng);
            let p = if baseline.is_empty() || test.is_empty() {
                "—".to_string()
            } else {
                let p = summary::probability_of_improvement(test, &baseline);
                let (plo, phi) = summary::bootstrap_pair_ci(
                    test,
                    &baseline,
                    summary::probability_of_improvement,
                    RESAMPLES,
                    &mut rng,
                );
                format!("{p:.2} [{plo:.2}, {phi:.2}]")
            };
            let label = if Some(*variant) == chosen {
                format!("{variant} (chosen)")
            } else if *variant == AGENT_ALONE {
                "same agent, planner off".to_string()
            } else {
                variant.to_string()
            };
            t.push([
                label,
                num((!val.is_empty()).then(|| summary::mean(val)), 2),
                if test.is_empty() {
                    "—".into()
                } else {
                    format!("{:.2} [{lo:.2}, {hi:.2}]", summary::mean(test))
                },
                p,
                test.len().max(val.len()).to_string(),
            ]);
        }
        if !baseline.is_empty() {
            let (lo, hi) = summary::bootstrap_ci(&baseline, RESAMPLES, &mut rng);
            t.push([
                "HER alone".to_string(),
                num(
                    Some(summary::mean(&rule_success(her, "her", "validation")?)).filter(|m| m.is_finite()),
                    2,
                ),
                format!("{:.2} [{lo:.2}, {hi:.2}]", summary::mean(&baseline)),
                "—".to_string(),
                baseline.len().to_string(),
            ]);
        }
        w.md.push_str(&t.to_markdown());
        if let Some(budgets) = rule_budgets(runs)? {
            let _ = write!(
                w.md,
                "\n**The seeds were evaluated at different training budgets:** {budgets}; the rows pool them.\n"
            );
        }
        let _ = write!(
            w.md,
            "\nSuccess per training seed is the share of pairs reached; intervals are 95% percentile bootstrap over seeds ({RESAMPLES} resamples; P(> HER alone) stratified by method, rliable's probability of improvement).\n\n"
        );
        w.csv(&format!("rules-{name}.csv"), &t)?;
    }
    if !any {
        w.missing(
            "`eval-rule-<variant>-<split>.parquet` in any run",
            "`scripts/rule-ablation.sh RUN...` over trained runs and their `-her` runs",
        );
    }
    Ok(())
}

fn f64s_range(df: &DataFrame, column: &str) -> Result<String> {
    let mut v: Vec<f64> = tables::f64s(df, column)?.into_iter().flatten().collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    Ok(v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(", "))
}

/// Where a τ × landmarks sweep is read from and how it is produced.
struct HeatmapSource<'a> {
    /// The experiment whose runs hold it.
    experiment: &'a str,
    /// The table's file name in each run folder.
    table: &'a str,
    /// The step of `make reproduce` that writes it.
    step: &'a str,
}

/// The τ × landmarks sweeps: AntMaze's on its checkpoint near 0.8M steps (the paper's setting),
/// then the 2DReach sweep.
const HEATMAPS: &[HeatmapSource] = &[
    HeatmapSource {
        experiment: "antmaze",
        table: "ablation-heatmap.parquet",
        step: "`scripts/checkpoint-sweeps.sh`",
    },
    HeatmapSource {
        experiment: "reach2d-heatmap",
        table: "ablation.parquet",
        step: "`ablate --taus ... --landmarks ...`",
    },
];

fn heatmap(w: &mut Writer, source: &HeatmapSource, runs: &[Run]) -> Result<()> {
    let name = source.experiment;
    w.section(&format!("τ × landmarks: mean success, {name} (paper Fig. 6a)"));
    let Some((df, path, used)) = load_ablation(runs, &|n| n == source.table)? else {
        w.missing(
            &format!("`{}/{name}/seed-*/{}`", w.root, source.table),
            &format!("{} (its {} step)", w.reproduce(name), source.step),
        );
        return Ok(());
    };
    let grid = summary::tau_landmarks(&df, &path)?;
    let mut header = vec!["τ \\ landmarks".to_string()];
    header.extend(grid.landmarks.iter().map(|n| n.to_string()));
    let mut t = TextTable::new(header);
    for (tau, row) in grid.taus.iter().zip(&grid.cells) {
        let mut cells = vec![format!("{tau}")];
        cells.extend(row.iter().map(|c| num(*c, 2)));
        t.push(cells);
    }
    let file = format!("tau-landmarks-{name}.png");
    plot::heatmap(&w.file(&file), &format!("{name}: mean success by τ and landmarks"), &grid)?;
    let trained = f64s_range(&df, "trained_env_steps")?;
    let caption = vec![
        format!(
            "Mean success rate over map seeds and runs ({}); models trained for {} env steps; τ in steps.",
            seeds(&used),
            if trained.is_empty() { "?".into() } else { trained }
        ),
        paper::reference("reach2d-heatmap").unwrap_or_default().to_string(),
    ];
    w.figure(&file, "tau x landmarks heatmap", &caption);
    w.table(&format!("tau-landmarks-{name}.csv"), &t)
}

fn fourroom(w: &mut Writer, metrics: &[Metrics]) -> Result<()> {
    w.section("FourRoom: mean distance error and max distance (paper Fig. 2b, 2c)");
    let group: Vec<&Metrics> = metrics.iter().collect();
    for (stem, (a, b), y, key) in [
        ("fourroom-mde", ("mde", "mde_network"), "mean distance error", "fourroom-mde"),
        (
            "fourroom-max-distance",
            ("max_distance", "max_distance_network"),
            "max distance",
            "fourroom-max-distance",
        ),
    ] {
        let mut lines = Vec::new();
        for (metric, label) in [(a, "planner (map distances)"), (b, "network alone")] {
            if let Some(band) = metric_band(&group, metric)? {
                lines.push(Line { label: format!("{label}: {metric}"), band });
            }
        }
        if lines.is_empty() {
            w.missing(
                &format!("`{a}` / `{b}` metrics in `{}/fourroom/seed-*/metrics.parquet`", w.root),
                &w.reproduce("fourroom"),
            );
            continue;
        }
        let file = format!("{stem}.png");
        let path = w.file(&file);
        plot::line_chart(
            &path,
            &Axes { title: format!("FourRoom: {y}"), x: "env steps".into(), y: y.into(), y_range: None },
            &lines,
        )?;
        let caption = vec![
            format!("{}; {}.", budget(&group)?, seeds(&group.iter().map(|m| &m.run).collect::<Vec<_>>())),
            band_note(&lines),
            paper::reference(key).unwrap_or_default().to_string(),
        ];
        w.figure(&file, y, &caption);
        w.csv(&format!("{stem}.csv"), &curves_csv(&lines))?;
    }
    Ok(())
}

fn maps(w: &mut Writer, all: &[Run]) -> Result<()> {
    w.section("Landmark maps over the walls (paper Fig. 6c)");
    w.para("Landmarks (red, goal-space xy of `achieved_goal`) and kept edges (blue) of every map folder found: `map/` (final) and `maps/ckpt-N/` (after N training episodes).");
    let mut drawn = 0;
    // Runs without a planner (the HER baselines) build no map.
    for run in all.iter().filter(|r| r.config.planner) {
        let Some((bounds, walls)) = plot::env_walls(&run.config.env, run.config.settings.get("env_config"))?
        else {
            continue;
        };
        let dirs = run.map_dirs();
        if dirs.is_empty() {
            w.missing(
                &format!(
                    "map of `{}` (`{}/map/landmarks.parquet`, `edges.parquet`)",
                    run.experiment,
                    run.dir.display()
                ),
                &format!("`build-map --run {}`", run.dir.display()),
            );
            continue;
        }
        for (stage, dir) in dirs {
            let lpath = dir.join("landmarks.parquet");
            let epath = dir.join("edges.parquet");
            let ldf = tables::read(&lpath, tables::LANDMARKS)?;
            let edf = tables::read(&epath, tables::EDGES)?;
            let ids = tables::f64s(&ldf, "landmark")?;
            let xy = tables::xy(&lpath, &ldf, "achieved_goal")?;
            // Landmark ids index rows by id, whatever the row order.
            let n = ids.iter().flatten().fold(0.0f64, |a, b| a.max(*b)) as usize + 1;
            let mut points = vec![[f64::NAN; 2]; n.max(xy.len())];
            for (id, p) in ids.iter().zip(&xy) {
                points[id.unwrap_or(0.0) as usize] = *p;
            }
            let src = tables::f64s(&edf, "src")?;
            let dst = tables::f64s(&edf, "dst")?;
            let kept = tables::bools(&edf, "kept")?;
            // The pipeline writes all k² pairs, the diagonal (distance 0, kept) included: those
            // self-loops are not edges.
            let pairs: Vec<(usize, usize, bool)> = (0..edf.height())
                .filter_map(|i| Some((src[i]? as usize, dst[i]? as usize, kept[i])))
                .filter(|&(a, b, _)| a != b)
                .collect();
            let edges: Vec<(usize, usize)> = pairs.iter().filter(|p| p.2).map(|&(a, b, _)| (a, b)).collect();
            let file = format!("map-{}-seed-{}-{stage}.png", run.experiment, run.seed_label());
            let path = w.file(&file);
            let title = format!("{} seed {} ({stage})", run.experiment, run.seed_label());
            plot::landmark_map(
                &path,
                &MapFigure { title, bounds, walls: walls.clone(), landmarks: points, edges: edges.clone() },
            )?;
            let when = match stage.strip_prefix("ckpt-") {
                Some(n) => format!("after {n} training episodes"),
                None => format!(
                    "final ({})",
                    run.config.episodes.map_or("budget not set".into(), |e| format!("{e} episodes"))
                ),
            };
            let caption = vec![
                format!(
                    "`{}` seed {}, map {when}: {} landmarks, {} kept of {} edges; config τ = {}, landmarks = {}, sampler = {}.",
                    run.experiment,
                    run.seed_label(),
                    xy.len(),
                    edges.len(),
                    pairs.len(),
                    run.config.tau.map_or("?".into(), |t| t.to_string()),
                    run.config.landmarks.map_or("?".into(), |t| t.to_string()),
                    run.config.sampler.clone().unwrap_or_else(|| "?".into()),
                ),
                paper::reference("map").unwrap_or_default().to_string(),
            ];
            w.figure(&file, &format!("landmark map {}", run.experiment), &caption);
            drawn += 1;
        }
    }
    if drawn == 0 {
        w.missing(
            &format!(
                "a plane or maze run (reach2d, push2d, pointmaze, antmaze*) with `map/` under `{}`",
                w.root
            ),
            &w.reproduce("reach2d"),
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variants_of_experiments_without_her_have_no_twin() {
        assert!(has_her_twin("antmaze") && has_her_twin("antmaze-complex") && has_her_twin("pointmaze"));
        assert!(!has_her_twin("antmaze-large") && !has_her_twin("antmaze-large-l2-0"));
        assert!(!has_her_twin("antmaze-large-dense-l2-0") && !has_her_twin("antmaze-large-dense"));
        // FourRoom has its HER twin (`fourroom-her`), drawn beside it.
        assert!(has_her_twin("fourroom") && has_her_twin("fourroom-small"));
        // A name that merely shares a prefix is not a variant.
        assert!(has_her_twin("antmaze-larger"));
    }

    #[test]
    fn rules_are_chosen_on_validation_among_those_tested() {
        let score = |val: Option<f64>, test: bool| RuleScores {
            validation: val.map(|v| (v, 50)),
            test_pair: test.then_some((0.0, 20)),
            ..RuleScores::default()
        };
        let names = ["", "-tau24", "-tau16", "-tau12", "off"].map(String::from);
        // tau16 validates best but was never tested; off is never a candidate; tau24 and the
        // config's rule tie among the tested ones.
        let scores = [
            score(Some(0.18), true),
            score(Some(0.18), true),
            score(Some(0.30), false),
            score(Some(0.04), true),
            score(Some(0.50), true),
        ];
        let at: Vec<(&String, &RuleScores)> = names.iter().zip(&scores).collect();
        assert_eq!(chosen_rules(&at, &[]), (vec![String::new(), "-tau24".to_string()], true));
        // No validation at this checkpoint: the earlier choice carries, where it was tested.
        let later =
            [score(None, true), score(None, true), score(None, false), score(None, false), score(None, true)];
        let at: Vec<(&String, &RuleScores)> = names.iter().zip(&later).collect();
        let carried = ["-tau24".to_string(), "-tau12".to_string()];
        assert_eq!(chosen_rules(&at, &carried), (vec!["-tau24".to_string()], false));
    }

    #[test]
    fn a_validated_choice_carries_to_later_checkpoints_without_validation() {
        let s = |val: Option<f64>, test: Option<f64>| RuleScores {
            validation: val.map(|v| (v, 50)),
            test_pair: test.map(|t| (t, 20)),
            ..RuleScores::default()
        };
        let mut scores = BTreeMap::new();
        scores.insert((1000, "-tau24".to_string()), s(Some(0.2), Some(0.1)));
        scores.insert((1000, "-tau48".to_string()), s(Some(0.1), Some(0.0)));
        scores.insert((2000, "-tau24".to_string()), s(None, Some(0.3)));
        scores.insert((2000, "-tau48".to_string()), s(None, Some(0.0)));
        // Before any validation nothing is chosen.
        scores.insert((500, String::new()), s(None, Some(0.0)));
        let tau24 = vec!["-tau24".to_string()];
        assert_eq!(
            checkpoint_choices(&scores),
            [(500, vec![], false), (1000, tau24.clone(), true), (2000, tau24, false)]
        );
    }

    #[test]
    fn checkpoint_evals_split_episode_and_rule() {
        assert_eq!(checkpoint_eval("eval-test20-1000.parquet", "test20"), Some((1000, String::new())));
        assert_eq!(
            checkpoint_eval("eval-far50-validation-1500-tau24-stall20.parquet", "far50-validation"),
            Some((1500, "-tau24-stall20".to_string()))
        );
        assert_eq!(
            checkpoint_eval("eval-far50-validation-500-off.parquet", "far50-validation"),
            Some((500, "-off".into()))
        );
        // Another kind, a table without a checkpoint, or another extension is not one.
        assert_eq!(checkpoint_eval("eval-far50-test-1000.parquet", "test20"), None);
        assert_eq!(checkpoint_eval("eval-far50-test.parquet", "far50-test"), None);
        assert_eq!(checkpoint_eval("eval-test20-1000.csv", "test20"), None);
        assert_eq!(checkpoint_eval("eval-test20-x.parquet", "test20"), None);
    }

    #[test]
    fn eval_settings_come_from_metadata_before_file_names() {
        use landmark_core::table::TableMeta;
        let meta = |pairs: &str, seed: &str, overrides: &str| {
            TableMeta::new("eval/2", "antmaze-large")
                .with("checkpoint_episode", 1500)
                .with("pairs", pairs)
                .with("pairs_seed", seed)
                .with("overrides", overrides)
        };
        // The metadata wins over a misleading name; threads are not part of the rule.
        let got = eval_settings(
            "eval-test20-999-tau16s.parquet",
            &meta("far:50", "1", "planner.tau=24 planner.stall_steps=20 train.threads=1"),
        );
        assert_eq!(
            got,
            Some(EvalSettings {
                episode: 1500,
                kind: EvalKind::Validation,
                rule: "tau=24 stall_steps=20".into(),
                from_name: false
            })
        );
        let kind =
            |pairs: &str, seed: &str| eval_settings("x.parquet", &meta(pairs, seed, "")).map(|s| s.kind);
        assert_eq!(kind("far:50", "2"), Some(EvalKind::FarTest));
        assert_eq!(kind("test setting", "1"), Some(EvalKind::TestPair));
        assert_eq!(kind("random:50", "1"), None, "not one of the checkpoint evaluations");
        // Without settings in the metadata: the file name, and it says so.
        let old =
            eval_settings("eval-far50-test-1000-tau24s.parquet", &TableMeta::new("eval/1", "antmaze-large"));
        assert_eq!(
            old,
            Some(EvalSettings {
                episode: 1000,
                kind: EvalKind::FarTest,
                rule: "tau24s".into(),
                from_name: true
            })
        );
    }

    #[test]
    fn large_antmaze_rows_list_each_experiment_then_its_variants() {
        let names = [
            "antmaze",
            "antmaze-large",
            "antmaze-large-dense-t2",
            "antmaze-large-l2-0",
            "antmaze-large-l2-0-her",
            "antmaze-large-hiro",
            "antmaze-large-hiro-dense",
            "antmaze-large-hac-h20",
        ];
        let rows = large_antmaze_rows(&names);
        let got: Vec<(&str, &str)> = rows.iter().map(|(l, n)| (l.as_str(), n.as_str())).collect();
        assert_eq!(
            got,
            [
                ("This repo, sparse", "antmaze-large"),
                ("This repo, sparse, variant", "antmaze-large-l2-0"),
                ("This repo, dense", "antmaze-large-dense"),
                ("This repo, dense, variant", "antmaze-large-dense-t2"),
                ("This repo, HIRO sparse", "antmaze-large-hiro"),
                ("This repo, HIRO dense", "antmaze-large-hiro-dense"),
                ("This repo, HAC sparse", "antmaze-large-hac"),
            ]
        );
    }
}
