//! The quadtree against the 2-D brute force (same wall kernel): bit-identical hits for every
//! option on every 2-D generator, with in-plane ray sets, adversarial in-plane rays (root centre,
//! cell corners, mid-lines, ±0 components, origins on box edges and outside, walls lying on cell
//! boundaries, hits just past a cell exit) and 3-D rays out of the plane; placements identical;
//! parameter errors; the 2-D generators and ray sets; 3-D structures on the extrusion.

use crate::kdtree_support;

use accel_core::procedural::generate;
use accel_core::rays::{self, RayKind};
use accel_core::structures::bruteforce2d::{SegmentBruteForce, SegmentBruteForceParams};
use accel_core::structures::kdtree::{CompactKdTree, KdParams};
use accel_core::structures::quadtree::{Placement, QuadParams, QuadTree};
use accel_core::{Accel, Build, BuildError, Counts, Hit, NoCounters, Ray, Scene, Vec3, Watertight};
use kdtree_support::{brute, hits_equal, procedural, rng};
use rand::Rng;
use std::sync::Arc;

fn brute2d(s: &Arc<Scene>) -> SegmentBruteForce {
    SegmentBruteForce::build(s.clone(), &SegmentBruteForceParams::default()).unwrap()
}

fn quad(s: &Arc<Scene>, p: QuadParams) -> QuadTree {
    let q = QuadTree::build(s.clone(), &p).unwrap_or_else(|e| panic!("{p:?}: {e}"));
    q.validate().unwrap_or_else(|e| panic!("{p:?}: {e}"));
    q
}

fn flat(o: [f32; 2], d: [f32; 2], t_max: f32) -> Ray {
    Ray::new(
        Vec3::new(o[0], o[1], 0.0),
        Vec3::new(d[0], d[1], 0.0),
        0.0,
        t_max,
    )
}

/// Cell boundary coordinates of the first 5 levels of the scene's quadtree, as the builder
/// computes them (`0.5·lo + 0.5·hi` in f32).
fn cell_lines(s: &Scene) -> (Vec<f32>, Vec<f32>) {
    let p = s.planar().unwrap();
    let mid = |a: f32, b: f32| 0.5 * a + 0.5 * b;
    let mut xs = vec![p.min().x, p.max().x];
    let mut ys = vec![p.min().y, p.max().y];
    for _ in 0..4 {
        let nx: Vec<f32> = xs.windows(2).map(|w| mid(w[0], w[1])).collect();
        let ny: Vec<f32> = ys.windows(2).map(|w| mid(w[0], w[1])).collect();
        xs.extend(nx);
        ys.extend(ny);
        xs.sort_by(f32::total_cmp);
        ys.sort_by(f32::total_cmp);
    }
    (xs, ys)
}

/// Along every mid-line of the first levels (and the box edges), both ways, with ±0 components,
/// from outside, from the box centre line and from the box edge.
fn midline_rays(s: &Scene, seed: u64) -> Vec<Ray> {
    let p = s.planar().unwrap();
    let (lo, hi) = (p.min(), p.max());
    let ext = hi - lo;
    let (xs, ys) = cell_lines(s);
    let mut r = rng(seed);
    let zero = |r: &mut rand_pcg::Pcg64| if r.gen() { 0.0f32 } else { -0.0 };
    let mid = |a: f32, b: f32| 0.5 * a + 0.5 * b;
    let mut out = Vec::new();
    for &x in &xs {
        for sgn in [1.0f32, -1.0] {
            let z = zero(&mut r);
            out.push(flat([x, lo.y - ext.y], [z, sgn], f32::INFINITY));
            out.push(flat([x, mid(lo.y, hi.y)], [z, sgn], f32::INFINITY));
            out.push(flat(
                [x, if sgn > 0.0 { lo.y } else { hi.y }],
                [z, sgn],
                f32::INFINITY,
            ));
        }
    }
    for &y in &ys {
        for sgn in [1.0f32, -1.0] {
            let z = zero(&mut r);
            out.push(flat([lo.x - ext.x, y], [sgn, z], f32::INFINITY));
            out.push(flat([mid(lo.x, hi.x), y], [sgn, z], f32::INFINITY));
            out.push(flat(
                [if sgn > 0.0 { lo.x } else { hi.x }, y],
                [sgn, z],
                f32::INFINITY,
            ));
        }
    }
    out
}

/// Through cell corners (the root centre among them) from outside, from the corners themselves,
/// and from corner to corner.
fn corner_rays(s: &Scene, n: usize, seed: u64) -> Vec<Ray> {
    let ext = s.planar().unwrap().max() - s.planar().unwrap().min();
    let (xs, ys) = cell_lines(s);
    let mut r = rng(seed);
    let mut out = Vec::new();
    let centre = [xs[xs.len() / 2], ys[ys.len() / 2]];
    for k in 0..n {
        let c = if k % 4 == 0 {
            centre
        } else {
            [xs[r.gen_range(0..xs.len())], ys[r.gen_range(0..ys.len())]]
        };
        let a = r.gen::<f32>() * std::f32::consts::TAU;
        let o = [c[0] - 2.0 * ext.x * a.cos(), c[1] - 2.0 * ext.y * a.sin()];
        out.push(flat(o, [c[0] - o[0], c[1] - o[1]], f32::INFINITY));
        out.push(flat(c, [a.cos(), a.sin()], f32::INFINITY));
        let c2 = [xs[r.gen_range(0..xs.len())], ys[r.gen_range(0..ys.len())]];
        if c2 != c {
            out.push(flat(c, [c2[0] - c[0], c2[1] - c[1]], f32::INFINITY));
        }
    }
    out
}

/// Origins on the box edges (random directions) and outside the box.
fn edge_rays(s: &Scene, n: usize, seed: u64) -> Vec<Ray> {
    let p = s.planar().unwrap();
    let (lo, hi) = (p.min(), p.max());
    let ext = hi - lo;
    let mut r = rng(seed);
    let mut out = Vec::new();
    for _ in 0..n {
        let t: f32 = r.gen();
        let o = match r.gen_range(0..4) {
            0 => [lo.x, lo.y + t * ext.y],
            1 => [hi.x, lo.y + t * ext.y],
            2 => [lo.x + t * ext.x, lo.y],
            _ => [lo.x + t * ext.x, hi.y],
        };
        let a = r.gen::<f32>() * std::f32::consts::TAU;
        out.push(flat(o, [a.cos(), a.sin()], f32::INFINITY));
        let o = [
            lo.x + (r.gen::<f32>() * 3.0 - 1.0) * ext.x,
            lo.y + (r.gen::<f32>() * 3.0 - 1.0) * ext.y,
        ];
        out.push(flat(o, [a.sin(), a.cos()], f32::INFINITY));
    }
    out
}

/// Aimed at segment endpoints and midpoints (the midpoint is on the wall quad's diagonal).
fn aimed_rays(s: &Scene, n: usize, seed: u64) -> Vec<Ray> {
    let p = s.planar().unwrap();
    let (lo, ext) = (p.min(), p.max() - p.min());
    let mut r = rng(seed);
    (0..n)
        .map(|_| {
            let seg = p.segments()[r.gen_range(0..p.len())];
            let q = if r.gen() {
                seg[r.gen_range(0..2)]
            } else {
                (seg[0] + seg[1]) * 0.5
            };
            let o = [
                lo.x + (r.gen::<f32>() * 3.0 - 1.0) * ext.x,
                lo.y + (r.gen::<f32>() * 3.0 - 1.0) * ext.y,
            ];
            flat(o, [q.x - o[0], q.y - o[1]], f32::INFINITY)
        })
        .collect()
}

/// All adversarial in-plane rays.
fn adversarial(s: &Scene, n: usize, seed: u64) -> Vec<Ray> {
    let mut out = midline_rays(s, seed);
    out.extend(corner_rays(s, n, seed + 1));
    out.extend(edge_rays(s, n, seed + 2));
    out.extend(aimed_rays(s, n, seed + 3));
    out
}

/// Check a ray family (plus its bounded copies at the hits) on two scenes, every option.
fn check_family(label: &str, family: impl Fn(&Scene) -> Vec<Ray>) {
    for spec in ["segments2d:n=300,seed=6", "floorplan2d:rooms=16,seed=3"] {
        let s = procedural(spec);
        let bf = brute2d(&s);
        let mut rays = family(&s);
        let truth: Vec<_> = rays
            .iter()
            .map(|r| bf.intersect(r, &mut NoCounters))
            .collect();
        assert!(
            truth.iter().any(|h| h.is_some()),
            "{label} {spec}: no ray hits"
        );
        let extra = at_hits(&rays, &truth);
        rays.extend(extra);
        for p in option_grid() {
            check(&quad(&s, p), &bf, &rays, &format!("{label} {spec} {p:?}"));
        }
    }
}

#[test]
fn rays_along_mid_lines_with_signed_zeros() {
    check_family("mid-lines", |s| midline_rays(s, 1));
}

#[test]
fn rays_through_root_centre_and_cell_corners() {
    check_family("corners", |s| corner_rays(s, 200, 2));
}

#[test]
fn origins_on_box_edges_and_outside() {
    check_family("edges", |s| edge_rays(s, 200, 3));
}

#[test]
fn rays_at_segment_ends_and_wall_diagonals() {
    check_family("aimed", |s| aimed_rays(s, 300, 4));
}

/// Bounded copies ending exactly at the brute-force hit and one ulp before it, and rays starting
/// just past a hit (the next cell's content must still be found).
fn at_hits(rays: &[Ray], truth: &[Option<Hit>]) -> Vec<Ray> {
    let mut out = Vec::new();
    for (r, h) in rays.iter().zip(truth).step_by(3) {
        if let Some(h) = h {
            let mut a = *r;
            a.t_max = h.t;
            out.push(a);
            a.t_max = f32::from_bits(h.t.to_bits().saturating_sub(1));
            out.push(a);
            let mut b = *r;
            b.t_min = f32::from_bits(h.t.to_bits() + 1);
            out.push(b);
        }
    }
    out
}

/// Every query of `q` equals the brute force on `rays`; returns summed counters.
fn check(q: &QuadTree, bf: &SegmentBruteForce, rays: &[Ray], label: &str) -> Counts {
    let mut total = Counts::default();
    for (i, r) in rays.iter().enumerate() {
        let want = bf.intersect(r, &mut NoCounters);
        let mut c = Counts::default();
        let got = q.intersect(r, &mut c);
        assert!(
            hits_equal(&got, &want),
            "{label}: ray {i} {} got {got:?}, brute force {want:?}",
            r.to_hex()
        );
        assert_eq!(
            q.occluded(r, &mut NoCounters),
            want.is_some(),
            "{label}: occluded, ray {i} {}",
            r.to_hex()
        );
        total.nodes += c.nodes;
        total.leaves += c.leaves;
        total.prims += c.prims;
    }
    total
}

fn option_grid() -> Vec<QuadParams> {
    let mut v = Vec::new();
    for placement in [Placement::Leaves, Placement::Inner] {
        for (max_prims, max_depth) in [(1, 32), (4, 16), (16, 6), (2, 3)] {
            for mailbox in [false, true] {
                v.push(QuadParams {
                    max_prims,
                    max_depth,
                    placement,
                    mailbox,
                    ..QuadParams::default()
                });
            }
        }
    }
    v
}

/// Every generator's scene with in-plane sets, adversarial rays and 3-D rays.
fn ray_mix(s: &Arc<Scene>, bf: &SegmentBruteForce) -> Vec<Ray> {
    let mut all = Vec::new();
    for kind in RayKind::ALL {
        all.extend(rays::generate(kind, s, 600, 5, bf).unwrap().rays);
    }
    all.extend(adversarial(s, 200, 9));
    // 3-D rays out of the plane (vertices, edges, axis-parallel ±0, inside, bounded).
    all.extend(kdtree_support::rays(s, 600, 11));
    let truth: Vec<Option<Hit>> = all
        .iter()
        .map(|r| bf.intersect(r, &mut NoCounters))
        .collect();
    let extra = at_hits(&all, &truth);
    all.extend(extra);
    all
}

#[test]
fn every_option_on_every_generator_matches_brute_force() {
    for spec in [
        "segments2d:n=400,seed=3",
        "segments2d:n=300,seed=4,size=0.4",
        "floorplan2d:rooms=16,seed=2",
        "floorplan2d:rooms=10,clutter=0,seed=5",
        "cluster2d:n=300,ratio=200,seed=1",
    ] {
        let s = procedural(spec);
        let bf = brute2d(&s);
        let rays = ray_mix(&s, &bf);
        let hits = rays
            .iter()
            .filter(|r| bf.intersect(r, &mut NoCounters).is_some())
            .count();
        assert!(
            hits > rays.len() / 4,
            "{spec}: only {hits} of {} rays hit",
            rays.len()
        );
        let mut per_placement = Vec::new();
        for p in option_grid() {
            let q = quad(&s, p);
            let c = check(&q, &bf, &rays, &format!("{spec} {p:?}"));
            if p.max_prims == 4 && p.mailbox {
                // Inner placement keeps long straddlers high up (the notes' known weakness).
                let brute_tests = rays.len() * s.planar().unwrap().len();
                assert!(
                    p.placement == Placement::Inner || (c.prims as usize) < brute_tests / 4,
                    "{spec} {p:?}: no culling"
                );
                per_placement.push(
                    rays.iter()
                        .map(|r| q.intersect(r, &mut NoCounters))
                        .collect::<Vec<_>>(),
                );
            }
        }
        // Placements leaves and inner give identical answers (bit for bit).
        assert_eq!(per_placement.len(), 2);
        assert!(per_placement[0]
            .iter()
            .zip(&per_placement[1])
            .all(|(a, b)| hits_equal(a, b)));
    }
}

#[test]
fn walls_on_cell_boundaries_and_rays_along_them() {
    // 4 x 4 rooms of width 4: the root is [0,16]^2 and every wall lies on a cell boundary of
    // levels 1 and 2 (x, y = 4, 8, 12), plus wall pieces exactly on the root's edges.
    let s = procedural("floorplan2d:rooms=16,clutter=0,seed=7");
    let bf = brute2d(&s);
    let mut rays = Vec::new();
    for x in [0.0f32, 2.0, 4.0, 6.0, 8.0, 12.0, 16.0] {
        for (o, d) in [
            ([x, -1.0], [0.0, 1.0]),
            ([x, 17.0], [-0.0, -1.0]),
            ([x, 8.0], [0.0, 1.0]),
            ([x, 8.0], [-0.0, -1.0]),
            ([-1.0, x], [1.0, 0.0]),
            ([17.0, x], [-1.0, -0.0]),
            ([8.0, x], [1.0, -0.0]),
            ([x, x], [1.0, 1.0]),
            ([x, 0.0], [1.0, 1.0]),
            ([x + 0.5, 8.0], [-1.0, 0.0]),
            ([x + 0.5, 8.5], [-1.0, 0.0]),
        ] {
            rays.push(flat(o, d, f32::INFINITY));
        }
    }
    let truth: Vec<_> = rays
        .iter()
        .map(|r| bf.intersect(r, &mut NoCounters))
        .collect();
    assert!(truth.iter().filter(|h| h.is_some()).count() > rays.len() / 2);
    let extra = at_hits(&rays, &truth);
    rays.extend(extra);
    for p in option_grid() {
        check(&quad(&s, p), &bf, &rays, &format!("boundary walls {p:?}"));
    }
}

#[test]
fn hit_just_past_a_cell_exit() {
    // Two segments: one just past the root's vertical mid-line x = 1 (hit at x = 1 + ulp), one
    // farther; the ray crosses the mid-line, so the near hit lies in the right cell.
    let x = f32::from_bits(1.0f32.to_bits() + 1);
    let mut segs = vec![
        [glam::Vec2::new(x, 0.0), glam::Vec2::new(x, 2.0)],
        [glam::Vec2::new(1.5, 0.0), glam::Vec2::new(1.5, 2.0)],
        [glam::Vec2::new(0.0, 0.0), glam::Vec2::new(2.0, 0.0)],
        [glam::Vec2::new(0.0, 2.0), glam::Vec2::new(2.0, 2.0)],
    ];
    // Fill the left half so it gets subdivided.
    for i in 0..40 {
        let y = 0.05 * i as f32;
        segs.push([glam::Vec2::new(0.1, y), glam::Vec2::new(0.3, y + 0.01)]);
    }
    let p = accel_core::planar::Planar::new("past", segs).unwrap();
    let s = Arc::new(p.extrude("past").unwrap());
    let bf = brute2d(&s);
    let mut rays = Vec::new();
    for k in 0..50 {
        let y = 0.3 + 0.03 * k as f32;
        rays.push(flat([0.5, y], [1.0, 0.0], f32::INFINITY));
        rays.push(flat([0.5, y], [1.0, 1e-3 * k as f32], f32::INFINITY));
        rays.push(flat([1.0, y], [1.0, -0.0], f32::INFINITY));
        rays.push(flat([x, y], [-1.0, 0.0], f32::INFINITY));
        rays.push(flat([2.0, y], [-1.0, 0.0], x));
    }
    assert_eq!(bf.intersect(&rays[0], &mut NoCounters).unwrap().t, x - 0.5);
    assert_eq!(bf.intersect(&rays[2], &mut NoCounters).unwrap().t, x - 1.0);
    for p in option_grid() {
        check(&quad(&s, p), &bf, &rays, &format!("past exit {p:?}"));
    }
}

#[test]
fn out_of_plane_rays_respect_the_wall_height() {
    let s = procedural("segments2d:n=200,seed=8");
    let bf = brute2d(&s);
    let h = s.planar().unwrap().height();
    let mut r = rng(3);
    let mut rays = Vec::new();
    for _ in 0..2000 {
        let o = Vec3::new(r.gen(), r.gen(), (r.gen::<f32>() - 0.5) * 4.0 * h);
        let d = Vec3::new(
            r.gen::<f32>() - 0.5,
            r.gen::<f32>() - 0.5,
            r.gen::<f32>() - 0.5,
        );
        rays.push(Ray::new(o, d, 0.0, f32::INFINITY));
    }
    // Vertical rays hit nothing (parallel to every wall).
    rays.push(Ray::new(
        Vec3::new(0.5, 0.5, 3.0),
        Vec3::new(0.0, -0.0, -1.0),
        0.0,
        f32::INFINITY,
    ));
    assert!(bf
        .intersect(rays.last().unwrap(), &mut NoCounters)
        .is_none());
    let q = quad(&s, QuadParams::default());
    check(&q, &bf, &rays, "out of plane");
    // The wall kernel agrees with the 3-D watertight brute force on the extrusion.
    let truth3 = brute::<Watertight>(&s, &rays);
    let mut same = 0;
    for (ray, t3) in rays.iter().zip(&truth3) {
        let t2 = bf.intersect(ray, &mut NoCounters);
        match (t2, t3) {
            (None, None) => same += 1,
            (Some(a), Some(b))
                if a.prim / 2 == b.prim / 2 && (a.t - b.t).abs() <= 1e-4 * a.t.abs() + 1e-6 =>
            {
                same += 1
            }
            _ => {}
        }
    }
    assert!(
        same as f64 >= 0.995 * rays.len() as f64,
        "{same} of {}",
        rays.len()
    );
}

#[test]
fn three_d_structures_run_on_the_extrusion() {
    // Every 3-D structure equals the 3-D brute force bit for bit on extruded 2-D scenes
    // (in-plane and adversarial rays), closest and any hit.
    for spec in [
        "segments2d:n=300,seed=2",
        "floorplan2d:rooms=9",
        "cluster2d:n=200,ratio=50",
    ] {
        let s = procedural(spec);
        let bf = brute2d(&s);
        let mut rays: Vec<Ray> = Vec::new();
        for kind in RayKind::ALL {
            rays.extend(rays::generate(kind, &s, 500, 2, &bf).unwrap().rays);
        }
        rays.extend(adversarial(&s, 100, 4));
        let truth = brute::<Watertight>(&s, &rays);
        let kd = CompactKdTree::<Watertight>::build(s.clone(), &KdParams::default()).unwrap();
        for (i, (r, want)) in rays.iter().zip(&truth).enumerate() {
            let got = kd.intersect(r, &mut NoCounters);
            assert!(
                hits_equal(&got, want),
                "{spec}: ray {i} {} kd {got:?} bf {want:?}",
                r.to_hex()
            );
        }
        for accel in ["grid", "rgrid", "octree", "octree:placement=inner"] {
            let a = accel_core::registry::build_spec(&accel.parse().unwrap(), s.clone())
                .unwrap_or_else(|e| panic!("{accel} on {spec}: {e}"));
            a.validate()
                .unwrap_or_else(|e| panic!("{accel} on {spec}: {e}"));
            let mut got = vec![None; rays.len()];
            a.intersect_batch(&rays, &mut got);
            let mut any = vec![false; rays.len()];
            a.occluded_batch(&rays, &mut any);
            for (i, r) in rays.iter().enumerate() {
                assert!(
                    hits_equal(&got[i], &truth[i]),
                    "{accel} on {spec}: ray {i} {} got {:?} bf {:?}",
                    r.to_hex(),
                    got[i],
                    truth[i]
                );
                assert_eq!(
                    any[i],
                    truth[i].is_some(),
                    "{accel} any-hit on {spec}: ray {i}"
                );
            }
        }
    }
}

#[test]
fn parameter_and_scene_errors() {
    let e = accel_core::registry::build_spec(
        &"quadtree".parse().unwrap(),
        procedural("sphere:tris=100"),
    )
    .err()
    .unwrap()
    .to_string();
    assert!(
        e.contains("needs a 2-D scene") && e.contains("segments2d") && e.contains("sphere"),
        "{e}"
    );
    let s = procedural("segments2d:n=50");
    for (spec, key) in [
        ("quadtree:max_depth=33", "max_depth"),
        ("quadtree:max_prims=0", "max_prims"),
        ("quadtree:max_prims=x", "max_prims"),
        ("quadtree:placement=root", "placement"),
        ("quadtree:mailbox=maybe", "mailbox"),
        ("quadtree:mem_limit=0", "mem_limit"),
        ("quadtree:depth=3", "depth"),
    ] {
        let e = accel_core::registry::build_spec(&spec.parse().unwrap(), s.clone())
            .err()
            .unwrap_or_else(|| panic!("{spec} accepted"))
            .to_string();
        assert!(e.contains(key), "{spec}: {e}");
    }
    // Over budget: refused with the figure.
    let big = procedural("segments2d:n=20000,size=2");
    let p = QuadParams {
        max_prims: 1,
        max_depth: 12,
        mem_limit: 1,
        ..QuadParams::default()
    };
    match QuadTree::build(big, &p) {
        Err(e @ BuildError::OverBudget { .. }) => {
            assert!(e.to_string().contains("mem_limit"), "{e}")
        }
        Err(e) => panic!("unexpected {e}"),
        Ok(_) => panic!("a 1 MiB budget was not enforced"),
    }
    // Params round-trip into JSON.
    let q = quad(
        &s,
        QuadParams {
            placement: Placement::Inner,
            ..QuadParams::default()
        },
    );
    let back: QuadParams = serde_json::from_value(q.params()).unwrap();
    assert_eq!(back.placement, Placement::Inner);
}

#[test]
fn stats_and_structure() {
    let s = procedural("segments2d:n=2000,seed=1");
    let leaves = quad(&s, QuadParams::default());
    let inner = quad(
        &s,
        QuadParams {
            placement: Placement::Inner,
            ..QuadParams::default()
        },
    );
    for q in [&leaves, &inner] {
        let st = q.stats();
        assert_eq!(st.nodes as usize, q.nodes().len());
        assert_eq!(st.references as usize, q.refs().len());
        assert!(
            st.leaves > 1 && st.max_depth >= 3 && st.max_depth <= 16,
            "{st:?}"
        );
        assert!(st.bytes >= st.nodes * 32);
    }
    // Leaves duplicate straddlers, inner keeps each segment once.
    assert!(leaves.stats().references > 2000);
    assert_eq!(inner.stats().references, 2000);
    // max_depth = 0: a single leaf holding everything.
    let one = quad(
        &s,
        QuadParams {
            max_depth: 0,
            ..QuadParams::default()
        },
    );
    assert_eq!((one.stats().nodes, one.stats().references), (1, 2000));
}

#[test]
fn generators_are_deterministic_and_check_params() {
    for spec in [
        "segments2d:n=500,seed=9",
        "floorplan2d:rooms=20,seed=3",
        "cluster2d:n=400,ratio=30,seed=2",
    ] {
        let (a, b) = (procedural(spec), procedural(spec));
        assert_eq!(a.content_hash(), b.content_hash(), "{spec}");
        assert_eq!(
            a.planar().unwrap().segments(),
            b.planar().unwrap().segments()
        );
        assert_eq!(a.dims(), 2);
        let other = procedural(&spec.replace("seed=", "seed=1"));
        assert_ne!(
            a.content_hash(),
            other.content_hash(),
            "{spec}: seed ignored"
        );
        // No degenerate segment; the extrusion's triangles 2i, 2i+1 are segment i's wall.
        let p = a.planar().unwrap();
        for (i, [u, v]) in p.segments().iter().enumerate() {
            assert_ne!(u, v, "{spec}: segment {i} degenerate");
            let t = a.triangle(2 * i);
            assert_eq!((t[0].x, t[0].y, t[1].x, t[1].y), (u.x, u.y, v.x, v.y));
            assert_eq!((t[0].z, t[2].z), (-p.height(), p.height()));
        }
    }
    for (spec, key) in [
        ("segments2d:n=0", "n"),
        ("segments2d:size=-1", "size"),
        ("segments2d:size=nan", "size"),
        ("floorplan2d:rooms=0", "rooms"),
        ("floorplan2d:door=5", "door"),
        ("floorplan2d:clutter=100", "clutter"),
        ("cluster2d:ratio=0.5", "ratio"),
        ("cluster2d:n=abc", "n"),
        ("cluster2d:m=1", "m"),
    ] {
        let e = generate(spec)
            .err()
            .unwrap_or_else(|| panic!("{spec} accepted"))
            .to_string();
        assert!(e.contains(key), "{spec}: {e}");
    }
}

#[test]
fn ray_sets_lie_in_the_plane() {
    let s = procedural("floorplan2d:rooms=16,seed=1");
    let bf = brute2d(&s);
    for kind in RayKind::ALL {
        let set = rays::generate(kind, &s, 1000, 3, &bf).unwrap();
        assert_eq!(set.rays.len(), 1000);
        for r in &set.rays {
            assert!(
                r.org.z == 0.0 && r.dir.z.to_bits() == 0,
                "{kind:?}: {}",
                r.to_hex()
            );
            assert!((r.dir.length() - 1.0).abs() < 1e-5 && r.org.is_finite());
        }
        let again = rays::generate(kind, &s, 1000, 3, &bf).unwrap();
        assert_eq!(set.rays, again.rays, "{kind:?}: not deterministic");
        // Secondary rays start off the wall on the incoming side: no hit at t ~ 0.
        if kind != RayKind::Primary && kind != RayKind::Random {
            let self_hits = set
                .rays
                .iter()
                .filter(|r| bf.intersect(r, &mut NoCounters).is_some_and(|h| h.t < 1e-4))
                .count();
            assert!(self_hits < 5, "{kind:?}: {self_hits} self hits");
        }
    }
}
