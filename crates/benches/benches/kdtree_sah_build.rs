//! Single-threaded SAH kd-tree build times (O(N log N) sweep, O(N log² N), binned) on the
//! shared scenes. Scenes come from `$ACCEL_SCENES` (default `/work/shared/scenes`); missing ones
//! are skipped. Embree's build is timed by the harness (`accel-bench`), not here.

use accel_core::structures::kdtree::params::{BuildAlgo, KdParams};
use accel_core::structures::kdtree::sah::build_sah;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::path::PathBuf;
use std::time::Duration;

fn scenes_dir() -> PathBuf {
    std::env::var_os("ACCEL_SCENES")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/work/shared/scenes"))
}

fn bench(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("rayon pool");
    let mut g = c.benchmark_group("kdtree_sah_build_1thread");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(10));
    for name in ["stanford_bunny", "sponza_dabrovic", "conference"] {
        let path = scenes_dir().join(format!("{name}.obj"));
        let scene = match accel_core::obj::load_obj(&path) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("skipping {name}: {e}");
                continue;
            }
        };
        for algo in [BuildAlgo::SahNlogn, BuildAlgo::SahNlog2n, BuildAlgo::Binned] {
            let p = KdParams {
                build: algo,
                ..KdParams::WALD_HAVRAN
            };
            g.bench_with_input(BenchmarkId::new(algo.name(), name), &scene, |b, s| {
                b.iter(|| pool.install(|| build_sah(s, &p)))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
