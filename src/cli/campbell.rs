//! `campbell`: the Campbell diagram (MAC-tracked modes over a speed sweep), its
//! veerings and critical speeds; optionally a figure (.svg or .png).

use super::format::Format;
use super::sweep::{num, CommonArgs, OrderArgs, Progress, SolverArgs, SpeedSweepArgs};
use crate::analysis::Campbell;
use crate::plot::{campbell_plot, CampbellPlotOptions};
use crate::report::{self, CampbellRequest};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct CampbellArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    #[command(flatten)]
    pub sweep: SpeedSweepArgs,
    #[command(flatten)]
    pub orders: OrderArgs,
    #[command(flatten)]
    pub solver: SolverArgs,
    /// Upper edge of the frequency band [default: 5 % above the highest order frequency at --to-rpm].
    #[arg(long)]
    pub max_frequency_hz: Option<f64>,
    /// At most the lowest K modes at each speed (rigid-body ones counted, as
    /// `modal --modes`), like ROSS's `run_campbell(frequencies=K)` [default: every mode
    /// in the band].
    #[arg(long)]
    pub modes: Option<usize>,
    /// Lower edge of the frequency band.
    #[arg(long, default_value_t = 0.0)]
    pub min_frequency_hz: f64,
    /// Write the diagram to this file (.svg or .png).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Also report in-process wall times: reading and assembling the model, the sweep
    /// (a modal solve per speed and the mode tracking) and the critical-speed
    /// refinement. JSON: a `timing` object; other formats: one line on stderr.
    #[arg(long)]
    pub timing: bool,
}

pub fn run(args: &CampbellArgs) -> anyhow::Result<ExitCode> {
    let file = super::format::read_model(&args.common.model)?;
    let req = CampbellRequest {
        load_nm: args.common.load_nm,
        from_rpm: args.sweep.from_rpm,
        to_rpm: args.sweep.to_rpm,
        steps: args.sweep.steps,
        orders: args.orders.orders.clone(),
        solver: args.solver.solver.into(),
        max_frequency_hz: args.max_frequency_hz,
        min_frequency_hz: args.min_frequency_hz,
        modes: args.modes,
        timing: args.timing,
    };
    let progress = Progress::new(args.sweep.steps as u64, args.common.quiet, "campbell");
    let report = report::campbell(&file, &req, &|| progress.tick());
    progress.finish();
    let report = report?;
    let c = &report.campbell;
    if let Some(path) = &args.plot {
        campbell_plot(
            path,
            c,
            &report.orders,
            &report.critical_speeds,
            &CampbellPlotOptions {
                title: format!(
                    "Campbell diagram: {} at {:.0} N·m",
                    file.model.name, report.load_nm
                ),
                width_px: 1400,
                height_px: 900,
                envelope: Some(file.model.operating),
            },
        )?;
    }
    match args.common.format {
        Format::Json => println!("{}", report.to_json_pretty()?),
        Format::Csv => print_csv(c),
        Format::Table => {
            print_table(c);
            super::critical_speeds::print_table(
                &report.critical_speeds,
                report.load_nm,
                report.from_rpm,
                report.to_rpm,
            );
        }
    }
    if let (Some(t), false) = (report.timing_json(), args.common.format == Format::Json) {
        eprintln!("timing: {t}");
    }
    Ok(ExitCode::SUCCESS)
}

fn print_csv(c: &Campbell) {
    println!("speed_rpm,track,mode,frequency_hz,damping_ratio,whirl,kind");
    for (k, n) in c.speeds_rpm.iter().enumerate() {
        for t in c.tracks.iter().filter(|t| t.present(k)) {
            println!(
                "{n:.3},{},{},{:.6},{:.6},{},{}",
                t.track,
                t.mode_index[k].map_or(String::new(), |m| m.to_string()),
                t.frequencies_hz[k],
                t.damping_ratios[k],
                t.whirl[k].map_or("", |w| w.as_str()),
                t.kind[k].map_or("", |w| w.as_str())
            );
        }
    }
}

fn print_table(c: &Campbell) {
    let n = c.speeds_rpm.len();
    println!(
        "Campbell {:.0}–{:.0} rpm, {n} speeds, band {:.0}–{:.0} Hz, {:.1} N·m: {} tracks (damped natural frequency)",
        c.speeds_rpm.first().copied().unwrap_or(0.0),
        c.speeds_rpm.last().copied().unwrap_or(0.0),
        c.min_frequency_hz,
        c.max_frequency_hz,
        c.load_nm,
        c.tracks.len()
    );
    println!(
        "{:>5} {:>12} {:>11} {:>11} {:>11} {:>9} {:>10} {:>9}",
        "track", "modes", "first Hz", "last Hz", "spread %", "whirl", "kind", "speeds"
    );
    for t in &c.tracks {
        let Some((a, b)) = t.span() else { continue };
        println!(
            "{:>5} {:>12} {:>11.2} {:>11.2} {:>11} {:>9} {:>10} {:>9}",
            t.track,
            t.mode_label()
                .trim_start_matches("modes ")
                .trim_start_matches("mode "),
            t.frequencies_hz[a],
            t.frequencies_hz[b],
            num(100.0 * t.relative_spread(), 3),
            t.whirl[a].map_or("", |w| w.as_str()),
            t.kind[a].map_or("", |w| w.as_str()),
            format!("{a}–{b}")
        );
    }
    if c.veerings.is_empty() {
        println!("no veerings");
    }
    for v in &c.veerings {
        let [lower, upper] = c
            .veering_modes(v)
            .map(|m| m.map_or_else(|| "-".to_string(), |m| m.to_string()));
        println!(
            "veering: modes {} / {} (tracks {} / {}) at {:.1} rpm, {:.1} Hz, gap {:.2} Hz (exchange MAC {:.2}, continuity {:.2})",
            lower,
            upper,
            v.track_lower,
            v.track_upper,
            v.speed_rpm,
            v.frequency_hz,
            v.gap_hz,
            v.exchange_mac,
            v.continuity_mac
        );
    }
}
