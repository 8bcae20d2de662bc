//! Loading scene files: TOML scene descriptions and OBJ/MTL geometry.
