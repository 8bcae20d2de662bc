//! MTL material libraries, read line by line so that every error names its line.
//!
//! tobj's own MTL reader is not used: it reports no line numbers, and tobj 4.0.5 panics on a
//! colour with fewer than three components (`Kd 0.5`: `parse_float3` unwraps a failed
//! conversion). tobj only needs the material *names*, to resolve `usemtl`; the OBJ reader hands
//! them over from here.
//!
//! Text as exporters write it: a UTF-8 byte-order mark is skipped, CRLF line ends are read as
//! LF, and `#` at the start of a line or after white space starts a comment that runs to the end
//! of the line (`Ka 0.63 0.065 0.05 # Red`); a `#` inside a word (`tex#2.png`) is kept.
//!
//! Statements and their meaning (see [`crate::material::MaterialParams`]):
//! - `newmtl name`: starts a material; a name defined twice is an error.
//! - `Kd`, `Ks`: diffuse and specular albedo, `r g b` or a single grey value, each in [0, 1].
//! - `Ke`: emitted radiance, `r g b` or grey, non-negative (no upper bound: it is radiance).
//! - `Ns` ≥ 0 (Phong exponent), `Ni` > 0 (index of refraction), `illum` an integer 0..=10
//!   (each model's meaning in radiant is in [`crate::material::Material::from_params`]).
//! - `map_Kd`, `map_Ks`, `map_Ns`, `map_d`: textures (multiplying Kd, Ks, Ns; `map_d` is an
//!   alpha cut-out, opaque where the map's value — its alpha channel if it has one, else its
//!   luminance — is at least 0.5). Options before the file name: `-o u [v [w]]` and
//!   `-s u [v [w]]` (offset and scale of the texture coordinates; w is ignored), `-clamp on|off`,
//!   `-imfchan r|g|b|m|l|z` (the channel of a scalar map), `-bm mult`; `-blendu`, `-blendv`,
//!   `-cc`, `-boost`, `-mm`, `-t`, `-texres` and `-type` are checked and ignored. The file name is
//!   the rest of the line and may contain spaces; `\` is read as `/` (3ds Max writes Windows
//!   separators). A texture that cannot be read or decoded is an error naming the MTL line:
//!   rendering without it would give a different picture without a word.
//! - Read and ignored (their options and file name are still checked; counted in
//!   [`super::LoadStats::ignored_statements`]): `map_Ka`, `map_Ke`, `bump`, `map_Bump`,
//!   `map_bump`, `norm`, `disp`, `decal`, `refl`, `map_refl`, `map_Pr`, `map_Pm`, `map_Ps`.
//!   Emission is not textured (an area light has one radiance), and bump/normal maps are left
//!   out: they perturb the shading normal, which needs per-vertex tangents the meshes lack.
//! - Ignored but checked for well-formed numbers (counted): `Ka` (ambient has no physical
//!   meaning here), `d` and `Tr` (scalar dissolve: radiant has no partial transparency, and
//!   exporters disagree on the sense of `Tr` — 3ds Max writes `Tr 1` for opaque, others for
//!   clear; glass is `illum 7`), `Tf` (transmission filter; `Tf xyz …` and `Tf spectral …`
//!   accepted too), `sharpness`, and the PBR extension scalars `Pr`, `Pm`, `Ps`, `Pc`, `Pcr`,
//!   `aniso`, `anisor`.
//! - Anything else is an error with the nearest known statement suggested: an unknown statement
//!   is more often a typo (`Kdd`) than an extension, and silently dropping it would change the
//!   picture without a word.
//!
//! Colour ranges are checked here because the line is known here; whether `Kd + Ks ≤ 1`
//! (energy conservation of the combined BSDF) is left to the material module, which owns that
//! model.

use super::text::{finite_f32, strip_bom, suggestion, without_comment};
use crate::error::{Error, Result};
use crate::material::MaterialParams;
use crate::texture::Channel;
use glam::{Vec2, Vec3};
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
/// Texture statements that are read and applied.
const TEXTURES: &[&str] = &["map_Kd", "map_Ks", "map_Ns", "map_d"];
/// Texture statements, checked and ignored.
const IGNORED_TEXTURE: &[&str] = &[
    "map_Ka", "map_Ke", "map_Bump", "map_bump", "map_Pr", "map_Pm", "map_Ps", "map_refl", "bump",
    "disp", "decal", "refl", "norm",
];

/// Which value of a material a texture map multiplies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum MapSlot {
    /// `map_Kd`.
    Kd,
    /// `map_Ks`.
    Ks,
    /// `map_Ns`.
    Ns,
    /// `map_d` (cut-out).
    D,
}

/// A texture statement as written: the file and its options.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct MapSpec {
    /// What it multiplies.
    pub slot: MapSlot,
    /// The file name, relative to the MTL's folder, `/`-separated.
    pub file: String,
    /// `-s`.
    pub scale: Vec2,
    /// `-o`.
    pub offset: Vec2,
    /// `-clamp on`.
    pub clamp: bool,
    /// `-imfchan`, if given.
    pub channel: Option<Channel>,
    /// `-bm`.
    pub multiplier: f32,
    /// Line of the statement.
    pub line: usize,
}
/// Statements that set a [`MaterialParams`] field.
const USED: &[&str] = &["newmtl", "Kd", "Ks", "Ke", "Ns", "Ni", "illum"];

/// A material and the line of its `newmtl`.
pub(crate) struct MaterialDef {
    pub params: MaterialParams,
    pub line: usize,
    /// Its texture statements, for the OBJ reader to load (it holds the resolver).
    pub maps: Vec<MapSpec>,
}

/// Parses the MTL text of `path`; ignored statements are counted into `ignored`.
pub(crate) fn parse_mtl(
    path: &Path,
    text: &str,
    ignored: &mut BTreeMap<String, usize>,
) -> Result<Vec<MaterialDef>> {
    let mut out: Vec<MaterialDef> = Vec::new();
    for (index, line) in strip_bom(text).lines().enumerate() {
        let lineno = index + 1;
        let err = |msg: String| Error::parse(path, Some(lineno), msg);
        let line = without_comment(line);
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
                maps: Vec::new(),
            });
            continue;
        }
        let known = USED.contains(&keyword)
            || IGNORED_NUMERIC.contains(&keyword)
            || TEXTURES.contains(&keyword)
            || IGNORED_TEXTURE.contains(&keyword);
        if !known {
            let all: Vec<&str> = USED
                .iter()
                .chain(IGNORED_NUMERIC)
                .chain(TEXTURES)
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
        if TEXTURES.contains(&keyword) || IGNORED_TEXTURE.contains(&keyword) {
            let slot = match keyword {
                "map_Kd" => Some(MapSlot::Kd),
                "map_Ks" => Some(MapSlot::Ks),
                "map_Ns" => Some(MapSlot::Ns),
                "map_d" => Some(MapSlot::D),
                _ => None,
            };
            let spec =
                parse_map(keyword, line, slot.unwrap_or(MapSlot::Kd), lineno).map_err(err)?;
            match slot {
                Some(_) => {
                    if let Some(first) = current.maps.iter().find(|s| s.slot == spec.slot) {
                        return Err(err(format!(
                            "{keyword} is given twice for material \"{}\" (first at line {})",
                            m.name, first.line
                        )));
                    }
                    current.maps.push(spec);
                }
                None => *ignored.entry(keyword.to_string()).or_default() += 1,
            }
            continue;
        }
        if matches!(keyword, "Ka" | "Tf") && matches!(args.first(), Some(&"xyz" | &"spectral")) {
            // Valid MTL forms of colours radiant ignores anyway (checked loosely: a file name or
            // numbers follow).
            if args.len() < 2 {
                return Err(err(format!("{keyword} {} without a value", args[0])));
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

/// `keyword [options] file name`: the options of a texture statement and its file.
fn parse_map(
    keyword: &str,
    line: &str,
    slot: MapSlot,
    lineno: usize,
) -> std::result::Result<MapSpec, String> {
    // Words with their byte offsets, so the file name keeps its own spacing.
    let mut words = Vec::new();
    let mut rest = line;
    let mut offset = 0;
    while let Some(start) = rest.find(|c: char| !c.is_whitespace()) {
        let len = rest[start..]
            .find(char::is_whitespace)
            .unwrap_or(rest.len() - start);
        words.push((offset + start, &rest[start..start + len]));
        offset += start + len;
        rest = &rest[start + len..];
    }
    let mut spec = MapSpec {
        slot,
        file: String::new(),
        scale: Vec2::ONE,
        offset: Vec2::ZERO,
        clamp: false,
        channel: None,
        multiplier: 1.0,
        line: lineno,
    };
    let number = |w: &str, option: &str| {
        w.parse::<f64>()
            .ok()
            .and_then(finite_f32)
            .ok_or_else(|| format!("{keyword} {option}: \"{w}\" is not a finite number"))
    };
    let mut i = 1; // words[0] is the keyword
    while let Some(&(_, w)) = words.get(i) {
        if !w.starts_with('-') || w.len() < 2 || w[1..].parse::<f64>().is_ok() {
            break;
        }
        i += 1;
        let mut arg = |what: &str| {
            let a = words.get(i).map(|&(_, a)| a);
            i += 1;
            a.ok_or_else(|| format!("{keyword} {w}: missing {what}; expected {w} {what} file"))
        };
        match w {
            "-blendu" | "-blendv" | "-cc" | "-clamp" => {
                let on = match arg("on|off")? {
                    "on" => true,
                    "off" => false,
                    other => return Err(format!("{keyword} {w} {other}: expected on or off")),
                };
                if w == "-clamp" {
                    spec.clamp = on;
                }
            }
            "-bm" => spec.multiplier = number(arg("a multiplier")?, w)?,
            "-boost" | "-texres" => {
                number(arg("a number")?, w)?;
            }
            "-mm" => {
                number(arg("base gain")?, w)?;
                number(arg("base gain")?, w)?;
            }
            "-imfchan" => {
                spec.channel = Some(match arg("a channel")? {
                    "r" => Channel::R,
                    "g" => Channel::G,
                    "b" => Channel::B,
                    "m" => Channel::Alpha,
                    "l" | "z" => Channel::Luminance,
                    other => {
                        return Err(format!(
                            "{keyword} -imfchan {other}: expected one of r, g, b, m, l, z"
                        ))
                    }
                })
            }
            "-type" => {
                arg("a projection")?;
            }
            "-o" | "-s" | "-t" => {
                // One to three numbers: u [v [w]].
                let mut values = Vec::new();
                while values.len() < 3 {
                    match words.get(i).map(|&(_, a)| a.parse::<f64>()) {
                        Some(Ok(_)) => {
                            values.push(number(words[i].1, w)?);
                            i += 1;
                        }
                        _ => break,
                    }
                }
                let (u, v) = match values.as_slice() {
                    [] => {
                        return Err(format!(
                            "{keyword} {w}: expected u [v [w]] before the file name"
                        ))
                    }
                    [u] => (*u, if w == "-s" { 1.0 } else { 0.0 }),
                    [u, v, ..] => (*u, *v),
                };
                match w {
                    "-o" => spec.offset = Vec2::new(u, v),
                    "-s" => spec.scale = Vec2::new(u, v),
                    _ => {}
                }
            }
            other => {
                return Err(format!(
                    "{keyword}: unknown option \"{other}\"{}",
                    suggestion(
                        other,
                        &[
                            "-blendu", "-blendv", "-bm", "-boost", "-cc", "-clamp", "-imfchan",
                            "-mm", "-o", "-s", "-t", "-texres", "-type"
                        ]
                    )
                ))
            }
        }
    }
    match words.get(i) {
        Some(&(start, _)) => spec.file = line[start..].trim_end().replace('\\', "/"),
        None => return Err(format!("{keyword} without a file name")),
    }
    Ok(spec)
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
    fn texture_statements_take_options_and_file_names_with_spaces() {
        let m = parse(
            "newmtl a\r\nKd 0.8 0.8 0.8 # grey\r\n\
             map_Kd -s 2 3 1 -o 0.5 0.25 -clamp on -bm 1.0 my wood\\grain 2.png\r\n\
             map_d -imfchan m mask.tga\n",
        )
        .unwrap();
        let maps = &m[0].maps;
        assert_eq!(maps.len(), 2);
        assert_eq!(maps[0].slot, MapSlot::Kd);
        assert_eq!(maps[0].file, "my wood/grain 2.png");
        assert_eq!(maps[0].scale, Vec2::new(2.0, 3.0));
        assert_eq!(maps[0].offset, Vec2::new(0.5, 0.25));
        assert!(maps[0].clamp);
        assert_eq!(maps[0].line, 3);
        assert_eq!(
            (maps[1].slot, maps[1].channel),
            (MapSlot::D, Some(Channel::Alpha))
        );
        assert_eq!(m[0].params.kd, Vec3::splat(0.8));
        // The malformed ones still name the line and what was expected.
        for (text, needle) in [
            ("newmtl a\nmap_Kd\n", "m.mtl:2: map_Kd without a file name"),
            (
                "newmtl a\nmap_Kd -s\n",
                "m.mtl:2: map_Kd -s: expected u [v [w]]",
            ),
            (
                "newmtl a\nmap_Kd -clamp maybe t.png\n",
                "m.mtl:2: map_Kd -clamp maybe: expected on or off",
            ),
            (
                "newmtl a\nmap_Kd -bogus 1 t.png\n",
                "m.mtl:2: map_Kd: unknown option \"-bogus\"",
            ),
            (
                "newmtl a\nmap_Kd -bm x t.png\n",
                "m.mtl:2: map_Kd -bm: \"x\" is not a finite number",
            ),
            (
                "newmtl a\nmap_Kd a.png\nmap_Kd b.png\n",
                "m.mtl:3: map_Kd is given twice",
            ),
        ] {
            let e = parse(text).err().unwrap().to_string();
            assert!(e.starts_with(needle), "{e}");
        }
    }

    #[test]
    fn exporter_text_loads_bom_crlf_and_trailing_comments() {
        // The line that stopped the public Cornell box: `Ka 0.63 0.065 0.05 # Red`.
        let m = parse("\u{feff}# Blender MTL\r\nnewmtl red # the wall\r\nKa 0.63 0.065 0.05 # Red\r\nKd 0.63 0.065 0.05 # Red\r\nillum 2 # highlight\r\n")
            .unwrap();
        assert_eq!(m[0].params.name, "red");
        assert_eq!(m[0].params.kd, Vec3::new(0.63, 0.065, 0.05));
        assert_eq!(m[0].params.illum, 2);
        for illum in 0..=10 {
            let text = format!("newmtl a\nKd 0.4 0.4 0.4\nKs 0.5 0.5 0.5\nillum {illum}\n");
            let p = &parse(&text).unwrap()[0].params;
            let built = crate::material::Material::from_params(p);
            assert!(built.is_ok(), "illum {illum}: {built:?}");
        }
    }

    #[test]
    fn ignored_statements_are_counted_and_still_checked() {
        let mut ignored = BTreeMap::new();
        parse_mtl(
            Path::new("m.mtl"),
            "newmtl a\nKa 0 0 0\nmap_Ka a.png\nd 1\nTf xyz 1 1 1\nbump -bm 0.5 b.png\n",
            &mut ignored,
        )
        .unwrap();
        assert_eq!(ignored.get("Ka"), Some(&1));
        assert_eq!(ignored.get("map_Ka"), Some(&1));
        assert_eq!(ignored.get("Tf"), Some(&1));
        assert_eq!(ignored.get("bump"), Some(&1));
        let e = parse("newmtl a\nKa 0 x 0\n").err().unwrap().to_string();
        assert!(
            e.starts_with("m.mtl:2: Ka: \"x\" is not a finite number"),
            "{e}"
        );
    }
}
