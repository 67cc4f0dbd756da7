//! The sampler's 2D points, as the shade and generate stages draw them for a group of eight
//! paths: the independent hash, the Sobol pair one path at a time, and the Sobol pair in
//! eight lanes (`rng::uniform2_lanes`, which the all-diffuse shade stage and generate use).
//! Each iteration draws the first-bounce light point of 4096 paths (512 groups of eight), the
//! keys of a 16×16 tile × 16 samples, as in one default batch.
//!
//! Run: `cargo bench --bench sampler`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use wavepath_stages::sampling::rng::{SamplerKind, dim, sample_key, uniform2, uniform2_lanes};

/// Paths per iteration: one default batch.
const PATHS: usize = 4096;

/// The keys of a batch under `sampler`: pixels of a 16×16 tile, 16 samples each.
fn keys(sampler: SamplerKind) -> Vec<[u64; 8]> {
    let keys: Vec<u64> = (0..PATHS as u32)
        .map(|slot| sample_key(sampler, 7, 1000 + slot % 256, slot / 256))
        .collect();
    keys.chunks_exact(8)
        .map(|group| std::array::from_fn(|lane| group[lane]))
        .collect()
}

fn sampler(c: &mut Criterion) {
    let light = dim::at_bounce(0, dim::LIGHT_U);
    let mut group = c.benchmark_group("light_point_of_4096_paths");
    group.throughput(Throughput::Elements(PATHS as u64));
    for (name, sampler) in [
        ("independent", SamplerKind::Independent),
        ("sobol", SamplerKind::Sobol),
    ] {
        let groups = keys(sampler);
        group.bench_function(format!("{name}_one_path_at_a_time"), |b| {
            b.iter(|| {
                let mut sum = 0.0f32;
                for keys in &groups {
                    for &key in keys {
                        let [u, v] = uniform2(black_box(key), light);
                        sum += u + v;
                    }
                }
                sum
            })
        });
        group.bench_function(format!("{name}_eight_lanes"), |b| {
            b.iter(|| {
                let mut sum = 0.0f32;
                for keys in &groups {
                    let [u, v] = uniform2_lanes(black_box(keys), light);
                    sum += (u + v).to_array().iter().sum::<f32>();
                }
                sum
            })
        });
    }
    group.finish();
}

criterion_group!(benches, sampler);
criterion_main!(benches);
