//! `wavepath merge`: the shards of a render added up into one EXR.

use super::common::exr_path;
use anyhow::Result;
use std::path::PathBuf;
use wavepath::film::file::{FilmState, format_ranges};
use wavepath::sys::atomic_file::check_writable;

/// The arguments of `wavepath merge`.
#[derive(clap::Args)]
pub struct MergeArgs {
    /// The parts: EXR files written by `wavepath render` (or by an earlier merge).
    #[arg(required = true)]
    parts: Vec<PathBuf>,
    /// The merged EXR; its PNG preview is written beside it.
    #[arg(long)]
    out: PathBuf,
    /// Merge even if some sample indices between the lowest and the highest are in no part
    /// (the result records exactly which ranges it holds).
    #[arg(long)]
    allow_gaps: bool,
}

/// `wavepath merge`: writes the merged EXR and its PNG, and prints a JSON line of what it
/// holds.
pub fn merge_command(args: MergeArgs) -> Result<()> {
    exr_path(&args.out, "--out")?;
    let png = args.out.with_extension("png");
    let parts: Vec<&std::path::Path> = args.parts.iter().map(PathBuf::as_path).collect();
    wavepath::sys::inputs_and_outputs::refuse_outputs_over_inputs(
        &[(&args.out, "--out"), (&png, "the PNG beside --out")],
        &parts,
    )?;
    check_writable(&args.out)?;
    let parts: Vec<(PathBuf, FilmState)> = args
        .parts
        .iter()
        .map(|path| Ok((path.clone(), FilmState::read(path)?)))
        .collect::<Result<_>>()?;
    let merged = wavepath::merge::merge(&parts, args.allow_gaps)?;
    merged.write(&args.out)?;
    merged.mean().write_png(&png)?;
    eprintln!(
        "merged {} parts ({}) -> {}, {}: sample indices {}, {} spp",
        parts.len(),
        wavepath::merge::describe(&parts),
        args.out.display(),
        png.display(),
        format_ranges(&merged.ranges),
        merged.spp()
    );
    println!(
        "{}",
        serde_json::json!({
            "out": args.out.display().to_string(),
            "parts": parts.len(),
            "sample_ranges": format_ranges(&merged.ranges),
            "spp": merged.spp(),
            "nan_or_inf_dropped": merged.dropped,
        })
    );
    Ok(())
}
