//! The peers (obvhs, bvh, tinybvh) against brute force by tolerance on procedural scenes and three
//! meshes of ../shared/scenes (≥ 99.99 % agree + tie for every ray kind), and tinybvh's scalar
//! layout on the original Stanford bunny: the false misses of its absolute determinant cutoff,
//! expected, tagged and named by the caveat, gone on the same mesh scaled ×100.

use accel_bench::api;
use accel_core::{Scene, Vec3};
use std::path::PathBuf;
use std::sync::Arc;

fn shared(name: &str) -> PathBuf {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/scenes")
        .join(name);
    assert!(
        p.is_file(),
        "shared scene {} is missing: tests need ../shared/scenes beside the repository",
        p.display()
    );
    p
}

fn opts() -> api::CheckOptions {
    api::CheckOptions {
        bruteforce: true,
        ..api::CheckOptions::default()
    }
}

/// Every ray kind of `spec` on `scene`: agree + tie against brute force (and both Embree modes)
/// of at least 99.99 %, the record marked as not bit-exact.
fn agrees(spec: &str, scene: &Arc<Scene>, count: usize) {
    let accel = api::build(spec, scene).unwrap();
    for kind in ["primary", "diffuse", "shadow"] {
        let rays = api::rays(scene, kind, count, 3).unwrap();
        let r = api::validate(accel.as_ref(), spec, scene, &rays, &opts()).unwrap();
        assert!(r.failure.is_none(), "{spec}: {:?}", r.failure);
        assert!(!r.exact_contract, "{spec}: a peer has no exact contract");
        for c in &r.comparisons {
            let f = c.verdicts.agree_or_tie_fraction();
            assert!(
                f >= 0.9999,
                "{spec} on {} {kind}: {:.4} % agree+tie against {} ({:?})",
                scene.name(),
                100.0 * f,
                c.reference,
                c.verdicts
            );
        }
        assert!(r.comparison("bruteforce").is_some());
    }
}

const SPECS: &[&str] = &[
    "obvhs",
    "obvhs:preset=fastest",
    "obvhs:preset=very_slow",
    "obvhs:layout=bvh2",
    "bvh",
    "bvh:traversal=stack",
    "bvh:traversal=flat",
    "tinybvh",
    "tinybvh:build=hq",
];

#[test]
fn peers_agree_with_brute_force_on_procedural_scenes() {
    for scene in [
        "sphere:tris=4000",
        "soup:n=3000,seed=2",
        "rooms_4x4",
        "cornell_box",
    ] {
        let scene = api::scene(scene).unwrap();
        for spec in SPECS.iter().chain(&["tinybvh:layout=bvh"]) {
            agrees(spec, &scene, 1200);
        }
    }
}

#[test]
fn peers_agree_with_brute_force_on_three_meshes() {
    for mesh in ["teapot.obj", "fandisk.obj", "sponza_dabrovic.obj"] {
        let scene = api::scene(shared(mesh).to_str().unwrap()).unwrap();
        for spec in ["obvhs", "obvhs:layout=bvh2", "bvh", "tinybvh"] {
            agrees(spec, &scene, 600);
        }
    }
}

#[test]
fn tinybvh_scalar_layout_misses_real_hits_on_the_original_bunny() {
    let bunny = api::scene(shared("stanford_bunny.obj").to_str().unwrap()).unwrap();
    let accel = api::build("tinybvh:layout=bvh", &bunny).unwrap();
    let caveat = accel.caveat().expect("the scalar layout states its caveat");
    assert!(
        caveat.contains("1e-6") && caveat.contains("stanford_bunny"),
        "{caveat}"
    );
    let rays = api::rays(&bunny, "primary", 1000, 1).unwrap();
    let r = api::validate(accel.as_ref(), "tinybvh:layout=bvh", &bunny, &rays, &opts()).unwrap();
    assert_eq!(r.caveat.as_deref(), Some(caveat.as_str()));
    for c in &r.comparisons {
        // Expected: a large share of real hits is missed (or answered by a farther triangle
        // behind the skipped one), every one of them a disagreement the harness shows with tags.
        let v = &c.verdicts;
        assert!(
            v.false_miss + v.t_mismatch > v.total() / 10,
            "{}: {v:?}",
            c.reference
        );
        assert_eq!(v.false_hit, 0, "{}: {v:?}", c.reference);
        // Shown, not hidden: counted by tag, the worst rays kept with their replayable hex.
        assert!(!c.tags.is_empty() && !c.worst.is_empty(), "{}", c.reference);
    }
    // The SIMD layout on the same rays has no such cutoff.
    let wide = api::build("tinybvh:layout=bvh8_cpu", &bunny).unwrap();
    let w = api::validate(wide.as_ref(), "tinybvh", &bunny, &rays, &opts()).unwrap();
    assert!(w.worst_agree_or_tie() >= 0.9999, "{:?}", w.comparisons);
    // The same mesh scaled ×100: det grows 10⁴-fold and the scalar layout agrees.
    let big = Arc::new(
        Scene::new(
            "stanford_bunny_x100",
            bunny
                .positions()
                .iter()
                .map(|p| *p * 100.0)
                .collect::<Vec<Vec3>>(),
            bunny.indices().to_vec(),
        )
        .unwrap(),
    );
    let accel = api::build("tinybvh:layout=bvh", &big).unwrap();
    let rays = api::rays(&big, "primary", 1000, 1).unwrap();
    let r = api::validate(accel.as_ref(), "tinybvh:layout=bvh", &big, &rays, &opts()).unwrap();
    assert!(r.worst_agree_or_tie() >= 0.9999, "{:?}", r.comparisons);
}
