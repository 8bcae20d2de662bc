//! The `radiant` command: a thin layer over the library (parse, render, write, report).

mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    match cli::run() {
        Ok(code) => code,
        Err(e) => {
            // The library's messages already name the file, line and what was expected.
            eprintln!("radiant: error: {e}");
            ExitCode::from(1)
        }
    }
}
