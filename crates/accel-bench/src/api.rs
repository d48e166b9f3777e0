//! The harness as a library, for a crate that brings its own structure.
//!
//! ```no_run
//! use accel_bench::api;
//! # fn demo(my: &dyn accel_core::DynAccel) -> anyhow::Result<()> {
//! let scene = api::scene("sphere:tris=2000")?;
//! let rays = api::rays(&scene, "diffuse", 4096, 1)?;
//! let report = api::validate(my, "mine", &scene, &rays, &api::CheckOptions::default())?;
//! report.print(&scene, &rays.rays);
//! assert!(report.worst_agree_or_tie() > 0.999);
//! # Ok(()) }
//! ```
//!
//! - [`validate`]: any built [`DynAccel`] (every [`Accel`](accel_core::Accel) is one) against
//!   Embree fast and robust, optionally brute force and the exact reference: the verdict table,
//!   ULP figures and the results document of `accel-bench validate --json`.
//! - [`register`]: add a structure (a [`StructureInfo`] with its builder) to the harness's
//!   registry; `fuzz`, `run` and `stress` then resolve its name like the built-in ones.
//! - [`fuzz`]: random scenes and rays through `accel-bench fuzz` (structures with a `kernel=` key are
//!   checked bit for bit against brute force with that kernel), returning its summary; [`replay`]
//!   replays one of its repro files (the CLI's `replay` knows only the built-in structures).
//! - [`run`]: `accel-bench run` with its command-line arguments, returning the results file's
//!   records (`run::schema`), the document `report` and the gate read.

use crate::fuzz::FuzzArgs;
use crate::validate::{load_scene, ray_generator};
use accel_core::rays::{RayConfig, RayKind};
use accel_core::{DynAccel, Scene};
use anyhow::{Context, Result};
use clap::Parser;
use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;

pub use crate::specs::register;
pub use crate::validate::{CheckOptions, ValidateReport};
pub use accel_core::registry::{Registry, StructureInfo};

/// A ray set with the name of the structure that generated its secondary rays' origins.
pub struct Rays {
    /// The rays.
    pub rays: accel_core::rays::RaySet,
    /// The generator (`kdtree`, or `bruteforce` where the kd-tree does not build).
    pub generator: String,
}

/// A scene by manifest name (the shipped `bench-scenes/`), procedural spec (e.g.
/// `sphere:tris=5000`) or OBJ path, as `--scene` takes it.
pub fn scene(arg: &str) -> Result<Arc<Scene>> {
    Ok(load_scene(&accel_core::catalog::default_scene_dir(), arg)?.0)
}

/// Generate `count` rays of `kind` (`primary`, `shadow`, `diffuse`, `random`) over `scene` with
/// `seed`, as `validate` does.
pub fn rays(scene: &Arc<Scene>, kind: &str, count: usize, seed: u64) -> Result<Rays> {
    let kind: RayKind = kind.parse()?;
    let (generator, gen) = ray_generator(scene)?;
    let rays = accel_core::rays::generate_with(
        kind,
        scene,
        count,
        seed,
        gen.as_ref(),
        &RayConfig::default(),
    )?;
    Ok(Rays { rays, generator })
}

/// Validate a built structure (named `label` in the tables and records) on `rays` over `scene`.
/// A panic while tracing is caught and recorded in [`ValidateReport::failure`].
pub fn validate(
    accel: &dyn DynAccel,
    label: &str,
    scene: &Arc<Scene>,
    rays: &Rays,
    opts: &CheckOptions,
) -> Result<ValidateReport> {
    crate::validate::check(accel, label, scene, &rays.rays, &rays.generator, opts)
}

/// Build a spec of the harness's registry over `scene`, catching a panic of the builder (its
/// message is the error).
pub fn build(spec: &str, scene: &Arc<Scene>) -> Result<Box<dyn DynAccel>> {
    let spec: accel_core::AccelSpec = spec.parse()?;
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        crate::specs::build(&spec, scene.clone())
    })) {
        Ok(r) => Ok(r?),
        Err(p) => anyhow::bail!(
            "{spec}: panicked while building: {}",
            crate::validate::panic_message(&*p)
        ),
    }
}

/// The outcome of [`fuzz`].
pub struct FuzzOutcome {
    /// The exit code `accel-bench fuzz` would return (0 clean, 1 mismatch, 2 set-up error).
    pub code: ExitCode,
    /// The summary document (`OUT/summary-sSEED.json`), when the run got that far.
    pub summary: Option<serde_json::Value>,
}

#[derive(Parser)]
#[command(name = "fuzz")]
struct FuzzCli {
    #[command(flatten)]
    args: FuzzArgs,
}

/// `accel-bench fuzz` with its arguments (e.g. `["--accel", "mine", "--cases", "20", "--seed",
/// "7", "--out", DIR]`; a seed is required so the summary can be found).
pub fn fuzz(args: &[&str]) -> Result<FuzzOutcome> {
    let cli = FuzzCli::try_parse_from(std::iter::once("fuzz").chain(args.iter().copied()))?;
    let seed = cli.args.seed.context("api::fuzz needs --seed")?;
    let out = cli.args.out.clone();
    let code = crate::fuzz::main(cli.args)?;
    let path = out.join(format!("summary-s{seed}.json"));
    let summary = match std::fs::read_to_string(&path) {
        Ok(t) => Some(serde_json::from_str(&t)?),
        Err(_) => None,
    };
    Ok(FuzzOutcome { code, summary })
}

#[derive(Parser)]
#[command(name = "replay")]
struct ReplayCli {
    #[command(flatten)]
    args: crate::fuzz::repro::ReplayArgs,
}

/// `accel-bench replay` with its arguments (e.g. `["--no-embree", FILE]`): replays a repro file
/// of [`fuzz`], resolving its structure through the harness's registry (so a [`register`]ed one
/// too), prints the answers and returns the exit code (1 for a bit-exact repro that still
/// reproduces, else 0).
pub fn replay(args: &[&str]) -> Result<ExitCode> {
    let cli = ReplayCli::try_parse_from(std::iter::once("replay").chain(args.iter().copied()))?;
    crate::fuzz::repro::main(cli.args)
}

#[derive(Parser)]
#[command(name = "run")]
struct RunCli {
    #[command(flatten)]
    args: crate::run::RunArgs,
}

/// `accel-bench run` with its arguments (an `--out FILE` among them), returning its exit code and
/// the results file it wrote.
pub fn run(args: &[&str], out: &Path) -> Result<(ExitCode, crate::run::schema::RunFile)> {
    let out_s = out.to_string_lossy().to_string();
    let all: Vec<&str> = std::iter::once("run")
        .chain(args.iter().copied())
        .chain(["--out", out_s.as_str()])
        .collect();
    let cli = RunCli::try_parse_from(all)?;
    let code = crate::run::main(&accel_core::catalog::default_scene_dir(), cli.args)?;
    let file = crate::run::read_run_file(out)?;
    Ok((code, file))
}
