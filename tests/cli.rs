//! The `radiant` command as a user runs it.

use crate::util::{assert_bitwise_equal, oiiotool, radiant, scratch, text};

#[test]
fn render_writes_exr_and_png_and_a_summary() {
    let dir = scratch("cli-render");
    let out = dir.join("box.exr");
    let o = radiant()
        .args([
            "render",
            "--resolution",
            "48x32",
            "--spp",
            "4",
            "--progress",
            "plain",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(out.is_file() && dir.join("box.png").is_file(), "{t}");
    // The default integrator (ir) takes 8 camera samples per pixel in each pass.
    for needle in [
        "cornell-box",
        "48x32",
        "4 passes × 8 samples per pixel = 32 spp",
        "Mrays/s",
        "plan:",
        "wrote",
    ] {
        assert!(t.contains(needle), "summary lacks {needle:?}: {t}");
    }
    // oiiotool reads it, finds the header, and finds no NaN/Inf (--diff would let those through).
    let info = oiiotool(&["--info", "-v", out.to_str().unwrap()]);
    let info_text = text(&info);
    assert!(info.status.success(), "{info_text}");
    for needle in [
        "48 x   32",
        "radiant.integrator: \"ir\"",
        "radiant.passes: \"4\"",
        "radiant.samples: \"32\"",
        "samplesPerPixel: 32",
        "radiant.scene: \"cornell-box\"",
    ] {
        assert!(
            info_text.contains(needle),
            "header lacks {needle:?}: {info_text}"
        );
    }
    let fixnan = oiiotool(&[
        out.to_str().unwrap(),
        "--fixnan",
        "error",
        "-o",
        dir.join("check.exr").to_str().unwrap(),
    ]);
    assert!(
        fixnan.status.success(),
        "NaN or Inf in the output: {}",
        text(&fixnan)
    );
    // Nothing temporary is left behind.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().all(|n| !n.starts_with('.')), "{names:?}");
}

#[test]
fn renders_are_bitwise_identical_for_any_thread_count() {
    let dir = scratch("cli-threads");
    let mut outs = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.join(format!("t{threads}.exr"));
        let o = radiant()
            .args([
                "render",
                "--resolution",
                "40x40",
                "--spp",
                "3",
                "--seed",
                "9",
                "--progress",
                "none",
            ])
            .args(["--threads", threads, "-o"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", text(&o));
        outs.push(out);
    }
    let a = radiant::film::read_exr(&outs[0]).unwrap();
    let b = radiant::film::read_exr(&outs[1]).unwrap();
    assert_eq!(a, b, "1 and 2 threads differ");
    // And oiiotool agrees at a zero threshold.
    let d = oiiotool(&[
        "--fail",
        "0",
        "--failpercent",
        "0",
        "--diff",
        outs[0].to_str().unwrap(),
        outs[1].to_str().unwrap(),
    ]);
    assert!(d.status.success(), "{}", text(&d));
    // Another seed gives another image: the comparison can fail.
    let c_path = dir.join("seed.exr");
    let o = radiant()
        .args([
            "render",
            "--resolution",
            "40x40",
            "--spp",
            "3",
            "--seed",
            "10",
            "--progress",
            "none",
            "-o",
        ])
        .arg(&c_path)
        .output()
        .unwrap();
    assert!(o.status.success());
    let d = oiiotool(&[
        "--fail",
        "0",
        "--diff",
        outs[0].to_str().unwrap(),
        c_path.to_str().unwrap(),
    ]);
    assert!(
        !d.status.success(),
        "another seed should differ: {}",
        text(&d)
    );
}

/// The AVX-512 code (the gather's Phong rows, the path tracer's wavefront), the AVX2 code (the
/// integrators' trampolines, the gather's and the Sobol' intrinsics) and the baseline x86-64
/// code they replace render bitwise the same images, both integrators, on a diffuse scene, on
/// one with a mirror and glass, and on one with Phong lobes (`src/simd.rs`). On a CPU without
/// AVX2 every render takes the baseline path, and the test says so.
#[test]
fn avx2_and_baseline_code_render_bitwise_the_same() {
    let dir = scratch("cli-avx2");
    let avx2 =
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma");
    if !avx2 {
        eprintln!("this CPU has no AVX2: both renders run the baseline code");
    }
    for scene in [
        "cornell-box",
        "scenes/cornell-specular/scene.toml",
        "scenes/cornell-glossy/scene.toml",
    ] {
        for integrator in ["ir", "path"] {
            // `off`: the feature switched off, none (every feature the CPU has), AVX-512 or
            // AVX2 (and with it AVX-512).
            let render = |name: &str, off: Option<&str>| {
                let label = scene.replace('/', "-");
                let out = dir.join(format!("{label}-{integrator}-{name}.exr"));
                let mut command = radiant();
                command.env_remove("RADIANT_NO_AVX2");
                command.env_remove("RADIANT_NO_AVX512");
                if let Some(variable) = off {
                    command.env(variable, "1");
                }
                let o = command
                    .args(["render", scene, "--integrator", integrator])
                    .args(["--resolution", "40x40", "--spp", "4", "--threads", "2"])
                    .args(["--progress", "none", "-o"])
                    .arg(&out)
                    .output()
                    .unwrap();
                assert!(o.status.success(), "{scene} {integrator}: {}", text(&o));
                out
            };
            let all = render("all", None);
            assert_bitwise_equal(&all, &render("avx2", Some("RADIANT_NO_AVX512")));
            assert_bitwise_equal(&all, &render("baseline", Some("RADIANT_NO_AVX2")));
        }
    }
}

/// Every bad command line gets one clear message on stderr, a non-zero exit, and no panic.
#[test]
fn bad_arguments_give_clear_errors() {
    let dir = scratch("cli-errors");
    let missing_dir = dir.join("no/such/dir/out.exr");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["render".into(), "--resolution".into(), "0x10".into()],
            "resolution",
        ),
        (
            vec!["render".into(), "--resolution".into(), "64".into()],
            "WIDTHxHEIGHT",
        ),
        (
            vec![
                "render".into(),
                "--resolution".into(),
                "100000x100000".into(),
            ],
            "resolution",
        ),
        (vec!["render".into(), "--spp".into(), "0".into()], "spp"),
        (vec!["render".into(), "--time=-1".into()], "--time"),
        (
            vec!["render".into(), "--threads".into(), "0".into()],
            "threads",
        ),
        (
            vec!["render".into(), "--integrator".into(), "magic".into()],
            "expected one of: ir, ir-clamped, ir-unbounded, path",
        ),
        (
            vec!["render".into(), "--sampler".into(), "magic".into()],
            "unknown sampler",
        ),
        (
            vec!["render".into(), "no-such-scene.toml".into()],
            "no-such-scene.toml",
        ),
        (
            vec![
                "render".into(),
                "-o".into(),
                missing_dir.to_string_lossy().into_owned(),
                "--spp".into(),
                "1".into(),
                "--resolution".into(),
                "8x8".into(),
            ],
            "does not exist",
        ),
        (
            vec![
                "render".into(),
                "-o".into(),
                dir.join("x.png").to_string_lossy().into_owned(),
            ],
            "must end in .exr",
        ),
        (
            vec![
                "render".into(),
                "--spp".into(),
                "4".into(),
                "--time".into(),
                "2".into(),
            ],
            "cannot be used with",
        ),
    ];
    for (args, needle) in cases {
        let o = radiant().args(&args).output().unwrap();
        let t = text(&o);
        assert!(!o.status.success(), "{args:?} succeeded: {t}");
        assert!(
            t.contains(needle),
            "{args:?}: message lacks {needle:?}: {t}"
        );
        assert!(
            !t.contains("panicked") && !t.contains("RUST_BACKTRACE"),
            "{args:?} panicked: {t}"
        );
    }
}
