//! The results file of `run` and `merge` (DESIGN.md section 6), schema version
//! [`crate::results::SCHEMA_VERSION`]: typed, so that `--resume` and `merge` read back exactly what `run` wrote.
//!
//! Layout: the machine and Embree; the configuration (`config`, which fixes every record); the
//! whole matrix (`matrix`: one unit per scene × structure spec or Embree mode, in run order); which
//! units this file holds (`done_units`); then the records of those units — our structures
//! (`records`), Embree's own rows (`embree_records`), per-pixel counter heatmaps (`heatmaps`) and
//! shaded images (`images`) — and what is derived from them (`scaling`: fitted exponents).
//! Timings live only in fields whose names say so (`*seconds*`, `mrays_per_s`, `*ratio*`); every
//! other figure is machine-independent and repeatable (see [`without_timings`]).

use crate::results::{EmbreeInfo, Machine};
use crate::validate::SceneInfo;
use accel_core::exact::ErrorFigures;
use accel_core::{BuildStats, LazyStats};
use oracle::compare::Comparison;
use serde::{Deserialize, Serialize};

/// One results file.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunFile {
    /// [`crate::results::SCHEMA_VERSION`] of the writer.
    pub schema_version: u32,
    /// Always `run`.
    pub kind: String,
    /// Whether every unit of this file's shard (or of the whole matrix) is done.
    pub complete: bool,
    /// The suite the matrix came from (`default`, `ci`, `full`).
    pub suite: String,
    /// The shard this file holds (`None`: the whole matrix).
    pub shard: Option<Shard>,
    /// Where and with what it was measured.
    pub machine: Machine,
    /// The Embree library and the denominator's configuration.
    pub embree: EmbreeInfo,
    /// Debian's Embree 3 when its modes (`embree3`, `embree3-robust`) were recorded
    /// (`run --reference embree3|all`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub embree3: Option<EmbreeInfo>,
    /// Everything that fixes the records (matrix inputs, counts, seed, repeats, budgets, ...).
    pub config: serde_json::Value,
    /// Every unit of the matrix, in run order (also the units of other shards).
    pub matrix: Vec<Unit>,
    /// Indices of the units whose records this file holds, ascending.
    pub done_units: Vec<usize>,
    /// Our structures' records.
    pub records: Vec<Record>,
    /// Embree's own rows: every quality level, fast and robust.
    pub embree_records: Vec<EmbreeRecord>,
    /// Per-pixel counters of primary rays (heatmap scenes only).
    pub heatmaps: Vec<Heatmap>,
    /// Plain shaded images of the heatmap scenes, from the same camera.
    pub images: Vec<ShadedImage>,
    /// Fitted exponents of the scaling series (derived from the records).
    pub scaling: Vec<ScalingFit>,
    /// For a merged file: the shard files it was joined from.
    #[serde(default)]
    pub merged_from: Vec<MergedShard>,
}

/// A shard `index`/`count` (1-based): the units whose index `u` has `u % count == index - 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1-based shard number.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// Parse `K/N` with 1 ≤ K ≤ N.
    pub fn parse(s: &str) -> Result<Shard, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("--shard {s:?}: expected K/N, e.g. 1/4"))?;
        let parse = |x: &str, what: &str| {
            x.trim()
                .parse::<usize>()
                .map_err(|_| format!("--shard {s:?}: {what} {x:?} is not a positive integer"))
        };
        let (index, count) = (parse(k, "K")?, parse(n, "N")?);
        if count == 0 || index == 0 || index > count {
            return Err(format!("--shard {s:?}: need 1 <= K <= N"));
        }
        Ok(Shard { index, count })
    }

    /// Whether unit `u` belongs to this shard.
    pub fn holds(&self, u: usize) -> bool {
        u % self.count == self.index - 1
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// One unit of the matrix: everything one scene asks of one structure spec or one Embree mode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Unit {
    /// Position in the matrix (run order).
    pub index: usize,
    /// Position of its scene in the plan's scenes.
    pub scene_index: usize,
    /// The scene argument (manifest name, procedural spec or OBJ path).
    pub scene: String,
    /// The structure spec, or the Embree mode (`embree`, `embree-robust`, `embree:quality=low`, ...).
    pub member: String,
    /// Whether `member` is an Embree mode.
    pub embree: bool,
}

/// A shard a merged file came from.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MergedShard {
    /// The shard.
    pub shard: Option<Shard>,
    /// Host it ran on.
    pub host: String,
    /// When it ran.
    pub date: String,
    /// The file it was read from.
    pub file: String,
}

/// Median, minimum and maximum seconds over the timed repeats.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Timed {
    /// Median seconds.
    pub median_seconds: f64,
    /// Fastest repeat.
    pub min_seconds: f64,
    /// Slowest repeat.
    pub max_seconds: f64,
}

impl Timed {
    /// Median, min and max of `v` (non-empty).
    pub fn of(mut v: Vec<f64>) -> Timed {
        v.sort_by(f64::total_cmp);
        Timed {
            median_seconds: v[v.len() / 2],
            min_seconds: v[0],
            max_seconds: v[v.len() - 1],
        }
    }

    /// The repeats' spread as a fraction of the median: `(max − min) / median`.
    pub fn spread(&self) -> f64 {
        (self.max_seconds - self.min_seconds) / self.median_seconds
    }
}

/// Build measurements of one structure.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct BuildRecord {
    /// Wall-clock seconds of the build (single thread for our structures; Embree as configured).
    pub seconds: f64,
    /// Structure statistics.
    #[serde(flatten)]
    pub stats: BuildStats,
}

/// All-threads trace measurements: ours over the rayon pool, Embree's `rtcIntersect1` /
/// `rtcOccluded1` over the same pool, interleaved.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct ThreadedTrace {
    /// Threads of the pool.
    pub threads: u32,
    /// Our times.
    pub ours: Timed,
    /// Embree's times (the denominator mode).
    pub embree: Timed,
    /// Million rays per second at our median.
    pub mrays_per_s: f64,
    /// Our median over Embree's.
    pub time_ratio_to_embree: f64,
}

impl ThreadedTrace {
    /// The noise of the ratio: the larger of our and Embree's repeat spreads.
    pub fn noise(&self) -> f64 {
        self.ours.spread().max(self.embree.spread())
    }
}

/// Trace measurements of one structure on one ray set.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct TraceRecord {
    /// `closest` or `any`.
    pub query: String,
    /// Threads of the single-thread timing (1).
    pub threads: u32,
    /// Timed repeats (after one warm-up).
    pub repeats: u32,
    /// Median seconds over the repeats, single thread.
    pub median_seconds: f64,
    /// Fastest repeat.
    pub min_seconds: f64,
    /// Slowest repeat.
    pub max_seconds: f64,
    /// Million rays per second at the median.
    pub mrays_per_s: f64,
    /// Embree (the denominator mode, single-ray queries) median seconds on the same rays,
    /// measured interleaved.
    pub embree_median_seconds: f64,
    /// Embree's fastest repeat.
    pub embree_min_seconds: f64,
    /// Embree's slowest repeat.
    pub embree_max_seconds: f64,
    /// Our time divided by Embree's (lower is better).
    pub time_ratio_to_embree: f64,
    /// The same with every thread of the pool.
    pub all_threads: ThreadedTrace,
}

impl TraceRecord {
    /// Our single-thread times.
    pub fn ours(&self) -> Timed {
        Timed {
            median_seconds: self.median_seconds,
            min_seconds: self.min_seconds,
            max_seconds: self.max_seconds,
        }
    }

    /// Embree's single-thread times.
    pub fn embree(&self) -> Timed {
        Timed {
            median_seconds: self.embree_median_seconds,
            min_seconds: self.embree_min_seconds,
            max_seconds: self.embree_max_seconds,
        }
    }

    /// The noise of the single-thread ratio: the larger of our and Embree's repeat spreads.
    pub fn noise(&self) -> f64 {
        self.ours().spread().max(self.embree().spread())
    }
}

/// Mean and 99th percentile of one counter.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct CounterStat {
    /// Mean per ray.
    pub mean: f64,
    /// 99th percentile per ray.
    pub p99: u32,
}

/// Per-ray traversal counters.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct CounterRecord {
    /// Inner nodes visited.
    pub nodes: CounterStat,
    /// Leaves visited.
    pub leaves: CounterStat,
    /// Ray/primitive tests.
    pub prims: CounterStat,
    /// Grid cells stepped.
    pub cells: CounterStat,
}

/// The ray set of a record.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct RaysRecord {
    /// Ray kind.
    pub kind: String,
    /// Number of rays.
    pub count: usize,
    /// Seed.
    pub seed: u64,
}

/// The structure of a record.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct AccelRecord {
    /// Structure name.
    pub name: String,
    /// The spec as given.
    pub spec: String,
    /// Full parameters.
    pub params: serde_json::Value,
    /// Whether the structure promises brute force's answers bit for bit (`false` for
    /// `kdtree:exact=false` and every peer; `true` when the build was skipped and nothing is known).
    pub exact_contract: bool,
    /// The structure's stated limitation ([`accel_core::Accel::caveat`]), for the report to print
    /// next to it (e.g. tinybvh's scalar determinant cutoff).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub caveat: Option<String>,
}

/// The work of a lazily built structure (`lazy_stats()` is `Some` after its build) in one record:
/// the record's structure is built fresh for it, and its first pass over the rays is timed alone
/// (cold), before the warm-up and the interleaved repeats of [`TraceRecord`].
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct LazyRecord {
    /// Seconds of the first pass over the rays, single thread: the tracing plus the splits it made.
    pub cold_seconds: f64,
    /// Lazy statistics right after the build, before any ray.
    pub after_build: LazyStats,
    /// After the cold pass.
    pub after_cold: LazyStats,
    /// After every pass of the record (cold, warm-up, repeats, counter and answer passes).
    pub after_all: LazyStats,
    /// Nodes the cold pass materialised: `after_cold.nodes − after_build.nodes`.
    pub nodes_materialised_by_rays: u64,
    /// Seconds the cold pass spent splitting nodes (summed over threads; the pass runs on one).
    pub build_seconds_in_trace: f64,
}

/// Why a record has no measurements, when a budget said so: the figure against its limit.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct BudgetSkip {
    /// The budget: `tris`, `build_s`, `bytes` or `trace_s`.
    pub budget: String,
    /// The measured (or predicted) figure.
    pub figure: f64,
    /// The budget's limit.
    pub limit: f64,
    /// Whether `figure` was predicted rather than measured.
    pub predicted: bool,
}

/// One (scene × ray set × structure) record.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct Record {
    /// The unit it belongs to.
    pub unit: usize,
    /// Scene identity.
    pub scene: SceneInfo,
    /// Ray set.
    pub rays: RaysRecord,
    /// Structure.
    pub accel: AccelRecord,
    /// Why the record was skipped, if it was (no trace then).
    pub skipped: Option<String>,
    /// The structure panicked while building or tracing: the message (`skipped` says so too, and
    /// the record has no trace). A finding about that structure, recorded while the run goes on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
    /// For a skip by a budget: which, and the figure.
    pub budget: Option<BudgetSkip>,
    /// Build measurements (also present when the build was over its time or memory budget).
    pub build: Option<BuildRecord>,
    /// Trace measurements.
    pub trace: Option<TraceRecord>,
    /// Per-ray counters (a separate pass after the timed ones).
    pub counters: Option<CounterRecord>,
    /// Agreement with Embree fast and robust (and the exact reference with `exact`).
    pub agreement: Vec<Comparison>,
    /// Error figures against the exact reference (with `exact`).
    pub errors: Option<ErrorFigures>,
    /// Bit-for-bit comparison with brute force of the same kernel (scenes up to the plan's
    /// `bitexact_max_tris`; not for brute force itself).
    pub bit_exact: Option<BitExact>,
    /// For a lazily built structure, the cold pass and the nodes the rays materialised.
    pub lazy: Option<LazyRecord>,
    /// Build plus trace seconds, what the break-even plot reads: `build.seconds` plus the cold
    /// pass (`lazy.cold_seconds`) for a lazily built structure, plus the warm median
    /// (`trace.median_seconds`) for every other, whose first pass does no building.
    pub total_seconds_cold: Option<f64>,
}

/// A structure's answers against brute force with the same kernel, bit for bit: the same
/// primitive and the same `t`, `u`, `v` bits (closest hit; brute force applies the equal-`t`
/// lowest-id rule), the same answer (any hit); see `accel_core::crosscheck`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct BitExact {
    /// The reference spec (`bruteforce:kernel=watertight|mt`, or `bruteforce2d`).
    pub reference: String,
    /// Rays compared.
    pub rays: u64,
    /// Rays whose answers differ in any bit.
    pub differing: u64,
    /// The first differing ray's index.
    pub first: Option<usize>,
}

/// Embree's own row per scene, ray set and mode.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct EmbreeRecord {
    /// The unit it belongs to.
    pub unit: usize,
    /// Scene name.
    pub scene: String,
    /// Triangles of the scene.
    pub triangles: usize,
    /// Ray set kind.
    pub rays: String,
    /// Rays in the ray set.
    pub count: usize,
    /// `embree` (the denominator: fast at the configured quality), `embree-robust` (robust at the
    /// configured quality), `embree:quality=low|medium|high` (fast at another quality), or
    /// Debian's Embree 3 fast and robust at the configured quality: `embree3`, `embree3-robust`.
    pub mode: String,
    /// Build quality.
    pub quality: String,
    /// Robust mode.
    pub robust: bool,
    /// Build on a one-thread device: seconds, bytes (Embree's memory monitor).
    pub build: BuildRecord,
    /// Build seconds on a device with every thread.
    pub build_seconds_all_threads: f64,
    /// Threads of that device.
    pub build_threads: u32,
    /// Median seconds for single-ray queries, single thread.
    pub median_seconds: f64,
    /// Fastest repeat.
    pub min_seconds: f64,
    /// Slowest repeat.
    pub max_seconds: f64,
    /// Million rays per second (single-ray, single thread).
    pub mrays_per_s: f64,
    /// `rtcIntersect8` / `rtcOccluded8` packets, single thread.
    pub packet8: Timed,
    /// Single-ray queries over every thread of the pool.
    pub all_threads: Timed,
    /// Threads of the pool.
    pub threads: u32,
    /// Agreement with the exact reference (with `exact`).
    pub agreement: Vec<Comparison>,
    /// Error figures against the exact reference (with `exact`).
    pub errors: Option<ErrorFigures>,
}

/// Per-pixel counters of a square image of primary rays (`width × height`, row-major, top row
/// first) for one structure on one scene.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct Heatmap {
    /// The unit it belongs to.
    pub unit: usize,
    /// Scene name.
    pub scene: String,
    /// Structure spec.
    pub spec: String,
    /// Image width.
    pub width: usize,
    /// Image height.
    pub height: usize,
    /// Inner nodes visited per pixel.
    pub nodes: Vec<u32>,
    /// Leaves visited per pixel.
    pub leaves: Vec<u32>,
    /// Primitive tests per pixel.
    pub prims: Vec<u32>,
    /// Grid cells stepped per pixel.
    pub cells: Vec<u32>,
}

/// A plain shaded image of a scene from the heatmaps' camera: 0 for a miss, else
/// `40 + 215·|cos|` of the angle between the ray and the hit triangle's normal.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct ShadedImage {
    /// The unit it belongs to.
    pub unit: usize,
    /// Scene name.
    pub scene: String,
    /// Image width.
    pub width: usize,
    /// Image height.
    pub height: usize,
    /// Grey level per pixel, row-major, top row first.
    pub shade: Vec<u8>,
}

/// A power law `value ≈ coefficient · N^exponent` fitted by least squares in log-log over one
/// scaling series, for one member (structure spec or Embree mode) and one figure.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct ScalingFit {
    /// The series (`sphere`, `stadium`).
    pub series: String,
    /// Structure spec or Embree mode.
    pub member: String,
    /// `build_seconds`, `bytes` or `trace_seconds:<ray kind>`.
    pub metric: String,
    /// Fitted exponent.
    pub exponent: f64,
    /// Fitted coefficient.
    pub coefficient: f64,
    /// Coefficient of determination of the fit in log-log.
    pub r2: f64,
    /// The points: (triangles, value).
    pub points: Vec<(usize, f64)>,
}

/// (Used by the tests that compare resumed and merged runs with uninterrupted ones.)
///
/// `v` (a results file or a part of one) without its timings and run identity: every object key
/// naming a time (`*seconds*`, `*mrays*`, `*ratio*`), `machine`, `merged_from` and the derived
/// `scaling` fits (fitted from timings) removed, recursively; and Embree's `bytes` in
/// `embree_records`, which its memory monitor reports with an allocator block of noise between
/// identical runs (seen here: 260 736 and 273 152 bytes for the same robust build of
/// bunny_lowres on fresh one-thread devices). Two runs of the same matrix agree on what is left.
pub fn without_timings(v: &serde_json::Value) -> serde_json::Value {
    strip(v, false)
}

fn strip(v: &serde_json::Value, in_embree: bool) -> serde_json::Value {
    use serde_json::Value;
    match v {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(k, _)| {
                    !(k.contains("seconds")
                        || k.contains("mrays")
                        || k.contains("ratio")
                        || *k == "machine"
                        || *k == "merged_from"
                        || *k == "scaling"
                        || (in_embree && *k == "bytes"))
                })
                .map(|(k, x)| (k.clone(), strip(x, in_embree || k == "embree_records")))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(|x| strip(x, in_embree)).collect()),
        x => x.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_units() {
        let shards: Vec<Shard> = (1..=3)
            .map(|k| Shard::parse(&format!("{k}/3")).unwrap())
            .collect();
        for u in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.holds(u)).count(), 1, "unit {u}");
        }
        assert_eq!(shards[1].to_string(), "2/3");
        for bad in ["0/2", "3/2", "1/0", "x/2", "1", "1/-2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn timed_reports_median_min_max() {
        let t = Timed::of(vec![3.0, 1.0, 2.0, 10.0, 2.5]);
        assert_eq!(
            (t.median_seconds, t.min_seconds, t.max_seconds),
            (2.5, 1.0, 10.0)
        );
        assert!((t.spread() - 9.0 / 2.5).abs() < 1e-12);
    }

    #[test]
    fn without_timings_keeps_counts() {
        let v = serde_json::json!({"machine": {"cpu": "x"}, "records": [{"build": {"seconds": 1.0,
            "nodes": 7}, "trace": {"median_seconds": 2.0, "mrays_per_s": 3.0,
            "time_ratio_to_embree": 1.1, "repeats": 3}}]});
        assert_eq!(
            without_timings(&v),
            serde_json::json!({"records": [{"build": {"nodes": 7}, "trace": {"repeats": 3}}]})
        );
    }
}
