//! A safe wrapper over Intel Embree 4 (through `embree4-sys`): a device pinned to one ISA and
//! thread count, triangle scenes built at a chosen quality (optionally robust), single-ray and
//! packet queries, and the [`Accel`] trait so Embree slots in wherever a structure does.
//!
//! Every ray/hit struct handed to Embree has the 4.3+ layout and trailing room (see [`abi`]):
//! the 4.2 structs of `embree4-sys` are too small for Embree 4.3+/4.4, which writes
//! `instPrimID` past their end.

pub mod abi;

use accel_core::{Accel, BuildError, BuildStats, Counters, Hit, Ray, Scene};
use embree4_sys as sys;
use serde::{Deserialize, Serialize};
use std::ffi::{CStr, CString};
use std::fmt;
use std::os::raw::{c_char, c_void};
use std::str::FromStr;
use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use abi::{PaddedRay1, PaddedRayHit1, PaddedRayN, RayHitN, ValidN, INVALID_ID};

/// Embree versions this wrapper is written for (the 4.3+ ray/hit layouts with `instPrimID`).
pub const SUPPORTED_VERSIONS: &str = "4.3.x, 4.4.x";

/// ISA names accepted in [`EmbreeConfig::isa`] (Embree's own `isa=` spellings).
///
/// Embree silently falls back to SSE2 for a name it does not know, so the wrapper refuses
/// anything else before Embree sees it.
pub const ISAS: &[&str] = &["sse2", "sse4.2", "avx", "avx2", "avx512"];

/// Packet widths accepted by [`EmbreeScene::intersect_packets`] and
/// [`EmbreeScene::occluded_packets`].
pub const PACKET_WIDTHS: &[usize] = &[4, 8, 16];

/// Errors of the Embree wrapper; each names what failed and why.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum EmbreeError {
    /// The loaded library is an Embree version the wrapper was not written for.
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

    fn raw(self) -> sys::RTCBuildQuality {
        match self {
            Quality::Low => sys::RTCBuildQuality::LOW,
            Quality::Medium => sys::RTCBuildQuality::MEDIUM,
            Quality::High => sys::RTCBuildQuality::HIGH,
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

/// Device and default scene settings; serialisable so results record exactly what ran.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct EmbreeConfig {
    /// ISA forced with `isa=` (one of [`ISAS`]). Default `avx2`: pinned for reproducibility
    /// (Embree's answers differ by ~1 ulp between ISAs; this machine also has AVX-512).
    pub isa: String,
    /// Embree worker threads for builds (`threads=`; 0 = Embree's default, all cores). Default 1.
    pub threads: u32,
    /// Build quality for [`EmbreeScene::build_with_config`]. Default medium.
    pub quality: Quality,
    /// `RTC_SCENE_FLAG_ROBUST` for [`EmbreeScene::build_with_config`]. Default false.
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

    /// Whether the wrapper supports this version (4.3.x or 4.4.x).
    pub fn is_supported(&self) -> bool {
        self.major == 4 && (self.minor == 3 || self.minor == 4)
    }

    /// `Ok` for a supported version, otherwise the error naming it and [`SUPPORTED_VERSIONS`].
    pub fn check(self) -> Result<EmbreeVersion, EmbreeError> {
        if self.is_supported() {
            Ok(self)
        } else {
            Err(EmbreeError::UnsupportedVersion {
                found: self.to_string(),
                supported: SUPPORTED_VERSIONS,
            })
        }
    }
}

impl fmt::Display for EmbreeVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}.{}", self.major, self.minor, self.patch)
    }
}

// Our own declarations of the two calls whose C enum (`RTCError`) may carry values the 4.2
// headers lack (4.3 added RTC_ERROR_LEVEL_ZERO_RAYTRACING_SUPPORT_MISSING = 7): receiving an
// out-of-range value into embree4-sys's Rust enum would be undefined behaviour, a `u32` is not.
extern "C" {
    #[link_name = "rtcGetDeviceError"]
    fn rtc_get_device_error(device: sys::RTCDevice) -> u32;
    #[link_name = "rtcSetDeviceErrorFunction"]
    fn rtc_set_device_error_function(
        device: sys::RTCDevice,
        f: Option<unsafe extern "C" fn(*mut c_void, u32, *const c_char)>,
        user: *mut c_void,
    );
}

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

/// State the Embree callbacks write into; boxed so its address is stable for Embree's user
/// pointer, and owned by the device wrapper so it outlives every scene.
#[derive(Default)]
pub(crate) struct CallbackState {
    /// Bytes currently allocated by Embree for this device (monitor sum; can dip below 0 when
    /// memory allocated before the monitor was installed is freed).
    pub(crate) memory: AtomicI64,
    /// Highest value of `memory` since the last reset.
    pub(crate) peak: AtomicI64,
    /// Messages from the error callback not yet collected.
    pub(crate) errors: Mutex<Vec<String>>,
}

pub(crate) unsafe extern "C" fn error_callback(user: *mut c_void, code: u32, msg: *const c_char) {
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

pub(crate) unsafe extern "C" fn memory_callback(
    user: *mut c_void,
    bytes: isize,
    _post: bool,
) -> bool {
    if !user.is_null() {
        // SAFETY: as for `error_callback`.
        let state = unsafe { &*(user as *const CallbackState) };
        let now = state.memory.fetch_add(bytes as i64, Ordering::Relaxed) + bytes as i64;
        state.peak.fetch_max(now, Ordering::Relaxed);
    }
    true // never veto an allocation
}

struct DeviceInner {
    raw: sys::RTCDevice,
    state: Box<CallbackState>,
    config: EmbreeConfig,
    config_string: String,
    version: EmbreeVersion,
    /// Serialises scene builds so each build's memory delta is its own.
    build_lock: Mutex<()>,
}

// SAFETY: an Embree device handle may be used from any thread (Embree's API is thread-safe for
// device-level calls); the callback state is atomics and a mutex.
unsafe impl Send for DeviceInner {}
// SAFETY: see above.
unsafe impl Sync for DeviceInner {}

impl Drop for DeviceInner {
    fn drop(&mut self) {
        // SAFETY: we hold the reference created in `EmbreeDevice::new`; scenes keep this struct
        // (and so the callback state) alive through their own `Arc`.
        unsafe { sys::rtcReleaseDevice(self.raw) }
    }
}

/// An Embree device created with a pinned ISA and thread count; cheap to clone (shared).
#[derive(Clone)]
pub struct EmbreeDevice {
    inner: Arc<DeviceInner>,
}

impl fmt::Debug for EmbreeDevice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("EmbreeDevice")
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

impl EmbreeDevice {
    /// Create a device with config `isa=<isa>,threads=<threads>`, install the error and memory
    /// monitor callbacks, and refuse an Embree version other than [`SUPPORTED_VERSIONS`].
    pub fn new(config: &EmbreeConfig) -> Result<EmbreeDevice, EmbreeError> {
        let config_string = config.device_string()?;
        let c = CString::new(config_string.clone()).map_err(|_| EmbreeError::BadConfig {
            key: "isa",
            value: config.isa.clone(),
            reason: "contains a NUL byte".into(),
        })?;
        // SAFETY: `c` is a valid NUL-terminated string for the duration of the call.
        let raw = unsafe { sys::rtcNewDevice(c.as_ptr()) };
        if raw.is_null() {
            // SAFETY: with a null device Embree returns the thread's last device-creation error.
            let code = unsafe { rtc_get_device_error(std::ptr::null_mut()) };
            return Err(EmbreeError::DeviceCreation {
                config: config_string,
                code: error_name(code),
            });
        }
        let state = Box::<CallbackState>::default();
        let user = &*state as *const CallbackState as *mut c_void;
        // SAFETY: `raw` is a live device; `user` points to the boxed state, which lives as long
        // as `DeviceInner` (it is dropped after the device is released).
        unsafe {
            rtc_set_device_error_function(raw, Some(error_callback), user);
            sys::rtcSetDeviceMemoryMonitorFunction(raw, Some(memory_callback), user);
        }
        // SAFETY: `raw` is a live device; VERSION is a documented property in every Embree 4.
        let v = unsafe { sys::rtcGetDeviceProperty(raw, sys::RTCDeviceProperty::VERSION) };
        let inner = Arc::new(DeviceInner {
            raw,
            state,
            config: config.clone(),
            config_string,
            version: EmbreeVersion::from_property(v as i64),
            build_lock: Mutex::new(()),
        });
        // On refusal `inner` drops here and releases the device.
        inner.version.check()?;
        let dev = EmbreeDevice { inner };
        dev.check_errors("creating the device")?;
        Ok(dev)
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

    /// Highest [`Self::memory_bytes`] seen since the device was created.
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
    pub fn raw(&self) -> sys::RTCDevice {
        self.inner.raw
    }

    /// `Err` if Embree reported an error (error code or callback message) since the last check.
    fn check_errors(&self, during: &'static str) -> Result<(), EmbreeError> {
        // SAFETY: the device is alive; this reads and clears its error code.
        let code = unsafe { rtc_get_device_error(self.inner.raw) };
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

/// A committed Embree scene over one triangle geometry (geometry id 0, primitive id = triangle
/// index of the source [`Scene`]).
pub struct EmbreeScene {
    device: EmbreeDevice,
    raw: sys::RTCScene,
    // Shared buffers Embree reads from; must outlive `raw` and never move (heap, never resized).
    _vertices: Box<[f32]>,
    _indices: Box<[u32]>,
    info: EmbreeBuildInfo,
}

// SAFETY: a committed Embree scene is immutable and Embree documents rtcIntersect*/rtcOccluded*
// as thread-safe on it; the shared buffers are never written after the build.
unsafe impl Send for EmbreeScene {}
// SAFETY: see above.
unsafe impl Sync for EmbreeScene {}

impl Drop for EmbreeScene {
    fn drop(&mut self) {
        // SAFETY: we own the reference from rtcNewScene; the buffers are dropped after this.
        unsafe { sys::rtcReleaseScene(self.raw) }
    }
}

impl fmt::Debug for EmbreeScene {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("EmbreeScene")
            .field("info", &self.info)
            .finish()
    }
}

/// Deleter for the half-built scene on an error path.
struct SceneGuard(sys::RTCScene);

impl Drop for SceneGuard {
    fn drop(&mut self) {
        if !self.0.is_null() {
            // SAFETY: the scene handle came from rtcNewScene and is released once.
            unsafe { sys::rtcReleaseScene(self.0) }
        }
    }
}

impl EmbreeScene {
    /// Build a scene: one triangle geometry over shared vertex (with 16 bytes of padding at the
    /// end, as Embree's SSE loads need) and index buffers, `RTC_SCENE_FLAG_ROBUST` when `robust`,
    /// build quality `quality`, then commit. Records build time and memory.
    ///
    /// [`Scene`] guarantees finite coordinates and in-range indices, so Embree sees no invalid
    /// input. Builds on one device are serialised so each one's memory delta is exact.
    pub fn build(
        device: &EmbreeDevice,
        scene: &Scene,
        quality: Quality,
        robust: bool,
    ) -> Result<EmbreeScene, EmbreeError> {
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
        device.check_errors("an earlier Embree call (found before a scene build)")?;
        let state = &device.inner.state;
        let before = state.memory.load(Ordering::Relaxed);
        state.peak.store(before, Ordering::Relaxed);

        let dev = device.raw();
        // SAFETY (whole block): `dev` is live; every handle used was just created and checked;
        // the shared buffers are heap slices owned by the returned scene, sized for `n_vert`
        // vertices (+16 bytes) and `n_tri` triangles with the strides given.
        let guard = unsafe {
            let raw = sys::rtcNewScene(dev);
            if raw.is_null() {
                device.check_errors("creating a scene")?;
                return Err(EmbreeError::Embree {
                    during: "creating a scene",
                    message: "rtcNewScene returned null".into(),
                });
            }
            let guard = SceneGuard(raw);
            let flags = if robust {
                sys::RTCSceneFlags::ROBUST
            } else {
                sys::RTCSceneFlags::NONE
            };
            sys::rtcSetSceneFlags(raw, flags);
            sys::rtcSetSceneBuildQuality(raw, quality.raw());
            let geom = sys::rtcNewGeometry(dev, sys::RTCGeometryType::TRIANGLE);
            if geom.is_null() {
                device.check_errors("creating the triangle geometry")?;
                return Err(EmbreeError::Embree {
                    during: "creating the triangle geometry",
                    message: "rtcNewGeometry returned null".into(),
                });
            }
            sys::rtcSetGeometryBuildQuality(geom, quality.raw());
            sys::rtcSetSharedGeometryBuffer(
                geom,
                sys::RTCBufferType::VERTEX,
                0,
                sys::RTCFormat::FLOAT3,
                vertices.as_ptr() as *const c_void,
                0,
                12,
                n_vert,
            );
            sys::rtcSetSharedGeometryBuffer(
                geom,
                sys::RTCBufferType::INDEX,
                0,
                sys::RTCFormat::UINT3,
                indices.as_ptr() as *const c_void,
                0,
                12,
                n_tri,
            );
            sys::rtcCommitGeometry(geom);
            let id = sys::rtcAttachGeometry(raw, geom);
            sys::rtcReleaseGeometry(geom);
            device.check_errors("setting up the triangle geometry")?;
            if id != 0 {
                return Err(EmbreeError::Embree {
                    during: "attaching the triangle geometry",
                    message: format!("expected geometry id 0, got {id}"),
                });
            }
            guard
        };
        let t0 = Instant::now();
        // SAFETY: the scene is live and fully set up.
        unsafe { sys::rtcCommitScene(guard.0) };
        let build_seconds = t0.elapsed().as_secs_f64();
        device.check_errors("committing (building) the scene")?;
        let after = state.memory.load(Ordering::Relaxed);
        let peak = state.peak.load(Ordering::Relaxed).max(after);
        let raw = guard.0;
        std::mem::forget(guard);

        Ok(EmbreeScene {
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

    /// [`EmbreeScene::build`] with the quality and robust flag of the device's config.
    pub fn build_with_config(
        device: &EmbreeDevice,
        scene: &Scene,
    ) -> Result<EmbreeScene, EmbreeError> {
        let c = device.config();
        Self::build(device, scene, c.quality, c.robust)
    }

    /// Build statistics and settings.
    pub fn info(&self) -> &EmbreeBuildInfo {
        &self.info
    }

    /// The device it was built on.
    pub fn device(&self) -> &EmbreeDevice {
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
    pub fn raw(&self) -> sys::RTCScene {
        self.raw
    }

    /// Closest hit of one ray (`rtcIntersect1`).
    ///
    /// Embree requires `0 ≤ t_min ≤ t_max`; rays outside that are passed through unchanged and
    /// the answer is whatever Embree gives. Ties in `t` are not broken by primitive id.
    pub fn intersect1(&self, ray: &Ray) -> Option<Hit> {
        let mut rh = PaddedRayHit1::default();
        rh.rayhit.ray = ray1(ray, 0);
        rh.rayhit.hit.geom_id = INVALID_ID;
        rh.rayhit.hit.prim_id = INVALID_ID;
        rh.rayhit.hit.inst_id = [INVALID_ID];
        rh.rayhit.hit.inst_prim_id = [INVALID_ID];
        rh.intersect(self);
        let h = &rh.rayhit.hit;
        (h.geom_id != INVALID_ID).then_some(Hit {
            t: rh.rayhit.ray.tfar,
            prim: h.prim_id,
            u: h.u,
            v: h.v,
        })
    }

    /// Whether any hit exists (`rtcOccluded1`: `tfar` becomes `-inf` on a hit).
    pub fn occluded1(&self, ray: &Ray) -> bool {
        let mut r = PaddedRay1 {
            ray: ray1(ray, 0),
            ..Default::default()
        };
        r.occluded(self);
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
        if rays.len() != out.len() {
            return Err(EmbreeError::LengthMismatch {
                what: "intersect_packets",
                rays: rays.len(),
                out: out.len(),
            });
        }
        match width {
            4 => self.intersect_n::<4>(rays, out, |p, s, v| p.intersect(s, v)),
            8 => self.intersect_n::<8>(rays, out, |p, s, v| p.intersect(s, v)),
            16 => self.intersect_n::<16>(rays, out, |p, s, v| p.intersect(s, v)),
            w => return Err(EmbreeError::BadPacketWidth(w)),
        }
        Ok(())
    }

    /// Any-hit results of `rays` with `rtcOccluded4/8/16` (`width` = 4, 8 or 16).
    pub fn occluded_packets(
        &self,
        rays: &[Ray],
        width: usize,
        out: &mut [bool],
    ) -> Result<(), EmbreeError> {
        if rays.len() != out.len() {
            return Err(EmbreeError::LengthMismatch {
                what: "occluded_packets",
                rays: rays.len(),
                out: out.len(),
            });
        }
        match width {
            4 => self.occluded_n::<4>(rays, out, |p, s, v| p.occluded(s, v)),
            8 => self.occluded_n::<8>(rays, out, |p, s, v| p.occluded(s, v)),
            16 => self.occluded_n::<16>(rays, out, |p, s, v| p.occluded(s, v)),
            w => return Err(EmbreeError::BadPacketWidth(w)),
        }
        Ok(())
    }

    fn intersect_n<const N: usize>(
        &self,
        rays: &[Ray],
        out: &mut [Option<Hit>],
        call: impl Fn(&mut RayHitN<N>, &EmbreeScene, &ValidN<N>),
    ) {
        let mut p = Box::<RayHitN<N>>::default();
        for (rs, os) in rays.chunks(N).zip(out.chunks_mut(N)) {
            let valid = ValidN::<N>::first(rs.len());
            *p = RayHitN::default();
            fill_lanes(&mut p.ray, rs);
            call(&mut p, self, &valid);
            for (i, o) in os.iter_mut().enumerate() {
                *o = (p.hit.geom_id[i] != INVALID_ID).then_some(Hit {
                    t: p.ray.tfar[i],
                    prim: p.hit.prim_id[i],
                    u: p.hit.u[i],
                    v: p.hit.v[i],
                });
            }
        }
    }

    fn occluded_n<const N: usize>(
        &self,
        rays: &[Ray],
        out: &mut [bool],
        call: impl Fn(&mut PaddedRayN<N>, &EmbreeScene, &ValidN<N>),
    ) {
        let mut p = Box::<PaddedRayN<N>>::default();
        for (rs, os) in rays.chunks(N).zip(out.chunks_mut(N)) {
            let valid = ValidN::<N>::first(rs.len());
            *p = PaddedRayN::default();
            fill_lanes(&mut p.ray, rs);
            call(&mut p, self, &valid);
            for (i, o) in os.iter_mut().enumerate() {
                *o = p.ray.tfar[i] == f32::NEG_INFINITY;
            }
        }
    }
}

/// The Embree single ray for `ray`: mask all ones, flags 0, time 0.
pub(crate) fn ray1(ray: &Ray, id: u32) -> abi::Ray1 {
    abi::Ray1 {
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
        id,
        flags: 0,
    }
}

/// Fill the first `rays.len()` lanes (mask all ones, flags 0, time 0); the other lanes keep
/// their defaults and must be masked off by the caller.
pub(crate) fn fill_lanes<const N: usize>(r: &mut abi::RayN<N>, rays: &[Ray]) {
    for (i, ray) in rays.iter().enumerate().take(N) {
        r.org_x[i] = ray.org.x;
        r.org_y[i] = ray.org.y;
        r.org_z[i] = ray.org.z;
        r.tnear[i] = ray.t_min;
        r.dir_x[i] = ray.dir.x;
        r.dir_y[i] = ray.dir.y;
        r.dir_z[i] = ray.dir.z;
        r.time[i] = 0.0;
        r.tfar[i] = ray.t_max;
        r.mask[i] = u32::MAX;
        r.id[i] = i as u32;
        r.flags[i] = 0;
    }
}

impl Accel for EmbreeScene {
    /// Embree's answers to NaN/Inf rays are recorded as Embree gives them.
    const WELL_FORMED_GUARD: bool = false;

    fn name(&self) -> String {
        if self.info.robust {
            "embree-robust"
        } else {
            "embree"
        }
        .into()
    }

    fn params(&self) -> serde_json::Value {
        serde_json::json!({
            "isa": self.info.device.isa,
            "threads": self.info.device.threads,
            "quality": self.info.quality.name(),
            "robust": self.info.robust,
            "version": self.info.device.version,
        })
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
    }

    #[test]
    fn version_policy() {
        for ok in [40300, 40303, 40400, 40401, 40499] {
            assert!(EmbreeVersion::from_property(ok).check().is_ok(), "{ok}");
        }
        for bad in [40200, 40000, 40500, 50000, 31305] {
            let e = EmbreeVersion::from_property(bad).check().unwrap_err();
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
    fn quality_parse() {
        for q in Quality::ALL {
            assert_eq!(q.name().parse::<Quality>().unwrap(), q);
        }
        assert!("best".parse::<Quality>().unwrap_err().contains("best"));
    }
}
