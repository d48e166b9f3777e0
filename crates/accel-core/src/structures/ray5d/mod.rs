//! 5-D ray classification (Arvo & Kirk 1987), built lazily and thread-safe.
//!
//! A ray is a point of U × D: its origin in the scene box U and its direction on the direction
//! cube D = [−1,1]² × {±x, ±y, ±z} (dominant axis and sign, then the two slopes). Six 5-D roots,
//! one per face of the cube, hold every triangle; a node splits into 32 children (origin box and
//! slope square halved in all five dimensions) while it has more than `max_prims` candidates, is
//! shallower than `max_depth` and larger than `min_size`, and a child keeps the parent's
//! candidates that a **conservative** beam/triangle test ([`beam`]) cannot separate from its
//! beam. A query maps the ray to its 5-D point, descends to the leaf and tests the leaf's
//! candidates in order of their least coordinate along the dominant axis, stopping when the next
//! one cannot beat the best hit.
//!
//! - [`beam`]: faces, cells, the `box` and `sat` beam/triangle tests and why they never drop a
//!   triangle a ray of the beam hits.
//! - [`node`]: nodes, children made lazily one at a time behind `OnceLock`s, the memory cap,
//!   the eager build.
//! - [`traverse`]: the ray's 5-D point, the descent and the leaf loop; the exactness argument.
//! - [`stats`]: statistics and `validate()`.
//!
//! # Laziness and threads
//!
//! A splittable node gets 32 child slots when a ray first reaches it, and each child is made
//! (its candidate list filtered from the parent's) only when a ray enters it: a ray that reaches
//! depth d makes at most d nodes, not 32·d. Slot arrays and slots are `std::sync::OnceLock`s: the
//! first thread to reach one makes it, other threads reaching it meanwhile wait for that one
//! initialisation and then use it, so no node is ever made twice (duplicate work: none; a refusal
//! is also made once). There is no `unsafe`. The memory cap (`max_bytes`) is a single atomic
//! counter of the bytes of all materialised nodes, slot arrays and lists: making a node adds its
//! bytes with an atomic read-modify-write that fails if the total would pass the cap; the slot
//! then stays empty for good and rays that would enter it answer from the parent's candidate
//! list (exactly, like any node). Concurrent builds can therefore never pass the cap together;
//! transiently, each thread may hold one list in the making beyond it.

pub mod beam;
pub mod node;
pub mod params;
pub mod stats;
pub mod traverse;

pub use params::{BeamTest, Ray5dParams};
pub use stats::Ray5dStats;

use crate::accel::{Accel, Build, BuildError, BuildStats, Counters, LazyStats};
use crate::geom::{Aabb, Hit, Ray};
use crate::kernel::Kernel;
use crate::scene::Scene;
use beam::{Cell, Face};
use glam::Vec3;
use node::{node_bytes, Cand, Node};
use std::marker::PhantomData;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::sync::Arc;

/// Atomic counters of the lazy build (see [`LazyStats`]).
#[derive(Default)]
pub(crate) struct LazyCounters {
    pub(crate) nodes: AtomicU64,
    pub(crate) references: AtomicU64,
    pub(crate) bytes: AtomicU64,
    pub(crate) made_in_trace: AtomicU64,
    pub(crate) refused: AtomicU64,
    pub(crate) nanos_in_trace: AtomicU64,
}

/// The 5-D ray classification tree over a scene, generic over the ray/triangle kernel `K`.
pub struct Ray5d<K: Kernel> {
    pub(crate) scene: Arc<Scene>,
    pub(crate) params: Ray5dParams,
    /// Triangles by id (the layout the kernels read).
    pub(crate) soup: Vec<[Vec3; 3]>,
    /// The six roots, face `2k + neg`.
    pub(crate) roots: Vec<Node>,
    /// The root cell's origin box: the scene box enlarged by `pad` (f64, world coordinates).
    pub(crate) origin_lo: [f64; 3],
    /// See `origin_lo`.
    pub(crate) origin_hi: [f64; 3],
    /// The box rays are clipped to before their 5-D point is taken: the scene box enlarged by
    /// half the pad (f32).
    pub(crate) clip_box: Aabb,
    /// Fat half-width of the kernels' hit points ([`crate::conservative::fat_width`]).
    pub(crate) fat: f32,
    /// Fattening of every cell's origin box in the beam tests.
    pub(crate) eps_o: f64,
    /// Fattening of every cell's slope square in the beam tests.
    pub(crate) eps_d: f64,
    /// Absolute rounding slack of the interval tests.
    pub(crate) sl: f64,
    pub(crate) lazy: LazyCounters,
    _k: PhantomData<K>,
}

impl<K: Kernel> Ray5d<K> {
    /// The parameters it was built with.
    pub fn ray5d_params(&self) -> &Ray5dParams {
        &self.params
    }

    /// The scene.
    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }

    /// The lazy build's counters now.
    pub fn lazy_now(&self) -> LazyStats {
        LazyStats {
            nodes: self.lazy.nodes.load(Relaxed),
            references: self.lazy.references.load(Relaxed),
            bytes: self.lazy.bytes.load(Relaxed),
            made_in_trace: self.lazy.made_in_trace.load(Relaxed),
            refused_at_cap: self.lazy.refused.load(Relaxed),
            build_seconds_in_trace: self.lazy.nanos_in_trace.load(Relaxed) as f64 * 1e-9,
        }
    }
}

impl<K: Kernel> Build for Ray5d<K> {
    type Params = Ray5dParams;

    fn build(scene: Arc<Scene>, params: &Ray5dParams) -> Result<Self, BuildError> {
        if params.kernel.name() != K::NAME {
            return Err(BuildError::BadParam {
                key: "kernel".into(),
                value: params.kernel.name().into(),
                reason: format!("this instance is compiled for kernel {}", K::NAME),
            });
        }
        let n = scene.num_triangles();
        let root_bytes = 6 * node_bytes(n);
        if root_bytes > params.max_bytes {
            return Err(BuildError::BadParam {
                key: "max_bytes".into(),
                value: params.max_bytes.to_string(),
                reason: format!(
                    "the six roots alone hold {n} candidates each ({root_bytes} bytes); raise max_bytes"
                ),
            });
        }
        let soup = scene.triangle_soup();
        let b = scene.bounds();
        let (lo, hi) = if n == 0 {
            (Vec3::ZERO, Vec3::ZERO)
        } else {
            (b.min, b.max)
        };
        let fat = crate::conservative::fat_width(&Aabb::new(lo, hi));
        let mag = lo.abs().max(hi.abs()).max_element() as f64;
        let ext = (hi - lo).max_element() as f64;
        // The pad between the scene box and the root's origin box: 1/64 of the extent (at least
        // 64 fat widths), so that a clipped ray's 5-D point lands inside the root (see traverse).
        let pad = (ext / 64.0).max(64.0 * fat as f64);
        let origin_lo = (lo.as_dvec3() - pad).to_array();
        let origin_hi = (hi.as_dvec3() + pad).to_array();
        let half = (pad / 2.0) as f32;
        let clip_box = Aabb::new(lo - half, hi + half);
        let big = mag + pad;
        let eps_o = fat as f64 + big * 2f64.powi(-45);
        let eps_d = 2f64.powi(-45);
        let sl = big * 2f64.powi(-40);
        let root_cell = Cell {
            lo: [origin_lo[0], origin_lo[1], origin_lo[2], -1.0, -1.0],
            hi: [origin_hi[0], origin_hi[1], origin_hi[2], 1.0, 1.0],
        };
        let roots: Vec<Node> = (0..6)
            .map(|f| {
                let face = Face::from_index(f);
                let mut c: Vec<Cand> = soup
                    .iter()
                    .enumerate()
                    .map(|(id, t)| {
                        let w = t.map(|p| if face.neg { -p[face.k] } else { p[face.k] });
                        Cand {
                            id: id as u32,
                            key: w[0].min(w[1]).min(w[2]),
                        }
                    })
                    .collect();
                c.sort_by(|x, y| x.key.total_cmp(&y.key).then(x.id.cmp(&y.id)));
                Node::new(root_cell, 0, c.into_boxed_slice())
            })
            .collect();
        let s = Ray5d {
            scene,
            params: *params,
            soup,
            roots,
            origin_lo,
            origin_hi,
            clip_box,
            fat,
            eps_o,
            eps_d,
            sl,
            lazy: LazyCounters::default(),
            _k: PhantomData,
        };
        s.lazy.nodes.store(6, Relaxed);
        s.lazy.references.store(6 * n as u64, Relaxed);
        s.lazy.bytes.store(root_bytes, Relaxed);
        if !params.lazy {
            s.expand_all();
        }
        Ok(s)
    }
}

impl<K: Kernel> Accel for Ray5d<K> {
    fn name(&self) -> String {
        "ray5d".into()
    }

    fn params(&self) -> serde_json::Value {
        serde_json::to_value(self.params).unwrap_or(serde_json::Value::Null)
    }

    #[inline]
    fn intersect<C: Counters>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        self.closest(ray, c)
    }

    #[inline]
    fn occluded<C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
        self.any(ray, c)
    }

    fn stats(&self) -> BuildStats {
        self.ray5d_stats().build_stats()
    }

    fn validate(&self) -> Result<(), String> {
        self.validate_tree()
    }

    fn lazy_stats(&self) -> Option<LazyStats> {
        self.params.lazy.then(|| self.lazy_now())
    }
}
