//! Instant radiosity throughput: time per pass, shadow rays per second and residual rays per
//! pass on the Cornell box, with 1 and 2 threads. Compare the shadow-ray rate with the wrapper's
//! VPL-gather rate printed by `cargo bench --bench rays`. Run with `cargo bench --bench ir`.

use radiant::integrator::IntegratorKind;
use radiant::render::{render, RenderSettings, Silent};
use radiant::sampling::SamplerKind;
use radiant::scene::Scene;

fn main() -> radiant::Result<()> {
    let scene = Scene::embedded("cornell-box")?;
    println!("| threads | resolution | passes | s/pass | shadow Mrays/s | all Mrays/s | residual rays/pass | VPLs/pass |");
    println!("|---|---|---|---|---|---|---|---|");
    for threads in [1usize, 2] {
        for size in [128u32, 256] {
            let passes = if size == 128 { 32 } else { 8 };
            let settings = RenderSettings {
                integrator: IntegratorKind::Ir,
                sampler: SamplerKind::Sobol,
                spp: Some(passes),
                resolution: Some((size, size)),
                threads: Some(threads),
                ..Default::default()
            };
            // Median of three runs.
            let mut runs: Vec<_> = (0..3)
                .map(|_| render(&scene, &settings, &mut Silent))
                .collect::<Result<_, _>>()?;
            runs.sort_by(|a, b| a.stats.seconds.total_cmp(&b.stats.seconds));
            let s = &runs[1].stats;
            let vpls_per_pass = {
                let sampler = radiant::sampling::Sampler::new(SamplerKind::Sobol, 0, (size, size));
                let camera = radiant::camera::Camera::new(scene.camera(), size, size)?;
                let ir = radiant::integrator::Integrator::new(
                    IntegratorKind::Ir,
                    None,
                    &Default::default(),
                    &scene,
                    (size, size),
                )?;
                match ir.prepare_pass(&scene, &sampler, &camera, 0) {
                    radiant::integrator::PassData::Vpl(v) => v.vpls.len(),
                    _ => 0,
                }
            };
            println!(
                "| {threads} | {size}² | {passes} | {:.3} | {:.2} | {:.2} | {} | {} |",
                s.seconds / passes as f64,
                s.rays.shadow as f64 / s.seconds * 1e-6,
                s.rays_per_second() * 1e-6,
                s.rays.residual / passes as u64,
                vpls_per_pass
            );
        }
    }
    Ok(())
}
