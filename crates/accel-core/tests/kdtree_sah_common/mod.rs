//! Scenes and tree checks shared by the SAH builder tests.
#![allow(dead_code)]

use accel_core::structures::kdtree::clip::clipped_bounds;
use accel_core::structures::kdtree::params::{BuildAlgo, KdParams};
use accel_core::structures::kdtree::sah::build_sah;
use accel_core::structures::kdtree::BuildNode;
use accel_core::{Aabb, Scene, Vec3};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg32;
use std::path::PathBuf;

/// The three exact complexities.
pub const EXACT: [BuildAlgo; 3] = [BuildAlgo::SahN2, BuildAlgo::SahNlog2n, BuildAlgo::SahNlogn];

/// A scene from triangles given as vertex triples.
pub fn scene_of(name: &str, tris: &[[Vec3; 3]]) -> Scene {
    let mut pos = Vec::with_capacity(tris.len() * 3);
    let mut idx = Vec::with_capacity(tris.len());
    for t in tris {
        let b = pos.len() as u32;
        pos.extend_from_slice(t);
        idx.push([b, b + 1, b + 2]);
    }
    Scene::new(name, pos, idx).unwrap()
}

/// Random triangles in [0,1]^3 with vertices within `size` of a random centre.
pub fn soup(seed: u64, n: usize, size: f32) -> Scene {
    let mut r = Pcg32::seed_from_u64(seed);
    let mut tris = Vec::new();
    for _ in 0..n {
        let c = Vec3::new(r.gen(), r.gen(), r.gen());
        let mut v = || {
            c + Vec3::new(
                r.gen_range(-size..size),
                r.gen_range(-size..size),
                r.gen_range(-size..size),
            )
        };
        tris.push([v(), v(), v()]);
    }
    scene_of("soup", &tris)
}

/// A closed UV sphere of radius 1 around `c`.
pub fn sphere(rings: u32, segs: u32, c: Vec3) -> Scene {
    let mut pos = vec![c + Vec3::Z, c - Vec3::Z];
    for i in 1..rings {
        let th = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..segs {
            let ph = 2.0 * std::f32::consts::PI * j as f32 / segs as f32;
            pos.push(c + Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()));
        }
    }
    let ring = |i: u32, j: u32| 2 + (i - 1) * segs + (j % segs);
    let mut idx = Vec::new();
    for j in 0..segs {
        idx.push([0, ring(1, j), ring(1, j + 1)]);
        idx.push([1, ring(rings - 1, j + 1), ring(rings - 1, j)]);
        for i in 1..rings - 1 {
            idx.push([ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)]);
            idx.push([ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)]);
        }
    }
    Scene::new("sphere", pos, idx).unwrap()
}

/// Two triangles covering the axis-aligned rectangle `lo..hi` (flat on one axis).
pub fn quad(lo: Vec3, hi: Vec3) -> [[Vec3; 3]; 2] {
    let e = hi - lo;
    let flat = if e.x == 0.0 {
        0
    } else if e.y == 0.0 {
        1
    } else {
        2
    };
    let (u, v) = ((flat + 1) % 3, (flat + 2) % 3);
    let mut du = Vec3::ZERO;
    du[u] = e[u];
    let mut dv = Vec3::ZERO;
    dv[v] = e[v];
    [[lo, lo + du, lo + du + dv], [lo, lo + du + dv, lo + dv]]
}

/// An axis-aligned rectangle tessellated into `k × k` quads.
pub fn tessellated(lo: Vec3, hi: Vec3, k: u32, out: &mut Vec<[Vec3; 3]>) {
    let e = hi - lo;
    let flat = if e.x == 0.0 {
        0
    } else if e.y == 0.0 {
        1
    } else {
        2
    };
    let (u, v) = ((flat + 1) % 3, (flat + 2) % 3);
    for i in 0..k {
        for j in 0..k {
            let mut a = lo;
            a[u] += e[u] * i as f32 / k as f32;
            a[v] += e[v] * j as f32 / k as f32;
            let mut b = a;
            b[u] = lo[u] + e[u] * (i + 1) as f32 / k as f32;
            b[v] = lo[v] + e[v] * (j + 1) as f32 / k as f32;
            out.extend(quad(a, b));
        }
    }
}

/// The six faces of an axis-aligned box, each tessellated `k × k`.
pub fn box_faces(lo: Vec3, hi: Vec3, k: u32, out: &mut Vec<[Vec3; 3]>) {
    for a in 0..3 {
        for side in [lo[a], hi[a]] {
            let mut l = lo;
            let mut h = hi;
            l[a] = side;
            h[a] = side;
            tessellated(l, h, k, out);
        }
    }
}

/// An axis-aligned room: tessellated walls, a partition wall with a door, tables (boxes) and
/// shelves: many triangles lying exactly in the same planes.
pub fn room() -> Scene {
    let mut t = Vec::new();
    box_faces(Vec3::ZERO, Vec3::new(10.0, 4.0, 8.0), 6, &mut t);
    // Partition wall at x = 6 with a door gap for z in [3, 4.5].
    tessellated(
        Vec3::new(6.0, 0.0, 0.0),
        Vec3::new(6.0, 4.0, 3.0),
        3,
        &mut t,
    );
    tessellated(
        Vec3::new(6.0, 0.0, 4.5),
        Vec3::new(6.0, 4.0, 8.0),
        3,
        &mut t,
    );
    tessellated(
        Vec3::new(6.0, 2.5, 3.0),
        Vec3::new(6.0, 4.0, 4.5),
        2,
        &mut t,
    );
    for i in 0..4 {
        let x = 1.0 + 1.2 * i as f32;
        box_faces(
            Vec3::new(x, 0.0, 1.0),
            Vec3::new(x + 0.8, 0.75, 2.0),
            2,
            &mut t,
        );
        box_faces(
            Vec3::new(x, 0.0, 5.0),
            Vec3::new(x + 0.8, 0.75, 6.5),
            1,
            &mut t,
        );
    }
    for s in 0..3 {
        let y = 1.0 + s as f32;
        tessellated(Vec3::new(7.0, y, 7.5), Vec3::new(9.5, y, 8.0), 4, &mut t);
    }
    scene_of("room", &t)
}

/// Path of a shared scene file: `$ACCEL_SCENES/name`, else `../shared/scenes/name` beside the
/// workspace, else `/work/shared/scenes/name`.
pub fn scene_path(name: &str) -> PathBuf {
    if let Some(d) = std::env::var_os("ACCEL_SCENES") {
        return PathBuf::from(d).join(name);
    }
    let rel = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/scenes")
        .join(name);
    if rel.exists() {
        rel
    } else {
        PathBuf::from("/work/shared/scenes").join(name)
    }
}

/// Load a shared scene; `None` (with a note on stderr) when the scene folder is absent.
pub fn load(name: &str) -> Option<Scene> {
    let p = scene_path(name);
    if !p.exists() {
        eprintln!("skipping {name}: {} not found", p.display());
        return None;
    }
    Some(accel_core::obj::load_obj(&p).unwrap_or_else(|e| panic!("{name}: {e}")))
}

/// Build with `params` but strategy `algo`.
pub fn build(scene: &Scene, params: &KdParams, algo: BuildAlgo) -> BuildNode {
    build_sah(
        scene,
        &KdParams {
            build: algo,
            ..*params
        },
    )
}

/// Visit every node with its cell and depth.
pub fn walk(n: &BuildNode, cell: Aabb, depth: u32, f: &mut impl FnMut(&BuildNode, &Aabb, u32)) {
    f(n, &cell, depth);
    if let BuildNode::Inner {
        axis,
        split,
        children,
    } = n
    {
        let (mut l, mut r) = (cell, cell);
        l.max[*axis as usize] = *split;
        r.min[*axis as usize] = *split;
        walk(&children[0], l, depth + 1, f);
        walk(&children[1], r, depth + 1, f);
    }
}

/// Summary of a tree.
#[derive(Debug, Default, Clone, Copy)]
pub struct Summary {
    /// Inner nodes.
    pub inner: usize,
    /// Leaves.
    pub leaves: usize,
    /// Empty leaves.
    pub empty: usize,
    /// References.
    pub refs: usize,
    /// Maximum depth.
    pub depth: u32,
}

/// Count nodes, leaves, references, depth.
pub fn summary(tree: &BuildNode, root: Aabb) -> Summary {
    let mut s = Summary::default();
    walk(tree, root, 0, &mut |n, _, d| match n {
        BuildNode::Leaf { prims } => {
            s.leaves += 1;
            s.refs += prims.len();
            s.empty += prims.is_empty() as usize;
            s.depth = s.depth.max(d);
        }
        BuildNode::Inner { .. } => s.inner += 1,
    });
    s
}

/// Whether the clipped part of `tri` reaches into the interior of `cell` (not only a face or an
/// edge): it meets the cell shrunk by a small margin on every axis of non-zero extent (the
/// margin absorbs the outward rounding of [`clipped_bounds`], which can turn a touching point
/// into a box of one ulp).
fn reaches_interior(tri: &[Vec3; 3], cell: &Aabb) -> bool {
    let mut inner = *cell;
    for a in 0..3 {
        let e = cell.max[a] - cell.min[a];
        if e > 0.0 {
            let mag = cell.min[a].abs().max(cell.max[a].abs());
            if e <= 1e-5 * mag {
                // A cell a few ulps wide (split planes at outward-rounded clip bounds): its
                // "interior" is below the rounding of the clipped bounds; not checked.
                return false;
            }
            let m = 1e-5 * (e + mag);
            inner.min[a] += m.min(0.25 * e);
            inner.max[a] -= m.min(0.25 * e);
        }
    }
    !clipped_bounds(tri, &inner).is_empty()
}

/// Structural checks: splits strictly inside their cells; leaf primitives ascending, unique and
/// overlapping the leaf cell; every primitive in some leaf; every primitive whose triangle
/// reaches into a leaf's interior referenced by that leaf; depth within `max_depth_for(N)`.
pub fn check_tree(scene: &Scene, tree: &BuildNode, params: &KdParams) {
    let n = scene.num_triangles();
    let tris = scene.triangle_soup();
    let mut seen = vec![false; n];
    let max_depth = params.max_depth_for(n);
    walk(tree, scene.bounds(), 0, &mut |node, cell, depth| {
        assert!(depth <= max_depth, "depth {depth} > max {max_depth}");
        match node {
            BuildNode::Inner { axis, split, .. } => {
                let a = *axis as usize;
                assert!(a < 3);
                assert!(
                    cell.min[a] < *split && *split < cell.max[a],
                    "split {split} on axis {a} not inside {cell:?}"
                );
            }
            BuildNode::Leaf { prims } => {
                assert!(
                    prims.windows(2).all(|w| w[0] < w[1]),
                    "leaf prims not ascending/unique: {prims:?}"
                );
                let mut in_leaf = vec![false; n];
                for &p in prims {
                    assert!((p as usize) < n);
                    seen[p as usize] = true;
                    in_leaf[p as usize] = true;
                    // With perfect splits the triangle itself overlaps the cell; without,
                    // its bounding box does.
                    let overlap = if params.perfect_splits {
                        !clipped_bounds(&tris[p as usize], cell).is_empty()
                    } else {
                        !scene
                            .triangle_bounds(p as usize)
                            .intersection(*cell)
                            .is_empty()
                    };
                    assert!(overlap, "prim {p} in leaf {cell:?} does not overlap it");
                }
                for (p, t) in tris.iter().enumerate() {
                    if !in_leaf[p] && reaches_interior(t, cell) {
                        panic!("prim {p} reaches into leaf {cell:?} (depth {depth}) but is not referenced");
                    }
                }
            }
        }
    });
    if let Some(p) = seen.iter().position(|s| !s) {
        panic!("prim {p} is in no leaf");
    }
}

/// Primitives referenced anywhere below `n`, ascending.
pub fn subtree_prims(n: &BuildNode) -> Vec<u32> {
    let mut v = Vec::new();
    fn rec(n: &BuildNode, v: &mut Vec<u32>) {
        match n {
            BuildNode::Leaf { prims } => v.extend_from_slice(prims),
            BuildNode::Inner { children, .. } => {
                rec(&children[0], v);
                rec(&children[1], v);
            }
        }
    }
    rec(n, &mut v);
    v.sort_unstable();
    v.dedup();
    v
}
