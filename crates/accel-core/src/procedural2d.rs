//! Seeded procedural 2-D scenes (segments in the xy plane), registered in the generator table of
//! [`crate::procedural`] so `--scene segments2d:n=5000,seed=3` works everywhere. Each returns the
//! extruded [`Scene`] carrying its segments ([`crate::planar`]).
//!
//! Deterministic: randomness only from `rand_pcg::Pcg64` seeded with `seed`, geometry in f64 and
//! rounded once to f32; a segment whose endpoints round to the same point gets its end moved by
//! one ulp, so no segment is degenerate.

use crate::planar::Planar;
use crate::procspec::{check_size, parse_count, parse_pos, ProcError, MAX_PROCEDURAL_TRIANGLES};
use crate::scene::Scene;
use crate::spec::{parse_value, ParamSet};
use glam::{DVec2, Vec2};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::Serialize;
use std::f64::consts::PI;

/// Largest segment count (two triangles each in the extrusion).
const MAX_SEGMENTS: u64 = (MAX_PROCEDURAL_TRIANGLES / 2) as u64;

/// Segments under construction.
#[derive(Default)]
struct Segs(Vec<[Vec2; 2]>);

impl Segs {
    fn push(&mut self, a: DVec2, b: DVec2) {
        let a = a.as_vec2();
        let mut b = b.as_vec2();
        if a == b {
            b.x = f32::from_bits(b.x.to_bits() + 1);
            if b.x == 0.0 {
                b.x = f32::MIN_POSITIVE;
            }
        }
        self.0.push([a, b]);
    }

    /// A segment of length `len` centred at `c` with a uniformly random direction.
    fn random_at(&mut self, rng: &mut Pcg64, c: DVec2, len: f64) {
        let phi = 2.0 * PI * rng.gen::<f64>();
        let h = DVec2::new(phi.cos(), phi.sin()) * (0.5 * len);
        self.push(c - h, c + h);
    }

    fn into_scene(self, spec: &str) -> Result<Scene, ProcError> {
        check_size(spec, 2 * self.0.len())?;
        Ok(Planar::new(spec, self.0)?.extrude(spec)?)
    }
}

/// Parameters of `segments2d`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SegmentsParams {
    /// Number of segments.
    pub n: usize,
    /// Seed.
    pub seed: u64,
    /// Mean segment length relative to the unit square.
    pub size: f64,
}

impl Default for SegmentsParams {
    fn default() -> Self {
        SegmentsParams {
            n: 1000,
            seed: 1,
            size: 0.05,
        }
    }
}

impl ParamSet for SegmentsParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[
        ("n", "number of segments >= 1 (default 1000)"),
        ("seed", "random seed, unsigned integer (default 1)"),
        (
            "size",
            "mean segment length relative to the unit square, in [1e-6, 10] (default 0.05)",
        ),
    ];
    fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        match key {
            "n" => self.n = parse_count(value, 1, MAX_SEGMENTS)? as usize,
            "seed" => self.seed = parse_value(value, "an unsigned integer")?,
            "size" => {
                let s = parse_pos(value, 10.0)?;
                if s < 1e-6 {
                    return Err("expected a finite number in [1e-6, 10]".into());
                }
                self.size = s;
            }
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}

/// `n` random segments: centres uniform in the unit square, directions uniform, lengths uniform
/// in `[0.5, 1.5]·size`.
pub fn segments2d(spec: &str, p: &SegmentsParams) -> Result<Scene, ProcError> {
    check_size(spec, 2 * p.n)?;
    let mut rng = Pcg64::seed_from_u64(p.seed);
    let mut s = Segs::default();
    for _ in 0..p.n {
        let c = DVec2::new(rng.gen(), rng.gen());
        let len = p.size * (0.5 + rng.gen::<f64>());
        s.random_at(&mut rng, c, len);
    }
    s.into_scene(spec)
}

/// Parameters of `floorplan2d`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FloorplanParams {
    /// Number of rooms (rounded up to a full grid).
    pub rooms: usize,
    /// Room width.
    pub size: f64,
    /// Door width.
    pub door: f64,
    /// Clutter segments per room.
    pub clutter: u32,
    /// Seed (door positions, clutter).
    pub seed: u64,
}

impl Default for FloorplanParams {
    fn default() -> Self {
        FloorplanParams {
            rooms: 16,
            size: 4.0,
            door: 1.0,
            clutter: 2,
            seed: 1,
        }
    }
}

impl ParamSet for FloorplanParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[
        (
            "rooms",
            "rooms, 1..=1048576; the plan is a grid of ceil(sqrt(rooms)) columns, rounded up to full rows (default 16)",
        ),
        ("size", "room width > 0 (default 4)"),
        (
            "door",
            "door gap width > 0, at most 0.9*size (default 1)",
        ),
        ("clutter", "clutter segments per room, 0..=64 (default 2)"),
        (
            "seed",
            "random seed of door positions and clutter (default 1)",
        ),
    ];
    fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        match key {
            "rooms" => self.rooms = parse_count(value, 1, 1 << 20)? as usize,
            "size" => self.size = parse_pos(value, 1e6)?,
            "door" => self.door = parse_pos(value, 1e6)?,
            "clutter" => self.clutter = parse_count(value, 0, 64)? as u32,
            "seed" => self.seed = parse_value(value, "an unsigned integer")?,
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}

/// A floor plan: `nx × ny` square rooms of width `size` (`nx = ceil(sqrt(rooms))`,
/// `ny = ceil(rooms / nx)`) spanning `[0, nx·size] × [0, ny·size]`. Exterior walls are solid, one
/// segment per room side; every interior wall between two rooms has one door gap of width `door`
/// at a seeded offset (at least `0.05·size` from the corners); each room holds `clutter` seeded
/// segments of length `0.1..0.3·size`. Walls lie exactly on multiples of `size`, i.e. on the
/// quadtree's cell boundaries when `nx`, `ny` are powers of two.
pub fn floorplan2d(spec: &str, p: &FloorplanParams) -> Result<Scene, ProcError> {
    let margin = 0.05 * p.size;
    if p.door > 0.9 * p.size {
        return Err(ProcError::Invalid {
            spec: spec.to_string(),
            reason: format!(
                "door={} does not fit: at most 0.9*size = {}",
                p.door,
                0.9 * p.size
            ),
        });
    }
    let nx = (p.rooms as f64).sqrt().ceil() as usize;
    let ny = p.rooms.div_ceil(nx);
    let walls = 2 * (nx + 1) * ny + 2 * (ny + 1) * nx;
    check_size(spec, 2 * (walls + nx * ny * p.clutter as usize))?;
    let mut rng = Pcg64::seed_from_u64(p.seed);
    let mut s = Segs::default();
    let size = p.size;
    // Walls perpendicular to x (at x = i·size, pieces along y), then to y.
    for (planes, pieces, vertical) in [(nx, ny, true), (ny, nx, false)] {
        for i in 0..=planes {
            let at = i as f64 * size;
            for j in 0..pieces {
                let (a, b) = (j as f64 * size, (j + 1) as f64 * size);
                let pt = |along: f64| {
                    if vertical {
                        DVec2::new(at, along)
                    } else {
                        DVec2::new(along, at)
                    }
                };
                if i == 0 || i == planes {
                    s.push(pt(a), pt(b));
                } else {
                    let d0 = a + margin + rng.gen::<f64>() * (size - 2.0 * margin - p.door);
                    s.push(pt(a), pt(d0));
                    s.push(pt(d0 + p.door), pt(b));
                }
            }
        }
    }
    for i in 0..nx {
        for j in 0..ny {
            for _ in 0..p.clutter {
                let c = DVec2::new(
                    (i as f64 + rng.gen_range(0.2..0.8)) * size,
                    (j as f64 + rng.gen_range(0.2..0.8)) * size,
                );
                let len = rng.gen_range(0.1..0.3) * size;
                s.random_at(&mut rng, c, len);
            }
        }
    }
    s.into_scene(spec)
}

/// Parameters of `cluster2d`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClusterParams {
    /// Segments in the cluster.
    pub n: usize,
    /// Field width divided by the cluster's diameter (2).
    pub ratio: f64,
    /// Seed.
    pub seed: u64,
}

impl Default for ClusterParams {
    fn default() -> Self {
        ClusterParams {
            n: 1000,
            ratio: 100.0,
            seed: 1,
        }
    }
}

impl ParamSet for ClusterParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[
        ("n", "segments in the cluster >= 1 (default 1000)"),
        (
            "ratio",
            "field width / cluster diameter, in [1, 1e7] (default 100)",
        ),
        ("seed", "random seed (default 1)"),
    ];
    fn set(&mut self, key: &str, value: &str) -> Result<(), String> {
        match key {
            "n" => self.n = parse_count(value, 1, MAX_SEGMENTS - 4)? as usize,
            "ratio" => {
                let r = parse_pos(value, 1e7)?;
                if r < 1.0 {
                    return Err("expected a finite number in [1, 1e7]".into());
                }
                self.ratio = r;
            }
            "seed" => self.seed = parse_value(value, "an unsigned integer")?,
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}

/// The 2-D teapot in a stadium: `n` segments with centres uniform in the unit disc at the
/// origin and lengths `0.025..0.075` (scaled by `1/sqrt(n/1000)` above 1000 segments so the
/// cluster stays a cluster), inside the square field `[-W, W]²`, `W = ratio`, bounded by 4 walls.
pub fn cluster2d(spec: &str, p: &ClusterParams) -> Result<Scene, ProcError> {
    check_size(spec, 2 * (p.n + 4))?;
    let mut rng = Pcg64::seed_from_u64(p.seed);
    let mut s = Segs::default();
    let scale = 0.05 / (p.n as f64 / 1000.0).max(1.0).sqrt();
    for _ in 0..p.n {
        let r = rng.gen::<f64>().sqrt();
        let phi = 2.0 * PI * rng.gen::<f64>();
        let c = DVec2::new(phi.cos(), phi.sin()) * r;
        let len = scale * (0.5 + rng.gen::<f64>());
        s.random_at(&mut rng, c, len);
    }
    let w = p.ratio;
    let q = [
        DVec2::new(-w, -w),
        DVec2::new(w, -w),
        DVec2::new(w, w),
        DVec2::new(-w, w),
    ];
    for k in 0..4 {
        s.push(q[k], q[(k + 1) % 4]);
    }
    s.into_scene(spec)
}

#[cfg(test)]
mod tests {
    use crate::procedural::generate;

    #[test]
    fn counts_and_planar_data() {
        let s = generate("segments2d:n=100,seed=2").unwrap();
        assert_eq!(s.num_triangles(), 200);
        assert_eq!(s.planar().unwrap().len(), 100);
        assert_eq!(s.dims(), 2);
        // 2x2 rooms: 4 exterior pieces per side... 8 exterior + 2 interior walls of 2 pieces
        // with a door each (2 segments), no clutter.
        let f = generate("floorplan2d:rooms=4,clutter=0").unwrap();
        assert_eq!(f.planar().unwrap().len(), 8 + 4 * 2);
        let c = generate("cluster2d:n=10,ratio=50").unwrap();
        assert_eq!(c.planar().unwrap().len(), 14);
        assert_eq!(c.planar().unwrap().max().x, 50.0);
    }
}
