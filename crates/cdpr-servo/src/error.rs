//! Codec errors (`no_std`): why a frame could not be encoded or was rejected by a decoder. The bus
//! error that names the servo and the request is in `bus_error`.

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
