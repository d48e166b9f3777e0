//! The 24-byte octree node and the exact cell arithmetic shared by build, traversal and checks.

use crate::geom::Aabb;

/// One octree node. Inner: the three mid-planes (NaN for an axis that is not split), the index
/// of the first child (the non-empty children follow contiguously in child-index order), the
/// child mask and the references kept at the node (`placement=inner`). Leaf: mask 0 and its run
/// of the reference array.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct OctNode {
    /// Mid-planes x, y, z of an inner node (NaN: axis not split); unused in leaves.
    pub mid: [f32; 3],
    /// Index of the first child (inner nodes).
    pub child: u32,
    /// Offset of the node's references in the reference array.
    pub off: u32,
    /// Child mask in bits 0..8 (bit `s` set: child slot `s` exists; 0 for a leaf), reference
    /// count in bits 8..32.
    pub meta: u32,
}

impl OctNode {
    /// A leaf with `count` references at `off`.
    pub fn leaf(off: u32, count: u32) -> Self {
        OctNode {
            mid: [f32::NAN; 3],
            child: 0,
            off,
            meta: count << 8,
        }
    }

    /// An inner node.
    pub fn inner(mid: [f32; 3], child: u32, mask: u8, off: u32, count: u32) -> Self {
        OctNode {
            mid,
            child,
            off,
            meta: (count << 8) | mask as u32,
        }
    }

    /// The child mask (0 for a leaf).
    #[inline(always)]
    pub fn mask(&self) -> u32 {
        self.meta & 0xff
    }

    /// Whether the node is a leaf.
    #[inline(always)]
    pub fn is_leaf(&self) -> bool {
        self.mask() == 0
    }

    /// Number of references held at the node.
    #[inline(always)]
    pub fn count(&self) -> u32 {
        self.meta >> 8
    }

    /// Index of the child in slot `s` (which must exist): the first child plus the number of
    /// present slots below `s`, by table (the default target has no `popcnt` instruction, and
    /// the bit-trick popcount was a visible part of the traversal profile).
    #[inline(always)]
    pub fn child_index(&self, s: u32) -> u32 {
        self.child + POP8[(self.mask() & ((1 << s) - 1)) as usize] as u32
    }
}

/// Population counts of the bytes.
static POP8: [u8; 256] = {
    let mut t = [0u8; 256];
    let mut i = 0;
    while i < 256 {
        t[i] = (i as u32).count_ones() as u8;
        i += 1;
    }
    t
};

/// The mid-planes of `cell`: `min·0.5 + max·0.5` per axis, NaN where it does not fall strictly
/// inside `(min, max)` (that axis is not split).
#[inline]
pub fn mid_planes(cell: &Aabb) -> [f32; 3] {
    let mut m = [f32::NAN; 3];
    for (a, out) in m.iter_mut().enumerate() {
        let (lo, hi) = (cell.min[a], cell.max[a]);
        let x = lo * 0.5 + hi * 0.5;
        if lo < x && x < hi {
            *out = x;
        }
    }
    m
}

/// The closed cell of child slot `s` (bit `a` set: the upper half on axis `a`) of `cell` with
/// mid-planes `mid`; an unsplit axis (NaN mid) keeps the whole range.
#[inline]
pub fn child_cell(cell: &Aabb, mid: &[f32; 3], s: u8) -> Aabb {
    let mut c = *cell;
    for (a, &m) in mid.iter().enumerate() {
        if m.is_nan() {
            continue;
        }
        if s & (1 << a) != 0 {
            c.min[a] = m;
        } else {
            c.max[a] = m;
        }
    }
    c
}
