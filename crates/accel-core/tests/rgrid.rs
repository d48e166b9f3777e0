//! The recursive grid against brute force with the same kernel, bit for bit: every option
//! (max_prims / max_depth / density variants, exact overlap, mailbox, copy, both kernels) on the
//! procedural scenes, shared meshes and the lattice boundary scene; bad parameters, statistics
//! and the registry round trip.

use crate::kdtree_support;

use accel_core::rays::{generate as gen_rays, RayKind};
use accel_core::structures::rgrid::{RGrid, RGridParams};
use accel_core::{Accel, Build, Watertight};
use kdtree_support::*;

const SPECS: &[&str] = &[
    "rgrid",
    "rgrid:max_prims=1,max_depth=4",
    "rgrid:max_prims=2,max_depth=2,density=0.5",
    "rgrid:density=4,max_prims=4",
    "rgrid:top_density=0.1,density=3,max_prims=2",
    "rgrid:max_depth=1",
    "rgrid:exact_overlap=false,max_prims=3",
    "rgrid:mailbox=false,max_prims=2",
    "rgrid:copy=false,density=0.2,max_prims=1,max_depth=6",
];

#[test]
fn every_option_on_procedural_scenes() {
    check_specs_on_test_scenes(SPECS, 300, 13);
}

#[test]
fn meshes_stadium_teapot_and_interior() {
    for (name, n) in [("stadium_teapot.obj", 200), ("staircase2.obj", 120)] {
        let Some(s) = mesh(name) else { continue };
        let tracer = build_named("rgrid", &s);
        let mut r = rays(&s, n, 22);
        for kind in [RayKind::Primary, RayKind::Diffuse, RayKind::Shadow] {
            r.extend(gen_rays(kind, &s, n / 2, 4, tracer.as_ref()).unwrap().rays);
        }
        check_specs(
            &s,
            &[
                "rgrid",
                "rgrid:max_prims=2,max_depth=4,mailbox=true,exact_overlap=false",
            ],
            &r,
            name,
        );
    }
}

#[test]
fn lattice_boundaries() {
    let s = grid_lattice();
    check_specs(
        &s,
        &[
            "rgrid:max_prims=1,max_depth=3",
            "rgrid:density=0.1,max_prims=1,max_depth=5",
            "rgrid:density=30,max_prims=1,max_depth=2",
        ],
        &lattice_rays(),
        "lattice",
    );
}

#[test]
fn stats_levels_and_sub_grids() {
    let s = procedural("stadium:ratio=100,tris=3000");
    let flat = RGrid::<Watertight>::build(
        s.clone(),
        &RGridParams {
            max_depth: 1,
            ..Default::default()
        },
    )
    .unwrap();
    let st = flat.stats();
    assert_eq!(st.max_depth, 1);
    assert_eq!(st.leaves, st.nodes, "one level: every cell is a leaf");
    let deep = RGrid::<Watertight>::build(
        s.clone(),
        &RGridParams {
            max_prims: 2,
            max_depth: 3,
            ..Default::default()
        },
    )
    .unwrap();
    let sd = deep.stats();
    assert!(sd.max_depth >= 2 && sd.max_depth <= 3, "{}", sd.max_depth);
    let levels = &deep.data().levels;
    assert!(levels.len() > 1);
    let cells: u64 = levels.iter().map(|l| l.cell_count()).sum();
    assert_eq!(sd.nodes, cells, "nodes count the cells of every level");
    assert_eq!(
        sd.nodes - sd.leaves,
        levels.len() as u64 - 1,
        "one inner cell per sub-grid"
    );
    assert!(sd.mean_leaf_depth > 1.0);
    deep.validate().unwrap();
    // The teapot's crowded cells get sub-grids: the fullest leaf holds fewer references.
    let fullest = |g: &RGrid<Watertight>| {
        let d = g.data();
        (0..d.offsets.len() - 1)
            .filter(|&c| d.sub_of(c as u32).is_none())
            .map(|c| d.offsets[c + 1] - d.offsets[c])
            .max()
            .unwrap()
    };
    assert!(
        fullest(&deep) < fullest(&flat),
        "{} vs {}",
        fullest(&deep),
        fullest(&flat)
    );
}

#[test]
fn bad_parameters_are_clear_errors() {
    let s = soup(60, 1);
    let cases: &[(&str, &str)] = &[
        ("rgrid:density=0", "density"),
        ("rgrid:density=-2", "density"),
        ("rgrid:density=nan", "density"),
        ("rgrid:top_density=0", "top_density"),
        ("rgrid:max_prims=0", "max_prims"),
        ("rgrid:max_prims=-1", "max_prims"),
        ("rgrid:max_depth=0", "1..=16"),
        ("rgrid:max_depth=17", "1..=16"),
        ("rgrid:max_depth=4294967296", "max_depth"),
        ("rgrid:mailbox=perhaps", "true|false"),
        ("rgrid:kernel=simd", "mt|watertight"),
        ("rgrid:res=4x4x4", "valid parameters"),
        ("rgrid:top_density=10000,mem_limit=1", "MiB"),
    ];
    assert_refused(cases, &s);
}

#[test]
fn registry_round_trip() {
    let s = soup(300, 2);
    assert_params_round_trip::<RGridParams>(
        "rgrid",
        &[
            "rgrid:density=2",
            "rgrid:max_prims=2,max_depth=4",
            "rgrid:kernel=mt,mailbox=true",
        ],
        &s,
    );
}

/// A scene a few ulps across far from the origin (found by the fuzzer: 46 s for 676 triangles):
/// cells narrower than the fat width would each hold every triangle, so the resolution is capped
/// by the fat width and the build stays tiny; the answers are still brute force's.
#[test]
fn tiny_scene_far_from_the_origin_is_not_subdivided_below_the_fat_width() {
    let base = soup(400, 11);
    let p: Vec<accel_core::Vec3> = base
        .positions()
        .iter()
        .map(|v| *v * 0.3 + accel_core::Vec3::splat(4.0e6))
        .collect();
    let s = std::sync::Arc::new(accel_core::Scene::new("far", p, base.indices().to_vec()).unwrap());
    let g = RGrid::<Watertight>::build(s.clone(), &RGridParams::default()).unwrap();
    assert!(
        g.stats().nodes <= 64,
        "cells narrower than the fat width: {:?}",
        g.stats()
    );
    check_specs(
        &s,
        &["rgrid", "rgrid:max_depth=3,max_prims=2", "grid"],
        &rays(&s, 300, 4),
        "far",
    );
}
