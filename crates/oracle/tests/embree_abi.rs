//! The ABI trap (DESIGN.md section 4): embree4-sys 0.0.12 has the Embree 4.2 layouts, Embree
//! 4.3+/4.4 appends `instPrimID` to the hit and writes it. These tests hand Embree buffers in the
//! 4.2 layout followed by sentinel bytes, then check exactly which bytes Embree changed. (That the
//! wrapper's own padded structs keep their guards intact, for Embree 4 and Embree 3 alike, is
//! `guard_bytes_after_every_struct_stay_intact` in `embree_oracle.rs`.)
//!
//! Observed with Intel's Embree 4.4.0 build (PyPI wheel embreex 4.4.0.post1, isa=avx2), with
//! `geomID` and `instID` preset to invalid (so writing "invalid" there shows no change):
//! - `rtcIntersect1`: bytes 32..36 (`tfar`), 48..76 (Ng, u, v, primID, geomID of the 4.2
//!   `RTCHit`) and **80..84**: one `u32` past the end of the 80-byte 4.2 `RTCRayHit`, set to
//!   0xFFFFFFFF (`instPrimID[0]` = invalid). Nothing from byte 84 on.
//! - `rtcIntersect4/8/16` (N lanes, the last one inactive): `tfar` and Ng/u/v/primID/geomID of
//!   the active lanes, and **words 20N..21N-1** (bytes 80N..84N, `instPrimID[0][lane]`, past
//!   the 80N-byte 4.2 `RTCRayHitN`) of the active lanes only. Nothing from byte 84N on; the
//!   inactive lane untouched. E.g. N = 4: words 80, 81, 82.
//! - `rtcOccluded1` / `rtcOccluded4/8/16`: only `tfar` of the active rays (`+inf` → `-inf`, which
//!   changes only its top byte); nothing past the 48-byte (48N-byte) `RTCRay(N)`.

use crate::common;

use accel_core::{Scene, Vec3};
use common::{near1, SENTINEL};
use embree4_sys as sys;
use oracle::embree::abi::{ValidN, INVALID_ID};
use oracle::embree::{EmbreeConfig, EmbreeDevice, EmbreeScene, Quality};
use std::mem::size_of;

const BUF: usize = 4096;

#[repr(C, align(64))]
struct Buf([u8; BUF]);

impl Buf {
    fn new() -> Box<Buf> {
        Box::new(Buf([SENTINEL; BUF]))
    }
    fn put_f32(&mut self, off: usize, x: f32) {
        self.0[off..off + 4].copy_from_slice(&x.to_ne_bytes());
    }
    fn put_u32(&mut self, off: usize, x: u32) {
        self.0[off..off + 4].copy_from_slice(&x.to_ne_bytes());
    }
    fn get_f32(&self, off: usize) -> f32 {
        f32::from_ne_bytes(self.0[off..off + 4].try_into().unwrap())
    }
    fn get_u32(&self, off: usize) -> u32 {
        u32::from_ne_bytes(self.0[off..off + 4].try_into().unwrap())
    }
}

/// Byte ranges `[a, b)` where `after` differs from `before`.
fn changed_ranges(before: &[u8], after: &[u8]) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    for i in 0..before.len() {
        if before[i] != after[i] {
            match out.last_mut() {
                Some(r) if r.1 == i => r.1 = i + 1,
                _ => out.push((i, i + 1)),
            }
        }
    }
    out
}

/// Changed 4-byte words, as word offsets (`(byte offset) / 4`); a word counts as changed when any
/// of its bytes did (a written value may share bytes with the sentinel).
fn changed_words(before: &[u8], after: &[u8]) -> Vec<usize> {
    (0..before.len() / 4)
        .filter(|&w| before[4 * w..4 * w + 4] != after[4 * w..4 * w + 4])
        .collect()
}

fn quad_scene() -> Scene {
    let p = vec![
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
    ];
    Scene::new("quad", p, vec![[0, 1, 2], [0, 2, 3]]).unwrap()
}

fn build(robust: bool) -> EmbreeScene {
    let dev = EmbreeDevice::new(&EmbreeConfig::default()).expect("device");
    EmbreeScene::build(&dev, &quad_scene(), Quality::Medium, robust).expect("build")
}

/// RTCRay field offsets (in 4-byte words) of the SoA packet: field `k`, lane `i` at `k*N + i`.
const ORG_X: usize = 0;
const ORG_Y: usize = 1;
const ORG_Z: usize = 2;
const TNEAR: usize = 3;
const DIR_X: usize = 4;
const DIR_Y: usize = 5;
const DIR_Z: usize = 6;
const TIME: usize = 7;
const TFAR: usize = 8;
const MASK: usize = 9;
const ID: usize = 10;
const FLAGS: usize = 11;

/// Write a ray aimed straight down at (x, y) from z = 1 into lane `i` of an N-wide SoA ray (or
/// the single ray with n = 1).
fn put_ray(b: &mut Buf, n: usize, i: usize, x: f32, y: f32) {
    let w = |k: usize| 4 * (k * n + i);
    b.put_f32(w(ORG_X), x);
    b.put_f32(w(ORG_Y), y);
    b.put_f32(w(ORG_Z), 1.0);
    b.put_f32(w(TNEAR), 0.0);
    b.put_f32(w(DIR_X), 0.0);
    b.put_f32(w(DIR_Y), 0.0);
    b.put_f32(w(DIR_Z), -1.0);
    b.put_f32(w(TIME), 0.0);
    b.put_f32(w(TFAR), f32::INFINITY);
    b.put_u32(w(MASK), u32::MAX);
    b.put_u32(w(ID), i as u32);
    b.put_u32(w(FLAGS), 0);
}

#[test]
fn bare_42_rayhit1_gets_inst_prim_id_written_past_its_end() {
    let scene = build(false);
    assert_eq!(
        size_of::<sys::RTCRayHit>(),
        80,
        "embree4-sys layout changed; revisit this test"
    );
    let mut b = Buf::new();
    put_ray(&mut b, 1, 0, 0.75, 0.25);
    b.put_u32(48 + 24, INVALID_ID); // hit.geomID
    b.put_u32(48 + 28, INVALID_ID); // hit.instID[0]
    let before = b.0;
    // SAFETY: the buffer is 4096 bytes, 64-byte aligned: whatever Embree writes past the 4.2
    // struct stays inside it.
    unsafe {
        sys::rtcIntersect1(
            scene.raw() as sys::RTCScene,
            b.0.as_mut_ptr() as *mut sys::RTCRayHit,
            std::ptr::null_mut(),
        )
    };
    let ranges = changed_ranges(&before, &b.0);
    eprintln!(
        "rtcIntersect1 (Embree {}) changed bytes {ranges:?}",
        scene.device().version_string()
    );

    // The hit itself is right.
    assert!(near1(b.get_f32(32)), "tfar {}", b.get_f32(32));
    assert_eq!(b.get_u32(48 + 20), 0, "primID");
    assert_eq!(b.get_u32(48 + 24), 0, "geomID");
    // Nothing at or beyond byte 84 (the end of instPrimID[0]) changed.
    let last = ranges.iter().map(|r| r.1).max().unwrap();
    assert!(
        last <= 84,
        "Embree wrote up to byte {last}: beyond instPrimID; ranges {ranges:?}"
    );
    // Nothing in the ray except tfar changed.
    assert!(
        ranges.iter().all(|&(a, e)| a >= 32 && (e <= 36 || a >= 48)),
        "{ranges:?}"
    );
    // Bytes 80..84 are instPrimID[0]: left alone (a build without instance arrays) or invalid.
    let ipid = b.get_u32(80);
    assert!(
        ipid == u32::from_ne_bytes([SENTINEL; 4]) || ipid == INVALID_ID,
        "instPrimID slot = {ipid:#x}"
    );
    if scene.device().version().minor >= 3 {
        // Intel's 4.4.0 and Debian 13's 4.3.3 are built with instance arrays: the trap is real.
        assert_eq!(
            ipid,
            INVALID_ID,
            "expected Embree {} to write instPrimID",
            scene.device().version_string()
        );
    }
}

#[test]
fn bare_ray1_occluded_writes_only_tfar() {
    let scene = build(false);
    let mut b = Buf::new();
    put_ray(&mut b, 1, 0, 0.75, 0.25);
    let before = b.0;
    // SAFETY: as above; RTCRay's layout is unchanged since 4.0.
    unsafe {
        sys::rtcOccluded1(
            scene.raw() as sys::RTCScene,
            b.0.as_mut_ptr() as *mut sys::RTCRay,
            std::ptr::null_mut(),
        )
    };
    let ranges = changed_ranges(&before, &b.0);
    eprintln!("rtcOccluded1 changed bytes {ranges:?}");
    assert_eq!(b.get_f32(32), f32::NEG_INFINITY);
    assert_eq!(changed_words(&before, &b.0), vec![TFAR]);
}

/// Call rtcIntersectN on a 4.2-layout packet with the last lane inactive; returns the changed
/// words.
fn bare_packet_intersect(n: usize) -> Vec<usize> {
    let scene = build(false);
    let mut b = Buf::new();
    let ray_words = 12 * n;
    for i in 0..n {
        // Every lane, inactive one included, is a valid ray that would hit.
        put_ray(&mut b, n, i, 0.75, 0.25);
        b.put_u32(4 * (ray_words + 6 * n + i), INVALID_ID); // geomID[i]
        b.put_u32(4 * (ray_words + 7 * n + i), INVALID_ID); // instID[0][i]
    }
    let valid = ValidN::<16>::first(n - 1);
    let before = b.0;
    let p = b.0.as_mut_ptr();
    let s = scene.raw() as sys::RTCScene;
    let nul = std::ptr::null_mut();
    // SAFETY: the valid mask and the buffer are 64-byte aligned; the buffer is far larger than
    // any packet layout.
    unsafe {
        match n {
            4 => sys::rtcIntersect4(valid.0.as_ptr(), s, p as *mut sys::RTCRayHit4, nul),
            8 => sys::rtcIntersect8(valid.0.as_ptr(), s, p as *mut sys::RTCRayHit8, nul),
            16 => sys::rtcIntersect16(valid.0.as_ptr(), s, p as *mut sys::RTCRayHit16, nul),
            _ => unreachable!(),
        }
    }
    for i in 0..n - 1 {
        assert!(near1(b.get_f32(4 * (TFAR * n + i))), "lane {i} tfar");
        assert_eq!(b.get_u32(4 * (ray_words + 5 * n + i)), 0, "lane {i} primID");
        assert_eq!(b.get_u32(4 * (ray_words + 6 * n + i)), 0, "lane {i} geomID");
    }
    let words = changed_words(&before, &b.0);
    eprintln!(
        "rtcIntersect{n} changed words (4-byte units; 4.2 RTCRayHit{n} is {} words): {words:?}",
        20 * n
    );
    words
}

fn check_packet(n: usize) {
    let words = bare_packet_intersect(n);
    let ray_words = 12 * n;
    let sys42_words = 20 * n; // 4.2 RTCRayHitN: 12 ray arrays + 8 hit arrays of N u32
    let inactive = n - 1;
    for &w in &words {
        let (array, lane) = (w / n, w % n);
        assert!(
            lane != inactive,
            "Embree wrote word {w} of the inactive lane {inactive}"
        );
        assert!(
            w < sys42_words + n,
            "Embree wrote word {w}, beyond instPrimID[0][..] (ends at {})",
            sys42_words + n
        );
        if w < ray_words {
            assert_eq!(
                array, TFAR,
                "Embree wrote ray field array {array} (word {w})"
            );
        }
    }
    // The instPrimID words of the active lanes were written (the trap).
    for lane in 0..n - 1 {
        assert!(
            words.contains(&(sys42_words + lane)),
            "instPrimID[0][{lane}] not written: {words:?}"
        );
    }
}

#[test]
fn bare_42_rayhit4_gets_inst_prim_id_written_past_its_end() {
    assert_eq!(size_of::<sys::RTCRayHit4>(), 4 * 80);
    check_packet(4);
}

#[test]
fn bare_42_rayhit8_gets_inst_prim_id_written_past_its_end() {
    assert_eq!(size_of::<sys::RTCRayHit8>(), 8 * 80);
    check_packet(8);
}

#[test]
fn bare_42_rayhit16_gets_inst_prim_id_written_past_its_end() {
    assert_eq!(size_of::<sys::RTCRayHit16>(), 16 * 80);
    check_packet(16);
}

#[test]
fn bare_packet_occluded_writes_only_active_tfar() {
    let scene = build(false);
    for n in [4usize, 8, 16] {
        let mut b = Buf::new();
        for i in 0..n {
            put_ray(&mut b, n, i, 0.25, 0.75);
        }
        let v = ValidN::<16>::first(n - 1);
        let before = b.0;
        let p = b.0.as_mut_ptr();
        let nul = std::ptr::null_mut();
        let s = scene.raw() as sys::RTCScene;
        // SAFETY: as in `bare_packet_intersect`.
        unsafe {
            match n {
                4 => sys::rtcOccluded4(v.0.as_ptr(), s, p as *mut sys::RTCRay4, nul),
                8 => sys::rtcOccluded8(v.0.as_ptr(), s, p as *mut sys::RTCRay8, nul),
                _ => sys::rtcOccluded16(v.0.as_ptr(), s, p as *mut sys::RTCRay16, nul),
            }
        }
        let expect: Vec<usize> = (0..n - 1).map(|i| TFAR * n + i).collect();
        assert_eq!(changed_words(&before, &b.0), expect, "rtcOccluded{n}");
    }
}
