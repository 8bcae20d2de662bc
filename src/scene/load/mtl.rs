//! MTL material libraries, read line by line so that every error names its line.
//!
//! tobj's own MTL reader is not used: it reports no line numbers, and tobj 4.0.5 panics on a
//! colour with fewer than three components (`Kd 0.5`: `parse_float3` unwraps a failed
//! conversion). tobj only needs the material *names*, to resolve `usemtl`; the OBJ reader hands
//! them over from here.
//!
//! Statements and their meaning (see [`crate::material::MaterialParams`]):
//! - `newmtl name`: starts a material; a name defined twice is an error.
//! - `Kd`, `Ks`: diffuse and specular albedo, `r g b` or a single grey value, each in [0, 1].
//! - `Ke`: emitted radiance, `r g b` or grey, non-negative (no upper bound: it is radiance).
//! - `Ns` ≥ 0 (Phong exponent), `Ni` > 0 (index of refraction), `illum` an integer 0..=10.
//! - Ignored but checked for well-formed numbers (counted in
//!   [`super::LoadStats::ignored_statements`]): `Ka` (ambient has no physical meaning here),
//!   `d`, `Tr`, `Tf` (no transparency model), `sharpness`, and the PBR extension scalars `Pr`,
//!   `Pm`, `Ps`, `Pc`, `Pcr`, `aniso`, `anisor`.
//! - Ignored texture statements (`map_*`, `bump`, `disp`, `decal`, `refl`, `norm`): radiant has
//!   no textures; they need an argument.
//! - Anything else is an error with the nearest known statement suggested: an unknown statement
//!   is more often a typo (`Kdd`) than an extension, and silently dropping it would change the
//!   picture without a word.
//!
//! Colour ranges are checked here because the line is known here; whether `Kd + Ks ≤ 1`
//! (energy conservation of the combined BSDF) is left to the material module, which owns that
//! model.

use super::text::{finite_f32, suggestion};
use crate::error::{Error, Result};
use crate::material::MaterialParams;
use glam::Vec3;
use std::collections::BTreeMap;
use std::path::Path;

/// Statements whose numbers are checked and whose meaning is ignored.
const IGNORED_NUMERIC: &[&str] = &[
    "Ka",
    "d",
    "Tr",
    "Tf",
    "sharpness",
    "Pr",
    "Pm",
    "Ps",
    "Pc",
    "Pcr",
    "aniso",
    "anisor",
];
/// Texture statements, ignored.
const IGNORED_TEXTURE: &[&str] = &[
    "map_Ka", "map_Kd", "map_Ks", "map_Ke", "map_Ns", "map_d", "map_Bump", "map_bump", "map_Pr",
    "map_Pm", "map_Ps", "map_refl", "bump", "disp", "decal", "refl", "norm",
];
/// Statements that set a [`MaterialParams`] field.
const USED: &[&str] = &["newmtl", "Kd", "Ks", "Ke", "Ns", "Ni", "illum"];

/// A material and the line of its `newmtl`.
pub(crate) struct MaterialDef {
    pub params: MaterialParams,
    pub line: usize,
}

/// Parses the MTL text of `path`; ignored statements are counted into `ignored`.
pub(crate) fn parse_mtl(
    path: &Path,
    text: &str,
    ignored: &mut BTreeMap<String, usize>,
) -> Result<Vec<MaterialDef>> {
    let mut out: Vec<MaterialDef> = Vec::new();
    for (index, line) in text.lines().enumerate() {
        let lineno = index + 1;
        let err = |msg: String| Error::parse(path, Some(lineno), msg);
        let words: Vec<&str> = line.split_whitespace().collect();
        let Some((&keyword, args)) = words.split_first() else {
            continue;
        };
        if keyword.starts_with('#') {
            continue;
        }
        if keyword == "newmtl" {
            let name = args.join(" ");
            if name.is_empty() {
                return Err(err("newmtl without a name".into()));
            }
            if let Some(first) = out.iter().find(|m| m.params.name == name) {
                return Err(err(format!(
                    "material \"{name}\" is defined twice (first at line {})",
                    first.line
                )));
            }
            out.push(MaterialDef {
                params: MaterialParams {
                    name,
                    ..MaterialParams::default()
                },
                line: lineno,
            });
            continue;
        }
        let known = USED.contains(&keyword)
            || IGNORED_NUMERIC.contains(&keyword)
            || IGNORED_TEXTURE.contains(&keyword);
        if !known {
            let all: Vec<&str> = USED
                .iter()
                .chain(IGNORED_NUMERIC)
                .chain(IGNORED_TEXTURE)
                .copied()
                .collect();
            return Err(err(format!(
                "unknown MTL statement \"{keyword}\"{}",
                suggestion(keyword, &all)
            )));
        }
        let Some(current) = out.last_mut() else {
            return Err(err(format!(
                "\"{keyword}\" before any newmtl; expected newmtl first"
            )));
        };
        let m = &mut current.params;
        if IGNORED_TEXTURE.contains(&keyword) {
            if args.is_empty() {
                return Err(err(format!("{keyword} without a file name")));
            }
            *ignored.entry(keyword.to_string()).or_default() += 1;
            continue;
        }
        let numbers = parse_numbers(keyword, args).map_err(err)?;
        match keyword {
            "Kd" => m.kd = colour(keyword, &numbers, Some(1.0)).map_err(err)?,
            "Ks" => m.ks = colour(keyword, &numbers, Some(1.0)).map_err(err)?,
            "Ke" => m.ke = colour(keyword, &numbers, None).map_err(err)?,
            "Ns" => {
                m.ns = scalar(keyword, &numbers)
                    .filter(|x| *x >= 0.0)
                    .ok_or_else(|| err(format!("Ns {}: expected one number ≥ 0", args.join(" "))))?
            }
            "Ni" => {
                m.ni = scalar(keyword, &numbers)
                    .filter(|x| *x > 0.0)
                    .ok_or_else(|| err(format!("Ni {}: expected one number > 0", args.join(" "))))?
            }
            "illum" => {
                m.illum = match (numbers.as_slice(), args) {
                    ([x], [s]) if (0.0..=10.0).contains(x) && s.parse::<u32>().is_ok() => *x as u32,
                    _ => {
                        return Err(err(format!(
                            "illum {}: expected one integer in 0..=10",
                            args.join(" ")
                        )))
                    }
                }
            }
            _ => {
                *ignored.entry(keyword.to_string()).or_default() += 1;
            }
        }
    }
    Ok(out)
}

/// All arguments as finite numbers.
fn parse_numbers(keyword: &str, args: &[&str]) -> std::result::Result<Vec<f32>, String> {
    if args.is_empty() {
        return Err(format!("{keyword} without a value"));
    }
    if matches!(args[0], "spectral" | "xyz") {
        return Err(format!(
            "{keyword} {}: spectral and CIE XYZ colours are not supported; expected r g b",
            args[0]
        ));
    }
    args.iter()
        .map(|s| {
            s.parse::<f64>()
                .ok()
                .and_then(finite_f32)
                .ok_or_else(|| format!("{keyword}: \"{s}\" is not a finite number"))
        })
        .collect()
}

/// One number.
fn scalar(_keyword: &str, numbers: &[f32]) -> Option<f32> {
    match numbers {
        [x] => Some(*x),
        _ => None,
    }
}

/// `r g b` or a grey `v`, non-negative and at most `max` when given.
fn colour(keyword: &str, n: &[f32], max: Option<f32>) -> std::result::Result<Vec3, String> {
    let c = match n {
        [v] => Vec3::splat(*v),
        [r, g, b] => Vec3::new(*r, *g, *b),
        _ => {
            return Err(format!(
                "{keyword} has {} numbers; expected r g b (or one grey value)",
                n.len()
            ))
        }
    };
    if c.min_element() < 0.0 {
        return Err(format!("{keyword} {c}: components must not be negative"));
    }
    if let Some(max) = max {
        if c.max_element() > max {
            return Err(format!(
                "{keyword} {c}: an albedo component above {max} would create energy"
            ));
        }
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Vec<MaterialDef>> {
        parse_mtl(Path::new("m.mtl"), text, &mut BTreeMap::new())
    }

    #[test]
    fn colours_take_three_or_one_components() {
        let m = parse("newmtl a\nKd 0.5\nKs 0.1 0.2 0.3\nKe 10 0 0\nNs 20\nNi 1.33\nillum 7\n")
            .unwrap();
        let p = &m[0].params;
        assert_eq!(p.kd, Vec3::splat(0.5));
        assert_eq!(p.ks, Vec3::new(0.1, 0.2, 0.3));
        assert_eq!(p.ke, Vec3::new(10.0, 0.0, 0.0));
        assert_eq!((p.ns, p.ni, p.illum), (20.0, 1.33, 7));
        let e = parse("newmtl a\nKd 0.5 0.5\n").err().unwrap().to_string();
        assert!(e.starts_with("m.mtl:2: Kd has 2 numbers"), "{e}");
    }

    #[test]
    fn ignored_statements_are_counted_and_still_checked() {
        let mut ignored = BTreeMap::new();
        parse_mtl(
            Path::new("m.mtl"),
            "newmtl a\nKa 0 0 0\nmap_Kd a.png\nd 1\n",
            &mut ignored,
        )
        .unwrap();
        assert_eq!(ignored.get("Ka"), Some(&1));
        assert_eq!(ignored.get("map_Kd"), Some(&1));
        let e = parse("newmtl a\nKa 0 x 0\n").err().unwrap().to_string();
        assert!(
            e.starts_with("m.mtl:2: Ka: \"x\" is not a finite number"),
            "{e}"
        );
    }
}
