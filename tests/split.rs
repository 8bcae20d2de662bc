//! Split renders without a cluster: parts of block-aligned pass ranges merge to the single-process
//! image bitwise (several K, several splits, `ir` and `path`, a part killed with SIGKILL and
//! resumed), and the merge refuses what would give a wrong or silently incomplete image.

use crate::util::{
    assert_bitwise_equal, header_passes, oiiotool, oiiotool_diff_zero, radiant, s, scratch, text,
    wait_for_checkpoint,
};
use radiant::film::{block_aligned_share, merge_parts, Checkpoint, PASS_BLOCK};
use radiant::integrator::IntegratorKind;
use radiant::render::{checkpoint_settings, render, RenderSettings, Silent};
use radiant::scene::Scene;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};

/// Renders `range` of a `total`-pass render as a part file in `dir`.
fn part(
    scene: &Scene,
    base: &RenderSettings,
    total: u32,
    range: Range<u64>,
    dir: &Path,
) -> PathBuf {
    let settings = RenderSettings {
        spp: Some(total),
        pass_range: Some(range.clone()),
        ..base.clone()
    };
    let out = render(scene, &settings, &mut Silent).expect("part renders");
    assert_eq!(out.film.pass_ranges(), vec![range.clone()]);
    let path = dir.join(format!("part-{}-{}.rpart", range.start, range.end));
    Checkpoint::save(&path, &checkpoint_settings(scene, &settings), &out.film).unwrap();
    path
}

#[test]
fn block_aligned_parts_merge_to_the_single_process_render_bitwise() {
    let scene = Scene::embedded("cornell-box").unwrap();
    let dir = scratch("split-library");
    let cases = [
        (IntegratorKind::Ir, 96u32),
        // Not a multiple of the block: the last part ends inside a block.
        (IntegratorKind::Path, 150),
    ];
    for (integrator, total) in cases {
        let base = RenderSettings {
            integrator,
            resolution: Some((16, 12)),
            seed: 3,
            ..Default::default()
        };
        let whole = render(
            &scene,
            &RenderSettings {
                spp: Some(total),
                ..base.clone()
            },
            &mut Silent,
        )
        .unwrap()
        .film;
        let t = total as u64;
        let mut splits: Vec<Vec<Range<u64>>> = [2u64, 3, 5]
            .iter()
            .map(|&k| {
                (0..k)
                    .map(|i| block_aligned_share(t, i, k).unwrap())
                    .collect()
            })
            .collect();
        // Uneven ranges, including one of a single block.
        splits.push(vec![
            0..PASS_BLOCK,
            PASS_BLOCK..5 * PASS_BLOCK,
            5 * PASS_BLOCK..t,
        ]);
        for split in splits {
            let paths: Vec<PathBuf> = split
                .iter()
                .rev() // given in any order
                .map(|r| part(&scene, &base, total, r.clone(), &dir))
                .collect();
            let merged = merge_parts(&paths, false).unwrap();
            assert!(merged.is_complete() && merged.total_known);
            assert_eq!(merged.film.passes(), t);
            assert_eq!(
                merged.film.mean(),
                whole.mean(),
                "{integrator:?}, {total} passes, split {split:?}: the images differ"
            );
            assert_eq!(
                merged.film, whole,
                "{integrator:?}, split {split:?}: the films differ"
            );
            assert_eq!(merged.metadata().passes, t);
        }
    }
}

fn cli(args: &[&str]) -> Output {
    radiant().args(args).output().expect("radiant runs")
}

fn ok(args: &[&str]) -> Output {
    let o = cli(args);
    assert!(o.status.success(), "{args:?}: {}", text(&o));
    o
}

/// `radiant merge` fails with exit status 1 and a message containing every one of `wanted`.
fn refused(args: &[&str], wanted: &[&str]) {
    let o = cli(args);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{args:?} should fail: {t}");
    for w in wanted {
        assert!(t.contains(w), "{args:?}: expected \"{w}\" in: {t}");
    }
}

#[test]
fn a_part_killed_and_resumed_merges_through_the_cli_to_the_single_process_image_bitwise() {
    let dir = scratch("split-cli");
    let common = [
        "render",
        "--resolution",
        "16x16",
        "--spp",
        "576",
        "--seed",
        "2",
        "--progress",
        "none",
    ];
    let parts = [
        dir.join("a.rpart"),
        dir.join("b.rpart"),
        dir.join("c.rpart"),
    ];
    ok(&[
        &common[..],
        &["--pass-range", "0..32", "--partial", s(&parts[0])],
    ]
    .concat());
    ok(&[
        &common[..],
        &["--pass-range", "544..576", "--partial", s(&parts[2])],
    ]
    .concat());
    // The middle part (512 passes, one thread) is killed once its checkpoint holds a pass.
    let ckpt = dir.join("b.ckpt");
    let b = [
        &common[..],
        &["--pass-range", "32..544", "--partial", s(&parts[1])],
    ]
    .concat();
    let mut child = radiant()
        .args(&b)
        .args([
            "--threads",
            "1",
            "--checkpoint",
            s(&ckpt),
            "--checkpoint-interval",
            "0",
        ])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let at = wait_for_checkpoint(&mut child, &ckpt);
    child.kill().unwrap();
    assert_eq!(child.wait().unwrap().code(), None, "killed by a signal");
    assert!(!parts[1].exists(), "a killed part wrote no part file");
    let killed = Checkpoint::read(&ckpt).unwrap();
    let held = killed.film.pass_ranges();
    assert!(
        held.len() == 1 && held[0].start == 32 && held[0].end < 544,
        "{held:?} after {at}"
    );
    let o = ok(&[&b[..], &["--resume", s(&ckpt), "--checkpoint", s(&ckpt)]].concat());
    assert!(text(&o).contains("resumed from"), "{}", text(&o));

    let merged = dir.join("merged.exr");
    let o = ok(&[
        "merge",
        "-o",
        s(&merged),
        s(&parts[1]),
        s(&parts[2]),
        s(&parts[0]),
    ]);
    assert!(
        text(&o).contains("merged 3 parts: 576 passes of 576"),
        "{}",
        text(&o)
    );
    let single = dir.join("single.exr");
    ok(&[&common[..], &["-o", s(&single)]].concat());
    assert_bitwise_equal(&merged, &single);
    assert_eq!(header_passes(&merged), 576);
    // The comparison can fail: two of the three parts are another image.
    let two = dir.join("two.exr");
    ok(&[
        "merge",
        "--allow-partial",
        "-o",
        s(&two),
        s(&parts[0]),
        s(&parts[2]),
    ]);
    assert!(
        !oiiotool_diff_zero(&two, &single).0,
        "two parts gave the whole image"
    );
}

#[test]
fn merge_refuses_gaps_overlaps_and_parts_of_other_renders_by_name() {
    let dir = scratch("split-refusals");
    let base = [
        "render",
        "--integrator",
        "path",
        "--resolution",
        "8x8",
        "--spp",
        "64",
        "--progress",
        "none",
    ];
    let p = |name: &str| dir.join(format!("{name}.rpart"));
    let render_part = |name: &str, extra: &[&str]| {
        ok(&[&base[..], &["--partial", s(&p(name))], extra].concat());
    };
    for (i, name) in ["s0", "s1", "s2", "s3"].iter().enumerate() {
        render_part(name, &["--share", &format!("{i}/4")]);
    }
    render_part("overlap", &["--pass-range", "16..48"]);
    render_part("seed", &["--pass-range", "48..64", "--seed", "9"]);
    render_part(
        "scene",
        &["scenes/cornell-glossy", "--pass-range", "48..64"],
    );
    let (s0, s1, s2, s3) = (p("s0"), p("s1"), p("s2"), p("s3"));
    let out = dir.join("out.exr");
    let o = s(&out);

    // A missing middle part and a missing last part: both gaps by range, and no image.
    refused(
        &["merge", "-o", o, s(&s0), s(&s2)],
        &[
            "incomplete",
            "passes 16..32, 48..64 of the render's 64",
            "--allow-partial",
        ],
    );
    assert!(!out.exists(), "no image from an incomplete merge");
    // With --allow-partial: the image of the passes present, with their true count.
    let t = text(&ok(&["merge", "--allow-partial", "-o", o, s(&s0), s(&s2)]));
    assert!(t.contains("passes 16..32, 48..64 are missing"), "{t}");
    assert_eq!(header_passes(&out), 32);
    let info = text(&oiiotool(&["--info", "-v", o]));
    assert!(
        info.contains("incomplete: missing passes 16..32, 48..64"),
        "{info}"
    );

    refused(
        &["merge", "-o", o, s(&s0), s(&s1), s(&p("overlap")), s(&s3)],
        &["overlap", "passes 16..32 are in both"],
    );
    refused(
        &["merge", "-o", o, s(&s0), s(&s0)],
        &["passes 0..16 are in both"],
    );
    refused(
        &["merge", "-o", o, s(&s0), s(&s1), s(&s2), s(&p("seed"))],
        &[
            "belongs to another render",
            "with seed = 9",
            "with seed = 0",
        ],
    );
    refused(
        &["merge", "-o", o, s(&s0), s(&s1), s(&s2), s(&p("scene"))],
        &[
            "belongs to another render",
            "scene = cornell-glossy",
            "scene = cornell-box",
        ],
    );
    // Another version of radiant (the file as that version would write it).
    let mut other = Checkpoint::read(&s3).unwrap();
    for (k, v) in &mut other.settings {
        if k == "radiant" {
            *v = "0.0.1".into();
        }
    }
    let old = p("old-version");
    other.write(&old).unwrap();
    refused(
        &["merge", "-o", o, s(&s0), s(&s1), s(&s2), s(&old)],
        &["with radiant = 0.0.1"],
    );
    // Not a part at all.
    std::fs::write(dir.join("junk.rpart"), b"junk").unwrap();
    refused(
        &["merge", "-o", o, s(&s0), s(&dir.join("junk.rpart"))],
        &["junk.rpart: not a usable radiant checkpoint"],
    );
    // Ranges off a block boundary are refused before rendering, naming the boundaries.
    let o2 = cli(&[
        &base[..],
        &["--pass-range", "20..40", "--partial", s(&p("x"))],
    ]
    .concat());
    assert_eq!(o2.status.code(), Some(1));
    assert!(
        text(&o2).contains("multiple of 16): 20 is not; 16 or 32 is"),
        "{}",
        text(&o2)
    );
    let o3 = cli(&[&base[..], &["--pass-range", "0..80"]].concat());
    assert!(
        text(&o3).contains("ends after the render's 64 passes"),
        "{}",
        text(&o3)
    );
    // And the complete set merges.
    ok(&["merge", "-o", o, s(&s3), s(&s1), s(&s0), s(&s2)]);
    assert_eq!(header_passes(&out), 64);
}
