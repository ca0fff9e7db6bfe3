//! The host link between the PC (`cdpr-cli`) and the firmware: typed messages in checksummed frames.
//!
//! A frame on the wire is `COBS(postcard(message) ++ crc16_le) ++ 0x00`: postcard serializes the
//! message, CRC-16/IBM-3740 ([`crc16`]) follows it little-endian, COBS removes every zero byte, and
//! one 0x00 ends the frame. Every frame of either direction is at most [`MAX_FRAME`] (160) bytes,
//! which the ATmega2560's small RAM dictates: the robot is therefore uploaded in pieces
//! (one message per cable, per servo calibration, per configuration part) and the plan is streamed in
//! chunks of three samples into the firmware's ring buffer.
//!
//! - [`encode`] writes one message as one frame into the caller's buffer;
//! - [`Decoder`] takes bytes (one at a time or slices) and yields one `Result<message, FrameError>`
//!   per frame, resynchronising at the next 0x00 after any error;
//! - [`ToFirmware`] and [`ToHost`] are the messages of the two directions.
//!
//! The messages carry the core's own types, in single precision as the firmware runs them
//! (`cdpr-core-f32`: [`Cable`], [`LoadCalibration`], [`CycleConfig`], [`PlanSample`], [`Flags`],
//! [`Phase`]), serialized by their serde derives, so that a field added to the core travels without a
//! copy to keep in step; the host narrows its f64 values in one place ([`host`]). What the core holds
//! as `&'static str` or `usize` (its errors, stop reasons and outcome) travels as the link's own
//! [`StopReason`], [`CoreError`] and [`Outcome`], converted from the core's by `From`. `no_std`, no
//! allocator, no panics on any input; the `std` feature (default) adds [`encode_to_vec`] and
//! [`write_message`]. Not for: the session logic (which stage takes which message, timeouts, retries)
//! of either end, which lives in the CLI and the firmware; the README gives the protocol's order.

// Tests use std (Vec, proptest) whatever the features; the library itself is no_std without `std`.
#![cfg_attr(not(any(feature = "std", test)), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

mod checksum;
mod config;
mod decoder;
mod error;
mod frame;
#[cfg(feature = "host")]
pub mod host;
mod message;
mod name;
mod plan;
mod report;
#[cfg(test)]
mod tests;

/// The firmware's core, whose types the messages carry.
pub use cdpr_core_f32;
pub use cdpr_core_f32::cycle::{CycleConfig, Flags};
pub use cdpr_core_f32::sensing::LoadCalibration;
pub use cdpr_core_f32::session::{Phase, SessionConfig};
pub use cdpr_core_f32::{Cable, Winch};
pub use checksum::{CRC_LEN, crc16};
pub use config::RunSettings;
pub use decoder::{Decoder, Feed, FirmwareDecoder, HostDecoder};
pub use error::{EncodeError, FrameError, FrameErrorKind, MessageError};
pub use frame::{MAX_FRAME, encode, max_frame_len};
#[cfg(feature = "std")]
pub use frame::{encode_to_vec, write_message};
pub use message::{HelloReply, Message, MessageKind, ToFirmware, ToHost};
pub use name::{NAME_LEN, Name};
pub use plan::{PlanSample, SampleChunk};
pub use report::{BusFault, CoreError, Fault, Outcome, Problem, Stage, StopReason, Telemetry};

/// Version of the protocol: the host's `Hello` and the firmware's `HelloReply` carry it, and the
/// firmware refuses a host of another version. Bumped on any change to a message's layout.
pub const PROTOCOL_VERSION: u16 = 5;
