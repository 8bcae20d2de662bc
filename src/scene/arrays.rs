//! Scenes built in memory from flat caller arrays: what the C API and the Python module receive.
//!
//! [`SceneArrays`] collects meshes, materials, lights and a camera, checking each as it is added,
//! and [`SceneArrays::commit`] builds the [`Scene`] through [`Scene::new`], the path a loaded scene
//! takes too: the same triangles, materials and camera render bitwise like the same scene read
//! from files. Errors name the mesh, the array and the index that is wrong:
//! `mesh 0: indices[17] = 99 (triangle 5): expected a vertex index below 12 (positions holds 12 vertices)`.
//!
//! Decisions, and why:
//! - **Flat arrays** (`positions` 3 floats per vertex, `indices` 3 per triangle, `material_ids`
//!   one per triangle): that is what C arrays and numpy arrays are, so no Rust type crosses a
//!   boundary. Meshes are merged into the scene's one [`TriangleMesh`] as they are added.
//! - **A failed call changes nothing**: every array is checked before anything is stored, and
//!   [`SceneArrays::commit`] builds from a copy, so a caller can fix the mistake and go on. The
//!   price is a transient second copy of the geometry during commit.
//! - **Material ids are checked at commit**, so materials may be added before or after the meshes
//!   that use them.
//! - **Degenerate triangles** are skipped and counted in [`LoadStats`], by the OBJ loader's test
//!   ([`super::load`]); a scene needs at least one triangle that is not.
//! - **Normals** are per vertex and normalised. The renderer's mesh has shading normals for all
//!   vertices or none, so meshes with and without normals cannot be mixed: that is an error, not a
//!   silent drop of the normals given.
//! - **UVs** are checked (2 finite floats per vertex) and otherwise unused: radiant has no
//!   textures yet (its OBJ loader ignores `vt` likewise). Taking them now keeps the C and Python
//!   signatures stable for when textures come.

use super::load::{is_degenerate, text::MAX_COORDINATE, DEGENERATE_EXAMPLES};
use super::{LoadStats, RenderDefaults, Scene, SceneDescription, TriangleMesh};
use crate::camera::{Camera, CameraDesc};
use crate::error::{Error, Location, Result};
use crate::light::{PointLight, PointLightDesc, SpotLight, SpotLightDesc};
use crate::material::{Material, MaterialParams};
use glam::Vec3;
use std::collections::HashSet;
use std::path::PathBuf;

/// One triangle mesh as flat arrays, borrowed from the caller.
#[derive(Clone, Copy, Debug, Default)]
pub struct MeshArrays<'a> {
    /// Vertex positions, x y z per vertex.
    pub positions: &'a [f32],
    /// Vertex indices, three per triangle (counter-clockwise seen from the side the geometric
    /// normal `(p1 − p0) × (p2 − p0)` points to; emitters emit on that side).
    pub indices: &'a [u32],
    /// Shading normals, x y z per vertex (normalised here), or none.
    pub normals: Option<&'a [f32]>,
    /// Texture coordinates, u v per vertex, or none (checked, unused: no textures yet).
    pub uvs: Option<&'a [f32]>,
    /// Per triangle, the id [`SceneArrays::add_material`] returned.
    pub material_ids: &'a [u32],
}

/// A scene being assembled in memory; [`SceneArrays::commit`] makes it renderable.
#[derive(Clone, Debug)]
pub struct SceneArrays {
    desc: SceneDescription,
    camera: Option<CameraDesc>,
    /// Per mesh added: its largest material id and where it is (index into `material_ids`).
    largest_material_id: Vec<(u32, usize)>,
    /// Whether the meshes so far came with normals (None before the first mesh).
    with_normals: Option<bool>,
}

/// Film size of an in-memory scene unless [`SceneArrays::set_resolution`] says otherwise.
pub const DEFAULT_RESOLUTION: (u32, u32) = super::load::description::DEFAULT_RESOLUTION;

impl SceneArrays {
    /// An empty scene called `name`.
    pub fn new(name: &str) -> SceneArrays {
        let name = if name.trim().is_empty() {
            "memory".to_string()
        } else {
            name.to_string()
        };
        SceneArrays {
            desc: SceneDescription {
                source: PathBuf::from("<memory>").join(&name),
                name,
                camera: CameraDesc {
                    eye: Vec3::ZERO,
                    target: Vec3::NEG_Z,
                    up: Vec3::Y,
                    fov_y_degrees: 45.0,
                },
                resolution: DEFAULT_RESOLUTION,
                render: RenderDefaults::default(),
                mesh: TriangleMesh::default(),
                materials: Vec::new(),
                textures: Vec::new(),
                point_lights: Vec::new(),
                spot_lights: Vec::new(),
                stats: LoadStats::default(),
            },
            camera: None,
            largest_material_id: Vec::new(),
            with_normals: None,
        }
    }

    /// Adds a material; returns its id for [`MeshArrays::material_ids`].
    ///
    /// # Errors
    /// What [`Material::from_params`] refuses (negative or non-finite colours, Kd + Ks > 1, …),
    /// naming the material.
    pub fn add_material(&mut self, params: MaterialParams) -> Result<u32> {
        let id = self.desc.materials.len();
        Material::from_params(&params)
            .map_err(|e| scene_error(format!("material {id} (\"{}\"): {e}", params.name)))?;
        let id = u32::try_from(id).map_err(|_| scene_error("more than 2^32 materials".into()))?;
        self.desc.materials.push(params);
        Ok(id)
    }

    /// Adds a point light.
    ///
    /// # Errors
    /// A non-finite position, or a negative or non-finite intensity.
    pub fn add_point_light(&mut self, light: PointLightDesc) -> Result<()> {
        PointLight::new(&light).map_err(|e| {
            scene_error(format!("point light {}: {e}", self.desc.point_lights.len()))
        })?;
        self.desc.point_lights.push(light);
        Ok(())
    }

    /// Adds a spot light.
    ///
    /// # Errors
    /// What [`SpotLight::new`] refuses (target at the position, cone angle outside (0, 180], …).
    pub fn add_spot_light(&mut self, light: SpotLightDesc) -> Result<()> {
        SpotLight::new(&light)
            .map_err(|e| scene_error(format!("spot light {}: {e}", self.desc.spot_lights.len())))?;
        self.desc.spot_lights.push(light);
        Ok(())
    }

    /// Places the camera (required before [`SceneArrays::commit`]).
    ///
    /// # Errors
    /// What [`Camera::new`] refuses: non-finite vectors, eye = target, up parallel to the view,
    /// a field of view outside (0°, 180°).
    pub fn set_camera(&mut self, camera: CameraDesc) -> Result<()> {
        Camera::new(&camera, 1, 1).map_err(|e| scene_error(format!("camera: {e}")))?;
        self.camera = Some(camera);
        Ok(())
    }

    /// The film size the scene asks for (a render's settings may override it).
    ///
    /// # Errors
    /// What [`super::load::validate_resolution`] refuses.
    pub fn set_resolution(&mut self, width: u32, height: u32) -> Result<()> {
        super::load::validate_resolution(width, height)?;
        self.desc.resolution = (width, height);
        Ok(())
    }

    /// The film size the scene asks for.
    pub fn resolution(&self) -> (u32, u32) {
        self.desc.resolution
    }

    /// Checks a mesh and merges it into the scene's mesh; returns the mesh's number (0, 1, …),
    /// the one errors name.
    ///
    /// # Errors
    /// Array lengths that do not match, a non-finite or huge coordinate, a zero or non-finite
    /// normal, a non-finite UV, a vertex index out of range, normals on some meshes only: each
    /// naming the array and the index.
    pub fn add_mesh(&mut self, m: &MeshArrays) -> Result<usize> {
        let k = self.largest_material_id.len();
        let err = |msg: String| scene_error(format!("mesh {k}: {msg}"));
        let vertices = per_vertex(m.positions.len(), 3, "positions", None).map_err(err)?;
        if vertices == 0 {
            return Err(err(
                "positions is empty; expected 3 floats per vertex".into()
            ));
        }
        let triangles = per_vertex(m.indices.len(), 3, "indices", None).map_err(err)?;
        if triangles == 0 {
            return Err(err("indices is empty; expected 3 per triangle".into()));
        }
        if m.material_ids.len() != triangles {
            return Err(err(format!(
                "material_ids has {} entries; expected one per triangle ({triangles})",
                m.material_ids.len()
            )));
        }
        if let Some(n) = m.normals {
            per_vertex(n.len(), 3, "normals", Some(vertices)).map_err(err)?;
        }
        if let Some(uv) = m.uvs {
            per_vertex(uv.len(), 2, "uvs", Some(vertices)).map_err(err)?;
        }
        if let Some(before) = self.with_normals.filter(|&w| w != m.normals.is_some()) {
            let (this, others) = if before {
                ("has no normals", "have normals")
            } else {
                ("has normals", "have none")
            };
            return Err(err(format!(
                "{this} but the meshes before {others}; give normals for every mesh or for none"
            )));
        }
        let base = self.desc.mesh.positions.len();
        if base + vertices > u32::MAX as usize {
            return Err(err("the scene would hold more than 2^32 vertices".into()));
        }

        for (i, &x) in m.positions.iter().enumerate() {
            if !(x.is_finite() && (x.abs() as f64) <= MAX_COORDINATE) {
                return Err(err(format!(
                    "positions[{i}] (vertex {}, {}) = {x}: expected a finite coordinate of magnitude at most 1e18",
                    i / 3,
                    ["x", "y", "z"][i % 3]
                )));
            }
        }
        let normals: Option<Vec<Vec3>> = match m.normals {
            None => None,
            Some(n) => Some(
                n.chunks_exact(3)
                    .enumerate()
                    .map(|(v, c)| {
                        let n = Vec3::from_slice(c).normalize_or_zero();
                        if n == Vec3::ZERO || !n.is_finite() {
                            Err(err(format!(
                                "normals[{}..{}] (vertex {v}) = {c:?}: expected a finite, non-zero normal",
                                3 * v,
                                3 * v + 3
                            )))
                        } else {
                            Ok(n)
                        }
                    })
                    .collect::<Result<_>>()?,
            ),
        };
        if let Some(i) = m.uvs.and_then(|uv| uv.iter().position(|x| !x.is_finite())) {
            return Err(err(format!(
                "uvs[{i}] (vertex {}) = {}: expected a finite texture coordinate",
                i / 2,
                m.uvs.unwrap_or_default()[i]
            )));
        }
        if let Some(i) = m.indices.iter().position(|&v| v as usize >= vertices) {
            return Err(err(format!(
                "indices[{i}] = {} (triangle {}): expected a vertex index below {vertices} (positions holds {vertices} vertices)",
                m.indices[i],
                i / 3
            )));
        }

        // Checked: store.
        let mesh = &mut self.desc.mesh;
        mesh.positions
            .extend(m.positions.chunks_exact(3).map(Vec3::from_slice));
        match (&mut mesh.normals, normals) {
            (Some(all), Some(n)) => all.extend(n),
            (all @ None, Some(n)) => *all = Some(n),
            _ => {}
        }
        let stats = &mut self.desc.stats;
        for (t, (tri, &material)) in m.indices.chunks_exact(3).zip(m.material_ids).enumerate() {
            let tri = [tri[0], tri[1], tri[2]].map(|i| i + base as u32);
            if is_degenerate(tri.map(|i| mesh.positions[i as usize])) {
                stats.degenerate_triangles += 1;
                if stats.degenerate_examples.len() < DEGENERATE_EXAMPLES {
                    stats
                        .degenerate_examples
                        .push(Location::new(format!("mesh {k}, triangle {t}"), None));
                }
                continue;
            }
            mesh.triangles.push(tri);
            mesh.material.push(material);
        }
        let largest = m
            .material_ids
            .iter()
            .enumerate()
            .fold(
                (0, 0),
                |(best, at), (i, &id)| {
                    if id > best {
                        (id, i)
                    } else {
                        (best, at)
                    }
                },
            );
        self.largest_material_id.push(largest);
        self.with_normals = Some(m.normals.is_some());
        Ok(k)
    }

    /// The scene's description as [`Scene::new`] takes it, after the checks that need every
    /// part: a camera, at least one non-degenerate triangle, material ids in range.
    ///
    /// # Errors
    /// A missing camera or geometry, a material id out of range (naming mesh and index).
    pub fn description(&self) -> Result<SceneDescription> {
        let camera = self
            .camera
            .ok_or_else(|| scene_error("no camera; set one before commit".into()))?;
        let materials = self.desc.materials.len();
        for (k, &(id, i)) in self.largest_material_id.iter().enumerate() {
            if id as usize >= materials {
                return Err(scene_error(format!(
                    "mesh {k}: material_ids[{i}] = {id}: expected a material id below {materials} ({materials} materials added)"
                )));
            }
        }
        if self.desc.mesh.triangles.is_empty() {
            return Err(scene_error(format!(
                "no triangles to render ({} meshes, {} degenerate triangles skipped); add a mesh",
                self.largest_material_id.len(),
                self.desc.stats.degenerate_triangles
            )));
        }
        let mut desc = self.desc.clone();
        desc.camera = camera;
        let mesh = &desc.mesh;
        desc.stats.triangles = mesh.triangles.len();
        desc.stats.vertices = mesh.positions.len();
        desc.stats.distinct_positions = mesh
            .positions
            .iter()
            .map(|p| p.to_array().map(f32::to_bits))
            .collect::<HashSet<_>>()
            .len();
        Ok(desc)
    }

    /// Builds the scene (Embree acceleration structure, lights); the builder is left as it was.
    ///
    /// # Errors
    /// As [`SceneArrays::description`], then geometry that would not fit in the available memory
    /// ([`crate::limits::check_geometry_memory`]), then as [`Scene::new`] (no emitter, Embree
    /// failure).
    pub fn commit(&self) -> Result<Scene> {
        let desc = self.description()?;
        crate::limits::check_geometry_memory(&desc.mesh)?;
        Scene::new(desc)
    }
}

fn scene_error(message: String) -> Error {
    Error::Scene(message)
}

/// The number of elements in an array of `len` floats with `width` per element; when
/// `vertices` is given, the count must equal it.
fn per_vertex(
    len: usize,
    width: usize,
    array: &str,
    vertices: Option<usize>,
) -> std::result::Result<usize, String> {
    let what = if array == "indices" {
        "triangle"
    } else {
        "vertex"
    };
    if len % width != 0 {
        return Err(format!(
            "{array} has {len} values; expected {width} per {what}"
        ));
    }
    match vertices {
        Some(v) if len / width != v => Err(format!(
            "{array} has {len} values; expected {width} per vertex ({v} vertices: {} values)",
            v * width
        )),
        _ => Ok(len / width),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A floor quad lit by a point light, seen from above.
    fn quad() -> (Vec<f32>, Vec<u32>, Vec<u32>) {
        let positions = vec![
            -1.0, 0.0, -1.0, 1.0, 0.0, -1.0, 1.0, 0.0, 1.0, -1.0, 0.0, 1.0,
        ];
        (positions, vec![0, 2, 1, 0, 3, 2], vec![0, 0])
    }

    fn builder() -> SceneArrays {
        let mut s = SceneArrays::new("quad");
        s.add_material(MaterialParams::default()).unwrap();
        s.add_point_light(PointLightDesc {
            position: Vec3::new(0.0, 2.0, 0.0),
            intensity: Vec3::ONE,
        })
        .unwrap();
        s.set_camera(CameraDesc {
            eye: Vec3::new(0.0, 3.0, 3.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_degrees: 40.0,
        })
        .unwrap();
        s
    }

    fn message<T>(r: Result<T>) -> String {
        match r {
            Ok(_) => panic!("expected an error"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn a_quad_commits_with_its_triangles_and_stats() {
        let (p, i, m) = quad();
        let mut s = builder();
        let mesh = MeshArrays {
            positions: &p,
            indices: &i,
            material_ids: &m,
            ..Default::default()
        };
        assert_eq!(s.add_mesh(&mesh).unwrap(), 0);
        let d = s.description().unwrap();
        assert_eq!(d.mesh.triangles, vec![[0, 2, 1], [0, 3, 2]]);
        assert_eq!((d.stats.triangles, d.stats.vertices), (2, 4));
        let scene = s.commit().unwrap();
        assert_eq!(scene.mesh().triangles.len(), 2);
        assert_eq!(scene.lights().lights().len(), 1);
    }

    #[test]
    fn errors_name_the_mesh_the_array_and_the_index() {
        let (p, i, m) = quad();
        let mut s = builder();
        let bad_index = [0, 2, 1, 0, 3, 9];
        let e = message(s.add_mesh(&MeshArrays {
            positions: &p,
            indices: &bad_index,
            material_ids: &m,
            ..Default::default()
        }));
        assert!(e.contains("mesh 0: indices[5] = 9 (triangle 1)"), "{e}");
        let mut nan = p.clone();
        nan[4] = f32::NAN;
        let e = message(s.add_mesh(&MeshArrays {
            positions: &nan,
            indices: &i,
            material_ids: &m,
            ..Default::default()
        }));
        assert!(e.contains("positions[4] (vertex 1, y) = NaN"), "{e}");
        let e = message(s.add_mesh(&MeshArrays {
            positions: &p[..10],
            indices: &i,
            material_ids: &m,
            ..Default::default()
        }));
        assert!(
            e.contains("positions has 10 values; expected 3 per vertex"),
            "{e}"
        );
        let e = message(s.add_mesh(&MeshArrays {
            positions: &p,
            indices: &i,
            material_ids: &[0],
            ..Default::default()
        }));
        assert!(
            e.contains("material_ids has 1 entries; expected one per triangle (2)"),
            "{e}"
        );
        let zero = [0.0f32; 12];
        let e = message(s.add_mesh(&MeshArrays {
            positions: &p,
            indices: &i,
            normals: Some(&zero),
            material_ids: &m,
            ..Default::default()
        }));
        assert!(e.contains("normals[0..3] (vertex 0)"), "{e}");
        let e = message(s.add_mesh(&MeshArrays {
            positions: &p,
            indices: &i,
            uvs: Some(&[0.0; 6]),
            material_ids: &m,
            ..Default::default()
        }));
        assert!(
            e.contains("uvs has 6 values; expected 2 per vertex (4 vertices: 8 values)"),
            "{e}"
        );
        // Nothing was stored by the failed calls: a material id out of range is found at commit.
        let e = message(s.description());
        assert!(e.contains("no triangles to render"), "{e}");
        s.add_mesh(&MeshArrays {
            positions: &p,
            indices: &i,
            material_ids: &[0, 3],
            ..Default::default()
        })
        .unwrap();
        let e = message(s.commit());
        assert!(
            e.contains("mesh 0: material_ids[1] = 3: expected a material id below 1"),
            "{e}"
        );
        // … and fixed by adding the materials it names.
        for _ in 0..3 {
            s.add_material(MaterialParams::default()).unwrap();
        }
        assert!(s.commit().is_ok());
    }

    #[test]
    fn normals_on_some_meshes_only_are_refused_and_degenerate_triangles_skipped() {
        let (p, i, m) = quad();
        let up: Vec<f32> = [0.0, 2.0, 0.0].repeat(4);
        let mut s = builder();
        s.add_mesh(&MeshArrays {
            positions: &p,
            indices: &i,
            normals: Some(&up),
            material_ids: &m,
            ..Default::default()
        })
        .unwrap();
        let e = message(s.add_mesh(&MeshArrays {
            positions: &p,
            indices: &i,
            material_ids: &m,
            ..Default::default()
        }));
        assert!(
            e.contains("mesh 1: has no normals but the meshes before have normals"),
            "{e}"
        );
        s.add_mesh(&MeshArrays {
            positions: &p,
            indices: &[0, 1, 1, 0, 2, 1],
            normals: Some(&up),
            material_ids: &m,
            ..Default::default()
        })
        .unwrap();
        let d = s.description().unwrap();
        assert_eq!(d.stats.degenerate_triangles, 1);
        assert_eq!(d.mesh.triangles.len(), 3);
        assert_eq!(d.mesh.normals.as_ref().unwrap()[0], Vec3::Y);
    }

    #[test]
    fn bad_materials_lights_and_cameras_are_named() {
        let mut s = SceneArrays::new("x");
        let e = message(s.add_material(MaterialParams {
            name: "red".into(),
            kd: Vec3::new(-1.0, 0.0, 0.0),
            ..Default::default()
        }));
        assert!(e.contains("material 0 (\"red\")"), "{e}");
        let e = message(s.add_spot_light(SpotLightDesc {
            position: Vec3::ZERO,
            target: Vec3::ZERO,
            intensity: Vec3::ONE,
            cone_angle_degrees: 30.0,
            falloff_start_degrees: 20.0,
        }));
        assert!(e.contains("spot light 0"), "{e}");
        let e = message(s.set_camera(CameraDesc {
            eye: Vec3::ZERO,
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_degrees: 40.0,
        }));
        assert!(e.contains("camera"), "{e}");
        assert!(message(s.description()).contains("no camera"));
    }
}
