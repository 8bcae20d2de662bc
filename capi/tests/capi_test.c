/* The C API's test: renders what capi/tests/embedding.rs rendered with the Rust library (the
 * folder given as argv[1]: renders.txt, NAME.f32, memory/) and compares bitwise; then checks
 * cancellation, concurrent renders of one scene, and that every misuse is an error with a
 * message rather than a crash. Built with -Wall -Wextra -Werror -fsanitize=address by that test.
 * Prints "all C API checks passed" and exits 0 when everything holds. */
#define _POSIX_C_SOURCE 200809L
#include "radiant.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;

#define CHECK(cond, ...)                                                                  \
    do {                                                                                  \
        if (!(cond)) {                                                                    \
            failures++;                                                                   \
            fprintf(stderr, "FAILED %s:%d: %s: ", __FILE__, __LINE__, #cond);             \
            fprintf(stderr, __VA_ARGS__);                                                 \
            fprintf(stderr, "\n");                                                        \
        }                                                                                 \
    } while (0)

static const char *dir;

/* The whole file dir/name, its size in *bytes; NULL if it does not exist. */
static void *read_file(const char *name, size_t *bytes) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    void *data = malloc(n > 0 ? (size_t)n : 1);
    size_t got = fread(data, 1, (size_t)n, f);
    fclose(f);
    if (got != (size_t)n) {
        free(data);
        return NULL;
    }
    *bytes = (size_t)n;
    return data;
}

/* The in-memory scene, from the arrays the Rust test wrote. */
static RadiantScene *build_memory_scene(void) {
    char err[1024];
    RadiantScene *scene = radiant_scene_new("memory", err, sizeof err);
    CHECK(scene != NULL, "%s", err);
    size_t n;
    float *m = read_file("memory/materials.f32", &n);
    CHECK(m != NULL, "no materials.f32");
    for (size_t i = 0; m && i < n / sizeof(float) / 12; i++) {
        const float *p = m + 12 * i;
        RadiantMaterial mat;
        radiant_material_default(&mat);
        mat.kind = (RadiantMaterialKind)p[0];
        memcpy(mat.kd, p + 1, sizeof mat.kd);
        memcpy(mat.ks, p + 4, sizeof mat.ks);
        mat.ns = p[7];
        memcpy(mat.ke, p + 8, sizeof mat.ke);
        mat.ni = p[11];
        uint32_t id = 99;
        CHECK(radiant_scene_add_material(scene, &mat, &id, err, sizeof err) == RADIANT_OK, "%s", err);
        CHECK(id == i, "material id %u, expected %zu", id, i);
    }
    free(m);
    for (int k = 0;; k++) {
        char name[64];
        size_t np, ni, nn, nu = 0, nm;
        snprintf(name, sizeof name, "memory/mesh%d.positions.f32", k);
        float *positions = read_file(name, &np);
        if (!positions) break;
        snprintf(name, sizeof name, "memory/mesh%d.indices.u32", k);
        uint32_t *indices = read_file(name, &ni);
        snprintf(name, sizeof name, "memory/mesh%d.normals.f32", k);
        float *normals = read_file(name, &nn);
        snprintf(name, sizeof name, "memory/mesh%d.uvs.f32", k);
        float *uvs = read_file(name, &nu);
        snprintf(name, sizeof name, "memory/mesh%d.material_ids.u32", k);
        uint32_t *ids = read_file(name, &nm);
        RadiantMesh mesh = {
            .positions = positions,
            .vertex_count = np / sizeof(float) / 3,
            .indices = indices,
            .triangle_count = ni / sizeof(uint32_t) / 3,
            .normals = normals,
            .uvs = uvs,
            .material_ids = ids,
        };
        CHECK(radiant_scene_add_mesh(scene, &mesh, err, sizeof err) == RADIANT_OK, "%s", err);
        free(positions);
        free(indices);
        free(normals);
        free(uvs);
        free(ids);
    }
    float *l = read_file("memory/point_lights.f32", &n);
    for (size_t i = 0; l && i < n / sizeof(float) / 6; i++) {
        RadiantPointLight light;
        memcpy(light.position, l + 6 * i, sizeof light.position);
        memcpy(light.intensity, l + 6 * i + 3, sizeof light.intensity);
        CHECK(radiant_scene_add_point_light(scene, &light, err, sizeof err) == RADIANT_OK, "%s", err);
    }
    free(l);
    l = read_file("memory/spot_lights.f32", &n);
    for (size_t i = 0; l && i < n / sizeof(float) / 11; i++) {
        const float *p = l + 11 * i;
        RadiantSpotLight light;
        memcpy(light.position, p, sizeof light.position);
        memcpy(light.target, p + 3, sizeof light.target);
        memcpy(light.intensity, p + 6, sizeof light.intensity);
        light.cone_angle_degrees = p[9];
        light.falloff_start_degrees = p[10];
        CHECK(radiant_scene_add_spot_light(scene, &light, err, sizeof err) == RADIANT_OK, "%s", err);
    }
    free(l);
    float *c = read_file("memory/camera.f32", &n);
    CHECK(c != NULL && n == 10 * sizeof(float), "camera.f32");
    if (c) {
        RadiantCamera camera;
        memcpy(camera.eye, c, sizeof camera.eye);
        memcpy(camera.target, c + 3, sizeof camera.target);
        memcpy(camera.up, c + 6, sizeof camera.up);
        camera.fov_y_degrees = c[9];
        CHECK(radiant_scene_set_camera(scene, &camera, err, sizeof err) == RADIANT_OK, "%s", err);
    }
    free(c);
    CHECK(radiant_scene_commit(scene, err, sizeof err) == RADIANT_OK, "%s", err);
    return scene;
}

static uint32_t integrator_named(const char *name) {
    if (strcmp(name, "ir") == 0) return RADIANT_IR;
    if (strcmp(name, "ir-clamped") == 0) return RADIANT_IR_CLAMPED;
    if (strcmp(name, "ir-unbounded") == 0) return RADIANT_IR_UNBOUNDED;
    return RADIANT_PATH;
}

/* Renders `settings` and compares with the reference image `name`. */
static void compare(const char *name, const RadiantScene *scene, const RadiantSettings *settings,
                    RadiantProgressFn progress, void *user, int expected_passes) {
    char err[1024], file[256];
    size_t pixels = (size_t)settings->width * settings->height * 3, bytes = 0;
    float *rgb = malloc(pixels * sizeof(float));
    int passes = radiant_render(scene, settings, rgb, progress, user, err, sizeof err);
    CHECK(passes == expected_passes, "%s: %d passes (%s)", name, passes, err);
    CHECK(err[0] == '\0', "%s: message on success: %s", name, err);
    snprintf(file, sizeof file, "%s.f32", name);
    float *reference = read_file(file, &bytes);
    CHECK(reference != NULL && bytes == pixels * sizeof(float), "%s: reference of %zu bytes", file, bytes);
    if (reference && bytes == pixels * sizeof(float)) {
        size_t differ = 0;
        for (size_t i = 0; i < pixels; i++) differ += memcmp(rgb + i, reference + i, sizeof(float)) != 0;
        CHECK(differ == 0, "%s: %zu of %zu floats differ from the Rust library's", name, differ, pixels);
        printf("%s: %d passes, bitwise equal to the Rust library's %zu floats\n", name, passes, pixels);
    }
    free(reference);
    free(rgb);
}

/* Cancels at the first progress report. */
static int cancel_at_once(uint32_t passes_done, double seconds, void *user) {
    (void)seconds;
    *(uint32_t *)user = passes_done;
    return 1;
}

struct job {
    const RadiantScene *scene;
    RadiantSettings settings;
};

static void *render_job(void *arg) {
    struct job *job = arg;
    compare("memory-path", job->scene, &job->settings, NULL, NULL, (int)job->settings.passes);
    return NULL;
}

static void misuse(RadiantScene *cornell) {
    char err[1024];
    RadiantSettings s;
    radiant_settings_default(&s);
    float rgb[3 * 4];

    CHECK(radiant_scene_open("no-such-scene", err, sizeof err) == NULL, "opened a missing scene");
    CHECK(strstr(err, "no embedded scene of that name") != NULL, "%s", err);
    CHECK(radiant_scene_open("missing/scene.toml", err, sizeof err) == NULL, "opened a missing file");
    CHECK(strstr(err, "missing/scene.toml") != NULL, "%s", err);
    CHECK(radiant_scene_open(NULL, err, sizeof err) == NULL && strstr(err, "NULL"), "%s", err);

    /* A small buffer gets a cut, terminated message; a NULL buffer is fine. */
    char tiny[8];
    CHECK(radiant_scene_open("no-such-scene", tiny, sizeof tiny) == NULL, "opened");
    CHECK(strlen(tiny) == 7, "tiny buffer holds \"%s\"", tiny);
    CHECK(radiant_scene_open("no-such-scene", NULL, 0) == NULL, "opened");

    CHECK(radiant_render(NULL, &s, rgb, NULL, NULL, err, sizeof err) == RADIANT_ERROR_ARGUMENT, "%s", err);
    CHECK(radiant_render(cornell, NULL, rgb, NULL, NULL, err, sizeof err) == RADIANT_ERROR_ARGUMENT, "%s", err);
    s.width = 2;
    s.height = 2;
    CHECK(radiant_render(cornell, &s, NULL, NULL, NULL, err, sizeof err) == RADIANT_ERROR_ARGUMENT, "%s", err);
    s.integrator = 99;
    CHECK(radiant_render(cornell, &s, rgb, NULL, NULL, err, sizeof err) == RADIANT_ERROR_ARGUMENT, "%s", err);
    CHECK(strstr(err, "settings.integrator = 99") != NULL, "%s", err);
    radiant_settings_default(&s);
    s.width = 2;
    s.height = 0;
    CHECK(radiant_render(cornell, &s, rgb, NULL, NULL, err, sizeof err) == RADIANT_ERROR_ARGUMENT, "%s", err);
    radiant_settings_default(&s);
    s.width = s.height = 2;
    s.seconds = -1.0;
    CHECK(radiant_render(cornell, &s, rgb, NULL, NULL, err, sizeof err) == RADIANT_ERROR_ARGUMENT, "%s", err);
    s.seconds = 0.0;
    s.width = 100000;
    CHECK(radiant_render(cornell, &s, rgb, NULL, NULL, err, sizeof err) == RADIANT_ERROR_SETTINGS, "%s", err);

    /* A committed scene cannot change. */
    RadiantPointLight light = {{0, 1, 0}, {1, 1, 1}};
    CHECK(radiant_scene_add_point_light(cornell, &light, err, sizeof err) == RADIANT_ERROR_ARGUMENT, "%s", err);
    CHECK(strstr(err, "committed") != NULL, "%s", err);

    /* Building: errors name the array and the index; a failed call adds nothing. */
    RadiantScene *scene = radiant_scene_new(NULL, err, sizeof err);
    CHECK(scene != NULL, "%s", err);
    radiant_settings_default(&s);
    s.width = s.height = 2;
    CHECK(radiant_render(scene, &s, rgb, NULL, NULL, err, sizeof err) == RADIANT_ERROR_ARGUMENT, "%s", err);
    CHECK(strstr(err, "not committed") != NULL, "%s", err);
    float positions[] = {-1, 0, -1, 1, 0, -1, 1, 0, 1, -1, 0, 1};
    uint32_t bad[] = {0, 2, 1, 0, 3, 9};
    uint32_t good[] = {0, 2, 1, 0, 3, 2};
    uint32_t ids[] = {0, 1};
    RadiantMesh mesh = {positions, 4, bad, 2, NULL, NULL, ids};
    CHECK(radiant_scene_add_mesh(scene, &mesh, err, sizeof err) == RADIANT_ERROR_SCENE, "%s", err);
    CHECK(strstr(err, "mesh 0: indices[5] = 9 (triangle 1)") != NULL, "%s", err);
    mesh.indices = NULL;
    CHECK(radiant_scene_add_mesh(scene, &mesh, err, sizeof err) == RADIANT_ERROR_ARGUMENT, "%s", err);
    mesh.indices = good;
    CHECK(radiant_scene_add_mesh(scene, &mesh, err, sizeof err) == RADIANT_OK, "%s", err);
    RadiantCamera camera = {{0, 3, 3}, {0, 0, 0}, {0, 1, 0}, 40};
    CHECK(radiant_scene_set_camera(scene, &camera, err, sizeof err) == RADIANT_OK, "%s", err);
    CHECK(radiant_scene_add_point_light(scene, &light, err, sizeof err) == RADIANT_OK, "%s", err);
    RadiantMaterial mat;
    radiant_material_default(&mat);
    mat.kind = 7;
    CHECK(radiant_scene_add_material(scene, &mat, NULL, err, sizeof err) == RADIANT_ERROR_ARGUMENT, "%s", err);
    mat.kind = RADIANT_MATERIAL_STANDARD;
    mat.name = "too bright";
    mat.kd[0] = 3.0f;
    CHECK(radiant_scene_add_material(scene, &mat, NULL, err, sizeof err) == RADIANT_ERROR_SCENE, "%s", err);
    CHECK(strstr(err, "too bright") != NULL, "%s", err);
    radiant_material_default(&mat);
    CHECK(radiant_scene_add_material(scene, &mat, NULL, err, sizeof err) == RADIANT_OK, "%s", err);
    /* Material id 1 does not exist yet: commit says where, and leaves the scene to be fixed. */
    CHECK(radiant_scene_commit(scene, err, sizeof err) == RADIANT_ERROR_SCENE, "%s", err);
    CHECK(strstr(err, "mesh 0: material_ids[1] = 1") != NULL, "%s", err);
    CHECK(radiant_scene_add_material(scene, &mat, NULL, err, sizeof err) == RADIANT_OK, "%s", err);
    CHECK(radiant_scene_commit(scene, err, sizeof err) == RADIANT_OK, "%s", err);
    uint32_t w = 0, h = 0;
    CHECK(radiant_scene_resolution(scene, &w, &h, err, sizeof err) == RADIANT_OK && w == 256 && h == 256,
          "%ux%u %s", w, h, err);
    CHECK(radiant_scene_resolution(scene, NULL, &h, err, sizeof err) == RADIANT_ERROR_ARGUMENT, "%s", err);
    s.passes = 2;
    CHECK(radiant_render(scene, &s, rgb, NULL, NULL, err, sizeof err) == 2, "%s", err);
    radiant_scene_free(scene);
    radiant_scene_free(NULL);
    radiant_settings_default(NULL);
    radiant_material_default(NULL);
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: %s REFERENCE_DIR\n", argv[0]);
        return 2;
    }
    dir = argv[1];
    char err[1024];
    CHECK(strlen(radiant_version()) > 0, "empty version");
    printf("radiant %s\n", radiant_version());

    RadiantScene *cornell = radiant_scene_open("cornell-box", err, sizeof err);
    CHECK(cornell != NULL, "%s", err);
    RadiantScene *memory = build_memory_scene();

    size_t bytes = 0;
    char *manifest = read_file("renders.txt", &bytes);
    CHECK(manifest != NULL, "no renders.txt in %s", dir);
    RadiantSettings cornell_settings;
    radiant_settings_default(&cornell_settings);
    RadiantSettings memory_settings = cornell_settings;
    char *save = NULL;
    manifest = realloc(manifest, bytes + 1);
    manifest[bytes] = '\0';
    for (char *line = strtok_r(manifest, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
        char name[64], scene[64], integrator[64];
        unsigned passes, width, height, threads;
        unsigned long long seed;
        if (sscanf(line, "%63s %63s %63s %u %u %u %llu %u", name, scene, integrator, &passes, &width,
                   &height, &seed, &threads) != 8) {
            CHECK(0, "bad renders.txt line: %s", line);
            continue;
        }
        RadiantSettings s;
        radiant_settings_default(&s);
        s.integrator = integrator_named(integrator);
        s.passes = passes;
        s.width = width;
        s.height = height;
        s.seed = seed;
        s.threads = threads;
        int is_memory = strcmp(scene, "memory") == 0;
        compare(name, is_memory ? memory : cornell, &s, NULL, NULL, (int)passes);
        if (strcmp(name, "cornell-ir") == 0) cornell_settings = s;
        if (strcmp(name, "memory-path") == 0) memory_settings = s;
    }
    free(manifest);

    /* Cancel at the first report: one pass, the image of one pass, with any thread count. */
    uint32_t reported = 0;
    cornell_settings.passes = 1000;
    cornell_settings.threads = 1;
    compare("cornell-ir-1", cornell, &cornell_settings, cancel_at_once, &reported, 1);
    CHECK(reported == 1, "progress reported %u passes", reported);

    /* One committed scene, rendered by two threads at once. */
    pthread_t threads[2];
    struct job jobs[2] = {{memory, memory_settings}, {memory, memory_settings}};
    jobs[1].settings.threads = 2;
    for (int i = 0; i < 2; i++) pthread_create(&threads[i], NULL, render_job, &jobs[i]);
    for (int i = 0; i < 2; i++) pthread_join(threads[i], NULL);

    misuse(cornell);
    radiant_scene_free(cornell);
    radiant_scene_free(memory);
    if (failures) {
        fprintf(stderr, "%d C API checks failed\n", failures);
        return 1;
    }
    printf("all C API checks passed\n");
    return 0;
}
