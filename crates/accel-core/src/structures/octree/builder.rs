//! Octree construction: depth-first, children of a node stored contiguously (only the non-empty
//! ones, in child-index order), references in depth-first order.
//!
//! Cells are exact: a node's mid-plane on axis `a` is `min·0.5 + max·0.5` in f32 (the same
//! expression in the build, the traversal and `validate()`), and a child is the closed box between
//! the parent's face and the mid-plane. An axis whose mid-plane does not fall strictly inside
//! the cell (a flat scene box, or a cell one ulp wide) is not split: its mid is stored as NaN, the
//! children on its upper side do not exist, and the lower ones span the whole range.
//!
//! # Fat cells
//!
//! A triangle goes to every child whose cell enlarged by `fat` ([`crate::conservative::fat_width`]: κ·max|coord|,
//! about 8 ulps of the largest coordinate) it may touch, and the traversal treats the root box
//! and every mid-plane as enlarged by the same `fat`: a kernel that accepts a hit point lying a
//! few ulps outside the triangle (Möller–Trumbore's edge tests, or a ray parallel to an axis one
//! ulp outside the box) still finds it in a visited cell.
//!
//! # Triangle-in-cell test
//!
//! Per triangle and node ([`child_slots`]): candidate children from the triangle's bounds
//! against the mid-plane slabs; per candidate the exact shortcuts (bounds inside the fat child
//! cell, or a vertex in it: yes); only then the f64 separating-axis test, with the triangle's
//! axes computed once for all 8 children ([`TriSat`]). Each reference carries a 9-bit mask of
//! live edge axes: an edge axis on which a cell's projection lies strictly inside the
//! triangle's cannot separate any box inside that cell and is not tested below it. Skipping an
//! axis can only turn "separate" into "may touch", so the test stays conservative. On
//! conference the prepared axes made the build about 1.4× faster; the live mask (measured
//! together with comparison-based min/max) changed no reference and at most a few per cent of
//! the time. The SAT is still about 80 % of the build profile.
//!
//! # Stop rules
//!
//! A node becomes a leaf when it holds at most `max_prims` triangles, at `max_depth`, when no
//! axis can be split, or when subdividing is useless: with `placement=leaves`, when at least two
//! children would be non-empty and every non-empty child would receive all of the node's
//! triangles (the split would only duplicate references); with `placement=inner`, when no
//! triangle would be passed down (every one straddles); and, for both, when the split does not
//! pay by a local cost estimate: `ct + kept + Σ_c p_c·n_c ≥ n`, with `n_c` the triangles
//! passed to child `c`, `kept` those kept at the node, `p_c` the child's share of the node's
//! surface area and `ct` the cost of visiting a node relative to one triangle test (parameter
//! `ct`). Without the cost rule a vertex of valence above `max_prims` makes every cell around it
//! split down to `max_depth` (a chain of `8·max_depth` nodes per vertex).

use super::node::{child_cell, mid_planes, OctNode};
use super::params::{OctreeParams, Placement, MAX_NODE_REFS};
use crate::accel::{check_budget, BuildError};

use crate::conservative::OVERLAP_WIDEN;
use crate::geom::Aabb;
use glam::{DVec3, Vec3};

/// Bytes per reference: the triangle id (triangles are read from the id-indexed copy: a copy in
/// reference order, as the kd-tree keeps, was measured 1.8× slower on conference, whose 12
/// references per triangle make such a copy 143 MB).
pub(crate) const REF_BYTES: usize = 4;

/// Whether triangle `tri` with bounds `tb` may touch the closed cell `cell`, by exact shortcuts:
/// `Some(false)` when the bounds miss the cell, `Some(true)` when the bounds lie inside it or a
/// vertex lies in it, `None` when the separating-axis test ([`TriSat::overlaps_live`]) must
/// decide.
#[inline(always)]
fn quick_overlap(tri: &[Vec3; 3], tb: &Aabb, cell: &Aabb) -> Option<bool> {
    if tb.min.cmpgt(cell.max).any() || tb.max.cmplt(cell.min).any() {
        return Some(false);
    }
    if tb.min.cmpge(cell.min).all() && tb.max.cmple(cell.max).all() {
        return Some(true);
    }
    // A vertex in the closed cell: touching (exact comparisons).
    if tri
        .iter()
        .any(|v| v.cmpge(cell.min).all() && v.cmple(cell.max).all())
    {
        return Some(true);
    }
    None
}

/// `max` by one comparison, without `f64::max`'s NaN handling (the SAT's operands are finite:
/// scenes reject non-finite coordinates).
#[inline(always)]
fn max2(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// `min` by one comparison (see [`max2`]).
#[inline(always)]
fn min2(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// Smallest of three (see [`max2`]).
#[inline(always)]
fn min3(a: f64, b: f64, c: f64) -> f64 {
    min2(min2(a, b), c)
}

/// Largest of three (see [`max2`]).
#[inline(always)]
fn max3(a: f64, b: f64, c: f64) -> f64 {
    max2(max2(a, b), c)
}

/// Largest component (see [`max2`]).
#[inline(always)]
fn vmax(v: DVec3) -> f64 {
    max3(v.x, v.y, v.z)
}

/// A triangle prepared for repeated separating-axis tests against boxes (the children of a
/// node): the 13 axes of [`tri_overlaps_box`](crate::conservative::tri_overlaps_box) computed
/// once, from the f64 vertices.
///
/// The SAT is valid for any axis, so computing the axes once from the absolute coordinates
/// (rather than from the coordinates relative to each box centre, as `tri_overlaps_box` does)
/// only changes which directions are tried; the per-box arithmetic (vertices relative to the
/// centre, projections, widening by [`crate::conservative::OVERLAP_WIDEN`], slack
/// `1e-14·mag²·(1 + |axis|∞/mag)`) is that of `tri_overlaps_box`, whose error argument
/// therefore applies unchanged. The nine edge × unit-axis products are evaluated on their two
/// non-zero components (the zero component contributes an exact `±0`).
pub(crate) struct TriSat {
    v: [DVec3; 3],
    e: [DVec3; 3],
    n: DVec3,
    n_max: f64,
}

impl TriSat {
    /// Prepare `tri`.
    #[inline]
    pub(crate) fn new(tri: &[Vec3; 3]) -> Self {
        let v = [tri[0].as_dvec3(), tri[1].as_dvec3(), tri[2].as_dvec3()];
        let e = [v[1] - v[0], v[2] - v[1], v[0] - v[2]];
        let n = e[0].cross(e[1]);
        TriSat {
            v,
            e,
            n,
            n_max: n.abs().max_element(),
        }
    }

    /// Whether the triangle may touch the closed box `b` (conservative, see the type docs).
    #[cfg(test)]
    pub(crate) fn overlaps(&self, b: &Aabb) -> bool {
        self.overlaps_live(b, ALL_AXES).is_some()
    }

    /// The SAT against the closed box `b` testing only the edge axes in `live` (bit `3k + a`:
    /// edge `k` × unit axis `a`; the box axes and the normal are always tested): `None` when an
    /// axis separates, else the live axes for boxes inside `b`, without those on which `b`'s
    /// projection lies strictly inside the triangle's (they cannot separate a box inside `b`).
    /// Skipping an axis can only turn "separate" into "may touch", so the test stays
    /// conservative whatever `live` is.
    #[inline]
    pub(crate) fn overlaps_live(&self, b: &Aabb, live: u16) -> Option<u16> {
        let bmin = b.min.as_dvec3();
        let bmax = b.max.as_dvec3();
        let center = (bmin + bmax) * 0.5;
        let scale = max2(vmax(bmax - bmin), vmax(center.abs()));
        let half = (bmax - bmin) * 0.5 + DVec3::splat(scale * OVERLAP_WIDEN);
        let v = [self.v[0] - center, self.v[1] - center, self.v[2] - center];
        let mag = max2(
            max3(vmax(v[0].abs()), vmax(v[1].abs()), vmax(v[2].abs())),
            vmax(half),
        );
        let eps = mag * mag * 1e-14;
        let inv_mag = 1.0 / max2(mag, f64::MIN_POSITIVE);
        // The three box normals.
        for a in 0..3 {
            let lo = min3(v[0][a], v[1][a], v[2][a]);
            let hi = max3(v[0][a], v[1][a], v[2][a]);
            if lo > half[a] || hi < -half[a] {
                return None;
            }
        }
        // Separated on an axis with projections p, radius r and |axis|∞ = amax.
        let sep = |p0: f64, p1: f64, p2: f64, r: f64, amax: f64| -> bool {
            let slack = eps * (1.0 + amax * inv_mag);
            min3(p0, p1, p2) > r + slack || max3(p0, p1, p2) < -r - slack
        };
        // The triangle's normal (a zero normal separates nothing: every projection is 0).
        let n = self.n;
        let r = half.x * n.x.abs() + half.y * n.y.abs() + half.z * n.z.abs();
        if sep(v[0].dot(n), v[1].dot(n), v[2].dot(n), r, self.n_max) {
            return None;
        }
        // The nine edge × box-axis cross products: e × x = (0, e.z, −e.y),
        // e × y = (−e.z, 0, e.x), e × z = (e.y, −e.x, 0); axis k·3 + a is edge k × unit a.
        let mut out = live;
        let mut axis = |k: usize, p0: f64, p1: f64, p2: f64, r: f64, amax: f64| -> bool {
            if sep(p0, p1, p2, r, amax) {
                return true;
            }
            // The box's projection strictly inside the triangle's: no box inside this one can
            // be separated on this axis.
            if min3(p0, p1, p2) < -r && max3(p0, p1, p2) > r {
                out &= !(1 << k);
            }
            false
        };
        for (k, e) in self.e.iter().enumerate() {
            let (ax, ay, az) = (e.x.abs(), e.y.abs(), e.z.abs());
            if live & (1 << (3 * k)) != 0 {
                let px = |p: &DVec3| p.y * e.z - p.z * e.y;
                let r = half.y * az + half.z * ay;
                if axis(3 * k, px(&v[0]), px(&v[1]), px(&v[2]), r, max2(ay, az)) {
                    return None;
                }
            }
            if live & (1 << (3 * k + 1)) != 0 {
                let py = |p: &DVec3| p.z * e.x - p.x * e.z;
                let r = half.x * az + half.z * ax;
                if axis(3 * k + 1, py(&v[0]), py(&v[1]), py(&v[2]), r, max2(ax, az)) {
                    return None;
                }
            }
            if live & (1 << (3 * k + 2)) != 0 {
                let pz = |p: &DVec3| p.x * e.y - p.y * e.x;
                let r = half.x * ay + half.y * ax;
                if axis(3 * k + 2, pz(&v[0]), pz(&v[1]), pz(&v[2]), r, max2(ax, ay)) {
                    return None;
                }
            }
        }
        Some(out)
    }
}

/// For a triangle reaching a node with live edge axes `live` ([`TriSat::overlaps_live`]), the
/// bit set of the node's children (slots 0..8) whose fat cell (enlarged by `fat`) it may touch,
/// and in `child_live[s]` the live axes to pass to child `s`: candidates from the bounds against
/// the mid-plane slabs, then per child the exact shortcuts of [`quick_overlap`] and, only when
/// they do not decide, the SAT with the triangle's axes prepared once for all children
/// ([`TriSat`]). Never misses a child whose fat cell the triangle touches.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn child_slots(
    tri: &[Vec3; 3],
    tb: &Aabb,
    cell: &Aabb,
    mid: &[f32; 3],
    mask_possible: u8,
    fat: f32,
    live: u16,
    child_live: &mut [u16; 8],
) -> u8 {
    // Candidate halves per axis from the bounds (exact, closed).
    let mut cand = mask_possible;
    for (a, &m) in mid.iter().enumerate() {
        if m.is_nan() {
            continue;
        }
        let bit = 1u8 << a;
        let lower = tb.min[a] <= m + fat;
        let upper = tb.max[a] >= m - fat;
        for s in 0..8u8 {
            let up = s & bit != 0;
            if (up && !upper) || (!up && !lower) {
                cand &= !(1 << s);
            }
        }
    }
    let mut out = 0u8;
    let mut sat: Option<TriSat> = None;
    let mut bits = cand;
    while bits != 0 {
        let s = bits.trailing_zeros() as u8;
        bits &= bits - 1;
        let fc = fatten(&child_cell(cell, mid, s), fat);
        let hit = match quick_overlap(tri, tb, &fc) {
            Some(true) => Some(live),
            Some(false) => None,
            None => sat
                .get_or_insert_with(|| TriSat::new(tri))
                .overlaps_live(&fc, live),
        };
        if let Some(l) = hit {
            out |= 1 << s;
            child_live[s as usize] = l;
        }
    }
    out
}

/// `b` enlarged by `fat` on every side.
#[inline]
pub(crate) fn fatten(b: &Aabb, fat: f32) -> Aabb {
    Aabb::new(b.min - Vec3::splat(fat), b.max + Vec3::splat(fat))
}

/// The slots that exist for a node with these mid-planes (upper halves of unsplit axes do not).
#[inline]
pub(crate) fn possible_slots(mid: &[f32; 3]) -> u8 {
    let mut m = 0u8;
    for s in 0..8u8 {
        if (0..3).all(|a| s & (1 << a) == 0 || !mid[a].is_nan()) {
            m |= 1 << s;
        }
    }
    m
}

/// The builder's output.
pub(crate) struct Built {
    pub nodes: Vec<OctNode>,
    pub ref_ids: Vec<u32>,
}

/// A triangle on its way down: its id and its live edge axes ([`TriSat::overlaps_live`]).
pub(crate) type Pending = (u32, u16);

/// Every edge axis live (the root).
pub(crate) const ALL_AXES: u16 = 0x1ff;

/// The triangles `ids` reaching a node with cell `cell` and mid-planes `mid`, distributed to the
/// children's lists ([`child_slots`]; with `inner`, those touching more than one child are kept
/// at the node and returned second). Shared by the build and `validate()`'s replay.
pub(crate) fn split_lists(
    tris: &[[Vec3; 3]],
    bounds: &[Aabb],
    cell: &Aabb,
    mid: &[f32; 3],
    fat: f32,
    inner: bool,
    ids: &[Pending],
) -> ([Vec<Pending>; 8], Vec<u32>) {
    let possible = possible_slots(mid);
    let mut lists: [Vec<Pending>; 8] = Default::default();
    let mut kept = Vec::new();
    let mut child_live = [0u16; 8];
    for &(id, live) in ids {
        let i = id as usize;
        let slots = child_slots(
            &tris[i],
            &bounds[i],
            cell,
            mid,
            possible,
            fat,
            live,
            &mut child_live,
        );
        if inner && slots.count_ones() > 1 {
            kept.push(id);
            continue;
        }
        let mut bits = slots;
        while bits != 0 {
            let s = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            lists[s].push((id, child_live[s]));
        }
    }
    (lists, kept)
}

struct Builder<'a> {
    tris: &'a [[Vec3; 3]],
    bounds: Vec<Aabb>,
    p: &'a OctreeParams,
    fat: f32,
    nodes: Vec<OctNode>,
    ref_ids: Vec<u32>,
    /// Bytes that do not depend on the tree (triangle copy by id).
    fixed_bytes: f64,
    /// 4-byte words held by the lists of the nodes on the current path (temporary memory; a
    /// [`Pending`] is two).
    pending: usize,
}

/// Build the octree over `tris` in the root cell `root`.
pub(crate) fn build(tris: &[[Vec3; 3]], root: Aabb, p: &OctreeParams) -> Result<Built, BuildError> {
    let n = tris.len();
    let tri_bytes = std::mem::size_of_val(tris) as f64;
    let bounds_bytes = (n * std::mem::size_of::<Aabb>()) as f64;
    // The least the build needs: triangle copy, bounds, one reference per triangle, the root.
    check_budget(
        &format!("octree over {n} triangles (at least one reference each)"),
        tri_bytes + bounds_bytes + (n * (REF_BYTES + 4)) as f64 + 64.0,
        "mem_limit",
        p.mem_limit,
    )?;
    let mut b = Builder {
        tris,
        bounds: tris.iter().map(Aabb::from_points).collect(),
        p,
        fat: crate::conservative::fat_width(&root),
        nodes: vec![OctNode::default()],
        ref_ids: Vec::new(),
        fixed_bytes: tri_bytes + bounds_bytes,
        pending: 0,
    };
    let ids: Vec<Pending> = (0..n as u32).map(|i| (i, ALL_AXES)).collect();
    b.node(0, root, ids, 0)?;
    Ok(Built {
        nodes: b.nodes,
        ref_ids: b.ref_ids,
    })
}

impl Builder<'_> {
    /// The cost rule: split only if `ct + kept + Σ_c p_c·n_c < n`, with `p_c` the ratio of the
    /// child's surface area to the node's (the chance that a ray through the node visits it).
    fn pays(
        &self,
        cell: &Aabb,
        mid: &[f32; 3],
        lists: &[Vec<Pending>; 8],
        kept: usize,
        n: usize,
    ) -> bool {
        let area = |b: &Aabb| {
            let e = (b.max - b.min).as_dvec3();
            e.x * e.y + e.y * e.z + e.z * e.x
        };
        let pa = area(cell);
        if pa <= 0.0 {
            // A flat-in-two-axes (or point) cell: fall back to counts.
            let sum: usize = lists.iter().map(Vec::len).sum();
            return kept + sum < n * 8;
        }
        let mut cost = self.p.ct as f64 + kept as f64;
        for (s, l) in lists.iter().enumerate() {
            if !l.is_empty() {
                cost += area(&child_cell(cell, mid, s as u8)) / pa * l.len() as f64;
            }
        }
        cost < n as f64
    }

    fn check(&self, depth: u32) -> Result<(), BuildError> {
        let bytes = self.fixed_bytes
            + (self.nodes.len() * std::mem::size_of::<OctNode>()) as f64
            + (self.ref_ids.len() * REF_BYTES) as f64
            + (self.pending * 4) as f64;
        check_budget(
            &format!(
                "octree (max_depth={}, max_prims={}; {} nodes, {} references so far at depth {depth})",
                self.p.max_depth,
                self.p.max_prims,
                self.nodes.len(),
                self.ref_ids.len()
            ),
            bytes,
            "mem_limit",
            self.p.mem_limit,
        )?;
        if self.nodes.len() >= u32::MAX as usize / 2 || self.ref_ids.len() >= u32::MAX as usize / 2
        {
            return Err(BuildError::BadParam {
                key: "max_depth".into(),
                value: self.p.max_depth.to_string(),
                reason: "the octree outgrows its 32-bit node and reference indices; lower max_depth or raise max_prims".into(),
            });
        }
        Ok(())
    }

    fn leaf(&mut self, idx: usize, ids: &[Pending]) -> Result<(), BuildError> {
        if ids.len() > MAX_NODE_REFS {
            return Err(BuildError::BadParam {
                key: "max_prims".into(),
                value: self.p.max_prims.to_string(),
                reason: format!(
                    "a leaf of {} triangles exceeds the node's limit of {MAX_NODE_REFS}",
                    ids.len()
                ),
            });
        }
        self.nodes[idx] = OctNode::leaf(self.ref_ids.len() as u32, ids.len() as u32);
        self.ref_ids.extend(ids.iter().map(|p| p.0));
        Ok(())
    }

    fn node(
        &mut self,
        idx: usize,
        cell: Aabb,
        ids: Vec<Pending>,
        depth: u32,
    ) -> Result<(), BuildError> {
        let mid = mid_planes(&cell);
        if ids.len() <= self.p.max_prims as usize
            || depth >= self.p.max_depth
            || mid.iter().all(|m| m.is_nan())
        {
            return self.leaf(idx, &ids);
        }
        let inner = self.p.placement == Placement::Inner;
        let (lists, kept) =
            split_lists(self.tris, &self.bounds, &cell, &mid, self.fat, inner, &ids);
        let nonempty = lists.iter().filter(|l| !l.is_empty()).count();
        let useless = if inner {
            nonempty == 0
        } else {
            nonempty >= 2 && lists.iter().all(|l| l.is_empty() || l.len() == ids.len())
        } || !self.pays(&cell, &mid, &lists, kept.len(), ids.len());
        if useless {
            return self.leaf(idx, &ids);
        }
        if kept.len() > MAX_NODE_REFS {
            return Err(BuildError::BadParam {
                key: "placement".into(),
                value: "inner".into(),
                reason: format!(
                    "an inner node keeping {} straddling triangles exceeds the node's limit of {MAX_NODE_REFS}",
                    kept.len()
                ),
            });
        }
        let mut mask = 0u8;
        for (s, l) in lists.iter().enumerate() {
            if !l.is_empty() {
                mask |= 1 << s;
            }
        }
        let first = self.nodes.len();
        self.nodes.resize(first + nonempty, OctNode::default());
        self.nodes[idx] = OctNode::inner(
            mid,
            first as u32,
            mask,
            self.ref_ids.len() as u32,
            kept.len() as u32,
        );
        self.ref_ids.extend_from_slice(&kept);
        drop(ids);
        self.pending += lists.iter().map(Vec::len).sum::<usize>() * 2;
        self.check(depth)?;
        let mut k = first;
        for (s, l) in lists.into_iter().enumerate() {
            if l.is_empty() {
                continue;
            }
            let len = l.len();
            self.pending -= len * 2;
            self.node(k, child_cell(&cell, &mid, s as u8), l, depth + 1)?;
            k += 1;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conservative::tri_overlaps_box;
    use rand::{Rng, SeedableRng};

    /// The prepared SAT decides like `tri_overlaps_box` on random triangles and boxes of
    /// every size relation (small boxes near large triangles and the reverse), and says yes for
    /// boxes around a point of the triangle.
    #[test]
    fn prepared_sat_matches_shared_test() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut differ = 0;
        let (mut yes, mut no) = (0, 0);
        for i in 0..200_000 {
            let s = [0.01f32, 0.3, 3.0][i % 3];
            let mut p = || Vec3::new(rng.gen(), rng.gen(), rng.gen()) * 2.0 - Vec3::ONE;
            let tri = [p() * s, p() * s, p() * s];
            let c = p() * 0.5;
            let h = Vec3::new(rng.gen(), rng.gen(), rng.gen()) * [0.02f32, 0.2, 1.0][i / 3 % 3];
            let b = Aabb::new(c - h, c + h);
            let fast = TriSat::new(&tri).overlaps(&b);
            let shared = tri_overlaps_box(&tri, &b);
            if fast != shared {
                differ += 1;
            }
            if shared {
                yes += 1;
            } else {
                no += 1;
            }
            // A box around a point of the triangle is touched.
            let (u, v): (f32, f32) = (rng.gen(), rng.gen());
            let (u, v) = if u + v > 1.0 {
                (1.0 - u, 1.0 - v)
            } else {
                (u, v)
            };
            let q = tri[0] + (tri[1] - tri[0]) * u + (tri[2] - tri[0]) * v;
            let around = Aabb::new(q - h * 0.01, q + h * 0.01);
            assert!(TriSat::new(&tri).overlaps(&around), "{tri:?} {around:?}");
        }
        assert!(yes > 10_000 && no > 10_000, "{yes} {no}");
        assert_eq!(differ, 0);
    }
}
