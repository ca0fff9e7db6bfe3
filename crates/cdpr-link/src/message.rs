//! The messages, one enum per direction: [`ToFirmware`] (host to firmware) and [`ToHost`] (firmware to
//! host). Their order on the wire is the protocol: new variants go at the end, and any change to a
//! variant's fields bumps [`crate::PROTOCOL_VERSION`].

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use cdpr_core_f32::Cable;
use cdpr_core_f32::cycle::CycleConfig;
use cdpr_core_f32::sensing::LoadCalibration;

use crate::config::RunSettings;
use crate::name::Name;
use crate::plan::SampleChunk;
use crate::report::{Fault, Outcome, Telemetry};

/// A message from the host to the firmware.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ToFirmware {
    /// Opens the session; the firmware answers [`ToHost::HelloReply`], or [`Fault::Version`].
    Hello {
        /// The host's [`crate::PROTOCOL_VERSION`].
        version: u16,
    },
    /// One cable of the robot (four are needed).
    Cable {
        /// Cable index, 0..=3.
        index: u8,
        /// The cable.
        cable: Cable,
    },
    /// The tension calibration of the servo of one cable (four are needed).
    Sensor {
        /// Cable index, 0..=3.
        index: u8,
        /// Its calibration.
        calibration: LoadCalibration,
    },
    /// The cycle's configuration: the controller's, supervision, the platform's mass and inertia, the
    /// servos' lag, the tension filter, the period and forward kinematics.
    Cycle(CycleConfig),
    /// The session's configuration, servo IDs, watchdog and telemetry rate.
    Run(RunSettings),
    /// Validate the uploaded robot and configuration and arm it ([`Fault::Missing`] or
    /// [`Fault::Invalid`] if they are not complete and valid).
    Commit,
    /// Announces a plan; samples `0..len` follow in [`ToFirmware::Samples`].
    PlanHeader {
        /// Sample period, s.
        period: f32,
        /// Number of samples.
        len: u32,
    },
    /// Consecutive plan samples; `first` must be the next index the firmware expects.
    Samples {
        /// Plan index of the first sample of the chunk.
        first: u32,
        /// The samples.
        samples: SampleChunk,
    },
    /// Starts following the plan from sample 0 (the samples streamed so far).
    Start,
    /// A controlled stop along the plan, then hold.
    Stop,
    /// Keeps the firmware's watchdog from stopping the robot; no reply.
    Heartbeat,
    /// Torque off on every servo at once and the run ends ([`crate::Outcome::Released`]): the host's
    /// second Ctrl-C.
    Release,
}

/// The kind of a [`ToFirmware`] message, without its data (what [`ToHost::Ack`] acknowledges).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum MessageKind {
    /// [`ToFirmware::Hello`].
    Hello,
    /// [`ToFirmware::Cable`].
    Cable,
    /// [`ToFirmware::Sensor`].
    Sensor,
    /// [`ToFirmware::Cycle`].
    Cycle,
    /// [`ToFirmware::Run`].
    Run,
    /// [`ToFirmware::Commit`].
    Commit,
    /// [`ToFirmware::PlanHeader`].
    PlanHeader,
    /// [`ToFirmware::Samples`].
    Samples,
    /// [`ToFirmware::Start`].
    Start,
    /// [`ToFirmware::Stop`].
    Stop,
    /// [`ToFirmware::Heartbeat`].
    Heartbeat,
    /// [`ToFirmware::Release`].
    Release,
}

impl ToFirmware {
    /// The message's kind.
    pub fn kind(&self) -> MessageKind {
        match self {
            ToFirmware::Hello { .. } => MessageKind::Hello,
            ToFirmware::Cable { .. } => MessageKind::Cable,
            ToFirmware::Sensor { .. } => MessageKind::Sensor,
            ToFirmware::Cycle(_) => MessageKind::Cycle,
            ToFirmware::Run(_) => MessageKind::Run,
            ToFirmware::Commit => MessageKind::Commit,
            ToFirmware::PlanHeader { .. } => MessageKind::PlanHeader,
            ToFirmware::Samples { .. } => MessageKind::Samples,
            ToFirmware::Start => MessageKind::Start,
            ToFirmware::Stop => MessageKind::Stop,
            ToFirmware::Heartbeat => MessageKind::Heartbeat,
            ToFirmware::Release => MessageKind::Release,
        }
    }
}

/// The firmware's answer to [`ToFirmware::Hello`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HelloReply {
    /// The firmware's [`crate::PROTOCOL_VERSION`].
    pub version: u16,
    /// The board, e.g. `arduino-mega`.
    pub board: Name,
    /// CPU clock, Hz.
    pub cpu_hz: u32,
    /// Plan samples the firmware's ring buffer holds.
    pub plan_capacity: u16,
}

/// A message from the firmware to the host.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ToHost {
    /// The answer to `Hello`.
    HelloReply(HelloReply),
    /// A message was taken. Every message but `Heartbeat` is answered by an `Ack` or a [`ToHost::Fault`].
    Ack {
        /// Which message.
        of: MessageKind,
    },
    /// The state of the run.
    Telemetry(Telemetry),
    /// The run ended; the firmware holds the last goals and is armed again.
    Done(Outcome),
    /// A message was refused, or the robot stopped.
    Fault(Fault),
    /// The answer to a valid `Commit`: the servos answered, and forward kinematics of their encoders
    /// puts the platform here (the host plans its ramp from this pose).
    Armed {
        /// The located pose, m and rad.
        pose: [f32; 3],
        /// The encoder positions it was located from, steps.
        positions: [i32; 4],
    },
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for super::ToFirmware {}
    impl Sealed for super::ToHost {}
}

/// A message of one direction of the link: [`ToFirmware`] or [`ToHost`]. Sealed, so that only whole
/// messages are framed (a bare struct would decode as garbage on the other side).
pub trait Message: Serialize + DeserializeOwned + sealed::Sealed {}

impl Message for ToFirmware {}
impl Message for ToHost {}
