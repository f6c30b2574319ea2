//! Figures of analysis results (plotters): SVG or PNG chosen by file extension.
//! Owns drawing only; takes finished results and computes nothing physical.

pub mod campbell;
pub mod geometry;
pub mod response;
pub mod shapes;
pub mod stability;

pub use campbell::{campbell_plot, CampbellPlotOptions};
pub use geometry::{geometry_figure_size, geometry_plot, GeometryPlotOptions};
pub use response::{mesh_response_plot, response_plot, ResponsePlotOptions};
pub use shapes::{mode_shape_plot, ModeShapePlotOptions};
pub use stability::{stability_plot, StabilityPlotOptions};

use thiserror::Error;

/// Why a figure could not be written.
#[derive(Debug, Error)]
pub enum PlotError {
    #[error("{file}: unsupported figure type (use .svg or .png)")]
    UnsupportedExtension { file: String },
    #[error("{file}: drawing failed: {message}")]
    Drawing { file: String, message: String },
}

/// Draws with `$draw(&root)` on an SVG or PNG backend chosen by the extension of
/// `$path`, then writes the file.
macro_rules! render {
    ($path:expr, $size:expr, $draw:expr) => {{
        let path: &std::path::Path = $path;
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
