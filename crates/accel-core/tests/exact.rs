//! The exact reference: hand-computed cases, the culling hierarchy against the exact test on every
//! triangle, the f64 filter against the exact path, and the error figures.

use crate::kdtree_support;

use accel_core::exact::{
    self, any_figures, closest_figures, exact_hit, exact_line_t, Exact, NO_ORIGIN,
};
use accel_core::{Accel, Hit, Kernel, Ray, Scene, Vec3, Watertight};
use kdtree_support::{down, procedural, rays, soup, sphere, up};
use rand::Rng;
use std::sync::Arc;

fn unit_tri() -> [Vec3; 3] {
    [
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(0.0, 1.0, 1.0),
    ]
}

fn ray(o: Vec3, d: Vec3) -> Ray {
    Ray::new(o, d, 0.0, f32::INFINITY)
}

fn scene_of(tris: &[[Vec3; 3]]) -> Arc<Scene> {
    let p: Vec<Vec3> = tris.iter().flatten().copied().collect();
    let idx = (0..tris.len() as u32)
        .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
        .collect();
    Arc::new(Scene::new("hand", p, idx).unwrap())
}

#[test]
fn rays_through_vertices_and_edges_hit_the_closed_triangle() {
    let t = unit_tri();
    for (p, u, v) in [
        (Vec3::new(0.0, 0.0, 0.0), 0.0, 0.0),
        (Vec3::new(1.0, 0.0, 0.0), 1.0, 0.0),
        (Vec3::new(0.0, 1.0, 0.0), 0.0, 1.0),
        (Vec3::new(0.5, 0.0, 0.0), 0.5, 0.0),
        (Vec3::new(0.0, 0.25, 0.0), 0.0, 0.25),
        (Vec3::new(0.5, 0.5, 0.0), 0.5, 0.5),
    ] {
        let h = exact::triangle(&ray(p, Vec3::Z), &t).unwrap_or_else(|| panic!("{p}"));
        assert_eq!(h, (1.0, u, v), "{p}");
    }
    // One ulp outside an edge or a vertex is a miss, however close.
    for p in [
        Vec3::new(down(0.0), 0.5, 0.0),
        Vec3::new(0.5, down(0.0), 0.0),
        Vec3::new(up(0.5), 0.5, 0.0),
        Vec3::new(up(1.0), 0.0, 0.0),
        Vec3::new(-1e-30, -1e-30, 0.0),
    ] {
        assert_eq!(exact::triangle(&ray(p, Vec3::Z), &t), None, "{p}");
    }
}

#[test]
fn parallel_in_plane_and_degenerate_never_hit() {
    let t = unit_tri();
    // Parallel above the plane, in the plane across the interior, and along an edge.
    for r in [
        ray(Vec3::new(0.2, 0.2, 0.0), Vec3::X),
        ray(Vec3::new(-1.0, 0.2, 1.0), Vec3::X),
        ray(Vec3::new(-1.0, 0.0, 1.0), Vec3::X),
    ] {
        assert_eq!(exact::triangle(&r, &t), None, "{}", r.to_hex());
    }
    let r = ray(Vec3::new(0.5, 0.0, -1.0), Vec3::Z);
    for deg in [
        [Vec3::ZERO, Vec3::X, Vec3::X * 2.0],
        [Vec3::X, Vec3::X, Vec3::Y],
        [Vec3::ONE; 3],
    ] {
        assert_eq!(exact::triangle(&r, &deg), None);
    }
}

#[test]
fn t_is_compared_exactly_at_the_interval_ends() {
    let t = unit_tri();
    let o = Vec3::new(0.25, 0.25, 0.0);
    // t* = 1 exactly: both ends inclusive, one ulp less is out.
    let r = |t_min: f32, t_max: f32| Ray::new(o, Vec3::Z, t_min, t_max);
    assert!(exact::triangle(&r(0.0, 1.0), &t).is_some());
    assert!(exact::triangle(&r(1.0, 2.0), &t).is_some());
    assert!(exact::triangle(&r(0.0, down(1.0)), &t).is_none());
    assert!(exact::triangle(&r(up(1.0), 2.0), &t).is_none());
    // t* = 1/3 is no f32; RN(1/3) lies above it, so t_max = RN(1/3) accepts the hit and
    // t_min = RN(1/3) rejects it, though both report t = RN(1/3). Kernels cannot tell.
    let third = 1.0f32 / 3.0;
    assert!((third as f64) > 1.0 / 3.0);
    let r3 = |t_min: f32, t_max: f32| Ray::new(o, Vec3::new(0.0, 0.0, 3.0), t_min, t_max);
    assert_eq!(
        exact::triangle(&r3(0.0, third), &t).map(|h| h.0),
        Some(third)
    );
    assert_eq!(exact::triangle(&r3(third, 1.0), &t), None);
    // The kernels compare their unrounded f64 distance with the ray's interval too, so they agree
    // (before that fix they accepted the hit: its rounded t equals t_min).
    let k = Watertight::prepare(&r3(third, 1.0));
    assert!(Watertight::intersect(&k, &t, third, 1.0).is_none());
    let k = Watertight::prepare(&r3(0.0, third));
    assert_eq!(
        Watertight::intersect(&k, &t, 0.0, third).map(|h| h.0),
        Some(third)
    );
}

#[test]
fn shared_edge_is_a_tie_won_by_the_lowest_id() {
    let a = [
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(0.0, 1.0, 1.0),
    ];
    let b = [
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(1.0, 1.0, 1.0),
    ];
    let s = scene_of(&[b, a]);
    let e = Exact::new(s.clone());
    e.validate().unwrap();
    let r = ray(Vec3::new(0.3, 0.3, 0.0), Vec3::Z);
    assert!(exact::triangle(&r, &a).is_some() && exact::triangle(&r, &b).is_some());
    let h = e.closest(&r).unwrap();
    assert_eq!((h.t, h.prim), (1.0, 0));
    // A nearer triangle wins even when it is hit only on its edge.
    let near = [
        Vec3::new(0.3, 0.0, 0.5),
        Vec3::new(0.3, 1.0, 0.5),
        Vec3::new(-1.0, 0.0, 0.5),
    ];
    let s = scene_of(&[b, a, near]);
    let h = Exact::new(s).closest(&r).unwrap();
    assert_eq!((h.t, h.prim), (0.5, 2));
}

#[test]
fn sliver_self_hit_of_issue_7_is_behind_the_origin() {
    let h = |b: u32| f32::from_bits(b);
    let tri = [
        Vec3::new(h(0x410139f5), h(0x3f489818), h(0xc00fee0f)),
        Vec3::new(h(0x40a15ff9), h(0xc04853ef), h(0xc03c425f)),
        Vec3::new(h(0x40a16016), h(0xc04853e4), h(0xc03c4395)),
    ];
    let r = ray(
        Vec3::new(h(0x40d79a3e), h(0xbf716f28), h(0xc0237ef6)),
        Vec3::new(h(0xbf69e555), h(0x3ec4bdf8), h(0xbe07c1f1)),
    );
    assert_eq!(exact::triangle(&r, &tri), None);
    let t = exact_line_t(&r, &tri).expect("the line crosses the sliver");
    let t = t.to_f64().value();
    assert!((t + 5.38e-4).abs() < 1e-6, "exact t of the line {t}");
    // Both kernels now agree with exact about this ray (the f64 plane-equation fix).
    let k = Watertight::prepare(&r);
    assert_eq!(Watertight::intersect(&k, &tri, 0.0, f32::INFINITY), None);
}

#[test]
fn huge_t_and_malformed_rays_do_not_hit() {
    let t = unit_tri();
    // t* = 1 / 1e-45 overflows f32: not reported.
    let r = ray(
        Vec3::new(0.25, 0.25, 0.0),
        Vec3::new(0.0, 0.0, f32::from_bits(1)),
    );
    assert_eq!(exact::triangle(&r, &t), None);
    let s = scene_of(&[t]);
    let e = Exact::new(s);
    for r in [
        ray(Vec3::new(f32::NAN, 0.25, 0.0), Vec3::Z),
        ray(Vec3::new(0.25, 0.25, 0.0), Vec3::ZERO),
        ray(Vec3::new(0.25, 0.25, f32::NEG_INFINITY), Vec3::Z),
        ray(
            Vec3::new(0.25, 0.25, 0.0),
            Vec3::new(0.0, 0.0, f32::INFINITY),
        ),
        Ray::new(Vec3::new(0.25, 0.25, 0.0), Vec3::Z, 2.0, 1.0),
        Ray::new(Vec3::new(0.25, 0.25, 0.0), Vec3::Z, 0.0, f32::NAN),
    ] {
        assert_eq!(e.closest(&r), None, "{}", r.to_hex());
        assert!(!e.any(&r), "{}", r.to_hex());
    }
}

/// The hierarchy never changes the answer: equal to the exact test on every triangle.
#[test]
fn hierarchy_equals_the_exact_test_on_every_triangle() {
    let scenes = [
        soup(300, 5),
        sphere(12, 16, Vec3::new(0.5, 0.25, 0.0)),
        procedural("slivers:n=300,seed=2"),
        kdtree_support::box_room(),
        kdtree_support::quad_grid(),
    ];
    for s in scenes {
        let e = Exact::new(s.clone());
        e.validate().unwrap();
        for r in rays(&s, 600, 9) {
            // t and primitive are exact; u and v are rounded approximations.
            let key = |h: Option<Hit>| h.map(|h| (h.t.to_bits(), h.prim));
            let want = exact::brute_force(&s, &r);
            assert_eq!(key(e.closest(&r)), key(want), "{} {}", s.name(), r.to_hex());
            assert_eq!(e.any(&r), want.is_some(), "{} {}", s.name(), r.to_hex());
        }
    }
}

/// The f64 filter agrees with the exact path whenever it decides, on well- and ill-conditioned
/// triangles, far from the origin and near it.
#[test]
fn filter_never_contradicts_the_exact_path() {
    use accel_core::exact::arith::{filter, Filtered, RayF64};
    let mut rng = kdtree_support::rng(17);
    let mut decided = 0;
    for i in 0..20_000 {
        let scale: f32 = [1e-3, 1.0, 1e3, 1e6][i % 4];
        let off = Vec3::splat([0.0, 1e3, 1e5, 1e7][(i / 4) % 4]);
        let p = |rng: &mut rand_pcg::Pcg64| {
            off + (Vec3::new(rng.gen(), rng.gen(), rng.gen()) - 0.5) * scale
        };
        let (a, b) = (p(&mut rng), p(&mut rng));
        // Every third a sliver: the third vertex close to the first edge.
        let c = if i % 3 == 0 {
            a + (b - a) * rng.gen::<f32>() + Vec3::splat(scale * 1e-5)
        } else {
            p(&mut rng)
        };
        let tri = [a, b, c];
        let o = p(&mut rng);
        let target = a * 0.3 + b * 0.3 + c * 0.4;
        let r = Ray::new(
            o,
            target - o + Vec3::splat(rng.gen_range(-0.1..0.1) * scale),
            0.0,
            2.0,
        );
        let want = exact_hit(&r, &tri);
        match filter(&RayF64::new(&r), &tri) {
            Filtered::Miss => {
                decided += 1;
                assert!(want.is_none(), "filter missed a hit: {}", r.to_hex())
            }
            Filtered::Hit { lo, hi, t, .. } => {
                decided += 1;
                let w = want.unwrap_or_else(|| panic!("filter invented a hit: {}", r.to_hex()));
                let x = w.t_exact.to_f64().value();
                assert!(lo <= x && x <= hi, "t* {x} outside [{lo}, {hi}]");
                if let Some(t) = t {
                    assert_eq!(t, w.t, "rounded t differs: {}", r.to_hex());
                }
            }
            Filtered::Unsure => {}
        }
    }
    assert!(
        decided > 15_000,
        "the filter decides most pairs ({decided})"
    );
}

#[test]
fn error_figures_count_what_they_name() {
    let t0 = unit_tri();
    let t1 = unit_tri().map(|v| v + Vec3::Z); // behind t0
    let s = scene_of(&[t0, t1]);
    let e = Exact::new(s.clone());
    let inside = ray(Vec3::new(0.25, 0.25, 0.0), Vec3::Z);
    let outside = ray(Vec3::new(2.0, 2.0, 0.0), Vec3::Z);
    let rs = [inside, inside, inside, outside, inside, inside];
    let exact: Vec<Option<Hit>> = rs.iter().map(|r| e.closest(r)).collect();
    assert_eq!(exact.len(), 6);
    assert_eq!(exact[0].map(|h| (h.t, h.prim)), Some((1.0, 0)));
    let h = |t: f32, prim: u32| {
        Some(Hit {
            t,
            prim,
            u: 0.25,
            v: 0.25,
        })
    };
    let answers = [
        h(1.0, 0),                        // right
        None,                             // false miss
        h(2.0, 1),                        // wrong primitive (farther), 2^23 ulps off
        h(5.0, 0), // false hit, and an invalid one (t0 is not hit by this ray)
        h(f32::from_bits(0x3f800001), 0), // right primitive, one ulp off
        h(1.0, 1), // exact t, other triangle: a neighbour, not wrong
    ];
    let origins = [NO_ORIGIN, NO_ORIGIN, NO_ORIGIN, 0, NO_ORIGIN, NO_ORIGIN];
    let f = closest_figures(&s, &rs, Some(&origins), &answers, &exact);
    assert_eq!(
        (
            f.rays,
            f.exact_hits,
            f.false_miss,
            f.false_hit,
            f.wrong_prim
        ),
        (6, 5, 1, 1, 1)
    );
    assert_eq!(f.neighbour, 1);
    assert_eq!((f.invalid_hit, f.secondary_rays, f.self_hit), (1, 1, 1));
    assert_eq!(
        f.t_outside, 0,
        "the ray from (2, 2) does not cross t0 at all"
    );
    assert_eq!((f.ulp_max, f.ulp_p99), (1 << 23, 1 << 23));
    assert!((f.ulp_mean - (0.0 + 8388608.0 + 1.0 + 0.0) / 4.0).abs() < 1e-9);
    assert!((f.error_rate - 3.0 / 6.0).abs() < 1e-12);
    assert!(!f.is_exact());
    let exact_again = closest_figures(&s, &rs, None, &exact, &exact);
    assert!(exact_again.is_exact() && exact_again.secondary_rays == 0);

    let fa = any_figures(
        &rs,
        &[true, false, true, true, true, true],
        &[true, true, true, false, true, true],
    );
    assert_eq!((fa.false_miss, fa.false_hit, fa.exact_hits), (1, 1, 5));
}
