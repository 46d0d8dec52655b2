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
    /// Experiment config, e.g. experiments/reach2d.toml.
    #[arg(long)]
    config: PathBuf,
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
    #[arg(long)]
    resume: bool,
}

fn main() {
    let args: Args = landmark::cli::parse();
    landmark::cli::run(|| {
        let config = ExperimentConfig::load(&args.config, &args.profile, &args.config_flags.overrides())?;
        landmark::run::set_threads(config.train.threads);
        let mut trainer = Trainer::open(&config, &args.out, args.resume)?;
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
