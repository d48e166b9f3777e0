//! Build a structure spec over a scene (OBJ path or procedural spec) and print build time,
//! statistics and the validate() verdict: `cargo run --release --example accel_stats -- SCENE SPEC...`.

use accel_core::registry::build_spec;
use accel_core::{AccelSpec, Scene};
use std::sync::Arc;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some((scene_arg, specs)) = args.split_first() else {
        eprintln!("usage: accel_stats SCENE SPEC...");
        std::process::exit(2);
    };
    let scene: Scene = if std::path::Path::new(scene_arg).exists() {
        accel_core::obj::load_obj(std::path::Path::new(scene_arg)).expect("load")
    } else {
        accel_core::procedural::generate(scene_arg).expect("procedural spec")
    };
    let scene = Arc::new(scene);
    for s in specs {
        let spec: AccelSpec = s.parse().expect("spec");
        let t = Instant::now();
        match build_spec(&spec, scene.clone()) {
            Ok(a) => {
                let dt = t.elapsed().as_secs_f64();
                println!("{s}: built in {dt:.3} s: {:?}", a.stats());
                if std::env::var_os("VALIDATE").is_some() {
                    println!("  validate: {:?}", a.validate());
                }
            }
            Err(e) => println!("{s}: {e}"),
        }
    }
}
