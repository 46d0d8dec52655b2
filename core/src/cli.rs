//! What every stage binary shares: parsing flags, logging, progress bars, and ending the
//! process with an exit code.
use std::io::{IsTerminal, Write};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};

use crate::error::{Error, Result};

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

/// A flag that SIGINT or SIGTERM sets, for a long stage to stop at a point it can resume from.
/// A second signal ends the process at once (exit 1), for a user who will not wait.
pub fn stop_flag() -> Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // The shutdown hook comes first: it fires only when the flag is already set.
        signal_hook::flag::register_conditional_shutdown(signal, 1, Arc::clone(&flag))
            .and_then(|_| signal_hook::flag::register(signal, Arc::clone(&flag)))
            .map_err(|e| Error::caused("cannot install the signal handlers", e))?;
    }
    Ok(flag)
}

/// Run a stage's body: set up logging, print any error as `error: ...` and end the process
/// with its exit code (0 success, 2 bad input, 130 stopped on request, 1 anything else) through [`exit`].
pub fn run(body: impl FnOnce() -> Result<()>) -> ! {
    init_tracing();
    match body() {
        Ok(()) => exit(0),
        Err(e) => {
            eprintln!("error: {e}");
            let mut cause = std::error::Error::source(&e);
            while let Some(c) = cause {
                eprintln!("  caused by: {c}");
                cause = c.source();
            }
            exit(e.exit_code())
        }
    }
}

/// Parse a stage's flags; `--help` and `--version` print and exit 0, bad flags print usage and
/// exit 2, both through [`exit`].
pub fn parse<A: Parser>() -> A {
    A::try_parse().unwrap_or_else(|e| {
        let _ = e.print();
        exit(if e.use_stderr() { 2 } else { 0 })
    })
}

/// End the process now with `code`, after flushing stdout and stderr, without running the
/// exit-time finalisers of the libraries we link.
///
/// After `main`, libc's `exit` runs every `atexit` handler and then the dynamic loader's
/// finaliser pass (`_dl_fini`) over libtorch (with MKL and oneDNN inside), libgomp, the CUDA
/// runtime and CUPTI that libtorch pulls in, and libmujoco. On an Intel Xeon that pass
/// intermittently jumped to address 0 after `train` had written all its files, and the run was
/// reported as crashed. A stage needs none of it: every table, shard and checkpoint is written,
/// synced and renamed before the stage's body returns, its file handles are dropped with it,
/// and the run-folder lock is the kernel's to release. So the process leaves through `_exit`,
/// which hands it straight to the kernel.
pub fn exit(code: u8) -> ! {
    let _ = std::io::stdout().flush();
    let _ = std::io::stderr().flush();
    // SAFETY: `_exit` has no preconditions; it ends the process without returning.
    unsafe { libc::_exit(i32::from(code)) }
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

/// The config flags every stage takes: `--set KEY=VALUE` overrides and `--threads N`.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct ConfigFlags {
    /// Override one config key, e.g. `--set planner.tau=20` (repeatable; which keys a stage
    /// accepts is in its help and the README).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// Threads for libtorch and rayon (the same as `--set train.threads=N`).
    #[arg(long, value_name = "N")]
    pub threads: Option<u32>,
}

impl ConfigFlags {
    /// The `--set` overrides, with `--threads N` as `train.threads=N` after them.
    pub fn overrides(&self) -> Vec<String> {
        let mut out = self.overrides.clone();
        out.extend(self.threads.map(|n| format!("train.threads={n}")));
        out
    }
}
