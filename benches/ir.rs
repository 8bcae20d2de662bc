//! Instant radiosity's render loop against raw Embree tracing the same ray mix.
//!
//! For each scene (the Cornell box, and 64 spheres in a box, 1,032,206 triangles, lit by a
//! ceiling quad), `ir` renders 256² at 1 and at 2 threads (the fastest of [`ROUNDS`] runs, each
//! followed by a raw-C run of each ray kind, whose fastest rates make the baseline), and its
//! ray counts give the mix: camera rays (one per camera sample), residual rays (the other
//! closest-hit rays) and shadow rays. The raw-C baseline ([`radiant::embree::baseline`]:
//! `rtcIntersect16` / `rtcIntersect1` / `rtcOccluded8` called from C on the same BVH, FTZ/DAZ
//! once per thread) traces each kind on rays built the way the renderer builds them:
//! - camera: pixel centres in scanline order, as packets of 16 neighbours with Embree's
//!   coherence hint (the render loop traces two neighbouring octets' camera rays so);
//! - residual: from each camera hit, a cosine-distributed direction bounded by the residual
//!   range √(|cos θ| / b), single rays;
//! - shadow: octets of 8 neighbouring camera hits (every 4th row) against the VPLs of pass 0's
//!   subset (octet k uses subset k mod S, as camera sample k would), the pairs passing both side
//!   tests, VPL-major within the octet, origin offset as the gather does: packets of 8.
//!
//! The baseline time of the mix is Σ_kind count / raw-C rate; the table's ratio is that time over
//! the render's own (the render's rays/s as a fraction of raw Embree's for the same mix), and the
//! last column the 2-thread scaling. The render's time includes everything a pass does (VPL
//! generation, BSDFs, sampling, film), which is the point. Run with `cargo bench --bench ir`.

#[allow(dead_code)] // what the rays bench uses of the shared scenes
mod common;

use glam::{Vec2, Vec3};
use radiant::camera::{Camera, CameraDesc};
use radiant::embree::baseline::{RawQuery, RawRays};
use radiant::embree::{Accel, BuildOptions, Coherence, Device, SceneBuilder};
use radiant::geometry::{offset_ray_origin, Frame, Ray};
use radiant::integrator::instant_radiosity::{automatic_bound, residual_range};
use radiant::integrator::{Integrator, IntegratorKind, PassData};
use radiant::material::MaterialParams;
use radiant::render::{render, RenderSettings, Silent};
use radiant::sampling::warp::square_to_cosine_hemisphere;
use radiant::sampling::{Sampler, SamplerKind};
use radiant::scene::{MeshArrays, Scene, SceneArrays};
use radiant::vpl::VplKind;

const SIZE: u32 = 256;

/// The spheres of `benches/rays.rs` in their closed box, white, lit by a quad under the ceiling.
fn spheres_scene() -> radiant::Result<Scene> {
    let sampler = Sampler::new(SamplerKind::Sobol, 0, (1, 1));
    let (mut mesh, camera) = common::spheres_in_a_box(&sampler);
    let geometry = mesh.triangles.len();
    let y = 99.0;
    mesh.quad([
        [35.0, y, 35.0],
        [65.0, y, 35.0],
        [65.0, y, 65.0],
        [35.0, y, 65.0],
    ]);
    let mut s = SceneArrays::new("spheres-in-a-box");
    let white = s.add_material(MaterialParams {
        name: "white".into(),
        kd: Vec3::splat(0.7),
        ..Default::default()
    })?;
    let light = s.add_material(MaterialParams {
        name: "light".into(),
        kd: Vec3::ZERO,
        ke: Vec3::splat(20.0),
        ..Default::default()
    })?;
    let positions: Vec<f32> = mesh.positions.iter().flat_map(|p| p.to_array()).collect();
    let indices: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
    let materials: Vec<u32> = (0..mesh.triangles.len())
        .map(|t| if t < geometry { white } else { light })
        .collect();
    s.add_mesh(&MeshArrays {
        positions: &positions,
        indices: &indices,
        material_ids: &materials,
        ..Default::default()
    })?;
    s.set_camera(CameraDesc { ..camera })?;
    s.set_resolution(SIZE, SIZE)?;
    s.commit()
}

/// The ray sets of the renderer's patterns on `scene` (see the module doc).
fn real_rays(scene: &Scene) -> radiant::Result<[Vec<Ray>; 3]> {
    let camera = Camera::new(scene.camera(), SIZE, SIZE)?;
    let sampler = Sampler::new(SamplerKind::Sobol, 0, (SIZE, SIZE));
    let b = automatic_bound(scene.bounds_diagonal());
    let primary: Vec<Ray> = (0..SIZE * SIZE)
        .map(|i| camera.generate_ray(Vec2::new((i % SIZE) as f32 + 0.5, (i / SIZE) as f32 + 0.5)))
        .collect();
    let hits: Vec<_> = primary
        .iter()
        .enumerate()
        .filter_map(|(i, r)| {
            scene
                .intersect(r)
                .map(|h| (i as u32, h, -r.dir.normalize()))
        })
        .collect();
    let residual = hits
        .iter()
        .map(|(i, h, wo)| {
            let n = if h.ns.dot(*wo) > 0.0 { h.ns } else { -h.ns };
            let mut u = sampler.pixel_sample(i % SIZE, i / SIZE, 0);
            let local = square_to_cosine_hemisphere(u.next_2d());
            let dir = Frame::from_normal(n).to_world(local);
            Ray::spawn_bounded(h.p, h.ng, dir, residual_range(local.z, b))
        })
        .collect();
    let ir = Integrator::new(
        IntegratorKind::Ir,
        None,
        &Default::default(),
        scene,
        (SIZE, SIZE),
    )?;
    let PassData::Vpl(pass) = ir.prepare_pass(scene, &sampler, &camera, 0) else {
        unreachable!("ir prepares VPLs");
    };
    let rows: Vec<_> = hits.iter().filter(|(i, ..)| (i / SIZE) % 4 == 0).collect();
    let mut shadow = Vec::new();
    for (k, octet) in rows.chunks(8).enumerate() {
        for vpl in pass.subset(k % pass.subsets()) {
            for (_, y, wo) in octet {
                let d = vpl.p - y.p;
                let lights_y = match vpl.kind {
                    VplKind::Surface { wi, .. } => (-d).dot(vpl.ng) * wi.dot(vpl.ng) > 0.0,
                    VplKind::Emitter { .. } => (-d).dot(vpl.frame.n) > 0.0,
                };
                if lights_y && d.dot(y.ng) * wo.dot(y.ng) > 0.0 {
                    shadow.push(Ray::segment(offset_ray_origin(y.p, y.ng, *wo), vpl.target));
                }
            }
        }
    }
    Ok([primary, residual, shadow])
}

/// Raw-C rays per second of one run of `rays` (repeated to about 2 M rays) under `query` on
/// `threads`; `main` keeps the fastest of [`ROUNDS`] runs as the baseline's rate.
fn raw_rate(accel: &Accel, rays: &[Ray], query: (RawQuery, Coherence), threads: usize) -> f64 {
    let raw = RawRays::new(rays).expect("traceable rays");
    let repeat = (2_000_000 / rays.len()).max(1);
    let run = accel
        .trace_raw_c(&raw, repeat, 4096, query, threads)
        .expect("raw-C baseline");
    (rays.len() * repeat) as f64 / run.wall_seconds
}

/// Runs of each side: a render and a raw-C run of each ray kind alternate, the render keeps its
/// fastest run and each kind its fastest rate. On a shared VM noise only ever adds time, and it
/// drifts over a minute, so the same statistic for both sides, measured side by side, is the
/// fair ratio (until the seventh round the render kept its median of 3 runs, made before the
/// raw-C runs, which kept their best of 3).
const ROUNDS: usize = 5;

fn main() -> radiant::Result<()> {
    println!("| scene | threads | passes | render s | camera / residual / shadow rays (M) | raw-C s, same mix | ratio | scaling |");
    println!("|---|---|---|---|---|---|---|---|");
    let scenes = [
        ("cornell-box", Scene::embedded("cornell-box")?, 8),
        ("spheres 1M", spheres_scene()?, 4),
    ];
    let device = Device::new(None)?;
    for (name, scene, passes) in &scenes {
        let mut builder = SceneBuilder::new(&device)?;
        builder.add_triangles(&scene.mesh().positions, &scene.mesh().triangles)?;
        let accel = builder.commit(BuildOptions::default())?;
        let [primary, residual, shadow] = real_rays(scene)?;
        let mut one_thread = 0.0;
        for threads in [1usize, 2] {
            let settings = RenderSettings {
                integrator: IntegratorKind::Ir,
                sampler: SamplerKind::Sobol,
                spp: Some(*passes),
                resolution: Some((SIZE, SIZE)),
                threads: Some(threads),
                ..Default::default()
            };
            // The ray counts are the same in every run (a fixed number of passes).
            let mut best = f64::INFINITY;
            let mut rates = [0.0f64; 3]; // raw-C rays/s: camera, residual, shadow
            let mut counts = (0.0, 0.0, 0.0);
            for _ in 0..ROUNDS {
                let s = render(scene, &settings, &mut Silent)?.stats;
                let cameras = (s.passes * s.samples_per_pass) as f64 * (SIZE * SIZE) as f64;
                counts = (
                    cameras,
                    s.rays.closest as f64 - cameras,
                    s.rays.shadow as f64,
                );
                best = best.min(s.seconds);
                for (rate, (rays, query)) in rates.iter_mut().zip([
                    (&primary, (RawQuery::Intersect16, Coherence::Coherent)),
                    (&residual, (RawQuery::Intersect1, Coherence::Incoherent)),
                    (&shadow, (RawQuery::Occluded8, Coherence::Incoherent)),
                ]) {
                    *rate = rate.max(raw_rate(&accel, rays, query, threads));
                }
            }
            let (cameras, residuals, shadows) = counts;
            let raw = cameras / rates[0] + residuals / rates[1] + shadows / rates[2];
            if threads == 1 {
                one_thread = best;
            }
            println!(
                "| {name} | {threads} | {passes} | {best:.3} | {:.2} / {:.2} / {:.2} | {raw:.3} | {:.2} | {} |",
                cameras * 1e-6,
                residuals * 1e-6,
                shadows * 1e-6,
                raw / best,
                if threads == 2 {
                    format!("{:.2}×", one_thread / best)
                } else {
                    String::new()
                }
            );
        }
    }
    Ok(())
}
