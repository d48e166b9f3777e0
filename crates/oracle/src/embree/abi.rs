//! The hit layouts of Embree 4.3+/4.4, declared here instead of taken from `embree4-sys`, plus
//! the query entry points declared against them.
//!
//! `embree4-sys` 0.0.12 carries the Embree 4.2.0 headers. Embree 4.3+ built with instance
//! arrays (`RTC_GEOMETRY_INSTANCE_ARRAY`; Intel's 4.4.0 build and Debian 13's 4.3.3 are) appends
//! `instPrimID[RTC_MAX_INSTANCE_LEVEL_COUNT]` to `RTCHit` and `instPrimID[..][N]` to `RTCHitN`,
//! and writes it: `rtcIntersect1` on a bare 80-byte 4.2 `RTCRayHit` writes 4 bytes past its end.
//! The structs below have the 4.3+ layout (with `RTC_MAX_INSTANCE_LEVEL_COUNT = 1`, the default
//! build), and the containers of [`crate::rtc::abi`] add a trailing guard of unused bytes, so even
//! a build with more instance levels writes into memory we own. The fields read back (`tfar`, and
//! the hit's [`HitCore`]) come before any instance field and are at the same offsets in every
//! Embree 4 layout. `RTCRay`/`RTCRayN` are the shared [`Ray1`]/[`RayN`].
//!
//! `tests/embree_abi.rs` and the guard test of `tests/embree_oracle.rs` fill the guards with
//! sentinel bytes and check that Embree leaves them alone.

use crate::rtc::abi::{self as shared, HitCore, HitCoreN};
use crate::rtc::RawScene;
use std::os::raw::{c_int, c_void};

pub use crate::rtc::abi::{
    PaddedRay1, PaddedRayN, Ray1, RayN, ValidN, GUARD_1, GUARD_N, INVALID_ID,
};

/// `RTCHit` in the 4.3+ layout with instance arrays (36 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct Hit1 {
    /// Ng, u, v, primID, geomID.
    pub core: HitCore,
    /// Instance id per instance level.
    pub inst_id: [u32; 1],
    /// Instance primitive id per instance level (new in 4.3; absent from `embree4-sys`).
    pub inst_prim_id: [u32; 1],
}

impl Default for Hit1 {
    /// Every id invalid, normal and barycentrics zero.
    fn default() -> Self {
        Hit1 {
            core: HitCore::default(),
            inst_id: [INVALID_ID],
            inst_prim_id: [INVALID_ID],
        }
    }
}

/// `RTCHitN` in the 4.3+ layout with instance arrays (`9·4·N` bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct HitN<const N: usize> {
    /// Ng, u, v, primID, geomID per lane.
    pub core: HitCoreN<N>,
    /// Instance id per level and lane.
    pub inst_id: [[u32; N]; 1],
    /// Instance primitive id per level and lane (new in 4.3).
    pub inst_prim_id: [[u32; N]; 1],
}

impl<const N: usize> Default for HitN<N> {
    /// Every lane as [`Hit1::default`].
    fn default() -> Self {
        HitN {
            core: HitCoreN::default(),
            inst_id: [[INVALID_ID; N]; 1],
            inst_prim_id: [[INVALID_ID; N]; 1],
        }
    }
}

shared::hit_layouts!(Hit1, HitN);

/// `RTCRayHit` in the 4.3+ layout: 84 bytes of fields, 96 with alignment padding.
pub type RayHit1 = shared::RayHit1<Hit1>;
/// A [`RayHit1`] followed by [`GUARD_1`] bytes Embree must never touch.
pub type PaddedRayHit1 = shared::PaddedRayHit1<Hit1>;
/// `RTCRayHitN` (4.3+ layout) followed by [`GUARD_N`] unused bytes; 64-byte aligned.
pub type RayHitN<const N: usize> = shared::RayHitN<HitN<N>, N>;

/// What Embree 4's queries take besides the rays: nothing here. The optional
/// `RTCIntersectArguments`/`RTCOccludedArguments` are passed as null (Embree's defaults).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DefaultArguments;

/// `rtcIntersect4/8/16` and `rtcOccluded4/8/16` as declared below.
pub(crate) type PacketFn = unsafe extern "C" fn(*const c_int, RawScene, *mut c_void, *mut c_void);

// Our own declarations of the query entry points, typed with the layouts above (the symbols are
// the ones embree4-sys links; only the pointee types differ). The argument structs are passed as
// null, which Embree documents as "default arguments".
extern "C" {
    #[link_name = "rtcIntersect1"]
    pub(crate) fn rtc_intersect1(scene: RawScene, rayhit: *mut RayHit1, args: *mut c_void);
    #[link_name = "rtcOccluded1"]
    pub(crate) fn rtc_occluded1(scene: RawScene, ray: *mut Ray1, args: *mut c_void);
    #[link_name = "rtcIntersect4"]
    pub(crate) fn rtc_intersect4(
        valid: *const c_int,
        scene: RawScene,
        rayhit: *mut c_void,
        args: *mut c_void,
    );
    #[link_name = "rtcIntersect8"]
    pub(crate) fn rtc_intersect8(
        valid: *const c_int,
        scene: RawScene,
        rayhit: *mut c_void,
        args: *mut c_void,
    );
    #[link_name = "rtcIntersect16"]
    pub(crate) fn rtc_intersect16(
        valid: *const c_int,
        scene: RawScene,
        rayhit: *mut c_void,
        args: *mut c_void,
    );
    #[link_name = "rtcOccluded4"]
    pub(crate) fn rtc_occluded4(
        valid: *const c_int,
        scene: RawScene,
        ray: *mut c_void,
        args: *mut c_void,
    );
    #[link_name = "rtcOccluded8"]
    pub(crate) fn rtc_occluded8(
        valid: *const c_int,
        scene: RawScene,
        ray: *mut c_void,
        args: *mut c_void,
    );
    #[link_name = "rtcOccluded16"]
    pub(crate) fn rtc_occluded16(
        valid: *const c_int,
        scene: RawScene,
        ray: *mut c_void,
        args: *mut c_void,
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{align_of, offset_of, size_of};

    #[test]
    fn single_layout_matches_embree_4_4() {
        assert_eq!(size_of::<Ray1>(), 48);
        assert_eq!(size_of::<Hit1>(), 36);
        assert_eq!(offset_of!(RayHit1, hit), 48);
        assert_eq!(
            offset_of!(RayHit1, hit) + offset_of!(Hit1, core) + offset_of!(HitCore, prim_id),
            68
        );
        assert_eq!(offset_of!(Hit1, inst_id), 28);
        // instPrimID sits exactly where the 4.2 struct (embree4-sys) ends.
        assert_eq!(
            offset_of!(RayHit1, hit) + offset_of!(Hit1, inst_prim_id),
            size_of::<embree4_sys::RTCRayHit>()
        );
        assert_eq!(size_of::<RayHit1>(), 96);
        assert_eq!(size_of::<PaddedRayHit1>(), 96 + GUARD_1);
        assert_eq!(offset_of!(PaddedRayHit1, guard), 96);
        assert!(align_of::<PaddedRayHit1>() >= 16);
        let h = Hit1::default();
        assert_eq!(
            (h.core.geom_id, h.core.prim_id, h.inst_id, h.inst_prim_id),
            (INVALID_ID, INVALID_ID, [INVALID_ID], [INVALID_ID])
        );
    }

    #[test]
    fn packet_layouts_match_embree_4_4() {
        fn check<const N: usize>(sys_size: usize) {
            let lane = 4 * N;
            assert_eq!(size_of::<RayN<N>>(), 12 * lane);
            assert_eq!(size_of::<HitN<N>>(), 9 * lane);
            assert_eq!(offset_of!(RayHitN<N>, hit), 12 * lane);
            assert_eq!(offset_of!(HitN<N>, inst_id), 7 * lane);
            // The 4.2 RTCRayHitN ends where our instPrimID starts.
            assert_eq!(
                offset_of!(RayHitN<N>, hit) + offset_of!(HitN<N>, inst_prim_id),
                sys_size
            );
            assert_eq!(offset_of!(RayHitN<N>, guard), 21 * lane);
            assert!(size_of::<RayHitN<N>>() >= 21 * lane + GUARD_N);
            assert_eq!(align_of::<RayHitN<N>>() % lane, 0);
            assert_eq!(align_of::<ValidN<N>>() % lane, 0);
        }
        check::<4>(size_of::<embree4_sys::RTCRayHit4>());
        check::<8>(size_of::<embree4_sys::RTCRayHit8>());
        check::<16>(size_of::<embree4_sys::RTCRayHit16>());
    }
}
