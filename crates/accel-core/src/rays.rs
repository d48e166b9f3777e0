//! Seeded, deterministic ray sets: camera primary rays, shadow rays, diffuse rays, random rays.
//!
//! - **primary**: a pinhole camera, `count` rays as the first `count` pixels (row-major) of a
//!   jittered `w × h` image with `w = ceil(sqrt(count))`, `h = ceil(count / w)`; closest hit.
//! - **shadow**: from primary hit points to a point light; any-hit queries, `t_max` just short
//!   of the light.
//! - **diffuse**: cosine-weighted about the geometric normal at primary hit points (flipped toward
//!   the incoming side); closest hit, `t_max = inf`; incoherent.
//! - **random**: origin uniform in the scene box, direction uniform on the sphere; closest hit.
//!
//! Secondary rays start at the hit point recomputed in f64 from the barycentrics, moved along the
//! geometric normal toward the side the primary ray came from by `1e-5 · diagonal + 4 ulp(max |p|)`.
//! Primary hits come from a tracer (any structure over the same scene) through
//! [`par_intersect`]; the output never depends on the thread count. With the same seed, the first
//! primary batch of a shadow/diffuse set is exactly the primary set of that seed and count; more
//! batches (with derived seeds) are traced until `count` secondary rays exist. Every ray has
//! finite `org`/`dir`, a unit direction and `t_min = 0`.
//!
//! When the scene is 2-D ([`Scene::planar`]), every set lies in the plane z = 0 instead: see
//! [`crate::rays2d`] (a camera fan, a light in the plane, in-plane diffuse directions, random rays
//! through the 2-D box); the seeds, batches and hit-fraction rules are the same.

pub use crate::rayspec::{Camera, QueryKind, RayError, RayKind, MIN_HIT_FRACTION_INV};

use crate::accel::{par_intersect, DynAccel};
use crate::geom::{Aabb, Hit, Ray};
use crate::scene::Scene;
use glam::{DVec3, Vec3};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::f64::consts::PI;

/// The hit fraction is judged once at least this many primary rays were traced.
const MIN_JUDGED: usize = 10_000;

/// The default point light: centre + half extent·(0.2, 0.7, 0.1).
pub fn default_light(bounds: &Aabb) -> Vec3 {
    bounds.center() + bounds.extent() * 0.5 * Vec3::new(0.2, 0.7, 0.1)
}

/// Optional overrides for ray generation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RayConfig {
    /// Camera (default: [`Camera::default_for`] the scene bounds).
    pub camera: Option<Camera>,
    /// Point light for shadow rays (default: [`default_light`]).
    pub light: Option<Vec3>,
}

/// A generated ray set and how it was made.
#[derive(Clone, Debug, PartialEq)]
pub struct RaySet {
    /// Kind.
    pub kind: RayKind,
    /// Requested (and delivered) number of rays.
    pub count: usize,
    /// Seed.
    pub seed: u64,
    /// Whether these are any-hit queries (shadow) rather than closest-hit.
    pub any_hit: bool,
    /// The rays.
    pub rays: Vec<Ray>,
    /// Camera used for primary rays.
    pub camera: Camera,
    /// Light position (shadow rays only).
    pub light: Option<Vec3>,
    /// Primary rays traced to make secondary rays (0 for primary and random sets).
    pub primary_traced: usize,
    /// For shadow and diffuse sets, the triangle each ray leaves from (for self-hit figures).
    pub origins: Option<Vec<u32>>,
}

impl RaySet {
    /// The query kind.
    pub fn query(&self) -> QueryKind {
        self.kind.query()
    }
}

/// SplitMix64 finaliser: derives independent stream seeds.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

pub(crate) fn stream(seed: u64, tag: u64, index: u64) -> Pcg64 {
    Pcg64::seed_from_u64(mix(mix(seed ^ tag.rotate_left(48)) ^ index))
}

const TAG_PRIMARY: u64 = 1;
const TAG_SECONDARY: u64 = 2;
const TAG_RANDOM: u64 = 3;

/// `count` primary rays: the first `count` pixels (row-major) of a jittered `w × h` image with
/// `w = ceil(sqrt(count))`, `h = ceil(count / w)`; unit directions, `t = [0, inf]`.
pub fn primary_rays(camera: &Camera, count: usize, seed: u64) -> Result<Vec<Ray>, RayError> {
    primary_batch(camera, count, seed, 0)
}

fn primary_batch(
    camera: &Camera,
    count: usize,
    seed: u64,
    batch: u64,
) -> Result<Vec<Ray>, RayError> {
    camera.validate()?;
    if count == 0 {
        return Ok(Vec::new());
    }
    let w = (count as f64).sqrt().ceil() as usize;
    let h = count.div_ceil(w);
    let (f, r, u) = camera.frame();
    let tan = (camera.fov as f64 * 0.5).to_radians().tan();
    let aspect = w as f64 / h as f64;
    let mut rng = stream(seed, TAG_PRIMARY, batch);
    let mut rays = Vec::with_capacity(count);
    for k in 0..count {
        let (i, j) = ((k % w) as f64, (k / w) as f64);
        let (jx, jy) = (rng.gen::<f64>(), rng.gen::<f64>());
        let sx = ((i + jx) / w as f64 * 2.0 - 1.0) * tan * aspect;
        let sy = (1.0 - (j + jy) / h as f64 * 2.0) * tan;
        let d = (f + r * sx + u * sy).normalize();
        rays.push(Ray::new(camera.eye, d.as_vec3(), 0.0, f32::INFINITY));
    }
    Ok(rays)
}

/// Where a secondary ray starts for a hit, and the unit geometric normal facing the incoming side.
///
/// The point is recomputed in f64 from the barycentrics, then moved along that normal by
/// `1e-5 · scene diagonal + 4 ulp(max |p|)`. `None` for a hit on a triangle whose normal
/// vanishes even in f64.
pub fn secondary_origin(scene: &Scene, ray: &Ray, hit: &Hit) -> Option<(Vec3, Vec3)> {
    let [a, b, c] = scene.triangle(hit.prim as usize).map(|v| v.as_dvec3());
    let (u, v) = (hit.u as f64, hit.v as f64);
    let p = a + (b - a) * u + (c - a) * v;
    let mut n = (b - a).cross(c - a);
    let len = n.length();
    if !(len > 0.0 && len.is_finite()) {
        return None;
    }
    n /= len;
    if n.dot(ray.dir.as_dvec3()) > 0.0 {
        n = -n;
    }
    let mag = p.abs().max_element() as f32;
    let ulp = f32::from_bits(mag.to_bits() + 1) - mag;
    let eps = 1e-5 * scene.bounds().diagonal() as f64 + 4.0 * ulp as f64;
    let o = (p + n * eps).as_vec3();
    o.is_finite().then_some((o, n.as_vec3()))
}

/// Cosine-weighted direction about unit normal `n`.
pub(crate) fn cosine_hemisphere(n: DVec3, rng: &mut Pcg64) -> DVec3 {
    let (r1, r2) = (rng.gen::<f64>(), rng.gen::<f64>());
    let phi = 2.0 * PI * r1;
    let r = r2.sqrt();
    let z = (1.0 - r2).max(0.0).sqrt();
    // Duff et al. 2017, branchless orthonormal basis.
    let sign = 1f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let t = DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let bt = DVec3::new(b, sign + n.y * n.y * a, -n.y);
    (t * (r * phi.cos()) + bt * (r * phi.sin()) + n * z).normalize()
}

/// Generate `count` rays of `kind` over `scene` with the default camera and light; `tracer` (any
/// structure over the same scene) supplies primary hits for shadow and diffuse rays.
pub fn generate(
    kind: RayKind,
    scene: &Scene,
    count: usize,
    seed: u64,
    tracer: &dyn DynAccel,
) -> Result<RaySet, RayError> {
    generate_with(kind, scene, count, seed, tracer, &RayConfig::default())
}

/// [`generate`] with an explicit camera and/or light.
pub fn generate_with(
    kind: RayKind,
    scene: &Scene,
    count: usize,
    seed: u64,
    tracer: &dyn DynAccel,
    config: &RayConfig,
) -> Result<RaySet, RayError> {
    let bounds = scene.bounds();
    let planar = scene.planar();
    let camera = match (config.camera, planar) {
        (Some(c), Some(_)) => crate::rays2d::flatten_camera(&c)?,
        (Some(c), None) => c,
        (None, _) => {
            if bounds.extent().max_element() <= 0.0 {
                return Err(RayError::DegenerateBounds {
                    scene: scene.name().to_string(),
                    bounds,
                });
            }
            match planar {
                Some(p) => crate::rays2d::default_camera(p),
                None => Camera::default_for(&bounds),
            }
        }
    };
    camera.validate()?;
    let light = match kind {
        RayKind::Shadow => {
            let l = match (config.light, planar) {
                (Some(l), Some(_)) => Vec3::new(l.x, l.y, 0.0),
                (Some(l), None) => l,
                (None, Some(p)) => crate::rays2d::default_light(p),
                (None, None) => default_light(&bounds),
            };
            if !l.is_finite() {
                return Err(RayError::BadLight(l));
            }
            Some(l)
        }
        _ => None,
    };
    let mut set = RaySet {
        kind,
        count,
        seed,
        any_hit: kind.query() == QueryKind::Any,
        rays: Vec::new(),
        camera,
        light,
        primary_traced: 0,
        origins: None,
    };
    match (kind, planar) {
        (RayKind::Primary, _) => set.rays = any_primary_batch(scene, &camera, count, seed, 0)?,
        (RayKind::Random, None) => set.rays = random_rays(&bounds, count, seed),
        (RayKind::Random, Some(p)) => {
            set.rays = crate::rays2d::random(p, count, &mut stream(seed, TAG_RANDOM, 0))
        }
        (RayKind::Shadow | RayKind::Diffuse, _) => secondary(&mut set, scene, tracer)?,
    }
    debug_assert_eq!(set.rays.len(), count);
    Ok(set)
}

/// Uniform origins in `bounds`, uniform unit directions, `t = [0, inf]`.
pub fn random_rays(bounds: &Aabb, count: usize, seed: u64) -> Vec<Ray> {
    let mut rng = stream(seed, TAG_RANDOM, 0);
    let (lo, ext) = (bounds.min.as_dvec3(), bounds.extent().as_dvec3());
    (0..count)
        .map(|_| {
            let o = lo + ext * DVec3::new(rng.gen(), rng.gen(), rng.gen());
            let z = 1.0 - 2.0 * rng.gen::<f64>();
            let phi = 2.0 * PI * rng.gen::<f64>();
            let s = (1.0 - z * z).max(0.0).sqrt();
            let d = DVec3::new(s * phi.cos(), z, s * phi.sin());
            // Rounding may push a coordinate just past the box; clamp keeps the origin inside.
            let o = o.as_vec3().clamp(bounds.min, bounds.max);
            Ray::new(o, d.normalize().as_vec3(), 0.0, f32::INFINITY)
        })
        .collect()
}

/// A primary batch: the camera image for a mesh, the camera fan for a 2-D scene.
fn any_primary_batch(
    scene: &Scene,
    camera: &Camera,
    count: usize,
    seed: u64,
    batch: u64,
) -> Result<Vec<Ray>, RayError> {
    match scene.planar() {
        None => primary_batch(camera, count, seed, batch),
        Some(_) => {
            camera.validate()?;
            Ok(crate::rays2d::fan(
                camera,
                count,
                &mut stream(seed, TAG_PRIMARY, batch),
            ))
        }
    }
}

/// The shadow or diffuse ray of `set.kind` for a primary hit (`None` when the hit is unusable).
fn secondary_ray(
    set: &RaySet,
    scene: &Scene,
    ray: &Ray,
    hit: &Hit,
    rng: &mut Pcg64,
) -> Option<Ray> {
    if let Some(p) = scene.planar() {
        let (o, n) = crate::rays2d::secondary_origin(p, ray, hit)?;
        return match set.kind {
            RayKind::Shadow => {
                crate::rays2d::shadow(o, set.light.expect("shadow sets have a light"))
            }
            _ => Some(crate::rays2d::diffuse(o, n, rng)),
        };
    }
    let (o, n) = secondary_origin(scene, ray, hit)?;
    match set.kind {
        RayKind::Shadow => {
            let l = set.light.expect("shadow sets have a light");
            let d = l.as_dvec3() - o.as_dvec3();
            let dist = d.length();
            let (dir, tmax) = ((d / dist).as_vec3(), (dist * (1.0 - 1e-4)) as f32);
            if !(dist > 0.0
                && dir.is_finite()
                && dir != Vec3::ZERO
                && tmax > 0.0
                && tmax.is_finite())
            {
                return None;
            }
            Some(Ray::new(o, dir, 0.0, tmax))
        }
        _ => {
            let d = cosine_hemisphere(n.as_dvec3(), rng).as_vec3();
            if !(d.is_finite() && d != Vec3::ZERO) {
                return None;
            }
            Some(Ray::new(o, d, 0.0, f32::INFINITY))
        }
    }
}

fn secondary(set: &mut RaySet, scene: &Scene, tracer: &dyn DynAccel) -> Result<(), RayError> {
    let count = set.count;
    let mut rng = stream(set.seed, TAG_SECONDARY, set.kind as u64);
    let mut out = Vec::with_capacity(count);
    let mut origins = Vec::with_capacity(count);
    let mut traced = 0usize;
    let mut batch = 0u64;
    // Bound on total primary work: the minimum hit fraction over the whole request.
    let budget = count.saturating_mul(MIN_HIT_FRACTION_INV).max(1 << 16);
    while out.len() < count {
        let need = count - out.len();
        let n = if batch == 0 {
            count
        } else {
            // Enough for the missing rays at the hit fraction so far, plus slack; at most 4M per batch.
            let rate = out.len().max(1) as f64 / traced as f64;
            (((need as f64 / rate) * 1.1).ceil() as usize + 64).min(1 << 22)
        };
        let prim = any_primary_batch(scene, &set.camera, n, set.seed, batch)?;
        let hits = par_intersect(tracer, &prim);
        traced += n;
        for (ray, hit) in prim.iter().zip(&hits) {
            if out.len() == count {
                break;
            }
            let Some(hit) = hit else { continue };
            if hit.prim as usize >= scene.num_triangles() {
                return Err(RayError::WrongTracer {
                    tracer: tracer.name(),
                    prim: hit.prim,
                    scene: scene.name().to_string(),
                    triangles: scene.num_triangles(),
                });
            }
            let Some(r) = secondary_ray(set, scene, ray, hit, &mut rng) else {
                continue;
            };
            out.push(r);
            origins.push(hit.prim);
        }
        // Judge the hit fraction only once enough rays were traced for it to mean something.
        let too_few = traced >= MIN_JUDGED && out.len() * MIN_HIT_FRACTION_INV < traced;
        if out.len() < count && (too_few || traced >= budget) {
            return Err(RayError::TooFewHits {
                scene: scene.name().to_string(),
                kind: set.kind,
                count,
                hits: out.len(),
                traced,
            });
        }
        batch += 1;
    }
    set.rays = out;
    set.origins = Some(origins);
    set.primary_traced = traced;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_parse() {
        for k in RayKind::ALL {
            assert_eq!(k.name().parse::<RayKind>().unwrap(), k);
        }
        let e = "diffus".parse::<RayKind>().unwrap_err().to_string();
        assert!(
            e.contains("diffus") && e.contains("primary|shadow|diffuse|random"),
            "{e}"
        );
    }

    #[test]
    fn image_layout() {
        let cam = Camera {
            eye: Vec3::ZERO,
            look_at: Vec3::Z,
            fov: 90.0,
            up: None,
        };
        let r = primary_rays(&cam, 10, 3).unwrap();
        assert_eq!(r.len(), 10);
        // 4 x 3 image: first row looks up (+y), pixel 0 to the left.
        assert!(r[0].dir.y > 0.0 && r[9].dir.y < 0.0);
        assert!(r
            .iter()
            .all(|r| (r.dir.length() - 1.0).abs() < 1e-6 && r.dir.z > 0.0));
    }

    #[test]
    fn hemisphere_is_about_normal() {
        let mut rng = stream(1, 9, 0);
        for n in [
            DVec3::Z,
            -DVec3::Z,
            DVec3::X,
            DVec3::new(0.3, -0.4, 0.866).normalize(),
        ] {
            let mean: DVec3 = (0..2000)
                .map(|_| cosine_hemisphere(n, &mut rng))
                .inspect(|d| assert!(d.dot(n) >= 0.0))
                .sum();
            // E[cos θ] = 2/3 for a cosine-weighted hemisphere.
            assert!((mean.dot(n) / 2000.0 - 2.0 / 3.0).abs() < 0.03);
        }
    }
}
