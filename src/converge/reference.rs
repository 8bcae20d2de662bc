//! High-sample references, rendered in chunks so that a long run can be stopped and resumed.
//!
//! A reference of N passes is rendered as chunks of at most `chunk_passes` passes. Chunk c is an
//! ordinary render with seed `seed + c`: each chunk is an independently scrambled point set
//! (seeds are hashed by the sampler), so chunk means are independent, identically distributed
//! unbiased estimates, and their average is unbiased for any sampler. Chunks alternate between
//! two half-buffers, even and odd, so that the reference also measures its own error: with E and
//! O the half means over P_e and P_o passes and R = (P_e E + P_o O)/(P_e + P_o),
//!
//!   E‖R − μ‖² ≈ ‖E − O‖² · P_e P_o / (P_e + P_o)²     (= ‖E − O‖²/4 for equal halves),
//!
//! exact when the per-chunk variance scales as 1/passes (Monte Carlo) or the chunks are of equal
//! size (any sampler). That number is the floor below which no convergence curve measured against
//! this reference means anything; the summary of `radiant converge` prints it.
//!
//! State on disk, beside `REF.exr` (the running mean, rewritten after every chunk):
//! - `REF.progress.toml`: what was rendered (scene, size, integrator, sampler, seed, chunk size,
//!   chunks and passes done, seconds, rays, the error estimate) and the names of the two half
//!   buffers;
//! - `REF.even-<chunks>.exr`, `REF.odd-<chunks>.exr`: the half means, linear float.
//!
//! Crash safety: new half buffers are written under new names, then the progress file is replaced
//! atomically (the commit point), then the old buffers are removed; an interruption at any moment
//! loses at most the chunk in flight. Resuming requires the same scene name, size, integrator,
//! sampler, seed and chunk size; a larger `--spp` extends a finished reference.
//!
//! Why chunks of independent seeds rather than one continuous sequence: the render loop starts
//! every render at pass 0, and the project's Film serialization (checkpoint/resume of a single
//! render) is being built separately. Independent chunks cost a little QMC efficiency (each
//! chunk is a net of its own; the chunks combine at the Monte Carlo rate), which only matters far
//! beyond the error the reference needs, and they buy an unbiased estimate of the reference's own
//! error. When the shared checkpoint lands, [`render_reference`] can keep this file layout and
//! store a checkpointed film per half instead of a mean EXR.
//!
//! The default seed base ([`REFERENCE_SEED`]) differs from the seed of ordinary renders (0), so
//! a reference never shares its scrambling with the runs it is compared against (a shared
//! scramble would correlate their errors and flatter the comparison).

use super::write_file;
use crate::error::{Error, Result};
use crate::film::{read_exr, write_exr, Image, ImageMetadata};
use crate::integrator::IntegratorKind;
use crate::render::{render, RenderObserver, RenderSettings};
use crate::sampling::SamplerKind;
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Seed of a reference's chunk 0 unless told otherwise ("REFERENC" in ASCII).
pub const REFERENCE_SEED: u64 = 0x5245_4645_5245_4e43;

/// Passes per chunk unless told otherwise (a power of two: a full Sobol' net per chunk).
pub const DEFAULT_CHUNK_PASSES: u32 = 4096;

/// Version of the progress file layout.
const FORMAT: u32 = 1;

/// What to render.
#[derive(Clone, Debug)]
pub struct ReferenceJob {
    /// Integrator (path tracing for a reference).
    pub integrator: IntegratorKind,
    /// Sampler.
    pub sampler: SamplerKind,
    /// Seed of chunk 0; chunk c uses `seed + c`.
    pub seed: u64,
    /// Total passes wanted.
    pub passes: u64,
    /// Passes per chunk (the granularity of saving).
    pub chunk_passes: u32,
    /// Film size override.
    pub resolution: Option<(u32, u32)>,
    /// Worker threads.
    pub threads: Option<usize>,
    /// Discard any saved progress instead of resuming.
    pub restart: bool,
}

/// The progress file beside a reference.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReferenceProgress {
    /// Layout version.
    pub format: u32,
    /// Scene name.
    pub scene: String,
    /// Film width.
    pub width: u32,
    /// Film height.
    pub height: u32,
    /// Integrator name.
    pub integrator: String,
    /// Sampler name.
    pub sampler: String,
    /// Seed of chunk 0.
    pub seed: u64,
    /// Passes per chunk.
    pub chunk_passes: u32,
    /// Passes wanted in total.
    pub target_passes: u64,
    /// Chunks finished.
    pub chunks_done: u64,
    /// Passes in the even half.
    pub even_passes: u64,
    /// Passes in the odd half.
    pub odd_passes: u64,
    /// Rendering wall-clock seconds over all chunks (scene load excluded).
    pub seconds: f64,
    /// Rays traced over all chunks.
    pub rays: u64,
    /// Estimated RMSE of the reference itself (needs two chunks).
    pub rmse_estimate: Option<f64>,
    /// File name (same folder) of the even half's mean.
    pub even_file: String,
    /// File name (same folder) of the odd half's mean.
    pub odd_file: String,
}

impl ReferenceProgress {
    /// Passes done.
    pub fn passes(&self) -> u64 {
        self.even_passes + self.odd_passes
    }
}

/// `REF.progress.toml` for `REF.exr`.
pub fn progress_path(reference: &Path) -> PathBuf {
    reference.with_extension("progress.toml")
}

/// The progress saved beside `reference`, if any.
///
/// # Errors
/// The file exists but cannot be read or parsed.
pub fn load_progress(reference: &Path) -> Result<Option<ReferenceProgress>> {
    let path = progress_path(reference);
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, "cannot read", e))?;
    let p: ReferenceProgress = toml::from_str(&text)
        .map_err(|e| Error::parse(&path, None, format!("not a reference progress file: {e}")))?;
    if p.format != FORMAT {
        return Err(Error::parse(
            &path,
            None,
            format!("progress format {} (expected {FORMAT})", p.format),
        ));
    }
    Ok(Some(p))
}

/// The two half means and what they hold.
struct Halves {
    progress: ReferenceProgress,
    even: Image,
    odd: Image,
}

/// Weighted mean (a·p + b·q)/(p + q), per channel in f64.
fn weighted_mean(a: &Image, p: u64, b: &Image, q: u64) -> Image {
    let total = (p + q).max(1) as f64;
    let (wa, wb) = (p as f64 / total, q as f64 / total);
    Image::from_fn(a.width(), a.height(), |i| {
        (a.pixels()[i].as_dvec3() * wa + b.pixels()[i].as_dvec3() * wb).as_vec3()
    })
}

impl Halves {
    fn mean(&self) -> Image {
        let p = &self.progress;
        weighted_mean(&self.even, p.even_passes, &self.odd, p.odd_passes)
    }

    /// ‖E − O‖_rms · √(P_e P_o)/(P_e + P_o) (module doc).
    fn rmse_estimate(&self) -> Option<f64> {
        let p = &self.progress;
        if p.even_passes == 0 || p.odd_passes == 0 {
            return None;
        }
        let d = self.even.rmse(&self.odd)?;
        let (e, o) = (p.even_passes as f64, p.odd_passes as f64);
        Some(d * (e * o).sqrt() / (e + o))
    }
}

fn sibling(reference: &Path, name: &str) -> PathBuf {
    match reference.parent() {
        Some(d) => d.join(name),
        None => PathBuf::from(name),
    }
}

fn stem(reference: &Path) -> String {
    reference
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "reference".into())
}

/// Renders (or resumes) the reference at `output`, chunk by chunk; `observer` sees every
/// chunk's render, `on_chunk` the progress after each saved chunk. Returns the final progress.
///
/// # Errors
/// Invalid settings, saved progress that belongs to a different render (unless `restart`),
/// unreadable saved buffers, a failed write, or NaN/Inf in a chunk (a reference must be clean).
pub fn render_reference(
    scene: &Scene,
    job: &ReferenceJob,
    output: &Path,
    observer: &mut dyn RenderObserver,
    on_chunk: &mut dyn FnMut(&ReferenceProgress),
) -> Result<ReferenceProgress> {
    if job.passes == 0 || job.chunk_passes == 0 {
        return Err(Error::Settings(
            "a reference needs at least one pass and chunks of at least one pass".into(),
        ));
    }
    if output.extension().and_then(|e| e.to_str()) != Some("exr") {
        return Err(Error::Settings(format!(
            "reference {} must end in .exr",
            output.display()
        )));
    }
    let (width, height) = job.resolution.unwrap_or(scene.resolution());
    crate::scene::load::validate_resolution(width, height)?;
    let fresh = ReferenceProgress {
        format: FORMAT,
        scene: scene.name().to_string(),
        width,
        height,
        integrator: job.integrator.name().to_string(),
        sampler: job.sampler.name().to_string(),
        seed: job.seed,
        chunk_passes: job.chunk_passes,
        target_passes: job.passes,
        chunks_done: 0,
        even_passes: 0,
        odd_passes: 0,
        seconds: 0.0,
        rays: 0,
        rmse_estimate: None,
        even_file: String::new(),
        odd_file: String::new(),
    };
    let saved = if job.restart {
        None
    } else {
        load_progress(output)?
    };
    let mut halves = match saved {
        None => Halves {
            progress: fresh,
            even: Image::from_fn(width, height, |_| glam::Vec3::ZERO),
            odd: Image::from_fn(width, height, |_| glam::Vec3::ZERO),
        },
        Some(p) => {
            let same = (
                &p.scene,
                p.width,
                p.height,
                &p.integrator,
                &p.sampler,
                p.seed,
                p.chunk_passes,
            ) == (
                &fresh.scene,
                fresh.width,
                fresh.height,
                &fresh.integrator,
                &fresh.sampler,
                fresh.seed,
                fresh.chunk_passes,
            );
            if !same {
                return Err(Error::Settings(format!(
                    "{} belongs to another reference ({} {}x{} {}/{} seed {} chunks of {}); \
                     pass --restart to discard it",
                    progress_path(output).display(),
                    p.scene,
                    p.width,
                    p.height,
                    p.integrator,
                    p.sampler,
                    p.seed,
                    p.chunk_passes
                )));
            }
            let read = |name: &str| -> Result<Image> {
                let img = read_exr(&sibling(output, name))?;
                if (img.width(), img.height()) != (width, height) {
                    return Err(Error::Settings(format!(
                        "saved half buffer {name} is {}x{}, expected {width}x{height}",
                        img.width(),
                        img.height()
                    )));
                }
                Ok(img)
            };
            let even = read(&p.even_file)?;
            let odd = read(&p.odd_file)?;
            Halves {
                progress: ReferenceProgress {
                    target_passes: job.passes,
                    ..p
                },
                even,
                odd,
            }
        }
    };

    while halves.progress.passes() < job.passes {
        let chunk = halves.progress.chunks_done;
        let passes = (job.passes - halves.progress.passes()).min(job.chunk_passes as u64);
        let settings = RenderSettings {
            integrator: job.integrator,
            sampler: job.sampler,
            seed: job.seed.wrapping_add(chunk),
            spp: Some(passes as u32),
            time_limit: None,
            resolution: Some((width, height)),
            threads: job.threads,
            max_depth: None,
            ir: Default::default(),
            resume: None,
            pass_range: None,
        };
        let out = render(scene, &settings, observer)?;
        if out.stats.passes != passes {
            return Err(Error::Settings(format!(
                "chunk {chunk} stopped after {} of {passes} passes; progress up to chunk \
                 {} is saved",
                out.stats.passes,
                chunk.saturating_sub(1)
            )));
        }
        let mean = out.film.mean();
        let bad = super::metrics::non_finite_values(&mean);
        if bad > 0 {
            return Err(Error::Settings(format!(
                "chunk {chunk} of the reference holds {bad} NaN/Inf channel values; not saved"
            )));
        }
        let p = &mut halves.progress;
        if chunk % 2 == 0 {
            halves.even = weighted_mean(&halves.even, p.even_passes, &mean, passes);
            p.even_passes += passes;
        } else {
            halves.odd = weighted_mean(&halves.odd, p.odd_passes, &mean, passes);
            p.odd_passes += passes;
        }
        p.chunks_done += 1;
        p.seconds += out.stats.seconds;
        p.rays += out.stats.rays.total();
        save(&mut halves, output)?;
        on_chunk(&halves.progress);
    }
    // Rewrites the mean even when nothing was left to do (it may predate the progress file).
    write_mean(&halves, output)?;
    Ok(halves.progress)
}

/// Writes new half buffers, commits the progress file, writes the mean, removes old buffers.
fn save(halves: &mut Halves, output: &Path) -> Result<()> {
    let old = [
        halves.progress.even_file.clone(),
        halves.progress.odd_file.clone(),
    ];
    let base = stem(output);
    let n = halves.progress.chunks_done;
    let meta = |half: &str, passes: u64| ImageMetadata {
        integrator: halves.progress.integrator.clone(),
        sampler: halves.progress.sampler.clone(),
        samples: passes, // the path tracer: one sample per pixel per pass
        passes,
        seconds: halves.progress.seconds,
        seed: halves.progress.seed,
        scene: halves.progress.scene.clone(),
        extra: vec![("reference_half".into(), half.into())],
    };
    let even_file = format!("{base}.even-{n}.exr");
    let odd_file = format!("{base}.odd-{n}.exr");
    write_exr(
        &sibling(output, &even_file),
        &halves.even,
        &meta("even", halves.progress.even_passes),
    )?;
    write_exr(
        &sibling(output, &odd_file),
        &halves.odd,
        &meta("odd", halves.progress.odd_passes),
    )?;
    halves.progress.even_file = even_file;
    halves.progress.odd_file = odd_file;
    halves.progress.rmse_estimate = halves.rmse_estimate();
    let text = toml::to_string(&halves.progress)
        .map_err(|e| Error::Settings(format!("cannot encode the reference progress: {e}")))?;
    write_file(&progress_path(output), text.as_bytes())?;
    write_mean(halves, output)?;
    for name in old {
        if !name.is_empty() && name != halves.progress.even_file && name != halves.progress.odd_file
        {
            let _ = std::fs::remove_file(sibling(output, &name));
        }
    }
    Ok(())
}

fn write_mean(halves: &Halves, output: &Path) -> Result<()> {
    let p = &halves.progress;
    let mut extra = vec![
        ("reference_chunks".into(), p.chunks_done.to_string()),
        ("reference_chunk_passes".into(), p.chunk_passes.to_string()),
    ];
    if let Some(e) = p.rmse_estimate {
        extra.push(("reference_rmse_estimate".into(), format!("{e:.6e}")));
    }
    let meta = ImageMetadata {
        integrator: p.integrator.clone(),
        sampler: p.sampler.clone(),
        samples: p.passes(), // the path tracer: one sample per pixel per pass
        passes: p.passes(),
        seconds: p.seconds,
        seed: p.seed,
        scene: p.scene.clone(),
        extra,
    };
    write_exr(output, &halves.mean(), &meta)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::Silent;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("radiant-ref-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn job(passes: u64) -> ReferenceJob {
        ReferenceJob {
            integrator: IntegratorKind::Path,
            sampler: SamplerKind::Sobol,
            seed: REFERENCE_SEED,
            passes,
            chunk_passes: 4,
            resolution: Some((16, 16)),
            threads: Some(2),
            restart: false,
        }
    }

    #[test]
    fn resumed_reference_equals_one_uninterrupted_run() {
        let scene = Scene::embedded("cornell-box").unwrap();
        let dir = scratch("resume");
        let (a, b) = (dir.join("a.exr"), dir.join("b.exr"));
        let whole = render_reference(&scene, &job(12), &a, &mut Silent, &mut |_| {}).unwrap();
        assert_eq!(
            (whole.chunks_done, whole.even_passes, whole.odd_passes),
            (3, 8, 4)
        );
        // Stop after 2 chunks, then resume to 12 passes.
        let mut chunks = 0;
        render_reference(&scene, &job(8), &b, &mut Silent, &mut |_| chunks += 1).unwrap();
        assert_eq!(chunks, 2);
        let resumed = render_reference(&scene, &job(12), &b, &mut Silent, &mut |p| {
            assert_eq!(p.chunks_done, 3)
        })
        .unwrap();
        assert_eq!(resumed.passes(), 12);
        assert_eq!(read_exr(&a).unwrap(), read_exr(&b).unwrap());
        assert!(resumed
            .rmse_estimate
            .is_some_and(|e| e > 0.0 && e.is_finite()));
        // Only the mean, the progress file and one pair of half buffers remain.
        let mut names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with("b."))
            .collect();
        names.sort();
        assert_eq!(
            names,
            ["b.even-3.exr", "b.exr", "b.odd-3.exr", "b.progress.toml"]
        );
        // A different sampler does not resume someone else's progress.
        let other = ReferenceJob {
            sampler: SamplerKind::Random,
            ..job(16)
        };
        let err = render_reference(&scene, &other, &b, &mut Silent, &mut |_| {}).unwrap_err();
        assert!(err.to_string().contains("--restart"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn error_estimate_of_equal_halves_is_a_quarter_of_their_squared_difference() {
        let (w, h) = (4, 2);
        let even = Image::from_fn(w, h, |i| glam::Vec3::splat(1.0 + 0.1 * (i % 2) as f32));
        let odd = Image::from_fn(w, h, |_| glam::Vec3::splat(1.0));
        let halves = Halves {
            progress: ReferenceProgress {
                format: FORMAT,
                scene: String::new(),
                width: w,
                height: h,
                integrator: "path".into(),
                sampler: "sobol".into(),
                seed: 0,
                chunk_passes: 4,
                target_passes: 8,
                chunks_done: 2,
                even_passes: 4,
                odd_passes: 4,
                seconds: 0.0,
                rays: 0,
                rmse_estimate: None,
                even_file: String::new(),
                odd_file: String::new(),
            },
            even,
            odd,
        };
        // ‖E − O‖_rms = 0.1/√2; the estimate is half of that.
        let e = halves.rmse_estimate().unwrap();
        assert!((e - 0.05 / 2f64.sqrt()).abs() < 1e-6, "{e}");
        let m = halves.mean();
        assert!((m.pixels()[1].x - 1.05).abs() < 1e-6);
    }
}
