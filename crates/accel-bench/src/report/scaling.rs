//! `build_scaling.svg`, `trace_scaling.svg`, `memory_scaling.svg`: build time, trace time and
//! bytes against the number of triangles, log-log, from the scaling series' fitted power laws
//! (`scaling` in the results file: points and fitted line, the exponent in the legend). Without
//! fits, `build_scaling.svg` shows every scene's build time as points.

use super::data::{array, embree_modes, pos, scenes, triangles};
use super::style::{
    count_label, draw_legend, footnote, footnote_height, header, is_embree, legend_height,
    legend_width, log_range, log_ticks, tick_label, triangle_outline, LegendEntry, Mark, Palette,
    FONT, HEADER_H,
};
use crate::run::schema::ScalingFit;
use anyhow::Result;
use plotters::prelude::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// One member's points and its fit in one panel.
pub struct Line {
    /// Structure spec or Embree mode.
    pub member: String,
    /// (triangles, value).
    pub points: Vec<(f64, f64)>,
    /// (exponent, coefficient, r²) of `value ≈ coefficient · N^exponent`.
    pub fit: Option<(f64, f64, f64)>,
}

/// One log-log panel.
pub struct Panel {
    /// Caption.
    pub title: String,
    /// The members.
    pub lines: Vec<Line>,
}

/// The scaling fits of a results file (none when it has no `scaling` or an unreadable one).
pub fn fits(v: &Value) -> Vec<ScalingFit> {
    if v["scaling"].is_null() {
        return Vec::new();
    }
    match serde_json::from_value(v["scaling"].clone()) {
        Ok(f) => f,
        Err(e) => {
            eprintln!(
                "warning: results file has an unreadable \"scaling\" ({e}); no scaling plots"
            );
            Vec::new()
        }
    }
}

/// Panels of the fits whose metric `keep` accepts: one per (series, metric), members in legend
/// order.
fn panels_of(fits: &[ScalingFit], palette: &Palette, keep: impl Fn(&str) -> bool) -> Vec<Panel> {
    let mut keys: Vec<(String, String)> = Vec::new();
    for f in fits.iter().filter(|f| keep(&f.metric)) {
        let k = (f.series.clone(), f.metric.clone());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys.sort();
    keys.into_iter()
        .map(|(series, metric)| {
            let mut members: Vec<String> = fits
                .iter()
                .filter(|f| f.series == series && f.metric == metric)
                .map(|f| f.member.clone())
                .collect();
            members.dedup();
            palette.order(&mut members);
            let lines = members
                .iter()
                .filter_map(|m| {
                    let f = fits
                        .iter()
                        .find(|f| f.series == series && f.metric == metric && &f.member == m)?;
                    Some(Line {
                        member: m.clone(),
                        points: f.points.iter().map(|&(n, y)| (n as f64, y)).collect(),
                        fit: Some((f.exponent, f.coefficient, f.r2)),
                    })
                })
                .collect();
            let title = match metric.strip_prefix("trace_seconds:") {
                Some(kind) => format!("series {series}, {kind} rays"),
                None => format!("series {series}"),
            };
            Panel { title, lines }
        })
        .collect()
}

/// Every scene's build time (no fit): one point per scene and structure or Embree mode.
fn build_points(v: &Value, palette: &Palette) -> Vec<Panel> {
    let mut members: Vec<String> = Vec::new();
    for r in array(&v["records"]) {
        if let Some(s) = r["accel"]["spec"].as_str() {
            if !members.iter().any(|m| m == s) {
                members.push(s.into());
            }
        }
    }
    members.extend(embree_modes(v));
    palette.order(&mut members);
    let scenes = scenes(v);
    let lines: Vec<Line> = members
        .iter()
        .map(|m| {
            let points = scenes
                .iter()
                .filter_map(|sc| {
                    let n = triangles(v, sc)?;
                    let secs = if is_embree(m) {
                        array(&v["embree_records"])
                            .filter(|e| e["scene"] == sc.as_str() && e["mode"] == m.as_str())
                            .find_map(|e| pos(&e["build"]["seconds"]))
                    } else {
                        array(&v["records"])
                            .filter(|r| {
                                r["scene"]["name"] == sc.as_str()
                                    && r["accel"]["spec"] == m.as_str()
                            })
                            .find_map(|r| pos(&r["build"]["seconds"]))
                    }?;
                    Some((n, secs))
                })
                .collect();
            Line {
                member: m.clone(),
                points,
                fit: None,
            }
        })
        .filter(|l: &Line| !l.points.is_empty())
        .collect();
    if lines.is_empty() {
        return Vec::new();
    }
    vec![Panel {
        title: "every scene of the file (no scaling series: points, no fit)".into(),
        lines,
    }]
}

/// What one scaling plot shows.
struct Figure<'a> {
    title: String,
    y_desc: &'a str,
    note: String,
}

fn legend_of(p: &Panel, palette: &Palette) -> Vec<LegendEntry> {
    p.lines
        .iter()
        .map(|l| {
            let label = match l.fit {
                Some((e, _, r2)) => {
                    // No "-0.00" for a flat line.
                    let e = if e.abs() < 0.005 { 0.0 } else { e };
                    format!("{}  N^{e:.2}  (r² {r2:.2})", palette.label(&l.member))
                }
                None => palette.label(&l.member),
            };
            let mark = match (is_embree(&l.member), l.fit.is_some()) {
                (true, true) => Mark::LineTriangle,
                (false, true) => Mark::LineCircle,
                (true, false) => Mark::Triangle,
                (false, false) => Mark::Circle,
            };
            LegendEntry::new(label, palette.color(&l.member), mark)
        })
        .collect()
}

fn draw_panels(
    panels: &[Panel],
    fig: &Figure,
    caption: &str,
    palette: &Palette,
    path: &Path,
) -> Result<()> {
    let cols = panels.len().clamp(1, 2);
    let nrows = panels.len().div_ceil(cols);
    let legends: Vec<Vec<LegendEntry>> = panels.iter().map(|p| legend_of(p, palette)).collect();
    let legend_w = legends
        .iter()
        .map(|l| legend_width(l, None))
        .max()
        .unwrap_or(200);
    let plot_w = 600u32;
    let cell_h = legends
        .iter()
        .map(|l| legend_height(l, None) + 40)
        .max()
        .unwrap_or(0)
        .max(440);
    let width = cols as u32 * (plot_w + legend_w);
    let note_h = footnote_height(&fig.note, width);
    let height = HEADER_H + nrows as u32 * cell_h + note_h;
    let root = SVGBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let body = header(&root, &fig.title, caption)?;
    let (grid, _) = body.split_vertically(nrows as u32 * cell_h);
    let cells = grid.split_evenly((nrows, cols));
    for ((cell, p), entries) in cells.iter().zip(panels).zip(&legends) {
        let (area, legend) = cell.split_horizontally(plot_w);
        draw_legend(&legend.margin(40, 0, 0, 0), None, entries)?;
        let xs = p.lines.iter().flat_map(|l| l.points.iter().map(|q| q.0));
        let ys = p.lines.iter().flat_map(|l| l.points.iter().map(|q| q.1));
        let (xlo, xhi) = log_range(xs, None, 1.4);
        let (ylo, yhi) = log_range(ys, None, 1.6);
        let mut chart = ChartBuilder::on(&area)
            .caption(p.title.clone(), (FONT, 16))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(80)
            .build_cartesian_2d(
                (xlo..xhi).log_scale().with_key_points(log_ticks(xlo, xhi)),
                (ylo..yhi).log_scale().with_key_points(log_ticks(ylo, yhi)),
            )?;
        chart
            .configure_mesh()
            .x_desc("scene triangles N (log)")
            .y_desc(fig.y_desc)
            .x_label_formatter(&|x| count_label(*x))
            .y_label_formatter(&|y| tick_label(*y))
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 14))
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()?;
        for l in &p.lines {
            let color = palette.color(&l.member);
            if let Some((e, c, _)) = l.fit {
                let lo = l.points.iter().map(|q| q.0).fold(f64::INFINITY, f64::min);
                let hi = l.points.iter().map(|q| q.0).fold(0.0, f64::max);
                chart.draw_series(LineSeries::new(
                    [lo, hi].map(|x| (x, c * x.powf(e))),
                    color.stroke_width(2),
                ))?;
            }
            if is_embree(&l.member) {
                chart.draw_series(
                    l.points
                        .iter()
                        .map(|&q| TriangleMarker::new(q, 6, color.filled())),
                )?;
                chart.draw_series(l.points.iter().map(|&q| {
                    EmptyElement::at(q)
                        + PathElement::new(triangle_outline(6), BLACK.stroke_width(1))
                }))?;
            } else {
                chart.draw_series(l.points.iter().map(|&q| Circle::new(q, 4, color.filled())))?;
            }
        }
    }
    footnote(&root, &fig.note, (height - note_h + 4) as i32)?;
    root.present()?;
    Ok(())
}

/// Draw the scaling plots into `out`; returns the files written.
pub fn draw(v: &Value, palette: &Palette, caption: &str, out: &Path) -> Result<Vec<PathBuf>> {
    let fits = fits(v);
    let mut written = Vec::new();
    let fit_note = "Points: measured; line: least-squares power law value ≈ c·N^e in log-log over the series (exponent e and r² in the legend).";
    let mut build = panels_of(&fits, palette, |m| m == "build_seconds");
    let build_note = if build.is_empty() {
        build = build_points(v, palette);
        "No scaling series in this file: each scene's build time, no fit. Ours: one thread; Embree: a one-thread device.".to_string()
    } else {
        format!("{fit_note} Ours: one thread; Embree: a one-thread device.")
    };
    if !build.is_empty() {
        let p = out.join("build_scaling.svg");
        let fig = Figure {
            title: "Build time against scene size, log-log".into(),
            y_desc: "build seconds, one thread (log)",
            note: build_note,
        };
        draw_panels(&build, &fig, caption, palette, &p)?;
        written.push(p);
    }
    let trace = panels_of(&fits, palette, |m| m.starts_with("trace_seconds:"));
    if !trace.is_empty() {
        let count = v["config"]["counts"][0]
            .as_u64()
            .or(v["config"]["count"].as_u64());
        let p = out.join("trace_scaling.svg");
        let fig = Figure {
            title: format!(
                "Trace time against scene size, log-log{}",
                count.map_or(String::new(), |n| format!(" ({n} rays per set)"))
            ),
            y_desc: "trace seconds of the ray set, one thread (log)",
            note: format!("{fit_note} Median of the timed repeats, single-ray queries."),
        };
        draw_panels(&trace, &fig, caption, palette, &p)?;
        written.push(p);
    }
    let bytes = panels_of(&fits, palette, |m| m == "bytes");
    if !bytes.is_empty() {
        let p = out.join("memory_scaling.svg");
        let fig = Figure {
            title: "Memory against scene size, log-log".into(),
            y_desc: "structure bytes (log)",
            note: format!(
                "{fit_note} Ours: the structure's own arrays; Embree: its memory monitor."
            ),
        };
        draw_panels(&bytes, &fig, caption, palette, &p)?;
        written.push(p);
    }
    Ok(written)
}
