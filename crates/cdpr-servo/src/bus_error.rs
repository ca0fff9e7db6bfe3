//! The bus error (feature `std`): which servo, which request, what went wrong. Kept apart from the
//! codec errors in `error` so the codec modules never depend on the instruction set through them.

use crate::error::{DecodeError, EncodeError};
use crate::id::ServoId;
use crate::instruction::InstructionCode;
use crate::status::StatusFlags;
use core::fmt;
use std::time::Duration;

/// The request a bus error belongs to: instruction, and address/length where it has them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Request {
    /// Instruction.
    pub instruction: InstructionCode,
    /// Register address (READ, WRITE, REG_WRITE, SYNC_*).
    pub address: Option<u8>,
    /// Bytes read or written per servo.
    pub length: Option<u8>,
}

impl Request {
    /// A request without address.
    pub const fn bare(instruction: InstructionCode) -> Request {
        Request { instruction, address: None, length: None }
    }
    /// A request at `address` of `length` bytes.
    pub const fn at(instruction: InstructionCode, address: u8, length: u8) -> Request {
        Request { instruction, address: Some(address), length: Some(length) }
    }
}

impl fmt::Display for Request {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.instruction.name())?;
        if let Some(a) = self.address {
            write!(f, " 0x{a:02X}")?;
        }
        if let Some(l) = self.length {
            write!(f, " len {l}")?;
        }
        Ok(())
    }
}

/// What went wrong in a bus transaction.
#[derive(Debug)]
pub enum BusErrorKind {
    /// No (valid) reply before the deadline, after all retries.
    Timeout {
        /// The per-attempt deadline.
        waited: Duration,
        /// Retries made after the first attempt.
        retries: u8,
        /// The last rejected frame, if garbage arrived instead of a reply.
        last_decode_error: Option<DecodeError>,
    },
    /// A valid frame from another servo (ref §1 rule 6).
    WrongId {
        /// The ID that answered.
        actual: ServoId,
    },
    /// A reply whose data length differs from the request.
    WrongLength {
        /// Data bytes requested.
        expected: usize,
        /// Data bytes received.
        actual: usize,
    },
    /// The port reported end of file or a hang-up: the other end closed or the adapter was unplugged.
    Closed(std::io::Error),
    /// Any other I/O error of the port.
    Io(std::io::Error),
    /// The request could not be encoded.
    Encode(EncodeError),
    /// The reply arrived but carried alarm bits; only returned by [`crate::Reply::ok_if_no_alarm`].
    Alarm(StatusFlags),
    /// The call's arguments are inconsistent (e.g. output slice shorter than the ID list).
    InvalidArgument(&'static str),
}

impl fmt::Display for BusErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Timeout { waited, retries, last_decode_error } => {
                let ms = waited.as_secs_f64() * 1e3;
                match last_decode_error {
                    None => write!(f, "no reply within {ms:.1} ms ({retries} retries)"),
                    Some(e) => write!(f, "no valid reply within {ms:.1} ms ({retries} retries; last frame: {e})"),
                }
            }
            Self::WrongId { actual } => write!(f, "reply came from servo {actual}"),
            Self::WrongLength { expected, actual } => {
                write!(f, "reply has {actual} data bytes, expected {expected}")
            }
            Self::Closed(e) => write!(f, "port closed by the other end ({e})"),
            Self::Io(e) => write!(f, "I/O error ({e})"),
            Self::Encode(e) => write!(f, "cannot encode request: {e}"),
            Self::Alarm(flags) => write!(f, "servo reports alarm: {flags}"),
            Self::InvalidArgument(what) => write!(f, "invalid argument: {what}"),
        }
    }
}

/// A failed bus transaction: which servo, which request, what happened.
///
/// Displays as e.g. `servo 3: READ 0x38 len 15: no reply within 2.1 ms (2 retries)`.
#[derive(Debug)]
pub struct BusError {
    /// The servo the failure concerns (broadcast for a failed broadcast write).
    pub servo: ServoId,
    /// The request.
    pub request: Request,
    /// The failure.
    pub kind: BusErrorKind,
}

impl BusError {
    /// True for a timeout (a silent servo).
    pub fn is_timeout(&self) -> bool {
        matches!(self.kind, BusErrorKind::Timeout { .. })
    }
    /// True when the port is gone (hang-up / EOF).
    pub fn is_closed(&self) -> bool {
        matches!(self.kind, BusErrorKind::Closed(_))
    }
}

impl fmt::Display for BusError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "servo {}: {}: {}", self.servo, self.request, self.kind)
    }
}

impl std::error::Error for BusError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &self.kind {
            BusErrorKind::Closed(e) | BusErrorKind::Io(e) => Some(e),
            BusErrorKind::Encode(e) => Some(e),
            BusErrorKind::Timeout { last_decode_error: Some(e), .. } => Some(e),
            _ => None,
        }
    }
}
