//! Exact clipping of a triangle to an axis-aligned cell (Sutherland–Hodgman), for "perfect splits".
//!
//! The clipping runs in f64 on the f32 input (every f32 is exact in f64), and the resulting
//! bounds are rounded *outwards* to f32 (except that a value within 1e-14 relative of an f32 is
//! taken as that f32: the f64 rounding of the intersection points is ~1e-16 relative), then
//! intersected with the cell and the triangle's own box. So the f32 box contains the exact
//! clipped polygon up to ~1e-14 relative and never leaves the cell. Vertices that are not clipped
//! keep their exact f32 coordinates, and points created on a clip plane get that plane's
//! coordinate exactly, so a triangle lying in a cell face or touching it stays exact.

use crate::geom::Aabb;
use glam::{DVec3, Vec3};

/// Maximum vertex count of a triangle clipped by six planes (each plane adds at most one vertex).
pub const MAX_CLIP_VERTS: usize = 9;

/// A convex polygon with at most [`MAX_CLIP_VERTS`] vertices (f64), the result of clipping.
#[derive(Clone, Copy, Debug)]
pub struct ClippedPolygon {
    verts: [DVec3; MAX_CLIP_VERTS],
    len: usize,
}

impl ClippedPolygon {
    /// The polygon's vertices in order (empty when the triangle misses the cell).
    pub fn vertices(&self) -> &[DVec3] {
        &self.verts[..self.len]
    }

    /// Whether nothing of the triangle lies in the (closed) cell.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Area of the polygon projected onto the plane orthogonal to `axis` (shoelace formula).
    pub fn projected_area(&self, axis: usize) -> f64 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let p = self.vertices();
        if p.len() < 3 {
            return 0.0;
        }
        let mut twice = 0.0;
        for i in 0..p.len() {
            let a = p[i];
            let b = p[(i + 1) % p.len()];
            twice += a[u] * b[v] - b[u] * a[v];
        }
        0.5 * twice.abs()
    }
}

/// Clip triangle `tri` to the closed box `cell` (Sutherland–Hodgman against the six planes).
///
/// A triangle that only touches the cell (a vertex or edge on a face) yields a degenerate,
/// non-empty polygon; a triangle lying in a face is kept whole (within that face).
pub fn clip_triangle(tri: &[Vec3; 3], cell: &Aabb) -> ClippedPolygon {
    let mut out = ClippedPolygon {
        verts: [DVec3::ZERO; MAX_CLIP_VERTS],
        len: 0,
    };
    if cell.is_empty() {
        return out;
    }
    out.len = clip_into(tri, cell, 0b11_1111, &mut out.verts);
    out
}

/// Sutherland–Hodgman of `tri` against the planes of `cell` selected by `planes` (bit
/// `2·axis` for the lower plane, `2·axis + 1` for the upper one); the polygon is left in `out`
/// and its vertex count returned (0 when nothing remains).
fn clip_into(
    tri: &[Vec3; 3],
    cell: &Aabb,
    planes: u32,
    out: &mut [DVec3; MAX_CLIP_VERTS],
) -> usize {
    let mut buf = [DVec3::ZERO; MAX_CLIP_VERTS];
    for (c, v) in out.iter_mut().zip(tri) {
        *c = v.as_dvec3();
    }
    let mut n = 3;
    // `out` and `buf` alternate as source and destination; `in_out` says where the polygon is.
    let mut in_out = true;
    for plane in 0..6 {
        if planes & (1 << plane) == 0 {
            continue;
        }
        let (axis, upper) = (plane / 2, plane % 2 == 1);
        let c = if upper {
            cell.max[axis]
        } else {
            cell.min[axis]
        } as f64;
        let (src, dst) = if in_out {
            (&*out, &mut buf)
        } else {
            (&buf, &mut *out)
        };
        let mut inside = [false; MAX_CLIP_VERTS];
        let mut count = 0;
        for i in 0..n {
            let x = src[i][axis];
            inside[i] = if upper { x <= c } else { x >= c };
            count += inside[i] as usize;
        }
        if count == n {
            continue;
        }
        if count == 0 {
            return 0;
        }
        let mut m = 0;
        for i in 0..n {
            let j = if i + 1 == n { 0 } else { i + 1 };
            let (s, e) = (src[i], src[j]);
            let (si, ei) = (inside[i], inside[j]);
            if si {
                dst[m] = s;
                m += 1;
            }
            if si != ei {
                // Interpolate from the inside vertex, so the same edge gives the same point
                // whichever direction it is walked in.
                let (a, b) = if si { (s, e) } else { (e, s) };
                let t = (c - a[axis]) / (b[axis] - a[axis]);
                let mut p = a + (b - a) * t;
                p[axis] = c;
                dst[m] = p;
                m += 1;
            }
        }
        n = m;
        in_out = !in_out;
    }
    if !in_out {
        out[..n].copy_from_slice(&buf[..n]);
    }
    n
}

/// Relative distance within which an f64 result counts as equal to the nearest f32: the f64
/// clipping error is a few f64 ulps (~1e-16 relative), so a point that is exactly on an f32
/// value (e.g. a vertex or an edge crossing on a grid) keeps it instead of being pushed one f32
/// ulp outwards.
const SNAP_REL: f64 = 1e-14;

#[inline]
fn round_down(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) > x && (f as f64 - x) > SNAP_REL * x.abs() {
        f.next_down()
    } else {
        f
    }
}

#[inline]
fn round_up(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) < x && (x - f as f64) > SNAP_REL * x.abs() {
        f.next_up()
    } else {
        f
    }
}

/// Replace `-0.0` by `+0.0` in every component (so equal positions have equal bits).
#[inline]
pub fn normalize_zero(b: Aabb) -> Aabb {
    Aabb::new(b.min + Vec3::ZERO, b.max + Vec3::ZERO)
}

/// The bounding box of triangle `tri` (with `-0.0` normalised to `+0.0`).
#[inline]
pub fn triangle_bounds(tri: &[Vec3; 3]) -> Aabb {
    normalize_zero(Aabb::new(
        tri[0].min(tri[1]).min(tri[2]),
        tri[0].max(tri[1]).max(tri[2]),
    ))
}

/// The exact bounds of triangle `tri` clipped to the closed box `cell`: the Sutherland–Hodgman
/// polygon's bounds (rounded outwards to f32) intersected with the cell. [`Aabb::EMPTY`] when the
/// triangle does not meet the cell; a flat box when it only touches it or lies in a face.
/// `-0.0` is normalised to `+0.0`.
pub fn clipped_bounds(tri: &[Vec3; 3], cell: &Aabb) -> Aabb {
    let tb = triangle_bounds(tri);
    let cellb = normalize_zero(*cell);
    let isect = tb.intersection(cellb);
    if isect.is_empty() {
        return Aabb::EMPTY;
    }
    if cellb.contains_box(&tb) {
        return tb;
    }
    // Only the planes the triangle's box crosses can cut it.
    let mut planes = 0;
    for a in 0..3 {
        planes |= ((tb.min[a] < cellb.min[a]) as u32) << (2 * a);
        planes |= ((tb.max[a] > cellb.max[a]) as u32) << (2 * a + 1);
    }
    let mut verts = [DVec3::ZERO; MAX_CLIP_VERTS];
    let n = clip_into(tri, &cellb, planes, &mut verts);
    if n == 0 {
        return Aabb::EMPTY;
    }
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for p in &verts[..n] {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let b = Aabb::new(
        Vec3::new(round_down(lo.x), round_down(lo.y), round_down(lo.z)),
        Vec3::new(round_up(hi.x), round_up(hi.y), round_up(hi.z)),
    );
    let r = normalize_zero(b.intersection(isect));
    if r.is_empty() {
        Aabb::EMPTY
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell() -> Aabb {
        Aabb::new(Vec3::ZERO, Vec3::ONE)
    }

    #[test]
    fn inside_is_bbox() {
        let t = [
            Vec3::new(0.1, 0.2, 0.3),
            Vec3::new(0.9, 0.2, 0.5),
            Vec3::new(0.4, 0.8, 0.6),
        ];
        assert_eq!(
            clipped_bounds(&t, &cell()),
            Aabb::new(Vec3::new(0.1, 0.2, 0.3), Vec3::new(0.9, 0.8, 0.6))
        );
    }

    #[test]
    fn straddling_diagonal_is_tighter_than_bbox() {
        // Triangle in the plane z = 0.5, a right triangle with hypotenuse x + y = 2; the cell
        // [0,1]^3 contains the part x + y <= 2 (all of the cell's square), but a triangle with
        // legs from (0,0) to (3,0) and (0,3) clipped to the unit square is the whole square.
        let t = [
            Vec3::new(0.0, 0.0, 0.5),
            Vec3::new(3.0, 0.0, 0.5),
            Vec3::new(0.0, 3.0, 0.5),
        ];
        assert_eq!(
            clipped_bounds(&t, &cell()),
            Aabb::new(Vec3::new(0.0, 0.0, 0.5), Vec3::new(1.0, 1.0, 0.5))
        );
        // A sliver from (-1, 0.1) to (2, 0.2) to (2, 0.3): inside the cell it spans y in
        // [0.1 + 1/30, 0.2 + 0.2/3] only, much tighter than the bbox ∩ cell [0.1, 0.3].
        let s = [
            Vec3::new(-1.0, 0.1, 0.5),
            Vec3::new(2.0, 0.2, 0.5),
            Vec3::new(2.0, 0.3, 0.5),
        ];
        let b = clipped_bounds(&s, &cell());
        let (ylo, yhi) = (0.1 + 0.1 / 3.0, 0.1 + 0.2 * 2.0 / 3.0);
        assert!(
            b.min.y as f64 <= ylo && (b.min.y as f64) > ylo - 1e-7,
            "{b:?}"
        );
        assert!(
            b.max.y as f64 >= yhi && (b.max.y as f64) < yhi + 1e-7,
            "{b:?}"
        );
        assert_eq!((b.min.x, b.max.x), (0.0, 1.0));
    }

    #[test]
    fn corner_cut() {
        // Big triangle x + y + z = 2.5 clipped to the unit cube: the cube corner region near (1,1,1).
        let t = [
            Vec3::new(2.5, 0.0, 0.0),
            Vec3::new(0.0, 2.5, 0.0),
            Vec3::new(0.0, 0.0, 2.5),
        ];
        let b = clipped_bounds(&t, &cell());
        // On the cube, x + y + z = 2.5 with each coordinate <= 1 means each >= 0.5.
        for a in 0..3 {
            assert!(b.min[a] <= 0.5 && b.min[a] > 0.5 - 1e-6, "{b:?}");
            assert_eq!(b.max[a], 1.0);
        }
        // The polygon is the triangle (1, 1, 0.5), (1, 0.5, 1), (0.5, 1, 1) (maybe with repeated vertices).
        let poly = clip_triangle(&t, &cell());
        for v in poly.vertices() {
            assert!(
                (v.x + v.y + v.z - 2.5).abs() < 1e-12 && v.min_element() >= 0.5 - 1e-12,
                "{v:?}"
            );
        }
        assert!((poly.projected_area(2) - 0.125).abs() < 1e-12);
        // x + y + z = 1.5 cuts the cube in a regular hexagon.
        let h = [
            Vec3::new(1.5, 0.0, 0.0),
            Vec3::new(0.0, 1.5, 0.0),
            Vec3::new(0.0, 0.0, 1.5),
        ];
        assert_eq!(clip_triangle(&h, &cell()).vertices().len(), 6);
        assert_eq!(clipped_bounds(&h, &cell()), cell());
    }

    #[test]
    fn corner_touch_only() {
        // Touches the cell only at the corner (1,1,1).
        let t = [
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(2.0, 1.0, 1.0),
            Vec3::new(1.0, 2.0, 1.5),
        ];
        let b = clipped_bounds(&t, &cell());
        assert_eq!(b, Aabb::new(Vec3::ONE, Vec3::ONE));
    }

    #[test]
    fn face_planar() {
        // Lies in the face z = 1 and sticks out in x: clipped to x <= 1, z stays exactly 1.
        let t = [
            Vec3::new(0.5, 0.0, 1.0),
            Vec3::new(1.5, 0.0, 1.0),
            Vec3::new(0.5, 1.0, 1.0),
        ];
        let b = clipped_bounds(&t, &cell());
        assert_eq!(
            b,
            Aabb::new(Vec3::new(0.5, 0.0, 1.0), Vec3::new(1.0, 1.0, 1.0))
        );
        // Lies in the face z = 0, entirely inside.
        let u = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        assert_eq!(
            clipped_bounds(&u, &cell()),
            Aabb::new(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0))
        );
        // Lies in the plane z = 1 + tiny: no overlap.
        let w = [
            Vec3::new(0.5, 0.0, 1.0000001),
            Vec3::new(0.6, 0.0, 1.0000001),
            Vec3::new(0.5, 1.0, 1.0000001),
        ];
        assert!(clipped_bounds(&w, &cell()).is_empty());
        // Exact area of the face-planar clipped part: the triangle (0.5,0)-(1,0)-(1,0.5)-(0.5,1) quad.
        let poly = clip_triangle(&t, &cell());
        assert!((poly.projected_area(2) - (0.5 - 0.125)).abs() < 1e-12);
    }

    #[test]
    fn degenerate() {
        // Collinear triangle crossing the cell on a diagonal line.
        let t = [
            Vec3::new(-1.0, -1.0, 0.5),
            Vec3::new(0.5, 0.5, 0.5),
            Vec3::new(2.0, 2.0, 0.5),
        ];
        let b = clipped_bounds(&t, &cell());
        assert_eq!(
            b,
            Aabb::new(Vec3::new(0.0, 0.0, 0.5), Vec3::new(1.0, 1.0, 0.5))
        );
        // A point triangle inside and outside.
        let p = [Vec3::splat(0.25); 3];
        assert_eq!(
            clipped_bounds(&p, &cell()),
            Aabb::new(Vec3::splat(0.25), Vec3::splat(0.25))
        );
        let q = [Vec3::splat(1.25); 3];
        assert!(clipped_bounds(&q, &cell()).is_empty());
        // Two coincident vertices, line crossing a face.
        let r = [
            Vec3::new(0.5, 0.5, -1.0),
            Vec3::new(0.5, 0.5, -1.0),
            Vec3::new(0.5, 0.5, 0.5),
        ];
        assert_eq!(
            clipped_bounds(&r, &cell()),
            Aabb::new(Vec3::new(0.5, 0.5, 0.0), Vec3::new(0.5, 0.5, 0.5))
        );
    }

    #[test]
    fn no_overlap_with_overlapping_bbox() {
        // The bbox overlaps the cell but the triangle passes beside the corner (x + y >= 2.2).
        let t = [
            Vec3::new(2.2, 0.0, 0.5),
            Vec3::new(0.0, 2.2, 0.5),
            Vec3::new(2.2, 2.2, 0.5),
        ];
        assert!(clipped_bounds(&t, &cell()).is_empty());
        // Entirely outside.
        let u = [
            Vec3::new(2.0, 2.0, 2.0),
            Vec3::new(3.0, 2.0, 2.0),
            Vec3::new(2.0, 3.0, 2.0),
        ];
        assert!(clipped_bounds(&u, &cell()).is_empty());
        assert!(clipped_bounds(&u, &Aabb::EMPTY).is_empty());
    }

    #[test]
    fn conservative_and_inside_cell_random() {
        // The clipped bounds lie inside the cell, inside the bbox, and contain every polygon vertex.
        let mut s: u32 = 12345;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            (s as f32 / u32::MAX as f32) * 3.0 - 1.0
        };
        for _ in 0..2000 {
            let t = [
                Vec3::new(rnd(), rnd(), rnd()),
                Vec3::new(rnd(), rnd(), rnd()),
                Vec3::new(rnd(), rnd(), rnd()),
            ];
            let c = Aabb::new(Vec3::new(0.0, 0.1, 0.2), Vec3::new(0.7, 0.9, 1.0));
            let b = clipped_bounds(&t, &c);
            let poly = clip_triangle(&t, &c);
            assert_eq!(b.is_empty(), poly.is_empty());
            if b.is_empty() {
                continue;
            }
            assert!(c.contains_box(&b) && triangle_bounds(&t).contains_box(&b));
            for p in poly.vertices() {
                for a in 0..3 {
                    assert!(b.min[a] as f64 <= p[a] + 1e-12 && p[a] - 1e-12 <= b.max[a] as f64);
                }
            }
        }
    }

    #[test]
    fn negative_zero_normalised() {
        let t = [
            Vec3::new(-0.0, 0.1, 0.1),
            Vec3::new(0.5, -0.0, 0.1),
            Vec3::new(0.5, 0.5, -0.0),
        ];
        let b = clipped_bounds(&t, &cell());
        assert_eq!(b.min.x.to_bits(), 0);
        assert_eq!(b.min.y.to_bits(), 0);
        assert_eq!(b.min.z.to_bits(), 0);
    }
}
