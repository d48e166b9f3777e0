//! `ray5d` build and traversal parameters.

use crate::kernel::KernelKind;
use crate::spec::{parse_bool, parse_choice, parse_kernel, parse_value, ParamSet};
use serde::{Deserialize, Serialize};

/// The deepest tree a spec may ask for (root = depth 0): a node's 5-D edge is 2^-depth of the
/// root's, and below 2^-20 of the direction square the f64 bounds still split exactly.
pub const MAX_DEPTH: u32 = 20;

/// The conservative beam/triangle test deciding which candidates a child keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BeamTest {
    /// The beam's bounding box over the triangle's extent along the dominant axis, against the
    /// triangle's bounds and then against the triangle itself (box/triangle separating axes).
    Box,
    /// `box`, then the separating-axis test of the triangle against the beam itself (the convex
    /// polyhedron origin box ⊕ direction cone): fewer candidates, dearer splits.
    Sat,
}

impl BeamTest {
    /// The name used in parameters.
    pub fn name(self) -> &'static str {
        match self {
            BeamTest::Box => "box",
            BeamTest::Sat => "sat",
        }
    }
}

/// All `ray5d` parameters; every field is settable as `key=value` in a spec.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ray5dParams {
    /// A node with at most this many candidates is a leaf.
    pub max_prims: u32,
    /// A node at this depth is a leaf (root = 0), at most [`MAX_DEPTH`]. Default 12: the teapot
    /// in a stadium (`stadium_1000`) needs it (primary rays 24 µs per ray at 8, 1.4–1.8 µs at 12
    /// and 16), while on bunny shadow rays it costs about 1.5× at 20 000 rays (deeper paths).
    pub max_depth: u32,
    /// A node whose 5-D edge, relative to the root's (origin box and direction square halve
    /// together, so the edge at depth d is 2^-d), is at or below this is a leaf; 0 = no limit.
    pub min_size: f64,
    /// Memory cap in bytes of all materialised nodes and candidate lists: a split that would pass
    /// it is refused and the node answers from its own candidate list.
    pub max_bytes: u64,
    /// Build children only when a ray reaches a node (`true`), or the whole tree up front.
    pub lazy: bool,
    /// Which beam/triangle test decides the children's candidates.
    pub test: BeamTest,
    /// Ray/triangle kernel.
    pub kernel: KernelKind,
}

impl Default for Ray5dParams {
    fn default() -> Self {
        Ray5dParams {
            max_prims: 16,
            max_depth: 12,
            min_size: 0.0,
            max_bytes: 512 << 20,
            lazy: true,
            test: BeamTest::Box,
            kernel: KernelKind::Watertight,
        }
    }
}

impl ParamSet for Ray5dParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[
        ("max_prims", "integer >= 1: a node with at most this many candidates is a leaf (default 16)"),
        ("max_depth", "integer 0..=20: leaf at this depth (default 12)"),
        ("min_size", "number in [0, 1]: leaf when the node's 5-D edge relative to the root's is at or below it (default 0: no limit)"),
        ("max_bytes", "integer >= 1: memory cap of the materialised tree in bytes; refused splits answer from the node's list (default 536870912)"),
        ("lazy", "true|false: build children when a ray reaches them, or everything up front (default true)"),
        ("test", "box|sat: beam/triangle test of the build (default box)"),
        ("kernel", "mt|watertight (default watertight)"),
    ];

    fn set(&mut self, key: &str, v: &str) -> Result<(), String> {
        match key {
            "max_prims" => {
                let what = "integer >= 1";
                let n: u32 = parse_value(v, what)?;
                if n == 0 {
                    return Err(format!("expected {what}"));
                }
                self.max_prims = n;
            }
            "max_depth" => {
                let what = "integer 0..=20";
                let d: u32 = parse_value(v, what)?;
                if d > MAX_DEPTH {
                    return Err(format!("expected {what}"));
                }
                self.max_depth = d;
            }
            "min_size" => {
                let what = "a number in [0, 1]";
                let x: f64 = parse_value(v, what)?;
                if !(0.0..=1.0).contains(&x) {
                    return Err(format!("expected {what}"));
                }
                self.min_size = x;
            }
            "max_bytes" => {
                let what = "integer >= 1 (bytes)";
                let n: u64 = parse_value(v, what)?;
                if n == 0 {
                    return Err(format!("expected {what}"));
                }
                self.max_bytes = n;
            }
            "lazy" => self.lazy = parse_bool(v)?,
            "test" => {
                self.test = parse_choice(v, &[("box", BeamTest::Box), ("sat", BeamTest::Sat)])?
            }
            "kernel" => self.kernel = parse_kernel(v)?,
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}
