//! Every error of the crate: codec errors (`no_std`) and, with `std`, the bus error that names the servo
//! and the instruction.

use core::fmt;

/// Why a frame could not be encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EncodeError {
    /// The caller's buffer is too small.
    BufferTooSmall {
        /// Bytes the frame needs (at least).
        needed: usize,
        /// Bytes the buffer has.
        available: usize,
    },
    /// More parameters than a frame can carry (LEN ≤ 250, ref §1).
    TooLong {
        /// Parameter bytes requested (at least).
        params: usize,
        /// Maximum parameter bytes.
        max: usize,
    },
    /// SYNC_WRITE data whose size is not the declared per-servo length.
    BadSyncBlocks {
        /// Declared bytes per servo.
        length: u8,
        /// Offending size (an entry's data, or the whole block area).
        bytes: usize,
    },
    /// A value does not fit its register encoding.
    OutOfRange {
        /// The value.
        value: i32,
        /// Smallest encodable value.
        min: i32,
        /// Largest encodable value.
        max: i32,
    },
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::BufferTooSmall { needed, available } => {
                write!(f, "buffer too small: frame needs {needed} bytes, buffer has {available}")
            }
            Self::TooLong { params, max } => write!(f, "{params} parameter bytes exceed the maximum {max}"),
            Self::BadSyncBlocks { length, bytes } => {
                write!(f, "sync-write data of {bytes} bytes does not match {length} bytes per servo")
            }
            Self::OutOfRange { value, min, max } => write!(f, "value {value} outside {min}..={max}"),
        }
    }
}

impl core::error::Error for EncodeError {}

/// Why bytes were rejected by a decoder. The decoder resynchronises after each (ref §1 receiver rules).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DecodeError {
    /// ID byte not allowed in this direction (status: > 0xFD; instruction: 0xFF).
    BadId {
        /// The byte.
        id: u8,
    },
    /// LEN below 2 or above the decoder's bound.
    BadLength {
        /// The LEN byte.
        len: u8,
        /// The decoder's maximum.
        max: u8,
    },
    /// Status byte with bit 7 set, which no servo sends (ref §1 rule 4).
    BadStatusByte {
        /// The byte.
        error: u8,
    },
    /// Checksum mismatch.
    Checksum {
        /// Checksum computed over the frame.
        expected: u8,
        /// Checksum byte received.
        actual: u8,
    },
    /// Instruction byte not in the SMS/STS set.
    UnknownInstruction {
        /// The byte.
        code: u8,
    },
    /// Parameter count wrong for the instruction.
    BadParams {
        /// The instruction byte.
        code: u8,
        /// Parameter bytes received.
        len: usize,
    },
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::BadId { id } => write!(f, "invalid ID byte 0x{id:02X}"),
            Self::BadLength { len, max } => write!(f, "invalid LEN {len} (allowed 2..={max})"),
            Self::BadStatusByte { error } => write!(f, "invalid status byte 0x{error:02X} (bit 7 set)"),
            Self::Checksum { expected, actual } => {
                write!(f, "bad checksum (expected 0x{expected:02X}, got 0x{actual:02X})")
            }
            Self::UnknownInstruction { code } => write!(f, "unknown instruction 0x{code:02X}"),
            Self::BadParams { code, len } => write!(f, "instruction 0x{code:02X} with {len} parameter bytes"),
        }
    }
}

impl core::error::Error for DecodeError {}

#[cfg(feature = "std")]
pub use bus_error::*;

#[cfg(feature = "std")]
mod bus_error {
    use super::{DecodeError, EncodeError};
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
}
