//! `accel-bench gate`: the CI regression gate. Compares a current `ci` results file with the
//! committed baseline in three tiers and exits 0 (nothing regressed), 1 (something did) or 2 (bad
//! input: unreadable file, other schema version, other suite or plan, records that do not match).
//!
//! 1. **exact** — machine-independent figures of our structures on the suite's fixed seeds:
//!    build statistics, per-ray counters (mean and p99), lazy work, agreement with Embree fast,
//!    robust and exact (agree + tie fraction), error figures against exact, and bit-exactness
//!    against brute force: a structure that promises it (`exact_contract`) must have no differing
//!    ray, whatever the baseline says.
//! 2. **instructions** — callgrind counts of build and trace (`scripts/instructions.sh`), when
//!    both files are given.
//! 3. **time** — the ratio to Embree measured in the same run, single and all threads, with the
//!    repeats' noise beside each figure; a move counts only beyond both the tolerance and that
//!    noise; advisory unless the policy blocks on it.
//!
//! Every figure has a direction (lower or higher is better); a figure that moved the wrong way by
//! more than its tolerance (relative) regresses, one that moved the right way is reported as
//! improved, and neither changes the exit code unless its tier blocks.

use crate::results;
use crate::run::read_run_file;
use crate::run::schema::{Record, RunFile};
use anyhow::{bail, Context, Result};
use clap::Args;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `gate`.
#[derive(Args, Debug)]
pub struct GateArgs {
    /// The committed baseline (a `ci` results file).
    #[arg(long, default_value = "ci/baseline.json")]
    pub baseline: PathBuf,
    /// The current results file (from `run --suite ci`).
    #[arg(long)]
    pub current: PathBuf,
    /// The policy (tolerances per tier and figure, which tiers block).
    #[arg(long, default_value = "ci/policy.toml")]
    pub policy: PathBuf,
    /// Baseline instruction counts (`scripts/instructions.sh`); tier 2 runs when both are given.
    #[arg(long)]
    pub baseline_instructions: Option<PathBuf>,
    /// Current instruction counts.
    #[arg(long)]
    pub current_instructions: Option<PathBuf>,
    /// Accept the current state: print the comparison, then rewrite the baseline (and the
    /// baseline instruction counts) from the current files, exit 0.
    #[arg(long)]
    pub update: bool,
    /// Write the comparison as JSON too.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
}

/// One tier's settings.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TierPolicy {
    /// Whether a regression in this tier fails the gate.
    pub blocking: bool,
    /// Relative tolerance of every figure without its own (0.03 = 3 %).
    pub tolerance: f64,
    /// Per-figure tolerances, by figure name (e.g. `counters.nodes.p99`, `trace_instructions`).
    #[serde(default)]
    pub figures: BTreeMap<String, f64>,
    /// Absolute floor: a move smaller than this (in the figure's unit) never regresses (e.g. a
    /// few hundred instructions of a trivial build, where a percentage means nothing).
    #[serde(default)]
    pub floor: f64,
}

impl TierPolicy {
    fn tolerance_of(&self, figure: &str) -> f64 {
        self.figures.get(figure).copied().unwrap_or(self.tolerance)
    }
}

/// The gate's policy file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Policy {
    /// Tier 1: machine-independent figures.
    pub exact: TierPolicy,
    /// Tier 2: instruction counts.
    pub instructions: TierPolicy,
    /// Tier 3: time ratios to Embree.
    pub time: TierPolicy,
}

impl Policy {
    /// Read and check a policy file.
    pub fn read(path: &Path) -> Result<Policy> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading policy {}", path.display()))?;
        let p: Policy =
            toml::from_str(&text).with_context(|| format!("policy {}", path.display()))?;
        for (tier, t) in [
            ("exact", &p.exact),
            ("instructions", &p.instructions),
            ("time", &p.time),
        ] {
            for (k, v) in [("tolerance", &t.tolerance), ("floor", &t.floor)]
                .into_iter()
                .chain(t.figures.iter().map(|(k, v)| (k.as_str(), v)))
            {
                if !(v.is_finite() && *v >= 0.0) {
                    bail!(
                        "policy {}: [{tier}] {k} = {v} must be a number >= 0",
                        path.display()
                    );
                }
            }
        }
        Ok(p)
    }
}

/// Which way a figure should move.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Better {
    /// Smaller is better (nodes, bytes, visits, errors, time).
    Lower,
    /// Larger is better (agreement).
    Higher,
}

/// How a figure moved.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Worse by more than the tolerance.
    Regressed,
    /// Worse, within the tolerance.
    WithinTolerance,
    /// Better.
    Improved,
}

/// One figure that moved.
#[derive(Clone, Debug, Serialize)]
pub struct Moved {
    /// `exact`, `instructions` or `time`.
    pub tier: &'static str,
    /// The record or workload (`scene rays×count spec`).
    pub subject: String,
    /// The figure's name.
    pub figure: String,
    /// Baseline value.
    pub baseline: f64,
    /// Current value.
    pub current: f64,
    /// Relative change `(current − baseline) / |baseline|` (infinite from 0).
    pub change: f64,
    /// The tolerance that applied.
    pub tolerance: f64,
    /// What it means.
    pub verdict: Verdict,
    /// Whether its tier blocks.
    pub blocking: bool,
    /// The measured noise beside a time figure: the larger (max − min)/median of the repeats in
    /// the two files.
    pub noise: Option<f64>,
    /// A note (e.g. why a bit-exactness failure ignores the baseline).
    pub note: Option<String>,
}

/// The gate's findings.
#[derive(Clone, Debug, Serialize)]
pub struct GateReport {
    /// Every figure that moved, in record order.
    pub moved: Vec<Moved>,
    /// Figures compared per tier.
    pub compared: BTreeMap<&'static str, u64>,
    /// Tiers that did not run, and why.
    pub skipped_tiers: Vec<String>,
}

impl GateReport {
    /// Regressions in blocking tiers.
    pub fn blocking_regressions(&self) -> usize {
        self.moved
            .iter()
            .filter(|m| m.blocking && m.verdict == Verdict::Regressed)
            .count()
    }
}

/// Bad input: exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(String);

fn bad(msg: String) -> anyhow::Error {
    BadInput(msg).into()
}

/// A record's identity across runs.
fn key(r: &Record) -> String {
    format!(
        "{} {}x{} {}",
        r.scene.name, r.rays.kind, r.rays.count, r.accel.spec
    )
}

/// The machine-independent figures of a record, with their directions.
fn exact_figures(r: &Record) -> Vec<(String, f64, Better)> {
    use Better::*;
    let mut v: Vec<(String, f64, Better)> = Vec::new();
    if let Some(b) = &r.build {
        let s = &b.stats;
        v.extend([
            ("build.nodes".into(), s.nodes as f64, Lower),
            ("build.leaves".into(), s.leaves as f64, Lower),
            ("build.empty_leaves".into(), s.empty_leaves as f64, Lower),
            ("build.references".into(), s.references as f64, Lower),
            ("build.bytes".into(), s.bytes as f64, Lower),
            ("build.max_depth".into(), s.max_depth as f64, Lower),
            ("build.mean_leaf_depth".into(), s.mean_leaf_depth, Lower),
        ]);
        if let Some(c) = s.sah_cost {
            v.push(("build.sah_cost".into(), c, Lower));
        }
    }
    if let Some(c) = &r.counters {
        for (name, s) in [
            ("nodes", &c.nodes),
            ("leaves", &c.leaves),
            ("prims", &c.prims),
            ("cells", &c.cells),
        ] {
            v.push((format!("counters.{name}.mean"), s.mean, Lower));
            v.push((format!("counters.{name}.p99"), s.p99 as f64, Lower));
        }
    }
    if let Some(l) = &r.lazy {
        v.push((
            "lazy.nodes_materialised_by_rays".into(),
            l.nodes_materialised_by_rays as f64,
            Lower,
        ));
        v.push((
            "lazy.after_all.bytes".into(),
            l.after_all.bytes as f64,
            Lower,
        ));
        v.push((
            "lazy.after_all.refused_at_cap".into(),
            l.after_all.refused_at_cap as f64,
            Lower,
        ));
    }
    for c in &r.agreement {
        v.push((
            format!("agreement.{}.agree_or_tie", c.reference),
            c.verdicts.agree_or_tie_fraction(),
            Higher,
        ));
    }
    if let Some(e) = &r.errors {
        for (name, x) in [
            ("false_miss", e.false_miss),
            ("false_hit", e.false_hit),
            ("wrong_prim", e.wrong_prim),
            ("invalid_hit", e.invalid_hit),
            ("self_hit", e.self_hit),
            ("ulp_max", e.ulp_max),
        ] {
            v.push((format!("errors.{name}"), x as f64, Lower));
        }
    }
    if let Some(b) = &r.bit_exact {
        v.push((
            format!("bit_exact.{}.differing", b.reference),
            b.differing as f64,
            Lower,
        ));
    }
    v
}

/// The time figures of a record: (name, value, noise).
fn time_figures(r: &Record) -> Vec<(String, f64, f64)> {
    let Some(t) = &r.trace else {
        return Vec::new();
    };
    let a = &t.all_threads;
    vec![
        (
            "time_ratio_to_embree".into(),
            t.time_ratio_to_embree,
            t.noise(),
        ),
        (
            "all_threads.time_ratio_to_embree".into(),
            a.time_ratio_to_embree,
            a.noise(),
        ),
    ]
}

/// Classify one figure's move; `None` when it did not move.
#[allow(clippy::too_many_arguments)]
fn judge(
    tier: &'static str,
    subject: &str,
    figure: &str,
    base: f64,
    cur: f64,
    better: Better,
    policy: &TierPolicy,
    noise: Option<f64>,
) -> Option<Moved> {
    if base.to_bits() == cur.to_bits() || (base == cur) {
        return None;
    }
    let change = if base != 0.0 {
        (cur - base) / base.abs()
    } else if cur > 0.0 {
        f64::INFINITY
    } else {
        f64::NEG_INFINITY
    };
    let worse = match better {
        Better::Lower => cur > base,
        Better::Higher => cur < base,
    };
    let tolerance = policy.tolerance_of(figure);
    let verdict = if !worse {
        Verdict::Improved
    } else if change.abs() > tolerance && (cur - base).abs() > policy.floor {
        Verdict::Regressed
    } else {
        Verdict::WithinTolerance
    };
    Some(Moved {
        tier,
        subject: subject.to_string(),
        figure: figure.to_string(),
        baseline: base,
        current: cur,
        change,
        tolerance,
        verdict,
        blocking: policy.blocking,
        noise,
        note: None,
    })
}

/// Compare two run files (tiers 1 and 3).
pub fn compare_runs(base: &RunFile, cur: &RunFile, policy: &Policy) -> Result<GateReport> {
    if base.suite != cur.suite {
        return Err(bad(format!(
            "the baseline is suite {:?}, the current file suite {:?}",
            base.suite, cur.suite
        )));
    }
    for (what, f) in [("baseline", base), ("current file", cur)] {
        if !f.complete {
            return Err(bad(format!(
                "the {what} is incomplete ({} of {} units): finish it with `run --resume`",
                f.done_units.len(),
                f.matrix.len()
            )));
        }
    }
    if base.config != cur.config {
        let keys = crate::run::merge::config_diff(&base.config, &cur.config);
        return Err(bad(format!(
            "the plans differ in: {} — records do not match up; an intended change of the \
             suite updates the baseline (`accel-bench gate --update --current FILE`)",
            keys.join(", ")
        )));
    }
    let index: BTreeMap<String, &Record> = base.records.iter().map(|r| (key(r), r)).collect();
    let cur_index: BTreeMap<String, &Record> = cur.records.iter().map(|r| (key(r), r)).collect();
    let missing: Vec<&String> = index
        .keys()
        .filter(|k| !cur_index.contains_key(*k))
        .collect();
    let extra: Vec<&String> = cur_index
        .keys()
        .filter(|k| !index.contains_key(*k))
        .collect();
    if !missing.is_empty() || !extra.is_empty() {
        return Err(bad(format!(
            "records do not match up: {} only in the baseline (first: {}), {} only in the \
             current file (first: {})",
            missing.len(),
            missing.first().map_or("-", |s| s.as_str()),
            extra.len(),
            extra.first().map_or("-", |s| s.as_str())
        )));
    }
    let mut report = GateReport {
        moved: Vec::new(),
        compared: BTreeMap::new(),
        skipped_tiers: Vec::new(),
    };
    for c in &cur.records {
        let k = key(c);
        let b = index[&k];
        // A record measured in the baseline and skipped now is a regression of its own.
        match (&b.skipped, &c.skipped) {
            (None, Some(why)) => report.moved.push(Moved {
                tier: "exact",
                subject: k.clone(),
                figure: "measured".into(),
                baseline: 1.0,
                current: 0.0,
                change: -1.0,
                tolerance: 0.0,
                verdict: Verdict::Regressed,
                blocking: policy.exact.blocking,
                noise: None,
                note: Some(format!("now skipped: {why}")),
            }),
            (Some(_), None) => report.moved.push(Moved {
                tier: "exact",
                subject: k.clone(),
                figure: "measured".into(),
                baseline: 0.0,
                current: 1.0,
                change: f64::INFINITY,
                tolerance: 0.0,
                verdict: Verdict::Improved,
                blocking: policy.exact.blocking,
                noise: None,
                note: Some("measured now, skipped in the baseline".into()),
            }),
            _ => {}
        }
        let bf: BTreeMap<String, (f64, Better)> = exact_figures(b)
            .into_iter()
            .map(|(n, x, d)| (n, (x, d)))
            .collect();
        for (name, x, dir) in exact_figures(c) {
            *report.compared.entry("exact").or_default() += 1;
            // Bit-exactness is absolute for a structure that promises it.
            if name.starts_with("bit_exact.") && c.accel.exact_contract && x > 0.0 {
                let first = c.bit_exact.as_ref().and_then(|e| e.first);
                report.moved.push(Moved {
                    tier: "exact",
                    subject: k.clone(),
                    figure: name.clone(),
                    baseline: bf.get(&name).map_or(0.0, |v| v.0),
                    current: x,
                    change: f64::INFINITY,
                    tolerance: 0.0,
                    verdict: Verdict::Regressed,
                    blocking: policy.exact.blocking,
                    noise: None,
                    note: Some(format!(
                        "not bit-exact with brute force ({} rays differ, first ray {}): the \
                         structure's contract, whatever the baseline",
                        x,
                        first.map_or("?".into(), |i| i.to_string())
                    )),
                });
                continue;
            }
            if let Some(&(bx, _)) = bf.get(&name) {
                report
                    .moved
                    .extend(judge("exact", &k, &name, bx, x, dir, &policy.exact, None));
            }
        }
        let bt: BTreeMap<String, (f64, f64)> = time_figures(b)
            .into_iter()
            .map(|(n, x, s)| (n, (x, s)))
            .collect();
        for (name, x, noise) in time_figures(c) {
            *report.compared.entry("time").or_default() += 1;
            if let Some(&(bx, bnoise)) = bt.get(&name) {
                let mut m = judge(
                    "time",
                    &k,
                    &name,
                    bx,
                    x,
                    Better::Lower,
                    &policy.time,
                    Some(noise.max(bnoise)),
                );
                // Time moves on every run: report only what crosses both the tolerance and the
                // noise measured (a move smaller than the repeats' own spread says nothing).
                if let Some(mm) = &mut m {
                    let bar = mm.tolerance.max(mm.noise.unwrap_or(0.0));
                    if mm.change.abs() <= bar {
                        m = None;
                    } else if mm.verdict == Verdict::WithinTolerance {
                        mm.verdict = Verdict::Regressed;
                    }
                }
                report.moved.extend(m);
            }
        }
    }
    Ok(report)
}

/// Compare two instruction-count files (tier 2) into `report`.
pub fn compare_instructions(
    base: &serde_json::Value,
    cur: &serde_json::Value,
    policy: &TierPolicy,
    report: &mut GateReport,
) -> Result<()> {
    let workloads =
        |v: &serde_json::Value, what: &str| -> Result<BTreeMap<String, serde_json::Value>> {
            if v["kind"] != "instructions" {
                return Err(bad(format!(
                    "the {what} instruction file is not one (kind {})",
                    v["kind"]
                )));
            }
            let list = v["workloads"]
                .as_array()
                .ok_or_else(|| bad(format!("the {what} instruction file has no workloads")))?;
            Ok(list
                .iter()
                .map(|w| {
                    let k = format!(
                        "{} {}x{} {}",
                        w["scene"].as_str().unwrap_or("?"),
                        w["rays"].as_str().unwrap_or("-"),
                        w["count"],
                        w["spec"].as_str().unwrap_or("?")
                    );
                    (k, w.clone())
                })
                .collect())
        };
    let (b, c) = (workloads(base, "baseline")?, workloads(cur, "current")?);
    if b.keys().ne(c.keys()) {
        let only_b: Vec<&String> = b.keys().filter(|k| !c.contains_key(*k)).collect();
        let only_c: Vec<&String> = c.keys().filter(|k| !b.contains_key(*k)).collect();
        return Err(bad(format!(
            "instruction workloads do not match up: only in the baseline {only_b:?}, only in the \
             current file {only_c:?}"
        )));
    }
    for (k, w) in &c {
        for field in ["build_instructions", "trace_instructions"] {
            let (Some(x), Some(bx)) = (w[field].as_f64(), b[k][field].as_f64()) else {
                continue;
            };
            *report.compared.entry("instructions").or_default() += 1;
            report.moved.extend(judge(
                "instructions",
                k,
                field,
                bx,
                x,
                Better::Lower,
                policy,
                None,
            ));
        }
    }
    Ok(())
}

fn pct(x: f64) -> String {
    if x.is_infinite() {
        if x > 0.0 { "+inf" } else { "-inf" }.to_string()
    } else {
        format!("{:+.2}%", 100.0 * x)
    }
}

fn num(x: f64) -> String {
    if x == x.trunc() && x.abs() < 1e15 {
        format!("{x:.0}")
    } else {
        format!("{x:.6}")
    }
}

/// The gate's table as Markdown (what the commit message of an accepted change quotes).
pub fn table(r: &GateReport) -> String {
    let mut s = String::new();
    if r.moved.is_empty() {
        s.push_str("no figure moved\n");
    } else {
        s.push_str(
            "| tier | record | figure | baseline | current | change | tolerance | noise | verdict |\n\
             |---|---|---|---:|---:|---:|---:|---:|---|\n",
        );
        for m in &r.moved {
            let verdict = match (m.verdict, m.blocking) {
                (Verdict::Regressed, true) => "**REGRESSED**",
                (Verdict::Regressed, false) => "regressed (advisory)",
                (Verdict::WithinTolerance, _) => "worse, within tolerance",
                (Verdict::Improved, _) => "improved",
            };
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} | {} | {}{} |\n",
                m.tier,
                m.subject,
                m.figure,
                num(m.baseline),
                num(m.current),
                pct(m.change),
                pct(m.tolerance).trim_start_matches('+'),
                m.noise.map_or("".into(), |n| format!("{:.0}%", 100.0 * n)),
                verdict,
                m.note.as_ref().map_or(String::new(), |n| format!(": {n}")),
            ));
        }
    }
    let count = |v: Verdict, blocking: Option<bool>| {
        r.moved
            .iter()
            .filter(|m| m.verdict == v && blocking.is_none_or(|b| m.blocking == b))
            .count()
    };
    s.push_str(&format!(
        "\ncompared: {}; regressed: {} blocking, {} advisory; within tolerance: {}; improved: {}\n",
        r.compared
            .iter()
            .map(|(k, v)| format!("{v} {k}"))
            .collect::<Vec<_>>()
            .join(", "),
        count(Verdict::Regressed, Some(true)),
        count(Verdict::Regressed, Some(false)),
        count(Verdict::WithinTolerance, None),
        count(Verdict::Improved, None),
    ));
    for t in &r.skipped_tiers {
        s.push_str(&format!("tier skipped: {t}\n"));
    }
    s
}

/// The baseline as committed: the current file without what the gate does not read (heatmaps,
/// shaded images, the worst-case ray lists of the comparisons).
pub fn baseline_of(cur: &RunFile) -> RunFile {
    let mut b = cur.clone();
    b.heatmaps.clear();
    b.images.clear();
    for r in &mut b.records {
        for c in &mut r.agreement {
            c.worst.clear();
        }
    }
    for e in &mut b.embree_records {
        for c in &mut e.agreement {
            c.worst.clear();
        }
    }
    b
}

fn read_json(path: &Path) -> Result<serde_json::Value> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad(format!("reading {}: {e}", path.display())))?;
    serde_json::from_str(&text).map_err(|e| bad(format!("{}: not JSON: {e}", path.display())))
}

fn gate(a: &GateArgs) -> Result<ExitCode> {
    let policy = Policy::read(&a.policy).map_err(|e| bad(format!("{e:#}")))?;
    let cur = read_run_file(&a.current).map_err(|e| bad(format!("{e:#}")))?;
    let base = match read_run_file(&a.baseline) {
        Ok(b) => Some(b),
        Err(e) if a.update && !a.baseline.exists() => {
            eprintln!("gate --update: no baseline yet ({e:#}); writing one");
            None
        }
        Err(e) => return Err(bad(format!("baseline: {e:#}"))),
    };
    let mut report = match &base {
        Some(b) => match compare_runs(b, &cur, &policy) {
            Ok(r) => r,
            Err(e) if a.update => {
                eprintln!("gate --update: {e:#}; the baseline is replaced");
                GateReport {
                    moved: Vec::new(),
                    compared: BTreeMap::new(),
                    skipped_tiers: vec!["all: the plan changed".into()],
                }
            }
            Err(e) => return Err(e),
        },
        None => GateReport {
            moved: Vec::new(),
            compared: BTreeMap::new(),
            skipped_tiers: vec!["all: no baseline".into()],
        },
    };
    match (&a.baseline_instructions, &a.current_instructions) {
        (Some(bp), Some(cp)) if bp.exists() || !a.update => {
            let (b, c) = (read_json(bp)?, read_json(cp)?);
            compare_instructions(&b, &c, &policy.instructions, &mut report)?;
        }
        (Some(_), Some(_)) => report
            .skipped_tiers
            .push("instructions: no baseline instruction counts yet".into()),
        (None, None) => report
            .skipped_tiers
            .push("instructions: no --baseline-instructions / --current-instructions".into()),
        _ => {
            return Err(bad(
                "give both --baseline-instructions and --current-instructions, or neither".into(),
            ))
        }
    }
    print!("{}", table(&report));
    if let Some(j) = &a.json {
        results::write_json_atomic(j, &report)?;
    }
    if a.update {
        results::write_json_atomic(&a.baseline, &baseline_of(&cur))?;
        eprintln!("gate --update: wrote {}", a.baseline.display());
        if let (Some(bp), Some(cp)) = (&a.baseline_instructions, &a.current_instructions) {
            results::write_json_atomic(bp, &read_json(cp)?)?;
            eprintln!("gate --update: wrote {}", bp.display());
        }
        eprintln!(
            "commit the baseline with the change, and quote the table above in the commit message"
        );
        return Ok(ExitCode::SUCCESS);
    }
    let n = report.blocking_regressions();
    if n > 0 {
        eprintln!(
            "gate: {n} figure(s) regressed in blocking tiers (see the table); an intended change \
             updates the baseline: accel-bench gate --update --current {}",
            a.current.display()
        );
        Ok(ExitCode::from(1))
    } else {
        eprintln!("gate: nothing regressed");
        Ok(ExitCode::SUCCESS)
    }
}

/// Run `gate`: exit 0, 1 or 2 (bad input, with the message).
pub fn main(a: GateArgs) -> ExitCode {
    match gate(&a) {
        Ok(code) => code,
        Err(e) => {
            let kind = if e.downcast_ref::<BadInput>().is_some() {
                "bad input"
            } else {
                "error"
            };
            eprintln!("gate: {kind}: {e:#}");
            ExitCode::from(2)
        }
    }
}
