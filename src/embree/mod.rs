//! Ray tracing through Embree: a safe wrapper over the C shim in `ffi/`.
//!
//! The renderer asks two questions of the scene: the closest hit along a segment
//! `o + t·d, t ∈ [t_min, t_max]` ([`Accel::intersect`]) and whether anything blocks it
//! ([`Accel::occluded`]). Embree answers both; this module is the only place in the crate with
//! `unsafe`, and no raw pointer or Embree struct leaves it.
//!
//! # Shape
//! - [`Device`] owns an Embree device (its build threads are capped by `threads=N`, since Embree
//!   builds on TBB's pool, apart from rayon's).
//! - [`SceneBuilder`] collects triangle meshes (validated here: Embree silently drops primitives
//!   with NaN, infinite or huge coordinates) and is consumed by [`SceneBuilder::commit`], which
//!   returns an [`Accel`]. This typestate is the thread-safety argument: Embree allows concurrent
//!   queries on a committed scene but not concurrent modification, and an `Accel` has no way to
//!   be modified, so it is `Send + Sync` and shared by reference across rayon workers.
//! - Embree's errors are read on the calling thread right after each build call (device, buffer,
//!   commit), never per ray: queries cannot fail, and an invalid ray (non-finite, zero direction,
//!   `t_min < 0` or `t_min > t_max`) is never handed to Embree but answered as a miss.
//!
//! # Decisions
//! - **No copies at the boundary.** The shim's ray and hit structs are Embree's own layouts
//!   (`RTCRay`, `RTCRayHit`, `RTCRay8`, `RTCRayHit8`, `RTCRay16`, `RTCRayHit16`, every offset
//!   checked by `_Static_assert`),
//!   so a [`Ray`] is converted once, here, straight into what Embree reads, and the shim passes
//!   the pointer through. Copying through version-neutral structs in C cost about 10 % on single
//!   Cornell rays.
//! - **Float environment.** Embree recommends flush-to-zero and denormals-are-zero (MXCSR) on
//!   every tracing thread, for speed. Changing MXCSR under Rust code is undefined behaviour, so
//!   the shim never leaves it changed. Packet calls save it, set FTZ/DAZ and restore it, once per
//!   call of up to 256 rays. Single-ray calls leave it alone: reading and writing MXCSR around
//!   every ray stalls the pipeline for more than the denormals it would spare, which Embree's
//!   triangle tests produce only for coordinates below about 1e-13 (`ffi/README.md`;
//!   docs/performance.md, "Thirteenth round"). `-DRD_FTZ_DAZ_SINGLE` switches it back on.
//! - **Overhead against raw C** (`benches/rays.rs`: the same committed scene and the same rays
//!   traced by plain C in the same process, FTZ/DAZ set once per thread): the wrapper keeps at
//!   least 90 % (single rays, measured with the per-ray FTZ/DAZ switch since dropped; 94 % for
//!   packets) of raw Embree's rays per CPU-second on the 32-triangle Cornell box, where a query
//!   costs 23–80 ns, and at least 97 % on the million-triangle scene, 1 and 2 threads (table in
//!   `ffi/README.md`). What is left is validation ([`is_traceable`] on every ray), the
//!   transposition into packets and the `Option<Hit>` per ray: together 1–3 ns per ray.
//! - **Batches** ([`Accel::intersect_batch`], [`Accel::occluded_batch`]) are traced as packets of
//!   8 (`rtcIntersect8`/`rtcOccluded8`, native on AVX2 and present in Embree 3 and 4; streams
//!   exist only in Embree 3). Packets win most on coherent rays (VPL gather, camera rays).
//!   [`Packet16`] is one 16-wide packet filled lane by lane (`rtcIntersect16`/`rtcOccluded16`):
//!   the path tracer's wavefront, whose 16 lanes are 16 independent paths, and both
//!   integrators' camera rays, 16 neighbouring pixels at a time with Embree's coherence hint
//!   ([`Coherence`]).
//! - **Build options.** See [`BuildOptions::default`] for the measured cost of robust mode.
//! - Left out deliberately: instancing, motion blur, filter functions, user geometry, quads and
//!   curves; the renderer needs triangles only.
#![allow(unsafe_code)]

pub mod baseline;
mod sys;
#[cfg(test)]
mod tests;

use std::ffi::{CStr, CString};
use std::mem::MaybeUninit;
use std::ptr::NonNull;
use std::sync::{Arc, Mutex};

use glam::Vec3;

use crate::error::{Error, Result};
use crate::geometry::Ray;

/// Largest coordinate magnitude accepted: Embree silently drops primitives with values beyond
/// about 1.844e18 (`rtcCommitScene` documentation), so we reject them with a message instead.
pub const MAX_COORDINATE: f32 = 1.8e18;

// The shim reads `Vec3` slices as packed xyz floats.
const _: () = assert!(std::mem::size_of::<Vec3>() == 12 && std::mem::align_of::<Vec3>() == 4);

/// The first error Embree raised on this thread during the latest shim build call, if any,
/// as `"<what>: <Embree's message> (<RTCError name>)"`.
fn take_error(what: &str) -> Option<Error> {
    let mut buf = [0 as std::os::raw::c_char; 512];
    // SAFETY: `buf` is writable for `buf.len()` bytes; the shim writes at most that many,
    // NUL-terminated.
    let code = unsafe { sys::rd_take_error(buf.as_mut_ptr(), buf.len()) };
    if code == 0 {
        return None;
    }
    // SAFETY: the shim always NUL-terminates `buf` (when `len > 0`).
    let message = unsafe { CStr::from_ptr(buf.as_ptr()) }.to_string_lossy();
    // SAFETY: `rd_error_name` returns a pointer to a static NUL-terminated string for any code.
    let name = unsafe { CStr::from_ptr(sys::rd_error_name(code)) }.to_string_lossy();
    Some(Error::Embree(if message.is_empty() {
        format!("{what}: {name}")
    } else {
        format!("{what}: {message} ({name})")
    }))
}

/// Owner of one `RTCDevice` reference.
struct DeviceInner {
    raw: NonNull<sys::rd_device>,
    /// Serialises the calls that touch the device itself (new scene, new geometry, commit):
    /// Embree does not promise that concurrent API calls on one object are safe.
    lock: Mutex<()>,
}

impl DeviceInner {
    fn lock(&self) -> std::sync::MutexGuard<'_, ()> {
        // The guarded value is `()`, so a poisoned lock protects nothing broken.
        self.lock
            .lock()
            .unwrap_or_else(|poison| poison.into_inner())
    }
}

impl Drop for DeviceInner {
    fn drop(&mut self) {
        // SAFETY: `raw` came from `rd_device_new` and this is its only owner; scenes built on it
        // hold their own Embree reference, so they stay valid.
        unsafe { sys::rd_device_release(self.raw.as_ptr()) }
    }
}

// SAFETY: an Embree device is not tied to the thread that created it, and its reference count is
// atomic, so it may be released on any thread (Send). Shared use (Sync) goes through `&self`
// methods that either only read properties or take `lock` around every call that creates or
// commits objects on the device.
unsafe impl Send for DeviceInner {}
// SAFETY: see the `Send` impl above: all shared access is read-only or serialised by `lock`.
unsafe impl Sync for DeviceInner {}

/// An Embree device. Cloning shares it.
#[derive(Clone)]
pub struct Device {
    inner: Arc<DeviceInner>,
}

/// Embree's tasking system, as reported by the device.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TaskingSystem {
    /// Embree's own thread pool.
    Internal,
    /// Intel TBB (Debian's build).
    Tbb,
    /// Microsoft PPL.
    Ppl,
    /// A value this wrapper does not know.
    Other(i64),
}

/// What the loaded Embree library was built with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DeviceProperties {
    /// Library version as `major·10000 + minor·100 + patch` (Debian 12: 31305).
    pub version: u32,
    /// Major version of the headers the shim was compiled against.
    pub header_major: u32,
    /// Whether ray masks are compiled in (then a zero ray mask hits nothing).
    pub ray_mask_supported: bool,
    /// Whether back faces are culled (the renderer needs them: must be false).
    pub backface_culling: bool,
    /// Whether filter functions are supported.
    pub filter_function: bool,
    /// Whether Embree itself skips invalid rays (if false, this wrapper must: it does).
    pub ignore_invalid_rays: bool,
    /// Whether 8-wide packets run natively (AVX2 and up) rather than emulated.
    pub native_packet8: bool,
    /// The tasking system builds run on.
    pub tasking_system: TaskingSystem,
}

impl DeviceProperties {
    /// Major version of the loaded library.
    pub fn version_major(&self) -> u32 {
        self.version / 10000
    }
}

impl Device {
    /// A device whose builds use at most `threads` threads (`None`: Embree's default, all cores).
    /// Errors with Embree's message when the device cannot be created.
    pub fn new(threads: Option<usize>) -> Result<Device> {
        match threads {
            Some(0) => Err(Error::Embree("a device needs at least one thread".into())),
            Some(n) => Device::with_config(&format!("threads={n}")),
            None => Device::with_config(""),
        }
    }

    /// A device from an Embree configuration string (`rtcNewDevice`), e.g. `"threads=2,verbose=1"`.
    pub fn with_config(config: &str) -> Result<Device> {
        let c_config = CString::new(config)
            .map_err(|_| Error::Embree(format!("device config {config:?} contains a NUL byte")))?;
        // SAFETY: `c_config` is a valid NUL-terminated string that outlives the call.
        let raw = unsafe { sys::rd_device_new(c_config.as_ptr()) };
        let what = format!("rtcNewDevice({config:?})");
        match NonNull::new(raw) {
            Some(raw) => {
                let device = Device {
                    inner: Arc::new(DeviceInner {
                        raw,
                        lock: Mutex::new(()),
                    }),
                };
                match take_error(&what) {
                    Some(e) => Err(e),
                    None => Ok(device),
                }
            }
            None => Err(take_error(&what)
                .unwrap_or_else(|| Error::Embree(format!("{what}: failed without an error code")))),
        }
    }

    /// The library's build configuration (`rtcGetDeviceProperty`).
    pub fn properties(&self) -> DeviceProperties {
        let mut p = sys::rd_device_properties {
            version: 0,
            native_ray8_supported: 0,
            ray_mask_supported: 0,
            backface_culling_enabled: 0,
            filter_function_supported: 0,
            ignore_invalid_rays_enabled: 0,
            tasking_system: 0,
        };
        {
            let _guard = self.inner.lock();
            // SAFETY: the device pointer is live (owned by `inner`); `p` is a valid out-pointer.
            unsafe { sys::rd_device_get_properties(self.inner.raw.as_ptr(), &mut p) };
            // Property queries cannot fail on a live device; drop any record so it cannot be
            // mistaken for a later call's error.
            let _ = take_error("rtcGetDeviceProperty");
        }
        // SAFETY: a pure function returning a constant.
        let header_major = unsafe { sys::rd_header_version_major() };
        DeviceProperties {
            version: u32::try_from(p.version).unwrap_or(0),
            header_major: u32::try_from(header_major).unwrap_or(0),
            ray_mask_supported: p.ray_mask_supported != 0,
            backface_culling: p.backface_culling_enabled != 0,
            filter_function: p.filter_function_supported != 0,
            ignore_invalid_rays: p.ignore_invalid_rays_enabled != 0,
            native_packet8: p.native_ray8_supported != 0,
            tasking_system: match p.tasking_system {
                0 => TaskingSystem::Internal,
                1 => TaskingSystem::Tbb,
                2 => TaskingSystem::Ppl,
                other => TaskingSystem::Other(other),
            },
        }
    }
}

impl std::fmt::Debug for Device {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Device").finish_non_exhaustive()
    }
}

/// Owner of one `RTCScene` reference.
struct SceneHandle(NonNull<sys::rd_scene>);

impl Drop for SceneHandle {
    fn drop(&mut self) {
        // SAFETY: the pointer came from `rd_scene_new` and this handle is its only owner; `&mut
        // self` means no query is running on it.
        unsafe { sys::rd_scene_release(self.0.as_ptr()) }
    }
}

/// Embree's hint on how a packet's rays relate (`RTC_INTERSECT_CONTEXT_FLAG_*` in Embree 3,
/// `RTC_RAY_QUERY_FLAG_*` in Embree 4); a hint only: the hits are the same either way up to
/// exact ties between overlapping triangles, which the coherent kernel may break otherwise (it
/// does on the stiff suite's coincident faces, `degenerate-triangles`).
///
/// Coherent for rays from one eye through neighbouring pixels: Embree then traverses the
/// packet's rays of one direction octant together, culling nodes by their common frustum
/// (`intersectCoherent` in its hybrid kernels), where incoherent packets fall back to single
/// rays as they diverge; incoherent for everything else. Raw C, robust build, 1 thread
/// (`cargo bench --bench rays -- width`; docs/performance.md, "Twenty-first round"): camera rays
/// in packets of 16 coherent 63.0 Mrays per CPU-second against 19.7 incoherent on the Cornell
/// box, 5.66 against 3.15 on a million triangles; but random shadow pairs 4.3 against 11.7, and
/// with the hint the gather's own shadow packets made `ir` slower. So only camera rays take it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Coherence {
    /// Rays from one point through neighbouring directions (a row of pixels).
    Coherent,
    /// Anything else: bounces, shadow segments.
    Incoherent,
}

impl Coherence {
    fn coherent(self) -> bool {
        self == Coherence::Coherent
    }
}

/// Build quality of the bounding volume hierarchy (`RTC_BUILD_QUALITY_*`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BuildQuality {
    /// Fast build, slower tracing (Morton builder).
    Low,
    /// Embree's default: SAH builder.
    Medium,
    /// SAH with spatial splits (not combined with robust mode in Embree 3).
    High,
}

/// How [`SceneBuilder::commit`] builds the acceleration structure.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BuildOptions {
    /// `RTC_SCENE_FLAG_ROBUST`: watertight (Plücker) triangle tests, so rays do not slip through
    /// shared edges.
    pub robust: bool,
    /// BVH build quality.
    pub quality: BuildQuality,
}

impl Default for BuildOptions {
    /// Robust on, quality high. Robust mode cost 22–28 % of the ray rate on the Cornell box and
    /// 7–27 % on the million-triangle scene (`benches/rays.rs`, 1 thread, rays per CPU-second),
    /// but without it rays slip through shared edges, and instant radiosity's shadow rays end
    /// exactly on surfaces, so leaks would show as light bleeding. In Embree 3 robust mode also
    /// turns off spatial splits, so "high" then builds as fast as "medium" (0.39 s vs 1.38 s for
    /// high without robust, 1M triangles on 2 threads, on a loaded machine; earlier runs: 1.0 s
    /// vs 1.9 s).
    fn default() -> Self {
        BuildOptions {
            robust: true,
            quality: BuildQuality::High,
        }
    }
}

/// Collects triangle meshes for one scene; [`commit`](SceneBuilder::commit) turns it into an
/// [`Accel`].
///
/// A builder may move between threads but not be shared by them (Embree forbids concurrent
/// modification of one scene):
/// ```compile_fail
/// fn shared<T: Sync>() {}
/// shared::<radiant::embree::SceneBuilder>();
/// ```
pub struct SceneBuilder {
    // Field order is drop order: the scene before the device reference.
    scene: SceneHandle,
    device: Device,
    geometries: u32,
}

// SAFETY: an uncommitted Embree scene has no thread affinity; moving the builder moves sole
// ownership. It is deliberately not Sync (the raw pointer inside keeps it so).
unsafe impl Send for SceneBuilder {}

impl SceneBuilder {
    /// An empty scene on `device`.
    pub fn new(device: &Device) -> Result<SceneBuilder> {
        let _guard = device.inner.lock();
        // SAFETY: the device pointer is live for the call (owned by `device`).
        let raw = unsafe { sys::rd_scene_new(device.inner.raw.as_ptr()) };
        let error = take_error("rtcNewScene");
        match (NonNull::new(raw), error) {
            (Some(raw), None) => Ok(SceneBuilder {
                scene: SceneHandle(raw),
                device: device.clone(),
                geometries: 0,
            }),
            (raw, error) => {
                drop(raw.map(SceneHandle));
                Err(error.unwrap_or_else(|| Error::Embree("rtcNewScene returned NULL".into())))
            }
        }
    }

    /// Adds one triangle mesh; returns its geometry id (0, 1, … in call order). Validates: at
    /// least one triangle, finite coordinates (|x| < [`MAX_COORDINATE`], since Embree drops such
    /// primitives silently), indices in range; errors as [`Error::Scene`] saying what is wrong.
    pub fn add_triangles(&mut self, positions: &[Vec3], triangles: &[[u32; 3]]) -> Result<u32> {
        validate_mesh(positions, triangles)?;
        let mut geom_id = u32::MAX;
        let _guard = self.device.inner.lock();
        // SAFETY: device and scene pointers are live; `positions` is `len` packed xyz f32 triples
        // (Vec3 is repr(C) of three f32, checked above) and `triangles` `len` packed u32
        // triples; the shim copies both before returning; `geom_id` is a valid out-pointer.
        let code = unsafe {
            sys::rd_scene_add_triangles(
                self.device.inner.raw.as_ptr(),
                self.scene.0.as_ptr(),
                positions.as_ptr().cast::<f32>(),
                positions.len(),
                triangles.as_ptr().cast::<u32>(),
                triangles.len(),
                &mut geom_id,
            )
        };
        if let Some(e) = take_error("adding a triangle mesh") {
            return Err(e);
        }
        if code != 0 || geom_id == sys::RD_INVALID_ID {
            return Err(Error::Embree(format!(
                "adding a triangle mesh failed (code {code})"
            )));
        }
        self.geometries += 1;
        Ok(geom_id)
    }

    /// Number of meshes added so far.
    pub fn geometry_count(&self) -> u32 {
        self.geometries
    }

    /// Builds the acceleration structure (on Embree's own threads, capped by the device's
    /// `threads`); afterwards the scene is immutable.
    pub fn commit(self, options: BuildOptions) -> Result<Accel> {
        let quality = match options.quality {
            BuildQuality::Low => sys::RD_QUALITY_LOW,
            BuildQuality::Medium => sys::RD_QUALITY_MEDIUM,
            BuildQuality::High => sys::RD_QUALITY_HIGH,
        };
        {
            let _guard = self.device.inner.lock();
            // SAFETY: device and scene are live; `self` is consumed, so nothing else can modify
            // or query the scene during the build.
            let code = unsafe {
                sys::rd_scene_commit(
                    self.device.inner.raw.as_ptr(),
                    self.scene.0.as_ptr(),
                    quality as i32,
                    options.robust,
                )
            };
            if let Some(e) = take_error("rtcCommitScene") {
                return Err(e);
            }
            if code != 0 {
                return Err(Error::Embree(format!(
                    "rtcCommitScene failed (code {code})"
                )));
            }
        }
        Ok(Accel {
            scene: self.scene,
            _device: self.device,
            geometries: self.geometries,
        })
    }
}

impl std::fmt::Debug for SceneBuilder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SceneBuilder")
            .field("geometries", &self.geometries)
            .finish_non_exhaustive()
    }
}

/// Checks a mesh before Embree sees it (Embree itself never reports bad primitives).
fn validate_mesh(positions: &[Vec3], triangles: &[[u32; 3]]) -> Result<()> {
    if triangles.is_empty() {
        return Err(Error::Scene("triangle mesh has no triangles".into()));
    }
    if u32::try_from(triangles.len()).is_err() || u32::try_from(positions.len()).is_err() {
        return Err(Error::Scene(format!(
            "triangle mesh too large ({} vertices, {} triangles; at most 2^32 - 1 each)",
            positions.len(),
            triangles.len()
        )));
    }
    if let Some((i, p)) = positions
        .iter()
        .enumerate()
        .find(|(_, p)| !(p.is_finite() && p.abs().max_element() < MAX_COORDINATE))
    {
        return Err(Error::Scene(format!(
            "triangle mesh vertex {i} is ({}, {}, {}): coordinates must be finite and below \
             {MAX_COORDINATE:e} in magnitude",
            p.x, p.y, p.z
        )));
    }
    let n = positions.len() as u64;
    if let Some((i, t)) = triangles
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|&k| u64::from(k) >= n))
    {
        return Err(Error::Scene(format!(
            "triangle {i} has indices {t:?}, but the mesh has only {n} vertices"
        )));
    }
    Ok(())
}

/// The closest hit along a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit, in units of the ray's `dir`.
    pub t: f32,
    /// Barycentric coordinate of vertex 1: `p = (1 − u − v)·v0 + u·v1 + v·v2`.
    pub u: f32,
    /// Barycentric coordinate of vertex 2.
    pub v: f32,
    /// Embree's unnormalised geometric normal, `(v1 − v0) × (v2 − v0)` (length = twice the area).
    pub ng: Vec3,
    /// Mesh id, as returned by [`SceneBuilder::add_triangles`].
    pub geom_id: u32,
    /// Triangle index within the mesh.
    pub prim_id: u32,
}

/// A committed, immutable scene: closest-hit and occlusion queries, from any number of threads.
///
/// ```
/// fn shared<T: Send + Sync>() {}
/// shared::<radiant::embree::Accel>();
/// ```
pub struct Accel {
    // Field order is drop order: the scene before the device reference.
    scene: SceneHandle,
    _device: Device,
    geometries: u32,
}

// SAFETY: Embree documents ray queries on a committed scene as thread-safe ("performing ray
// queries in a scene is thread-safe", doc/src/intro.md; confirmed for many threads in embree
// #207). `Accel` offers queries only, through `&self`; the scene was committed before the `Accel`
// existed and cannot be modified afterwards (no `&mut` method exists); release happens in `Drop`,
// which has exclusive access. So sharing (Sync) and moving (Send) are sound.
unsafe impl Send for Accel {}
// SAFETY: see the `Send` impl above.
unsafe impl Sync for Accel {}

impl std::fmt::Debug for Accel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Accel")
            .field("geometries", &self.geometries)
            .finish_non_exhaustive()
    }
}

/// Whether Embree may be given `ray`: finite origin and direction, a non-zero direction and
/// `0 ≤ t_min ≤ t_max` (`t_max` may be +∞). Embree does not check (its invalid-ray filter is
/// compiled out in Debian's build) and would return garbage.
#[inline(always)]
pub fn is_traceable(ray: &Ray) -> bool {
    // Non-short-circuit `&` throughout (glam's `is_finite` and `!=` short-circuit): no branch
    // on the per-ray path, and over a packet's lanes the compiler turns it into vector code.
    let finite = |v: Vec3| v.x.is_finite() & v.y.is_finite() & v.z.is_finite();
    finite(ray.origin)
        & finite(ray.dir)
        & ((ray.dir.x != 0.0) | (ray.dir.y != 0.0) | (ray.dir.z != 0.0))
        & (ray.t_min >= 0.0)
        & (ray.t_min <= ray.t_max)
}

/// `is_traceable(ray)`, asserted in debug builds: callers above this module never hand over
/// an untraceable ray on purpose, and release builds answer it as a miss.
#[inline(always)]
fn checked_traceable(ray: &Ray) -> bool {
    let ok = is_traceable(ray);
    debug_assert!(ok, "untraceable ray handed to Embree: {ray:?}");
    ok
}

/// Embree's ray (`RTCRay`, the shim's layout-identical `rd_ray`) for `ray`: written once here
/// and handed to Embree by pointer. time 0, all-ones mask (a zero mask hits nothing), id and
/// flags 0.
#[inline(always)]
fn embree_ray(ray: &Ray) -> sys::rd_ray {
    sys::rd_ray {
        org_x: ray.origin.x,
        org_y: ray.origin.y,
        org_z: ray.origin.z,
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

/// The hit record before a closest-hit query: no geometry, no instance (Embree writes it only
/// on a hit).
const NO_HIT: sys::rd_hit = sys::rd_hit {
    ng_x: 0.0,
    ng_y: 0.0,
    ng_z: 0.0,
    u: 0.0,
    v: 0.0,
    prim_id: sys::RD_INVALID_ID,
    geom_id: sys::RD_INVALID_ID,
    inst_id: sys::RD_INVALID_ID,
    inst_prim_id: sys::RD_INVALID_ID,
};

impl Accel {
    /// Number of meshes in the scene.
    pub fn geometry_count(&self) -> u32 {
        self.geometries
    }

    /// The closest hit with `t ∈ [t_min, t_max]`, or None. An untraceable ray (see
    /// [`is_traceable`]) is a miss.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        if !checked_traceable(ray) {
            return None;
        }
        let mut rh = sys::rd_rayhit {
            ray: embree_ray(ray),
            hit: NO_HIT,
        };
        // SAFETY: the scene is committed and live for `&self`; `rh` is a valid stack value with
        // `RTCRayHit`'s layout and alignment (checked by the shim's _Static_asserts), every
        // input field set as the shim's header requires; Embree writes only inside it.
        let found = unsafe { sys::rd_intersect1(self.scene.0.as_ptr(), &mut rh) };
        found.then(|| Hit {
            t: rh.ray.tfar,
            u: rh.hit.u,
            v: rh.hit.v,
            ng: Vec3::new(rh.hit.ng_x, rh.hit.ng_y, rh.hit.ng_z),
            geom_id: rh.hit.geom_id,
            prim_id: rh.hit.prim_id,
        })
    }

    /// Whether anything lies on the segment `t ∈ [t_min, t_max]`. An untraceable ray is not
    /// occluded.
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        if !checked_traceable(ray) {
            return false;
        }
        let mut r = embree_ray(ray);
        // SAFETY: the scene is committed and live for `&self`; `r` is a valid stack value with
        // `RTCRay`'s layout and alignment, every field set; Embree writes only its `tfar`.
        unsafe { sys::rd_occluded1(self.scene.0.as_ptr(), &mut r) }
    }

    /// `hits[i] = self.intersect(&rays[i])` for all i, traced as packets of 8.
    ///
    /// # Panics
    /// If the slices differ in length (a caller bug, like `copy_from_slice`).
    #[inline]
    pub fn intersect_batch(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        assert_eq!(
            rays.len(),
            hits.len(),
            "intersect_batch: one hit slot per ray"
        );
        let mut packets = [const { MaybeUninit::<sys::rd_rayhit8>::uninit() }; PACKETS_PER_CALL];
        for (rays, hits) in rays.chunks(BATCH_CHUNK).zip(hits.chunks_mut(BATCH_CHUNK)) {
            // Only the packets this chunk uses are written (a fill of all 32 cost a 21 KB
            // memset per call, for batches of one or two packets).
            let mut count = 0;
            for (rays, p) in rays.chunks(8).zip(packets.iter_mut()) {
                p.write(sys::rd_rayhit8 {
                    ray: pack_rays(rays),
                    hit: NO_HITS8,
                });
                count += 1;
            }
            // SAFETY: the scene is committed and live; `packets` holds at least `count`
            // (≤ PACKETS_PER_CALL) 32-byte-aligned `RTCRayHit8`s, the first `count` written
            // just above with every input field set; Embree reads and writes only within
            // [0, count).
            unsafe {
                sys::rd_intersect8(
                    self.scene.0.as_ptr(),
                    packets.as_mut_ptr().cast::<sys::rd_rayhit8>(),
                    count,
                    false,
                )
            };
            for (hits, p) in hits.chunks_mut(8).zip(&packets[..count]) {
                // SAFETY: the first `count` packets were written above.
                let p = unsafe { p.assume_init_ref() };
                // A full packet has a fixed trip count: unrolled, no bounds checks.
                if let Some(full) = hits.first_chunk_mut::<8>() {
                    unpack_hits(p, full);
                } else {
                    unpack_hits(p, hits);
                }
            }
        }
    }

    /// `occluded[i] = self.occluded(&rays[i])` for all i, traced as packets of 8.
    ///
    /// # Panics
    /// If the slices differ in length.
    pub fn occluded_batch(&self, rays: &[Ray], occluded: &mut [bool]) {
        assert_eq!(
            rays.len(),
            occluded.len(),
            "occluded_batch: one flag per ray"
        );
        let mut packets = [const { MaybeUninit::<sys::rd_ray8>::uninit() }; PACKETS_PER_CALL];
        for (rays, occluded) in rays
            .chunks(BATCH_CHUNK)
            .zip(occluded.chunks_mut(BATCH_CHUNK))
        {
            // Only the packets this chunk uses are written: the 12 KB fill of all 32 packets was
            // libc's `memmove` in the profile (10 % of an instant-radiosity render), for shadow
            // batches of one or two packets.
            let mut count = 0;
            for (rays, p) in rays.chunks(8).zip(packets.iter_mut()) {
                p.write(pack_rays(rays));
                count += 1;
            }
            // SAFETY: the scene is committed and live; `packets` holds at least `count`
            // 32-byte-aligned `RTCRay8`s, the first `count` written just above with every field
            // set, which Embree reads and writes (tfar) only within [0, count).
            unsafe {
                sys::rd_occluded8(
                    self.scene.0.as_ptr(),
                    packets.as_mut_ptr().cast::<sys::rd_ray8>(),
                    count,
                    false,
                )
            };
            // Embree sets tfar = −∞ on occluded active lanes; an inactive lane keeps tfar = 0
            // and a traceable ray has tfar ≥ 0, so `tfar < 0` is exactly "occluded".
            for (occluded, p) in occluded.chunks_mut(8).zip(&packets[..count]) {
                // SAFETY: the first `count` packets were written above.
                let p = unsafe { p.assume_init_ref() };
                for (l, o) in occluded.iter_mut().enumerate() {
                    *o = p.tfar[l] < 0.0;
                }
            }
        }
    }
}

/// Sixteen rays in Embree's 16-wide layout, written lane by lane and traced as one packet
/// ([`Accel::intersect16`], [`Accel::occluded16`]): the path tracer's wavefront
/// (`integrator::path`), whose lanes are 16 independent paths, and the camera rays of 16
/// neighbouring pixels (the wavefront's, and two octets' in `render`). A new packet has every lane
/// inactive; a lane set to an untraceable ray stays inactive (a miss, not occluded).
#[derive(Clone)]
pub struct Packet16 {
    raw: sys::rd_rayhit16,
}

impl Default for Packet16 {
    fn default() -> Self {
        Packet16::new()
    }
}

impl Packet16 {
    /// Every lane inactive (`tnear > tfar`), with finite contents and no hit.
    #[inline(always)]
    pub fn new() -> Packet16 {
        Packet16 {
            raw: sys::rd_rayhit16 {
                ray: sys::rd_ray16 {
                    org_x: [0.0; 16],
                    org_y: [0.0; 16],
                    org_z: [0.0; 16],
                    tnear: [1.0; 16],
                    dir_x: [0.0; 16],
                    dir_y: [0.0; 16],
                    dir_z: [1.0; 16],
                    time: [0.0; 16],
                    tfar: [0.0; 16],
                    mask: [u32::MAX; 16],
                    id: [0; 16],
                    flags: [0; 16],
                },
                hit: sys::rd_hit16 {
                    ng_x: [0.0; 16],
                    ng_y: [0.0; 16],
                    ng_z: [0.0; 16],
                    u: [0.0; 16],
                    v: [0.0; 16],
                    prim_id: [sys::RD_INVALID_ID; 16],
                    geom_id: [sys::RD_INVALID_ID; 16],
                    inst_id: [sys::RD_INVALID_ID; 16],
                    inst_prim_id: [sys::RD_INVALID_ID; 16],
                },
            },
        }
    }

    /// Lanes `0 .. rays.len()` (at most 16) carry `rays`, the others are inactive, none has a
    /// hit yet; an untraceable ray leaves its lane inactive (tested for all lanes at once
    /// before the query, `deactivate_untraceable`), asserted in debug builds as for single rays.
    #[inline(always)]
    pub fn load(&mut self, rays: &[Ray]) {
        // The rays padded to 16 first, then each field written for all lanes in one loop
        // without a branch, which the compiler turns into a transposition (lane by lane, with
        // a branch on the ray count, the loads were 3.8 % of the path tracer's time in perf).
        let mut padded = [INACTIVE_LANE; 16];
        let n = rays.len().min(16);
        padded[..n].copy_from_slice(&rays[..n]);
        for ray in &padded[..n] {
            debug_assert!(
                is_traceable(ray),
                "untraceable ray handed to Embree: {ray:?}"
            );
        }
        let p = &mut self.raw;
        for (lane, r) in padded.iter().enumerate() {
            p.ray.org_x[lane] = r.origin.x;
            p.ray.org_y[lane] = r.origin.y;
            p.ray.org_z[lane] = r.origin.z;
            p.ray.tnear[lane] = r.t_min;
            p.ray.dir_x[lane] = r.dir.x;
            p.ray.dir_y[lane] = r.dir.y;
            p.ray.dir_z[lane] = r.dir.z;
            p.ray.tfar[lane] = r.t_max;
        }
        p.hit.geom_id = [sys::RD_INVALID_ID; 16];
        p.hit.inst_id = [sys::RD_INVALID_ID; 16];
    }

    /// Every lane that [`is_traceable`] refuses made inactive (`tnear > tfar`), in one loop
    /// over the lanes that the compiler vectorises (lane by lane as each ray was set, the test was 2 % of
    /// the path tracer's time in perf).
    #[inline(always)]
    fn deactivate_untraceable(&mut self) {
        let r = &mut self.raw.ray;
        for l in 0..16 {
            let ray = Ray {
                origin: Vec3::new(r.org_x[l], r.org_y[l], r.org_z[l]),
                dir: Vec3::new(r.dir_x[l], r.dir_y[l], r.dir_z[l]),
                t_min: r.tnear[l],
                t_max: r.tfar[l],
            };
            let traceable = is_traceable(&ray);
            r.tnear[l] = if traceable { r.tnear[l] } else { 1.0 };
            r.tfar[l] = if traceable { r.tfar[l] } else { 0.0 };
        }
    }

    /// The closest hit of lane `lane` after [`Accel::intersect16`] (None: a miss or inactive).
    #[inline(always)]
    pub fn hit(&self, lane: usize) -> Option<Hit> {
        let p = &self.raw;
        (p.hit.geom_id[lane] != sys::RD_INVALID_ID).then(|| Hit {
            t: p.ray.tfar[lane],
            u: p.hit.u[lane],
            v: p.hit.v[lane],
            ng: Vec3::new(p.hit.ng_x[lane], p.hit.ng_y[lane], p.hit.ng_z[lane]),
            geom_id: p.hit.geom_id[lane],
            prim_id: p.hit.prim_id[lane],
        })
    }

    /// Whether lane `lane`'s segment was blocked, after [`Accel::occluded16`] (Embree sets an
    /// occluded lane's tfar to −∞; an inactive lane keeps tfar = 0, a traceable ray tfar ≥ 0).
    #[inline(always)]
    pub fn occluded(&self, lane: usize) -> bool {
        self.raw.ray.tfar[lane] < 0.0
    }
}

impl Accel {
    /// The closest hits of `packet`'s active lanes (`rtcIntersect16` with Embree's `coherence`
    /// hint).
    #[inline(always)]
    pub fn intersect16(&self, packet: &mut Packet16, coherence: Coherence) {
        packet.deactivate_untraceable();
        // SAFETY: the scene is committed and live for `&self`; `packet.raw` is a 64-byte-aligned
        // `RTCRayHit16` (layout checked by the shim's _Static_asserts) whose every input field
        // is set (`Packet16::new` and `load`); Embree writes only inside it.
        unsafe { sys::rd_intersect16(self.scene.0.as_ptr(), &mut packet.raw, coherence.coherent()) }
    }

    /// Occlusion of `packet`'s active lanes (`rtcOccluded16`, incoherent); the hit fields are
    /// not used.
    #[inline(always)]
    pub fn occluded16(&self, packet: &mut Packet16) {
        packet.deactivate_untraceable();
        // SAFETY: as in `intersect16`; `rd_rayhit16` begins with its `rd_ray16`, the
        // `RTCRay16` that Embree reads and whose tfar it writes.
        unsafe { sys::rd_occluded16(self.scene.0.as_ptr(), &mut packet.raw.ray) }
    }
}

/// The closest hits of packet `p`'s first `hits.len()` (≤ 8) lanes. Every lane's fields are
/// read (all are initialised) and `then_some` picks the variant, so the compiler can select
/// instead of branching: incoherent rays hit and miss unpredictably.
#[inline(always)]
fn unpack_hits(p: &sys::rd_rayhit8, hits: &mut [Option<Hit>]) {
    for (l, h) in hits.iter_mut().enumerate().take(8) {
        let hit = Hit {
            t: p.ray.tfar[l],
            u: p.hit.u[l],
            v: p.hit.v[l],
            ng: Vec3::new(p.hit.ng_x[l], p.hit.ng_y[l], p.hit.ng_z[l]),
            geom_id: p.hit.geom_id[l],
            prim_id: p.hit.prim_id[l],
        };
        *h = (hit.geom_id != sys::RD_INVALID_ID).then_some(hit);
    }
}

/// Shadow segments written straight into Embree's 8-wide packets, in the order they are pushed,
/// for one [`Accel::occlude_segments`] call: the gather's rays go from its contribution table
/// into the packets with no `Ray` array and no transposition in between (`occluded_batch`
/// with its packing alone was 5.4 % of an instant-radiosity render's time in the profile,
/// docs/performance.md "Fifth round"). The packets are kept between uses.
#[derive(Default)]
pub struct SegmentPackets {
    packets: Vec<sys::rd_ray8>,
    len: usize,
}

impl std::fmt::Debug for SegmentPackets {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SegmentPackets")
            .field("len", &self.len)
            .finish_non_exhaustive()
    }
}

impl SegmentPackets {
    /// No segments (the packets stay allocated).
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Segments pushed since the last [`SegmentPackets::clear`].
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no segment has been pushed.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends [`Ray::segment`]`(origin, end)`; an untraceable one (asserted in debug builds) is
    /// an inactive lane, answered as not occluded, as [`Accel::occluded_batch`] answers it. The
    /// lane is only stored here; `SegmentPackets::seal` tests every lane of a packet at once
    /// (the test per push, with its branch, was 77 M of the packing's 127 M instructions in
    /// docs/performance.md's "Seventh round").
    #[inline(always)]
    pub fn push(&mut self, origin: Vec3, end: Vec3) {
        let (p, l) = (self.len / 8, self.len % 8);
        if p == self.packets.len() {
            // A new packet gets its fixed fields (time, mask, id, flags) here, once; a reused
            // one has them from before (Embree writes only tfar), and `seal` rewrites the lanes
            // that this use leaves unwritten.
            self.packets.push(pack_rays(&[]));
        }
        self.len += 1;
        let ray = Ray::segment(origin, end);
        let packet = &mut self.packets[p];
        packet.org_x[l] = ray.origin.x;
        packet.org_y[l] = ray.origin.y;
        packet.org_z[l] = ray.origin.z;
        packet.tnear[l] = ray.t_min;
        packet.dir_x[l] = ray.dir.x;
        packet.dir_y[l] = ray.dir.y;
        packet.dir_z[l] = ray.dir.z;
        packet.tfar[l] = ray.t_max;
    }

    /// Makes every lane that is not a pushed, traceable segment inactive (with the finite
    /// contents of an unused lane), lane-parallel over each packet: the untraceable segments and
    /// the last packet's lanes past [`SegmentPackets::len`]. Before the query only.
    #[inline(always)]
    fn seal(&mut self) {
        let count = self.len.div_ceil(8);
        for (p, packet) in self.packets[..count].iter_mut().enumerate() {
            let pushed = (self.len - 8 * p).min(8);
            // `is_traceable` for each lane, as an all-ones or all-zeros word: integer masks
            // and plain loops, so the compiler runs the 8 lanes as one vector.
            let keep: [u32; 8] = std::array::from_fn(|l| {
                let lane = Ray {
                    origin: Vec3::new(packet.org_x[l], packet.org_y[l], packet.org_z[l]),
                    dir: Vec3::new(packet.dir_x[l], packet.dir_y[l], packet.dir_z[l]),
                    t_min: packet.tnear[l],
                    t_max: packet.tfar[l],
                };
                ((l < pushed) & is_traceable(&lane)) as u32
            })
            .map(u32::wrapping_neg);
            debug_assert!(
                keep[..pushed].iter().all(|&k| k != 0),
                "untraceable segment handed to Embree: packet {p}, lanes {keep:x?}"
            );
            if keep.iter().fold(u32::MAX, |all, &k| all & k) == u32::MAX {
                continue; // every lane a traceable segment: the common case
            }
            let select = |field: &mut [f32; 8], unused: f32| {
                for l in 0..8 {
                    field[l] = f32::from_bits(
                        (field[l].to_bits() & keep[l]) | (unused.to_bits() & !keep[l]),
                    );
                }
            };
            select(&mut packet.org_x, INACTIVE_LANE.origin.x);
            select(&mut packet.org_y, INACTIVE_LANE.origin.y);
            select(&mut packet.org_z, INACTIVE_LANE.origin.z);
            select(&mut packet.dir_x, INACTIVE_LANE.dir.x);
            select(&mut packet.dir_y, INACTIVE_LANE.dir.y);
            select(&mut packet.dir_z, INACTIVE_LANE.dir.z);
            select(&mut packet.tnear, INACTIVE_LANE.t_min);
            select(&mut packet.tfar, INACTIVE_LANE.t_max);
        }
    }

    /// After [`Accel::occlude_segments`]: whether segment `i` is blocked.
    #[inline(always)]
    pub fn occluded(&self, i: usize) -> bool {
        // Embree sets tfar = −∞ on occluded active lanes; inactive lanes keep tfar = 0.
        self.packets[i / 8].tfar[i % 8] < 0.0
    }

    /// Segment `i` as a ray, `None` for an untraceable one; before the query only (an occluded
    /// lane's tfar is −∞ after it).
    pub fn ray(&self, i: usize) -> Option<Ray> {
        let (p, l) = (&self.packets[i / 8], i % 8);
        let ray = Ray {
            origin: Vec3::new(p.org_x[l], p.org_y[l], p.org_z[l]),
            dir: Vec3::new(p.dir_x[l], p.dir_y[l], p.dir_z[l]),
            t_min: p.tnear[l],
            t_max: p.tfar[l],
        };
        (i < self.len && is_traceable(&ray)).then_some(ray)
    }

    /// Marks segment `i` blocked (for occlusion decided outside Embree: cutouts).
    pub fn set_occluded(&mut self, i: usize) {
        self.packets[i / 8].tfar[i % 8] = f32::NEG_INFINITY;
    }
}

impl Accel {
    /// Answers every segment of `segments` (read back by [`SegmentPackets::occluded`]), one
    /// `rtcOccluded8` per packet, all packets in one call into the shim. Inlined, so that the
    /// lane tests before it run in the caller's AVX2 code where it has that.
    #[inline(always)]
    pub fn occlude_segments(&self, segments: &mut SegmentPackets) {
        let count = segments.len.div_ceil(8);
        if count == 0 {
            return;
        }
        segments.seal();
        // SAFETY: the scene is committed and live; `segments.packets` holds at least `count`
        // 32-byte-aligned `RTCRay8`s (a Vec of the aligned type), every field initialised (when
        // the packet was first created) and every lane traceable or inactive (`seal`); Embree
        // reads them and writes only their tfar.
        unsafe {
            sys::rd_occluded8(
                self.scene.0.as_ptr(),
                segments.packets.as_mut_ptr(),
                count,
                false,
            )
        };
    }
}

/// Rays per call into the shim's packet functions: enough to amortise the call and the MXCSR
/// switch, few enough for the packets to stay on the stack (32 × 672 B for closest hits).
const PACKETS_PER_CALL: usize = 32;
const BATCH_CHUNK: usize = 8 * PACKETS_PER_CALL;

/// The hit half of a closest-hit packet before the query: no geometry, no instance, finite
/// outputs (Embree writes them only on hits, and every lane is read back).
const NO_HITS8: sys::rd_hit8 = sys::rd_hit8 {
    ng_x: [0.0; 8],
    ng_y: [0.0; 8],
    ng_z: [0.0; 8],
    u: [0.0; 8],
    v: [0.0; 8],
    prim_id: [sys::RD_INVALID_ID; 8],
    geom_id: [sys::RD_INVALID_ID; 8],
    inst_id: [sys::RD_INVALID_ID; 8],
    inst_prim_id: [sys::RD_INVALID_ID; 8],
};

/// The ray an unused lane carries: inactive (`tnear > tfar`), finite.
const INACTIVE_LANE: Ray = Ray {
    origin: Vec3::ZERO,
    dir: Vec3::Z,
    t_min: 1.0,
    t_max: 0.0,
};

/// The packet of up to 8 rays; lanes past `rays.len()` and untraceable rays become inactive
/// lanes with finite contents. Built as one value from the selected lanes (a select per lane,
/// no branch: [`is_traceable`] is branch-free) and inlined, so it is written straight into the
/// caller's packet slot: an out-of-line version copied a 384-byte constant and its result through
/// `memcpy` (the profile in docs/performance.md). Every field is written, the fixed ones (time,
/// mask, id, flags) as in [`embree_ray`], so the packet does not depend on what a buffer held.
#[inline(always)]
fn pack_rays(rays: &[Ray]) -> sys::rd_ray8 {
    let lane: [&Ray; 8] = std::array::from_fn(|l| match rays.get(l) {
        // An untraceable ray is a caller bug, asserted in debug builds, and an inactive lane here.
        Some(r) if checked_traceable(r) => r,
        _ => &INACTIVE_LANE,
    });
    sys::rd_ray8 {
        org_x: lane.map(|r| r.origin.x),
        org_y: lane.map(|r| r.origin.y),
        org_z: lane.map(|r| r.origin.z),
        tnear: lane.map(|r| r.t_min),
        dir_x: lane.map(|r| r.dir.x),
        dir_y: lane.map(|r| r.dir.y),
        dir_z: lane.map(|r| r.dir.z),
        time: [0.0; 8],
        tfar: lane.map(|r| r.t_max),
        mask: [u32::MAX; 8],
        id: [0; 8],
        flags: [0; 8],
    }
}
