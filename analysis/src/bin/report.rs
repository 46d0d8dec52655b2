//! `report --runs runs/quick --out report`: every table and figure of a runs folder, linked
//! from `OUT/index.md`. Exit code 2 for bad input (missing runs folder, corrupt or mis-shaped
//! table), 1 for any other failure.
use std::path::PathBuf;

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
    /// Also rewrite the answer block for `--runs` in this Markdown file (README.md's
    /// `<!-- answer: RUNS -->` … `<!-- /answer -->`); a file without that block is bad input.
    #[arg(long)]
    readme: Option<PathBuf>,
}

/// Parses and ends through `landmark_core::cli`, as the stage binaries do: bad flags exit 2 with
/// the usage.
fn main() {
    let args: Args = landmark_core::cli::parse();
    let written = landmark_analysis::report::write_report(&args.runs, &args.out).and_then(|r| {
        if let Some(readme) = &args.readme {
            landmark_analysis::report::update_readme(readme, &args.runs, &r.answer)?;
            println!("report: rewrote the answer block for {} in {}", args.runs.display(), readme.display());
        }
        Ok(r)
    });
    let code = match written {
        Ok(r) => {
            println!(
                "report: wrote {} ({} files, {} missing inputs)",
                r.index.display(),
                r.files.len(),
                r.missing.len()
            );
            0
        }
        Err(e) => {
            eprintln!("report: error: {e}");
            e.exit_code()
        }
    };
    landmark_core::cli::exit(code)
}
