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

/* --- Layout checks: the shim's structs are its own, but their alignment is what Rust relies on,
 * and the Embree structs copied field by field are checked so a header change fails the build. */
_Static_assert(sizeof(rd_ray) == 32 && _Alignof(rd_ray) == 16, "rd_ray layout");
_Static_assert(offsetof(rd_ray, tnear) == 12 && offsetof(rd_ray, dir) == 16 &&
                   offsetof(rd_ray, tfar) == 28,
               "rd_ray offsets");
_Static_assert(sizeof(rd_hit) == 32 && _Alignof(rd_hit) == 16, "rd_hit layout");
_Static_assert(offsetof(rd_hit, t) == 12 && offsetof(rd_hit, prim_id) == 24 &&
                   offsetof(rd_hit, geom_id) == 28,
               "rd_hit offsets");
_Static_assert(sizeof(struct RTCRay) == 48 && offsetof(struct RTCRay, tfar) == 32 &&
                   offsetof(struct RTCRay, mask) == 36,
               "RTCRay layout as documented");
_Static_assert(offsetof(struct RTCRayHit, hit) == 48 && offsetof(struct RTCHit, primID) == 20 &&
                   offsetof(struct RTCHit, geomID) == 24,
               "RTCRayHit layout as documented");
_Static_assert(_Alignof(struct RTCRayHit8) == 32 && _Alignof(struct RTCRay8) == 32,
               "8-wide packets are 32-byte aligned");
_Static_assert(sizeof(rd_ray8) == 256 && _Alignof(rd_ray8) == 32 && offsetof(rd_ray8, tfar) == 224,
               "rd_ray8 layout");
_Static_assert(sizeof(rd_hit8) == 256 && _Alignof(rd_hit8) == 32 &&
                   offsetof(rd_hit8, geom_id) == 224,
               "rd_hit8 layout");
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

/* --- Float environment. Embree asks for flush-to-zero and denormals-are-zero on every thread
 * that traces. We set them around each query and restore the caller's MXCSR, so Rust code never
 * runs in a changed float environment (which Rust treats as undefined behaviour). The write is
 * skipped when the bits are already set (e.g. on TBB threads). RD_KEEP_MXCSR (a -D flag) turns
 * the switch off, only to measure its cost. */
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

/* --- Queries. */
static inline void rd_fill_ray(struct RTCRay *r, const rd_ray *ray) {
    r->org_x = ray->org[0];
    r->org_y = ray->org[1];
    r->org_z = ray->org[2];
    r->tnear = ray->tnear;
    r->dir_x = ray->dir[0];
    r->dir_y = ray->dir[1];
    r->dir_z = ray->dir[2];
    r->time = 0.0f;
    r->tfar = ray->tfar;
    /* Ray masking is compiled into Debian's Embree: a zero mask would hit nothing. */
    r->mask = 0xFFFFFFFFu;
    r->id = 0;
    r->flags = 0;
}

#if RTC_VERSION_MAJOR >= 4
#define RD_QUERY_FLAGS(coherent) ((coherent) ? RTC_RAY_QUERY_FLAG_COHERENT : RTC_RAY_QUERY_FLAG_INCOHERENT)
#else
#define RD_QUERY_FLAGS(coherent) \
    ((coherent) ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT)
#endif

static inline void rd_intersect1_raw(RTCScene scene, struct RTCRayHit *rh) {
#if RTC_VERSION_MAJOR >= 4
    struct RTCIntersectArguments args;
    rtcInitIntersectArguments(&args);
    rtcIntersect1(scene, rh, &args);
#else
    struct RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    rtcIntersect1(scene, &context, rh);
#endif
}

bool rd_intersect1(rd_scene *scene, const rd_ray *ray, rd_hit *hit) {
    struct RTCRayHit rh;
    rd_fill_ray(&rh.ray, ray);
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    RD_FLOAT_ENV_ENTER;
    rd_intersect1_raw((RTCScene)scene, &rh);
    RD_FLOAT_ENV_LEAVE;
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
    hit->ng[0] = rh.hit.Ng_x;
    hit->ng[1] = rh.hit.Ng_y;
    hit->ng[2] = rh.hit.Ng_z;
    hit->t = rh.ray.tfar;
    hit->u = rh.hit.u;
    hit->v = rh.hit.v;
    hit->prim_id = rh.hit.primID;
    hit->geom_id = rh.hit.geomID;
    return true;
}

bool rd_occluded1(rd_scene *scene, const rd_ray *ray) {
    struct RTCRay r;
    rd_fill_ray(&r, ray);
    RD_FLOAT_ENV_ENTER;
#if RTC_VERSION_MAJOR >= 4
    struct RTCOccludedArguments args;
    rtcInitOccludedArguments(&args);
    rtcOccluded1((RTCScene)scene, &r, &args);
#else
    struct RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    rtcOccluded1((RTCScene)scene, &context, &r);
#endif
    RD_FLOAT_ENV_LEAVE;
    /* Embree marks an occluded ray by tfar = -inf. */
    return r.tfar < 0.0f;
}

/* Copies a shim packet into Embree's: whole 8-float arrays (vectorised by the compiler), the
 * fields the shim does not expose set to their neutral values, and the active-lane mask. */
static inline void rd_fill_ray8(struct RTCRay8 *r, int valid[8], const rd_ray8 *p) {
    for (int i = 0; i < 8; i++) {
        r->org_x[i] = p->org_x[i];
        r->org_y[i] = p->org_y[i];
        r->org_z[i] = p->org_z[i];
        r->tnear[i] = p->tnear[i];
        r->dir_x[i] = p->dir_x[i];
        r->dir_y[i] = p->dir_y[i];
        r->dir_z[i] = p->dir_z[i];
        r->time[i] = 0.0f;
        r->tfar[i] = p->tfar[i];
        r->mask[i] = 0xFFFFFFFFu;
        r->id[i] = 0;
        r->flags[i] = 0;
        valid[i] = p->tnear[i] <= p->tfar[i] ? -1 : 0;
    }
}

void rd_intersect8(rd_scene *scene, const rd_ray8 *packets, rd_hit8 *hits, size_t count,
                   bool coherent) {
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
        struct RTCRayHit8 rh;
        _Alignas(32) int valid[8];
        rd_fill_ray8(&rh.ray, valid, &packets[p]);
        for (int i = 0; i < 8; i++) {
            rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
            rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
        }
#if RTC_VERSION_MAJOR >= 4
        rtcIntersect8(valid, s, &rh, &args);
#else
        rtcIntersect8(valid, s, &context, &rh);
#endif
        rd_hit8 *h = &hits[p];
        for (int i = 0; i < 8; i++) {
            h->ng_x[i] = rh.hit.Ng_x[i];
            h->ng_y[i] = rh.hit.Ng_y[i];
            h->ng_z[i] = rh.hit.Ng_z[i];
            h->t[i] = rh.ray.tfar[i];
            h->u[i] = rh.hit.u[i];
            h->v[i] = rh.hit.v[i];
            h->prim_id[i] = rh.hit.primID[i];
            h->geom_id[i] = rh.hit.geomID[i];
        }
    }
    RD_FLOAT_ENV_LEAVE;
}

void rd_occluded8(rd_scene *scene, const rd_ray8 *packets, bool *occluded, size_t count,
                  bool coherent) {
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
        struct RTCRay8 r;
        _Alignas(32) int valid[8];
        rd_fill_ray8(&r, valid, &packets[p]);
#if RTC_VERSION_MAJOR >= 4
        rtcOccluded8(valid, s, &r, &args);
#else
        rtcOccluded8(valid, s, &context, &r);
#endif
        /* Embree sets tfar = -inf on occluded active lanes; inactive lanes keep their input. */
        for (int i = 0; i < 8; i++) occluded[8 * p + i] = valid[i] != 0 && r.tfar[i] < 0.0f;
    }
    RD_FLOAT_ENV_LEAVE;
}
