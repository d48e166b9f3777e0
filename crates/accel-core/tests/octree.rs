//! The octree against brute force with the same kernel (identical t bits, primitive and
//! barycentrics; any-hit equal to "brute force hits"), for every option: both placements,
//! max_prims / max_depth / ct variants, mailboxing on and off, both kernels. Procedural scenes,
//! shared meshes, and named boundary cases: rays through the mid-planes and cell corners (the
//! root centre), along cell faces, axis-parallel with ±0 components, origins on the box faces,
//! inside and outside, triangles lying in cell faces, hits just past a cell exit.

use crate::kdtree_support;

use accel_core::registry::build_spec;
use accel_core::structures::octree::{Octree, OctreeParams, Placement};
use accel_core::{
    Accel, AccelSpec, Build, Counts, Hit, Kernel, MollerTrumbore, NoCounters, Ray, Scene, Vec3,
    Watertight,
};
use kdtree_support::*;
use std::sync::{Arc, OnceLock};

/// Option sets (kernel set per monomorphisation).
fn configs() -> Vec<(String, OctreeParams)> {
    let d = OctreeParams::default();
    let mut v = vec![("default".to_string(), d)];
    for placement in [Placement::Leaves, Placement::Inner] {
        for (mailbox, mp, md, ct) in [
            (false, 1u32, 8u32, 0.0f32),
            (true, 3, 20, 1.0),
            (false, 12, 16, 4.0),
        ] {
            {
                v.push((
                    format!(
                        "{placement:?} mailbox={mailbox} max_prims={mp} max_depth={md} ct={ct}"
                    ),
                    OctreeParams {
                        placement,
                        mailbox,
                        max_prims: mp,
                        max_depth: md,
                        ct,
                        ..d
                    },
                ));
            }
        }
    }
    v.push((
        "max_depth=0 (root leaf)".into(),
        OctreeParams { max_depth: 0, ..d },
    ));
    v
}

/// A few option sets for the large meshes.
fn mesh_configs() -> Vec<(String, OctreeParams)> {
    let d = OctreeParams::default();
    vec![
        ("default".into(), d),
        (
            "inner".into(),
            OctreeParams {
                placement: Placement::Inner,
                ..d
            },
        ),
        (
            "leaves mailbox=false max_prims=4".into(),
            OctreeParams {
                mailbox: false,
                max_prims: 4,
                ..d
            },
        ),
    ]
}

fn build<K: Kernel>(scene: &Arc<Scene>, p: &OctreeParams) -> Octree<K> {
    let p = OctreeParams {
        kernel: kernel_kind::<K>(),
        ..*p
    };
    Octree::<K>::build(scene.clone(), &p).unwrap_or_else(|e| panic!("{e}"))
}

/// Compare one octree (validated by the caller once it is built) with brute force on every ray,
/// closest and any hit.
fn compare<K: Kernel>(o: &Octree<K>, rays: &[Ray], truth: &[Option<Hit>], label: &str) -> Counts {
    let mut total = Counts::default();
    for (i, (ray, want)) in rays.iter().zip(truth).enumerate() {
        let mut c = Counts::default();
        let got = o.intersect(ray, &mut c);
        total.nodes += c.nodes;
        total.leaves += c.leaves;
        total.prims += c.prims;
        assert!(
            hits_equal(&got, want),
            "{label} {}: ray {i} {} got {got:?}, brute force {want:?}",
            K::NAME,
            ray.to_hex()
        );
        assert_eq!(
            got,
            o.intersect(ray, &mut NoCounters),
            "{label}: counters changed the result"
        );
        let any = o.occluded(ray, &mut NoCounters);
        assert_eq!(
            any,
            want.is_some(),
            "{label} {}: ray {i} {} occluded={any}, brute force {want:?}",
            K::NAME,
            ray.to_hex()
        );
    }
    total
}

fn sweep_kernel<K: Kernel>(
    scene: &Arc<Scene>,
    rays: &[Ray],
    cfgs: &[(String, OctreeParams)],
    label: &str,
) {
    let truth = brute::<K>(scene, rays);
    for (name, p) in cfgs {
        let o = build::<K>(scene, p);
        o.validate()
            .unwrap_or_else(|e| panic!("{label} {name}: validate: {e}"));
        compare(&o, rays, &truth, &format!("{label} {name}"));
    }
}

/// Every config, both kernels.
fn sweep(scene: &Arc<Scene>, rays: &[Ray], cfgs: &[(String, OctreeParams)], label: &str) {
    sweep_kernel::<MollerTrumbore>(scene, rays, cfgs, label);
    sweep_kernel::<Watertight>(scene, rays, cfgs, label);
}

#[test]
fn procedural_soup() {
    let s = procedural("soup:n=1500,seed=3");
    sweep(&s, &rays(&s, 400, 1), &configs(), "soup");
}

#[test]
fn procedural_sphere() {
    let s = procedural("sphere:tris=2000");
    sweep(&s, &rays(&s, 400, 2), &configs(), "sphere");
}

#[test]
fn procedural_stadium() {
    for ratio in [10, 1000] {
        let s = procedural(&format!("stadium:ratio={ratio},tris=1500"));
        sweep(
            &s,
            &rays(&s, 400, 3),
            &configs(),
            &format!("stadium ratio={ratio}"),
        );
    }
}

#[test]
fn procedural_rooms() {
    for spec in ["rooms:nx=2,ny=2", "rooms:nx=3,ny=2,wall=0"] {
        let s = procedural(spec);
        sweep(&s, &rays(&s, 400, 4), &configs(), spec);
    }
}

#[test]
fn helper_scenes_box_room_and_quad_grid() {
    for s in [box_room(), quad_grid()] {
        sweep(&s, &rays(&s, 400, 5), &configs(), s.name());
    }
}

/// The first `n` rays of the support set, every `step`-th of a larger set to mix the kinds.
fn subset(scene: &Scene, n: usize, seed: u64) -> Vec<Ray> {
    rays(scene, n, seed)
}

#[test]
fn mesh_stadium_teapot() {
    let Some(s) = mesh("stadium_teapot.obj") else {
        return;
    };
    sweep(&s, &subset(&s, 300, 6), &mesh_configs(), "stadium_teapot");
}

#[test]
fn mesh_architectural_interior_staircase() {
    let Some(s) = mesh("staircase2.obj") else {
        return;
    };
    sweep(&s, &subset(&s, 300, 7), &mesh_configs(), "staircase2");
}

#[test]
fn mesh_bunny_lowres() {
    let Some(s) = mesh("bunny_lowres.obj") else {
        return;
    };
    sweep(&s, &subset(&s, 600, 8), &configs(), "bunny_lowres");
}

// ---- Boundary cases on a scene whose cells are known: root box [0,2]^3, so the root's
// mid-planes are 1 and the level-2 planes 0.5 and 1.5 on every axis.

/// Walls of [0,2]^3, quads lying exactly in the mid-planes and level-2 cell faces, triangles one
/// ulp on either side of the root mid-plane (hits just past a cell exit), small triangles at the
/// root centre and at cell corners, and a dense cluster so that cells subdivide.
fn cells_scene() -> Arc<Scene> {
    let mut m = Mesh::default();
    for a in 0..3 {
        m.aa_quad(a, 0.0, 0.0, 2.0, 0.0, 2.0);
        m.aa_quad(a, 2.0, 0.0, 2.0, 0.0, 2.0);
        // In the root mid-plane, covering a quarter of it.
        m.aa_quad(a, 1.0, 0.25, 1.0, 0.25, 1.0);
        // In level-2 faces.
        m.aa_quad(a, 0.5, 1.0, 1.5, 0.5, 1.5);
        m.aa_quad(a, 1.5, 0.5, 1.0, 1.0, 2.0);
        // Just past the root mid-plane (one ulp on either side).
        m.aa_quad(a, up(1.0), 1.0, 1.75, 1.0, 1.75);
        m.aa_quad(a, down(1.0), 1.0, 1.75, 0.25, 1.0);
    }
    // Tiny triangles touching the root centre and level-2 corners.
    for c in [Vec3::splat(1.0), Vec3::splat(0.5), Vec3::new(1.5, 0.5, 1.0)] {
        m.tri(
            c,
            c + Vec3::new(0.01, 0.0, 0.0),
            c + Vec3::new(0.0, 0.01, 0.0),
        );
        m.tri(
            c,
            c - Vec3::new(0.0, 0.01, 0.0),
            c - Vec3::new(0.0, 0.0, 0.01),
        );
    }
    // Dense cluster around (0.7, 1.3, 0.9).
    let mut r = rng(11);
    use rand::Rng;
    for _ in 0..200 {
        let c = Vec3::new(0.7, 1.3, 0.9) + (Vec3::new(r.gen(), r.gen(), r.gen()) - 0.5) * 0.4;
        let mut v = || c + (Vec3::new(r.gen(), r.gen(), r.gen()) - 0.5) * 0.05;
        let (a, b, d) = (v(), v(), v());
        m.tri(a, b, d);
    }
    m.scene("cells")
}

/// Special coordinates: cell faces of the first levels, one ulp either side, outside the box.
fn coords() -> Vec<f32> {
    let mut v = Vec::new();
    for x in [0.0f32, 0.5, 1.0, 1.5, 2.0] {
        v.extend([x, up(x), down(x)]);
    }
    v.extend([-1.0, 3.0, 0.3]);
    v
}

/// Directions: axis-parallel with every sign pattern of the zero components, face and space
/// diagonals (with ±0), and a few generic ones.
fn directions() -> Vec<Vec3> {
    let mut v = Vec::new();
    for a in 0..3 {
        for s in [1.0f32, -1.0] {
            for zs in 0..4 {
                let mut d = Vec3::new(
                    if zs & 1 == 0 { 0.0 } else { -0.0 },
                    if zs & 2 == 0 { 0.0 } else { -0.0 },
                    0.0,
                );
                let (b, c) = ((a + 1) % 3, (a + 2) % 3);
                let (zb, zc) = (d.x, d.y);
                d = Vec3::ZERO;
                d[b] = zb;
                d[c] = zc;
                d[a] = s;
                v.push(d);
            }
        }
    }
    for sx in [1.0f32, -1.0] {
        for sy in [1.0f32, -1.0] {
            for z in [1.0f32, -1.0, 0.0, -0.0] {
                v.push(Vec3::new(sx, sy, z));
                v.push(Vec3::new(z, sx, sy));
                v.push(Vec3::new(sy, z, sx));
            }
        }
    }
    v.extend([Vec3::new(0.3, -0.7, 0.2), Vec3::new(-0.1, 0.05, 1.0)]);
    v
}

/// Rays from special points (origins on the box faces, on cell faces, corners, the root centre,
/// inside and outside) in special directions, some bounded to end exactly on a cell face.
fn boundary_rays() -> Vec<Ray> {
    let cs = coords();
    let ds = directions();
    let mut out = Vec::new();
    let mut k = 0usize;
    for &x in &cs {
        for &y in &cs {
            for &z in &cs {
                let o = Vec3::new(x, y, z);
                // A rotating subset of directions keeps the count moderate.
                for j in 0..4 {
                    let d = ds[(k * 7 + j * 13) % ds.len()];
                    k += 1;
                    let t_max = if k.is_multiple_of(5) {
                        0.5
                    } else {
                        f32::INFINITY
                    };
                    out.push(Ray::new(o, d, 0.0, t_max));
                }
            }
        }
    }
    // Aimed at the root centre and at cell corners from outside.
    for &target in &[Vec3::splat(1.0), Vec3::splat(0.5), Vec3::new(1.5, 1.0, 0.5)] {
        for &o in &[
            Vec3::new(-1.0, -1.0, -1.0),
            Vec3::new(3.0, -1.0, 1.0),
            Vec3::new(1.0, 3.0, 1.0),
            Vec3::new(-0.5, 1.0, 1.0),
            Vec3::new(1.0, 1.0, -2.0),
        ] {
            out.push(Ray::new(o, target - o, 0.0, f32::INFINITY));
        }
    }
    out
}

/// The cells scene and its octree for every config, per kernel: built once and shared by the
/// boundary tests (a tree's answers do not depend on which rays it traced before).
struct CellsTrees<K: Kernel> {
    scene: Arc<Scene>,
    trees: Vec<(String, Octree<K>)>,
}

impl<K: Kernel> CellsTrees<K> {
    /// Every config of [`configs`] with its depth capped at 6: the special coordinates lie on
    /// the faces of levels 1 and 2, and the quads lying in those faces make deeper trees refine
    /// whole planes (40 000 to 70 000 nodes at depths 8 and 20), which multiplies the cells a ray
    /// along a face crosses without adding a new case. The procedural sweeps keep the full
    /// depths.
    fn build() -> Self {
        let scene = cells_scene();
        let trees = configs()
            .into_iter()
            .map(|(mut name, mut p)| {
                if p.max_depth > 6 {
                    p.max_depth = 6;
                    name.push_str(", depth capped at 6");
                }
                let o = build::<K>(&scene, &p);
                o.validate()
                    .unwrap_or_else(|e| panic!("cells {name}: validate: {e}"));
                (name, o)
            })
            .collect();
        CellsTrees { scene, trees }
    }

    /// Every tree against brute force with kernel `K` on `rays`.
    fn check(&self, rays: &[Ray], label: &str) {
        let truth = brute::<K>(&self.scene, rays);
        for (name, o) in &self.trees {
            compare(o, rays, &truth, &format!("{label} {name}"));
        }
    }
}

static CELLS_MT: OnceLock<CellsTrees<MollerTrumbore>> = OnceLock::new();
static CELLS_WT: OnceLock<CellsTrees<Watertight>> = OnceLock::new();

/// Every config of the cells scene, both kernels, on `rays`.
fn check_boundary(rays: &[Ray], label: &str) {
    CELLS_MT.get_or_init(CellsTrees::build).check(rays, label);
    CELLS_WT.get_or_init(CellsTrees::build).check(rays, label);
}

#[test]
fn rays_through_mid_planes_and_the_root_centre() {
    let rays: Vec<Ray> = boundary_rays()
        .into_iter()
        .filter(|r| (0..3).any(|a| r.org[a] == 1.0) || (r.org - Vec3::ONE).length() > 1.5)
        .collect();
    assert!(rays.len() > 100);
    check_boundary(&rays, "mid-planes / root centre");
}

#[test]
fn rays_along_cell_faces_axis_parallel_signed_zeros() {
    let rays: Vec<Ray> = boundary_rays()
        .into_iter()
        .filter(|r| r.dir.to_array().iter().filter(|c| **c == 0.0).count() >= 1)
        .collect();
    assert!(rays
        .iter()
        .any(|r| r.dir.x.to_bits() == (-0.0f32).to_bits()));
    check_boundary(&rays, "along faces, ±0");
}

#[test]
fn origins_on_box_faces_inside_and_outside() {
    let rays: Vec<Ray> = boundary_rays()
        .into_iter()
        .filter(|r| {
            (0..3).any(|a| r.org[a] == 0.0 || r.org[a] == 2.0 || r.org[a] < 0.0 || r.org[a] > 2.0)
        })
        .collect();
    check_boundary(&rays, "origins on faces / outside");
    let inside: Vec<Ray> = boundary_rays()
        .into_iter()
        .filter(|r| (0..3).all(|a| r.org[a] > 0.0 && r.org[a] < 2.0))
        .collect();
    check_boundary(&inside, "origins inside");
}

#[test]
fn triangles_in_cell_faces_and_hits_just_past_a_cell_exit() {
    let s = cells_scene();
    let mut rays = Vec::new();
    // Perpendicular onto the quads one ulp past the mid-plane, and the ones in it.
    for a in 0..3 {
        for &(u, v) in &[
            (1.3f32, 1.3f32),
            (1.0, 1.0),
            (1.75, 1.75),
            (0.6, 0.6),
            (1.2, 0.6),
        ] {
            for &(start, dir) in &[(0.2f32, 1.0f32), (1.8, -1.0), (1.0, 1.0), (1.0, -1.0)] {
                let mut o = Vec3::ZERO;
                o[a] = start;
                o[(a + 1) % 3] = u;
                o[(a + 2) % 3] = v;
                let mut d = Vec3::ZERO;
                d[a] = dir;
                rays.push(Ray::new(o, d, 0.0, f32::INFINITY));
                // Slanted, crossing the mid-plane near the quad's edge.
                let mut d2 = d;
                d2[(a + 1) % 3] = 1e-3;
                rays.push(Ray::new(o, d2, 0.0, f32::INFINITY));
            }
        }
    }
    let truth = brute::<Watertight>(&s, &rays);
    assert!(truth.iter().filter(|h| h.is_some()).count() > rays.len() / 2);
    check_boundary(&rays, "faces / just past exit");
}

#[test]
fn placements_leaves_and_inner_give_identical_answers() {
    for s in [
        cells_scene(),
        procedural("stadium:ratio=100,tris=2000"),
        procedural("soup:n=1000"),
    ] {
        let mut rs = rays(&s, 800, 9);
        rs.extend(boundary_rays().into_iter().take(400));
        for (mp, md) in [(1u32, 10u32), (12, 16)] {
            let p = OctreeParams {
                max_prims: mp,
                max_depth: md,
                ..OctreeParams::default()
            };
            let leaves = build::<Watertight>(&s, &p);
            let inner = build::<Watertight>(
                &s,
                &OctreeParams {
                    placement: Placement::Inner,
                    ..p
                },
            );
            assert!(inner.stats().references <= leaves.stats().references);
            for (i, r) in rs.iter().enumerate() {
                let (a, b) = (
                    leaves.intersect(r, &mut NoCounters),
                    inner.intersect(r, &mut NoCounters),
                );
                assert!(
                    hits_equal(&a, &b),
                    "{}: ray {i} {} leaves {a:?} inner {b:?}",
                    s.name(),
                    r.to_hex()
                );
                assert_eq!(
                    leaves.occluded(r, &mut NoCounters),
                    inner.occluded(r, &mut NoCounters),
                    "{}: ray {i} {} any-hit differs",
                    s.name(),
                    r.to_hex()
                );
            }
        }
    }
}

#[test]
fn stats_and_structure() {
    let s = cells_scene();
    let o = build::<Watertight>(
        &s,
        &OctreeParams {
            max_prims: 2,
            ..OctreeParams::default()
        },
    );
    let st = o.stats();
    assert!(st.nodes > 9 && st.leaves < st.nodes, "{st:?}");
    assert!(st.references >= s.num_triangles() as u64);
    assert!(st.empty_leaves > 0 && st.bytes > 0 && st.max_depth >= 2);
    assert!(st.mean_leaf_depth > 0.0 && st.mean_leaf_depth <= st.max_depth as f64);
    // The root's mid-planes are the exact halves of [0,2]^3.
    assert_eq!(o.nodes()[0].mid, [1.0, 1.0, 1.0]);
    // max_depth=0: a single leaf with every triangle.
    let leaf = build::<Watertight>(
        &s,
        &OctreeParams {
            max_depth: 0,
            ..OctreeParams::default()
        },
    );
    assert_eq!(leaf.stats().nodes, 1);
    assert_eq!(leaf.stats().references, s.num_triangles() as u64);
    // Inner placement keeps the quads lying in the root mid-planes at the root.
    let inner = build::<Watertight>(
        &s,
        &OctreeParams {
            placement: Placement::Inner,
            max_prims: 2,
            ..OctreeParams::default()
        },
    );
    assert!(inner.nodes()[0].count() > 0);
    inner.validate().unwrap();
}

#[test]
fn flat_scene_box() {
    // All triangles in the plane z = 0: the z axis is never split.
    let mut m = Mesh::default();
    for i in 0..8 {
        for j in 0..8 {
            m.aa_quad(2, 0.0, i as f32, i as f32 + 1.0, j as f32, j as f32 + 1.0);
        }
    }
    let s = m.scene("flat");
    sweep(&s, &rays(&s, 400, 10), &configs(), "flat");
    let o = build::<Watertight>(
        &s,
        &OctreeParams {
            max_prims: 1,
            ..OctreeParams::default()
        },
    );
    assert!(o.nodes()[0].mid[2].is_nan());
}

#[test]
fn validate_through_the_registry() {
    // (Corruptions that validate() must catch are unit tests in structures/octree/stats.rs.)
    let s = cells_scene();
    let o = build::<Watertight>(
        &s,
        &OctreeParams {
            max_prims: 2,
            ..OctreeParams::default()
        },
    );
    o.validate().unwrap();
    let spec: AccelSpec = "octree:max_prims=2".parse().unwrap();
    build_spec(&spec, s.clone()).unwrap().validate().unwrap();
}

#[test]
fn bad_parameters() {
    let s = procedural("soup:n=200");
    for (spec, key) in [
        ("octree:max_depth=33", "max_depth"),
        ("octree:max_depth=-1", "max_depth"),
        ("octree:max_prims=0", "max_prims"),
        ("octree:max_prims=nan", "max_prims"),
        ("octree:max_prims=99999999999", "max_prims"),
        ("octree:placement=middle", "placement"),
        ("octree:kernel=fast", "kernel"),
        ("octree:mailbox=perhaps", "mailbox"),
        ("octree:mem_limit=0", "mem_limit"),
        ("octree:ct=nan", "ct"),
        ("octree:ct=-1", "ct"),
        ("octree:depth=3", "depth"),
    ] {
        let sp: AccelSpec = spec.parse().unwrap();
        let e = build_spec(&sp, s.clone())
            .err()
            .unwrap_or_else(|| panic!("{spec} accepted"))
            .to_string();
        assert!(e.contains(key), "{spec}: {e}");
    }
    // A build refused before allocating (the triangles alone are over 1 MiB) ...
    let big = procedural("soup:n=20000");
    let e = build_spec(&"octree:mem_limit=1".parse().unwrap(), big)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("mem_limit") && e.contains("MiB"), "{e}");
    // ... and one refused during the build when the node count explodes.
    let dense = procedural("sphere:tris=5000");
    let e = build_spec(
        &"octree:mem_limit=1,max_prims=1,max_depth=32,ct=0"
            .parse()
            .unwrap(),
        dense,
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("mem_limit") && e.contains("so far"), "{e}");
}

#[test]
fn registry_round_trip() {
    let s = procedural("stadium:ratio=100,tris=1000");
    let spec: AccelSpec =
        "octree:placement=inner,max_prims=3,max_depth=12,kernel=mt,mailbox=false,ct=2"
            .parse()
            .unwrap();
    let a = build_spec(&spec, s.clone()).unwrap();
    assert_eq!(a.name(), "octree");
    let p: OctreeParams = serde_json::from_value(a.params()).unwrap();
    assert_eq!(p.placement, Placement::Inner);
    assert_eq!(
        (p.max_prims, p.max_depth, p.mailbox, p.ct),
        (3, 12, false, 2.0)
    );
    assert_eq!(p.kernel.name(), "mt");
    let bf = build_spec(&"bruteforce:kernel=mt".parse().unwrap(), s.clone()).unwrap();
    let rs = rays(&s, 500, 12);
    let mut got = vec![None; rs.len()];
    let mut want = vec![None; rs.len()];
    a.intersect_batch(&rs, &mut got);
    bf.intersect_batch(&rs, &mut want);
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        assert!(hits_equal(g, w), "ray {i}: {g:?} vs {w:?}");
    }
    let mut occ = vec![false; rs.len()];
    a.occluded_batch(&rs, &mut occ);
    assert!(occ.iter().zip(&want).all(|(o, w)| *o == w.is_some()));
    // Defaults round-trip too.
    let d = build_spec(&"octree".parse().unwrap(), s).unwrap();
    let dp: OctreeParams = serde_json::from_value(d.params()).unwrap();
    assert_eq!(dp, OctreeParams::default());
}
