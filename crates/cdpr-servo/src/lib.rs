//! Feetech SMS/STS bus-servo protocol for cdpr: a sans-IO codec, a serial transport and a virtual servo bus.
//!
//! Layers (see `README.md` of this crate):
//! * codec (`no_std`, no allocator): [`checksum`], [`packet`], [`instruction`], [`decoder`], [`register`],
//!   [`encoding`], [`units`], [`feedback`], [`status`], [`timing`], [`id`], [`error`], and the plant trait [`physics`];
//! * the control cycle's transaction as a sans-IO state machine (`no_std`): [`transaction`];
//! * client transport (feature `std`): `port`, `bus`, `bus_error`, `bus_stats`;
//! * device side (feature `std`): `first_order`, `virtual_servo`, `fault`, `virtual_bus`, `link`, `pty`.
//!
//! Protocol facts are cited from `shared/reference/feetech-protocol.md` as "ref §n".
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

// Unit tests use `vec!` even when the library itself is built without `std`.
#[cfg(all(test, not(feature = "std")))]
extern crate std;

pub mod checksum;
pub mod decoder;
pub mod encoding;
pub mod error;
pub mod feedback;
pub mod id;
pub mod instruction;
pub mod packet;
pub mod physics;
pub mod register;
pub mod status;
pub mod timing;
pub mod transaction;
pub mod units;

#[cfg(feature = "std")]
pub mod bus;
#[cfg(feature = "std")]
pub mod bus_error;
#[cfg(feature = "std")]
pub mod bus_stats;
#[cfg(feature = "std")]
pub mod fault;
#[cfg(feature = "std")]
pub mod first_order;
#[cfg(feature = "std")]
pub mod link;
#[cfg(feature = "std")]
pub mod port;
#[cfg(feature = "std")]
pub mod pty;
#[cfg(feature = "std")]
pub mod virtual_bus;
#[cfg(feature = "std")]
pub mod virtual_servo;

pub use decoder::{InstructionDecoder, SizedStatusDecoder, StatusDecoder};
pub use error::{DecodeError, EncodeError};
pub use feedback::Feedback;
pub use id::ServoId;
pub use instruction::{Instruction, InstructionCode};
pub use packet::{InstructionPacket, StatusPacket};
pub use status::StatusFlags;

#[cfg(feature = "std")]
pub use bus::{Bus, BusConfig, Goal, Reply};
#[cfg(feature = "std")]
pub use bus_error::{BusError, BusErrorKind, Request};
#[cfg(feature = "std")]
pub use first_order::{FirstOrderParams, FirstOrderServos};
pub use physics::{ServoCommand, ServoPhysics, ServoState};
#[cfg(feature = "std")]
pub use pty::{PtyOptions, PtyServer};
#[cfg(feature = "std")]
pub use virtual_bus::{InstructionStats, VirtualBus};
#[cfg(feature = "std")]
pub use virtual_servo::VirtualServo;
