//! Tracing the light paths of one pass into VPLs.

use super::walk::{sample_emitter_vertex, walk_light_path, LightVertex};
use super::{PhongVpl, UniformVpl, Vpl, VplKind, VplPass};
use crate::integrator::{contributes, RayCounts};
use crate::light::Light;
use crate::material::LobeSplit;
use crate::sampling::Sampler;
use crate::scene::Scene;
use glam::Vec3;

/// The VPLs of pass `pass`, grouped into `subsets` interleaved subsets:
///
/// - **direct light**: `direct` emitter VPLs, points `[pass·N_e, (pass+1)·N_e)` of the sampler's
///   direct-light sequence ([`Sampler::direct_light`]), each a light chosen by power and a point
///   on it, of flux 1/(N_e p_light p_A); emitter VPL e is in subset e mod S;
/// - **indirect light**: light paths `[pass·N, (pass+1)·N)` of the light-path sequence; a VPL sits
///   on every surface vertex with a connectable lobe ([`LobeSplit`]), radiating through those
///   lobes only, and path j's VPLs are in subset j mod S. The paths' own emitter vertices only
///   start them.
///
/// Why two sequences: on the Cornell box at 256² an emitter VPL on every light path cost 27 % of
/// the shadow rays (33.1 M against 24.1 M per 8 passes with one per camera sample) for a part of
/// the noise that 4 to 16 emitter VPLs per pass change by 6 % (docs/performance.md, "Third
/// round", before the light-path layout change there), so the number of points on the lights is
/// set apart from the number of paths. Either set alone is an unbiased estimate of its part of
/// the light, so the sum is too.
pub fn generate_vpls(
    scene: &Scene,
    split: &LobeSplit,
    sampler: &Sampler,
    pass: u64,
    paths: u32,
    subsets: u32,
    direct: u32,
) -> VplPass {
    let subsets = subsets.clamp(1, paths.max(1));
    let mut rays = RayCounts::default();
    let mut tagged: Vec<(u32, Vpl)> = Vec::with_capacity(direct as usize + paths as usize * 4);
    // ---- direct light: points on the emitters -----------------------------------------------
    let n_e = direct as f32;
    for e in 0..direct {
        let mut stream = sampler.direct_light(pass * direct as u64 + e as u64);
        let Some(v) = sample_emitter_vertex(scene, &mut stream) else {
            continue;
        };
        let light = &scene.lights().lights()[v.light];
        let vpl = Vpl::new(
            v.emission.p,
            v.emission.n,
            v.emission.n,
            v.emission.n,
            Vec3::splat(1.0 / (n_e * v.pmf * v.emission.pdf_pos)),
            VplKind::Emitter {
                light: v.light as u32,
                delta: light.is_delta(),
            },
        );
        // An area light's L_e is the same toward every point in front of it.
        let vpl = match light {
            Light::Area(a) => vpl.radiating_uniformly(a.le),
            _ => vpl,
        };
        tagged.push((e % subsets, vpl));
    }
    // ---- indirect light: the light paths' surface vertices ------------------------------------
    let n = paths as f32;
    for j in 0..paths {
        let subset = j % subsets;
        let mut stream = sampler.light_path(pass * paths as u64 + j as u64);
        let mut vertex = |v: &LightVertex| {
            let hit = v.hit;
            if split.has_connectable(v.bsdf) {
                let vpl = Vpl::new(
                    hit.p,
                    hit.ng,
                    hit.ns,
                    v.toward_light,
                    v.beta / n,
                    VplKind::Surface {
                        bsdf: *v.bsdf,
                        wi: v.toward_light,
                    },
                );
                let vpl = match split.uniform_connectable(v.bsdf) {
                    Some(f) => vpl.radiating_uniformly(f),
                    None => vpl,
                };
                tagged.push((subset, vpl));
            }
        };
        walk_light_path(scene, split, &mut stream, &mut rays, &mut vertex);
    }
    // Stable: within a subset, the emitter VPLs in sequence order, then the paths' VPLs in path
    // order, so sums are deterministic.
    tagged.sort_by_key(|(s, _)| *s);
    let mut subset_start = vec![0usize; subsets as usize + 1];
    for (s, _) in &tagged {
        subset_start[*s as usize + 1] += 1;
    }
    for s in 0..subsets as usize {
        subset_start[s + 1] += subset_start[s];
    }
    let vpls: Vec<Vpl> = tagged.into_iter().map(|(_, v)| v).collect();
    // Phong views only in a pass that has one (each is 160 bytes, more than the VPL itself).
    let mut phong: Vec<Option<PhongVpl>> = vpls.iter().map(|v| PhongVpl::of(v, split)).collect();
    if phong.iter().all(Option::is_none) {
        phong = Vec::new();
    }
    VplPass {
        // A VPL that radiates nothing worth a shadow ray gets no view: the gather then takes
        // its general path, which finds no term either, and the test is made here once per
        // pass instead of for every octet's row (docs/performance.md, "Seventh round").
        uniform: vpls
            .iter()
            .map(|v| UniformVpl::of(v).filter(|u| contributes(u.radiated)))
            .collect(),
        phong,
        vpls,
        subset_start,
        paths,
        caustics: None,
        camera: None,
        rays,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::SamplerKind;

    /// The emitter VPLs are exactly the N_e points of the direct-light sequence, in subsets
    /// e mod S, and their fluxes estimate the lights' area: on the Cornell box's two light
    /// triangles, chosen by power (equal L_e, so p_light = A_l / A) and uniformly by area
    /// (p_A = 1 / A_l), each carries 1 / (N_e p_light p_A) = A / N_e exactly.
    #[test]
    fn emitter_vpls_are_the_direct_light_sequence() {
        let scene = Scene::embedded("cornell-box").unwrap();
        let area: f32 = scene
            .lights()
            .lights()
            .iter()
            .map(|l| match l {
                Light::Area(a) => a.area,
                _ => panic!("the Cornell box has area lights only"),
            })
            .sum();
        let sampler = Sampler::new(SamplerKind::Sobol, 3, (16, 16));
        let split = LobeSplit::default();
        for (direct, subsets) in [(5u32, 2u32), (8, 8), (1, 4)] {
            for pass in 0..3 {
                let vpls = generate_vpls(&scene, &split, &sampler, pass, 16, subsets, direct);
                let mut per_subset = vec![0u32; subsets as usize];
                for s in 0..subsets as usize {
                    for v in vpls.subset(s) {
                        if let VplKind::Emitter { .. } = v.kind {
                            per_subset[s] += 1;
                            let expected = area / direct as f32;
                            assert!((v.flux.x - expected).abs() <= 1e-4 * expected, "{v:?}");
                        }
                    }
                }
                let expected: Vec<u32> = (0..subsets)
                    .map(|s| (s..direct).step_by(subsets as usize).count() as u32)
                    .collect();
                assert_eq!(per_subset, expected, "N_e {direct}, S {subsets}");
                // The light paths add their surface VPLs.
                assert!(vpls.vpls.len() > direct as usize);
            }
        }
    }
}
