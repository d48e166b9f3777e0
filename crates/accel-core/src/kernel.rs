//! Ray/triangle intersection kernels: Möller–Trumbore and watertight (Woop, Benthin & Wald 2013).
//!
//! Every kernel accepts a hit iff its `t` lies in the closed interval `[t_min, t_max]`, tested on
//! the final, divided `t`, so the answer for a (ray, triangle) pair never depends on the interval
//! a structure happens to pass: brute force and any structure using the same kernel agree bit for bit.
//! No expression is contracted to FMA (Rust never fuses `a*b - c*d` on its own).

use crate::geom::Ray;
use glam::{DVec3, Vec3, Vec4};
use serde::{Deserialize, Serialize};

/// A ray/triangle test with per-ray precomputation.
pub trait Kernel: Copy + Default + Send + Sync + 'static {
    /// Name used in structure parameters (`kernel=...`).
    const NAME: &'static str;
    /// Per-ray precomputed data.
    type Pre: Copy;
    /// Precompute per-ray data.
    fn prepare(ray: &Ray) -> Self::Pre;
    /// Intersect one triangle; returns `(t, u, v)` with `u`, `v` the weights of vertices 1 and 2.
    fn intersect(
        pre: &Self::Pre,
        tri: &[Vec3; 3],
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, f32, f32)>;

    /// Per-lane state that [`Kernel::edges4`] hands to [`Kernel::finish`].
    type Lanes: Copy;

    /// The first stage of [`Kernel::intersect`] for the four triangles of `pack` at once: bit `i`
    /// of the result is set when lane `i` (a lane of `valid`) may hit, to be decided by
    /// [`Kernel::finish`]. A kernel without a 4-wide first stage passes every valid lane on.
    fn edges4(pre: &Self::Pre, pack: &Tri4, valid: u32) -> (u32, Self::Lanes);

    /// The rest of [`Kernel::intersect`] for lane `lane` of a pack whose triangle is `tri`:
    /// together with [`Kernel::edges4`] exactly the operations of the scalar test, in the same
    /// order, so the answer is bit for bit the scalar one.
    fn finish(
        pre: &Self::Pre,
        tri: &[Vec3; 3],
        lanes: &Self::Lanes,
        lane: usize,
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, f32, f32)>;
}

/// Four triangles in structure-of-arrays form for the 4-wide kernels: `v[j][a]` holds coordinate
/// `a` of vertex `j` of the four triangles, one per lane (SSE registers through glam's `Vec4`;
/// glam falls back to scalar code where SSE2 is missing). Lanes past a leaf's end repeat its last
/// triangle and are masked off by the caller.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Tri4 {
    /// `v[vertex][axis]`, lane `i` = triangle `i`.
    pub v: [[Vec4; 3]; 3],
}

impl Tri4 {
    /// Pack up to four triangles (at least one); missing lanes repeat the last one.
    pub fn pack(tris: &[[Vec3; 3]]) -> Tri4 {
        assert!(
            !tris.is_empty() && tris.len() <= 4,
            "1 to 4 triangles per pack"
        );
        let lane = |i: usize| tris[i.min(tris.len() - 1)];
        let v = std::array::from_fn(|j| {
            std::array::from_fn(|a| {
                Vec4::new(lane(0)[j][a], lane(1)[j][a], lane(2)[j][a], lane(3)[j][a])
            })
        });
        Tri4 { v }
    }

    /// The triangle in lane `lane` (0..4).
    #[inline(always)]
    pub fn tri(&self, lane: usize) -> [Vec3; 3] {
        let l = lane & 3;
        std::array::from_fn(|j| {
            Vec3::new(
                self.v[j][0].to_array()[l],
                self.v[j][1].to_array()[l],
                self.v[j][2].to_array()[l],
            )
        })
    }
}

/// The lanes of a pack in `mask`, lowest first (reference order).
#[inline(always)]
pub fn lanes(mut mask: u32) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (mask != 0).then(|| {
            let l = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            l
        })
    })
}

/// Runtime choice of kernel, as named in structure parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KernelKind {
    /// Möller–Trumbore (fast, not watertight).
    #[serde(rename = "mt")]
    MollerTrumbore,
    /// Woop–Benthin–Wald watertight test with the f64 fallback.
    #[default]
    Watertight,
}

impl KernelKind {
    /// Every kernel, for sweeps and help texts.
    pub const ALL: [KernelKind; 2] = [KernelKind::MollerTrumbore, KernelKind::Watertight];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            KernelKind::MollerTrumbore => MollerTrumbore::NAME,
            KernelKind::Watertight => Watertight::NAME,
        }
    }

    /// Parse a command-line name.
    pub fn parse(s: &str) -> Option<KernelKind> {
        Self::ALL.into_iter().find(|k| k.name() == s)
    }
}

/// Möller & Trumbore 1997: fast, two-sided, not watertight on shared edges.
#[derive(Clone, Copy, Debug, Default)]
pub struct MollerTrumbore;

/// Per-ray data of [`MollerTrumbore`].
#[derive(Clone, Copy, Debug)]
pub struct MtPre {
    org: Vec3,
    dir: Vec3,
    /// The ray's own interval, which the f64 distance is tested against ([`plane_hit`]).
    span: [f32; 2],
}

impl Kernel for MollerTrumbore {
    const NAME: &'static str = "mt";
    type Pre = MtPre;

    #[inline]
    fn prepare(ray: &Ray) -> MtPre {
        MtPre {
            org: ray.org,
            dir: ray.dir,
            span: [ray.t_min, ray.t_max],
        }
    }

    #[inline]
    fn intersect(p: &MtPre, tri: &[Vec3; 3], t_min: f32, t_max: f32) -> Option<(f32, f32, f32)> {
        let e1 = tri[1] - tri[0];
        let e2 = tri[2] - tri[0];
        let pv = p.dir.cross(e2);
        let det = e1.dot(pv);
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let inv = 1.0 / det;
        let s = p.org - tri[0];
        let u = s.dot(pv) * inv;
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let q = s.cross(e1);
        let v = p.dir.dot(q) * inv;
        if v < 0.0 || u + v > 1.0 {
            return None;
        }
        // The distance from the f64 plane equation, not `e2·q / det`: on slivers the f32 `det`
        // and `q` cancel and can even flip the sign of t (see [`plane_t`]).
        let t = plane_hit(tri, p.org, p.dir, p.span, t_min, t_max)?;
        Some((t, u, v))
    }

    type Lanes = ();

    #[inline(always)]
    fn edges4(_: &MtPre, _: &Tri4, valid: u32) -> (u32, ()) {
        (valid, ())
    }

    #[inline(always)]
    fn finish(
        p: &MtPre,
        tri: &[Vec3; 3],
        _: &(),
        _: usize,
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, f32, f32)> {
        Self::intersect(p, tri, t_min, t_max)
    }
}

/// The ray parameter of the intersection of the ray's line with the triangle's plane,
/// `t = n·(v0 − o) / (n·d)` with `n = (v1 − v0) × (v2 − v0)`, evaluated in f64 and rounded once to
/// f32; `None` when the ray is parallel to the plane (or the triangle degenerate) or `t` is not a
/// finite f32.
///
/// Error bound. The f32 inputs are exact in f64 and their differences are exact unless their
/// exponents differ by more than 29 (then relative error 2⁻⁵³). Each component of the computed
/// `n` is within γ(2)·(|e1ⱼ e2ₖ| + |e1ₖ e2ⱼ|) ≤ 2γ(2)·|e1||e2| of the exact one (γ(n) in f64,
/// ≈ n·2⁻⁵³), i.e. a relative error of about 2γ(2)/sin θ for a triangle with smallest angle θ;
/// the two dot products and the division add γ(4). So the computed t satisfies
/// `|t − t*| ≲ (2γ(2)/sin θ)·|v0 − o|/|n̂·d| + γ(4)·|t*|` before the final rounding to f32
/// (half an ulp). For a 5 × 10⁻⁴ sliver (sin θ ≈ 2·10⁻⁵) at distance 4 that is ~10⁻¹⁰, where
/// the same formula in f32 erred by ~10⁻², enough to give t ≈ +1e-4 for an exact t of −5e-4.
/// The sign of t, and the comparison with `t_min`/`t_max` after rounding, are therefore right
/// unless the exact hit lies within that bound of the interval's end.
#[inline]
pub fn plane_t(tri: &[Vec3; 3], org: Vec3, dir: Vec3) -> Option<f32> {
    let v = tri.map(|x| x.as_dvec3());
    plane_t_normal(&v, org.as_dvec3(), dir.as_dvec3()).map(|(t, _)| t as f32)
}

/// [`plane_t`] before its rounding to f32, and the f64 normal `(v1 − v0) × (v2 − v0)` it used, from
/// the vertices, origin and direction already widened to f64 (exactly).
#[inline]
fn plane_t_normal(v: &[DVec3; 3], o: DVec3, d: DVec3) -> Option<(f64, DVec3)> {
    let e1 = v[1] - v[0];
    let e2 = v[2] - v[0];
    let n = e1.cross(e2);
    let den = n.dot(d);
    if den == 0.0 || !den.is_finite() {
        return None;
    }
    let t = n.dot(v[0] - o) / den;
    (t as f32).is_finite().then_some((t, n))
}

/// Relative distance, in units of `max |vertex − origin|∞`, by which a kernel's hit point may lie
/// outside its triangle: 2⁻²² (four f32 ulps).
pub const HIT_SLACK: f64 = 1.0 / 4_194_304.0;

/// The distance `t` of an accepted hit, from the f64 plane equation ([`plane_t`]), provided the
/// point `o + t·d` lies within `HIT_SLACK · max|vᵢ − o|∞` of the closed triangle (in its plane),
/// else `None`.
///
/// Why the proximity test: the edge tests run in f32 and the distance in f64, so for a ray grazing
/// the plane the two disagree — the f32 tests in effect intersect a slightly different ray, whose
/// crossing of the plane can lie far along the ray from the one the f64 `t` gives. Such a "hit"
/// names a point nowhere near its triangle, which no spatial structure can find in the cells the
/// triangle occupies (the stress suite's grazing rays had one). Every accepted hit point is
/// therefore within `HIT_SLACK·max|vᵢ − o|∞` (a few ulps of the kernel's own coordinates) of its
/// triangle — the bound the traversals' spatial slack is built on. Ordinary hits pass: the f32
/// edge tests err by about an ulp of `|vᵢ − o|`, and rounding `t` to f32 moves the point by half an
/// ulp of `|p − o|` along the ray. The test is in f64 on the accepted hit only: the edge functions
/// `((vⱼ − vᵢ) × (p − vᵢ))·n` say which edges p lies outside of, and the distance to the nearest
/// such edge segment (squared) is compared with the tolerance.
///
/// The interval is tested twice, before the proximity test: the unrounded f64 distance against the
/// ray's own interval `span` (so a hit whose distance lies just outside the ray's interval is not
/// accepted because it rounds onto `t_min` or `t_max`: a secondary ray's self-hit at t = −1e-46
/// would round to −0 ≥ 0), and the rounded `t` against `[t_min, t_max]` (the ray's `t_min` and the
/// closest hit so far, which a traversal passes as it shrinks). The answer for a (ray, triangle)
/// pair therefore still does not depend on the bound a structure passes, except through the
/// rounded comparison brute force makes too. Rounding is monotone and the bounds are f32, so the
/// returned `t` lies in both intervals.
#[inline]
pub fn plane_hit(
    tri: &[Vec3; 3],
    org: Vec3,
    dir: Vec3,
    span: [f32; 2],
    t_min: f32,
    t_max: f32,
) -> Option<f32> {
    let v = tri.map(|x| x.as_dvec3());
    let (o, d) = (org.as_dvec3(), dir.as_dvec3());
    let (t64, n) = plane_t_normal(&v, o, d)?;
    if !(t64 >= span[0] as f64 && t64 <= span[1] as f64) {
        return None;
    }
    let t = t64 as f32;
    if !(t >= t_min && t <= t_max) {
        return None;
    }
    let p = o + d * t as f64;
    // The distance from p to the closed triangle: 0 if p is inside every edge, else the distance
    // to the nearest edge segment it lies outside of (the nearest point of a triangle to an
    // outside point is on such an edge). Distances to the edge *lines* would not do: beyond the
    // acute vertex of a sliver the lines' strips meet far from the triangle.
    let mut best = f64::INFINITY;
    for i in 0..3 {
        let (a, b) = (v[i], v[(i + 1) % 3]);
        let e = b - a;
        if e.cross(p - a).dot(n) < 0.0 {
            let ee = e.length_squared();
            let k = if ee > 0.0 {
                ((p - a).dot(e) / ee).clamp(0.0, 1.0)
            } else {
                0.0
            };
            best = best.min((p - (a + e * k)).length_squared());
        }
    }
    if best.is_finite() {
        // Outside some edge (rare: near-edge and grazing hits): compare with the tolerance.
        let reach = v
            .iter()
            .map(|x| (*x - o).abs().max_element())
            .fold(0.0, f64::max);
        let tol = HIT_SLACK * reach;
        if best > tol * tol {
            return None;
        }
    }
    Some(t)
}

/// Woop, Benthin & Wald 2013, "Watertight ray/triangle intersection": no ray passes between two
/// triangles sharing an edge; edge functions that are exactly zero are recomputed in f64.
#[derive(Clone, Copy, Debug, Default)]
pub struct Watertight;

/// Per-ray data of [`Watertight`]: the axis permutation and shear.
#[derive(Clone, Copy, Debug)]
pub struct WtPre {
    org: Vec3,
    dir: Vec3,
    /// The ray's own interval, which the f64 distance is tested against ([`plane_hit`]).
    span: [f32; 2],
    /// The permutation: `k[0]`, `k[1]` the sheared axes, `k[2]` the dominant one.
    k: [usize; 3],
    /// The origin's coordinates in permuted order.
    o: [f32; 3],
    sx: f32,
    sy: f32,
}

impl WtPre {
    /// The sheared 2-D coordinates of vertex `v` relative to the origin:
    /// `(v[kx] − o[kx]) − sx·(v[kz] − o[kz])` and likewise for `ky` — the first stage of the test,
    /// the same operations lane by lane in [`Watertight`]'s 4-wide version.
    #[inline(always)]
    fn shear(&self, v: Vec3) -> (f32, f32) {
        let v = v.to_array();
        let [kx, ky, kz] = self.k.map(|k| k.min(2));
        let z = v[kz] - self.o[2];
        (
            (v[kx] - self.o[0]) - self.sx * z,
            (v[ky] - self.o[1]) - self.sy * z,
        )
    }
}

/// The edge functions from the sheared coordinates, recomputed in f64 when one is exactly zero.
#[inline(always)]
fn wt_edges(a: (f32, f32), b: (f32, f32), c: (f32, f32)) -> [f32; 3] {
    let ((ax, ay), (bx, by), (cx, cy)) = (a, b, c);
    let u = cx * by - cy * bx;
    let v = ax * cy - ay * cx;
    let w = bx * ay - by * ax;
    if u == 0.0 || v == 0.0 || w == 0.0 {
        wt_edges_f64(a, b, c)
    } else {
        [u, v, w]
    }
}

/// The f64 recomputation of [`wt_edges`] (rare: an edge function exactly zero in f32).
#[cold]
#[inline(never)]
fn wt_edges_f64(a: (f32, f32), b: (f32, f32), c: (f32, f32)) -> [f32; 3] {
    let (ax, ay, bx, by, cx, cy) = (
        a.0 as f64, a.1 as f64, b.0 as f64, b.1 as f64, c.0 as f64, c.1 as f64,
    );
    [
        (cx * by - cy * bx) as f32,
        (ax * cy - ay * cx) as f32,
        (bx * ay - by * ax) as f32,
    ]
}

/// Whether the edge functions reject: mixed signs, or a zero or non-finite determinant.
#[inline(always)]
fn wt_rejects([u, v, w]: [f32; 3]) -> bool {
    let det = u + v + w;
    ((u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0))
        || det == 0.0
        || !det.is_finite()
}

/// The distance and barycentrics of a triangle whose edge functions passed ([`wt_rejects`]).
#[inline(always)]
fn wt_finish(
    p: &WtPre,
    tri: &[Vec3; 3],
    [u, v, w]: [f32; 3],
    t_min: f32,
    t_max: f32,
) -> Option<(f32, f32, f32)> {
    // The edge tests are what makes the kernel watertight. The distance is taken from
    // the plane equation t = n·(v0 − o) / n·d rather than from the sheared z coordinates
    // (T / det of the paper): for long slivers seen at an angle far from the origin, the sheared
    // sum cancels catastrophically (0.6 % error seen on the conference scene). The plane
    // equation is evaluated in f64 ([`plane_t`]): in f32 the normal of a thin sliver is only
    // good to ~ε/sin θ and put hits behind the origin at t > 0 (issue #7's sliver soup).
    let t = plane_hit(tri, p.org, p.dir, p.span, t_min, t_max)?;
    let rcp = 1.0 / (u + v + w);
    Some((t, v * rcp, w * rcp))
}

impl Kernel for Watertight {
    const NAME: &'static str = "watertight";
    type Pre = WtPre;

    #[inline]
    fn prepare(ray: &Ray) -> WtPre {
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
        WtPre {
            org: ray.org,
            dir: ray.dir,
            span: [ray.t_min, ray.t_max],
            k: [kx, ky, kz],
            o: [ray.org[kx], ray.org[ky], ray.org[kz]],
            sx: d[kx] / d[kz],
            sy: d[ky] / d[kz],
        }
    }

    #[inline(always)]
    fn intersect(p: &WtPre, tri: &[Vec3; 3], t_min: f32, t_max: f32) -> Option<(f32, f32, f32)> {
        let e = wt_edges(p.shear(tri[0]), p.shear(tri[1]), p.shear(tri[2]));
        if wt_rejects(e) {
            return None;
        }
        wt_finish(p, tri, e, t_min, t_max)
    }

    /// The edge functions of each lane.
    type Lanes = [[f32; 4]; 3];

    #[inline(always)]
    fn edges4(p: &WtPre, pack: &Tri4, valid: u32) -> (u32, [[f32; 4]; 3]) {
        let (sx, sy) = (Vec4::splat(p.sx), Vec4::splat(p.sy));
        let o = p.o.map(Vec4::splat);
        let [kx, ky, kz] = p.k.map(|k| k.min(2));
        // The scalar test's shear, lane by lane: (v[kx] − o[kx]) − sx·(v[kz] − o[kz]).
        let shear = |j: usize| {
            let v = &pack.v[j];
            let z = v[kz] - o[2];
            ((v[kx] - o[0]) - sx * z, (v[ky] - o[1]) - sy * z)
        };
        let ((ax, ay), (bx, by), (cx, cy)) = (shear(0), shear(1), shear(2));
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        let zero = Vec4::ZERO;
        let any_zero = (u.cmpeq(zero) | v.cmpeq(zero) | w.cmpeq(zero)).bitmask() & valid;
        if any_zero != 0 {
            // As the scalar test: those lanes' edge functions again in f64.
            let (mut ua, mut va, mut wa) = (u.to_array(), v.to_array(), w.to_array());
            let (axa, aya, bxa, bya, cxa, cya) = (
                ax.to_array(),
                ay.to_array(),
                bx.to_array(),
                by.to_array(),
                cx.to_array(),
                cy.to_array(),
            );
            for l in lanes(any_zero) {
                [ua[l], va[l], wa[l]] =
                    wt_edges_f64((axa[l], aya[l]), (bxa[l], bya[l]), (cxa[l], cya[l]));
            }
            (u, v, w) = (Vec4::from(ua), Vec4::from(va), Vec4::from(wa));
        }
        let neg = u.cmplt(zero) | v.cmplt(zero) | w.cmplt(zero);
        let pos = u.cmpgt(zero) | v.cmpgt(zero) | w.cmpgt(zero);
        let det = u + v + w;
        // `det.abs() < inf` is false for ±inf and NaN: the scalar `!det.is_finite()`.
        let ok = det.cmpne(zero) & det.abs().cmplt(Vec4::INFINITY);
        let pass = ok.bitmask() & !(neg & pos).bitmask() & valid;
        (pass, [u.to_array(), v.to_array(), w.to_array()])
    }

    #[inline(always)]
    fn finish(
        p: &WtPre,
        tri: &[Vec3; 3],
        e: &[[f32; 4]; 3],
        lane: usize,
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, f32, f32)> {
        let l = lane & 3;
        wt_finish(p, tri, [e[0][l], e[1][l], e[2][l]], t_min, t_max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> [Vec3; 3] {
        [
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(0.0, 1.0, 1.0),
        ]
    }

    fn both(ray: &Ray, t: &[Vec3; 3]) -> [Option<(f32, f32, f32)>; 2] {
        [
            MollerTrumbore::intersect(&MollerTrumbore::prepare(ray), t, ray.t_min, ray.t_max),
            Watertight::intersect(&Watertight::prepare(ray), t, ray.t_min, ray.t_max),
        ]
    }

    #[test]
    fn hit_with_barycentrics() {
        let r = Ray::new(Vec3::new(0.25, 0.5, 0.0), Vec3::Z, 0.0, f32::INFINITY);
        for h in both(&r, &tri()) {
            let (t, u, v) = h.expect("hit");
            assert!((t - 1.0).abs() < 1e-6);
            assert!((u - 0.25).abs() < 1e-6 && (v - 0.5).abs() < 1e-6, "{u} {v}");
        }
    }

    #[test]
    fn two_sided_and_interval() {
        let r = Ray::new(Vec3::new(0.25, 0.25, 2.0), -Vec3::Z, 0.0, f32::INFINITY);
        assert!(both(&r, &tri()).iter().all(|h| h.is_some()));
        let short = Ray { t_max: 0.5, ..r };
        assert!(both(&short, &tri()).iter().all(|h| h.is_none()));
        let late = Ray { t_min: 1.5, ..r };
        assert!(both(&late, &tri()).iter().all(|h| h.is_none()));
        let exact = Ray { t_max: 1.0, ..r };
        assert!(
            both(&exact, &tri()).iter().all(|h| h.is_some()),
            "t_max is inclusive"
        );
    }

    #[test]
    fn miss_outside_and_degenerate() {
        let r = Ray::new(Vec3::new(0.75, 0.75, 0.0), Vec3::Z, 0.0, f32::INFINITY);
        assert!(both(&r, &tri()).iter().all(|h| h.is_none()));
        let deg = [Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        let r = Ray::new(Vec3::new(0.5, 0.0, -1.0), Vec3::Z, 0.0, f32::INFINITY);
        assert!(both(&r, &deg).iter().all(|h| h.is_none()));
    }

    #[test]
    fn watertight_shared_edge_hits_exactly_one_or_both() {
        // Two triangles sharing the diagonal of a unit square; rays exactly on the diagonal.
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
        for i in 1..100 {
            let s = i as f32 / 100.0;
            let r = Ray::new(
                Vec3::new(s, s, 0.0),
                Vec3::new(1e-3, -2e-3, 1.0),
                0.0,
                f32::INFINITY,
            );
            let pre = Watertight::prepare(&r);
            let n = q
                .iter()
                .filter(|t| Watertight::intersect(&pre, t, 0.0, f32::INFINITY).is_some())
                .count();
            assert!(n >= 1, "ray {i} leaked through the shared edge");
        }
    }

    #[test]
    fn sliver_far_from_origin_has_accurate_t() {
        // Triangle 325 of conference.obj and ray 11673 of the diffuse set (seed 1): a 1600-unit
        // sliver in the plane y = 22.8178, hit at t ≈ 1.0185 from an origin at x ≈ 1653. The
        // sheared-z distance of the paper gave 1.0126 (0.6 % off).
        let tri = [
            Vec3::new(1653.25, 22.8178, -1013.1),
            Vec3::new(1650.24, 22.8178, -1013.1),
            Vec3::new(1653.25, 22.8178, 592.148),
        ];
        let h = |b: u32| f32::from_bits(b);
        let r = Ray::new(
            Vec3::new(h(0x44cea6f0), h(0x41ba2008), h(0xc3af1d7b)),
            Vec3::new(h(0xbf08c657), h(0xbee11e9b), h(0x3f38d249)),
            0.0,
            f32::INFINITY,
        );
        let exact = (22.8178f64 as f32 as f64 - r.org.y as f64) / r.dir.y as f64;
        let (t, _, _) =
            Watertight::intersect(&Watertight::prepare(&r), &tri, 0.0, f32::INFINITY).expect("hit");
        assert!(
            ((t as f64 - exact) / exact).abs() < 1e-6,
            "t = {t}, exact {exact}"
        );
    }

    #[test]
    fn sliver_behind_the_origin_is_not_hit() {
        // Issue #7: a secondary ray starting on its own 5-unit, 1e-4-wide sliver. The exact
        // intersection of the ray's line with the triangle is at t = -5.38e-4 (behind the origin);
        // the f32 plane equation gave t = +1.069e-4, a self-hit Embree robust does not report.
        let h = |b: u32| f32::from_bits(b);
        let tri = [
            Vec3::new(h(0x410139f5), h(0x3f489818), h(0xc00fee0f)),
            Vec3::new(h(0x40a15ff9), h(0xc04853ef), h(0xc03c425f)),
            Vec3::new(h(0x40a16016), h(0xc04853e4), h(0xc03c4395)),
        ];
        let r = Ray::new(
            Vec3::new(h(0x40d79a3e), h(0xbf716f28), h(0xc0237ef6)),
            Vec3::new(h(0xbf69e555), h(0x3ec4bdf8), h(0xbe07c1f1)),
            0.0,
            f32::INFINITY,
        );
        for hit in both(&r, &tri) {
            assert_eq!(hit, None, "self-hit on the ray's own sliver");
        }
        // The whole line hits it behind the origin, at the exact t to f32 precision.
        let line = Ray { t_min: -1.0, ..r };
        for hit in both(&line, &tri) {
            let (t, _, _) = hit.expect("the line crosses the sliver");
            assert!((t as f64 + 5.38e-4).abs() < 1e-6, "t = {t}");
        }
    }

    #[test]
    fn kernel_names_roundtrip() {
        for k in KernelKind::ALL {
            assert_eq!(KernelKind::parse(k.name()), Some(k));
        }
        assert_eq!(KernelKind::parse("nope"), None);
    }
}
