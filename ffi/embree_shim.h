/* radiant's C shim over Embree 3 or 4.
 *
 * This header is the whole boundary that Rust sees (bindgen reads only this file). It does not
 * include Embree's headers: handles are opaque, rays and hits are the shim's own structs, so the
 * generated bindings are identical for Embree 3 and 4 and the version switch lives in
 * embree_shim.c alone. See ffi/README.md for why each function exists.
 */
#ifndef RD_EMBREE_SHIM_H
#define RD_EMBREE_SHIM_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Opaque handles: an RTCDevice and an RTCScene, never dereferenced outside the shim. */
typedef struct rd_device_s rd_device;
typedef struct rd_scene_s rd_scene;

/* Geometry id of "no hit" (Embree's RTC_INVALID_GEOMETRY_ID, a cast macro bindgen cannot see). */
#define RD_INVALID_ID 0xFFFFFFFFu

/* Build quality (maps to RTC_BUILD_QUALITY_LOW/MEDIUM/HIGH). */
#define RD_QUALITY_LOW 0
#define RD_QUALITY_MEDIUM 1
#define RD_QUALITY_HIGH 2

/* The ray and hit structs are Embree's own layouts, field for field (RTCRay, RTCHit, RTCRayHit and
 * their 8-wide forms; embree_shim.c checks every offset with _Static_assert), so the caller fills
 * them once and the shim hands the pointer to Embree without copying. They carry one instance
 * level (RTC_MAX_INSTANCE_LEVEL_COUNT == 1, asserted) and room for Embree 4's instPrimID, present
 * when Embree is built with RTC_GEOMETRY_INSTANCE_ARRAY: so each struct is at least as large as
 * Embree's in either major, with Embree's fields at Embree's offsets.
 *
 * Fields the caller must set for every query: org, tnear, dir, tfar (the segment
 * org + t*dir, t in [tnear, tfar]); time = 0; mask = 0xFFFFFFFF (ray masks are compiled into
 * Debian's Embree: a zero mask hits nothing); id = 0; flags = 0; for closest-hit queries
 * hit.geom_id = hit.inst_id = RD_INVALID_ID. Embree writes only tfar and the hit fields. */

/* RTCRay: 48 bytes, 16-byte aligned. */
typedef struct __attribute__((aligned(16))) rd_ray {
    float org_x, org_y, org_z, tnear;
    float dir_x, dir_y, dir_z, time;
    float tfar;
    uint32_t mask, id, flags;
} rd_ray;

/* RTCHit: Embree's unnormalised geometric normal, barycentrics, ids; geom_id == RD_INVALID_ID
 * means no hit. inst_prim_id is Embree 4's instPrimID where it exists, unused padding
 * otherwise. 48 bytes, 16-byte aligned. */
typedef struct __attribute__((aligned(16))) rd_hit {
    float ng_x, ng_y, ng_z, u, v;
    uint32_t prim_id, geom_id, inst_id, inst_prim_id;
} rd_hit;

/* RTCRayHit. After a hit, ray.tfar is the hit distance. */
typedef struct rd_rayhit {
    rd_ray ray;
    rd_hit hit;
} rd_rayhit;

/* RTCRay8: eight rays in structure-of-arrays form, the layout Embree's 8-wide kernels read.
 * A lane with tnear > tfar (or NaN) is inactive: not traced, left as it is. 32-byte aligned. */
typedef struct __attribute__((aligned(32))) rd_ray8 {
    float org_x[8], org_y[8], org_z[8], tnear[8];
    float dir_x[8], dir_y[8], dir_z[8], time[8];
    float tfar[8];
    uint32_t mask[8], id[8], flags[8];
} rd_ray8;

/* RTCHit8 (inst_prim_id as in rd_hit). */
typedef struct __attribute__((aligned(32))) rd_hit8 {
    float ng_x[8], ng_y[8], ng_z[8], u[8], v[8];
    uint32_t prim_id[8], geom_id[8], inst_id[8], inst_prim_id[8];
} rd_hit8;

/* RTCRayHit8. */
typedef struct rd_rayhit8 {
    rd_ray8 ray;
    rd_hit8 hit;
} rd_rayhit8;

/* RTCRay16, RTCHit16, RTCRayHit16: the 16-wide forms, as the 8-wide ones. 64-byte aligned. */
typedef struct __attribute__((aligned(64))) rd_ray16 {
    float org_x[16], org_y[16], org_z[16], tnear[16];
    float dir_x[16], dir_y[16], dir_z[16], time[16];
    float tfar[16];
    uint32_t mask[16], id[16], flags[16];
} rd_ray16;

typedef struct __attribute__((aligned(64))) rd_hit16 {
    float ng_x[16], ng_y[16], ng_z[16], u[16], v[16];
    uint32_t prim_id[16], geom_id[16], inst_id[16], inst_prim_id[16];
} rd_hit16;

typedef struct rd_rayhit16 {
    rd_ray16 ray;
    rd_hit16 hit;
} rd_rayhit16;

/* What the loaded Embree library was built with (rtcGetDeviceProperty). */
typedef struct rd_device_properties {
    int64_t version;                   /* e.g. 31305 */
    int64_t native_ray8_supported;
    int64_t ray_mask_supported;
    int64_t backface_culling_enabled;
    int64_t filter_function_supported;
    int64_t ignore_invalid_rays_enabled;
    int64_t tasking_system;            /* 0 internal, 1 TBB, 2 PPL */
} rd_device_properties;

/* Embree major version of the headers the shim was compiled against (RTC_VERSION_MAJOR). */
int rd_header_version_major(void);

/* The first Embree error raised on the calling thread by the latest shim build call (device,
 * properties, scene, geometry, commit; each starts a fresh record): returns its RTCError code
 * (0 = none) and copies its message (NUL-terminated, possibly truncated, possibly empty) into
 * buf[0..len). Clears the record. Queries never touch it. */
int rd_take_error(char *buf, size_t len);

/* Embree's name for an RTCError code, e.g. "RTC_ERROR_INVALID_ARGUMENT" (static string). */
const char *rd_error_name(int code);

/* A new device for `config` (NUL-terminated, e.g. "threads=2"), with the recording error callback
 * installed. NULL on failure; then rd_take_error reports the code Embree gave. */
rd_device *rd_device_new(const char *config);
void rd_device_release(rd_device *device);
void rd_device_get_properties(rd_device *device, rd_device_properties *out);

/* A new, empty scene. NULL on failure (see rd_take_error). */
rd_scene *rd_scene_new(rd_device *device);
void rd_scene_release(rd_scene *scene);

/* Adds a triangle mesh: `positions` holds vertex_count xyz triples, `indices` triangle_count
 * index triples. Embree allocates (and pads) both buffers; the data is copied. Geometry mask is
 * set to all ones. Returns the RTCError code (0 on success) and the geometry id in *geom_id. */
int rd_scene_add_triangles(rd_device *device, rd_scene *scene, const float *positions,
                           size_t vertex_count, const uint32_t *indices, size_t triangle_count,
                           uint32_t *geom_id);

/* Sets quality and the robust flag, then builds. Returns the RTCError code (0 on success). */
int rd_scene_commit(rd_device *device, rd_scene *scene, int quality, bool robust);

/* Closest hit of one ray (rtcIntersect1 on `rayhit` itself): true on a hit, and then
 * rayhit->ray.tfar and rayhit->hit are Embree's answer. Runs in the caller's float environment:
 * MXCSR is neither read nor written (see embree_shim.c, and -DRD_FTZ_DAZ_SINGLE). */
bool rd_intersect1(rd_scene *scene, rd_rayhit *rayhit);

/* True when anything blocks the segment (rtcOccluded1; Embree sets ray->tfar = -inf then).
 * Float environment as in rd_intersect1. */
bool rd_occluded1(rd_scene *scene, rd_ray *ray);

/* Closest hits of `count` packets, in place (rtcIntersect8, lanes with tnear <= tfar active).
 * `coherent` passes Embree's coherence hint. FTZ/DAZ are set for the call and the caller's MXCSR
 * is restored before returning. */
void rd_intersect8(rd_scene *scene, rd_rayhit8 *packets, size_t count, bool coherent);

/* Occlusion of `count` packets, in place (rtcOccluded8): an active lane is occluded iff its
 * tfar is -inf afterwards; inactive lanes are untouched. */
void rd_occluded8(rd_scene *scene, rd_ray8 *packets, size_t count, bool coherent);

/* One 16-wide packet's closest hits / occlusion, as rd_intersect8 / rd_occluded8 (the
 * occlusion query incoherent: a path tracer's shadow segments). */
void rd_intersect16(rd_scene *scene, rd_rayhit16 *packet, bool coherent);
void rd_occluded16(rd_scene *scene, rd_ray16 *packet);

#ifdef __cplusplus
}
#endif

#endif /* RD_EMBREE_SHIM_H */
