//! kd-tree traversals: the notes' recursive near/far with early ray termination, the same with an
//! explicit stack, any-hit with the stack, and the notes' 1999 stackless DFS traversal (Smits).
//!
//! # Exactness against brute force
//!
//! Every primitive test uses the ray's own interval `[t_min, best]`, never the leaf's interval, and
//! a hit replaces the best one when its `t` is smaller or equal with a lower primitive id — the rule
//! of [`crate::structures::bruteforce::BruteForce`]. Since a kernel's answer for a (ray, triangle) pair does not
//! depend on the interval it is given, the result equals brute force with the same kernel as long
//! as every primitive that could win is tested. The traversal guarantees that by being
//! conservative wherever floating point could make it skip a cell the ray touches:
//!
//! - **Near/far** is chosen by the sign of the direction component (`-0.0` counts as negative).
//!   Each plane stands for a thin slab `[split − D, split + D]` of one half-width `D` per ray
//!   (below); a child is skipped only when the ray's interval ends before the slab (near only) or
//!   starts after it (far only), with a margin. A ray parallel to a plane (`1/d = ±inf`) stays on
//!   the side of its origin; one whose origin lies in the slab, i.e. a ray lying in the split
//!   plane, visits both children with the full interval (`0·inf = NaN` falls into that case too),
//!   which is correct whichever side a builder gave primitives lying in or touching the plane.
//! - **The slab width** `D = 2⁻¹⁹·(M + L)` (M the largest coordinate magnitude of the root box, L
//!   the ray's reach as in the margin below) is the same for every plane of a ray, so a step is
//!   `t = (split + c)·(1/d)` with the offsets `c = −o ∓ D` precomputed per axis. It covers three
//!   things at once, each with room to spare: (1) the builder's plane may lie up to half of
//!   [`plane_fuzz`](super::node::plane_fuzz)`(split)` ≤ 2⁻²¹·M from the stored one (the 8-byte
//!   node's quantisation, see [`super::node`]); (2) the kernels' spatial slack κ·L = 2⁻²⁰·L (next
//!   point but one); (3) the rounding of `c` and of `split + c`, at most
//!   `u·(|o| + D) + u·(|split| + |o| + D)` with u = 2⁻²⁴, where |split| ≤ M (splits lie in the root
//!   box) and |o| ≤ M + L (every origin coordinate lies within L of the box): at most
//!   2⁻²³·(3M + 2L) for D ≪ M + L. The sum of the three, 2⁻²¹·M + 2⁻²⁰·L + 2⁻²³·(3M + 2L) <
//!   1.25·2⁻²⁰·(M + L), is below D = 2·2⁻²⁰·(M + L) with 0.75·2⁻²⁰·(M + L) to spare (which also
//!   absorbs the rounding of D itself and a split quantised two ulps beyond M). The sign of a rounded sum is that of the exact one, so a parallel
//!   ray's `±inf` crossings tell its side of this widened slab correctly. The remaining relative
//!   error of the product with the rounded `1/d` (two roundings) is what the margin's κ·|t|
//!   covers. A wider slab than needed only makes the traversal visit both children a little more
//!   often, never skip one.
//! - **Margins.** `margin(t) = κ·|t| + κ_abs·L/|d|∞` (κ = 2⁻²⁰, κ_abs = 2⁻²¹, L the largest
//!   distance from the origin to the root box along an axis). The relative part covers the error
//!   of the computed plane crossings (γ(3)·|t|); the absolute part covers the kernel's error in
//!   `t` (watertight: γ(7)·max|vertex − origin|/|d|∞ ≤ γ(7)·L/|d|∞), so a primitive whose computed
//!   `t` beats the current best cannot sit in a subtree that is skipped. Near/far decisions and
//!   box tests treat intervals that miss by less than the margin as touching (so a ray through a
//!   split line or a cell corner visits every cell around it, even one it crosses for less than
//!   an ulp), and the traversed interval is `[t_min, t_max]` widened by it (a hit at `t_max` whose
//!   exact point lies just past it is still found). The bound is for the watertight kernel;
//!   Möller–Trumbore's error grows for grazing rays and is only covered in practice.
//! - **Spatial slack of the kernel.** The kernels decide inside/outside in f32 (the watertight
//!   test on sheared coordinates), so an accepted hit point may lie beside the triangle — by at most
//!   `HIT_SLACK·max|vertex − origin|∞` = 2⁻²²·that, which the kernels enforce with an f64 proximity
//!   test ([`crate::kernel::plane_hit`]; without it a grazing ray's f32 edge tests and f64 `t`
//!   could name a point far from the triangle) — and its plane-equation `t` then lies on the far
//!   side of a plane the triangle only touches. For a ray nearly parallel to that plane this is a
//!   large error in `t` (δ/|d_a|), which no margin relative to |d|∞ covers. Every plane's slab
//!   therefore includes `κ·L` in space (part (2) of the slab width; L as in the margin,
//!   κ = 2⁻²⁰ ≥ √3·2⁻²², and every vertex lies within L of the origin along each axis): the
//!   traversal visits both children whenever the ray passes within that distance of the plane,
//!   before the near/far decision (found when the f64 plane-equation `t` made two triangles
//!   sharing a vertex tie exactly).
//! - **Fat root.** Kernels accept hit points a few ulps outside a triangle (Möller–Trumbore's
//!   edge tests), so a ray parallel to a face of the root box and an ulp outside it can hit a
//!   wall lying in that face; no margin in `t` covers an error in space for a parallel ray. The
//!   root clip and the stackless traversal's boxes are therefore enlarged by
//!   [`crate::conservative::fat_width`] (κ·max|coordinate|) and by the ray's spatial slack κ·L
//!   (the kernels' proximity bound is relative to |vertex − origin|, which exceeds the scene's
//!   coordinates when the origin is far away).
//! - **Early ray termination** (the notes' "if t_hit < t_split return"): a pending far subtree is
//!   skipped only if `best + margin(best) < t_entry` of that subtree, so a hit found in the near
//!   leaf at `t_split + δ` never stops the traversal before the far leaf, where a closer hit or
//!   an equal-`t` hit with a lower id may be. The iterative version checks every popped entry
//!   (entries are not sorted after a ray lying in a plane pushed a full-interval far child).
//!
//! Leaves are tested four triangles at a time ([`crate::kernel::Kernel::edges4`]); the lanes that
//! pass finish in reference order with the shrinking best distance, exactly as the scalar loop
//! would, so packing changes no answer. `exact=false` drops the slabs (D = 0), the margins and
//! the fat root: the notes' plain float pseudocode, kept to measure what the above costs.
//!
//! No allocation per ray: a fixed stack of [`MAX_DEPTH`] entries (not initialised as a whole) and,
//! with mailboxing, a 32-entry direct-mapped table of recently tested primitive ids.

use super::flatten::MAX_DEPTH;
use super::node::{KdLayout, NodeView};
use super::KdTree;
use crate::accel::Counters;
use crate::geom::{Hit, Ray};
use crate::kernel::Kernel;
use glam::Vec3;

pub use crate::conservative::{KAPPA, KAPPA_ABS};

/// Per-ray data.
pub(super) struct RayCtx<P> {
    pub(super) pre: P,
    org: [f32; 3],
    pub(super) inv: [f32; 3],
    /// Per axis, the offsets `c` with which `(split + c)·inv` is where the ray enters (`enter`)
    /// and leaves (`exit`) the slab of half-width [`RayCtx::half_width`] around plane `split`:
    /// `−o − D` and `−o + D`, swapped for a negative direction component (`-0.0` included).
    pub(super) enter: [f32; 3],
    pub(super) exit: [f32; 3],
    pub(super) neg: [bool; 3],
    t_min: f32,
    t_max: f32,
    /// Absolute part of the margin: κ_abs·L/|d|∞ (0 with `exact=false`).
    slack: f32,
    /// Relative part of the margin: κ (0 with `exact=false`).
    kappa: f32,
    /// Spatial half-width added to the root box and the stackless boxes: κ·L, covering how far (in
    /// space) the kernel's accepted hit point may lie off its triangle (see the module docs).
    sfat: f32,
}

impl<P> RayCtx<P> {
    /// Margin of early termination around distance `t`.
    #[inline(always)]
    pub(super) fn margin(&self, t: f32) -> f32 {
        self.slack + self.kappa * t.abs()
    }

    /// Margin of a near/far decision within the interval `[tn, tf]` (finite after the root clip).
    #[inline(always)]
    pub(super) fn node_margin(&self, tn: f32, tf: f32) -> f32 {
        self.slack + self.kappa * max_or(tn.abs(), tf.abs())
    }

    /// The half-width `D` of every plane's slab for a ray of reach `L` in a tree whose root box has
    /// largest coordinate magnitude `M`: `2⁻¹⁹·(M + L)` plus a few denormals. It covers, with a
    /// factor of two to spare, the builder's plane's distance from the stored one
    /// ([`plane_fuzz`](super::node::plane_fuzz) ≤ 2⁻²¹·M), the kernel's spatial slack
    /// (κ·L = 2⁻²⁰·L) and the rounding of the offsets and crossings (≤ 2⁻²³·(3M + 2L), since
    /// every split lies within the root box and every origin coordinate within L of it). See the
    /// module docs.
    #[inline(always)]
    fn half_width(m: f32, reach: f32) -> f32 {
        (m + reach) * (1.0 / 524_288.0) + f32::from_bits(16)
    }

    /// The near/far decision at an inner node over `[tn, tf]`. The plane `split` stands for the
    /// slab `[split − D, split + D]` (D = [`RayCtx::half_width`]); `t_enter`/`t_exit` are where the
    /// ray enters and leaves it (near side first, by the sign of the direction, `-0.0` counting as
    /// negative). Near only if it does not reach the slab before `tf`, far only if it left the
    /// slab before `tn` (both with the node margin); otherwise both, with overlapping intervals
    /// that cover the slab. A ray parallel to the plane gets `±inf` crossings, i.e. the side of its
    /// origin, or both sides when its origin lies in the slab; `0·inf = NaN` (origin exactly on a
    /// slab face) falls through to both, and `min`/`max` drop the NaN, giving full intervals.
    #[inline(always)]
    fn step(&self, axis: usize, split: f32, left: u32, right: u32, tn: f32, tf: f32) -> Step {
        let m = self.node_margin(tn, tf);
        self.step_within(axis, split, left, right, tn, tf, tn - m, tf + m)
    }

    /// [`RayCtx::step`] with the widened ends `lo = tn − m`, `hi = tf + m` (m the node margin)
    /// given: the iterative descent keeps them while the interval does not change (every step
    /// that goes to one child only), instead of recomputing the margin at every node.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn step_within(
        &self,
        axis: usize,
        split: f32,
        left: u32,
        right: u32,
        tn: f32,
        tf: f32,
        lo: f32,
        hi: f32,
    ) -> Step {
        let a = axis.min(2);
        let inv = self.inv[a];
        let t_enter = (split + self.enter[a]) * inv;
        let t_exit = (split + self.exit[a]) * inv;
        let (near, far) = if self.neg[a] {
            (right, left)
        } else {
            (left, right)
        };
        if t_enter > hi {
            Step::One(near)
        } else if t_exit < lo {
            Step::One(far)
        } else {
            Step::Both {
                near,
                far,
                // `t_exit`/`t_enter` may be NaN (origin on a slab face of a ±0 component):
                // `min_or`/`max_or` then take the interval's own end, giving full intervals.
                near_tf: max_or(min_or(t_exit, tf), tn),
                far_tn: min_or(max_or(t_enter, tn), tf),
            }
        }
    }

    /// Slab test of the box `[min, max]` over `[lo, hi]` with the node margin: a box the ray
    /// misses by less than the margin (in t) counts as hit, with the point interval at the entry.
    /// Axes where the origin lies on a slab plane of a ±0 component (`0·inf = NaN`) impose nothing.
    /// With `exact=false` the plain slab test.
    #[inline(always)]
    fn clip_box(&self, min: &[f32; 3], max: &[f32; 3], lo: f32, hi: f32) -> Option<(f32, f32)> {
        if self.kappa == 0.0 {
            let (mut tn, mut tf) = (lo, hi);
            for a in 0..3 {
                let t0 = (min[a] - self.org[a]) * self.inv[a];
                let t1 = (max[a] - self.org[a]) * self.inv[a];
                tn = max_or(min_or(t0, t1), tn);
                tf = min_or(max_or(t1, t0), tf);
            }
            return (tn <= tf).then_some((tn, tf));
        }
        crate::conservative::clip_slabs(&self.org, &self.inv, min, max, lo, hi, self.slack)
    }
}

/// `a` if `a < b`, else `b` — so `b` when `a` is NaN. One `minss` on x86, where `f32::min` spends
/// a few more instructions on NaN either side; the traversal only ever has a NaN in `a`.
#[inline(always)]
pub(super) fn min_or(a: f32, b: f32) -> f32 {
    if a < b {
        a
    } else {
        b
    }
}

/// `a` if `a > b`, else `b` — so `b` when `a` is NaN (see [`min_or`]).
#[inline(always)]
pub(super) fn max_or(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// Outcome of a near/far decision.
enum Step {
    /// Visit one child with the current interval.
    One(u32),
    /// Visit `near` over `[tn, near_tf]`, then `far` over `[far_tn, tf]`.
    Both {
        near: u32,
        far: u32,
        near_tf: f32,
        far_tn: f32,
    },
}

use crate::traversal::{Best, Mailbox};
use std::mem::MaybeUninit;

/// A pending far subtree: node, entry and exit distance.
type Entry = (u32, f32, f32);

/// The traversal stack: [`MAX_DEPTH`] entries, not initialised as a whole (a per-ray memset of
/// its 768 bytes showed in the profiles). At most one entry per level of the current path is
/// pending, and flattening rejects leaves deeper than [`MAX_DEPTH`], so it never overflows (and
/// the indexing is bounds-checked, so an overflow would panic, not corrupt memory).
struct Stack {
    items: [MaybeUninit<Entry>; MAX_DEPTH as usize],
    len: usize,
}

impl Stack {
    #[inline(always)]
    fn new() -> Self {
        Stack {
            items: [const { MaybeUninit::uninit() }; MAX_DEPTH as usize],
            len: 0,
        }
    }

    #[inline(always)]
    fn push(&mut self, e: Entry) {
        self.items[self.len].write(e);
        self.len += 1;
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<Entry> {
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        // SAFETY: `len` only grows in `push`, right after `items[len]` was written, so every
        // item below `len` (this one included) is initialised; `Entry` is `Copy`.
        Some(unsafe { self.items[self.len].assume_init() })
    }
}

/// Which direction components count as negative for the near/far order: the sign bit, so `-0.0`
/// is negative (its reciprocal is `-inf`, so the plane crossings are ordered as for a negative
/// component). The mutant layout ([`super::mutant::SignByComparison`]) takes `d < 0.0` instead,
/// which counts `-0.0` as positive; for every real layout the constant is `false` and the branch
/// is compiled away.
#[inline(always)]
fn direction_signs<L: KdLayout>(d: Vec3) -> [bool; 3] {
    if L::SIGN_BY_COMPARISON {
        [d.x < 0.0, d.y < 0.0, d.z < 0.0]
    } else {
        [
            d.x.is_sign_negative(),
            d.y.is_sign_negative(),
            d.z.is_sign_negative(),
        ]
    }
}

impl<K: Kernel, L: KdLayout> KdTree<K, L> {
    #[inline(always)]
    pub(super) fn ray_ctx(&self, ray: &Ray) -> RayCtx<K::Pre> {
        let inv = ray.dir.recip().to_array();
        let o = ray.org.to_array();
        let neg = direction_signs::<L>(ray.dir);
        let exact = self.params.exact;
        let far = crate::conservative::ray_reach(ray, &self.root);
        let slack = crate::conservative::slack_for_reach(ray, far);
        let d = if exact {
            RayCtx::<K::Pre>::half_width(self.coord_max, far)
        } else {
            0.0
        };
        let (lo, hi) = (o.map(|x| -x - d), o.map(|x| -x + d));
        let pick = |a: usize, first: &[f32; 3], second: &[f32; 3]| {
            if neg[a] {
                second[a]
            } else {
                first[a]
            }
        };
        RayCtx {
            pre: K::prepare(ray),
            org: o,
            inv,
            enter: std::array::from_fn(|a| pick(a, &lo, &hi)),
            exit: std::array::from_fn(|a| pick(a, &hi, &lo)),
            neg,
            t_min: ray.t_min,
            t_max: ray.t_max,
            slack: if exact { slack } else { 0.0 },
            kappa: if exact { KAPPA } else { 0.0 },
            sfat: if exact { KAPPA * far } else { 0.0 },
        }
    }

    /// The widened, root-clipped traversal interval.
    #[inline(always)]
    pub(super) fn root_interval(&self, ctx: &RayCtx<K::Pre>) -> Option<(f32, f32)> {
        let (lo, hi) = if self.params.exact {
            (
                ctx.t_min - ctx.margin(ctx.t_min),
                ctx.t_max + ctx.margin(ctx.t_max),
            )
        } else {
            (ctx.t_min, ctx.t_max)
        };
        if self.layout.is_empty() || lo.is_nan() || hi.is_nan() || lo > hi {
            return None;
        }
        // The root box enlarged by the fat width: a kernel may accept a hit point a few ulps
        // outside its triangle, hence outside the root box (a ray parallel to a face one ulp
        // outside it), which no margin in t covers.
        // Also by the kernel's spatial slack κ·L, which grows with the ray's reach: from a far
        // origin a kernel's hit point may lie farther outside its triangle than the scene-based fat
        // width (found by the fuzzer: a ray from 1e6 away hitting a vertex of a one-leaf tree).
        let fat = if self.params.exact {
            Vec3::splat(self.fat.max(ctx.sfat))
        } else {
            Vec3::ZERO
        };
        ctx.clip_box(
            &(self.root.min - fat).to_array(),
            &(self.root.max + fat).to_array(),
            lo,
            hi,
        )
    }

    /// Test one primitive for the closest hit.
    #[inline(always)]
    fn test_closest<const MB: bool, C: Counters>(
        &self,
        ctx: &RayCtx<K::Pre>,
        id: u32,
        tri: &[Vec3; 3],
        best: &mut Best,
        mb: &mut Mailbox<MB>,
        c: &mut C,
    ) {
        if mb.seen(id) {
            return;
        }
        c.prim();
        if let Some((t, u, v)) = K::intersect(&ctx.pre, tri, ctx.t_min, best.t) {
            if t < best.t || id < best.prim {
                *best = Best { t, prim: id, u, v };
            }
        }
    }

    /// The lanes of pack `g` of a leaf to test: the leaf's `count` references from reference
    /// slot `4·g` on (the last pack of a leaf is partly padding), less those the mailbox has seen
    /// (checked in reference order, as the scalar loop would).
    #[inline(always)]
    fn pack_lanes<const MB: bool, C: Counters>(
        &self,
        first: usize,
        g: usize,
        end: usize,
        mb: &mut Mailbox<MB>,
        c: &mut C,
    ) -> u32 {
        let base = (first + g) * 4;
        let n = (end - base).min(4);
        let mut valid = (1u32 << n) - 1;
        if MB {
            for l in 0..n {
                if mb.seen(self.ref_ids[base + l]) {
                    valid &= !(1 << l);
                }
            }
        }
        for _ in 0..valid.count_ones() {
            c.prim();
        }
        valid
    }

    #[inline(always)]
    pub(super) fn leaf_closest<const MB: bool, C: Counters>(
        &self,
        ctx: &RayCtx<K::Pre>,
        count: u32,
        index: u32,
        best: &mut Best,
        mb: &mut Mailbox<MB>,
        c: &mut C,
    ) {
        c.leaf();
        if L::INLINE_SINGLE && count == 1 {
            let tri = self.scene.triangle(index as usize);
            self.test_closest(ctx, index, &tri, best, mb, c);
            return;
        }
        // Packs of four in reference order; within a pack the lanes that pass the 4-wide first
        // stage finish in lane order with the shrinking best distance: the scalar loop's answers.
        self.pack_candidates(ctx, count, index, mb, c, |tri, lanes, l, slot| {
            if let Some((t, u, v)) = K::finish(&ctx.pre, tri, lanes, l, ctx.t_min, best.t) {
                let id = self.ref_ids[slot];
                if t < best.t || id < best.prim {
                    *best = Best { t, prim: id, u, v };
                }
            }
            false
        });
    }

    /// Run the 4-wide first stage over the packs of a leaf with `count` references at reference
    /// offset `index`, and call `f(triangle, lanes, lane, reference slot)` for every lane that
    /// passes, in reference order; stops (and returns `true`) as soon as `f` does.
    #[inline(always)]
    fn pack_candidates<const MB: bool, C: Counters>(
        &self,
        ctx: &RayCtx<K::Pre>,
        count: u32,
        index: u32,
        mb: &mut Mailbox<MB>,
        c: &mut C,
        mut f: impl FnMut(&[Vec3; 3], &K::Lanes, usize, usize) -> bool,
    ) -> bool {
        let first = index as usize / 4;
        let end = index as usize + count as usize;
        for g in 0..(count as usize).div_ceil(4) {
            let valid = self.pack_lanes(first, g, end, mb, c);
            let pack = &self.packs[first + g];
            let (pass, lanes) = K::edges4(&ctx.pre, pack, valid);
            for l in crate::kernel::lanes(pass) {
                if f(&pack.tri(l), &lanes, l, (first + g) * 4 + l) {
                    return true;
                }
            }
        }
        false
    }

    #[inline(always)]
    pub(super) fn leaf_any<const MB: bool, C: Counters>(
        &self,
        ctx: &RayCtx<K::Pre>,
        count: u32,
        index: u32,
        mb: &mut Mailbox<MB>,
        c: &mut C,
    ) -> bool {
        c.leaf();
        if L::INLINE_SINGLE && count == 1 {
            if mb.seen(index) {
                return false;
            }
            c.prim();
            let tri = self.scene.triangle(index as usize);
            return K::intersect(&ctx.pre, &tri, ctx.t_min, ctx.t_max).is_some();
        }
        self.pack_candidates(ctx, count, index, mb, c, |tri, lanes, l, _| {
            K::finish(&ctx.pre, tri, lanes, l, ctx.t_min, ctx.t_max).is_some()
        })
    }

    /// Closest hit, iterative near/far traversal with an explicit stack.
    pub(crate) fn closest_iterative<const MB: bool, C: Counters>(
        &self,
        ray: &Ray,
        c: &mut C,
    ) -> Option<Hit> {
        let ctx = self.ray_ctx(ray);
        let (mut tn, mut tf) = self.root_interval(&ctx)?;
        let mut best = Best::none(ray.t_max);
        let mut mb = Mailbox::<MB>::new();
        let mut stack = Stack::new();
        let mut node = 0u32;
        loop {
            let (count, index) = self.descend(&ctx, node, tn, &mut tf, &mut stack, c);
            self.leaf_closest(&ctx, count, index, &mut best, &mut mb, c);
            // Pop the next subtree that may still hold a closer hit. Entry distances
            // usually grow towards the bottom of the stack, but not after a ray lying in
            // a plane pushed its far child with the full interval, so each entry is tested
            // (at most MAX_DEPTH of them) rather than returning at the first too-far one.
            loop {
                let Some((n, a, b)) = stack.pop() else {
                    return best.hit();
                };
                if best.t + ctx.margin(best.t) < a {
                    continue;
                }
                node = n;
                tn = a;
                tf = b;
                break;
            }
        }
    }

    /// Walk down from `node` over `[tn, tf]` to a leaf, pushing every far child still to visit
    /// (with its interval) on `stack`; returns the leaf's `(count, index)`, `tf` narrowed to it.
    /// Shared by the iterative closest-hit and any-hit traversals.
    #[inline(always)]
    fn descend<C: Counters>(
        &self,
        ctx: &RayCtx<K::Pre>,
        mut node: u32,
        tn: f32,
        tf: &mut f32,
        stack: &mut Stack,
        c: &mut C,
    ) -> (u32, u32) {
        let widen = |tf: f32| {
            let m = ctx.node_margin(tn, tf);
            (tn - m, tf + m)
        };
        let (mut lo, mut hi) = widen(*tf);
        loop {
            match self.layout.view(node) {
                NodeView::Inner {
                    axis,
                    split,
                    left,
                    right,
                } => {
                    c.node();
                    match ctx.step_within(axis, split, left, right, tn, *tf, lo, hi) {
                        Step::One(n) => node = n,
                        Step::Both {
                            near,
                            far,
                            near_tf,
                            far_tn,
                        } => {
                            self.layout.prefetch(far);
                            stack.push((far, far_tn, *tf));
                            node = near;
                            *tf = near_tf;
                            (lo, hi) = widen(near_tf);
                        }
                    }
                }
                NodeView::Leaf { count, index } => return (count, index),
            }
        }
    }

    /// Closest hit, the notes' recursive traversal.
    pub(crate) fn closest_recursive<const MB: bool, C: Counters>(
        &self,
        ray: &Ray,
        c: &mut C,
    ) -> Option<Hit> {
        let ctx = self.ray_ctx(ray);
        let (tn, tf) = self.root_interval(&ctx)?;
        let mut best = Best::none(ray.t_max);
        let mut mb = Mailbox::<MB>::new();
        self.recurse(&ctx, 0, tn, tf, &mut best, &mut mb, c);
        best.hit()
    }

    #[allow(clippy::too_many_arguments)]
    fn recurse<const MB: bool, C: Counters>(
        &self,
        ctx: &RayCtx<K::Pre>,
        node: u32,
        t_min: f32,
        t_max: f32,
        best: &mut Best,
        mb: &mut Mailbox<MB>,
        c: &mut C,
    ) {
        match self.layout.view(node) {
            NodeView::Leaf { count, index } => self.leaf_closest(ctx, count, index, best, mb, c),
            NodeView::Inner {
                axis,
                split,
                left,
                right,
            } => {
                c.node();
                match ctx.step(axis, split, left, right, t_min, t_max) {
                    // (b) only near, (c) only far: `step` knows which from the signs.
                    Step::One(n) => self.recurse(ctx, n, t_min, t_max, best, mb, c),
                    // (a) near, then far unless the hit is before it (early ray termination).
                    Step::Both {
                        near,
                        far,
                        near_tf,
                        far_tn,
                    } => {
                        self.recurse(ctx, near, t_min, near_tf, best, mb, c);
                        if best.t + ctx.margin(best.t) < far_tn {
                            return;
                        }
                        self.recurse(ctx, far, far_tn, t_max, best, mb, c)
                    }
                }
            }
        }
    }

    /// Any hit, the stack traversal stopping at the first hit.
    pub(crate) fn any_stack<const MB: bool, C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
        let ctx = self.ray_ctx(ray);
        let Some((mut tn, mut tf)) = self.root_interval(&ctx) else {
            return false;
        };
        let mut mb = Mailbox::<MB>::new();
        let mut stack = Stack::new();
        let mut node = 0u32;
        loop {
            let (count, index) = self.descend(&ctx, node, tn, &mut tf, &mut stack, c);
            if self.leaf_any(&ctx, count, index, &mut mb, c) {
                return true;
            }
            let Some(e) = stack.pop() else {
                return false;
            };
            (node, tn, tf) = e;
        }
    }

    /// Any hit, the notes' stackless DFS traversal: boxes and skip pointers, `while node < stop`.
    pub(crate) fn any_stackless<const MB: bool, C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
        let ctx = self.ray_ctx(ray);
        let Some((lo, hi)) = self.root_interval(&ctx) else {
            return false;
        };
        if self.dfs.is_empty() {
            return false;
        }
        let mut mb = Mailbox::<MB>::new();
        let stop = self.dfs[0].skip;
        let mut node = 0u32;
        while node < stop {
            let d = &self.dfs[node as usize];
            c.node();
            // Empty subtrees have an inverted box.
            // The boxes carry the scene's fat width; widen them by the ray's spatial slack too
            // (as the root clip does).
            let w = ctx.sfat;
            let (bmin, bmax) = (d.min.map(|x| x - w), d.max.map(|x| x + w));
            if d.min[0] <= d.max[0] && ctx.clip_box(&bmin, &bmax, lo, hi).is_some() {
                if let NodeView::Leaf { count, index } = self.layout.view(node) {
                    if self.leaf_any(&ctx, count, index, &mut mb, c) {
                        return true;
                    }
                }
                node += 1;
            } else {
                node = d.skip;
            }
        }
        false
    }
}
