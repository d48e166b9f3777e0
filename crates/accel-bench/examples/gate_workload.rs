//! The workloads of one structure for the CI gate's instruction-count tier: build one structure
//! and trace one or more ray sets on one thread, with the build alone inside [`gate_build`] and
//! each ray kind's trace alone inside its own function ([`gate_trace_primary`],
//! [`gate_trace_diffuse`], [`gate_trace_shadow`], [`gate_trace_random`]), so that one callgrind
//! run counts each by itself (`scripts/instructions.sh`):
//!
//! ```text
//! valgrind --tool=callgrind --collect-atstart=no --toggle-collect='gate_workload::gate_build' \
//!     --toggle-collect='gate_workload::gate_trace_*' \
//!     target/release/examples/gate_workload bunny_lowres kdtree primary,diffuse,shadow 512
//! callgrind_annotate --inclusive=yes callgrind.out.PID | grep gate_workload::gate_
//! ```
//!
//! gives every count from one run: each is the inclusive cost of the call to that function, and
//! they add up to everything collected. (Splitting with `--dump-before`/`--dump-after` on the
//! same functions does not work with valgrind 3.19: one of the two parts comes out empty.) One
//! process per structure rather than per ray kind: valgrind's start-up, the scene and the ray
//! generator are paid once for the three kinds (docs/ci.md).
//!
//! Usage: `gate_workload SCENE SPEC KINDS COUNT`, KINDS a comma-separated list of
//! `primary|shadow|diffuse|random` (each at most once) or `none` (the build only).
//!
//! - `SCENE` is resolved by `accel_core::catalog::resolve` against the shipped `bench-scenes/`
//!   (manifest name, procedural spec or OBJ path), whatever `ACCEL_BENCH_SCENES` says.
//! - The ray sets are the harness's (`accel-bench validate` and `run`): `rays::generate_with`,
//!   seed 1, the manifest camera, secondary rays from the default kd-tree's hits (brute force
//!   where the kd-tree does not build). They are made after the build, outside every counted
//!   function: the build runs right after the scene is loaded.
//! - Each kind is traced by a structure built for it (the first kind by the one [`gate_build`]
//!   counted, the others by a rebuild outside the counted functions): every ray, closest hit for
//!   primary/diffuse/random, any hit for shadow, through the single-thread batch facade. A lazily
//!   built structure (`ray5d`) makes nodes while it traces; its trace count includes them, from a
//!   fresh structure for every kind (the cold pass, as `run` measures it).
//! - Everything runs on the main thread: the global rayon pool is this one thread, so the
//!   builds' `rayon::join`s run inline and no other thread exists to perturb the counts.
//!
//! Prints one line per kind: scene, triangles, structure, rays and hits (the answers are not
//! checked here; `validate` and the tests do that).

use accel_core::rays::{RayConfig, RayKind, RaySet};
use accel_core::{AccelSpec, BuildError, DynAccel, Hit, Ray, Scene, SpecError};
use std::path::Path;
use std::sync::Arc;

/// The build, alone: what `--toggle-collect='gate_workload::gate_build'` counts.
#[inline(never)]
fn gate_build(spec: &AccelSpec, scene: Arc<Scene>) -> Result<Box<dyn DynAccel>, SpecError> {
    accel_core::registry::build_spec(spec, scene)
}

/// One kind's trace: every ray of the set, closest hit into `hits` or any hit into `occluded`
/// (both preallocated by the caller, so no allocation is counted). Called only from the
/// `gate_trace_*` functions, whose inclusive counts are the traces.
#[inline(always)]
fn trace(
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

/// The trace functions, one per ray kind (distinct symbols, so callgrind counts each alone). Each
/// passes its own constant through `black_box`, so the bodies differ and the compiler cannot merge
/// the four into one symbol (identical bodies were merged: every trace was counted under one
/// name).
macro_rules! trace_fns {
    ($($name:ident: $kind:literal),*) => {
        $(
            #[doc = concat!("The ", $kind, " rays' trace, alone: what `--toggle-collect='gate_workload::", stringify!($name), "'` counts.")]
            #[inline(never)]
            fn $name(
                acc: &dyn DynAccel,
                rays: &[Ray],
                any_hit: bool,
                hits: &mut [Option<Hit>],
                occluded: &mut [bool],
            ) {
                std::hint::black_box($kind);
                trace(acc, rays, any_hit, hits, occluded)
            }
        )*
        /// The counted trace function of a ray kind.
        fn trace_fn(kind: RayKind) -> TraceFn {
            match kind.name() {
                $($kind => $name,)*
                other => unreachable!("no trace function for ray kind {other}"),
            }
        }
    };
}

/// A counted trace function.
type TraceFn = fn(&dyn DynAccel, &[Ray], bool, &mut [Option<Hit>], &mut [bool]);

trace_fns!(
    gate_trace_primary: "primary",
    gate_trace_diffuse: "diffuse",
    gate_trace_shadow: "shadow",
    gate_trace_random: "random"
);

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

fn main() -> Result<(), Box<dyn std::error::Error>> {
    const USAGE: &str =
        "usage: gate_workload SCENE SPEC KINDS COUNT (KINDS: primary,diffuse,shadow,random or none)";
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 5 {
        return Err(USAGE.into());
    }
    let spec: AccelSpec = args[2].parse()?;
    let mut kinds: Vec<RayKind> = Vec::new();
    if args[3] != "none" {
        for k in args[3].split(',') {
            let kind: RayKind = k.parse()?;
            if kinds.contains(&kind) {
                return Err(format!("ray kind {k} given twice; {USAGE}").into());
            }
            kinds.push(kind);
        }
    }
    let count: usize = args[4].parse()?;
    // One thread in all: the main thread is the global pool's only worker.
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .use_current_thread()
        .build_global()?;

    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../bench-scenes");
    let resolved = accel_core::catalog::resolve(&args[1], &dir)?;
    let scene = Arc::new(resolved.scene);
    // The build first, right after the scene is loaded.
    let mut acc = Some(gate_build(&spec, scene.clone())?);
    let sets: Vec<RaySet> = if kinds.is_empty() {
        Vec::new()
    } else {
        let gen = ray_generator(&scene)?;
        let cfg = RayConfig {
            camera: resolved.camera,
            light: None,
        };
        kinds
            .iter()
            .map(|&kind| {
                accel_core::rays::generate_with(kind, &scene, count, 1, gen.as_ref(), &cfg)
            })
            .collect::<Result<_, _>>()?
    };
    let head = format!("{} ({} tris), {spec}", scene.name(), scene.num_triangles());
    if sets.is_empty() {
        println!("{head}");
    }
    for (&kind, set) in kinds.iter().zip(&sets) {
        // A fresh structure for every kind after the first, built outside the counted functions.
        let structure = match acc.take() {
            Some(a) => a,
            None => accel_core::registry::build_spec(&spec, scene.clone())?,
        };
        let n = set.rays.len();
        let mut hits: Vec<Option<Hit>> = vec![None; n];
        let mut occluded = vec![false; n];
        trace_fn(kind)(
            structure.as_ref(),
            &set.rays,
            set.any_hit,
            &mut hits,
            &mut occluded,
        );
        let found = if set.any_hit {
            occluded.iter().filter(|o| **o).count()
        } else {
            hits.iter().filter(|h| h.is_some()).count()
        };
        println!("{head}: {n} {} rays, {found} hits", kind.name());
    }
    Ok(())
}
