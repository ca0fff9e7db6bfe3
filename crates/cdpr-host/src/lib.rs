//! cdpr-host: the host's shells of a cdpr session.
//!
//! The session ([`cdpr_core::session`]) is the one loop; this crate is what stands around it on a PC:
//! - [`rig`]: `--port` or `--mock` as one servo bus and a clock (a serial port or the pty of
//!   `mock-bus` on the wall clock; the in-process virtual bus on simulated or wall time);
//! - [`shell`]: that bus as the session's shell, with the hooks the caller fills in (signals, a log, a
//!   prompt for the person at the robot);
//! - [`record`] and [`stats`]: what each cycle records and what a run measures, built once for every
//!   shell (the bus, the in-process plant, the firmware's telemetry);
//! - [`run`]: a plan followed on the bus, start to outcome;
//! - [`firmware`]: the host side of the firmware's link (upload, stream, telemetry).
//!
//! Not for: argument parsing, files, signals and printing (the CLI), the math (the core), the
//! protocol (cdpr-servo, cdpr-link).

pub mod clock;
pub mod error;
pub mod firmware;
pub mod record;
pub mod rig;
pub mod run;
pub mod shell;
pub mod stats;

pub use error::{HostError, Kind};
