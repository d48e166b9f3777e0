//! `report --compare OTHER.json`: ratios between two runs, current over other, for every record key
//! (scene, ray kind, count, structure spec) present in both; a table in summary.md and
//! `compare.svg` (time / Embree now over then, per structure).

use super::bars::{self, BarChart, BarPanel, BarSeries};
use super::data::{array, num, rays_label};
use super::style::{geomean, Palette};
use super::throughput::Groups;
use anyhow::Result;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::Path;

/// The figures compared, with their column headers.
pub const FIGURES: [&str; 9] = [
    "trace s",
    "time / Embree",
    "all-threads time / Embree",
    "build s",
    "bytes",
    "nodes",
    "leaves",
    "prims",
    "cells",
];

/// One record key present in both runs, with current / other per figure.
#[derive(Clone, Debug)]
pub struct Compared {
    /// Scene name.
    pub scene: String,
    /// Ray kind.
    pub kind: String,
    /// Rays in the set.
    pub count: Option<u64>,
    /// Structure spec.
    pub spec: String,
    /// current / other of each of [`FIGURES`] (`None` where either lacks it, or both are 0).
    pub ratios: [Option<f64>; 9],
}

/// The figures of one record, in [`FIGURES`] order.
fn figures(r: &Value) -> [Option<f64>; 9] {
    let t = &r["trace"];
    let c = &r["counters"];
    [
        num(&t["median_seconds"]),
        num(&t["time_ratio_to_embree"]),
        num(&t["all_threads"]["time_ratio_to_embree"]),
        num(&r["build"]["seconds"]),
        num(&r["build"]["bytes"]),
        num(&c["nodes"]["mean"]),
        num(&c["leaves"]["mean"]),
        num(&c["prims"]["mean"]),
        num(&c["cells"]["mean"]),
    ]
}

/// The key of a record: (scene, ray kind, count, spec).
fn key(r: &Value) -> Option<(String, String, Option<u64>, String)> {
    Some((
        r["scene"]["name"].as_str()?.to_string(),
        r["rays"]["kind"].as_str()?.to_string(),
        r["rays"]["count"].as_u64(),
        r["accel"]["spec"].as_str()?.to_string(),
    ))
}

/// current / other: `None` unless both are finite; 0 / 0 is `None` (nothing to compare).
fn ratio(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    let (a, b) = (a?, b?);
    if b > 0.0 {
        Some(a / b)
    } else {
        None
    }
}

/// Every record key measured in both files (not skipped in either), in the current file's order.
pub fn compare(cur: &Value, other: &Value) -> Vec<Compared> {
    let measured = |r: &&Value| r["skipped"].is_null();
    let theirs: Vec<(_, &Value)> = array(&other["records"])
        .filter(measured)
        .filter_map(|r| Some((key(r)?, r)))
        .collect();
    array(&cur["records"])
        .filter(measured)
        .filter_map(|r| {
            let k = key(r)?;
            let (_, o) = theirs.iter().find(|(ok, _)| *ok == k)?;
            let (a, b) = (figures(r), figures(o));
            let mut ratios = [None; 9];
            for i in 0..9 {
                ratios[i] = ratio(a[i], b[i]);
            }
            Some(Compared {
                scene: k.0,
                kind: k.1,
                count: k.2,
                spec: k.3,
                ratios,
            })
        })
        .collect()
}

/// The `## Compared with OTHER` section of summary.md.
pub fn table(name: &str, other: &Value, rows: &[Compared]) -> String {
    let mut s = String::new();
    let m = &other["machine"];
    let _ = writeln!(s, "\n## Compared with {name}\n");
    let _ = writeln!(
        s,
        "Current run over `{name}` (run on {} ({} cores), git {}, {}), for every record key (scene, ray kind, count, structure) measured in both: below 1 the current run is faster, smaller or does less work. Drawn in `compare.svg` (time / Embree).\n",
        m["cpu"].as_str().unwrap_or("?"),
        m["cores"],
        m["git_revision"].as_str().unwrap_or("?"),
        m["date"].as_str().unwrap_or("?"),
    );
    if rows.is_empty() {
        let _ = writeln!(s, "No record key is measured in both files.");
        return s;
    }
    let several = {
        let mut c: Vec<Option<u64>> = rows.iter().map(|r| r.count).collect();
        c.sort_unstable();
        c.dedup();
        c.len() > 1
    };
    let _ = writeln!(s, "| scene | rays | structure | {} |", FIGURES.join(" | "));
    let _ = writeln!(s, "|---|---|---|{}", "---:|".repeat(FIGURES.len()));
    for r in rows {
        let cells: Vec<String> = r
            .ratios
            .iter()
            .map(|x| x.map_or("–".into(), |x| format!("{x:.3}")))
            .collect();
        let _ = writeln!(
            s,
            "| {} | {} | `{}` | {} |",
            r.scene,
            rays_label(&r.kind, r.count, several),
            r.spec,
            cells.join(" | ")
        );
    }
    if let Some(g) = geomean(rows.iter().filter_map(|r| r.ratios[1])) {
        let _ = writeln!(
            s,
            "\nGeometric mean of time / Embree, current over other, over {} records: {g:.3}.",
            rows.iter().filter(|r| r.ratios[1].is_some()).count()
        );
    }
    s
}

/// Draw `compare.svg`: per scene (or scene × ray kind) and structure, the ratio of time / Embree
/// current over other, log scale, 1 = unchanged; `false` with nothing to draw.
pub fn draw(
    rows: &[Compared],
    name: &str,
    palette: &Palette,
    caption: &str,
    path: &Path,
) -> Result<bool> {
    let keys: Vec<(String, String, Option<u64>)> = rows
        .iter()
        .filter(|r| r.ratios[1].is_some())
        .map(|r| (r.scene.clone(), r.kind.clone(), r.count))
        .collect();
    if keys.is_empty() {
        return Ok(false);
    }
    let groups = Groups::of(&keys);
    let mut specs: Vec<String> = Vec::new();
    for r in rows {
        if !specs.contains(&r.spec) {
            specs.push(r.spec.clone());
        }
    }
    palette.order(&mut specs);
    let panel = |i: usize, title: String| BarPanel {
        title,
        y_desc: "current / other (log; below 1: faster than before)".into(),
        series: specs
            .iter()
            .map(|spec| {
                BarSeries::new(
                    spec.clone(),
                    (0..groups.labels.len())
                        .map(|g| {
                            geomean(
                                rows.iter()
                                    .filter(|r| {
                                        &r.spec == spec
                                            && groups.holds(g, &r.scene, &r.kind, r.count)
                                    })
                                    .filter_map(|r| r.ratios[i]),
                            )
                        })
                        .collect(),
                )
            })
            .collect(),
        reference: Some((1.0, "1 = unchanged".into())),
    };
    let over = if groups.geomean {
        ", geometric mean over ray kinds"
    } else {
        ""
    };
    let mut panels = vec![panel(
        1,
        format!("single thread: (time / Embree) now over (time / Embree) in {name}{over}"),
    )];
    if rows.iter().any(|r| r.ratios[2].is_some()) {
        panels.push(panel(
            2,
            format!("all threads: (time / Embree) now over (time / Embree) in {name}{over}"),
        ));
    }
    let chart = BarChart {
        title: format!("Compared with {name}: trace time relative to Embree, current over other"),
        subtitle: caption.to_string(),
        groups: groups.labels.clone(),
        x_desc: groups.x_desc(),
        panels,
        palette,
        note: Some(
            "Each run's time / Embree is measured against Embree in the same run, so machine speed largely cancels; the table in summary.md has every figure."
                .into(),
        ),
        shared_y: true,
        whisker_label: None,
    };
    if !bars::has_bars(&chart.panels) {
        return Ok(false);
    }
    bars::draw(&chart, path)?;
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(spec: &str, ratio: f64, nodes: f64) -> Value {
        serde_json::json!({"scene": {"name": "s"}, "rays": {"kind": "primary", "count": 64},
            "accel": {"spec": spec}, "skipped": null,
            "build": {"seconds": 1.0, "bytes": 100},
            "trace": {"median_seconds": ratio, "time_ratio_to_embree": ratio},
            "counters": {"nodes": {"mean": nodes}, "cells": {"mean": 0.0}}})
    }

    #[test]
    fn ratios_of_keys_in_both_runs() {
        let cur = serde_json::json!({"records": [rec("kdtree", 2.0, 10.0), rec("grid", 1.0, 0.0)]});
        let other =
            serde_json::json!({"records": [rec("kdtree", 4.0, 5.0), rec("octree", 1.0, 1.0)]});
        let c = compare(&cur, &other);
        assert_eq!(c.len(), 1, "only kdtree is in both");
        assert_eq!(c[0].spec, "kdtree");
        assert_eq!(c[0].ratios[0], Some(0.5));
        assert_eq!(c[0].ratios[1], Some(0.5));
        assert_eq!(c[0].ratios[2], None, "no all-threads timing");
        assert_eq!(c[0].ratios[4], Some(1.0));
        assert_eq!(c[0].ratios[5], Some(2.0));
        assert_eq!(c[0].ratios[8], None, "0 / 0 cells");
        let t = table("old.json", &other, &c);
        assert!(t.contains("## Compared with old.json"), "{t}");
        assert!(
            t.contains("| s | primary | `kdtree` | 0.500 | 0.500 | – | 1.000 | 1.000 | 2.000 |"),
            "{t}"
        );
    }
}
