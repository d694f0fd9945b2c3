//! The convergence sweep's report ([`crate::render::sweep::convergence`]): `sweep.md` (what
//! was measured, then the table), `sweep.csv` and `sweep.png` (time against RMSE, the swept
//! integrator beside the path tracer at equal time).

use std::path::Path;

use super::plot::{draw_legend, draw_plot, log_log_chart};
use super::sweep::ReportError;
use crate::render::scene::IntegratorKind;
use crate::render::sweep::convergence::{ConvergenceResult, ConvergenceRow};

fn sci(v: f64) -> String {
    if v == 0.0 { "0".into() } else { format!("{v:.3e}") }
}

fn percent(v: f64) -> String {
    format!("{:.2}%", 100.0 * v)
}

/// The relative shift of the image's mean luminance-like value: the mean of the three
/// channels' relative mean differences.
fn mean_shift(row: &ConvergenceRow) -> f64 {
    row.image_error.mean_difference.iter().sum::<f64>() / 3.0
}

/// The table alone (GitHub Markdown).
pub fn markdown_table(r: &ConvergenceResult) -> String {
    let b = r.block;
    let mut s = format!(
        "| integrator | setting | spp | time (s) | RMSE | net RMSE | mean relative error | % pixels > {}% | mean shift | {b}x{b}-block rel. error, mean | max | path time for this RMSE / time |\n|---|---|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|\n",
        100.0 * r.threshold
    );
    for row in &r.rows {
        let e = &row.image_error;
        s += &format!(
            "| {} | {} | {} | {:.3} | {} | {} | {} | {:.2} | {:+.2}% | {} | {} | {} |\n",
            row.integrator.name(),
            row.setting,
            row.spp,
            row.total_seconds,
            sci(e.rmse),
            sci(row.net_rmse),
            percent(e.mean_relative),
            100.0 * e.fraction_above,
            100.0 * mean_shift(row),
            percent(row.blocks.mean_relative),
            percent(row.blocks.max_relative),
            row.equal_error_speedup.map_or_else(|| "—".to_string(), |v| format!("{v:.2}×")),
        );
    }
    s
}

/// The report: what was rendered and how it was measured, then the table.
pub fn markdown(r: &ConvergenceResult) -> String {
    let name = r.integrator.name();
    let mut s = format!("# {name}: accuracy against time over `{}`, beside the path tracer: {}\n\n", r.key, r.scene);
    if let Some(c) = &r.command {
        s += &format!("```\n{c}\n```\n\n");
    }
    s += &format!("- {}x{} pixels; {name} at {} spp; {} render thread{}.\n", r.width, r.height, r.spp, r.threads, if r.threads == 1 { "" } else { "s" });
    s += &format!("- Reference: {}.{}\n", r.reference_name, match r.reference_noise {
        Some(n) => format!(" Its own noise, from the difference of its halves, is {} RMS; the net RMSE takes it out (`sqrt(RMSE² - noise²)`), and the equal-error column uses the net RMSE.", sci(n)),
        None => " Its own noise is not known: the net RMSE is the RMSE.".to_string(),
    });
    s += &format!(
        "- Times: the whole job (every phase of the render: photon tracing, map building, bound compilation, rendering){}, after a discarded warm-up render of a small crop with each integrator.\n",
        if r.repeat > 1 { format!(", the fastest of {} runs", r.repeat) } else { String::new() }
    );
    if let Some(per_spp) = r.path_seconds_per_spp {
        s += &format!(
            "- Each {name} row is followed by the path tracer at equal time: its samples per pixel are the row's time over path's time per sample (first from a pilot render, {per_spp:.4} s; then from the path render before; a render more than 10% off the row's time is redone once with the spp corrected). The last column is how much longer path would need to reach the row's net RMSE, from path's `1/sqrt(time)` convergence: `T_path (RMSE_path / RMSE)² / T`; above 1, {name} is faster at equal error.\n"
        );
    }
    s += &format!(
        "- Errors against the reference: RMSE over pixels and channels; relative luminance error per pixel where the reference exceeds {}, and the share of pixels above {}; mean shift: the relative difference of the image means; block error: relative luminance error of {b}x{b}-pixel block means, which averages pixel noise out and shows bias.\n\n",
        r.floor,
        r.threshold,
        b = r.block
    );
    s += &markdown_table(r);
    s
}

/// One line per render; `equal_error_speedup` is empty on path rows.
pub fn csv(r: &ConvergenceResult) -> String {
    let mut s = String::from("integrator,setting,spp,total_seconds,rmse,net_rmse,mean_relative_error,fraction_above_threshold,mean_shift,block_mean_relative_error,block_max_relative_error,equal_error_speedup,threshold,block\n");
    for row in &r.rows {
        let e = &row.image_error;
        s += &format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            row.integrator.name(),
            row.setting,
            row.spp,
            row.total_seconds,
            e.rmse,
            row.net_rmse,
            e.mean_relative,
            e.fraction_above,
            mean_shift(row),
            row.blocks.mean_relative,
            row.blocks.max_relative,
            row.equal_error_speedup.map_or(String::new(), |v| v.to_string()),
            r.threshold,
            r.block
        );
    }
    s
}

/// Time (x, log) against RMSE (y, log): the swept integrator's rows and path's, each point
/// labelled with its setting. Returns 8-bit RGB, `PLOT_SIZE`.
pub fn plot(r: &ConvergenceResult) -> Result<Vec<u8>, ReportError> {
    use plotters::prelude::*;
    draw_plot(|root| {
        let err = |e: &dyn std::fmt::Display| ReportError::Plot(e.to_string());
        let points = |kind: IntegratorKind| -> Vec<(f64, f64, String)> {
            let label = |row: &ConvergenceRow| row.setting.rsplit('=').next().unwrap_or("").to_string();
            r.rows.iter().filter(|row| row.integrator == kind).map(|row| (row.total_seconds, row.net_rmse, label(row))).filter(|(t, e, _)| *t > 0.0 && *e > 0.0 && e.is_finite()).collect()
        };
        let swept = points(r.integrator);
        let path = if r.integrator == IntegratorKind::Path { Vec::new() } else { points(IntegratorKind::Path) };
        let all: Vec<&(f64, f64, String)> = swept.iter().chain(&path).collect();
        let range = |f: fn(&(f64, f64, String)) -> f64, pad: f64| match all.iter().map(|p| f(p)).fold(None, |m: Option<(f64, f64)>, v| Some(m.map_or((v, v), |(a, b)| (a.min(v), b.max(v))))) {
            Some((a, b)) => (a / pad, b * pad),
            None => (1e-3, 1.0),
        };
        let (tmin, tmax) = range(|p| p.0, 1.6);
        let (emin, emax) = range(|p| p.1, 2.0);
        let caption = format!("{}: time vs net RMSE, {} over {} beside path ({}x{})", r.scene, r.integrator.name(), r.key, r.width, r.height);
        let mut chart = log_log_chart(root, caption, (tmin, tmax), (emin, emax), ("time (s, log scale)", "net RMSE vs reference (log scale)"))?;
        let label_style = ("sans-serif", 14).into_font().color(&BLACK);
        let swept_name = format!("{}: {}", r.integrator.name(), r.key);
        for (pts, colour, name, dy) in [(&swept, RGBColor(31, 119, 180), swept_name, -20), (&path, RGBColor(200, 30, 30), "path at equal time: spp".to_string(), 6)] {
            if pts.is_empty() {
                continue;
            }
            chart
                .draw_series(LineSeries::new(pts.iter().map(|(t, e, _)| (*t, *e)), colour.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], colour.stroke_width(2)));
            chart.draw_series(pts.iter().map(|(t, e, _)| Circle::new((*t, *e), 5, colour.filled()))).map_err(|e| err(&e))?;
            chart.draw_series(pts.iter().map(|(t, e, l)| EmptyElement::at((*t, *e)) + Text::new(l.clone(), (7, dy), label_style.clone()))).map_err(|e| err(&e))?;
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        Ok(())
    })
}

/// Writes `sweep.csv`, `sweep.md` and `sweep.png` into `dir`.
pub fn write_outputs(r: &ConvergenceResult, dir: &Path) -> Result<(), ReportError> {
    super::sweep::write_report(dir, csv(r), markdown(r), plot(r)?)
}
