//! The uniform grid against brute force with the same kernel, bit for bit: every option on the
//! procedural scenes and shared meshes, named boundary cases on a lattice scene whose cell
//! planes are integers, bad parameters, statistics and the registry round trip.

use crate::kdtree_support;

use accel_core::rays::{generate as gen_rays, RayKind};
use accel_core::structures::grid::{Grid, GridParams};
use accel_core::{Build, Ray, Scene, Vec3, Watertight};
use kdtree_support::*;
use std::sync::Arc;

/// Every option, with both kernels appended by `check_specs`.
const SPECS: &[&str] = &[
    "grid",
    "grid:density=0.3",
    "grid:density=8",
    "grid:res=1x1x1",
    "grid:res=7x3x5",
    "grid:exact_overlap=false",
    "grid:mailbox=false",
    "grid:copy=false,mailbox=true",
];

#[test]
fn every_option_on_procedural_scenes() {
    check_specs_on_test_scenes(SPECS, 360, 11);
}

/// Surface-born rays (diffuse, shadow) as the benchmarks trace them, plus adversarial ones.
fn mesh_rays(s: &Arc<Scene>, n: usize) -> Vec<Ray> {
    let tracer = build_named("grid", s);
    let mut v = rays(s, n, 21);
    for kind in [RayKind::Primary, RayKind::Diffuse, RayKind::Shadow] {
        v.extend(gen_rays(kind, s, n / 2, 3, tracer.as_ref()).unwrap().rays);
    }
    v
}

#[test]
fn meshes_stadium_teapot_and_interior() {
    for (name, n) in [("stadium_teapot.obj", 240), ("sponza_dabrovic.obj", 120)] {
        let Some(s) = mesh(name) else { continue };
        let r = mesh_rays(&s, n);
        check_specs(
            &s,
            &["grid", "grid:exact_overlap=false,mailbox=true,density=6"],
            &r,
            name,
        );
    }
}

#[test]
fn lattice_boundaries() {
    // res=4x4x4: planes at 0,1,2,3,4 exactly: rays through grid vertices and cell corners,
    // lying in cell faces, axis-parallel with ±0, origins on box faces and outside, triangles in
    // cell faces, hits one ulp past a cell exit.
    let s = grid_lattice();
    let r = lattice_rays();
    check_specs(
        &s,
        &[
            "grid:res=4x4x4",
            "grid:res=4x4x4,mailbox=false",
            "grid:res=8x4x2,exact_overlap=false",
            "grid:res=1x1x1",
            "grid:res=4x1x1",
        ],
        &r,
        "lattice",
    );
    let g = Grid::<Watertight>::build(
        s,
        &GridParams {
            res: Some([4, 4, 4]),
            ..Default::default()
        },
    )
    .unwrap();
    let p = g.data().level_planes(&g.data().levels[0]);
    assert_eq!(
        p[0],
        &[0.0, 1.0, 2.0, 3.0, 4.0],
        "lattice planes must be the integers"
    );
}

#[test]
fn flat_scene_all_in_one_plane() {
    let mut m = Mesh::default();
    let mut r = rng(4);
    use rand::Rng;
    for _ in 0..300 {
        let c = Vec3::new(r.gen_range(0.0..4.0), r.gen_range(0.0..4.0), 1.0);
        let d = |r: &mut rand_pcg::Pcg64| {
            Vec3::new(r.gen_range(-0.3..0.3), r.gen_range(-0.3..0.3), 0.0)
        };
        let (a, b) = (d(&mut r), d(&mut r));
        m.tri(c, c + a, c + b);
    }
    let s = m.scene("flat");
    let mut rs = rays(&s, 300, 5);
    // In the plane (z component ±0) and grazing it.
    for i in 0..100 {
        let o = Vec3::new(-1.0, i as f32 * 0.04, 1.0);
        let dz = if i % 2 == 0 { 0.0 } else { -0.0 };
        rs.push(Ray::new(
            o,
            Vec3::new(1.0, 0.37 * (i % 5) as f32, dz),
            0.0,
            f32::INFINITY,
        ));
        rs.push(Ray::new(
            o + Vec3::Z,
            Vec3::new(1.0, 0.2, -0.25),
            0.0,
            f32::INFINITY,
        ));
    }
    check_specs(
        &s,
        &["grid", "grid:density=20", "grid:res=5x5x1"],
        &rs,
        "flat",
    );
    let g = build_named("grid", &s);
    assert_eq!(g.params()["cells"][2], 1, "a flat box gets one cell across");
}

#[test]
fn stats_count_cells_and_references() {
    let s = procedural("sphere:tris=2000");
    let exact = Grid::<Watertight>::build(s.clone(), &GridParams::default()).unwrap();
    let loose = Grid::<Watertight>::build(
        s.clone(),
        &GridParams {
            exact_overlap: false,
            ..Default::default()
        },
    )
    .unwrap();
    for g in [&exact, &loose] {
        let st = accel_core::Accel::stats(g);
        let r = g.resolution();
        assert_eq!(st.nodes, r.iter().map(|&x| x as u64).product::<u64>());
        assert_eq!(st.leaves, st.nodes);
        assert!(st.empty_leaves > 0 && st.empty_leaves < st.nodes);
        assert!(st.references >= s.num_triangles() as u64);
        assert_eq!(st.max_depth, 1);
        assert!(st.bytes > 0);
    }
    let (a, b) = (
        accel_core::Accel::stats(&exact),
        accel_core::Accel::stats(&loose),
    );
    assert!(
        a.references < b.references,
        "exact overlap saves references: {} vs {}",
        a.references,
        b.references
    );
    // About density·N cells.
    let n = s.num_triangles() as f64;
    assert!(
        (a.nodes as f64) > 0.5 * 2.0 * n && (a.nodes as f64) < 2.0 * 2.0 * n,
        "{}",
        a.nodes
    );
}

#[test]
fn bad_parameters_are_clear_errors() {
    let s = soup(50, 1);
    let cases: &[(&str, &str)] = &[
        ("grid:density=0", "density"),
        ("grid:density=-1", "density"),
        ("grid:density=NaN", "density"),
        ("grid:density=inf", "density"),
        ("grid:res=0x4x4", "res"),
        ("grid:res=4x4", "NXxNYxNZ"),
        ("grid:res=100000x1x1", "res"),
        ("grid:res=axbxc", "res"),
        ("grid:exact_overlap=maybe", "true|false"),
        ("grid:mailbox=2", "true|false"),
        ("grid:kernel=fast", "mt|watertight"),
        ("grid:mem_limit=0", "mem_limit"),
        ("grid:colour=red", "valid parameters"),
        ("grid:res=65536x65536x65536", "u32"),
        ("grid:res=2000x2000x1000", "mem_limit"),
        ("grid:res=512x512x512,mem_limit=64", "MiB"),
        ("grid:density=10000,mem_limit=1", "MiB"),
    ];
    assert_refused(cases, &s);
}

#[test]
fn registry_round_trip() {
    let s = soup(200, 2);
    assert_params_round_trip::<GridParams>(
        "grid",
        &[
            "grid:density=2",
            "grid:res=3x4x5,mailbox=true",
            "grid:kernel=mt,exact_overlap=false",
        ],
        &s,
    );
    let p = build_named("grid:res=3x4x5", &s).params();
    assert_eq!(p["cells"], serde_json::json!([3, 4, 5]));
}
