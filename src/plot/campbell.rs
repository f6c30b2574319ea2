//! Campbell diagram figure: tracked natural frequencies over speed coloured by
//! whirl, dashed excitation-order lines with labels, critical-speed markers,
//! veerings, and the operating envelope shaded. Draws a finished
//! [`crate::analysis::Campbell`]; does no analysis.

use super::{drawing_error, shade_envelope, Chart, PlotError};
use crate::analysis::{Campbell, CriticalSpeed, ExcitationOrder};
use crate::modal::Whirl;
use crate::model::OperatingEnvelope;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// What to draw besides the curves.
#[derive(Debug, Clone, PartialEq)]
pub struct CampbellPlotOptions {
    pub title: String,
    pub width_px: u32,
    pub height_px: u32,
    /// Shade [min, max continuous] and mark the trip speed.
    pub envelope: Option<OperatingEnvelope>,
}

const FORWARD: RGBColor = RGBColor(0, 90, 200);
const BACKWARD: RGBColor = RGBColor(200, 30, 30);
const MIXED: RGBColor = RGBColor(120, 60, 170);
const NO_WHIRL: RGBColor = RGBColor(110, 110, 110);
const ORDER: RGBColor = RGBColor(20, 20, 20);

fn whirl_colour(w: Option<Whirl>) -> RGBColor {
    match w {
        Some(Whirl::Forward) => FORWARD,
        Some(Whirl::Backward) => BACKWARD,
        Some(Whirl::Mixed) => MIXED,
        _ => NO_WHIRL,
    }
}

/// Writes the Campbell diagram to `path` (.svg or .png).
pub fn campbell_plot(
    path: &Path,
    campbell: &Campbell,
    orders: &[ExcitationOrder],
    critical_speeds: &[CriticalSpeed],
    options: &CampbellPlotOptions,
) -> Result<(), PlotError> {
    super::create_parent(path)?;
    let file = path.display().to_string();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let size = (options.width_px, options.height_px);
    let fail = |message: String| PlotError::Drawing {
        file: file.clone(),
        message,
    };
    match ext.as_deref() {
        Some("svg") => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            draw(&root, campbell, orders, critical_speeds, options).map_err(fail)?;
            root.present().map_err(|e| fail(e.to_string()))
        }
        Some("png") => {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            draw(&root, campbell, orders, critical_speeds, options).map_err(fail)?;
            root.present().map_err(|e| fail(e.to_string()))
        }
        _ => Err(PlotError::UnsupportedExtension { file }),
    }
}

/// The plotted window: reference speed `x0..x1`, rpm, by frequency `y0..y1`, Hz.
#[derive(Clone, Copy)]
struct Window {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Window {
    /// The sweep's speeds by its frequency band, or up to 5 % above the highest
    /// tracked frequency when the band is open.
    fn of(c: &Campbell) -> Window {
        let x0 = c.speeds_rpm.first().copied().unwrap_or(0.0);
        let x1 = c.speeds_rpm.last().copied().unwrap_or(1.0).max(x0 + 1.0);
        let data_top = c
            .tracks
            .iter()
            .flat_map(|t| t.frequencies_hz.iter())
            .copied()
            .filter(|f| f.is_finite())
            .fold(0.0f64, f64::max);
        let y1 = if c.max_frequency_hz.is_finite() {
            c.max_frequency_hz
        } else {
            1.05 * data_top.max(1.0)
        };
        let y0 = c.min_frequency_hz.max(0.0).min(y1 * 0.99);
        Window { x0, x1, y0, y1 }
    }

    fn contains(&self, speed_rpm: f64, frequency_hz: f64) -> bool {
        speed_rpm >= self.x0
            && speed_rpm <= self.x1
            && frequency_hz >= self.y0
            && frequency_hz <= self.y1
    }
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    c: &Campbell,
    orders: &[ExcitationOrder],
    critical_speeds: &[CriticalSpeed],
    options: &CampbellPlotOptions,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(drawing_error)?;
    let w = Window::of(c);
    // The legend has a panel of its own beside the plot: over the plot it hid
    // order lines and critical speeds wherever it was put.
    let width = root.dim_in_pixel().0;
    let legend_width = LEGEND_PANEL_PX.min(width / 3);
    let (plot, side) = root.split_horizontally(width - legend_width);
    let mut chart = ChartBuilder::on(&plot)
        .caption(&options.title, ("sans-serif", 26))
        .margin(16)
        .margin_right(40)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(w.x0..w.x1, w.y0..w.y1)
        .map_err(drawing_error)?;
    chart
        .configure_mesh()
        .x_desc("Reference shaft speed (rpm)")
        .y_desc("Frequency (Hz)")
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .light_line_style(RGBColor(235, 235, 235))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .draw()
        .map_err(drawing_error)?;
    if let Some(env) = &options.envelope {
        draw_envelope(&mut chart, env, w)?;
    }
    draw_order_lines(&plot, &mut chart, orders, w)?;
    draw_tracks(&mut chart, c)?;
    draw_track_labels(&plot, &chart, c, w)?;
    draw_markers(&mut chart, c, critical_speeds, w)?;
    let trip_shown = (options.envelope.as_ref())
        .is_some_and(|e| e.trip_speed_rpm > w.x0 && e.trip_speed_rpm < w.x1);
    draw_legend_panel(
        &side,
        options.envelope.is_some(),
        trip_shown,
        c.veerings.is_empty(),
    )
}

/// Width of the legend panel beside the plot, px (at most a third of the figure).
const LEGEND_PANEL_PX: u32 = 330;

/// The legend, in its own panel: every key the plot can show (whirl colours, order
/// lines, envelope and trip speed when drawn, critical speeds, veerings), as empty
/// series of a chart with no axes.
fn draw_legend_panel<DB: DrawingBackend>(
    side: &DrawingArea<DB, Shift>,
    envelope: bool,
    trip: bool,
    no_veerings: bool,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let mut keys = ChartBuilder::on(side)
        .margin_top(60)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)
        .map_err(drawing_error)?;
    draw_legend_keys(&mut keys)?;
    if envelope {
        keys.draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())
            .map_err(drawing_error)?
            .label("operating envelope (min … max continuous)")
            .legend(|(x, y)| {
                Rectangle::new(
                    [(x, y - 6), (x + 20, y + 6)],
                    RGBColor(120, 200, 120).mix(0.3).filled(),
                )
            });
    }
    if trip {
        keys.draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
            .map_err(drawing_error)?
            .label("trip speed")
            .legend(|at| super::dashed_key(at, RGBColor(60, 140, 60).stroke_width(1)));
    }
    keys.draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
        .map_err(drawing_error)?
        .label("critical speed, margin fails")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, RGBColor(255, 140, 0).filled()));
    keys.draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
        .map_err(drawing_error)?
        .label("critical speed, margin passes")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, RGBColor(0, 150, 0).filled()));
    keys.draw_series(std::iter::empty::<Cross<(f64, f64), i32>>())
        .map_err(drawing_error)?
        .label(if no_veerings {
            "veering (none found)"
        } else {
            "veering"
        })
        .legend(|(x, y)| Cross::new((x + 10, y), 6, BLACK.stroke_width(2)));
    keys.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE)
        .border_style(RGBColor(150, 150, 150))
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(drawing_error)?;
    Ok(())
}

/// The operating envelope shaded and the trip speed dashed.
fn draw_envelope<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    env: &OperatingEnvelope,
    w: Window,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    shade_envelope(
        chart,
        env,
        (w.x0, w.x1),
        (w.y0, w.y1),
        "operating envelope (min … max continuous)",
    )?;
    let trip = env.trip_speed_rpm;
    if trip > w.x0 && trip < w.x1 {
        chart
            .draw_series(DashedLineSeries::new(
                vec![(trip, w.y0), (trip, w.y1)],
                4,
                4,
                RGBColor(60, 140, 60).stroke_width(1),
            ))
            .map_err(drawing_error)?;
    }
    Ok(())
}

/// Order lines, dashed, labelled where they leave the plot.
fn draw_order_lines<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    chart: &mut Chart<'_, DB>,
    orders: &[ExcitationOrder],
    w: Window,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let Window { x0, x1, y0, y1 } = w;
    let style = ("sans-serif", 15).into_font().color(&ORDER);
    // Labels at the top edge drawn so far (stacked downwards when close), and the
    // lines that leave through the right edge, labelled together below.
    let mut top_placed: Vec<(i32, i32)> = Vec::new();
    let mut right_exits: Vec<(String, (i32, i32))> = Vec::new();
    for o in orders {
        let f_at = |n: f64| o.frequency_hz(n);
        let n_top = if o.per_rev > 0.0 {
            y1 * 60.0 / o.per_rev
        } else {
            f64::INFINITY
        };
        let n_end = n_top.min(x1);
        let n_start = if o.per_rev > 0.0 {
            (y0 * 60.0 / o.per_rev).max(x0)
        } else {
            x0
        };
        if n_end <= n_start || f_at(x1) < y0 {
            continue;
        }
        chart
            .draw_series(DashedLineSeries::new(
                vec![(n_start, f_at(n_start)), (n_end, f_at(n_end))],
                8,
                5,
                ORDER.stroke_width(1),
            ))
            .map_err(drawing_error)?;
        let anchor = super::pixel_in(root, chart, (n_end, f_at(n_end)));
        if n_end < x1 {
            // Left of where the line leaves through the top edge.
            let mut pos = (anchor.0 - 40, anchor.1 + 4);
            while top_placed
                .iter()
                .any(|&(x, y)| (x - pos.0).abs() < 110 && (y - pos.1).abs() < 16)
            {
                pos.1 += 16;
            }
            top_placed.push(pos);
            root.draw(&Text::new(o.name.clone(), pos, style.clone()))
                .map_err(drawing_error)?;
        } else {
            right_exits.push((o.name.clone(), anchor));
        }
    }
    // Lines leaving through the right edge (the shaft orders near the floor): labels
    // right-aligned just inside the edge, spread apart and tied to their line's end
    // by a leader, so each sits next to its own line.
    let targets: Vec<i32> = right_exits.iter().map(|(_, a)| a.1 - 9).collect();
    let (top, bottom) = (
        super::pixel_in(root, chart, (x0, y1)).1,
        super::pixel_in(root, chart, (x0, y0)).1,
    );
    let ys = super::spread_labels(&targets, 17, top + 8, bottom - 8);
    for ((name, anchor), y) in right_exits.iter().zip(ys) {
        let text_end = anchor.0 - 30;
        let w = super::label_width_px(name, 15);
        root.draw(&Rectangle::new(
            [(text_end - w - 2, y - 9), (text_end + 2, y + 9)],
            WHITE.mix(0.85).filled(),
        ))
        .map_err(drawing_error)?;
        root.draw(&PathElement::new(
            vec![(text_end + 3, y), (anchor.0 - 2, anchor.1)],
            ORDER.mix(0.6).stroke_width(1),
        ))
        .map_err(drawing_error)?;
        root.draw(&Text::new(
            name.clone(),
            (text_end, y),
            style.clone().pos(Pos::new(HPos::Right, VPos::Center)),
        ))
        .map_err(drawing_error)?;
    }
    Ok(())
}

/// Curves: runs of consecutive points, coloured by the whirl of each segment's end.
fn draw_tracks<DB: DrawingBackend>(chart: &mut Chart<'_, DB>, c: &Campbell) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    for t in &c.tracks {
        for k in 1..c.speeds_rpm.len() {
            if t.present(k - 1) && t.present(k) {
                let colour = whirl_colour(t.whirl[k]);
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![
                            (c.speeds_rpm[k - 1], t.frequencies_hz[k - 1]),
                            (c.speeds_rpm[k], t.frequencies_hz[k]),
                        ],
                        colour.stroke_width(2),
                    )))
                    .map_err(drawing_error)?;
            }
        }
    }
    Ok(())
}

/// Each track's number (as in the JSON and CSV) at its last point inside the plot;
/// a label that would overprint one already placed is left out rather than moved
/// off its curve.
fn draw_track_labels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    chart: &Chart<'_, DB>,
    c: &Campbell,
    w: Window,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let style = ("sans-serif", 12).into_font().color(&RGBColor(60, 60, 60));
    let last_speed = c.speeds_rpm.len().saturating_sub(1);
    let mut placed: Vec<(i32, i32)> = Vec::new();
    // Tracks that reach the right edge: (label, pixel of the last point).
    let mut at_edge: Vec<(String, (i32, i32))> = Vec::new();
    for t in &c.tracks {
        let last = (0..c.speeds_rpm.len())
            .rev()
            .find(|&k| t.present(k) && w.contains(c.speeds_rpm[k], t.frequencies_hz[k]));
        let Some(k) = last else { continue };
        let (px, py) = super::pixel_in(root, chart, (c.speeds_rpm[k], t.frequencies_hz[k]));
        // The mode's number where the label sits: the number `modal` and
        // `critical-speeds` give it at that speed.
        let label = t.mode_index[k].map_or_else(|| t.track.to_string(), |m| m.to_string());
        if k == last_speed {
            at_edge.push((label, (px, py)));
            continue;
        }
        // A track that leaves through the top edge: beside its last point, left out
        // when it would overprint another.
        let pos = (px + 3, py - 6);
        if placed
            .iter()
            .any(|&(x, y)| (x - pos.0).abs() < 24 && (y - pos.1).abs() < 12)
        {
            continue;
        }
        placed.push(pos);
        root.draw(&Text::new(label, pos, style.clone()))
            .map_err(drawing_error)?;
    }
    // In the margin right of the plot, every track's number, spread apart where
    // tracks end close together, each with a leader to its curve's end.
    let (top, bottom) = (
        super::pixel_in(root, chart, (w.x0, w.y1)).1,
        super::pixel_in(root, chart, (w.x0, w.y0)).1,
    );
    let targets: Vec<i32> = at_edge.iter().map(|(_, p)| p.1).collect();
    let ys = super::spread_labels(&targets, 12, top, bottom);
    for ((label, (px, py)), y) in at_edge.iter().zip(ys) {
        if (y - py).abs() > 2 {
            root.draw(&PathElement::new(
                vec![(px + 1, *py), (px + 9, y)],
                RGBColor(120, 120, 120).stroke_width(1),
            ))
            .map_err(drawing_error)?;
        }
        root.draw(&Text::new(
            label.clone(),
            (px + 11, y),
            style.clone().pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(drawing_error)?;
    }
    Ok(())
}

/// Legend entries of the whirl colours and of the order lines (drawn per segment
/// and per order, so they carry no legend of their own).
fn draw_legend_keys<'a, DB: DrawingBackend + 'a>(chart: &mut Chart<'a, DB>) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    for (name, colour) in [
        ("forward whirl", FORWARD),
        ("backward whirl", BACKWARD),
        ("mixed whirl", MIXED),
        ("no lateral whirl (axial/torsional)", NO_WHIRL),
    ] {
        chart
            .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
            .map_err(drawing_error)?
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3))
            });
    }
    chart
        .draw_series(DashedLineSeries::new(
            std::iter::empty(),
            8,
            5,
            ORDER.stroke_width(1),
        ))
        .map_err(drawing_error)?
        .label("excitation orders")
        .legend(|at| super::dashed_key(at, ORDER.stroke_width(1)));
    Ok(())
}

/// Critical speeds (by pass or fail) and veerings inside the window.
fn draw_markers<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    c: &Campbell,
    critical_speeds: &[CriticalSpeed],
    w: Window,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    chart
        .draw_series(
            critical_speeds
                .iter()
                .filter(|cs| w.contains(cs.speed_rpm, cs.frequency_hz))
                .map(|cs| {
                    let style = if cs.pass {
                        RGBColor(0, 150, 0).filled()
                    } else {
                        RGBColor(255, 140, 0).filled()
                    };
                    Circle::new((cs.speed_rpm, cs.frequency_hz), 5, style)
                }),
        )
        .map_err(drawing_error)?;
    chart
        .draw_series(
            c.veerings
                .iter()
                .filter(|v| w.contains(v.speed_rpm, v.frequency_hz))
                .map(|v| Cross::new((v.speed_rpm, v.frequency_hz), 8, BLACK.stroke_width(2))),
        )
        .map_err(drawing_error)?;
    Ok(())
}
