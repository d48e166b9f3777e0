//! Construction shared by the uniform and the recursive grid: resolution from a density, cell
//! planes and the compact (offsets, index) fill, by the reference rule of [`super::data`] (which
//! cells hold a triangle; re-exported here).

pub use super::data::{axis_range, fat_cell, stored_in, tri_range};

use super::data::Level;
use crate::accel::BuildError;
use crate::geom::Aabb;
use glam::{DVec3, Vec3};
use rayon::prelude::*;

/// Fattening of cells relative to the root box's scale (2⁻¹⁸ of the larger of its extent and its
/// coordinates' magnitude): a triangle is stored in every cell whose box enlarged by ε overlaps it.
pub const FAT_REL: f32 = 1.0 / 262_144.0;

/// Lists shorter than this are filled on the calling thread.
const PAR_MIN: usize = 4096;

/// The fattening ε of a grid over `bounds` (see [`FAT_REL`]; positive even for a point scene).
pub fn fat_eps(bounds: &Aabb) -> f32 {
    let s = bounds
        .extent()
        .max_element()
        .max(bounds.min.abs().max_element())
        .max(bounds.max.abs().max_element());
    let e = s * FAT_REL;
    if e > f32::MIN_POSITIVE {
        e
    } else {
        f32::MIN_POSITIVE
    }
}

/// Cells per axis for about `density·n` cells shaped to the box extent `ext`: axes flatter than
/// 10⁻⁶ of the longest get one cell and the count is spread over the others; each axis gets at
/// least one and at most `max_axis` cells.
pub fn resolution(ext: Vec3, n: usize, density: f64, max_axis: u32) -> [u32; 3] {
    let e: DVec3 = ext.as_dvec3();
    let emax = e.max_element();
    if !(emax > 0.0 && emax.is_finite()) {
        return [1, 1, 1];
    }
    let flat = [0, 1, 2].map(|a| e[a] <= emax * 1e-6);
    let k = flat.iter().filter(|f| !**f).count() as f64;
    let vol: f64 = (0..3).filter(|&a| !flat[a]).map(|a| e[a]).product();
    let cells = (density * n.max(1) as f64).max(1.0);
    let s = (cells / vol).powf(1.0 / k);
    [0, 1, 2].map(|a| {
        if flat[a] {
            1
        } else {
            (e[a] * s).round().clamp(1.0, max_axis as f64) as u32
        }
    })
}

/// `res` capped so that no cell is narrower than twice the fat width `eps` along an axis: cells
/// that small gain nothing, since every triangle near one overlaps the fat boxes of its neighbours
/// too (a scene a few ulps across far from the origin would otherwise get millions of cells that
/// each hold every triangle). Only the chosen resolution changes, never what a cell holds, so the
/// answers are unaffected.
pub fn fat_limited(res: [u32; 3], ext: Vec3, eps: f32) -> [u32; 3] {
    [0, 1, 2].map(|a| {
        let cap = (ext[a] as f64 / (2.0 * eps as f64)).floor().max(1.0);
        if cap < res[a] as f64 {
            cap as u32
        } else {
            res[a]
        }
    })
}

/// The `n + 1` planes of `n` equal cells over `[lo, hi]`: `lo` and `hi` exactly, the interior ones
/// interpolated in f64 and rounded once (non-decreasing).
pub fn axis_planes(lo: f32, hi: f32, n: u32) -> Vec<f32> {
    let (l, h) = (lo as f64, hi as f64);
    let mut p: Vec<f32> = (0..=n)
        .map(|i| (l + (h - l) * (i as f64 / n as f64)) as f32)
        .collect();
    p[0] = lo;
    p[n as usize] = hi;
    p
}

/// Number of cells in a range.
#[inline]
pub fn range_cells(r: &[(u32, u32); 3]) -> u64 {
    r.iter().map(|&(a, b)| (b - a + 1) as u64).product()
}

/// Upper bound on the references of `ids` in a level: the sum of their candidate range sizes.
pub fn candidate_count(tris: &[[Vec3; 3]], ids: &[u32], planes: [&[f32]; 3], eps: f32) -> u64 {
    let f = |&id: &u32| range_cells(&tri_range(planes, &tris[id as usize], eps));
    if ids.len() < PAR_MIN {
        ids.iter().map(f).sum()
    } else {
        ids.par_iter().map(f).sum()
    }
}

/// The cells of one level: `offsets[c]..offsets[c + 1]` is cell `c`'s run of `index`
/// (ascending triangle ids when `ids` is ascending).
pub struct Filled {
    /// Per cell (x fastest), plus one.
    pub offsets: Vec<u32>,
    /// Triangle ids.
    pub index: Vec<u32>,
}

/// Fill the cells of a level with the triangles `ids` (by the rule of [`stored_in`]).
/// Deterministic whatever the thread count (pairs are collected in `ids` order, then
/// counting-sorted by cell).
pub fn fill(
    tris: &[[Vec3; 3]],
    ids: &[u32],
    level: &Level,
    planes: [&[f32]; 3],
    eps: f32,
    exact: bool,
) -> Result<Filled, BuildError> {
    let res = level.res;
    let pairs_of = |&id: &u32| {
        let tri = &tris[id as usize];
        let r = tri_range(planes, tri, eps);
        let mut out = Vec::new();
        for k in r[2].0..=r[2].1 {
            for j in r[1].0..=r[1].1 {
                for i in r[0].0..=r[0].1 {
                    if stored_in(planes, tri, &r, [i, j, k], eps, exact) {
                        out.push((i + res[0] * (j + res[1] * k), id));
                    }
                }
            }
        }
        out
    };
    let pairs: Vec<(u32, u32)> = if ids.len() < PAR_MIN {
        ids.iter().flat_map(pairs_of).collect()
    } else {
        ids.par_iter().flat_map_iter(pairs_of).collect()
    };
    if pairs.len() > u32::MAX as usize {
        return Err(BuildError::BadParam {
            key: "density".into(),
            value: format!("{} references", pairs.len()),
            reason: "more references than a u32 index holds; lower the density/res".into(),
        });
    }
    let cells = level.cell_count() as usize;
    let mut offsets = vec![0u32; cells + 1];
    for &(c, _) in &pairs {
        offsets[c as usize + 1] += 1;
    }
    for c in 0..cells {
        offsets[c + 1] += offsets[c];
    }
    let mut next = offsets.clone();
    let mut index = vec![0u32; pairs.len()];
    for &(c, id) in &pairs {
        let slot = &mut next[c as usize];
        index[*slot as usize] = id;
        *slot += 1;
    }
    Ok(Filled { offsets, index })
}

/// Append the planes of a level over the box `[lo, hi]` with `res` cells to `planes` and describe
/// it (cells numbered from `first_cell`).
#[allow(clippy::too_many_arguments)]
pub fn push_level(
    planes: &mut Vec<f32>,
    lo: Vec3,
    hi: Vec3,
    res: [u32; 3],
    first_cell: u32,
    depth: u32,
    parent: u32,
    eps: f32,
) -> Level {
    let mut plane_off = [0u32; 3];
    for a in 0..3 {
        plane_off[a] = planes.len() as u32;
        planes.extend(axis_planes(lo[a], hi[a], res[a]));
    }
    Level {
        res,
        plane_off,
        first_cell,
        depth,
        parent,
        fat_min: (lo - Vec3::splat(eps)).to_array(),
        fat_max: (hi + Vec3::splat(eps)).to_array(),
    }
}

/// Bytes a level's fill needs per candidate reference: the (cell, id) pair, the index entry and,
/// with `copy`, the triangle.
pub fn bytes_per_candidate(copy: bool) -> f64 {
    12.0 + if copy { 36.0 } else { 0.0 }
}

/// Refuse more cells than a u32 offsets array can number.
pub fn check_cell_count(cells: u64, key: &str, value: String) -> Result<(), BuildError> {
    if cells >= u32::MAX as u64 {
        return Err(BuildError::BadParam {
            key: key.into(),
            value,
            reason: format!("{cells} cells, more than a u32 cell index holds (< 2^32 − 1)"),
        });
    }
    Ok(())
}
