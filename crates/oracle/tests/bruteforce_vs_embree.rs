//! Validation C for the reference itself: brute force (both kernels) against Embree fast and
//! robust on every procedural generator and on meshes of ../shared/scenes, every ray kind.

use accel_core::accel::{par_intersect, par_occluded};
use accel_core::rays::{generate, RayKind};
use accel_core::structures::bruteforce::{BruteForce, BruteForceParams};
use accel_core::{Build, DynAccel, KernelKind, MollerTrumbore, Scene, Watertight};
use oracle::compare::{compare_any, compare_closest, Comparison, Tolerance};
use oracle::embree::{EmbreeConfig, EmbreeDevice, EmbreeScene, Quality};
use std::path::PathBuf;
use std::sync::Arc;

fn shared_scene(name: &str) -> Option<Scene> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/scenes")
        .join(name);
    if !p.exists() {
        panic!(
            "shared scene {} is missing: tests need ../shared/scenes beside the repository",
            p.display()
        );
    }
    Some(accel_core::obj::load_obj(&p).unwrap_or_else(|e| panic!("{e}")))
}

fn device() -> EmbreeDevice {
    EmbreeDevice::new(&EmbreeConfig {
        isa: "avx2".into(),
        threads: 1,
        quality: Quality::High,
        robust: false,
    })
    .expect("Embree device")
}

/// Compare brute force with both kernels against Embree fast and robust; return the comparisons.
fn check(scene: Scene, count: usize) -> Vec<(String, Comparison)> {
    let scene = Arc::new(scene);
    let dev = device();
    let tol = Tolerance::for_scene(&scene);
    let wt = BruteForce::<Watertight>::build(
        scene.clone(),
        &BruteForceParams {
            kernel: KernelKind::Watertight,
        },
    )
    .unwrap();
    let mt = BruteForce::<MollerTrumbore>::build(
        scene.clone(),
        &BruteForceParams {
            kernel: KernelKind::MollerTrumbore,
        },
    )
    .unwrap();
    let fast = EmbreeScene::build(&dev, &scene, Quality::High, false).unwrap();
    let robust = EmbreeScene::build(&dev, &scene, Quality::High, true).unwrap();
    let mut out = Vec::new();
    for kind in [
        RayKind::Primary,
        RayKind::Shadow,
        RayKind::Diffuse,
        RayKind::Random,
    ] {
        let rays = generate(kind, &scene, count, 7, &wt)
            .unwrap_or_else(|e| panic!("{}: {kind:?}: {e}", scene.name()));
        assert_eq!(rays.rays.len(), count);
        for (kname, ours) in [
            ("watertight", &wt as &dyn DynAccel),
            ("mt", &mt as &dyn DynAccel),
        ] {
            for (ename, e) in [("embree", &fast), ("embree-robust", &robust)] {
                let c = if rays.any_hit {
                    compare_any(
                        ename,
                        &rays.rays,
                        &par_occluded(ours, &rays.rays),
                        &par_occluded(e, &rays.rays),
                    )
                } else {
                    compare_closest(
                        ename,
                        &scene,
                        &rays.rays,
                        &par_intersect(ours, &rays.rays),
                        &par_intersect(e, &rays.rays),
                        &tol,
                    )
                };
                assert_eq!(c.verdicts.total(), count as u64, "every ray is classified");
                out.push((format!("{} {kind:?} {kname} vs {ename}", scene.name()), c));
            }
        }
    }
    out
}

/// The bar: at least 99.9 % agree-or-tie on these small sets (the CLI acceptance is 99.99 % on
/// 20 000 rays), and no ray unclassified. A traversal bug or a wrong kernel fails this by far.
fn assert_agreement(results: &[(String, Comparison)]) {
    for (what, c) in results {
        let f = c.verdicts.agree_or_tie_fraction();
        assert!(
            f >= 0.999,
            "{what}: agree+tie {:.5} {:?} worst {:?}",
            f,
            c.verdicts,
            c.worst.first()
        );
    }
}

#[test]
fn every_procedural_generator() {
    for g in accel_core::procedural::generators() {
        let spec = match g.name {
            "sphere" => "sphere:tris=4000",
            "soup" => "soup:n=1500,seed=3",
            "stadium" => "stadium:ratio=200",
            "rooms" => "rooms",
            // Embree fast self-hits on slivers (its own documented weakness, issue #387), so the
            // fast-mode bar of this test does not apply; slivers_vs_embree checks them against
            // Embree robust.
            "slivers" => continue,
            other => other,
        };
        let scene =
            accel_core::procedural::generate(spec).unwrap_or_else(|e| panic!("{spec}: {e}"));
        assert_agreement(&check(scene, 1500));
    }
}

#[test]
fn shared_meshes() {
    for name in [
        "cornell_box.obj",
        "bunny_lowres.obj",
        "teapot.obj",
        "fandisk.obj",
    ] {
        let scene = shared_scene(name).unwrap();
        assert_agreement(&check(scene, 1500));
    }
}

#[test]
fn a_wrong_answer_is_detected() {
    // The comparison must be able to fail: drop every other triangle from our side.
    let scene = Arc::new(shared_scene("bunny_lowres.obj").unwrap());
    let half: Vec<[u32; 3]> = scene.indices().iter().step_by(2).copied().collect();
    let broken = Arc::new(Scene::new("half", scene.positions().to_vec(), half).unwrap());
    let wt_full =
        BruteForce::<Watertight>::build(scene.clone(), &BruteForceParams::default()).unwrap();
    let wt_half = BruteForce::<Watertight>::build(broken, &BruteForceParams::default()).unwrap();
    let dev = device();
    let e = EmbreeScene::build(&dev, &scene, Quality::High, false).unwrap();
    let rays = generate(RayKind::Primary, &scene, 2000, 1, &wt_full).unwrap();
    let c = compare_closest(
        "embree",
        &scene,
        &rays.rays,
        &par_intersect(&wt_half, &rays.rays),
        &par_intersect(&e, &rays.rays),
        &Tolerance::for_scene(&scene),
    );
    assert!(
        c.verdicts.false_miss + c.verdicts.t_mismatch > 100,
        "{:?}",
        c.verdicts
    );
}
