//! API 684 level I stability figure: log decrement of the first forward and the
//! lowest lateral mode against the added cross-coupled stiffness Q, with the 0.1 and
//! 0 levels and the Q where the first forward mode crosses them. Draws a finished
//! [`crate::analysis::stability::Stability`]; does no analysis.

use super::response::{tick, PALETTE};
use super::{draw_axes, PlotError};
use crate::analysis::stability::Stability;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Title and size.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityPlotOptions {
    pub title: String,
    pub width_px: u32,
    pub height_px: u32,
}

/// Writes the figure to `path` (.svg or .png).
pub fn stability_plot(
    path: &Path,
    s: &Stability,
    options: &StabilityPlotOptions,
) -> Result<(), PlotError> {
    super::render!(path, (options.width_px, options.height_px), |root| draw(
        root, s, options
    ))
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &Stability,
    options: &StabilityPlotOptions,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let kn = |q: f64| q * 1e-3;
    let x0 = kn(s.q_n_per_m.first().copied().unwrap_or(0.0));
    let x1 = kn(s.q_n_per_m.last().copied().unwrap_or(1.0)).max(x0 + 1e-9);
    let values: Vec<f64> = s
        .first_forward
        .log_dec
        .iter()
        .chain(&s.lowest.log_dec)
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    let hi = values.iter().copied().fold(0.2, f64::max);
    let lo = values.iter().copied().fold(-0.05, f64::min);
    let pad = 0.05 * (hi - lo);
    let mut chart = ChartBuilder::on(root)
        .caption(&options.title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(46)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, (lo - pad)..(hi + pad))
        .map_err(e)?;
    draw_axes(
        &mut chart,
        "Added cross-coupled stiffness Q (kN/m)",
        "Logarithmic decrement",
    )?;
    for (level, name) in [(0.1, "log dec 0.1 (API 684 level I)"), (0.0, "log dec 0")] {
        let grey = RGBColor(90, 90, 90);
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x0, level), (x1, level)],
                6,
                4,
                grey.stroke_width(1),
            ))
            .map_err(e)?
            .label(name)
            .legend(move |at| super::dashed_key(at, grey.stroke_width(1)));
    }
    for (k, (curve, name)) in [
        (&s.first_forward, "first forward mode"),
        (&s.lowest, "lowest lateral mode"),
    ]
    .into_iter()
    .enumerate()
    {
        let colour = PALETTE[k];
        chart
            .draw_series(LineSeries::new(
                s.q_n_per_m
                    .iter()
                    .zip(&curve.log_dec)
                    .filter(|(_, v)| v.is_finite())
                    .map(|(&q, &v)| (kn(q), v)),
                colour.stroke_width(if k == 0 { 3 } else { 1 }),
            ))
            .map_err(e)?
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3))
            });
    }
    let first = s.first_forward.log_dec.first().copied().unwrap_or(f64::NAN);
    for (q, level) in [(s.q_at_log_dec_0_1, 0.1), (s.q_at_log_dec_0, 0.0)] {
        // A mode already at or below the level at Q = 0 crosses nothing: no marker.
        if let Some(q) = q.filter(|&q| !(q <= 0.0 && first <= level)) {
            chart
                .draw_series(std::iter::once(Circle::new(
                    (kn(q), level),
                    5,
                    RGBColor(230, 130, 0).filled(),
                )))
                .map_err(e)?;
            let at = super::pixel_in(root, &chart, (kn(q), level));
            root.draw(&Text::new(
                format!("Q = {} kN/m", tick((kn(q) * 10.0).round() / 10.0)),
                (at.0 + 8, at.1 - 18),
                ("sans-serif", 14),
            ))
            .map_err(e)?;
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(150, 150, 150))
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    Ok(())
}
