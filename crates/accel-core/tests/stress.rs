//! The stress generators: every case of the default suite is deterministic for a seed, non-empty
//! and valid, and different seeds give different rays; the watertight kernel loses no ray shot
//! from inside the closed meshes in any structure.

use accel_core::exact::Exact;
use accel_core::rays::QueryKind;
use accel_core::registry::{build_spec, structures};
use accel_core::stress::{generate, generators, StressCase, DEFAULT_SUITE};
use accel_core::{AccelSpec, Ray};
use std::sync::Arc;

fn bits(r: &Ray) -> [u32; 8] {
    [
        r.org.x, r.org.y, r.org.z, r.dir.x, r.dir.y, r.dir.z, r.t_min, r.t_max,
    ]
    .map(f32::to_bits)
}

fn same(a: &StressCase, b: &StressCase) -> bool {
    a.scene.content_hash() == b.scene.content_hash()
        && a.rays.len() == b.rays.len()
        && a.rays.iter().zip(&b.rays).all(|(x, y)| bits(x) == bits(y))
        && a.origins == b.origins
        && a.query == b.query
}

#[test]
fn every_case_is_deterministic_non_empty_and_valid() {
    for spec in DEFAULT_SUITE {
        let a = generate(spec, 7).unwrap_or_else(|e| panic!("{spec}: {e}"));
        let b = generate(spec, 7).unwrap();
        assert!(same(&a, &b), "{spec}: not deterministic");
        assert_eq!(a.validate(), Ok(()), "{spec}");
        assert!(a.scene.num_triangles() > 0 && !a.rays.is_empty(), "{spec}");
        assert!(
            a.scene.num_triangles() <= 10_000 && a.rays.len() <= 12_000,
            "{spec}: {} triangles, {} rays: too big for the suite",
            a.scene.num_triangles(),
            a.rays.len()
        );
        assert_eq!(&a.name, spec);
        let c = generate(spec, 8).unwrap();
        assert!(!same(&a, &c), "{spec}: the seed changes nothing");
    }
    // Every generator is in the default suite.
    for g in generators() {
        assert!(
            DEFAULT_SUITE
                .iter()
                .any(|s| s.split(':').next() == Some(g.name)),
            "{} not in the default suite",
            g.name
        );
    }
}

#[test]
fn case_specific_properties() {
    let c = generate("nonfinite:query=any", 1).unwrap();
    assert_eq!(c.query, QueryKind::Any);
    assert!(c.rays.iter().any(|r| r.org.x.is_nan() || r.org.y.is_nan()));
    assert!(c.rays.iter().any(|r| r.dir == accel_core::Vec3::ZERO));
    let c = generate("self_hit:offset=zero", 1).unwrap();
    let o = c.origins.as_ref().expect("secondary rays have origins");
    assert!(o.iter().all(|&i| (i as usize) < c.scene.num_triangles()));
    let c = generate("denormal", 1).unwrap();
    assert!(c
        .rays
        .iter()
        .any(|r| r.dir.to_array().iter().all(|x| x.is_subnormal())));
    let c = generate("sphere_inside:offset=1e7", 1).unwrap();
    assert!(c.scene.bounds().min.x > 9.9e6);
}

/// The 3-D structures with `kernel=watertight`, as built by the registry.
fn watertight_specs() -> Vec<String> {
    structures()
        .iter()
        .filter(|s| s.keys.iter().any(|(k, _)| *k == "kernel"))
        .map(|s| format!("{}:kernel=watertight", s.name))
        .collect()
}

#[test]
fn watertight_closed_spheres_do_not_leak_in_any_structure() {
    let specs = watertight_specs();
    assert!(specs.len() >= 5, "{specs:?}");
    for case in [
        "sphere_inside",
        "sphere_inside:offset=1e3",
        "sphere_inside:offset=1e5",
        "sphere_inside:offset=1e7",
    ] {
        let c = generate(case, 1).unwrap();
        let scene = Arc::new(c.scene.clone());
        let exact = Exact::new(scene.clone());
        let exact_hits = c.rays.iter().filter(|r| exact.closest(r).is_some()).count();
        assert_eq!(exact_hits, c.rays.len(), "{case}: exact misses from inside");
        for spec in &specs {
            let a = build_spec(&spec.parse::<AccelSpec>().unwrap(), scene.clone())
                .unwrap_or_else(|e| panic!("{spec}: {e}"));
            let mut out = vec![None; c.rays.len()];
            a.intersect_batch(&c.rays, &mut out);
            let leaks: Vec<String> = c
                .rays
                .iter()
                .zip(&out)
                .filter(|(_, h)| h.is_none())
                .take(3)
                .map(|(r, _)| r.to_hex())
                .collect();
            assert!(leaks.is_empty(), "{case} {spec}: leaks, e.g. {leaks:?}");
        }
    }
}

/// The two cases that found bit-exact mismatches: all-denormal directions (infinite reciprocals and
/// margins; now below `Ray::MIN_DIRECTION` and answered "no hit" everywhere, while the smallest
/// legal directions are traced) and grazing rays (the f32 edge tests and the f64 t named a point
/// far from its triangle, until `kernel::plane_hit`'s proximity test). Every structure, both
/// kernels, matches brute force bit for bit on them.
#[test]
fn denormal_and_grazing_rays_match_brute_force_in_every_structure() {
    use accel_core::Hit;
    let key = |h: &Option<Hit>| h.map(|h| (h.t.to_bits(), h.prim));
    for case in ["denormal", "grazing"] {
        let c = generate(case, 1).unwrap();
        let scene = Arc::new(c.scene.clone());
        let legal = c.rays.iter().filter(|r| r.is_well_formed()).count();
        assert!(legal > c.rays.len() / 2, "{case}: most rays are traced");
        for kernel in ["mt", "watertight"] {
            let brute = build_spec(
                &format!("bruteforce:kernel={kernel}").parse().unwrap(),
                scene.clone(),
            )
            .unwrap();
            let mut want = vec![None; c.rays.len()];
            brute.intersect_batch(&c.rays, &mut want);
            for s in structures()
                .iter()
                .filter(|s| s.keys.iter().any(|(k, _)| *k == "kernel"))
            {
                let spec = format!("{}:kernel={kernel}", s.name);
                let a = build_spec(&spec.parse().unwrap(), scene.clone()).unwrap();
                let mut got = vec![None; c.rays.len()];
                a.intersect_batch(&c.rays, &mut got);
                let bad: Vec<String> = c
                    .rays
                    .iter()
                    .zip(got.iter().zip(&want))
                    .filter(|(_, (g, w))| key(g) != key(w))
                    .take(3)
                    .map(|(r, (g, w))| format!("{} got {g:?} want {w:?}", r.to_hex()))
                    .collect();
                assert!(bad.is_empty(), "{case} {spec}: {bad:?}");
            }
        }
    }
}
