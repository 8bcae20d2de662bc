//! Tracing the light paths of one pass.

use super::{Vpl, VplKind, VplPass};
use crate::camera::Camera;
use crate::geometry::{Frame, Ray};
use crate::integrator::RayCounts;
use crate::material::TransportMode;
use crate::sampling::{dimensions as dim, Sampler};
use crate::scene::Scene;
use glam::Vec3;

/// Surface vertices after which a light path is cut even if roulette has not ended it (counted).
pub const SAFETY_DEPTH: u32 = 1024;

/// The VPLs of pass `pass`: light paths `[pass·N, (pass+1)·N)` of the sampler's light-path
/// sequence, grouped into `subsets` interleaved subsets, plus caustic splats onto `camera`'s film
/// when `splat` is set (only scenes with specular materials need them).
pub fn generate_pass(
    scene: &Scene,
    sampler: &Sampler,
    camera: &Camera,
    pass: u64,
    paths: u32,
    subsets: u32,
    splat: bool,
) -> VplPass {
    let subsets = subsets.clamp(1, paths.max(1));
    let (width, height) = camera.resolution();
    let mut image = splat.then(|| vec![Vec3::ZERO; width as usize * height as usize]);
    let mut rays = RayCounts::default();
    let mut tagged: Vec<(u32, Vpl)> = Vec::with_capacity(paths as usize * 4);
    for j in 0..paths {
        let index = pass * paths as u64 + j as u64;
        trace_light_path(
            scene,
            sampler,
            camera,
            index,
            paths,
            &mut rays,
            image.as_deref_mut(),
            &mut |vpl| tagged.push((j % subsets, vpl)),
        );
    }
    // Stable: within a subset, VPLs stay in path order, so sums are deterministic.
    tagged.sort_by_key(|(s, _)| *s);
    let mut subset_start = vec![0usize; subsets as usize + 1];
    for (s, _) in &tagged {
        subset_start[*s as usize + 1] += 1;
    }
    for s in 0..subsets as usize {
        subset_start[s + 1] += subset_start[s];
    }
    VplPass {
        vpls: tagged.into_iter().map(|(_, v)| v).collect(),
        subset_start,
        paths,
        splat: image,
        rays,
    }
}

/// One quasi-random walk from the emitters; every VPL it leaves goes to `store`.
#[allow(clippy::too_many_arguments)]
fn trace_light_path(
    scene: &Scene,
    sampler: &Sampler,
    camera: &Camera,
    index: u64,
    paths: u32,
    rays: &mut RayCounts,
    mut splat: Option<&mut [Vec3]>,
    store: &mut dyn FnMut(Vpl),
) {
    let lights = scene.lights();
    let mut stream = sampler.light_path(index);
    stream.seek(dim::LIGHT_PATH_CHOICE);
    let u_choice = stream.next_1d();
    stream.seek(dim::LIGHT_PATH_POSITION);
    let u_position = stream.next_2d();
    stream.seek(dim::LIGHT_PATH_DIRECTION);
    let u_direction = stream.next_2d();

    // ---- the emitter vertex: a VPL on the light --------------------------------------------
    let Some((li, pmf, _)) = lights.sample(u_choice) else {
        return;
    };
    let light = &lights.lights()[li];
    let Some(emission) = light.sample_emission(u_position, u_direction) else {
        return;
    };
    if !(pmf > 0.0 && emission.pdf_pos > 0.0) {
        return;
    }
    let n = paths as f32;
    let delta = light.is_delta();
    store(Vpl::new(
        emission.p,
        emission.n,
        emission.n,
        emission.n,
        Vec3::splat(1.0 / (n * pmf * emission.pdf_pos)),
        VplKind::Emitter {
            light: li as u32,
            delta,
        },
    ));

    // α₁ = L_e |cos| / (p_light p_A p_ω); VPLs store α/N.
    let mut beta = emission.weight / pmf;
    if !(beta.max_element() > 0.0 && beta.is_finite()) {
        return;
    }
    let mut ray = if delta {
        // A point light may lie exactly on a surface: t = 0 there is not a hit.
        Ray::leaving_point(emission.p, emission.dir)
    } else {
        Ray::spawn(emission.p, emission.n, emission.dir)
    };
    let mut previous_specular = false;

    for depth in 0..SAFETY_DEPTH {
        rays.closest += 1;
        let Some(hit) = scene.intersect(&ray) else {
            return;
        };
        let bsdf = &scene.bsdf_at(&hit);
        let toward_light = -ray.dir.normalize();
        let frame = Frame::from_normal(hit.ns);

        // ---- store a VPL at every non-specular vertex ----------------------------------------
        if bsdf.has_non_delta() {
            store(Vpl::new(
                hit.p,
                hit.ng,
                hit.ns,
                toward_light,
                beta / n,
                VplKind::Surface {
                    bsdf: *bsdf,
                    wi: toward_light,
                },
            ));
            // Light that came through a specular chain: connect it to the camera (L S⁺ D E).
            if previous_specular {
                if let Some(image) = splat.as_deref_mut() {
                    splat_to_camera(
                        scene,
                        camera,
                        &hit,
                        &frame,
                        toward_light,
                        beta / n,
                        rays,
                        image,
                    );
                }
            }
        }

        // ---- continue the walk --------------------------------------------------------------
        stream.seek(dim::light_bounce(depth));
        let u_lobe = stream.next_1d();
        let u_dir = stream.next_2d();
        let u_roulette = stream.next_1d();
        let Some(bs) = bsdf.sample(
            frame.to_local(toward_light),
            u_lobe,
            u_dir,
            TransportMode::Importance,
        ) else {
            return;
        };
        let next = frame.to_world(bs.wi);
        // Non-transmissive lobes stay on the side of the true surface the light arrived on.
        if !bs.delta && next.dot(hit.ng) * toward_light.dot(hit.ng) <= 0.0 {
            return;
        }
        // Roulette on the surface's reflectivity (the quasi-random walk).
        let q = bs.weight.max_element().min(1.0);
        if !(q > 0.0) || u_roulette >= q {
            return;
        }
        beta *= bs.weight / q;
        if !beta.is_finite() {
            return;
        }
        previous_specular = bs.delta;
        ray = Ray::spawn(hit.p, hit.ng, next);
    }
    rays.capped_paths += 1;
}

/// Light tracing: the contribution of light-path vertex `hit` (weight `flux`, light arriving from
/// `toward_light`) to the pixel it projects to, α f_s |cos θ| W, if the eye sees it.
#[allow(clippy::too_many_arguments)]
fn splat_to_camera(
    scene: &Scene,
    camera: &Camera,
    hit: &crate::scene::SurfaceHit,
    frame: &Frame,
    toward_light: Vec3,
    flux: Vec3,
    rays: &mut RayCounts,
    image: &mut [Vec3],
) {
    let Some((film, importance)) = camera.project(hit.p) else {
        return;
    };
    let to_eye = (camera.eye() - hit.p).normalize();
    if to_eye.dot(hit.ng) * toward_light.dot(hit.ng) <= 0.0 {
        return;
    }
    let bsdf = &scene.bsdf_at(hit);
    let f = bsdf.eval(
        frame.to_local(to_eye),
        frame.to_local(toward_light),
        TransportMode::Radiance,
    );
    let value = flux * f * to_eye.dot(hit.ns).abs() * importance;
    if !(value.max_element() > 0.0) {
        return;
    }
    rays.shadow += 1;
    if scene.occluded(&Ray::shadow(hit.p, hit.ng, camera.eye(), None)) {
        return;
    }
    let (width, _) = camera.resolution();
    let pixel = film.y as usize * width as usize + film.x as usize;
    if let Some(p) = image.get_mut(pixel) {
        *p += value;
    }
}
