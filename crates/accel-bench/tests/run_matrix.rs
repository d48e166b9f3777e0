//! `run`'s matrix end to end: shards and `merge` equal one unsharded run record for record,
//! `--resume` after an interrupted run equals an uninterrupted one, `merge` refuses mismatched
//! files, and budgets turn into skipped records with their figures while the run goes on.

use crate::common;
use common::bench_env as bench_output;

use serde_json::Value;
use std::path::{Path, PathBuf};

fn bench(args: &[&str]) {
    common::bench_ok(args);
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The file without timings and run identity: the library's own rule.
fn strip(v: &Value) -> Value {
    accel_bench::run::schema::without_timings(v)
}

/// A small matrix: two scenes × (two Embree modes + three structures, one lazily built).
const MATRIX: &[&str] = &[
    "run",
    "--suite",
    "ci",
    "--scene",
    "cornell_box",
    "sphere:tris=500",
    "--accel",
    "kdtree",
    "grid",
    "ray5d",
    "--embree-modes",
    "embree",
    "embree-robust",
    "--rays",
    "primary",
    "shadow",
    "--count",
    "96",
    "--repeats",
    "1",
    "--heatmap-size",
    "8",
];

fn run_matrix(out: &Path, extra: &[&str]) {
    let mut args: Vec<&str> = MATRIX.to_vec();
    args.extend(["--out", out.to_str().unwrap()]);
    args.extend(extra);
    bench(&args);
}

/// Assert two results files hold the same records (timings aside), and say what differs.
fn assert_same(a: &Value, b: &Value) {
    let (a, b) = (strip(a), strip(b));
    for key in [
        "records",
        "embree_records",
        "heatmaps",
        "images",
        "matrix",
        "done_units",
    ] {
        assert_eq!(a[key], b[key], "{key} differ");
    }
    assert_eq!(a["config"], b["config"]);
    assert_eq!(a["complete"], true);
    assert_eq!(b["complete"], true);
}

#[test]
fn shards_merge_into_the_unsharded_run() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole.json");
    run_matrix(&whole, &[]);
    let w = json(&whole);
    assert_eq!(
        w["matrix"].as_array().unwrap().len(),
        10,
        "2 scenes × 5 members"
    );
    assert_eq!(w["records"].as_array().unwrap().len(), 2 * 3 * 2);
    assert_eq!(w["embree_records"].as_array().unwrap().len(), 2 * 2 * 2);
    // Heatmaps for both structures... on both scenes (the first two given), shaded images too.
    assert_eq!(w["heatmaps"].as_array().unwrap().len(), 2 * 3);
    assert_eq!(w["images"].as_array().unwrap().len(), 2);
    let mut shards = Vec::new();
    for k in 1..=3 {
        let p = dir.path().join(format!("s{k}.json"));
        run_matrix(&p, &["--shard", &format!("{k}/3")]);
        let v = json(&p);
        assert_eq!(v["shard"], serde_json::json!({"index": k, "count": 3}));
        for u in v["done_units"].as_array().unwrap() {
            assert_eq!(
                u.as_u64().unwrap() % 3,
                k as u64 - 1,
                "unit {u} in shard {k}"
            );
        }
        shards.push(p);
    }
    let merged = dir.path().join("merged.json");
    // Shards given in any order.
    bench(&[
        "merge",
        shards[2].to_str().unwrap(),
        shards[0].to_str().unwrap(),
        shards[1].to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    let m = json(&merged);
    assert!(m["shard"].is_null());
    assert_eq!(m["merged_from"].as_array().unwrap().len(), 3);
    assert_same(&w, &m);

    // Refusals, each with a message that names the problem.
    let refuse = |files: &[&Path], needle: &str| {
        let mut args = vec!["merge".to_string()];
        args.extend(files.iter().map(|p| p.display().to_string()));
        args.extend([
            "--out".into(),
            dir.path().join("x.json").display().to_string(),
        ]);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = bench_output(&args, &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "merge {files:?} should fail");
        assert!(err.contains(needle), "merge {files:?}: {err}");
    };
    refuse(&[&shards[0], &shards[1]], "3/3 missing");
    refuse(&[&shards[0], &shards[0], &shards[1]], "both hold shard 1/3");
    refuse(&[&shards[0], &whole], "shards of one split only");
    // Another plan (other count): refused, naming what differs.
    let other = dir.path().join("other.json");
    run_matrix(&other, &["--shard", "2/3", "--count", "64"]);
    refuse(&[&shards[0], &other, &shards[2]], "differs from");
    // Another schema version.
    let mut old = json(&shards[1]);
    old["schema_version"] = 1.into();
    let oldp = dir.path().join("old.json");
    std::fs::write(&oldp, old.to_string()).unwrap();
    refuse(&[&shards[0], &oldp, &shards[2]], "schema version 1");
    // Another revision.
    let mut rev = json(&shards[1]);
    rev["machine"]["git_revision"] = "0123456789ab".into();
    let revp = dir.path().join("rev.json");
    std::fs::write(&revp, rev.to_string()).unwrap();
    refuse(&[&shards[0], &revp, &shards[2]], "revision");
}

#[test]
fn resume_after_an_interrupted_run_equals_an_uninterrupted_one() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole.json");
    run_matrix(&whole, &[]);
    let p = dir.path().join("r.json");
    let mut args: Vec<&str> = MATRIX.to_vec();
    args.extend(["--out", p.to_str().unwrap()]);
    // Killed (abort) after 4 of 10 units.
    let o = bench_output(&args, &[("ACCEL_BENCH_ABORT_AFTER_UNITS", "4")]);
    assert!(!o.status.success(), "the hook aborts the run");
    let part = json(&p);
    assert_eq!(part["complete"], false);
    assert_eq!(part["done_units"], serde_json::json!([0, 1, 2, 3]));
    // Resuming with another plan is refused, naming the difference.
    let mut other = args.clone();
    other.extend(["--resume", "--seed", "7"]);
    let o = bench_output(&other, &[]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cannot resume") && err.contains("seed"),
        "{err}"
    );
    // The right resume finishes it, keeping the four units' records as they were.
    args.push("--resume");
    let o = bench_output(&args, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("4 of 10 units done"));
    let done = json(&p);
    assert_same(&whole.exists().then(|| json(&whole)).unwrap(), &done);
    let kept: Vec<&Value> = done["records"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["unit"].as_u64().unwrap() < 4)
        .collect();
    let before: Vec<&Value> = part["records"].as_array().unwrap().iter().collect();
    assert_eq!(kept, before, "finished units are kept, timings and all");
}

#[test]
fn budgets_skip_with_the_figure_and_the_run_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("b.json");
    bench(&[
        "run",
        "--suite",
        "ci",
        "--scene",
        "sphere:tris=2000",
        "--accel",
        "kdtree",
        "grid",
        "octree",
        "bruteforce",
        "--embree-modes",
        "embree",
        "--rays",
        "primary",
        "--count",
        "64",
        "--repeats",
        "1",
        "--no-exact",
        "--heatmap-size",
        "0",
        "--budget",
        "kdtree:bytes=1K",
        "--budget",
        "grid:build_s=1e-9",
        "--bruteforce-max-tris",
        "100",
        "--out",
        p.to_str().unwrap(),
    ]);
    let v = json(&p);
    let rec = |spec: &str| {
        v["records"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["accel"]["spec"] == spec)
            .unwrap()
            .clone()
    };
    let kd = rec("kdtree");
    assert_eq!(kd["budget"]["budget"], "bytes");
    assert_eq!(kd["budget"]["limit"], 1024.0);
    assert_eq!(
        kd["budget"]["figure"],
        kd["build"]["bytes"].as_f64().unwrap()
    );
    assert!(kd["trace"].is_null());
    assert!(
        kd["skipped"]
            .as_str()
            .unwrap()
            .contains("budget bytes=1024"),
        "{kd}"
    );
    let grid = rec("grid");
    assert_eq!(grid["budget"]["budget"], "build_s");
    assert!(grid["budget"]["figure"].as_f64().unwrap() > 1e-9);
    let bf = rec("bruteforce");
    assert_eq!(bf["budget"]["budget"], "tris");
    assert!(
        bf["build"].is_null(),
        "a triangle budget refuses before building"
    );
    assert!(bf["skipped"].as_str().unwrap().contains("tris=100"), "{bf}");
    // The structure within its budget is measured.
    let oct = rec("octree");
    assert!(
        oct["skipped"].is_null() && oct["trace"].is_object(),
        "{oct}"
    );
    assert_eq!(v["complete"], true);
}

#[test]
fn reference_cache_is_reused_and_a_corrupt_entry_is_recomputed() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let cache_arg = ["--cache", cache.to_str().unwrap()];
    let run = |out: &Path| {
        let mut args: Vec<&str> = MATRIX.to_vec();
        args.extend(["--out", out.to_str().unwrap()]);
        args.extend(cache_arg);
        let o = bench_output(&args, &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let first = dir.path().join("first.json");
    let err = run(&first);
    assert!(err.contains(" 0 hits"), "a fresh cache misses: {err}");
    let entries: Vec<PathBuf> = std::fs::read_dir(&cache)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    // 2 scenes × 2 ray sets × (Embree fast, robust, exact, brute force watertight).
    assert_eq!(entries.len(), 16, "{entries:?}");
    let second = dir.path().join("second.json");
    let err = run(&second);
    assert!(err.contains("16 hits, 0 misses"), "{err}");
    assert_same(&json(&first), &json(&second));
    // Flip one byte in the middle of every entry: all detected, recomputed, same records.
    for e in &entries {
        let mut b = std::fs::read(e).unwrap();
        let i = b.len() / 2;
        b[i] ^= 0x40;
        std::fs::write(e, b).unwrap();
    }
    let third = dir.path().join("third.json");
    let err = run(&third);
    assert!(
        err.contains("corrupt") && err.contains("recomputing"),
        "{err}"
    );
    assert!(err.contains("0 hits, 16 misses (16 corrupt)"), "{err}");
    assert_same(&json(&first), &json(&third));
    let err = run(&dir.path().join("fourth.json"));
    assert!(err.contains("16 hits"), "rewritten valid: {err}");
}
