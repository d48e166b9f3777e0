//! Helpers shared by the CLI integration tests: run the `accel-bench` binary built for them.
#![allow(dead_code)] // each test crate uses its own subset

use std::process::{Command, Output};

/// Run `accel-bench` with `args` and the extra environment variables `env`.
pub fn bench_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_accel-bench"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run accel-bench")
}

/// Run `accel-bench` with `args`.
pub fn bench(args: &[&str]) -> Output {
    bench_env(args, &[])
}

/// Run `accel-bench` with `args`; panics with its stderr unless it exits successfully.
pub fn bench_ok(args: &[&str]) -> Output {
    let out = bench(args);
    assert!(
        out.status.success(),
        "accel-bench {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}
