//! Plain-data geometric types: rays, hits and axis-aligned boxes.

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// A ray `org + t * dir` restricted to the closed interval `[t_min, t_max]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ray {
    /// Origin.
    pub org: Vec3,
    /// Direction (not necessarily normalised).
    pub dir: Vec3,
    /// Smallest accepted hit distance.
    pub t_min: f32,
    /// Largest accepted hit distance.
    pub t_max: f32,
}

impl Ray {
    /// A ray over `[t_min, t_max]`.
    pub fn new(org: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> Self {
        Ray {
            org,
            dir,
            t_min,
            t_max,
        }
    }

    /// The smallest largest-component magnitude of a direction the harness traces: 2⁻⁶⁴
    /// (5.4e-20). Below it the traversals' margins (`κ_abs·L/|d|∞`) and the reciprocals of the
    /// components overflow f32 (an all-denormal direction has `1/dᵢ = inf` on every axis, as if it
    /// did not move), while any hit would lie at t > 2⁶⁴ times its distance. Above it, a component
    /// whose reciprocal overflows (|dᵢ| < 2⁻¹²⁸) moves less than 2⁻⁶⁴·L along its axis over the
    /// whole scene, which the traversals' spatial slabs and fat cells (κ·L, κ = 2⁻²⁰) cover.
    pub const MIN_DIRECTION: f32 = 1.0 / 18_446_744_073_709_551_616.0;

    /// The point at parameter `t`.
    pub fn at(&self, t: f32) -> Vec3 {
        self.org + self.dir * t
    }

    /// Whether every component is finite (`t_max` may be `+inf`), the direction's largest
    /// component is at least [`Ray::MIN_DIRECTION`] in magnitude and the interval is ordered.
    ///
    /// The harness's one answer for every other ray (NaN/Inf in the origin or direction, a zero or
    /// vanishing direction of either sign, a NaN or infinite `t_min`, a NaN `t_max`, `t_min > t_max`) is
    /// **no hit**, the exact reference's answer ([`crate::exact`]), in every structure: the batch
    /// facade ([`crate::DynAccel`]) and brute force answer such rays themselves, before any
    /// traversal. Embree's answers to them are recorded as Embree gives them.
    #[inline]
    pub fn is_well_formed(&self) -> bool {
        self.org.is_finite()
            && self.dir.is_finite()
            && self.dir.abs().max_element() >= Self::MIN_DIRECTION
            && self.t_min.is_finite()
            && !self.t_max.is_nan()
            && self.t_min <= self.t_max
    }

    /// The ray as a replayable string of hex floats (bit-exact).
    pub fn to_hex(&self) -> String {
        let h = |x: f32| format!("{:#010x}", x.to_bits());
        format!(
            "org=({},{},{}) dir=({},{},{}) t=[{},{}]",
            h(self.org.x),
            h(self.org.y),
            h(self.org.z),
            h(self.dir.x),
            h(self.dir.y),
            h(self.dir.z),
            h(self.t_min),
            h(self.t_max)
        )
    }
}

/// A ray/triangle intersection: distance, primitive index and barycentrics of vertices 1 and 2.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hit {
    /// Ray parameter of the hit.
    pub t: f32,
    /// Index of the triangle in the scene.
    pub prim: u32,
    /// Barycentric weight of the triangle's second vertex.
    pub u: f32,
    /// Barycentric weight of the triangle's third vertex.
    pub v: f32,
}

impl Hit {
    /// Whether `self` should replace `other` as the closest hit: smaller t, ties broken by lower primitive id.
    #[inline]
    pub fn closer_than(&self, other: &Hit) -> bool {
        self.t < other.t || (self.t == other.t && self.prim < other.prim)
    }
}

/// An axis-aligned bounding box; empty when `min > max` on some axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Lower corner.
    pub min: Vec3,
    /// Upper corner.
    pub max: Vec3,
}

impl Default for Aabb {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl Aabb {
    /// The empty box (identity of `union`).
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    /// A box from its corners.
    pub fn new(min: Vec3, max: Vec3) -> Self {
        Aabb { min, max }
    }

    /// The bounding box of a set of points.
    pub fn from_points<'a>(pts: impl IntoIterator<Item = &'a Vec3>) -> Self {
        pts.into_iter().fold(Self::EMPTY, |b, p| b.grow(*p))
    }

    /// Whether the box contains no point.
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z
    }

    /// The box grown to contain `p`.
    #[inline]
    pub fn grow(self, p: Vec3) -> Self {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// The smallest box containing both.
    #[inline]
    pub fn union(self, o: Aabb) -> Self {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    /// The intersection of both boxes (possibly empty).
    #[inline]
    pub fn intersection(self, o: Aabb) -> Self {
        Aabb {
            min: self.min.max(o.min),
            max: self.max.min(o.max),
        }
    }

    /// Edge lengths (zero for an empty box).
    pub fn extent(&self) -> Vec3 {
        if self.is_empty() {
            Vec3::ZERO
        } else {
            self.max - self.min
        }
    }

    /// Centre point.
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// Length of the diagonal.
    pub fn diagonal(&self) -> f32 {
        self.extent().length()
    }

    /// Surface area (zero for an empty box).
    pub fn surface_area(&self) -> f32 {
        let e = self.extent();
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }

    /// Volume (zero for an empty box).
    pub fn volume(&self) -> f32 {
        let e = self.extent();
        e.x * e.y * e.z
    }

    /// Index of the longest axis (0, 1 or 2; the lowest index on ties).
    pub fn longest_axis(&self) -> usize {
        let e = self.extent();
        if e.x >= e.y && e.x >= e.z {
            0
        } else if e.y >= e.z {
            1
        } else {
            2
        }
    }

    /// Whether `p` lies inside or on the boundary.
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// Whether `o` lies inside or on the boundary.
    pub fn contains_box(&self, o: &Aabb) -> bool {
        o.is_empty() || (self.contains(o.min) && self.contains(o.max))
    }
}

/// Per-ray data for box tests, computed once per ray.
#[derive(Clone, Copy, Debug)]
pub struct RayBoxData {
    /// Origin.
    pub org: Vec3,
    /// Component-wise reciprocal of the direction (`±inf` for `±0`, sign preserved).
    pub inv_dir: Vec3,
}

/// Conservative widening factor for slab-test exit distances (Ize 2013: 1 + 2·γ(3) in f32).
pub const SLAB_WIDEN: f32 = 1.0 + 2.0 * gamma(3);

/// `γ(n) = n·ε / (1 − n·ε)` with ε = 2⁻²⁴, the bound on relative error after n f32 operations (pbrt).
pub const fn gamma(n: i32) -> f32 {
    let e = f32::EPSILON * 0.5 * n as f32;
    e / (1.0 - e)
}

impl RayBoxData {
    /// Precompute the reciprocal direction of `ray`.
    #[inline]
    pub fn new(ray: &Ray) -> Self {
        RayBoxData {
            org: ray.org,
            inv_dir: ray.dir.recip(),
        }
    }

    /// Conservative slab test: the parameter interval of the ray inside `b`, clipped to `[t0, t1]`,
    /// or `None` when it is empty.
    ///
    /// Correct for `±0` direction components: when the origin lies on a slab plane, `0 · inf = NaN`
    /// for that plane (and `±inf` for the other); such a ray lies in the plane, inside the closed
    /// slab, so that axis imposes no constraint (the conservative choice). The exit distance is
    /// widened by [`SLAB_WIDEN`].
    #[inline]
    pub fn clip(&self, b: &Aabb, t0: f32, t1: f32) -> Option<(f32, f32)> {
        let mut tn = t0;
        let mut tf = t1;
        for a in 0..3 {
            let inv = self.inv_dir[a];
            let mut near = (b.min[a] - self.org[a]) * inv;
            let mut far = (b.max[a] - self.org[a]) * inv;
            if near.is_nan() || far.is_nan() {
                // Origin on a slab plane of a ±0 component: e.g. +inf and NaN for d = -0 on the
                // upper plane. Without this, the +inf would become the entry distance.
                continue;
            }
            if near > far {
                std::mem::swap(&mut near, &mut far);
            }
            far += far.abs() * (SLAB_WIDEN - 1.0);
            // `x > tn` is false for NaN, so NaN slab values leave the interval untouched.
            if near > tn {
                tn = near;
            }
            if far < tf {
                tf = far;
            }
        }
        if tn <= tf {
            Some((tn, tf))
        } else {
            None
        }
    }
}
