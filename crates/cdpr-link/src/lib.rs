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
//! The messages are plain `f32`/`i32`/`u8` data mirroring the core's types field for field (the crate
//! does not depend on `cdpr-core`: the host runs the core in f64, the firmware in f32). `no_std`, no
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
mod model;
mod name;
mod plan;
mod report;
#[cfg(test)]
mod tests;

pub use checksum::{CRC_LEN, crc16};
pub use config::{ControlConfig, ControlKind, CycleSettings, FkSettings, RunSettings, RunnerConfig, SupervisorConfig};
pub use decoder::{Decoder, Feed, FirmwareDecoder, HostDecoder};
pub use error::{EncodeError, FrameError, FrameErrorKind, MessageError};
pub use frame::{MAX_FRAME, encode, max_frame_len};
#[cfg(feature = "std")]
pub use frame::{encode_to_vec, write_message};
pub use message::{HelloReply, Message, MessageKind, ToFirmware, ToHost};
pub use model::{Cable, LoadCalibration, Pulley, Winch};
pub use name::{NAME_LEN, Name};
pub use plan::{PlanSample, SampleChunk};
pub use report::{BusFault, CoreError, Fault, Flags, Outcome, Phase, Problem, Stage, StopReason, Telemetry};

/// Version of the protocol: the host's `Hello` and the firmware's `HelloReply` carry it, and the
/// firmware refuses a host of another version. Bumped on any change to a message's layout.
pub const PROTOCOL_VERSION: u16 = 3;
