//! Plots for the figures: log-log convergence plots and scatter plots of 2-D points, drawn with
//! `plotters`.
//!
//! Decision: every plot is drawn by one generic function over the drawing backend, twice: into
//! an SVG and into an RGB buffer encoded as PNG, both with title, axis labels, tick labels and
//! legend. The bitmap backend draws text through plotters' `ab_glyph` feature with DejaVu Sans,
//! embedded at build time from Debian's `fonts-dejavu-core` (see build.rs; licence notice in
//! [`PLOT_FONT_NOTICE`]), registered as "sans-serif" by [`ensure_plot_font`] before any plot is
//! drawn (the SVG backend measures its text with the same font). Left out: error bars (the
//! tables carry the numbers).

use super::write_png_rgb8;
use crate::error::{Error, Result};
use crate::sampling::SamplerKind;
use glam::Vec2;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// DejaVu Sans (TrueType), the font of every plot's text.
static PLOT_FONT: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/plot-font.ttf"));

/// The copyright and licence notice of the embedded plot font (DejaVu Sans: the Bitstream Vera
/// licence, DejaVu's changes in the public domain), which its licence asks copies to carry.
pub const PLOT_FONT_NOTICE: &str = include_str!(concat!(env!("OUT_DIR"), "/plot-font-notice.txt"));

/// Registers the embedded font as plotters' "sans-serif" (once per process).
///
/// # Errors
/// The embedded file is not a font plotters can read (a wrong `RADIANT_PLOT_FONT` at build time).
pub fn ensure_plot_font() -> Result<()> {
    static REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, PLOT_FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(Error::Settings(
            "the plot font embedded at build time is not a readable TrueType font".into(),
        ))
    }
}

/// One curve of a plot.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Line and marker colour.
    pub color: RGBColor,
    /// `(x, y)` points, both positive for log axes.
    pub points: Vec<(f64, f64)>,
}

/// The colour each sampler kind has in every plot: random red, jittered orange, halton green,
/// sobol blue, lattice purple.
pub fn kind_color(kind: SamplerKind) -> RGBColor {
    match kind {
        SamplerKind::Random => RGBColor(214, 39, 40),
        SamplerKind::Jittered => RGBColor(255, 127, 14),
        SamplerKind::Halton => RGBColor(44, 160, 44),
        SamplerKind::Sobol => RGBColor(31, 119, 180),
        SamplerKind::Lattice => RGBColor(148, 103, 189),
    }
}

/// Plot size in pixels.
const PLOT_SIZE: (u32, u32) = (800, 560);

/// Writes `<stem>.svg` and `<stem>.png`, both labelled, with `series` on log-log axes.
///
/// # Errors
/// No positive points, or a file cannot be written.
pub fn log_log_plot(
    stem: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<()> {
    ensure_plot_font()?;
    let svg_path = stem.with_extension("svg");
    let png_path = stem.with_extension("png");
    let positive = series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in positive {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if x0 > x1 {
        return Err(Error::Image {
            path: png_path,
            message: "nothing to plot: no positive points".into(),
        });
    }
    // Whole decades on y, a margin of a factor 1.5 on x, so the fitted lines are easy to read.
    let ranges = (
        x0 / 1.5,
        x1 * 1.5,
        10f64.powf(y0.log10().floor()),
        10f64.powf(y1.log10().ceil()),
    );
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, PLOT_SIZE).into_drawing_area();
        draw_log_log(&root, ranges, (title, x_label, y_label), series)
            .and_then(|_| root.present())
            .map_err(|e| plot_error(&svg_path, e))?;
    }
    std::fs::write(&svg_path, svg).map_err(|e| Error::io(&svg_path, "cannot write", e))?;
    let (w, h) = PLOT_SIZE;
    let mut buffer = vec![0u8; 3 * w as usize * h as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, PLOT_SIZE).into_drawing_area();
        draw_log_log(&root, ranges, (title, x_label, y_label), series)
            .and_then(|_| root.present())
            .map_err(|e| plot_error(&png_path, e))?;
    }
    write_png_rgb8(&png_path, w, h, &buffer)
}

/// A plotting error as an image error on `path`.
fn plot_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Ranges `(x0, x1, y0, y1)`, all positive.
type Ranges = (f64, f64, f64, f64);

/// Draws the plot with its `(title, x label, y label)`, ticks, grid and legend.
fn draw_log_log<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    (x0, x1, y0, y1): Ranges,
    (title, x_label, y_label): (&str, &str, &str),
    series: &[Series],
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(root)
        .margin(20)
        .caption(title, ("sans-serif", 20))
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .draw()?;
    for s in series {
        let color = s.color;
        let points: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|(x, y)| *x > 0.0 && *y > 0.0)
            .collect();
        chart
            .draw_series(LineSeries::new(points.clone(), color.stroke_width(2)))?
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color));
        chart.draw_series(points.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// Writes a PNG scatter plot (`size` × `size`, no text) of points in the unit disk: the unit
/// circle in grey, each point a dot of `color`.
///
/// # Errors
/// The file cannot be written.
pub fn disk_scatter_png(path: &Path, size: u32, points: &[Vec2], color: RGBColor) -> Result<()> {
    let mut buffer = vec![0u8; 3 * size as usize * size as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (size, size)).into_drawing_area();
        let draw = || -> std::result::Result<(), DrawingAreaErrorKind<_>> {
            root.fill(&WHITE)?;
            let mut chart = ChartBuilder::on(&root)
                .margin(6)
                .build_cartesian_2d(-1.02f64..1.02, -1.02f64..1.02)?;
            let circle: Vec<(f64, f64)> = (0..=256)
                .map(|i| {
                    let phi = i as f64 / 256.0 * std::f64::consts::TAU;
                    (phi.cos(), phi.sin())
                })
                .collect();
            chart.draw_series(LineSeries::new(circle, RGBColor(160, 160, 160)))?;
            chart.draw_series(
                points
                    .iter()
                    .map(|p| Circle::new((p.x as f64, p.y as f64), 2, color.filled())),
            )?;
            root.present()
        };
        draw().map_err(|e| plot_error(path, e))?;
    }
    write_png_rgb8(path, size, size, &buffer)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The PNG carries text: the same plot with another title differs in the title band (and
    /// only there, above the chart), and its axis labels darken the margins.
    #[test]
    fn png_plots_draw_their_title_and_labels() {
        let dir = std::env::temp_dir().join(format!("radiant-plot-text-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let series = [Series {
            label: "sobol".into(),
            color: RGBColor(0, 114, 178),
            points: vec![(1.0, 1.0), (16.0, 0.1), (256.0, 0.01)],
        }];
        let pixels = |title: &str, stem: &str| {
            let stem = dir.join(stem);
            log_log_plot(&stem, title, "samples", "error", &series).unwrap();
            let decoder = ::png::Decoder::new(std::io::BufReader::new(
                std::fs::File::open(stem.with_extension("png")).unwrap(),
            ));
            let mut reader = decoder.read_info().unwrap();
            let mut buf = vec![0; reader.output_buffer_size().unwrap()];
            reader.next_frame(&mut buf).unwrap();
            buf
        };
        let a = pixels("Convergence of the soft shadow", "a");
        let b = pixels("", "b");
        let row = 3 * PLOT_SIZE.0 as usize;
        let differing_rows: Vec<usize> = (0..PLOT_SIZE.1 as usize)
            .filter(|&y| a[y * row..(y + 1) * row] != b[y * row..(y + 1) * row])
            .collect();
        assert!(!differing_rows.is_empty(), "the title left no pixel");
        assert!(
            differing_rows.iter().all(|&y| y < 60),
            "the title changed rows {differing_rows:?}"
        );
        // Tick labels and the axis description: dark pixels left of the chart's frame (x < 90).
        let dark_in_margin = (0..PLOT_SIZE.1 as usize)
            .flat_map(|y| (0..90).map(move |x| (y * PLOT_SIZE.0 as usize + x) * 3))
            .filter(|&i| a[i].max(a[i + 1]).max(a[i + 2]) < 128)
            .count();
        assert!(
            dark_in_margin > 100,
            "{dark_in_margin} dark pixels left of the chart"
        );
        assert!(PLOT_FONT_NOTICE.contains("Bitstream"), "{PLOT_FONT_NOTICE}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
