//! The sweep's plot: render time against image error, drawn with plotters into an RGB
//! buffer and written as a PNG.

use std::path::Path;

use super::sweep::ReportError;
use crate::render::film::metrics::ImageError;
use crate::render::scene::IntegratorKind;
use crate::render::sweep::{SweepResult, SweepRow};

/// The font of the plot's text, embedded so that no system font is needed
/// (assets/fonts/LICENSE-DejaVu.txt).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

pub(super) fn register_font() -> Result<(), ReportError> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE.get_or_init(|| plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, FONT).is_ok());
    if ok { Ok(()) } else { Err(ReportError::Font) }
}

/// Plot size in pixels.
pub const PLOT_SIZE: (u32, u32) = (960, 640);

/// Render time (x, log) against image error (y, log): RMSE and mean relative error of each
/// swept integrator (lightcuts solid blue/orange, mdlc dashed green/purple), points labelled
/// with their thresholds, brute marked. Returns 8-bit RGB, `PLOT_SIZE`.
pub fn plot(r: &SweepResult) -> Result<Vec<u8>, ReportError> {
    use plotters::prelude::*;
    draw_plot(|root| {
        let err = |e: &dyn std::fmt::Display| ReportError::Plot(e.to_string());

        let brute = r.brute();
        let times: Vec<f64> = r.rows.iter().map(|row| row.render_seconds).filter(|t| *t > 0.0 && t.is_finite()).collect();
        let errors: Vec<f64> = r.rows.iter().flat_map(|row| [row.image_error.rmse, row.image_error.mean_relative]).filter(|e| *e > 0.0 && e.is_finite()).collect();
        let (tmin, tmax) = times.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &t| (a.min(t), b.max(t)));
        let (tmin, tmax) = if times.is_empty() { (1e-3, 1.0) } else { (tmin / 1.6, tmax * 1.6) };
        let (emin, emax) = errors.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &e| (a.min(e), b.max(e)));
        let (emin, emax) = if errors.is_empty() { (1e-4, 1.0) } else { (emin / 2.0, emax * 2.0) };

        let caption = format!("{}: render time vs image error ({}x{}, {} spp, {} VPLs)", r.scene, r.width, r.height, r.spp, r.vpls);
        let y_desc = match r.reference_name {
            Some(_) => "error vs reference (log scale)",
            None => "error vs brute (log scale)",
        };
        let mut chart = log_log_chart(root, caption, (tmin, tmax), (emin, emax), ("render time (s, log scale)", y_desc))?;

        let red = RGBColor(200, 30, 30);
        let label_style = ("sans-serif", 14).into_font().color(&BLACK);
        type Metric = fn(&ImageError) -> f64;
        for &kind in &r.integrators {
            let mut rows: Vec<&SweepRow> = r.rows.iter().filter(|row| row.integrator == kind && row.error.is_some()).collect();
            rows.sort_by(|a, b| a.error.partial_cmp(&b.error).unwrap_or(std::cmp::Ordering::Equal));
            // mdlc: other colours, dashed lines, threshold labels on the left of its points.
            let mdlc = kind == IntegratorKind::Mdlc;
            let (rmse_colour, relative_colour) = if mdlc { (RGBColor(44, 160, 44), RGBColor(148, 103, 189)) } else { (RGBColor(31, 119, 180), RGBColor(230, 120, 20)) };
            let series: [(&str, RGBColor, Metric); 2] = [("RMSE", rmse_colour, |e| e.rmse), ("mean relative error", relative_colour, |e| e.mean_relative)];
            for (k, (name, colour, metric)) in series.into_iter().enumerate() {
                let pts: Vec<(f64, f64, String)> = rows.iter().map(|row| (row.render_seconds, metric(&row.image_error), row.label())).filter(|(t, e, _)| *t > 0.0 && *e > 0.0 && e.is_finite()).collect();
                let line = pts.iter().map(|(t, e, _)| (*t, *e));
                let drawn = if mdlc { chart.draw_series(DashedLineSeries::new(line, 10, 5, colour.stroke_width(2))) } else { chart.draw_series(LineSeries::new(line, colour.stroke_width(2))) };
                drawn.map_err(|e| err(&e))?.label(format!("{}: {name}", kind.name())).legend(move |(x, y)| {
                    // Dashed for mdlc; the same solid line twice otherwise.
                    let [(a0, b0), (a1, b1)] = if mdlc { [(0, 9), (15, 24)] } else { [(0, 24), (0, 24)] };
                    EmptyElement::at((x, y)) + PathElement::new(vec![(a0, 0), (b0, 0)], colour.stroke_width(2)) + PathElement::new(vec![(a1, 0), (b1, 0)], colour.stroke_width(2))
                });
                match (mdlc, k) {
                    (false, 0) => chart.draw_series(pts.iter().map(|(t, e, _)| Circle::new((*t, *e), 5, colour.filled()))),
                    (false, _) => chart.draw_series(pts.iter().map(|(t, e, _)| TriangleMarker::new((*t, *e), 6, colour.filled()))),
                    (true, 0) => chart.draw_series(pts.iter().map(|(t, e, _)| EmptyElement::at((*t, *e)) + Rectangle::new([(-5, -5), (5, 5)], colour.filled()))),
                    (true, _) => chart.draw_series(pts.iter().map(|(t, e, _)| TriangleMarker::new((*t, *e), 6, colour.stroke_width(2)))),
                }
                .map_err(|e| err(&e))?;
                let dy = if k == 0 { -20 } else { 6 };
                chart
                    .draw_series(pts.iter().map(|(t, e, l)| {
                        let text = format!("ε={l}");
                        // About 8 pixels a character at 14 px.
                        let dx = if mdlc { -9 - 8 * text.chars().count() as i32 } else { 7 };
                        EmptyElement::at((*t, *e)) + Text::new(text, (dx, dy), label_style.clone())
                    }))
                    .map_err(|e| err(&e))?;
            }
        }
        if let Some(b) = brute {
            let t = b.render_seconds;
            if t > 0.0 {
                chart
                    .draw_series(DashedLineSeries::new(vec![(t, emin), (t, emax)], 8, 6, red.stroke_width(2)))
                    .map_err(|e| err(&e))?
                    .label(match r.reference_name {
                        Some(_) => "brute (every VPL)",
                        None => "brute (every VPL; the reference, error 0)",
                    })
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], red.stroke_width(2)));
                let mut marks = Vec::new();
                for (metric, dy) in [(b.image_error.rmse, -20), (b.image_error.mean_relative, 6)] {
                    if metric > 0.0 && metric.is_finite() {
                        marks.push((metric, dy));
                    }
                }
                chart.draw_series(marks.iter().map(|(e, _)| Cross::new((t, *e), 7, red.stroke_width(3)))).map_err(|e| err(&e))?;
                chart
                    .draw_series(std::iter::once(EmptyElement::at((t, emax)) + Text::new(format!("brute {t:.2} s"), (-110, 8), ("sans-serif", 15).into_font().color(&red))))
                    .map_err(|e| err(&e))?;
            }
        }
        draw_legend(&mut chart, SeriesLabelPosition::LowerLeft)?;
        Ok(())
    })
}

/// A white `PLOT_SIZE` canvas with the embedded font for `draw`; returns its 8-bit RGB.
pub(super) fn draw_plot(draw: impl FnOnce(&plotters::drawing::DrawingArea<plotters::backend::BitMapBackend<'_>, plotters::coord::Shift>) -> Result<(), ReportError>) -> Result<Vec<u8>, ReportError> {
    use plotters::prelude::*;
    register_font()?;
    let (width, height) = PLOT_SIZE;
    let mut buf = vec![255u8; (width * height * 3) as usize];
    let err = |e: &dyn std::fmt::Display| ReportError::Plot(e.to_string());
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        draw(&root)?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(buf)
}

/// The chart both sweep plots draw on: log-scale time and error axes.
pub(super) type LogLogChart<'a, 'b> = plotters::chart::ChartContext<'a, plotters::backend::BitMapBackend<'b>, plotters::coord::cartesian::Cartesian2d<plotters::coord::combinators::LogCoord<f64>, plotters::coord::combinators::LogCoord<f64>>>;

/// A log-log chart on `root` over the ranges `x` and `y`, with its caption, axis names
/// (`desc`: x, y), ticks and light grid drawn.
pub(super) fn log_log_chart<'a, 'b>(root: &'a plotters::drawing::DrawingArea<plotters::backend::BitMapBackend<'b>, plotters::coord::Shift>, caption: String, x: (f64, f64), y: (f64, f64), desc: (&str, &str)) -> Result<LogLogChart<'a, 'b>, ReportError> {
    use plotters::prelude::*;
    let err = |e: &dyn std::fmt::Display| ReportError::Plot(e.to_string());
    let mut chart = ChartBuilder::on(root)
        .caption(caption, ("sans-serif", 20))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d((x.0..x.1).log_scale(), (y.0..y.1).log_scale())
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc(desc.0)
        .y_desc(desc.1)
        .x_labels(8)
        .x_label_formatter(&|v| short(*v))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| err(&e))?;
    Ok(chart)
}

/// The series' legend at `position`, on a light box.
pub(super) fn draw_legend<'a, 'b: 'a>(chart: &mut LogLogChart<'a, 'b>, position: plotters::chart::SeriesLabelPosition) -> Result<(), ReportError> {
    use plotters::prelude::*;
    chart
        .configure_series_labels()
        .position(position)
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(|e| ReportError::Plot(e.to_string()))
}

/// A tick label: three significant digits at most, no trailing zeros.
pub(super) fn short(v: f64) -> String {
    let digits = if v <= 0.0 { 0 } else { (2 - v.log10().floor() as i32).clamp(0, 9) as usize };
    let s = format!("{v:.digits$}");
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

/// The plot as a PNG, compressed hard (it goes into docs/).
pub fn write_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), ReportError> {
    let fail = |e: &dyn std::fmt::Display| ReportError::Write { path: path.to_path_buf(), why: e.to_string() };
    crate::output::write_atomically(path, |file| {
        let mut enc = png::Encoder::new(file, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Best);
        enc.set_filter(png::FilterType::Paeth);
        let mut w = enc.write_header().map_err(std::io::Error::other)?;
        w.write_image_data(rgb).map_err(std::io::Error::other)?;
        w.finish().map_err(std::io::Error::other)
    })
    .map_err(|e| fail(&e))
}
