//! The architecture rule's coverage test: do the polygons lying in a plane cover the cell's
//! cross-section?
//!
//! Test: clip every planar triangle to the cell, and require (1) the summed area of the clipped
//! polygons to reach the cross-section area within a relative tolerance, and (2) no two clipped
//! polygons to overlap in their interiors (separating-axis test on the convex polygons, pairs
//! pruned by a sweep over their bounds). Disjoint interiors with total area equal to the
//! cross-section area mean the union covers the cross-section up to a set of measure zero (the
//! shared edges), so this is an exact union test up to the tolerance, not a mere area heuristic.

use super::Builder;
use crate::geom::Aabb;
use crate::structures::kdtree::clip::clip_triangle;
use glam::DVec2;

/// Relative tolerance on the area comparison.
pub(crate) const AREA_TOL: f64 = 1e-6;
/// Upper bound on polygon pairs examined; beyond it the plane counts as not covered.
const MAX_PAIR_TESTS: usize = 1 << 20;

/// Whether the triangles `prims` (lying in the plane `axis = pos` within `cell`) cover the
/// cell's cross-section there.
pub(crate) fn covered(b: &Builder, cell: &Aabb, axis: usize, prims: &[u32]) -> bool {
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let eu = cell.max[u] as f64 - cell.min[u] as f64;
    let ev = cell.max[v] as f64 - cell.min[v] as f64;
    let cross = eu * ev;
    if cross <= 0.0 {
        return false;
    }
    let need = cross * (1.0 - AREA_TOL);
    // Cheap reject: the whole triangles' projected areas.
    let mut full = 0.0;
    for &p in prims {
        let t = &b.tris[p as usize];
        let (a, c, d) = (t[0].as_dvec3(), t[1].as_dvec3(), t[2].as_dvec3());
        full += 0.5 * (c - a).cross(d - a)[axis].abs();
    }
    if full < need {
        return false;
    }
    // Exact clipped areas and polygons (projected onto the plane).
    let mut polys: Vec<Vec<DVec2>> = Vec::with_capacity(prims.len());
    let mut sum = 0.0;
    for &p in prims {
        let poly = clip_triangle(&b.tris[p as usize], cell);
        let area = poly.projected_area(axis);
        if area <= cross * 1e-12 {
            continue;
        }
        sum += area;
        polys.push(
            poly.vertices()
                .iter()
                .map(|q| DVec2::new(q[u], q[v]))
                .collect(),
        );
    }
    if sum < need || sum > cross * (1.0 + AREA_TOL) {
        // Too little area, or more than the cross-section (so some polygons overlap).
        return false;
    }
    let eps = 1e-9 * (eu + ev);
    !any_overlap(&polys, eps)
}

/// Bounds of a polygon along `dir`.
fn project(poly: &[DVec2], dir: DVec2) -> (f64, f64) {
    poly.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            let d = p.dot(dir);
            (lo.min(d), hi.max(d))
        })
}

/// Whether two convex polygons overlap in their interiors (no separating axis among their
/// edge normals with a gap or contact wider than `-eps`).
fn interiors_overlap(a: &[DVec2], b: &[DVec2], eps: f64) -> bool {
    for poly in [a, b] {
        for i in 0..poly.len() {
            let e = poly[(i + 1) % poly.len()] - poly[i];
            let len = e.length();
            if len <= 0.0 {
                continue;
            }
            let n = DVec2::new(-e.y, e.x) / len;
            let (alo, ahi) = project(a, n);
            let (blo, bhi) = project(b, n);
            if ahi <= blo + eps || bhi <= alo + eps {
                return false;
            }
        }
    }
    true
}

fn any_overlap(polys: &[Vec<DVec2>], eps: f64) -> bool {
    let mut order: Vec<(f64, f64, usize)> = polys
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let (lo, hi) = project(p, DVec2::X);
            (lo, hi, i)
        })
        .collect();
    order.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.2.cmp(&y.2)));
    let mut tests = 0usize;
    for i in 0..order.len() {
        let (_, hi, pi) = order[i];
        for &(lo_j, _, pj) in &order[i + 1..] {
            if lo_j >= hi - eps {
                break;
            }
            tests += 1;
            if tests > MAX_PAIR_TESTS || interiors_overlap(&polys[pi], &polys[pj], eps) {
                return true;
            }
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sq(x0: f64, y0: f64, s: f64) -> Vec<DVec2> {
        vec![
            DVec2::new(x0, y0),
            DVec2::new(x0 + s, y0),
            DVec2::new(x0 + s, y0 + s),
            DVec2::new(x0, y0 + s),
        ]
    }

    #[test]
    fn overlap_tests() {
        let a = sq(0.0, 0.0, 1.0);
        assert!(
            !interiors_overlap(&a, &sq(1.0, 0.0, 1.0), 1e-9),
            "shared edge is no overlap"
        );
        assert!(
            !interiors_overlap(&a, &sq(1.0, 1.0, 1.0), 1e-9),
            "shared corner is no overlap"
        );
        assert!(interiors_overlap(&a, &sq(0.5, 0.5, 1.0), 1e-9));
        // Two triangles of a quad share the diagonal.
        let t1 = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
        ];
        let t2 = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
        ];
        assert!(!any_overlap(&[t1.clone(), t2], 1e-9));
        let t3 = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(0.0, 1.0),
        ];
        assert!(any_overlap(&[t1, t3], 1e-9));
    }
}
