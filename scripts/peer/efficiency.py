"""Equal-quality efficiency of radiant settings (run by scripts/ir-efficiency).

For one scene and several settings ("NAME=FLAGS", FLAGS passed to `radiant render`; a first word
"@BINARY" renders that setting with another radiant binary, e.g. an older commit's): each
setting renders with seeds 1 to SEEDS (default 2; deterministic images), then with seed 1
again for ROUNDS − 1 more rounds, the settings alternating within each round so that the
machine's drift falls on all of them alike. Printed per setting: the median render seconds
(from the EXR header, so loading and writing are not counted) with their range, the RMSE over
the pixels that do not see an emitter against the cached Mitsuba reference of
scripts/peer-mitsuba (or over all pixels against a radiant reference, `--reference`), the mean
MSE of seeds 1 to SEEDS with its standard error (the reference's own variance subtracted), and
MSE × seconds, the inverse of the efficiency,
relative to the first setting: below 1 is better at equal time; and the variance of one render
from the two seeds, Σ (A − B)² / 2 over the values of the pixels that do not see an emitter,
which needs no reference and so also
measures a biased setting's noise (`--integrator ir-clamped`); and where the error sits: the
share of the non-emitter squared error (seed 1, per pixel, summed over the channels) held by the
1 % and the 5 % of those pixels with the largest error. Spread noise does not give 1 % and 5 %
(pixels differ in brightness): compare with the path tracer on the same scene (Cornell box 256²,
64 spp: 0.14 / 0.38, docs/performance.md "Fourth round"); far above that, the error is rare large
values (residual rays' hits, in instant radiosity). And at what scale: the share of the MSE
(seed 1, reference variance subtracted) that survives averaging the error over 8 × 8 and over
32 × 32 pixel blocks (blocks wholly of non-emitter pixels). Noise independent from pixel to
pixel leaves 1/64 and 1/1024 of it; what is left is smooth error, in instant radiosity the VPL
sets' (docs/performance.md, "Sixteenth round").
`--error-maps DIR` shows where: DIR/NAME.png per setting, the error of its seed-1 image (the
root of the squared error summed over the channels; white at the 99.5th percentile of all the
settings' non-emitter pixels, so the maps compare; emitter pixels black), and
DIR/reference.png.

Why MSE × seconds and fixed pass counts rather than equal-time renders: an unbiased estimator's
MSE falls as 1/time, so the product compares settings at any budget; the images and their
errors are then exactly reproducible, and only the seconds carry the machine's noise, which the
median over rounds and the alternation reduce (the range shows what is left).
"""

from __future__ import annotations

import argparse
import shlex
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np

import mitsuba_scene
import peer


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("settings", nargs="+", metavar="NAME=FLAGS")
    p.add_argument("--scene", default="cornell-box@256x256", help="SCENE@WxH (default %(default)s)")
    p.add_argument("--reference-spp", type=int, default=16384)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--reference", type=Path, metavar="EXR",
                   help="a radiant reference (`radiant reference`, its .even-*.exr and .odd-*.exr "
                        "halves beside it) instead of Mitsuba's, for scenes the peer check cannot "
                        "convert (glossy lobes); the errors are then over all pixels")
    p.add_argument("--seeds", type=int, default=2,
                   help="seeds 1..SEEDS in the first round, for the MSE and its standard error "
                        "(default %(default)s; the VPL sets' smooth error varies much from seed to "
                        "seed, and 24 or more seeds pin a setting's MSE to a few per cent)")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--radiant", type=Path, default=peer.ROOT / "target" / "release" / "radiant")
    p.add_argument("--error-maps", type=Path, metavar="DIR",
                   help="write each setting's error map (and the reference) as PNGs into DIR")
    args = p.parse_args(argv)
    if args.seeds < 2:
        p.error("--seeds: at least 2 (the seed variance compares seeds 1 and 2)")
    settings = []
    for s in args.settings:
        name, eq, flags = s.partition("=")
        if not eq or not name:
            p.error(f"{s}: expected NAME=FLAGS")
        words = shlex.split(flags)
        binary = args.radiant
        if words and words[0].startswith("@"):
            binary, words = Path(words[0][1:]), words[1:]
        settings.append((name, binary, words))

    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")
    path, resolution = peer.scene_arg(args.scene)
    scene = mitsuba_scene.load(path, resolution)
    w, h = scene.resolution
    work = peer.ROOT / "target" / "peer" / "scenes" / f"{scene.name}-{w}x{h}"
    if args.reference:
        # A radiant reference: every pixel counts (radiant's emitter mask is not exported).
        work.mkdir(parents=True, exist_ok=True)
        ref = RadiantReference(args.reference, (h, w))
        keep = np.ones((h, w), dtype=bool)
    else:
        xml, digest = mitsuba_scene.write(scene, work)
        # Mitsuba only reads images and renders the (cached) reference here, untimed. Dr.Jit
        # with a pool of one thread hangs in the first Bitmap read (seen with --threads 1), so
        # it keeps two.
        m = peer.Mitsuba(xml, max(args.threads, 2))
        keep = ~m.emitter_mask()
        refs = peer.ROOT / "target" / "peer" / "references"
        refs.mkdir(parents=True, exist_ok=True)
        ref = peer.render_reference(
            m, refs / f"{scene.name}-{w}x{h}-{args.reference_spp}spp-{digest}.npz",
            args.reference_spp)

    host = peer.machine()
    print(f"# {scene.name} {w}x{h}, {args.threads} threads, {host.get('model', '?')}, "
          f"{host.get('cpus', '?')} CPUs; load before: {peer.uptime()}")
    print()
    times = {name: [] for name, _, _ in settings}
    mse = {}
    mse_error = {}
    variance = {}
    concentration = {}
    scales = {}
    errors = {}
    for r in range(args.rounds):
        for name, binary, words in settings:
            seeds = range(1, args.seeds + 1) if r == 0 else (1,)
            images = []
            for seed in seeds:
                out = work / f"efficiency-{name}-{seed}.exr"
                cmd = [str(binary), "render", str(scene.source), "--resolution", f"{w}x{h}",
                       "--threads", str(args.threads), "--seed", str(seed), "--progress", "none",
                       "-o", str(out), *words]
                done = subprocess.run(cmd, capture_output=True, text=True)
                if done.returncode != 0:
                    raise SystemExit(f"ir-efficiency: {shlex.join(cmd)} failed:\n{done.stderr}")
                image, meta = peer.read_exr(out)
                times[name].append(float(meta["renderTimeSeconds"]))
                images.append(image)
            if r == 0:
                per_seed = [peer.rmse(i, ref, keep)[0] ** 2 for i in images]
                mse[name] = float(np.mean(per_seed))
                mse_error[name] = float(np.std(per_seed, ddof=1) / np.sqrt(len(per_seed)))
                variance[name] = float(((images[0] - images[1]) ** 2 / 2)[keep].sum())
                concentration[name] = top_shares(images[0], ref, keep, (0.01, 0.05))
                scales[name] = smooth_shares(images[0], ref, keep, (8, 32))
                errors[name] = np.sqrt(((images[0] - ref.mean()) ** 2).sum(axis=-1))
    print(f"MSE: the mean over seeds 1–{args.seeds}, ± its standard error. MSE × s with the "
          "median seconds, and relative to the first setting with the median and with the "
          "fastest seconds (a shared VM's noise only adds time).")
    print()
    print("| setting | flags | seconds, median (range) | non-emitter RMSE (MSE ± s.e.) | MSE × s "
          "| relative: median s / fastest s "
          "| seed variance | top 1 % / 5 % of the error | MSE left over 8² / 32² blocks |")
    print("|---|---|---|---|---|---|---|---|---|")
    first = None
    for name, binary, words in settings:
        t = statistics.median(times[name])
        product = mse[name] * t
        fastest = mse[name] * min(times[name])
        first = first or (product, fastest)
        flags = shlex.join(words) + ("" if binary == args.radiant else f" ({binary})")
        print(f"| {name} | `{flags}` | {t:.2f} ({min(times[name]):.2f}–{max(times[name]):.2f}) "
              f"| {np.sqrt(mse[name]):.5f} (± {100 * mse_error[name] / mse[name]:.1f} %) "
              f"| {product:.3e} | {product / first[0]:.2f} / {fastest / first[1]:.2f} "
              f"| {variance[name]:.3f} "
              f"| {concentration[name][0]:.2f} / {concentration[name][1]:.2f} "
              f"| {scales[name][0]:.2f} / {scales[name][1]:.2f} |")
    print()
    print(f"load after: {peer.uptime()}")
    if args.error_maps:
        write_error_maps(mi, args.error_maps, errors, ref, keep)


class RadiantReference:
    """A `radiant reference` EXR as `peer.rmse` reads a reference: its mean, and the variance of
    that mean from its two half means E and O, (E − O)²/4 (equal halves)."""

    def __init__(self, path: Path, shape):
        self.image, _ = peer.read_exr(path)
        if self.image.shape[:2] != shape:
            raise SystemExit(f"ir-efficiency: {path}: {self.image.shape[1]}x{self.image.shape[0]}, "
                             f"expected the scene's {shape[1]}x{shape[0]}")
        stem = path.name.removesuffix(".exr")
        halves = [sorted(path.parent.glob(f"{stem}.{half}-*.exr")) for half in ("even", "odd")]
        if not all(halves):
            raise SystemExit(f"ir-efficiency: {path}: expected its halves {stem}.even-*.exr and "
                             f"{stem}.odd-*.exr beside it (as `radiant reference` writes them)")
        even, odd = (peer.read_exr(h[-1])[0] for h in halves)
        self.variance = (even - odd) ** 2 / 4.0

    def mean(self):
        return self.image

    def halves_variance(self):
        return self.variance


def top_shares(image, ref, keep, fractions):
    """The shares of Σ (image − reference)² over the `keep` pixels (channels summed per pixel)
    held by the given fractions of those pixels with the largest error."""
    e = np.sort(((image - ref.mean()) ** 2).sum(axis=-1)[keep])[::-1]
    total = e.sum()
    return tuple(float(e[:max(1, int(f * e.size))].sum() / total) if total > 0 else 0.0
                 for f in fractions)


def smooth_shares(image, ref, keep, sizes):
    """Per block size k: the MSE of the error averaged over k × k blocks (blocks of `keep`
    pixels only, the image cut to whole blocks) over the MSE of the `keep` values, the
    reference's own variance subtracted from the latter (its noise is independent per pixel and
    leaves the block means almost untouched)."""
    e = image - ref.mean()
    pixel = peer.rmse(image, ref, keep)[0] ** 2
    shares = []
    for k in sizes:
        h, w = (e.shape[0] // k) * k, (e.shape[1] // k) * k
        blocks = e[:h, :w].reshape(h // k, k, w // k, k, -1).mean(axis=(1, 3))
        whole = keep[:h, :w].reshape(h // k, k, w // k, k).all(axis=(1, 3))
        shares.append(float((blocks[whole] ** 2).mean() / pixel) if pixel > 0 and whole.any()
                      else 0.0)
    return tuple(shares)


def write_error_maps(mi, folder: Path, errors: dict, ref, keep):
    """NAME.png per setting (see the module docstring) and reference.png into `folder`."""
    folder.mkdir(parents=True, exist_ok=True)
    white = float(np.quantile(np.concatenate([e[keep] for e in errors.values()]), 0.995))
    def png(path, grey_or_rgb):
        a = np.clip(grey_or_rgb, 0.0, 1.0)
        if a.ndim == 2:
            a = np.repeat(a[..., None], 3, axis=-1)
        mi.Bitmap((a * 255.0 + 0.5).astype(np.uint8)).write(str(path))
    for name, e in errors.items():
        png(folder / f"{name}.png", np.where(keep, e, 0.0) / max(white, 1e-30))
    png(folder / "reference.png", np.clip(ref.mean(), 0.0, 1.0) ** (1.0 / 2.2))
    print(f"error maps: {folder} (white = error {white:.4g})")


if __name__ == "__main__":
    sys.exit(main())
