//! Figures of analysis results (plotters): SVG or PNG chosen by file extension.
//! Owns drawing only; takes finished results and computes nothing physical.

pub mod campbell;
pub mod response;
pub mod shapes;
pub mod stability;

pub use campbell::{campbell_plot, CampbellPlotOptions};
pub use response::{response_plot, ResponsePlotOptions};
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
