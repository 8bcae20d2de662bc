//! Loading scene files: TOML scene descriptions and OBJ/MTL geometry.
//!
//! A scene is a folder with a `scene.toml` that names the camera, film, optional render
//! defaults, lights, and the OBJ files holding the geometry. Everything is read through one
//! resolver (`resolve.rs`), so the embedded Cornell box ([`load_embedded`]) and scenes on disk
//! ([`load_scene_file`]) go through the same parsing code. The result is a [`LoadedScene`]: one
//! merged [`TriangleMesh`], the materials it indexes, and the lights.
//!
//! # scene.toml
//!
//! ```toml
//! name = "cornell-box"            # optional; default: the folder's name
//!
//! [camera]                        # required
//! eye = [278.0, 273.0, -800.0]    # required
//! target = [278.0, 273.0, 0.0]    # required
//! up = [0.0, 1.0, 0.0]            # optional, default +y
//! fov_y = 39.3077                 # required: vertical field of view, degrees, in (0, 180)
//!
//! [film]                          # optional, default 256 x 256
//! resolution = [256, 256]         # width, height: see validate_resolution
//!
//! [render]                        # optional, every key optional
//! spp = 64                        # samples per pixel, >= 1
//! seed = 7
//! integrator = "path"             # names are checked by the renderer, not here
//! sampler = "sobol"
//! max_depth = 16
//!
//! [[mesh]]                        # one or more
//! file = "cornell-box.obj"        # relative to this file's folder
//! scale = 1.0                     # optional: a number or [x, y, z], finite and non-zero
//! translate = [0.0, 0.0, 0.0]     # optional; p' = scale * p + translate
//!
//! [[light]]                       # zero or more
//! type = "spot"                   # "point" or "spot"
//! position = [278.0, 500.0, 278.0]
//! intensity = [100.0, 100.0, 100.0]   # W/sr per channel, >= 0
//! target = [278.0, 0.0, 278.0]    # spot only, required
//! cone_angle = 30.0               # spot only, required: half-angle in degrees, in (0, 180)
//! falloff_start = 25.0            # spot only, optional: in [0, cone_angle], default cone_angle
//! ```
//!
//! Unknown keys are errors that name the file, the line, the section and the nearest valid key:
//! `scenes/x/scene.toml:4: unknown key "fovy" in [camera]; did you mean "fov_y"?`. Numbers are
//! checked for meaning (finite, magnitude ≤ 1e18 for coordinates, ranges above).
//!
//! # Geometry
//!
//! OBJ and MTL are described in the docs of `obj.rs` and `mtl.rs` (which statements are read, which are
//! ignored, which are errors). Decisions taken here:
//! - **One mesh.** All OBJ files are merged into one [`TriangleMesh`]; materials of every file
//!   are concatenated, and faces without `usemtl` share one default grey diffuse material
//!   ([`DEFAULT_MATERIAL_NAME`], `MaterialParams::default()`), added only when used.
//! - **Transforms.** `p' = s ⊙ p + t`; normals transform by the inverse transpose,
//!   `n' = normalize(n ⊘ s)`. A scale with negative determinant mirrors the mesh, which would
//!   flip every triangle's geometric normal `(p1 − p0) × (p2 − p0)` relative to its surface;
//!   the winding is reversed in that case so one-sided emitters keep facing the same side.
//! - **Degenerate triangles** — where the geometric normal cannot be formed in f32: the cross
//!   product of the edges is zero (repeated vertices, collinear points) or not a normal float —
//!   are skipped, counted, and their first [`DEGENERATE_EXAMPLES`] `file:line` locations kept
//!   in [`LoadStats`]. They have no area, so skipping them changes no image.
//! - **Shading normals** ([`TriangleMesh::normals`]) exist only when every face vertex of every
//!   OBJ file names a `vn`; a partial set would leave some vertices undefined, and inventing
//!   normals for them would be a choice the renderer should make, not the loader.
//! - **Errors.** A scene needs at least one `[[mesh]]` (a lights-only scene has nothing to
//!   see: every pixel would be black) and at least one emitter: a triangle whose material has
//!   `Ke > 0`, or a point or spot light with positive intensity. Both are [`Error::Scene`]
//!   naming the scene file. Every OBJ must contribute at least one face.
//!
//! - **Texture coordinates** ([`TriangleMesh::uvs`]) exist when some file has them; vertices
//!   of files (or faces) without `vt` get (0, 0), so a textured material on them reads one texel.
//! - **Textures** ([`LoadedScene::textures`]) are decoded once per file, after a memory check,
//!   by `textures.rs`; a texture that cannot be read is an error at the line naming it.
//!
//! Left out deliberately: rotations in `[[mesh]]` (not needed by any scene yet), free-form OBJ
//! geometry; lines and points are skipped (they have no area).

pub(crate) mod description;
#[cfg(test)]
mod fuzz;
pub(crate) mod gltf_scene;
pub(crate) mod mtl;
pub(crate) mod obj;
pub(crate) mod resolve;
#[cfg(test)]
mod tests;
pub(crate) mod text;
pub(crate) mod textures;

use crate::camera::CameraDesc;
use crate::error::{Error, Location, Result};
use crate::light::{PointLightDesc, SpotLightDesc};
use crate::material::MaterialParams;
use crate::texture::Texture;
use glam::{Vec2, Vec3};
pub use gltf_scene::LUMENS_PER_WATT;
use resolve::{DiskResolver, MapResolver, Resolver};
use std::collections::{BTreeMap, HashSet};
use std::path::{Path, PathBuf};

/// Longest film side accepted.
pub const MAX_RESOLUTION_SIDE: u32 = 16384;
/// Most film pixels accepted: 2^26 (8192 × 8192); a float RGB film of this size is 768 MiB.
pub const MAX_RESOLUTION_PIXELS: u64 = 1 << 26;
/// How many degenerate-triangle locations [`LoadStats`] keeps.
pub const DEGENERATE_EXAMPLES: usize = 8;
/// Name of the material given to faces that come before any `usemtl`.
pub const DEFAULT_MATERIAL_NAME: &str = "<default>";

/// A scene read from files, checked, with all geometry merged into one mesh.
#[derive(Clone, Debug)]
pub struct LoadedScene {
    /// The `name` key, or the scene folder's name.
    pub name: String,
    /// The scene.toml that was read (`<embedded>/cornell-box/scene.toml` for the embedded box).
    pub source: PathBuf,
    /// The camera.
    pub camera: CameraDesc,
    /// Film width and height in pixels.
    pub resolution: (u32, u32),
    /// Per-scene render defaults; the command line overrides them.
    pub render: RenderDefaults,
    /// All geometry.
    pub mesh: TriangleMesh,
    /// Materials, indexed by [`TriangleMesh::material`].
    pub materials: Vec<MaterialParams>,
    /// Point lights.
    pub point_lights: Vec<PointLightDesc>,
    /// Spot lights.
    pub spot_lights: Vec<SpotLightDesc>,
    /// Decoded textures, indexed by the materials' maps.
    pub textures: Vec<Texture>,
    /// What loading found.
    pub stats: LoadStats,
}

/// Render settings a scene may suggest. Names are plain strings: the renderer checks them.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RenderDefaults {
    /// Samples per pixel (≥ 1).
    pub spp: Option<u32>,
    /// Random seed.
    pub seed: Option<u64>,
    /// Integrator name.
    pub integrator: Option<String>,
    /// Sampler name.
    pub sampler: Option<String>,
    /// Longest path, in bounces.
    pub max_depth: Option<u32>,
}

/// Indexed triangles with one material per triangle.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions (world space).
    pub positions: Vec<Vec3>,
    /// Unit shading normals per vertex, indexed like `positions`; present only when every face
    /// vertex of every OBJ file has a `vn`.
    pub normals: Option<Vec<Vec3>>,
    /// Texture coordinates per vertex (v up), indexed like `positions`; present when some
    /// input file has them (vertices without get zero).
    pub uvs: Option<Vec<Vec2>>,
    /// Vertex indices; the geometric normal is `normalize((p1 − p0) × (p2 − p0))`.
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle, an index into [`LoadedScene::materials`].
    pub material: Vec<u32>,
}

/// What loading read and skipped.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadStats {
    /// Triangles kept.
    pub triangles: usize,
    /// Vertices in the merged mesh.
    pub vertices: usize,
    /// Distinct vertex positions; `vertices − distinct_positions` vertices are duplicates
    /// (split by material, or by differing normals and texture coordinates).
    pub distinct_positions: usize,
    /// Degenerate triangles skipped.
    pub degenerate_triangles: usize,
    /// The first [`DEGENERATE_EXAMPLES`] of them: the face's file and line.
    pub degenerate_examples: Vec<Location>,
    /// Statements read but ignored (`vt`, `s`, `Ka`, `map_Kd`, …) and how often.
    pub ignored_statements: BTreeMap<String, usize>,
    /// Every file read, in order.
    pub files_read: Vec<PathBuf>,
}

/// True when a triangle's geometric normal cannot be formed in f32: the cross product of its
/// edges is zero (repeated vertices, collinear points) or not a normal float. Such triangles have
/// no area; loaders skip and count them.
pub(crate) fn is_degenerate([p0, p1, p2]: [Vec3; 3]) -> bool {
    let n = (p1 - p0).cross(p2 - p0);
    !(n.length_squared().is_normal() && n.normalize().is_finite())
}

/// Checks a film size.
///
/// # Errors
/// [`Error::Settings`] when a side is zero, a side exceeds [`MAX_RESOLUTION_SIDE`], or the
/// pixel count exceeds [`MAX_RESOLUTION_PIXELS`].
pub fn validate_resolution(width: u32, height: u32) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(Error::Settings(format!(
            "resolution {width}x{height}: both sides must be at least 1"
        )));
    }
    if width > MAX_RESOLUTION_SIDE || height > MAX_RESOLUTION_SIDE {
        return Err(Error::Settings(format!(
            "resolution {width}x{height}: a side exceeds the limit of {MAX_RESOLUTION_SIDE} pixels"
        )));
    }
    let pixels = u64::from(width) * u64::from(height);
    if pixels > MAX_RESOLUTION_PIXELS {
        return Err(Error::Settings(format!(
            "resolution {width}x{height}: {pixels} pixels exceed the limit of {MAX_RESOLUTION_PIXELS} (2^26)"
        )));
    }
    Ok(())
}

/// The scenes built into the binary, as `(name, [(file, text)])`.
const EMBEDDED: &[(&str, &[(&str, &str)])] = &[(
    "cornell-box",
    &[
        (
            "scene.toml",
            include_str!("../../../scenes/cornell-box/scene.toml"),
        ),
        (
            "cornell-box.obj",
            include_str!("../../../scenes/cornell-box/cornell-box.obj"),
        ),
        (
            "cornell-box.mtl",
            include_str!("../../../scenes/cornell-box/cornell-box.mtl"),
        ),
    ],
)];

const EMBEDDED_NAMES: &[&str] = &["cornell-box"];

/// Names accepted by [`load_embedded`].
pub fn embedded_names() -> &'static [&'static str] {
    EMBEDDED_NAMES
}

/// Loads a scene built into the binary (see [`embedded_names`]).
///
/// # Errors
/// [`Error::Settings`] for an unknown name; otherwise as [`load_scene_file`].
pub fn load_embedded(name: &str) -> Result<LoadedScene> {
    let Some((_, files)) = EMBEDDED.iter().find(|(n, _)| *n == name) else {
        return Err(Error::Settings(format!(
            "unknown embedded scene \"{name}\"{}",
            text::suggestion(name, EMBEDDED_NAMES)
        )));
    };
    let resolver = MapResolver {
        root: PathBuf::from("<embedded>").join(name),
        files: files
            .iter()
            .map(|(p, t)| (PathBuf::from(p), t.to_string()))
            .collect(),
    };
    load_with(&resolver, Path::new("scene.toml"), name)
}

/// Loads `path`: a scene.toml, or a folder holding one.
///
/// # Errors
/// [`Error::Io`] for files that cannot be read (or are folders), [`Error::Parse`] with file and
/// line for bad content, [`Error::Scene`] for a scene without geometry or emitter.
pub fn load_scene_file(path: &Path) -> Result<LoadedScene> {
    let file = if path.is_dir() {
        let inner = path.join("scene.toml");
        if !inner.is_file() {
            return Err(Error::io(
                path,
                "cannot read",
                std::io::Error::other(
                    "is a directory without a scene.toml; expected a scene.toml file or a scene folder",
                ),
            ));
        }
        inner
    } else {
        path.to_path_buf()
    };
    let root = file.parent().unwrap_or(Path::new("")).to_path_buf();
    let relative = PathBuf::from(file.file_name().unwrap_or(file.as_os_str()));
    // The folder's name, as the user sees it (canonical, so `.` or `scene.toml` alone work too).
    let folder = std::fs::canonicalize(&file)
        .ok()
        .and_then(|p| {
            p.parent()?
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
        })
        .unwrap_or_else(|| "scene".to_string());
    load_with(&DiskResolver { root }, &relative, &folder)
}

/// The one loading path: scene.toml at `scene` through `resolver`, then its meshes.
pub(crate) fn load_with(
    resolver: &dyn Resolver,
    scene: &Path,
    default_name: &str,
) -> Result<LoadedScene> {
    let source = resolver.display_path(scene);
    let text = resolver.read_text(scene)?;
    let desc = description::parse_scene_toml(&source, &text)?;
    let mut stats = LoadStats {
        files_read: vec![source.clone()],
        ..LoadStats::default()
    };
    if desc.meshes.is_empty() {
        return Err(Error::Scene(format!(
            "{}: no [[mesh]] entries; a scene needs geometry to render",
            source.display()
        )));
    }
    let mut textures = textures::TextureTable::default();
    let mut files = Vec::with_capacity(desc.meshes.len());
    for entry in &desc.meshes {
        files.push(load_mesh_file(
            resolver,
            &entry.file,
            &mut stats,
            &mut textures,
        )?);
    }
    assemble(source, desc, files, stats, textures, default_name)
}

/// One `[[mesh]]` file's content: geometry with its materials, and the lights a glTF carries.
struct MeshFile {
    geometry: obj::ObjGeometry,
    point_lights: Vec<PointLightDesc>,
    spot_lights: Vec<SpotLightDesc>,
}

/// Reads an OBJ, or a glTF (`.gltf`, `.glb`), by its extension.
fn load_mesh_file(
    resolver: &dyn Resolver,
    file: &Path,
    stats: &mut LoadStats,
    textures: &mut textures::TextureTable,
) -> Result<MeshFile> {
    if gltf_scene::is_gltf(file) {
        let g = gltf_scene::load_gltf(resolver, file, stats, textures)?;
        Ok(MeshFile {
            geometry: g.geometry,
            point_lights: g.point_lights,
            spot_lights: g.spot_lights,
        })
    } else {
        Ok(MeshFile {
            geometry: obj::load_obj(resolver, file, stats, textures)?,
            point_lights: Vec::new(),
            spot_lights: Vec::new(),
        })
    }
}

/// Film height of a glTF scene rendered directly; its width follows the camera's aspect ratio.
pub const GLTF_FILM_HEIGHT: u32 = 256;

/// Loads a glTF file (`.gltf` or `.glb`) as a whole scene: its geometry, materials, lights and
/// the perspective camera named `camera` (by the camera's or its node's name), else the first
/// one in node order. The film is [`GLTF_FILM_HEIGHT`] pixels high and as wide as the camera's
/// aspect ratio asks (square without one). See `gltf_scene.rs` for the mapping.
///
/// # Errors
/// As [`load_scene_file`]; a file without a perspective camera, or without the named one.
pub fn load_gltf_file(path: &Path, camera: Option<&str>) -> Result<LoadedScene> {
    let root = path.parent().unwrap_or(Path::new("")).to_path_buf();
    let relative = PathBuf::from(path.file_name().unwrap_or(path.as_os_str()));
    let resolver = DiskResolver { root };
    let mut stats = LoadStats::default();
    let mut textures = textures::TextureTable::default();
    let g = gltf_scene::load_gltf(&resolver, &relative, &mut stats, &mut textures)?;
    let names: Vec<String> = g.cameras.iter().filter_map(|c| c.name.clone()).collect();
    let chosen = match camera {
        Some(name) => g.cameras.iter().find(|c| c.name.as_deref() == Some(name)).ok_or_else(|| {
            let known: Vec<&str> = names.iter().map(String::as_str).collect();
            Error::parse(
                path,
                None,
                format!(
                    "no camera named \"{name}\"{}",
                    if known.is_empty() {
                        "; the file's cameras have no names".to_string()
                    } else {
                        text::suggestion(name, &known)
                    }
                ),
            )
        })?,
        None => g.cameras.first().ok_or_else(|| {
            Error::parse(
                path,
                None,
                "no perspective camera; a glTF rendered directly needs one (or name the file as a [[mesh]] in a scene.toml with its own [camera])",
            )
        })?,
    };
    let width = chosen.aspect.map_or(GLTF_FILM_HEIGHT, |a| {
        ((GLTF_FILM_HEIGHT as f32 * a).round() as u32).clamp(1, MAX_RESOLUTION_SIDE)
    });
    let desc = description::SceneDescription {
        name: None,
        camera: chosen.desc,
        resolution: (width, GLTF_FILM_HEIGHT),
        render: RenderDefaults::default(),
        meshes: vec![description::MeshEntry {
            file: relative.clone(),
            scale: Vec3::ONE,
            translate: Vec3::ZERO,
            line: 0,
        }],
        point_lights: Vec::new(),
        spot_lights: Vec::new(),
    };
    let default_name = path
        .file_stem()
        .map_or("scene".to_string(), |s| s.to_string_lossy().into_owned());
    let files = vec![MeshFile {
        geometry: g.geometry,
        point_lights: g.point_lights,
        spot_lights: g.spot_lights,
    }];
    assemble(
        resolver.display_path(&relative),
        desc,
        files,
        stats,
        textures,
        &default_name,
    )
}

/// Merges the files of `desc.meshes` (read into `files`, in order) into one scene.
fn assemble(
    source: PathBuf,
    mut desc: description::SceneDescription,
    files: Vec<MeshFile>,
    mut stats: LoadStats,
    textures: textures::TextureTable,
    default_name: &str,
) -> Result<LoadedScene> {
    let mut mesh = TriangleMesh {
        normals: Some(Vec::new()),
        ..TriangleMesh::default()
    };
    let mut materials: Vec<MaterialParams> = Vec::new();
    let mut default_material: Option<u32> = None;
    let index_error = || {
        Error::Scene(format!(
            "{}: more than 2^32 vertices or materials",
            source.display()
        ))
    };

    for (entry, file) in desc.meshes.iter().zip(files) {
        let obj = file.geometry;
        let place = |p: Vec3| p * entry.scale + entry.translate;
        desc.point_lights
            .extend(file.point_lights.into_iter().map(|l| PointLightDesc {
                position: place(l.position),
                ..l
            }));
        desc.spot_lights
            .extend(file.spot_lights.into_iter().map(|l| SpotLightDesc {
                position: place(l.position),
                target: place(l.target),
                ..l
            }));
        let base_vertex = u32::try_from(mesh.positions.len()).map_err(|_| index_error())?;
        let base_material = materials.len();
        materials.extend(obj.materials.iter().cloned());

        for p in &obj.positions {
            let q = *p * entry.scale + entry.translate;
            if !(q.is_finite() && q.abs().max_element() as f64 <= text::MAX_COORDINATE) {
                return Err(Error::parse(
                    &source,
                    (entry.line > 0).then_some(entry.line),
                    format!(
                        "{}: vertex {p} becomes {q} after scale and translate; expected finite coordinates of magnitude at most 1e18",
                        obj.path.display()
                    ),
                ));
            }
            mesh.positions.push(q);
        }
        match (&mut mesh.normals, &obj.normals) {
            (Some(all), Some(normals)) => all.extend(
                normals
                    .iter()
                    .map(|n| (*n / entry.scale).normalize_or_zero()),
            ),
            (all, _) => *all = None,
        }
        match (&mut mesh.uvs, obj.uvs) {
            (Some(all), Some(uvs)) => all.extend(uvs),
            (Some(all), None) => all.resize(mesh.positions.len(), Vec2::ZERO),
            (all @ None, Some(uvs)) => {
                let mut v = vec![Vec2::ZERO; mesh.positions.len() - uvs.len()];
                v.extend(uvs);
                *all = Some(v);
            }
            (None, None) => {}
        }

        let mirrored = entry.scale.x * entry.scale.y * entry.scale.z < 0.0;
        for &(t, material, line) in &obj.triangles {
            let [a, b, c] = t.map(|i| i + base_vertex);
            let tri = if mirrored { [a, c, b] } else { [a, b, c] };
            if is_degenerate(tri.map(|i| mesh.positions[i as usize])) {
                stats.degenerate_triangles += 1;
                if stats.degenerate_examples.len() < DEGENERATE_EXAMPLES {
                    stats
                        .degenerate_examples
                        .push(Location::new(&obj.path, (line > 0).then_some(line)));
                }
                continue;
            }
            let m = match material {
                Some(m) => u32::try_from(base_material + m).map_err(|_| index_error())?,
                None => *default_material.get_or_insert_with(|| {
                    materials.push(MaterialParams {
                        name: DEFAULT_MATERIAL_NAME.to_string(),
                        ..MaterialParams::default()
                    });
                    (materials.len() - 1) as u32
                }),
            };
            mesh.triangles.push(tri);
            mesh.material.push(m);
        }
    }

    if mesh.triangles.is_empty() {
        return Err(Error::Scene(format!(
            "{}: every triangle is degenerate ({} skipped, first at {}); nothing to render",
            source.display(),
            stats.degenerate_triangles,
            stats
                .degenerate_examples
                .first()
                .map_or("?".to_string(), |l| l.to_string())
        )));
    }
    let emissive_triangle = mesh
        .material
        .iter()
        .any(|&m| materials[m as usize].ke.max_element() > 0.0);
    let emissive_light = desc
        .point_lights
        .iter()
        .map(|l| l.intensity)
        .chain(desc.spot_lights.iter().map(|l| l.intensity))
        .any(|i| i.max_element() > 0.0);
    if !(emissive_triangle || emissive_light) {
        return Err(Error::Scene(format!(
            "{}: no emitter: no triangle has a material with Ke > 0 and no point or spot light has positive intensity",
            source.display()
        )));
    }

    stats.triangles = mesh.triangles.len();
    stats.vertices = mesh.positions.len();
    stats.distinct_positions = mesh
        .positions
        .iter()
        .map(|p| p.to_array().map(f32::to_bits))
        .collect::<HashSet<_>>()
        .len();

    Ok(LoadedScene {
        name: desc.name.unwrap_or_else(|| default_name.to_string()),
        source,
        camera: desc.camera,
        resolution: desc.resolution,
        render: desc.render,
        mesh,
        materials,
        point_lights: desc.point_lights,
        spot_lights: desc.spot_lights,
        textures: textures.textures,
        stats,
    })
}
