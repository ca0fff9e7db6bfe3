//! The firmware in its emulators, for end-to-end tests: builds a board's ELF (the firmware's own
//! workspace and pinned toolchain) and runs it in QEMU (Cortex-M4F) or simavr (ATmega2560), its servo
//! bus wired to a tty (the pty of `cdpr-cli mock-bus`), its host link on a new pty.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};

/// A board the firmware runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Board {
    /// Arduino Mega 2560, in simavr.
    Mega,
    /// Arm MPS2 AN386 (Cortex-M4F), in QEMU.
    Mps2,
}

impl Board {
    fn dir(self) -> &'static str {
        match self {
            Board::Mega => "arduino-mega",
            Board::Mps2 => "mps2-an386",
        }
    }
    fn elf(self) -> &'static str {
        match self {
            Board::Mega => "target/avr-none/release/cdpr-fw-mega.elf",
            Board::Mps2 => "target/thumbv7em-none-eabihf/release/cdpr-fw-mps2",
        }
    }
}

/// The firmware's source tree.
pub fn firmware_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../firmware")
}

/// A command with the host build's toolchain and cargo settings removed, so that the firmware's
/// `rust-toolchain.toml` and `.cargo/config.toml` decide.
fn clean(cmd: &mut Command) -> &mut Command {
    for (k, _) in std::env::vars_os() {
        let k = k.to_string_lossy().into_owned();
        let host_only =
            k == "RUSTUP_TOOLCHAIN" || k.starts_with("CARGO_") && k != "CARGO_HOME" || k.starts_with("RUST");
        if host_only && k != "RUSTUP_HOME" {
            cmd.env_remove(&k);
        }
    }
    cmd.env_remove("CARGO")
}

/// Builds the board's firmware (release; incremental, so a no-op when `scripts/test.sh` built it) and
/// returns its ELF.
pub fn build(board: Board) -> PathBuf {
    let dir = firmware_dir().join("boards").join(board.dir());
    let status = clean(Command::new("cargo").current_dir(&dir).args(["build", "--release", "--quiet"]))
        .status()
        .unwrap_or_else(|e| panic!("cannot run cargo in {}: {e}", dir.display()));
    assert!(status.success(), "building the firmware in {} failed ({status})", dir.display());
    let elf = firmware_dir().join(board.elf());
    assert!(elf.is_file(), "no firmware ELF at {}", elf.display());
    elf
}

/// The simavr harness (`firmware/simavr/cdpr-simavr.c` against libsimavr), built if missing.
fn simavr_harness() -> PathBuf {
    let bin = firmware_dir().join("simavr/build/cdpr-simavr");
    if !bin.is_file() {
        let script = firmware_dir().join("scripts/simavr-build.sh");
        let status = Command::new("sh").arg(&script).status().expect("running simavr-build.sh");
        assert!(status.success(), "{} failed: needs gcc, libsimavr-dev, libelf-dev", script.display());
    }
    bin
}

/// A running emulator and the pty of the firmware's host link.
pub struct Emulator {
    child: Child,
    stdout: BufReader<ChildStdout>,
    /// The host link's pty (UART0 / USART0).
    pub host: String,
}

impl Emulator {
    /// Starts `elf` of `board` with its servo bus on the tty `bus`.
    pub fn start(board: Board, elf: &Path, bus: &str) -> Emulator {
        let mut cmd = match board {
            Board::Mps2 => {
                let mut c = Command::new("bash");
                c.arg(firmware_dir().join("scripts/qemu-mps2.sh")).arg(elf).arg(bus);
                c
            }
            Board::Mega => {
                let mut c = Command::new(simavr_harness());
                c.arg("--usart1").arg(bus);
                // Extra harness arguments, e.g. `--profile FILE` to see where a run's time goes
                // (firmware/scripts/avr-profile.py --from FILE).
                if let Ok(extra) = std::env::var("CDPR_SIMAVR_ARGS") {
                    c.args(extra.split_whitespace());
                }
                c.arg(elf);
                c
            }
        };
        let mut child = cmd
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap_or_else(|e| panic!("starting the emulator for {board:?}: {e}"));
        let mut stdout = BufReader::new(child.stdout.take().expect("piped stdout"));
        let key = if board == Board::Mps2 { "host " } else { "usart0 " };
        let mut host = None;
        for _ in 0..4 {
            let mut line = String::new();
            if stdout.read_line(&mut line).unwrap_or(0) == 0 {
                break;
            }
            if let Some(p) = line.trim().strip_prefix(key) {
                host = Some(p.to_string());
                break;
            }
        }
        let host = host.unwrap_or_else(|| panic!("the {board:?} emulator printed no `{key}PTY` line"));
        Emulator { child, stdout, host }
    }

    /// Stops the emulator (SIGTERM) and returns what it printed after the pty lines (simavr: its
    /// `exit cycles=... realtime_ratio=...` line).
    pub fn stop(mut self) -> String {
        crate::signal(self.child.id(), "TERM");
        let mut rest = String::new();
        let _ = self.stdout.read_to_string(&mut rest);
        let _ = self.child.wait();
        rest
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
