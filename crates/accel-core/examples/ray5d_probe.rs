//! Probe: cold (lazy build inside tracing) and warm trace times of `ray5d` specs on one scene and
//! ray kind, with the tree's statistics. `cargo run --release --example ray5d_probe -- SCENE KIND
//! COUNT SPEC...` (SCENE as `accel-bench` takes it, relative to the repository root).

use accel_core::rays::{RayConfig, RayKind};
use accel_core::{AccelSpec, DynAccel};
use std::sync::Arc;
use std::time::Instant;

fn trace(a: &dyn DynAccel, rays: &accel_core::rays::RaySet) -> f64 {
    let t = Instant::now();
    if rays.any_hit {
        let mut o = vec![false; rays.rays.len()];
        a.occluded_batch(&rays.rays, &mut o);
    } else {
        let mut o = vec![None; rays.rays.len()];
        a.intersect_batch(&rays.rays, &mut o);
    }
    t.elapsed().as_secs_f64()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let dir = std::path::Path::new("bench-scenes");
    let r = accel_core::catalog::resolve(&args[1], dir)?;
    let scene = Arc::new(r.scene);
    let kind: RayKind = args[2].parse()?;
    let count: usize = args[3].parse()?;
    let cfg = RayConfig {
        camera: r.camera,
        light: None,
    };
    let gen = accel_core::registry::build_spec(&"kdtree".parse::<AccelSpec>()?, scene.clone())?;
    let rays = accel_core::rays::generate_with(kind, &scene, count, 1, gen.as_ref(), &cfg)?;
    for spec in &args[4..] {
        let s: AccelSpec = spec.parse()?;
        let t = Instant::now();
        let a = accel_core::registry::build_spec(&s, scene.clone())?;
        let build = t.elapsed().as_secs_f64();
        let cold = trace(a.as_ref(), &rays);
        let warm = trace(a.as_ref(), &rays);
        let st = a.stats();
        // Mean candidates per leaf and triangle tests per ray (ray5d specs only).
        let extra = if s.name == "ray5d" {
            use accel_core::structures::ray5d::{Ray5d, Ray5dParams};
            use accel_core::{Accel, Build, ParamSet};
            let p = Ray5dParams::from_pairs("ray5d", Ray5dParams::default(), &s.params)?;
            let r = Ray5d::<accel_core::Watertight>::build(scene.clone(), &p)?;
            let mut c = accel_core::Counts::default();
            for ray in &rays.rays {
                if rays.any_hit {
                    r.occluded(ray, &mut c);
                } else {
                    r.intersect(ray, &mut c);
                }
            }
            format!(
                " leaf cands {:.1} tests/ray {:.1}",
                r.ray5d_stats().mean_leaf_candidates,
                c.prims as f64 / count as f64
            )
        } else {
            String::new()
        };
        println!(
            "{spec:<40} build {build:8.3} s  cold {cold:8.3} s  warm {warm:8.4} s ({:6.0} ns/ray)  nodes {} refs {} MB {:.1} depth {} lazy {:?}{extra}",
            warm / count as f64 * 1e9,
            st.nodes,
            st.references,
            st.bytes as f64 / 1e6,
            st.max_depth,
            a.lazy_stats().map(|l| (l.made_in_trace, l.refused_at_cap, (l.build_seconds_in_trace * 1e3).round() / 1e3))
        );
    }
    Ok(())
}
