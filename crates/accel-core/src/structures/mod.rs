//! The acceleration structures, one module folder each. Shared parts (geometry, kernels, scenes,
//! ray sets, specs, the registry, conservative margins) stay at the crate root.

pub mod bruteforce;
pub mod bruteforce2d;
pub mod grid;
pub mod kdtree;
pub mod octree;
pub mod quadtree;
pub mod rgrid;
