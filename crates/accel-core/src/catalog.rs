//! Scene resolution: OBJ paths, names of the default set (`bench-scenes/manifest.json`) and
//! procedural specs, with one error type whose messages always say where the problem is.
//!
//! The manifest is JSON:
//!
//! ```json
//! { "version": 1,
//!   "scenes": [
//!     { "name": "cornell_box", "file": "cornell_box.obj", "description": "...",
//!       "camera": { "eye": [0, 1, 3.9], "look_at": [0, 1, 0], "fov": 40 } },
//!     { "name": "sphere_20k", "procedural": "sphere:tris=20000", "description": "..." } ] }
//! ```
//!
//! Each entry has exactly one of `file` (relative to the manifest's folder, or absolute) and
//! `procedural`; `camera` is optional (`up` defaults to +y, `fov` is vertical, in degrees).

pub use crate::obj::LoadError;
use crate::procedural;
use crate::rays::Camera;
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// File name of the manifest inside a scene folder.
pub const MANIFEST_FILE: &str = "manifest.json";

/// Environment variable naming the default scene folder.
pub const SCENES_ENV: &str = "ACCEL_BENCH_SCENES";

/// Current manifest format version.
pub const MANIFEST_VERSION: u32 = 1;

/// The manifest of a scene folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Format version ([`MANIFEST_VERSION`]).
    pub version: u32,
    /// The default scene set, in presentation order.
    pub scenes: Vec<ManifestEntry>,
}

/// One scene of the default set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestEntry {
    /// Name used on the command line.
    pub name: String,
    /// OBJ file, relative to the manifest's folder (exclusive with `procedural`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// Procedural spec (exclusive with `file`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub procedural: Option<String>,
    /// One-line description.
    pub description: String,
    /// Camera for primary rays (default: [`Camera::default_for`] the scene bounds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<Camera>,
}

impl ManifestEntry {
    /// Where the scene comes from: the file path (resolved against `dir`) or the spec.
    pub fn source(&self, dir: &Path) -> SceneSource {
        match (&self.file, &self.procedural) {
            (Some(f), _) => SceneSource::File(dir.join(f)),
            (None, Some(p)) => SceneSource::Procedural(p.clone()),
            (None, None) => unreachable!("validated when the manifest was loaded"),
        }
    }
}

/// Where a resolved scene came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SceneSource {
    /// An OBJ file.
    File(PathBuf),
    /// A procedural spec.
    Procedural(String),
}

impl std::fmt::Display for SceneSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SceneSource::File(p) => write!(f, "{}", p.display()),
            SceneSource::Procedural(s) => f.write_str(s),
        }
    }
}

/// A resolved scene argument: the scene plus what the manifest says about it.
#[derive(Clone, Debug)]
pub struct Resolved {
    /// The scene (named by the manifest name, file stem or procedural spec).
    pub scene: Scene,
    /// Where it came from.
    pub source: SceneSource,
    /// The manifest entry's camera, if any.
    pub camera: Option<Camera>,
    /// The manifest entry's description, if it came from the manifest.
    pub description: Option<String>,
}

/// One line of `accel-bench scenes`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SceneSummary {
    /// Manifest name.
    pub name: String,
    /// Triangle count.
    pub triangles: usize,
    /// One-line description.
    pub description: String,
    /// File path or procedural spec.
    pub source: String,
}

/// The default scene folder: `$ACCEL_BENCH_SCENES`, else this workspace's `bench-scenes/` (located
/// at compile time) if it exists, else `./bench-scenes`.
pub fn default_scene_dir() -> PathBuf {
    if let Some(d) = std::env::var_os(SCENES_ENV).filter(|d| !d.is_empty()) {
        return PathBuf::from(d);
    }
    let built = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../bench-scenes");
    if built.join(MANIFEST_FILE).is_file() {
        return built;
    }
    PathBuf::from("bench-scenes")
}

/// Read and check `dir/manifest.json`: version, unique names that do not clash with generators,
/// exactly one of `file`/`procedural`, valid cameras.
pub fn load_manifest(dir: &Path) -> Result<Manifest, LoadError> {
    let path = dir.join(MANIFEST_FILE);
    let text = std::fs::read_to_string(&path).map_err(|source| LoadError::Io {
        path: path.clone(),
        source,
    })?;
    let bad = |message: String| LoadError::Manifest {
        path: path.clone(),
        message,
    };
    let m: Manifest =
        serde_json::from_str(&text).map_err(|e| bad(format!("invalid manifest: {e}")))?;
    if m.version != MANIFEST_VERSION {
        return Err(bad(format!(
            "manifest version {} is not supported (expected {MANIFEST_VERSION})",
            m.version
        )));
    }
    for (i, e) in m.scenes.iter().enumerate() {
        let valid_name = !e.name.is_empty()
            && e.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
            && !e.name.ends_with(".obj");
        if !valid_name {
            return Err(bad(format!(
                "scene {i}: name {:?} must be non-empty, use only letters, digits, '_', '-', '.' and not end in .obj",
                e.name
            )));
        }
        if procedural::find_generator(&e.name).is_some() {
            return Err(bad(format!(
                "scene {:?}: the name clashes with a procedural generator",
                e.name
            )));
        }
        if m.scenes[..i].iter().any(|o| o.name == e.name) {
            return Err(bad(format!("scene {:?} is listed twice", e.name)));
        }
        if e.file.is_some() == e.procedural.is_some() {
            return Err(bad(format!(
                "scene {:?}: give exactly one of \"file\" and \"procedural\"",
                e.name
            )));
        }
        if let Some(c) = &e.camera {
            c.validate()
                .map_err(|err| bad(format!("scene {:?}: {err}", e.name)))?;
        }
    }
    Ok(m)
}

/// Load one manifest entry (named by its manifest name).
pub fn load_entry(entry: &ManifestEntry, dir: &Path) -> Result<Scene, LoadError> {
    let source = entry.source(dir);
    let r = match &source {
        SceneSource::File(p) => crate::obj::load_obj(p),
        SceneSource::Procedural(s) => procedural::generate(s).map_err(LoadError::from),
    };
    r.map(|s| s.with_name(entry.name.clone()))
        .map_err(|e| LoadError::Entry {
            name: entry.name.clone(),
            manifest: dir.join(MANIFEST_FILE),
            source: Box::new(e),
        })
}

/// Resolve a scene argument: an existing file (or anything ending in `.obj`) is loaded as OBJ; a
/// name of `manifest_dir`'s manifest loads that entry; a spec whose name is a generator is
/// generated; anything else is an error listing the manifest names and the generators.
pub fn resolve(arg: &str, manifest_dir: &Path) -> Result<Resolved, LoadError> {
    let path = Path::new(arg);
    if path.is_file() || arg.to_ascii_lowercase().ends_with(".obj") {
        let scene = crate::obj::load_obj(path)?;
        return Ok(Resolved {
            scene,
            source: SceneSource::File(path.to_path_buf()),
            camera: None,
            description: None,
        });
    }
    let manifest = match load_manifest(manifest_dir) {
        Ok(m) => Some(m),
        Err(LoadError::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(e),
    };
    if let Some(e) = manifest
        .as_ref()
        .and_then(|m| m.scenes.iter().find(|e| e.name == arg))
    {
        let scene = load_entry(e, manifest_dir)?;
        return Ok(Resolved {
            scene,
            source: e.source(manifest_dir),
            camera: e.camera,
            description: Some(e.description.clone()),
        });
    }
    let gen_name = arg.split_once(':').map_or(arg, |(n, _)| n).trim();
    if procedural::find_generator(gen_name).is_some() {
        let scene = procedural::generate(arg)?;
        return Ok(Resolved {
            scene,
            source: SceneSource::Procedural(arg.to_string()),
            camera: None,
            description: None,
        });
    }
    let names = match &manifest {
        Some(m) if !m.scenes.is_empty() => m
            .scenes
            .iter()
            .map(|e| e.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        Some(_) => format!(
            "{} lists no scenes",
            manifest_dir.join(MANIFEST_FILE).display()
        ),
        None => format!("no {} found", manifest_dir.join(MANIFEST_FILE).display()),
    };
    Err(LoadError::UnknownScene {
        arg: arg.to_string(),
        names,
        generators: procedural::generator_names(),
    })
}

/// [`resolve`], keeping only the scene.
pub fn resolve_scene(arg: &str, manifest_dir: &Path) -> Result<Scene, LoadError> {
    resolve(arg, manifest_dir).map(|r| r.scene)
}

/// The default set of `dir`'s manifest with triangle counts (every scene is loaded).
pub fn list_default(dir: &Path) -> Result<Vec<SceneSummary>, LoadError> {
    let m = load_manifest(dir)?;
    m.scenes
        .iter()
        .map(|e| {
            let s = load_entry(e, dir)?;
            Ok(SceneSummary {
                name: e.name.clone(),
                triangles: s.num_triangles(),
                description: e.description.clone(),
                source: e.source(dir).to_string(),
            })
        })
        .collect()
}
