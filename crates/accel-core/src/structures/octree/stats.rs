//! Octree statistics and the structural check `validate()`.

use super::builder::{possible_slots, split_lists, Pending, ALL_AXES};
use super::node::{child_cell, mid_planes, OctNode};
use super::params::Placement;
use super::Octree;
use crate::accel::BuildStats;
use crate::geom::Aabb;
use crate::kernel::Kernel;
use serde::{Deserialize, Serialize};

/// Statistics of a built octree.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OctreeStats {
    /// All nodes (inner + leaves).
    pub nodes: u64,
    /// Inner nodes.
    pub inner: u64,
    /// Leaves.
    pub leaves: u64,
    /// Absent (empty) child slots of inner nodes, plus an empty root leaf: empty space skipped.
    pub empty_children: u64,
    /// References held by leaves.
    pub leaf_references: u64,
    /// References held by inner nodes (`placement=inner`).
    pub inner_references: u64,
    /// Maximum leaf depth (root = 0).
    pub max_depth: u32,
    /// Mean leaf depth.
    pub mean_leaf_depth: f64,
    /// Bytes of the node array.
    pub node_bytes: u64,
    /// Bytes of the reference array (triangle ids).
    pub reference_bytes: u64,
    /// Bytes of the triangle copy indexed by primitive id.
    pub triangle_bytes: u64,
}

impl OctreeStats {
    /// The common [`BuildStats`] (empty_leaves = absent child slots; bytes = all arrays).
    pub fn build_stats(&self) -> BuildStats {
        BuildStats {
            nodes: self.nodes,
            leaves: self.leaves,
            empty_leaves: self.empty_children,
            references: self.leaf_references + self.inner_references,
            bytes: self.node_bytes + self.reference_bytes + self.triangle_bytes,
            max_depth: self.max_depth,
            mean_leaf_depth: self.mean_leaf_depth,
            sah_cost: None,
        }
    }
}

/// Bitwise equality of mid-planes (NaN equals NaN).
fn same_mid(a: &[f32; 3], b: &[f32; 3]) -> bool {
    (0..3).all(|i| a[i].to_bits() == b[i].to_bits() || (a[i].is_nan() && b[i].is_nan()))
}

impl<K: Kernel> Octree<K> {
    /// Statistics of the built tree.
    pub fn octree_stats(&self) -> OctreeStats {
        let mut s = OctreeStats {
            node_bytes: (self.nodes.len() * std::mem::size_of::<OctNode>()) as u64,
            reference_bytes: (self.ref_ids.len() * super::builder::REF_BYTES) as u64,
            triangle_bytes: std::mem::size_of_val(self.soup.as_slice()) as u64,
            ..Default::default()
        };
        let mut depth_sum = 0u64;
        let mut todo = vec![(0usize, 0u32)];
        while let Some((i, d)) = todo.pop() {
            let n = &self.nodes[i];
            s.nodes += 1;
            if n.is_leaf() {
                s.leaves += 1;
                s.leaf_references += n.count() as u64;
                s.max_depth = s.max_depth.max(d);
                depth_sum += d as u64;
                if n.count() == 0 {
                    s.empty_children += 1;
                }
            } else {
                s.inner += 1;
                s.inner_references += n.count() as u64;
                let present = n.mask().count_ones();
                s.empty_children += (possible_slots(&n.mid).count_ones() - present) as u64;
                for k in 0..present {
                    todo.push(((n.child + k) as usize, d + 1));
                }
            }
        }
        s.mean_leaf_depth = depth_sum as f64 / s.leaves.max(1) as f64;
        s
    }

    /// Check the invariants; `Err` names the first violation.
    pub fn validate_tree(&self) -> Result<(), String> {
        if self.nodes.is_empty() {
            return Err("no root node".into());
        }
        if self.soup.len() != self.scene.num_triangles() {
            return Err(format!(
                "{} triangles copied, scene has {}",
                self.soup.len(),
                self.scene.num_triangles()
            ));
        }
        if let Some(k) = self
            .ref_ids
            .iter()
            .position(|&id| id as usize >= self.soup.len())
        {
            return Err(format!(
                "reference {k} (id {}) out of range",
                self.ref_ids[k]
            ));
        }
        let bounds: Vec<Aabb> = self.soup.iter().map(Aabb::from_points).collect();
        let mut cursor = 0usize;
        let mut visited = 0usize;
        let ids: Vec<Pending> = (0..self.soup.len() as u32).map(|i| (i, ALL_AXES)).collect();
        self.check_node(0, self.root, ids, 0, &bounds, &mut cursor, &mut visited)?;
        if visited != self.nodes.len() {
            return Err(format!(
                "{visited} nodes reachable, {} stored",
                self.nodes.len()
            ));
        }
        if cursor != self.ref_ids.len() {
            return Err(format!(
                "node runs cover {cursor} references, {} stored",
                self.ref_ids.len()
            ));
        }
        Ok(())
    }

    /// Check node `i` with cell `cell` that received `ids` from its parent.
    #[allow(clippy::too_many_arguments)]
    fn check_node(
        &self,
        i: usize,
        cell: Aabb,
        ids: Vec<Pending>,
        depth: u32,
        bounds: &[Aabb],
        cursor: &mut usize,
        visited: &mut usize,
    ) -> Result<(), String> {
        let n = self.nodes.get(i).ok_or(format!("node {i} out of range"))?;
        *visited += 1;
        if depth > self.params.max_depth {
            return Err(format!("node {i} at depth {depth} > max_depth"));
        }
        if n.off as usize != *cursor {
            return Err(format!(
                "node {i}: references at {}, expected {} (depth-first order)",
                n.off, cursor
            ));
        }
        let run = n.off as usize..n.off as usize + n.count() as usize;
        let refs = self
            .ref_ids
            .get(run.clone())
            .ok_or(format!("node {i}: references {run:?} out of range"))?;
        *cursor = run.end;
        if refs.windows(2).any(|w| w[0] >= w[1]) {
            return Err(format!("node {i}: references not strictly ascending"));
        }
        if n.is_leaf() {
            if !refs.iter().copied().eq(ids.iter().map(|p| p.0)) {
                return Err(format!(
                    "leaf {i}: holds {} references, {} triangles reached it",
                    refs.len(),
                    ids.len()
                ));
            }
            return Ok(());
        }
        let mid = mid_planes(&cell);
        if !same_mid(&mid, &n.mid) {
            return Err(format!(
                "node {i}: mid-planes {:?} are not the exact halves {mid:?} of its cell",
                n.mid
            ));
        }
        let possible = possible_slots(&mid);
        let mask = n.mask() as u8;
        if mask & !possible != 0 {
            return Err(format!("node {i}: child of an unsplit axis"));
        }
        let present = mask.count_ones() as usize;
        if n.child as usize <= i || n.child as usize + present > self.nodes.len() {
            return Err(format!(
                "node {i}: children {} +{present} out of range",
                n.child
            ));
        }
        let inner = self.params.placement == Placement::Inner;
        let (lists, kept) = split_lists(&self.soup, bounds, &cell, &mid, self.fat, inner, &ids);
        if refs != kept.as_slice() {
            return Err(format!(
                "node {i}: keeps {} references, {} straddling triangles expected",
                refs.len(),
                kept.len()
            ));
        }
        let mut k = n.child as usize;
        for (s, l) in lists.into_iter().enumerate() {
            let exists = mask & (1 << s) != 0;
            if exists == l.is_empty() {
                return Err(format!(
                    "node {i}: child slot {s} {} but {} triangles overlap it",
                    if exists { "exists" } else { "is absent" },
                    l.len()
                ));
            }
            if !exists {
                continue;
            }
            let cc = child_cell(&cell, &mid, s as u8);
            if !cell.contains_box(&cc) {
                return Err(format!("node {i}: child {s} is not inside its parent"));
            }
            self.check_node(k, cc, l, depth + 1, bounds, cursor, visited)?;
            k += 1;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Octree, OctreeParams};
    use crate::accel::{Accel, Build};
    use crate::kernel::Watertight;
    use std::sync::Arc;

    fn tree() -> Octree<Watertight> {
        let s = Arc::new(crate::procedural::generate("soup:n=300,seed=2").unwrap());
        let p = OctreeParams {
            max_prims: 2,
            ..OctreeParams::default()
        };
        Octree::<Watertight>::build(s, &p).unwrap()
    }

    #[test]
    fn validate_catches_corruptions() {
        let t = tree();
        t.validate().unwrap();
        // A reference dropped from the first leaf that has two.
        let mut a = tree();
        let k = a
            .nodes
            .iter()
            .position(|n| n.is_leaf() && n.count() >= 2)
            .unwrap();
        a.nodes[k].meta -= 1 << 8;
        assert!(a.validate().is_err());
        // A mid-plane moved off the exact half.
        let mut b = tree();
        b.nodes[0].mid[1] = f32::from_bits(b.nodes[0].mid[1].to_bits() + 1);
        assert!(b.validate().unwrap_err().contains("exact halves"));
        // References of a leaf out of order.
        let mut c = tree();
        let n = c.nodes[k];
        c.ref_ids.swap(n.off as usize, n.off as usize + 1);
        assert!(c.validate().unwrap_err().contains("ascending"));
        // A reference to a triangle that does not exist.
        let mut d = tree();
        d.ref_ids[0] = 1_000_000;
        assert!(d.validate().unwrap_err().contains("out of range"));
        // A child index out of range.
        let mut e = tree();
        e.nodes[0].child = e.nodes.len() as u32;
        assert!(e.validate().is_err());
    }
}
