//! Intel Embree 4, linked through `embree4-sys`, as the wrapper's first API version
//! ([`Embree4`]): [`EmbreeDevice`] and [`EmbreeScene`] are [`crate::rtc`]'s generic device and
//! scene on it.
//!
//! Every ray/hit struct handed to Embree has the 4.3+ layout and trailing room (see [`abi`]):
//! the 4.2 structs of `embree4-sys` are too small for Embree 4.3+/4.4, which writes
//! `instPrimID` past their end. The version check refuses anything but 4.3.x and 4.4.x.

pub mod abi;

use crate::rtc::abi::{Lanes, PaddedRay1, PaddedRayHit1, PaddedRayN, RayHitN, ValidN, Width};
use crate::rtc::{
    self, EmbreeApi, ErrorFn, MemoryFn, RawDevice, RawGeometry, RawScene, Sealed, SharedBuffer,
};
use embree4_sys as sys;
use std::os::raw::{c_char, c_void};
use std::sync::Arc;

pub use crate::rtc::{
    check_isa, DeviceInfo, EmbreeBuildInfo, EmbreeConfig, EmbreeError, EmbreeVersion, Quality,
    ISAS, PACKET_WIDTHS,
};

/// Embree versions this wrapper is written for (the 4.3+ ray/hit layouts with `instPrimID`).
pub const SUPPORTED_VERSIONS: &str = "4.3.x, 4.4.x";

/// The Embree 4 linked into the binary (through `embree4-sys`, found by `build.rs`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Embree4;

/// An Embree 4 device.
pub type EmbreeDevice = rtc::Device<Embree4>;
/// A committed Embree 4 scene.
pub type EmbreeScene = rtc::Scene<Embree4>;

impl Sealed for Embree4 {}

// Our own declarations of the two calls whose C enum (`RTCError`) may carry values the 4.2
// headers lack (4.3 added RTC_ERROR_LEVEL_ZERO_RAYTRACING_SUPPORT_MISSING = 7): receiving an
// out-of-range value into embree4-sys's Rust enum would be undefined behaviour, a `u32` is not.
extern "C" {
    #[link_name = "rtcGetDeviceError"]
    fn rtc_get_device_error(device: sys::RTCDevice) -> u32;
    #[link_name = "rtcSetDeviceErrorFunction"]
    fn rtc_set_device_error_function(device: sys::RTCDevice, f: Option<ErrorFn>, user: *mut c_void);
}

fn quality(q: Quality) -> sys::RTCBuildQuality {
    match q {
        Quality::Low => sys::RTCBuildQuality::LOW,
        Quality::Medium => sys::RTCBuildQuality::MEDIUM,
        Quality::High => sys::RTCBuildQuality::HIGH,
    }
}

// SAFETY: every method calls the embree4-sys function of its name (the linked library, which is
// never unloaded), or for the error functions and queries our declarations of the same symbols
// with `u32` codes and the 4.3+ layouts of `abi`; `Hit1`/`HitN` are those layouts, which Embree
// 4.3/4.4 (the only versions `check_version` accepts) read and write within.
unsafe impl EmbreeApi for Embree4 {
    const FAMILY: &'static str = "embree";
    const EARLIER_CALL: &'static str = "an earlier Embree call (found before a scene build)";
    type Error = EmbreeError;
    type Hit1 = abi::Hit1;
    type HitN<const N: usize> = abi::HitN<N>;
    type Context = abi::DefaultArguments;

    fn default_library() -> Result<Arc<Embree4>, EmbreeError> {
        Ok(Arc::new(Embree4))
    }

    /// 4.3.x and 4.4.x only: 4.2 and older lack `instPrimID`, later versions are unknown.
    fn supports(v: EmbreeVersion) -> bool {
        v.major == 4 && (v.minor == 3 || v.minor == 4)
    }

    fn unsupported(v: EmbreeVersion) -> EmbreeError {
        EmbreeError::UnsupportedVersion {
            found: v.to_string(),
            supported: SUPPORTED_VERSIONS,
        }
    }

    fn library_path(&self) -> Option<&str> {
        None
    }

    unsafe fn new_device(&self, config: *const c_char) -> RawDevice {
        // SAFETY: the caller passes a NUL-terminated string.
        unsafe { sys::rtcNewDevice(config) as RawDevice }
    }

    unsafe fn release_device(&self, device: RawDevice) {
        // SAFETY: the caller passes a live device it owns a reference to.
        unsafe { sys::rtcReleaseDevice(device as sys::RTCDevice) }
    }

    unsafe fn device_version(&self, device: RawDevice) -> i64 {
        // SAFETY: the caller passes a live device; VERSION is a property of every Embree 4.
        unsafe {
            sys::rtcGetDeviceProperty(device as sys::RTCDevice, sys::RTCDeviceProperty::VERSION)
                as i64
        }
    }

    unsafe fn device_error(&self, device: RawDevice) -> u32 {
        // SAFETY: the caller passes null or a live device.
        unsafe { rtc_get_device_error(device as sys::RTCDevice) }
    }

    unsafe fn set_error_function(&self, device: RawDevice, f: Option<ErrorFn>, user: *mut c_void) {
        // SAFETY: the caller passes a live device and a `user` valid for `f`.
        unsafe { rtc_set_device_error_function(device as sys::RTCDevice, f, user) }
    }

    unsafe fn set_memory_monitor(&self, device: RawDevice, f: Option<MemoryFn>, user: *mut c_void) {
        // SAFETY: as for `set_error_function`; `MemoryFn` is RTCMemoryMonitorFunction.
        unsafe { sys::rtcSetDeviceMemoryMonitorFunction(device as sys::RTCDevice, f, user) }
    }

    unsafe fn new_scene(&self, device: RawDevice) -> RawScene {
        // SAFETY: the caller passes a live device.
        unsafe { sys::rtcNewScene(device as sys::RTCDevice) as RawScene }
    }

    unsafe fn release_scene(&self, scene: RawScene) {
        // SAFETY: the caller passes a live scene it owns a reference to.
        unsafe { sys::rtcReleaseScene(scene as sys::RTCScene) }
    }

    unsafe fn set_scene_flags(&self, scene: RawScene, robust: bool) {
        let flags = if robust {
            sys::RTCSceneFlags::ROBUST
        } else {
            sys::RTCSceneFlags::NONE
        };
        // SAFETY: the caller passes a live scene.
        unsafe { sys::rtcSetSceneFlags(scene as sys::RTCScene, flags) }
    }

    unsafe fn set_scene_build_quality(&self, scene: RawScene, q: Quality) {
        // SAFETY: the caller passes a live scene.
        unsafe { sys::rtcSetSceneBuildQuality(scene as sys::RTCScene, quality(q)) }
    }

    unsafe fn commit_scene(&self, scene: RawScene) {
        // SAFETY: the caller passes a live scene with valid buffers.
        unsafe { sys::rtcCommitScene(scene as sys::RTCScene) }
    }

    unsafe fn new_triangle_geometry(&self, device: RawDevice) -> RawGeometry {
        // SAFETY: the caller passes a live device.
        unsafe {
            sys::rtcNewGeometry(device as sys::RTCDevice, sys::RTCGeometryType::TRIANGLE)
                as RawGeometry
        }
    }

    unsafe fn release_geometry(&self, geometry: RawGeometry) {
        // SAFETY: the caller passes a live geometry it owns a reference to.
        unsafe { sys::rtcReleaseGeometry(geometry as sys::RTCGeometry) }
    }

    unsafe fn commit_geometry(&self, geometry: RawGeometry) {
        // SAFETY: the caller passes a live geometry.
        unsafe { sys::rtcCommitGeometry(geometry as sys::RTCGeometry) }
    }

    unsafe fn set_geometry_build_quality(&self, geometry: RawGeometry, q: Quality) {
        // SAFETY: the caller passes a live geometry.
        unsafe { sys::rtcSetGeometryBuildQuality(geometry as sys::RTCGeometry, quality(q)) }
    }

    unsafe fn set_shared_buffer(
        &self,
        geometry: RawGeometry,
        buffer: SharedBuffer,
        data: *const c_void,
        count: usize,
    ) {
        let (kind, format) = match buffer {
            SharedBuffer::Vertices => (sys::RTCBufferType::VERTEX, sys::RTCFormat::FLOAT3),
            SharedBuffer::Indices => (sys::RTCBufferType::INDEX, sys::RTCFormat::UINT3),
        };
        let g = geometry as sys::RTCGeometry;
        // SAFETY: the caller passes a live geometry and `count` items of 12 bytes (FLOAT3 or
        // UINT3, the stride given) that outlive it.
        unsafe { sys::rtcSetSharedGeometryBuffer(g, kind, 0, format, data, 0, 12, count) }
    }

    unsafe fn attach_geometry(&self, scene: RawScene, geometry: RawGeometry) -> u32 {
        // SAFETY: the caller passes a live scene and geometry of one device.
        unsafe { sys::rtcAttachGeometry(scene as sys::RTCScene, geometry as sys::RTCGeometry) }
    }

    unsafe fn intersect1(
        &self,
        scene: RawScene,
        rayhit: &mut PaddedRayHit1<abi::Hit1>,
        _context: &mut abi::DefaultArguments,
    ) {
        // SAFETY: the caller passes a committed scene; the struct has the 4.3+ layout, is 16-byte
        // aligned and has GUARD_1 spare bytes after it, so every write Embree makes lands inside
        // memory we own; null arguments are Embree's defaults.
        unsafe { abi::rtc_intersect1(scene, &mut rayhit.rayhit, std::ptr::null_mut()) }
    }

    unsafe fn occluded1(
        &self,
        scene: RawScene,
        ray: &mut PaddedRay1,
        _context: &mut abi::DefaultArguments,
    ) {
        // SAFETY: as for `intersect1`; RTCRay is followed by GUARD_1 spare bytes.
        unsafe { abi::rtc_occluded1(scene, &mut ray.ray, std::ptr::null_mut()) }
    }

    unsafe fn intersect_n<const N: usize>(
        &self,
        scene: RawScene,
        valid: &ValidN<N>,
        packet: &mut RayHitN<abi::HitN<N>, N>,
        _context: &mut abi::DefaultArguments,
    ) where
        Lanes<N>: Width,
    {
        let f = Lanes::<N>::pick::<abi::PacketFn>([
            abi::rtc_intersect4,
            abi::rtc_intersect8,
            abi::rtc_intersect16,
        ]);
        let p = packet as *mut RayHitN<abi::HitN<N>, N> as *mut c_void;
        // SAFETY: `f` is rtcIntersectN for exactly this N; the scene is committed; `valid` and
        // `packet` are 64-byte aligned (Embree needs 4·N), `packet` has the 4.3+ layout plus
        // GUARD_N spare bytes.
        unsafe { f(valid.0.as_ptr(), scene, p, std::ptr::null_mut()) }
    }

    unsafe fn occluded_n<const N: usize>(
        &self,
        scene: RawScene,
        valid: &ValidN<N>,
        packet: &mut PaddedRayN<N>,
        _context: &mut abi::DefaultArguments,
    ) where
        Lanes<N>: Width,
    {
        let f = Lanes::<N>::pick::<abi::PacketFn>([
            abi::rtc_occluded4,
            abi::rtc_occluded8,
            abi::rtc_occluded16,
        ]);
        let p = packet as *mut PaddedRayN<N> as *mut c_void;
        // SAFETY: as for `intersect_n`; the rays are at offset 0 of the padded struct.
        unsafe { f(valid.0.as_ptr(), scene, p, std::ptr::null_mut()) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_enum_values_are_embree_4s() {
        for (b, kind, format) in [
            (
                SharedBuffer::Vertices,
                sys::RTCBufferType::VERTEX,
                sys::RTCFormat::FLOAT3,
            ),
            (
                SharedBuffer::Indices,
                sys::RTCBufferType::INDEX,
                sys::RTCFormat::UINT3,
            ),
        ] {
            assert_eq!(b.raw(), (kind as u32, format as u32), "{b:?}");
        }
        for q in Quality::ALL {
            assert_eq!(q.raw(), quality(q) as u32, "{q}");
        }
        assert_eq!(sys::RTCSceneFlags::ROBUST.0, 1 << 2);
        assert_eq!(sys::RTCGeometryType::TRIANGLE as u32, 0);
        assert_eq!(sys::RTCDeviceProperty::VERSION as u32, 0);
    }

    #[test]
    fn version_policy() {
        for ok in [40300, 40303, 40400, 40401, 40499] {
            assert!(
                Embree4::check_version(EmbreeVersion::from_property(ok)).is_ok(),
                "{ok}"
            );
        }
        for bad in [40200, 40000, 40500, 50000, 31305] {
            let e = Embree4::check_version(EmbreeVersion::from_property(bad)).unwrap_err();
            let EmbreeError::UnsupportedVersion { found, supported } = &e else {
                panic!("{e:?}")
            };
            assert_eq!(found, &EmbreeVersion::from_property(bad).to_string());
            assert_eq!(*supported, SUPPORTED_VERSIONS);
            let msg = e.to_string();
            assert!(
                msg.contains(found.as_str()) && msg.contains("4.3.x") && msg.contains("4.4.x"),
                "{msg}"
            );
        }
    }
}
