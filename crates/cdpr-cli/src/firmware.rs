//! `firmware build | flash`: builds the firmware for a board (its own cargo workspace on a pinned
//! nightly, `firmware/`) and flashes it: the Arduino Mega with avrdude, an STM32F411 with probe-rs.

use std::path::{Path, PathBuf};
use std::process::Command;

use clap::{Args, Subcommand, ValueEnum};

use crate::exit;

/// `firmware` subcommands.
#[derive(Subcommand, Debug)]
pub enum FirmwareCommand {
    /// Builds the firmware (release) and prints the path of its ELF.
    Build(BuildArgs),
    /// Builds, then writes the firmware: to an Arduino Mega 2560 over its USB port with avrdude, to an
    /// STM32F411 through a debug probe (ST-Link, CMSIS-DAP) with probe-rs.
    Flash(FlashArgs),
}

/// The boards the firmware supports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Board {
    /// Arduino Mega 2560 (ATmega2560, 16 MHz): the seed paper's controller.
    ArduinoMega,
    /// Arm MPS2 AN386 (Cortex-M4F), the board QEMU emulates (`qemu-system-arm -M mps2-an386`).
    Mps2An386,
    /// STM32F411 (Cortex-M4F, 100 MHz): WeAct's Black Pill or ST's Nucleo-F411RE. Built, not emulated.
    Stm32f411,
}

impl Board {
    fn dir(self) -> &'static str {
        match self {
            Board::ArduinoMega => "arduino-mega",
            Board::Mps2An386 => "mps2-an386",
            Board::Stm32f411 => "stm32f411",
        }
    }
    fn target(self) -> &'static str {
        match self {
            Board::ArduinoMega => "avr-none",
            Board::Mps2An386 | Board::Stm32f411 => "thumbv7em-none-eabihf",
        }
    }
    fn package(self) -> &'static str {
        match self {
            Board::ArduinoMega => "cdpr-fw-mega",
            Board::Mps2An386 => "cdpr-fw-mps2",
            Board::Stm32f411 => "cdpr-fw-stm32f411",
        }
    }
    fn elf_name(self) -> &'static str {
        match self {
            Board::ArduinoMega => "cdpr-fw-mega.elf",
            Board::Mps2An386 => "cdpr-fw-mps2",
            Board::Stm32f411 => "cdpr-fw-stm32f411",
        }
    }
}

/// `firmware build`.
#[derive(Args, Debug)]
pub struct BuildArgs {
    /// The board.
    #[arg(long, value_enum)]
    pub board: Board,
    /// The firmware's source directory (default: `firmware/` of the source tree this CLI was built from).
    #[arg(long, value_name = "DIR")]
    pub source: Option<PathBuf>,
}

/// `firmware flash`.
#[derive(Args, Debug)]
pub struct FlashArgs {
    #[command(flatten)]
    pub build: BuildArgs,
    /// The Mega's serial port (its USB port, e.g. /dev/ttyACM0); an STM32F411 is flashed through the
    /// first debug probe probe-rs finds instead.
    #[arg(long, value_name = "PATH", required_if_eq("board", "arduino-mega"))]
    pub port: Option<String>,
}

/// Runs a `firmware` subcommand.
pub fn run(cmd: &FirmwareCommand) -> anyhow::Result<u8> {
    match cmd {
        FirmwareCommand::Build(a) => {
            let elf = build(a)?;
            outln!("{}", elf.display());
            Ok(exit::OK)
        }
        FirmwareCommand::Flash(a) => match a.build.board {
            Board::ArduinoMega => {
                let port =
                    a.port.as_deref().ok_or_else(|| exit::coded(exit::USAGE, "--port is required for the Mega"))?;
                let elf = build(&a.build)?;
                // The Mega's stk500v2 bootloader at 115200 baud; -D keeps it (no chip erase).
                let mut cmd = Command::new("avrdude");
                cmd.args(["-p", "atmega2560", "-c", "wiring", "-P", port, "-b", "115200", "-D", "-U"])
                    .arg(format!("flash:w:{}:e", elf.display()));
                flash_with(cmd, "avrdude (apt-get install avrdude)", &elf, port)
            }
            Board::Stm32f411 => {
                let elf = build(&a.build)?;
                // The 512 KB part of the F411 (both boards carry an STM32F411CE/RE); reset and run after.
                let mut cmd = Command::new("probe-rs");
                cmd.args(["download", "--chip", "STM32F411CEUx", "--verify"]).arg(&elf);
                flash_with(cmd, "probe-rs (https://probe.rs)", &elf, "the debug probe")?;
                let status = Command::new("probe-rs")
                    .args(["reset", "--chip", "STM32F411CEUx"])
                    .status()
                    .map_err(|e| exit::coded(exit::ERROR, format!("cannot run probe-rs: {e}")))?;
                if !status.success() {
                    return Err(exit::coded(exit::BUS, format!("probe-rs failed ({status}) resetting the STM32F411")));
                }
                Ok(exit::OK)
            }
            Board::Mps2An386 => Err(exit::coded(
                exit::USAGE,
                "the MPS2 build runs in QEMU, not on a flashed board (firmware/scripts/qemu-mps2.sh, docs/firmware.md)",
            )),
        },
    }
}

/// Runs a flashing tool; `tool` names it (and where to get it) when it cannot start.
fn flash_with(mut cmd: Command, tool: &str, elf: &Path, target: &str) -> anyhow::Result<u8> {
    let status = cmd.status().map_err(|e| exit::coded(exit::ERROR, format!("cannot run {tool}: {e}")))?;
    if !status.success() {
        return Err(exit::coded(exit::BUS, format!("{tool} failed ({status}) writing {} to {target}", elf.display())));
    }
    Ok(exit::OK)
}

fn source_dir(a: &BuildArgs) -> PathBuf {
    a.source.clone().unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../firmware"))
}

/// Builds the board's firmware from its directory (so that its `.cargo/config.toml` and the pinned
/// toolchain apply) and returns the ELF.
fn build(a: &BuildArgs) -> anyhow::Result<PathBuf> {
    let root = source_dir(a);
    let dir = root.join("boards").join(a.board.dir());
    if !dir.join("Cargo.toml").is_file() {
        return Err(exit::coded(exit::USAGE, format!("no firmware source at {} (--source DIR)", dir.display())));
    }
    // The host's cargo sets RUSTUP_TOOLCHAIN and friends for its own build; the firmware picks its own.
    let status = Command::new("cargo")
        .current_dir(&dir)
        .env_remove("RUSTUP_TOOLCHAIN")
        .env_remove("CARGO_TARGET_DIR")
        .env_remove("RUSTFLAGS")
        .args(["build", "--release", "-p", a.board.package()])
        .status()
        .map_err(|e| exit::coded(exit::ERROR, format!("cannot run cargo: {e}")))?;
    if !status.success() {
        return Err(exit::coded(exit::ERROR, format!("building the firmware in {} failed ({status})", dir.display())));
    }
    let elf = root.join("target").join(a.board.target()).join("release").join(a.board.elf_name());
    if !elf.is_file() {
        return Err(exit::coded(exit::ERROR, format!("the build left no ELF at {}", elf.display())));
    }
    Ok(elf)
}
