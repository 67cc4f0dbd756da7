//! The `wavepath` command line: its commands, each run by its own module under `cli`.

mod cli;

use clap::{Parser, Subcommand};
use cli::{compare, converge, r#gen, merge, plot, rays, render};
use std::process::ExitCode;

/// The system allocator with large blocks on transparent huge pages: a big scene's load and
/// BVH build take far fewer page faults ([`wavepath::sys::huge_pages`]).
#[global_allocator]
static ALLOCATOR: wavepath::sys::huge_pages::HugePageAllocator =
    wavepath::sys::huge_pages::HugePageAllocator;

/// wavepath: a CPU path tracer whose rays never recurse. Paths live in structure-of-arrays
/// queues and flow through bulk stage kernels (generate → intersect → shade + NEE →
/// occlude → Russian-roulette compaction → accumulate).
#[derive(Parser)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (a scene.toml, or a bare .obj framed by a default camera) to
    /// OUT.exr (linear RGB, the film's mean, with layers for the variance of the mean, the
    /// sample count and the film's exact sums) and OUT.png (sRGB preview). The last line on
    /// stdout is a JSON summary of what the render cost. With --checkpoint, survives being
    /// killed; SIGINT/SIGTERM stop it cleanly after the current pass.
    Render(render::RenderArgs),
    /// Add up the shards of a render (`render --sample-range` on several machines) into
    /// one EXR: the mean and count are bit-identical to one process rendering every part's
    /// samples. Refuses parts of another scene or settings, overlapping ranges, and gaps
    /// (unless --allow-gaps).
    Merge(merge::MergeArgs),
    /// Error against run time: render progressively (passes doubling the spp) with each
    /// estimator and record, after every pass, the render seconds, spp, paths, rays, RMSE,
    /// relMSE and efficiency 1/(relMSE·s) as CSV. The error is measured against
    /// --reference, or without one estimated from the even and odd samples' halves.
    Converge(converge::ConvergeArgs),
    /// Compare an image with a reference: RMSE, relMSE = mean of (a−b)²/(b²+0.01) over
    /// pixels and channels (B is the reference), per-channel mean bias, and the share of the
    /// relMSE carried by the worst 0.1 % of pixels (fireflies).
    Compare(compare::CompareArgs),
    /// Draw the convergence plot (relMSE against seconds and against spp, log–log, one line
    /// per estimator and sampler) of a CSV that `converge --csv` wrote, e.g. to redraw a
    /// committed measurement without re-running it.
    Plot(plot::PlotArgs),
    /// Generate a procedural mesh as an OBJ file (reproducible: the same arguments give the
    /// same bytes).
    #[command(subcommand)]
    Gen(r#gen::GenCommand),
    /// Measure raw ray throughput of the intersect and occlude stages on fixed ray sets
    /// (camera, incoherent, shadow rays; see BENCHMARKS.md), one JSON line per set and
    /// thread count. `--write-rays DIR` saves the triangles and rays so that a peer
    /// (`benches/embree_rays.py`) traces exactly the same ones.
    Rays(rays::RaysArgs),
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Runs the command; its exit status (0, or `render --stopped-exit-code`, 75 by default,
/// when a signal stopped the render).
fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Render(args) => return render::render_command(args),
        Command::Merge(args) => merge::merge_command(args),
        Command::Compare(args) => compare::compare_command(args),
        Command::Plot(args) => plot::plot_command(args),
        Command::Converge(args) => converge::converge_command(args),
        Command::Gen(command) => r#gen::gen_command(command),
        Command::Rays(args) => rays::rays_command(args),
    }?;
    Ok(ExitCode::SUCCESS)
}
