//! scene.toml: the serde records, the conversion of toml's errors into `file:line` messages, and
//! the checks of what each value means.
//!
//! Parsing is done by serde with `deny_unknown_fields`; toml reports every error with a byte span,
//! which is turned into a line. Unknown keys are rewritten to name the section and the nearest
//! valid key. Values that need a range check are read as `toml::Spanned` so the check can name
//! their own line. Numbers are read as `f64` and narrowed afterwards, because serde would narrow
//! `1e300` to an `f32` infinity without complaint.

use super::text::{finite_f32, line_of_offset, suggestion, MAX_COORDINATE};
use super::{validate_resolution, RenderDefaults};
use crate::camera::{Camera, CameraDesc};
use crate::error::{Error, Result};
use crate::light::{PointLightDesc, SpotLightDesc};
use glam::Vec3;
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::Deserialize;
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// Film size when scene.toml has no `[film]` section: the Cornell box's 256×256.
pub(crate) const DEFAULT_RESOLUTION: (u32, u32) = (256, 256);

/// Keys of each section, for unknown-key messages. Must match the records below (a unit test
/// puts an unknown key into every section and checks the message names it).
const SECTIONS: &[(&str, &[&str])] = &[
    (
        "the top level",
        &["name", "camera", "film", "render", "mesh", "light"],
    ),
    ("[camera]", &["eye", "target", "up", "fov_y"]),
    ("[film]", &["resolution"]),
    (
        "[render]",
        &["spp", "seed", "integrator", "sampler", "max_depth"],
    ),
    ("[[mesh]]", &["file", "scale", "translate"]),
    (
        "[[light]]",
        &[
            "type",
            "position",
            "intensity",
            "target",
            "cone_angle",
            "falloff_start",
        ],
    ),
];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneToml {
    name: Option<Spanned<String>>,
    camera: Spanned<CameraToml>,
    film: Option<FilmToml>,
    render: Option<RenderToml>,
    #[serde(default)]
    mesh: Vec<Spanned<MeshToml>>,
    #[serde(default)]
    light: Vec<Spanned<LightToml>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraToml {
    eye: Spanned<[f64; 3]>,
    target: Spanned<[f64; 3]>,
    up: Option<Spanned<[f64; 3]>>,
    fov_y: Spanned<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FilmToml {
    resolution: Spanned<[u32; 2]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RenderToml {
    spp: Option<Spanned<u32>>,
    seed: Option<u64>,
    integrator: Option<Spanned<String>>,
    sampler: Option<Spanned<String>>,
    max_depth: Option<u32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MeshToml {
    file: Spanned<String>,
    scale: Option<Spanned<Scale>>,
    translate: Option<Spanned<[f64; 3]>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LightToml {
    #[serde(rename = "type")]
    kind: Spanned<String>,
    position: Spanned<[f64; 3]>,
    intensity: Spanned<[f64; 3]>,
    target: Option<Spanned<[f64; 3]>>,
    cone_angle: Option<Spanned<f64>>,
    falloff_start: Option<Spanned<f64>>,
}

/// `scale = 2` or `scale = [1, 2, 3]`.
struct Scale([f64; 3]);

impl<'de> Deserialize<'de> for Scale {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct ScaleVisitor;
        impl<'de> Visitor<'de> for ScaleVisitor {
            type Value = Scale;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or an array of three numbers")
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<Scale, E> {
                Ok(Scale([x; 3]))
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<Scale, E> {
                Ok(Scale([x as f64; 3]))
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> Result<Scale, E> {
                Ok(Scale([x as f64; 3]))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Scale, A::Error> {
                let mut s = [0.0; 3];
                for (i, slot) in s.iter_mut().enumerate() {
                    *slot = seq
                        .next_element()?
                        .ok_or_else(|| de::Error::invalid_length(i, &self))?;
                }
                if seq.next_element::<f64>()?.is_some() {
                    return Err(de::Error::invalid_length(4, &self));
                }
                Ok(Scale(s))
            }
        }
        d.deserialize_any(ScaleVisitor)
    }
}

/// One `[[mesh]]` entry, checked.
#[derive(Clone, Debug)]
pub(crate) struct MeshEntry {
    /// OBJ path relative to the scene folder.
    pub file: PathBuf,
    /// Per-axis scale (non-zero, finite).
    pub scale: Vec3,
    /// Translation applied after scaling.
    pub translate: Vec3,
    /// Line of the entry's `file` key, for errors about the mesh as a whole.
    pub line: usize,
}

/// scene.toml, parsed and checked; geometry not yet read.
#[derive(Clone, Debug)]
pub(crate) struct SceneDescription {
    pub name: Option<String>,
    pub camera: CameraDesc,
    pub resolution: (u32, u32),
    pub render: RenderDefaults,
    pub meshes: Vec<MeshEntry>,
    pub point_lights: Vec<PointLightDesc>,
    pub spot_lights: Vec<SpotLightDesc>,
}

/// Errors located in one text.
struct Source<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Source<'_> {
    fn line(&self, span: &Range<usize>) -> usize {
        line_of_offset(self.text, span.start)
    }

    fn error(&self, span: &Range<usize>, message: impl Into<String>) -> Error {
        Error::parse(self.path, Some(self.line(span)), message)
    }

    /// A vector of finite coordinates, each at most [`MAX_COORDINATE`] in magnitude.
    fn point(&self, v: &Spanned<[f64; 3]>, key: &str) -> Result<Vec3> {
        let mut out = [0.0f32; 3];
        for (o, &x) in out.iter_mut().zip(v.get_ref()) {
            *o = finite_f32(x)
                .filter(|_| x.abs() <= MAX_COORDINATE)
                .ok_or_else(|| {
                    self.error(
                        &v.span(),
                        format!(
                            "{key} = {:?}: expected finite numbers of magnitude at most 1e18",
                            v.get_ref()
                        ),
                    )
                })?;
        }
        Ok(Vec3::from(out))
    }

    /// A colour or intensity: finite, non-negative components.
    fn non_negative(&self, v: &Spanned<[f64; 3]>, key: &str) -> Result<Vec3> {
        let c = self.point(v, key)?;
        if c.min_element() < 0.0 {
            return Err(self.error(
                &v.span(),
                format!("{key} = {:?}: components must not be negative", v.get_ref()),
            ));
        }
        Ok(c)
    }

    /// An angle in degrees in the open interval (lo, hi).
    fn angle(&self, v: &Spanned<f64>, key: &str, lo: f64, hi: f64) -> Result<f32> {
        let x = *v.get_ref();
        if !(x > lo && x < hi) {
            return Err(self.error(
                &v.span(),
                format!("{key} = {x} degrees; expected a value in ({lo}, {hi})"),
            ));
        }
        Ok(x as f32)
    }
}

/// Parses and checks the text of a scene.toml named `path`.
pub(crate) fn parse_scene_toml(path: &Path, text: &str) -> Result<SceneDescription> {
    let src = Source { path, text };
    let raw: SceneToml = toml::from_str(text).map_err(|e| toml_error(path, text, &e))?;

    let name = match raw.name {
        Some(n) if n.get_ref().trim().is_empty() => {
            return Err(src.error(&n.span(), "name is empty; expected a scene name"));
        }
        n => n.map(|n| n.into_inner()),
    };

    let resolution = match &raw.film {
        Some(film) => {
            let [w, h] = *film.resolution.get_ref();
            validate_resolution(w, h).map_err(|e| match e {
                Error::Settings(msg) => src.error(&film.resolution.span(), msg),
                other => other,
            })?;
            (w, h)
        }
        None => DEFAULT_RESOLUTION,
    };

    let cam_span = raw.camera.span();
    let cam = raw.camera.into_inner();
    let camera = CameraDesc {
        eye: src.point(&cam.eye, "eye")?,
        target: src.point(&cam.target, "target")?,
        up: match &cam.up {
            Some(up) => src.point(up, "up")?,
            None => Vec3::Y,
        },
        fov_y_degrees: src.angle(&cam.fov_y, "fov_y", 0.0, 180.0)?,
    };
    // The relations between the vectors (eye ≠ target, up not along the view) are the camera's
    // own checks; report them at the [camera] section.
    Camera::new(&camera, resolution.0, resolution.1).map_err(|e| match e {
        Error::Settings(msg) => src.error(&cam_span, format!("in [camera]: {msg}")),
        other => other,
    })?;

    let render = match raw.render {
        Some(r) => {
            if let Some(spp) = &r.spp {
                if *spp.get_ref() == 0 {
                    return Err(
                        src.error(&spp.span(), "spp = 0; expected at least 1 sample per pixel")
                    );
                }
            }
            for (key, s) in [("integrator", &r.integrator), ("sampler", &r.sampler)] {
                if let Some(s) = s {
                    if s.get_ref().trim().is_empty() {
                        return Err(
                            src.error(&s.span(), format!("{key} is empty; expected a name"))
                        );
                    }
                }
            }
            RenderDefaults {
                spp: r.spp.map(|s| s.into_inner()),
                seed: r.seed,
                integrator: r.integrator.map(|s| s.into_inner()),
                sampler: r.sampler.map(|s| s.into_inner()),
                max_depth: r.max_depth,
            }
        }
        None => RenderDefaults::default(),
    };

    let mut meshes = Vec::with_capacity(raw.mesh.len());
    for m in &raw.mesh {
        let m = m.get_ref();
        if m.file.get_ref().trim().is_empty() {
            return Err(src.error(&m.file.span(), "file is empty; expected an OBJ file name"));
        }
        let scale = match &m.scale {
            Some(s) => {
                let v = s.get_ref().0;
                let ok = v.iter().all(|&x| {
                    x != 0.0 && x.abs() <= MAX_COORDINATE && finite_f32(x).is_some_and(|y| y != 0.0)
                });
                if !ok {
                    return Err(src.error(
                        &s.span(),
                        format!("scale = {v:?}: expected finite, non-zero factors"),
                    ));
                }
                Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32)
            }
            None => Vec3::ONE,
        };
        let translate = match &m.translate {
            Some(t) => src.point(t, "translate")?,
            None => Vec3::ZERO,
        };
        meshes.push(MeshEntry {
            file: PathBuf::from(m.file.get_ref()),
            scale,
            translate,
            line: src.line(&m.file.span()),
        });
    }

    let mut point_lights = Vec::new();
    let mut spot_lights = Vec::new();
    for l in &raw.light {
        let l = l.get_ref();
        let position = src.point(&l.position, "position")?;
        let intensity = src.non_negative(&l.intensity, "intensity")?;
        match l.kind.get_ref().as_str() {
            "point" => {
                let spot_only = [
                    ("target", l.target.as_ref().map(|t| t.span())),
                    ("cone_angle", l.cone_angle.as_ref().map(|t| t.span())),
                    ("falloff_start", l.falloff_start.as_ref().map(|t| t.span())),
                ];
                if let Some((key, Some(span))) = spot_only.iter().find(|(_, s)| s.is_some()) {
                    return Err(src.error(
                        span,
                        format!("key \"{key}\" applies only to spot lights; this light has type = \"point\""),
                    ));
                }
                point_lights.push(PointLightDesc {
                    position,
                    intensity,
                });
            }
            "spot" => {
                let missing = |key: &str| {
                    src.error(
                        &l.kind.span(),
                        format!("missing required key \"{key}\" in [[light]] of type \"spot\""),
                    )
                };
                let target_v = l.target.as_ref().ok_or_else(|| missing("target"))?;
                let target = src.point(target_v, "target")?;
                if target == position {
                    return Err(src.error(
                        &target_v.span(),
                        "spot light target equals its position; expected a direction to aim at",
                    ));
                }
                let cone = l.cone_angle.as_ref().ok_or_else(|| missing("cone_angle"))?;
                let cone_angle_degrees = src.angle(cone, "cone_angle", 0.0, 180.0)?;
                let falloff_start_degrees = match &l.falloff_start {
                    Some(f) => {
                        let x = *f.get_ref();
                        if !(x >= 0.0 && x <= *cone.get_ref()) {
                            return Err(src.error(
                                &f.span(),
                                format!(
                                    "falloff_start = {x} degrees; expected a value in [0, cone_angle = {}]",
                                    cone.get_ref()
                                ),
                            ));
                        }
                        x as f32
                    }
                    None => cone_angle_degrees,
                };
                spot_lights.push(SpotLightDesc {
                    position,
                    target,
                    intensity,
                    cone_angle_degrees,
                    falloff_start_degrees,
                });
            }
            other => {
                return Err(src.error(
                    &l.kind.span(),
                    format!(
                        "unknown light type \"{other}\"{}",
                        suggestion(other, &["point", "spot"])
                    ),
                ));
            }
        }
    }

    Ok(SceneDescription {
        name,
        camera,
        resolution,
        render,
        meshes,
        point_lights,
        spot_lights,
    })
}

/// The words between backticks in `s` (serde's way of quoting names).
fn backticked(s: &str) -> Vec<&str> {
    s.split('`').skip(1).step_by(2).collect()
}

/// The key whose value starts at `offset`: the identifier before the nearest `=` to its left.
fn key_before(text: &str, offset: usize) -> Option<&str> {
    let before = text.get(..offset.min(text.len()))?;
    let eq = before.rfind('=')?;
    let head = before[..eq].trim_end();
    let start = head
        .char_indices()
        .rev()
        .find(|&(_, c)| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
        .map_or(0, |(i, c)| i + c.len_utf8());
    let key = &head[start..];
    (!key.is_empty()).then_some(key)
}

/// toml's error, as `file:line: message` with section names and suggestions.
fn toml_error(path: &Path, text: &str, e: &toml::de::Error) -> Error {
    let span = e.span();
    let line = span.as_ref().map(|s| line_of_offset(text, s.start));
    let msg = e.message().trim();
    let names = backticked(msg);

    let message =
        if let (Some(rest), Some(&key)) = (msg.strip_prefix("unknown field"), names.first()) {
            let candidates: Vec<&str> = backticked(rest).into_iter().skip(1).collect();
            let section = SECTIONS
                .iter()
                .find(|(_, keys)| {
                    keys.len() == candidates.len() && keys.iter().all(|k| candidates.contains(k))
                })
                .map_or("this table", |(name, _)| name);
            format!(
                "unknown key \"{key}\" in {section}{}",
                suggestion(key, &candidates)
            )
        } else if let (true, Some(&key)) = (msg.starts_with("missing field"), names.first()) {
            match SECTIONS.iter().find(|(_, keys)| keys.contains(&key)) {
                Some((name, _)) if *name == "the top level" => {
                    format!("missing required section [{key}]")
                }
                Some((name, _)) => format!("missing required key \"{key}\" in {name}"),
                None => format!("missing required key \"{key}\""),
            }
        } else {
            // Type errors point at the value: name the key it belongs to. serde names Rust types;
            // say what a scene author writes instead.
            let plain = msg
                .replace("expected f64", "expected a number")
                .replace("expected u32", "expected a non-negative integer below 2^32")
                .replace("expected u64", "expected a non-negative integer")
                .replace("expected a string", "expected a quoted string");
            match span.as_ref().and_then(|s| key_before(text, s.start)) {
                Some(key) if !msg.contains("expected `") => format!("key \"{key}\": {plain}"),
                _ => plain,
            }
        };
    Error::parse(path, line, message)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "[camera]\neye = [0, 0, -5]\ntarget = [0, 0, 0]\nfov_y = 40\n";

    fn err(text: &str) -> String {
        parse_scene_toml(Path::new("s.toml"), text)
            .map(|_| ())
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn minimal_scene_takes_documented_defaults() {
        let d = parse_scene_toml(Path::new("s.toml"), GOOD).unwrap();
        assert_eq!(d.resolution, DEFAULT_RESOLUTION);
        assert_eq!(d.camera.up, Vec3::Y);
        assert!(d.meshes.is_empty() && d.point_lights.is_empty());
    }

    #[test]
    fn unknown_key_in_every_section_names_the_section() {
        let cases = [
            (
                "zzz_unknown = 1\n[camera]\neye = [0, 0, -5]\ntarget = [0, 0, 0]\nfov_y = 40\n",
                "the top level",
                1,
            ),
            (
                "[camera]\neye = [0, 0, -5]\ntarget = [0, 0, 0]\nfov_y = 40\nzzz_unknown = 1\n",
                "[camera]",
                5,
            ),
            (
                "[film]\nresolution = [2, 2]\nzzz_unknown = 1\n",
                "[film]",
                3,
            ),
            ("[render]\nzzz_unknown = 1\n", "[render]", 2),
            (
                "[[mesh]]\nfile = \"a.obj\"\nzzz_unknown = 1\n",
                "[[mesh]]",
                3,
            ),
            (
                "[[light]]\ntype = \"point\"\nzzz_unknown = 1\n",
                "[[light]]",
                3,
            ),
        ];
        for (extra, section, line) in cases {
            let text = if extra.starts_with("zzz") || extra.starts_with("[camera]") {
                extra.to_string()
            } else {
                format!("{extra}{GOOD}")
            };
            let e = err(&text);
            assert!(
                e.starts_with(&format!(
                    "s.toml:{line}: unknown key \"zzz_unknown\" in {section}"
                )),
                "{e}"
            );
        }
    }

    #[test]
    fn key_before_handles_non_ascii_text() {
        assert_eq!(key_before("é = 1", 4), None);
        assert_eq!(key_before("[a]\nxé_k = 1", 13), Some("_k"));
        assert_eq!(key_before("éfov_y = 1", 10), Some("fov_y"));
        let e = err("[camera]\néye = [0, 0, -5]\n");
        assert!(e.starts_with("s.toml:2:"), "{e}");
    }

    #[test]
    fn typo_gets_the_nearest_key() {
        let e = err("[camera]\neye = [0, 0, -5]\ntarget = [0, 0, 0]\nfovy = 40\n");
        assert_eq!(
            e,
            "s.toml:4: unknown key \"fovy\" in [camera]; did you mean \"fov_y\"?"
        );
    }

    #[test]
    fn overflowing_numbers_are_refused_not_turned_into_infinity() {
        let e = err("[camera]\neye = [0, 0, 1e300]\ntarget = [0, 0, 0]\nfov_y = 40\n");
        assert!(e.starts_with("s.toml:2: eye = "), "{e}");
    }

    #[test]
    fn scale_accepts_a_number_or_three() {
        let base = format!("{GOOD}[[mesh]]\nfile = \"a.obj\"\n");
        let d = parse_scene_toml(Path::new("s.toml"), &format!("{base}scale = 2\n")).unwrap();
        assert_eq!(d.meshes[0].scale, Vec3::splat(2.0));
        let d = parse_scene_toml(
            Path::new("s.toml"),
            &format!("{base}scale = [1, 2.5, -3]\n"),
        )
        .unwrap();
        assert_eq!(d.meshes[0].scale, Vec3::new(1.0, 2.5, -3.0));
        let e = err(&format!("{base}scale = [1, 2]\n"));
        assert!(
            e.starts_with("s.toml:7:") && e.contains("three numbers"),
            "{e}"
        );
        let e = err(&format!("{base}scale = 0\n"));
        assert!(e.starts_with("s.toml:7: scale"), "{e}");
    }
}
