//! Every kd-tree construction × traversal variant against brute force with the same kernel:
//! identical t bits, primitive and barycentrics, on procedural scenes and shared meshes.

use crate::kdtree_support;

use accel_core::structures::kdtree::params::{AxisRule, BuildAlgo, SplitPos};
use accel_core::structures::kdtree::{build_tree, CompactLayout, KdParams, KdTree, WideLayout};
use accel_core::Accel;
use accel_core::{MollerTrumbore, Ray, Scene, Watertight};
use kdtree_support::*;
use std::sync::Arc;

/// Every naive build configuration.
fn naive_configs() -> Vec<(String, KdParams)> {
    let mut v = Vec::new();
    for axis in [AxisRule::RoundRobin, AxisRule::Longest] {
        for split in [SplitPos::Middle, SplitPos::Median] {
            for perfect in [false, true] {
                let p = KdParams {
                    build: BuildAlgo::Naive,
                    axis,
                    split,
                    perfect_splits: perfect,
                    ..KdParams::default()
                };
                v.push((format!("naive {axis:?} {split:?} perfect={perfect}"), p));
            }
        }
    }
    v
}

/// The SAH builds (kdsah's builders; the traversal must be exact on their trees too), with the
/// notes' and Wald & Havran's costs and the optional rules. `n2` adds the O(N²) reference.
fn sah_configs(n2: bool) -> Vec<(String, KdParams)> {
    let wh = KdParams::WALD_HAVRAN;
    let mut v = vec![
        (
            "sah_nlogn".to_string(),
            KdParams {
                build: BuildAlgo::SahNlogn,
                ..wh
            },
        ),
        (
            "sah_nlog2n".to_string(),
            KdParams {
                build: BuildAlgo::SahNlog2n,
                ..wh
            },
        ),
        (
            "binned bins=8".to_string(),
            KdParams {
                build: BuildAlgo::Binned,
                bins: 8,
                ..wh
            },
        ),
        (
            "auto threshold=64".to_string(),
            KdParams {
                build: BuildAlgo::Auto,
                auto_threshold: 64,
                ..wh
            },
        ),
        (
            "notes sah_nlogn".to_string(),
            KdParams {
                build: BuildAlgo::SahNlogn,
                ..KdParams::NOTES
            },
        ),
        (
            "sah_nlogn perfect=false".to_string(),
            KdParams {
                build: BuildAlgo::SahNlogn,
                perfect_splits: false,
                ..wh
            },
        ),
        (
            "sah_nlogn arch lookahead empty_cutoff".to_string(),
            KdParams {
                build: BuildAlgo::SahNlogn,
                arch_rule: true,
                lookahead: true,
                empty_cutoff: true,
                ..wh
            },
        ),
    ];
    if n2 {
        v.push((
            "sah_n2".to_string(),
            KdParams {
                build: BuildAlgo::SahN2,
                ..wh
            },
        ));
    }
    v
}

/// Check every config × kernel × layout × query option on `scene` with `n` rays; the tree of each
/// config is built once and validated once.
fn sweep(scene: &Arc<Scene>, n: usize, seed: u64, configs: &[(String, KdParams)]) {
    let rays: Vec<Ray> = rays(scene, n, seed);
    let mt = brute::<MollerTrumbore>(scene, &rays);
    let wt = brute::<Watertight>(scene, &rays);
    let hits = wt.iter().filter(|h| h.is_some()).count();
    assert!(
        hits > n / 10,
        "{}: only {hits} of {n} rays hit; the test would prove little",
        scene.name()
    );
    for (name, p) in configs {
        let label = format!("{} {name}", scene.name());
        let t0 = std::time::Instant::now();
        let tree = build_tree(scene, p).unwrap_or_else(|e| panic!("{label}: {e}"));
        let t1 = t0.elapsed();
        let kd =
            KdTree::<Watertight, CompactLayout>::from_build_node(scene.clone(), p, tree.clone())
                .unwrap();
        Accel::validate(&kd).unwrap_or_else(|e| panic!("{label}: validate: {e}"));
        let t2 = t0.elapsed();
        flatten_and_check::<MollerTrumbore, CompactLayout>(scene, p, &tree, &rays, &mt, &label);
        flatten_and_check::<MollerTrumbore, WideLayout>(scene, p, &tree, &rays, &mt, &label);
        flatten_and_check::<Watertight, CompactLayout>(scene, p, &tree, &rays, &wt, &label);
        flatten_and_check::<Watertight, WideLayout>(scene, p, &tree, &rays, &wt, &label);
        eprintln!(
            "{label}: build {t1:?}, validate {:?}, queries {:?}",
            t2 - t1,
            t0.elapsed() - t2
        );
    }
}

#[test]
fn naive_random_soup() {
    sweep(&soup(300, 1), 1000, 11, &naive_configs());
}

#[test]
fn naive_closed_sphere() {
    sweep(
        &sphere(16, 24, glam::Vec3::new(0.25, -0.5, 3.0)),
        1000,
        12,
        &naive_configs(),
    );
}

#[test]
fn naive_box_room_with_planes_in_split_planes() {
    sweep(&box_room(), 1500, 13, &naive_configs());
}

#[test]
fn naive_grid_of_axis_aligned_quads() {
    sweep(&quad_grid(), 1500, 14, &naive_configs());
}

#[test]
fn naive_cornell_box() {
    if let Some(s) = mesh("cornell_box.obj") {
        sweep(&s, 1500, 15, &naive_configs());
    }
}

#[test]
fn naive_bunny_lowres() {
    if let Some(s) = mesh("bunny_lowres.obj") {
        sweep(&s, 200, 16, &naive_configs());
    }
}

#[test]
fn naive_architectural_interior_staircase() {
    if let Some(s) = mesh("staircase2.obj") {
        // Middle splits (median trees of this mesh are deep and slow to check).
        let c = naive_configs();
        sweep(&s, 120, 17, &[c[0].clone(), c[5].clone()]);
    }
}

#[test]
fn sah_random_soup() {
    sweep(&soup(300, 2), 800, 31, &sah_configs(true));
}

#[test]
fn sah_closed_sphere() {
    sweep(
        &sphere(16, 24, glam::Vec3::new(-0.25, 0.5, -3.0)),
        800,
        32,
        &sah_configs(true),
    );
}

#[test]
fn sah_box_room_with_planes_in_split_planes() {
    sweep(&box_room(), 1000, 33, &sah_configs(true));
}

#[test]
fn sah_grid_of_axis_aligned_quads() {
    sweep(&quad_grid(), 1000, 34, &sah_configs(true));
}

#[test]
fn sah_cornell_box() {
    if let Some(s) = mesh("cornell_box.obj") {
        sweep(&s, 1000, 35, &sah_configs(true));
    }
}

#[test]
fn sah_bunny_lowres() {
    if let Some(s) = mesh("bunny_lowres.obj") {
        sweep(&s, 200, 36, &sah_configs(false));
    }
}

#[test]
fn sah_architectural_interior_sponza() {
    if let Some(s) = mesh("sponza_dabrovic.obj") {
        let c = sah_configs(false);
        sweep(&s, 60, 37, &[c[0].clone(), c[2].clone()]);
    }
}

#[test]
fn registry_specs_against_registry_bruteforce() {
    // The CLI path: `kdtree:key=value,...` through the registry, compared with `bruteforce`.
    let scene = box_room();
    let rays = rays(&scene, 600, 38);
    for kernel in ["mt", "watertight"] {
        let bf = accel_core::registry::build_spec(
            &format!("bruteforce:kernel={kernel}").parse().unwrap(),
            scene.clone(),
        )
        .unwrap();
        let mut want = vec![None; rays.len()];
        bf.intersect_batch(&rays, &mut want);
        for spec in [
            "kdtree",
            "kdtree:split=median,axis=longest",
            "kdtree:build=binned,bins=32",
            "kdtree:preset=notes,layout=wide,traversal=recursive",
            "kdtree:build=naive,shadow=stackless,mailbox=true",
            "kdtree:preset=naive,axis=round_robin,perfect=false,layout=wide,shadow=stackless",
            "kdtree:traversal=quad,shadow=quad",
            "kdtree:layout=wide,traversal=quad,shadow=quad,mailbox=true",
        ] {
            let spec = format!(
                "{spec}{}kernel={kernel}",
                if spec.contains(':') { "," } else { ":" }
            );
            let kd = accel_core::registry::build_spec(&spec.parse().unwrap(), scene.clone())
                .unwrap_or_else(|e| panic!("{spec}: {e}"));
            kd.validate().unwrap_or_else(|e| panic!("{spec}: {e}"));
            let mut got = vec![None; rays.len()];
            kd.intersect_batch(&rays, &mut got);
            let mut any = vec![false; rays.len()];
            kd.occluded_batch(&rays, &mut any);
            for i in 0..rays.len() {
                assert!(
                    hits_equal(&got[i], &want[i]),
                    "{spec}: ray {i} {} got {:?} want {:?}",
                    rays[i].to_hex(),
                    got[i],
                    want[i]
                );
                assert_eq!(any[i], want[i].is_some(), "{spec}: ray {i} occluded");
            }
            let mut counts = vec![accel_core::Counts::default(); rays.len()];
            kd.intersect_counted(&rays, &mut got, &mut counts);
            assert!(
                counts
                    .iter()
                    .zip(&want)
                    .all(|(c, w)| w.is_none() || (c.leaves > 0 && c.prims > 0)),
                "{spec}: a hit without a leaf visit"
            );
        }
    }
}
