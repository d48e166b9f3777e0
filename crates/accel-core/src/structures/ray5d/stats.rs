//! `ray5d` statistics (of the tree as materialised so far) and the structural check.

use super::node::{node_bytes, slots_bytes, Node};
use super::Ray5d;
use crate::accel::BuildStats;
use crate::kernel::Kernel;
use serde::{Deserialize, Serialize};

/// Statistics of the tree as materialised so far (a lazy tree grows while rays are traced).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Ray5dStats {
    /// Materialised nodes (inner + leaves).
    pub nodes: u64,
    /// Nodes with at least one child made.
    pub inner: u64,
    /// Nodes without children (none made yet, never to be split, or refused at the cap).
    pub leaves: u64,
    /// Leaves with no candidate.
    pub empty_leaves: u64,
    /// Candidate references of all materialised nodes.
    pub references: u64,
    /// Candidate references of the leaves.
    pub leaf_references: u64,
    /// Mean candidates per leaf.
    pub mean_leaf_candidates: f64,
    /// Deepest leaf (root = 0).
    pub max_depth: u32,
    /// Mean leaf depth.
    pub mean_leaf_depth: f64,
    /// Bytes of the nodes and candidate lists (the figure the memory cap counts).
    pub tree_bytes: u64,
    /// Bytes of the triangle copy indexed by id.
    pub triangle_bytes: u64,
    /// Splits refused at the memory cap.
    pub refused_at_cap: u64,
}

impl Ray5dStats {
    /// The common [`BuildStats`] (bytes = tree + triangle copy).
    pub fn build_stats(&self) -> BuildStats {
        BuildStats {
            nodes: self.nodes,
            leaves: self.leaves,
            empty_leaves: self.empty_leaves,
            references: self.references,
            bytes: self.tree_bytes + self.triangle_bytes,
            max_depth: self.max_depth,
            mean_leaf_depth: self.mean_leaf_depth,
            sah_cost: None,
        }
    }
}

impl<K: Kernel> Ray5d<K> {
    /// Every materialised node with its children made so far (slot, child), `None` for a node
    /// without child slots.
    fn walk(&self, mut f: impl FnMut(&Node, Option<Vec<(usize, &Node)>>)) {
        let mut todo: Vec<&Node> = self.roots.iter().collect();
        while let Some(n) = todo.pop() {
            let kids: Option<Vec<(usize, &Node)>> = n.slots().map(|slots| {
                slots
                    .iter()
                    .enumerate()
                    .filter_map(|(s, k)| k.get().and_then(|k| k.as_deref()).map(|k| (s, k)))
                    .collect()
            });
            if let Some(k) = &kids {
                todo.extend(k.iter().map(|(_, k)| *k));
            }
            f(n, kids);
        }
    }

    /// Statistics of the tree as materialised now.
    pub fn ray5d_stats(&self) -> Ray5dStats {
        let mut s = Ray5dStats {
            triangle_bytes: std::mem::size_of_val(self.soup.as_slice()) as u64,
            refused_at_cap: self.lazy_now().refused_at_cap,
            ..Default::default()
        };
        let mut depth_sum = 0u64;
        self.walk(|n, kids| {
            s.nodes += 1;
            s.references += n.cands.len() as u64;
            s.tree_bytes += node_bytes(n.cands.len());
            if n.slots().is_some() {
                s.tree_bytes += slots_bytes();
            }
            if kids.as_ref().is_some_and(|k| !k.is_empty()) {
                s.inner += 1;
            } else {
                s.leaves += 1;
                s.leaf_references += n.cands.len() as u64;
                s.empty_leaves += n.cands.is_empty() as u64;
                s.max_depth = s.max_depth.max(n.depth);
                depth_sum += n.depth as u64;
            }
        });
        s.mean_leaf_depth = depth_sum as f64 / s.leaves.max(1) as f64;
        s.mean_leaf_candidates = s.leaf_references as f64 / s.leaves.max(1) as f64;
        s
    }

    /// Check the invariants of the materialised tree; `Err` names the first violation.
    pub fn validate_tree(&self) -> Result<(), String> {
        if self.roots.len() != 6 {
            return Err(format!("{} roots, expected 6", self.roots.len()));
        }
        let n = self.soup.len();
        for (f, r) in self.roots.iter().enumerate() {
            if r.cands.len() != n {
                return Err(format!(
                    "root {f} holds {} candidates, the scene {n}",
                    r.cands.len()
                ));
            }
        }
        let mut err = None;
        let mut bytes = 0u64;
        self.walk(|node, kids| {
            bytes += node_bytes(node.cands.len());
            if node.slots().is_some() {
                bytes += slots_bytes();
            }
            if err.is_some() {
                return;
            }
            if let Some(c) = node.cands.iter().find(|c| c.id as usize >= n) {
                err = Some(format!("candidate id {} out of range", c.id));
                return;
            }
            if node
                .cands
                .windows(2)
                .any(|w| (w[0].key, w[0].id) >= (w[1].key, w[1].id))
            {
                err = Some(format!(
                    "candidates of a node at depth {} not sorted by (key, id)",
                    node.depth
                ));
                return;
            }
            let Some(kids) = kids else { return };
            for (s, k) in kids {
                if k.depth != node.depth + 1 || k.cell != node.cell.child(s) {
                    err = Some(format!(
                        "child {s} at depth {} is not its parent's cell",
                        k.depth
                    ));
                    return;
                }
                // A child's candidates are a subsequence of its parent's.
                let mut it = node.cands.iter();
                if !k.cands.iter().all(|c| it.any(|p| p == c)) {
                    err = Some(format!(
                        "child {s} at depth {} holds a candidate its parent does not",
                        k.depth
                    ));
                    return;
                }
            }
        });
        if let Some(e) = err {
            return Err(e);
        }
        let counted = self.lazy_now().bytes;
        if counted != bytes {
            return Err(format!(
                "the memory counter says {counted} bytes, the tree holds {bytes}"
            ));
        }
        if counted > self.params.max_bytes {
            return Err(format!(
                "{counted} bytes materialised, above max_bytes={}",
                self.params.max_bytes
            ));
        }
        Ok(())
    }
}
