//! Validation C for the quadtree: against Embree (robust and fast) on the extruded walls of every
//! 2-D generator, every ray kind in the plane z = 0; and the 3-D brute force on the extrusion
//! against the 2-D brute force (the wall kernel), which ties the 2-D reference to the 3-D one.

use crate::common;

use accel_core::rays::{generate, RayKind};
use accel_core::structures::bruteforce::{BruteForce, BruteForceParams};
use accel_core::structures::bruteforce2d::{SegmentBruteForce, SegmentBruteForceParams};
use accel_core::structures::quadtree::{Placement, QuadParams, QuadTree};
use accel_core::{Build, Scene, Watertight};
use common::compare;
use oracle::embree::{EmbreeDevice, EmbreeScene, Quality};
use std::sync::Arc;

const SCENES: [&str; 4] = [
    "segments2d:n=3000,seed=3",
    "segments2d:n=500,seed=4,size=0.3",
    "floorplan2d:rooms=64,seed=1",
    "cluster2d:n=2000,ratio=500,seed=1",
];

fn device() -> EmbreeDevice {
    EmbreeDevice::new(&common::high()).expect("Embree device")
}

fn scene(spec: &str) -> Arc<Scene> {
    Arc::new(accel_core::procedural::generate(spec).unwrap_or_else(|e| panic!("{spec}: {e}")))
}

#[test]
fn quadtree_agrees_with_embree_on_extruded_walls() {
    let dev = device();
    for spec in SCENES {
        let s = scene(spec);
        let bf2 = SegmentBruteForce::build(s.clone(), &SegmentBruteForceParams::default()).unwrap();
        let robust = EmbreeScene::build(&dev, &s, Quality::High, true).unwrap();
        let fast = EmbreeScene::build(&dev, &s, Quality::High, false).unwrap();
        for placement in [Placement::Leaves, Placement::Inner] {
            let q = QuadTree::build(
                s.clone(),
                &QuadParams {
                    placement,
                    ..QuadParams::default()
                },
            )
            .unwrap();
            for kind in RayKind::ALL {
                let rays = generate(kind, &s, 4000, 7, &bf2).unwrap();
                for (ename, e) in [("embree-robust", &robust), ("embree", &fast)] {
                    let c = compare(ename, &s, &rays, &q, e);
                    assert_eq!(c.verdicts.total(), 4000);
                    let f = c.verdicts.agree_or_tie_fraction();
                    let bar = if ename == "embree-robust" {
                        0.9999
                    } else {
                        0.999
                    };
                    assert!(
                        f >= bar,
                        "{spec} {placement:?} {kind:?} vs {ename}: {f} {:?} worst {:?}",
                        c.verdicts,
                        c.worst.first()
                    );
                }
            }
        }
    }
}

#[test]
fn three_d_brute_force_on_the_extrusion_matches_the_wall_kernel() {
    for spec in [
        "segments2d:n=800,seed=5",
        "floorplan2d:rooms=25,seed=2",
        "cluster2d:n=600,ratio=100",
    ] {
        let s = scene(spec);
        let bf2 = SegmentBruteForce::build(s.clone(), &SegmentBruteForceParams::default()).unwrap();
        let bf3 = BruteForce::<Watertight>::build(s.clone(), &BruteForceParams::default()).unwrap();
        for kind in RayKind::ALL {
            let rays = generate(kind, &s, 3000, 3, &bf2).unwrap();
            let c = compare("bruteforce2d", &s, &rays, &bf3, &bf2);
            let v = &c.verdicts;
            assert!(
                v.false_hit + v.false_miss + v.t_mismatch == 0 && v.agree_or_tie_fraction() == 1.0,
                "{spec} {kind:?}: {v:?} worst {:?}",
                c.worst.first()
            );
        }
    }
}
