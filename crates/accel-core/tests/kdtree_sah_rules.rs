//! The SAH builder's extra rules (empty-space cut-off, architecture rule, look-ahead) and the
//! binned approximation.

use crate::kdtree_sah_common;

use accel_core::structures::kdtree::clip::clipped_bounds;
use accel_core::structures::kdtree::params::{BuildAlgo, KdParams};
use accel_core::structures::kdtree::sah::{tree_sah_cost, EMPTY_CUTOFF_FRACTION};
use accel_core::structures::kdtree::BuildNode;
use accel_core::{Aabb, Scene, Vec3};
use kdtree_sah_common::*;

fn cost(scene: &Scene, tree: &BuildNode, p: &KdParams) -> f64 {
    tree_sah_cost(
        tree,
        &scene.bounds(),
        p.cost_traverse as f64,
        p.cost_intersect as f64,
    )
}

/// Many small triangles in `[lo, lo + 1]^3`.
fn cluster(lo: Vec3, seed: u64, n: usize, out: &mut Vec<[Vec3; 3]>) {
    let s = soup(seed, n, 0.05);
    for i in 0..s.num_triangles() {
        let t = s.triangle(i);
        // The soup lies in about [-0.05, 1.05]^3: squeeze it into [0.05, 0.95] and shift.
        out.push(t.map(|v| lo + Vec3::splat(0.05) + v.clamp(Vec3::ZERO, Vec3::ONE) * 0.9));
    }
}

fn two_clusters() -> Scene {
    let mut t = Vec::new();
    cluster(Vec3::ZERO, 1, 200, &mut t);
    cluster(Vec3::splat(9.0), 2, 200, &mut t);
    scene_of("two_clusters", &t)
}

fn volume(c: &Aabb) -> f64 {
    (0..3).map(|a| c.max[a] as f64 - c.min[a] as f64).product()
}

#[test]
fn empty_cutoff_makes_big_empty_leaf_and_always_cuts_first() {
    let scene = two_clusters();
    let tris = scene.triangle_soup();
    let root_vol = volume(&scene.bounds());
    for base in [KdParams::NOTES, KdParams::WALD_HAVRAN] {
        let p = KdParams {
            empty_cutoff: true,
            ..base
        };
        for algo in [BuildAlgo::SahNlogn, BuildAlgo::Binned] {
            let t = build(&scene, &p, algo);
            check_tree(&scene, &t, &p);
            let mut biggest_empty: f64 = 0.0;
            let mut cuts = 0;
            walk(&t, scene.bounds(), 0, &mut |n, cell, _| match n {
                BuildNode::Leaf { prims } if prims.is_empty() => {
                    biggest_empty = biggest_empty.max(volume(cell))
                }
                BuildNode::Inner {
                    axis,
                    split,
                    children,
                } => {
                    // Where the primitives leave a slab of more than the cut-off fraction empty at a
                    // cell side, the node must be such a cut: one child an empty leaf, the plane
                    // at the primitives' bound.
                    let prims = subtree_prims(n);
                    let u = prims.iter().fold(Aabb::EMPTY, |b, &q| {
                        b.union(clipped_bounds(&tris[q as usize], cell))
                    });
                    let slack = EMPTY_CUTOFF_FRACTION + 0.01;
                    let must_cut = (0..3).any(|a| {
                        let e = cell.max[a] as f64 - cell.min[a] as f64;
                        e > 0.0
                            && (((u.min[a] - cell.min[a]) as f64 / e >= slack
                                && u.min[a] < cell.max[a])
                                || ((cell.max[a] - u.max[a]) as f64 / e >= slack
                                    && u.max[a] > cell.min[a]))
                    });
                    let empty_child = children
                        .iter()
                        .any(|c| matches!(c, BuildNode::Leaf { prims } if prims.is_empty()));
                    if must_cut {
                        assert!(empty_child, "{algo:?}: node {cell:?} with empty slab around {u:?} split at {axis}:{split}");
                        let a = *axis as usize;
                        assert!(
                            *split == u.min[a] || *split == u.max[a],
                            "cut not at the primitives' bound"
                        );
                        cuts += 1;
                    }
                }
                _ => {}
            });
            assert!(
                cuts >= 4,
                "{algo:?}: expected several empty cut-offs, got {cuts}"
            );
            assert!(
                biggest_empty >= 0.5 * root_vol,
                "{algo:?}: biggest empty leaf {biggest_empty} of {root_vol}"
            );
        }
    }
}

#[test]
fn empty_cutoff_changes_the_tree() {
    // Under 15 : 20 costs without a bonus, the SAH alone does not cut every 10% slab; the rule does.
    let scene = two_clusters();
    let p = KdParams {
        empty_bonus: 0.0,
        ..KdParams::WALD_HAVRAN
    };
    let off = build(&scene, &p, BuildAlgo::SahNlogn);
    let on = build(
        &scene,
        &KdParams {
            empty_cutoff: true,
            ..p
        },
        BuildAlgo::SahNlogn,
    );
    assert_ne!(off, on);
    assert!(summary(&on, scene.bounds()).empty > summary(&off, scene.bounds()).empty);
}

/// A room `[0,10] × [0,4] × [0,8]` with a wall in the plane x = 6: full (covering the whole
/// cross-section), with a door, or half covered by doubled triangles (area sum equal to the
/// cross-section but not covering it). Returns the scene and the wall's triangle ids.
fn room_with_wall(kind: &str) -> (Scene, Vec<u32>) {
    let mut t = Vec::new();
    box_faces(Vec3::ZERO, Vec3::new(10.0, 4.0, 8.0), 2, &mut t);
    cluster(Vec3::new(2.0, 0.5, 3.0), 3, 60, &mut t);
    cluster(Vec3::new(8.0, 2.0, 5.0), 4, 60, &mut t);
    let first = t.len() as u32;
    match kind {
        "full" => tessellated(
            Vec3::new(6.0, 0.0, 0.0),
            Vec3::new(6.0, 4.0, 8.0),
            3,
            &mut t,
        ),
        "door" => {
            tessellated(
                Vec3::new(6.0, 0.0, 0.0),
                Vec3::new(6.0, 4.0, 3.0),
                2,
                &mut t,
            );
            tessellated(
                Vec3::new(6.0, 0.0, 4.5),
                Vec3::new(6.0, 4.0, 8.0),
                2,
                &mut t,
            );
            tessellated(
                Vec3::new(6.0, 2.5, 3.0),
                Vec3::new(6.0, 4.0, 4.5),
                1,
                &mut t,
            );
        }
        "doubled_half" => {
            for _ in 0..2 {
                tessellated(
                    Vec3::new(6.0, 0.0, 0.0),
                    Vec3::new(6.0, 4.0, 4.0),
                    2,
                    &mut t,
                );
            }
        }
        _ => unreachable!(),
    }
    let wall = (first..t.len() as u32).collect();
    (scene_of(kind, &t), wall)
}

#[test]
fn arch_rule_takes_covered_plane_and_gives_polygons_to_smaller_cell() {
    let (scene, wall) = room_with_wall("full");
    for base in [KdParams::WALD_HAVRAN, KdParams::NOTES] {
        for algo in [
            BuildAlgo::SahN2,
            BuildAlgo::SahNlog2n,
            BuildAlgo::SahNlogn,
            BuildAlgo::Binned,
        ] {
            let p = KdParams {
                arch_rule: true,
                empty_cutoff: false,
                ..base
            };
            let t = build(&scene, &p, algo);
            check_tree(&scene, &t, &p);
            let BuildNode::Inner {
                axis,
                split,
                children,
            } = &t
            else {
                panic!("root is a leaf")
            };
            assert_eq!(
                (*axis, *split),
                (0, 6.0),
                "{algo:?}: the covered plane x = 6 is taken at the root"
            );
            // The right cell [6, 10] is the smaller one: the wall goes there only.
            let left = subtree_prims(&children[0]);
            let right = subtree_prims(&children[1]);
            for w in &wall {
                assert!(
                    right.contains(w) && !left.contains(w),
                    "{algo:?}: wall triangle {w}"
                );
            }
        }
    }
}

#[test]
fn arch_rule_ignores_planes_not_covered() {
    // With a prohibitive traversal cost the SAH never splits, so only the arch rule could.
    for (kind, covered) in [("full", true), ("door", false), ("doubled_half", false)] {
        let (scene, _) = room_with_wall(kind);
        let p = KdParams {
            arch_rule: true,
            cost_traverse: 1e9,
            empty_bonus: 0.0,
            ..KdParams::WALD_HAVRAN
        };
        let t = build(&scene, &p, BuildAlgo::SahNlogn);
        match (&t, covered) {
            (BuildNode::Inner { axis: 0, split, .. }, true) => assert_eq!(*split, 6.0),
            (BuildNode::Leaf { .. }, false) => {}
            _ => panic!("{kind}: unexpected root {:?}", summary(&t, scene.bounds())),
        }
        // The same decision in all complexities.
        for algo in [BuildAlgo::SahN2, BuildAlgo::SahNlog2n] {
            assert_eq!(build(&scene, &p, algo), t, "{kind} {algo:?}");
        }
    }
}

#[test]
fn lookahead_keeps_every_primitive_and_trees_valid() {
    for scene in [soup(21, 400, 0.08), room(), sphere(16, 32, Vec3::ZERO)] {
        for base in [KdParams::WALD_HAVRAN, KdParams::NOTES] {
            let p = KdParams {
                lookahead: true,
                ..base
            };
            let t = build(&scene, &p, BuildAlgo::SahNlogn);
            check_tree(&scene, &t, &p);
            assert_eq!(subtree_prims(&t).len(), scene.num_triangles());
            // Same tree from the list-based O(N log² N) path.
            assert_eq!(build(&scene, &p, BuildAlgo::SahNlog2n), t);
        }
    }
}

#[test]
fn lookahead_beats_greedy_where_greedy_stops_too_early() {
    // Three triangles in the box [0.25, 1] × [0, 1] × [0, 1] (t_t 15, t_i 20, no empty bonus, so
    // the builder's cost is exactly the one `tree_sah_cost` measures). The greedy SAH finds no
    // single split cheaper than the leaf (3 · 20 = 60) and stops at the root. Two levels deep,
    // z = 0.25 then y = 0.25 in the lower cell gives
    //   15 + 15·0.475 + 20·1·0.175 + 20·2·0.375 + 20·1·0.825 = 57.125 < 60
    // (surface-area ratios of the cells [.25,1]×[0,1]×[0,.25], [.25,1]×[0,.25]×[0,.25],
    // [.25,1]×[.25,1]×[0,.25] and [.25,1]×[0,1]×[.25,1]: 0.475, 0.175, 0.375, 0.825).
    let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let scene = scene_of(
        "lookahead",
        &[
            [v(0.25, 0.75, 0.25), v(1.0, 1.0, 0.25), v(0.25, 0.25, 0.0)],
            [v(0.5, 0.5, 1.0), v(0.25, 0.25, 0.75), v(1.0, 0.0, 0.0)],
            [v(0.75, 0.25, 0.0), v(0.25, 0.5, 0.0), v(0.25, 0.75, 0.0)],
        ],
    );
    let greedy = KdParams {
        empty_bonus: 0.0,
        ..KdParams::WALD_HAVRAN
    };
    let look = KdParams {
        lookahead: true,
        ..greedy
    };
    for algo in [BuildAlgo::SahN2, BuildAlgo::SahNlog2n, BuildAlgo::SahNlogn] {
        let g = build(&scene, &greedy, algo);
        assert_eq!(
            g,
            BuildNode::Leaf {
                prims: vec![0, 1, 2]
            },
            "{algo:?}"
        );
        let l = build(&scene, &look, algo);
        check_tree(&scene, &l, &look);
        assert_eq!(cost(&scene, &g, &greedy), 60.0);
        let cl = cost(&scene, &l, &look);
        assert!(
            (cl - 57.125).abs() < 1e-9,
            "{algo:?}: look-ahead tree cost {cl}: {l:?}"
        );
    }
    // And on a larger scene look-ahead is at least not worse overall here.
    let s = soup(22, 300, 0.1);
    let g = build(&s, &greedy, BuildAlgo::SahNlogn);
    let l = build(&s, &look, BuildAlgo::SahNlogn);
    assert!(cost(&s, &l, &look) <= cost(&s, &g, &greedy) * 1.001);
}

#[test]
fn binned_cost_close_to_exact_on_mesh() {
    let Some(scene) = load("bunny_lowres.obj") else {
        return;
    };
    for base in [KdParams::WALD_HAVRAN, KdParams::NOTES] {
        let exact = build(&scene, &base, BuildAlgo::SahNlogn);
        let binned = build(&scene, &base, BuildAlgo::Binned);
        check_tree(&scene, &binned, &base);
        let (ce, cb) = (cost(&scene, &exact, &base), cost(&scene, &binned, &base));
        assert!(
            cb <= ce * 1.06 && cb >= ce * 0.9,
            "binned {cb} vs exact {ce}"
        );
        assert_ne!(exact, binned);
        // Many bins get closer still.
        let fine = build(&scene, &KdParams { bins: 256, ..base }, BuildAlgo::Binned);
        let cf = cost(&scene, &fine, &base);
        assert!(
            cf <= ce * 1.03 && cf >= ce * 0.9,
            "256 bins {cf}, 32 bins {cb}, exact {ce}"
        );
        check_tree(&scene, &fine, &base);
    }
}

#[test]
fn auto_switches_from_binned_to_exact() {
    let scene = sphere(24, 48, Vec3::ZERO);
    let n = scene.num_triangles() as u32;
    let p = KdParams::WALD_HAVRAN;
    let exact = build(&scene, &p, BuildAlgo::SahNlogn);
    let binned = build(&scene, &p, BuildAlgo::Binned);
    // Threshold above N: the exact sweep throughout; at 0: binned throughout.
    assert_eq!(
        build(
            &scene,
            &KdParams {
                auto_threshold: n,
                ..p
            },
            BuildAlgo::Auto
        ),
        exact
    );
    assert_eq!(
        build(
            &scene,
            &KdParams {
                auto_threshold: 0,
                ..p
            },
            BuildAlgo::Auto
        ),
        binned
    );
    // In between: binned at the top, exact below: differs from both, and it is valid.
    let mixed = build(
        &scene,
        &KdParams {
            auto_threshold: n / 8,
            ..p
        },
        BuildAlgo::Auto,
    );
    assert_ne!(mixed, exact);
    assert_ne!(mixed, binned);
    check_tree(&scene, &mixed, &p);
    // The root split is a bin boundary (binned), and small subtrees are exact sweeps: a subtree
    // under the threshold is the exact build of the same cell, which the mixed cost reflects.
    let (ce, cm) = (cost(&scene, &exact, &p), cost(&scene, &mixed, &p));
    assert!(cm <= ce * 1.05, "mixed {cm} vs exact {ce}");
}
