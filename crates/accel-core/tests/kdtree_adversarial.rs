//! The kd-tree's numerically adversarial cases, each against brute force with the same kernel
//! (bit-identical hits) for both layouts, every closest-hit and any-hit traversal, with and
//! without mailboxing: ±0 direction components, rays in split planes, rays through split lines
//! and corners, flat cells, hits just past t_split, origins on the root box and inside the tree,
//! interval ends at the hit. Hand-made trees put planes exactly where the geometry is, with both
//! closed classification and Wald & Havran's one-sided placement of planar/touching primitives.

use crate::kdtree_support;

use accel_core::structures::kdtree::params::{AxisRule, BuildAlgo, SplitPos};
use accel_core::structures::kdtree::{
    build_tree, BuildNode, CompactLayout, KdParams, KdTree, WideLayout,
};
use accel_core::{Aabb, Accel, Kernel, MollerTrumbore, Ray, RayBoxData, Scene, Vec3, Watertight};
use kdtree_support::*;
use rand::Rng;
use std::sync::Arc;

/// Check `tree` over `scene` with `rays` for both kernels and layouts and all query options.
/// Returns the number of rays brute force (watertight) says hit.
fn check_tree(scene: &Arc<Scene>, tree: &BuildNode, rays: &[Ray], label: &str) -> usize {
    let p = KdParams::default();
    fn one<K: Kernel>(
        scene: &Arc<Scene>,
        p: &KdParams,
        tree: &BuildNode,
        rays: &[Ray],
        label: &str,
    ) -> usize {
        let truth = brute::<K>(scene, rays);
        let kd = KdTree::<K, CompactLayout>::from_build_node(
            scene.clone(),
            &KdParams {
                kernel: kernel_kind::<K>(),
                ..*p
            },
            tree.clone(),
        )
        .unwrap();
        kd.validate().unwrap_or_else(|e| panic!("{label}: {e}"));
        flatten_and_check::<K, CompactLayout>(scene, p, tree, rays, &truth, label);
        flatten_and_check::<K, WideLayout>(scene, p, tree, rays, &truth, label);
        truth.iter().filter(|h| h.is_some()).count()
    }
    one::<MollerTrumbore>(scene, &p, tree, rays, label);
    one::<Watertight>(scene, &p, tree, rays, label)
}

/// Check hand-made trees with both classifications, and the naive builds.
fn check_all_trees(
    scene: &Arc<Scene>,
    planes: &[(usize, f32)],
    rays: &[Ray],
    label: &str,
) -> usize {
    let mut hits = 0;
    for mode in [Classify::Closed, Classify::OneSided] {
        let t = manual_tree(scene, planes, mode);
        hits = check_tree(scene, &t, rays, &format!("{label} manual {mode:?}"));
    }
    for (axis, split) in [
        (AxisRule::Longest, SplitPos::Middle),
        (AxisRule::RoundRobin, SplitPos::Median),
    ] {
        let p = KdParams {
            build: BuildAlgo::Naive,
            axis,
            split,
            ..KdParams::default()
        };
        let t = build_tree(scene, &p).unwrap();
        check_tree(
            scene,
            &t,
            rays,
            &format!("{label} naive {axis:?} {split:?}"),
        );
    }
    hits
}

fn signed_zero(neg: bool) -> f32 {
    if neg {
        -0.0
    } else {
        0.0
    }
}

/// Triangles around the plane x = s: lying in it, touching it from each side with an edge,
/// crossing it, and parallel just beside it.
fn plane_scene(s: f32) -> Arc<Scene> {
    let mut m = Mesh::default();
    // Lying in the plane.
    m.tri(
        Vec3::new(s, 0.0, 0.0),
        Vec3::new(s, 1.0, 0.0),
        Vec3::new(s, 0.0, 1.0),
    );
    // Touching from the right with the edge y = 1.2 .. 2.2 at z = 0.5.
    m.tri(
        Vec3::new(s, 1.2, 0.5),
        Vec3::new(s, 2.2, 0.5),
        Vec3::new(s + 1.0, 1.7, 0.9),
    );
    // Touching from the left with the edge z = 1.2 .. 2.2 at y = 0.5.
    m.tri(
        Vec3::new(s, 0.5, 1.2),
        Vec3::new(s, 0.5, 2.2),
        Vec3::new(s - 1.0, 0.9, 1.7),
    );
    // Crossing.
    m.tri(
        Vec3::new(s - 0.7, 1.5, 1.5),
        Vec3::new(s + 0.7, 2.5, 1.5),
        Vec3::new(s + 0.2, 1.5, 2.5),
    );
    // Parallel, 1, 2 and 3 ulps beside the plane on the right, and 1 ulp on the left.
    let mut x = s;
    for k in 0..3 {
        x = x.next_up();
        let o = 0.3 * k as f32;
        m.tri(
            Vec3::new(x, 2.6 + o, 0.0),
            Vec3::new(x, 2.9 + o, 0.0),
            Vec3::new(x, 2.6 + o, 0.3),
        );
    }
    let l = s.next_down();
    m.tri(
        Vec3::new(l, 0.0, 2.6),
        Vec3::new(l, 0.4, 2.6),
        Vec3::new(l, 0.0, 3.0),
    );
    // A box around it so cells have room on both sides.
    m.tri(
        Vec3::new(s - 2.0, -0.5, -0.5),
        Vec3::new(s + 2.0, -0.5, -0.5),
        Vec3::new(s + 2.0, 3.5, 3.5),
    );
    m.scene("plane_scene")
}

fn random_dir(r: &mut impl Rng) -> Vec3 {
    loop {
        let d = Vec3::new(
            r.gen_range(-1.0..1.0),
            r.gen_range(-1.0..1.0),
            r.gen_range(-1.0..1.0),
        );
        if d.length_squared() > 0.01 && d.length_squared() <= 1.0 {
            return d;
        }
    }
}

#[test]
fn dir_components_plus_and_minus_zero() {
    let scene = box_room();
    let mut rays = Vec::new();
    let mut r = rng(21);
    for i in 0..scene.num_triangles() {
        let v = scene.triangle(i)[r.gen_range(0..3)];
        let a = r.gen_range(0..3);
        for signs in 0..8u32 {
            let mut d = Vec3::new(
                signed_zero(signs & 1 != 0),
                signed_zero(signs & 2 != 0),
                signed_zero(signs & 4 != 0),
            );
            d[a] = if signs & 4 != 0 { -1.0 } else { 1.0 };
            // From outside the room, from inside, and from exactly the vertex.
            let mut o = v;
            o[a] -= d[a] * 5.0;
            rays.push(Ray::new(o, d, 0.0, f32::INFINITY));
            let mut o = v;
            o[a] -= d[a] * 0.3;
            rays.push(Ray::new(o, d, 0.0, f32::INFINITY));
            rays.push(Ray::new(v, d, 0.0, f32::INFINITY));
        }
    }
    // Rays with one zero component and random others.
    for _ in 0..600 {
        let mut d = random_dir(&mut r);
        d[r.gen_range(0..3)] = signed_zero(r.gen());
        let o = Vec3::new(
            r.gen_range(-0.5..2.5),
            r.gen_range(-0.5..2.5),
            r.gen_range(-0.5..2.5),
        );
        rays.push(Ray::new(o, d, 0.0, f32::INFINITY));
    }
    let neg_zero_hits = {
        let truth = brute::<Watertight>(&scene, &rays);
        rays.iter()
            .zip(&truth)
            .filter(|(r, h)| {
                h.is_some() && r.dir.to_array().iter().any(|x| x.to_bits() == 0x8000_0000)
            })
            .count()
    };
    assert!(
        neg_zero_hits > 100,
        "only {neg_zero_hits} hitting rays with a -0 component"
    );
    let planes = [
        (0, rep(0, 1.0)),
        (1, rep(1, 1.0)),
        (2, rep(2, 1.0)),
        (0, rep(0, 0.5)),
        (1, rep(1, 1.5)),
    ];
    check_all_trees(&scene, &planes, &rays, "±0");
}

#[test]
fn ray_lying_in_split_plane_both_zero_signs() {
    // A ray lying in the plane gives t_split = 0·inf = NaN; the traversal then visits both
    // children with the full interval. The one-sided tree puts the planar triangle and the one
    // touching from the left only into the left child and the one touching from the right only
    // into the right child, so visiting one side (either sign of zero) would miss hits.
    let s = rep(0, 1.0);
    let scene = plane_scene(s);
    let mut rays = Vec::new();
    let mut r = rng(22);
    for i in 0..800 {
        let mut d = random_dir(&mut r);
        d.x = signed_zero(i % 2 == 1);
        let o = Vec3::new(s, r.gen_range(-0.5..3.5), r.gen_range(-0.5..3.5));
        rays.push(Ray::new(o, d, 0.0, f32::INFINITY));
    }
    // Aimed along the plane at the touching edges' points, from both sides.
    for i in 0..200 {
        let t = r.gen::<f32>();
        let (target, from) = if i % 2 == 0 {
            (
                Vec3::new(s, 1.2 + t, 0.5),
                Vec3::new(s, 1.2 + t + r.gen_range(-1.0..1.0), -1.0),
            )
        } else {
            (
                Vec3::new(s, 0.5, 1.2 + t),
                Vec3::new(s, -1.0, 1.2 + t + r.gen_range(-1.0..1.0)),
            )
        };
        let mut d = target - from;
        d.x = signed_zero(i % 4 >= 2);
        rays.push(Ray::new(from, d, 0.0, f32::INFINITY));
    }
    let truth = brute::<Watertight>(&scene, &rays);
    for prim in [1u32, 2] {
        for neg in [false, true] {
            let n = rays
                .iter()
                .zip(&truth)
                .filter(|(ray, h)| {
                    h.is_some_and(|h| h.prim == prim) && ray.dir.x.is_sign_negative() == neg
                })
                .count();
            assert!(n > 5, "only {n} in-plane rays (dir.x = {}0) hit the triangle touching from one side ({prim})", if neg { "-" } else { "+" });
        }
    }
    // The one-sided tree really is one-sided.
    let t = manual_tree(&scene, &[(0, s)], Classify::OneSided);
    let BuildNode::Inner { children, .. } = &t else {
        panic!("{t:?}")
    };
    let (BuildNode::Leaf { prims: l }, BuildNode::Leaf { prims: rr }) =
        (&children[0], &children[1])
    else {
        panic!()
    };
    assert!(
        l.contains(&0)
            && !rr.contains(&0)
            && l.contains(&2)
            && !rr.contains(&2)
            && rr.contains(&1)
            && !l.contains(&1),
        "{l:?} {rr:?}"
    );
    check_all_trees(
        &scene,
        &[(0, s), (1, rep(1, 1.5)), (2, rep(2, 1.5))],
        &rays,
        "in-plane",
    );
}

#[test]
fn ray_through_split_line_and_corner() {
    // Quads meeting at the corner (sx, sy, sz) with edges on the split planes.
    let (sx, sy, sz) = (rep(0, 1.0), rep(1, 1.0), rep(2, 1.0));
    let mut m = Mesh::default();
    for (x0, x1) in [(0.0, sx), (sx, 2.0)] {
        for (y0, y1) in [(0.0, sy), (sy, 2.0)] {
            m.aa_quad(2, sz, x0, x1, y0, y1);
            m.aa_quad(2, 0.0, x0, x1, y0, y1);
        }
    }
    m.aa_quad(0, sx, 0.0, sy, 0.0, sz);
    m.aa_quad(1, sy, sz, 2.0, sx, 2.0);
    m.aa_quad(0, 2.0, 0.0, 2.0, 0.0, 2.0);
    let scene = m.scene("corner");
    let corner = Vec3::new(sx, sy, sz);
    let mut rays = Vec::new();
    let mut r = rng(23);
    for _ in 0..600 {
        let o = corner + random_dir(&mut r) * 3.0;
        rays.push(Ray::new(o, corner - o, 0.0, f32::INFINITY));
    }
    // Through the split line x = sx, y = sy at random heights.
    for _ in 0..600 {
        let p = Vec3::new(sx, sy, r.gen_range(0.0..2.0));
        let o = p + random_dir(&mut r) * 3.0;
        rays.push(Ray::new(o, p - o, 0.0, f32::INFINITY));
    }
    // Along the split line itself (lying in both planes), both directions and signs of zero.
    for i in 0..8 {
        let d = Vec3::new(
            signed_zero(i & 1 != 0),
            signed_zero(i & 2 != 0),
            if i & 4 != 0 { -1.0 } else { 1.0 },
        );
        rays.push(Ray::new(
            Vec3::new(sx, sy, if i & 4 != 0 { 3.0 } else { -1.0 }),
            d,
            0.0,
            f32::INFINITY,
        ));
    }
    let hits = check_all_trees(&scene, &[(0, sx), (1, sy), (2, sz)], &rays, "corner");
    assert!(hits > rays.len() / 2, "{hits} of {} hit", rays.len());
}

#[test]
fn flat_cells_with_triangles_in_the_plane() {
    // Splitting twice at the same plane makes flat cells [s, s] holding the planar triangles.
    let s = rep(0, 1.0);
    let scene = plane_scene(s);
    let mut rays = Vec::new();
    let mut r = rng(24);
    for _ in 0..1500 {
        let p = Vec3::new(s, r.gen_range(-0.2..3.2), r.gen_range(-0.2..3.2));
        let o = p + random_dir(&mut r) * 2.0;
        rays.push(Ray::new(o, p - o, 0.0, f32::INFINITY));
    }
    let planes = [(0, s), (0, s), (1, rep(1, 1.0)), (0, s)];
    let t = manual_tree(&scene, &planes, Classify::Closed);
    let root = scene.bounds();
    let flat = planes_of(&t, root)
        .iter()
        .filter(|(_, _, c)| c.extent().x == 0.0)
        .count();
    assert!(flat > 0, "no flat cell in the tree");
    let hits = check_all_trees(&scene, &planes, &rays, "flat");
    assert!(hits > 500);

    // A completely flat scene (root cell of zero thickness).
    let mut m = Mesh::default();
    for i in 0..8 {
        for j in 0..8 {
            if (i + j) % 3 != 0 {
                m.aa_quad(
                    2,
                    0.5,
                    i as f32 * 0.25,
                    i as f32 * 0.25 + 0.25,
                    j as f32 * 0.25,
                    j as f32 * 0.25 + 0.25,
                );
            }
        }
    }
    let flat_scene = m.scene("flat");
    assert_eq!(flat_scene.bounds().extent().z, 0.0);
    let rays = kdtree_support::rays(&flat_scene, 1200, 25);
    check_all_trees(
        &flat_scene,
        &[(0, rep(0, 1.0)), (1, rep(1, 1.0))],
        &rays,
        "flat scene",
    );
}

#[test]
fn hit_just_past_t_split() {
    // Triangles 1-3 ulps past the plane (right cell only), the planar triangle (left only in the
    // one-sided tree), and rays crossing the plane there from both sides: a hit found in the
    // near leaf at t ≈ t_split must not stop the traversal before the far leaf, and a hit whose
    // computed t is a hair below t_split must still be accepted in the far leaf.
    let s = rep(0, 1.0);
    let scene = plane_scene(s);
    let mut rays = Vec::new();
    let mut r = rng(26);
    for i in 0..1500 {
        // Targets on the parallel triangles and on the planar one.
        let p = match i % 3 {
            0 => Vec3::new(s, r.gen_range(2.6..3.5), r.gen_range(0.0..0.3)),
            1 => Vec3::new(s, r.gen_range(0.0..0.4), r.gen_range(2.6..3.0)),
            _ => Vec3::new(s, r.gen_range(0.0..1.0), r.gen_range(0.0..1.0)),
        };
        let mut d = random_dir(&mut r);
        d.x = if i % 2 == 0 {
            d.x.abs().max(0.05)
        } else {
            -d.x.abs().max(0.05)
        };
        let o = p - d * r.gen_range(0.5..2.0);
        rays.push(Ray::new(o, d, 0.0, f32::INFINITY));
    }
    let truth = brute::<Watertight>(&scene, &rays);
    let beside = truth
        .iter()
        .filter(|h| h.is_some_and(|h| (4..=7).contains(&h.prim)))
        .count();
    assert!(
        beside > 200,
        "only {beside} hits on the triangles beside the plane"
    );
    check_all_trees(
        &scene,
        &[(0, s), (1, rep(1, 2.5)), (0, s)],
        &rays,
        "past t_split",
    );
}

#[test]
fn origin_on_root_box_boundary() {
    let scene = box_room();
    let b = scene.bounds();
    let mut rays = Vec::new();
    let mut r = rng(27);
    for i in 0..1500 {
        let a = i % 3;
        let mut o = Vec3::new(
            r.gen_range(0.0..2.0),
            r.gen_range(0.0..2.0),
            r.gen_range(0.0..2.0),
        );
        o[a] = if r.gen() { b.min[a] } else { b.max[a] };
        if i % 5 == 0 {
            // A corner or an edge of the box.
            o[(a + 1) % 3] = b.max[(a + 1) % 3];
        }
        let mut d = random_dir(&mut r);
        if i % 4 == 0 {
            d[a] = signed_zero(r.gen()); // parallel to the face it starts on
        }
        rays.push(Ray::new(o, d, 0.0, f32::INFINITY));
    }
    check_all_trees(
        &scene,
        &[(0, rep(0, 1.0)), (1, rep(1, 1.0)), (2, rep(2, 1.0))],
        &rays,
        "origin on root box",
    );
}

#[test]
fn origin_inside_the_tree_and_on_planes() {
    let scene = quad_grid();
    let p = KdParams {
        build: BuildAlgo::Naive,
        ..KdParams::default()
    };
    let tree = build_tree(&scene, &p).unwrap();
    let planes = planes_of(&tree, scene.bounds());
    let mut rays = Vec::new();
    let mut r = rng(28);
    for i in 0..1500 {
        let (a, s, cell) = planes[r.gen_range(0..planes.len())];
        let mut o = cell.min + (cell.max - cell.min) * Vec3::new(r.gen(), r.gen(), r.gen());
        if i % 2 == 0 {
            o[a] = s; // exactly on a split plane
        }
        if i % 6 == 0 {
            // On a cell corner of that cell.
            o = Vec3::new(cell.min.x, cell.max.y, cell.min.z);
        }
        let mut d = random_dir(&mut r);
        if i % 8 == 0 {
            d[a] = signed_zero(r.gen());
        }
        rays.push(Ray::new(o, d, 0.0, f32::INFINITY));
    }
    check_tree(&scene, &tree, &rays, "origin inside (naive)");
    let b = scene.bounds().center();
    check_all_trees(
        &scene,
        &[(0, rep(0, b.x)), (1, rep(1, b.y)), (2, rep(2, b.z))],
        &rays,
        "origin inside",
    );
}

#[test]
fn interval_ends_exactly_at_the_hit() {
    // t_max = t_hit must still hit (inclusive), t_max just below must not return that hit;
    // t_min = t_hit must hit too.
    let scene = sphere(12, 16, Vec3::new(0.5, 0.5, 0.5));
    let base = rays(&scene, 900, 29);
    let truth = brute::<Watertight>(&scene, &base);
    let mut rays = Vec::new();
    for (ray, h) in base.iter().zip(&truth) {
        if let Some(h) = h {
            rays.push(Ray { t_max: h.t, ..*ray });
            rays.push(Ray {
                t_max: h.t.next_down(),
                ..*ray
            });
            rays.push(Ray { t_min: h.t, ..*ray });
            rays.push(Ray {
                t_min: h.t.next_up(),
                ..*ray
            });
        }
    }
    assert!(rays.len() > 400);
    let p = KdParams {
        build: BuildAlgo::Naive,
        ..KdParams::default()
    };
    check_tree(
        &scene,
        &build_tree(&scene, &p).unwrap(),
        &rays,
        "interval ends",
    );
    let c = scene.bounds().center();
    check_tree(
        &scene,
        &manual_tree(
            &scene,
            &[(0, rep(0, c.x)), (1, rep(1, c.y)), (2, rep(2, c.z))],
            Classify::Closed,
        ),
        &rays,
        "interval ends manual",
    );
}

#[test]
fn slab_test_origin_on_upper_face_with_negative_zero() {
    // d = -0 on the upper face: (min - o)·(-inf) = +inf, (max - o)·(-inf) = NaN. The ray lies in
    // the face and must count as inside the slab.
    let b = Aabb::new(Vec3::ZERO, Vec3::splat(2.0));
    for (o, d) in [
        (Vec3::new(1.0, 2.0, -1.0), Vec3::new(0.0, -0.0, 1.0)),
        (Vec3::new(1.0, 0.0, -1.0), Vec3::new(0.0, 0.0, 1.0)),
        (Vec3::new(2.0, 2.0, -1.0), Vec3::new(-0.0, -0.0, 1.0)),
        (Vec3::new(0.0, 2.0, -1.0), Vec3::new(-0.0, 0.0, 1.0)),
    ] {
        let ray = Ray::new(o, d, 0.0, f32::INFINITY);
        let c = RayBoxData::new(&ray).clip(&b, 0.0, f32::INFINITY);
        assert!(
            c.is_some_and(|(tn, tf)| tn == 1.0 && tf >= 3.0),
            "{o:?} {d:?}: {c:?}"
        );
    }
}

/// Rays parallel to a face of the root box and one ulp outside it, grazing the walls: the
/// Möller–Trumbore kernel accepts hit points an ulp outside a triangle, so brute force reports a
/// hit that a root clip against the exact box would cull (found by the octree's boundary tests:
/// `org=(0x00000001,0x40000001,0x3fffffff) dir=(1,0,1)` hit the ceiling at t = 1.19e-7).
#[test]
fn parallel_ray_one_ulp_outside_the_root_box() {
    let scene = box_room();
    let b = scene.bounds();
    let mut rays = vec![Ray::new(
        Vec3::new(
            f32::from_bits(1),
            f32::from_bits(0x4000_0001),
            f32::from_bits(0x3fff_ffff),
        ),
        Vec3::new(1.0, 0.0, 1.0),
        0.0,
        f32::INFINITY,
    )];
    let mut r = rng(31);
    for i in 0..1200 {
        let a = i % 3;
        let mut o = Vec3::new(
            r.gen_range(0.0..2.0),
            r.gen_range(0.0..2.0),
            r.gen_range(0.0..2.0),
        );
        o[a] = if r.gen() {
            up(b.max[a])
        } else {
            down(b.min[a])
        };
        // Start next to another wall, so the graze is hit at once.
        let w = (a + 1 + (i / 3) % 2) % 3;
        o[w] = if r.gen() {
            down(b.max[w])
        } else {
            up(b.min[w])
        };
        let mut d = random_dir(&mut r);
        d[a] = signed_zero(r.gen());
        rays.push(Ray::new(o, d, 0.0, f32::INFINITY));
    }
    check_all_trees(
        &scene,
        &[(0, rep(0, 1.0)), (1, rep(1, 1.0)), (2, rep(2, 1.0))],
        &rays,
        "parallel one ulp outside",
    );
}
