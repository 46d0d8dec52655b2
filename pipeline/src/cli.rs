//! What every stage binary shares: logging, progress bars, and turning errors into exit codes.
use std::io::IsTerminal;
use std::process::ExitCode;

use indicatif::{ProgressBar, ProgressStyle};

use crate::error::Result;

/// Log to stderr through `tracing`; the filter comes from `LANDMARK_LOG` (default `info`).
pub fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_env("LANDMARK_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    // try_init: tests may call this more than once in one process.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_target(false)
        .try_init();
}

/// Run a stage's body: set up logging, print any error as `error: ...` and return its exit
/// code (0 success, 2 bad input, 1 anything else).
pub fn run(body: impl FnOnce() -> Result<()>) -> ExitCode {
    init_tracing();
    match body() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

/// A progress bar over `len` units on stderr, drawn only when stderr is a terminal, so logs
/// and CI output stay quiet.
pub fn progress(len: u64, unit: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    let template = format!("{{elapsed_precise}} [{{bar:30}}] {{pos}}/{{len}} {unit} ({{eta}}) {{msg}}");
    if let Ok(style) = ProgressStyle::with_template(&template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

/// Size rayon's global pool to `threads` (libtorch's own pool is set by the trainer). Only the
/// first call in a process takes effect, which is what a binary wants.
pub fn set_threads(threads: u32) {
    let _ = rayon::ThreadPoolBuilder::new().num_threads(threads.max(1) as usize).build_global();
}
