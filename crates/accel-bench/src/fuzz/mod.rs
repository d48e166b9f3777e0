//! `accel-bench fuzz`: random scenes and rays; every structure bit-exact against brute force with
//! its kernel (a difference is a traversal bug: shrunk and written as a repro), and every
//! disagreement of our kernels with Embree classified with the exact reference as the arbiter.
//! Peers (third-party structures, no exact contract) are judged by tolerance against the exact
//! reference instead: their wrong answers and panics are counted and tagged as findings about
//! that crate, and do not change the exit code.

pub mod case;
pub mod judge;
pub mod repro;
pub mod shrink;

use crate::results;
use accel_core::crosscheck::{
    default_specs, spec_kernel, spec_string, with_kernel, Answers, Query,
};
use accel_core::{AccelSpec, KernelKind, Ray};
use anyhow::{bail, Context, Result};
use case::{soup_scene, Case, Tri};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use judge::{Classes, Failure};
use oracle::embree::EmbreeDevice;
use repro::{RayRepr, Repro, ReproClass, REPRO_VERSION};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Predicate evaluations allowed to shrink one failure.
pub const SHRINK_BUDGET: usize = 4000;
/// Repros written per run for each class (further failures are counted, not written).
pub const REPRO_CAP: usize = 20;
/// Time bound when neither `--seconds` nor `--cases` is given.
pub const DEFAULT_SECONDS: f64 = 60.0;

/// Arguments of `fuzz`.
#[derive(Args, Debug, Clone)]
pub struct FuzzArgs {
    /// Stop after this many seconds (default 60 when --cases is not given either).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Stop after this many cases.
    #[arg(long)]
    pub cases: Option<u64>,
    /// Run seed (default: from the clock; printed so the run can be repeated).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Structures under test, `NAME[:key=value,...]`; a spec without `kernel=` is run with both
    /// kernels (default: every 3-D structure and the variants of `accel_core::crosscheck`). Peers
    /// (`obvhs`, `bvh`, `tinybvh`) are judged by tolerance against the exact reference instead.
    #[arg(long, num_args = 1.., value_name = "SPEC")]
    pub accel: Vec<String>,
    /// Folder of repro files and the summary.
    #[arg(long, default_value = "reports/fuzz", value_name = "DIR")]
    pub out: PathBuf,
    /// Skip the comparison with Embree (bit-exact checks and exact only).
    #[arg(long)]
    pub no_embree: bool,
}

/// Per-structure counts.
#[derive(Clone, Debug, Default, Serialize)]
pub struct SpecStats {
    /// Cases the structure was built on.
    pub cases: u64,
    /// Cases whose scene it refused to build (over budget, not applicable).
    pub refused: u64,
    /// Rays traced (each with both queries).
    pub rays: u64,
    /// Cases with a bit-exact mismatch or a panic.
    pub mismatches: u64,
}

/// Per-peer counts: a peer is judged by tolerance against the exact reference (it has its own
/// kernel, so no bit-exact check applies), its wrong answers and panics are findings.
#[derive(Clone, Debug, Default, Serialize)]
pub struct PeerStats {
    /// Cases the peer was built on.
    pub cases: u64,
    /// Cases whose scene it refused to build.
    pub refused: u64,
    /// Rays traced (each with both queries).
    pub rays: u64,
    /// Rays × queries where its answer is wrong per exact (closest: not the exact closest
    /// triangle or a genuine tie within tolerance; any: a different answer).
    pub wrong_vs_exact: u64,
    /// Closest-hit answers wrong per exact: false misses (it misses, exact hits).
    pub false_miss: u64,
    /// Closest-hit answers wrong per exact: false hits (it hits, exact misses).
    pub false_hit: u64,
    /// The wrong answers per tag of `oracle::compare::tags` (`untagged` for none).
    pub tags: BTreeMap<String, u64>,
    /// Cases where building or tracing panicked.
    pub panics: u64,
    /// The first few panic messages (case number and message).
    pub panic_messages: Vec<String>,
}

/// Panic messages kept per peer in [`PeerStats::panic_messages`].
const PEER_PANIC_MESSAGES: usize = 5;

/// The summary of a run, written to `DIR/summary-SEED.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// [`results::SCHEMA_VERSION`].
    pub schema_version: u32,
    /// `"fuzz"`.
    pub kind: &'static str,
    /// Machine.
    pub machine: results::Machine,
    /// Run seed.
    pub seed: u64,
    /// Cases run.
    pub cases: u64,
    /// Rays over all cases.
    pub rays: u64,
    /// Triangles over all cases.
    pub triangles: u64,
    /// Wall time.
    pub seconds: f64,
    /// Per structure spec.
    pub structures: BTreeMap<String, SpecStats>,
    /// Per peer spec: answers judged by tolerance against exact.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub peers: BTreeMap<String, PeerStats>,
    /// Per Embree mode, per kernel: disagreements classified against exact.
    pub embree: BTreeMap<String, BTreeMap<String, Classes>>,
    /// Per kernel: rays × queries where brute force with it is wrong per exact.
    pub kernel_wrong_vs_exact: BTreeMap<String, u64>,
    /// Repro files written.
    pub repros: Vec<PathBuf>,
    /// The slowest case: its number, seconds and recipe (a build-time pathology shows here).
    pub slowest_case: Option<(u64, f64, Vec<String>)>,
}

impl Summary {
    /// Bit-exact mismatches over all structures.
    pub fn mismatches(&self) -> u64 {
        self.structures.values().map(|s| s.mismatches).sum()
    }
}

/// The one-triangle scene every `--accel` spec must build on before a run starts.
fn probe_scene() -> Result<Arc<accel_core::Scene>> {
    Ok(Arc::new(soup_scene(
        "probe",
        &[[
            accel_core::Vec3::ZERO,
            accel_core::Vec3::X,
            accel_core::Vec3::Y,
        ]],
    )?))
}

/// A structure spec checked bit for bit, with the kernel of its brute-force reference.
pub type KernelSpec = (AccelSpec, KernelKind);

/// Parse `--accel` specs into the peers (judged by tolerance against exact) and the structures
/// checked bit for bit: each must name a registered 3-D structure and build on a small scene; a
/// structure spec without `kernel=` is expanded to both kernels.
pub fn parse_all_specs(args: &[String]) -> Result<(Vec<KernelSpec>, Vec<AccelSpec>)> {
    let (peers, others): (Vec<String>, Vec<String>) = args.iter().cloned().partition(|a| {
        a.parse::<AccelSpec>()
            .is_ok_and(|s| crate::specs::is_peer(&s.name))
    });
    let peers: Vec<AccelSpec> = peers.iter().map(|a| a.parse()).collect::<Result<_, _>>()?;
    let probe = probe_scene()?;
    for p in &peers {
        crate::specs::build(p, probe.clone())
            .with_context(|| format!("peer {}", spec_string(p)))?;
    }
    let specs = if others.is_empty() && !peers.is_empty() {
        Vec::new()
    } else {
        parse_specs(&others)?
    };
    Ok((specs, peers))
}

/// Parse `--accel` specs of structures checked bit for bit (no peers): each must name a registered
/// 3-D structure and build on a small scene; a spec without `kernel=` is expanded to both kernels.
pub fn parse_specs(args: &[String]) -> Result<Vec<(AccelSpec, KernelKind)>> {
    let specs: Vec<AccelSpec> = if args.is_empty() {
        default_specs()
    } else {
        let mut v = Vec::new();
        for a in args {
            let s: AccelSpec = a.parse()?;
            let info = crate::specs::find(&s.name)?;
            if crate::specs::is_peer(&s.name) {
                bail!(
                    "{}: a peer (third-party crate, exact contract off) is judged by tolerance against exact, not bit for bit: pass it to `fuzz --accel`",
                    s.name
                );
            }
            if !info.keys.iter().any(|(k, _)| *k == "kernel") {
                bail!(
                    "{}: a 2-D structure (no kernel) cannot be checked by fuzz, whose scenes are 3-D",
                    s.name
                );
            }
            if s.params.iter().any(|(k, _)| k == "kernel") {
                v.push(s);
            } else {
                v.extend(KernelKind::ALL.map(|k| with_kernel(&s, k)));
            }
        }
        v
    };
    let probe = probe_scene()?;
    specs
        .into_iter()
        .map(|s| {
            let k =
                spec_kernel(&s).map_err(|e| anyhow::anyhow!("{}: kernel: {e}", spec_string(&s)))?;
            crate::specs::build(&s, probe.clone())?;
            Ok((s, k))
        })
        .collect()
}

/// The state of a run.
struct Run<'a> {
    seed: u64,
    specs: &'a [(AccelSpec, KernelKind)],
    peers: &'a [AccelSpec],
    device: Option<&'a EmbreeDevice>,
    out: &'a Path,
    summary: Summary,
    written: BTreeMap<&'static str, usize>,
}

impl Run<'_> {
    fn repro_path(&self, class: &str, case: u64, what: &str) -> PathBuf {
        let slug: String = what
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        self.out
            .join(format!("{class}-s{}-c{case}-{slug}.json", self.seed))
    }

    /// Shrink a failure and write its repro (unless the cap is reached); returns the path.
    #[allow(clippy::too_many_arguments)]
    fn write_repro(
        &mut self,
        case: &Case,
        ray_index: usize,
        class: ReproClass,
        spec: &AccelSpec,
        kernel: KernelKind,
        query: Query,
        failure: String,
        embree_mode: Option<&str>,
        fails: &dyn Fn(&[Tri], &Ray) -> bool,
    ) -> Result<Option<PathBuf>> {
        let key = match class {
            ReproClass::BitExact => "bit_exact",
            ReproClass::OursWrong => "ours_wrong",
        };
        let n = self.written.entry(key).or_default();
        if *n >= REPRO_CAP {
            return Ok(None);
        }
        *n += 1;
        let ray = case.rays[ray_index];
        let s = if fails(&case.tris, &ray) {
            shrink::shrink(case.tris.clone(), ray, SHRINK_BUDGET, fails)
        } else {
            // Not reproducible on its own (should not happen): keep the whole case.
            shrink::Shrunk {
                tris: case.tris.clone(),
                ray,
                steps: 0,
                tries: 0,
            }
        };
        let answers = repro::tracer_answers(&s.tris, &s.ray, spec, kernel, self.device)?;
        let r = Repro {
            schema_version: REPRO_VERSION,
            class,
            failure,
            accel: spec_string(spec),
            kernel: kernel.name().to_string(),
            query,
            embree_mode: embree_mode.map(str::to_string),
            seed: self.seed,
            case: case.index,
            ray_index,
            recipe: case.recipe.clone(),
            original_triangles: case.tris.len(),
            shrink_steps: s.steps,
            triangles: Repro::tri_reprs(&s.tris),
            ray: RayRepr::of(&s.ray),
            answers,
        };
        let what = match embree_mode {
            Some(m) => format!("{m}-{}-r{ray_index}", kernel.name()),
            None => spec_string(spec),
        };
        let path = self.repro_path(key, case.index, &what);
        results::write_json_atomic(&path, &r)?;
        self.summary.repros.push(path.clone());
        Ok(Some(path))
    }

    /// Judge one peer on one case by tolerance against the exact answers: count its wrong
    /// answers (tagged) and panics; nothing of it changes the exit code.
    fn peer(
        &mut self,
        peer: &AccelSpec,
        case: &Case,
        scene: &Arc<accel_core::Scene>,
        exact: &Answers,
        tol: &oracle::compare::Tolerance,
        pb: &ProgressBar,
    ) {
        let name = spec_string(peer);
        let st = self.summary.peers.entry(name.clone()).or_default();
        let panicked = |st: &mut PeerStats, f: Failure| {
            st.panics += 1;
            let msg = format!("case {}: {}", case.index, f.describe());
            pb.suspend(|| eprintln!("PEER PANIC {name}: {msg}"));
            if st.panic_messages.len() < PEER_PANIC_MESSAGES {
                st.panic_messages.push(msg);
            }
        };
        let accel = match judge::build(peer, scene) {
            Ok(Some(a)) => a,
            Ok(None) => {
                st.refused += 1;
                return;
            }
            Err(f) => return panicked(st, f),
        };
        st.cases += 1;
        let rays = &case.rays;
        let answers = match judge::trace(accel.as_ref(), rays) {
            Ok(a) => a,
            Err(f) => return panicked(st, f),
        };
        st.rays += rays.len() as u64;
        for (i, ray) in rays.iter().enumerate() {
            let (a, e) = (answers.closest[i].as_ref(), exact.closest[i].as_ref());
            let tag_of = |h: Option<&accel_core::Hit>| {
                h.map(|h| oracle::compare::classify_closest(scene, ray, Some(h), None, tol).tags)
                    .unwrap_or(0)
            };
            if !judge::closest_right(scene, ray, a, e, tol) {
                st.wrong_vs_exact += 1;
                match (a, e) {
                    (None, Some(_)) => st.false_miss += 1,
                    (Some(_), None) => st.false_hit += 1,
                    _ => {}
                }
                judge::add_tags(&mut st.tags, tag_of(a.or(e)));
            }
            if answers.any[i] != exact.any[i] {
                st.wrong_vs_exact += 1;
                judge::add_tags(&mut st.tags, tag_of(a.or(e)));
            }
        }
    }

    /// Run one case.
    fn case(&mut self, case: &Case, pb: &ProgressBar) -> Result<()> {
        let scene = Arc::new(soup_scene(
            &format!("fuzz case {}", case.index),
            &case.tris,
        )?);
        let rays = &case.rays;
        self.summary.cases += 1;
        self.summary.rays += rays.len() as u64;
        self.summary.triangles += case.tris.len() as u64;
        let mut brute: BTreeMap<&str, Answers> = BTreeMap::new();
        for k in KernelKind::ALL {
            let bf = judge::build(&judge::bruteforce_spec(k), &scene)
                .ok()
                .flatten()
                .context("brute force refused a scene")?;
            brute.insert(k.name(), Answers::of(bf.as_ref(), rays));
        }
        for (spec, kernel) in self.specs {
            let name = spec_string(spec);
            let reference = &brute[kernel.name()];
            let result = judge::check_spec(spec, &scene, rays, reference);
            let stats = self.summary.structures.entry(name.clone()).or_default();
            let Ok(failure) = result else {
                stats.refused += 1;
                continue;
            };
            stats.cases += 1;
            stats.rays += rays.len() as u64;
            let Some(failure) = failure else { continue };
            stats.mismatches += 1;
            pb.suspend(|| {
                eprintln!(
                    "MISMATCH case {}: {name}: {}",
                    case.index,
                    failure.describe()
                )
            });
            if let Some(ray) = failure.ray() {
                let query = match failure {
                    Failure::Mismatch { query, .. } => query,
                    Failure::Panic { .. } => Query::Closest,
                };
                let (spec2, k2) = (spec.clone(), *kernel);
                let fails = move |t: &[Tri], r: &Ray| judge::still_fails(t, r, &spec2, k2);
                if let Some(p) = self.write_repro(
                    case,
                    ray,
                    ReproClass::BitExact,
                    spec,
                    *kernel,
                    query,
                    failure.describe(),
                    None,
                    &fails,
                )? {
                    pb.suspend(|| eprintln!("  repro: {}", p.display()));
                }
            }
        }
        let exact = judge::exact_answers(&scene, rays);
        let tol = oracle::compare::Tolerance::for_scene(&scene);
        for k in KernelKind::ALL {
            let ours = &brute[k.name()];
            let wrong = (0..rays.len())
                .map(|i| {
                    let c = !judge::closest_right(
                        &scene,
                        &rays[i],
                        ours.closest[i].as_ref(),
                        exact.closest[i].as_ref(),
                        &tol,
                    );
                    c as u64 + (ours.any[i] != exact.any[i]) as u64
                })
                .sum::<u64>();
            *self
                .summary
                .kernel_wrong_vs_exact
                .entry(k.name().to_string())
                .or_default() += wrong;
        }
        for peer in self.peers {
            self.peer(peer, case, &scene, &exact, &tol, pb);
        }
        let Some(device) = self.device else {
            return Ok(());
        };
        for (mode, theirs) in judge::embree_answers(device, &scene, rays)? {
            for k in KernelKind::ALL {
                let (c, wrong) = judge::classify(&scene, rays, &brute[k.name()], &theirs, &exact);
                self.summary
                    .embree
                    .entry(mode.to_string())
                    .or_default()
                    .entry(k.name().to_string())
                    .or_default()
                    .merge(&c);
                // One repro per (case, mode, kernel) at most: the first ray we get wrong.
                if let Some(w) = wrong.first() {
                    let query = w.query;
                    let robust = mode == "embree-robust";
                    let fails = move |t: &[Tri], r: &Ray| {
                        judge::ours_still_wrong(t, r, k, query, Some((device, robust)))
                    };
                    self.write_repro(
                        case,
                        w.ray,
                        ReproClass::OursWrong,
                        &judge::bruteforce_spec(k),
                        k,
                        query,
                        format!(
                            "{} answer of the {} kernel is wrong per exact, {mode} is right",
                            query.name(),
                            k.name()
                        ),
                        Some(mode),
                        &fails,
                    )?;
                }
            }
        }
        Ok(())
    }
}

/// Run `fuzz`: exit 0 when every structure was bit-exact, 1 on a mismatch, 2 on bad input (or
/// any other failure: set-up, Embree, writing files).
pub fn main(a: FuzzArgs) -> Result<ExitCode> {
    let setup = (|| -> Result<_> {
        if let Some(s) = a.seconds {
            if !(s.is_finite() && s > 0.0) {
                bail!("--seconds must be a positive number, got {s}");
            }
        }
        if a.cases == Some(0) {
            bail!("--cases must be at least 1");
        }
        let (specs, peers) = parse_all_specs(&a.accel)?;
        std::fs::create_dir_all(&a.out)
            .with_context(|| format!("creating the output folder {}", a.out.display()))?;
        let device = if a.no_embree {
            None
        } else {
            Some(repro::embree_device()?)
        };
        Ok((specs, peers, device))
    })();
    // Exit code 1 means a mismatch, so every set-up failure (flags, folder, Embree) is 2.
    let (specs, peers, device) = match setup {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e:#}");
            return Ok(ExitCode::from(2));
        }
    };
    let seed = a.seed.unwrap_or_else(|| {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64 % 1_000_000_007)
            .unwrap_or(1)
    });
    let limit = match (a.seconds, a.cases) {
        (None, None) => Some(DEFAULT_SECONDS),
        (s, _) => s,
    };
    eprintln!(
        "fuzz seed {seed} (rerun with --seed {seed}); {} structure specs{}{}; {}",
        specs.len(),
        if peers.is_empty() {
            String::new()
        } else {
            format!(" and {} peers (by tolerance)", peers.len())
        },
        if a.no_embree {
            ", no Embree"
        } else {
            ", Embree fast and robust"
        },
        match (limit, a.cases) {
            (Some(s), Some(c)) => format!("up to {c} cases or {s} s"),
            (Some(s), None) => format!("for {s} s"),
            (None, Some(c)) => format!("{c} cases"),
            (None, None) => unreachable!(),
        }
    );
    let pb = match a.cases {
        Some(c) => ProgressBar::new(c),
        None => ProgressBar::new_spinner(),
    };
    pb.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos} cases ({per_sec}) {msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    pb.set_message("0 mismatches");
    let mut run = Run {
        seed,
        specs: &specs,
        peers: &peers,
        device: device.as_ref(),
        out: &a.out,
        summary: Summary {
            schema_version: results::SCHEMA_VERSION,
            kind: "fuzz",
            machine: results::Machine::current(),
            seed,
            cases: 0,
            rays: 0,
            triangles: 0,
            seconds: 0.0,
            structures: BTreeMap::new(),
            peers: BTreeMap::new(),
            embree: BTreeMap::new(),
            kernel_wrong_vs_exact: BTreeMap::new(),
            repros: Vec::new(),
            slowest_case: None,
        },
        written: BTreeMap::new(),
    };
    let t0 = Instant::now();
    let deadline = limit.map(|s| t0 + Duration::from_secs_f64(s));
    let mut i = 0u64;
    while a.cases.is_none_or(|c| i < c) && deadline.is_none_or(|d| Instant::now() < d) {
        let case = case::generate(seed, i);
        let t = Instant::now();
        if let Err(e) = run.case(&case, &pb) {
            // Not a mismatch (exit 1): an internal failure such as an Embree build error.
            pb.finish_and_clear();
            eprintln!("error: case {i} of seed {seed}: {e:#}");
            return Ok(ExitCode::from(2));
        }
        let secs = t.elapsed().as_secs_f64();
        if run.summary.slowest_case.as_ref().is_none_or(|s| secs > s.1) {
            run.summary.slowest_case = Some((i, secs, case.recipe.clone()));
        }
        i += 1;
        pb.inc(1);
        pb.set_message(format!("{} mismatches", run.summary.mismatches()));
    }
    pb.finish_and_clear();
    run.summary.seconds = t0.elapsed().as_secs_f64();
    print_summary(&run.summary);
    let path = a.out.join(format!("summary-s{seed}.json"));
    results::write_json_atomic(&path, &run.summary)?;
    eprintln!("wrote {}", path.display());
    Ok(if run.summary.mismatches() > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// Print the summary tables.
pub fn print_summary(s: &Summary) {
    println!(
        "fuzz seed {}: {} cases, {} rays, {} triangles in {:.1} s",
        s.seed, s.cases, s.rays, s.triangles, s.seconds
    );
    println!(
        "{:<62} {:>7} {:>8} {:>9} {:>11}",
        "structure (vs bruteforce, same kernel)", "cases", "refused", "rays", "mismatches"
    );
    for (name, st) in &s.structures {
        println!(
            "{:<62} {:>7} {:>8} {:>9} {:>11}",
            name, st.cases, st.refused, st.rays, st.mismatches
        );
    }
    println!("bit-exact mismatches: {}", s.mismatches());
    if !s.peers.is_empty() {
        println!(
            "{:<40} {:>7} {:>8} {:>9} {:>9} {:>10} {:>9} {:>7}  tags",
            "peer (by tolerance vs exact)",
            "cases",
            "refused",
            "rays",
            "wrong",
            "false_miss",
            "false_hit",
            "panics"
        );
        for (name, p) in &s.peers {
            let tags: Vec<String> = p.tags.iter().map(|(t, n)| format!("{t}={n}")).collect();
            println!(
                "{:<40} {:>7} {:>8} {:>9} {:>9} {:>10} {:>9} {:>7}  {}",
                name,
                p.cases,
                p.refused,
                p.rays,
                p.wrong_vs_exact,
                p.false_miss,
                p.false_hit,
                p.panics,
                tags.join(" ")
            );
            for m in &p.panic_messages {
                println!("  panic: {m}");
            }
        }
    }
    if let Some((i, secs, recipe)) = &s.slowest_case {
        println!("slowest case: {i} ({secs:.2} s): {}", recipe.join("; "));
    }
    let wrong: Vec<String> = s
        .kernel_wrong_vs_exact
        .iter()
        .map(|(k, n)| format!("{k} {n}"))
        .collect();
    println!(
        "our kernels wrong per exact (rays x queries): {}",
        wrong.join(", ")
    );
    if s.embree.is_empty() {
        return;
    }
    println!(
        "{:<14} {:<11} {:>10} {:>13} {:>10} {:>12} {:>10} {:>6}  tags",
        "embree mode",
        "our kernel",
        "compared",
        "disagreements",
        "ours_wrong",
        "embree_wrong",
        "both_wrong",
        "tie"
    );
    for (mode, per_kernel) in &s.embree {
        for (k, c) in per_kernel {
            let tags: Vec<String> = c.tags.iter().map(|(t, n)| format!("{t}={n}")).collect();
            println!(
                "{:<14} {:<11} {:>10} {:>13} {:>10} {:>12} {:>10} {:>6}  {}",
                mode,
                k,
                c.compared,
                c.disagreements,
                c.ours_wrong,
                c.embree_wrong,
                c.both_wrong,
                c.tie,
                tags.join(" ")
            );
        }
    }
}
