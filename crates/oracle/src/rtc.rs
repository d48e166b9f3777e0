//! One safe Embree wrapper for every supported API version: a device pinned to one ISA and
//! thread count ([`Device`]), triangle scenes built at a chosen quality, optionally robust
//! ([`Scene`]), single-ray and packet queries, the memory monitor and the build info, and the
//! [`Accel`] trait so Embree slots in wherever a structure does.
//!
//! What differs between versions is behind [`EmbreeApi`]: where the entry points come from
//! (Embree 4 linked through `embree4-sys`: [`crate::embree::Embree4`]; Embree 3 opened at run time:
//! [`crate::embree3::Embree3Lib`]), each version's hit structs and query context
//! ([`abi::Hit1Layout`], [`abi::HitLanes`]), its version policy and its error type. Everything
//! else — device creation and its checks, the scene build and its memory accounting, the
//! conversions into the crate's [`Hit`], the packet loop — is written once here, so a fix or a
//! new query reaches both versions. A packet width is a type ([`abi::Lanes`]): the packet path
//! is one generic function per query, and a version maps the width to its entry point with
//! [`abi::Width::pick`].

pub mod abi;

use abi::{
    Hit1Layout, HitLanes, Lanes, PaddedRay1, PaddedRayHit1, PaddedRayN, RayHitN, ValidN, Width,
};
use accel_core::{Accel, BuildError, BuildStats, Counters, Hit, Ray};
use serde::{Deserialize, Serialize};
use std::ffi::{CStr, CString};
use std::fmt;
use std::os::raw::{c_char, c_void};
use std::str::FromStr;
use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// ISA names accepted in [`EmbreeConfig::isa`] (Embree's own `isa=` spellings).
///
/// Embree silently falls back to SSE2 for a name it does not know, so the wrapper refuses
/// anything else before Embree sees it.
pub const ISAS: &[&str] = &["sse2", "sse4.2", "avx", "avx2", "avx512"];

/// Packet widths accepted by [`Scene::intersect_packets`] and [`Scene::occluded_packets`] (the
/// widths of [`abi::Width`], in its order).
pub const PACKET_WIDTHS: &[usize] = &[4, 8, 16];

/// `$call` with the constant `$n` bound to the packet width `$width` when it is one of
/// [`PACKET_WIDTHS`], otherwise `Err(BadPacketWidth)`: the one place a run-time width becomes a
/// type.
macro_rules! with_width {
    ($width:expr, $n:ident => $call:expr) => {
        match $width {
            4 => {
                const $n: usize = 4;
                $call
            }
            8 => {
                const $n: usize = 8;
                $call
            }
            16 => {
                const $n: usize = 16;
                $call
            }
            w => Err(EmbreeError::BadPacketWidth(w)),
        }
    };
}

/// An `RTCDevice` handle of either version (opaque).
pub type RawDevice = *mut c_void;
/// An `RTCScene` handle of either version (opaque).
pub type RawScene = *mut c_void;
/// An `RTCGeometry` handle of either version (opaque).
pub type RawGeometry = *mut c_void;
/// `RTCErrorFunction` (the same in 3.x and 4.x), with the error code as `u32`.
pub type ErrorFn = unsafe extern "C" fn(*mut c_void, u32, *const c_char);
/// `RTCMemoryMonitorFunction` (the same in 3.x and 4.x).
pub type MemoryFn = unsafe extern "C" fn(*mut c_void, isize, bool) -> bool;

/// Errors of the Embree wrapper; each names what failed and why.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum EmbreeError {
    /// The loaded Embree 4 is a version the wrapper was not written for (Embree 3's own refusal is
    /// [`crate::embree3::Embree3Error::UnsupportedVersion`]).
    #[error(
        "Embree {found} is not supported: this oracle is written for Embree {supported} \
         (the ray/hit layouts with instPrimID); run scripts/setup.sh or set EMBREE_DIR"
    )]
    UnsupportedVersion {
        /// The version found (`major.minor.patch`).
        found: String,
        /// The versions supported.
        supported: &'static str,
    },
    /// A configuration value is invalid.
    #[error("bad Embree config {key}={value}: {reason}")]
    BadConfig {
        /// The key (`isa`, `threads`, ...).
        key: &'static str,
        /// The offending value.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// `rtcNewDevice` failed.
    #[error("Embree refused to create a device with config \"{config}\": {code}")]
    DeviceCreation {
        /// The config string passed.
        config: String,
        /// Embree's error code name.
        code: String,
    },
    /// An Embree call reported an error.
    #[error("Embree error while {during}: {message}")]
    Embree {
        /// What the wrapper was doing.
        during: &'static str,
        /// Embree's error code(s) and message(s).
        message: String,
    },
    /// A packet width other than 4, 8 or 16.
    #[error("packet width {0} is not supported (use 4, 8 or 16)")]
    BadPacketWidth(usize),
    /// Output slice length differs from the ray count.
    #[error("{what}: {out} output slots for {rays} rays")]
    LengthMismatch {
        /// The call.
        what: &'static str,
        /// Number of rays.
        rays: usize,
        /// Number of output slots.
        out: usize,
    },
}

impl From<EmbreeError> for BuildError {
    fn from(e: EmbreeError) -> Self {
        BuildError::Backend(e.to_string())
    }
}

/// Embree BVH build quality.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Quality {
    /// `RTC_BUILD_QUALITY_LOW` (Morton builder).
    Low,
    /// `RTC_BUILD_QUALITY_MEDIUM` (binned SAH; Embree's default).
    #[default]
    Medium,
    /// `RTC_BUILD_QUALITY_HIGH` (SAH with spatial splits; ignored by Embree in robust mode).
    High,
}

impl Quality {
    /// All qualities, low to high.
    pub const ALL: [Quality; 3] = [Quality::Low, Quality::Medium, Quality::High];

    /// Lower-case name (`low`, `medium`, `high`).
    pub fn name(self) -> &'static str {
        match self {
            Quality::Low => "low",
            Quality::Medium => "medium",
            Quality::High => "high",
        }
    }

    /// The `RTCBuildQuality` value (the same in 3.x and 4.x headers: 0, 1, 2).
    pub fn raw(self) -> u32 {
        match self {
            Quality::Low => 0,
            Quality::Medium => 1,
            Quality::High => 2,
        }
    }
}

impl fmt::Display for Quality {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Quality {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "low" => Ok(Quality::Low),
            "medium" => Ok(Quality::Medium),
            "high" => Ok(Quality::High),
            _ => Err(format!(
                "unknown Embree build quality \"{s}\" (expected low, medium or high)"
            )),
        }
    }
}

/// The two shared buffers of the triangle geometry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SharedBuffer {
    /// The vertices: `RTC_BUFFER_TYPE_VERTEX`, `RTC_FORMAT_FLOAT3`.
    Vertices,
    /// The triangles' vertex indices: `RTC_BUFFER_TYPE_INDEX`, `RTC_FORMAT_UINT3`.
    Indices,
}

impl SharedBuffer {
    /// `(RTCBufferType, RTCFormat)` with the headers' values (the same in 3.x and 4.x).
    pub fn raw(self) -> (u32, u32) {
        match self {
            SharedBuffer::Vertices => (1, 0x9003),
            SharedBuffer::Indices => (0, 0x5003),
        }
    }
}

/// Device and default scene settings; serialisable so results record exactly what ran.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct EmbreeConfig {
    /// ISA forced with `isa=` (one of [`ISAS`]). Default `avx2`: pinned for reproducibility
    /// (Embree's answers differ by ~1 ulp between ISAs; this machine also has AVX-512).
    pub isa: String,
    /// Embree worker threads for builds (`threads=`; 0 = Embree's default, all cores). Default 1.
    pub threads: u32,
    /// Build quality for [`Scene::build_with_config`]. Default medium.
    pub quality: Quality,
    /// `RTC_SCENE_FLAG_ROBUST` for [`Scene::build_with_config`]. Default false.
    pub robust: bool,
}

impl Default for EmbreeConfig {
    fn default() -> Self {
        EmbreeConfig {
            isa: "avx2".into(),
            threads: 1,
            quality: Quality::Medium,
            robust: false,
        }
    }
}

impl EmbreeConfig {
    /// The `rtcNewDevice` config string, after checking the ISA name and CPU support.
    pub fn device_string(&self) -> Result<String, EmbreeError> {
        check_isa(&self.isa)?;
        Ok(format!("isa={},threads={}", self.isa, self.threads))
    }
}

/// Refuse an ISA name Embree does not know, or one this CPU lacks.
pub fn check_isa(isa: &str) -> Result<(), EmbreeError> {
    if !ISAS.contains(&isa) {
        return Err(EmbreeError::BadConfig {
            key: "isa",
            value: isa.into(),
            reason: format!("unknown ISA (expected one of {})", ISAS.join(", ")),
        });
    }
    if !cpu_has(isa) {
        return Err(EmbreeError::BadConfig {
            key: "isa",
            value: isa.into(),
            reason: "this CPU does not support it".into(),
        });
    }
    Ok(())
}

#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
fn cpu_has(isa: &str) -> bool {
    use std::arch::is_x86_feature_detected as has;
    match isa {
        "sse2" => has!("sse2"),
        "sse4.2" => has!("sse4.2"),
        "avx" => has!("avx"),
        "avx2" => has!("avx2") && has!("fma") && has!("bmi1") && has!("bmi2") && has!("lzcnt"),
        "avx512" => {
            has!("avx512f")
                && has!("avx512cd")
                && has!("avx512dq")
                && has!("avx512bw")
                && has!("avx512vl")
        }
        _ => false,
    }
}

#[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
fn cpu_has(_isa: &str) -> bool {
    // Embree itself refuses an unsupported ISA with RTC_ERROR_UNSUPPORTED_CPU.
    true
}

/// An Embree version number.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub struct EmbreeVersion {
    /// Major version.
    pub major: u32,
    /// Minor version.
    pub minor: u32,
    /// Patch level.
    pub patch: u32,
}

impl EmbreeVersion {
    /// Decode `RTC_DEVICE_PROPERTY_VERSION` (two decimal digits per component: 40400 = 4.4.0).
    pub fn from_property(v: i64) -> EmbreeVersion {
        let v = v.max(0) as u64;
        EmbreeVersion {
            major: (v / 10000) as u32,
            minor: ((v / 100) % 100) as u32,
            patch: (v % 100) as u32,
        }
    }
}

impl fmt::Display for EmbreeVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}.{}", self.major, self.minor, self.patch)
    }
}

/// The name of an `RTCError` code (the 4.x list, a superset of 3.x's).
pub(crate) fn error_name(code: u32) -> String {
    match code {
        0 => "RTC_ERROR_NONE".into(),
        1 => "RTC_ERROR_UNKNOWN".into(),
        2 => "RTC_ERROR_INVALID_ARGUMENT".into(),
        3 => "RTC_ERROR_INVALID_OPERATION".into(),
        4 => "RTC_ERROR_OUT_OF_MEMORY".into(),
        5 => "RTC_ERROR_UNSUPPORTED_CPU".into(),
        6 => "RTC_ERROR_CANCELLED".into(),
        7 => "RTC_ERROR_LEVEL_ZERO_RAYTRACING_SUPPORT_MISSING".into(),
        c => format!("RTC error code {c}"),
    }
}

mod sealed {
    /// Only this crate's versions implement [`super::EmbreeApi`]: their layouts were written
    /// against their headers.
    pub trait Sealed {}
}
pub(crate) use sealed::Sealed;

/// One Embree API version: where its entry points come from, its own ray/hit layouts and query
/// context, its version policy and its error type. Handles are opaque pointers; enums cross as
/// the crate's types (or `u32` with the headers' values), never as C enums received from Embree.
///
/// # Safety
///
/// Implementors promise that each method calls the Embree function its documentation names, of
/// the library the value stands for, with that version's true signature; that [`Self::Hit1`],
/// [`Self::HitN`] and [`Self::Context`] have exactly the layouts that version reads and writes
/// (so Embree never writes into the guard bytes of the padded containers); and that the
/// library stays loaded while any value of the implementing type exists. The callers' part is in
/// each method's `# Safety`: live handles of this same value's library, created by it.
pub unsafe trait EmbreeApi: Sealed + fmt::Debug + Send + Sync + Sized + 'static {
    /// The structure name of its fast scenes (`embree`, `embree3`); robust ones add `-robust`.
    const FAMILY: &'static str;
    /// What [`Scene::build`] reports an error left by an earlier call as.
    const EARLIER_CALL: &'static str;
    /// The error of device creation and scene builds.
    type Error: From<EmbreeError> + fmt::Debug + fmt::Display;
    /// Its `RTCHit`.
    type Hit1: Hit1Layout;
    /// Its `RTCHitN` for `N` lanes.
    type HitN<const N: usize>: HitLanes<N>;
    /// What every query takes besides the rays (3.x: `RTCIntersectContext`; 4.x: nothing, the
    /// optional arguments passed as null); `Default` is what the wrapper passes.
    type Context: Default;

    /// The process's library of this version (Embree 4: the linked one; Embree 3: loaded once).
    fn default_library() -> Result<Arc<Self>, Self::Error>;
    /// Whether the layouts were written for version `v`.
    fn supports(v: EmbreeVersion) -> bool;
    /// The error refusing version `v`.
    fn unsupported(v: EmbreeVersion) -> Self::Error;
    /// `Ok` for a version the layouts were written for ([`Self::supports`]), otherwise the
    /// error naming it.
    fn check_version(v: EmbreeVersion) -> Result<EmbreeVersion, Self::Error> {
        if Self::supports(v) {
            Ok(v)
        } else {
            Err(Self::unsupported(v))
        }
    }
    /// The file the entry points come from, when loaded at run time (`None`: linked).
    fn library_path(&self) -> Option<&str>;

    /// `rtcNewDevice`; null on failure.
    ///
    /// # Safety
    /// `config` is a NUL-terminated string valid for the call.
    unsafe fn new_device(&self, config: *const c_char) -> RawDevice;
    /// `rtcReleaseDevice`.
    ///
    /// # Safety
    /// `device` is a live device of this library whose reference the caller gives up.
    unsafe fn release_device(&self, device: RawDevice);
    /// `rtcGetDeviceProperty(device, RTC_DEVICE_PROPERTY_VERSION)`.
    ///
    /// # Safety
    /// `device` is a live device of this library.
    unsafe fn device_version(&self, device: RawDevice) -> i64;
    /// `rtcGetDeviceError` (null: the thread's last device-creation error), as a `u32` code.
    ///
    /// # Safety
    /// `device` is null or a live device of this library.
    unsafe fn device_error(&self, device: RawDevice) -> u32;
    /// `rtcSetDeviceErrorFunction`.
    ///
    /// # Safety
    /// `device` is live; `user` stays valid for `f` as long as the device lives.
    unsafe fn set_error_function(&self, device: RawDevice, f: Option<ErrorFn>, user: *mut c_void);
    /// `rtcSetDeviceMemoryMonitorFunction`.
    ///
    /// # Safety
    /// As for [`Self::set_error_function`].
    unsafe fn set_memory_monitor(&self, device: RawDevice, f: Option<MemoryFn>, user: *mut c_void);
    /// `rtcNewScene`; null on failure.
    ///
    /// # Safety
    /// `device` is a live device of this library.
    unsafe fn new_scene(&self, device: RawDevice) -> RawScene;
    /// `rtcReleaseScene`.
    ///
    /// # Safety
    /// `scene` is a live scene of this library whose reference the caller gives up.
    unsafe fn release_scene(&self, scene: RawScene);
    /// `rtcSetSceneFlags`: `RTC_SCENE_FLAG_ROBUST` when `robust`, else none.
    ///
    /// # Safety
    /// `scene` is a live, uncommitted scene of this library.
    unsafe fn set_scene_flags(&self, scene: RawScene, robust: bool);
    /// `rtcSetSceneBuildQuality`.
    ///
    /// # Safety
    /// As for [`Self::set_scene_flags`].
    unsafe fn set_scene_build_quality(&self, scene: RawScene, quality: Quality);
    /// `rtcCommitScene` (the BVH build).
    ///
    /// # Safety
    /// `scene` is a live scene of this library whose geometries' buffers are valid.
    unsafe fn commit_scene(&self, scene: RawScene);
    /// `rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE)`; null on failure.
    ///
    /// # Safety
    /// `device` is a live device of this library.
    unsafe fn new_triangle_geometry(&self, device: RawDevice) -> RawGeometry;
    /// `rtcReleaseGeometry`.
    ///
    /// # Safety
    /// `geometry` is a live geometry of this library whose reference the caller gives up.
    unsafe fn release_geometry(&self, geometry: RawGeometry);
    /// `rtcCommitGeometry`.
    ///
    /// # Safety
    /// `geometry` is a live geometry of this library.
    unsafe fn commit_geometry(&self, geometry: RawGeometry);
    /// `rtcSetGeometryBuildQuality`.
    ///
    /// # Safety
    /// As for [`Self::commit_geometry`].
    unsafe fn set_geometry_build_quality(&self, geometry: RawGeometry, quality: Quality);
    /// `rtcSetSharedGeometryBuffer(geometry, type, 0, format, data, 0, 12, count)` with the type
    /// and format of `buffer` ([`SharedBuffer::raw`]).
    ///
    /// # Safety
    /// `geometry` is live; `data` points to `count` items of 12 bytes (vertices: plus 16 more
    /// readable bytes; indices: each below the vertex count) that outlive every scene the
    /// geometry is attached to and are not written meanwhile.
    unsafe fn set_shared_buffer(
        &self,
        geometry: RawGeometry,
        buffer: SharedBuffer,
        data: *const c_void,
        count: usize,
    );
    /// `rtcAttachGeometry`; the geometry id.
    ///
    /// # Safety
    /// `scene` and `geometry` are live objects of the same device of this library.
    unsafe fn attach_geometry(&self, scene: RawScene, geometry: RawGeometry) -> u32;
    /// `rtcIntersect1`.
    ///
    /// # Safety
    /// `scene` is a committed scene of this library.
    unsafe fn intersect1(
        &self,
        scene: RawScene,
        rayhit: &mut PaddedRayHit1<Self::Hit1>,
        context: &mut Self::Context,
    );
    /// `rtcOccluded1`.
    ///
    /// # Safety
    /// As for [`Self::intersect1`].
    unsafe fn occluded1(&self, scene: RawScene, ray: &mut PaddedRay1, context: &mut Self::Context);
    /// `rtcIntersect4/8/16` for `N` lanes.
    ///
    /// # Safety
    /// As for [`Self::intersect1`].
    unsafe fn intersect_n<const N: usize>(
        &self,
        scene: RawScene,
        valid: &ValidN<N>,
        packet: &mut RayHitN<Self::HitN<N>, N>,
        context: &mut Self::Context,
    ) where
        Lanes<N>: Width;
    /// `rtcOccluded4/8/16` for `N` lanes.
    ///
    /// # Safety
    /// As for [`Self::intersect1`].
    unsafe fn occluded_n<const N: usize>(
        &self,
        scene: RawScene,
        valid: &ValidN<N>,
        packet: &mut PaddedRayN<N>,
        context: &mut Self::Context,
    ) where
        Lanes<N>: Width;
}

/// State the Embree callbacks write into; boxed so its address is stable for Embree's user
/// pointer, and owned by the device wrapper so it outlives every scene.
#[derive(Default)]
struct CallbackState {
    /// Bytes currently allocated by Embree for this device (monitor sum; can dip below 0 when
    /// memory allocated before the monitor was installed is freed).
    memory: AtomicI64,
    /// Highest value of `memory` since the last reset.
    peak: AtomicI64,
    /// Messages from the error callback not yet collected.
    errors: Mutex<Vec<String>>,
}

unsafe extern "C" fn error_callback(user: *mut c_void, code: u32, msg: *const c_char) {
    if user.is_null() {
        return;
    }
    // SAFETY: `user` is the `CallbackState` the device wrapper registered and keeps alive.
    let state = unsafe { &*(user as *const CallbackState) };
    let text = if msg.is_null() {
        String::new()
    } else {
        // SAFETY: Embree passes a NUL-terminated string valid for the call.
        unsafe { CStr::from_ptr(msg) }
            .to_string_lossy()
            .into_owned()
    };
    if let Ok(mut v) = state.errors.lock() {
        v.push(format!("{}: {}", error_name(code), text));
    }
}

unsafe extern "C" fn memory_callback(user: *mut c_void, bytes: isize, _post: bool) -> bool {
    if !user.is_null() {
        // SAFETY: as for `error_callback`.
        let state = unsafe { &*(user as *const CallbackState) };
        let now = state.memory.fetch_add(bytes as i64, Ordering::Relaxed) + bytes as i64;
        state.peak.fetch_max(now, Ordering::Relaxed);
    }
    true // never veto an allocation
}

struct DeviceInner<A: EmbreeApi> {
    api: Arc<A>,
    raw: RawDevice,
    state: Box<CallbackState>,
    config: EmbreeConfig,
    config_string: String,
    version: EmbreeVersion,
    /// Serialises scene builds so each build's memory delta is its own.
    build_lock: Mutex<()>,
}

// SAFETY: an Embree device handle may be used from any thread (Embree's API is thread-safe for
// device-level calls); the callback state is atomics and a mutex; `A` is `Send + Sync` and keeps
// its library loaded.
unsafe impl<A: EmbreeApi> Send for DeviceInner<A> {}
// SAFETY: see above.
unsafe impl<A: EmbreeApi> Sync for DeviceInner<A> {}

impl<A: EmbreeApi> Drop for DeviceInner<A> {
    fn drop(&mut self) {
        // SAFETY: we hold the reference created in `Device::with_library` by this `api`; scenes
        // keep this struct (and so the callback state) alive through their own `Arc`.
        unsafe { self.api.release_device(self.raw) }
    }
}

/// An Embree device of version `A` created with a pinned ISA and thread count; cheap to clone
/// (shared).
pub struct Device<A: EmbreeApi> {
    inner: Arc<DeviceInner<A>>,
}

impl<A: EmbreeApi> Clone for Device<A> {
    fn clone(&self) -> Self {
        Device {
            inner: self.inner.clone(),
        }
    }
}

impl<A: EmbreeApi> fmt::Debug for Device<A> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Device")
            .field("api", &self.inner.api)
            .field("version", &self.inner.version)
            .field("config", &self.inner.config_string)
            .finish()
    }
}

/// What a device is, as recorded in results files.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeviceInfo {
    /// Embree version (`major.minor.patch`).
    pub version: String,
    /// The ISA pinned in the config string (Embree exposes no property for the ISA in use).
    pub isa: String,
    /// Worker threads (0 = Embree's default).
    pub threads: u32,
    /// The exact `rtcNewDevice` config string.
    pub config_string: String,
}

impl<A: EmbreeApi> Device<A> {
    /// A device on the process's library of this version ([`EmbreeApi::default_library`]).
    pub fn new(config: &EmbreeConfig) -> Result<Device<A>, A::Error> {
        Self::with_library(A::default_library()?, config)
    }

    /// Create a device with config `isa=<isa>,threads=<threads>` on `api`, install the error and
    /// memory-monitor callbacks, and refuse a version the layouts were not written for
    /// ([`EmbreeApi::check_version`]).
    pub fn with_library(api: Arc<A>, config: &EmbreeConfig) -> Result<Device<A>, A::Error> {
        let config_string = config.device_string()?;
        let c = CString::new(config_string.clone()).map_err(|_| EmbreeError::BadConfig {
            key: "isa",
            value: config.isa.clone(),
            reason: "contains a NUL byte".into(),
        })?;
        // SAFETY: `c` is a valid NUL-terminated string for the duration of the call.
        let raw = unsafe { api.new_device(c.as_ptr()) };
        if raw.is_null() {
            // SAFETY: with a null device Embree returns the thread's last device-creation error.
            let code = unsafe { api.device_error(std::ptr::null_mut()) };
            return Err(EmbreeError::DeviceCreation {
                config: config_string,
                code: error_name(code),
            }
            .into());
        }
        let state = Box::<CallbackState>::default();
        let user = &*state as *const CallbackState as *mut c_void;
        // SAFETY: `raw` is a live device of `api`; `user` points to the boxed state, which lives
        // as long as `DeviceInner` (it is dropped after the device is released).
        unsafe {
            api.set_error_function(raw, Some(error_callback), user);
            api.set_memory_monitor(raw, Some(memory_callback), user);
        }
        // SAFETY: `raw` is a live device of `api`.
        let v = unsafe { api.device_version(raw) };
        let inner = Arc::new(DeviceInner {
            api,
            raw,
            state,
            config: config.clone(),
            config_string,
            version: EmbreeVersion::from_property(v),
            build_lock: Mutex::new(()),
        });
        // On refusal `inner` drops here and releases the device.
        A::check_version(inner.version)?;
        let dev = Device { inner };
        dev.check_errors("creating the device")?;
        Ok(dev)
    }

    /// The library the device's functions come from.
    pub fn api(&self) -> &A {
        &self.inner.api
    }

    /// The configuration it was created with.
    pub fn config(&self) -> &EmbreeConfig {
        &self.inner.config
    }

    /// The exact config string passed to `rtcNewDevice`.
    pub fn config_string(&self) -> &str {
        &self.inner.config_string
    }

    /// The library's version (from `rtcGetDeviceProperty(RTC_DEVICE_PROPERTY_VERSION)`).
    pub fn version(&self) -> EmbreeVersion {
        self.inner.version
    }

    /// The version as `major.minor.patch`.
    pub fn version_string(&self) -> String {
        self.inner.version.to_string()
    }

    /// The ISA pinned in the config string. Embree has no device property reporting the ISA it
    /// runs; `isa=` forces exactly this one, and device creation fails when the CPU lacks it,
    /// so this is the ISA in use, but it is the configured value, not one read back.
    pub fn isa(&self) -> &str {
        &self.inner.config.isa
    }

    /// Worker threads from the config (0 = Embree's default).
    pub fn threads(&self) -> u32 {
        self.inner.config.threads
    }

    /// Bytes Embree currently has allocated for this device, per the memory monitor (counted
    /// from device creation; clamped at 0).
    pub fn memory_bytes(&self) -> u64 {
        self.inner.state.memory.load(Ordering::Relaxed).max(0) as u64
    }

    /// Highest [`Self::memory_bytes`] seen since the start of the last scene build (since the
    /// device was created before any build).
    pub fn peak_memory_bytes(&self) -> u64 {
        self.inner.state.peak.load(Ordering::Relaxed).max(0) as u64
    }

    /// Take the error messages Embree's error callback reported since the last call.
    pub fn take_errors(&self) -> Vec<String> {
        match self.inner.state.errors.lock() {
            Ok(mut v) => std::mem::take(&mut *v),
            Err(p) => std::mem::take(&mut *p.into_inner()),
        }
    }

    /// Version, ISA and threads, for results files.
    pub fn info(&self) -> DeviceInfo {
        DeviceInfo {
            version: self.version_string(),
            isa: self.isa().to_string(),
            threads: self.threads(),
            config_string: self.inner.config_string.clone(),
        }
    }

    /// The raw device handle (valid while this wrapper or a scene built on it lives).
    pub fn raw(&self) -> RawDevice {
        self.inner.raw
    }

    /// `Err` if Embree reported an error (error code or callback message) since the last check.
    fn check_errors(&self, during: &'static str) -> Result<(), EmbreeError> {
        // SAFETY: the device is alive; this reads and clears its error code.
        let code = unsafe { self.api().device_error(self.inner.raw) };
        let mut msgs = self.take_errors();
        if code != 0 && msgs.is_empty() {
            msgs.push(error_name(code));
        }
        if msgs.is_empty() {
            Ok(())
        } else {
            Err(EmbreeError::Embree {
                during,
                message: msgs.join("; "),
            })
        }
    }
}

/// Statistics of one Embree scene build.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EmbreeBuildInfo {
    /// Device the scene was built on.
    pub device: DeviceInfo,
    /// Build quality requested.
    pub quality: Quality,
    /// Whether `RTC_SCENE_FLAG_ROBUST` was set.
    pub robust: bool,
    /// Triangles in the scene.
    pub triangles: usize,
    /// Wall-clock seconds of `rtcCommitScene` (the BVH build).
    pub build_seconds: f64,
    /// Bytes Embree still holds after the build (memory-monitor delta; the vertex and index
    /// buffers are shared with Rust, so this is Embree's own structure).
    pub build_bytes: u64,
    /// Highest extra bytes held during the build (temporary build memory included).
    pub build_peak_bytes: u64,
}

/// A committed Embree scene of version `A` over one triangle geometry (geometry id 0, primitive
/// id = triangle index of the source [`accel_core::Scene`]).
pub struct Scene<A: EmbreeApi> {
    device: Device<A>,
    raw: RawScene,
    // Shared buffers Embree reads from; must outlive `raw` and never move (heap, never resized).
    _vertices: Box<[f32]>,
    _indices: Box<[u32]>,
    info: EmbreeBuildInfo,
}

// SAFETY: a committed Embree scene is immutable and Embree documents rtcIntersect*/rtcOccluded*
// as thread-safe on it; the shared buffers are never written after the build; the device is
// `Send + Sync`.
unsafe impl<A: EmbreeApi> Send for Scene<A> {}
// SAFETY: see above.
unsafe impl<A: EmbreeApi> Sync for Scene<A> {}

impl<A: EmbreeApi> Drop for Scene<A> {
    fn drop(&mut self) {
        // SAFETY: we own the reference from rtcNewScene of this device's library; the buffers are
        // dropped after this.
        unsafe { self.device.api().release_scene(self.raw) }
    }
}

impl<A: EmbreeApi> fmt::Debug for Scene<A> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Scene").field("info", &self.info).finish()
    }
}

/// Releases a half-built scene on an error path.
struct SceneGuard<'a, A: EmbreeApi>(&'a A, RawScene);

impl<A: EmbreeApi> Drop for SceneGuard<'_, A> {
    fn drop(&mut self) {
        if !self.1.is_null() {
            // SAFETY: the handle came from rtcNewScene of this library and is released once.
            unsafe { self.0.release_scene(self.1) }
        }
    }
}

impl<A: EmbreeApi> Scene<A> {
    /// Build a scene: one triangle geometry over shared vertex (with 16 bytes of padding at the
    /// end, as Embree's SSE loads need) and index buffers, `RTC_SCENE_FLAG_ROBUST` when `robust`,
    /// build quality `quality`, then commit. Records build time and memory.
    ///
    /// [`accel_core::Scene`] guarantees finite coordinates and in-range indices, so Embree sees
    /// no invalid input. Builds on one device are serialised so each one's memory delta is exact.
    pub fn build(
        device: &Device<A>,
        scene: &accel_core::Scene,
        quality: Quality,
        robust: bool,
    ) -> Result<Scene<A>, A::Error> {
        let mut vertices: Vec<f32> = Vec::with_capacity(scene.positions().len() * 3 + 4);
        for p in scene.positions() {
            vertices.extend_from_slice(&[p.x, p.y, p.z]);
        }
        vertices.extend_from_slice(&[0.0; 4]); // 16 bytes of padding after the last vertex
        let vertices = vertices.into_boxed_slice();
        let indices: Box<[u32]> = scene.indices().iter().flatten().copied().collect();
        let n_vert = scene.positions().len();
        let n_tri = scene.num_triangles();

        let _lock = device
            .inner
            .build_lock
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        device.check_errors(A::EARLIER_CALL)?;
        let state = &device.inner.state;
        let before = state.memory.load(Ordering::Relaxed);
        state.peak.store(before, Ordering::Relaxed);

        let api = device.api();
        let dev = device.raw();
        // SAFETY (whole block): `dev` is a live device of `api`; every handle used was just
        // created by `api` on it and checked; the shared buffers are heap slices owned by the
        // returned scene, sized for `n_vert` vertices (+16 bytes) and `n_tri` triangles with
        // in-range indices.
        let guard = unsafe {
            let raw = api.new_scene(dev);
            if raw.is_null() {
                device.check_errors("creating a scene")?;
                return Err(EmbreeError::Embree {
                    during: "creating a scene",
                    message: "rtcNewScene returned null".into(),
                }
                .into());
            }
            let guard = SceneGuard(api, raw);
            api.set_scene_flags(raw, robust);
            api.set_scene_build_quality(raw, quality);
            let geom = api.new_triangle_geometry(dev);
            if geom.is_null() {
                device.check_errors("creating the triangle geometry")?;
                return Err(EmbreeError::Embree {
                    during: "creating the triangle geometry",
                    message: "rtcNewGeometry returned null".into(),
                }
                .into());
            }
            api.set_geometry_build_quality(geom, quality);
            let v = vertices.as_ptr() as *const c_void;
            api.set_shared_buffer(geom, SharedBuffer::Vertices, v, n_vert);
            let i = indices.as_ptr() as *const c_void;
            api.set_shared_buffer(geom, SharedBuffer::Indices, i, n_tri);
            api.commit_geometry(geom);
            let id = api.attach_geometry(raw, geom);
            api.release_geometry(geom);
            device.check_errors("setting up the triangle geometry")?;
            if id != 0 {
                return Err(EmbreeError::Embree {
                    during: "attaching the triangle geometry",
                    message: format!("expected geometry id 0, got {id}"),
                }
                .into());
            }
            guard
        };
        let t0 = Instant::now();
        // SAFETY: the scene is live and fully set up.
        unsafe { api.commit_scene(guard.1) };
        let build_seconds = t0.elapsed().as_secs_f64();
        device.check_errors("committing (building) the scene")?;
        let after = state.memory.load(Ordering::Relaxed);
        let peak = state.peak.load(Ordering::Relaxed).max(after);
        let raw = guard.1;
        std::mem::forget(guard);

        Ok(Scene {
            device: device.clone(),
            raw,
            _vertices: vertices,
            _indices: indices,
            info: EmbreeBuildInfo {
                device: device.info(),
                quality,
                robust,
                triangles: n_tri,
                build_seconds,
                build_bytes: (after - before).max(0) as u64,
                build_peak_bytes: (peak - before).max(0) as u64,
            },
        })
    }

    /// [`Scene::build`] with the quality and robust flag of the device's config.
    pub fn build_with_config(
        device: &Device<A>,
        scene: &accel_core::Scene,
    ) -> Result<Scene<A>, A::Error> {
        let c = device.config();
        Self::build(device, scene, c.quality, c.robust)
    }

    /// Build statistics and settings.
    pub fn info(&self) -> &EmbreeBuildInfo {
        &self.info
    }

    /// The device it was built on.
    pub fn device(&self) -> &Device<A> {
        &self.device
    }

    /// Whether the scene was built with `RTC_SCENE_FLAG_ROBUST`.
    pub fn robust(&self) -> bool {
        self.info.robust
    }

    /// The build quality requested.
    pub fn quality(&self) -> Quality {
        self.info.quality
    }

    /// Wall-clock seconds of the BVH build (`rtcCommitScene`).
    pub fn build_seconds(&self) -> f64 {
        self.info.build_seconds
    }

    /// Bytes Embree retained for this scene (memory-monitor delta over the build).
    pub fn build_bytes(&self) -> u64 {
        self.info.build_bytes
    }

    /// The raw scene handle (valid while `self` lives).
    pub fn raw(&self) -> RawScene {
        self.raw
    }

    /// `rtcIntersect1` on a caller-owned padded ray/hit with a caller-owned context; the guard
    /// bytes are never Embree's to write.
    pub fn intersect1_raw(&self, rayhit: &mut PaddedRayHit1<A::Hit1>, context: &mut A::Context) {
        // SAFETY: the scene is committed and alive; the struct and context have this version's
        // layouts (EmbreeApi's contract).
        unsafe { self.device.api().intersect1(self.raw, rayhit, context) }
    }

    /// `rtcOccluded1` on a caller-owned padded ray (`tfar` becomes `-inf` on a hit).
    pub fn occluded1_raw(&self, ray: &mut PaddedRay1, context: &mut A::Context) {
        // SAFETY: as for `intersect1_raw`.
        unsafe { self.device.api().occluded1(self.raw, ray, context) }
    }

    /// `rtcIntersect4/8/16` (`N` = 4, 8 or 16) on the lanes `valid` marks active.
    pub fn intersect_packet_raw<const N: usize>(
        &self,
        valid: &ValidN<N>,
        packet: &mut RayHitN<A::HitN<N>, N>,
        context: &mut A::Context,
    ) where
        Lanes<N>: Width,
    {
        let api = self.device.api();
        // SAFETY: as for `intersect1_raw`; `valid` and `packet` are 64-byte aligned by type.
        unsafe { api.intersect_n(self.raw, valid, packet, context) }
    }

    /// `rtcOccluded4/8/16` (`N` = 4, 8 or 16) on the lanes `valid` marks active.
    pub fn occluded_packet_raw<const N: usize>(
        &self,
        valid: &ValidN<N>,
        packet: &mut PaddedRayN<N>,
        context: &mut A::Context,
    ) where
        Lanes<N>: Width,
    {
        let api = self.device.api();
        // SAFETY: as for `intersect_packet_raw`.
        unsafe { api.occluded_n(self.raw, valid, packet, context) }
    }

    /// Closest hit of one ray (`rtcIntersect1`).
    ///
    /// Embree requires `0 ≤ t_min ≤ t_max`; rays outside that are passed through unchanged and
    /// the answer is whatever Embree gives. Ties in `t` are not broken by primitive id.
    pub fn intersect1(&self, ray: &Ray) -> Option<Hit> {
        let mut rh = PaddedRayHit1::new(ray);
        self.intersect1_raw(&mut rh, &mut A::Context::default());
        rh.rayhit.hit.core().hit(rh.rayhit.ray.tfar)
    }

    /// Whether any hit exists (`rtcOccluded1`: `tfar` becomes `-inf` on a hit).
    pub fn occluded1(&self, ray: &Ray) -> bool {
        let mut r = PaddedRay1 {
            ray: abi::Ray1::from(ray),
            ..Default::default()
        };
        self.occluded1_raw(&mut r, &mut A::Context::default());
        r.ray.tfar == f32::NEG_INFINITY
    }

    /// Closest hits of `rays` with `rtcIntersect4/8/16` (`width` = 4, 8 or 16); the tail packet
    /// has its unused lanes masked off. For throughput; same answers as [`Self::intersect1`] up
    /// to Embree's packet kernels.
    pub fn intersect_packets(
        &self,
        rays: &[Ray],
        width: usize,
        out: &mut [Option<Hit>],
    ) -> Result<(), EmbreeError> {
        check_lengths("intersect_packets", rays.len(), out.len())?;
        with_width!(width, N => self.intersect_packets_n::<N>(rays, out))
    }

    /// Any-hit results of `rays` with `rtcOccluded4/8/16` (`width` = 4, 8 or 16).
    pub fn occluded_packets(
        &self,
        rays: &[Ray],
        width: usize,
        out: &mut [bool],
    ) -> Result<(), EmbreeError> {
        check_lengths("occluded_packets", rays.len(), out.len())?;
        with_width!(width, N => self.occluded_packets_n::<N>(rays, out))
    }

    /// [`Self::intersect_packets`] with the width as a type: packets of `N` lanes, the tail
    /// packet masked.
    pub fn intersect_packets_n<const N: usize>(
        &self,
        rays: &[Ray],
        out: &mut [Option<Hit>],
    ) -> Result<(), EmbreeError>
    where
        Lanes<N>: Width,
    {
        check_lengths("intersect_packets", rays.len(), out.len())?;
        let mut p = Box::<RayHitN<A::HitN<N>, N>>::default();
        for (rs, os) in rays.chunks(N).zip(out.chunks_mut(N)) {
            let valid = ValidN::<N>::first(rs.len());
            *p = RayHitN::default();
            p.ray.fill(rs);
            self.intersect_packet_raw(&valid, &mut p, &mut A::Context::default());
            for (i, o) in os.iter_mut().enumerate() {
                *o = p.hit.core().hit(i, p.ray.tfar[i]);
            }
        }
        Ok(())
    }

    /// [`Self::occluded_packets`] with the width as a type.
    pub fn occluded_packets_n<const N: usize>(
        &self,
        rays: &[Ray],
        out: &mut [bool],
    ) -> Result<(), EmbreeError>
    where
        Lanes<N>: Width,
    {
        check_lengths("occluded_packets", rays.len(), out.len())?;
        let mut p = Box::<PaddedRayN<N>>::default();
        for (rs, os) in rays.chunks(N).zip(out.chunks_mut(N)) {
            let valid = ValidN::<N>::first(rs.len());
            *p = PaddedRayN::default();
            p.ray.fill(rs);
            self.occluded_packet_raw(&valid, &mut p, &mut A::Context::default());
            for (o, &t) in os.iter_mut().zip(&p.ray.tfar) {
                *o = t == f32::NEG_INFINITY;
            }
        }
        Ok(())
    }
}

/// `Err(LengthMismatch)` unless there is one output slot per ray.
fn check_lengths(what: &'static str, rays: usize, out: usize) -> Result<(), EmbreeError> {
    if rays == out {
        Ok(())
    } else {
        Err(EmbreeError::LengthMismatch { what, rays, out })
    }
}

impl<A: EmbreeApi> Accel for Scene<A> {
    /// Embree's answers to NaN/Inf rays are recorded as Embree gives them.
    const WELL_FORMED_GUARD: bool = false;

    fn name(&self) -> String {
        if self.info.robust {
            format!("{}-robust", A::FAMILY)
        } else {
            A::FAMILY.to_string()
        }
    }

    /// Device and build settings; a library loaded at run time adds its path as `library`.
    fn params(&self) -> serde_json::Value {
        let mut p = serde_json::json!({
            "isa": self.info.device.isa,
            "threads": self.info.device.threads,
            "quality": self.info.quality.name(),
            "robust": self.info.robust,
            "version": self.info.device.version,
        });
        if let (Some(lib), Some(map)) = (self.device.api().library_path(), p.as_object_mut()) {
            map.insert("library".into(), lib.into());
        }
        p
    }

    /// Counters are ignored: Embree's traversal is opaque.
    fn intersect<C: Counters>(&self, ray: &Ray, _counters: &mut C) -> Option<Hit> {
        self.intersect1(ray)
    }

    /// Counters are ignored: Embree's traversal is opaque.
    fn occluded<C: Counters>(&self, ray: &Ray, _counters: &mut C) -> bool {
        self.occluded1(ray)
    }

    /// Only `bytes` (Embree's memory-monitor delta over the build) is known; the node counts of
    /// Embree's BVH are not exposed and stay 0.
    fn stats(&self) -> BuildStats {
        BuildStats {
            bytes: self.info.build_bytes,
            ..BuildStats::default()
        }
    }

    /// Embree's structure is opaque; a committed scene is taken as valid.
    fn validate(&self) -> Result<(), String> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn version_decoding() {
        let v = EmbreeVersion::from_property(40400);
        assert_eq!((v.major, v.minor, v.patch), (4, 4, 0));
        assert_eq!(v.to_string(), "4.4.0");
        assert_eq!(EmbreeVersion::from_property(40303).to_string(), "4.3.3");
        assert_eq!(EmbreeVersion::from_property(31305).to_string(), "3.13.5");
        assert_eq!(EmbreeVersion::from_property(-5).to_string(), "0.0.0");
    }

    #[test]
    fn isa_names_checked() {
        let e = check_isa("avx3").unwrap_err();
        assert!(matches!(e, EmbreeError::BadConfig { key: "isa", .. }));
        assert!(e.to_string().contains("avx3") && e.to_string().contains("avx2"));
        assert!(
            check_isa("AVX2").is_err(),
            "names are case-sensitive, as in Embree"
        );
        assert!(check_isa("sse2").is_ok());
    }

    #[test]
    fn config_defaults_and_string() {
        let c = EmbreeConfig::default();
        assert_eq!(
            (c.isa.as_str(), c.threads, c.quality, c.robust),
            ("avx2", 1, Quality::Medium, false)
        );
        if check_isa("avx2").is_ok() {
            assert_eq!(c.device_string().unwrap(), "isa=avx2,threads=1");
        }
        let j = serde_json::to_value(&c).unwrap();
        assert_eq!(j["quality"], "medium");
        let back: EmbreeConfig =
            serde_json::from_str(r#"{"isa":"sse2","quality":"high"}"#).unwrap();
        assert_eq!(
            (back.isa.as_str(), back.threads, back.quality),
            ("sse2", 1, Quality::High)
        );
    }

    #[test]
    fn quality_parse_and_raw() {
        for q in Quality::ALL {
            assert_eq!(q.name().parse::<Quality>().unwrap(), q);
        }
        assert!("best".parse::<Quality>().unwrap_err().contains("best"));
        assert_eq!(Quality::ALL.map(Quality::raw), [0, 1, 2]);
    }

    #[test]
    fn shared_buffer_values() {
        assert_eq!(SharedBuffer::Vertices.raw(), (1, 0x9003));
        assert_eq!(SharedBuffer::Indices.raw(), (0, 0x5003));
    }

    #[test]
    fn error_names() {
        assert_eq!(error_name(0), "RTC_ERROR_NONE");
        assert_eq!(error_name(3), "RTC_ERROR_INVALID_OPERATION");
        assert_eq!(
            error_name(7),
            "RTC_ERROR_LEVEL_ZERO_RAYTRACING_SUPPORT_MISSING"
        );
        assert_eq!(error_name(99), "RTC error code 99");
    }

    #[test]
    fn length_check() {
        assert!(check_lengths("x", 3, 3).is_ok());
        assert_eq!(
            check_lengths("x", 3, 2),
            Err(EmbreeError::LengthMismatch {
                what: "x",
                rays: 3,
                out: 2
            })
        );
    }
}
