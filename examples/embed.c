/* Embedding radiant from C: open the embedded Cornell box, render it with a progress callback,
 * write the image as a PFM (float RGB; oiiotool and most image tools read it). From the
 * repository root (README.md, "C API"):
 *
 *   cargo build --release -p radiant-capi
 *   cc -Wall -Icapi/include examples/embed.c -Ltarget/release -lradiant -Wl,-rpath,'$ORIGIN/release' -o target/embed-c
 *   target/embed-c target/embed-c.pfm
 */
#include "radiant.h"

#include <stdio.h>
#include <stdlib.h>

/* Called between batches of passes; returning non-zero would cancel the render. */
static int progress(uint32_t passes, double seconds, void *user) {
    (void)user;
    printf("%u passes after %.2f s\n", passes, seconds);
    return 0;
}

/* Writes width x height RGB floats (top row first) as a little-endian PFM (bottom row first). */
static int write_pfm(const char *path, const float *rgb, uint32_t width, uint32_t height) {
    FILE *f = fopen(path, "wb");
    if (!f) return 0;
    fprintf(f, "PF\n%u %u\n-1.0\n", width, height);
    for (uint32_t y = height; y-- > 0;) fwrite(rgb + (size_t)y * width * 3, sizeof(float), (size_t)width * 3, f);
    return fclose(f) == 0;
}

int main(int argc, char **argv) {
    const char *out = argc > 1 ? argv[1] : "embed-c.pfm";
    char err[512];
    RadiantScene *scene = radiant_scene_open("cornell-box", err, sizeof err);
    if (!scene) { fprintf(stderr, "radiant: %s\n", err); return 1; }
    RadiantSettings s;
    radiant_settings_default(&s);                  /* RADIANT_IR, Sobol', all cores */
    s.passes = 8; s.width = 64; s.height = 64;
    float *rgb = malloc(sizeof(float) * 3 * s.width * s.height);
    int passes = radiant_render(scene, &s, rgb, progress, NULL, err, sizeof err);
    radiant_scene_free(scene);
    if (passes < 0) { fprintf(stderr, "radiant: %s\n", err); free(rgb); return 1; }

    double mean = 0.0;
    for (size_t i = 0; i < (size_t)s.width * s.height * 3; i++) mean += rgb[i];
    mean /= (double)s.width * s.height * 3;
    printf("radiant %s: %d passes, mean %.4f, written to %s\n", radiant_version(), passes, mean, out);
    int ok = write_pfm(out, rgb, s.width, s.height);
    free(rgb);
    return ok ? 0 : 1;
}
