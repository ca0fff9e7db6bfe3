//! `firmware build | flash`: builds the firmware for a board (its own cargo workspace on a pinned
//! nightly, `firmware/`) and flashes the Arduino Mega with avrdude.

use std::path::{Path, PathBuf};
use std::process::Command;

use clap::{Args, Subcommand, ValueEnum};

use crate::exit;

/// `firmware` subcommands.
#[derive(Subcommand, Debug)]
pub enum FirmwareCommand {
    /// Builds the firmware (release) and prints the path of its ELF.
    Build(BuildArgs),
    /// Builds, then writes the firmware to an Arduino Mega 2560 over its USB port with avrdude.
    Flash(FlashArgs),
}

/// The boards the firmware supports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Board {
    /// Arduino Mega 2560 (ATmega2560, 16 MHz): the seed paper's controller.
    ArduinoMega,
    /// Arm MPS2 AN386 (Cortex-M4F), the board QEMU emulates (`qemu-system-arm -M mps2-an386`).
    Mps2An386,
}

impl Board {
    fn dir(self) -> &'static str {
        match self {
            Board::ArduinoMega => "arduino-mega",
            Board::Mps2An386 => "mps2-an386",
        }
    }
    fn target(self) -> &'static str {
        match self {
            Board::ArduinoMega => "avr-none",
            Board::Mps2An386 => "thumbv7em-none-eabihf",
        }
    }
    fn package(self) -> &'static str {
        match self {
            Board::ArduinoMega => "cdpr-fw-mega",
            Board::Mps2An386 => "cdpr-fw-mps2",
        }
    }
    fn elf_name(self) -> &'static str {
        match self {
            Board::ArduinoMega => "cdpr-fw-mega.elf",
            Board::Mps2An386 => "cdpr-fw-mps2",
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
    /// The board's serial port (the Mega's USB port, e.g. /dev/ttyACM0).
    #[arg(long, value_name = "PATH")]
    pub port: String,
}

/// Runs a `firmware` subcommand.
pub fn run(cmd: &FirmwareCommand) -> anyhow::Result<u8> {
    match cmd {
        FirmwareCommand::Build(a) => {
            let elf = build(a)?;
            outln!("{}", elf.display());
            Ok(exit::OK)
        }
        FirmwareCommand::Flash(a) => {
            if a.build.board != Board::ArduinoMega {
                return Err(exit::coded(
                    exit::USAGE,
                    "only the Arduino Mega is flashed by this command; run the MPS2 build in QEMU (docs/firmware.md)",
                ));
            }
            let elf = build(&a.build)?;
            // The Mega's stk500v2 bootloader at 115200 baud; -D keeps it (no chip erase).
            let status = Command::new("avrdude")
                .args(["-p", "atmega2560", "-c", "wiring", "-P", &a.port, "-b", "115200", "-D", "-U"])
                .arg(format!("flash:w:{}:e", elf.display()))
                .status()
                .map_err(|e| exit::coded(exit::ERROR, format!("cannot run avrdude (apt-get install avrdude): {e}")))?;
            if !status.success() {
                return Err(exit::coded(
                    exit::BUS,
                    format!("avrdude failed ({status}) writing {} to {}", elf.display(), a.port),
                ));
            }
            Ok(exit::OK)
        }
    }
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
