//! The check that `capi/include/radiant.h` is current: cbindgen generates it from
//! `capi/src/lib.rs` with `capi/cbindgen.toml`, and the test fails when the committed header
//! differs. `RADIANT_BLESS=1 cargo test -p radiant-capi-header` rewrites it. Nothing else is here
//! (see `Cargo.toml` for why this is a crate of its own).

#[cfg(test)]
mod tests {
    #[test]
    fn header_is_current() {
        let header_crate = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let dir = header_crate.parent().expect("capi/header lies in capi/");
        let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).unwrap();
        let mut generated = Vec::new();
        cbindgen::Builder::new()
            .with_config(config)
            .with_src(dir.join("src/lib.rs"))
            .generate()
            .expect("cbindgen")
            .write(&mut generated);
        let path = dir.join("include/radiant.h");
        if std::env::var_os("RADIANT_BLESS").is_some() {
            std::fs::write(&path, &generated).unwrap();
        }
        let current = std::fs::read(&path).unwrap_or_default();
        assert!(
            current == generated,
            "{} differs from what cbindgen generates from capi/src/lib.rs; regenerate it with \
             RADIANT_BLESS=1 cargo test -p radiant-capi-header",
            path.display()
        );
    }
}
