//! THROW-AWAY SHIM of the lead's `accel_core::exact` (issue #7), so the stress suite compiles
//! before the real module lands on main. Brute force with the watertight kernel stands in for
//! the exact reference. Replaced wholesale by the merge of main.

use crate::accel::{Accel, Build, BuildStats, Counters};
use crate::geom::{Hit, Ray};
use crate::kernel::{Kernel, KernelKind, Watertight};
use crate::scene::Scene;
use crate::structures::bruteforce::{BruteForce, BruteForceParams};
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The origin of a ray that leaves no triangle.
pub const NO_ORIGIN: u32 = u32::MAX;

/// Stand-in exact reference.
pub struct Exact(BruteForce<Watertight>);

impl Exact {
    /// Build over `scene`.
    pub fn new(scene: Arc<Scene>) -> Exact {
        Exact(
            BruteForce::build(
                scene,
                &BruteForceParams {
                    kernel: KernelKind::Watertight,
                },
            )
            .expect("brute force builds"),
        )
    }
    /// Closest hit.
    pub fn closest(&self, ray: &Ray) -> Option<Hit> {
        if !ray.org.is_finite()
            || !ray.dir.is_finite()
            || ray.dir == Vec3::ZERO
            || ray.t_min.is_nan()
            || ray.t_max.is_nan()
        {
            return None;
        }
        self.0.intersect(ray, &mut crate::accel::NoCounters)
    }
    /// Any hit.
    pub fn any(&self, ray: &Ray) -> bool {
        self.closest(ray).is_some()
    }
}

impl Accel for Exact {
    fn name(&self) -> String {
        "exact".into()
    }
    fn params(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
    fn intersect<C: Counters>(&self, ray: &Ray, _c: &mut C) -> Option<Hit> {
        self.closest(ray)
    }
    fn occluded<C: Counters>(&self, ray: &Ray, _c: &mut C) -> bool {
        self.any(ray)
    }
    fn stats(&self) -> BuildStats {
        BuildStats::default()
    }
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }
}

/// Exact test of one triangle.
pub fn triangle(ray: &Ray, tri: &[Vec3; 3]) -> Option<(f32, f32, f32)> {
    Watertight::intersect(&Watertight::prepare(ray), tri, ray.t_min, ray.t_max)
}

/// Error figures.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ErrorFigures {
    /// Rays.
    pub rays: u64,
    /// Exact hits.
    pub exact_hits: u64,
    /// False misses.
    pub false_miss: u64,
    /// False hits.
    pub false_hit: u64,
    /// Wrong prim.
    pub wrong_prim: u64,
    /// Invalid hit.
    pub invalid_hit: u64,
    /// Secondary rays.
    pub secondary_rays: u64,
    /// Self hits.
    pub self_hit: u64,
    /// ULP mean.
    pub ulp_mean: f64,
    /// ULP p99.
    pub ulp_p99: u64,
    /// ULP max.
    pub ulp_max: u64,
}

/// Closest-hit figures.
pub fn closest_figures(
    _scene: &Scene,
    rays: &[Ray],
    origins: Option<&[u32]>,
    answers: &[Option<Hit>],
    exact: &[Option<Hit>],
) -> ErrorFigures {
    let mut f = ErrorFigures {
        rays: rays.len() as u64,
        ..Default::default()
    };
    let mut ulps = Vec::new();
    for (i, (a, e)) in answers.iter().zip(exact).enumerate() {
        let o = origins.map(|o| o[i]).unwrap_or(NO_ORIGIN);
        if o != NO_ORIGIN {
            f.secondary_rays += 1;
            if a.is_some_and(|a| a.prim == o) && e.is_none_or(|e| e.prim != o) {
                f.self_hit += 1;
            }
        }
        match (a, e) {
            (None, Some(_)) => f.false_miss += 1,
            (Some(_), None) => f.false_hit += 1,
            (Some(a), Some(e)) => {
                let u = crate::ulp::ulp_distance(a.t, e.t);
                ulps.push(u);
                if a.prim != e.prim && u > 0 {
                    f.wrong_prim += 1;
                }
            }
            _ => {}
        }
        f.exact_hits += e.is_some() as u64;
    }
    ulps.sort_unstable();
    if !ulps.is_empty() {
        f.ulp_mean = ulps.iter().map(|&u| u as f64).sum::<f64>() / ulps.len() as f64;
        f.ulp_p99 = ulps[((ulps.len() - 1) as f64 * 0.99) as usize];
        f.ulp_max = *ulps.last().unwrap();
    }
    f
}

/// Any-hit figures.
pub fn any_figures(rays: &[Ray], answers: &[bool], exact: &[bool]) -> ErrorFigures {
    let mut f = ErrorFigures {
        rays: rays.len() as u64,
        ..Default::default()
    };
    for (a, e) in answers.iter().zip(exact) {
        f.exact_hits += *e as u64;
        f.false_miss += (*e && !a) as u64;
        f.false_hit += (!e && *a) as u64;
    }
    f
}
