//! Ray sets for 2-D scenes: every ray lies in the plane `z = 0` (`org.z = 0`, `dir.z = +0.0`).
//! [`crate::rays::generate_with`] switches to these when the scene carries segments
//! ([`crate::scene::Scene::planar`]); the kinds keep their meaning:
//!
//! - **primary**: a 2-D camera fan, `count` rays from the eye with jittered angles evenly spread
//!   over the field of view about the direction to `look_at` (only the xy parts of the camera
//!   are used);
//! - **shadow**: from primary hit points to a light point in the plane (any-hit, `t_max` just
//!   short of the light);
//! - **diffuse**: from primary hit points, in-plane directions about the wall's normal (flipped
//!   toward the incoming side) with density ∝ cos θ (the 2-D Lambertian: `sin θ` uniform);
//! - **random**: origins uniform in the 2-D box, directions uniform on the circle.
//!
//! Secondary origins: the hit point recomputed in f64 on the segment (`s` from the barycentrics,
//! see [`crate::planar`]), moved along the in-plane normal by `1e-5 · 2-D diagonal + 4 ulp(max |p|)`,
//! as the 3-D sets do.

use crate::geom::{Hit, Ray};
use crate::planar::Planar;
use crate::rayspec::{Camera, RayError};
use glam::{DVec2, Vec2, Vec3};
use rand::Rng;
use rand_pcg::Pcg64;
use std::f64::consts::PI;

fn in_plane(o: DVec2, d: DVec2, t_max: f32) -> Ray {
    let d = d.normalize();
    Ray::new(
        Vec3::new(o.x as f32, o.y as f32, 0.0),
        Vec3::new(d.x as f32, d.y as f32, 0.0),
        0.0,
        t_max,
    )
}

fn xy(v: Vec3) -> DVec2 {
    DVec2::new(v.x as f64, v.y as f64)
}

/// The default 2-D camera: eye = centre + 0.8·half·(−1, −0.9) (half extents raised to a tenth of
/// the largest), looking at the centre, 60° fan.
pub fn default_camera(p: &Planar) -> Camera {
    let c = (p.min() + p.max()) * 0.5;
    let half = (p.max() - p.min()) * 0.5;
    let half = half.max(Vec2::splat(half.max_element() * 0.1));
    let eye = c + 0.8 * half * Vec2::new(-1.0, -0.9);
    Camera {
        eye: eye.extend(0.0),
        look_at: c.extend(0.0),
        fov: 60.0,
        up: None,
    }
}

/// A camera moved into the plane (z = 0 for eye and look_at); an error if it then has no view
/// direction.
pub fn flatten_camera(c: &Camera) -> Result<Camera, RayError> {
    let f = Camera {
        eye: Vec3::new(c.eye.x, c.eye.y, 0.0),
        look_at: Vec3::new(c.look_at.x, c.look_at.y, 0.0),
        fov: c.fov,
        up: None,
    };
    f.validate()?;
    Ok(f)
}

/// The default light point: centre + half extent·(0.2, 0.7), in the plane.
pub fn default_light(p: &Planar) -> Vec3 {
    let c = (p.min() + p.max()) * 0.5;
    (c + (p.max() - p.min()) * 0.5 * Vec2::new(0.2, 0.7)).extend(0.0)
}

/// `count` fan rays (batch `rng`): ray `k` at angle `((k + jitter)/count − 0.5)·fov` from the view
/// direction; unit directions, `t = [0, inf]`.
pub fn fan(camera: &Camera, count: usize, rng: &mut Pcg64) -> Vec<Ray> {
    let eye = xy(camera.eye);
    let f = (xy(camera.look_at) - eye).normalize();
    let fov = (camera.fov as f64).to_radians();
    (0..count)
        .map(|k| {
            let a = ((k as f64 + rng.gen::<f64>()) / count as f64 - 0.5) * fov;
            let (s, c) = a.sin_cos();
            in_plane(
                eye,
                DVec2::new(f.x * c - f.y * s, f.x * s + f.y * c),
                f32::INFINITY,
            )
        })
        .collect()
}

/// Uniform origins in the 2-D box, uniform directions on the circle, `t = [0, inf]`.
pub fn random(p: &Planar, count: usize, rng: &mut Pcg64) -> Vec<Ray> {
    let (lo, ext) = (p.min().as_dvec2(), (p.max() - p.min()).as_dvec2());
    (0..count)
        .map(|_| {
            let o = lo + ext * DVec2::new(rng.gen(), rng.gen());
            let phi = 2.0 * PI * rng.gen::<f64>();
            let o = o.as_vec2().clamp(p.min(), p.max()).as_dvec2();
            in_plane(o, DVec2::new(phi.cos(), phi.sin()), f32::INFINITY)
        })
        .collect()
}

/// Where a secondary ray starts for a hit on wall `hit.prim`, and the unit in-plane normal facing
/// the incoming side (`None` for a zero-length segment).
pub fn secondary_origin(p: &Planar, ray: &Ray, hit: &Hit) -> Option<(DVec2, DVec2)> {
    let seg = p.segments().get(hit.prim as usize / 2)?;
    let (a, b) = (seg[0].as_dvec2(), seg[1].as_dvec2());
    let s = if hit.prim.is_multiple_of(2) {
        hit.u as f64 + hit.v as f64
    } else {
        hit.u as f64
    };
    let pt = a + (b - a) * s.clamp(0.0, 1.0);
    let e = b - a;
    let len = e.length();
    if !(len > 0.0 && len.is_finite()) {
        return None;
    }
    let mut n = DVec2::new(-e.y, e.x) / len;
    if n.dot(xy(ray.dir)) > 0.0 {
        n = -n;
    }
    let mag = pt.abs().max_element() as f32;
    let ulp = f32::from_bits(mag.to_bits() + 1) - mag;
    let diag = (p.max() - p.min()).as_dvec2().length();
    let eps = 1e-5 * diag + 4.0 * ulp as f64;
    let o = pt + n * eps;
    o.is_finite().then_some((o, n))
}

/// A shadow ray from `o` to the light `l` (in the plane), `t_max` just short of the light.
pub fn shadow(o: DVec2, l: Vec3) -> Option<Ray> {
    let d = xy(l) - o;
    let dist = d.length();
    let tmax = (dist * (1.0 - 1e-4)) as f32;
    (dist > 0.0 && tmax > 0.0 && tmax.is_finite()).then(|| in_plane(o, d, tmax))
}

/// A diffuse ray from `o` about the unit normal `n`: `sin θ` uniform in (−1, 1), i.e. density ∝ cos θ.
pub fn diffuse(o: DVec2, n: DVec2, rng: &mut Pcg64) -> Ray {
    let s = 2.0 * rng.gen::<f64>() - 1.0;
    let c = (1.0 - s * s).max(0.0).sqrt();
    let t = DVec2::new(-n.y, n.x);
    in_plane(o, n * c + t * s, f32::INFINITY)
}
