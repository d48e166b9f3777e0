//! accel-bench's integration tests, one binary: each file of `tests/` is a module of this crate
//! (`autotests = false` in Cargo.toml). One binary links once where twelve linked twelve times
//! (docs/ci.md); `test_layout` fails when a file of a crate's `tests/` is not declared in its
//! root.

mod common;

mod doc_links;
mod embree3_cli;
mod exact_cli;
mod fuzz_cli;
mod fuzz_mutant;
mod gate_cli;
mod instructions;
mod library_api;
mod peers;
mod report_plots;
mod run_counts;
mod run_matrix;
mod test_layout;
