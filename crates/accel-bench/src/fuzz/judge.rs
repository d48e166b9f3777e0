//! The verdicts of one fuzz case: every structure bit-exact against brute force with its kernel,
//! and every disagreement between our kernels and Embree classified with the exact reference as
//! the arbiter.

use super::case::{soup_scene, Tri};
use accel_core::crosscheck::{Answers, Query};
use accel_core::exact;
use accel_core::{AccelSpec, DynAccel, Hit, KernelKind, Ray, Scene};
use oracle::compare::{classify_closest, tags, Tolerance, Verdict};
use oracle::embree::{EmbreeDevice, EmbreeScene, Quality};
use serde::Serialize;
use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;

/// Embree build quality used by the fuzzer (the `validate` default).
pub const EMBREE_QUALITY: Quality = Quality::High;

/// The two Embree modes: name and robust flag.
pub const EMBREE_MODES: [(&str, bool); 2] = [("embree", false), ("embree-robust", true)];

/// How a structure failed on a scene.
#[derive(Clone, Debug, PartialEq)]
pub enum Failure {
    /// The answer to `query` for ray `ray` differs from brute force's.
    Mismatch {
        /// The ray's index.
        ray: usize,
        /// Which query.
        query: Query,
    },
    /// Building or tracing panicked (`ray` is the first ray that panics, if tracing did).
    Panic {
        /// The ray, when tracing panicked.
        ray: Option<usize>,
        /// The panic message.
        message: String,
    },
}

impl Failure {
    /// The ray the failure shows on, if any.
    pub fn ray(&self) -> Option<usize> {
        match self {
            Failure::Mismatch { ray, .. } => Some(*ray),
            Failure::Panic { ray, .. } => *ray,
        }
    }

    /// One line for messages and repros.
    pub fn describe(&self) -> String {
        match self {
            Failure::Mismatch { ray, query } => {
                format!(
                    "{} answer of ray {ray} differs from brute force",
                    query.name()
                )
            }
            Failure::Panic { ray, message } => match ray {
                Some(r) => format!("panicked on ray {r}: {message}"),
                None => format!("panicked while building: {message}"),
            },
        }
    }
}

fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "non-string panic".into())
}

/// Build a spec over a scene; `Ok(None)` when the build refuses the scene (over budget, not
/// applicable), which is not a failure; a panic is one.
pub fn build(spec: &AccelSpec, scene: &Arc<Scene>) -> Result<Option<Box<dyn DynAccel>>, Failure> {
    match catch_unwind(AssertUnwindSafe(|| {
        crate::specs::build(spec, scene.clone())
    })) {
        Ok(Ok(a)) => Ok(Some(a)),
        Ok(Err(_)) => Ok(None),
        Err(p) => Err(Failure::Panic {
            ray: None,
            message: panic_message(p),
        }),
    }
}

/// Both queries of every ray, the first panicking ray as a failure.
pub fn trace(accel: &dyn DynAccel, rays: &[Ray]) -> Result<Answers, Failure> {
    if let Ok(a) = catch_unwind(AssertUnwindSafe(|| Answers::of(accel, rays))) {
        return Ok(a);
    }
    for (i, r) in rays.iter().enumerate() {
        if let Err(p) = catch_unwind(AssertUnwindSafe(|| {
            Answers::of(accel, std::slice::from_ref(r))
        })) {
            return Err(Failure::Panic {
                ray: Some(i),
                message: panic_message(p),
            });
        }
    }
    unreachable!("a batch panicked but no single ray does")
}

/// The brute-force spec of a kernel.
pub fn bruteforce_spec(kernel: KernelKind) -> AccelSpec {
    AccelSpec {
        name: "bruteforce".into(),
        params: vec![("kernel".into(), kernel.name().into())],
    }
}

/// Check `spec` against brute force's `reference` answers on `rays`: `Ok(None)` when bit-exact
/// (or the build refused the scene), the first failure otherwise. `Err(())` when refused.
#[allow(clippy::result_unit_err)] // `Err(())` is "refused", documented above; no error to carry.
pub fn check_spec(
    spec: &AccelSpec,
    scene: &Arc<Scene>,
    rays: &[Ray],
    reference: &Answers,
) -> Result<Option<Failure>, ()> {
    let accel = match build(spec, scene) {
        Ok(Some(a)) => a,
        Ok(None) => return Err(()),
        Err(f) => return Ok(Some(f)),
    };
    Ok(match trace(accel.as_ref(), rays) {
        Ok(a) => reference
            .first_difference(&a)
            .map(|(ray, query)| Failure::Mismatch { ray, query }),
        Err(f) => Some(f),
    })
}

/// Whether `spec` still fails against brute force with `kernel` on one ray over `tris` (the
/// shrinker's predicate): a differing answer or a panic.
pub fn still_fails(tris: &[Tri], ray: &Ray, spec: &AccelSpec, kernel: KernelKind) -> bool {
    let Some((scene, reference)) = brute_force_one(tris, ray, kernel) else {
        return false;
    };
    matches!(
        check_spec(spec, &scene, std::slice::from_ref(ray), &reference),
        Ok(Some(_))
    )
}

/// The soup scene of `tris` and brute force's answers (with `kernel`) for one ray; `None` when
/// the scene is invalid or brute force fails.
fn brute_force_one(tris: &[Tri], ray: &Ray, kernel: KernelKind) -> Option<(Arc<Scene>, Answers)> {
    let scene = Arc::new(soup_scene("repro", tris).ok()?);
    let bf = build(&bruteforce_spec(kernel), &scene).ok()??;
    let answers = trace(bf.as_ref(), std::slice::from_ref(ray)).ok()?;
    Some((scene, answers))
}

/// The exact reference's answers to both queries.
pub fn exact_answers(scene: &Arc<Scene>, rays: &[Ray]) -> Answers {
    let ex = exact::Exact::new(scene.clone());
    Answers {
        closest: rays.iter().map(|r| ex.closest(r)).collect(),
        any: rays.iter().map(|r| ex.any(r)).collect(),
    }
}

/// Embree's answers in both modes (build errors are reported, not hidden).
pub fn embree_answers(
    device: &EmbreeDevice,
    scene: &Scene,
    rays: &[Ray],
) -> anyhow::Result<Vec<(&'static str, Answers)>> {
    EMBREE_MODES
        .iter()
        .map(|&(name, robust)| {
            let es = EmbreeScene::build(device, scene, EMBREE_QUALITY, robust)?;
            Ok((name, Answers::of(&es, rays)))
        })
        .collect()
}

/// Whether a closest-hit answer is right per the exact reference: both miss, or it hits a
/// triangle whose exact `t` is the exact closest `t` (the closest triangle or a genuine tie),
/// with its `t` within the comparison tolerance of the exact one.
pub fn closest_right(
    scene: &Scene,
    ray: &Ray,
    answer: Option<&Hit>,
    exact: Option<&Hit>,
    tol: &Tolerance,
) -> bool {
    match (answer, exact) {
        (None, None) => true,
        (Some(a), Some(e)) => {
            tol.equal(a.t, e.t)
                && (a.prim == e.prim
                    || ((a.prim as usize) < scene.num_triangles()
                        && exact::triangle(ray, &scene.triangle(a.prim as usize))
                            .is_some_and(|(t, _, _)| t == e.t)))
        }
        _ => false,
    }
}

/// Who is right in a disagreement between our kernel and Embree, per the exact reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Class {
    /// Embree agrees with exact, we do not.
    OursWrong,
    /// We agree with exact, Embree does not.
    EmbreeWrong,
    /// Neither agrees with exact.
    BothWrong,
    /// Both are right: different triangles at the same exact t, or both within tolerance.
    Tie,
}

impl Class {
    /// From whether ours and Embree's answers are right.
    pub fn of(ours_right: bool, embree_right: bool) -> Class {
        match (ours_right, embree_right) {
            (true, true) => Class::Tie,
            (false, true) => Class::OursWrong,
            (true, false) => Class::EmbreeWrong,
            (false, false) => Class::BothWrong,
        }
    }
}

/// Count one answer under each tag of `tag_bits` (`oracle::compare::tags`; `untagged` for none).
pub fn add_tags(counts: &mut BTreeMap<String, u64>, tag_bits: u8) {
    if tag_bits == 0 {
        *counts.entry("untagged".into()).or_default() += 1;
    }
    for (i, n) in tags::NAMES.iter().enumerate() {
        if tag_bits & (1 << i) != 0 {
            *counts.entry(n.to_string()).or_default() += 1;
        }
    }
}

/// Disagreements of one kernel with one Embree mode, by class and documented-behaviour tag.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Classes {
    /// Rays × queries compared.
    pub compared: u64,
    /// Disagreements (closest: any verdict but agree; any: different answers).
    pub disagreements: u64,
    /// We are wrong per exact, Embree right.
    pub ours_wrong: u64,
    /// Embree is wrong per exact, we are right.
    pub embree_wrong: u64,
    /// Both wrong.
    pub both_wrong: u64,
    /// Both right (genuine ties).
    pub tie: u64,
    /// Disagreements per tag of `oracle::compare::tags` (`untagged` for none).
    pub tags: BTreeMap<String, u64>,
}

impl Classes {
    fn add(&mut self, class: Class, tag_bits: u8) {
        self.disagreements += 1;
        match class {
            Class::OursWrong => self.ours_wrong += 1,
            Class::EmbreeWrong => self.embree_wrong += 1,
            Class::BothWrong => self.both_wrong += 1,
            Class::Tie => self.tie += 1,
        }
        add_tags(&mut self.tags, tag_bits);
    }

    /// Add another count into this one.
    pub fn merge(&mut self, o: &Classes) {
        self.compared += o.compared;
        self.disagreements += o.disagreements;
        self.ours_wrong += o.ours_wrong;
        self.embree_wrong += o.embree_wrong;
        self.both_wrong += o.both_wrong;
        self.tie += o.tie;
        for (k, v) in &o.tags {
            *self.tags.entry(k.clone()).or_default() += v;
        }
    }
}

/// One disagreement where we are wrong and Embree right, worth a repro.
#[derive(Clone, Debug)]
pub struct OursWrong {
    /// The ray.
    pub ray: usize,
    /// The query.
    pub query: Query,
}

/// Classify every disagreement between `ours` (one kernel's brute force) and `theirs` (one Embree
/// mode) against `exact`; also returns the rays where we are wrong and Embree right.
pub fn classify(
    scene: &Scene,
    rays: &[Ray],
    ours: &Answers,
    theirs: &Answers,
    exact: &Answers,
) -> (Classes, Vec<OursWrong>) {
    let tol = Tolerance::for_scene(scene);
    let mut c = Classes::default();
    let mut wrong = Vec::new();
    for (i, ray) in rays.iter().enumerate() {
        c.compared += 2;
        let (o, t, e) = (
            ours.closest[i].as_ref(),
            theirs.closest[i].as_ref(),
            exact.closest[i].as_ref(),
        );
        let v = classify_closest(scene, ray, o, t, &tol);
        if v.verdict != Verdict::Agree {
            let class = Class::of(
                closest_right(scene, ray, o, e, &tol),
                closest_right(scene, ray, t, e, &tol),
            );
            c.add(class, v.tags);
            if class == Class::OursWrong {
                wrong.push(OursWrong {
                    ray: i,
                    query: Query::Closest,
                });
            }
        }
        if ours.any[i] != theirs.any[i] {
            // Any-hit answers carry no hit to tag; use the closest hits' tags for the ray.
            let tag_bits = o
                .or(t)
                .or(e)
                .map(|h| classify_closest(scene, ray, Some(h), None, &tol).tags)
                .unwrap_or(0);
            let class = Class::of(ours.any[i] == exact.any[i], theirs.any[i] == exact.any[i]);
            c.add(class, tag_bits);
            if class == Class::OursWrong {
                wrong.push(OursWrong {
                    ray: i,
                    query: Query::Any,
                });
            }
        }
    }
    (c, wrong)
}

/// Whether our kernel (brute force) is still wrong per exact on one ray over `tris` for `query`
/// while the Embree mode `robust` of `device` is right (the shrinker's predicate for
/// Embree-disagreement repros, so the shrunk repro keeps its class).
pub fn ours_still_wrong(
    tris: &[Tri],
    ray: &Ray,
    kernel: KernelKind,
    query: Query,
    embree: Option<(&EmbreeDevice, bool)>,
) -> bool {
    let Some((scene, ours)) = brute_force_one(tris, ray, kernel) else {
        return false;
    };
    let rays = std::slice::from_ref(ray);
    let ex = exact_answers(&scene, rays);
    let tol = Tolerance::for_scene(&scene);
    let right = |a: &Answers| match query {
        Query::Closest => closest_right(
            &scene,
            ray,
            a.closest[0].as_ref(),
            ex.closest[0].as_ref(),
            &tol,
        ),
        Query::Any => a.any[0] == ex.any[0],
    };
    if right(&ours) {
        return false;
    }
    match embree {
        None => true,
        Some((device, robust)) => EmbreeScene::build(device, &scene, EMBREE_QUALITY, robust)
            .is_ok_and(|es| right(&Answers::of(&es, rays))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use accel_core::Vec3;

    #[test]
    fn classes_follow_exact() {
        assert_eq!(Class::of(true, true), Class::Tie);
        assert_eq!(Class::of(false, true), Class::OursWrong);
        assert_eq!(Class::of(true, false), Class::EmbreeWrong);
        assert_eq!(Class::of(false, false), Class::BothWrong);
    }

    #[test]
    fn classify_counts_a_false_hit_of_ours() {
        let tris = vec![[Vec3::ZERO, Vec3::X, Vec3::Y]];
        let scene = soup_scene("t", &tris).unwrap();
        let rays = vec![Ray::new(
            Vec3::new(0.25, 0.25, 1.0),
            -Vec3::Z,
            0.0,
            f32::INFINITY,
        )];
        let hit = Hit {
            t: 1.0,
            prim: 0,
            u: 0.25,
            v: 0.25,
        };
        let right = Answers {
            closest: vec![Some(hit)],
            any: vec![true],
        };
        let wrong = Answers {
            closest: vec![None],
            any: vec![false],
        };
        let (c, w) = classify(&scene, &rays, &wrong, &right, &right);
        assert_eq!((c.disagreements, c.ours_wrong), (2, 2));
        assert_eq!(w.len(), 2);
        let (c, w) = classify(&scene, &rays, &right, &wrong, &right);
        assert_eq!((c.disagreements, c.embree_wrong), (2, 2));
        assert!(w.is_empty());
    }

    #[test]
    fn a_correct_structure_passes_and_a_ray_is_checked() {
        let tris = vec![[Vec3::ZERO, Vec3::X, Vec3::Y], [Vec3::Z, Vec3::X, Vec3::Y]];
        let ray = Ray::new(Vec3::new(0.2, 0.2, 5.0), -Vec3::Z, 0.0, f32::INFINITY);
        let spec: AccelSpec = "kdtree:kernel=mt".parse().unwrap();
        assert!(!still_fails(&tris, &ray, &spec, KernelKind::MollerTrumbore));
    }
}
