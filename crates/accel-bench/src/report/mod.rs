//! `accel-bench report`: plots, PNG heatmaps, a Markdown summary and an `index.html` drawn only
//! from a results file, so any old run can be re-drawn (files of schema version 1 draw what they
//! have). One file per plot family:
//!
//! - [`throughput`]: `time_ratio.svg` (time / Embree, single and all threads, Embree's modes);
//! - [`errors`]: `time_vs_error.svg` (ns per ray against error, Pareto front, stress panel);
//! - [`break_even`]: `break_even.svg` (build + trace against rays);
//! - [`memory`]: `memory.svg` (bytes per triangle); [`counters`]: `counters.svg`;
//! - [`scaling`]: `build_scaling.svg`, `trace_scaling.svg`, `memory_scaling.svg` (fitted power laws);
//! - [`heatmaps`]: `heatmaps/<scene>/…png` and their colour scales;
//! - [`compare`]: `--compare OTHER.json` (`compare.svg` and a table);
//! - [`summary`]: `summary.md`; [`html`]: `index.html`.
//!
//! [`bars`] draws every grouped bar chart, [`style`] holds the colours (one per structure across
//! all plots), legends (beside the plot, never over it), captions and tick labels, [`data`] reads
//! the JSON.

mod bars;
mod break_even;
mod compare;
mod counters;
mod data;
mod errors;
mod heatmaps;
mod html;
mod memory;
mod scaling;
mod style;
mod summary;
mod throughput;

use anyhow::{bail, Context, Result};
use clap::Args;
use serde_json::Value;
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
    /// A results file of `accel-bench stress` to draw too (its heatmap, a panel of
    /// time_vs_error.svg and a section of summary.md); `--results` may itself be a stress file.
    #[arg(long, value_name = "FILE")]
    pub stress: Option<PathBuf>,
    /// Another run's results file: ratios current / other per record key (scene, ray kind, count,
    /// structure) in summary.md and compare.svg.
    #[arg(long, value_name = "OTHER.json")]
    pub compare: Option<PathBuf>,
}

fn read_results(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading results file {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is not valid JSON", path.display()))
}

/// The file name of a path, for titles (`old.json`).
fn short_name(p: &Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// Draw the report of a run results file and/or a stress results file (either may be the stress
/// file alone), optionally compared with another run; returns the files written.
pub fn draw_with(
    results: &Path,
    stress: Option<&Path>,
    compare: Option<&Path>,
    out: &Path,
) -> Result<Vec<PathBuf>> {
    let v = read_results(results)?;
    let stress_v = match stress {
        Some(sp) => {
            let sv = read_results(sp)?;
            if sv["kind"] != "stress" {
                bail!(
                    "{} is not a results file of `accel-bench stress` (kind = {})",
                    sp.display(),
                    sv["kind"]
                );
            }
            Some(sv)
        }
        None => None,
    };
    let other = match compare {
        Some(cp) => {
            let ov = read_results(cp)?;
            if ov["kind"] != "run" {
                bail!(
                    "{} is not a results file of `accel-bench run` (kind = {})",
                    cp.display(),
                    ov["kind"]
                );
            }
            Some((short_name(cp), ov))
        }
        None => None,
    };
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let (mut written, maps) = if v["kind"] == "stress" {
        if other.is_some() {
            bail!("--compare needs a run results file as --results, not a stress file");
        }
        (draw_stress_only(&v, out)?, Vec::new())
    } else {
        draw_run(
            &v,
            results,
            stress_v.as_ref(),
            other.as_ref().map(|(n, o)| (n.as_str(), o)),
            out,
        )?
    };
    let p = out.join("index.html");
    crate::results::write_text_atomic(&p, &html::index_html(&v, results, out, &written, &maps))?;
    written.push(p);
    Ok(written)
}

/// A stress results file alone: its heatmap, its panel of time_vs_error.svg and summary.md.
fn draw_stress_only(v: &Value, out: &Path) -> Result<Vec<PathBuf>> {
    let (md, mut written) = crate::stress::draw(v, out)?;
    let mut palette = style::Palette::from_results(&Value::Null);
    palette.extend(data::array(&v["records"]).filter_map(|r| r["tracer"].as_str()));
    let figs = errors::figures(&Value::Null, Some(v));
    let p = out.join("time_vs_error.svg");
    let rows: Vec<errors::PanelRow> = errors::stress_row(v, &figs).into_iter().collect();
    if errors::draw(rows, &figs, &palette, &style::machine_caption(v), &p)? {
        written.push(p);
    }
    let p = out.join("summary.md");
    crate::results::write_text_atomic(&p, &md)?;
    written.push(p);
    Ok(written)
}

/// Every plot, image and the summary of a run results file (without `index.html`); returns the
/// files written and the heatmap scenes.
fn draw_run(
    v: &Value,
    results: &Path,
    stress: Option<&Value>,
    compare: Option<(&str, &Value)>,
    out: &Path,
) -> Result<(Vec<PathBuf>, Vec<heatmaps::SceneMaps>)> {
    if v["kind"] != "run" {
        bail!(
            "{} is not a results file of `accel-bench run` (kind = {})",
            results.display(),
            v["kind"]
        );
    }
    if !v["records"].is_array() {
        bail!("results file has no \"records\" array");
    }
    let rows = data::rows(v);
    let mut palette = style::Palette::from_results(v);
    if let Some(s) = stress {
        palette.extend(data::array(&s["records"]).filter_map(|r| r["tracer"].as_str()));
    }
    let caption = style::machine_caption(v);
    let mut written = Vec::new();
    let mut plot = |name: &str, f: &dyn Fn(&Path) -> Result<bool>| -> Result<()> {
        let p = out.join(name);
        if f(&p)? {
            written.push(p);
        }
        Ok(())
    };
    plot("time_ratio.svg", &|p| {
        throughput::draw(v, &rows, &palette, &caption, p)
    })?;
    let figs = errors::figures(v, stress);
    plot("time_vs_error.svg", &|p| {
        let mut panel_rows = errors::run_rows(v, &figs);
        panel_rows.extend(stress.and_then(|s| errors::stress_row(s, &figs)));
        errors::draw(panel_rows, &figs, &palette, &caption, p)
    })?;
    // Only when some (scene, ray kind) was run at two or more counts.
    let panels = break_even::break_even_panels(v, &rows);
    plot("break_even.svg", &|p| {
        if panels.is_empty() {
            return Ok(false);
        }
        break_even::break_even_chart(&panels, &palette, &caption, p)?;
        Ok(true)
    })?;
    plot("memory.svg", &|p| memory::draw(v, &palette, &caption, p))?;
    plot("counters.svg", &|p| {
        counters::draw(v, &palette, &caption, p)
    })?;
    written.extend(scaling::draw(v, &palette, &caption, out)?);
    let compared = compare.map(|(name, o)| (name, o, compare::compare(v, o)));
    if let Some((name, _, c)) = &compared {
        let p = out.join("compare.svg");
        if compare::draw(c, name, &palette, &caption, &p)? {
            written.push(p);
        }
    }
    let mut md = summary::summary(v, &rows, &panels);
    if let Some((name, o, c)) = &compared {
        md.push_str(&compare::table(name, o, c));
    }
    if let Some(s) = stress {
        let (smd, w) = crate::stress::draw(s, out)?;
        md.push('\n');
        md.push_str(&smd);
        written.extend(w);
    }
    let (maps, w) = heatmaps::draw(v, out)?;
    written.extend(w);
    let p = out.join("summary.md");
    crate::results::write_text_atomic(&p, &md)?;
    written.push(p);
    Ok((written, maps))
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
            draw_with(s, None, None, &a.out)?
        }
        s => draw_with(&a.results, s.as_deref(), a.compare.as_deref(), &a.out)?,
    };
    for p in written {
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use break_even::{break_even_chart, break_even_panels};
    use summary::summary;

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
        let rows = data::rows(&v);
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
        break_even_chart(
            &panels,
            &style::Palette::from_results(&v),
            "test machine",
            &p,
        )
        .unwrap();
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
        let written = draw_with(&results, None, None, &out).unwrap();
        assert!(written.contains(&out.join("break_even.svg")));
        let links = check_report(&out, &written);
        assert!(links >= 3, "{links} links");
    }

    /// Check a report folder as a reader would: every SVG parses as XML with an `<svg>` root,
    /// every PNG decodes at 256 pixels or more a side, index.html shows every plot and image by a
    /// relative link (`<img src>`), and every `src`/`href` that is not an anchor names a file in
    /// the folder, every anchor an `id`. Returns the number of file links.
    pub(crate) fn check_report(out: &Path, written: &[PathBuf]) -> usize {
        let index = out.join("index.html");
        assert!(written.contains(&index), "index.html not written");
        let html = std::fs::read_to_string(&index).unwrap();
        for p in written {
            assert!(p.is_file(), "{} reported written but missing", p.display());
            let rel = p.strip_prefix(out).unwrap().to_str().unwrap().to_string();
            match p.extension().and_then(|e| e.to_str()) {
                Some("svg") => {
                    let text = std::fs::read_to_string(p).unwrap();
                    let doc = roxmltree::Document::parse(&text)
                        .unwrap_or_else(|e| panic!("{rel} is not well-formed XML: {e}"));
                    assert_eq!(doc.root_element().tag_name().name(), "svg", "{rel}");
                }
                Some("png") => {
                    let img = image::open(p).unwrap_or_else(|e| panic!("{rel}: {e}"));
                    assert!(
                        img.width() >= 256 && img.height() >= 256,
                        "{rel} is too small"
                    );
                }
                _ => continue,
            }
            assert!(
                html.contains(&format!("src=\"{rel}\"")),
                "{rel} is not shown in index.html"
            );
        }
        let mut links = 0;
        for attr in ["src=\"", "href=\""] {
            for part in html.split(attr).skip(1) {
                let target = &part[..part.find('"').unwrap()];
                if let Some(anchor) = target.strip_prefix('#') {
                    assert!(
                        html.contains(&format!("id=\"{anchor}\"")),
                        "no target for #{anchor}"
                    );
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
        links
    }

    /// Error figures with `wrong` false hits of `rays`.
    fn figures(rays: u64, wrong: u64, ulp: f64) -> Value {
        serde_json::json!({"rays": rays, "exact_hits": rays / 2, "false_miss": 0,
            "false_hit": wrong, "wrong_prim": 0, "neighbour": 0, "invalid_hit": wrong,
            "t_outside": 0, "secondary_rays": 0, "self_hit": 0, "ulp_mean": ulp, "ulp_p99": 1,
            "ulp_max": 2, "false_miss_rate": 0.0, "false_hit_rate": wrong as f64 / rays as f64,
            "self_hit_rate": 0.0, "error_rate": wrong as f64 / rays as f64})
    }

    /// A schema-2 results file as `run` writes it: two scenes, two structures (one spec with
    /// `:` and `=`), two ray kinds, four Embree modes, all-threads timings, counters, errors, a
    /// budget skip, heatmaps (4 × 4) and a shaded image of scene `a`, scaling fits.
    fn full_results() -> Value {
        let specs = ["kdtree", "kdtree:kernel=mt"];
        let mut records = Vec::new();
        let mut embree = Vec::new();
        for (si, scene) in ["a", "b"].iter().enumerate() {
            for kind in ["primary", "shadow"] {
                for (k, spec) in specs.iter().enumerate() {
                    let t = 0.001 * (k + 1) as f64 * (si + 1) as f64;
                    records.push(serde_json::json!({
                        "unit": 0,
                        "scene": {"name": scene, "triangles": 100},
                        "rays": {"kind": kind, "count": 64, "seed": 1},
                        "accel": {"name": "kdtree", "spec": spec, "params": {},
                                  "exact_contract": true},
                        "skipped": null, "budget": null,
                        "build": {"seconds": 0.01, "bytes": 4000 * (k + 1), "references": 150},
                        "trace": {"query": "closest", "threads": 1, "repeats": 3,
                            "median_seconds": t, "min_seconds": t * 0.75, "max_seconds": t * 1.25,
                            "mrays_per_s": 64.0 / t / 1e6,
                            "embree_median_seconds": 0.0005, "embree_min_seconds": 0.0005,
                            "embree_max_seconds": 0.0005, "time_ratio_to_embree": t / 0.0005,
                            "all_threads": {"threads": 2,
                                "ours": {"median_seconds": t / 2.0, "min_seconds": t / 2.0,
                                         "max_seconds": t / 2.0},
                                "embree": {"median_seconds": 0.0003, "min_seconds": 0.0003,
                                           "max_seconds": 0.0003},
                                "mrays_per_s": 1.0, "time_ratio_to_embree": t / 0.0006}},
                        "counters": {"nodes": {"mean": 10.0, "p99": 20},
                                     "leaves": {"mean": 3.0, "p99": 6},
                                     "prims": {"mean": 5.0 + k as f64, "p99": 12},
                                     "cells": {"mean": 0.0, "p99": 0}},
                        "agreement": [],
                        "errors": figures(64, 0, 0.0),
                        "lazy": null,
                        "total_seconds_cold": 0.01 + t,
                    }));
                }
                for (m, mode) in [
                    "embree",
                    "embree-robust",
                    "embree:quality=low",
                    "embree:quality=medium",
                ]
                .iter()
                .enumerate()
                {
                    let t = 0.0005 * (1.0 + 0.1 * m as f64);
                    embree.push(serde_json::json!({
                        "unit": 0, "scene": scene, "triangles": 100, "rays": kind, "count": 64,
                        "mode": mode, "quality": "high", "robust": m == 1,
                        "build": {"seconds": 0.002, "bytes": 9000},
                        "build_seconds_all_threads": 0.001, "build_threads": 2,
                        "median_seconds": t, "min_seconds": t, "max_seconds": t * 1.1,
                        "mrays_per_s": 64.0 / t / 1e6,
                        "packet8": {"median_seconds": t / 2.0, "min_seconds": t / 2.0,
                                    "max_seconds": t / 2.0},
                        "all_threads": {"median_seconds": t / 2.0, "min_seconds": t / 2.0,
                                        "max_seconds": t / 2.0},
                        "threads": 2, "agreement": [],
                        "errors": figures(64, m as u64, 0.5),
                    }));
                }
            }
        }
        records.push(serde_json::json!({
            "unit": 0, "scene": {"name": "b", "triangles": 100},
            "rays": {"kind": "primary", "count": 64, "seed": 1},
            "accel": {"name": "bruteforce", "spec": "bruteforce", "params": {},
                      "exact_contract": true},
            "skipped": "bruteforce skipped: 100 triangles over its budget of 50",
            "budget": {"budget": "tris", "figure": 100.0, "limit": 50.0, "predicted": false},
            "build": null, "trace": null, "counters": null, "agreement": [], "errors": null,
            "lazy": null, "total_seconds_cold": null,
        }));
        let map = |spec: &str, scale: u32| {
            serde_json::json!({"unit": 0, "scene": "a", "spec": spec, "width": 4, "height": 4,
                "nodes": (0..16).map(|i| i * scale).collect::<Vec<u32>>(),
                "leaves": (vec![1u32; 16]), "prims": (vec![7u32; 16]), "cells": (vec![0u32; 16])})
        };
        let fit = |member: &str, metric: &str, e: f64| {
            serde_json::json!({"series": "sphere", "member": member, "metric": metric,
                "exponent": e, "coefficient": 1e-6, "r2": 0.99,
                "points": [[1000, 1e-6 * 1000f64.powf(e)], [4000, 1e-6 * 4000f64.powf(e)]]})
        };
        serde_json::json!({
            "schema_version": 2, "kind": "run", "complete": true, "suite": "ci", "shard": null,
            "machine": {"cpu": "Test CPU", "cores": 2, "rustc": "rustc", "git_revision": "abc",
                        "date": "2026-01-02T03:04:05Z", "host": "h"},
            "embree": {"version": "4.4.0", "isa": "avx2", "threads": 1, "quality": "high"},
            "config": {"accels": specs, "counts": [64]},
            "matrix": [], "done_units": [],
            "records": records,
            "embree_records": embree,
            "heatmaps": [map("kdtree", 1), map("kdtree:kernel=mt", 2)],
            "images": [{"unit": 0, "scene": "a", "width": 4, "height": 4,
                        "shade": (0..16).map(|i| if i < 4 { 0 } else { 100 + i }).collect::<Vec<u32>>()}],
            "scaling": [fit("kdtree", "build_seconds", 1.0), fit("embree", "build_seconds", 0.9),
                        fit("kdtree", "bytes", 1.0), fit("kdtree", "trace_seconds:primary", 0.1)],
            "merged_from": [],
        })
    }

    /// A stress results file: two cases, a structure and Embree; `timed` gives trace seconds.
    fn stress_results(timed: bool) -> Value {
        let case = |name: &str| {
            serde_json::json!({"name": name, "about": "x", "triangles": 10, "scene_hash": "0",
                "rays": 100, "query": "closest", "secondary_rays": 0, "exact_hits": 50,
                "exact_seconds": 0.001})
        };
        let rec = |case: &str, tracer: &str, wrong: u64| {
            serde_json::json!({"case": case, "tracer": tracer, "kernel": null, "skipped": null,
                "panicked": null, "figures": figures(100, wrong, 0.1),
                "bruteforce_mismatches": 0, "first_mismatch": null, "exact_contract": true,
                "build_seconds": 0.001, "trace_seconds": if timed { 0.0001 } else { 0.0 }})
        };
        serde_json::json!({"schema_version": 2, "kind": "stress", "complete": true,
            "machine": {"cpu": "Test CPU", "cores": 2}, "embree": {"version": "4.4.0"},
            "config": {"seed": 1}, "cases": [case("c1"), case("c2")],
            "records": [rec("c1", "kdtree", 0), rec("c2", "kdtree", 0),
                        rec("c1", "embree", 3), rec("c2", "embree", 0)]})
    }

    fn write(dir: &Path, name: &str, v: &Value) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, serde_json::to_string(v).unwrap()).unwrap();
        p
    }

    fn read(p: PathBuf) -> String {
        std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
    }

    #[test]
    fn a_full_results_file_draws_every_plot_image_and_table() {
        let dir = tempfile::tempdir().unwrap();
        let v = full_results();
        let results = write(dir.path(), "r.json", &v);
        let stress = write(dir.path(), "s.json", &stress_results(true));
        // The other run: every time / Embree twice as high, so the current run is at 0.5.
        let mut o = v.clone();
        for r in o["records"].as_array_mut().unwrap() {
            if let Some(x) = r["trace"]["time_ratio_to_embree"].as_f64() {
                r["trace"]["time_ratio_to_embree"] = (2.0 * x).into();
            }
        }
        let other = write(dir.path(), "other.json", &o);
        let out = dir.path().join("out");
        let written = draw_with(&results, Some(&stress), Some(&other), &out).unwrap();
        for f in [
            "time_ratio.svg",
            "time_vs_error.svg",
            "memory.svg",
            "counters.svg",
            "build_scaling.svg",
            "trace_scaling.svg",
            "memory_scaling.svg",
            "compare.svg",
            "stress.svg",
            "heatmaps/a/shaded.png",
            "heatmaps/a/kdtree_nodes.png",
            "heatmaps/a/kdtree_prims.png",
            "heatmaps/a/kdtree_kernel_mt_nodes.png",
            "heatmaps/a/kdtree_kernel_mt_prims.png",
            "heatmaps/a/kdtree_leaves.png",
            "heatmaps/a/nodes_scale.svg",
            "heatmaps/a/prims_scale.svg",
            "summary.md",
        ] {
            assert!(written.contains(&out.join(f)), "{f} not written");
        }
        // One run of ray counts only: no break-even; no grid: no cell heatmaps.
        assert!(!out.join("break_even.svg").exists());
        assert!(!out.join("heatmaps/a/kdtree_cells.png").exists());
        check_report(&out, &written);

        let svg = read(out.join("time_ratio.svg"));
        for needle in [
            "single thread",
            "all threads (2 threads)",
            "embree packets 8",
            "embree:quality=low",
            "embree-robust",
            "kdtree:kernel=mt",
            "Test CPU, 2 cores",
            "Embree 4.4.0 (avx2)",
        ] {
            assert!(svg.contains(needle), "time_ratio.svg lacks {needle:?}");
        }
        let svg = read(out.join("time_vs_error.svg"));
        for needle in [
            "Pareto front",
            "stress suite (2 cases)",
            "wrong answers",
            "ULP",
            ">\n0\n</text>",
        ] {
            assert!(svg.contains(needle), "time_vs_error.svg lacks {needle:?}");
        }
        let svg = read(out.join("build_scaling.svg"));
        assert!(svg.contains("kdtree  N^1.00  (r² 0.99)"), "{svg}");
        assert!(svg.contains("embree  N^0.90"), "{svg}");
        assert!(read(out.join("trace_scaling.svg")).contains("primary rays"));

        // Heatmaps: 4 × 4 upscaled ×64; one scale per counter for both structures (the nodes'
        // maximum is kdtree:kernel=mt's 30), rows top first; misses in the background colour.
        let img = image::open(out.join("heatmaps/a/kdtree_nodes.png"))
            .unwrap()
            .to_rgb8();
        assert_eq!(img.dimensions(), (256, 256));
        assert_eq!(img.get_pixel(255, 255).0, heatmaps::color_of(15, 30));
        assert_eq!(img.get_pixel(0, 0).0, heatmaps::color_of(0, 30));
        let img = image::open(out.join("heatmaps/a/kdtree_kernel_mt_nodes.png"))
            .unwrap()
            .to_rgb8();
        assert_eq!(img.get_pixel(255, 255).0, heatmaps::color_of(30, 30));
        let img = image::open(out.join("heatmaps/a/shaded.png"))
            .unwrap()
            .to_rgb8();
        assert_eq!(img.get_pixel(0, 0).0, heatmaps::MISS);
        assert_eq!(img.get_pixel(0, 255).0, [112, 112, 112]);
        let html = read(out.join("index.html"));
        assert!(html.contains("scale 0 … 30"), "{html}");
        assert!(html.contains("id=\"heatmaps-a\""), "{html}");

        let md = read(out.join("summary.md"));
        for needle in [
            // The all-threads ratio and the noise of ours / Embree's repeats beside the ratio.
            "| a | primary | `kdtree` | 0.0100 | 5.00 | 1.50 | 40.0 | 0.064 | 2.00 | 50 % / 0 % | 1.67 | 0 % / 0 % |",
            "## Embree's modes",
            "| a | primary | embree-robust | 0.00200 | 0.00100 | 90.0 | 0.116 | 0.233 | 0.233 | 1.10 | 10 % |",
            "## Skipped records",
            "| b | `bruteforce` | primary | bruteforce skipped: 100 triangles over its budget of 50 | tris | 100 | 50 |",
            "## Scaling fits",
            "| sphere | `kdtree` | build_seconds | 1.000 | 0.990 |",
            "## Compared with other.json",
            "| a | primary | `kdtree` | 1.000 | 0.500 |",
            "# Stress suite",
        ] {
            assert!(md.contains(needle), "summary.md lacks {needle:?}:\n{md}");
        }
    }

    #[test]
    fn a_schema_1_file_draws_what_it_has() {
        // Version 1: no all-threads timings, no min/max, Embree rows without packets, no
        // heatmaps, images or scaling fits, no budgets.
        let mut v = full_results();
        v["schema_version"] = 1.into();
        for k in [
            "heatmaps",
            "images",
            "scaling",
            "matrix",
            "done_units",
            "suite",
            "shard",
        ] {
            v.as_object_mut().unwrap().remove(k);
        }
        for r in v["records"].as_array_mut().unwrap() {
            r.as_object_mut().unwrap().remove("budget");
            if let Some(t) = r["trace"].as_object_mut() {
                for k in [
                    "all_threads",
                    "min_seconds",
                    "max_seconds",
                    "embree_min_seconds",
                    "embree_max_seconds",
                ] {
                    t.remove(k);
                }
            }
        }
        for e in v["embree_records"].as_array_mut().unwrap() {
            let e = e.as_object_mut().unwrap();
            for k in [
                "packet8",
                "all_threads",
                "min_seconds",
                "max_seconds",
                "build_seconds_all_threads",
            ] {
                e.remove(k);
            }
        }
        let dir = tempfile::tempdir().unwrap();
        let results = write(dir.path(), "v1.json", &v);
        let out = dir.path().join("out");
        let written = draw_with(&results, None, None, &out).unwrap();
        check_report(&out, &written);
        let svg = read(out.join("time_ratio.svg"));
        assert!(svg.contains("single thread"));
        assert!(
            !svg.contains("all threads"),
            "no all-threads panel without the timings"
        );
        assert!(!svg.contains("embree packets 8"));
        assert!(svg.contains("embree-robust"));
        assert!(read(out.join("build_scaling.svg")).contains("no scaling series"));
        assert!(out.join("time_vs_error.svg").is_file());
        assert!(out.join("memory.svg").is_file() && out.join("counters.svg").is_file());
        assert!(!out.join("heatmaps").exists());
        assert!(!out.join("trace_scaling.svg").exists());
        let md = read(out.join("summary.md"));
        assert!(md.contains("| a | primary | `kdtree` | 0.0100 | 5.00 | 1.50 | 40.0 | 0.064 | 2.00 | – | – | – |"), "{md}");
        assert!(!md.contains("## Scaling fits"));
    }

    #[test]
    fn a_stress_file_without_timings_draws_error_figures_per_tracer() {
        let dir = tempfile::tempdir().unwrap();
        let stress = write(dir.path(), "s.json", &stress_results(false));
        let out = dir.path().join("out");
        let written = draw_with(&stress, None, None, &out).unwrap();
        check_report(&out, &written);
        let svg = read(out.join("time_vs_error.svg"));
        assert!(svg.contains("the file has no timings"), "{svg}");
        assert!(svg.contains("error figures per tracer"));
        assert!(out.join("stress.svg").is_file());
        // With timings, the panel has ns per ray on x.
        let stress = write(dir.path(), "t.json", &stress_results(true));
        let out = dir.path().join("out2");
        draw_with(&stress, None, None, &out).unwrap();
        let svg = read(out.join("time_vs_error.svg"));
        assert!(svg.contains("ns per ray, all threads"), "{svg}");
        assert!(!svg.contains("no timings"));
    }
}
