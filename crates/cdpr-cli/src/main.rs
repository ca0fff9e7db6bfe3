//! `cdpr-cli`: drives a cable robot (the seed's four-cable planar robot, or any supported robot file)
//! over a Feetech servo bus, the pty mock, or the simulator.
//!
//! `main` parses the arguments and maps the outcome to an exit code (see [`exit`]); each subcommand is
//! one module. Data (summaries, reports, tables) goes to stdout, logs and progress to stderr.

// `!(x <= limit)` rejects NaN too; cables are indexed by number, as in the paper's equations.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]
// rust-version 1.88 (for foxglove) turns on clippy's let-chain and `is_multiple_of` suggestions; the
// code written for 1.85 keeps its form, so that it merges with the work on main.
#![allow(clippy::collapsible_if, clippy::manual_is_multiple_of)]

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// `println!` to stdout that ignores a closed pipe (`cdpr-cli ... | head` must not panic).
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($t)*);
    }};
}

/// `print!` to stdout that ignores a closed pipe.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout().lock(), $($t)*);
    }};
}

mod args;
mod calibrate;
mod channels;
mod check;
mod config;
mod exit;
mod firmware;
mod home;
mod live;
mod mcap_log;
mod mock_bus;
mod plot;
mod ports;
mod progress;
mod report;
mod run;
mod run_log;
mod scan;
mod setup;
mod signals;
mod simulate;
mod workspace;

/// Drive a cable-driven parallel robot on Feetech SM30 servos (RS485; one per cable, the seed has four) or its simulator.
///
/// Units are SI: positions in m, angles in rad (`--start-angle` in degrees), speeds in m/s.
#[derive(Parser, Debug)]
#[command(name = "cdpr-cli", version, after_help = exit::HELP)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Follow a trajectory (circle, path file, goto) on a port or with --mock.
    #[command(subcommand, after_help = exit::HELP)]
    Run(run::RunCommand),
    /// Serve the simulated robot on a pseudo-terminal (path on the first line of stdout).
    #[command(after_help = exit::HELP)]
    MockBus(mock_bus::MockBusArgs),
    /// List serial ports with their USB ids.
    Ports(ports::PortsArgs),
    /// Ping servo IDs and show model, firmware, voltage, temperature, mode and multi-turn set-up.
    Scan(scan::ScanArgs),
    /// Set up the servos: IDs, baud rate, multi-turn mode, return delay (asks before writing EEPROM).
    Setup(setup::SetupArgs),
    /// Declare the current pose: write a homed robot file and ramp up the pretension.
    Home(home::HomeArgs),
    /// Pre-flight report of a trajectory: lengths, tensions, margins, motor speeds.
    #[command(subcommand)]
    Check(check::CheckCommand),
    /// Wrench-feasible workspace map as SVG and CSV.
    Workspace(workspace::WorkspaceArgs),
    /// Print the built-in robot as TOML (a starting point for --robot FILE).
    Config(config::ConfigArgs),
    /// The paper reproduced on the physical simulator: seed circle (Table 4) or near the edge (Table 5).
    Simulate(simulate::SimulateArgs),
    /// A run's summary and plots (lengths, tensions, pose error, loop timing) from its MCAP log.
    #[command(after_help = exit::HELP)]
    Report(report::ReportArgs),
    /// Calibrate geometry (printed sheet or self-calibration) and load sensing; writes a robot file.
    #[command(subcommand, after_help = exit::HELP)]
    Calibrate(calibrate::CalibrateCommand),
    /// Build the firmware for a board, or flash it onto an Arduino Mega (docs/firmware.md).
    #[command(subcommand)]
    Firmware(firmware::FirmwareCommand),
}

fn dispatch(cli: &Cli) -> anyhow::Result<ExitCode> {
    let code = match &cli.command {
        Command::Run(c) => run::run(c),
        Command::MockBus(a) => mock_bus::run(a),
        Command::Ports(a) => ports::run(a),
        Command::Scan(a) => scan::run(a),
        Command::Setup(a) => setup::run(a),
        Command::Home(a) => home::run(a),
        Command::Check(c) => check::run(c),
        Command::Workspace(a) => workspace::run(a),
        Command::Config(a) => config::run(a),
        Command::Calibrate(c) => calibrate::run(c),
        Command::Firmware(c) => firmware::run(c),
        Command::Report(a) => report::run(a),
        Command::Simulate(a) => return simulate::run(a),
    };
    code.map(ExitCode::from)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(&cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("cdpr-cli: error: {e:#}");
            ExitCode::from(exit::code_of(&e))
        }
    }
}
