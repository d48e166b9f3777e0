//! NaN/Inf input has one defined answer in every structure, the exact reference's: a ray that is
//! not well formed (NaN/Inf origin or direction, a zero direction, NaN or infinite `t_min`, NaN
//! `t_max`, `t_min > t_max`) hits nothing, in closest-hit, any-hit and counted queries, without a
//! panic or an endless loop; legal rays (`t_max = +inf`) in the same batch are answered bit for
//! bit like brute force.

use accel_core::rays::QueryKind;
use accel_core::registry::{build_spec, structures};
use accel_core::{AccelSpec, Counts, DynAccel, Hit, Ray, Scene, Vec3};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::Duration;

/// Closest, any, counted closest, counted any.
type AllAnswers = (Vec<Option<Hit>>, Vec<bool>, Vec<Option<Hit>>, Vec<bool>);

/// Every answer of `a` to `rays`: closest, any, counted closest, counted any.
fn answers(a: &dyn DynAccel, rays: &[Ray]) -> AllAnswers {
    let n = rays.len();
    let (mut c, mut y, mut cc, mut cy) =
        (vec![None; n], vec![false; n], vec![None; n], vec![false; n]);
    let mut counts = vec![Counts::default(); n];
    a.intersect_batch(rays, &mut c);
    a.occluded_batch(rays, &mut y);
    a.intersect_counted(rays, &mut cc, &mut counts);
    a.occluded_counted(rays, &mut cy, &mut counts);
    (c, y, cc, cy)
}

/// Trace on another thread and fail (instead of hanging) if it takes more than a minute.
fn watched(spec: String, scene: Arc<Scene>, rays: Arc<Vec<Ray>>) -> AllAnswers {
    let (tx, rx) = mpsc::channel();
    let s = spec.clone();
    std::thread::spawn(move || {
        let a = build_spec(&s.parse::<AccelSpec>().unwrap(), scene).unwrap();
        let _ = tx.send(answers(a.as_ref(), &rays));
    });
    rx.recv_timeout(Duration::from_secs(60))
        .unwrap_or_else(|e| panic!("{spec}: no answer within 60 s (loop or panic: {e})"))
}

fn bad_rays(base: &[Ray]) -> Vec<Ray> {
    let (nan, inf) = (f32::NAN, f32::INFINITY);
    let mut out = Vec::new();
    for (i, r) in base.iter().enumerate() {
        let a = i % 3;
        let mut v = [*r; 15];
        v[0].org[a] = nan;
        v[1].org[a] = inf;
        v[2].org[a] = -inf;
        v[3].dir[a] = nan;
        v[4].dir[a] = inf;
        v[5].dir[a] = -inf;
        v[6].dir = Vec3::ZERO;
        v[7].dir = Vec3::splat(-0.0);
        v[8].t_min = nan;
        v[9].t_max = nan;
        (v[10].t_min, v[10].t_max) = (2.0, 1.0);
        v[11].org = Vec3::splat(nan);
        v[12].dir = Vec3::new(nan, inf, -0.0);
        v[13].t_min = -inf;
        (v[14].t_min, v[14].t_max) = (inf, inf);
        out.extend(v);
    }
    out
}

#[test]
fn ill_formed_rays_hit_nothing_in_every_structure() {
    let case3 = accel_core::stress::generate("nonfinite:n=400", 3).unwrap();
    assert_eq!(case3.query, QueryKind::Closest);
    let scene3 = Arc::new(case3.scene.clone());
    // A 2-D scene for the 2-D structures, with rays in its plane z = 0.
    let scene2 = Arc::new(accel_core::procedural::generate("segments2d:n=300,seed=2").unwrap());
    let rays2: Vec<Ray> = (0..200)
        .map(|i| {
            let phi = i as f32 * 0.1;
            Ray::new(
                Vec3::new(0.5, 0.5, 0.0),
                Vec3::new(phi.cos(), phi.sin(), 0.0),
                0.0,
                f32::INFINITY,
            )
        })
        .collect();
    for s in structures() {
        let planar = s.name == "quadtree" || s.name.ends_with("2d");
        let (scene, base) = if planar {
            (scene2.clone(), rays2.clone())
        } else {
            (scene3.clone(), case3.rays.clone())
        };
        let bad = bad_rays(&base);
        assert!(bad.iter().all(|r| !r.is_well_formed()));
        // Legal and ill-formed rays mixed in one batch.
        let mut rays: Vec<Ray> = base
            .iter()
            .filter(|r| r.is_well_formed())
            .copied()
            .collect();
        let legal = rays.len();
        rays.extend(bad);
        let rays = Arc::new(rays);
        let reference = if planar {
            "bruteforce2d".to_string()
        } else {
            "bruteforce".to_string()
        };
        let kernels: Vec<String> = if s.keys.iter().any(|(k, _)| *k == "kernel") {
            vec![":kernel=mt".into(), ":kernel=watertight".into()]
        } else {
            vec![String::new()]
        };
        for k in kernels {
            let spec = format!("{}{k}", s.name);
            let (c, y, cc, cy) = watched(spec.clone(), scene.clone(), rays.clone());
            let (bc, by, _, _) = watched(format!("{reference}{k}"), scene.clone(), rays.clone());
            for i in legal..rays.len() {
                assert!(
                    c[i].is_none() && !y[i] && cc[i].is_none() && !cy[i],
                    "{spec}: ill-formed ray {} hit",
                    rays[i].to_hex()
                );
            }
            let bits = |h: &Option<Hit>| h.map(|h| (h.t.to_bits(), h.prim));
            for i in 0..legal {
                assert_eq!(
                    bits(&c[i]),
                    bits(&bc[i]),
                    "{spec}: ray {} differs from {reference}",
                    rays[i].to_hex()
                );
                assert_eq!(y[i], by[i], "{spec}: any-hit of ray {}", rays[i].to_hex());
            }
            assert!(
                c[..legal].iter().any(|h| h.is_some()),
                "{spec}: the legal rays hit something"
            );
        }
    }
}

#[test]
fn brute_force_answers_ill_formed_rays_itself() {
    use accel_core::structures::bruteforce::{BruteForce, BruteForceParams};
    use accel_core::{Accel, Build, KernelKind, MollerTrumbore, NoCounters, Watertight};
    let case = accel_core::stress::generate("nonfinite:n=100", 4).unwrap();
    let scene = Arc::new(case.scene);
    let mt = BruteForce::<MollerTrumbore>::build(
        scene.clone(),
        &BruteForceParams {
            kernel: KernelKind::MollerTrumbore,
        },
    )
    .unwrap();
    let wt = BruteForce::<Watertight>::build(
        scene,
        &BruteForceParams {
            kernel: KernelKind::Watertight,
        },
    )
    .unwrap();
    for r in bad_rays(&case.rays) {
        assert_eq!(mt.intersect(&r, &mut NoCounters), None);
        assert_eq!(wt.intersect(&r, &mut NoCounters), None);
        assert!(!mt.occluded(&r, &mut NoCounters) && !wt.occluded(&r, &mut NoCounters));
    }
}
