//! The malformed-input corpus (tests/data/bad): its table of expected messages, read from the
//! README by both the loader's unit test (src/scene/load/tests.rs, through `#[path]`) and the
//! command-line test (tests/bad_input.rs), so the expectations are written once.

#![allow(dead_code)]

/// One row of `| case | file | line | phrase |`.
pub struct Case {
    /// Folder under tests/data/bad.
    pub name: String,
    /// File the message must name, relative to the case folder.
    pub file: String,
    /// Line the message must name (`-`: none).
    pub line: Option<usize>,
    /// Phrase the message must contain.
    pub phrase: String,
}

impl Case {
    /// `case/file:line:` (or `case/file` without a line), as the message must contain it.
    pub fn location(&self) -> String {
        match self.line {
            Some(l) => format!("{}/{}:{l}:", self.name, self.file),
            None => format!("{}/{}", self.name, self.file),
        }
    }
}

/// The corpus README, compiled in.
pub const README: &str = include_str!("data/bad/README.md");

/// Cases in the corpus folder that load (checked elsewhere), so are not in the table.
pub const LOADING_CASES: &[&str] = &["degenerate-triangles"];

/// The table's rows.
pub fn table() -> Vec<Case> {
    README
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| case"))
        .map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split(" | ").map(str::trim).collect();
            assert_eq!(cells.len(), 4, "bad README row: {l}");
            Case {
                name: cells[0].to_string(),
                file: cells[1].to_string(),
                line: cells[2].parse().ok(),
                phrase: cells[3].to_string(),
            }
        })
        .collect()
}
