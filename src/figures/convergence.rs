//! Convergence of irradiance estimates from a square area light, against closed forms.
//!
//! The integral: irradiance at a point x with normal n = +y below a square light of side 2a at
//! height h, facing down, with uniform radiance Le,
//!
//! `E(x) = ∫_A Le V(x, p) cos θ_x cos θ_p / |p − x|² dA(p)`,
//!
//! estimated from n points u_i of a sampler as `Ê = (1/n) Σ Le V cos θ_x / (P(light) p_ω)`, with
//! the real [`crate::light::Light::sample_li`] (uniform by area, converted to solid angle) on the light's two
//! triangles. The 2-D point is the path tracer's light-position pair (`bounce(0) +
//! LIGHT_POSITION`); the triangle is chosen by its first coordinate, remapped
//! ([`LightSet::sample`]'s third value), so the estimate stays a 2-D integral of the point set —
//! what pbrt does when it reuses a sample for the light choice.
//!
//! Two integrands:
//! - (a) `unoccluded`: V = 1, a smooth integrand. Closed form: Lambert's polygon formula
//!   `E = (Le/2) |Σ_i Θ_i n·unit(R_i × R_{i+1})|` ([`lambert_polygon_irradiance`]), which equals
//!   the parallel-rectangle form factor ([`parallel_rectangle_irradiance`], checked in a test).
//! - (b) `edge`: a half-plane blocker between x and the light, its edge at an angle to the
//!   light's sides (an edge aligned with the strata would flatter stratified points), so V jumps
//!   from 0 to 1 across a line in the light. Closed form: Lambert's formula over the light
//!   polygon clipped to the part x sees, the half-plane's edge projected from x onto the light's
//!   plane ([`Blocker::visible_part`]). Visibility is evaluated analytically (the blocker is
//!   a plane, the ray a segment), so the experiment isolates the point set from ray-tracing
//!   precision.
//!
//! RMSE at each n is over [`ConvergenceOptions::replicates`] independent randomisations: replicate
//! r is pixel (r, 0) of the film, so each has its own scramble, shift, PCG stream or (halton) its
//! own subsequence. n = 2^2 … 2^12, the first n samples of each pixel (the sequences are
//! extensible; `jittered` is re-planned with n strata for each n, as a render of n spp would be).
//!
//! Expected: random falls like n^−1/2; on the smooth (a) the quasi-random sets fall about like
//! n^−1 (lattices and Halton, log factors aside) or faster (Owen-scrambled nets, n^−3/2 for smooth
//! integrands); on (b) the discontinuity limits scrambled nets to about n^−3/4 (Owen 1997), still
//! never worse than random.

use super::plot::{log_log_plot, Series};
use super::{fit_log_log, markdown_table, rmse_about, sci, LogLogFit};
use crate::error::Result;
use crate::light::LightSet;
use crate::sampling::{dimensions as dim, Sampler, SamplerKind};
use glam::{DVec2, DVec3, Vec2, Vec3};
use std::fmt::Write as _;
use std::path::Path;

/// The two integrands of the study.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integrand {
    /// Nothing between the point and the light: smooth.
    Unoccluded,
    /// A half-plane blocker casts an edge across the light: discontinuous visibility.
    Edge,
}

impl Integrand {
    /// Both integrands.
    pub const ALL: [Integrand; 2] = [Integrand::Unoccluded, Integrand::Edge];

    /// Short name for tables and file names.
    pub fn name(self) -> &'static str {
        match self {
            Integrand::Unoccluded => "unoccluded",
            Integrand::Edge => "edge",
        }
    }
}

/// A blocking half-plane at height `height`: the points `q` with `q_xz · direction < offset`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Blocker {
    /// Height (y) of the blocking plane.
    pub height: f64,
    /// Unit normal of the edge line in the xz plane, pointing to the open side.
    pub direction: DVec2,
    /// The edge is the line `q_xz · direction = offset`.
    pub offset: f64,
}

impl Blocker {
    /// Whether the segment from `x` (below the blocker) to `p` (above it) passes through the
    /// blocking half-plane: with `s = (height − x_y)/(p_y − x_y)` the crossing is `x + s (p − x)`.
    pub fn blocks(&self, x: DVec3, p: DVec3) -> bool {
        let s = (self.height - x.y) / (p.y - x.y);
        if !(s > 0.0 && s < 1.0) {
            return false;
        }
        let q = x + s * (p - x);
        DVec2::new(q.x, q.z).dot(self.direction) < self.offset
    }

    /// The part of the planar `polygon` (at one height above the blocker) that `x` sees: the
    /// polygon clipped (Sutherland–Hodgman, one plane) by the edge projected from x onto the
    /// polygon's plane, `p_xz · direction ≥ (offset − (1 − s) x_xz · direction)/s` with
    /// `s = (height − x_y)/(p_y − x_y)`. Empty when nothing is seen.
    pub fn visible_part(&self, x: DVec3, polygon: &[DVec3]) -> Vec<DVec3> {
        let Some(first) = polygon.first() else {
            return Vec::new();
        };
        let s = (self.height - x.y) / (first.y - x.y);
        let x_d = DVec2::new(x.x, x.z).dot(self.direction);
        let threshold = (self.offset - (1.0 - s) * x_d) / s;
        let side = |p: DVec3| DVec2::new(p.x, p.z).dot(self.direction) - threshold;
        let mut out = Vec::with_capacity(polygon.len() + 1);
        for (i, &a) in polygon.iter().enumerate() {
            let b = polygon[(i + 1) % polygon.len()];
            let (sa, sb) = (side(a), side(b));
            if sa >= 0.0 {
                out.push(a);
            }
            if (sa >= 0.0) != (sb >= 0.0) {
                out.push(a + (b - a) * (sa / (sa - sb)));
            }
        }
        out
    }
}

/// Irradiance at `x` with unit normal `n` from a polygon of uniform radiance `le` wholly above
/// x's tangent plane, by Lambert's formula `E = (Le/2) |Σ_i Θ_i n·unit(R_i × R_{i+1})|` with
/// `R_i = v_i − x` and Θ_i the angle between R_i and R_{i+1}. 0 for fewer than three vertices.
pub fn lambert_polygon_irradiance(x: DVec3, n: DVec3, polygon: &[DVec3], le: f64) -> f64 {
    if polygon.len() < 3 {
        return 0.0;
    }
    let mut sum = 0.0;
    for (i, v) in polygon.iter().enumerate() {
        let r0 = (*v - x).normalize();
        let r1 = (polygon[(i + 1) % polygon.len()] - x).normalize();
        let cross = r0.cross(r1);
        let length = cross.length();
        if length > 0.0 {
            sum += r0.dot(r1).clamp(-1.0, 1.0).acos() * n.dot(cross / length);
        }
    }
    0.5 * le * sum.abs()
}

/// Irradiance at a point at distance `h` below a corner of a parallel `w × l` rectangle of
/// radiance `le`: `π Le F` with the point-to-rectangle form factor
/// `F = (1/2π) [A/√(1+A²) atan(B/√(1+A²)) + B/√(1+B²) atan(A/√(1+B²))]`, A = w/h, B = l/h.
/// Any parallel rectangle is a signed sum of four such corner rectangles.
pub fn parallel_rectangle_irradiance(w: f64, l: f64, h: f64, le: f64) -> f64 {
    let (a, b) = (w / h, l / h);
    let (sa, sb) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
    let form_factor =
        (a / sa * (b / sa).atan() + b / sb * (a / sb).atan()) / (2.0 * std::f64::consts::PI);
    std::f64::consts::PI * le * form_factor
}

/// The experiment's geometry: a square light, the receiving point, the blocker.
#[derive(Clone, Debug)]
pub struct SquareLightSetup {
    /// Light corners, counter-clockwise seen from below, at height `height`.
    pub corners: [DVec3; 4],
    /// The receiving point; its normal is +y.
    pub receiver: DVec3,
    /// Radiance of the light.
    pub le: f64,
    /// The light as the renderer builds it: two triangles, facing down.
    pub lights: LightSet,
    /// The blocker of the `edge` integrand.
    pub blocker: Blocker,
}

impl SquareLightSetup {
    /// A light of side 1 at height 1 (centred above the origin), the receiver at (0.15, 0, 0.1)
    /// (off-centre, so no symmetry cancels errors), a blocker at height 0.5 whose edge is turned
    /// 0.4 rad from the light's sides and crosses the light near its middle.
    pub fn standard() -> Option<SquareLightSetup> {
        let (a, h, le) = (0.5f64, 1.0f64, 1.0f64);
        let corners = [
            DVec3::new(-a, h, -a),
            DVec3::new(a, h, -a),
            DVec3::new(a, h, a),
            DVec3::new(-a, h, a),
        ];
        let positions: Vec<Vec3> = corners.iter().map(|c| c.as_vec3()).collect();
        // (p1 − p0) × (p2 − p0) points down for this winding: the light faces the receiver.
        let lights = LightSet::new(
            &positions,
            &[[0, 1, 2], [0, 2, 3]],
            |_| Vec3::splat(le as f32),
            &[],
            &[],
        )
        .ok()?;
        let angle = 0.4f64;
        Some(SquareLightSetup {
            corners,
            receiver: DVec3::new(0.15, 0.0, 0.1),
            le,
            lights,
            blocker: Blocker {
                height: 0.5,
                direction: DVec2::new(angle.cos(), angle.sin()),
                offset: 0.1,
            },
        })
    }

    /// The exact irradiance for `integrand`.
    pub fn closed_form(&self, integrand: Integrand) -> f64 {
        let polygon = match integrand {
            Integrand::Unoccluded => self.corners.to_vec(),
            Integrand::Edge => self.blocker.visible_part(self.receiver, &self.corners),
        };
        lambert_polygon_irradiance(self.receiver, DVec3::Y, &polygon, self.le)
    }

    /// The summand `Le V cos θ_x / (P(light) p_ω)` for the 2-D point `u`, for both integrands
    /// (same light sample): `[unoccluded, edge]`.
    pub fn summands(&self, u: Vec2) -> [f64; 2] {
        let x = self.receiver.as_vec3();
        let Some((index, pmf, u_remapped)) = self.lights.sample(u.x) else {
            return [0.0; 2];
        };
        let Some(light) = self.lights.lights().get(index) else {
            return [0.0; 2];
        };
        let Some(ls) = light.sample_li(x, Vec2::new(u_remapped, u.y)) else {
            return [0.0; 2];
        };
        let cos = ls.wi.dot(Vec3::Y).max(0.0) as f64;
        let denominator = pmf as f64 * ls.pdf as f64;
        // Also rejects NaN.
        if denominator.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return [0.0; 2];
        }
        let f = ls.value.x as f64 * cos / denominator;
        let visible = !self.blocker.blocks(self.receiver, ls.p.as_dvec3());
        [f, if visible { f } else { 0.0 }]
    }
}

/// Parameters of the study.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConvergenceOptions {
    /// Independent randomisations per n (film pixels (r, 0)).
    pub replicates: u32,
    /// Smallest and largest log2 n.
    pub log2_n: (u32, u32),
    /// Sampler seed.
    pub seed: u64,
}

impl Default for ConvergenceOptions {
    /// 32 replicates, n = 2^2 … 2^12, seed 0.
    fn default() -> Self {
        ConvergenceOptions {
            replicates: 32,
            log2_n: (2, 12),
            seed: 0,
        }
    }
}

/// RMSE against n for one sampler and integrand.
#[derive(Clone, Debug)]
pub struct ConvergenceCurve {
    /// The sampler.
    pub kind: SamplerKind,
    /// The integrand.
    pub integrand: Integrand,
    /// `(n, RMSE)` pairs, n ascending.
    pub points: Vec<(u32, f64)>,
    /// Fit of ln RMSE on ln n (`None` only for degenerate curves).
    pub fit: Option<LogLogFit>,
}

/// All curves of the study.
#[derive(Clone, Debug)]
pub struct ConvergenceStudy {
    /// Closed forms, `[unoccluded, edge]`.
    pub truth: [f64; 2],
    /// One curve per (sampler, integrand), samplers in [`SamplerKind::ALL`] order.
    pub curves: Vec<ConvergenceCurve>,
    /// The options used.
    pub options: ConvergenceOptions,
}

/// RMSE of the n-point estimates for every sampler kind, both integrands.
pub fn convergence_study(options: &ConvergenceOptions) -> ConvergenceStudy {
    let Some(setup) = SquareLightSetup::standard() else {
        // The standard light is a valid square; this branch is unreachable in practice.
        return ConvergenceStudy {
            truth: [0.0; 2],
            curves: Vec::new(),
            options: *options,
        };
    };
    let truth = Integrand::ALL.map(|i| setup.closed_form(i));
    let replicates = options.replicates.max(1);
    let mut curves = Vec::new();
    for &kind in SamplerKind::ALL {
        let mut points = [Vec::new(), Vec::new()];
        for log2_n in options.log2_n.0..=options.log2_n.1.min(31) {
            let n = 1u32 << log2_n;
            let sampler =
                Sampler::new(kind, options.seed, (replicates, 1)).with_samples_per_pixel(n);
            let estimates: Vec<[f64; 2]> = (0..replicates)
                .map(|r| {
                    let mut sum = [0.0f64; 2];
                    for i in 0..n {
                        let mut stream = sampler.pixel_sample(r, 0, i);
                        stream.seek(dim::bounce(0) + dim::LIGHT_POSITION);
                        let f = setup.summands(stream.next_2d());
                        sum[0] += f[0];
                        sum[1] += f[1];
                    }
                    sum.map(|s| s / n as f64)
                })
                .collect();
            for (j, curve) in points.iter_mut().enumerate() {
                let values: Vec<f64> = estimates.iter().map(|e| e[j]).collect();
                curve.push((n, rmse_about(&values, truth[j])));
            }
        }
        for (j, p) in points.into_iter().enumerate() {
            let xy: Vec<(f64, f64)> = p.iter().map(|&(n, e)| (n as f64, e)).collect();
            curves.push(ConvergenceCurve {
                kind,
                integrand: Integrand::ALL[j],
                fit: fit_log_log(&xy),
                points: p,
            });
        }
    }
    ConvergenceStudy {
        truth,
        curves,
        options: *options,
    }
}

impl ConvergenceStudy {
    /// The curve of `kind` on `integrand`.
    pub fn curve(&self, kind: SamplerKind, integrand: Integrand) -> Option<&ConvergenceCurve> {
        self.curves
            .iter()
            .find(|c| c.kind == kind && c.integrand == integrand)
    }

    /// `convergence-<integrand>.png` and `.svg` (both labelled), one log-log plot each.
    ///
    /// # Errors
    /// A file cannot be written.
    pub fn write_pictures(&self, out: &Path) -> Result<()> {
        for integrand in Integrand::ALL {
            let series: Vec<Series> = self
                .curves
                .iter()
                .filter(|c| c.integrand == integrand)
                .map(|c| Series {
                    label: format!(
                        "{} (slope {:.2})",
                        c.kind.name(),
                        c.fit.map_or(f64::NAN, |f| f.slope)
                    ),
                    color: super::plot::kind_color(c.kind),
                    points: c.points.iter().map(|&(n, e)| (n as f64, e)).collect(),
                })
                .collect();
            let title = format!(
                "irradiance from a square light, {}: RMSE vs n",
                integrand.name()
            );
            log_log_plot(
                &out.join(format!("convergence-{}", integrand.name())),
                &title,
                "n (samples)",
                "RMSE",
                &series,
            )?;
        }
        Ok(())
    }

    /// The RMSE tables with slopes, as markdown.
    pub fn markdown(&self) -> String {
        let mut s = String::from("## Convergence: irradiance from a square light\n\n");
        let _ = writeln!(
            s,
            "RMSE over {} randomisations (pixels) of the n-point estimate, against the closed form \
             (Lambert's polygon formula). Slope: least-squares fit of ln RMSE on ln n, ± its \
             standard error. Plots: `convergence-unoccluded.png`/`.svg`, \
             `convergence-edge.png`/`.svg` (PNG colours: random red, jittered orange, halton \
             green, sobol blue, lattice purple).\n",
            self.options.replicates
        );
        for (j, integrand) in Integrand::ALL.into_iter().enumerate() {
            let _ = writeln!(
                s,
                "({}) {}, E = {:.9}\n",
                ['a', 'b'][j],
                integrand.name(),
                self.truth[j]
            );
            let mut header = vec!["n".to_string()];
            header.extend(SamplerKind::ALL.iter().map(|k| k.name().to_string()));
            let curves: Vec<&ConvergenceCurve> = SamplerKind::ALL
                .iter()
                .filter_map(|&k| self.curve(k, integrand))
                .collect();
            let mut rows: Vec<Vec<String>> = Vec::new();
            if let Some(first) = curves.first() {
                for (i, &(n, _)) in first.points.iter().enumerate() {
                    let mut row = vec![n.to_string()];
                    row.extend(
                        curves
                            .iter()
                            .map(|c| c.points.get(i).map_or(String::new(), |p| sci(p.1))),
                    );
                    rows.push(row);
                }
            }
            let mut slope = vec!["slope".to_string()];
            slope.extend(curves.iter().map(|c| {
                c.fit.map_or(String::from("–"), |f| {
                    format!("{:.2} ± {:.2}", f.slope, f.slope_standard_error)
                })
            }));
            rows.push(slope);
            s.push_str(&markdown_table(&header, &rows));
            s.push('\n');
        }
        s
    }
}

#[cfg(test)]
mod tests;
