//! The Embree wrapper against known answers, once per version (`embree4::…`, `embree3::…`): hits,
//! misses, barycentrics, intervals, packets, robust and fast modes, memory monitor, recorded
//! settings, ISA pinning, error paths, and the guard bytes after every struct handed to Embree.

use crate::common;

use accel_core::{Accel, DynAccel, Hit, Ray, Scene, Vec3};
use common::{
    check_known_answers, close, device, down, grid, high, near1, two_quads, Version, MARK, SENTINEL,
};
use oracle::embree::{EmbreeConfig, EmbreeDevice, EmbreeError, EmbreeScene, Quality, ISAS};
use oracle::rtc::abi::{
    Hit1Layout, HitLanes, Lanes, PaddedRay1, PaddedRayHit1, PaddedRayN, Ray1, RayHitN, ValidN,
    Width, GUARD_1, GUARD_N, INVALID_ID,
};
use oracle::rtc::{self, check_isa, Device};

for_each_version!(
    known_answers_fast_and_robust_all_qualities,
    params_record_device_and_build,
    memory_monitor_counts_build,
    packets_agree_with_single_rays,
    packet_argument_errors,
    bad_isa_refused_before_embree,
    every_supported_isa_gives_the_same_answers,
    scene_is_shareable_across_threads,
    guard_bytes_after_every_struct_stay_intact,
);

fn known_answers_fast_and_robust_all_qualities<A: Version>() {
    let Some(dev) = device::<A>("known_answers", &EmbreeConfig::default()) else {
        return;
    };
    let scene = two_quads();
    for robust in [false, true] {
        for q in Quality::ALL {
            let s = rtc::Scene::build(&dev, &scene, q, robust).expect("build");
            assert_eq!(Accel::name(&s), A::NAMES[robust as usize]);
            assert_eq!((s.robust(), s.quality()), (robust, q));
            check_known_answers(&s, &format!("{} {q}", A::NAMES[robust as usize]));
            assert!(Accel::validate(&s).is_ok());
        }
    }
}

fn params_record_device_and_build<A: Version>() {
    let Some(dev) = device::<A>("params", &EmbreeConfig::default()) else {
        return;
    };
    let s = rtc::Scene::build(&dev, &two_quads(), Quality::High, true).unwrap();
    let p = Accel::params(&s);
    assert_eq!(p["isa"], "avx2");
    assert_eq!(p["threads"], 1);
    assert_eq!(p["quality"], "high");
    assert_eq!(p["robust"], true);
    assert_eq!(p["version"], dev.version_string());
    // A library opened at run time is named; the linked one is not.
    match dev.api().library_path() {
        Some(lib) => {
            assert_eq!(p["library"], lib);
            assert!(lib.contains("libembree3"), "{lib}");
        }
        None => assert!(p.get("library").is_none(), "{p}"),
    }
    assert_eq!(A::check_version(dev.version()).ok(), Some(dev.version()));
    assert_eq!(dev.config_string(), "isa=avx2,threads=1");
    let info = serde_json::to_value(s.info()).unwrap();
    assert_eq!(info["device"]["isa"], "avx2");
    assert_eq!(info["device"]["version"], dev.version_string());
    assert_eq!(info["triangles"], 4);
    assert!(s.build_seconds() >= 0.0);
}

fn memory_monitor_counts_build<A: Version>() {
    let Some(dev) = device::<A>("memory_monitor", &EmbreeConfig::default()) else {
        return;
    };
    // A bigger scene so the BVH is more than a few nodes: a 64x64 grid of quads.
    let scene = grid(64);
    let before = dev.memory_bytes();
    let s = rtc::Scene::build(&dev, &scene, Quality::Medium, false).unwrap();
    assert!(s.build_bytes() > 0, "memory monitor saw no allocation");
    assert!(s.info().build_peak_bytes >= s.build_bytes());
    assert!(dev.memory_bytes() >= before + s.build_bytes());
    assert!(dev.peak_memory_bytes() >= dev.memory_bytes());
    assert_eq!(Accel::stats(&s).bytes, s.build_bytes());
    assert!(s.build_seconds() >= 0.0);
    let held = dev.memory_bytes();
    drop(s);
    assert!(
        dev.memory_bytes() < held,
        "releasing the scene freed nothing"
    );
}

/// Deterministic rays from random points above the quads towards random points on the plane
/// z = -2 spanning a wider area (hits on both quads, and misses).
fn rays_wide(count: usize) -> Vec<Ray> {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 40) as f32) / (1u64 << 24) as f32
    };
    (0..count)
        .map(|_| {
            let o = Vec3::new(next() * 2.0 - 0.5, next() * 2.0 - 0.5, 2.0 + next());
            let target = Vec3::new(next() * 2.0 - 0.5, next() * 2.0 - 0.5, -2.0);
            Ray::new(o, target - o, 0.0, f32::INFINITY)
        })
        .collect()
}

/// Deterministic rays from just above the quads towards a wider area at z = -0.5 (hits on the
/// front quad, misses).
fn rays_near(count: usize) -> Vec<Ray> {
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

fn packets_agree_with_single_rays<A: Version>() {
    let Some(dev) = device::<A>("packets", &EmbreeConfig::default()) else {
        return;
    };
    let scene = two_quads();
    // Both sets have a tail packet for every width; each must mix hits and misses.
    for (set, rs, min_hits, max_hits) in [
        ("wide", rays_wide(1000 + 13), 200, 1013 - 100),
        ("near", rays_near(1001), 100, 1000),
    ] {
        for (robust, q) in [false, true]
            .into_iter()
            .flat_map(|r| [(r, Quality::Medium), (r, Quality::High)])
        {
            let s = rtc::Scene::build(&dev, &scene, q, robust).unwrap();
            let single: Vec<Option<Hit>> = rs.iter().map(|r| s.intersect1(r)).collect();
            let single_occ: Vec<bool> = rs.iter().map(|r| s.occluded1(r)).collect();
            let hits = single.iter().filter(|h| h.is_some()).count();
            assert!(
                hits > min_hits && hits < max_hits,
                "{set}: {hits} hits: the set must mix hits and misses"
            );
            for w in [4usize, 8, 16] {
                let tag = format!("{set} width {w} robust={robust} {q}");
                let mut out = vec![None; rs.len()];
                s.intersect_packets(&rs, w, &mut out).unwrap();
                for (i, (a, b)) in single.iter().zip(&out).enumerate() {
                    match (a, b) {
                        (None, None) => {}
                        (Some(a), Some(b)) => {
                            // Same triangle, same t up to an ulp or two (packet kernels may
                            // round differently).
                            assert_eq!(a.prim, b.prim, "{tag} ray {i}: {a:?} vs {b:?}");
                            assert!(
                                (a.t - b.t).abs() <= 4.0 * f32::EPSILON * a.t.abs()
                                    && close(a.t, b.t),
                                "{tag} ray {i}: {a:?} vs {b:?}"
                            );
                        }
                        _ => panic!("{tag} ray {i}: single {a:?}, packet {b:?}"),
                    }
                }
                let mut occ = vec![false; rs.len()];
                s.occluded_packets(&rs, w, &mut occ).unwrap();
                assert_eq!(occ, single_occ, "{tag}");
                // Any-hit agrees with closest-hit.
                assert!(single.iter().zip(&occ).all(|(h, &o)| h.is_some() == o));
            }
            // The DynAccel facade goes through the single-ray path.
            let mut batch = vec![None; rs.len()];
            s.intersect_batch(&rs, &mut batch);
            assert_eq!(batch, single);
        }
    }
}

/// The error of a packet call with `out` slots for `rays` rays.
fn mismatch(what: &'static str, rays: usize, out: usize) -> Result<(), EmbreeError> {
    Err(EmbreeError::LengthMismatch { what, rays, out })
}

fn packet_argument_errors<A: Version>() {
    let Some(dev) = device::<A>("packet_errors", &EmbreeConfig::default()) else {
        return;
    };
    let s = rtc::Scene::build(&dev, &two_quads(), Quality::Low, false).unwrap();
    let rs = rays_wide(10);
    let mut out = vec![None; 10];
    assert_eq!(
        s.intersect_packets(&rs, 5, &mut out),
        Err(EmbreeError::BadPacketWidth(5))
    );
    let mut short = vec![None; 9];
    let closest = "intersect_packets";
    assert_eq!(
        s.intersect_packets(&rs, 4, &mut short),
        mismatch(closest, 10, 9)
    );
    // A wrong length is reported before a wrong width.
    assert_eq!(
        s.intersect_packets(&rs, 5, &mut short),
        mismatch(closest, 10, 9)
    );
    assert_eq!(
        s.intersect_packets_n::<8>(&rs, &mut out[1..]),
        mismatch(closest, 10, 9)
    );
    let mut occ = vec![false; 10];
    assert_eq!(
        s.occluded_packets(&rs, 32, &mut occ),
        Err(EmbreeError::BadPacketWidth(32))
    );
    let any = "occluded_packets";
    assert_eq!(
        s.occluded_packets(&rs, 16, &mut occ[2..]),
        mismatch(any, 10, 8)
    );
    assert_eq!(
        s.occluded_packets_n::<4>(&rs[1..], &mut occ),
        mismatch(any, 9, 10)
    );
    // Empty input is fine.
    s.intersect_packets(&[], 16, &mut []).unwrap();
    s.occluded_packets(&[], 4, &mut []).unwrap();
}

fn bad_isa_refused_before_embree<A: Version>() {
    let Some(lib) = A::library("bad_isa") else {
        return;
    };
    for isa in ["avx3", "AVX2", "", "avx2,threads=8"] {
        let cfg = EmbreeConfig {
            isa: isa.into(),
            ..EmbreeConfig::default()
        };
        let e = Device::with_library(lib.clone(), &cfg).unwrap_err();
        assert!(
            matches!(
                A::embree_error(&e),
                Some(EmbreeError::BadConfig { key: "isa", .. })
            ),
            "{isa:?}: {e:?}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains("expected one of") && msg.contains(isa),
            "{msg}"
        );
    }
}

fn every_supported_isa_gives_the_same_answers<A: Version>() {
    let Some(lib) = A::library("every_isa") else {
        return;
    };
    let scene = two_quads();
    let mut tried = 0;
    for &isa in ISAS {
        if check_isa(isa).is_err() {
            continue; // this CPU lacks it
        }
        tried += 1;
        for threads in [1, 2] {
            let dev = Device::with_library(
                lib.clone(),
                &EmbreeConfig {
                    isa: isa.into(),
                    threads,
                    ..EmbreeConfig::default()
                },
            )
            .unwrap_or_else(|e| panic!("isa {isa}: {e}"));
            // Pinned in the config string and recorded as configured.
            assert_eq!(dev.config_string(), format!("isa={isa},threads={threads}"));
            assert_eq!((dev.isa(), dev.threads()), (isa, threads));
            assert_eq!(dev.info().isa, isa);
            let s = rtc::Scene::build(&dev, &scene, Quality::Medium, false).unwrap();
            check_known_answers(&s, &format!("{} isa={isa} threads={threads}", A::NAMES[0]));
        }
    }
    assert!(tried >= 1);
}

fn scene_is_shareable_across_threads<A: Version>() {
    let Some(dev) = device::<A>("shareable", &EmbreeConfig::default()) else {
        return;
    };
    let s =
        std::sync::Arc::new(rtc::Scene::build(&dev, &two_quads(), Quality::Medium, false).unwrap());
    let rs = rays_wide(400);
    let expect: Vec<Option<Hit>> = rs.iter().map(|r| s.intersect1(r)).collect();
    std::thread::scope(|sc| {
        for _ in 0..2 {
            let s = s.clone();
            let (rs, expect) = (&rs, &expect);
            sc.spawn(move || {
                let got: Vec<Option<Hit>> = rs.iter().map(|r| s.intersect1(r)).collect();
                assert_eq!(&got, expect);
            });
        }
    });
    drop(dev); // the scene keeps the device alive
    assert!(s.intersect1(&down(0.75, 0.25)).is_some());
}

fn assert_intact(guard: &[u8], what: &str) {
    assert!(guard.iter().all(|&b| b == SENTINEL), "{what}: {guard:?}");
}

/// Sentinel bytes after every padded struct (and context) the wrapper hands Embree stay
/// intact, and the hit lands in the fields declared for it.
fn guard_bytes_after_every_struct_stay_intact<A: Version>() {
    let Some(dev) = device::<A>("guard_bytes", &high()) else {
        return;
    };
    let scene = two_quads();
    for robust in [false, true] {
        for q in [Quality::Medium, Quality::High] {
            let s = rtc::Scene::build(&dev, &scene, q, robust).unwrap();
            // rtcIntersect1: hit written, guard and context guard untouched.
            for (x, y, prim) in [(0.75, 0.25, 0), (0.25, 0.75, 1)] {
                let mut rh = PaddedRayHit1::<A::Hit1>::new(&down(x, y));
                rh.guard = [SENTINEL; GUARD_1];
                A::inst_prim_ids(&mut rh.rayhit.hit).fill(MARK);
                let mut ctx = A::sentinel_context();
                s.intersect1_raw(&mut rh, &mut ctx);
                let core = rh.rayhit.hit.core();
                assert_eq!((core.geom_id, core.prim_id), (0, prim), "robust={robust}");
                assert!(near1(rh.rayhit.ray.tfar), "{}", rh.rayhit.ray.tfar);
                assert_intact(&rh.guard, "rtcIntersect1 wrote past RTCRayHit");
                assert_intact(A::context_guard(&ctx), "past the context");
                // Embree 4.4 writes instPrimID (invalid: no instance) into the slot declared
                // for it.
                assert!(
                    A::inst_prim_ids(&mut rh.rayhit.hit)
                        .iter()
                        .all(|&i| i == INVALID_ID),
                    "{:?}",
                    rh.rayhit.hit
                );
            }
            // rtcOccluded1.
            for (x, y) in [(0.25, 0.75), (0.5, 0.2)] {
                let mut r = PaddedRay1 {
                    ray: Ray1::from(&down(x, y)),
                    guard: [SENTINEL; GUARD_1],
                };
                let mut ctx = A::sentinel_context();
                s.occluded1_raw(&mut r, &mut ctx);
                assert_eq!(r.ray.tfar, f32::NEG_INFINITY);
                assert_intact(&r.guard, "rtcOccluded1 wrote past RTCRay");
                assert_intact(A::context_guard(&ctx), "past the context");
            }
            // Packets 4, 8, 16 with the last lane inactive.
            check_packet::<A, 4>(&s);
            check_packet::<A, 8>(&s);
            check_packet::<A, 16>(&s);
        }
    }
}

fn check_packet<A: Version, const N: usize>(s: &rtc::Scene<A>)
where
    Lanes<N>: Width,
{
    let mut p = Box::<RayHitN<A::HitN<N>, N>>::default();
    p.guard = [SENTINEL; GUARD_N];
    let rays: Vec<Ray> = (0..N)
        .map(|i| down(0.3 + 0.4 * (i as f32 / N as f32), 0.1))
        .collect();
    p.ray.fill(&rays);
    for level in A::inst_prim_ids_n(&mut p.hit) {
        *level = [MARK; N];
    }
    let valid = ValidN::<N>::first(N - 1);
    let last = N - 1;
    let keeps_inactive = N < 16 || A::KEEPS_INACTIVE_LANES_16;
    let mut ctx = A::sentinel_context();
    s.intersect_packet_raw(&valid, &mut p, &mut ctx);
    let core = *p.hit.core();
    for i in 0..last {
        assert_eq!((core.geom_id[i], core.prim_id[i]), (0, 0), "N={N} lane {i}");
        assert!(near1(p.ray.tfar[i]), "N={N} lane {i}: {}", p.ray.tfar[i]);
    }
    for level in A::inst_prim_ids_n(&mut p.hit) {
        assert!(
            level[..last].iter().all(|&i| i == INVALID_ID),
            "N={N}: {level:?}"
        );
        if keeps_inactive {
            assert_eq!(level[last], MARK, "N={N}: inactive lane written");
        }
    }
    if keeps_inactive {
        assert_eq!(
            (core.geom_id[last], p.ray.tfar[last]),
            (INVALID_ID, f32::INFINITY),
            "N={N}: inactive lane written"
        );
    }
    assert_intact(
        &p.guard,
        &format!("rtcIntersect{N} wrote past RTCRayHit{N}"),
    );
    assert_intact(A::context_guard(&ctx), "past the context");

    let mut o = Box::<PaddedRayN<N>>::default();
    o.ray = p.ray;
    o.ray.tfar = [f32::INFINITY; N];
    o.guard = [SENTINEL; GUARD_N];
    let mut ctx = A::sentinel_context();
    s.occluded_packet_raw(&valid, &mut o, &mut ctx);
    assert!(
        o.ray.tfar[..last].iter().all(|&t| t == f32::NEG_INFINITY),
        "N={N}: {:?}",
        o.ray.tfar
    );
    if keeps_inactive {
        assert_eq!(
            o.ray.tfar[last],
            f32::INFINITY,
            "N={N}: inactive lane written"
        );
    }
    assert_intact(&o.guard, &format!("rtcOccluded{N} wrote past RTCRay{N}"));
    assert_intact(A::context_guard(&ctx), "past the context");
}

#[test]
fn embree4_errors_reach_the_error_callback() {
    let dev = EmbreeDevice::new(&EmbreeConfig::default()).expect("Embree device");
    assert!(dev.take_errors().is_empty());
    // Scenes accept only low/medium/high: REFIT is an error Embree reports through the error
    // callback the wrapper installed.
    // SAFETY: raw calls on a live device; the scene is released before returning.
    unsafe {
        let s = embree4_sys::rtcNewScene(dev.raw() as embree4_sys::RTCDevice);
        embree4_sys::rtcSetSceneBuildQuality(s, embree4_sys::RTCBuildQuality::REFIT);
        embree4_sys::rtcReleaseScene(s);
    }
    let errs = dev.take_errors();
    assert_eq!(errs.len(), 1, "{errs:?}");
    // Embree 4.4 reports this one as RTC_ERROR_UNKNOWN with the message below.
    assert!(
        errs[0].starts_with("RTC_ERROR_") && errs[0].contains("invalid build quality"),
        "{errs:?}"
    );
    assert!(dev.take_errors().is_empty(), "take_errors drains");
    // The device error code was set too, and the next build reports it rather than hiding it.
    let e = EmbreeScene::build(&dev, &two_quads(), Quality::Low, false).unwrap_err();
    assert!(
        matches!(
            e,
            EmbreeError::Embree {
                during: "an earlier Embree call (found before a scene build)",
                ..
            }
        ),
        "{e:?}"
    );
    // After that the device is clean again.
    EmbreeScene::build(&dev, &two_quads(), Quality::Low, false).unwrap();
}

#[test]
fn nan_scene_refused_before_embree() {
    let p = vec![Vec3::ZERO, Vec3::new(f32::NAN, 0.0, 0.0), Vec3::Y];
    assert!(Scene::new("nan", p, vec![[0, 1, 2]]).is_err());
}
