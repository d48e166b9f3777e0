//! Bytes into a small scene and rays; every structure of a correctness run
//! (`accel_core::crosscheck::default_specs`) must answer both queries exactly as brute force with
//! its kernel.
//!
//! Layout: byte 0 gives the triangle count (1 + b % 16); then 9 bytes per triangle, each a
//! coordinate `(b as i8) / 4` (a coarse grid, so vertices, edges and split planes coincide); the
//! rest in chunks of 7 bytes per ray: origin (3, as above), direction (3: `(b as i8) / 4`, with
//! 0x80 meaning -0.0), and `t_max` (0: +inf, else b / 16).
#![no_main]

use accel_core::crosscheck::{default_specs, spec_string, Answers};
use accel_core::{Ray, Scene, Vec3};
use libfuzzer_sys::fuzz_target;
use std::sync::Arc;

fn coord(b: u8) -> f32 {
    (b as i8) as f32 / 4.0
}

fn component(b: u8) -> f32 {
    if b == 0x80 {
        -0.0
    } else {
        coord(b)
    }
}

fn decode(data: &[u8]) -> Option<(Arc<Scene>, Vec<Ray>)> {
    let (&n, rest) = data.split_first()?;
    let n = 1 + n as usize % 16;
    if rest.len() < 9 * n {
        return None;
    }
    let (tris, rays) = rest.split_at(9 * n);
    let positions: Vec<Vec3> = tris
        .chunks_exact(3)
        .map(|c| Vec3::new(coord(c[0]), coord(c[1]), coord(c[2])))
        .collect();
    let indices = (0..n as u32)
        .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
        .collect();
    let scene = Arc::new(Scene::new("fuzz", positions, indices).ok()?);
    let rays: Vec<Ray> = rays
        .chunks_exact(7)
        .map(|c| {
            let t_max = if c[6] == 0 {
                f32::INFINITY
            } else {
                c[6] as f32 / 16.0
            };
            Ray::new(
                Vec3::new(coord(c[0]), coord(c[1]), coord(c[2])),
                Vec3::new(component(c[3]), component(c[4]), component(c[5])),
                0.0,
                t_max,
            )
        })
        .filter(|r| r.is_well_formed())
        .collect();
    (!rays.is_empty()).then_some((scene, rays))
}

fuzz_target!(|data: &[u8]| {
    let Some((scene, rays)) = decode(data) else {
        return;
    };
    let mut brute = Vec::new();
    for kernel in ["mt", "watertight"] {
        let spec = format!("bruteforce:kernel={kernel}").parse().unwrap();
        let bf = accel_core::registry::build_spec(&spec, scene.clone()).unwrap();
        brute.push((kernel, Answers::of(bf.as_ref(), &rays)));
    }
    for spec in default_specs() {
        let Ok(accel) = accel_core::registry::build_spec(&spec, scene.clone()) else {
            continue;
        };
        let name = spec_string(&spec);
        let reference = &brute
            .iter()
            .find(|(k, _)| name.ends_with(&format!("kernel={k}")))
            .expect("default specs name their kernel")
            .1;
        if let Some((i, q)) = reference.first_difference(&Answers::of(accel.as_ref(), &rays)) {
            panic!(
                "{name}: {} query of ray {} differs from brute force",
                q.name(),
                rays[i].to_hex()
            );
        }
    }
});
