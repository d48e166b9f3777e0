//! `accel-bench validate`: one structure, one ray set, compared ray by ray with Embree (4, and
//! Debian's Embree 3 with `--reference`), on one ISA or several (`--isa a,b,c`: then also each
//! ISA's answers against the others').

use crate::figure_table::{text_header, text_row, FigureColumn, Heading};
use crate::{references, results, trace};
use accel_core::exact::ErrorFigures;
use accel_core::rays::{RayConfig, RayKind, RaySet};
use accel_core::{AccelSpec, DynAccel, Scene};
use anyhow::{bail, Context, Result};
use clap::Args;
use oracle::compare::{Comparison, Tolerance};
use oracle::embree::Quality;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

/// The thread and Embree options shared by `validate`, `run` and `stress`.
#[derive(Args, Debug, Clone)]
pub struct DeviceArgs {
    /// Threads for tracing (default: all cores; timings are always single-threaded).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Embree ISA to pin (sse2, sse4.2, avx, avx2, avx512); `validate` takes a comma-separated
    /// list (e.g. `sse4.2,avx2,avx512`) and compares the ISAs' answers too.
    #[arg(long, default_value = "avx2")]
    pub isa: String,
    /// Embree build quality.
    #[arg(long, default_value = "high", value_parser = ["low", "medium", "high"])]
    pub quality: String,
}

/// Arguments of `validate`.
#[derive(Args, Debug)]
pub struct ValidateArgs {
    /// Scene: a manifest name, a procedural spec (e.g. `sphere:tris=5000`) or a path to an OBJ file.
    #[arg(long)]
    pub scene: String,
    /// Structure spec `NAME[:key=value,...]` (see `accel-bench structures`).
    #[arg(long, default_value = "bruteforce")]
    pub accel: String,
    /// Ray set: primary, shadow (any-hit), diffuse or random.
    #[arg(long, default_value = "diffuse")]
    pub rays: String,
    /// Number of rays.
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..=100_000_000))]
    pub count: u64,
    /// Seed of the ray set.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write the results as JSON to this file (atomically).
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Relative tolerance on t.
    #[arg(long, default_value_t = 1e-4)]
    pub tol_rel: f32,
    /// Absolute tolerance on t (default: 1e-6 × scene diagonal).
    #[arg(long)]
    pub tol_abs: Option<f32>,
    /// Threads and the Embree device.
    #[command(flatten)]
    pub device: DeviceArgs,
    /// Also trace with the exact reference: add a comparison `exact` and the error figures of the
    /// structure and of Embree (fast and robust) against it.
    #[arg(long)]
    pub exact: bool,
    /// Embree references: `embree` (Embree 4), `embree3` (Debian's Embree 3; an error when it is
    /// unavailable), `all` (every available one: an unavailable Embree 3 is skipped with a note),
    /// or a comma-separated list.
    #[arg(long, default_value = "embree")]
    pub reference: String,
    /// Exit with code 3 when the agree+tie fraction against any Embree reference is below this.
    #[arg(long, value_name = "FRACTION")]
    pub min_agree: Option<f64>,
}

/// `--isa` for the commands that pin one ISA (`run`, `stress`): a list is refused with a pointer
/// to `validate`, which compares several.
pub fn single_isa(isa: &str) -> Result<String> {
    if isa.contains(',') {
        bail!("--isa {isa:?}: this command pins one ISA; `validate --isa {isa}` compares several");
    }
    Ok(isa.to_string())
}

/// Parse an Embree build quality name.
pub fn parse_quality(s: &str) -> Result<Quality> {
    Ok(match s {
        "low" => Quality::Low,
        "medium" => Quality::Medium,
        "high" => Quality::High,
        other => bail!("unknown Embree build quality {other:?}; valid: low, medium, high"),
    })
}

/// Check a tolerance value given on the command line.
pub fn tolerance(scene: &Scene, rel: f32, abs: Option<f32>) -> Result<Tolerance> {
    let mut t = Tolerance::for_scene(scene);
    if !(rel.is_finite() && rel >= 0.0) {
        bail!("--tol-rel must be a finite number >= 0, got {rel}");
    }
    t.rel = rel;
    if let Some(a) = abs {
        if !(a.is_finite() && a >= 0.0) {
            bail!("--tol-abs must be a finite number >= 0, got {a}");
        }
        t.abs = a;
    }
    Ok(t)
}

/// Set the global rayon pool size once.
pub fn init_threads(threads: Option<usize>) -> Result<()> {
    if let Some(n) = threads {
        if n == 0 {
            bail!("--threads must be at least 1");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("configuring the thread pool")?;
    }
    Ok(())
}

/// Spec of the preferred ray-set generator structure.
pub const GENERATOR_SPEC: &str = "kdtree";

/// The structure used to find primary hit points when generating secondary rays: the default
/// kd-tree when it builds on this scene, otherwise brute force.
pub fn ray_generator(scene: &Arc<Scene>) -> Result<(String, Box<dyn DynAccel>)> {
    for name in [GENERATOR_SPEC, "bruteforce"] {
        let spec: AccelSpec = name.parse()?;
        if crate::specs::find(name).is_err() {
            continue;
        }
        match crate::specs::build(&spec, scene.clone()) {
            Ok(g) => return Ok((name.to_string(), g)),
            Err(e) if name != "bruteforce" => {
                eprintln!("note: ray generator {name} unavailable ({e}); using brute force")
            }
            Err(e) => return Err(e.into()),
        }
    }
    unreachable!("bruteforce is always registered")
}

/// Load a scene argument (with the manifest's camera, if any) with a clear error.
pub fn load_scene(dir: &Path, arg: &str) -> Result<(Arc<Scene>, RayConfig)> {
    let r = accel_core::catalog::resolve(arg, dir)?;
    Ok((
        Arc::new(r.scene),
        RayConfig {
            camera: r.camera,
            light: None,
        },
    ))
}

/// Scene identity as written into results files.
#[derive(Serialize, serde::Deserialize, Clone, Debug, PartialEq)]
pub struct SceneInfo {
    /// Name.
    pub name: String,
    /// Triangle count.
    pub triangles: usize,
    /// Content hash (hex).
    pub hash: String,
    /// 2 for an extruded 2-D segment scene (rays in the plane z = 0), 3 for a mesh.
    pub dims: u8,
}

impl SceneInfo {
    /// Describe `s`.
    pub fn of(s: &Scene) -> SceneInfo {
        SceneInfo {
            name: s.name().to_string(),
            triangles: s.num_triangles(),
            hash: format!("{:016x}", s.content_hash()),
            dims: s.dims(),
        }
    }
}

/// The ray set of a validation, as written into results files.
#[derive(Serialize, Clone, Debug)]
pub struct RaysInfo {
    /// Ray kind (`primary`, `shadow`, `diffuse`, `random`).
    pub kind: String,
    /// Rays traced.
    pub count: usize,
    /// Seed of the ray set.
    pub seed: u64,
    /// `closest` or `any`.
    pub query: &'static str,
    /// The structure that found the primary hits secondary rays start from.
    pub generator: String,
}

/// The results document of `validate` (`--json`), also what [`crate::api::validate`] returns.
#[derive(Serialize, Clone)]
pub struct ValidateReport {
    /// [`results::SCHEMA_VERSION`].
    pub schema_version: u32,
    /// `"validate"`.
    pub kind: &'static str,
    /// Machine.
    pub machine: results::Machine,
    /// Scene identity.
    pub scene: SceneInfo,
    /// Ray set.
    pub rays: RaysInfo,
    /// Structure name.
    pub accel: String,
    /// Structure spec as given.
    pub accel_spec: String,
    /// Structure parameters as it reports them.
    pub accel_params: serde_json::Value,
    /// Whether the structure promises brute force's answers bit for bit (`false` for
    /// `kdtree:exact=false`, built to measure the price of exactness, and for every peer).
    pub exact_contract: bool,
    /// The structure's stated limitation ([`accel_core::Accel::caveat`]), printed next to it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub caveat: Option<String>,
    /// Tolerance of the closest-hit comparisons.
    pub tolerance: Tolerance,
    /// The first Embree device (Embree 4 at the first ISA when Embree 4 is a reference).
    pub embree: results::EmbreeInfo,
    /// Every Embree device traced (version and ISA each), in the order of `comparisons`.
    pub embree_devices: Vec<results::EmbreeInfo>,
    /// One comparison per reference (each Embree device's fast and robust mode, optionally brute
    /// force and exact).
    pub comparisons: Vec<Comparison>,
    /// With several ISAs: each Embree mode's answers on one ISA against another's.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub cross_isa: Vec<references::AnswerPair>,
    /// With both Embrees: Embree 4's answers against Embree 3's, same mode and ISA.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub cross_version: Vec<references::AnswerPair>,
    /// With `--exact`: the error figures of the structure and of each Embree mode against exact.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub errors_vs_exact: Vec<ExactErrors>,
    /// For a lazily built structure (`ray5d`), the work done by the end of the comparison passes.
    pub lazy: Option<accel_core::LazyStats>,
    /// The structure panicked while tracing: the message (`comparisons` is then empty). A panic
    /// is a finding about the structure, recorded rather than ending the harness.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
}

/// One tracer's error figures against the exact reference.
#[derive(Serialize, Clone)]
pub struct ExactErrors {
    /// The tracer: a structure spec, `embree` or `embree-robust`.
    pub tracer: String,
    /// Its figures.
    pub figures: ErrorFigures,
}

/// What [`check`] compares a built structure with.
#[derive(Clone, Debug)]
pub struct CheckOptions {
    /// Relative tolerance on t.
    pub tol_rel: f32,
    /// Absolute tolerance on t (`None`: 1e-6 × scene diagonal).
    pub tol_abs: Option<f32>,
    /// Embree ISA to pin, or a comma-separated list (each ISA's answers compared with the others').
    pub isa: String,
    /// Embree build quality (`low`, `medium`, `high`).
    pub quality: String,
    /// Which Embrees to compare with: `embree` (Embree 4), `embree3` (Debian's Embree 3), `all`.
    pub reference: String,
    /// Also compare with brute force (watertight kernel), by the same tolerance rules.
    pub bruteforce: bool,
    /// Also trace with the exact reference (comparison `exact` and error figures).
    pub exact: bool,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            tol_rel: 1e-4,
            tol_abs: None,
            isa: "avx2".into(),
            quality: "high".into(),
            reference: "embree".into(),
            bruteforce: false,
            exact: false,
        }
    }
}

/// The text of a caught panic payload.
pub fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    peers::panic_text(p)
}

/// Trace `rays` with `accel` and compare ray by ray with Embree (fast and robust) and, as asked,
/// brute force and the exact reference: the verdict table, ULP figures and the results document
/// of `validate`. A panic of `accel` while tracing is caught and recorded in `failure`.
pub fn check(
    accel: &dyn DynAccel,
    accel_spec: &str,
    scene: &Arc<Scene>,
    rays: &RaySet,
    generator: &str,
    opts: &CheckOptions,
) -> Result<ValidateReport> {
    let quality = parse_quality(&opts.quality)?;
    let tol = tolerance(scene, opts.tol_rel, opts.tol_abs)?;
    let choice = references::parse_reference(&opts.reference)?;
    let isas = references::parse_isas(&opts.isa)?;
    let lib3 = references::embree3_library(&choice)?;
    let devices = references::devices(&choice, lib3.as_ref(), &isas, quality)?;
    if devices.is_empty() {
        bail!(
            "no Embree reference left to compare with (--reference {})",
            opts.reference
        );
    }
    let several = isas.len() > 1;
    let name = accel_spec
        .split(':')
        .next()
        .unwrap_or(accel_spec)
        .trim()
        .to_string();
    let mut report = ValidateReport {
        schema_version: results::SCHEMA_VERSION,
        kind: "validate",
        machine: results::Machine::current(),
        scene: SceneInfo::of(scene),
        rays: RaysInfo {
            kind: rays.kind.name().to_string(),
            count: rays.rays.len(),
            seed: rays.seed,
            query: if rays.any_hit { "any" } else { "closest" },
            generator: generator.to_string(),
        },
        accel: name,
        accel_spec: accel_spec.to_string(),
        accel_params: accel.params(),
        exact_contract: accel.exact_contract(),
        caveat: accel.caveat(),
        tolerance: tol,
        embree: devices[0].info(&opts.quality),
        embree_devices: devices.iter().map(|d| d.info(&opts.quality)).collect(),
        comparisons: Vec::new(),
        cross_isa: Vec::new(),
        cross_version: Vec::new(),
        errors_vs_exact: Vec::new(),
        lazy: None,
        failure: None,
    };
    let ours = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        trace::answers(accel, rays, accel_spec)
    })) {
        Ok(a) => a,
        Err(p) => {
            report.failure = Some(format!("panicked while tracing: {}", panic_message(&*p)));
            return Ok(report);
        }
    };
    // (name, mode, isa, answers) per device and mode.
    let mut traced: Vec<(String, String, String, trace::Answers)> = Vec::new();
    for dev in &devices {
        let info = dev.info(&opts.quality);
        for robust in [false, true] {
            let es = dev.build(scene, quality, robust)?;
            let mode = references::reference_name(dev.family(), robust, &info.isa, false);
            let name = references::reference_name(dev.family(), robust, &info.isa, several);
            let ans = trace::answers(es.as_dyn(), rays, &name);
            traced.push((name, mode, info.isa.clone(), ans));
        }
    }
    for (i, (_, mode_a, isa_a, ans_a)) in traced.iter().enumerate() {
        for (_, mode_b, isa_b, ans_b) in &traced[i + 1..] {
            if mode_a == mode_b && isa_a != isa_b {
                report.cross_isa.push(references::pair(
                    (mode_a, isa_a, ans_a),
                    (mode_b, isa_b, ans_b),
                    scene,
                    rays,
                    &tol,
                ));
            }
        }
    }
    // Embree 4 against Embree 3, mode by mode on each ISA.
    for (i, (_, mode_a, isa_a, ans_a)) in traced.iter().enumerate() {
        for (_, mode_b, isa_b, ans_b) in &traced[i + 1..] {
            if isa_a == isa_b
                && mode_b.replacen("embree3", "embree", 1) == *mode_a
                && mode_a != mode_b
            {
                report.cross_version.push(references::pair(
                    (mode_a, isa_a, ans_a),
                    (mode_b, isa_b, ans_b),
                    scene,
                    rays,
                    &tol,
                ));
            }
        }
    }
    let mut refs: Vec<(String, trace::Answers)> = traced
        .into_iter()
        .map(|(name, _, _, ans)| (name, ans))
        .collect();
    if opts.bruteforce {
        let bf = crate::specs::build(&"bruteforce".parse()?, scene.clone())?;
        refs.push((
            "bruteforce".to_string(),
            trace::answers(bf.as_ref(), rays, "bruteforce"),
        ));
    }
    if opts.exact {
        let t0 = Instant::now();
        let ex = accel_core::exact::Exact::new(scene.clone());
        let exact = trace::answers(&ex, rays, "exact");
        let (pairs, exact_calls) = ex.decisions();
        eprintln!(
            "exact reference in {:.3} s ({pairs} ray/triangle pairs, {exact_calls} decided by exact arithmetic)",
            t0.elapsed().as_secs_f64()
        );
        report.errors_vs_exact.push(ExactErrors {
            tracer: accel_spec.to_string(),
            figures: trace::errors(scene, rays, &ours, &exact),
        });
        for (name, theirs) in &refs {
            report.errors_vs_exact.push(ExactErrors {
                tracer: name.to_string(),
                figures: trace::errors(scene, rays, theirs, &exact),
            });
        }
        refs.push(("exact".to_string(), exact));
    }
    report.comparisons = refs
        .iter()
        .map(|(name, theirs)| trace::compare(name, scene, rays, &ours, theirs, &tol))
        .collect();
    report.lazy = accel.lazy_stats();
    Ok(report)
}

impl ValidateReport {
    /// The smallest agree+tie fraction over the comparisons (1 when there are none).
    pub fn worst_agree_or_tie(&self) -> f64 {
        self.comparisons
            .iter()
            .map(|c| c.verdicts.agree_or_tie_fraction())
            .fold(1.0, f64::min)
    }

    /// The comparison with reference `name`, if made.
    pub fn comparison(&self, name: &str) -> Option<&Comparison> {
        self.comparisons.iter().find(|c| c.reference == name)
    }

    /// Print the verdict table, the notes (lazy work, exact contract, caveat, failure) and the
    /// error figures, as `accel-bench validate` does.
    pub fn print(&self, scene: &Scene, rays: &RaySet) {
        if let Some(f) = &self.failure {
            println!("{}: FAILED: {f}", self.accel_spec);
            return;
        }
        print_table(&self.accel_spec, scene, rays, &self.comparisons);
        if !self.cross_isa.is_empty() {
            println!();
            print_pairs("Embree's own answers across ISAs", &self.cross_isa);
        }
        if !self.cross_version.is_empty() {
            println!();
            print_pairs(
                "Embree 4 against Embree 3 (same mode, same ISA)",
                &self.cross_version,
            );
        }
        if let Some(l) = &self.lazy {
            let cap = self.accel_params["max_bytes"]
                .as_u64()
                .map_or(String::new(), |c| format!(" of the cap max_bytes={c}"));
            println!(
                "lazily built while tracing: {} nodes made ({} of them by these rays, {:.3} s inside tracing), {} bytes{cap}, {} refused at the cap",
                l.nodes, l.made_in_trace, l.build_seconds_in_trace, l.bytes, l.refused_at_cap
            );
        }
        if !self.exact_contract {
            if crate::specs::is_peer(&self.accel) {
                println!(
                    "note: {} is a peer (third-party crate, exact contract off): compared by tolerance, its own kernel and traversal",
                    self.accel_spec
                );
            } else {
                println!(
                    "note: {} does not promise brute force's answers (exact contract off): disagreements are the measured price of dropping the conservative traversal",
                    self.accel_spec
                );
            }
        }
        if let Some(c) = &self.caveat {
            println!("caveat ({}): {c}", self.accel_spec);
        }
        if !self.errors_vs_exact.is_empty() {
            println!();
            print_errors(&self.errors_vs_exact);
        }
    }
}

/// Run `validate`.
pub fn main(dir: &Path, a: ValidateArgs) -> Result<ExitCode> {
    init_threads(a.device.threads)?;
    let kind: RayKind = a.rays.parse()?;
    let spec: AccelSpec = a.accel.parse()?;
    if spec.name.starts_with("embree") {
        bail!(
            "{:?} is a reference, not a structure under test; valid structures: {}",
            spec.name,
            structure_names()
        );
    }
    crate::specs::find(&spec.name)?;
    parse_quality(&a.device.quality)?;
    // The reference list is parsed before the scene is loaded (a clear error first); `check`
    // resolves it and the ISA list (whose notes it prints once) into devices.
    references::parse_reference(&a.reference)?;
    let (scene, ray_cfg) = load_scene(dir, &a.scene)?;
    tolerance(&scene, a.tol_rel, a.tol_abs)?;
    eprintln!(
        "scene {} ({} triangles)",
        scene.name(),
        scene.num_triangles()
    );

    let t0 = Instant::now();
    let accel = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        crate::specs::build(&spec, scene.clone())
    })) {
        Ok(r) => r?,
        Err(p) => {
            println!(
                "{}: FAILED: panicked while building: {}",
                a.accel,
                panic_message(&*p)
            );
            return Ok(ExitCode::from(4));
        }
    };
    eprintln!("built {} in {:.3} s", a.accel, t0.elapsed().as_secs_f64());
    accel
        .validate()
        .map_err(|e| anyhow::anyhow!("{}: structure invalid after build: {e}", a.accel))?;

    // Secondary rays start at primary hits found by the default kd-tree (or brute force); when the
    // structure under test is exactly that default, reuse it instead of building it twice.
    let built_gen;
    let (gen_name, gen): (String, &dyn DynAccel) = if a.accel.trim() == GENERATOR_SPEC {
        (GENERATOR_SPEC.to_string(), accel.as_ref())
    } else {
        let (n, g) = ray_generator(&scene)?;
        built_gen = g;
        (n, built_gen.as_ref())
    };
    let rays =
        accel_core::rays::generate_with(kind, &scene, a.count as usize, a.seed, gen, &ray_cfg)?;
    let opts = CheckOptions {
        tol_rel: a.tol_rel,
        tol_abs: a.tol_abs,
        isa: a.device.isa.clone(),
        quality: a.device.quality.clone(),
        reference: a.reference.clone(),
        bruteforce: false,
        exact: a.exact,
    };
    let report = check(accel.as_ref(), &a.accel, &scene, &rays, &gen_name, &opts)?;
    report.print(&scene, &rays);
    if let Some(p) = &a.json {
        results::write_json_atomic(p, &report)?;
        eprintln!("wrote {}", p.display());
    }
    if report.failure.is_some() {
        return Ok(ExitCode::from(4));
    }
    if let Some(min) = a.min_agree {
        let worst = report.worst_agree_or_tie();
        if worst < min {
            eprintln!("agree+tie fraction {worst:.6} is below --min-agree {min}");
            return Ok(ExitCode::from(3));
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Print how often two tracers' answers differ (bit for bit, and beyond the tolerance).
pub fn print_pairs(title: &str, pairs: &[references::AnswerPair]) {
    println!("{title}");
    println!(
        "{:<22} {:<22} {:>9} {:>15} {:>10} {:>17} {:>8}",
        "answers", "against", "rays", "bitwise_differ", "bitwise", "beyond_tolerance", "max_ulp"
    );
    for p in pairs {
        println!(
            "{:<22} {:<22} {:>9} {:>15} {:>9.4}% {:>17} {:>8}",
            format!("{}@{}", p.a_mode, p.a_isa),
            format!("{}@{}", p.b_mode, p.b_isa),
            p.rays,
            p.bitwise_differ,
            100.0 * p.bitwise_differ as f64 / p.rays.max(1) as f64,
            p.beyond_tolerance,
            p.comparison.max_ulp
        );
    }
}

fn structure_names() -> String {
    crate::specs::structures()
        .iter()
        .map(|s| s.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Print the verdict table.
pub fn print_table(accel: &str, scene: &Scene, rays: &RaySet, cs: &[Comparison]) {
    println!(
        "{} on {} ({} tris), {} {} rays ({}-hit), seed {}",
        accel,
        scene.name(),
        scene.num_triangles(),
        rays.rays.len(),
        rays.kind.name(),
        if rays.any_hit { "any" } else { "closest" },
        rays.seed
    );
    let w = cs
        .iter()
        .map(|c| c.reference.len())
        .max()
        .unwrap_or(0)
        .max(14);
    println!(
        "{:<w$} {:>9} {:>7} {:>10} {:>10} {:>9} {:>8} {:>8} {:>10}",
        "reference",
        "agree",
        "tie",
        "t_mismatch",
        "false_miss",
        "false_hit",
        "max_ulp",
        "p99_ulp",
        "agree+tie"
    );
    for c in cs {
        let v = &c.verdicts;
        println!(
            "{:<w$} {:>9} {:>7} {:>10} {:>10} {:>9} {:>8} {:>8} {:>9.4}%",
            c.reference,
            v.agree,
            v.tie,
            v.t_mismatch,
            v.false_miss,
            v.false_hit,
            c.max_ulp,
            c.p99_ulp,
            100.0 * v.agree_or_tie_fraction()
        );
        if !c.tags.is_empty() {
            let t: Vec<String> = c.tags.iter().map(|(k, n)| format!("{k}={n}")).collect();
            println!("{:<w$} disagreements by tag: {}", "", t.join(", "));
        }
    }
}

/// The columns of `validate`'s table of error figures: header and width of each.
const EXACT_COLUMNS: &[Heading] = &[
    (FigureColumn::FalseMiss, "false_miss", 10),
    (FigureColumn::FalseHit, "false_hit", 10),
    (FigureColumn::WrongPrim, "wrong_prim", 10),
    (FigureColumn::Neighbour, "neighbour", 9),
    (FigureColumn::InvalidHit, "invalid", 10),
    (FigureColumn::TOutside, "t_outside", 9),
    (FigureColumn::SelfHit, "self_hit", 9),
    (FigureColumn::UlpMean, "ulp_mean", 9),
    (FigureColumn::UlpP99, "ulp_p99", 8),
    (FigureColumn::UlpMax, "ulp_max", 8),
];

/// Print the error figures against the exact reference.
pub fn print_errors(rows: &[ExactErrors]) {
    println!("{:<28}{}", "errors vs exact", text_header(EXACT_COLUMNS));
    for r in rows {
        println!(
            "{:<28}{}",
            r.tracer,
            text_row(EXACT_COLUMNS, &r.figures, "-")
        );
    }
}
