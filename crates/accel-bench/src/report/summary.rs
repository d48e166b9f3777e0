//! summary.md: the tables of a report — every record with its ratios to Embree (single and all
//! threads) and the noise of the repeats, Embree's modes, errors against exact, break-even, lazy
//! structures, skipped records and the scaling fits.

use super::break_even::{break_even_tables, Panel};
use super::data::{
    array, embree_row, error_figures, pos, rays_label, several_counts, spread, triangles, Row,
};
use super::style::{bytes_label, significant, tick_label};
use crate::figure_table::{markdown_header, markdown_row, markdown_rule, FigureColumn, Heading};
use serde_json::Value;
use std::fmt::Write as _;

/// The lazily built structures' records (`lazy` in the results file): nodes the rays materialised
/// and the build time spent inside tracing.
pub fn lazy_table(s: &mut String, v: &Value) {
    let lazy: Vec<&Value> = v["records"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|r| r["lazy"].is_object())
        .collect();
    if lazy.is_empty() {
        return;
    }
    let _ = writeln!(s, "\n## Lazily built structures\n");
    let _ = writeln!(
        s,
        "Each record builds its own structure; the cold pass is the first trace of the ray set (single thread), timed alone before the warm-up and the repeats. Nodes after all passes include the warm-up, repeats, counter and answer passes.\n"
    );
    let _ = writeln!(
        s,
        "| scene | rays | count | structure | build s | nodes after build | nodes materialised by rays | nodes after all passes | nodes refused at cap | build s in cold pass | cold pass s | warm median s | build + cold s |"
    );
    let _ = writeln!(
        s,
        "|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for r in lazy {
        let l = &r["lazy"];
        let f = |x: &Value| x.as_f64().unwrap_or(f64::NAN);
        let _ = writeln!(
            s,
            "| {} | {} | {} | `{}` | {:.4} | {} | {} | {} | {} | {:.4} | {:.4} | {:.4} | {:.4} |",
            r["scene"]["name"].as_str().unwrap_or("?"),
            r["rays"]["kind"].as_str().unwrap_or("?"),
            r["rays"]["count"],
            r["accel"]["spec"].as_str().unwrap_or("?"),
            f(&r["build"]["seconds"]),
            l["after_build"]["nodes"],
            l["nodes_materialised_by_rays"],
            l["after_all"]["nodes"],
            l["after_all"]["refused_at_cap"],
            f(&l["build_seconds_in_trace"]),
            f(&l["cold_seconds"]),
            f(&r["trace"]["median_seconds"]),
            f(&r["total_seconds_cold"]),
        );
    }
}

/// A ratio cell: two decimals, or `–`.
fn ratio_cell(x: Option<f64>) -> String {
    match x {
        Some(x) if x.is_finite() => format!("{x:.2}"),
        _ => "–".into(),
    }
}

/// A fraction in per cent (`12 %`), or `–`.
fn pct(x: Option<f64>) -> String {
    match x {
        Some(x) if x.is_finite() => format!("{:.0} %", 100.0 * x),
        _ => "–".into(),
    }
}

/// A noise cell: the spread of our repeats and of Embree's, in per cent (`3 % / 12 %`).
fn noise_cell(n: (Option<f64>, Option<f64>)) -> String {
    if n.0.is_none() && n.1.is_none() {
        return "–".into();
    }
    format!("{} / {}", pct(n.0), pct(n.1))
}

/// A number with three significant digits, or `–`.
fn sig3(x: f64) -> String {
    if x.is_finite() && x > 0.0 {
        significant(x, 3)
    } else if x == 0.0 {
        "0".into()
    } else {
        "–".into()
    }
}

/// The whole summary.md of a run results file (without the stress and comparison sections).
pub fn summary(v: &Value, rows: &[Row], panels: &[Panel]) -> String {
    let m = &v["machine"];
    let mut s = String::new();
    let _ = writeln!(s, "# Benchmark summary\n");
    let _ = writeln!(
        s,
        "Machine: {} ({} cores), {}; Embree {} (isa {}, threads {}); git {}; {}. Complete: {}.\n",
        m["cpu"].as_str().unwrap_or("?"),
        m["cores"],
        m["rustc"].as_str().unwrap_or("?"),
        v["embree"]["version"].as_str().unwrap_or("?"),
        v["embree"]["isa"].as_str().unwrap_or("?"),
        v["embree"]["threads"],
        m["git_revision"].as_str().unwrap_or("?"),
        m["date"].as_str().unwrap_or("?"),
        v["complete"],
    );
    let _ = writeln!(s, "Timings are medians of the timed repeats; ratios are to Embree fast measured interleaved on the same rays, single thread and with every thread of the pool. Noise is the spread of the repeats, (max − min) / median, ours / Embree's.\n");
    let _ = writeln!(
        s,
        "| scene | rays | structure | build s | build / Embree | refs / tri | bytes / tri | Mrays/s | time / Embree | noise | all-threads time / Embree | noise | cells | nodes | leaves | prim tests | agree+tie (worst mode) |"
    );
    let _ = writeln!(
        s,
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | `{}` | {} | {:.2} | {:.2} | {} | {:.3} | {:.2} | {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.4} % |",
            r.scene,
            r.rays,
            r.label,
            sig3(r.build_s),
            r.build_ratio,
            r.refs_per_tri,
            r.bytes_per_tri.map_or("–".into(), |b| format!("{b:.1}")),
            r.mrays,
            r.time_ratio,
            noise_cell(r.noise),
            ratio_cell(r.all_ratio),
            noise_cell(r.noise_all),
            r.counters[0],
            r.counters[1],
            r.counters[2],
            r.counters[3],
            100.0 * r.agree_tie
        );
    }
    let _ = writeln!(
        s,
        "\nCounters are means per ray (cells stepped, inner nodes visited, leaves visited, ray/primitive tests); refs / tri is stored references per triangle, bytes / tri the structure's own bytes per triangle.\n"
    );
    peers_section(&mut s, v);
    embree_table(&mut s, v);
    errors_table(&mut s, v);
    break_even_tables(&mut s, panels);
    lazy_table(&mut s, v);
    skipped_table(&mut s, v);
    scaling_table(&mut s, v);
    s
}

/// The peers (third-party crates) of the file, their tolerance contract, every structure's stated
/// caveat, and every failure (a panic caught while building or tracing): findings, not hidden.
fn peers_section(s: &mut String, v: &Value) {
    let mut caveats: Vec<(String, String)> = Vec::new();
    let mut peers: Vec<String> = Vec::new();
    let mut failures: Vec<(String, String, String, String)> = Vec::new();
    for r in array(&v["records"]) {
        let spec = r["accel"]["spec"].as_str().unwrap_or("?").to_string();
        if crate::specs::is_peer(r["accel"]["name"].as_str().unwrap_or(""))
            && !peers.contains(&spec)
        {
            peers.push(spec.clone());
        }
        if let Some(c) = r["accel"]["caveat"].as_str() {
            if !caveats.iter().any(|(s, _)| *s == spec) {
                caveats.push((spec.clone(), c.to_string()));
            }
        }
        if let Some(f) = r["failure"].as_str() {
            failures.push((
                r["scene"]["name"].as_str().unwrap_or("?").to_string(),
                spec.clone(),
                r["rays"]["kind"].as_str().unwrap_or("?").to_string(),
                f.to_string(),
            ));
        }
    }
    if peers.is_empty() && caveats.is_empty() && failures.is_empty() {
        return;
    }
    let _ = writeln!(s, "\n## Peers, caveats and failures\n");
    if !peers.is_empty() {
        let _ = writeln!(
            s,
            "Peers (third-party crates, marked \"(peer, tolerance)\"): {}. Their kernels and traversals differ from brute force's, so they have no exact contract (`exact_contract: false`): their answers are compared with Embree and the exact reference by tolerance (agree, tie, t mismatch, false miss, false hit), never as bit-exact failures.\n",
            peers.iter().map(|p| format!("`{p}`")).collect::<Vec<_>>().join(", ")
        );
    }
    for (spec, c) in &caveats {
        let _ = writeln!(s, "- caveat of `{spec}`: {c}");
    }
    if !failures.is_empty() {
        let _ = writeln!(s, "\n| scene | structure | rays | failure (caught panic) |");
        let _ = writeln!(s, "|---|---|---|---|");
        for (scene, spec, rays, f) in failures {
            let _ = writeln!(
                s,
                "| {scene} | `{spec}` | {rays} | {} |",
                f.replace('|', "\\|")
            );
        }
    }
}

/// Embree's own rows: per scene, ray set and mode, build seconds (one thread and every thread),
/// bytes per triangle, and throughput single-ray, in 8-wide packets and with every thread.
fn embree_table(s: &mut String, v: &Value) {
    let recs: Vec<&Value> = array(&v["embree_records"]).collect();
    if recs.is_empty() {
        return;
    }
    let multi = several_counts(v);
    let threads = recs
        .iter()
        .find_map(|e| e["threads"].as_u64())
        .map_or("all".to_string(), |t| t.to_string());
    let _ = writeln!(s, "\n## Embree's modes\n");
    let _ = writeln!(
        s,
        "Embree's own rows, every mode on the same rays: build on a one-thread device and on a device with every thread; bytes from its memory monitor; Mrays/s for single-ray queries on one thread, 8-wide packets on one thread, and single-ray queries on {threads} threads. time / fast is the mode's single-ray time over Embree fast's (the denominator of every ratio). Noise: (max − min) / median of the single-thread repeats.\n"
    );
    let _ = writeln!(
        s,
        "| scene | rays | mode | build s (1 thread) | build s (all threads) | bytes / tri | Mrays/s | packet8 Mrays/s | all-threads Mrays/s | time / fast | noise |"
    );
    let _ = writeln!(s, "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for e in recs {
        let scene = e["scene"].as_str().unwrap_or("?");
        let kind = e["rays"].as_str().unwrap_or("?");
        let count = e["count"].as_u64();
        let mode = e["mode"].as_str().unwrap_or("?");
        let n = count.map(|c| c as f64);
        let mrays = |t: Option<f64>| match (n, t) {
            (Some(n), Some(t)) => format!("{:.3}", n / t / 1e6),
            _ => "–".into(),
        };
        let fast = embree_row(v, scene, kind, count, "embree");
        let ratio =
            fast.and_then(|f| Some(pos(&e["median_seconds"])? / pos(&f["median_seconds"])?));
        let bytes = pos(&e["build"]["bytes"])
            .zip(pos(&e["triangles"]).or_else(|| triangles(v, scene)))
            .map_or("–".into(), |(b, t)| format!("{:.1}", b / t));
        let _ = writeln!(
            s,
            "| {scene} | {} | {mode} | {} | {} | {bytes} | {} | {} | {} | {} | {} |",
            rays_label(kind, count, multi),
            sig3(e["build"]["seconds"].as_f64().unwrap_or(f64::NAN)),
            sig3(e["build_seconds_all_threads"].as_f64().unwrap_or(f64::NAN)),
            mrays(pos(&e["median_seconds"])),
            mrays(pos(&e["packet8"]["median_seconds"])),
            mrays(pos(&e["all_threads"]["median_seconds"])),
            ratio_cell(ratio),
            pct(spread(e, "")),
        );
    }
}

/// Records that were not measured, with the reason and, for a budget, the figure against the
/// limit; one row per scene, structure and reason, listing its ray sets.
fn skipped_table(s: &mut String, v: &Value) {
    let multi = several_counts(v);
    // (scene, spec, reason, budget cells) → ray sets.
    type Key = (String, String, String, [String; 3]);
    let mut groups: Vec<(Key, Vec<String>)> = Vec::new();
    for r in array(&v["records"]) {
        let Some(why) = r["skipped"].as_str() else {
            continue;
        };
        let b = &r["budget"];
        let budget = if b.is_object() {
            let name = b["budget"].as_str().unwrap_or("?").to_string();
            let fmt = |x: &Value| match (name.as_str(), x.as_f64()) {
                ("bytes", Some(x)) => bytes_label(x),
                ("tris", Some(x)) => format!("{x:.0}"),
                ("build_s" | "trace_s", Some(x)) => format!("{} s", significant(x, 3)),
                (_, Some(x)) => significant(x, 3),
                (_, None) => "?".into(),
            };
            let predicted = if b["predicted"].as_bool() == Some(true) {
                " (predicted)"
            } else {
                ""
            };
            [
                name.clone(),
                format!("{}{predicted}", fmt(&b["figure"])),
                fmt(&b["limit"]),
            ]
        } else {
            ["–".into(), "–".into(), "–".into()]
        };
        let key = (
            r["scene"]["name"].as_str().unwrap_or("?").to_string(),
            r["accel"]["spec"].as_str().unwrap_or("?").to_string(),
            why.to_string(),
            budget,
        );
        let rays = rays_label(
            r["rays"]["kind"].as_str().unwrap_or("?"),
            r["rays"]["count"].as_u64(),
            multi,
        );
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(rays),
            None => groups.push((key, vec![rays])),
        }
    }
    if groups.is_empty() {
        return;
    }
    let n: usize = groups.iter().map(|(_, r)| r.len()).sum();
    let _ = writeln!(s, "\n## Skipped records\n");
    let _ = writeln!(
        s,
        "{n} records were not measured. A budget skip names the budget (`tris`, `build_s`, `bytes`, `trace_s`), the figure measured or predicted, and its limit.\n"
    );
    let _ = writeln!(
        s,
        "| scene | structure | rays | reason | budget | figure | limit |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---:|---:|");
    for ((scene, spec, why, [b, f, l]), rays) in groups {
        let _ = writeln!(
            s,
            "| {scene} | `{spec}` | {} | {} | {b} | {f} | {l} |",
            rays.join(", "),
            why.replace('|', "\\|")
        );
    }
}

/// The scaling series' fitted power laws.
fn scaling_table(s: &mut String, v: &Value) {
    let fits = super::scaling::fits(v);
    if fits.is_empty() {
        return;
    }
    let _ = writeln!(s, "\n## Scaling fits\n");
    let _ = writeln!(
        s,
        "Least-squares fits of value ≈ c · N^exponent in log-log over each scaling series (N: scene triangles), drawn in `build_scaling.svg`, `trace_scaling.svg` and `memory_scaling.svg`.\n"
    );
    let _ = writeln!(
        s,
        "| series | member | metric | exponent | r² | c | points (N: value) |"
    );
    let _ = writeln!(s, "|---|---|---|---:|---:|---:|---|");
    for f in fits {
        let pts: Vec<String> = f
            .points
            .iter()
            .map(|(n, y)| format!("{n}: {}", significant(*y, 3)))
            .collect();
        let _ = writeln!(
            s,
            "| {} | `{}` | {} | {:.3} | {:.3} | {} | {} |",
            f.series,
            f.member,
            f.metric,
            f.exponent,
            f.r2,
            tick_label(f.coefficient),
            pts.join(", ")
        );
    }
}

/// The figure columns of the errors table (after scene, rays and tracer).
const ERROR_COLUMNS: &[Heading] = &[
    (FigureColumn::Rays, "rays", 0),
    (FigureColumn::FalseMiss, "false miss", 0),
    (FigureColumn::FalseHit, "false hit", 0),
    (FigureColumn::WrongPrim, "wrong prim", 0),
    (FigureColumn::Neighbour, "neighbour", 0),
    (FigureColumn::InvalidHit, "invalid", 0),
    (FigureColumn::TOutside, "t outside", 0),
    (FigureColumn::SelfHit, "self-hit", 0),
    (FigureColumn::UlpMean, "mean ULP", 0),
    (FigureColumn::UlpP99, "p99 ULP", 0),
    (FigureColumn::UlpMax, "max ULP", 0),
];

/// The error figures against the exact reference, per structure and Embree mode (runs with `--exact`).
pub fn errors_table(s: &mut String, v: &Value) {
    let mut lines = Vec::new();
    let row = |scene: &str, rays: &str, tracer: &str, e: &Value| {
        format!(
            "| {scene} | {rays} | `{tracer}` | {} |",
            markdown_row(ERROR_COLUMNS, &error_figures(e), "–")
        )
    };
    let multi = several_counts(v);
    for r in v["records"].as_array().into_iter().flatten() {
        if r["errors"].is_object() {
            lines.push(row(
                r["scene"]["name"].as_str().unwrap_or("?"),
                &rays_label(
                    r["rays"]["kind"].as_str().unwrap_or("?"),
                    r["rays"]["count"].as_u64(),
                    multi,
                ),
                r["accel"]["spec"].as_str().unwrap_or("?"),
                &r["errors"],
            ));
        }
    }
    for e in v["embree_records"].as_array().into_iter().flatten() {
        if e["errors"].is_object() {
            lines.push(row(
                e["scene"].as_str().unwrap_or("?"),
                &rays_label(
                    e["rays"].as_str().unwrap_or("?"),
                    e["count"].as_u64(),
                    multi,
                ),
                e["mode"].as_str().unwrap_or("?"),
                &e["errors"],
            ));
        }
    }
    if lines.is_empty() {
        return;
    }
    let _ = writeln!(s, "\n## Errors against the exact reference\n");
    let _ = writeln!(
        s,
        "Exact: closed triangles, exact t compared with the ray's interval and rounded to nearest f32. A wrong primitive is a triangle farther than the exact closest (or not hit at all) at another t; a neighbour has the exact t but names a triangle exact says is just missed (a shared edge resolved to the other side); invalid hits name a triangle the ray does not hit in its interval (t outside: the line crosses it, but at an exact t outside the interval); self-hits are invalid hits on the triangle a secondary ray leaves from.\n"
    );
    let _ = writeln!(
        s,
        "| scene | rays | tracer | {} |",
        markdown_header(ERROR_COLUMNS)
    );
    let _ = writeln!(s, "|---|---|---|{}", markdown_rule(ERROR_COLUMNS));
    for l in lines {
        let _ = writeln!(s, "{l}");
    }
}
