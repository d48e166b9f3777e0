//! accel-core's integration tests, one binary: each file of `tests/` is a module of this crate
//! (`autotests = false` in Cargo.toml). One binary links once and compiles each generic
//! structure once, where 21 binaries did both 21 times (docs/ci.md); accel-bench's
//! `test_layout` test fails when a file of `tests/` is not declared here.

mod kdtree_sah_common;
mod kdtree_support;

mod batch;
mod exact;
mod grid;
mod kdtree_adversarial;
mod kdtree_inexact;
mod kdtree_packed_leaves;
mod kdtree_sah;
mod kdtree_sah_rules;
mod kdtree_structure;
mod kdtree_variants;
mod nonfinite_rays;
mod octree;
mod packed_kernel;
mod properties;
mod quadtree;
mod ray5d;
mod rays;
mod rgrid;
mod scenes;
mod stress;
mod watertight_sphere;
