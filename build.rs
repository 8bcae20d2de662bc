//! Build script: find Embree, compile the C shim in `ffi/`, generate Rust bindings for the shim.
//!
//! Why a shim at all: Embree's query set-up functions are `static inline` (bindgen cannot bind
//! them) and their signatures differ between Embree 3 (Debian 12) and Embree 4 (Debian 13). The
//! shim hides both, so bindgen only ever reads `ffi/embree_shim.h`, which does not include
//! Embree: the generated Rust is the same for either major, and Rust code has no version `cfg`.
//!
//! It also copies the font the PNG plots are labelled with into OUT_DIR (see [`copy_plot_font`]).

use std::env;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Where the headers are and which major they are.
struct Embree {
    /// Extra include directory (None: the compiler's default search path has it).
    include: Option<PathBuf>,
    /// Extra library directory (None: the linker's default path).
    lib: Option<PathBuf>,
    major: u32,
}

fn main() {
    println!("cargo:rerun-if-changed=ffi/embree_shim.h");
    println!("cargo:rerun-if-changed=ffi/embree_shim.c");
    println!("cargo:rerun-if-changed=ffi/embree_bench.h");
    println!("cargo:rerun-if-changed=ffi/embree_bench.c");
    println!("cargo:rerun-if-env-changed=EMBREE_DIR");
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    copy_plot_font(&out);

    // docs.rs has no Embree: the bindings need only the shim header, so documentation still
    // builds; nothing is compiled or linked.
    if env::var_os("DOCS_RS").is_none() {
        let Some(embree) = find_embree(&out) else {
            // One line, no backtrace: this is a set-up problem, not a bug in the script.
            eprintln!(
                "error: Embree 3 or 4 not found: install Debian's `libembree-dev` \
                 (apt-get install libembree-dev) or set EMBREE_DIR to a folder with include/ and lib/"
            );
            std::process::exit(1);
        };
        compile_shim(&embree);
        if let Some(lib) = &embree.lib {
            println!("cargo:rustc-link-search=native={}", lib.display());
        }
        // Linked by name: Debian ships no pkg-config file; TBB comes in through libembree's
        // own dependencies.
        println!("cargo:rustc-link-lib=dylib=embree{}", embree.major);
        // For crates linking radiant statically (capi/): DEP_EMBREE_LIBRARY, DEP_EMBREE_LIB_DIR.
        println!("cargo:library=embree{}", embree.major);
        if let Some(lib) = &embree.lib {
            println!("cargo:lib_dir={}", lib.display());
        }
    }

    bindgen::Builder::default()
        .header("ffi/embree_shim.h")
        .header("ffi/embree_bench.h")
        .allowlist_function("rd_.*")
        .allowlist_type("rd_.*")
        .allowlist_var("RD_.*")
        .parse_callbacks(Box::new(bindgen::CargoCallbacks::new()))
        .generate()
        .expect("bindgen could not parse ffi/embree_shim.h (is libclang-dev installed?)")
        .write_to_file(out.join("embree_shim.rs"))
        .expect("cannot write bindings to OUT_DIR");
}

/// DejaVu Sans, from Debian's `fonts-dejavu-core` (scripts/deps installs it), or the TrueType
/// file `RADIANT_PLOT_FONT` names, copied to OUT_DIR/plot-font.ttf with its licence notice
/// (OUT_DIR/plot-font-notice.txt) for `include_bytes!`: the PNG plots draw their text with it
/// (plotters + ab_glyph). DejaVu's licence (the Bitstream Vera licence; DejaVu's changes are
/// public domain) allows embedding and redistribution with its notice, which the library
/// carries (`figures::plot::PLOT_FONT_NOTICE`).
fn copy_plot_font(out: &Path) {
    println!("cargo:rerun-if-env-changed=RADIANT_PLOT_FONT");
    let (font, notice) = match env::var_os("RADIANT_PLOT_FONT") {
        Some(f) => (PathBuf::from(f), None),
        None => (
            PathBuf::from("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"),
            Some(PathBuf::from("/usr/share/doc/fonts-dejavu-core/copyright")),
        ),
    };
    println!("cargo:rerun-if-changed={}", font.display());
    if let Err(e) = std::fs::copy(&font, out.join("plot-font.ttf")) {
        eprintln!(
            "error: cannot read the plot font {}: {e}; install Debian's `fonts-dejavu-core` \
             (scripts/deps does) or set RADIANT_PLOT_FONT to a TrueType file",
            font.display()
        );
        std::process::exit(1);
    }
    let text = notice
        .and_then(|n| std::fs::read_to_string(n).ok())
        .unwrap_or_else(|| format!("{}: see the font's own licence", font.display()));
    std::fs::write(out.join("plot-font-notice.txt"), text).expect("cannot write to OUT_DIR");
}

/// `EMBREE_DIR` first (an explicit choice beats the system), then the compiler's own include
/// path, newest major first (Debian 13 ships Embree 4 as `libembree-dev`, Debian 12 Embree 3).
fn find_embree(out: &Path) -> Option<Embree> {
    if let Some(dir) = env::var_os("EMBREE_DIR").map(PathBuf::from) {
        let include = dir.join("include");
        let major = [4, 3]
            .into_iter()
            .find(|m| include.join(format!("embree{m}/rtcore.h")).is_file())?;
        let lib = ["lib", "lib64"]
            .iter()
            .map(|l| dir.join(l))
            .find(|l| l.is_dir())
            .unwrap_or_else(|| dir.join("lib"));
        return Some(Embree {
            include: Some(include),
            lib: Some(lib),
            major,
        });
    }
    [4, 3]
        .into_iter()
        .find(|&m| compiler_finds(out, &format!("embree{m}/rtcore.h")))
        .map(|major| Embree {
            include: None,
            lib: None,
            major,
        })
}

/// Does the C compiler, with its default search path, preprocess `#include <header>`? Asking the
/// compiler (not listing /usr/include) also covers multiarch and /usr/local installs.
fn compiler_finds(out: &Path, header: &str) -> bool {
    let probe = out.join("embree_probe.c");
    if std::fs::write(&probe, format!("#include <{header}>\n")).is_err() {
        return false;
    }
    let compiler = cc::Build::new().cargo_metadata(false).get_compiler();
    Command::new(compiler.path())
        .arg("-E")
        .arg(&probe)
        .arg("-o")
        .arg(out.join("embree_probe.i"))
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
}

fn compile_shim(embree: &Embree) {
    let mut build = cc::Build::new();
    build
        .file("ffi/embree_shim.c")
        // The raw-C baseline of benches/rays.rs. Compiled always (cargo does not tell a build
        // script whether a bench is being built), but it lands in the static archive as its own
        // object, which the linker leaves out of anything that does not call it.
        .file("ffi/embree_bench.c")
        .flag_if_supported("-std=c11");
    if let Some(include) = &embree.include {
        build.include(include);
    }
    // Only selects the include directory; the shim reads RTC_VERSION_MAJOR from the header.
    if embree.major >= 4 {
        build.define("RD_EMBREE4", None);
    }
    build.compile("radiant_embree_shim");
}
