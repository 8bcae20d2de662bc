/* radiant's C shim over Embree 3 or 4: see embree_shim.h for the contract, README.md for why.
 *
 * The only file that includes Embree's headers. The major version comes from the header itself
 * (RTC_VERSION_MAJOR in rtcore_config.h); build.rs only says which include directory
 * (embree3/ or embree4/) to use, through RD_EMBREE4.
 */
#include "embree_shim.h"

#ifdef RD_EMBREE4
#include <embree4/rtcore.h>
#else
#include <embree3/rtcore.h>
#endif

#include <string.h>

#if defined(__SSE__) || defined(__x86_64__)
#include <xmmintrin.h>
#define RD_HAVE_MXCSR 1
#else
#define RD_HAVE_MXCSR 0
#endif

/* --- Layout checks: the shim's ray and hit structs are handed to Embree as Embree's own, so every
 * field must sit at Embree's offset and each struct must be at least as large as Embree's (a
 * header change then fails the build instead of corrupting memory). */
#define RD_SAME_FIELD(ours, f, theirs, g) (offsetof(ours, f) == offsetof(struct theirs, g))
_Static_assert(RTC_MAX_INSTANCE_LEVEL_COUNT == 1, "one instance level in rd_hit");
/* The same layout checks serve the 1-, 8- and 16-wide structs. */
#define RD_RAY_FIELDS_MATCH(ours, theirs)                                                          \
    (RD_SAME_FIELD(ours, org_x, theirs, org_x) && RD_SAME_FIELD(ours, org_y, theirs, org_y) &&     \
     RD_SAME_FIELD(ours, org_z, theirs, org_z) && RD_SAME_FIELD(ours, tnear, theirs, tnear) &&     \
     RD_SAME_FIELD(ours, dir_x, theirs, dir_x) && RD_SAME_FIELD(ours, dir_y, theirs, dir_y) &&     \
     RD_SAME_FIELD(ours, dir_z, theirs, dir_z) && RD_SAME_FIELD(ours, time, theirs, time) &&       \
     RD_SAME_FIELD(ours, tfar, theirs, tfar) && RD_SAME_FIELD(ours, mask, theirs, mask) &&         \
     RD_SAME_FIELD(ours, id, theirs, id) && RD_SAME_FIELD(ours, flags, theirs, flags))
#define RD_HIT_FIELDS_MATCH(ours, theirs)                                                          \
    (RD_SAME_FIELD(ours, ng_x, theirs, Ng_x) && RD_SAME_FIELD(ours, ng_y, theirs, Ng_y) &&         \
     RD_SAME_FIELD(ours, ng_z, theirs, Ng_z) && RD_SAME_FIELD(ours, u, theirs, u) &&               \
     RD_SAME_FIELD(ours, v, theirs, v) && RD_SAME_FIELD(ours, prim_id, theirs, primID) &&          \
     RD_SAME_FIELD(ours, geom_id, theirs, geomID) && RD_SAME_FIELD(ours, inst_id, theirs, instID))
#define RD_CHECK_LAYOUTS(OR, OH, ORH, TR, TH, TRH)                                       \
    _Static_assert(sizeof(OR) == sizeof(struct TR) && _Alignof(OR) == _Alignof(struct TR),    \
                   #OR " is " #TR);                                                              \
    _Static_assert(RD_RAY_FIELDS_MATCH(OR, TR), #OR " fields at " #TR " offsets");           \
    _Static_assert(sizeof(OH) >= sizeof(struct TH) && _Alignof(OH) == _Alignof(struct TH),    \
                   #OH " holds an " #TH);                                                        \
    _Static_assert(RD_HIT_FIELDS_MATCH(OH, TH), #OH " fields at " #TH " offsets");           \
    _Static_assert(sizeof(ORH) >= sizeof(struct TRH) &&                                      \
                       _Alignof(ORH) == _Alignof(struct TRH) &&                              \
                       RD_SAME_FIELD(ORH, ray, TRH, ray) && RD_SAME_FIELD(ORH, hit, TRH, hit), \
                   #ORH " holds an " #TRH)
RD_CHECK_LAYOUTS(rd_ray, rd_hit, rd_rayhit, RTCRay, RTCHit, RTCRayHit);
RD_CHECK_LAYOUTS(rd_ray8, rd_hit8, rd_rayhit8, RTCRay8, RTCHit8, RTCRayHit8);
RD_CHECK_LAYOUTS(rd_ray16, rd_hit16, rd_rayhit16, RTCRay16, RTCHit16, RTCRayHit16);
#if defined(RTC_GEOMETRY_INSTANCE_ARRAY)
_Static_assert(RD_SAME_FIELD(rd_hit, inst_prim_id, RTCHit, instPrimID) &&
                   RD_SAME_FIELD(rd_hit8, inst_prim_id, RTCHit8, instPrimID) &&
                   RD_SAME_FIELD(rd_hit16, inst_prim_id, RTCHit16, instPrimID),
               "inst_prim_id at Embree 4's instPrimID");
#endif
_Static_assert(RTC_INVALID_GEOMETRY_ID == RD_INVALID_ID, "invalid geometry id");
_Static_assert(RTC_BUILD_QUALITY_LOW == RD_QUALITY_LOW && RTC_BUILD_QUALITY_MEDIUM == RD_QUALITY_MEDIUM &&
                   RTC_BUILD_QUALITY_HIGH == RD_QUALITY_HIGH,
               "build quality values");

/* --- Errors. Embree reports an error on the thread whose API call raised it (the callback runs
 * inside that call), so a thread-local record read right after each build call on the same thread
 * is exact, and needs no lock. The callback only copies: it must never unwind or longjmp across
 * Embree's C++ frames. */
#define RD_MESSAGE_LEN 512
static _Thread_local struct {
    int code;
    char message[RD_MESSAGE_LEN];
} rd_last_error;

static void rd_record_error(void *user, enum RTCError code, const char *message) {
    (void)user;
    if (code == RTC_ERROR_NONE) return;
    /* Keep the first error of a sequence of calls: later ones are usually its consequences. */
    if (rd_last_error.code != 0) return;
    rd_last_error.code = (int)code;
    if (message) {
        strncpy(rd_last_error.message, message, RD_MESSAGE_LEN - 1);
        rd_last_error.message[RD_MESSAGE_LEN - 1] = '\0';
    } else {
        rd_last_error.message[0] = '\0';
    }
}

/* Records a code that came without a callback (rtcGetDeviceError), keeping any message. */
static void rd_note_code(int code) {
    if (code != 0 && rd_last_error.code == 0) {
        rd_last_error.code = code;
        rd_last_error.message[0] = '\0';
    }
}

/* Every build call starts a fresh record, so an error reported after it belongs to it. */
static void rd_clear_error(void) {
    rd_last_error.code = 0;
    rd_last_error.message[0] = '\0';
}

int rd_header_version_major(void) { return RTC_VERSION_MAJOR; }

int rd_take_error(char *buf, size_t len) {
    int code = rd_last_error.code;
    if (buf && len > 0) {
        strncpy(buf, rd_last_error.message, len - 1);
        buf[len - 1] = '\0';
    }
    rd_last_error.code = 0;
    rd_last_error.message[0] = '\0';
    return code;
}

const char *rd_error_name(int code) {
    switch (code) {
    case RTC_ERROR_NONE: return "RTC_ERROR_NONE";
    case RTC_ERROR_UNKNOWN: return "RTC_ERROR_UNKNOWN";
    case RTC_ERROR_INVALID_ARGUMENT: return "RTC_ERROR_INVALID_ARGUMENT";
    case RTC_ERROR_INVALID_OPERATION: return "RTC_ERROR_INVALID_OPERATION";
    case RTC_ERROR_OUT_OF_MEMORY: return "RTC_ERROR_OUT_OF_MEMORY";
    case RTC_ERROR_UNSUPPORTED_CPU: return "RTC_ERROR_UNSUPPORTED_CPU";
    case RTC_ERROR_CANCELLED: return "RTC_ERROR_CANCELLED";
    default: return "unknown RTCError code";
    }
}

/* --- Device. */
rd_device *rd_device_new(const char *config) {
    rd_clear_error();
    RTCDevice device = rtcNewDevice(config);
    if (!device) {
        /* A failed rtcNewDevice never reaches a callback: the code is kept for the NULL device. */
        rd_note_code((int)rtcGetDeviceError(NULL));
        if (rd_last_error.code == 0) rd_last_error.code = RTC_ERROR_UNKNOWN;
#if RTC_VERSION >= 40303
        const char *message = rtcGetDeviceLastErrorMessage(NULL);
        if (message) {
            strncpy(rd_last_error.message, message, RD_MESSAGE_LEN - 1);
            rd_last_error.message[RD_MESSAGE_LEN - 1] = '\0';
        }
#endif
        return NULL;
    }
    rtcSetDeviceErrorFunction(device, rd_record_error, NULL);
    return (rd_device *)device;
}

void rd_device_release(rd_device *device) {
    if (device) rtcReleaseDevice((RTCDevice)device);
}

void rd_device_get_properties(rd_device *device, rd_device_properties *out) {
    RTCDevice d = (RTCDevice)device;
    rd_clear_error();
    out->version = rtcGetDeviceProperty(d, RTC_DEVICE_PROPERTY_VERSION);
    out->native_ray8_supported = rtcGetDeviceProperty(d, RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED);
    out->ray_mask_supported = rtcGetDeviceProperty(d, RTC_DEVICE_PROPERTY_RAY_MASK_SUPPORTED);
    out->backface_culling_enabled =
        rtcGetDeviceProperty(d, RTC_DEVICE_PROPERTY_BACKFACE_CULLING_ENABLED);
    out->filter_function_supported =
        rtcGetDeviceProperty(d, RTC_DEVICE_PROPERTY_FILTER_FUNCTION_SUPPORTED);
    out->ignore_invalid_rays_enabled =
        rtcGetDeviceProperty(d, RTC_DEVICE_PROPERTY_IGNORE_INVALID_RAYS_ENABLED);
    out->tasking_system = rtcGetDeviceProperty(d, RTC_DEVICE_PROPERTY_TASKING_SYSTEM);
    rd_note_code((int)rtcGetDeviceError(d));
}

/* --- Scene building. */
rd_scene *rd_scene_new(rd_device *device) {
    rd_clear_error();
    RTCScene scene = rtcNewScene((RTCDevice)device);
    rd_note_code((int)rtcGetDeviceError((RTCDevice)device));
    return (rd_scene *)scene;
}

void rd_scene_release(rd_scene *scene) {
    if (scene) rtcReleaseScene((RTCScene)scene);
}

int rd_scene_add_triangles(rd_device *device, rd_scene *scene, const float *positions,
                           size_t vertex_count, const uint32_t *indices, size_t triangle_count,
                           uint32_t *geom_id) {
    RTCDevice d = (RTCDevice)device;
    rd_clear_error();
    *geom_id = RD_INVALID_ID;
    RTCGeometry geometry = rtcNewGeometry(d, RTC_GEOMETRY_TYPE_TRIANGLE);
    if (!geometry) {
        rd_note_code((int)rtcGetDeviceError(d));
        return rd_last_error.code ? rd_last_error.code : RTC_ERROR_UNKNOWN;
    }
    /* Embree-owned buffers: Embree pads a vertex buffer so its last element can be read with a
     * 16-byte load, and the data lives as long as the geometry, whatever Rust does next. */
    float *vertices = (float *)rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0,
                                                       RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                       vertex_count);
    uint32_t *triangles = (uint32_t *)rtcSetNewGeometryBuffer(
        geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), triangle_count);
    if (vertices && triangles) {
        memcpy(vertices, positions, vertex_count * 3 * sizeof(float));
        memcpy(triangles, indices, triangle_count * 3 * sizeof(uint32_t));
        /* Embree 4 defaults the geometry mask to 0x1; our rays carry all ones, so make the
         * geometry match every ray in both majors. */
        rtcSetGeometryMask(geometry, 0xFFFFFFFFu);
        rtcCommitGeometry(geometry);
        *geom_id = rtcAttachGeometry((RTCScene)scene, geometry);
    }
    /* The scene holds its own reference after attaching. */
    rtcReleaseGeometry(geometry);
    rd_note_code((int)rtcGetDeviceError(d));
    if (rd_last_error.code) *geom_id = RD_INVALID_ID;
    return rd_last_error.code;
}

int rd_scene_commit(rd_device *device, rd_scene *scene, int quality, bool robust) {
    RTCScene s = (RTCScene)scene;
    rd_clear_error();
    rtcSetSceneFlags(s, robust ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_NONE);
    rtcSetSceneBuildQuality(s, (enum RTCBuildQuality)quality);
    rtcCommitScene(s);
    rd_note_code((int)rtcGetDeviceError((RTCDevice)device));
    return rd_last_error.code;
}

/* --- Float environment. Embree recommends flush-to-zero and denormals-are-zero on every thread
 * that traces, for speed (denormal operands take slow microcode paths); results differ only where
 * denormals occur. Changing MXCSR under Rust code is undefined behaviour, so the shim never leaves
 * it changed. Packet calls save MXCSR, set FTZ/DAZ and restore it: once per call of up to 256 rays
 * (the write is skipped when the bits are already set). Single-ray calls leave MXCSR alone: there
 * the two MXCSR writes are a serialising stall per ray that costs more than the denormals it would
 * save (Embree's triangle tests produce denormals only for coordinates below about 1e-13). In the
 * renderer's path tracer (Cornell box 256^2, 2 threads, AMD EPYC) rd_intersect1 and rd_occluded1
 * held 8.9 % of perf's samples, half of rd_intersect1's on the instructions right after the two
 * MXCSR accesses. Without them alone, alternating runs were between 3 % slower and 5 % faster;
 * together with the inlined hit records, 7-15 % faster (docs/performance.md, "Thirteenth round").
 * -DRD_FTZ_DAZ_SINGLE switches them back on and -DRD_KEEP_MXCSR switches nothing (both through
 * CFLAGS, only to re-measure). */
#if RD_HAVE_MXCSR && !defined(RD_KEEP_MXCSR)
#define RD_FTZ_DAZ 0x8040u
#define RD_FLOAT_ENV_ENTER                                   \
    const unsigned rd_saved_csr = _mm_getcsr();              \
    const int rd_set_csr = (rd_saved_csr & RD_FTZ_DAZ) != RD_FTZ_DAZ; \
    if (rd_set_csr) _mm_setcsr(rd_saved_csr | RD_FTZ_DAZ)
#define RD_FLOAT_ENV_LEAVE \
    if (rd_set_csr) _mm_setcsr(rd_saved_csr)
#else
#define RD_FLOAT_ENV_ENTER ((void)0)
#define RD_FLOAT_ENV_LEAVE ((void)0)
#endif
#ifdef RD_FTZ_DAZ_SINGLE
#define RD_SINGLE_ENV_ENTER RD_FLOAT_ENV_ENTER
#define RD_SINGLE_ENV_LEAVE RD_FLOAT_ENV_LEAVE
#else
#define RD_SINGLE_ENV_ENTER ((void)0)
#define RD_SINGLE_ENV_LEAVE ((void)0)
#endif

/* --- Queries. The caller's structs are Embree's (see the layout checks above): no copies. */
#if RTC_VERSION_MAJOR >= 4
#define RD_QUERY_FLAGS(coherent) ((coherent) ? RTC_RAY_QUERY_FLAG_COHERENT : RTC_RAY_QUERY_FLAG_INCOHERENT)
#else
#define RD_QUERY_FLAGS(coherent) \
    ((coherent) ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT)
#endif

bool rd_intersect1(rd_scene *scene, rd_rayhit *rayhit) {
    struct RTCRayHit *rh = (struct RTCRayHit *)rayhit;
    RD_SINGLE_ENV_ENTER;
#if RTC_VERSION_MAJOR >= 4
    struct RTCIntersectArguments args;
    rtcInitIntersectArguments(&args);
    rtcIntersect1((RTCScene)scene, rh, &args);
#else
    struct RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    rtcIntersect1((RTCScene)scene, &context, rh);
#endif
    RD_SINGLE_ENV_LEAVE;
    return rh->hit.geomID != RTC_INVALID_GEOMETRY_ID;
}

bool rd_occluded1(rd_scene *scene, rd_ray *ray) {
    struct RTCRay *r = (struct RTCRay *)ray;
    RD_SINGLE_ENV_ENTER;
#if RTC_VERSION_MAJOR >= 4
    struct RTCOccludedArguments args;
    rtcInitOccludedArguments(&args);
    rtcOccluded1((RTCScene)scene, r, &args);
#else
    struct RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    rtcOccluded1((RTCScene)scene, &context, r);
#endif
    RD_SINGLE_ENV_LEAVE;
    /* Embree marks an occluded ray by tfar = -inf. */
    return r->tfar < 0.0f;
}

/* Active lanes (tnear <= tfar; false for NaN) as Embree's valid mask. */
static inline void rd_valid8(int valid[8], const rd_ray8 *p) {
    for (int i = 0; i < 8; i++) valid[i] = p->tnear[i] <= p->tfar[i] ? -1 : 0;
}

void rd_intersect8(rd_scene *scene, rd_rayhit8 *packets, size_t count, bool coherent) {
    RTCScene s = (RTCScene)scene;
#if RTC_VERSION_MAJOR >= 4
    struct RTCIntersectArguments args;
    rtcInitIntersectArguments(&args);
    args.flags = RD_QUERY_FLAGS(coherent);
#else
    struct RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RD_QUERY_FLAGS(coherent);
#endif
    RD_FLOAT_ENV_ENTER;
    for (size_t p = 0; p < count; p++) {
        _Alignas(32) int valid[8];
        rd_valid8(valid, &packets[p].ray);
        struct RTCRayHit8 *rh = (struct RTCRayHit8 *)&packets[p];
#if RTC_VERSION_MAJOR >= 4
        rtcIntersect8(valid, s, rh, &args);
#else
        rtcIntersect8(valid, s, &context, rh);
#endif
    }
    RD_FLOAT_ENV_LEAVE;
}

void rd_occluded8(rd_scene *scene, rd_ray8 *packets, size_t count, bool coherent) {
    RTCScene s = (RTCScene)scene;
#if RTC_VERSION_MAJOR >= 4
    struct RTCOccludedArguments args;
    rtcInitOccludedArguments(&args);
    args.flags = RD_QUERY_FLAGS(coherent);
#else
    struct RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RD_QUERY_FLAGS(coherent);
#endif
    RD_FLOAT_ENV_ENTER;
    for (size_t p = 0; p < count; p++) {
        _Alignas(32) int valid[8];
        rd_valid8(valid, &packets[p]);
        struct RTCRay8 *r = (struct RTCRay8 *)&packets[p];
#if RTC_VERSION_MAJOR >= 4
        rtcOccluded8(valid, s, r, &args);
#else
        rtcOccluded8(valid, s, &context, r);
#endif
    }
    RD_FLOAT_ENV_LEAVE;
}

static inline void rd_valid16(int valid[16], const rd_ray16 *p) {
    for (int i = 0; i < 16; i++) valid[i] = p->tnear[i] <= p->tfar[i] ? -1 : 0;
}

void rd_intersect16(rd_scene *scene, rd_rayhit16 *packet, bool coherent) {
    RTCScene s = (RTCScene)scene;
    _Alignas(64) int valid[16];
    rd_valid16(valid, &packet->ray);
    struct RTCRayHit16 *rh = (struct RTCRayHit16 *)packet;
#if RTC_VERSION_MAJOR >= 4
    struct RTCIntersectArguments args;
    rtcInitIntersectArguments(&args);
    args.flags = RD_QUERY_FLAGS(coherent);
    RD_FLOAT_ENV_ENTER;
    rtcIntersect16(valid, s, rh, &args);
#else
    struct RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RD_QUERY_FLAGS(coherent);
    RD_FLOAT_ENV_ENTER;
    rtcIntersect16(valid, s, &context, rh);
#endif
    RD_FLOAT_ENV_LEAVE;
}

void rd_occluded16(rd_scene *scene, rd_ray16 *packet) {
    RTCScene s = (RTCScene)scene;
    _Alignas(64) int valid[16];
    rd_valid16(valid, packet);
    struct RTCRay16 *r = (struct RTCRay16 *)packet;
#if RTC_VERSION_MAJOR >= 4
    struct RTCOccludedArguments args;
    rtcInitOccludedArguments(&args);
    args.flags = RD_QUERY_FLAGS(false);
    RD_FLOAT_ENV_ENTER;
    rtcOccluded16(valid, s, r, &args);
#else
    struct RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RD_QUERY_FLAGS(false);
    RD_FLOAT_ENV_ENTER;
    rtcOccluded16(valid, s, &context, r);
#endif
    RD_FLOAT_ENV_LEAVE;
}
