"""Equal-time peer check of radiant against Mitsuba 3's path tracer (run by scripts/peer-mitsuba).

For each scene: convert it (mitsuba_scene.py), render one long Mitsuba reference (cached), check
that radiant's `path` converges to the same image (mean agreement within standard errors), then
for each time budget T render Mitsuba's path tracer and each radiant method for T seconds on the
same threads, and tabulate samples per second and RMSE against the reference.

Decisions (the why is in docs/performance.md, "Peer check against Mitsuba 3"):

- Mitsuba's time budget: Mitsuba's `timeout` has no effect in the JIT (llvm) variants, which render
  the whole image as one wavefront (checked: the render runs to its full spp), so its spp is
  chosen from a rate measured in the same process just before (a calibration render of about
  T/4, its fixed cost included; rendered once more at its own rate when the time is off by more
  than 10 %), and the image is ONE `mi.render` call of that spp: the way Mitsuba is used, with no
  per-pass overhead (passes of a fraction of T would cost Mitsuba a launch each). Its seconds
  are the wall-clock of that call including the copy of the image to the host, minus Dr.Jit's
  LLVM compile time of the kernels it launched (`backend_time` in Dr.Jit's kernel history: zero
  when the kernel is in Dr.Jit's disk cache, as it is on any re-run). The compile time, the
  scene load and the calibration renders are reported as "setup", not counted. Radiant's seconds
  are the render loop's (the EXR header's `renderTimeSeconds`, `--time T` stops before a batch
  would overrun T); scene load, BVH build and the EXR write are its "setup". Both exclude the same
  kind of work, and both renderers' CPU use over the timed part is printed, to show that both ran
  on the same number of cores.
- Reference: Mitsuba's own path tracer, many passes of independent seeds, accumulated in double
  precision (fastest, and independent of radiant). Its own mean squared error is estimated from
  its two halves (even and odd passes): E[(A − B)²]/4 = Var[reference]. Since a test image X is
  independent of the reference, E[(X − R)²] = MSE(X) + Var[R], so the tabulated RMSE is
  √(max(0, mean((X − R)²) − mean((A − B)²)/4)) over the same values; the reference's own RMSE is
  printed beside the tables.
- Emitter mask: radiant's definition (src/converge/mask.rs, which the CLI does not export): a pixel
  sees an emitter when the camera ray through any of 3 × 3 points in it (1/6, 1/2, 5/6) first hits
  an emitting surface, grown by one pixel; here the rays are cast by Mitsuba through the converted
  scene (the same camera and triangles).
- RMSE is over the channel values (3 per pixel), as radiant's `converge` computes it.
- Mean check: radiant's `path` with the random sampler over CHECK_RUNS seeds against the
  reference; see `mean_check` and `check_limits`. `--controls` breaks one convention at a time on
  the Mitsuba side (CONTROLS) to show that the check catches it.
"""

from __future__ import annotations

import argparse
import datetime
import hashlib
import json
import os
import re
import resource
import shlex
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import mitsuba_scene

ROOT = Path(__file__).resolve().parents[2]
REFERENCE_SEED_BASE = 1 << 24
"""Seeds of the reference's passes; the timed Mitsuba renders use seeds below it."""
REFERENCE_LANES = 1 << 22
"""Samples per reference pass (Mitsuba's wavefront size): passes of about a second."""
CHECK_RUNS = 16
"""Independent radiant renders whose spread gives the standard error of radiant's mean."""
CHECK_BLOCKS = 8
"""The mean check compares block means on a CHECK_BLOCKS × CHECK_BLOCKS grid."""
RETIME_TOLERANCE = 0.1
"""A Mitsuba render further than this fraction from its budget is rendered once more."""
Z_LIMIT = 4.0
"""|z| above which a mean difference is a disagreement rather than noise."""


def log(*args):
    print("peer-mitsuba:", *args, file=sys.stderr, flush=True)


def children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def self_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def machine() -> dict:
    """lscpu's model name and CPU count, and the load average."""
    info = {}
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            key, _, value = line.partition(":")
            info[key.strip()] = value.strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return {
        "model": info.get("Model name", "unknown"),
        "cpus": info.get("CPU(s)", str(os.cpu_count())),
        "threads_per_core": info.get("Thread(s) per core", "?"),
    }


def llvm_target(target: str) -> str:
    """Sets Dr.Jit's LLVM target for the kernels compiled from here on and describes it.

    `host` leaves Dr.Jit's own choice: the CPU's features and widest vectors (16 lanes with
    AVX-512). `avx2` compiles for x86-64-v3 (AVX2, FMA, BMI2: the level of radiant's SIMD code)
    with the host's AVX-512 features turned off, 8 lanes, which is how Mitsuba runs on a CPU
    without AVX-512 (docs/performance.md, "Sixteenth round"). Dr.Jit 1.5 has no Python binding
    for its target, so the C++ entry points of libdrjit-core are called through ctypes; for
    `avx2`, a Dr.Jit without them is refused rather than silently left at the host's target.
    """
    import ctypes
    import drjit as dr
    try:
        lib = ctypes.CDLL(str(Path(dr.__file__).parent / "libdrjit-core.so"))
        cpu = lib._Z19jit_llvm_target_cpuv
        features = lib._Z24jit_llvm_target_featuresv
        width = lib._Z21jit_llvm_vector_widthv
        set_target = lib._Z19jit_llvm_set_targetPKcS0_j
    except (OSError, AttributeError) as e:
        if target == "host":
            return f"Dr.Jit's own LLVM target (Dr.Jit {dr.__version__} does not report it)"
        raise SystemExit(f"peer-mitsuba: --mitsuba-target {target}: Dr.Jit {dr.__version__} "
                         f"does not export its LLVM target functions ({e})") from None
    cpu.restype = features.restype = ctypes.c_char_p
    width.restype = ctypes.c_uint32
    if target == "avx2":
        host = (features() or b"").decode()
        if "+avx2" not in host.split(","):
            raise SystemExit("peer-mitsuba: --mitsuba-target avx2: this CPU has no AVX2 "
                             f"(Dr.Jit's host features: {host or 'none reported'})")
        # The host's features with every AVX-512 one switched off.
        wide = lambda f: f.startswith("+avx512") or f == "+evex512"
        narrowed = ",".join("-" + f[1:] if wide(f) else f for f in host.split(",") if f)
        set_target.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_uint32]
        set_target(b"x86-64-v3", narrowed.encode(), 8)
    return f"LLVM target `{cpu().decode()}`, {width()} lanes"


def uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        return "load " + " ".join(f"{x:.2f}" for x in os.getloadavg())


# ------------------------------------------------------------------------------------------------
# Mitsuba
# ------------------------------------------------------------------------------------------------

class Mitsuba:
    """One converted scene loaded into Mitsuba's `llvm_ad_rgb` variant."""

    def __init__(self, xml: Path, threads: int, sampler: str = "independent"):
        import drjit as dr
        import mitsuba as mi
        self.dr, self.mi = dr, mi
        dr.set_thread_count(threads)
        dr.set_flag(dr.JitFlag.KernelHistory, True)
        t = time.perf_counter()
        self.scene = mi.load_file(str(xml))
        self.load_seconds = time.perf_counter() - t
        self.sampler = sampler
        film = self.scene.sensors()[0].film()
        self.width, self.height = (int(v) for v in film.size())

    def render(self, spp: int, seed: int):
        """(image as float64 H×W×3, wall seconds, LLVM compile seconds within them)."""
        self.dr.kernel_history()  # clears the history
        t = time.perf_counter()
        image = np.array(self.mi.render(self.scene, spp=spp, seed=seed), dtype=np.float64)
        seconds = time.perf_counter() - t
        compile_ms = sum(k.get("backend_time", 0.0) for k in self.dr.kernel_history())
        return image[..., :3], seconds, compile_ms / 1000.0

    def emitter_mask(self) -> np.ndarray:
        """radiant's emitter mask (see the module doc): H×W booleans."""
        mi, dr = self.mi, self.dr
        w, h = self.width, self.height
        sensor = self.scene.sensors()[0]
        probes = (1.0 / 6.0, 0.5, 5.0 / 6.0)
        ys, xs = np.mgrid[0:h, 0:w]
        direct = np.zeros((h, w), dtype=bool)
        for dy in probes:
            for dx in probes:
                pos = mi.Point2f(((xs.ravel() + dx) / w).astype(np.float32),
                                 ((ys.ravel() + dy) / h).astype(np.float32))
                ray, _ = sensor.sample_ray(0.0, 0.5, pos, mi.Point2f(0.5, 0.5))
                si = self.scene.ray_intersect(ray)
                hit = si.is_valid() & (si.emitter(self.scene) != None)  # noqa: E711 (Dr.Jit)
                direct |= np.array(hit, dtype=bool).reshape(h, w)
        grown = np.zeros_like(direct)
        padded = np.pad(direct, 1)
        for oy in range(3):
            for ox in range(3):
                grown |= padded[oy:oy + h, ox:ox + w]
        return grown


class Reference:
    """Sums of a many-pass Mitsuba render, in double precision, saved after every pass."""

    def __init__(self, path: Path, spp: int, spp_per_pass: int, shape):
        self.path, self.spp, self.spp_per_pass = path, spp, spp_per_pass
        self.passes_needed = spp // spp_per_pass
        self.passes = 0
        self.seconds = 0.0
        self.sum = np.zeros(shape)
        self.sumsq = np.zeros(shape)
        self.even = np.zeros(shape)
        if path.exists():
            z = np.load(path)
            if int(z["spp_per_pass"]) == spp_per_pass and z["sum"].shape == tuple(shape):
                self.passes, self.seconds = int(z["passes"]), float(z["seconds"])
                self.sum, self.sumsq, self.even = z["sum"], z["sumsq"], z["even"]

    def complete(self) -> bool:
        return self.passes >= self.passes_needed

    def add(self, image, seconds):
        if self.passes % 2 == 0:
            self.even = self.even + image
        self.sum = self.sum + image
        self.sumsq = self.sumsq + image * image
        self.passes += 1
        self.seconds += seconds
        tmp = self.path.with_suffix(".tmp.npz")
        np.savez(tmp, passes=self.passes, seconds=self.seconds, spp_per_pass=self.spp_per_pass,
                 sum=self.sum, sumsq=self.sumsq, even=self.even)
        os.replace(tmp, self.path)

    def mean(self):
        return self.sum / self.passes

    def variance_of_mean(self):
        """Per value: the sample variance over passes divided by their number."""
        n = self.passes
        var = (self.sumsq - self.sum * self.sum / n) / (n - 1)
        return np.maximum(var, 0.0) / n

    def halves_variance(self):
        """Per value: (A − B)²/4 with A, B the means of the even and odd passes, an unbiased
        estimate of the variance of the full mean (for an even number of passes)."""
        n_even = (self.passes + 1) // 2
        n_odd = self.passes // 2
        a = self.even / n_even
        b = (self.sum - self.even) / n_odd
        return (a - b) ** 2 / 4.0


def render_reference(m: Mitsuba, cache: Path, spp: int) -> Reference:
    pixels = m.width * m.height
    per_pass = 1
    while per_pass * 2 * pixels <= REFERENCE_LANES and per_pass * 4 <= spp:
        per_pass *= 2
    if spp % per_pass:
        spp += per_pass - spp % per_pass
    ref = Reference(cache, spp, per_pass, (m.height, m.width, 3))
    if ref.complete():
        log(f"reference: cached {cache.name} ({ref.passes} passes x {per_pass} spp)")
        ref.cached = True
        return ref
    ref.cached = ref.passes > 0
    log(f"reference: {spp} spp in {ref.passes_needed} passes of {per_pass} "
        f"(resuming at {ref.passes})" if ref.passes else
        f"reference: {spp} spp in {ref.passes_needed} passes of {per_pass}")
    while not ref.complete():
        image, seconds, _ = m.render(per_pass, REFERENCE_SEED_BASE + ref.passes)
        ref.add(image, seconds)
        if ref.passes % 16 == 0 or ref.complete():
            log(f"reference: {ref.passes}/{ref.passes_needed} passes, {ref.seconds:.0f} s")
    return ref


def mitsuba_timed(m: Mitsuba, budget: float, seed: int) -> dict:
    """Mitsuba's path tracer for `budget` seconds: spp from a calibration render, one render."""
    pixels = m.width * m.height
    setup = 0.0
    _, t0, _ = m.render(1, seed)  # first launch of the 1-spp kernel: compile, caches
    setup += t0
    _, t1, c1 = m.render(1, seed + 1)
    k2 = max(2, int(0.25 * budget / max(t1 - c1, 1e-3)))
    _, t2, c2 = m.render(k2, seed + 2)
    setup += t1 + t2
    # Seconds per spp from the larger calibration render, its fixed cost included (a two-point
    # fit of the fixed cost degenerates when the load changes between the two renders).
    per_spp = max(t2 - c2, 1e-6) / k2
    spp = max(1, int(budget / per_spp))
    cpu = self_cpu()
    image, seconds, compile_s = m.render(spp, seed + 3)
    cpu = self_cpu() - cpu
    if abs((seconds - compile_s) / budget - 1.0) > RETIME_TOLERANCE:
        # The load changed since the calibration: once more at this render's own rate.
        setup += seconds
        spp = max(1, int(spp * budget / max(seconds - compile_s, 1e-6)))
        cpu = self_cpu()
        image, seconds, compile_s = m.render(spp, seed + 4)
        cpu = self_cpu() - cpu
    sampler = m.scene.sensors()[0].sampler()
    spp = int(sampler.sample_count())  # stratified samplers round it
    name = "Mitsuba 3 path" + ("" if m.sampler == "independent" else f" ({m.sampler})")
    return {
        "method": name, "image": image, "spp": spp, "seconds": seconds - compile_s,
        "setup": m.load_seconds + setup + compile_s, "cores": cpu / max(seconds, 1e-9),
        "samples": spp * pixels,
    }


# ------------------------------------------------------------------------------------------------
# radiant
# ------------------------------------------------------------------------------------------------

def read_exr(path: Path):
    import mitsuba as mi
    bitmap = mi.Bitmap(str(path))
    meta = bitmap.metadata()
    image = np.array(bitmap, dtype=np.float64)[..., :3]
    return image, {k: meta[k] for k in meta.keys()}


RESULTS: list[dict] = []
"""Every timed render's numbers, written beside the report as JSON (`--out` with `.json`), for
scripts/peer-alternate to read."""

RADIANT_ARGS: list[str] = []
"""Extra `radiant render` flags for every radiant render (`--radiant-args`)."""


def radiant_render(radiant: Path, scene: Path, method: str, resolution, threads: int, out: Path,
                   *, budget=None, spp=None, seed=0) -> dict:
    integrator, _, sampler = method.partition(":")
    cmd = [str(radiant), "render", str(scene), "--integrator", integrator,
           "--resolution", f"{resolution[0]}x{resolution[1]}", "--threads", str(threads),
           "--seed", str(seed), "-o", str(out), "--progress", "none"]
    if sampler:
        cmd += ["--sampler", sampler]
    cmd += ["--time", repr(float(budget))] if budget is not None else ["--spp", str(spp)]
    cmd += RADIANT_ARGS
    cpu = children_cpu()
    t = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    cpu = children_cpu() - cpu
    if done.returncode != 0:
        raise SystemExit(f"peer-mitsuba: {shlex.join(cmd)} failed:\n{done.stderr}")
    image, meta = read_exr(out)
    seconds = float(meta["renderTimeSeconds"])
    spp_done = int(meta["samplesPerPixel"])
    return {
        "method": f"radiant {method}", "image": image, "spp": spp_done, "seconds": seconds,
        "setup": wall - seconds, "cores": cpu / max(wall, 1e-9),
        "samples": spp_done * resolution[0] * resolution[1],
    }


# ------------------------------------------------------------------------------------------------
# Errors and the mean check
# ------------------------------------------------------------------------------------------------

def rmse(image, ref: Reference, keep) -> tuple[float, float, float]:
    """(RMSE with the reference's variance subtracted, raw RMSE, the reference's own RMSE) over
    the values of pixels where `keep` is true. The first is 0 when the raw error is within the
    reference's own: the image is then closer to the truth than the reference can tell."""
    d2 = ((image - ref.mean()) ** 2)[keep]
    raw = float(d2.mean())
    own = float(ref.halves_variance()[keep].mean())
    return float(np.sqrt(max(raw - own, 0.0))), float(np.sqrt(raw)), float(np.sqrt(own))


def fmt_rmse(r, key):
    value, own = r[key], r[key + "_own"]
    return fmt(value) if value > 0.0 else f"≤ {fmt(own)} (reference noise)"


def fmt_ratio(r, base, key):
    return f"{r[key] / base[key]:.2f}" if r[key] > 0.0 and base[key] > 0.0 else "n/a"


def radiant_check_runs(radiant, toml, method, resolution, threads, spp, work: Path):
    """radiant `method` with the random sampler, CHECK_RUNS seeds of spp / CHECK_RUNS passes each
    (`--spp`: samples per pixel for `path`, passes of 8 samples for `ir`): (the runs' images,
    CHECK_RUNS × H × W × 3, and the samples per pixel of all runs together)."""
    runs = []
    total = 0
    per_run = max(1, spp // CHECK_RUNS)
    for s in range(CHECK_RUNS):
        r = radiant_render(radiant, toml, f"{method.split(':')[0]}:random", resolution, threads,
                           work / f"check-{s}.exr", spp=per_run, seed=1000 + s)
        runs.append(r["image"])
        total += r["spp"]
    return np.stack(runs), total


def _z(diff, var):
    return diff / np.sqrt(var) if var > 0.0 else (0.0 if diff == 0.0 else np.inf)


def check_limits(count: int) -> tuple[float, float]:
    """(limit of the mean of `count` z², limit of the largest |z|) for the mean check.

    radiant's side of each variance is the spread of that statistic over the CHECK_RUNS runs (so
    correlations between pixels, as instant radiosity's shared VPLs make them, are counted), so a
    z is Student-t with ν = CHECK_RUNS − 1 degrees of freedom when radiant's variance dominates:
    E[z²] = ν/(ν − 2), Var[z²] = 3ν²/((ν − 2)(ν − 4)) − E[z²]². The mean of `count` of them is
    allowed Z_LIMIT of its standard deviations above E[z²]; the largest |z| is allowed
    Z_LIMIT + 1 (P(|t₁₅| > 5) ≈ 2·10⁻⁴ per z)."""
    nu = CHECK_RUNS - 1
    mean = nu / (nu - 2)
    var = 3 * nu * nu / ((nu - 2) * (nu - 4)) - mean * mean
    return mean + Z_LIMIT * np.sqrt(var / count), Z_LIMIT + 1.0


def mean_check(runs, ref: Reference) -> dict:
    """z-scores of the difference of radiant's runs' mean and the reference: the whole-image
    mean per channel and CHECK_BLOCKS² block means per channel. Variances: radiant's from the
    spread of each statistic over the runs (divided by their number), Mitsuba's from its passes
    summed over the pixels (its independent sampler makes pixels independent). Agreement: every
    whole-image |z| ≤ Z_LIMIT, and the block z-scores within `check_limits`."""
    k, h, w, _ = runs.shape
    r, var_r = ref.mean(), ref.variance_of_mean()
    result = {"channels": []}
    image_means = runs.mean(axis=(1, 2))  # k × 3
    for c in range(3):
        diff = image_means[:, c].mean() - r[..., c].mean()
        var = image_means[:, c].var(ddof=1) / k + var_r[..., c].sum() / (h * w) ** 2
        result["channels"].append((image_means[:, c].mean(), r[..., c].mean(), _z(diff, var)))
    bh, bw = h // CHECK_BLOCKS, w // CHECK_BLOCKS
    cut = (slice(None), slice(0, bh * CHECK_BLOCKS), slice(0, bw * CHECK_BLOCKS))
    blocks = runs[cut].reshape(k, CHECK_BLOCKS, bh, CHECK_BLOCKS, bw, 3).mean(axis=(2, 4))
    r_blocks = r[cut[1:]].reshape(CHECK_BLOCKS, bh, CHECK_BLOCKS, bw, 3).mean(axis=(1, 3))
    var_r_blocks = (var_r[cut[1:]].reshape(CHECK_BLOCKS, bh, CHECK_BLOCKS, bw, 3)
                    .sum(axis=(1, 3)) / (bh * bw) ** 2)
    var_blocks = blocks.var(axis=0, ddof=1) / k + var_r_blocks
    diff = blocks.mean(axis=0) - r_blocks
    zs = np.array([_z(d, v) for d, v in zip(diff.ravel(), var_blocks.ravel())])
    result["blocks"] = len(zs)
    result["chi2"] = float((zs ** 2).mean())
    result["max_z"] = float(np.abs(zs).max())
    result["chi2_limit"], result["max_z_limit"] = check_limits(len(zs))
    result["agree"] = (all(abs(z) <= Z_LIMIT for *_, z in result["channels"])
                       and result["chi2"] <= result["chi2_limit"]
                       and result["max_z"] <= result["max_z_limit"])
    return result


def _scale_radiance(xml: str, factor: float) -> str:
    def scaled(m):
        values = ", ".join(repr(float(v) * factor) for v in m.group(2).split(","))
        return f"{m.group(1)}{values}\""
    return re.sub(r'(<rgb name="radiance" value=")([^"]*)"', scaled, xml)


CONTROLS = [
    ("light Ke × 1.01", lambda x: _scale_radiance(x, 1.01)),
    ("Mitsuba's default Gaussian pixel filter instead of the box",
     lambda x: x.replace('<rfilter type="box"/>', "")),
    ("aluminium (Mitsuba's `Al` conductor) instead of the ideal mirror",
     lambda x: x.replace('<string name="material" value="none"/>',
                         '<string name="material" value="Al"/>')),
]
"""Negative controls of the mean check (`--controls`): one convention broken on the Mitsuba side
only, each of which the check must report as a disagreement."""


# ------------------------------------------------------------------------------------------------
# Report
# ------------------------------------------------------------------------------------------------

def controls(xml: Path, runs, refs: Path, name: str, resolution, args) -> list[str]:
    """The mean check's negative controls (CONTROLS) that apply to this scene, as report lines."""
    w, h = resolution
    rows = []
    text = xml.read_text()
    for i, (label, edit) in enumerate(CONTROLS):
        broken = edit(text)
        if broken == text:
            continue
        path = xml.with_name(f"control-{i}.xml")
        path.write_text(broken)
        digest = hashlib.sha256(broken.encode()).hexdigest()[:12]
        log(f"{name}: control: {label}")
        m = Mitsuba(path, args.threads)
        ref = render_reference(m, refs / f"{name}-{w}x{h}-{args.reference_spp}spp-{digest}.npz",
                               args.reference_spp)
        c = mean_check(runs, ref)
        zs = ", ".join(f"{z:+.1f}" for *_, z in c["channels"])
        rows.append(f"| {label} | {zs} | {c['chi2']:.2f} | {c['max_z']:.1f} | "
                    f"{'agree (NOT caught)' if c['agree'] else 'disagree (caught)'} |")
    if not rows:
        return []
    return ["Negative controls (one convention broken on the Mitsuba side only, its own "
            "reference of the same spp; each must disagree):", "",
            "| broken convention | whole-image z (R, G, B) | block mean z² | max block |z| | "
            "check |", "|---|---|---|---|---|", *rows, ""]


def scene_arg(spec: str):
    name, _, res = spec.partition("@")
    path = Path(name)
    if not path.exists():
        path = ROOT / "scenes" / name
    if not path.exists():
        raise SystemExit(f"peer-mitsuba: {name}: no such scene (a scene.toml, a folder holding "
                         "one, or a folder under scenes/)")
    resolution = None
    if res:
        try:
            resolution = tuple(int(v) for v in res.lower().split("x"))
            assert len(resolution) == 2 and min(resolution) > 0
        except (ValueError, AssertionError):
            raise SystemExit(f"peer-mitsuba: {spec}: expected SCENE@WIDTHxHEIGHT") from None
    return path, resolution


def off_budget(seconds: float, budget: float) -> str:
    """A mark for a render that missed its budget by more than RETIME_TOLERANCE (radiant renders
    at least one batch; Mitsuba's rate may change under load): not an equal-time row then."""
    if seconds > budget * (1.0 + RETIME_TOLERANCE):
        return " (over budget)"
    if seconds < budget * (1.0 - RETIME_TOLERANCE):
        return " (under budget)"
    return ""


def fmt(x, digits=4):
    return f"{x:.{digits}g}" if np.isfinite(x) else "n/a"


def main(argv=None):
    p = argparse.ArgumentParser(
        prog="scripts/peer-mitsuba",
        description="Equal-time peer check of radiant against Mitsuba 3's path tracer.")
    p.add_argument("scenes", nargs="*", metavar="SCENE[@WxH]",
                   default=["cornell-box@256x256", "cornell-specular@128x128"],
                   help="scene folder or scene.toml (or a folder under scenes/), optional "
                        "resolution [default: cornell-box@256x256 cornell-specular@128x128]")
    p.add_argument("--budget", type=float, action="append", metavar="SECONDS",
                   help="time budget per render (repeat) [default: 2 and 8]")
    p.add_argument("--method", action="append", metavar="INTEGRATOR[:SAMPLER]",
                   help="radiant method (repeat) [default: ir and path]")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--reference-spp", type=int, default=32768,
                   help="samples per pixel of Mitsuba's reference [default: 32768]")
    p.add_argument("--check-spp", type=int, default=1024,
                   help="samples per pixel of radiant's renders for the mean check, split over "
                        f"{CHECK_RUNS} seeds (0: no check) [default: 1024]")
    p.add_argument("--check-method", default="path",
                   help="radiant integrator checked for mean agreement (for ir, --check-spp "
                        "counts passes) [default: path]")
    p.add_argument("--mitsuba-sampler", default="independent",
                   choices=["independent", "stratified", "multijitter", "orthogonal", "ldsampler"],
                   help="Mitsuba's sampler in the timed renders (the reference is always "
                        "independent) [default: independent, Mitsuba's default]")
    p.add_argument("--mitsuba-target", default="host", choices=["host", "avx2"],
                   help="Dr.Jit's LLVM target: host (its own choice, 16 lanes with AVX-512) or "
                        "avx2 (x86-64-v3, 8 lanes: radiant's SIMD level) [default: host]")
    p.add_argument("--check-only", action="store_true",
                   help="the reference and the mean check only, no timed renders")
    p.add_argument("--controls", action="store_true",
                   help="also run the mean check's negative controls (a convention broken on "
                        "the Mitsuba side, each with its own reference)")
    p.add_argument("--out", type=Path, default=ROOT / "target" / "peer" / "peer-mitsuba.md",
                   help="markdown report [default: target/peer/peer-mitsuba.md]")
    p.add_argument("--radiant", type=Path, default=ROOT / "target" / "release" / "radiant")
    p.add_argument("--radiant-args", default="", metavar="FLAGS",
                   help='extra flags for every radiant render, e.g. --radiant-args="--bound inf"')
    p.add_argument("--radiant-seed", type=int, default=0, metavar="SEED",
                   help="seed of radiant's timed renders [default: 0]; instant radiosity's error "
                        "at a few passes is one VPL sequence's, so compare short budgets over "
                        "several seeds")
    args = p.parse_args(argv)
    if any(not b > 0 for b in args.budget or []):
        p.error("--budget must be a positive number of seconds")
    if args.reference_spp < 2:
        p.error("--reference-spp must be at least 2 (its error comes from two halves)")
    RADIANT_ARGS.extend(shlex.split(args.radiant_args))
    budgets = args.budget or [2.0, 8.0]
    methods = args.method or ["ir", "path"]
    work_root = ROOT / "target" / "peer"
    if not args.radiant.exists():
        raise SystemExit(f"peer-mitsuba: {args.radiant} is missing: run cargo build --release")

    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")
    host_target = llvm_target(args.mitsuba_target)

    started = datetime.datetime.now(datetime.timezone.utc)
    load_before = uptime()
    host = machine()
    host["target"] = host_target
    try:
        commit = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"],
                                capture_output=True, text=True).stdout.strip() or "unknown"
    except OSError:
        commit = "unknown"
    sections = []
    for spec in args.scenes:
        path, resolution = scene_arg(spec)
        try:
            scene = mitsuba_scene.load(path, resolution)
            w, h = scene.resolution
            work = work_root / "scenes" / f"{scene.name}-{w}x{h}"
            xml, digest = mitsuba_scene.write(scene, work)
        except (mitsuba_scene.SceneError, KeyError, OSError) as e:
            raise SystemExit(f"peer-mitsuba: {e}") from None
        toml = scene.source
        log(f"{scene.name} {w}x{h}: {xml.relative_to(ROOT)} (digest {digest})")
        m = Mitsuba(xml, args.threads)
        timed = m
        if args.mitsuba_sampler != "independent":
            timed = Mitsuba(mitsuba_scene.write(scene, work, args.mitsuba_sampler)[0],
                            args.threads, args.mitsuba_sampler)
        mask = m.emitter_mask()
        keep_all = np.ones((h, w), dtype=bool)
        keep_ne = ~mask
        refs = work_root / "references"
        refs.mkdir(parents=True, exist_ok=True)
        ref = render_reference(m, refs / f"{scene.name}-{w}x{h}-{args.reference_spp}spp-"
                                         f"{digest}.npz", args.reference_spp)
        mi.Bitmap(ref.mean().astype(np.float32)).write(str(work / "reference.exr"))
        ref_all = float(np.sqrt(ref.halves_variance().mean()))
        ref_ne = float(np.sqrt(ref.halves_variance()[keep_ne].mean()))
        lines = [f"## {scene.name}, {w}×{h}", ""]
        lines.append(
            f"Reference: Mitsuba 3 `path`, {ref.passes * ref.spp_per_pass} spp ({ref.passes} "
            f"passes of {ref.spp_per_pass}, {ref.seconds:.0f} s of rendering"
            f"{', cached' if ref.cached else ''}); its own RMSE from two halves: "
            f"{fmt(ref_all)} over all pixels, {fmt(ref_ne)} without emitter pixels (subtracted "
            f"as variance from the RMSEs below). Emitter mask: {int(mask.sum())} of {w * h} "
            "pixels.")
        lines.append("")
        if args.check_spp > 0:
            runs, check_spp = radiant_check_runs(args.radiant, toml, args.check_method,
                                                 (w, h), args.threads, args.check_spp, work)
            c = mean_check(runs, ref)
            method = args.check_method.split(":")[0]
            lines.append(
                f"Mean check, radiant `{method}` ({check_spp} spp, random sampler, "
                f"{CHECK_RUNS} seeds) against the reference: "
                f"**{'agree' if c['agree'] else 'DISAGREE'}**.")
            lines.append("")
            lines.append("| channel | radiant mean | Mitsuba mean | z |")
            lines.append("|---|---|---|---|")
            for name, (xm, rm, z) in zip("RGB", c["channels"]):
                lines.append(f"| {name} | {xm:.6f} | {rm:.6f} | {z:+.2f} |")
            lines.append("")
            lines.append(
                f"Block means ({CHECK_BLOCKS}×{CHECK_BLOCKS} blocks × 3 channels = {c['blocks']} "
                f"z-scores): mean z² = {c['chi2']:.2f} (limit {c['chi2_limit']:.2f}), "
                f"max |z| = {c['max_z']:.2f} (limit {c['max_z_limit']:.1f}); whole-image |z| "
                f"limit {Z_LIMIT:.0f}.")
            lines.append("")
            if args.controls:
                lines += controls(xml, runs, refs, scene.name, (w, h), args)
        for i, budget in enumerate([] if args.check_only else budgets):
            log(f"{scene.name}: {budget:g} s, Mitsuba")
            rows = [mitsuba_timed(timed, budget, seed=16 * i)]
            for method in methods:
                log(f"{scene.name}: {budget:g} s, radiant {method}")
                out = work / f"radiant-{method.replace(':', '-')}-{budget:g}s.exr"
                rows.append(radiant_render(args.radiant, toml, method, (w, h), args.threads, out,
                                           budget=budget, seed=args.radiant_seed))
            for r in rows:
                r["rmse_all"], r["raw_all"], r["rmse_all_own"] = rmse(r["image"], ref, keep_all)
                r["rmse_ne"], r["raw_ne"], r["rmse_ne_own"] = rmse(r["image"], ref, keep_ne)
            base = rows[0]
            for r in rows:
                RESULTS.append({
                    "scene": scene.name, "resolution": [w, h], "budget": budget,
                    "method": r["method"], "seconds": r["seconds"], "spp": r["spp"],
                    "samples_per_second": r["samples"] / r["seconds"], "cores": r["cores"],
                    "rmse_all": r["rmse_all"], "rmse_non_emitter": r["rmse_ne"],
                    "samples_per_second_ratio": (r["samples"] / r["seconds"])
                    / (base["samples"] / base["seconds"]),
                    "rmse_non_emitter_ratio": r["rmse_ne"] / base["rmse_ne"]
                    if base["rmse_ne"] > 0.0 else None,
                    "off_budget": off_budget(r["seconds"], budget).strip(" ()") or None,
                })
            lines.append(f"### {budget:g} s, {args.threads} threads")
            lines.append("")
            lines.append("| method | seconds | setup s | spp | samples/s | cores used | RMSE all "
                         "| RMSE non-emitter | ratio all | ratio non-emitter |")
            lines.append("|---|---|---|---|---|---|---|---|---|---|")
            for r in rows:
                lines.append(
                    f"| {r['method']} | {r['seconds']:.2f}{off_budget(r['seconds'], budget)} | "
                    f"{r['setup']:.2f} | {r['spp']} | "
                    f"{r['samples'] / r['seconds'] / 1e6:.2f} M | {r['cores']:.2f} | "
                    f"{fmt_rmse(r, 'rmse_all')} | {fmt_rmse(r, 'rmse_ne')} | "
                    f"{fmt_ratio(r, base, 'rmse_all')} | {fmt_ratio(r, base, 'rmse_ne')} |")
            lines.append("")
            raw = ", ".join(f"{r['method']} {fmt(r['raw_all'])} / {fmt(r['raw_ne'])}" for r in rows)
            lines.append(f"Raw RMSE (reference variance not subtracted), all / non-emitter: {raw}.")
            lines.append("")
        sections.append("\n".join(lines))
        write_report(args, started, commit, host, load_before, sections, final=False)
    write_report(args, started, commit, host, load_before, sections, final=True)


def write_report(args, started, commit, host, load_before, sections, final):
    """The markdown report so far (rewritten after each scene, so a long run shows progress)."""
    import drjit as dr
    import mitsuba as mi
    load_after = uptime() if final else "(still running)"
    head = [
        "# Peer check against Mitsuba 3", "",
        f"Run {started:%Y-%m-%d %H:%M} UTC: `scripts/peer-mitsuba {shlex.join(sys.argv[1:])}`"
        f" (radiant {commit}, Mitsuba {mi.__version__} `{mi.variant()}`, Dr.Jit "
        f"{dr.__version__}).", "",
        f"Machine: {host['model']}, {host['cpus']} CPUs ({host['threads_per_core']} threads per "
        f"core); {args.threads} threads for both renderers. Mitsuba's kernels: "
        f"{host['target']}.", "",
        f"Load before: `{load_before}`; after: `{load_after}`.", "",
        "Seconds: the timed render (Mitsuba: one `mi.render` call, JIT compile excluded; radiant: "
        "its render loop, `--time`); setup: what is not counted (scene load, BVH, compile, "
        "Mitsuba's calibration renders, radiant's EXR write). Samples/s = spp × pixels / seconds; "
        "cores used = CPU time / wall time of the timed part (radiant: of the whole process). "
        "RMSE over channel values against the reference, its variance subtracted; ratio = "
        "method's RMSE / Mitsuba's.", "",
    ]
    text = "\n".join(head) + "\n" + "\n".join(sections)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    args.out.with_suffix(".json").write_text(json.dumps(RESULTS, indent=1))
    if final:
        print(text)
        log(f"wrote {args.out}")


if __name__ == "__main__":
    main()
