//! The query: a ray's 5-D point, the descent to its leaf, and the leaf loop in key order with
//! early exit; closest hit and any hit.
//!
//! # The ray's 5-D point
//!
//! - **Face.** The dominant axis `k` is the first axis of largest `|d|` (so `|dx| = |dz|` goes to
//!   x, `|dy| = |dz|` to y: a defined face), its sign the face's sign. Both faces' beams contain
//!   such a ray (its slopes are ±1 on the shared edge of the squares, which are closed), so the
//!   answer cannot depend on the choice.
//! - **Slopes.** `u = d_a / |d_k|`, `v = d_b / |d_k|` in f64 (one rounding, relative error
//!   2⁻⁵³, `|u|, |v| ≤ 1` exactly since the division is monotone): the exact slopes lie within
//!   `eps_d = 2⁻⁴⁵` of the computed ones. A ±0 component gives slope ±0, which lies in both
//!   closed halves at 0.
//! - **Origin.** The ray's interval `[t_min, t_max]`, widened by the margin, is clipped to the
//!   scene box enlarged by half the pad (`clip_box`) with the shared conservative slab test
//!   ([`crate::conservative::clip_slabs`]); a ray that misses it cannot produce a hit (every
//!   triangle, fattened, lies inside), and gets none. Otherwise the point is taken at
//!   `t_s = tn − margin(tn)` (f32), before every parameter at which the ray can reach a
//!   triangle: `p = o + t_s·d` in f64, where `t_s·d` is exact (24 × 24 bits) and the sum rounds
//!   once, so `p` is within `2⁻⁵³·|p|` of the exact point of the ray at `t_s`. Rays starting
//!   inside or outside the scene box take the same path (the point is then a little behind the
//!   origin, or on the ray just before the box). If `p` falls outside the root's origin box (the
//!   scene box enlarged by the pad, 1/64 of its extent: an origin so far away that the margin
//!   before the entry exceeds half the pad, beyond about 10⁴ scene sizes), the ray is answered
//!   from the root of its face, which holds every triangle.
//!
//! # Exactness against brute force
//!
//! Let the kernel compute a hit on triangle T at `t_c`, with exact parameter `t*` of the exact
//! point it stands for (`|t_c − t*| ≤ slack`, the kd-tree's premise; the point lies within `fat`
//! of T, the premise of the fat cells of the grids and the octree). The shifted ray starting at
//! `P* = o + t_s·d` (exact) moved by the offset between its point at `t*` and T reaches T at
//! `h = t* − t_s ≥ 0`; its origin is within `2⁻⁵³·|p| + fat ≤ eps_o` of `p` and its slopes
//! within `eps_d` of `(u, v)`. The descent keeps `p`, `u`, `v` inside every cell it enters
//! (closed halves at the f64 mid-points the cells were split at), so that shifted ray is a ray
//! of the beam of every fattened cell on the path, and by the tests' conservativeness
//! ([`super::beam`]) T is a candidate of the leaf (a child keeps every candidate of its parent
//! that the test cannot separate; the roots hold all). Every candidate of the leaf is tested
//! with the ray's own interval `[t_min, best]` and brute force's tie rule (equal `t`, lower id).
//!
//! **Early exit.** Candidates are sorted by key = least `w = s·x_k` of their vertices. The ray
//! reaches `w` at `t = (w − w_o)/|d_k|`; the exact point of a hit on T lies at `w ≥ key − fat`,
//! so `t* ≥ (key − fat − w_o)/|d_k|`. The computed `t_key = (key − w_o)·(1/|d_k|)` has relative
//! error γ(3), so `t_c ≥ t* − slack ≥ t_key − κ·|t_key| − slack − fat/|d_k|`; the loop stops at
//! the first candidate with `t_key − margin(t_key) − 2·fat·(1/|d_k|) > best` (`best` = `t_max`
//! before the first hit), where no later candidate (larger key) can reach or tie the best hit.
//! Any-hit stops the same way against `t_max`. NaN or infinite keys never stop the loop.
//!
//! The bounds are for the watertight kernel; Möller–Trumbore's `t` error grows for grazing rays
//! and is only covered in practice, as for every other structure.

use super::beam::Face;
use super::node::Node;
use super::Ray5d;
use crate::accel::Counters;
use crate::conservative::{clip_slabs, margin, ray_slack};
use crate::geom::{Hit, Ray};
use crate::kernel::Kernel;
use crate::traversal::Best;

/// Per-ray data of the leaf loop.
struct Ctx<P> {
    pre: P,
    /// `s·o_k`: the origin's local `w`.
    w_o: f32,
    /// `1/|d_k|`.
    inv: f32,
    /// `2·fat/|d_k|`.
    fat_t: f32,
    slack: f32,
    t_min: f32,
    t_max: f32,
}

impl<K: Kernel> Ray5d<K> {
    /// The ray's leaf (descending, and splitting lazily, from its face's root) and the leaf
    /// loop's data; `None` when the ray cannot hit anything.
    #[inline(always)]
    fn locate<C: Counters>(&self, ray: &Ray, cnt: &mut C) -> Option<(&Node, Ctx<K::Pre>)> {
        let d = ray.dir;
        let ad = d.abs();
        let k = if ad.x >= ad.y && ad.x >= ad.z {
            0
        } else if ad.y >= ad.z {
            1
        } else {
            2
        };
        let neg = d[k] < 0.0;
        let face_i = 2 * k + neg as usize;
        let face = Face::from_index(face_i);
        let slack = ray_slack(ray, &self.clip_box);
        let lo = ray.t_min - margin(ray.t_min, slack);
        let hi = ray.t_max + margin(ray.t_max, slack);
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return None;
        }
        let org = ray.org.to_array();
        let inv3 = d.recip().to_array();
        let (tn, _) = clip_slabs(
            &org,
            &inv3,
            &self.clip_box.min.to_array(),
            &self.clip_box.max.to_array(),
            lo,
            hi,
            slack,
        )?;
        let t_s = tn - margin(tn, slack);
        let ts = t_s as f64;
        let p = [
            org[0] as f64 + ts * d.x as f64,
            org[1] as f64 + ts * d.y as f64,
            org[2] as f64 + ts * d.z as f64,
        ];
        let dk = ad[k];
        let inside = (0..3).all(|i| self.origin_lo[i] <= p[i] && p[i] <= self.origin_hi[i]);
        let mut n = &self.roots[face_i];
        if inside {
            let u = d[face.a()] as f64 / dk as f64;
            let v = d[face.b()] as f64 / dk as f64;
            while self.splittable(n) {
                cnt.node();
                match self.child(face_i, n, n.slot(&p, u, v), true) {
                    Some(c) => n = c,
                    None => break,
                }
            }
        }
        cnt.leaf();
        let inv = 1.0 / dk;
        let ctx = Ctx {
            pre: K::prepare(ray),
            w_o: if neg { -ray.org[k] } else { ray.org[k] },
            inv,
            fat_t: 2.0 * self.fat * inv,
            slack,
            t_min: ray.t_min,
            t_max: ray.t_max,
        };
        Some((n, ctx))
    }

    /// Whether the candidate with key `key` and every later one cannot reach or tie `limit`.
    #[inline(always)]
    fn past(c: &Ctx<K::Pre>, key: f32, limit: f32) -> bool {
        let t_key = (key - c.w_o) * c.inv;
        t_key - margin(t_key, c.slack) - c.fat_t > limit
    }

    /// Closest hit.
    pub(crate) fn closest<C: Counters>(&self, ray: &Ray, cnt: &mut C) -> Option<Hit> {
        let (n, c) = self.locate(ray, cnt)?;
        let mut best = Best::none(c.t_max);
        for cand in n.cands.iter() {
            if Self::past(&c, cand.key, best.t) {
                break;
            }
            cnt.prim();
            let tri = &self.soup[cand.id as usize];
            if let Some((t, u, v)) = K::intersect(&c.pre, tri, c.t_min, best.t) {
                if t < best.t || cand.id < best.prim {
                    best = Best {
                        t,
                        prim: cand.id,
                        u,
                        v,
                    };
                }
            }
        }
        best.hit()
    }

    /// Any hit.
    pub(crate) fn any<C: Counters>(&self, ray: &Ray, cnt: &mut C) -> bool {
        let Some((n, c)) = self.locate(ray, cnt) else {
            return false;
        };
        for cand in n.cands.iter() {
            if Self::past(&c, cand.key, c.t_max) {
                return false;
            }
            cnt.prim();
            let tri = &self.soup[cand.id as usize];
            if K::intersect(&c.pre, tri, c.t_min, c.t_max).is_some() {
                return true;
            }
        }
        false
    }
}
