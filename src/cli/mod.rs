//! Command-line shell: argument parsing (clap) and output formatting. Each
//! subcommand reads inputs, calls the library, prints; no physics here. The analysis
//! commands map their arguments to a `report` request, call `report` (the same
//! orchestration and JSON as the Python binding's) and print its JSON, tables or CSV.

mod calibrate;
mod campbell;
mod check_model;
mod convergence;
mod critical_speeds;
mod format;
mod mesh_map;
mod modal;
mod node;
mod play;
mod replay;
mod response;
mod simulate;
mod stability;
mod sweep;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Rotordynamics of geared rotor systems, and a ROS 2 node that watches their critical-speed margins.
#[derive(Debug, Parser)]
#[command(name = "geared_rotor_monitor", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Natural frequencies, damping, whirl and kind of every mode at one operating point.
    Modal(modal::ModalArgs),
    /// Validate a machine description file and print a summary (exit code 1 when invalid).
    CheckModel(check_model::CheckModelArgs),
    /// Nonlinear time-domain response (backlash, time-varying mesh stiffness, STE) at a speed or over a run-up.
    Simulate(simulate::SimulateArgs),
    /// Campbell diagram: modes tracked by MAC over a speed sweep, veerings, critical speeds, optional plot.
    Campbell(campbell::CampbellArgs),
    /// Critical speeds and API 684/617 separation margins (exit code 0 all pass, 2 a margin fails, 1 error).
    CriticalSpeeds(critical_speeds::CriticalSpeedsArgs),
    /// Critical speeds versus mean mesh stiffness, and their band under the mesh-stiffness ripple.
    MeshMap(mesh_map::MeshMapArgs),
    /// Mesh convergence: modes of the model refined n times, compared with the finest.
    Convergence(convergence::ConvergenceArgs),
    /// Fit named machine-file parameters to measured modes, damping ratios and critical speeds (exit 2: a parameter is unidentifiable).
    Calibrate(calibrate::CalibrateArgs),
    /// Unbalance response at probes over a speed sweep: Bode/polar, peaks with API 684 AF and margins.
    Response(response::ResponseArgs),
    /// API 684 level I stability: log dec of the first forward mode vs added cross-coupled stiffness Q at a node.
    Stability(stability::StabilityArgs),
    /// Run the ROS 2 monitor node (all further arguments go to the node: --ros-args ...).
    Node(node::NodeArgs),
    /// Publish a recorded bag over DDS with its recorded timing and QoS.
    Play(play::PlayArgs),
    /// Run the monitor engine over a bag offline; write an output bag and margins.csv.
    Replay(replay::ReplayArgs),
}

/// Parses the command line, runs the subcommand and maps errors to exit codes.
pub fn main() -> ExitCode {
    quiet_on_closed_stdout();
    run(Cli::parse())
}

/// Entry point of the `geared_rotor_monitor_node` executable, the one launch_ros and
/// `ros2 run` start from an ament prefix: `geared_rotor_monitor node` under its own
/// name, so every argument (`--ros-args …`) goes to the node.
pub fn node_main() -> ExitCode {
    quiet_on_closed_stdout();
    let args = std::env::args_os().skip(1);
    let argv = ["geared_rotor_monitor".into(), "node".into()]
        .into_iter()
        .chain(args)
        .collect::<Vec<std::ffi::OsString>>();
    run(Cli::parse_from(argv))
}

fn run(cli: Cli) -> ExitCode {
    let result = match cli.command {
        Command::Modal(a) => modal::run(&a),
        Command::CheckModel(a) => check_model::run(&a),
        Command::Simulate(a) => simulate::run(&a),
        Command::Campbell(a) => campbell::run(&a),
        Command::CriticalSpeeds(a) => critical_speeds::run(&a),
        Command::MeshMap(a) => mesh_map::run(&a),
        Command::Convergence(a) => convergence::run(&a),
        Command::Calibrate(a) => calibrate::run(&a),
        Command::Response(a) => response::run(&a),
        Command::Stability(a) => stability::run(&a),
        Command::Node(a) => node::run(&a),
        Command::Play(a) => play::run(&a),
        Command::Replay(a) => replay::run(&a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

/// A closed stdout (`… | head`) ends the process quietly with exit code 0, as Unix
/// tools do: `println!` panics with "failed printing to stdout: Broken pipe" when the
/// reader has gone, and this hook turns exactly that panic into a silent exit. Every
/// other panic keeps the default report.
fn quiet_on_closed_stdout() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if payload.starts_with("failed printing to stdout") && payload.contains("Broken pipe") {
            std::process::exit(0);
        }
        default(info);
    }));
}
