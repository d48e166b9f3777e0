//! Wavefront OBJ loading through `tobj`, with errors that name the file and the line.
//!
//! The file is read once into memory and scanned line by line by this module first: the scan
//! checks everything the harness needs (numbers on `v` lines, finite coordinates, face arity,
//! every vertex reference in range, counting OBJ's 1-based and negative/relative indices) and
//! reports the first problem with its line. Only a file that passes the scan goes to `tobj`
//! (`triangulate = true`, positions-only index set), whose models are merged into one [`Scene`]
//! with a global index offset. The scan's own triangle list is then compared with tobj's, triangle
//! by triangle and bit by bit, so the line numbers attached to triangles are provably right.
//!
//! Conventions, matching tobj: `v x y z w` divides by `w` (in f32), `v x y z r g b` ignores the
//! colour; polygons are fan-triangulated from their first vertex; texture and normal indices are
//! checked for syntax (and range, when the file has `vt`/`vn` lines) but otherwise ignored.
//! Stricter than tobj: a vertex must be defined before a face refers to it (the OBJ rule), faces
//! need at least 3 vertices, and `l` (polyline) lines are skipped rather than turned into triangles.
//!
//! [`LoadError`] is the error of every way a scene is loaded: an OBJ file here, a manifest entry
//! or a procedural spec in [`crate::catalog`], which stands above this module and re-exports it.

use crate::procspec::ProcError;
use crate::scene::{Scene, SceneError};
use glam::Vec3;
use std::io::{BufRead, Read};
use std::path::{Path, PathBuf};

/// Why a scene could not be loaded or resolved; every message names the file, line, spec or name.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file is missing or unreadable.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A line of an OBJ file is malformed.
    #[error("{}, line {line}: {message}", path.display())]
    Syntax {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A face refers to a vertex (or texture coordinate / normal) that does not exist.
    #[error("{}, line {line}: face {what} index {token} is out of range: {}", path.display(), valid_refs(*.defined))]
    FaceIndex {
        /// The file.
        path: PathBuf,
        /// 1-based line of the face.
        line: usize,
        /// `vertex`, `texture coordinate` or `normal`.
        what: &'static str,
        /// The index as written (1-based or negative relative).
        token: String,
        /// How many elements of that kind precede the face.
        defined: usize,
    },
    /// tobj rejected a file the scan accepted.
    #[error("{}{}: tobj: {source}", path.display(), line.map(|l| format!(", line {l}")).unwrap_or_default())]
    Tobj {
        /// The file.
        path: PathBuf,
        /// 1-based line, when tobj failed while parsing one.
        line: Option<usize>,
        /// tobj's error.
        source: tobj::LoadError,
    },
    /// tobj and the loader's own scan disagree (a bug: please report with the file).
    #[error("{}: internal inconsistency between tobj and the OBJ scan: {message}", path.display())]
    Internal {
        /// The file.
        path: PathBuf,
        /// What differs.
        message: String,
    },
    /// The mesh was rejected: empty, non-finite coordinate (with its line), too large.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A procedural spec could not be generated.
    #[error(transparent)]
    Procedural(#[from] ProcError),
    /// The manifest is missing, malformed or inconsistent.
    #[error("{}: {message}", path.display())]
    Manifest {
        /// The manifest file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A manifest entry failed to load.
    #[error("scene {name:?} of {}: {source}", manifest.display())]
    Entry {
        /// The entry's name.
        name: String,
        /// The manifest file.
        manifest: PathBuf,
        /// The underlying error.
        source: Box<LoadError>,
    },
    /// The argument is neither a file, nor a manifest name, nor a procedural spec.
    #[error(
        "unknown scene {arg:?}: not an existing file, not a name of the default set ({names}), \
         not a procedural spec (generators: {generators}; e.g. sphere:tris=20000)"
    )]
    UnknownScene {
        /// The argument.
        arg: String,
        /// The manifest names (or why there are none).
        names: String,
        /// The generator names.
        generators: String,
    },
}

fn valid_refs(defined: usize) -> String {
    match defined {
        0 => "none is defined before this line".into(),
        n => format!("{n} defined before this line (valid: 1..={n} or -{n}..=-1)"),
    }
}

/// Load an OBJ file; the scene is named after the file stem.
pub fn load_obj(path: impl AsRef<Path>) -> Result<Scene, LoadError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| LoadError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_obj(&bytes, path)
}

/// Parse OBJ text held in memory; `path` names the source in errors and gives the scene name (its stem).
pub fn parse_obj(bytes: &[u8], path: &Path) -> Result<Scene, LoadError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        syntax(path, line, "the file is not valid UTF-8 text")
    })?;
    let scan = scan(text, path)?;

    // Hand tobj a copy with polylines and vertex colours blanked out (same byte positions and line
    // count): polylines of 3+ points would become triangles, and tobj rejects files in which only
    // some `v` lines have colours.
    let sanitized;
    let data: &[u8] = if scan.blank.is_empty() {
        bytes
    } else {
        let mut v = bytes.to_vec();
        for r in &scan.blank {
            v[r.clone()].fill(b' ');
        }
        sanitized = v;
        &sanitized
    };
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let mut reader = LineCountingReader { data, pos: 0 };
    let (models, _materials) =
        tobj::load_obj_buf(&mut reader, &opts, |_| Err(tobj::LoadError::OpenFileFailed)).map_err(
            |source| {
                let line = match source {
                    // Raised while parsing the current line; the reader has just consumed it.
                    tobj::LoadError::PositionParseError
                    | tobj::LoadError::ScalingByZeroError
                    | tobj::LoadError::ColorParseError
                    | tobj::LoadError::NormalParseError
                    | tobj::LoadError::TexcoordParseError
                    | tobj::LoadError::FaceParseError
                    | tobj::LoadError::MaterialParseError
                    | tobj::LoadError::InvalidObjectName
                    | tobj::LoadError::UnrecognizedCharacter
                    | tobj::LoadError::ReadError => Some(reader.lines_consumed()),
                    // Raised when an object is closed: no single line to blame.
                    _ => None,
                };
                LoadError::Tobj {
                    path: path.to_path_buf(),
                    line,
                    source,
                }
            },
        )?;

    let mut positions: Vec<Vec3> = Vec::with_capacity(scan.positions.len());
    let mut indices: Vec<[u32; 3]> = Vec::with_capacity(scan.tris.len());
    for m in &models {
        let mesh = &m.mesh;
        let offset = positions.len();
        if offset + mesh.positions.len() / 3 > u32::MAX as usize {
            return Err(SceneError::TooLarge {
                source_name: path.display().to_string(),
                what: "vertices",
                count: offset + mesh.positions.len() / 3,
                limit: u32::MAX as usize,
            }
            .into());
        }
        positions.extend(
            mesh.positions
                .chunks_exact(3)
                .map(|p| Vec3::new(p[0], p[1], p[2])),
        );
        indices.extend(mesh.indices.chunks_exact(3).map(|t| {
            [
                t[0] + offset as u32,
                t[1] + offset as u32,
                t[2] + offset as u32,
            ]
        }));
    }

    // Cross-check tobj against the scan and map tobj's vertices back to their source lines.
    if indices.len() != scan.tris.len() {
        return Err(internal(
            path,
            format!(
                "tobj produced {} triangles, the scan found {}",
                indices.len(),
                scan.tris.len()
            ),
        ));
    }
    let mut vertex_lines = vec![0usize; positions.len()];
    for (k, (t, s)) in indices.iter().zip(&scan.tris).enumerate() {
        for c in 0..3 {
            let (ti, si) = (t[c] as usize, s[c] as usize);
            let (a, b) = (positions.get(ti).copied(), scan.positions[si]);
            let same =
                a.is_some_and(|a| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits));
            if !same {
                return Err(internal(
                    path,
                    format!(
                        "triangle {k} (line {}) differs between tobj and the scan",
                        scan.tri_lines[k]
                    ),
                ));
            }
            vertex_lines[ti] = scan.vertex_lines[si];
        }
    }

    let scene = Scene::with_lines(
        path.display().to_string(),
        positions,
        indices,
        Some(&vertex_lines),
        Some(&scan.tri_lines),
    )?;
    Ok(scene.with_name(scene_name(path)))
}

/// The scene name for a file: its stem (or the whole path when it has none).
pub fn scene_name(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

fn syntax(path: &Path, line: usize, message: impl Into<String>) -> LoadError {
    LoadError::Syntax {
        path: path.to_path_buf(),
        line,
        message: message.into(),
    }
}

fn internal(path: &Path, message: String) -> LoadError {
    LoadError::Internal {
        path: path.to_path_buf(),
        message,
    }
}

/// What the scan learnt about a file that passed it.
struct Scan {
    /// Every `v` line's position (after the `w` division), in file order.
    positions: Vec<Vec3>,
    /// 1-based line of each `v`.
    vertex_lines: Vec<usize>,
    /// Fan-triangulated faces as 0-based file vertex indices, in file order.
    tris: Vec<[u32; 3]>,
    /// 1-based line of each triangle's face.
    tri_lines: Vec<usize>,
    /// Byte ranges hidden from tobj (polylines, vertex colours).
    blank: Vec<std::ops::Range<usize>>,
}

/// A reference to a texture coordinate or normal whose range can only be judged at the end.
struct PendingRef {
    line: usize,
    token: String,
    defined: usize,
}

fn scan(text: &str, path: &Path) -> Result<Scan, LoadError> {
    let mut s = Scan {
        positions: Vec::new(),
        vertex_lines: Vec::new(),
        tris: Vec::new(),
        tri_lines: Vec::new(),
        blank: Vec::new(),
    };
    let (mut n_vt, mut n_vn) = (0usize, 0usize);
    let mut bad_vt: Option<PendingRef> = None;
    let mut bad_vn: Option<PendingRef> = None;
    let mut face: Vec<u32> = Vec::new();
    for (i, raw) in text.split('\n').enumerate() {
        let line_no = i + 1;
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        // A UTF-8 byte order mark is hidden from tobj too.
        let line = match line.strip_prefix('\u{feff}') {
            Some(rest) if i == 0 => {
                s.blank.push(0..3);
                rest
            }
            _ => line,
        };
        // Byte offset of a slice of `line` within the file.
        let at = |sub: &str| sub.as_ptr() as usize - text.as_ptr() as usize;
        let mut words = line.split_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        match keyword {
            "v" => {
                let vals: Vec<&str> = words.collect();
                let p = parse_vertex(&vals).map_err(|m| syntax(path, line_no, m))?;
                if vals.len() == 6 {
                    s.blank.push(at(vals[3])..at(line) + line.len());
                }
                if !p.is_finite() {
                    return Err(SceneError::NonFinite {
                        source_name: path.display().to_string(),
                        vertex: s.positions.len(),
                        line: Some(line_no),
                        x: p.x,
                        y: p.y,
                        z: p.z,
                    }
                    .into());
                }
                s.positions.push(p);
                s.vertex_lines.push(line_no);
            }
            "vt" | "vn" => {
                let need = if keyword == "vt" { 2 } else { 3 };
                let vals: Vec<&str> = words.collect();
                if vals.len() < need {
                    return Err(syntax(
                        path,
                        line_no,
                        format!(
                            "{keyword} line has {} values, expected at least {need}",
                            vals.len()
                        ),
                    ));
                }
                for v in &vals[..need] {
                    if v.parse::<f32>().is_err() {
                        return Err(syntax(
                            path,
                            line_no,
                            format!("{keyword} line: {v:?} is not a number"),
                        ));
                    }
                }
                if keyword == "vt" {
                    n_vt += 1;
                } else {
                    n_vn += 1;
                }
            }
            "f" => {
                face.clear();
                for tok in words {
                    let mut parts = tok.split('/');
                    let v = parts.next().unwrap_or("");
                    let vt = parts.next();
                    let vn = parts.next();
                    if parts.next().is_some() {
                        return Err(syntax(
                            path,
                            line_no,
                            format!("face vertex {tok:?} has more than three /-separated indices"),
                        ));
                    }
                    let defined = s.positions.len();
                    let vi = resolve_ref(v, defined).map_err(|kind| match kind {
                        RefError::Syntax => syntax(
                            path,
                            line_no,
                            format!("face vertex {tok:?}: {v:?} is not a vertex index (expected a nonzero integer)"),
                        ),
                        RefError::OutOfRange => LoadError::FaceIndex {
                            path: path.to_path_buf(),
                            line: line_no,
                            what: "vertex",
                            token: v.to_string(),
                            defined,
                        },
                    })?;
                    for (part, what, count, pending) in [
                        (vt, "texture coordinate", n_vt, &mut bad_vt),
                        (vn, "normal", n_vn, &mut bad_vn),
                    ] {
                        let Some(part) = part.filter(|p| !p.is_empty()) else {
                            continue;
                        };
                        match resolve_ref(part, count) {
                            Ok(_) => {}
                            Err(RefError::Syntax) => {
                                return Err(syntax(
                                    path,
                                    line_no,
                                    format!("face vertex {tok:?}: {part:?} is not a {what} index"),
                                ))
                            }
                            Err(RefError::OutOfRange) => {
                                if pending.is_none() {
                                    *pending = Some(PendingRef {
                                        line: line_no,
                                        token: part.to_string(),
                                        defined: count,
                                    });
                                }
                            }
                        }
                    }
                    face.push(vi);
                }
                if face.len() < 3 {
                    return Err(syntax(
                        path,
                        line_no,
                        format!("face has {} vertices, a face needs at least 3", face.len()),
                    ));
                }
                for k in 1..face.len() - 1 {
                    s.tris.push([face[0], face[k], face[k + 1]]);
                    s.tri_lines.push(line_no);
                }
            }
            "l" => s.blank.push(at(line)..at(line) + line.len()),
            _ => {}
        }
    }
    // tobj checks texture/normal indices only when the file has any; so do we.
    for (pending, what, total) in [
        (bad_vt, "texture coordinate", n_vt),
        (bad_vn, "normal", n_vn),
    ] {
        if let (Some(p), true) = (pending, total > 0) {
            return Err(LoadError::FaceIndex {
                path: path.to_path_buf(),
                line: p.line,
                what,
                token: p.token,
                defined: p.defined,
            });
        }
    }
    Ok(s)
}

/// Parse the values of a `v` line as tobj does: `x y z`, `x y z w` (divide by w) or `x y z r g b`.
fn parse_vertex(vals: &[&str]) -> Result<Vec3, String> {
    if vals.len() < 3 {
        return Err(format!("v line has {} coordinates, expected 3", vals.len()));
    }
    let mut xyz = [0f32; 3];
    for (k, v) in vals[..3].iter().enumerate() {
        xyz[k] = v.parse::<f32>().map_err(|_| {
            format!(
                "v line: {} coordinate {v:?} is not a number",
                ["x", "y", "z"][k]
            )
        })?;
    }
    match vals.len() {
        3 | 6 => {}
        4 => {
            let w: f32 = vals[3]
                .parse()
                .map_err(|_| format!("v line: w {:?} is not a number", vals[3]))?;
            if w == 0.0 {
                return Err("v line: w is zero".into());
            }
            for c in &mut xyz {
                *c /= w;
            }
        }
        n => {
            return Err(format!(
                "v line has {n} values, expected x y z, x y z w or x y z r g b"
            ))
        }
    }
    Ok(Vec3::from_array(xyz))
}

enum RefError {
    Syntax,
    OutOfRange,
}

/// Resolve an OBJ index (1-based, or negative relative to the `defined` elements so far) to 0-based.
fn resolve_ref(tok: &str, defined: usize) -> Result<u32, RefError> {
    let x: i64 = tok.parse().map_err(|_| RefError::Syntax)?;
    let i = match x {
        0 => return Err(RefError::OutOfRange),
        x if x > 0 => x - 1,
        x => defined as i64 + x,
    };
    if i < 0 || i >= defined as i64 {
        return Err(RefError::OutOfRange);
    }
    Ok(i as u32)
}

/// A `BufRead` over memory that knows how many lines have been consumed.
struct LineCountingReader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl LineCountingReader<'_> {
    /// 1-based number of the last line read (so the line being parsed when tobj gave up).
    fn lines_consumed(&self) -> usize {
        let done = &self.data[..self.pos];
        let full = done.iter().filter(|&&b| b == b'\n').count();
        full + usize::from(!done.is_empty() && !done.ends_with(b"\n"))
    }
}

impl Read for LineCountingReader<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = buf.len().min(self.data.len() - self.pos);
        buf[..n].copy_from_slice(&self.data[self.pos..self.pos + n]);
        self.pos += n;
        Ok(n)
    }
}

impl BufRead for LineCountingReader<'_> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        Ok(&self.data[self.pos..])
    }
    fn consume(&mut self, amt: usize) {
        self.pos = (self.pos + amt).min(self.data.len());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Scene, LoadError> {
        parse_obj(s.as_bytes(), Path::new("mem/t.obj"))
    }

    #[test]
    fn relative_indices_and_fans() {
        let s = parse("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 2 0\nf -5 -4 -3 -2 -1\n").unwrap();
        assert_eq!(s.num_triangles(), 3);
        assert_eq!(s.name(), "t");
    }

    #[test]
    fn w_divides_and_colours_ignored() {
        // Colours on some v lines only: tobj alone would reject this.
        let s = parse("v 2 4 6 2\nv 1 0 0 0.5 0.5 0.5\nv 0 1 0\nf 1 2 3\n").unwrap();
        assert_eq!(s.triangle(0)[0], Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(s.triangle(0)[1], Vec3::X);
    }

    #[test]
    fn byte_order_mark_is_ignored() {
        let s = parse("\u{feff}v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        assert_eq!(s.triangle(0)[0], Vec3::ZERO);
    }

    #[test]
    fn polylines_are_skipped() {
        let s = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2 3\n  l 1 2\nf 1 2 3\n").unwrap();
        assert_eq!(s.num_triangles(), 1);
    }

    #[test]
    fn groups_are_merged_with_offsets() {
        let s = parse("o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no b\nv 5 0 0\nv 6 0 0\nv 5 1 0\nf 4 5 6\ng c\nf 1 5 3\n")
            .unwrap();
        assert_eq!(s.num_triangles(), 3);
        assert_eq!(
            s.triangle(1),
            [
                Vec3::new(5.0, 0.0, 0.0),
                Vec3::new(6.0, 0.0, 0.0),
                Vec3::new(5.0, 1.0, 0.0)
            ]
        );
        assert_eq!(
            s.triangle(2),
            [Vec3::ZERO, Vec3::new(6.0, 0.0, 0.0), Vec3::Y]
        );
    }

    #[test]
    fn texture_index_out_of_range_names_line() {
        let e = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/2 3/1\n").unwrap_err();
        assert!(
            matches!(
                e,
                LoadError::FaceIndex {
                    line: 5,
                    what: "texture coordinate",
                    ..
                }
            ),
            "{e}"
        );
        // Without any vt line, tobj ignores texture indices and so do we.
        assert!(parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/2 3/3\n").is_ok());
    }

    #[test]
    fn line_counting_reader_counts() {
        let mut r = LineCountingReader {
            data: b"a\nbb\nc",
            pos: 0,
        };
        let mut s = String::new();
        r.read_line(&mut s).unwrap();
        assert_eq!(r.lines_consumed(), 1);
        r.read_line(&mut s).unwrap();
        r.read_line(&mut s).unwrap();
        assert_eq!(r.lines_consumed(), 3);
    }
}
