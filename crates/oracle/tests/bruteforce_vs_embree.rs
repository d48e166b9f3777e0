//! Validation C for the references themselves, once per Embree version (`embree4::…`,
//! `embree3::…`): brute force (both kernels) against Embree fast and robust on every procedural
//! generator and on meshes of ../shared/scenes, every ray kind; and a wrong answer detected.

use crate::common;

use accel_core::accel::par_intersect;
use accel_core::rays::{generate, RayKind};
use accel_core::structures::bruteforce::{BruteForce, BruteForceParams};
use accel_core::{Build, DynAccel, KernelKind, MollerTrumbore, Scene, Watertight};
use common::{compare, device, high, shared_scene, Version};
use oracle::compare::{compare_closest, Comparison, Tolerance};
use oracle::embree::Quality;
use oracle::rtc::{self, Device};
use std::sync::Arc;

for_each_version!(
    every_procedural_generator,
    shared_meshes,
    a_wrong_answer_is_detected
);

/// Rays per ray kind.
const COUNT: usize = 1000;
/// The bar of the watertight kernel: no ray of [`COUNT`] may disagree (the 99.99 %).
const WATERTIGHT_BAR: f64 = 0.9999;
/// The bar of Möller–Trumbore, and of the adversarial slivers (Embree robust's widened test
/// accepts rays within an ulp of a sliver's long edge that the watertight kernel misses: 1 of
/// 2000 primary rays there, measured with 2000 rays per kind): 99.9 %. A traversal bug or a wrong kernel fails either by far.
const LOOSE_BAR: f64 = 0.999;

/// Brute force with the watertight kernel, and Möller–Trumbore unless `slivers`, against Embree
/// robust, and fast unless `slivers` (Embree fast self-hits on slivers: its own documented
/// weakness, issue #387; `slivers_vs_embree` looks at those). Every ray is classified; each
/// comparison must reach its bar.
fn check<A: Version>(dev: &Device<A>, scene: Scene, slivers: bool) {
    let scene = Arc::new(scene);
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
    let mut ours: Vec<(&str, &dyn DynAccel, f64)> = vec![("watertight", &wt, WATERTIGHT_BAR)];
    let mut refs = vec![rtc::Scene::build(dev, &scene, Quality::High, true).unwrap()];
    if slivers {
        ours[0].2 = LOOSE_BAR;
    } else {
        ours.push(("mt", &mt, LOOSE_BAR));
        refs.push(rtc::Scene::build(dev, &scene, Quality::High, false).unwrap());
    }
    // Secondary rays start at primary hits found by the kd-tree (brute force as the generator
    // takes minutes on the sparse slivers, where most candidate primary rays miss).
    let gen = accel_core::registry::build_spec(&"kdtree".parse().unwrap(), scene.clone()).unwrap();
    for kind in [
        RayKind::Primary,
        RayKind::Shadow,
        RayKind::Diffuse,
        RayKind::Random,
    ] {
        let rays = generate(kind, &scene, COUNT, 7, gen.as_ref())
            .unwrap_or_else(|e| panic!("{}: {kind:?}: {e}", scene.name()));
        assert_eq!(rays.rays.len(), COUNT);
        for &(kname, tracer, bar) in &ours {
            for e in &refs {
                let ename = accel_core::Accel::name(e);
                let c = compare(&ename, &scene, &rays, tracer, e);
                assert_eq!(c.verdicts.total(), COUNT as u64, "every ray is classified");
                assert_agreement(
                    &format!("{} {kind:?} {kname} vs {ename}", scene.name()),
                    &c,
                    bar,
                );
            }
        }
    }
}

fn assert_agreement(what: &str, c: &Comparison, bar: f64) {
    let f = c.verdicts.agree_or_tie_fraction();
    assert!(
        f >= bar,
        "{what}: agree+tie {f:.6} {:?} worst {:?}",
        c.verdicts,
        c.worst.first()
    );
}

fn every_procedural_generator<A: Version>() {
    let Some(dev) = device::<A>("bruteforce_procedural", &high()) else {
        return;
    };
    for g in accel_core::procedural::generators() {
        let spec = match g.name {
            "sphere" => "sphere:tris=4000",
            "soup" => "soup:n=1500,seed=3",
            "stadium" => "stadium:ratio=200",
            other => other,
        };
        let scene =
            accel_core::procedural::generate(spec).unwrap_or_else(|e| panic!("{spec}: {e}"));
        check(&dev, scene, g.name == "slivers");
    }
}

fn shared_meshes<A: Version>() {
    let Some(dev) = device::<A>("bruteforce_meshes", &high()) else {
        return;
    };
    for name in [
        "cornell_box.obj",
        "bunny_lowres.obj",
        "teapot.obj",
        "fandisk.obj",
    ] {
        check(&dev, shared_scene(name), false);
    }
}

fn a_wrong_answer_is_detected<A: Version>() {
    let Some(dev) = device::<A>("wrong_answer", &high()) else {
        return;
    };
    // The comparison must be able to fail: drop every other triangle from our side.
    let scene = Arc::new(shared_scene("bunny_lowres.obj"));
    let half: Vec<[u32; 3]> = scene.indices().iter().step_by(2).copied().collect();
    let broken = Arc::new(Scene::new("half", scene.positions().to_vec(), half).unwrap());
    let full =
        BruteForce::<Watertight>::build(scene.clone(), &BruteForceParams::default()).unwrap();
    let halfbf = BruteForce::<Watertight>::build(broken, &BruteForceParams::default()).unwrap();
    let e = rtc::Scene::build(&dev, &scene, Quality::High, false).unwrap();
    let rays = generate(RayKind::Primary, &scene, 2000, 1, &full).unwrap();
    let c = compare_closest(
        A::NAMES[0],
        &scene,
        &rays.rays,
        &par_intersect(&halfbf, &rays.rays),
        &par_intersect(&e, &rays.rays),
        &Tolerance::for_scene(&scene),
    );
    assert!(
        c.verdicts.false_miss + c.verdicts.t_mismatch > 100,
        "{:?}",
        c.verdicts
    );
}
