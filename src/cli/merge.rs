//! `wavepath merge`: the shards of a render added up into one EXR.

use super::common::exr_path;
use anyhow::Result;
use std::path::PathBuf;
use wavepath::film::file::format_ranges;
use wavepath::film::reading::FilmHeader;
use wavepath::merge::Leniency;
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
    /// Merge parts that hold fewer samples than they were asked for (a render stopped by a
    /// signal before its end: the result records the ranges asked for and those held).
    /// Without it such a part is refused, so that a pre-empted shard is resumed rather
    /// than silently merged short.
    #[arg(long)]
    allow_partial: bool,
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
    let parts: Vec<(PathBuf, FilmHeader)> = args
        .parts
        .iter()
        .map(|path| Ok((path.clone(), FilmHeader::read(path)?)))
        .collect::<Result<_>>()?;
    let leniency = Leniency {
        gaps: args.allow_gaps,
        partial: args.allow_partial,
    };
    let merged = wavepath::merge::merge(&parts, leniency)?;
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
            "requested_ranges": format_ranges(&merged.requested),
            "spp": merged.spp(),
            "nan_or_inf_dropped": merged.dropped,
        })
    );
    Ok(())
}
