//! Grouped bar charts on a log axis (throughput ratios, memory, counters, run-to-run ratios): one
//! group per scene (or scene × ray kind), one bar per structure or Embree mode in the report's
//! colours, panels stacked vertically, the legend beside the panels.

use super::style::{
    draw_legend, footnote, footnote_height, header, is_embree, legend_height, legend_width,
    log_range, log_ticks, text_width, tick_label, LegendEntry, Mark, Palette, FONT, HEADER_H,
};
use anyhow::{bail, Result};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// One bar per group (`None`: no bar).
pub struct BarSeries {
    /// Structure spec or Embree mode (the palette's key).
    pub key: String,
    /// The bar heights, one per group.
    pub values: Vec<Option<f64>>,
    /// A whisker to this value above the bar (the p99 of a counter), one per group.
    pub whiskers: Vec<Option<f64>>,
}

impl BarSeries {
    /// A series without whiskers.
    pub fn new(key: impl Into<String>, values: Vec<Option<f64>>) -> BarSeries {
        let n = values.len();
        BarSeries {
            key: key.into(),
            values,
            whiskers: vec![None; n],
        }
    }
}

/// One panel: its own y axis over the chart's groups.
pub struct BarPanel {
    /// Panel caption.
    pub title: String,
    /// Y axis description, with units.
    pub y_desc: String,
    /// The bars.
    pub series: Vec<BarSeries>,
    /// A horizontal reference line (value, legend text), e.g. 1 = as fast as Embree.
    pub reference: Option<(f64, String)>,
}

/// A chart of stacked panels sharing the groups.
pub struct BarChart<'a> {
    /// Title.
    pub title: String,
    /// Subtitle (the machine).
    pub subtitle: String,
    /// Group labels (x axis).
    pub groups: Vec<String>,
    /// What the groups are (the x axis description: `scene`, `scene / ray kind`).
    pub x_desc: String,
    /// Panels, top to bottom.
    pub panels: Vec<BarPanel>,
    /// Colours and labels.
    pub palette: &'a Palette,
    /// A note below the panels.
    pub note: Option<String>,
    /// One y range for all panels (they show the same figure).
    pub shared_y: bool,
    /// Legend text of the whiskers, if any series has them.
    pub whisker_label: Option<String>,
}

/// Whether a chart has at least one bar to draw.
pub fn has_bars(panels: &[BarPanel]) -> bool {
    panels
        .iter()
        .flat_map(|p| &p.series)
        .flat_map(|s| &s.values)
        .any(|v| v.is_some_and(|x| x.is_finite() && x > 0.0))
}

/// Draw `c` as an SVG at `path`.
pub fn draw(c: &BarChart, path: &Path) -> Result<()> {
    let panels: Vec<&BarPanel> = c
        .panels
        .iter()
        .filter(|p| has_bars(std::slice::from_ref(*p)))
        .collect();
    if panels.is_empty() || c.groups.is_empty() {
        bail!("no bars to draw in {}", path.display());
    }
    let ng = c.groups.len();
    // Bars per group: the widest panel's series count (series with no bar at all are dropped).
    let live = |p: &BarPanel| -> Vec<usize> {
        (0..p.series.len())
            .filter(|&j| {
                p.series[j]
                    .values
                    .iter()
                    .any(|v| v.is_some_and(|x| x.is_finite() && x > 0.0))
            })
            .collect()
    };
    let k = panels
        .iter()
        .map(|p| live(p).len())
        .max()
        .unwrap_or(1)
        .max(1);
    let bar_px = if k > 10 { 9 } else { 13 };
    let group_px = (k as u32 * bar_px + 18).max(60);
    let plot_w = (ng as u32 * group_px).max(640);
    let longest = c
        .groups
        .iter()
        .map(|g| text_width(g, 13.0))
        .max()
        .unwrap_or(0);
    // The drawn width of a group (the plot has a minimum width).
    let group_drawn = plot_w / ng as u32;
    let rotate = longest + 8 > group_drawn;
    // Group labels, then the axis description below them.
    let label_h = if rotate {
        (longest + 18).clamp(40, 300)
    } else {
        36
    } + 22;
    let y_area = 84u32;
    let panel_h = 300 + label_h;

    let mut entries: Vec<LegendEntry> = Vec::new();
    let mut keys: Vec<String> = Vec::new();
    for p in &panels {
        for j in live(p) {
            let key = &p.series[j].key;
            if !keys.contains(key) {
                keys.push(key.clone());
            }
        }
    }
    c.palette.order(&mut keys);
    for key in &keys {
        entries.push(LegendEntry::new(
            c.palette.label(key),
            c.palette.color(key),
            Mark::Bar {
                outlined: is_embree(key),
            },
        ));
    }
    if let Some((_, text)) = panels.iter().find_map(|p| p.reference.as_ref()) {
        entries.push(LegendEntry::new(text.clone(), BLACK, Mark::Dashed));
    }
    if let Some(w) = &c.whisker_label {
        entries.push(LegendEntry::new(w.clone(), BLACK, Mark::Tick));
    }
    let legend_w = legend_width(&entries, Some("legend"));
    let body_h = (panels.len() as u32 * panel_h).max(legend_height(&entries, Some("legend")));
    let width = 24 + y_area + plot_w + 16 + legend_w;
    let note_h = c.note.as_ref().map_or(8, |n| footnote_height(n, width));
    let height = HEADER_H + body_h + note_h;

    let root = SVGBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let body = header(&root, &c.title, &c.subtitle)?;
    let (plots, legend) = body.split_horizontally(width - legend_w);
    draw_legend(&legend.margin(30, 0, 0, 0), Some("legend"), &entries)?;

    let shared = c.shared_y.then(|| {
        log_range(
            panels
                .iter()
                .flat_map(|p| p.series.iter())
                .flat_map(|s| s.values.iter().chain(&s.whiskers))
                .filter_map(|v| *v),
            panels
                .iter()
                .find_map(|p| p.reference.as_ref().map(|r| r.0)),
            1.6,
        )
    });
    let mut rest = plots;
    for p in panels {
        let (area, below) = rest.split_vertically(panel_h);
        rest = below;
        let (lo, hi) = shared.unwrap_or_else(|| {
            log_range(
                p.series
                    .iter()
                    .flat_map(|s| s.values.iter().chain(&s.whiskers))
                    .filter_map(|v| *v),
                p.reference.as_ref().map(|r| r.0),
                1.6,
            )
        });
        let mut chart = ChartBuilder::on(&area)
            .caption(p.title.clone(), (FONT, 16))
            .margin_left(24)
            .margin_right(16)
            .margin_top(6)
            .x_label_area_size(label_h)
            .y_label_area_size(y_area)
            .build_cartesian_2d(
                0f64..ng as f64,
                (lo..hi).log_scale().with_key_points(log_ticks(lo, hi)),
            )?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .y_desc(p.y_desc.clone())
            .y_label_formatter(&|y| tick_label(*y))
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 14))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(215, 215, 215))
            .draw()?;
        // Group separators.
        chart.draw_series((1..ng).map(|i| {
            PathElement::new(
                vec![(i as f64, lo), (i as f64, hi)],
                RGBColor(200, 200, 200).stroke_width(1),
            )
        }))?;
        let series = live(p);
        // Bar width in group units: the group shared by its bars, at most 28 pixels a bar.
        let w = (0.86 / k as f64).min(28.0 / group_drawn as f64);
        let bar =
            |j: usize, gi: usize| p.series[j].values[gi].filter(|x| x.is_finite() && *x > 0.0);
        for gi in 0..ng {
            // The bars present in this group, side by side and centred (no gaps for structures
            // that did not run on this scene).
            let here: Vec<usize> = series
                .iter()
                .copied()
                .filter(|&j| bar(j, gi).is_some())
                .collect();
            let start = gi as f64 + 0.5 - here.len() as f64 * w / 2.0;
            for (slot, &j) in here.iter().enumerate() {
                let s = &p.series[j];
                let color = c.palette.color(&s.key);
                let outlined = is_embree(&s.key);
                let v = bar(j, gi).unwrap_or(lo);
                let x0 = start + slot as f64 * w;
                let x1 = x0 + w * 0.9;
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x0, lo), (x1, v)],
                    color.filled(),
                )))?;
                if outlined {
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [(x0, lo), (x1, v)],
                        BLACK.stroke_width(1),
                    )))?;
                }
                if let Some(top) = s.whiskers[gi].filter(|x| x.is_finite() && *x > 0.0) {
                    let xc = (x0 + x1) / 2.0;
                    chart.draw_series([
                        PathElement::new(vec![(xc, v), (xc, top)], BLACK.stroke_width(1)),
                        PathElement::new(vec![(x0, top), (x1, top)], BLACK.stroke_width(2)),
                    ])?;
                }
            }
        }
        if let Some((r, _)) = &p.reference {
            // Dashed: segments of 1/60 of the width.
            let n = 60 * ng.max(1);
            chart.draw_series((0..n).step_by(2).map(|i| {
                let a = i as f64 * ng as f64 / n as f64;
                let b = (i + 1) as f64 * ng as f64 / n as f64;
                PathElement::new(vec![(a, *r), (b, *r)], BLACK.stroke_width(2))
            }))?;
        }
        let font = (FONT, 13).into_font();
        let (x_mid, y_axis) = chart.backend_coord(&(ng as f64 / 2.0, lo));
        root.draw(&Text::new(
            c.x_desc.clone(),
            (x_mid, y_axis + label_h as i32 - 18),
            (FONT, 14)
                .into_font()
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Top)),
        ))?;
        for (i, g) in c.groups.iter().enumerate() {
            let (px, py) = chart.backend_coord(&(i as f64 + 0.5, lo));
            if rotate {
                root.draw(&Text::new(
                    g.clone(),
                    (px, py + 8),
                    font.clone()
                        .transform(FontTransform::Rotate270)
                        .color(&BLACK)
                        .pos(Pos::new(HPos::Right, VPos::Center)),
                ))?;
            } else {
                root.draw(&Text::new(
                    g.clone(),
                    (px, py + 8),
                    font.clone()
                        .color(&BLACK)
                        .pos(Pos::new(HPos::Center, VPos::Top)),
                ))?;
            }
        }
    }
    if let Some(n) = &c.note {
        footnote(&root, n, (height - note_h + 4) as i32)?;
    }
    root.present()?;
    Ok(())
}
