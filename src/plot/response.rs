//! Response figures. Unbalance: Bode plot (amplitude and phase against speed, one
//! colour per probe, peaks marked with their half-power band) beside the polar plot
//! (the complex response in the plane, speed along each curve). Draws a finished
//! [`crate::analysis::response::Response`]. Mesh excitation: the dynamic
//! mesh force against speed ([`mesh_response_plot`]). Does no analysis.

use super::{draw_axes, drawing_error, pixel_in, shade_envelope, Chart, PlotError};
use crate::analysis::response::Response;
use crate::model::OperatingEnvelope;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Title, size and the envelope to shade.
#[derive(Debug, Clone, PartialEq)]
pub struct ResponsePlotOptions {
    pub title: String,
    pub width_px: u32,
    pub height_px: u32,
    pub envelope: Option<OperatingEnvelope>,
}

pub(crate) const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 90, 200),
    RGBColor(200, 30, 30),
    RGBColor(20, 140, 60),
    RGBColor(150, 60, 170),
    RGBColor(230, 130, 0),
    RGBColor(0, 150, 160),
];

/// Writes the Bode and polar plots of `response` to `path` (.svg or .png).
pub fn response_plot(
    path: &Path,
    response: &Response,
    options: &ResponsePlotOptions,
) -> Result<(), PlotError> {
    super::render!(path, (options.width_px, options.height_px), |root| draw(
        root, response, options
    ))
}

/// A tick label without a needless ".0".
pub(crate) fn tick(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    // A tick the axis places at zero arrives as round-off (−1.4e-17); the figures' units
    // (µm, N, Hz, rpm, deg) never need a tick this small.
    if v.abs() < 1e-12 {
        return "0".into();
    }
    let magnitude = v.abs().log10().floor();
    if !(-4.0..6.0).contains(&magnitude) {
        // µm to m and N to MN alike: a readable mantissa, never "0" or "-0".
        return format!("{v:.2e}");
    }
    if (v - v.round()).abs() < 1e-9 * v.abs().max(1.0) && v.abs() >= 1.0 {
        return format!("{v:.0}");
    }
    // Four significant digits, trailing zeros dropped.
    let decimals = (3.0 - magnitude).clamp(0.0, 8.0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Metres to micrometres.
fn um(v: f64) -> f64 {
    v * 1e6
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    r: &Response,
    options: &ResponsePlotOptions,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(drawing_error)?;
    let root = root
        .titled(&options.title, ("sans-serif", 24))
        .map_err(drawing_error)?;
    let (left, right) = root.split_horizontally((62).percent_width());
    let (amp_area, phase_area) = left.split_vertically((58).percent_height());
    let x0 = r.speeds_rpm.first().copied().unwrap_or(0.0);
    let x1 = r.speeds_rpm.last().copied().unwrap_or(1.0).max(x0 + 1.0);
    let top = r
        .probes
        .iter()
        .flat_map(|p| p.amplitude_m.iter())
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    let y1 = 1.08 * um(top).max(1e-9);
    draw_amplitudes(&amp_area, r, options, (x0, x1), y1)?;
    draw_phases(&phase_area, r, (x0, x1))?;
    // The polar plot's axes reach the amplitude plot's top.
    draw_polar(&right, r, (x0, x1), y1)
}

/// Amplitude against speed, µm, with the envelope shaded and each probe's peaks.
fn draw_amplitudes<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    r: &Response,
    options: &ResponsePlotOptions,
    (x0, x1): (f64, f64),
    y1: f64,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let mut amp = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, 0.0..y1)
        .map_err(drawing_error)?;
    draw_axes(&mut amp, "", "Amplitude 0-pk (µm)")?;
    if let Some(env) = &options.envelope {
        shade_envelope(&mut amp, env, (x0, x1), (0.0, y1), "operating envelope")?;
    }
    // Peak labels already drawn (pixel boxes), so later ones move up, not over them.
    let mut placed: Vec<LabelBox> = Vec::new();
    for (k, p) in r.probes.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        amp.draw_series(LineSeries::new(
            r.speeds_rpm
                .iter()
                .zip(&p.amplitude_m)
                .map(|(&n, &a)| (n, um(a))),
            colour.stroke_width(2),
        ))
        .map_err(drawing_error)?
        .label(probe_label(&p.name, p.direction.as_str()))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3)));
    }
    // Labels after every curve, so no later curve crosses a label's box.
    for (k, p) in r.probes.iter().enumerate() {
        draw_peaks(
            area,
            &mut amp,
            r,
            &p.name,
            PALETTE[k % PALETTE.len()],
            &mut placed,
        )?;
    }
    amp.configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(150, 150, 150))
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(drawing_error)?;
    Ok(())
}

/// A probe's legend entry: its name, and the direction when the name does not
/// already end in it (`input:2:major` is not followed by "(major)").
fn probe_label(name: &str, direction: &str) -> String {
    if name.ends_with(&format!(":{direction}")) {
        name.to_string()
    } else {
        format!("{name} ({direction})")
    }
}

/// A drawn label's box in pixels: left, top, right, bottom.
type LabelBox = (i32, i32, i32, i32);

/// The peaks of probe `probe`: a dot each and, where the half-power band is known,
/// the band and a label with the speed and AF, above and right of the dot on a
/// white box, moved up past the labels already `placed`.
fn draw_peaks<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    amp: &mut Chart<'_, DB>,
    r: &Response,
    probe: &str,
    colour: RGBColor,
    placed: &mut Vec<LabelBox>,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    for peak in r.peaks.iter().filter(|q| q.probe == probe) {
        amp.draw_series(std::iter::once(Circle::new(
            (peak.speed_rpm, um(peak.amplitude_m)),
            5,
            colour.filled(),
        )))
        .map_err(drawing_error)?;
        if let Some((n1, n2)) = peak.half_power_rpm {
            let h = um(peak.amplitude_m) / std::f64::consts::SQRT_2;
            amp.draw_series(std::iter::once(PathElement::new(
                vec![(n1, h), (n2, h)],
                colour.stroke_width(1),
            )))
            .map_err(drawing_error)?;
            let label = match peak.amplification_factor {
                Some(af) => format!("{:.0} rpm, AF {:.1}", peak.speed_rpm, af),
                None => format!("{:.0} rpm", peak.speed_rpm),
            };
            let at = pixel_in(area, amp, (peak.speed_rpm, um(peak.amplitude_m)));
            let (w, h) = (super::label_width_px(&label, 14) + 6, 18);
            let mut b: LabelBox = (at.0 + 6, at.1 - 8 - h, at.0 + 6 + w, at.1 - 8);
            let overlaps =
                |b: &LabelBox, o: &LabelBox| b.0 < o.2 && o.0 < b.2 && b.1 < o.3 && o.1 < b.3;
            while let Some(o) = placed.iter().find(|o| overlaps(&b, o)) {
                let up = b.3 - o.1 + 2;
                b = (b.0, b.1 - up, b.2, b.3 - up);
            }
            placed.push(b);
            area.draw(&Rectangle::new(
                [(b.0, b.1), (b.2, b.3)],
                WHITE.mix(0.85).filled(),
            ))
            .map_err(drawing_error)?;
            area.draw(&Text::new(
                label,
                (b.0 + 3, b.1 + 2),
                ("sans-serif", 14).into_font().color(&colour),
            ))
            .map_err(drawing_error)?;
        }
    }
    Ok(())
}

/// Phase against speed, deg, on whole multiples of 45° around the data.
fn draw_phases<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    r: &Response,
    (x0, x1): (f64, f64),
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let phases: Vec<f64> = r
        .probes
        .iter()
        .flat_map(|p| p.phase_deg.iter())
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    let p_lo = phases.iter().copied().fold(f64::INFINITY, f64::min);
    let p_hi = phases.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (p_lo, p_hi) = if p_lo.is_finite() && p_hi > p_lo {
        (
            (p_lo / 45.0).floor() * 45.0,
            (p_hi / 45.0).ceil() * 45.0 + 1e-9,
        )
    } else {
        (-180.0, 180.0)
    };
    let mut ph = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(46)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, p_lo..p_hi)
        .map_err(drawing_error)?;
    draw_axes(&mut ph, "Reference shaft speed (rpm)", "Phase (deg)")?;
    for (k, p) in r.probes.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        ph.draw_series(LineSeries::new(
            r.speeds_rpm
                .iter()
                .zip(&p.phase_deg)
                .filter(|(_, v)| v.is_finite())
                .map(|(&n, &v)| (n, v)),
            colour.stroke_width(2),
        ))
        .map_err(drawing_error)?;
    }
    Ok(())
}

/// Polar: the response vector A e^{iφ} in µm, one curve per probe, within ±`lim`;
/// the first point of each curve filled, the last open.
fn draw_polar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    r: &Response,
    (x0, x1): (f64, f64),
    lim: f64,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let mut polar = ChartBuilder::on(area)
        .margin(20)
        .caption("Polar (µm; 0° along +x)", ("sans-serif", 17))
        .x_label_area_size(36)
        .y_label_area_size(60)
        .build_cartesian_2d(-lim..lim, -lim..lim)
        .map_err(drawing_error)?;
    polar
        .configure_mesh()
        .label_style(("sans-serif", 14))
        .light_line_style(RGBColor(235, 235, 235))
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .draw()
        .map_err(drawing_error)?;
    for (k, p) in r.probes.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        let pts: Vec<(f64, f64)> = p
            .amplitude_m
            .iter()
            .zip(&p.phase_deg)
            .filter(|(a, v)| a.is_finite() && v.is_finite())
            .map(|(&a, &v)| {
                let (s, c) = v.to_radians().sin_cos();
                (um(a) * c, um(a) * s)
            })
            .collect();
        polar
            .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
            .map_err(drawing_error)?;
        if let (Some(first), Some(last)) = (pts.first(), pts.last()) {
            polar
                .draw_series([
                    Circle::new(*first, 4, colour.filled()),
                    Circle::new(*last, 4, colour.stroke_width(2)),
                ])
                .map_err(drawing_error)?;
        }
    }
    let note = ("sans-serif", 13).into_font().color(&RGBColor(90, 90, 90));
    area.draw(&Text::new(
        format!("filled dot {x0:.0} rpm, open dot {x1:.0} rpm"),
        (30, area.dim_in_pixel().1 as i32 - 18),
        note,
    ))
    .map_err(drawing_error)?;
    Ok(())
}

/// Writes the mesh-excitation figure of `response` to `path` (.svg or .png): the
/// dynamic mesh force of each gear set and harmonic against speed (set force solid,
/// helices thin), the envelope shaded and each set-force peak marked.
pub fn mesh_response_plot(
    path: &Path,
    response: &crate::analysis::mesh_response::MeshResponse,
    options: &ResponsePlotOptions,
) -> Result<(), PlotError> {
    super::render!(path, (options.width_px, options.height_px), |root| {
        draw_mesh(root, response, options)
    })
}

fn draw_mesh<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    r: &crate::analysis::mesh_response::MeshResponse,
    options: &ResponsePlotOptions,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(drawing_error)?;
    let root = root
        .titled(&options.title, ("sans-serif", 24))
        .map_err(drawing_error)?;
    let x0 = r.speeds_rpm.first().copied().unwrap_or(0.0);
    let x1 = r.speeds_rpm.last().copied().unwrap_or(1.0).max(x0 + 1.0);
    let top = r
        .lines
        .iter()
        .flat_map(|l| {
            l.set_force_n
                .iter()
                .chain(l.helices.iter().flat_map(|h| h.force_n.iter()))
        })
        // The refined peaks too: the grid can step over the top of a sharp resonance,
        // and the axis must not clip what the peak table quotes.
        .chain(r.peaks.iter().map(|p| &p.force_n))
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    // Headroom for the legend (upper left) and the peak labels above their dots.
    let y1 = 1.25 * top.max(1e-9);
    let mut chart = ChartBuilder::on(&root)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, 0.0..y1)
        .map_err(drawing_error)?;
    draw_axes(
        &mut chart,
        "Reference speed (rpm)",
        "Dynamic mesh force 0-pk (N)",
    )?;
    if let Some(env) = &options.envelope {
        shade_envelope(&mut chart, env, (x0, x1), (0.0, y1), "operating envelope")?;
    }
    for (k, l) in r.lines.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(
                r.speeds_rpm
                    .iter()
                    .copied()
                    .zip(l.set_force_n.iter().copied()),
                colour.stroke_width(3),
            ))
            .map_err(drawing_error)?
            .label(format!("{} h{} (set)", l.gear_set, l.harmonic))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3))
            });
        if l.helices.len() > 1 {
            for (i, h) in l.helices.iter().enumerate() {
                let series = chart
                    .draw_series(LineSeries::new(
                        r.speeds_rpm.iter().copied().zip(h.force_n.iter().copied()),
                        colour.mix(0.5).stroke_width(1),
                    ))
                    .map_err(drawing_error)?;
                if i == 0 {
                    series
                        .label(format!("{} h{}, each helix", l.gear_set, l.harmonic))
                        .legend(move |(x, y)| {
                            PathElement::new(
                                vec![(x, y), (x + 20, y)],
                                colour.mix(0.5).stroke_width(1),
                            )
                        });
                }
            }
        }
        for peak in r
            .peaks
            .iter()
            .filter(|p| p.gear_set == l.gear_set && p.harmonic == l.harmonic)
        {
            chart
                .draw_series(std::iter::once(Circle::new(
                    (peak.speed_rpm, peak.force_n),
                    5,
                    colour.filled(),
                )))
                .map_err(drawing_error)?;
            let at = pixel_in(&root, &chart, (peak.speed_rpm, peak.force_n));
            root.draw(&Text::new(
                format!("{:.0} rpm, {:.0} Hz", peak.speed_rpm, peak.frequency_hz),
                (at.0 + 8, at.1 - 16),
                ("sans-serif", 14).into_font().color(&colour),
            ))
            .map_err(drawing_error)?;
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(150, 150, 150))
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(drawing_error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::tick;

    #[test]
    fn ticks_read_at_every_magnitude() {
        // µm of a 1 g·mm unbalance to MN: never "0" or "-0" for a non-zero value.
        for (v, want) in [
            (0.0, "0"),
            (-1.39e-17, "0"),
            (0.25, "0.25"),
            (-0.0001, "-0.0001"),
            (0.0002, "0.0002"),
            (2.5e-6, "2.50e-6"),
            (1500.0, "1500"),
            (3024.4, "3024"),
            (12.345, "12.35"),
            (4.2e6, "4.20e6"),
            (1.5e7, "1.50e7"),
        ] {
            assert_eq!(tick(v), want, "{v}");
        }
    }
}
