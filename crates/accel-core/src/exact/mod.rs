//! The exact reference (`exact`): closest and any hit computed exactly, to say who is right when a
//! structure and Embree disagree.
//!
//! # What "exact" means here
//! The f32 inputs are exact rationals, and the answer is the one exact arithmetic gives for them:
//! - a triangle is **closed**: a ray through an edge or a vertex hits every triangle containing
//!   the point (watertight by construction; the equal-t tie then goes to the lowest id);
//! - a **degenerate** (zero-area) triangle is never hit, and a ray **parallel** to a triangle's
//!   plane, or lying in it, does not hit it (Embree's answer too);
//! - a hit counts iff its **exact** ray parameter `t*` lies in the closed interval
//!   `[t_min, t_max]` (either end may be infinite);
//! - the reported `t` is `t*` rounded to nearest f32 (ties to even); the closest hit is the one
//!   with the smallest exact `t*`, and among equal exact `t*` the lowest primitive id; `u`, `v`
//!   are the barycentric weights of vertices 1 and 2, rounded (not exact);
//! - a ray with a NaN or infinite origin or direction component, a direction whose largest component is below 2⁻⁶⁴, a NaN bound or
//!   a non-finite `t_min`, a NaN `t_max` or `t_min > t_max` hits nothing (`Ray::is_well_formed`); a hit whose `t*` rounds beyond the largest
//!   f32 is not reported.
//!
//! # How
//! Each triangle goes through an f64 filter with a proven error bound ([`arith`]'s docs), which
//! decides almost every pair; the rest (rays through edges and vertices, degenerate and edge-on
//! triangles, hits within ~1e-15 relative of an interval end, `t*` near an f32 rounding boundary)
//! fall back to exact big-integer arithmetic (`dashu`). Among the hits of one ray, the filter's
//! enclosing intervals pick the closest; when two intervals overlap, their exact `t*` decide.
//!
//! A bounding-volume hierarchy over the triangles' boxes culls the candidates, with a
//! conservative f64 slab test: each slab distance `(lo − o)/d` is computed with two roundings
//! (relative error ≤ 2u, u = 2⁻⁵³, no overflow or underflow on f32 inputs), and the entry/exit are
//! widened by `4u·|t|`, so the computed interval contains the exact one; a zero direction
//! component (either sign) tests the origin against the slab exactly. A node is skipped only when
//! its widened entry exceeds the upper bound of a hit already found, which no triangle inside it
//! with a smaller or equal `t*` can do (its `t*` lies in the node's exact interval). So the
//! culling never changes the answer: [`Exact`] equals the exact test applied to every triangle
//! (a test asserts it against [`brute_force`]).

pub mod arith;
pub mod figures;

pub use arith::{exact_hit, exact_line_t, ExactHit};
pub use figures::{
    any_figures, closest_figures, trace_any, trace_closest, ErrorFigures, NO_ORIGIN,
};

use crate::accel::{Accel, BuildStats, Counters};
use crate::geom::{Aabb, Hit, Ray};
use crate::scene::Scene;
use arith::{filter, Filtered, RayF64};
use glam::{DVec3, Vec3};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Most triangles in a leaf of the culling hierarchy.
const LEAF_SIZE: usize = 4;

/// One node of the culling hierarchy: a box, and either two children or a range of triangles.
#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: Aabb,
    /// Inner: index of the first child (the second follows it); leaf: first index into `order`.
    first: u32,
    /// 0 for an inner node, else the number of triangles.
    count: u32,
}

/// The exact reference over one scene.
pub struct Exact {
    scene: Arc<Scene>,
    tris: Vec<[Vec3; 3]>,
    nodes: Vec<Node>,
    order: Vec<u32>,
    depth: u32,
    /// (ray, triangle) pairs tested, and exact-arithmetic evaluations among all queries so far.
    pairs: AtomicU64,
    exact_calls: AtomicU64,
}

/// A hit found by the filter or the exact path, while resolving a ray's closest hit.
struct Cand {
    prim: u32,
    lo: f64,
    hi: f64,
    t: Option<f32>,
    u: f32,
    v: f32,
}

/// One (ray, triangle) decision: `None` for a certain miss.
fn decide(ray: &Ray, rf: &RayF64, tri: &[Vec3; 3], prim: u32, exact: &mut u64) -> Option<Cand> {
    match filter(rf, tri) {
        Filtered::Miss => None,
        Filtered::Hit { lo, hi, t, u, v } => Some(Cand {
            prim,
            lo,
            hi,
            t,
            u,
            v,
        }),
        Filtered::Unsure => {
            *exact += 1;
            let h = exact_hit(ray, tri)?;
            // The exact t* is known: enclose it tightly.
            let x = h.t_exact.to_f64().value();
            Some(Cand {
                prim,
                lo: next_down(x),
                hi: next_up(x),
                t: Some(h.t),
                u: h.u,
                v: h.v,
            })
        }
    }
}

fn next_up(x: f64) -> f64 {
    if x.is_nan() || x == f64::INFINITY {
        return x;
    }
    if x == 0.0 {
        return f64::from_bits(1);
    }
    let b = x.to_bits();
    f64::from_bits(if x > 0.0 { b + 1 } else { b - 1 })
}

fn next_down(x: f64) -> f64 {
    -next_up(-x)
}

/// Pick the exact closest hit among candidates: the smallest exact `t*`, then the lowest id.
fn resolve(ray: &Ray, tris: &[[Vec3; 3]], cands: &[Cand], exact: &mut u64) -> Option<Hit> {
    let best_hi = cands.iter().map(|c| c.hi).fold(f64::INFINITY, f64::min);
    let contenders: Vec<&Cand> = cands.iter().filter(|c| c.lo <= best_hi).collect();
    if contenders.len() == 1 {
        let c = contenders[0];
        let t = match c.t {
            Some(t) => t,
            None => {
                *exact += 1;
                exact_hit(ray, &tris[c.prim as usize])?.t
            }
        };
        return Some(Hit {
            t,
            prim: c.prim,
            u: c.u,
            v: c.v,
        });
    }
    // Overlapping enclosures: decide by the exact t*.
    let mut best: Option<(dashu_ratio::RBig, Hit)> = None;
    for c in contenders {
        *exact += 1;
        let Some(h) = exact_hit(ray, &tris[c.prim as usize]) else {
            continue;
        };
        let hit = Hit {
            t: h.t,
            prim: c.prim,
            u: h.u,
            v: h.v,
        };
        let better = match &best {
            None => true,
            Some((bt, bh)) => h.t_exact < *bt || (h.t_exact == *bt && hit.prim < bh.prim),
        };
        if better {
            best = Some((h.t_exact, hit));
        }
    }
    best.map(|(_, h)| h)
}

/// Conservative f64 interval of the ray's parameter inside a box, clipped to `[t_min, t_max]`.
fn box_interval(ray: &Ray, b: &Aabb) -> Option<(f64, f64)> {
    const W: f64 = 4.0 / 9_007_199_254_740_992.0;
    let (mut t0, mut t1) = (ray.t_min as f64, ray.t_max as f64);
    for k in 0..3 {
        let (o, d) = (ray.org[k], ray.dir[k]);
        let (lo, hi) = (b.min[k], b.max[k]);
        if d == 0.0 {
            if o < lo || o > hi {
                return None;
            }
            continue;
        }
        let dd = d as f64;
        let a = (lo as f64 - o as f64) / dd;
        let c = (hi as f64 - o as f64) / dd;
        let (near, far) = if a <= c { (a, c) } else { (c, a) };
        t0 = t0.max(near - near.abs() * W);
        t1 = t1.min(far + far.abs() * W);
        if t0 > t1 {
            return None;
        }
    }
    Some((t0, t1))
}

impl Exact {
    /// Build the reference (its culling hierarchy) over `scene`; never fails.
    pub fn new(scene: Arc<Scene>) -> Exact {
        let tris = scene.triangle_soup();
        let boxes: Vec<Aabb> = tris
            .iter()
            .map(|t| Aabb::new(t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2])))
            .collect();
        let mut order: Vec<u32> = (0..tris.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * tris.len().div_ceil(LEAF_SIZE) + 1);
        let mut depth = 0;
        if !tris.is_empty() {
            nodes.push(Node {
                bounds: Aabb::EMPTY,
                first: 0,
                count: 0,
            });
            let n = order.len();
            build(&boxes, &mut order, 0, n, &mut nodes, 0, 0, &mut depth);
        }
        Exact {
            scene,
            tris,
            nodes,
            order,
            depth,
            pairs: AtomicU64::new(0),
            exact_calls: AtomicU64::new(0),
        }
    }

    /// `(pairs, exact)`: (ray, triangle) pairs tested by closest-hit queries so far, and how many
    /// exact-arithmetic evaluations they needed (the filter decided the rest).
    pub fn decisions(&self) -> (u64, u64) {
        (
            self.pairs.load(Ordering::Relaxed),
            self.exact_calls.load(Ordering::Relaxed),
        )
    }

    /// The scene it was built over.
    pub fn scene(&self) -> &Arc<Scene> {
        &self.scene
    }

    /// The exact closest hit (see the module docs for the rules).
    pub fn closest(&self, ray: &Ray) -> Option<Hit> {
        self.closest_counted(ray, &mut crate::accel::NoCounters)
    }

    /// Whether any triangle is hit in the ray's interval, exactly.
    pub fn any(&self, ray: &Ray) -> bool {
        self.any_counted(ray, &mut crate::accel::NoCounters)
    }

    fn closest_counted<C: Counters>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        if !ray.is_well_formed() || self.nodes.is_empty() {
            return None;
        }
        let rf = RayF64::new(ray);
        let (mut tested, mut exact) = (0u64, 0u64);
        let mut cands: Vec<Cand> = Vec::new();
        let mut best_hi = f64::INFINITY;
        let mut stack: Vec<(u32, f64)> = Vec::with_capacity(64);
        if let Some((t0, _)) = box_interval(ray, &self.nodes[0].bounds) {
            stack.push((0, t0));
        }
        while let Some((ni, enter)) = stack.pop() {
            if enter > best_hi {
                continue;
            }
            let n = self.nodes[ni as usize];
            if n.count > 0 {
                c.leaf();
                for &p in &self.order[n.first as usize..(n.first + n.count) as usize] {
                    c.prim();
                    tested += 1;
                    if let Some(k) = decide(ray, &rf, &self.tris[p as usize], p, &mut exact) {
                        best_hi = best_hi.min(k.hi);
                        cands.push(k);
                    }
                }
                continue;
            }
            c.node();
            let (l, r) = (n.first, n.first + 1);
            let il = box_interval(ray, &self.nodes[l as usize].bounds);
            let ir = box_interval(ray, &self.nodes[r as usize].bounds);
            // Push the farther child first so the nearer one is visited first.
            match (il, ir) {
                (Some((a, _)), Some((b, _))) => {
                    if a <= b {
                        stack.push((r, b));
                        stack.push((l, a));
                    } else {
                        stack.push((l, a));
                        stack.push((r, b));
                    }
                }
                (Some((a, _)), None) => stack.push((l, a)),
                (None, Some((b, _))) => stack.push((r, b)),
                (None, None) => {}
            }
        }
        let hit = resolve(ray, &self.tris, &cands, &mut exact);
        self.pairs.fetch_add(tested, Ordering::Relaxed);
        self.exact_calls.fetch_add(exact, Ordering::Relaxed);
        hit
    }

    fn any_counted<C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
        if !ray.is_well_formed() || self.nodes.is_empty() {
            return false;
        }
        let rf = RayF64::new(ray);
        let mut stack: Vec<u32> = Vec::with_capacity(64);
        if box_interval(ray, &self.nodes[0].bounds).is_some() {
            stack.push(0);
        }
        while let Some(ni) = stack.pop() {
            let n = self.nodes[ni as usize];
            if n.count > 0 {
                c.leaf();
                for &p in &self.order[n.first as usize..(n.first + n.count) as usize] {
                    c.prim();
                    let tri = &self.tris[p as usize];
                    let hit = match filter(&rf, tri) {
                        Filtered::Miss => false,
                        Filtered::Hit { t: Some(_), .. } => true,
                        // Certain crossing but t* may round beyond f32: the exact path decides.
                        Filtered::Hit { t: None, .. } | Filtered::Unsure => {
                            exact_hit(ray, tri).is_some()
                        }
                    };
                    if hit {
                        return true;
                    }
                }
                continue;
            }
            c.node();
            for ch in [n.first, n.first + 1] {
                if box_interval(ray, &self.nodes[ch as usize].bounds).is_some() {
                    stack.push(ch);
                }
            }
        }
        false
    }
}

/// Build the subtree of `nodes[ni]` over `order[lo..hi]`: median split of the centroids along
/// their widest axis, leaves of at most [`LEAF_SIZE`] triangles (or of equal centroids).
#[allow(clippy::too_many_arguments)]
fn build(
    boxes: &[Aabb],
    order: &mut [u32],
    lo: usize,
    hi: usize,
    nodes: &mut Vec<Node>,
    ni: usize,
    level: u32,
    depth: &mut u32,
) {
    let items = &mut order[lo..hi];
    let mut bounds = Aabb::EMPTY;
    let (mut cmin, mut cmax) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for &p in items.iter() {
        let b = &boxes[p as usize];
        bounds = bounds.union(*b);
        let c = b.min.as_dvec3() + b.max.as_dvec3();
        (cmin, cmax) = (cmin.min(c), cmax.max(c));
    }
    nodes[ni].bounds = bounds;
    *depth = (*depth).max(level);
    let ext = cmax - cmin;
    if items.len() <= LEAF_SIZE || ext.max_element() <= 0.0 {
        nodes[ni].first = lo as u32;
        nodes[ni].count = items.len() as u32;
        return;
    }
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let key = |p: &u32| {
        let b = &boxes[*p as usize];
        b.min[axis] as f64 + b.max[axis] as f64
    };
    let mid = items.len() / 2;
    items.select_nth_unstable_by(mid, |a, b| key(a).total_cmp(&key(b)));
    let child = nodes.len();
    let empty = Node {
        bounds: Aabb::EMPTY,
        first: 0,
        count: 0,
    };
    nodes.extend([empty, empty]);
    nodes[ni].first = child as u32;
    nodes[ni].count = 0;
    build(boxes, order, lo, lo + mid, nodes, child, level + 1, depth);
    build(
        boxes,
        order,
        lo + mid,
        hi,
        nodes,
        child + 1,
        level + 1,
        depth,
    );
}

/// The exact test applied to every triangle, without the hierarchy: the definition [`Exact`] must
/// equal (slow; for tests).
pub fn brute_force(scene: &Scene, ray: &Ray) -> Option<Hit> {
    if !ray.is_well_formed() {
        return None;
    }
    let mut best: Option<(dashu_ratio::RBig, Hit)> = None;
    for (i, tri) in scene.triangle_soup().iter().enumerate() {
        if let Some(h) = exact_hit(ray, tri) {
            if best.as_ref().is_none_or(|(bt, _)| h.t_exact < *bt) {
                let hit = Hit {
                    t: h.t,
                    prim: i as u32,
                    u: h.u,
                    v: h.v,
                };
                best = Some((h.t_exact, hit));
            }
        }
    }
    best.map(|(_, h)| h)
}

/// The exact test of one triangle: `(t, u, v)` as a kernel returns them.
pub fn triangle(ray: &Ray, tri: &[Vec3; 3]) -> Option<(f32, f32, f32)> {
    if !ray.is_well_formed() {
        return None;
    }
    exact_hit(ray, tri).map(|h| (h.t, h.u, h.v))
}

impl Accel for Exact {
    fn name(&self) -> String {
        "exact".into()
    }

    fn params(&self) -> serde_json::Value {
        serde_json::json!({})
    }

    fn intersect<C: Counters>(&self, ray: &Ray, counters: &mut C) -> Option<Hit> {
        self.closest_counted(ray, counters)
    }

    fn occluded<C: Counters>(&self, ray: &Ray, counters: &mut C) -> bool {
        self.any_counted(ray, counters)
    }

    fn stats(&self) -> BuildStats {
        let leaves = self.nodes.iter().filter(|n| n.count > 0).count() as u64;
        BuildStats {
            nodes: self.nodes.len() as u64,
            leaves,
            empty_leaves: 0,
            references: self.order.len() as u64,
            bytes: (self.nodes.len() * std::mem::size_of::<Node>()
                + self.order.len() * 4
                + self.tris.len() * std::mem::size_of::<[Vec3; 3]>()) as u64,
            max_depth: self.depth,
            mean_leaf_depth: 0.0,
            sah_cost: None,
        }
    }

    fn validate(&self) -> Result<(), String> {
        let mut seen = vec![false; self.tris.len()];
        for (i, n) in self.nodes.iter().enumerate() {
            if n.count > 0 {
                for &p in &self.order[n.first as usize..(n.first + n.count) as usize] {
                    let t = &self.tris[p as usize];
                    if !t.iter().all(|v| n.bounds.contains(*v)) {
                        return Err(format!("triangle {p} sticks out of leaf {i}"));
                    }
                    seen[p as usize] = true;
                }
            } else {
                for ch in [n.first, n.first + 1] {
                    let c = &self.nodes[ch as usize].bounds;
                    if !(n.bounds.contains(c.min) && n.bounds.contains(c.max)) {
                        return Err(format!("child {ch} sticks out of node {i}"));
                    }
                }
            }
        }
        match seen.iter().position(|s| !s) {
            Some(p) => Err(format!("triangle {p} is in no leaf")),
            None => Ok(()),
        }
    }
}
