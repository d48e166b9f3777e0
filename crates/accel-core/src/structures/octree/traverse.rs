//! Octree traversal: front-to-back children by direction signs with per-child slab intervals,
//! early termination, closest hit and any hit, with an explicit fixed stack.
//!
//! # Order
//!
//! Child slot `s` has bit `a` set for the upper half on axis `a`. With `neg` the mask of
//! negative direction components (`-0.0` counts as negative), visiting `i = 0..8` as slot
//! `i ^ neg` is front to back: along every axis the ray passes from the near half (bit 0 of
//! `i`) to the far half (bit 1), so a child can only be entered after the children whose `i` is
//! a subset of its own. Absent children (mask bit clear) are never entered.
//!
//! # Exactness against brute force
//!
//! Cells are exact closed boxes (mid-planes are the f32 values the build used, see
//! [`super::builder`]), and a triangle is stored in (leaves) or above (inner placement) every
//! leaf whose closed cell it may touch (`builder::child_slots` never says no to a triangle
//! that touches). The exact hit point of a triangle lies in some such leaf cell `C`, so it is
//! enough that the traversal visits `C` whenever the exact ray parameter `t*` of that point lies
//! in the searched range. Primitive tests use the ray's own interval `[t_min, best]` and the
//! brute-force tie rule (equal `t`, lower id wins), as in the kd-tree
//! ([`crate::structures::kdtree::traverse`], whose argument this repeats):
//!
//! - **Root.** The searched interval is `[t_min, t_max]` widened by `margin(t) = κ·|t| + slack`
//!   (`slack = κ_abs·L/|d|∞`, [`crate::conservative::ray_slack`]), clipped to the root box by a slab
//!   test that accepts a box missed by less than the margin (a degenerate interval at the entry).
//!   Axes with `0·inf = NaN` (origin on a slab plane of a ±0 component) impose nothing.
//! - **Fat cells.** Kernels accept hit points a few ulps outside the triangle; the cells are
//!   therefore fat (see [`super::builder`]): every mid-plane is the slab `mid ± fat` and the root
//!   box is enlarged by `fat`, in the build and here, so the exact point of a computed hit lies
//!   in a fat cell that holds the triangle. The statements below are about fat cells.
//! - **Children.** At a node visited over `[tn, tf]` the ray leaves mid-slab `a` at
//!   `t_exit = (exit − o)·(1/d)` and enters it at `t_enter` (relative error γ(3)); the near half
//!   keeps `[.., t_exit + m]`, the far half `[t_enter − m, ..]`, with `m = slack + κ·max(|tn|, |tf|)`, and a child's interval is the
//!   intersection over the axes with `[tn, tf]`; it is entered when non-empty. When a crossing is
//!   beyond `max(|tn|, |tf|)` the side decision is the same for the exact crossing, since κ is
//!   far above γ(3). A ±0 component gives `±inf`, i.e. exactly the side of the origin, and both
//!   sides for an origin inside the slab (a ray lying in a mid-plane); `0·inf = NaN` (origin
//!   exactly on a slab face) imposes nothing. An axis the node does not
//!   split has a NaN mid-plane and so no constraint. A ray through a cell corner (the root
//!   centre) therefore visits every child it passes within the margin.
//! - **Early termination.** An entry popped from the stack (or a child about to be pushed) is
//!   skipped only when `best + margin(best) < entry`: the computed `t` of a winning triangle is
//!   within `slack` of its exact `t*`, so its leaf is never skipped.
//!
//! The bounds are for the watertight kernel (Möller–Trumbore's `t` error grows for grazing rays
//! and is only covered in practice), exactly as for the kd-tree.
//!
//! No allocation per ray: a fixed stack of `7·MAX_DEPTH + 8` entries (each inner node pushes at
//! most 8 children and the next pop takes one) and, with mailboxing, the kd-tree's 32-entry table.

use super::params::MAX_DEPTH;
use super::Octree;
use crate::accel::Counters;
use crate::conservative::{margin, ray_slack, KAPPA};
use crate::geom::{Hit, Ray};
use crate::kernel::Kernel;
use crate::traversal::{Best, Mailbox};
use std::mem::MaybeUninit;

/// Entries of the fixed traversal stack.
const STACK: usize = 7 * MAX_DEPTH as usize + 8;

/// `PERM[neg][mask]`: the child mask in ray order, bit `i` set when slot `i ^ neg` is in `mask`
/// (XOR by `neg` permutes the bit positions); one load per node instead of three
/// data-dependent swaps.
static PERM: [[u8; 256]; 8] = {
    let mut t = [[0u8; 256]; 8];
    let mut neg = 0;
    while neg < 8 {
        let mut m = 0;
        while m < 256 {
            let mut out = 0u32;
            let mut i = 0;
            while i < 8 {
                if m >> (i ^ neg) & 1 != 0 {
                    out |= 1 << i;
                }
                i += 1;
            }
            t[neg][m] = out as u8;
            m += 1;
        }
        neg += 1;
    }
    t
};

/// Per-ray data.
struct Ctx<P> {
    pre: P,
    org: [f32; 3],
    inv: [f32; 3],
    neg: u32,
    t_min: f32,
    t_max: f32,
    slack: f32,
}

/// `max` without NaN handling (one instruction); the operands here are never NaN.
#[inline(always)]
fn fmax(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// `min` without NaN handling (one instruction); the operands here are never NaN.
#[inline(always)]
fn fmin(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// The fixed traversal stack (not initialised: only entries below the stack pointer are read).
struct Stack([MaybeUninit<Entry>; STACK]);

impl Stack {
    #[inline(always)]
    fn new(first: Entry) -> Self {
        let mut s = Stack([const { MaybeUninit::uninit() }; STACK]);
        s.0[0].write(first);
        s
    }

    #[inline(always)]
    fn push(&mut self, sp: &mut usize, e: Entry) {
        self.0[*sp].write(e);
        *sp += 1;
    }

    #[inline(always)]
    fn pop(&mut self, sp: &mut usize) -> Entry {
        *sp -= 1;
        // SAFETY: every slot below the stack pointer was written by `new` or `push` (the pointer
        // only grows through `push`, which writes the slot first).
        unsafe { self.0[*sp].assume_init() }
    }
}

/// A node to visit over `[tn, tf]`.
#[derive(Clone, Copy)]
struct Entry {
    node: u32,
    tn: f32,
    tf: f32,
}

impl<K: Kernel> Octree<K> {
    #[inline(always)]
    fn ctx(&self, ray: &Ray) -> Ctx<K::Pre> {
        let d = ray.dir;
        Ctx {
            pre: K::prepare(ray),
            org: ray.org.to_array(),
            inv: d.recip().to_array(),
            neg: d.x.is_sign_negative() as u32
                | (d.y.is_sign_negative() as u32) << 1
                | (d.z.is_sign_negative() as u32) << 2,
            t_min: ray.t_min,
            t_max: ray.t_max,
            slack: ray_slack(ray, &self.root),
        }
    }

    /// The widened interval clipped to the root box (with the margin), or None.
    #[inline(always)]
    fn root_interval(&self, c: &Ctx<K::Pre>) -> Option<(f32, f32)> {
        let tn = c.t_min - margin(c.t_min, c.slack);
        let tf = c.t_max + margin(c.t_max, c.slack);
        if self.nodes.is_empty() || tn.is_nan() || tf.is_nan() || tn > tf {
            return None;
        }
        let fat = self.fat;
        let (lo, hi) = (
            (self.root.min - fat).to_array(),
            (self.root.max + fat).to_array(),
        );
        crate::conservative::clip_slabs(&c.org, &c.inv, &lo, &hi, tn, tf, c.slack)
    }

    /// Push the children of inner node `n` visited over `[tn, tf]` whose interval is non-empty
    /// and starts before `limit`, far ones first so that the nearest is popped next.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn push_children(
        &self,
        c: &Ctx<K::Pre>,
        n: &super::node::OctNode,
        tn: f32,
        tf: f32,
        limit: f32,
        stack: &mut Stack,
        sp: &mut usize,
    ) {
        let m = c.slack + KAPPA * tn.abs().max(tf.abs());
        // lo[a][b] / hi[a][b]: bounds imposed by axis a on a child on side b (0 near, 1 far).
        let mut lo = [[f32::NEG_INFINITY; 2]; 3];
        let mut hi = [[f32::INFINITY; 2]; 3];
        for a in 0..3 {
            // The mid-plane is the slab [mid − fat, mid + fat]: the near half ends where the ray
            // leaves it, the far half starts where the ray enters it.
            let (enter, exit) = if c.neg >> a & 1 != 0 {
                (n.mid[a] + self.fat, n.mid[a] - self.fat)
            } else {
                (n.mid[a] - self.fat, n.mid[a] + self.fat)
            };
            // NaN (`0·inf` for an origin on a slab face, or `inf − inf` with an infinite
            // margin) leaves the bound at ±inf: no constraint. The bounds are never NaN.
            let t_exit = (exit - c.org[a]) * c.inv[a] + m;
            let t_enter = (enter - c.org[a]) * c.inv[a] - m;
            if !t_exit.is_nan() {
                hi[a][0] = t_exit;
            }
            if !t_enter.is_nan() {
                lo[a][1] = t_enter;
            }
        }
        // The child mask in ray order: bit i set when slot i ^ neg exists.
        let mut pm = PERM[c.neg as usize][n.mask() as usize] as u32;
        // Far children first (highest i), so that the nearest is popped next.
        while pm != 0 {
            let i = 31 - pm.leading_zeros();
            pm &= !(1 << i);
            let (bx, by, bz) = ((i & 1) as usize, (i >> 1 & 1) as usize, (i >> 2) as usize);
            let l = fmax(fmax(tn, lo[0][bx]), fmax(lo[1][by], lo[2][bz]));
            let h = fmin(fmin(tf, hi[0][bx]), fmin(hi[1][by], hi[2][bz]));
            if l <= h && l <= limit {
                stack.push(
                    sp,
                    Entry {
                        node: n.child_index(i ^ c.neg),
                        tn: l,
                        tf: h,
                    },
                );
            }
        }
    }

    /// Test the references `off..off+count` for the closest hit.
    #[inline(always)]
    fn test_closest<const MB: bool, C: Counters>(
        &self,
        c: &Ctx<K::Pre>,
        off: u32,
        count: u32,
        best: &mut Best,
        mb: &mut Mailbox<MB>,
        cnt: &mut C,
    ) {
        let r = off as usize..(off + count) as usize;
        for &id in &self.ref_ids[r] {
            let tri = &self.soup[id as usize];
            if mb.seen(id) {
                continue;
            }
            cnt.prim();
            if let Some((t, u, v)) = K::intersect(&c.pre, tri, c.t_min, best.t) {
                if t < best.t || id < best.prim {
                    *best = Best { t, prim: id, u, v };
                }
            }
        }
    }

    /// Whether any of the references `off..off+count` is hit in `[t_min, t_max]`.
    #[inline(always)]
    fn test_any<const MB: bool, C: Counters>(
        &self,
        c: &Ctx<K::Pre>,
        off: u32,
        count: u32,
        mb: &mut Mailbox<MB>,
        cnt: &mut C,
    ) -> bool {
        let r = off as usize..(off + count) as usize;
        self.ref_ids[r].iter().any(|&id| {
            let tri = &self.soup[id as usize];
            if mb.seen(id) {
                return false;
            }
            cnt.prim();
            K::intersect(&c.pre, tri, c.t_min, c.t_max).is_some()
        })
    }

    /// Closest hit.
    pub(crate) fn closest<const MB: bool, C: Counters>(
        &self,
        ray: &Ray,
        cnt: &mut C,
    ) -> Option<Hit> {
        let c = self.ctx(ray);
        let (tn, tf) = self.root_interval(&c)?;
        let mut best = Best::none(ray.t_max);
        let mut mb = Mailbox::<MB>::new();
        let mut stack = Stack::new(Entry { node: 0, tn, tf });
        let mut sp = 1usize;
        while sp > 0 {
            let e = stack.pop(&mut sp);
            let limit = best.t + margin(best.t, c.slack);
            if e.tn > limit {
                continue;
            }
            let n = &self.nodes[e.node as usize];
            if n.is_leaf() {
                cnt.leaf();
                self.test_closest(&c, n.off, n.count(), &mut best, &mut mb, cnt);
                continue;
            }
            cnt.node();
            if n.count() > 0 {
                self.test_closest(&c, n.off, n.count(), &mut best, &mut mb, cnt);
            }
            let limit = best.t + margin(best.t, c.slack);
            self.push_children(&c, n, e.tn, e.tf, limit, &mut stack, &mut sp);
        }
        best.hit()
    }

    /// Any hit.
    pub(crate) fn any<const MB: bool, C: Counters>(&self, ray: &Ray, cnt: &mut C) -> bool {
        let c = self.ctx(ray);
        let Some((tn, tf)) = self.root_interval(&c) else {
            return false;
        };
        let mut mb = Mailbox::<MB>::new();
        let mut stack = Stack::new(Entry { node: 0, tn, tf });
        let mut sp = 1usize;
        while sp > 0 {
            let e = stack.pop(&mut sp);
            let n = &self.nodes[e.node as usize];
            if n.is_leaf() {
                cnt.leaf();
            } else {
                cnt.node();
            }
            if n.count() > 0 && self.test_any(&c, n.off, n.count(), &mut mb, cnt) {
                return true;
            }
            if !n.is_leaf() {
                self.push_children(&c, n, e.tn, e.tf, f32::INFINITY, &mut stack, &mut sp);
            }
        }
        false
    }
}
