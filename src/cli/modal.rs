//! `modal`: the modes at one operating point.

use super::format::{Format, SolverArg};
use crate::analysis::shapes::mode_shape;
use crate::modal::ModalResult;
use crate::model::Model;
use crate::plot::{mode_shape_plot, ModeShapePlotOptions};
use crate::report::{self, ModalRequest};
use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct ModalArgs {
    /// Machine description file (YAML).
    #[arg(long)]
    model: PathBuf,
    /// Speed of the model's reference (input) shaft.
    #[arg(long, allow_negative_numbers = true)]
    speed_rpm: f64,
    /// Input torque on the reference shaft (sets load-dependent mesh stiffness)
    /// [default: the model's rated load, as every analysis command].
    #[arg(long, allow_negative_numbers = true)]
    load_nm: Option<f64>,
    /// Report the lowest K modes (rigid-body and overdamped ones counted).
    #[arg(long, conflicts_with = "up_to_hz")]
    modes: Option<usize>,
    /// Report every mode with |λ|/2π up to this frequency, and the next one above it
    /// (so the list shows nothing below was left out).
    #[arg(long)]
    up_to_hz: Option<f64>,
    #[arg(long, value_enum, default_value_t = Format::Table)]
    format: Format,
    /// No progress output on stderr (one modal solve shows none; accepted as by every
    /// analysis command). Warnings and errors still print.
    #[arg(long)]
    quiet: bool,
    /// `fast` (default): the modal session picks the method: the dense solve when all
    /// modes are asked for, shift-invert Arnoldi for the lowest modes of a model past
    /// a few hundred DOF; every answer is verified by its residual. `dense`: the full
    /// state-space solve whatever is asked for.
    #[arg(long, value_enum, default_value_t = SolverArg::Fast)]
    solver: SolverArg,
    /// Also report in-process wall times (reading and assembling the model; the solve)
    /// and the method the session chose and why. JSON: a `timing` object; other
    /// formats: one line on stderr.
    #[arg(long)]
    timing: bool,
    /// JSON: add each mode's complex shape per node (`"shape"`), normalised so the
    /// largest translational amplitude (x, y or z over all nodes) is 1 + 0i.
    #[arg(long)]
    shapes: bool,
    /// Draw mode K (its `index`) to FILE (.svg or .png): the deflected shape along
    /// each shaft and the orbit at every node.
    #[arg(long, num_args = 2, value_names = ["K", "FILE"])]
    plot_mode: Option<Vec<String>>,
}

pub fn run(args: &ModalArgs) -> anyhow::Result<ExitCode> {
    let file = super::format::read_model(&args.model)?;
    let req = ModalRequest {
        speed_rpm: args.speed_rpm,
        load_nm: args.load_nm,
        modes: args.modes,
        up_to_hz: args.up_to_hz,
        solver: args.solver.into(),
        shapes: args.shapes && args.format == Format::Json,
        timing: args.timing,
    };
    let report = report::modal(&file, &req, &|| {})?;
    let result = &report.result;
    if !result.verified {
        eprintln!(
            "warning: the modes fail their residual check (worst relative residual {:.1e}); \
             the frequencies may be inaccurate",
            result.worst_residual
        );
    }
    if let Some(spec) = &args.plot_mode {
        plot_mode(&file.model, result, spec, args.speed_rpm)?;
    }
    match args.format {
        Format::Json => println!("{}", report.to_json_pretty()?),
        Format::Csv => print_csv(result),
        Format::Table => print_table(result),
    }
    if let (Some(t), false) = (report.timing_json(), args.format == Format::Json) {
        eprintln!("timing: {t}");
    }
    Ok(ExitCode::SUCCESS)
}

/// `--plot-mode K FILE`: mode K's deflected shape along each shaft and its orbits.
fn plot_mode(
    model: &Model,
    result: &ModalResult,
    spec: &[String],
    speed_rpm: f64,
) -> anyhow::Result<()> {
    let k: usize = spec[0]
        .parse()
        .with_context(|| format!("--plot-mode {}: not a mode index", spec[0]))?;
    let mode = result.modes.get(k).with_context(|| {
        format!(
            "--plot-mode {k}: the solve reported modes 0..{}",
            result.modes.len()
        )
    })?;
    let shape = mode_shape(model, &mode.shape);
    mode_shape_plot(
        std::path::Path::new(&spec[1]),
        model,
        &shape,
        &ModeShapePlotOptions {
            title: format!(
                "{}: mode {k}, {:.2} Hz, ζ {:.4}, {} {}, {:.0} rpm",
                model.name,
                mode.frequency_hz,
                mode.damping_ratio,
                mode.whirl.as_str(),
                mode.kind.as_str(),
                speed_rpm
            ),
            width_px: 1300,
            height_px: 420 * model.shafts.len() as u32 + 80,
        },
    )?;
    Ok(())
}

fn print_csv(r: &ModalResult) {
    println!("index,frequency_hz,damped_frequency_hz,damping_ratio,log_dec,overdamped,rigid_body,whirl,forward_fraction,kind,lateral,axial,torsional");
    for m in &r.modes {
        println!(
            "{},{:.6},{:.6},{:.6},{},{},{},{},{:.4},{},{:.4},{:.4},{:.4}",
            m.index,
            m.frequency_hz,
            m.damped_frequency_hz,
            m.damping_ratio,
            if m.log_dec.is_finite() {
                format!("{:.6}", m.log_dec)
            } else {
                "inf".into()
            },
            m.overdamped,
            m.rigid_body,
            m.whirl.as_str(),
            m.forward_fraction,
            m.kind.as_str(),
            m.energy.lateral,
            m.energy.axial,
            m.energy.torsional
        );
    }
}

fn print_table(r: &ModalResult) {
    println!(
        "speed {:.1} rpm, load {:.1} N·m, {} DOF",
        r.speed_rpm, r.load_nm, r.dof
    );
    println!(
        "{:>4} {:>12} {:>12} {:>8} {:>8} {:>10} {:>9} {:>6} {:>10} {:>5} {:>5} {:>5}",
        "mode",
        "freq Hz",
        "damped Hz",
        "zeta",
        "logdec",
        "note",
        "whirl",
        "fwd",
        "kind",
        "lat",
        "ax",
        "tor"
    );
    for m in &r.modes {
        println!(
            "{:>4} {:>12.3} {:>12.3} {:>8.4} {:>8.3} {:>10} {:>9} {:>6.2} {:>10} {:>5.2} {:>5.2} {:>5.2}",
            m.index,
            m.frequency_hz,
            m.damped_frequency_hz,
            m.damping_ratio,
            m.log_dec,
            if m.rigid_body {
                "rigid"
            } else if m.overdamped {
                "overdamped"
            } else {
                ""
            },
            m.whirl.as_str(),
            m.forward_fraction,
            m.kind.as_str(),
            m.energy.lateral,
            m.energy.axial,
            m.energy.torsional
        );
    }
}
