//! `break_even.svg`: build + trace seconds against the number of rays, log-log, one panel per
//! scene × ray kind run at two or more counts; and its tables in summary.md.

use super::data::Row;
use super::style::{count_label, log_ticks, seconds_label, significant, Palette, FONT};
use anyhow::Result;
use plotters::prelude::*;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::Path;

/// One (scene, ray kind) panel of the break-even plot.
pub struct Panel {
    /// Scene name.
    pub scene: String,
    /// Ray kind.
    pub kind: String,
    /// Per tracer (our specs in order of appearance, then Embree's modes): (rays, build + trace
    /// seconds), by increasing count.
    pub series: Vec<(String, Vec<(u64, f64)>)>,
}

/// The break-even panels: every (scene, ray kind) whose records (ours, with `total_seconds_cold`)
/// cover at least two counts. Embree's series is its build plus its median trace per count.
pub fn break_even_panels(v: &Value, rows: &[Row]) -> Vec<Panel> {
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

/// Log-log plot of build + trace seconds against the number of rays, one panel per
/// (scene, ray kind) of `panels`, one line per structure spec and Embree mode.
pub fn break_even_chart(
    panels: &[Panel],
    palette: &Palette,
    machine: &str,
    path: &Path,
) -> Result<()> {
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
        (FONT, 18),
    ))?;
    let areas = body.split_evenly((nrows, cols));
    for (area, p) in areas.iter().zip(panels) {
        let pts = || p.series.iter().flat_map(|(_, v)| v.iter());
        let xlo = pts().map(|&(n, _)| n as f64).fold(f64::INFINITY, f64::min) / 1.5;
        let xhi = pts().map(|&(n, _)| n as f64).fold(0.0, f64::max) * 1.5;
        let ylo = pts().map(|&(_, t)| t).fold(f64::INFINITY, f64::min) / 1.5;
        // Head room above the highest point for the legend (upper left).
        let yhi = pts().map(|&(_, t)| t).fold(0.0, f64::max) * 4.0;
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{} — {} rays", p.scene, p.kind), (FONT, 15))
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
            let color = palette.color(tracer);
            let embree = super::style::is_embree(tracer).then_some(color);
            let line = chart.draw_series(LineSeries::new(xy.clone(), color.stroke_width(2)))?;
            if embree.is_some() {
                line.label(palette.label(tracer)).legend(move |(x, y)| {
                    EmptyElement::at((x + 8, y))
                        + PathElement::new(vec![(-8, 0), (8, 0)], color.stroke_width(2))
                        + TriangleMarker::new((0, 0), 4, color.filled())
                });
                chart.draw_series(
                    xy.iter()
                        .map(|&q| TriangleMarker::new(q, 6, color.filled())),
                )?;
                chart.draw_series(xy.iter().map(|&q| {
                    EmptyElement::at(q)
                        + PathElement::new(super::style::triangle_outline(6), BLACK.stroke_width(1))
                }))?;
            } else {
                line.label(palette.label(tracer)).legend(move |(x, y)| {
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
pub fn break_even_tables(s: &mut String, panels: &[Panel]) {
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
