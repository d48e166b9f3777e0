//! What the oracle's integration tests share: the scenes and rays with known answers, the
//! per-ray comparison of two tracers, and [`Version`], what a test needs to know about one Embree
//! version beyond the wrapper's generic API, with [`for_each_version!`] to run one generic test
//! on Embree 4 and on Embree 3.
//!
//! Embree 3 tests print `SKIP: ...` and return when libembree3 is absent, unless
//! `ACCEL_BENCH_REQUIRE_EMBREE3` is set (CI sets it: `.ci/run` runs setup.sh, which installs
//! libembree3-3), in which case a missing library fails them.
#![allow(dead_code, unused_macros)] // each test crate uses its own subset

use accel_core::accel::{par_intersect, par_occluded};
use accel_core::rays::RaySet;
use accel_core::{Accel, DynAccel, NoCounters, Ray, Scene, Vec3};
use oracle::compare::{compare_any, compare_closest, Comparison, Tolerance};
use oracle::embree::{abi as abi4, Embree4, EmbreeConfig, EmbreeError, Quality};
use oracle::embree3::{abi as abi3, Embree3Error, Embree3Lib};
use oracle::rtc::{Device, EmbreeApi};
use std::path::PathBuf;
use std::sync::Arc;

/// The variable that turns a missing Embree 3 from a skip into a failure.
pub const REQUIRE: &str = "ACCEL_BENCH_REQUIRE_EMBREE3";
/// What guard bytes are filled with before a query.
pub const SENTINEL: u8 = 0xA5;
/// What an instance field is preset to before a query that must overwrite it.
pub const MARK: u32 = 0x1234_5678;

/// Instantiate generic test functions `fn name<A: Version>()` as `embree4::name` and
/// `embree3::name`.
macro_rules! for_each_version {
    ($($test:ident),* $(,)?) => {
        mod embree4 {
            $(
                #[test]
                fn $test() {
                    super::$test::<oracle::embree::Embree4>()
                }
            )*
        }
        mod embree3 {
            $(
                #[test]
                fn $test() {
                    super::$test::<oracle::embree3::Embree3Lib>()
                }
            )*
        }
    };
}

/// One Embree version as the tests see it.
pub trait Version: EmbreeApi {
    /// The [`Accel`] names of its fast and robust scenes.
    const NAMES: [&'static str; 2];
    /// Whether `rtcIntersect16`/`rtcOccluded16` at `isa=avx2` leave an inactive lane alone.
    /// Embree 3.13.5 runs 16 lanes as two 8-wide halves there and writes the inactive lane's
    /// result (Embree 4.4 does not; 4 and 8 lanes are left alone by both). The wrapper never
    /// reads an inactive lane, so only the guard matters there.
    const KEEPS_INACTIVE_LANES_16: bool;
    /// The process's library, or `None` after a visible skip.
    fn library(test: &str) -> Option<Arc<Self>>;
    /// The wrapper's shared error inside this version's error, if it is one.
    fn embree_error(e: &Self::Error) -> Option<&EmbreeError>;
    /// A query context whose guard bytes (if it has any) hold [`SENTINEL`].
    fn sentinel_context() -> Self::Context;
    /// The guard bytes after a query context (Embree 4 passes none: its arguments are null).
    fn context_guard(c: &Self::Context) -> &[u8];
    /// The `instPrimID` slots of a hit (Embree 4.3+; Embree 3's `RTCHit` has none).
    fn inst_prim_ids(h: &mut Self::Hit1) -> &mut [u32];
    /// The `instPrimID` arrays of a packet hit, one per instance level (Embree 4.3+ only).
    fn inst_prim_ids_n<const N: usize>(h: &mut Self::HitN<N>) -> &mut [[u32; N]];
}

impl Version for Embree4 {
    const NAMES: [&'static str; 2] = ["embree", "embree-robust"];
    const KEEPS_INACTIVE_LANES_16: bool = true;
    fn library(_test: &str) -> Option<Arc<Self>> {
        Some(Embree4::default_library().expect("the linked Embree 4"))
    }
    fn embree_error(e: &EmbreeError) -> Option<&EmbreeError> {
        Some(e)
    }
    fn sentinel_context() -> abi4::DefaultArguments {
        abi4::DefaultArguments
    }
    fn context_guard(_c: &abi4::DefaultArguments) -> &[u8] {
        &[]
    }
    fn inst_prim_ids(h: &mut abi4::Hit1) -> &mut [u32] {
        &mut h.inst_prim_id
    }
    fn inst_prim_ids_n<const N: usize>(h: &mut abi4::HitN<N>) -> &mut [[u32; N]] {
        &mut h.inst_prim_id
    }
}

impl Version for Embree3Lib {
    const NAMES: [&'static str; 2] = ["embree3", "embree3-robust"];
    const KEEPS_INACTIVE_LANES_16: bool = false;
    fn library(test: &str) -> Option<Arc<Self>> {
        match Embree3Lib::system() {
            Ok(lib) => Some(lib),
            Err(e) if std::env::var_os(REQUIRE).is_none() => {
                eprintln!("SKIP: {test}: {e} ({REQUIRE} unset)");
                None
            }
            Err(e) => panic!("{test}: {e}, and {REQUIRE} is set"),
        }
    }
    fn embree_error(e: &Embree3Error) -> Option<&EmbreeError> {
        match e {
            Embree3Error::Embree(e) => Some(e),
            _ => None,
        }
    }
    fn sentinel_context() -> abi3::PaddedContext {
        abi3::PaddedContext {
            context: abi3::IntersectContext::new(),
            guard: [SENTINEL; abi3::GUARD_1],
        }
    }
    fn context_guard(c: &abi3::PaddedContext) -> &[u8] {
        &c.guard
    }
    fn inst_prim_ids(_h: &mut abi3::Hit1) -> &mut [u32] {
        &mut []
    }
    fn inst_prim_ids_n<const N: usize>(_h: &mut abi3::HitN<N>) -> &mut [[u32; N]] {
        &mut []
    }
}

/// A device of version `A` with `config`, or `None` after a visible skip.
pub fn device<A: Version>(test: &str, config: &EmbreeConfig) -> Option<Device<A>> {
    let lib = A::library(test)?;
    Some(
        Device::with_library(lib, config)
            .unwrap_or_else(|e| panic!("{test}: device with {config:?}: {e}")),
    )
}

/// The config most tests use: `isa=avx2`, one thread, high quality, fast mode.
pub fn high() -> EmbreeConfig {
    EmbreeConfig {
        isa: "avx2".into(),
        threads: 1,
        quality: Quality::High,
        robust: false,
    }
}

/// Two unit quads facing +z: tris 0, 1 at z = 0 and tris 2, 3 at z = -1.
pub fn two_quads() -> Scene {
    let mut p = Vec::new();
    for z in [0.0, -1.0] {
        p.extend([
            Vec3::new(0.0, 0.0, z),
            Vec3::new(1.0, 0.0, z),
            Vec3::new(1.0, 1.0, z),
            Vec3::new(0.0, 1.0, z),
        ]);
    }
    Scene::new(
        "two-quads",
        p,
        vec![[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]],
    )
    .unwrap()
}

/// An `n`×`n` grid of unit quads at z = 0 (a BVH of more than a few nodes).
pub fn grid(n: u32) -> Scene {
    let p: Vec<Vec3> = (0..=n)
        .flat_map(|j| (0..=n).map(move |i| Vec3::new(i as f32, j as f32, 0.0)))
        .collect();
    let t: Vec<[u32; 3]> = (0..n)
        .flat_map(|j| {
            (0..n).flat_map(move |i| {
                let a = j * (n + 1) + i;
                [[a, a + 1, a + n + 2], [a, a + n + 2, a + n + 1]]
            })
        })
        .collect();
    Scene::new("grid", p, t).unwrap()
}

/// A ray from (x, y, z) along (0, 0, dz) over `[0, inf]`.
pub fn vertical(x: f32, y: f32, z: f32, dz: f32) -> Ray {
    Ray::new(
        Vec3::new(x, y, z),
        Vec3::new(0.0, 0.0, dz),
        0.0,
        f32::INFINITY,
    )
}

/// A ray straight down at (x, y) from z = 1.
pub fn down(x: f32, y: f32) -> Ray {
    vertical(x, y, 1.0, -1.0)
}

/// Equal within a few ulps (Embree's t is not exact: 0.99999994 for 1 with AVX2).
pub fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 4.0 * f32::EPSILON * b.abs().max(1.0)
}

/// Embree's t for the rays of [`down`] onto z = 0 is 1 within an ulp or two.
pub fn near1(t: f32) -> bool {
    (t - 1.0).abs() <= 4.0 * f32::EPSILON
}

/// Known answers on [`two_quads`] through the [`Accel`] trait, for any Embree.
pub fn check_known_answers<A: Accel>(s: &A, tag: &str) {
    // Triangle 0 (v0=(0,0), v1=(1,0), v2=(1,1)): (0.75, 0.25) = 0.25 v0 + 0.5 v1 + 0.25 v2.
    // Triangle 1 (v0=(0,0), v1=(1,1), v2=(0,1)): (0.25, 0.75) = 0.25 v0 + 0.25 v1 + 0.5 v2.
    // With t_min past the front quad: the back quad's triangle 2 at t = 2.
    let mut r = down(0.75, 0.25);
    r.t_min = 1.5;
    for (ray, prim, t, u, v) in [
        (down(0.75, 0.25), 0, 1.0, 0.5, 0.25),
        (down(0.25, 0.75), 1, 1.0, 0.25, 0.5),
        (r, 2, 2.0, 0.5, 0.25),
    ] {
        let h = s
            .intersect(&ray, &mut NoCounters)
            .unwrap_or_else(|| panic!("{tag}: no hit on tri {prim}"));
        assert_eq!(h.prim, prim, "{tag}");
        assert!(
            close(h.t, t) && close(h.u, u) && close(h.v, v),
            "{tag}: {h:?}"
        );
    }
    // Misses: outside, pointing away, t_max short of the first quad, t_min past both.
    assert_eq!(s.intersect(&down(1.5, 0.5), &mut NoCounters), None, "{tag}");
    let away = vertical(0.5, 0.25, 1.0, 1.0);
    assert_eq!(s.intersect(&away, &mut NoCounters), None, "{tag}");
    let mut short = down(0.75, 0.25);
    short.t_max = 0.5;
    assert_eq!(s.intersect(&short, &mut NoCounters), None, "{tag}");
    let mut beyond = down(0.75, 0.25);
    beyond.t_min = 2.5;
    assert_eq!(s.intersect(&beyond, &mut NoCounters), None, "{tag}");
    // Back faces are hit too (no culling): from below.
    let up = vertical(0.75, 0.25, -2.0, 1.0);
    let h = s.intersect(&up, &mut NoCounters).expect("back face");
    assert!(h.prim == 2 && close(h.t, 1.0), "{tag}: {h:?}");
    // Any-hit.
    assert!(s.occluded(&down(0.75, 0.25), &mut NoCounters), "{tag}");
    assert!(s.occluded(&down(0.5, 0.2), &mut NoCounters), "{tag}");
    assert!(!s.occluded(&short, &mut NoCounters), "{tag}");
    assert!(!s.occluded(&down(1.5, 0.5), &mut NoCounters), "{tag}");
    assert!(!s.occluded(&down(-0.5, 0.2), &mut NoCounters), "{tag}");
    assert!(s.occluded(&r, &mut NoCounters), "{tag}");
}

/// A scene of `../shared/scenes` (the tests need that folder beside the repository).
pub fn shared_scene(name: &str) -> Scene {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/scenes")
        .join(name);
    assert!(
        p.exists(),
        "shared scene {} is missing: tests need ../shared/scenes beside the repository",
        p.display()
    );
    accel_core::obj::load_obj(&p).unwrap_or_else(|e| panic!("{e}"))
}

/// `ours` against `theirs` on `rays`: any-hit or closest-hit as the set asks, with the scene's
/// default tolerance.
pub fn compare(
    name: &str,
    scene: &Scene,
    rays: &RaySet,
    ours: &dyn DynAccel,
    theirs: &dyn DynAccel,
) -> Comparison {
    if rays.any_hit {
        compare_any(
            name,
            &rays.rays,
            &par_occluded(ours, &rays.rays),
            &par_occluded(theirs, &rays.rays),
        )
    } else {
        compare_closest(
            name,
            scene,
            &rays.rays,
            &par_intersect(ours, &rays.rays),
            &par_intersect(theirs, &rays.rays),
            &Tolerance::for_scene(scene),
        )
    }
}
