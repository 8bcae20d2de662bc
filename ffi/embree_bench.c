/* Raw-C Embree baseline: see embree_bench.h. What a C program pays per ray, nothing more:
 * fill Embree's struct from the caller's floats, call Embree, look at one field. */
#define _POSIX_C_SOURCE 200809L

#include "embree_bench.h"

#ifdef RD_EMBREE4
#include <embree4/rtcore.h>
#else
#include <embree3/rtcore.h>
#endif

#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <time.h>

#if defined(__SSE__) || defined(__x86_64__)
#include <xmmintrin.h>
#define RD_BENCH_SET_FTZ_DAZ() _mm_setcsr(_mm_getcsr() | 0x8040u)
#else
#define RD_BENCH_SET_FTZ_DAZ() ((void)0)
#endif

/* Floats per ray in the caller's array. */
#define RD_BENCH_STRIDE 8

typedef struct {
    RTCScene scene;
    const float *rays;
    size_t ray_count;
    size_t chunk;
    size_t chunks_per_pass;
    size_t tasks;
    int query;
    atomic_size_t next_task;
    atomic_int ready; /* workers waiting for `go` */
    atomic_int go;    /* set by the caller when all workers are ready */
} rd_bench_job;

typedef struct {
    rd_bench_job *job;
    double cpu_seconds;
    uint64_t hits;
} rd_bench_worker;

static double rd_bench_seconds(clockid_t clock) {
    struct timespec ts;
    clock_gettime(clock, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static inline void rd_bench_ray(struct RTCRay *r, const float *f) {
    r->org_x = f[0];
    r->org_y = f[1];
    r->org_z = f[2];
    r->tnear = f[3];
    r->dir_x = f[4];
    r->dir_y = f[5];
    r->dir_z = f[6];
    r->time = 0.0f;
    r->tfar = f[7];
    r->mask = 0xFFFFFFFFu;
    r->id = 0;
    r->flags = 0;
}

/* Lanes [0, count) of a packet of W lanes (an RTCRay8 or RTCRay16) from `count` consecutive rays
 * at `first`; lanes [count, W) inactive. A macro, so that both widths fill their struct the same
 * way; its arguments are read once, into locals whose names no caller uses. */
#define RD_BENCH_PACKET(W, r, valid, first, count)                           \
    do {                                                                     \
        const float *rd_first_ = (first);                                    \
        const size_t rd_count_ = (count);                                    \
        for (size_t rd_lane_ = 0; rd_lane_ < (W); rd_lane_++) {              \
            const float *g = rd_first_ +                                     \
                RD_BENCH_STRIDE * (rd_lane_ < rd_count_ ? rd_lane_ : 0);     \
            (r)->org_x[rd_lane_] = g[0];                                     \
            (r)->org_y[rd_lane_] = g[1];                                     \
            (r)->org_z[rd_lane_] = g[2];                                     \
            (r)->tnear[rd_lane_] = g[3];                                     \
            (r)->dir_x[rd_lane_] = g[4];                                     \
            (r)->dir_y[rd_lane_] = g[5];                                     \
            (r)->dir_z[rd_lane_] = g[6];                                     \
            (r)->time[rd_lane_] = 0.0f;                                      \
            (r)->tfar[rd_lane_] = g[7];                                      \
            (r)->mask[rd_lane_] = 0xFFFFFFFFu;                               \
            (r)->id[rd_lane_] = 0;                                           \
            (r)->flags[rd_lane_] = 0;                                        \
            (valid)[rd_lane_] = rd_lane_ < rd_count_ ? -1 : 0;               \
        }                                                                    \
    } while (0)

/* Closest hits of rays [0, n) of `f` in packets of W lanes (rtcIntersect8/16 as `intersect`). */
#define RD_BENCH_INTERSECT_PACKETS(W, RayHit, intersect)                     \
    for (size_t i = 0; i < n; i += (W)) {                                    \
        struct RayHit rh;                                                    \
        _Alignas(64) int valid[W];                                           \
        RD_BENCH_PACKET(W, &rh.ray, valid, f + RD_BENCH_STRIDE * i,          \
                        n - i < (W) ? n - i : (W));                          \
        for (int l = 0; l < (W); l++) {                                      \
            rh.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;                      \
            rh.hit.instID[0][l] = RTC_INVALID_GEOMETRY_ID;                   \
        }                                                                    \
        intersect(valid, &rh);                                               \
        for (int l = 0; l < (W); l++) hits += rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID; \
    }

/* Occlusion of rays [0, n) of `f` in packets of W lanes (rtcOccluded8/16 as `occluded`). */
#define RD_BENCH_OCCLUDED_PACKETS(W, Ray, occluded)                          \
    for (size_t i = 0; i < n; i += (W)) {                                    \
        struct Ray r;                                                        \
        _Alignas(64) int valid[W];                                           \
        RD_BENCH_PACKET(W, &r, valid, f + RD_BENCH_STRIDE * i,               \
                        n - i < (W) ? n - i : (W));                          \
        occluded(valid, &r);                                                 \
        for (int l = 0; l < (W); l++) hits += valid[l] != 0 && r.tfar[l] < 0.0f; \
    }

/* Traces rays [0, n) of `f` with the job's query; returns hits / occluded rays. */
static uint64_t rd_bench_task(RTCScene scene, int query, const float *f, size_t n) {
    uint64_t hits = 0;
    const bool coherent = (query & RD_BENCH_COHERENT) != 0;
    query &= ~RD_BENCH_COHERENT;
#if RTC_VERSION_MAJOR >= 4
    struct RTCIntersectArguments iargs;
    rtcInitIntersectArguments(&iargs);
    iargs.flags = coherent ? RTC_RAY_QUERY_FLAG_COHERENT : RTC_RAY_QUERY_FLAG_INCOHERENT;
    struct RTCOccludedArguments oargs;
    rtcInitOccludedArguments(&oargs);
    oargs.flags = iargs.flags;
#define RD_I1(rh) rtcIntersect1(scene, (rh), &iargs)
#define RD_O1(r) rtcOccluded1(scene, (r), &oargs)
#define RD_I8(v, rh) rtcIntersect8((v), scene, (rh), &iargs)
#define RD_O8(v, r) rtcOccluded8((v), scene, (r), &oargs)
#define RD_I16(v, rh) rtcIntersect16((v), scene, (rh), &iargs)
#define RD_O16(v, r) rtcOccluded16((v), scene, (r), &oargs)
#else
    struct RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags =
        coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
#define RD_I1(rh) rtcIntersect1(scene, &context, (rh))
#define RD_O1(r) rtcOccluded1(scene, &context, (r))
#define RD_I8(v, rh) rtcIntersect8((v), scene, &context, (rh))
#define RD_O8(v, r) rtcOccluded8((v), scene, &context, (r))
#define RD_I16(v, rh) rtcIntersect16((v), scene, &context, (rh))
#define RD_O16(v, r) rtcOccluded16((v), scene, &context, (r))
#endif
    switch (query) {
    case RD_BENCH_INTERSECT1:
        for (size_t i = 0; i < n; i++) {
            struct RTCRayHit rh;
            rd_bench_ray(&rh.ray, f + RD_BENCH_STRIDE * i);
            rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
            RD_I1(&rh);
            hits += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
        }
        break;
    case RD_BENCH_OCCLUDED1:
        for (size_t i = 0; i < n; i++) {
            struct RTCRay r;
            rd_bench_ray(&r, f + RD_BENCH_STRIDE * i);
            RD_O1(&r);
            hits += r.tfar < 0.0f;
        }
        break;
    case RD_BENCH_INTERSECT8:
        RD_BENCH_INTERSECT_PACKETS(8, RTCRayHit8, RD_I8)
        break;
    case RD_BENCH_OCCLUDED8:
        RD_BENCH_OCCLUDED_PACKETS(8, RTCRay8, RD_O8)
        break;
    case RD_BENCH_INTERSECT16:
        RD_BENCH_INTERSECT_PACKETS(16, RTCRayHit16, RD_I16)
        break;
    case RD_BENCH_OCCLUDED16:
        RD_BENCH_OCCLUDED_PACKETS(16, RTCRay16, RD_O16)
        break;
    }
#undef RD_I1
#undef RD_O1
#undef RD_I8
#undef RD_O8
#undef RD_I16
#undef RD_O16
    return hits;
}

static void *rd_bench_work(void *arg) {
    rd_bench_worker *w = arg;
    rd_bench_job *job = w->job;
    /* Once per thread, as Embree recommends; the thread is ours and ends with the run. */
    RD_BENCH_SET_FTZ_DAZ();
    atomic_fetch_add(&job->ready, 1);
    while (!atomic_load(&job->go)) sched_yield();
    const double cpu0 = rd_bench_seconds(CLOCK_THREAD_CPUTIME_ID);
    uint64_t hits = 0;
    for (;;) {
        size_t task = atomic_fetch_add_explicit(&job->next_task, 1, memory_order_relaxed);
        if (task >= job->tasks) break;
        size_t first = (task % job->chunks_per_pass) * job->chunk;
        size_t n = job->ray_count - first < job->chunk ? job->ray_count - first : job->chunk;
        hits += rd_bench_task(job->scene, job->query, job->rays + RD_BENCH_STRIDE * first, n);
    }
    w->cpu_seconds = rd_bench_seconds(CLOCK_THREAD_CPUTIME_ID) - cpu0;
    w->hits = hits;
    return NULL;
}

int rd_bench_trace(rd_scene *scene, const float *rays, size_t ray_count, size_t repeat,
                   size_t chunk, int query, int threads, rd_bench_result *out) {
    if (!scene || !rays || !out || ray_count == 0 || chunk == 0 || threads < 1 || threads > 256 ||
        (query & ~RD_BENCH_COHERENT) < RD_BENCH_INTERSECT1 ||
        (query & ~RD_BENCH_COHERENT) > RD_BENCH_OCCLUDED16)
        return EINVAL;
    rd_bench_job job;
    job.scene = (RTCScene)scene;
    job.rays = rays;
    job.ray_count = ray_count;
    job.chunk = chunk;
    job.chunks_per_pass = (ray_count + chunk - 1) / chunk;
    job.tasks = job.chunks_per_pass * repeat;
    job.query = query;
    atomic_init(&job.next_task, 0);
    atomic_init(&job.ready, 0);
    atomic_init(&job.go, 0);
    rd_bench_worker *workers = calloc((size_t)threads, sizeof *workers);
    pthread_t *ids = calloc((size_t)threads, sizeof *ids);
    int rc = (!workers || !ids) ? ENOMEM : 0;
    int started = 0;
    for (; rc == 0 && started < threads; started++) {
        workers[started].job = &job;
        rc = pthread_create(&ids[started], NULL, rd_bench_work, &workers[started]);
        if (rc) break;
    }
    /* On failure the started workers find no work left once released. */
    if (rc) atomic_store(&job.next_task, job.tasks);
    /* The clock starts when every worker is ready, so thread start-up is not timed. */
    while (atomic_load(&job.ready) < started) sched_yield();
    const double wall0 = rd_bench_seconds(CLOCK_MONOTONIC);
    atomic_store(&job.go, 1);
    out->cpu_seconds = 0.0;
    out->hits = 0;
    for (int k = 0; k < started; k++) {
        pthread_join(ids[k], NULL);
        out->cpu_seconds += workers[k].cpu_seconds;
        out->hits += workers[k].hits;
    }
    out->wall_seconds = rd_bench_seconds(CLOCK_MONOTONIC) - wall0;
    free(workers);
    free(ids);
    return rc;
}
