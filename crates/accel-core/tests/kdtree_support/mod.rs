//! Shared helpers of the kd-tree integration tests: procedural scenes, mesh loading, ray sets,
//! hand-made trees and the brute-force comparison.
#![allow(dead_code)]

use accel_core::structures::bruteforce::{BruteForce, BruteForceParams};
use accel_core::structures::kdtree::clip::clipped_bounds;
use accel_core::structures::kdtree::params::{ShadowTraversal, Traversal};
use accel_core::structures::kdtree::{BuildNode, KdLayout, KdParams, KdTree};
use accel_core::{
    Aabb, Accel, Build, Counts, Hit, Kernel, KernelKind, NoCounters, Ray, Scene, Vec3,
};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::path::PathBuf;
use std::sync::Arc;

pub fn rng(seed: u64) -> Pcg64 {
    Pcg64::seed_from_u64(seed)
}

/// `$ACCEL_SCENES`, else `../shared/scenes` beside the workspace, else `/work/shared/scenes`.
pub fn scene_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("ACCEL_SCENES") {
        return PathBuf::from(d);
    }
    let rel = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes");
    if rel.exists() {
        rel
    } else {
        PathBuf::from("/work/shared/scenes")
    }
}

/// Load a mesh from the shared scene folder (None when the folder is absent).
pub fn mesh(name: &str) -> Option<Arc<Scene>> {
    let p = scene_dir().join(name);
    if !p.exists() {
        eprintln!("skipping {name}: {} not found", p.display());
        return None;
    }
    Some(Arc::new(
        accel_core::obj::load_obj(&p).unwrap_or_else(|e| panic!("{e}")),
    ))
}

/// Builder for triangle lists.
#[derive(Default)]
pub struct Mesh {
    pub p: Vec<Vec3>,
    pub t: Vec<[u32; 3]>,
}

impl Mesh {
    pub fn tri(&mut self, a: Vec3, b: Vec3, c: Vec3) {
        let i = self.p.len() as u32;
        self.p.extend([a, b, c]);
        self.t.push([i, i + 1, i + 2]);
    }
    /// Quad a-b-c-d as two triangles sharing the diagonal a-c.
    pub fn quad(&mut self, a: Vec3, b: Vec3, c: Vec3, d: Vec3) {
        let i = self.p.len() as u32;
        self.p.extend([a, b, c, d]);
        self.t.push([i, i + 1, i + 2]);
        self.t.push([i, i + 2, i + 3]);
    }
    /// Axis-aligned quad on plane `axis = pos` spanning [u0,u1]×[v0,v1] in the other two axes.
    pub fn aa_quad(&mut self, axis: usize, pos: f32, u0: f32, u1: f32, v0: f32, v1: f32) {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let mk = |a: f32, b: f32| {
            let mut p = Vec3::ZERO;
            p[axis] = pos;
            p[u] = a;
            p[v] = b;
            p
        };
        self.quad(mk(u0, v0), mk(u1, v0), mk(u1, v1), mk(u0, v1));
    }
    pub fn scene(self, name: &str) -> Arc<Scene> {
        Arc::new(Scene::new(name, self.p, self.t).unwrap())
    }
}

/// A random soup of `n` triangles in [0,1]^3 of varied size.
pub fn soup(n: usize, seed: u64) -> Arc<Scene> {
    let mut r = rng(seed);
    let mut m = Mesh::default();
    for _ in 0..n {
        let c = Vec3::new(r.gen(), r.gen(), r.gen());
        let s: f32 = if r.gen_bool(0.1) { 0.5 } else { 0.08 };
        let mut v = || c + (Vec3::new(r.gen(), r.gen(), r.gen()) - 0.5) * s;
        let (a, b, d) = (v(), v(), v());
        m.tri(a, b, d);
    }
    m.scene("soup")
}

/// A closed UV sphere (shared vertices) of radius 1 around `c`.
pub fn sphere(rings: u32, segs: u32, c: Vec3) -> Arc<Scene> {
    let mut p = vec![c + Vec3::Z];
    for i in 1..rings {
        let th = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..segs {
            let ph = 2.0 * std::f32::consts::PI * j as f32 / segs as f32;
            p.push(c + Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()));
        }
    }
    p.push(c - Vec3::Z);
    let south = p.len() as u32 - 1;
    let idx = |i: u32, j: u32| 1 + (i - 1) * segs + (j % segs);
    let mut t = Vec::new();
    for j in 0..segs {
        t.push([0, idx(1, j), idx(1, j + 1)]);
        t.push([south, idx(rings - 1, j + 1), idx(rings - 1, j)]);
    }
    for i in 1..rings - 1 {
        for j in 0..segs {
            t.push([idx(i, j), idx(i + 1, j), idx(i + 1, j + 1)]);
            t.push([idx(i, j), idx(i + 1, j + 1), idx(i, j + 1)]);
        }
    }
    Arc::new(Scene::new("sphere", p, t).unwrap())
}

/// The representable split value nearest `x` for `axis` (the plane a compact node stores).
pub fn rep(axis: usize, x: f32) -> f32 {
    accel_core::structures::kdtree::node::nearest_representable(axis, x)
}

/// An axis-aligned box room [0,2]^3 with walls, an interior partition and floor tiles placed
/// exactly in the planes the naive middle build uses (1, 0.5, 1.5 quantised per axis), plus a
/// few free triangles.
pub fn box_room() -> Arc<Scene> {
    let mut m = Mesh::default();
    for a in 0..3 {
        m.aa_quad(a, 0.0, 0.0, 2.0, 0.0, 2.0);
        m.aa_quad(a, 2.0, 0.0, 2.0, 0.0, 2.0);
    }
    // Partitions in the likely split planes: axis-quantised middles of the room and of its halves.
    for a in 0..3 {
        for x in [1.0f32, 0.5, 1.5] {
            let s = rep(a, x);
            m.aa_quad(a, s, 0.25, 0.75, 0.25, 1.25);
            m.aa_quad(a, s, 1.0, 1.75, 1.0, rep((a + 2) % 3, 1.5));
        }
    }
    // Floor tiles on the quantised middles.
    let (h, q) = (rep(0, 1.0), rep(1, 1.0));
    m.aa_quad(2, 0.0, 0.0, h, 0.0, q);
    m.aa_quad(2, 0.0, h, 2.0, q, 2.0);
    let mut r = rng(7);
    for _ in 0..40 {
        let c = Vec3::new(
            r.gen_range(0.1..1.9),
            r.gen_range(0.1..1.9),
            r.gen_range(0.1..1.9),
        );
        let mut v = || c + (Vec3::new(r.gen(), r.gen(), r.gen()) - 0.5) * 0.3;
        let (a, b, d) = (v(), v(), v());
        m.tri(a, b, d);
    }
    m.scene("box_room")
}

/// A grid of unit quads on several z levels and vertical quads, all on integer coordinates.
pub fn quad_grid() -> Arc<Scene> {
    let mut m = Mesh::default();
    for k in 0..3 {
        let z = k as f32 * 2.0;
        for j in 0..6 {
            for i in 0..6 {
                if (i + j + k) % 3 != 0 {
                    m.aa_quad(2, z, i as f32, i as f32 + 1.0, j as f32, j as f32 + 1.0);
                }
            }
        }
    }
    for i in 0..6 {
        m.aa_quad(0, i as f32, 0.0, 6.0, 0.0, 1.0);
        m.aa_quad(1, i as f32 + 0.5, 0.0, 1.0, 0.0, 6.0);
    }
    m.scene("quad_grid")
}

/// Rays: random through the (enlarged) bounds, aimed at vertices, at edge points, axis-parallel
/// with ±0 components, and from inside the scene.
pub fn rays(scene: &Scene, n: usize, seed: u64) -> Vec<Ray> {
    let mut r = rng(seed);
    let b = scene.bounds();
    let c = b.center();
    let ext = b.extent().max(Vec3::splat(1e-3));
    let outside = |r: &mut Pcg64| c + (Vec3::new(r.gen(), r.gen(), r.gen()) - 0.5) * ext * 2.5;
    let inside = |r: &mut Pcg64| b.min + Vec3::new(r.gen(), r.gen(), r.gen()) * ext;
    let dir = |r: &mut Pcg64| loop {
        let d = Vec3::new(
            r.gen_range(-1.0..1.0),
            r.gen_range(-1.0..1.0),
            r.gen_range(-1.0..1.0),
        );
        if d.length_squared() > 0.01 && d.length_squared() <= 1.0 {
            return d;
        }
    };
    let nt = scene.num_triangles();
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let ray = match i % 6 {
            0 => Ray::new(outside(&mut r), dir(&mut r), 0.0, f32::INFINITY),
            1 => Ray::new(inside(&mut r), dir(&mut r), 0.0, f32::INFINITY),
            2 => {
                let tri = scene.triangle(r.gen_range(0..nt));
                let o = outside(&mut r);
                Ray::new(o, tri[r.gen_range(0..3)] - o, 0.0, f32::INFINITY)
            }
            3 => {
                let tri = scene.triangle(r.gen_range(0..nt));
                let k = r.gen_range(0..3);
                let s: f32 = if r.gen_bool(0.5) { 0.5 } else { r.gen() };
                let p = tri[k] + (tri[(k + 1) % 3] - tri[k]) * s;
                let o = outside(&mut r);
                Ray::new(o, p - o, 0.0, f32::INFINITY)
            }
            4 => {
                // Axis-parallel through a vertex, the other components ±0.
                let tri = scene.triangle(r.gen_range(0..nt));
                let p = tri[r.gen_range(0..3)];
                let a = r.gen_range(0..3);
                let mut d = Vec3::new(
                    if r.gen() { 0.0 } else { -0.0 },
                    if r.gen() { 0.0 } else { -0.0 },
                    if r.gen() { 0.0 } else { -0.0 },
                );
                let sgn = if r.gen() { 1.0 } else { -1.0 };
                d[a] = sgn;
                let mut o = p;
                o[a] = p[a] - sgn * ext[a] * 2.0;
                Ray::new(o, d, 0.0, f32::INFINITY)
            }
            _ => {
                // Bounded segment (shadow-ray like) between two random points.
                let o = inside(&mut r);
                let q = inside(&mut r);
                Ray::new(o, q - o, 0.0, r.gen_range(0.3..1.0))
            }
        };
        out.push(ray);
    }
    out
}

/// Brute-force closest hits with kernel `K`.
pub fn brute<K: Kernel>(scene: &Arc<Scene>, rays: &[Ray]) -> Vec<Option<Hit>> {
    let bf = BruteForce::<K>::build(
        scene.clone(),
        &BruteForceParams {
            kernel: kernel_kind::<K>(),
        },
    )
    .unwrap();
    rays.iter()
        .map(|r| bf.intersect(r, &mut NoCounters))
        .collect()
}

pub fn kernel_kind<K: Kernel>() -> KernelKind {
    KernelKind::parse(K::NAME).unwrap()
}

pub fn hits_equal(a: &Option<Hit>, b: &Option<Hit>) -> bool {
    accel_core::crosscheck::identical(a, b)
}

/// Check every query option of `tree` against brute-force results; panics with the first
/// mismatch (ray as hex floats). Returns the counts summed over the closest-hit queries.
pub fn check_all_queries<K: Kernel, L: KdLayout>(
    tree: &mut KdTree<K, L>,
    rays: &[Ray],
    truth: &[Option<Hit>],
    label: &str,
) -> Counts {
    let mut total = Counts::default();
    for mailbox in [false, true] {
        for (traversal, shadow) in [
            (Traversal::Iterative, ShadowTraversal::Stack),
            (Traversal::Recursive, ShadowTraversal::Stackless),
            (Traversal::Quad, ShadowTraversal::Quad),
        ] {
            tree.set_query_options(traversal, shadow, mailbox).unwrap();
            for (i, (ray, want)) in rays.iter().zip(truth).enumerate() {
                let mut c = Counts::default();
                let got = tree.intersect(ray, &mut c);
                total.nodes += c.nodes;
                total.leaves += c.leaves;
                total.prims += c.prims;
                assert!(
                    hits_equal(&got, want),
                    "{label} {traversal:?} mailbox={mailbox}: ray {i} {} got {got:?}, brute force {want:?}",
                    ray.to_hex()
                );
                assert_eq!(
                    got,
                    tree.intersect(ray, &mut NoCounters),
                    "{label}: counters changed the result"
                );
                let any = tree.occluded(ray, &mut NoCounters);
                assert_eq!(
                    any,
                    want.is_some(),
                    "{label} shadow={shadow:?} mailbox={mailbox}: ray {i} {} occluded={any}, brute force {want:?}",
                    ray.to_hex()
                );
            }
        }
    }
    total
}

/// Flatten `tree` built with `p` (kernel and layout from the type) and compare with brute force.
pub fn flatten_and_check<K: Kernel, L: KdLayout>(
    scene: &Arc<Scene>,
    p: &KdParams,
    tree: &BuildNode,
    rays: &[Ray],
    truth: &[Option<Hit>],
    label: &str,
) {
    let mut p = *p;
    p.kernel = kernel_kind::<K>();
    p.layout = if L::NAME == "wide" {
        accel_core::structures::kdtree::params::Layout::Wide
    } else {
        accel_core::structures::kdtree::params::Layout::Compact
    };
    let mut t = KdTree::<K, L>::from_build_node(scene.clone(), &p, tree.clone())
        .unwrap_or_else(|e| panic!("{label}: {e}"));
    check_all_queries(
        &mut t,
        rays,
        truth,
        &format!("{label} {} {}", K::NAME, L::NAME),
    );
}

/// How a hand-made tree classifies primitives at a plane.
#[derive(Clone, Copy, PartialEq, Debug)]
pub enum Classify {
    /// Every side whose closed cell the clipped triangle touches (both for planar / touching).
    Closed,
    /// Wald & Havran style: planar primitives only left, touching primitives only on their side.
    OneSided,
}

/// A tree splitting at `planes[0]`, then both children at `planes[1]`, ... (planes outside the
/// cell are skipped; `planes` values are used as given). Leaves list ascending primitive ids.
pub fn manual_tree(scene: &Scene, planes: &[(usize, f32)], mode: Classify) -> BuildNode {
    let tris = scene.triangle_soup();
    let root = scene.bounds();
    let prims: Vec<(u32, Aabb)> = (0..tris.len() as u32)
        .map(|i| (i, clipped_bounds(&tris[i as usize], &root)))
        .collect();
    manual_rec(&tris, root, prims, planes, mode)
}

fn manual_rec(
    tris: &[[Vec3; 3]],
    cell: Aabb,
    prims: Vec<(u32, Aabb)>,
    planes: &[(usize, f32)],
    mode: Classify,
) -> BuildNode {
    let Some((&(a, s), rest)) = planes.split_first() else {
        return BuildNode::Leaf {
            prims: prims.iter().map(|p| p.0).collect(),
        };
    };
    if !(s >= cell.min[a] && s <= cell.max[a]) {
        return manual_rec(tris, cell, prims, rest, mode);
    }
    let mut lc = cell;
    lc.max[a] = s;
    let mut rc = cell;
    rc.min[a] = s;
    let (mut l, mut r) = (Vec::new(), Vec::new());
    for (id, b) in prims {
        let t = &tris[id as usize];
        let (lb, rb) = (clipped_bounds(t, &lc), clipped_bounds(t, &rc));
        let (to_l, to_r) = match mode {
            Classify::Closed => (!lb.is_empty(), !rb.is_empty()),
            Classify::OneSided => {
                // Planar primitives (b.min = b.max = s) satisfy the first test: left only.
                if b.max[a] <= s {
                    (true, false)
                } else if b.min[a] >= s {
                    (false, true)
                } else {
                    (!lb.is_empty(), !rb.is_empty())
                }
            }
        };
        if to_l {
            l.push((id, if lb.is_empty() { b } else { lb }));
        }
        if to_r {
            r.push((id, if rb.is_empty() { b } else { rb }));
        }
    }
    BuildNode::Inner {
        axis: a as u8,
        split: s,
        children: Box::new([
            manual_rec(tris, lc, l, rest, mode),
            manual_rec(tris, rc, r, rest, mode),
        ]),
    }
}

/// All inner-node planes of a tree with their cells.
pub fn planes_of(tree: &BuildNode, root: Aabb) -> Vec<(usize, f32, Aabb)> {
    let mut out = Vec::new();
    fn go(n: &BuildNode, cell: Aabb, out: &mut Vec<(usize, f32, Aabb)>) {
        if let BuildNode::Inner {
            axis,
            split,
            children,
        } = n
        {
            let a = *axis as usize;
            out.push((a, *split, cell));
            let mut l = cell;
            l.max[a] = *split;
            let mut r = cell;
            r.min[a] = *split;
            go(&children[0], l, out);
            go(&children[1], r, out);
        }
    }
    go(tree, root, &mut out);
    out
}

// ---- Generic helpers for the grid-like structures (grid, rgrid): spec-built structures,
// ---- a lattice scene whose cell planes are integers, and rays along its planes.

/// Build a structure from a spec string (panics with the spec on error).
pub fn build_named(spec: &str, scene: &Arc<Scene>) -> Box<dyn accel_core::DynAccel> {
    let s: accel_core::AccelSpec = spec.parse().unwrap_or_else(|e| panic!("{spec}: {e}"));
    accel_core::registry::build_spec(&s, scene.clone()).unwrap_or_else(|e| panic!("{spec}: {e}"))
}

/// Compare a structure's closest and any hits with brute-force `truth` (same kernel), bit for
/// bit; panics with the first mismatch (ray as hex floats).
pub fn check_dyn(a: &dyn accel_core::DynAccel, rays: &[Ray], truth: &[Option<Hit>], label: &str) {
    let mut got = vec![None; rays.len()];
    a.intersect_batch(rays, &mut got);
    let mut any = vec![false; rays.len()];
    a.occluded_batch(rays, &mut any);
    for (i, ray) in rays.iter().enumerate() {
        assert!(
            hits_equal(&got[i], &truth[i]),
            "{label}: ray {i} {} got {:?}, brute force {:?}",
            ray.to_hex(),
            got[i],
            truth[i]
        );
        assert_eq!(
            any[i],
            truth[i].is_some(),
            "{label}: ray {i} {} occluded={}, brute force {:?}",
            ray.to_hex(),
            any[i],
            truth[i]
        );
    }
}

/// Build `spec` with each kernel (`,kernel=...` appended), validate it and compare with brute
/// force on `rays`.
pub fn check_specs(scene: &Arc<Scene>, specs: &[&str], rays: &[Ray], label: &str) {
    for (kernel, truth) in [
        ("watertight", brute::<accel_core::Watertight>(scene, rays)),
        ("mt", brute::<accel_core::MollerTrumbore>(scene, rays)),
    ] {
        for spec in specs {
            let sep = if spec.contains(':') { ',' } else { ':' };
            let full = format!("{spec}{sep}kernel={kernel}");
            let a = build_named(&full, scene);
            a.validate()
                .unwrap_or_else(|e| panic!("{label} {full}: validate: {e}"));
            check_dyn(a.as_ref(), rays, &truth, &format!("{label} {full}"));
        }
    }
}

/// The cube [0,4]³ (so `res=4x4x4` puts cell planes on the integers): quads lying exactly in
/// cell faces, triangles touching cell corners, a triangle one ulp past a plane and one just
/// before it, a triangle straddling a plane in front of another just past it, duplicates (ties).
pub fn grid_lattice() -> Arc<Scene> {
    let mut m = Mesh::default();
    // Corners fixing the bounds.
    m.tri(
        Vec3::ZERO,
        Vec3::new(0.2, 0.0, 0.0),
        Vec3::new(0.0, 0.2, 0.0),
    );
    m.tri(
        Vec3::splat(4.0),
        Vec3::new(3.8, 4.0, 4.0),
        Vec3::new(4.0, 3.8, 4.0),
    );
    // Quads in cell faces (x = 1, y = 2, z = 3), one spanning several cells.
    m.aa_quad(0, 1.0, 1.0, 2.0, 1.0, 2.0);
    m.aa_quad(1, 2.0, 0.0, 4.0, 0.0, 4.0);
    m.aa_quad(2, 3.0, 1.0, 3.0, 0.5, 1.0);
    // Triangles with a vertex on a lattice point (their planes hold none of the test rays: for
    // a ray lying in a triangle's plane the kernels' t is 0/0, unrelated to where the ray is).
    for p in [
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(2.0, 3.0, 1.0),
        Vec3::new(3.0, 1.0, 3.0),
    ] {
        m.tri(
            p,
            p + Vec3::new(0.4, 0.1, 0.05),
            p + Vec3::new(0.05, 0.3, 0.4),
        );
        m.tri(
            p,
            p - Vec3::new(0.4, 0.1, 0.05),
            p - Vec3::new(0.05, 0.3, 0.4),
        );
    }
    // One ulp past the plane x = 3 and one ulp before it, at y, z in (2.5, 3.5).
    let past = f32::from_bits(3.0f32.to_bits() + 1);
    let before = f32::from_bits(3.0f32.to_bits() - 1);
    m.aa_quad(0, past, 2.5, 3.5, 2.5, 3.5);
    m.aa_quad(0, before, 0.5, 1.5, 2.5, 3.5);
    // A slanted triangle straddling x = 2 (hit past the plane for rays along +x at y ≈ 0.5),
    // with a small quad just past the plane in front of that hit, duplicated (equal-t tie).
    m.tri(
        Vec3::new(1.9, 0.0, 0.0),
        Vec3::new(2.3, 1.0, 0.0),
        Vec3::new(1.9, 0.0, 1.0),
    );
    m.aa_quad(0, 2.05, 0.3, 0.7, 0.2, 0.8);
    m.aa_quad(0, 2.05, 0.3, 0.7, 0.2, 0.8);
    m.scene("grid_lattice")
}

/// Rays for [`grid_lattice`]: through lattice vertices, lying in cell faces and edges,
/// axis-parallel with every sign of zero, with origins on the box faces and outside the box,
/// aimed just past a cell exit, bounded and unbounded.
pub fn lattice_rays() -> Vec<Ray> {
    let inf = f32::INFINITY;
    let mut v = Vec::new();
    let zeros = [0.0f32, -0.0];
    // Axis-parallel along lattice lines and through cell centres, every sign of zero.
    for a in 0..3 {
        for &z1 in &zeros {
            for &z2 in &zeros {
                for sgn in [1.0f32, -1.0] {
                    for (u, w) in [
                        (1.0, 1.0),
                        (2.0, 3.0),
                        (0.5, 0.5),
                        (2.0, 2.5),
                        (0.0, 0.0),
                        (4.0, 4.0),
                        (0.5, 0.45),
                    ] {
                        let mut d = Vec3::ZERO;
                        d[a] = sgn;
                        d[(a + 1) % 3] = z1;
                        d[(a + 2) % 3] = z2;
                        let mut o = Vec3::ZERO;
                        o[a] = if sgn > 0.0 { -1.0 } else { 5.0 };
                        o[(a + 1) % 3] = u;
                        o[(a + 2) % 3] = w;
                        v.push(Ray::new(o, d, 0.0, inf));
                        // Origin on the box face, and a bounded segment ending on a plane.
                        o[a] = if sgn > 0.0 { 0.0 } else { 4.0 };
                        v.push(Ray::new(o, d, 0.0, inf));
                        v.push(Ray::new(o, d, 0.0, 3.0));
                    }
                }
            }
        }
    }
    // Diagonals through lattice vertices, from the box corner and from outside.
    for d in [
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(1.0, 2.0, 3.0),
        Vec3::new(3.0, 2.0, 1.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(0.0, 1.0, 1.0),
        Vec3::new(2.0, 1.0, 0.0),
    ] {
        v.push(Ray::new(Vec3::ZERO, d, 0.0, inf));
        v.push(Ray::new(Vec3::ZERO - d, d, 0.0, inf));
        v.push(Ray::new(Vec3::splat(4.0), -d, 0.0, inf));
        v.push(Ray::new(Vec3::new(1.0, 1.0, 1.0) - d * 3.0, d, 0.0, inf));
        v.push(Ray::new(Vec3::new(2.0, 3.0, 1.0) - d * 0.5, d, 0.0, inf));
    }
    // Lying in cell faces, not axis-parallel.
    for (o, d) in [
        (Vec3::new(-1.0, 1.5, 2.0), Vec3::new(1.0, 0.3, 0.0)),
        (Vec3::new(-1.0, 2.0, 0.5), Vec3::new(1.0, 0.0, 0.7)),
        (Vec3::new(1.0, -1.0, 0.5), Vec3::new(0.0, 1.0, 0.4)),
        (Vec3::new(1.5, 2.0, -1.0), Vec3::new(0.25, 0.0, 1.0)),
        (Vec3::new(2.5, 2.5, 3.0), Vec3::new(-1.0, -1.0, 0.0)),
        (Vec3::new(0.0, 0.0, 3.0), Vec3::new(1.0, 1.0, 0.0)),
    ] {
        v.push(Ray::new(o, d, 0.0, inf));
        v.push(Ray::new(o + d * 6.0, -d, 0.0, inf));
    }
    // Just past a cell exit: along +x onto the triangle one ulp past x = 3 and the slanted one.
    for y in [2.5f32, 3.0, 3.25] {
        v.push(Ray::new(Vec3::new(-0.5, y, 3.0), Vec3::X, 0.0, inf));
        v.push(Ray::new(
            Vec3::new(2.5, y, 2.9),
            Vec3::new(1.0, 0.01, 0.0),
            0.0,
            inf,
        ));
        v.push(Ray::new(Vec3::new(5.0, y - 2.0, 3.0), -Vec3::X, 0.0, inf));
    }
    for (y, z) in [(0.5f32, 0.5f32), (0.6, 0.3), (0.45, 0.55)] {
        v.push(Ray::new(Vec3::new(-2.0, y, z), Vec3::X, 0.0, inf));
        v.push(Ray::new(
            Vec3::new(0.5, y, z),
            Vec3::new(1.0, 0.001, -0.001),
            0.0,
            inf,
        ));
        v.push(Ray::new(Vec3::new(5.0, y, z), -Vec3::X, 0.0, inf));
    }
    // Origins outside, off-axis.
    let mut r = rng(99);
    for _ in 0..200 {
        let o = Vec3::new(
            r.gen_range(-6.0..10.0),
            r.gen_range(-6.0..10.0),
            r.gen_range(-6.0..10.0),
        );
        let target = Vec3::new(
            r.gen_range(0..=8) as f32 * 0.5,
            r.gen_range(0..=8) as f32 * 0.5,
            r.gen_range(0..=8) as f32 * 0.5,
        );
        v.push(Ray::new(o, target - o, 0.0, inf));
    }
    v
}

/// A procedural scene by spec (panics with the spec on error).
pub fn procedural(spec: &str) -> Arc<Scene> {
    Arc::new(accel_core::procedural::generate(spec).unwrap_or_else(|e| panic!("{spec}: {e}")))
}

/// [`check_specs`] for every spec on the procedural generators and the helper scenes, with `n`
/// rays per scene from seeds `seed` (procedural) and `seed + 1` (helper scenes).
pub fn check_specs_on_test_scenes(specs: &[&str], n: usize, seed: u64) {
    for spec in [
        "soup:n=1500,seed=3",
        "sphere:tris=2000",
        "stadium:ratio=100,tris=1500",
        "rooms:nx=2,ny=2,levels=1",
    ] {
        let s = procedural(spec);
        check_specs(&s, specs, &rays(&s, n, seed), spec);
    }
    for s in [box_room(), quad_grid(), soup(400, seed)] {
        check_specs(&s, specs, &rays(&s, n, seed + 1), s.name());
    }
}

/// The error text of a spec that must be refused (a parse error or a build error).
pub fn build_err(spec: &str, scene: &Arc<Scene>) -> String {
    let s: accel_core::AccelSpec = match spec.parse() {
        Ok(s) => s,
        Err(e) => return e.to_string(),
    };
    match accel_core::registry::build_spec(&s, scene.clone()) {
        Ok(_) => panic!("{spec} should be refused"),
        Err(e) => e.to_string(),
    }
}

/// Every spec of `cases` is refused on `scene` with an error mentioning its expected text.
pub fn assert_refused(cases: &[(&str, &str)], scene: &Arc<Scene>) {
    for (spec, want) in cases {
        let e = build_err(spec, scene);
        assert!(
            e.contains(want),
            "{spec}: error {e:?} should mention {want:?}"
        );
    }
}

/// Build each spec through the registry and check that `params()` deserialises to the parameters
/// the spec parses to (`P` from its defaults) and that the structure validates; returns the last
/// structure's `params()`.
pub fn assert_params_round_trip<P>(name: &str, specs: &[&str], scene: &Arc<Scene>)
where
    P: accel_core::ParamSet + serde::de::DeserializeOwned + PartialEq + std::fmt::Debug,
{
    for spec in specs {
        let parsed: accel_core::AccelSpec = spec.parse().unwrap();
        let a = accel_core::registry::build_spec(&parsed, scene.clone())
            .unwrap_or_else(|e| panic!("{spec}: {e}"));
        assert_eq!(a.name(), name);
        let p = a.params();
        let back: P =
            serde_json::from_value(p.clone()).unwrap_or_else(|e| panic!("{spec}: {e} in {p}"));
        let want = P::from_pairs(name, P::default(), &parsed.params).unwrap();
        assert_eq!(back, want, "{spec}");
        a.validate().unwrap();
    }
}

/// The next f32 above / below `x` (shared with the library: [`accel_core::ulp`]).
#[allow(unused_imports)] // not every test crate that includes this module uses them
pub use accel_core::ulp::{next_down as down, next_up as up};
