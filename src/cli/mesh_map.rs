//! `mesh-map`: critical speeds as the mean mesh stiffness is scaled (paper Fig. 9),
//! and the band each sweeps under the mesh-stiffness ripple.

use super::format::Format;
use super::sweep::{num, CommonArgs, OrderArgs, Progress, SolverArgs, SpeedSweepArgs};
use crate::report::{self, MeshMapRequest};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct MeshMapArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    /// Speed window; --steps is the coarse sweep per stiffness (default 13 is plenty here).
    #[command(flatten)]
    pub sweep: SpeedSweepArgs,
    #[command(flatten)]
    pub orders: OrderArgs,
    #[command(flatten)]
    pub solver: SolverArgs,
    #[arg(long, default_value_t = 0.5)]
    pub from_factor: f64,
    #[arg(long, default_value_t = 1.5)]
    pub to_factor: f64,
    #[arg(long, default_value_t = 11)]
    pub factor_steps: usize,
    /// Scale only this gear set's helices [default: all].
    #[arg(long)]
    pub gear_set: Option<String>,
    /// Upper edge of the natural-frequency band [default: 5 % above the highest order frequency at --to-rpm].
    #[arg(long)]
    pub max_frequency_hz: Option<f64>,
    /// Skip the ripple band of the time-varying mesh stiffness.
    #[arg(long)]
    pub no_ripple: bool,
}

pub fn run(args: &MeshMapArgs) -> anyhow::Result<ExitCode> {
    let file = super::format::read_model(&args.common.model)?;
    let req = MeshMapRequest {
        load_nm: args.common.load_nm,
        from_rpm: args.sweep.from_rpm,
        to_rpm: args.sweep.to_rpm,
        steps: args.sweep.steps,
        orders: args.orders.orders.clone(),
        solver: args.solver.solver.into(),
        from_factor: args.from_factor,
        to_factor: args.to_factor,
        factor_steps: args.factor_steps,
        gear_set: args.gear_set.clone(),
        max_frequency_hz: args.max_frequency_hz,
        ripple: !args.no_ripple,
    };
    let progress = Progress::new(req.progress_ticks(), args.common.quiet, "mesh map");
    let report = report::mesh_map(&file, &req, &|| progress.tick());
    progress.finish();
    let report = report?;
    let map = &report.map;
    let (from, to) = (report.from_rpm, report.to_rpm);
    match args.common.format {
        Format::Json => println!("{}", report.to_json_pretty()?),
        Format::Csv => {
            println!("order,curve,factor,speed_rpm,frequency_hz");
            for c in &map.curves {
                for (i, f) in map.factors.iter().enumerate() {
                    if c.speeds_rpm[i].is_finite() {
                        println!(
                            "{},{},{f:.4},{:.4},{:.4}",
                            c.order, c.label, c.speeds_rpm[i], c.frequencies_hz[i]
                        );
                    }
                }
            }
        }
        Format::Table => {
            println!(
                "critical speeds (rpm) vs mesh stiffness factor, {from:.0}–{to:.0} rpm, {:.1} N·m",
                report.load_nm
            );
            print!("{:<18} {:<6}", "order", "curve");
            for f in &map.factors {
                print!(" {:>9}", format!("×{f:.2}"));
            }
            println!();
            for c in &map.curves {
                print!("{:<18} {:<6}", c.order, c.label);
                for s in &c.speeds_rpm {
                    print!(" {:>9}", num(*s, 1));
                }
                println!();
            }
            if !map.ripple_bands.is_empty() {
                println!("mesh-stiffness ripple (all helices in phase at k(1 ± p/2)):");
                println!(
                    "{:<18} {:>10} {:>10} {:>12} {:>12} {:>9}",
                    "order", "freq Hz", "nominal", "at k_min", "at k_max", "width"
                );
                for b in &map.ripple_bands {
                    println!(
                        "{:<18} {:>10.1} {:>10.1} {:>12} {:>12} {:>9}",
                        b.order,
                        b.nominal_frequency_hz,
                        b.nominal_speed_rpm,
                        num(b.speed_at_k_min_rpm, 1),
                        num(b.speed_at_k_max_rpm, 1),
                        num(b.band_high_rpm - b.band_low_rpm, 1)
                    );
                }
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
