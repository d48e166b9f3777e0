//! The kd-tree of the notes: every construction and traversal variant, 8-byte nodes.
//!
//! Builders (naive, SAH variants) produce a layout-independent [`BuildNode`] tree; it is then
//! flattened into the node array of the chosen layout ([`node`]: the notes' 8-byte node or a naive
//! wide node), which the traversals ([`traverse`]; two levels per step over a 4-ary array built
//! from it: [`quad`]) read. [`KdTree`] ties it together and
//! implements [`Accel`] and [`Build`]; [`stats`] has the statistics and `validate()`.
//!
//! Contract for builders: the root cell is `scene.bounds()`; leaf lists are ascending primitive
//! ids; a primitive must be in every leaf whose cell its (clipped) triangle overlaps with positive
//! measure (primitives lying in or touching a plane may go to either side or both); splits are
//! finite. Splits the 8-byte node cannot store are stored as the nearest value it can, and the
//! traversal treats planes as slabs of half-width [`node::plane_fuzz`] (see [`node`]), so any
//! finite split is correct; a builder that picks representable planes
//! ([`node::representable_in`]) gets exact cells.

pub mod clip;
pub mod flatten;
pub mod mutant;
pub mod naive;
pub mod node;
pub mod params;
pub mod quad;
pub mod sah;
pub mod stats;
pub mod traverse;

pub use flatten::DfsNode;
pub use node::{CompactLayout, KdLayout, KdNode, NodeView, WideLayout, WideNode};
pub use params::KdParams;
pub use stats::KdStats;

use crate::accel::{Accel, Build, BuildError, BuildStats, Counters};
use crate::geom::{Aabb, Hit, Ray};
use crate::kernel::Kernel;
use crate::scene::Scene;
use glam::Vec3;
use params::{BuildAlgo, ShadowTraversal, Traversal};
use std::marker::PhantomData;
use std::sync::Arc;

/// Builder output, independent of the node layout.
#[derive(Clone, Debug, PartialEq)]
pub enum BuildNode {
    /// A leaf with its primitive references (triangle indices, ascending).
    Leaf {
        /// Triangle indices.
        prims: Vec<u32>,
    },
    /// An inner node: plane `x[axis] = split`; `children[0]` is below, `children[1]` above.
    Inner {
        /// Split axis 0, 1 or 2.
        axis: u8,
        /// Split position.
        split: f32,
        /// Below and above children.
        children: Box<[BuildNode; 2]>,
    },
}

/// A kd-tree over a scene, generic over the ray/triangle kernel `K` and the node layout `L`.
///
/// Built by [`Build::build`] from [`KdParams`] (the registry picks the monomorphisation from
/// `kernel` and `layout`), or from a ready [`BuildNode`] tree with [`KdTree::from_build_node`].
pub struct KdTree<K: Kernel, L: KdLayout> {
    pub(crate) scene: Arc<Scene>,
    pub(crate) params: KdParams,
    pub(crate) layout: L,
    /// Reference ids in leaf order, each leaf padded to a multiple of 4 (see [`flatten`]).
    pub(crate) ref_ids: Vec<u32>,
    /// The references' triangles, four to a pack (see [`flatten`]).
    pub(crate) packs: Vec<crate::kernel::Tri4>,
    pub(crate) dfs: Vec<DfsNode>,
    /// The 4-ary node array (empty unless `traversal=quad` or `shadow=quad` asks for it).
    pub(crate) quad: quad::QuadTree,
    pub(crate) root: Aabb,
    /// Fat width of the root box ([`crate::conservative::fat_width`]): the root clip and the
    /// stackless traversal's boxes are enlarged by it.
    pub(crate) fat: f32,
    /// Largest coordinate magnitude of the root box (the traversal's slab width grows with it).
    pub(crate) coord_max: f32,
    pub(crate) depth: u32,
    pub(crate) inexact_splits: usize,
    _k: PhantomData<K>,
}

/// The 8-byte-node kd-tree with kernel `K`.
pub type CompactKdTree<K> = KdTree<K, CompactLayout>;
/// The naive wide-node kd-tree with kernel `K`.
pub type WideKdTree<K> = KdTree<K, WideLayout>;

/// The primitive ids of one leaf.
#[derive(Clone, Copy, Debug)]
pub enum LeafPrims<'a> {
    /// A single primitive stored in the node itself.
    One([u32; 1]),
    /// A run of the reference array.
    Many(&'a [u32]),
}

impl LeafPrims<'_> {
    /// The ids as a slice.
    pub fn as_slice(&self) -> &[u32] {
        match self {
            LeafPrims::One(a) => a,
            LeafPrims::Many(s) => s,
        }
    }
}

/// Run the builder selected by `params.build`: the tree a [`KdTree`] with these parameters
/// flattens (splits are stored as the nearest representable value, see [`node`]).
pub fn build_tree(scene: &Scene, params: &KdParams) -> Result<BuildNode, BuildError> {
    match params.build {
        BuildAlgo::Naive => Ok(naive::build_naive(scene, params)),
        algo => build_sah_dispatch(scene, params, algo),
    }
}

fn build_sah_dispatch(
    scene: &Scene,
    params: &KdParams,
    _algo: BuildAlgo,
) -> Result<BuildNode, BuildError> {
    Ok(sah::build_sah(scene, params))
}

fn check_monomorphisation<K: Kernel, L: KdLayout>(p: &KdParams) -> Result<(), BuildError> {
    if p.kernel.name() != K::NAME {
        return Err(BuildError::BadParam {
            key: "kernel".into(),
            value: p.kernel.name().into(),
            reason: format!("this instance is compiled for kernel {}", K::NAME),
        });
    }
    if p.layout.name() != L::NAME {
        return Err(BuildError::BadParam {
            key: "layout".into(),
            value: p.layout.name().into(),
            reason: format!("this instance is compiled for layout {}", L::NAME),
        });
    }
    Ok(())
}

impl<K: Kernel, L: KdLayout> KdTree<K, L> {
    /// Flatten a ready tree over `scene` (root cell `scene.bounds()`); splits that the 8-byte node
    /// cannot store are stored as the nearest value it can. `params` sets the traversal options
    /// and is reported by [`Accel::params`]; its `kernel` and `layout` must match `K` and `L`.
    pub fn from_build_node(
        scene: Arc<Scene>,
        params: &KdParams,
        tree: BuildNode,
    ) -> Result<Self, BuildError> {
        check_monomorphisation::<K, L>(params)?;
        let soup = scene.triangle_soup();
        let root = scene.bounds();
        let f = flatten::flatten::<L>(&tree, &soup)?;
        let mut t = KdTree {
            scene,
            params: *params,
            layout: f.layout,
            ref_ids: f.ref_ids,
            packs: f.packs,
            dfs: Vec::new(),
            quad: quad::QuadTree::default(),
            root,
            fat: crate::conservative::fat_width(&root),
            coord_max: root.min.abs().max(root.max.abs()).max_element(),
            depth: f.depth,
            inexact_splits: f.inexact,
            _k: PhantomData,
        };
        t.build_query_arrays()?;
        Ok(t)
    }

    /// Change the query options (closest-hit traversal, any-hit traversal, mailboxing) without
    /// rebuilding; builds the stackless DFS array or the 4-ary node array when first needed
    /// (fails only if the tree is too large for the 4-ary slots).
    pub fn set_query_options(
        &mut self,
        traversal: Traversal,
        shadow: ShadowTraversal,
        mailbox: bool,
    ) -> Result<(), BuildError> {
        self.params.traversal = traversal;
        self.params.shadow = shadow;
        self.params.mailbox = mailbox;
        self.build_query_arrays()
    }

    /// Build the arrays the query options ask for and the tree does not have yet: the stackless
    /// DFS array for `shadow=stackless`, the 4-ary node array for `traversal=quad` or
    /// `shadow=quad` (rebuilt only when it has no node, which for a one-leaf tree is free).
    fn build_query_arrays(&mut self) -> Result<(), BuildError> {
        if self.params.shadow == ShadowTraversal::Stackless && self.dfs.is_empty() {
            self.dfs = self.make_dfs();
        }
        let wants_quad =
            self.params.traversal == Traversal::Quad || self.params.shadow == ShadowTraversal::Quad;
        if wants_quad && self.quad.nodes.is_empty() {
            self.quad = quad::QuadTree::build(&self.layout)?;
        }
        Ok(())
    }

    pub(crate) fn make_dfs(&self) -> Vec<DfsNode> {
        self.make_dfs_from(&self.scene.triangle_soup())
    }

    /// [`KdTree::make_dfs`] from the scene's triangles by id, when the caller has them already.
    pub(crate) fn make_dfs_from(&self, soup: &[[Vec3; 3]]) -> Vec<DfsNode> {
        flatten::dfs_array(
            &self.layout,
            self.root,
            self.fat,
            |c, i| self.leaf_prims(c, i).as_slice().to_vec(),
            soup,
        )
    }

    /// Maximum leaf depth.
    pub fn depth(&self) -> u32 {
        self.depth
    }

    /// The parameters the tree was built with (and the current query options).
    pub fn kd_params(&self) -> &KdParams {
        &self.params
    }

    /// The scene.
    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }

    /// The node array.
    pub fn layout(&self) -> &L {
        &self.layout
    }

    /// Primitive ids of the references, in leaf order, each leaf padded to a multiple of four
    /// with its last id (single-primitive leaves of the compact layout store their id in the
    /// node instead).
    pub fn reference_ids(&self) -> &[u32] {
        &self.ref_ids
    }

    /// The stackless DFS array (empty unless `shadow=stackless` was used).
    pub fn dfs_nodes(&self) -> &[DfsNode] {
        &self.dfs
    }

    /// The root cell (the scene bounds).
    pub fn root_cell(&self) -> Aabb {
        self.root
    }

    /// Number of inner nodes whose split is stored as the nearest representable value rather
    /// than the builder's (0 for the naive builder, which only picks representable planes).
    pub fn inexact_splits(&self) -> usize {
        self.inexact_splits
    }

    /// The primitive ids of a leaf with `count` references at `index` (from [`NodeView::Leaf`]).
    pub fn leaf_prims(&self, count: u32, index: u32) -> LeafPrims<'_> {
        if L::INLINE_SINGLE && count == 1 {
            LeafPrims::One([index])
        } else {
            LeafPrims::Many(&self.ref_ids[index as usize..index as usize + count as usize])
        }
    }
}

impl<K: Kernel, L: KdLayout> Build for KdTree<K, L> {
    type Params = KdParams;

    fn build(scene: Arc<Scene>, params: &KdParams) -> Result<Self, BuildError> {
        check_monomorphisation::<K, L>(params)?;
        let tree = build_tree(&scene, params)?;
        Self::from_build_node(scene, params, tree)
    }
}

impl<K: Kernel, L: KdLayout> Accel for KdTree<K, L> {
    fn name(&self) -> String {
        "kdtree".into()
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(self.params).unwrap_or(serde_json::Value::Null)
    }

    #[inline]
    fn intersect<C: Counters>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        match (self.params.traversal, self.params.mailbox) {
            (Traversal::Iterative, false) => self.closest_iterative::<false, C>(ray, c),
            (Traversal::Iterative, true) => self.closest_iterative::<true, C>(ray, c),
            (Traversal::Recursive, false) => self.closest_recursive::<false, C>(ray, c),
            (Traversal::Recursive, true) => self.closest_recursive::<true, C>(ray, c),
            (Traversal::Quad, false) => self.closest_quad::<false, C>(ray, c),
            (Traversal::Quad, true) => self.closest_quad::<true, C>(ray, c),
        }
    }

    #[inline]
    fn occluded<C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
        match (self.params.shadow, self.params.mailbox) {
            (ShadowTraversal::Stack, false) => self.any_stack::<false, C>(ray, c),
            (ShadowTraversal::Stack, true) => self.any_stack::<true, C>(ray, c),
            (ShadowTraversal::Stackless, false) => self.any_stackless::<false, C>(ray, c),
            (ShadowTraversal::Stackless, true) => self.any_stackless::<true, C>(ray, c),
            (ShadowTraversal::Quad, false) => self.any_quad::<false, C>(ray, c),
            (ShadowTraversal::Quad, true) => self.any_quad::<true, C>(ray, c),
        }
    }

    fn stats(&self) -> BuildStats {
        self.kd_stats().build_stats()
    }

    fn validate(&self) -> Result<(), String> {
        self.validate_tree()
    }

    fn exact_contract(&self) -> bool {
        self.params.exact
    }
}
