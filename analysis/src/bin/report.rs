//! `report --runs runs/quick --out report`: every table and figure of a runs folder, linked
//! from `OUT/index.md`. Exit code 2 for bad input (missing runs folder, corrupt or mis-shaped
//! table), 1 for any other failure.
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;

/// Turn the Parquet tables of runs into Markdown/CSV tables, PNG figures and an index.
#[derive(Parser, Debug)]
#[command(name = "report", version)]
struct Args {
    /// Folder holding the runs (searched for `config.toml`), e.g. runs/quick.
    #[arg(long, default_value = "runs/quick")]
    runs: PathBuf,
    /// Output folder (created); index.md is written there.
    #[arg(long, default_value = "report")]
    out: PathBuf,
}

fn main() -> ExitCode {
    let args = match Args::try_parse() {
        Ok(a) => a,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match landmark_analysis::report::write_report(&args.runs, &args.out) {
        Ok(r) => {
            println!(
                "report: wrote {} ({} files, {} missing inputs)",
                r.index.display(),
                r.files.len(),
                r.missing.len()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("report: error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
