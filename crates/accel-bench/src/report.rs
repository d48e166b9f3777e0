//! `accel-bench report`: SVG plots and a Markdown summary drawn only from a results file, so any
//! old run can be re-drawn.

use anyhow::{bail, Context, Result};
use clap::Args;
use plotters::prelude::*;
use serde_json::Value;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `report`.
#[derive(Args, Debug)]
pub struct ReportArgs {
    /// Results file written by `accel-bench run`.
    #[arg(long, default_value = "reports/results.json")]
    pub results: PathBuf,
    /// Output folder for the plots and summary.
    #[arg(long, default_value = "reports")]
    pub out: PathBuf,
    /// A results file of `accel-bench stress` to draw too (a heatmap and a section of
    /// summary.md); `--results` may itself be a stress file.
    #[arg(long, value_name = "FILE")]
    pub stress: Option<PathBuf>,
}

/// One measured record, as read back from the file.
struct Row {
    scene: String,
    /// Ray kind, with the count when the file holds several counts (labels and tables).
    rays: String,
    /// Ray kind.
    kind: String,
    /// Rays in the ray set.
    count: Option<u64>,
    /// Build plus trace seconds (`total_seconds_cold`), when the file has it.
    total_cold: Option<f64>,
    spec: String,
    time_ratio: f64,
    mrays: f64,
    build_s: f64,
    disagree_ppm: f64,
    agree_tie: f64,
    /// Build seconds over Embree's (fast mode, same run) build seconds on the same scene.
    build_ratio: f64,
    /// References per triangle.
    refs_per_tri: f64,
    /// Mean per-ray counters: cells stepped, inner nodes, leaves, primitive tests.
    counters: [f64; 4],
    /// Against the exact reference (runs with `--exact`): wrong answers per million rays, and the
    /// mean t error in ULPs.
    exact: Option<(f64, f64)>,
}

/// Error figures of a record against exact: (wrong answers in ppm, mean ULP error).
fn exact_errors(e: &Value) -> Option<(f64, f64)> {
    Some((e["error_rate"].as_f64()? * 1e6, e["ulp_mean"].as_f64()?))
}

/// Whether the records of a results file have more than one ray count.
fn several_counts(v: &Value) -> bool {
    let mut counts: Vec<u64> = v["records"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|r| r["rays"]["count"].as_u64())
        .collect();
    counts.sort_unstable();
    counts.dedup();
    counts.len() > 1
}

/// A ray set's label: its kind, and its count when the file has several (`diffuse ×1000`).
fn rays_label(kind: &str, count: Option<u64>, several: bool) -> String {
    match count {
        Some(n) if several => format!("{kind} ×{n}"),
        _ => kind.to_string(),
    }
}

fn rows(v: &Value) -> Result<Vec<Row>> {
    let recs = v["records"]
        .as_array()
        .context("results file has no \"records\" array")?;
    let multi = several_counts(v);
    let embree_build = |scene: &str| -> f64 {
        v["embree_records"]
            .as_array()
            .into_iter()
            .flatten()
            .find(|e| e["scene"].as_str() == Some(scene) && e["mode"].as_str() == Some("embree"))
            .and_then(|e| e["build"]["seconds"].as_f64())
            .unwrap_or(f64::NAN)
    };
    let mut out = Vec::new();
    for r in recs {
        if !r["skipped"].is_null() || r["trace"].is_null() {
            continue;
        }
        let worst = r["agreement"]
            .as_array()
            .map(|a| {
                a.iter()
                    .filter_map(|c| {
                        let v = &c["verdicts"];
                        let get = |k: &str| v[k].as_f64().unwrap_or(0.0);
                        let n = get("agree")
                            + get("tie")
                            + get("t_mismatch")
                            + get("false_miss")
                            + get("false_hit");
                        (n > 0.0).then(|| (get("agree") + get("tie")) / n)
                    })
                    .fold(1.0, f64::min)
            })
            .unwrap_or(1.0);
        let kind = r["rays"]["kind"].as_str().unwrap_or("?").to_string();
        let count = r["rays"]["count"].as_u64();
        out.push(Row {
            scene: r["scene"]["name"].as_str().unwrap_or("?").to_string(),
            rays: rays_label(&kind, count, multi),
            kind,
            count,
            total_cold: r["total_seconds_cold"].as_f64(),
            // A structure without the exact contract (`kdtree:exact=false`) is marked in every
            // table and legend, so its errors are read as the measured price of exactness.
            spec: {
                let spec = r["accel"]["spec"].as_str().unwrap_or("?");
                if r["accel"]["exact_contract"].as_bool() == Some(false) {
                    format!("{spec} (inexact)")
                } else {
                    spec.to_string()
                }
            },
            time_ratio: r["trace"]["time_ratio_to_embree"]
                .as_f64()
                .unwrap_or(f64::NAN),
            mrays: r["trace"]["mrays_per_s"].as_f64().unwrap_or(f64::NAN),
            build_s: r["build"]["seconds"].as_f64().unwrap_or(f64::NAN),
            disagree_ppm: (1.0 - worst) * 1e6,
            agree_tie: worst,
            build_ratio: r["build"]["seconds"].as_f64().unwrap_or(f64::NAN)
                / embree_build(r["scene"]["name"].as_str().unwrap_or("?")),
            refs_per_tri: r["build"]["references"].as_f64().unwrap_or(f64::NAN)
                / r["scene"]["triangles"].as_f64().unwrap_or(f64::NAN),
            counters: ["cells", "nodes", "leaves", "prims"]
                .map(|k| r["counters"][k]["mean"].as_f64().unwrap_or(f64::NAN)),
            exact: exact_errors(&r["errors"]),
        });
    }
    Ok(out)
}

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// Grouped bars of time/Embree (log scale) per scene × ray set, one bar per structure.
fn ratio_chart(rows: &[Row], machine: &str, path: &Path) -> Result<()> {
    let mut groups: Vec<String> = Vec::new();
    let mut specs: Vec<String> = Vec::new();
    for r in rows {
        let g = format!("{}/{}", r.scene, r.rays);
        if !groups.contains(&g) {
            groups.push(g);
        }
        if !specs.contains(&r.spec) {
            specs.push(r.spec.clone());
        }
    }
    let finite: Vec<f64> = rows
        .iter()
        .map(|r| r.time_ratio)
        .filter(|x| x.is_finite() && *x > 0.0)
        .collect();
    if finite.is_empty() {
        bail!("no timed records to plot");
    }
    let lo = finite
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
        .min(0.5)
        / 1.5;
    let hi = finite.iter().copied().fold(0.0, f64::max).max(2.0) * 1.5;
    let width = (groups.len() as u32 * 18 * specs.len().max(1) as u32).clamp(900, 4000);
    let root = SVGBackend::new(path, (width, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "single-thread trace time / Embree 4 rtcIntersect1 (lower is better) — {machine}"
            ),
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(150)
        .y_label_area_size(60)
        .build_cartesian_2d(0f64..groups.len() as f64, (lo..hi).log_scale())?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .y_desc("time ratio to Embree (log)")
        .draw()?;
    // Group labels centred under each group, rotated, drawn in pixel space below the plot area.
    let label_font = ("sans-serif", 11)
        .into_font()
        .transform(FontTransform::Rotate90);
    for (i, g) in groups.iter().enumerate() {
        let (px, py) = chart.backend_coord(&(i as f64 + 0.5, lo));
        root.draw(&Text::new(g.clone(), (px - 6, py + 6), label_font.clone()))?;
    }
    let k = specs.len().max(1) as f64;
    for (si, spec) in specs.iter().enumerate() {
        let color = COLORS[si % COLORS.len()];
        let bars = rows
            .iter()
            .filter(|r| &r.spec == spec && r.time_ratio.is_finite())
            .map(|r| {
                let gi = groups
                    .iter()
                    .position(|g| *g == format!("{}/{}", r.scene, r.rays))
                    .unwrap() as f64;
                let x0 = gi + 0.1 + 0.8 * si as f64 / k;
                Rectangle::new([(x0, lo), (x0 + 0.8 / k, r.time_ratio)], color.filled())
            });
        chart
            .draw_series(bars)?
            .label(spec.clone())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], color.filled()));
    }
    chart.draw_series(LineSeries::new(
        [(0.0, 1.0), (groups.len() as f64, 1.0)],
        BLACK.stroke_width(1),
    ))?;
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

/// One point of the run-time-against-error plot.
struct Point {
    /// Structure spec or Embree mode (the legend entry).
    tracer: String,
    /// Single-thread trace time over Embree fast's, same run.
    time_ratio: f64,
    /// The error figures (one per panel).
    y: Vec<f64>,
}

/// Points of every timed record, plus Embree's own modes (robust timed against fast) when the
/// run has error figures against exact.
fn error_points(v: &Value, rows: &[Row]) -> (Vec<Point>, Vec<&'static str>) {
    let with_exact = rows.iter().any(|r| r.exact.is_some());
    if !with_exact {
        let pts = rows
            .iter()
            .map(|r| Point {
                tracer: r.spec.clone(),
                time_ratio: r.time_ratio,
                y: vec![r.disagree_ppm],
            })
            .collect();
        return (pts, vec!["rays not agree/tie vs worst Embree mode (ppm)"]);
    }
    let mut pts: Vec<Point> = rows
        .iter()
        .filter_map(|r| {
            let (e, u) = r.exact?;
            Some(Point {
                tracer: r.spec.clone(),
                time_ratio: r.time_ratio,
                y: vec![e, u],
            })
        })
        .collect();
    let embree: Vec<&Value> = v["embree_records"]
        .as_array()
        .into_iter()
        .flatten()
        .collect();
    for e in &embree {
        let Some((err, ulp)) = exact_errors(&e["errors"]) else {
            continue;
        };
        let fast = embree.iter().find(|f| {
            f["scene"] == e["scene"]
                && f["rays"] == e["rays"]
                && f["count"] == e["count"]
                && f["mode"] == "embree"
        });
        let (Some(t), Some(tf)) = (
            e["median_seconds"].as_f64(),
            fast.and_then(|f| f["median_seconds"].as_f64()),
        ) else {
            continue;
        };
        pts.push(Point {
            tracer: e["mode"].as_str().unwrap_or("embree").to_string(),
            time_ratio: t / tf,
            y: vec![err, ulp],
        });
    }
    (
        pts,
        vec![
            "wrong answers vs exact (ppm of rays)",
            "mean |t − t_exact| (ULP)",
        ],
    )
}

/// Scatter of run time (ratio to Embree) against error: against the exact reference (wrong
/// answers and mean ULP error, one panel each) when the run has it, else disagreements with Embree.
fn time_vs_error(v: &Value, rows: &[Row], machine: &str, path: &Path) -> Result<()> {
    let (points, panels) = error_points(v, rows);
    let finite: Vec<&Point> = points
        .iter()
        .filter(|p| p.time_ratio.is_finite() && p.time_ratio > 0.0)
        .collect();
    if finite.is_empty() {
        bail!("no timed records to plot");
    }
    let mut tracers: Vec<&str> = Vec::new();
    for p in &finite {
        if !tracers.contains(&p.tracer.as_str()) {
            tracers.push(&p.tracer);
        }
    }
    let lo = finite
        .iter()
        .map(|p| p.time_ratio)
        .fold(f64::INFINITY, f64::min)
        / 1.5;
    let hi = finite.iter().map(|p| p.time_ratio).fold(0.0, f64::max) * 1.5;
    let width = 900 * panels.len() as u32 / if panels.len() > 1 { 2 } else { 1 };
    let root = SVGBackend::new(path, (width.max(900), 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let (title, body) = root.split_vertically(40);
    title.draw(&Text::new(
        format!("run time against error, per scene × ray set — {machine}"),
        (12, 12),
        ("sans-serif", 18),
    ))?;
    let areas = body.split_evenly((1, panels.len()));
    for (k, (area, ydesc)) in areas.iter().zip(&panels).enumerate() {
        let ymax = finite
            .iter()
            .map(|p| p.y[k])
            .filter(|y| y.is_finite())
            .fold(0.0, f64::max)
            .max(if k == 0 { 100.0 } else { 1.0 })
            * 1.1;
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d((lo..hi).log_scale(), 0f64..ymax)?;
        chart
            .configure_mesh()
            .x_desc("single-thread trace time / Embree fast (log)")
            .y_desc(*ydesc)
            .draw()?;
        let ours: Vec<&&str> = tracers
            .iter()
            .filter(|t| !t.starts_with("embree"))
            .collect();
        for (si, tracer) in ours.iter().enumerate() {
            let color = COLORS[si % COLORS.len()];
            let series = finite
                .iter()
                .filter(|p| p.tracer == ***tracer && p.y[k].is_finite())
                .map(|p| Circle::new((p.time_ratio, p.y[k]), 4, color.filled()));
            let drawn = chart.draw_series(series)?;
            if k == 0 {
                drawn
                    .label(tracer.to_string())
                    .legend(move |(x, y)| Circle::new((x + 5, y), 4, color.filled()));
            }
        }
        // Embree's own modes: black and grey triangles, so they never share a colour with ours.
        for (mode, color) in [
            ("embree", BLACK),
            ("embree-robust", RGBColor(110, 110, 110)),
        ] {
            if !tracers.contains(&mode) {
                continue;
            }
            let series = finite
                .iter()
                .filter(|p| p.tracer == mode && p.y[k].is_finite())
                .map(|p| TriangleMarker::new((p.time_ratio, p.y[k]), 5, color.filled()));
            let drawn = chart.draw_series(series)?;
            if k == 0 {
                drawn
                    .label(mode)
                    .legend(move |(x, y)| TriangleMarker::new((x + 5, y), 5, color.filled()));
            }
        }
        if k == 0 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()?;
        }
    }
    root.present()?;
    Ok(())
}

/// One (scene, ray kind) panel of the break-even plot.
struct Panel {
    scene: String,
    kind: String,
    /// Per tracer (our specs in order of appearance, then Embree's modes): (rays, build + trace
    /// seconds), by increasing count.
    series: Vec<(String, Vec<(u64, f64)>)>,
}

/// The break-even panels: every (scene, ray kind) whose records (ours, with `total_seconds_cold`)
/// cover at least two counts. Embree's series is its build plus its median trace per count.
fn break_even_panels(v: &Value, rows: &[Row]) -> Vec<Panel> {
    let mut panels: Vec<Panel> = Vec::new();
    for r in rows {
        let (Some(n), Some(t)) = (r.count, r.total_cold) else {
            continue;
        };
        if !(t.is_finite() && t > 0.0) {
            continue;
        }
        let i = match panels
            .iter()
            .position(|p| p.scene == r.scene && p.kind == r.kind)
        {
            Some(i) => i,
            None => {
                panels.push(Panel {
                    scene: r.scene.clone(),
                    kind: r.kind.clone(),
                    series: Vec::new(),
                });
                panels.len() - 1
            }
        };
        let series = &mut panels[i].series;
        match series.iter_mut().find(|(s, _)| *s == r.spec) {
            Some((_, pts)) => pts.push((n, t)),
            None => series.push((r.spec.clone(), vec![(n, t)])),
        }
    }
    panels.retain(|p| {
        let mut counts: Vec<u64> = p
            .series
            .iter()
            .flat_map(|(_, pts)| pts.iter().map(|&(n, _)| n))
            .collect();
        counts.sort_unstable();
        counts.dedup();
        counts.len() >= 2
    });
    for p in &mut panels {
        for mode in ["embree", "embree-robust"] {
            let pts: Vec<(u64, f64)> = v["embree_records"]
                .as_array()
                .into_iter()
                .flatten()
                .filter(|e| {
                    e["scene"].as_str() == Some(p.scene.as_str())
                        && e["rays"].as_str() == Some(p.kind.as_str())
                        && e["mode"] == mode
                })
                .filter_map(|e| {
                    let t = e["build"]["seconds"].as_f64()? + e["median_seconds"].as_f64()?;
                    (t.is_finite() && t > 0.0).then_some((e["count"].as_u64()?, t))
                })
                .collect();
            if !pts.is_empty() {
                p.series.push((mode.to_string(), pts));
            }
        }
        for (_, pts) in &mut p.series {
            pts.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        }
    }
    panels
}

/// A log axis label for a ray count: `2e4` from 1000 on when the mantissa is whole, else the
/// integer.
fn count_label(x: f64) -> String {
    let e = x.log10().floor();
    let m = x / 10f64.powf(e);
    if e >= 3.0 && (m - m.round()).abs() <= 1e-6 {
        format!("{}e{e}", m.round())
    } else {
        format!("{x:.0}")
    }
}

/// `x` with `digits` significant digits in fixed notation (`0.001272`, `12.3`).
fn significant(x: f64, digits: i32) -> String {
    if !(x.is_finite() && x > 0.0) {
        return format!("{x}");
    }
    let decimals = (digits - 1 - x.log10().floor() as i32).max(0) as usize;
    format!("{x:.decimals$}")
}

/// A log axis label for seconds: two significant digits, trailing zeros dropped.
fn seconds_label(y: f64) -> String {
    let t = significant(y, 2);
    if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    }
}

/// Tick values of a log axis over `[lo, hi]`: 1, 2, 5 × 10^k, or only the powers of ten when the
/// range spans more than three decades.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let wide = hi / lo > 1e3;
    let mut v = Vec::new();
    let mut e = lo.log10().floor() as i32;
    while 10f64.powi(e) <= hi {
        for m in [1.0, 2.0, 5.0] {
            let t = m * 10f64.powi(e);
            if (m == 1.0 || !wide) && t >= lo && t <= hi {
                v.push(t);
            }
        }
        e += 1;
    }
    v
}

/// Log-log plot of build + trace seconds against the number of rays, one panel per
/// (scene, ray kind) of `panels`, one line per structure spec and Embree mode.
fn break_even_chart(panels: &[Panel], machine: &str, path: &Path) -> Result<()> {
    let cols = panels.len().clamp(1, 3);
    let nrows = panels.len().div_ceil(cols);
    let root =
        SVGBackend::new(path, (620 * cols as u32, 460 * nrows as u32 + 40)).into_drawing_area();
    root.fill(&WHITE)?;
    let (title, body) = root.split_vertically(40);
    title.draw(&Text::new(
        format!(
            "build + trace time against rays (lazy structures: build + cold first pass), log-log — {machine}"
        ),
        (12, 12),
        ("sans-serif", 18),
    ))?;
    // One colour per structure spec across all panels.
    let mut ours: Vec<&str> = Vec::new();
    for p in panels {
        for (t, _) in &p.series {
            if !t.starts_with("embree") && !ours.contains(&t.as_str()) {
                ours.push(t);
            }
        }
    }
    let areas = body.split_evenly((nrows, cols));
    for (area, p) in areas.iter().zip(panels) {
        let pts = || p.series.iter().flat_map(|(_, v)| v.iter());
        let xlo = pts().map(|&(n, _)| n as f64).fold(f64::INFINITY, f64::min) / 1.5;
        let xhi = pts().map(|&(n, _)| n as f64).fold(0.0, f64::max) * 1.5;
        let ylo = pts().map(|&(_, t)| t).fold(f64::INFINITY, f64::min) / 1.5;
        // Head room above the highest point for the legend (upper left).
        let yhi = pts().map(|&(_, t)| t).fold(0.0, f64::max) * 4.0;
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{} — {} rays", p.scene, p.kind), ("sans-serif", 15))
            .margin(10)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(
                (xlo..xhi).log_scale().with_key_points(log_ticks(xlo, xhi)),
                (ylo..yhi).log_scale().with_key_points(log_ticks(ylo, yhi)),
            )?;
        chart
            .configure_mesh()
            .x_desc("rays in the ray set (log)")
            .y_desc("build + trace seconds (log)")
            .x_label_formatter(&|x| count_label(*x))
            .y_label_formatter(&|y| seconds_label(*y))
            .draw()?;
        for (tracer, pts) in &p.series {
            let xy: Vec<(f64, f64)> = pts.iter().map(|&(n, t)| (n as f64, t)).collect();
            let embree = match tracer.as_str() {
                "embree" => Some(BLACK),
                "embree-robust" => Some(RGBColor(110, 110, 110)),
                _ => None,
            };
            let color = embree.unwrap_or_else(|| {
                let i = ours.iter().position(|t| t == tracer).unwrap_or(0);
                COLORS[i % COLORS.len()]
            });
            let line = chart.draw_series(LineSeries::new(xy.clone(), color.stroke_width(2)))?;
            if embree.is_some() {
                line.label(tracer.clone()).legend(move |(x, y)| {
                    EmptyElement::at((x + 8, y))
                        + PathElement::new(vec![(-8, 0), (8, 0)], color.stroke_width(2))
                        + TriangleMarker::new((0, 0), 4, color.filled())
                });
                chart.draw_series(
                    xy.iter()
                        .map(|&q| TriangleMarker::new(q, 5, color.filled())),
                )?;
            } else {
                line.label(tracer.clone()).legend(move |(x, y)| {
                    EmptyElement::at((x + 8, y))
                        + PathElement::new(vec![(-8, 0), (8, 0)], color.stroke_width(2))
                        + Circle::new((0, 0), 3, color.filled())
                });
                chart.draw_series(xy.iter().map(|&q| Circle::new(q, 4, color.filled())))?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// The break-even section of summary.md: per panel, build + trace seconds per tracer and count.
fn break_even_tables(s: &mut String, panels: &[Panel]) {
    if panels.is_empty() {
        return;
    }
    let _ = writeln!(s, "\n## Break-even: build + trace against rays\n");
    let _ = writeln!(
        s,
        "Seconds of the build plus one trace of the ray set, single thread: for a lazily built structure its build and its first (cold) pass, which includes the splits the rays caused (a fresh build per record); for every other structure and Embree the build and the warm median trace (`total_seconds_cold`; Embree: build + median). Drawn in `break_even.svg`.\n"
    );
    for p in panels {
        let mut counts: Vec<u64> = p
            .series
            .iter()
            .flat_map(|(_, pts)| pts.iter().map(|&(n, _)| n))
            .collect();
        counts.sort_unstable();
        counts.dedup();
        let _ = writeln!(s, "### {}, {} rays\n", p.scene, p.kind);
        let head: Vec<String> = counts.iter().map(|n| n.to_string()).collect();
        let _ = writeln!(s, "| structure | {} |", head.join(" | "));
        let _ = writeln!(s, "|---|{}", "---:|".repeat(counts.len()));
        for (tracer, pts) in &p.series {
            let cells: Vec<String> = counts
                .iter()
                .map(|n| {
                    pts.iter()
                        .find(|(m, _)| m == n)
                        .map_or("–".to_string(), |&(_, t)| significant(t, 4))
                })
                .collect();
            let name = if tracer.starts_with("embree") {
                tracer.clone()
            } else {
                format!("`{tracer}`")
            };
            let _ = writeln!(s, "| {name} | {} |", cells.join(" | "));
        }
        let _ = writeln!(s);
    }
}

/// The lazily built structures' records (`lazy` in the results file): nodes the rays materialised
/// and the build time spent inside tracing.
fn lazy_table(s: &mut String, v: &Value) {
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

fn summary(v: &Value, rows: &[Row], panels: &[Panel]) -> String {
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
    let _ = writeln!(s, "Timings are single-thread medians; ratios are to Embree measured interleaved in the same run.\n");
    let _ = writeln!(
        s,
        "| scene | rays | structure | build s | build / Embree | refs / tri | Mrays/s | time / Embree | cells | nodes | leaves | prim tests | agree+tie (worst mode) |"
    );
    let _ = writeln!(
        s,
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | `{}` | {:.3} | {:.2} | {:.2} | {:.3} | {:.2} | {:.1} | {:.1} | {:.1} | {:.1} | {:.4} % |",
            r.scene,
            r.rays,
            r.spec,
            r.build_s,
            r.build_ratio,
            r.refs_per_tri,
            r.mrays,
            r.time_ratio,
            r.counters[0],
            r.counters[1],
            r.counters[2],
            r.counters[3],
            100.0 * r.agree_tie
        );
    }
    let _ = writeln!(
        s,
        "\nCounters are means per ray (cells stepped, inner nodes visited, leaves visited, ray/primitive tests); refs / tri is stored references per triangle.\n"
    );
    errors_table(&mut s, v);
    break_even_tables(&mut s, panels);
    lazy_table(&mut s, v);
    let mut skipped: BTreeMap<String, usize> = BTreeMap::new();
    for r in v["records"].as_array().into_iter().flatten() {
        if let Some(why) = r["skipped"].as_str() {
            *skipped.entry(why.to_string()).or_default() += 1;
        }
    }
    if !skipped.is_empty() {
        let _ = writeln!(s, "\nSkipped records:\n");
        for (why, n) in skipped {
            let _ = writeln!(s, "- {why} ({n} records)");
        }
    }
    s
}

/// The error figures against the exact reference, per structure and Embree mode (runs with `--exact`).
fn errors_table(s: &mut String, v: &Value) {
    let mut lines = Vec::new();
    let row = |scene: &str, rays: &str, tracer: &str, e: &Value| {
        let n = |k: &str| e[k].as_u64().unwrap_or(0);
        let self_hit = if n("secondary_rays") > 0 {
            n("self_hit").to_string()
        } else {
            "–".into()
        };
        format!(
            "| {scene} | {rays} | `{tracer}` | {} | {} | {} | {} | {} | {} | {} | {} | {:.3} | {} | {} |",
            n("rays"),
            n("false_miss"),
            n("false_hit"),
            n("wrong_prim"),
            n("neighbour"),
            n("invalid_hit"),
            n("t_outside"),
            self_hit,
            e["ulp_mean"].as_f64().unwrap_or(f64::NAN),
            n("ulp_p99"),
            n("ulp_max")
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
        "| scene | rays | tracer | rays | false miss | false hit | wrong prim | neighbour | invalid | t outside | self-hit | mean ULP | p99 ULP | max ULP |"
    );
    let _ = writeln!(
        s,
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for l in lines {
        let _ = writeln!(s, "{l}");
    }
}

fn read_results(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading results file {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is not valid JSON", path.display()))
}

/// Draw the report of a run results file and/or a stress results file (either may be the stress
/// file alone); returns the files written.
pub fn draw_with(results: &Path, stress: Option<&Path>, out: &Path) -> Result<Vec<PathBuf>> {
    let v = read_results(results)?;
    let mut written = draw_files(&v, results, stress, out)?;
    let p = out.join("index.html");
    crate::results::write_text_atomic(&p, &index_html(&v, results, out, &written))?;
    written.push(p);
    Ok(written)
}

/// Escape text for HTML.
fn html_escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// `index.html`: the machine and date of the run, every plot and image written (relative links,
/// so the folder can be moved or served as it is), and the summary inline.
fn index_html(v: &Value, results: &Path, out: &Path, written: &[PathBuf]) -> String {
    let rel = |p: &Path| {
        p.strip_prefix(out)
            .unwrap_or(p)
            .to_string_lossy()
            .replace('\\', "/")
    };
    let m = &v["machine"];
    let field = |k: &str| html_escape(m[k].as_str().unwrap_or("?"));
    let mut h = String::new();
    let _ = writeln!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>accel-bench report: {}</title>\n<style>body{{font-family:sans-serif;max-width:1500px;margin:1em auto;padding:0 1em}}img{{max-width:100%;border:1px solid #ccc}}figure{{margin:1.5em 0}}pre{{background:#f6f6f6;padding:1em;overflow-x:auto;font-size:12px}}</style>\n</head>\n<body>",
        html_escape(&results.display().to_string())
    );
    let _ = writeln!(
        h,
        "<h1>accel-bench report</h1>\n<p>Results file <code>{}</code> (kind <code>{}</code>), run on {} ({} cores, host {}), {}, git {}; Embree {} ({}).</p>",
        html_escape(&results.display().to_string()),
        html_escape(v["kind"].as_str().unwrap_or("?")),
        field("cpu"),
        m["cores"],
        field("host"),
        field("date"),
        field("git_revision"),
        html_escape(v["embree"]["version"].as_str().unwrap_or("?")),
        html_escape(v["embree"]["isa"].as_str().unwrap_or("?")),
    );
    let images: Vec<&PathBuf> = written
        .iter()
        .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("svg" | "png")))
        .collect();
    let _ = writeln!(h, "<h2>Plots</h2>\n<ul>");
    for p in &images {
        let r = html_escape(&rel(p));
        let _ = writeln!(h, "<li><a href=\"#{r}\">{r}</a></li>");
    }
    let _ = writeln!(h, "</ul>");
    for p in &images {
        let r = html_escape(&rel(p));
        let _ = writeln!(
            h,
            "<figure id=\"{r}\"><a href=\"{r}\"><img src=\"{r}\" alt=\"{r}\"></a><figcaption>{r}</figcaption></figure>"
        );
    }
    for p in written
        .iter()
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("md"))
    {
        let r = html_escape(&rel(p));
        let text = std::fs::read_to_string(p).unwrap_or_default();
        let _ = writeln!(
            h,
            "<h2><a href=\"{r}\">{r}</a></h2>\n<pre>{}</pre>",
            html_escape(&text)
        );
    }
    let _ = writeln!(h, "</body>\n</html>");
    h
}

/// Draw every plot and the summary (without `index.html`).
fn draw_files(
    v: &Value,
    results: &Path,
    stress: Option<&Path>,
    out: &Path,
) -> Result<Vec<PathBuf>> {
    if v["kind"] == "stress" {
        let (md, mut written) = crate::stress::draw(v, out)?;
        let p = out.join("summary.md");
        crate::results::write_text_atomic(&p, &md)?;
        written.push(p);
        return Ok(written);
    }
    let mut written = draw_run(v, results, out)?;
    if let Some(sp) = stress {
        let sv = read_results(sp)?;
        if sv["kind"] != "stress" {
            bail!(
                "{} is not a results file of `accel-bench stress` (kind = {})",
                sp.display(),
                sv["kind"]
            );
        }
        let (md, w) = crate::stress::draw(&sv, out)?;
        let p = out.join("summary.md");
        let mut text = std::fs::read_to_string(&p).unwrap_or_default();
        text.push('\n');
        text.push_str(&md);
        crate::results::write_text_atomic(&p, &text)?;
        written.extend(w);
    }
    Ok(written)
}

fn draw_run(v: &Value, results: &Path, out: &Path) -> Result<Vec<PathBuf>> {
    if v["kind"] != "run" {
        bail!(
            "{} is not a results file of `accel-bench run` (kind = {})",
            results.display(),
            v["kind"]
        );
    }
    let rows = rows(v)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let machine = format!(
        "{}, {} cores, Embree {}",
        v["machine"]["cpu"].as_str().unwrap_or("?"),
        v["machine"]["cores"],
        v["embree"]["version"].as_str().unwrap_or("?")
    );
    let mut written = Vec::new();
    let panels = break_even_panels(v, &rows);
    let md = out.join("summary.md");
    crate::results::write_text_atomic(&md, &summary(v, &rows, &panels))?;
    written.push(md);
    if !rows.is_empty() {
        let p = out.join("time_ratio.svg");
        ratio_chart(&rows, &machine, &p)?;
        written.push(p);
        let p = out.join("time_vs_error.svg");
        time_vs_error(v, &rows, &machine, &p)?;
        written.push(p);
    }
    // Only when some (scene, ray kind) was run at two or more counts.
    if !panels.is_empty() {
        let p = out.join("break_even.svg");
        break_even_chart(&panels, &machine, &p)?;
        written.push(p);
    }
    Ok(written)
}

/// Run `report`.
pub fn main(a: ReportArgs) -> Result<()> {
    let written = match &a.stress {
        // `report --stress FILE` without a run results file: the stress report alone.
        Some(s) if !a.results.exists() => {
            eprintln!(
                "note: {} does not exist; drawing the stress report only",
                a.results.display()
            );
            draw_with(s, None, &a.out)?
        }
        s => draw_with(&a.results, s.as_deref(), &a.out)?,
    };
    for p in written {
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A results file with a lazy structure and the kd-tree at two counts, as `run` writes it.
    fn lazy_results() -> Value {
        let rec = |spec: &str, n: u64, total: f64, lazy: Value| {
            serde_json::json!({
                "scene": {"name": "bunny", "triangles": 100},
                "rays": {"kind": "diffuse", "count": n, "seed": 1},
                "accel": {"name": spec, "spec": spec, "exact_contract": true},
                "skipped": null,
                "build": {"seconds": 0.1, "references": 100},
                "trace": {"median_seconds": 0.01, "mrays_per_s": 1.0, "time_ratio_to_embree": 2.0},
                "counters": {},
                "agreement": [],
                "lazy": lazy,
                "total_seconds_cold": total,
            })
        };
        let lazy = |n: u64| {
            serde_json::json!({
                "cold_seconds": 0.05,
                "after_build": {"nodes": 1, "refused_at_cap": 0},
                "after_cold": {"nodes": 1 + n, "refused_at_cap": 0},
                "after_all": {"nodes": 1 + n, "refused_at_cap": 3},
                "nodes_materialised_by_rays": n,
                "build_seconds_in_trace": 0.02,
            })
        };
        serde_json::json!({
            "kind": "run",
            "machine": {},
            "embree": {},
            "records": [
                rec("ray5d", 1000, 0.15, lazy(1000)),
                rec("kdtree", 1000, 0.11, Value::Null),
                rec("ray5d", 10000, 0.25, lazy(7000)),
                rec("kdtree", 10000, 0.2, Value::Null),
            ],
            "embree_records": [
                {"scene": "bunny", "rays": "diffuse", "count": 1000, "mode": "embree",
                 "build": {"seconds": 0.05}, "median_seconds": 0.001},
                {"scene": "bunny", "rays": "diffuse", "count": 10000, "mode": "embree",
                 "build": {"seconds": 0.05}, "median_seconds": 0.01},
            ],
        })
    }

    #[test]
    fn break_even_reads_totals_and_lazy_figures() {
        let v = lazy_results();
        let rows = rows(&v).unwrap();
        let panels = break_even_panels(&v, &rows);
        assert_eq!(panels.len(), 1);
        let names: Vec<&str> = panels[0].series.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["ray5d", "kdtree", "embree"]);
        assert_eq!(panels[0].series[0].1, [(1000, 0.15), (10000, 0.25)]);
        assert_eq!(
            panels[0].series[2].1,
            [(1000, 0.05 + 0.001), (10000, 0.05 + 0.01)]
        );
        let md = summary(&v, &rows, &panels);
        assert!(md.contains("### bunny, diffuse rays"), "{md}");
        assert!(md.contains("| `ray5d` | 0.1500 | 0.2500 |"), "{md}");
        assert!(md.contains("## Lazily built structures"), "{md}");
        assert!(
            md.contains("| bunny | diffuse | 10000 | `ray5d` | 0.1000 | 1 | 7000 | 7001 | 3 | 0.0200 | 0.0500 | 0.0100 | 0.2500 |"),
            "{md}"
        );
        // Labels carry the count when a file has several.
        assert!(md.contains("| bunny | diffuse ×1000 | `kdtree` |"), "{md}");
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("be.svg");
        break_even_chart(&panels, "test machine", &p).unwrap();
        let svg = std::fs::read_to_string(&p).unwrap();
        assert!(svg.contains("ray5d") && svg.contains("test machine"));
    }

    #[test]
    fn index_html_links_every_plot_and_every_link_resolves() {
        let v = lazy_results();
        let dir = tempfile::tempdir().unwrap();
        let results = dir.path().join("r.json");
        std::fs::write(&results, serde_json::to_string(&v).unwrap()).unwrap();
        let out = dir.path().join("out");
        let written = draw_with(&results, None, &out).unwrap();
        let index = out.join("index.html");
        assert!(written.contains(&index));
        let html = std::fs::read_to_string(&index).unwrap();
        // Every plot written is shown, by a relative link.
        for p in written
            .iter()
            .filter(|p| p.extension().is_some_and(|e| e == "svg"))
        {
            let name = p.file_name().unwrap().to_str().unwrap();
            assert!(
                html.contains(&format!("<img src=\"{name}\"")),
                "{name} not in index"
            );
        }
        assert!(html.contains("break_even.svg"), "{html}");
        // Every src/href that is not an anchor names a file in the folder.
        let mut links = 0;
        for attr in ["src=\"", "href=\""] {
            for part in html.split(attr).skip(1) {
                let target = &part[..part.find('"').unwrap()];
                if target.starts_with('#') {
                    continue;
                }
                links += 1;
                assert!(
                    !target.contains("://") && !target.starts_with('/'),
                    "{target}"
                );
                assert!(out.join(target).is_file(), "{target} does not exist");
            }
        }
        assert!(links >= 3, "{links} links");
    }

    #[test]
    fn axis_labels() {
        assert_eq!(count_label(1000.0), "1e3");
        assert_eq!(count_label(20000.0), "2e4");
        assert_eq!(count_label(1e6), "1e6");
        assert_eq!(count_label(200.0), "200");
        assert_eq!(count_label(1500.0), "1500");
        assert_eq!(seconds_label(0.02), "0.02");
        assert_eq!(seconds_label(0.5), "0.5");
        assert_eq!(seconds_label(2.0), "2");
        assert_eq!(seconds_label(0.0005), "0.0005");
        assert_eq!(significant(0.0012715, 4), "0.001272");
        assert_eq!(log_ticks(0.015, 0.6), [0.02, 0.05, 0.1, 0.2, 0.5]);
        assert_eq!(log_ticks(500.0, 2e6), [1e3, 1e4, 1e5, 1e6]);
    }
}
