//! The kd-tree leaves' packed kernel (`Kernel::edges4` + `Kernel::finish` on a [`Tri4`]) against
//! the scalar `Kernel::intersect`, bit for bit, for both kernels (issue #8): every lane on its
//! own with the ray's interval, and a whole pack as `leaf_closest` runs it (lanes in order, the
//! best `t` shrinking `t_max`, ties to the lowest id) against the scalar loop. Cases: random
//! triangles and rays, slivers, degenerate triangles, far (1e5..1e7) and tiny triangles, rays
//! through vertices and along shared edges (edge functions exactly 0: the f64 fallback lanes,
//! counted to prove they are exercised), ±0 and axis-parallel directions, padding lanes and
//! mailbox-style holes in the `valid` mask, huge (1e30) coordinates. Also `Tri4::pack`/`tri`
//! round-trip bit for bit.

use accel_core::kernel::{lanes, Tri4};
use accel_core::{Kernel, MollerTrumbore, Ray, Vec3, Watertight};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

type Answer = Option<(f32, f32, f32)>;

fn bits(a: Answer) -> Option<(u32, u32, u32)> {
    a.map(|(t, u, v)| (t.to_bits(), u.to_bits(), v.to_bits()))
}

/// The best hit as the scalar leaf loop finds it: lanes of `valid` in order, `t_max` = best t,
/// replace when `t < best` or the id (here the lane) is lower.
fn scalar_closest<K: Kernel>(
    pre: &K::Pre,
    tris: &[[Vec3; 3]],
    valid: u32,
    ray: &Ray,
) -> Option<(u32, u32, u32, usize)> {
    let mut best: Option<(f32, f32, f32, usize)> = None;
    for l in lanes(valid) {
        let t_max = best.map_or(ray.t_max, |b| b.0);
        if let Some((t, u, v)) = K::intersect(pre, &tris[l], ray.t_min, t_max) {
            if best.is_none_or(|b| t < b.0 || l < b.3) {
                best = Some((t, u, v, l));
            }
        }
    }
    best.map(|(t, u, v, l)| (t.to_bits(), u.to_bits(), v.to_bits(), l))
}

/// The same through the packed kernel, as `leaf_closest` does it.
fn packed_closest<K: Kernel>(
    pre: &K::Pre,
    pack: &Tri4,
    valid: u32,
    ray: &Ray,
) -> Option<(u32, u32, u32, usize)> {
    let (pass, st) = K::edges4(pre, pack, valid);
    let mut best: Option<(f32, f32, f32, usize)> = None;
    for l in lanes(pass) {
        let t_max = best.map_or(ray.t_max, |b| b.0);
        let tri = pack.tri(l);
        if let Some((t, u, v)) = K::finish(pre, &tri, &st, l, ray.t_min, t_max) {
            if best.is_none_or(|b| t < b.0 || l < b.3) {
                best = Some((t, u, v, l));
            }
        }
    }
    best.map(|(t, u, v, l)| (t.to_bits(), u.to_bits(), v.to_bits(), l))
}

/// Statistics of a run, to prove the interesting paths were taken.
#[derive(Default, Debug)]
struct Tally {
    cases: usize,
    lane_hits: usize,
    /// Lanes whose f32 watertight edge functions had an exact zero (the f64 fallback).
    zero_edge_lanes: usize,
    /// Lanes the first stage rejected.
    rejected: usize,
}

/// Whether the watertight kernel's f32 edge functions of `tri` for `ray` have an exact zero (a
/// replica of the kernel's shear, to count how often the f64 fallback runs).
fn wt_zero_edge(ray: &Ray, tri: &[Vec3; 3]) -> bool {
    let d = ray.dir;
    let a = d.abs();
    let kz = if a.x >= a.y && a.x >= a.z {
        0
    } else if a.y >= a.z {
        1
    } else {
        2
    };
    let mut kx = (kz + 1) % 3;
    let mut ky = (kx + 1) % 3;
    if d[kz] < 0.0 {
        std::mem::swap(&mut kx, &mut ky);
    }
    let (sx, sy) = (d[kx] / d[kz], d[ky] / d[kz]);
    let o = ray.org;
    let sh = |v: Vec3| {
        let z = v[kz] - o[kz];
        ((v[kx] - o[kx]) - sx * z, (v[ky] - o[ky]) - sy * z)
    };
    let ((ax, ay), (bx, by), (cx, cy)) = (sh(tri[0]), sh(tri[1]), sh(tri[2]));
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    u == 0.0 || v == 0.0 || w == 0.0
}

/// Check one (ray, 1..=4 triangles, valid mask) case for kernel `K`; panics with the case in hex.
fn check_case<K: Kernel>(ray: &Ray, tris: &[[Vec3; 3]], valid: u32, tally: &mut Tally) {
    let n = tris.len();
    assert!((1..=4).contains(&n));
    let full = (1u32 << n) - 1;
    let valid = valid & full;
    let pack = Tri4::pack(tris);
    let pre = K::prepare(ray);
    let ctx = || {
        let t: Vec<String> = tris
            .iter()
            .map(|t| {
                let v: Vec<String> = t
                    .iter()
                    .flat_map(|p| p.to_array())
                    .map(|x| format!("{:#010x}", x.to_bits()))
                    .collect();
                format!("[{}]", v.join(","))
            })
            .collect();
        format!(
            "{} ray {} valid={valid:#06b} tris {}",
            K::NAME,
            ray.to_hex(),
            t.join(" ")
        )
    };
    tally.cases += 1;
    // Lane by lane with the ray's own interval.
    let (pass, st) = K::edges4(&pre, &pack, valid);
    assert_eq!(pass & !valid, 0, "a lane outside valid passed: {}", ctx());
    for (l, tri) in tris.iter().enumerate() {
        let scalar = K::intersect(&pre, tri, ray.t_min, ray.t_max);
        if valid & (1 << l) == 0 {
            continue;
        }
        if K::NAME == "watertight" && wt_zero_edge(ray, tri) {
            tally.zero_edge_lanes += 1;
        }
        let packed = if pass & (1 << l) != 0 {
            K::finish(&pre, &pack.tri(l), &st, l, ray.t_min, ray.t_max)
        } else {
            tally.rejected += 1;
            None
        };
        assert_eq!(
            bits(packed),
            bits(scalar),
            "lane {l}: packed {packed:?}, scalar {scalar:?}: {}",
            ctx()
        );
        tally.lane_hits += scalar.is_some() as usize;
        // Also with a t_max right at the hit and just below it (the shrinking bound's edge).
        if let Some((t, _, _)) = scalar {
            for t_max in [t, accel_core::ulp::next_down(t)] {
                if t_max < ray.t_min {
                    continue;
                }
                let s = K::intersect(&pre, tri, ray.t_min, t_max);
                let p = if pass & (1 << l) != 0 {
                    K::finish(&pre, &pack.tri(l), &st, l, ray.t_min, t_max)
                } else {
                    None
                };
                assert_eq!(bits(p), bits(s), "lane {l} t_max={t_max}: {}", ctx());
            }
        }
    }
    // The whole leaf: shrinking t_max, ties to the lowest lane.
    assert_eq!(
        packed_closest::<K>(&pre, &pack, valid, ray),
        scalar_closest::<K>(&pre, tris, valid, ray),
        "closest over the pack: {}",
        ctx()
    );
}

/// Both kernels, every valid mask of the full pack (padding lanes never valid).
fn check_all_masks(ray: &Ray, tris: &[[Vec3; 3]], tw: &mut Tally, tm: &mut Tally) {
    let full = (1u32 << tris.len()) - 1;
    for valid in 0..=full {
        check_case::<Watertight>(ray, tris, valid, tw);
        check_case::<MollerTrumbore>(ray, tris, valid, tm);
    }
}

fn rng(seed: u64) -> Pcg64 {
    Pcg64::seed_from_u64(seed)
}

fn rand_vec(r: &mut Pcg64, lo: f32, hi: f32) -> Vec3 {
    Vec3::new(
        r.gen_range(lo..hi),
        r.gen_range(lo..hi),
        r.gen_range(lo..hi),
    )
}

fn rand_dir(r: &mut Pcg64) -> Vec3 {
    loop {
        let d = rand_vec(r, -1.0, 1.0);
        if d.length_squared() > 1e-4 {
            return d;
        }
    }
}

/// A point on `tri`: a vertex, an edge point (midpoint or random) or an interior point.
fn target(r: &mut Pcg64, tri: &[Vec3; 3]) -> Vec3 {
    let k = r.gen_range(0..3);
    match r.gen_range(0..4) {
        0 => tri[k],
        1 => tri[k] + (tri[(k + 1) % 3] - tri[k]) * 0.5,
        2 => tri[k] + (tri[(k + 1) % 3] - tri[k]) * r.gen::<f32>(),
        _ => {
            let (a, b): (f32, f32) = (r.gen(), r.gen());
            let (a, b) = if a + b > 1.0 {
                (1.0 - a, 1.0 - b)
            } else {
                (a, b)
            };
            tri[0] + (tri[1] - tri[0]) * a + (tri[2] - tri[0]) * b
        }
    }
}

/// A ray from around `scale` away aimed at a point of one of `tris`, sometimes with ±0 or
/// axis-parallel directions, bounded intervals or a negative `t_min`.
fn aimed_ray(r: &mut Pcg64, tris: &[[Vec3; 3]], scale: f32) -> Ray {
    let tri = tris[r.gen_range(0..tris.len())];
    let p = target(r, &tri);
    let o = p + rand_dir(r) * scale;
    let mut d = p - o;
    match r.gen_range(0..8) {
        0 => {
            // Axis-parallel through the target, other components ±0.
            let a = r.gen_range(0..3);
            let s = if r.gen() { 1.0 } else { -1.0 };
            d = Vec3::new(
                if r.gen() { 0.0 } else { -0.0 },
                if r.gen() { 0.0 } else { -0.0 },
                if r.gen() { 0.0 } else { -0.0 },
            );
            d[a] = s;
            let mut o = p;
            o[a] -= s * scale;
            return Ray::new(o, d, 0.0, f32::INFINITY);
        }
        1 => {
            // One component ±0.
            let a = r.gen_range(0..3);
            d[a] = if r.gen() { 0.0 } else { -0.0 };
            let mut o = o;
            o[a] = p[a];
            return Ray::new(o, d, 0.0, f32::INFINITY);
        }
        _ => {}
    }
    let (t_min, t_max) = match r.gen_range(0..6) {
        0 => (0.0, r.gen_range(0.5..1.5)),
        1 => (-1.0, f32::INFINITY),
        2 => (0.999, 1.001),
        _ => (0.0, f32::INFINITY),
    };
    Ray::new(o, d, t_min, t_max)
}

fn report(name: &str, t: &Tally) {
    eprintln!("{name}: {t:?}");
}

#[test]
fn tri4_pack_round_trips_bit_for_bit() {
    let mut r = rng(1);
    let specials = [
        0.0f32,
        -0.0,
        f32::MIN_POSITIVE,
        f32::from_bits(1),
        f32::from_bits(0x8000_0001),
        f32::MAX,
        f32::MIN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        1e30,
        -1e-30,
    ];
    for _ in 0..2000 {
        let n = r.gen_range(1..=4);
        let tris: Vec<[Vec3; 3]> = (0..n)
            .map(|_| {
                std::array::from_fn(|_| {
                    Vec3::from_array(std::array::from_fn(|_| {
                        if r.gen_bool(0.3) {
                            specials[r.gen_range(0..specials.len())]
                        } else {
                            // Any non-NaN bit pattern (NaN payloads are not geometry).
                            loop {
                                let x = f32::from_bits(r.gen());
                                if !x.is_nan() {
                                    break x;
                                }
                            }
                        }
                    }))
                })
            })
            .collect();
        let pack = Tri4::pack(&tris);
        for l in 0..4 {
            let want = tris[l.min(n - 1)];
            let got = pack.tri(l);
            for j in 0..3 {
                for a in 0..3 {
                    assert_eq!(
                        got[j][a].to_bits(),
                        want[j][a].to_bits(),
                        "lane {l} of {n}, vertex {j} axis {a}"
                    );
                    assert_eq!(pack.v[j][a].to_array()[l].to_bits(), want[j][a].to_bits());
                }
            }
        }
        // `tri` masks the lane to 0..4.
        assert_eq!(pack.tri(5), pack.tri(1));
    }
}

#[test]
#[should_panic(expected = "1 to 4 triangles per pack")]
fn tri4_pack_refuses_five() {
    Tri4::pack(&[[Vec3::ZERO; 3]; 5]);
}

#[test]
fn lanes_in_order() {
    for m in 0..16u32 {
        let got: Vec<usize> = lanes(m).collect();
        let want: Vec<usize> = (0..4).filter(|l| m & (1 << l) != 0).collect();
        assert_eq!(got, want, "mask {m:#06b}");
    }
}

#[test]
fn random_triangles_and_rays() {
    let (mut tw, mut tm) = (Tally::default(), Tally::default());
    let mut r = rng(2);
    for _ in 0..4000 {
        let n = r.gen_range(1..=4);
        let c = rand_vec(&mut r, -2.0, 2.0);
        let s = if r.gen_bool(0.2) { 2.0 } else { 0.3 };
        let tris: Vec<[Vec3; 3]> = (0..n)
            .map(|_| std::array::from_fn(|_| c + rand_vec(&mut r, -s, s)))
            .collect();
        let ray = if r.gen_bool(0.2) {
            Ray::new(
                rand_vec(&mut r, -5.0, 5.0),
                rand_dir(&mut r),
                0.0,
                f32::INFINITY,
            )
        } else {
            aimed_ray(&mut r, &tris, 4.0)
        };
        check_all_masks(&ray, &tris, &mut tw, &mut tm);
    }
    report("watertight", &tw);
    report("mt", &tm);
    assert!(tw.lane_hits > 10_000 && tm.lane_hits > 10_000);
    assert!(tw.rejected > 1000);
}

#[test]
fn slivers() {
    let (mut tw, mut tm) = (Tally::default(), Tally::default());
    let mut r = rng(3);
    for _ in 0..3000 {
        let n = r.gen_range(1..=4);
        let c = rand_vec(&mut r, -3.0, 3.0);
        // 5 long, 1e-4 wide (sometimes 1e-6), in random orientations; sometimes a fan of slivers
        // sharing the long edge.
        let len = rand_dir(&mut r).normalize() * 5.0;
        let tris: Vec<[Vec3; 3]> = (0..n)
            .map(|_| {
                let w: f32 = if r.gen_bool(0.3) { 1e-6 } else { 1e-4 };
                let side = rand_dir(&mut r).cross(len).normalize_or_zero() * w;
                let at: f32 = r.gen();
                [c, c + len, c + len * at + side]
            })
            .collect();
        let scale = r.gen_range(0.01..8.0);
        let ray = aimed_ray(&mut r, &tris, scale);
        check_all_masks(&ray, &tris, &mut tw, &mut tm);
    }
    report("watertight", &tw);
    report("mt", &tm);
    assert!(tw.lane_hits > 500, "{tw:?}");
}

#[test]
fn degenerate_triangles() {
    let (mut tw, mut tm) = (Tally::default(), Tally::default());
    let mut r = rng(4);
    for _ in 0..3000 {
        let n = r.gen_range(1..=4);
        let tris: Vec<[Vec3; 3]> = (0..n)
            .map(|_| {
                let a = rand_vec(&mut r, -1.0, 1.0);
                let b = rand_vec(&mut r, -1.0, 1.0);
                match r.gen_range(0..6) {
                    // All three vertices equal.
                    0 => [a, a, a],
                    // Two repeated.
                    1 => [a, a, b],
                    2 => [a, b, b],
                    3 => [b, a, b],
                    // Collinear (midpoint, extrapolated, on an axis line).
                    4 => [a, b, a + (b - a) * if r.gen() { 0.5 } else { 2.0 }],
                    _ => {
                        let mut d = Vec3::ZERO;
                        d[r.gen_range(0..3)] = 1.0;
                        [a, a + d, a + d * 3.0]
                    }
                }
            })
            .collect();
        // Some packs mix degenerate and ordinary triangles.
        let mut tris = tris;
        if r.gen_bool(0.3) {
            let l = r.gen_range(0..n);
            let c = rand_vec(&mut r, -1.0, 1.0);
            tris[l] = std::array::from_fn(|_| c + rand_vec(&mut r, -0.5, 0.5));
        }
        let ray = aimed_ray(&mut r, &tris, 3.0);
        check_all_masks(&ray, &tris, &mut tw, &mut tm);
    }
    report("watertight", &tw);
    report("mt", &tm);
    assert!(tw.rejected > 1000, "{tw:?}");
}

#[test]
fn far_from_origin_and_tiny() {
    let (mut tw, mut tm) = (Tally::default(), Tally::default());
    let mut r = rng(5);
    for i in 0..4000 {
        let n = r.gen_range(1..=4);
        // Offsets 1e5..1e7 (either sign per axis), triangles of size 1e-3..10; or tiny
        // triangles (1e-6..1e-30) near the origin.
        let (c, s) = if i % 2 == 0 {
            let mag = 10f32.powf(r.gen_range(5.0..7.0));
            let c = Vec3::new(
                if r.gen() { mag } else { -mag },
                r.gen_range(-mag..mag),
                if r.gen() { mag } else { -mag },
            );
            (c, 10f32.powf(r.gen_range(-3.0..1.0)))
        } else {
            (
                rand_vec(&mut r, -1e-3, 1e-3),
                10f32.powf(r.gen_range(-30.0..-6.0)),
            )
        };
        let tris: Vec<[Vec3; 3]> = (0..n)
            .map(|_| std::array::from_fn(|_| c + rand_vec(&mut r, -s, s)))
            .collect();
        // From near (a few sizes away) or from the origin (far rays onto far triangles).
        let ray = if r.gen_bool(0.3) {
            let p = target(&mut r, &tris[0]);
            Ray::new(Vec3::ZERO, p, 0.0, f32::INFINITY)
        } else {
            let k = r.gen_range(1.0..100.0);
            aimed_ray(&mut r, &tris, s * k)
        };
        check_all_masks(&ray, &tris, &mut tw, &mut tm);
    }
    report("watertight", &tw);
    report("mt", &tm);
    assert!(tw.lane_hits > 1000, "{tw:?}");
}

#[test]
fn rays_through_vertices_and_along_shared_edges() {
    let (mut tw, mut tm) = (Tally::default(), Tally::default());
    let mut r = rng(6);
    for _ in 0..3000 {
        // A fan of up to four triangles around a shared vertex `c`, consecutive ones sharing an
        // edge, on integer-ish coordinates so that sheared edge functions are often exactly 0.
        let n = r.gen_range(1..=4);
        let grid = |r: &mut Pcg64| {
            Vec3::new(
                r.gen_range(-4..=4) as f32 * 0.5,
                r.gen_range(-4..=4) as f32 * 0.5,
                r.gen_range(-4..=4) as f32 * 0.5,
            )
        };
        let c = grid(&mut r);
        let rim: Vec<Vec3> = (0..=n).map(|_| grid(&mut r)).collect();
        let tris: Vec<[Vec3; 3]> = (0..n).map(|i| [c, rim[i], rim[i + 1]]).collect();
        // Through the shared vertex, a rim vertex, or a shared edge's midpoint; from a lattice
        // origin (axis-parallel, diagonal or general) so the edge functions vanish exactly.
        let p = match r.gen_range(0..3) {
            0 => c,
            1 => rim[r.gen_range(0..=n)],
            _ => (c + rim[r.gen_range(0..=n)]) * 0.5,
        };
        let o = match r.gen_range(0..3) {
            0 => {
                let mut o = p;
                o[r.gen_range(0..3)] += if r.gen() { 3.0 } else { -3.0 };
                o
            }
            1 => p + Vec3::new(1.0, 1.0, 1.0) * if r.gen() { 2.0 } else { -2.0 },
            _ => grid(&mut r) * 2.0 + Vec3::splat(0.25),
        };
        let d = p - o;
        if d.abs().max_element() == 0.0 {
            continue;
        }
        // Along the shared edge itself sometimes (a ray lying in both triangles' planes).
        let ray = if r.gen_bool(0.1) {
            let q = rim[r.gen_range(0..=n)];
            Ray::new(c - (q - c), q - c, 0.0, f32::INFINITY)
        } else {
            Ray::new(o, d, 0.0, f32::INFINITY)
        };
        if ray.dir.abs().max_element() == 0.0 {
            continue;
        }
        check_all_masks(&ray, &tris, &mut tw, &mut tm);
    }
    // A unit quad's two triangles with rays exactly on the diagonal, plus their duplicates:
    // equal-t ties decided by the lowest lane.
    let q = [
        [
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0),
        ],
        [
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(0.0, 1.0, 1.0),
        ],
    ];
    let packs = [
        vec![q[0], q[1]],
        vec![q[1], q[0]],
        vec![q[0], q[1], q[0], q[1]],
    ];
    for i in 0..=64 {
        let s = i as f32 / 64.0;
        for d in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::new(0.0, -0.0, 1.0),
            Vec3::new(0.25, 0.25, 1.0),
            Vec3::new(-0.5, -0.5, -1.0),
        ] {
            let o = Vec3::new(s, s, 1.0) - d * 2.0;
            for p in &packs {
                check_all_masks(&Ray::new(o, d, 0.0, f32::INFINITY), p, &mut tw, &mut tm);
            }
        }
    }
    report("watertight", &tw);
    report("mt", &tm);
    assert!(
        tw.zero_edge_lanes > 5000,
        "the f64 fallback lanes were hardly exercised: {tw:?}"
    );
    assert!(tw.lane_hits > 5000, "{tw:?}");
}

#[test]
fn signed_zero_and_axis_parallel_directions() {
    let (mut tw, mut tm) = (Tally::default(), Tally::default());
    let mut r = rng(7);
    let zs = [0.0f32, -0.0];
    for _ in 0..500 {
        let n = r.gen_range(1..=4);
        let tris: Vec<[Vec3; 3]> = (0..n)
            .map(|_| {
                // Axis-aligned and slanted triangles on the lattice.
                let c = Vec3::new(
                    r.gen_range(-2..=2) as f32,
                    r.gen_range(-2..=2) as f32,
                    r.gen_range(-2..=2) as f32,
                );
                if r.gen() {
                    let a = r.gen_range(0..3);
                    let (u, v) = ((a + 1) % 3, (a + 2) % 3);
                    let mut e1 = Vec3::ZERO;
                    e1[u] = 1.0;
                    let mut e2 = Vec3::ZERO;
                    e2[v] = 1.0;
                    [c, c + e1, c + e2]
                } else {
                    [
                        c,
                        c + rand_vec(&mut r, -1.0, 1.0),
                        c + rand_vec(&mut r, -1.0, 1.0),
                    ]
                }
            })
            .collect();
        let pick = r.gen_range(0..n);
        let p = target(&mut r, &tris[pick]);
        for a in 0..3 {
            for s in [1.0f32, -1.0] {
                for z1 in zs {
                    for z2 in zs {
                        let mut d = Vec3::ZERO;
                        d[a] = s;
                        d[(a + 1) % 3] = z1;
                        d[(a + 2) % 3] = z2;
                        let mut o = p;
                        o[a] -= s * 5.0;
                        check_all_masks(
                            &Ray::new(o, d, 0.0, f32::INFINITY),
                            &tris,
                            &mut tw,
                            &mut tm,
                        );
                        // Equal-magnitude components (kernel axis ties) with a ±0.
                        let mut d2 = Vec3::splat(s);
                        d2[(a + 1) % 3] = z1;
                        check_all_masks(
                            &Ray::new(p - d2 * 3.0, d2, 0.0, f32::INFINITY),
                            &tris,
                            &mut tw,
                            &mut tm,
                        );
                    }
                }
            }
        }
    }
    report("watertight", &tw);
    report("mt", &tm);
    assert!(tw.lane_hits > 1000, "{tw:?}");
}

#[test]
fn huge_coordinates() {
    let (mut tw, mut tm) = (Tally::default(), Tally::default());
    let mut r = rng(8);
    for _ in 0..2000 {
        let n = r.gen_range(1..=4);
        // Coordinates up to 1e30: edge-function products overflow to ±inf (and inf − inf to NaN)
        // in f32; both paths must reject (or accept) alike.
        let big = 10f32.powf(r.gen_range(15.0..30.0));
        let tris: Vec<[Vec3; 3]> = (0..n)
            .map(|_| std::array::from_fn(|_| rand_vec(&mut r, -big, big)))
            .collect();
        let ray = match r.gen_range(0..3) {
            0 => aimed_ray(&mut r, &tris, big),
            1 => Ray::new(
                rand_vec(&mut r, -big, big),
                rand_dir(&mut r),
                0.0,
                f32::INFINITY,
            ),
            _ => {
                let p = target(&mut r, &tris[0]);
                Ray::new(Vec3::ZERO, p, 0.0, f32::INFINITY)
            }
        };
        if !ray.is_well_formed() {
            continue;
        }
        check_all_masks(&ray, &tris, &mut tw, &mut tm);
    }
    report("watertight", &tw);
    report("mt", &tm);
}

fn finite_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        -10.0f32..10.0,
        Just(0.0f32),
        Just(-0.0f32),
        Just(1.0f32),
        (-1e7f32..1e7),
        (-1e-6f32..1e-6),
    ]
}

fn vec3() -> impl Strategy<Value = Vec3> {
    (finite_f32(), finite_f32(), finite_f32()).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, failure_persistence: None, ..ProptestConfig::default() })]

    /// Arbitrary triangles and rays (the ray aimed at a barycentric point of the first triangle),
    /// every valid mask.
    #[test]
    fn proptest_packed_equals_scalar(
        tris in prop::collection::vec((vec3(), vec3(), vec3()), 1..=4),
        org in vec3(),
        bary in (0.0f32..=1.0, 0.0f32..=1.0),
        free_dir in vec3(),
        aimed in any::<bool>(),
    ) {
        let tris: Vec<[Vec3; 3]> = tris.into_iter().map(|(a, b, c)| [a, b, c]).collect();
        let (a, b) = if bary.0 + bary.1 > 1.0 { (1.0 - bary.0, 1.0 - bary.1) } else { bary };
        let t = tris[0];
        let p = t[0] + (t[1] - t[0]) * a + (t[2] - t[0]) * b;
        let dir = if aimed { p - org } else { free_dir };
        let ray = Ray::new(org, dir, 0.0, f32::INFINITY);
        prop_assume!(ray.is_well_formed());
        let (mut tw, mut tm) = (Tally::default(), Tally::default());
        check_all_masks(&ray, &tris, &mut tw, &mut tm);
    }
}
