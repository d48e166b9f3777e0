//! The memory layouts every supported Embree shares, and the padded containers the wrapper hands
//! to Embree with each version's own hit structs inside.
//!
//! `RTCRay` (48 bytes, 16-byte aligned) and `RTCRayN` (structure of arrays) are the same in
//! Embree 3.13.5 and 4.4, and so are the first seven fields of `RTCHit`/`RTCHitN` (Ng, u, v,
//! primID, geomID: [`HitCore`], [`HitCoreN`]), the only hit fields the wrapper reads back. What
//! follows them differs: 3.x has `instID` and aligns `RTCHit` to 16 bytes, 4.3+ adds
//! `instPrimID` (the ABI trap of `embree4-sys`'s 4.2 headers). Each version declares its own
//! hit structs around the shared core (`crate::embree::abi`, `crate::embree3::abi`) and plugs them
//! into the containers here, which add guard bytes Embree must never write: [`PaddedRayHit1`],
//! [`PaddedRay1`], [`RayHitN`], [`PaddedRayN`].

use accel_core::{Hit, Ray};
use std::fmt;

/// Bytes of unused room after a single ray/hit or a context (more than any known layout change
/// needs).
pub const GUARD_1: usize = 64;
/// Bytes of unused room after a packet (`4·16·2 + 64`: two more 16-lane `u32` arrays and more).
pub const GUARD_N: usize = 4 * 16 * 2 + 64;
/// Value of `geomID`/`primID`/`instID`/`instPrimID` meaning "none" (`RTC_INVALID_GEOMETRY_ID`).
pub const INVALID_ID: u32 = u32::MAX;

/// `RTCRay`: unchanged from 3.13.5 to 4.4 (48 bytes, 16-byte aligned).
#[repr(C, align(16))]
#[derive(Clone, Copy, Debug, Default)]
pub struct Ray1 {
    /// Origin x.
    pub org_x: f32,
    /// Origin y.
    pub org_y: f32,
    /// Origin z.
    pub org_z: f32,
    /// Start of the ray segment.
    pub tnear: f32,
    /// Direction x.
    pub dir_x: f32,
    /// Direction y.
    pub dir_y: f32,
    /// Direction z.
    pub dir_z: f32,
    /// Motion-blur time (always 0 here).
    pub time: f32,
    /// End of the segment; the hit distance after `rtcIntersect1`, `-inf` after an occluded hit.
    pub tfar: f32,
    /// Ray mask (must be non-zero in Embree 4 to hit anything; we use `0xFFFF_FFFF`).
    pub mask: u32,
    /// Ray id (unused by Embree for triangles).
    pub id: u32,
    /// Ray flags (0).
    pub flags: u32,
}

impl From<&Ray> for Ray1 {
    /// The Embree single ray for `ray`: mask all ones, id 0, flags 0, time 0.
    fn from(ray: &Ray) -> Ray1 {
        Ray1 {
            org_x: ray.org.x,
            org_y: ray.org.y,
            org_z: ray.org.z,
            tnear: ray.t_min,
            dir_x: ray.dir.x,
            dir_y: ray.dir.y,
            dir_z: ray.dir.z,
            time: 0.0,
            tfar: ray.t_max,
            mask: u32::MAX,
            id: 0,
            flags: 0,
        }
    }
}

/// `RTCRayN` for `N` = 4, 8 or 16 lanes (structure of arrays; unchanged from 3.13.5 to 4.4).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct RayN<const N: usize> {
    /// Origin x per lane.
    pub org_x: [f32; N],
    /// Origin y per lane.
    pub org_y: [f32; N],
    /// Origin z per lane.
    pub org_z: [f32; N],
    /// Segment start per lane.
    pub tnear: [f32; N],
    /// Direction x per lane.
    pub dir_x: [f32; N],
    /// Direction y per lane.
    pub dir_y: [f32; N],
    /// Direction z per lane.
    pub dir_z: [f32; N],
    /// Time per lane.
    pub time: [f32; N],
    /// Segment end per lane (hit distance, or `-inf` when occluded).
    pub tfar: [f32; N],
    /// Mask per lane.
    pub mask: [u32; N],
    /// Id per lane.
    pub id: [u32; N],
    /// Flags per lane.
    pub flags: [u32; N],
}

impl<const N: usize> Default for RayN<N> {
    fn default() -> Self {
        RayN {
            org_x: [0.0; N],
            org_y: [0.0; N],
            org_z: [0.0; N],
            tnear: [0.0; N],
            dir_x: [0.0; N],
            dir_y: [0.0; N],
            dir_z: [0.0; N],
            time: [0.0; N],
            tfar: [0.0; N],
            mask: [0; N],
            id: [0; N],
            flags: [0; N],
        }
    }
}

impl<const N: usize> RayN<N> {
    /// Fill the first `rays.len()` lanes (at most `N`): mask all ones, id = lane, flags 0,
    /// time 0. The other lanes keep their values and must be masked off by the caller.
    pub fn fill(&mut self, rays: &[Ray]) {
        for (i, ray) in rays.iter().enumerate().take(N) {
            self.org_x[i] = ray.org.x;
            self.org_y[i] = ray.org.y;
            self.org_z[i] = ray.org.z;
            self.tnear[i] = ray.t_min;
            self.dir_x[i] = ray.dir.x;
            self.dir_y[i] = ray.dir.y;
            self.dir_z[i] = ray.dir.z;
            self.time[i] = 0.0;
            self.tfar[i] = ray.t_max;
            self.mask[i] = u32::MAX;
            self.id[i] = i as u32;
            self.flags[i] = 0;
        }
    }
}

/// The first seven fields of `RTCHit` in every supported version (28 bytes): what a query writes
/// and the wrapper reads back.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HitCore {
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
}

impl Default for HitCore {
    /// Zero normal and barycentrics, no primitive, no geometry (what the wrapper hands Embree).
    fn default() -> Self {
        HitCore {
            ng_x: 0.0,
            ng_y: 0.0,
            ng_z: 0.0,
            u: 0.0,
            v: 0.0,
            prim_id: INVALID_ID,
            geom_id: INVALID_ID,
        }
    }
}

impl HitCore {
    /// The crate's hit at distance `t` (the ray's `tfar` after the query); `None` when
    /// `geomID` is invalid.
    pub fn hit(&self, t: f32) -> Option<Hit> {
        (self.geom_id != INVALID_ID).then_some(Hit {
            t,
            prim: self.prim_id,
            u: self.u,
            v: self.v,
        })
    }
}

/// The first seven arrays of `RTCHitN` in every supported version (`7·4·N` bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HitCoreN<const N: usize> {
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
}

impl<const N: usize> Default for HitCoreN<N> {
    /// Every lane as [`HitCore::default`].
    fn default() -> Self {
        HitCoreN {
            ng_x: [0.0; N],
            ng_y: [0.0; N],
            ng_z: [0.0; N],
            u: [0.0; N],
            v: [0.0; N],
            prim_id: [INVALID_ID; N],
            geom_id: [INVALID_ID; N],
        }
    }
}

impl<const N: usize> HitCoreN<N> {
    /// Lane `i`'s hit at distance `t`; `None` when its `geomID` is invalid or `i ≥ N`.
    pub fn hit(&self, i: usize, t: f32) -> Option<Hit> {
        let geom = *self.geom_id.get(i)?;
        (geom != INVALID_ID).then_some(Hit {
            t,
            prim: self.prim_id[i],
            u: self.u[i],
            v: self.v[i],
        })
    }
}

/// A version's `RTCHit`: the shared [`HitCore`] first, then that version's instance fields;
/// `Default` is what the wrapper hands Embree before a query (every id invalid).
pub trait Hit1Layout: Copy + Default + fmt::Debug {
    /// The shared leading fields.
    fn core(&self) -> &HitCore;
}

/// A version's `RTCHitN` for `N` lanes: the shared [`HitCoreN`] first, then that version's
/// instance arrays; `Default` as for [`Hit1Layout`].
pub trait HitLanes<const N: usize>: Copy + Default + fmt::Debug {
    /// The shared leading arrays.
    fn core(&self) -> &HitCoreN<N>;
}

/// Implement [`Hit1Layout`] for a version's `RTCHit` and [`HitLanes`] for its `RTCHitN`, both
/// declared with the shared core as their first field, `core`.
macro_rules! hit_layouts {
    ($hit1:ident, $hitn:ident) => {
        impl $crate::rtc::abi::Hit1Layout for $hit1 {
            fn core(&self) -> &$crate::rtc::abi::HitCore {
                &self.core
            }
        }
        impl<const N: usize> $crate::rtc::abi::HitLanes<N> for $hitn<N> {
            fn core(&self) -> &$crate::rtc::abi::HitCoreN<N> {
                &self.core
            }
        }
    };
}
pub(crate) use hit_layouts;

/// `RTCRayHit` with the hit layout `H` of one version (4.3+: 96 bytes, 3.x: 80).
#[repr(C, align(16))]
#[derive(Clone, Copy, Debug, Default)]
pub struct RayHit1<H> {
    /// The ray.
    pub ray: Ray1,
    /// The hit.
    pub hit: H,
}

/// A [`RayHit1`] followed by [`GUARD_1`] bytes Embree must never touch.
#[repr(C, align(16))]
#[derive(Clone, Copy, Debug)]
pub struct PaddedRayHit1<H> {
    /// The ray and hit handed to `rtcIntersect1`.
    pub rayhit: RayHit1<H>,
    /// Unused room.
    pub guard: [u8; GUARD_1],
}

impl<H: Default> Default for PaddedRayHit1<H> {
    fn default() -> Self {
        PaddedRayHit1 {
            rayhit: RayHit1::default(),
            guard: [0; GUARD_1],
        }
    }
}

impl<H: Default> PaddedRayHit1<H> {
    /// `ray` with an unset hit ([`Hit1Layout`]'s default) and a zero guard.
    pub fn new(ray: &Ray) -> Self {
        let mut p = Self::default();
        p.rayhit.ray = Ray1::from(ray);
        p
    }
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

impl Default for PaddedRay1 {
    fn default() -> Self {
        PaddedRay1 {
            ray: Ray1::default(),
            guard: [0; GUARD_1],
        }
    }
}

/// `RTCRayHitN` with the hit layout `H` of one version, followed by [`GUARD_N`] unused bytes;
/// 64-byte aligned, which covers the 16/32/64-byte alignment Embree requires for 4/8/16 lanes.
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug)]
pub struct RayHitN<H, const N: usize> {
    /// The rays.
    pub ray: RayN<N>,
    /// The hits.
    pub hit: H,
    /// Unused room.
    pub guard: [u8; GUARD_N],
}

impl<H: Default, const N: usize> Default for RayHitN<H, N> {
    fn default() -> Self {
        RayHitN {
            ray: RayN::default(),
            hit: H::default(),
            guard: [0; GUARD_N],
        }
    }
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

impl<const N: usize> Default for PaddedRayN<N> {
    fn default() -> Self {
        PaddedRayN {
            ray: RayN::default(),
            guard: [0; GUARD_N],
        }
    }
}

/// The lane mask of a packet query: `-1` active, `0` inactive; 64-byte aligned.
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug)]
pub struct ValidN<const N: usize>(pub [i32; N]);

impl<const N: usize> ValidN<N> {
    /// The first `active` lanes active, the rest inactive.
    pub fn first(active: usize) -> Self {
        let mut v = [0i32; N];
        v.iter_mut().take(active).for_each(|x| *x = -1);
        ValidN(v)
    }
}

/// A packet width as a type: `Lanes<4>`, `Lanes<8>`, `Lanes<16>` implement [`Width`].
#[derive(Clone, Copy, Debug)]
pub struct Lanes<const N: usize>;

mod sealed {
    pub trait Sealed {}
    impl Sealed for super::Lanes<4> {}
    impl Sealed for super::Lanes<8> {}
    impl Sealed for super::Lanes<16> {}
}

/// The packet widths Embree has entry points for (`rtcIntersect4/8/16`, `rtcOccluded4/8/16`);
/// sealed, so a packet call of another width does not compile.
pub trait Width: sealed::Sealed {
    /// Position of this width in [`PACKET_WIDTHS`](crate::rtc::PACKET_WIDTHS) (4, 8, 16).
    const SLOT: usize;

    /// The entry among one per width (in the order 4, 8, 16) that belongs to this width.
    fn pick<T: Copy>(per_width: [T; 3]) -> T {
        per_width[Self::SLOT]
    }
}

impl Width for Lanes<4> {
    const SLOT: usize = 0;
}
impl Width for Lanes<8> {
    const SLOT: usize = 1;
}
impl Width for Lanes<16> {
    const SLOT: usize = 2;
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{align_of, offset_of, size_of};

    #[test]
    fn shared_layouts() {
        assert_eq!(size_of::<Ray1>(), 48);
        assert_eq!(align_of::<Ray1>(), 16);
        assert_eq!(offset_of!(Ray1, tfar), 32);
        assert_eq!(size_of::<HitCore>(), 28);
        assert_eq!(offset_of!(HitCore, prim_id), 20);
        assert_eq!(offset_of!(HitCore, geom_id), 24);
        assert_eq!(offset_of!(PaddedRay1, guard), 48);
        fn packet<const N: usize>() {
            let lane = 4 * N;
            assert_eq!(size_of::<RayN<N>>(), 12 * lane);
            assert_eq!(size_of::<HitCoreN<N>>(), 7 * lane);
            assert_eq!(offset_of!(HitCoreN<N>, prim_id), 5 * lane);
            assert_eq!(offset_of!(HitCoreN<N>, geom_id), 6 * lane);
            assert_eq!(offset_of!(PaddedRayN<N>, guard), 12 * lane);
            assert_eq!(align_of::<PaddedRayN<N>>() % lane, 0);
            assert_eq!(align_of::<ValidN<N>>() % lane, 0);
        }
        packet::<4>();
        packet::<8>();
        packet::<16>();
    }

    #[test]
    fn valid_mask() {
        assert_eq!(ValidN::<4>::first(3).0, [-1, -1, -1, 0]);
        assert_eq!(ValidN::<8>::first(0).0, [0; 8]);
        assert_eq!(ValidN::<16>::first(16).0, [-1; 16]);
    }

    #[test]
    fn widths_pick_their_entry() {
        let fns = ["4", "8", "16"];
        assert_eq!(<Lanes<4> as Width>::pick(fns), "4");
        assert_eq!(<Lanes<8> as Width>::pick(fns), "8");
        assert_eq!(<Lanes<16> as Width>::pick(fns), "16");
    }

    #[test]
    fn rays_and_hits_convert() {
        let r = Ray::new(
            accel_core::Vec3::new(1.0, 2.0, 3.0),
            accel_core::Vec3::new(0.0, 0.0, -1.0),
            0.5,
            9.0,
        );
        let r1 = Ray1::from(&r);
        assert_eq!(
            (r1.org_x, r1.org_z, r1.tnear, r1.dir_z, r1.tfar, r1.mask),
            (1.0, 3.0, 0.5, -1.0, 9.0, u32::MAX)
        );
        let mut p = RayN::<4>::default();
        p.fill(&[r, r]);
        assert_eq!(
            (p.org_y, p.mask, p.id),
            (
                [2.0, 2.0, 0.0, 0.0],
                [u32::MAX, u32::MAX, 0, 0],
                [0, 1, 0, 0]
            )
        );
        let mut h = HitCore::default();
        assert_eq!(h.hit(1.0), None);
        h.geom_id = 0;
        h.prim_id = 7;
        h.u = 0.25;
        assert_eq!(
            h.hit(2.0),
            Some(Hit {
                t: 2.0,
                prim: 7,
                u: 0.25,
                v: 0.0
            })
        );
        let mut n = HitCoreN::<4>::default();
        n.geom_id[1] = 0;
        n.prim_id[1] = 3;
        assert_eq!(n.hit(0, 1.0), None);
        assert_eq!(n.hit(1, 1.5).map(|h| (h.t, h.prim)), Some((1.5, 3)));
        assert_eq!(
            n.hit(4, 1.0),
            None,
            "a lane past the packet is no hit, not a panic"
        );
    }
}
