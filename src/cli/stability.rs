//! `stability`: API 684 level I — log decrement of the first forward (and the lowest
//! lateral) mode against added cross-coupled stiffness Q at a node, at one speed.

use super::format::Format;
use super::sweep::num;
use crate::analysis::stability::Stability;
use crate::plot::{stability_plot, StabilityPlotOptions};
use crate::report::{self, StabilityRequest};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct StabilityArgs {
    /// Machine description file (YAML).
    #[arg(long)]
    model: PathBuf,
    /// Speed of the reference (input) shaft.
    #[arg(long, allow_negative_numbers = true)]
    speed_rpm: f64,
    /// Input torque on the reference shaft, N·m [default: the model's rated load].
    #[arg(long, allow_negative_numbers = true)]
    load_nm: Option<f64>,
    /// Where Q acts: SHAFT:NODE (NODE as in the file's `at:`), e.g. the impeller or
    /// the gear.
    #[arg(long)]
    node: String,
    /// Largest Q, N/m.
    #[arg(long, default_value_t = 1.0e7, allow_negative_numbers = true)]
    q_max: f64,
    /// Number of Q values from 0 to --q-max.
    #[arg(long, default_value_t = 41)]
    steps: usize,
    #[arg(long, value_enum, default_value_t = Format::Table)]
    format: Format,
    /// No progress output on stderr (stability shows none; accepted as by every
    /// analysis command). Warnings and errors still print.
    #[arg(long)]
    quiet: bool,
    /// Write log dec vs Q to this file (.svg or .png).
    #[arg(long)]
    plot: Option<PathBuf>,
}

pub fn run(args: &StabilityArgs) -> anyhow::Result<ExitCode> {
    let file = super::format::read_model(&args.model)?;
    let req = StabilityRequest {
        speed_rpm: args.speed_rpm,
        load_nm: args.load_nm,
        node: args.node.clone(),
        q_max: args.q_max,
        steps: args.steps,
    };
    let report = report::stability(&file, &req, &|| {})?;
    let s = &report.stability;
    if let Some(path) = &args.plot {
        stability_plot(
            path,
            s,
            &StabilityPlotOptions {
                title: format!(
                    "Level I stability: {} at {:.0} rpm, Q at {}",
                    file.model.name, args.speed_rpm, args.node
                ),
                width_px: 1100,
                height_px: 700,
            },
        )?;
    }
    match args.format {
        Format::Json => println!("{}", report.to_json_pretty()?),
        Format::Csv => {
            println!("q_n_per_m,log_dec,frequency_hz,lowest_log_dec,lowest_frequency_hz");
            for (k, q) in s.q_n_per_m.iter().enumerate() {
                println!(
                    "{q:.6e},{},{},{},{}",
                    num(s.first_forward.log_dec[k], 6),
                    num(s.first_forward.frequency_hz[k], 6),
                    num(s.lowest.log_dec[k], 6),
                    num(s.lowest.frequency_hz[k], 6)
                );
            }
        }
        Format::Table => print_table(s),
    }
    Ok(ExitCode::SUCCESS)
}

fn print_table(s: &Stability) {
    println!("level I stability at {:.0} rpm", s.speed_rpm);
    println!(
        "{:>14} {:>10} {:>12} {:>12} {:>12}",
        "Q N/m", "log dec", "freq Hz", "lowest ld", "lowest Hz"
    );
    for (k, q) in s.q_n_per_m.iter().enumerate() {
        println!(
            "{:>14.4e} {:>10} {:>12} {:>12} {:>12}",
            q,
            num(s.first_forward.log_dec[k], 4),
            num(s.first_forward.frequency_hz[k], 2),
            num(s.lowest.log_dec[k], 4),
            num(s.lowest.frequency_hz[k], 2)
        );
    }
    let first = s.first_forward.log_dec.first().copied().unwrap_or(f64::NAN);
    let show = |q: Option<f64>, level: f64| match q {
        None => "not reached in the range".to_string(),
        // The mode starts at or below the level: no Q is needed to reach it.
        Some(q) if q <= 0.0 && first <= level => {
            format!("already at Q = 0 (log dec {first:.4} there)")
        }
        Some(q) => format!("{q:.4e} N/m"),
    };
    println!("Q at log dec 0.1: {}", show(s.q_at_log_dec_0_1, 0.1));
    println!("Q at log dec 0:   {}", show(s.q_at_log_dec_0, 0.0));
}
