//! Recursive (hierarchical) grid: a uniform grid whose crowded cells (more than `max_prims`
//! references) hold a uniform sub-grid of their own, shaped to the cell with about λ·count
//! cells, down to `max_depth` levels.
//!
//! Storage and traversal are the uniform grid's ([`crate::structures::grid`]): all levels share
//! one planes array, one offsets array over the cells of all levels, one index array and a
//! per-cell sub-grid link; the traversal is the same conservative 3D-DDA at every level, generic
//! over the cell content (a cell with a sub-grid clips the ray to the sub-grid's fat box over
//! the ray's widened interval and walks it recursively, with the same early termination).
//! Sub-grids span their parent cell exactly (same end planes), and a sub-cell holds every
//! triangle of its parent cell's list that the same reference rule (fat cell, exact or box
//! overlap) puts there, so the grid's exactness argument holds level by level.

use crate::accel::{
    check_budget, Accel, Build, BuildError, BuildStats, Counters, DEFAULT_MEM_LIMIT_MIB,
};
use crate::geom::{Aabb, Hit, Ray};
use crate::kernel::{Kernel, KernelKind};
use crate::scene::Scene;
use crate::spec::{parse_bool, parse_kernel, parse_mem_limit, parse_value, ParamSet};
use crate::structures::grid::build::{
    bytes_per_candidate, candidate_count, check_cell_count, fat_eps, fat_limited, fill, push_level,
    resolution, Filled,
};
use crate::structures::grid::data::{GridData, Level, NONE};
use crate::structures::grid::params::{parse_density, MAX_RES_AXIS};
use crate::structures::grid::{check_kernel, root_box, traverse, triangle_store};
use glam::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::marker::PhantomData;
use std::sync::Arc;

/// Most levels (`max_depth`): the traversal recurses once per level.
pub const MAX_LEVELS: u32 = 16;

/// Parameters of [`RGrid`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RGridParams {
    /// Density λ of the sub-grids: a cell with `count` references gets about λ·count cells.
    pub density: f64,
    /// Density of the root level (about `top_density`·N cells).
    pub top_density: f64,
    /// A cell with more references than this gets a sub-grid.
    pub max_prims: u32,
    /// Most levels, root included (1 = a uniform grid).
    pub max_depth: u32,
    /// Reference a triangle only in cells its triangle overlaps (`false`: its box).
    pub exact_overlap: bool,
    /// Store a copy of every referenced triangle in index order.
    pub copy: bool,
    /// Mailboxing (32-entry table).
    pub mailbox: bool,
    /// Ray/triangle kernel.
    pub kernel: KernelKind,
    /// Memory budget of the build in MiB.
    pub mem_limit: u64,
}

impl Default for RGridParams {
    fn default() -> Self {
        RGridParams {
            density: 2.0,
            top_density: 0.1,
            max_prims: 8,
            max_depth: 2,
            exact_overlap: true,
            copy: true,
            mailbox: true,
            kernel: KernelKind::Watertight,
            mem_limit: DEFAULT_MEM_LIMIT_MIB,
        }
    }
}

impl ParamSet for RGridParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[
        (
            "density",
            "number in (0, 10000]: sub-grid cells ≈ density·count (default 2)",
        ),
        (
            "top_density",
            "number in (0, 10000]: root cells ≈ top_density·N (default 0.1)",
        ),
        (
            "max_prims",
            "integer >= 1: subdivide cells with more references (default 8)",
        ),
        (
            "max_depth",
            "integer 1..=16: most levels, root included (default 2)",
        ),
        (
            "exact_overlap",
            "true|false: triangle/cell test (false: bbox only)",
        ),
        (
            "copy",
            "true|false: copy triangles in reference order (default true)",
        ),
        ("mailbox", "true|false: 32-entry mailbox (default true)"),
        ("kernel", "mt|watertight (default watertight)"),
        ("mem_limit", "MiB budget of the build (default 8192)"),
    ];

    fn set(&mut self, key: &str, v: &str) -> Result<(), String> {
        match key {
            "density" => self.density = parse_density(v)?,
            "top_density" => self.top_density = parse_density(v)?,
            "max_prims" => {
                let m: u32 = parse_value(v, "integer >= 1")?;
                if m == 0 {
                    return Err("expected integer >= 1".into());
                }
                self.max_prims = m;
            }
            "max_depth" => {
                let what = format!("integer 1..={MAX_LEVELS} (levels, root included)");
                let d: u32 = parse_value(v, &what)?;
                if !(1..=MAX_LEVELS).contains(&d) {
                    return Err(format!("expected {what}"));
                }
                self.max_depth = d;
            }
            "exact_overlap" => self.exact_overlap = parse_bool(v)?,
            "copy" => self.copy = parse_bool(v)?,
            "mailbox" => self.mailbox = parse_bool(v)?,
            "kernel" => self.kernel = parse_kernel(v)?,
            "mem_limit" => self.mem_limit = parse_mem_limit(v)?,
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}

/// A recursive grid over a scene with kernel `K`.
pub struct RGrid<K: Kernel> {
    scene: Arc<Scene>,
    params: RGridParams,
    data: GridData,
    _k: PhantomData<K>,
}

impl<K: Kernel> RGrid<K> {
    /// The arrays of all levels.
    pub fn data(&self) -> &GridData {
        &self.data
    }

    /// Switch mailboxing on or off without rebuilding.
    pub fn set_mailbox(&mut self, on: bool) {
        self.params.mailbox = on;
    }

    /// The scene.
    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }
}

/// A level under construction: its description (planes local to `planes`) and its cells.
struct Built {
    level: Level,
    planes: Vec<f32>,
    cells: Filled,
}

/// The local coordinates of cell `local` of a level with `res`.
fn coords(res: [u32; 3], local: u32) -> [u32; 3] {
    [
        local % res[0],
        (local / res[0]) % res[1],
        local / (res[0] * res[1]),
    ]
}

/// Check `p` and build every level breadth first; levels come out in the order of their first
/// cells, children after their parents.
fn build_levels(
    soup: &[[Vec3; 3]],
    lo: Vec3,
    hi: Vec3,
    eps: f32,
    p: &RGridParams,
) -> Result<Vec<Built>, BuildError> {
    let n = soup.len();
    let res = fat_limited(
        resolution(hi - lo, n, p.top_density, MAX_RES_AXIS),
        hi - lo,
        eps,
    );
    let mut total_cells: u64 = res.iter().map(|&r| r as u64).product();
    let what = |cells: u64| format!("recursive grid of {cells} cells");
    check_cell_count(total_cells, "density", what(total_cells))?;
    let mut bytes = total_cells as f64 * 12.0;
    check_budget(&what(total_cells), bytes, "mem_limit", p.mem_limit)?;
    let mut planes = Vec::new();
    let root = push_level(&mut planes, lo, hi, res, 0, 0, NONE, eps);
    let ids: Vec<u32> = (0..n as u32).collect();
    let pl = level_planes(&root, &planes);
    let cand = candidate_count(soup, &ids, pl, eps);
    bytes += cand as f64 * bytes_per_candidate(p.copy);
    check_budget(&what(total_cells), bytes, "mem_limit", p.mem_limit)?;
    let cells = fill(soup, &ids, &root, pl, eps, p.exact_overlap)?;
    let mut out = vec![Built {
        level: root,
        planes,
        cells,
    }];
    let mut start = 0;
    for depth in 1..p.max_depth {
        // The crowded cells of the previous depth's levels, in level then cell order.
        let mut jobs: Vec<(usize, u32)> = Vec::new();
        for (li, b) in out.iter().enumerate().skip(start) {
            for local in 0..b.level.cell_count() as u32 {
                let o = &b.cells.offsets;
                if o[local as usize + 1] - o[local as usize] > p.max_prims {
                    jobs.push((li, local));
                }
            }
        }
        start = out.len();
        if jobs.is_empty() {
            break;
        }
        // Describe each sub-grid (planes exactly spanning the parent cell) and size it.
        let specs: Vec<(usize, u32, Level, Vec<f32>, u64)> = jobs
            .par_iter()
            .filter_map(|&(li, local)| {
                let b = &out[li];
                let pp = level_planes(&b.level, &b.planes);
                let c = coords(b.level.res, local);
                let clo = Vec3::from_array([0, 1, 2].map(|a| pp[a][c[a] as usize]));
                let chi = Vec3::from_array([0, 1, 2].map(|a| pp[a][c[a] as usize + 1]));
                let list = cell_list(&b.cells, local);
                let r = fat_limited(
                    resolution(chi - clo, list.len(), p.density, MAX_RES_AXIS),
                    chi - clo,
                    eps,
                );
                if r == [1, 1, 1] {
                    return None;
                }
                let mut planes = Vec::new();
                let level = push_level(&mut planes, clo, chi, r, 0, depth, local, eps);
                let cand = candidate_count(soup, list, level_planes(&level, &planes), eps);
                Some((li, local, level, planes, cand))
            })
            .collect();
        for s in &specs {
            total_cells += s.2.cell_count();
            bytes += s.2.cell_count() as f64 * 12.0 + s.4 as f64 * bytes_per_candidate(p.copy);
        }
        check_cell_count(total_cells, "max_depth", what(total_cells))?;
        check_budget(&what(total_cells), bytes, "mem_limit", p.mem_limit)?;
        let filled: Vec<Result<Built, BuildError>> = specs
            .into_par_iter()
            .map(|(li, local, mut level, planes, _)| {
                let b = &out[li];
                let list = cell_list(&b.cells, local);
                let cells = fill(
                    soup,
                    list,
                    &level,
                    level_planes(&level, &planes),
                    eps,
                    p.exact_overlap,
                )?;
                // Link to the parent by level index for now; made global below.
                level.parent = li as u32;
                level.first_cell = local;
                Ok(Built {
                    level,
                    planes,
                    cells,
                })
            })
            .collect();
        for b in filled {
            out.push(b?);
        }
    }
    Ok(out)
}

/// The triangle list of cell `local` of a built level.
fn cell_list(f: &Filled, local: u32) -> &[u32] {
    &f.index[f.offsets[local as usize] as usize..f.offsets[local as usize + 1] as usize]
}

/// The planes of a level whose offsets point into `planes`.
fn level_planes<'a>(l: &Level, planes: &'a [f32]) -> [&'a [f32]; 3] {
    [0, 1, 2].map(|a| {
        let o = l.plane_off[a] as usize;
        &planes[o..o + l.res[a] as usize + 1]
    })
}

/// Lay the built levels out in the shared arrays: global cells, planes, offsets, index and links.
fn assemble(
    built: Vec<Built>,
    soup: Vec<[Vec3; 3]>,
    eps: f32,
    bounds: Aabb,
    p: &RGridParams,
) -> GridData {
    let mut levels: Vec<Level> = Vec::with_capacity(built.len());
    let mut planes = Vec::new();
    let mut first = 0u32;
    for b in &built {
        let mut l = b.level;
        let base = planes.len() as u32;
        planes.extend_from_slice(&b.planes);
        for o in &mut l.plane_off {
            *o += base;
        }
        if levels.is_empty() {
            l.parent = NONE;
        } else {
            // (parent level index, local cell) -> global parent cell.
            l.parent = levels[l.parent as usize].first_cell + l.first_cell;
        }
        l.first_cell = first;
        first += l.cell_count() as u32;
        levels.push(l);
    }
    let cells = first as usize;
    let mut sub = vec![NONE; cells];
    for (li, l) in levels.iter().enumerate().skip(1) {
        sub[l.parent as usize] = li as u32;
    }
    let mut offsets = Vec::with_capacity(cells + 1);
    let mut index = Vec::new();
    offsets.push(0u32);
    for (b, l) in built.iter().zip(&levels) {
        for local in 0..l.cell_count() as u32 {
            if sub[(l.first_cell + local) as usize] == NONE {
                index.extend_from_slice(cell_list(&b.cells, local));
            }
            offsets.push(index.len() as u32);
        }
    }
    let tris = triangle_store(soup, &index, p.copy);
    GridData {
        occupied: GridData::occupancy(&offsets, &sub),
        levels,
        planes,
        offsets,
        index,
        sub,
        tris,
        copy: p.copy,
        eps,
        bounds,
        exact: p.exact_overlap,
    }
}

impl<K: Kernel> Build for RGrid<K> {
    type Params = RGridParams;

    fn build(scene: Arc<Scene>, p: &RGridParams) -> Result<Self, BuildError> {
        check_kernel::<K>(p.kernel)?;
        let (lo, hi) = root_box(&scene);
        let bounds = Aabb::new(lo, hi);
        let eps = fat_eps(&bounds);
        let soup = scene.triangle_soup();
        let built = build_levels(&soup, lo, hi, eps, p)?;
        let total: u64 = built.iter().map(|b| b.cells.index.len() as u64).sum();
        if total > u32::MAX as u64 {
            return Err(BuildError::BadParam {
                key: "max_depth".into(),
                value: p.max_depth.to_string(),
                reason: format!("{total} references, more than a u32 index holds"),
            });
        }
        let data = assemble(built, soup, eps, bounds, p);
        Ok(RGrid {
            scene,
            params: *p,
            data,
            _k: PhantomData,
        })
    }
}

impl<K: Kernel> Accel for RGrid<K> {
    fn name(&self) -> String {
        "rgrid".into()
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(self.params).unwrap_or(serde_json::Value::Null)
    }

    #[inline]
    fn intersect<C: Counters>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        if self.params.mailbox {
            traverse::closest::<K, C, true, true>(&self.data, ray, c)
        } else {
            traverse::closest::<K, C, false, true>(&self.data, ray, c)
        }
    }

    #[inline]
    fn occluded<C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
        if self.params.mailbox {
            traverse::any::<K, C, true, true>(&self.data, ray, c)
        } else {
            traverse::any::<K, C, false, true>(&self.data, ray, c)
        }
    }

    fn stats(&self) -> BuildStats {
        self.data.stats()
    }

    fn validate(&self) -> Result<(), String> {
        self.data.validate(&self.scene.triangle_soup())
    }
}
