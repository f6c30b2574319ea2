//! Mode-shape figure: one panel per shaft with the deflected shape along the shaft
//! axis — Re x and Re y of the normalised shape (the deflection at the instant the
//! largest translation peaks) and the orbit's major semi-axis as an envelope — and
//! the orbit of every node drawn around its station (x to the right, y up, scaled to
//! fit between stations; a dot marks t = 0, so the direction of whirl shows). Draws
//! a finished [`crate::analysis::shapes::NodeShape`] list; no analysis.

use super::response::{tick, PALETTE};
use super::PlotError;
use crate::analysis::shapes::NodeShape;
use crate::model::Model;
use num_complex::Complex64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Title and size.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeShapePlotOptions {
    pub title: String,
    pub width_px: u32,
    pub height_px: u32,
}

/// Writes the mode-shape figure to `path` (.svg or .png).
pub fn mode_shape_plot(
    path: &Path,
    model: &Model,
    shape: &[NodeShape],
    options: &ModeShapePlotOptions,
) -> Result<(), PlotError> {
    super::render!(path, (options.width_px, options.height_px), |root| draw(
        root, model, shape, options
    ))
}

/// One plotted quantity of a node's shape.
type Reading = Box<dyn Fn(&NodeShape) -> f64>;

fn major(n: &NodeShape) -> f64 {
    let i = Complex64::new(0.0, 1.0);
    let (x, y) = (n.dofs[0], n.dofs[1]);
    0.5 * ((x + i * y).norm() + (x - i * y).norm())
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    model: &Model,
    shape: &[NodeShape],
    options: &ModeShapePlotOptions,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(&options.title, ("sans-serif", 20)).map_err(e)?;
    let panels = root.split_evenly((model.shafts.len().max(1), 1));
    // One vertical scale for all shafts: the normalised shape peaks at 1 somewhere.
    let top = shape
        .iter()
        .map(|n| major(n).max(n.dofs[2].norm()))
        .fold(0.0f64, f64::max)
        .max(1e-12);
    let ylim = 1.15 * top;
    for (si, (shaft, panel)) in model.shafts.iter().zip(panels.iter()).enumerate() {
        let nodes: Vec<&NodeShape> = shape.iter().filter(|n| n.shaft == si).collect();
        let length = shaft
            .node_positions_m
            .last()
            .copied()
            .unwrap_or(1.0)
            .max(1e-9);
        let step = length / (nodes.len().max(2) - 1) as f64;
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("shaft {}", shaft.name), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5 * step..length + 0.5 * step, -ylim..ylim)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("Axial position (m)")
            .y_desc("Normalised displacement")
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .light_line_style(RGBColor(240, 240, 240))
            .x_label_formatter(&|v| tick((v * 1000.0).round() / 1000.0))
            .y_label_formatter(&|v| tick((v * 100.0).round() / 100.0))
            .draw()
            .map_err(e)?;
        chart
            .draw_series(LineSeries::new(
                vec![(0.0, 0.0), (length, 0.0)],
                RGBColor(160, 160, 160).stroke_width(1),
            ))
            .map_err(e)?;
        let series: [(&str, RGBColor, Reading); 4] = [
            ("Re x", PALETTE[0], Box::new(|n: &NodeShape| n.dofs[0].re)),
            ("Re y", PALETTE[1], Box::new(|n: &NodeShape| n.dofs[1].re)),
            ("orbit major semi-axis", PALETTE[3], Box::new(major)),
            (
                "|z| (axial)",
                PALETTE[2],
                Box::new(|n: &NodeShape| n.dofs[2].norm()),
            ),
        ];
        for (name, colour, f) in series.iter() {
            let colour = *colour;
            chart
                .draw_series(LineSeries::new(
                    nodes.iter().map(|n| (n.position_m, f(n))),
                    colour.stroke_width(2),
                ))
                .map_err(e)?
                .label(*name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(3))
                });
        }
        // Orbits: ellipse x(t) = Re(X e^{it}), y(t) = Re(Y e^{it}) around each station,
        // horizontal scale so that the largest orbit spans 0.45 of a station spacing.
        let hscale = 0.45 * step / top;
        let grey = RGBColor(60, 60, 60);
        for n in &nodes {
            let (x, y) = (n.dofs[0], n.dofs[1]);
            if major(n) < 0.02 * top {
                continue;
            }
            let pts: Vec<(f64, f64)> = (0..=48)
                .map(|k| {
                    let t = std::f64::consts::TAU * k as f64 / 48.0;
                    let w = Complex64::from_polar(1.0, t);
                    (n.position_m + hscale * (x * w).re, (y * w).re)
                })
                .collect();
            chart
                .draw_series(std::iter::once(PathElement::new(pts, grey.stroke_width(1))))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(Circle::new(
                    (n.position_m + hscale * x.re, y.re),
                    3,
                    grey.filled(),
                )))
                .map_err(e)?;
        }
        if si == 0 {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.9))
                .border_style(RGBColor(150, 150, 150))
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(e)?;
        }
    }
    Ok(())
}
