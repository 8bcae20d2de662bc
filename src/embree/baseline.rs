//! The raw-C baseline: the wrapper's own rays traced by plain C on the same committed scene.
//!
//! The question this answers is what the safe wrapper costs per ray, so the comparison must hold
//! everything else fixed: the same `RTCScene` (this [`Accel`]), the same rays (copied once,
//! untimed, into plain floats), the same split into tasks of consecutive rays, the same Embree
//! entry points and context flags. `ffi/embree_bench.c` then does what a C program would do and
//! no more: fill `RTCRayHit`/`RTCRay` (or the 8-wide packets) from the floats, call Embree, read
//! one field, with FTZ/DAZ set once per thread and time taken inside C (`clock_gettime`). The
//! wrapper's validation, conversions, float-environment switch and `Option<Hit>` are exactly
//! what the C side leaves out.
//!
//! It exists for `benches/rays.rs`; the renderer never calls it.

use super::{is_traceable, sys, Accel, Coherence};
use crate::error::{Error, Result};
use crate::geometry::Ray;

/// Rays as the C baseline reads them: 8 floats per ray (origin, `t_min`, direction, `t_max`).
#[derive(Clone, Debug)]
pub struct RawRays {
    floats: Vec<f32>,
}

impl RawRays {
    /// The rays as floats. Errors if a ray is untraceable ([`is_traceable`]): the wrapper would
    /// answer it without asking Embree, C would hand it over, so the workloads would differ.
    pub fn new(rays: &[Ray]) -> Result<RawRays> {
        if let Some(i) = rays.iter().position(|r| !is_traceable(r)) {
            return Err(Error::Embree(format!(
                "raw-C baseline: ray {i} is not traceable: {:?}",
                rays[i]
            )));
        }
        let floats = rays
            .iter()
            .flat_map(|r| {
                [
                    r.origin.x, r.origin.y, r.origin.z, r.t_min, r.dir.x, r.dir.y, r.dir.z, r.t_max,
                ]
            })
            .collect();
        Ok(RawRays { floats })
    }

    /// Number of rays.
    pub fn len(&self) -> usize {
        self.floats.len() / 8
    }

    /// Whether there are no rays.
    pub fn is_empty(&self) -> bool {
        self.floats.is_empty()
    }
}

/// The Embree entry point the baseline loops over.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RawQuery {
    /// `rtcIntersect1` per ray (compare with [`Accel::intersect`]).
    Intersect1,
    /// `rtcOccluded1` per ray (compare with [`Accel::occluded`]).
    Occluded1,
    /// `rtcIntersect8` per 8 consecutive rays (compare with [`Accel::intersect_batch`]).
    Intersect8,
    /// `rtcOccluded8` per 8 consecutive rays (compare with [`Accel::occluded_batch`]).
    Occluded8,
    /// `rtcIntersect16` per 16 consecutive rays (the renderer has no 16-wide query: what
    /// Embree's widest packets give on an AVX-512 CPU, `benches/rays.rs`).
    Intersect16,
    /// `rtcOccluded16` per 16 consecutive rays.
    Occluded16,
}

/// One timed baseline run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawRun {
    /// Wall time from all threads released to all done (`CLOCK_MONOTONIC`).
    pub wall_seconds: f64,
    /// CPU time of the tracing threads over their loops, summed (`CLOCK_THREAD_CPUTIME_ID`).
    pub cpu_seconds: f64,
    /// Hits (intersect) or occluded rays (occluded), summed over the repeats: equal to the
    /// wrapper's count on the same rays, which checks that both traced the same workload.
    pub hits: u64,
}

impl Accel {
    /// Traces `rays` `repeat` times with `query` and Embree's `coherence` hint in plain C on
    /// `threads` fresh threads, in tasks of `chunk` consecutive rays handed out in order. Errors
    /// if `rays` is empty, `chunk` or `threads` is zero, or a thread cannot be started.
    pub fn trace_raw_c(
        &self,
        rays: &RawRays,
        repeat: usize,
        chunk: usize,
        (query, coherence): (RawQuery, Coherence),
        threads: usize,
    ) -> Result<RawRun> {
        let threads = i32::try_from(threads)
            .map_err(|_| Error::Embree(format!("raw-C baseline: {threads} threads")))?;
        let query = match query {
            RawQuery::Intersect1 => sys::RD_BENCH_INTERSECT1,
            RawQuery::Occluded1 => sys::RD_BENCH_OCCLUDED1,
            RawQuery::Intersect8 => sys::RD_BENCH_INTERSECT8,
            RawQuery::Occluded8 => sys::RD_BENCH_OCCLUDED8,
            RawQuery::Intersect16 => sys::RD_BENCH_INTERSECT16,
            RawQuery::Occluded16 => sys::RD_BENCH_OCCLUDED16,
        } | match coherence {
            Coherence::Coherent => sys::RD_BENCH_COHERENT,
            Coherence::Incoherent => 0,
        };
        let mut out = sys::rd_bench_result {
            wall_seconds: 0.0,
            cpu_seconds: 0.0,
            hits: 0,
        };
        // SAFETY: the scene is committed and live for `&self`, and queries on it are thread-safe
        // (see `Accel`'s Sync impl); `rays.floats` holds `8 · rays.len()` floats, all rays
        // traceable (checked in `RawRays::new`), read only; `out` is a valid out-pointer. The C
        // side joins its threads before returning, so nothing outlives the borrows.
        let rc = unsafe {
            sys::rd_bench_trace(
                self.scene.0.as_ptr(),
                rays.floats.as_ptr(),
                rays.len(),
                repeat,
                chunk,
                query as i32,
                threads,
                &mut out,
            )
        };
        if rc != 0 {
            return Err(Error::Embree(format!(
                "raw-C baseline failed: {}",
                std::io::Error::from_raw_os_error(rc)
            )));
        }
        Ok(RawRun {
            wall_seconds: out.wall_seconds,
            cpu_seconds: out.cpu_seconds,
            hits: out.hits,
        })
    }
}
