//! Scenes as people have them: textured OBJ/MTL (scenes/textured) and glTF 2.0 — the Cornell box
//! exported to glTF (scenes/cornell-box-gltf) renders the OBJ's image, and every glTF feature
//! radiant maps has a small file of its own, written here.
//!
//! The committed assets are reproduced by the helpers below: `RADIANT_WRITE_ASSETS=1 cargo test
//! --release committed_` rewrites them; without it the tests check that the committed files are
//! what the helpers write.

use crate::util::{oiiotool, radiant, scratch, text};
use base64::Engine;
use glam::{Mat3, Quat, Vec2, Vec3};
use radiant::film::read_exr;
use radiant::integrator::IntegratorKind;
use radiant::material::Bsdf;
use radiant::render::RenderSettings;
use radiant::scene::load::{load_embedded, load_gltf_file, load_scene_file, LUMENS_PER_WATT};
use radiant::scene::Scene;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn write_assets() -> bool {
    std::env::var_os("RADIANT_WRITE_ASSETS").is_some()
}

// ---- textured OBJ -------------------------------------------------------------------------------

/// The floor's checker: 64² texels, 8 squares a side, near-white and blue (sRGB).
fn checker_png() -> image::RgbImage {
    image::RgbImage::from_fn(64, 64, |x, y| {
        if (x / 8 + y / 8) % 2 == 0 {
            image::Rgb([230, 230, 230])
        } else {
            image::Rgb([40, 60, 200])
        }
    })
}

/// The fence: orange, with round holes (alpha 0) of radius 10 texels on a 32-texel grid.
fn fence_png() -> image::RgbaImage {
    image::RgbaImage::from_fn(64, 64, |x, y| {
        let (dx, dy) = ((x % 32) as f32 - 15.5, (y % 32) as f32 - 15.5);
        let hole = dx * dx + dy * dy < 100.0;
        image::Rgba([230, 120, 30, if hole { 0 } else { 255 }])
    })
}

#[test]
fn committed_texture_files_are_the_generated_ones() {
    let dir = repo("scenes/textured");
    if write_assets() {
        checker_png().save(dir.join("checker.png")).unwrap();
        fence_png().save(dir.join("fence.png")).unwrap();
    }
    let checker = image::open(dir.join("checker.png")).unwrap().into_rgb8();
    assert!(
        checker == checker_png(),
        "scenes/textured/checker.png differs"
    );
    let fence = image::open(dir.join("fence.png")).unwrap().into_rgba8();
    assert!(fence == fence_png(), "scenes/textured/fence.png differs");
}

#[test]
fn textured_obj_reads_its_textures_at_the_hit_uv_and_cuts_the_fence() {
    let desc = load_scene_file(&repo("scenes/textured")).unwrap();
    // fence.png is decoded twice: as colour (map_Kd, sRGB) and as data (map_d, linear).
    assert_eq!(desc.textures.len(), 3);
    let scene = Scene::new(desc).unwrap();
    let floor_y = 0.0;
    // A ray straight down onto the floor at x, z: the albedo is Kd (0.9) × the checker texel.
    let albedo_at = |x: f32, z: f32| {
        let ray = radiant::geometry::Ray::new(Vec3::new(x, 1.0, z), Vec3::NEG_Y);
        let hit = scene.intersect(&ray).expect("the floor is below");
        assert!((hit.p.y - floor_y).abs() < 1e-5, "{hit:?}");
        match scene.bsdf_at(&hit) {
            Bsdf::Diffuse(d) => d.albedo,
            other => panic!("floor BSDF {other:?}"),
        }
    };
    // The floor spans 3 texture repeats over 3 units: u = x + 1.5, v = z + 1.5. Texel (i, j) of
    // 64 has its centre at u = (i + ½)/64; square (0, 0) (row 0 at the top, v near 1) is light.
    let light = 0.9 * radiant::texture::srgb_to_linear(230.0 / 255.0);
    let blue = 0.9 * radiant::texture::srgb_to_linear(200.0 / 255.0);
    let a = albedo_at(-1.5 + 4.0 / 64.0, -1.5 + 1.0 - 4.0 / 64.0);
    assert!((a - Vec3::splat(light)).abs().max_element() < 1e-4, "{a}");
    let b = albedo_at(-1.5 + 12.0 / 64.0, -1.5 + 1.0 - 4.0 / 64.0);
    assert!((b.z - blue).abs() < 1e-4 && b.x < 0.1, "{b}");

    // The fence at z = 0.2 spans u ∈ [0, 1] over x ∈ [−0.7, 0.7], v over y ∈ [0.05, 1.45]:
    // a hole is centred at texel (15.5, 15.5), i.e. u = 16/64, v = 1 − 16/64.
    let at_uv = |u: f32, v: f32| Vec3::new(-0.7 + 1.4 * u, 0.05 + 1.4 * v, -1.0);
    let through_hole = radiant::geometry::Ray::new(at_uv(0.25, 0.75), Vec3::Z);
    let h = scene.intersect(&through_hole).unwrap();
    assert!(
        (h.p.z - 1.5).abs() < 1e-4,
        "a hole shows the back wall: {h:?}"
    );
    let on_fence = radiant::geometry::Ray::new(at_uv(0.5, 0.5), Vec3::Z);
    let h = scene.intersect(&on_fence).unwrap();
    assert!(
        (h.p.z - 0.2).abs() < 1e-4,
        "the fence between holes is solid: {h:?}"
    );
    // Shadow rays see the same holes.
    let segment = |from: Vec3| radiant::geometry::Ray {
        t_max: 1.0,
        ..radiant::geometry::Ray::new(from, Vec3::new(0.0, 0.0, 1.5))
    };
    let hole = at_uv(0.25, 0.75);
    assert!(
        !scene.occluded(&segment(hole)),
        "no occluder through the hole"
    );
    assert!(
        scene.occluded(&segment(at_uv(0.5, 0.5))),
        "the solid fence occludes"
    );
    let mut occluded = [false; 2];
    scene.occluded_batch(&[segment(hole), segment(at_uv(0.5, 0.5))], &mut occluded);
    assert_eq!(occluded, [false, true]);
    // And so do the gather's segment packets (the cutout test runs outside Embree).
    let mut packets = radiant::embree::SegmentPackets::default();
    for from in [hole, at_uv(0.5, 0.5)] {
        packets.push(from, from + Vec3::new(0.0, 0.0, 1.5));
    }
    scene.occlude_segments(&mut packets);
    assert_eq!([packets.occluded(0), packets.occluded(1)], [false, true]);
}

#[test]
fn textured_obj_ir_agrees_with_the_path_tracer() {
    // Textures reach camera vertices, VPLs and residual rays alike: if any of them read the
    // untextured Kd, the means would part.
    let scene = Scene::load(&repo("scenes/textured")).unwrap();
    let base = RenderSettings {
        resolution: Some((32, 32)),
        seed: 3,
        ..Default::default()
    };
    crate::util::assert_ir_agrees_with_path(
        "textured",
        &scene,
        &RenderSettings {
            spp: Some(96),
            integrator: IntegratorKind::Ir,
            ..base.clone()
        },
        &RenderSettings {
            spp: Some(768),
            integrator: IntegratorKind::Path,
            ..base
        },
    );
}

#[test]
fn a_missing_texture_names_the_mtl_line() {
    let dir = scratch("formats-missing-texture");
    std::fs::write(
        dir.join("scene.toml"),
        "[camera]\neye = [0, 0, -5]\ntarget = [0, 0, 0]\nfov_y = 40\n[[mesh]]\nfile = \"m.obj\"\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("m.obj"),
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nusemtl lamp\nf 1 2 3\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("m.mtl"),
        "newmtl lamp\nKe 1 1 1\nmap_Kd -bm 1 no such.png\n",
    )
    .unwrap();
    let e = load_scene_file(&dir).unwrap_err().to_string();
    assert!(
        e.contains("m.mtl:3: texture") && e.contains("no such.png: cannot read"),
        "{e}"
    );
}

// ---- glTF ---------------------------------------------------------------------------------------

/// A glTF document with one buffer (a base64 data URI) assembled from `chunks`; returns the
/// buffer's JSON and each chunk's buffer view index.
struct BufferBuilder {
    bytes: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl BufferBuilder {
    fn new() -> Self {
        BufferBuilder {
            bytes: Vec::new(),
            views: Vec::new(),
            accessors: Vec::new(),
        }
    }

    /// Adds f32 vectors (`kind` VEC2/VEC3) or u32 scalars; returns the accessor index.
    fn add(
        &mut self,
        data: &[u8],
        count: usize,
        kind: &str,
        component: u32,
        minmax: Option<(Vec3, Vec3)>,
    ) -> usize {
        while self.bytes.len() % 4 != 0 {
            self.bytes.push(0);
        }
        self.views
            .push(json!({"buffer": 0, "byteOffset": self.bytes.len(), "byteLength": data.len()}));
        self.bytes.extend_from_slice(data);
        let mut a = json!({"bufferView": self.views.len() - 1, "componentType": component, "count": count, "type": kind});
        if let Some((lo, hi)) = minmax {
            a["min"] = json!(lo.to_array());
            a["max"] = json!(hi.to_array());
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn vec3(&mut self, v: &[Vec3]) -> usize {
        let lo = v.iter().fold(Vec3::splat(f32::INFINITY), |a, b| a.min(*b));
        let hi = v
            .iter()
            .fold(Vec3::splat(f32::NEG_INFINITY), |a, b| a.max(*b));
        let bytes: Vec<u8> = v
            .iter()
            .flat_map(|p| p.to_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        self.add(&bytes, v.len(), "VEC3", 5126, Some((lo, hi)))
    }

    fn vec2(&mut self, v: &[Vec2]) -> usize {
        let bytes: Vec<u8> = v
            .iter()
            .flat_map(|p| p.to_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        self.add(&bytes, v.len(), "VEC2", 5126, None)
    }

    fn indices(&mut self, i: &[u32]) -> usize {
        let bytes: Vec<u8> = i.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.add(&bytes, i.len(), "SCALAR", 5125, None)
    }

    /// Puts the buffer into `doc` as a data URI.
    fn finish(self, doc: &mut Value) {
        let data = base64::engine::general_purpose::STANDARD.encode(&self.bytes);
        doc["buffers"] = json!([{"byteLength": self.bytes.len(), "uri": format!("data:application/octet-stream;base64,{data}")}]);
        doc["bufferViews"] = Value::Array(self.views);
        doc["accessors"] = Value::Array(self.accessors);
    }
}

/// The rotation of a glTF camera node (looking down its −z, up its +y) that looks along
/// `forward` with `up`: columns right = forward × up, up' = right × forward, −forward.
fn look_rotation(forward: Vec3, up: Vec3) -> Quat {
    let f = forward.normalize();
    let right = f.cross(up).normalize();
    let up = right.cross(f);
    Quat::from_mat3(&Mat3::from_cols(right, up, -f))
}

/// The embedded Cornell box as glTF: one primitive per material (triangles in their OBJ order
/// within it), diffuse materials (metallic 0, roughness 1), the light's Ke as emissiveFactor ×
/// KHR_materials_emissive_strength, and the scene.toml's camera.
fn cornell_gltf() -> String {
    let s = load_embedded("cornell-box").unwrap();
    let mut b = BufferBuilder::new();
    let positions = b.vec3(&s.mesh.positions);
    let mut primitives = Vec::new();
    for m in 0..s.materials.len() as u32 {
        let tris: Vec<u32> = s
            .mesh
            .triangles
            .iter()
            .zip(&s.mesh.material)
            .filter(|(_, &k)| k == m)
            .flat_map(|(t, _)| *t)
            .collect();
        if !tris.is_empty() {
            let i = b.indices(&tris);
            primitives
                .push(json!({"attributes": {"POSITION": positions}, "indices": i, "material": m}));
        }
    }
    let materials: Vec<Value> = s
        .materials
        .iter()
        .map(|p| {
            let mut m = json!({
                "name": p.name,
                "pbrMetallicRoughness": {
                    "baseColorFactor": [p.kd.x, p.kd.y, p.kd.z, 1.0],
                    "metallicFactor": 0.0,
                    "roughnessFactor": 1.0
                }
            });
            let strength = p.ke.max_element();
            if strength > 0.0 {
                m["emissiveFactor"] = json!((p.ke / strength).to_array());
                m["extensions"] =
                    json!({"KHR_materials_emissive_strength": {"emissiveStrength": strength}});
            }
            m
        })
        .collect();
    let c = &s.camera;
    let rotation = look_rotation(c.target - c.eye, c.up);
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "radiant tests/formats.rs (cornell_gltf)"},
        "extensionsUsed": ["KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [{"name": "cornell-box", "nodes": [0, 1]}],
        "nodes": [
            {"name": "box", "mesh": 0},
            {"name": "camera", "camera": 0, "translation": c.eye.to_array(), "rotation": rotation.to_array()}
        ],
        "cameras": [{"name": "front", "type": "perspective", "perspective": {
            "yfov": c.fov_y_degrees.to_radians(), "aspectRatio": 1.0, "znear": 1.0}}],
        "meshes": [{"name": "cornell-box", "primitives": primitives}],
        "materials": materials,
    });
    b.finish(&mut doc);
    serde_json::to_string_pretty(&doc).unwrap() + "\n"
}

#[test]
fn committed_gltf_cornell_box_is_the_export_of_the_obj_one() {
    let path = repo("scenes/cornell-box-gltf/cornell-box.gltf");
    let text = cornell_gltf();
    if write_assets() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &text).unwrap();
    }
    let committed = std::fs::read_to_string(&path).unwrap();
    assert!(
        committed == text,
        "{} is not what cornell_gltf() writes",
        path.display()
    );
}

#[test]
fn gltf_cornell_box_renders_the_obj_image_within_noise() {
    let dir = scratch("formats-gltf-cornell");
    let gltf = repo("scenes/cornell-box-gltf/cornell-box.gltf");
    let render = |scene: &str, seed: &str, out: &str| {
        let out = dir.join(out);
        let o = radiant()
            .args([
                "render",
                scene,
                "--resolution",
                "64x64",
                "--spp",
                "16",
                "--seed",
                seed,
            ])
            .args(["--progress", "none", "-o"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        let image = read_exr(&out).unwrap();
        (out, image)
    };
    let (obj_file, obj) = render("cornell-box", "1", "obj.exr");
    let (gltf_file, from_gltf) = render(gltf.to_str().unwrap(), "1", "gltf.exr");
    let (_, other_seed) = render("cornell-box", "2", "obj-seed2.exr");
    let rms = |a: &radiant::film::Image, b: &radiant::film::Image| {
        let n = a.pixels().len() as f64;
        (a.pixels()
            .iter()
            .zip(b.pixels())
            .map(|(x, y)| (*x - *y).as_dvec3().length_squared())
            .sum::<f64>()
            / n)
            .sqrt()
    };
    let noise = rms(&obj, &other_seed);
    let difference = rms(&obj, &from_gltf);
    eprintln!("glTF vs OBJ rms {difference:.3e}; seed-to-seed noise rms {noise:.3e}");
    assert!(noise > 0.0);
    assert!(
        difference < 0.05 * noise,
        "glTF {difference} vs noise {noise}"
    );
    // oiiotool agrees: no pixel differs by more than a fifth of the seed-to-seed rms.
    let d = oiiotool(&[
        "--fail",
        &format!("{}", 0.2 * noise),
        "--failpercent",
        "0",
        "--diff",
        obj_file.to_str().unwrap(),
        gltf_file.to_str().unwrap(),
    ]);
    assert!(d.status.success(), "oiiotool --diff: {}", text(&d));
}

/// A one-quad glTF document (two triangles in the z = 0 plane, x, y ∈ [−1, 1], facing +z, with
/// normals and uvs) under `nodes`; `extra` is merged into the top level.
fn quad_doc(material: Value, nodes: Value, extra: Value) -> Value {
    let mut b = BufferBuilder::new();
    let p = [
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ];
    let pos = b.vec3(&p);
    let nor = b.vec3(&[Vec3::Z; 4]);
    let uv = b.vec2(&[
        Vec2::new(0.0, 1.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(0.0, 0.0),
    ]);
    let idx = b.indices(&[0, 1, 2, 0, 2, 3]);
    let mut doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": {"POSITION": pos, "NORMAL": nor, "TEXCOORD_0": uv}, "indices": idx, "material": 0}]}],
        "materials": [material],
        "cameras": [
            {"name": "near", "type": "perspective", "perspective": {"yfov": 0.8, "aspectRatio": 2.0, "znear": 0.1}},
            {"name": "far", "type": "perspective", "perspective": {"yfov": 0.4, "znear": 0.1}}
        ]
    });
    b.finish(&mut doc);
    if let (Some(d), Value::Object(e)) = (doc.as_object_mut(), extra) {
        d.extend(e);
    }
    doc
}

fn lamp() -> Value {
    json!({"name": "lamp", "emissiveFactor": [1.0, 0.5, 0.25],
           "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 8.0}}})
}

/// Root node 0 holds the mesh under a parent transform; node 1 a camera looking at it (−z).
fn standard_nodes() -> Value {
    json!([
        {"name": "parent", "translation": [0.0, 0.0, 0.0], "scale": [2.0, 2.0, 2.0], "children": [1, 2, 3]},
        {"name": "quad", "mesh": 0, "translation": [0.0, 0.0, 1.0]},
        {"name": "near-node", "camera": 0, "translation": [0.0, 0.0, 5.0]},
        {"name": "far-node", "camera": 1, "translation": [0.0, 0.0, 9.0]}
    ])
}

/// The quad under a root node, a camera at z = 5 and light 0 of [`one_light`] at z = 4.
fn lit_nodes() -> Value {
    json!([
        {"children": [1, 2, 3]},
        {"mesh": 0},
        {"camera": 0, "translation": [0.0, 0.0, 5.0]},
        {"translation": [0.0, 0.0, 4.0], "extensions": {"KHR_lights_punctual": {"light": 0}}}
    ])
}

/// One point light of 683 cd (1 W/sr).
fn one_light() -> Value {
    json!({"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": 683.0}]}})
}

fn write_gltf(dir: &Path, name: &str, doc: &Value) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, serde_json::to_string(doc).unwrap()).unwrap();
    path
}

#[test]
fn gltf_hierarchy_transforms_normals_uvs_and_cameras() {
    let dir = scratch("formats-gltf-hierarchy");
    let path = write_gltf(
        &dir,
        "quad.gltf",
        &quad_doc(lamp(), standard_nodes(), json!({})),
    );
    let s = load_gltf_file(&path, None).unwrap();
    // parent scale 2 ∘ child translation (0, 0, 1): x, y ∈ [−2, 2] at z = 2.
    let xs: Vec<f32> = s.mesh.positions.iter().map(|p| p.x).collect();
    assert_eq!(xs, [-2.0, 2.0, 2.0, -2.0]);
    assert!(s.mesh.positions.iter().all(|p| p.z == 2.0));
    assert_eq!(s.mesh.normals.as_deref(), Some(&[Vec3::Z; 4][..]));
    // glTF v points down the image; radiant's up: (0, 1) → (0, 0).
    assert_eq!(s.mesh.uvs.as_ref().unwrap()[0], Vec2::new(0.0, 0.0));
    assert_eq!(s.mesh.uvs.as_ref().unwrap()[2], Vec2::new(1.0, 1.0));
    // The first camera: at 2 × (0, 0, 5), looking down −z, aspect 2 → 512 × 256.
    assert_eq!(s.camera.eye, Vec3::new(0.0, 0.0, 10.0));
    assert!((s.camera.target - Vec3::new(0.0, 0.0, 9.0)).length() < 1e-6);
    assert!((s.camera.fov_y_degrees - 0.8f32.to_degrees()).abs() < 1e-4);
    assert_eq!(s.resolution, (512, 256));
    // A camera by name; without an aspect ratio the film is square.
    let far = load_gltf_file(&path, Some("far")).unwrap();
    assert_eq!(far.camera.eye, Vec3::new(0.0, 0.0, 18.0));
    assert_eq!(far.resolution, (256, 256));
    let e = load_gltf_file(&path, Some("fra")).unwrap_err().to_string();
    assert!(
        e.contains("no camera named \"fra\"; did you mean \"far\"?"),
        "{e}"
    );
    // The emitter: Ke = factor × strength, facing +z (counter-clockwise front).
    assert_eq!(s.materials[0].ke, Vec3::new(8.0, 4.0, 2.0));
    let scene = Scene::new(s).unwrap();
    assert_eq!(scene.lights().lights().len(), 2);
}

#[test]
fn gltf_binary_glb_loads_like_its_json() {
    let dir = scratch("formats-glb");
    let doc = quad_doc(lamp(), standard_nodes(), json!({}));
    // Move the buffer into the GLB's binary chunk.
    let uri = doc["buffers"][0]["uri"].as_str().unwrap().to_string();
    let bin = base64::engine::general_purpose::STANDARD
        .decode(uri.split_once(',').unwrap().1)
        .unwrap();
    let mut glb_doc = doc.clone();
    glb_doc["buffers"] = json!([{"byteLength": bin.len()}]);
    let json_text = serde_json::to_string(&glb_doc).unwrap();
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            length: 0,
        },
        json: std::borrow::Cow::Owned(json_text.into_bytes()),
        bin: Some(std::borrow::Cow::Owned(bin)),
    };
    let glb_path = dir.join("quad.glb");
    std::fs::write(&glb_path, glb.to_vec().unwrap()).unwrap();
    let from_glb = load_gltf_file(&glb_path, None).unwrap();
    let from_json = load_gltf_file(&write_gltf(&dir, "quad.gltf", &doc), None).unwrap();
    assert_eq!(from_glb.mesh, from_json.mesh);
    assert_eq!(from_glb.materials, from_json.materials);
}

#[test]
fn gltf_materials_map_to_radiant_bsdfs() {
    let dir = scratch("formats-gltf-materials");
    let bsdf_of = |material: Value, extensions: &[&str]| {
        let mut used = vec!["KHR_lights_punctual"];
        used.extend(extensions);
        let doc = quad_doc(
            material,
            lit_nodes(),
            json!({"extensionsUsed": used, "extensions": one_light()}),
        );
        let path = write_gltf(&dir, "m.gltf", &doc);
        Scene::new(load_gltf_file(&path, None).unwrap())
            .unwrap()
            .material(0)
            .bsdf
    };
    let pbr = |base: [f32; 4], m: f32, r: f32| json!({"pbrMetallicRoughness": {"baseColorFactor": base, "metallicFactor": m, "roughnessFactor": r}});
    match bsdf_of(pbr([0.5, 0.25, 0.125, 1.0], 0.0, 1.0), &[]) {
        Bsdf::Diffuse(d) => assert_eq!(d.albedo, Vec3::new(0.5, 0.25, 0.125)),
        other => panic!("matte: {other:?}"),
    }
    match bsdf_of(pbr([0.9, 0.8, 0.7, 1.0], 1.0, 0.0), &[]) {
        Bsdf::Mirror(m) => assert_eq!(m.tint, Vec3::new(0.9, 0.8, 0.7)),
        other => panic!("polished metal: {other:?}"),
    }
    match bsdf_of(pbr([1.0, 1.0, 1.0, 1.0], 0.0, 0.5), &[]) {
        Bsdf::Glossy(g) => {
            // α = 0.25, Ns = 2/α² − 2 = 30; Kd = 0.96 base, Ks = 0.04.
            assert!((g.exponent - 30.0).abs() < 1e-4, "{g:?}");
            assert!(
                (g.kd - Vec3::splat(0.96)).abs().max_element() < 1e-6,
                "{g:?}"
            );
            assert!(
                (g.ks - Vec3::splat(0.04)).abs().max_element() < 1e-6,
                "{g:?}"
            );
        }
        other => panic!("plastic: {other:?}"),
    }
    let glass = json!({"pbrMetallicRoughness": {"roughnessFactor": 0.0},
        "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0}, "KHR_materials_ior": {"ior": 1.33}}});
    match bsdf_of(glass, &["KHR_materials_transmission", "KHR_materials_ior"]) {
        Bsdf::Dielectric(d) => assert_eq!(d.eta, 1.33),
        other => panic!("glass: {other:?}"),
    }
}

#[test]
fn gltf_punctual_lights_convert_candela_to_watts_per_steradian() {
    let dir = scratch("formats-gltf-lights");
    let lights = json!({"KHR_lights_punctual": {"lights": [
        {"type": "point", "color": [1.0, 0.5, 0.0], "intensity": 683.0},
        {"type": "spot", "intensity": 1366.0, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}},
        {"type": "directional", "intensity": 3.0}
    ]}});
    let nodes = json!([
        {"children": [1, 2, 3, 4, 5]},
        {"mesh": 0},
        {"camera": 0, "translation": [0.0, 0.0, 5.0]},
        {"translation": [1.0, 2.0, 3.0], "extensions": {"KHR_lights_punctual": {"light": 0}}},
        {"translation": [0.0, 4.0, 0.0], "rotation": [-0.70710677, 0.0, 0.0, 0.70710677],
         "extensions": {"KHR_lights_punctual": {"light": 1}}},
        {"extensions": {"KHR_lights_punctual": {"light": 2}}}
    ]);
    let grey = json!({"pbrMetallicRoughness": {"metallicFactor": 0.0}});
    let doc = quad_doc(
        grey,
        nodes,
        json!({"extensionsUsed": ["KHR_lights_punctual"], "extensions": lights}),
    );
    let s = load_gltf_file(&write_gltf(&dir, "lights.gltf", &doc), None).unwrap();
    assert_eq!(LUMENS_PER_WATT, 683.0);
    assert_eq!(s.point_lights.len(), 1);
    assert_eq!(s.point_lights[0].position, Vec3::new(1.0, 2.0, 3.0));
    assert_eq!(s.point_lights[0].intensity, Vec3::new(1.0, 0.5, 0.0));
    let spot = &s.spot_lights[0];
    assert_eq!(spot.intensity, Vec3::splat(2.0));
    // Rotated −90° about x, the node's −z points down −y.
    assert!(
        (spot.target - spot.position - Vec3::NEG_Y).length() < 1e-6,
        "{spot:?}"
    );
    assert!((spot.cone_angle_degrees - 0.5f32.to_degrees()).abs() < 1e-4);
    assert!((spot.falloff_start_degrees - 0.2f32.to_degrees()).abs() < 1e-4);
    let ignored: Vec<&String> = s.stats.ignored_statements.keys().collect();
    assert!(
        ignored.iter().any(|k| k.contains("directional")),
        "{ignored:?}"
    );
    // And it renders: the lights are real.
    let scene = Scene::new(s).unwrap();
    assert_eq!(scene.lights().lights().len(), 2);
}

#[test]
fn gltf_alpha_mask_cuts_with_the_base_colour_texture() {
    let dir = scratch("formats-gltf-mask");
    // A 2×1 texture: left texel opaque, right texel transparent.
    let mut png = std::io::Cursor::new(Vec::new());
    image::RgbaImage::from_fn(2, 1, |x, _| {
        image::Rgba([255, 255, 255, if x == 0 { 255 } else { 0 }])
    })
    .write_to(&mut png, image::ImageFormat::Png)
    .unwrap();
    std::fs::write(dir.join("mask.png"), png.into_inner()).unwrap();
    let material = json!({"alphaMode": "MASK", "alphaCutoff": 0.5,
        "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}});
    let extra = json!({"textures": [{"source": 0, "sampler": 0}], "images": [{"uri": "mask.png"}],
        "samplers": [{"wrapS": 33071, "wrapT": 33071}],
        "extensionsUsed": ["KHR_lights_punctual"], "extensions": one_light()});
    let s = load_gltf_file(
        &write_gltf(&dir, "mask.gltf", &quad_doc(material, lit_nodes(), extra)),
        None,
    )
    .unwrap();
    let scene = Scene::new(s).unwrap();
    let down = |x: f32| {
        scene.intersect(&radiant::geometry::Ray::new(
            Vec3::new(x, 0.0, 3.0),
            Vec3::NEG_Z,
        ))
    };
    assert!(down(-0.5).is_some(), "the opaque half is hit");
    assert!(down(0.5).is_none(), "the transparent half is cut away");
}

#[test]
fn gltf_errors_name_the_file_and_the_problem() {
    let dir = scratch("formats-gltf-errors");
    let cases = [
        (
            "bad.gltf",
            "{\"asset\": ",
            "bad.gltf:1: not valid glTF JSON",
        ),
        (
            "draco.gltf",
            r#"{"asset": {"version": "2.0"}, "extensionsUsed": ["KHR_draco_mesh_compression"], "extensionsRequired": ["KHR_draco_mesh_compression"]}"#,
            "KHR_draco_mesh_compression",
        ),
        (
            "nobuffer.gltf",
            r#"{"asset": {"version": "2.0"}, "buffers": [{"byteLength": 4, "uri": "missing.bin"}]}"#,
            "buffer 0: ",
        ),
        (
            "empty.gltf",
            r#"{"asset": {"version": "2.0"}, "scenes": [{"nodes": []}]}"#,
            "no triangles",
        ),
    ];
    for (name, text, needle) in cases {
        std::fs::write(dir.join(name), text).unwrap();
        let e = load_gltf_file(&dir.join(name), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains(name) && e.contains(needle), "{name}: {e}");
    }
    // Through the command line: one error line, exit status 1.
    let o = radiant()
        .args([
            "render",
            dir.join("draco.gltf").to_str().unwrap(),
            "--progress",
            "none",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("radiant: error:") && !text(&o).contains("panicked"));
}

#[test]
fn a_scene_toml_names_a_gltf_as_a_mesh_with_its_lights() {
    let dir = scratch("formats-gltf-in-toml");
    let nodes = json!([{"children": [1]}, {"mesh": 0}]);
    write_gltf(&dir, "quad.gltf", &quad_doc(lamp(), nodes, json!({})));
    std::fs::write(
        dir.join("scene.toml"),
        "[camera]\neye = [0, 0, 6]\ntarget = [0, 0, 0]\nfov_y = 40\n[[mesh]]\nfile = \"quad.gltf\"\nscale = 0.5\n",
    )
    .unwrap();
    let s = load_scene_file(&dir).unwrap();
    assert_eq!(s.mesh.positions[2], Vec3::new(0.5, 0.5, 0.0));
    assert_eq!(s.camera.eye, Vec3::new(0.0, 0.0, 6.0));
    let scene = Scene::new(s).unwrap();
    let out = dir.join("toml.exr");
    let o = radiant()
        .args([
            "render",
            dir.to_str().unwrap(),
            "--resolution",
            "16x16",
            "--spp",
            "2",
            "--progress",
            "none",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert!(scene.lights().lights().len() == 2);
}
