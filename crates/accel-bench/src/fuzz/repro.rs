//! Self-contained repro files of fuzz failures (scene and ray as hex-float bits and decimal) and
//! `accel-bench replay`, which rebuilds every tracer and says whether the failure reproduces.

use super::case::{soup_scene, Tri};
use super::judge::{self, bruteforce_spec};
use accel_core::crosscheck::{spec_kernel, spec_string, Answers, Query};
use accel_core::{AccelSpec, Hit, KernelKind, Ray, Vec3};
use anyhow::{bail, Context, Result};
use clap::Args;
use oracle::embree::{EmbreeConfig, EmbreeDevice};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

/// Version of the repro format.
pub const REPRO_VERSION: u32 = 1;

/// What a repro shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReproClass {
    /// A structure differs from brute force with the same kernel (a traversal bug).
    BitExact,
    /// Our kernel (brute force) is wrong per exact where an Embree mode is right.
    OursWrong,
}

/// An f32 as its bits in hex and as the shortest decimal that reads back to it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct F32Repr {
    /// `0x` and eight hex digits: authoritative.
    pub hex: String,
    /// Decimal (`inf`, `-0` as Rust prints them), for reading.
    pub dec: String,
}

impl F32Repr {
    /// Represent `x`.
    pub fn of(x: f32) -> F32Repr {
        F32Repr {
            hex: format!("{:#010x}", x.to_bits()),
            dec: format!("{x}"),
        }
    }

    /// The value, from the hex bits.
    pub fn value(&self) -> Result<f32> {
        let h = self
            .hex
            .strip_prefix("0x")
            .with_context(|| format!("float {:?} does not start with 0x", self.hex))?;
        let bits = u32::from_str_radix(h, 16)
            .with_context(|| format!("float {:?} is not hex bits", self.hex))?;
        Ok(f32::from_bits(bits))
    }
}

fn vec_repr(v: Vec3) -> [F32Repr; 3] {
    v.to_array().map(F32Repr::of)
}

fn vec_value(v: &[F32Repr; 3]) -> Result<Vec3> {
    Ok(Vec3::new(v[0].value()?, v[1].value()?, v[2].value()?))
}

/// A ray in a repro.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RayRepr {
    /// Origin.
    pub org: [F32Repr; 3],
    /// Direction.
    pub dir: [F32Repr; 3],
    /// Interval start.
    pub t_min: F32Repr,
    /// Interval end.
    pub t_max: F32Repr,
}

impl RayRepr {
    /// Represent `r`.
    pub fn of(r: &Ray) -> RayRepr {
        RayRepr {
            org: vec_repr(r.org),
            dir: vec_repr(r.dir),
            t_min: F32Repr::of(r.t_min),
            t_max: F32Repr::of(r.t_max),
        }
    }

    /// The ray.
    pub fn value(&self) -> Result<Ray> {
        Ok(Ray::new(
            vec_value(&self.org)?,
            vec_value(&self.dir)?,
            self.t_min.value()?,
            self.t_max.value()?,
        ))
    }
}

/// A closest hit in a repro.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HitRepr {
    /// Distance.
    pub t: F32Repr,
    /// Triangle.
    pub prim: u32,
    /// Barycentric of vertex 1.
    pub u: String,
    /// Barycentric of vertex 2.
    pub v: String,
}

/// What one tracer says about the ray.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TracerAnswer {
    /// Tracer (`bruteforce:kernel=mt`, the structure's spec, `exact`, `embree`, `embree-robust`).
    pub tracer: String,
    /// Closest hit (None: miss).
    pub closest: Option<HitRepr>,
    /// Any-hit answer.
    pub occluded: bool,
}

impl TracerAnswer {
    fn of(tracer: &str, a: &Answers) -> TracerAnswer {
        TracerAnswer {
            tracer: tracer.to_string(),
            closest: a.closest[0].map(|h: Hit| HitRepr {
                t: F32Repr::of(h.t),
                prim: h.prim,
                u: format!("{}", h.u),
                v: format!("{}", h.v),
            }),
            occluded: a.any[0],
        }
    }
}

/// A repro file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Repro {
    /// [`REPRO_VERSION`].
    pub schema_version: u32,
    /// What it shows.
    pub class: ReproClass,
    /// The failure in words.
    pub failure: String,
    /// The structure spec under test (for `ours_wrong`: brute force with the kernel).
    pub accel: String,
    /// The kernel.
    pub kernel: String,
    /// The query that failed.
    pub query: Query,
    /// For `ours_wrong`: the Embree mode that was right.
    pub embree_mode: Option<String>,
    /// Run seed (`accel-bench fuzz --seed`).
    pub seed: u64,
    /// Case number in that run.
    pub case: u64,
    /// Index of the ray in the case.
    pub ray_index: usize,
    /// How the case's scene was made.
    pub recipe: Vec<String>,
    /// Triangles of the case before shrinking.
    pub original_triangles: usize,
    /// Accepted shrinking steps.
    pub shrink_steps: usize,
    /// The scene: a soup of triangles, three vertices each.
    pub triangles: Vec<[[F32Repr; 3]; 3]>,
    /// The ray.
    pub ray: RayRepr,
    /// What every tracer said about it when the repro was written.
    pub answers: Vec<TracerAnswer>,
}

impl Repro {
    /// The scene's triangles.
    pub fn tris(&self) -> Result<Vec<Tri>> {
        self.triangles
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let v = |k: usize| vec_value(&t[k]).with_context(|| format!("triangle {i}"));
                Ok([v(0)?, v(1)?, v(2)?])
            })
            .collect()
    }

    /// Represent triangles.
    pub fn tri_reprs(tris: &[Tri]) -> Vec<[[F32Repr; 3]; 3]> {
        tris.iter().map(|t| t.map(vec_repr)).collect()
    }

    /// Load a repro file, with errors naming the file.
    pub fn load(path: &Path) -> Result<Repro> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading repro {}", path.display()))?;
        let r: Repro = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a fuzz repro file", path.display()))?;
        if r.schema_version != REPRO_VERSION {
            bail!(
                "{}: repro schema version {} (this build reads {REPRO_VERSION})",
                path.display(),
                r.schema_version
            );
        }
        if r.triangles.is_empty() {
            bail!("{}: the repro has no triangles", path.display());
        }
        Ok(r)
    }
}

/// What every tracer says about one ray over `tris`: brute force with `kernel`, the structure
/// `spec` (unless it is that brute force), exact, and both Embree modes when `device` is given.
pub fn tracer_answers(
    tris: &[Tri],
    ray: &Ray,
    spec: &AccelSpec,
    kernel: KernelKind,
    device: Option<&EmbreeDevice>,
) -> Result<Vec<TracerAnswer>> {
    let scene = Arc::new(soup_scene("repro", tris)?);
    let rays = std::slice::from_ref(ray);
    let mut out = Vec::new();
    let bf = bruteforce_spec(kernel);
    let mut specs = vec![bf.clone()];
    if *spec != bf {
        specs.push(spec.clone());
    }
    for s in &specs {
        let name = spec_string(s);
        let answers = judge::build(s, &scene)
            .map_err(|f| anyhow::anyhow!("{name}: {}", f.describe()))?
            .with_context(|| format!("{name} refuses this scene"))
            .and_then(|a| {
                judge::trace(a.as_ref(), rays)
                    .map_err(|f| anyhow::anyhow!("{name}: {}", f.describe()))
            });
        match answers {
            Ok(a) => out.push(TracerAnswer::of(&name, &a)),
            Err(e) => eprintln!("note: {e:#}"),
        }
    }
    out.push(TracerAnswer::of(
        "exact",
        &judge::exact_answers(&scene, rays),
    ));
    if let Some(d) = device {
        for (name, a) in judge::embree_answers(d, &scene, rays)? {
            out.push(TracerAnswer::of(name, &a));
        }
    }
    Ok(out)
}

/// The Embree device of the fuzzer: the default config (avx2, one thread).
pub fn embree_device() -> Result<EmbreeDevice> {
    EmbreeDevice::new(&EmbreeConfig::default())
        .context("creating the Embree device (use --no-embree to run without Embree)")
}

/// Arguments of `replay`.
#[derive(Args, Debug)]
pub struct ReplayArgs {
    /// A repro file written by `accel-bench fuzz`.
    pub file: PathBuf,
    /// Do not trace with Embree.
    #[arg(long)]
    pub no_embree: bool,
}

fn print_answers(answers: &[TracerAnswer]) {
    println!(
        "{:<44} {:>14} {:>12} {:>8} {:>12} {:>12} {:>9}",
        "tracer", "t", "t (hex)", "prim", "u", "v", "occluded"
    );
    for a in answers {
        match &a.closest {
            Some(h) => println!(
                "{:<44} {:>14} {:>12} {:>8} {:>12} {:>12} {:>9}",
                a.tracer, h.t.dec, h.t.hex, h.prim, h.u, h.v, a.occluded
            ),
            None => println!(
                "{:<44} {:>14} {:>12} {:>8} {:>12} {:>12} {:>9}",
                a.tracer, "miss", "-", "-", "-", "-", a.occluded
            ),
        }
    }
}

/// Run `replay`: exit 1 when a bit-exact repro still fails, 0 otherwise, 2 on a bad file.
pub fn main(a: ReplayArgs) -> Result<ExitCode> {
    let loaded = Repro::load(&a.file).and_then(|r| {
        let spec: AccelSpec = r
            .accel
            .parse()
            .with_context(|| format!("{}: bad accel spec", a.file.display()))?;
        let kernel = KernelKind::parse(&r.kernel).with_context(|| {
            format!(
                "{}: unknown kernel {:?} (mt|watertight)",
                a.file.display(),
                r.kernel
            )
        })?;
        if spec_kernel(&spec).ok() != Some(kernel) {
            bail!(
                "{}: spec {} does not use kernel {}",
                a.file.display(),
                r.accel,
                r.kernel
            );
        }
        Ok((r.tris()?, r.ray.value()?, spec, kernel, r))
    });
    let (tris, ray, spec, kernel, r) = match loaded {
        Ok(x) => x,
        Err(e) => {
            eprintln!("error: {e:#}");
            return Ok(ExitCode::from(2));
        }
    };
    let device = if a.no_embree {
        None
    } else {
        Some(embree_device()?)
    };
    println!(
        "{} repro: {} (seed {}, case {}, ray {})",
        match r.class {
            ReproClass::BitExact => "bit-exact",
            ReproClass::OursWrong => "ours-wrong",
        },
        r.failure,
        r.seed,
        r.case,
        r.ray_index
    );
    println!("{} triangles, ray {}", tris.len(), ray.to_hex());
    print_answers(&tracer_answers(
        &tris,
        &ray,
        &spec,
        kernel,
        device.as_ref(),
    )?);
    let (still, what) = match r.class {
        ReproClass::BitExact => (
            judge::still_fails(&tris, &ray, &spec, kernel),
            format!("{} differs from bruteforce:kernel={}", r.accel, r.kernel),
        ),
        ReproClass::OursWrong => {
            let mode = r.embree_mode.as_deref().unwrap_or("embree");
            let robust = mode == "embree-robust";
            match device.as_ref() {
                Some(d) => (
                    judge::ours_still_wrong(&tris, &ray, kernel, r.query, Some((d, robust))),
                    format!("the {} kernel is wrong per exact, {mode} right", r.kernel),
                ),
                None => (
                    judge::ours_still_wrong(&tris, &ray, kernel, r.query, None),
                    format!("the {} kernel is wrong per exact", r.kernel),
                ),
            }
        }
    };
    println!(
        "{}: {what}",
        if still {
            "REPRODUCES"
        } else {
            "does not reproduce"
        }
    );
    Ok(if still && r.class == ReproClass::BitExact {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
