//! The stress generators. Each takes its [`Params`], the suite seed and the canonical name, and
//! returns a scene plus rays; see the `about` line of each entry of [`GENERATORS`].

use super::{Generated, Params, StressError, StressGenerator};
use crate::exact::NO_ORIGIN;
use crate::geom::{Hit, Ray};
use crate::kernel::plane_t;
use crate::procedural::{slivers as sliver_scene, Mesh, SliversParams};
use crate::rays::{cosine_hemisphere, secondary_origin, stream, QueryKind};
use crate::scene::Scene;
use crate::ulp::{next_down, next_up};
use glam::{DVec3, Vec3};
use rand::Rng;
use rand_pcg::Pcg64;
use std::collections::BTreeSet;
use std::f64::consts::PI;

const INF: f32 = f32::INFINITY;

/// Keys every ray-count parameter uses.
const N_KEY: (&str, &str) = ("n", "number of rays >= 1");
const QUERY_KEY: (&str, &str) = ("query", "closest|any (default closest)");

pub(crate) static GENERATORS: &[StressGenerator] = &[
    StressGenerator {
        name: "sphere_inside",
        about: "rays from inside a closed UV sphere centred at (o,o,o), aimed at every vertex, at edge midpoints and along edges, plus random rays: every ray must hit",
        keys: &[
            ("offset", "distance o of the centre from the origin on each axis, in [0, 1e8] (default 0)"),
            ("radius", "sphere radius (default max(1, 1e-5 o))"),
            ("rings", "latitude bands, 3..=256 (default 16)"),
            ("segments", "longitude segments, 3..=512 (default 2 rings)"),
            ("random", "extra rays from random interior points (default 1000)"),
        ],
        build: sphere_inside,
    },
    StressGenerator {
        name: "vertex_fan",
        about: "a closed double cone whose two apexes each have `valence` triangles; rays from inside at the apexes, spokes and rim: every ray must hit",
        keys: &[
            ("valence", "triangles around each apex, 3..=100000 (default 1000)"),
            N_KEY,
        ],
        build: vertex_fan,
    },
    StressGenerator {
        name: "plane_edges",
        about: "a tessellated plane (inexact spacing 0.1 at z = 0.3) hit exactly at its vertices and edges, vertically and obliquely: every ray must hit",
        keys: &[
            ("cells", "cells per side, 2..=200 (default 24)"),
            ("offset", "distance of the plane from the origin in x and y, in [0, 1e8] (default 0)"),
            N_KEY,
        ],
        build: plane_edges,
    },
    StressGenerator {
        name: "axis_zero",
        about: "axis-parallel rays with +0 and -0 components, origins on the slab planes of boxes and triangle vertices",
        keys: &[N_KEY],
        build: axis_zero,
    },
    StressGenerator {
        name: "split_planes",
        about: "rays lying in axis-aligned planes through vertices (where kd-tree, grid and octree split), over triangles lying in those planes",
        keys: &[N_KEY],
        build: split_planes,
    },
    StressGenerator {
        name: "lattice",
        about: "scene on [0,8]^3 built on a dyadic lattice; rays from lattice points through lattice points (node corners, cell vertices and edges of power-of-two grids)",
        keys: &[N_KEY],
        build: lattice,
    },
    StressGenerator {
        name: "grazing",
        about: "rays grazing a bumpy tessellated surface at angles 1e-1 .. 1e-7 rad",
        keys: &[N_KEY],
        build: grazing,
    },
    StressGenerator {
        name: "tiny",
        about: "triangles of size 1e-6 in the unit cube, aimed at their centroids, vertices and edges",
        keys: &[
            ("tris", "triangles, 1..=100000 (default 2000)"),
            ("size", "triangle size, in (0, 1] (default 1e-6)"),
            N_KEY,
        ],
        build: tiny,
    },
    StressGenerator {
        name: "huge",
        about: "triangles of size 1e6 (a closed box of side 2e6 plus huge crossing triangles) around unit-size ones; rays from near the origin: every ray must hit",
        keys: &[
            ("size", "size of the huge triangles, in (0, 1e30] (default 1e6)"),
            N_KEY,
        ],
        build: huge,
    },
    StressGenerator {
        name: "degenerate",
        about: "zero-area triangles (repeated vertices, collinear, a point) among ordinary ones, aimed at and along: a degenerate triangle is never hit",
        keys: &[N_KEY],
        build: degenerate,
    },
    StressGenerator {
        name: "coplanar",
        about: "stacked coplanar triangles: duplicates, reversed windings, overlaps, planes one ulp apart; equal t must go to the lowest primitive",
        keys: &[N_KEY],
        build: coplanar,
    },
    StressGenerator {
        name: "slivers",
        about: "long thin triangles (5 x 1e-4) in a box of 20, aimed at points on them (ill-conditioned kernels)",
        keys: &[
            ("tris", "slivers, 1..=100000 (default 3000)"),
            ("width", "sliver width, in (0, 1] (default 1e-4)"),
            N_KEY,
        ],
        build: slivers,
    },
    StressGenerator {
        name: "self_hit",
        about: "secondary rays leaving surfaces (slivers, a far sphere, a soup), offset along the normal as the ray sets do or starting exactly on the surface: self-hit rate",
        keys: &[
            ("offset", "normal|zero: origin moved off the surface as rays::secondary_origin does, or the surface point itself (default normal)"),
            ("surface", "slivers|sphere|soup (default slivers)"),
            N_KEY,
        ],
        build: self_hit,
    },
    StressGenerator {
        name: "denormal",
        about: "directions with denormal components (one, two or all three), +-0 and ordinary ones mixed; all-denormal directions put hits near t = 1e38 or beyond f32",
        keys: &[N_KEY],
        build: denormal,
    },
    StressGenerator {
        name: "nonfinite",
        about: "NaN/Inf origins and directions, zero directions, NaN or infinite t_min, NaN t_max, t_min > t_max (none may hit: Ray::is_well_formed) beside legal rays with t_max = inf",
        keys: &[N_KEY, QUERY_KEY],
        build: nonfinite,
    },
    StressGenerator {
        name: "interval_ends",
        about: "t_max and t_min set to a hit's t and to its neighbouring floats (axis-aligned dyadic hits are exact, others rounded)",
        keys: &[N_KEY, QUERY_KEY],
        build: interval_ends,
    },
];

fn rng(seed: u64, name: &str) -> Pcg64 {
    // FNV-1a of the canonical name, so every case (and every parameter set) has its own stream.
    let tag = name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    });
    stream(seed, tag, 0)
}

/// A ray over `[0, inf]`.
fn ray(org: Vec3, dir: Vec3) -> Ray {
    Ray::new(org, dir, 0.0, INF)
}

/// A ray from `org` toward `target`, the direction rounded once from f64 (exact when the
/// difference is representable, e.g. by Sterbenz's lemma for nearby points).
fn aim(org: Vec3, target: Vec3) -> Ray {
    ray(org, (target.as_dvec3() - org.as_dvec3()).as_vec3())
}

fn unit(rng: &mut Pcg64) -> DVec3 {
    let z = 1.0 - 2.0 * rng.gen::<f64>();
    let phi = 2.0 * PI * rng.gen::<f64>();
    let s = (1.0 - z * z).max(0.0).sqrt();
    DVec3::new(s * phi.cos(), z, s * phi.sin())
}

fn in_box(rng: &mut Pcg64, lo: Vec3, hi: Vec3) -> Vec3 {
    let (l, h) = (lo.as_dvec3(), hi.as_dvec3());
    (l + (h - l) * DVec3::new(rng.gen(), rng.gen(), rng.gen()))
        .as_vec3()
        .clamp(lo, hi)
}

/// A point of triangle `tri` at random barycentrics, computed in f64 and rounded once.
fn point_on(rng: &mut Pcg64, tri: &[Vec3; 3]) -> Vec3 {
    let (mut u, mut v) = (rng.gen::<f64>(), rng.gen::<f64>());
    if u + v > 1.0 {
        (u, v) = (1.0 - u, 1.0 - v);
    }
    let [a, b, c] = tri.map(|p| p.as_dvec3());
    (a + (b - a) * u + (c - a) * v).as_vec3()
}

/// Every vertex, then the points at `fractions` along every edge (from its lower-numbered end),
/// computed in f64 from the f32 endpoints and rounded once.
fn vertex_and_edge_targets(scene: &Scene, fractions: &[f64]) -> Vec<Vec3> {
    let mut edges = BTreeSet::new();
    for t in scene.indices() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edges.insert((a.min(b), a.max(b)));
        }
    }
    let p = scene.positions();
    let mut out = p.to_vec();
    for &(a, b) in &edges {
        let (pa, pb) = (p[a as usize].as_dvec3(), p[b as usize].as_dvec3());
        out.extend(fractions.iter().map(|&f| (pa + (pb - pa) * f).as_vec3()));
    }
    out
}

/// At most `n` of `items`, chosen at random without repetition (all of them, in order, when
/// there are at most `n`).
fn subsample<T: Copy>(rng: &mut Pcg64, items: &[T], n: usize) -> Vec<T> {
    if items.len() <= n {
        return items.to_vec();
    }
    rand::seq::index::sample(rng, items.len(), n)
        .into_iter()
        .map(|i| items[i])
        .collect()
}

fn closest(scene: Scene, rays: Vec<Ray>) -> Generated {
    Generated {
        scene,
        rays,
        query: QueryKind::Closest,
        origins: None,
    }
}

fn sphere_inside(p: &Params, seed: u64, name: &str) -> Result<Generated, StressError> {
    let offset = p.nonneg("offset", 0.0, 1e8)?;
    let radius = p.pos("radius", (1e-5 * offset).max(1.0), 1e12)?;
    let rings = p.count("rings", 16, 3, 256)? as u32;
    let segments = p.count("segments", 2 * rings as usize, 3, 512)? as u32;
    let random = p.count("random", 1000, 0, 1_000_000)?;
    let mut rng = rng(seed, name);
    // The centre is an f32 point, so rays from it toward a vertex are exact differences.
    let c = Vec3::splat(offset as f32);
    let mut m = Mesh::default();
    m.uv_sphere(c.as_dvec3(), rings, segments, |_| radius);
    let scene = m.into_scene(name)?;
    let mut rays: Vec<Ray> = vertex_and_edge_targets(&scene, &[0.5, 0.25, 1e-3])
        .into_iter()
        .map(|t| aim(c, t))
        .collect();
    let targets = scene.positions().to_vec();
    for i in 0..random {
        let org = (c.as_dvec3() + unit(&mut rng) * radius * 0.5 * rng.gen::<f64>()).as_vec3();
        rays.push(if i % 2 == 0 {
            aim(org, targets[rng.gen_range(0..targets.len())])
        } else {
            ray(org, unit(&mut rng).as_vec3())
        });
    }
    Ok(closest(scene, rays))
}

fn vertex_fan(p: &Params, seed: u64, name: &str) -> Result<Generated, StressError> {
    let valence = p.count("valence", 1000, 3, 100_000)?;
    let n = p.count("n", 4000, 1, 1_000_000)?;
    let mut rng = rng(seed, name);
    let mut m = Mesh::default();
    let top = m.vert(Vec3::new(0.0, 0.5, 0.0));
    let bottom = m.vert(Vec3::new(0.0, -0.5, 0.0));
    let rim: Vec<u32> = (0..valence)
        .map(|i| {
            let phi = 2.0 * PI * i as f64 / valence as f64;
            m.vert(DVec3::new(phi.cos(), 0.0, phi.sin()).as_vec3())
        })
        .collect();
    for i in 0..valence {
        let (a, b) = (rim[i], rim[(i + 1) % valence]);
        m.tri(top, b, a);
        m.tri(bottom, a, b);
    }
    let scene = m.into_scene(name)?;
    let targets = vertex_and_edge_targets(&scene, &[0.5, 0.25, 1e-3]);
    let apexes = [scene.positions()[0], scene.positions()[1]];
    let mut rays = Vec::with_capacity(n);
    // Exactly at the apexes: along the axis from on-axis points, and obliquely from the centre.
    for k in 0..n.min(64) {
        let y = (k as f32 / 64.0) - 0.5;
        rays.push(aim(Vec3::new(0.0, y * 0.9, 0.0), apexes[k % 2]));
    }
    let picked = subsample(&mut rng, &targets, n.saturating_sub(rays.len()));
    for (i, t) in picked.into_iter().enumerate() {
        let org = if i % 2 == 0 {
            Vec3::ZERO
        } else {
            // A random point well inside the cone.
            (unit(&mut rng) * DVec3::new(0.3, 0.1, 0.3) * rng.gen::<f64>()).as_vec3()
        };
        rays.push(aim(org, t));
    }
    Ok(closest(scene, rays))
}

fn plane_edges(p: &Params, seed: u64, name: &str) -> Result<Generated, StressError> {
    let cells = p.count("cells", 24, 2, 200)?;
    let offset = p.nonneg("offset", 0.0, 1e8)?;
    let n = p.count("n", 4000, 1, 1_000_000)?;
    let mut rng = rng(seed, name);
    let (x0, z) = (offset - 1.2, 0.3f64);
    let at = |i: usize, j: usize| {
        Vec3::new(
            (x0 + 0.1 * i as f64) as f32,
            (x0 + 0.1 * j as f64) as f32,
            z as f32,
        )
    };
    let mut m = Mesh::default();
    let mut grid = vec![vec![0u32; cells + 1]; cells + 1];
    for (i, row) in grid.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = m.vert(at(i, j));
        }
    }
    for i in 0..cells {
        for j in 0..cells {
            // Alternate the diagonal so vertices have valence 4 and 8.
            let (a, b, c, d) = (
                grid[i][j],
                grid[i + 1][j],
                grid[i + 1][j + 1],
                grid[i][j + 1],
            );
            if (i + j) % 2 == 0 {
                m.quad(a, b, c, d);
            } else {
                m.tri(a, b, d);
                m.tri(b, c, d);
            }
        }
    }
    let scene = m.into_scene(name)?;
    // Interior vertices and interior edge points only: every target has plane on all sides.
    let lo = at(0, 0);
    let hi = at(cells, cells);
    let inner = |t: &Vec3| t.x > lo.x && t.y > lo.y && t.x < hi.x && t.y < hi.y;
    let targets: Vec<Vec3> = vertex_and_edge_targets(&scene, &[0.5, 0.25])
        .into_iter()
        .filter(inner)
        .collect();
    let picked = subsample(&mut rng, &targets, n);
    let rays = picked
        .into_iter()
        .enumerate()
        .map(|(i, t)| match i % 3 {
            // Straight down through the target: the ray passes exactly through it.
            0 => ray(Vec3::new(t.x, t.y, t.z + 1.0), Vec3::new(0.0, 0.0, -1.0)),
            // Straight up from below with -0 side components.
            1 => ray(Vec3::new(t.x, t.y, t.z - 0.75), Vec3::new(-0.0, -0.0, 1.0)),
            _ => {
                let mut o = unit(&mut rng);
                o.z = o.z.abs().max(0.2);
                aim((t.as_dvec3() + o * 1.5).as_vec3(), t)
            }
        })
        .collect();
    Ok(closest(scene, rays))
}

/// A few axis-aligned boxes and a triangle soup in the unit cube (the common backdrop).
fn boxes_and_soup(rng: &mut Pcg64, boxes: usize, soup: usize) -> Mesh {
    let mut m = Mesh::default();
    for _ in 0..boxes {
        let lo = in_box(rng, Vec3::ZERO, Vec3::splat(0.8));
        let hi = lo + in_box(rng, Vec3::splat(0.05), Vec3::splat(0.2));
        m.aa_box(lo, hi);
    }
    for _ in 0..soup {
        let c = in_box(rng, Vec3::ZERO, Vec3::ONE).as_dvec3();
        let v: [u32; 3] = std::array::from_fn(|_| {
            m.vert((c + (DVec3::new(rng.gen(), rng.gen(), rng.gen()) - 0.5) * 0.08).as_vec3())
        });
        m.tri(v[0], v[1], v[2]);
    }
    m
}

/// A random origin in `scene`'s box (grown by a tenth), each coordinate snapped with probability
/// 1/2 to the same coordinate of a random vertex (so it lies on slab and split planes).
fn snapped_origin(rng: &mut Pcg64, scene: &Scene) -> Vec3 {
    let b = scene.bounds();
    let g = b.extent() * 0.1;
    let mut o = in_box(rng, b.min - g, b.max + g);
    for a in 0..3 {
        if rng.gen_bool(0.5) {
            o[a] = scene.positions()[rng.gen_range(0..scene.positions().len())][a];
        }
    }
    o
}

/// `±0.0` at random.
fn signed_zero(rng: &mut Pcg64) -> f32 {
    if rng.gen_bool(0.5) {
        0.0
    } else {
        -0.0
    }
}

fn axis_zero(p: &Params, seed: u64, name: &str) -> Result<Generated, StressError> {
    let n = p.count("n", 4000, 1, 1_000_000)?;
    let mut rng = rng(seed, name);
    let scene = boxes_and_soup(&mut rng, 12, 400).into_scene(name)?;
    let rays = (0..n)
        .map(|i| {
            let o = snapped_origin(&mut rng, &scene);
            let mut d = Vec3::new(
                signed_zero(&mut rng),
                signed_zero(&mut rng),
                signed_zero(&mut rng),
            );
            let a = i % 3;
            d[a] = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
            if i % 4 == 3 {
                // Two non-zero components, one ±0.
                d[(a + 1) % 3] = rng.gen_range(-1.0..1.0);
            }
            ray(o, d)
        })
        .collect();
    Ok(closest(scene, rays))
}

/// Dyadic split positions inside the unit cube (where median splits of [0,1] land).
const SPLITS: [f32; 4] = [0.5, 0.25, 0.75, 0.375];

fn split_planes(p: &Params, seed: u64, name: &str) -> Result<Generated, StressError> {
    let n = p.count("n", 4000, 1, 1_000_000)?;
    let mut rng = rng(seed, name);
    let mut m = boxes_and_soup(&mut rng, 0, 300);
    // Tessellated quads lying in the split planes, and triangles with vertices on them.
    for (k, &s) in SPLITS.iter().enumerate() {
        let axis = k % 3;
        let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
        for i in 0..4 {
            for j in 0..4 {
                let corner = |di: usize, dj: usize| {
                    let mut q = Vec3::ZERO;
                    q[axis] = s;
                    q[u] = (i + di) as f32 * 0.125 + 0.25;
                    q[w] = (j + dj) as f32 * 0.125 + 0.25;
                    q
                };
                let v = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)].map(|q| m.vert(q));
                m.quad(v[0], v[1], v[2], v[3]);
            }
        }
        for _ in 0..40 {
            let c = in_box(&mut rng, Vec3::ZERO, Vec3::ONE);
            let v: [u32; 3] = std::array::from_fn(|l| {
                let mut q = c + in_box(&mut rng, Vec3::splat(-0.1), Vec3::splat(0.1));
                if l < 2 {
                    q[axis] = s;
                }
                m.vert(q)
            });
            m.tri(v[0], v[1], v[2]);
        }
    }
    let scene = m.into_scene(name)?;
    let rays = (0..n)
        .map(|i| {
            let k = rng.gen_range(0..SPLITS.len());
            let (axis, s) = (k % 3, SPLITS[k]);
            let mut o = in_box(&mut rng, Vec3::splat(-0.1), Vec3::splat(1.1));
            let mut d = unit(&mut rng).as_vec3();
            match i % 4 {
                // In the plane: the origin on it, the direction component ±0.
                0 | 1 => {
                    o[axis] = s;
                    d[axis] = signed_zero(&mut rng);
                }
                // In the plane and along a tessellation line of its quads.
                2 => {
                    o[axis] = s;
                    o[(axis + 1) % 3] = 0.25 + 0.125 * rng.gen_range(0..5) as f32;
                    d = Vec3::ZERO;
                    d[(axis + 2) % 3] = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                    o[(axis + 2) % 3] = if d[(axis + 2) % 3] > 0.0 { -0.1 } else { 1.1 };
                }
                // Across the plane, through a vertex of its quads.
                _ => {
                    let mut t = Vec3::splat(0.25 + 0.125 * rng.gen_range(0..5) as f32);
                    t[(axis + 1) % 3] = 0.25 + 0.125 * rng.gen_range(0..5) as f32;
                    t[axis] = s;
                    return aim(o, t);
                }
            }
            ray(o, d)
        })
        .collect();
    Ok(closest(scene, rays))
}

fn lattice(p: &Params, seed: u64, name: &str) -> Result<Generated, StressError> {
    let n = p.count("n", 4000, 1, 1_000_000)?;
    let mut rng = rng(seed, name);
    let mut m = Mesh::default();
    let q = |rng: &mut Pcg64, steps: u32| rng.gen_range(0..=8 * steps) as f32 / steps as f32;
    // Two corner triangles fix the bounds to exactly [0,8]^3.
    let tri = |m: &mut Mesh, a: Vec3, b: Vec3, c: Vec3| {
        let v = [m.vert(a), m.vert(b), m.vert(c)];
        m.tri(v[0], v[1], v[2]);
    };
    tri(
        &mut m,
        Vec3::ZERO,
        Vec3::new(0.5, 0.0, 0.0),
        Vec3::new(0.0, 0.5, 0.0),
    );
    tri(
        &mut m,
        Vec3::splat(8.0),
        Vec3::new(7.5, 8.0, 8.0),
        Vec3::new(8.0, 7.5, 8.0),
    );
    // Unit quads lying in integer planes (cell faces), and triangles between lattice points.
    for _ in 0..300 {
        let axis = rng.gen_range(0..3);
        let mut lo =
            Vec3::new(q(&mut rng, 1), q(&mut rng, 1), q(&mut rng, 1)).min(Vec3::splat(7.0));
        lo[axis] = q(&mut rng, 1);
        let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
        let mut c = [lo; 4];
        c[1][u] += 1.0;
        c[2][u] += 1.0;
        c[2][w] += 1.0;
        c[3][w] += 1.0;
        let v = c.map(|p| m.vert(p));
        m.quad(v[0], v[1], v[2], v[3]);
    }
    for _ in 0..300 {
        let a = Vec3::new(q(&mut rng, 2), q(&mut rng, 2), q(&mut rng, 2));
        let v: [Vec3; 3] = std::array::from_fn(|_| {
            (a + Vec3::new(
                rng.gen_range(-2..=2) as f32,
                rng.gen_range(-2..=2) as f32,
                rng.gen_range(-2..=2) as f32,
            ) * 0.5)
                .clamp(Vec3::ZERO, Vec3::splat(8.0))
        });
        tri(&mut m, v[0], v[1], v[2]);
    }
    let scene = m.into_scene(name)?;
    let rays = (0..n)
        .map(|i| {
            let o =
                Vec3::new(q(&mut rng, 4), q(&mut rng, 4), q(&mut rng, 4)) * 1.25 - Vec3::splat(1.0);
            match i % 3 {
                // Along lattice lines (cell edges).
                0 => {
                    let mut d = Vec3::ZERO;
                    d[rng.gen_range(0..3)] = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                    ray(o.round(), d)
                }
                // Along cell diagonals through cell vertices.
                1 => ray(
                    o.round(),
                    Vec3::new(
                        if rng.gen_bool(0.5) { 1.0 } else { -1.0 },
                        if rng.gen_bool(0.5) { 1.0 } else { -1.0 },
                        if rng.gen_bool(0.5) { 0.0 } else { 1.0 },
                    ),
                ),
                // From a lattice point to another (exact dyadic difference).
                _ => {
                    let t = Vec3::new(q(&mut rng, 4), q(&mut rng, 4), q(&mut rng, 4));
                    if t == o {
                        ray(o, Vec3::X)
                    } else {
                        aim(o, t)
                    }
                }
            }
        })
        .collect();
    Ok(closest(scene, rays))
}

fn grazing(p: &Params, seed: u64, name: &str) -> Result<Generated, StressError> {
    let n = p.count("n", 4000, 1, 1_000_000)?;
    let mut rng = rng(seed, name);
    let k = 40usize;
    let mut m = Mesh::default();
    let h = |x: f64, y: f64| 0.02 * (7.0 * x).sin() * (5.0 * y).cos();
    let mut grid = vec![vec![0u32; k + 1]; k + 1];
    for (i, row) in grid.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            let (x, y) = (i as f64 / k as f64, j as f64 / k as f64);
            *v = m.vert(DVec3::new(x, y, h(x, y)).as_vec3());
        }
    }
    for i in 0..k {
        for j in 0..k {
            m.quad(
                grid[i][j],
                grid[i + 1][j],
                grid[i + 1][j + 1],
                grid[i][j + 1],
            );
        }
    }
    let scene = m.into_scene(name)?;
    let rays = (0..n)
        .map(|_| {
            let i = rng.gen_range(0..scene.num_triangles());
            let tri = scene.triangle(i);
            let pt = point_on(&mut rng, &tri).as_dvec3();
            let nrm = scene.geometric_normal(i).as_dvec3().normalize();
            let tangent = nrm.cross(unit(&mut rng)).normalize();
            let angle = 10f64.powf(-rng.gen_range(1.0..7.0));
            let side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
            let d = tangent * angle.cos() + nrm * (side * angle.sin());
            let o = pt - d * rng.gen_range(0.2..1.0);
            ray(o.as_vec3(), d.as_vec3())
        })
        .collect();
    Ok(closest(scene, rays))
}

fn tiny(p: &Params, seed: u64, name: &str) -> Result<Generated, StressError> {
    let tris = p.count("tris", 2000, 1, 100_000)?;
    let size = p.pos("size", 1e-6, 1.0)?;
    let n = p.count("n", 4000, 1, 1_000_000)?;
    let mut rng = rng(seed, name);
    let mut m = Mesh::default();
    for _ in 0..tris {
        let c = in_box(&mut rng, Vec3::ZERO, Vec3::ONE).as_dvec3();
        let v: [u32; 3] = std::array::from_fn(|_| m.vert((c + unit(&mut rng) * size).as_vec3()));
        m.tri(v[0], v[1], v[2]);
    }
    let scene = m.into_scene(name)?;
    let rays = (0..n)
        .map(|i| {
            let tri = scene.triangle(rng.gen_range(0..scene.num_triangles()));
            let t = match i % 4 {
                0 => ((tri[0].as_dvec3() + tri[1].as_dvec3() + tri[2].as_dvec3()) / 3.0).as_vec3(),
                1 => tri[i % 3],
                2 => ((tri[0].as_dvec3() + tri[1].as_dvec3()) * 0.5).as_vec3(),
                _ => point_on(&mut rng, &tri),
            };
            let o = (t.as_dvec3() + unit(&mut rng) * rng.gen_range(1e-5..2.0)).as_vec3();
            aim(o, t)
        })
        .collect();
    Ok(closest(scene, rays))
}

fn huge(p: &Params, seed: u64, name: &str) -> Result<Generated, StressError> {
    let size = p.pos("size", 1e6, 1e30)?;
    let n = p.count("n", 4000, 1, 1_000_000)?;
    let mut rng = rng(seed, name);
    let mut m = Mesh::default();
    let s = size as f32;
    m.aa_box(Vec3::splat(-s), Vec3::splat(s));
    for _ in 0..200 {
        let v: [u32; 3] = std::array::from_fn(|_| m.vert((unit(&mut rng) * size * 0.9).as_vec3()));
        m.tri(v[0], v[1], v[2]);
    }
    for _ in 0..200 {
        let c = unit(&mut rng) * rng.gen_range(0.5..5.0);
        let v: [u32; 3] = std::array::from_fn(|_| m.vert((c + unit(&mut rng)).as_vec3()));
        m.tri(v[0], v[1], v[2]);
    }
    let scene = m.into_scene(name)?;
    let rays = (0..n)
        .map(|i| {
            let o = (unit(&mut rng) * rng.gen_range(0.0..10.0)).as_vec3();
            if i % 2 == 0 {
                let v = scene.positions()[rng.gen_range(0..scene.positions().len())];
                aim(o, v)
            } else {
                ray(o, unit(&mut rng).as_vec3())
            }
        })
        .collect();
    Ok(closest(scene, rays))
}

fn degenerate(p: &Params, seed: u64, name: &str) -> Result<Generated, StressError> {
    let n = p.count("n", 4000, 1, 1_000_000)?;
    let mut rng = rng(seed, name);
    let mut m = boxes_and_soup(&mut rng, 0, 300);
    let mut degenerate = Vec::new();
    for k in 0..600 {
        // Dyadic points so collinear triples are exactly collinear in f32.
        let a = (in_box(&mut rng, Vec3::ZERO, Vec3::ONE) * 256.0).round() / 256.0;
        let d = Vec3::new(
            rng.gen_range(-8..=8) as f32,
            rng.gen_range(-8..=8) as f32,
            rng.gen_range(-8..=8) as f32,
        ) / 256.0;
        let (va, vb) = (m.vert(a), m.vert(a + d));
        let tri = match k % 4 {
            0 => [va, va, vb],                  // repeated vertex
            1 => [va, vb, m.vert(a + d * 2.0)], // collinear, exactly
            2 => [va, va, va],                  // a point
            _ => [va, m.vert(a + d * 0.5), vb], // collinear, middle vertex in the middle
        };
        degenerate.push(m.t.len());
        m.tri(tri[0], tri[1], tri[2]);
    }
    let scene = m.into_scene(name)?;
    let rays = (0..n)
        .map(|i| {
            let tri = scene.triangle(degenerate[rng.gen_range(0..degenerate.len())]);
            let (a, b) = (tri[0], if tri[2] != tri[0] { tri[2] } else { tri[1] });
            match i % 3 {
                // Along the degenerate triangle's line.
                0 if a != b => {
                    let o = (a.as_dvec3() - (b.as_dvec3() - a.as_dvec3()) * 3.0).as_vec3();
                    aim(o, a)
                }
                // At one of its points, from anywhere.
                1 => aim(
                    in_box(&mut rng, Vec3::splat(-0.5), Vec3::splat(1.5)),
                    [a, b][i % 2],
                ),
                _ => aim(
                    in_box(&mut rng, Vec3::splat(-0.5), Vec3::splat(1.5)),
                    ((a.as_dvec3() + b.as_dvec3()) * 0.5).as_vec3(),
                ),
            }
        })
        .collect();
    Ok(closest(scene, rays))
}

fn coplanar(p: &Params, seed: u64, name: &str) -> Result<Generated, StressError> {
    let n = p.count("n", 4000, 1, 1_000_000)?;
    let mut rng = rng(seed, name);
    let mut m = Mesh::default();
    let z = 0.5f32;
    let flat = |rng: &mut Pcg64, z: f32| {
        let c = in_box(rng, Vec3::splat(0.2), Vec3::splat(0.8));
        std::array::from_fn::<Vec3, 3, _>(|_| {
            let q = c + in_box(rng, Vec3::splat(-0.3), Vec3::splat(0.3));
            Vec3::new(q.x, q.y, z)
        })
    };
    for k in 0..400 {
        let zk = match k % 8 {
            5 => next_up(z),
            6 => next_down(z),
            7 => next_up(next_up(z)),
            _ => z,
        };
        let t = flat(&mut rng, zk);
        let v = t.map(|p| m.vert(p));
        m.tri(v[0], v[1], v[2]);
        match k % 4 {
            0 => m.tri(v[0], v[1], v[2]), // the same indices again
            1 => m.tri(v[0], v[2], v[1]), // reversed winding
            2 => {
                // Separate vertices with the same coordinates.
                let w = t.map(|p| m.vert(p));
                m.tri(w[1], w[2], w[0]);
            }
            _ => {}
        }
    }
    // A tilted plane: a large triangle split into pieces whose vertices are rounded (nearly
    // coplanar), plus exact copies.
    let big = [
        DVec3::new(0.0, 0.0, 0.1),
        DVec3::new(1.0, 0.1, 0.3),
        DVec3::new(0.2, 1.0, 0.9),
    ];
    let bary = |u: f64, v: f64| (big[0] + (big[1] - big[0]) * u + (big[2] - big[0]) * v).as_vec3();
    let k = 8;
    for i in 0..k {
        for j in 0..k - i {
            let (u, v) = (i as f64 / k as f64, j as f64 / k as f64);
            let d = 1.0 / k as f64;
            let a = m.vert(bary(u, v));
            let b = m.vert(bary(u + d, v));
            let c = m.vert(bary(u, v + d));
            m.tri(a, b, c);
            m.tri(a, b, c);
        }
    }
    let scene = m.into_scene(name)?;
    let rays = (0..n)
        .map(|i| {
            let tri = scene.triangle(rng.gen_range(0..scene.num_triangles()));
            let t = point_on(&mut rng, &tri);
            let mut d = unit(&mut rng);
            if i % 2 == 0 {
                d = DVec3::new(d.x * 0.1, d.y * 0.1, 1.0);
            }
            let o = (t.as_dvec3() + d * rng.gen_range(0.2..1.0)).as_vec3();
            aim(o, t)
        })
        .collect();
    Ok(closest(scene, rays))
}

fn slivers(p: &Params, seed: u64, name: &str) -> Result<Generated, StressError> {
    let tris = p.count("tris", 3000, 1, 100_000)?;
    let width = p.pos("width", 1e-4, 1.0)?;
    let n = p.count("n", 4000, 1, 1_000_000)?;
    let scene = sliver_scene(
        name,
        &SliversParams {
            n: tris,
            width,
            seed,
            ..SliversParams::default()
        },
    )?;
    let mut rng = rng(seed, name);
    let b = scene.bounds();
    let rays = (0..n)
        .map(|_| {
            let tri = scene.triangle(rng.gen_range(0..scene.num_triangles()));
            aim(in_box(&mut rng, b.min, b.max), point_on(&mut rng, &tri))
        })
        .collect();
    Ok(closest(scene, rays))
}

#[derive(Clone, Copy, PartialEq)]
enum Surface {
    Slivers,
    Sphere,
    Soup,
}

fn self_hit(p: &Params, seed: u64, name: &str) -> Result<Generated, StressError> {
    let zero = p.choice("offset", false, &[("normal", false), ("zero", true)])?;
    let surface = p.choice(
        "surface",
        Surface::Slivers,
        &[
            ("slivers", Surface::Slivers),
            ("sphere", Surface::Sphere),
            ("soup", Surface::Soup),
        ],
    )?;
    let n = p.count("n", 4000, 1, 1_000_000)?;
    let mut rng = rng(seed, name);
    let scene = match surface {
        Surface::Slivers => sliver_scene(
            name,
            &SliversParams {
                n: 3000,
                seed,
                ..SliversParams::default()
            },
        )?,
        Surface::Sphere => {
            let mut m = Mesh::default();
            m.uv_sphere(DVec3::splat(1e5), 24, 48, |_| 10.0);
            m.into_scene(name)?
        }
        Surface::Soup => boxes_and_soup(&mut rng, 10, 2000).into_scene(name)?,
    };
    let mut rays = Vec::with_capacity(n);
    let mut origins = Vec::with_capacity(n);
    while rays.len() < n {
        let i = rng.gen_range(0..scene.num_triangles());
        let tri = scene.triangle(i);
        let (mut u, mut v) = (rng.gen::<f32>(), rng.gen::<f32>());
        if u + v > 1.0 {
            (u, v) = (1.0 - u, 1.0 - v);
        }
        // The primary ray arrived from a random side of the triangle.
        let nrm = scene.geometric_normal(i);
        let incoming = if rng.gen_bool(0.5) { nrm } else { -nrm };
        let primary = ray(Vec3::ZERO, -incoming);
        let hit = Hit {
            t: 1.0,
            prim: i as u32,
            u,
            v,
        };
        let Some((off, facing)) = secondary_origin(&scene, &primary, &hit) else {
            continue;
        };
        let org = if zero {
            let [a, b, c] = tri.map(|q| q.as_dvec3());
            (a + (b - a) * u as f64 + (c - a) * v as f64).as_vec3()
        } else {
            off
        };
        let d = cosine_hemisphere(facing.as_dvec3(), &mut rng);
        rays.push(ray(org, d.as_vec3()));
        origins.push(i as u32);
    }
    debug_assert!(origins.iter().all(|&o| o != NO_ORIGIN));
    Ok(Generated {
        scene,
        rays,
        query: QueryKind::Closest,
        origins: Some(origins),
    })
}

fn denormal(p: &Params, seed: u64, name: &str) -> Result<Generated, StressError> {
    let n = p.count("n", 4000, 1, 1_000_000)?;
    let mut rng = rng(seed, name);
    let scene = boxes_and_soup(&mut rng, 8, 600).into_scene(name)?;
    // A random sign times a magnitude drawn by `mag`.
    fn signed(rng: &mut Pcg64, mag: impl FnOnce(&mut Pcg64) -> f32) -> f32 {
        let x = mag(rng);
        if rng.gen_bool(0.5) {
            x
        } else {
            -x
        }
    }
    let den = |rng: &mut Pcg64| signed(rng, |r| f32::from_bits(r.gen_range(1..0x0080_0000)));
    let ordinary = |rng: &mut Pcg64| signed(rng, |r| r.gen_range(0.1..1.0));
    let rays = (0..n)
        .map(|i| {
            let o = snapped_origin(&mut rng, &scene);
            let mut d = Vec3::ZERO;
            let big = rng.gen_range(0..3);
            for a in 0..3 {
                d[a] = match (i % 4, a == big) {
                    (3, _) => den(&mut rng), // all three denormal
                    (_, true) => ordinary(&mut rng),
                    (0, false) => den(&mut rng), // one ordinary, two denormal
                    (1, false) if a == (big + 1) % 3 => den(&mut rng),
                    (1, false) => signed_zero(&mut rng), // one denormal, one ±0
                    // The smallest normal floats: 1/d near f32::MAX.
                    _ => ordinary(&mut rng) * f32::MIN_POSITIVE,
                };
            }
            ray(o, d)
        })
        .collect();
    Ok(closest(scene, rays))
}

fn nonfinite(p: &Params, seed: u64, name: &str) -> Result<Generated, StressError> {
    let n = p.count("n", 2000, 1, 1_000_000)?;
    let query = p.query(QueryKind::Closest)?;
    let mut rng = rng(seed, name);
    let scene = boxes_and_soup(&mut rng, 4, 500).into_scene(name)?;
    let nan = f32::NAN;
    let rays = (0..n)
        .map(|i| {
            let tri = scene.triangle(rng.gen_range(0..scene.num_triangles()));
            let mut r = aim(
                in_box(&mut rng, Vec3::splat(-0.5), Vec3::splat(1.5)),
                point_on(&mut rng, &tri),
            );
            let a = rng.gen_range(0..3);
            match i % 16 {
                0 => r.org[a] = nan,
                1 => r.org[a] = INF,
                2 => r.org[a] = -INF,
                3 => r.dir[a] = nan,
                4 => r.dir[a] = INF,
                5 => r.dir[a] = -INF,
                6 => r.dir = Vec3::ZERO,
                7 => r.dir = Vec3::splat(-0.0),
                8 => r.t_min = nan,
                9 => r.t_max = nan,
                10 => (r.t_min, r.t_max) = (2.0, 1.0),
                11 => (r.t_min, r.t_max) = (INF, INF),
                12 => r.org = Vec3::splat(nan),
                13 => r.t_min = -INF,
                // Legal controls, t_max = +inf.
                _ => {}
            }
            r
        })
        .collect();
    Ok(Generated {
        scene,
        rays,
        query,
        origins: None,
    })
}

fn interval_ends(p: &Params, seed: u64, name: &str) -> Result<Generated, StressError> {
    let n = p.count("n", 4000, 1, 1_000_000)?;
    let query = p.query(QueryKind::Closest)?;
    let mut rng = rng(seed, name);
    let mut m = boxes_and_soup(&mut rng, 0, 300);
    // Dyadic axis-aligned quads: axis rays from dyadic origins hit them at exact t.
    let mut quads = Vec::new();
    for k in 0..8 {
        let zq = 0.125 * (k + 1) as f32;
        let c = [
            Vec3::new(0.0, 0.0, zq),
            Vec3::new(1.0, 0.0, zq),
            Vec3::new(1.0, 1.0, zq),
            Vec3::new(0.0, 1.0, zq),
        ];
        let v = c.map(|p| m.vert(p));
        quads.push(zq);
        m.quad(v[0], v[1], v[2], v[3]);
    }
    let scene = m.into_scene(name)?;
    let mut rays = Vec::with_capacity(n);
    while rays.len() < n {
        let (r, t) = if rng.gen_bool(0.3) {
            let zq = quads[rng.gen_range(0..quads.len())];
            let o = Vec3::new(
                rng.gen_range(1..255) as f32 / 256.0,
                rng.gen_range(1..255) as f32 / 256.0,
                -0.5,
            );
            // Unit and non-unit (power of two) speeds: t = (zq + 0.5) / speed exactly.
            let speed = [1.0, 0.5, 4.0][rng.gen_range(0..3)];
            (ray(o, Vec3::new(0.0, 0.0, speed)), (zq + 0.5) / speed)
        } else {
            let i = rng.gen_range(0..scene.num_triangles());
            let tri = scene.triangle(i);
            let r = aim(
                in_box(&mut rng, Vec3::splat(-0.5), Vec3::splat(1.5)),
                point_on(&mut rng, &tri),
            );
            match plane_t(&tri, r.org, r.dir) {
                Some(t) if t > 0.0 => (r, t),
                _ => continue,
            }
        };
        let variants = [
            (0.0, t),
            (0.0, next_down(t)),
            (0.0, next_up(t)),
            (t, INF),
            (next_down(t), INF),
            (next_up(t), INF),
            (t, t),
            (next_down(t), next_down(t)),
        ];
        for (t_min, t_max) in variants.into_iter().take(n - rays.len()) {
            rays.push(Ray { t_min, t_max, ..r });
        }
    }
    Ok(Generated {
        scene,
        rays,
        query,
        origins: None,
    })
}
