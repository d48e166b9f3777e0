//! 2-D scenes: line segments in the xy plane, their extrusion into walls, and the exact-by-
//! construction ray/segment kernel shared by the 2-D brute force and the quadtree.
//!
//! # Representation
//!
//! A [`Planar`] is a list of segments `a → b` (f32, finite); the type is defined next to the
//! [`Scene`] that carries it ([`crate::scene`]) and re-exported here. [`Planar::extrude`] turns
//! it into an ordinary [`Scene`] that every 3-D structure (and Embree) runs on unchanged: segment
//! `i` becomes one vertical wall quad from `z = -h` to `z = +h`, `h` = the larger side of the
//! segments' 2-D bounding box ([`Planar::height`]), with the four corners `A0 = (a, -h)`,
//! `B0 = (b, -h)`, `B1 = (b, +h)`, `A1 = (a, +h)` and the two triangles `2i = (A0, B0, B1)` and
//! `2i + 1 = (A0, B1, A1)` (they share the diagonal `A0–B1`). The scene keeps the segments
//! ([`Scene::planar`]), so 2-D structures can be built from the same `Arc<Scene>`.
//!
//! # The kernel ([`intersect_segment`])
//!
//! A 3-D ray `o + t·d` against the wall of segment `a → b` seen as a vertical prism: the xy
//! projection of the ray is intersected with the segment's line and the hit is accepted iff the
//! segment parameter `s ∈ [0, 1]`, `t ∈ [t_min, t_max]` and the height `z(t) = o.z + t·d.z` lies in
//! `[-h, h]`. For rays in the plane (`o.z = 0`, `d.z = ±0`) that is exactly the 2-D ray/segment
//! test; for other rays it is the exact wall, so the quadtree is a correct 3-D structure for the
//! extruded scene too. Order of operations, all in f64 on the f32 inputs:
//!
//! ```text
//! e = b − a,  w = a − o.xy,  den = d.x·e.y − d.y·e.x
//! sn = w.x·d.y − w.y·d.x,   t = (w.x·e.y − w.y·e.x) / den
//! ```
//!
//! the segment test `s = sn/den ∈ [0, 1]` is decided on `sn` and `den` by signs and one
//! comparison (no division), then `t` is rounded once to f32 and the interval test is done on that
//! f32; `s = sn/den` (clamped to [0, 1]) is computed only for an accepted hit's barycentrics. `den == 0` (ray
//! parallel to the wall, including vertical rays and zero-length segments) is a miss, as for a
//! ray lying in a triangle's plane. Error: products of f32 are exact in f64 and `e`, `w` are exact
//! unless the operands' exponents differ by more than 29, so `den` carries one f64 rounding and
//! `t`'s error is below `2⁻²⁴·|t|` (the final rounding) plus `2⁻⁵⁰·|w|·|e|/|den|` — far inside the
//! traversal margins of [`crate::conservative`] unless the ray is within ~2⁻²⁸ rad of parallel to
//! the segment.
//!
//! **Which triangle.** With the wall parametrised by `s` along the segment and `ζ = (z + h)/(2h)`
//! up the wall, triangle `2i` is `ζ ≤ s` and `2i + 1` is `ζ > s`: a hit exactly on the diagonal
//! (`ζ = s`) goes to the lower id `2i`. Barycentrics (weights of the triangle's second and third
//! vertex, as the 3-D kernels report them) are `u = s − ζ, v = ζ` for `2i` and `u = s, v = ζ − s`
//! for `2i + 1`. An in-plane ray has `ζ = 0.5` exactly.

pub use crate::scene::Planar;

use crate::geom::Ray;
use crate::scene::{Scene, SceneError};
use glam::{Vec2, Vec3};
use std::sync::Arc;

impl Planar {
    /// The extruded 3-D scene carrying these segments (see the module docs for the layout).
    pub fn extrude(self, name: &str) -> Result<Scene, SceneError> {
        let h = self.height();
        let mut p = Vec::with_capacity(self.len() * 4);
        let mut t = Vec::with_capacity(self.len() * 2);
        for [a, b] in self.segments() {
            let i = p.len() as u32;
            p.extend([a.extend(-h), b.extend(-h), b.extend(h), a.extend(h)]);
            t.push([i, i + 1, i + 2]);
            t.push([i, i + 2, i + 3]);
        }
        Ok(Scene::new(name, p, t)?.with_planar(Arc::new(self)))
    }
}

/// Per-ray data of [`intersect_segment`] (the ray in f64).
#[derive(Clone, Copy, Debug)]
pub struct SegPre {
    o: [f64; 3],
    d: [f64; 3],
}

impl SegPre {
    /// Precompute for `ray`.
    #[inline]
    pub fn new(ray: &Ray) -> SegPre {
        SegPre {
            o: ray.org.as_dvec3().to_array(),
            d: ray.dir.as_dvec3().to_array(),
        }
    }
}

/// A wall hit: `t`, triangle id of the extrusion, barycentrics in that triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegHit {
    /// Ray parameter (f32, rounded once from f64).
    pub t: f32,
    /// Triangle id `2i` or `2i + 1`.
    pub prim: u32,
    /// Weight of the triangle's second vertex.
    pub u: f32,
    /// Weight of the triangle's third vertex.
    pub v: f32,
}

/// The ray/wall test of segment `id` = `seg` with half-height `h` (module docs: order of
/// operations, error bound, triangle choice). The answer never depends on `[t_min, t_max]`
/// beyond the final acceptance test.
#[inline]
pub fn intersect_segment(
    pre: &SegPre,
    id: u32,
    seg: &[Vec2; 2],
    h: f32,
    t_min: f32,
    t_max: f32,
) -> Option<SegHit> {
    let (ax, ay) = (seg[0].x as f64, seg[0].y as f64);
    let ex = seg[1].x as f64 - ax;
    let ey = seg[1].y as f64 - ay;
    let [dx, dy, dz] = pre.d;
    let den = dx * ey - dy * ex;
    if den == 0.0 || !den.is_finite() {
        return None;
    }
    let wx = ax - pre.o[0];
    let wy = ay - pre.o[1];
    // s = sn / den ∈ [0, 1], decided on the f64 numerator and denominator (no division).
    let sn = wx * dy - wy * dx;
    let inside = if den > 0.0 {
        sn >= 0.0 && sn <= den
    } else {
        sn <= 0.0 && sn >= den
    };
    if !inside {
        return None;
    }
    let t64 = (wx * ey - wy * ex) / den;
    let t = t64 as f32;
    if !(t >= t_min && t <= t_max) {
        return None;
    }
    let h = h as f64;
    let z = pre.o[2] + t64 * dz;
    if !(z >= -h && z <= h) {
        return None;
    }
    let zeta = (z + h) / (2.0 * h);
    let s = (sn / den).clamp(0.0, 1.0);
    Some(if zeta <= s {
        SegHit {
            t,
            prim: 2 * id,
            u: (s - zeta) as f32,
            v: zeta as f32,
        }
    } else {
        SegHit {
            t,
            prim: 2 * id + 1,
            u: s as f32,
            v: (zeta - s) as f32,
        }
    })
}

/// The xy part of a 3-D point (for callers working in the plane).
#[inline]
pub fn xy(p: Vec3) -> Vec2 {
    Vec2::new(p.x, p.y)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(o: [f32; 2], d: [f32; 2]) -> Ray {
        Ray::new(
            Vec3::new(o[0], o[1], 0.0),
            Vec3::new(d[0], d[1], 0.0),
            0.0,
            f32::INFINITY,
        )
    }

    #[test]
    fn hit_and_triangle_choice() {
        let seg = [Vec2::new(1.0, -1.0), Vec2::new(1.0, 1.0)];
        // Hits s = 0.75 (above the diagonal point s = 0.5): triangle 2i.
        let r = ray([0.0, 0.5], [1.0, 0.0]);
        let h = intersect_segment(&SegPre::new(&r), 3, &seg, 2.0, 0.0, f32::INFINITY).unwrap();
        assert_eq!((h.t, h.prim, h.u, h.v), (1.0, 6, 0.25, 0.5));
        // s = 0.25: triangle 2i + 1.
        let r = ray([0.0, -0.5], [1.0, 0.0]);
        let h = intersect_segment(&SegPre::new(&r), 3, &seg, 2.0, 0.0, f32::INFINITY).unwrap();
        assert_eq!((h.prim, h.u, h.v), (7, 0.25, 0.25));
        // Exactly on the diagonal: the lower id.
        let r = ray([0.0, 0.0], [1.0, 0.0]);
        let h = intersect_segment(&SegPre::new(&r), 3, &seg, 2.0, 0.0, f32::INFINITY).unwrap();
        assert_eq!((h.prim, h.u, h.v), (6, 0.0, 0.5));
        // Parallel: miss; behind: miss; t_max: miss.
        let r = ray([0.0, 0.0], [0.0, 1.0]);
        assert!(intersect_segment(&SegPre::new(&r), 0, &seg, 2.0, 0.0, f32::INFINITY).is_none());
        let r = ray([2.0, 0.0], [1.0, 0.0]);
        assert!(intersect_segment(&SegPre::new(&r), 0, &seg, 2.0, 0.0, f32::INFINITY).is_none());
        let r = ray([0.0, 0.0], [1.0, 0.0]);
        assert!(intersect_segment(&SegPre::new(&r), 0, &seg, 2.0, 0.0, 0.5).is_none());
    }

    #[test]
    fn out_of_plane_rays_see_the_wall_height() {
        let seg = [Vec2::new(1.0, -1.0), Vec2::new(1.0, 1.0)];
        let up = Ray::new(Vec3::ZERO, Vec3::new(1.0, 0.0, 1.5), 0.0, f32::INFINITY);
        let h = intersect_segment(&SegPre::new(&up), 0, &seg, 2.0, 0.0, f32::INFINITY).unwrap();
        assert_eq!(h.t, 1.0);
        let over = Ray::new(Vec3::ZERO, Vec3::new(1.0, 0.0, 2.5), 0.0, f32::INFINITY);
        assert!(intersect_segment(&SegPre::new(&over), 0, &seg, 2.0, 0.0, f32::INFINITY).is_none());
    }

    #[test]
    fn extrusion_layout() {
        let p = Planar::new("t", vec![[Vec2::ZERO, Vec2::new(2.0, 0.0)]]).unwrap();
        assert_eq!(p.height(), 2.0);
        let s = p.extrude("t").unwrap();
        assert_eq!(s.num_triangles(), 2);
        assert_eq!(
            s.triangle(0),
            [
                Vec3::new(0.0, 0.0, -2.0),
                Vec3::new(2.0, 0.0, -2.0),
                Vec3::new(2.0, 0.0, 2.0)
            ]
        );
        assert_eq!(s.triangle(1)[2], Vec3::new(0.0, 0.0, 2.0));
        assert_eq!(s.planar().unwrap().len(), 1);
        assert!(Planar::new("e", vec![]).is_err());
        assert!(Planar::new("n", vec![[Vec2::ZERO, Vec2::new(f32::NAN, 0.0)]]).is_err());
    }
}
