//! Log-log plots of error against render time, one line per method (plotters).
//!
//! The SVG and the PNG carry the same figure: title, axis labels, tick labels, legend. The PNG's
//! text is drawn with the font embedded at build time ([`crate::figures::plot::ensure_plot_font`]).

use super::run::{Curve, Metric};
use crate::error::{Error, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Line colours in method order (Okabe–Ito, distinguishable with colour-blindness), repeated.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

/// The colour of method number `i`.
pub fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Axis ranges enclosing every positive, finite point with a margin; a unit decade when there is
/// none (all snapshots failed), so the frame still draws.
fn ranges(curves: &[Curve], metric: Metric) -> ((f64, f64), (f64, f64)) {
    let pts: Vec<(f64, f64)> = curves
        .iter()
        .flat_map(|c| c.points(metric))
        .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0 && *y > 0.0)
        .collect();
    if pts.is_empty() {
        return ((1.0, 10.0), (1.0, 10.0));
    }
    let fold = |f: fn(&(f64, f64)) -> f64| {
        pts.iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    };
    let (x0, x1) = fold(|p| p.0);
    let (y0, y1) = fold(|p| p.1);
    ((x0 / 1.25, x1 * 1.25), (y0 / 1.5, y1 * 1.5))
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    curves: &[Curve],
    metric: Metric,
) -> std::result::Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let ((x0, x1), (y0, y1)) = ranges(curves, metric);
    let mut chart = ChartBuilder::on(root)
        .margin(12)
        .caption(
            format!("{} against render time", metric.title()),
            ("sans-serif", 18),
        )
        .x_label_area_size(42)
        .y_label_area_size(72)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(e)?;
    chart
        .configure_mesh()
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .x_desc("render time [s]")
        .y_desc(metric.name())
        .x_label_formatter(&|v| format!("{v:.3}"))
        .y_label_formatter(&|v| format!("{v:.1e}"))
        .draw()
        .map_err(e)?;
    chart
        .plotting_area()
        .draw(&Rectangle::new(
            [(x0, y0), (x1, y1)],
            ShapeStyle::from(&BLACK).stroke_width(1),
        ))
        .map_err(e)?;
    for (i, curve) in curves.iter().enumerate() {
        let c = colour(i);
        let pts: Vec<(f64, f64)> = curve
            .points(metric)
            .into_iter()
            .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0 && *y > 0.0)
            .collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
            .map_err(e)?
            .label(curve.method.label())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))
            .map_err(e)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    root.present().map_err(e)
}

/// The plot of `metric` for `curves` as an SVG document.
///
/// # Errors
/// Drawing fails (not expected for finite input).
pub fn svg(curves: &[Curve], metric: Metric, size: (u32, u32)) -> Result<String> {
    crate::figures::plot::ensure_plot_font()?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        draw(&root, curves, metric)
            .map_err(|m| Error::Settings(format!("cannot draw the {} plot: {m}", metric.name())))?;
    }
    Ok(out)
}

/// The plot of `metric` for `curves` as 8-bit RGB pixels, row-major, with the SVG's text.
///
/// # Errors
/// Drawing fails (not expected for finite input).
pub fn rgb(curves: &[Curve], metric: Metric, size: (u32, u32)) -> Result<Vec<u8>> {
    crate::figures::plot::ensure_plot_font()?;
    let mut buf = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        draw(&root, curves, metric)
            .map_err(|m| Error::Settings(format!("cannot draw the {} plot: {m}", metric.name())))?;
    }
    Ok(buf)
}

/// [`rgb`] encoded as a PNG file's bytes.
///
/// # Errors
/// Drawing or encoding fails.
pub fn png(curves: &[Curve], metric: Metric, size: (u32, u32)) -> Result<Vec<u8>> {
    let pixels = rgb(curves, metric, size)?;
    let mut bytes = Vec::new();
    let mut encode = || -> std::result::Result<(), ::png::EncodingError> {
        let mut enc = ::png::Encoder::new(&mut bytes, size.0, size.1);
        enc.set_color(::png::ColorType::Rgb);
        enc.set_depth(::png::BitDepth::Eight);
        let mut w = enc.write_header()?;
        w.write_image_data(&pixels)?;
        w.finish()
    };
    encode().map_err(|e| Error::Settings(format!("cannot encode the plot as PNG: {e}")))?;
    Ok(bytes)
}
