//! `accel-bench gate` on doctored results files: a synthetic regression in each tier is caught
//! with the right figure and exit code 1, an unchanged run passes with 0, improvements pass, bad
//! or mismatched input gives 2, and `--update` accepts a change.

use crate::common;

use serde_json::Value;
use std::path::{Path, PathBuf};

struct Gate {
    dir: tempfile::TempDir,
    base: PathBuf,
    policy: PathBuf,
}

fn bench(args: &[&str]) -> (i32, String, String) {
    let o = common::bench(args);
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn read(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn policy_text(time_blocking: bool) -> String {
    format!(
        "[exact]\nblocking = true\ntolerance = 0.0\n[instructions]\nblocking = true\ntolerance = 0.03\n\
         [time]\nblocking = {time_blocking}\ntolerance = 0.30\n"
    )
}

impl Gate {
    fn new() -> Gate {
        let dir = tempfile::tempdir().unwrap();
        let base = dir.path().join("base.json");
        let (code, _, err) = bench(&[
            "run",
            "--suite",
            "ci",
            "--scene",
            "bunny_lowres",
            "--accel",
            "kdtree",
            "grid",
            "--embree-modes",
            "embree",
            "embree-robust",
            "--rays",
            "primary",
            "shadow",
            "--count",
            "128",
            "--heatmap-size",
            "0",
            "--out",
            base.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        let policy = dir.path().join("policy.toml");
        std::fs::write(&policy, policy_text(false)).unwrap();
        Gate { dir, base, policy }
    }

    /// Gate the baseline against a copy changed by `doctor`.
    fn against(&self, doctor: impl FnOnce(&mut Value)) -> (i32, String, String) {
        let mut v = read(&self.base);
        doctor(&mut v);
        let cur = self.dir.path().join("cur.json");
        std::fs::write(&cur, serde_json::to_string(&v).unwrap()).unwrap();
        self.gate(&cur, &[])
    }

    fn gate(&self, cur: &Path, extra: &[&str]) -> (i32, String, String) {
        let mut args = vec![
            "gate",
            "--baseline",
            self.base.to_str().unwrap(),
            "--current",
            cur.to_str().unwrap(),
            "--policy",
            self.policy.to_str().unwrap(),
        ];
        args.extend(extra);
        bench(&args)
    }
}

fn records(v: &mut Value) -> &mut Vec<Value> {
    v["records"].as_array_mut().unwrap()
}

#[test]
fn every_tier_catches_its_regression() {
    let g = Gate::new();
    // Unchanged: 0, nothing moved.
    let (code, out, err) = g.against(|_| {});
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("no figure moved"), "{out}");

    // 1.5 × mean node visits everywhere: 1, every such figure named.
    let (code, out, _) = g.against(|v| {
        for r in records(v) {
            let m = r["counters"]["nodes"]["mean"].as_f64().unwrap();
            r["counters"]["nodes"]["mean"] = (m * 1.5).into();
        }
    });
    assert_eq!(code, 1, "{out}");
    let named = out
        .lines()
        .filter(|l| l.contains("counters.nodes.mean") && l.contains("REGRESSED"));
    // Every record with node visits (the grid counts cells, not nodes: its 0 stays 0).
    let with_nodes = read(&g.base)["records"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["counters"]["nodes"]["mean"].as_f64().unwrap() > 0.0)
        .count();
    assert_eq!(with_nodes, 2, "the kd-tree's two ray sets");
    assert_eq!(named.count(), with_nodes, "{out}");
    assert!(out.contains("+50.00%"), "{out}");

    // One more reference.
    let (code, out, _) = g.against(|v| {
        let r = &mut records(v)[0];
        let n = r["build"]["references"].as_u64().unwrap();
        r["build"]["references"] = (n + 1).into();
    });
    assert_eq!(code, 1);
    assert!(
        out.contains("build.references") && out.contains("REGRESSED"),
        "{out}"
    );

    // A new bit-exact mismatch: fails whatever the baseline says.
    let (code, out, _) = g.against(|v| {
        let r = &mut records(v)[1];
        r["bit_exact"]["differing"] = 1.into();
        r["bit_exact"]["first"] = 17.into();
    });
    assert_eq!(code, 1);
    assert!(
        out.contains("not bit-exact") && out.contains("first ray 17"),
        "{out}"
    );

    // Lower agreement with Embree.
    let (code, out, _) = g.against(|v| {
        let r = &mut records(v)[0];
        let c = r["agreement"]
            .as_array_mut()
            .unwrap()
            .iter_mut()
            .find(|c| c["reference"] == "embree")
            .unwrap();
        let a = c["verdicts"]["agree"].as_u64().unwrap();
        c["verdicts"]["agree"] = (a - 1).into();
        let m = c["verdicts"]["false_miss"].as_u64().unwrap();
        c["verdicts"]["false_miss"] = (m + 1).into();
    });
    assert_eq!(code, 1);
    assert!(out.contains("agreement.embree.agree_or_tie"), "{out}");

    // Improvements pass, reported as such.
    let (code, out, _) = g.against(|v| {
        for r in records(v) {
            let m = r["counters"]["prims"]["mean"].as_f64().unwrap();
            r["counters"]["prims"]["mean"] = (m * 0.5).into();
        }
    });
    assert_eq!(code, 0, "{out}");
    assert!(
        out.contains("improved") && !out.contains("REGRESSED"),
        "{out}"
    );
}

#[test]
fn time_is_advisory_unless_the_policy_blocks() {
    let g = Gate::new();
    let slower = |v: &mut Value| {
        for r in records(v) {
            let t = &mut r["trace"];
            // Three times slower, with no noise in the repeats.
            let m = t["median_seconds"].as_f64().unwrap() * 3.0;
            for k in ["median_seconds", "min_seconds", "max_seconds"] {
                t[k] = m.into();
            }
            let e = t["embree_median_seconds"].as_f64().unwrap();
            t["embree_min_seconds"] = e.into();
            t["embree_max_seconds"] = e.into();
            t["time_ratio_to_embree"] = (m / e).into();
        }
    };
    let (code, out, _) = g.against(slower);
    assert_eq!(code, 0, "advisory by default:\n{out}");
    assert!(out.contains("regressed (advisory)"), "{out}");
    std::fs::write(&g.policy, policy_text(true)).unwrap();
    let (code, out, _) = g.against(slower);
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains("| time |") && out.contains("REGRESSED"),
        "{out}"
    );
}

#[test]
fn bad_input_exits_2_and_update_accepts() {
    let g = Gate::new();
    for (doctor, needle) in [
        (
            Box::new(|v: &mut Value| v["schema_version"] = 1.into()) as Box<dyn Fn(&mut Value)>,
            "schema version 1",
        ),
        (
            Box::new(|v: &mut Value| v["suite"] = "default".into()),
            "suite",
        ),
        (
            Box::new(|v: &mut Value| {
                records(v).pop();
            }),
            "do not match up",
        ),
        (
            Box::new(|v: &mut Value| v["config"]["seed"] = 9.into()),
            "plans differ in: seed",
        ),
        (
            Box::new(|v: &mut Value| v["complete"] = false.into()),
            "incomplete",
        ),
    ] {
        let (code, out, err) = g.against(doctor);
        assert_eq!(code, 2, "{needle}: {out}{err}");
        assert!(err.contains(needle), "{needle}: {err}");
    }
    let missing = g.dir.path().join("nope.json");
    let (code, _, err) = g.gate(&missing, &[]);
    assert_eq!(code, 2);
    assert!(err.contains("nope.json"), "{err}");
    std::fs::write(&g.policy, "[exact]\nblocking = true\n").unwrap();
    let (code, _, err) = g.against(|_| {});
    assert_eq!(code, 2);
    assert!(err.contains("policy"), "{err}");
    std::fs::write(&g.policy, policy_text(false)).unwrap();

    // An intended change: --update rewrites the baseline, after which the gate passes.
    let (code, _, _) = g.against(|v| {
        let r = &mut records(v)[0];
        let n = r["build"]["nodes"].as_u64().unwrap();
        r["build"]["nodes"] = (n + 2).into();
    });
    assert_eq!(code, 1);
    let cur = g.dir.path().join("cur.json");
    let (code, out, err) = g.gate(&cur, &["--update"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("build.nodes"),
        "the table of what the update accepts: {out}"
    );
    let (code, out, _) = g.gate(&cur, &[]);
    assert_eq!(code, 0, "{out}");
}

#[test]
fn instruction_counts_regress_beyond_their_tolerance() {
    let g = Gate::new();
    let counts = |trace: u64| {
        serde_json::json!({"schema_version": 1, "kind": "instructions", "workloads": [
            {"scene": "bunny_lowres", "spec": "kdtree", "rays": "primary", "count": 512,
             "build_instructions": 1_000_000, "trace_instructions": trace}]})
    };
    let d = g.dir.path();
    std::fs::write(d.join("ib.json"), counts(10_000_000).to_string()).unwrap();
    let cur = d.join("cur.json");
    std::fs::copy(&g.base, &cur).unwrap();
    for (trace, want) in [(10_100_000u64, 0), (11_000_000, 1), (9_000_000, 0)] {
        std::fs::write(d.join("ic.json"), counts(trace).to_string()).unwrap();
        let (code, out, err) = g.gate(
            &cur,
            &[
                "--baseline-instructions",
                d.join("ib.json").to_str().unwrap(),
                "--current-instructions",
                d.join("ic.json").to_str().unwrap(),
            ],
        );
        assert_eq!(code, want, "{trace}: {out}{err}");
        if want == 1 {
            assert!(
                out.contains("trace_instructions") && out.contains("+10.00%"),
                "{out}"
            );
        }
    }
}
