//! Which Embree references `validate` and `run` trace against (`--reference`: Embree 4, Debian's
//! Embree 3, or every available one) and on which ISAs (`--isa` as a comma-separated list).

use crate::results::EmbreeInfo;
use crate::trace::Answers;
use accel_core::rays::RaySet;
use accel_core::{DynAccel, Hit, Ray, Scene};
use anyhow::{bail, Result};
use oracle::compare::{Comparison, Tolerance};
use oracle::embree::{check_isa, EmbreeConfig, EmbreeDevice, EmbreeError, EmbreeScene, Quality};
use oracle::embree3::{self, Embree3Device, Embree3Lib, Embree3Scene};
use serde::Serialize;
use std::sync::Arc;

/// The `--reference` values, as shown in help and errors.
pub const REFERENCE_VALUES: &str = "embree (Embree 4), embree3 (Debian's Embree 3), all";

/// Which Embree versions were asked for, and whether Embree 3 was asked for by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Choice {
    /// Embree 4 (`embree`).
    pub embree4: bool,
    /// Debian's Embree 3 (`embree3`).
    pub embree3: bool,
    /// `all`: an unavailable Embree 3 is skipped with a note instead of failing.
    pub optional3: bool,
}

/// Parse `--reference`: `embree`, `embree3`, `all`, or a comma-separated list of them.
pub fn parse_reference(s: &str) -> Result<Choice> {
    let mut c = Choice {
        embree4: false,
        embree3: false,
        optional3: true,
    };
    let mut named3 = false;
    for part in s.split(',').map(str::trim) {
        match part {
            "embree" | "embree4" => c.embree4 = true,
            "embree3" => {
                c.embree3 = true;
                named3 = true;
            }
            "all" => {
                c.embree4 = true;
                c.embree3 = true;
            }
            other => bail!("unknown --reference {other:?}; valid: {REFERENCE_VALUES}"),
        }
    }
    c.optional3 = !named3;
    Ok(c)
}

/// Embree 3's library when the choice wants it: `None` (after a one-line note) when it is
/// unavailable and only `all` asked for it, an error when `embree3` was named.
pub fn embree3_library(c: &Choice) -> Result<Option<Arc<Embree3Lib>>> {
    if !c.embree3 {
        return Ok(None);
    }
    match embree3::availability() {
        Ok(lib) => Ok(Some(lib)),
        Err(reason) if c.optional3 => {
            eprintln!("embree3 unavailable: {reason}");
            Ok(None)
        }
        Err(reason) => bail!("--reference embree3: Embree 3 unavailable: {reason}"),
    }
}

/// Parse `--isa` as a comma-separated list: an unknown name is an error, an ISA this CPU lacks
/// is skipped with a note; at least one must remain.
pub fn parse_isas(s: &str) -> Result<Vec<String>> {
    let mut out: Vec<String> = Vec::new();
    for isa in s.split(',').map(str::trim).filter(|x| !x.is_empty()) {
        match check_isa(isa) {
            Ok(()) => {
                if !out.iter().any(|x| x == isa) {
                    out.push(isa.to_string());
                }
            }
            Err(EmbreeError::BadConfig { reason, .. }) if reason.contains("CPU") => {
                eprintln!("note: skipping ISA {isa}: this CPU does not support it");
            }
            Err(e) => bail!("--isa {s:?}: {e}"),
        }
    }
    if out.is_empty() {
        bail!("--isa {s:?}: none of these ISAs runs on this CPU");
    }
    Ok(out)
}

/// A built Embree scene of either version.
pub enum AnyEmbree {
    /// Embree 4.
    V4(EmbreeScene),
    /// Debian's Embree 3.
    V3(Embree3Scene),
}

impl AnyEmbree {
    /// The scene as a tracer.
    pub fn as_dyn(&self) -> &dyn DynAccel {
        match self {
            AnyEmbree::V4(s) => s,
            AnyEmbree::V3(s) => s,
        }
    }

    /// Closest hits with `rtcIntersect4/8/16`.
    pub fn intersect_packets(
        &self,
        rays: &[Ray],
        width: usize,
        out: &mut [Option<Hit>],
    ) -> Result<(), EmbreeError> {
        match self {
            AnyEmbree::V4(s) => s.intersect_packets(rays, width, out),
            AnyEmbree::V3(s) => s.intersect_packets(rays, width, out),
        }
    }

    /// Any-hit results with `rtcOccluded4/8/16`.
    pub fn occluded_packets(
        &self,
        rays: &[Ray],
        width: usize,
        out: &mut [bool],
    ) -> Result<(), EmbreeError> {
        match self {
            AnyEmbree::V4(s) => s.occluded_packets(rays, width, out),
            AnyEmbree::V3(s) => s.occluded_packets(rays, width, out),
        }
    }
}

/// A device of either version.
#[derive(Clone)]
pub enum AnyDevice {
    /// Embree 4.
    V4(Arc<EmbreeDevice>),
    /// Debian's Embree 3.
    V3(Arc<Embree3Device>),
}

impl AnyDevice {
    /// A device of the same version, ISA and quality with `threads` worker threads.
    pub fn with_threads(&self, threads: u32) -> Result<AnyDevice> {
        Ok(match self {
            AnyDevice::V4(d) => AnyDevice::V4(Arc::new(EmbreeDevice::new(&EmbreeConfig {
                threads,
                ..d.config().clone()
            })?)),
            AnyDevice::V3(d) => AnyDevice::V3(Arc::new(Embree3Device::new(&EmbreeConfig {
                threads,
                ..d.config().clone()
            })?)),
        })
    }

    /// Build a fast or robust scene at `quality`.
    pub fn build(&self, scene: &Scene, quality: Quality, robust: bool) -> Result<AnyEmbree> {
        Ok(match self {
            AnyDevice::V4(d) => AnyEmbree::V4(EmbreeScene::build(d, scene, quality, robust)?),
            AnyDevice::V3(d) => AnyEmbree::V3(Embree3Scene::build(d, scene, quality, robust)?),
        })
    }

    /// Version, ISA, threads and `quality` for results files.
    pub fn info(&self, quality: &str) -> EmbreeInfo {
        let (version, isa, threads) = match self {
            AnyDevice::V4(d) => (d.version_string(), d.isa().to_string(), d.threads()),
            AnyDevice::V3(d) => (d.version_string(), d.isa().to_string(), d.threads()),
        };
        EmbreeInfo {
            version,
            isa,
            threads,
            quality: quality.to_string(),
        }
    }

    /// Threads of the device.
    pub fn threads(&self) -> u32 {
        match self {
            AnyDevice::V4(d) => d.threads(),
            AnyDevice::V3(d) => d.threads(),
        }
    }

    /// `embree` or `embree3`: the mode name prefix of this version.
    pub fn family(&self) -> &'static str {
        match self {
            AnyDevice::V4(_) => "embree",
            AnyDevice::V3(_) => "embree3",
        }
    }
}

/// One-thread devices for every chosen version and ISA, in the order Embree 4 then Embree 3, ISA
/// by ISA.
pub fn devices(
    c: &Choice,
    lib3: Option<&Arc<Embree3Lib>>,
    isas: &[String],
    quality: Quality,
) -> Result<Vec<AnyDevice>> {
    let mut out = Vec::new();
    for isa in isas {
        let cfg = EmbreeConfig {
            isa: isa.clone(),
            threads: 1,
            quality,
            robust: false,
        };
        if c.embree4 {
            out.push(AnyDevice::V4(Arc::new(EmbreeDevice::new(&cfg)?)));
        }
        if let Some(lib) = lib3 {
            out.push(AnyDevice::V3(Arc::new(Embree3Device::with_library(
                lib.clone(),
                &cfg,
            )?)));
        }
    }
    Ok(out)
}

/// The name of a reference: `embree`, `embree-robust`, `embree3`, `embree3-robust`, with
/// `@isa` appended when several ISAs are compared.
pub fn reference_name(family: &str, robust: bool, isa: &str, several_isas: bool) -> String {
    let mut n = family.to_string();
    if robust {
        n.push_str("-robust");
    }
    if several_isas {
        n.push('@');
        n.push_str(isa);
    }
    n
}

/// How often two tracers' answers to the same rays differ: two ISAs of one Embree mode, or
/// Embree 4 and Embree 3 in the same mode on one ISA.
#[derive(Serialize, Clone, Debug)]
pub struct AnswerPair {
    /// Mode of the first (`embree`, `embree-robust`, `embree3`, `embree3-robust`).
    pub a_mode: String,
    /// ISA of the first.
    pub a_isa: String,
    /// Mode of the second (the comparison's reference).
    pub b_mode: String,
    /// ISA of the second.
    pub b_isa: String,
    /// Rays compared.
    pub rays: u64,
    /// Rays whose answers differ bit for bit: hit vs miss, or (closest-hit) other `t` bits or
    /// another primitive.
    pub bitwise_differ: u64,
    /// Rays whose answers differ beyond the tolerance (neither agree nor tie).
    pub beyond_tolerance: u64,
    /// The full per-ray comparison of the first against the second.
    pub comparison: Comparison,
}

/// Compare `(mode, isa, answers)` of one tracer against another's.
pub fn pair(
    a: (&str, &str, &Answers),
    b: (&str, &str, &Answers),
    scene: &Scene,
    rays: &RaySet,
    tol: &Tolerance,
) -> AnswerPair {
    let c = crate::trace::compare(&format!("{}@{}", b.0, b.1), scene, rays, a.2, b.2, tol);
    AnswerPair {
        a_mode: a.0.to_string(),
        a_isa: a.1.to_string(),
        b_mode: b.0.to_string(),
        b_isa: b.1.to_string(),
        rays: c.verdicts.total(),
        bitwise_differ: bitwise_differences(a.2, b.2),
        beyond_tolerance: c.verdicts.total() - c.verdicts.agree - c.verdicts.tie,
        comparison: c,
    }
}

/// Rays whose answers differ bit for bit (hit/miss, `t` bits, primitive).
pub fn bitwise_differences(a: &Answers, b: &Answers) -> u64 {
    let n = match (a, b) {
        (Answers::Any(x), Answers::Any(y)) => x.iter().zip(y).filter(|(p, q)| p != q).count(),
        (Answers::Closest(x), Answers::Closest(y)) => x
            .iter()
            .zip(y)
            .filter(|(p, q)| match (p, q) {
                (None, None) => false,
                (Some(p), Some(q)) => p.t.to_bits() != q.t.to_bits() || p.prim != q.prim,
                _ => true,
            })
            .count(),
        _ => unreachable!("both answer sets come from the same ray set"),
    };
    n as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_choices() {
        let c = parse_reference("embree").unwrap();
        assert!(c.embree4 && !c.embree3);
        let c = parse_reference("embree3").unwrap();
        assert!(!c.embree4 && c.embree3 && !c.optional3);
        let c = parse_reference("all").unwrap();
        assert!(c.embree4 && c.embree3 && c.optional3);
        let c = parse_reference("embree, embree3").unwrap();
        assert!(c.embree4 && c.embree3 && !c.optional3);
        let e = parse_reference("ospray").unwrap_err().to_string();
        assert!(e.contains("ospray") && e.contains("embree3"), "{e}");
    }

    #[test]
    fn isa_lists() {
        assert!(parse_isas("sse4.2,avx3").is_err());
        if check_isa("avx2").is_ok() && check_isa("sse4.2").is_ok() {
            assert_eq!(
                parse_isas("sse4.2, avx2,sse4.2").unwrap(),
                ["sse4.2", "avx2"]
            );
        }
        assert!(parse_isas("").is_err());
    }

    #[test]
    fn names() {
        assert_eq!(reference_name("embree", false, "avx2", false), "embree");
        assert_eq!(
            reference_name("embree3", true, "avx2", false),
            "embree3-robust"
        );
        assert_eq!(
            reference_name("embree3", true, "avx512", true),
            "embree3-robust@avx512"
        );
    }

    #[test]
    fn bitwise_counts() {
        let h = |t: f32, prim| {
            Some(Hit {
                t,
                prim,
                u: 0.0,
                v: 0.0,
            })
        };
        let a = Answers::Closest(vec![h(1.0, 0), h(1.0, 0), None, h(2.0, 3), None]);
        let b = Answers::Closest(vec![
            h(1.0, 0),
            h(0.99999994, 0),
            h(1.0, 1),
            h(2.0, 4),
            None,
        ]);
        assert_eq!(bitwise_differences(&a, &b), 3);
        let a = Answers::Any(vec![true, false, true]);
        let b = Answers::Any(vec![true, true, true]);
        assert_eq!(bitwise_differences(&a, &b), 1);
    }
}
