//! The harness as a library: the example's own structure validated and fuzzed through
//! `accel_bench::api`, a panicking adapter caught and recorded (validate and run go on), and the
//! registry's errors for unknown names and bad parameters of the peers.

#[allow(dead_code)]
#[path = "../examples/own_structure.rs"]
mod own_structure;

use accel_bench::api;
use accel_core::accel::{Accel, BuildStats, Counters};
use accel_core::registry::StructureInfo;
use accel_core::spec::SpecError;
use accel_core::{DynAccel, Hit, Ray, Scene};
use std::sync::Arc;

#[test]
fn the_example_structure_validates_and_fuzzes_through_the_api() {
    let dir = tempfile::tempdir().unwrap();
    own_structure::demo(12, dir.path()).unwrap();
    // The same structure by spec through the registry, with its own parameter errors.
    let scene = api::scene("sphere:tris=500").unwrap();
    let b = api::build("boxlist:kernel=mt,leaf=4", &scene).unwrap();
    assert_eq!(b.params()["leaf"], 4);
    let e = api::build("boxlist:leaf=0", &scene)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("leaf"), "{e}");
}

/// A test-only adapter that panics while tracing (`boom on trace`) once built.
struct Panicky;

impl Accel for Panicky {
    fn name(&self) -> String {
        "panicky".into()
    }
    fn params(&self) -> serde_json::Value {
        serde_json::json!({})
    }
    fn intersect<C: Counters>(&self, _: &Ray, _: &mut C) -> Option<Hit> {
        panic!("boom on trace")
    }
    fn occluded<C: Counters>(&self, _: &Ray, _: &mut C) -> bool {
        panic!("boom on trace")
    }
    fn stats(&self) -> BuildStats {
        BuildStats::default()
    }
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }
    fn exact_contract(&self) -> bool {
        false
    }
}

fn build_panicky(
    _: Arc<Scene>,
    pairs: &[(String, String)],
) -> Result<Box<dyn DynAccel>, SpecError> {
    if pairs.iter().any(|(k, v)| k == "at" && v == "build") {
        panic!("boom on build");
    }
    Ok(Box::new(Panicky))
}

const PANICKY: StructureInfo = StructureInfo {
    name: "panicky",
    about: "test only: panics while tracing (at=trace) or building (at=build)",
    keys: &[("at", "trace|build")],
    build: build_panicky,
};

fn register_panicky() {
    match api::register(PANICKY) {
        Ok(()) | Err(SpecError::Duplicate { .. }) => {}
        Err(e) => panic!("{e}"),
    }
}

#[test]
fn a_panicking_adapter_is_caught_and_recorded_by_validate() {
    register_panicky();
    let scene = api::scene("cornell_box").unwrap();
    let rays = api::rays(&scene, "primary", 256, 1).unwrap();
    let report = api::validate(
        &Panicky,
        "panicky",
        &scene,
        &rays,
        &api::CheckOptions::default(),
    )
    .unwrap();
    let f = report.failure.as_deref().expect("the panic is recorded");
    assert!(f.contains("boom on trace"), "{f}");
    assert!(report.comparisons.is_empty());
    let doc = serde_json::to_value(&report).unwrap();
    assert!(doc["failure"].as_str().unwrap().contains("boom on trace"));
    assert_eq!(doc["exact_contract"], false);
    let e = api::build("panicky:at=build", &scene)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("panicked while building: boom on build"), "{e}");
}

#[test]
fn a_panicking_adapter_is_recorded_by_run_and_the_run_goes_on() {
    register_panicky();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run.json");
    let (_, file) = api::run(
        &[
            "--suite",
            "ci",
            "--scene",
            "cornell_box",
            "--accel",
            "panicky",
            "panicky:at=build",
            "obvhs",
            "--rays",
            "primary",
            "shadow",
            "--count",
            "64",
            "--repeats",
            "1",
            "--no-exact",
            "--no-cache",
            "--heatmap-scenes",
        ],
        &out,
    )
    .unwrap();
    let of = |spec: &str| -> Vec<_> {
        file.records
            .iter()
            .filter(|r| r.accel.spec == spec)
            .collect()
    };
    for (spec, when) in [
        ("panicky", "tracing: boom on trace"),
        ("panicky:at=build", "building: boom on build"),
    ] {
        let recs = of(spec);
        assert_eq!(recs.len(), 2, "{spec}: one record per ray kind");
        for r in recs {
            let f = r
                .failure
                .as_deref()
                .unwrap_or_else(|| panic!("{spec}: no failure"));
            assert!(f.contains(&format!("panicked while {when}")), "{spec}: {f}");
            assert!(r.trace.is_none() && r.skipped.is_some());
        }
    }
    // The run went on: the peer after them was measured, marked as not bit-exact.
    let peer = of("obvhs");
    assert_eq!(peer.len(), 2);
    for r in peer {
        assert!(r.trace.is_some() && r.failure.is_none());
        assert!(!r.accel.exact_contract);
        assert!(r
            .agreement
            .iter()
            .all(|c| c.verdicts.agree_or_tie_fraction() > 0.99));
    }
}

#[test]
fn unknown_names_and_bad_peer_parameters_keep_clear_errors() {
    let scene = api::scene("cornell_box").unwrap();
    let e = api::build("octopus", &scene).err().unwrap().to_string();
    for name in ["kdtree", "obvhs", "bvh", "tinybvh"] {
        assert!(e.contains(name), "{e}");
    }
    let e = api::build("obvhs:preset=warp", &scene)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("very_slow") && e.contains("preset"), "{e}");
    let e = api::build("tinybvh:lay=bvh", &scene)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("layout=bvh|bvh8_cpu"), "{e}");
    let e = api::build("bvh:traversal=bfs", &scene)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("nearest|stack|flat"), "{e}");
}
