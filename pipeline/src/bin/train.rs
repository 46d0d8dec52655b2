//! `train`: fit a goal-conditioned learner (HER-DQN or HER-DDPG) from a TOML experiment config.
use std::path::PathBuf;

use clap::Parser;
use landmark::cli::ConfigFlags;
use landmark::config::ExperimentConfig;
use landmark::stages::train::Trainer;

/// Train a HER learner; checkpoints and metrics go to the run folder. SIGINT or SIGTERM stops it
/// after the episode under way, with a checkpoint there (exit code 130); a second one ends it at once.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Experiment config, e.g. experiments/reach2d.toml. Without it, `--resume` continues with
    /// the run's own `config.toml` and `--fork-from` starts from the source run's.
    #[arg(long, required_unless_present_any = ["resume", "fork_from"])]
    config: Option<PathBuf>,
    /// Budget profile from the config.
    #[arg(long, default_value = "quick", value_parser = landmark::config::PROFILES.to_vec())]
    profile: String,
    /// Config overrides (any key, e.g. `--set train.seed=2`) and threads.
    #[command(flatten)]
    config_flags: ConfigFlags,
    /// Run folder.
    #[arg(long)]
    out: PathBuf,
    /// Continue from the last checkpoint in the run folder.
    #[arg(long, conflicts_with = "fork_from")]
    resume: bool,
    /// Start `--out` from this run's checkpoint (`--fork-at`, else its latest) with the source
    /// run's config and the `--set` overrides, e.g. a lower learning rate from 1M steps on; the
    /// replay is hard-linked, the source is not touched.
    #[arg(long, conflicts_with = "config")]
    fork_from: Option<PathBuf>,
    /// The source checkpoint's episode for `--fork-from`.
    #[arg(long, requires = "fork_from")]
    fork_at: Option<u64>,
}

fn main() {
    let args: Args = landmark::cli::parse();
    landmark::cli::run(|| {
        let overrides = args.config_flags.overrides();
        let config = match (&args.config, &args.fork_from) {
            (Some(path), _) => ExperimentConfig::load(path, &args.profile, &overrides)?,
            (None, Some(from)) => ExperimentConfig::load_resolved_with(from, &overrides)?,
            (None, None) => ExperimentConfig::load_resolved_with(&args.out, &overrides)?,
        };
        landmark::run::set_threads(config.train.threads);
        if let Some(from) = &args.fork_from {
            let at = landmark::run::fork::fork(from, args.fork_at, &args.out, &config)?;
            tracing::info!("forked {} at episode {at} into {}", from.display(), args.out.display());
        }
        let mut trainer = Trainer::open(&config, &args.out, args.resume || args.fork_from.is_some())?;
        trainer.stop_on(landmark::cli::stop_flag()?);
        let bar = landmark::cli::progress(config.train.episodes, "episodes");
        let s = trainer.run(None, &bar)?;
        let last = match (s.success_rate, s.success_rate_train_mode) {
            (Some(test), Some(train)) => format!("test success {test:.2}, train-mode success {train:.2}"),
            _ => "no evaluation recorded".to_string(),
        };
        tracing::info!(
            "trained {} episodes ({} env steps, {} updates, {:.0} s): {last}",
            s.progress.episode,
            s.progress.env_steps,
            s.progress.updates,
            s.progress.wall_s,
        );
        tracing::info!("time this session: {}", trainer.step_times());
        Ok(())
    })
}
