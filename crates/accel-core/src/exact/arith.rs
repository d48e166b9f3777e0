//! The exact ray/triangle test: a floating-point filter in f64 with a proven error bound, and the
//! exact fallback in big integers.
//!
//! Notation: the ray is `o + t·d`, the triangle `(a, b, c)`, and `A = a − o`, `B = b − o`,
//! `C = c − o`. With `[x, y, z] = x·(y × z)`,
//!
//! ```text
//! s0 = [d, B, C]   s1 = [d, C, A]   s2 = [d, A, B]   den = s0 + s1 + s2 = d·((b − a) × (c − a))
//! N  = [A, B, C]   t* = N / den
//! ```
//!
//! `s0, s1, s2` are the signed volumes that say on which side of each edge the ray's line passes
//! (Plücker coordinates); the line meets the closed triangle iff `den ≠ 0` and no two of them have
//! opposite signs, and then `(s0, s1, s2) / den` are the barycentric weights of `a, b, c` at the
//! crossing and `t*` its ray parameter.
//!
//! **Exact path.** Every f32 is `m·2^e` with `|m| < 2^24`, `e ≥ −149`, so `x·2^149` is an integer
//! (at most 277 bits). All of `A, B, C, d` scaled by `2^149` are integers, the volumes are exact
//! big-integer polynomials (scaled by `2^447`, which cancels in `t* = N/den` and in the signs), and
//! `t*` is an exact rational, compared exactly with `t_min`/`t_max` and rounded once, to nearest
//! (ties to even), to f32 by `dashu-ratio`'s correctly rounded conversion.
//!
//! **Filter.** The same expressions in f64. No f64 operation on these inputs overflows or
//! underflows (differences of f32 are below `2^129` and, when not zero, at least `2^−149`; triple
//! products lie in `[2^−447, 2^389]`, inside f64's normal range), so every operation has a relative
//! error of at most `u = 2^−53`. Each of the six elementary terms `dᵢ·Bⱼ·Cₖ` of a volume passes
//! through at most seven rounded operations (two subtractions for `Bⱼ`, `Cₖ`, a product, the
//! difference of the two products, the product with `dᵢ`, two additions), so
//! `|ŝ − s| ≤ γ₇·P` where `P = Σ|dᵢ||Bⱼ||Cₖ|` is the volume's permanent and `γ₇ = 7u/(1 − 7u)`.
//! The permanent computed in f64 (`P̂`, all terms non-negative) is at least `P·(1 − γ₇)`, so
//! `|ŝ − s| ≤ 7.01·u·P̂ < ERR·P̂` with `ERR = 1e−15 ≈ 9u`, which also absorbs the rounding of the
//! product `ERR·P̂` itself. A volume whose `|ŝ|` exceeds its bound has a certain sign; otherwise the
//! test falls back to the exact path. The distance gets an enclosing interval: from the certain
//! same-signed volumes, `|den| ∈ [Σ(|ŝᵢ| − Eᵢ), Σ(|ŝᵢ| + Eᵢ)]`, and `|N| ∈ [|N̂| − E_N, |N̂| + E_N]`,
//! both widened outward by `4u` for the rounding of the sums, and the quotient bounds by `2u`.
//! The interval decides the comparison with `t_min`/`t_max` and the f32 rounding when both ends
//! agree (rounding is monotone, so if both ends round to the same f32 so does `t*`); otherwise
//! the exact path decides.

use crate::geom::Ray;
use dashu_int::IBig;
use dashu_ratio::RBig;
use glam::{DVec3, Vec3};
use std::cmp::Ordering;

/// Relative error bound factor of a volume computed in f64 against its permanent (see the module docs).
pub const ERR: f64 = 1e-15;

/// One unit of f64 rounding, `2^−53`.
const U: f64 = 1.0 / 9_007_199_254_740_992.0;

/// An f32 as an exact integer scaled by `2^149`.
fn scaled(x: f32) -> IBig {
    debug_assert!(x.is_finite());
    if x == 0.0 {
        return IBig::ZERO;
    }
    let bits = x.to_bits();
    let exp = ((bits >> 23) & 0xff) as i32;
    let frac = (bits & 0x7f_ffff) as i64;
    // value = m · 2^(e − 149) with m the integer significand.
    let (m, shift) = if exp == 0 {
        (frac, 0)
    } else {
        (frac | 0x80_0000, (exp - 1) as usize)
    };
    let m = IBig::from(m) << shift;
    if x < 0.0 {
        -m
    } else {
        m
    }
}

type IVec = [IBig; 3];

fn ivec(v: Vec3) -> IVec {
    [scaled(v.x), scaled(v.y), scaled(v.z)]
}

fn isub(a: &IVec, b: &IVec) -> IVec {
    [&a[0] - &b[0], &a[1] - &b[1], &a[2] - &b[2]]
}

/// `x · (y × z)` exactly.
fn itriple(x: &IVec, y: &IVec, z: &IVec) -> IBig {
    let cx = &y[1] * &z[2] - &y[2] * &z[1];
    let cy = &y[2] * &z[0] - &y[0] * &z[2];
    let cz = &y[0] * &z[1] - &y[1] * &z[0];
    &x[0] * cx + &x[1] * cy + &x[2] * cz
}

/// The rational `num / den` (any signs, `den ≠ 0`).
fn ratio(num: IBig, den: IBig) -> RBig {
    RBig::from_parts_signed(num, den)
}

/// A hit of the exact test: the exact distance and the rounded answer.
#[derive(Clone, Debug, PartialEq)]
pub struct ExactHit {
    /// The exact ray parameter `t*` of the crossing.
    pub t_exact: RBig,
    /// `t*` rounded to nearest f32.
    pub t: f32,
    /// Barycentric weight of the second vertex (rounded from the exact ratio, to f32 by way of f64).
    pub u: f32,
    /// Barycentric weight of the third vertex.
    pub v: f32,
}

/// Where the exact `t*` lies relative to an f32 bound: exact comparison of `t* = num/den` with `x`.
fn cmp_t(num: &IBig, den: &IBig, x: f32) -> Ordering {
    if x == f32::INFINITY {
        return Ordering::Less;
    }
    if x == f32::NEG_INFINITY {
        return Ordering::Greater;
    }
    // t* ? x  ⇔  num ? x·den when den > 0 (reversed when den < 0); x·2^149 is an integer, so
    // compare num·2^149 with X·den.
    let lhs = num.clone() << 149usize;
    let rhs = scaled(x) * den;
    let o = lhs.cmp(&rhs);
    if *den < IBig::ZERO {
        o.reverse()
    } else {
        o
    }
}

/// The exact test of one closed triangle against the ray's closed interval `[t_min, t_max]`.
///
/// `None` when the ray's line misses the closed triangle, the triangle is degenerate, the ray is
/// parallel to (or lies in) its plane, the exact `t*` is outside the interval, or `t*` rounds
/// beyond the largest f32. The ray must be well formed (`Ray::is_well_formed`).
pub fn exact_hit(ray: &Ray, tri: &[Vec3; 3]) -> Option<ExactHit> {
    let o = ivec(ray.org);
    let d = ivec(ray.dir);
    let a = isub(&ivec(tri[0]), &o);
    let b = isub(&ivec(tri[1]), &o);
    let c = isub(&ivec(tri[2]), &o);
    let s0 = itriple(&d, &b, &c);
    let s1 = itriple(&d, &c, &a);
    let s2 = itriple(&d, &a, &b);
    let zero = IBig::ZERO;
    let neg = s0 < zero || s1 < zero || s2 < zero;
    let pos = s0 > zero || s1 > zero || s2 > zero;
    if neg && pos {
        return None;
    }
    let den = &s0 + &s1 + &s2;
    if den == zero {
        return None;
    }
    let num = itriple(&a, &b, &c);
    if cmp_t(&num, &den, ray.t_min) == Ordering::Less
        || cmp_t(&num, &den, ray.t_max) == Ordering::Greater
    {
        return None;
    }
    let t_exact = ratio(num, den.clone());
    let t = t_exact.to_f32().value();
    if !t.is_finite() {
        return None;
    }
    let u = ratio(s1, den.clone()).to_f64().value() as f32;
    let v = ratio(s2, den).to_f64().value() as f32;
    Some(ExactHit { t_exact, t, u, v })
}

/// The exact `t*` of the crossing of the ray's whole line with the closed triangle, ignoring the
/// interval (`None` when the line misses it, or is parallel, or the triangle is degenerate).
pub fn exact_line_t(ray: &Ray, tri: &[Vec3; 3]) -> Option<RBig> {
    let line = Ray {
        t_min: f32::NEG_INFINITY,
        t_max: f32::INFINITY,
        ..*ray
    };
    exact_hit(&line, tri).map(|h| h.t_exact)
}

/// The filter's verdict on one (ray, triangle) pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Filtered {
    /// Certainly no hit in the interval.
    Miss,
    /// Certainly a hit, with `t*` inside `[lo, hi]` (reals), `t` the f32 rounding of `t*` when
    /// both ends round alike, and approximate barycentrics.
    Hit {
        /// Lower bound of `t*`.
        lo: f64,
        /// Upper bound of `t*`.
        hi: f64,
        /// The rounded `t*` if certain.
        t: Option<f32>,
        /// Approximate weight of the second vertex.
        u: f32,
        /// Approximate weight of the third vertex.
        v: f32,
    },
    /// The filter cannot decide: use [`exact_hit`].
    Unsure,
}

/// Per-ray f64 data of the filter.
#[derive(Clone, Copy, Debug)]
pub struct RayF64 {
    o: DVec3,
    d: DVec3,
    da: DVec3,
    t_min: f32,
    t_max: f32,
}

impl RayF64 {
    /// Convert a (valid) ray.
    pub fn new(ray: &Ray) -> RayF64 {
        let d = ray.dir.as_dvec3();
        RayF64 {
            o: ray.org.as_dvec3(),
            d,
            da: d.abs(),
            t_min: ray.t_min,
            t_max: ray.t_max,
        }
    }
}

/// `(x · (y × z), Σ|terms|)` in f64.
#[inline]
fn triple_perm(x: DVec3, y: DVec3, z: DVec3, xa: DVec3, ya: DVec3, za: DVec3) -> (f64, f64) {
    let v = x.dot(y.cross(z));
    let p = xa.x * (ya.y * za.z + ya.z * za.y)
        + xa.y * (ya.z * za.x + ya.x * za.z)
        + xa.z * (ya.x * za.y + ya.y * za.x);
    (v, p)
}

/// Run the f64 filter on one triangle.
#[inline]
pub fn filter(r: &RayF64, tri: &[Vec3; 3]) -> Filtered {
    let a = tri[0].as_dvec3() - r.o;
    let b = tri[1].as_dvec3() - r.o;
    let c = tri[2].as_dvec3() - r.o;
    let (aa, ba, ca) = (a.abs(), b.abs(), c.abs());
    let (s0, p0) = triple_perm(r.d, b, c, r.da, ba, ca);
    let (s1, p1) = triple_perm(r.d, c, a, r.da, ca, aa);
    let (s2, p2) = triple_perm(r.d, a, b, r.da, aa, ba);
    let (e0, e1, e2) = (ERR * p0, ERR * p1, ERR * p2);
    let pos = s0 > e0 || s1 > e1 || s2 > e2;
    let neg = s0 < -e0 || s1 < -e1 || s2 < -e2;
    if pos && neg {
        return Filtered::Miss;
    }
    if !(s0.abs() > e0 && s1.abs() > e1 && s2.abs() > e2) {
        // A volume of uncertain sign: on an edge or vertex, or a degenerate or edge-on triangle.
        return Filtered::Unsure;
    }
    // All three certain and of one sign: the line crosses the triangle's interior.
    let den_lo = ((s0.abs() - e0) + (s1.abs() - e1) + (s2.abs() - e2)) * (1.0 - 4.0 * U);
    let den_hi = ((s0.abs() + e0) + (s1.abs() + e1) + (s2.abs() + e2)) * (1.0 + 4.0 * U);
    let (n, pn) = triple_perm(a, b, c, aa, ba, ca);
    let en = ERR * pn;
    let sign = if pos { 1.0 } else { -1.0 };
    let (lo, hi) = if n.abs() > en {
        let n_lo = (n.abs() - en) * (1.0 - 4.0 * U);
        let n_hi = (n.abs() + en) * (1.0 + 4.0 * U);
        let (m_lo, m_hi) = (
            n_lo / den_hi * (1.0 - 2.0 * U),
            n_hi / den_lo * (1.0 + 2.0 * U),
        );
        if (n > 0.0) == (sign > 0.0) {
            (m_lo, m_hi)
        } else {
            (-m_hi, -m_lo)
        }
    } else {
        // |N| ≤ 2·E_N, so |t*| ≤ 2·E_N / |den|.
        let m = en * 2.0 / den_lo * (1.0 + 2.0 * U);
        (-m, m)
    };
    let (tmin, tmax) = (r.t_min as f64, r.t_max as f64);
    if hi < tmin || lo > tmax {
        return Filtered::Miss;
    }
    if !(lo >= tmin && hi <= tmax) {
        return Filtered::Unsure;
    }
    let (tl, th) = (lo as f32, hi as f32);
    let t = (tl == th && tl.is_finite()).then_some(tl);
    let den = s0 + s1 + s2;
    Filtered::Hit {
        lo,
        hi,
        t,
        u: (s1 / den) as f32,
        v: (s2 / den) as f32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rational(x: f32) -> RBig {
        RBig::try_from(x).unwrap()
    }

    #[test]
    fn scaled_integers_are_exact() {
        let two149 = IBig::ONE << 149usize;
        for x in [
            1.0f32,
            -1.5,
            f32::MIN_POSITIVE,
            f32::from_bits(1),
            -f32::from_bits(0x7f_ffff),
            f32::MAX,
            2.7182817e-3,
            -1e-30,
        ] {
            let r = RBig::from_parts_signed(scaled(x), two149.clone());
            assert_eq!(r, rational(x), "{x:e}");
        }
        assert_eq!(scaled(0.0), IBig::ZERO);
        assert_eq!(scaled(-0.0), IBig::ZERO);
    }

    #[test]
    fn exact_t_of_a_simple_hit() {
        let tri = [
            Vec3::new(0.0, 0.0, 3.0),
            Vec3::new(1.0, 0.0, 3.0),
            Vec3::new(0.0, 1.0, 3.0),
        ];
        let r = Ray::new(
            Vec3::new(0.25, 0.5, 0.0),
            Vec3::new(0.0, 0.0, 3.0),
            0.0,
            f32::INFINITY,
        );
        let h = exact_hit(&r, &tri).unwrap();
        assert_eq!(h.t_exact, rational(1.0));
        assert_eq!((h.t, h.u, h.v), (1.0, 0.25, 0.5));
        // t = 1/3 is not an f32: correctly rounded.
        let r3 = Ray::new(r.org, Vec3::new(0.0, 0.0, 9.0), 0.0, f32::INFINITY);
        let h = exact_hit(&r3, &tri).unwrap();
        assert_eq!(h.t_exact, RBig::from_parts(1.into(), 3u8.into()));
        assert_eq!(h.t, 1.0f32 / 3.0);
    }
}
