//! `mesh-map`: critical speeds as the mean mesh stiffness is scaled (paper Fig. 9),
//! and the band each sweeps under the mesh-stiffness ripple.

use super::format::Format;
use super::sweep::{num, CommonArgs, OrderArgs, Progress, SolverArgs, SpeedSweepArgs};
use crate::analysis::{
    linspace, mesh_map::mesh_map_with_progress, CriticalOptions, MeshMapOptions,
};
use anyhow::Context;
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
    let l = args.common.load()?;
    let (from, to) = args.sweep.range(&l.model)?;
    let orders = args.orders.select(&l.model)?;
    if args.factor_steps < 1 {
        anyhow::bail!("--factor-steps must be at least 1");
    }
    let gear_set = match &args.gear_set {
        None => None,
        Some(name) => Some(
            l.model
                .gear_sets
                .iter()
                .position(|g| &g.name == name)
                .ok_or_else(|| crate::analysis::AnalysisError::UnknownGearSet {
                    name: name.clone(),
                    known: l
                        .model
                        .gear_sets
                        .iter()
                        .map(|g| g.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", "),
                })?,
        ),
    };
    let factors = linspace(args.from_factor, args.to_factor, args.factor_steps);
    let states = factors.len() as u64 + if args.no_ripple { 0 } else { 3 };
    let progress = Progress::new(states, args.common.quiet, "mesh map");
    let map = mesh_map_with_progress(
        &l.system,
        l.load_nm,
        &orders,
        &MeshMapOptions {
            factors,
            gear_set,
            lo_rpm: from,
            hi_rpm: to,
            critical: CriticalOptions {
                coarse_steps: args.sweep.steps.min(1000),
                max_frequency_hz: args.max_frequency_hz,
                solver: args.solver.solver.into(),
                ..CriticalOptions::default()
            },
            ripple: !args.no_ripple,
        },
        &|| progress.tick(),
    )
    .context("mesh-stiffness map")?;
    progress.finish();
    match args.common.format {
        Format::Json => println!("{}", serde_json::to_string_pretty(&map)?),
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
                l.load_nm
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
