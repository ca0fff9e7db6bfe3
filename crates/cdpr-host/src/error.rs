//! The host's errors: a kind that decides what the caller makes of it (the CLI's exit code), and a
//! message that names what is wrong and where.

use std::fmt;

/// What kind of failure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Bad input (a setting, a file, a baud rate).
    Usage,
    /// Refused before anything moved (the robot cannot be located, a plan fails its checks).
    Refused,
    /// The port or the bus failed.
    Bus,
    /// Anything else.
    Other,
}

/// An error with its kind.
#[derive(Debug, Clone, PartialEq)]
pub struct HostError {
    /// What kind.
    pub kind: Kind,
    /// What went wrong, and where.
    pub message: String,
}

impl HostError {
    /// An error of `kind`.
    pub fn new(kind: Kind, message: impl Into<String>) -> Self {
        HostError { kind, message: message.into() }
    }

    /// A bus error.
    pub fn bus(message: impl Into<String>) -> Self {
        Self::new(Kind::Bus, message)
    }
}

impl fmt::Display for HostError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for HostError {}
