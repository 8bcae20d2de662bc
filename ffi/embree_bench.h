/* radiant's raw-C Embree baseline, for measuring what the Rust wrapper costs (benches/rays.rs).
 *
 * Not used by the renderer. It traces the same committed scene and the same rays as the
 * wrapper, but the way a C program would: straight from plain float arrays into Embree's own
 * structs, FTZ/DAZ set once per thread, no validation, no conversion beyond filling the struct,
 * timed inside C. Read only by bindgen and embree_bench.c; includes no Embree header.
 */
#ifndef RD_EMBREE_BENCH_H
#define RD_EMBREE_BENCH_H

#include <stddef.h>
#include <stdint.h>

#include "embree_shim.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Which Embree entry point the baseline loops over. */
#define RD_BENCH_INTERSECT1 0
#define RD_BENCH_OCCLUDED1 1
#define RD_BENCH_INTERSECT8 2
#define RD_BENCH_OCCLUDED8 3
#define RD_BENCH_INTERSECT16 4
#define RD_BENCH_OCCLUDED16 5
/* OR'ed into the query: Embree's coherence hint on every call (the default is incoherent). */
#define RD_BENCH_COHERENT 0x100

/* Measured by rd_bench_trace. */
typedef struct rd_bench_result {
    double wall_seconds; /* CLOCK_MONOTONIC, from all threads released to all threads done */
    double cpu_seconds;  /* sum over the threads of CLOCK_THREAD_CPUTIME_ID over their loops */
    uint64_t hits;       /* hits (intersect) or occluded rays (occluded), summed over repeats */
} rd_bench_result;

/* Traces `rays` (ray_count rays of 8 floats each: org xyz, tnear, dir xyz, tfar) `repeat` times
 * on `threads` fresh threads. The work is split into tasks of `chunk` consecutive rays (the last
 * task of a pass may be shorter), handed out through an atomic counter, like a work-stealing
 * pool's chunks. Packet queries fill RTCRayHit8/RTCRay8 (RTCRayHit16/RTCRay16) from the floats
 * of 8 (16) consecutive rays (the tail of a task as inactive lanes). `query` is one of the
 * RD_BENCH_* entry points, with RD_BENCH_COHERENT OR'ed in for Embree's coherence hint on every
 * call. Every ray must be valid for
 * Embree (the caller's job). The calling thread's float environment is untouched. Returns 0, or
 * an errno value if a thread could not be started, or EINVAL for bad arguments. */
int rd_bench_trace(rd_scene *scene, const float *rays, size_t ray_count, size_t repeat,
                   size_t chunk, int query, int threads, rd_bench_result *out);

#ifdef __cplusplus
}
#endif

#endif /* RD_EMBREE_BENCH_H */
