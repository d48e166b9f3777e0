//! SAH kd-tree construction: exact plane sweep in three complexities, binned SAH, and the
//! notes' extra rules (empty-space cut-off, architecture rule, look-ahead).
//!
//! # Cost model
//! cost(leaf) = t_i·N; cost(split) = λ·(t_t + t_i·(p_L·N_L + p_R·N_R)) with
//! p = SA(child)/SA(cell) and λ = 1 − `empty_bonus` when a child is empty, else 1.
//! Candidate planes are the distinct primitive-bound positions strictly inside the cell (a plane
//! on the cell boundary would give a degenerate child). At plane p on axis k, with the
//! primitives' bounds `[lo, hi]` in the cell, N_L = #{lo < p}, N_R = #{hi > p}, and the planar
//! primitives N_P = #{lo = hi = p} are added to the side that gives the lower cost, the left one
//! on a tie (Wald & Havran 2006). The split then sends a primitive left when `hi ≤ p`, right when
//! `lo ≥ p`, planar ones at p to the recorded side, and the others (straddlers) to both.
//!
//! # Same tree in every complexity
//! The best candidate is the lexicographic minimum of (cost, axis, position): lowest cost, then
//! lowest axis, then lowest position; all three exact builders compute the same cost with the
//! same arithmetic from the same (cell, axis, p, N_L, N_R, N_P), so they choose the same planes.
//! Child bounds are the parent's for one-sided primitives and recomputed for straddlers (perfect
//! splits: [`clipped_bounds`] of the triangle to the child cell; otherwise the triangle's box ∩
//! the child cell); a straddler whose clipped part misses a child is dropped from it.
//! - [`BuildAlgo::SahN2`]: for each candidate, N_L, N_R, N_P counted over all primitives.
//! - [`BuildAlgo::SahNlog2n`]: events generated and sorted at every node, then swept.
//! - [`BuildAlgo::SahNlogn`]: events sorted once at the root and kept sorted through splits by
//!   the classify/merge step of Wald & Havran 2006.
//!
//! # Node rules, in order
//! 1. Termination: depth ≥ `max_depth_for(N)`, N ≤ `min_prims`, cell volume < `min_volume` ×
//!    root volume (or a cell of zero surface area) make a leaf.
//! 2. Empty-space cut-off (`empty_cutoff`, the notes' rule): if along some axis a slab of empty
//!    space at a cell side is at least [`EMPTY_CUTOFF_FRACTION`] of the cell's extent on that
//!    axis, cut it off as an empty leaf (the largest fraction first; ties: lowest axis, lower
//!    side first), before any SAH evaluation.
//! 3. Architecture rule (`arch_rule`): if some candidate plane is covered by the polygons lying
//!    in it (see `arch`: clipped areas sum to the cross-section and no two overlap), take it
//!    regardless of its SAH cost; those polygons go to the smaller child (by extent along the
//!    axis; the left one on a tie). Among several covered planes the cheapest by SAH wins.
//! 4. SAH: split at the best candidate if it is cheaper than the leaf. With `lookahead`, the
//!    [`LOOKAHEAD_CANDIDATES`] best candidates are re-scored two levels deep:
//!    λ·(t_t + p_L·C(L) + p_R·C(R)) with C(X) = min(t_i·N_X, best split cost of X), and the best
//!    two-level cost is compared with the leaf cost. (This evaluates each candidate's children
//!    by sorting their events, so a look-ahead build costs O(N log² N).)
//!
//! `build=binned` scores only the `bins − 1` bin boundaries per axis (plus the two tight planes
//! around the primitives, for exact empty-space cuts) at nodes with more than `bins` primitives;
//! smaller nodes have no more exact candidates than bins and are swept exactly (from their
//! primitive list, O(n log n) per node). `build=auto` bins at nodes with more than
//! `auto_threshold` primitives and switches to the O(N log N) sweep (events sorted once at the
//! switch) below. Children of large nodes are built in parallel with `rayon::join`; the
//! result does not depend on the thread count or scheduling.

mod arch;
mod binned;
mod events;
mod n2;

use self::events::{events_of, split_events, sweep, EventSet};
use crate::geom::Aabb;
use crate::scene::Scene;
use crate::structures::kdtree::clip::{clipped_bounds, normalize_zero, triangle_bounds};
use crate::structures::kdtree::params::{BuildAlgo, KdParams};
use crate::structures::kdtree::BuildNode;
use glam::Vec3;

/// Minimum empty-slab size, as a fraction of the cell's extent on that axis, for the
/// empty-space cut-off (`empty_cutoff`).
pub const EMPTY_CUTOFF_FRACTION: f64 = 0.1;

/// Number of best single-level candidates the look-ahead SAH re-scores two levels deep.
pub const LOOKAHEAD_CANDIDATES: usize = 4;

/// Nodes with at least this many primitives build their two children in parallel.
const PAR_MIN_PRIMS: usize = 4096;

/// A primitive with its bounds in the current cell.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PrimB {
    pub prim: u32,
    pub b: Aabb,
}

/// Which child gets the primitives lying in the split plane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Side {
    Left,
    Right,
}

/// A split decision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Split {
    pub axis: usize,
    pub pos: f32,
    pub side: Side,
}

/// t_t, t_i and λ = 1 − empty bonus, in f64.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CostModel {
    ct: f64,
    ci: f64,
    lambda: f64,
}

/// Per-(cell, axis) constants of the surface-area ratios.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AxisGeo {
    min: f64,
    max: f64,
    perim: f64,
    cross: f64,
    inv_half_sa: f64,
}

impl CostModel {
    fn new(p: &KdParams) -> Self {
        CostModel {
            ct: p.cost_traverse as f64,
            ci: p.cost_intersect as f64,
            lambda: 1.0 - p.empty_bonus as f64,
        }
    }

    /// Constants for splitting `cell` along `axis`.
    pub(crate) fn geometry(&self, cell: &Aabb, axis: usize) -> AxisGeo {
        let e = |a: usize| cell.max[a] as f64 - cell.min[a] as f64;
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let perim = e(u) + e(v);
        let cross = e(u) * e(v);
        AxisGeo {
            min: cell.min[axis] as f64,
            max: cell.max[axis] as f64,
            perim,
            cross,
            inv_half_sa: 1.0 / (e(axis) * perim + cross),
        }
    }

    /// (p_L, p_R) of the plane at `p`.
    #[inline]
    fn probs(&self, g: &AxisGeo, p: f32) -> (f64, f64) {
        let el = p as f64 - g.min;
        let er = g.max - p as f64;
        (
            (el * g.perim + g.cross) * g.inv_half_sa,
            (er * g.perim + g.cross) * g.inv_half_sa,
        )
    }

    /// λ·(t_t + t_i·(p_L·N_L + p_R·N_R)).
    #[inline]
    fn split_cost(&self, pl: f64, pr: f64, nl: usize, nr: usize) -> f64 {
        let c = self.ct + self.ci * (pl * nl as f64 + pr * nr as f64);
        if nl == 0 || nr == 0 {
            c * self.lambda
        } else {
            c
        }
    }

    #[inline]
    fn leaf_cost(&self, n: usize) -> f64 {
        self.ci * n as f64
    }
}

/// A scored candidate plane; `nl`/`nr` include the planar primitives on their chosen side.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Candidate {
    cost: f64,
    axis: usize,
    pos: f32,
    side: Side,
    nl: usize,
    nr: usize,
}

impl Candidate {
    /// Score plane `axis = p` with N_L, N_R, N_P, putting the planar ones on the cheaper side.
    #[inline]
    pub(crate) fn evaluate(
        cm: &CostModel,
        g: &AxisGeo,
        axis: usize,
        p: f32,
        nl: usize,
        nr: usize,
        np: usize,
    ) -> Self {
        let (pl, pr) = cm.probs(g, p);
        let cl = cm.split_cost(pl, pr, nl + np, nr);
        if np == 0 {
            return Candidate {
                cost: cl,
                axis,
                pos: p,
                side: Side::Left,
                nl,
                nr,
            };
        }
        let cr = cm.split_cost(pl, pr, nl, nr + np);
        if cl <= cr {
            Candidate {
                cost: cl,
                axis,
                pos: p,
                side: Side::Left,
                nl: nl + np,
                nr,
            }
        } else {
            Candidate {
                cost: cr,
                axis,
                pos: p,
                side: Side::Right,
                nl,
                nr: nr + np,
            }
        }
    }

    /// The fixed total order: lower cost, then lower axis, then lower position.
    #[inline]
    fn better(&self, o: &Candidate) -> bool {
        self.cost < o.cost
            || (self.cost == o.cost
                && (self.axis < o.axis || (self.axis == o.axis && self.pos < o.pos)))
    }

    fn split(&self) -> Split {
        Split {
            axis: self.axis,
            pos: self.pos,
            side: self.side,
        }
    }
}

/// The k best candidates in the fixed order.
#[derive(Debug)]
pub(crate) struct TopK {
    k: usize,
    items: Vec<Candidate>,
}

impl TopK {
    fn new(k: usize) -> Self {
        TopK {
            k,
            items: Vec::with_capacity(k + 1),
        }
    }

    /// Keep `c` if it is among the k best so far.
    #[inline]
    pub(crate) fn offer(&mut self, c: Candidate) {
        if self.k == 1 {
            match self.items.first_mut() {
                Some(b) => {
                    if c.better(b) {
                        *b = c;
                    }
                }
                None => self.items.push(c),
            }
            return;
        }
        if self.items.len() == self.k {
            if !c.better(&self.items[self.k - 1]) {
                return;
            }
            self.items.pop();
        }
        let at = self
            .items
            .iter()
            .position(|x| c.better(x))
            .unwrap_or(self.items.len());
        self.items.insert(at, c);
    }

    fn best(&self) -> Option<&Candidate> {
        self.items.first()
    }
}

/// How a node holds its primitives.
enum Repr {
    /// Primitives with bounds (O(N²), O(N log² N), binned).
    List(Vec<PrimB>),
    /// Sorted per-axis events (O(N log N)).
    Events(EventSet),
}

impl Repr {
    fn len(&self) -> usize {
        match self {
            Repr::List(l) => l.len(),
            Repr::Events(e) => e.n,
        }
    }

    fn prims(&self) -> Vec<u32> {
        match self {
            Repr::List(l) => {
                let mut v: Vec<u32> = l.iter().map(|p| p.prim).collect();
                v.sort_unstable();
                v
            }
            Repr::Events(e) => e.prims(),
        }
    }

    fn bounds(&self) -> Aabb {
        match self {
            Repr::List(l) => l.iter().fold(Aabb::EMPTY, |b, p| b.union(p.b)),
            Repr::Events(e) => e.bounds(),
        }
    }

    fn planar_groups(&self, cell: &Aabb) -> Vec<(usize, f32, Vec<u32>)> {
        match self {
            Repr::Events(e) => e.planar_groups(cell),
            Repr::List(l) => {
                let mut out: Vec<(usize, f32, Vec<u32>)> = Vec::new();
                for a in 0..3 {
                    let mut planar: Vec<(u32, u32)> = l
                        .iter()
                        .filter(|q| {
                            q.b.min[a] == q.b.max[a]
                                && q.b.min[a] > cell.min[a]
                                && q.b.min[a] < cell.max[a]
                        })
                        .map(|q| (events::pos_key(q.b.min[a]), q.prim))
                        .collect();
                    planar.sort_unstable();
                    for (k, prim) in planar {
                        let p = events::key_pos(k);
                        match out.last_mut() {
                            Some((la, lp, prims)) if *la == a && *lp == p => prims.push(prim),
                            _ => out.push((a, p, vec![prim])),
                        }
                    }
                }
                out
            }
        }
    }

    fn count_at(&self, axis: usize, p: f32) -> (usize, usize, usize) {
        match self {
            Repr::Events(e) => e.count_at(axis, p),
            Repr::List(l) => l.iter().fold((0, 0, 0), |(nl, nr, np), q| {
                let (lo, hi) = (q.b.min[axis], q.b.max[axis]);
                (
                    nl + (lo < p) as usize,
                    nr + (hi > p) as usize,
                    np + (lo == p && hi == p) as usize,
                )
            }),
        }
    }
}

/// Which finder a primitive list uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ListFinder {
    N2,
    Sorted,
    Binned,
}

/// Shared, read-only build state.
pub(crate) struct Builder<'a> {
    pub(crate) tris: Vec<[Vec3; 3]>,
    tri_bounds: Vec<Aabb>,
    params: &'a KdParams,
    pub(crate) cost: CostModel,
    pub(crate) n_total: usize,
    max_depth: u32,
    min_prims: usize,
    min_volume: f64,
}

fn split_cell(cell: &Aabb, axis: usize, pos: f32) -> (Aabb, Aabb) {
    let mut l = *cell;
    let mut r = *cell;
    l.max[axis] = pos;
    r.min[axis] = pos;
    (l, r)
}

fn volume(c: &Aabb) -> f64 {
    (0..3).map(|a| c.max[a] as f64 - c.min[a] as f64).product()
}

fn half_area(c: &Aabb) -> f64 {
    let e = |a: usize| c.max[a] as f64 - c.min[a] as f64;
    e(0) * e(1) + e(1) * e(2) + e(2) * e(0)
}

impl<'a> Builder<'a> {
    fn new(scene: &Scene, params: &'a KdParams) -> Self {
        let tris = scene.triangle_soup();
        let tri_bounds = tris.iter().map(triangle_bounds).collect();
        let n = tris.len();
        let root = normalize_zero(scene.bounds());
        Builder {
            tris,
            tri_bounds,
            params,
            cost: CostModel::new(params),
            n_total: n,
            max_depth: params.max_depth_for(n),
            min_prims: params.min_prims.max(1) as usize,
            min_volume: params.min_volume as f64 * volume(&root),
        }
    }

    /// Bounds of straddling primitive `prim` in child cell `cell` (empty if it misses it).
    #[inline]
    pub(crate) fn child_bounds(&self, prim: u32, cell: &Aabb) -> Aabb {
        if self.params.perfect_splits {
            clipped_bounds(&self.tris[prim as usize], cell)
        } else {
            let b = self.tri_bounds[prim as usize].intersection(*cell);
            if b.is_empty() {
                Aabb::EMPTY
            } else {
                b
            }
        }
    }

    fn list_finder(&self, n: usize) -> ListFinder {
        match self.params.build {
            BuildAlgo::SahN2 => ListFinder::N2,
            // Binning only where there are more primitives than bins: below that, the exact
            // candidates are no more numerous than the bin boundaries.
            BuildAlgo::Binned if n > self.params.bins as usize => ListFinder::Binned,
            BuildAlgo::Auto if n > self.params.auto_threshold.max(self.params.bins) as usize => {
                ListFinder::Binned
            }
            _ => ListFinder::Sorted,
        }
    }

    fn find_list(&self, list: &[PrimB], cell: &Aabb, top: &mut TopK) {
        match self.list_finder(list.len()) {
            ListFinder::N2 => n2::find_n2(self, list, cell, top),
            ListFinder::Binned => {
                binned::find_binned(self, list, cell, self.params.bins as usize, top)
            }
            ListFinder::Sorted => {
                let es = events_of(list);
                sweep(self, &es.ev, es.n, cell, top);
            }
        }
    }

    fn find(&self, repr: &Repr, cell: &Aabb, top: &mut TopK) {
        match repr {
            Repr::Events(es) => sweep(self, &es.ev, es.n, cell, top),
            Repr::List(l) => self.find_list(l, cell, top),
        }
    }

    /// Convert a list to sorted events where the O(N log N) sweep takes over.
    fn adapt(&self, repr: Repr) -> Repr {
        match repr {
            Repr::List(l)
                if self.params.build == BuildAlgo::Auto
                    && l.len() <= self.params.auto_threshold as usize =>
            {
                Repr::Events(events_of(&l))
            }
            r => r,
        }
    }

    /// Whether a node must be a leaf regardless of cost.
    fn terminal(&self, n: usize, cell: &Aabb, depth: u32) -> bool {
        depth >= self.max_depth
            || n <= self.min_prims
            || volume(cell) < self.min_volume
            || half_area(cell) <= 0.0
    }

    fn split_list(
        &self,
        list: &[PrimB],
        s: &Split,
        lcell: &Aabb,
        rcell: &Aabb,
    ) -> (Vec<PrimB>, Vec<PrimB>) {
        let mut l = Vec::with_capacity(list.len());
        let mut r = Vec::with_capacity(list.len());
        let a = s.axis;
        for q in list {
            let (lo, hi) = (q.b.min[a], q.b.max[a]);
            let (to_l, to_r) = if lo == hi {
                if lo < s.pos {
                    (true, false)
                } else if lo > s.pos {
                    (false, true)
                } else {
                    (s.side == Side::Left, s.side == Side::Right)
                }
            } else if hi <= s.pos {
                (true, false)
            } else if lo >= s.pos {
                (false, true)
            } else {
                let lb = self.child_bounds(q.prim, lcell);
                if !lb.is_empty() {
                    l.push(PrimB {
                        prim: q.prim,
                        b: lb,
                    });
                }
                let rb = self.child_bounds(q.prim, rcell);
                if !rb.is_empty() {
                    r.push(PrimB {
                        prim: q.prim,
                        b: rb,
                    });
                }
                continue;
            };
            if to_l {
                l.push(*q);
            }
            if to_r {
                r.push(*q);
            }
        }
        (l, r)
    }

    fn split(&self, repr: Repr, s: &Split, lcell: &Aabb, rcell: &Aabb) -> (Repr, Repr) {
        match repr {
            Repr::Events(es) => {
                let (l, r) = split_events(self, es, s, lcell, rcell);
                (Repr::Events(l), Repr::Events(r))
            }
            Repr::List(list) => {
                let (l, r) = self.split_list(&list, s, lcell, rcell);
                (Repr::List(l), Repr::List(r))
            }
        }
    }

    /// The notes' empty-space cut-off: (axis, position, whether the empty side is below).
    fn empty_cut(&self, repr: &Repr, cell: &Aabb) -> Option<(usize, f32, bool)> {
        let u = repr.bounds();
        let mut best: Option<(f64, usize, f32, bool)> = None;
        for a in 0..3 {
            let (cmin, cmax) = (cell.min[a], cell.max[a]);
            let ext = cmax as f64 - cmin as f64;
            if ext <= 0.0 {
                continue;
            }
            let sides = [
                (u.min[a], (u.min[a] as f64 - cmin as f64) / ext, true),
                (u.max[a], (cmax as f64 - u.max[a] as f64) / ext, false),
            ];
            for (p, frac, low) in sides {
                if p > cmin
                    && p < cmax
                    && frac >= EMPTY_CUTOFF_FRACTION
                    && best.is_none_or(|b| frac > b.0)
                {
                    best = Some((frac, a, p, low));
                }
            }
        }
        best.map(|(_, a, p, low)| (a, p, low))
    }

    /// The architecture rule: the cheapest plane covered by the polygons lying in it.
    fn arch_split(&self, repr: &Repr, cell: &Aabb) -> Option<Split> {
        let mut best: Option<Candidate> = None;
        for (a, p, prims) in repr.planar_groups(cell) {
            if !arch::covered(self, cell, a, &prims) {
                continue;
            }
            let (nl, nr, np) = repr.count_at(a, p);
            let g = self.cost.geometry(cell, a);
            let (pl, pr) = self.cost.probs(&g, p);
            let left = p as f64 - g.min <= g.max - p as f64;
            let c = if left {
                Candidate {
                    cost: self.cost.split_cost(pl, pr, nl + np, nr),
                    axis: a,
                    pos: p,
                    side: Side::Left,
                    nl: nl + np,
                    nr,
                }
            } else {
                Candidate {
                    cost: self.cost.split_cost(pl, pr, nl, nr + np),
                    axis: a,
                    pos: p,
                    side: Side::Right,
                    nl,
                    nr: nr + np,
                }
            };
            if best.is_none_or(|b| c.better(&b)) {
                best = Some(c);
            }
        }
        best.map(|c| c.split())
    }

    /// Cost estimate of a subtree for the look-ahead: min(leaf, best single split).
    fn one_level_cost(&self, list: &[PrimB], cell: &Aabb, depth: u32) -> f64 {
        let leaf = self.cost.leaf_cost(list.len());
        if list.is_empty() || self.terminal(list.len(), cell, depth) {
            return leaf;
        }
        let mut top = TopK::new(1);
        self.find_list(list, cell, &mut top);
        top.best().map_or(leaf, |c| c.cost.min(leaf))
    }

    /// The SAH decision at a node (with look-ahead if enabled); `None` means leaf.
    fn sah_split(&self, repr: &Repr, cell: &Aabb, depth: u32) -> Option<Split> {
        let leaf = self.cost.leaf_cost(repr.len());
        if !self.params.lookahead {
            let mut top = TopK::new(1);
            self.find(repr, cell, &mut top);
            return top.best().filter(|c| c.cost < leaf).map(|c| c.split());
        }
        let mut top = TopK::new(LOOKAHEAD_CANDIDATES);
        self.find(repr, cell, &mut top);
        let owned;
        let list: &[PrimB] = match repr {
            Repr::List(l) => l,
            Repr::Events(es) => {
                owned = es.to_list(self.n_total);
                &owned
            }
        };
        let mut best: Option<Candidate> = None;
        for c in &top.items {
            let (lc, rc) = split_cell(cell, c.axis, c.pos);
            let (ll, rl) = self.split_list(list, &c.split(), &lc, &rc);
            let g = self.cost.geometry(cell, c.axis);
            let (pl, pr) = self.cost.probs(&g, c.pos);
            let mut cost = self.cost.ct
                + pl * self.one_level_cost(&ll, &lc, depth + 1)
                + pr * self.one_level_cost(&rl, &rc, depth + 1);
            if c.nl == 0 || c.nr == 0 {
                cost *= self.cost.lambda;
            }
            let c2 = Candidate { cost, ..*c };
            if best.is_none_or(|b| c2.better(&b)) {
                best = Some(c2);
            }
        }
        best.filter(|c| c.cost < leaf).map(|c| c.split())
    }

    fn build(&self, repr: Repr, cell: Aabb, depth: u32) -> BuildNode {
        let repr = self.adapt(repr);
        let n = repr.len();
        if n == 0 || self.terminal(n, &cell, depth) {
            return BuildNode::Leaf {
                prims: repr.prims(),
            };
        }
        if self.params.empty_cutoff {
            if let Some((axis, pos, empty_low)) = self.empty_cut(&repr, &cell) {
                let (lc, rc) = split_cell(&cell, axis, pos);
                let empty = BuildNode::Leaf { prims: Vec::new() };
                let children = if empty_low {
                    [empty, self.build(repr, rc, depth + 1)]
                } else {
                    [self.build(repr, lc, depth + 1), empty]
                };
                return BuildNode::Inner {
                    axis: axis as u8,
                    split: pos,
                    children: Box::new(children),
                };
            }
        }
        let mut s = None;
        if self.params.arch_rule {
            s = self.arch_split(&repr, &cell);
        }
        if s.is_none() {
            s = self.sah_split(&repr, &cell, depth);
        }
        let Some(s) = s else {
            return BuildNode::Leaf {
                prims: repr.prims(),
            };
        };
        let (lc, rc) = split_cell(&cell, s.axis, s.pos);
        let (lr, rr) = self.split(repr, &s, &lc, &rc);
        let (l, r) = if n >= PAR_MIN_PRIMS {
            rayon::join(
                || self.build(lr, lc, depth + 1),
                || self.build(rr, rc, depth + 1),
            )
        } else {
            (self.build(lr, lc, depth + 1), self.build(rr, rc, depth + 1))
        };
        BuildNode::Inner {
            axis: s.axis as u8,
            split: s.pos,
            children: Box::new([l, r]),
        }
    }
}

/// Build a kd-tree over `scene` with the SAH strategy `params.build` (`SahN2`, `SahNlog2n`,
/// `SahNlogn`, `Binned` or `Auto`) and the rules described in the module docs. The root cell is
/// `scene.bounds()`. `BuildAlgo::Naive` is not an SAH strategy (the naive builder lives
/// elsewhere); for it this returns a single leaf holding every primitive.
pub fn build_sah(scene: &Scene, params: &KdParams) -> BuildNode {
    let n = scene.num_triangles();
    if params.build == BuildAlgo::Naive {
        return BuildNode::Leaf {
            prims: (0..n as u32).collect(),
        };
    }
    let b = Builder::new(scene, params);
    let root = normalize_zero(scene.bounds());
    let list: Vec<PrimB> = (0..n)
        .map(|i| PrimB {
            prim: i as u32,
            b: b.tri_bounds[i],
        })
        .collect();
    let repr = match params.build {
        BuildAlgo::SahNlogn => Repr::Events(events_of(&list)),
        _ => Repr::List(list),
    };
    b.build(repr, root, 0)
}

/// SAH cost of a built tree with root cell `root`: Σ_inner t_t·SA(cell)/SA(root) +
/// Σ_leaf t_i·N·SA(cell)/SA(root) (no empty bonus). For a root of zero surface area every leaf
/// weighs 1 and inner nodes 0, i.e. t_i × all references.
pub fn tree_sah_cost(
    tree: &BuildNode,
    root: &Aabb,
    cost_traverse: f64,
    cost_intersect: f64,
) -> f64 {
    let sa_root = half_area(root);
    fn rec(n: &BuildNode, cell: Aabb, sa_root: f64, ct: f64, ci: f64) -> f64 {
        let w = if sa_root > 0.0 {
            half_area(&cell) / sa_root
        } else {
            1.0
        };
        match n {
            BuildNode::Leaf { prims } => ci * prims.len() as f64 * w,
            BuildNode::Inner {
                axis,
                split,
                children,
            } => {
                let (l, r) = split_cell(&cell, *axis as usize, *split);
                let inner = if sa_root > 0.0 { ct * w } else { 0.0 };
                inner
                    + rec(&children[0], l, sa_root, ct, ci)
                    + rec(&children[1], r, sa_root, ct, ci)
            }
        }
    }
    rec(tree, *root, sa_root, cost_traverse, cost_intersect)
}
