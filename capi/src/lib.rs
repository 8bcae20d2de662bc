//! The C API of radiant: a thin layer over the library, in the manner of OIDN's (opaque handles,
//! plain structs, a status on every call, messages in a caller-provided buffer).
//!
//! `include/radiant.h` is generated from this file by cbindgen (`cbindgen.toml` holds its preamble:
//! ownership, threads, errors); the test `header_is_current` of `header/` (the crate
//! `radiant-capi-header`) fails when the two differ, and
//! `RADIANT_BLESS=1 cargo test -p radiant-capi-header` rewrites it.
//!
//! Rules every function here follows:
//! - **No Rust type crosses the boundary.** Handles are opaque (`RadiantScene`), everything else is
//!   a `#[repr(C)]` struct of numbers and pointers, or a number. Enumerations are `uint32_t` with
//!   `#define`d values, because a C caller can put any integer into a C enum, and a Rust enum
//!   holding an undefined value would be undefined behaviour; unknown values are errors.
//! - **No call aborts the host.** Every body runs under [`std::panic::catch_unwind`]; a panic (a
//!   radiant bug) comes back as [`RADIANT_ERROR_INTERNAL`] with its message. Null pointers and
//!   wrong states are [`RADIANT_ERROR_ARGUMENT`], never a crash.
//! - **Errors are text for people and a status for programs.** The status maps the library's
//!   [`radiant::Error`] variants; the message is the library's own, which names the file and line
//!   or the array and index. The buffer is always NUL-terminated, cut at a UTF-8 character
//!   boundary when too small, and set to the empty string on success.
#![allow(unsafe_code)]
#![warn(missing_docs)]

use radiant::camera::CameraDesc;
use radiant::integrator::IntegratorKind;
use radiant::light::{PointLightDesc, SpotLightDesc};
use radiant::material::MaterialParams;
use radiant::render::{render, Progress, RenderObserver, RenderSettings};
use radiant::sampling::SamplerKind;
use radiant::scene::{MeshArrays, Scene, SceneArrays};
use std::ffi::{c_char, c_int, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Duration;

// ---------------------------------------------------------------------------------------------
// Status codes
// ---------------------------------------------------------------------------------------------

/// Success.
pub const RADIANT_OK: c_int = 0;
/// A null pointer, an unknown enumeration value, or a call in the wrong state (adding to a
/// committed scene, rendering one that is not).
pub const RADIANT_ERROR_ARGUMENT: c_int = -1;
/// A file could not be read (or an image written).
pub const RADIANT_ERROR_IO: c_int = -2;
/// A scene file was read but its content is wrong (the message names file and line).
pub const RADIANT_ERROR_PARSE: c_int = -3;
/// The scene as a whole cannot be built (a bad array, index or material, no emitter, no camera).
pub const RADIANT_ERROR_SCENE: c_int = -4;
/// A render setting is out of range (resolution, passes, seconds, threads, memory).
pub const RADIANT_ERROR_SETTINGS: c_int = -5;
/// Embree reported an error.
pub const RADIANT_ERROR_EMBREE: c_int = -6;
/// A bug in radiant (a panic, caught at the boundary): please report the message.
pub const RADIANT_ERROR_INTERNAL: c_int = -7;

// ---------------------------------------------------------------------------------------------
// Enumerations
// ---------------------------------------------------------------------------------------------

/// Estimator: one of the `RADIANT_IR*` / `RADIANT_PATH` values.
pub type RadiantIntegrator = u32;
/// Instant radiosity, G bounded by b plus residual rays for the rest: unbiased (the default).
pub const RADIANT_IR: RadiantIntegrator = 0;
/// Instant radiosity, G bounded only (biased: the clamped-away energy is missing).
pub const RADIANT_IR_CLAMPED: RadiantIntegrator = 1;
/// Instant radiosity with the raw geometric term (unbiased, heavy-tailed).
pub const RADIANT_IR_UNBOUNDED: RadiantIntegrator = 2;
/// The reference path tracer (NEE + MIS).
pub const RADIANT_PATH: RadiantIntegrator = 3;

/// Point sets feeding every random decision: one of the `RADIANT_SAMPLER_*` values.
pub type RadiantSampler = u32;
/// Owen-scrambled Sobol' (the default).
pub const RADIANT_SAMPLER_SOBOL: RadiantSampler = 0;
/// Scrambled Halton.
pub const RADIANT_SAMPLER_HALTON: RadiantSampler = 1;
/// Shifted rank-1 lattice.
pub const RADIANT_SAMPLER_LATTICE: RadiantSampler = 2;
/// Jittered strata.
pub const RADIANT_SAMPLER_JITTERED: RadiantSampler = 3;
/// Pseudo-random (PCG32).
pub const RADIANT_SAMPLER_RANDOM: RadiantSampler = 4;

/// Scattering model of a material: one of the `RADIANT_MATERIAL_*` values.
pub type RadiantMaterialKind = u32;
/// Lambertian `kd`, plus a normalised Phong lobe `ks`, `ns` when `ks` > 0 (MTL `illum 2`).
pub const RADIANT_MATERIAL_STANDARD: RadiantMaterialKind = 0;
/// Perfect mirror tinted by `ks` (MTL `illum 3`).
pub const RADIANT_MATERIAL_MIRROR: RadiantMaterialKind = 1;
/// Smooth dielectric of index `ni` (MTL `illum 7`).
pub const RADIANT_MATERIAL_DIELECTRIC: RadiantMaterialKind = 2;

// ---------------------------------------------------------------------------------------------
// Structs
// ---------------------------------------------------------------------------------------------

/// A scene: being built (after `radiant_scene_new`) or ready to render (after
/// `radiant_scene_commit` or `radiant_scene_open`). Opaque; free with `radiant_scene_free`.
pub struct RadiantScene {
    state: SceneState,
}

enum SceneState {
    Building(Box<SceneArrays>),
    Ready(Scene),
}

/// One triangle mesh as caller arrays; radiant copies them, so they may be freed after the call.
#[repr(C)]
pub struct RadiantMesh {
    /// `3 * vertex_count` floats: x y z per vertex.
    pub positions: *const f32,
    /// Vertices in `positions` (and in `normals`, `uvs` when given).
    pub vertex_count: usize,
    /// `3 * triangle_count` vertex indices, counter-clockwise seen from the side emitters emit to.
    pub indices: *const u32,
    /// Triangles in `indices`.
    pub triangle_count: usize,
    /// NULL, or `3 * vertex_count` floats: shading normal per vertex (normalised by radiant).
    /// Either every mesh of a scene has normals or none has.
    pub normals: *const f32,
    /// NULL, or `2 * vertex_count` floats: u v per vertex (checked; unused until radiant has
    /// textures).
    pub uvs: *const f32,
    /// `triangle_count` material ids, as `radiant_scene_add_material` returned them.
    pub material_ids: *const u32,
}

/// A material; start from `radiant_material_default`.
#[repr(C)]
pub struct RadiantMaterial {
    /// NULL, or a NUL-terminated name for messages.
    pub name: *const c_char,
    /// One of the `RADIANT_MATERIAL_*` values.
    pub kind: RadiantMaterialKind,
    /// Diffuse albedo (each channel in [0, 1]; kd + ks ≤ 1).
    pub kd: [f32; 3],
    /// Specular albedo: the Phong lobe, or the mirror's tint.
    pub ks: [f32; 3],
    /// Phong exponent (≥ 0).
    pub ns: f32,
    /// Emitted radiance (≥ 0): the triangles using it are area lights, emitting on the side of
    /// their geometric normal.
    pub ke: [f32; 3],
    /// Index of refraction of a dielectric.
    pub ni: f32,
}

/// An isotropic point light.
#[repr(C)]
pub struct RadiantPointLight {
    /// Position.
    pub position: [f32; 3],
    /// Radiant intensity, W/sr per channel (≥ 0).
    pub intensity: [f32; 3],
}

/// A spot light with a smooth falloff between `falloff_start_degrees` and `cone_angle_degrees`.
#[repr(C)]
pub struct RadiantSpotLight {
    /// Position.
    pub position: [f32; 3],
    /// Point the spot is aimed at (≠ position).
    pub target: [f32; 3],
    /// Radiant intensity on the axis, W/sr per channel (≥ 0).
    pub intensity: [f32; 3],
    /// Half-angle of the cone, degrees, in (0, 180].
    pub cone_angle_degrees: f32,
    /// Half-angle where the falloff starts, degrees, in [0, cone_angle_degrees].
    pub falloff_start_degrees: f32,
}

/// A pinhole camera.
#[repr(C)]
pub struct RadiantCamera {
    /// Eye position.
    pub eye: [f32; 3],
    /// Point looked at.
    pub target: [f32; 3],
    /// Up direction (not parallel to target − eye).
    pub up: [f32; 3],
    /// Vertical field of view, degrees, in (0, 180).
    pub fov_y_degrees: f32,
}

/// How to render; start from `radiant_settings_default`, which every program should call so that
/// fields added in later versions get their defaults.
#[repr(C)]
pub struct RadiantSettings {
    /// One of `RADIANT_IR` (default), `RADIANT_IR_CLAMPED`, `RADIANT_IR_UNBOUNDED`, `RADIANT_PATH`.
    pub integrator: RadiantIntegrator,
    /// One of the `RADIANT_SAMPLER_*` values (default `RADIANT_SAMPLER_SOBOL`).
    pub sampler: RadiantSampler,
    /// Passes to render (a pass is one sample per pixel for `RADIANT_PATH`, one VPL set for the
    /// instant-radiosity integrators). 0: until `seconds`, or the scene's default (64) when both
    /// are 0.
    pub passes: u32,
    /// Wall-clock budget in seconds, 0 for none: no pass starts that would overrun it.
    pub seconds: f64,
    /// Film width in pixels; `width` and `height` both 0 (the default): the scene's resolution
    /// (`radiant_scene_resolution`).
    pub width: u32,
    /// Film height in pixels (see `width`).
    pub height: u32,
    /// Worker threads; 0 (the default): one per core. The image does not depend on it.
    pub threads: u32,
    /// Seed of the sample scrambling (default 0).
    pub seed: u64,
}

/// Called on the thread that called `radiant_render`, after every batch of passes (about four
/// times a second): passes done so far, and seconds spent. Return non-zero to cancel; the passes
/// done are kept. It must not throw or longjmp.
pub type RadiantProgressFn =
    Option<unsafe extern "C" fn(passes_done: u32, seconds: f64, user: *mut c_void) -> c_int>;

// ---------------------------------------------------------------------------------------------
// The boundary
// ---------------------------------------------------------------------------------------------

/// Why a call failed: a status and a message.
struct Failure {
    status: c_int,
    message: String,
}

impl Failure {
    fn argument(message: impl Into<String>) -> Failure {
        Failure {
            status: RADIANT_ERROR_ARGUMENT,
            message: message.into(),
        }
    }
}

impl From<radiant::Error> for Failure {
    fn from(e: radiant::Error) -> Failure {
        use radiant::Error as E;
        let status = match &e {
            E::Io { .. } | E::Image { .. } => RADIANT_ERROR_IO,
            E::Parse { .. } => RADIANT_ERROR_PARSE,
            E::Scene(_) => RADIANT_ERROR_SCENE,
            E::Settings(_) => RADIANT_ERROR_SETTINGS,
            E::Embree(_) => RADIANT_ERROR_EMBREE,
        };
        Failure {
            status,
            message: e.to_string(),
        }
    }
}

/// Copies `message` into the caller's buffer, NUL-terminated, cut at a character boundary.
///
/// # Safety
/// `err` is null or points to `len` writable bytes.
unsafe fn write_message(err: *mut c_char, len: usize, message: &str) {
    if err.is_null() || len == 0 {
        return;
    }
    let mut n = message.len().min(len - 1);
    while !message.is_char_boundary(n) {
        n -= 1;
    }
    // SAFETY: n < len bytes are written, then the terminator at index n < len.
    std::ptr::copy_nonoverlapping(message.as_ptr().cast::<c_char>(), err, n);
    *err.add(n) = 0;
}

/// Runs `body` at the boundary: a panic becomes [`RADIANT_ERROR_INTERNAL`], a failure its status;
/// the message (or "") goes to the buffer. `failed` is what the function returns on failure.
///
/// # Safety
/// `err` is null or points to `len` writable bytes.
unsafe fn boundary<T>(
    err: *mut c_char,
    len: usize,
    failed: impl FnOnce(c_int) -> T,
    body: impl FnOnce() -> Result<T, Failure>,
) -> T {
    let outcome = catch_unwind(AssertUnwindSafe(body)).unwrap_or_else(|panic| {
        let what = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".to_string());
        Err(Failure {
            status: RADIANT_ERROR_INTERNAL,
            message: format!("internal error (a bug in radiant, please report it): {what}"),
        })
    });
    match outcome {
        Ok(v) => {
            write_message(err, len, "");
            v
        }
        Err(f) => {
            write_message(err, len, &f.message);
            failed(f.status)
        }
    }
}

/// The NUL-terminated UTF-8 string at `s`, named `what` in errors.
///
/// # Safety
/// `s` is null or a NUL-terminated string.
unsafe fn string<'a>(s: *const c_char, what: &str) -> Result<&'a str, Failure> {
    if s.is_null() {
        return Err(Failure::argument(format!("{what} is NULL")));
    }
    CStr::from_ptr(s)
        .to_str()
        .map_err(|e| Failure::argument(format!("{what} is not UTF-8: {e}")))
}

/// `*p`, or an argument error naming `what`.
///
/// # Safety
/// `p` is null or valid for reads.
unsafe fn reference<'a, T>(p: *const T, what: &str) -> Result<&'a T, Failure> {
    p.as_ref()
        .ok_or_else(|| Failure::argument(format!("{what} is NULL")))
}

/// `count * width` elements at `p` (an empty slice for count 0), or an error naming `what`.
///
/// # Safety
/// `p` is null or valid for `count * width` reads.
unsafe fn array<'a, T>(
    p: *const T,
    count: usize,
    width: usize,
    what: &str,
) -> Result<&'a [T], Failure> {
    let n = count
        .checked_mul(width)
        .filter(|n| {
            n.checked_mul(size_of::<T>())
                .is_some_and(|b| b <= isize::MAX as usize)
        })
        .ok_or_else(|| Failure::argument(format!("{what}: {count} elements is too many")))?;
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(Failure::argument(format!("{what} is NULL")));
    }
    Ok(std::slice::from_raw_parts(p, n))
}

/// The scene behind a handle, still being built.
///
/// # Safety
/// `scene` is null or a handle from this library, not yet freed.
unsafe fn building<'a>(scene: *mut RadiantScene) -> Result<&'a mut SceneArrays, Failure> {
    match scene.as_mut().map(|s| &mut s.state) {
        None => Err(Failure::argument("scene is NULL")),
        Some(SceneState::Building(b)) => Ok(b),
        Some(SceneState::Ready(_)) => Err(Failure::argument(
            "the scene is committed (or was opened from a file); it can no longer be changed",
        )),
    }
}

fn vec3(v: [f32; 3]) -> glam::Vec3 {
    glam::Vec3::from_array(v)
}

// ---------------------------------------------------------------------------------------------
// Functions
// ---------------------------------------------------------------------------------------------

/// radiant's version, e.g. "0.1.0" (a static string; do not free).
#[no_mangle]
pub extern "C" fn radiant_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}

/// Opens a scene file (`scene.toml`), a folder holding one, or an embedded scene by name
/// ("cornell-box"), ready to render. Returns NULL on failure, with the message in `err`.
///
/// # Safety
/// `path_or_embedded_name` is a NUL-terminated UTF-8 string; `err` is NULL or `err_len` bytes.
#[no_mangle]
pub unsafe extern "C" fn radiant_scene_open(
    path_or_embedded_name: *const c_char,
    err: *mut c_char,
    err_len: usize,
) -> *mut RadiantScene {
    boundary(
        err,
        err_len,
        |_| std::ptr::null_mut(),
        || {
            let name = string(path_or_embedded_name, "path_or_embedded_name")?;
            let scene = Scene::open(name)?;
            Ok(Box::into_raw(Box::new(RadiantScene {
                state: SceneState::Ready(scene),
            })))
        },
    )
}

/// A new, empty scene to fill with meshes, materials, lights and a camera, then commit.
/// `name` may be NULL. Returns NULL on failure.
///
/// # Safety
/// `name` is NULL or a NUL-terminated string; `err` is NULL or `err_len` bytes.
#[no_mangle]
pub unsafe extern "C" fn radiant_scene_new(
    name: *const c_char,
    err: *mut c_char,
    err_len: usize,
) -> *mut RadiantScene {
    boundary(
        err,
        err_len,
        |_| std::ptr::null_mut(),
        || {
            let name = if name.is_null() {
                ""
            } else {
                string(name, "name")?
            };
            Ok(Box::into_raw(Box::new(RadiantScene {
                state: SceneState::Building(Box::new(SceneArrays::new(name))),
            })))
        },
    )
}

/// Fills `m` with the defaults: a standard grey diffuse material (kd 0.8, ni 1.5, no name).
///
/// # Safety
/// `m` is NULL (nothing happens) or points to a `RadiantMaterial`.
#[no_mangle]
pub unsafe extern "C" fn radiant_material_default(m: *mut RadiantMaterial) {
    let Some(m) = m.as_mut() else { return };
    let d = MaterialParams::default();
    *m = RadiantMaterial {
        name: std::ptr::null(),
        kind: RADIANT_MATERIAL_STANDARD,
        kd: d.kd.to_array(),
        ks: d.ks.to_array(),
        ns: d.ns,
        ke: d.ke.to_array(),
        ni: d.ni,
    };
}

/// Adds a material to a scene being built; its id (0, 1, …) goes to `*id_out` (may be NULL).
///
/// # Safety
/// `scene` is a handle from `radiant_scene_new`; `material` points to a `RadiantMaterial` whose
/// `name` is NULL or NUL-terminated; `id_out` is NULL or writable; `err` is NULL or `err_len` bytes.
#[no_mangle]
pub unsafe extern "C" fn radiant_scene_add_material(
    scene: *mut RadiantScene,
    material: *const RadiantMaterial,
    id_out: *mut u32,
    err: *mut c_char,
    err_len: usize,
) -> c_int {
    boundary(
        err,
        err_len,
        |s| s,
        || {
            let b = building(scene)?;
            let m = reference(material, "material")?;
            let name = if m.name.is_null() {
                String::new()
            } else {
                string(m.name, "material name")?.to_string()
            };
            let illum = match m.kind {
                RADIANT_MATERIAL_STANDARD => 2,
                RADIANT_MATERIAL_MIRROR => 3,
                RADIANT_MATERIAL_DIELECTRIC => 7,
                k => {
                    return Err(Failure::argument(format!(
                    "material kind {k}: expected RADIANT_MATERIAL_STANDARD, _MIRROR or _DIELECTRIC"
                )))
                }
            };
            let id = b.add_material(MaterialParams {
                name,
                kd: vec3(m.kd),
                ks: vec3(m.ks),
                ns: m.ns,
                ke: vec3(m.ke),
                ni: m.ni,
                illum,
                // No texture maps through this interface (yet): plain values.
                ..Default::default()
            })?;
            if let Some(out) = id_out.as_mut() {
                *out = id;
            }
            Ok(RADIANT_OK)
        },
    )
}

/// Adds a triangle mesh (copied) to a scene being built. Errors name the mesh (0, 1, … in the
/// order added), the array and the index that is wrong; a failed call adds nothing. Material ids
/// are checked by `radiant_scene_commit`, so materials may be added later.
///
/// # Safety
/// `scene` is a handle from `radiant_scene_new`; `mesh` points to a `RadiantMesh` whose arrays
/// hold the counts it states; `err` is NULL or `err_len` bytes.
#[no_mangle]
pub unsafe extern "C" fn radiant_scene_add_mesh(
    scene: *mut RadiantScene,
    mesh: *const RadiantMesh,
    err: *mut c_char,
    err_len: usize,
) -> c_int {
    boundary(
        err,
        err_len,
        |s| s,
        || {
            let b = building(scene)?;
            let m = reference(mesh, "mesh")?;
            let (v, t) = (m.vertex_count, m.triangle_count);
            let optional = |p: *const f32, width, what| -> Result<Option<&[f32]>, Failure> {
                if p.is_null() {
                    Ok(None)
                } else {
                    array(p, v, width, what).map(Some)
                }
            };
            b.add_mesh(&MeshArrays {
                positions: array(m.positions, v, 3, "mesh positions")?,
                indices: array(m.indices, t, 3, "mesh indices")?,
                normals: optional(m.normals, 3, "mesh normals")?,
                uvs: optional(m.uvs, 2, "mesh uvs")?,
                material_ids: array(m.material_ids, t, 1, "mesh material_ids")?,
            })?;
            Ok(RADIANT_OK)
        },
    )
}

/// Adds a point light to a scene being built.
///
/// # Safety
/// `scene` is a handle from `radiant_scene_new`; `light` points to a `RadiantPointLight`; `err` is
/// NULL or `err_len` bytes.
#[no_mangle]
pub unsafe extern "C" fn radiant_scene_add_point_light(
    scene: *mut RadiantScene,
    light: *const RadiantPointLight,
    err: *mut c_char,
    err_len: usize,
) -> c_int {
    boundary(
        err,
        err_len,
        |s| s,
        || {
            let b = building(scene)?;
            let l = reference(light, "light")?;
            b.add_point_light(PointLightDesc {
                position: vec3(l.position),
                intensity: vec3(l.intensity),
            })?;
            Ok(RADIANT_OK)
        },
    )
}

/// Adds a spot light to a scene being built.
///
/// # Safety
/// `scene` is a handle from `radiant_scene_new`; `light` points to a `RadiantSpotLight`; `err` is
/// NULL or `err_len` bytes.
#[no_mangle]
pub unsafe extern "C" fn radiant_scene_add_spot_light(
    scene: *mut RadiantScene,
    light: *const RadiantSpotLight,
    err: *mut c_char,
    err_len: usize,
) -> c_int {
    boundary(
        err,
        err_len,
        |s| s,
        || {
            let b = building(scene)?;
            let l = reference(light, "light")?;
            b.add_spot_light(SpotLightDesc {
                position: vec3(l.position),
                target: vec3(l.target),
                intensity: vec3(l.intensity),
                cone_angle_degrees: l.cone_angle_degrees,
                falloff_start_degrees: l.falloff_start_degrees,
            })?;
            Ok(RADIANT_OK)
        },
    )
}

/// Places the camera of a scene being built (required before commit).
///
/// # Safety
/// `scene` is a handle from `radiant_scene_new`; `camera` points to a `RadiantCamera`; `err` is
/// NULL or `err_len` bytes.
#[no_mangle]
pub unsafe extern "C" fn radiant_scene_set_camera(
    scene: *mut RadiantScene,
    camera: *const RadiantCamera,
    err: *mut c_char,
    err_len: usize,
) -> c_int {
    boundary(
        err,
        err_len,
        |s| s,
        || {
            let b = building(scene)?;
            let c = reference(camera, "camera")?;
            b.set_camera(CameraDesc {
                eye: vec3(c.eye),
                target: vec3(c.target),
                up: vec3(c.up),
                fov_y_degrees: c.fov_y_degrees,
            })?;
            Ok(RADIANT_OK)
        },
    )
}

/// Sets the film size a scene being built asks for (default 256 × 256); the settings of a
/// render may override it.
///
/// # Safety
/// `scene` is a handle from `radiant_scene_new`; `err` is NULL or `err_len` bytes.
#[no_mangle]
pub unsafe extern "C" fn radiant_scene_set_resolution(
    scene: *mut RadiantScene,
    width: u32,
    height: u32,
    err: *mut c_char,
    err_len: usize,
) -> c_int {
    boundary(
        err,
        err_len,
        |s| s,
        || {
            building(scene)?.set_resolution(width, height)?;
            Ok(RADIANT_OK)
        },
    )
}

/// Builds a scene made with `radiant_scene_new` (checks material ids, camera, emitters; builds
/// the ray-tracing acceleration structure), after which it can be rendered and no longer changed.
/// A failed commit leaves the scene as it was, to be fixed and committed again.
///
/// # Safety
/// `scene` is a handle from `radiant_scene_new`; `err` is NULL or `err_len` bytes.
#[no_mangle]
pub unsafe extern "C" fn radiant_scene_commit(
    scene: *mut RadiantScene,
    err: *mut c_char,
    err_len: usize,
) -> c_int {
    boundary(
        err,
        err_len,
        |s| s,
        || {
            let built = building(scene)?.commit()?;
            // `building` succeeded, so `scene` is a valid handle.
            (*scene).state = SceneState::Ready(built);
            Ok(RADIANT_OK)
        },
    )
}

/// The film size a scene asks for, into `*width` and `*height`.
///
/// # Safety
/// `scene` is a handle from this library; `width` and `height` are writable; `err` is NULL or
/// `err_len` bytes.
#[no_mangle]
pub unsafe extern "C" fn radiant_scene_resolution(
    scene: *const RadiantScene,
    width: *mut u32,
    height: *mut u32,
    err: *mut c_char,
    err_len: usize,
) -> c_int {
    boundary(
        err,
        err_len,
        |s| s,
        || {
            let s = reference(scene, "scene")?;
            let (w, h) = match &s.state {
                SceneState::Building(b) => b.resolution(),
                SceneState::Ready(r) => r.resolution(),
            };
            match (width.as_mut(), height.as_mut()) {
                (Some(wo), Some(ho)) => {
                    (*wo, *ho) = (w, h);
                    Ok(RADIANT_OK)
                }
                _ => Err(Failure::argument("width or height is NULL")),
            }
        },
    )
}

/// Fills `s` with the defaults: `RADIANT_IR`, Sobol', the scene's passes (64) and resolution, no
/// time limit, one thread per core, seed 0.
///
/// # Safety
/// `s` is NULL (nothing happens) or points to a `RadiantSettings`.
#[no_mangle]
pub unsafe extern "C" fn radiant_settings_default(s: *mut RadiantSettings) {
    if let Some(s) = s.as_mut() {
        *s = RadiantSettings {
            integrator: RADIANT_IR,
            sampler: RADIANT_SAMPLER_SOBOL,
            passes: 0,
            seconds: 0.0,
            width: 0,
            height: 0,
            threads: 0,
            seed: 0,
        };
    }
}

/// The library's settings for `s`, with the film size resolved.
fn render_settings(s: &RadiantSettings, scene: &Scene) -> Result<RenderSettings, Failure> {
    let integrator = match s.integrator {
        RADIANT_IR => IntegratorKind::Ir,
        RADIANT_IR_CLAMPED => IntegratorKind::IrClamped,
        RADIANT_IR_UNBOUNDED => IntegratorKind::IrUnbounded,
        RADIANT_PATH => IntegratorKind::Path,
        k => {
            return Err(Failure::argument(format!(
                "settings.integrator = {k}: expected RADIANT_IR, RADIANT_IR_CLAMPED, RADIANT_IR_UNBOUNDED or RADIANT_PATH"
            )))
        }
    };
    let sampler = match s.sampler {
        RADIANT_SAMPLER_SOBOL => SamplerKind::Sobol,
        RADIANT_SAMPLER_HALTON => SamplerKind::Halton,
        RADIANT_SAMPLER_LATTICE => SamplerKind::Lattice,
        RADIANT_SAMPLER_JITTERED => SamplerKind::Jittered,
        RADIANT_SAMPLER_RANDOM => SamplerKind::Random,
        k => {
            return Err(Failure::argument(format!(
                "settings.sampler = {k}: expected one of the RADIANT_SAMPLER_* values"
            )))
        }
    };
    let resolution = match (s.width, s.height) {
        (0, 0) => scene.resolution(),
        (w, h) if w > 0 && h > 0 => (w, h),
        (w, h) => {
            return Err(Failure::argument(format!(
            "settings.width x height = {w}x{h}: give both, or 0 for both (the scene's resolution)"
        )))
        }
    };
    let t = s.seconds;
    let time_limit = if t == 0.0 {
        None
    } else {
        Some(
            Duration::try_from_secs_f64(t)
                .ok()
                .filter(|d| !d.is_zero())
                .ok_or_else(|| {
                    Failure::argument(format!(
                "settings.seconds = {t}: expected a positive number of seconds, or 0 for no limit"
            ))
                })?,
        )
    };
    Ok(RenderSettings {
        integrator,
        sampler,
        seed: s.seed,
        spp: (s.passes > 0).then_some(s.passes),
        time_limit,
        resolution: Some(resolution),
        threads: (s.threads > 0).then_some(s.threads as usize),
        ..Default::default()
    })
}

/// Forwards progress to the caller's function and remembers a cancel.
struct CallbackObserver {
    progress: RadiantProgressFn,
    user: *mut c_void,
    cancel: bool,
}

impl RenderObserver for CallbackObserver {
    fn progress(&mut self, p: &Progress) {
        if let Some(f) = self.progress {
            let passes = u32::try_from(p.passes).unwrap_or(u32::MAX);
            // SAFETY: the caller handed us this function and its user pointer for this render.
            self.cancel |= unsafe { f(passes, p.elapsed.as_secs_f64(), self.user) } != 0;
        }
    }
    fn cancelled(&self) -> bool {
        self.cancel
    }
}

/// Renders a committed (or opened) scene into `rgb_out`: `width * height * 3` floats of linear
/// RGB, rows top to bottom, pixels left to right (the film size is the settings', or the scene's
/// when both are 0). Returns the passes rendered (≥ 1), or a negative status. After a cancel by
/// `progress`, the image of the passes done is in `rgb_out` and their count is returned.
/// The image is bitwise the Rust library's for the same scene and settings, for any `threads`
/// when `passes` bounds the render.
///
/// # Safety
/// `scene` is a handle from this library, `settings` points to a `RadiantSettings`, `rgb_out` to
/// `width * height * 3` writable floats; `progress` is NULL or a function taking `user`; `err` is
/// NULL or `err_len` bytes.
#[no_mangle]
pub unsafe extern "C" fn radiant_render(
    scene: *const RadiantScene,
    settings: *const RadiantSettings,
    rgb_out: *mut f32,
    progress: RadiantProgressFn,
    user: *mut c_void,
    err: *mut c_char,
    err_len: usize,
) -> c_int {
    boundary(
        err,
        err_len,
        |s| s,
        || {
            let scene = match &reference(scene, "scene")?.state {
                SceneState::Ready(s) => s,
                SceneState::Building(_) => {
                    return Err(Failure::argument(
                        "the scene is not committed; call radiant_scene_commit first",
                    ))
                }
            };
            let settings = render_settings(reference(settings, "settings")?, scene)?;
            let (w, h) = settings.resolution.unwrap_or(scene.resolution());
            radiant::scene::load::validate_resolution(w, h)?;
            if rgb_out.is_null() {
                return Err(Failure::argument("rgb_out is NULL"));
            }
            let mut observer = CallbackObserver {
                progress,
                user,
                cancel: false,
            };
            let output = render(scene, &settings, &mut observer)?;
            let image = output.film.mean();
            let out = std::slice::from_raw_parts_mut(rgb_out, image.pixels().len() * 3);
            for (o, p) in out.chunks_exact_mut(3).zip(image.pixels()) {
                o.copy_from_slice(&p.to_array());
            }
            Ok(c_int::try_from(output.stats.passes).unwrap_or(c_int::MAX))
        },
    )
}

/// Frees a scene (NULL is ignored). No render of it may be running.
///
/// # Safety
/// `scene` is NULL or a handle from this library, not yet freed.
#[no_mangle]
pub unsafe extern "C" fn radiant_scene_free(scene: *mut RadiantScene) {
    if !scene.is_null() {
        // A panic while dropping (none is known) must not unwind into C.
        let _ = catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(scene))));
    }
}

// A committed scene is shared by concurrent renders (the header promises it).
const _: () = {
    const fn shared<T: Send + Sync>() {}
    shared::<Scene>()
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_cut_at_a_character_boundary_and_terminated() {
        let mut buf = [1 as c_char; 4];
        unsafe { write_message(buf.as_mut_ptr(), buf.len(), "aé€x") };
        // "a" (1 byte) + "é" (2 bytes) fit in 3; "€" would not.
        assert_eq!(
            unsafe { CStr::from_ptr(buf.as_ptr()) }.to_str().unwrap(),
            "aé"
        );
        unsafe { write_message(buf.as_mut_ptr(), 1, "abc") };
        assert_eq!(buf[0], 0);
    }

    #[test]
    fn panics_become_internal_errors() {
        let mut buf = [0 as c_char; 128];
        let status = unsafe {
            boundary(
                buf.as_mut_ptr(),
                buf.len(),
                |s| s,
                || -> Result<c_int, Failure> { panic!("boom") },
            )
        };
        assert_eq!(status, RADIANT_ERROR_INTERNAL);
        let msg = unsafe { CStr::from_ptr(buf.as_ptr()) }.to_str().unwrap();
        assert!(msg.contains("boom"), "{msg}");
    }
}
