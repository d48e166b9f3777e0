//! Debian's Embree 3 as a second oracle (issue #13): both Embrees in one process, each answering
//! with its own version; known answers, packets and the memory monitor; guard bytes after every
//! Embree 3 struct; brute force against Embree 3 fast and robust on procedural scenes and meshes
//! of ../shared/scenes; and a missing library reported as unavailable.
//!
//! Without libembree3 every test here but the "unavailable" one prints `SKIP: ...` and returns,
//! unless `ACCEL_BENCH_REQUIRE_EMBREE3` is set (CI sets it: `.ci/run` runs setup.sh, which
//! installs libembree3-3), in which case a missing library fails them.

use accel_core::accel::{par_intersect, par_occluded};
use accel_core::rays::{generate, RayKind};
use accel_core::structures::bruteforce::{BruteForce, BruteForceParams};
use accel_core::{Accel, Build, NoCounters, Ray, Scene, Vec3, Watertight};
use oracle::compare::{compare_any, compare_closest, Comparison, Tolerance};
use oracle::embree::{EmbreeConfig, EmbreeDevice, EmbreeScene, Quality};
use oracle::embree3::abi::{
    IntersectContext, PaddedContext, PaddedRay1, PaddedRayHit1, PaddedRayN, RayHitN, ValidN,
    GUARD_1, GUARD_N, INVALID_ID,
};
use oracle::embree3::{Embree3Device, Embree3Error, Embree3Lib, Embree3Scene};
use std::path::PathBuf;
use std::sync::Arc;

const REQUIRE: &str = "ACCEL_BENCH_REQUIRE_EMBREE3";

/// The Embree 3 device, or `None` after a visible skip when the library is absent and
/// `ACCEL_BENCH_REQUIRE_EMBREE3` is unset.
fn device3(test: &str, isa: &str) -> Option<Embree3Device> {
    match Embree3Lib::system() {
        Ok(lib) => Some(
            Embree3Device::with_library(
                lib,
                &EmbreeConfig {
                    isa: isa.into(),
                    threads: 1,
                    quality: Quality::High,
                    robust: false,
                },
            )
            .expect("Embree 3 device"),
        ),
        Err(e) if std::env::var_os(REQUIRE).is_none() => {
            eprintln!("SKIP: {test}: {e} ({REQUIRE} unset)");
            None
        }
        Err(e) => panic!("{test}: {e}, and {REQUIRE} is set"),
    }
}

fn device4() -> EmbreeDevice {
    EmbreeDevice::new(&EmbreeConfig::default()).expect("Embree 4 device")
}

/// Two unit quads facing +z: tris 0, 1 at z = 0 and tris 2, 3 at z = -1.
fn two_quads() -> Scene {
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

fn down(x: f32, y: f32) -> Ray {
    Ray::new(
        Vec3::new(x, y, 1.0),
        Vec3::new(0.0, 0.0, -1.0),
        0.0,
        f32::INFINITY,
    )
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 4.0 * f32::EPSILON * b.abs().max(1.0)
}

/// Known answers on [`two_quads`] through the [`Accel`] trait, for any Embree.
fn check_known_answers<A: Accel>(s: &A, tag: &str) {
    let h = s
        .intersect(&down(0.75, 0.25), &mut NoCounters)
        .unwrap_or_else(|| panic!("{tag}: no hit on tri 0"));
    assert_eq!(h.prim, 0, "{tag}");
    assert!(
        close(h.t, 1.0) && close(h.u, 0.5) && close(h.v, 0.25),
        "{tag}: {h:?}"
    );
    let h = s
        .intersect(&down(0.25, 0.75), &mut NoCounters)
        .unwrap_or_else(|| panic!("{tag}: no hit on tri 1"));
    assert_eq!(h.prim, 1, "{tag}");
    assert!(close(h.u, 0.25) && close(h.v, 0.5), "{tag}: {h:?}");
    // Beyond the first quad's interval: t_max = 0.5 stops before z = 0.
    let mut r = down(0.75, 0.25);
    r.t_max = 0.5;
    assert!(s.intersect(&r, &mut NoCounters).is_none(), "{tag}");
    // Starting past the first quad: the second one at t = 2.
    r.t_min = 1.5;
    r.t_max = f32::INFINITY;
    let h = s.intersect(&r, &mut NoCounters).expect("hit tri 2");
    assert_eq!(h.prim, 2, "{tag}");
    assert!(close(h.t, 2.0), "{tag}: {h:?}");
    // A miss, and any-hit on both sides.
    assert!(
        s.intersect(&down(1.5, 0.5), &mut NoCounters).is_none(),
        "{tag}"
    );
    assert!(s.occluded(&down(0.5, 0.2), &mut NoCounters), "{tag}");
    assert!(!s.occluded(&down(-0.5, 0.2), &mut NoCounters), "{tag}");
}

#[test]
fn both_embrees_in_one_process_each_with_its_own_version() {
    let Some(d3) = device3("both_embrees", "avx2") else {
        return;
    };
    let d4 = device4();
    let v3 = d3.version();
    let v4 = d4.version();
    assert_eq!((v3.major, v3.minor), (3, 13), "Embree 3 reports {v3}");
    assert_eq!((v4.major, v4.minor), (4, 4), "Embree 4 reports {v4}");
    let scene = two_quads();
    // Interleaved: a scene of each, queried alternately, on both qualities and modes.
    for robust in [false, true] {
        for q in Quality::ALL {
            let s3 = Embree3Scene::build(&d3, &scene, q, robust).unwrap();
            let s4 = EmbreeScene::build(&d4, &scene, q, robust).unwrap();
            check_known_answers(&s3, &format!("embree3 {q} robust={robust}"));
            check_known_answers(&s4, &format!("embree4 {q} robust={robust}"));
            assert_eq!(
                Accel::name(&s3),
                if robust { "embree3-robust" } else { "embree3" }
            );
            assert_eq!(s3.params()["version"], v3.to_string());
            assert_eq!(s4.params()["version"], v4.to_string());
        }
    }
    // Each library's memory monitor sees its own builds only: an Embree 3 build that called
    // into Embree 4 (or the reverse) would show on the other device.
    let grid = {
        let n = 32u32;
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
    };
    let (m3, m4) = (d3.memory_bytes(), d4.memory_bytes());
    let s3 = Embree3Scene::build(&d3, &grid, Quality::Medium, false).unwrap();
    assert!(s3.build_bytes() > 0 && d3.memory_bytes() > m3);
    assert_eq!(
        d4.memory_bytes(),
        m4,
        "an Embree 3 build allocated on the Embree 4 device"
    );
    let s4 = EmbreeScene::build(&d4, &grid, Quality::Medium, false).unwrap();
    assert!(s4.build_bytes() > 0 && d4.memory_bytes() > m4);
    assert_eq!(
        d3.memory_bytes(),
        m3 + s3.build_bytes(),
        "an Embree 4 build allocated on Embree 3's"
    );
    drop((s3, s4));
    // The resolved entry points live in libembree3; the linked ones in libembree4.
    let lib = Embree3Lib::system().unwrap();
    for (name, file) in lib.entry_point_files() {
        let file = file.unwrap_or_else(|| panic!("{name}: dladdr found no object"));
        assert!(
            file.contains("libembree3") && !file.contains("libembree4"),
            "{name} resolved to {file}"
        );
    }
    let linked = oracle::embree3::defining_file(embree4_sys::rtcIntersect1 as *const () as usize)
        .expect("dladdr of the linked rtcIntersect1");
    assert!(
        linked.contains("libembree4"),
        "linked rtcIntersect1 is in {linked}"
    );
    // The version still reads back per library after both have built scenes.
    assert_eq!(d3.version(), v3);
    assert_eq!(
        Embree3Device::new(&EmbreeConfig::default())
            .unwrap()
            .version_string(),
        v3.to_string()
    );
    assert_eq!(device4().version(), v4);
    assert!(d3.library_path().contains("libembree3"));
    assert_eq!(d3.config_string(), "isa=avx2,threads=1");
}

#[test]
fn memory_monitor_counts_the_build() {
    let Some(d3) = device3("memory_monitor", "avx2") else {
        return;
    };
    let n = 64u32;
    let mut p = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            p.push(Vec3::new(i as f32, j as f32, 0.0));
        }
    }
    let mut t = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            t.push([a, a + 1, a + n + 2]);
            t.push([a, a + n + 2, a + n + 1]);
        }
    }
    let scene = Scene::new("grid", p, t).unwrap();
    let before = d3.memory_bytes();
    let s = Embree3Scene::build(&d3, &scene, Quality::Medium, false).unwrap();
    assert!(s.build_bytes() > 0, "memory monitor saw no allocation");
    assert!(s.info().build_peak_bytes >= s.build_bytes());
    assert!(d3.memory_bytes() >= before + s.build_bytes());
    assert_eq!(Accel::stats(&s).bytes, s.build_bytes());
    assert!(s.build_seconds() >= 0.0);
    let held = d3.memory_bytes();
    drop(s);
    assert!(
        d3.memory_bytes() < held,
        "releasing the scene freed nothing"
    );
}

/// Deterministic rays from above the quads towards a wider area (hits on both quads, misses).
fn rays(count: usize) -> Vec<Ray> {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    (0..count)
        .map(|_| {
            let o = Vec3::new(next() * 1.2 - 0.1, next() * 1.2 - 0.1, 1.0);
            let target = Vec3::new(next() * 2.0 - 0.5, next() * 2.0 - 0.5, -0.5);
            Ray::new(o, target - o, 0.0, f32::INFINITY)
        })
        .collect()
}

#[test]
fn packets_agree_with_single_rays() {
    let Some(d3) = device3("packets", "avx2") else {
        return;
    };
    let scene = two_quads();
    let s = Embree3Scene::build(&d3, &scene, Quality::High, false).unwrap();
    let rs = rays(1001); // a tail packet with inactive lanes
    let single: Vec<_> = rs.iter().map(|r| s.intersect1(r)).collect();
    let single_occ: Vec<_> = rs.iter().map(|r| s.occluded1(r)).collect();
    let hits = single.iter().filter(|h| h.is_some()).count();
    assert!(
        hits > 100 && hits < 1000,
        "{hits} hits: the set must mix hits and misses"
    );
    for w in [4, 8, 16] {
        let mut out = vec![None; rs.len()];
        s.intersect_packets(&rs, w, &mut out).unwrap();
        for (i, (a, b)) in single.iter().zip(&out).enumerate() {
            match (a, b) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    assert_eq!(a.prim, b.prim, "width {w} ray {i}");
                    assert!(close(a.t, b.t), "width {w} ray {i}: {a:?} {b:?}");
                }
                _ => panic!("width {w} ray {i}: {a:?} vs {b:?}"),
            }
        }
        let mut occ = vec![false; rs.len()];
        s.occluded_packets(&rs, w, &mut occ).unwrap();
        assert_eq!(occ, single_occ, "width {w}");
    }
    let mut out = vec![None; rs.len()];
    assert!(s.intersect_packets(&rs, 5, &mut out).is_err());
    assert!(s.intersect_packets(&rs, 8, &mut out[1..]).is_err());
}

#[test]
fn version_and_isa_checks() {
    let Some(_) = device3("version_and_isa", "avx2") else {
        return;
    };
    let lib = Embree3Lib::system().unwrap();
    let bad = Embree3Device::with_library(
        lib.clone(),
        &EmbreeConfig {
            isa: "avx3".into(),
            ..EmbreeConfig::default()
        },
    )
    .unwrap_err();
    assert!(matches!(bad, Embree3Error::Embree(_)), "{bad:?}");
    assert!(bad.to_string().contains("avx3"), "{bad}");
    // Each supported ISA the CPU has makes a device (pinned in the config string).
    for isa in oracle::embree::ISAS {
        if oracle::embree::check_isa(isa).is_ok() {
            let d = Embree3Device::with_library(
                lib.clone(),
                &EmbreeConfig {
                    isa: isa.to_string(),
                    threads: 2,
                    ..EmbreeConfig::default()
                },
            )
            .unwrap_or_else(|e| panic!("{isa}: {e}"));
            assert_eq!(d.config_string(), format!("isa={isa},threads=2"));
            assert_eq!((d.isa(), d.threads()), (*isa, 2));
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Guard bytes after every Embree 3 struct
// ---------------------------------------------------------------------------------------------

const SENTINEL: u8 = 0xA5;

fn ray1(r: &Ray) -> oracle::embree3::abi::Ray1 {
    oracle::embree3::abi::Ray1 {
        org_x: r.org.x,
        org_y: r.org.y,
        org_z: r.org.z,
        tnear: r.t_min,
        dir_x: r.dir.x,
        dir_y: r.dir.y,
        dir_z: r.dir.z,
        time: 0.0,
        tfar: r.t_max,
        mask: u32::MAX,
        id: 0,
        flags: 0,
    }
}

fn sentinel_context() -> PaddedContext {
    PaddedContext {
        context: IntersectContext::new(),
        guard: [SENTINEL; GUARD_1],
    }
}

#[test]
fn guard_bytes_after_every_embree3_struct_stay_intact() {
    let Some(d3) = device3("guard_bytes", "avx2") else {
        return;
    };
    let scene = two_quads();
    for robust in [false, true] {
        let s = Embree3Scene::build(&d3, &scene, Quality::High, robust).unwrap();
        // rtcIntersect1: hit written, guard and context guard untouched.
        let mut rh = PaddedRayHit1 {
            guard: [SENTINEL; GUARD_1],
            ..Default::default()
        };
        rh.rayhit.ray = ray1(&down(0.75, 0.25));
        rh.rayhit.hit.geom_id = INVALID_ID;
        rh.rayhit.hit.inst_id = [INVALID_ID];
        let mut ctx = sentinel_context();
        s.intersect1_raw(&mut rh, &mut ctx);
        assert_eq!(rh.rayhit.hit.geom_id, 0);
        assert_eq!(rh.rayhit.hit.prim_id, 0);
        assert!(close(rh.rayhit.ray.tfar, 1.0));
        assert_eq!(
            rh.guard, [SENTINEL; GUARD_1],
            "rtcIntersect1 wrote past RTCRayHit"
        );
        assert_eq!(ctx.guard, [SENTINEL; GUARD_1], "past RTCIntersectContext");
        // rtcOccluded1.
        let mut r = PaddedRay1 {
            ray: ray1(&down(0.5, 0.2)),
            guard: [SENTINEL; GUARD_1],
        };
        let mut ctx = sentinel_context();
        s.occluded1_raw(&mut r, &mut ctx);
        assert_eq!(r.ray.tfar, f32::NEG_INFINITY);
        assert_eq!(
            r.guard, [SENTINEL; GUARD_1],
            "rtcOccluded1 wrote past RTCRay"
        );
        assert_eq!(ctx.guard, [SENTINEL; GUARD_1]);
        // Packets 4, 8, 16 with the last lane inactive.
        check_packet::<4>(&s);
        check_packet::<8>(&s);
        check_packet::<16>(&s);
    }
}

fn check_packet<const N: usize>(s: &Embree3Scene) {
    let mut p = Box::<RayHitN<N>>::default();
    p.guard = [SENTINEL; GUARD_N];
    for i in 0..N {
        let r = down(0.3 + 0.4 * (i as f32 / N as f32), 0.1);
        p.ray.org_x[i] = r.org.x;
        p.ray.org_y[i] = r.org.y;
        p.ray.org_z[i] = r.org.z;
        p.ray.dir_z[i] = -1.0;
        p.ray.tfar[i] = f32::INFINITY;
        p.ray.mask[i] = u32::MAX;
    }
    let valid = ValidN::<N>::first(N - 1);
    let mut ctx = sentinel_context();
    s.intersect_packet_raw(&valid, &mut p, &mut ctx).unwrap();
    for i in 0..N - 1 {
        assert_eq!(p.hit.geom_id[i], 0, "N={N} lane {i}");
        assert!(close(p.ray.tfar[i], 1.0), "N={N} lane {i}");
    }
    // Embree 3.13.5's rtcIntersect16 at isa=avx2 (16 lanes run as two 8-wide halves) was seen
    // writing the inactive lane's hit (geomID 0, t 0.99999994); 4 and 8 lanes leave it alone.
    // The wrapper never reads an inactive lane, so only the guard matters there.
    if N < 16 {
        assert_eq!(
            p.hit.geom_id[N - 1],
            INVALID_ID,
            "N={N}: inactive lane written"
        );
        assert_eq!(
            p.ray.tfar[N - 1],
            f32::INFINITY,
            "N={N}: inactive lane written"
        );
    }
    assert_eq!(
        p.guard, [SENTINEL; GUARD_N],
        "rtcIntersect{N} wrote past RTCRayHit{N}"
    );
    assert_eq!(ctx.guard, [SENTINEL; GUARD_1]);

    let mut o = Box::<PaddedRayN<N>>::default();
    o.ray = p.ray;
    o.ray.tfar = [f32::INFINITY; N];
    o.guard = [SENTINEL; GUARD_N];
    let mut ctx = sentinel_context();
    s.occluded_packet_raw(&valid, &mut o, &mut ctx).unwrap();
    for i in 0..N - 1 {
        assert_eq!(o.ray.tfar[i], f32::NEG_INFINITY, "N={N} lane {i}");
    }
    // rtcOccluded16 (avx2) likewise sets the inactive lane's tfar to -inf.
    if N < 16 {
        assert_eq!(
            o.ray.tfar[N - 1],
            f32::INFINITY,
            "N={N}: inactive lane written"
        );
    }
    assert_eq!(
        o.guard, [SENTINEL; GUARD_N],
        "rtcOccluded{N} wrote past RTCRay{N}"
    );
    assert_eq!(ctx.guard, [SENTINEL; GUARD_1]);
}

// ---------------------------------------------------------------------------------------------
// Brute force against Embree 3
// ---------------------------------------------------------------------------------------------

fn shared_scene(name: &str) -> Scene {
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

/// Brute force (watertight) against Embree 3 fast and robust, every ray kind; the comparisons.
fn check(d3: &Embree3Device, scene: Scene, count: usize, fast: bool) -> Vec<(String, Comparison)> {
    let scene = Arc::new(scene);
    let tol = Tolerance::for_scene(&scene);
    let wt = BruteForce::<Watertight>::build(scene.clone(), &BruteForceParams::default()).unwrap();
    let mut refs = vec![(
        "embree3-robust",
        Embree3Scene::build(d3, &scene, Quality::High, true).unwrap(),
    )];
    if fast {
        refs.push((
            "embree3",
            Embree3Scene::build(d3, &scene, Quality::High, false).unwrap(),
        ));
    }
    // Secondary rays start at primary hits found by the kd-tree (brute force as the generator
    // takes minutes on the sparse slivers, where most candidate primary rays miss).
    let gen = accel_core::registry::build_spec(&"kdtree".parse().unwrap(), scene.clone()).unwrap();
    let mut out = Vec::new();
    for kind in [
        RayKind::Primary,
        RayKind::Shadow,
        RayKind::Diffuse,
        RayKind::Random,
    ] {
        let rays = generate(kind, &scene, count, 7, gen.as_ref())
            .unwrap_or_else(|e| panic!("{}: {kind:?}: {e}", scene.name()));
        for (ename, e) in &refs {
            let c = if rays.any_hit {
                compare_any(
                    ename,
                    &rays.rays,
                    &par_occluded(&wt, &rays.rays),
                    &par_occluded(e, &rays.rays),
                )
            } else {
                compare_closest(
                    ename,
                    &scene,
                    &rays.rays,
                    &par_intersect(&wt, &rays.rays),
                    &par_intersect(e, &rays.rays),
                    &tol,
                )
            };
            assert_eq!(c.verdicts.total(), count as u64);
            out.push((format!("{} {kind:?} vs {ename}", scene.name()), c));
        }
    }
    out
}

/// The bar: ≥ 99.99 % agree + tie (`bar` lower only for the adversarial slivers).
fn assert_agreement(results: &[(String, Comparison)], bar: f64) {
    for (what, c) in results {
        let f = c.verdicts.agree_or_tie_fraction();
        assert!(
            f >= bar,
            "{what}: agree+tie {f:.6} {:?} worst {:?}",
            c.verdicts,
            c.worst.first()
        );
    }
}

#[test]
fn bruteforce_vs_embree3_on_procedural_scenes() {
    let Some(d3) = device3("bruteforce_procedural", "avx2") else {
        return;
    };
    for g in accel_core::procedural::generators() {
        let (spec, fast, bar) = match g.name {
            "sphere" => ("sphere:tris=4000", true, 0.9999),
            "soup" => ("soup:n=1500,seed=3", true, 0.9999),
            "stadium" => ("stadium:ratio=200", true, 0.9999),
            "rooms" => ("rooms", true, 0.9999),
            // Adversarial: Embree fast self-hits on slivers (Embree issue #387), so robust only;
            // and Embree 3 robust's widened test accepts rays within an ulp of a sliver's long
            // edge that the watertight kernel misses (1 of 2000 primary rays here), so the bar
            // of slivers_vs_embree (Embree 4 robust), 99.9 %.
            "slivers" => ("slivers", false, 0.999),
            other => (other, true, 0.9999),
        };
        let scene =
            accel_core::procedural::generate(spec).unwrap_or_else(|e| panic!("{spec}: {e}"));
        assert_agreement(&check(&d3, scene, 2000, fast), bar);
    }
}

#[test]
fn bruteforce_vs_embree3_on_shared_meshes() {
    let Some(d3) = device3("bruteforce_meshes", "avx2") else {
        return;
    };
    for name in ["bunny_lowres.obj", "teapot.obj", "fandisk.obj"] {
        assert_agreement(&check(&d3, shared_scene(name), 2000, true), 0.9999);
    }
}

#[test]
fn a_wrong_answer_against_embree3_is_detected() {
    let Some(d3) = device3("wrong_answer", "avx2") else {
        return;
    };
    let scene = Arc::new(shared_scene("bunny_lowres.obj"));
    let half: Vec<[u32; 3]> = scene.indices().iter().step_by(2).copied().collect();
    let broken = Arc::new(Scene::new("half", scene.positions().to_vec(), half).unwrap());
    let full =
        BruteForce::<Watertight>::build(scene.clone(), &BruteForceParams::default()).unwrap();
    let halfbf = BruteForce::<Watertight>::build(broken, &BruteForceParams::default()).unwrap();
    let e = Embree3Scene::build(&d3, &scene, Quality::High, false).unwrap();
    let rays = generate(RayKind::Primary, &scene, 2000, 1, &full).unwrap();
    let c = compare_closest(
        "embree3",
        &scene,
        &rays.rays,
        &par_intersect(&halfbf, &rays.rays),
        &par_intersect(&e, &rays.rays),
        &Tolerance::for_scene(&scene),
    );
    assert!(
        c.verdicts.false_miss + c.verdicts.t_mismatch > 100,
        "{:?}",
        c.verdicts
    );
}

#[test]
fn a_missing_library_is_unavailable_and_embree4_still_works() {
    let e = Embree3Lib::load(&["/nonexistent/dir/libembree3.so.3".to_string()]).unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with("Embree 3 unavailable"), "{msg}");
    assert!(msg.contains("/nonexistent/dir/libembree3.so.3"), "{msg}");
    // Embree 4 is unaffected.
    let d4 = device4();
    let s4 = EmbreeScene::build(&d4, &two_quads(), Quality::Medium, false).unwrap();
    check_known_answers(&s4, "embree4 after a failed Embree 3 load");
}
