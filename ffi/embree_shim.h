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

/* A ray segment org + t*dir, t in [tnear, tfar]. 32 bytes, 16-byte aligned, in both Embree
 * majors. */
typedef struct __attribute__((aligned(16))) rd_ray {
    float org[3];
    float tnear;
    float dir[3];
    float tfar;
} rd_ray;

/* Closest hit: distance, barycentrics, Embree's unnormalised geometric normal, ids.
 * geom_id == RD_INVALID_ID means no hit. 32 bytes, 16-byte aligned. */
typedef struct __attribute__((aligned(16))) rd_hit {
    float ng[3];
    float t;
    float u;
    float v;
    uint32_t prim_id;
    uint32_t geom_id;
} rd_hit;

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

/* Closest hit of one ray; returns true and fills *hit on a hit, false (hit untouched) on a miss.
 * FTZ/DAZ are set for the query and the caller's MXCSR is restored afterwards. */
bool rd_intersect1(rd_scene *scene, const rd_ray *ray, rd_hit *hit);

/* True when anything blocks the segment. Same float-environment handling as rd_intersect1. */
bool rd_occluded1(rd_scene *scene, const rd_ray *ray);

/* Eight rays in structure-of-arrays form, the layout Embree's 8-wide kernels read; the caller
 * transposes while converting its own rays, so the shim only copies whole arrays. A lane with
 * tnear > tfar (or NaN) is inactive: not traced, reported as a miss / not occluded. */
typedef struct __attribute__((aligned(32))) rd_ray8 {
    float org_x[8];
    float org_y[8];
    float org_z[8];
    float tnear[8];
    float dir_x[8];
    float dir_y[8];
    float dir_z[8];
    float tfar[8];
} rd_ray8;

/* Eight closest hits; geom_id[i] == RD_INVALID_ID for a miss or an inactive lane (the other
 * fields of such a lane are unspecified). */
typedef struct __attribute__((aligned(32))) rd_hit8 {
    float ng_x[8];
    float ng_y[8];
    float ng_z[8];
    float t[8];
    float u[8];
    float v[8];
    uint32_t prim_id[8];
    uint32_t geom_id[8];
} rd_hit8;

/* Closest hits of `count` packets (rtcIntersect8). `coherent` passes Embree's coherence hint.
 * Float environment as in rd_intersect1, switched once per call. */
void rd_intersect8(rd_scene *scene, const rd_ray8 *packets, rd_hit8 *hits, size_t count,
                   bool coherent);

/* Occlusion of `count` packets (rtcOccluded8): occluded[8*p + i] for lane i of packet p, false
 * for an inactive lane. */
void rd_occluded8(rd_scene *scene, const rd_ray8 *packets, bool *occluded, size_t count,
                  bool coherent);

#ifdef __cplusplus
}
#endif

#endif /* RD_EMBREE_SHIM_H */
