//! Partial films: the parts of a render split into pass ranges (a render farm's array tasks), and
//! their merge into the image of the whole render.
//!
//! A part is a [`Checkpoint`] file: the identity of the render (settings pairs), info pairs (render
//! seconds, the requested range) and the film of its passes, reduced in the canonical block tree.
//! [`merge_parts`] checks that the parts belong to the same render (every identity pair but the
//! scene file's path, which differs between nodes that mount a shared folder at other places —
//! the scene's content is identified by its fingerprints), that no pass is in two parts, and which
//! passes of the render are missing; it then joins the films, which gives bitwise the film one
//! process renders of the same passes (see [`super`]).
//!
//! A missing range is never silently dropped: [`merge_parts`] refuses incomplete coverage unless
//! asked to allow it, and then the merged film's pass count, and the image header's sample count,
//! is the number of passes actually present.

use super::{Checkpoint, Film, ImageMetadata, PASS_BLOCK};
use crate::error::{Error, Result};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Info key of a part's render seconds.
pub const SECONDS_KEY: &str = "seconds";
/// The identity key whose value, when a number, is the render's total pass count (the render's
/// planned passes; `radiant render --spp` with `--pass-range`): a merge then knows which passes
/// must be present, including those after the last part.
const TOTAL_KEY: &str = "spp";
/// Identity keys that parts of one render may differ in.
const NOT_COMPARED: &[&str] = &["scene file"];

/// The `index`-th of `count` block-aligned shares of passes `0..total` (array task `index` of
/// `count`): whole blocks of [`PASS_BLOCK`] passes split as evenly as possible, the earlier shares
/// taking the extra blocks; the last share ends at `total`.
///
/// # Errors
/// `count` is 0, `index ≥ count`, or there are fewer blocks than shares.
pub fn block_aligned_share(total: u64, index: u64, count: u64) -> Result<Range<u64>> {
    let blocks = total.div_ceil(PASS_BLOCK);
    if count == 0 || index >= count {
        return Err(Error::Settings(format!(
            "share {index} of {count}: expected an index from 0 to {}",
            count.saturating_sub(1)
        )));
    }
    if blocks < count {
        return Err(Error::Settings(format!(
            "cannot split {total} passes ({blocks} blocks of {PASS_BLOCK}) into {count} shares of whole blocks"
        )));
    }
    let start = |i: u64| (blocks / count * i + (blocks % count).min(i)) * PASS_BLOCK;
    Ok(start(index).min(total)..start(index + 1).min(total))
}

/// One part of a merge.
#[derive(Clone, Debug, PartialEq)]
pub struct PartSummary {
    /// The part's file.
    pub path: PathBuf,
    /// The passes it holds.
    pub ranges: Vec<Range<u64>>,
    /// Its render seconds (0 when not recorded).
    pub seconds: f64,
}

/// Passes that are in two parts.
#[derive(Clone, Debug, PartialEq)]
pub struct Overlap {
    /// The passes in both.
    pub range: Range<u64>,
    /// The two parts.
    pub parts: [PathBuf; 2],
}

/// Passes of the render that no part holds.
pub type Gap = Range<u64>;

/// The merge of a render's parts.
#[derive(Clone, Debug)]
pub struct MergedParts {
    /// The joined film (its pass count is the passes present).
    pub film: Film,
    /// The render's identity (the first part's).
    pub identity: Vec<(String, String)>,
    /// The parts, in the order given.
    pub parts: Vec<PartSummary>,
    /// The passes the render has: `0..spp` when the parts record the total, else up to the
    /// end of the last part.
    pub expected: Range<u64>,
    /// Whether `expected` comes from a recorded total (false: passes after the last part could
    /// be missing unseen).
    pub total_known: bool,
    /// Missing passes (empty when complete).
    pub gaps: Vec<Gap>,
}

/// `a..b, c..d` for messages and headers.
pub fn format_ranges(ranges: &[Range<u64>]) -> String {
    if ranges.is_empty() {
        return "none".into();
    }
    ranges
        .iter()
        .map(|r| format!("{}..{}", r.start, r.end))
        .collect::<Vec<_>>()
        .join(", ")
}

impl MergedParts {
    /// True when every pass of the render is present.
    pub fn is_complete(&self) -> bool {
        self.gaps.is_empty()
    }

    /// The header of the merged image: the render's integrator, sampler, seed and scene, the
    /// true pass count, the summed render seconds, and the pass ranges and coverage as text.
    pub fn metadata(&self) -> ImageMetadata {
        let get = |key: &str| {
            self.identity
                .iter()
                .find(|(k, _)| k == key)
                .map_or(String::new(), |(_, v)| v.clone())
        };
        let coverage = if self.is_complete() {
            "complete".to_string()
        } else {
            format!("incomplete: missing passes {}", format_ranges(&self.gaps))
        };
        ImageMetadata {
            integrator: get("integrator"),
            sampler: get("sampler"),
            samples: self.film.passes() * get("samples per pass").parse::<u64>().unwrap_or(1),
            passes: self.film.passes(),
            seconds: self.parts.iter().map(|p| p.seconds).sum(),
            seed: get("seed").parse().unwrap_or(0),
            scene: get("scene"),
            extra: vec![
                (
                    "pass ranges".into(),
                    format_ranges(&self.film.pass_ranges()),
                ),
                ("parts".into(), self.parts.len().to_string()),
                ("coverage".into(), coverage),
            ],
        }
    }
}

/// Reads the parts at `paths` and joins them (module doc).
///
/// # Errors
/// No part; a part unreadable, from another render (naming the differing setting and both
/// files), of another film size, holding passes another part holds (every overlap, by range),
/// or holding passes beyond the render's total; incomplete coverage (every gap, by range) unless
/// `allow_partial`; no pass at all.
pub fn merge_parts(paths: &[PathBuf], allow_partial: bool) -> Result<MergedParts> {
    let Some(first_path) = paths.first() else {
        return Err(Error::Settings("merge: no parts given".into()));
    };
    let parts: Vec<Checkpoint> = paths
        .iter()
        .map(|p| Checkpoint::read(p))
        .collect::<Result<_>>()?;
    let identity = parts[0].settings.clone();
    for (part, path) in parts.iter().zip(paths).skip(1) {
        check_same_render(&identity, first_path, &part.settings, path)?;
    }

    let summaries: Vec<PartSummary> = parts
        .iter()
        .zip(paths)
        .map(|(c, path)| PartSummary {
            path: path.clone(),
            ranges: c.film.pass_ranges(),
            seconds: c
                .info
                .iter()
                .find(|(k, _)| k == SECONDS_KEY)
                .and_then(|(_, v)| v.parse().ok())
                .unwrap_or(0.0),
        })
        .collect();
    let overlaps = overlaps(&summaries);
    if !overlaps.is_empty() {
        let list: Vec<String> = overlaps
            .iter()
            .map(|o| {
                format!(
                    "passes {}..{} are in both {} and {}",
                    o.range.start,
                    o.range.end,
                    o.parts[0].display(),
                    o.parts[1].display()
                )
            })
            .collect();
        return Err(Error::Settings(format!(
            "cannot merge parts that overlap: {}",
            list.join("; ")
        )));
    }

    let total: Option<u64> = identity
        .iter()
        .find(|(k, _)| k == TOTAL_KEY)
        .and_then(|(_, v)| v.parse().ok());
    let end = summaries
        .iter()
        .flat_map(|s| s.ranges.iter().map(|r| r.end))
        .max()
        .unwrap_or(0);
    let expected = 0..total.unwrap_or(end);
    if let Some(beyond) = summaries
        .iter()
        .find(|s| s.ranges.iter().any(|r| r.end > expected.end))
    {
        return Err(Error::Settings(format!(
            "{} holds passes {}, beyond the render's {} passes",
            beyond.path.display(),
            format_ranges(&beyond.ranges),
            expected.end
        )));
    }
    let mut present: Vec<Range<u64>> = summaries.iter().flat_map(|s| s.ranges.clone()).collect();
    present.sort_by_key(|r| r.start);
    let mut gaps = Vec::new();
    let mut at = expected.start;
    for r in &present {
        if r.start > at {
            gaps.push(at..r.start);
        }
        at = at.max(r.end);
    }
    if at < expected.end {
        gaps.push(at..expected.end);
    }
    if !gaps.is_empty() && !allow_partial {
        let missing: u64 = gaps.iter().map(|g| g.end - g.start).sum();
        return Err(Error::Settings(format!(
            "incomplete: passes {} of the render's {} are in no part ({missing} passes missing); \
             render them, or merge with --allow-partial to write the image of the {} passes present",
            format_ranges(&gaps),
            expected.end,
            expected.end - missing
        )));
    }

    let mut film = Film::new(parts[0].film.width(), parts[0].film.height());
    for (part, path) in parts.iter().zip(paths) {
        film.merge(&part.film)
            .map_err(|e| Error::Settings(format!("{}: {e}", path.display())))?;
    }
    if film.passes() == 0 {
        return Err(Error::Settings("merge: the parts hold no passes".into()));
    }
    Ok(MergedParts {
        film,
        identity,
        parts: summaries,
        expected,
        total_known: total.is_some(),
        gaps,
    })
}

/// Refuses `part` unless its identity equals `reference`'s, naming the first differing setting.
fn check_same_render(
    reference: &[(String, String)],
    reference_path: &Path,
    part: &[(String, String)],
    path: &Path,
) -> Result<()> {
    let Some((key, theirs, ours)) =
        super::checkpoint::first_difference(part, reference, NOT_COMPARED)
    else {
        return Ok(());
    };
    let says = |v: Option<String>| match v {
        Some(v) => format!("with {key} = {v}"),
        None => format!("without {key}"),
    };
    Err(Error::Settings(format!(
        "cannot merge {} with {}: it belongs to another render ({} was rendered {}, {} {})",
        path.display(),
        reference_path.display(),
        path.display(),
        says(theirs),
        reference_path.display(),
        says(ours)
    )))
}

/// Every pair of parts holding a common pass, with the common passes.
fn overlaps(parts: &[PartSummary]) -> Vec<Overlap> {
    let mut out = Vec::new();
    for (i, a) in parts.iter().enumerate() {
        for b in &parts[i + 1..] {
            for ra in &a.ranges {
                for rb in &b.ranges {
                    let (s, e) = (ra.start.max(rb.start), ra.end.min(rb.end));
                    if s < e {
                        out.push(Overlap {
                            range: s..e,
                            parts: [a.path.clone(), b.path.clone()],
                        });
                    }
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shares_are_block_aligned_cover_everything_and_refuse_too_many() {
        for total in [16u64, 100, 256, 1000] {
            for count in 1..=total.div_ceil(PASS_BLOCK).min(9) {
                let shares: Vec<Range<u64>> = (0..count)
                    .map(|i| block_aligned_share(total, i, count).unwrap())
                    .collect();
                assert_eq!(shares[0].start, 0);
                assert_eq!(shares.last().unwrap().end, total);
                for w in shares.windows(2) {
                    assert_eq!(w[0].end, w[1].start);
                    assert_eq!(w[1].start % PASS_BLOCK, 0);
                    assert!(w[0].end > w[0].start);
                }
                let sizes: Vec<u64> = shares
                    .iter()
                    .map(|r| r.end.div_ceil(PASS_BLOCK) - r.start / PASS_BLOCK)
                    .collect();
                assert!(
                    sizes.iter().max().unwrap() - sizes.iter().min().unwrap() <= 1,
                    "{sizes:?}"
                );
            }
        }
        assert_eq!(block_aligned_share(100, 3, 4).unwrap(), 96..100);
        assert_eq!(block_aligned_share(100, 0, 4).unwrap(), 0..32);
        let e = block_aligned_share(40, 0, 4).unwrap_err().to_string();
        assert!(
            e.contains("3 blocks of 16") && e.contains("4 shares"),
            "{e}"
        );
        assert!(block_aligned_share(40, 2, 2).is_err());
        assert!(block_aligned_share(40, 0, 0).is_err());
    }

    #[test]
    fn differing_identities_are_refused_by_name_but_not_the_scene_path() {
        let a = vec![
            ("radiant".to_string(), "0.1.0".to_string()),
            ("scene file".to_string(), "/x/box.toml".to_string()),
            ("seed".to_string(), "1".to_string()),
        ];
        let (pa, pb) = (Path::new("a.part"), Path::new("b.part"));
        let mut b = a.clone();
        b[1].1 = "/mnt/y/box.toml".into();
        assert!(check_same_render(&a, pa, &b, pb).is_ok());
        b[0].1 = "0.0.9".into();
        let e = check_same_render(&a, pa, &b, pb).unwrap_err().to_string();
        assert!(
            e.contains("b.part was rendered with radiant = 0.0.9, a.part with radiant = 0.1.0"),
            "{e}"
        );
        b.remove(0);
        let e = check_same_render(&a, pa, &b, pb).unwrap_err().to_string();
        assert!(e.contains("b.part was rendered without radiant"), "{e}");
    }
}
