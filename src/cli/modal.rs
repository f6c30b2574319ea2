//! `modal`: the modes at one operating point.

use super::format::{json_number, Format, Solver};
use crate::fem::System;
use crate::modal::{self, ModalOptions, ModalResult};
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
    /// Report the lowest K modes.
    #[arg(long)]
    modes: Option<usize>,
    #[arg(long, value_enum, default_value_t = Format::Table)]
    format: Format,
    /// `dense`: full state-space eigen-solution (all modes). `fast`: shift-invert
    /// Arnoldi for the lowest `--modes` (default 30), checked against dense in the tests.
    #[arg(long, value_enum, default_value_t = Solver::Dense)]
    solver: Solver,
    /// Also report in-process wall times: reading and assembling the model, and the
    /// solve (operating point + eigen-solution). JSON: a `timing` object; other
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
    let options = ModalOptions {
        mode_count: args.modes,
    };
    let result = match args.solver {
        Solver::Dense => modal::solve(&system, &op, &options),
        Solver::Fast => modal::arnoldi::solve_lowest(&system, &op, &options),
    }
    .with_context(|| {
        format!(
            "modal solve at {} rpm, {} N·m",
            args.speed_rpm, args.load_nm
        )
    })?;
    let timing = args.timing.then(|| {
        json!({
            "model_ms": model_ms,
            "solve_ms": ms_since(start),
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
