//! One frame of the Cornell box, 256×256 at a few spp, through the whole pipeline, for each
//! estimator. Throughput is reported in paths (pixels × spp).
//!
//! Run: `cargo bench --bench frame`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::path::Path;
use std::time::Duration;
use wavepath::pipeline::render;
use wavepath::prepare::{Overrides, prepare};
use wavepath_stages::estimator::EstimatorKind;

const SPP: u32 = 4;

fn frame(c: &mut Criterion) {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box/scene.toml");
    let mut group = c.benchmark_group("cornell_box_256x256");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(8));
    group.throughput(Throughput::Elements(256 * 256 * u64::from(SPP)));
    for estimator in EstimatorKind::SINGLE_PATH {
        let overrides = Overrides {
            spp: Some(SPP),
            estimator: Some(estimator),
            ..Default::default()
        };
        let Ok(prepared) = prepare(&scene, &overrides, |_| {}) else {
            panic!("the Cornell box scene must load");
        };
        group.bench_function(format!("{}_{SPP}spp", estimator.name()), |b| {
            b.iter(|| render(&prepared.world, &prepared.settings, |_| {}).map(|out| out.paths))
        });
    }
    group.finish();
}

criterion_group!(benches, frame);
criterion_main!(benches);
