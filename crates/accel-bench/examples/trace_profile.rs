//! Build one structure and trace one ray set on one thread, for profilers: `perf record` or
//! `valgrind --tool=callgrind --toggle-collect='*trace_profile*trace_all*'` counts the trace alone
//! (see `scripts/profile.sh`). Prints the per-ray counters so instructions per node step and per
//! triangle test can be derived.
//!
//! Usage: `trace_profile SCENE SPEC primary|shadow|diffuse|random COUNT [REPEATS]`.

use accel_core::rays::RayKind;
use accel_core::{AccelSpec, Counts, DynAccel, Hit, Ray};
use std::sync::Arc;
use std::time::Instant;

#[inline(never)]
fn trace_all(acc: &dyn DynAccel, rays: &[Ray], any: bool) -> usize {
    if any {
        let mut o = vec![false; rays.len()];
        acc.occluded_batch(rays, &mut o);
        o.iter().filter(|x| **x).count()
    } else {
        let mut o: Vec<Option<Hit>> = vec![None; rays.len()];
        acc.intersect_batch(rays, &mut o);
        o.iter().filter(|x| x.is_some()).count()
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 5 {
        return Err(
            "usage: trace_profile SCENE SPEC primary|shadow|diffuse|random COUNT [REPEATS]".into(),
        );
    }
    let dir = accel_core::catalog::default_scene_dir();
    let scene = Arc::new(accel_core::catalog::resolve_scene(&args[1], &dir)?);
    let spec: AccelSpec = args[2].parse()?;
    let kind: RayKind = args[3].parse()?;
    let count: usize = args[4].parse()?;
    let repeats: usize = args.get(5).map(|r| r.parse()).transpose()?.unwrap_or(1);
    let t = Instant::now();
    let acc = accel_core::registry::build_spec(&spec, scene.clone())?;
    let build = t.elapsed().as_secs_f64();
    let gen = accel_core::registry::build_spec(&"kdtree".parse()?, scene.clone())?;
    let set = accel_core::rays::generate(kind, &scene, count, 1, gen.as_ref())?;
    let t = Instant::now();
    let mut hits = 0;
    for _ in 0..repeats {
        hits = trace_all(acc.as_ref(), &set.rays, set.any_hit);
    }
    let secs = t.elapsed().as_secs_f64() / repeats as f64;
    let mut counts = vec![Counts::default(); set.rays.len()];
    if set.any_hit {
        let mut o = vec![false; set.rays.len()];
        acc.occluded_counted(&set.rays, &mut o, &mut counts);
    } else {
        let mut o = vec![None; set.rays.len()];
        acc.intersect_counted(&set.rays, &mut o, &mut counts);
    }
    let n = counts.len().max(1) as f64;
    let mean = |f: fn(&Counts) -> u32| counts.iter().map(|c| f(c) as f64).sum::<f64>() / n;
    println!(
        "{} on {} ({} tris): build {:.3} s; {} {} rays, {} hits, {:.1} ns/ray; per ray: nodes {:.2}, leaves {:.2}, prims {:.2}, cells {:.2}",
        args[2],
        scene.name(),
        scene.num_triangles(),
        build,
        set.rays.len(),
        kind.name(),
        hits,
        secs * 1e9 / n,
        mean(|c| c.nodes),
        mean(|c| c.leaves),
        mean(|c| c.prims),
        mean(|c| c.cells),
    );
    Ok(())
}
