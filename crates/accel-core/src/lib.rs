//! Ray-tracing acceleration structures from the lecture notes, with the kernels, scenes and ray
//! sets the harness needs to check them against Embree.
#![warn(missing_docs)]

pub mod accel;
pub mod catalog;
pub mod conservative;
pub mod crosscheck;
pub mod exact;
pub mod geom;
pub mod kernel;
pub mod obj;
pub mod planar;
pub mod procedural;
pub mod procedural2d;
pub(crate) mod procspec;
pub mod rays;
pub mod rays2d;
pub(crate) mod rayspec;
pub mod registry;
pub mod scene;
pub mod spec;
pub mod stress;
pub mod structures;
pub(crate) mod traversal;
pub mod ulp;

pub use accel::{
    check_budget, Accel, Build, BuildError, BuildStats, Counters, Counts, DynAccel, LazyStats,
    NoCounters,
};
pub use geom::{Aabb, Hit, Ray, RayBoxData};
pub use glam::Vec3;
pub use kernel::{Kernel, KernelKind, MollerTrumbore, Watertight};
pub use scene::{Scene, SceneError};
pub use spec::{AccelSpec, ParamSet, SpecError};
