//! Criterion benchmarks of issue #3: kd-tree build time and single-thread closest-hit / any-hit
//! throughput against Embree 4 (threads=1, fast mode, `rtcIntersect1` / `rtcOccluded1`) on the same
//! rays, on stanford_bunny, sponza_dabrovic and conference from ../shared/scenes.
//!
//! `cargo bench -p accel-benches --bench kdtree`; `KD_BENCH_SCENES=a.obj,b.obj` picks other files,
//! `KD_BENCH_SPEC` another kd-tree spec (default `kdtree`), `KD_BENCH_RAYS` the ray count.

use accel_core::rays::{generate, RayKind};
use accel_core::{AccelSpec, DynAccel, Hit, Scene};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use oracle::embree::{EmbreeConfig, EmbreeDevice, EmbreeScene, Quality};
use std::hint::black_box;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

fn scenes() -> Vec<Arc<Scene>> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes");
    let names = std::env::var("KD_BENCH_SCENES")
        .unwrap_or_else(|_| "stanford_bunny.obj,sponza_dabrovic.obj,conference.obj".into());
    names
        .split(',')
        .map(|n| {
            let p = if n.contains('/') {
                PathBuf::from(n)
            } else {
                root.join(n)
            };
            Arc::new(accel_core::obj::load_obj(&p).unwrap_or_else(|e| panic!("{e}")))
        })
        .collect()
}

fn spec() -> AccelSpec {
    std::env::var("KD_BENCH_SPEC")
        .unwrap_or_else(|_| "kdtree".into())
        .parse()
        .expect("KD_BENCH_SPEC is a structure spec")
}

fn ray_count() -> usize {
    std::env::var("KD_BENCH_RAYS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(16384)
}

fn device() -> EmbreeDevice {
    EmbreeDevice::new(&EmbreeConfig {
        isa: "avx2".into(),
        threads: 1,
        quality: Quality::High,
        robust: false,
    })
    .expect("Embree device")
}

fn bench_build(c: &mut Criterion) {
    let dev = device();
    let spec = spec();
    let mut g = c.benchmark_group("build");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    for scene in scenes() {
        g.bench_with_input(BenchmarkId::new("kdtree", scene.name()), &scene, |b, s| {
            b.iter(|| black_box(accel_core::registry::build_spec(&spec, s.clone()).unwrap()))
        });
        g.bench_with_input(
            BenchmarkId::new("embree-high", scene.name()),
            &scene,
            |b, s| b.iter(|| black_box(EmbreeScene::build(&dev, s, Quality::High, false).unwrap())),
        );
    }
    g.finish();
}

fn bench_trace(c: &mut Criterion) {
    let dev = device();
    let spec = spec();
    for (group, kind) in [
        ("closest-diffuse", RayKind::Diffuse),
        ("any-shadow", RayKind::Shadow),
    ] {
        let mut g = c.benchmark_group(group);
        g.sample_size(10).measurement_time(Duration::from_secs(10));
        for scene in scenes() {
            let kd = accel_core::registry::build_spec(&spec, scene.clone()).unwrap();
            let em = EmbreeScene::build(&dev, &scene, Quality::High, false).unwrap();
            let rays = generate(kind, &scene, ray_count(), 1, kd.as_ref()).unwrap();
            g.throughput(Throughput::Elements(rays.rays.len() as u64));
            for (name, acc) in [("kdtree", kd.as_ref()), ("embree", &em as &dyn DynAccel)] {
                g.bench_with_input(BenchmarkId::new(name, scene.name()), &rays, |b, r| {
                    if r.any_hit {
                        let mut out = vec![false; r.rays.len()];
                        b.iter(|| acc.occluded_batch(&r.rays, black_box(&mut out)))
                    } else {
                        let mut out: Vec<Option<Hit>> = vec![None; r.rays.len()];
                        b.iter(|| acc.intersect_batch(&r.rays, black_box(&mut out)))
                    }
                });
            }
        }
        g.finish();
    }
}

criterion_group!(benches, bench_build, bench_trace);
criterion_main!(benches);
