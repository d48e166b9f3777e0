//! Nodes of the 5-D tree, made lazily one child at a time, and the memory cap.
//!
//! A splittable node, when first reached, gets 32 empty child slots; a child's candidate list is
//! made only when a ray reaches that child (by filtering the parent's list with the beam test),
//! so the 31 siblings a ray does not enter cost nothing. The eager build (`lazy=false`) makes
//! every child of every splittable node up front, level by level, with the same code.

use super::beam::{slab_box, tri_overlaps_box_f64, Cell, Face, SatAxes};
use super::beam::{LocalCell, LocalTri};
use super::params::BeamTest;
use super::Ray5d;
use crate::kernel::Kernel;
use glam::DVec3;
use std::sync::atomic::Ordering::Relaxed;
use std::sync::OnceLock;
use std::time::Instant;

/// A candidate of a node: a triangle id and its sort key, the least local `w` of its vertices
/// (exact in f32: a vertex coordinate or its negation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Cand {
    /// The triangle's id.
    pub(crate) id: u32,
    /// Least `w = s·x_k` over its vertices.
    pub(crate) key: f32,
}

/// A child slot: empty until a ray (or the eager build) reaches the child; `Some(None)` when
/// making it was refused at the memory cap (rays then stop at the parent).
pub(crate) type Slot = OnceLock<Option<Box<Node>>>;

/// A node: a 5-D cell of one face, the triangles its beam may meet (sorted by key, ties by id),
/// and its child slots once the node was reached.
pub(crate) struct Node {
    /// The cell (origin box in world coordinates, slope square).
    pub(crate) cell: Cell,
    /// Depth (root = 0).
    pub(crate) depth: u32,
    /// The candidates, sorted by key.
    pub(crate) cands: Box<[Cand]>,
    /// The 32 child slots, made at most once, when a ray first reaches this splittable node
    /// (`Some(None)`: refused at the memory cap, a leaf for good).
    pub(crate) kids: OnceLock<Option<Box<[Slot]>>>,
}

/// Bytes a node with `cands` candidates accounts for.
pub(crate) fn node_bytes(cands: usize) -> u64 {
    (std::mem::size_of::<Node>() + cands * std::mem::size_of::<Cand>()) as u64
}

/// Bytes of a node's 32 child slots.
pub(crate) fn slots_bytes() -> u64 {
    (32 * std::mem::size_of::<Slot>()) as u64
}

impl Node {
    /// A node with no children yet.
    pub(crate) fn new(cell: Cell, depth: u32, cands: Box<[Cand]>) -> Node {
        Node {
            cell,
            depth,
            cands,
            kids: OnceLock::new(),
        }
    }

    /// The child slot of a point `p` (origin) with slopes `u`, `v` inside the cell: bit `i` set
    /// when coordinate `i` is at or above the mid-point.
    #[inline(always)]
    pub(crate) fn slot(&self, p: &[f64; 3], u: f64, v: f64) -> usize {
        let m = self.cell.mid();
        (p[0] >= m[0]) as usize
            | ((p[1] >= m[1]) as usize) << 1
            | ((p[2] >= m[2]) as usize) << 2
            | ((u >= m[3]) as usize) << 3
            | ((v >= m[4]) as usize) << 4
    }

    /// The child slots if this node has them.
    pub(crate) fn slots(&self) -> Option<&[Slot]> {
        self.kids.get().and_then(|k| k.as_deref())
    }
}

impl<K: Kernel> Ray5d<K> {
    /// Whether `n` is split when reached (the stop rules: candidates, depth, size).
    #[inline(always)]
    pub(crate) fn splittable(&self, n: &Node) -> bool {
        n.cands.len() > self.params.max_prims as usize
            && n.depth < self.params.max_depth
            && (self.params.min_size == 0.0 || 0.5f64.powi(n.depth as i32) > self.params.min_size)
    }

    /// Child `s` of the splittable node `n` (face `face`), made now if no thread has made it yet;
    /// `None` if the memory cap refused it (or the node's slots). `in_trace` attributes the work
    /// to tracing in the lazy statistics.
    #[inline]
    pub(crate) fn child<'a>(
        &self,
        face: usize,
        n: &'a Node,
        s: usize,
        in_trace: bool,
    ) -> Option<&'a Node> {
        let slots = n
            .kids
            .get_or_init(|| {
                if self.reserve(slots_bytes()) {
                    Some((0..32).map(|_| OnceLock::new()).collect())
                } else {
                    self.lazy.refused.fetch_add(1, Relaxed);
                    None
                }
            })
            .as_deref()?;
        slots[s]
            .get_or_init(|| {
                let start = Instant::now();
                let c = self.make_child(face, n, s);
                if in_trace {
                    let ns = start.elapsed().as_nanos() as u64;
                    self.lazy.nanos_in_trace.fetch_add(ns, Relaxed);
                    if c.is_some() {
                        self.lazy.made_in_trace.fetch_add(1, Relaxed);
                    }
                }
                c
            })
            .as_deref()
    }

    /// Make child `s` of `n`: the parent's candidates its (fattened) beam keeps, or refuse at the
    /// memory cap.
    fn make_child(&self, face: usize, n: &Node, s: usize) -> Option<Box<Node>> {
        // Refuse before any work when even an empty node would pass the cap.
        if !self.reserve(node_bytes(0)) {
            self.lazy.refused.fetch_add(1, Relaxed);
            return None;
        }
        let f = Face::from_index(face);
        let cell = n.cell.child(s);
        let lc = LocalCell::new(f, &cell, self.eps_o, self.eps_d);
        // The sat test relative to the child's origin centre (local frame), for conditioning.
        let centre = (DVec3::from_array(lc.o_lo) + DVec3::from_array(lc.o_hi)) * 0.5;
        let (rlo, rhi) = (
            DVec3::from_array(lc.o_lo) - centre,
            DVec3::from_array(lc.o_hi) - centre,
        );
        let list: Vec<Cand> = n
            .cands
            .iter()
            .filter(|c| {
                let t = LocalTri::new(f, &self.soup[c.id as usize]);
                let Some((lo, hi)) = slab_box(&t, &lc, self.sl) else {
                    return false;
                };
                match self.params.test {
                    BeamTest::Box => tri_overlaps_box_f64(&t.v, lo, hi),
                    BeamTest::Sat => {
                        let v = t.v.map(|p| p - centre);
                        !SatAxes::new(&v, lc.d_lo, lc.d_hi).separates(rlo, rhi)
                    }
                }
            })
            .copied()
            .collect();
        let extra = (list.len() * std::mem::size_of::<Cand>()) as u64;
        if !self.reserve(extra) {
            self.unreserve(node_bytes(0));
            self.lazy.refused.fetch_add(1, Relaxed);
            return None;
        }
        self.lazy.nodes.fetch_add(1, Relaxed);
        self.lazy.references.fetch_add(list.len() as u64, Relaxed);
        Some(Box::new(Node::new(
            cell,
            n.depth + 1,
            list.into_boxed_slice(),
        )))
    }

    /// Add `bytes` to the materialised total unless that passes the cap; whether it was added.
    /// (An atomic read-modify-write: concurrent splits never pass the cap together.)
    fn reserve(&self, bytes: u64) -> bool {
        self.lazy
            .bytes
            .fetch_update(Relaxed, Relaxed, |cur| {
                let next = cur.checked_add(bytes)?;
                (next <= self.params.max_bytes).then_some(next)
            })
            .is_ok()
    }

    /// Give back a reservation.
    fn unreserve(&self, bytes: u64) {
        self.lazy.bytes.fetch_sub(bytes, Relaxed);
    }

    /// The eager build: make every child of every splittable node, level by level, until the
    /// cap; once something is refused, every slot still empty is refused without work, so
    /// tracing never builds anything in an eagerly built tree.
    pub(crate) fn expand_all(&self) {
        let mut level: Vec<(usize, &Node)> = self.roots.iter().enumerate().collect();
        let mut full = false;
        while !level.is_empty() {
            let mut next = Vec::new();
            for &(face, n) in &level {
                if !self.splittable(n) {
                    continue;
                }
                for s in 0..32 {
                    if full {
                        break;
                    }
                    match self.child(face, n, s, false) {
                        Some(k) => next.push((face, k)),
                        None => full = true,
                    }
                }
            }
            if full {
                // Close every slot (and slot array) nobody made: refused, without work.
                for &(_, n) in level.iter().chain(next.iter()) {
                    if !self.splittable(n) {
                        continue;
                    }
                    if n.kids.set(None).is_ok() {
                        self.lazy.refused.fetch_add(1, Relaxed);
                    }
                    for slot in n.slots().into_iter().flatten() {
                        if slot.set(None).is_ok() {
                            self.lazy.refused.fetch_add(1, Relaxed);
                        }
                    }
                }
                return;
            }
            level = next;
        }
    }
}
