//! The interface every acceleration structure (and Embree) implements, plus an object-safe facade.

use crate::geom::{Hit, Ray};
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Traversal event counters, passed as a generic parameter so timing builds pay nothing.
pub trait Counters {
    /// An inner node (or grid cell group) was visited.
    #[inline(always)]
    fn node(&mut self) {}
    /// A leaf was visited.
    #[inline(always)]
    fn leaf(&mut self) {}
    /// A ray/primitive test was performed.
    #[inline(always)]
    fn prim(&mut self) {}
    /// A grid cell was stepped through.
    #[inline(always)]
    fn cell(&mut self) {}
}

/// The zero-sized no-op counter used when timing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoCounters;

impl Counters for NoCounters {}

/// Per-ray traversal counts (exact, machine-independent).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counts {
    /// Inner nodes visited.
    pub nodes: u32,
    /// Leaves visited.
    pub leaves: u32,
    /// Ray/primitive tests.
    pub prims: u32,
    /// Grid cells stepped.
    pub cells: u32,
}

impl Counters for Counts {
    #[inline(always)]
    fn node(&mut self) {
        self.nodes += 1;
    }
    #[inline(always)]
    fn leaf(&mut self) {
        self.leaves += 1;
    }
    #[inline(always)]
    fn prim(&mut self) {
        self.prims += 1;
    }
    #[inline(always)]
    fn cell(&mut self) {
        self.cells += 1;
    }
}

/// Structure statistics gathered after a build (independent of any ray).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BuildStats {
    /// Total nodes (inner + leaves), or cells for grids.
    pub nodes: u64,
    /// Leaves.
    pub leaves: u64,
    /// Leaves with no primitive.
    pub empty_leaves: u64,
    /// Primitive references stored in leaves (≥ triangles when primitives are duplicated).
    pub references: u64,
    /// Bytes of the structure's own arrays (not counting the scene).
    pub bytes: u64,
    /// Maximum leaf depth.
    pub max_depth: u32,
    /// Mean leaf depth.
    pub mean_leaf_depth: f64,
    /// SAH cost of the built structure, where defined.
    pub sah_cost: Option<f64>,
}

/// The work a lazily built structure (`ray5d`) has done so far, cumulative since its build: what
/// the build made before any ray, plus what tracing materialised. A benchmark reads it before and
/// after a pass to attribute build work done inside tracing to that pass.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LazyStats {
    /// Nodes materialised (including those made by the build itself).
    pub nodes: u64,
    /// Candidate references held by the materialised nodes.
    pub references: u64,
    /// Bytes of the materialised nodes and candidate lists.
    pub bytes: u64,
    /// Nodes made while tracing (a lazily built child of a node a ray reached).
    pub made_in_trace: u64,
    /// Nodes (or a node's child slots) refused because the memory cap would have been exceeded
    /// (the parent answers from its own candidate list for rays that would enter them).
    pub refused_at_cap: u64,
    /// Seconds spent making nodes inside tracing, summed over threads.
    pub build_seconds_in_trace: f64,
}

/// Error from building a structure.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// A parameter value is out of range or inconsistent.
    #[error("bad parameter {key}={value}: {reason}")]
    BadParam {
        /// The key.
        key: String,
        /// The offending value.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// The build would need more memory than the structure's budget allows.
    #[error("{what} would need {needed_mib:.1} MiB, above the budget {key}={limit_mib} MiB (raise {key} or coarsen the structure)")]
    OverBudget {
        /// What was being sized (e.g. `grid of 2000x2000x2000 cells`).
        what: String,
        /// The estimated need in MiB.
        needed_mib: f64,
        /// The parameter holding the budget.
        key: String,
        /// The budget in MiB.
        limit_mib: u64,
    },
    /// The structure does not apply to this scene (e.g. a 2-D structure on a 3-D mesh); a
    /// benchmark run skips the combination instead of failing.
    #[error("{0}")]
    NotApplicable(String),
    /// The backend (e.g. Embree) failed.
    #[error("{0}")]
    Backend(String),
}

/// Default memory budget of a structure's build, in MiB (`mem_limit=` in the specs that have it).
pub const DEFAULT_MEM_LIMIT_MIB: u64 = 8192;

/// Refuse a build whose estimated size `bytes` exceeds `limit_mib` (the value of parameter `key`),
/// before anything is allocated; `what` names what was sized, for the message.
pub fn check_budget(what: &str, bytes: f64, key: &str, limit_mib: u64) -> Result<(), BuildError> {
    let needed_mib = bytes / (1024.0 * 1024.0);
    if needed_mib.is_finite() && needed_mib <= limit_mib as f64 {
        Ok(())
    } else {
        Err(BuildError::OverBudget {
            what: what.to_string(),
            needed_mib,
            key: key.to_string(),
            limit_mib,
        })
    }
}

/// An acceleration structure over a scene: closest-hit and any-hit queries.
pub trait Accel: Send + Sync {
    /// Structure name as used on the command line (e.g. `bruteforce`).
    fn name(&self) -> String;
    /// The parameters it was built with, as JSON (round-trips into results files).
    fn params(&self) -> serde_json::Value;
    /// Whether the batch facade ([`DynAccel`]) answers rays that are not
    /// [well formed](Ray::is_well_formed) itself (no hit) instead of passing them on. `true` for every
    /// structure: traversals may then assume finite rays with a non-zero direction and an ordered
    /// interval (the grid DDA, called directly, indexes out of range for a zero direction).
    /// Embree sets it to `false` so its own answers are recorded as they are.
    const WELL_FORMED_GUARD: bool = true;
    /// Closest hit in `[ray.t_min, ray.t_max]`; ties in `t` go to the lowest primitive id.
    fn intersect<C: Counters>(&self, ray: &Ray, counters: &mut C) -> Option<Hit>;
    /// Whether any hit exists in `[ray.t_min, ray.t_max]`.
    fn occluded<C: Counters>(&self, ray: &Ray, counters: &mut C) -> bool;
    /// Closest hits of a batch, `out[i]` for `rays[i]` (equal lengths).
    ///
    /// The batch contract: every answer has the bits [`Accel::intersect`] gives for that ray
    /// alone (t, primitive, u, v), so bit-exactness against brute force carries over from the
    /// single-ray query. The default loops over [`Accel::intersect`]; a structure may override it
    /// (packets, reordering) and must keep the contract. With [`Accel::WELL_FORMED_GUARD`] on,
    /// the facade ([`DynAccel`]) passes only [well-formed](Ray::is_well_formed) rays here: a
    /// batch holding others is split into the runs of consecutive well-formed rays between them.
    fn closest_many(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        for (r, o) in rays.iter().zip(out) {
            *o = self.intersect(r, &mut NoCounters);
        }
    }
    /// Any-hit answers of a batch, `out[i]` for `rays[i]`: each the boolean
    /// [`Accel::occluded`] gives for that ray alone (the batch contract of
    /// [`Accel::closest_many`]).
    fn any_many(&self, rays: &[Ray], out: &mut [bool]) {
        for (r, o) in rays.iter().zip(out) {
            *o = self.occluded(r, &mut NoCounters);
        }
    }
    /// [`Accel::closest_many`] with per-ray counters, `counts[i]` for `rays[i]`, each counting
    /// only the work done for its own ray (in a packet, a lane counts a node only where it was
    /// active). The counts arrive zeroed.
    fn closest_many_counted(&self, rays: &[Ray], out: &mut [Option<Hit>], counts: &mut [Counts]) {
        for ((r, o), c) in rays.iter().zip(out).zip(counts) {
            *o = self.intersect(r, c);
        }
    }
    /// [`Accel::any_many`] with per-ray counters (as [`Accel::closest_many_counted`]).
    fn any_many_counted(&self, rays: &[Ray], out: &mut [bool], counts: &mut [Counts]) {
        for ((r, o), c) in rays.iter().zip(out).zip(counts) {
            *o = self.occluded(r, c);
        }
    }
    /// Build statistics.
    fn stats(&self) -> BuildStats;
    /// Check the structural invariants; `Err` names the first violation.
    fn validate(&self) -> Result<(), String>;
    /// Whether this structure promises brute force's answers bit for bit (same kernel): `true`
    /// for every structure of the notes, `false` for a variant built to measure the price of
    /// exactness (`kdtree:exact=false`), whose disagreements are expected and reported as such.
    fn exact_contract(&self) -> bool {
        true
    }
    /// For a structure that builds itself lazily while rays are traced, the work done so far;
    /// `None` for a structure built completely up front (every structure but `ray5d` lazy).
    fn lazy_stats(&self) -> Option<LazyStats> {
        None
    }
    /// A stated limitation of this structure's answers that results and reports print next to it
    /// (e.g. a third-party kernel's absolute determinant cutoff); `None` for the notes' structures.
    fn caveat(&self) -> Option<String> {
        None
    }
}

/// A structure that can be built from a scene with a parameter set.
pub trait Build: Accel + Sized {
    /// Build parameters (presets are associated consts of the type).
    type Params: Clone + Default + Serialize;
    /// Build over `scene`.
    fn build(scene: Arc<Scene>, params: &Self::Params) -> Result<Self, BuildError>;
}

/// Object-safe batch facade over [`Accel`], so a CLI can pick a structure by name without a
/// virtual call per ray. Rays that are not [well formed](Ray::is_well_formed) get no hit here, before
/// any traversal (unless [`Accel::WELL_FORMED_GUARD`] is `false`): one definition of the answer
/// to NaN/Inf input for every structure.
pub trait DynAccel: Send + Sync {
    /// See [`Accel::name`].
    fn name(&self) -> String;
    /// See [`Accel::params`].
    fn params(&self) -> serde_json::Value;
    /// Closest hits for a batch of rays.
    fn intersect_batch(&self, rays: &[Ray], out: &mut [Option<Hit>]);
    /// Any-hit results for a batch of rays.
    fn occluded_batch(&self, rays: &[Ray], out: &mut [bool]);
    /// Closest hits with per-ray counters.
    fn intersect_counted(&self, rays: &[Ray], out: &mut [Option<Hit>], counts: &mut [Counts]);
    /// Any-hit results with per-ray counters.
    fn occluded_counted(&self, rays: &[Ray], out: &mut [bool], counts: &mut [Counts]);
    /// See [`Accel::stats`].
    fn stats(&self) -> BuildStats;
    /// See [`Accel::validate`].
    fn validate(&self) -> Result<(), String>;
    /// See [`Accel::exact_contract`].
    fn exact_contract(&self) -> bool;
    /// See [`Accel::lazy_stats`].
    fn lazy_stats(&self) -> Option<LazyStats>;
    /// See [`Accel::caveat`].
    fn caveat(&self) -> Option<String> {
        None
    }
}

/// A piece of a batch under the facade's guard: a maximal run of rays the structure answers
/// itself, or one ray the guard answers ("no hit").
enum Piece {
    /// `rays[start..end]`, each answered by the structure.
    Run(usize, usize),
    /// `rays[i]`, not well formed: no hit, no traversal.
    Guarded(usize),
}

/// Calls `f` with every [`Piece`] of `rays` in order: one run of the whole batch when
/// [`Accel::WELL_FORMED_GUARD`] is off, else the runs of consecutive well-formed rays and each
/// other ray alone. The guard applied to a batch without breaking up the consecutive rays a
/// structure may trace together, each ray checked once.
#[inline(always)]
fn pieces<T: Accel>(rays: &[Ray], mut f: impl FnMut(Piece)) {
    if !T::WELL_FORMED_GUARD {
        f(Piece::Run(0, rays.len()));
        return;
    }
    let mut start = 0;
    for (i, r) in rays.iter().enumerate() {
        if !r.is_well_formed() {
            if start < i {
                f(Piece::Run(start, i));
            }
            f(Piece::Guarded(i));
            start = i + 1;
        }
    }
    if start < rays.len() {
        f(Piece::Run(start, rays.len()));
    }
}

impl<T: Accel> DynAccel for T {
    fn name(&self) -> String {
        Accel::name(self)
    }
    fn params(&self) -> serde_json::Value {
        Accel::params(self)
    }
    fn intersect_batch(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        assert_eq!(
            rays.len(),
            out.len(),
            "intersect_batch: output length differs from ray count"
        );
        pieces::<T>(rays, |p| match p {
            Piece::Run(a, b) => self.closest_many(&rays[a..b], &mut out[a..b]),
            Piece::Guarded(i) => out[i] = None,
        });
    }
    fn occluded_batch(&self, rays: &[Ray], out: &mut [bool]) {
        assert_eq!(
            rays.len(),
            out.len(),
            "occluded_batch: output length differs from ray count"
        );
        pieces::<T>(rays, |p| match p {
            Piece::Run(a, b) => self.any_many(&rays[a..b], &mut out[a..b]),
            Piece::Guarded(i) => out[i] = false,
        });
    }
    fn intersect_counted(&self, rays: &[Ray], out: &mut [Option<Hit>], counts: &mut [Counts]) {
        assert!(rays.len() == out.len() && rays.len() == counts.len());
        counts.fill(Counts::default());
        pieces::<T>(rays, |p| match p {
            Piece::Run(a, b) => {
                self.closest_many_counted(&rays[a..b], &mut out[a..b], &mut counts[a..b])
            }
            Piece::Guarded(i) => out[i] = None,
        });
    }
    fn occluded_counted(&self, rays: &[Ray], out: &mut [bool], counts: &mut [Counts]) {
        assert!(rays.len() == out.len() && rays.len() == counts.len());
        counts.fill(Counts::default());
        pieces::<T>(rays, |p| match p {
            Piece::Run(a, b) => {
                self.any_many_counted(&rays[a..b], &mut out[a..b], &mut counts[a..b])
            }
            Piece::Guarded(i) => out[i] = false,
        });
    }
    fn stats(&self) -> BuildStats {
        Accel::stats(self)
    }
    fn validate(&self) -> Result<(), String> {
        Accel::validate(self)
    }
    fn exact_contract(&self) -> bool {
        Accel::exact_contract(self)
    }
    fn lazy_stats(&self) -> Option<LazyStats> {
        Accel::lazy_stats(self)
    }
    fn caveat(&self) -> Option<String> {
        Accel::caveat(self)
    }
}

/// Trace a batch in parallel on the current rayon pool (chunks of 256 rays).
pub fn par_intersect(accel: &dyn DynAccel, rays: &[Ray]) -> Vec<Option<Hit>> {
    use rayon::prelude::*;
    let mut out = vec![None; rays.len()];
    out.par_chunks_mut(256)
        .zip(rays.par_chunks(256))
        .for_each(|(o, r)| accel.intersect_batch(r, o));
    out
}

/// Any-hit for a batch in parallel on the current rayon pool (chunks of 256 rays).
pub fn par_occluded(accel: &dyn DynAccel, rays: &[Ray]) -> Vec<bool> {
    use rayon::prelude::*;
    let mut out = vec![false; rays.len()];
    out.par_chunks_mut(256)
        .zip(rays.par_chunks(256))
        .for_each(|(o, r)| accel.occluded_batch(r, o));
    out
}
