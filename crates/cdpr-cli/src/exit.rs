//! Exit codes of `cdpr-cli` (also listed in `--help` and docs/hardware.md), and the error that carries one.

use std::fmt;

/// Success.
pub const OK: u8 = 0;
/// Any other error (I/O, a failed computation, a log that cannot be written).
pub const ERROR: u8 = 1;
/// Bad arguments or a bad input file (robot description, path file); clap uses 2 for usage errors too.
pub const USAGE: u8 = 2;
/// Refused by the pre-flight check: nothing was written to the bus.
pub const REFUSED: u8 = 3;
/// The port was lost or the bus failed (no reply, I/O error) during a run.
pub const BUS: u8 = 4;
/// Safety stop: slack, over-tension or a servo alarm (overload, overheat, voltage, ...).
pub const SAFETY: u8 = 5;
/// Stopped by a second Ctrl-C (torque released), or by SIGTERM after the controlled stop.
pub const INTERRUPTED: u8 = 130;

/// The table printed at the end of `--help`.
pub const HELP: &str = "\
Exit codes:
  0    ok
  1    error (I/O, log file, internal)
  2    usage: bad arguments, bad robot or path file (the message names the field)
  3    refused by the pre-flight check (nothing was written to the bus)
  4    port lost or bus error during the run
  5    safety stop (slack, over-tension, servo alarm)
  130  interrupted: second Ctrl-C (torque released) or SIGTERM (after a controlled stop)";

/// An error that decides the exit code. Wrap it in `anyhow::Error`; `main` finds it with `downcast_ref`.
#[derive(Debug)]
pub struct Coded {
    /// Exit code.
    pub code: u8,
    /// What happened (the cause chain follows in anyhow's context, if any).
    pub message: String,
}

impl fmt::Display for Coded {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Coded {}

/// An `anyhow::Error` with an exit code.
pub fn coded(code: u8, message: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(Coded { code, message: message.into() })
}

/// The exit code an error maps to: the first [`Coded`] in its chain, else [`ERROR`].
pub fn code_of(e: &anyhow::Error) -> u8 {
    e.chain().find_map(|c| c.downcast_ref::<Coded>()).map_or(ERROR, |c| c.code)
}
