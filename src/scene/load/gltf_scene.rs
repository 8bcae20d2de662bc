//! glTF 2.0 (`.gltf` with its buffers, or binary `.glb`), read with the `gltf` crate.
//!
//! Every buffer and image goes through the scene's resolver (file URIs relative to the glTF's
//! folder, percent-escapes decoded; `data:` URIs decoded from base64; GLB's binary chunk), so a
//! glTF named by a scene.toml and one rendered directly are read the same way.
//!
//! # Mapping
//!
//! | glTF | radiant |
//! |---|---|
//! | default scene (else the first), node hierarchy, TRS or matrix transforms | one merged mesh in world space; normals by the inverse transpose; winding reversed under a mirroring transform |
//! | mesh primitives: TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN, indexed or not | triangles; POINTS and LINES are skipped and counted (no area) |
//! | POSITION, NORMAL, TEXCOORD_n (n of the base colour texture, else 0) | positions, shading normals (only when every primitive has them), uv with v flipped to radiant's v-up |
//! | perspective camera (the first in node order, or the one named by `--camera`) | pinhole: eye at the node's origin, looking down its −z, up its +y; `yfov` → `fov_y`; the aspect ratio sets the film width (height 256) |
//! | `baseColorFactor` × `baseColorTexture` (sRGB) | Kd (and `map_Kd`) |
//! | metallic = 0, roughness = 1 | [`crate::material::Diffuse`] of the base colour |
//! | metallic = 1, roughness = 0 | [`crate::material::Mirror`] tinted by the base colour |
//! | otherwise | [`crate::material::Glossy`]: Kd = (1 − m)·0.96·base, Ks = m·base + (1 − m)·0.04 (F0 of 4 % for dielectrics), Phong exponent Ns = 2/α² − 2 with α = roughness² (the Beckmann–Phong correspondence, Walter et al. 2007), at most 1e6; the texture multiplies Kd, and Ks too when m ≥ ½ |
//! | `KHR_materials_transmission` factor > 0, `KHR_materials_ior` (default 1.5) | [`crate::material::Dielectric`] of that index |
//! | `emissiveFactor` × `KHR_materials_emissive_strength` | Ke: a one-sided area light on the front (counter-clockwise) face |
//! | alphaMode MASK (`alphaCutoff`, default 0.5), BLEND | an alpha cut-out (base colour alpha × texture alpha ≥ cutoff); BLEND is cut at 0.5 (radiant has no partial transparency) |
//! | sampler wrap CLAMP_TO_EDGE | clamped lookups; REPEAT and MIRRORED_REPEAT repeat |
//! | `KHR_lights_punctual` point, spot | point and spot lights; intensity in candela (lm/sr) → W/sr by the luminous efficacy 683 lm/W that defines the candela (I = colour · intensity / 683); spot `outerConeAngle` → cone angle, `innerConeAngle` → falloff start; `range` ignored (a culling hint; the inverse-square law holds) |
//!
//! Ignored, and counted in [`super::LoadStats::ignored_statements`]: directional lights (lux;
//! radiant has no light at infinity), orthographic cameras, `metallicRoughnessTexture`,
//! `normalTexture`, `occlusionTexture`, `emissiveTexture` (an area light has one radiance),
//! skins, morph targets and animations. A file whose `extensionsRequired` names anything else
//! is refused (its content would be misread). glTF lengths are metres; radiant's are whatever
//! the scene uses, so no scaling is applied. Materials are radiometric: `emissiveFactor` ×
//! strength is the emitted radiance as is.

use super::obj::ObjGeometry;
use super::resolve::Resolver;
use super::text::MAX_COORDINATE;
use super::textures::TextureTable;
use super::LoadStats;
use crate::camera::CameraDesc;
use crate::error::{Error, Location, Result};
use crate::light::{PointLightDesc, SpotLightDesc};
use crate::material::{Cutout, MaterialParams, MAX_PHONG_EXPONENT};
use crate::texture::{Channel, Encoding, TextureMap};
use base64::Engine;
use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Lumens per watt at 555 nm: the definition of the candela, which converts glTF's photometric
/// light intensities (cd = lm/sr) to radiant's radiometric ones (W/sr).
pub const LUMENS_PER_WATT: f32 = 683.0;

/// Extensions radiant reads (or may ignore without misreading the file).
const SUPPORTED: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_materials_emissive_strength",
];

/// A perspective camera of a glTF file.
#[derive(Clone, Debug)]
pub(crate) struct GltfCamera {
    /// The camera's (or else its node's) name.
    pub name: Option<String>,
    /// Placement and field of view.
    pub desc: CameraDesc,
    /// Width / height, when the file gives it.
    pub aspect: Option<f32>,
}

/// What a glTF file holds, in its own world coordinates.
pub(crate) struct GltfContent {
    pub geometry: ObjGeometry,
    pub cameras: Vec<GltfCamera>,
    pub point_lights: Vec<PointLightDesc>,
    pub spot_lights: Vec<SpotLightDesc>,
}

/// True for a file name ending in `.gltf` or `.glb` (any case).
pub(crate) fn is_gltf(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
}

fn count(stats: &mut LoadStats, what: &str) {
    *stats
        .ignored_statements
        .entry(format!("glTF {what}"))
        .or_default() += 1;
}

/// Reads the glTF at `relative`.
pub(crate) fn load_gltf(
    resolver: &dyn Resolver,
    relative: &Path,
    stats: &mut LoadStats,
    textures: &mut TextureTable,
) -> Result<GltfContent> {
    let path = resolver.display_path(relative);
    let bytes = resolver.read_bytes(relative)?;
    stats.files_read.push(path.clone());
    let folder = relative.parent().unwrap_or(Path::new("")).to_path_buf();
    let fail = |message: String| Error::parse(&path, None, message);
    let gltf = gltf::Gltf::from_slice(&bytes).map_err(|e| match &e {
        gltf::Error::Deserialize(j) => {
            Error::parse(&path, Some(j.line()), format!("not valid glTF JSON: {j}"))
        }
        other => fail(format!("not a valid glTF 2.0 file: {other}")),
    })?;
    let document = &gltf.document;
    if let Some(ext) = document
        .extensions_required()
        .find(|e| !SUPPORTED.contains(e))
    {
        return Err(fail(format!(
            "requires the extension {ext}, which radiant does not read (it reads {})",
            SUPPORTED.join(", ")
        )));
    }

    // ---- buffers ------------------------------------------------------------------------------
    let mut buffers: Vec<Vec<u8>> = Vec::new();
    for buffer in document.buffers() {
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| {
                fail(format!(
                    "buffer {} refers to the binary chunk, but the file has none",
                    buffer.index()
                ))
            })?,
            gltf::buffer::Source::Uri(uri) => read_uri(resolver, &folder, uri)
                .map_err(|m| fail(format!("buffer {}: {m}", buffer.index())))?,
        };
        if data.len() < buffer.length() {
            return Err(fail(format!(
                "buffer {} holds {} bytes; the file declares {}",
                buffer.index(),
                data.len(),
                buffer.length()
            )));
        }
        buffers.push(data);
    }

    // ---- materials ----------------------------------------------------------------------------
    let mut images: HashMap<usize, u32> = HashMap::new();
    let mut materials = Vec::new();
    let mut hidden = Vec::new(); // materials that are cut away entirely (constant alpha)
    for m in document.materials() {
        let (params, invisible) = material(
            &m,
            resolver,
            &folder,
            &path,
            &buffers,
            textures,
            &mut images,
            stats,
        )?;
        materials.push(params);
        hidden.push(invisible);
    }

    // ---- nodes --------------------------------------------------------------------------------
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .ok_or_else(|| fail("no scene: the file defines no scenes to render".into()))?;
    let mut out = GltfContent {
        geometry: ObjGeometry {
            path: path.clone(),
            positions: Vec::new(),
            normals: Some(Vec::new()),
            uvs: None,
            triangles: Vec::new(),
            materials,
        },
        cameras: Vec::new(),
        point_lights: Vec::new(),
        spot_lights: Vec::new(),
    };
    let mut uvs: Vec<Vec2> = Vec::new();
    let mut any_uv = false;
    // Depth first in file order (a stack, so children are pushed in reverse): "the first
    // camera" is the first one a reader of the file meets.
    let mut stack: Vec<(gltf::Node, Mat4, usize)> =
        scene.nodes().map(|n| (n, Mat4::IDENTITY, 0)).collect();
    stack.reverse();
    let mut visited = 0usize;
    let limit = document.nodes().len();
    while let Some((node, parent, depth)) = stack.pop() {
        visited += 1;
        if visited > limit * 4 + 16 || depth > limit {
            return Err(fail(
                "the node hierarchy has a cycle or shares nodes between parents".into(),
            ));
        }
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        let world = parent * local;
        if !world.is_finite() {
            return Err(fail(format!(
                "node {}: its transform is not finite",
                node.index()
            )));
        }
        if node.skin().is_some() || node.weights().is_some() {
            count(stats, "skin or morph weights (ignored)");
        }
        if let Some(mesh) = node.mesh() {
            for primitive in mesh.primitives() {
                let hide = primitive
                    .material()
                    .index()
                    .is_some_and(|i| hidden.get(i) == Some(&true));
                if hide {
                    count(stats, "primitive cut away by a constant alpha");
                    continue;
                }
                add_primitive(
                    &primitive,
                    world,
                    &buffers,
                    &mut out.geometry,
                    &mut uvs,
                    &mut any_uv,
                    stats,
                )
                .map_err(|m| {
                    fail(format!(
                        "mesh {} ({}), primitive {}: {m}",
                        mesh.index(),
                        mesh.name().unwrap_or("unnamed"),
                        primitive.index()
                    ))
                })?;
            }
        }
        if let Some(camera) = node.camera() {
            match camera.projection() {
                gltf::camera::Projection::Perspective(p) => {
                    let eye = world.transform_point3(Vec3::ZERO);
                    let forward = world.transform_vector3(Vec3::NEG_Z);
                    let up = world.transform_vector3(Vec3::Y);
                    let fov = p.yfov().to_degrees();
                    if !(eye.is_finite()
                        && forward.length_squared() > 0.0
                        && fov > 0.0
                        && fov < 180.0)
                    {
                        return Err(fail(format!(
                            "camera {}: expected a finite placement and a yfov in (0, π)",
                            camera.index()
                        )));
                    }
                    out.cameras.push(GltfCamera {
                        name: camera.name().or(node.name()).map(str::to_string),
                        desc: CameraDesc {
                            eye,
                            target: eye + forward.normalize(),
                            up,
                            fov_y_degrees: fov,
                        },
                        aspect: p.aspect_ratio().filter(|a| a.is_finite() && *a > 0.0),
                    });
                }
                gltf::camera::Projection::Orthographic(_) => {
                    count(stats, "orthographic camera (ignored)")
                }
            }
        }
        if let Some(light) = node.light() {
            let colour = Vec3::from(light.color());
            let intensity = light.intensity();
            if !(colour.is_finite() && colour.min_element() >= 0.0 && intensity >= 0.0) {
                return Err(fail(format!(
                    "light {}: expected a non-negative colour and intensity",
                    light.index()
                )));
            }
            let radiant_intensity = colour * intensity / LUMENS_PER_WATT;
            let position = world.transform_point3(Vec3::ZERO);
            match light.kind() {
                gltf::khr_lights_punctual::Kind::Point => out.point_lights.push(PointLightDesc {
                    position,
                    intensity: radiant_intensity,
                }),
                gltf::khr_lights_punctual::Kind::Spot {
                    inner_cone_angle,
                    outer_cone_angle,
                } => {
                    let axis = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
                    if axis == Vec3::ZERO
                        || !(inner_cone_angle >= 0.0)
                        || !(outer_cone_angle > 0.0
                            && outer_cone_angle <= std::f32::consts::FRAC_PI_2)
                        || inner_cone_angle > outer_cone_angle
                    {
                        return Err(fail(format!(
                            "spot light {}: expected 0 ≤ innerConeAngle ≤ outerConeAngle ≤ π/2",
                            light.index()
                        )));
                    }
                    out.spot_lights.push(SpotLightDesc {
                        position,
                        target: position + axis,
                        intensity: radiant_intensity,
                        cone_angle_degrees: outer_cone_angle.to_degrees(),
                        falloff_start_degrees: inner_cone_angle.to_degrees(),
                    })
                }
                gltf::khr_lights_punctual::Kind::Directional => {
                    count(stats, "directional light (ignored: no light at infinity)")
                }
            }
        }
        let children: Vec<gltf::Node> = node.children().collect();
        for child in children.into_iter().rev() {
            stack.push((child, world, depth + 1));
        }
    }
    let vertices = out.geometry.positions.len();
    if any_uv {
        uvs.resize(vertices, Vec2::ZERO);
        out.geometry.uvs = Some(uvs);
    }
    if out.geometry.triangles.is_empty() {
        return Err(fail(
            "no triangles in the default scene; a mesh must contribute geometry".into(),
        ));
    }
    Ok(out)
}

/// Appends one primitive, transformed by `world`.
fn add_primitive(
    primitive: &gltf::Primitive,
    world: Mat4,
    buffers: &[Vec<u8>],
    out: &mut ObjGeometry,
    uvs: &mut Vec<Vec2>,
    any_uv: &mut bool,
    stats: &mut LoadStats,
) -> std::result::Result<(), String> {
    use gltf::mesh::Mode;
    let mode = primitive.mode();
    if matches!(
        mode,
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip
    ) {
        count(stats, "points or lines primitive (skipped: no area)");
        return Ok(());
    }
    let reader = primitive.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
    let positions: Vec<Vec3> = reader
        .read_positions()
        .ok_or("no POSITION attribute")?
        .map(Vec3::from)
        .collect();
    let base = out.positions.len();
    let base_u32 = u32::try_from(base).map_err(|_| "more than 2^32 vertices")?;
    for p in &positions {
        let q = world.transform_point3(*p);
        if !(q.is_finite() && q.abs().max_element() as f64 <= MAX_COORDINATE) {
            return Err(format!(
                "vertex {p} becomes {q} in world space; expected finite coordinates of magnitude at most 1e18"
            ));
        }
        out.positions.push(q);
    }
    let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
    match (out.normals.as_mut(), reader.read_normals()) {
        (Some(all), Some(normals)) => {
            let normals: Vec<Vec3> = normals.map(Vec3::from).collect();
            if normals.len() != positions.len() {
                return Err(format!(
                    "{} normals for {} positions",
                    normals.len(),
                    positions.len()
                ));
            }
            all.extend(
                normals
                    .iter()
                    .map(|n| (normal_matrix * *n).normalize_or_zero()),
            );
        }
        _ => out.normals = None,
    }
    let set = primitive
        .material()
        .pbr_metallic_roughness()
        .base_color_texture()
        .map_or(0, |t| t.tex_coord());
    if let Some(tc) = reader.read_tex_coords(set) {
        let tc: Vec<Vec2> = tc.into_f32().map(|[u, v]| Vec2::new(u, 1.0 - v)).collect();
        if tc.len() != positions.len() {
            return Err(format!(
                "{} texture coordinates for {} positions",
                tc.len(),
                positions.len()
            ));
        }
        uvs.resize(base, Vec2::ZERO);
        uvs.extend(tc);
        *any_uv = true;
    }
    let n = positions.len() as u32;
    let indices: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..n).collect(),
    };
    if let Some(bad) = indices.iter().find(|&&i| i >= n) {
        return Err(format!("index {bad} is out of range ({n} vertices)"));
    }
    let triangles: Vec<[u32; 3]> = match mode {
        Mode::Triangles => {
            if indices.len() % 3 != 0 {
                return Err(format!(
                    "{} indices do not make whole triangles",
                    indices.len()
                ));
            }
            indices
                .chunks_exact(3)
                .map(|t| [t[0], t[1], t[2]])
                .collect()
        }
        // Every other strip triangle is wound the other way round, so alternate the order.
        Mode::TriangleStrip => indices
            .windows(3)
            .enumerate()
            .map(|(k, t)| {
                if k % 2 == 0 {
                    [t[0], t[1], t[2]]
                } else {
                    [t[1], t[0], t[2]]
                }
            })
            .collect(),
        Mode::TriangleFan => indices
            .windows(2)
            .skip(1)
            .map(|t| [indices[0], t[0], t[1]])
            .collect(),
        _ => Vec::new(),
    };
    let mirrored = Mat3::from_mat4(world).determinant() < 0.0;
    let material = primitive.material().index();
    for [a, b, c] in triangles {
        let t = if mirrored { [a, c, b] } else { [a, b, c] };
        out.triangles.push((t.map(|i| i + base_u32), material, 0));
    }
    Ok(())
}

/// The radiant material of a glTF material (mapping in the module doc), and whether it is cut
/// away everywhere (a constant alpha below the cutoff, no texture).
#[allow(clippy::too_many_arguments)]
fn material(
    m: &gltf::Material,
    resolver: &dyn Resolver,
    folder: &Path,
    path: &Path,
    buffers: &[Vec<u8>],
    textures: &mut TextureTable,
    images: &mut HashMap<usize, u32>,
    stats: &mut LoadStats,
) -> Result<(MaterialParams, bool)> {
    let name = m
        .name()
        .map(str::to_string)
        .unwrap_or_else(|| format!("material {}", m.index().unwrap_or(0)));
    let pbr = m.pbr_metallic_roughness();
    let base = Vec4::from(pbr.base_color_factor());
    let metallic = pbr.metallic_factor().clamp(0.0, 1.0);
    let roughness = pbr.roughness_factor().clamp(0.0, 1.0);
    let ke = Vec3::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0);
    let transmission = m.transmission().map_or(0.0, |t| t.transmission_factor());
    for (present, what) in [
        (
            pbr.metallic_roughness_texture().is_some(),
            "metallicRoughnessTexture",
        ),
        (m.normal_texture().is_some(), "normalTexture"),
        (m.occlusion_texture().is_some(), "occlusionTexture"),
        (m.emissive_texture().is_some(), "emissiveTexture"),
    ] {
        if present {
            count(stats, &format!("{what} (ignored)"));
        }
    }
    let base_map = match pbr.base_color_texture() {
        Some(info) => {
            let texture = info.texture();
            let clamp = texture.sampler().wrap_s() == gltf::texture::WrappingMode::ClampToEdge;
            let image = texture.source();
            let index = match images.get(&image.index()) {
                Some(&i) => i,
                None => {
                    let i = load_image(&image, resolver, folder, path, buffers, textures)?;
                    images.insert(image.index(), i);
                    i
                }
            };
            Some(TextureMap {
                clamp,
                ..TextureMap::new(index, Channel::Alpha)
            })
        }
        None => None,
    };
    let colour = base.truncate();
    let mut p = MaterialParams {
        name,
        ke,
        ..MaterialParams::default()
    };
    if transmission > 0.0 {
        p.illum = 7;
        p.ni = m.ior().unwrap_or(1.5);
        p.kd = Vec3::ZERO;
    } else if metallic == 1.0 && roughness == 0.0 {
        p.illum = 3;
        p.kd = Vec3::ZERO;
        p.ks = colour;
        p.maps.ks = base_map;
    } else if metallic == 0.0 && roughness == 1.0 {
        p.kd = colour;
        p.maps.kd = base_map;
    } else {
        let alpha = roughness * roughness;
        p.kd = colour * (1.0 - metallic) * 0.96;
        p.ks = colour * metallic + Vec3::splat(0.04 * (1.0 - metallic));
        p.ns = if alpha > 0.0 {
            (2.0 / (alpha * alpha) - 2.0).clamp(0.0, MAX_PHONG_EXPONENT)
        } else {
            MAX_PHONG_EXPONENT
        };
        p.maps.kd = base_map;
        if metallic >= 0.5 {
            p.maps.ks = base_map;
        }
    }
    let mut invisible = false;
    let cutoff = match m.alpha_mode() {
        gltf::material::AlphaMode::Opaque => None,
        gltf::material::AlphaMode::Mask => Some(m.alpha_cutoff().unwrap_or(0.5)),
        gltf::material::AlphaMode::Blend => Some(0.5),
    };
    if let Some(cutoff) = cutoff {
        match base_map {
            Some(map) => {
                p.maps.cutout = Some(Cutout {
                    map,
                    factor: base.w,
                    cutoff,
                })
            }
            None => invisible = base.w < cutoff,
        }
    }
    Ok((p, invisible))
}

/// Decodes a glTF image into the texture table (colour: base colour textures are sRGB).
fn load_image(
    image: &gltf::Image,
    resolver: &dyn Resolver,
    folder: &Path,
    path: &Path,
    buffers: &[Vec<u8>],
    textures: &mut TextureTable,
) -> Result<u32> {
    let at = Location::new(path, None);
    let what = format!("image {}", image.index());
    let fail = |m: String| Error::parse(path, None, format!("{what}: {m}"));
    match image.source() {
        gltf::image::Source::Uri { uri, .. } if !uri.starts_with("data:") => {
            let file = urlencoding::decode(uri)
                .map_err(|e| fail(format!("URI {uri}: {e}")))?
                .replace('\\', "/");
            textures.load(resolver, &folder.join(file), Encoding::Colour, &at)
        }
        gltf::image::Source::Uri { uri, .. } => {
            let bytes = decode_data_uri(uri).map_err(fail)?;
            textures
                .add_encoded(&bytes, &what, Encoding::Colour)
                .map_err(fail)
        }
        gltf::image::Source::View { view, mime_type } => {
            let buffer = buffers
                .get(view.buffer().index())
                .ok_or_else(|| fail("its buffer view names a missing buffer".into()))?;
            let bytes = buffer
                .get(view.offset()..view.offset() + view.length())
                .ok_or_else(|| fail("its buffer view lies outside its buffer".into()))?;
            let hint = format!("{what}.{}", mime_type.rsplit('/').next().unwrap_or(""));
            textures
                .add_encoded(bytes, &hint, Encoding::Colour)
                .map_err(fail)
        }
    }
}

/// The bytes a buffer URI names: a `data:…;base64,` URI, or a file relative to `folder`.
fn read_uri(
    resolver: &dyn Resolver,
    folder: &Path,
    uri: &str,
) -> std::result::Result<Vec<u8>, String> {
    if uri.starts_with("data:") {
        return decode_data_uri(uri);
    }
    let file = urlencoding::decode(uri).map_err(|e| format!("URI {uri}: {e}"))?;
    let relative: PathBuf = folder.join(file.replace('\\', "/"));
    resolver.read_bytes(&relative).map_err(|e| e.to_string())
}

/// `data:[mime];base64,…` → bytes.
fn decode_data_uri(uri: &str) -> std::result::Result<Vec<u8>, String> {
    let (head, data) = uri.split_once(',').ok_or("a data: URI without a comma")?;
    if !head.ends_with(";base64") {
        return Err("a data: URI that is not base64; expected data:…;base64,…".into());
    }
    base64::engine::general_purpose::STANDARD
        .decode(data)
        .map_err(|e| format!("bad base64 in a data: URI: {e}"))
}
