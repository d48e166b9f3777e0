//! Issue #8: `kdtree:exact=false`, the plain float traversal without margins, slabs or fat root,
//! kept to measure the price of exactness. It parses, round-trips in specs and `params()` (marked
//! `"exact": false`; `exact=true` is the default), builds and answers; on ordinary scenes and
//! rays it agrees with brute force on almost all rays (the exact variant on all); and a ray that
//! touches the root box only at a corner vertex, where the f32 slab interval comes out empty,
//! shows a hit the plain traversal provably misses and the exact one finds.

use crate::kdtree_support;

use accel_core::structures::kdtree::{CompactLayout, KdParams, KdTree, WideLayout};
use accel_core::{
    Accel, Build, Hit, Kernel, MollerTrumbore, NoCounters, Ray, Scene, Vec3, Watertight,
};
use kdtree_support::*;
use rand::Rng;
use std::sync::Arc;

#[test]
fn exact_false_parses_and_round_trips() {
    let s = soup(200, 1);
    let specs = [
        "kdtree:exact=false",
        "kdtree:exact=true",
        "kdtree",
        "kdtree:exact=false,layout=wide,kernel=mt",
        "kdtree:exact=false,shadow=stackless,mailbox=true,traversal=recursive",
        "kdtree:exact=0",
        "kdtree:exact=off",
    ];
    assert_params_round_trip::<KdParams>("kdtree", &specs, &s);
    for (spec, want) in [
        ("kdtree:exact=false", false),
        ("kdtree:exact=off", false),
        ("kdtree:exact=true", true),
        ("kdtree", true),
        ("kdtree:preset=notes", true),
        ("kdtree:preset=naive,exact=false", false),
    ] {
        let a = build_named(spec, &s);
        let p = a.params();
        assert_eq!(
            p.get("exact"),
            Some(&serde_json::Value::Bool(want)),
            "{spec}: params {p}"
        );
        // The spec prints back as parsed, and parses to the same parameters.
        let parsed: accel_core::AccelSpec = spec.parse().unwrap();
        let again: accel_core::AccelSpec = parsed.to_string().parse().unwrap();
        assert_eq!(parsed, again);
    }
    assert!(KdParams::default().exact);
    for (_, p) in KdParams::PRESETS {
        assert!(p.exact, "every preset is exact");
    }
    // Older records without the key deserialise as exact.
    let mut v = serde_json::to_value(KdParams::default()).unwrap();
    v.as_object_mut().unwrap().remove("exact");
    let back: KdParams = serde_json::from_value(v).unwrap();
    assert!(back.exact);
    // And a bad value is refused naming the expected values.
    assert_refused(
        &[("kdtree:exact=maybe", "true|false"), ("kdtree:exact=", "")],
        &s,
    );
}

/// `ParamSet::from_pairs` on `KdParams` with `preset=` (a key listed in `KEYS`) once reached
/// `unreachable!` in `KdParams::set`; it now applies the preset (specs go through
/// `KdParams::from_spec`, which applies it first).
#[test]
fn from_pairs_with_preset_does_not_panic() {
    let pairs = vec![("preset".to_string(), "notes".to_string())];
    let r = std::panic::catch_unwind(|| {
        <KdParams as accel_core::ParamSet>::from_pairs("kdtree", KdParams::default(), &pairs)
    });
    assert_eq!(
        r.expect("from_pairs panicked on preset=").unwrap(),
        KdParams::NOTES
    );
}

/// Agreement (closest bit for bit, any-hit by value) of `a` with brute force `truth`.
fn agreement(a: &dyn accel_core::DynAccel, rays: &[Ray], truth: &[Option<Hit>]) -> (usize, usize) {
    let mut got = vec![None; rays.len()];
    a.intersect_batch(rays, &mut got);
    let mut any = vec![false; rays.len()];
    a.occluded_batch(rays, &mut any);
    let closest = (0..rays.len())
        .filter(|&i| hits_equal(&got[i], &truth[i]))
        .count();
    let occl = (0..rays.len())
        .filter(|&i| any[i] == truth[i].is_some())
        .count();
    (closest, occl)
}

/// Random rays through the scene's box and random rays from inside it (the library's generator)
/// plus camera-like rays from outside aimed at random points of the box.
fn ordinary_rays(s: &Scene, n: usize, seed: u64) -> Vec<Ray> {
    let b = s.bounds();
    let mut v = accel_core::rays::random_rays(&b, n / 2, seed);
    let mut r = rng(seed);
    let c = b.center();
    let ext = b.extent();
    while v.len() < n {
        let o = c + Vec3::new(0.3, 0.2, 1.0) * ext * 3.0;
        let p = b.min + Vec3::new(r.gen(), r.gen(), r.gen()) * ext;
        v.push(Ray::new(o, p - o, 0.0, f32::INFINITY));
    }
    v
}

#[test]
fn exact_false_agrees_on_almost_all_ordinary_rays() {
    for spec in ["sphere:tris=2000", "soup:n=1500,seed=3"] {
        let s = procedural(spec);
        let rays = ordinary_rays(&s, 4000, 7);
        for (kernel, truth) in [
            ("watertight", brute::<Watertight>(&s, &rays)),
            ("mt", brute::<MollerTrumbore>(&s, &rays)),
        ] {
            let hits = truth.iter().filter(|h| h.is_some()).count();
            assert!(hits * 10 > rays.len(), "{spec}: only {hits} hits");
            for layout in ["compact", "wide"] {
                for extra in ["", ",shadow=stackless,mailbox=true,traversal=recursive"] {
                    let base = format!("kdtree:kernel={kernel},layout={layout}{extra}");
                    let exact = build_named(&base, &s);
                    let plain = build_named(&format!("{base},exact=false"), &s);
                    plain.validate().unwrap();
                    let (ec, eo) = agreement(exact.as_ref(), &rays, &truth);
                    let (pc, po) = agreement(plain.as_ref(), &rays, &truth);
                    eprintln!(
                        "{spec} {base}: exact {ec}/{eo}, exact=false {pc}/{po} of {}",
                        rays.len()
                    );
                    assert_eq!(ec, rays.len(), "{spec} {base}: exact closest");
                    assert_eq!(eo, rays.len(), "{spec} {base}: exact occluded");
                    assert!(
                        pc * 100 >= rays.len() * 99,
                        "{spec} {base},exact=false: {pc}"
                    );
                    assert!(
                        po * 100 >= rays.len() * 99,
                        "{spec} {base},exact=false: {po}"
                    );
                    // It answers: most hits are found at all.
                    assert!(pc > 0);
                }
            }
        }
    }
}

/// The root clip of the plain traversal: the f32 slab test over `[t_min, t_max]` (as
/// `clip_box` with `exact=false`, NaN crossings imposing nothing).
fn plain_slab(ray: &Ray, min: Vec3, max: Vec3) -> Option<(f32, f32)> {
    let inv = ray.dir.recip();
    let (mut tn, mut tf) = (ray.t_min, ray.t_max);
    for a in 0..3 {
        let t0 = (min[a] - ray.org[a]) * inv[a];
        let t1 = (max[a] - ray.org[a]) * inv[a];
        let (lo, hi) = if t0 < t1 { (t0, t1) } else { (t1, t0) };
        if lo > tn {
            tn = lo;
        }
        if hi < tf {
            tf = hi;
        }
    }
    (tn <= tf).then_some((tn, tf))
}

/// A scene whose box `[0,1]³` has triangles with vertices on two opposite corners.
fn corner_scene() -> Arc<Scene> {
    let mut m = Mesh::default();
    m.tri(Vec3::ZERO, Vec3::X, Vec3::Y);
    m.tri(Vec3::ONE, Vec3::ONE - Vec3::X, Vec3::ONE - Vec3::Z);
    m.scene("corners")
}

/// A tree's closest and any-hit answers to a ray.
type Query = Box<dyn Fn(&Ray) -> (Option<Hit>, bool)>;

fn trees<K: Kernel>(s: &Arc<Scene>, exact: bool) -> [Query; 2] {
    let p = KdParams {
        kernel: kernel_kind::<K>(),
        exact,
        ..KdParams::default()
    };
    let c = KdTree::<K, CompactLayout>::build(s.clone(), &p).unwrap();
    let w = KdTree::<K, WideLayout>::build(
        s.clone(),
        &KdParams {
            layout: accel_core::structures::kdtree::params::Layout::Wide,
            ..p
        },
    )
    .unwrap();
    [
        Box::new(move |r| {
            (
                c.intersect(r, &mut NoCounters),
                c.occluded(r, &mut NoCounters),
            )
        }),
        Box::new(move |r| {
            (
                w.intersect(r, &mut NoCounters),
                w.occluded(r, &mut NoCounters),
            )
        }),
    ]
}

/// A ray from outside aimed exactly at the box corner (0,0,0), a vertex of triangle 0 (d = −o,
/// so o + 1·d = 0 exactly): in exact arithmetic it touches the box only at that point, at t = 1
/// on every axis. In f32 the crossings `(0 − o)·(1/d)` round to 1 or a neighbour, and for some
/// origins the slab interval comes out empty (entry > exit), so the plain traversal never
/// enters the root — yet both kernels hit the vertex (brute force), and the exact traversal's
/// margins and fat root find it. The first case is the one the exploration found; the rest are
/// found here from a seed, each checked to have the empty f32 interval.
#[test]
fn corner_vertex_hit_missed_only_by_the_plain_traversal() {
    let s = corner_scene();
    let h = f32::from_bits;
    let known = Ray::new(
        Vec3::new(h(0x3f3e6f68), h(0x3fbfd2a8), h(0xc01d95cf)),
        Vec3::new(h(0xbf3e6f68), h(0xbfbfd2a8), h(0x401d95cf)),
        0.0,
        f32::INFINITY,
    );
    let mut cases = vec![known];
    let mut r = rng(11);
    while cases.len() < 50 {
        let o = Vec3::new(
            r.gen_range(-3.0..3.0),
            r.gen_range(-3.0..3.0),
            r.gen_range(-3.0..3.0),
        );
        let ray = Ray::new(o, -o, 0.0, f32::INFINITY);
        if plain_slab(&ray, Vec3::ZERO, Vec3::ONE).is_none() {
            cases.push(ray);
        }
    }
    fn check<K: Kernel>(s: &Arc<Scene>, cases: &[Ray]) -> usize {
        let truth = brute::<K>(s, cases);
        let exact = trees::<K>(s, true);
        let plain = trees::<K>(s, false);
        let mut shown = 0;
        for (ray, want) in cases.iter().zip(&truth) {
            assert!(
                plain_slab(ray, Vec3::ZERO, Vec3::ONE).is_none(),
                "{}: the f32 slab interval is not empty",
                ray.to_hex()
            );
            for t in &exact {
                let (c, o) = t(ray);
                assert!(
                    hits_equal(&c, want),
                    "{} exact: {c:?} vs {want:?}",
                    ray.to_hex()
                );
                assert_eq!(o, want.is_some());
            }
            if let Some(hit) = want {
                // The hit brute force reports is the corner vertex.
                assert_eq!(hit.prim, 0, "{}", ray.to_hex());
                assert!((hit.t - 1.0).abs() < 1e-6, "{}", ray.to_hex());
                for t in &plain {
                    let (c, o) = t(ray);
                    assert_eq!(c, None, "{} exact=false found {c:?}", ray.to_hex());
                    assert!(!o);
                }
                shown += 1;
            }
        }
        shown
    }
    let wt = check::<Watertight>(&s, &cases);
    let mt = check::<MollerTrumbore>(&s, &cases);
    eprintln!(
        "corner hits missed by exact=false: watertight {wt}, mt {mt} of {}",
        cases.len()
    );
    // The known case hits with both kernels; most of the generated ones too.
    assert!(wt >= 10 && mt >= 10, "watertight {wt}, mt {mt}");
}
