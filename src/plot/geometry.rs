//! Rotor geometry figure (`check-model --plot`): one panel per shaft with its profile
//! along the axis, drawn to one scale in both directions and the same for every
//! panel — each element's annuli as trapezoids above and below the centre line (the
//! shaft's own section grey, layers that add stiffness blue, mass-only layers
//! orange), every node on the centre line (file nodes, the numbers `at:` uses, in a
//! bubble), rigid bodies as the uniform disk of the same mass and inertias
//! (radius √(2J_p/m), width √(12(J_d − J_p/2)/m)), gears as their pitch diameter and
//! face width, bearings as triangles under the shaft. Draws a validated
//! [`Model`]; computes nothing physical.

use super::response::{tick, PALETTE};
use super::PlotError;
use crate::model::{Model, Shaft};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Title and size.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometryPlotOptions {
    pub title: String,
    pub width_px: u32,
    pub height_px: u32,
}

/// Writes the geometry figure of `model` to `path` (.svg or .png).
pub fn geometry_plot(
    path: &Path,
    model: &Model,
    options: &GeometryPlotOptions,
) -> Result<(), PlotError> {
    super::render!(path, (options.width_px, options.height_px), |root| draw(
        root, model, options
    ))
}

const OWN: RGBColor = RGBColor(150, 158, 170);
const STIFF_LAYER: RGBColor = PALETTE[0];
const MASS_LAYER: RGBColor = PALETTE[4];
const DISK: RGBColor = PALETTE[2];
const GEAR: RGBColor = PALETTE[3];
const BEARING: RGBColor = PALETTE[1];
const INK: RGBColor = RGBColor(50, 50, 50);

/// Label areas and margin of each panel, px (to size the axes to one scale).
const MARGIN: u32 = 10;
const X_LABELS: u32 = 35;
const Y_LABELS: u32 = 55;
const CAPTION: u32 = 26;

/// Something drawn at a station of a shaft, mm: axial position, half height, width.
struct Body {
    name: String,
    at_mm: f64,
    radius_mm: f64,
    width_mm: f64,
    colour: RGBColor,
}

/// Positions (mm) of a shaft's nodes.
fn positions_mm(shaft: &Shaft) -> Vec<f64> {
    shaft.node_positions_m.iter().map(|p| p * 1e3).collect()
}

/// Largest outer radius of the shaft at local node `k`, mm (either adjacent element).
fn surface_mm(shaft: &Shaft, k: usize) -> f64 {
    let left = k
        .checked_sub(1)
        .and_then(|i| shaft.elements.get(i))
        .map_or(0.0, |e| e.envelope_diameter_m(1.0));
    let right = shaft
        .elements
        .get(k)
        .map_or(0.0, |e| e.envelope_diameter_m(0.0));
    0.5e3 * left.max(right)
}

/// Rigid bodies and gears of shaft `si`, as drawn.
fn bodies(model: &Model, si: usize) -> Vec<Body> {
    let shaft = &model.shafts[si];
    let pos = positions_mm(shaft);
    let local = |n: crate::model::NodeId| n.0 - shaft.first_node.0;
    let mut out = Vec::new();
    for b in model.rigid_bodies.iter().filter(|b| b.shaft == si) {
        let m = b.mass_kg.max(1e-12);
        let r2 = 2.0 * b.polar_inertia_kg_m2 / m;
        let w2 = 12.0 * (b.diametral_inertia_kg_m2 - 0.5 * b.polar_inertia_kg_m2) / m;
        out.push(Body {
            name: b.name.clone(),
            at_mm: pos[local(b.node)],
            radius_mm: 1e3 * r2.max(0.0).sqrt(),
            width_mm: 1e3 * w2.max(0.0).sqrt(),
            colour: DISK,
        });
    }
    for mesh in &model.meshes {
        let g = &mesh.geometry;
        let set = &model.gear_sets[mesh.gear_set];
        for (node, radius, teeth) in [
            (mesh.node_a, g.pitch_radius_a_m(), set.teeth_a),
            (mesh.node_b, g.pitch_radius_b_m(), set.teeth_b),
        ] {
            if model.shaft_of(node) == si {
                out.push(Body {
                    name: format!("{} ({teeth} t)", mesh.name),
                    at_mm: pos[local(node)],
                    radius_mm: 1e3 * radius,
                    width_mm: 1e3 * g.face_width_m,
                    colour: GEAR,
                });
            }
        }
    }
    out
}

/// Room above and below the tallest thing for labels, px.
const LABEL_ROOM: f64 = 45.0;

/// Axial range (from, to) of every shaft and body, and the largest radius of any
/// section or body, mm.
fn extent_mm(model: &Model, bodies: &[Vec<Body>]) -> ((f64, f64), f64) {
    let mut from = 0.0f64;
    let mut to = model
        .shafts
        .iter()
        .map(|s| s.node_positions_m.last().copied().unwrap_or(0.0) * 1e3)
        .fold(1e-3, f64::max);
    for b in bodies.iter().flatten() {
        from = from.min(b.at_mm - 0.5 * b.width_mm);
        to = to.max(b.at_mm + 0.5 * b.width_mm);
    }
    let height = model
        .shafts
        .iter()
        .zip(bodies)
        .map(|(s, b)| {
            (0..s.node_count())
                .map(|k| surface_mm(s, k))
                .chain(b.iter().map(|b| b.radius_mm))
                .fold(1e-3, f64::max)
        })
        .fold(1e-3, f64::max);
    ((from, to), height)
}

/// A figure size for `model` at `width_px`: panels as tall as one scale in both
/// directions needs (each between 220 and 800 px; beyond, the axial range grows).
pub fn geometry_figure_size(model: &Model, width_px: u32) -> (u32, u32) {
    let all: Vec<Vec<Body>> = (0..model.shafts.len()).map(|s| bodies(model, s)).collect();
    let ((from, to), height) = extent_mm(model, &all);
    let length = to - from;
    let plot_w = width_px.saturating_sub(Y_LABELS + 2 * MARGIN).max(50) as f64;
    let scale = 1.1 * length / plot_w;
    let plot_h = 2.0 * height / scale + 2.0 * LABEL_ROOM;
    let panel = (plot_h as u32 + X_LABELS + CAPTION + 2 * MARGIN).clamp(220, 800);
    (
        width_px,
        panel * model.shafts.len().max(1) as u32 + TITLE + LEGEND,
    )
}

/// Height of the figure's title and of the legend row under it, px.
const TITLE: u32 = 40;
const LEGEND: u32 = 26;

/// Greedy label placement: the lowest of stacked rows (13 px apart) where a label of
/// `width` px centred at `x` px does not overlap one already placed; returns the row.
fn row_for(placed: &mut Vec<(f64, f64, usize)>, x: f64, width: f64) -> usize {
    let (a, b) = (x - 0.5 * width - 3.0, x + 0.5 * width + 3.0);
    let row = (0..)
        .find(|&r| !placed.iter().any(|&(p, q, pr)| pr == r && a < q && p < b))
        .unwrap_or(0);
    placed.push((a, b, row));
    row
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    model: &Model,
    options: &GeometryPlotOptions,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(&options.title, ("sans-serif", 20)).map_err(e)?;
    let (keys, root) = root.split_vertically(LEGEND);
    legend(&keys).map_err(e)?;
    let panels = root.split_evenly((model.shafts.len().max(1), 1));
    let all_bodies: Vec<Vec<Body>> = (0..model.shafts.len()).map(|s| bodies(model, s)).collect();
    // One scale (mm per pixel) for both axes and every panel: the longest shaft must fit
    // across, the tallest section or body up and down with room for labels.
    let ((from_mm, to_mm), height_mm) = extent_mm(model, &all_bodies);
    let length_mm = to_mm - from_mm;
    let (pw, ph) = panels.first().map_or((800, 400), |p| p.dim_in_pixel());
    let plot_w = (pw.saturating_sub(Y_LABELS + 2 * MARGIN)).max(50) as f64;
    let plot_h = (ph.saturating_sub(X_LABELS + CAPTION + 2 * MARGIN)).max(50) as f64;
    let scale =
        (1.1 * length_mm / plot_w).max(2.0 * height_mm / (plot_h - 2.0 * LABEL_ROOM).max(10.0));
    let x0 = from_mm - 0.05 * length_mm;
    let x1 = x0 + scale * plot_w;
    let half = 0.5 * scale * plot_h;
    for (si, (shaft, panel)) in model.shafts.iter().zip(panels.iter()).enumerate() {
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!(
                    "shaft {} (speed ratio {:+.4}{})",
                    shaft.name,
                    shaft.speed_ratio,
                    if si == model.reference_shaft {
                        ", reference"
                    } else {
                        ""
                    }
                ),
                ("sans-serif", 16),
            )
            .margin(MARGIN)
            .x_label_area_size(X_LABELS)
            .y_label_area_size(Y_LABELS)
            .build_cartesian_2d(x0..x1, -half..half)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("Axial position (mm)")
            .y_desc("Radius (mm)")
            .label_style(("sans-serif", 12))
            .axis_desc_style(("sans-serif", 13))
            .light_line_style(RGBColor(244, 244, 244))
            .x_label_formatter(&|v| tick(v.round()))
            .y_label_formatter(&|v| tick(v.round()))
            .draw()
            .map_err(e)?;
        let pos = positions_mm(shaft);
        // Sections: every annulus of every element, above and below the centre line.
        for (k, el) in shaft.elements.iter().enumerate() {
            let (s0, s1) = (pos[k], pos[k + 1]);
            for (li, a) in el.layers.iter().enumerate() {
                let colour = if li == 0 {
                    OWN
                } else if a.adds_stiffness {
                    STIFF_LAYER
                } else {
                    MASS_LAYER
                };
                let (ro, ri) = (
                    [0.5e3 * a.outer_diameter_m[0], 0.5e3 * a.outer_diameter_m[1]],
                    [0.5e3 * a.inner_diameter_m[0], 0.5e3 * a.inner_diameter_m[1]],
                );
                for sign in [1.0, -1.0] {
                    let pts = vec![
                        (s0, sign * ri[0]),
                        (s0, sign * ro[0]),
                        (s1, sign * ro[1]),
                        (s1, sign * ri[1]),
                    ];
                    let fill = if li == 0 {
                        colour.filled()
                    } else {
                        colour.mix(0.55).filled()
                    };
                    chart
                        .draw_series(std::iter::once(Polygon::new(pts.clone(), fill)))
                        .map_err(e)?;
                    let mut outline = pts;
                    outline.push(outline[0]);
                    chart
                        .draw_series(std::iter::once(PathElement::new(
                            outline,
                            INK.mix(0.7).stroke_width(1),
                        )))
                        .map_err(e)?;
                }
            }
        }
        // Rigid bodies and gears, centred on their stations; labels in rows that do not
        // overlap, a gear body's own label left to its gear's.
        let mut placed = Vec::new();
        let mut order: Vec<&Body> = all_bodies[si].iter().collect();
        order.sort_by(|a, b| a.at_mm.total_cmp(&b.at_mm));
        for b in order {
            let w = b.width_mm.max(2.0 * scale);
            let (l, r) = (b.at_mm - 0.5 * w, b.at_mm + 0.5 * w);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(l, -b.radius_mm), (r, b.radius_mm)],
                    b.colour.mix(0.25).filled(),
                )))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(l, -b.radius_mm), (r, b.radius_mm)],
                    b.colour.stroke_width(1),
                )))
                .map_err(e)?;
            let geared = b.colour != GEAR
                && all_bodies[si]
                    .iter()
                    .any(|g| g.colour == GEAR && g.at_mm == b.at_mm);
            if geared {
                continue;
            }
            let row = row_for(
                &mut placed,
                b.at_mm / scale,
                6.0 * b.name.chars().count() as f64,
            );
            let style = TextStyle::from(("sans-serif", 11).into_font())
                .color(&b.colour)
                .pos(Pos::new(HPos::Center, VPos::Bottom));
            // Above whatever is tallest at this station.
            let top = all_bodies[si]
                .iter()
                .filter(|o| o.at_mm == b.at_mm)
                .fold(b.radius_mm, |t, o| t.max(o.radius_mm));
            let label = EmptyElement::at((b.at_mm, top))
                + Text::new(b.name.clone(), (0, -3 - 13 * row as i32), style);
            chart.draw_series(std::iter::once(label)).map_err(e)?;
        }
        // Centre line.
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x0, 0.0), (x1, 0.0)],
                8,
                4,
                INK.mix(0.5).stroke_width(1),
            ))
            .map_err(e)?;
        // Bearings: a triangle under the shaft surface, its name below.
        for b in model.bearings.iter().filter(|b| b.shaft == si) {
            let k = b.node.0 - shaft.first_node.0;
            let at = (pos[k], -surface_mm(shaft, k));
            let triangle = EmptyElement::at(at)
                + Polygon::new(vec![(0, 0), (-8, 14), (8, 14)], BEARING.mix(0.8).filled())
                + PathElement::new(vec![(-11, 17), (11, 17)], BEARING.stroke_width(2))
                + Text::new(
                    b.name.clone(),
                    (0, 20),
                    TextStyle::from(("sans-serif", 11).into_font())
                        .color(&BEARING)
                        .pos(Pos::new(HPos::Center, VPos::Top)),
                );
            chart.draw_series(std::iter::once(triangle)).map_err(e)?;
        }
        // Nodes: a dot at each, the file nodes numbered in a bubble.
        for &p in &pos {
            chart
                .draw_series(std::iter::once(Circle::new((p, 0.0), 2, INK.filled())))
                .map_err(e)?;
        }
        for (k, n) in shaft.file_nodes.iter().enumerate() {
            let p = pos[n.0 - shaft.first_node.0];
            let bubble = EmptyElement::at((p, 0.0))
                + Circle::new((0, 0), 8, WHITE.filled())
                + Circle::new((0, 0), 8, INK.stroke_width(1))
                + Text::new(
                    k.to_string(),
                    (0, 0),
                    TextStyle::from(("sans-serif", 11).into_font())
                        .color(&INK)
                        .pos(Pos::new(HPos::Center, VPos::Center)),
                );
            chart.draw_series(std::iter::once(bubble)).map_err(e)?;
        }
    }
    Ok(())
}

/// The legend: one row of keys under the title, clear of every panel.
fn legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let entries: [(&str, RGBColor, f64); 6] = [
        ("shaft section", OWN, 1.0),
        ("layer adding stiffness", STIFF_LAYER, 0.55),
        ("layer adding mass only", MASS_LAYER, 0.55),
        ("rigid body (disk of equal mass and inertias)", DISK, 0.4),
        ("gear (pitch diameter × face width)", GEAR, 0.4),
        ("bearing", BEARING, 0.8),
    ];
    let mut x = Y_LABELS as i32 + MARGIN as i32;
    let y = (LEGEND / 2) as i32;
    for (name, colour, alpha) in entries {
        area.draw(&Rectangle::new(
            [(x, y - 5), (x + 18, y + 5)],
            colour.mix(alpha).filled(),
        ))?;
        area.draw(&Rectangle::new(
            [(x, y - 5), (x + 18, y + 5)],
            INK.mix(0.6).stroke_width(1),
        ))?;
        area.draw(&Text::new(
            name.to_string(),
            (x + 24, y),
            TextStyle::from(("sans-serif", 12).into_font())
                .color(&INK)
                .pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
        x += 24 + 7 * name.chars().count() as i32 + 22;
    }
    Ok(())
}
