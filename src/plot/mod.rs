//! Figures of analysis results (plotters): SVG or PNG chosen by file extension.
//! Owns drawing only; takes finished results and computes nothing physical.

pub mod campbell;
pub mod geometry;
pub mod response;
pub mod shapes;
pub mod simulation;
pub mod stability;

pub use campbell::{campbell_plot, CampbellPlotOptions};
pub use geometry::{geometry_figure_size, geometry_plot, GeometryPlotOptions};
pub use response::{mesh_response_plot, response_plot, ResponsePlotOptions};
pub use shapes::{mode_shape_plot, ModeShapePlotOptions};
pub use simulation::simulation_plot;
pub use stability::{stability_plot, StabilityPlotOptions};

use thiserror::Error;

/// Why a figure could not be written.
#[derive(Debug, Error)]
pub enum PlotError {
    #[error("{file}: unsupported figure type (use .svg or .png)")]
    UnsupportedExtension { file: String },
    #[error("{file}: drawing failed: {message}")]
    Drawing { file: String, message: String },
    #[error("{file}: cannot create its folder: {source}")]
    Folder {
        file: String,
        source: std::io::Error,
    },
}

/// Creates the folders of a figure's path (`--plot out/campbell.svg` into a fresh
/// `out/`), as `replay --out` creates its own; the backends only open the file.
pub fn create_parent(path: &std::path::Path) -> Result<(), PlotError> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => {
            std::fs::create_dir_all(dir).map_err(|source| PlotError::Folder {
                file: path.display().to_string(),
                source,
            })
        }
        _ => Ok(()),
    }
}

/// Draws with `$draw(&root)` on an SVG or PNG backend chosen by the extension of
/// `$path`, then writes the file.
macro_rules! render {
    ($path:expr, $size:expr, $draw:expr) => {{
        let path: &std::path::Path = $path;
        $crate::plot::create_parent(path)?;
        let file = path.display().to_string();
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let fail = |message: String| $crate::plot::PlotError::Drawing {
            file: file.clone(),
            message,
        };
        match ext.as_deref() {
            Some("svg") => {
                let root = SVGBackend::new(path, $size).into_drawing_area();
                $draw(&root).map_err(fail)?;
                root.present().map_err(|e| fail(e.to_string()))
            }
            Some("png") => {
                let root = BitMapBackend::new(path, $size).into_drawing_area();
                $draw(&root).map_err(fail)?;
                root.present().map_err(|e| fail(e.to_string()))
            }
            _ => Err($crate::plot::PlotError::UnsupportedExtension { file }),
        }
    }};
}
pub(crate) use render;

/// A chart with `f64` axes, as every figure here builds them.
pub(crate) type Chart<'a, DB> = plotters::prelude::ChartContext<
    'a,
    DB,
    plotters::prelude::Cartesian2d<
        plotters::coord::types::RangedCoordf64,
        plotters::coord::types::RangedCoordf64,
    >,
>;

/// Pixel width of `text` in a sans-serif font of `size_px`, generously (plotters'
/// SVG backend has no font metrics): 0.54 em a character.
pub(crate) fn label_width_px(text: &str, size_px: u32) -> i32 {
    (text.chars().count() as f64 * 0.54 * f64::from(size_px)).ceil() as i32
}

/// Two dashes of a legend key, in pixels relative to the key's anchor.
pub(crate) type DashedKey<DB> = plotters::element::ComposedElement<
    (i32, i32),
    DB,
    plotters::element::PathElement<(i32, i32)>,
    plotters::element::PathElement<(i32, i32)>,
>;

/// A legend key for a dashed line: two dashes, as the plot draws it (a solid
/// key would tell of a solid line).
pub(crate) fn dashed_key<DB: plotters::prelude::DrawingBackend>(
    (x, y): (i32, i32),
    style: plotters::style::ShapeStyle,
) -> DashedKey<DB> {
    use plotters::element::{EmptyElement, PathElement};
    EmptyElement::at((x, y))
        + PathElement::new(vec![(0, 0), (8, 0)], style)
        + PathElement::new(vec![(13, 0), (21, 0)], style)
}

/// Vertical positions for labels that want to sit at `targets` (pixels, any
/// order): each keeps its target where no other label is within `gap`; labels
/// closer than that are laid out `gap` apart, as a block centred on their targets,
/// and kept inside `lo..=hi`. The result is in the order of `targets`; drawing a
/// leader from each label to its target keeps the pairing readable.
pub(crate) fn spread_labels(targets: &[i32], gap: i32, lo: i32, hi: i32) -> Vec<i32> {
    let n = targets.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&i| targets[i]);
    let t: Vec<f64> = order.iter().map(|&i| f64::from(targets[i])).collect();
    let g = f64::from(gap);
    // Blocks of consecutive labels: (first, len, top).
    let mut blocks: Vec<(usize, usize, f64)> = Vec::new();
    for k in 0..n {
        blocks.push((k, 1, t[k]));
        while let [.., (f1, l1, top1), (_, l2, top2)] = blocks[..] {
            if top1 + l1 as f64 * g <= top2 {
                break;
            }
            let len = l1 + l2;
            let top = (f1..f1 + len)
                .map(|j| t[j] - (j - f1) as f64 * g)
                .sum::<f64>()
                / len as f64;
            blocks.truncate(blocks.len() - 2);
            blocks.push((f1, len, top));
        }
    }
    let mut pos: Vec<f64> = vec![0.0; n];
    for (first, len, top) in blocks {
        for (k, p) in pos[first..first + len].iter_mut().enumerate() {
            *p = top + k as f64 * g;
        }
    }
    // Inside the bounds, still `gap` apart (forward from the top, back from the bottom).
    for k in 0..n {
        let floor = if k == 0 {
            f64::from(lo)
        } else {
            pos[k - 1] + g
        };
        pos[k] = pos[k].max(floor);
    }
    for k in (0..n).rev() {
        let ceil = if k + 1 == n {
            f64::from(hi)
        } else {
            pos[k + 1] - g
        };
        pos[k] = pos[k].min(ceil);
    }
    let mut out = vec![0; n];
    for (k, &i) in order.iter().enumerate() {
        out[i] = pos[k].round() as i32;
    }
    out
}

/// The pixel of chart point `at` in the coordinates `area` draws in: the chart
/// gives backend pixels, an area draws relative to its own top-left corner (a
/// panel below a title is offset by the title's height).
pub(crate) fn pixel_in<DB: plotters::prelude::DrawingBackend>(
    area: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    chart: &Chart<'_, DB>,
    at: (f64, f64),
) -> (i32, i32) {
    let corner = area.get_base_pixel();
    let p = chart.backend_coord(&at);
    (p.0 - corner.0, p.1 - corner.1)
}

/// The grid, tick labels and axis titles of the response and stability figures
/// (an empty title draws none).
pub(crate) fn draw_axes<DB: plotters::prelude::DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x_desc: &str,
    y_desc: &str,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 16))
        .light_line_style(plotters::style::RGBColor(235, 235, 235))
        .x_label_formatter(&|v| response::tick(*v))
        .y_label_formatter(&|v| response::tick(*v))
        .draw()
        .map_err(drawing_error)
}

/// A drawing error as the figures report it.
pub(crate) fn drawing_error<E: std::error::Error + Send + Sync>(
    e: plotters::prelude::DrawingAreaErrorKind<E>,
) -> String {
    e.to_string()
}

/// Shades the operating envelope [min, max continuous] (clamped to the speed axis
/// `x0..x1`) over `y0..y1`, with a legend entry `label`.
pub(crate) fn shade_envelope<DB: plotters::prelude::DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    env: &crate::model::OperatingEnvelope,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    label: &str,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    use plotters::prelude::*;
    let lo = env.min_speed_rpm.clamp(x0, x1);
    let hi = env.max_continuous_speed_rpm.clamp(x0, x1);
    if hi > lo {
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(lo, y0), (hi, y1)],
                RGBColor(120, 200, 120).mix(0.12).filled(),
            )))
            .map_err(drawing_error)?
            .label(label)
            .legend(|(x, y)| {
                Rectangle::new(
                    [(x, y - 6), (x + 20, y + 6)],
                    RGBColor(120, 200, 120).mix(0.3).filled(),
                )
            });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::spread_labels;

    #[test]
    fn lone_labels_stay_and_close_ones_spread_about_their_targets() {
        // Far apart: unchanged, in the caller's order.
        assert_eq!(
            spread_labels(&[300, 100, 200], 12, 0, 1000),
            [300, 100, 200]
        );
        // Three within 4 px of each other: 12 px apart, centred on their mean (102).
        let p = spread_labels(&[104, 100, 102], 12, 0, 1000);
        let mut s = p.clone();
        s.sort_unstable();
        assert_eq!(s, [90, 102, 114]);
        // The lowest target gets the lowest position (order of the targets kept).
        assert_eq!(p, [114, 90, 102]);
        // Pushed inside the bounds and still apart.
        assert_eq!(spread_labels(&[2, 3], 12, 0, 1000), [0, 12]);
        assert_eq!(spread_labels(&[999, 998], 12, 0, 1000), [1000, 988]);
        // A block that meets a neighbour merges with it.
        let p = spread_labels(&[100, 101, 113], 12, 0, 1000);
        assert!(p.windows(2).all(|w| w[1] - w[0] >= 12), "{p:?}");
    }
}
