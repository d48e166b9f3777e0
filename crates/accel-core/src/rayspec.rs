//! What a ray set is asked for, shared by the 3-D sets ([`crate::rays`]) and the 2-D ones
//! ([`crate::rays2d`]): its kind and query, the camera, and why a set cannot be made
//! ([`RayError`]). It stands below both, so the 2-D sets do not reach up into the module that
//! dispatches to them. Its items are re-exported from [`crate::rays`].

use crate::geom::Aabb;
use glam::{DVec3, Vec3};
use serde::{Deserialize, Serialize};

/// Which ray set to generate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RayKind {
    /// Camera rays through a jittered image.
    Primary,
    /// Primary hit points to a point light (any-hit).
    Shadow,
    /// Cosine-weighted hemisphere at primary hit points (incoherent).
    Diffuse,
    /// Uniform origins in the scene box, uniform directions.
    Random,
}

impl RayKind {
    /// Every kind, in presentation order.
    pub const ALL: [RayKind; 4] = [
        RayKind::Primary,
        RayKind::Shadow,
        RayKind::Diffuse,
        RayKind::Random,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            RayKind::Primary => "primary",
            RayKind::Shadow => "shadow",
            RayKind::Diffuse => "diffuse",
            RayKind::Random => "random",
        }
    }

    /// The query these rays are traced with.
    pub fn query(self) -> QueryKind {
        match self {
            RayKind::Shadow => QueryKind::Any,
            _ => QueryKind::Closest,
        }
    }

    /// `primary|shadow|diffuse|random`.
    pub fn valid_names() -> String {
        Self::ALL.map(|k| k.name()).join("|")
    }
}

impl std::fmt::Display for RayKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for RayKind {
    type Err = RayError;
    fn from_str(s: &str) -> Result<Self, RayError> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| RayError::UnknownKind {
                given: s.to_string(),
                valid: Self::valid_names(),
            })
    }
}

/// Closest-hit or any-hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum QueryKind {
    /// `intersect`: the closest hit.
    Closest,
    /// `occluded`: whether any hit exists.
    Any,
}

impl QueryKind {
    /// `closest` or `any`.
    pub fn name(self) -> &'static str {
        match self {
            QueryKind::Closest => "closest",
            QueryKind::Any => "any",
        }
    }
}

/// Why a ray set could not be generated.
#[derive(Debug, thiserror::Error)]
pub enum RayError {
    /// Unknown ray kind name.
    #[error("unknown ray kind {given:?}; valid kinds: {valid}")]
    UnknownKind {
        /// The name given.
        given: String,
        /// `primary|shadow|diffuse|random`.
        valid: String,
    },
    /// The camera is unusable.
    #[error("bad camera: {0}")]
    BadCamera(String),
    /// The light position is not finite.
    #[error("bad light position {0:?}: must be finite")]
    BadLight(Vec3),
    /// The scene box is degenerate (all vertices coincide), so no camera can be placed.
    #[error(
        "scene {scene:?}: cannot place a default camera, the bounding box {bounds:?} has no extent"
    )]
    DegenerateBounds {
        /// The scene.
        scene: String,
        /// Its bounds.
        bounds: Aabb,
    },
    /// Too few primary rays hit the scene to build the secondary set.
    #[error(
        "scene {scene:?}: only {hits} of {traced} primary rays hit the scene (usable for {kind} rays); \
         at least 1 in {MIN_HIT_FRACTION_INV} is needed to generate {count} {kind} rays: choose another camera"
    )]
    TooFewHits {
        /// The scene.
        scene: String,
        /// Ray kind.
        kind: RayKind,
        /// Requested count.
        count: usize,
        /// Usable primary hits.
        hits: usize,
        /// Primary rays traced.
        traced: usize,
    },
    /// The tracer returned a primitive id the scene does not have.
    #[error("tracer {tracer} returned triangle {prim} but scene {scene:?} has {triangles}: is it built over another scene?")]
    WrongTracer {
        /// The tracer's name.
        tracer: String,
        /// The primitive id.
        prim: u32,
        /// The scene.
        scene: String,
        /// Its triangle count.
        triangles: usize,
    },
}

/// Secondary sets fail when fewer than 1 in this many primary rays give a usable hit.
pub const MIN_HIT_FRACTION_INV: usize = 1000;

fn default_fov() -> f32 {
    60.0
}

/// A pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    /// Eye position.
    pub eye: Vec3,
    /// Point the camera looks at.
    pub look_at: Vec3,
    /// Vertical field of view in degrees (default 60).
    #[serde(default = "default_fov")]
    pub fov: f32,
    /// Up vector (default +y, or +z when looking along y).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub up: Option<Vec3>,
}

impl Camera {
    /// The default placement: eye = centre + 0.8·half·(-1, 0.35, -0.9) componentwise (inside the box
    /// near a corner), looking at the centre, 60° fov. Each half extent is raised to at least a tenth
    /// of the largest one, so a flat scene is not seen exactly edge-on.
    pub fn default_for(bounds: &Aabb) -> Camera {
        let c = bounds.center();
        let half = bounds.extent() * 0.5;
        let half = half.max(Vec3::splat(half.max_element() * 0.1));
        Camera {
            eye: c + 0.8 * half * Vec3::new(-1.0, 0.35, -0.9),
            look_at: c,
            fov: 60.0,
            up: None,
        }
    }

    /// Check that the camera is usable (finite, eye != look_at, fov in (0, 180), up not parallel).
    pub fn validate(&self) -> Result<(), RayError> {
        let bad = |m: &str| Err(RayError::BadCamera(format!("{m} (camera {self:?})")));
        if !(self.eye.is_finite() && self.look_at.is_finite()) {
            return bad("eye and look_at must be finite");
        }
        if !(self.fov > 0.0 && self.fov < 180.0) {
            return bad("fov must be in (0, 180) degrees");
        }
        let f = (self.look_at - self.eye).as_dvec3();
        if !f.is_finite() || f.length() <= 0.0 {
            return bad("eye and look_at must differ");
        }
        if let Some(up) = self.up {
            let u = up.as_dvec3();
            if !u.is_finite() || u.cross(f).length() <= 1e-9 * u.length() * f.length() {
                return bad("up must be finite and not parallel to the view direction");
            }
        }
        Ok(())
    }

    /// Orthonormal (forward, right, up) frame in f64.
    pub(crate) fn frame(&self) -> (DVec3, DVec3, DVec3) {
        let f = (self.look_at.as_dvec3() - self.eye.as_dvec3()).normalize();
        let up = match self.up {
            Some(u) => u.as_dvec3(),
            None if f.y.abs() > 0.999 => DVec3::Z,
            None => DVec3::Y,
        };
        let r = f.cross(up).normalize();
        let u = r.cross(f);
        (f, r, u)
    }
}
