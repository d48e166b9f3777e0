//! Triangle scenes: positions, indices, bounds and a content hash, validated on construction; and
//! [`Planar`], the 2-D segments an extruded scene carries, validated the same way with the same
//! [`SceneError`] (their extrusion and the wall kernel are in [`crate::planar`], above this module).

use crate::geom::Aabb;
use glam::{Vec2, Vec3};
use std::fmt;
use std::sync::Arc;

/// Why a scene could not be built; every variant names where the problem is.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SceneError {
    /// The scene has no triangles.
    #[error("{source_name}: the mesh is empty (no triangles)")]
    Empty {
        /// Where the scene came from (file or procedural spec).
        source_name: String,
    },
    /// A vertex has a NaN or infinite coordinate.
    #[error("{source_name}: vertex {vertex}{line} has a non-finite coordinate ({x}, {y}, {z})", line = fmt_line(*.line))]
    NonFinite {
        /// Where the scene came from.
        source_name: String,
        /// 0-based vertex index.
        vertex: usize,
        /// 1-based line in the source file, when known.
        line: Option<usize>,
        /// The offending coordinates.
        x: f32,
        /// The offending coordinates.
        y: f32,
        /// The offending coordinates.
        z: f32,
    },
    /// A triangle refers to a vertex that does not exist.
    #[error("{source_name}: triangle {triangle}{line} refers to vertex {index} but there are only {vertices} vertices", line = fmt_line(*.line))]
    IndexOutOfRange {
        /// Where the scene came from.
        source_name: String,
        /// 0-based triangle index.
        triangle: usize,
        /// 1-based line in the source file, when known.
        line: Option<usize>,
        /// The 0-based vertex index referred to.
        index: u64,
        /// Number of vertices in the mesh.
        vertices: usize,
    },
    /// The mesh has more triangles or vertices than 32-bit indices can address.
    #[error("{source_name}: too large ({what}: {count}, limit {limit})")]
    TooLarge {
        /// Where the scene came from.
        source_name: String,
        /// What overflowed.
        what: &'static str,
        /// How many there are.
        count: usize,
        /// The limit.
        limit: usize,
    },
}

fn fmt_line(line: Option<usize>) -> String {
    match line {
        Some(l) => format!(" (line {l})"),
        None => String::new(),
    }
}

/// A triangle mesh: the input every structure is built from.
#[derive(Clone)]
pub struct Scene {
    name: String,
    positions: Vec<Vec3>,
    indices: Vec<[u32; 3]>,
    bounds: Aabb,
    hash: u64,
    planar: Option<Arc<Planar>>,
}

impl fmt::Debug for Scene {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Scene")
            .field("name", &self.name)
            .field("vertices", &self.positions.len())
            .field("triangles", &self.indices.len())
            .field("bounds", &self.bounds)
            .field("hash", &format_args!("{:016x}", self.hash))
            .field("segments", &self.planar.as_ref().map(|p| p.len()))
            .finish()
    }
}

/// Maximum number of triangles (primitive ids must fit in 30 bits for compact nodes).
pub const MAX_TRIANGLES: usize = (1 << 30) - 1;

impl Scene {
    /// Build a scene, rejecting empty meshes, non-finite coordinates and out-of-range indices.
    ///
    /// `lines` optionally maps vertex and triangle indices to 1-based source lines for messages.
    pub fn new(
        name: impl Into<String>,
        positions: Vec<Vec3>,
        indices: Vec<[u32; 3]>,
    ) -> Result<Scene, SceneError> {
        Self::with_lines(name, positions, indices, None, None)
    }

    /// Like [`Scene::new`], with optional per-vertex and per-triangle source line numbers for errors.
    pub fn with_lines(
        name: impl Into<String>,
        positions: Vec<Vec3>,
        indices: Vec<[u32; 3]>,
        vertex_lines: Option<&[usize]>,
        tri_lines: Option<&[usize]>,
    ) -> Result<Scene, SceneError> {
        let name = name.into();
        if indices.is_empty() {
            return Err(SceneError::Empty { source_name: name });
        }
        if indices.len() > MAX_TRIANGLES {
            return Err(SceneError::TooLarge {
                source_name: name,
                what: "triangles",
                count: indices.len(),
                limit: MAX_TRIANGLES,
            });
        }
        if positions.len() > u32::MAX as usize {
            return Err(SceneError::TooLarge {
                source_name: name,
                what: "vertices",
                count: positions.len(),
                limit: u32::MAX as usize,
            });
        }
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            let p = positions[i];
            return Err(SceneError::NonFinite {
                source_name: name,
                vertex: i,
                line: vertex_lines.and_then(|l| l.get(i).copied()),
                x: p.x,
                y: p.y,
                z: p.z,
            });
        }
        for (t, tri) in indices.iter().enumerate() {
            if let Some(&bad) = tri.iter().find(|&&i| i as usize >= positions.len()) {
                return Err(SceneError::IndexOutOfRange {
                    source_name: name,
                    triangle: t,
                    line: tri_lines.and_then(|l| l.get(t).copied()),
                    index: bad as u64,
                    vertices: positions.len(),
                });
            }
        }
        // Bounds over referenced vertices only, so unused far-away vertices do not inflate the box.
        let mut bounds = Aabb::EMPTY;
        for tri in &indices {
            for &i in tri {
                bounds = bounds.grow(positions[i as usize]);
            }
        }
        let hash = content_hash(&positions, &indices);
        Ok(Scene {
            name,
            positions,
            indices,
            bounds,
            hash,
            planar: None,
        })
    }

    /// Attach the 2-D segments this scene is the extrusion of (see [`crate::planar`]); the
    /// triangles, bounds and content hash are those of the extrusion and stay unchanged.
    pub fn with_planar(mut self, planar: Arc<Planar>) -> Self {
        self.planar = Some(planar);
        self
    }

    /// The 2-D segments, when this scene is the extrusion of a 2-D scene.
    pub fn planar(&self) -> Option<&Arc<Planar>> {
        self.planar.as_ref()
    }

    /// 2 for an extruded 2-D scene, 3 for a mesh.
    pub fn dims(&self) -> u8 {
        if self.planar.is_some() {
            2
        } else {
            3
        }
    }

    /// Human-readable name (manifest name, procedural spec or file stem).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Rename the scene (the content hash is unchanged).
    pub fn with_name(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    /// Vertex positions.
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// Triangle vertex indices.
    pub fn indices(&self) -> &[[u32; 3]] {
        &self.indices
    }

    /// Number of triangles.
    pub fn num_triangles(&self) -> usize {
        self.indices.len()
    }

    /// Bounding box of all referenced vertices.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// 64-bit FNV-1a hash of the vertex bits and indices: identifies the exact geometry.
    pub fn content_hash(&self) -> u64 {
        self.hash
    }

    /// The three vertices of triangle `i`.
    #[inline]
    pub fn triangle(&self, i: usize) -> [Vec3; 3] {
        let [a, b, c] = self.indices[i];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// Bounding box of triangle `i`.
    pub fn triangle_bounds(&self, i: usize) -> Aabb {
        let [a, b, c] = self.triangle(i);
        Aabb::new(a.min(b).min(c), a.max(b).max(c))
    }

    /// Unnormalised geometric normal `(v1 - v0) × (v2 - v0)` of triangle `i`.
    pub fn geometric_normal(&self, i: usize) -> Vec3 {
        let [a, b, c] = self.triangle(i);
        (b - a).cross(c - a)
    }

    /// All triangles as vertex triples (the layout the kernels read).
    pub fn triangle_soup(&self) -> Vec<[Vec3; 3]> {
        (0..self.indices.len()).map(|i| self.triangle(i)).collect()
    }
}

/// A 2-D scene: line segments in the xy plane.
#[derive(Clone, Debug, PartialEq)]
pub struct Planar {
    segs: Vec<[Vec2; 2]>,
    min: Vec2,
    max: Vec2,
    height: f32,
}

impl Planar {
    /// Check and wrap segments: at least one, all coordinates finite, at most `MAX_TRIANGLES / 2`.
    pub fn new(name: &str, segs: Vec<[Vec2; 2]>) -> Result<Planar, SceneError> {
        if segs.is_empty() {
            return Err(SceneError::Empty {
                source_name: name.to_string(),
            });
        }
        if segs.len() > MAX_TRIANGLES / 2 {
            return Err(SceneError::TooLarge {
                source_name: name.to_string(),
                what: "segments",
                count: segs.len(),
                limit: MAX_TRIANGLES / 2,
            });
        }
        let mut min = Vec2::splat(f32::INFINITY);
        let mut max = Vec2::splat(f32::NEG_INFINITY);
        for (i, s) in segs.iter().enumerate() {
            for (k, p) in s.iter().enumerate() {
                if !p.is_finite() {
                    return Err(SceneError::NonFinite {
                        source_name: name.to_string(),
                        vertex: 2 * i + k,
                        line: None,
                        x: p.x,
                        y: p.y,
                        z: 0.0,
                    });
                }
                min = min.min(*p);
                max = max.max(*p);
            }
        }
        let ext = (max - min).max_element();
        // A single point (all segments degenerate at one place) still gets a non-zero wall.
        let height = if ext > 0.0 { ext } else { 1.0 };
        Ok(Planar {
            segs,
            min,
            max,
            height,
        })
    }

    /// The segments `[a, b]`; segment `i` is triangles `2i` and `2i + 1` of the extrusion.
    pub fn segments(&self) -> &[[Vec2; 2]] {
        &self.segs
    }

    /// Number of segments.
    pub fn len(&self) -> usize {
        self.segs.len()
    }

    /// Whether there is no segment (never true for a constructed `Planar`).
    pub fn is_empty(&self) -> bool {
        self.segs.is_empty()
    }

    /// Lower corner of the 2-D bounding box.
    pub fn min(&self) -> Vec2 {
        self.min
    }

    /// Upper corner of the 2-D bounding box.
    pub fn max(&self) -> Vec2 {
        self.max
    }

    /// Half-height `h` of the walls: they span `z ∈ [-h, h]` (the larger side of the 2-D box, or 1).
    pub fn height(&self) -> f32 {
        self.height
    }

    /// The 3-D box of the extrusion.
    pub fn bounds3(&self) -> Aabb {
        Aabb::new(self.min.extend(-self.height), self.max.extend(self.height))
    }
}

fn content_hash(positions: &[Vec3], indices: &[[u32; 3]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut feed = |x: u32| {
        for b in x.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    feed(positions.len() as u32);
    for p in positions {
        feed(p.x.to_bits());
        feed(p.y.to_bits());
        feed(p.z.to_bits());
    }
    feed(indices.len() as u32);
    for t in indices {
        t.iter().for_each(|&i| feed(i));
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        (vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2]])
    }

    #[test]
    fn rejects_empty() {
        let e = Scene::new("e", vec![Vec3::ZERO], vec![]).unwrap_err();
        assert!(matches!(e, SceneError::Empty { .. }));
        assert!(e.to_string().contains("empty"));
    }

    #[test]
    fn rejects_nan_and_names_line() {
        let (mut p, i) = tri();
        p[1].y = f32::NAN;
        let e = Scene::with_lines("f.obj", p, i, Some(&[3, 4, 5]), None).unwrap_err();
        assert!(matches!(
            e,
            SceneError::NonFinite {
                vertex: 1,
                line: Some(4),
                ..
            }
        ));
        assert!(e.to_string().contains("f.obj"));
        assert!(e.to_string().contains("line 4"));
    }

    #[test]
    fn rejects_out_of_range() {
        let (p, _) = tri();
        let e = Scene::new("s", p, vec![[0, 1, 3]]).unwrap_err();
        assert!(matches!(
            e,
            SceneError::IndexOutOfRange {
                index: 3,
                vertices: 3,
                ..
            }
        ));
    }

    #[test]
    fn hash_depends_on_bits() {
        let (p, i) = tri();
        let a = Scene::new("a", p.clone(), i.clone()).unwrap();
        let mut p2 = p;
        p2[2].z = -0.0;
        let b = Scene::new("b", p2, i).unwrap();
        assert_ne!(a.content_hash(), b.content_hash());
        assert_eq!(a.bounds(), Aabb::new(Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0)));
    }
}
