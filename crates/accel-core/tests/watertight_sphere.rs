//! The watertight kernel loses no ray shot from inside a closed tessellated sphere, even when the
//! ray is aimed exactly at a vertex, an edge midpoint or a point along an edge. Möller–Trumbore's
//! losses on the same rays are printed (run with `--nocapture`), not asserted.

use accel_core::procedural::generate;
use accel_core::structures::bruteforce::{BruteForce, BruteForceParams};
use accel_core::{
    Accel, Build, KernelKind, MollerTrumbore, NoCounters, Ray, Scene, Vec3, Watertight,
};
use rand::{Rng, SeedableRng};
use std::collections::BTreeSet;
use std::sync::Arc;

/// Rays from `org` toward every vertex, every edge midpoint, the points 1/4 and 1/1000 along every
/// edge (from its lower-numbered end) and `random` random directions.
fn rays_from(scene: &Scene, org: Vec3, random: usize, seed: u64) -> Vec<(Ray, Option<Vec3>)> {
    let mut edges = BTreeSet::new();
    for t in scene.indices() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edges.insert((a.min(b), a.max(b)));
        }
    }
    let mut targets: Vec<Vec3> = scene.positions().to_vec();
    for &(a, b) in &edges {
        let (pa, pb) = (scene.positions()[a as usize], scene.positions()[b as usize]);
        for f in [0.5, 0.25, 1e-3] {
            targets.push(pa + (pb - pa) * f);
        }
    }
    let mut rays: Vec<(Ray, Option<Vec3>)> = targets
        .into_iter()
        .map(|t| (Ray::new(org, t - org, 0.0, f32::INFINITY), Some(t)))
        .collect();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    for _ in 0..random {
        let d = Vec3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        );
        if d.length() > 1e-3 {
            rays.push((Ray::new(org, d, 0.0, f32::INFINITY), None));
        }
    }
    rays
}

fn check_sphere(scene: Scene, center: Vec3, radius: f32) {
    let name = scene.name().to_string();
    let scene = Arc::new(scene);
    let wt = BruteForce::<Watertight>::build(
        scene.clone(),
        &BruteForceParams {
            kernel: KernelKind::Watertight,
        },
    )
    .unwrap();
    let mt = BruteForce::<MollerTrumbore>::build(
        scene.clone(),
        &BruteForceParams {
            kernel: KernelKind::MollerTrumbore,
        },
    )
    .unwrap();
    let interior = [
        Vec3::ZERO,
        Vec3::new(0.3, -0.2, 0.1),
        Vec3::new(-0.5, 0.4, -0.3),
        Vec3::new(0.0, 0.9, 0.0),
        Vec3::new(0.05, -0.9, 0.02),
        Vec3::new(0.6, 0.0, 0.65),
    ];
    let (mut total, mut mt_lost) = (0usize, 0usize);
    for (i, p) in interior.iter().enumerate() {
        let org = center + *p * radius;
        for (ray, target) in rays_from(&scene, org, 500, i as u64) {
            total += 1;
            let hit = wt.intersect(&ray, &mut NoCounters);
            let Some(hit) = hit else {
                panic!(
                    "{name}: watertight ray from {org} toward {target:?} leaked: {}",
                    ray.to_hex()
                );
            };
            assert!(hit.t > 0.0, "{name}: hit behind the origin");
            assert!(
                wt.occluded(&ray, &mut NoCounters),
                "{name}: occluded disagrees with intersect"
            );
            let at = ray.at(hit.t);
            if let Some(t) = target {
                assert!(
                    (at - t).length() <= 1e-3 * radius,
                    "{name}: hit {at} is not at the aimed point {t}"
                );
            } else {
                assert!(
                    ((at - center).length() - radius).abs() <= 0.05 * radius,
                    "{name}: hit {at} is off the sphere"
                );
            }
            mt_lost += mt.intersect(&ray, &mut NoCounters).is_none() as usize;
        }
    }
    assert!(total > 15_000, "{name}: only {total} rays");
    println!("{name}: {total} rays from inside: watertight lost 0, Möller–Trumbore lost {mt_lost}");
}

#[test]
fn unit_sphere_at_origin() {
    check_sphere(generate("sphere:tris=1000").unwrap(), Vec3::ZERO, 1.0);
}

#[test]
fn sphere_with_high_valence_poles() {
    // 61 triangles meet at each pole; many thin triangles near them.
    check_sphere(
        generate("sphere:rings=8,segments=61,radius=3.3").unwrap(),
        Vec3::ZERO,
        3.3,
    );
}

#[test]
fn sphere_far_from_the_origin() {
    // Translated in f32 once per vertex: shared vertices stay shared and bit-identical.
    let s = generate("sphere:tris=800,radius=2.5").unwrap();
    let c = Vec3::new(123.4, -56.7, 1000.5);
    let moved = Scene::new(
        "sphere far away",
        s.positions().iter().map(|p| *p + c).collect(),
        s.indices().to_vec(),
    )
    .unwrap();
    check_sphere(moved, c, 2.5);
}
