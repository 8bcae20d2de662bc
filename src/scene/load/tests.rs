//! Tests of the whole loading path: the Cornell box, the malformed-input corpus, transforms,
//! and mutated text that must never panic.
use super::*;

fn cornell() -> LoadedScene {
    load_embedded("cornell-box").expect("embedded Cornell box loads")
}

fn triangle_normal(m: &TriangleMesh, t: usize) -> Vec3 {
    let [a, b, c] = m.triangles[t].map(|i| m.positions[i as usize]);
    (b - a).cross(c - a).normalize()
}

fn triangle_vertices(m: &TriangleMesh, t: usize) -> [Vec3; 3] {
    m.triangles[t].map(|i| m.positions[i as usize])
}

/// A scene served from memory, loaded through the same path as files.
fn load_from_memory(files: &[(&str, &str)]) -> Result<LoadedScene> {
    let resolver = MapResolver {
        root: PathBuf::from("mem"),
        files: files
            .iter()
            .map(|(p, t)| (PathBuf::from(p), t.to_string()))
            .collect(),
    };
    load_with(&resolver, Path::new("scene.toml"), "mem")
}

#[test]
fn cornell_box_has_16_quads_as_32_triangles_within_published_bounds() {
    let s = cornell();
    assert_eq!(s.name, "cornell-box");
    assert_eq!(s.source, Path::new("<embedded>/cornell-box/scene.toml"));
    assert_eq!(s.mesh.triangles.len(), 32);
    assert_eq!(s.stats.triangles, 32);
    assert_eq!(s.stats.degenerate_triangles, 0);
    assert_eq!(s.mesh.material.len(), 32);
    let (lo, hi) = s.mesh.positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    assert_eq!(lo, Vec3::ZERO);
    assert_eq!(hi, Vec3::new(556.0, 548.8, 559.2));
    assert!(s.mesh.normals.is_none(), "the Cornell OBJ has no vn");
}

#[test]
fn cornell_camera_film_and_defaults_are_the_published_ones() {
    let s = cornell();
    assert_eq!(s.camera.eye, Vec3::new(278.0, 273.0, -800.0));
    assert_eq!(s.camera.target, Vec3::new(278.0, 273.0, 0.0));
    assert_eq!(s.camera.up, Vec3::Y);
    assert_eq!(s.camera.fov_y_degrees, 39.3077);
    assert_eq!(s.resolution, (256, 256));
    assert_eq!(s.render.spp, Some(64));
    assert!(s.point_lights.is_empty() && s.spot_lights.is_empty());
}

#[test]
fn cornell_light_is_two_downward_triangles_at_548_7() {
    let s = cornell();
    let emissive: Vec<usize> = (0..s.mesh.triangles.len())
        .filter(|&t| s.materials[s.mesh.material[t] as usize].ke.max_element() > 0.0)
        .collect();
    assert_eq!(emissive.len(), 2);
    for t in emissive {
        assert_eq!(triangle_normal(&s.mesh, t), Vec3::NEG_Y);
        for p in triangle_vertices(&s.mesh, t) {
            assert_eq!(p.y, 548.7);
            assert!((213.0..=343.0).contains(&p.x) && (227.0..=332.0).contains(&p.z));
        }
        let m = &s.materials[s.mesh.material[t] as usize];
        assert_eq!(m.ke, Vec3::new(18.387, 13.9873, 6.75357));
        assert_eq!(m.kd, Vec3::splat(0.78));
    }
}

#[test]
fn cornell_walls_carry_their_colours() {
    let s = cornell();
    let red = Vec3::new(0.63, 0.065, 0.05);
    let green = Vec3::new(0.14, 0.45, 0.091);
    let white = Vec3::new(0.725, 0.71, 0.68);
    let (mut reds, mut greens, mut whites) = (0, 0, 0);
    for t in 0..s.mesh.triangles.len() {
        let kd = s.materials[s.mesh.material[t] as usize].kd;
        let v = triangle_vertices(&s.mesh, t);
        if kd == red {
            reds += 1;
            assert!(v.iter().all(|p| p.x >= 549.6), "red wall at x ≈ 550: {v:?}");
        } else if kd == green {
            greens += 1;
            assert!(v.iter().all(|p| p.x == 0.0), "green wall at x = 0: {v:?}");
        } else if kd == white {
            whites += 1;
        }
    }
    // Floor, ceiling, back wall and 10 block faces are white: 13 quads.
    assert_eq!((reds, greens, whites), (2, 2, 26));
}

#[test]
fn scene_on_disk_equals_the_embedded_one() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box");
    let disk = load_scene_file(&root).unwrap();
    let embedded = cornell();
    assert_eq!(disk.mesh, embedded.mesh);
    assert_eq!(disk.materials, embedded.materials);
    assert_eq!(disk.name, "cornell-box");
    assert_eq!(disk.source, root.join("scene.toml"));
    assert_eq!(disk.stats.files_read.len(), 3);
}

#[test]
fn unknown_embedded_scene_suggests_the_nearest() {
    let e = load_embedded("cornell").unwrap_err().to_string();
    assert!(e.contains("unknown embedded scene \"cornell\""), "{e}");
    assert_eq!(embedded_names(), &["cornell-box"]);
}

#[test]
fn resolution_limits_are_enforced_at_their_edges() {
    assert!(validate_resolution(1, 1).is_ok());
    assert!(validate_resolution(16384, 4096).is_ok()); // 2^26 exactly
    assert!(validate_resolution(16384, 4097).is_err());
    assert!(validate_resolution(16385, 1).is_err());
    assert!(validate_resolution(0, 5).is_err());
    let e = validate_resolution(20000, 10).unwrap_err();
    assert!(
        matches!(e, Error::Settings(ref m) if m.contains("16384")),
        "{e}"
    );
}

/// The corpus table, shared with the command-line test.
#[path = "../../../tests/corpus.rs"]
mod corpus;

#[test]
fn bad_corpus_messages_name_file_line_and_problem() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad");
    let table = corpus::table();
    assert!(table.len() >= 40, "{} cases", table.len());
    let mut failures = Vec::new();
    for c in &table {
        let (case, where_, phrase) = (&c.name, c.location(), &c.phrase);
        match load_scene_file(&root.join(case).join("scene.toml")) {
            Ok(_) => failures.push(format!("{case}: loaded, expected an error")),
            Err(e) => {
                let msg = e.to_string();
                if !(msg.contains(&where_) && msg.contains(phrase.as_str())) {
                    failures.push(format!("{case}: {msg}\n   expected {where_} … {phrase}"));
                }
            }
        }
    }
    // Every folder in the corpus is in the table (or is a case that loads).
    for entry in std::fs::read_dir(&root).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        if !name.ends_with(".md")
            && !corpus::LOADING_CASES.contains(&name.as_str())
            && !table.iter().any(|c| c.name == name)
        {
            failures.push(format!("{name}: folder not listed in README.md"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn degenerate_triangles_are_skipped_counted_and_located() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad/degenerate-triangles");
    let s = load_scene_file(&root.join("scene.toml")).unwrap();
    assert_eq!(s.stats.triangles, 2);
    assert_eq!(s.stats.degenerate_triangles, 3);
    let lines: Vec<Option<usize>> = s.stats.degenerate_examples.iter().map(|l| l.line).collect();
    assert_eq!(lines, [Some(9), Some(11), Some(14)]);
    assert!(s.stats.degenerate_examples[0].path.ends_with("m.obj"));
    assert_eq!(s.stats.ignored_statements.get("s"), Some(&1));
    // The vt is read (no face names it, so the mesh has no texture coordinates).
    assert!(s.mesh.uvs.is_none());
}

const SCENE: &str =
    "[camera]\neye = [0, 0, -5]\ntarget = [0, 0, 0]\nfov_y = 40\n[[mesh]]\nfile = \"m.obj\"\n";
const LAMP: &str = "newmtl lamp\nKe 1 1 1\n";

#[test]
fn scale_and_translate_move_positions_and_transform_normals() {
    // A lamp facing down in the plane y = 1, with a slanted shading normal.
    let obj = "mtllib m.mtl\nv 0 1 0\nv 1 1 0\nv 0 1 1\nvn 1 -1 0\nusemtl lamp\nf 1//1 2//1 3//1\n";
    let plain =
        load_from_memory(&[("scene.toml", SCENE), ("m.obj", obj), ("m.mtl", LAMP)]).unwrap();
    assert_eq!(triangle_normal(&plain.mesh, 0), Vec3::NEG_Y);
    let scene = format!("{SCENE}scale = [2, 4, -1]\ntranslate = [10, 0, 0]\n");
    let s = load_from_memory(&[("scene.toml", &scene), ("m.obj", obj), ("m.mtl", LAMP)]).unwrap();
    let p: Vec<Vec3> = triangle_vertices(&s.mesh, 0).into();
    assert!(p.contains(&Vec3::new(10.0, 4.0, 0.0)) && p.contains(&Vec3::new(10.0, 4.0, -1.0)));
    assert!(p.contains(&Vec3::new(12.0, 4.0, 0.0)));
    // A mirroring scale keeps the emitter facing down (winding reversed).
    assert_eq!(triangle_normal(&s.mesh, 0), Vec3::NEG_Y);
    // n' ∝ n / s = (1/2, −1/4, 0).
    let n = s.mesh.normals.as_ref().unwrap()[0];
    assert!(
        (n - Vec3::new(0.5, -0.25, 0.0).normalize()).length() < 1e-6,
        "{n}"
    );
}

#[test]
fn normals_are_dropped_unless_every_face_vertex_has_one() {
    let obj = "mtllib m.mtl\nv 0 1 0\nv 0 1 1\nv 1 1 0\nv 1 1 1\nvn 0 -1 0\nusemtl lamp\nf 1//1 2//1 3//1\nf 2 4 3\n";
    let s = load_from_memory(&[("scene.toml", SCENE), ("m.obj", obj), ("m.mtl", LAMP)]).unwrap();
    assert!(s.mesh.normals.is_none());
}

#[test]
fn faces_before_usemtl_get_the_default_material_and_lights_count_as_emitters() {
    let scene = format!(
        "{SCENE}[[light]]\ntype = \"spot\"\nposition = [0, 2, 0]\ntarget = [0, 0, 0]\nintensity = [5, 5, 5]\ncone_angle = 30\n"
    );
    let obj = "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\n";
    let s = load_from_memory(&[("scene.toml", &scene), ("m.obj", obj)]).unwrap();
    assert_eq!(s.materials.len(), 1);
    assert_eq!(s.materials[0].name, DEFAULT_MATERIAL_NAME);
    assert_eq!(s.mesh.material, [0]);
    assert_eq!(s.spot_lights[0].falloff_start_degrees, 30.0);
    assert_eq!(s.name, "mem");
}

#[test]
fn tabs_and_indentation_do_not_confuse_tobj() {
    let obj = "\tmtllib\tm.mtl\n  v 0 1 0\nv 0 1 1\nv 1 1 0\n usemtl\t lamp\nf\t1 2 3\n";
    let s = load_from_memory(&[("scene.toml", SCENE), ("m.obj", obj), ("m.mtl", LAMP)]).unwrap();
    assert_eq!(s.materials[s.mesh.material[0] as usize].name, "lamp");
}

/// xorshift64*: a fixed, dependency-free stream for the mutation test.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// One random edit: delete a range, insert junk, duplicate or drop a line, or truncate.
fn mutate(text: &str, rng: &mut Rng) -> String {
    const JUNK: &[&str] = &[
        "0",
        "-1",
        "nan",
        "inf",
        "1e39",
        "/",
        "//",
        " ",
        "\n",
        "f",
        "v",
        "=",
        "[",
        "]",
        "\"",
        "usemtl x",
        "mtllib ../x",
        "#",
        "\t",
        "é",
        "-0",
        "99999999999999999999",
        "[[mesh]]",
    ];
    let mut b: Vec<char> = text.chars().collect();
    let n = b.len();
    match rng.below(5) {
        0 => {
            let at = rng.below(n);
            let len = rng.below(8).min(n - at);
            b.drain(at..at + len);
        }
        1 => {
            let at = rng.below(n + 1);
            let junk = JUNK[rng.below(JUNK.len())];
            b.splice(at..at, junk.chars());
        }
        2 => b.truncate(rng.below(n + 1)),
        _ => {
            let mut lines: Vec<&str> = text.lines().collect();
            if lines.is_empty() {
                return text.to_string();
            }
            let i = rng.below(lines.len());
            if rng.below(2) == 0 {
                lines.insert(i, lines[i]);
            } else {
                lines.remove(i);
            }
            return lines.join("\n");
        }
    }
    b.into_iter().collect()
}

#[test]
fn mutated_cornell_text_never_panics() {
    let (_, files) = EMBEDDED[0];
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let (mut ok, mut err) = (0, 0);
    for round in 0..600 {
        let victim = round % files.len();
        let mut text = files[victim].1.to_string();
        for _ in 0..1 + rng.below(4) {
            text = mutate(&text, &mut rng);
        }
        let mut mutated: Vec<(&str, &str)> = files.to_vec();
        mutated[victim].1 = &text;
        match load_from_memory(&mutated) {
            Ok(_) => ok += 1,
            Err(e) => {
                // Every error names a file of the scene (or is about the scene as a whole).
                let msg = e.to_string();
                assert!(msg.contains("mem/") || msg.starts_with("scene:"), "{msg}");
                err += 1;
            }
        }
    }
    println!("mutations: {ok} loaded, {err} refused");
    // Both outcomes occur, so the mutations neither all miss nor all break the parser's input.
    assert!(ok > 0 && err > 0, "ok {ok}, err {err}");
}
