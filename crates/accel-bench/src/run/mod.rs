//! `accel-bench run`: a suite's matrix (scenes × ray sets × structures, and Embree's own rows),
//! written as one versioned results file (DESIGN.md section 6; [`schema`]) after every unit,
//! atomically, so an interrupted run loses at most the unit it was in and `--resume` continues it.
//!
//! The matrix is a list of **units** (see [`plan::Plan::units`]): per scene, one unit per Embree
//! mode and one per structure spec, each producing every record of that pair (all ray kinds and
//! counts). `--shard K/N` runs the units with `index % N == K − 1`; `merge` joins shard files by
//! unit. Everything a unit needs from its scene (the scene, Embree's denominator build, the ray
//! sets, the reference answers) is computed once per process and shared by the scene's units,
//! and depends only on the plan, so a unit's records are the same in any shard.

pub mod derive;
pub mod measure;
pub mod merge;
pub mod plan;
pub mod schema;

use crate::cache::{self, RefCache};
use crate::references::AnyDevice;
use crate::results;
use crate::trace::{answers, compare, errors, Answers};
use crate::validate::{
    init_threads, load_scene, parse_quality, ray_generator, tolerance, DeviceArgs, SceneInfo,
};
use accel_core::exact::Exact;
use accel_core::rays::{RayConfig, RayKind, RaySet};
use accel_core::{AccelSpec, DynAccel, LazyStats, Scene};
use anyhow::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use measure::{counted, measure, run_once, run_par, time_stats};
use oracle::compare::Tolerance;
use oracle::embree::{EmbreeConfig, EmbreeDevice, EmbreeScene};
use oracle::embree3::Embree3Device;
use plan::{Plan, SceneEntry};
use schema::{
    AccelRecord, BudgetSkip, BuildRecord, EmbreeRecord, Heatmap, RaysRecord, Record, RunFile,
    ShadedImage, Shard, Unit,
};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

/// Arguments of `run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// The suite: `default` (bench-scenes/, every structure, four ray kinds; the main job),
    /// `ci` (small and deterministic: the regression gate's), `full` (default plus `--scene-dir`
    /// and the scaling series).
    #[arg(long, default_value = "default", value_parser = ["default", "ci", "full"])]
    pub suite: String,
    /// Results file (written atomically after every unit).
    #[arg(long, default_value = "reports/results.json")]
    pub out: PathBuf,
    /// Scenes instead of the suite's (manifest names, procedural specs or OBJ paths).
    #[arg(long, num_args = 1..)]
    pub scene: Vec<String>,
    /// A folder whose OBJ files join the scenes (`full`: default `../shared/scenes` when present).
    #[arg(long, value_name = "DIR")]
    pub scene_dir: Option<PathBuf>,
    /// Structure specs instead of the suite's (every registered structure and three variants).
    #[arg(long, num_args = 1..)]
    pub accel: Vec<String>,
    /// Embree modes recorded as rows of their own instead of the suite's: `embree` (fast, the
    /// denominator), `embree-robust`, `embree:quality=low|medium|high`.
    #[arg(long, num_args = 1..)]
    pub embree_modes: Vec<String>,
    /// Ray kinds instead of the suite's (primary, shadow, diffuse, random).
    #[arg(long, num_args = 1..)]
    pub rays: Vec<String>,
    /// Rays per ray set instead of the suite's (4096; ci 1024); several values give one set of
    /// records per count, e.g. `--count 1000 10000 100000` for the break-even plot.
    #[arg(long, num_args = 1.., value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
    pub count: Vec<u64>,
    /// Seed of the ray sets (default 1).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Timed repeats per measurement after one warm-up (default 3); median, min and max recorded.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub repeats: Option<u32>,
    /// A build budget `NAME:key=value,...` for structure NAME (`*`: every structure without one):
    /// `build_s` (seconds, default 120), `bytes` (e.g. 4G, the default), `tris` (scene triangles,
    /// default none; brute force 20000). Over budget → the records say skipped, with the figure.
    #[arg(long, value_name = "NAME:KEY=VALUE,...")]
    pub budget: Vec<String>,
    /// Shorthand for `--budget bruteforce:tris=N`.
    #[arg(long, value_name = "N")]
    pub bruteforce_max_tris: Option<usize>,
    /// Threads and the Embree device.
    #[command(flatten)]
    pub device: DeviceArgs,
    /// Embree references recorded as rows: `embree` (Embree 4, always there: the denominator),
    /// `embree3` (adds Debian's Embree 3 rows `embree3`, `embree3-robust`; an error when it is
    /// unavailable), `all` (adds them when Embree 3 is available, a note otherwise).
    #[arg(long, default_value = "embree")]
    pub reference: String,
    /// Relative tolerance on t for the comparisons (default 1e-4).
    #[arg(long)]
    pub tol_rel: Option<f32>,
    /// Skip a record whose trace passes would take longer than this many seconds, predicted from
    /// the same structure's per-ray time at the previous (smaller) count of the same scene and
    /// ray set: the record says skipped, with the prediction and the figure it came from.
    #[arg(long, value_name = "SECONDS")]
    pub trace_budget: Option<f64>,
    /// Judge every ray set with the exact reference (the default in every suite).
    #[arg(long, conflicts_with = "no_exact")]
    pub exact: bool,
    /// Do not trace the exact reference (faster; no error figures).
    #[arg(long)]
    pub no_exact: bool,
    /// Scenes (as given in the plan) that get heatmaps and a shaded image; default: the suite's
    /// (with `--scene`: the first two given).
    #[arg(long, num_args = 0..)]
    pub heatmap_scenes: Option<Vec<String>>,
    /// Side of the square heatmap image in pixels (0: none; default 96, ci 48).
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=1024))]
    pub heatmap_size: Option<u64>,
    /// Add the scaling series (spheres and teapot-in-stadium, 1024·4^k triangles) to the suite
    /// (`full` has them).
    #[arg(long)]
    pub scaling: bool,
    /// Largest scene of the scaling series.
    #[arg(long, default_value_t = 1 << 20)]
    pub scaling_max: usize,
    /// Run only the K-th of N deterministic parts of the matrix (join them with `merge`).
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Folder of the on-disk reference-answer cache (Embree, brute force, exact), keyed by scene,
    /// rays, reference and the sources defining its answers.
    #[arg(long, value_name = "DIR", default_value = cache::DEFAULT_DIR)]
    pub cache: PathBuf,
    /// Trace every reference afresh and store nothing.
    #[arg(long)]
    pub no_cache: bool,
    /// Continue an interrupted run from `--out` (same plan, shard and revision): its finished
    /// units are kept, the rest run.
    #[arg(long)]
    pub resume: bool,
}

/// The plan of a `run`: the suite, then the command line's overrides.
pub fn plan_of(dir: &Path, a: &RunArgs) -> Result<Plan> {
    let mut p = plan::suite(
        &a.suite,
        dir,
        a.scene_dir.as_deref(),
        a.scaling_max,
        &a.device.quality,
    )?;
    let kinds = |p: &Plan| p.scenes.first().map(|s| s.rays.clone()).unwrap_or_default();
    if !a.scene.is_empty() {
        let rays = kinds(&p);
        p.scenes = a
            .scene
            .iter()
            .enumerate()
            .map(|(i, s)| SceneEntry {
                arg: s.clone(),
                rays: rays.clone(),
                series: None,
                heatmap: i < 2,
            })
            .collect();
    }
    if a.suite != "full" {
        if let Some(d) = &a.scene_dir {
            let rays = kinds(&p);
            for f in plan::folder_scenes(d)? {
                p.scenes.push(SceneEntry {
                    arg: f,
                    rays: rays.clone(),
                    series: None,
                    heatmap: false,
                });
            }
        }
        if a.scaling {
            p.scenes.extend(plan::scaling_scenes(a.scaling_max));
        }
    }
    if !a.rays.is_empty() {
        for s in &mut p.scenes {
            s.rays = a.rays.clone();
        }
    }
    if let Some(h) = &a.heatmap_scenes {
        for s in &mut p.scenes {
            s.heatmap = h.contains(&s.arg);
        }
    }
    if !a.accel.is_empty() {
        p.accels = a.accel.clone();
    }
    if !a.embree_modes.is_empty() {
        p.embree_modes = a.embree_modes.clone();
    }
    let choice = crate::references::parse_reference(&a.reference)?;
    if crate::references::embree3_library(&choice)?.is_some() {
        for m in ["embree3", "embree3-robust"] {
            if !p.embree_modes.iter().any(|x| x == m) {
                p.embree_modes.push(m.to_string());
            }
        }
    }
    if !a.count.is_empty() {
        p.counts = Vec::new();
        for &c in &a.count {
            if !p.counts.contains(&(c as usize)) {
                p.counts.push(c as usize);
            }
        }
    }
    if let Some(s) = a.seed {
        p.seed = s;
    }
    if let Some(r) = a.repeats {
        p.repeats = r;
    }
    if a.exact {
        p.exact = true;
    }
    if a.no_exact {
        p.exact = false;
    }
    if let Some(h) = a.heatmap_size {
        p.heatmap_size = h as usize;
    }
    if let Some(t) = a.tol_rel {
        p.tol_rel = t;
    }
    if let Some(n) = a.bruteforce_max_tris {
        p.budgets.apply(&format!("bruteforce:tris={n}"))?;
    }
    for b in &a.budget {
        p.budgets.apply(b)?;
    }
    if let Some(t) = a.trace_budget {
        if !(t.is_finite() && t > 0.0) {
            bail!("--trace-budget must be a positive number of seconds, got {t}");
        }
    }
    p.trace_budget = a.trace_budget;
    p.isa = crate::validate::single_isa(&a.device.isa)?;
    p.threads = a.device.threads;
    p.check()?;
    Ok(p)
}

/// A ray set of the current scene and the reference answers to it.
struct RaySetCtx {
    /// Kind and count.
    key: (RayKind, usize),
    /// The rays.
    rays: RaySet,
    /// `embree`, `embree-robust` (and `exact`) answers, traced when first needed.
    refs: Option<Vec<(&'static str, Answers)>>,
}

/// What the units of one scene share (built when the first of them runs in this process).
struct SceneCtx {
    /// Index in the plan's scenes.
    index: usize,
    /// The scene.
    scene: Arc<Scene>,
    /// Camera overrides from the manifest.
    ray_cfg: RayConfig,
    /// Comparison tolerance.
    tol: Tolerance,
    /// Embree fast at the configured quality: every time ratio's denominator.
    fast: EmbreeScene,
    /// Embree robust (reference answers), built when first needed.
    robust: Option<EmbreeScene>,
    /// The exact reference (when the plan has `exact`).
    exact: Option<Exact>,
    /// The structure that finds primary hits for secondary ray sets.
    gen: Box<dyn DynAccel>,
    /// Ray sets made so far.
    sets: Vec<RaySetCtx>,
    /// The heatmap camera's square image of primary rays, when made.
    heat: Option<RaySet>,
    /// Brute force's answers per (ray set index, reference spec), traced when first needed.
    brute: Vec<((usize, String), Answers)>,
}

/// What every unit of a run shares: the Embree devices and the reference cache.
struct Shared {
    /// One thread: every timed build and trace.
    one: Arc<EmbreeDevice>,
    /// Every thread of the pool: Embree's all-threads build time.
    all: Arc<EmbreeDevice>,
    /// Debian's Embree 3, one thread and every thread, when its modes are in the plan.
    embree3: Option<(AnyDevice, AnyDevice)>,
    /// Reference answers on disk (Embree fast and robust, brute force, exact).
    cache: RefCache,
}

impl SceneCtx {
    fn load(dir: &Path, plan: &Plan, index: usize, dev: &Shared) -> Result<SceneCtx> {
        let arg = &plan.scenes[index].arg;
        let (scene, ray_cfg) = load_scene(dir, arg).with_context(|| format!("scene {arg}"))?;
        let tol = tolerance(&scene, plan.tol_rel, None)?;
        let fast = EmbreeScene::build(&dev.one, &scene, parse_quality(&plan.quality)?, false)?;
        let gen = ray_generator(&scene)?.1;
        let exact = plan.exact.then(|| Exact::new(scene.clone()));
        Ok(SceneCtx {
            index,
            scene,
            ray_cfg,
            tol,
            fast,
            robust: None,
            exact,
            gen,
            sets: Vec::new(),
            heat: None,
            brute: Vec::new(),
        })
    }

    /// The ray set `(kind, count)`, made on first use.
    fn set(&mut self, plan: &Plan, kind: RayKind, count: usize) -> Result<usize> {
        if let Some(i) = self.sets.iter().position(|s| s.key == (kind, count)) {
            return Ok(i);
        }
        let rays = accel_core::rays::generate_with(
            kind,
            &self.scene,
            count,
            plan.seed,
            self.gen.as_ref(),
            &self.ray_cfg,
        )?;
        self.sets.push(RaySetCtx {
            key: (kind, count),
            rays,
            refs: None,
        });
        Ok(self.sets.len() - 1)
    }

    /// Trace the reference answers of set `i` if not yet done (or read them from the cache).
    fn refs(&mut self, plan: &Plan, i: usize, dev: &Shared) -> Result<()> {
        if self.sets[i].refs.is_some() {
            return Ok(());
        }
        if self.robust.is_none() {
            self.robust = Some(EmbreeScene::build(
                &dev.one,
                &self.scene,
                parse_quality(&plan.quality)?,
                true,
            )?);
        }
        let rays = &self.sets[i].rays;
        let robust = self.robust.as_ref().expect("built above");
        let (hash, n) = (self.scene.content_hash(), rays.rays.len());
        let query = cache::Query::from_any_hit(rays.any_hit);
        let key = |r: &cache::Reference| cache::RefKey::new(hash, &rays.rays, query, r);
        let embree = |robust: bool| {
            cache::Reference::embree(
                &dev.one.version_string(),
                dev.one.isa(),
                &plan.quality,
                robust,
            )
        };
        let mut refs = vec![
            (
                "embree",
                dev.cache
                    .get_or_compute(&key(&embree(false)), n, || {
                        answers(&self.fast, rays, "embree")
                    })
                    .0,
            ),
            (
                "embree-robust",
                dev.cache
                    .get_or_compute(&key(&embree(true)), n, || {
                        answers(robust, rays, "embree-robust")
                    })
                    .0,
            ),
        ];
        if let Some(x) = &self.exact {
            let a = dev
                .cache
                .get_or_compute(&key(&cache::Reference::Exact), n, || {
                    answers(x, rays, "exact")
                })
                .0;
            refs.push(("exact", a));
        }
        self.sets[i].refs = Some(refs);
        Ok(())
    }

    /// The heatmap image's rays: primary rays of a `size × size` jittered image.
    fn heat_rays(&mut self, plan: &Plan) -> Result<&RaySet> {
        if self.heat.is_none() {
            let n = plan.heatmap_size * plan.heatmap_size;
            self.heat = Some(accel_core::rays::generate_with(
                RayKind::Primary,
                &self.scene,
                n,
                plan.seed,
                self.gen.as_ref(),
                &self.ray_cfg,
            )?);
        }
        Ok(self.heat.as_ref().expect("made above"))
    }

    /// The bit-exact reference of `spec` on this scene (`None`: brute force itself, a scene above
    /// the plan's limit, or a structure without one).
    fn bit_reference(&self, plan: &Plan, spec: &AccelSpec) -> Option<String> {
        if self.scene.num_triangles() > plan.bitexact_max_tris {
            return None;
        }
        match spec.name.as_str() {
            "bruteforce" | "bruteforce2d" => None,
            "quadtree" => Some("bruteforce2d".into()),
            name if accel_core::crosscheck::is_kernel_structure(name) => {
                let k = accel_core::crosscheck::spec_kernel(spec).ok()?;
                Some(format!("bruteforce:kernel={}", k.name()))
            }
            _ => None,
        }
    }

    /// Compare `ours` (answers to set `si`) bit for bit with brute force `reference`.
    fn bit_exact(
        &mut self,
        si: usize,
        reference: &str,
        ours: &Answers,
        cache: &RefCache,
    ) -> Result<schema::BitExact> {
        let key = (si, reference.to_string());
        if !self.brute.iter().any(|(k, _)| *k == key) {
            let spec: AccelSpec = reference.parse()?;
            let rays = &self.sets[si].rays;
            let trace = || -> Result<Answers> {
                let bf = crate::specs::build(&spec, self.scene.clone())?;
                Ok(answers(bf.as_ref(), rays, reference))
            };
            // 3-D brute force (`bruteforce:kernel=K`) is cached; the 2-D one is cheap and its
            // sources are not in the cache's code identity.
            let a = match reference.strip_prefix("bruteforce:kernel=") {
                Some(kernel) => {
                    let k = cache::RefKey::new(
                        self.scene.content_hash(),
                        &rays.rays,
                        cache::Query::from_any_hit(rays.any_hit),
                        &cache::Reference::BruteForce(kernel.to_string()),
                    );
                    match cache.load(&k, rays.rays.len()) {
                        Some(a) => a,
                        None => {
                            let a = trace()?;
                            if let Err(e) = cache.store(&k, &a) {
                                eprintln!("cache: entry for {reference} not stored: {e:#}");
                            }
                            a
                        }
                    }
                }
                None => trace()?,
            };
            self.brute.push((key.clone(), a));
        }
        let theirs = &self
            .brute
            .iter()
            .find(|(k, _)| *k == key)
            .expect("traced above")
            .1;
        let same: Vec<bool> = match (ours, theirs) {
            (Answers::Closest(o), Answers::Closest(t)) => o
                .iter()
                .zip(t)
                .map(|(a, b)| accel_core::crosscheck::identical(a, b))
                .collect(),
            (Answers::Any(o), Answers::Any(t)) => o.iter().zip(t).map(|(a, b)| a == b).collect(),
            _ => bail!("{reference}: answers of another query kind"),
        };
        Ok(schema::BitExact {
            reference: reference.to_string(),
            rays: same.len() as u64,
            differing: same.iter().filter(|s| !**s).count() as u64,
            first: same.iter().position(|s| !*s),
        })
    }

    /// Whether this scene gets heatmaps (asked for, a 3-D scene, a size).
    fn wants_heatmap(&self, plan: &Plan) -> bool {
        plan.scenes[self.index].heatmap && plan.heatmap_size > 0 && self.scene.dims() == 3
    }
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

/// Why a structure was not built: a message, and the budget figure when a budget refused it.
type NotBuilt = (String, Option<BudgetSkip>);

/// Build `spec` on `scene`, time it (single thread) and check its invariants. `Ok(Err(..))` when
/// the spec does not apply to the scene or its own memory budget refused the build.
fn build_one(
    spec: &AccelSpec,
    scene: &Arc<Scene>,
) -> Result<std::result::Result<BuiltAccel, NotBuilt>> {
    let t = Instant::now();
    let built = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        crate::specs::build(spec, scene.clone())
    }));
    let built = match built {
        Ok(b) => b,
        Err(p) => {
            return Ok(Err((
                format!(
                    "{} failed: panicked while building: {}",
                    spec.name,
                    crate::validate::panic_message(&*p)
                ),
                None,
            )))
        }
    };
    let acc = match built {
        Ok(acc) => acc,
        Err(accel_core::SpecError::Build {
            error: accel_core::BuildError::NotApplicable(why),
            ..
        }) => return Ok(Err((format!("{} skipped: {why}", spec.name), None))),
        Err(accel_core::SpecError::Build {
            error:
                e @ accel_core::BuildError::OverBudget {
                    needed_mib,
                    limit_mib,
                    ..
                },
            ..
        }) => {
            let skip = BudgetSkip {
                budget: "bytes".into(),
                figure: needed_mib * 1048576.0,
                limit: limit_mib as f64 * 1048576.0,
                predicted: true,
            };
            return Ok(Err((format!("{} skipped: {e}", spec.name), Some(skip))));
        }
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

/// The records of one structure unit.
struct UnitOut {
    records: Vec<Record>,
    heatmap: Option<Heatmap>,
}

/// Run one structure unit: its budgets, build, and a record per ray kind and count.
fn accel_unit(
    ctx: &mut SceneCtx,
    plan: &Plan,
    unit: &Unit,
    dev: &Shared,
    bar: &ProgressBar,
) -> Result<UnitOut> {
    let spec_text = &unit.member;
    let spec: AccelSpec = spec_text.parse()?;
    let budget = plan.budgets.of(&spec.name).clone();
    let scene = ctx.scene.clone();
    let tris = scene.num_triangles();
    // The build, or why there is none (with the build record when a budget refused it after).
    let mut first: Option<BuiltAccel> = None;
    let mut refused: Option<(String, Option<BudgetSkip>, Option<BuildRecord>)> = None;
    let mut lazy = false;
    match budget.tris {
        Some(limit) if tris > limit => {
            refused = Some((
                format!(
                    "{} skipped: {tris} triangles > its budget tris={limit}",
                    spec.name
                ),
                Some(BudgetSkip {
                    budget: "tris".into(),
                    figure: tris as f64,
                    limit: limit as f64,
                    predicted: false,
                }),
                None,
            ))
        }
        _ => match build_one(&spec, &scene)? {
            Err((why, skip)) => refused = Some((why, skip, None)),
            Ok(b) => {
                let over = if b.build.seconds > budget.build_s {
                    Some(("build_s", b.build.seconds, budget.build_s, "s of build"))
                } else if b.build.stats.bytes > budget.bytes {
                    Some((
                        "bytes",
                        b.build.stats.bytes as f64,
                        budget.bytes as f64,
                        "bytes",
                    ))
                } else {
                    None
                };
                match over {
                    Some((key, figure, limit, unit_name)) => {
                        refused = Some((
                            format!(
                                "{} skipped: {figure:.6} {unit_name} > its budget {key}={limit}",
                                spec.name
                            ),
                            Some(BudgetSkip {
                                budget: key.into(),
                                figure,
                                limit,
                                predicted: false,
                            }),
                            Some(b.build.clone()),
                        ))
                    }
                    None => {
                        lazy = b.after_build.is_some();
                        first = Some(b);
                    }
                }
            }
        },
    }
    let mut records = Vec::new();
    let entry = &plan.scenes[ctx.index];
    // The eager build, shared by every record; a lazily built structure gets a fresh build per
    // record so that no ray set finds the tree grown by another (the first build serves the first).
    let eager = if lazy { None } else { first.take() };
    let mut lazy_first = if lazy { first.take() } else { None };
    for kind_name in &entry.rays {
        let kind: RayKind = kind_name.parse()?;
        // Seconds per ray of the cold pass (lazy structures; 0 otherwise) and of a warm pass,
        // and the count they were measured at, for --trace-budget.
        let mut last: Option<(f64, f64, usize)> = None;
        for &count in &plan.counts {
            let si = ctx.set(plan, kind, count)?;
            let n = ctx.sets[si].rays.rays.len();
            let mut rec = Record {
                unit: unit.index,
                scene: SceneInfo::of(&scene),
                rays: RaysRecord {
                    kind: kind.name().to_string(),
                    count: n,
                    seed: plan.seed,
                },
                accel: AccelRecord {
                    name: spec.name.clone(),
                    spec: spec_text.clone(),
                    params: serde_json::Value::Null,
                    exact_contract: true,
                    caveat: None,
                },
                skipped: None,
                failure: None,
                budget: None,
                build: None,
                trace: None,
                counters: None,
                agreement: Vec::new(),
                errors: None,
                bit_exact: None,
                lazy: None,
                total_seconds_cold: None,
            };
            if let Some((why, skip, build)) = &refused {
                rec.skipped = Some(why.clone());
                if why.contains(" failed: panicked ") {
                    rec.failure = Some(why.clone());
                }
                rec.budget = skip.clone();
                rec.build = build.clone();
                records.push(rec);
                bar.inc(1);
                continue;
            }
            // Passes over the rays a record makes: the cold pass (lazy structures), then
            // warm-ups, the repeats single- and all-threads, counters and answers at the warm
            // pass's speed. The cold pass's per-ray cost is taken as measured at the smaller
            // count, an upper bound for a lazy build whose work is shared by more rays.
            if let (Some(budget), Some((cold, warm, at))) = (plan.trace_budget, last) {
                let warm_passes = 2.0 * plan.repeats as f64 + 4.0;
                let predicted = (cold + warm * warm_passes) * count as f64;
                if predicted > budget {
                    rec.skipped = Some(format!(
                        "{} skipped: its passes over {count} rays would take about \
                         {predicted:.0} s (measured {:.2} us per ray warm, {:.2} cold, at {at} \
                         rays), above --trace-budget {budget} s",
                        spec.name,
                        warm * 1e6,
                        cold * 1e6
                    ));
                    rec.budget = Some(BudgetSkip {
                        budget: "trace_s".into(),
                        figure: predicted,
                        limit: budget,
                        predicted: true,
                    });
                    records.push(rec);
                    bar.inc(1);
                    continue;
                }
            }
            let own;
            let b: &BuiltAccel = match &eager {
                Some(b) => b,
                None => {
                    own = match lazy_first.take() {
                        Some(b) => b,
                        None => build_one(&spec, &scene)?.map_err(|(why, _)| {
                            anyhow::anyhow!("{spec_text}: rebuild refused: {why}")
                        })?,
                    };
                    &own
                }
            };
            ctx.refs(plan, si, dev)?;
            let set = &ctx.sets[si];
            rec.accel.caveat = b.acc.caveat();
            let measured = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                measure(
                    b.acc.as_ref(),
                    b.build.seconds,
                    b.after_build,
                    &ctx.fast,
                    &set.rays,
                    plan.repeats,
                    &format!("{} (check)", spec.name),
                )
            }));
            let m = match measured {
                Ok(m) => m?,
                Err(p) => {
                    let why = format!(
                        "{} failed: panicked while tracing: {}",
                        spec.name,
                        crate::validate::panic_message(&*p)
                    );
                    eprintln!("{spec_text} on {}: {why}", scene.name());
                    rec.accel.params = b.acc.params();
                    rec.accel.exact_contract = b.acc.exact_contract();
                    rec.build = Some(b.build.clone());
                    rec.skipped = Some(why.clone());
                    rec.failure = Some(why);
                    records.push(rec);
                    bar.inc(1);
                    continue;
                }
            };
            let nf = n.max(1) as f64;
            let cold = m.lazy.as_ref().map_or(0.0, |l| l.cold_seconds);
            last = Some((cold / nf, m.trace.median_seconds / nf, n));
            rec.accel.params = b.acc.params();
            rec.accel.exact_contract = b.acc.exact_contract();
            rec.build = Some(b.build.clone());
            let refs = set.refs.as_ref().expect("traced above");
            rec.agreement = refs
                .iter()
                .map(|(name, theirs)| {
                    compare(name, &scene, &set.rays, &m.answers, theirs, &ctx.tol)
                })
                .collect();
            rec.errors = refs
                .iter()
                .find(|(name, _)| *name == "exact")
                .map(|(_, e)| errors(&scene, &set.rays, &m.answers, e));
            if let Some(r) = ctx.bit_reference(plan, &spec) {
                rec.bit_exact = Some(ctx.bit_exact(si, &r, &m.answers, &dev.cache)?);
            }
            rec.trace = Some(m.trace);
            rec.counters = Some(m.counters);
            rec.lazy = m.lazy;
            rec.total_seconds_cold = Some(m.total_seconds_cold);
            records.push(rec);
            bar.inc(1);
        }
    }
    let heatmap = if refused.is_none() && ctx.wants_heatmap(plan) {
        let b = match eager {
            Some(b) => b,
            None => build_one(&spec, &scene)?
                .map_err(|(why, _)| anyhow::anyhow!("{spec_text}: rebuild refused: {why}"))?,
        };
        let rays = ctx.heat_rays(plan)?;
        // A structure that panics on these rays has its failure in its records already.
        let c = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            counted(b.acc.as_ref(), rays)
        }));
        c.ok().map(|c| Heatmap {
            unit: unit.index,
            scene: scene.name().to_string(),
            spec: spec_text.clone(),
            width: plan.heatmap_size,
            height: plan.heatmap_size,
            nodes: c.iter().map(|c| c.nodes).collect(),
            leaves: c.iter().map(|c| c.leaves).collect(),
            prims: c.iter().map(|c| c.prims).collect(),
            cells: c.iter().map(|c| c.cells).collect(),
        })
    } else {
        None
    };
    Ok(UnitOut { records, heatmap })
}

/// Run one Embree unit: build on a one-thread and an all-threads device, then per ray set
/// single-ray, packet and all-threads timings, and the agreement with exact.
fn embree_unit(
    ctx: &mut SceneCtx,
    plan: &Plan,
    unit: &Unit,
    dev: &Shared,
    bar: &ProgressBar,
) -> Result<(Vec<EmbreeRecord>, Option<ShadedImage>)> {
    let (quality_name, robust) = plan::embree_mode(&unit.member, &plan.quality)?;
    let quality = parse_quality(&quality_name)?;
    let scene = ctx.scene.clone();
    let (one, all) = if plan::is_embree3(&unit.member) {
        dev.embree3
            .clone()
            .with_context(|| format!("Embree mode {} needs Debian's Embree 3", unit.member))?
    } else {
        (
            AnyDevice::V4(dev.one.clone()),
            AnyDevice::V4(dev.all.clone()),
        )
    };
    // A fresh one-thread device per unit: Embree's memory monitor counts what the device's
    // allocator takes, which depends on what the device built before; a fresh device makes the
    // bytes a function of the scene and mode alone, the same in every shard.
    let fresh = one.with_threads(1)?;
    let t = Instant::now();
    let es = fresh.build(&scene, quality, robust)?;
    let build = BuildRecord {
        seconds: t.elapsed().as_secs_f64(),
        stats: es.as_dyn().stats(),
    };
    let t = Instant::now();
    drop(std::hint::black_box(all.build(&scene, quality, robust)?));
    let build_all = t.elapsed().as_secs_f64();
    let es_dyn = es.as_dyn();
    let mut out = Vec::new();
    for kind_name in &plan.scenes[ctx.index].rays {
        let kind: RayKind = kind_name.parse()?;
        for &count in &plan.counts {
            let si = ctx.set(plan, kind, count)?;
            let rays = &ctx.sets[si].rays;
            let n = rays.rays.len();
            let single = time_stats(plan.repeats, || {
                std::hint::black_box(run_once(es_dyn, rays));
            });
            let mut packet_err = None;
            let packet8 = time_stats(plan.repeats, || {
                let r = if rays.any_hit {
                    let mut o = vec![false; n];
                    es.occluded_packets(&rays.rays, 8, &mut o)
                } else {
                    let mut o = vec![None; n];
                    es.intersect_packets(&rays.rays, 8, &mut o)
                };
                if let Err(e) = r {
                    packet_err = Some(e);
                }
            });
            if let Some(e) = packet_err {
                bail!("Embree packets on {}: {e}", scene.name());
            }
            let all_t = time_stats(plan.repeats, || {
                std::hint::black_box(run_par(es_dyn, rays));
            });
            let (agreement, errs) = match &ctx.exact {
                Some(x) => {
                    let exact = answers(x, rays, "exact");
                    let ours = answers(es_dyn, rays, &unit.member);
                    (
                        vec![compare("exact", &scene, rays, &ours, &exact, &ctx.tol)],
                        Some(errors(&scene, rays, &ours, &exact)),
                    )
                }
                None => (Vec::new(), None),
            };
            out.push(EmbreeRecord {
                unit: unit.index,
                scene: scene.name().to_string(),
                triangles: scene.num_triangles(),
                rays: kind.name().to_string(),
                count: n,
                mode: unit.member.clone(),
                quality: quality_name.clone(),
                robust,
                build: build.clone(),
                build_seconds_all_threads: build_all,
                build_threads: all.threads(),
                median_seconds: single.median_seconds,
                min_seconds: single.min_seconds,
                max_seconds: single.max_seconds,
                mrays_per_s: n as f64 / single.median_seconds / 1e6,
                packet8,
                all_threads: all_t,
                threads: rayon::current_num_threads() as u32,
                agreement,
                errors: errs,
            });
            bar.inc(1);
        }
    }
    let image = if unit.member == "embree-robust" && ctx.wants_heatmap(plan) {
        let rays = ctx.heat_rays(plan)?;
        let Answers::Closest(hits) = answers(es_dyn, rays, "image") else {
            unreachable!("primary rays are closest-hit queries")
        };
        let shade = hits
            .iter()
            .zip(&rays.rays)
            .map(|(h, r)| match h {
                None => 0,
                Some(h) => {
                    let [a, b, c] = scene.triangle(h.prim as usize);
                    let n = (b - a).cross(c - a).normalize_or_zero();
                    (40.0 + 215.0 * n.dot(r.dir).abs())
                        .round()
                        .clamp(1.0, 255.0) as u8
                }
            })
            .collect();
        Some(ShadedImage {
            unit: unit.index,
            scene: scene.name().to_string(),
            width: plan.heatmap_size,
            height: plan.heatmap_size,
            shade,
        })
    } else {
        None
    };
    Ok((out, image))
}

/// Read a results file of this schema version.
pub fn read_run_file(path: &Path) -> Result<RunFile> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading results file {}", path.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    let version = v["schema_version"].as_u64();
    if version != Some(results::SCHEMA_VERSION as u64) {
        bail!(
            "{}: schema version {} is not {} (this binary's); re-run it with this binary",
            path.display(),
            version.map_or("missing".to_string(), |v| v.to_string()),
            results::SCHEMA_VERSION
        );
    }
    if v["kind"] != "run" {
        bail!(
            "{}: a {} file, not a run's results",
            path.display(),
            v["kind"]
        );
    }
    serde_json::from_value(v)
        .with_context(|| format!("{}: not a results file of `run`", path.display()))
}

/// Run the matrix (or one shard of it).
pub fn main(dir: &Path, a: RunArgs) -> Result<ExitCode> {
    init_threads(a.device.threads)?;
    let plan = plan_of(dir, &a)?;
    let shard = a
        .shard
        .as_deref()
        .map(Shard::parse)
        .transpose()
        .map_err(anyhow::Error::msg)?;
    let units = plan.units();
    let config = serde_json::to_value(&plan)?;
    let dev = Shared {
        one: Arc::new(EmbreeDevice::new(&EmbreeConfig {
            isa: plan.isa.clone(),
            threads: 1,
            quality: parse_quality(&plan.quality)?,
            robust: false,
        })?),
        all: Arc::new(EmbreeDevice::new(&EmbreeConfig {
            isa: plan.isa.clone(),
            threads: rayon::current_num_threads() as u32,
            quality: parse_quality(&plan.quality)?,
            robust: false,
        })?),
        embree3: if plan.embree_modes.iter().any(|m| plan::is_embree3(m)) {
            let cfg = |threads| EmbreeConfig {
                isa: plan.isa.clone(),
                threads,
                quality: parse_quality(&plan.quality).unwrap_or_default(),
                robust: false,
            };
            Some((
                AnyDevice::V3(Arc::new(Embree3Device::new(&cfg(1))?)),
                AnyDevice::V3(Arc::new(Embree3Device::new(&cfg(
                    rayon::current_num_threads() as u32,
                ))?)),
            ))
        } else {
            None
        },
        cache: if a.no_cache {
            RefCache::disabled()
        } else {
            RefCache::new(&a.cache)
        },
    };
    let fresh = RunFile {
        schema_version: results::SCHEMA_VERSION,
        kind: "run".into(),
        complete: false,
        suite: plan.suite.clone(),
        shard,
        machine: results::Machine::current(),
        embree: results::EmbreeInfo {
            version: dev.one.version_string(),
            isa: dev.one.isa().to_string(),
            threads: 1,
            quality: plan.quality.clone(),
        },
        embree3: dev.embree3.as_ref().map(|(one, _)| one.info(&plan.quality)),
        config,
        matrix: units.clone(),
        done_units: Vec::new(),
        records: Vec::new(),
        embree_records: Vec::new(),
        heatmaps: Vec::new(),
        images: Vec::new(),
        scaling: Vec::new(),
        merged_from: Vec::new(),
    };
    let mut file = if a.resume && a.out.exists() {
        let old = read_run_file(&a.out).context("--resume")?;
        merge::check_resumable(&old, &fresh, &a.out)?;
        eprintln!(
            "resuming {}: {} of {} units done",
            a.out.display(),
            old.done_units.len(),
            units
                .iter()
                .filter(|u| shard.is_none_or(|s| s.holds(u.index)))
                .count()
        );
        old
    } else {
        if a.resume {
            eprintln!(
                "--resume: {} does not exist; starting afresh",
                a.out.display()
            );
        }
        fresh
    };
    let todo: Vec<&Unit> = units
        .iter()
        .filter(|u| shard.is_none_or(|s| s.holds(u.index)) && !file.done_units.contains(&u.index))
        .collect();
    let per_unit = |u: &Unit| (plan.scenes[u.scene_index].rays.len() * plan.counts.len()) as u64;
    let bar = ProgressBar::new(todo.iter().map(|u| per_unit(u)).sum());
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix:>10} [{bar:30}] {pos}/{len} records ({elapsed}, eta {eta}) {msg}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix(match shard {
        Some(s) => format!("run {s}"),
        None => "run".into(),
    });
    let mut ctx: Option<SceneCtx> = None;
    // Test hook for --resume: abort the process after this many units are written.
    let abort_after: Option<usize> = std::env::var("ACCEL_BENCH_ABORT_AFTER_UNITS")
        .ok()
        .and_then(|v| v.parse().ok());
    let mut written = 0usize;
    for unit in todo {
        if ctx.as_ref().is_none_or(|c| c.index != unit.scene_index) {
            drop(ctx.take()); // free the previous scene first
            ctx = Some(SceneCtx::load(dir, &plan, unit.scene_index, &dev)?);
        }
        let c = ctx.as_mut().expect("loaded above");
        bar.set_message(format!("{} / {}", c.scene.name(), unit.member));
        if unit.embree {
            let (recs, image) = embree_unit(c, &plan, unit, &dev, &bar)?;
            file.embree_records.extend(recs);
            file.images.extend(image);
        } else {
            let out = accel_unit(c, &plan, unit, &dev, &bar)?;
            file.records.extend(out.records);
            file.heatmaps.extend(out.heatmap);
        }
        file.done_units.push(unit.index);
        derive::normalise(&mut file, &plan);
        results::write_json_atomic(&a.out, &file)?;
        written += 1;
        if abort_after == Some(written) {
            // Test hook: die like a killed process (no unwinding, nothing flushed but the file).
            eprintln!("ACCEL_BENCH_ABORT_AFTER_UNITS={written}: aborting");
            std::process::abort();
        }
    }
    file.complete = true;
    derive::normalise(&mut file, &plan);
    results::write_json_atomic(&a.out, &file)?;
    bar.finish_and_clear();
    print_summary(&file);
    match dev.cache.dir() {
        Some(d) => eprintln!("{} ({})", dev.cache.stats(), d.display()),
        None => eprintln!("reference cache off (--no-cache)"),
    }
    eprintln!("wrote {}", a.out.display());
    Ok(ExitCode::SUCCESS)
}

fn print_summary(r: &RunFile) {
    println!(
        "{:<18} {:<8} {:>8} {:<34} {:>9} {:>7} {:>10} {:>12} {:>7} {:>10} {:>12}",
        "scene",
        "rays",
        "count",
        "structure",
        "build s",
        "B/tri",
        "Mrays/s",
        "time/embree",
        "spread",
        "all-thr.",
        "agree+tie%"
    );
    let mut caveats: Vec<(String, String)> = Vec::new();
    for rec in &r.records {
        let label = if crate::specs::is_peer(&rec.accel.name) {
            format!("{} (peer)", rec.accel.spec)
        } else {
            rec.accel.spec.clone()
        };
        if let Some(c) = &rec.accel.caveat {
            if !caveats.iter().any(|(s, _)| *s == rec.accel.spec) {
                caveats.push((rec.accel.spec.clone(), c.clone()));
            }
        }
        match (&rec.build, &rec.trace) {
            (Some(b), Some(t)) => {
                let worst = rec
                    .agreement
                    .iter()
                    .map(|c| c.verdicts.agree_or_tie_fraction())
                    .fold(1.0, f64::min);
                println!(
                    "{:<18} {:<8} {:>8} {:<34} {:>9.3} {:>7.1} {:>10.3} {:>12.2} {:>6.0}% {:>10.2} {:>12.4}",
                    rec.scene.name,
                    rec.rays.kind,
                    rec.rays.count,
                    label,
                    b.seconds,
                    b.stats.bytes as f64 / rec.scene.triangles.max(1) as f64,
                    t.mrays_per_s,
                    t.time_ratio_to_embree,
                    100.0 * t.noise(),
                    t.all_threads.time_ratio_to_embree,
                    100.0 * worst
                );
            }
            _ => println!(
                "{:<18} {:<8} {:>8} {:<34} {}",
                rec.scene.name,
                rec.rays.kind,
                rec.rays.count,
                label,
                rec.skipped.as_deref().unwrap_or("skipped")
            ),
        }
    }
    if r.records
        .iter()
        .any(|rec| crate::specs::is_peer(&rec.accel.name))
    {
        println!("(peer): a third-party crate, exact contract off: compared with Embree and exact by tolerance, never bit for bit");
    }
    for (spec, c) in caveats {
        println!("caveat ({spec}): {c}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        run: RunArgs,
    }

    #[test]
    fn results_file_round_trips_through_serde_and_matches_the_documented_version() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("r.json");
        let scenes = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../bench-scenes");
        let cli = Cli::parse_from([
            "run",
            "--suite",
            "ci",
            "--scene",
            "bunny_lowres",
            "--accel",
            "kdtree",
            "ray5d",
            "--rays",
            "primary",
            "shadow",
            "--count",
            "64",
            "--repeats",
            "1",
            "--heatmap-size",
            "4",
            "--budget",
            "ray5d:bytes=1K",
            "--out",
            out.to_str().unwrap(),
        ]);
        main(&scenes, cli.run).unwrap();
        let text = std::fs::read_to_string(&out).unwrap();
        let written: serde_json::Value = serde_json::from_str(&text).unwrap();
        let typed = read_run_file(&out).unwrap();
        // Every field written is read back, bit for bit (floats included).
        assert_eq!(serde_json::to_value(&typed).unwrap(), written);
        assert_eq!(typed.schema_version, results::SCHEMA_VERSION);
        // Every kind of entry is there: a measured record, a budget skip, Embree rows, a heatmap
        // and a shaded image.
        assert!(typed.records.iter().any(|r| r.trace.is_some()));
        assert!(typed.records.iter().any(|r| r.budget.is_some()));
        assert_eq!(typed.embree_records.len(), 4 * 2);
        assert_eq!(typed.heatmaps.len(), 1);
        assert_eq!(typed.images.len(), 1);
        assert_eq!(typed.images[0].shade.len(), 16);
        // docs/run-and-report.md documents this schema version.
        let page = std::fs::read_to_string(
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/run-and-report.md"),
        )
        .unwrap();
        let doc = format!("`schema_version` {}", results::SCHEMA_VERSION);
        assert!(
            page.contains(&doc),
            "docs/run-and-report.md does not say {doc}"
        );
    }
}
