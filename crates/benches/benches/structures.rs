//! Criterion benchmarks of the hot paths of every registered structure: build, closest hit and
//! any hit, on a small and a medium scene, with Embree 4 (fast mode, threads=1, high quality,
//! `rtcIntersect1` / `rtcOccluded1`) as the baseline row `embree`.
//!
//! `cargo bench -p accel-benches --bench structures` runs everything;
//! `cargo bench -p accel-benches --bench structures -- closest/bunny_lowres` one group (criterion
//! filters by name); `-- --test` runs every benchmark once (a smoke test).
//!
//! - **Structures** come from the registry (`accel_core::registry::structures()`), each with its
//!   default spec, so a newly registered structure takes part without touching this file. One
//!   that answers `BuildError::NotApplicable` for a scene (the 2-D structures on meshes) is
//!   skipped, with a note on stderr. Brute-force references (names starting with `bruteforce`)
//!   are skipped on the medium scenes: there they would measure only the triangle count.
//! - **Scenes**: small = `bunny_lowres` (bench-scenes) and, 2-D, `segments2d:n=2000,seed=3`;
//!   medium = `../shared/scenes/stanford_bunny.obj` when present, else the procedural
//!   `sphere:tris=100000` (stderr says which), and, 2-D, `floorplan2d:rooms=4096,seed=1`.
//!   Every structure the registry builds on a scene is benched on it (the 3-D structures also
//!   run on the 2-D scenes, whose walls are ordinary triangles).
//! - **Groups**: `build/<scene>/<structure>`, `closest/<scene>/<structure>` (4096 primary rays
//!   per iteration) and `any/<scene>/<structure>` (4096 shadow rays towards the default light),
//!   throughput in rays. Rays come from `accel_core::rays::generate_with` with the scene's
//!   manifest camera, seed 1; secondary rays start from the default kd-tree's hits (brute force
//!   where the kd-tree does not build), never from Embree's.
//! - **Timing**: builds run in a one-thread rayon pool (Embree's device has one thread too), and
//!   the built structure is dropped outside the timed region. Tracing is the single-thread batch
//!   facade (`intersect_batch` / `occluded_batch`). Defaults are `sample_size(10)`, half a second
//!   of warm-up and two seconds of measurement per benchmark; criterion's own flags
//!   (`--sample-size`, `--measurement-time`, `--warm-up-time`) override them. HTML plots are
//!   off (drawing them doubled the run time); `-- --plotting-backend plotters` turns them on.
//! - **Lazily built structures** (`lazy_stats()` is `Some` after the build: `ray5d`, which makes
//!   its nodes while rays are traced): `build/…/ray5d` times the build the registry does, i.e.
//!   the eager build of the six roots only; `closest/…/ray5d` and `any/…/ray5d` time a tree of
//!   their own, built afresh and warmed by one untimed pass over the very rays measured, so the
//!   timed passes make no nodes and measure the grown tree (the cold first pass, splits
//!   included, is what `accel-bench run` records as `lazy.cold_seconds`).
//!
//! No timing is asserted anywhere; the numbers are criterion's.

use accel_core::rays::{generate_with, RayConfig, RayKind, RaySet};
use accel_core::registry::{build_spec, structures};
use accel_core::{AccelSpec, BuildError, DynAccel, Hit, Scene, SpecError};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use oracle::embree::{EmbreeConfig, EmbreeDevice, EmbreeScene, Quality};
use rayon::ThreadPool;
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

/// Rays per iteration of the closest-hit and any-hit benchmarks.
const RAYS: usize = 4096;
/// Seed of every ray set.
const SEED: u64 = 1;
/// Embree's build quality (the harness's default, `--quality high`).
const EMBREE_QUALITY: Quality = Quality::High;

/// A scene to bench on.
struct BenchScene {
    /// The `<scene>` part of the benchmark names.
    label: String,
    /// The scene.
    scene: Arc<Scene>,
    /// Its manifest camera, if any.
    config: RayConfig,
    /// Medium scenes skip the brute-force references.
    medium: bool,
}

/// The repository root (two levels above this crate).
fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Resolve a scene argument (manifest name, procedural spec or OBJ path) against bench-scenes.
fn load(label: &str, arg: &str, medium: bool) -> BenchScene {
    let r = accel_core::catalog::resolve(arg, &repo_root().join("bench-scenes"))
        .unwrap_or_else(|e| panic!("scene {arg}: {e}"));
    eprintln!(
        "structures bench: scene {label} = {arg} ({} triangles{})",
        r.scene.num_triangles(),
        if r.scene.planar().is_some() {
            ", 2-D"
        } else {
            ""
        }
    );
    BenchScene {
        label: label.to_string(),
        scene: Arc::new(r.scene),
        config: RayConfig {
            camera: r.camera,
            light: None,
        },
        medium,
    }
}

/// The small and medium scenes, 3-D and 2-D.
fn scenes() -> Vec<BenchScene> {
    let small = load("bunny_lowres", "bunny_lowres", false);
    let small_2d = load("segments2d_2000", "segments2d:n=2000,seed=3", false);
    let bunny = repo_root().join("../shared/scenes/stanford_bunny.obj");
    let medium = if bunny.is_file() {
        load("stanford_bunny", &display(&bunny), true)
    } else {
        eprintln!(
            "structures bench: {} not found; the medium scene is the procedural sphere:tris=100000",
            display(&bunny)
        );
        load("sphere_100k", "sphere:tris=100000", true)
    };
    let medium_2d = load("floorplan2d_4096", "floorplan2d:rooms=4096,seed=1", true);
    vec![small, small_2d, medium, medium_2d]
}

/// A path for messages, normalised where possible.
fn display(p: &Path) -> String {
    p.canonicalize()
        .unwrap_or_else(|_| p.to_path_buf())
        .display()
        .to_string()
}

/// Embree device of the baseline: AVX2, one thread, fast mode.
fn device() -> EmbreeDevice {
    EmbreeDevice::new(&EmbreeConfig {
        isa: "avx2".into(),
        threads: 1,
        quality: EMBREE_QUALITY,
        robust: false,
    })
    .expect("Embree device")
}

/// Build `spec` on `scene` in `pool`; `None` (with a note) when it does not apply to the scene.
fn try_build(pool: &ThreadPool, spec: &AccelSpec, bs: &BenchScene) -> Option<Box<dyn DynAccel>> {
    match pool.install(|| build_spec(spec, bs.scene.clone())) {
        Ok(acc) => Some(acc),
        Err(SpecError::Build {
            error: BuildError::NotApplicable(why),
            ..
        }) => {
            eprintln!("structures bench: {} skipped on {}: {why}", spec, bs.label);
            None
        }
        Err(e) => panic!("{spec} on {}: {e}", bs.label),
    }
}

/// The structure that supplies primary hits for shadow rays: the default kd-tree, else brute force.
fn ray_generator(pool: &ThreadPool, bs: &BenchScene) -> Box<dyn DynAccel> {
    ["kdtree", "bruteforce"]
        .iter()
        .find_map(|name| try_build(pool, &name.parse().expect("a spec"), bs))
        .expect("a ray generator")
}

/// One pass over `rays` with the query they are for.
fn trace(acc: &dyn DynAccel, rays: &RaySet, hits: &mut [Option<Hit>], occluded: &mut [bool]) {
    if rays.any_hit {
        acc.occluded_batch(&rays.rays, occluded);
    } else {
        acc.intersect_batch(&rays.rays, hits);
    }
}

/// Every benchmark of one scene.
fn bench_scene(c: &mut Criterion, pool: &ThreadPool, dev: &EmbreeDevice, bs: &BenchScene) {
    // Registry order; brute force left out on medium scenes, not-applicable structures skipped.
    let mut built: Vec<(AccelSpec, Box<dyn DynAccel>)> = Vec::new();
    for info in structures() {
        let spec: AccelSpec = info.name.parse().expect("registered names are specs");
        if bs.medium && info.name.starts_with("bruteforce") {
            eprintln!(
                "structures bench: {} skipped on {}: brute force on a medium scene measures only N",
                info.name, bs.label
            );
            continue;
        }
        if let Some(acc) = try_build(pool, &spec, bs) {
            built.push((spec, acc));
        }
    }
    let embree = EmbreeScene::build(dev, &bs.scene, EMBREE_QUALITY, false).expect("Embree scene");

    let mut g = c.benchmark_group(format!("build/{}", bs.label));
    for (spec, _) in &built {
        g.bench_function(spec.to_string(), |b| {
            b.iter_with_large_drop(|| {
                pool.install(|| build_spec(spec, black_box(bs.scene.clone())).expect("built once"))
            })
        });
    }
    g.bench_function("embree", |b| {
        b.iter_with_large_drop(|| {
            EmbreeScene::build(dev, black_box(&bs.scene), EMBREE_QUALITY, false)
                .expect("built once")
        })
    });
    g.finish();

    let generator = ray_generator(pool, bs);
    for (group, kind) in [("closest", RayKind::Primary), ("any", RayKind::Shadow)] {
        let rays = generate_with(kind, &bs.scene, RAYS, SEED, generator.as_ref(), &bs.config)
            .unwrap_or_else(|e| panic!("{} rays on {}: {e}", kind.name(), bs.label));
        let mut hits: Vec<Option<Hit>> = vec![None; rays.rays.len()];
        let mut occluded = vec![false; rays.rays.len()];
        // A lazily built structure gets a tree of its own, grown by one pass over these rays.
        let fresh: Vec<Option<Box<dyn DynAccel>>> = built
            .iter()
            .map(|(spec, acc)| {
                acc.lazy_stats().map(|_| {
                    let warm = try_build(pool, spec, bs).expect("built once");
                    trace(warm.as_ref(), &rays, &mut hits, &mut occluded);
                    // The timed passes must find every node they reach already made.
                    let grown = warm.lazy_stats().map(|s| s.nodes);
                    trace(warm.as_ref(), &rays, &mut hits, &mut occluded);
                    assert_eq!(
                        warm.lazy_stats().map(|s| s.nodes),
                        grown,
                        "{spec} on {}: a second pass over the same rays made nodes",
                        bs.label
                    );
                    warm
                })
            })
            .collect();
        let mut g = c.benchmark_group(format!("{group}/{}", bs.label));
        g.throughput(Throughput::Elements(rays.rays.len() as u64));
        let rows = built
            .iter()
            .zip(&fresh)
            .map(|((spec, acc), warm)| (spec.to_string(), warm.as_deref().unwrap_or(acc.as_ref())))
            .chain([("embree".to_string(), &embree as &dyn DynAccel)]);
        for (name, acc) in rows {
            g.bench_function(name, |b| {
                b.iter(|| trace(acc, black_box(&rays), &mut hits, &mut occluded))
            });
        }
        g.finish();
        black_box((&hits, &occluded));
    }
}

/// Every scene in turn (one scene's structures are dropped before the next scene's are built).
fn bench_structures(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("one-thread rayon pool");
    let dev = device();
    for bs in scenes() {
        bench_scene(c, &pool, &dev, &bs);
    }
}

criterion_group! {
    name = benches;
    // No HTML plots by default: drawing them with the plotters backend took about as long as
    // the measurements. `-- --plotting-backend plotters` (or `gnuplot`) turns them back on.
    config = Criterion::default()
        .without_plots()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    targets = bench_structures
}
criterion_main!(benches);
