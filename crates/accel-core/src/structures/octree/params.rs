//! Octree build and traversal parameters.

use crate::accel::DEFAULT_MEM_LIMIT_MIB;
use crate::kernel::KernelKind;
use crate::spec::{parse_bool, parse_kernel, parse_mem_limit, parse_value, ParamSet};
use serde::{Deserialize, Serialize};

/// The deepest octree the fixed traversal stack holds (root = depth 0).
pub const MAX_DEPTH: u32 = 32;

/// The most references one node can hold (24 bits of the node's count field).
pub const MAX_NODE_REFS: usize = (1 << 24) - 1;

pub use crate::structures::Placement;

/// All octree parameters; every field is settable as `key=value` in a spec.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OctreeParams {
    /// Make a leaf at or below this many triangles.
    pub max_prims: u32,
    /// Make a leaf at this depth (root = 0), at most [`MAX_DEPTH`]. Default 10: on bunny, sponza,
    /// conference, sibenik and stadium_teapot the per-ray node, leaf and triangle counts of
    /// diffuse and shadow rays are the same as at 16 (cells below 1/1024 of the scene box are
    /// almost never visited), while conference's references drop from 4.0 M to 1.8 M and its
    /// build time by 2.6×.
    pub max_depth: u32,
    /// Cost of visiting a node relative to one triangle test, for the split cost rule.
    pub ct: f32,
    /// Where straddling triangles are stored.
    pub placement: Placement,
    /// Mailboxing: skip triangles already tested by this ray (32-entry table).
    pub mailbox: bool,
    /// Ray/triangle kernel.
    pub kernel: KernelKind,
    /// Memory budget of the build in MiB.
    pub mem_limit: u64,
}

impl Default for OctreeParams {
    fn default() -> Self {
        OctreeParams {
            max_prims: 12,
            max_depth: 10,
            ct: 1.0,
            placement: Placement::Leaves,
            mailbox: true,
            kernel: KernelKind::Watertight,
            mem_limit: DEFAULT_MEM_LIMIT_MIB,
        }
    }
}

impl ParamSet for OctreeParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[
        ("max_prims", "integer 1..=16777215: leaf at or below this many triangles (default 12)"),
        ("max_depth", "integer 0..=32: leaf at this depth (default 10)"),
        ("ct", "number in [0, 1000]: node visit cost relative to a triangle test; split only if it pays (default 1)"),
        ("placement", "leaves|inner: straddling triangles in every leaf or at the inner node (default leaves)"),
        ("mailbox", "true|false (default true)"),
        ("kernel", "mt|watertight (default watertight)"),
        ("mem_limit", "MiB >= 1 (default 8192)"),
    ];

    fn set(&mut self, key: &str, v: &str) -> Result<(), String> {
        match key {
            "max_prims" => {
                let what = "integer 1..=16777215";
                let n: u64 = parse_value(v, what)?;
                if n == 0 || n > MAX_NODE_REFS as u64 {
                    return Err(format!("expected {what}"));
                }
                self.max_prims = n as u32;
            }
            "max_depth" => {
                let what = "integer 0..=32 (the fixed traversal stack holds 32 levels)";
                let d: u64 = parse_value(v, what)?;
                if d > MAX_DEPTH as u64 {
                    return Err(format!("expected {what}"));
                }
                self.max_depth = d as u32;
            }
            "ct" => {
                let what = "a number in [0, 1000]";
                let x: f32 = parse_value(v, what)?;
                if !(0.0..=1000.0).contains(&x) {
                    return Err(format!("expected {what}"));
                }
                self.ct = x;
            }
            "placement" => self.placement = Placement::parse(v)?,
            "mailbox" => self.mailbox = parse_bool(v)?,
            "kernel" => self.kernel = parse_kernel(v)?,
            "mem_limit" => self.mem_limit = parse_mem_limit(v)?,
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}
