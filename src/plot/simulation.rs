//! The figure of a nonlinear time response (`simulate --plot`): mesh force and
//! dynamic transmission error per helix, a zoom on the last mesh periods, and the
//! labelled spectrum of the total dynamic mesh force. Draws a finished
//! [`SimResult`] and its [`Summary`]; computes nothing physical.

use super::{render, PlotError};
use crate::model::Model;
use crate::sim::report::{self, Summary};
use crate::sim::SimResult;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Min/max decimation to at most `2 × buckets` points.
fn decimate(t: &[f64], y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = t.len();
    if n <= 2 * buckets {
        return t.iter().copied().zip(y.iter().copied()).collect();
    }
    let size = n.div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets);
    for start in (0..n).step_by(size) {
        let end = (start + size).min(n);
        let (mut lo, mut hi) = (start, start);
        for k in start..end {
            if y[k] < y[lo] {
                lo = k;
            }
            if y[k] > y[hi] {
                hi = k;
            }
        }
        let (a, b) = if lo < hi { (lo, hi) } else { (hi, lo) };
        out.push((t[a], y[a]));
        out.push((t[b], y[b]));
    }
    out
}

/// Draws the time response of a simulation to `path` (.svg or .png): the mesh force
/// per helix over the run and over its last mesh periods, the DTE per helix, and
/// the spectrum of the total dynamic mesh force with the summary's peaks named.
pub fn simulation_plot(
    path: &Path,
    model: &Model,
    r: &SimResult,
    summary: &Summary,
    settle: f64,
) -> Result<(), PlotError> {
    render!(path, (1100, 1300), |root: &DrawingArea<_, Shift>| draw(
        root.clone(),
        model,
        r,
        summary,
        settle
    ))
}

fn draw<DB: plotters::prelude::DrawingBackend>(
    root: plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    model: &Model,
    r: &SimResult,
    summary: &Summary,
    settle: f64,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| err.to_string();
    root.fill(&WHITE).map_err(e)?;
    let panels = root.split_evenly((4, 1));
    let (t0, t1) = (
        r.time_s.first().copied().unwrap_or(0.0),
        r.time_s.last().copied().unwrap_or(1.0).max(1e-9),
    );
    // Time traces: mesh force and DTE per helix.
    let dte_um: Vec<Vec<f64>> = r
        .helices
        .iter()
        .map(|h| h.dte_m.iter().map(|d| d * 1e6).collect())
        .collect();
    let forces: Vec<&Vec<f64>> = r.helices.iter().map(|h| &h.force_n).collect();
    let dtes: Vec<&Vec<f64>> = dte_um.iter().collect();
    // Over the whole run a mesh-frequency signal is a solid band; the second panel
    // shows its last few mesh periods.
    let zoom = zoom_window(model, r, (t0, t1));
    let zoom_title = format!(
        "Mesh force per helix, last {:.2} ms ({ZOOM_MESH_PERIODS} mesh periods)",
        1e3 * (zoom.1 - zoom.0)
    );
    for (panel, (title, unit, series, window)) in panels.iter().zip([
        ("Mesh force per helix", "N", &forces, (t0, t1)),
        (zoom_title.as_str(), "N", &forces, zoom),
        (
            "Dynamic transmission error per helix",
            "µm",
            &dtes,
            (t0, t1),
        ),
    ]) {
        draw_helix_traces(panel, r, window, title, unit, series)?;
    }
    draw_force_spectrum(&panels[3], model, r, summary, settle)?;
    root.present().map_err(e)?;
    Ok(())
}

/// Mesh periods shown in the zoomed force panel.
const ZOOM_MESH_PERIODS: usize = 8;

/// The last [`ZOOM_MESH_PERIODS`] periods of the slowest mesh at the final speed (the
/// whole run when it is shorter, or when nothing turns).
fn zoom_window(model: &Model, r: &SimResult, (t0, t1): (f64, f64)) -> (f64, f64) {
    let speed = r.speed_rpm.last().copied().unwrap_or(0.0).abs();
    let mesh_hz = (mesh_frequencies_hz(model, speed).into_iter())
        .filter(|f| *f > 0.0)
        .fold(f64::INFINITY, f64::min);
    if !mesh_hz.is_finite() {
        return (t0, t1);
    }
    let span = ZOOM_MESH_PERIODS as f64 / mesh_hz;
    ((t1 - span).max(t0), t1)
}

/// The fundamental frequency of every gear mesh at `speed_rpm` of the reference shaft.
fn mesh_frequencies_hz(model: &Model, speed_rpm: f64) -> Vec<f64> {
    (report::order_lines(model, speed_rpm, speed_rpm).iter())
        .filter(|l| l.name.starts_with("mesh"))
        .map(|l| l.fundamental_hz)
        .collect()
}

/// Tick text with only the digits the axis step needs and no trailing zeros
/// ("10000", not "10000.0"; "0.25", "1").
fn tick_text(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 || step <= 0.0 || !step.is_finite() {
        0
    } else {
        (-step.log10()).ceil().clamp(0.0, 6.0) as usize
    };
    let text = format!("{v:.decimals$}");
    let text = if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    };
    if text == "-0" {
        "0".to_string()
    } else {
        text
    }
}

/// The range of every value of `series`, padded by 5 %, or ±1 around an empty or
/// flat one.
fn padded_range(series: &[&Vec<f64>]) -> (f64, f64) {
    let (lo, hi) = series
        .iter()
        .flat_map(|s| s.iter())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    if lo.is_finite() && hi > lo {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0)
    }
}

/// One time-trace panel: a decimated curve per helix over `t0..t1`, s.
fn draw_helix_traces<DB: plotters::prelude::DrawingBackend>(
    panel: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    r: &SimResult,
    (t0, t1): (f64, f64),
    title: &str,
    unit: &str,
    series: &[&Vec<f64>],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| err.to_string();
    // The samples inside the window only (the zoomed panel scales to what it shows).
    let first = r.time_s.partition_point(|&t| t < t0);
    let last = r.time_s.partition_point(|&t| t <= t1);
    let time = &r.time_s[first..last.max(first)];
    let inside: Vec<Vec<f64>> = (series.iter())
        .map(|s| s[first.min(s.len())..last.min(s.len()).max(first.min(s.len()))].to_vec())
        .collect();
    let inside_refs: Vec<&Vec<f64>> = inside.iter().collect();
    let (y0, y1) = padded_range(&inside_refs);
    // Headroom above the data for the legend, so it covers none of the traces.
    let y1 = y1 + LEGEND_HEADROOM * (y1 - y0);
    let mut chart = ChartBuilder::on(panel)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1, y0..y1)
        .map_err(e)?;
    let (x_step, y_step) = ((t1 - t0) / 10.0, (y1 - y0) / 10.0);
    chart
        .configure_mesh()
        .x_desc("time, s")
        .y_desc(unit)
        .x_label_formatter(&|v| tick_text(*v, x_step))
        .y_label_formatter(&|v| tick_text(*v, y_step))
        .draw()
        .map_err(e)?;
    for (i, (s, h)) in inside.iter().zip(&r.helices).enumerate() {
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(decimate(time, s, 1500), color))
            .map_err(e)?
            .label(h.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()
        .map_err(e)?;
    Ok(())
}

/// Fraction of a trace panel's data range added above it, where the legend sits.
const LEGEND_HEADROOM: f64 = 0.35;

/// Spectrum of the total dynamic mesh force after the `settle` fraction of the run,
/// up to 4.5 × the highest mesh frequency and past every peak the summary lists,
/// with those peaks labelled.
fn draw_force_spectrum<DB: plotters::prelude::DrawingBackend>(
    panel: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    model: &Model,
    r: &SimResult,
    summary: &Summary,
    settle: f64,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| err.to_string();
    let start = ((r.time_s.len() as f64) * settle.clamp(0.0, 0.95)) as usize;
    let spec = report::force_spectrum(r, start);
    let top = r.speed_rpm.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let fmax = (mesh_frequencies_hz(model, top).into_iter())
        .map(|f| 4.5 * f)
        .fold(0.0, f64::max)
        .max(spec.frequency_hz.last().copied().unwrap_or(1.0).min(1000.0))
        .max(1.0);
    // Every peak the summary prints is on the figure.
    let fmax = (summary.spectrum_peaks.iter())
        .map(|p| 1.05 * p.frequency_hz)
        .fold(fmax, f64::max)
        .min(spec.frequency_hz.last().copied().unwrap_or(fmax).max(1.0));
    let amax = spec
        .amplitude
        .iter()
        .zip(&spec.frequency_hz)
        .filter(|(_, f)| **f <= fmax)
        .map(|(a, _)| *a)
        .fold(0.0, f64::max)
        .max(1e-12);
    let mut chart = ChartBuilder::on(panel)
        .caption(
            format!(
                "Spectrum (Hann) of the total dynamic mesh force, from t = {:.3} s",
                summary.analysis_start_s
            ),
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..fmax, 0.0..1.15 * amax)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("frequency, Hz")
        .y_desc("N")
        .x_label_formatter(&|v| tick_text(*v, fmax / 10.0))
        .y_label_formatter(&|v| tick_text(*v, 1.15 * amax / 10.0))
        .draw()
        .map_err(e)?;
    chart
        .draw_series(LineSeries::new(
            spec.frequency_hz
                .iter()
                .zip(&spec.amplitude)
                .filter(|(f, _)| **f <= fmax)
                .map(|(f, a)| (*f, *a)),
            BLUE,
        ))
        .map_err(e)?;
    chart
        .draw_series(
            summary
                .spectrum_peaks
                .iter()
                .filter(|p| p.frequency_hz <= fmax)
                .map(|p| {
                    Text::new(
                        p.label.clone(),
                        (p.frequency_hz, p.amplitude * 1.05),
                        ("sans-serif", 13),
                    )
                }),
        )
        .map_err(e)?;
    Ok(())
}
