//! `ray5d` (5-D ray classification) against brute force with the same kernel, bit for bit:
//! every option (both beam tests, lazy and eager, leaf size and depth variants, the memory cap),
//! procedural scenes and shared meshes; lazy and eager trees answer identically; concurrent
//! tracing from 1, 2 and 8 threads answers as single-threaded tracing and never builds a node
//! twice; the cap is respected and answers stay exact at it; rays exactly on direction-cube face
//! boundaries (|dx| = |dy| and the like), axis-parallel rays with ±0 components, origins on,
//! inside and outside the box boundary, and origins so far away that the ray is answered from
//! its face's root.

// Rays, answers and truths are indexed in parallel.
#![allow(clippy::needless_range_loop)]

use crate::kdtree_support;

use accel_core::structures::ray5d::{Ray5d, Ray5dParams};
use accel_core::{Accel, Build, DynAccel, Hit, Ray, Scene, Vec3, Watertight};
use kdtree_support::*;
use rand::Rng;
use std::sync::Arc;

/// Specs every small scene is checked with (both kernels are appended by `check_specs`).
const SPECS: &[&str] = &[
    "ray5d",
    "ray5d:test=sat",
    "ray5d:max_prims=1,max_depth=6",
    "ray5d:max_prims=64,max_depth=3,test=sat",
    "ray5d:lazy=false,max_depth=2",
    "ray5d:lazy=false,max_depth=3,max_bytes=3000000",
    "ray5d:max_depth=0",
    "ray5d:min_size=0.125",
];

#[test]
fn procedural_and_helper_scenes_every_option() {
    check_specs_on_test_scenes(SPECS, 300, 41);
}

#[test]
fn shared_meshes() {
    // Few rays on the two large meshes: a cold lazy tree costs ~28 ms per ray there (each ray
    // builds its own path of 5-D nodes), and every ray is checked by four trees.
    for (name, n) in [
        ("bunny_lowres.obj", 200),
        ("stadium_teapot.obj", 32),
        ("staircase2.obj", 32),
    ] {
        let Some(s) = mesh(name) else { continue };
        check_specs(&s, &["ray5d", "ray5d:test=sat"], &rays(&s, n, 42), name);
    }
}

fn build(scene: &Arc<Scene>, p: Ray5dParams) -> Ray5d<Watertight> {
    Ray5d::<Watertight>::build(scene.clone(), &p).unwrap_or_else(|e| panic!("{e}"))
}

fn answers(a: &dyn DynAccel, rays: &[Ray]) -> (Vec<Option<Hit>>, Vec<bool>) {
    let mut h = vec![None; rays.len()];
    a.intersect_batch(rays, &mut h);
    let mut o = vec![false; rays.len()];
    a.occluded_batch(rays, &mut o);
    (h, o)
}

#[test]
fn lazy_and_eager_trees_answer_identically() {
    let s = procedural("sphere:tris=2000");
    let rays = rays(&s, 600, 43);
    let d = Ray5dParams {
        max_depth: 3,
        ..Ray5dParams::default()
    };
    let lazy = build(&s, d);
    let eager = build(&s, Ray5dParams { lazy: false, ..d });
    assert!(Accel::lazy_stats(&lazy).is_some() && Accel::lazy_stats(&eager).is_none());
    let before = eager.ray5d_stats();
    assert!(before.nodes > 6, "the eager build made the tree up front");
    let (a, b) = (answers(&lazy, &rays), answers(&eager, &rays));
    for i in 0..rays.len() {
        assert!(
            hits_equal(&a.0[i], &b.0[i]),
            "ray {i}: {:?} vs {:?}",
            a.0[i],
            b.0[i]
        );
    }
    assert_eq!(a.1, b.1);
    assert_eq!(eager.ray5d_stats(), before, "tracing grew the eager tree");
    assert!(lazy.lazy_now().made_in_trace > 0);
    assert!(
        lazy.ray5d_stats().nodes < before.nodes,
        "lazy made only what rays reached"
    );
    Accel::validate(&lazy).unwrap();
    Accel::validate(&eager).unwrap();
}

#[test]
fn concurrent_tracing_answers_as_single_threaded_and_never_builds_twice() {
    let s = mesh("bunny_lowres.obj").unwrap_or_else(|| procedural("soup:n=3000,seed=5"));
    let rays = rays(&s, 3000, 44);
    let p = Ray5dParams::default();
    let single = build(&s, p);
    let want = answers(&single, &rays);
    let truth = brute::<Watertight>(&s, &rays);
    check_dyn(&single, &rays, &truth, "single-threaded");
    for threads in [1, 2, 8] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let t = build(&s, p);
        let (hits, any) = pool.install(|| {
            (
                accel_core::accel::par_intersect(&t, &rays),
                accel_core::accel::par_occluded(&t, &rays),
            )
        });
        for i in 0..rays.len() {
            assert!(
                hits_equal(&hits[i], &want.0[i]),
                "{threads} threads, ray {i}"
            );
        }
        assert_eq!(any, want.1, "{threads} threads");
        // The byte counter equals what the tree holds: a node made twice would be counted twice.
        Accel::validate(&t).unwrap_or_else(|e| panic!("{threads} threads: {e}"));
        let l = t.lazy_now();
        assert_eq!(l.nodes, t.ray5d_stats().nodes, "{threads} threads");
        assert_eq!(l.made_in_trace + 6, l.nodes, "{threads} threads");
    }
}

#[test]
fn memory_cap_is_respected_and_answers_stay_exact_at_it() {
    let s = procedural("soup:n=1500,seed=3");
    let rays = rays(&s, 800, 45);
    let truth = brute::<Watertight>(&s, &rays);
    // What the six roots alone hold: the bytes of a lazy tree before any ray.
    let roots = build(&s, Ray5dParams::default()).lazy_now().bytes;
    for lazy in [true, false] {
        for cap in [roots + 20_000, roots + 200_000] {
            let t = build(
                &s,
                Ray5dParams {
                    max_bytes: cap,
                    lazy,
                    ..Ray5dParams::default()
                },
            );
            check_dyn(&t, &rays, &truth, &format!("lazy={lazy} cap={cap}"));
            Accel::validate(&t).unwrap();
            let l = t.lazy_now();
            assert!(l.bytes <= cap, "lazy={lazy}: {} > {cap}", l.bytes);
            assert!(
                l.refused_at_cap > 0,
                "lazy={lazy} cap={cap}: the cap was never reached"
            );
        }
    }
    // A cap below what the six roots need is refused with the figure.
    let e = build_err("ray5d:max_bytes=1000", &s);
    assert!(e.contains("max_bytes") && e.contains("six roots"), "{e}");
}

/// Rays whose directions lie exactly on the edges and corners of the direction cube
/// (|dx| = |dy|, |dy| = |dz|, |dx| = |dz|, all three), with ±0 in the other components, aimed at
/// triangle vertices and centroids from outside, inside and on the box faces.
fn face_boundary_rays(s: &Scene, n: usize, seed: u64) -> Vec<Ray> {
    let mut r = rng(seed);
    let b = s.bounds();
    let mut out = Vec::new();
    let signs = |r: &mut rand_pcg::Pcg64| if r.gen() { 1.0f32 } else { -1.0 };
    for i in 0..n {
        let tri = s.triangle(r.gen_range(0..s.num_triangles()));
        let target = if i % 2 == 0 {
            tri[r.gen_range(0..3)]
        } else {
            (tri[0] + tri[1] + tri[2]) / 3.0
        };
        let m = r.gen_range(0.25f32..2.0);
        let z = if r.gen() { 0.0f32 } else { -0.0 };
        let small = r.gen_range(0.0f32..1.0) * m;
        let (sx, sy, sz) = (signs(&mut r), signs(&mut r), signs(&mut r));
        let d = match i % 7 {
            0 => Vec3::new(sx * m, sy * m, z),
            1 => Vec3::new(z, sy * m, sz * m),
            2 => Vec3::new(sx * m, z, sz * m),
            3 => Vec3::new(sx * m, sy * m, sz * m),
            4 => Vec3::new(sx * m, sy * m, sz * small),
            5 => Vec3::new(sx * small, sy * m, sz * m),
            _ => Vec3::new(sx * m, sy * small, sz * m),
        };
        let back = match i % 3 {
            0 => (b.extent().max_element() * 2.0).max(1.0),
            1 => r.gen_range(0.0f32..0.5),
            _ => 0.0,
        };
        let o = target - d * back;
        out.push(Ray::new(o, d, 0.0, f32::INFINITY));
        // The same direction from the point where it enters the scene box (an origin on a face).
        let tn = (0..3)
            .filter(|&a| d[a] != 0.0)
            .map(|a| ((b.min[a] - o[a]) / d[a]).min((b.max[a] - o[a]) / d[a]))
            .fold(0.0f32, f32::max);
        out.push(Ray::new(o + d * tn, d, 0.0, f32::INFINITY));
    }
    out
}

#[test]
fn rays_on_direction_cube_face_boundaries() {
    for s in [
        procedural("sphere:tris=2000"),
        box_room(),
        quad_grid(),
        grid_lattice(),
    ] {
        let rays = face_boundary_rays(&s, 500, 46);
        assert!(rays.iter().any(|r| r.dir.x.abs() == r.dir.y.abs()));
        check_specs(
            &s,
            &["ray5d", "ray5d:test=sat,max_prims=2"],
            &rays,
            s.name(),
        );
    }
}

#[test]
fn axis_parallel_signed_zeros_and_rays_in_lattice_planes() {
    let s = grid_lattice();
    let rays = lattice_rays();
    assert!(rays.iter().any(|r| r
        .dir
        .to_array()
        .iter()
        .any(|c| c.to_bits() == (-0.0f32).to_bits())));
    check_specs(
        &s,
        &["ray5d", "ray5d:max_prims=1,test=sat"],
        &rays,
        "lattice",
    );
}

#[test]
fn far_origins_are_answered_from_the_root_and_stay_exact() {
    let s = procedural("sphere:tris=2000");
    let c = s.bounds().center();
    let mut r = rng(47);
    let mut rays = Vec::new();
    for i in 0..300 {
        let tri = s.triangle(r.gen_range(0..s.num_triangles()));
        let dist = [1e3f32, 1e5, 1e7, 1e9][i % 4];
        let d = Vec3::new(
            r.gen_range(-1.0..1.0),
            r.gen_range(-1.0..1.0),
            r.gen_range(-1.0..1.0),
        )
        .normalize();
        let o = c + d * dist;
        rays.push(Ray::new(o, tri[0] - o, 0.0, f32::INFINITY));
        rays.push(Ray::new(o, (tri[1] + tri[2]) * 0.5 - o, 0.0, 2.0));
    }
    check_specs(&s, &["ray5d", "ray5d:test=sat"], &rays, "far origins");
    // The nearest of them descend the tree; the farthest stop at the root.
    let t = build(&s, Ray5dParams::default());
    let mut near = accel_core::Counts::default();
    t.intersect(&rays[0], &mut near);
    let mut far = accel_core::Counts::default();
    t.intersect(&rays[6], &mut far);
    assert!(near.nodes > 0, "a ray from 1e3 away descends");
    assert_eq!(
        far.nodes, 0,
        "a ray from 1e9 away is answered from the root"
    );
}

#[test]
fn bad_parameters_are_refused_and_params_round_trip() {
    let s = procedural("soup:n=200,seed=1");
    assert_refused(
        &[
            ("ray5d:max_depth=21", "integer 0..=20"),
            ("ray5d:max_prims=0", "integer >= 1"),
            ("ray5d:test=exact", "box|sat"),
            ("ray5d:max_bytes=0", "integer >= 1"),
            ("ray5d:min_size=2", "[0, 1]"),
            ("ray5d:lazy=maybe", "true|false"),
            ("ray5d:depth=3", "unknown parameter"),
        ],
        &s,
    );
    assert_params_round_trip::<Ray5dParams>(
        "ray5d",
        &[
            "ray5d",
            "ray5d:test=sat,max_prims=4,max_depth=5,min_size=0.01",
            "ray5d:lazy=false,max_depth=2,max_bytes=100000000,kernel=mt",
        ],
        &s,
    );
}
