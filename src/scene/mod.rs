//! Scenes: what the renderer sees — geometry committed to Embree, materials, lights and camera.
//!
//! A [`Scene`] is built once from a [`SceneDescription`] (read from files by [`load`], assembled
//! from flat arrays by [`SceneArrays`] (what the C and Python layers use), or filled in by code) and is immutable afterwards, so rendering threads share it by reference. All geometry is
//! one merged triangle mesh, so an Embree primitive id is directly a triangle index.
//!
//! Hit points are recomputed from the barycentrics rather than `origin + t·dir`: the barycentric
//! form lies on the triangle up to rounding of the vertices, which keeps the offsets of
//! [`crate::geometry::offset_ray_origin`] valid far from the ray origin.
//!
//! Geometry far from the world origin is **re-centred** when the scene is built (camera and lights
//! move with it, which leaves the image unchanged): f32 precision, and so every ray offset, follows
//! the magnitude of the coordinates, not the scene's size ([`recentring_origin`], [`Scene::origin`]).

pub mod arrays;
pub mod load;

pub use arrays::{MeshArrays, SceneArrays};
pub use load::{LoadStats, LoadedScene as SceneDescription, RenderDefaults, TriangleMesh};

use crate::camera::CameraDesc;
use crate::embree::{Accel, BuildOptions, Coherence, Device, SceneBuilder};
use crate::error::{Error, Result};
use crate::geometry::Ray;
use crate::light::LightSet;
use crate::material::{Bsdf, Material};
use crate::texture::Texture;
use glam::{DVec3, Vec2, Vec3};
use std::path::{Path, PathBuf};

/// A point where a ray met a surface.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    /// Position, from the barycentrics.
    pub p: Vec3,
    /// Unit geometric normal, as the triangle is wound: n = normalize((p1 − p0) × (p2 − p0)).
    pub ng: Vec3,
    /// Unit shading normal (interpolated vertex normals, or `ng`), on the same side as `ng`.
    pub ns: Vec3,
    /// Ray parameter of the hit.
    pub t: f32,
    /// Triangle index.
    pub triangle: u32,
    /// Material index.
    pub material: u32,
    /// Interpolated texture coordinates (v up; zero where the mesh has none).
    pub uv: Vec2,
}

/// What a scene contains, so that the renderer pays only for features it uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Features {
    /// Some material has a delta lobe (mirror, glass): specular chains are needed.
    pub specular: bool,
    /// Some material has a glossy lobe.
    pub glossy: bool,
    /// Some light is a point or spot light.
    pub delta_lights: bool,
}

/// A scene ready to render.
pub struct Scene {
    name: String,
    source: PathBuf,
    camera: CameraDesc,
    resolution: (u32, u32),
    defaults: RenderDefaults,
    mesh: TriangleMesh,
    /// Unit geometric normal per triangle.
    normals: Vec<Vec3>,
    materials: Vec<Material>,
    /// Decoded textures, indexed by the materials' maps.
    textures: Vec<Texture>,
    /// Some material has an alpha cut-out: hits must be checked against it.
    cutouts: bool,
    /// World position of the scene's coordinate origin (see [`Scene::origin`]).
    origin: Vec3,
    lights: LightSet,
    accel: Accel,
    features: Features,
    stats: LoadStats,
    notes: Vec<String>,
}

impl Scene {
    /// Loads the scene file at `path` (a `scene.toml`, or a folder holding one).
    ///
    /// # Errors
    /// Anything wrong with the files (named with line), or an Embree failure.
    pub fn load(path: &Path) -> Result<Scene> {
        let file = if path.is_dir() {
            path.join("scene.toml")
        } else {
            path.to_path_buf()
        };
        Scene::new(load::load_scene_file(&file)?)
    }

    /// Opens what a user names: a scene file or folder on disk, else an embedded scene (the rule
    /// of the command line, the C API's `radiant_scene_open` and Python's `Scene.open`). Something
    /// spelled like a path (containing a separator, or ending in `.toml`) goes to the loader even
    /// when missing, so the message is the loader's; geometry is checked against the available
    /// memory before Embree builds it.
    ///
    /// # Errors
    /// As [`Scene::load`], or [`Error::Io`] naming the embedded scenes when nothing matches.
    pub fn open(path_or_name: &str) -> Result<Scene> {
        let path = Path::new(path_or_name);
        let looks_like_path =
            path_or_name.contains(std::path::MAIN_SEPARATOR) || path_or_name.ends_with(".toml");
        if path.exists() || looks_like_path {
            let desc = load::load_scene_file(path)?;
            crate::limits::check_geometry_memory(&desc.mesh)?;
            Scene::new(desc)
        } else if load::embedded_names().contains(&path_or_name) {
            Scene::embedded(path_or_name)
        } else {
            Err(Error::io(
                path,
                "cannot open scene",
                std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    format!(
                        "no such file, and no embedded scene of that name (embedded: {})",
                        load::embedded_names().join(", ")
                    ),
                ),
            ))
        }
    }

    /// The scene embedded in the binary under `name` (see [`load::embedded_names`]).
    ///
    /// # Errors
    /// No such embedded scene.
    pub fn embedded(name: &str) -> Result<Scene> {
        Scene::new(load::load_embedded(name)?)
    }

    /// Builds a scene from a description: materials are checked, lights collected and the
    /// geometry committed to Embree.
    ///
    /// # Errors
    /// An invalid material, no emitter, invalid geometry, or an Embree failure.
    pub fn new(desc: SceneDescription) -> Result<Scene> {
        let SceneDescription {
            name,
            source,
            mut camera,
            resolution,
            render,
            mut mesh,
            materials,
            mut point_lights,
            mut spot_lights,
            textures,
            stats,
        } = desc;
        let origin = recentring_origin(&mesh.positions);
        if origin != Vec3::ZERO {
            let shift = |p: &mut Vec3| *p = (p.as_dvec3() - origin.as_dvec3()).as_vec3();
            mesh.positions.iter_mut().for_each(shift);
            shift(&mut camera.eye);
            shift(&mut camera.target);
            point_lights.iter_mut().for_each(|l| shift(&mut l.position));
            for l in &mut spot_lights {
                shift(&mut l.position);
                shift(&mut l.target);
            }
        }
        load::validate_resolution(resolution.0, resolution.1)?;
        let mut notes = Vec::new();
        let mut built = Vec::with_capacity(materials.len());
        for p in &materials {
            let (material, note) = Material::from_params_with_note(p).map_err(|e| {
                Error::Scene(format!(
                    "{}: material \"{}\": {e}",
                    source.display(),
                    p.name
                ))
            })?;
            if let Some(note) = note {
                notes.push(format!("material \"{}\": {note}", p.name));
            }
            built.push(material);
        }
        let materials = built;
        if let Some((m, map)) = materials.iter().find_map(|m| {
            [
                m.maps.kd,
                m.maps.ks,
                m.maps.ns,
                m.maps.cutout.map(|c| c.map),
            ]
            .into_iter()
            .flatten()
            .find(|t| t.texture as usize >= textures.len())
            .map(|t| (m, t))
        }) {
            return Err(Error::Scene(format!(
                "material \"{}\": texture index {} out of range ({} textures)",
                m.name,
                map.texture,
                textures.len()
            )));
        }
        if let Some(uv) = &mesh.uvs {
            if uv.len() != mesh.positions.len() {
                return Err(Error::Scene(format!(
                    "{} vertices but {} texture coordinates",
                    mesh.positions.len(),
                    uv.len()
                )));
            }
        }
        let cutouts = materials.iter().any(|m| m.maps.cutout.is_some());
        if mesh.material.len() != mesh.triangles.len() {
            return Err(Error::Scene(format!(
                "{} triangles but {} per-triangle materials",
                mesh.triangles.len(),
                mesh.material.len()
            )));
        }
        if let Some(bad) = mesh
            .material
            .iter()
            .find(|&&m| m as usize >= materials.len())
        {
            return Err(Error::Scene(format!(
                "material index {bad} out of range ({} materials)",
                materials.len()
            )));
        }
        let normals: Vec<Vec3> = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| {
                    mesh.positions
                        .get(i as usize)
                        .copied()
                        .unwrap_or(Vec3::ZERO)
                });
                (b - a).cross(c - a).normalize_or_zero()
            })
            .collect();
        let lights = LightSet::new(
            &mesh.positions,
            &mesh.triangles,
            |tri| materials[mesh.material[tri] as usize].emission,
            &point_lights,
            &spot_lights,
        )
        .map_err(|e| Error::Scene(format!("{}: {e}", source.display())))?;

        let device = Device::new(None)?;
        let mut builder = SceneBuilder::new(&device)?;
        if !mesh.triangles.is_empty() {
            builder.add_triangles(&mesh.positions, &mesh.triangles)?;
        }
        let accel = builder.commit(BuildOptions::default())?;

        let features = Features {
            specular: materials.iter().any(|m| m.bsdf.has_delta()),
            glossy: materials.iter().any(|m| m.bsdf.is_glossy()),
            delta_lights: lights.lights().iter().any(|l| l.is_delta()),
        };
        Ok(Scene {
            name,
            source,
            origin,
            camera,
            resolution,
            defaults: render,
            mesh,
            normals,
            materials,
            textures,
            cutouts,
            lights,
            accel,
            features,
            stats,
            notes,
        })
    }

    /// Closest surface hit along `ray`. Surfaces cut away by an alpha map (`map_d`, glTF MASK)
    /// are passed through: the ray continues from the far side of the cut-out hit, until it
    /// meets an opaque point or leaves its segment. Always inlined, so that the hit record is
    /// built in the caller (see `resolve_cutouts`).
    #[inline(always)]
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceHit> {
        let hit = self.accel.intersect(ray)?;
        self.resolve_cutouts(ray, &hit)
    }

    /// `hits[l] = self.intersect(&rays[l])` for up to 16 rays, traced as one 16-wide packet
    /// with Embree's `coherence` hint (the path tracer's wavefront, and both integrators' camera
    /// rays); through `packet`, the caller's, whose lanes past `rays.len()` are made inactive.
    #[inline(always)]
    pub fn intersect16(
        &self,
        packet: &mut crate::embree::Packet16,
        rays: &[Ray],
        hits: &mut [Option<SurfaceHit>],
        coherence: Coherence,
    ) {
        let n = rays.len().min(hits.len()).min(16);
        packet.load(&rays[..n]);
        self.accel.intersect16(packet, coherence);
        for (lane, (h, ray)) in hits[..n].iter_mut().zip(rays).enumerate() {
            // Cut-away surfaces are passed through ray by ray, as in `Scene::intersect`.
            *h = packet
                .hit(lane)
                .and_then(|hit| self.resolve_cutouts(ray, &hit));
        }
    }

    /// `occluded[l] = self.occluded(&segments[l])` for up to 16 segments, as one 16-wide packet.
    #[inline(always)]
    pub fn occluded16(
        &self,
        packet: &mut crate::embree::Packet16,
        segments: &[Ray],
        occluded: &mut [bool],
    ) {
        let n = segments.len().min(occluded.len()).min(16);
        if self.cutouts {
            for (o, ray) in occluded[..n].iter_mut().zip(segments) {
                *o = self.occluded(ray);
            }
            return;
        }
        packet.load(&segments[..n]);
        self.accel.occluded16(packet);
        for (lane, o) in occluded[..n].iter_mut().enumerate() {
            *o = packet.occluded(lane);
        }
    }

    /// True when something lies on `ray`'s segment (cut-away parts of surfaces do not count).
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        if self.cutouts {
            self.intersect(ray).is_some()
        } else {
            self.accel.occluded(ray)
        }
    }

    /// Occlusion of many segments.
    pub fn occluded_batch(&self, rays: &[Ray], occluded: &mut [bool]) {
        if self.cutouts {
            for (o, ray) in occluded.iter_mut().zip(rays) {
                *o = self.intersect(ray).is_some();
            }
        } else {
            self.accel.occluded_batch(rays, occluded)
        }
    }

    /// Occlusion of every segment of `segments` (see [`crate::embree::SegmentPackets`]).
    #[inline(always)]
    pub fn occlude_segments(&self, segments: &mut crate::embree::SegmentPackets) {
        if self.cutouts {
            for i in 0..segments.len() {
                if segments
                    .ray(i)
                    .is_some_and(|ray| self.intersect(&ray).is_some())
                {
                    segments.set_occluded(i);
                }
            }
        } else {
            self.accel.occlude_segments(segments)
        }
    }

    /// The BSDF at a hit: the material's, with its texture maps evaluated at the hit's `uv`.
    /// Every BSDF evaluation of the integrators goes through here, so textures act alike on
    /// camera paths, light paths (VPLs), residual and specular-gather rays.
    #[inline]
    pub fn bsdf_at(&self, hit: &SurfaceHit) -> Bsdf {
        self.materials[hit.material as usize].bsdf_at(hit.uv, &self.textures)
    }

    /// The decoded textures.
    pub fn textures(&self) -> &[Texture] {
        &self.textures
    }

    /// True when the surface of `hit` is cut away there by its material's alpha map.
    fn cut_away(&self, hit: &SurfaceHit) -> bool {
        self.materials[hit.material as usize]
            .maps
            .cutout
            .is_some_and(|c| !c.opaque_at(&self.textures, hit.uv))
    }

    /// The surface hit of Embree's first hit `first` on `ray`, following `ray` through cut-away
    /// hits. Each continuation leaves the cut-away point on the far side of its surface (the
    /// same offsets as every other ray), so it cannot meet that triangle again; the loop is
    /// bounded by the triangle count.
    ///
    /// Inlined, and the hit record built here rather than handed in: in a scene without
    /// cutouts the record is then assembled in the caller's registers. Built in one function
    /// and passed to another, it went through the stack as separate 4-byte stores read back by
    /// wider loads, a store-forwarding stall per hit (docs/performance.md, "Thirteenth round").
    /// The loop itself is `follow_cutouts`.
    #[inline(always)]
    fn resolve_cutouts(&self, ray: &Ray, first: &crate::embree::Hit) -> Option<SurfaceHit> {
        if self.cutouts {
            self.follow_cutouts(ray, first)
        } else {
            Some(self.surface_hit(ray, first.prim_id, first.u, first.v, first.t))
        }
    }

    /// [`Scene::resolve_cutouts`] in a scene with cutouts.
    #[inline(never)]
    fn follow_cutouts(&self, ray: &Ray, first: &crate::embree::Hit) -> Option<SurfaceHit> {
        let mut hit = self.surface_hit(ray, first.prim_id, first.u, first.v, first.t);
        let end = ray.at(ray.t_max.min(f32::MAX));
        let bounded = ray.t_max.is_finite();
        for _ in 0..=self.mesh.triangles.len() {
            if !self.cut_away(&hit) {
                return Some(hit);
            }
            let mut next = Ray::spawn(hit.p, hit.ng, ray.dir);
            if bounded {
                // The rest of the segment, in the same units of dir as the original ray.
                let left = (end - next.origin).dot(ray.dir) / ray.dir.length_squared();
                if !(left > 0.0) {
                    return None;
                }
                next.t_max = left;
            }
            let h = self.accel.intersect(&next)?;
            let t = hit.t + h.t;
            hit = self.surface_hit(&next, h.prim_id, h.u, h.v, h.t);
            hit.t = t;
        }
        None
    }

    #[inline(always)]
    fn surface_hit(&self, _ray: &Ray, prim: u32, u: f32, v: f32, t: f32) -> SurfaceHit {
        let tri = self.mesh.triangles[prim as usize];
        let [p0, p1, p2] = tri.map(|i| self.mesh.positions[i as usize]);
        let w = 1.0 - u - v;
        let p = p0 * w + p1 * u + p2 * v;
        let ng = self.normals[prim as usize];
        let ns = match &self.mesh.normals {
            Some(n) => {
                let s = (n[tri[0] as usize] * w + n[tri[1] as usize] * u + n[tri[2] as usize] * v)
                    .normalize_or_zero();
                // A shading normal on the other side of the surface than ng would let light leak.
                if s.dot(ng) > 0.0 {
                    s
                } else {
                    ng
                }
            }
            None => ng,
        };
        let uv = match &self.mesh.uvs {
            Some(c) => c[tri[0] as usize] * w + c[tri[1] as usize] * u + c[tri[2] as usize] * v,
            None => Vec2::ZERO,
        };
        SurfaceHit {
            p,
            ng,
            ns,
            t,
            triangle: prim,
            material: self.mesh.material[prim as usize],
            uv,
        }
    }

    /// Where the scene's coordinate origin lies in the description's (world) coordinates:
    /// everything the scene holds and returns (mesh, camera, lights, hits) is in world − origin.
    /// Zero unless the geometry lies far from the world origin (see [`recentring_origin`]).
    pub fn origin(&self) -> DVec3 {
        self.origin.as_dvec3()
    }

    /// Scene name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Where the scene was read from.
    pub fn source(&self) -> &Path {
        &self.source
    }

    /// Camera placement.
    pub fn camera(&self) -> &CameraDesc {
        &self.camera
    }

    /// Film resolution the scene asks for.
    pub fn resolution(&self) -> (u32, u32) {
        self.resolution
    }

    /// Render settings the scene file suggests.
    pub fn defaults(&self) -> &RenderDefaults {
        &self.defaults
    }

    /// Material `index`.
    #[inline]
    pub fn material(&self, index: u32) -> &Material {
        &self.materials[index as usize]
    }

    /// All materials.
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }

    /// The lights.
    #[inline]
    pub fn lights(&self) -> &LightSet {
        &self.lights
    }

    /// The merged triangle mesh.
    pub fn mesh(&self) -> &TriangleMesh {
        &self.mesh
    }

    /// Length of the diagonal of the geometry's bounding box (0 for no geometry).
    pub fn bounds_diagonal(&self) -> f32 {
        let (lo, hi) = self.mesh.positions.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        if lo.x <= hi.x {
            (hi.as_dvec3() - lo.as_dvec3()).length() as f32
        } else {
            0.0
        }
    }

    /// What the scene uses.
    pub fn features(&self) -> Features {
        self.features
    }

    /// Adjustments made while building (e.g. a glossy material rescaled to conserve energy),
    /// for the summary.
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// What loading counted (triangles, degenerate ones skipped, …).
    pub fn stats(&self) -> &LoadStats {
        &self.stats
    }
}

/// The origin a scene is re-centred on: the centre of the bounding box of `positions` (rounded
/// to f32, so the shift is the same for every point), when that centre lies farther from the
/// world origin than the box's diagonal, else zero.
///
/// Why: ray-origin offsets, intersection and hit-point precision scale with the *magnitude* of
/// the coordinates (an f32 ULP at 1e6 is 1/16; 256 ULPs of offset are 16 units), not with the
/// scene's size. A 556-unit box moved to 1e6 rendered with 16-unit offsets leaks light through
/// its corners (image rmse 5e-3 for `ir`, 2e-2 for `path`, against 2e-2 seed-to-seed noise).
/// Translating everything, camera and lights included, is exact for the image. Scenes whose
/// box contains or nearly contains the origin (|centre| ≤ diagonal: at most a factor 2 of
/// precision to gain) are left untouched, so their renders stay bitwise identical.
/// The shift is computed in f64 and rounded once per coordinate.
pub fn recentring_origin(positions: &[Vec3]) -> Vec3 {
    let (lo, hi) = positions.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(p.as_dvec3()), hi.max(p.as_dvec3())),
    );
    if !(lo.x <= hi.x) {
        return Vec3::ZERO; // no geometry
    }
    let centre = (lo + hi) * 0.5;
    if centre.length() > (hi - lo).length() {
        centre.as_vec3()
    } else {
        Vec3::ZERO
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recentring_only_moves_geometry_far_from_the_origin() {
        let near = [Vec3::ZERO, Vec3::new(556.0, 548.8, 559.2)];
        assert_eq!(recentring_origin(&near), Vec3::ZERO);
        assert_eq!(recentring_origin(&[]), Vec3::ZERO);
        let far = near.map(|p| p + Vec3::splat(1e6));
        let o = recentring_origin(&far);
        assert_eq!(o, Vec3::new(1e6 + 278.0, 1e6 + 274.4, 1e6 + 279.6));
        // After the shift the box is centred: its coordinates are small again.
        for p in far {
            assert!((p.as_dvec3() - o.as_dvec3()).abs().max_element() < 280.0);
        }
    }
}
