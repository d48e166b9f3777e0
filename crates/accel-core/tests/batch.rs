//! The batch contract (issue #23): a structure's batch answers (`DynAccel::intersect_batch`,
//! `occluded_batch` and their counted forms, which call `Accel::closest_many` and friends) have
//! the bits of its single-ray answers, for every default spec and variant of
//! `crosscheck::default_specs` (both kernels) and brute force, on procedural scenes and a mesh,
//! with rays that are not well formed mixed into the batch (the facade's guard answers them
//! and passes the runs between them on), batch lengths that are not multiples of 4 or 8, and
//! per-ray counters equal to the counters of each ray traced alone.

use crate::kdtree_support;

use accel_core::crosscheck::{default_specs, identical};
use accel_core::registry::build_spec;
use accel_core::{AccelSpec, BuildError, Counts, DynAccel, Hit, Ray, Scene, SpecError, Vec3};
use kdtree_support::*;
use std::sync::Arc;

/// What the output slices hold before a query writes them: a query that leaves an answer
/// unwritten fails the comparison.
const SENTINEL: Hit = Hit {
    t: -1.0,
    prim: u32::MAX,
    u: -1.0,
    v: -1.0,
};

/// Rays that no structure may trace: NaN and infinite components, a zero direction, an empty or
/// reversed interval.
fn ill_formed(scene: &Scene) -> Vec<Ray> {
    let c = scene.bounds().center();
    vec![
        Ray::new(Vec3::new(f32::NAN, c.y, c.z), Vec3::X, 0.0, f32::INFINITY),
        Ray::new(c, Vec3::new(0.0, f32::INFINITY, 0.0), 0.0, f32::INFINITY),
        Ray::new(c, Vec3::ZERO, 0.0, f32::INFINITY),
        Ray::new(c, Vec3::Y, 2.0, 1.0),
        Ray::new(c, Vec3::Z, f32::NAN, 1.0),
    ]
}

/// `n` random rays with the ill-formed ones spliced in at the start, in the middle, in a run of
/// two, and at the end.
fn mixed(scene: &Scene, n: usize, seed: u64) -> Vec<Ray> {
    let mut v = rays(scene, n, seed);
    let bad = ill_formed(scene);
    let at = [0, n / 3, n / 3 + 1, (2 * n) / 3, v.len()];
    for (k, (&i, r)) in at.iter().zip(bad).enumerate().rev() {
        v.insert((i + k).min(v.len()), r);
    }
    v
}

/// Each ray alone through the facade (a batch of one): the single-ray answers.
fn one_by_one(a: &dyn DynAccel, rays: &[Ray]) -> (Vec<Option<Hit>>, Vec<bool>, Vec<Counts>) {
    let mut hits = vec![None; rays.len()];
    let mut any = vec![false; rays.len()];
    let mut counts = vec![Counts::default(); rays.len()];
    for i in 0..rays.len() {
        a.intersect_counted(&rays[i..i + 1], &mut hits[i..i + 1], &mut counts[i..i + 1]);
        a.occluded_batch(&rays[i..i + 1], &mut any[i..i + 1]);
    }
    (hits, any, counts)
}

/// Every batch query of `a` on `rays`, whole and in chunks of 8, 7 and 3, against the single-ray
/// answers.
fn check(a: &dyn DynAccel, rays: &[Ray], label: &str) {
    let (want, want_any, want_counts) = one_by_one(a, rays);
    for (i, r) in rays.iter().enumerate() {
        if !r.is_well_formed() {
            assert!(
                want[i].is_none() && !want_any[i],
                "{label}: ray {i} is not well formed"
            );
        }
    }
    for chunk in [rays.len(), 8, 7, 3] {
        let mut hits = vec![Some(SENTINEL); rays.len()];
        let mut any = vec![true; rays.len()];
        let mut counted = vec![Some(SENTINEL); rays.len()];
        let mut counts = vec![Counts::default(); rays.len()];
        let mut any_counted = vec![true; rays.len()];
        let mut any_counts = vec![Counts::default(); rays.len()];
        for (k, r) in rays.chunks(chunk).enumerate() {
            let s = k * chunk..k * chunk + r.len();
            a.intersect_batch(r, &mut hits[s.clone()]);
            a.occluded_batch(r, &mut any[s.clone()]);
            a.intersect_counted(r, &mut counted[s.clone()], &mut counts[s.clone()]);
            a.occluded_counted(r, &mut any_counted[s.clone()], &mut any_counts[s]);
        }
        for i in 0..rays.len() {
            let ctx = || format!("{label}, chunks of {chunk}: ray {i} {}", rays[i].to_hex());
            assert!(
                identical(&hits[i], &want[i]),
                "{}: batch {:?}, alone {:?}",
                ctx(),
                hits[i],
                want[i]
            );
            assert!(identical(&counted[i], &want[i]), "{}: counted batch", ctx());
            assert_eq!(any[i], want_any[i], "{}: any-hit batch", ctx());
            assert_eq!(any_counted[i], want_any[i], "{}: counted any-hit", ctx());
            assert_eq!(counts[i], want_counts[i], "{}: counters", ctx());
        }
    }
}

/// Brute force and every default spec of the correctness run (both kernels), built over `scene`;
/// a spec that does not apply to the scene is skipped.
fn structures(scene: &Arc<Scene>) -> Vec<(String, Box<dyn DynAccel>)> {
    let mut specs = default_specs();
    specs.push("bruteforce".parse::<AccelSpec>().unwrap());
    specs.push("bruteforce:kernel=mt".parse::<AccelSpec>().unwrap());
    specs
        .into_iter()
        .filter_map(|s| match build_spec(&s, scene.clone()) {
            Ok(a) => Some((s.to_string(), a)),
            Err(SpecError::Build {
                error: BuildError::NotApplicable(_),
                ..
            }) => None,
            Err(e) => panic!("{s}: {e}"),
        })
        .collect()
}

#[test]
fn batch_answers_equal_single_ray_answers_on_procedural_scenes() {
    for spec in [
        "soup:n=600,seed=5",
        "sphere:tris=800",
        "stadium:ratio=100,tris=800",
    ] {
        let s = procedural(spec);
        let rays = mixed(&s, 203, 17);
        for (name, a) in structures(&s) {
            check(a.as_ref(), &rays, &format!("{spec} {name}"));
        }
    }
}

#[test]
fn batch_answers_equal_single_ray_answers_on_a_mesh_and_the_lattice() {
    let mut scenes = vec![grid_lattice()];
    scenes.extend(mesh("bunny_lowres.obj"));
    for s in scenes {
        let mut rays = mixed(&s, 150, 18);
        rays.extend(lattice_rays().into_iter().take(101));
        for (name, a) in structures(&s) {
            check(a.as_ref(), &rays, &format!("{} {name}", s.name()));
        }
    }
}

#[test]
fn a_batch_of_only_ill_formed_rays_and_an_empty_batch() {
    let s = procedural("soup:n=200,seed=6");
    for (name, a) in structures(&s) {
        let bad = ill_formed(&s);
        let mut hits = vec![Some(SENTINEL); bad.len()];
        let mut any = vec![true; bad.len()];
        a.intersect_batch(&bad, &mut hits);
        a.occluded_batch(&bad, &mut any);
        assert!(hits.iter().all(|h| h.is_none()), "{name}: {hits:?}");
        assert!(any.iter().all(|h| !h), "{name}: {any:?}");
        a.intersect_batch(&[], &mut []);
        a.occluded_batch(&[], &mut []);
    }
}
