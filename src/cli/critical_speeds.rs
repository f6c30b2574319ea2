//! `critical-speeds`: critical speeds in a speed range with their API 684 / API 617
//! separation margins. Exit code 0 when every margin passes, 2 when any fails.

use super::format::{json_number, Format};
use super::sweep::{num, CommonArgs, OrderArgs, Progress, SolverArgs, SpeedSweepArgs};
use crate::analysis::{
    campbell::campbell_with_progress, critical_speeds_from_campbell, linspace, CampbellOptions,
    CriticalOptions, CriticalSpeed,
};
use anyhow::Context;
use serde_json::json;
use std::process::ExitCode;

/// Exit code 0: every critical speed meets its separation margin; 2: at least one
/// fails; 1: error. The sweep brackets each intersection of an order line with a
/// tracked damped natural frequency, then Brent refinement (fresh solves) pins it to
/// better than 0.01 rpm.
#[derive(Debug, clap::Args)]
#[command(after_help = "Exit status: 0 all margins pass, 2 a margin fails, 1 error.")]
pub struct CriticalSpeedsArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    #[command(flatten)]
    pub sweep: SpeedSweepArgs,
    #[command(flatten)]
    pub orders: OrderArgs,
    #[command(flatten)]
    pub solver: SolverArgs,
    /// Upper edge of the natural-frequency band [default: 5 % above the highest order frequency at --to-rpm].
    #[arg(long)]
    pub max_frequency_hz: Option<f64>,
}

pub fn run(args: &CriticalSpeedsArgs) -> anyhow::Result<ExitCode> {
    let l = args.common.load()?;
    let (from, to) = args.sweep.range(&l.model)?;
    let orders = args.orders.select(&l.model)?;
    let band = args
        .max_frequency_hz
        .unwrap_or_else(|| super::sweep::default_band_hz(&orders, to));
    let progress = Progress::new(args.sweep.steps as u64, args.common.quiet, "sweep");
    let sweep = campbell_with_progress(
        &l.system,
        l.load_nm,
        &linspace(from, to, args.sweep.steps),
        &CampbellOptions {
            max_frequency_hz: band,
            solver: args.solver.solver.into(),
            ..CampbellOptions::default()
        },
        &|| progress.tick(),
    )
    .with_context(|| {
        format!(
            "Campbell sweep {from}..{to} rpm of {}",
            args.common.model.display()
        )
    })?;
    progress.finish();
    let found = critical_speeds_from_campbell(
        &l.system,
        &sweep,
        &orders,
        &CriticalOptions {
            solver: args.solver.solver.into(),
            ..CriticalOptions::default()
        },
    )
    .context("refining critical speeds")?;
    match args.common.format {
        Format::Json => println!(
            "{}",
            serde_json::to_string_pretty(&json!({ "critical_speeds": to_json(&found) }))?
        ),
        Format::Csv => print_csv(&found),
        Format::Table => print_table(&found, l.load_nm, from, to),
    }
    Ok(if found.iter().all(|c| c.pass) {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}

/// The documented JSON of a list of critical speeds.
pub fn to_json(found: &[CriticalSpeed]) -> serde_json::Value {
    serde_json::Value::Array(
        found
            .iter()
            .map(|c| {
                json!({
                    "order": c.order,
                    "mode": c.mode,
                    "track": c.track,
                    "speed_rpm": json_number(c.speed_rpm),
                    "frequency_hz": json_number(c.frequency_hz),
                    "damping_ratio": json_number(c.damping_ratio),
                    "whirl": c.whirl.as_str(),
                    "kind": c.kind.as_str(),
                    "amplification_factor": json_number(c.amplification_factor),
                    "required_margin_percent": json_number(c.required_margin_percent),
                    "margin_percent": json_number(c.margin_percent),
                    "pass": c.pass,
                })
            })
            .collect(),
    )
}

fn print_csv(found: &[CriticalSpeed]) {
    println!("order,mode,track,speed_rpm,frequency_hz,damping_ratio,whirl,kind,amplification_factor,required_margin_percent,margin_percent,pass");
    for c in found {
        println!(
            "{},{},{},{:.4},{:.4},{:.6},{},{},{},{:.3},{:.3},{}",
            c.order,
            c.mode,
            c.track,
            c.speed_rpm,
            c.frequency_hz,
            c.damping_ratio,
            c.whirl.as_str(),
            c.kind.as_str(),
            num(c.amplification_factor, 2),
            c.required_margin_percent,
            c.margin_percent,
            c.pass
        );
    }
}

pub fn print_table(found: &[CriticalSpeed], load_nm: f64, from: f64, to: f64) {
    println!("critical speeds {from:.0}–{to:.0} rpm at {load_nm:.1} N·m (damped natural frequency on the order line)");
    println!(
        "{:<18} {:>4} {:>11} {:>10} {:>8} {:>9} {:>10} {:>8} {:>8} {:>8} {:>5}",
        "order",
        "mode",
        "speed rpm",
        "freq Hz",
        "zeta",
        "whirl",
        "kind",
        "AF",
        "req %",
        "SM %",
        "pass"
    );
    for c in found {
        println!(
            "{:<18} {:>4} {:>11.2} {:>10.2} {:>8.4} {:>9} {:>10} {:>8} {:>8.1} {:>8.1} {:>5}",
            c.order,
            c.mode,
            c.speed_rpm,
            c.frequency_hz,
            c.damping_ratio,
            c.whirl.as_str(),
            c.kind.as_str(),
            num(c.amplification_factor, 1),
            c.required_margin_percent,
            c.margin_percent,
            if c.pass { "yes" } else { "NO" }
        );
    }
    let failing = found.iter().filter(|c| !c.pass).count();
    println!(
        "{} critical speeds, {failing} failing their separation margin",
        found.len()
    );
}
