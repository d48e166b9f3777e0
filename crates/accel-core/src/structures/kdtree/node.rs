//! kd-tree node layouts: the notes' 8-byte [`KdNode`] and a naive 24-byte [`WideNode`], both
//! behind the [`KdLayout`] trait so that one traversal serves both.
//!
//! # The 8-byte node
//!
//! Two 32-bit words `a` and `b`:
//!
//! | node          | `a`                                                   | `b`                         |
//! |---------------|-------------------------------------------------------|-----------------------------|
//! | inner         | split float; its 2 low mantissa bits = axis + 1 (01/10/11 = x/y/z) | right child index  |
//! | leaf, n == 1  | `n << 2` (low bits 00)                                | the primitive id            |
//! | leaf, n != 1  | `n << 2` (low bits 00, n < 2³⁰)                       | offset into the reference arrays |
//!
//! The left child is stored directly after its parent, so the node array is in DFS pre-order.
//!
//! **Split quantisation.** The flag bits *are* part of the stored float: the traversal reads
//! `f32::from_bits(a)` unmasked, so an inner node can only store a split whose two low bits equal
//! its axis flag ([`is_representable`]: one float in four). Two mechanisms keep build and
//! traversal consistent:
//!
//! - The naive builder chooses its planes among representable values ([`representable_in`]: the
//!   one nearest the wanted position strictly inside the cell) and partitions primitives and
//!   computes child cells with exactly that value, so its trees are stored exactly.
//! - A builder that places planes elsewhere (the SAH sweep puts them at primitive bounds, and
//!   three in four of those are not representable) gets the nearest representable value stored
//!   ([`nearest_representable`], at most 2 ulps away, 3 denormal steps next to zero). The traversal treats every plane as the
//!   slab `[q − δ, q + δ]` with δ = [`plane_fuzz`]`(q)` ≥ 2 ulps: it descends into a child whenever
//!   the ray comes within that slab of the child's side, so it visits every child whose
//!   *builder's* cell the ray passes through, wherever in the slab the builder's plane was.
//!   Moving the plane instead and repairing the tree (adding the primitives of the swept sliver
//!   to the other side) was tried and rejected: on SAH trees, whose planes sit on shared vertex
//!   coordinates, it doubled the references (sponza: 306k → 639k) and nearly doubled the SAH cost.
//!
//! Both layouts store the same (quantised) values, so they describe the same tree and differ
//! only in memory footprint and decoding work.
//!
//! # The wide node
//!
//! The notes' naive layout with explicit fields and no overlays (24 bytes): axis, split, both
//! child indices, reference offset and count. Its splits are the same quantised values, so both
//! layouts describe the same tree and differ only in memory footprint and decoding work.

use crate::accel::BuildError;

/// The notes' 8-byte kd-tree node: flags overlaid on the split float or the primitive count,
/// one 32-bit index (right child, single primitive id, or reference offset).
///
/// Aligned to 8 bytes so that a node never straddles a cache line (8 nodes per 64-byte line).
#[repr(C, align(8))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct KdNode {
    a: u32,
    b: u32,
}

const _: () = assert!(std::mem::size_of::<KdNode>() == 8);

/// Largest primitive count a leaf of the 8-byte node can hold (30 bits).
pub const MAX_LEAF_PRIMS: u32 = (1 << 30) - 1;

/// Whether `split` can be stored in an inner node of axis `axis` unchanged: finite, with its two
/// low mantissa bits equal to the axis flag `axis + 1`.
#[inline]
pub fn is_representable(axis: usize, split: f32) -> bool {
    axis < 3 && split.is_finite() && split.to_bits() & 3 == axis as u32 + 1
}

/// The representable split values (for `axis`) within ±4 ulps of `s`, nearest first.
fn representable_near(axis: usize, s: f32) -> impl Iterator<Item = f32> {
    let mut c: Vec<f32> = Vec::with_capacity(8);
    let (mut up, mut down) = (s, s);
    if is_representable(axis, s) {
        c.push(s);
    }
    for _ in 0..4 {
        up = up.next_up();
        down = down.next_down();
        for x in [down, up] {
            if is_representable(axis, x) {
                c.push(x);
            }
        }
    }
    c.into_iter()
}

/// Half-width δ of the slab a stored plane `q` stands for in the traversal: `|q|·2⁻²¹` plus a few
/// denormals, at least twice the largest distance between a split and its nearest representable
/// value.
#[inline(always)]
pub fn plane_fuzz(q: f32) -> f32 {
    q.abs() * (1.0 / 2_097_152.0) + f32::from_bits(8)
}

/// The representable split (see [`is_representable`]) nearest to `s` that lies strictly inside
/// `(lo, hi)`, or `None` when the interval holds no such value near `s` (cells of a few ulps).
pub fn representable_in(axis: usize, s: f32, lo: f32, hi: f32) -> Option<f32> {
    if !s.is_finite() {
        return None;
    }
    representable_near(axis, s).find(|&x| x > lo && x < hi)
}

/// The representable split nearest to `s` (ties: the lower one); `s` must be finite.
pub fn nearest_representable(axis: usize, s: f32) -> f32 {
    representable_near(axis, s).next().unwrap_or(s)
}

impl KdNode {
    /// An inner node; `split` must be representable (see [`is_representable`]).
    pub fn inner(axis: usize, split: f32, right: u32) -> KdNode {
        debug_assert!(
            is_representable(axis, split),
            "split {split} not representable for axis {axis}"
        );
        KdNode {
            a: split.to_bits(),
            b: right,
        }
    }

    /// A leaf with `count` references: `index` is the primitive id when `count == 1`, else the
    /// offset of its first reference.
    pub fn leaf(count: u32, index: u32) -> KdNode {
        debug_assert!(count <= MAX_LEAF_PRIMS);
        KdNode {
            a: count << 2,
            b: index,
        }
    }

    /// Whether this is a leaf (flag bits 00).
    #[inline(always)]
    pub fn is_leaf(&self) -> bool {
        self.a & 3 == 0
    }

    /// Split axis of an inner node (0, 1, 2).
    #[inline(always)]
    pub fn axis(&self) -> usize {
        ((self.a & 3) as usize).wrapping_sub(1)
    }

    /// Split position of an inner node (the stored float, flag bits included).
    #[inline(always)]
    pub fn split(&self) -> f32 {
        f32::from_bits(self.a)
    }

    /// Right child of an inner node.
    #[inline(always)]
    pub fn right(&self) -> u32 {
        self.b
    }

    /// Reference count of a leaf.
    #[inline(always)]
    pub fn count(&self) -> u32 {
        self.a >> 2
    }

    /// Primitive id (count 1) or first reference offset (otherwise) of a leaf.
    #[inline(always)]
    pub fn index(&self) -> u32 {
        self.b
    }

    /// The two raw words (for tests and serialisation).
    pub fn raw(&self) -> (u32, u32) {
        (self.a, self.b)
    }
}

/// The naive node: explicit axis, split, both children and the reference range (24 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct WideNode {
    /// Split position (inner).
    pub split: f32,
    /// Split axis 0..=2, or 3 for a leaf.
    pub axis: u32,
    /// Left child index (inner).
    pub left: u32,
    /// Right child index (inner).
    pub right: u32,
    /// First reference offset (leaf).
    pub first: u32,
    /// Reference count (leaf).
    pub count: u32,
}

const _: () = assert!(std::mem::size_of::<WideNode>() == 24);

/// One decoded node, as the traversal sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NodeView {
    /// Inner node: plane `x[axis] = split`, children `left` (below) and `right` (above).
    Inner {
        /// Split axis 0..=2.
        axis: usize,
        /// Split position.
        split: f32,
        /// Child below the plane.
        left: u32,
        /// Child above the plane.
        right: u32,
    },
    /// Leaf with `count` references; `index` is the primitive id when `count == 1` and the layout
    /// stores single primitives inline ([`KdLayout::INLINE_SINGLE`]), else the first reference offset.
    Leaf {
        /// Reference count.
        count: u32,
        /// Primitive id or reference offset.
        index: u32,
    },
}

/// A node array the traversal can read: one trait, `#[inline]` accessors, so both layouts share
/// the traversal code (monomorphised per layout).
pub trait KdLayout: Send + Sync + Sized + 'static {
    /// Name used in parameters (`layout=...`).
    const NAME: &'static str;
    /// Whether a leaf with one primitive stores the primitive id instead of a reference offset.
    const INLINE_SINGLE: bool;
    /// Size of one node in bytes.
    const NODE_BYTES: usize;
    /// Whether the near/far order takes a direction component's sign by the comparison
    /// `d < 0.0` (so `-0.0` counts as positive) instead of by its sign bit: `true` only for
    /// [`super::mutant::SignByComparison`], a deliberately wrong traversal for mutation-testing the
    /// validation tools; every real layout keeps the default.
    const SIGN_BY_COMPARISON: bool = false;
    /// An empty node array.
    fn new() -> Self;
    /// Append an inner node (right child set later with [`KdLayout::set_right`]); returns its index.
    fn push_inner(&mut self, axis: usize, split: f32) -> u32;
    /// Set the right child of inner node `node`.
    fn set_right(&mut self, node: u32, right: u32);
    /// Append a leaf; returns its index.
    fn push_leaf(&mut self, count: u32, index: u32) -> u32;
    /// Number of nodes.
    fn len(&self) -> usize;
    /// Whether there are no nodes.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Decode node `i` (`i < len()`).
    fn view(&self, i: u32) -> NodeView;
    /// Hint the CPU to fetch node `i` into the cache (no effect on results; `i` may be any value).
    #[inline(always)]
    fn prefetch(&self, i: u32) {
        let _ = i;
    }
}

/// Prefetch the cache line holding `slice[i]` (a hint; nothing is read, any `i` is allowed).
#[inline(always)]
fn prefetch_index<T>(slice: &[T], i: u32) {
    #[cfg(target_arch = "x86_64")]
    {
        let p = slice.as_ptr().wrapping_add(i as usize) as *const i8;
        // SAFETY: `_mm_prefetch` is a hint that never faults, whatever the address; SSE is part
        // of the x86_64 baseline.
        unsafe { std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(p) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (slice, i);
    }
}

/// The notes' 8-byte node array.
#[derive(Clone, Debug, Default)]
pub struct CompactLayout {
    nodes: Vec<KdNode>,
}

impl CompactLayout {
    /// The raw node array.
    pub fn nodes(&self) -> &[KdNode] {
        &self.nodes
    }
}

impl KdLayout for CompactLayout {
    const NAME: &'static str = "compact";
    const INLINE_SINGLE: bool = true;
    const NODE_BYTES: usize = std::mem::size_of::<KdNode>();

    fn new() -> Self {
        CompactLayout { nodes: Vec::new() }
    }

    fn push_inner(&mut self, axis: usize, split: f32) -> u32 {
        self.nodes.push(KdNode::inner(axis, split, 0));
        (self.nodes.len() - 1) as u32
    }

    fn set_right(&mut self, node: u32, right: u32) {
        self.nodes[node as usize].b = right;
    }

    fn push_leaf(&mut self, count: u32, index: u32) -> u32 {
        self.nodes.push(KdNode::leaf(count, index));
        (self.nodes.len() - 1) as u32
    }

    fn len(&self) -> usize {
        self.nodes.len()
    }

    #[inline(always)]
    fn view(&self, i: u32) -> NodeView {
        let n = self.nodes[i as usize];
        if n.is_leaf() {
            NodeView::Leaf {
                count: n.count(),
                index: n.index(),
            }
        } else {
            NodeView::Inner {
                axis: n.axis(),
                split: n.split(),
                left: i + 1,
                right: n.right(),
            }
        }
    }

    #[inline(always)]
    fn prefetch(&self, i: u32) {
        prefetch_index(&self.nodes, i);
    }
}

/// The naive 24-byte node array.
#[derive(Clone, Debug, Default)]
pub struct WideLayout {
    nodes: Vec<WideNode>,
}

impl WideLayout {
    /// The raw node array.
    pub fn nodes(&self) -> &[WideNode] {
        &self.nodes
    }
}

impl KdLayout for WideLayout {
    const NAME: &'static str = "wide";
    const INLINE_SINGLE: bool = false;
    const NODE_BYTES: usize = std::mem::size_of::<WideNode>();

    fn new() -> Self {
        WideLayout { nodes: Vec::new() }
    }

    fn push_inner(&mut self, axis: usize, split: f32) -> u32 {
        let i = self.nodes.len() as u32;
        self.nodes.push(WideNode {
            split,
            axis: axis as u32,
            left: i + 1,
            right: 0,
            first: 0,
            count: 0,
        });
        i
    }

    fn set_right(&mut self, node: u32, right: u32) {
        self.nodes[node as usize].right = right;
    }

    fn push_leaf(&mut self, count: u32, index: u32) -> u32 {
        let i = self.nodes.len() as u32;
        self.nodes.push(WideNode {
            split: 0.0,
            axis: 3,
            left: 0,
            right: 0,
            first: index,
            count,
        });
        i
    }

    fn len(&self) -> usize {
        self.nodes.len()
    }

    #[inline(always)]
    fn view(&self, i: u32) -> NodeView {
        let n = &self.nodes[i as usize];
        if n.axis == 3 {
            NodeView::Leaf {
                count: n.count,
                index: n.first,
            }
        } else {
            NodeView::Inner {
                axis: n.axis as usize,
                split: n.split,
                left: n.left,
                right: n.right,
            }
        }
    }

    #[inline(always)]
    fn prefetch(&self, i: u32) {
        prefetch_index(&self.nodes, i);
    }
}

/// Check a leaf count fits the 30-bit field.
pub(crate) fn check_leaf_count(count: usize) -> Result<u32, BuildError> {
    if count > MAX_LEAF_PRIMS as usize {
        return Err(BuildError::BadParam {
            key: "min_prims".into(),
            value: count.to_string(),
            reason: format!(
                "a leaf would hold {count} references; the 8-byte node allows {MAX_LEAF_PRIMS}"
            ),
        });
    }
    Ok(count as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn node_is_8_bytes() {
        assert_eq!(std::mem::size_of::<KdNode>(), 8);
        assert_eq!(std::mem::align_of::<KdNode>(), 8);
        assert_eq!(std::mem::size_of::<WideNode>(), 24);
    }

    #[test]
    fn flags_and_fields_roundtrip() {
        for axis in 0..3 {
            let s = nearest_representable(axis, 1.5);
            assert!(is_representable(axis, s));
            let n = KdNode::inner(axis, s, 77);
            assert!(!n.is_leaf());
            assert_eq!(n.axis(), axis);
            assert_eq!(n.split().to_bits(), s.to_bits());
            assert_eq!(n.right(), 77);
            assert_eq!(n.raw().0 & 3, axis as u32 + 1);
        }
        let l = KdNode::leaf(MAX_LEAF_PRIMS, 5);
        assert!(l.is_leaf());
        assert_eq!(l.count(), MAX_LEAF_PRIMS);
        assert_eq!(l.index(), 5);
        assert_eq!(KdNode::leaf(0, 0).count(), 0);
    }

    #[test]
    fn quantisation_stays_close_and_inside() {
        for &s in &[
            0.0f32,
            -0.0,
            1.0,
            -1.0,
            0.5,
            1e-30,
            -3.75e7,
            123.456,
            f32::MAX,
        ] {
            for axis in 0..3 {
                let q = nearest_representable(axis, s);
                assert!(is_representable(axis, q), "{s} axis {axis} -> {q}");
                // 2 ulps, or 3 denormal steps next to zero (the sign bit breaks the pattern).
                let max = if s.abs() < f32::MIN_POSITIVE { 3 } else { 2 };
                assert!(crate::ulp::ulp_distance(q, s) <= max, "{s} -> {q}");
                // The traversal's slab around the stored value covers the builder's plane twice over.
                assert!(
                    (q as f64 - s as f64).abs() * 2.0 <= plane_fuzz(q) as f64,
                    "{s} -> {q}"
                );
            }
        }
        // Strictly inside, or none for a cell of two ulps.
        let lo = 1.0f32;
        let hi = lo.next_up().next_up();
        let n = (0..3)
            .filter(|&a| representable_in(a, lo.next_up(), lo, hi).is_some())
            .count();
        assert_eq!(
            n, 1,
            "exactly one axis flag matches the single interior float"
        );
        assert_eq!(representable_in(0, 0.5, 0.5, 0.5), None);
        assert!(representable_in(0, 0.5, 0.0, 1.0).is_some_and(|x| x > 0.0 && x < 1.0));
    }

    #[test]
    fn layouts_decode_the_same() {
        let mut c = CompactLayout::new();
        let mut w = WideLayout::new();
        let s = nearest_representable(1, 2.0);
        for l in [&mut c as &mut dyn Push, &mut w] {
            let r = l.inner(1, s);
            l.leaf(1, 42);
            let leaf = l.leaf(3, 9);
            l.right(r, leaf);
        }
        for i in 0..3 {
            let (vc, vw) = (c.view(i), w.view(i));
            match (vc, vw) {
                (NodeView::Leaf { count: 1, index: a }, NodeView::Leaf { count: 1, index: b }) => {
                    assert_eq!((a, b), (42, 42));
                }
                _ => assert_eq!(vc, vw),
            }
        }
    }

    trait Push {
        fn inner(&mut self, a: usize, s: f32) -> u32;
        fn leaf(&mut self, c: u32, i: u32) -> u32;
        fn right(&mut self, n: u32, r: u32);
    }
    impl<L: KdLayout> Push for L {
        fn inner(&mut self, a: usize, s: f32) -> u32 {
            self.push_inner(a, s)
        }
        fn leaf(&mut self, c: u32, i: u32) -> u32 {
            self.push_leaf(c, i)
        }
        fn right(&mut self, n: u32, r: u32) {
            self.set_right(n, r)
        }
    }
}
