//! One workload of the CI gate's instruction-count tier: build one structure and trace one ray
//! set on one thread, with the build alone inside [`gate_build`] and the trace alone inside
//! [`gate_trace`], so that callgrind counts each by itself (`scripts/instructions.sh`):
//!
//! ```text
//! valgrind --tool=callgrind --collect-atstart=no \
//!     --toggle-collect='gate_workload::gate_build' --toggle-collect='gate_workload::gate_trace' \
//!     target/release/examples/gate_workload bunny_lowres kdtree primary 512 trace
//! callgrind_annotate --inclusive=yes callgrind.out.PID | grep gate_workload::gate_
//! ```
//!
//! gives both counts from one run: each is the inclusive cost of the call to that function, and
//! the two add up to everything collected. (Splitting with `--dump-before`/`--dump-after` on
//! the same functions does not work with valgrind 3.19: one of the two parts comes out empty.)
//!
//! Usage: `gate_workload SCENE SPEC primary|shadow|diffuse|random COUNT build|trace`.
//!
//! - `SCENE` is resolved by `accel_core::catalog::resolve` against the shipped `bench-scenes/`
//!   (manifest name, procedural spec or OBJ path), whatever `ACCEL_BENCH_SCENES` says.
//! - The ray set is the harness's (`accel-bench validate` and `run`): `rays::generate_with`,
//!   seed 1, the manifest camera, secondary rays from the default kd-tree's hits (brute force
//!   where the kd-tree does not build). It is made after the build, outside both functions: the
//!   build runs right after the scene is loaded, from the same process state for every ray kind.
//! - MODE `build` loads the scene and runs [`gate_build`] only (no rays are made); `trace` also
//!   makes the rays and runs [`gate_trace`] on the structure just built: every ray, closest hit
//!   for primary/diffuse/random, any hit for shadow, through the single-thread batch facade.
//! - Everything runs on the main thread: the global rayon pool is this one thread, so the
//!   builds' `rayon::join`s run inline and no other thread exists to perturb the counts.
//! - A lazily built structure (`ray5d`) makes nodes while it traces; its trace count includes
//!   them (a fresh structure per process, as `run` measures the cold pass).
//!
//! Prints one line: scene, triangles, structure, rays and hits (the answers are not checked here;
//! `validate` and the tests do that).

use accel_core::rays::{RayConfig, RayKind, RaySet};
use accel_core::{AccelSpec, BuildError, DynAccel, Hit, Ray, Scene, SpecError};
use std::path::Path;
use std::sync::Arc;

/// The build, alone: what `--toggle-collect='gate_workload::gate_build'` counts.
#[inline(never)]
fn gate_build(spec: &AccelSpec, scene: Arc<Scene>) -> Result<Box<dyn DynAccel>, SpecError> {
    accel_core::registry::build_spec(spec, scene)
}

/// The trace, alone: every ray of the set, closest hit into `hits` or any hit into `occluded`
/// (both preallocated by the caller, so no allocation is counted here).
#[inline(never)]
fn gate_trace(
    acc: &dyn DynAccel,
    rays: &[Ray],
    any_hit: bool,
    hits: &mut [Option<Hit>],
    occluded: &mut [bool],
) {
    if any_hit {
        acc.occluded_batch(rays, occluded);
    } else {
        acc.intersect_batch(rays, hits);
    }
}

/// The harness's ray generator: the default kd-tree, else brute force.
fn ray_generator(scene: &Arc<Scene>) -> Result<Box<dyn DynAccel>, SpecError> {
    match accel_core::registry::build_spec(&"kdtree".parse()?, scene.clone()) {
        Err(SpecError::Build {
            error: BuildError::NotApplicable(_),
            ..
        }) => accel_core::registry::build_spec(&"bruteforce".parse()?, scene.clone()),
        other => other,
    }
}

/// What a run does after loading the scene.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// The build only.
    Build,
    /// Rays, build, trace.
    Trace,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    const USAGE: &str =
        "usage: gate_workload SCENE SPEC primary|shadow|diffuse|random COUNT build|trace";
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 6 {
        return Err(USAGE.into());
    }
    let spec: AccelSpec = args[2].parse()?;
    let kind: RayKind = args[3].parse()?;
    let count: usize = args[4].parse()?;
    let mode = match args[5].as_str() {
        "build" => Mode::Build,
        "trace" => Mode::Trace,
        m => return Err(format!("unknown MODE {m:?}; {USAGE}").into()),
    };
    // One thread in all: the main thread is the global pool's only worker.
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .use_current_thread()
        .build_global()?;

    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../bench-scenes");
    let resolved = accel_core::catalog::resolve(&args[1], &dir)?;
    let scene = Arc::new(resolved.scene);
    // The build first, so that it starts from the same process state whatever the ray kind
    // (malloc's paths depend on what was allocated before).
    let acc = gate_build(&spec, scene.clone())?;
    let set: Option<RaySet> = match mode {
        Mode::Build => None,
        Mode::Trace => {
            let gen = ray_generator(&scene)?;
            let cfg = RayConfig {
                camera: resolved.camera,
                light: None,
            };
            Some(accel_core::rays::generate_with(
                kind,
                &scene,
                count,
                1,
                gen.as_ref(),
                &cfg,
            )?)
        }
    };
    let (n, any_hit) = set
        .as_ref()
        .map_or((0, false), |s| (s.rays.len(), s.any_hit));
    let mut hits: Vec<Option<Hit>> = vec![None; n];
    let mut occluded = vec![false; n];

    let mut line = format!("{} ({} tris), {spec}", scene.name(), scene.num_triangles());
    if let Some(set) = &set {
        gate_trace(acc.as_ref(), &set.rays, any_hit, &mut hits, &mut occluded);
        let found = if any_hit {
            occluded.iter().filter(|o| **o).count()
        } else {
            hits.iter().filter(|h| h.is_some()).count()
        };
        line += &format!(": {n} {} rays, {found} hits", kind.name());
    }
    println!("{line}");
    Ok(())
}
