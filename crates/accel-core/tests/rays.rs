//! Ray sets: deterministic, well-formed, independent of the thread count; secondary rays start on
//! the incoming side of the primary hit point.

use accel_core::accel::par_intersect;
use accel_core::procedural::generate as scene;
use accel_core::rays::{self, Camera, QueryKind, RayConfig, RayError, RayKind};
use accel_core::structures::bruteforce::{BruteForce, BruteForceParams};
use accel_core::{Build, DynAccel, KernelKind, Scene, Vec3, Watertight};
use std::sync::Arc;

fn tracer(s: &Arc<Scene>) -> BruteForce<Watertight> {
    BruteForce::<Watertight>::build(
        s.clone(),
        &BruteForceParams {
            kernel: KernelKind::Watertight,
        },
    )
    .unwrap()
}

fn rooms() -> Arc<Scene> {
    Arc::new(scene("rooms:nx=3,ny=3,boxes=2").unwrap())
}

#[test]
fn deterministic_per_seed() {
    let s = rooms();
    let t = tracer(&s);
    for kind in RayKind::ALL {
        let a = rays::generate(kind, &s, 3000, 11, &t).unwrap();
        let b = rays::generate(kind, &s, 3000, 11, &t).unwrap();
        let c = rays::generate(kind, &s, 3000, 12, &t).unwrap();
        assert_eq!(a.rays, b.rays, "{kind}: same seed, different rays");
        assert_ne!(a.rays, c.rays, "{kind}: different seeds, same rays");
        assert_eq!((a.kind, a.count, a.seed), (kind, 3000, 11));
    }
}

#[test]
fn independent_of_thread_count() {
    let s = rooms();
    let t = tracer(&s);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            rays::generate(RayKind::Diffuse, &s, 5000, 3, &t)
                .unwrap()
                .rays
        })
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn well_formed() {
    let s = rooms();
    let t = tracer(&s);
    let b = s.bounds();
    for kind in RayKind::ALL {
        for count in [0usize, 1, 7, 2500] {
            let set = rays::generate(kind, &s, count, 5, &t).unwrap();
            assert_eq!(set.rays.len(), count, "{kind}");
            assert_eq!(set.any_hit, kind == RayKind::Shadow);
            assert_eq!(
                set.query(),
                if kind == RayKind::Shadow {
                    QueryKind::Any
                } else {
                    QueryKind::Closest
                }
            );
            for r in &set.rays {
                assert!(r.is_well_formed(), "{kind}: {}", r.to_hex());
                assert!(
                    r.org.is_finite() && r.dir.is_finite() && r.t_min == 0.0,
                    "{kind}: {}",
                    r.to_hex()
                );
                assert!(
                    (r.dir.length() - 1.0).abs() < 1e-5,
                    "{kind}: direction not unit: {}",
                    r.to_hex()
                );
                match kind {
                    RayKind::Shadow => assert!(r.t_max.is_finite() && r.t_max > 0.0),
                    _ => assert_eq!(r.t_max, f32::INFINITY),
                }
                if kind == RayKind::Random {
                    assert!(b.contains(r.org), "random origin outside the box");
                }
            }
        }
    }
}

#[test]
fn default_camera_and_light_follow_the_box() {
    let s = rooms();
    let b = s.bounds();
    let c = Camera::default_for(&b);
    let h = b.extent() * 0.5;
    assert_eq!(c.look_at, b.center());
    assert!((c.eye - (b.center() + 0.8 * h * Vec3::new(-1.0, 0.35, -0.9))).length() < 1e-5);
    assert_eq!(c.fov, 60.0);
    let l = rays::default_light(&b);
    assert!((l - (b.center() + h * Vec3::new(0.2, 0.7, 0.1))).length() < 1e-5);
    let set = rays::generate(RayKind::Shadow, &s, 10, 1, &tracer(&s)).unwrap();
    assert_eq!(set.light, Some(l));
    assert_eq!(set.camera, c);
}

#[test]
fn secondary_rays_start_at_primary_hits_on_the_incoming_side() {
    let s = rooms();
    let t = tracer(&s);
    let n = 4000;
    let primary = rays::generate(RayKind::Primary, &s, n, 9, &t).unwrap();
    let hits = par_intersect(&t, &primary.rays);
    let expected: Vec<_> = primary
        .rays
        .iter()
        .zip(&hits)
        .filter_map(|(r, h)| {
            h.as_ref()
                .and_then(|h| rays::secondary_origin(&s, r, h).map(|o| (*r, *h, o)))
        })
        .collect();
    assert!(
        expected.len() > n / 2,
        "the default camera should see the rooms"
    );
    let diag = s.bounds().diagonal();
    for kind in [RayKind::Shadow, RayKind::Diffuse] {
        let set = rays::generate(kind, &s, n, 9, &t).unwrap();
        // The first batch is the primary set of the same seed: its usable hits come first, in order.
        for (ray, (prim, hit, (o, nrm))) in set.rays.iter().zip(&expected) {
            assert_eq!(
                ray.org, *o,
                "{kind}: origin is not the recomputed hit point"
            );
            let p = prim.at(hit.t);
            let off = ray.org - p;
            assert!(
                off.length() < 1e-3 * diag,
                "{kind}: origin far from the hit point"
            );
            assert!(
                nrm.dot(-prim.dir) > 0.0,
                "{kind}: normal not flipped toward the incoming side"
            );
            assert!(
                off.dot(*nrm) > 0.0,
                "{kind}: origin not on the incoming side"
            );
            match kind {
                RayKind::Shadow => {
                    let l = set.light.unwrap();
                    assert!(
                        (ray.at(ray.t_max) - l).length() < 1e-3 * diag,
                        "shadow ray does not end at the light"
                    );
                    assert!(
                        ray.t_max < (l - ray.org).length(),
                        "shadow ray must stop short of the light"
                    );
                }
                _ => assert!(
                    ray.dir.dot(*nrm) >= 0.0,
                    "diffuse direction below the surface"
                ),
            }
        }
        assert!(set.primary_traced >= n);
    }
}

#[test]
fn diffuse_rays_are_cosine_distributed() {
    let s = Arc::new(scene("rooms:nx=2,ny=2,boxes=0,wall=0").unwrap());
    let t = tracer(&s);
    let set = rays::generate(RayKind::Diffuse, &s, 20_000, 2, &t).unwrap();
    let primary = rays::generate(RayKind::Primary, &s, 20_000, 2, &t).unwrap();
    let hits = par_intersect(&t, &primary.rays);
    let normals: Vec<Vec3> = primary
        .rays
        .iter()
        .zip(&hits)
        .filter_map(|(r, h)| {
            h.as_ref()
                .and_then(|h| rays::secondary_origin(&s, r, h))
                .map(|o| o.1)
        })
        .collect();
    let k = normals.len().min(set.rays.len());
    let mean_cos: f64 = set.rays[..k]
        .iter()
        .zip(&normals)
        .map(|(r, n)| r.dir.dot(*n) as f64)
        .sum::<f64>()
        / k as f64;
    assert!(
        (mean_cos - 2.0 / 3.0).abs() < 0.02,
        "E[cos] = {mean_cos}, expected 2/3"
    );
}

#[test]
fn too_few_hits_is_a_clear_error() {
    let s = Arc::new(scene("sphere:tris=200").unwrap());
    let t = tracer(&s);
    let away = Camera {
        eye: Vec3::new(0.0, 0.0, 5.0),
        look_at: Vec3::new(0.0, 0.0, 10.0),
        fov: 30.0,
        up: None,
    };
    let cfg = RayConfig {
        camera: Some(away),
        light: None,
    };
    assert_eq!(
        rays::generate_with(RayKind::Primary, &s, 100, 1, &t, &cfg)
            .unwrap()
            .rays
            .len(),
        100
    );
    let e = rays::generate_with(RayKind::Shadow, &s, 20_000, 1, &t, &cfg).unwrap_err();
    assert!(matches!(e, RayError::TooFewHits { hits: 0, .. }), "{e:?}");
    let m = e.to_string();
    assert!(m.contains("0 of") && m.contains("camera"), "{m}");
    // A small request still stops once the hit fraction can be judged.
    assert!(matches!(
        rays::generate_with(RayKind::Diffuse, &s, 3, 1, &t, &cfg),
        Err(RayError::TooFewHits { .. })
    ));
}

#[test]
fn bad_inputs_are_rejected() {
    let s = Arc::new(scene("sphere:tris=200").unwrap());
    let t = tracer(&s);
    let e = "shadows".parse::<RayKind>().unwrap_err().to_string();
    assert!(
        e.contains("shadows") && e.contains("primary|shadow|diffuse|random"),
        "{e}"
    );
    let same = Camera {
        eye: Vec3::ONE,
        look_at: Vec3::ONE,
        fov: 60.0,
        up: None,
    };
    let cfg = RayConfig {
        camera: Some(same),
        light: None,
    };
    assert!(matches!(
        rays::generate_with(RayKind::Primary, &s, 10, 1, &t, &cfg),
        Err(RayError::BadCamera(_))
    ));
    let cfg = RayConfig {
        camera: None,
        light: Some(Vec3::new(f32::NAN, 0.0, 0.0)),
    };
    assert!(matches!(
        rays::generate_with(RayKind::Shadow, &s, 10, 1, &t, &cfg),
        Err(RayError::BadLight(_))
    ));
    // A tracer over another (larger) scene is caught.
    let big = Arc::new(scene("sphere:tris=5000").unwrap());
    let e =
        rays::generate(RayKind::Shadow, &s, 500, 1, &tracer(&big) as &dyn DynAccel).unwrap_err();
    assert!(matches!(e, RayError::WrongTracer { .. }), "{e:?}");
}
