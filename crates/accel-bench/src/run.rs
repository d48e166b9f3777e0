//! `accel-bench run`: the default benchmark-and-validation matrix (scenes × ray sets × structures),
//! written as one versioned results file (DESIGN.md section 6) after every scene, atomically.

use crate::results;
use crate::trace::{answers, compare, errors, Answers};
use crate::validate::{
    init_threads, load_scene, parse_quality, ray_generator, tolerance, DeviceArgs, SceneInfo,
    GENERATOR_SPEC,
};
use accel_core::exact::{ErrorFigures, Exact};
use accel_core::rays::{RayKind, RaySet};
use accel_core::{AccelSpec, BuildStats, Counts, DynAccel, LazyStats, Scene};
use anyhow::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use oracle::compare::Comparison;
use oracle::embree::{EmbreeConfig, EmbreeDevice, EmbreeScene};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

/// Arguments of `run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Results file (written atomically after every scene).
    #[arg(long, default_value = "reports/results.json")]
    pub out: PathBuf,
    /// Scenes (manifest names, procedural specs or OBJ paths); default: the whole default set.
    #[arg(long, num_args = 1..)]
    pub scene: Vec<String>,
    /// Structure specs to run (repeatable).
    #[arg(long, num_args = 1.., default_values_t = default_accels())]
    pub accel: Vec<String>,
    /// Ray sets to run.
    #[arg(long, num_args = 1.., default_values_t = ["primary".to_string(), "shadow".into(), "diffuse".into(), "random".into()])]
    pub rays: Vec<String>,
    /// Rays per ray set; several values give one ray set (same seed, generated separately) and one
    /// set of records per count, e.g. `--count 1000 10000 100000` for the break-even plot.
    #[arg(long, num_args = 1.., default_values_t = [4096u64], value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
    pub count: Vec<u64>,
    /// Seed of the ray sets.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Timed repeats per measurement (the median is reported), after one warm-up.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub repeats: u32,
    /// Skip brute force on scenes with more triangles than this (it would only measure N).
    #[arg(long, default_value_t = 20_000)]
    pub bruteforce_max_tris: usize,
    /// Threads and the Embree device.
    #[command(flatten)]
    pub device: DeviceArgs,
    /// Relative tolerance on t for the comparisons.
    #[arg(long, default_value_t = 1e-4)]
    pub tol_rel: f32,
    /// Skip a record whose trace passes would take longer than this many seconds, predicted from
    /// the same structure's per-ray time at the previous (smaller) count of the same scene and
    /// ray set: the record says skipped, with the prediction and the figure it came from.
    #[arg(long, value_name = "SECONDS")]
    pub trace_budget: Option<f64>,
    /// Also trace every ray set with the exact reference: a comparison `exact` per record and the
    /// error figures of every structure and Embree mode against it (`errors`).
    #[arg(long)]
    pub exact: bool,
}

/// Every registered structure with its defaults, plus brute force and the kd-tree with the
/// Möller–Trumbore kernel, so the error figures against exact compare the two kernels, and the
/// kd-tree's plain float traversal (`exact=false`), so the run-time-against-error plot shows the
/// price of exactness.
fn default_accels() -> Vec<String> {
    let mut v: Vec<String> = accel_core::spec::structures()
        .iter()
        .map(|s| s.name.to_string())
        .collect();
    v.extend([
        "bruteforce:kernel=mt".to_string(),
        "kdtree:kernel=mt".into(),
        "kdtree:exact=false".into(),
    ]);
    v
}

/// A structure built for a scene, with its build measurements.
struct BuiltAccel {
    /// The structure.
    acc: Box<dyn DynAccel>,
    /// Its build.
    build: BuildRecord,
    /// `lazy_stats()` right after the build: `Some` for a structure that builds itself while
    /// rays are traced.
    after_build: Option<LazyStats>,
}

/// A spec's structure on the current scene, as the records use it.
enum Slot {
    /// Not built (brute force above its triangle limit, or not applicable); the reason.
    Skipped(String),
    /// Built once up front and shared by every record of the scene.
    Eager(BuiltAccel),
    /// Lazily built: every record builds its own, so that no ray set finds the tree grown by
    /// another (the scene's first build, which has not traced a ray, waits in `pending` for the
    /// first record).
    Lazy,
}

/// Build `spec` on `scene`, time it (single thread) and check its invariants. `Ok(Err(why))`
/// when the spec does not apply to the scene.
fn build_one(
    spec: &AccelSpec,
    scene: &Arc<Scene>,
) -> Result<std::result::Result<BuiltAccel, String>> {
    let t = Instant::now();
    let acc = match accel_core::spec::build_spec(spec, scene.clone()) {
        Ok(acc) => acc,
        Err(accel_core::SpecError::Build {
            error: accel_core::BuildError::NotApplicable(why),
            ..
        }) => return Ok(Err(format!("{} skipped: {why}", spec.name))),
        Err(e) => return Err(e.into()),
    };
    let seconds = t.elapsed().as_secs_f64();
    let after_build = acc.lazy_stats();
    acc.validate().map_err(|e| {
        anyhow::anyhow!(
            "{}: invalid after build on {}: {e}",
            spec.name,
            scene.name()
        )
    })?;
    let stats = acc.stats();
    Ok(Ok(BuiltAccel {
        acc,
        build: BuildRecord { seconds, stats },
        after_build,
    }))
}

/// Build measurements of one structure.
#[derive(Serialize, Clone)]
pub struct BuildRecord {
    /// Wall-clock seconds of the build (single thread for our structures; Embree as configured).
    pub seconds: f64,
    /// Structure statistics.
    #[serde(flatten)]
    pub stats: BuildStats,
}

/// Trace measurements of one structure on one ray set.
#[derive(Serialize, Clone)]
pub struct TraceRecord {
    /// `closest` or `any`.
    pub query: &'static str,
    /// Threads used for the timed runs.
    pub threads: u32,
    /// Timed repeats.
    pub repeats: u32,
    /// Median seconds over the repeats.
    pub median_seconds: f64,
    /// Million rays per second at the median.
    pub mrays_per_s: f64,
    /// Embree (fast mode, single-ray queries) median seconds on the same rays, measured interleaved.
    pub embree_median_seconds: f64,
    /// Our time divided by Embree's (lower is better).
    pub time_ratio_to_embree: f64,
}

/// Mean and 99th percentile of one counter.
#[derive(Serialize, Clone, Copy)]
pub struct CounterStat {
    /// Mean per ray.
    pub mean: f64,
    /// 99th percentile per ray.
    pub p99: u32,
}

/// Per-ray traversal counters.
#[derive(Serialize, Clone)]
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

fn counter_record(c: &[Counts]) -> CounterRecord {
    let stat = |f: fn(&Counts) -> u32| {
        let mut v: Vec<u32> = c.iter().map(f).collect();
        v.sort_unstable();
        let mean = v.iter().map(|&x| x as f64).sum::<f64>() / v.len().max(1) as f64;
        let p99 = if v.is_empty() {
            0
        } else {
            v[((v.len() - 1) as f64 * 0.99).round() as usize]
        };
        CounterStat { mean, p99 }
    };
    CounterRecord {
        nodes: stat(|c| c.nodes),
        leaves: stat(|c| c.leaves),
        prims: stat(|c| c.prims),
        cells: stat(|c| c.cells),
    }
}

/// The ray set of a record.
#[derive(Serialize, Clone)]
pub struct RaysRecord {
    /// Ray kind.
    pub kind: String,
    /// Number of rays.
    pub count: usize,
    /// Seed.
    pub seed: u64,
}

/// The structure of a record.
#[derive(Serialize, Clone)]
pub struct AccelRecord {
    /// Structure name.
    pub name: String,
    /// The spec as given.
    pub spec: String,
    /// Full parameters.
    pub params: serde_json::Value,
    /// Whether the structure promises brute force's answers bit for bit (`false` for
    /// `kdtree:exact=false`; `true` when the build was skipped and nothing is known).
    pub exact_contract: bool,
}

/// The work of a lazily built structure (`lazy_stats()` is `Some` after its build) in one record:
/// the record's structure is built fresh for it, and its first pass over the rays is timed alone
/// (cold), before the warm-up and the interleaved repeats of [`TraceRecord`].
#[derive(Serialize, Clone)]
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

/// One (scene × ray set × structure) record.
#[derive(Serialize, Clone)]
pub struct Record {
    /// Scene identity.
    pub scene: SceneInfo,
    /// Ray set.
    pub rays: RaysRecord,
    /// Structure.
    pub accel: AccelRecord,
    /// Why the record was skipped, if it was (no build/trace then).
    pub skipped: Option<String>,
    /// Build measurements.
    pub build: Option<BuildRecord>,
    /// Trace measurements.
    pub trace: Option<TraceRecord>,
    /// Per-ray counters.
    pub counters: Option<CounterRecord>,
    /// Agreement with Embree fast and robust (and the exact reference with `--exact`).
    pub agreement: Vec<Comparison>,
    /// Error figures against the exact reference (with `--exact`).
    pub errors: Option<ErrorFigures>,
    /// For a lazily built structure, the cold pass and the nodes the rays materialised.
    pub lazy: Option<LazyRecord>,
    /// Build plus trace seconds, what the break-even plot reads: `build.seconds` plus the cold
    /// pass (`lazy.cold_seconds`) for a lazily built structure, plus the warm median
    /// (`trace.median_seconds`) for every other, whose first pass does no building.
    pub total_seconds_cold: Option<f64>,
}

/// Embree's own measurements per scene and ray set.
#[derive(Serialize, Clone)]
pub struct EmbreeRecord {
    /// Scene.
    pub scene: String,
    /// Ray set kind.
    pub rays: String,
    /// Rays in the ray set.
    pub count: usize,
    /// `embree` or `embree-robust`.
    pub mode: String,
    /// Build seconds and bytes.
    pub build: BuildRecord,
    /// Median seconds for single-ray queries, single thread.
    pub median_seconds: f64,
    /// Million rays per second.
    pub mrays_per_s: f64,
    /// Error figures against the exact reference (with `--exact`).
    pub errors: Option<ErrorFigures>,
}

#[derive(Serialize)]
struct RunReport {
    schema_version: u32,
    kind: &'static str,
    complete: bool,
    machine: results::Machine,
    embree: results::EmbreeInfo,
    config: serde_json::Value,
    records: Vec<Record>,
    embree_records: Vec<EmbreeRecord>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Time `f` `repeats` times after one warm-up and return the median seconds.
fn time_median(repeats: u32, mut f: impl FnMut()) -> f64 {
    f();
    median(
        (0..repeats)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64()
            })
            .collect(),
    )
}

/// Trace a ray set once on the current thread (the timed path).
fn run_once(accel: &dyn DynAccel, rays: &RaySet) -> Answers {
    if rays.any_hit {
        let mut o = vec![false; rays.rays.len()];
        accel.occluded_batch(&rays.rays, &mut o);
        Answers::Any(o)
    } else {
        let mut o = vec![None; rays.rays.len()];
        accel.intersect_batch(&rays.rays, &mut o);
        Answers::Closest(o)
    }
}

/// Interleaved single-thread timing of a structure and Embree on the same rays: (ours, embree) medians.
fn time_pair(
    repeats: u32,
    ours: &dyn DynAccel,
    embree: &dyn DynAccel,
    rays: &RaySet,
) -> (f64, f64) {
    let _ = run_once(ours, rays);
    let _ = run_once(embree, rays);
    let mut a = Vec::new();
    let mut b = Vec::new();
    for _ in 0..repeats {
        let t = Instant::now();
        std::hint::black_box(run_once(ours, rays));
        a.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        std::hint::black_box(run_once(embree, rays));
        b.push(t.elapsed().as_secs_f64());
    }
    (median(a), median(b))
}

fn counted(accel: &dyn DynAccel, rays: &RaySet) -> Vec<Counts> {
    use rayon::prelude::*;
    let mut counts = vec![Counts::default(); rays.rays.len()];
    counts
        .par_chunks_mut(512)
        .zip(rays.rays.par_chunks(512))
        .for_each(|(c, r)| {
            if rays.any_hit {
                let mut o = vec![false; r.len()];
                accel.occluded_counted(r, &mut o, c);
            } else {
                let mut o = vec![None; r.len()];
                accel.intersect_counted(r, &mut o, c);
            }
        });
    counts
}

/// What one record measured of a structure on a ray set.
struct Measured {
    /// The timed passes (warm median, interleaved with Embree).
    trace: TraceRecord,
    /// The cold pass and lazy statistics, for a lazily built structure.
    lazy: Option<LazyRecord>,
    /// See [`Record::total_seconds_cold`].
    total_seconds_cold: f64,
    /// Per-ray counters (counted after the timed passes).
    counters: CounterRecord,
    /// The structure's answers, for the agreement checks (traced after the timed passes).
    answers: Answers,
}

/// Time `b` on `rays` against Embree (`embree`), then count and collect its answers. A lazily
/// built structure (`b.after_build` is `Some`) must not have traced a ray since its build: its
/// first pass is timed alone (cold), then come the warm-up and the interleaved repeats; the
/// counter and answer passes run last, so they change no timed figure.
fn measure(
    b: &BuiltAccel,
    embree: &dyn DynAccel,
    rays: &RaySet,
    repeats: u32,
    what: &str,
) -> Result<Measured> {
    let acc = b.acc.as_ref();
    let cold = match b.after_build {
        Some(after_build) => {
            if acc.lazy_stats() != Some(after_build) {
                bail!(
                    "{what}: the lazily built structure's lazy_stats() changed between its build \
                     and its record (grown by validate() or by a build shared across records)"
                );
            }
            let t = Instant::now();
            std::hint::black_box(run_once(acc, rays));
            let seconds = t.elapsed().as_secs_f64();
            let after_cold = acc
                .lazy_stats()
                .with_context(|| format!("{what}: lazy_stats() None after a pass"))?;
            Some((after_build, seconds, after_cold))
        }
        None => None,
    };
    let (ours, theirs) = time_pair(repeats, acc, embree, rays);
    let trace = TraceRecord {
        query: if rays.any_hit { "any" } else { "closest" },
        threads: 1,
        repeats,
        median_seconds: ours,
        mrays_per_s: rays.rays.len() as f64 / ours / 1e6,
        embree_median_seconds: theirs,
        time_ratio_to_embree: ours / theirs,
    };
    let counters = counter_record(&counted(acc, rays));
    let answers = answers(acc, rays, what);
    let lazy = match cold {
        Some((after_build, cold_seconds, after_cold)) => Some(LazyRecord {
            cold_seconds,
            after_build,
            after_cold,
            after_all: acc
                .lazy_stats()
                .with_context(|| format!("{what}: lazy_stats() None after the passes"))?,
            nodes_materialised_by_rays: after_cold.nodes.saturating_sub(after_build.nodes),
            build_seconds_in_trace: after_cold.build_seconds_in_trace
                - after_build.build_seconds_in_trace,
        }),
        None => None,
    };
    let total_seconds_cold = b.build.seconds
        + lazy
            .as_ref()
            .map_or(trace.median_seconds, |l| l.cold_seconds);
    Ok(Measured {
        trace,
        lazy,
        total_seconds_cold,
        counters,
        answers,
    })
}

/// `--count` values in the order given, without repeats.
fn counts(given: &[u64]) -> Vec<usize> {
    let mut v: Vec<usize> = Vec::new();
    for &c in given {
        if !v.contains(&(c as usize)) {
            v.push(c as usize);
        }
    }
    v
}

/// Run the matrix.
pub fn main(dir: &Path, a: RunArgs) -> Result<ExitCode> {
    init_threads(a.device.threads)?;
    let quality = parse_quality(&a.device.quality)?;
    let kinds: Vec<RayKind> = a.rays.iter().map(|k| k.parse()).collect::<Result<_, _>>()?;
    let counts = counts(&a.count);
    let specs: Vec<AccelSpec> = a
        .accel
        .iter()
        .map(|s| s.parse())
        .collect::<Result<_, _>>()?;
    for s in &specs {
        accel_core::spec::find_structure(&s.name)?;
    }
    let scenes: Vec<String> = if a.scene.is_empty() {
        accel_core::catalog::list_default(dir)?
            .into_iter()
            .map(|e| e.name)
            .collect()
    } else {
        a.scene.clone()
    };
    let cfg = EmbreeConfig {
        isa: a.device.isa.clone(),
        threads: 1,
        quality,
        robust: false,
    };
    let device = Arc::new(EmbreeDevice::new(&cfg)?);
    let mut report = RunReport {
        schema_version: results::SCHEMA_VERSION,
        kind: "run",
        complete: false,
        machine: results::Machine::current(),
        embree: results::EmbreeInfo {
            version: device.version_string(),
            isa: device.isa().to_string(),
            threads: 1,
            quality: a.device.quality.clone(),
        },
        config: {
            let mut c = serde_json::json!({
                "counts": counts, "seed": a.seed, "repeats": a.repeats, "scenes": scenes,
                "accels": a.accel, "rays": a.rays, "bruteforce_max_tris": a.bruteforce_max_tris,
                "tol_rel": a.tol_rel, "timing_threads": 1, "trace_budget": a.trace_budget,
            });
            // `count` keeps its meaning (the one count of every ray set) where there is one.
            if let [one] = counts[..] {
                c["count"] = one.into();
            }
            c
        },
        records: Vec::new(),
        embree_records: Vec::new(),
    };
    let total = (scenes.len() * kinds.len() * counts.len() * specs.len()) as u64;
    let overall = ProgressBar::new(total);
    overall.set_style(
        ProgressStyle::with_template(
            "{prefix:>24} [{bar:30}] {pos}/{len} records ({elapsed}) {msg}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    overall.set_prefix("run");
    for scene_arg in &scenes {
        let (scene, ray_cfg) =
            load_scene(dir, scene_arg).with_context(|| format!("scene {scene_arg}"))?;
        overall.set_message(scene.name().to_string());
        let tol = tolerance(&scene, a.tol_rel, None)?;
        let timed_build = |robust: bool| -> Result<(EmbreeScene, BuildRecord)> {
            let t = Instant::now();
            let es = EmbreeScene::build(&device, &scene, quality, robust)?;
            let seconds = t.elapsed().as_secs_f64();
            let stats = DynAccel::stats(&es);
            Ok((es, BuildRecord { seconds, stats }))
        };
        let (fast, fast_build) = timed_build(false)?;
        let (robust, robust_build) = timed_build(true)?;
        let exact_ref = a.exact.then(|| Exact::new(scene.clone()));
        // Per spec (same order as `specs`): the built structure, or why it was skipped. A lazily
        // built structure is rebuilt for every record (see `Slot::Lazy`).
        let mut built: Vec<Slot> = Vec::new();
        let mut pending: Vec<Option<BuiltAccel>> = Vec::new();
        for spec in &specs {
            pending.push(None);
            if spec.name == "bruteforce" && scene.num_triangles() > a.bruteforce_max_tris {
                let why = format!(
                    "bruteforce skipped: {} triangles > --bruteforce-max-tris {}",
                    scene.num_triangles(),
                    a.bruteforce_max_tris
                );
                built.push(Slot::Skipped(why));
                continue;
            }
            built.push(match build_one(spec, &scene)? {
                Err(why) => Slot::Skipped(why),
                Ok(b) if b.after_build.is_some() => {
                    *pending.last_mut().expect("pushed above") = Some(b);
                    Slot::Lazy
                }
                Ok(b) => Slot::Eager(b),
            });
        }
        // Ray sets come from the default kd-tree; reuse it when it is one of the structures run
        // (never a lazily built one: tracing would grow it before its records).
        let own_gen = specs
            .iter()
            .zip(&a.accel)
            .zip(&built)
            .find_map(|((_, text), b)| match b {
                Slot::Eager(b) if text.trim() == GENERATOR_SPEC => Some(b.acc.as_ref()),
                _ => None,
            });
        let fresh_gen;
        let gen: &dyn DynAccel = match own_gen {
            Some(g) => g,
            None => {
                fresh_gen = ray_generator(&scene)?.1;
                fresh_gen.as_ref()
            }
        };
        for &kind in &kinds {
            // Per spec: seconds per ray of the cold pass (lazy structures; 0 otherwise) and of a
            // warm pass, and the count they were measured at, for --trace-budget.
            let mut per_ray: Vec<Option<(f64, f64, usize)>> = vec![None; specs.len()];
            for &count in &counts {
                let rays =
                    accel_core::rays::generate_with(kind, &scene, count, a.seed, gen, &ray_cfg)?;
                // Embree's answers are traced once per ray set and compared with every structure.
                let mut references = vec![
                    ("embree", answers(&fast, &rays, "embree")),
                    ("embree-robust", answers(&robust, &rays, "embree-robust")),
                ];
                let exact = exact_ref.as_ref().map(|x| answers(x, &rays, "exact"));
                let embree_errors: Vec<Option<ErrorFigures>> = references
                    .iter()
                    .map(|(_, ans)| exact.as_ref().map(|e| errors(&scene, &rays, ans, e)))
                    .collect();
                if let Some(e) = exact {
                    references.push(("exact", e));
                }
                for ((mode, es, b), err) in [
                    ("embree", &fast, &fast_build),
                    ("embree-robust", &robust, &robust_build),
                ]
                .into_iter()
                .zip(embree_errors)
                {
                    let secs = time_median(a.repeats, || {
                        std::hint::black_box(run_once(es, &rays));
                    });
                    report.embree_records.push(EmbreeRecord {
                        scene: scene.name().to_string(),
                        rays: kind.name().to_string(),
                        count: rays.rays.len(),
                        mode: mode.to_string(),
                        build: b.clone(),
                        median_seconds: secs,
                        mrays_per_s: rays.rays.len() as f64 / secs / 1e6,
                        errors: err,
                    });
                }
                for ((((spec, spec_text), slot), first), last) in specs
                    .iter()
                    .zip(&a.accel)
                    .zip(&built)
                    .zip(&mut pending)
                    .zip(&mut per_ray)
                {
                    // Passes over the rays a record makes: the cold pass (lazy structures), then
                    // warm-up, the repeats, counters and answers at the warm pass's speed. The
                    // cold pass's per-ray cost is taken as measured at the smaller count, an upper
                    // bound for a lazy build whose work is shared by more rays.
                    let warm_passes = a.repeats as f64 + 3.0;
                    let over_budget = match (a.trace_budget, *last) {
                        (Some(budget), Some((cold, warm, at))) => {
                            let predicted = (cold + warm * warm_passes) * count as f64;
                            (predicted > budget).then(|| {
                                format!(
                                    "{} skipped: its passes over {count} rays would take about \
                                     {predicted:.0} s (measured {:.2} us per ray warm, {:.2} cold, \
                                     at {at} rays), above --trace-budget {budget} s",
                                    spec.name,
                                    warm * 1e6,
                                    cold * 1e6
                                )
                            })
                        }
                        _ => None,
                    };
                    // A lazily built structure: this record's own, dropped at the end of it.
                    let own;
                    let b: std::result::Result<&BuiltAccel, String> = match (over_budget, slot) {
                        (Some(why), _) => Err(why),
                        (None, Slot::Skipped(why)) => Err(why.clone()),
                        (None, Slot::Eager(b)) => Ok(b),
                        (None, Slot::Lazy) => {
                            own = match first.take() {
                                Some(b) => b,
                                None => build_one(spec, &scene)?.map_err(|why| {
                                    anyhow::anyhow!("{spec_text}: rebuild refused: {why}")
                                })?,
                            };
                            Ok(&own)
                        }
                    };
                    let mut rec = Record {
                        scene: SceneInfo::of(&scene),
                        rays: RaysRecord {
                            kind: kind.name().to_string(),
                            count: rays.rays.len(),
                            seed: a.seed,
                        },
                        accel: AccelRecord {
                            name: spec.name.clone(),
                            spec: spec_text.clone(),
                            params: serde_json::Value::Null,
                            exact_contract: true,
                        },
                        skipped: b.as_ref().err().cloned(),
                        build: None,
                        trace: None,
                        counters: None,
                        agreement: Vec::new(),
                        errors: None,
                        lazy: None,
                        total_seconds_cold: None,
                    };
                    if let Ok(b) = b {
                        rec.accel.params = b.acc.params();
                        rec.accel.exact_contract = b.acc.exact_contract();
                        rec.build = Some(b.build.clone());
                        let m = measure(
                            b,
                            &fast,
                            &rays,
                            a.repeats,
                            &format!("{} (check)", spec.name),
                        )?;
                        let n = rays.rays.len().max(1) as f64;
                        let cold = m.lazy.as_ref().map_or(0.0, |l| l.cold_seconds);
                        *last = Some((cold / n, m.trace.median_seconds / n, rays.rays.len()));
                        rec.trace = Some(m.trace);
                        rec.counters = Some(m.counters);
                        rec.lazy = m.lazy;
                        rec.total_seconds_cold = Some(m.total_seconds_cold);
                        rec.agreement = references
                            .iter()
                            .map(|(name, theirs)| {
                                compare(name, &scene, &rays, &m.answers, theirs, &tol)
                            })
                            .collect();
                        rec.errors = references
                            .iter()
                            .find(|(name, _)| *name == "exact")
                            .map(|(_, e)| errors(&scene, &rays, &m.answers, e));
                    }
                    overall.inc(1);
                    report.records.push(rec);
                }
            }
        }
        results::write_json_atomic(&a.out, &report)?;
    }
    report.complete = true;
    results::write_json_atomic(&a.out, &report)?;
    overall.finish_and_clear();
    print_summary(&report);
    eprintln!("wrote {}", a.out.display());
    Ok(ExitCode::SUCCESS)
}

fn print_summary(r: &RunReport) {
    println!(
        "{:<18} {:<8} {:>8} {:<24} {:>9} {:>10} {:>12} {:>12}",
        "scene", "rays", "count", "structure", "build s", "Mrays/s", "time/embree", "agree+tie%"
    );
    for rec in &r.records {
        match (&rec.build, &rec.trace) {
            (Some(b), Some(t)) => {
                let worst = rec
                    .agreement
                    .iter()
                    .map(|c| c.verdicts.agree_or_tie_fraction())
                    .fold(1.0, f64::min);
                println!(
                    "{:<18} {:<8} {:>8} {:<24} {:>9.3} {:>10.3} {:>12.2} {:>12.4}",
                    rec.scene.name,
                    rec.rays.kind,
                    rec.rays.count,
                    rec.accel.spec,
                    b.seconds,
                    t.mrays_per_s,
                    t.time_ratio_to_embree,
                    100.0 * worst
                );
            }
            _ => println!(
                "{:<18} {:<8} {:>8} {:<24} {}",
                rec.scene.name,
                rec.rays.kind,
                rec.rays.count,
                rec.accel.spec,
                rec.skipped.as_deref().unwrap_or("skipped")
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    //! The lazy bookkeeping of `measure`, with a stand-in for a lazily built structure (ray5d is
    //! not on this branch): one node materialised per distinct ray traced, up to a cap.

    use super::*;
    use accel_core::{Accel, Counters, Hit, Ray};
    use std::collections::HashSet;
    use std::sync::Mutex;

    /// Grows one node per distinct ray it traces (its "split"), up to `cap`; never hits.
    struct FakeLazy {
        cap: usize,
        state: Mutex<(HashSet<[u32; 6]>, u64, f64)>,
    }

    impl FakeLazy {
        fn new(cap: usize) -> FakeLazy {
            FakeLazy {
                cap,
                state: Mutex::new((HashSet::new(), 0, 0.0)),
            }
        }
        fn touch(&self, ray: &Ray) {
            let t = Instant::now();
            let key = [ray.org, ray.dir].map(|v| v.to_array().map(f32::to_bits));
            let key = [
                key[0][0], key[0][1], key[0][2], key[1][0], key[1][1], key[1][2],
            ];
            let mut s = self.state.lock().unwrap();
            if s.0.contains(&key) {
                return;
            }
            if s.0.len() >= self.cap {
                s.1 += 1;
                return;
            }
            s.0.insert(key);
            s.2 += t.elapsed().as_secs_f64();
        }
    }

    impl Accel for FakeLazy {
        fn name(&self) -> String {
            "fake_lazy".into()
        }
        fn params(&self) -> serde_json::Value {
            serde_json::Value::Null
        }
        fn intersect<C: Counters>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
            c.node();
            self.touch(ray);
            None
        }
        fn occluded<C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
            c.node();
            self.touch(ray);
            false
        }
        fn stats(&self) -> BuildStats {
            BuildStats::default()
        }
        fn validate(&self) -> Result<(), String> {
            Ok(())
        }
        fn lazy_stats(&self) -> Option<LazyStats> {
            let s = self.state.lock().unwrap();
            let splits = s.0.len() as u64;
            Some(LazyStats {
                nodes: 1 + splits,
                references: 0,
                bytes: 0,
                made_in_trace: splits,
                refused_at_cap: s.1,
                build_seconds_in_trace: s.2,
            })
        }
    }

    /// An eagerly built stand-in (no lazy statistics), also standing in for Embree.
    struct NoHits;

    impl Accel for NoHits {
        fn name(&self) -> String {
            "no_hits".into()
        }
        fn params(&self) -> serde_json::Value {
            serde_json::Value::Null
        }
        fn intersect<C: Counters>(&self, _: &Ray, c: &mut C) -> Option<Hit> {
            c.node();
            None
        }
        fn occluded<C: Counters>(&self, _: &Ray, c: &mut C) -> bool {
            c.node();
            false
        }
        fn stats(&self) -> BuildStats {
            BuildStats::default()
        }
        fn validate(&self) -> Result<(), String> {
            Ok(())
        }
    }

    fn rays(count: usize) -> RaySet {
        let (scene, cfg) = load_scene(Path::new("."), "sphere:tris=200").unwrap();
        accel_core::rays::generate_with(RayKind::Random, &scene, count, 1, &NoHits, &cfg).unwrap()
    }

    fn built(acc: Box<dyn DynAccel>) -> BuiltAccel {
        let after_build = acc.lazy_stats();
        BuiltAccel {
            acc,
            build: BuildRecord {
                seconds: 0.5,
                stats: BuildStats::default(),
            },
            after_build,
        }
    }

    #[test]
    fn lazy_record_attributes_the_cold_pass() {
        let rays = rays(64);
        let b = built(Box::new(FakeLazy::new(1000)));
        let m = measure(&b, &NoHits, &rays, 2, "fake").unwrap();
        let l = m.lazy.expect("a lazy structure gets a lazy record");
        assert_eq!(l.after_build.nodes, 1);
        assert_eq!(l.after_cold.nodes, 65, "one node per ray of the cold pass");
        assert_eq!(l.nodes_materialised_by_rays, 64);
        // Warm-up, repeats, counter and answer passes trace the same rays: nothing new.
        assert_eq!(l.after_all, l.after_cold);
        assert!(l.build_seconds_in_trace > 0.0);
        assert_eq!(
            l.build_seconds_in_trace,
            l.after_cold.build_seconds_in_trace - l.after_build.build_seconds_in_trace
        );
        assert!(l.cold_seconds > 0.0);
        assert_eq!(m.total_seconds_cold, 0.5 + l.cold_seconds);
        assert_eq!(m.trace.repeats, 2);
        match m.answers {
            Answers::Closest(a) => assert_eq!(a.len(), 64),
            Answers::Any(_) => panic!("random rays are closest-hit queries"),
        }
    }

    #[test]
    fn lazy_record_counts_refused_splits() {
        let b = built(Box::new(FakeLazy::new(10)));
        let l = measure(&b, &NoHits, &rays(64), 1, "fake")
            .unwrap()
            .lazy
            .unwrap();
        assert_eq!(l.nodes_materialised_by_rays, 10);
        assert_eq!(l.after_cold.refused_at_cap, 54);
        assert!(l.after_all.refused_at_cap > l.after_cold.refused_at_cap);
    }

    #[test]
    fn a_lazy_build_serves_one_record_only() {
        let b = built(Box::new(FakeLazy::new(1000)));
        measure(&b, &NoHits, &rays(64), 1, "fake").unwrap();
        // A second ray set on the same build would find the tree grown: refused.
        let e = measure(&b, &NoHits, &rays(256), 1, "fake").err().unwrap();
        assert!(e.to_string().contains("between its build"), "{e}");
        // A fresh build for it (what `main` does per record) measures its own rays.
        let fresh = built(Box::new(FakeLazy::new(1000)));
        let l = measure(&fresh, &NoHits, &rays(256), 1, "fake")
            .unwrap()
            .lazy
            .unwrap();
        assert_eq!(l.nodes_materialised_by_rays, 256);
    }

    #[test]
    fn eager_total_is_build_plus_warm_median() {
        let b = built(Box::new(NoHits));
        let m = measure(&b, &NoHits, &rays(64), 3, "no_hits").unwrap();
        assert!(m.lazy.is_none());
        assert_eq!(m.total_seconds_cold, 0.5 + m.trace.median_seconds);
    }

    #[test]
    fn counts_keep_order_without_repeats() {
        assert_eq!(counts(&[1000, 64, 1000, 256]), [1000, 64, 256]);
        assert_eq!(counts(&[4096]), [4096]);
    }
}
