//! Mutation test of the fuzzer: the kd-tree with the mutant sign rule
//! (`accel_core::structures::kdtree::mutant::SignByComparison`, near/far decided by `d < 0.0`,
//! counting `-0.0` as positive), registered through the library API as `kdtree_mutant`. The
//! fuzzer must catch it within 200 cases of a fixed seed, shrink it to a repro of at most 4
//! triangles, and `replay` must reproduce it. The kd-tree runs with Wald & Havran's preset: its
//! deep trees split even a scene of two to four triangles, where the default `fast` preset makes
//! one leaf (no plane, so nothing for the mutant to get wrong) and the shrinker could not go below
//! about six triangles. The real kd-tree passes the same run (`fuzz_cli`'s clean runs, and
//! `the_real_kdtree_passes_the_same_run` below), so what is caught is the mutation.

use accel_bench::api;
use accel_core::kernel::{KernelKind, MollerTrumbore, Watertight};
use accel_core::spec::{ParamSet, SpecError};
use accel_core::structures::kdtree::mutant::SignByComparison;
use accel_core::structures::kdtree::{CompactLayout, KdParams, KdTree};
use accel_core::{Build, DynAccel, Scene};
use std::path::Path;
use std::process::ExitCode;
use std::sync::{Arc, Once};

/// The mutant kd-tree (compact layout, either kernel) from a spec's pairs.
fn build_mutant(
    scene: Arc<Scene>,
    pairs: &[(String, String)],
) -> Result<Box<dyn DynAccel>, SpecError> {
    let p = KdParams::from_spec(pairs)?;
    let err = |e| SpecError::Build {
        structure: "kdtree_mutant".into(),
        error: e,
    };
    Ok(match p.kernel {
        KernelKind::MollerTrumbore => Box::new(
            KdTree::<MollerTrumbore, SignByComparison<CompactLayout>>::build(scene, &p)
                .map_err(err)?,
        ),
        KernelKind::Watertight => Box::new(
            KdTree::<Watertight, SignByComparison<CompactLayout>>::build(scene, &p).map_err(err)?,
        ),
    })
}

fn register_mutant() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        api::register(api::StructureInfo {
            name: "kdtree_mutant",
            about: "the kd-tree with the mutant near/far sign rule d < 0.0 (mutation test)",
            keys: KdParams::KEYS,
            build: build_mutant,
        })
        .expect("register kdtree_mutant");
    });
}

/// `fuzz --cases 200 --seed 1 --accel SPEC --no-embree --out DIR`.
fn fuzz(spec: &str, out: &Path) -> api::FuzzOutcome {
    api::fuzz(&[
        "--cases",
        "200",
        "--seed",
        "1",
        "--accel",
        spec,
        "--no-embree",
        "--out",
        out.to_str().unwrap(),
    ])
    .unwrap()
}

#[test]
fn fuzz_catches_and_shrinks_the_kdtree_mutant() {
    register_mutant();
    let dir = tempfile::tempdir().unwrap();
    let run = fuzz("kdtree_mutant:preset=wald_havran", dir.path());
    assert_eq!(run.code, ExitCode::from(1), "fuzz must fail");
    let summary = run.summary.expect("the summary");
    let mismatches: u64 = summary["structures"]
        .as_object()
        .unwrap()
        .iter()
        .filter(|(k, _)| k.starts_with("kdtree_mutant"))
        .map(|(_, v)| v["mismatches"].as_u64().unwrap())
        .sum();
    assert!(mismatches > 0, "{summary}");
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
    assert!(!repros.is_empty(), "no bit-exact repro written: {summary}");
    let smallest = repros.iter().map(|p| (triangles(p), p)).min().unwrap();
    assert!(
        smallest.0 <= 4,
        "shrunk to {} triangles: {}",
        smallest.0,
        smallest.1.display()
    );
    // Exit code 1 is `replay`'s "REPRODUCES" for a bit-exact repro (0: it does not).
    let code = api::replay(&["--no-embree", smallest.1.to_str().unwrap()]).unwrap();
    assert_eq!(code, ExitCode::from(1), "replay must reproduce");
}

#[test]
fn the_real_kdtree_passes_the_same_run() {
    let dir = tempfile::tempdir().unwrap();
    let run = fuzz("kdtree:preset=wald_havran", dir.path());
    assert_eq!(
        run.code,
        ExitCode::SUCCESS,
        "the real kd-tree: {:?}",
        run.summary
    );
}

fn triangles(p: &Path) -> usize {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    assert_eq!(v["class"], "bit_exact");
    v["triangles"].as_array().unwrap().len()
}
