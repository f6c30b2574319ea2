//! `modal`: the modes at one operating point.

use super::format::{json_number, Format, SolverArg};
use crate::analysis::shapes::{mode_shape, pedestal_shapes, NodeShape};
use crate::fem::System;
use crate::modal::{ModalResult, ModalSession, Want};
use crate::model::Model;
use crate::plot::{mode_shape_plot, ModeShapePlotOptions};
use anyhow::Context;
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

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
    let start = Instant::now();
    let model = super::format::load_model(&args.model)?;
    let system = System::new(&model).context("assembling the model")?;
    let model_ms = ms_since(start);
    let start = Instant::now();
    let load_nm = args.load_nm.unwrap_or(model.operating.rated_load_nm);
    let op = system.operating_point(args.speed_rpm, load_nm)?;
    let want = match (args.modes, args.up_to_hz) {
        (Some(count), _) => Want::Lowest(count),
        (None, Some(hz)) if hz.is_finite() && hz > 0.0 => Want::Cover { up_to_hz: hz },
        (None, Some(hz)) => anyhow::bail!("--up-to-hz {hz}: need a frequency > 0 Hz"),
        (None, None) => Want::All,
    };
    let mut session = ModalSession::new(args.solver.into());
    let result = session
        .solve(&system, &op, &want)
        .with_context(|| format!("modal solve at {} rpm, {} N·m", args.speed_rpm, load_nm))?;
    let solve_ms = ms_since(start);
    if !result.verified {
        eprintln!(
            "warning: the modes fail their residual check (worst relative residual {:.1e}); \
             the frequencies may be inaccurate",
            result.worst_residual
        );
    }
    let timing = args.timing.then(|| {
        let choice = session.last_choice();
        json!({
            "model_ms": model_ms,
            "solve_ms": solve_ms,
            "method": choice.map(|c| c.method.as_str()),
            "reason": choice.map(|c| c.reason),
            "verified": result.verified,
            "worst_residual": json_number(result.worst_residual),
        })
    });
    if let Some(spec) = &args.plot_mode {
        let k: usize = spec[0]
            .parse()
            .with_context(|| format!("--plot-mode {}: not a mode index", spec[0]))?;
        let mode = result.modes.get(k).with_context(|| {
            format!(
                "--plot-mode {k}: the solve reported modes 0..{}",
                result.modes.len()
            )
        })?;
        let shape = mode_shape(&model, &mode.shape);
        mode_shape_plot(
            std::path::Path::new(&spec[1]),
            &model,
            &shape,
            &ModeShapePlotOptions {
                title: format!(
                    "{}: mode {k}, {:.2} Hz, ζ {:.4}, {} {}, {:.0} rpm",
                    model.name,
                    mode.frequency_hz,
                    mode.damping_ratio,
                    mode.whirl.as_str(),
                    mode.kind.as_str(),
                    args.speed_rpm
                ),
                width_px: 1300,
                height_px: 420 * model.shafts.len() as u32 + 80,
            },
        )?;
    }
    match args.format {
        Format::Json => {
            let mut out = to_json(&result);
            if args.shapes {
                if let Some(modes) = out["modes"].as_array_mut() {
                    for (j, m) in modes.iter_mut().zip(&result.modes) {
                        j["shape"] = shape_json(&model, &mode_shape(&model, &m.shape));
                        if model.pedestal_count() > 0 {
                            j["pedestal_shape"] = pedestal_json(&model, &m.shape);
                        }
                    }
                }
            }
            if let Some(t) = &timing {
                out["timing"] = t.clone();
            }
            println!("{}", serde_json::to_string_pretty(&out)?)
        }
        Format::Csv => print_csv(&result),
        Format::Table => print_table(&result),
    }
    if let (Some(t), false) = (&timing, args.format == Format::Json) {
        eprintln!("timing: {t}");
    }
    Ok(ExitCode::SUCCESS)
}

/// Milliseconds since `start`, for `--timing`.
pub(super) fn ms_since(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e3
}

/// The documented JSON shape of `modal`.
pub fn to_json(r: &ModalResult) -> serde_json::Value {
    json!({
        "speed_rpm": r.speed_rpm,
        "load_nm": r.load_nm,
        "dof": r.dof,
        "verified": r.verified,
        "worst_residual": json_number(r.worst_residual),
        "modes": r.modes.iter().map(|m| json!({
            "index": m.index,
            "frequency_hz": json_number(m.frequency_hz),
            "damped_frequency_hz": json_number(m.damped_frequency_hz),
            "damping_ratio": json_number(m.damping_ratio),
            "log_dec": json_number(m.log_dec),
            "overdamped": m.overdamped,
            "rigid_body": m.rigid_body,
            "whirl": m.whirl.as_str(),
            "forward_fraction": json_number(m.forward_fraction),
            "kind": m.kind.as_str(),
            "relative_residual": json_number(m.relative_residual),
            "componentwise_residual": json_number(m.componentwise_residual),
            "energy": {
                "lateral": json_number(m.energy.lateral),
                "axial": json_number(m.energy.axial),
                "torsional": json_number(m.energy.torsional),
            },
        })).collect::<Vec<_>>(),
    })
}

/// `[{"shaft", "node", "file_node", "position_m", "x": [re, im], …}]` of a normalised
/// shape: `node` is the FE node's index along its shaft, `file_node` the node number
/// of the description file (`at:`, `SHAFT:NODE`) or null for a node `subdivide` made.
fn shape_json(model: &Model, shape: &[NodeShape]) -> serde_json::Value {
    let c = |z: num_complex::Complex64| json!([json_number(z.re), json_number(z.im)]);
    serde_json::Value::Array(
        shape
            .iter()
            .map(|n| {
                json!({
                    "shaft": model.shafts[n.shaft].name,
                    "node": n.local_node,
                    "file_node": n.file_node,
                    "position_m": n.position_m,
                    "x": c(n.dofs[0]), "y": c(n.dofs[1]), "z": c(n.dofs[2]),
                    "rx": c(n.dofs[3]), "ry": c(n.dofs[4]), "rz": c(n.dofs[5]),
                })
            })
            .collect(),
    )
}

/// `[{"bearing", "x": [re, im], "y": [re, im]}]`: each pedestal's motion in the scale
/// of [`shape_json`].
fn pedestal_json(model: &Model, phi: &[num_complex::Complex64]) -> serde_json::Value {
    let c = |z: num_complex::Complex64| json!([json_number(z.re), json_number(z.im)]);
    serde_json::Value::Array(
        pedestal_shapes(model, phi)
            .iter()
            .map(|p| {
                json!({
                    "bearing": model.bearings[p.bearing].name,
                    "x": c(p.dofs[0]), "y": c(p.dofs[1]),
                })
            })
            .collect(),
    )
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
