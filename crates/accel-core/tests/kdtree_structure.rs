//! kd-tree structure: node sizes, statistics (SAH cost recomputed independently from the
//! builder's tree), `validate()` catching broken trees, split requantisation, determinism across
//! thread counts, the stackless DFS array, counters and mailboxing, and parameter parsing.

use crate::kdtree_support;

use accel_core::registry::build_spec;
use accel_core::spec::SpecError;
use accel_core::structures::kdtree::node::{is_representable, nearest_representable, plane_fuzz};
use accel_core::structures::kdtree::params::{BuildAlgo, Layout, ShadowTraversal, Traversal};
use accel_core::structures::kdtree::{
    build_tree, BuildNode, CompactLayout, DfsNode, KdLayout, KdNode, KdParams, KdTree, NodeView,
    WideLayout, WideNode,
};
use accel_core::{Aabb, Accel, Build, Counts, NoCounters, Scene, Vec3, Watertight};
use kdtree_support::*;
use std::sync::Arc;

#[test]
fn node_is_8_bytes() {
    assert_eq!(std::mem::size_of::<KdNode>(), 8);
    assert_eq!(std::mem::size_of::<WideNode>(), 24);
    assert_eq!(std::mem::size_of::<DfsNode>(), 28);
    assert_eq!(CompactLayout::NODE_BYTES, 8);
    assert_eq!(WideLayout::NODE_BYTES, 24);
}

/// Independent statistics of a `BuildNode` tree: (inner, leaves, empty, refs, max depth, depth sum, cost sum).
fn tree_stats(
    n: &BuildNode,
    cell: Aabb,
    depth: u32,
    ct: f64,
    ci: f64,
    acc: &mut (u64, u64, u64, u64, u32, u64, f64),
) {
    let sa = {
        let e = cell.max - cell.min;
        2.0 * (e.x as f64 * e.y as f64 + e.y as f64 * e.z as f64 + e.z as f64 * e.x as f64)
    };
    match n {
        BuildNode::Leaf { prims } => {
            acc.1 += 1;
            acc.2 += prims.is_empty() as u64;
            acc.3 += prims.len() as u64;
            acc.4 = acc.4.max(depth);
            acc.5 += depth as u64;
            acc.6 += ci * prims.len() as f64 * sa;
        }
        BuildNode::Inner {
            axis,
            split,
            children,
        } => {
            acc.0 += 1;
            acc.6 += ct * sa;
            let a = *axis as usize;
            // The value the node stores (the nearest representable one).
            let q = if is_representable(a, *split) {
                *split
            } else {
                nearest_representable(a, *split)
            };
            let (mut l, mut r) = (cell, cell);
            l.max[a] = q;
            r.min[a] = q;
            tree_stats(&children[0], l, depth + 1, ct, ci, acc);
            tree_stats(&children[1], r, depth + 1, ct, ci, acc);
        }
    }
}

#[test]
fn statistics_and_sah_cost_recomputed_from_the_build_tree() {
    let scenes = [box_room(), sphere(10, 14, Vec3::ZERO), soup(200, 3)];
    let configs = [
        KdParams {
            build: BuildAlgo::Naive,
            ..KdParams::default()
        },
        KdParams {
            build: BuildAlgo::SahNlogn,
            ..KdParams::default()
        },
        KdParams {
            build: BuildAlgo::Binned,
            ..KdParams::NOTES
        },
    ];
    for scene in &scenes {
        for p in &configs {
            let tree = build_tree(scene, p).unwrap();
            let mut acc = (0, 0, 0, 0, 0, 0, 0.0);
            let (ct, ci) = (p.cost_traverse as f64, p.cost_intersect as f64);
            tree_stats(&tree, scene.bounds(), 0, ct, ci, &mut acc);
            let root_sa = {
                let e = scene.bounds().extent();
                2.0 * (e.x as f64 * e.y as f64 + e.y as f64 * e.z as f64 + e.z as f64 * e.x as f64)
            };
            let want_cost = acc.6 / root_sa;
            for wide in [false, true] {
                let (s, nb) = if wide {
                    let p = KdParams {
                        layout: Layout::Wide,
                        ..*p
                    };
                    let t = KdTree::<Watertight, WideLayout>::from_build_node(
                        scene.clone(),
                        &p,
                        tree.clone(),
                    )
                    .unwrap();
                    if p.build == BuildAlgo::Naive {
                        assert_eq!(t.inexact_splits(), 0, "naive planes are representable");
                    }
                    (t.kd_stats(), 24)
                } else {
                    let t = KdTree::<Watertight, CompactLayout>::from_build_node(
                        scene.clone(),
                        p,
                        tree.clone(),
                    )
                    .unwrap();
                    (t.kd_stats(), 8)
                };
                let label = format!("{} {:?} wide={wide}", scene.name(), p.build);
                assert_eq!(
                    (s.inner, s.leaves, s.empty_leaves, s.references),
                    (acc.0, acc.1, acc.2, acc.3),
                    "{label}"
                );
                assert_eq!(s.nodes, acc.0 + acc.1, "{label}");
                assert_eq!(s.max_depth, acc.4, "{label}");
                assert!(
                    (s.mean_leaf_depth - acc.5 as f64 / acc.1 as f64).abs() < 1e-12,
                    "{label}"
                );
                let got = s.sah_cost.unwrap();
                assert!(
                    (got - want_cost).abs() <= 1e-9 * want_cost,
                    "{label}: sah cost {got} vs recomputed {want_cost}"
                );
                assert_eq!(s.node_bytes, s.nodes * nb, "{label}");
                let b = s.build_stats();
                assert_eq!(b.bytes, s.node_bytes + s.reference_bytes + s.dfs_bytes);
                assert!(acc.0 > 0, "{label}: no split at all");
            }
        }
    }
}

#[test]
fn compact_single_prim_leaves_store_the_id() {
    let scene = soup(100, 4);
    let p = KdParams {
        build: BuildAlgo::Naive,
        ..KdParams::default()
    };
    let t = KdTree::<Watertight, CompactLayout>::build(scene.clone(), &p).unwrap();
    let w = KdTree::<Watertight, WideLayout>::build(
        scene,
        &KdParams {
            layout: Layout::Wide,
            ..p
        },
    )
    .unwrap();
    let singles = (0..t.layout().len() as u32)
        .filter(|&i| matches!(t.layout().view(i), NodeView::Leaf { count: 1, .. }))
        .count();
    assert!(singles > 0);
    // Compact single-primitive leaves use no reference slot; wide ones a pack of four slots.
    assert_eq!(
        t.reference_ids().len() + 4 * singles,
        w.reference_ids().len()
    );
    assert_eq!(t.kd_stats().references, w.kd_stats().references);
}

#[test]
fn validate_detects_broken_trees() {
    let s = rep(0, 1.0);
    let mut m = Mesh::default();
    m.tri(
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 2.0, 1.0),
    );
    m.tri(
        Vec3::new(0.2, 0.2, 0.0),
        Vec3::new(0.4, 0.2, 0.0),
        Vec3::new(0.2, 0.4, 1.0),
    );
    m.tri(
        Vec3::new(1.8, 1.8, 0.0),
        Vec3::new(1.6, 1.8, 0.0),
        Vec3::new(1.8, 1.6, 1.0),
    );
    let scene = m.scene("broken");
    let p = KdParams::default();
    let good = manual_tree(&scene, &[(0, s)], Classify::Closed);
    let t = KdTree::<Watertight, CompactLayout>::from_build_node(scene.clone(), &p, good.clone())
        .unwrap();
    t.validate().unwrap();

    // Triangle 0 crosses the plane; drop it from the right leaf.
    let mut missing = good.clone();
    if let BuildNode::Inner { children, .. } = &mut missing {
        if let BuildNode::Leaf { prims } = &mut children[1] {
            prims.retain(|&p| p != 0);
        }
    }
    let t =
        KdTree::<Watertight, CompactLayout>::from_build_node(scene.clone(), &p, missing).unwrap();
    let e = t.validate().unwrap_err();
    assert!(
        e.contains("primitive 0") && e.contains("not referenced"),
        "{e}"
    );

    // Unsorted and duplicated leaf lists.
    let unsorted = BuildNode::Leaf {
        prims: vec![2, 1, 0],
    };
    let e = KdTree::<Watertight, WideLayout>::from_build_node(
        scene.clone(),
        &KdParams {
            layout: Layout::Wide,
            ..p
        },
        unsorted,
    )
    .unwrap()
    .validate()
    .unwrap_err();
    assert!(e.contains("ascending"), "{e}");
    let dup = BuildNode::Leaf {
        prims: vec![0, 0, 1, 2],
    };
    let e = KdTree::<Watertight, CompactLayout>::from_build_node(scene.clone(), &p, dup)
        .unwrap()
        .validate()
        .unwrap_err();
    assert!(e.contains("ascending"), "{e}");

    // Out-of-range primitive and bad axis are build errors naming the problem.
    let e = KdTree::<Watertight, CompactLayout>::from_build_node(
        scene.clone(),
        &p,
        BuildNode::Leaf { prims: vec![0, 7] },
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("primitive 7") && e.contains("3"), "{e}");
    let bad_axis = BuildNode::Inner {
        axis: 3,
        split: 1.0,
        children: Box::new([
            BuildNode::Leaf { prims: vec![] },
            BuildNode::Leaf { prims: vec![] },
        ]),
    };
    let e = KdTree::<Watertight, CompactLayout>::from_build_node(scene.clone(), &p, bad_axis)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("axis 3"), "{e}");

    // Kernel / layout mismatch with the monomorphisation.
    let e = KdTree::<Watertight, CompactLayout>::build(
        scene.clone(),
        &KdParams {
            layout: Layout::Wide,
            ..p
        },
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("layout") && e.contains("compact"), "{e}");
    let e = KdTree::<Watertight, CompactLayout>::build(
        scene,
        &KdParams {
            kernel: accel_core::KernelKind::MollerTrumbore,
            ..p
        },
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("kernel") && e.contains("watertight"), "{e}");
}

#[test]
fn unrepresentable_splits_are_stored_nearby_and_traversed_as_slabs() {
    // Splits at 1.0 (low mantissa bits 00: never representable) with triangles lying in, touching
    // and crossing x = 1 and y = 1: the node stores 1 ± 1 ulp, the builder's cells end at 1.0,
    // and one-sided placement leaves triangles only on the builder's side of 1.0.
    let scene = {
        let mut m = Mesh::default();
        m.aa_quad(0, 1.0, 0.0, 2.0, 0.0, 2.0);
        m.aa_quad(1, 1.0, 0.0, 2.0, 0.0, 2.0);
        m.tri(
            Vec3::new(1.0, 0.2, 0.2),
            Vec3::new(1.5, 0.2, 0.2),
            Vec3::new(1.0, 0.6, 0.9),
        );
        m.tri(
            Vec3::new(1.0, 1.2, 1.2),
            Vec3::new(0.5, 1.2, 1.2),
            Vec3::new(1.0, 1.6, 1.9),
        );
        m.tri(
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(2.0, 2.0, 0.0),
            Vec3::new(2.0, 2.0, 2.0),
        );
        m.scene("ones")
    };
    for mode in [Classify::Closed, Classify::OneSided] {
        let tree = manual_tree(&scene, &[(0, 1.0), (1, 1.0), (0, 0.5f32.next_up())], mode);
        let t = KdTree::<Watertight, CompactLayout>::from_build_node(
            scene.clone(),
            &KdParams::default(),
            tree.clone(),
        )
        .unwrap();
        assert!(t.inexact_splits() >= 2, "{}", t.inexact_splits());
        t.validate().unwrap();
        let mut rays = rays(&scene, 1500, 41);
        // In the plane x = 1, and grazing it, in both directions.
        let mut r = rng(43);
        use rand::Rng;
        for i in 0..600 {
            let mut o = Vec3::new(1.0, r.gen_range(-0.5..2.5), r.gen_range(-0.5..2.5));
            let mut d = Vec3::new(0.0, r.gen_range(-1.0..1.0), r.gen_range(-1.0..1.0));
            match i % 3 {
                0 => d.x = if r.gen() { 0.0 } else { -0.0 },
                1 => d.x = r.gen_range(-1e-4..1e-4),
                _ => {
                    o.x = if r.gen() {
                        1.0f32.next_up()
                    } else {
                        1.0f32.next_down()
                    }
                }
            }
            rays.push(accel_core::Ray::new(o, d, 0.0, f32::INFINITY));
        }
        let truth = brute::<Watertight>(&scene, &rays);
        flatten_and_check::<Watertight, CompactLayout>(
            &scene,
            &KdParams::default(),
            &tree,
            &rays,
            &truth,
            &format!("moved {mode:?}"),
        );
        flatten_and_check::<Watertight, WideLayout>(
            &scene,
            &KdParams::default(),
            &tree,
            &rays,
            &truth,
            &format!("moved {mode:?}"),
        );
    }
}

#[test]
fn builds_do_not_depend_on_the_thread_count() {
    // More primitives than the parallel threshold (4096), so rayon::join really splits work.
    let scene = sphere(64, 96, Vec3::new(0.1, 0.2, 0.3));
    assert!(scene.num_triangles() > 10_000);
    for build in [BuildAlgo::Naive, BuildAlgo::SahNlogn, BuildAlgo::Binned] {
        let p = KdParams {
            build,
            ..KdParams::default()
        };
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| build_tree(&scene, &p).unwrap());
        let four = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap()
            .install(|| build_tree(&scene, &p).unwrap());
        assert!(
            one == four,
            "{build:?}: trees differ between 1 and 4 threads"
        );
    }
}

#[test]
fn stackless_dfs_array_has_skip_pointers_and_boxes() {
    let scene = box_room();
    let mut t = KdTree::<Watertight, CompactLayout>::build(
        scene.clone(),
        &KdParams {
            build: BuildAlgo::Naive,
            ..KdParams::default()
        },
    )
    .unwrap();
    assert!(t.dfs_nodes().is_empty(), "not built unless asked for");
    t.set_query_options(Traversal::Iterative, ShadowTraversal::Stackless, false)
        .unwrap();
    let dfs = t.dfs_nodes().to_vec();
    let l = t.layout();
    assert_eq!(dfs.len(), l.len());
    assert_eq!(dfs[0].skip as usize, l.len());
    // Subtree sizes by a reverse walk.
    fn size(l: &CompactLayout, i: u32) -> u32 {
        match l.view(i) {
            NodeView::Leaf { .. } => 1,
            NodeView::Inner { left, right, .. } => 1 + size(l, left) + size(l, right),
        }
    }
    let mut cells = vec![(0u32, scene.bounds())];
    while let Some((i, cell)) = cells.pop() {
        let d = &dfs[i as usize];
        assert_eq!(d.skip, i + size(l, i), "node {i}");
        let b = Aabb::new(Vec3::from_array(d.min), Vec3::from_array(d.max));
        match l.view(i) {
            NodeView::Inner {
                axis,
                split,
                left,
                right,
            } => {
                let (mut lc, mut rc) = (cell, cell);
                lc.max[axis] = split;
                rc.min[axis] = split;
                cells.push((left, lc));
                cells.push((right, rc));
                let (lb, rb) = (&dfs[left as usize], &dfs[right as usize]);
                for a in 0..3 {
                    assert!(
                        b.min[a] <= lb.min[a].min(rb.min[a])
                            && b.max[a] >= lb.max[a].max(rb.max[a]),
                        "node {i}"
                    );
                }
            }
            NodeView::Leaf { count, index } => {
                let prims = t.leaf_prims(count, index);
                if prims.as_slice().is_empty() {
                    assert!(b.is_empty(), "empty leaf {i} has a box");
                }
                for &p in prims.as_slice() {
                    // Within the stored cell at least (the box covers the fuzz-padded cell).
                    let tb = scene.triangle_bounds(p as usize).intersection(cell);
                    assert!(
                        b.contains_box(&tb),
                        "leaf {i}: box {b:?} misses triangle {p} ({tb:?})"
                    );
                    // Never beyond the cell padded by the plane fuzz and the fat width.
                    let fat = Vec3::splat(accel_core::conservative::fat_width(&scene.bounds()));
                    let pad =
                        |v: Vec3| Vec3::new(plane_fuzz(v.x), plane_fuzz(v.y), plane_fuzz(v.z));
                    let padded = Aabb::new(
                        cell.min - pad(cell.min) - fat,
                        cell.max + pad(cell.max) + fat,
                    );
                    assert!(
                        padded.contains_box(&b),
                        "leaf {i}: box beyond the (fuzz- and fat-padded) cell"
                    );
                }
            }
        }
    }
    t.validate().unwrap();
}

#[test]
fn counters_and_mailboxing() {
    let scene = sphere(16, 24, Vec3::ZERO);
    // A median tree references primitives from many leaves, so mailboxing saves tests.
    let p = KdParams {
        build: BuildAlgo::Naive,
        split: accel_core::structures::kdtree::params::SplitPos::Median,
        ..KdParams::default()
    };
    let mut t = KdTree::<Watertight, CompactLayout>::build(scene.clone(), &p).unwrap();
    let rays = rays(&scene, 1000, 42);
    let mut totals = Vec::new();
    for mailbox in [false, true] {
        t.set_query_options(Traversal::Iterative, ShadowTraversal::Stack, mailbox)
            .unwrap();
        let mut sum = Counts::default();
        for r in &rays {
            let mut c = Counts::default();
            let h = t.intersect(r, &mut c);
            assert_eq!(h, t.intersect(r, &mut NoCounters));
            if h.is_some() {
                assert!(c.nodes > 0 && c.leaves > 0 && c.prims > 0, "{c:?}");
            }
            sum.nodes += c.nodes;
            sum.leaves += c.leaves;
            sum.prims += c.prims;
        }
        totals.push(sum);
    }
    assert_eq!(
        (totals[0].nodes, totals[0].leaves),
        (totals[1].nodes, totals[1].leaves),
        "mailboxing changes no visit"
    );
    assert!(
        totals[1].prims < totals[0].prims,
        "mailboxing saved no test: {totals:?}"
    );
}

fn spec_err(spec: &str) -> String {
    let scene = soup(10, 5);
    match build_spec(&spec.parse().unwrap(), scene) {
        Ok(_) => panic!("{spec} should fail"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn parameter_parsing_errors_and_rules() {
    let e = spec_err("kdtree:colour=red");
    assert!(
        e.contains("colour")
            && e.contains("valid parameters")
            && e.contains("build=")
            && e.contains("layout=compact|wide"),
        "{e}"
    );
    let e = spec_err("kdtree:bins=1");
    assert!(e.contains("bins") && e.contains("2..=1024"), "{e}");
    let e = spec_err("kdtree:axis=diagonal");
    assert!(e.contains("round_robin|longest"), "{e}");
    let e = spec_err("kdtree:preset=fastest");
    assert!(e.contains("fast|wald_havran|notes|naive"), "{e}");
    // The new presets round-trip: `preset=fast` is the default, `depth_base` sets the auto depth.
    assert_eq!(
        KdParams::from_spec(&[("preset".into(), "fast".into())]).unwrap(),
        KdParams::FAST
    );
    assert_eq!(KdParams::default(), KdParams::FAST);
    let e = spec_err("kdtree:depth_base=100");
    assert!(e.contains("[-64, 64]"), "{e}");
    let p = KdParams::from_spec(&[("depth_base".into(), "8".into())]).unwrap();
    assert_eq!(p.max_depth_for(1 << 16), 29);
    assert_eq!(KdParams::FAST.max_depth_for(1 << 16), 21);
    let e = spec_err("kdtree:max_depth=65");
    assert!(e.contains("0..=64"), "{e}");
    let e = spec_err("kdtree:empty_bonus=1");
    assert!(e.contains("[0,1)"), "{e}");
    assert!(matches!(
        build_spec(&"kdtree:ci=0".parse().unwrap(), soup(10, 5)),
        Err(SpecError::BadValue { ref key, .. }) if key == "ci"
    ));

    let kv = |s: &str| -> Vec<(String, String)> {
        s.split(',')
            .map(|kv| kv.split_once('=').unwrap())
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    };
    // preset= applies first, wherever it is written.
    let p = KdParams::from_spec(&kv("ct=3,preset=notes")).unwrap();
    assert_eq!(
        (p.cost_traverse, p.cost_intersect, p.empty_cutoff),
        (3.0, 80.0, true)
    );
    // axis= / split= select the naive build unless build= is given.
    assert_eq!(
        KdParams::from_spec(&kv("split=median")).unwrap().build,
        BuildAlgo::Naive
    );
    assert_eq!(
        KdParams::from_spec(&kv("build=sah_nlogn,split=median"))
            .unwrap()
            .build,
        BuildAlgo::SahNlogn
    );
    assert_eq!(KdParams::from_spec(&[]).unwrap(), KdParams::default());
    let p = KdParams::from_spec(&kv(
        "max_depth=auto,min_prims=3,kernel=mt,layout=wide,shadow=stackless,mailbox=on",
    ))
    .unwrap();
    assert_eq!(
        (p.max_depth, p.min_prims, p.layout, p.shadow, p.mailbox),
        (None, 3, Layout::Wide, ShadowTraversal::Stackless, true)
    );
    assert_eq!(
        KdParams {
            max_depth: None,
            ..p
        }
        .max_depth_for(1024),
        13
    ); // the fast preset: 0 + 1.3 · 10
    assert_eq!(KdParams::WALD_HAVRAN.max_depth_for(1024), 21); // 8 + 1.3 · 10
}

#[test]
fn params_round_trip_through_json() {
    let scene: Arc<Scene> = soup(50, 6);
    for spec in [
        "kdtree",
        "kdtree:preset=notes,layout=wide,kernel=mt,max_depth=12",
        "kdtree:split=median,mailbox=true,shadow=stackless",
        "kdtree:traversal=quad,shadow=quad",
    ] {
        let acc = build_spec(&spec.parse().unwrap(), scene.clone()).unwrap();
        let json = acc.params();
        let back: KdParams = serde_json::from_value(json.clone())
            .unwrap_or_else(|e| panic!("{spec}: {e} in {json}"));
        let pairs: Vec<(String, String)> = spec
            .split_once(':')
            .map(|(_, r)| {
                r.split(',')
                    .map(|kv| kv.split_once('=').unwrap())
                    .map(|(k, v)| (k.into(), v.into()))
                    .collect()
            })
            .unwrap_or_default();
        assert_eq!(back, KdParams::from_spec(&pairs).unwrap(), "{spec}");
        assert_eq!(acc.name(), "kdtree");
    }
}
