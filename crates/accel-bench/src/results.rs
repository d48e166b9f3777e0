//! Results files: machine description and atomic JSON writes.

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// Version of the results-file schema; bump on incompatible changes (`merge` and `run --resume`
/// refuse other versions). 2: `run` files gained suites, units, shards, min/max and all-threads
/// timing, Embree rows per quality level with packets, budgets, heatmaps and scaling fits.
pub const SCHEMA_VERSION: u32 = 2;

/// The machine a run was measured on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Machine {
    /// CPU model name.
    pub cpu: String,
    /// Logical cores available.
    pub cores: usize,
    /// `rustc -vV` of the compiler that built the binary.
    pub rustc: String,
    /// Git revision of the workspace (with `-dirty` when modified), if known.
    pub git_revision: Option<String>,
    /// UTC date and time of the run (RFC 3339).
    pub date: String,
    /// Host name.
    pub host: String,
}

impl Machine {
    /// Describe the current machine.
    pub fn current() -> Machine {
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|s| {
                s.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split_once(':'))
                    .map(|(_, v)| v.trim().to_string())
            })
            .unwrap_or_else(|| "unknown".into());
        let cores = std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1);
        let host = std::fs::read_to_string("/etc/hostname")
            .map(|s| s.trim().to_string())
            .unwrap_or_default();
        Machine {
            cpu,
            cores,
            rustc: env!("ACCEL_BENCH_RUSTC").trim().to_string(),
            git_revision: git_revision(),
            date: humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string(),
            host,
        }
    }
}

fn git_revision() -> Option<String> {
    let dir = env!("CARGO_MANIFEST_DIR");
    let run = |args: &[&str]| {
        std::process::Command::new("git")
            .arg("-C")
            .arg(dir)
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let rev = run(&["rev-parse", "--short=12", "HEAD"])?;
    let dirty =
        run(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
    Some(if dirty { format!("{rev}-dirty") } else { rev })
}

/// Write `value` as pretty JSON to `path` atomically (see [`write_text_atomic`]).
pub fn write_json_atomic<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut text = serde_json::to_string_pretty(value).context("serialising results")?;
    text.push('\n');
    write_text_atomic(path, &text)
}

/// The Embree configuration a results file was measured with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EmbreeInfo {
    /// Embree version.
    pub version: String,
    /// Pinned ISA.
    pub isa: String,
    /// Device threads.
    pub threads: u32,
    /// Build quality.
    pub quality: String,
}

/// Write `text` to `path` atomically: a temporary file in the same folder, then a rename.
pub fn write_text_atomic(path: &Path, text: &str) -> Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    std::fs::create_dir_all(dir).with_context(|| format!("creating folder {}", dir.display()))?;
    let mut tmp = tempfile::NamedTempFile::new_in(dir)
        .with_context(|| format!("creating a temporary file in {}", dir.display()))?;
    tmp.write_all(text.as_bytes())?;
    tmp.as_file().sync_all()?;
    publish(tmp, path)
}

/// Make a finished temporary file world-readable (tempfile creates 0600) and rename it into place.
fn publish(tmp: tempfile::NamedTempFile, path: &Path) -> Result<()> {
    use std::os::unix::fs::PermissionsExt;
    tmp.as_file()
        .set_permissions(std::fs::Permissions::from_mode(0o644))
        .context("setting permissions of the results file")?;
    tmp.persist(path)
        .with_context(|| format!("renaming into {}", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_whole_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.json");
        write_json_atomic(&p, &serde_json::json!({"a": 1})).unwrap();
        write_json_atomic(&p, &serde_json::json!({"b": [1, 2, 3]})).unwrap();
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
        assert_eq!(v, serde_json::json!({"b": [1, 2, 3]}));
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o644, "results files are world-readable");
        // No temporary files are left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn machine_is_described() {
        let m = Machine::current();
        assert!(m.cores >= 1);
        assert!(m.rustc.contains("rustc"), "{}", m.rustc);
        assert!(m.date.ends_with('Z'));
    }
}
