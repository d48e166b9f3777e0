//! What a run measures: the suites (`default`, `ci`, `full`), the command-line overrides on top of
//! them, the budgets, and the matrix of units the plan expands into.
//!
//! A [`Plan`] is written whole into the results file's `config`; `--resume` and `merge` accept
//! only files with the same plan, so a unit index means the same work in every shard.

use super::schema::Unit;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The suites `run --suite` knows.
pub const SUITES: &[&str] = &["default", "ci", "full"];

/// One scene of the plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneEntry {
    /// Scene argument: manifest name, procedural spec or OBJ path.
    pub arg: String,
    /// Ray kinds traced on it.
    pub rays: Vec<String>,
    /// The scaling series it belongs to (`sphere`, `stadium`), if any.
    pub series: Option<String>,
    /// Whether per-pixel heatmaps and a shaded image are drawn for it.
    pub heatmap: bool,
}

/// Limits on one structure's build: a structure above any of them on a scene is recorded as
/// skipped with the figure, and the run goes on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Budget {
    /// Build seconds (single thread), measured.
    pub build_s: f64,
    /// Bytes of the built structure (`stats().bytes`).
    pub bytes: u64,
    /// Triangles of the scene (checked before building), if limited.
    pub tris: Option<usize>,
}

/// The default budget: 120 s of build, 4 GiB of structure, any scene size.
pub fn default_budget() -> Budget {
    Budget {
        build_s: 120.0,
        bytes: 4 << 30,
        tris: None,
    }
}

/// Budgets: a default and overrides per structure name.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Budgets {
    /// For every structure without an override.
    pub default: Budget,
    /// Per structure name (every spec of that structure).
    pub structures: BTreeMap<String, Budget>,
}

impl Budgets {
    /// The built-in budgets: [`default_budget`], and brute force limited to 20 000 triangles (above
    /// that it only measures N).
    pub fn builtin() -> Budgets {
        let mut structures = BTreeMap::new();
        structures.insert(
            "bruteforce".to_string(),
            Budget {
                tris: Some(20_000),
                ..default_budget()
            },
        );
        Budgets {
            default: default_budget(),
            structures,
        }
    }

    /// The budget of structure `name`.
    pub fn of(&self, name: &str) -> &Budget {
        self.structures.get(name).unwrap_or(&self.default)
    }

    /// Apply one `--budget NAME:key=value,...` (`NAME` a structure name or `*` for the default;
    /// keys `build_s`, `bytes` (a number, optionally with K, M, G suffix: powers of 1024) and
    /// `tris` (a number or `none`)).
    pub fn apply(&mut self, arg: &str) -> Result<()> {
        let (name, pairs) = arg
            .split_once(':')
            .with_context(|| format!("--budget {arg:?}: expected NAME:key=value[,...]"))?;
        let name = name.trim();
        if name != "*" {
            crate::specs::find(name).with_context(|| format!("--budget {arg:?}"))?;
        }
        let mut b = if name == "*" {
            self.default.clone()
        } else {
            self.of(name).clone()
        };
        for pair in pairs.split(',').filter(|p| !p.trim().is_empty()) {
            let (k, v) = pair
                .split_once('=')
                .with_context(|| format!("--budget {arg:?}: {pair:?} is not key=value"))?;
            let (k, v) = (k.trim(), v.trim());
            match k {
                "build_s" => {
                    let s: f64 = v.parse().ok().filter(|s: &f64| *s > 0.0 && s.is_finite()).with_context(
                        || format!("--budget {arg:?}: build_s={v:?} is not a positive number of seconds"),
                    )?;
                    b.build_s = s;
                }
                "bytes" => b.bytes = parse_bytes(v).with_context(|| format!("--budget {arg:?}"))?,
                "tris" => {
                    b.tris = if v == "none" {
                        None
                    } else {
                        Some(v.parse().with_context(|| {
                            format!(
                                "--budget {arg:?}: tris={v:?} is not a triangle count or `none`"
                            )
                        })?)
                    }
                }
                other => {
                    bail!("--budget {arg:?}: unknown key {other:?}; keys: build_s, bytes, tris")
                }
            }
        }
        if name == "*" {
            self.default = b;
        } else {
            self.structures.insert(name.to_string(), b);
        }
        Ok(())
    }
}

/// `4096`, `64K`, `512M`, `4G` (powers of 1024).
fn parse_bytes(v: &str) -> Result<u64> {
    let (num, mul) = match v.char_indices().last() {
        Some((i, 'K' | 'k')) => (&v[..i], 1u64 << 10),
        Some((i, 'M' | 'm')) => (&v[..i], 1 << 20),
        Some((i, 'G' | 'g')) => (&v[..i], 1 << 30),
        _ => (v, 1),
    };
    let n: u64 = num
        .trim()
        .parse()
        .ok()
        .filter(|&n| n > 0)
        .with_context(|| format!("bytes={v:?} is not a positive byte count (e.g. 4G, 512M)"))?;
    n.checked_mul(mul)
        .with_context(|| format!("bytes={v:?} overflows"))
}

/// Everything that fixes a run's records.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The suite it started from.
    pub suite: String,
    /// Scenes in run order.
    pub scenes: Vec<SceneEntry>,
    /// Structure specs.
    pub accels: Vec<String>,
    /// Embree modes recorded as rows of their own: `embree`, `embree-robust`,
    /// `embree:quality=low|medium|high`.
    pub embree_modes: Vec<String>,
    /// Rays per ray set (one set of records per count).
    pub counts: Vec<usize>,
    /// Seed of every ray set.
    pub seed: u64,
    /// Timed repeats after one warm-up.
    pub repeats: u32,
    /// Whether the exact reference judges every ray set.
    pub exact: bool,
    /// Side of the square heatmap image (0: none).
    pub heatmap_size: usize,
    /// Compare every structure bit for bit with brute force of its kernel on scenes up to this
    /// many triangles (brute force's answers cost rays × triangles).
    pub bitexact_max_tris: usize,
    /// Build budgets.
    pub budgets: Budgets,
    /// `--trace-budget` seconds, if any.
    pub trace_budget: Option<f64>,
    /// Relative t tolerance of the comparisons.
    pub tol_rel: f32,
    /// Embree ISA.
    pub isa: String,
    /// Embree build quality of the denominator (`embree`) and of `embree-robust`.
    pub quality: String,
    /// `--threads` when given (all-threads timing uses that many; default every core).
    pub threads: Option<usize>,
}

/// The four ray kinds of the default and ci suites.
fn all_kinds() -> Vec<String> {
    ["primary", "shadow", "diffuse", "random"]
        .map(String::from)
        .to_vec()
}

/// Every structure of accel-core with its defaults, plus brute force and the kd-tree with the
/// Möller–Trumbore kernel, so the error figures against exact compare the two kernels, and the
/// kd-tree's plain float traversal (`exact=false`), so the run-time-against-error plot shows the
/// price of exactness. The peers are added per suite ([`DEFAULT_PEERS`], [`CI_PEERS`]).
pub fn default_accels() -> Vec<String> {
    let mut v: Vec<String> = accel_core::registry::structures()
        .iter()
        .map(|s| s.name.to_string())
        .collect();
    v.extend([
        "bruteforce:kernel=mt".to_string(),
        "kdtree:kernel=mt".into(),
        "kdtree:exact=false".into(),
    ]);
    v
}

/// The peers (third-party crates, compared by tolerance) of the `default` and `full` suites.
pub const DEFAULT_PEERS: &[&str] = &["obvhs", "bvh", "tinybvh", "tinybvh:layout=bvh"];

/// The one peer of the `ci` suite: pure Rust (valgrind runs the ci suite's instruction counts,
/// and tinybvh's C++ is compiled with `-march=native`), and cheap to build.
pub const CI_PEERS: &[&str] = &["obvhs"];

/// Embree's rows: fast at the configured quality (`embree`, the denominator), robust, and fast
/// at the two other qualities.
pub fn default_embree_modes(quality: &str) -> Vec<String> {
    let mut v = vec!["embree".to_string(), "embree-robust".into()];
    for q in ["low", "medium", "high"] {
        if q != quality {
            v.push(format!("embree:quality={q}"));
        }
    }
    v
}

/// Parse an Embree mode into (quality, robust), with `quality` the configured one; `embree3` and
/// `embree3-robust` are Debian's Embree 3 (see [`is_embree3`]).
pub fn embree_mode(mode: &str, quality: &str) -> Result<(String, bool)> {
    match mode {
        "embree" | "embree3" => Ok((quality.to_string(), false)),
        "embree-robust" | "embree3-robust" => Ok((quality.to_string(), true)),
        m => match m.strip_prefix("embree:quality=") {
            Some(q @ ("low" | "medium" | "high")) => Ok((q.to_string(), false)),
            _ => bail!(
                "unknown Embree mode {m:?}; modes: embree, embree-robust, \
                 embree:quality=low|medium|high, embree3, embree3-robust"
            ),
        },
    }
}

/// Whether an Embree mode is one of Debian's Embree 3 (`embree3`, `embree3-robust`).
pub fn is_embree3(mode: &str) -> bool {
    mode == "embree3" || mode == "embree3-robust"
}

/// The scaling series: tessellated spheres and a teapot in a stadium at 1024·4^k triangles up to
/// `max_tris`, primary and diffuse rays.
pub fn scaling_scenes(max_tris: usize) -> Vec<SceneEntry> {
    let mut v = Vec::new();
    for (series, spec) in [
        ("sphere", "sphere:tris={}"),
        ("stadium", "stadium:ratio=1000,tris={},seed=1"),
    ] {
        let mut n = 1024usize;
        while n <= max_tris {
            v.push(SceneEntry {
                arg: spec.replace("{}", &n.to_string()),
                rays: vec!["primary".into(), "diffuse".into()],
                series: Some(series.to_string()),
                heatmap: false,
            });
            n *= 4;
        }
    }
    v
}

/// The OBJ files of a folder, sorted by name.
pub fn folder_scenes(dir: &Path) -> Result<Vec<String>> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .with_context(|| format!("--scene-dir {}: cannot read the folder", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("obj")))
        .map(|p| p.display().to_string())
        .collect();
    v.sort();
    if v.is_empty() {
        bail!("--scene-dir {}: no .obj files in it", dir.display());
    }
    Ok(v)
}

/// `full`'s triangle budget for `ray5d` (the scaling series' 262 144-triangle scenes finish).
const FULL_RAY5D_MAX_TRIS: usize = 300_000;

/// Scenes of the default suite that get heatmaps (when present).
const DEFAULT_HEATMAPS: &[&str] = &["bunny_lowres", "rooms_4x4"];
/// The ci suite's scenes: small, shipped or procedural, one 2-D.
const CI_SCENES: &[&str] = &["cornell_box", "bunny_lowres", "rooms_4x4", "segments_2d"];
/// Scenes of the ci suite that get heatmaps.
const CI_HEATMAPS: &[&str] = &["cornell_box", "bunny_lowres"];

/// A suite's plan before overrides. `manifest_dir` is the default scene folder; `scene_dir` the
/// folder `full` adds (`None`: `../shared/scenes` when it exists).
pub fn suite(
    name: &str,
    manifest_dir: &Path,
    scene_dir: Option<&Path>,
    scaling_max: usize,
    quality: &str,
) -> Result<Plan> {
    let entry = |arg: &str, heat: &[&str]| SceneEntry {
        arg: arg.to_string(),
        rays: all_kinds(),
        series: None,
        heatmap: heat.contains(&arg),
    };
    let defaults = || -> Result<Vec<SceneEntry>> {
        Ok(accel_core::catalog::list_default(manifest_dir)?
            .into_iter()
            .map(|e| entry(&e.name, DEFAULT_HEATMAPS))
            .collect())
    };
    let mut plan = Plan {
        suite: name.to_string(),
        scenes: Vec::new(),
        accels: default_accels(),
        embree_modes: default_embree_modes(quality),
        counts: vec![4096],
        seed: 1,
        repeats: 3,
        exact: true,
        heatmap_size: 96,
        bitexact_max_tris: 40_000,
        budgets: Budgets::builtin(),
        trace_budget: None,
        tol_rel: 1e-4,
        isa: String::new(),
        quality: quality.to_string(),
        threads: None,
    };
    match name {
        "default" => {
            plan.scenes = defaults()?;
            plan.accels
                .extend(DEFAULT_PEERS.iter().map(|s| s.to_string()));
        }
        "ci" => {
            plan.accels.extend(CI_PEERS.iter().map(|s| s.to_string()));
            plan.scenes = CI_SCENES.iter().map(|s| entry(s, CI_HEATMAPS)).collect();
            plan.counts = vec![1024];
            plan.repeats = 5;
            plan.heatmap_size = 48;
        }
        "full" => {
            plan.scenes = defaults()?;
            plan.accels
                .extend(DEFAULT_PEERS.iter().map(|s| s.to_string()));
            let dir = match scene_dir {
                Some(d) => Some(d.to_path_buf()),
                None => {
                    let d = Path::new("../shared/scenes");
                    d.is_dir().then(|| d.to_path_buf())
                }
            };
            if let Some(d) = dir {
                let files = folder_scenes(&d)?;
                plan.scenes.extend(files.iter().map(|f| entry(f, &[])));
            }
            plan.scenes.extend(scaling_scenes(scaling_max));
            // The lazily built 5-D tree's first pass over a million-triangle scene splits roots
            // of a million candidates and ran > 25 min here on the 1M stadium: no build budget
            // bounds work done inside tracing, so `full` keeps it to scenes it finishes.
            plan.budgets
                .apply(&format!("ray5d:tris={FULL_RAY5D_MAX_TRIS}"))?;
        }
        other => bail!("unknown suite {other:?}; suites: {}", SUITES.join(", ")),
    }
    Ok(plan)
}

impl Plan {
    /// The matrix: per scene, the Embree modes, then the structure specs.
    pub fn units(&self) -> Vec<Unit> {
        let mut v = Vec::new();
        for (si, s) in self.scenes.iter().enumerate() {
            for (member, embree) in self
                .embree_modes
                .iter()
                .map(|m| (m, true))
                .chain(self.accels.iter().map(|a| (a, false)))
            {
                v.push(Unit {
                    index: v.len(),
                    scene_index: si,
                    scene: s.arg.clone(),
                    member: member.clone(),
                    embree,
                });
            }
        }
        v
    }

    /// Check every name in the plan before anything is built.
    pub fn check(&self) -> Result<()> {
        if self.scenes.is_empty() {
            bail!("the plan has no scenes");
        }
        if self.counts.is_empty() {
            bail!("the plan has no ray counts");
        }
        for s in &self.accels {
            let spec: accel_core::AccelSpec = s.parse()?;
            crate::specs::find(&spec.name)?;
        }
        for m in &self.embree_modes {
            embree_mode(m, &self.quality)?;
        }
        if !self.embree_modes.iter().any(|m| m == "embree") {
            bail!("the Embree modes must include `embree` (the denominator of every time ratio)");
        }
        for s in &self.scenes {
            for k in &s.rays {
                k.parse::<accel_core::rays::RayKind>()?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir() -> std::path::PathBuf {
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../bench-scenes")
    }

    #[test]
    fn suites_expand_and_check() {
        for s in SUITES {
            let p = suite(s, &dir(), None, 1 << 12, "high").unwrap();
            p.check().unwrap();
            let units = p.units();
            assert_eq!(
                units.len(),
                p.scenes.len() * (p.accels.len() + p.embree_modes.len())
            );
            assert!(units.iter().enumerate().all(|(i, u)| u.index == i));
        }
        let ci = suite("ci", &dir(), None, 0, "high").unwrap();
        assert_eq!(ci.counts, [1024]);
        assert!(ci.scenes.iter().any(|s| s.heatmap));
        let full = suite("full", &dir(), Some(&dir()), 1 << 12, "high").unwrap();
        let series: Vec<&str> = full
            .scenes
            .iter()
            .filter_map(|s| s.series.as_deref())
            .collect();
        assert_eq!(
            series,
            ["sphere", "sphere", "stadium", "stadium"],
            "1024 and 4096 each"
        );
        assert!(full.scenes.iter().any(|s| s.arg.ends_with("balloon.obj")));
        assert_eq!(full.budgets.of("ray5d").tris, Some(FULL_RAY5D_MAX_TRIS));
        assert_eq!(
            ci.budgets.of("ray5d").tris,
            None,
            "the ci plan (and its baseline) keep none"
        );
        assert!(suite("nightly", &dir(), None, 0, "high").is_err());
    }

    #[test]
    fn embree_modes_name_quality_and_robustness() {
        assert_eq!(
            default_embree_modes("high"),
            [
                "embree",
                "embree-robust",
                "embree:quality=low",
                "embree:quality=medium"
            ]
        );
        assert_eq!(embree_mode("embree", "low").unwrap(), ("low".into(), false));
        assert_eq!(
            embree_mode("embree-robust", "high").unwrap(),
            ("high".into(), true)
        );
        assert_eq!(
            embree_mode("embree:quality=medium", "high").unwrap(),
            ("medium".into(), false)
        );
        assert!(embree_mode("embree:quality=ultra", "high").is_err());
        assert_eq!(
            embree_mode("embree3", "high").unwrap(),
            ("high".into(), false)
        );
        assert_eq!(
            embree_mode("embree3-robust", "low").unwrap(),
            ("low".into(), true)
        );
        assert!(is_embree3("embree3-robust") && !is_embree3("embree-robust"));
    }

    #[test]
    fn budgets_parse_and_override() {
        let mut b = Budgets::builtin();
        assert_eq!(b.of("bruteforce").tris, Some(20_000));
        assert_eq!(b.of("kdtree").tris, None);
        b.apply("bruteforce:tris=500").unwrap();
        b.apply("kdtree:build_s=2.5,bytes=64M").unwrap();
        b.apply("*:bytes=1G").unwrap();
        assert_eq!(b.of("bruteforce").tris, Some(500));
        assert_eq!(b.of("kdtree").build_s, 2.5);
        assert_eq!(b.of("kdtree").bytes, 64 << 20);
        assert_eq!(b.of("grid").bytes, 1 << 30);
        b.apply("bruteforce:tris=none").unwrap();
        assert_eq!(b.of("bruteforce").tris, None);
        for bad in [
            "kdtree",
            "nosuch:tris=1",
            "kdtree:tris=-1",
            "kdtree:build_s=0",
            "kdtree:bytes=lots",
            "kdtree:speed=1",
            "kdtree:bytes=99999999999G",
        ] {
            let e = b.apply(bad).unwrap_err();
            assert!(format!("{e:#}").contains("--budget"), "{bad}: {e:#}");
        }
    }
}
