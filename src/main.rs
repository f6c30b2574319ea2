//! The `geared_rotor_monitor` binary: subcommands only; every one lives in `cli`.

fn main() -> std::process::ExitCode {
    geared_rotor_monitor::cli::main()
}
