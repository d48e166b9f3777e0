//! Parallel batch tracing with a progress bar.

use accel_core::exact::{any_figures, closest_figures, ErrorFigures};
use accel_core::rays::RaySet;
use accel_core::{DynAccel, Hit, Ray, Scene};
use indicatif::{ProgressBar, ProgressStyle};
use oracle::compare::{compare_any, compare_closest, Comparison, Tolerance};
use rayon::prelude::*;

/// Rays per parallel work item.
const CHUNK: usize = 512;

/// A progress bar over `len` rays, hidden when stderr is not a terminal.
pub fn ray_bar(len: usize, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len as u64);
    pb.set_style(
        ProgressStyle::with_template(
            "{prefix:>24} [{bar:30}] {pos}/{len} rays ({per_sec}, eta {eta})",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    pb.set_prefix(what.to_string());
    pb
}

/// Closest hits of every ray, in parallel on the current rayon pool.
pub fn closest(accel: &dyn DynAccel, rays: &[Ray], what: &str) -> Vec<Option<Hit>> {
    let pb = ray_bar(rays.len(), what);
    let mut out = vec![None; rays.len()];
    out.par_chunks_mut(CHUNK)
        .zip(rays.par_chunks(CHUNK))
        .for_each(|(o, r)| {
            accel.intersect_batch(r, o);
            pb.inc(r.len() as u64);
        });
    pb.finish_and_clear();
    out
}

/// Any-hit answers of every ray, in parallel on the current rayon pool.
pub fn any(accel: &dyn DynAccel, rays: &[Ray], what: &str) -> Vec<bool> {
    let pb = ray_bar(rays.len(), what);
    let mut out = vec![false; rays.len()];
    out.par_chunks_mut(CHUNK)
        .zip(rays.par_chunks(CHUNK))
        .for_each(|(o, r)| {
            accel.occluded_batch(r, o);
            pb.inc(r.len() as u64);
        });
    pb.finish_and_clear();
    out
}

/// The answers of one tracer to a ray set.
pub enum Answers {
    /// Closest hits.
    Closest(Vec<Option<Hit>>),
    /// Any-hit results.
    Any(Vec<bool>),
}

/// Trace a ray set in parallel with a progress bar (the checking path).
pub fn answers(accel: &dyn DynAccel, rays: &RaySet, what: &str) -> Answers {
    if rays.any_hit {
        Answers::Any(any(accel, &rays.rays, what))
    } else {
        Answers::Closest(closest(accel, &rays.rays, what))
    }
}

/// Per-ray verdicts of `ours` against `theirs` (the reference named `name`).
pub fn compare(
    name: &str,
    scene: &Scene,
    rays: &RaySet,
    ours: &Answers,
    theirs: &Answers,
    tol: &Tolerance,
) -> Comparison {
    match (ours, theirs) {
        (Answers::Any(o), Answers::Any(t)) => compare_any(name, &rays.rays, o, t),
        (Answers::Closest(o), Answers::Closest(t)) => {
            compare_closest(name, scene, &rays.rays, o, t, tol)
        }
        _ => unreachable!("both answer sets come from the same ray set"),
    }
}

/// Error figures of `answers` against the exact reference's answers to the same rays.
pub fn errors(scene: &Scene, rays: &RaySet, answers: &Answers, exact: &Answers) -> ErrorFigures {
    figures(scene, &rays.rays, rays.origins.as_deref(), answers, exact)
}

/// [`errors`] for rays that are not a [`RaySet`] (e.g. a stress case), with their origins.
pub fn figures(
    scene: &Scene,
    rays: &[Ray],
    origins: Option<&[u32]>,
    answers: &Answers,
    exact: &Answers,
) -> ErrorFigures {
    match (answers, exact) {
        (Answers::Any(o), Answers::Any(e)) => any_figures(rays, o, e),
        (Answers::Closest(o), Answers::Closest(e)) => closest_figures(scene, rays, origins, o, e),
        _ => unreachable!("both answer sets come from the same rays"),
    }
}
