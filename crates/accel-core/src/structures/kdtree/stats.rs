//! kd-tree statistics (nodes, leaves, references, bytes, depths, SAH cost) and the structural
//! check `validate()`.

use super::clip::clipped_bounds;
use super::flatten::MAX_DEPTH;
use super::node::{is_representable, plane_fuzz, KdLayout, NodeView, MAX_LEAF_PRIMS};
use super::KdTree;
use crate::accel::BuildStats;
use crate::geom::Aabb;
use crate::kernel::Kernel;
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Statistics of a built kd-tree.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct KdStats {
    /// All nodes (inner + leaves).
    pub nodes: u64,
    /// Inner nodes.
    pub inner: u64,
    /// Leaves.
    pub leaves: u64,
    /// Leaves without primitives.
    pub empty_leaves: u64,
    /// Primitive references (sum of leaf counts).
    pub references: u64,
    /// Maximum leaf depth (root = 0).
    pub max_depth: u32,
    /// Mean leaf depth.
    pub mean_leaf_depth: f64,
    /// SAH cost: Σ_inner t_t·SA(cell)/SA(root) + Σ_leaves t_i·n·SA(cell)/SA(root) (None for a root of zero area).
    pub sah_cost: Option<f64>,
    /// Bytes of the node array.
    pub node_bytes: u64,
    /// Bytes of the reference arrays (ids and the leaf-order triangle packs). Leaves of one
    /// primitive (8-byte node) read the scene's own mesh, so there is no further triangle copy.
    pub reference_bytes: u64,
    /// Bytes of the stackless DFS array (0 unless built).
    pub dfs_bytes: u64,
    /// Bytes of the 4-ary node array of `traversal=quad` / `shadow=quad` (0 unless built).
    pub quad_bytes: u64,
    /// Inner nodes whose split is stored as the nearest representable value (0 for the naive build).
    pub inexact_splits: u64,
}

impl KdStats {
    /// The common [`BuildStats`] (bytes = all of the structure's arrays).
    pub fn build_stats(&self) -> BuildStats {
        BuildStats {
            nodes: self.nodes,
            leaves: self.leaves,
            empty_leaves: self.empty_leaves,
            references: self.references,
            bytes: self.node_bytes + self.reference_bytes + self.dfs_bytes + self.quad_bytes,
            max_depth: self.max_depth,
            mean_leaf_depth: self.mean_leaf_depth,
            sah_cost: self.sah_cost,
        }
    }
}

/// Surface area in f64 (from the f32 extents).
fn area(b: &Aabb) -> f64 {
    if b.is_empty() {
        return 0.0;
    }
    let e = (b.max - b.min).as_dvec3();
    2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
}

#[inline]
fn children_cells(cell: &Aabb, axis: usize, split: f32) -> (Aabb, Aabb) {
    let mut l = *cell;
    l.max[axis] = split;
    let mut r = *cell;
    r.min[axis] = split;
    (l, r)
}

/// The cell shrunk by a few ulps of its coordinates on every axis: a triangle whose clipped part
/// meets it reaches into the cell's interior (overlaps with non-zero measure).
fn interior(cell: &Aabb) -> Aabb {
    let mag = cell.min.abs().max(cell.max.abs()).max(cell.max - cell.min);
    let pad = mag * (1.0 / 1_048_576.0) + Vec3::splat(f32::MIN_POSITIVE);
    Aabb::new(cell.min + pad, cell.max - pad)
}

impl<K: Kernel, L: KdLayout> KdTree<K, L> {
    /// Statistics of the tree (computed from the node array).
    pub fn kd_stats(&self) -> KdStats {
        let mut s = KdStats {
            node_bytes: (self.layout.len() * L::NODE_BYTES) as u64,
            reference_bytes: (self.ref_ids.len() * 4
                + self.packs.len() * std::mem::size_of::<crate::kernel::Tri4>())
                as u64,
            dfs_bytes: (self.dfs.len() * std::mem::size_of::<super::DfsNode>()) as u64,
            quad_bytes: self.quad.bytes(),
            inexact_splits: self.inexact_splits as u64,
            ..KdStats::default()
        };
        if self.layout.is_empty() {
            return s;
        }
        let (ct, ci) = (
            self.params.cost_traverse as f64,
            self.params.cost_intersect as f64,
        );
        let root_sa = area(&self.root);
        let mut cost = 0.0f64;
        let mut depth_sum = 0u64;
        let mut stack = vec![(0u32, self.root, 0u32)];
        while let Some((i, cell, depth)) = stack.pop() {
            s.nodes += 1;
            let sa = area(&cell);
            match self.layout.view(i) {
                NodeView::Inner {
                    axis,
                    split,
                    left,
                    right,
                } => {
                    s.inner += 1;
                    cost += ct * sa;
                    let (lc, rc) = children_cells(&cell, axis, split);
                    stack.push((right, rc, depth + 1));
                    stack.push((left, lc, depth + 1));
                }
                NodeView::Leaf { count, .. } => {
                    s.leaves += 1;
                    s.empty_leaves += (count == 0) as u64;
                    s.references += count as u64;
                    s.max_depth = s.max_depth.max(depth);
                    depth_sum += depth as u64;
                    cost += ci * count as f64 * sa;
                }
            }
        }
        s.mean_leaf_depth = depth_sum as f64 / s.leaves.max(1) as f64;
        s.sah_cost = (root_sa > 0.0).then(|| cost / root_sa);
        s
    }

    /// Check the structural invariants; `Err` names the first violation and where it is.
    ///
    /// Checked: the node array is one tree in DFS pre-order (the left child directly after its
    /// parent, the right child after the left subtree, every node reached once); split axes and
    /// values valid, representable in the 8-byte node and inside their cell (up to the plane
    /// fuzz); leaf counts within
    /// 30 bits, reference offsets contiguous and covering the reference array exactly; primitive
    /// ids in range and ascending within a leaf; the leaf-order triangle copies equal the scene's
    /// triangles; depth within the traversal stack; the stackless DFS array (if built) matches the
    /// subtree boxes and ends; and every primitive is referenced by every leaf whose cell its
    /// clipped triangle overlaps with non-zero measure (reaches into the cell's interior).
    pub fn validate_tree(&self) -> Result<(), String> {
        let n = self.layout.len();
        let soup = self.scene.triangle_soup();
        let ntris = soup.len();
        if n == 0 {
            return Err("empty node array".into());
        }
        if ntris != self.scene.num_triangles() {
            return Err(format!(
                "{ntris} triangles copied, the scene has {}",
                self.scene.num_triangles()
            ));
        }
        // Pre-order walk with an expected index: proves the layout is one tree in DFS order.
        let mut next = 0u32;
        let mut ref_cursor = 0usize;
        let mut leaves: Vec<(u32, Aabb)> = Vec::new();
        let mut stack = vec![(0u32, self.root, 0u32)];
        while let Some((i, cell, depth)) = stack.pop() {
            if i != next {
                return Err(format!(
                    "node {i} reached where node {next} was expected (not DFS pre-order)"
                ));
            }
            if i as usize >= n {
                return Err(format!("child index {i} out of range (nodes: {n})"));
            }
            next += 1;
            match self.layout.view(i) {
                NodeView::Inner {
                    axis,
                    split,
                    left,
                    right,
                } => {
                    if axis > 2 {
                        return Err(format!("node {i}: split axis {axis}"));
                    }
                    if !is_representable(axis, split) {
                        return Err(format!("node {i}: split {split:e} (axis {axis}) not representable in the 8-byte node"));
                    }
                    // Inside the cell, up to the plane fuzz of the stored values (a builder's
                    // plane may lie that far from the stored one, see `node`).
                    let (lo, hi) = (cell.min[axis], cell.max[axis]);
                    let tol = plane_fuzz(split) + plane_fuzz(lo).max(plane_fuzz(hi));
                    if !(split >= lo - tol && split <= hi + tol) {
                        return Err(format!(
                            "node {i}: split {split:e} on axis {axis} outside its cell [{:e}, {:e}]",
                            cell.min[axis], cell.max[axis]
                        ));
                    }
                    if left != i + 1 {
                        return Err(format!(
                            "node {i}: left child {left} is not directly after its parent"
                        ));
                    }
                    if right as usize >= n || right <= left {
                        return Err(format!(
                            "node {i}: right child {right} out of range (nodes: {n}, left: {left})"
                        ));
                    }
                    if depth + 1 > MAX_DEPTH {
                        return Err(format!(
                            "node {i}: children at depth {} exceed the stack depth {MAX_DEPTH}",
                            depth + 1
                        ));
                    }
                    let (lc, rc) = children_cells(&cell, axis, split);
                    stack.push((right, rc, depth + 1));
                    stack.push((left, lc, depth + 1));
                }
                NodeView::Leaf { count, index } => {
                    if count > MAX_LEAF_PRIMS {
                        return Err(format!("leaf {i}: count {count} exceeds 30 bits"));
                    }
                    if !(L::INLINE_SINGLE && count == 1) {
                        if index as usize != ref_cursor {
                            return Err(format!("leaf {i}: reference offset {index}, expected {ref_cursor} (not contiguous)"));
                        }
                        ref_cursor += (count as usize).div_ceil(4) * 4;
                        if ref_cursor > self.ref_ids.len() {
                            return Err(format!(
                                "leaf {i}: references {index}..{ref_cursor} beyond the array ({})",
                                self.ref_ids.len()
                            ));
                        }
                    }
                    let prims = self.leaf_prims(count, index);
                    let prims = prims.as_slice();
                    if let Some(&p) = prims.iter().find(|&&p| p as usize >= ntris) {
                        return Err(format!(
                            "leaf {i}: primitive id {p} out of range (triangles: {ntris})"
                        ));
                    }
                    if let Some(w) = prims.windows(2).find(|w| w[0] >= w[1]) {
                        return Err(format!(
                            "leaf {i}: primitive ids not strictly ascending ({} then {})",
                            w[0], w[1]
                        ));
                    }
                    leaves.push((i, cell));
                }
            }
        }
        if next as usize != n {
            return Err(format!(
                "{} of {n} nodes are not reachable from the root",
                n - next as usize
            ));
        }
        if ref_cursor != self.ref_ids.len() || self.packs.len() * 4 != self.ref_ids.len() {
            return Err(format!(
                "leaves use {ref_cursor} reference slots; the id array has {}, the packs {}",
                self.ref_ids.len(),
                self.packs.len() * 4
            ));
        }
        for (k, &id) in self.ref_ids.iter().enumerate() {
            let tri = self.packs[k / 4].tri(k % 4);
            let s = &soup[id as usize];
            if tri
                .iter()
                .zip(s)
                .any(|(a, b)| a.to_array().map(f32::to_bits) != b.to_array().map(f32::to_bits))
            {
                return Err(format!(
                    "reference {k}: triangle copy differs from scene triangle {id}"
                ));
            }
        }
        if !self.dfs.is_empty() && self.dfs != self.make_dfs_from(&soup) {
            return Err(
                "stackless DFS array does not match the tree's boxes and subtree ends".into(),
            );
        }
        if !self.quad.nodes.is_empty()
            && super::quad::QuadTree::build(&self.layout).ok().as_ref() != Some(&self.quad)
        {
            return Err("4-ary node array does not match the binary tree".into());
        }
        // Coverage: descend with every triangle through the cells it touches.
        for (id, tri) in soup.iter().enumerate() {
            self.check_coverage(id as u32, tri)?;
        }
        Ok(())
    }

    fn check_coverage(&self, id: u32, tri: &[Vec3; 3]) -> Result<(), String> {
        let mut stack = vec![(0u32, self.root)];
        while let Some((i, cell)) = stack.pop() {
            if clipped_bounds(tri, &cell).is_empty() {
                continue;
            }
            match self.layout.view(i) {
                NodeView::Inner {
                    axis,
                    split,
                    left,
                    right,
                } => {
                    let (lc, rc) = children_cells(&cell, axis, split);
                    stack.push((right, rc));
                    stack.push((left, lc));
                }
                NodeView::Leaf { count, index } => {
                    if self
                        .leaf_prims(count, index)
                        .as_slice()
                        .binary_search(&id)
                        .is_ok()
                    {
                        continue;
                    }
                    let inner = interior(&cell);
                    if !inner.is_empty() && !clipped_bounds(tri, &inner).is_empty() {
                        return Err(format!(
                            "primitive {id} overlaps the cell of leaf {i} ({:?} .. {:?}) but is not referenced there",
                            cell.min, cell.max
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}
