//! Parameters of the uniform grid (`grid:`) and their parsing; the value checks shared with the
//! recursive grid (`rgrid:`).

use crate::accel::DEFAULT_MEM_LIMIT_MIB;
use crate::kernel::KernelKind;
use crate::spec::{parse_bool, parse_kernel, parse_mem_limit, parse_value, ParamSet};
use serde::{Deserialize, Serialize};

/// Largest resolution accepted on one axis (`res=`, or computed from a density).
pub const MAX_RES_AXIS: u32 = 1 << 16;

/// Default density λ of the uniform grid: cells ≈ λ·N (measured on bunny, sponza, conference
/// with diffuse rays; see docs/grids.md).
pub const DEFAULT_DENSITY: f64 = 2.0;

/// Parameters of [`super::Grid`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridParams {
    /// Density λ: about λ·N cells, shaped to the scene box (ignored when `res` is given).
    pub density: f64,
    /// Explicit resolution (cells per axis), overriding `density`.
    pub res: Option<[u32; 3]>,
    /// Reference a triangle only in cells its triangle overlaps (`false`: every cell its box overlaps).
    pub exact_overlap: bool,
    /// Store a copy of every referenced triangle in index order (locality) instead of looking it up.
    pub copy: bool,
    /// Mailboxing: a 32-entry table of primitives already tested by this ray.
    pub mailbox: bool,
    /// Ray/triangle kernel.
    pub kernel: KernelKind,
    /// Memory budget of the build in MiB.
    pub mem_limit: u64,
}

impl Default for GridParams {
    fn default() -> Self {
        GridParams {
            density: DEFAULT_DENSITY,
            res: None,
            exact_overlap: true,
            copy: true,
            mailbox: true,
            kernel: KernelKind::Watertight,
            mem_limit: DEFAULT_MEM_LIMIT_MIB,
        }
    }
}

/// A density: a finite number > 0 and ≤ 1e4.
pub(crate) fn parse_density(v: &str) -> Result<f64, String> {
    const WHAT: &str = "number in (0, 10000] (cells per triangle)";
    let x: f64 = parse_value(v, WHAT)?;
    if x.is_finite() && x > 0.0 && x <= 1e4 {
        Ok(x)
    } else {
        Err(format!("expected {WHAT}"))
    }
}

/// `NXxNYxNZ`, each in `1..=MAX_RES_AXIS`.
pub(crate) fn parse_res(v: &str) -> Result<[u32; 3], String> {
    let what = format!("NXxNYxNZ with each component in 1..={MAX_RES_AXIS}");
    let parts: Vec<&str> = v.split(['x', 'X']).collect();
    if parts.len() != 3 {
        return Err(format!("expected {what}"));
    }
    let mut r = [0u32; 3];
    for (slot, p) in r.iter_mut().zip(parts) {
        let n: u32 = p.trim().parse().map_err(|_| format!("expected {what}"))?;
        if n == 0 || n > MAX_RES_AXIS {
            return Err(format!("expected {what}"));
        }
        *slot = n;
    }
    Ok(r)
}

impl ParamSet for GridParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[
        (
            "density",
            "number in (0, 10000]: cells ≈ density·N (default 2)",
        ),
        ("res", "NXxNYxNZ: explicit resolution, overrides density"),
        (
            "exact_overlap",
            "true|false: triangle/cell test (false: bbox only)",
        ),
        (
            "copy",
            "true|false: copy triangles in reference order (default true)",
        ),
        ("mailbox", "true|false: 32-entry mailbox (default true)"),
        ("kernel", "mt|watertight (default watertight)"),
        ("mem_limit", "MiB budget of the build (default 8192)"),
    ];

    fn set(&mut self, key: &str, v: &str) -> Result<(), String> {
        match key {
            "density" => self.density = parse_density(v)?,
            "res" => self.res = Some(parse_res(v)?),
            "exact_overlap" => self.exact_overlap = parse_bool(v)?,
            "copy" => self.copy = parse_bool(v)?,
            "mailbox" => self.mailbox = parse_bool(v)?,
            "kernel" => self.kernel = parse_kernel(v)?,
            "mem_limit" => self.mem_limit = parse_mem_limit(v)?,
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}
