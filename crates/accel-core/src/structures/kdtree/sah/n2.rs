//! The plain O(N²) reference: every candidate plane counted from scratch.

use super::{Builder, Candidate, PrimB, TopK};
use crate::geom::Aabb;

/// Offer every distinct primitive-bound position strictly inside `cell` to `top`, counting
/// N_L = #{lo < p}, N_R = #{hi > p} and N_P = #{lo = hi = p} over all primitives for each one.
pub(crate) fn find_n2(b: &Builder, list: &[PrimB], cell: &Aabb, top: &mut TopK) {
    for a in 0..3 {
        let (cmin, cmax) = (cell.min[a], cell.max[a]);
        if cmin >= cmax {
            continue;
        }
        let geo = b.cost.geometry(cell, a);
        let mut pos: Vec<f32> = list
            .iter()
            .flat_map(|q| [q.b.min[a], q.b.max[a]])
            .filter(|&x| x > cmin && x < cmax)
            .collect();
        pos.sort_unstable_by(f32::total_cmp);
        pos.dedup();
        for &p in &pos {
            let (mut nl, mut nr, mut np) = (0usize, 0usize, 0usize);
            for q in list {
                let (lo, hi) = (q.b.min[a], q.b.max[a]);
                nl += (lo < p) as usize;
                nr += (hi > p) as usize;
                np += (lo == p && hi == p) as usize;
            }
            top.offer(Candidate::evaluate(&b.cost, &geo, a, p, nl, nr, np));
        }
    }
}
