//! `--reference` and `--isa` lists end to end (issue #13): `validate --reference all` compares
//! with Embree 4 and Debian's Embree 3, fast and robust, in the same JSON shape; a missing
//! libembree3 (`ACCEL_BENCH_EMBREE3_LIB` pointed at a non-existent file) is a one-line note under
//! `all` and an error under `embree3`; `--isa a,b` adds the cross-ISA pairs; `run --reference all`
//! records Embree 3 rows.
//!
//! The tests that need libembree3 skip visibly without it, unless `ACCEL_BENCH_REQUIRE_EMBREE3`
//! is set (CI), where its absence fails them.

use crate::common;
use common::bench_env as bench;

use serde_json::Value;
use std::process::Output;

const MISSING: &str = "/nonexistent/embree3/libembree3.so.3";

fn ok(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn json(path: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Whether libembree3 loads here; a visible skip (or a failure under the CI variable) otherwise.
fn have_embree3(test: &str) -> bool {
    match oracle::embree3::availability() {
        Ok(_) => true,
        Err(e) if std::env::var_os("ACCEL_BENCH_REQUIRE_EMBREE3").is_none() => {
            eprintln!("SKIP: {test}: Embree 3 unavailable: {e}");
            false
        }
        Err(e) => {
            panic!("{test}: Embree 3 unavailable ({e}) and ACCEL_BENCH_REQUIRE_EMBREE3 is set")
        }
    }
}

fn validate_args<'a>(json: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "validate",
        "--scene",
        "sphere:tris=3000",
        "--accel",
        "kdtree",
        "--rays",
        "diffuse",
        "--count",
        "4000",
        "--json",
        json,
    ];
    v.extend_from_slice(extra);
    v
}

fn references(v: &Value) -> Vec<String> {
    v["comparisons"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["reference"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn validate_reference_all_has_both_embrees_fast_and_robust() {
    if !have_embree3("validate_reference_all") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("v.json");
    let ps = p.to_str().unwrap();
    let out = bench(
        &validate_args(ps, &["--reference", "all", "--min-agree", "0.9999"]),
        &[],
    );
    ok(&out, "validate --reference all");
    let v = json(&p);
    assert_eq!(
        references(&v),
        ["embree", "embree-robust", "embree3", "embree3-robust"]
    );
    let first = &v["comparisons"][0];
    for c in v["comparisons"].as_array().unwrap() {
        // Same shape as Embree 4's comparisons.
        let keys = |x: &Value| {
            let mut k: Vec<String> = x.as_object().unwrap().keys().cloned().collect();
            k.sort();
            k
        };
        assert_eq!(keys(c), keys(first));
        let vd = &c["verdicts"];
        let agree = vd["agree"].as_u64().unwrap() + vd["tie"].as_u64().unwrap();
        assert!(agree as f64 >= 0.9999 * 4000.0, "{c}");
    }
    let devs = v["embree_devices"].as_array().unwrap();
    assert!(devs[0]["version"].as_str().unwrap().starts_with("4."));
    assert!(devs[1]["version"].as_str().unwrap().starts_with("3.13."));
    // Both Embrees: the cross-version pairs, same mode and ISA.
    assert_eq!(v["cross_version"].as_array().unwrap().len(), 2);
    // Only Embree 3.
    let out = bench(&validate_args(ps, &["--reference", "embree3"]), &[]);
    ok(&out, "validate --reference embree3");
    assert_eq!(references(&json(&p)), ["embree3", "embree3-robust"]);
    // The default stays Embree 4 only.
    let out = bench(&validate_args(ps, &[]), &[]);
    ok(&out, "validate");
    assert_eq!(references(&json(&p)), ["embree", "embree-robust"]);
}

#[test]
fn a_missing_embree3_is_skipped_under_all_and_an_error_when_named() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("v.json");
    let ps = p.to_str().unwrap();
    let env = [("ACCEL_BENCH_EMBREE3_LIB", MISSING)];
    let out = bench(&validate_args(ps, &["--reference", "all"]), &env);
    ok(&out, "validate --reference all without Embree 3");
    let err = String::from_utf8_lossy(&out.stderr);
    let notes: Vec<&str> = err.lines().filter(|l| l.contains("unavailable")).collect();
    assert_eq!(notes.len(), 1, "{err}");
    assert!(
        notes[0].starts_with("embree3 unavailable: ") && notes[0].contains(MISSING),
        "{err}"
    );
    assert_eq!(references(&json(&p)), ["embree", "embree-robust"]);

    std::fs::remove_file(&p).unwrap();
    let out = bench(&validate_args(ps, &["--reference", "embree3"]), &env);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--reference embree3: Embree 3 unavailable") && err.contains(MISSING),
        "{err}"
    );
    assert!(!p.exists(), "no results file on error");

    let out = bench(&validate_args(ps, &["--reference", "ospray"]), &env);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("ospray"));
}

#[test]
fn isa_lists_compare_isas_and_skip_missing_ones() {
    let isas: Vec<&str> = ["sse4.2", "avx2", "avx512"]
        .into_iter()
        .filter(|i| oracle::embree::check_isa(i).is_ok())
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("v.json");
    let ps = p.to_str().unwrap();
    let list = "sse4.2,avx2,avx512";
    let out = bench(&validate_args(ps, &["--isa", list]), &[]);
    ok(&out, "validate --isa list");
    let err = String::from_utf8_lossy(&out.stderr);
    for i in ["sse4.2", "avx2", "avx512"] {
        assert_eq!(
            err.contains(&format!("skipping ISA {i}")),
            !isas.contains(&i),
            "{i}: {err}"
        );
    }
    let v = json(&p);
    let want: Vec<String> = isas
        .iter()
        .flat_map(|i| [format!("embree@{i}"), format!("embree-robust@{i}")])
        .collect();
    if isas.len() > 1 {
        assert_eq!(references(&v), want);
        let pairs = v["cross_isa"].as_array().unwrap();
        assert_eq!(pairs.len(), 2 * isas.len() * (isas.len() - 1) / 2);
        for pr in pairs {
            assert_eq!(pr["a_mode"], pr["b_mode"]);
            assert_ne!(pr["a_isa"], pr["b_isa"]);
            let n = pr["rays"].as_u64().unwrap();
            assert_eq!(n, 4000);
            assert!(pr["bitwise_differ"].as_u64().unwrap() <= n);
            assert!(
                pr["beyond_tolerance"].as_u64().unwrap() <= pr["bitwise_differ"].as_u64().unwrap()
            );
        }
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("Embree's own answers across ISAs"), "{text}");
    }
    // An unknown ISA is an error, not a skip.
    let out = bench(&validate_args(ps, &["--isa", "avx2,avx3"]), &[]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("avx3"));
}

#[test]
fn run_reference_all_records_embree3_rows() {
    if !have_embree3("run_reference_all") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r.json");
    let out = bench(
        &[
            "run",
            "--suite",
            "ci",
            "--scene",
            "sphere:tris=2000",
            "--accel",
            "kdtree",
            "--rays",
            "primary",
            "--count",
            "500",
            "--repeats",
            "1",
            "--no-cache",
            "--reference",
            "all",
            "--out",
            p.to_str().unwrap(),
        ],
        &[],
    );
    ok(&out, "run --reference all");
    let v = json(&p);
    assert!(v["embree3"]["version"]
        .as_str()
        .unwrap()
        .starts_with("3.13."));
    let modes: Vec<&str> = v["embree_records"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["mode"].as_str().unwrap())
        .collect();
    for m in ["embree", "embree-robust", "embree3", "embree3-robust"] {
        assert!(modes.contains(&m), "{m} missing from {modes:?}");
    }
    for e in v["embree_records"].as_array().unwrap() {
        assert!(e["mrays_per_s"].as_f64().unwrap() > 0.0, "{e}");
        assert!(e["build"]["seconds"].as_f64().unwrap() > 0.0, "{e}");
    }
}
