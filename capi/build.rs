//! Hands the Embree library radiant links (from radiant's build script, `links = "embree"`) to
//! this crate's tests, which link the static library as a C program would. Empty when radiant
//! linked no Embree (its docs.rs build); the static-link test then says so.
fn main() {
    for (from, to) in [
        ("DEP_EMBREE_LIBRARY", "RADIANT_EMBREE_LIBRARY"),
        ("DEP_EMBREE_LIB_DIR", "RADIANT_EMBREE_LIB_DIR"),
    ] {
        println!(
            "cargo:rustc-env={to}={}",
            std::env::var(from).unwrap_or_default()
        );
    }
}
