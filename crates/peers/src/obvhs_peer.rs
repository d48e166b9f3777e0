//! `obvhs` (crates.io `obvhs`, CPU single-ray traversal): its compressed wide BVH8 (CWBVH) or its
//! binary BVH2, built with one of its presets over triangle leaves.

use accel_core::accel::{Accel, Build, BuildError, BuildStats, Counters};
use accel_core::kernel::{Kernel, MollerTrumbore};
use accel_core::spec::{parse_choice, ParamSet};
use accel_core::{Hit, Ray, Scene};
use obvhs::bvh2::Bvh2;
use obvhs::cwbvh::CwBvh;
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;
use obvhs_glam::Vec3A;
use serde::Serialize;
use std::sync::Arc;
use std::time::Duration;

/// obvhs's build presets, fastest build first.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// `BvhBuildParams::fastest_build`.
    Fastest,
    /// `BvhBuildParams::very_fast_build`.
    VeryFast,
    /// `BvhBuildParams::fast_build`.
    Fast,
    /// `BvhBuildParams::medium_build` (obvhs: "around the same build time as embree").
    #[default]
    Medium,
    /// `BvhBuildParams::slow_build` (spatial pre-splits).
    Slow,
    /// `BvhBuildParams::very_slow_build` (spatial pre-splits).
    VerySlow,
}

impl Preset {
    /// Every preset, fastest build first, with its spec name.
    pub const ALL: [(&'static str, Preset); 6] = [
        ("fastest", Preset::Fastest),
        ("very_fast", Preset::VeryFast),
        ("fast", Preset::Fast),
        ("medium", Preset::Medium),
        ("slow", Preset::Slow),
        ("very_slow", Preset::VerySlow),
    ];

    /// obvhs's parameters of this preset.
    pub fn params(self) -> BvhBuildParams {
        match self {
            Preset::Fastest => BvhBuildParams::fastest_build(),
            Preset::VeryFast => BvhBuildParams::very_fast_build(),
            Preset::Fast => BvhBuildParams::fast_build(),
            Preset::Medium => BvhBuildParams::medium_build(),
            Preset::Slow => BvhBuildParams::slow_build(),
            Preset::VerySlow => BvhBuildParams::very_slow_build(),
        }
    }
}

/// obvhs's node layouts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Layout {
    /// Compressed wide BVH8 (Ylitie et al. 2017), 80-byte nodes, up to 3 triangles per leaf.
    #[default]
    Cwbvh,
    /// Binary BVH (PLOC + reinsertion), collapsed leaves.
    Bvh2,
}

/// Parameters of [`Obvhs`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ObvhsParams {
    /// Build preset.
    pub preset: Preset,
    /// Node layout.
    pub layout: Layout,
}

impl ParamSet for ObvhsParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[
        (
            "preset",
            "fastest|very_fast|fast|medium|slow|very_slow (obvhs's build presets, default medium)",
        ),
        ("layout", "cwbvh|bvh2 (default cwbvh)"),
    ];
    fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        match key {
            "preset" => self.preset = parse_choice(value, &Preset::ALL)?,
            "layout" => {
                self.layout =
                    parse_choice(value, &[("cwbvh", Layout::Cwbvh), ("bvh2", Layout::Bvh2)])?
            }
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}

enum Tree {
    Cw(CwBvh),
    Two(Bvh2),
}

/// An obvhs BVH over the scene's triangles.
pub struct Obvhs {
    params: ObvhsParams,
    tris: Vec<Triangle>,
    ours: Vec<[accel_core::Vec3; 3]>,
    tree: Option<Tree>,
    /// The statistics, computed on the first `stats()` call (obvhs's validation walk is a full
    /// pass over the tree).
    stats: std::sync::OnceLock<BuildStats>,
}

fn v3a(v: accel_core::Vec3) -> Vec3A {
    Vec3A::new(v.x, v.y, v.z)
}

fn oray(ray: &Ray) -> obvhs::ray::Ray {
    obvhs::ray::Ray::new(v3a(ray.org), v3a(ray.dir), ray.t_min, ray.t_max)
}

impl Build for Obvhs {
    type Params = ObvhsParams;
    fn build(scene: Arc<Scene>, p: &ObvhsParams) -> Result<Self, BuildError> {
        let ours = scene.triangle_soup();
        let tris: Vec<Triangle> = ours
            .iter()
            .map(|t| Triangle {
                v0: v3a(t[0]),
                v1: v3a(t[1]),
                v2: v3a(t[2]),
            })
            .collect();
        let tree = if tris.is_empty() {
            None
        } else {
            let mut core = Duration::ZERO;
            Some(match p.layout {
                Layout::Cwbvh => Tree::Cw(obvhs::cwbvh::builder::build_cwbvh_from_tris(
                    &tris,
                    p.preset.params(),
                    &mut core,
                )),
                Layout::Bvh2 => Tree::Two(obvhs::bvh2::builder::build_bvh2_from_tris(
                    &tris,
                    p.preset.params(),
                    &mut core,
                )),
            })
        };
        Ok(Obvhs {
            params: *p,
            tris,
            ours,
            tree,
            stats: std::sync::OnceLock::new(),
        })
    }
}

impl Obvhs {
    /// The build statistics: node and index arrays of either layout, leaves and depth from obvhs's
    /// own validation walk.
    fn compute_stats(&self) -> BuildStats {
        let tri_bytes = std::mem::size_of_val(self.tris.as_slice()) as u64;
        let (nodes, node_bytes, indices, leaves, depth) = match &self.tree {
            None => return BuildStats::default(),
            Some(Tree::Cw(b)) => {
                let v = b.validate(&self.tris, false);
                let nb = std::mem::size_of_val(b.nodes.as_slice());
                (
                    b.nodes.len(),
                    nb,
                    &b.primitive_indices,
                    v.leaf_count,
                    v.max_depth,
                )
            }
            Some(Tree::Two(b)) => {
                let v = b.validate(&self.tris, false, false);
                let nb = std::mem::size_of_val(b.nodes.as_slice());
                (
                    b.nodes.len(),
                    nb,
                    &b.primitive_indices,
                    v.leaf_count,
                    v.max_depth,
                )
            }
        };
        BuildStats {
            nodes: nodes as u64,
            leaves: leaves as u64,
            references: indices.len() as u64,
            bytes: (node_bytes + std::mem::size_of_val(indices.as_slice())) as u64 + tri_bytes,
            max_depth: depth,
            ..BuildStats::default()
        }
    }

    /// Barycentrics of the hit on triangle `prim` at `t` (obvhs returns only t): our Möller–Trumbore
    /// over the whole line, 0 when it disagrees.
    fn uv(&self, ray: &Ray, prim: u32) -> (f32, f32) {
        let pre = MollerTrumbore::prepare(ray);
        MollerTrumbore::intersect(
            &pre,
            &self.ours[prim as usize],
            f32::NEG_INFINITY,
            f32::INFINITY,
        )
        .map_or((0.0, 0.0), |(_, u, v)| (u, v))
    }
}

impl Accel for Obvhs {
    fn name(&self) -> String {
        "obvhs".into()
    }
    fn params(&self) -> serde_json::Value {
        serde_json::to_value(self.params).expect("plain data")
    }
    fn intersect<C: Counters>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        let tree = self.tree.as_ref()?;
        let r = oray(ray);
        // Our own best (t, prim): obvhs keeps the first of equal-t hits; the closure sees every
        // tested triangle, so equal-t ties go to the lowest id among those it reached.
        let mut best: Option<(f32, u32)> = None;
        let mut hit = obvhs::ray::RayHit::none();
        let tris = &self.tris;
        let mut test = |indices: &[u32], r: &obvhs::ray::Ray, id: usize| -> f32 {
            c.prim();
            let prim = indices[id];
            let t = tris[prim as usize].intersect(r);
            if t.is_finite() && best.is_none_or(|(bt, bp)| t < bt || (t == bt && prim < bp)) {
                best = Some((t, prim));
            }
            t
        };
        match tree {
            Tree::Cw(b) => {
                b.ray_traverse(r, &mut hit, |r, id| test(&b.primitive_indices, r, id));
            }
            Tree::Two(b) => {
                b.ray_traverse(r, &mut hit, |r, id| test(&b.primitive_indices, r, id));
            }
        }
        let (t, prim) = best?;
        let (u, v) = self.uv(ray, prim);
        Some(Hit { t, prim, u, v })
    }
    fn occluded<C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
        let Some(tree) = self.tree.as_ref() else {
            return false;
        };
        let r = oray(ray);
        let tris = &self.tris;
        match tree {
            Tree::Cw(b) => !b.ray_traverse_miss(r, |r, id| {
                c.prim();
                tris[b.primitive_indices[id] as usize].intersect(r)
            }),
            Tree::Two(b) => !b.ray_traverse_miss(r, |r, id| {
                c.prim();
                tris[b.primitive_indices[id] as usize].intersect(r)
            }),
        }
    }
    fn stats(&self) -> BuildStats {
        self.stats.get_or_init(|| self.compute_stats()).clone()
    }
    fn validate(&self) -> Result<(), String> {
        // obvhs's own validation asserts (panics) on a violation: report it as the first violation.
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match &self.tree {
            None => {}
            Some(Tree::Cw(b)) => {
                b.validate(&self.tris, false);
            }
            Some(Tree::Two(b)) => {
                b.validate(&self.tris, false, false);
            }
        }));
        r.map_err(|p| format!("obvhs validation: {}", crate::panic_text(&*p)))
    }
    fn exact_contract(&self) -> bool {
        false
    }
}
