//! Bad input at the command line: every malformed scene of tests/data/bad, and faults only the
//! command line meets (output paths, absurd numbers, memory, checkpoints), run through the real
//! `radiant render`. Each must exit non-zero with one `radiant: error:` line on stderr naming the
//! file (and line) and the problem, and never panic.
//!
//! Not testable here, honestly: a folder made read-only with chmod (these tests run as root, who
//! writes there anyway) — /sys stands in for a folder the process cannot write into (EACCES even
//! for root), /proc for one where files cannot be created (ENOENT); a full disk (no way to fill one
//! safely on a shared machine).

use crate::corpus;
use crate::util::{radiant, scratch, text};
use std::path::{Path, PathBuf};
use std::process::Output;

/// Checks the failure contract on `o`: non-zero exit, no panic, exactly one error line, and it
/// contains every needle. Returns a description of what is wrong, if anything.
fn refused(what: &str, o: &Output, needles: &[&str]) -> Option<String> {
    let stderr = String::from_utf8_lossy(&o.stderr);
    let all = text(o);
    let errors: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("radiant: error:") || l.starts_with("error:"))
        .collect();
    let problem = if o.status.success() {
        Some("exited 0".to_string())
    } else if all.contains("panicked") || all.contains("RUST_BACKTRACE") {
        Some("panicked".to_string())
    } else if errors.len() != 1 {
        Some(format!("{} error lines", errors.len()))
    } else {
        needles
            .iter()
            .find(|n| !errors[0].contains(**n))
            .map(|n| format!("the message lacks {n:?}"))
    };
    problem.map(|p| format!("{what}: {p}\n   stderr: {}", stderr.trim()))
}

fn render(args: &[&str]) -> Output {
    radiant()
        .arg("render")
        .args(args)
        .output()
        .expect("radiant runs")
}

fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 test paths")
}

fn corpus_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad")
}

#[test]
fn every_corpus_scene_is_refused_with_file_line_and_problem() {
    let dir = scratch("bad-input-corpus");
    let out = dir.join("never.exr");
    let table = corpus::table();
    assert!(table.len() >= 40, "{} cases", table.len());
    let mut failures = Vec::new();
    for case in &table {
        let scene = corpus_root().join(&case.name).join("scene.toml");
        let o = render(&[
            s(&scene),
            "--resolution",
            "8x8",
            "--spp",
            "1",
            "--progress",
            "none",
            "-o",
            s(&out),
        ]);
        let location = case.location();
        if let Some(f) = refused(&case.name, &o, &[&location, &case.phrase]) {
            failures.push(f);
        }
    }
    assert!(!out.exists(), "a bad scene wrote an image");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn the_corpus_scene_that_loads_renders_and_reports_what_it_skipped() {
    let dir = scratch("bad-input-degenerate");
    let out = dir.join("d.exr");
    let scene = corpus_root().join("degenerate-triangles/scene.toml");
    let o = render(&[
        s(&scene),
        "--resolution",
        "8x8",
        "--spp",
        "1",
        "--progress",
        "none",
        "-o",
        s(&out),
    ]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("3 degenerate triangles skipped (first at")
            && t.contains("degenerate-triangles/m.obj:9"),
        "{t}"
    );
}

/// Faults of the command line itself; with the corpus above, well over 40 refused inputs.
#[test]
fn command_line_faults_are_refused_before_rendering_with_clear_messages() {
    let dir = scratch("bad-input-cli");
    let file = dir.join("plain-file");
    std::fs::write(&file, "not a folder").unwrap();
    let exr_dir = dir.join("folder.exr");
    std::fs::create_dir_all(&exr_dir).unwrap();
    let png_dir = dir.join("shadowed.png");
    std::fs::create_dir_all(&png_dir).unwrap();
    let empty_scene_dir = dir.join("empty-scene");
    std::fs::create_dir_all(&empty_scene_dir).unwrap();
    let garbage = dir.join("garbage.ckpt");
    std::fs::write(&garbage, "RDNTCKPT but then nothing useful").unwrap();
    let not_ckpt = dir.join("image.ckpt");
    std::fs::write(&not_ckpt, [0u8; 64]).unwrap();
    let ok_out = dir.join("ok.exr");

    let under_file = file.join("out.exr");
    let missing = dir.join("no/such/folder/out.exr");
    let missing_ckpt = dir.join("no/such/folder/c.ckpt");
    let shadowed = dir.join("shadowed.exr");
    let nothere = dir.join("nothere.ckpt");
    // A small render, unless `extra` sets the same flag.
    let small = [
        ("--resolution", "8x8"),
        ("--spp", "1"),
        ("--progress", "none"),
    ];
    let with_out = |extra: &[&str], out: &Path| -> Vec<String> {
        let mut v: Vec<String> = Vec::new();
        for (flag, value) in small {
            if !extra.iter().any(|a| a.starts_with(flag)) {
                v.extend([flag.to_string(), value.to_string()]);
            }
        }
        v.extend(extra.iter().map(|a| a.to_string()));
        v.push("-o".into());
        v.push(s(out).to_string());
        v
    };
    let cases: Vec<(&str, Vec<String>, Vec<&str>)> = vec![
        (
            "output in a missing folder",
            with_out(&[], &missing),
            vec!["out.exr: cannot write", "does not exist"],
        ),
        (
            "output under a regular file",
            with_out(&[], &under_file),
            vec!["plain-file/out.exr", "plain-file is not a folder"],
        ),
        (
            "output in a folder nobody may write (/sys)",
            with_out(&[], Path::new("/sys/out.exr")),
            vec![
                "/sys/out.exr: cannot write",
                "cannot create files in folder /sys",
                "Permission denied",
            ],
        ),
        (
            "output in /proc",
            with_out(&[], Path::new("/proc/out.exr")),
            vec!["/proc/out.exr", "cannot create files in folder /proc"],
        ),
        (
            "output that is a directory",
            with_out(&[], &exr_dir),
            vec!["folder.exr: cannot write", "it is a directory"],
        ),
        (
            "PNG preview path that is a directory",
            with_out(&[], &shadowed),
            vec!["shadowed.png: cannot write", "it is a directory"],
        ),
        (
            "output not .exr",
            with_out(&[], &dir.join("x.tiff")),
            vec!["x.tiff must end in .exr"],
        ),
        (
            "scene folder without scene.toml",
            {
                let mut v = vec![s(&empty_scene_dir).to_string()];
                v.extend(with_out(&[], &ok_out));
                v
            },
            vec!["empty-scene", "is a directory without a scene.toml"],
        ),
        (
            "missing scene file",
            {
                let mut v = vec![s(&dir.join("gone/scene.toml")).to_string()];
                v.extend(with_out(&[], &ok_out));
                v
            },
            vec!["gone/scene.toml: cannot read", "No such file"],
        ),
        (
            "spp beyond u32",
            with_out(&["--spp", "99999999999"], &ok_out),
            vec!["--spp", "99999999999"],
        ),
        (
            "negative spp",
            with_out(&["--spp=-3"], &ok_out),
            vec!["--spp", "-3"],
        ),
        (
            "spp not a number",
            with_out(&["--spp", "lots"], &ok_out),
            vec!["--spp", "lots"],
        ),
        (
            "time NaN",
            vec![
                "--time".into(),
                "nan".into(),
                "-o".into(),
                s(&ok_out).into(),
            ],
            vec!["--time NaN", "expected a positive number of seconds"],
        ),
        (
            "time infinite",
            vec![
                "--time".into(),
                "inf".into(),
                "-o".into(),
                s(&ok_out).into(),
            ],
            vec!["--time inf", "expected a positive number of seconds"],
        ),
        (
            "time of 1e300 seconds",
            vec![
                "--time".into(),
                "1e300".into(),
                "-o".into(),
                s(&ok_out).into(),
            ],
            vec!["--time", "expected a positive number of seconds"],
        ),
        (
            "time zero",
            vec!["--time".into(), "0".into(), "-o".into(), s(&ok_out).into()],
            vec!["--time 0", "expected a positive number of seconds"],
        ),
        (
            "absurd thread count",
            with_out(&["--threads", "100000"], &ok_out),
            vec!["--threads 100000", "at most 4096"],
        ),
        (
            "resolution with a side beyond the limit",
            with_out(&["--resolution", "16385x1"], &ok_out),
            vec!["16385x1", "exceeds the limit of 16384"],
        ),
        (
            "resolution with too many pixels",
            with_out(&["--resolution", "16384x16384"], &ok_out),
            vec!["16384x16384", "exceed the limit of 67108864"],
        ),
        (
            "negative resolution",
            with_out(&["--resolution=-5x5"], &ok_out),
            vec!["-5x5", "not a whole number"],
        ),
        (
            "negative checkpoint interval",
            with_out(&["--checkpoint-interval=-1"], &ok_out),
            vec!["--checkpoint-interval -1", "at least 0"],
        ),
        (
            "NaN checkpoint interval",
            with_out(&["--checkpoint-interval", "nan"], &ok_out),
            vec!["--checkpoint-interval NaN", "at least 0"],
        ),
        (
            "checkpoint in a missing folder",
            with_out(&["--checkpoint", s(&missing_ckpt)], &ok_out),
            vec!["c.ckpt: cannot write", "does not exist"],
        ),
        (
            "checkpoint that is a directory",
            with_out(&["--checkpoint", s(&exr_dir)], &ok_out),
            vec!["folder.exr: cannot write", "it is a directory"],
        ),
        (
            "resume from a missing file",
            with_out(&["--resume", s(&nothere)], &ok_out),
            vec!["nothere.ckpt: cannot read checkpoint", "No such file"],
        ),
        (
            "resume from a directory",
            with_out(&["--resume", s(&dir)], &ok_out),
            vec!["cannot read checkpoint", "is a directory"],
        ),
        (
            "resume from a truncated checkpoint",
            with_out(&["--resume", s(&garbage)], &ok_out),
            vec!["garbage.ckpt", "not a usable radiant checkpoint"],
        ),
        (
            "resume from a file that is not a checkpoint",
            with_out(&["--resume", s(&not_ckpt)], &ok_out),
            vec!["image.ckpt", "does not start with \"RDNTCKPT\""],
        ),
        (
            "unknown integrator",
            with_out(&["--integrator", "pathh"], &ok_out),
            vec!["unknown integrator \"pathh\""],
        ),
    ];
    assert!(cases.len() >= 25);
    let mut failures = Vec::new();
    for (what, args, needles) in &cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        if let Some(f) = refused(what, &render(&args), needles) {
            failures.push(f);
        }
    }
    assert!(!ok_out.exists(), "a refused command wrote an image");
    // Probes are removed: nothing but the test's own files is left in the folder.
    let left: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// A film that fits the resolution caps but not the memory the process may use: the address
/// space is capped with `prlimit --as` (util-linux), the honest way to give one process a smaller
/// machine without touching the real one. The render is refused before the film is allocated.
#[test]
fn a_film_larger_than_the_available_memory_is_refused_with_the_numbers() {
    let dir = scratch("bad-input-memory");
    let out = dir.join("big.exr");
    let o = std::process::Command::new("prlimit")
        .arg("--as=1500000000")
        .arg(env!("CARGO_BIN_EXE_radiant"))
        .args([
            "render",
            "--resolution",
            "8192x8192",
            "--spp",
            "1",
            "--progress",
            "none",
            "-o",
            s(&out),
        ])
        .output()
        .expect("prlimit (util-linux) runs");
    let problem = refused(
        "8192x8192 under a 1.5 GB address-space limit",
        &o,
        &[
            "a 8192x8192 render needs 5.3 GiB (film 3.0 GiB, output images 1.7 GiB, per-pass data",
            "is available (address-space limit",
            "lower the resolution",
        ],
    );
    assert!(problem.is_none(), "{}", problem.unwrap_or_default());
    assert!(!out.exists());
}
