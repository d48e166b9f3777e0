//! SAH kd-tree builders: the three exact complexities build identical trees, and every tree is
//! structurally sound (references complete, splits inside cells, termination respected).

use crate::kdtree_sah_common;

use accel_core::structures::kdtree::params::{BuildAlgo, KdParams};
use accel_core::structures::kdtree::sah::build_sah;
use accel_core::structures::kdtree::BuildNode;
use accel_core::{Scene, Vec3};
use kdtree_sah_common::*;

/// Build with all three exact complexities under `params`, assert identical trees, check the
/// tree, and return it.
fn same_tree(scene: &Scene, params: &KdParams) -> BuildNode {
    let trees: Vec<BuildNode> = EXACT.iter().map(|&a| build(scene, params, a)).collect();
    assert_eq!(
        trees[0],
        trees[1],
        "{}: O(N²) and O(N log² N) trees differ ({params:?})",
        scene.name()
    );
    assert_eq!(
        trees[1],
        trees[2],
        "{}: O(N log² N) and O(N log N) trees differ ({params:?})",
        scene.name()
    );
    // `auto` below its threshold is the O(N log N) sweep.
    assert_eq!(build(scene, params, BuildAlgo::Auto), trees[2]);
    check_tree(scene, &trees[2], params);
    trees.into_iter().next().unwrap()
}

fn variants() -> Vec<KdParams> {
    let mut v = Vec::new();
    for base in [KdParams::WALD_HAVRAN, KdParams::NOTES] {
        for perfect in [true, false] {
            v.push(KdParams {
                perfect_splits: perfect,
                ..base
            });
        }
    }
    v
}

fn assert_nontrivial(scene: &Scene, tree: &BuildNode) {
    let s = summary(tree, scene.bounds());
    assert!(
        s.inner >= 3,
        "{}: expected a real tree, got {s:?}",
        scene.name()
    );
}

#[test]
fn identical_trees_random_soups() {
    for (seed, n, size) in [(1, 300, 0.05), (2, 600, 0.15), (3, 200, 0.4)] {
        let scene = soup(seed, n, size);
        for p in variants() {
            let t = same_tree(&scene, &p);
            assert_nontrivial(&scene, &t);
        }
    }
}

#[test]
fn identical_trees_closed_sphere() {
    let scene = sphere(24, 48, Vec3::new(0.5, -0.25, 2.0));
    for p in variants() {
        let t = same_tree(&scene, &p);
        assert_nontrivial(&scene, &t);
    }
}

#[test]
fn identical_trees_axis_aligned_room() {
    let scene = room();
    for p in variants() {
        let t = same_tree(&scene, &p);
        assert_nontrivial(&scene, &t);
    }
    // With every rule switched on as well.
    for p in variants() {
        same_tree(
            &scene,
            &KdParams {
                arch_rule: true,
                lookahead: true,
                empty_cutoff: true,
                ..p
            },
        );
    }
}

#[test]
fn identical_trees_real_meshes() {
    for name in ["cornell_box.obj", "bunny_lowres.obj"] {
        let Some(scene) = load(name) else { continue };
        for p in variants() {
            let t = same_tree(&scene, &p);
            assert_nontrivial(&scene, &t);
        }
    }
}

#[test]
fn identical_trees_with_rules_on_soup() {
    let scene = soup(7, 250, 0.1);
    for p in variants() {
        same_tree(
            &scene,
            &KdParams {
                arch_rule: true,
                lookahead: true,
                ..p
            },
        );
        same_tree(
            &scene,
            &KdParams {
                min_prims: 3,
                min_volume: 1e-4,
                ..p
            },
        );
    }
}

#[test]
fn perfect_splits_reduce_references() {
    // On a closed sphere, clipping the straddlers removes references a bbox test keeps.
    let scene = sphere(32, 64, Vec3::ZERO);
    let with = summary(
        &build(&scene, &KdParams::WALD_HAVRAN, BuildAlgo::SahNlogn),
        scene.bounds(),
    );
    let without = summary(
        &build(
            &scene,
            &KdParams {
                perfect_splits: false,
                ..KdParams::WALD_HAVRAN
            },
            BuildAlgo::SahNlogn,
        ),
        scene.bounds(),
    );
    assert_ne!(with.refs, without.refs);
    let cost = |p: &KdParams| {
        accel_core::structures::kdtree::sah::tree_sah_cost(
            &build(&scene, p, BuildAlgo::SahNlogn),
            &scene.bounds(),
            p.cost_traverse as f64,
            p.cost_intersect as f64,
        )
    };
    assert!(
        cost(&KdParams::WALD_HAVRAN)
            < cost(&KdParams {
                perfect_splits: false,
                ..KdParams::WALD_HAVRAN
            })
    );
}

#[test]
fn tiny_scenes() {
    let one = scene_of("one", &[[Vec3::ZERO, Vec3::X, Vec3::Y]]);
    for algo in EXACT
        .into_iter()
        .chain([BuildAlgo::Binned, BuildAlgo::Auto])
    {
        for p in variants() {
            assert_eq!(build(&one, &p, algo), BuildNode::Leaf { prims: vec![0] });
        }
    }
    // Two far-apart triangles: worth separating under the notes' cheap traversal (1 : 80; with
    // 15 : 20 the slab-shaped children cost more than the leaf's 40).
    let two = scene_of(
        "two",
        &[
            [
                Vec3::ZERO,
                Vec3::new(0.1, 0.0, 0.0),
                Vec3::new(0.0, 0.1, 0.0),
            ],
            [
                Vec3::splat(10.0),
                Vec3::new(10.1, 10.0, 10.0),
                Vec3::new(10.0, 10.1, 10.0),
            ],
        ],
    );
    for p in variants() {
        let t = same_tree(&two, &p);
        let s = summary(&t, two.bounds());
        assert_eq!(s.inner >= 1, p.cost_traverse == 1.0, "{p:?}: {t:?}");
        assert_eq!(s.refs, 2);
        check_tree(&two, &build(&two, &p, BuildAlgo::Binned), &p);
    }
    // Two identical triangles can never be separated.
    let same = scene_of(
        "same",
        &[
            [Vec3::ZERO, Vec3::X, Vec3::Y],
            [Vec3::ZERO, Vec3::X, Vec3::Y],
        ],
    );
    for p in variants() {
        let t = same_tree(&same, &p);
        check_tree(&same, &t, &p);
    }
}

#[test]
fn all_degenerate_triangles() {
    // Points and segments only: zero-area triangles in random places.
    let mut tris = Vec::new();
    for i in 0..120 {
        let x = (i as f32 * 0.37).fract();
        let y = (i as f32 * 0.73).fract();
        let a = Vec3::new(x, y, (i % 7) as f32 * 0.1);
        match i % 3 {
            0 => tris.push([a, a, a]),
            1 => tris.push([
                a,
                a + Vec3::new(0.05, 0.02, 0.0),
                a + Vec3::new(0.1, 0.04, 0.0),
            ]),
            _ => tris.push([a, a + Vec3::Z * 0.1, a]),
        }
    }
    let scene = scene_of("degenerate", &tris);
    for p in variants() {
        let t = same_tree(&scene, &p);
        check_tree(&scene, &build(&scene, &p, BuildAlgo::Binned), &p);
        assert_eq!(subtree_prims(&t).len(), 120);
    }
    // All on one line: the root cell has zero surface area, so it is a leaf.
    let line: Vec<[Vec3; 3]> = (0..10)
        .map(|i| {
            [
                Vec3::X * i as f32,
                Vec3::X * (i as f32 + 0.5),
                Vec3::X * (i as f32 + 0.25),
            ]
        })
        .collect();
    let scene = scene_of("line", &line);
    for p in variants() {
        assert_eq!(
            same_tree(&scene, &p),
            BuildNode::Leaf {
                prims: (0..10).collect()
            }
        );
    }
}

#[test]
fn all_triangles_in_one_plane() {
    // A tessellated floor z = 0.5 plus a few random triangles in the same plane: the root cell is flat.
    let mut tris = Vec::new();
    tessellated(
        Vec3::new(0.0, 0.0, 0.5),
        Vec3::new(4.0, 3.0, 0.5),
        8,
        &mut tris,
    );
    for i in 0..40 {
        let x = (i as f32 * 0.618).fract() * 4.0;
        let y = (i as f32 * 0.414).fract() * 3.0;
        tris.push([
            Vec3::new(x, y, 0.5),
            Vec3::new(x + 0.2, y, 0.5),
            Vec3::new(x, y + 0.3, 0.5),
        ]);
    }
    let scene = scene_of("plane", &tris);
    assert_eq!(scene.bounds().min.z, scene.bounds().max.z);
    for p in variants() {
        let t = same_tree(&scene, &p);
        assert_nontrivial(&scene, &t);
        walk(&t, scene.bounds(), 0, &mut |n, _, _| {
            if let BuildNode::Inner { axis, .. } = n {
                assert_ne!(*axis, 2, "no split along the flat axis");
            }
        });
    }
}

#[test]
fn max_depth_respected() {
    let scene = soup(11, 2000, 0.03);
    for d in [0u32, 1, 3, 6] {
        for algo in [BuildAlgo::SahNlogn, BuildAlgo::Binned] {
            let p = KdParams {
                max_depth: Some(d),
                ..KdParams::WALD_HAVRAN
            };
            let t = build(&scene, &p, algo);
            let s = summary(&t, scene.bounds());
            assert!(s.depth <= d, "{algo:?} depth {} > {d}", s.depth);
            if d > 0 {
                assert_eq!(
                    s.depth, d,
                    "{algo:?}: 2000 small triangles should reach depth {d}"
                );
            }
            check_tree(&scene, &t, &p);
        }
    }
    // The default 8 + 1.3·log2 N.
    let p = KdParams::WALD_HAVRAN;
    let t = build(&scene, &p, BuildAlgo::SahNlogn);
    assert!(summary(&t, scene.bounds()).depth <= p.max_depth_for(2000));
}

#[test]
fn min_volume_respected() {
    let scene = soup(12, 1500, 0.02);
    let root_vol = scene.bounds().volume() as f64;
    for frac in [0.1f32, 0.01, 0.001] {
        let p = KdParams {
            min_volume: frac,
            ..KdParams::WALD_HAVRAN
        };
        for algo in [BuildAlgo::SahNlogn, BuildAlgo::Binned] {
            let t = build(&scene, &p, algo);
            let mut inner = 0;
            walk(&t, scene.bounds(), 0, &mut |n, cell, _| {
                if matches!(n, BuildNode::Inner { .. }) {
                    inner += 1;
                    let v = (0..3)
                        .map(|a| cell.max[a] as f64 - cell.min[a] as f64)
                        .product::<f64>();
                    assert!(
                        v >= frac as f64 * root_vol,
                        "inner node with volume {v} < {frac} × root"
                    );
                }
            });
            assert!(inner > 0);
            check_tree(&scene, &t, &p);
        }
    }
    // A larger threshold gives a smaller tree.
    let n = |f: f32| {
        summary(
            &build(
                &scene,
                &KdParams {
                    min_volume: f,
                    ..KdParams::WALD_HAVRAN
                },
                BuildAlgo::SahNlogn,
            ),
            scene.bounds(),
        )
        .inner
    };
    assert!(n(0.1) < n(0.001) && n(0.001) < n(0.0));
}

#[test]
fn min_prims_respected() {
    let scene = soup(13, 800, 0.04);
    for m in [1u32, 4, 16] {
        let p = KdParams {
            min_prims: m,
            ..KdParams::WALD_HAVRAN
        };
        let t = build(&scene, &p, BuildAlgo::SahNlogn);
        walk(&t, scene.bounds(), 0, &mut |n, _, _| {
            if matches!(n, BuildNode::Inner { .. }) {
                assert!(
                    subtree_prims(n).len() > m as usize,
                    "inner node with <= {m} prims"
                );
            }
        });
        check_tree(&scene, &t, &p);
    }
}

#[test]
fn cost_termination_makes_leaf_when_cheaper() {
    // Very expensive traversal: no split pays off, the root stays a leaf.
    let scene = soup(14, 50, 0.2);
    let p = KdParams {
        cost_traverse: 1e9,
        empty_bonus: 0.0,
        ..KdParams::WALD_HAVRAN
    };
    for algo in EXACT.into_iter().chain([BuildAlgo::Binned]) {
        assert_eq!(
            build(&scene, &p, algo),
            BuildNode::Leaf {
                prims: (0..50).collect()
            }
        );
    }
    // Free traversal and small triangles: it splits.
    let p = KdParams {
        cost_traverse: 0.0,
        ..KdParams::WALD_HAVRAN
    };
    assert!(matches!(
        build(&scene, &p, BuildAlgo::SahNlogn),
        BuildNode::Inner { .. }
    ));
}

#[test]
fn naive_strategy_is_not_sah() {
    let scene = soup(15, 10, 0.1);
    assert_eq!(
        build_sah(&scene, &KdParams::NAIVE_MIDDLE),
        BuildNode::Leaf {
            prims: (0..10).collect()
        }
    );
}

#[test]
fn same_tree_for_any_thread_count() {
    // Large enough for the parallel recursion (nodes of >= 4096 primitives).
    let scene = soup(16, 20_000, 0.02);
    let mk = |threads: usize, algo: BuildAlgo| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| build(&scene, &KdParams::WALD_HAVRAN, algo))
    };
    for algo in [BuildAlgo::SahNlogn, BuildAlgo::Binned] {
        let one = mk(1, algo);
        assert_eq!(one, mk(2, algo), "{algo:?}");
        assert_eq!(one, mk(4, algo), "{algo:?}");
    }
    assert_eq!(mk(1, BuildAlgo::SahNlog2n), mk(3, BuildAlgo::SahNlogn));
}

#[test]
fn big_mesh_valid_and_complexities_agree() {
    // The O(N log² N) and O(N log N) builds agree on a 69k-triangle scan too (O(N²) is too slow here).
    let Some(scene) = load("stanford_bunny.obj") else {
        return;
    };
    let p = KdParams::WALD_HAVRAN;
    let a = build(&scene, &p, BuildAlgo::SahNlog2n);
    let b = build(&scene, &p, BuildAlgo::SahNlogn);
    assert_eq!(a, b);
    let refs: Vec<u32> = subtree_prims(&b);
    assert_eq!(refs.len(), scene.num_triangles());
}

#[test]
fn identical_trees_fuzz_scenes_and_params() {
    // Random small scenes (half of them on a 1/8 grid, so planes coincide, and some triangles
    // flattened into axis planes) under random rule combinations: the three complexities agree,
    // and exact and binned trees pass the structural checks.
    use rand::{Rng, SeedableRng};
    let mut r = rand_pcg::Pcg32::seed_from_u64(99);
    for it in 0..400 {
        let n = r.gen_range(1..100);
        let grid = r.gen_bool(0.5);
        let mut tris = Vec::new();
        for _ in 0..n {
            let c = Vec3::new(
                r.gen_range(0.0..1.0f32),
                r.gen_range(0.0..1.0),
                r.gen_range(0.0..1.0),
            );
            let s = r.gen_range(0.01..0.5f32);
            let mut v = || {
                let p = c + Vec3::new(r.gen_range(-s..s), r.gen_range(-s..s), r.gen_range(-s..s));
                if grid {
                    (p * 8.0).round() / 8.0
                } else {
                    p
                }
            };
            let mut t = [v(), v(), v()];
            let flat = r.gen_range(0..6);
            if flat < 3 {
                let x = t[0][flat];
                t.iter_mut().for_each(|q| q[flat] = x);
            }
            tris.push(t);
        }
        let scene = scene_of("fuzz", &tris);
        let base = if r.gen_bool(0.5) {
            KdParams::WALD_HAVRAN
        } else {
            KdParams::NOTES
        };
        let p = KdParams {
            perfect_splits: r.gen_bool(0.5),
            empty_cutoff: r.gen_bool(0.5),
            arch_rule: r.gen_bool(0.5),
            lookahead: r.gen_bool(0.3),
            min_prims: r.gen_range(1..4),
            min_volume: if r.gen_bool(0.2) { 0.001 } else { 0.0 },
            max_depth: if r.gen_bool(0.2) {
                Some(r.gen_range(0..10))
            } else {
                None
            },
            ..base
        };
        let trees: Vec<BuildNode> = EXACT.iter().map(|&a| build(&scene, &p, a)).collect();
        assert_eq!(trees[0], trees[1], "case {it}: {p:?}");
        assert_eq!(trees[1], trees[2], "case {it}: {p:?}");
        check_tree(&scene, &trees[2], &p);
        check_tree(&scene, &build(&scene, &p, BuildAlgo::Binned), &p);
    }
}
