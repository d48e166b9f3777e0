//! Octree of the notes: the scene box split into 8 equal children until a node holds at most
//! `max_prims` triangles or `max_depth` is reached, with both primitive placements of the notes
//! (`placement=leaves`: references duplicated into every leaf a triangle overlaps;
//! `placement=inner`: a triangle overlapping more than one child stays at the inner node).
//!
//! - [`builder`]: exact cells, the conservative triangle-in-cell test, stop rules, memory bound.
//! - [`node`]: the 24-byte node (mid-planes, first child + child mask, reference run).
//! - [`traverse`]: front-to-back traversal by direction signs with per-child slab intervals,
//!   early termination; the exactness argument.
//! - [`stats`]: statistics and `validate()`.

pub mod builder;
pub mod node;
pub mod params;
pub mod stats;
pub mod traverse;

pub use node::OctNode;
pub use params::{OctreeParams, Placement};
pub use stats::OctreeStats;

use crate::accel::{Accel, Build, BuildError, BuildStats, Counters};
use crate::geom::{Aabb, Hit, Ray};
use crate::kernel::Kernel;
use crate::scene::Scene;
use glam::Vec3;
use std::marker::PhantomData;
use std::sync::Arc;

/// An octree over a scene, generic over the ray/triangle kernel `K`.
pub struct Octree<K: Kernel> {
    pub(crate) scene: Arc<Scene>,
    pub(crate) params: OctreeParams,
    pub(crate) nodes: Vec<OctNode>,
    pub(crate) ref_ids: Vec<u32>,
    pub(crate) soup: Vec<[Vec3; 3]>,
    pub(crate) root: Aabb,
    /// Fat-cell half-width ([`crate::conservative::fat_width`]).
    pub(crate) fat: f32,
    _k: PhantomData<K>,
}

impl<K: Kernel> Octree<K> {
    /// The parameters it was built with (and the current mailbox option).
    pub fn octree_params(&self) -> &OctreeParams {
        &self.params
    }

    /// The node array (root at index 0).
    pub fn nodes(&self) -> &[OctNode] {
        &self.nodes
    }

    /// Primitive ids of the references, in node (depth-first) order.
    pub fn reference_ids(&self) -> &[u32] {
        &self.ref_ids
    }

    /// The root cell (the scene bounds).
    pub fn root_cell(&self) -> Aabb {
        self.root
    }

    /// The scene.
    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }

    /// Switch mailboxing without rebuilding.
    pub fn set_mailbox(&mut self, on: bool) {
        self.params.mailbox = on;
    }
}

impl<K: Kernel> Build for Octree<K> {
    type Params = OctreeParams;

    fn build(scene: Arc<Scene>, params: &OctreeParams) -> Result<Self, BuildError> {
        if params.kernel.name() != K::NAME {
            return Err(BuildError::BadParam {
                key: "kernel".into(),
                value: params.kernel.name().into(),
                reason: format!("this instance is compiled for kernel {}", K::NAME),
            });
        }
        if params.max_depth > params::MAX_DEPTH {
            return Err(BuildError::BadParam {
                key: "max_depth".into(),
                value: params.max_depth.to_string(),
                reason: format!(
                    "expected 0..={} (the fixed traversal stack)",
                    params::MAX_DEPTH
                ),
            });
        }
        if params.max_prims == 0 {
            return Err(BuildError::BadParam {
                key: "max_prims".into(),
                value: "0".into(),
                reason: "expected integer >= 1".into(),
            });
        }
        let soup = scene.triangle_soup();
        let root = scene.bounds();
        let built = if soup.is_empty() {
            builder::Built {
                nodes: vec![OctNode::leaf(0, 0)],
                ref_ids: Vec::new(),
            }
        } else {
            builder::build(&soup, root, params)?
        };
        Ok(Octree {
            scene,
            params: *params,
            nodes: built.nodes,
            ref_ids: built.ref_ids,
            soup,
            root,
            fat: crate::conservative::fat_width(&root),
            _k: PhantomData,
        })
    }
}

impl<K: Kernel> Accel for Octree<K> {
    fn name(&self) -> String {
        "octree".into()
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(self.params).unwrap_or(serde_json::Value::Null)
    }

    #[inline]
    fn intersect<C: Counters>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        if self.params.mailbox {
            self.closest::<true, C>(ray, c)
        } else {
            self.closest::<false, C>(ray, c)
        }
    }

    #[inline]
    fn occluded<C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
        if self.params.mailbox {
            self.any::<true, C>(ray, c)
        } else {
            self.any::<false, C>(ray, c)
        }
    }

    fn stats(&self) -> BuildStats {
        self.octree_stats().build_stats()
    }

    fn validate(&self) -> Result<(), String> {
        self.validate_tree()
    }
}
