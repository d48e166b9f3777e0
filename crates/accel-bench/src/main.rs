//! `accel-bench`: validate ray-tracing acceleration structures against Embree 4 and benchmark them.

use accel_bench::{fuzz, gate, report, run, stress, validate};

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// Reference harness for ray-tracing acceleration structures, checked against Intel Embree 4.
#[derive(Parser, Debug)]
#[command(name = "accel-bench", version, about, long_about = None)]
struct Cli {
    /// Folder with the default scene manifest (default: $ACCEL_BENCH_SCENES, then the shipped bench-scenes/).
    #[arg(long, global = true, value_name = "DIR")]
    scenes_dir: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// List the default scene set with triangle counts.
    Scenes,
    /// List the structures and their parameters.
    Structures,
    /// Trace one ray set with a structure and with Embree (fast and robust); compare ray by ray.
    Validate(validate::ValidateArgs),
    /// The default benchmark-and-validation run over the default scene set.
    Run(Box<run::RunArgs>),
    /// The numerical stress suite: adversarial cases × every structure and kernel × Embree, judged by the exact reference.
    Stress(stress::StressArgs),
    /// The CI regression gate: compare a results file with the baseline; exit 0, 1 (regressed) or 2 (bad input).
    Gate(gate::GateArgs),
    /// Join shard files of one run (`run --shard K/N`) into one results file.
    Merge(run::merge::MergeArgs),
    /// Draw SVG plots and a Markdown summary from a results file.
    Report(report::ReportArgs),
    /// Random scenes and rays: every structure bit-exact against brute force, disagreements with Embree classified by the exact reference.
    Fuzz(fuzz::FuzzArgs),
    /// Rerun a repro file written by `fuzz` and print what every tracer says.
    Replay(fuzz::repro::ReplayArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn dispatch(cli: Cli) -> Result<ExitCode> {
    let dir = scene_dir(cli.scenes_dir)?;
    match cli.command {
        Command::Scenes => {
            list_scenes(&dir)?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Structures => {
            list_structures();
            Ok(ExitCode::SUCCESS)
        }
        Command::Validate(a) => validate::main(&dir, a),
        Command::Run(a) => run::main(&dir, *a),
        Command::Gate(a) => Ok(gate::main(a)),
        Command::Merge(a) => {
            run::merge::main(a)?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Stress(a) => stress::main(a),
        Command::Fuzz(a) => fuzz::main(a),
        Command::Replay(a) => fuzz::repro::main(a),
        Command::Report(a) => {
            report::main(a)?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn scene_dir(arg: Option<PathBuf>) -> Result<PathBuf> {
    match arg {
        Some(d) => Ok(d),
        None => Ok(accel_core::catalog::default_scene_dir()),
    }
}

fn list_scenes(dir: &std::path::Path) -> Result<()> {
    let entries = accel_core::catalog::list_default(dir)?;
    println!(
        "default scene set ({}):",
        dir.join("manifest.json").display()
    );
    println!("{:<20} {:>10}  description", "name", "triangles");
    for e in entries {
        println!("{:<20} {:>10}  {}", e.name, e.triangles, e.description);
    }
    println!();
    println!("procedural generators (--scene NAME[:key=value,...]; *2d are 2-D segment scenes):");
    for g in accel_core::procedural::generators() {
        println!("  {:<12} {}  (e.g. {})", g.name, g.about, g.example);
        for (k, d) in g.keys {
            println!("      {k:<16} {d}");
        }
    }
    Ok(())
}

fn list_structures() {
    println!("structures (spec: NAME[:key=value,...]):");
    for s in accel_bench::specs::structures() {
        let peer = if accel_bench::specs::is_peer(s.name) {
            " [peer: exact_contract false, compared by tolerance]"
        } else {
            ""
        };
        println!("  {:<12} {}{peer}", s.name, s.about);
        for (k, d) in s.keys {
            println!("      {k:<16} {d}");
        }
    }
    println!(
        "  {:<12} Intel Embree 4 (fast mode), reference only",
        "embree"
    );
    println!(
        "  {:<12} Intel Embree 4 (robust mode), reference only",
        "embree-robust"
    );
    println!(
        "  {:<12} exact arithmetic (closed triangles, exact t rounded to f32), reference only: validate/run --exact",
        "exact"
    );
}
