//! Shared pieces of the exactness argument every structure makes: the traversal margins and a
//! conservative triangle/box overlap test.
//!
//! # Margins
//!
//! A traversal skips a cell, node or subtree only when the ray's interval misses it by more than
//! `margin(t) = KAPPA·|t| + slack`, with `slack = KAPPA_ABS·L/|d|∞` ([`ray_slack`]; L the largest
//! distance from the origin to the structure's box along an axis). The relative part covers the
//! error of computed plane crossings (γ(3)·|t| ≈ 1.5 ulps, KAPPA ≈ 8 ulps); the absolute part
//! covers the kernel's error in `t` (watertight: γ(7)·max|vertex − origin|/|d|∞ ≤ γ(7)·L/|d|∞), so
//! a primitive whose *computed* `t` beats the current best cannot sit in a skipped cell (both
//! kernels take `t` from the f64 plane equation, [`crate::kernel::plane_t`], whose error is far
//! below that f32 bound except for grazing rays on extreme slivers). The
//! kd-tree's module docs (`structures::kdtree::traverse`) give the argument in full; every other
//! structure reuses these constants rather than inventing looser ones.
//!
//! # Overlap
//!
//! [`tri_overlaps_box`] is the separating-axis test of Akenine-Möller (2001) evaluated in f64 on
//! the f32 input against the box widened by [`OVERLAP_WIDEN`] (relative to the box's size and
//! position). Every f32 is exact in f64 and the 13 axis projections of f32 data have a relative
//! error below 2⁻⁵⁰, far inside the widening, so the test never reports "separate" for a
//! triangle that touches the closed box (false positives only cost a reference). Degenerate
//! triangles (collinear vertices, zero normal) pass the normal axis trivially and are judged by
//! the remaining axes, which is again conservative.

use crate::geom::{Aabb, Ray};
use glam::{DVec3, Vec3};

/// Relative margin κ of early termination, cell-boundary decisions and interval widening (2⁻²⁰,
/// about 8 ulps; computed plane crossings have a relative error of γ(3) ≈ 1.5 ulps).
pub const KAPPA: f32 = 1.0 / 1_048_576.0;

/// Absolute margin factor: the margin includes `KAPPA_ABS·L/|d|∞`, L the largest distance from
/// the origin to the structure's box along an axis (2⁻²¹, above the watertight kernel's
/// worst-case `t` error γ(7)·L/|d|∞ for a vertex at distance L).
pub const KAPPA_ABS: f32 = 1.0 / 2_097_152.0;

/// Relative widening of boxes in [`tri_overlaps_box`] (2⁻³⁰ of the box's size and position).
pub const OVERLAP_WIDEN: f64 = 1.0 / 1_073_741_824.0;

/// L of the margin: the largest distance from the ray's origin to the box `bounds` along an axis.
#[inline]
pub fn ray_reach(ray: &Ray, bounds: &Aabb) -> f32 {
    let o = ray.org;
    (bounds.min - o)
        .abs()
        .max((bounds.max - o).abs())
        .max_element()
}

/// The absolute part of the margin for `ray` over a structure with box `bounds`:
/// `KAPPA_ABS·L/|d|∞` (`+inf` when that is not finite, which makes every decision conservative).
#[inline]
pub fn ray_slack(ray: &Ray, bounds: &Aabb) -> f32 {
    slack_for_reach(ray, ray_reach(ray, bounds))
}

/// [`ray_slack`] from an already computed [`ray_reach`].
#[inline]
pub fn slack_for_reach(ray: &Ray, reach: f32) -> f32 {
    let s = KAPPA_ABS * reach / ray.dir.abs().max_element();
    if s.is_finite() {
        s
    } else {
        f32::INFINITY
    }
}

/// The fat-cell half-width of a structure with root box `root`: κ·max|coordinate| (2⁻²⁰, about 8
/// ulps of the largest coordinate), at least the smallest normal f32. Kernels accept hit points a
/// few ulps outside a triangle (Möller–Trumbore's edge tests; a ray parallel to an axis one ulp
/// outside the box): boxes a traversal tests against triangles' bounds are enlarged by this so
/// such a hit is never culled in space, which margins in `t` cannot cover for a parallel ray.
pub fn fat_width(root: &Aabb) -> f32 {
    let m = root.min.abs().max(root.max.abs()).max_element();
    (KAPPA * m).max(f32::MIN_POSITIVE)
}

/// The margin `KAPPA·|t| + slack` around distance `t`.
#[inline(always)]
pub fn margin(t: f32, slack: f32) -> f32 {
    slack + KAPPA * t.abs()
}

/// Conservative slab test of the closed box `[min, max]` in N dimensions over `[lo, hi]`, for a
/// ray with origin `org` and reciprocal direction `inv`: a box the ray misses by less than the
/// margin `slack + KAPPA·max(|tn|, |tf|)` (in t) counts as hit, with the interval collapsed to its
/// entry. Axes where the origin lies on a slab plane of a ±0 component (`0·inf = NaN`) impose
/// nothing (the ray lies in that plane, inside the closed slab).
#[inline(always)]
pub fn clip_slabs<const N: usize>(
    org: &[f32; N],
    inv: &[f32; N],
    min: &[f32; N],
    max: &[f32; N],
    lo: f32,
    hi: f32,
    slack: f32,
) -> Option<(f32, f32)> {
    let (mut tn, mut tf) = (lo, hi);
    for a in 0..N {
        let t0 = (min[a] - org[a]) * inv[a];
        let t1 = (max[a] - org[a]) * inv[a];
        if t0.is_nan() || t1.is_nan() {
            continue;
        }
        let (n, f) = if t0 > t1 { (t1, t0) } else { (t0, t1) };
        tn = tn.max(n);
        tf = tf.min(f);
    }
    if tn <= tf {
        Some((tn, tf))
    } else if tn <= tf + slack + KAPPA * tn.abs().max(tf.abs()) {
        Some((tn, tn))
    } else {
        None
    }
}

/// Whether triangle `tri` may touch the closed box `b` (conservative: never `false` when it does).
pub fn tri_overlaps_box(tri: &[Vec3; 3], b: &Aabb) -> bool {
    tri_overlaps_box_f64(
        &tri.map(|p| p.as_dvec3()),
        b.min.as_dvec3(),
        b.max.as_dvec3(),
    )
}

/// [`tri_overlaps_box`] for a triangle and a box given in f64 (the 5-D tree's beam boxes): the
/// same widening and slacks, so it is conservative for f32 data and for f64 boxes whose bounds
/// carry a relative error far below [`OVERLAP_WIDEN`].
pub fn tri_overlaps_box_f64(tri: &[DVec3; 3], bmin: DVec3, bmax: DVec3) -> bool {
    let center = (bmin + bmax) * 0.5;
    let scale = (bmax - bmin).max_element().max(center.abs().max_element());
    let half = (bmax - bmin) * 0.5 + DVec3::splat(scale * OVERLAP_WIDEN);
    let v = [tri[0] - center, tri[1] - center, tri[2] - center];
    // Slack for the rounding of each projection: relative to the magnitudes involved.
    let mag = v
        .iter()
        .fold(0.0f64, |m, p| m.max(p.abs().max_element()))
        .max(half.max_element());
    let eps = mag * mag * 1e-14;
    // The three box normals.
    for a in 0..3 {
        let lo = v[0][a].min(v[1][a]).min(v[2][a]);
        let hi = v[0][a].max(v[1][a]).max(v[2][a]);
        if lo > half[a] || hi < -half[a] {
            return false;
        }
    }
    let e = [v[1] - v[0], v[2] - v[1], v[0] - v[2]];
    let test = |axis: DVec3| -> bool {
        if axis == DVec3::ZERO {
            return true;
        }
        let p0 = v[0].dot(axis);
        let p1 = v[1].dot(axis);
        let p2 = v[2].dot(axis);
        let r = half.x * axis.x.abs() + half.y * axis.y.abs() + half.z * axis.z.abs();
        let slack = eps * (1.0 + axis.abs().max_element() / mag.max(f64::MIN_POSITIVE));
        !(p0.min(p1).min(p2) > r + slack || p0.max(p1).max(p2) < -r - slack)
    };
    // The triangle's normal.
    if !test(e[0].cross(e[1])) {
        return false;
    }
    // The nine edge × box-axis cross products.
    for edge in &e {
        for a in 0..3 {
            let mut unit = DVec3::ZERO;
            unit[a] = 1.0;
            if !test(edge.cross(unit)) {
                return false;
            }
        }
    }
    true
}

// ---- quadtree: conservative segment/box overlap in 2-D ----

/// Whether the segment `a → b` may touch the closed 2-D box `[min, max]` (conservative: never
/// `false` when it does). Evaluated in f64 on the f32 input against the box widened by
/// [`OVERLAP_WIDEN`] of its size and position (as [`tri_overlaps_box`]): first the two box axes
/// (the segment's bounds), then the segment's line normal `(−e.y, e.x)` as separating axis with a
/// slack of `1e-14·|n|∞·mag` for the rounding of the projections (mag = the largest coordinate
/// involved, relative to the box centre). Every f32 is exact in f64 and the projections carry a
/// relative error below 2⁻⁵⁰, far inside the widening and the slack. A degenerate segment (a
/// point) is judged by the box axes alone.
pub fn seg_overlaps_box(a: [f32; 2], b: [f32; 2], min: [f32; 2], max: [f32; 2]) -> bool {
    let (bmin, bmax) = (
        [min[0] as f64, min[1] as f64],
        [max[0] as f64, max[1] as f64],
    );
    let c = [(bmin[0] + bmax[0]) * 0.5, (bmin[1] + bmax[1]) * 0.5];
    let scale = (bmax[0] - bmin[0])
        .max(bmax[1] - bmin[1])
        .max(c[0].abs())
        .max(c[1].abs());
    let half = [
        (bmax[0] - bmin[0]) * 0.5 + scale * OVERLAP_WIDEN,
        (bmax[1] - bmin[1]) * 0.5 + scale * OVERLAP_WIDEN,
    ];
    let p = [a[0] as f64 - c[0], a[1] as f64 - c[1]];
    let q = [b[0] as f64 - c[0], b[1] as f64 - c[1]];
    for k in 0..2 {
        if p[k].min(q[k]) > half[k] || p[k].max(q[k]) < -half[k] {
            return false;
        }
    }
    let n = [p[1] - q[1], q[0] - p[0]];
    if n == [0.0, 0.0] {
        return true;
    }
    let mag = p[0]
        .abs()
        .max(p[1].abs())
        .max(q[0].abs())
        .max(q[1].abs())
        .max(half[0])
        .max(half[1]);
    let slack = 1e-14 * n[0].abs().max(n[1].abs()) * mag;
    // The segment projects onto n at a single value d (both endpoints, up to rounding).
    let d = n[0] * p[0] + n[1] * p[1];
    let r = half[0] * n[0].abs() + half[1] * n[1].abs();
    d.abs() <= r + slack
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> Aabb {
        Aabb::new(Vec3::ZERO, Vec3::ONE)
    }

    #[test]
    fn overlap_basic_cases() {
        let b = unit();
        // Inside.
        let t = [
            Vec3::splat(0.2),
            Vec3::new(0.8, 0.2, 0.2),
            Vec3::new(0.2, 0.8, 0.5),
        ];
        assert!(tri_overlaps_box(&t, &b));
        // Far away.
        let far = t.map(|p| p + Vec3::splat(5.0));
        assert!(!tri_overlaps_box(&far, &b));
        // Large triangle cutting through the box with no vertex inside.
        let big = [
            Vec3::new(-10.0, -10.0, 0.5),
            Vec3::new(10.0, -10.0, 0.5),
            Vec3::new(0.0, 10.0, 0.5),
        ];
        assert!(tri_overlaps_box(&big, &b));
        // Box-bounds overlap but the triangle passes by the corner (separated by the normal).
        let corner = [
            Vec3::new(1.5, 0.8, 0.0),
            Vec3::new(0.8, 1.5, 0.0),
            Vec3::new(1.5, 1.5, 3.0),
        ];
        assert!(!tri_overlaps_box(
            &corner,
            &Aabb::new(Vec3::ZERO, Vec3::new(1.0, 1.0, 3.0))
        ));
        // Diagonal triangle whose bounds cover the box's corner region but which misses it
        // (separated only by an edge × axis test).
        let diag = [
            Vec3::new(1.2, -0.5, 0.5),
            Vec3::new(-0.5, 1.2, 0.5),
            Vec3::new(-0.5, 1.2, 0.6),
        ];
        let small = Aabb::new(Vec3::ZERO, Vec3::splat(0.3));
        assert!(!tri_overlaps_box(&diag, &small));
    }

    #[test]
    fn touching_counts_as_overlap() {
        let b = unit();
        // Lying in the face x = 1.
        let face = [
            Vec3::new(1.0, 0.1, 0.1),
            Vec3::new(1.0, 0.9, 0.1),
            Vec3::new(1.0, 0.1, 0.9),
        ];
        assert!(tri_overlaps_box(&face, &b));
        // Touching the corner (1,1,1) with one vertex only.
        let touch = [
            Vec3::ONE,
            Vec3::new(2.0, 1.0, 1.0),
            Vec3::new(1.0, 2.0, 1.0),
        ];
        assert!(tri_overlaps_box(&touch, &b));
        // One ulp away from the face: separate (the widening is far below an f32 ulp, so the
        // test stays tight; the traversal margins cover the neighbour cell instead).
        let x = f32::from_bits(1.0f32.to_bits() + 1);
        let near = face.map(|p| Vec3::new(x, p.y, p.z));
        assert!(!tri_overlaps_box(&near, &b));
    }

    #[test]
    fn degenerate_triangles() {
        let b = unit();
        let line = [Vec3::splat(0.5), Vec3::splat(0.5), Vec3::splat(0.7)];
        assert!(tri_overlaps_box(&line, &b));
        let away = line.map(|p| p + Vec3::splat(3.0));
        assert!(!tri_overlaps_box(&away, &b));
    }

    #[test]
    fn segment_box_overlap() {
        let (lo, hi) = ([0.0, 0.0], [1.0, 1.0]);
        assert!(seg_overlaps_box([0.2, 0.2], [0.4, 0.6], lo, hi));
        assert!(seg_overlaps_box([-1.0, 0.5], [2.0, 0.5], lo, hi));
        // On the boundary, and touching the corner with an endpoint.
        assert!(seg_overlaps_box([1.0, -1.0], [1.0, 2.0], lo, hi));
        assert!(seg_overlaps_box([1.0, 1.0], [2.0, 3.0], lo, hi));
        // Diagonal passing the corner (1, 1) outside: bounds overlap, the normal separates.
        assert!(!seg_overlaps_box([0.5, 1.6], [1.6, 0.5], lo, hi));
        // Through the corner exactly.
        assert!(seg_overlaps_box([0.5, 1.5], [1.5, 0.5], lo, hi));
        // One ulp outside the face: separate.
        let x = f32::from_bits(1.0f32.to_bits() + 1);
        assert!(!seg_overlaps_box([x, 0.2], [x, 0.8], lo, hi));
        // A point.
        assert!(seg_overlaps_box([0.5, 0.5], [0.5, 0.5], lo, hi));
        assert!(!seg_overlaps_box([1.5, 0.5], [1.5, 0.5], lo, hi));
    }
}
