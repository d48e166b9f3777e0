//! Mutation test of `accel-bench fuzz` (feature `mutants`): accel-core's kd-tree then decides
//! near/far by `d < 0.0`, counting `-0.0` as positive. The fuzzer must catch it within 200 cases
//! of a fixed seed, shrink it to a repro of at most 4 triangles, and `replay` must reproduce it.
//! The kd-tree runs with Wald & Havran's preset: its deep trees split even a scene of two to four
//! triangles, where the default `fast` preset makes one leaf (no plane, so nothing for the mutant
//! to get wrong) and the shrinker could not go below about six triangles.

mod common;
use common::bench;

use std::path::Path;

#[test]
fn fuzz_catches_and_shrinks_the_kdtree_mutant() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let run = bench(&[
        "fuzz",
        "--cases",
        "200",
        "--seed",
        "1",
        "--accel",
        "kdtree:preset=wald_havran",
        "--no-embree",
        "--out",
        out,
    ]);
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(
        run.status.code(),
        Some(1),
        "fuzz must fail:\n{stdout}\n{stderr}"
    );
    assert!(stderr.contains("MISMATCH"), "{stderr}");
    let repros: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_str()
                .unwrap()
                .starts_with("bit_exact-")
        })
        .collect();
    assert!(!repros.is_empty(), "no bit-exact repro written:\n{stderr}");
    let smallest = repros.iter().map(|p| (triangles(p), p)).min().unwrap();
    assert!(
        smallest.0 <= 4,
        "shrunk to {} triangles: {}",
        smallest.0,
        smallest.1.display()
    );
    let replay = bench(&["replay", "--no-embree", smallest.1.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&replay.stdout);
    assert_eq!(
        replay.status.code(),
        Some(1),
        "replay must reproduce:\n{text}"
    );
    assert!(text.contains("REPRODUCES"), "{text}");
}

fn triangles(p: &Path) -> usize {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    assert_eq!(v["class"], "bit_exact");
    v["triangles"].as_array().unwrap().len()
}
