//! `accel-bench merge`: join shard files of one plan into the results file an unsharded run
//! would have written (timings aside), and the compatibility rules `run --resume` shares.

use super::derive;
use super::plan::Plan;
use super::read_run_file;
use super::schema::{MergedShard, RunFile};
use crate::results;
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::{Path, PathBuf};

/// Arguments of `merge`.
#[derive(Args, Debug)]
pub struct MergeArgs {
    /// Shard files written by `run --shard K/N` (every shard of one plan, each complete).
    #[arg(required = true, num_args = 1..)]
    pub files: Vec<PathBuf>,
    /// The merged results file (written atomically).
    #[arg(long)]
    pub out: PathBuf,
}

/// The top-level keys in which two plans (`config` values) differ, sorted.
pub fn config_diff(a: &serde_json::Value, b: &serde_json::Value) -> Vec<String> {
    match (a.as_object(), b.as_object()) {
        (Some(x), Some(y)) => x
            .keys()
            .chain(y.keys())
            .filter(|k| x.get(*k) != y.get(*k))
            .cloned()
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect(),
        _ => vec!["config".into()],
    }
}

/// Why `b` (from `b_name`) cannot join `a` (from `a_name`): the first difference in what fixes the
/// records (suite, plan, matrix, revision, Embree), or `None`.
fn mismatch(a: &RunFile, a_name: &str, b: &RunFile, b_name: &str) -> Option<String> {
    if a.suite != b.suite {
        return Some(format!(
            "suite {:?} in {b_name} differs from {:?} in {a_name}",
            b.suite, a.suite
        ));
    }
    if a.machine.git_revision != b.machine.git_revision {
        return Some(format!(
            "revision {} in {b_name} differs from {} in {a_name}: shards must come from one build",
            b.machine.git_revision.as_deref().unwrap_or("unknown"),
            a.machine.git_revision.as_deref().unwrap_or("unknown")
        ));
    }
    if a.config != b.config {
        let keys = config_diff(&a.config, &b.config);
        return Some(format!(
            "the plan in {b_name} differs from {a_name} in: {}",
            keys.join(", ")
        ));
    }
    if a.matrix != b.matrix {
        return Some(format!("the matrix in {b_name} differs from {a_name}"));
    }
    if a.embree.version != b.embree.version || a.embree.isa != b.embree.isa {
        return Some(format!(
            "Embree {} ({}) in {b_name} differs from Embree {} ({}) in {a_name}",
            b.embree.version, b.embree.isa, a.embree.version, a.embree.isa
        ));
    }
    None
}

/// Whether `old` (read from `path`) can be continued by a run that would start as `fresh`.
pub fn check_resumable(old: &RunFile, fresh: &RunFile, path: &Path) -> Result<()> {
    let name = path.display().to_string();
    if let Some(why) = mismatch(old, &name, fresh, "this run") {
        bail!("cannot resume {name}: {why}; delete it or choose another --out");
    }
    if old.shard != fresh.shard {
        bail!(
            "cannot resume {name}: it holds shard {}, this run is shard {}",
            old.shard.map_or("all".to_string(), |s| s.to_string()),
            fresh.shard.map_or("all".to_string(), |s| s.to_string())
        );
    }
    if !old.merged_from.is_empty() {
        bail!("cannot resume {name}: it is a merged file");
    }
    Ok(())
}

/// Join `files` into one results file.
pub fn merge(files: &[(String, RunFile)]) -> Result<RunFile> {
    let Some((first_name, first)) = files.first() else {
        bail!("merge: no files given");
    };
    let plan: Plan = serde_json::from_value(first.config.clone())
        .with_context(|| format!("{first_name}: its config is not a plan of this binary"))?;
    let count = first.shard.map_or(1, |s| s.count);
    let mut seen: Vec<(usize, &str)> = Vec::new();
    for (name, f) in files {
        if let Some(why) = mismatch(first, first_name, f, name) {
            bail!("merge refused: {why}");
        }
        if !f.merged_from.is_empty() {
            bail!("merge refused: {name} is itself a merged file");
        }
        let k = match f.shard {
            Some(s) if s.count == count => s.index,
            None if count == 1 => 1,
            other => bail!(
                "merge refused: {name} holds shard {} but {first_name} holds {} (shards of one split only)",
                other.map_or("all".to_string(), |s| s.to_string()),
                first.shard.map_or("all".to_string(), |s| s.to_string()),
            ),
        };
        if let Some((_, other)) = seen.iter().find(|(i, _)| *i == k) {
            bail!("merge refused: {name} and {other} both hold shard {k}/{count}");
        }
        if !f.complete {
            bail!(
                "merge refused: {name} (shard {k}/{count}) is incomplete ({} of its units done): \
                 finish it with `run --resume` first",
                f.done_units.len()
            );
        }
        seen.push((k, name.as_str()));
    }
    let missing: Vec<String> = (1..=count)
        .filter(|k| !seen.iter().any(|(i, _)| i == k))
        .map(|k| format!("{k}/{count}"))
        .collect();
    if !missing.is_empty() {
        bail!("merge refused: shard(s) {} missing", missing.join(", "));
    }
    let mut out = first.clone();
    out.shard = None;
    out.done_units.clear();
    out.records.clear();
    out.embree_records.clear();
    out.heatmaps.clear();
    out.images.clear();
    out.merged_from.clear();
    for (name, f) in files {
        for &u in &f.done_units {
            if out.done_units.contains(&u) {
                bail!("merge refused: unit {u} appears in two files (second: {name})");
            }
        }
        out.done_units.extend(&f.done_units);
        out.records.extend(f.records.iter().cloned());
        out.embree_records.extend(f.embree_records.iter().cloned());
        out.heatmaps.extend(f.heatmaps.iter().cloned());
        out.images.extend(f.images.iter().cloned());
        out.merged_from.push(MergedShard {
            shard: f.shard,
            host: f.machine.host.clone(),
            date: f.machine.date.clone(),
            file: name.clone(),
        });
    }
    let all = out.matrix.len();
    out.done_units.sort_unstable();
    if out.done_units.len() != all || out.done_units.iter().enumerate().any(|(i, &u)| i != u) {
        bail!(
            "merge refused: the shards hold {} of the matrix's {all} units",
            out.done_units.len()
        );
    }
    out.complete = true;
    derive::normalise(&mut out, &plan);
    Ok(out)
}

/// Run `merge`.
pub fn main(a: MergeArgs) -> Result<()> {
    let files: Vec<(String, RunFile)> = a
        .files
        .iter()
        .map(|p| Ok((p.display().to_string(), read_run_file(p)?)))
        .collect::<Result<_>>()?;
    let out = merge(&files)?;
    results::write_json_atomic(&a.out, &out)?;
    eprintln!(
        "merged {} shard file(s): {} units, {} records, {} Embree rows → {}",
        files.len(),
        out.done_units.len(),
        out.records.len(),
        out.embree_records.len(),
        a.out.display()
    );
    Ok(())
}
