//! Errors of the link: why a message could not be framed, and why received bytes were not a message.
//! Each carries its data; none is ever a panic.

use core::fmt;

use serde::{Deserialize, Serialize};

/// Why a message could not be encoded into a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EncodeError {
    /// The caller's buffer cannot hold the frame.
    BufferTooSmall {
        /// Bytes that always suffice ([`crate::MAX_FRAME`]: every message fits).
        needed: usize,
        /// Bytes the buffer has.
        available: usize,
    },
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            EncodeError::BufferTooSmall { needed, available } => {
                write!(f, "frame buffer of {available} bytes too small for this frame ({needed} bytes always suffice)")
            }
        }
    }
}

impl core::error::Error for EncodeError {}

/// Why the bytes of one frame (up to a 0x00) were not a message. The decoder is ready for the next
/// frame after each of these.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    /// More than the decoder's capacity arrived without a 0x00; everything up to the next 0x00 is dropped.
    /// Reported once, when the capacity is exceeded.
    Overlong {
        /// The decoder's capacity, bytes between delimiters.
        capacity: usize,
    },
    /// The bytes are not valid COBS (a code byte points past the end of the frame).
    Cobs,
    /// The frame is too short to hold a message tag and the checksum.
    TooShort {
        /// Decoded bytes (message and checksum).
        len: usize,
    },
    /// The checksum does not match: the frame was corrupted on the line.
    Crc {
        /// CRC computed over the received message bytes.
        computed: u16,
        /// CRC carried by the frame.
        received: u16,
    },
    /// The checksum matches but the bytes are not a message of this direction: the two ends run
    /// different protocol versions, or a bug.
    Message(MessageError),
}

/// How a checksummed frame failed to be a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum MessageError {
    /// The bytes end before the message does.
    Truncated,
    /// Bytes are left over after the message.
    TrailingBytes {
        /// How many.
        count: u8,
    },
    /// An unknown message tag, or a value no message has (a bool that is not 0 or 1, an overlong
    /// varint, a sample count outside 1..=3, ...).
    Invalid,
}

/// The class of a [`FrameError`], without its data: what the firmware reports in
/// [`crate::Fault::Frame`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FrameErrorKind {
    /// [`FrameError::Overlong`].
    Overlong,
    /// [`FrameError::Cobs`].
    Cobs,
    /// [`FrameError::TooShort`].
    TooShort,
    /// [`FrameError::Crc`].
    Crc,
    /// [`FrameError::Message`].
    Message(MessageError),
}

impl FrameError {
    /// The class of the error.
    pub fn kind(&self) -> FrameErrorKind {
        match *self {
            FrameError::Overlong { .. } => FrameErrorKind::Overlong,
            FrameError::Cobs => FrameErrorKind::Cobs,
            FrameError::TooShort { .. } => FrameErrorKind::TooShort,
            FrameError::Crc { .. } => FrameErrorKind::Crc,
            FrameError::Message(e) => FrameErrorKind::Message(e),
        }
    }
}

impl fmt::Display for MessageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            MessageError::Truncated => write!(f, "the message ends early"),
            MessageError::TrailingBytes { count } => write!(f, "{count} bytes follow the message"),
            MessageError::Invalid => write!(f, "unknown message tag or invalid value"),
        }
    }
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            FrameError::Overlong { capacity } => {
                write!(f, "frame longer than {capacity} bytes; dropped up to the next delimiter")
            }
            FrameError::Cobs => write!(f, "frame is not valid COBS"),
            FrameError::TooShort { len } => write!(f, "frame of {len} bytes is too short for a message and its CRC"),
            FrameError::Crc { computed, received } => {
                write!(f, "CRC mismatch: computed 0x{computed:04X}, frame carries 0x{received:04X}")
            }
            FrameError::Message(e) => write!(f, "CRC good but not a message (protocol version mismatch?): {e}"),
        }
    }
}

impl core::error::Error for FrameError {}
impl core::error::Error for MessageError {}
