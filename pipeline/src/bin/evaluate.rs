//! `evaluate`: test-mode episodes with and without the planner, written as `RUN/eval.parquet`.
use std::path::PathBuf;

use clap::Parser;
use landmark::cli::ConfigFlags;
use landmark::eval::pairs::PairSource;
use landmark::stages::evaluate::{EvalOptions, PlannerSetting, evaluate_run, hops_by_length};

/// Evaluate a trained run in the env's test setting.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Run folder.
    #[arg(long)]
    run: PathBuf,
    /// Whether episodes use the planner.
    #[arg(long, default_value = "both", value_parser = ["on", "off", "both"])]
    planner: String,
    /// Test episodes per setting (per setting and level with --levels).
    #[arg(long)]
    episodes: Option<u32>,
    /// Draw test goals at each difficulty level of the env (maze envs; paper Fig. 5).
    #[arg(long)]
    levels: bool,
    /// Build this many landmark maps afresh from the latest checkpoint and replay and spread
    /// the planned episodes over them (as training evaluations do), instead of RUN/map/.
    #[arg(long)]
    maps: Option<u32>,
    /// Start–goal pairs instead of the env's test setting: a CSV or Parquet table (README,
    /// tables), `random:N` (the train distribution) or `far:N` (oracle distance in the top
    /// quarter of the train distribution's).
    #[arg(long)]
    pairs: Option<String>,
    /// Seed of the pairs `random:N` and `far:N` draw.
    #[arg(long, default_value_t = 1)]
    pairs_seed: u64,
    /// Evaluate the checkpoint of this episode instead of the latest.
    #[arg(long, value_name = "EPISODE")]
    checkpoint: Option<u64>,
    /// Config overrides for this evaluation only, e.g. `--set planner.rule=paper` (planner.*,
    /// distance, train.escape_stuck, train.eval_episodes, train.threads; planner keys need
    /// --maps), and threads.
    #[command(flatten)]
    config_flags: ConfigFlags,
    /// File name of the table written in the run folder.
    #[arg(long, default_value = "eval.parquet")]
    out: String,
    /// Also write the hops of the planned episodes (each run of steps towards one subgoal, its
    /// oracle length and whether it was reached) as this table in the run folder, and print the
    /// reached share by oracle length.
    #[arg(long, value_name = "NAME.parquet")]
    hops: Option<String>,
    /// Width of the oracle-length bins of the printed hop summary, in the env's unit.
    #[arg(long, default_value_t = 5.0)]
    hop_bin: f32,
}

fn main() {
    let args: Args = landmark::cli::parse();
    landmark::cli::run(|| {
        let setting = PlannerSetting::parse(&args.planner)?;
        if !(args.hop_bin > 0.0 && args.hop_bin.is_finite()) {
            return Err(landmark::error::Error::input(format!(
                "--hop-bin {} must be positive",
                args.hop_bin
            )));
        }
        let options = EvalOptions {
            episodes: args.episodes,
            levels: args.levels,
            maps: args.maps,
            pairs: args.pairs.as_deref().map(PairSource::parse).transpose()?,
            pairs_seed: args.pairs_seed,
            overrides: args.config_flags.overrides(),
            checkpoint: args.checkpoint,
            out: args.out.clone(),
            hops: args.hops.clone(),
            ..EvalOptions::new(setting)
        };
        let bar = landmark::cli::progress(0, "episodes");
        let (report, path) = evaluate_run(&args.run, &options, &bar)?;
        bar.finish_and_clear();
        for &planner in setting.settings() {
            if let (Some(rate), Some(last)) =
                (report.success_rate(planner), report.final_success_rate(planner))
            {
                let n = report.rows.iter().filter(|r| r.planner == planner).count();
                let name = if planner { "with planner" } else { "without planner" };
                println!("success rate {name}: {rate:.3} over {n} episode(s) (at the last step: {last:.3})");
            }
        }
        if args.hops.is_some() {
            if !(args.hop_bin > 0.0 && args.hop_bin.is_finite()) {
                return Err(landmark::error::Error::input(format!(
                    "--hop-bin {} must be positive",
                    args.hop_bin
                )));
            }
            for (lo, reached, n) in hops_by_length(&report.hops, args.hop_bin) {
                let share = reached as f64 / n as f64;
                println!("hops {lo}–{}: reached {share:.2} ({reached} of {n})", lo + args.hop_bin);
            }
        }
        println!("wrote {}", path.display());
        Ok(())
    })
}
