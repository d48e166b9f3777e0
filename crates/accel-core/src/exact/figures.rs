//! Error figures of a tracer's answers against the exact reference.
//!
//! Closest-hit queries, per ray, with the exact answer `E` and the tracer's answer `H`:
//! - **false miss**: `E` hits, `H` misses; **false hit**: `E` misses, `H` hits;
//! - **wrong primitive**: both hit, but `H`'s triangle is not at the exact closest `t*` (it is
//!   farther, or not hit at all); another triangle at exactly the same `t*` is a genuine tie and no
//!   error;
//! - **invalid hit**: `H` names a triangle that the ray does not hit in its interval at all
//!   (exactly) — every false hit is one, and so are wrong primitives that do not exist;
//! - **self-hit**: an invalid hit on the triangle a secondary ray leaves from (`origins`);
//! - **t error**: the ULP distance between `H.t` and `E.t` when both hit (mean, p99, max).
//!
//! Any-hit queries have false misses and false hits only.

use crate::exact::{exact_hit, exact_line_t, Exact};
use crate::geom::{Hit, Ray};
use crate::scene::Scene;
use crate::ulp::ulp_distance;
use serde::{Deserialize, Serialize};

/// `origins[i]` when ray `i` does not leave from a triangle.
pub const NO_ORIGIN: u32 = u32::MAX;

/// Error figures of one tracer (structure or Embree mode) on one ray set, against exact.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ErrorFigures {
    /// Rays compared.
    pub rays: u64,
    /// Rays the exact reference says hit.
    pub exact_hits: u64,
    /// The tracer misses where exact hits.
    pub false_miss: u64,
    /// The tracer hits where exact misses.
    pub false_hit: u64,
    /// Both hit, but the tracer's triangle is not at the exact closest t (closest-hit only).
    pub wrong_prim: u64,
    /// Both hit with the same t bits, but on a neighbouring triangle exact says is just missed.
    pub neighbour: u64,
    /// The tracer's triangle is not hit by the ray in its interval at all (closest-hit only).
    pub invalid_hit: u64,
    /// Invalid hits whose triangle the ray's line crosses at an exact t outside the interval.
    pub t_outside: u64,
    /// Rays that leave from a triangle (secondary rays with a known origin).
    pub secondary_rays: u64,
    /// Invalid hits on the triangle the ray leaves from.
    pub self_hit: u64,
    /// Mean ULP distance of t where both hit.
    pub ulp_mean: f64,
    /// 99th percentile of the ULP distance where both hit.
    pub ulp_p99: u64,
    /// Largest ULP distance where both hit.
    pub ulp_max: u64,
    /// `false_miss / rays`.
    pub false_miss_rate: f64,
    /// `false_hit / rays`.
    pub false_hit_rate: f64,
    /// `self_hit / secondary_rays` (0 without secondary rays).
    pub self_hit_rate: f64,
    /// Rays with a wrong answer (false miss, false hit or wrong primitive) per ray.
    pub error_rate: f64,
}

impl ErrorFigures {
    fn finish(&mut self, mut ulps: Vec<u64>) {
        let r = self.rays.max(1) as f64;
        self.false_miss_rate = self.false_miss as f64 / r;
        self.false_hit_rate = self.false_hit as f64 / r;
        self.self_hit_rate = if self.secondary_rays > 0 {
            self.self_hit as f64 / self.secondary_rays as f64
        } else {
            0.0
        };
        self.error_rate = (self.false_miss + self.false_hit + self.wrong_prim) as f64 / r;
        if !ulps.is_empty() {
            ulps.sort_unstable();
            self.ulp_mean = ulps.iter().map(|&u| u as f64).sum::<f64>() / ulps.len() as f64;
            self.ulp_max = *ulps.last().unwrap();
            let k = ((ulps.len() as f64 * 0.99).ceil() as usize).clamp(1, ulps.len());
            self.ulp_p99 = ulps[k - 1];
        }
    }

    /// Whether every answer was right and every t correctly rounded.
    pub fn is_exact(&self) -> bool {
        self.false_miss == 0
            && self.false_hit == 0
            && self.wrong_prim == 0
            && self.invalid_hit == 0
            && self.t_outside == 0
            && self.ulp_max == 0
    }
}

/// Figures of closest-hit `answers` against `exact` answers (from [`Exact::closest`]) for the
/// same `rays` over `scene`; `origins` names the triangle each ray leaves from ([`NO_ORIGIN`]
/// for none). Slices must have equal lengths.
pub fn closest_figures(
    scene: &Scene,
    rays: &[Ray],
    origins: Option<&[u32]>,
    answers: &[Option<Hit>],
    exact: &[Option<Hit>],
) -> ErrorFigures {
    assert!(rays.len() == answers.len() && rays.len() == exact.len());
    if let Some(o) = origins {
        assert_eq!(o.len(), rays.len(), "one origin per ray");
    }
    let mut f = ErrorFigures {
        rays: rays.len() as u64,
        ..Default::default()
    };
    let mut ulps = Vec::new();
    for (i, ray) in rays.iter().enumerate() {
        let origin = origins.map_or(NO_ORIGIN, |o| o[i]);
        if origin != NO_ORIGIN {
            f.secondary_rays += 1;
        }
        let (h, e) = (answers[i], exact[i]);
        if e.is_some() {
            f.exact_hits += 1;
        }
        let Some(h) = h else {
            if e.is_some() {
                f.false_miss += 1;
            }
            continue;
        };
        let tri =
            ((h.prim as usize) < scene.num_triangles()).then(|| scene.triangle(h.prim as usize));
        // The exact t* of the tracer's own triangle, if the ray hits it in its interval at all.
        let h_exact = tri
            .as_ref()
            .and_then(|t| exact_hit(ray, t))
            .map(|x| x.t_exact);
        if h_exact.is_none() {
            f.invalid_hit += 1;
            if tri.as_ref().is_some_and(|t| exact_line_t(ray, t).is_some()) {
                f.t_outside += 1;
            }
            if h.prim == origin {
                f.self_hit += 1;
            }
        }
        let Some(e) = e else {
            f.false_hit += 1;
            continue;
        };
        ulps.push(ulp_distance(h.t, e.t));
        if h.prim != e.prim {
            let tie = h_exact.is_some()
                && exact_hit(ray, &scene.triangle(e.prim as usize)).map(|x| x.t_exact) == h_exact;
            if !tie {
                if h.t.to_bits() == e.t.to_bits() {
                    f.neighbour += 1;
                } else {
                    f.wrong_prim += 1;
                }
            }
        }
    }
    f.finish(ulps);
    f
}

/// Figures of any-hit `answers` against `exact` answers (from [`Exact::any`]).
pub fn any_figures(rays: &[Ray], answers: &[bool], exact: &[bool]) -> ErrorFigures {
    assert!(rays.len() == answers.len() && rays.len() == exact.len());
    let mut f = ErrorFigures {
        rays: rays.len() as u64,
        ..Default::default()
    };
    for (&h, &e) in answers.iter().zip(exact) {
        f.exact_hits += e as u64;
        f.false_miss += (e && !h) as u64;
        f.false_hit += (h && !e) as u64;
    }
    f.finish(Vec::new());
    f
}

/// Trace `rays` with the exact reference in parallel: closest hits.
pub fn trace_closest(exact: &Exact, rays: &[Ray]) -> Vec<Option<Hit>> {
    use rayon::prelude::*;
    rays.par_iter().map(|r| exact.closest(r)).collect()
}

/// Trace `rays` with the exact reference in parallel: any hit.
pub fn trace_any(exact: &Exact, rays: &[Ray]) -> Vec<bool> {
    use rayon::prelude::*;
    rays.par_iter().map(|r| exact.any(r)).collect()
}
