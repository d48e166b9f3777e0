//! `bvh` (crates.io `bvh`, svenstaro): its SAH-binned binary BVH with one triangle per leaf, traversed
//! through its own iterators; the triangle test is accel-core's Möller–Trumbore (the crate's own
//! `Ray::intersects_triangle` culls back faces and measures distance along a normalised direction).

use accel_core::accel::{Accel, Build, BuildError, BuildStats, Counters};
use accel_core::kernel::{Kernel, MollerTrumbore};
use accel_core::spec::{parse_choice, ParamSet};
use accel_core::{Hit, Ray, Scene, Vec3};
use bvh::aabb::{Aabb, Bounded};
use bvh::bounding_hierarchy::{BHShape, BoundingHierarchy};
use bvh::bvh::{Bvh, BvhNode};
use bvh::flat_bvh::FlatBvh;
use nalgebra::{Point3, Vector3};
use serde::Serialize;
use std::sync::Arc;

/// How the crate's BVH is walked.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Traversal {
    /// `Bvh::nearest_traverse_iterator`: leaves in order of box entry (a heap), stopping once the
    /// next box starts beyond the closest hit so far.
    #[default]
    Nearest,
    /// `Bvh::traverse_iterator`: every leaf whose box the ray crosses (a stack, no ordering).
    Stack,
    /// The flattened BVH (`Bvh::flatten`, `FlatBvh::traverse`): every leaf whose box the ray
    /// crosses, collected into a vector.
    Flat,
}

/// Parameters of [`BvhCrate`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct BvhParams {
    /// Traversal.
    pub traversal: Traversal,
}

impl ParamSet for BvhParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[(
        "traversal",
        "nearest|stack|flat (the crate's iterators, default nearest)",
    )];
    fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        match key {
            "traversal" => {
                self.traversal = parse_choice(
                    value,
                    &[
                        ("nearest", Traversal::Nearest),
                        ("stack", Traversal::Stack),
                        ("flat", Traversal::Flat),
                    ],
                )?
            }
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}

/// One triangle as the crate's shape: its box and its id.
#[derive(Clone, Copy, Debug)]
pub struct Shape {
    aabb: Aabb<f32, 3>,
    id: u32,
    node: usize,
}

impl Bounded<f32, 3> for Shape {
    fn aabb(&self) -> Aabb<f32, 3> {
        self.aabb
    }
}

impl BHShape<f32, 3> for Shape {
    fn set_bh_node_index(&mut self, i: usize) {
        self.node = i;
    }
    fn bh_node_index(&self) -> usize {
        self.node
    }
}

/// The `bvh` crate's BVH over the scene's triangles.
pub struct BvhCrate {
    params: BvhParams,
    tris: Vec<[Vec3; 3]>,
    shapes: Vec<Shape>,
    bvh: Option<Bvh<f32, 3>>,
    flat: Option<FlatBvh<f32, 3>>,
}

fn p3(v: Vec3) -> Point3<f32> {
    Point3::new(v.x, v.y, v.z)
}

impl Build for BvhCrate {
    type Params = BvhParams;
    fn build(scene: Arc<Scene>, p: &BvhParams) -> Result<Self, BuildError> {
        let tris = scene.triangle_soup();
        let mut shapes: Vec<Shape> = tris
            .iter()
            .enumerate()
            .map(|(i, t)| Shape {
                aabb: Aabb::with_bounds(p3(t[0].min(t[1]).min(t[2])), p3(t[0].max(t[1]).max(t[2]))),
                id: i as u32,
                node: 0,
            })
            .collect();
        let bvh = (!shapes.is_empty()).then(|| Bvh::build(&mut shapes));
        let flat = match (&bvh, p.traversal) {
            (Some(b), Traversal::Flat) => Some(b.flatten()),
            _ => None,
        };
        Ok(BvhCrate {
            params: *p,
            tris,
            shapes,
            bvh,
            flat,
        })
    }
}

impl BvhCrate {
    fn bray(ray: &Ray) -> bvh::ray::Ray<f32, 3> {
        // The crate normalises the direction: boxes are crossed along the same line, and the
        // distances it reports are in units of |dir| (converted back where they are compared).
        bvh::ray::Ray::new(p3(ray.org), Vector3::new(ray.dir.x, ray.dir.y, ray.dir.z))
    }

    fn test<C: Counters>(
        &self,
        pre: &<MollerTrumbore as Kernel>::Pre,
        s: &Shape,
        t_min: f32,
        t_max: f32,
        c: &mut C,
    ) -> Option<Hit> {
        c.prim();
        MollerTrumbore::intersect(pre, &self.tris[s.id as usize], t_min, t_max).map(|(t, u, v)| {
            Hit {
                t,
                prim: s.id,
                u,
                v,
            }
        })
    }
}

fn keep(best: &mut Option<Hit>, h: Hit) {
    if best.is_none_or(|b| h.closer_than(&b)) {
        *best = Some(h);
    }
}

impl Accel for BvhCrate {
    fn name(&self) -> String {
        "bvh".into()
    }
    fn params(&self) -> serde_json::Value {
        serde_json::to_value(self.params).expect("plain data")
    }
    fn intersect<C: Counters>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        let br = Self::bray(ray);
        let pre = MollerTrumbore::prepare(ray);
        let mut best: Option<Hit> = None;
        match self.params.traversal {
            Traversal::Nearest => {
                let len = ray.dir.length();
                for s in bvh.nearest_traverse_iterator(&br, &self.shapes) {
                    if let (Some(b), Some((near, _))) =
                        (best, br.intersection_slice_for_aabb(&s.aabb))
                    {
                        // Leaves come in order of box entry: none after this one can be closer.
                        if near > b.t * len * (1.0 + 1e-5) {
                            break;
                        }
                    }
                    let t_max = best.map_or(ray.t_max, |b| b.t);
                    if let Some(h) = self.test(&pre, s, ray.t_min, t_max, c) {
                        keep(&mut best, h);
                    }
                }
            }
            Traversal::Stack => {
                for s in bvh.traverse_iterator(&br, &self.shapes) {
                    let t_max = best.map_or(ray.t_max, |b| b.t);
                    if let Some(h) = self.test(&pre, s, ray.t_min, t_max, c) {
                        keep(&mut best, h);
                    }
                }
            }
            Traversal::Flat => {
                let flat = self.flat.as_ref().expect("flattened at build");
                for s in flat.traverse(&br, &self.shapes) {
                    let t_max = best.map_or(ray.t_max, |b| b.t);
                    if let Some(h) = self.test(&pre, s, ray.t_min, t_max, c) {
                        keep(&mut best, h);
                    }
                }
            }
        }
        best
    }
    fn occluded<C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
        let Some(bvh) = self.bvh.as_ref() else {
            return false;
        };
        let br = Self::bray(ray);
        let pre = MollerTrumbore::prepare(ray);
        match self.params.traversal {
            Traversal::Flat => self
                .flat
                .as_ref()
                .expect("flattened at build")
                .traverse(&br, &self.shapes)
                .into_iter()
                .any(|s| self.test(&pre, s, ray.t_min, ray.t_max, c).is_some()),
            _ => bvh
                .traverse_iterator(&br, &self.shapes)
                .any(|s| self.test(&pre, s, ray.t_min, ray.t_max, c).is_some()),
        }
    }
    fn stats(&self) -> BuildStats {
        let Some(bvh) = &self.bvh else {
            return BuildStats::default();
        };
        let (mut leaves, mut max_depth, mut depth_sum) = (0u64, 0u32, 0u64);
        let mut stack = vec![(0usize, 0u32)];
        while let Some((i, d)) = stack.pop() {
            match bvh.nodes[i] {
                BvhNode::Leaf { .. } => {
                    leaves += 1;
                    max_depth = max_depth.max(d);
                    depth_sum += d as u64;
                }
                BvhNode::Node {
                    child_l_index,
                    child_r_index,
                    ..
                } => {
                    stack.push((child_l_index, d + 1));
                    stack.push((child_r_index, d + 1));
                }
            }
        }
        let flat_bytes = self
            .flat
            .as_ref()
            .map_or(0, |f| std::mem::size_of_val(f.as_slice()));
        BuildStats {
            nodes: bvh.nodes.len() as u64,
            leaves,
            references: self.shapes.len() as u64,
            bytes: (std::mem::size_of_val(bvh.nodes.as_slice())
                + flat_bytes
                + std::mem::size_of_val(self.shapes.as_slice())
                + std::mem::size_of_val(self.tris.as_slice())) as u64,
            max_depth,
            mean_leaf_depth: depth_sum as f64 / leaves.max(1) as f64,
            ..BuildStats::default()
        }
    }
    fn validate(&self) -> Result<(), String> {
        match &self.bvh {
            Some(b) if !b.is_consistent(&self.shapes) => {
                Err("bvh: is_consistent() is false".into())
            }
            _ => Ok(()),
        }
    }
    fn exact_contract(&self) -> bool {
        false
    }
}
