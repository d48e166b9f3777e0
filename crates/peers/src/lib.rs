//! Adapters of third-party BVH crates to accel-core's [`Accel`](accel_core::Accel) trait, so the
//! harness validates, times, fuzzes and gates them exactly like the notes' structures:
//! [`obvhs`](obvhs_peer) (CWBVH / BVH2 with its build presets), [`bvh`](bvh_peer) (svenstaro's SAH BVH
//! and its traversal iterators) and [`tinybvh`](tinybvh_peer) (tinybvh-rs: the scalar binary BVH and
//! the AVX2 `BVH8_CPU`).
//!
//! Every adapter has `exact_contract() == false`: its kernel or traversal differs from brute
//! force's, so its answers are compared by tolerance (agree / tie / t mismatch / false miss / false
//! hit), never bit for bit. Counters are filled only where the crate exposes the events (triangle
//! tests made through the adapter's own closure or kernel, tinybvh's traversal steps).
#![warn(missing_docs)]

pub mod bvh_peer;
pub mod obvhs_peer;
pub mod tinybvh_peer;

use accel_core::accel::{Build, BuildError, DynAccel};
use accel_core::registry::{Registry, StructureInfo};
use accel_core::spec::{ParamSet, SpecError};
use accel_core::Scene;
use std::sync::Arc;

fn wrap<T: DynAccel + 'static>(
    name: &str,
    r: Result<T, BuildError>,
) -> Result<Box<dyn DynAccel>, SpecError> {
    r.map(|a| Box::new(a) as Box<dyn DynAccel>)
        .map_err(|error| SpecError::Build {
            structure: name.to_string(),
            error,
        })
}

fn build_obvhs(
    scene: Arc<Scene>,
    pairs: &[(String, String)],
) -> Result<Box<dyn DynAccel>, SpecError> {
    use obvhs_peer::{Obvhs, ObvhsParams};
    let p = ObvhsParams::from_pairs("obvhs", ObvhsParams::default(), pairs)?;
    wrap("obvhs", Obvhs::build(scene, &p))
}

fn build_bvh(
    scene: Arc<Scene>,
    pairs: &[(String, String)],
) -> Result<Box<dyn DynAccel>, SpecError> {
    use bvh_peer::{BvhCrate, BvhParams};
    let p = BvhParams::from_pairs("bvh", BvhParams::default(), pairs)?;
    wrap("bvh", BvhCrate::build(scene, &p))
}

fn build_tinybvh(
    scene: Arc<Scene>,
    pairs: &[(String, String)],
) -> Result<Box<dyn DynAccel>, SpecError> {
    use tinybvh_peer::{TinyBvh, TinyParams};
    let p = TinyParams::from_pairs("tinybvh", TinyParams::default(), pairs)?;
    wrap("tinybvh", TinyBvh::build(scene, &p))
}

/// The peers, in presentation order.
pub static STRUCTURES: &[StructureInfo] = &[
    StructureInfo {
        name: "obvhs",
        about: "peer (crates.io obvhs 0.4): CWBVH or BVH2 over triangle leaves, its build presets, CPU single-ray traversal",
        keys: obvhs_peer::ObvhsParams::KEYS,
        build: build_obvhs,
    },
    StructureInfo {
        name: "bvh",
        about: "peer (crates.io bvh 0.13, svenstaro): SAH BVH, one triangle per leaf, its nearest/stack/flat traversals",
        keys: bvh_peer::BvhParams::KEYS,
        build: build_bvh,
    },
    StructureInfo {
        name: "tinybvh",
        about: "peer (crates.io tinybvh-rs 0.1.0-beta.3, tinybvh C++): scalar binary BVH or AVX2 BVH8_CPU",
        keys: tinybvh_peer::TinyParams::KEYS,
        build: build_tinybvh,
    },
];

/// Add every peer to `registry` (after the structures it already holds).
pub fn register(registry: &mut Registry) -> Result<(), SpecError> {
    for s in STRUCTURES {
        registry.register(*s)?;
    }
    Ok(())
}

/// The core structures plus the peers: the registry `accel-bench` resolves specs with.
pub fn registry() -> Registry {
    let mut r = Registry::core();
    register(&mut r).expect("peer names differ from the core names");
    r
}

/// The text of a caught panic payload.
pub fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "non-string panic payload".into()
    }
}
