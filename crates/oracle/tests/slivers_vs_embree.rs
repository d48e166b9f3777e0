//! Issue #7's defect, as a regression test: secondary rays leaving long thin triangles. With the
//! f32 plane equation both kernels reported hits on the ray's own sliver at t ≈ 1e-4 whose exact t
//! is behind the origin (1.8 % of diffuse rays against Embree robust). Every structure, both
//! kernels: no hit that Embree robust misses at a distance below 1e-2 (a self-hit), and agreement
//! with Embree robust on at least 99.9 % of rays (what remains are rays within an ulp of a sliver's
//! long edge, where either answer is right). Against the exact reference: no structure reports a
//! hit whose exact t lies outside the ray's interval on the ray's own sliver (no self-hit), while
//! Embree fast does on this scene — the exact reference tells the two apart.

use accel_core::accel::par_intersect;
use accel_core::rays::{generate, RayKind};
use accel_core::{AccelSpec, DynAccel, Scene};
use oracle::compare::{compare_closest, Tolerance};
use oracle::embree::{EmbreeConfig, EmbreeDevice, EmbreeScene, Quality};
use std::sync::Arc;

#[test]
fn no_self_hits_on_slivers() {
    let scene: Arc<Scene> =
        Arc::new(accel_core::procedural::generate("slivers:n=8000,seed=2").expect("scene"));
    let dev = EmbreeDevice::new(&EmbreeConfig {
        isa: "avx2".into(),
        threads: 1,
        quality: Quality::High,
        robust: true,
    })
    .expect("Embree device");
    let robust = EmbreeScene::build(&dev, &scene, Quality::High, true).expect("Embree scene");
    let gen = accel_core::registry::build_spec(&"kdtree".parse().unwrap(), scene.clone()).unwrap();
    let rays = generate(RayKind::Diffuse, &scene, 6000, 3, gen.as_ref()).expect("rays");
    let theirs = par_intersect(&robust, &rays.rays);
    let exact = accel_core::exact::Exact::new(scene.clone());
    let truth = accel_core::exact::trace_closest(&exact, &rays.rays);
    let origins = rays.origins.as_deref();
    assert_eq!(origins.map(|o| o.len()), Some(rays.rays.len()));
    let figures = |answers: &[Option<accel_core::Hit>]| {
        accel_core::exact::closest_figures(&scene, &rays.rays, origins, answers, &truth)
    };
    let fast = EmbreeScene::build(&dev, &scene, Quality::High, false).expect("Embree scene");
    let embree_fast = figures(&par_intersect(&fast, &rays.rays));
    assert!(
        embree_fast.self_hit > 0,
        "Embree fast self-hits on these slivers: {embree_fast:?}"
    );
    assert_eq!(figures(&theirs).self_hit, 0, "Embree robust does not");
    for spec in [
        "bruteforce",
        "bruteforce:kernel=mt",
        "kdtree",
        "kdtree:kernel=mt",
        "grid",
        "rgrid",
        "octree",
    ] {
        let s: AccelSpec = spec.parse().unwrap();
        let acc: Box<dyn DynAccel> = accel_core::registry::build_spec(&s, scene.clone()).unwrap();
        let ours = par_intersect(acc.as_ref(), &rays.rays);
        let self_hits = ours
            .iter()
            .zip(&theirs)
            .filter(|(o, t)| t.is_none() && o.is_some_and(|h| h.t < 1e-2))
            .count();
        assert_eq!(self_hits, 0, "{spec}: {self_hits} self-hits on slivers");
        let f = figures(&ours);
        assert_eq!(
            (f.self_hit, f.secondary_rays),
            (0, rays.rays.len() as u64),
            "{spec}: self-hits against exact {f:?}"
        );
        assert!(
            f.error_rate < 1e-3,
            "{spec}: wrong answers against exact {f:?}"
        );
        let c = compare_closest(
            "embree-robust",
            &scene,
            &rays.rays,
            &ours,
            &theirs,
            &Tolerance::for_scene(&scene),
        );
        assert!(
            c.verdicts.agree_or_tie_fraction() >= 0.999,
            "{spec}: agree+tie {:.5} against Embree robust: {:?}",
            c.verdicts.agree_or_tie_fraction(),
            c.verdicts
        );
    }
}
