//! Uniform grid with the 3D-DDA of Amanatides & Woo (1987), and the storage and traversal the
//! recursive grid ([`crate::structures::rgrid`]) reuses.
//!
//! # Layout
//!
//! About λ·N cells (`density=λ`) shaped to the scene box, or `res=NXxNYxNZ`. Cell planes are
//! stored explicitly per axis (`lo`, `hi` exact, interior ones rounded once from f64), so the
//! build and the traversal use the very same f32 planes. Storage is one `u32` offsets array
//! (cells + 1) and one `u32` index array (ascending triangle ids per cell), plus by default a
//! copy of the triangles in index order (`copy=true`: the cell's triangles are contiguous), and
//! one occupancy bit per cell (read before the offsets, so empty cells touch no large array).
//! Mailboxing (`mailbox=true`, default) is the kd-tree's 32-entry direct-mapped table.
//!
//! # Exactness against brute force
//!
//! As in the kd-tree ([`crate::structures::kdtree::traverse`]), every triangle is tested over the
//! ray's whole interval `[t_min, best]` and replaces the best hit on a smaller `t` or an equal `t`
//! with a lower id, so the result is brute force's as long as every triangle that could win is
//! tested. Two mechanisms make sure of it:
//!
//! - **Fat cells** (build). A triangle is stored in every cell whose box enlarged by
//!   ε = 2⁻¹⁸·max(extent, |coordinates|) of the root box ([`build::FAT_REL`]) it may touch
//!   (conservative SAT [`crate::conservative::tri_overlaps_box`], or its box with
//!   `exact_overlap=false`). This covers the distance by which a kernel may report a hit for a
//!   ray passing beside a triangle (watertight: a few ulps of |vertex − origin|, i.e. below ε for
//!   origins within ~16 scene sizes), e.g. a ray lying just beside a cell face, parallel to it.
//!   Rays are clipped to the root box enlarged by ε too.
//! - **Margins** (traversal). Plane crossings `T = (plane − o)·(1/d)` carry a relative error
//!   ≤ γ(3); each crossing is treated as the interval `[T − m, T + m]`, `m ≥ κ·|T| + κ_abs·L/|d|∞`
//!   (the kd-tree's margin, [`crate::conservative::margin`]; computed as `T·(1 ∓ 2κ) ∓ slack`
//!   so that its own roundings stay inside it). On each axis the candidate cells at
//!   `t` are those whose crossing interval, so widened, contains `t` (one or two cells), and a cell
//!   is visited when it becomes a candidate on all three axes: the walk (`traverse::walk`) is an
//!   event sweep over the widened crossings. Each axis's index only grows, so each cell becomes a
//!   candidate at most once (visited once), and every cell the exact ray touches, even for less
//!   than an ulp at a vertex or along a face, is visited (no skip). The common step (no other
//!   crossing within the margins) is one plain DDA step. An axis with `±0` (or `1/d = ±inf`)
//!   component keeps the cells whose closed slab holds the origin: two for a ray lying in a cell
//!   face. The entry cell is clamped (the outer cells extend to infinity on their axis).
//! - **Early termination**: the walk stops when the next cell's entry `T − m` is beyond
//!   `best + m(best)` (the kd-tree's test), so a hit found at `T + δ` past a cell exit never
//!   stops the walk before the cell where a closer or equal-`t`, lower-id hit may be.
//!
//! The argument is the kd-tree's, with the watertight kernel's error bounds; Möller–Trumbore's
//! error grows for grazing rays and is covered in practice (tests check both bit for bit).
//! A `1/d` that overflows for a nonzero denormal component is treated as 0 (that ray moves by
//! less than 10⁻⁸ on that axis for t < 10³⁰).

pub mod build;
pub mod data;
pub mod params;
pub(crate) mod traverse;

pub use data::{GridData, Level};
pub use params::GridParams;

use crate::accel::{check_budget, Accel, Build, BuildError, BuildStats, Counters};
use crate::geom::{Hit, Ray};
use crate::kernel::Kernel;
use crate::scene::Scene;
use build::{
    bytes_per_candidate, candidate_count, check_cell_count, fat_eps, fat_limited, fill, push_level,
    resolution,
};
use data::NONE;
use params::MAX_RES_AXIS;
use std::marker::PhantomData;
use std::sync::Arc;

/// Check that a structure instance is compiled for the kernel the parameters name.
pub(crate) fn check_kernel<K: Kernel>(kind: crate::kernel::KernelKind) -> Result<(), BuildError> {
    if kind.name() != K::NAME {
        return Err(BuildError::BadParam {
            key: "kernel".into(),
            value: kind.name().into(),
            reason: format!("this instance is compiled for kernel {}", K::NAME),
        });
    }
    Ok(())
}

/// Fill the triangles in index order (`copy`) or keep the scene's soup.
pub(crate) fn triangle_store(
    soup: Vec<[glam::Vec3; 3]>,
    index: &[u32],
    copy: bool,
) -> Vec<[glam::Vec3; 3]> {
    if copy {
        index.iter().map(|&i| soup[i as usize]).collect()
    } else {
        soup
    }
}

/// The root box: the scene bounds (a point at the origin for an empty scene).
pub(crate) fn root_box(scene: &Scene) -> (glam::Vec3, glam::Vec3) {
    let b = scene.bounds();
    if b.is_empty() {
        (glam::Vec3::ZERO, glam::Vec3::ZERO)
    } else {
        (b.min, b.max)
    }
}

/// A uniform grid over a scene with kernel `K`.
pub struct Grid<K: Kernel> {
    scene: Arc<Scene>,
    params: GridParams,
    data: GridData,
    _k: PhantomData<K>,
}

impl<K: Kernel> Grid<K> {
    /// The grid's arrays.
    pub fn data(&self) -> &GridData {
        &self.data
    }

    /// Cells per axis.
    pub fn resolution(&self) -> [u32; 3] {
        self.data.levels[0].res
    }

    /// The scene.
    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }

    /// Switch mailboxing on or off without rebuilding.
    pub fn set_mailbox(&mut self, on: bool) {
        self.params.mailbox = on;
    }
}

impl<K: Kernel> Build for Grid<K> {
    type Params = GridParams;

    fn build(scene: Arc<Scene>, p: &GridParams) -> Result<Self, BuildError> {
        check_kernel::<K>(p.kernel)?;
        let n = scene.num_triangles();
        let (lo, hi) = root_box(&scene);
        let eps = fat_eps(&crate::geom::Aabb::new(lo, hi));
        let res = match p.res {
            Some(r) => r,
            None => fat_limited(
                resolution(scene.bounds().extent(), n, p.density, MAX_RES_AXIS),
                hi - lo,
                eps,
            ),
        };
        let cells: u64 = res.iter().map(|&r| r as u64).product();
        let what = format!("grid of {}x{}x{} cells", res[0], res[1], res[2]);
        check_cell_count(
            cells,
            if p.res.is_some() { "res" } else { "density" },
            what.clone(),
        )?;
        check_budget(&what, cells as f64 * 8.0, "mem_limit", p.mem_limit)?;
        let mut planes = Vec::new();
        let level = push_level(&mut planes, lo, hi, res, 0, 0, NONE, eps);
        let soup = scene.triangle_soup();
        let ids: Vec<u32> = (0..n as u32).collect();
        let pl = [0, 1, 2].map(|a| {
            let o = level.plane_off[a] as usize;
            &planes[o..o + res[a] as usize + 1]
        });
        let cand = candidate_count(&soup, &ids, pl, eps);
        check_budget(
            &format!("{what} with up to {cand} references"),
            cells as f64 * 8.0 + cand as f64 * bytes_per_candidate(p.copy),
            "mem_limit",
            p.mem_limit,
        )?;
        let f = fill(&soup, &ids, &level, pl, eps, p.exact_overlap)?;
        let tris = triangle_store(soup, &f.index, p.copy);
        let occupied = GridData::occupancy(&f.offsets, &[]);
        let data = GridData {
            occupied,
            levels: vec![level],
            planes,
            offsets: f.offsets,
            index: f.index,
            sub: Vec::new(),
            tris,
            copy: p.copy,
            eps,
            bounds: crate::geom::Aabb::new(lo, hi),
            exact: p.exact_overlap,
        };
        Ok(Grid {
            scene,
            params: *p,
            data,
            _k: PhantomData,
        })
    }
}

impl<K: Kernel> Accel for Grid<K> {
    fn name(&self) -> String {
        "grid".into()
    }

    fn params(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self.params).unwrap_or(serde_json::Value::Null);
        if let Some(o) = v.as_object_mut() {
            o.insert("cells".into(), serde_json::json!(self.resolution()));
        }
        v
    }

    #[inline]
    fn intersect<C: Counters>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        if self.params.mailbox {
            traverse::closest::<K, C, true, false>(&self.data, ray, c)
        } else {
            traverse::closest::<K, C, false, false>(&self.data, ray, c)
        }
    }

    #[inline]
    fn occluded<C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
        if self.params.mailbox {
            traverse::any::<K, C, true, false>(&self.data, ray, c)
        } else {
            traverse::any::<K, C, false, false>(&self.data, ray, c)
        }
    }

    fn stats(&self) -> BuildStats {
        self.data.stats()
    }

    fn validate(&self) -> Result<(), String> {
        self.data.validate(&self.scene.triangle_soup())
    }
}
