//! `radiant reference` and `radiant converge` as a user runs them, and the RMSE against oiiotool.

use crate::util::{oiiotool, radiant, scratch, text};
use glam::Vec3;
use radiant::converge::report::CSV_COLUMNS;
use radiant::converge::{compare, EmitterMask};
use radiant::film::{write_exr, Image, ImageMetadata};

/// The number after `key = ` in oiiotool's output.
fn oiio_value(out: &str, key: &str) -> f64 {
    let line = out
        .lines()
        .find(|l| l.trim_start().starts_with(key))
        .unwrap_or_else(|| panic!("oiiotool printed no {key:?}: {out}"));
    let v = line.split('=').nth(1).expect("key = value").trim();
    v.split_whitespace()
        .next()
        .unwrap()
        .parse()
        .expect("a number")
}

#[test]
fn rmse_and_max_error_agree_with_oiiotool_diff() {
    let dir = scratch("converge-oiiotool");
    let (w, h) = (13u32, 7u32);
    // Deterministic, uneven values over several decades, like a render and its reference.
    let a = Image::from_fn(w, h, |i| {
        let t = i as f32;
        Vec3::new(
            (t * 0.37).sin().abs() * 3.0,
            (t * 0.11).cos().abs(),
            0.01 * t,
        )
    });
    let b = Image::from_fn(w, h, |i| {
        let t = i as f32;
        Vec3::new(
            (t * 0.37 + 0.2).sin().abs() * 3.0,
            (t * 0.13).cos().abs(),
            0.012 * t,
        )
    });
    let (pa, pb) = (dir.join("a.exr"), dir.join("b.exr"));
    write_exr(&pa, &a, &ImageMetadata::default()).unwrap();
    write_exr(&pb, &b, &ImageMetadata::default()).unwrap();
    let mask = EmitterMask::from_direct_hits(w, h, vec![false; (w * h) as usize], false).unwrap();
    let m = compare(&a, &b, &mask).unwrap();
    // oiiotool exits non-zero when the images differ; its numbers are what matters.
    let o = oiiotool(&["--diff", pa.to_str().unwrap(), pb.to_str().unwrap()]);
    let out = text(&o);
    let rms = oiio_value(&out, "RMS error");
    let max = oiio_value(&out, "Max error");
    // oiiotool prints about 6 significant digits: agreement to 1e-5 relative is all it shows.
    assert!(
        (m.rmse - rms).abs() <= 1e-5 * rms,
        "ours {} oiiotool {rms}",
        m.rmse
    );
    let ours_max = m.max_error.unwrap();
    assert!(
        (ours_max - max).abs() <= 1e-5 * max,
        "ours {ours_max} oiiotool {max}"
    );
    // Without a mask the no-emitter RMSE is the RMSE.
    // (Summed in a different order: equal to rounding.)
    assert!((m.rmse_no_emitter - m.rmse).abs() < 1e-9 * m.rmse);
}

#[test]
fn reference_then_converge_writes_csv_plots_and_summary() {
    let dir = scratch("converge-cli");
    let reference = dir.join("ref.exr");
    let o = radiant()
        .args([
            "reference",
            "--spp",
            "64",
            "--chunk",
            "16",
            "--resolution",
            "16x16",
        ])
        .args(["--progress", "none", "-o"])
        .arg(&reference)
        .output()
        .unwrap();
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("64 spp in 4 chunks") && t.contains("estimated RMSE"),
        "{t}"
    );
    assert!(dir.join("ref.progress.toml").is_file());

    let out = dir.join("report");
    let o = radiant()
        .args(["converge", "--reference"])
        .arg(&reference)
        .args(["--method", "path:sobol", "--method", "path:random"])
        .args([
            "--budget",
            "0.5",
            "--checkpoints",
            "3",
            "--progress",
            "none",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let csv = std::fs::read_to_string(out.join("convergence.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), CSV_COLUMNS.join(","));
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert!(rows.len() >= 2 && rows.len() <= 6, "{csv}");
    for r in &rows {
        assert_eq!(r.len(), CSV_COLUMNS.len());
        assert!(r[0] == "path:sobol" || r[0] == "path:random");
        let rmse: f64 = r[6].parse().unwrap();
        let no_emitter: f64 = r[7].parse().unwrap();
        assert!(rmse > 0.0 && rmse.is_finite() && no_emitter.is_finite());
        assert_eq!(r[11], "reference");
    }
    for name in ["rmse", "rmse_no_emitter", "rel_mse"] {
        for ext in ["svg", "png"] {
            let p = out.join(format!("{name}.{ext}"));
            assert!(
                p.is_file() && std::fs::metadata(&p).unwrap().len() > 100,
                "{p:?}"
            );
        }
    }
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    for needle in [
        "Fitted log-log slopes",
        "Equal-time error ratios against path:sobol",
        "Time to reach path:sobol's final error",
        "Its own RMSE, estimated from its two independent halves",
        "None: no snapshot holds NaN or Inf.",
    ] {
        assert!(
            summary.contains(needle),
            "summary lacks {needle:?}:\n{summary}"
        );
    }
}

#[test]
fn converge_without_reference_reports_the_pass_variance_as_an_estimate() {
    let dir = scratch("converge-noref");
    let o = radiant()
        .args([
            "converge",
            "--method",
            "path:random",
            "--resolution",
            "16x16",
        ])
        .args([
            "--budget",
            "0.3",
            "--checkpoints",
            "2",
            "--progress",
            "none",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let summary = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(summary.contains("No reference was given"), "{summary}");
    let csv = std::fs::read_to_string(dir.join("convergence.csv")).unwrap();
    assert!(
        csv.lines()
            .skip(1)
            .all(|l| l.ends_with(",,,pass-variance") || l.ends_with(",pass-variance")),
        "{csv}"
    );
    // Unknown names are errors that list the choices.
    let o = radiant()
        .args(["converge", "--method", "nope:sobol", "--budget", "1"])
        .output()
        .unwrap();
    assert!(
        !o.status.success() && text(&o).contains("path"),
        "{}",
        text(&o)
    );
}
