//! Property tests (proptest) on small random scenes and rays: every structure is bit-exact against
//! brute force with its kernel (closest and any hit), and the exact reference is below every
//! kernel hit and close to both kernels on well-conditioned hits. Failing seeds are kept under
//! `proptest-regressions/` (commit them).

use crate::kdtree_support;

use accel_core::crosscheck::{default_specs, spec_string, Answers};
use accel_core::exact::{self, Exact};
use accel_core::ulp::ulp_distance;
use accel_core::{Kernel, MollerTrumbore, Ray, Scene, Vec3, Watertight};
use kdtree_support::{brute, build_named};
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use std::sync::Arc;

/// A coordinate: mostly on a coarse grid (so vertices, edges and planes coincide, as in real
/// meshes and in split planes), sometimes any value in [-4, 4].
fn coord() -> impl Strategy<Value = f32> {
    prop_oneof![
        3 => (-8i32..=8).prop_map(|i| i as f32 * 0.5),
        1 => -4.0f32..4.0,
    ]
}

fn point() -> impl Strategy<Value = Vec3> {
    (coord(), coord(), coord()).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

fn scene() -> impl Strategy<Value = Arc<Scene>> {
    prop::collection::vec((point(), point(), point()), 1..24).prop_map(|tris| {
        let positions = tris.iter().flat_map(|&(a, b, c)| [a, b, c]).collect();
        let indices = (0..tris.len() as u32)
            .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
            .collect();
        Arc::new(Scene::new("prop", positions, indices).unwrap())
    })
}

/// A direction: a grid vector (axis-parallel ones with signed zeros included) or any.
fn direction() -> impl Strategy<Value = Vec3> {
    let zero = prop_oneof![Just(0.0f32), Just(-0.0f32)];
    prop_oneof![
        2 => (-2i32..=2, -2i32..=2, -2i32..=2)
            .prop_filter("non-zero", |d| *d != (0, 0, 0))
            .prop_map(|(x, y, z)| Vec3::new(x as f32, y as f32, z as f32)),
        1 => (0usize..3, any::<bool>(), zero.clone(), zero)
            .prop_map(|(axis, neg, z1, z2)| {
                let mut d = Vec3::new(z1, z2, z1);
                d[axis] = if neg { -1.0 } else { 1.0 };
                d
            }),
        1 => (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0)
            .prop_filter("non-zero", |d| *d != (0.0, 0.0, 0.0))
            .prop_map(|(x, y, z)| Vec3::new(x, y, z)),
    ]
}

fn rays() -> impl Strategy<Value = Vec<Ray>> {
    let t_max = prop_oneof![3 => Just(f32::INFINITY), 1 => 0.5f32..8.0];
    prop::collection::vec(
        (point(), direction(), t_max).prop_map(|(o, d, t)| Ray::new(o, d, 0.0, t)),
        1..24,
    )
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        // `crates/accel-core/proptest-regressions/properties.txt` (cargo runs tests in the crate
        // folder); its first seed is the kd-tree sign mutant's failure
        // (`structures::kdtree::mutant`).
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "proptest-regressions/properties.txt",
        ))),
        ..ProptestConfig::default()
    })]

    /// Every structure of a correctness run (both kernels, the variants) answers both queries
    /// exactly as brute force with its kernel.
    #[test]
    fn structures_are_bit_exact(scene in scene(), rays in rays()) {
        let mt = Answers { closest: brute::<MollerTrumbore>(&scene, &rays), any: vec![] };
        let wt = Answers { closest: brute::<Watertight>(&scene, &rays), any: vec![] };
        for spec in default_specs() {
            let name = spec_string(&spec);
            let reference = if name.ends_with("kernel=mt") { &mt } else { &wt };
            let reference = Answers {
                any: reference.closest.iter().map(Option::is_some).collect(),
                closest: reference.closest.clone(),
            };
            let got = Answers::of(build_named(&name, &scene).as_ref(), &rays);
            let diff = reference.first_difference(&got);
            prop_assert!(
                diff.is_none(),
                "{name}: {:?} on ray {}: got {:?}, brute force {:?}",
                diff,
                rays[diff.unwrap().0].to_hex(),
                got.closest[diff.unwrap().0],
                reference.closest[diff.unwrap().0]
            );
        }
    }

    /// The exact closest hit is never behind a triangle either kernel hits, if exact hits that
    /// triangle too; and exact's any-hit answer agrees with its closest hit.
    #[test]
    fn exact_is_closest(scene in scene(), rays in rays()) {
        let ex = Exact::new(scene.clone());
        let kernels = [brute::<MollerTrumbore>(&scene, &rays), brute::<Watertight>(&scene, &rays)];
        for (i, ray) in rays.iter().enumerate() {
            let best = ex.closest(ray);
            prop_assert_eq!(ex.any(ray), best.is_some(), "ray {}", ray.to_hex());
            for h in kernels.iter().filter_map(|k| k[i]) {
                if let Some((t, _, _)) = exact::triangle(ray, &scene.triangle(h.prim as usize)) {
                    let b = best.expect("exact hits a triangle but finds no closest hit");
                    prop_assert!(b.t <= t, "ray {}: exact closest {} > exact t {} of {}", ray.to_hex(), b.t, t, h.prim);
                }
            }
        }
    }

    /// A ray aimed strictly inside a well-shaped triangle (barycentrics ≥ 0.2), not grazing it,
    /// is hit by both kernels and by exact, with t within 4 ulps of exact.
    #[test]
    fn interior_hits_agree_with_exact(
        a in point(), b in point(), c in point(),
        u in 0.2f64..0.4, v in 0.2f64..0.4,
        from in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0),
        dist in 0.5f64..20.0,
    ) {
        let tri = [a, b, c];
        let (e1, e2) = ((b - a).as_dvec3(), (c - a).as_dvec3());
        let n = e1.cross(e2);
        let longest = e1.length().max(e2.length()).max((e2 - e1).length());
        prop_assume!(n.length() > 0.1 * longest * longest);
        let target = a.as_dvec3() + e1 * u + e2 * v;
        let off = glam::DVec3::new(from.0, from.1, from.2);
        prop_assume!(off.length() > 0.1);
        let dir = off.normalize();
        prop_assume!(dir.dot(n).abs() > 0.3 * n.length());
        let ray = Ray::new((target - dir * dist).as_vec3(), dir.as_vec3(), 0.0, f32::INFINITY);
        let (t_exact, _, _) = exact::triangle(&ray, &tri).expect("exact hits the interior");
        for (name, hit) in [
            ("mt", MollerTrumbore::intersect(&MollerTrumbore::prepare(&ray), &tri, 0.0, f32::INFINITY)),
            ("watertight", Watertight::intersect(&Watertight::prepare(&ray), &tri, 0.0, f32::INFINITY)),
        ] {
            let (t, _, _) = hit.unwrap_or_else(|| panic!("{name} misses {}", ray.to_hex()));
            prop_assert!(ulp_distance(t, t_exact) <= 4, "{name}: t {t} vs exact {t_exact}");
        }
    }
}
