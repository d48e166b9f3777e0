//! Two levels of the kd-tree per step: 4-ary nodes with three planes (`traversal=quad`,
//! `shadow=quad`).
//!
//! # Why
//!
//! A binary kd-tree ray on the bunny takes 31–37 node steps, each a load, two multiply-adds, a
//! compare and a data-dependent branch that the predictor gets wrong about half of the time; the
//! next node's load waits for it. A [`QuadNode`] holds a node's plane and both of its children's
//! planes (32 bytes, two to a cache line): one load, then the three planes' crossings computed
//! independently of each other, so a step covers two levels for about one level's latency. Empty
//! grandchildren are marked in the node ([`EMPTY`]) and never visited or pushed.
//!
//! # Exactness
//!
//! The quad traversal makes exactly the binary traversal's decisions (the same slabs
//! [`RayCtx::step_within`] decides with: the same per-ray offsets, the same `min_or`/`max_or`
//! interval ends), plane by plane, so it visits the same cells with the same intervals, with one
//! difference on the safe side: a child plane's decision uses the node margin of its parent's
//! interval `[tn, tf]`, not of the child's own `[tn, near_tf]` or `[far_tn, tf]`. Both child
//! intervals lie within the parent's, so `max(|a|, |b|)` and hence the margin can only be larger:
//! the decision visits a child at least whenever the binary step would (see the margin argument in
//! [`super::traverse`]). Early ray termination tests every popped entry as the binary iterative
//! traversal does. Leaves are the binary tree's leaves, tested by the same leaf code, so with every
//! cell the binary traversal visits visited here too, the answers are brute force's bit for bit.
//!
//! A child that is a leaf (or an empty leaf) where the parent's other child is inner leaves its
//! plane slot unused: the slot gets the *dummy plane* `+inf` with the leaf in both of its
//! grandchild slots. `(+inf + c)·(1/d)` is `+inf` for `d ≥ +0` (near only) and `−inf` for
//! `d ≤ −0` (far only), never NaN (the offsets `c` are finite) and never "both" (the widened
//! interval ends are finite after the root clip), so the leaf is visited once, with the side's
//! interval.

use super::node::{KdLayout, NodeView};
use super::traverse::{max_or, min_or, RayCtx};
use super::KdTree;
use crate::accel::{BuildError, Counters};
use crate::geom::{Hit, Ray};
use crate::kernel::Kernel;
use crate::traversal::{Best, Mailbox};
use std::mem::MaybeUninit;

/// Flag of a slot that names a leaf: the low bits are the leaf's index in the binary node array.
pub const LEAF: u32 = 1 << 31;
/// A slot that names an empty leaf: nothing to visit.
pub const EMPTY: u32 = u32::MAX;

/// A 4-ary node: plane 0 splits the cell, plane 1 the part below it (grandchildren slots 0 and 1),
/// plane 2 the part above it (slots 2 and 3). A slot is a quad node index, `LEAF | binary node
/// index` or [`EMPTY`].
#[repr(C, align(32))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadNode {
    /// The three planes' stored split values (as the binary nodes store them; `+inf` for an unused
    /// plane).
    pub split: [f32; 3],
    /// The three planes' axes, two bits each (plane `j` at bits `2j..2j+2`).
    pub axes: u32,
    /// The grandchildren: below-below, below-above, above-below, above-above.
    pub slots: [u32; 4],
}

const _: () = assert!(std::mem::size_of::<QuadNode>() == 32);

impl QuadNode {
    /// Axis of plane `j` (0, 1, 2).
    #[inline(always)]
    pub fn axis(&self, j: usize) -> usize {
        ((self.axes >> (2 * j)) & 3) as usize
    }
}

/// The 4-ary node array over a binary kd-tree's node array, and the slot of its root (the
/// default is the empty tree).
#[derive(Clone, Debug, PartialEq)]
pub struct QuadTree {
    /// The nodes; the root is `nodes[0]` unless [`QuadTree::root`] is a leaf slot.
    pub nodes: Vec<QuadNode>,
    /// The root's slot: quad node 0, a leaf, or [`EMPTY`].
    pub root: u32,
    /// Quad levels of the deepest leaf (at most half the binary depth, rounded up).
    pub depth: u32,
}

impl Default for QuadTree {
    fn default() -> Self {
        QuadTree {
            nodes: Vec::new(),
            root: EMPTY,
            depth: 0,
        }
    }
}

/// Entries of the quad traversal's stack: each step leaves at most three more pending, a path has
/// at most ⌈[`super::flatten::MAX_DEPTH`] / 2⌉ steps, and a step writes four entries past the top.
const QUAD_STACK: usize = 3 * (super::flatten::MAX_DEPTH as usize).div_ceil(2) + 4;

impl QuadTree {
    /// Group the binary tree `layout` two levels at a time. Fails if the binary array is too
    /// large for the slot encoding (2³¹ nodes).
    pub fn build<L: KdLayout>(layout: &L) -> Result<QuadTree, BuildError> {
        if layout.len() >= LEAF as usize {
            return Err(BuildError::BadParam {
                key: "traversal".into(),
                value: "quad".into(),
                reason: format!(
                    "{} kd-tree nodes exceed the quad layout's 2^31 slots",
                    layout.len()
                ),
            });
        }
        let mut q = QuadTree::default();
        if layout.is_empty() {
            return Ok(q);
        }
        q.root = q.slot(layout, 0, 1);
        Ok(q)
    }

    /// The slot for binary node `i` at quad level `level`: a leaf slot, or the index of the quad
    /// node built for it (children after their parent, depth first).
    fn slot<L: KdLayout>(&mut self, layout: &L, i: u32, level: u32) -> u32 {
        let (axis, split, left, right) = match layout.view(i) {
            NodeView::Leaf { count: 0, .. } => return EMPTY,
            NodeView::Leaf { .. } => return LEAF | i,
            NodeView::Inner {
                axis,
                split,
                left,
                right,
            } => (axis, split, left, right),
        };
        self.depth = self.depth.max(level);
        let at = self.nodes.len();
        self.nodes.push(QuadNode {
            split: [split, f32::INFINITY, f32::INFINITY],
            axes: axis as u32,
            slots: [EMPTY; 4],
        });
        let mut planes = [(0usize, f32::INFINITY); 2];
        let mut targets = [0u32; 4];
        for (side, child) in [left, right].into_iter().enumerate() {
            match layout.view(child) {
                NodeView::Inner {
                    axis,
                    split,
                    left,
                    right,
                } => {
                    planes[side] = (axis, split);
                    targets[2 * side] = left;
                    targets[2 * side + 1] = right;
                }
                NodeView::Leaf { .. } => {
                    targets[2 * side] = child;
                    targets[2 * side + 1] = child;
                }
            }
        }
        let mut slots = [EMPTY; 4];
        for (k, &t) in targets.iter().enumerate() {
            slots[k] = if k % 2 == 1 && targets[k - 1] == t {
                slots[k - 1]
            } else {
                self.slot(layout, t, level + 1)
            };
        }
        let n = &mut self.nodes[at];
        n.split[1] = planes[0].1;
        n.split[2] = planes[1].1;
        n.axes |= (planes[0].0 as u32) << 2 | (planes[1].0 as u32) << 4;
        n.slots = slots;
        at as u32
    }

    /// Bytes of the node array.
    pub fn bytes(&self) -> u64 {
        (self.nodes.len() * std::mem::size_of::<QuadNode>()) as u64
    }
}

/// A pending subtree: slot, entry and exit distance.
type Entry = (u32, f32, f32);

/// The quad traversal's stack: a local array and top index (kept in a register), written without
/// branches. A step pops one entry and writes four, of which only the kept ones advance the top;
/// at most three more are pending per quad level (≤ ⌈64 / 2⌉ levels), so the top stays below
/// `3·32 + 1` and the writes below `3·32 + 5 ≤ 128`. Indices are masked to 128 entries, so no
/// write can leave the array even if that bound were wrong.
const STACK_MASK: usize = 127;
const _: () = assert!(QUAD_STACK <= STACK_MASK + 1);

/// An empty quad stack.
#[inline(always)]
fn new_stack() -> [MaybeUninit<Entry>; STACK_MASK + 1] {
    [const { MaybeUninit::uninit() }; STACK_MASK + 1]
}

impl<K: Kernel, L: KdLayout> KdTree<K, L> {
    /// One 4-ary step at quad node `q` over `[tn, tf]` (`bits`: the direction's signs, bit `a` set
    /// for a negative component along axis `a`): the visited, non-empty grandchildren with their
    /// intervals, near to far, each with whether it is kept. No branch: the binary step's three
    /// cases are one formula (see below), and every grandchild is written, kept or not.
    ///
    /// Why one formula is the binary step: with `t_enter ≤ t_exit` (the offsets are ordered for
    /// the direction's sign and rounding is monotone), "near only" (`t_enter > hi`) gives
    /// `t_exit > tf`, so the near child's end `max_or(min_or(t_exit, tf), tn)` is `tf`, and the
    /// far child is not kept (`t_enter > hi`); "far only" (`t_exit < lo`) gives `t_enter < tn`,
    /// so the far child's start is `tn` and the near child is not kept. NaN crossings keep both
    /// with full intervals, as in the binary step.
    // `!(x < y)` on purpose: a NaN crossing keeps the child, as in the binary step.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    #[inline(always)]
    fn quad_children(
        &self,
        ctx: &RayCtx<K::Pre>,
        q: &QuadNode,
        bits: usize,
        tn: f32,
        tf: f32,
    ) -> [(Entry, bool); 4] {
        let m = ctx.node_margin(tn, tf);
        let axes = q.axes as usize;
        // Plane 0, then its near side's plane (1 below it, 2 above it: 2 if the direction is
        // negative) and its far side's, found by index arithmetic rather than by branches.
        let a0 = (axes & 3).min(2);
        let n0 = (bits >> a0) & 1;
        let (pn, pf) = (1 + n0, 2 - n0);
        let an = ((axes >> (2 * pn)) & 3).min(2);
        let af = ((axes >> (2 * pf)) & 3).min(2);
        let (nn, nf) = ((bits >> an) & 1, (bits >> af) & 1);
        let cross = |j: usize, a: usize| {
            let s = q.split[j];
            (
                (s + ctx.enter[a]) * ctx.inv[a],
                (s + ctx.exit[a]) * ctx.inv[a],
            )
        };
        let (te0, tx0) = cross(0, a0);
        let (tne, tnx) = cross(pn, an);
        let (tfe, tfx) = cross(pf, af);
        // Plane 0: near side over [tn, nb], far side over [fa, tf], kept if kn, kf.
        let kn = !(tx0 < tn - m);
        let nb = max_or(min_or(tx0, tf), tn);
        let kf = !(te0 > tf + m);
        let fa = min_or(max_or(te0, tn), tf);
        // Each side's children, near first: slot `s + n` is on the near side of its plane.
        let (sn, sf) = (2 * n0, 2 - 2 * n0);
        let g0 = q.slots[(sn + nn) & 3];
        let g1 = q.slots[(sn + 1 - nn) & 3];
        let g2 = q.slots[(sf + nf) & 3];
        let g3 = q.slots[(sf + 1 - nf) & 3];
        let k0 = kn & !(tnx < tn - m) & (g0 != EMPTY);
        let k1 = kn & !(tne > nb + m) & (g1 != EMPTY);
        let k2 = kf & !(tfx < fa - m) & (g2 != EMPTY);
        let k3 = kf & !(tfe > tf + m) & (g3 != EMPTY);
        [
            ((g0, tn, max_or(min_or(tnx, nb), tn)), k0),
            ((g1, min_or(max_or(tne, tn), nb), nb), k1),
            ((g2, fa, max_or(min_or(tfx, tf), fa)), k2),
            ((g3, min_or(max_or(tfe, fa), tf), tf), k3),
        ]
    }

    /// The quad traversal from the root over the ray's root interval: pops entries (skipping
    /// those `v` says to skip), steps inner nodes, hands leaves to `v`; stops when `v` does.
    #[inline(always)]
    fn walk_quad<V: QuadVisitor<K::Pre>, C: Counters>(
        &self,
        ctx: &RayCtx<K::Pre>,
        v: &mut V,
        c: &mut C,
    ) {
        let Some((tn, tf)) = self.root_interval(ctx) else {
            return;
        };
        if self.quad.root == EMPTY {
            return;
        }
        // The direction's signs as bits, for the steps' index arithmetic.
        let bits = ctx.neg[0] as usize | (ctx.neg[1] as usize) << 1 | (ctx.neg[2] as usize) << 2;
        let mut items = new_stack();
        items[0].write((self.quad.root, tn, tf));
        let mut len = 1;
        while len > 0 {
            len -= 1;
            // SAFETY: every entry below the top was written before the top passed it.
            let (slot, a, b) = unsafe { items[len & STACK_MASK].assume_init() };
            if v.skip(ctx, a) {
                continue;
            }
            if slot & LEAF != 0 {
                if let NodeView::Leaf { count, index } = self.layout.view(slot & !LEAF) {
                    if v.leaf(self, ctx, count, index, c) {
                        return;
                    }
                }
            } else {
                c.node();
                let q = &self.quad.nodes[slot as usize];
                // The children onto the stack, nearest on top, without branches: all four are
                // written, only the kept ones advance the top.
                let [(e0, k0), (e1, k1), (e2, k2), (e3, k3)] =
                    self.quad_children(ctx, q, bits, a, b);
                items[len & STACK_MASK].write(e3);
                len += k3 as usize;
                items[len & STACK_MASK].write(e2);
                len += k2 as usize;
                items[len & STACK_MASK].write(e1);
                len += k1 as usize;
                items[len & STACK_MASK].write(e0);
                len += k0 as usize;
            }
        }
    }

    /// Closest hit, two levels per step ([`QuadTree`]).
    pub(crate) fn closest_quad<const MB: bool, C: Counters>(
        &self,
        ray: &Ray,
        c: &mut C,
    ) -> Option<Hit> {
        let ctx = self.ray_ctx(ray);
        let mut v = Closest {
            best: Best::none(ray.t_max),
            mb: Mailbox::<MB>::new(),
        };
        self.walk_quad(&ctx, &mut v, c);
        v.best.hit()
    }

    /// Any hit, two levels per step ([`QuadTree`]).
    pub(crate) fn any_quad<const MB: bool, C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
        let ctx = self.ray_ctx(ray);
        let mut v = AnyHit {
            mb: Mailbox::<MB>::new(),
            hit: false,
        };
        self.walk_quad(&ctx, &mut v, c);
        v.hit
    }
}

/// What the quad walk does with popped entries and leaves: closest hit or any hit.
trait QuadVisitor<P> {
    /// Whether a popped entry starting at `a` can be skipped.
    fn skip(&self, ctx: &RayCtx<P>, a: f32) -> bool;
    /// Test a leaf; `true` stops the walk.
    fn leaf<K: Kernel<Pre = P>, L: KdLayout, C: Counters>(
        &mut self,
        tree: &KdTree<K, L>,
        ctx: &RayCtx<P>,
        count: u32,
        index: u32,
        c: &mut C,
    ) -> bool;
}

/// Closest-hit state: the best hit so far and the mailbox.
struct Closest<const MB: bool> {
    best: Best,
    mb: Mailbox<MB>,
}

impl<P, const MB: bool> QuadVisitor<P> for Closest<MB> {
    /// Early ray termination, for every popped entry (see the binary iterative traversal).
    #[inline(always)]
    fn skip(&self, ctx: &RayCtx<P>, a: f32) -> bool {
        self.best.t + ctx.margin(self.best.t) < a
    }

    #[inline(always)]
    fn leaf<K: Kernel<Pre = P>, L: KdLayout, C: Counters>(
        &mut self,
        tree: &KdTree<K, L>,
        ctx: &RayCtx<P>,
        count: u32,
        index: u32,
        c: &mut C,
    ) -> bool {
        tree.leaf_closest(ctx, count, index, &mut self.best, &mut self.mb, c);
        false
    }
}

/// Any-hit state: the mailbox and whether a hit was found.
struct AnyHit<const MB: bool> {
    mb: Mailbox<MB>,
    hit: bool,
}

impl<P, const MB: bool> QuadVisitor<P> for AnyHit<MB> {
    #[inline(always)]
    fn skip(&self, _: &RayCtx<P>, _: f32) -> bool {
        false
    }

    #[inline(always)]
    fn leaf<K: Kernel<Pre = P>, L: KdLayout, C: Counters>(
        &mut self,
        tree: &KdTree<K, L>,
        ctx: &RayCtx<P>,
        count: u32,
        index: u32,
        c: &mut C,
    ) -> bool {
        self.hit = tree.leaf_any(ctx, count, index, &mut self.mb, c);
        self.hit
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::structures::kdtree::node::{nearest_representable as rep, CompactLayout};

    /// A binary tree: root x = 1 with below a leaf of 2 references and above y = 2 with below an
    /// empty leaf and above z = 3 splitting two one-primitive leaves.
    fn binary() -> CompactLayout {
        let mut l = CompactLayout::new();
        let root = l.push_inner(0, rep(0, 1.0));
        l.push_leaf(2, 0); // 1
        let right = l.push_inner(1, rep(1, 2.0)); // 2
        l.set_right(root, right);
        l.push_leaf(0, 0); // 3
        let z = l.push_inner(2, rep(2, 3.0)); // 4
        l.set_right(right, z);
        l.push_leaf(1, 7); // 5
        let r = l.push_leaf(1, 8); // 6
        l.set_right(z, r);
        l
    }

    #[test]
    fn groups_two_levels_with_dummy_planes_and_empty_slots() {
        let l = binary();
        let q = QuadTree::build(&l).unwrap();
        assert_eq!(q.root, 0);
        assert_eq!(q.depth, 2);
        assert_eq!(q.nodes.len(), 2);
        let n = q.nodes[0];
        // Plane 0 is the root's; plane 1 (below) is unused: the leaf fills both slots; plane 2 is
        // y = 2, whose below child is empty and whose above child is the quad node of z = 3.
        assert_eq!((n.axis(0), n.split[0]), (0, l.nodes()[0].split()));
        assert_eq!(n.split[1], f32::INFINITY);
        assert_eq!((n.axis(2), n.split[2]), (1, l.nodes()[2].split()));
        assert_eq!(n.slots, [LEAF | 1, LEAF | 1, EMPTY, 1]);
        let z = q.nodes[1];
        assert_eq!((z.axis(0), z.split[0]), (2, l.nodes()[4].split()));
        assert_eq!(z.slots, [LEAF | 5, LEAF | 5, LEAF | 6, LEAF | 6]);
        assert_eq!(q.bytes(), 64);
    }

    #[test]
    fn a_leaf_root_is_a_leaf_slot_and_an_empty_tree_is_empty() {
        let mut l = CompactLayout::new();
        l.push_leaf(3, 0);
        let q = QuadTree::build(&l).unwrap();
        assert_eq!((q.root, q.nodes.len(), q.depth), (LEAF, 0, 0));
        let mut e = CompactLayout::new();
        e.push_leaf(0, 0);
        assert_eq!(QuadTree::build(&e).unwrap().root, EMPTY);
        assert_eq!(QuadTree::build(&CompactLayout::new()).unwrap().root, EMPTY);
    }
}
