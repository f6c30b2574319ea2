//! `critical-speeds`: critical speeds in a speed range with their API 684 / API 617
//! separation margins. Exit code 0 when every margin passes, 2 when any fails.

use super::format::Format;
use super::sweep::{num, CommonArgs, OrderArgs, Progress, SolverArgs, SpeedSweepArgs};
use crate::analysis::{
    severity::{DEFAULT_MESH_FORCE_THRESHOLD, DEFAULT_UNBALANCE_AMPLIFICATION_THRESHOLD},
    CriticalSpeed, SeverityKind,
};
use crate::report::{self, critical_speeds::fails, CriticalSpeedsRequest};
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
    #[command(flatten)]
    pub severity: SeverityArgs,
}

/// How each crossing's severity is judged (the node's parameters of the same names).
#[derive(Debug, Clone, clap::Args)]
pub struct SeverityArgs {
    /// A mesh-order crossing is excited when its resonant dynamic mesh force reaches
    /// this × the gear set's static mesh force at the rated load.
    #[arg(long, default_value_t = DEFAULT_MESH_FORCE_THRESHOLD)]
    pub mesh_force_threshold: f64,
    /// A shaft 1× crossing is excited when its unbalance response reaches this × the
    /// unbalance eccentricity U/W.
    #[arg(long, default_value_t = DEFAULT_UNBALANCE_AMPLIFICATION_THRESHOLD)]
    pub unbalance_amplification_threshold: f64,
    /// Factor on the machine file's static transmission error.
    #[arg(long, default_value_t = 1.0)]
    pub transmission_error_scale: f64,
}

pub fn run(args: &CriticalSpeedsArgs) -> anyhow::Result<ExitCode> {
    let file = super::format::read_model(&args.common.model)?;
    let req = CriticalSpeedsRequest {
        load_nm: args.common.load_nm,
        from_rpm: args.sweep.from_rpm,
        to_rpm: args.sweep.to_rpm,
        steps: args.sweep.steps,
        orders: args.orders.orders.clone(),
        solver: args.solver.solver.into(),
        max_frequency_hz: args.max_frequency_hz,
        mesh_force_threshold: args.severity.mesh_force_threshold,
        unbalance_amplification_threshold: args.severity.unbalance_amplification_threshold,
        transmission_error_scale: args.severity.transmission_error_scale,
    };
    let progress = Progress::new(args.sweep.steps as u64, args.common.quiet, "sweep");
    let report = report::critical_speeds(&file, &req, &|| progress.tick());
    progress.finish();
    let report = report?;
    let found = &report.critical_speeds;
    match args.common.format {
        Format::Json => println!("{}", report.to_json_pretty()?),
        Format::Csv => print_csv(found),
        Format::Table => print_table(found, report.load_nm, report.from_rpm, report.to_rpm),
    }
    Ok(if report.any_fails() {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
}

/// "excited" / "no" / "?" and the severity ratio in per cent (mesh) or × (unbalance).
fn severity_cells(c: &CriticalSpeed) -> (&'static str, String) {
    match &c.severity {
        Some(s) => (
            match s.excited {
                Some(true) => "yes",
                Some(false) => "no",
                None => "?",
            },
            match s.kind {
                SeverityKind::MeshForce => format!("{:.0} N {:.1}%", s.value, 100.0 * s.ratio),
                SeverityKind::Unbalance => format!("{:.2} µm {:.2}×", s.value * 1e6, s.ratio),
                SeverityKind::Unknown => "-".into(),
            },
        ),
        None => ("-", "not computed".into()),
    }
}

fn print_csv(found: &[CriticalSpeed]) {
    println!("order,mode,track,speed_rpm,frequency_hz,damping_ratio,whirl,kind,amplification_factor,required_margin_percent,margin_percent,pass,excited,severity_kind,severity_ratio,severity_value");
    for c in found {
        let (excited, _) = severity_cells(c);
        let (kind, ratio, value) = c
            .severity
            .as_ref()
            .map_or(("unknown", f64::NAN, f64::NAN), |s| {
                (s.kind.as_str(), s.ratio, s.value)
            });
        println!(
            "{},{},{},{:.4},{:.4},{:.6},{},{},{},{:.3},{:.3},{},{excited},{kind},{},{}",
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
            c.pass,
            num(ratio, 6),
            num(value, 9)
        );
    }
}

pub fn print_table(found: &[CriticalSpeed], load_nm: f64, from: f64, to: f64) {
    println!("critical speeds {from:.0}–{to:.0} rpm at {load_nm:.1} N·m (damped natural frequency on the order line)");
    println!(
        "{:<18} {:>4} {:>11} {:>10} {:>8} {:>9} {:>10} {:>8} {:>8} {:>8} {:>5} {:>7} {:>16}",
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
        "pass",
        "excited",
        "severity"
    );
    for c in found {
        let (excited, severity) = severity_cells(c);
        println!(
            "{:<18} {:>4} {:>11.2} {:>10.2} {:>8.4} {:>9} {:>10} {:>8} {:>8.1} {:>8.1} {:>5} {excited:>7} {severity:>16}",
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
    if found.iter().all(|c| c.severity.is_none()) {
        println!(
            "{} critical speeds, {failing} failing their separation margin",
            found.len()
        );
        println!("severity: not computed by this command (`critical-speeds` judges each crossing)");
    } else {
        let counted = found.iter().filter(|c| fails(c)).count();
        println!(
            "{} critical speeds, {failing} failing their separation margin, {counted} of them on a crossing its order excites or of unknown severity (those decide the exit status)",
            found.len()
        );
        println!(
            "severity: mesh orders — resonant dynamic mesh force for the machine file's transmission error, and its share of the rated static mesh force; shaft 1× — unbalance response over U/W; excited = at or above the threshold"
        );
    }
}
