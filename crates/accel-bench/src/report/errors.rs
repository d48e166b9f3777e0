//! `time_vs_error.svg`: nanoseconds per ray against error, one point per structure spec (structure
//! × parameters × kernel) and per Embree mode, one row of panels per scene (and one for the stress
//! suite when a stress file is given), the Pareto front marked. Error is measured against the
//! exact reference where the file has it, else as disagreement with Embree robust. Zero errors are
//! drawn in a band below the log axis, labelled 0.

use super::data::{agree_fraction, array, num, pos};
use super::style::{
    draw_legend, footnote, footnote_height, header, is_embree, legend_height, legend_width,
    log_range, log_ticks, tick_label, triangle_outline, LegendEntry, Mark, Palette, FONT, HEADER_H,
};
use anyhow::Result;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde_json::Value;
use std::path::Path;

/// An error figure (one column of panels).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Figure {
    /// False misses + false hits + wrong primitives, per million rays (exact reference).
    Wrong,
    /// Self-hits per million secondary rays (exact reference).
    SelfHit,
    /// Mean ULP distance of t where both hit (exact reference).
    Ulp,
    /// Rays that do not agree or tie with Embree robust, per million (no exact reference).
    Disagree,
}

impl Figure {
    /// The panel caption.
    fn title(self) -> &'static str {
        match self {
            Figure::Wrong => "wrong answers vs exact",
            Figure::SelfHit => "self-hits vs exact",
            Figure::Ulp => "t error vs exact",
            Figure::Disagree => "disagreement with Embree robust",
        }
    }

    /// The y axis description, with units.
    fn y_desc(self) -> &'static str {
        match self {
            Figure::Wrong => "wrong answers, ppm of rays (log)",
            Figure::SelfHit => "self-hits, ppm of secondary rays (log)",
            Figure::Ulp => "mean |t − t_exact|, ULP (log)",
            Figure::Disagree => "rays not agree/tie, ppm (log)",
        }
    }

    /// The smallest non-zero value the axis shows when every point is 0.
    fn floor(self) -> f64 {
        match self {
            Figure::Ulp => 0.1,
            _ => 1.0,
        }
    }
}

/// Error figures summed over ray sets.
#[derive(Default, Clone, Debug)]
pub struct Acc {
    rays: f64,
    wrong: f64,
    secondary: f64,
    self_hit: f64,
    hits: f64,
    ulp_sum: f64,
    n: usize,
}

impl Acc {
    /// Add one `ErrorFigures` object.
    pub fn add(&mut self, e: &Value) {
        let g = |k: &str| num(&e[k]).unwrap_or(0.0);
        self.rays += g("rays");
        self.wrong += g("false_miss") + g("false_hit") + g("wrong_prim");
        self.secondary += g("secondary_rays");
        self.self_hit += g("self_hit");
        self.hits += g("exact_hits");
        self.ulp_sum += g("ulp_mean") * g("exact_hits");
        self.n += 1;
    }

    /// The figure's value (`None` when nothing was added or it has no rays to count).
    pub fn get(&self, f: Figure) -> Option<f64> {
        if self.n == 0 {
            return None;
        }
        match f {
            Figure::Wrong => (self.rays > 0.0).then(|| self.wrong / self.rays * 1e6),
            Figure::SelfHit => (self.secondary > 0.0).then(|| self.self_hit / self.secondary * 1e6),
            Figure::Ulp => Some(if self.hits > 0.0 {
                self.ulp_sum / self.hits
            } else {
                0.0
            }),
            Figure::Disagree => None,
        }
    }
}

/// One point: a tracer on one scene (or the stress suite).
#[derive(Clone, Debug)]
pub struct Point {
    /// Structure spec or Embree mode.
    pub tracer: String,
    /// Nanoseconds per ray (`None` in a panel without timings).
    pub x: Option<f64>,
    /// One value per figure.
    pub y: Vec<Option<f64>>,
}

/// One row of panels.
pub struct PanelRow {
    /// Scene (or the stress suite).
    pub title: String,
    /// The x axis description.
    pub x_desc: String,
    /// The points.
    pub points: Vec<Point>,
    /// No timings: x is the tracer.
    pub categorical: bool,
    /// The stress suite's row (its own y axes).
    pub stress: bool,
}

/// The figures a file can show: against exact when any record has error figures (self-hits only
/// with secondary rays), else disagreement with Embree robust.
pub fn figures(v: &Value, stress: Option<&Value>) -> Vec<Figure> {
    let errs = array(&v["records"])
        .map(|r| &r["errors"])
        .chain(array(&v["embree_records"]).map(|e| &e["errors"]))
        .chain(
            stress
                .into_iter()
                .flat_map(|s| array(&s["records"]).map(|r| &r["figures"])),
        )
        .filter(|e| e.is_object())
        .collect::<Vec<_>>();
    if errs.is_empty() {
        return vec![Figure::Disagree];
    }
    let mut f = vec![Figure::Wrong];
    if errs
        .iter()
        .any(|e| num(&e["secondary_rays"]).unwrap_or(0.0) > 0.0)
    {
        f.push(Figure::SelfHit);
    }
    f.push(Figure::Ulp);
    f
}

/// The run's panel rows: per scene, one point per structure spec (geometric mean of ns per ray over
/// the scene's ray sets; errors summed over them) and per Embree mode.
pub fn run_rows(v: &Value, figs: &[Figure]) -> Vec<PanelRow> {
    let timed: Vec<&Value> = array(&v["records"])
        .filter(|r| r["skipped"].is_null() && r["trace"].is_object())
        .collect();
    let ns = |secs: &Value, count: &Value| Some(pos(secs)? / pos(count)? * 1e9);
    let mut scenes: Vec<&str> = Vec::new();
    for r in &timed {
        let s = r["scene"]["name"].as_str().unwrap_or("?");
        if !scenes.contains(&s) {
            scenes.push(s);
        }
    }
    let mut rows = Vec::new();
    for scene in scenes {
        let recs: Vec<&&Value> = timed
            .iter()
            .filter(|r| r["scene"]["name"].as_str() == Some(scene))
            .collect();
        let mut specs: Vec<&str> = Vec::new();
        for r in &recs {
            let s = r["accel"]["spec"].as_str().unwrap_or("?");
            if !specs.contains(&s) {
                specs.push(s);
            }
        }
        let mut points = Vec::new();
        for spec in specs {
            let mine: Vec<&&&Value> = recs
                .iter()
                .filter(|r| r["accel"]["spec"].as_str() == Some(spec))
                .collect();
            let x = super::style::geomean(
                mine.iter()
                    .filter_map(|r| ns(&r["trace"]["median_seconds"], &r["rays"]["count"])),
            );
            let y = if figs == [Figure::Disagree] {
                let (mut bad, mut n) = (0.0, 0.0);
                for r in &mine {
                    if let Some(c) =
                        array(&r["agreement"]).find(|c| c["reference"] == "embree-robust")
                    {
                        let total: f64 = c["verdicts"]
                            .as_object()
                            .map_or(0.0, |m| m.values().filter_map(|x| x.as_f64()).sum());
                        if let Some(a) = agree_fraction(c) {
                            bad += (1.0 - a) * total;
                            n += total;
                        }
                    }
                }
                vec![(n > 0.0).then(|| bad / n * 1e6)]
            } else {
                let mut acc = Acc::default();
                for r in mine.iter().filter(|r| r["errors"].is_object()) {
                    acc.add(&r["errors"]);
                }
                figs.iter().map(|f| acc.get(*f)).collect()
            };
            points.push(Point {
                tracer: spec.to_string(),
                x,
                y,
            });
        }
        let mut modes: Vec<&str> = Vec::new();
        for e in array(&v["embree_records"]).filter(|e| e["scene"].as_str() == Some(scene)) {
            if let Some(m) = e["mode"].as_str() {
                if !modes.contains(&m) {
                    modes.push(m);
                }
            }
        }
        if figs != [Figure::Disagree] {
            for mode in modes {
                let mine: Vec<&Value> = array(&v["embree_records"])
                    .filter(|e| {
                        e["scene"].as_str() == Some(scene) && e["mode"].as_str() == Some(mode)
                    })
                    .collect();
                let mut acc = Acc::default();
                for e in mine.iter().filter(|e| e["errors"].is_object()) {
                    acc.add(&e["errors"]);
                }
                points.push(Point {
                    tracer: mode.to_string(),
                    x: super::style::geomean(
                        mine.iter()
                            .filter_map(|e| ns(&e["median_seconds"], &e["count"])),
                    ),
                    y: figs.iter().map(|f| acc.get(*f)).collect(),
                });
            }
        }
        rows.push(PanelRow {
            title: scene.to_string(),
            x_desc: "ns per ray, one thread (log)".into(),
            points,
            categorical: false,
            stress: false,
        });
    }
    rows
}

/// The stress suite's panel row: one point per tracer, error figures summed over every case it
/// ran; x is nanoseconds per ray (all threads) when every tracer has timings, else the tracer.
pub fn stress_row(s: &Value, figs: &[Figure]) -> Option<PanelRow> {
    let rays_of = |case: &str| {
        array(&s["cases"])
            .find(|c| c["name"].as_str() == Some(case))
            .and_then(|c| pos(&c["rays"]))
    };
    let mut tracers: Vec<&str> = Vec::new();
    for r in array(&s["records"]).filter(|r| r["figures"].is_object()) {
        let t = r["tracer"].as_str().unwrap_or("?");
        if !tracers.contains(&t) {
            tracers.push(t);
        }
    }
    if tracers.is_empty() {
        return None;
    }
    let mut points = Vec::new();
    for t in &tracers {
        let mut acc = Acc::default();
        let (mut secs, mut rays, mut timed) = (0.0, 0.0, true);
        for r in array(&s["records"])
            .filter(|r| r["tracer"].as_str() == Some(t) && r["figures"].is_object())
        {
            acc.add(&r["figures"]);
            match (
                pos(&r["trace_seconds"]),
                rays_of(r["case"].as_str().unwrap_or("")),
            ) {
                (Some(ts), Some(n)) => {
                    secs += ts;
                    rays += n;
                }
                _ => timed = false,
            }
        }
        let y = figs
            .iter()
            .map(|f| match f {
                Figure::Disagree => None,
                f => acc.get(*f),
            })
            .collect();
        points.push(Point {
            tracer: t.to_string(),
            x: (timed && rays > 0.0).then(|| secs / rays * 1e9),
            y,
        });
    }
    let categorical = points.iter().any(|p| p.x.is_none());
    let cases = array(&s["cases"]).count();
    Some(PanelRow {
        title: if categorical {
            format!(
                "stress suite ({cases} cases; the file has no timings: error figures per tracer)"
            )
        } else {
            format!("stress suite ({cases} cases)")
        },
        x_desc: if categorical {
            "tracer (colours as in the legend)".into()
        } else {
            "ns per ray, all threads, over the stress cases (log)".into()
        },
        points,
        categorical,
        stress: true,
    })
}

/// The indices of the non-dominated points (no other point is at most as slow and at most as
/// wrong, and better in one), sorted by x.
pub fn pareto(pts: &[(f64, f64)]) -> Vec<usize> {
    let mut front: Vec<usize> = (0..pts.len())
        .filter(|&i| {
            let (xi, yi) = pts[i];
            !pts.iter()
                .any(|&(x, y)| x <= xi && y <= yi && (x < xi || y < yi))
        })
        .collect();
    front.sort_by(|&a, &b| {
        pts[a]
            .0
            .total_cmp(&pts[b].0)
            .then(pts[a].1.total_cmp(&pts[b].1))
    });
    // Equal points: keep one.
    front.dedup_by(|a, b| pts[*a] == pts[*b]);
    front
}

/// Half the height of the band for 0, as a factor on the log axis.
const BAND: f64 = 1.8;

/// A log y axis with a band for 0 below it.
struct YAxis {
    /// Where 0 is drawn.
    zero: f64,
    lo: f64,
    hi: f64,
}

impl YAxis {
    fn of(values: impl Iterator<Item = f64>, floor: f64) -> YAxis {
        let (mut m, mut mx) = (f64::INFINITY, 0f64);
        for y in values.filter(|y| y.is_finite() && *y > 0.0) {
            m = m.min(y);
            mx = mx.max(y);
        }
        if !m.is_finite() {
            m = floor;
            mx = floor;
        }
        let dec = 10f64.powf(m.log10().floor());
        let mut hi = 10f64.powf((mx * 1.3).log10().ceil());
        if hi <= dec {
            hi = dec * 10.0;
        }
        let zero = dec / 10.0;
        YAxis {
            zero,
            lo: zero / BAND,
            hi,
        }
    }

    fn map(&self, y: f64) -> f64 {
        if y > 0.0 {
            y
        } else {
            self.zero
        }
    }

    fn ticks(&self) -> Vec<f64> {
        let mut t = vec![self.zero];
        t.extend(log_ticks(self.zero * 10.0 * 0.999, self.hi));
        t
    }

    fn label(&self, y: f64) -> String {
        if (y / self.zero - 1.0).abs() < 1e-6 {
            "0".into()
        } else {
            tick_label(y)
        }
    }
}

/// Draw `time_vs_error.svg` from the run's rows and the stress row; `false` when there is no
/// point to draw.
pub fn draw(
    mut rows: Vec<PanelRow>,
    figs: &[Figure],
    palette: &Palette,
    caption: &str,
    path: &Path,
) -> Result<bool> {
    rows.retain(|r| {
        r.points
            .iter()
            .any(|p| (r.categorical || p.x.is_some()) && p.y.iter().any(|y| y.is_some()))
    });
    if rows.is_empty() {
        return Ok(false);
    }
    let mut tracers: Vec<String> = Vec::new();
    for r in &rows {
        for p in &r.points {
            if !tracers.contains(&p.tracer) {
                tracers.push(p.tracer.clone());
            }
        }
    }
    palette.order(&mut tracers);
    let mut entries: Vec<LegendEntry> = tracers
        .iter()
        .map(|t| {
            LegendEntry::new(
                palette.label(t),
                palette.color(t),
                if is_embree(t) {
                    Mark::Triangle
                } else {
                    Mark::Circle
                },
            )
        })
        .collect();
    let timed = rows.iter().any(|r| !r.categorical);
    if timed {
        entries.push(LegendEntry::new(
            "Pareto front (lower left is better)",
            BLACK,
            Mark::Dashed,
        ));
    }
    entries.push(LegendEntry::new(
        "grey band: 0 (no error)",
        RGBColor(225, 225, 225),
        Mark::Bar { outlined: false },
    ));
    let legend_w = legend_width(&entries, Some("legend"));
    let (pw, ph) = (440u32, 352u32);
    let cols = figs.len() as u32;
    let width = cols * pw + legend_w + 10;
    let body_h = (rows.len() as u32 * ph).max(legend_height(&entries, Some("legend")));
    let exact = figs != [Figure::Disagree];
    let y_what = if exact {
        "against the exact reference (ULP: mean over hits, weighted by the exact hits)"
    } else {
        "rays whose answer does not agree or tie with Embree robust's (the file has no exact reference)"
    };
    let mut note = String::new();
    if rows.iter().any(|r| !r.stress) {
        note.push_str(&format!("x: median single-thread trace time per ray, geometric mean over the scene's ray sets. y: {y_what}, summed over the scene's ray sets."));
    } else {
        note.push_str(&format!("y: {y_what}."));
    }
    note.push_str(" 0 is drawn in the grey band below the log axis.");
    if timed {
        note.push_str(" Dashed: the Pareto front through the ringed points — no other tracer is both faster and less wrong (lower left is better).");
    }
    if exact {
        note.push_str(" Per ray set and per kind of error (false miss, false hit, wrong primitive, self-hit): summary.md.");
    }
    match rows.iter().find(|r| r.stress) {
        Some(r) if r.categorical => note.push_str(" Stress row: the stress file has no timings, so its panels show the error figures per tracer (x: one position per tracer, colours as in the legend), summed over every case."),
        Some(_) => note.push_str(" Stress row: ns per ray with every thread over all stress cases (tiny scenes: a rough figure), errors summed over every case."),
        None => {}
    }
    let note_h = footnote_height(&note, width);
    let height = HEADER_H + body_h + note_h;
    let root = SVGBackend::new(path, (width, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let body = header(
        &root,
        "Trace time against error: one point per structure spec and Embree mode",
        caption,
    )?;
    let (plots, legend) = body.split_horizontally(cols * pw);
    draw_legend(&legend.margin(30, 0, 0, 0), Some("legend"), &entries)?;
    // One y axis per figure for the run's rows (so scenes compare), one for the stress row.
    let axis = |stress: bool, k: usize| {
        YAxis::of(
            rows.iter()
                .filter(|r| r.stress == stress)
                .flat_map(|r| r.points.iter().filter_map(|p| p.y[k])),
            figs[k].floor(),
        )
    };
    let mut rest = plots;
    for r in &rows {
        let (row_area, below) = rest.split_vertically(ph);
        rest = below;
        let stress = r.stress;
        // The row's title (scene or stress suite) above its panels.
        let (strip, row_area) = row_area.split_vertically(26);
        strip.draw(&Text::new(
            r.title.clone(),
            (12, 8),
            (FONT, 16).into_font().style(FontStyle::Bold),
        ))?;
        let panels = row_area.split_evenly((1, figs.len()));
        let xs: Vec<f64> = r.points.iter().filter_map(|p| p.x).collect();
        let (xlo, xhi) = log_range(xs.iter().copied(), None, 1.5);
        let n = r.points.len() as f64;
        for (k, area) in panels.iter().enumerate() {
            let ya = axis(stress, k);
            let title = figs[k].title();
            let mut builder = ChartBuilder::on(area);
            builder
                .caption(title, (FONT, 15))
                .margin(10)
                .x_label_area_size(44)
                .y_label_area_size(74);
            let y_range = (ya.lo..ya.hi).log_scale().with_key_points(ya.ticks());
            // Plot coordinates of the points with a value in this panel.
            let pts: Vec<(usize, f64, f64)> = r
                .points
                .iter()
                .enumerate()
                .filter_map(|(i, p)| {
                    let y = p.y[k]?;
                    let x = if r.categorical {
                        Some(i as f64 + 0.5)
                    } else {
                        p.x
                    };
                    Some((i, x?, y))
                })
                .collect();
            if r.categorical {
                let mut chart = builder.build_cartesian_2d(0f64..n.max(1.0), y_range)?;
                chart
                    .configure_mesh()
                    .disable_x_mesh()
                    .x_labels(0)
                    .x_desc(r.x_desc.clone())
                    .y_desc(figs[k].y_desc())
                    .y_label_formatter(&|y| ya.label(*y))
                    .label_style((FONT, 12))
                    .axis_desc_style((FONT, 13))
                    .light_line_style(RGBColor(240, 240, 240))
                    .draw()?;
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(0.0, ya.lo), (n.max(1.0), ya.zero * BAND)],
                    RGBColor(232, 232, 232).filled(),
                )))?;
                for &(i, x, y) in &pts {
                    let t = &r.points[i].tracer;
                    let c = palette.color(t);
                    let q = (x, ya.map(y));
                    chart
                        .draw_series([PathElement::new(vec![(x, ya.lo), q], c.stroke_width(3))])?;
                    if is_embree(t) {
                        chart.draw_series([TriangleMarker::new(q, 6, c.filled())])?;
                        chart.draw_series([EmptyElement::at(q)
                            + PathElement::new(triangle_outline(6), BLACK.stroke_width(1))])?;
                    } else {
                        chart.draw_series([Circle::new(q, 5, c.filled())])?;
                    }
                }
                continue;
            }
            let mut chart = builder.build_cartesian_2d(
                (xlo..xhi).log_scale().with_key_points(log_ticks(xlo, xhi)),
                y_range,
            )?;
            chart
                .configure_mesh()
                .x_desc(r.x_desc.clone())
                .y_desc(figs[k].y_desc())
                .x_label_formatter(&|x| tick_label(*x))
                .y_label_formatter(&|y| ya.label(*y))
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 13))
                .light_line_style(RGBColor(240, 240, 240))
                .bold_line_style(RGBColor(220, 220, 220))
                .draw()?;
            chart.draw_series(std::iter::once(Rectangle::new(
                [(xlo, ya.lo), (xhi, ya.zero * BAND)],
                RGBColor(232, 232, 232).filled(),
            )))?;
            if pts.is_empty() {
                let (px, py) = chart.backend_coord(&((xlo * xhi).sqrt(), (ya.zero * ya.hi).sqrt()));
                root.draw(&Text::new(
                    "no data for this figure",
                    (px, py),
                    (FONT, 14)
                        .into_font()
                        .color(&RGBColor(120, 120, 120))
                        .pos(Pos::new(HPos::Center, VPos::Center)),
                ))?;
            }
            // Pareto front: a step line through the non-dominated points.
            let real: Vec<(f64, f64)> = pts.iter().map(|&(_, x, y)| (x, y)).collect();
            let front = pareto(&real);
            if !front.is_empty() {
                let mut line = vec![(real[front[0]].0, ya.hi)];
                for (j, &i) in front.iter().enumerate() {
                    let (x, y) = (real[i].0, ya.map(real[i].1));
                    if j > 0 {
                        let prev = line.last().copied().unwrap();
                        line.push((x, prev.1));
                    }
                    line.push((x, y));
                }
                let last = *line.last().unwrap();
                line.push((xhi, last.1));
                chart.draw_series(dashed(&line, 14))?;
                chart.draw_series(front.iter().map(|&i| {
                    Circle::new((real[i].0, ya.map(real[i].1)), 9, BLACK.stroke_width(1))
                }))?;
            }
            for &(i, x, y) in &pts {
                let t = &r.points[i].tracer;
                let c = palette.color(t);
                let q = (x, ya.map(y));
                if is_embree(t) {
                    chart.draw_series([TriangleMarker::new(q, 6, c.filled())])?;
                    chart.draw_series([EmptyElement::at(q)
                        + PathElement::new(triangle_outline(6), BLACK.stroke_width(1))])?;
                } else {
                    chart.draw_series([Circle::new(q, 5, c.filled())])?;
                }
            }
        }
    }
    footnote(&root, &note, (height - note_h + 4) as i32)?;
    root.present()?;
    Ok(true)
}

/// A dashed polyline in data coordinates on log-log axes: every segment cut into `n` pieces
/// (equal in log space, so equal on screen), every second drawn.
fn dashed(pts: &[(f64, f64)], n: usize) -> Vec<PathElement<(f64, f64)>> {
    let mut out = Vec::new();
    for w in pts.windows(2) {
        let (a, b) = ((w[0].0.ln(), w[0].1.ln()), (w[1].0.ln(), w[1].1.ln()));
        let p = |t: f64| ((a.0 + (b.0 - a.0) * t).exp(), (a.1 + (b.1 - a.1) * t).exp());
        for i in (0..n).step_by(2) {
            let (t0, t1) = (i as f64 / n as f64, (i + 1) as f64 / n as f64);
            out.push(PathElement::new(vec![p(t0), p(t1)], BLACK.stroke_width(2)));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pareto_front_is_the_non_dominated_points() {
        let pts = [
            (1.0, 5.0),
            (2.0, 1.0),
            (3.0, 0.0),
            (2.5, 2.0),
            (1.0, 6.0),
            (4.0, 0.0),
        ];
        assert_eq!(pareto(&pts), [0, 1, 2]);
        assert_eq!(pareto(&[(1.0, 0.0), (1.0, 0.0)]).len(), 1);
        assert!(pareto(&[]).is_empty());
    }

    #[test]
    fn zero_band_sits_a_decade_below_the_smallest_error() {
        let a = YAxis::of([0.0, 977.0, 5000.0].into_iter(), 1.0);
        assert_eq!(a.zero, 10.0);
        assert!(a.lo < a.zero && a.hi >= 5000.0);
        assert_eq!(a.map(0.0), 10.0);
        assert_eq!(a.label(10.0), "0");
        assert_eq!(a.ticks()[0], 10.0);
        assert!(a.ticks().contains(&100.0));
        let all_zero = YAxis::of([0.0, 0.0].into_iter(), 0.1);
        assert!((all_zero.zero - 0.01).abs() < 1e-12);
    }

    #[test]
    fn errors_are_summed_over_ray_sets() {
        let mut a = Acc::default();
        a.add(
            &serde_json::json!({"rays": 1000, "false_miss": 1, "false_hit": 0, "wrong_prim": 1,
            "secondary_rays": 500, "self_hit": 1, "exact_hits": 100, "ulp_mean": 1.0}),
        );
        a.add(
            &serde_json::json!({"rays": 1000, "false_miss": 0, "false_hit": 0, "wrong_prim": 0,
            "secondary_rays": 0, "self_hit": 0, "exact_hits": 300, "ulp_mean": 0.0}),
        );
        assert_eq!(a.get(Figure::Wrong), Some(1000.0));
        assert_eq!(a.get(Figure::SelfHit), Some(2000.0));
        assert_eq!(a.get(Figure::Ulp), Some(0.25));
        assert_eq!(Acc::default().get(Figure::Wrong), None);
    }
}
