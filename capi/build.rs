//! Hands the Embree library radiant links (from radiant's build script, `links = "embree"`) to
//! this crate's tests, which link the static library as a C program would.
fn main() {
    let library = std::env::var("DEP_EMBREE_LIBRARY").expect("radiant's build script names the Embree library");
    println!("cargo:rustc-env=RADIANT_EMBREE_LIBRARY={library}");
    println!(
        "cargo:rustc-env=RADIANT_EMBREE_LIB_DIR={}",
        std::env::var("DEP_EMBREE_LIB_DIR").unwrap_or_default()
    );
}
