//! The harness as a library: validate any [`Accel`](accel_core::Accel) /
//! [`DynAccel`](accel_core::DynAccel) against brute force, Embree (fast and robust) and the exact
//! reference, fuzz it and run it through the benchmark, with the same verdict tables, ULP figures and
//! results-file records as `accel-bench validate` / `fuzz` / `run`. The entry points are in
//! [`api`]; the other modules are the binary's subcommands, public so the API and the integration
//! tests reuse them rather than copy them.

#![warn(missing_docs)]

pub mod api;
pub mod cache;
pub mod figure_table;
pub mod fuzz;
pub mod gate;
pub mod references;
pub mod report;
pub mod results;
pub mod run;
pub mod specs;
pub mod stress;
pub mod trace;
pub mod validate;
