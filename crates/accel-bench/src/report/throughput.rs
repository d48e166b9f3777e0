//! `time_ratio.svg`: trace time relative to Embree, single-threaded and with every thread, for our
//! structures and for Embree's own other modes (robust, other build qualities, 8-wide packets).

use super::bars::{self, BarChart, BarPanel, BarSeries};
use super::data::{array, embree_modes, pos, Row};
use super::style::{geomean, Palette, EMBREE_PACKETS};
use anyhow::Result;
use serde_json::Value;
use std::path::Path;

/// The ray sets of a group: (ray kind, count).
pub type RaySets = Vec<(String, Option<u64>)>;

/// The x groups of a throughput-style chart: scene × ray kind when there are few, else one group
/// per scene (× count when a file has several) whose bar is the geometric mean over ray kinds.
pub struct Groups {
    /// Labels.
    pub labels: Vec<String>,
    /// Per group: the scene and the ray sets (kind, count) it covers.
    pub sets: Vec<(String, RaySets)>,
    /// Whether the bars are geometric means over ray kinds.
    pub geomean: bool,
    /// The one ray kind of every group, when there is only one (left out of the labels).
    pub only_kind: Option<String>,
}

impl Groups {
    /// Groups of the given rows (scene, kind, count) in order of appearance.
    pub fn of(rows: &[(String, String, Option<u64>)]) -> Groups {
        let mut scenes: Vec<&str> = Vec::new();
        let mut kinds: Vec<&str> = Vec::new();
        let mut counts: Vec<Option<u64>> = Vec::new();
        for (s, k, c) in rows {
            if !scenes.contains(&s.as_str()) {
                scenes.push(s);
            }
            if !kinds.contains(&k.as_str()) {
                kinds.push(k);
            }
            if !counts.contains(c) {
                counts.push(*c);
            }
        }
        let several = counts.len() > 1;
        let per_kind = kinds.len() == 1 || scenes.len() * kinds.len() * counts.len() <= 8;
        let mut labels = Vec::new();
        let mut sets = Vec::new();
        for s in &scenes {
            for c in &counts {
                let count_label = match c {
                    Some(n) if several => format!(" ×{n}"),
                    _ => String::new(),
                };
                let in_group = |k: &str| rows.iter().any(|r| r.0 == *s && r.1 == k && r.2 == *c);
                if per_kind {
                    for k in &kinds {
                        if in_group(k) {
                            labels.push(if kinds.len() == 1 {
                                format!("{s}{count_label}")
                            } else {
                                format!("{s} / {k}{count_label}")
                            });
                            sets.push((s.to_string(), vec![(k.to_string(), *c)]));
                        }
                    }
                } else {
                    let ks: RaySets = kinds
                        .iter()
                        .filter(|k| in_group(k))
                        .map(|k| (k.to_string(), *c))
                        .collect();
                    if !ks.is_empty() {
                        labels.push(format!("{s}{count_label}"));
                        sets.push((s.to_string(), ks));
                    }
                }
            }
        }
        Groups {
            labels,
            sets,
            geomean: !per_kind,
            only_kind: (kinds.len() == 1).then(|| kinds[0].to_string()),
        }
    }

    /// The x axis description.
    pub fn x_desc(&self) -> String {
        match (&self.only_kind, self.geomean) {
            (Some(k), _) => format!("scene ({k} rays)"),
            (None, true) => "scene (bars: geometric mean over ray kinds)".into(),
            (None, false) => "scene / ray kind".into(),
        }
    }

    /// Whether group `g` covers this record's scene and ray set.
    pub fn holds(&self, g: usize, scene: &str, kind: &str, count: Option<u64>) -> bool {
        let (s, ks) = &self.sets[g];
        s == scene && ks.iter().any(|(k, c)| k == kind && *c == count)
    }
}

/// Embree mode `mode`'s time over Embree fast's on every ray set of group `g`: single thread
/// (`median_seconds`, or the fast row's `packet8` for [`EMBREE_PACKETS`]) or all threads.
fn embree_ratio(v: &Value, groups: &Groups, g: usize, mode: &str, all: bool) -> Option<f64> {
    let (scene, sets) = &groups.sets[g];
    geomean(sets.iter().filter_map(|(kind, count)| {
        let den = super::data::embree_row(v, scene, kind, *count, "embree")?;
        let num_row = if mode == EMBREE_PACKETS {
            den
        } else {
            super::data::embree_row(v, scene, kind, *count, mode)?
        };
        match (mode == EMBREE_PACKETS, all) {
            (true, false) => {
                Some(pos(&num_row["packet8"]["median_seconds"])? / pos(&den["median_seconds"])?)
            }
            (true, true) => None,
            (false, false) => Some(pos(&num_row["median_seconds"])? / pos(&den["median_seconds"])?),
            (false, true) => Some(
                pos(&num_row["all_threads"]["median_seconds"])?
                    / pos(&den["all_threads"]["median_seconds"])?,
            ),
        }
    }))
}

/// Draw `time_ratio.svg`; `false` when the file has no timed record.
pub fn draw(
    v: &Value,
    rows: &[Row],
    palette: &Palette,
    caption: &str,
    path: &Path,
) -> Result<bool> {
    let keys: Vec<(String, String, Option<u64>)> = rows
        .iter()
        .filter(|r| r.time_ratio.is_finite() && r.time_ratio > 0.0)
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
    let mut modes: Vec<String> = embree_modes(v)
        .into_iter()
        .filter(|m| m != "embree")
        .collect();
    palette.order(&mut modes);
    if array(&v["embree_records"]).any(|e| e["packet8"].is_object()) {
        modes.push(EMBREE_PACKETS.to_string());
    }
    let panel = |all: bool| -> BarPanel {
        let mut series: Vec<BarSeries> = specs
            .iter()
            .map(|spec| {
                let values = (0..groups.labels.len())
                    .map(|g| {
                        geomean(
                            rows.iter()
                                .filter(|r| {
                                    &r.spec == spec && groups.holds(g, &r.scene, &r.kind, r.count)
                                })
                                .filter_map(|r| if all { r.all_ratio } else { Some(r.time_ratio) }),
                        )
                    })
                    .collect();
                BarSeries::new(spec.clone(), values)
            })
            .collect();
        for m in &modes {
            let values = (0..groups.labels.len())
                .map(|g| embree_ratio(v, &groups, g, m, all))
                .collect();
            series.push(BarSeries::new(m.clone(), values));
        }
        let threads = rows.iter().find_map(|r| r.all_threads);
        let over = if groups.geomean {
            ", geometric mean over ray kinds"
        } else {
            ""
        };
        BarPanel {
            title: if all {
                format!(
                    "all threads ({} threads): trace time / Embree fast on every thread{over}",
                    threads.map_or("?".to_string(), |t| t.to_string())
                )
            } else {
                format!(
                    "single thread: trace time / Embree fast (rtcIntersect1 / rtcOccluded1){over}"
                )
            },
            y_desc: "time / Embree fast (log; lower is faster)".into(),
            series,
            reference: Some((1.0, "1 = as fast as Embree fast".into())),
        }
    };
    let mut panels = vec![panel(false)];
    if rows.iter().any(|r| r.all_ratio.is_some()) {
        panels.push(panel(true));
    }
    let chart = BarChart {
        title: "Trace time relative to Embree 4, same rays, measured interleaved".into(),
        subtitle: caption.to_string(),
        groups: groups.labels.clone(),
        x_desc: groups.x_desc(),
        panels,
        palette,
        note: Some(format!(
            "Medians of the timed repeats. Embree's own modes are timed against Embree fast (the configured quality, the denominator){}.{}",
            if modes.iter().any(|m| m == EMBREE_PACKETS) {
                format!("; \"{EMBREE_PACKETS}\": rtcIntersect8/rtcOccluded8 on one thread, over Embree fast's single-ray time")
            } else {
                String::new()
            },
            if groups.geomean {
                " Per ray kind: summary.md."
            } else {
                ""
            }
        )),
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

    fn keys(s: &[(&str, &str)]) -> Vec<(String, String, Option<u64>)> {
        s.iter()
            .map(|(a, b)| (a.to_string(), b.to_string(), Some(64)))
            .collect()
    }

    #[test]
    fn few_ray_sets_are_groups_of_their_own_many_are_geomeaned() {
        let g = Groups::of(&keys(&[
            ("a", "primary"),
            ("a", "shadow"),
            ("b", "primary"),
        ]));
        assert!(!g.geomean);
        assert_eq!(g.labels, ["a / primary", "a / shadow", "b / primary"]);
        let many: Vec<(&str, &str)> = ["a", "b", "c"]
            .iter()
            .flat_map(|s| ["primary", "shadow", "diffuse"].map(|k| (*s, k)))
            .collect();
        let g = Groups::of(&keys(&many));
        assert!(g.geomean);
        assert_eq!(g.labels, ["a", "b", "c"]);
        assert!(g.holds(1, "b", "shadow", Some(64)));
        assert!(!g.holds(1, "a", "shadow", Some(64)));
    }

    #[test]
    fn embree_modes_are_timed_against_fast() {
        let v = serde_json::json!({"embree_records": [
            {"scene": "s", "rays": "primary", "count": 64, "mode": "embree", "median_seconds": 2.0,
             "packet8": {"median_seconds": 1.0}, "all_threads": {"median_seconds": 1.0}},
            {"scene": "s", "rays": "primary", "count": 64, "mode": "embree-robust",
             "median_seconds": 3.0, "all_threads": {"median_seconds": 4.0}},
        ]});
        let g = Groups::of(&keys(&[("s", "primary")]));
        assert_eq!(embree_ratio(&v, &g, 0, "embree-robust", false), Some(1.5));
        assert_eq!(embree_ratio(&v, &g, 0, "embree-robust", true), Some(4.0));
        assert_eq!(embree_ratio(&v, &g, 0, EMBREE_PACKETS, false), Some(0.5));
        assert_eq!(embree_ratio(&v, &g, 0, EMBREE_PACKETS, true), None);
    }
}
