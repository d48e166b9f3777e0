//! The 2-D brute-force reference: every ray against every segment's wall with
//! [`crate::planar::intersect_segment`]; the ground truth of the quadtree.

use crate::accel::{Accel, Build, BuildError, BuildStats, Counters};
use crate::geom::{Hit, Ray};
use crate::planar::{intersect_segment, Planar, SegPre};
use crate::scene::Scene;
use crate::spec::ParamSet;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Parameters of [`SegmentBruteForce`] (none).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SegmentBruteForceParams {}

impl ParamSet for SegmentBruteForceParams {
    const KEYS: &'static [(&'static str, &'static str)] = &[];
    fn set(&mut self, _key: &str, _value: &str) -> Result<(), String> {
        unreachable!("no keys")
    }
}

/// The planar data of `scene`, or the error every 2-D structure gives for a 3-D mesh.
pub fn require_planar(structure: &str, scene: &Scene) -> Result<Arc<Planar>, BuildError> {
    scene.planar().cloned().ok_or_else(|| {
        BuildError::NotApplicable(format!(
            "{structure} needs a 2-D scene such as segments2d:n=1000; {} is a 3-D mesh",
            scene.name()
        ))
    })
}

/// Tests every segment; hits report the extrusion's triangle id (see [`crate::planar`]).
pub struct SegmentBruteForce {
    planar: Arc<Planar>,
}

impl Build for SegmentBruteForce {
    type Params = SegmentBruteForceParams;
    fn build(scene: Arc<Scene>, _params: &Self::Params) -> Result<Self, BuildError> {
        Ok(SegmentBruteForce {
            planar: require_planar("bruteforce2d", &scene)?,
        })
    }
}

impl Accel for SegmentBruteForce {
    fn name(&self) -> String {
        "bruteforce2d".into()
    }

    fn params(&self) -> serde_json::Value {
        serde_json::json!({})
    }

    fn intersect<C: Counters>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        let pre = SegPre::new(ray);
        let h = self.planar.height();
        let mut best: Option<Hit> = None;
        let mut t_max = ray.t_max;
        for (i, s) in self.planar.segments().iter().enumerate() {
            c.prim();
            if let Some(x) = intersect_segment(&pre, i as u32, s, h, ray.t_min, t_max) {
                // Strictly closer replaces: equal t keeps the lower id (segments ascend with ids).
                if best.is_none_or(|b| x.t < b.t) {
                    best = Some(Hit {
                        t: x.t,
                        prim: x.prim,
                        u: x.u,
                        v: x.v,
                    });
                    t_max = x.t;
                }
            }
        }
        best
    }

    fn occluded<C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
        let pre = SegPre::new(ray);
        let h = self.planar.height();
        self.planar.segments().iter().enumerate().any(|(i, s)| {
            c.prim();
            intersect_segment(&pre, i as u32, s, h, ray.t_min, ray.t_max).is_some()
        })
    }

    fn stats(&self) -> BuildStats {
        let n = self.planar.len() as u64;
        BuildStats {
            nodes: 1,
            leaves: 1,
            empty_leaves: 0,
            references: n,
            bytes: 0,
            max_depth: 0,
            mean_leaf_depth: 0.0,
            sah_cost: Some(n as f64),
        }
    }

    fn validate(&self) -> Result<(), String> {
        Ok(())
    }
}
