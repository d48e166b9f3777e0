//! `report` end to end on a results file the binary writes (a tiny matrix with heatmaps and the
//! scaling series, about a second): every plot and image it promises, each SVG well-formed XML,
//! each PNG decoding at the expected size, every link of index.html resolving; `--compare`; and a
//! results file of schema version 1 (no all-threads timings, heatmaps or scaling fits).

use crate::common;
use common::bench_ok as bench;

use serde_json::Value;
use std::path::{Path, PathBuf};

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The tiny matrix: two scenes with 16 × 16 heatmaps, two structures, two ray kinds, and the
/// scaling series up to 4096 triangles.
fn run_tiny(out: &Path) -> Value {
    bench(&[
        "run",
        "--scene",
        "sphere:tris=500",
        "bunny_lowres",
        "--accel",
        "kdtree",
        "grid",
        "--rays",
        "primary",
        "shadow",
        "--count",
        "64",
        "--repeats",
        "1",
        "--heatmap-size",
        "16",
        "--scaling",
        "--scaling-max",
        "4096",
        "--out",
        out.to_str().unwrap(),
    ]);
    json(out)
}

fn report(results: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec![
        "report",
        "--results",
        results.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    bench(&args);
}

/// Every file under `dir`, recursively.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(files(&p));
        } else {
            out.push(p);
        }
    }
    out.sort();
    out
}

/// Check a report folder: every SVG parses as XML with an `<svg>` root, every PNG decodes at
/// `png_side` pixels a side, every SVG and PNG is shown in index.html, and every `src`/`href` of
/// index.html names a file of the folder (or an `id` of the page). Returns the files' relative
/// paths.
fn check_folder(out: &Path, png_side: u32) -> Vec<String> {
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    let mut rels = Vec::new();
    for p in files(out) {
        let rel = p.strip_prefix(out).unwrap().to_str().unwrap().to_string();
        match p.extension().and_then(|e| e.to_str()) {
            Some("svg") => {
                let text = std::fs::read_to_string(&p).unwrap();
                let doc = roxmltree::Document::parse(&text)
                    .unwrap_or_else(|e| panic!("{rel} is not well-formed XML: {e}"));
                assert_eq!(doc.root_element().tag_name().name(), "svg", "{rel}");
                assert!(html.contains(&format!("src=\"{rel}\"")), "{rel} not shown");
            }
            Some("png") => {
                let img = image::open(&p).unwrap_or_else(|e| panic!("{rel}: {e}"));
                assert_eq!((img.width(), img.height()), (png_side, png_side), "{rel}");
                assert!(html.contains(&format!("src=\"{rel}\"")), "{rel} not shown");
            }
            _ => {}
        }
        rels.push(rel);
    }
    for attr in ["src=\"", "href=\""] {
        for part in html.split(attr).skip(1) {
            let target = &part[..part.find('"').unwrap()];
            match target.strip_prefix('#') {
                Some(id) => assert!(html.contains(&format!("id=\"{id}\"")), "#{id}"),
                None => assert!(out.join(target).is_file(), "{target} does not exist"),
            }
        }
    }
    rels
}

#[test]
fn report_draws_every_plot_and_image_of_a_run() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r.json");
    let v = run_tiny(&p);
    assert_eq!(
        v["heatmaps"].as_array().unwrap().len(),
        4,
        "2 scenes × 2 structures"
    );
    assert!(!v["scaling"].as_array().unwrap().is_empty());
    let out = dir.path().join("report");
    report(&p, &out, &[]);
    // 16 × 16 heatmaps are upscaled ×16.
    let rels = check_folder(&out, 256);
    let mut want: Vec<String> = [
        "index.html",
        "summary.md",
        "time_ratio.svg",
        "time_vs_error.svg",
        "memory.svg",
        "counters.svg",
        "build_scaling.svg",
        "trace_scaling.svg",
        "memory_scaling.svg",
    ]
    .map(String::from)
    .to_vec();
    for scene in ["sphere_tris_500", "bunny_lowres"] {
        want.push(format!("heatmaps/{scene}/shaded.png"));
        for counter in ["nodes", "prims", "cells"] {
            want.push(format!("heatmaps/{scene}/{counter}_scale.svg"));
            for spec in ["kdtree", "grid"] {
                want.push(format!("heatmaps/{scene}/{spec}_{counter}.png"));
            }
        }
    }
    for w in &want {
        assert!(rels.contains(w), "{w} not written; wrote {rels:?}");
    }
    assert!(
        !rels.iter().any(|r| r == "break_even.svg"),
        "one count only"
    );
    assert!(!rels.iter().any(|r| r == "compare.svg"), "no --compare");

    let read = |f: &str| std::fs::read_to_string(out.join(f)).unwrap();
    let svg = read("time_ratio.svg");
    for needle in [
        "all threads",
        "embree-robust",
        "embree:quality=low",
        "embree packets 8",
    ] {
        assert!(svg.contains(needle), "time_ratio.svg lacks {needle:?}");
    }
    let svg = read("build_scaling.svg");
    for needle in [
        "series sphere",
        "series stadium",
        "kdtree  N^",
        "embree-robust  N^",
    ] {
        assert!(svg.contains(needle), "build_scaling.svg lacks {needle:?}");
    }
    assert!(read("time_vs_error.svg").contains("Pareto front"));
    let md = read("summary.md");
    for needle in [
        "| all-threads time / Embree | noise |",
        "## Embree's modes",
        "## Scaling fits",
        "| sphere | `kdtree` | build_seconds |",
    ] {
        assert!(md.contains(needle), "summary.md lacks {needle:?}");
    }
    let html = read("index.html");
    assert!(html.contains("id=\"heatmaps-bunny_lowres\""));
    assert!(html.contains("<code>kdtree</code>"));
}

#[test]
fn compare_and_an_old_schema_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r.json");
    let v = run_tiny(&p);

    // The other run: the same file with every time / Embree doubled, so current / other = 0.5.
    let mut o = v.clone();
    for r in o["records"].as_array_mut().unwrap() {
        if let Some(x) = r["trace"]["time_ratio_to_embree"].as_f64() {
            r["trace"]["time_ratio_to_embree"] = (2.0 * x).into();
        }
    }
    let other = dir.path().join("old_run.json");
    std::fs::write(&other, serde_json::to_string(&o).unwrap()).unwrap();
    let out = dir.path().join("cmp");
    report(&p, &out, &["--compare", other.to_str().unwrap()]);
    let rels = check_folder(&out, 256);
    assert!(rels.iter().any(|r| r == "compare.svg"), "{rels:?}");
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("## Compared with old_run.json"), "{md}");
    let rows: Vec<&str> = md
        .lines()
        .skip_while(|l| !l.starts_with("## Compared with"))
        .filter(|l| l.starts_with("| bunny_lowres | primary | `kdtree` |"))
        .collect();
    assert_eq!(rows.len(), 1, "{md}");
    // trace s unchanged, time / Embree halved.
    assert!(rows[0].contains("| 1.000 | 0.500 |"), "{}", rows[0]);

    // Schema 1: what `run` wrote before all-threads timings, Embree's modes beyond fast and
    // robust, budgets, heatmaps and scaling fits.
    let mut old = v.clone();
    old["schema_version"] = 1.into();
    let m = old.as_object_mut().unwrap();
    for k in [
        "heatmaps",
        "images",
        "scaling",
        "matrix",
        "done_units",
        "suite",
        "shard",
        "merged_from",
    ] {
        m.remove(k);
    }
    for r in old["records"].as_array_mut().unwrap() {
        let r = r.as_object_mut().unwrap();
        r.remove("unit");
        r.remove("budget");
        if let Some(t) = r.get_mut("trace").and_then(|t| t.as_object_mut()) {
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
    let e = old["embree_records"].as_array_mut().unwrap();
    e.retain(|e| e["mode"] == "embree" || e["mode"] == "embree-robust");
    for e in e.iter_mut() {
        let e = e.as_object_mut().unwrap();
        for k in [
            "unit",
            "triangles",
            "quality",
            "robust",
            "build_seconds_all_threads",
            "build_threads",
            "min_seconds",
            "max_seconds",
            "packet8",
            "all_threads",
            "threads",
            "agreement",
        ] {
            e.remove(k);
        }
    }
    let p1 = dir.path().join("v1.json");
    std::fs::write(&p1, serde_json::to_string(&old).unwrap()).unwrap();
    let out = dir.path().join("v1");
    report(&p1, &out, &[]);
    let rels = check_folder(&out, 256);
    for f in [
        "time_ratio.svg",
        "time_vs_error.svg",
        "memory.svg",
        "counters.svg",
        "build_scaling.svg",
    ] {
        assert!(
            rels.iter().any(|r| r == f),
            "{f} not drawn from a v1 file: {rels:?}"
        );
    }
    assert!(!rels.iter().any(|r| r.starts_with("heatmaps/")), "{rels:?}");
    assert!(!rels.iter().any(|r| r == "trace_scaling.svg"), "{rels:?}");
    let svg = std::fs::read_to_string(out.join("time_ratio.svg")).unwrap();
    assert!(!svg.contains("all threads") && !svg.contains("embree packets 8"));
    let svg = std::fs::read_to_string(out.join("build_scaling.svg")).unwrap();
    assert!(svg.contains("no scaling series"), "build times as points");
}
