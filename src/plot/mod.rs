//! Figures of analysis results (plotters): SVG or PNG chosen by file extension.
//! Owns drawing only; takes finished results and computes nothing physical.

pub mod campbell;

pub use campbell::{campbell_plot, CampbellPlotOptions};

use thiserror::Error;

/// Why a figure could not be written.
#[derive(Debug, Error)]
pub enum PlotError {
    #[error("{file}: unsupported figure type (use .svg or .png)")]
    UnsupportedExtension { file: String },
    #[error("{file}: drawing failed: {message}")]
    Drawing { file: String, message: String },
}
