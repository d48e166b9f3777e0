//! `validate --exact` and `run --exact` end to end: the exact reference's comparison and the error
//! figures of the structure and of both Embree modes land in the JSON, and `report` draws them.

use crate::common;
use common::bench_ok as bench;

use serde_json::Value;

fn json(path: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn validate_exact_reports_errors_of_every_tracer() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("v.json");
    let out = bench(&[
        "validate",
        "--scene",
        "slivers:n=3000,seed=4",
        "--accel",
        "kdtree",
        "--rays",
        "diffuse",
        "--count",
        "3000",
        "--exact",
        "--json",
        p.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("errors vs exact"), "{text}");
    let v = json(&p);
    let refs: Vec<&str> = v["comparisons"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["reference"].as_str().unwrap())
        .collect();
    assert_eq!(refs, ["embree", "embree-robust", "exact"]);
    let errors = v["errors_vs_exact"].as_array().unwrap();
    let tracers: Vec<&str> = errors
        .iter()
        .map(|e| e["tracer"].as_str().unwrap())
        .collect();
    assert_eq!(tracers, ["kdtree", "embree", "embree-robust"]);
    for e in errors {
        let f = &e["figures"];
        assert_eq!(f["rays"], 3000);
        assert_eq!(
            f["secondary_rays"], 3000,
            "diffuse rays leave from triangles"
        );
    }
    // The acceptance: no kd-tree hit whose exact t lies outside the ray's interval.
    assert_eq!(errors[0]["figures"]["t_outside"], 0);
    assert_eq!(errors[0]["figures"]["self_hit"], 0);
}

#[test]
fn run_exact_feeds_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r.json");
    bench(&[
        "run",
        "--scene",
        "sphere:tris=2000",
        "--accel",
        "kdtree",
        "grid",
        "--rays",
        "diffuse",
        "shadow",
        "--count",
        "500",
        "--repeats",
        "1",
        "--exact",
        "--out",
        p.to_str().unwrap(),
    ]);
    let v = json(&p);
    for r in v["records"].as_array().unwrap() {
        let e = &r["errors"];
        assert_eq!(e["rays"], 500, "{r}");
        // A well-shaped sphere: nothing ill-conditioned, so the watertight structures agree
        // with exact on every ray (a misaligned or miscounted figure would show here).
        assert_eq!(
            (&e["false_miss"], &e["false_hit"]),
            (&0.into(), &0.into()),
            "{e}"
        );
        assert_eq!(e["wrong_prim"], 0, "{e}");
    }
    assert!(v["embree_records"]
        .as_array()
        .unwrap()
        .iter()
        .all(|e| e["errors"]["rays"] == 500));
    let out = dir.path().join("report");
    bench(&[
        "report",
        "--results",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("Errors against the exact reference"), "{md}");
    let svg = std::fs::read_to_string(out.join("time_vs_error.svg")).unwrap();
    assert!(
        svg.contains("wrong answers vs exact"),
        "the error axis is exact's"
    );
}
