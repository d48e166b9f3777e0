//! The numerical stress suite: named, seeded adversarial generators, each a scene plus a ray set
//! aimed at one way a ray tracer's arithmetic can fail (issue #7).
//!
//! A case is named by a spec `NAME[:key=value,...]` like structures and procedural scenes, and
//! generated for a seed: the same spec and seed give the same scene and rays bit for bit (all
//! randomness comes from `rand_pcg::Pcg64`, trigonometry is f64 rounded once). [`generators`]
//! lists them with their keys; [`DEFAULT_SUITE`] is the set `accel-bench stress` runs. Every
//! case is small (≤ ~5000 triangles, ≤ ~10000 rays) so the whole suite, traced by every
//! structure and checked against the exact reference, takes minutes.
//!
//! The answers are judged by [`crate::exact`], never by an expectation built into the
//! generator: a generator only has to produce interesting rays. Where a generator knows more
//! (every ray from inside a closed mesh must hit), its documentation says so and the tests check it.

mod cases;

use crate::geom::Ray;
use crate::procedural::ProcError;
use crate::rays::QueryKind;
use crate::scene::Scene;
use crate::spec::{AccelSpec, SpecError};

/// One generated stress case: a scene, its rays and how they are traced.
#[derive(Clone, Debug)]
pub struct StressCase {
    /// The canonical spec (`NAME` or `NAME:key=value,...` in the order given).
    pub name: String,
    /// What the case tests (one line).
    pub about: &'static str,
    /// The scene.
    pub scene: Scene,
    /// The rays.
    pub rays: Vec<Ray>,
    /// Closest-hit or any-hit.
    pub query: QueryKind,
    /// For secondary rays: the triangle each ray leaves from, or [`crate::exact::NO_ORIGIN`].
    pub origins: Option<Vec<u32>>,
}

impl StressCase {
    /// Check the case is usable: rays exist, origins (if any) match the rays and name triangles.
    pub fn validate(&self) -> Result<(), String> {
        if self.rays.is_empty() {
            return Err(format!("{}: no rays", self.name));
        }
        if let Some(o) = &self.origins {
            if o.len() != self.rays.len() {
                return Err(format!(
                    "{}: {} origins for {} rays",
                    self.name,
                    o.len(),
                    self.rays.len()
                ));
            }
            let n = self.scene.num_triangles();
            if let Some(bad) = o
                .iter()
                .find(|&&i| i != crate::exact::NO_ORIGIN && i as usize >= n)
            {
                return Err(format!(
                    "{}: origin triangle {bad} but the scene has {n}",
                    self.name
                ));
            }
        }
        Ok(())
    }
}

/// Why a stress case could not be generated; messages list the valid choices.
#[derive(Debug, thiserror::Error)]
pub enum StressError {
    /// No generator of that name.
    #[error("unknown stress case {name:?}; cases: {valid}")]
    UnknownCase {
        /// The name given.
        name: String,
        /// Comma-separated generator names.
        valid: String,
    },
    /// Malformed spec, unknown key or bad value (the message names the case and the valid keys).
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// The generated mesh was rejected.
    #[error(transparent)]
    Scene(#[from] ProcError),
}

/// The parameters of one case, read by key with defaults and range checks.
pub(crate) struct Params {
    case: &'static str,
    pairs: Vec<(String, String)>,
}

impl Params {
    fn raw(&self, key: &str) -> Option<&str> {
        self.pairs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    fn parsed<T>(
        &self,
        key: &str,
        default: T,
        parse: impl Fn(&str) -> Result<T, String>,
    ) -> Result<T, StressError> {
        match self.raw(key) {
            None => Ok(default),
            Some(v) => parse(v).map_err(|reason| {
                StressError::Spec(SpecError::BadValue {
                    structure: self.case.to_string(),
                    key: key.to_string(),
                    value: v.to_string(),
                    reason,
                })
            }),
        }
    }

    /// An integer in `min..=max`.
    pub(crate) fn count(
        &self,
        key: &str,
        default: usize,
        min: usize,
        max: usize,
    ) -> Result<usize, StressError> {
        self.parsed(key, default, |v| {
            crate::procspec::parse_count(v, min as u64, max as u64).map(|x| x as usize)
        })
    }

    /// A finite number in `(0, max]`.
    pub(crate) fn pos(&self, key: &str, default: f64, max: f64) -> Result<f64, StressError> {
        self.parsed(key, default, |v| crate::procspec::parse_pos(v, max))
    }

    /// A finite number in `[0, max]`.
    pub(crate) fn nonneg(&self, key: &str, default: f64, max: f64) -> Result<f64, StressError> {
        self.parsed(key, default, |v| crate::procspec::parse_nonneg(v, max))
    }

    /// One of `choices`.
    pub(crate) fn choice<T: Copy>(
        &self,
        key: &str,
        default: T,
        choices: &[(&str, T)],
    ) -> Result<T, StressError> {
        self.parsed(key, default, |v| crate::spec::parse_choice(v, choices))
    }

    /// `query=closest|any`.
    pub(crate) fn query(&self, default: QueryKind) -> Result<QueryKind, StressError> {
        self.choice(
            "query",
            default,
            &[("closest", QueryKind::Closest), ("any", QueryKind::Any)],
        )
    }
}

/// What a generator returns; the framework adds the name and description.
pub(crate) struct Generated {
    pub(crate) scene: Scene,
    pub(crate) rays: Vec<Ray>,
    pub(crate) query: QueryKind,
    pub(crate) origins: Option<Vec<u32>>,
}

type BuildFn = fn(&Params, u64, &str) -> Result<Generated, StressError>;

/// A registered stress generator.
pub struct StressGenerator {
    /// Name used in specs.
    pub name: &'static str,
    /// What it tests (one line).
    pub about: &'static str,
    /// Valid keys with a description of their values.
    pub keys: &'static [(&'static str, &'static str)],
    build: BuildFn,
}

/// Every generator, in presentation order.
pub fn generators() -> &'static [StressGenerator] {
    cases::GENERATORS
}

/// Comma-separated generator names (for messages).
pub fn generator_names() -> String {
    generators()
        .iter()
        .map(|g| g.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The cases `accel-bench stress` runs by default: every generator once, the closed sphere at
/// four distances from the origin, secondary rays with and without an offset, and the any-hit
/// variants of the interval-end and non-finite cases.
pub const DEFAULT_SUITE: &[&str] = &[
    "sphere_inside",
    "sphere_inside:offset=1e3",
    "sphere_inside:offset=1e5",
    "sphere_inside:offset=1e7",
    "vertex_fan",
    "plane_edges",
    "axis_zero",
    "split_planes",
    "lattice",
    "grazing",
    "tiny",
    "huge",
    "degenerate",
    "coplanar",
    "slivers",
    "self_hit",
    "self_hit:offset=zero",
    "denormal",
    "nonfinite",
    "nonfinite:query=any",
    "interval_ends",
    "interval_ends:query=any",
];

/// Generate the case named by `spec` (e.g. `sphere_inside:offset=1e5`) for `seed`.
pub fn generate(spec: &str, seed: u64) -> Result<StressCase, StressError> {
    let parsed: AccelSpec = spec.parse()?;
    let g = generators()
        .iter()
        .find(|g| g.name == parsed.name)
        .ok_or_else(|| StressError::UnknownCase {
            name: parsed.name.clone(),
            valid: generator_names(),
        })?;
    if let Some((k, _)) = parsed
        .params
        .iter()
        .find(|(k, _)| !g.keys.iter().any(|(key, _)| key == k))
    {
        return Err(StressError::Spec(SpecError::UnknownKey {
            structure: g.name.to_string(),
            key: k.clone(),
            valid: g
                .keys
                .iter()
                .map(|(k, d)| format!("{k}={d}"))
                .collect::<Vec<_>>()
                .join(", "),
        }));
    }
    let name = parsed.to_string();
    let params = Params {
        case: g.name,
        pairs: parsed.params,
    };
    let out = (g.build)(&params, seed, &name)?;
    let case = StressCase {
        name,
        about: g.about,
        scene: out.scene,
        rays: out.rays,
        query: out.query,
        origins: out.origins,
    };
    debug_assert_eq!(case.validate(), Ok(()));
    Ok(case)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_problem() {
        let e = generate("nope", 1).unwrap_err().to_string();
        assert!(e.contains("nope") && e.contains("sphere_inside"), "{e}");
        let e = generate("sphere_inside:foo=1", 1).unwrap_err().to_string();
        assert!(e.contains("foo") && e.contains("offset"), "{e}");
        let e = generate("sphere_inside:offset=abc", 1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("offset") && e.contains("abc"), "{e}");
        let e = generate("nonfinite:query=some", 1).unwrap_err().to_string();
        assert!(e.contains("closest|any"), "{e}");
        assert!(generate("sphere_inside:offset", 1).is_err());
    }

    #[test]
    fn suite_names_exist() {
        for spec in DEFAULT_SUITE {
            let name = spec.split(':').next().unwrap();
            assert!(
                generators().iter().any(|g| g.name == name),
                "{spec} is not a generator"
            );
        }
        assert!(generators().len() >= 15);
    }
}
