//! The naive kd-tree builds of the notes: axis round robin or longest, position at the cell
//! middle or at the median of the primitives, no cost model.
//!
//! Termination: maximum depth ([`KdParams::max_depth_for`]: 8 + 1.3·log2 N unless set), at most
//! `min_prims` primitives, cell volume below `min_volume`·Vol(root), and one rule the notes do not
//! state but a naive build needs to stay finite: a split that leaves *both* children with all the
//! node's primitives is useless (the same set, twice) and makes a leaf instead.
//!
//! Classification is closed: a primitive goes to every child whose closed cell its bounds touch
//! (a primitive lying in the plane, or touching it, goes to both sides). With `perfect_splits`
//! the bounds are the triangle clipped to the child cell ([`super::clip::clipped_bounds`]); without,
//! the triangle's box intersected with the cell. Split positions are quantised to the values the
//! 8-byte node can store ([`super::node::representable_in`]) *before* partitioning, so the tree
//! uses exactly the planes the traversal reads.
//!
//! Deterministic: children of large nodes are built in parallel with `rayon::join`, which cannot
//! change the result (each subtree depends only on its inputs); primitive lists stay ascending.

use super::clip::clipped_bounds;
use super::node::representable_in;
use super::params::{AxisRule, KdParams, SplitPos};
use super::BuildNode;
use crate::geom::Aabb;
use crate::scene::Scene;
use glam::Vec3;

/// Nodes with more primitives than this build their children in parallel.
const PAR_THRESHOLD: usize = 4096;

struct Ctx<'a> {
    tris: &'a [[Vec3; 3]],
    p: &'a KdParams,
    max_depth: u32,
    min_volume: f32,
}

/// A primitive reference during the build: id and bounds within the current cell.
type Item = (u32, Aabb);

/// Build a naive kd-tree over `scene` (ignores `p.build`; uses `axis`, `split`, `perfect_splits`
/// and the termination parameters). The root cell is `scene.bounds()`.
pub fn build_naive(scene: &Scene, p: &KdParams) -> BuildNode {
    let tris = scene.triangle_soup();
    let root = scene.bounds();
    let ctx = Ctx {
        tris: &tris,
        p,
        max_depth: p.max_depth_for(tris.len()),
        min_volume: p.min_volume * root.volume(),
    };
    let items: Vec<Item> = tris
        .iter()
        .enumerate()
        .filter_map(|(i, t)| {
            let b = prim_bounds(&ctx, t, &root);
            (!b.is_empty()).then_some((i as u32, b))
        })
        .collect();
    build_rec(&ctx, root, items, 0)
}

fn prim_bounds(ctx: &Ctx, tri: &[Vec3; 3], cell: &Aabb) -> Aabb {
    if ctx.p.perfect_splits {
        clipped_bounds(tri, cell)
    } else {
        let b = Aabb::new(
            tri[0].min(tri[1]).min(tri[2]),
            tri[0].max(tri[1]).max(tri[2]),
        );
        b.intersection(*cell)
    }
}

fn leaf(items: &[Item]) -> BuildNode {
    BuildNode::Leaf {
        prims: items.iter().map(|&(i, _)| i).collect(),
    }
}

/// The split position wanted on `axis` before quantisation.
fn wanted_split(ctx: &Ctx, cell: &Aabb, items: &[Item], axis: usize) -> f32 {
    let (lo, hi) = (cell.min[axis], cell.max[axis]);
    let middle = lo * 0.5 + hi * 0.5;
    match ctx.p.split {
        SplitPos::Middle => middle,
        SplitPos::Median => {
            let mut c: Vec<f32> = items
                .iter()
                .map(|(_, b)| b.min[axis] * 0.5 + b.max[axis] * 0.5)
                .collect();
            let k = c.len() / 2;
            let (_, m, _) = c.select_nth_unstable_by(k, f32::total_cmp);
            let m = *m;
            if m > lo && m < hi {
                m
            } else {
                middle
            }
        }
    }
}

/// The axes to try, in order of preference.
fn axis_order(ctx: &Ctx, cell: &Aabb, depth: u32) -> [usize; 3] {
    match ctx.p.axis {
        AxisRule::RoundRobin => {
            let a = (depth % 3) as usize;
            [a, (a + 1) % 3, (a + 2) % 3]
        }
        AxisRule::Longest => {
            let e = cell.extent();
            let mut ax = [0, 1, 2];
            // Stable sort: longest first, lower index on ties (matches Aabb::longest_axis).
            ax.sort_by(|&a, &b| e[b].total_cmp(&e[a]));
            ax
        }
    }
}

fn build_rec(ctx: &Ctx, cell: Aabb, items: Vec<Item>, depth: u32) -> BuildNode {
    let n = items.len();
    if depth >= ctx.max_depth
        || n <= ctx.p.min_prims as usize
        || (ctx.min_volume > 0.0 && cell.volume() < ctx.min_volume)
    {
        return leaf(&items);
    }
    // First axis (in preference order) with a representable split strictly inside the cell.
    let Some((axis, split)) = axis_order(ctx, &cell, depth).into_iter().find_map(|a| {
        let (lo, hi) = (cell.min[a], cell.max[a]);
        if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        let s = wanted_split(ctx, &cell, &items, a);
        representable_in(a, s, lo, hi)
            .or_else(|| representable_in(a, lo * 0.5 + hi * 0.5, lo, hi))
            .map(|s| (a, s))
    }) else {
        return leaf(&items);
    };
    let mut lcell = cell;
    lcell.max[axis] = split;
    let mut rcell = cell;
    rcell.min[axis] = split;
    let mut left = Vec::with_capacity(n);
    let mut right = Vec::with_capacity(n);
    for &(id, b) in &items {
        if b.max[axis] < split {
            left.push((id, b));
        } else if b.min[axis] > split {
            right.push((id, b));
        } else {
            let tri = &ctx.tris[id as usize];
            let lb = if ctx.p.perfect_splits {
                clipped_bounds(tri, &lcell)
            } else {
                b.intersection(lcell)
            };
            let rb = if ctx.p.perfect_splits {
                clipped_bounds(tri, &rcell)
            } else {
                b.intersection(rcell)
            };
            if !lb.is_empty() {
                left.push((id, lb));
            }
            if !rb.is_empty() {
                right.push((id, rb));
            }
        }
    }
    if left.len() == n && right.len() == n {
        return leaf(&items);
    }
    drop(items);
    let (l, r) = if n > PAR_THRESHOLD {
        rayon::join(
            || build_rec(ctx, lcell, left, depth + 1),
            || build_rec(ctx, rcell, right, depth + 1),
        )
    } else {
        (
            build_rec(ctx, lcell, left, depth + 1),
            build_rec(ctx, rcell, right, depth + 1),
        )
    };
    BuildNode::Inner {
        axis: axis as u8,
        split,
        children: Box::new([l, r]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::structures::kdtree::node::is_representable;

    fn quads() -> Scene {
        // A 4x4 grid of unit quads in z = 0 plus a vertical quad in x = 2.
        let mut p = Vec::new();
        let mut t = Vec::new();
        for j in 0..4 {
            for i in 0..4 {
                let b = p.len() as u32;
                let (x, y) = (i as f32, j as f32);
                p.extend([
                    Vec3::new(x, y, 0.0),
                    Vec3::new(x + 1.0, y, 0.0),
                    Vec3::new(x + 1.0, y + 1.0, 0.0),
                    Vec3::new(x, y + 1.0, 0.0),
                ]);
                t.extend([[b, b + 1, b + 2], [b, b + 2, b + 3]]);
            }
        }
        let b = p.len() as u32;
        p.extend([
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.0, 4.0, 0.0),
            Vec3::new(2.0, 4.0, 2.0),
            Vec3::new(2.0, 0.0, 2.0),
        ]);
        t.extend([[b, b + 1, b + 2], [b, b + 2, b + 3]]);
        Scene::new("quads", p, t).unwrap()
    }

    fn walk(n: &BuildNode, f: &mut impl FnMut(&BuildNode)) {
        f(n);
        if let BuildNode::Inner { children, .. } = n {
            walk(&children[0], f);
            walk(&children[1], f);
        }
    }

    #[test]
    fn splits_are_representable_and_lists_ascending() {
        let s = quads();
        for axis in [AxisRule::RoundRobin, AxisRule::Longest] {
            for split in [SplitPos::Middle, SplitPos::Median] {
                for perfect in [false, true] {
                    let p = KdParams {
                        axis,
                        split,
                        perfect_splits: perfect,
                        ..KdParams::NAIVE_MIDDLE
                    };
                    let t = build_naive(&s, &p);
                    let mut inner = 0;
                    walk(&t, &mut |n| match n {
                        BuildNode::Inner { axis, split, .. } => {
                            inner += 1;
                            assert!(is_representable(*axis as usize, *split));
                        }
                        BuildNode::Leaf { prims } => assert!(prims.windows(2).all(|w| w[0] < w[1])),
                    });
                    assert!(inner > 0);
                    assert_eq!(t, build_naive(&s, &p), "deterministic");
                }
            }
        }
    }

    #[test]
    fn min_prims_and_depth_terminate() {
        let s = quads();
        let p = KdParams {
            max_depth: Some(0),
            ..KdParams::NAIVE_MIDDLE
        };
        assert!(matches!(build_naive(&s, &p), BuildNode::Leaf { ref prims } if prims.len() == 34));
        let p = KdParams {
            min_prims: 100,
            ..KdParams::NAIVE_MIDDLE
        };
        assert!(matches!(build_naive(&s, &p), BuildNode::Leaf { .. }));
        let p = KdParams {
            min_volume: 1.0,
            ..KdParams::NAIVE_MIDDLE
        };
        // The root has volume 32; children have 16 < 32 but the root itself is split once.
        match build_naive(&s, &p) {
            BuildNode::Inner { children, .. } => {
                assert!(
                    matches!(children[0], BuildNode::Leaf { .. })
                        && matches!(children[1], BuildNode::Leaf { .. })
                );
            }
            l => panic!("expected one split, got {l:?}"),
        }
    }
}
