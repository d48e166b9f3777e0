//! Faces of the direction cube, 5-D cells, and the two conservative beam/triangle tests.
//!
//! A cell of face `(k, s)` (dominant axis `k`, sign `s`) is an origin box `O` (world
//! coordinates) times a square `[u0,u1] × [v0,v1]` of direction slopes. In the face's local frame
//! `(w, a, b) = (s·x_k, x_a, x_b)` (with `a = k+1`, `b = k+2` mod 3) a direction of the cell is
//! `(1, u, v)`, and the cell's **beam** is `O ⊕ C = { p + h·(1, u, v) : p ∈ O, (u, v) in the
//! square, h ≥ 0 }`, the Minkowski sum of a box and a convex cone: a convex, unbounded
//! polyhedron. A ray belongs to the cell when its origin lies in `O` and its slopes in the square;
//! every point it reaches at `t ≥ 0` then lies in the beam.
//!
//! Both tests below are *conservative*: they answer "separate" only when no point of the
//! triangle lies in the beam (of the fattened cell, see `super` for the fattening):
//!
//! - [`slab_box`] bounds the beam's part inside the triangle's slab `w ∈ [tw0, tw1]`: there
//!   `h ∈ [max(0, tw0 − ow1), tw1 − ow0]`, and since `h ≥ 0` the products `h·u` over the cell lie
//!   between `min(h0·u0, h1·u0)` and `max(h0·u1, h1·u1)`, so the part lies in the box
//!   `w ∈ [max(tw0, ow0), tw1]`, `a ∈ [oa0 + min(h0u0, h1u0), oa1 + max(h0u1, h1u1)]` (b alike).
//!   A triangle outside that box, or not touching it (the box/triangle separating-axis test of
//!   [`crate::conservative`], here in f64: [`tri_overlaps_box_f64`]), misses the beam.
//! - [`sat_separates`] is the separating-axis test of the triangle against the polyhedron itself.
//!   An axis `n` separates when the triangle's projection interval misses the beam's, whose upper
//!   end is `h_O(n)` (the box's support) if no cone direction has `n·(1,u,v) > 0`, else `+∞` (and
//!   alike for the lower end). Any separating axis proves the two sets disjoint, whichever axes
//!   are tried; the ones tried are those of the convex-polytope SAT: the triangle's normal, the
//!   cone's four facet normals, the box axes × the cone's corner directions (the faces of the
//!   Minkowski sum), and the triangle's edges × the box axes and × the corner directions (edge
//!   pairs), 38 in all.
//!
//! Rounding: everything is evaluated in f64 on f32 data (exact) and f64 cell bounds, relative to
//! the cell's centre; each projection is compared with a slack of `1e-12·|n|₁·M` (M the largest
//! magnitude involved), orders of magnitude above the f64 error (2⁻⁵⁰ relative). The sign test
//! of a cone direction (`n·c > 0`) is taken as positive above `1e-12·|n|₁`; a direction counted
//! as non-increasing that in truth increases by less than that moves the beam by at most
//! `2·M·1e-12·|n|₁` within the scene (h ≤ 2M there), which is added to the slack.

use glam::{DVec3, Vec3};

/// A face of the direction cube: dominant axis `k`, negative sign `neg`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Face {
    /// Dominant axis.
    pub(crate) k: usize,
    /// Whether the dominant component is negative.
    pub(crate) neg: bool,
}

impl Face {
    /// Face number `0..6` (`2k + neg`).
    pub(crate) fn from_index(f: usize) -> Face {
        Face {
            k: f / 2,
            neg: f % 2 == 1,
        }
    }

    /// The first slope axis.
    #[inline(always)]
    pub(crate) fn a(self) -> usize {
        (self.k + 1) % 3
    }

    /// The second slope axis.
    #[inline(always)]
    pub(crate) fn b(self) -> usize {
        (self.k + 2) % 3
    }

    /// The sign `s` of the dominant axis as ±1.
    #[inline(always)]
    pub(crate) fn sign(self) -> f64 {
        if self.neg {
            -1.0
        } else {
            1.0
        }
    }

    /// A world point in the local frame `(w, a, b)`.
    #[inline(always)]
    pub(crate) fn local(self, x: [f64; 3]) -> [f64; 3] {
        [self.sign() * x[self.k], x[self.a()], x[self.b()]]
    }

    /// A world range `[lo, hi]` on the dominant axis as the local `w` range.
    #[inline(always)]
    pub(crate) fn w_range(self, lo: f64, hi: f64) -> (f64, f64) {
        if self.neg {
            (-hi, -lo)
        } else {
            (lo, hi)
        }
    }
}

/// A 5-D cell: dimensions 0..3 the origin box (world x, y, z), 3 and 4 the slopes `u`, `v`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Cell {
    /// Lower bounds.
    pub(crate) lo: [f64; 5],
    /// Upper bounds.
    pub(crate) hi: [f64; 5],
}

impl Cell {
    /// The mid-points the cell splits at.
    #[inline(always)]
    pub(crate) fn mid(&self) -> [f64; 5] {
        std::array::from_fn(|i| 0.5 * (self.lo[i] + self.hi[i]))
    }

    /// Child `slot` (bit `i` set: upper half in dimension `i`).
    pub(crate) fn child(&self, slot: usize) -> Cell {
        let m = self.mid();
        let mut c = *self;
        for (i, &mid) in m.iter().enumerate() {
            if slot >> i & 1 != 0 {
                c.lo[i] = mid;
            } else {
                c.hi[i] = mid;
            }
        }
        c
    }
}

/// A cell of one face in the face's local frame, fattened: origin ranges by `eps_o`, slopes by
/// `eps_d`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LocalCell {
    /// Origin box in `(w, a, b)`.
    pub(crate) o_lo: [f64; 3],
    /// Origin box in `(w, a, b)`.
    pub(crate) o_hi: [f64; 3],
    /// Slope ranges `[u0, v0]`.
    pub(crate) d_lo: [f64; 2],
    /// Slope ranges `[u1, v1]`.
    pub(crate) d_hi: [f64; 2],
}

impl LocalCell {
    /// `cell` of `face` in local coordinates, fattened.
    pub(crate) fn new(face: Face, cell: &Cell, eps_o: f64, eps_d: f64) -> LocalCell {
        let (w0, w1) = face.w_range(cell.lo[face.k], cell.hi[face.k]);
        let (a, b) = (face.a(), face.b());
        LocalCell {
            o_lo: [w0 - eps_o, cell.lo[a] - eps_o, cell.lo[b] - eps_o],
            o_hi: [w1 + eps_o, cell.hi[a] + eps_o, cell.hi[b] + eps_o],
            d_lo: [cell.lo[3] - eps_d, cell.lo[4] - eps_d],
            d_hi: [cell.hi[3] + eps_d, cell.hi[4] + eps_d],
        }
    }
}

/// A triangle in a face's local frame with its bounds.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LocalTri {
    /// Vertices `(w, a, b)`.
    pub(crate) v: [DVec3; 3],
    /// Bounds.
    pub(crate) lo: DVec3,
    /// Bounds.
    pub(crate) hi: DVec3,
}

impl LocalTri {
    /// Triangle `tri` in the local frame of `face`.
    pub(crate) fn new(face: Face, tri: &[Vec3; 3]) -> LocalTri {
        let v = tri.map(|p| DVec3::from_array(face.local(p.as_dvec3().to_array())));
        LocalTri {
            v,
            lo: v[0].min(v[1]).min(v[2]),
            hi: v[0].max(v[1]).max(v[2]),
        }
    }
}

/// The beam's bounding box over the triangle's slab, in local coordinates (see the module docs),
/// or `None` when the beam ends below the slab.
#[inline(always)]
fn slab_range(t: &LocalTri, ow0: f64, ow1: f64, sl: f64) -> Option<(f64, f64)> {
    let h1 = t.hi.x - ow0;
    if h1 < -sl {
        return None;
    }
    Some(((t.lo.x - ow1).max(0.0), h1.max(0.0)))
}

/// The interval of `o + h·s` over `o ∈ [o0, o1]`, `h ∈ [h0, h1]` (h ≥ 0), `s ∈ [s0, s1]`.
#[inline(always)]
fn sweep(o0: f64, o1: f64, h0: f64, h1: f64, s0: f64, s1: f64) -> (f64, f64) {
    (o0 + (h0 * s0).min(h1 * s0), o1 + (h0 * s1).max(h1 * s1))
}

/// The bounding box of the beam of `c` over the triangle's slab (local coordinates), if it meets
/// the triangle's bounds (the first stage of both tests; the box is the `box` test's second-stage
/// box), else `None`; `sl` is the absolute rounding slack.
#[inline(always)]
pub(crate) fn slab_box(t: &LocalTri, c: &LocalCell, sl: f64) -> Option<(DVec3, DVec3)> {
    let (h0, h1) = slab_range(t, c.o_lo[0], c.o_hi[0], sl)?;
    let (alo, ahi) = sweep(c.o_lo[1], c.o_hi[1], h0, h1, c.d_lo[0], c.d_hi[0]);
    if t.hi.y < alo - sl || t.lo.y > ahi + sl {
        return None;
    }
    let (blo, bhi) = sweep(c.o_lo[2], c.o_hi[2], h0, h1, c.d_lo[1], c.d_hi[1]);
    if t.hi.z < blo - sl || t.lo.z > bhi + sl {
        return None;
    }
    Some((
        DVec3::new(t.lo.x.max(c.o_lo[0]), alo, blo),
        DVec3::new(t.hi.x.max(c.o_lo[0]), ahi, bhi),
    ))
}

#[cfg(test)]
fn box_mask(t: &LocalTri, kids: &[LocalCell; 32], sl: f64) -> u32 {
    (0..32).fold(0, |m, s| {
        m | (slab_box(t, &kids[s], sl).is_some() as u32) << s
    })
}

pub(crate) use crate::conservative::tri_overlaps_box_f64;

/// One separating axis of the `sat` test with the triangle's projection on it.
#[derive(Clone, Copy, Debug, Default)]
struct Axis {
    n: DVec3,
    /// `|n|₁`.
    n1: f64,
    /// The triangle's projection interval.
    tmin: f64,
    tmax: f64,
    /// Whether no cone direction increases (resp. decreases) `n·x`: the beam's upper (lower)
    /// end along `n` is then finite.
    up_finite: bool,
    down_finite: bool,
}

/// Number of axes of the `sat` test.
const SAT_AXES: usize = 38;

/// The axes of the `sat` test for a triangle (vertices relative to some centre) and a slope
/// square: they depend on the square, not on the origin box, so the 8 children of a cell that
/// share a square share them.
pub(crate) struct SatAxes {
    axes: [Axis; SAT_AXES],
    len: usize,
    /// The largest magnitude among the vertices (relative to the centre).
    mag: f64,
}

impl SatAxes {
    /// The axes for triangle vertices `v` (relative to the centre) and slopes
    /// `[d_lo, d_hi]`.
    pub(crate) fn new(v: &[DVec3; 3], d_lo: [f64; 2], d_hi: [f64; 2]) -> SatAxes {
        let corners = [
            DVec3::new(1.0, d_lo[0], d_lo[1]),
            DVec3::new(1.0, d_hi[0], d_lo[1]),
            DVec3::new(1.0, d_lo[0], d_hi[1]),
            DVec3::new(1.0, d_hi[0], d_hi[1]),
        ];
        let mut s = SatAxes {
            axes: [Axis::default(); SAT_AXES],
            len: 0,
            mag: v.iter().fold(0.0f64, |m, p| m.max(p.abs().max_element())),
        };
        let mut push = |n: DVec3| {
            let n1 = n.x.abs() + n.y.abs() + n.z.abs();
            if n1 == 0.0 || !n1.is_finite() {
                return;
            }
            let tol_c = 1e-12 * n1;
            let mut cmax = f64::NEG_INFINITY;
            let mut cmin = f64::INFINITY;
            for k in &corners {
                let x = n.dot(*k);
                cmax = cmax.max(x);
                cmin = cmin.min(x);
            }
            let (up_finite, down_finite) = (cmax <= tol_c, cmin >= -tol_c);
            if !up_finite && !down_finite {
                return;
            }
            let p0 = v[0].dot(n);
            let p1 = v[1].dot(n);
            let p2 = v[2].dot(n);
            s.axes[s.len] = Axis {
                n,
                n1,
                tmin: p0.min(p1).min(p2),
                tmax: p0.max(p1).max(p2),
                up_finite,
                down_finite,
            };
            s.len += 1;
        };
        let e = [v[1] - v[0], v[2] - v[1], v[0] - v[2]];
        push(e[0].cross(e[1]));
        // The cone's facet normals: a − u0·w, u1·w − a, b − v0·w, v1·w − b.
        push(DVec3::new(-d_lo[0], 1.0, 0.0));
        push(DVec3::new(d_hi[0], -1.0, 0.0));
        push(DVec3::new(-d_lo[1], 0.0, 1.0));
        push(DVec3::new(d_hi[1], 0.0, -1.0));
        let units = [DVec3::X, DVec3::Y, DVec3::Z];
        for u in &units {
            for k in &corners {
                push(u.cross(*k));
            }
        }
        for edge in &e {
            for u in &units {
                push(edge.cross(*u));
            }
            for k in &corners {
                push(edge.cross(*k));
            }
        }
        s
    }

    /// Whether one of the axes separates the triangle from the beam of the origin box
    /// `[o_lo, o_hi]` (relative to the same centre as the vertices) with the axes' square.
    pub(crate) fn separates(&self, o_lo: DVec3, o_hi: DVec3) -> bool {
        let centre = (o_lo + o_hi) * 0.5;
        let half = (o_hi - o_lo) * 0.5;
        let mag = self
            .mag
            .max(o_lo.abs().max_element())
            .max(o_hi.abs().max_element())
            .max(f64::MIN_POSITIVE);
        self.axes[..self.len].iter().any(|a| {
            let c = a.n.dot(centre);
            let r = half.x * a.n.x.abs() + half.y * a.n.y.abs() + half.z * a.n.z.abs();
            // Rounding of the projections, plus the drift of a cone direction counted as
            // non-increasing that increases by less than 1e-12·|n|₁ (h ≤ 2·mag in the scene).
            let slack = 1e-12 * a.n1 * mag * 3.0;
            (a.up_finite && a.tmin > c + r + slack) || (a.down_finite && a.tmax < c - r - slack)
        })
    }
}

/// Whether a separating axis proves the triangle `t` disjoint from the beam of `c` (module docs).
#[cfg(test)]
pub(crate) fn sat_separates(t: &LocalTri, c: &LocalCell) -> bool {
    let lo = DVec3::from_array(c.o_lo);
    let hi = DVec3::from_array(c.o_hi);
    let centre = (lo + hi) * 0.5;
    let v = [t.v[0] - centre, t.v[1] - centre, t.v[2] - centre];
    SatAxes::new(&v, c.d_lo, c.d_hi).separates(lo - centre, hi - centre)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(o_lo: [f64; 3], o_hi: [f64; 3], d_lo: [f64; 2], d_hi: [f64; 2]) -> LocalCell {
        LocalCell {
            o_lo,
            o_hi,
            d_lo,
            d_hi,
        }
    }

    fn tri(v: [[f64; 3]; 3]) -> LocalTri {
        let v = v.map(DVec3::from_array);
        LocalTri {
            v,
            lo: v[0].min(v[1]).min(v[2]),
            hi: v[0].max(v[1]).max(v[2]),
        }
    }

    #[test]
    fn sat_keeps_a_triangle_the_beam_hits_and_drops_one_behind_it() {
        // Origin box around 0, slopes in [0, 0.1]^2: the beam goes up in w.
        let c = cell([-0.1; 3], [0.1; 3], [0.0; 2], [0.1; 2]);
        let ahead = tri([[5.0, -1.0, -1.0], [5.0, 2.0, -1.0], [5.0, -1.0, 2.0]]);
        assert!(!sat_separates(&ahead, &c));
        let behind = tri([[-5.0, -1.0, -1.0], [-5.0, 2.0, -1.0], [-5.0, -1.0, 2.0]]);
        assert!(sat_separates(&behind, &c));
        // Beside the beam: at w = 5 the beam covers a in [-0.1, 0.6].
        let beside = tri([[5.0, 3.0, 0.0], [5.0, 4.0, 0.0], [5.0, 3.0, 1.0]]);
        assert!(sat_separates(&beside, &c));
        // Just inside the beam's edge: a = 0.6 at w = 5 is reached (origin a = 0.1, slope 0.1).
        let edge = tri([[5.0, 0.6, 0.0], [5.0, 4.0, 0.0], [5.0, 3.0, 1.0]]);
        assert!(!sat_separates(&edge, &c));
    }

    /// Whether the ray `o + h·(1, u, v)`, h ≥ 0, hits the triangle (f64 Möller–Trumbore).
    fn ray_hits(o: DVec3, u: f64, v: f64, t: &LocalTri) -> bool {
        let d = DVec3::new(1.0, u, v);
        let e1 = t.v[1] - t.v[0];
        let e2 = t.v[2] - t.v[0];
        let p = d.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-300 {
            return false;
        }
        let s = o - t.v[0];
        let a = s.dot(p) / det;
        let q = s.cross(e1);
        let b = d.dot(q) / det;
        let h = e2.dot(q) / det;
        a >= 0.0 && b >= 0.0 && a + b <= 1.0 && h >= 0.0
    }

    #[test]
    fn both_tests_never_drop_a_triangle_a_sampled_beam_ray_hits_and_sat_is_tighter() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let (mut box_kept, mut sat_kept) = (0, 0);
        for _ in 0..400 {
            let lo: [f64; 3] = std::array::from_fn(|_| rng.gen_range(-1.0..1.0));
            let size = rng.gen_range(0.01..0.5);
            let d0: [f64; 2] = std::array::from_fn(|_| rng.gen_range(-1.0..0.8));
            let dw = rng.gen_range(0.01..0.2);
            let c = cell(lo, lo.map(|x| x + size), d0, d0.map(|x| x + dw));
            let v: [[f64; 3]; 3] =
                std::array::from_fn(|_| std::array::from_fn(|_| rng.gen_range(-3.0..3.0)));
            let t = tri(v);
            let by_box =
                slab_box(&t, &c, 0.0).is_some_and(|(a, b)| tri_overlaps_box_f64(&t.v, a, b));
            let by_sat = by_box && !sat_separates(&t, &c);
            box_kept += by_box as u32;
            sat_kept += by_sat as u32;
            if !by_sat {
                for _ in 0..3000 {
                    let o = DVec3::new(
                        rng.gen_range(c.o_lo[0]..=c.o_hi[0]),
                        rng.gen_range(c.o_lo[1]..=c.o_hi[1]),
                        rng.gen_range(c.o_lo[2]..=c.o_hi[2]),
                    );
                    let u = rng.gen_range(c.d_lo[0]..=c.d_hi[0]);
                    let w = rng.gen_range(c.d_lo[1]..=c.d_hi[1]);
                    assert!(
                        !ray_hits(o, u, w, &t),
                        "dropped a triangle a beam ray hits (box kept: {by_box})"
                    );
                }
            }
        }
        assert!(sat_kept < box_kept, "sat kept {sat_kept}, box {box_kept}");
        assert!(sat_kept > 0);
    }

    #[test]
    fn box_mask_marks_only_children_whose_beam_reaches() {
        // One triangle straight ahead along +w near a = b = 0.
        let t = tri([[3.0, -0.01, -0.01], [3.0, 0.01, -0.01], [3.0, 0.0, 0.01]]);
        let mut kids = [cell([0.0; 3], [0.0; 3], [0.0; 2], [0.0; 2]); 32];
        for (s, k) in kids.iter_mut().enumerate() {
            // Slopes [0,1] or [-1,0] by bit 3 (u) and 4 (v); origin fixed at 0.
            let u = if s >> 3 & 1 != 0 {
                [0.0, 1.0]
            } else {
                [-1.0, 0.0]
            };
            let v = if s >> 4 & 1 != 0 {
                [0.0, 1.0]
            } else {
                [-1.0, 0.0]
            };
            *k = cell([0.0; 3], [0.0; 3], [u[0], v[0]], [u[1], v[1]]);
        }
        assert_eq!(
            box_mask(&t, &kids, 0.0),
            u32::MAX,
            "every quadrant touches the axis"
        );
        let off = tri([[3.0, 1.0, 1.0], [3.0, 1.5, 1.0], [3.0, 1.0, 1.5]]);
        let m = box_mask(&off, &kids, 0.0);
        assert!(m != 0);
        assert!((0..32).all(|s| (m >> s & 1 != 0) == (s >> 3 & 1 != 0 && s >> 4 & 1 != 0)));
    }
}
