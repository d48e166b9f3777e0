//! Issue #8: kd-trees whose leaves hold many triangles (several `Tri4` packs per leaf, the last
//! partly padding) stay bit-exact against brute force with the same kernel, for both layouts and
//! kernels and every query option (iterative/recursive, stack/stackless shadow rays, with and
//! without mailboxing), on adversarial scenes: sliver fans, duplicates across pack boundaries
//! (equal-t ties to the lowest id), far offsets, shared edges and vertices, lattice planes; with
//! grazing rays, rays through vertices and edges, axis-parallel ±0 rays and far origins.

use crate::kdtree_support;

use accel_core::structures::kdtree::{build_tree, BuildNode, CompactLayout, KdParams, WideLayout};
use accel_core::{MollerTrumbore, Ray, Scene, Vec3, Watertight};
use kdtree_support::*;
use rand::Rng;
use std::sync::Arc;

/// Big leaves: a traversal step costs ten intersection tests, depth at most 8, no leaf split below
/// 8 primitives.
fn big_leaf_params() -> KdParams {
    KdParams {
        cost_traverse: 200.0,
        max_depth: Some(8),
        min_prims: 8,
        ..KdParams::default()
    }
}

/// (largest leaf, leaves with more than 4 primitives, leaves whose last pack has padding).
fn leaf_sizes(t: &BuildNode) -> (usize, usize, usize) {
    match t {
        BuildNode::Leaf { prims } => {
            let n = prims.len();
            (n, (n > 4) as usize, (n > 1 && n % 4 != 0) as usize)
        }
        BuildNode::Inner { children, .. } => {
            let (a, b) = (leaf_sizes(&children[0]), leaf_sizes(&children[1]));
            (a.0.max(b.0), a.1 + b.1, a.2 + b.2)
        }
    }
}

/// Extra adversarial rays for `scene`: grazing (nearly in a triangle's plane) onto triangle points,
/// exactly through vertices from far origins (1e3..1e5 scene extents away), along edges.
fn hard_rays(scene: &Scene, n: usize, seed: u64) -> Vec<Ray> {
    let mut r = rng(seed);
    let b = scene.bounds();
    let ext = b.extent().max_element().max(1e-3);
    let nt = scene.num_triangles();
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let t = scene.triangle(r.gen_range(0..nt));
        let k = r.gen_range(0..3);
        let p = match r.gen_range(0..3) {
            0 => t[k],
            1 => t[k] + (t[(k + 1) % 3] - t[k]) * 0.5,
            _ => (t[0] + t[1] + t[2]) / 3.0,
        };
        let ray = match out.len() % 4 {
            0 | 1 => {
                // Grazing: along the plane, tilted by 1e-3..1e-6 out of it.
                let e1 = t[1] - t[0];
                let e2 = t[2] - t[0];
                let nrm = e1.cross(e2).normalize_or_zero();
                let along = (t[(k + 1) % 3] - t[k]).normalize_or_zero();
                if nrm == Vec3::ZERO || along == Vec3::ZERO {
                    continue;
                }
                let tilt = 10f32.powf(r.gen_range(-6.0..-3.0)) * if r.gen() { 1.0 } else { -1.0 };
                let d = along + nrm * tilt;
                Ray::new(p - d * ext * 1.5, d, 0.0, f32::INFINITY)
            }
            2 => {
                // Far origin.
                let far = ext * 10f32.powf(r.gen_range(3.0..5.0));
                let dir = Vec3::new(
                    r.gen_range(-1.0..1.0),
                    r.gen_range(-1.0..1.0),
                    r.gen_range(-1.0..1.0),
                )
                .normalize_or_zero();
                if dir == Vec3::ZERO {
                    continue;
                }
                let o = p + dir * far;
                Ray::new(o, p - o, 0.0, f32::INFINITY)
            }
            _ => {
                // Along an edge line from outside (lying in the triangle's plane).
                let e = t[(k + 1) % 3] - t[k];
                if e == Vec3::ZERO {
                    continue;
                }
                Ray::new(t[k] - e * 2.0, e, 0.0, f32::INFINITY)
            }
        };
        out.push(ray);
    }
    out
}

/// Build the big-leaf tree of `scene` (and, for comparison, with `min_prims=16`), flatten it into
/// both layouts with both kernels, and check every query option against brute force.
fn check_scene(scene: &Arc<Scene>, rays: &[Ray], label: &str) {
    let mt = brute::<MollerTrumbore>(scene, rays);
    let wt = brute::<Watertight>(scene, rays);
    let hits = wt.iter().filter(|h| h.is_some()).count();
    assert!(
        hits * 5 > rays.len(),
        "{label}: only {hits} of {} rays hit",
        rays.len()
    );
    for p in [
        big_leaf_params(),
        KdParams {
            min_prims: 16,
            max_depth: Some(5),
            ..big_leaf_params()
        },
    ] {
        let tree = build_tree(scene, &p).unwrap_or_else(|e| panic!("{label}: {e}"));
        let (max_leaf, multi, padded) = leaf_sizes(&tree);
        eprintln!(
            "{label} min_prims={}: largest leaf {max_leaf}, {multi} leaves of >4, {padded} padded",
            p.min_prims
        );
        assert!(
            max_leaf >= 8 && multi > 0 && padded > 0,
            "{label}: leaves too small to test packs ({max_leaf}, {multi}, {padded})"
        );
        let l = format!("{label} min_prims={}", p.min_prims);
        flatten_and_check::<MollerTrumbore, CompactLayout>(scene, &p, &tree, rays, &mt, &l);
        flatten_and_check::<MollerTrumbore, WideLayout>(scene, &p, &tree, rays, &mt, &l);
        flatten_and_check::<Watertight, CompactLayout>(scene, &p, &tree, rays, &wt, &l);
        flatten_and_check::<Watertight, WideLayout>(scene, &p, &tree, rays, &wt, &l);
    }
}

fn all_rays(scene: &Scene, n: usize, seed: u64) -> Vec<Ray> {
    let mut v = rays(scene, n, seed);
    v.extend(hard_rays(scene, n, seed + 1000));
    v
}

/// A fan of 5-long, 1e-4-wide slivers around shared vertices, in a few orientations.
fn sliver_fans() -> Arc<Scene> {
    let mut m = Mesh::default();
    let mut r = rng(21);
    for f in 0..12 {
        let c = Vec3::new(r.gen(), r.gen(), r.gen()) * 4.0;
        let axis = Vec3::new(
            r.gen_range(-1.0..1.0),
            r.gen_range(-1.0..1.0),
            r.gen_range(-1.0..1.0),
        )
        .normalize();
        let side = axis.any_orthonormal_vector();
        let up = axis.cross(side);
        for i in 0..19 {
            let a = i as f32 * 0.3 + f as f32;
            let w = if i % 2 == 0 { 1e-4 } else { 1e-3 };
            let tip = c + axis * 5.0;
            m.tri(c, tip, tip + (side * a.cos() + up * a.sin()) * w);
        }
    }
    m.scene("sliver_fans")
}

/// Duplicated quads (equal-t ties within and across packs of a leaf), overlapping coplanar
/// triangles with different ids in scrambled order, and shared-edge grids.
fn duplicates() -> Arc<Scene> {
    let mut m = Mesh::default();
    for k in 0..4 {
        let z = k as f32 * 0.5;
        // Nine copies of the same quad: 18 triangles, ids spread over 5 packs.
        for _ in 0..9 {
            m.aa_quad(2, z, 0.0, 1.0, 0.0, 1.0);
        }
        // Interleaved with a shared-edge grid.
        for j in 0..4 {
            for i in 0..4 {
                m.aa_quad(
                    2,
                    z + 0.25,
                    i as f32 * 0.25,
                    (i + 1) as f32 * 0.25,
                    j as f32 * 0.25,
                    (j + 1) as f32 * 0.25,
                );
            }
        }
    }
    // Vertical walls along the grid lines (rays along them lie in the planes).
    for i in 0..=4 {
        m.aa_quad(0, i as f32 * 0.25, 0.0, 1.0, 0.0, 2.0);
    }
    m.scene("duplicates")
}

/// A soup and a UV sphere translated far from the origin (1e5 and 3e6).
fn far_offset() -> Arc<Scene> {
    let mut m = Mesh::default();
    let s = soup(300, 22);
    let off = Vec3::new(1e5, -1e5, 1e5);
    for i in 0..s.num_triangles() {
        let t = s.triangle(i);
        m.tri(t[0] * 10.0 + off, t[1] * 10.0 + off, t[2] * 10.0 + off);
    }
    let sp = sphere(10, 16, Vec3::ZERO);
    let off2 = Vec3::new(3e6, 3e6, -3e6);
    for i in 0..sp.num_triangles() {
        let t = sp.triangle(i);
        m.tri(t[0] * 50.0 + off2, t[1] * 50.0 + off2, t[2] * 50.0 + off2);
    }
    m.scene("far_offset")
}

#[test]
fn big_leaves_sliver_fans() {
    let s = sliver_fans();
    check_scene(&s, &all_rays(&s, 1200, 31), "sliver_fans");
}

#[test]
fn big_leaves_duplicates_and_ties() {
    let s = duplicates();
    check_scene(&s, &all_rays(&s, 1200, 32), "duplicates");
}

#[test]
fn big_leaves_far_offset() {
    let s = far_offset();
    // The two clusters are far apart: rays per cluster so that most hit.
    let mut r = rays(&s, 600, 33);
    r.extend(hard_rays(&s, 1500, 34));
    r.retain(|ray| ray.is_well_formed());
    check_scene(&s, &r, "far_offset");
}

#[test]
fn big_leaves_lattice_and_rooms() {
    let s = grid_lattice();
    let mut r = lattice_rays();
    r.extend(all_rays(&s, 600, 35));
    check_scene(&s, &r, "grid_lattice");
    for s in [box_room(), quad_grid()] {
        let name = s.name().to_string();
        check_scene(&s, &all_rays(&s, 600, 36), &name);
    }
}

#[test]
fn big_leaves_procedural() {
    for spec in ["soup:n=1500,seed=5", "stadium:ratio=100,tris=1500"] {
        let s = procedural(spec);
        check_scene(&s, &all_rays(&s, 800, 37), spec);
    }
}

/// The same through the spec parser and registry (`kdtree:ct=200,max_depth=8,min_prims=8`, both
/// layouts; `check_specs` appends each kernel and compares closest and any hits).
#[test]
fn big_leaf_specs_both_layouts() {
    let specs = [
        "kdtree:ct=200,max_depth=8,min_prims=8,layout=compact",
        "kdtree:ct=200,max_depth=8,min_prims=8,layout=wide",
        "kdtree:ct=200,max_depth=8,min_prims=8,layout=compact,mailbox=true,shadow=stackless",
        "kdtree:ct=200,max_depth=8,min_prims=8,layout=wide,traversal=recursive,mailbox=true",
    ];
    for s in [sliver_fans(), duplicates()] {
        let rays = all_rays(&s, 500, 38);
        check_specs(&s, &specs, &rays, s.name());
    }
}
