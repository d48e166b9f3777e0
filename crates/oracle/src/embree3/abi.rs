//! The Embree 3.x (3.13.5) structs the Embree 3 oracle hands to the library, declared by hand
//! from `include/embree3/rtcore_{common,ray,scene}.h` of tag v3.13.5; the containers of
//! [`crate::rtc::abi`] add trailing guard bytes.
//!
//! Differences from Embree 4 that matter here:
//! - `RTCHit` is `RTC_ALIGN(16)` and has no `instPrimID`: 28 bytes of fields, 32 with padding,
//!   so `RTCRayHit` is 80 bytes (4.3+/4.4: 96).
//! - `RTCHitN` is `8·4·N` bytes (no `instPrimID[..][N]`).
//! - Every query takes an `RTCIntersectContext*` (4.x: an optional arguments struct), which must
//!   be initialised by `rtcInitIntersectContext`, an inline function in the header: done in Rust
//!   by [`IntersectContext::new`].
//!
//! `RTCRay` and `RTCRayN` are the same in 3.13.5 as in 4.4 (48 bytes; structure of arrays), and
//! so are the hit fields read back ([`HitCore`]): both are shared with Embree 4 through
//! [`crate::rtc::abi`]. `RTC_MAX_INSTANCE_LEVEL_COUNT` is 1 and `RTC_MIN_WIDTH` is off in the
//! default build (Debian's); were either different, the fields written would move *into* the
//! guard, never past it, and the guard test would fail.
//!
//! The guard test of `tests/embree_oracle.rs` fills every guard with sentinel bytes and checks
//! that Embree 3 leaves them alone.

use crate::rtc::abi::{self as shared, HitCore, HitCoreN};
use std::os::raw::c_void;

pub use crate::rtc::abi::{
    PaddedRay1, PaddedRayN, Ray1, RayN, ValidN, GUARD_1, GUARD_N, INVALID_ID,
};

/// `RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT` (= `NONE` = 0), what `rtcInitIntersectContext` sets.
pub const CONTEXT_FLAG_INCOHERENT: u32 = 0;

/// `RTCHit` of Embree 3.x: 16-byte aligned, 32 bytes.
#[repr(C, align(16))]
#[derive(Clone, Copy, Debug)]
pub struct Hit1 {
    /// Ng, u, v, primID, geomID.
    pub core: HitCore,
    /// Instance id per instance level (`RTC_MAX_INSTANCE_LEVEL_COUNT` = 1).
    pub inst_id: [u32; 1],
}

impl Default for Hit1 {
    /// Every id invalid, normal and barycentrics zero.
    fn default() -> Self {
        Hit1 {
            core: HitCore::default(),
            inst_id: [INVALID_ID],
        }
    }
}

/// `RTCHitN` of Embree 3.x for `N` = 4, 8 or 16 lanes (`8·4·N` bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct HitN<const N: usize> {
    /// Ng, u, v, primID, geomID per lane.
    pub core: HitCoreN<N>,
    /// Instance id per level and lane.
    pub inst_id: [[u32; N]; 1],
}

impl<const N: usize> Default for HitN<N> {
    /// Every lane as [`Hit1::default`].
    fn default() -> Self {
        HitN {
            core: HitCoreN::default(),
            inst_id: [[INVALID_ID; N]; 1],
        }
    }
}

shared::hit_layouts!(Hit1, HitN);

/// `RTCRayHit` of Embree 3.x: 80 bytes.
pub type RayHit1 = shared::RayHit1<Hit1>;
/// A [`RayHit1`] followed by [`GUARD_1`] bytes Embree must never touch.
pub type PaddedRayHit1 = shared::PaddedRayHit1<Hit1>;
/// `RTCRayHitN` of Embree 3.x followed by [`GUARD_N`] unused bytes; 64-byte aligned (covers the
/// 16/32/64-byte alignment of `RTCRayHit4/8/16`).
pub type RayHitN<const N: usize> = shared::RayHitN<HitN<N>, N>;

/// `RTCIntersectContext` of the 3.x API (default build: `RTC_MAX_INSTANCE_LEVEL_COUNT` = 1,
/// no `RTC_MIN_WIDTH`): flags, filter function, instance id stack.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct IntersectContext {
    /// `enum RTCIntersectContextFlags`.
    pub flags: u32,
    /// `RTCFilterFunctionN` (null: no filter).
    pub filter: *const c_void,
    /// The current stack of instance ids.
    pub inst_id: [u32; 1],
}

/// An [`IntersectContext`] followed by [`GUARD_1`] bytes (a build with more instance levels or
/// `RTC_MIN_WIDTH` would read fields that fall into them; they hold zeros, the initial values).
#[repr(C, align(16))]
#[derive(Clone, Copy, Debug)]
pub struct PaddedContext {
    /// The context handed to every query.
    pub context: IntersectContext,
    /// Unused room.
    pub guard: [u8; GUARD_1],
}

impl IntersectContext {
    /// What `rtcInitIntersectContext` (inline in `rtcore_common.h`) sets: incoherent, no
    /// filter, every instance id invalid.
    pub fn new() -> Self {
        IntersectContext {
            flags: CONTEXT_FLAG_INCOHERENT,
            filter: std::ptr::null(),
            inst_id: [INVALID_ID],
        }
    }
}

impl Default for IntersectContext {
    fn default() -> Self {
        Self::new()
    }
}

impl Default for PaddedContext {
    /// An initialised context and a zero guard (what every wrapper query passes).
    fn default() -> Self {
        PaddedContext {
            context: IntersectContext::new(),
            guard: [0; GUARD_1],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{align_of, offset_of, size_of};

    #[test]
    fn single_layout_matches_embree_3_13() {
        assert_eq!(size_of::<Ray1>(), 48);
        assert_eq!(size_of::<Hit1>(), 32);
        assert_eq!(align_of::<Hit1>(), 16);
        assert_eq!(offset_of!(Hit1, core) + offset_of!(HitCore, prim_id), 20);
        assert_eq!(offset_of!(Hit1, core) + offset_of!(HitCore, geom_id), 24);
        assert_eq!(offset_of!(Hit1, inst_id), 28);
        assert_eq!(offset_of!(RayHit1, hit), 48);
        assert_eq!(size_of::<RayHit1>(), 80);
        assert_eq!(offset_of!(PaddedRayHit1, guard), 80);
        assert_eq!(size_of::<PaddedRayHit1>(), 80 + GUARD_1);
        assert_eq!(offset_of!(PaddedRay1, guard), 48);
        let h = Hit1::default();
        assert_eq!(
            (h.core.geom_id, h.core.prim_id, h.inst_id),
            (INVALID_ID, INVALID_ID, [INVALID_ID])
        );
    }

    #[test]
    fn context_layout_matches_embree_3_13() {
        assert_eq!(offset_of!(IntersectContext, flags), 0);
        assert_eq!(offset_of!(IntersectContext, filter), 8);
        assert_eq!(offset_of!(IntersectContext, inst_id), 16);
        assert_eq!(size_of::<IntersectContext>(), 24);
        assert_eq!(offset_of!(PaddedContext, guard), 24);
        let c = IntersectContext::new();
        assert_eq!(c.flags, 0);
        assert!(c.filter.is_null());
        assert_eq!(c.inst_id, [u32::MAX]);
    }

    #[test]
    fn packet_layouts_match_embree_3_13() {
        fn check<const N: usize>() {
            let lane = 4 * N;
            assert_eq!(size_of::<RayN<N>>(), 12 * lane);
            assert_eq!(size_of::<HitN<N>>(), 8 * lane);
            assert_eq!(offset_of!(RayHitN<N>, hit), 12 * lane);
            assert_eq!(
                offset_of!(HitN<N>, core) + offset_of!(HitCoreN<N>, prim_id),
                5 * lane
            );
            assert_eq!(
                offset_of!(HitN<N>, core) + offset_of!(HitCoreN<N>, geom_id),
                6 * lane
            );
            assert_eq!(offset_of!(HitN<N>, inst_id), 7 * lane);
            assert_eq!(offset_of!(RayHitN<N>, guard), 20 * lane);
            assert!(size_of::<RayHitN<N>>() >= 20 * lane + GUARD_N);
            assert_eq!(offset_of!(PaddedRayN<N>, guard), 12 * lane);
            assert_eq!(align_of::<RayHitN<N>>() % lane, 0);
            assert_eq!(align_of::<PaddedRayN<N>>() % lane, 0);
        }
        check::<4>();
        check::<8>();
        check::<16>();
    }
}
