//! Memory limits: estimate what a render will allocate before allocating it, and refuse with a
//! message when it cannot fit, instead of being killed by the OOM killer half-way (or aborting in
//! the allocator, which prints no file, no line and no advice).
//!
//! # Estimates (bytes)
//! - **Film and output**, per pixel: the [`crate::film::Film`] keeps Σ I and Σ I² as two `DVec3`
//!   ([`FILM_BYTES_PER_PIXEL`] = 48); writing the result needs the mean image (`Vec3`, 12), the
//!   EXR encoded in memory before it is written (≤ 12: FAST_LOSSLESS never expands much beyond raw
//!   f32 RGB) and the 8-bit PNG preview (3): [`OUTPUT_BYTES_PER_PIXEL`] = 27.
//! - **VPLs and other per-pass data**: [`vpl_bytes`], a hook for the integrators that prepare
//!   shared data per pass (instant radiosity's VPL sets, light-tracing splat buffers). The render
//!   loop prepares every pass of a batch at once, so this is per pass times passes in flight.
//! - **Geometry**, what [`crate::scene::Scene::new`] allocates after loading: per triangle a
//!   geometric normal (12) plus Embree's copy of the indices (12) and its BVH, per vertex Embree's
//!   padded vertex copy (16). The BVH is estimated at [`EMBREE_BVH_BYTES_PER_TRIANGLE`], measured
//!   (see that constant) with the default build options.
//! - **Textures**, checked one at a time as the loader meets them, before each is decoded (its
//!   size read from the file's header): 4 bytes a texel for 8-bit images, 16 for wider ones
//!   ([`crate::texture::decoded_bytes_at_most`] assumes 16). Textures loaded earlier are resident
//!   by then, so the available memory already counts them.
//!
//! # What is available
//! The smallest of: `MemAvailable` in /proc/meminfo (the kernel's estimate of what can be
//! allocated without swapping; `MemFree + Cached` on kernels before 3.14), the cgroup limit minus
//! the cgroup's usage (v2 `memory.max − memory.current`, v1 `memory.limit_in_bytes −
//! memory.usage_in_bytes`: in a container MemAvailable describes the host), and the address-space
//! limit (`ulimit -v`, "Max address space" in /proc/self/limits) minus the process's current
//! virtual size (`VmSize`). When none of them can be read (not Linux), the check is skipped: the
//! hard caps on resolution (`scene::load::validate_resolution`) still hold, and refusing every
//! render on a system we cannot inspect would be worse.
//!
//! Left out deliberately: swap (a render that swaps is a render that does not finish), and a
//! safety margin beyond the estimates (they already round up; a margin would refuse renders that
//! fit).

use crate::error::{Error, Result};
use crate::integrator::IntegratorKind;
use crate::scene::{Scene, TriangleMesh};
use std::fmt;

/// Bytes per pixel of the accumulation film: two `DVec3` (Σ I, Σ I²).
pub const FILM_BYTES_PER_PIXEL: u64 = 48;
/// Bytes per pixel to write the result: mean image (12), in-memory EXR (12), PNG preview (3).
pub const OUTPUT_BYTES_PER_PIXEL: u64 = 27;
/// Embree's BVH per triangle with the default (medium quality, non-compact) build, at the peak of
/// the build. Measured (test `measure_embree_bytes_per_triangle`, `--ignored`; Embree 3.13.5,
/// 999 698 triangles on 501 264 vertices): the resident set peaked 112 bytes/triangle above its
/// start and settled at 78.5; minus the index (12) and vertex (16 × 0.5) copies, the BVH peak is
/// ≈ 92 bytes/triangle, rounded up to 100.
pub const EMBREE_BVH_BYTES_PER_TRIANGLE: u64 = 100;
/// Per triangle besides the BVH: geometric normal (12) and Embree's index copy (12).
pub const TRIANGLE_BYTES: u64 = 24;
/// Per vertex: Embree's vertex copy, padded to 16 bytes.
pub const VERTEX_BYTES: u64 = 16;

/// What a render is estimated to allocate, by part.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct MemoryEstimate {
    /// `(what, bytes)` parts, in the order they are reported.
    pub parts: Vec<(String, u64)>,
}

impl MemoryEstimate {
    /// Sum of the parts.
    pub fn total(&self) -> u64 {
        self.parts
            .iter()
            .fold(0u64, |a, (_, b)| a.saturating_add(*b))
    }
}

impl fmt::Display for MemoryEstimate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", format_bytes(self.total()))?;
        let parts: Vec<String> = self
            .parts
            .iter()
            .filter(|(_, b)| *b > 0)
            .map(|(w, b)| format!("{w} {}", format_bytes(*b)))
            .collect();
        if !parts.is_empty() {
            write!(f, " ({})", parts.join(", "))?;
        }
        Ok(())
    }
}

/// Memory that can still be allocated, and where that figure comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MemoryBudget {
    /// Bytes available.
    pub bytes: u64,
    /// Which limit it is (for the message).
    pub source: String,
}

/// `1536` → `"1.5 KiB"`: binary units, one decimal.
pub fn format_bytes(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["bytes", "KiB", "MiB", "GiB", "TiB"];
    let mut v = bytes as f64;
    let mut unit = 0;
    while v >= 1024.0 && unit + 1 < UNITS.len() {
        v /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{bytes} bytes")
    } else {
        format!("{v:.1} {}", UNITS[unit])
    }
}

/// Film and output buffers for a `width × height` render: (48 + 27) bytes per pixel.
pub fn film_estimate(width: u32, height: u32) -> MemoryEstimate {
    let pixels = u64::from(width) * u64::from(height);
    MemoryEstimate {
        parts: vec![
            ("film".into(), pixels * FILM_BYTES_PER_PIXEL),
            ("output images".into(), pixels * OUTPUT_BYTES_PER_PIXEL),
        ],
    }
}

/// Hook: bytes of the per-pass data (VPL sets, splat buffers) the integrator prepares, for
/// `passes_in_flight` passes prepared at once on a film of `pixels` pixels.
///
/// The path tracer shares nothing between pixels of a pass: 0. Integrators that prepare pass
/// data (instant radiosity) extend this with their own count × size, e.g. VPLs per pass ×
/// `size_of::<Vpl>()` × passes in flight.
pub fn vpl_bytes(
    integrator: IntegratorKind,
    vpl_paths: u32,
    direct_vpls: u32,
    scene: &Scene,
    pixels: u64,
    passes_in_flight: u64,
) -> u64 {
    match integrator {
        IntegratorKind::Path => 0,
        IntegratorKind::Ir | IntegratorKind::IrClamped | IntegratorKind::IrUnbounded => {
            // VPLs: one per non-specular light-path vertex, budget 8 per path (roulette on the
            // albedo keeps the mean near 1/(1 − albedo)), plus the emitter VPLs, each with its
            // uniform view for the gather and, in a scene with glossy lobes, its Phong view;
            // splat images only in scenes with specular materials, and the render loop caps
            // those batches at 256 MiB.
            use crate::vpl::{PhongVpl, UniformVpl, Vpl};
            use std::mem::size_of;
            let phong = if scene.features().glossy {
                size_of::<Option<PhongVpl>>()
            } else {
                0
            };
            let per_vpl = size_of::<Vpl>() + size_of::<Option<UniformVpl>>() + phong;
            let per_pass = (u64::from(vpl_paths) * 8 + u64::from(direct_vpls)) * per_vpl as u64;
            let splat = if scene.features().specular {
                (256u64 << 20).min(pixels * 12 * passes_in_flight)
            } else {
                0
            };
            per_pass * passes_in_flight + splat
        }
    }
}

/// What [`Scene::new`] will allocate for `mesh` (see the module doc).
pub fn geometry_estimate(mesh: &TriangleMesh) -> MemoryEstimate {
    let t = mesh.triangles.len() as u64;
    let v = mesh.positions.len() as u64;
    MemoryEstimate {
        parts: vec![
            ("triangles".into(), t * TRIANGLE_BYTES + v * VERTEX_BYTES),
            ("Embree BVH".into(), t * EMBREE_BVH_BYTES_PER_TRIANGLE),
        ],
    }
}

/// Refuses `estimate` when it exceeds `budget`; `what` names the job and `advice` says what to
/// change. `None` (nothing could be read) accepts.
///
/// # Errors
/// [`Error::Settings`]: "`what` needs `estimate` but only `budget` is available (`source`);
/// `advice`".
pub fn check(
    what: &str,
    estimate: &MemoryEstimate,
    budget: Option<&MemoryBudget>,
    advice: &str,
) -> Result<()> {
    match budget {
        Some(b) if estimate.total() > b.bytes => Err(Error::Settings(format!(
            "{what} needs {estimate} but only {} is available ({}); {advice}",
            format_bytes(b.bytes),
            b.source
        ))),
        _ => Ok(()),
    }
}

/// The memory this process can still allocate (see the module doc), or `None` when no limit
/// can be read.
pub fn available_memory() -> Option<MemoryBudget> {
    let read = |p: &str| std::fs::read_to_string(p).ok();
    let mut candidates: Vec<MemoryBudget> = Vec::new();
    if let Some(bytes) = read("/proc/meminfo").and_then(|t| mem_available(&t)) {
        candidates.push(MemoryBudget {
            bytes,
            source: "MemAvailable in /proc/meminfo".into(),
        });
    }
    let cgroups = [
        (
            "/sys/fs/cgroup/memory.max",
            "/sys/fs/cgroup/memory.current",
            "cgroup v2 memory.max minus memory.current",
        ),
        (
            "/sys/fs/cgroup/memory/memory.limit_in_bytes",
            "/sys/fs/cgroup/memory/memory.usage_in_bytes",
            "cgroup v1 memory limit minus usage",
        ),
    ];
    for (limit, usage, source) in cgroups {
        if let (Some(l), Some(u)) = (read(limit), read(usage)) {
            if let Some(bytes) = limit_minus_usage(&l, &u) {
                candidates.push(MemoryBudget {
                    bytes,
                    source: source.into(),
                });
            }
        }
    }
    if let (Some(limits), Some(status)) = (read("/proc/self/limits"), read("/proc/self/status")) {
        if let Some(bytes) = address_space_left(&limits, &status) {
            candidates.push(MemoryBudget {
                bytes,
                source: "address-space limit (ulimit -v) minus the process's virtual size".into(),
            });
        }
    }
    candidates.into_iter().min_by_key(|b| b.bytes)
}

/// A `Key:   123 kB` line of /proc/meminfo or /proc/self/status, in bytes.
fn kib_field(text: &str, key: &str) -> Option<u64> {
    text.lines().find_map(|l| {
        let rest = l.strip_prefix(key)?.strip_prefix(':')?;
        let kib: u64 = rest.trim().strip_suffix("kB")?.trim().parse().ok()?;
        kib.checked_mul(1024)
    })
}

/// MemAvailable, or MemFree + Cached where the kernel predates MemAvailable.
fn mem_available(meminfo: &str) -> Option<u64> {
    kib_field(meminfo, "MemAvailable").or_else(|| {
        Some(kib_field(meminfo, "MemFree")?.saturating_add(kib_field(meminfo, "Cached")?))
    })
}

/// A cgroup limit minus usage; `None` for "max" or the v1 "unlimited" value (≥ 2^60).
fn limit_minus_usage(limit: &str, usage: &str) -> Option<u64> {
    let limit: u64 = limit.trim().parse().ok()?;
    let usage: u64 = usage.trim().parse().ok()?;
    (limit < 1 << 60).then(|| limit.saturating_sub(usage))
}

/// The soft "Max address space" of /proc/self/limits minus VmSize; `None` when unlimited.
fn address_space_left(limits: &str, status: &str) -> Option<u64> {
    let line = limits
        .lines()
        .find(|l| l.starts_with("Max address space"))?;
    let soft: u64 = line
        .strip_prefix("Max address space")?
        .split_whitespace()
        .next()?
        .parse()
        .ok()?;
    let used = kib_field(status, "VmSize").unwrap_or(0);
    Some(soft.saturating_sub(used))
}

/// Checks that a `width × height` render with `integrator` fits; called by
/// [`crate::render::render`] before the film is allocated. `passes_in_flight` is the largest
/// batch the render loop prepares at once.
///
/// # Errors
/// See [`check`].
pub fn check_render_memory(
    scene: &Scene,
    integrator: IntegratorKind,
    vpl_paths: u32,
    direct_vpls: u32,
    width: u32,
    height: u32,
    passes_in_flight: u64,
) -> Result<()> {
    let pixels = u64::from(width) * u64::from(height);
    let mut estimate = film_estimate(width, height);
    estimate.parts.push((
        "per-pass data".into(),
        vpl_bytes(
            integrator,
            vpl_paths,
            direct_vpls,
            scene,
            pixels,
            passes_in_flight,
        ),
    ));
    check(
        &format!("a {width}x{height} render"),
        &estimate,
        available_memory().as_ref(),
        "lower the resolution",
    )
}

/// Checks that building `mesh` into a scene fits; to be called between loading and
/// [`Scene::new`].
///
/// # Errors
/// See [`check`].
pub fn check_geometry_memory(mesh: &TriangleMesh) -> Result<()> {
    check(
        &format!("a scene of {} triangles", mesh.triangles.len()),
        &geometry_estimate(mesh),
        available_memory().as_ref(),
        "simplify the geometry",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn film_estimate_is_48_plus_27_bytes_per_pixel() {
        assert_eq!(film_estimate(100, 10).total(), 1000 * 75);
        // The largest film the loader accepts, 2^26 pixels: 3 GiB of sums.
        assert_eq!(film_estimate(16384, 4096).parts[0].1, 3 << 30);
    }

    #[test]
    fn refusal_names_the_job_the_need_the_budget_and_its_source() {
        let e = film_estimate(8192, 8192);
        let small = MemoryBudget {
            bytes: 2 << 30,
            source: "test budget".into(),
        };
        let msg = check(
            "a 8192x8192 render",
            &e,
            Some(&small),
            "lower the resolution",
        )
        .unwrap_err()
        .to_string();
        assert_eq!(
            msg,
            "settings: a 8192x8192 render needs 4.7 GiB (film 3.0 GiB, output images 1.7 GiB) \
             but only 2.0 GiB is available (test budget); lower the resolution"
        );
        let big = MemoryBudget {
            bytes: e.total(),
            source: "exact".into(),
        };
        assert!(check("x", &e, Some(&big), "").is_ok(), "the edge fits");
        assert!(check("x", &e, None, "").is_ok(), "unknown budget accepts");
    }

    #[test]
    fn proc_files_are_parsed() {
        let meminfo = "MemTotal:       24683588 kB\nMemFree:        17433916 kB\nMemAvailable:   24206552 kB\nCached:  10 kB\n";
        assert_eq!(mem_available(meminfo), Some(24206552 * 1024));
        let old = "MemTotal: 5 kB\nMemFree: 3 kB\nCached: 1 kB\n";
        assert_eq!(mem_available(old), Some(4 * 1024));
        assert_eq!(mem_available("garbage"), None);
        assert_eq!(limit_minus_usage("1000\n", "300\n"), Some(700));
        assert_eq!(limit_minus_usage("max\n", "300\n"), None);
        assert_eq!(limit_minus_usage("9223372036854771712", "300"), None);
        let limits = "Limit                     Soft Limit           Hard Limit           Units\nMax address space         2000000000           unlimited            bytes\n";
        let status = "Name: x\nVmSize:\t    1000 kB\n";
        assert_eq!(
            address_space_left(limits, status),
            Some(2_000_000_000 - 1_024_000)
        );
        let unlimited =
            "Max address space         unlimited            unlimited            bytes\n";
        assert_eq!(address_space_left(unlimited, status), None);
    }

    #[test]
    fn this_machine_reports_a_budget() {
        // Linux (the only target radiant builds for, through Debian's Embree) has /proc/meminfo.
        let b = available_memory().expect("a budget on Linux");
        assert!(b.bytes > 0, "{b:?}");
    }

    #[test]
    fn format_bytes_uses_binary_units() {
        assert_eq!(format_bytes(512), "512 bytes");
        assert_eq!(format_bytes(1536), "1.5 KiB");
        assert_eq!(format_bytes(3 << 30), "3.0 GiB");
    }

    /// Measures [`EMBREE_BVH_BYTES_PER_TRIANGLE`]: resident-set growth of building a grid of
    /// 2 × 707² ≈ 1M triangles, minus the index and vertex copies counted separately.
    #[test]
    #[ignore]
    fn measure_embree_bytes_per_triangle() {
        use crate::embree::{BuildOptions, Device, SceneBuilder};
        use glam::Vec3;
        let n = 708u32;
        let positions: Vec<Vec3> = (0..n * n)
            .map(|i| {
                Vec3::new(
                    (i % n) as f32,
                    ((i / n) as f32 * 0.37).sin(),
                    (i / n) as f32,
                )
            })
            .collect();
        let mut triangles = Vec::new();
        for y in 0..n - 1 {
            for x in 0..n - 1 {
                let i = y * n + x;
                triangles.push([i, i + 1, i + n]);
                triangles.push([i + 1, i + n + 1, i + n]);
            }
        }
        let status = |key: &str| {
            kib_field(&std::fs::read_to_string("/proc/self/status").unwrap(), key).unwrap()
        };
        let device = Device::new(Some(1)).unwrap();
        // Writing 5 to clear_refs resets the peak resident set (VmHWM) to the current one.
        let _ = std::fs::write("/proc/self/clear_refs", "5");
        let before = status("VmRSS");
        let mut b = SceneBuilder::new(&device).unwrap();
        b.add_triangles(&positions, &triangles).unwrap();
        let accel = b.commit(BuildOptions::default()).unwrap();
        let grown = status("VmRSS") - before;
        let peak = status("VmHWM").saturating_sub(before);
        let t = triangles.len() as u64;
        println!(
            "{t} triangles, {} vertices: resident set grew {} = {:.1} bytes/triangle, peak during the build +{:.1} bytes/triangle",
            positions.len(),
            format_bytes(grown),
            grown as f64 / t as f64,
            peak as f64 / t as f64
        );
        drop(accel);
    }
}
