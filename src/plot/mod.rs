//! Figures of analysis results (plotters): SVG or PNG chosen by file extension.
//! Owns drawing only; takes finished results and computes nothing physical.
