//! The CI gate's instruction counts (`scripts/instructions.sh`) are repeatable: the example
//! `gate_workload` run twice under callgrind on one tiny workload of two ray kinds, with
//! collection inside `gate_build` and the `gate_trace_<kind>` functions only, gives the same
//! build and trace counts, all > 0, and they add up to everything callgrind collected (the
//! toggles isolate the functions).
//!
//! The example is built first (`cargo build --workspace --example gate_workload` in this test's
//! profile; a no-op when `cargo test --workspace` already built it). Needs valgrind: without it
//! the test is skipped with a message, unless `CI=true`, where it fails.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The workload: a lazily built structure (`ray5d` allocates while it traces), primary and
/// secondary rays (the generator runs too; the second kind is traced by a rebuilt structure), on
/// the smallest shipped scene.
const WORKLOAD: [&str; 4] = ["cornell_box", "ray5d", "primary,diffuse", "64"];

/// The functions the script counts.
const BUILD_FN: &str = "gate_workload::gate_build";
const PRIMARY_FN: &str = "gate_workload::gate_trace_primary";
const DIFFUSE_FN: &str = "gate_workload::gate_trace_diffuse";

/// One profile's counts.
#[derive(Debug, PartialEq, Eq)]
struct Counts {
    build: u64,
    primary: u64,
    diffuse: u64,
    total: u64,
}

fn valgrind_present() -> bool {
    Command::new("valgrind")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Build the example in this test's profile and return its path.
fn example() -> PathBuf {
    let exe = std::env::current_exe().expect("the test's own path");
    let profile_dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("the test runs from target/<profile>/deps");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.args(["build", "-q", "--workspace", "--example", "gate_workload"]);
    if profile_dir.file_name() == Some("release".as_ref()) {
        cmd.arg("--release");
    } else {
        cmd.args(["--profile", "test"]);
    }
    let status = cmd.status().expect("run cargo");
    assert!(
        status.success(),
        "cargo build --example gate_workload: {status}"
    );
    let bin = profile_dir.join("examples").join("gate_workload");
    assert!(bin.is_file(), "{} was not built", bin.display());
    bin
}

/// Inclusive counts of the two functions (the costs of the call records to them) and the total,
/// from a callgrind output file; names may be compressed (`(id) name`, later `(id)`).
fn parse(text: &str) -> Counts {
    let mut names: HashMap<&str, &str> = HashMap::new();
    let mut counts = Counts {
        build: 0,
        primary: 0,
        diffuse: 0,
        total: 0,
    };
    let mut callee = "";
    let mut lines = text.lines();
    while let Some(line) = lines.next() {
        if let Some(r) = line
            .strip_prefix("fn=")
            .or_else(|| line.strip_prefix("cfn="))
        {
            let name = match r.strip_prefix('(') {
                Some(rest) => {
                    let (id, name) = rest.split_once(')').expect("a compressed name");
                    if !name.trim().is_empty() {
                        names.insert(id, name.trim());
                    }
                    names.get(id).copied().unwrap_or("")
                }
                None => r,
            };
            if line.starts_with("cfn=") {
                callee = name;
            }
        } else if line.starts_with("calls=") {
            let cost: u64 = lines
                .next()
                .and_then(|l| l.split_whitespace().last())
                .and_then(|c| c.parse().ok())
                .expect("a call record's cost line");
            match callee {
                BUILD_FN => counts.build += cost,
                PRIMARY_FN => counts.primary += cost,
                DIFFUSE_FN => counts.diffuse += cost,
                _ => {}
            }
        } else if let Some(t) = line.strip_prefix("totals:") {
            counts.total = t.trim().parse().expect("totals: N");
        }
    }
    counts
}

/// One callgrind run of the workload.
fn measure(bin: &Path, dir: &Path, run: usize) -> Counts {
    let out = dir.join(format!("callgrind.{run}"));
    let o = Command::new("valgrind")
        .arg("--tool=callgrind")
        .arg(format!("--callgrind-out-file={}", out.display()))
        .arg("--collect-atstart=no")
        .arg(format!("--toggle-collect={BUILD_FN}"))
        .arg("--toggle-collect=gate_workload::gate_trace_*")
        .arg(bin)
        .args(WORKLOAD)
        .output()
        .expect("run valgrind");
    assert!(
        o.status.success(),
        "valgrind {}: {}\n{}",
        WORKLOAD.join(" "),
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    parse(&std::fs::read_to_string(&out).expect("the callgrind profile"))
}

#[test]
fn callgrind_counts_of_build_and_trace_are_repeatable() {
    if !valgrind_present() {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "CI=true but valgrind is not installed: the instruction-count test must run in CI"
        );
        eprintln!("instructions test: skipped: valgrind is not installed (CI=true makes it fail)");
        return;
    }
    let bin = example();
    let dir = tempfile::tempdir().expect("a temporary directory");
    let first = measure(&bin, dir.path(), 1);
    let second = measure(&bin, dir.path(), 2);
    eprintln!("instructions test: {first:?}");
    assert!(
        first.build > 0 && first.primary > 0 && first.diffuse > 0,
        "{first:?}"
    );
    assert_eq!(
        first.build + first.primary + first.diffuse,
        first.total,
        "the toggles must collect the three functions and nothing else"
    );
    assert_eq!(first, second, "two runs of the same workload");
}
