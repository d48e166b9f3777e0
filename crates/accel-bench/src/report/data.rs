//! Reading a results file for the report. The file is read as JSON values rather than through
//! [`crate::run::schema`], so that files of older schemas (version 1: no all-threads timings, no
//! min/max, no heatmaps or scaling fits) draw whatever they have; a missing figure is `None` and
//! its cell or bar is left out.

use accel_core::exact::ErrorFigures;
use serde_json::Value;

/// A positive, finite number at `v` (a time, a count, a ratio), else `None`.
pub fn pos(v: &Value) -> Option<f64> {
    v.as_f64().filter(|x| x.is_finite() && *x > 0.0)
}

/// A finite number at `v` (zero allowed), else `None`.
pub fn num(v: &Value) -> Option<f64> {
    v.as_f64().filter(|x| x.is_finite())
}

/// The elements of the array at `v` (none when it is not an array).
pub fn array(v: &Value) -> impl Iterator<Item = &Value> {
    v.as_array().into_iter().flatten()
}

/// `(max − min) / median` of the timed repeats in `t` (an object with `median_seconds`,
/// `min_seconds`, `max_seconds`, or their `prefix`ed names).
pub fn spread(t: &Value, prefix: &str) -> Option<f64> {
    let med = pos(&t[format!("{prefix}median_seconds")])?;
    let lo = num(&t[format!("{prefix}min_seconds")])?;
    let hi = num(&t[format!("{prefix}max_seconds")])?;
    Some((hi - lo) / med)
}

/// The error figures of a results file's `errors` object; a figure the file does not have (an
/// older schema) reads as 0.
pub fn error_figures(e: &Value) -> ErrorFigures {
    let mut all = serde_json::to_value(ErrorFigures::default()).unwrap_or_default();
    if let (Some(all), Some(given)) = (all.as_object_mut(), e.as_object()) {
        for (k, v) in given {
            if v.is_number() && all.contains_key(k) {
                all.insert(k.clone(), v.clone());
            }
        }
    }
    serde_json::from_value(all).unwrap_or_default()
}

/// Whether the records of a results file have more than one ray count.
pub fn several_counts(v: &Value) -> bool {
    let mut counts: Vec<u64> = array(&v["records"])
        .filter_map(|r| r["rays"]["count"].as_u64())
        .collect();
    counts.sort_unstable();
    counts.dedup();
    counts.len() > 1
}

/// A ray set's label: its kind, and its count when the file has several (`diffuse ×1000`).
pub fn rays_label(kind: &str, count: Option<u64>, several: bool) -> String {
    match count {
        Some(n) if several => format!("{kind} ×{n}"),
        _ => kind.to_string(),
    }
}

/// The scenes of a results file in order of first appearance (records, then Embree's rows).
pub fn scenes(v: &Value) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let names = array(&v["records"])
        .filter_map(|r| r["scene"]["name"].as_str())
        .chain(array(&v["embree_records"]).filter_map(|e| e["scene"].as_str()));
    for s in names {
        if !out.iter().any(|o| o == s) {
            out.push(s.to_string());
        }
    }
    out
}

/// Triangles of each scene (from the records' `scene.triangles` or Embree's `triangles`).
pub fn triangles(v: &Value, scene: &str) -> Option<f64> {
    array(&v["records"])
        .filter(|r| r["scene"]["name"].as_str() == Some(scene))
        .find_map(|r| pos(&r["scene"]["triangles"]))
        .or_else(|| {
            array(&v["embree_records"])
                .filter(|e| e["scene"].as_str() == Some(scene))
                .find_map(|e| pos(&e["triangles"]))
        })
}

/// The Embree row of `mode` for a scene and ray set.
pub fn embree_row<'a>(
    v: &'a Value,
    scene: &str,
    kind: &str,
    count: Option<u64>,
    mode: &str,
) -> Option<&'a Value> {
    array(&v["embree_records"]).find(|e| {
        e["scene"].as_str() == Some(scene)
            && e["rays"].as_str() == Some(kind)
            && (count.is_none() || e["count"].as_u64() == count)
            && e["mode"].as_str() == Some(mode)
    })
}

/// The Embree modes of a file in order of first appearance.
pub fn embree_modes(v: &Value) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for m in array(&v["embree_records"]).filter_map(|e| e["mode"].as_str()) {
        if !out.iter().any(|o| o == m) {
            out.push(m.to_string());
        }
    }
    out
}

/// One measured record, as read back from the file.
pub struct Row {
    /// Scene name.
    pub scene: String,
    /// Ray kind, with the count when the file holds several counts (labels and tables).
    pub rays: String,
    /// Ray kind.
    pub kind: String,
    /// Rays in the ray set.
    pub count: Option<u64>,
    /// Build plus trace seconds (`total_seconds_cold`), when the file has it.
    pub total_cold: Option<f64>,
    /// Structure spec as given (the palette's key).
    pub spec: String,
    /// The spec as tables and legends show it (marked `(inexact)` without the exact contract).
    pub label: String,
    /// Single-thread trace time over Embree's (same rays, interleaved).
    pub time_ratio: f64,
    /// The same with every thread (`trace.all_threads`, schema 2).
    pub all_ratio: Option<f64>,
    /// Threads of the all-threads timing.
    pub all_threads: Option<u64>,
    /// Spread `(max − min) / median` of our single-thread repeats and of Embree's.
    pub noise: (Option<f64>, Option<f64>),
    /// The same for the all-threads repeats.
    pub noise_all: (Option<f64>, Option<f64>),
    /// Million rays per second (single thread).
    pub mrays: f64,
    /// Build seconds.
    pub build_s: f64,
    /// Structure bytes per scene triangle.
    pub bytes_per_tri: Option<f64>,
    /// Fraction agree+tie against the worst Embree mode.
    pub agree_tie: f64,
    /// Build seconds over Embree's (fast mode, same run) build seconds on the same scene.
    pub build_ratio: f64,
    /// References per triangle.
    pub refs_per_tri: f64,
    /// Mean per-ray counters: cells stepped, inner nodes, leaves, primitive tests.
    pub counters: [f64; 4],
}

/// Agree+tie over all rays of one comparison (`None` without verdicts).
pub fn agree_fraction(c: &Value) -> Option<f64> {
    let v = &c["verdicts"];
    let get = |k: &str| v[k].as_f64().unwrap_or(0.0);
    let n = get("agree") + get("tie") + get("t_mismatch") + get("false_miss") + get("false_hit");
    (n > 0.0).then(|| (get("agree") + get("tie")) / n)
}

/// The timed records (not skipped, with a trace) of a results file, in file order.
pub fn rows(v: &Value) -> Vec<Row> {
    let multi = several_counts(v);
    let embree_build = |scene: &str| -> f64 {
        array(&v["embree_records"])
            .find(|e| e["scene"].as_str() == Some(scene) && e["mode"].as_str() == Some("embree"))
            .and_then(|e| e["build"]["seconds"].as_f64())
            .unwrap_or(f64::NAN)
    };
    let mut out = Vec::new();
    for r in array(&v["records"]) {
        if !r["skipped"].is_null() || r["trace"].is_null() {
            continue;
        }
        let worst = array(&r["agreement"])
            .filter_map(agree_fraction)
            .fold(1.0, f64::min);
        let kind = r["rays"]["kind"].as_str().unwrap_or("?").to_string();
        let count = r["rays"]["count"].as_u64();
        let t = &r["trace"];
        let at = &t["all_threads"];
        let spec = r["accel"]["spec"].as_str().unwrap_or("?").to_string();
        let scene = r["scene"]["name"].as_str().unwrap_or("?").to_string();
        let tris = pos(&r["scene"]["triangles"]);
        out.push(Row {
            rays: rays_label(&kind, count, multi),
            kind,
            count,
            total_cold: r["total_seconds_cold"].as_f64(),
            // A structure without the exact contract (`kdtree:exact=false`) is marked in every
            // table and legend, so its errors are read as the measured price of exactness.
            // A peer (third-party crate) is compared by tolerance, never bit for bit: marked too.
            label: if crate::specs::is_peer(r["accel"]["name"].as_str().unwrap_or("")) {
                format!("{spec} (peer, tolerance)")
            } else if r["accel"]["exact_contract"].as_bool() == Some(false) {
                format!("{spec} (inexact)")
            } else {
                spec.clone()
            },
            spec,
            time_ratio: t["time_ratio_to_embree"].as_f64().unwrap_or(f64::NAN),
            all_ratio: pos(&at["time_ratio_to_embree"]),
            all_threads: at["threads"].as_u64(),
            noise: (spread(t, ""), spread(t, "embree_")),
            noise_all: (spread(&at["ours"], ""), spread(&at["embree"], "")),
            mrays: t["mrays_per_s"].as_f64().unwrap_or(f64::NAN),
            build_s: r["build"]["seconds"].as_f64().unwrap_or(f64::NAN),
            bytes_per_tri: pos(&r["build"]["bytes"]).zip(tris).map(|(b, n)| b / n),
            agree_tie: worst,
            build_ratio: r["build"]["seconds"].as_f64().unwrap_or(f64::NAN) / embree_build(&scene),
            refs_per_tri: r["build"]["references"].as_f64().unwrap_or(f64::NAN)
                / tris.unwrap_or(f64::NAN),
            counters: ["cells", "nodes", "leaves", "prims"]
                .map(|k| r["counters"][k]["mean"].as_f64().unwrap_or(f64::NAN)),
            scene,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_read_schema_1_and_2() {
        let v = serde_json::json!({"records": [
            {"scene": {"name": "s", "triangles": 10}, "rays": {"kind": "primary", "count": 8},
             "accel": {"spec": "kdtree", "exact_contract": true}, "skipped": null,
             "build": {"seconds": 0.5, "bytes": 200, "references": 20},
             "trace": {"median_seconds": 2.0, "mrays_per_s": 1.0, "time_ratio_to_embree": 4.0}},
            {"scene": {"name": "s", "triangles": 10}, "rays": {"kind": "primary", "count": 8},
             "accel": {"spec": "grid", "exact_contract": true}, "skipped": null,
             "build": {"seconds": 0.5, "bytes": 200, "references": 20},
             "trace": {"median_seconds": 2.0, "min_seconds": 1.0, "max_seconds": 3.0,
                       "embree_median_seconds": 0.5, "embree_min_seconds": 0.5,
                       "embree_max_seconds": 0.75, "mrays_per_s": 1.0,
                       "time_ratio_to_embree": 4.0,
                       "all_threads": {"threads": 2, "time_ratio_to_embree": 3.0,
                         "ours": {"median_seconds": 1.0, "min_seconds": 1.0, "max_seconds": 1.5},
                         "embree": {"median_seconds": 0.25, "min_seconds": 0.25, "max_seconds": 0.25}}}},
            {"scene": {"name": "s"}, "rays": {"kind": "primary"}, "accel": {"spec": "quadtree"},
             "skipped": "not a 2-D scene", "trace": null},
        ]});
        let r = rows(&v);
        assert_eq!(r.len(), 2, "skipped records are not rows");
        assert_eq!(r[0].all_ratio, None);
        assert_eq!(r[0].noise, (None, None));
        assert_eq!(r[0].bytes_per_tri, Some(20.0));
        assert_eq!(r[1].all_ratio, Some(3.0));
        assert_eq!(r[1].all_threads, Some(2));
        assert_eq!(r[1].noise, (Some(1.0), Some(0.5)));
        assert_eq!(r[1].noise_all, (Some(0.5), Some(0.0)));
    }
}
