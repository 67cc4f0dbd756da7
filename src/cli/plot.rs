//! `wavepath plot`: the convergence plot of a CSV that `converge --csv` wrote.

use anyhow::{Context, Result};
use std::path::PathBuf;
use wavepath::sys::atomic_file::check_writable;

/// The arguments of `wavepath plot`.
#[derive(clap::Args)]
pub struct PlotArgs {
    /// The CSV written by `wavepath converge --csv`.
    csv: PathBuf,
    /// The PNG to write.
    #[arg(long)]
    out: PathBuf,
}

/// `wavepath plot`: a convergence CSV to its PNG.
pub fn plot_command(args: PlotArgs) -> Result<()> {
    check_writable(&args.out)?;
    let text = std::fs::read_to_string(&args.csv)
        .with_context(|| format!("reading {}", args.csv.display()))?;
    let rows = wavepath::converge::parse_csv(&text)
        .with_context(|| format!("in {}", args.csv.display()))?;
    wavepath::plot::plot_convergence(&rows, &args.out)?;
    eprintln!("plotted {} rows -> {}", rows.len(), args.out.display());
    Ok(())
}
