//! `node`: the ROS 2 monitor node. Every argument after `node` goes to the
//! node as is (`--ros-args -r __ns:=/rig1 -p x:=1 --params-file f ...`).

use std::process::ExitCode;

use crate::params::MonitorParams;
use crate::ros::run_node;
use crate::session::EnginePort;
use crate::session::MonitorPort;

#[derive(Debug, clap::Args)]
pub struct NodeArgs {
    /// ROS arguments: --ros-args [-r from:=to] [-p name:=value] [--params-file FILE] [--log-level L] ...
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, num_args = 0..)]
    ros_args: Vec<String>,
}

/// The engine port of the node's parameters (model loaded, rated load prewarmed).
pub fn make_port(params: &MonitorParams) -> anyhow::Result<Box<dyn MonitorPort>> {
    Ok(Box::new(EnginePort::from_params(params)?))
}

pub fn run(args: &NodeArgs) -> anyhow::Result<ExitCode> {
    run_node(&args.ros_args, make_port)?;
    Ok(ExitCode::SUCCESS)
}
