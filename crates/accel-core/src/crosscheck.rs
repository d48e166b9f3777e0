//! Bit-exact cross-checks of structures against brute force with the same kernel: the specs a
//! correctness run covers and the first ray on which a structure answers differently.
//!
//! Shared by `accel-bench fuzz`, the property tests and the `cargo fuzz` target, so all three
//! mean the same thing by "bit-exact": for closest-hit queries the same primitive with the same
//! `t`, `u` and `v` bits (brute force already applies the tie rule of [`Hit::closer_than`], so an
//! equal-`t` hit on a higher primitive id is a mismatch), for any-hit queries the same answer.

use crate::accel::DynAccel;
use crate::geom::{Hit, Ray};
use crate::kernel::KernelKind;
use crate::registry::structures;
use crate::spec::AccelSpec;
use serde::{Deserialize, Serialize};

/// Parameter variants checked besides each structure's defaults (every one with both kernels):
/// the other kd-tree layouts, traversals and builds, inner placement in the octree, bbox-only
/// grid cells, deeper recursive grids and the 5-D tree's separating-axis beam test with tiny
/// leaves. A variant of a structure that is not registered is skipped.
pub const VARIANTS: &[&str] = &[
    "kdtree:layout=wide",
    "kdtree:traversal=recursive,shadow=stackless",
    "kdtree:mailbox=true",
    "kdtree:preset=naive",
    "kdtree:preset=notes,perfect=false",
    "octree:placement=inner",
    "grid:exact_overlap=false,mailbox=false",
    "rgrid:max_depth=3,max_prims=2",
    "ray5d:test=sat,max_prims=2",
];

/// Whether a registered structure traces 3-D triangle scenes with a selectable kernel (every
/// structure but the 2-D ones), so it can be checked against `bruteforce` on any scene.
pub fn is_kernel_structure(name: &str) -> bool {
    structures()
        .iter()
        .any(|s| s.name == name && s.keys.iter().any(|(k, _)| *k == "kernel"))
}

/// The kernel a spec selects (its `kernel=` value, else the structures' default, watertight).
pub fn spec_kernel(spec: &AccelSpec) -> Result<KernelKind, String> {
    match spec.params.iter().find(|(k, _)| k == "kernel") {
        Some((_, v)) => crate::spec::parse_kernel(v),
        None => Ok(KernelKind::default()),
    }
}

/// `spec` with `kernel=K` (replacing a `kernel=` it already has).
pub fn with_kernel(spec: &AccelSpec, kernel: KernelKind) -> AccelSpec {
    let mut s = spec.clone();
    s.params.retain(|(k, _)| k != "kernel");
    s.params.push(("kernel".into(), kernel.name().into()));
    s
}

/// Format a spec back into `NAME[:key=value,...]` (its `Display`).
pub fn spec_string(spec: &AccelSpec) -> String {
    spec.to_string()
}

/// The default specs of a correctness run: every 3-D structure but brute force with its default
/// parameters, then [`VARIANTS`], each with `kernel=mt` and `kernel=watertight`.
pub fn default_specs() -> Vec<AccelSpec> {
    let mut base: Vec<AccelSpec> = structures()
        .iter()
        .filter(|s| s.name != "bruteforce" && is_kernel_structure(s.name))
        .map(|s| AccelSpec {
            name: s.name.to_string(),
            params: Vec::new(),
        })
        .collect();
    base.extend(
        VARIANTS
            .iter()
            .map(|v| v.parse::<AccelSpec>().expect("variant specs parse"))
            .filter(|s| is_kernel_structure(&s.name)),
    );
    base.iter()
        .flat_map(|s| KernelKind::ALL.map(|k| with_kernel(s, k)))
        .collect()
}

/// Which query disagreed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Query {
    /// Closest hit.
    Closest,
    /// Any hit (occlusion).
    Any,
}

impl Query {
    /// The name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            Query::Closest => "closest",
            Query::Any => "any",
        }
    }
}

/// Whether two closest-hit answers are identical bit for bit (`t`, primitive, `u`, `v`).
pub fn identical(a: &Option<Hit>, b: &Option<Hit>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(x), Some(y)) => {
            x.t.to_bits() == y.t.to_bits()
                && x.prim == y.prim
                && x.u.to_bits() == y.u.to_bits()
                && x.v.to_bits() == y.v.to_bits()
        }
        _ => false,
    }
}

/// Brute force's answers to both queries for every ray.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Answers {
    /// Closest hits.
    pub closest: Vec<Option<Hit>>,
    /// Any-hit answers.
    pub any: Vec<bool>,
}

impl Answers {
    /// Trace `rays` through `accel` with both queries.
    pub fn of(accel: &dyn DynAccel, rays: &[Ray]) -> Answers {
        let mut closest = vec![None; rays.len()];
        accel.intersect_batch(rays, &mut closest);
        let mut any = vec![false; rays.len()];
        accel.occluded_batch(rays, &mut any);
        Answers { closest, any }
    }

    /// The first ray (closest hit before any hit on the same ray) where `other` differs.
    pub fn first_difference(&self, other: &Answers) -> Option<(usize, Query)> {
        (0..self.closest.len()).find_map(|i| {
            if !identical(&self.closest[i], &other.closest[i]) {
                Some((i, Query::Closest))
            } else if self.any[i] != other.any[i] {
                Some((i, Query::Any))
            } else {
                None
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_specs_cover_every_kernel_structure_twice() {
        let specs = default_specs();
        for s in structures() {
            let n = specs.iter().filter(|x| x.name == s.name).count();
            if s.name == "bruteforce" || !is_kernel_structure(s.name) {
                assert_eq!(n, 0, "{}", s.name);
            } else {
                assert!(n >= 2 && n % 2 == 0, "{}: {n}", s.name);
            }
        }
        assert!(specs
            .iter()
            .any(|s| spec_string(s) == "octree:placement=inner,kernel=mt"));
    }

    #[test]
    fn kernel_of_spec() {
        let s: AccelSpec = "kdtree:kernel=mt,layout=wide".parse().unwrap();
        assert_eq!(spec_kernel(&s), Ok(KernelKind::MollerTrumbore));
        let w = with_kernel(&s, KernelKind::Watertight);
        assert_eq!(spec_string(&w), "kdtree:layout=wide,kernel=watertight");
        assert_eq!(spec_kernel(&w), Ok(KernelKind::Watertight));
        assert!(spec_kernel(&"grid:kernel=x".parse().unwrap()).is_err());
    }

    #[test]
    fn identical_is_bitwise() {
        let h = Hit {
            t: 1.0,
            prim: 3,
            u: 0.25,
            v: 0.5,
        };
        assert!(identical(&Some(h), &Some(h)));
        assert!(identical(&None, &None));
        assert!(!identical(&Some(h), &None));
        let other = Hit { prim: 2, ..h };
        assert!(!identical(&Some(h), &Some(other)));
        let next = Hit {
            t: f32::from_bits(1.0f32.to_bits() + 1),
            ..h
        };
        assert!(!identical(&Some(h), &Some(next)));
    }
}
