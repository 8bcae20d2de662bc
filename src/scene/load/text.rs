//! Small text helpers shared by the TOML, OBJ and MTL readers: byte offsets to lines, numbers
//! with their meaning checked, and "did you mean" suggestions.
//!
//! Suggestions use the Levenshtein distance (strsim): a candidate is offered when it is at most
//! `max(2, len / 3)` edits away, which catches typos (`fovy` → `fov_y`, `Kdd` → `Kd`) without
//! suggesting unrelated words.

/// 1-based line of byte `offset` in `text` (offsets past the end give the last line).
pub(crate) fn line_of_offset(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    1 + text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

/// The candidate nearest to `word` by edit distance, if it is plausibly a typo of it.
pub(crate) fn nearest<'a>(word: &str, candidates: &[&'a str]) -> Option<&'a str> {
    let limit = (word.chars().count() / 3).max(2);
    candidates
        .iter()
        .map(|c| (strsim::levenshtein(word, c), *c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

/// `; did you mean "x"?` or `; expected one of: a, b, c`.
pub(crate) fn suggestion(word: &str, candidates: &[&str]) -> String {
    match nearest(word, candidates) {
        Some(c) => format!("; did you mean \"{c}\"?"),
        None => format!("; expected one of: {}", candidates.join(", ")),
    }
}

/// `text` without a leading UTF-8 byte-order mark (Windows tools write one).
pub(crate) fn strip_bom(text: &str) -> &str {
    text.strip_prefix('\u{feff}').unwrap_or(text)
}

/// `line` up to its comment: a `#` at the start or after white space begins one (exporters
/// write `Ka 0.63 0.065 0.05 # Red`); a `#` inside a word (`tex#2.png`) does not. A trailing
/// `\r` (a CR left by a lone-CR or mixed line end) is dropped too.
pub(crate) fn without_comment(line: &str) -> &str {
    let mut previous_space = true;
    for (i, c) in line.char_indices() {
        if c == '#' && previous_space {
            return &line[..i];
        }
        previous_space = c.is_whitespace();
    }
    line.trim_end_matches('\r')
}

/// Largest coordinate magnitude accepted anywhere (positions, light positions): beyond it,
/// squared distances overflow f32 and Embree's bounds become meaningless.
pub(crate) const MAX_COORDINATE: f64 = 1e18;

/// A finite `f64` narrowed to `f32`, refusing values that do not fit (they would become ±inf).
pub(crate) fn finite_f32(x: f64) -> Option<f32> {
    let y = x as f32;
    (x.is_finite() && y.is_finite()).then_some(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_of_offset_counts_newlines_before_the_offset() {
        let t = "a\nbc\n\nd";
        assert_eq!(line_of_offset(t, 0), 1);
        assert_eq!(line_of_offset(t, 2), 2);
        assert_eq!(line_of_offset(t, 6), 4);
        assert_eq!(line_of_offset(t, 1000), 4);
    }

    #[test]
    fn comments_start_at_a_hash_after_white_space_and_boms_are_skipped() {
        assert_eq!(
            without_comment("Ka 0.63 0.065 0.05 # Red"),
            "Ka 0.63 0.065 0.05 "
        );
        assert_eq!(without_comment("# all"), "");
        assert_eq!(without_comment("map_Kd tex#2.png"), "map_Kd tex#2.png");
        assert_eq!(without_comment("Kd 1 1 1\r"), "Kd 1 1 1");
        assert_eq!(strip_bom("\u{feff}newmtl a"), "newmtl a");
        assert_eq!(strip_bom("newmtl a"), "newmtl a");
    }

    #[test]
    fn nearest_suggests_typos_but_not_unrelated_words() {
        assert_eq!(
            nearest("fovy", &["eye", "target", "up", "fov_y"]),
            Some("fov_y")
        );
        assert_eq!(nearest("Kdd", &["Kd", "Ks", "Ke"]), Some("Kd"));
        assert_eq!(nearest("resolution", &["eye", "up"]), None);
    }
}
