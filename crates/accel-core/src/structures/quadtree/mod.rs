//! The quadtree of the notes: the 2-D case of the octree, over the segments of a 2-D scene.
//!
//! The root cell is the segments' 2-D bounding box; a cell holding more than `max_prims`
//! segments (and above `max_depth`) is split at its centre into 4 equal children, child `k`
//! taking the upper half in x when `k & 1` and in y when `k & 2`. Cell bounds are f32 and a
//! child's split coordinate is `0.5·lo + 0.5·hi` computed in f32 — once, at build time — and
//! stored in the node, so the traversal tests exactly the cells the builder filled, and siblings
//! share their boundary bit for bit (the children tile the parent exactly). An axis whose centre
//! rounds onto a cell bound is not split (its upper children stay empty); a cell split on neither
//! axis is a leaf. A segment belongs to a cell when the conservative test
//! [`crate::conservative::seg_overlaps_box`] says it may touch the closed cell.
//!
//! Placements (both from the notes): `leaves` stores a segment in every leaf it touches
//! (references duplicated; the 32-entry mailbox avoids retesting); `inner` keeps a segment that
//! touches more than one child at the inner node and pushes the others down. Each node records
//! which children hold anything in their subtree (`mask`); empty children are never entered.
//!
//! Queries, exactness and the treatment of out-of-plane rays: [`traverse`]. The kernel and the
//! extrusion (which triangle id a hit reports): [`crate::planar`].

pub mod traverse;

use crate::accel::{check_budget, Accel, Build, BuildError, BuildStats, Counters};
use crate::conservative::seg_overlaps_box;
use crate::geom::{Hit, Ray};
use crate::planar::Planar;
use crate::scene::Scene;
use crate::spec::parse_bool;
use crate::spec::{parse_value, ParamSet};
use crate::structures::bruteforce2d::require_planar;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Deepest tree the traversal stack and f32 cell coordinates support (`max_depth` limit).
pub const MAX_DEPTH: u32 = 32;

pub use crate::structures::Placement;

/// Quadtree parameters; every field is settable as `key=value`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct QuadParams {
    /// A cell with at most this many segments is a leaf.
    pub max_prims: u32,
    /// Depth limit (the root is depth 0).
    pub max_depth: u32,
    /// Segment placement.
    pub placement: Placement,
    /// Skip segments this ray already tested (32-entry direct-mapped table).
    pub mailbox: bool,
    /// Memory budget of the build in MiB.
    pub mem_limit: u64,
}

impl Default for QuadParams {
    fn default() -> Self {
        QuadParams {
            max_prims: 8,
            max_depth: 16,
            placement: Placement::Leaves,
            mailbox: true,
            mem_limit: crate::accel::DEFAULT_MEM_LIMIT_MIB,
        }
    }
}

impl ParamSet for QuadParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[
        ("max_prims", "leaf size limit, 1..=1048576 (default 8)"),
        (
            "max_depth",
            "depth limit, 0..=32 (the traversal stack and f32 cells hold 32 levels; default 16)",
        ),
        (
            "placement",
            "leaves|inner: segments only in leaves, or straddlers stay at inner nodes (default leaves)",
        ),
        ("mailbox", "true|false (default true)"),
        (
            "mem_limit",
            "memory budget in MiB, 1..=16777216 (default 8192)",
        ),
    ];
    fn set(&mut self, key: &str, v: &str) -> Result<(), String> {
        let int = |v: &str, lo: u64, hi: u64| -> Result<u64, String> {
            let what = format!("an integer in {lo}..={hi}");
            let x: u64 = parse_value(v, &what)?;
            if x < lo || x > hi {
                return Err(format!("expected {what}"));
            }
            Ok(x)
        };
        match key {
            "max_prims" => self.max_prims = int(v, 1, 1 << 20)? as u32,
            "max_depth" => self.max_depth = int(v, 0, MAX_DEPTH as u64)? as u32,
            "placement" => self.placement = Placement::parse(v)?,
            "mailbox" => self.mailbox = parse_bool(v)?,
            "mem_limit" => self.mem_limit = int(v, 1, 1 << 24)?,
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}

/// Marks a leaf in [`QuadNode::first`].
pub const LEAF: u32 = u32::MAX;

/// One node (32 bytes): its cell, its own segments and its children.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct QuadNode {
    /// Lower corner of the cell.
    pub min: [f32; 2],
    /// Upper corner of the cell.
    pub max: [f32; 2],
    /// Index of the first of the 4 consecutive children, or [`LEAF`].
    pub first: u32,
    /// First of this node's own segment references in the reference array.
    pub start: u32,
    /// Number of own references (ascending segment ids).
    pub count: u32,
    /// Bit `k`: child `k`'s subtree holds at least one reference.
    pub mask: u32,
}

impl QuadNode {
    /// Whether the node is a leaf.
    #[inline(always)]
    pub fn is_leaf(&self) -> bool {
        self.first == LEAF
    }
}

/// The cell of child `k` of `[min, max]`, or `None` when the axis it needs is not split (its
/// centre rounds onto a bound in f32).
pub fn child_cell(min: [f32; 2], max: [f32; 2], k: usize) -> Option<([f32; 2], [f32; 2])> {
    let (mut lo, mut hi) = (min, max);
    for a in 0..2 {
        let mid = 0.5 * min[a] + 0.5 * max[a];
        let split = mid > min[a] && mid < max[a];
        let upper = k >> a & 1 == 1;
        match (split, upper) {
            (true, false) => hi[a] = mid,
            (true, true) => lo[a] = mid,
            (false, false) => {}
            (false, true) => return None,
        }
    }
    Some((lo, hi))
}

/// A quadtree over the segments of a 2-D scene.
pub struct QuadTree {
    scene: Arc<Scene>,
    planar: Arc<Planar>,
    params: QuadParams,
    nodes: Vec<QuadNode>,
    refs: Vec<u32>,
    max_depth: u32,
    leaves: u64,
    empty_leaves: u64,
    leaf_depth_sum: u64,
}

/// Builder state.
struct Builder<'a> {
    segs: &'a [[glam::Vec2; 2]],
    p: &'a QuadParams,
    nodes: Vec<QuadNode>,
    refs: Vec<u32>,
    /// References held in pending lists (for the budget).
    pending: usize,
    max_depth: u32,
    leaves: u64,
    empty_leaves: u64,
    leaf_depth_sum: u64,
}

impl Builder<'_> {
    fn budget(&self, extra_nodes: usize, extra_refs: usize) -> Result<(), BuildError> {
        let bytes = (self.nodes.len() + extra_nodes) * std::mem::size_of::<QuadNode>()
            + (self.refs.len() + self.pending + extra_refs) * 4;
        check_budget(
            &format!("quadtree of {} nodes", self.nodes.len() + extra_nodes),
            bytes as f64,
            "mem_limit",
            self.p.mem_limit,
        )
    }

    fn overlaps(&self, id: u32, min: [f32; 2], max: [f32; 2]) -> bool {
        let [a, b] = self.segs[id as usize];
        seg_overlaps_box(a.to_array(), b.to_array(), min, max)
    }

    /// Fill node `idx` (cell already stored) with `prims` (ascending); returns whether its
    /// subtree holds any reference.
    fn fill(&mut self, idx: usize, prims: Vec<u32>, depth: u32) -> Result<bool, BuildError> {
        let (min, max) = (self.nodes[idx].min, self.nodes[idx].max);
        let cells: Vec<Option<([f32; 2], [f32; 2])>> =
            (0..4).map(|k| child_cell(min, max, k)).collect();
        let splittable = cells.iter().filter(|c| c.is_some()).count() > 1;
        if prims.len() <= self.p.max_prims as usize || depth >= self.p.max_depth || !splittable {
            return Ok(self.leaf(idx, prims, depth));
        }
        let mut own = Vec::new();
        let mut kids: [Vec<u32>; 4] = Default::default();
        for &id in &prims {
            let touched: Vec<usize> = (0..4)
                .filter(|&k| cells[k].is_some_and(|(lo, hi)| self.overlaps(id, lo, hi)))
                .collect();
            match (self.p.placement, touched.len()) {
                (_, 0) => {}
                (Placement::Inner, n) if n > 1 => own.push(id),
                _ => touched.iter().for_each(|&k| kids[k].push(id)),
            }
        }
        if self.p.placement == Placement::Inner && own.len() == prims.len() {
            // Nothing would move down: subdividing only adds empty cells.
            return Ok(self.leaf(idx, prims, depth));
        }
        let moved: usize = kids.iter().map(Vec::len).sum();
        self.budget(4, moved)?;
        // The node's list is consumed: its own references go to `refs`, the rest to the children.
        self.pending = (self.pending + moved).saturating_sub(prims.len());
        drop(prims);
        let first = self.nodes.len();
        for cell in &cells {
            let (lo, hi) = cell.unwrap_or((min, min));
            self.nodes.push(QuadNode {
                min: lo,
                max: hi,
                first: LEAF,
                start: 0,
                count: 0,
                mask: 0,
            });
        }
        let n = &mut self.nodes[idx];
        n.first = first as u32;
        n.start = self.refs.len() as u32;
        n.count = own.len() as u32;
        let any_own = !own.is_empty();
        self.refs.extend(own);
        let mut mask = 0;
        for (k, list) in kids.into_iter().enumerate() {
            if cells[k].is_some() {
                if self.fill(first + k, list, depth + 1)? {
                    mask |= 1 << k;
                }
            } else {
                // An unsplit axis: the child is an empty placeholder, never entered.
                self.leaves += 1;
                self.empty_leaves += 1;
                self.leaf_depth_sum += depth as u64 + 1;
            }
        }
        self.nodes[idx].mask = mask;
        Ok(any_own || mask != 0)
    }

    fn leaf(&mut self, idx: usize, prims: Vec<u32>, depth: u32) -> bool {
        let n = &mut self.nodes[idx];
        n.first = LEAF;
        n.start = self.refs.len() as u32;
        n.count = prims.len() as u32;
        self.pending = self.pending.saturating_sub(prims.len());
        self.leaves += 1;
        self.empty_leaves += prims.is_empty() as u64;
        self.leaf_depth_sum += depth as u64;
        self.max_depth = self.max_depth.max(depth);
        let any = !prims.is_empty();
        self.refs.extend(prims);
        any
    }
}

impl Build for QuadTree {
    type Params = QuadParams;
    fn build(scene: Arc<Scene>, p: &QuadParams) -> Result<Self, BuildError> {
        let planar = require_planar("quadtree", &scene)?;
        let n = planar.len();
        if n > u32::MAX as usize / 2 {
            return Err(BuildError::BadParam {
                key: "scene".into(),
                value: n.to_string(),
                reason: "more segments than 32-bit references hold".into(),
            });
        }
        let mut b = Builder {
            segs: planar.segments(),
            p,
            nodes: Vec::new(),
            refs: Vec::new(),
            pending: n,
            max_depth: 0,
            leaves: 0,
            empty_leaves: 0,
            leaf_depth_sum: 0,
        };
        b.budget(1, 0)?;
        let (min, max) = (planar.min().to_array(), planar.max().to_array());
        b.nodes.push(QuadNode {
            min,
            max,
            first: LEAF,
            start: 0,
            count: 0,
            mask: 0,
        });
        // Every segment lies in the root box (it is their bounding box).
        b.fill(0, (0..n as u32).collect(), 0)?;
        let (nodes, refs) = (b.nodes, b.refs);
        let (max_depth, leaves, empty_leaves, leaf_depth_sum) =
            (b.max_depth, b.leaves, b.empty_leaves, b.leaf_depth_sum);
        Ok(QuadTree {
            scene,
            planar,
            params: *p,
            nodes,
            refs,
            max_depth,
            leaves,
            empty_leaves,
            leaf_depth_sum,
        })
    }
}

impl QuadTree {
    /// The node array (root first; the 4 children of a node are consecutive).
    pub fn nodes(&self) -> &[QuadNode] {
        &self.nodes
    }

    /// The reference array (segment ids).
    pub fn refs(&self) -> &[u32] {
        &self.refs
    }

    /// The parameters it was built with.
    pub fn quad_params(&self) -> &QuadParams {
        &self.params
    }

    /// Set the query-time option (`mailbox`); the tree is unchanged.
    pub fn set_mailbox(&mut self, on: bool) {
        self.params.mailbox = on;
    }

    /// The scene it was built over.
    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }

    fn own(&self, n: &QuadNode) -> &[u32] {
        &self.refs[n.start as usize..(n.start + n.count) as usize]
    }

    /// Structural checks (see [`Accel::validate`]).
    fn check(&self) -> Result<(), String> {
        let segs = self.planar.segments();
        let nn = self.nodes.len();
        if nn == 0 {
            return Err("empty node array".into());
        }
        let root = &self.nodes[0];
        if root.min != self.planar.min().to_array() || root.max != self.planar.max().to_array() {
            return Err("root cell is not the segments' bounding box".into());
        }
        // Node ranges, child cells, masks.
        let mut seen = vec![false; nn];
        let mut stack = vec![(0usize, 0u32)];
        seen[0] = true;
        while let Some((i, depth)) = stack.pop() {
            let n = &self.nodes[i];
            if n.start as usize + n.count as usize > self.refs.len() {
                return Err(format!("node {i}: references out of range"));
            }
            let own = self.own(n);
            if own.windows(2).any(|w| w[0] >= w[1]) {
                return Err(format!("node {i}: references not strictly ascending"));
            }
            if let Some(&bad) = own.iter().find(|&&id| id as usize >= segs.len()) {
                return Err(format!("node {i}: segment {bad} does not exist"));
            }
            if let Some(&id) = own.iter().find(|&&id| {
                let [a, b] = segs[id as usize];
                !seg_overlaps_box(a.to_array(), b.to_array(), n.min, n.max)
            }) {
                return Err(format!("node {i}: segment {id} does not touch its cell"));
            }
            if n.is_leaf() {
                if n.mask != 0 {
                    return Err(format!("leaf {i} has a child mask"));
                }
                continue;
            }
            if self.params.placement == Placement::Leaves && n.count != 0 {
                return Err(format!(
                    "inner node {i} holds segments with placement=leaves"
                ));
            }
            if depth >= MAX_DEPTH {
                return Err(format!("node {i} below the depth limit {MAX_DEPTH}"));
            }
            let f = n.first as usize;
            if f + 4 > nn || f <= i {
                return Err(format!("node {i}: children {f}.. out of range"));
            }
            for k in 0..4 {
                let c = &self.nodes[f + k];
                if seen[f + k] {
                    return Err(format!("node {} reached twice", f + k));
                }
                seen[f + k] = true;
                let has = self.subtree_has_refs(f + k);
                if has != (n.mask >> k & 1 == 1) {
                    return Err(format!("node {i}: mask bit {k} is wrong"));
                }
                match child_cell(n.min, n.max, k) {
                    Some((lo, hi)) if lo == c.min && hi == c.max => {}
                    None if !has && c.is_leaf() => continue,
                    _ => return Err(format!("node {}: not the cell of child {k} of {i}", f + k)),
                }
                stack.push((f + k, depth + 1));
            }
        }
        if let Some(i) = seen.iter().position(|s| !s) {
            return Err(format!("node {i} is not reachable from the root"));
        }
        // Completeness: every segment is referenced at every leaf it touches, or above it.
        for (id, [a, b]) in segs.iter().enumerate() {
            let id = id as u32;
            let mut stack = vec![0usize];
            while let Some(i) = stack.pop() {
                let n = &self.nodes[i];
                if !seg_overlaps_box(a.to_array(), b.to_array(), n.min, n.max) {
                    continue;
                }
                if self.own(n).binary_search(&id).is_ok() {
                    continue;
                }
                if n.is_leaf() {
                    return Err(format!(
                        "segment {id} touches leaf {i} but is referenced neither there nor above"
                    ));
                }
                for k in 0..4 {
                    if child_cell(n.min, n.max, k).is_some() {
                        stack.push(n.first as usize + k);
                    }
                }
            }
        }
        Ok(())
    }

    fn subtree_has_refs(&self, i: usize) -> bool {
        let n = &self.nodes[i];
        n.count > 0 || (!n.is_leaf() && (0..4).any(|k| self.subtree_has_refs(n.first as usize + k)))
    }
}

impl Accel for QuadTree {
    fn name(&self) -> String {
        "quadtree".into()
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(self.params).expect("params serialise")
    }

    fn intersect<C: Counters>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        if self.params.mailbox {
            self.closest::<true, C>(ray, c)
        } else {
            self.closest::<false, C>(ray, c)
        }
    }

    fn occluded<C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
        if self.params.mailbox {
            self.any::<true, C>(ray, c)
        } else {
            self.any::<false, C>(ray, c)
        }
    }

    fn stats(&self) -> BuildStats {
        BuildStats {
            nodes: self.nodes.len() as u64,
            leaves: self.leaves,
            empty_leaves: self.empty_leaves,
            references: self.refs.len() as u64,
            bytes: (self.nodes.len() * std::mem::size_of::<QuadNode>()
                + self.refs.len() * 4
                + self.planar.len() * std::mem::size_of::<[glam::Vec2; 2]>())
                as u64,
            max_depth: self.max_depth,
            mean_leaf_depth: self.leaf_depth_sum as f64 / self.leaves.max(1) as f64,
            sah_cost: None,
        }
    }

    fn validate(&self) -> Result<(), String> {
        self.check()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree(placement: Placement) -> QuadTree {
        let s = Arc::new(crate::procedural::generate("segments2d:n=300,seed=2").unwrap());
        let q = QuadTree::build(
            s,
            &QuadParams {
                placement,
                max_prims: 2,
                ..QuadParams::default()
            },
        )
        .unwrap();
        q.validate().unwrap();
        q
    }

    #[test]
    fn validate_finds_corruption() {
        for placement in [Placement::Leaves, Placement::Inner] {
            // A dropped reference: some leaf (or node) loses a segment it touches.
            let mut q = tree(placement);
            let i = q.nodes.iter().position(|n| n.count > 1).unwrap();
            q.nodes[i].count -= 1;
            let e = q.validate().unwrap_err();
            assert!(e.contains("touches leaf") || e.contains("mask"), "{e}");
            // A wrong child mask.
            let mut q = tree(placement);
            q.nodes[0].mask ^= 1;
            assert!(q.validate().unwrap_err().contains("mask"));
            // A child cell that is not the parent's quarter.
            let mut q = tree(placement);
            let f = q.nodes[0].first as usize;
            q.nodes[f].max[0] = q.nodes[0].max[0];
            assert!(q.validate().unwrap_err().contains("not the cell"));
            // Unsorted references.
            let mut q = tree(placement);
            let i = q.nodes.iter().position(|n| n.count > 1).unwrap();
            let s = q.nodes[i].start as usize;
            q.refs.swap(s, s + 1);
            assert!(q.validate().unwrap_err().contains("ascending"));
        }
    }

    #[test]
    fn child_cells_tile_the_parent() {
        let (lo, hi) = ([0.0f32, 1.0], [3.0f32, 1.0 + 1e-7]);
        // y cannot be split (the centre rounds onto a bound): only the lower children exist.
        assert!(child_cell(lo, hi, 2).is_none() && child_cell(lo, hi, 3).is_none());
        let (a, b) = (
            child_cell(lo, hi, 0).unwrap(),
            child_cell(lo, hi, 1).unwrap(),
        );
        assert_eq!((a.1[0], b.0[0]), (1.5, 1.5));
        assert_eq!((a.0[1], a.1[1]), (lo[1], hi[1]));
    }
}
