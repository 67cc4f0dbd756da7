//! `wavepath rays`: raw ray throughput of the intersect and occlude stages on fixed ray
//! sets, one JSON line per set and thread count.

use super::common::{named, parse_threads, prepare_showing_progress};
use anyhow::{Context, Result, bail};
use std::path::PathBuf;
use wavepath::prepare::Overrides;
use wavepath_stages::accel::tracer::BvhKind;

/// The arguments of `wavepath rays`.
#[derive(clap::Args)]
pub struct RaysArgs {
    /// The scene (a scene.toml or an .obj): its triangles, camera and emitters.
    scene: PathBuf,
    /// Rays per set.
    #[arg(long, default_value_t = 1 << 20)]
    rays: usize,
    /// Timed repetitions per set; the best and the median are reported.
    #[arg(long, default_value_t = 5)]
    reps: usize,
    /// Thread counts to measure, as N,M,...
    #[arg(long, value_delimiter = ',', default_value = "1,2", value_parser = parse_threads)]
    threads: Vec<usize>,
    /// Seed of the ray sets.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// BVH layout.
    #[arg(long, value_parser = named::<BvhKind>(), default_value = BvhKind::Bvh8.name())]
    bvh: BvhKind,
    /// Trace every ray through the BVH, even in a scene of at most 64 triangles on a CPU
    /// with AVX-512, where by default sixteen rays at a time are tested against every
    /// triangle (rays in lanes), for A/B. Same hits, bit for bit.
    #[arg(long)]
    no_ray_lanes: bool,
    /// Also write the triangles and ray sets as little-endian f32 files into this folder.
    #[arg(long, value_name = "DIR")]
    write_rays: Option<PathBuf>,
}

/// `wavepath rays`: traces every ray set with every thread count, a warm-up and then
/// `--reps` timed runs, and prints the best and median throughput.
pub fn rays_command(args: RaysArgs) -> Result<()> {
    if args.reps == 0 {
        bail!("--reps must be positive");
    }
    let overrides = Overrides {
        bvh: Some(args.bvh),
        ray_lanes: Some(!args.no_ray_lanes),
        ..Default::default()
    };
    let prepared = prepare_showing_progress(&args.scene, &overrides)?;
    let world = &prepared.world;
    let sets = wavepath::raybench::ray_sets(world, args.rays, args.seed)?;
    if let Some(dir) = &args.write_rays {
        wavepath::raybench::write_rays(dir, world, &sets)?;
    }
    for set in &sets {
        for &threads in &args.threads {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .context("cannot start the worker threads")?;
            let _warm_up = wavepath::raybench::trace(world, set, &pool);
            let runs: Vec<(f64, usize)> = (0..args.reps)
                .map(|_| wavepath::raybench::trace(world, set, &pool))
                .collect();
            let mut seconds: Vec<f64> = runs.iter().map(|r| r.0).collect();
            seconds.sort_by(f64::total_cmp);
            let (best, median) = (seconds[0], seconds[seconds.len() / 2]);
            let n = set.origins.len();
            let bvh8_leaves = match &world.tracer.accel {
                wavepath_stages::accel::tracer::Accel::Bvh8(bvh) => {
                    Some(bvh.leaves_of_one_and_two_packets())
                }
                _ => None,
            };
            println!(
                "{}",
                serde_json::json!({
                    "tracer": "wavepath",
                    "mesh": prepared.scene.name,
                    "triangles": world.tracer.triangles.len(),
                    "build_s": world.build_time.as_secs_f64(),
                    "bvh": args.bvh.name(),
                    "bvh8_leaves_of_1_and_2_packets": bvh8_leaves,
                    "rays": set.name,
                    "query": set.query.name(),
                    "threads": threads,
                    "n": n,
                    "best_s": best,
                    "median_s": median,
                    "mrays_s": n as f64 / best / 1e6,
                    "median_mrays_s": n as f64 / median / 1e6,
                    "hit_or_occluded_frac": runs[0].1 as f64 / n as f64,
                })
            );
        }
    }
    Ok(())
}
