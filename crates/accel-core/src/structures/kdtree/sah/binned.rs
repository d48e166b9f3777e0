//! Binned (bucketed) approximate SAH (Havran, Herzog & Seidel 2006): candidates only at the
//! `bins - 1` interior bin boundaries per axis, counts from one pass over the primitives, plus
//! the two tight planes around the primitives (exact empty-space cut-offs). Used at nodes with
//! more primitives than bins (see the parent module).

use super::{Builder, Candidate, PrimB, TopK};
use crate::geom::Aabb;

/// Offer the bin-boundary planes of every axis to `top`. A primitive counts on the left of
/// boundary `i` when its lower bound falls in a bin below `i`, on the right when its upper bound
/// falls in bin `i` or above; planar primitives are not treated specially (the split itself
/// classifies them exactly, onto the left side when they lie in the plane).
pub(crate) fn find_binned(b: &Builder, list: &[PrimB], cell: &Aabb, bins: usize, top: &mut TopK) {
    let bins = bins.max(2);
    let mut starts = vec![0u32; bins];
    let mut ends = vec![0u32; bins];
    for a in 0..3 {
        let (cmin, cmax) = (cell.min[a], cell.max[a]);
        if cmin >= cmax {
            continue;
        }
        let geo = b.cost.geometry(cell, a);
        let (lo_c, ext) = (cmin as f64, cmax as f64 - cmin as f64);
        let scale = bins as f64 / ext;
        let bin = |x: f32| (((x as f64 - lo_c) * scale) as usize).min(bins - 1);
        starts.iter_mut().for_each(|c| *c = 0);
        ends.iter_mut().for_each(|c| *c = 0);
        for q in list {
            starts[bin(q.b.min[a])] += 1;
            ends[bin(q.b.max[a])] += 1;
        }
        // The two tight planes around the primitives (where an empty child is cut off), with
        // exact counts: binning alone would place them up to one bin width into empty space.
        let (umin, umax) = list
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), q| {
                (lo.min(q.b.min[a]), hi.max(q.b.max[a]))
            });
        let (mut r_at_min, mut p_at_min, mut l_at_max, mut p_at_max) =
            (0usize, 0usize, 0usize, 0usize);
        for q in list {
            let (lo, hi) = (q.b.min[a], q.b.max[a]);
            r_at_min += (hi > umin) as usize;
            p_at_min += (lo == umin && hi == umin) as usize;
            l_at_max += (lo < umax) as usize;
            p_at_max += (lo == umax && hi == umax) as usize;
        }
        if umin > cmin && umin < cmax {
            top.offer(Candidate::evaluate(
                &b.cost, &geo, a, umin, 0, r_at_min, p_at_min,
            ));
        }
        if umax > cmin && umax < cmax && umax != umin {
            top.offer(Candidate::evaluate(
                &b.cost, &geo, a, umax, l_at_max, 0, p_at_max,
            ));
        }
        let (mut nl, mut nr) = (0usize, list.len());
        for i in 1..bins {
            nl += starts[i - 1] as usize;
            nr -= ends[i - 1] as usize;
            let p = (lo_c + ext * i as f64 / bins as f64) as f32;
            if p > cmin && p < cmax {
                top.offer(Candidate::evaluate(&b.cost, &geo, a, p, nl, nr, 0));
            }
        }
    }
}
