//! From the builder's [`BuildNode`] tree to the node array of a layout, the reference arrays
//! (primitive ids in leaf order and the leaves' triangles packed four to a [`Tri4`]) and, for the
//! stackless shadow traversal, the DFS array of per-node boxes and skip pointers.
//!
//! **Leaf layout.** A leaf with `n` references owns `⌈n/4⌉` consecutive packs; its reference
//! offset is a multiple of 4 (pack `offset/4` is its first), and the id array is padded to the same
//! groups of four (padding lanes repeat the leaf's last id and triangle and are never tested). The
//! packs are copies of the scene's triangles in leaf order, tested four at a time by the kernel's
//! 4-wide first stage ([`crate::kernel::Kernel::edges4`]); with the 8-byte node a leaf of one
//! primitive stores its id in the node and is tested from the scene's own mesh instead (no
//! triangle copy indexed by id is kept).

use super::node::{
    check_leaf_count, is_representable, nearest_representable, plane_fuzz, KdLayout,
};
use super::BuildNode;
use crate::accel::BuildError;
use crate::geom::Aabb;
use crate::kernel::Tri4;
use glam::Vec3;

/// Deepest tree the fixed-size traversal stack supports.
pub const MAX_DEPTH: u32 = 64;

/// One node of the stackless DFS array: a box around the geometry of the node's subtree and the
/// index of the node after its subtree (its skip pointer). Index `i` here is node `i` of the
/// layout (pre-order = DFS order). An empty subtree has an inverted (empty) box.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct DfsNode {
    /// Box lower corner.
    pub min: [f32; 3],
    /// Box upper corner.
    pub max: [f32; 3],
    /// Index of the first node after this node's subtree.
    pub skip: u32,
}

const _: () = assert!(std::mem::size_of::<DfsNode>() == 28);

/// A flattened tree.
pub struct Flat<L: KdLayout> {
    /// The node array.
    pub layout: L,
    /// Primitive id of each reference, in leaf order, each leaf padded to a multiple of 4.
    pub ref_ids: Vec<u32>,
    /// The references' triangles, four to a pack, in the same order (`ref_ids.len() / 4` packs).
    pub packs: Vec<Tri4>,
    /// Maximum leaf depth.
    pub depth: u32,
    /// Inner nodes whose split is stored as the nearest representable value instead of the
    /// builder's (see [`super::node`]: traversal treats planes as fuzzy by [`plane_fuzz`]).
    pub inexact: usize,
}

fn bad(reason: String) -> BuildError {
    BuildError::BadParam {
        key: "build".into(),
        value: "tree".into(),
        reason,
    }
}

/// Flatten `tree` into layout `L`; leaf references are checked against `tris.len()`.
/// A split the 8-byte node cannot store ([`is_representable`]) is stored as the nearest value it
/// can ([`nearest_representable`], at most 2 ulps away, within [`plane_fuzz`]) in both layouts,
/// so both describe the same tree.
pub fn flatten<L: KdLayout>(tree: &BuildNode, tris: &[[Vec3; 3]]) -> Result<Flat<L>, BuildError> {
    let mut f = Flat {
        layout: L::new(),
        ref_ids: Vec::new(),
        packs: Vec::new(),
        depth: 0,
        inexact: 0,
    };
    rec(&mut f, tree, tris, 0)?;
    Ok(f)
}

fn rec<L: KdLayout>(
    f: &mut Flat<L>,
    node: &BuildNode,
    tris: &[[Vec3; 3]],
    depth: u32,
) -> Result<u32, BuildError> {
    if f.layout.len() >= u32::MAX as usize - 1 {
        return Err(bad("more than 2^32 - 2 nodes".into()));
    }
    match node {
        BuildNode::Leaf { prims } => {
            if depth > MAX_DEPTH {
                return Err(bad(format!(
                    "leaf at depth {depth} exceeds the traversal stack depth {MAX_DEPTH}"
                )));
            }
            f.depth = f.depth.max(depth);
            if let Some(&p) = prims.iter().find(|&&p| p as usize >= tris.len()) {
                return Err(bad(format!(
                    "leaf references primitive {p}, the scene has {}",
                    tris.len()
                )));
            }
            let count = check_leaf_count(prims.len())?;
            if L::INLINE_SINGLE && count == 1 {
                Ok(f.layout.push_leaf(1, prims[0]))
            } else {
                let off = u32::try_from(f.ref_ids.len())
                    .map_err(|_| bad("more than 2^32 references".into()))?;
                for chunk in prims.chunks(4) {
                    let last = chunk[chunk.len() - 1];
                    f.ref_ids
                        .extend((0..4).map(|l| chunk.get(l).copied().unwrap_or(last)));
                    let mut t = [tris[last as usize]; 4];
                    for (slot, &p) in t.iter_mut().zip(chunk) {
                        *slot = tris[p as usize];
                    }
                    f.packs.push(Tri4::pack(&t[..chunk.len()]));
                }
                Ok(f.layout.push_leaf(count, off))
            }
        }
        BuildNode::Inner {
            axis,
            split,
            children,
        } => {
            let axis = *axis as usize;
            if axis > 2 {
                return Err(bad(format!("split axis {axis} (must be 0, 1 or 2)")));
            }
            if !split.is_finite() {
                return Err(bad(format!("split {split} on axis {axis} is not finite")));
            }
            let stored = if is_representable(axis, *split) {
                *split
            } else {
                f.inexact += 1;
                nearest_representable(axis, *split)
            };
            let i = f.layout.push_inner(axis, stored);
            rec(f, &children[0], tris, depth + 1)?;
            let r = rec(f, &children[1], tris, depth + 1)?;
            f.layout.set_right(i, r);
            Ok(i)
        }
    }
}

/// Build the stackless DFS array of a flattened layout with root cell `root`: per node the skip
/// pointer and a box, the union over the leaves below it of their triangles' boxes intersected
/// with the leaf cell padded by [`plane_fuzz`] (tighter than the cell, so empty space is skipped;
/// [`Aabb::EMPTY`] for an empty subtree). It contains every point of a referenced triangle inside
/// the builder's leaf cell.
/// `prims(count, index)` gives a leaf's primitive ids, `tris` the triangles by id.
pub fn dfs_array<L: KdLayout>(
    layout: &L,
    root: Aabb,
    fat: f32,
    prims: impl Fn(u32, u32) -> Vec<u32>,
    tris: &[[Vec3; 3]],
) -> Vec<DfsNode> {
    let empty = DfsNode {
        min: Aabb::EMPTY.min.to_array(),
        max: Aabb::EMPTY.max.to_array(),
        skip: 0,
    };
    let mut out = vec![empty; layout.len()];
    struct Ctx<'a, L, F> {
        l: &'a L,
        prims: F,
        tris: &'a [[Vec3; 3]],
        fat: f32,
    }
    // Returns the subtree's box; skip pointers: the left child skips to the right child, the
    // right child to its parent's skip.
    fn go<L: KdLayout, F: Fn(u32, u32) -> Vec<u32>>(
        c: &Ctx<L, F>,
        out: &mut [DfsNode],
        i: u32,
        cell: Aabb,
        skip: u32,
    ) -> Aabb {
        let b = match c.l.view(i) {
            super::node::NodeView::Inner {
                axis,
                split,
                left,
                right,
            } => {
                let mut lc = cell;
                lc.max[axis] = split;
                let mut rc = cell;
                rc.min[axis] = split;
                let lb = go(c, out, left, lc, right);
                let rb = go(c, out, right, rc, skip);
                lb.union(rb)
            }
            // The triangle's box within the cell: contains the clipped triangle, cheaper than clipping.
            // The cell is padded by the plane fuzz: a builder's plane may lie that far beyond
            // the stored one, and the leaf then holds geometry up to the builder's plane.
            super::node::NodeView::Leaf { count, index } => {
                // Both boxes are enlarged by the fat width, since a kernel may accept a hit
                // point a few ulps outside its triangle (and so outside the triangle's box).
                let fat = Vec3::splat(c.fat);
                let pad = |v: Vec3| Vec3::new(plane_fuzz(v.x), plane_fuzz(v.y), plane_fuzz(v.z));
                let padded = Aabb::new(
                    cell.min - pad(cell.min) - fat,
                    cell.max + pad(cell.max) + fat,
                );
                (c.prims)(count, index)
                    .iter()
                    .map(|&p| {
                        let t = &c.tris[p as usize];
                        Aabb::new(
                            t[0].min(t[1]).min(t[2]) - fat,
                            t[0].max(t[1]).max(t[2]) + fat,
                        )
                        .intersection(padded)
                    })
                    .filter(|b| !b.is_empty())
                    .fold(Aabb::EMPTY, Aabb::union)
            }
        };
        let b = if b.is_empty() { Aabb::EMPTY } else { b };
        out[i as usize] = DfsNode {
            min: b.min.to_array(),
            max: b.max.to_array(),
            skip,
        };
        b
    }
    if !layout.is_empty() {
        let c = Ctx {
            l: layout,
            prims,
            tris,
            fat,
        };
        go(&c, &mut out, 0, root, layout.len() as u32);
    }
    out
}
