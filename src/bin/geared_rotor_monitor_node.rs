//! The `geared_rotor_monitor_node` executable: the ROS 2 node alone, as colcon
//! installs it under `lib/geared_rotor_monitor/` for launch_ros and `ros2 run`
//! (the same as `geared_rotor_monitor node …`).

fn main() -> std::process::ExitCode {
    geared_rotor_monitor::cli::node_main()
}
