//! The storage shared by the uniform and the recursive grid: levels (a uniform grid each), their
//! planes, one offsets array over all cells of all levels, one index array, the sub-grid link of
//! each cell (recursive grid only) and the triangles in index order; the reference rule of which
//! cells hold a triangle (fat cells, candidate ranges, [`stored_in`]), applied by the fill in
//! [`super::build`] and checked by `validate()`; plus statistics.

use crate::accel::BuildStats;
use crate::conservative::tri_overlaps_box;
use crate::geom::Aabb;
use glam::Vec3;

/// No sub-grid (in [`GridData::sub`]).
pub const NONE: u32 = u32::MAX;

/// One uniform grid level (the root, or the sub-grid of one cell).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Level {
    /// Cells per axis.
    pub res: [u32; 3],
    /// Start of each axis's `res + 1` planes in [`GridData::planes`].
    pub plane_off: [u32; 3],
    /// Global index of the level's first cell (cells are x fastest, then y, then z).
    pub first_cell: u32,
    /// Level depth (root 0).
    pub depth: u32,
    /// The global cell this level subdivides (`NONE` for the root).
    pub parent: u32,
    /// The level's box enlarged by the fattening ε (rays are clipped to it).
    pub fat_min: [f32; 3],
    /// Upper corner of the fat box.
    pub fat_max: [f32; 3],
}

impl Level {
    /// Number of cells.
    pub fn cell_count(&self) -> u64 {
        self.res.iter().map(|&r| r as u64).product()
    }

    /// Global index of local cell `c`.
    #[inline(always)]
    pub fn global(&self, c: [u32; 3]) -> u32 {
        self.first_cell + c[0] + self.res[0] * (c[1] + self.res[1] * c[2])
    }
}

/// The cells `first..=last` along one axis whose fat slab `[planes[i] − ε, planes[i+1] + ε]`
/// meets `[lo, hi]`, clamped to the grid (the first and last cell extend to infinity).
#[inline]
pub fn axis_range(planes: &[f32], lo: f32, hi: f32, eps: f32) -> (u32, u32) {
    let inner = &planes[1..planes.len() - 1];
    let first = inner.partition_point(|&p| p + eps < lo);
    let last = inner.partition_point(|&p| p - eps <= hi);
    (first as u32, last.max(first) as u32)
}

/// The fat box of cell `cell` of a level with planes `planes`.
#[inline]
pub fn fat_cell(planes: [&[f32]; 3], cell: [u32; 3], eps: f32) -> Aabb {
    let lo = Vec3::from_array([0, 1, 2].map(|a| planes[a][cell[a] as usize] - eps));
    let hi = Vec3::from_array([0, 1, 2].map(|a| planes[a][cell[a] as usize + 1] + eps));
    Aabb::new(lo, hi)
}

/// The candidate cell range (inclusive, per axis) of triangle `tri`: the cells its bounding box
/// meets (fat cells).
#[inline]
pub fn tri_range(planes: [&[f32]; 3], tri: &[Vec3; 3], eps: f32) -> [(u32, u32); 3] {
    let lo = tri[0].min(tri[1]).min(tri[2]);
    let hi = tri[0].max(tri[1]).max(tri[2]);
    [0, 1, 2].map(|a| axis_range(planes[a], lo[a], hi[a], eps))
}

/// The reference rule: whether `tri` is stored in `cell` (of candidate range `r`): every cell of
/// its box range when `exact` is off or the range spans several cells on one axis at most, else
/// the conservative SAT test on the fat cell. The shortcut only ever adds references: a triangle
/// whose box meets a single fat slab on two axes meets, being connected, every fat slab of its
/// range on the third, inside that one slab of the other two (the SAT test would say so too,
/// unless the triangle sticks out of a sub-grid's box, where a reference too many is harmless).
#[inline]
pub fn stored_in(
    planes: [&[f32]; 3],
    tri: &[Vec3; 3],
    r: &[(u32, u32); 3],
    cell: [u32; 3],
    eps: f32,
    exact: bool,
) -> bool {
    let spans = r.iter().filter(|&&(a, b)| b > a).count();
    !exact || spans <= 1 || tri_overlaps_box(tri, &fat_cell(planes, cell, eps))
}

/// All arrays of a (recursive) grid.
pub struct GridData {
    /// Levels; `levels[0]` is the root.
    pub levels: Vec<Level>,
    /// Planes of every level and axis.
    pub planes: Vec<f32>,
    /// Per global cell, plus one: the cell's run of `index` (empty for a cell with a sub-grid).
    pub offsets: Vec<u32>,
    /// Triangle ids of every leaf cell.
    pub index: Vec<u32>,
    /// Per global cell, its sub-grid's level or [`NONE`]; empty for a uniform grid.
    pub sub: Vec<u32>,
    /// One bit per global cell: set when it holds references or a sub-grid (a small array the
    /// walk reads before touching `offsets`, so empty cells cost no access to the large arrays).
    pub occupied: Vec<u64>,
    /// With `copy`: the triangle of every reference, in index order; otherwise the scene's soup.
    pub tris: Vec<[Vec3; 3]>,
    /// Whether `tris` is the copy in index order.
    pub copy: bool,
    /// The fattening ε of cells.
    pub eps: f32,
    /// The root box.
    pub bounds: Aabb,
    /// Whether triangles were stored by the exact overlap test (else by their box).
    pub exact: bool,
}

impl GridData {
    /// The planes of `level` on the three axes.
    #[inline(always)]
    pub fn level_planes(&self, l: &Level) -> [&[f32]; 3] {
        [0, 1, 2].map(|a| {
            let o = l.plane_off[a] as usize;
            &self.planes[o..o + l.res[a] as usize + 1]
        })
    }

    /// Whether global cell `c` holds references or a sub-grid.
    #[inline(always)]
    pub fn is_occupied(&self, c: u32) -> bool {
        self.occupied[(c >> 6) as usize] & (1u64 << (c & 63)) != 0
    }

    /// The occupancy bits of `offsets` and `sub`.
    pub fn occupancy(offsets: &[u32], sub: &[u32]) -> Vec<u64> {
        let cells = offsets.len().saturating_sub(1);
        let mut bits = vec![0u64; cells.div_ceil(64)];
        for c in 0..cells {
            if offsets[c] != offsets[c + 1] || sub.get(c).is_some_and(|&s| s != NONE) {
                bits[c >> 6] |= 1 << (c & 63);
            }
        }
        bits
    }

    /// Sub-grid of global cell `c`, if any.
    #[inline(always)]
    pub fn sub_of(&self, c: u32) -> Option<u32> {
        self.sub.get(c as usize).copied().filter(|&s| s != NONE)
    }

    /// Statistics: nodes = cells of all levels, leaves = cells without sub-grid, empty leaves,
    /// references, bytes of all arrays, depth = levels (1 for a uniform grid).
    pub fn stats(&self) -> BuildStats {
        let cells = self.offsets.len().saturating_sub(1);
        let mut leaves = 0u64;
        let mut empty = 0u64;
        let mut depth_sum = 0f64;
        let mut max_depth = 0u32;
        for l in &self.levels {
            max_depth = max_depth.max(l.depth + 1);
            for c in l.first_cell..l.first_cell + l.cell_count() as u32 {
                if self.sub_of(c).is_none() {
                    leaves += 1;
                    depth_sum += (l.depth + 1) as f64;
                    if self.offsets[c as usize] == self.offsets[c as usize + 1] {
                        empty += 1;
                    }
                }
            }
        }
        let bytes = 4
            * (self.offsets.len() + self.index.len() + self.sub.len() + self.planes.len())
            + 8 * self.occupied.len()
            + if self.copy { 36 * self.tris.len() } else { 0 }
            + std::mem::size_of::<Level>() * self.levels.len();
        BuildStats {
            nodes: cells as u64,
            leaves,
            empty_leaves: empty,
            references: self.index.len() as u64,
            bytes: bytes as u64,
            max_depth,
            mean_leaf_depth: if leaves > 0 {
                depth_sum / leaves as f64
            } else {
                0.0
            },
            sah_cost: None,
        }
    }

    /// Check the invariants, `soup` being the scene's triangles: offsets non-decreasing over all
    /// cells with the last equal to the index length; every index a triangle; levels' planes
    /// non-decreasing, sub-grids exactly covering their parent cell and linked both ways; the
    /// copied triangles equal to the referenced ones; and every leaf cell holding exactly the
    /// triangles of its parent's list (all triangles for the root) that the reference rule
    /// ([`stored_in`]) puts there, so a triangle is in every cell it overlaps and (exact overlap)
    /// in no cell it does not.
    pub fn validate(&self, soup: &[[Vec3; 3]]) -> Result<(), String> {
        let n = soup.len();
        let cells: u64 = self.levels.iter().map(|l| l.cell_count()).sum();
        if self.offsets.len() as u64 != cells + 1 {
            return Err(format!(
                "{} offsets for {cells} cells (expected cells + 1)",
                self.offsets.len()
            ));
        }
        if let Some(c) = self.offsets.windows(2).position(|w| w[0] > w[1]) {
            return Err(format!("offsets decrease at cell {c}"));
        }
        if *self.offsets.last().unwrap_or(&0) as usize != self.index.len() {
            return Err(format!(
                "last offset {} differs from the index length {}",
                self.offsets.last().unwrap_or(&0),
                self.index.len()
            ));
        }
        if let Some(i) = self.index.iter().position(|&t| t as usize >= n) {
            return Err(format!(
                "index[{i}] = {} is not a triangle (N = {n})",
                self.index[i]
            ));
        }
        if self.copy {
            if self.tris.len() != self.index.len() {
                return Err("triangle copy and index differ in length".into());
            }
            if let Some(i) =
                (0..self.index.len()).find(|&i| self.tris[i] != soup[self.index[i] as usize])
            {
                return Err(format!(
                    "copied triangle {i} differs from triangle {}",
                    self.index[i]
                ));
            }
        }
        if self.occupied != Self::occupancy(&self.offsets, &self.sub) {
            return Err("occupancy bits differ from the cells' contents".into());
        }
        if !self.sub.is_empty() && self.sub.len() as u64 != cells {
            return Err("sub-grid links do not cover every cell".into());
        }
        let mut first = 0u64;
        for (li, l) in self.levels.iter().enumerate() {
            if l.first_cell as u64 != first {
                return Err(format!(
                    "level {li} starts at cell {} instead of {first}",
                    l.first_cell
                ));
            }
            first += l.cell_count();
            let p = self.level_planes(l);
            for (a, pa) in p.iter().enumerate() {
                if pa.windows(2).any(|w| {
                    w[0].partial_cmp(&w[1]) == Some(std::cmp::Ordering::Greater) || w[0].is_nan()
                }) {
                    return Err(format!("level {li}: planes of axis {a} not ordered"));
                }
            }
            if li == 0 {
                if l.parent != NONE {
                    return Err("the root level has a parent".into());
                }
                continue;
            }
            let parent = l.parent;
            // Levels are ordered by first cell (checked above for the levels before this one).
            let at = self.levels[..li].partition_point(|q| q.first_cell <= parent);
            let Some(pl) = at
                .checked_sub(1)
                .map(|i| &self.levels[i])
                .filter(|q| (parent as u64) < q.first_cell as u64 + q.cell_count())
            else {
                return Err(format!(
                    "level {li}: parent cell {parent} in no earlier level"
                ));
            };
            if self.sub_of(parent) != Some(li as u32) {
                return Err(format!(
                    "level {li}: parent cell {parent} does not link to it"
                ));
            }
            if l.depth != pl.depth + 1 {
                return Err(format!(
                    "level {li}: depth {} under a level of depth {}",
                    l.depth, pl.depth
                ));
            }
            if self.offsets[parent as usize] != self.offsets[parent as usize + 1] {
                return Err(format!("cell {parent} has both references and a sub-grid"));
            }
            let local = parent - pl.first_cell;
            let pc = [
                local % pl.res[0],
                (local / pl.res[0]) % pl.res[1],
                local / (pl.res[0] * pl.res[1]),
            ];
            let pp = self.level_planes(pl);
            for a in 0..3 {
                let (lo, hi) = (pp[a][pc[a] as usize], pp[a][pc[a] as usize + 1]);
                if p[a][0] != lo || p[a][l.res[a] as usize] != hi {
                    return Err(format!(
                        "level {li}: axis {a} spans [{}, {}], not its parent cell [{lo}, {hi}]",
                        p[a][0], p[a][l.res[a] as usize]
                    ));
                }
            }
        }
        if !self.sub.is_empty() {
            for (c, &s) in self.sub.iter().enumerate() {
                if s != NONE
                    && (s as usize >= self.levels.len()
                        || self.levels[s as usize].parent != c as u32)
                {
                    return Err(format!(
                        "cell {c} links to level {s}, whose parent is another cell"
                    ));
                }
            }
        }
        let all: Vec<u32> = (0..n as u32).collect();
        self.validate_level(0, &all, soup)
    }

    /// Leaf cells of level `li` hold exactly the triangles of `list` the rule puts there; recurse
    /// into sub-grids with the triangles their parent cell would hold.
    fn validate_level(&self, li: usize, list: &[u32], soup: &[[Vec3; 3]]) -> Result<(), String> {
        let l = &self.levels[li];
        let planes = self.level_planes(l);
        let cells = l.cell_count() as usize;
        let mut expect: Vec<Vec<u32>> = vec![Vec::new(); cells];
        for &id in list {
            let tri = &soup[id as usize];
            let r = tri_range(planes, tri, self.eps);
            for k in r[2].0..=r[2].1 {
                for j in r[1].0..=r[1].1 {
                    for i in r[0].0..=r[0].1 {
                        if stored_in(planes, tri, &r, [i, j, k], self.eps, self.exact) {
                            expect[(l.global([i, j, k]) - l.first_cell) as usize].push(id);
                        }
                    }
                }
            }
        }
        for (local, want) in expect.iter().enumerate() {
            let g = l.first_cell as usize + local;
            if let Some(s) = self.sub_of(g as u32) {
                self.validate_level(s as usize, want, soup)?;
                continue;
            }
            let have = &self.index[self.offsets[g] as usize..self.offsets[g + 1] as usize];
            if have != want.as_slice() {
                let missing = want.iter().find(|t| !have.contains(t));
                let extra = have.iter().find(|t| !want.contains(t));
                let res = l.res;
                let c = [
                    local as u32 % res[0],
                    (local as u32 / res[0]) % res[1],
                    local as u32 / (res[0] * res[1]),
                ];
                return Err(match (missing, extra) {
                    (Some(t), _) => format!(
                        "level {li} cell {c:?} (box {:?}): triangle {t} overlaps it but is not referenced",
                        fat_cell(planes, c, self.eps)
                    ),
                    (None, Some(t)) => format!(
                        "level {li} cell {c:?}: triangle {t} referenced but does not overlap it"
                    ),
                    _ => format!("level {li} cell {c:?}: references out of order or duplicated"),
                });
            }
        }
        Ok(())
    }
}
