//! Grammar-based fuzzing of the scene loader: random scene.toml, OBJ and MTL text, served from
//! memory, must load or fail with a message naming a file — never panic — and whatever loads must
//! also build into a [`crate::scene::Scene`] (lights, Embree) without panicking.
//!
//! Why a grammar and not random bytes: random bytes die in the first tokenizer; statements built
//! from the formats' own keywords with hostile numbers (NaN, ±inf, 1e39, 2^32, −0, huge integers)
//! and hostile indices (0, negative, past the end, 2^32) reach the semantic checks, which is where
//! a missed case would panic. Each field is valid most of the time so that whole scenes load too.
//!
//! The bounded test runs [`BOUNDED_CASES`] cases from a fixed seed (fast, deterministic). The long
//! run is `#[ignore]`d; run it with, e.g.,
//! `RADIANT_FUZZ_SECONDS=1200 cargo test --release --lib scene::load::fuzz -- --ignored --nocapture`
//! (rounds of `PROPTEST_CASES` cases from seeds `RADIANT_FUZZ_SEED`, +1, …). Crashing inputs it finds are kept as
//! regression cases (tests/data/bad or the unit tests of this module).
use super::resolve::MapResolver;
use super::*;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

/// Cases of the bounded, always-run test.
const BOUNDED_CASES: u32 = 300;

fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (-600i32..600).prop_map(|i| i.to_string()),
        3 => (-2.0f64..2.0).prop_map(|f| format!("{f:.3}")),
        1 => any::<f32>().prop_map(|f| f.to_string()),
        1 => prop::sample::select(vec![
            "0", "-0", "1", "nan", "NaN", "inf", "-inf", "1e39", "1e18", "1.1e18", "1e-45", "3e38",
            "99999999999999999999", "4294967296", "0x10", "1,5", "", "1e", "--1", "+1",
        ])
        .prop_map(str::to_string),
    ]
}

fn index() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (1i64..9).prop_map(|i| i.to_string()),
        2 => (-9i64..0).prop_map(|i| i.to_string()),
        1 => prop::sample::select(vec![
            "0", "4294967296", "4294967295", "-4294967297", "99999999999999999999", "x", "", "1.5",
        ])
        .prop_map(str::to_string),
    ]
}

fn face_vertex() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => index(),
        1 => (index(), index()).prop_map(|(a, b)| format!("{a}/{b}")),
        2 => (index(), index()).prop_map(|(a, b)| format!("{a}//{b}")),
        1 => (index(), index(), index()).prop_map(|(a, b, c)| format!("{a}/{b}/{c}")),
        1 => prop::sample::select(vec!["/", "//", "1///1", "1/"]).prop_map(str::to_string),
    ]
}

fn name() -> impl Strategy<Value = String> {
    prop::sample::select(vec![
        "lamp",
        "white",
        "lamb",
        "a",
        "x y",
        "é",
        "",
        "<default>",
    ])
    .prop_map(str::to_string)
}

fn numbers(n: std::ops::Range<usize>) -> impl Strategy<Value = String> {
    prop::collection::vec(number(), n).prop_map(|v| v.join(" "))
}

fn obj_line() -> impl Strategy<Value = String> {
    prop_oneof![
        8 => numbers(3..4).prop_map(|n| format!("v {n}")),
        1 => numbers(0..8).prop_map(|n| format!("v {n}")),
        2 => numbers(2..5).prop_map(|n| format!("vn {n}")),
        1 => numbers(1..4).prop_map(|n| format!("vt {n}")),
        8 => prop::collection::vec(face_vertex(), 3..5).prop_map(|v| format!("f {}", v.join(" "))),
        1 => prop::collection::vec(face_vertex(), 0..3).prop_map(|v| format!("f {}", v.join(" "))),
        2 => name().prop_map(|n| format!("usemtl {n}")),
        1 => prop::sample::select(vec!["m.mtl", "nothere.mtl", "../m.mtl", "sub/m.mtl", "", "m.mtl m.mtl"])
            .prop_map(|n| format!("mtllib {n}")),
        1 => prop::sample::select(vec![
            "g box", "o box", "s 1", "s off", "l 1 2", "p 1", "# comment", "cstype bspline", "vx 1 2 3",
            "", "   ", "\t", "f", "v", "\\", "usemtl",
        ])
        .prop_map(str::to_string),
    ]
}

fn mtl_line() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => name().prop_map(|n| format!("newmtl {n}")),
        3 => numbers(1..5).prop_map(|n| format!("Kd {n}")),
        3 => numbers(1..5).prop_map(|n| format!("Ke {n}")),
        1 => numbers(1..5).prop_map(|n| format!("Ks {n}")),
        1 => numbers(0..3).prop_map(|n| format!("Ns {n}")),
        1 => numbers(0..3).prop_map(|n| format!("Ni {n}")),
        1 => numbers(0..3).prop_map(|n| format!("d {n}")),
        1 => numbers(0..3).prop_map(|n| format!("Tr {n}")),
        1 => index().prop_map(|n| format!("illum {n}")),
        1 => prop::sample::select(vec![
            "map_Kd tex.png", "Ka 1 1 1", "Kdd 1 1 1", "# c", "", "Tf 1 1 1", "newmtl", "Kd",
        ])
        .prop_map(str::to_string),
    ]
}

/// A TOML value: usually the right shape, sometimes another type.
fn toml_vec3() -> impl Strategy<Value = String> {
    prop_oneof![
        8 => (-600i32..600, -600i32..600, -600i32..600).prop_map(|(a, b, c)| format!("[{a}, {b}, {c}]")),
        1 => prop::collection::vec(toml_number(), 0..5).prop_map(|v| format!("[{}]", v.join(", "))),
        1 => toml_other(),
    ]
}

fn toml_number() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (-600i32..600).prop_map(|i| i.to_string()),
        2 => (-2.0f64..200.0).prop_map(|f| format!("{f:.2}")),
        1 => prop::sample::select(vec![
            "0", "-0.0", "nan", "inf", "-inf", "1e300", "1e18", "9223372036854775807",
            "-9223372036854775808", "4294967296", "16385", "0.0",
        ])
        .prop_map(str::to_string),
    ]
}

fn toml_other() -> impl Strategy<Value = String> {
    prop::sample::select(vec![
        "\"wide\"",
        "true",
        "{}",
        "[]",
        "[[1]]",
        "1979-05-27",
        "\"\"",
        "[1, \"a\"]",
        "{ x = 1 }",
    ])
    .prop_map(str::to_string)
}

fn toml_scalar() -> impl Strategy<Value = String> {
    prop_oneof![6 => toml_number(), 1 => toml_other()]
}

fn key_value(key: &'static str, value: BoxedStrategy<String>) -> BoxedStrategy<String> {
    prop_oneof![
        8 => value.prop_map(move |v| format!("{key} = {v}\n")),
        1 => Just(String::new()),
    ]
    .boxed()
}

fn camera_section() -> BoxedStrategy<String> {
    (
        key_value("eye", toml_vec3().boxed()),
        key_value("target", toml_vec3().boxed()),
        prop_oneof![3 => Just(String::new()), 1 => key_value("up", toml_vec3().boxed())],
        key_value(
            "fov_y",
            prop_oneof![6 => (1.0f64..170.0).prop_map(|f| format!("{f:.1}")), 1 => toml_scalar()]
                .boxed(),
        ),
        prop_oneof![9 => Just(String::new()), 1 => Just("fovy = 40\n".to_string())],
    )
        .prop_map(|(a, b, c, d, e)| format!("[camera]\n{a}{b}{c}{d}{e}"))
        .boxed()
}

fn mesh_section() -> BoxedStrategy<String> {
    (
        prop::sample::select(vec!["m.obj", "m.obj", "m.obj", "nothere.obj", "../m.obj", "", "sub"]),
        prop_oneof![3 => Just(String::new()), 1 => key_value("scale", prop_oneof![toml_scalar(), toml_vec3()].boxed())],
        prop_oneof![3 => Just(String::new()), 1 => key_value("translate", toml_vec3().boxed())],
    )
        .prop_map(|(f, s, t)| format!("[[mesh]]\nfile = \"{f}\"\n{s}{t}"))
        .boxed()
}

fn light_section() -> BoxedStrategy<String> {
    (
        prop::sample::select(vec!["point", "spot", "spott", "area"]),
        key_value("position", toml_vec3().boxed()),
        key_value("intensity", toml_vec3().boxed()),
        prop_oneof![1 => Just(String::new()), 2 => key_value("target", toml_vec3().boxed())],
        prop_oneof![1 => Just(String::new()), 2 => key_value("cone_angle", toml_scalar().boxed())],
        prop_oneof![2 => Just(String::new()), 1 => key_value("falloff_start", toml_scalar().boxed())],
    )
        .prop_map(|(ty, p, i, t, c, f)| format!("[[light]]\ntype = \"{ty}\"\n{p}{i}{t}{c}{f}"))
        .boxed()
}

fn scene_toml() -> impl Strategy<Value = String> {
    prop_oneof![4 => scene_toml_grammar(), 1 => mutated(VALID_TOML)]
}

/// Byte-level edits of a valid file (insert a token, delete a range, cut the file), for what the
/// grammar cannot produce: broken quoting, split tokens, UTF-8 in odd places.
fn mutated(base: &'static str) -> impl Strategy<Value = String> {
    let token = prop::sample::select(vec![
        "\"", "[", "]", "=", "\n", "/", "//", " ", "\t", "#", "é", "\u{0}", "\r", "nan", "-", ".",
        "1e39", "[[mesh]]", "[camera]", "f", "v", "usemtl", "newmtl",
    ]);
    prop::collection::vec((any::<prop::sample::Index>(), 0u8..3, token), 1..6).prop_map(
        move |edits| {
            let mut b: Vec<char> = base.chars().collect();
            for (at, op, token) in edits {
                let i = at.index(b.len() + 1);
                match op {
                    0 => {
                        b.splice(i..i, token.chars());
                    }
                    1 => {
                        let end = (i + token.len()).min(b.len());
                        b.drain(i.min(end)..end);
                    }
                    _ => b.truncate(i),
                }
            }
            b.into_iter().collect()
        },
    )
}

fn scene_toml_grammar() -> impl Strategy<Value = String> {
    (
        prop_oneof![3 => Just(String::new()), 1 => Just("name = \"fuzz\"\n".to_string())],
        prop_oneof![9 => camera_section(), 1 => Just(String::new())],
        prop_oneof![
            3 => Just(String::new()),
            2 => (toml_scalar(), toml_scalar()).prop_map(|(w, h)| format!("[film]\nresolution = [{w}, {h}]\n")),
            1 => toml_scalar().prop_map(|v| format!("[film]\nresolution = {v}\n")),
        ],
        prop_oneof![
            3 => Just(String::new()),
            1 => (toml_scalar(), toml_scalar(), toml_scalar())
                .prop_map(|(s, d, m)| format!("[render]\nspp = {s}\nseed = {d}\nmax_depth = {m}\n")),
        ],
        prop::collection::vec(mesh_section(), 0..3),
        prop::collection::vec(light_section(), 0..3),
    )
        .prop_map(|(n, c, f, r, m, l)| format!("{n}{c}{f}{r}{}{}", m.concat(), l.concat()))
}

/// A scene that loads: the base the random files are set in.
const VALID_TOML: &str = "[camera]\neye = [0, 0, -5]\ntarget = [0, 0, 0]\nfov_y = 40\n[film]\nresolution = [8, 8]\n[[mesh]]\nfile = \"m.obj\"\n";
const VALID_OBJ: &str =
    "mtllib m.mtl\nv 0 1 0\nv 1 1 0\nv 0 1 1\nv 1 0 1\nusemtl lamp\nf 1 3 2\nusemtl white\nf 1 2 4\n";
const VALID_MTL: &str = "newmtl lamp\nKe 1 1 1\nnewmtl white\nKd 0.5 0.5 0.5\n";

/// A loadable starting point (a downward lamp over a floor) followed by random lines, so that
/// random statements meet a state with vertices and materials already defined.
fn obj_text() -> impl Strategy<Value = String> {
    let grammar =
        (any::<bool>(), prop::collection::vec(obj_line(), 0..12)).prop_map(|(base, lines)| {
            let head = if base { VALID_OBJ } else { "" };
            format!("{head}{}\n", lines.join("\n"))
        });
    prop_oneof![4 => grammar, 1 => mutated(VALID_OBJ)]
}

fn mtl_text() -> impl Strategy<Value = String> {
    let grammar =
        (any::<bool>(), prop::collection::vec(mtl_line(), 0..8)).prop_map(|(base, lines)| {
            let head = if base { VALID_MTL } else { "" };
            format!("{head}{}\n", lines.join("\n"))
        });
    prop_oneof![4 => grammar, 1 => mutated(VALID_MTL)]
}

/// The property: loading never panics, every error names a file of the scene (or the scene as a
/// whole), and a loaded scene builds. Returns whether the scene loaded.
fn load_never_panics(toml: &str, obj: &str, mtl: &str) -> std::result::Result<bool, TestCaseError> {
    let resolver = MapResolver {
        root: PathBuf::from("mem"),
        files: vec![
            ("scene.toml".into(), toml.to_string()),
            ("m.obj".into(), obj.to_string()),
            ("m.mtl".into(), mtl.to_string()),
            ("sub/m.mtl".into(), mtl.to_string()),
        ],
    };
    match load_with(&resolver, Path::new("scene.toml"), "mem") {
        Ok(desc) => {
            if let Err(e) = crate::scene::Scene::new(desc) {
                prop_assert!(!e.to_string().is_empty());
            }
            Ok(true)
        }
        Err(e) => {
            let msg = e.to_string();
            if std::env::var("RADIANT_FUZZ_VERBOSE").is_ok() {
                println!("{msg}");
            }
            // An absolute mesh path is used as written (`root.join` keeps it), and named so.
            prop_assert!(
                msg.contains("mem/")
                    || msg.starts_with('/')
                    || msg.starts_with("scene:")
                    || msg.starts_with("settings:"),
                "message names no file: {msg}"
            );
            Ok(false)
        }
    }
}

fn run(cases: u32, seed: u64) -> (u32, u32) {
    let mut config = Config::with_cases(cases);
    config.failure_persistence = None;
    config.max_shrink_iters = 2000;
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &{
        let mut s = [0u8; 32];
        s[..8].copy_from_slice(&seed.to_le_bytes());
        s
    });
    let mut runner = TestRunner::new_with_rng(config, rng);
    let loaded = std::cell::Cell::new(0u32);
    let total = std::cell::Cell::new(0u32);
    // One file of three is random (or all three, or none): a random file next to valid ones
    // reaches deeper than three random files, which fail at the first.
    let strategy = (0u8..5, scene_toml(), obj_text(), mtl_text());
    let result = runner.run(&strategy, |(target, t, o, m)| {
        total.set(total.get() + 1);
        let pick = |i: u8, random: &str, valid: &str| {
            if target == i || target == 3 {
                random.to_string()
            } else {
                valid.to_string()
            }
        };
        let t = pick(0, &t, VALID_TOML);
        let o = pick(1, &o, VALID_OBJ);
        let m = pick(2, &m, VALID_MTL);
        if load_never_panics(&t, &o, &m)? {
            loaded.set(loaded.get() + 1);
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("fuzz found a failing input: {e}");
    }
    (total.get(), loaded.get())
}

/// Found by the long run (seed 1000, 7 s in): `file = "/m.obj"`. Not a crash: an absolute mesh
/// path is used as written and the message names it; the property was too narrow ("mem/" only).
#[test]
fn absolute_mesh_path_is_named_as_written() {
    let toml = VALID_TOML.replace("\"m.obj\"", "\"/m.obj\"");
    let e = load_with(
        &MapResolver {
            root: PathBuf::from("mem"),
            files: vec![("scene.toml".into(), toml)],
        },
        Path::new("scene.toml"),
        "mem",
    )
    .unwrap_err()
    .to_string();
    assert_eq!(e, "/m.obj: cannot read: no such file");
}

#[test]
fn random_scene_text_never_panics_and_errors_name_a_file() {
    let (total, loaded) = run(BOUNDED_CASES, 1);
    println!("fuzz: {total} cases, {loaded} loaded");
    // The grammar reaches both outcomes: neither every case broken nor every case valid.
    assert!(loaded > 0 && loaded < total, "{loaded} of {total} loaded");
}

/// The long run (see the module doc): rounds of `PROPTEST_CASES` cases (default 20000), seeds
/// `RADIANT_FUZZ_SEED`, +1, …, until `RADIANT_FUZZ_SECONDS` (default 60) have passed.
#[test]
#[ignore]
fn random_scene_text_never_panics_long_run() {
    let env = |k: &str, d: u64| {
        std::env::var(k)
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(d)
    };
    let cases = env("PROPTEST_CASES", 20_000) as u32;
    let first_seed = env("RADIANT_FUZZ_SEED", 1);
    let budget = std::time::Duration::from_secs(env("RADIANT_FUZZ_SECONDS", 60));
    let start = std::time::Instant::now();
    let (mut total, mut loaded, mut seed) = (0u64, 0u64, first_seed);
    while start.elapsed() < budget {
        let (t, l) = run(cases, seed);
        total += u64::from(t);
        loaded += u64::from(l);
        seed += 1;
    }
    println!(
        "fuzz long run: {total} cases (seeds {first_seed}..{}), {loaded} loaded, {:.0} s",
        seed - 1,
        start.elapsed().as_secs_f64()
    );
}
