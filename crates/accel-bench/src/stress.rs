//! `accel-bench stress`: the numerical stress suite. Every case of [`accel_core::stress`] is
//! traced by every structure (each kernel) and by Embree (fast and robust); each answer set is
//! judged against the exact reference ([`accel_core::exact`]) and, for our structures, checked
//! bit for bit against brute force with the same kernel.

use crate::figure_table::{
    markdown_header, markdown_row, markdown_rule, text_header, text_row, FigureColumn, Heading,
};
use crate::results;
use crate::trace::Answers;
use crate::validate::{init_threads, parse_quality, DeviceArgs};
use accel_core::accel::{par_intersect, par_occluded};
use accel_core::exact::{ErrorFigures, Exact};
use accel_core::rays::QueryKind;
use accel_core::stress::{StressCase, DEFAULT_SUITE};
use accel_core::{AccelSpec, BuildError, DynAccel, KernelKind, Ray, SpecError};
use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use oracle::embree::{EmbreeConfig, EmbreeDevice, EmbreeScene};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

/// Arguments of `stress`.
#[derive(Args, Debug)]
pub struct StressArgs {
    /// Cases `NAME[:key=value,...]` (repeatable; default: the whole suite, see `--list`).
    #[arg(long = "case", num_args = 1.., value_name = "CASE")]
    pub cases: Vec<String>,
    /// Structure specs (default: every 3-D structure with kernel=mt and kernel=watertight, and
    /// the 2-D structures, which the 3-D cases skip as not applicable).
    #[arg(long, num_args = 1.., value_name = "SPEC")]
    pub accel: Vec<String>,
    /// Results file (written atomically after every case).
    #[arg(long, default_value = "reports/stress.json")]
    pub out: PathBuf,
    /// Seed of every generator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Leave Embree out (our structures and exact only).
    #[arg(long)]
    pub no_embree: bool,
    /// List the generators and their keys, then exit.
    #[arg(long)]
    pub list: bool,
    /// Threads and the Embree device.
    #[command(flatten)]
    pub device: DeviceArgs,
}

/// The default tracers: each structure with a `kernel` key once per kernel, the others as they are.
pub fn default_accels() -> Vec<String> {
    let mut out = Vec::new();
    for s in crate::specs::structures() {
        if s.keys.iter().any(|(k, _)| *k == "kernel") {
            out.extend(KernelKind::ALL.map(|k| format!("{}:kernel={}", s.name, k.name())));
        } else if s.name == "tinybvh" {
            // tinybvh's BVH8_CPU traversal segfaults (tiny_bvh.h, BVH8_CPU::Intersect) on the
            // `huge` case, which no catch_unwind can record: the default set takes its scalar
            // layout; `--accel tinybvh` still runs the 8-wide one (docs/peers.md).
            out.push("tinybvh:layout=bvh".to_string());
        } else {
            out.push(s.name.to_string());
        }
    }
    // The kd-tree's 4-ary traversal (its own decision code, held to the exact contract).
    out.push("kdtree:traversal=quad,shadow=quad".to_string());
    // The plain float kd-tree traversal, whose mismatches are the price of exactness.
    out.push("kdtree:exact=false".to_string());
    out
}

fn promised() -> bool {
    true
}

/// One stress case as described in the results file.
#[derive(Serialize, Deserialize, Clone, Debug)]
pub struct CaseRecord {
    /// Canonical spec.
    pub name: String,
    /// What it tests.
    pub about: String,
    /// Triangles of the scene.
    pub triangles: usize,
    /// Content hash of the scene (hex).
    pub scene_hash: String,
    /// Number of rays.
    pub rays: usize,
    /// `closest` or `any`.
    pub query: String,
    /// Rays with an origin triangle (secondary rays).
    pub secondary_rays: usize,
    /// Rays the exact reference says hit.
    pub exact_hits: usize,
    /// Seconds the exact reference took.
    pub exact_seconds: f64,
}

/// One (case × tracer) record.
#[derive(Serialize, Deserialize, Clone, Debug)]
pub struct StressRecord {
    /// Case name.
    pub case: String,
    /// Tracer: a structure spec as given, or `embree` / `embree-robust`.
    pub tracer: String,
    /// Kernel of a structure (`mt`/`watertight`); none for Embree and structures without one.
    pub kernel: Option<String>,
    /// Why it was skipped (then there are no figures).
    pub skipped: Option<String>,
    /// The panic message, when the tracer panicked on this case (then there are no figures).
    pub panicked: Option<String>,
    /// Error figures against the exact reference.
    pub figures: Option<ErrorFigures>,
    /// Rays whose answer differs bit for bit (t bits, primitive) from brute force with the same
    /// kernel; none for Embree and for brute force itself.
    pub bruteforce_mismatches: Option<u64>,
    /// The first such ray, as hex floats.
    pub first_mismatch: Option<String>,
    /// Whether the tracer promises brute force's answers bit for bit; mismatches of one that does
    /// not (`kdtree:exact=false`) are measured, not failures.
    #[serde(default = "promised")]
    pub exact_contract: bool,
    /// Build seconds.
    pub build_seconds: f64,
    /// Trace seconds (all threads).
    pub trace_seconds: f64,
}

#[derive(Serialize)]
struct StressReport {
    schema_version: u32,
    kind: &'static str,
    complete: bool,
    machine: results::Machine,
    embree: Option<results::EmbreeInfo>,
    config: serde_json::Value,
    cases: Vec<CaseRecord>,
    records: Vec<StressRecord>,
}

fn trace(accel: &dyn DynAccel, case: &StressCase) -> Answers {
    match case.query {
        QueryKind::Closest => Answers::Closest(par_intersect(accel, &case.rays)),
        QueryKind::Any => Answers::Any(par_occluded(accel, &case.rays)),
    }
}

/// The message of the first panic caught by [`trace_caught`] (the hook keeps stderr quiet).
static PANIC: std::sync::Mutex<Option<String>> = std::sync::Mutex::new(None);

/// [`trace`], with a panic of the structure caught and returned as its message: a structure that
/// panics on a stress case is a finding to record, not a reason to lose the rest of the table.
fn trace_caught(accel: &dyn DynAccel, case: &StressCase) -> Result<Answers, String> {
    *PANIC.lock().unwrap_or_else(|p| p.into_inner()) = None;
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|info| {
        let mut first = PANIC.lock().unwrap_or_else(|p| p.into_inner());
        if first.is_none() {
            *first = Some(info.to_string().replace('\n', " "));
        }
    }));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| trace(accel, case)));
    std::panic::set_hook(hook);
    r.map_err(|_| {
        PANIC
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()
            .unwrap_or_else(|| "panicked".into())
    })
}

fn figures(case: &StressCase, ours: &Answers, exact: &Answers) -> ErrorFigures {
    crate::trace::figures(
        &case.scene,
        &case.rays,
        case.origins.as_deref(),
        ours,
        exact,
    )
}

/// Rays whose answers differ bit for bit (t bits and primitive; any-hit: the flag), and the first.
fn mismatches(rays: &[Ray], a: &Answers, b: &Answers) -> (u64, Option<String>) {
    let differs: Vec<usize> = match (a, b) {
        (Answers::Closest(a), Answers::Closest(b)) => a
            .iter()
            .zip(b)
            .enumerate()
            .filter(|(_, (x, y))| {
                x.map(|h| (h.t.to_bits(), h.prim)) != y.map(|h| (h.t.to_bits(), h.prim))
            })
            .map(|(i, _)| i)
            .collect(),
        (Answers::Any(a), Answers::Any(b)) => a
            .iter()
            .zip(b)
            .enumerate()
            .filter(|(_, (x, y))| x != y)
            .map(|(i, _)| i)
            .collect(),
        _ => unreachable!("both answer sets come from the same case"),
    };
    (
        differs.len() as u64,
        differs
            .first()
            .map(|&i| format!("ray {i}: {}", rays[i].to_hex())),
    )
}

/// The kernel a structure spec selects, when the structure has a `kernel` key.
fn kernel_of(spec: &AccelSpec) -> Result<Option<KernelKind>> {
    let info = crate::specs::find(&spec.name)?;
    if !info.keys.iter().any(|(k, _)| *k == "kernel") {
        return Ok(None);
    }
    Ok(Some(
        match spec.params.iter().find(|(k, _)| k == "kernel") {
            Some((_, v)) => accel_core::spec::parse_kernel(v)
                .map_err(|e| anyhow::anyhow!("{}: bad value {v:?} for kernel: {e}", spec.name))?,
            None => KernelKind::default(),
        },
    ))
}

fn list() {
    println!("stress cases (--case NAME[:key=value,...]):");
    for g in accel_core::stress::generators() {
        println!("  {:<14} {}", g.name, g.about);
        for (k, d) in g.keys {
            println!("      {k:<10} {d}");
        }
    }
    println!("\ndefault suite: {}", DEFAULT_SUITE.join(" "));
}

/// Run `stress`.
pub fn main(a: StressArgs) -> Result<ExitCode> {
    if a.list {
        list();
        return Ok(ExitCode::SUCCESS);
    }
    init_threads(a.device.threads)?;
    let quality = parse_quality(&a.device.quality)?;
    let case_specs: Vec<String> = if a.cases.is_empty() {
        DEFAULT_SUITE.iter().map(|s| s.to_string()).collect()
    } else {
        a.cases.clone()
    };
    let accel_texts = if a.accel.is_empty() {
        default_accels()
    } else {
        a.accel.clone()
    };
    let mut specs = Vec::new();
    for t in &accel_texts {
        let s: AccelSpec = t.parse()?;
        if s.name.starts_with("embree") {
            anyhow::bail!(
                "{t:?}: Embree fast and robust are always traced (leave them out with --no-embree)"
            );
        }
        let k = kernel_of(&s)?;
        specs.push((t.clone(), s, k));
    }
    // Generate every case first, so a bad spec fails before anything is traced.
    let cases: Vec<StressCase> = case_specs
        .iter()
        .map(|c| {
            accel_core::stress::generate(c, a.seed).with_context(|| format!("stress case {c}"))
        })
        .collect::<Result<_>>()?;
    let device = if a.no_embree {
        None
    } else {
        Some(Arc::new(EmbreeDevice::new(&EmbreeConfig {
            isa: crate::validate::single_isa(&a.device.isa)?,
            threads: 1,
            quality,
            robust: false,
        })?))
    };
    let mut report = StressReport {
        schema_version: results::SCHEMA_VERSION,
        kind: "stress",
        complete: false,
        machine: results::Machine::current(),
        embree: device.as_ref().map(|d| results::EmbreeInfo {
            version: d.version_string(),
            isa: d.isa().to_string(),
            threads: 1,
            quality: a.device.quality.clone(),
        }),
        config: serde_json::json!({
            "seed": a.seed, "cases": case_specs, "accels": accel_texts, "embree": !a.no_embree,
        }),
        cases: Vec::new(),
        records: Vec::new(),
    };
    let per_case = specs.len() as u64 + if device.is_some() { 2 } else { 0 } + 1;
    let bar = ProgressBar::new(cases.len() as u64 * per_case);
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix:>12} [{bar:30}] {pos}/{len} traces ({elapsed}, eta {eta}) {msg}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar.set_prefix("stress");
    let started = Instant::now();
    for case in &cases {
        let scene = Arc::new(case.scene.clone());
        bar.set_message(format!("{} / exact", case.name));
        let t = Instant::now();
        let exact = trace(&Exact::new(scene.clone()), case);
        let exact_seconds = t.elapsed().as_secs_f64();
        bar.inc(1);
        report.cases.push(CaseRecord {
            name: case.name.clone(),
            about: case.about.to_string(),
            triangles: scene.num_triangles(),
            scene_hash: format!("{:016x}", scene.content_hash()),
            rays: case.rays.len(),
            query: case.query.name().to_string(),
            secondary_rays: case.origins.as_ref().map_or(0, |o| {
                o.iter()
                    .filter(|&&i| i != accel_core::exact::NO_ORIGIN)
                    .count()
            }),
            exact_hits: match &exact {
                Answers::Closest(e) => e.iter().filter(|h| h.is_some()).count(),
                Answers::Any(e) => e.iter().filter(|&&h| h).count(),
            },
            exact_seconds,
        });
        // Brute force answers per kernel, the bit-exact reference of every structure.
        let mut brute: BTreeMap<&'static str, Answers> = BTreeMap::new();
        for (text, spec, kernel) in &specs {
            bar.set_message(format!("{} / {text}", case.name));
            let mut rec = StressRecord {
                case: case.name.clone(),
                tracer: text.clone(),
                kernel: kernel.map(|k| k.name().to_string()),
                skipped: None,
                panicked: None,
                figures: None,
                bruteforce_mismatches: None,
                first_mismatch: None,
                exact_contract: true,
                build_seconds: 0.0,
                trace_seconds: 0.0,
            };
            let t = Instant::now();
            match crate::specs::build(spec, scene.clone()) {
                Err(SpecError::Build {
                    error: BuildError::NotApplicable(why),
                    ..
                }) => rec.skipped = Some(why),
                Err(e) => {
                    return Err(anyhow::Error::new(e).context(format!("{text} on {}", case.name)))
                }
                Ok(acc) => {
                    rec.build_seconds = t.elapsed().as_secs_f64();
                    rec.exact_contract = acc.exact_contract();
                    let t = Instant::now();
                    let ours = match trace_caught(acc.as_ref(), case) {
                        Ok(o) => o,
                        Err(msg) => {
                            rec.panicked = Some(msg);
                            bar.inc(1);
                            report.records.push(rec);
                            continue;
                        }
                    };
                    rec.trace_seconds = t.elapsed().as_secs_f64();
                    rec.figures = Some(figures(case, &ours, &exact));
                    if let Some(k) = kernel {
                        if spec.name != "bruteforce" {
                            if !brute.contains_key(k.name()) {
                                let bf: AccelSpec =
                                    format!("bruteforce:kernel={}", k.name()).parse()?;
                                let b = crate::specs::build(&bf, scene.clone())?;
                                brute.insert(k.name(), trace(b.as_ref(), case));
                            }
                            let (n, first) = mismatches(&case.rays, &ours, &brute[k.name()]);
                            rec.bruteforce_mismatches = Some(n);
                            rec.first_mismatch = first;
                        } else {
                            brute.entry(k.name()).or_insert(ours);
                        }
                    }
                }
            }
            bar.inc(1);
            report.records.push(rec);
        }
        if let Some(device) = &device {
            for robust in [false, true] {
                let name = if robust { "embree-robust" } else { "embree" };
                bar.set_message(format!("{} / {name}", case.name));
                let t = Instant::now();
                let es = EmbreeScene::build(device, &scene, quality, robust)?;
                let build_seconds = t.elapsed().as_secs_f64();
                let t = Instant::now();
                let theirs = trace(&es, case);
                report.records.push(StressRecord {
                    case: case.name.clone(),
                    tracer: name.to_string(),
                    kernel: None,
                    skipped: None,
                    panicked: None,
                    figures: Some(figures(case, &theirs, &exact)),
                    bruteforce_mismatches: None,
                    first_mismatch: None,
                    exact_contract: false,
                    build_seconds,
                    trace_seconds: t.elapsed().as_secs_f64(),
                });
                bar.inc(1);
            }
        }
        results::write_json_atomic(&a.out, &report)?;
    }
    report.complete = true;
    results::write_json_atomic(&a.out, &report)?;
    bar.finish_and_clear();
    print_table(&report.cases, &report.records);
    let bad: u64 = report
        .records
        .iter()
        .filter(|r| r.exact_contract)
        .filter_map(|r| r.bruteforce_mismatches)
        .sum();
    let measured: u64 = report
        .records
        .iter()
        .filter(|r| !r.exact_contract)
        .filter_map(|r| r.bruteforce_mismatches)
        .sum();
    let panics = report
        .records
        .iter()
        .filter(|r| r.panicked.is_some())
        .count();
    eprintln!(
        "{} cases x {} tracers in {:.1} s; wrote {}",
        report.cases.len(),
        per_case - 1,
        started.elapsed().as_secs_f64(),
        a.out.display()
    );
    if panics > 0 {
        eprintln!("error: {panics} traces panicked (see the table)");
    }
    if measured > 0 {
        eprintln!(
            "note: {measured} rays of tracers without the exact contract (exact=false) differ from brute force: the measured price of dropping the conservative traversal, not a failure"
        );
    }
    if bad > 0 {
        eprintln!("error: {bad} rays differ bit for bit from brute force with the same kernel");
    }
    if bad > 0 || panics > 0 {
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// Print one row per case × tracer; counts, so nothing is hidden by rounding.
pub fn print_table(cases: &[CaseRecord], records: &[StressRecord]) {
    let columns = text_columns();
    println!(
        "{:<26} {:<28}{} {:>6}",
        "case",
        "tracer",
        text_header(&columns),
        "vs_bf"
    );
    for r in records {
        let c = cases.iter().find(|c| c.name == r.case);
        let rays = c.map_or(0, |c| c.rays);
        match &r.figures {
            None => println!(
                "{:<26} {:<28} {:>6} {}",
                r.case,
                r.tracer,
                rays,
                match (&r.panicked, &r.skipped) {
                    (Some(p), _) => format!("PANICKED: {p}"),
                    (None, Some(s)) => format!("skipped: {s}"),
                    (None, None) => "?".into(),
                }
            ),
            Some(f) => println!(
                "{:<26} {:<28}{} {:>6}",
                r.case,
                r.tracer,
                text_row(&columns, f, "-"),
                vs_bruteforce(r, "-")
            ),
        }
    }
}

/// The figure columns of both stress tables (then `vs_bf`): the figure, its header and width in
/// the printed table, and its header in summary.md.
const COLUMNS: [(FigureColumn, &str, usize, &str); 10] = [
    (FigureColumn::Rays, "rays", 6, "rays"),
    (FigureColumn::ExactHits, "hits", 6, "exact hits"),
    (FigureColumn::FalseMiss, "f_miss", 7, "false miss"),
    (FigureColumn::FalseHit, "f_hit", 7, "false hit"),
    (FigureColumn::WrongPrim, "w_prim", 6, "wrong prim"),
    (FigureColumn::Neighbour, "neighb", 6, "neighbour"),
    (FigureColumn::SelfHitOfSecondary, "self_hit", 9, "self-hit"),
    (FigureColumn::UlpMean, "ulp_mean", 9, "ulp mean"),
    (FigureColumn::UlpP99, "p99", 6, "ulp p99"),
    (FigureColumn::UlpMax, "max", 10, "ulp max"),
];

/// [`COLUMNS`] as the printed table heads them.
fn text_columns() -> [Heading; 10] {
    COLUMNS.map(|(column, header, width, _)| (column, header, width))
}

/// [`COLUMNS`] as summary.md's table heads them.
fn markdown_columns() -> [Heading; 10] {
    COLUMNS.map(|(column, _, _, header)| (column, header, 0))
}

/// The last column of both tables: rays differing bit for bit from brute force (`none` where
/// the record was not compared with it).
fn vs_bruteforce(r: &StressRecord, none: &str) -> String {
    r.bruteforce_mismatches
        .map_or(none.into(), |n| n.to_string())
}

/// Wrong answers of one record per ray: false misses plus false hits (self-hits included).
fn error_rate(f: &ErrorFigures) -> f64 {
    (f.false_miss + f.false_hit) as f64 / f.rays.max(1) as f64
}

/// Heatmap colour of an error rate: green for 0, then yellow (1e-5) to red (≥ 10 %) on a log scale.
fn heat(rate: f64) -> plotters::style::RGBColor {
    use plotters::style::RGBColor;
    if rate <= 0.0 {
        return RGBColor(120, 200, 120);
    }
    let x = ((rate.log10() + 5.0) / 4.0).clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64| (a + (b - a) * x).round() as u8;
    RGBColor(lerp(250.0, 215.0), lerp(225.0, 40.0), lerp(100.0, 40.0))
}

/// Draw a stress results file: `stress.svg` (case × tracer heatmap of the error rate against
/// exact; a bold frame and `!` where a structure differs from brute force with its kernel) into
/// `out`, and return the Markdown section for summary.md with the files written.
pub fn draw(v: &serde_json::Value, out: &std::path::Path) -> Result<(String, Vec<PathBuf>)> {
    use plotters::prelude::*;
    use std::fmt::Write as _;
    let cases: Vec<CaseRecord> = serde_json::from_value(v["cases"].clone())
        .context("stress results file: malformed \"cases\"")?;
    let records: Vec<StressRecord> = serde_json::from_value(v["records"].clone())
        .context("stress results file: malformed \"records\"")?;
    let mut tracers: Vec<&str> = Vec::new();
    for r in &records {
        if !tracers.contains(&r.tracer.as_str()) {
            tracers.push(&r.tracer);
        }
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let path = out.join("stress.svg");
    let (label_w, head_h, cell_w, cell_h) = (230i32, 190i32, 62i32, 22i32);
    let title = format!(
        "stress suite: wrong answers against exact ((false misses + false hits) / rays) — {}, Embree {}",
        v["machine"]["cpu"].as_str().unwrap_or("?"),
        v["embree"]["version"].as_str().unwrap_or("none")
    );
    let legend = "green: no wrong answer; yellow→red: 1e-5 → 10 % of rays; grey n/a: not applicable (2-D structure on a 3-D case); bold frame and !: differs bit for bit from brute force with the same kernel";
    // Wide enough for the title and the legend line (about 0.5 font sizes per character).
    let text_w = |t: &str, size: f64| (t.chars().count() as f64 * size * 0.5) as i32 + 30;
    let size = (
        (label_w + cell_w * tracers.len() as i32 + 20)
            .max(text_w(&title, 14.0))
            .max(text_w(legend, 11.0)) as u32,
        (head_h + cell_h * cases.len() as i32 + 60) as u32,
    );
    {
        let root = SVGBackend::new(&path, size).into_drawing_area();
        root.fill(&WHITE)?;
        let font = ("sans-serif", 11).into_font();
        root.draw(&Text::new(title, (10, 12), ("sans-serif", 14).into_font()))?;
        for (j, t) in tracers.iter().enumerate() {
            let x = label_w + cell_w * j as i32 + cell_w / 2 - 5;
            root.draw(&Text::new(
                t.to_string(),
                (x, head_h - 6),
                font.clone().transform(FontTransform::Rotate270),
            ))?;
        }
        for (i, c) in cases.iter().enumerate() {
            let y = head_h + cell_h * i as i32;
            root.draw(&Text::new(c.name.clone(), (6, y + 6), font.clone()))?;
            for (j, t) in tracers.iter().enumerate() {
                let x = label_w + cell_w * j as i32;
                let r = records.iter().find(|r| r.case == c.name && r.tracer == *t);
                let (fill, label) = match r {
                    None => (RGBColor(255, 255, 255), String::new()),
                    Some(r) if r.panicked.is_some() => (RGBColor(40, 40, 40), "panic".into()),
                    Some(StressRecord { figures: None, .. }) => {
                        (RGBColor(225, 225, 225), "n/a".into())
                    }
                    Some(StressRecord {
                        figures: Some(f), ..
                    }) => {
                        let e = error_rate(f);
                        let text = if e == 0.0 {
                            "0".into()
                        } else {
                            format!("{:.2}%", 100.0 * e)
                        };
                        (heat(e), text)
                    }
                };
                root.draw(&Rectangle::new(
                    [(x, y), (x + cell_w - 1, y + cell_h - 1)],
                    fill.filled(),
                ))?;
                let bad = r.and_then(|r| r.bruteforce_mismatches).unwrap_or(0) > 0;
                if bad {
                    root.draw(&Rectangle::new(
                        [(x + 1, y + 1), (x + cell_w - 2, y + cell_h - 2)],
                        BLACK.stroke_width(3),
                    ))?;
                }
                let color = if fill == RGBColor(40, 40, 40) {
                    WHITE
                } else {
                    BLACK
                };
                root.draw(&Text::new(
                    format!("{label}{}", if bad { " !" } else { "" }),
                    (x + 4, y + 6),
                    font.clone().color(&color),
                ))?;
            }
        }
        root.draw(&Text::new(
            legend,
            (10, head_h + cell_h * cases.len() as i32 + 20),
            font.clone(),
        ))?;
        root.present()?;
    }
    let mut md = String::new();
    let _ = writeln!(md, "# Stress suite\n");
    let _ = writeln!(
        md,
        "Seed {}; git {}; {}. Figures against the exact reference: false misses, false hits, wrong primitive (another triangle at another t), self-hits of secondary rays, t error in ULPs (hits both ways); `vs bf`: rays differing bit for bit from brute force with the same kernel (must be 0).\n",
        v["config"]["seed"],
        v["machine"]["git_revision"].as_str().unwrap_or("?"),
        v["machine"]["date"].as_str().unwrap_or("?"),
    );
    let columns = markdown_columns();
    let _ = writeln!(
        md,
        "| case | tracer | {} | vs bf |",
        markdown_header(&columns)
    );
    let _ = writeln!(md, "|---|---|{}---:|", markdown_rule(&columns));
    for r in &records {
        match (&r.figures, &r.panicked) {
            (Some(f), _) => {
                let _ = writeln!(
                    md,
                    "| {} | `{}` | {} | {} |",
                    r.case,
                    r.tracer,
                    markdown_row(&columns, f, "–"),
                    vs_bruteforce(r, "–")
                );
            }
            (None, Some(p)) => {
                let _ = writeln!(
                    md,
                    "| {} | `{}` | panicked: {} |||||||||| |",
                    r.case, r.tracer, p
                );
            }
            (None, None) => {}
        }
    }
    let skipped: Vec<&str> = tracers
        .iter()
        .copied()
        .filter(|t| {
            records
                .iter()
                .filter(|r| r.tracer == *t)
                .all(|r| r.skipped.is_some())
        })
        .collect();
    if !skipped.is_empty() {
        let _ = writeln!(
            md,
            "\nNot applicable to any case (3-D meshes): {}.",
            skipped.join(", ")
        );
    }
    Ok((md, vec![path]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use accel_core::{Hit, Vec3};

    #[test]
    fn mismatches_compare_t_bits_and_primitive() {
        let r = Ray::new(Vec3::ZERO, Vec3::X, 0.0, f32::INFINITY);
        let h = |t: f32, prim: u32| {
            Some(Hit {
                t,
                prim,
                u: 0.0,
                v: 0.0,
            })
        };
        let a = Answers::Closest(vec![h(1.0, 0), h(1.0, 1), None, h(2.0, 3)]);
        let b = Answers::Closest(vec![
            Some(Hit {
                t: 1.0,
                prim: 0,
                u: 0.5,
                v: 0.5,
            }), // u, v do not count
            h(1.0, 2),
            None,
            h(f32::from_bits(2.0f32.to_bits() + 1), 3),
        ]);
        let (n, first) = mismatches(&[r; 4], &a, &b);
        assert_eq!(n, 2);
        assert!(first.unwrap().starts_with("ray 1:"));
        let (n, _) = mismatches(
            &[r; 2],
            &Answers::Any(vec![true, false]),
            &Answers::Any(vec![true, true]),
        );
        assert_eq!(n, 1);
    }

    #[test]
    fn default_tracers_cover_both_kernels() {
        let a = default_accels();
        for s in ["kdtree", "grid", "rgrid", "octree", "bruteforce"] {
            for k in ["mt", "watertight"] {
                assert!(a.contains(&format!("{s}:kernel={k}")), "{s} {k}: {a:?}");
            }
        }
        assert!(a.contains(&"quadtree".to_string()));
    }

    #[test]
    fn draws_heatmap_and_table() {
        let f = ErrorFigures {
            rays: 10,
            exact_hits: 5,
            false_miss: 1,
            ..Default::default()
        };
        let rec = |tracer: &str,
                   figures: Option<ErrorFigures>,
                   panicked: Option<&str>,
                   bf: Option<u64>| StressRecord {
            case: "tiny".into(),
            tracer: tracer.into(),
            kernel: None,
            skipped: figures
                .is_none()
                .then(|| "n/a".to_string())
                .filter(|_| panicked.is_none()),
            panicked: panicked.map(str::to_string),
            figures,
            bruteforce_mismatches: bf,
            first_mismatch: None,
            exact_contract: true,
            build_seconds: 0.0,
            trace_seconds: 0.0,
        };
        let v = serde_json::json!({
            "kind": "stress",
            "config": {"seed": 3},
            "machine": {"cpu": "test", "git_revision": "abc", "date": "now"},
            "embree": null,
            "cases": [CaseRecord { name: "tiny".into(), about: "x".into(), triangles: 1, scene_hash: "0".into(),
                rays: 10, query: "closest".into(), secondary_rays: 0, exact_hits: 5, exact_seconds: 0.0 }],
            "records": [
                rec("kdtree:kernel=mt", Some(f.clone()), None, Some(2)),
                rec("grid:kernel=mt", None, Some("index out of bounds"), None),
                rec("quadtree", None, None, None),
            ],
        });
        let dir = tempfile::tempdir().unwrap();
        let (md, files) = draw(&v, dir.path()).unwrap();
        assert!(files[0].exists());
        let svg = std::fs::read_to_string(&files[0]).unwrap();
        assert!(
            svg.contains("tiny") && svg.contains("10.00%") && svg.contains("panic"),
            "{svg}"
        );
        assert!(
            md.contains("| tiny | `kdtree:kernel=mt` | 10 | 5 | 1 | 0 | 0 |"),
            "{md}"
        );
        assert!(md.contains("panicked: index out of bounds"), "{md}");
        assert!(
            md.contains("Not applicable to any case (3-D meshes): quadtree"),
            "{md}"
        );
    }
}
