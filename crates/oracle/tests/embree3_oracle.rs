//! Debian's Embree 3 as a second oracle beside the linked Embree 4 (issue #13): both Embrees in
//! one process, each answering with its own version, its own memory monitor and its own entry
//! points; and a missing library reported as unavailable. (The wrapper's tests run on both
//! versions in `embree_oracle.rs`, brute force against both in `bruteforce_vs_embree.rs`.)
//!
//! Without libembree3 the first test prints `SKIP: ...` and returns, unless
//! `ACCEL_BENCH_REQUIRE_EMBREE3` is set (CI), in which case a missing library fails it.

use crate::common;

use accel_core::Accel;
use common::{check_known_answers, device, grid, two_quads};
use oracle::embree::{EmbreeConfig, EmbreeDevice, EmbreeScene, Quality};
use oracle::embree3::{Embree3Device, Embree3Lib, Embree3Scene};

#[test]
fn both_embrees_in_one_process_each_with_its_own_version() {
    let Some(d3) = device::<Embree3Lib>("both_embrees", &common::high()) else {
        return;
    };
    let d4 = EmbreeDevice::new(&EmbreeConfig::default()).expect("Embree 4 device");
    let v3 = d3.version();
    let v4 = d4.version();
    assert_eq!((v3.major, v3.minor), (3, 13), "Embree 3 reports {v3}");
    assert_eq!((v4.major, v4.minor), (4, 4), "Embree 4 reports {v4}");
    let scene = two_quads();
    // Interleaved: a scene of each, queried alternately, on every quality and both modes.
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
    let grid = grid(32);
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
    assert_eq!(
        EmbreeDevice::new(&EmbreeConfig::default())
            .unwrap()
            .version(),
        v4
    );
    assert!(d3.library_path().contains("libembree3"));
    assert_eq!(d3.library_path(), lib.path());
    assert_eq!(d3.config_string(), "isa=avx2,threads=1");
}

#[test]
fn a_missing_library_is_unavailable_and_embree4_still_works() {
    let e = Embree3Lib::load(&["/nonexistent/dir/libembree3.so.3".to_string()]).unwrap_err();
    let msg = e.to_string();
    assert!(msg.starts_with("Embree 3 unavailable"), "{msg}");
    assert!(msg.contains("/nonexistent/dir/libembree3.so.3"), "{msg}");
    // Embree 4 is unaffected.
    let d4 = EmbreeDevice::new(&EmbreeConfig::default()).expect("Embree 4 device");
    let s4 = EmbreeScene::build(&d4, &two_quads(), Quality::Medium, false).unwrap();
    check_known_answers(&s4, "embree4 after a failed Embree 3 load");
}
