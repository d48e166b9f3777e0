//! The brute-force reference: every ray against every triangle.

use crate::accel::{Accel, Build, BuildError, BuildStats, Counters};
use crate::geom::{Hit, Ray};
use crate::kernel::{Kernel, KernelKind};
use crate::scene::Scene;
use crate::spec::ParamSet;
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::marker::PhantomData;
use std::sync::Arc;

/// Parameters of [`BruteForce`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BruteForceParams {
    /// Ray/triangle kernel.
    pub kernel: KernelKind,
}

impl ParamSet for BruteForceParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[("kernel", "mt|watertight")];
    fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        match key {
            "kernel" => self.kernel = crate::spec::parse_kernel(value)?,
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}

/// Tests every triangle; the ground truth for structures using the same kernel.
pub struct BruteForce<K: Kernel> {
    scene: Arc<Scene>,
    tris: Vec<[Vec3; 3]>,
    _k: PhantomData<K>,
}

impl<K: Kernel> BruteForce<K> {
    /// The scene it was built over.
    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }
}

impl<K: Kernel> Build for BruteForce<K> {
    type Params = BruteForceParams;
    fn build(scene: Arc<Scene>, params: &BruteForceParams) -> Result<Self, BuildError> {
        if params.kernel.name() != K::NAME {
            return Err(BuildError::BadParam {
                key: "kernel".into(),
                value: params.kernel.name().into(),
                reason: format!("this instance is compiled for kernel {}", K::NAME),
            });
        }
        let tris = scene.triangle_soup();
        Ok(BruteForce {
            scene,
            tris,
            _k: PhantomData,
        })
    }
}

impl<K: Kernel> Accel for BruteForce<K> {
    fn name(&self) -> String {
        "bruteforce".into()
    }

    fn params(&self) -> serde_json::Value {
        serde_json::json!({ "kernel": K::NAME })
    }

    /// Rays that are not well formed ([`Ray::is_well_formed`]) hit nothing, here too, not only in the facade.
    fn intersect<C: Counters>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        if !ray.is_well_formed() {
            return None;
        }
        let pre = K::prepare(ray);
        let mut best: Option<Hit> = None;
        let mut t_max = ray.t_max;
        for (i, tri) in self.tris.iter().enumerate() {
            c.prim();
            if let Some((t, u, v)) = K::intersect(&pre, tri, ray.t_min, t_max) {
                // Equal t keeps the earlier (lower) primitive id: strictly-closer replaces.
                if best.is_none_or(|b| t < b.t) {
                    best = Some(Hit {
                        t,
                        prim: i as u32,
                        u,
                        v,
                    });
                    t_max = t;
                }
            }
        }
        best
    }

    fn occluded<C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
        if !ray.is_well_formed() {
            return false;
        }
        let pre = K::prepare(ray);
        self.tris.iter().any(|tri| {
            c.prim();
            K::intersect(&pre, tri, ray.t_min, ray.t_max).is_some()
        })
    }

    fn stats(&self) -> BuildStats {
        let n = self.tris.len() as u64;
        BuildStats {
            nodes: 1,
            leaves: 1,
            empty_leaves: 0,
            references: n,
            bytes: (self.tris.len() * std::mem::size_of::<[Vec3; 3]>()) as u64,
            max_depth: 0,
            mean_leaf_depth: 0.0,
            sah_cost: Some(n as f64),
        }
    }

    fn validate(&self) -> Result<(), String> {
        if self.tris.len() != self.scene.num_triangles() {
            return Err(format!(
                "{} triangles copied, scene has {}",
                self.tris.len(),
                self.scene.num_triangles()
            ));
        }
        Ok(())
    }
}
