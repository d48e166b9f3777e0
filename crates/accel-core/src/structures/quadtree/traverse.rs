//! Quadtree traversal: front-to-back with early termination (closest hit) and first-hit (any hit),
//! one explicit stack, no allocation per ray.
//!
//! # Rays
//!
//! The tree partitions the xy plane; a 3-D ray is traversed by its xy projection with its own
//! parameter `t` (`o.xy + t·d.xy`), and segments are tested with the wall kernel
//! [`crate::planar::intersect_segment`], which accepts a hit only where the ray's height `z(t)` lies
//! within the wall. So a ray out of the plane is answered exactly as the 2-D brute force answers
//! it (and as the extruded scene's walls: a correct 3-D structure for the extrusion); a ray with
//! `d.x = d.y = 0` can hit no wall (the kernel's denominator is 0) and returns at once.
//!
//! # Exactness against the 2-D brute force (same kernel)
//!
//! The kd-tree's argument ([`crate::structures::kdtree::traverse`]) carried over to 2-D:
//!
//! - Every segment test uses the ray's whole interval `[t_min, best]`, and a hit replaces the best
//!   one on smaller `t` or equal `t` with a lower triangle id, the brute force's rule; the kernel's
//!   answer for a (ray, segment) pair does not depend on the interval. So the result is brute
//!   force's as long as every segment that could win is tested.
//! - **Cells.** A segment is stored in (or above) every leaf whose closed cell it may touch
//!   (conservative f64 test with widening, [`crate::conservative::seg_overlaps_box`]); the leaves
//!   tile the root exactly (shared f32 boundaries), and the root is the segments' bounding box, so
//!   the exact hit point of any segment lies in a closed leaf cell that references it.
//! - **Boundary decisions.** A child cell is entered when the ray's slab interval over it, within
//!   the parent's interval, is non-empty or empty by less than `margin = κ·|t| + κ_abs·L/|d.xy|∞`
//!   ([`crate::conservative`]): a ray through a cell corner, along a mid-line or grazing a cell for
//!   less than an ulp visits every cell around it. Axes where the origin lies on a slab plane of a
//!   `±0` direction component (`0·∞ = NaN`) impose nothing, so a ray lying on a mid-line visits
//!   both sides; an origin on a box edge or outside is handled by the same slab test. The root
//!   interval is `[t_min, t_max]` widened by the margin, so a hit at `t_max` whose point lies just
//!   past the box is still found.
//! - **Early termination.** A popped cell is skipped only when `best + margin(best) < entry`; the
//!   relative part covers the error of the computed crossings (γ(3)·|t|), the absolute part the
//!   kernel's error in `t` (below `2⁻²⁴|t| + 2⁻⁵⁰·L/(|d|·sin θ)`, θ the angle between ray and
//!   segment, see [`crate::planar`]): inside the margin unless θ < ~2⁻²⁸ rad. So a hit found in a
//!   near cell just past its exit never hides a closer or equal-`t` lower-id hit in the next
//!   cell. Children are pushed in order of their entry (nearest on top); each popped entry is
//!   tested, so ties in the order are harmless.
//!
//! Stack: at most 3 entries per level plus 4, i.e. `3·MAX_DEPTH + 4` for the depth limit.

use super::{QuadNode, QuadTree, MAX_DEPTH};
use crate::accel::Counters;
use crate::conservative::{margin, ray_slack};
use crate::geom::{Aabb, Hit, Ray};
use crate::planar::{intersect_segment, SegPre};
use crate::traversal::{Best, Mailbox};
use glam::Vec3;

/// Stack capacity: 3 pending siblings per level plus the last 4 children.
const STACK: usize = 3 * MAX_DEPTH as usize + 4;

/// Per-ray data.
struct Ctx {
    pre: SegPre,
    org: [f32; 2],
    inv: [f32; 2],
    t_min: f32,
    t_max: f32,
    slack: f32,
    h: f32,
}

impl Ctx {
    #[inline(always)]
    fn margin(&self, t: f32) -> f32 {
        margin(t, self.slack)
    }

    /// Slab test of the closed cell `[min, max]` within `[lo, hi]`, with the margin: a cell the ray
    /// misses by less than the margin counts as hit (interval collapsed to its entry).
    #[inline(always)]
    fn clip(&self, min: &[f32; 2], max: &[f32; 2], lo: f32, hi: f32) -> Option<(f32, f32)> {
        crate::conservative::clip_slabs(&self.org, &self.inv, min, max, lo, hi, self.slack)
    }
}

impl QuadTree {
    /// Per-ray data, or `None` for a ray whose xy direction is zero (it hits no wall).
    #[inline(always)]
    fn ctx(&self, ray: &Ray) -> Option<Ctx> {
        if ray.dir.x == 0.0 && ray.dir.y == 0.0 {
            return None;
        }
        let root = &self.nodes[0];
        let flat = Ray::new(
            Vec3::new(ray.org.x, ray.org.y, 0.0),
            Vec3::new(ray.dir.x, ray.dir.y, 0.0),
            ray.t_min,
            ray.t_max,
        );
        let b = Aabb::new(
            Vec3::new(root.min[0], root.min[1], 0.0),
            Vec3::new(root.max[0], root.max[1], 0.0),
        );
        Some(Ctx {
            pre: SegPre::new(ray),
            org: [ray.org.x, ray.org.y],
            inv: [1.0 / ray.dir.x, 1.0 / ray.dir.y],
            t_min: ray.t_min,
            t_max: ray.t_max,
            slack: ray_slack(&flat, &b),
            h: self.planar.height(),
        })
    }

    /// The widened, root-clipped interval.
    #[inline(always)]
    fn root_interval(&self, x: &Ctx) -> Option<(f32, f32)> {
        let lo = x.t_min - x.margin(x.t_min);
        let hi = x.t_max + x.margin(x.t_max);
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return None;
        }
        let r = &self.nodes[0];
        x.clip(&r.min, &r.max, lo, hi)
    }

    /// Push the non-empty children of `n` that the ray touches within `[tn, tf]`, nearest on top.
    ///
    /// The same slab test as [`Ctx::clip`] on each child cell, sharing the crossings: per axis the
    /// ray's parameters at the cell's lower bound, the split (the first child's upper corner) and
    /// the upper bound are computed once, each half's interval is ordered, and a NaN crossing
    /// (origin on that line, ±0 component) leaves that axis unconstrained — bit for bit the values
    /// `clip` computes for the child boxes.
    #[inline(always)]
    fn push_children(
        &self,
        x: &Ctx,
        n: &QuadNode,
        tn: f32,
        tf: f32,
        stack: &mut [(u32, f32, f32); STACK],
        sp: &mut usize,
    ) {
        let split = self.nodes[n.first as usize].max;
        let mut halves = [[(0f32, 0f32); 2]; 2];
        for a in 0..2 {
            let b = [n.min[a], split[a], n.max[a]];
            let t = b.map(|b| (b - x.org[a]) * x.inv[a]);
            for h in 0..2 {
                let (p, q) = (t[h], t[h + 1]);
                halves[a][h] = if p.is_nan() || q.is_nan() {
                    (f32::NEG_INFINITY, f32::INFINITY)
                } else if p > q {
                    (q, p)
                } else {
                    (p, q)
                };
            }
        }
        let mut hits = [(0u32, 0f32, 0f32); 4];
        let mut m = 0;
        for k in 0..4 {
            if n.mask >> k & 1 == 0 {
                continue;
            }
            let (hx, hy) = (halves[0][k & 1], halves[1][k >> 1]);
            let a = tn.max(hx.0).max(hy.0);
            let b = tf.min(hx.1).min(hy.1);
            let entry = if a <= b {
                Some((a, b))
            } else if a <= b + x.slack + crate::conservative::KAPPA * a.abs().max(b.abs()) {
                Some((a, a))
            } else {
                None
            };
            if let Some((a, b)) = entry {
                // Insertion by entry, farthest first.
                let mut j = m;
                while j > 0 && hits[j - 1].1 < a {
                    hits[j] = hits[j - 1];
                    j -= 1;
                }
                hits[j] = (n.first + k as u32, a, b);
                m += 1;
            }
        }
        stack[*sp..*sp + m].copy_from_slice(&hits[..m]);
        *sp += m;
    }

    /// Closest hit.
    pub(crate) fn closest<const MB: bool, C: Counters>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        let x = self.ctx(ray)?;
        let (tn, tf) = self.root_interval(&x)?;
        let segs = self.planar.segments();
        let mut best = Best::none(ray.t_max);
        let mut mb = Mailbox::<MB>::new();
        let mut stack = [(0u32, 0f32, 0f32); STACK];
        stack[0] = (0, tn, tf);
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let (i, tn, tf) = stack[sp];
            if best.t + x.margin(best.t) < tn {
                continue;
            }
            let n = &self.nodes[i as usize];
            if n.is_leaf() {
                c.leaf();
            } else {
                c.node();
            }
            for &id in &self.refs[n.start as usize..(n.start + n.count) as usize] {
                if mb.seen(id) {
                    continue;
                }
                c.prim();
                if let Some(h) =
                    intersect_segment(&x.pre, id, &segs[id as usize], x.h, x.t_min, best.t)
                {
                    if h.t < best.t || h.prim < best.prim {
                        best = Best {
                            t: h.t,
                            prim: h.prim,
                            u: h.u,
                            v: h.v,
                        };
                    }
                }
            }
            if !n.is_leaf() {
                self.push_children(&x, n, tn, tf, &mut stack, &mut sp);
            }
        }
        best.hit()
    }

    /// Any hit in `[t_min, t_max]`.
    pub(crate) fn any<const MB: bool, C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
        let Some(x) = self.ctx(ray) else {
            return false;
        };
        let Some((tn, tf)) = self.root_interval(&x) else {
            return false;
        };
        let segs = self.planar.segments();
        let mut mb = Mailbox::<MB>::new();
        let mut stack = [(0u32, 0f32, 0f32); STACK];
        stack[0] = (0, tn, tf);
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let (i, tn, tf) = stack[sp];
            let n = &self.nodes[i as usize];
            if n.is_leaf() {
                c.leaf();
            } else {
                c.node();
            }
            for &id in &self.refs[n.start as usize..(n.start + n.count) as usize] {
                if mb.seen(id) {
                    continue;
                }
                c.prim();
                if intersect_segment(&x.pre, id, &segs[id as usize], x.h, x.t_min, x.t_max)
                    .is_some()
                {
                    return true;
                }
            }
            if !n.is_leaf() {
                self.push_children(&x, n, tn, tf, &mut stack, &mut sp);
            }
        }
        false
    }
}
