//! kd-tree build and traversal parameters, with the presets of the notes and of Wald & Havran.

use crate::kernel::KernelKind;
use crate::spec::{parse_choice, parse_value, ParamSet};
use serde::{Deserialize, Serialize};

/// How split planes are chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BuildAlgo {
    /// Naive: `axis` rule and `split` position (middle or median), no cost model.
    Naive,
    /// Exact SAH sweep, plain O(N²) reference (every candidate counted from scratch).
    SahN2,
    /// Exact SAH sweep, O(N log² N): events sorted at every node.
    SahNlog2n,
    /// Exact SAH sweep, O(N log N): events sorted once and kept sorted through splits (Wald & Havran 2006).
    SahNlogn,
    /// Binned approximate SAH (Havran et al. 2006) with `bins` buckets per axis.
    Binned,
    /// O(N log N) exact SAH, switching to binned at nodes with more than `auto_threshold` primitives.
    Auto,
}

impl BuildAlgo {
    /// The name used in parameters.
    pub fn name(self) -> &'static str {
        match self {
            BuildAlgo::Naive => "naive",
            BuildAlgo::SahN2 => "sah_n2",
            BuildAlgo::SahNlog2n => "sah_nlog2n",
            BuildAlgo::SahNlogn => "sah_nlogn",
            BuildAlgo::Binned => "binned",
            BuildAlgo::Auto => "auto",
        }
    }
}

/// Axis rule of the naive build.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AxisRule {
    /// x, y, z, x, ... by depth.
    RoundRobin,
    /// The longest axis of the cell.
    Longest,
}

/// Split position of the naive build.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SplitPos {
    /// Cell middle (spatial median).
    Middle,
    /// Median of the primitives' centroids (object median).
    Median,
}

/// Node layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Layout {
    /// The notes' 8-byte node (flag bits overlaid on split float / primitive count).
    Compact,
    /// A naive wide node (explicit axis, split, both child indices, primitive range), for comparison.
    Wide,
}

impl Layout {
    /// The name used in parameters.
    pub fn name(self) -> &'static str {
        match self {
            Layout::Compact => "compact",
            Layout::Wide => "wide",
        }
    }
}

/// Closest-hit traversal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Traversal {
    /// The notes' recursive near/far with early ray termination.
    Recursive,
    /// The same, iterative with an explicit stack.
    Iterative,
    /// Two levels per step: 4-ary nodes with three planes ([`super::quad`]).
    Quad,
}

/// Any-hit (shadow ray) traversal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShadowTraversal {
    /// The closest-hit traversal, stopping at the first hit.
    Stack,
    /// The notes' 1999 stackless DFS traversal with skip pointers and per-node boxes.
    Stackless,
    /// Two levels per step: 4-ary nodes with three planes ([`super::quad`]).
    Quad,
}

/// All kd-tree parameters; every field is settable as `key=value` in a spec.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct KdParams {
    /// Split choice algorithm.
    pub build: BuildAlgo,
    /// Axis rule (naive build).
    pub axis: AxisRule,
    /// Split position (naive build).
    pub split: SplitPos,
    /// Bins per axis (binned build).
    pub bins: u32,
    /// Primitive count above which `build=auto` bins instead of sweeping.
    pub auto_threshold: u32,
    /// Traversal cost t_t.
    pub cost_traverse: f32,
    /// Intersection cost t_i.
    pub cost_intersect: f32,
    /// Empty-child bonus in [0, 1): the cost of a split with an empty child is scaled by (1 - bonus).
    pub empty_bonus: f32,
    /// The notes' rule: cut off an empty child whenever possible, before the SAH.
    pub empty_cutoff: bool,
    /// Clip straddling triangles to the child cell for exact bounds ("perfect splits").
    pub perfect_splits: bool,
    /// Maximum depth; `None` means `depth_base` + 1.3·log2 N.
    pub max_depth: Option<u32>,
    /// The constant of the automatic maximum depth `depth_base + 1.3·log2 N` (Havran's 8 in the
    /// Wald & Havran preset, 0 in the measured `fast` preset).
    #[serde(default = "havran_depth_base")]
    pub depth_base: f32,
    /// Make a leaf at or below this many primitives.
    pub min_prims: u32,
    /// Make a leaf when the cell volume is below this fraction of the root volume.
    pub min_volume: f32,
    /// Architecture rule: take a plane fully covered by polygons; they go to the smaller cell.
    pub arch_rule: bool,
    /// Look-ahead SAH: evaluate candidate splits two levels deep.
    pub lookahead: bool,
    /// Node layout.
    pub layout: Layout,
    /// Closest-hit traversal.
    pub traversal: Traversal,
    /// Any-hit traversal.
    pub shadow: ShadowTraversal,
    /// Mailboxing: skip primitives already tested by this ray.
    pub mailbox: bool,
    /// Ray/triangle kernel.
    pub kernel: KernelKind,
    /// Conservative traversal (planes as slabs, margins, fat root): bit-exact with brute force.
    /// `false` is the notes' plain pseudocode in float, kept to measure the price of exactness.
    #[serde(default = "yes")]
    pub exact: bool,
}

fn yes() -> bool {
    true
}

fn havran_depth_base() -> f32 {
    8.0
}

impl Default for KdParams {
    fn default() -> Self {
        Self::FAST
    }
}

impl KdParams {
    /// Wald & Havran 2006 costs (K_T 15, K_I 20; their λ = 0.8 for a split with an empty child,
    /// i.e. `empty_bonus` 0.2 in this crate's (1 − bonus) convention) with the O(N log N) sweep.
    pub const WALD_HAVRAN: KdParams = KdParams {
        build: BuildAlgo::Auto,
        axis: AxisRule::Longest,
        split: SplitPos::Middle,
        bins: 32,
        auto_threshold: 500_000,
        cost_traverse: 15.0,
        cost_intersect: 20.0,
        empty_bonus: 0.2,
        empty_cutoff: false,
        perfect_splits: true,
        max_depth: None,
        depth_base: 8.0,
        min_prims: 1,
        min_volume: 0.0,
        arch_rule: false,
        lookahead: false,
        layout: Layout::Compact,
        traversal: Traversal::Iterative,
        shadow: ShadowTraversal::Stack,
        mailbox: false,
        kernel: KernelKind::Watertight,
        exact: true,
    };

    /// The notes' costs t_t : t_i = 1 : 80, with the notes' empty-space cut-off rule.
    pub const NOTES: KdParams = KdParams {
        cost_traverse: 1.0,
        cost_intersect: 80.0,
        empty_bonus: 0.0,
        empty_cutoff: true,
        ..Self::WALD_HAVRAN
    };

    /// Costs and depth chosen by measured ray time on this project's machine (issue #8;
    /// docs/kdtree.md gives the measurements): t_t : t_i = 3 : 1, the ratio of the instructions
    /// of a node visit to those of a triangle test in the 4-wide leaves, and a maximum depth of
    /// 1.3·log2 N (about 8 less than Havran's): measured on bunny, sponza and conference 1.14×
    /// faster rays than Wald & Havran's preset, with 6–12× fewer nodes, 1.9–2.3× fewer references
    /// and a 2.4–2.9× faster build. The default.
    pub const FAST: KdParams = KdParams {
        cost_traverse: 60.0,
        cost_intersect: 20.0,
        depth_base: 0.0,
        ..Self::WALD_HAVRAN
    };

    /// Naive build: longest axis, cell middle.
    pub const NAIVE_MIDDLE: KdParams = KdParams {
        build: BuildAlgo::Naive,
        ..Self::WALD_HAVRAN
    };

    /// Named presets, selectable as `preset=NAME` (applied before the other keys).
    pub const PRESETS: &'static [(&'static str, KdParams)] = &[
        ("fast", Self::FAST),
        ("wald_havran", Self::WALD_HAVRAN),
        ("notes", Self::NOTES),
        ("naive", Self::NAIVE_MIDDLE),
    ];

    /// The maximum depth for `n` primitives: the explicit one, or `depth_base` + 1.3·log2 N.
    pub fn max_depth_for(&self, n: usize) -> u32 {
        self.max_depth
            .unwrap_or_else(|| {
                (self.depth_base as f64 + 1.3 * (n.max(1) as f64).log2())
                    .round()
                    .max(0.0) as u32
            })
            .min(64)
    }

    /// Apply `preset=` first (if given), then the remaining pairs. Giving `axis=` or `split=`
    /// without `build=` selects `build=naive` (those keys only mean something to the naive build).
    pub fn from_spec(pairs: &[(String, String)]) -> Result<KdParams, crate::spec::SpecError> {
        let mut base = KdParams::default();
        let mut rest = Vec::new();
        for (k, v) in pairs {
            if k == "preset" {
                base = parse_choice(v, Self::PRESETS).map_err(|reason| {
                    crate::spec::SpecError::BadValue {
                        structure: "kdtree".into(),
                        key: k.clone(),
                        value: v.clone(),
                        reason,
                    }
                })?;
            } else {
                rest.push((k.clone(), v.clone()));
            }
        }
        let mut p = KdParams::from_pairs("kdtree", base, &rest)?;
        let has = |key: &str| rest.iter().any(|(k, _)| k == key);
        if (has("axis") || has("split")) && !has("build") {
            p.build = BuildAlgo::Naive;
        }
        Ok(p)
    }
}

use crate::spec::parse_bool;

fn parse_pos_f32(v: &str, what: &str) -> Result<f32, String> {
    let x: f32 = parse_value(v, what)?;
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(format!("expected {what}"))
    }
}

impl ParamSet for KdParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[
        ("preset", "fast|wald_havran|notes|naive"),
        ("build", "naive|sah_n2|sah_nlog2n|sah_nlogn|binned|auto"),
        (
            "axis",
            "round_robin|longest (naive build; implies build=naive unless build= is given)",
        ),
        (
            "split",
            "middle|median (naive build; implies build=naive unless build= is given)",
        ),
        ("bins", "integer 2..=1024"),
        ("auto_threshold", "integer"),
        ("ct", "traversal cost t_t >= 0"),
        ("ci", "intersection cost t_i > 0"),
        ("empty_bonus", "number in [0,1)"),
        ("empty_cutoff", "true|false"),
        ("perfect", "true|false (perfect splits)"),
        ("max_depth", "integer 0..=64 or auto"),
        (
            "depth_base",
            "number in [-64, 64]: auto max depth = depth_base + 1.3 log2 N",
        ),
        ("min_prims", "integer >= 1"),
        ("min_volume", "fraction of root volume in [0,1]"),
        ("arch", "true|false (architecture rule)"),
        ("lookahead", "true|false"),
        ("layout", "compact|wide"),
        ("traversal", "recursive|iterative|quad"),
        ("shadow", "stack|stackless|quad"),
        ("mailbox", "true|false"),
        ("kernel", "mt|watertight"),
        (
            "exact",
            "true|false (false: plain float traversal without margins, not bit-exact)",
        ),
    ];

    fn set(&mut self, key: &str, v: &str) -> Result<(), String> {
        match key {
            // Through `from_spec` the preset is applied before every other key; set directly, it
            // replaces everything set so far.
            "preset" => *self = parse_choice(v, Self::PRESETS)?,
            "build" => {
                self.build = parse_choice(
                    v,
                    &[
                        ("naive", BuildAlgo::Naive),
                        ("sah_n2", BuildAlgo::SahN2),
                        ("sah_nlog2n", BuildAlgo::SahNlog2n),
                        ("sah_nlogn", BuildAlgo::SahNlogn),
                        ("binned", BuildAlgo::Binned),
                        ("auto", BuildAlgo::Auto),
                    ],
                )?
            }
            "axis" => {
                self.axis = parse_choice(
                    v,
                    &[
                        ("round_robin", AxisRule::RoundRobin),
                        ("longest", AxisRule::Longest),
                    ],
                )?
            }
            "split" => {
                self.split = parse_choice(
                    v,
                    &[("middle", SplitPos::Middle), ("median", SplitPos::Median)],
                )?;
            }
            "bins" => {
                let b: u32 = parse_value(v, "integer 2..=1024")?;
                if !(2..=1024).contains(&b) {
                    return Err("expected integer 2..=1024".into());
                }
                self.bins = b;
            }
            "auto_threshold" => self.auto_threshold = parse_value(v, "integer")?,
            "ct" => self.cost_traverse = parse_pos_f32(v, "number >= 0")?,
            "ci" => {
                let x = parse_pos_f32(v, "number > 0")?;
                if x == 0.0 {
                    return Err("expected number > 0".into());
                }
                self.cost_intersect = x;
            }
            "empty_bonus" => {
                let x = parse_pos_f32(v, "number in [0,1)")?;
                if x >= 1.0 {
                    return Err("expected number in [0,1)".into());
                }
                self.empty_bonus = x;
            }
            "empty_cutoff" => self.empty_cutoff = parse_bool(v)?,
            "perfect" => self.perfect_splits = parse_bool(v)?,
            "max_depth" => {
                self.max_depth = if v == "auto" {
                    None
                } else {
                    let d: u32 = parse_value(v, "integer 0..=64 or auto")?;
                    if d > 64 {
                        return Err("expected integer 0..=64 or auto".into());
                    }
                    Some(d)
                }
            }
            "depth_base" => {
                let x: f32 = parse_value(v, "number in [-64, 64]")?;
                if !(-64.0..=64.0).contains(&x) {
                    return Err("expected number in [-64, 64]".into());
                }
                self.depth_base = x;
            }
            "min_prims" => {
                let m: u32 = parse_value(v, "integer >= 1")?;
                if m == 0 {
                    return Err("expected integer >= 1".into());
                }
                self.min_prims = m;
            }
            "min_volume" => {
                let x = parse_pos_f32(v, "fraction in [0,1]")?;
                if x > 1.0 {
                    return Err("expected fraction in [0,1]".into());
                }
                self.min_volume = x;
            }
            "arch" => self.arch_rule = parse_bool(v)?,
            "lookahead" => self.lookahead = parse_bool(v)?,
            "layout" => {
                self.layout =
                    parse_choice(v, &[("compact", Layout::Compact), ("wide", Layout::Wide)])?
            }
            "traversal" => {
                self.traversal = parse_choice(
                    v,
                    &[
                        ("recursive", Traversal::Recursive),
                        ("iterative", Traversal::Iterative),
                        ("quad", Traversal::Quad),
                    ],
                )?
            }
            "shadow" => {
                self.shadow = parse_choice(
                    v,
                    &[
                        ("stack", ShadowTraversal::Stack),
                        ("stackless", ShadowTraversal::Stackless),
                        ("quad", ShadowTraversal::Quad),
                    ],
                )?
            }
            "mailbox" => self.mailbox = parse_bool(v)?,
            "kernel" => self.kernel = crate::spec::parse_kernel(v)?,
            "exact" => self.exact = parse_bool(v)?,
            _ => unreachable!("key checked against KEYS"),
        }
        Ok(())
    }
}
