//! `convergence`: the paper's Table 2 for this model — modes at one operating point
//! for several mesh refinements and their difference to the finest.

use super::format::Format;
use super::sweep::{num, CommonArgs};
use crate::report::{self, ConvergenceRequest};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct ConvergenceArgs {
    #[command(flatten)]
    pub common: CommonArgs,
    /// Refinement factors (every shaft element split into n).
    #[arg(long, value_delimiter = ',', default_value = "1,2,4")]
    pub refinements: Vec<usize>,
    /// Reference shaft speed [default: the maximum continuous speed].
    #[arg(long, allow_negative_numbers = true)]
    pub speed_rpm: Option<f64>,
    /// Modes up to this damped natural frequency [default: 5 % above the highest order frequency at that speed].
    #[arg(long)]
    pub max_frequency_hz: Option<f64>,
}

pub fn run(args: &ConvergenceArgs) -> anyhow::Result<ExitCode> {
    let file = super::format::read_model(&args.common.model)?;
    let req = ConvergenceRequest {
        load_nm: args.common.load_nm,
        refinements: args.refinements.clone(),
        speed_rpm: args.speed_rpm,
        max_frequency_hz: args.max_frequency_hz,
    };
    let report = report::convergence(&file, &req, &|| {})?;
    let st = &report.study;
    let speed = st.speed_rpm;
    match args.common.format {
        Format::Json => println!("{}", report.to_json_pretty()?),
        Format::Csv => {
            println!("row,mode,refinement,nodes,frequency_hz,damping_ratio,difference_percent,mac,whirl,kind");
            for r in &st.rows {
                for (i, f) in st.refinements.iter().enumerate() {
                    println!(
                        "{},{},{f},{},{},{},{},{},{},{}",
                        r.mode,
                        r.mode_index[i].map_or(String::new(), |m| m.to_string()),
                        st.node_counts[i],
                        num(r.frequencies_hz[i], 4),
                        num(r.damping_ratios[i], 6),
                        num(r.differences_percent[i], 4),
                        num(r.mac[i], 4),
                        r.whirl.as_str(),
                        r.kind.as_str()
                    );
                }
            }
        }
        Format::Table => {
            println!(
                "modes at {speed:.0} rpm, {:.1} N·m; matched by MAC on the unrefined model's nodes; \
                 mode = the number `modal` gives it on the ×{} model",
                st.load_nm,
                st.refinements.first().copied().unwrap_or(1)
            );
            print!("{:>4} {:>9} {:>10}", "mode", "whirl", "kind");
            for (f, n) in st.refinements.iter().zip(&st.node_counts) {
                print!(
                    " {:>12} {:>8} {:>8}",
                    format!("×{f} ({n} n) Hz"),
                    "zeta",
                    "diff %"
                );
            }
            println!();
            for r in &st.rows {
                print!(
                    "{:>4} {:>9} {:>10}",
                    r.mode_index[0].map_or("-".to_string(), |m| m.to_string()),
                    r.whirl.as_str(),
                    r.kind.as_str()
                );
                for i in 0..st.refinements.len() {
                    print!(
                        " {:>12} {:>8} {:>8}",
                        num(r.frequencies_hz[i], 2),
                        num(r.damping_ratios[i], 4),
                        num(r.differences_percent[i], 2)
                    );
                }
                println!();
            }
            println!(
                "largest difference to the finest mesh: {:.2} %",
                st.max_difference_percent
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
