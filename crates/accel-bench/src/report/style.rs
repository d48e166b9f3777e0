//! The look shared by every plot of the report: one colour per structure across all plots (Embree's
//! modes in greys), legends in their own area beside the plot (never over the data), a title with
//! the machine and Embree in a subtitle, and the tick labels of log axes.

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde_json::Value;

/// Font family of every text (the SVG names it; no font is loaded).
pub const FONT: &str = "sans-serif";

/// Colours of our structures, in the order they first appear in a results file. No grey: greys
/// are Embree's.
const OURS: [RGBColor; 18] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(174, 199, 232),
    RGBColor(255, 187, 120),
    RGBColor(152, 223, 138),
    RGBColor(255, 152, 150),
    RGBColor(197, 176, 213),
    RGBColor(196, 156, 148),
    RGBColor(247, 182, 210),
    RGBColor(219, 219, 141),
    RGBColor(158, 218, 229),
];

/// The bar of Embree's 8-wide packet queries in the throughput plot (not a mode of its own).
pub const EMBREE_PACKETS: &str = "embree packets 8";

/// Whether a tracer name is one of Embree's modes (or its packet bar).
pub fn is_embree(tracer: &str) -> bool {
    tracer.starts_with("embree")
}

/// One colour per tracer for a whole report, so a structure has the same colour in every plot.
pub struct Palette {
    /// Our structure specs in order of first appearance.
    ours: Vec<String>,
    /// Specs whose structure does not promise brute force's answers (`exact_contract == false`).
    inexact: Vec<String>,
}

impl Palette {
    /// Our structures as the results file lists them: `config.accels`, then every record, heatmap
    /// and scaling member in file order.
    pub fn from_results(v: &Value) -> Palette {
        let mut ours: Vec<String> = Vec::new();
        let mut add = |s: &str| {
            if !is_embree(s) && !ours.iter().any(|o| o == s) {
                ours.push(s.to_string());
            }
        };
        for a in v["config"]["accels"].as_array().into_iter().flatten() {
            if let Some(s) = a.as_str() {
                add(s);
            }
        }
        for r in v["records"].as_array().into_iter().flatten() {
            if let Some(s) = r["accel"]["spec"].as_str() {
                add(s);
            }
        }
        for h in v["heatmaps"].as_array().into_iter().flatten() {
            if let Some(s) = h["spec"].as_str() {
                add(s);
            }
        }
        for f in v["scaling"].as_array().into_iter().flatten() {
            if let Some(s) = f["member"].as_str() {
                add(s);
            }
        }
        let inexact = v["records"]
            .as_array()
            .into_iter()
            .flatten()
            .filter(|r| r["accel"]["exact_contract"].as_bool() == Some(false))
            .filter_map(|r| r["accel"]["spec"].as_str().map(str::to_string))
            .collect();
        Palette { ours, inexact }
    }

    /// Add tracers of another file (a stress file) after the results file's own.
    pub fn extend<'a>(&mut self, tracers: impl IntoIterator<Item = &'a str>) {
        for t in tracers {
            if !is_embree(t) && !self.ours.iter().any(|o| o == t) {
                self.ours.push(t.to_string());
            }
        }
    }

    /// The colour of a structure spec or Embree mode.
    pub fn color(&self, tracer: &str) -> RGBColor {
        match tracer {
            "embree" => RGBColor(0, 0, 0),
            "embree-robust" => RGBColor(105, 105, 105),
            "embree:quality=low" => RGBColor(150, 150, 150),
            "embree:quality=medium" => RGBColor(195, 195, 195),
            "embree3" => RGBColor(120, 70, 30),
            "embree3-robust" => RGBColor(180, 130, 90),
            EMBREE_PACKETS => RGBColor(70, 90, 130),
            t if is_embree(t) => RGBColor(125, 125, 125),
            t => {
                let i = self
                    .ours
                    .iter()
                    .position(|o| o == t)
                    .unwrap_or(self.ours.len());
                OURS[i % OURS.len()]
            }
        }
    }

    /// The legend text of a tracer: the spec, marked when it does not promise exact answers.
    pub fn label(&self, tracer: &str) -> String {
        let name = tracer.split(':').next().unwrap_or(tracer);
        if crate::specs::is_peer(name) && self.inexact.iter().any(|s| s == tracer) {
            // A third-party crate: compared by tolerance, never bit for bit.
            format!("{tracer} (peer, tolerance)")
        } else if self.inexact.iter().any(|s| s == tracer) {
            format!("{tracer} (inexact)")
        } else {
            tracer.to_string()
        }
    }

    /// Sort tracers as the legends list them: ours in order of appearance, then Embree's modes.
    pub fn order(&self, tracers: &mut [String]) {
        let rank = |t: &str| -> (usize, usize, String) {
            match self.ours.iter().position(|o| o == t) {
                Some(i) => (0, i, String::new()),
                None => {
                    let e = [
                        "embree",
                        "embree-robust",
                        "embree:quality=low",
                        "embree:quality=medium",
                        "embree3",
                        "embree3-robust",
                        EMBREE_PACKETS,
                    ];
                    (
                        1,
                        e.iter().position(|m| *m == t).unwrap_or(e.len()),
                        t.into(),
                    )
                }
            }
        };
        tracers.sort_by_key(|t| rank(t));
    }
}

/// The corners of plotters' triangle marker of `size` as pixel offsets, closed: its black outline
/// (plotters' marker only fills), drawn over Embree's points so that light greys show on white.
pub fn triangle_outline(size: i32) -> Vec<(i32, i32)> {
    let mut v: Vec<(i32, i32)> = [-90.0f64, -210.0, -330.0, -90.0]
        .iter()
        .map(|d| d.to_radians())
        .map(|r| {
            (
                (r.cos() * size as f64).ceil() as i32,
                (r.sin() * size as f64).ceil() as i32,
            )
        })
        .collect();
    v.dedup();
    v
}

/// The machine and Embree of a results file, for every plot's subtitle.
pub fn machine_caption(v: &Value) -> String {
    let m = &v["machine"];
    let date = m["date"].as_str().unwrap_or("?");
    format!(
        "{}, {} cores · Embree {} ({}) · run {}",
        m["cpu"].as_str().unwrap_or("?"),
        m["cores"]
            .as_u64()
            .map_or("?".to_string(), |c| c.to_string()),
        v["embree"]["version"].as_str().unwrap_or("?"),
        v["embree"]["isa"].as_str().unwrap_or("?"),
        date.split('T').next().unwrap_or(date),
    )
}

/// Height of the title block [`header`] draws.
pub const HEADER_H: u32 = 58;

/// Draw a plot's title and subtitle (the machine) at the top of `root`; returns the area below.
pub fn header<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    subtitle: &str,
) -> Result<DrawingArea<DB, Shift>>
where
    DB::ErrorType: 'static,
{
    root.draw(&Text::new(
        title.to_string(),
        (14, 10),
        (FONT, 20).into_font().style(FontStyle::Bold),
    ))?;
    root.draw(&Text::new(
        subtitle.to_string(),
        (14, 36),
        (FONT, 14).into_font().color(&RGBColor(70, 70, 70)),
    ))?;
    Ok(root.split_vertically(HEADER_H).1)
}

/// Font size of footnotes.
const NOTE_SIZE: f64 = 13.0;
/// Line height of footnotes.
const NOTE_LINE: u32 = 18;

/// `text` cut into lines of at most `width` pixels at font size `size`, at spaces.
pub fn wrap(text: &str, width: u32, size: f64) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split(' ') {
        let candidate = if line.is_empty() {
            word.to_string()
        } else {
            format!("{line} {word}")
        };
        if !line.is_empty() && text_width(&candidate, size) > width {
            lines.push(std::mem::replace(&mut line, word.to_string()));
        } else {
            line = candidate;
        }
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

/// Height of the footnote block for `text` on a plot `width` pixels wide.
pub fn footnote_height(text: &str, width: u32) -> u32 {
    wrap(text, width.saturating_sub(28), NOTE_SIZE).len() as u32 * NOTE_LINE + 12
}

/// A note at the bottom of a plot (what the marks mean), wrapped to the plot's width, starting at
/// `y`.
pub fn footnote<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, text: &str, y: i32) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let width = root.dim_in_pixel().0;
    for (i, line) in wrap(text, width.saturating_sub(28), NOTE_SIZE)
        .into_iter()
        .enumerate()
    {
        root.draw(&Text::new(
            line,
            (14, y + (i as u32 * NOTE_LINE) as i32),
            (FONT, NOTE_SIZE).into_font().color(&RGBColor(60, 60, 60)),
        ))?;
    }
    Ok(())
}

/// Estimated width in pixels of `text` at plotters font size `size` (SVG shows it at size/1.24).
pub fn text_width(text: &str, size: f64) -> u32 {
    (text.chars().count() as f64 * size * 0.45).ceil() as u32
}

/// How a legend entry is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mark {
    /// A filled box (bars), outlined in black when `outlined`.
    Bar {
        /// Black outline (Embree's bars).
        outlined: bool,
    },
    /// A filled circle (our points).
    Circle,
    /// A filled triangle with a black outline (Embree's points).
    Triangle,
    /// A line with a circle (our fitted lines and series).
    LineCircle,
    /// A line with a triangle (Embree's fitted lines and series).
    LineTriangle,
    /// A dashed black line (the Pareto front, the reference line at 1).
    Dashed,
    /// A short black tick (p99 whiskers).
    Tick,
}

/// One legend row.
#[derive(Clone, Debug)]
pub struct LegendEntry {
    /// Text.
    pub label: String,
    /// Colour of the mark.
    pub color: RGBColor,
    /// The mark.
    pub mark: Mark,
}

impl LegendEntry {
    /// An entry.
    pub fn new(label: impl Into<String>, color: RGBColor, mark: Mark) -> LegendEntry {
        LegendEntry {
            label: label.into(),
            color,
            mark,
        }
    }
}

/// Row height of a legend.
const LEGEND_ROW: i32 = 19;

/// Width a legend needs for its longest label (and title).
pub fn legend_width(entries: &[LegendEntry], title: Option<&str>) -> u32 {
    let longest = entries
        .iter()
        .map(|e| text_width(&e.label, 13.0))
        .chain(title.map(|t| text_width(t, 14.0)))
        .max()
        .unwrap_or(0);
    (longest + 50).clamp(140, 420)
}

/// Height a legend needs.
pub fn legend_height(entries: &[LegendEntry], title: Option<&str>) -> u32 {
    (entries.len() as i32 * LEGEND_ROW + if title.is_some() { 28 } else { 8 } + 10) as u32
}

/// Draw a legend in its own area (beside the plot, so it never covers data): one row per entry.
pub fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: Option<&str>,
    entries: &[LegendEntry],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let mut y = 8;
    if let Some(t) = title {
        area.draw(&Text::new(
            t.to_string(),
            (8, y),
            (FONT, 14).into_font().style(FontStyle::Bold),
        ))?;
        y += 22;
    }
    let font = (FONT, 13).into_font();
    for e in entries {
        let (cx, cy) = (18, y + LEGEND_ROW / 2 - 1);
        let c = e.color;
        match e.mark {
            Mark::Bar { outlined } => {
                area.draw(&Rectangle::new(
                    [(cx - 8, cy - 6), (cx + 8, cy + 6)],
                    c.filled(),
                ))?;
                if outlined {
                    area.draw(&Rectangle::new(
                        [(cx - 8, cy - 6), (cx + 8, cy + 6)],
                        BLACK.stroke_width(1),
                    ))?;
                }
            }
            Mark::Circle => area.draw(&Circle::new((cx, cy), 5, c.filled()))?,
            Mark::Triangle => {
                area.draw(&TriangleMarker::new((cx, cy), 6, c.filled()))?;
                area.draw(
                    &(EmptyElement::at((cx, cy))
                        + PathElement::new(triangle_outline(6), BLACK.stroke_width(1))),
                )?;
            }
            Mark::LineCircle => {
                area.draw(&PathElement::new(
                    vec![(cx - 12, cy), (cx + 12, cy)],
                    c.stroke_width(2),
                ))?;
                area.draw(&Circle::new((cx, cy), 4, c.filled()))?;
            }
            Mark::LineTriangle => {
                area.draw(&PathElement::new(
                    vec![(cx - 12, cy), (cx + 12, cy)],
                    c.stroke_width(2),
                ))?;
                area.draw(&TriangleMarker::new((cx, cy), 5, c.filled()))?;
                area.draw(
                    &(EmptyElement::at((cx, cy))
                        + PathElement::new(triangle_outline(5), BLACK.stroke_width(1))),
                )?;
            }
            Mark::Dashed => {
                for k in 0..3 {
                    let x = cx - 12 + 9 * k;
                    area.draw(&PathElement::new(
                        vec![(x, cy), (x + 5, cy)],
                        c.stroke_width(2),
                    ))?;
                }
            }
            Mark::Tick => {
                area.draw(&PathElement::new(
                    vec![(cx - 6, cy), (cx + 6, cy)],
                    c.stroke_width(2),
                ))?;
                area.draw(&PathElement::new(
                    vec![(cx, cy), (cx, cy + 6)],
                    c.stroke_width(1),
                ))?;
            }
        }
        area.draw(&Text::new(
            e.label.clone(),
            (36, cy),
            font.clone()
                .color(&BLACK)
                .pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
        y += LEGEND_ROW;
    }
    Ok(())
}

/// `x` with `digits` significant digits in fixed notation (`0.001272`, `12.3`).
pub fn significant(x: f64, digits: i32) -> String {
    if !(x.is_finite() && x > 0.0) {
        return format!("{x}");
    }
    let decimals = (digits - 1 - x.log10().floor() as i32).max(0) as usize;
    format!("{x:.decimals$}")
}

/// A log axis label for a ray count: `2e4` from 1000 on when the mantissa is whole, else the
/// integer.
pub fn count_label(x: f64) -> String {
    let e = x.log10().floor();
    let m = x / 10f64.powf(e);
    if e >= 3.0 && (m - m.round()).abs() <= 1e-6 {
        format!("{}e{e}", m.round())
    } else {
        format!("{x:.0}")
    }
}

/// A log axis label for seconds: two significant digits, trailing zeros dropped.
pub fn seconds_label(y: f64) -> String {
    let t = significant(y, 2);
    if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    }
}

/// A tick label for any positive figure: like [`seconds_label`] from 1e-3 to 1e5, else `2e6`,
/// `5e-5`; 0 as `0`.
pub fn tick_label(y: f64) -> String {
    if y == 0.0 {
        return "0".into();
    }
    let e = y.abs().log10().floor();
    if (-3.0..5.0).contains(&e) {
        return seconds_label(y);
    }
    let m = y / 10f64.powf(e);
    if (m - m.round()).abs() <= 1e-6 {
        format!("{}e{e}", m.round())
    } else {
        format!("{m:.1}e{e}")
    }
}

/// A byte count with a binary prefix (`1.4 MiB`).
pub fn bytes_label(b: f64) -> String {
    if !b.is_finite() {
        return "–".into();
    }
    let units = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut x = b;
    let mut u = 0;
    while x >= 1024.0 && u + 1 < units.len() {
        x /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{x:.0} B")
    } else {
        format!("{x:.1} {}", units[u])
    }
}

/// Tick values of a log axis over `[lo, hi]`: 1, 2, 5 × 10^k, or only the powers of ten when the
/// range spans more than three decades (every second power beyond ten decades).
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let wide = hi / lo > 1e3;
    let step = if hi / lo > 1e10 { 2 } else { 1 };
    let mut v = Vec::new();
    let mut e = lo.log10().floor() as i32;
    while 10f64.powi(e) <= hi {
        for m in [1.0, 2.0, 5.0] {
            let t = m * 10f64.powi(e);
            if (m == 1.0 || !wide) && t >= lo && t <= hi && (m != 1.0 || e % step == 0) {
                v.push(t);
            }
        }
        e += 1;
    }
    v
}

/// A log range around positive `values`: from `min / pad` to `max · pad`, also covering `keep`.
pub fn log_range(values: impl IntoIterator<Item = f64>, keep: Option<f64>, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, 0f64);
    for x in values.into_iter().chain(keep) {
        if x.is_finite() && x > 0.0 {
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    if !(lo.is_finite() && hi > 0.0) {
        return (0.1, 10.0);
    }
    if hi / lo < 4.0 {
        let m = (hi * lo).sqrt();
        lo = lo.min(m / 2.0);
        hi = hi.max(m * 2.0);
    }
    (lo / pad, hi * pad)
}

/// Geometric mean of the positive, finite values (`None` if there are none).
pub fn geomean(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (mut s, mut n) = (0.0, 0usize);
    for x in values {
        if x.is_finite() && x > 0.0 {
            s += x.ln();
            n += 1;
        }
    }
    (n > 0).then(|| (s / n as f64).exp())
}

/// A file name for any spec or scene name: letters, digits, `-`, `_` and `.` kept, every other
/// character (`:`, `=`, `,`, `/`, spaces) becomes `_`; never empty, never starting with a dot.
pub fn file_stem(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() || s.starts_with('.') {
        s.insert(0, '_');
    }
    s
}

/// [`file_stem`] of each name, made unique by a `-2`, `-3`, … suffix where two names map to the
/// same stem (`a:b` and `a=b`).
pub fn unique_stems<'a>(names: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for n in names {
        let base = file_stem(n);
        let mut s = base.clone();
        let mut k = 2;
        while out.iter().any(|o| o.eq_ignore_ascii_case(&s)) {
            s = format!("{base}-{k}");
            k += 1;
        }
        out.push(s);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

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
        assert_eq!(tick_label(2e6), "2e6");
        assert_eq!(tick_label(5e-5), "5e-5");
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(300.0), "300");
        assert_eq!(bytes_label(1536.0), "1.5 KiB");
        assert_eq!(bytes_label(100.0), "100 B");
    }

    #[test]
    fn file_names_are_sanitised_and_unique() {
        assert_eq!(file_stem("kdtree:kernel=mt"), "kdtree_kernel_mt");
        assert_eq!(
            file_stem("ray5d:test=sat,max_prims=2"),
            "ray5d_test_sat_max_prims_2"
        );
        assert_eq!(file_stem("../x.obj"), "_.._x.obj");
        assert_eq!(file_stem(""), "_");
        assert_eq!(
            unique_stems(["a:b", "a=b", "c", "A_B"]),
            ["a_b", "a_b-2", "c", "A_B-3"]
        );
    }

    #[test]
    fn peers_are_labelled_as_compared_by_tolerance() {
        let v = serde_json::json!({
            "records": [{"accel": {"name": "tinybvh", "spec": "tinybvh:layout=bvh", "exact_contract": false}},
                        {"accel": {"name": "kdtree", "spec": "kdtree:exact=false", "exact_contract": false}},
                        {"accel": {"name": "obvhs", "spec": "obvhs", "exact_contract": false}}],
        });
        let p = Palette::from_results(&v);
        assert_eq!(
            p.label("tinybvh:layout=bvh"),
            "tinybvh:layout=bvh (peer, tolerance)"
        );
        assert_eq!(p.label("obvhs"), "obvhs (peer, tolerance)");
        assert_eq!(
            p.label("kdtree:exact=false"),
            "kdtree:exact=false (inexact)"
        );
    }

    #[test]
    fn palette_is_one_colour_per_structure_and_greys_for_embree() {
        let v = serde_json::json!({
            "config": {"accels": ["kdtree", "grid"]},
            "records": [{"accel": {"spec": "octree", "exact_contract": true}},
                        {"accel": {"spec": "kdtree:exact=false", "exact_contract": false}}],
        });
        let p = Palette::from_results(&v);
        let c: Vec<RGBColor> = ["kdtree", "grid", "octree", "kdtree:exact=false"]
            .iter()
            .map(|t| p.color(t))
            .collect();
        for i in 0..c.len() {
            for j in 0..i {
                assert_ne!(c[i], c[j], "{i} {j}");
            }
        }
        assert_eq!(p.color("kdtree"), OURS[0]);
        let RGBColor(r, g, b) = p.color("embree-robust");
        assert!(r == g && g == b, "Embree's modes are grey");
        assert_eq!(
            p.label("kdtree:exact=false"),
            "kdtree:exact=false (inexact)"
        );
        let mut t: Vec<String> = ["embree-robust", "octree", "embree", "kdtree"]
            .map(String::from)
            .to_vec();
        p.order(&mut t);
        assert_eq!(t, ["kdtree", "octree", "embree", "embree-robust"]);
    }

    #[test]
    fn footnotes_wrap_at_spaces() {
        let text = "aaaa bbbb cccc dddd";
        let w = text_width("aaaa bbbb", NOTE_SIZE);
        assert_eq!(wrap(text, w, NOTE_SIZE), ["aaaa bbbb", "cccc dddd"]);
        assert_eq!(wrap("x", 1, NOTE_SIZE), ["x"], "a long word stays whole");
        assert_eq!(footnote_height(text, w + 28), 2 * NOTE_LINE + 12);
    }

    #[test]
    fn geomean_and_ranges() {
        assert!((geomean([1.0, 4.0]).unwrap() - 2.0).abs() < 1e-12);
        assert_eq!(geomean([0.0, f64::NAN]), None);
        let (lo, hi) = log_range([2.0, 3.0], Some(1.0), 1.5);
        assert!(lo < 1.0 / 1.5 + 1e-9 && hi >= 4.5, "{lo} {hi}");
    }
}
