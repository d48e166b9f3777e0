//! `accel-bench fuzz` and `replay` from the outside: exit codes, determinism, the summary file
//! and repro round trips.

use crate::common;
use common::bench;

fn summary(dir: &std::path::Path, seed: u64) -> serde_json::Value {
    let p = dir.join(format!("summary-s{seed}.json"));
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap()
}

#[test]
fn a_short_run_passes_and_is_deterministic() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    for d in [&a, &b] {
        let out = bench(&[
            "fuzz",
            "--cases",
            "4",
            "--seed",
            "11",
            "--accel",
            "grid",
            "octree:placement=inner",
            "--out",
            d.path().to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{err}");
        assert!(err.contains("rerun with --seed 11"), "{err}");
    }
    let (sa, sb) = (summary(a.path(), 11), summary(b.path(), 11));
    assert_eq!(sa["cases"], 4);
    for key in [
        "rays",
        "triangles",
        "structures",
        "embree",
        "kernel_wrong_vs_exact",
    ] {
        assert_eq!(sa[key], sb[key], "{key} differs between identical runs");
    }
    // Both kernels of each spec, and Embree's classes add up.
    let specs = sa["structures"].as_object().unwrap();
    assert_eq!(specs.len(), 4, "{specs:?}");
    assert!(specs.contains_key("octree:placement=inner,kernel=mt"));
    for per_kernel in sa["embree"].as_object().unwrap().values() {
        for c in per_kernel.as_object().unwrap().values() {
            let n = |k: &str| c[k].as_u64().unwrap();
            assert_eq!(
                n("disagreements"),
                n("ours_wrong") + n("embree_wrong") + n("both_wrong") + n("tie")
            );
        }
    }
}

#[test]
fn bad_input_exits_2_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    for (args, needle) in [
        (vec!["--accel", "octopus"], "octopus"),
        (vec!["--accel", "quadtree"], "2-D"),
        (vec!["--accel", "kdtree:bins=1"], "bins"),
        (vec!["--seconds", "0"], "--seconds"),
        (vec!["--seconds", "nan"], "--seconds"),
        (vec!["--cases", "0"], "--cases"),
    ] {
        let mut a = vec!["fuzz", "--no-embree", "--out", out];
        a.extend(args.iter());
        let o = bench(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let missing = dir.path().join("missing.json");
    let o = bench(&["replay", missing.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{\"schema_version\": 1}").unwrap();
    let o = bench(&["replay", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a fuzz repro"));
}

#[test]
fn replay_of_a_fixed_bug_exits_0() {
    // A hand-written bit-exact repro on which the (correct) kd-tree agrees with brute force.
    let dir = tempfile::tempdir().unwrap();
    let f =
        |x: f32| serde_json::json!({"hex": format!("{:#010x}", x.to_bits()), "dec": x.to_string()});
    let v = |x: f32, y: f32, z: f32| serde_json::json!([f(x), f(y), f(z)]);
    let repro = serde_json::json!({
        "schema_version": 1, "class": "bit_exact", "failure": "test", "accel": "kdtree:kernel=mt",
        "kernel": "mt", "query": "closest", "embree_mode": null, "seed": 0, "case": 0,
        "ray_index": 0, "recipe": [], "original_triangles": 2, "shrink_steps": 0,
        "triangles": [[v(0.0, 0.0, 1.0), v(1.0, 0.0, 1.0), v(0.0, 1.0, 1.0)],
                      [v(0.0, 0.0, 2.0), v(1.0, 0.0, 2.0), v(0.0, 1.0, 2.0)]],
        "ray": {"org": v(0.25, 0.25, 0.0), "dir": v(0.0, -0.0, 1.0), "t_min": f(0.0),
                "t_max": f(f32::INFINITY)},
        "answers": [],
    });
    let p = dir.path().join("r.json");
    std::fs::write(&p, repro.to_string()).unwrap();
    let o = bench(&["replay", p.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{text}");
    assert!(text.contains("does not reproduce"), "{text}");
    assert!(
        text.contains("embree-robust") && text.contains("exact"),
        "{text}"
    );
    assert!(text.contains("0x3f800000"), "t = 1 in hex: {text}");
}

/// Regression: failures found by `fuzz --seconds 120` (seed 1468131). Möller–Trumbore on grazing
/// rays accepted a hit (f32 u, v on an edge) whose plane-equation t put the point well outside the
/// triangle, so brute force reported it and the structures, which never visit that far cell, did
/// not (exact agrees with the structures: no hit). Fixed by the kernels' proximity test
/// (`kernel::plane_hit`); every repro must now replay clean.
#[test]
fn fuzz_repros_no_longer_reproduce() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_repros");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        let o = bench(&["replay", "--no-embree", p.to_str().unwrap()]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{} still reproduces:\n{}",
            p.display(),
            String::from_utf8_lossy(&o.stdout)
        );
        n += 1;
    }
    assert!(n > 0);
}

#[test]
fn known_mt_repros_replay_as_files() {
    // The committed repros load and replay (whatever the verdict), so the format stays readable.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_repros");
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        let o = bench(&["replay", "--no-embree", p.to_str().unwrap()]);
        assert!(matches!(o.status.code(), Some(0 | 1)), "{}", p.display());
        assert!(String::from_utf8_lossy(&o.stdout).contains("bruteforce:kernel=mt"));
    }
}

/// Peers are judged by tolerance against the exact reference: their wrong answers are counted
/// and tagged as findings (exit code 0), deterministically, beside the bit-exact checks of ours.
#[test]
fn peers_are_judged_by_tolerance_against_exact() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    for d in [&a, &b] {
        let out = bench(&[
            "fuzz",
            "--cases",
            "40",
            "--seed",
            "1",
            "--accel",
            "obvhs",
            "bvh",
            "kdtree",
            "--no-embree",
            "--out",
            d.path().to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{err}");
        assert!(err.contains("2 peers (by tolerance)"), "{err}");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("peer (by tolerance vs exact)"), "{text}");
    }
    let (sa, sb) = (summary(a.path(), 1), summary(b.path(), 1));
    assert_eq!(
        sa["peers"], sb["peers"],
        "peer counts differ between identical runs"
    );
    // Ours stay bit-exact (and are not listed as peers); the peers are not bit-checked.
    let specs = sa["structures"].as_object().unwrap();
    assert!(specs.contains_key("kdtree:kernel=watertight"), "{specs:?}");
    assert!(!specs.keys().any(|k| k.starts_with("obvhs")), "{specs:?}");
    let peers = sa["peers"].as_object().unwrap();
    assert_eq!(peers.len(), 2, "{peers:?}");
    let rays = sa["rays"].as_u64().unwrap();
    for (name, p) in peers {
        let n = |k: &str| p[k].as_u64().unwrap();
        // Every case is built, refused or a caught panic (obvhs's own consistency asserts fire on
        // two of these cases when debug assertions are on, as in the test profile).
        assert!(n("cases") + n("refused") <= 40, "{name}");
        assert!(n("cases") + n("refused") + n("panics") >= 40, "{name}");
        assert_eq!(
            p["panic_messages"].as_array().unwrap().len() as u64,
            n("panics").min(5),
            "{name}"
        );
        assert!(n("rays") <= rays && n("rays") > 0, "{name}");
        assert!(
            n("false_miss") + n("false_hit") <= n("wrong_vs_exact"),
            "{name}"
        );
        assert!(n("wrong_vs_exact") <= 2 * rays, "{name}");
        let tagged: u64 = p["tags"]
            .as_object()
            .unwrap()
            .values()
            .map(|v| v.as_u64().unwrap())
            .sum();
        assert!(
            tagged >= n("wrong_vs_exact"),
            "{name}: every wrong answer is tagged"
        );
    }
    // A finding, not a pass by construction: the fuzzer's slivers and far offsets make obvhs
    // (its own Möller–Trumbore and box tests) miss real hits on this seed.
    assert!(
        peers["obvhs"]["false_miss"].as_u64().unwrap() > 0,
        "{peers:?}"
    );
}
