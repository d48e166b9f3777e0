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
//! The 3.x structs are declared in [`abi`] with guard bytes after each. The device, scene and
//! [`Accel`] implementation mirror [`crate::embree`]: ISA pinned in the config string, thread
//! count, fast or `RTC_SCENE_FLAG_ROBUST` scenes at a chosen build quality, the memory monitor,
//! and a version check refusing any major version but 3.
//!
//! Where the library is looked for: `$ACCEL_BENCH_EMBREE3_LIB` alone when set (a path, e.g. a
//! non-existent one to test the "unavailable" path), otherwise [`SONAME`] through the dynamic
//! loader's search, then [`SYSTEM_DIRS`].

pub mod abi;

use crate::embree::{
    self, check_isa, error_callback, error_name, memory_callback, CallbackState, DeviceInfo,
    EmbreeBuildInfo, EmbreeConfig, EmbreeError, EmbreeVersion, Quality,
};
use abi::{PaddedContext, PaddedRay1, PaddedRayHit1, PaddedRayN, RayHitN, ValidN, INVALID_ID};
use accel_core::{Accel, BuildError, BuildStats, Counters, Hit, Ray, Scene};
use libloading::os::unix::Library;
use std::ffi::{CString, OsStr};
use std::fmt;
use std::os::raw::{c_char, c_int, c_void};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::Instant;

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

/// `Ok` for a version with major [`SUPPORTED_MAJOR`], otherwise the error naming it.
pub fn check_version(v: EmbreeVersion) -> Result<EmbreeVersion, Embree3Error> {
    if v.major == SUPPORTED_MAJOR {
        Ok(v)
    } else {
        Err(Embree3Error::UnsupportedVersion {
            found: v.to_string(),
            supported: SUPPORTED_VERSIONS,
        })
    }
}

type Handle = *mut c_void;
type ErrorFn = unsafe extern "C" fn(*mut c_void, u32, *const c_char);
type MemoryFn = unsafe extern "C" fn(*mut c_void, isize, bool) -> bool;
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
const BUFFER_TYPE_INDEX: u32 = 0;
const BUFFER_TYPE_VERTEX: u32 = 1;
const FORMAT_UINT3: u32 = 0x5003;
const FORMAT_FLOAT3: u32 = 0x9003;

fn quality_raw(q: Quality) -> u32 {
    match q {
        Quality::Low => 0,
        Quality::Medium => 1,
        Quality::High => 2,
    }
}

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

struct DeviceInner {
    lib: Arc<Embree3Lib>,
    raw: Handle,
    state: Box<CallbackState>,
    config: EmbreeConfig,
    config_string: String,
    version: EmbreeVersion,
    /// Serialises scene builds so each build's memory delta is its own.
    build_lock: Mutex<()>,
}

// SAFETY: as for the Embree 4 device: device-level calls are thread-safe, the callback state is
// atomics and a mutex, the library is never unloaded.
unsafe impl Send for DeviceInner {}
// SAFETY: see above.
unsafe impl Sync for DeviceInner {}

impl Drop for DeviceInner {
    fn drop(&mut self) {
        // SAFETY: we hold the reference from rtcNewDevice; scenes keep this struct alive.
        unsafe { (self.lib.api.release_device)(self.raw) }
    }
}

/// An Embree 3 device with a pinned ISA and thread count; cheap to clone (shared).
#[derive(Clone)]
pub struct Embree3Device {
    inner: Arc<DeviceInner>,
}

impl fmt::Debug for Embree3Device {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Embree3Device")
            .field("version", &self.inner.version)
            .field("config", &self.inner.config_string)
            .field("library", &self.inner.lib.path)
            .finish()
    }
}

impl Embree3Device {
    /// A device on the system's Embree 3 ([`Embree3Lib::system`]).
    pub fn new(config: &EmbreeConfig) -> Result<Embree3Device, Embree3Error> {
        Self::with_library(Embree3Lib::system()?, config)
    }

    /// Create a device with config `isa=<isa>,threads=<threads>` on `lib`, install the error and
    /// memory-monitor callbacks, and refuse a major version other than 3.
    pub fn with_library(
        lib: Arc<Embree3Lib>,
        config: &EmbreeConfig,
    ) -> Result<Embree3Device, Embree3Error> {
        check_isa(&config.isa)?;
        let config_string = config.device_string()?;
        let c = CString::new(config_string.clone()).map_err(|_| EmbreeError::BadConfig {
            key: "isa",
            value: config.isa.clone(),
            reason: "contains a NUL byte".into(),
        })?;
        let api = &lib.api;
        // SAFETY: `c` is a valid NUL-terminated string for the duration of the call.
        let raw = unsafe { (api.new_device)(c.as_ptr()) };
        if raw.is_null() {
            // SAFETY: with a null device Embree returns the thread's last device-creation error.
            let code = unsafe { (api.get_device_error)(std::ptr::null_mut()) };
            return Err(EmbreeError::DeviceCreation {
                config: config_string,
                code: error_name(code),
            }
            .into());
        }
        let state = Box::<CallbackState>::default();
        let user = &*state as *const CallbackState as *mut c_void;
        // SAFETY: `raw` is live; `user` points to the boxed state, which outlives the device.
        unsafe {
            (api.set_device_error_function)(raw, Some(error_callback), user);
            (api.set_device_memory_monitor_function)(raw, Some(memory_callback), user);
        }
        // SAFETY: `raw` is live; VERSION (0) is a documented property of every Embree 3.
        let v = unsafe { (api.get_device_property)(raw, DEVICE_PROPERTY_VERSION) };
        let inner = Arc::new(DeviceInner {
            lib: lib.clone(),
            raw,
            state,
            config: config.clone(),
            config_string,
            version: EmbreeVersion::from_property(v as i64),
            build_lock: Mutex::new(()),
        });
        // On refusal `inner` drops here and releases the device.
        check_version(inner.version)?;
        let dev = Embree3Device { inner };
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

    /// The library's version (`rtcGetDeviceProperty(RTC_DEVICE_PROPERTY_VERSION)`).
    pub fn version(&self) -> EmbreeVersion {
        self.inner.version
    }

    /// The version as `major.minor.patch`.
    pub fn version_string(&self) -> String {
        self.inner.version.to_string()
    }

    /// The ISA pinned in the config string (the configured value; Embree reports none).
    pub fn isa(&self) -> &str {
        &self.inner.config.isa
    }

    /// Worker threads from the config (0 = Embree's default).
    pub fn threads(&self) -> u32 {
        self.inner.config.threads
    }

    /// The library file (or soname) the device's functions come from.
    pub fn library_path(&self) -> &str {
        &self.inner.lib.path
    }

    /// Bytes Embree 3 currently has allocated for this device (memory monitor; clamped at 0).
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

    fn api(&self) -> &Api {
        &self.inner.lib.api
    }

    /// `Err` if Embree reported an error (error code or callback message) since the last check.
    fn check_errors(&self, during: &'static str) -> Result<(), EmbreeError> {
        // SAFETY: the device is alive; this reads and clears its error code.
        let code = unsafe { (self.api().get_device_error)(self.inner.raw) };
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

/// A committed Embree 3 scene over one triangle geometry (geometry id 0, primitive id = triangle
/// index of the source [`Scene`]).
pub struct Embree3Scene {
    device: Embree3Device,
    raw: Handle,
    // Shared buffers Embree reads from; must outlive `raw` and never move.
    _vertices: Box<[f32]>,
    _indices: Box<[u32]>,
    info: EmbreeBuildInfo,
}

// SAFETY: a committed scene is immutable; rtcIntersect*/rtcOccluded* are thread-safe on it.
unsafe impl Send for Embree3Scene {}
// SAFETY: see above.
unsafe impl Sync for Embree3Scene {}

impl Drop for Embree3Scene {
    fn drop(&mut self) {
        // SAFETY: we own the reference from rtcNewScene; the buffers are dropped after this.
        unsafe { (self.device.api().release_scene)(self.raw) }
    }
}

impl fmt::Debug for Embree3Scene {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Embree3Scene")
            .field("info", &self.info)
            .finish()
    }
}

/// Releases a half-built scene on an error path.
struct SceneGuard<'a>(&'a Api, Handle);

impl Drop for SceneGuard<'_> {
    fn drop(&mut self) {
        if !self.1.is_null() {
            // SAFETY: the handle came from rtcNewScene and is released once.
            unsafe { (self.0.release_scene)(self.1) }
        }
    }
}

impl Embree3Scene {
    /// Build a scene as [`crate::embree::EmbreeScene::build`] does: one triangle geometry over
    /// shared buffers (16 bytes of padding after the last vertex), `RTC_SCENE_FLAG_ROBUST` when
    /// `robust`, build quality `quality`; records build time and memory.
    pub fn build(
        device: &Embree3Device,
        scene: &Scene,
        quality: Quality,
        robust: bool,
    ) -> Result<Embree3Scene, Embree3Error> {
        let mut vertices: Vec<f32> = Vec::with_capacity(scene.positions().len() * 3 + 4);
        for p in scene.positions() {
            vertices.extend_from_slice(&[p.x, p.y, p.z]);
        }
        vertices.extend_from_slice(&[0.0; 4]);
        let vertices = vertices.into_boxed_slice();
        let indices: Box<[u32]> = scene.indices().iter().flatten().copied().collect();
        let n_vert = scene.positions().len();
        let n_tri = scene.num_triangles();

        let _lock = device
            .inner
            .build_lock
            .lock()
            .unwrap_or_else(|p| p.into_inner());
        device.check_errors("an earlier Embree 3 call (found before a scene build)")?;
        let state = &device.inner.state;
        let before = state.memory.load(Ordering::Relaxed);
        state.peak.store(before, Ordering::Relaxed);

        let api = device.api();
        let dev = device.inner.raw;
        // SAFETY (whole block): `dev` is live; every handle used was just created and checked;
        // the shared buffers are heap slices owned by the returned scene, sized for `n_vert`
        // vertices (+16 bytes) and `n_tri` triangles with the strides given.
        let guard = unsafe {
            let raw = (api.new_scene)(dev);
            if raw.is_null() {
                device.check_errors("creating a scene")?;
                return Err(EmbreeError::Embree {
                    during: "creating a scene",
                    message: "rtcNewScene returned null".into(),
                }
                .into());
            }
            let guard = SceneGuard(api, raw);
            let flags = if robust {
                SCENE_FLAG_ROBUST
            } else {
                SCENE_FLAG_NONE
            };
            (api.set_scene_flags)(raw, flags);
            (api.set_scene_build_quality)(raw, quality_raw(quality));
            let geom = (api.new_geometry)(dev, GEOMETRY_TYPE_TRIANGLE);
            if geom.is_null() {
                device.check_errors("creating the triangle geometry")?;
                return Err(EmbreeError::Embree {
                    during: "creating the triangle geometry",
                    message: "rtcNewGeometry returned null".into(),
                }
                .into());
            }
            (api.set_geometry_build_quality)(geom, quality_raw(quality));
            (api.set_shared_geometry_buffer)(
                geom,
                BUFFER_TYPE_VERTEX,
                0,
                FORMAT_FLOAT3,
                vertices.as_ptr() as *const c_void,
                0,
                12,
                n_vert,
            );
            (api.set_shared_geometry_buffer)(
                geom,
                BUFFER_TYPE_INDEX,
                0,
                FORMAT_UINT3,
                indices.as_ptr() as *const c_void,
                0,
                12,
                n_tri,
            );
            (api.commit_geometry)(geom);
            let id = (api.attach_geometry)(raw, geom);
            (api.release_geometry)(geom);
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
        unsafe { (api.commit_scene)(guard.1) };
        let build_seconds = t0.elapsed().as_secs_f64();
        device.check_errors("committing (building) the scene")?;
        let after = state.memory.load(Ordering::Relaxed);
        let peak = state.peak.load(Ordering::Relaxed).max(after);
        let raw = guard.1;
        std::mem::forget(guard);

        Ok(Embree3Scene {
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

    /// [`Embree3Scene::build`] with the quality and robust flag of the device's config.
    pub fn build_with_config(
        device: &Embree3Device,
        scene: &Scene,
    ) -> Result<Embree3Scene, Embree3Error> {
        let c = device.config();
        Self::build(device, scene, c.quality, c.robust)
    }

    /// Build statistics and settings.
    pub fn info(&self) -> &EmbreeBuildInfo {
        &self.info
    }

    /// The device it was built on.
    pub fn device(&self) -> &Embree3Device {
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

    /// Bytes Embree 3 retained for this scene (memory-monitor delta over the build).
    pub fn build_bytes(&self) -> u64 {
        self.info.build_bytes
    }

    /// `rtcIntersect1` on a caller-owned padded ray/hit with a caller-owned padded context
    /// (initialised with [`abi::IntersectContext::new`]); the guard bytes of both are never
    /// Embree's to write.
    pub fn intersect1_raw(&self, rayhit: &mut PaddedRayHit1, context: &mut PaddedContext) {
        // SAFETY: the scene is committed and alive; both structs have the 3.13.5 layout, are
        // 16-byte aligned and are followed by GUARD_1 spare bytes.
        unsafe {
            (self.device.api().intersect1)(self.raw, &mut context.context, &mut rayhit.rayhit)
        }
    }

    /// `rtcOccluded1` on a caller-owned padded ray (`tfar` becomes `-inf` on a hit).
    pub fn occluded1_raw(&self, ray: &mut PaddedRay1, context: &mut PaddedContext) {
        // SAFETY: as for `intersect1_raw`; RTCRay is followed by GUARD_1 spare bytes.
        unsafe { (self.device.api().occluded1)(self.raw, &mut context.context, &mut ray.ray) }
    }

    /// `rtcIntersect4/8/16` (`N` = 4, 8 or 16) on the lanes `valid` marks active.
    pub fn intersect_packet_raw<const N: usize>(
        &self,
        valid: &ValidN<N>,
        packet: &mut RayHitN<N>,
        context: &mut PaddedContext,
    ) -> Result<(), EmbreeError> {
        let api = self.device.api();
        let f = match N {
            4 => api.intersect4,
            8 => api.intersect8,
            16 => api.intersect16,
            n => return Err(EmbreeError::BadPacketWidth(n)),
        };
        // SAFETY: `f` is rtcIntersectN for exactly this N; `valid` and `packet` are 64-byte
        // aligned (Embree needs 4·N), `packet` has the 3.13.5 layout plus GUARD_N spare bytes.
        unsafe {
            f(
                valid.0.as_ptr(),
                self.raw,
                &mut context.context,
                packet as *mut RayHitN<N> as *mut c_void,
            )
        };
        Ok(())
    }

    /// `rtcOccluded4/8/16` (`N` = 4, 8 or 16) on the lanes `valid` marks active.
    pub fn occluded_packet_raw<const N: usize>(
        &self,
        valid: &ValidN<N>,
        packet: &mut PaddedRayN<N>,
        context: &mut PaddedContext,
    ) -> Result<(), EmbreeError> {
        let api = self.device.api();
        let f = match N {
            4 => api.occluded4,
            8 => api.occluded8,
            16 => api.occluded16,
            n => return Err(EmbreeError::BadPacketWidth(n)),
        };
        // SAFETY: as for `intersect_packet_raw`; the rays are at offset 0 of the padded struct.
        unsafe {
            f(
                valid.0.as_ptr(),
                self.raw,
                &mut context.context,
                packet as *mut PaddedRayN<N> as *mut c_void,
            )
        };
        Ok(())
    }

    /// Closest hit of one ray (`rtcIntersect1`); ties in `t` are not broken by primitive id.
    pub fn intersect1(&self, ray: &Ray) -> Option<Hit> {
        let mut rh = PaddedRayHit1::default();
        rh.rayhit.ray = embree::ray1(ray, 0);
        rh.rayhit.hit.geom_id = INVALID_ID;
        rh.rayhit.hit.prim_id = INVALID_ID;
        rh.rayhit.hit.inst_id = [INVALID_ID];
        let mut ctx = PaddedContext::default();
        self.intersect1_raw(&mut rh, &mut ctx);
        let h = &rh.rayhit.hit;
        (h.geom_id != INVALID_ID).then_some(Hit {
            t: rh.rayhit.ray.tfar,
            prim: h.prim_id,
            u: h.u,
            v: h.v,
        })
    }

    /// Whether any hit exists (`rtcOccluded1`).
    pub fn occluded1(&self, ray: &Ray) -> bool {
        let mut r = PaddedRay1 {
            ray: embree::ray1(ray, 0),
            ..Default::default()
        };
        let mut ctx = PaddedContext::default();
        self.occluded1_raw(&mut r, &mut ctx);
        r.ray.tfar == f32::NEG_INFINITY
    }

    /// Closest hits of `rays` with `rtcIntersect4/8/16` (`width` = 4, 8 or 16); the tail packet
    /// has its unused lanes masked off.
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
            4 => self.intersect_n::<4>(rays, out),
            8 => self.intersect_n::<8>(rays, out),
            16 => self.intersect_n::<16>(rays, out),
            w => Err(EmbreeError::BadPacketWidth(w)),
        }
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
            4 => self.occluded_n::<4>(rays, out),
            8 => self.occluded_n::<8>(rays, out),
            16 => self.occluded_n::<16>(rays, out),
            w => Err(EmbreeError::BadPacketWidth(w)),
        }
    }

    fn intersect_n<const N: usize>(
        &self,
        rays: &[Ray],
        out: &mut [Option<Hit>],
    ) -> Result<(), EmbreeError> {
        let mut p = Box::<RayHitN<N>>::default();
        let mut ctx = PaddedContext::default();
        for (rs, os) in rays.chunks(N).zip(out.chunks_mut(N)) {
            let valid = ValidN::<N>::first(rs.len());
            *p = RayHitN::default();
            embree::fill_lanes(&mut p.ray, rs);
            ctx.context = abi::IntersectContext::new();
            self.intersect_packet_raw(&valid, &mut p, &mut ctx)?;
            for (i, o) in os.iter_mut().enumerate() {
                *o = (p.hit.geom_id[i] != INVALID_ID).then_some(Hit {
                    t: p.ray.tfar[i],
                    prim: p.hit.prim_id[i],
                    u: p.hit.u[i],
                    v: p.hit.v[i],
                });
            }
        }
        Ok(())
    }

    fn occluded_n<const N: usize>(
        &self,
        rays: &[Ray],
        out: &mut [bool],
    ) -> Result<(), EmbreeError> {
        let mut p = Box::<PaddedRayN<N>>::default();
        let mut ctx = PaddedContext::default();
        for (rs, os) in rays.chunks(N).zip(out.chunks_mut(N)) {
            let valid = ValidN::<N>::first(rs.len());
            *p = PaddedRayN::default();
            embree::fill_lanes(&mut p.ray, rs);
            ctx.context = abi::IntersectContext::new();
            self.occluded_packet_raw(&valid, &mut p, &mut ctx)?;
            for (i, o) in os.iter_mut().enumerate() {
                *o = p.ray.tfar[i] == f32::NEG_INFINITY;
            }
        }
        Ok(())
    }
}

impl Accel for Embree3Scene {
    /// Embree's answers to NaN/Inf rays are recorded as Embree gives them.
    const WELL_FORMED_GUARD: bool = false;

    fn name(&self) -> String {
        if self.info.robust {
            "embree3-robust"
        } else {
            "embree3"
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
            "library": self.device.library_path(),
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

    /// Only `bytes` (the memory-monitor delta over the build) is known.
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
    fn version_policy_accepts_only_major_3() {
        for ok in [30000, 31305, 31399] {
            assert!(
                check_version(EmbreeVersion::from_property(ok)).is_ok(),
                "{ok}"
            );
        }
        for bad in [40400, 40303, 20900, 50000] {
            let e = check_version(EmbreeVersion::from_property(bad)).unwrap_err();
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
