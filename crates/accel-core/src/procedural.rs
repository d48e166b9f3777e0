//! Procedural, seeded scenes, named by specs `NAME[:key=value,...]` like structures.
//!
//! | generator | what |
//! |---|---|
//! | `sphere` | closed, watertight UV sphere of any size (`tris=N` or `rings=R,segments=S`) |
//! | `soup` | random triangle soup in the unit cube (`n`, `size`, `seed`) |
//! | `slivers` | random long thin triangles (`n`, `box`, `len`, `width`, `seed`): ill-conditioned kernels, self-hits |
//! | `stadium` | teapot in a stadium: a small dense seeded blob inside a huge sparse enclosure (`ratio`) |
//! | `rooms` | a grid of rooms: axis-aligned walls with door openings, floors, ceilings, furniture boxes |
//! | `segments2d` | 2-D: random segments in the unit square (extruded into walls, see [`crate::planar`]) |
//! | `floorplan2d` | 2-D: a floor plan of rooms, walls with door gaps, clutter |
//! | `cluster2d` | 2-D: a dense cluster of segments in an empty walled field (`ratio`) |
//!
//! Everything is deterministic: randomness comes only from `rand_pcg::Pcg64` seeded with the
//! spec's `seed`, trigonometry is evaluated in f64 and rounded once to f32, and every vertex is
//! computed once and shared by index, so shared vertices are bit-identical.

pub use crate::procspec::{ProcError, MAX_PROCEDURAL_TRIANGLES};

use crate::procspec::{check_size, parse_count, parse_nonneg, parse_pos};
use crate::scene::Scene;
use crate::spec::{parse_value, AccelSpec, ParamSet, SpecError};
use glam::{DVec3, Vec3};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::Serialize;
use std::f64::consts::PI;

/// A registered generator: name, description, keys and an example spec.
pub struct Generator {
    /// Name used in specs.
    pub name: &'static str,
    /// One-line description.
    pub about: &'static str,
    /// Valid keys with a description of their values.
    pub keys: &'static [(&'static str, &'static str)],
    /// An example spec.
    pub example: &'static str,
    build: BuildFn,
}

/// Builds a scene named by the canonical spec from its key/value pairs.
type BuildFn = fn(&str, &[(String, String)]) -> Result<Scene, ProcError>;

static GENERATORS: &[Generator] = &[
    Generator {
        name: "sphere",
        about: "closed watertight UV sphere (shared vertices bit-identical)",
        keys: SphereParams::KEYS,
        example: "sphere:tris=20000",
        build: |spec, pairs| {
            sphere(
                spec,
                &SphereParams::from_pairs("sphere", SphereParams::default(), pairs)
                    .map_err(ProcError::Param)?,
            )
        },
    },
    Generator {
        name: "soup",
        about: "random triangle soup in the unit cube",
        keys: SoupParams::KEYS,
        example: "soup:n=10000,seed=1,size=0.05",
        build: |spec, pairs| {
            soup(
                spec,
                &SoupParams::from_pairs("soup", SoupParams::default(), pairs)
                    .map_err(ProcError::Param)?,
            )
        },
    },
    Generator {
        name: "slivers",
        about: "random slivers: long thin triangles (ill-conditioned for kernels; self-hits of secondary rays)",
        keys: SliversParams::KEYS,
        example: "slivers:n=20000,box=20,len=5,width=1e-4,seed=1",
        build: |spec, pairs| {
            slivers(
                spec,
                &SliversParams::from_pairs("slivers", SliversParams::default(), pairs)
                    .map_err(ProcError::Param)?,
            )
        },
    },
    Generator {
        name: "stadium",
        about: "teapot in a stadium: a small dense blob inside a huge sparse enclosure",
        keys: StadiumParams::KEYS,
        example: "stadium:ratio=1000,tris=10000",
        build: |spec, pairs| {
            stadium(
                spec,
                &StadiumParams::from_pairs("stadium", StadiumParams::default(), pairs)
                    .map_err(ProcError::Param)?,
            )
        },
    },
    Generator {
        name: "rooms",
        about: "grid of rooms: axis-aligned walls with doors, floors, ceilings, furniture boxes",
        keys: RoomsParams::KEYS,
        example: "rooms:nx=4,ny=4,levels=1",
        build: |spec, pairs| {
            rooms(
                spec,
                &RoomsParams::from_pairs("rooms", RoomsParams::default(), pairs)
                    .map_err(ProcError::Param)?,
            )
        },
    },
    Generator {
        name: "segments2d",
        about: "2-D: random segments in the unit square, extruded into walls",
        keys: crate::procedural2d::SegmentsParams::KEYS,
        example: "segments2d:n=5000,seed=3",
        build: |spec, pairs| {
            crate::procedural2d::segments2d(
                spec,
                &crate::procedural2d::SegmentsParams::from_pairs(
                    "segments2d",
                    Default::default(),
                    pairs,
                )
                .map_err(ProcError::Param)?,
            )
        },
    },
    Generator {
        name: "floorplan2d",
        about: "2-D: floor plan, a grid of rooms with door gaps and clutter, extruded into walls",
        keys: crate::procedural2d::FloorplanParams::KEYS,
        example: "floorplan2d:rooms=64,seed=1",
        build: |spec, pairs| {
            crate::procedural2d::floorplan2d(
                spec,
                &crate::procedural2d::FloorplanParams::from_pairs(
                    "floorplan2d",
                    Default::default(),
                    pairs,
                )
                .map_err(ProcError::Param)?,
            )
        },
    },
    Generator {
        name: "cluster2d",
        about: "2-D: dense cluster of segments in an empty walled field (teapot in a stadium)",
        keys: crate::procedural2d::ClusterParams::KEYS,
        example: "cluster2d:n=5000,ratio=1000,seed=1",
        build: |spec, pairs| {
            crate::procedural2d::cluster2d(
                spec,
                &crate::procedural2d::ClusterParams::from_pairs(
                    "cluster2d",
                    Default::default(),
                    pairs,
                )
                .map_err(ProcError::Param)?,
            )
        },
    },
];

/// Every generator, in presentation order.
pub fn generators() -> &'static [Generator] {
    GENERATORS
}

/// Comma-separated generator names (for error messages).
pub fn generator_names() -> String {
    GENERATORS
        .iter()
        .map(|g| g.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Look up a generator by name.
pub fn find_generator(name: &str) -> Option<&'static Generator> {
    GENERATORS.iter().find(|g| g.name == name)
}

/// Generate the scene named by `spec` (e.g. `sphere:tris=20000`); the scene is named by the spec in
/// its canonical form (the [`AccelSpec`] display: names and pairs trimmed, in the order given).
pub fn generate(spec: &str) -> Result<Scene, ProcError> {
    let parsed: AccelSpec = spec.parse().map_err(|e| match e {
        SpecError::Malformed { reason, .. } => ProcError::Malformed {
            spec: spec.to_string(),
            reason,
        },
        other => ProcError::Param(other),
    })?;
    let g = find_generator(&parsed.name).ok_or_else(|| ProcError::UnknownGenerator {
        name: parsed.name.clone(),
        valid: generator_names(),
    })?;
    (g.build)(&parsed.to_string(), &parsed.params)
}

/// Indexed triangle mesh under construction (shared with the stress generators).
#[derive(Default)]
pub(crate) struct Mesh {
    pub(crate) p: Vec<Vec3>,
    pub(crate) t: Vec<[u32; 3]>,
}

impl Mesh {
    pub(crate) fn vert(&mut self, p: Vec3) -> u32 {
        self.p.push(p);
        (self.p.len() - 1) as u32
    }

    pub(crate) fn tri(&mut self, a: u32, b: u32, c: u32) {
        self.t.push([a, b, c]);
    }

    /// Two triangles `(a,b,c)`, `(a,c,d)`; counter-clockwise corners give the normal by the right-hand rule.
    pub(crate) fn quad(&mut self, a: u32, b: u32, c: u32, d: u32) {
        self.tri(a, b, c);
        self.tri(a, c, d);
    }

    /// An axis-aligned box with 8 shared corners and 12 outward-facing triangles.
    pub(crate) fn aa_box(&mut self, lo: Vec3, hi: Vec3) {
        let c = |i: usize, j: usize, k: usize| {
            Vec3::new([lo.x, hi.x][i], [lo.y, hi.y][j], [lo.z, hi.z][k])
        };
        let mut v = [[[0u32; 2]; 2]; 2];
        for (i, vi) in v.iter_mut().enumerate() {
            for (j, vij) in vi.iter_mut().enumerate() {
                for (k, vijk) in vij.iter_mut().enumerate() {
                    *vijk = self.vert(c(i, j, k));
                }
            }
        }
        let q = |i: [usize; 3]| v[i[0]][i[1]][i[2]];
        for f in [
            [[0, 0, 0], [0, 0, 1], [0, 1, 1], [0, 1, 0]],
            [[1, 0, 0], [1, 1, 0], [1, 1, 1], [1, 0, 1]],
            [[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1]],
            [[0, 1, 0], [0, 1, 1], [1, 1, 1], [1, 1, 0]],
            [[0, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 0]],
            [[0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]],
        ] {
            self.quad(q(f[0]), q(f[1]), q(f[2]), q(f[3]));
        }
    }

    /// A wall/slab piece perpendicular to `axis` at `at`, covering `lo..hi` on the other two axes:
    /// a box of that thickness, or a single two-triangle rectangle (normal `+axis`) when it is 0.
    fn piece(&mut self, axis: usize, at: f32, thickness: f32, mut lo: Vec3, mut hi: Vec3) {
        if thickness > 0.0 {
            lo[axis] = at - 0.5 * thickness;
            hi[axis] = at + 0.5 * thickness;
            self.aa_box(lo, hi);
        } else {
            let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
            let mut corner = |cu: f32, cw: f32| {
                let mut p = Vec3::ZERO;
                p[axis] = at;
                p[u] = cu;
                p[w] = cw;
                self.vert(p)
            };
            let a = corner(lo[u], lo[w]);
            let b = corner(hi[u], lo[w]);
            let c = corner(hi[u], hi[w]);
            let d = corner(lo[u], hi[w]);
            self.quad(a, b, c, d);
        }
    }

    /// A closed UV sphere: poles plus `rings - 1` rings of `segments` vertices; the radius may vary
    /// with direction. Outward orientation; no degenerate triangles (the poles are fans).
    pub(crate) fn uv_sphere(
        &mut self,
        center: DVec3,
        rings: u32,
        segments: u32,
        radius: impl Fn(DVec3) -> f64,
    ) {
        let mut at = |d: DVec3| self.vert((center + d * radius(d)).as_vec3());
        let north = at(DVec3::Y);
        let mut ring_start = Vec::with_capacity(rings as usize - 1);
        for r in 1..rings {
            let theta = PI * r as f64 / rings as f64;
            let (st, ct) = theta.sin_cos();
            ring_start.push(at(DVec3::new(st, ct, 0.0)));
            for s in 1..segments {
                let phi = 2.0 * PI * s as f64 / segments as f64;
                let (sp, cp) = phi.sin_cos();
                at(DVec3::new(st * cp, ct, st * sp));
            }
        }
        let south = at(-DVec3::Y);
        let v = |r: usize, s: u32| ring_start[r] + (s % segments);
        for s in 0..segments {
            self.tri(north, v(0, s + 1), v(0, s));
            for r in 0..ring_start.len() - 1 {
                self.quad(v(r, s), v(r, s + 1), v(r + 1, s + 1), v(r + 1, s));
            }
            self.tri(
                south,
                v(ring_start.len() - 1, s),
                v(ring_start.len() - 1, s + 1),
            );
        }
    }

    pub(crate) fn into_scene(self, name: &str) -> Result<Scene, ProcError> {
        Ok(Scene::new(name, self.p, self.t)?)
    }
}

/// Rings and segments for about `tris` triangles: `2·segments·(rings-1) >= tris`, bands roughly square.
pub fn sphere_resolution(tris: usize) -> (u32, u32) {
    let rings = ((tris as f64 / 4.0).sqrt().round() as u32).max(2);
    let segments = (tris.div_ceil(2 * (rings as usize - 1)) as u32).max(3);
    (rings, segments)
}

/// Triangle count of a UV sphere: `2·segments·(rings-1)`.
pub fn sphere_triangles(rings: u32, segments: u32) -> usize {
    2 * segments as usize * (rings as usize - 1)
}

/// Parameters of `sphere`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SphereParams {
    /// Target triangle count (exclusive with rings/segments).
    pub tris: Option<usize>,
    /// Latitude bands (>= 2).
    pub rings: Option<u32>,
    /// Longitude segments (>= 3).
    pub segments: Option<u32>,
    /// Radius.
    pub radius: f64,
}

impl Default for SphereParams {
    fn default() -> Self {
        SphereParams {
            tris: None,
            rings: None,
            segments: None,
            radius: 1.0,
        }
    }
}

impl ParamSet for SphereParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[
        ("tris", "target triangle count >= 1 (rounded up to 2*segments*(rings-1); not with rings/segments)"),
        ("rings", "latitude bands >= 2 (default 32)"),
        ("segments", "longitude segments >= 3 (default 2*rings)"),
        ("radius", "radius > 0 (default 1)"),
    ];
    fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        match key {
            "tris" => {
                self.tris = Some(parse_count(value, 1, MAX_PROCEDURAL_TRIANGLES as u64)? as usize)
            }
            "rings" => self.rings = Some(parse_count(value, 2, 1 << 20)? as u32),
            "segments" => self.segments = Some(parse_count(value, 3, 1 << 20)? as u32),
            "radius" => self.radius = parse_pos(value, 1e18)?,
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}

impl SphereParams {
    /// The (rings, segments) these parameters select.
    pub fn resolution(&self, spec: &str) -> Result<(u32, u32), ProcError> {
        match (self.tris, self.rings, self.segments) {
            (Some(_), Some(_), _) | (Some(_), _, Some(_)) => Err(ProcError::Invalid {
                spec: spec.to_string(),
                reason: "give either tris or rings/segments, not both".into(),
            }),
            (Some(t), None, None) => Ok(sphere_resolution(t)),
            (None, r, s) => {
                let rings = r.unwrap_or(32);
                Ok((rings, s.unwrap_or(2 * rings)))
            }
        }
    }
}

/// A closed, watertight UV sphere centred at the origin: `2 + (rings-1)·segments` vertices (each
/// computed once, so shared vertices are bit-identical), `2·segments·(rings-1)` outward-facing
/// triangles. The poles are triangle fans: `segments` thin triangles meet at each pole, none is
/// degenerate.
pub fn sphere(spec: &str, p: &SphereParams) -> Result<Scene, ProcError> {
    let (rings, segments) = p.resolution(spec)?;
    check_size(spec, sphere_triangles(rings, segments))?;
    let mut m = Mesh::default();
    let r = p.radius;
    m.uv_sphere(DVec3::ZERO, rings, segments, |_| r);
    m.into_scene(spec)
}

/// Parameters of `soup`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SoupParams {
    /// Number of triangles.
    pub n: usize,
    /// Seed.
    pub seed: u64,
    /// Triangle extent relative to the unit cube.
    pub size: f64,
}

impl Default for SoupParams {
    fn default() -> Self {
        SoupParams {
            n: 10_000,
            seed: 1,
            size: 0.05,
        }
    }
}

impl ParamSet for SoupParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[
        ("n", "number of triangles >= 1 (default 10000)"),
        ("seed", "random seed, unsigned integer (default 1)"),
        (
            "size",
            "triangle extent relative to the unit cube, in (0, 10] (default 0.05)",
        ),
    ];
    fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        match key {
            "n" => self.n = parse_count(value, 1, MAX_PROCEDURAL_TRIANGLES as u64)? as usize,
            "seed" => self.seed = parse_value(value, "an unsigned integer")?,
            "size" => self.size = parse_pos(value, 10.0)?,
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}

/// `n` independent triangles: centres uniform in the unit cube, corners within `size/2` of the centre on each axis.
pub fn soup(spec: &str, p: &SoupParams) -> Result<Scene, ProcError> {
    check_size(spec, p.n)?;
    let mut rng = Pcg64::seed_from_u64(p.seed);
    let mut m = Mesh::default();
    let unit = |rng: &mut Pcg64| DVec3::new(rng.gen::<f64>(), rng.gen::<f64>(), rng.gen::<f64>());
    for _ in 0..p.n {
        let c = unit(&mut rng);
        let v: [u32; 3] = std::array::from_fn(|_| {
            let q = c + (unit(&mut rng) - DVec3::splat(0.5)) * p.size;
            m.vert(q.as_vec3())
        });
        m.tri(v[0], v[1], v[2]);
    }
    m.into_scene(spec)
}

/// Parameters of `slivers`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SliversParams {
    /// Number of triangles.
    pub n: usize,
    /// Edge length of the cube the centres are drawn from.
    pub size: f64,
    /// Length of each sliver.
    pub len: f64,
    /// Width of each sliver (its short edge).
    pub width: f64,
    /// Seed.
    pub seed: u64,
}

impl Default for SliversParams {
    fn default() -> Self {
        SliversParams {
            n: 20_000,
            size: 20.0,
            len: 5.0,
            width: 1e-4,
            seed: 1,
        }
    }
}

impl ParamSet for SliversParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[
        ("n", "number of triangles >= 1 (default 20000)"),
        (
            "box",
            "edge of the cube of centres, in (0, 1e6] (default 20)",
        ),
        ("len", "sliver length, in (0, 1e6] (default 5)"),
        ("width", "sliver width, in (0, 1e6] (default 1e-4)"),
        ("seed", "random seed, unsigned integer (default 1)"),
    ];
    fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        match key {
            "n" => self.n = parse_count(value, 1, MAX_PROCEDURAL_TRIANGLES as u64)? as usize,
            "box" => self.size = parse_pos(value, 1e6)?,
            "len" => self.len = parse_pos(value, 1e6)?,
            "width" => self.width = parse_pos(value, 1e6)?,
            "seed" => self.seed = parse_value(value, "an unsigned integer")?,
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}

/// `n` slivers: centre uniform in a cube of edge `box` around the origin, a random direction of
/// length `len` through the centre, the third vertex `width` from one end, perpendicular to it.
/// Secondary rays leaving such a triangle are the classic self-hit case (issue #7's repro).
pub fn slivers(spec: &str, p: &SliversParams) -> Result<Scene, ProcError> {
    check_size(spec, p.n)?;
    let mut rng = Pcg64::seed_from_u64(p.seed);
    let mut m = Mesh::default();
    let unit_dir = |rng: &mut Pcg64| loop {
        let v = DVec3::new(rng.gen::<f64>(), rng.gen::<f64>(), rng.gen::<f64>()) * 2.0 - DVec3::ONE;
        let l = v.length();
        if l > 1e-3 && l <= 1.0 {
            break v / l;
        }
    };
    for _ in 0..p.n {
        let c = (DVec3::new(rng.gen::<f64>(), rng.gen::<f64>(), rng.gen::<f64>())
            - DVec3::splat(0.5))
            * p.size;
        let d = unit_dir(&mut rng);
        let e = loop {
            let e = unit_dir(&mut rng);
            let q = e - d * e.dot(d);
            if q.length() > 1e-3 {
                break q.normalize();
            }
        };
        let a = c + d * (0.5 * p.len);
        let b = c - d * (0.5 * p.len);
        let v = [
            m.vert(a.as_vec3()),
            m.vert(b.as_vec3()),
            m.vert((b + e * p.width).as_vec3()),
        ];
        m.tri(v[0], v[1], v[2]);
    }
    m.into_scene(spec)
}

/// Parameters of `stadium`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StadiumParams {
    /// Enclosure width divided by the object's nominal diameter (2).
    pub ratio: f64,
    /// Triangles of the dense object.
    pub tris: usize,
    /// Seed of the object's lumps.
    pub seed: u64,
}

impl Default for StadiumParams {
    fn default() -> Self {
        StadiumParams {
            ratio: 100.0,
            tris: 10_000,
            seed: 1,
        }
    }
}

impl ParamSet for StadiumParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[
        (
            "ratio",
            "enclosure width / object diameter, in [10, 1e7] (default 100)",
        ),
        ("tris", "triangles of the dense object >= 8 (default 10000)"),
        ("seed", "random seed of the object's shape (default 1)"),
    ];
    fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        match key {
            "ratio" => {
                let r = parse_pos(value, 1e7)?;
                if r < 10.0 {
                    return Err("expected a finite number in [10, 1e7]".into());
                }
                self.ratio = r;
            }
            "tris" => self.tris = parse_count(value, 8, MAX_PROCEDURAL_TRIANGLES as u64)? as usize,
            "seed" => self.seed = parse_value(value, "an unsigned integer")?,
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}

/// Teapot in a stadium. The object is a closed, lumpy, seeded blob (a UV sphere of radius 1 with
/// four smooth random bulges of height 0.1..0.35) resting just above the floor at the origin. The
/// enclosure is a box `[-W, W] × [0, W/2] × [-W, W]` with `W = ratio` (so its width is `ratio`
/// times the blob's nominal diameter 2) plus four sloped stands along the walls: 20 large triangles.
pub fn stadium(spec: &str, p: &StadiumParams) -> Result<Scene, ProcError> {
    let (rings, segments) = sphere_resolution(p.tris);
    check_size(spec, sphere_triangles(rings, segments) + 20)?;
    let mut rng = Pcg64::seed_from_u64(p.seed);
    let lumps: Vec<(DVec3, f64, f64)> = (0..4)
        .map(|_| {
            let z = 1.0 - 2.0 * rng.gen::<f64>();
            let phi = 2.0 * PI * rng.gen::<f64>();
            let s = (1.0 - z * z).max(0.0).sqrt();
            let d = DVec3::new(s * phi.cos(), z, s * phi.sin());
            (d, rng.gen_range(0.1..0.35), rng.gen_range(4.0..10.0))
        })
        .collect();
    let max_r = 1.0 + lumps.iter().map(|l| l.1).sum::<f64>();
    let mut m = Mesh::default();
    m.uv_sphere(DVec3::new(0.0, max_r, 0.0), rings, segments, |d| {
        1.0 + lumps
            .iter()
            .map(|&(c, a, s)| a * (-s * (1.0 - d.dot(c))).exp())
            .sum::<f64>()
    });
    let w = p.ratio as f32;
    let h = 0.5 * w;
    m.aa_box(Vec3::new(-w, 0.0, -w), Vec3::new(w, h, w));
    // Stands: from the floor at 0.6·W out to the wall at 0.3·height, one per side.
    for axis in [0usize, 2] {
        for sign in [-1.0f32, 1.0] {
            let other = 2 - axis;
            let pt = |a: f32, y: f32, o: f32| {
                let mut v = Vec3::new(0.0, y, 0.0);
                v[axis] = sign * a;
                v[other] = o;
                v
            };
            let q = [
                pt(0.6 * w, 0.0, -w),
                pt(0.6 * w, 0.0, w),
                pt(w, 0.3 * h, w),
                pt(w, 0.3 * h, -w),
            ];
            let i = q.map(|v| m.vert(v));
            m.quad(i[0], i[1], i[2], i[3]);
        }
    }
    m.into_scene(spec)
}

/// Parameters of `rooms`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RoomsParams {
    /// Rooms along x.
    pub nx: u32,
    /// Rooms along z (the floor plan is nx × ny; y is up).
    pub ny: u32,
    /// Storeys along y.
    pub levels: u32,
    /// Room width (x and z).
    pub size: f64,
    /// Storey height.
    pub height: f64,
    /// Door width.
    pub door: f64,
    /// Door height.
    pub door_height: f64,
    /// Wall and slab thickness (0: single zero-thickness planes).
    pub wall: f64,
    /// Furniture boxes per room.
    pub boxes: u32,
    /// Seed (door positions and furniture).
    pub seed: u64,
}

impl Default for RoomsParams {
    fn default() -> Self {
        RoomsParams {
            nx: 4,
            ny: 4,
            levels: 1,
            size: 4.0,
            height: 3.0,
            door: 1.0,
            door_height: 2.2,
            wall: 0.1,
            boxes: 1,
            seed: 1,
        }
    }
}

impl ParamSet for RoomsParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[
        ("nx", "rooms along x, 1..=1024 (default 4)"),
        ("ny", "rooms along z, 1..=1024 (default 4)"),
        ("levels", "storeys along y (up), 1..=256 (default 1)"),
        ("size", "room width > 0 (default 4)"),
        ("height", "storey height > 0 (default 3)"),
        ("door", "door width > 0 (default 1)"),
        ("door_height", "door height > 0 (default 2.2)"),
        (
            "wall",
            "wall/slab thickness >= 0; 0 gives zero-thickness planes (default 0.1)",
        ),
        ("boxes", "furniture boxes per room, 0..=64 (default 1)"),
        (
            "seed",
            "random seed of door positions and furniture (default 1)",
        ),
    ];
    fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        match key {
            "nx" => self.nx = parse_count(value, 1, 1024)? as u32,
            "ny" => self.ny = parse_count(value, 1, 1024)? as u32,
            "levels" => self.levels = parse_count(value, 1, 256)? as u32,
            "size" => self.size = parse_pos(value, 1e6)?,
            "height" => self.height = parse_pos(value, 1e6)?,
            "door" => self.door = parse_pos(value, 1e6)?,
            "door_height" => self.door_height = parse_pos(value, 1e6)?,
            "wall" => self.wall = parse_nonneg(value, 1e6)?,
            "boxes" => self.boxes = parse_count(value, 0, 64)? as u32,
            "seed" => self.seed = parse_value(value, "an unsigned integer")?,
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}

/// A grid of `nx × ny` rooms on `levels` storeys, spanning `[0, nx·size] × [0, levels·height] ×
/// [0, ny·size]`. Every storey boundary is a slab over the whole grid (floor, ceilings, roof);
/// exterior walls are solid; every interior wall has one door (bottom on the floor, seeded offset
/// along the wall); each room holds `boxes` seeded furniture boxes on its floor. Walls and slabs are
/// boxes of thickness `wall`, or zero-thickness rectangles when `wall=0` (triangles lying exactly
/// in axis-aligned planes at multiples of `size`/`height`: split-plane stress).
pub fn rooms(spec: &str, p: &RoomsParams) -> Result<Scene, ProcError> {
    let invalid = |reason: String| ProcError::Invalid {
        spec: spec.to_string(),
        reason,
    };
    let t = p.wall;
    let margin = t.max(0.05 * p.size);
    if t > 0.25 * p.size || t > 0.25 * p.height {
        return Err(invalid(format!(
            "wall={t} is too thick: at most a quarter of size and height"
        )));
    }
    if p.door + 2.0 * margin > p.size {
        return Err(invalid(format!(
            "door={} does not fit: at most size - 2*{margin} = {}",
            p.door,
            p.size - 2.0 * margin
        )));
    }
    if p.door_height >= p.height - t {
        return Err(invalid(format!(
            "door_height={} must be below the ceiling: less than height - wall = {}",
            p.door_height,
            p.height - t
        )));
    }
    let (nx, ny, nl) = (p.nx as usize, p.ny as usize, p.levels as usize);
    let per_wall = 36; // worst case: 3 boxes of 12 triangles
    let tris = (nl + 1) * 12
        + nl * ((nx + 1) * ny + (ny + 1) * nx) * per_wall
        + nl * nx * ny * p.boxes as usize * 12;
    check_size(spec, tris)?;

    let mut rng = Pcg64::seed_from_u64(p.seed);
    let mut m = Mesh::default();
    let (s, h, tf) = (p.size, p.height, t as f32);
    let (xmax, zmax) = (nx as f64 * s, ny as f64 * s);
    let f = |x: f64| x as f32;
    for l in 0..=nl {
        let lo = Vec3::new(f(-0.5 * t), 0.0, f(-0.5 * t));
        let hi = Vec3::new(f(xmax + 0.5 * t), 0.0, f(zmax + 0.5 * t));
        m.piece(1, f(l as f64 * h), tf, lo, hi);
    }
    for l in 0..nl {
        let y0 = l as f64 * h + 0.5 * t;
        let y1 = (l + 1) as f64 * h - 0.5 * t;
        // Walls perpendicular to `axis` (0: x-planes, rooms run along z; 2: z-planes, along x).
        for (axis, planes, segs) in [(0usize, nx, ny), (2usize, ny, nx)] {
            let along = 2 - axis;
            for i in 0..=planes {
                let at = f(i as f64 * s);
                for j in 0..segs {
                    let (a, b) = (j as f64 * s, (j + 1) as f64 * s);
                    let rect = |m: &mut Mesh, s0: f64, s1: f64, ya: f64, yb: f64| {
                        let (mut lo, mut hi) = (Vec3::ZERO, Vec3::ZERO);
                        lo[along] = f(s0);
                        hi[along] = f(s1);
                        lo.y = f(ya);
                        hi.y = f(yb);
                        m.piece(axis, at, tf, lo, hi);
                    };
                    let (sa, sb) = (a - 0.5 * t, b + 0.5 * t);
                    if i == 0 || i == planes {
                        rect(&mut m, sa, sb, y0, y1);
                    } else {
                        let d0 = a + margin + rng.gen::<f64>() * (s - 2.0 * margin - p.door);
                        let d1 = d0 + p.door;
                        rect(&mut m, sa, d0, y0, y1);
                        rect(&mut m, d1, sb, y0, y1);
                        rect(&mut m, d0, d1, y0 + p.door_height, y1);
                    }
                }
            }
        }
        for i in 0..nx {
            for j in 0..ny {
                for _ in 0..p.boxes {
                    let (bx, bz) = (rng.gen_range(0.1..0.35) * s, rng.gen_range(0.1..0.35) * s);
                    let by = rng.gen_range(0.15..0.5) * h;
                    let room = s - 2.0 * margin;
                    let x0 = i as f64 * s + margin + rng.gen::<f64>() * (room - bx);
                    let z0 = j as f64 * s + margin + rng.gen::<f64>() * (room - bz);
                    m.aa_box(
                        Vec3::new(f(x0), f(y0), f(z0)),
                        Vec3::new(f(x0 + bx), f(y0 + by), f(z0 + bz)),
                    );
                }
            }
        }
    }
    m.into_scene(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolution_meets_target() {
        for n in [1usize, 6, 8, 100, 1000, 20_000, 123_457] {
            let (r, s) = sphere_resolution(n);
            let t = sphere_triangles(r, s);
            assert!(
                t >= n && t <= n.max(6) + 2 * r as usize,
                "{n} -> {r}x{s} = {t}"
            );
        }
    }

    #[test]
    fn sphere_counts() {
        let s = generate("sphere:rings=4,segments=5").unwrap();
        assert_eq!(s.num_triangles(), 2 * 5 * 3);
        assert_eq!(s.positions().len(), 2 + 3 * 5);
        assert_eq!(s.name(), "sphere:rings=4,segments=5");
    }

    #[test]
    fn bad_specs() {
        let e = generate("sphere:foo=1").unwrap_err().to_string();
        assert!(
            e.contains("foo") && e.contains("tris") && e.contains("rings"),
            "{e}"
        );
        let e = generate("sphere:tris=abc").unwrap_err().to_string();
        assert!(e.contains("tris") && e.contains("integer"), "{e}");
        let e = generate("sphere:tris=100,rings=4").unwrap_err().to_string();
        assert!(e.contains("either"), "{e}");
        let e = generate("cube").unwrap_err().to_string();
        assert!(e.contains("sphere") && e.contains("rooms"), "{e}");
        let e = generate("rooms:door=10").unwrap_err().to_string();
        assert!(e.contains("door"), "{e}");
        let e = generate("stadium:ratio=2").unwrap_err().to_string();
        assert!(e.contains("ratio"), "{e}");
        assert!(matches!(
            generate("soup:n"),
            Err(ProcError::Malformed { .. })
        ));
    }

    #[test]
    fn rooms_zero_thickness_is_planar() {
        let s = generate("rooms:nx=2,ny=1,wall=0,boxes=0").unwrap();
        // 2 slabs + x-walls: 2 solid + 1 with door (3) + z-walls: 4 solid, each 2 triangles.
        assert_eq!(s.num_triangles(), 2 * (2 + 2 + 3 + 4));
        for i in 0..s.num_triangles() {
            let n = s.geometric_normal(i);
            assert_eq!(
                (n.x != 0.0) as u8 + (n.y != 0.0) as u8 + (n.z != 0.0) as u8,
                1,
                "axis-aligned"
            );
        }
    }
}
