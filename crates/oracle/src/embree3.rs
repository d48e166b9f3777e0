//! Debian's Embree 3 (`libembree3-3`, 3.13.x) as a second, optional oracle, loaded at run time.
//!
//! Embree 3 and Embree 4 export the same C symbol names (`rtcNewDevice`, `rtcIntersect1`, …).
//! Embree 4 is linked into every binary of the workspace (through `embree4-sys`), so linking
//! Embree 3 too would make one library silently answer for the other. Instead the library is
//! opened with `dlopen(RTLD_NOW | RTLD_LOCAL | RTLD_DEEPBIND)` ([`Embree3Lib::open`]):
//! `RTLD_LOCAL` keeps its symbols out of the global namespace, `RTLD_DEEPBIND` makes its own
//! internal calls (and those of its TBB) bind to itself before the already loaded Embree 4, and
//! the handful of functions the oracle needs are resolved from that handle with `dlsym`. The
//! library is never closed (Embree's worker threads may outlive any one device).
//!
//! [`Embree3Lib`] is the wrapper's second API version ([`crate::rtc::EmbreeApi`]): its hit
//! structs and `RTCIntersectContext` are declared in [`abi`], its entry points are the resolved
//! pointers, and [`Embree3Device`] and [`Embree3Scene`] are [`crate::rtc`]'s generic device and
//! scene on it — the same code as Embree 4's (ISA pinned in the config string, thread count, fast
//! or `RTC_SCENE_FLAG_ROBUST` scenes at a chosen build quality, the memory monitor, the
//! [`accel_core::Accel`] names `embree3`, `embree3-robust`), with a version check refusing any
//! major version but 3.
//!
//! Where the library is looked for: `$ACCEL_BENCH_EMBREE3_LIB` alone when set (a path, e.g. a
//! non-existent one to test the "unavailable" path), otherwise [`SONAME`] through the dynamic
//! loader's search, then [`SYSTEM_DIRS`].

pub mod abi;

use crate::rtc::abi::{Lanes, PaddedRay1, PaddedRayHit1, PaddedRayN, RayHitN, ValidN, Width};
use crate::rtc::{
    self, EmbreeApi, EmbreeError, EmbreeVersion, ErrorFn, MemoryFn, Quality, RawDevice,
    RawGeometry, RawScene, Sealed, SharedBuffer,
};
use accel_core::BuildError;
use libloading::os::unix::Library;
use std::ffi::OsStr;
use std::fmt;
use std::os::raw::{c_char, c_int, c_void};
use std::sync::{Arc, OnceLock};

/// The Embree major version this oracle is written for (the 3.13.5 headers' layouts).
pub const SUPPORTED_MAJOR: u32 = 3;
/// The versions accepted, as shown in errors.
pub const SUPPORTED_VERSIONS: &str = "3.x (written against the 3.13.5 headers)";
/// Environment variable naming the one library file to load instead of the default search.
pub const LIB_ENV: &str = "ACCEL_BENCH_EMBREE3_LIB";
/// The library's soname, tried first through the dynamic loader's own search path.
pub const SONAME: &str = "libembree3.so.3";
/// Directories tried after the loader's search.
pub const SYSTEM_DIRS: &[&str] = &[
    "/usr/lib/x86_64-linux-gnu",
    "/usr/lib/aarch64-linux-gnu",
    "/usr/local/lib",
    "/usr/lib64",
    "/usr/lib",
];

/// glibc's `RTLD_DEEPBIND` (not exported by `libloading`): the library's own symbols first.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const RTLD_DEEPBIND: c_int = 0x0008;
#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
const RTLD_DEEPBIND: c_int = 0;

/// Errors of the Embree 3 oracle.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum Embree3Error {
    /// The library could not be loaded (or lacks a function the oracle needs).
    #[error("Embree 3 unavailable: {reason}")]
    Unavailable {
        /// What was tried and why each failed.
        reason: String,
    },
    /// The loaded library is not Embree 3.
    #[error(
        "Embree {found} is not supported by the Embree 3 oracle: it is written for Embree \
         {supported}"
    )]
    UnsupportedVersion {
        /// The version found (`major.minor.patch`).
        found: String,
        /// The versions supported.
        supported: &'static str,
    },
    /// Configuration, device, build or query error (the same kinds as Embree 4's).
    #[error(transparent)]
    Embree(#[from] EmbreeError),
}

impl From<Embree3Error> for BuildError {
    fn from(e: Embree3Error) -> Self {
        BuildError::Backend(e.to_string())
    }
}

/// An Embree 3 device.
pub type Embree3Device = rtc::Device<Embree3Lib>;
/// A committed Embree 3 scene.
pub type Embree3Scene = rtc::Scene<Embree3Lib>;

type Handle = *mut c_void;
type PacketFn = unsafe extern "C" fn(*const c_int, Handle, *mut abi::IntersectContext, *mut c_void);

/// The Embree 3.13.5 entry points the oracle uses, resolved from the library's own handle.
/// Enums are passed as `u32` (C enums of these values are `unsigned int`-sized).
struct Api {
    new_device: unsafe extern "C" fn(*const c_char) -> Handle,
    release_device: unsafe extern "C" fn(Handle),
    get_device_property: unsafe extern "C" fn(Handle, u32) -> isize,
    get_device_error: unsafe extern "C" fn(Handle) -> u32,
    set_device_error_function: unsafe extern "C" fn(Handle, Option<ErrorFn>, *mut c_void),
    set_device_memory_monitor_function: unsafe extern "C" fn(Handle, Option<MemoryFn>, *mut c_void),
    new_scene: unsafe extern "C" fn(Handle) -> Handle,
    release_scene: unsafe extern "C" fn(Handle),
    set_scene_flags: unsafe extern "C" fn(Handle, u32),
    set_scene_build_quality: unsafe extern "C" fn(Handle, u32),
    commit_scene: unsafe extern "C" fn(Handle),
    new_geometry: unsafe extern "C" fn(Handle, u32) -> Handle,
    release_geometry: unsafe extern "C" fn(Handle),
    commit_geometry: unsafe extern "C" fn(Handle),
    set_geometry_build_quality: unsafe extern "C" fn(Handle, u32),
    #[allow(clippy::type_complexity)]
    set_shared_geometry_buffer:
        unsafe extern "C" fn(Handle, u32, u32, u32, *const c_void, usize, usize, usize),
    attach_geometry: unsafe extern "C" fn(Handle, Handle) -> u32,
    intersect1: unsafe extern "C" fn(Handle, *mut abi::IntersectContext, *mut abi::RayHit1),
    occluded1: unsafe extern "C" fn(Handle, *mut abi::IntersectContext, *mut abi::Ray1),
    intersect4: PacketFn,
    intersect8: PacketFn,
    intersect16: PacketFn,
    occluded4: PacketFn,
    occluded8: PacketFn,
    occluded16: PacketFn,
}

// Enum values from the 3.13.5 headers.
const DEVICE_PROPERTY_VERSION: u32 = 0;
const SCENE_FLAG_NONE: u32 = 0;
const SCENE_FLAG_ROBUST: u32 = 1 << 2;
const GEOMETRY_TYPE_TRIANGLE: u32 = 0;

/// A loaded Embree 3 library and its resolved entry points; shared by every device made from it
/// and never unloaded.
pub struct Embree3Lib {
    api: Api,
    path: String,
    // Kept (never dropped: see the module doc) so the handle stays valid.
    _lib: std::mem::ManuallyDrop<Library>,
}

// SAFETY: the struct holds function pointers into a library that is never unloaded and a
// library handle only used by `dlsym` during construction.
unsafe impl Send for Embree3Lib {}
// SAFETY: see above.
unsafe impl Sync for Embree3Lib {}

impl fmt::Debug for Embree3Lib {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Embree3Lib")
            .field("path", &self.path)
            .finish()
    }
}

/// Resolve one symbol as a function pointer of type `T`.
///
/// # Safety
/// `T` must be the function's true signature.
unsafe fn sym<T: Copy>(lib: &Library, name: &str) -> Result<T, String> {
    let cname = format!("{name}\0");
    // SAFETY: forwarded to the caller.
    unsafe { lib.get::<T>(cname.as_bytes()) }
        .map(|s| *s)
        .map_err(|e| format!("symbol {name}: {e}"))
}

impl Embree3Lib {
    /// `dlopen` one file (or soname) with `RTLD_NOW | RTLD_LOCAL | RTLD_DEEPBIND` and resolve
    /// the entry points the oracle needs; the error says what failed.
    pub fn open(path: &str) -> Result<Embree3Lib, String> {
        use libloading::os::unix::{RTLD_LOCAL, RTLD_NOW};
        // SAFETY: loading Embree 3 runs its (and TBB's) initialisers, which have no
        // preconditions; DEEPBIND keeps its symbol lookups away from the linked Embree 4.
        let lib = unsafe {
            Library::open(
                Some(OsStr::new(path)),
                RTLD_NOW | RTLD_LOCAL | RTLD_DEEPBIND,
            )
        }
        .map_err(|e| e.to_string())?;
        // SAFETY (every `sym` call): each type is the 3.13.5 header's signature, with enums as
        // u32, `ssize_t` as isize and struct pointers as pointers to the layouts of `abi`.
        let api = unsafe {
            Api {
                new_device: sym(&lib, "rtcNewDevice")?,
                release_device: sym(&lib, "rtcReleaseDevice")?,
                get_device_property: sym(&lib, "rtcGetDeviceProperty")?,
                get_device_error: sym(&lib, "rtcGetDeviceError")?,
                set_device_error_function: sym(&lib, "rtcSetDeviceErrorFunction")?,
                set_device_memory_monitor_function: sym(&lib, "rtcSetDeviceMemoryMonitorFunction")?,
                new_scene: sym(&lib, "rtcNewScene")?,
                release_scene: sym(&lib, "rtcReleaseScene")?,
                set_scene_flags: sym(&lib, "rtcSetSceneFlags")?,
                set_scene_build_quality: sym(&lib, "rtcSetSceneBuildQuality")?,
                commit_scene: sym(&lib, "rtcCommitScene")?,
                new_geometry: sym(&lib, "rtcNewGeometry")?,
                release_geometry: sym(&lib, "rtcReleaseGeometry")?,
                commit_geometry: sym(&lib, "rtcCommitGeometry")?,
                set_geometry_build_quality: sym(&lib, "rtcSetGeometryBuildQuality")?,
                set_shared_geometry_buffer: sym(&lib, "rtcSetSharedGeometryBuffer")?,
                attach_geometry: sym(&lib, "rtcAttachGeometry")?,
                intersect1: sym(&lib, "rtcIntersect1")?,
                occluded1: sym(&lib, "rtcOccluded1")?,
                intersect4: sym(&lib, "rtcIntersect4")?,
                intersect8: sym(&lib, "rtcIntersect8")?,
                intersect16: sym(&lib, "rtcIntersect16")?,
                occluded4: sym(&lib, "rtcOccluded4")?,
                occluded8: sym(&lib, "rtcOccluded8")?,
                occluded16: sym(&lib, "rtcOccluded16")?,
            }
        };
        Ok(Embree3Lib {
            api,
            path: path.to_string(),
            _lib: std::mem::ManuallyDrop::new(lib),
        })
    }

    /// The first of `candidates` that loads; [`Embree3Error::Unavailable`] listing every path
    /// tried and why it failed otherwise.
    pub fn load(candidates: &[String]) -> Result<Arc<Embree3Lib>, Embree3Error> {
        let mut why = Vec::new();
        for c in candidates {
            match Self::open(c) {
                Ok(l) => return Ok(Arc::new(l)),
                Err(e) => why.push(format!("{c}: {e}")),
            }
        }
        Err(Embree3Error::Unavailable {
            reason: if why.is_empty() {
                "no library path to try".into()
            } else {
                format!(
                    "library not found at the paths tried ({}); install Debian's libembree3-3 \
                     (scripts/setup.sh) or set {LIB_ENV}",
                    why.join("; ")
                )
            },
        })
    }

    /// Where [`Self::system`] looks: `$ACCEL_BENCH_EMBREE3_LIB` alone when set, otherwise
    /// [`SONAME`] then `SYSTEM_DIRS/SONAME`.
    pub fn candidates() -> Vec<String> {
        if let Some(p) = std::env::var_os(LIB_ENV) {
            return vec![p.to_string_lossy().into_owned()];
        }
        let mut v = vec![SONAME.to_string()];
        v.extend(SYSTEM_DIRS.iter().map(|d| format!("{d}/{SONAME}")));
        v
    }

    /// The process-wide library from [`Self::candidates`], loaded on first use (the outcome,
    /// success or the reason for failure, is kept for the life of the process).
    pub fn system() -> Result<Arc<Embree3Lib>, Embree3Error> {
        static LIB: OnceLock<Result<Arc<Embree3Lib>, Embree3Error>> = OnceLock::new();
        LIB.get_or_init(|| Self::load(&Self::candidates())).clone()
    }

    /// The path (or soname) it was loaded from.
    pub fn path(&self) -> &str {
        &self.path
    }
}

/// `Dl_info` of glibc's `dladdr`.
#[repr(C)]
struct DlInfo {
    fname: *const c_char,
    fbase: *mut c_void,
    sname: *const c_char,
    saddr: *mut c_void,
}

extern "C" {
    fn dladdr(addr: *const c_void, info: *mut DlInfo) -> c_int;
}

/// The file of the loaded object that contains the code address `addr` (`dladdr`), if any: shows
/// which library a function pointer really belongs to.
pub fn defining_file(addr: usize) -> Option<String> {
    let mut info = DlInfo {
        fname: std::ptr::null(),
        fbase: std::ptr::null_mut(),
        sname: std::ptr::null(),
        saddr: std::ptr::null_mut(),
    };
    // SAFETY: dladdr only reads the loader's tables and writes `info`.
    let ok = unsafe { dladdr(addr as *const c_void, &mut info) };
    if ok == 0 || info.fname.is_null() {
        return None;
    }
    // SAFETY: on success `fname` is a NUL-terminated path owned by the loader.
    Some(
        unsafe { std::ffi::CStr::from_ptr(info.fname) }
            .to_string_lossy()
            .into_owned(),
    )
}

impl Embree3Lib {
    /// The files defining the entry points the oracle calls (`rtcNewDevice`, `rtcCommitScene`,
    /// `rtcIntersect1`, `rtcOccluded1`, `rtcIntersect8`), by `dladdr` on the resolved pointers:
    /// all Embree 3's, never the linked Embree 4's.
    pub fn entry_point_files(&self) -> Vec<(&'static str, Option<String>)> {
        let a = &self.api;
        vec![
            ("rtcNewDevice", defining_file(a.new_device as usize)),
            ("rtcCommitScene", defining_file(a.commit_scene as usize)),
            ("rtcIntersect1", defining_file(a.intersect1 as usize)),
            ("rtcOccluded1", defining_file(a.occluded1 as usize)),
            ("rtcIntersect8", defining_file(a.intersect8 as usize)),
        ]
    }
}

/// `Ok` when the system's Embree 3 loads, otherwise the reason (for "unavailable: …" notes).
pub fn availability() -> Result<Arc<Embree3Lib>, String> {
    Embree3Lib::system().map_err(|e| match e {
        Embree3Error::Unavailable { reason } => reason,
        other => other.to_string(),
    })
}

impl Sealed for Embree3Lib {}

// SAFETY: every method calls the pointer resolved by `dlsym` for the function of its name from
// this library's own handle, typed with the 3.13.5 signature (see `Embree3Lib::open`); the
// library is never unloaded; `Hit1`/`HitN`/`Context` are the 3.13.5 layouts of `abi`, which any
// 3.x (the only major `check_version` accepts) reads and writes within.
unsafe impl EmbreeApi for Embree3Lib {
    const FAMILY: &'static str = "embree3";
    const EARLIER_CALL: &'static str = "an earlier Embree 3 call (found before a scene build)";
    type Error = Embree3Error;
    type Hit1 = abi::Hit1;
    type HitN<const N: usize> = abi::HitN<N>;
    type Context = abi::PaddedContext;

    fn default_library() -> Result<Arc<Embree3Lib>, Embree3Error> {
        Embree3Lib::system()
    }

    /// Major version [`SUPPORTED_MAJOR`] only.
    fn supports(v: EmbreeVersion) -> bool {
        v.major == SUPPORTED_MAJOR
    }

    fn unsupported(v: EmbreeVersion) -> Embree3Error {
        Embree3Error::UnsupportedVersion {
            found: v.to_string(),
            supported: SUPPORTED_VERSIONS,
        }
    }

    fn library_path(&self) -> Option<&str> {
        Some(&self.path)
    }

    unsafe fn new_device(&self, config: *const c_char) -> RawDevice {
        // SAFETY: the caller passes a NUL-terminated string.
        unsafe { (self.api.new_device)(config) }
    }

    unsafe fn release_device(&self, device: RawDevice) {
        // SAFETY: the caller passes a live device of this library it owns a reference to.
        unsafe { (self.api.release_device)(device) }
    }

    unsafe fn device_version(&self, device: RawDevice) -> i64 {
        // SAFETY: the caller passes a live device; VERSION is a property of every Embree 3.
        unsafe { (self.api.get_device_property)(device, DEVICE_PROPERTY_VERSION) as i64 }
    }

    unsafe fn device_error(&self, device: RawDevice) -> u32 {
        // SAFETY: the caller passes null or a live device of this library.
        unsafe { (self.api.get_device_error)(device) }
    }

    unsafe fn set_error_function(&self, device: RawDevice, f: Option<ErrorFn>, user: *mut c_void) {
        // SAFETY: the caller passes a live device and a `user` valid for `f`.
        unsafe { (self.api.set_device_error_function)(device, f, user) }
    }

    unsafe fn set_memory_monitor(&self, device: RawDevice, f: Option<MemoryFn>, user: *mut c_void) {
        // SAFETY: as for `set_error_function`.
        unsafe { (self.api.set_device_memory_monitor_function)(device, f, user) }
    }

    unsafe fn new_scene(&self, device: RawDevice) -> RawScene {
        // SAFETY: the caller passes a live device of this library.
        unsafe { (self.api.new_scene)(device) }
    }

    unsafe fn release_scene(&self, scene: RawScene) {
        // SAFETY: the caller passes a live scene of this library it owns a reference to.
        unsafe { (self.api.release_scene)(scene) }
    }

    unsafe fn set_scene_flags(&self, scene: RawScene, robust: bool) {
        let flags = if robust {
            SCENE_FLAG_ROBUST
        } else {
            SCENE_FLAG_NONE
        };
        // SAFETY: the caller passes a live scene of this library.
        unsafe { (self.api.set_scene_flags)(scene, flags) }
    }

    unsafe fn set_scene_build_quality(&self, scene: RawScene, quality: Quality) {
        // SAFETY: the caller passes a live scene; the 3.13.5 RTCBuildQuality values are 0..=2.
        unsafe { (self.api.set_scene_build_quality)(scene, quality.raw()) }
    }

    unsafe fn commit_scene(&self, scene: RawScene) {
        // SAFETY: the caller passes a live scene with valid buffers.
        unsafe { (self.api.commit_scene)(scene) }
    }

    unsafe fn new_triangle_geometry(&self, device: RawDevice) -> RawGeometry {
        // SAFETY: the caller passes a live device of this library.
        unsafe { (self.api.new_geometry)(device, GEOMETRY_TYPE_TRIANGLE) }
    }

    unsafe fn release_geometry(&self, geometry: RawGeometry) {
        // SAFETY: the caller passes a live geometry it owns a reference to.
        unsafe { (self.api.release_geometry)(geometry) }
    }

    unsafe fn commit_geometry(&self, geometry: RawGeometry) {
        // SAFETY: the caller passes a live geometry.
        unsafe { (self.api.commit_geometry)(geometry) }
    }

    unsafe fn set_geometry_build_quality(&self, geometry: RawGeometry, quality: Quality) {
        // SAFETY: as for `set_scene_build_quality`, on a live geometry.
        unsafe { (self.api.set_geometry_build_quality)(geometry, quality.raw()) }
    }

    unsafe fn set_shared_buffer(
        &self,
        geometry: RawGeometry,
        buffer: SharedBuffer,
        data: *const c_void,
        count: usize,
    ) {
        let (kind, format) = buffer.raw();
        let f = self.api.set_shared_geometry_buffer;
        // SAFETY: the caller passes a live geometry and `count` items of 12 bytes (FLOAT3 or
        // UINT3, the stride given) that outlive it; the 3.13.5 enum values are SharedBuffer's.
        unsafe { f(geometry, kind, 0, format, data, 0, 12, count) }
    }

    unsafe fn attach_geometry(&self, scene: RawScene, geometry: RawGeometry) -> u32 {
        // SAFETY: the caller passes a live scene and geometry of one device.
        unsafe { (self.api.attach_geometry)(scene, geometry) }
    }

    unsafe fn intersect1(
        &self,
        scene: RawScene,
        rayhit: &mut PaddedRayHit1<abi::Hit1>,
        context: &mut abi::PaddedContext,
    ) {
        // SAFETY: the caller passes a committed scene of this library; both structs have the
        // 3.13.5 layout, are 16-byte aligned and are followed by GUARD_1 spare bytes.
        unsafe { (self.api.intersect1)(scene, &mut context.context, &mut rayhit.rayhit) }
    }

    unsafe fn occluded1(
        &self,
        scene: RawScene,
        ray: &mut PaddedRay1,
        context: &mut abi::PaddedContext,
    ) {
        // SAFETY: as for `intersect1`; RTCRay is followed by GUARD_1 spare bytes.
        unsafe { (self.api.occluded1)(scene, &mut context.context, &mut ray.ray) }
    }

    unsafe fn intersect_n<const N: usize>(
        &self,
        scene: RawScene,
        valid: &ValidN<N>,
        packet: &mut RayHitN<abi::HitN<N>, N>,
        context: &mut abi::PaddedContext,
    ) where
        Lanes<N>: Width,
    {
        let a = &self.api;
        let f = Lanes::<N>::pick([a.intersect4, a.intersect8, a.intersect16]);
        let p = packet as *mut RayHitN<abi::HitN<N>, N> as *mut c_void;
        // SAFETY: `f` is rtcIntersectN for exactly this N; the scene is committed; `valid` and
        // `packet` are 64-byte aligned (Embree needs 4·N), `packet` has the 3.13.5 layout plus
        // GUARD_N spare bytes.
        unsafe { f(valid.0.as_ptr(), scene, &mut context.context, p) }
    }

    unsafe fn occluded_n<const N: usize>(
        &self,
        scene: RawScene,
        valid: &ValidN<N>,
        packet: &mut PaddedRayN<N>,
        context: &mut abi::PaddedContext,
    ) where
        Lanes<N>: Width,
    {
        let a = &self.api;
        let f = Lanes::<N>::pick([a.occluded4, a.occluded8, a.occluded16]);
        let p = packet as *mut PaddedRayN<N> as *mut c_void;
        // SAFETY: as for `intersect_n`; the rays are at offset 0 of the padded struct.
        unsafe { f(valid.0.as_ptr(), scene, &mut context.context, p) }
    }
}

impl rtc::Device<Embree3Lib> {
    /// The library file (or soname) the device's functions come from.
    pub fn library_path(&self) -> &str {
        &self.api().path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn version_policy_accepts_only_major_3() {
        for ok in [30000, 31305, 31399] {
            assert!(
                Embree3Lib::check_version(EmbreeVersion::from_property(ok)).is_ok(),
                "{ok}"
            );
        }
        for bad in [40400, 40303, 20900, 50000] {
            let e = Embree3Lib::check_version(EmbreeVersion::from_property(bad)).unwrap_err();
            let msg = e.to_string();
            assert!(
                msg.contains(&EmbreeVersion::from_property(bad).to_string()) && msg.contains("3.x"),
                "{msg}"
            );
        }
    }

    #[test]
    fn a_missing_library_is_unavailable_with_the_paths_tried() {
        let paths = vec![
            "/nonexistent/libembree3.so.3".to_string(),
            "/also/missing/libembree3.so.3".to_string(),
        ];
        let e = Embree3Lib::load(&paths).unwrap_err();
        let Embree3Error::Unavailable { reason } = &e else {
            panic!("{e:?}")
        };
        assert!(
            reason.contains("library not found at the paths tried"),
            "{reason}"
        );
        for p in &paths {
            assert!(reason.contains(p.as_str()), "{reason}");
        }
        assert!(e.to_string().starts_with("Embree 3 unavailable: "));
        let b: BuildError = e.into();
        assert!(b.to_string().contains("unavailable"));
    }

    #[test]
    fn a_library_that_is_not_embree_is_refused_by_symbol() {
        // libc loads but has no rtcNewDevice.
        let e = Embree3Lib::open("libc.so.6").unwrap_err();
        assert!(e.contains("rtcNewDevice"), "{e}");
    }

    #[test]
    fn candidates_default_search() {
        if std::env::var_os(LIB_ENV).is_none() {
            let c = Embree3Lib::candidates();
            assert_eq!(c[0], SONAME);
            assert!(c.len() == 1 + SYSTEM_DIRS.len());
            assert!(c[1..].iter().all(|p| p.ends_with(SONAME)));
        }
    }
}
