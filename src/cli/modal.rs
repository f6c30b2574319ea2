//! `modal`: the modes at one operating point.

use super::format::{json_number, Format, Solver};
use crate::fem::System;
use crate::modal::{ModalResult, ModalSession, Want};
use crate::model::Model;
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
    /// Input torque on the reference shaft (sets load-dependent mesh stiffness).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    load_nm: f64,
    /// Report the lowest K modes (rigid-body and overdamped ones counted).
    #[arg(long, conflicts_with = "up_to_hz")]
    modes: Option<usize>,
    /// Report every mode with |λ|/2π up to this frequency, and the next one above it
    /// (so the list shows nothing below was left out).
    #[arg(long)]
    up_to_hz: Option<f64>,
    #[arg(long, value_enum, default_value_t = Format::Table)]
    format: Format,
    /// `fast` (default): the modal session picks the method: the dense solve when all
    /// modes are asked for, shift-invert Arnoldi for the lowest modes of a model past
    /// a few hundred DOF; every answer is verified by its residual. `dense`: the full
    /// state-space solve whatever is asked for.
    #[arg(long, value_enum, default_value_t = Solver::Fast)]
    solver: Solver,
    /// Also report in-process wall times (reading and assembling the model; the solve)
    /// and the method the session chose and why. JSON: a `timing` object; other
    /// formats: one line on stderr.
    #[arg(long)]
    timing: bool,
}

pub fn run(args: &ModalArgs) -> anyhow::Result<ExitCode> {
    let start = Instant::now();
    let model = Model::from_file(&args.model)?;
    let system = System::new(&model).context("assembling the model")?;
    let model_ms = ms_since(start);
    let start = Instant::now();
    let op = system.operating_point(args.speed_rpm, args.load_nm)?;
    let want = match (args.modes, args.up_to_hz) {
        (Some(count), _) => Want::Lowest(count),
        (None, Some(hz)) if hz.is_finite() && hz > 0.0 => Want::Cover { up_to_hz: hz },
        (None, Some(hz)) => anyhow::bail!("--up-to-hz {hz}: need a frequency > 0 Hz"),
        (None, None) => Want::All,
    };
    let mut session = ModalSession::new(args.solver.into());
    let result = session.solve(&system, &op, &want).with_context(|| {
        format!(
            "modal solve at {} rpm, {} N·m",
            args.speed_rpm, args.load_nm
        )
    })?;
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
    match args.format {
        Format::Json => {
            let mut out = to_json(&result);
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
        "{:>4} {:>12} {:>12} {:>8} {:>8} {:>5} {:>9} {:>6} {:>10} {:>5} {:>5} {:>5}",
        "mode",
        "freq Hz",
        "damped Hz",
        "zeta",
        "logdec",
        "over",
        "whirl",
        "fwd",
        "kind",
        "lat",
        "ax",
        "tor"
    );
    for m in &r.modes {
        println!(
            "{:>4} {:>12.3} {:>12.3} {:>8.4} {:>8.3} {:>5} {:>9} {:>6.2} {:>10} {:>5.2} {:>5.2} {:>5.2}",
            m.index,
            m.frequency_hz,
            m.damped_frequency_hz,
            m.damping_ratio,
            m.log_dec,
            if m.overdamped { "yes" } else { "" },
            m.whirl.as_str(),
            m.forward_fraction,
            if m.rigid_body { "rigid" } else { m.kind.as_str() },
            m.energy.lateral,
            m.energy.axial,
            m.energy.torsional
        );
    }
}
