//! The C API against the Rust library, bitwise.
//!
//! `references` renders a few small scenes with the library directly and writes, into
//! `target/tmp/embedding/`: the images (raw little-endian f32, `NAME.f32`), `renders.txt` (one
//! render per line: name, scene, integrator, passes, width, height, seed, threads) and the
//! in-memory scene as flat arrays (`memory/`). `c_test_program_*` compile `tests/capi_test.c` with
//! `-Wall -Wextra -Werror -fsanitize=address` against libradiant.so and libradiant.a and run it on that folder:
//! it renders the same through the C API and compares bitwise. The Python tests
//! (`python/tests/`) read the same folder, so every layer is held to the library's own output.
//! `c_example_builds_and_runs_as_the_readme_shows` runs the README's commands for
//! `examples/embed.c`.
//!
//! The in-memory scene is built here from a `SceneDescription` directly (not through
//! `SceneArrays`), so the C and Python array paths are compared with an independent assembly.

use glam::Vec3;
use radiant::camera::CameraDesc;
use radiant::integrator::IntegratorKind;
use radiant::light::{PointLightDesc, SpotLightDesc};
use radiant::material::MaterialParams;
use radiant::render::{render, RenderSettings, Silent};
use radiant::scene::{LoadStats, RenderDefaults, Scene, SceneDescription, TriangleMesh};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// One mesh of the in-memory scene, as the C and Python layers receive it.
struct Mesh {
    positions: Vec<f32>,
    indices: Vec<u32>,
    normals: Vec<f32>,
    uvs: Option<Vec<f32>>,
    material_ids: Vec<u32>,
}

/// Appends quad p0 p1 p2 p3 (triangles 012, 023; normal (p1 − p0) × (p2 − p0)) with `material`.
fn quad(m: &mut Mesh, p: [[f32; 3]; 4], material: u32) {
    let base = (m.positions.len() / 3) as u32;
    let [a, b, c] = [p[0], p[1], p[2]].map(Vec3::from_array);
    let n = (b - a).cross(c - a).normalize();
    for (k, q) in p.iter().enumerate() {
        m.positions.extend(q);
        m.normals.extend(n.to_array());
        if let Some(uv) = m.uvs.as_mut() {
            uv.extend([(k == 1 || k == 2) as u32 as f32, (k >= 2) as u32 as f32]);
        }
    }
    m.indices.extend([0, 1, 2, 0, 2, 3].map(|i| base + i));
    m.material_ids.extend([material; 2]);
}

struct MemoryScene {
    meshes: Vec<Mesh>,
    materials: Vec<(u32, MaterialParams)>,
    point_lights: Vec<PointLightDesc>,
    spot_lights: Vec<SpotLightDesc>,
    camera: CameraDesc,
}

/// A small room: walls of three materials (mesh 0, with UVs), a ceiling light, a mirror and a
/// glossy panel (mesh 1, without UVs), a point light and a spot light. Material kinds as in the
/// C API: 0 standard, 1 mirror, 2 dielectric.
fn memory_scene() -> MemoryScene {
    let mut room = Mesh {
        positions: vec![],
        indices: vec![],
        normals: vec![],
        uvs: Some(vec![]),
        material_ids: vec![],
    };
    let (l, h) = (1.0f32, 2.0f32);
    quad(
        &mut room,
        [[-l, 0., -l], [-l, 0., l], [l, 0., l], [l, 0., -l]],
        0,
    ); // floor
    quad(
        &mut room,
        [[-l, h, -l], [l, h, -l], [l, h, l], [-l, h, l]],
        0,
    ); // ceiling
    quad(
        &mut room,
        [[-l, 0., -l], [l, 0., -l], [l, h, -l], [-l, h, -l]],
        0,
    ); // back
    quad(
        &mut room,
        [[-l, 0., -l], [-l, h, -l], [-l, h, l], [-l, 0., l]],
        1,
    ); // left, red
    quad(
        &mut room,
        [[l, 0., -l], [l, 0., l], [l, h, l], [l, h, -l]],
        2,
    ); // right, green
    let mut things = Mesh {
        positions: vec![],
        indices: vec![],
        normals: vec![],
        uvs: None,
        material_ids: vec![],
    };
    let y = h - 0.01;
    quad(
        &mut things,
        [
            [-0.3, y, -0.3],
            [0.3, y, -0.3],
            [0.3, y, 0.3],
            [-0.3, y, 0.3],
        ],
        3,
    ); // light, facing down
    quad(
        &mut things,
        [
            [-0.9, 0.1, -0.5],
            [-0.2, 0.1, -0.9],
            [-0.2, 1.0, -0.9],
            [-0.9, 1.0, -0.5],
        ],
        4,
    ); // mirror
    quad(
        &mut things,
        [
            [0.2, 0.3, 0.0],
            [0.8, 0.3, -0.4],
            [0.8, 0.8, -0.4],
            [0.2, 0.8, 0.0],
        ],
        5,
    ); // glossy
    let diffuse = |name: &str, kd: [f32; 3]| MaterialParams {
        name: name.into(),
        kd: Vec3::from_array(kd),
        ..Default::default()
    };
    MemoryScene {
        meshes: vec![room, things],
        materials: vec![
            (0, diffuse("white", [0.7, 0.7, 0.7])),
            (0, diffuse("red", [0.6, 0.1, 0.1])),
            (0, diffuse("green", [0.1, 0.6, 0.1])),
            (
                0,
                MaterialParams {
                    ke: Vec3::new(6.0, 5.5, 5.0),
                    ..diffuse("light", [0.0, 0.0, 0.0])
                },
            ),
            (
                1,
                MaterialParams {
                    ks: Vec3::splat(0.9),
                    illum: 3,
                    ..diffuse("mirror", [0.0, 0.0, 0.0])
                },
            ),
            (
                0,
                MaterialParams {
                    ks: Vec3::new(0.4, 0.4, 0.3),
                    ns: 60.0,
                    ..diffuse("glossy", [0.3, 0.3, 0.5])
                },
            ),
        ],
        point_lights: vec![PointLightDesc {
            position: Vec3::new(0.5, 1.5, 0.4),
            intensity: Vec3::new(0.4, 0.4, 0.5),
        }],
        spot_lights: vec![SpotLightDesc {
            position: Vec3::new(-0.5, 1.8, 0.6),
            target: Vec3::new(0.3, 0.0, -0.3),
            intensity: Vec3::new(3.0, 2.5, 2.0),
            cone_angle_degrees: 30.0,
            falloff_start_degrees: 20.0,
        }],
        camera: CameraDesc {
            eye: Vec3::new(0.0, 1.0, 3.4),
            target: Vec3::new(0.0, 0.9, 0.0),
            up: Vec3::Y,
            fov_y_degrees: 45.0,
        },
    }
}

/// The in-memory scene as the library takes it, merged here by hand.
fn memory_description(s: &MemoryScene) -> SceneDescription {
    let mut mesh = TriangleMesh {
        normals: Some(vec![]),
        ..Default::default()
    };
    for m in &s.meshes {
        let base = mesh.positions.len() as u32;
        mesh.positions
            .extend(m.positions.chunks(3).map(Vec3::from_slice));
        if let Some(n) = mesh.normals.as_mut() {
            n.extend(m.normals.chunks(3).map(|c| Vec3::from_slice(c).normalize()));
        }
        mesh.triangles.extend(
            m.indices
                .chunks(3)
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
        mesh.material.extend(&m.material_ids);
    }
    SceneDescription {
        name: "memory".into(),
        source: PathBuf::from("<memory>/memory"),
        camera: s.camera,
        resolution: (256, 256),
        render: RenderDefaults::default(),
        mesh,
        materials: s.materials.iter().map(|(_, p)| p.clone()).collect(),
        textures: Vec::new(),
        point_lights: s.point_lights.clone(),
        spot_lights: s.spot_lights.clone(),
        stats: LoadStats::default(),
    }
}

/// The renders compared: (name, scene, integrator, passes, width, height, seed, threads).
/// `cornell-ir-1` is what a render of `cornell-ir`'s settings cancelled after its first pass
/// must give.
const RENDERS: &[(&str, &str, IntegratorKind, u32, u32, u32, u64, usize)] = &[
    (
        "cornell-ir",
        "cornell-box",
        IntegratorKind::Ir,
        3,
        48,
        48,
        5,
        2,
    ),
    (
        "cornell-ir-1",
        "cornell-box",
        IntegratorKind::Ir,
        1,
        48,
        48,
        5,
        2,
    ),
    (
        "memory-path",
        "memory",
        IntegratorKind::Path,
        4,
        40,
        30,
        3,
        1,
    ),
    ("memory-ir", "memory", IntegratorKind::Ir, 2, 40, 30, 3, 2),
];

fn write_f32(path: &Path, values: impl IntoIterator<Item = f32>) {
    let bytes: Vec<u8> = values.into_iter().flat_map(f32::to_le_bytes).collect();
    std::fs::write(path, bytes).unwrap();
}

fn write_u32(path: &Path, values: &[u32]) {
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(path, bytes).unwrap();
}

/// Writes the reference folder once per test process; returns it.
fn reference_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("embedding");
        let memory = dir.join("memory");
        std::fs::create_dir_all(&memory).unwrap();
        let s = memory_scene();
        for (k, m) in s.meshes.iter().enumerate() {
            let file = |what: &str| memory.join(format!("mesh{k}.{what}"));
            write_f32(&file("positions.f32"), m.positions.iter().copied());
            write_u32(&file("indices.u32"), &m.indices);
            write_f32(&file("normals.f32"), m.normals.iter().copied());
            if let Some(uv) = &m.uvs {
                write_f32(&file("uvs.f32"), uv.iter().copied());
            }
            write_u32(&file("material_ids.u32"), &m.material_ids);
        }
        write_f32(
            &memory.join("materials.f32"),
            s.materials.iter().flat_map(|(kind, p)| {
                [*kind as f32]
                    .into_iter()
                    .chain(p.kd.to_array())
                    .chain(p.ks.to_array())
                    .chain([p.ns])
                    .chain(p.ke.to_array())
                    .chain([p.ni])
            }),
        );
        write_f32(
            &memory.join("point_lights.f32"),
            s.point_lights.iter().flat_map(|l| {
                l.position
                    .to_array()
                    .into_iter()
                    .chain(l.intensity.to_array())
            }),
        );
        write_f32(
            &memory.join("spot_lights.f32"),
            s.spot_lights.iter().flat_map(|l| {
                l.position
                    .to_array()
                    .into_iter()
                    .chain(l.target.to_array())
                    .chain(l.intensity.to_array())
                    .chain([l.cone_angle_degrees, l.falloff_start_degrees])
            }),
        );
        let c = s.camera;
        write_f32(
            &memory.join("camera.f32"),
            c.eye
                .to_array()
                .into_iter()
                .chain(c.target.to_array())
                .chain(c.up.to_array())
                .chain([c.fov_y_degrees]),
        );

        let cornell = Scene::embedded("cornell-box").unwrap();
        let in_memory = Scene::new(memory_description(&s)).unwrap();
        let mut manifest = String::new();
        for &(name, scene, integrator, passes, w, h, seed, threads) in RENDERS {
            let settings = RenderSettings {
                integrator,
                spp: Some(passes),
                resolution: Some((w, h)),
                seed,
                threads: Some(threads),
                ..Default::default()
            };
            let target = if scene == "memory" {
                &in_memory
            } else {
                &cornell
            };
            let out = render(target, &settings, &mut Silent).unwrap();
            assert_eq!(out.stats.passes, passes as u64);
            let image = out.film.mean();
            write_f32(
                &dir.join(format!("{name}.f32")),
                image.pixels().iter().flat_map(|p| p.to_array()),
            );
            manifest += &format!(
                "{name} {scene} {} {passes} {w} {h} {seed} {threads}\n",
                integrator.name()
            );
        }
        std::fs::write(dir.join("renders.txt"), manifest).unwrap();
        dir
    })
}

/// target/release (or debug): where cargo put libradiant.so.
fn library_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().and_then(Path::parent).unwrap().to_path_buf()
}

fn workspace() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap()
}

fn run(command: &mut Command) -> String {
    let out = command
        .output()
        .unwrap_or_else(|e| panic!("{command:?}: {e}"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success(),
        "{command:?} failed ({}):\n{text}",
        out.status
    );
    text
}

#[test]
fn references() {
    let dir = reference_dir();
    assert!(dir.join("renders.txt").is_file());
}

/// Compiles `tests/capi_test.c` under AddressSanitizer, linked against libradiant.so or
/// libradiant.a, and runs it on the reference folder.
fn c_test_program(linked: &str) {
    let dir = reference_dir();
    let lib = library_dir();
    let library = lib.join(format!("libradiant.{linked}"));
    assert!(
        library.is_file(),
        "no {}: build it first with cargo build --release -p radiant-capi",
        library.display()
    );
    let exe = dir.join(format!("capi_test_{linked}"));
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/capi_test.c");
    let mut cc = Command::new("cc");
    cc.args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic"])
        .args([
            "-fsanitize=address",
            "-fno-omit-frame-pointer",
            "-g",
            "-pthread",
        ])
        .arg("-I")
        .arg(workspace().join("capi/include"))
        .arg(&source)
        .arg("-o")
        .arg(&exe);
    if linked == "so" {
        cc.arg("-L")
            .arg(&lib)
            .arg(format!("-Wl,-rpath,{}", lib.display()))
            .arg("-lradiant");
    } else {
        // As radiant.h says: the archive, then Embree and the system libraries.
        cc.arg(&library);
        let embree_dir = env!("RADIANT_EMBREE_LIB_DIR");
        if !embree_dir.is_empty() {
            cc.arg(format!("-L{embree_dir}"))
                .arg(format!("-Wl,-rpath,{embree_dir}"));
        }
        let embree = env!("RADIANT_EMBREE_LIBRARY");
        assert!(
            !embree.is_empty(),
            "radiant's build script named no Embree library"
        );
        cc.arg(format!("-l{embree}"))
            .args(["-lm", "-lpthread", "-ldl"]);
    }
    run(&mut cc);
    let text = run(Command::new(&exe)
        .arg(dir)
        .env("ASAN_OPTIONS", "detect_leaks=1:abort_on_error=0"));
    println!("{text}");
    assert!(text.contains("all C API checks passed"), "{text}");
}

#[test]
fn c_test_program_with_the_shared_library() {
    c_test_program("so");
}

#[test]
fn c_test_program_with_the_static_library() {
    c_test_program("a");
}

/// The fenced block of `language` after `heading` in README.md.
fn readme_block(heading: &str, language: &str) -> String {
    let readme = std::fs::read_to_string(workspace().join("README.md")).unwrap();
    let section = readme
        .split_once(heading)
        .unwrap_or_else(|| panic!("README has no {heading}"))
        .1;
    let start = section.find(&format!("```{language}\n")).unwrap() + language.len() + 4;
    let len = section[start..].find("```").unwrap();
    section[start..start + len].to_string()
}

#[test]
fn c_example_builds_and_runs_as_the_readme_shows() {
    // Line by line, indentation aside: the README shows main's body without its indent.
    let trimmed = |s: &str| s.lines().map(str::trim).collect::<Vec<_>>().join("\n");
    let example = trimmed(&std::fs::read_to_string(workspace().join("examples/embed.c")).unwrap());
    let snippet = trimmed(&readme_block("## C API", "c"));
    assert!(
        example.contains(&snippet),
        "the README's C example is not a part of examples/embed.c:\n{snippet}"
    );
    // The README's commands, from the workspace root; the `cargo build` line has been done by
    // whatever built this test (make test-c builds the library first).
    let commands = readme_block("## C API", "sh");
    let mut ran = 0;
    for line in commands.lines().filter(|l| !l.starts_with("cargo ")) {
        let text = run(Command::new("sh")
            .arg("-c")
            .arg(line)
            .current_dir(workspace()));
        println!("$ {line}\n{text}");
        ran += 1;
        if line.starts_with("target/embed-c") {
            assert!(text.contains("8 passes, mean"), "{text}");
        }
    }
    assert_eq!(ran, 2, "expected a cc line and a run line in:\n{commands}");
    let pfm = std::fs::read(workspace().join("target/embed-c.pfm")).unwrap();
    let header = b"PF\n64 64\n-1.0\n";
    assert!(pfm.starts_with(header) && pfm.len() == header.len() + 64 * 64 * 12);
}
