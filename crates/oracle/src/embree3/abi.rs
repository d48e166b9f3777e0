//! The Embree 3.x (3.13.5) structs the Embree 3 oracle hands to the library, declared by hand
//! from `include/embree3/rtcore_{common,ray,scene}.h` of tag v3.13.5, with trailing guard bytes.
//!
//! Differences from Embree 4 that matter here:
//! - `RTCHit` is `RTC_ALIGN(16)` and has no `instPrimID`: 28 bytes of fields, 32 with padding,
//!   so `RTCRayHit` is 80 bytes (4.3+/4.4: 96).
//! - `RTCHitN` is `8·4·N` bytes (no `instPrimID[..][N]`).
//! - Every query takes an `RTCIntersectContext*` (4.x: an optional arguments struct), which must
//!   be initialised by `rtcInitIntersectContext`, an inline function in the header: done in Rust
//!   by [`IntersectContext::new`].
//!
//! `RTCRay` and `RTCRayN` are the same in 3.13.5 as in 4.4 (48 bytes; structure of arrays), so
//! the Embree 4 oracle's [`Ray1`] and [`RayN`] are reused. `RTC_MAX_INSTANCE_LEVEL_COUNT` is 1
//! and `RTC_MIN_WIDTH` is off in the default build (Debian's); were either different, the fields
//! written would move *into* the guard, never past it, and the guard test would fail.
//!
//! `tests/embree3_oracle.rs` fills every guard with sentinel bytes and checks that Embree 3
//! leaves them alone.

pub use crate::embree::abi::{Ray1, RayN, ValidN, INVALID_ID};
use std::os::raw::c_void;

/// Bytes of unused room after a single ray/hit or a context.
pub const GUARD_1: usize = 64;
/// Bytes of unused room after a packet (two more 16-lane `u32` arrays and more).
pub const GUARD_N: usize = 4 * 16 * 2 + 64;
/// `RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT` (= `NONE` = 0), what `rtcInitIntersectContext` sets.
pub const CONTEXT_FLAG_INCOHERENT: u32 = 0;

/// `RTCHit` of Embree 3.x: 16-byte aligned, 32 bytes.
#[repr(C, align(16))]
#[derive(Clone, Copy, Debug, Default)]
pub struct Hit1 {
    /// Unnormalised geometric normal x.
    pub ng_x: f32,
    /// Unnormalised geometric normal y.
    pub ng_y: f32,
    /// Unnormalised geometric normal z.
    pub ng_z: f32,
    /// Barycentric weight of vertex 1.
    pub u: f32,
    /// Barycentric weight of vertex 2.
    pub v: f32,
    /// Primitive (triangle) id.
    pub prim_id: u32,
    /// Geometry id ([`INVALID_ID`] when there is no hit).
    pub geom_id: u32,
    /// Instance id per instance level (`RTC_MAX_INSTANCE_LEVEL_COUNT` = 1).
    pub inst_id: [u32; 1],
}

/// `RTCRayHit` of Embree 3.x: 80 bytes.
#[repr(C, align(16))]
#[derive(Clone, Copy, Debug, Default)]
pub struct RayHit1 {
    /// The ray.
    pub ray: Ray1,
    /// The hit.
    pub hit: Hit1,
}

/// A [`RayHit1`] followed by [`GUARD_1`] bytes Embree must never touch.
#[repr(C, align(16))]
#[derive(Clone, Copy, Debug)]
pub struct PaddedRayHit1 {
    /// The ray and hit handed to `rtcIntersect1`.
    pub rayhit: RayHit1,
    /// Unused room.
    pub guard: [u8; GUARD_1],
}

/// A [`Ray1`] followed by [`GUARD_1`] bytes, for `rtcOccluded1`.
#[repr(C, align(16))]
#[derive(Clone, Copy, Debug)]
pub struct PaddedRay1 {
    /// The ray handed to `rtcOccluded1`.
    pub ray: Ray1,
    /// Unused room.
    pub guard: [u8; GUARD_1],
}

/// `RTCHitN` of Embree 3.x for `N` = 4, 8 or 16 lanes (`8·4·N` bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct HitN<const N: usize> {
    /// Normal x per lane.
    pub ng_x: [f32; N],
    /// Normal y per lane.
    pub ng_y: [f32; N],
    /// Normal z per lane.
    pub ng_z: [f32; N],
    /// Barycentric u per lane.
    pub u: [f32; N],
    /// Barycentric v per lane.
    pub v: [f32; N],
    /// Primitive id per lane.
    pub prim_id: [u32; N],
    /// Geometry id per lane.
    pub geom_id: [u32; N],
    /// Instance id per level and lane.
    pub inst_id: [[u32; N]; 1],
}

/// `RTCRayHitN` of Embree 3.x followed by [`GUARD_N`] unused bytes; 64-byte aligned (covers the
/// 16/32/64-byte alignment of `RTCRayHit4/8/16`).
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug)]
pub struct RayHitN<const N: usize> {
    /// The rays.
    pub ray: RayN<N>,
    /// The hits.
    pub hit: HitN<N>,
    /// Unused room.
    pub guard: [u8; GUARD_N],
}

/// `RTCRayN` followed by [`GUARD_N`] unused bytes, for `rtcOccludedN`; 64-byte aligned.
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug)]
pub struct PaddedRayN<const N: usize> {
    /// The rays.
    pub ray: RayN<N>,
    /// Unused room.
    pub guard: [u8; GUARD_N],
}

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
    fn default() -> Self {
        PaddedContext {
            context: IntersectContext::new(),
            guard: [0; GUARD_1],
        }
    }
}

impl<const N: usize> Default for HitN<N> {
    fn default() -> Self {
        HitN {
            ng_x: [0.0; N],
            ng_y: [0.0; N],
            ng_z: [0.0; N],
            u: [0.0; N],
            v: [0.0; N],
            prim_id: [INVALID_ID; N],
            geom_id: [INVALID_ID; N],
            inst_id: [[INVALID_ID; N]; 1],
        }
    }
}

impl<const N: usize> Default for RayHitN<N> {
    fn default() -> Self {
        RayHitN {
            ray: RayN::default(),
            hit: HitN::default(),
            guard: [0; GUARD_N],
        }
    }
}

impl<const N: usize> Default for PaddedRayN<N> {
    fn default() -> Self {
        PaddedRayN {
            ray: RayN::default(),
            guard: [0; GUARD_N],
        }
    }
}

impl Default for PaddedRayHit1 {
    fn default() -> Self {
        PaddedRayHit1 {
            rayhit: RayHit1::default(),
            guard: [0; GUARD_1],
        }
    }
}

impl Default for PaddedRay1 {
    fn default() -> Self {
        PaddedRay1 {
            ray: Ray1::default(),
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
        assert_eq!(offset_of!(Hit1, prim_id), 20);
        assert_eq!(offset_of!(Hit1, geom_id), 24);
        assert_eq!(offset_of!(Hit1, inst_id), 28);
        assert_eq!(offset_of!(RayHit1, hit), 48);
        assert_eq!(size_of::<RayHit1>(), 80);
        assert_eq!(offset_of!(PaddedRayHit1, guard), 80);
        assert_eq!(size_of::<PaddedRayHit1>(), 80 + GUARD_1);
        assert_eq!(offset_of!(PaddedRay1, guard), 48);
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
            assert_eq!(offset_of!(HitN<N>, prim_id), 5 * lane);
            assert_eq!(offset_of!(HitN<N>, geom_id), 6 * lane);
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
