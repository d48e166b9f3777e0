//! `memory.svg`: bytes per triangle of every structure and of Embree's modes, per scene.

use super::bars::{self, BarChart, BarPanel, BarSeries};
use super::data::{array, embree_modes, pos, scenes, triangles};
use super::style::Palette;
use anyhow::Result;
use serde_json::Value;
use std::path::Path;

/// Bytes per triangle of `spec` (ours) on `scene`: `build.bytes / scene.triangles` of its first
/// record with a build (also a record over a budget, which keeps its build).
pub fn ours_bytes_per_tri(v: &Value, scene: &str, spec: &str) -> Option<f64> {
    array(&v["records"])
        .filter(|r| {
            r["scene"]["name"].as_str() == Some(scene) && r["accel"]["spec"].as_str() == Some(spec)
        })
        .find_map(|r| Some(pos(&r["build"]["bytes"])? / pos(&r["scene"]["triangles"])?))
}

/// Bytes per triangle of Embree mode `mode` on `scene` (its first row; the memory monitor's
/// figure varies by an allocator block between identical builds).
pub fn embree_bytes_per_tri(v: &Value, scene: &str, mode: &str) -> Option<f64> {
    let tris = triangles(v, scene)?;
    array(&v["embree_records"])
        .filter(|e| e["scene"].as_str() == Some(scene) && e["mode"].as_str() == Some(mode))
        .find_map(|e| Some(pos(&e["build"]["bytes"])? / tris))
}

/// Draw `memory.svg`; `false` when no structure has a byte count.
pub fn draw(v: &Value, palette: &Palette, caption: &str, path: &Path) -> Result<bool> {
    let scenes = scenes(v);
    let mut specs: Vec<String> = Vec::new();
    for r in array(&v["records"]) {
        if let Some(s) = r["accel"]["spec"].as_str() {
            if !specs.iter().any(|x| x == s) {
                specs.push(s.to_string());
            }
        }
    }
    palette.order(&mut specs);
    let mut modes = embree_modes(v);
    palette.order(&mut modes);
    let mut series: Vec<BarSeries> = specs
        .iter()
        .map(|s| {
            BarSeries::new(
                s.clone(),
                scenes
                    .iter()
                    .map(|sc| ours_bytes_per_tri(v, sc, s))
                    .collect(),
            )
        })
        .collect();
    series.extend(modes.iter().map(|m| {
        BarSeries::new(
            m.clone(),
            scenes
                .iter()
                .map(|sc| embree_bytes_per_tri(v, sc, m))
                .collect(),
        )
    }));
    let chart = BarChart {
        title: "Memory: structure bytes per scene triangle".into(),
        subtitle: caption.to_string(),
        groups: scenes,
        x_desc: "scene".into(),
        panels: vec![BarPanel {
            title: "ours (build.bytes) against Embree's modes (memory monitor, one-thread device)"
                .into(),
            y_desc: "bytes per triangle (log)".into(),
            series,
            reference: None,
        }],
        palette,
        note: Some(
            "Ours: bytes of the structure's own arrays after the build, not counting the scene (a lazily built structure: before any ray). Embree: bytes its memory monitor counted for the build."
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
