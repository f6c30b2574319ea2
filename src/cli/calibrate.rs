//! `calibrate`: fit named parameters of a machine file to modal targets and write
//! the updated file. Maps the arguments to a `report::CalibrateRequest`, runs it,
//! writes `--output` and prints.

use super::format::TableOrJson;
use super::sweep::Progress;
use crate::analysis::calibrate::{Fit, Pairing};
use crate::report::{CalibrateRequest, CalibrationRun};
use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PairingArg {
    /// Highest MAC with the shape of the last accepted iteration.
    Mac,
    /// Nearest frequency among the selected modes at every iteration.
    Frequency,
}

#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {
    /// Machine description file (YAML) holding the start values.
    #[arg(long)]
    model: PathBuf,
    /// Targets: a YAML file (`operating`, `parameters`, `targets`, `options`) or a
    /// CSV of tap-test frequencies (header with `frequency_hz` and optionally
    /// `name`, `kind`, `whirl`, `damping_ratio`, `weight`, `speed_rpm`, `load_nm`)
    /// or of critical speeds (`critical_order`, `critical_speed_rpm`: the
    /// resonances.csv of `replay --vibration-topic`).
    #[arg(long)]
    targets: PathBuf,
    /// A parameter to fit, `PATH=LOWER..UPPER` (e.g.
    /// `bearings[0].stiffness.x_x=1e7..1e9`); repeatable, added to the file's.
    #[arg(long = "param")]
    params: Vec<String>,
    /// Default speed of the targets (a CSV or a YAML file without `operating`).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    speed_rpm: f64,
    /// Default input torque of the targets.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    load_nm: f64,
    /// Write the updated machine file here (each calibrated value marked by a comment).
    #[arg(long)]
    output: Option<PathBuf>,
    #[arg(long, value_enum, default_value_t = TableOrJson::Table)]
    format: TableOrJson,
    /// No progress bar over the starts (it is also off when stderr is not a terminal).
    #[arg(long)]
    quiet: bool,
    /// Override the file's iteration limit.
    #[arg(long)]
    max_iterations: Option<usize>,
    /// Fit from N starts (the file's values and N − 1 Latin-hypercube samples of the
    /// bounds, in parallel); the lowest cost wins.
    #[arg(long)]
    starts: Option<usize>,
    /// Seed of the multi-start samples.
    #[arg(long)]
    seed: Option<u64>,
    /// Override the file's pairing of targets with modes.
    #[arg(long, value_enum)]
    pairing: Option<PairingArg>,
    /// Solve every point densely (all modes) instead of the session's fast choice.
    #[arg(long)]
    dense: bool,
}

/// Exit code 0: fitted, every parameter identifiable; 2: fitted, but a parameter
/// is unidentifiable from these targets; 1: error.
pub fn run(args: &CalibrateArgs) -> anyhow::Result<ExitCode> {
    let req = CalibrateRequest {
        targets: args.targets.clone(),
        params: args.params.clone(),
        speed_rpm: args.speed_rpm,
        load_nm: args.load_nm,
        max_iterations: args.max_iterations,
        starts: args.starts,
        seed: args.seed,
        pairing: args.pairing.map(|p| match p {
            PairingArg::Mac => Pairing::Mac,
            PairingArg::Frequency => Pairing::Frequency,
        }),
        dense: args.dense,
    };
    let run = CalibrationRun::prepare(&args.model, &req)?;
    let progress = Progress::new(run.starts() as u64, args.quiet, "calibrate: starts");
    let report = run.run(&|| progress.tick());
    progress.finish();
    let report = report?;
    if let Some(out) = &args.output {
        let text = report.updated_machine_file()?;
        super::format::create_parent(out)?;
        std::fs::write(out, text).with_context(|| format!("writing {}", out.display()))?;
    }
    match args.format {
        TableOrJson::Json => println!("{}", report.to_json_pretty()?),
        TableOrJson::Table => print_table(&report.fit, report.problem.options.max_iterations),
    }
    Ok(if report.any_unidentifiable() {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
}

fn print_table(f: &Fit, max_iterations: usize) {
    let outcome = if f.converged {
        "converged".to_string()
    } else if f.iterations >= max_iterations {
        format!("not converged: stopped at the iteration limit ({max_iterations}; raise it with --max-iterations)")
    } else {
        "not converged: stalled (no damped step lowered the cost, yet the gradient within the bounds has not vanished; see the README)".to_string()
    };
    println!(
        "cost {:.4e} -> {:.4e}, {} iterations, {outcome}",
        f.initial_cost, f.cost, f.iterations,
    );
    if f.starts.len() > 1 {
        let mut costs: Vec<f64> = f.starts.iter().filter_map(|s| s.cost).collect();
        costs.sort_by(f64::total_cmp);
        let near = costs.iter().filter(|&&c| c <= 1.01 * f.cost).count();
        let failed = f.starts.iter().filter(|s| s.cost.is_none()).count();
        let shown: Vec<String> = costs.iter().take(8).map(|c| format!("{c:.4e}")).collect();
        println!(
            "best of {} starts: start {} (0 = the file's values); {near} within 1 % of the best cost, {failed} failed (a trial model without a mode some target's selector accepts, or one that does not validate); lowest costs {}",
            f.starts.len(),
            f.best_start,
            shown.join(", ")
        );
    }
    println!("\nparameters");
    println!(
        "{:<44} {:>13} {:>13} {:>13} {:>13} {:>9}  note",
        "path", "initial", "fitted", "lower", "upper", "1σ %"
    );
    for p in &f.parameters {
        let mut note = p.note.clone().unwrap_or_default();
        if p.at_bound {
            note = format!("AT BOUND {note}");
        }
        println!(
            "{:<44} {:>13.6e} {:>13.6e} {:>13.4e} {:>13.4e} {:>9.3}  {}",
            p.path,
            p.initial,
            p.value,
            p.lower,
            p.upper,
            100.0 * p.relative_std,
            note
        );
    }
    println!("\nresiduals");
    println!(
        "{:<28} {:<18} {:>12} {:>12} {:>9} {:>5} {:>10} {:>9} {:>6}",
        "target", "quantity", "target", "model", "error %", "mode", "kind", "whirl", "MAC"
    );
    for r in &f.residuals {
        // A clear band with no mode inside has no model value and no paired shape.
        let model = if r.model_value.is_finite() {
            format!("{:.5}", r.model_value)
        } else {
            "none inside".to_string()
        };
        let mac = match r.mode_index {
            Some(_) => format!("{:.3}", r.mac),
            None => "-".to_string(),
        };
        println!(
            "{:<28} {:<18} {:>12.5} {:>12} {:>9.3} {:>5} {:>10} {:>9} {:>6}",
            r.target,
            r.quantity,
            r.target_value,
            model,
            r.error_percent,
            r.mode_index.map_or("-".to_string(), |i| i.to_string()),
            if r.mode_index.is_some() {
                r.kind.as_str()
            } else {
                "-"
            },
            if r.mode_index.is_some() {
                r.whirl.as_str()
            } else {
                "-"
            },
            mac
        );
    }
    println!("\nsensitivity (% change of the model value per % change of the parameter)");
    for (r, row) in f.residuals.iter().zip(&f.sensitivity) {
        let cells: Vec<String> = row.iter().map(|v| format!("{v:>9.4}")).collect();
        println!("{:<28} {:<18} {}", r.target, r.quantity, cells.join(" "));
    }
    println!("\nparameter correlations");
    for (p, row) in f.parameters.iter().zip(&f.correlation) {
        let cells: Vec<String> = row.iter().map(|v| format!("{v:>7.3}")).collect();
        println!("{:<44} {}", p.path, cells.join(" "));
    }
}
