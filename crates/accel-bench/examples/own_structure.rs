//! A structure of one's own, validated and fuzzed through the harness as a library
//! ([`accel_bench::api`]): a flat list of boxes, each over a run of consecutive triangles tested by
//! brute force with accel-core's kernels. `cargo run --release -p accel-bench --example
//! own_structure` prints its verdict table against Embree (fast, robust) and brute force, then a
//! short fuzz run; it exits non-zero when the structure disagrees with brute force.

use accel_bench::api;
use accel_core::accel::{Accel, BuildStats, Counters};
use accel_core::conservative::fat_width;
use accel_core::geom::RayBoxData;
use accel_core::kernel::{Kernel, KernelKind, MollerTrumbore, Watertight};
use accel_core::registry::StructureInfo;
use accel_core::spec::{parse_kernel, parse_value, SpecError};
use accel_core::{Aabb, DynAccel, Hit, Ray, Scene, Vec3};
use std::marker::PhantomData;
use std::sync::Arc;

/// Triangles per box by default.
const DEFAULT_LEAF: usize = 16;

/// A flat list of boxes over runs of `leaf` consecutive triangles (box `i` holds triangles
/// `i*leaf ..`), each box enlarged by the scene's fat-cell width so that no hit the kernel
/// accepts a few ulps outside a triangle is culled: the same answers as brute force, bit for bit.
pub struct BoxList<K: Kernel> {
    tris: Vec<[Vec3; 3]>,
    boxes: Vec<Aabb>,
    leaf: usize,
    _k: PhantomData<K>,
}

impl<K: Kernel> BoxList<K> {
    /// Build over `scene` with `leaf` triangles per box.
    pub fn new(scene: &Scene, leaf: usize) -> Self {
        let tris = scene.triangle_soup();
        let fat = fat_width(&scene.bounds());
        let boxes = tris
            .chunks(leaf)
            .map(|c| {
                let b = Aabb::from_points(c.iter().flatten());
                Aabb::new(b.min - Vec3::splat(fat), b.max + Vec3::splat(fat))
            })
            .collect();
        BoxList {
            tris,
            boxes,
            leaf,
            _k: PhantomData,
        }
    }
}

impl<K: Kernel> Accel for BoxList<K> {
    fn name(&self) -> String {
        "boxlist".into()
    }
    fn params(&self) -> serde_json::Value {
        serde_json::json!({ "kernel": K::NAME, "leaf": self.leaf })
    }
    fn intersect<C: Counters>(&self, ray: &Ray, c: &mut C) -> Option<Hit> {
        let pre = K::prepare(ray);
        let rb = RayBoxData::new(ray);
        let mut best: Option<Hit> = None;
        // Boxes in order, triangles in order inside each: increasing ids, as brute force visits
        // them, so equal-t ties resolve alike. Boxes are culled in space only (no t pruning).
        for (i, b) in self.boxes.iter().enumerate() {
            c.node();
            if rb.clip(b, f32::NEG_INFINITY, f32::INFINITY).is_none() {
                continue;
            }
            c.leaf();
            let start = i * self.leaf;
            for (j, tri) in self.tris[start..(start + self.leaf).min(self.tris.len())]
                .iter()
                .enumerate()
            {
                c.prim();
                let t_max = best.map_or(ray.t_max, |h| h.t);
                if let Some((t, u, v)) = K::intersect(&pre, tri, ray.t_min, t_max) {
                    if best.is_none_or(|h| t < h.t) {
                        best = Some(Hit {
                            t,
                            prim: (start + j) as u32,
                            u,
                            v,
                        });
                    }
                }
            }
        }
        best
    }
    fn occluded<C: Counters>(&self, ray: &Ray, c: &mut C) -> bool {
        let pre = K::prepare(ray);
        let rb = RayBoxData::new(ray);
        self.boxes.iter().enumerate().any(|(i, b)| {
            c.node();
            rb.clip(b, f32::NEG_INFINITY, f32::INFINITY).is_some() && {
                let start = i * self.leaf;
                self.tris[start..(start + self.leaf).min(self.tris.len())]
                    .iter()
                    .any(|tri| {
                        c.prim();
                        K::intersect(&pre, tri, ray.t_min, ray.t_max).is_some()
                    })
            }
        })
    }
    fn stats(&self) -> BuildStats {
        BuildStats {
            nodes: self.boxes.len() as u64,
            leaves: self.boxes.len() as u64,
            references: self.tris.len() as u64,
            bytes: (std::mem::size_of_val(self.boxes.as_slice())
                + std::mem::size_of_val(self.tris.as_slice())) as u64,
            max_depth: 1,
            mean_leaf_depth: 1.0,
            ..BuildStats::default()
        }
    }
    fn validate(&self) -> Result<(), String> {
        for (i, b) in self.boxes.iter().enumerate() {
            let start = i * self.leaf;
            for t in &self.tris[start..(start + self.leaf).min(self.tris.len())] {
                if !t.iter().all(|p| b.contains(*p)) {
                    return Err(format!("box {i} does not hold its triangles"));
                }
            }
        }
        Ok(())
    }
}

/// The builder the harness calls for spec `boxlist[:kernel=mt|watertight,leaf=N]`.
fn build_boxlist(
    scene: Arc<Scene>,
    pairs: &[(String, String)],
) -> Result<Box<dyn DynAccel>, SpecError> {
    let (mut kernel, mut leaf) = (KernelKind::default(), DEFAULT_LEAF);
    for (k, v) in pairs {
        let bad = |reason: String| SpecError::BadValue {
            structure: "boxlist".into(),
            key: k.clone(),
            value: v.clone(),
            reason,
        };
        match k.as_str() {
            "kernel" => kernel = parse_kernel(v).map_err(bad)?,
            "leaf" => {
                leaf = parse_value::<usize>(v, "integer >= 1").map_err(bad)?;
                if leaf == 0 {
                    return Err(bad("expected integer >= 1".into()));
                }
            }
            _ => {
                return Err(SpecError::UnknownKey {
                    structure: "boxlist".into(),
                    key: k.clone(),
                    valid: "kernel=mt|watertight, leaf=N".into(),
                })
            }
        }
    }
    Ok(match kernel {
        KernelKind::MollerTrumbore => Box::new(BoxList::<MollerTrumbore>::new(&scene, leaf)),
        KernelKind::Watertight => Box::new(BoxList::<Watertight>::new(&scene, leaf)),
    })
}

/// The registry entry of [`BoxList`].
pub const BOXLIST: StructureInfo = StructureInfo {
    name: "boxlist",
    about: "example: flat list of boxes over brute-force runs of triangles",
    keys: &[
        ("kernel", "mt|watertight"),
        ("leaf", "triangles per box, >= 1"),
    ],
    build: build_boxlist,
};

/// Validate `BoxList` on a sphere and the low-resolution bunny against Embree and brute force,
/// then fuzz it for `cases` cases (output in `out`); `Err` names the first disagreement.
pub fn demo(cases: u64, out: &std::path::Path) -> anyhow::Result<()> {
    // Registering makes `boxlist` a spec like `kdtree` for fuzz, run and stress; a second call
    // (the test calls demo more than once) finds it already there.
    match api::register(BOXLIST) {
        Ok(()) | Err(SpecError::Duplicate { .. }) => {}
        Err(e) => return Err(e.into()),
    }
    let opts = api::CheckOptions {
        bruteforce: true,
        ..api::CheckOptions::default()
    };
    for scene_arg in ["sphere:tris=3000", "bunny_lowres"] {
        let scene = api::scene(scene_arg)?;
        for kind in ["primary", "diffuse", "shadow"] {
            let rays = api::rays(&scene, kind, 2000, 1)?;
            // A structure built by hand, handed over as it is (any `Accel` is a `DynAccel`).
            let mine = BoxList::<Watertight>::new(&scene, DEFAULT_LEAF);
            let report = api::validate(&mine, "boxlist", &scene, &rays, &opts)?;
            report.print(&scene, &rays.rays);
            let bf = report
                .comparison("bruteforce")
                .expect("asked for brute force");
            if bf.verdicts.agree != bf.verdicts.total() || bf.max_ulp != 0 {
                anyhow::bail!("boxlist differs from brute force on {scene_arg} {kind} rays");
            }
        }
    }
    let seed = "7".to_string();
    let cases = cases.to_string();
    let out_s = out.to_string_lossy().to_string();
    let f = api::fuzz(&[
        "--accel", "boxlist", "--cases", &cases, "--seed", &seed, "--out", &out_s,
    ])?;
    let summary = f
        .summary
        .ok_or_else(|| anyhow::anyhow!("fuzz wrote no summary"))?;
    let mismatches = summary["structures"].as_object().map_or(0, |m| {
        m.values()
            .map(|s| s["mismatches"].as_u64().unwrap_or(0))
            .sum::<u64>()
    });
    println!(
        "fuzz: {} cases, {} rays, {mismatches} bit-exact mismatches of boxlist",
        summary["cases"], summary["rays"]
    );
    if mismatches > 0 {
        anyhow::bail!("fuzz found {mismatches} mismatches of boxlist");
    }
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let out = std::env::temp_dir().join("accel-bench-own-structure");
    demo(30, &out)
}
