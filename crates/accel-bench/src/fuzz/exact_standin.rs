//! TEMPORARY stand-in for `accel_core::exact` until it lands on main (brute force, watertight).
#![allow(dead_code)]

use accel_core::structures::bruteforce::{BruteForce, BruteForceParams};
use accel_core::{Accel, Build, Hit, Kernel, KernelKind, NoCounters, Ray, Scene, Vec3, Watertight};
use std::sync::Arc;

/// Stand-in exact reference.
pub struct Exact(BruteForce<Watertight>);

impl Exact {
    /// Build.
    pub fn new(scene: Arc<Scene>) -> Exact {
        Exact(
            BruteForce::build(
                scene,
                &BruteForceParams {
                    kernel: KernelKind::Watertight,
                },
            )
            .unwrap(),
        )
    }
    /// Closest.
    pub fn closest(&self, ray: &Ray) -> Option<Hit> {
        self.0.intersect(ray, &mut NoCounters)
    }
    /// Any.
    pub fn any(&self, ray: &Ray) -> bool {
        self.0.occluded(ray, &mut NoCounters)
    }
}

/// One triangle.
pub fn triangle(ray: &Ray, tri: &[Vec3; 3]) -> Option<(f32, f32, f32)> {
    Watertight::intersect(&Watertight::prepare(ray), tri, ray.t_min, ray.t_max)
}
