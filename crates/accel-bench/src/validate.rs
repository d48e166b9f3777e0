//! `accel-bench validate`: one structure, one ray set, compared ray by ray with Embree (4, and
//! Debian's Embree 3 with `--reference`), on one ISA or several (`--isa a,b,c`: then also each
//! ISA's answers against the others').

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
        if accel_core::spec::find_structure(name).is_err() {
            continue;
        }
        match accel_core::spec::build_spec(&spec, scene.clone()) {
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

#[derive(Serialize)]
struct RaysInfo {
    kind: String,
    count: usize,
    seed: u64,
    query: &'static str,
    generator: String,
}

#[derive(Serialize)]
struct ValidateReport {
    schema_version: u32,
    kind: &'static str,
    machine: results::Machine,
    scene: SceneInfo,
    rays: RaysInfo,
    accel: String,
    accel_spec: String,
    accel_params: serde_json::Value,
    /// Whether the structure promises brute force's answers bit for bit (`false` for
    /// `kdtree:exact=false`, built to measure the price of exactness).
    exact_contract: bool,
    tolerance: Tolerance,
    /// The first Embree device (Embree 4 at the first ISA when Embree 4 is a reference).
    embree: results::EmbreeInfo,
    /// Every Embree device traced (version and ISA each), in the order of `comparisons`.
    embree_devices: Vec<results::EmbreeInfo>,
    comparisons: Vec<Comparison>,
    /// With several ISAs: each Embree mode's answers on one ISA against another's.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    cross_isa: Vec<references::AnswerPair>,
    /// With both Embrees: Embree 4's answers against Embree 3's, same mode and ISA.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    cross_version: Vec<references::AnswerPair>,
    /// With `--exact`: the error figures of the structure and of each Embree mode against exact.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    errors_vs_exact: Vec<ExactErrors>,
    /// For a lazily built structure (`ray5d`), the work done by the end of the comparison passes.
    lazy: Option<accel_core::LazyStats>,
}

/// One tracer's error figures against the exact reference.
#[derive(Serialize, Clone)]
pub struct ExactErrors {
    /// The tracer: a structure spec, `embree` or `embree-robust`.
    pub tracer: String,
    /// Its figures.
    pub figures: ErrorFigures,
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
    accel_core::spec::find_structure(&spec.name)?;
    let quality = parse_quality(&a.device.quality)?;
    let choice = references::parse_reference(&a.reference)?;
    let isas = references::parse_isas(&a.device.isa)?;
    let lib3 = references::embree3_library(&choice)?;
    if !choice.embree4 && lib3.is_none() {
        bail!(
            "no Embree reference left to compare with (--reference {})",
            a.reference
        );
    }
    let (scene, ray_cfg) = load_scene(dir, &a.scene)?;
    let tol = tolerance(&scene, a.tol_rel, a.tol_abs)?;
    eprintln!(
        "scene {} ({} triangles)",
        scene.name(),
        scene.num_triangles()
    );

    let t0 = Instant::now();
    let accel = accel_core::spec::build_spec(&spec, scene.clone())?;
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

    let devices = references::devices(&choice, lib3.as_ref(), &isas, quality)?;
    let several = isas.len() > 1;
    let ours = trace::answers(accel.as_ref(), &rays, &a.accel);
    // (name, mode, isa, answers) per device and mode.
    let mut traced: Vec<(String, String, String, trace::Answers)> = Vec::new();
    for dev in &devices {
        let info = dev.info(&a.device.quality);
        for robust in [false, true] {
            let es = dev.build(&scene, quality, robust)?;
            let mode = references::reference_name(dev.family(), robust, &info.isa, false);
            let name = references::reference_name(dev.family(), robust, &info.isa, several);
            let ans = trace::answers(es.as_dyn(), &rays, &name);
            traced.push((name, mode, info.isa.clone(), ans));
        }
    }
    let mut cross_isa = Vec::new();
    for (i, (_, mode_a, isa_a, ans_a)) in traced.iter().enumerate() {
        for (_, mode_b, isa_b, ans_b) in &traced[i + 1..] {
            if mode_a == mode_b && isa_a != isa_b {
                cross_isa.push(references::pair(
                    (mode_a, isa_a, ans_a),
                    (mode_b, isa_b, ans_b),
                    &scene,
                    &rays,
                    &tol,
                ));
            }
        }
    }
    // Embree 4 against Embree 3, mode by mode on each ISA.
    let mut cross_version = Vec::new();
    for (i, (_, mode_a, isa_a, ans_a)) in traced.iter().enumerate() {
        for (_, mode_b, isa_b, ans_b) in &traced[i + 1..] {
            if isa_a == isa_b
                && mode_b.replacen("embree3", "embree", 1) == *mode_a
                && mode_a != mode_b
            {
                cross_version.push(references::pair(
                    (mode_a, isa_a, ans_a),
                    (mode_b, isa_b, ans_b),
                    &scene,
                    &rays,
                    &tol,
                ));
            }
        }
    }
    let mut refs: Vec<(String, trace::Answers)> = traced
        .into_iter()
        .map(|(name, _, _, ans)| (name, ans))
        .collect();
    let mut errors = Vec::new();
    if a.exact {
        let t0 = Instant::now();
        let ex = accel_core::exact::Exact::new(scene.clone());
        let exact = trace::answers(&ex, &rays, "exact");
        let (pairs, exact_calls) = ex.decisions();
        eprintln!(
            "exact reference in {:.3} s ({pairs} ray/triangle pairs, {exact_calls} decided by exact arithmetic)",
            t0.elapsed().as_secs_f64()
        );
        errors.push(ExactErrors {
            tracer: a.accel.clone(),
            figures: trace::errors(&scene, &rays, &ours, &exact),
        });
        for (name, theirs) in &refs {
            errors.push(ExactErrors {
                tracer: name.to_string(),
                figures: trace::errors(&scene, &rays, theirs, &exact),
            });
        }
        refs.push(("exact".to_string(), exact));
    }
    let comparisons: Vec<Comparison> = refs
        .iter()
        .map(|(name, theirs)| trace::compare(name, &scene, &rays, &ours, theirs, &tol))
        .collect();

    print_table(&a.accel, &scene, &rays, &comparisons);
    if !cross_isa.is_empty() {
        println!();
        print_pairs("Embree's own answers across ISAs", &cross_isa);
    }
    if !cross_version.is_empty() {
        println!();
        print_pairs(
            "Embree 4 against Embree 3 (same mode, same ISA)",
            &cross_version,
        );
    }
    let lazy = accel.lazy_stats();
    if let Some(l) = &lazy {
        let cap = accel.params()["max_bytes"]
            .as_u64()
            .map_or(String::new(), |c| format!(" of the cap max_bytes={c}"));
        println!(
            "lazily built while tracing: {} nodes made ({} of them by these rays, {:.3} s inside tracing), {} bytes{cap}, {} refused at the cap",
            l.nodes, l.made_in_trace, l.build_seconds_in_trace, l.bytes, l.refused_at_cap
        );
    }
    if !accel.exact_contract() {
        println!(
            "note: {} does not promise brute force's answers (exact contract off): disagreements are the measured price of dropping the conservative traversal",
            a.accel
        );
    }
    if !errors.is_empty() {
        println!();
        print_errors(&errors);
    }
    let report = ValidateReport {
        schema_version: results::SCHEMA_VERSION,
        kind: "validate",
        machine: results::Machine::current(),
        scene: SceneInfo::of(&scene),
        rays: RaysInfo {
            kind: kind.name().to_string(),
            count: rays.rays.len(),
            seed: a.seed,
            query: if rays.any_hit { "any" } else { "closest" },
            generator: gen_name,
        },
        accel: spec.name.clone(),
        accel_spec: a.accel.clone(),
        accel_params: accel.params(),
        exact_contract: accel.exact_contract(),
        tolerance: tol,
        embree: devices[0].info(&a.device.quality),
        embree_devices: devices.iter().map(|d| d.info(&a.device.quality)).collect(),
        comparisons,
        cross_isa,
        cross_version,
        errors_vs_exact: errors,
        lazy,
    };
    if let Some(p) = &a.json {
        results::write_json_atomic(p, &report)?;
        eprintln!("wrote {}", p.display());
    }
    if let Some(min) = a.min_agree {
        let worst = report
            .comparisons
            .iter()
            .map(|c| c.verdicts.agree_or_tie_fraction())
            .fold(1.0, f64::min);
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
    accel_core::spec::structures()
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

/// Print the error figures against the exact reference.
pub fn print_errors(rows: &[ExactErrors]) {
    println!(
        "{:<28} {:>10} {:>10} {:>10} {:>9} {:>10} {:>9} {:>9} {:>9} {:>8} {:>8}",
        "errors vs exact",
        "false_miss",
        "false_hit",
        "wrong_prim",
        "neighbour",
        "invalid",
        "t_outside",
        "self_hit",
        "ulp_mean",
        "ulp_p99",
        "ulp_max"
    );
    for r in rows {
        let f = &r.figures;
        let self_hit = if f.secondary_rays > 0 {
            f.self_hit.to_string()
        } else {
            "-".into()
        };
        println!(
            "{:<28} {:>10} {:>10} {:>10} {:>9} {:>10} {:>9} {:>9} {:>9.3} {:>8} {:>8}",
            r.tracer,
            f.false_miss,
            f.false_hit,
            f.wrong_prim,
            f.neighbour,
            f.invalid_hit,
            f.t_outside,
            self_hit,
            f.ulp_mean,
            f.ulp_p99,
            f.ulp_max
        );
    }
}
