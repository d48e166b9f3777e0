//! The one registry of structures the harness resolves specs with: accel-core's structures, the
//! peers (third-party crates, [`peers`]) and anything registered through [`register`] (a user's
//! own structure, a test's adapter) before or while the harness runs.

use accel_core::registry::{Registry, StructureInfo};
use accel_core::spec::{AccelSpec, SpecError};
use accel_core::{DynAccel, Scene};
use std::sync::{Arc, OnceLock, RwLock};

fn global() -> &'static RwLock<Registry> {
    static REGISTRY: OnceLock<RwLock<Registry>> = OnceLock::new();
    REGISTRY.get_or_init(|| RwLock::new(peers::registry()))
}

/// A copy of the harness's registry (core structures, then the peers, then registered ones).
pub fn registry() -> Registry {
    global().read().unwrap_or_else(|e| e.into_inner()).clone()
}

/// Add a structure to the harness's registry, so `validate`, `run`, `fuzz`, `stress` and the gate
/// resolve its name like the built-in ones; a name already held is refused.
pub fn register(info: StructureInfo) -> Result<(), SpecError> {
    global()
        .write()
        .unwrap_or_else(|e| e.into_inner())
        .register(info)
}

/// Every structure of the registry, in presentation order.
pub fn structures() -> Vec<StructureInfo> {
    registry().structures().to_vec()
}

/// Look up a structure by name, with an error listing the valid names.
pub fn find(name: &str) -> Result<StructureInfo, SpecError> {
    global()
        .read()
        .unwrap_or_else(|e| e.into_inner())
        .find(name)
        .copied()
}

/// Build a spec over a scene.
pub fn build(spec: &AccelSpec, scene: Arc<Scene>) -> Result<Box<dyn DynAccel>, SpecError> {
    let info = find(&spec.name)?;
    (info.build)(scene, &spec.params)
}

/// Whether a registered structure is one of the peers (third-party crates, compared by tolerance).
pub fn is_peer(name: &str) -> bool {
    peers::STRUCTURES.iter().any(|s| s.name == name)
}
