//! Ray throughput through radiant's Embree wrapper, next to raw Embree called from C on the
//! identical workload, in the same process.
//!
//! Scenes: (a) the classic Cornell box (5 walls, 2 blocks, the light: 32 triangles) seen from
//! (278, 273, −800); (b) 64 UV spheres of 64 × 128 segments in a 12-triangle box, 1,032,204
//! triangles. Ray sets, generated once and not timed:
//! - camera: one ray per pixel centre, in scanline order (coherent);
//! - diffuse: from each camera hit, a cosine-distributed bounce (incoherent);
//! - shadow pairs: segments between independent uniform points on the surfaces;
//! - VPL gather: each camera hit (of every other row and column) to each of 4 VPLs on the
//!   surfaces, VPL-major (for each VPL, all hits in scanline order);
//! - ir gather, both orders of the renderer's own pattern: octets of 8 neighbouring camera hits
//!   (every 8th row) against 8 VPLs, VPL-major within each octet (a packet: 8 receivers to one
//!   VPL, what `ir` traces) or receiver-major (a packet: one receiver to 8 VPLs, what it traced
//!   before the octet wavefront).
//!
//! Camera images are 256²; every set stays under ~2 MiB and is traced repeatedly (about 1M rays a
//! run on the Cornell box, 256k on the big scene), because a renderer traces per-tile batches
//! that sit in cache: with 30 MB sets the bench measured memory streaming instead.
//!
//! Each set is traced single-ray ([`Accel::intersect`]/[`Accel::occluded`]) and as batches
//! (packets of 8 inside) on rayon pools of 1 and 2 threads, in tasks of 4096 rays: the gather
//! sets' batches as `ir` traces them, segments pushed into [`SegmentPackets`] and answered by
//! [`Accel::occlude_segments`]; the other sets' through `intersect_batch`/`occluded_batch`. The
//! raw-C baseline ([`radiant::embree::baseline`], `ffi/embree_bench.c`) traces the same
//! committed scene with the same rays, repeats and task size through `rtcIntersect1`/
//! `rtcOccluded1`/`rtcIntersect8`/`rtcOccluded8` directly, FTZ/DAZ set once per thread, timed
//! inside C; both must count the same hits. Wrapper and C runs alternate (ABBA); the table shows
//! medians and the median of the per-pair ratios, by wall time and by CPU time (the machine is
//! shared: CPU time counts only the time our threads ran). Then robust mode and build quality
//! are compared, and Embree's packet widths in raw C (1, 8 and 16 rays, without and with the
//! coherence hint; the renderer traces all three widths).
//! Arguments (after `--`) pick sections: `cornell`, `big`, `robust`, `width`, `build` (default:
//! all).

use std::cell::RefCell;
use std::time::Instant;

use glam::{Vec2, Vec3};
use radiant::camera::{Camera, CameraDesc};
use radiant::embree::baseline::{RawQuery, RawRays};
use radiant::embree::{
    Accel, BuildOptions, BuildQuality, Coherence, Device, Hit, SceneBuilder, SegmentPackets,
};
use radiant::geometry::{Frame, Ray};
use radiant::sampling::warp::{square_to_cosine_hemisphere, square_to_uniform_triangle};
use radiant::sampling::{Distribution1D, Sampler, SamplerKind};
use rayon::prelude::*;

mod common;
use common::{spheres_in_a_box, Mesh};

/// The Cornell box measurements (cornell box data, Cornell University Program of Computer
/// Graphics), front side open.
fn cornell_box() -> (Mesh, CameraDesc) {
    let mut m = Mesh::new();
    let quads: [[[f32; 3]; 4]; 16] = [
        // floor, ceiling, back, right (green), left (red)
        [
            [552.8, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 559.2],
            [549.6, 0.0, 559.2],
        ],
        [
            [556.0, 548.8, 0.0],
            [556.0, 548.8, 559.2],
            [0.0, 548.8, 559.2],
            [0.0, 548.8, 0.0],
        ],
        [
            [549.6, 0.0, 559.2],
            [0.0, 0.0, 559.2],
            [0.0, 548.8, 559.2],
            [556.0, 548.8, 559.2],
        ],
        [
            [0.0, 0.0, 559.2],
            [0.0, 0.0, 0.0],
            [0.0, 548.8, 0.0],
            [0.0, 548.8, 559.2],
        ],
        [
            [552.8, 0.0, 0.0],
            [549.6, 0.0, 559.2],
            [556.0, 548.8, 559.2],
            [556.0, 548.8, 0.0],
        ],
        // light, just below the ceiling
        [
            [343.0, 548.7, 227.0],
            [343.0, 548.7, 332.0],
            [213.0, 548.7, 332.0],
            [213.0, 548.7, 227.0],
        ],
        // short block
        [
            [130.0, 165.0, 65.0],
            [82.0, 165.0, 225.0],
            [240.0, 165.0, 272.0],
            [290.0, 165.0, 114.0],
        ],
        [
            [290.0, 0.0, 114.0],
            [290.0, 165.0, 114.0],
            [240.0, 165.0, 272.0],
            [240.0, 0.0, 272.0],
        ],
        [
            [130.0, 0.0, 65.0],
            [130.0, 165.0, 65.0],
            [290.0, 165.0, 114.0],
            [290.0, 0.0, 114.0],
        ],
        [
            [82.0, 0.0, 225.0],
            [82.0, 165.0, 225.0],
            [130.0, 165.0, 65.0],
            [130.0, 0.0, 65.0],
        ],
        [
            [240.0, 0.0, 272.0],
            [240.0, 165.0, 272.0],
            [82.0, 165.0, 225.0],
            [82.0, 0.0, 225.0],
        ],
        // tall block
        [
            [423.0, 330.0, 247.0],
            [265.0, 330.0, 296.0],
            [314.0, 330.0, 456.0],
            [472.0, 330.0, 406.0],
        ],
        [
            [423.0, 0.0, 247.0],
            [423.0, 330.0, 247.0],
            [472.0, 330.0, 406.0],
            [472.0, 0.0, 406.0],
        ],
        [
            [472.0, 0.0, 406.0],
            [472.0, 330.0, 406.0],
            [314.0, 330.0, 456.0],
            [314.0, 0.0, 456.0],
        ],
        [
            [314.0, 0.0, 456.0],
            [314.0, 330.0, 456.0],
            [265.0, 330.0, 296.0],
            [265.0, 0.0, 296.0],
        ],
        [
            [265.0, 0.0, 296.0],
            [265.0, 330.0, 296.0],
            [423.0, 330.0, 247.0],
            [423.0, 0.0, 247.0],
        ],
    ];
    for q in quads {
        m.quad(q);
    }
    let camera = CameraDesc {
        eye: Vec3::new(278.0, 273.0, -800.0),
        target: Vec3::new(278.0, 273.0, 0.0),
        up: Vec3::Y,
        fov_y_degrees: 39.3077,
    };
    (m, camera)
}

/// Rays traced `repeat` times per run: sets are kept small enough (≤ 2 MiB) to sit in cache,
/// as a renderer's per-tile batches do, so the bench measures tracing, not memory streaming.
struct RaySet {
    rays: Vec<Ray>,
    /// The (origin, end) of each ray, for shadow sets the renderer traces as segments (`ir`'s
    /// gather: [`SegmentPackets`]); empty otherwise.
    segments: Vec<(Vec3, Vec3)>,
    repeat: usize,
}

impl RaySet {
    /// `rays` repeated to about `per_run` rays per run.
    fn new(rays: Vec<Ray>, per_run: usize) -> Self {
        let repeat = per_run.div_ceil(rays.len().max(1));
        RaySet {
            rays,
            segments: Vec::new(),
            repeat,
        }
    }

    /// Shadow segments, traced in batches as `ir`'s gather traces them; their rays are
    /// `Ray::segment` of the same ends, so the raw-C baseline traces the identical rays.
    fn segments(segments: Vec<(Vec3, Vec3)>, per_run: usize) -> Self {
        let rays = segments.iter().map(|&(o, e)| Ray::segment(o, e)).collect();
        RaySet {
            segments,
            ..RaySet::new(rays, per_run)
        }
    }
    fn len(&self) -> usize {
        self.rays.len() * self.repeat
    }
}

/// The ray sets traced for one scene.
struct RaySets {
    camera: RaySet,
    diffuse: RaySet,
    shadow_pairs: RaySet,
    gather: RaySet,
    octets_vpl_major: RaySet,
    receiver_major: RaySet,
}

/// A uniform point on the mesh surface and its geometric normal (triangles chosen by area).
fn surface_point(mesh: &Mesh, areas: &Distribution1D, u: f32, uv: Vec2) -> (Vec3, Vec3) {
    let (i, _, _) = areas.sample(u);
    let [a, b, c] = mesh.triangle(i);
    let bary = square_to_uniform_triangle(uv);
    let p = a * (1.0 - bary.x - bary.y) + b * bary.x + c * bary.y;
    (p, (b - a).cross(c - a))
}

fn ray_sets(
    mesh: &Mesh,
    accel: &Accel,
    desc: &CameraDesc,
    side: u32,
    pairs: usize,
    per_run: usize,
    sampler: &Sampler,
) -> RaySets {
    let cam = Camera::new(desc, side, side).expect("valid bench camera");
    let camera: Vec<Ray> = (0..side * side)
        .map(|i| cam.generate_ray(Vec2::new((i % side) as f32 + 0.5, (i / side) as f32 + 0.5)))
        .collect();
    let hits: Vec<(Vec3, Vec3, Vec3)> = camera
        .iter()
        .filter_map(|r| accel.intersect(r).map(|h| (r.at(h.t), h.ng, r.dir)))
        .collect();
    let diffuse: Vec<Ray> = hits
        .iter()
        .enumerate()
        .map(|(i, &(p, ng, d))| {
            let n = if ng.dot(d) > 0.0 { -ng } else { ng }.normalize();
            let mut u = sampler.pixel_sample(i as u32, 0, 0);
            let w = Frame::from_normal(n).to_world(square_to_cosine_hemisphere(u.next_2d()));
            Ray::spawn(p, n, w)
        })
        .collect();
    let areas: Vec<f64> = (0..mesh.triangles.len())
        .map(|i| {
            let [a, b, c] = mesh.triangle(i);
            f64::from((b - a).cross(c - a).length())
        })
        .collect();
    let areas = Distribution1D::new(&areas).expect("mesh has area");
    let shadow_pairs: Vec<Ray> = (0..pairs as u64)
        .map(|i| {
            let mut u = sampler.light_path(i);
            let (p, np) = surface_point(mesh, &areas, u.next_1d(), u.next_2d());
            let (q, nq) = surface_point(mesh, &areas, u.next_1d(), u.next_2d());
            Ray::shadow(p, np, q, Some(nq))
        })
        .collect();
    let vpls: Vec<(Vec3, Vec3)> = (0..4u64)
        .map(|i| {
            let mut u = sampler.light_path(500_000 + i);
            surface_point(mesh, &areas, u.next_1d(), u.next_2d())
        })
        .collect();
    // The gather set uses the hits of every other pixel row and column, so its 4 VPLs × hits
    // stay as small as the other sets.
    let gather_hits: Vec<(Vec3, Vec3, Vec3)> = camera
        .iter()
        .enumerate()
        .filter(|(i, _)| (*i as u32 % side) % 2 == 0 && (*i as u32 / side) % 2 == 0)
        .filter_map(|(_, r)| accel.intersect(r).map(|h| (r.at(h.t), h.ng, r.dir)))
        .collect();
    let gather: Vec<(Vec3, Vec3)> = vpls
        .iter()
        .flat_map(|&(q, nq)| {
            gather_hits
                .iter()
                .map(move |&(p, ng, _)| Ray::shadow_ends(p, ng, q, Some(nq)))
        })
        .collect();
    // The renderer's own gather patterns: octets of 8 neighbouring pixels of a row (every 8th
    // row: the sets stay small) against 8 VPLs (about the shadow rays per camera sample of the
    // default `ir`), in both orders the gather could use: VPL-major within each octet (each
    // packet: 8 receivers to one VPL; `ir`'s octet wavefront) and receiver-major (each packet:
    // one receiver to its 8 VPLs; `ir` before it).
    let octet_hits: Vec<(Vec3, Vec3)> = camera
        .iter()
        .enumerate()
        .filter(|(i, _)| (*i as u32 / side) % 8 == 0)
        .filter_map(|(_, r)| accel.intersect(r).map(|h| (r.at(h.t), h.ng)))
        .collect();
    let octet_vpls: Vec<(Vec3, Vec3)> = (0..8u64)
        .map(|i| {
            let mut u = sampler.light_path(600_000 + i);
            surface_point(mesh, &areas, u.next_1d(), u.next_2d())
        })
        .collect();
    let pair =
        |&(p, ng): &(Vec3, Vec3), &(q, nq): &(Vec3, Vec3)| Ray::shadow_ends(p, ng, q, Some(nq));
    let octets_vpl_major: Vec<(Vec3, Vec3)> = octet_hits
        .chunks(8)
        .flat_map(|octet| {
            octet_vpls
                .iter()
                .flat_map(move |v| octet.iter().map(move |h| pair(h, v)))
        })
        .collect();
    let receiver_major: Vec<(Vec3, Vec3)> = octet_hits
        .iter()
        .flat_map(|h| octet_vpls.iter().map(move |v| pair(h, v)))
        .collect();
    RaySets {
        camera: RaySet::new(camera, per_run),
        diffuse: RaySet::new(diffuse, per_run),
        shadow_pairs: RaySet::new(shadow_pairs, per_run),
        gather: RaySet::segments(gather, per_run),
        octets_vpl_major: RaySet::segments(octets_vpl_major, per_run),
        receiver_major: RaySet::segments(receiver_major, per_run),
    }
}

#[derive(Clone, Copy)]
enum Query {
    Intersect,
    Occluded,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Mode {
    Single,
    Batch,
}

/// Alternating wrapper / raw-C pairs per table row.
const RUNS: usize = 7;

/// Rays handed to one rayon task: enough to amortise scheduling, small enough to balance 2
/// threads.
const TASK_RAYS: usize = 4096;

/// Traces `rays` once on `pool`; returns the number of hits (so the work cannot be elided).
fn trace(pool: &rayon::ThreadPool, accel: &Accel, rays: &RaySet, q: Query, mode: Mode) -> usize {
    thread_local! {
        // One output buffer per worker thread, allocated once: a buffer per rayon job would put
        // malloc (above 128 KiB, mmap and page faults) into the measurement.
        static BUFFERS: RefCell<(Vec<Option<Hit>>, Vec<bool>, SegmentPackets)> =
            RefCell::new((vec![None; TASK_RAYS], vec![false; TASK_RAYS], Default::default()));
    }
    let chunks: Vec<&[Ray]> = rays.rays.chunks(TASK_RAYS).collect();
    let segment_chunks: Vec<&[(Vec3, Vec3)]> = rays.segments.chunks(TASK_RAYS).collect();
    // All repeats in one parallel loop over (repeat, chunk) tasks, as the raw-C baseline hands
    // them out: no join between repeats where one thread would wait for the other.
    pool.install(|| {
        (0..rays.repeat * chunks.len())
            .into_par_iter()
            .map(|task| {
                let chunk = chunks[task % chunks.len()];
                BUFFERS.with_borrow_mut(|(hits, occ, packets)| match (q, mode) {
                    (Query::Intersect, Mode::Single) => chunk
                        .iter()
                        .filter(|r| accel.intersect(r).is_some())
                        .count(),
                    (Query::Occluded, Mode::Single) => {
                        chunk.iter().filter(|r| accel.occluded(r)).count()
                    }
                    (Query::Intersect, Mode::Batch) => {
                        let hits = &mut hits[..chunk.len()];
                        accel.intersect_batch(chunk, hits);
                        hits.iter().filter(|h| h.is_some()).count()
                    }
                    // `ir`'s gather: segments pushed straight into packets, one call.
                    (Query::Occluded, Mode::Batch) if !segment_chunks.is_empty() => {
                        packets.clear();
                        for &(origin, end) in segment_chunks[task % segment_chunks.len()] {
                            packets.push(origin, end);
                        }
                        accel.occlude_segments(packets);
                        (0..packets.len()).filter(|&i| packets.occluded(i)).count()
                    }
                    (Query::Occluded, Mode::Batch) => {
                        let occ = &mut occ[..chunk.len()];
                        accel.occluded_batch(chunk, occ);
                        occ.iter().filter(|&&o| o).count()
                    }
                })
            })
            .sum()
    })
}

/// CPU time of all threads of this process so far, in seconds (Linux: the sum of the first field
/// of `/proc/self/task/*/schedstat`, in ns). The machine is shared, so wall time alone mixes in
/// other processes; CPU time counts only the time our threads actually ran.
fn process_cpu_seconds() -> Option<f64> {
    let mut total_ns = 0u64;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        total_ns += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(total_ns as f64 * 1e-9)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Median CPU-time throughput (Mrays per CPU-second per thread) through the wrapper over `runs`
/// runs, after one warm-up run.
fn cpu_mrays_per_s(
    pool: &rayon::ThreadPool,
    accel: &Accel,
    rays: &RaySet,
    q: Query,
    mode: Mode,
    runs: usize,
) -> f64 {
    std::hint::black_box(wrapper_run(pool, accel, rays, q, mode));
    median(
        (0..runs)
            .map(|_| wrapper_run(pool, accel, rays, q, mode).1)
            .collect(),
    )
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("rayon pool")
}

fn build(device: &Device, mesh: &Mesh, options: BuildOptions) -> (Accel, f64) {
    let t0 = Instant::now();
    let mut b = SceneBuilder::new(device).expect("scene");
    b.add_triangles(&mesh.positions, &mesh.triangles)
        .expect("valid bench mesh");
    let accel = b.commit(options).expect("commit");
    (accel, t0.elapsed().as_secs_f64())
}

/// One ray kind of the table, with its rays in both forms.
struct Scenario<'a> {
    name: &'a str,
    rays: &'a RaySet,
    /// The same rays as plain floats for the raw-C baseline.
    raw: RawRays,
    query: Query,
}

impl<'a> Scenario<'a> {
    fn new(name: &'a str, rays: &'a RaySet, query: Query) -> Self {
        let raw = RawRays::new(&rays.rays).expect("bench rays are traceable");
        Scenario {
            name,
            rays,
            raw,
            query,
        }
    }
}

/// The raw-C query that `q` in `mode` is compared against.
fn raw_query(q: Query, mode: Mode) -> RawQuery {
    match (q, mode) {
        (Query::Intersect, Mode::Single) => RawQuery::Intersect1,
        (Query::Occluded, Mode::Single) => RawQuery::Occluded1,
        (Query::Intersect, Mode::Batch) => RawQuery::Intersect8,
        (Query::Occluded, Mode::Batch) => RawQuery::Occluded8,
    }
}

/// One timed run: (wall Mrays/s, CPU Mrays/s, hits).
type Run = (f64, f64, u64);

/// One run through the wrapper on `pool`.
fn wrapper_run(
    pool: &rayon::ThreadPool,
    accel: &Accel,
    rays: &RaySet,
    q: Query,
    mode: Mode,
) -> Run {
    let threads = pool.current_num_threads() as f64;
    let mrays = rays.len() as f64 / 1e6;
    let c0 = process_cpu_seconds();
    let t0 = Instant::now();
    let hits = std::hint::black_box(trace(pool, accel, rays, q, mode));
    let wall = t0.elapsed().as_secs_f64();
    let cpu = match (c0, process_cpu_seconds()) {
        (Some(a), Some(b)) if b > a => (b - a) / threads,
        _ => wall,
    };
    (mrays / wall, mrays / cpu, hits as u64)
}

/// One run of the raw-C baseline on `threads` threads, same rays, same repeats, same tasks.
fn raw_run(accel: &Accel, s: &Scenario, mode: Mode, threads: usize) -> Run {
    let run = accel
        .trace_raw_c(
            &s.raw,
            s.rays.repeat,
            TASK_RAYS,
            (raw_query(s.query, mode), Coherence::Incoherent),
            threads,
        )
        .expect("raw-C baseline");
    let mrays = s.rays.len() as f64 / 1e6;
    (
        mrays / run.wall_seconds,
        mrays / (run.cpu_seconds / threads as f64),
        run.hits,
    )
}

/// Prints, per ray kind × mode × threads, wrapper and raw-C throughput on the identical workload
/// and their ratio. The two alternate run by run (after one warm-up each, in ABBA order), so a
/// change in the machine's load hits both; rates are medians of `runs`, ratios medians of the
/// per-pair ratios.
fn table(
    scene: &str,
    accel: &Accel,
    scenarios: &[Scenario],
    runs: usize,
    pools: &[rayon::ThreadPool],
) {
    println!(
        "\n{scene}: Mrays/s, median of {runs} alternating runs. wall = rays / wall time; \
         cpu = rays / (CPU time of the tracing threads / threads); ratio = wrapper / raw C, \
         median of the per-pair ratios"
    );
    println!(
        "| rays | mode | thr | wrapper wall | raw C wall | ratio wall | wrapper cpu | raw C cpu | ratio cpu |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for s in scenarios {
        for mode in [Mode::Single, Mode::Batch] {
            for p in pools {
                let threads = p.current_num_threads();
                std::hint::black_box(wrapper_run(p, accel, s.rays, s.query, mode));
                std::hint::black_box(raw_run(accel, s, mode, threads));
                let (mut w, mut c) = (Vec::new(), Vec::new());
                for k in 0..runs {
                    // ABBA order: a load drift during the pair hits both sides alike.
                    let (wr, cr) = if k % 2 == 0 {
                        let wr = wrapper_run(p, accel, s.rays, s.query, mode);
                        (wr, raw_run(accel, s, mode, threads))
                    } else {
                        let cr = raw_run(accel, s, mode, threads);
                        (wrapper_run(p, accel, s.rays, s.query, mode), cr)
                    };
                    // Same scene, same rays: the same answers, or the comparison is void.
                    assert_eq!(
                        wr.2, cr.2,
                        "{} {mode:?}: wrapper and raw C disagree",
                        s.name
                    );
                    w.push(wr);
                    c.push(cr);
                }
                let med = |v: &[Run], f: fn(&Run) -> f64| median(v.iter().map(f).collect());
                // Ratios are medians of the per-pair ratios (each pair ran back to back).
                let ratio = |f: fn(&Run) -> f64| {
                    median(w.iter().zip(&c).map(|(a, b)| f(a) / f(b)).collect())
                };
                let (ww, wc) = (med(&w, |r| r.0), med(&w, |r| r.1));
                let (cw, cc) = (med(&c, |r| r.0), med(&c, |r| r.1));
                let (rw, rc) = (ratio(|r| r.0), ratio(|r| r.1));
                println!(
                    "| {} | {} | {} | {:.2} | {:.2} | {:.3} | {:.2} | {:.2} | {:.3} |",
                    s.name,
                    if mode == Mode::Single {
                        "single"
                    } else {
                        "batch8"
                    },
                    threads,
                    ww,
                    cw,
                    rw,
                    wc,
                    cc,
                    rc
                );
            }
        }
    }
}

/// The renderer's build of `mesh`: robust, quality high ([`BuildOptions::default`]'s choice).
fn robust_build(device: &Device, mesh: &Mesh) -> Accel {
    build(
        device,
        mesh,
        BuildOptions {
            robust: true,
            quality: BuildQuality::High,
        },
    )
    .0
}

fn robust_cost(scene: &str, device: &Device, mesh: &Mesh, sets: &RaySets, runs: usize) {
    let p = pool(1);
    println!(
        "\n{scene}: robust mode cost, 1 thread, quality high, Mrays per CPU-second (median of {runs})"
    );
    println!(
        "{:<24} {:>7} {:>9} {:>9} {:>7}",
        "rays", "mode", "fast", "robust", "cost"
    );
    let (fast, _) = build(
        device,
        mesh,
        BuildOptions {
            robust: false,
            quality: BuildQuality::High,
        },
    );
    let robust = robust_build(device, mesh);
    for (name, rays, q) in [
        ("camera", &sets.camera, Query::Intersect),
        ("diffuse bounce", &sets.diffuse, Query::Intersect),
        ("shadow, random pairs", &sets.shadow_pairs, Query::Occluded),
        ("shadow, VPL gather", &sets.gather, Query::Occluded),
    ] {
        for mode in [Mode::Single, Mode::Batch] {
            let a = cpu_mrays_per_s(&p, &fast, rays, q, mode, runs);
            let b = cpu_mrays_per_s(&p, &robust, rays, q, mode, runs);
            println!(
                "{:<24} {:>7} {:>9.2} {:>9.2} {:>6.1}%",
                name,
                if mode == Mode::Single {
                    "single"
                } else {
                    "batch8"
                },
                a,
                b,
                100.0 * (1.0 - b / a)
            );
        }
    }
}

/// Embree's packet widths against each other in raw C, robust build (the renderer's), 1 thread:
/// Mrays per CPU-second, fastest of `runs`, for single rays and packets of 8 and 16 consecutive
/// rays of each set, every query with Embree's `coherence` hint. This is what Embree's widest
/// packets give a 16-lane wavefront on an AVX-512 CPU, as Mitsuba's kernels trace there
/// (docs/performance.md, "Sixteenth round"), and what the hint gives each pattern ("Twenty-first
/// round"). Consecutive rays of the camera and diffuse sets are neighbouring pixels of a row, of
/// the gather set neighbouring receivers to one VPL; random pairs are incoherent.
fn packet_widths(
    scene: &str,
    device: &Device,
    mesh: &Mesh,
    sets: &RaySets,
    runs: usize,
    coherence: Coherence,
) {
    println!(
        "\n{scene}: packet width in raw C, robust build, {coherence:?} hint, 1 thread, \
         Mrays per CPU-second (fastest of {runs})"
    );
    println!(
        "{:<24} {:>8} {:>8} {:>8} {:>7} {:>7}",
        "rays", "single", "8", "16", "8/1", "16/1"
    );
    let robust = robust_build(device, mesh);
    for (name, rays, queries) in [
        (
            "camera",
            &sets.camera,
            [
                RawQuery::Intersect1,
                RawQuery::Intersect8,
                RawQuery::Intersect16,
            ],
        ),
        (
            "diffuse bounce",
            &sets.diffuse,
            [
                RawQuery::Intersect1,
                RawQuery::Intersect8,
                RawQuery::Intersect16,
            ],
        ),
        (
            "shadow, random pairs",
            &sets.shadow_pairs,
            [
                RawQuery::Occluded1,
                RawQuery::Occluded8,
                RawQuery::Occluded16,
            ],
        ),
        (
            "shadow, VPL gather",
            &sets.gather,
            [
                RawQuery::Occluded1,
                RawQuery::Occluded8,
                RawQuery::Occluded16,
            ],
        ),
    ] {
        let raw = RawRays::new(&rays.rays).expect("bench rays are traceable");
        let mut hits = None;
        let rates = queries.map(|q| {
            let best = (0..runs)
                .map(|_| {
                    let run = robust
                        .trace_raw_c(&raw, rays.repeat, TASK_RAYS, (q, coherence), 1)
                        .expect("raw-C baseline");
                    // Every width traces the same rays: the same hits.
                    assert!(hits.is_none_or(|h| h == run.hits), "{name}: hits differ");
                    hits = Some(run.hits);
                    rays.len() as f64 / 1e6 / run.cpu_seconds
                })
                .fold(0.0f64, f64::max);
            best
        });
        println!(
            "{:<24} {:>8.2} {:>8.2} {:>8.2} {:>6.2}x {:>6.2}x",
            name,
            rates[0],
            rates[1],
            rates[2],
            rates[1] / rates[0],
            rates[2] / rates[0]
        );
    }
}

fn build_times(scene: &str, device: &Device, mesh: &Mesh) {
    println!("\n{scene}: build time (device threads = 2), seconds");
    for quality in [BuildQuality::Medium, BuildQuality::High] {
        for robust in [false, true] {
            let (_, t) = build(device, mesh, BuildOptions { robust, quality });
            println!(
                "  quality {:<7} robust {:<5} {:>7.3} s",
                format!("{quality:?}"),
                robust,
                t
            );
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let wants = |s: &str| args.is_empty() || args.iter().any(|a| a == s);
    let started = Instant::now();
    let device = Device::new(Some(2)).expect("Embree device");
    let props = device.properties();
    println!(
        "Embree {} (headers {}), native 8-wide packets: {}, tasking {:?}",
        props.version, props.header_major, props.native_packet8, props.tasking_system
    );
    let sampler = Sampler::new(SamplerKind::Random, 2024, (1024, 1024));
    let pools = [pool(1), pool(2)];
    // The table uses the faster, non-robust build: the wrapper's cost per ray is fixed, so the
    // cheaper Embree's own work, the stricter the ratio. Robust mode (our default) is costed
    // separately below.
    let options = BuildOptions {
        robust: false,
        quality: BuildQuality::High,
    };
    println!(
        "default build options: {:?}; table built with {options:?}",
        BuildOptions::default()
    );

    let (cornell, cornell_cam) = cornell_box();
    let (cornell_accel, _) = build(&device, &cornell, options);
    let cornell_sets = ray_sets(
        &cornell,
        &cornell_accel,
        &cornell_cam,
        256,
        1 << 16,
        1 << 20,
        &sampler,
    );

    let (big, big_cam) = spheres_in_a_box(&sampler);
    let (big_accel, big_build) = build(&device, &big, options);
    println!(
        "scenes: Cornell box {} triangles; spheres in a box {} triangles (built in {big_build:.2} s)",
        cornell.triangles.len(),
        big.triangles.len()
    );
    let big_sets = ray_sets(&big, &big_accel, &big_cam, 256, 1 << 16, 1 << 18, &sampler);

    if wants("cornell") {
        let scenarios = [
            Scenario::new("camera", &cornell_sets.camera, Query::Intersect),
            Scenario::new("diffuse bounce", &cornell_sets.diffuse, Query::Intersect),
            Scenario::new(
                "shadow, random pairs",
                &cornell_sets.shadow_pairs,
                Query::Occluded,
            ),
            Scenario::new("shadow, VPL gather", &cornell_sets.gather, Query::Occluded),
            Scenario::new(
                "shadow, ir gather: octet x VPLs",
                &cornell_sets.octets_vpl_major,
                Query::Occluded,
            ),
            Scenario::new(
                "shadow, ir gather: receiver x VPLs",
                &cornell_sets.receiver_major,
                Query::Occluded,
            ),
        ];
        table(
            "Cornell box (32 triangles, 256² camera rays)",
            &cornell_accel,
            &scenarios,
            RUNS,
            &pools,
        );
    }
    if wants("big") {
        let scenarios = [
            Scenario::new("camera", &big_sets.camera, Query::Intersect),
            Scenario::new("diffuse bounce", &big_sets.diffuse, Query::Intersect),
            Scenario::new(
                "shadow, random pairs",
                &big_sets.shadow_pairs,
                Query::Occluded,
            ),
            Scenario::new("shadow, VPL gather", &big_sets.gather, Query::Occluded),
            Scenario::new(
                "shadow, ir gather: octet x VPLs",
                &big_sets.octets_vpl_major,
                Query::Occluded,
            ),
            Scenario::new(
                "shadow, ir gather: receiver x VPLs",
                &big_sets.receiver_major,
                Query::Occluded,
            ),
        ];
        table(
            "Spheres in a box (1,032,204 triangles, 256² camera rays)",
            &big_accel,
            &scenarios,
            RUNS,
            &pools,
        );
    }
    if wants("robust") {
        robust_cost("Cornell box", &device, &cornell, &cornell_sets, 5);
        robust_cost("Spheres in a box", &device, &big, &big_sets, 3);
    }
    if wants("width") {
        for coherence in [Coherence::Incoherent, Coherence::Coherent] {
            packet_widths(
                "Cornell box",
                &device,
                &cornell,
                &cornell_sets,
                5,
                coherence,
            );
            packet_widths("Spheres in a box", &device, &big, &big_sets, 3, coherence);
        }
    }
    if wants("build") {
        build_times("Spheres in a box", &device, &big);
    }
    println!(
        "\ntotal bench time {:.1} s",
        started.elapsed().as_secs_f64()
    );
}
