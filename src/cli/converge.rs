//! `wavepath converge`: error against run time, one progressive render per estimator and
//! sampler, as CSV rows and optionally a plot.

use super::common::{fits_reference, named, parse_threads, prepare_showing_progress};
use anyhow::{Result, bail};
use std::path::PathBuf;
use wavepath::converge::{Budget, CSV_HEADER, converge};
use wavepath::image::Image;
use wavepath::pipeline::{DEFAULT_BRANCHING, RenderSettings};
use wavepath::prepare::Overrides;
use wavepath::sys::atomic_file::{check_writable, write_atomically};
use wavepath_stages::estimator::EstimatorKind;
use wavepath_stages::sampling::rng::SamplerKind;

/// The arguments of `wavepath converge`.
#[derive(clap::Args)]
pub struct ConvergeArgs {
    /// The scene (a scene.toml or an .obj).
    scene: PathBuf,
    /// Reference EXR to measure the error against [default: estimate it from two halves].
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Stop starting passes once this much render time is spent (the last pass can double it).
    #[arg(long, conflicts_with = "max_spp", required_unless_present = "max_spp")]
    seconds: Option<f64>,
    /// Stop at this many samples per pixel.
    #[arg(long)]
    max_spp: Option<u32>,
    /// Estimators to run, one after the other, as a,b,... (names as for `render
    /// --estimator`); NAME:D caps one at D vertices without Russian roulette (`lecture:3`;
    /// `branching` needs one, e.g. `branching:4`).
    #[arg(long, value_delimiter = ',', default_value = "mis", value_parser = parse_estimator_spec)]
    estimator: Vec<(EstimatorKind, Option<u32>)>,
    /// Children per vertex for `branching` [default: 2].
    #[arg(long, value_name = "N")]
    branching: Option<u32>,
    /// Samplers to run each estimator with, as a,b,...
    #[arg(
        long,
        value_parser = named::<SamplerKind>(),
        value_delimiter = ',',
        default_value = SamplerKind::Independent.name()
    )]
    sampler: Vec<SamplerKind>,
    /// Write the rows as CSV here (they are always printed on stdout too).
    #[arg(long, value_name = "FILE.csv")]
    csv: Option<PathBuf>,
    /// Draw relMSE against seconds and against spp (log-log, slope -1 guide) as a PNG.
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
    /// Seed of the random numbers.
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads [default: all cores], 1 to 1024.
    #[arg(long, value_parser = parse_threads)]
    threads: Option<usize>,
    /// Image width in pixels [default: the scene file's].
    #[arg(long)]
    width: Option<u32>,
    /// Image height in pixels [default: the scene file's].
    #[arg(long)]
    height: Option<u32>,
}

/// `NAME` or `NAME:D` (a depth cap of D vertices), for `converge --estimator`.
fn parse_estimator_spec(spec: &str) -> Result<(EstimatorKind, Option<u32>), String> {
    let (name, depth) = match spec.split_once(':') {
        Some((name, depth)) => {
            let depth: u32 = depth
                .parse()
                .map_err(|_| format!("`{depth}` in `{spec}` is not a vertex count"))?;
            (name, Some(depth))
        }
        None => (spec, None),
    };
    Ok((name.parse()?, depth))
}

/// `wavepath converge`: every estimator with every sampler, one after the other, each
/// row printed as CSV as soon as its pass ends.
pub fn converge_command(args: ConvergeArgs) -> Result<()> {
    let budget = match (args.seconds, args.max_spp) {
        (Some(s), _) if s.is_finite() && s > 0.0 => Budget::Seconds(s),
        (None, Some(n)) if n > 0 => Budget::MaxSpp(n),
        _ => bail!("give --seconds S (positive) or --max-spp N (positive)"),
    };
    for path in args.csv.iter().chain(&args.plot) {
        check_writable(path)?;
    }
    if args.branching.is_some()
        && !args
            .estimator
            .iter()
            .any(|(kind, _)| *kind == EstimatorKind::Branching)
    {
        bail!("--branching N applies to the branching estimator only");
    }
    let reference = args.reference.as_deref().map(Image::read_exr).transpose()?;
    let overrides = Overrides {
        seed: args.seed,
        width: args.width,
        height: args.height,
        threads: args.threads,
        ..Default::default()
    };
    let prepared = prepare_showing_progress(&args.scene, &overrides)?;
    if let Some(reference) = &reference {
        fits_reference(reference, &prepared.world.camera)?;
    }
    println!("{CSV_HEADER}");
    let mut rows = Vec::new();
    let runs = args
        .estimator
        .iter()
        .flat_map(|e| args.sampler.iter().map(move |s| (*e, *s)));
    for ((estimator, max_depth), sampler) in runs {
        let settings = RenderSettings {
            estimator,
            max_depth: max_depth.unwrap_or(u32::MAX),
            branching: args.branching.unwrap_or(DEFAULT_BRANCHING),
            sampler,
            ..prepared.settings
        };
        settings.policy()?;
        let estimator_rows = converge(
            &prepared.world,
            &settings,
            reference.as_ref(),
            budget,
            |row| {
                println!("{}", row.csv());
                eprintln!(
                    "{} ({}): {} spp in {:.2} s, relMSE {:.3e}",
                    row.estimator, row.sampler, row.spp, row.seconds, row.relmse
                );
            },
        )?;
        rows.extend(estimator_rows);
    }
    if let Some(path) = &args.csv {
        let text: String = std::iter::once(CSV_HEADER.to_string())
            .chain(rows.iter().map(|r| r.csv()))
            .map(|line| line + "\n")
            .collect();
        write_atomically(path, text.as_bytes())?;
    }
    if let Some(path) = &args.plot {
        wavepath::plot::plot_convergence(&rows, path)?;
    }
    Ok(())
}
