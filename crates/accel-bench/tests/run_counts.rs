//! `run --count` with several values end to end: one record per count with its own `rays.count`
//! and `total_seconds_cold`, Embree's records per count, and `report`'s break-even plot (drawn only
//! when a scene × ray kind was run at two or more counts).

use crate::common;
use common::bench_ok as bench;

use serde_json::Value;
use std::path::Path;

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// `run` over a tiny procedural scene with the kd-tree, one repeat, the given counts.
fn run(out: &Path, counts: &[&str]) -> Value {
    let mut args = vec![
        "run",
        "--scene",
        "sphere:tris=500",
        "--accel",
        "kdtree",
        "--rays",
        "primary",
        "shadow",
        "--repeats",
        "1",
        "--embree-modes",
        "embree",
        "embree-robust",
        "--out",
        out.to_str().unwrap(),
        "--count",
    ];
    args.extend(counts);
    bench(&args);
    json(out)
}

fn report(results: &Path, out: &Path) {
    bench(&[
        "report",
        "--results",
        results.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
}

#[test]
fn several_counts_give_records_per_count_and_a_break_even_plot() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r.json");
    let v = run(&p, &["64", "256"]);
    assert_eq!(v["complete"], true);
    assert_eq!(v["config"]["counts"], serde_json::json!([64, 256]));
    let records = v["records"].as_array().unwrap();
    assert_eq!(records.len(), 4, "2 ray kinds × 2 counts × 1 structure");
    for kind in ["primary", "shadow"] {
        let counts: Vec<u64> = records
            .iter()
            .filter(|r| r["rays"]["kind"] == kind)
            .map(|r| r["rays"]["count"].as_u64().unwrap())
            .collect();
        assert_eq!(counts, [64, 256], "{kind}");
    }
    for r in records {
        assert_eq!(r["accel"]["spec"], "kdtree");
        assert!(r["skipped"].is_null(), "{r}");
        // The kd-tree is built up front: no lazy record, total = build + warm median.
        assert!(r["lazy"].is_null(), "{r}");
        let total = r["total_seconds_cold"].as_f64().unwrap();
        let want = r["build"]["seconds"].as_f64().unwrap()
            + r["trace"]["median_seconds"].as_f64().unwrap();
        assert!((total - want).abs() <= 1e-12 * want, "{total} vs {want}");
        // Each count is its own ray set, checked in full.
        let n = r["rays"]["count"].as_u64().unwrap();
        for c in r["agreement"].as_array().unwrap() {
            let verdicts = c["verdicts"].as_object().unwrap();
            let sum: u64 = verdicts.values().map(|x| x.as_u64().unwrap()).sum();
            assert_eq!(sum, n, "{c}");
        }
    }
    let embree = v["embree_records"].as_array().unwrap();
    let modes = v["config"]["embree_modes"].as_array().unwrap().len();
    assert_eq!(modes, 2, "--embree-modes embree embree-robust");
    assert_eq!(embree.len(), 8, "2 modes × 2 ray kinds × 2 counts");
    for n in [64, 256] {
        assert_eq!(embree.iter().filter(|e| e["count"] == n).count(), 4);
    }

    let out = dir.path().join("report");
    report(&p, &out);
    let svg = std::fs::read_to_string(out.join("break_even.svg")).unwrap();
    for needle in [
        "kdtree",
        "embree-robust",
        "rays in the ray set",
        "seconds",
        "primary rays",
        "shadow rays",
    ] {
        assert!(svg.contains(needle), "break_even.svg lacks {needle:?}");
    }
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("## Break-even"), "{md}");
    assert!(md.contains("| structure | 64 | 256 |"), "{md}");
    assert!(
        !md.contains("## Lazily built structures"),
        "no lazy records: {md}"
    );
}

#[test]
fn one_count_draws_no_break_even_plot() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r.json");
    let v = run(&p, &["64"]);
    assert_eq!(v["config"]["counts"], serde_json::json!([64]));
    assert!(v["records"]
        .as_array()
        .unwrap()
        .iter()
        .all(|r| r["rays"]["count"] == 64 && r["total_seconds_cold"].is_f64()));
    let out = dir.path().join("report");
    report(&p, &out);
    assert!(out.join("summary.md").exists());
    assert!(out.join("time_ratio.svg").exists());
    assert!(!out.join("break_even.svg").exists());
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(!md.contains("Break-even"), "{md}");
}

#[test]
fn ray5d_lazy_records_its_cold_pass_and_the_nodes_the_rays_made_and_budgets_skip() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r.json");
    bench(&[
        "run",
        "--scene",
        "sphere:tris=800",
        "--accel",
        "ray5d",
        "ray5d:lazy=false,max_depth=2",
        "--rays",
        "shadow",
        "diffuse",
        "--repeats",
        "1",
        "--count",
        "64",
        "256",
        "--out",
        p.to_str().unwrap(),
    ]);
    let v = json(&p);
    let records = v["records"].as_array().unwrap();
    assert_eq!(records.len(), 8, "2 kinds × 2 counts × 2 specs");
    for r in records {
        assert!(r["skipped"].is_null(), "{r}");
        for c in r["agreement"].as_array().unwrap() {
            if c["reference"] != "embree-robust" {
                continue;
            }
            assert_eq!(c["verdicts"]["false_miss"], 0, "{r}");
            assert_eq!(c["verdicts"]["false_hit"], 0, "{r}");
        }
        let total = r["total_seconds_cold"].as_f64().unwrap();
        let build = r["build"]["seconds"].as_f64().unwrap();
        if r["accel"]["spec"] == "ray5d" {
            // Lazy: a fresh build per record, whose cold pass made nodes.
            let l = &r["lazy"];
            assert_eq!(l["after_build"]["nodes"], 6, "{r}");
            assert!(l["nodes_materialised_by_rays"].as_u64().unwrap() > 0, "{r}");
            assert_eq!(
                l["after_cold"]["nodes"].as_u64().unwrap(),
                6 + l["nodes_materialised_by_rays"].as_u64().unwrap()
            );
            let cold = l["cold_seconds"].as_f64().unwrap();
            assert!((total - build - cold).abs() < 1e-9, "{r}");
            assert!(l["build_seconds_in_trace"].as_f64().unwrap() <= cold, "{r}");
        } else {
            assert!(r["lazy"].is_null(), "the eager tree is built up front: {r}");
            assert!(r["build"]["nodes"].as_u64().unwrap() > 6, "{r}");
        }
    }
    // A budget below what the previous count measured skips the larger count, with the reason.
    let q = dir.path().join("b.json");
    bench(&[
        "run",
        "--scene",
        "sphere:tris=800",
        "--accel",
        "ray5d",
        "--rays",
        "shadow",
        "--repeats",
        "1",
        "--count",
        "64",
        "4096",
        "--trace-budget",
        "0.000001",
        "--out",
        q.to_str().unwrap(),
    ]);
    let v = json(&q);
    let recs = v["records"].as_array().unwrap();
    assert!(
        recs[0]["skipped"].is_null(),
        "the first count is always measured"
    );
    let why = recs[1]["skipped"]
        .as_str()
        .expect("the larger count is skipped");
    assert!(
        why.contains("--trace-budget") && why.contains("at 64 rays"),
        "{why}"
    );
}
