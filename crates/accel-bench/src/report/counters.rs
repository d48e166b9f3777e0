//! `counters.svg`: traversal counters per ray (inner nodes, leaves, primitive tests, grid cells),
//! mean as the bar and p99 as a whisker, per scene and structure, for one ray kind.

use super::bars::{self, BarChart, BarPanel, BarSeries};
use super::data::{array, num};
use super::style::Palette;
use anyhow::Result;
use serde_json::Value;
use std::path::Path;

/// The counters, with their captions.
pub const COUNTERS: [(&str, &str); 4] = [
    ("nodes", "inner nodes visited per ray"),
    ("leaves", "leaves visited per ray"),
    ("prims", "ray/triangle tests per ray"),
    ("cells", "grid cells stepped per ray"),
];

/// The ray set the plot shows: primary rays when the file has them (else the first kind), at the
/// largest count of that kind.
pub fn chosen_rays(v: &Value) -> Option<(String, Option<u64>)> {
    let timed: Vec<&Value> = array(&v["records"])
        .filter(|r| r["skipped"].is_null() && r["counters"].is_object())
        .collect();
    let kind = timed
        .iter()
        .find(|r| r["rays"]["kind"] == "primary")
        .or(timed.first())?["rays"]["kind"]
        .as_str()?
        .to_string();
    let count = timed
        .iter()
        .filter(|r| r["rays"]["kind"].as_str() == Some(kind.as_str()))
        .filter_map(|r| r["rays"]["count"].as_u64())
        .max();
    Some((kind, count))
}

/// Draw `counters.svg`; `false` when the file has no counters.
pub fn draw(v: &Value, palette: &Palette, caption: &str, path: &Path) -> Result<bool> {
    let Some((kind, count)) = chosen_rays(v) else {
        return Ok(false);
    };
    let recs: Vec<&Value> = array(&v["records"])
        .filter(|r| {
            r["skipped"].is_null()
                && r["counters"].is_object()
                && r["rays"]["kind"].as_str() == Some(kind.as_str())
                && (count.is_none() || r["rays"]["count"].as_u64() == count)
        })
        .collect();
    let mut scenes: Vec<String> = Vec::new();
    let mut specs: Vec<String> = Vec::new();
    for r in &recs {
        let (s, a) = (
            r["scene"]["name"].as_str().unwrap_or("?"),
            r["accel"]["spec"].as_str().unwrap_or("?"),
        );
        if !scenes.iter().any(|x| x == s) {
            scenes.push(s.to_string());
        }
        if !specs.iter().any(|x| x == a) {
            specs.push(a.to_string());
        }
    }
    palette.order(&mut specs);
    let find = |scene: &str, spec: &str| {
        recs.iter().find(|r| {
            r["scene"]["name"].as_str() == Some(scene) && r["accel"]["spec"].as_str() == Some(spec)
        })
    };
    let panels: Vec<BarPanel> = COUNTERS
        .iter()
        .map(|(c, what)| BarPanel {
            title: what.to_string(),
            y_desc: format!("{c} per ray (log)"),
            series: specs
                .iter()
                .map(|spec| {
                    let stat = |k: &str| -> Vec<Option<f64>> {
                        scenes
                            .iter()
                            .map(|sc| find(sc, spec).and_then(|r| num(&r["counters"][c][k])))
                            .collect()
                    };
                    BarSeries {
                        key: spec.clone(),
                        values: stat("mean"),
                        whiskers: stat("p99"),
                    }
                })
                .collect(),
            reference: None,
        })
        .collect();
    let chart = BarChart {
        title: format!(
            "Traversal work per ray: {kind} rays{}",
            count.map_or(String::new(), |n| format!(", {n} per set"))
        ),
        subtitle: caption.to_string(),
        groups: scenes,
        x_desc: "scene".into(),
        panels,
        palette,
        note: Some(
            "Counted in a separate pass after the timed ones. No bar: the structure never does that step (brute force visits no node, a grid no tree node, a tree no grid cell); a panel with no bar at all is left out."
                .into(),
        ),
        shared_y: false,
        whisker_label: Some("99th percentile per ray".into()),
    };
    if !bars::has_bars(&chart.panels) {
        return Ok(false);
    }
    bars::draw(&chart, path)?;
    Ok(true)
}
