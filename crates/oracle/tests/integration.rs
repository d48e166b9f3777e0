//! The oracle's integration tests, one binary: each file of `tests/` is a module of this crate
//! (`autotests = false` in Cargo.toml; docs/ci.md says why). `common` comes first: its
//! `for_each_version!` macro is used by the modules after it.

#[macro_use]
mod common;

mod bruteforce_vs_embree;
mod embree3_oracle;
mod embree_abi;
mod embree_oracle;
mod quadtree_vs_embree;
mod slivers_vs_embree;
