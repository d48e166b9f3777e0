//! `index.html`: one self-contained page with the run's machine and date, every plot by relative
//! link with what it shows, a heatmap grid per scene (shaded image, then one column per structure,
//! one row per counter with its colour scale) and summary.md inline.

use super::heatmaps::{upscale, SceneMaps};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Escape text for HTML.
pub fn html_escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// What a plot shows, by file name.
fn describe(name: &str) -> &'static str {
    match name {
        "time_ratio.svg" => "Trace time relative to Embree fast (same rays, measured interleaved) per scene and structure, single thread and with every thread; Embree's robust mode, other build qualities and 8-wide packets as bars too. Log scale, lower is faster.",
        "time_vs_error.svg" => "Nanoseconds per ray against error (against the exact reference where the run has it), one point per structure spec and Embree mode, one row per scene (and the stress suite); the dashed step line is the Pareto front. Zero errors sit in the grey band.",
        "break_even.svg" => "Build + trace seconds against the number of rays (log-log): from which ray count a structure's build pays off.",
        "memory.svg" => "Structure bytes per scene triangle, ours against Embree's modes (log).",
        "counters.svg" => "Traversal counters per ray (inner nodes, leaves, triangle tests, grid cells) per scene and structure: mean as the bar, p99 as the whisker.",
        "build_scaling.svg" => "Build time against triangles (log-log) with the fitted power law per structure and Embree mode (exponent in the legend).",
        "trace_scaling.svg" => "Trace time of the ray set against triangles (log-log) with the fitted power law.",
        "memory_scaling.svg" => "Structure bytes against triangles (log-log) with the fitted power law.",
        "compare.svg" => "Time relative to Embree, this run over the compared run, per structure (log; 1 = unchanged).",
        "stress.svg" => "Stress suite: wrong answers against exact per case and tracer.",
        _ => "",
    }
}

/// The page. `written` is every file the report wrote (plots, images, summary); `maps` the
/// heatmap scenes (their images are shown in the grids, not as figures).
pub fn index_html(
    v: &Value,
    results: &Path,
    out: &Path,
    written: &[PathBuf],
    maps: &[SceneMaps],
) -> String {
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
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>accel-bench report: {}</title>\n<style>body{{font-family:sans-serif;max-width:1600px;margin:1em auto;padding:0 1em}}figure>a>img{{max-width:100%;border:1px solid #ccc}}figure{{margin:1.5em 0}}figcaption{{color:#333}}pre{{background:#f6f6f6;padding:1em;overflow-x:auto;font-size:12px}}.hm{{overflow-x:auto}}.hm table{{border-collapse:collapse}}.hm td,.hm th{{padding:3px;vertical-align:top;text-align:center;font-size:12px}}.hm th{{font-weight:normal;max-width:170px;word-break:break-all}}.hm img.map{{width:168px;image-rendering:pixelated;border:1px solid #ccc}}.hm th.rh{{text-align:left;min-width:230px;max-width:250px;word-break:normal}}.hm img.scale{{width:230px}}</style>\n</head>\n<body>",
        html_escape(&results.display().to_string())
    );
    let _ = writeln!(
        h,
        "<h1>accel-bench report</h1>\n<p>Results file <code>{}</code> (kind <code>{}</code>, schema {}), run on {} ({} cores, host {}), {}, git {}; Embree {} ({}).</p>",
        html_escape(&results.display().to_string()),
        html_escape(v["kind"].as_str().unwrap_or("?")),
        v["schema_version"],
        field("cpu"),
        m["cores"],
        field("host"),
        field("date"),
        field("git_revision"),
        html_escape(v["embree"]["version"].as_str().unwrap_or("?")),
        html_escape(v["embree"]["isa"].as_str().unwrap_or("?")),
    );
    let in_maps = |p: &Path| rel(p).starts_with("heatmaps/");
    let plots: Vec<&PathBuf> = written
        .iter()
        .filter(|p| matches!(p.extension().and_then(|e| e.to_str()), Some("svg" | "png")))
        .filter(|p| !in_maps(p))
        .collect();
    let _ = writeln!(h, "<h2>Plots</h2>\n<ul>");
    for p in &plots {
        let r = html_escape(&rel(p));
        let _ = writeln!(h, "<li><a href=\"#{r}\">{r}</a></li>");
    }
    if !maps.is_empty() {
        let _ = writeln!(h, "<li><a href=\"#heatmaps\">heatmaps</a>: ");
        let links: Vec<String> = maps
            .iter()
            .map(|s| {
                format!(
                    "<a href=\"#heatmaps-{}\">{}</a>",
                    html_escape(&s.stem),
                    html_escape(&s.scene)
                )
            })
            .collect();
        let _ = writeln!(h, "{}</li>", links.join(", "));
    }
    let _ = writeln!(h, "</ul>");
    for p in &plots {
        let r = html_escape(&rel(p));
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let _ = writeln!(
            h,
            "<figure id=\"{r}\"><a href=\"{r}\"><img src=\"{r}\" alt=\"{r}\"></a><figcaption><code>{r}</code>: {}</figcaption></figure>",
            html_escape(describe(name))
        );
    }
    if !maps.is_empty() {
        let _ = writeln!(
            h,
            "<h2 id=\"heatmaps\">Heatmaps</h2>\n<p>Per pixel of a primary-ray image from the scene's camera: the plain shaded image first (grey: |cos| of the hit angle; blue: miss), then one column per structure. One colour scale per scene and counter, shared by every structure so that they compare (viridis, log(1 + count); its maximum is stated). Click an image for the full size.</p>"
        );
    }
    for s in maps {
        let (w, hh) = s.size;
        let _ = writeln!(
            h,
            "<h3 id=\"heatmaps-{}\">{}</h3>\n<p>{w} × {hh} pixels, shown upscaled ×{} (nearest neighbour).</p>\n<div class=\"hm\"><table>",
            html_escape(&s.stem),
            html_escape(&s.scene),
            upscale(w.max(1), hh.max(1))
        );
        let _ = write!(
            h,
            "<tr><th class=\"rh\">counter and colour scale</th><th>shaded</th>"
        );
        for spec in &s.specs {
            let _ = write!(h, "<th><code>{}</code></th>", html_escape(spec));
        }
        let _ = writeln!(h, "</tr>");
        let img = |p: &Path, class: &str, alt: &str| {
            let r = html_escape(&rel(p));
            format!(
                "<a href=\"{r}\"><img class=\"{class}\" src=\"{r}\" alt=\"{}\"></a>",
                html_escape(alt)
            )
        };
        let shaded = s
            .shaded
            .as_ref()
            .map_or("–".to_string(), |p| img(p, "map", "shaded"));
        if s.rows.is_empty() {
            let _ = writeln!(h, "<tr><th class=\"rh\"></th><td>{shaded}</td></tr>");
        }
        for (i, row) in s.rows.iter().enumerate() {
            let clipped: Vec<String> = row
                .clipped
                .iter()
                .map(|(spec, n)| {
                    format!(
                        "<br><code>{}</code>: {n} on every pixel (top colour)",
                        html_escape(spec)
                    )
                })
                .collect();
            let _ = write!(
                h,
                "<tr><th class=\"rh\">{} per pixel<br>scale 0 … {}{}<br>{}</th>",
                html_escape(row.what),
                row.max,
                clipped.join(""),
                img(&row.scale, "scale", &format!("{} scale", row.counter))
            );
            if i == 0 {
                let _ = write!(h, "<td rowspan=\"{}\">{shaded}</td>", s.rows.len());
            }
            for (spec, p) in s.specs.iter().zip(&row.images) {
                match p {
                    Some(p) => {
                        let _ = write!(
                            h,
                            "<td>{}</td>",
                            img(p, "map", &format!("{spec} {}", row.counter))
                        );
                    }
                    None => {
                        let _ = write!(h, "<td>–</td>");
                    }
                }
            }
            let _ = writeln!(h, "</tr>");
        }
        let _ = writeln!(h, "</table></div>");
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
