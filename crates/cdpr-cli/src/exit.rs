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
/// The port was lost or the bus failed (no reply, I/O error), or the firmware's host link went silent
/// or its plan ran dry, during a run.
pub const BUS: u8 = 4;
/// Safety stop: slack, over-tension or a servo alarm (overload, overheat, voltage, ...).
pub const SAFETY: u8 = 5;
/// Stopped by Ctrl-C: decelerated and stopped, or (a second Ctrl-C) torque released.
pub const INTERRUPTED: u8 = 130;
/// Stopped by SIGTERM, after the controlled stop (128 + 15, as a shell reports a terminated job).
pub const TERMINATED: u8 = 143;

/// The table printed at the end of `--help`.
pub const HELP: &str = "\
Exit codes:
  0    ok
  1    error (I/O, log file, internal)
  2    usage: bad arguments, bad robot or path file (the message names the field)
  3    refused by the pre-flight check (nothing was written to the bus)
  4    port lost, bus error, firmware link lost or plan underrun during the run
  5    safety stop (slack, over-tension, servo alarm; also one during a Ctrl-C's stop)
  130  interrupted by Ctrl-C (stopped; a second Ctrl-C releases the torque)
  143  terminated by SIGTERM (after a controlled stop)";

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

/// A host error with the exit code its kind means.
pub fn host(e: cdpr_host::HostError) -> anyhow::Error {
    let code = match e.kind {
        cdpr_host::Kind::Usage => USAGE,
        cdpr_host::Kind::Refused => REFUSED,
        cdpr_host::Kind::Bus => BUS,
        cdpr_host::Kind::Other => ERROR,
    };
    coded(code, e.message)
}

/// The exit code of a session's outcome.
pub fn of_outcome(o: &cdpr_core::session::Outcome) -> u8 {
    use cdpr_core::session::{Interrupt, Outcome};
    match o {
        Outcome::Completed => OK,
        Outcome::Interrupted(Interrupt::Terminate) => TERMINATED,
        Outcome::Interrupted(_) => INTERRUPTED,
        Outcome::SafetyStop(_) => SAFETY,
        Outcome::BusLost { .. } | Outcome::LinkLost | Outcome::PlanUnderrun { .. } => BUS,
    }
}

/// The exit code a run ends with, saying on stderr what ended it (`message`, the summary's): the
/// outcome's, or [`ERROR`] for a completed run whose log could not be finished.
pub fn finish(o: &cdpr_core::session::Outcome, message: Option<&str>, log_error: Option<&str>) -> u8 {
    use cdpr_core::session::Outcome;
    if let Some(e) = log_error {
        eprintln!("cdpr-cli: error: {e}");
    }
    let m = message.unwrap_or("");
    match o {
        Outcome::Completed if log_error.is_some() => return ERROR,
        Outcome::Completed | Outcome::Interrupted(_) => {}
        Outcome::SafetyStop(_) => eprintln!("cdpr-cli: safety stop: {m}"),
        _ => eprintln!("cdpr-cli: error: {m}; the run was stopped"),
    }
    of_outcome(o)
}
