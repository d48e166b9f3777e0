//! Random fuzz cases: a scene mixing procedural, random, degenerate and adversarial pieces under
//! a random transform, and rays aimed where structures and kernels are fragile. Case `i` of seed
//! `S` depends on `(S, i)` only.

use accel_core::{Ray, Scene, Vec3};
use glam::{DMat3, DQuat, DVec3};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::f64::consts::PI;

/// A triangle as its three vertices.
pub type Tri = [Vec3; 3];

/// One generated case.
#[derive(Clone, Debug)]
pub struct Case {
    /// Case number within the run.
    pub index: u64,
    /// Triangles (the scene is their soup, three vertices each).
    pub tris: Vec<Tri>,
    /// Rays.
    pub rays: Vec<Ray>,
    /// The pieces and transform the scene was made of, for messages.
    pub recipe: Vec<String>,
}

/// The RNG of case `index` of run `seed` (SplitMix64 of both, so neighbouring cases are unrelated).
pub fn case_rng(seed: u64, index: u64) -> Pcg64 {
    let mix = |mut z: u64| {
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    Pcg64::seed_from_u64(mix(mix(seed) ^ index))
}

/// The scene of a triangle soup (three fresh vertices per triangle).
pub fn soup_scene(name: &str, tris: &[Tri]) -> Result<Scene, accel_core::SceneError> {
    let positions = tris.iter().flatten().copied().collect();
    let indices = (0..tris.len() as u32)
        .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
        .collect();
    Scene::new(name, positions, indices)
}

/// Generate case `index` of run `seed`.
pub fn generate(seed: u64, index: u64) -> Case {
    let mut rng = case_rng(seed, index);
    let mut tris = Vec::new();
    let mut recipe = Vec::new();
    let pieces = rng.gen_range(1..=4);
    for _ in 0..pieces {
        let (name, mut piece) = piece(&mut rng);
        place(&mut rng, &mut piece);
        recipe.push(format!("{name} ({} tris)", piece.len()));
        tris.extend(piece);
    }
    recipe.push(transform(&mut rng, &mut tris));
    tris.retain(|t| t.iter().all(|v| v.is_finite()));
    if tris.is_empty() {
        tris.push([Vec3::ZERO, Vec3::X, Vec3::Y]);
    }
    let n = rng.gen_range(32..=160);
    let rays = (0..n).map(|_| ray(&mut rng, &tris)).collect();
    Case {
        index,
        tris,
        rays,
        recipe,
    }
}

fn unit(rng: &mut Pcg64) -> DVec3 {
    let z = 1.0 - 2.0 * rng.gen::<f64>();
    let phi = 2.0 * PI * rng.gen::<f64>();
    let r = (1.0 - z * z).max(0.0).sqrt();
    DVec3::new(r * phi.cos(), r * phi.sin(), z)
}

fn v3(rng: &mut Pcg64) -> Vec3 {
    Vec3::new(rng.gen(), rng.gen(), rng.gen())
}

/// 10^u for u uniform in [lo, hi).
fn log_uniform(rng: &mut Pcg64, lo: f64, hi: f64) -> f64 {
    10f64.powf(rng.gen_range(lo..hi))
}

/// One piece of a scene, roughly within the unit cube (procedural pieces keep their own units).
fn piece(rng: &mut Pcg64) -> (String, Vec<Tri>) {
    match rng.gen_range(0..8) {
        0 | 1 => procedural(rng),
        2 => {
            let n = rng.gen_range(1..=300);
            let size = log_uniform(rng, -3.0, 0.0) as f32;
            let tris = (0..n)
                .map(|_| {
                    let c = v3(rng);
                    [(); 3].map(|_| c + (v3(rng) - 0.5) * size)
                })
                .collect();
            (format!("random soup size={size:e}"), tris)
        }
        3 => ("degenerate".into(), degenerate(rng)),
        4 => ("coplanar stack".into(), coplanar_stack(rng)),
        5 => ("axis-aligned in split planes".into(), split_planes(rng)),
        6 => ("shared-edge fan".into(), fan(rng)),
        _ => {
            let huge = rng.gen_bool(0.5);
            let size = if huge { 1e6 } else { 1e-6 };
            let n = rng.gen_range(1..=20);
            let c = v3(rng);
            let tris = (0..n)
                .map(|_| [(); 3].map(|_| c + (v3(rng) - 0.5) * size))
                .collect();
            (
                format!("{} triangles", if huge { "huge" } else { "tiny" }),
                tris,
            )
        }
    }
}

fn procedural(rng: &mut Pcg64) -> (String, Vec<Tri>) {
    let s: u32 = rng.gen_range(1..1000);
    let spec = match rng.gen_range(0..5) {
        0 => format!("sphere:tris={}", rng.gen_range(20..2000)),
        1 => format!(
            "soup:n={},seed={s},size={}",
            rng.gen_range(10..1500),
            log_uniform(rng, -2.0, 0.0) as f32
        ),
        2 => format!(
            "slivers:n={},box={},len={},width={:e},seed={s}",
            rng.gen_range(10..1000),
            rng.gen_range(1..20),
            rng.gen_range(1..6),
            log_uniform(rng, -6.0, -2.0) as f32
        ),
        3 => format!(
            "stadium:ratio={},tris={},seed={s}",
            rng.gen_range(10..1000),
            rng.gen_range(8..600)
        ),
        _ => format!(
            "rooms:nx={},ny={},levels={},wall={},boxes={},seed={s}",
            rng.gen_range(1..=2),
            rng.gen_range(1..=2),
            rng.gen_range(1..=2),
            if rng.gen_bool(0.5) { "0" } else { "0.1" },
            rng.gen_range(0..=2)
        ),
    };
    let tris = accel_core::procedural::generate(&spec)
        .map(|s| s.triangle_soup())
        .unwrap_or_else(|e| panic!("fuzz generator spec {spec} is invalid: {e}"));
    (spec, tris)
}

fn degenerate(rng: &mut Pcg64) -> Vec<Tri> {
    (0..rng.gen_range(1..=20))
        .map(|_| {
            let a = v3(rng);
            let b = v3(rng);
            match rng.gen_range(0..4) {
                0 => [a, a, b],
                1 => [a, b, a],
                2 => [a, a, a],
                _ => {
                    // Exactly collinear in f32: a, a + d, a + 2d with d a multiple of 2⁻⁸.
                    let d = (v3(rng) * 256.0).floor() / 256.0;
                    [a, a + d, a + d * 2.0]
                }
            }
        })
        .collect()
}

fn coplanar_stack(rng: &mut Pcg64) -> Vec<Tri> {
    let z = rng.gen::<f32>();
    let base = [
        Vec3::new(0.1, 0.1, z),
        Vec3::new(0.9, 0.2, z),
        Vec3::new(0.3, 0.8, z),
    ];
    (0..rng.gen_range(2..=12))
        .map(|_| match rng.gen_range(0..3) {
            0 => base,
            1 => [base[1], base[0], base[2]],
            _ => {
                let o = Vec3::new(rng.gen::<f32>() * 0.2, rng.gen::<f32>() * 0.2, 0.0);
                base.map(|v| v + o)
            }
        })
        .collect()
}

/// Triangles and quads lying exactly in planes at dyadic positions (where midpoint splits land),
/// tessellated so vertices and edges lie on the planes of other axes too.
fn split_planes(rng: &mut Pcg64) -> Vec<Tri> {
    let mut out = Vec::new();
    for _ in 0..rng.gen_range(1..=4) {
        let axis = rng.gen_range(0..3);
        let pos = [0.0, 0.25, 0.5, 0.75, 1.0][rng.gen_range(0..5)];
        let n = rng.gen_range(1..=4);
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let step = 1.0 / n as f32;
        for i in 0..n {
            for j in 0..n {
                let p = |a: usize, b: usize| {
                    let mut q = Vec3::ZERO;
                    q[axis] = pos;
                    q[u] = a as f32 * step;
                    q[v] = b as f32 * step;
                    q
                };
                let (a, b, c, d) = (p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1));
                out.push([a, b, c]);
                out.push([a, c, d]);
            }
        }
    }
    out
}

fn fan(rng: &mut Pcg64) -> Vec<Tri> {
    let n = rng.gen_range(3..=64);
    let c = Vec3::splat(0.5);
    let lift = if rng.gen_bool(0.5) { 0.0 } else { 0.3 };
    let ring: Vec<Vec3> = (0..n)
        .map(|k| {
            let a = 2.0 * std::f32::consts::PI * k as f32 / n as f32;
            c + Vec3::new(0.4 * a.cos(), 0.4 * a.sin(), -lift)
        })
        .collect();
    (0..n).map(|k| [c, ring[k], ring[(k + 1) % n]]).collect()
}

/// Put a piece somewhere in a frame of a few units: half the time as generated, else scaled and
/// moved (scales that are powers of two keep axis-aligned and dyadic coordinates exact).
fn place(rng: &mut Pcg64, tris: &mut [Tri]) {
    if rng.gen_bool(0.5) {
        return;
    }
    let s = 2f32.powi(rng.gen_range(-3..=3));
    let o = (v3(rng) * 8.0).floor() / 4.0;
    for v in tris.iter_mut().flatten() {
        *v = *v * s + o;
    }
}

/// Apply a random similarity to the whole scene (in f64, rounded once): a scale of 10^[-3, 3]
/// (or none), no rotation, an axis permutation with sign flips (exact) or a random rotation, and
/// an offset of up to 1e7 from the origin. Returns its description.
fn transform(rng: &mut Pcg64, tris: &mut [Tri]) -> String {
    let scale = if rng.gen_bool(0.4) {
        1.0
    } else {
        log_uniform(rng, -3.0, 3.0)
    };
    let (rot, rot_name) = match rng.gen_range(0..3) {
        0 => (DMat3::IDENTITY, "none"),
        1 => {
            let mut cols = [DVec3::X, DVec3::Y, DVec3::Z];
            for i in (1..3).rev() {
                cols.swap(i, rng.gen_range(0..=i));
            }
            for c in &mut cols {
                if rng.gen_bool(0.5) {
                    *c = -*c;
                }
            }
            (
                DMat3::from_cols(cols[0], cols[1], cols[2]),
                "axis permutation",
            )
        }
        _ => {
            let axis = unit(rng);
            let angle = rng.gen_range(0.0..2.0 * PI);
            (
                DMat3::from_quat(DQuat::from_axis_angle(axis, angle)),
                "rotation",
            )
        }
    };
    let offset = if rng.gen_bool(0.35) {
        DVec3::ZERO
    } else {
        unit(rng) * log_uniform(rng, 0.0, 7.0)
    };
    for v in tris.iter_mut().flatten() {
        *v = (rot * (v.as_dvec3() * scale) + offset).as_vec3();
    }
    format!(
        "transform: scale {scale:.3e}, rotation {rot_name}, offset |{:.3e}|",
        offset.length()
    )
}

/// A point of interest on a triangle: a vertex, an edge point or the centroid (computed in f32).
fn target(rng: &mut Pcg64, t: &Tri) -> Vec3 {
    match rng.gen_range(0..4) {
        0 => t[rng.gen_range(0..3)],
        1 => {
            let i = rng.gen_range(0..3);
            let (a, b) = (t[i], t[(i + 1) % 3]);
            let s = [0.5, 1.0 / 3.0, rng.gen::<f32>()][rng.gen_range(0..3)];
            a + (b - a) * s
        }
        2 => (t[0] + t[1] + t[2]) / 3.0,
        _ => {
            let (mut u, mut v) = (rng.gen::<f32>(), rng.gen::<f32>());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            t[0] + (t[1] - t[0]) * u + (t[2] - t[0]) * v
        }
    }
}

fn ray(rng: &mut Pcg64, tris: &[Tri]) -> Ray {
    let b = accel_core::Aabb::from_points(tris.iter().flatten());
    let ext = b.extent();
    let diag = b.diagonal().max(f32::MIN_POSITIVE);
    let tri = &tris[rng.gen_range(0..tris.len())];
    let around = |rng: &mut Pcg64| b.min - ext * 0.25 + (v3(rng) * 1.5) * ext;
    let (org, dir) = match rng.gen_range(0..6) {
        // Uniform: origin in (a little beyond) the bounds, direction on the sphere.
        0 => (around(rng), unit(rng).as_vec3()),
        // Aimed at a vertex, edge point, centroid or interior point (t = 1 at the target).
        1 | 2 => {
            let o = if rng.gen_bool(0.5) {
                around(rng)
            } else {
                (b.center().as_dvec3() + unit(rng) * diag as f64 * rng.gen_range(0.5..2.0))
                    .as_vec3()
            };
            (o, target(rng, tri) - o)
        }
        // Axis-parallel through a point of interest, the other components +0 or -0.
        3 => {
            let p = target(rng, tri);
            let axis = rng.gen_range(0..3);
            let sign = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
            let mut o = p;
            o[axis] = p[axis] - sign * diag * rng.gen_range(0.1f32..1.5);
            let mut d = Vec3::ZERO;
            for k in 0..3 {
                d[k] = if k == axis {
                    sign
                } else if rng.gen_bool(0.5) {
                    -0.0
                } else {
                    0.0
                };
            }
            (o, d)
        }
        // Secondary-like: starting on a triangle, any direction.
        4 => (target(rng, tri), unit(rng).as_vec3()),
        // Lying in the plane of a triangle: from a point of it towards another.
        _ => {
            let o = target(rng, tri);
            (o, target(rng, tri) - o)
        }
    };
    let dir = if dir == Vec3::ZERO { Vec3::X } else { dir };
    let t_min = if rng.gen_bool(0.85) {
        0.0
    } else {
        rng.gen::<f32>() * 0.5
    };
    let t_max = match rng.gen_range(0..6) {
        0 => 1.0,
        1 => rng.gen_range(t_min..2.0 + t_min),
        _ => f32::INFINITY,
    };
    Ray::new(org, dir, t_min, t_max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cases_are_deterministic_and_varied() {
        let a = generate(7, 3);
        let b = generate(7, 3);
        assert_eq!(a.tris, b.tris);
        assert_eq!(a.rays, b.rays);
        let c = generate(7, 4);
        assert_ne!(a.tris, c.tris);
        for i in 0..40 {
            let c = generate(1, i);
            assert!(!c.tris.is_empty() && !c.rays.is_empty());
            assert!(c.tris.iter().flatten().all(|v| v.is_finite()));
            assert!(c.rays.iter().all(|r| r.is_well_formed()), "case {i}");
            soup_scene("c", &c.tris).unwrap();
        }
    }
}
