//! What the firmware reports: telemetry each few cycles, how a run ended, and faults.
//!
//! [`Telemetry`] carries the core's [`Phase`] and [`Flags`]. [`Outcome`], [`StopReason`] and
//! [`CoreError`] are the core's types of the same names as the wire can carry them (names as [`Name`]s,
//! cable indices as `u8`, counted from 0 like the core's), each made `From` the core's here, once.
//! [`Fault`] is the link's own: why the firmware refused a message or stopped.

use cdpr_core_f32::cycle::Flags;
use cdpr_core_f32::session::Phase;
use serde::{Deserialize, Serialize};

use crate::error::FrameErrorKind;
use crate::message::MessageKind;
use crate::name::Name;

/// The state of the run, sent every `telemetry_every` cycles while a plan runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Telemetry {
    /// Time since `Start`, s (f32: 0.25 ms resolution after an hour).
    pub time: f32,
    /// Plan samples before this index are no longer needed: their ring slots may be refilled. The host
    /// may stream up to `consumed + plan_capacity`.
    pub consumed: u32,
    /// Index of the next sample the firmware expects (samples `..received` have arrived).
    pub received: u32,
    /// Phase of the run.
    pub phase: Phase,
    /// Where on the plan the set pose is: a fractional sample index (the runner's time scaling), from
    /// which the host, which holds the plan, has the set pose.
    pub progress: f32,
    /// The pose estimate from the encoders, m and rad.
    pub pose_est: [f32; 3],
    /// Estimated (filtered) tensions, N.
    pub tensions_est: [f32; 4],
    /// Planned tensions, N.
    pub tensions_set: [f32; 4],
    /// Winch goals sent this cycle (the last ones sent if the controller gave none), steps.
    pub goals: [i32; 4],
    /// Encoder positions the cycle ran on, steps.
    pub positions: [i32; 4],
    /// Flags of this cycle.
    pub flags: Flags,
    /// Time the last cycle took to compute (bus traffic excluded), us.
    pub compute_us: u32,
    /// Longest compute time since `Start`, us.
    pub worst_compute_us: u32,
    /// Time the last cycle's bus transaction took (goals and read request out, the last reply in), us.
    pub bus_us: u32,
    /// Time encoding and writing the previous telemetry frame to the host link took, us (0 for the
    /// first).
    pub host_us: u32,
    /// Measured period of the last cycle, us.
    pub period_us: u32,
    /// Cycles since `Start` that did not finish within their period.
    pub overruns: u32,
    /// Stack never touched since boot, bytes (the firmware's high-water mark).
    pub stack_free: u16,
    /// The cycle's tracking error: its pose estimate's distance from the set pose, m (the one its
    /// supervisor judges).
    pub tracking_error: f32,
    /// Bytes from the host the firmware's receiver lost or got damaged since `Start` (its UART overran
    /// or saw a framing error, or its receive ring was full), saturating at 255.
    pub rx_lost_host: u8,
    /// The same on the servo bus: what a noisy line or a slow main loop costs there (the replies'
    /// checksums refuse what the losses damaged, and the transaction retries).
    pub rx_lost_bus: u8,
}

/// An input the core's algorithms refused (`cdpr_core::CoreError`); names of inputs travel as
/// [`Name`]s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum CoreError {
    /// An input contains NaN or an infinity.
    NotFinite {
        /// Which input.
        what: Name,
    },
    /// The platform reference point lies outside the frame.
    OutsideFrame {
        /// The coordinate out of range (0 = x, 1 = y, 2 = z).
        axis: u8,
        /// Its value, m.
        value: f32,
        /// Lower end of the frame on that axis, m.
        min: f32,
        /// Upper end, m.
        max: f32,
    },
    /// A cable has (nearly) zero length.
    ZeroLength {
        /// Cable index.
        cable: u8,
    },
    /// The attachment point lies inside the exit pulley's circle.
    InsidePulley {
        /// Cable index.
        cable: u8,
    },
    /// A matrix that must be invertible is singular.
    Singular {
        /// Which matrix.
        what: Name,
    },
    /// The method needs another redundancy.
    Redundancy {
        /// Redundancy the method needs.
        needed: u8,
        /// Redundancy of the robot.
        actual: u8,
    },
    /// A length maps to a step count outside the servo's multi-turn range.
    StepsOutOfRange {
        /// Cable index.
        cable: u8,
        /// Steps asked for.
        steps: f32,
    },
    /// The tension margin leaves a cable no range.
    TensionMargin {
        /// Cable index.
        cable: u8,
        /// Its lower tension limit, N.
        f_min: f32,
        /// Its upper tension limit, N.
        f_max: f32,
        /// The margin, N.
        margin: f32,
    },
    /// A negative or non-finite tension margin.
    NegativeMargin {
        /// The margin, N.
        margin: f32,
    },
}

/// Why the cycle stopped the robot (`cdpr_core::cycle::StopReason`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum StopReason {
    /// A cable stayed slack for the grace time.
    Slack {
        /// Cable index.
        cable: u8,
        /// Its estimated tension, N.
        tension: f32,
        /// How long it had been slack, s.
        seconds: f32,
    },
    /// A cable's estimated tension exceeded `f_max` times the factor.
    OverTension {
        /// Cable index.
        cable: u8,
        /// Its estimated tension, N.
        tension: f32,
        /// The limit, N.
        limit: f32,
    },
    /// A servo reports an alarm.
    Alarm {
        /// Cable index.
        cable: u8,
        /// The alarm bits.
        bits: u8,
    },
    /// A servo does not hold the goal sent to it.
    GoalNotHeld {
        /// Cable index.
        cable: u8,
        /// Goal sent, steps.
        sent: i32,
        /// Goal reported, steps.
        reported: i32,
    },
    /// The pose estimate is too far from the set pose.
    Tracking {
        /// The error, m.
        error: f32,
        /// The limit, m.
        limit: f32,
    },
    /// Forward kinematics has not converged for the grace time.
    EstimateLost {
        /// How long, s.
        seconds: f32,
    },
    /// The hybrid loop needs tensions and the readings give none.
    NoTensionEstimate,
    /// The controller refused its input.
    Controller(CoreError),
}

/// How a run ended (`cdpr_core::session::Outcome`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Outcome {
    /// The plan ran to its end.
    Completed,
    /// Stopped on the host's `Stop`.
    Interrupted,
    /// Stopped under control after a safety trigger.
    SafetyStop(StopReason),
    /// The servo bus failed (a [`Fault::Bus`] precedes it): nothing could be commanded any more, and
    /// the servos hold their last goals.
    BusLost {
        /// The servo that stopped answering.
        servo: u8,
    },
    /// The host went silent (a [`Fault::Watchdog`] precedes it): the firmware stopped under control.
    LinkLost,
    /// The plan ran dry (a [`Fault::PlanUnderrun`] precedes it): the firmware stopped under control on
    /// the samples it had.
    Underrun {
        /// The first sample it needed and did not have.
        needed: u32,
    },
    /// The host's `Release`: torque off on every servo.
    Released,
}

/// The protocol's stages, in order; a message of a later stage is refused in an earlier one with
/// [`Fault::OutOfOrder`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Stage {
    /// After boot: only `Hello` is taken.
    Greeting,
    /// Robot, sensor and configuration being uploaded, in any order, until `Commit`.
    Uploading,
    /// The robot validated; `PlanHeader`, `Samples` and `Start` are taken, and uploads again (they
    /// disarm it until the next `Commit`).
    Armed,
    /// A plan runs: `Samples`, `Stop` and `Heartbeat` are taken; `Done` returns to `Armed`.
    Running,
}

/// What is wrong with an uploaded value, for [`Fault::Invalid`] (the core's `ModelError` and
/// `ConfigError` cases, and the link's own).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Problem {
    /// NaN or infinite.
    NotFinite,
    /// Must be positive (or non-negative).
    NotPositive,
    /// Outside its allowed range.
    OutOfRange,
    /// A lower bound is not below its upper bound (`value` is the lower bound).
    BoundsOrder,
    /// A winch direction that is neither +1 nor -1.
    Direction,
    /// All anchors lie on one line.
    CollinearAnchors,
    /// The length range needs more servo steps than the multi-turn register holds.
    StepRange,
    /// A pulley's swivel axis has zero length.
    PulleyAxis,
    /// The tension margin leaves no range.
    TensionMargin,
    /// A cable or servo index beyond the robot's four.
    Index,
    /// A servo ID that is the broadcast ID or used twice.
    ServoId,
}

/// What went wrong on the servo bus, for [`Fault::Bus`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BusFault {
    /// No valid reply before the deadline, after all retries.
    Timeout,
    /// A valid reply from another servo.
    WrongId {
        /// The ID that answered.
        answered: u8,
    },
    /// A reply whose data length differs from the request.
    WrongLength {
        /// Data bytes requested.
        expected: u8,
        /// Data bytes received.
        received: u8,
    },
    /// Replies arrived but failed their checksum or framing.
    Corrupt,
}

/// Why the firmware refused a message or stopped the robot. Sent as [`crate::ToHost::Fault`]; a fault
/// while running is followed by a controlled stop and [`crate::ToHost::Done`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Fault {
    /// A frame from the host was rejected (bad CRC, bad COBS, overlong, undecodable).
    Frame(FrameErrorKind),
    /// `Hello` carried another protocol version.
    Version {
        /// The firmware's version.
        expected: u16,
        /// The host's.
        received: u16,
    },
    /// A message not taken in the firmware's present stage (e.g. `Start` before `Commit`).
    OutOfOrder {
        /// The message.
        message: MessageKind,
        /// The stage the firmware is in.
        stage: Stage,
    },
    /// `Commit` before this part was uploaded.
    Missing {
        /// Which message is missing (`Cable`, `Sensor`, `Cycle`, `Run`).
        part: MessageKind,
        /// Cable or servo index, for `Cable` and `Sensor`.
        index: Option<u8>,
    },
    /// The uploaded robot or configuration does not validate.
    Invalid {
        /// Cable index, if the field belongs to a cable (or servo).
        cable: Option<u8>,
        /// Field name, as in the core (`f_min`, `winch.direction`, `force_gain`, ...).
        field: Name,
        /// What is wrong.
        problem: Problem,
        /// The offending value (NaN when there is none).
        value: f32,
    },
    /// `Samples` whose first index is not the next one expected.
    SampleOrder {
        /// The index expected.
        expected: u32,
        /// The index received.
        received: u32,
    },
    /// `Samples` that do not fit the ring buffer (the host streamed too far ahead) or the plan's length.
    PlanOverflow {
        /// First index of the refused chunk.
        first: u32,
        /// Samples the firmware's ring holds.
        capacity: u16,
    },
    /// The runner needed a sample that had not arrived.
    PlanUnderrun {
        /// The sample index needed.
        needed: u32,
        /// Samples received so far.
        received: u32,
    },
    /// No valid frame from the host for the watchdog time.
    Watchdog {
        /// Time since the last valid frame, s.
        silent: f32,
    },
    /// The servo bus failed.
    Bus {
        /// The servo's bus ID.
        servo: u8,
        /// What went wrong.
        error: BusFault,
    },
    /// Bytes from the host were lost or damaged on receipt (the UART overran or saw a framing error,
    /// or the receive ring was full); the frame they belonged to fails its CRC and is refused too.
    Lost {
        /// Bytes lost since the last report.
        bytes: u32,
    },
}

use cdpr_core_f32 as core_f32;

fn index(i: usize) -> u8 {
    i.min(u8::MAX as usize) as u8
}

impl From<&core_f32::error::CoreError> for CoreError {
    fn from(e: &core_f32::error::CoreError) -> CoreError {
        use core_f32::error::CoreError as E;
        match *e {
            E::NotFinite { what } => CoreError::NotFinite { what: Name::truncated(what) },
            E::OutsideFrame { axis, value, min, max } => CoreError::OutsideFrame { axis: index(axis), value, min, max },
            E::ZeroLength { cable } => CoreError::ZeroLength { cable: index(cable) },
            E::InsidePulley { cable } => CoreError::InsidePulley { cable: index(cable) },
            E::Singular { what } => CoreError::Singular { what: Name::truncated(what) },
            E::Redundancy { needed, actual } => CoreError::Redundancy { needed: index(needed), actual: index(actual) },
            E::StepsOutOfRange { cable, steps } => CoreError::StepsOutOfRange { cable: index(cable), steps },
            E::TensionMargin { cable, f_min, f_max, margin } => {
                CoreError::TensionMargin { cable: index(cable), f_min, f_max, margin }
            }
            E::NegativeMargin { margin } => CoreError::NegativeMargin { margin },
        }
    }
}

impl From<&core_f32::cycle::StopReason> for StopReason {
    fn from(r: &core_f32::cycle::StopReason) -> StopReason {
        use core_f32::cycle::StopReason as R;
        match *r {
            R::Slack { cable, tension, seconds } => StopReason::Slack { cable: index(cable), tension, seconds },
            R::OverTension { cable, tension, limit } => StopReason::OverTension { cable: index(cable), tension, limit },
            R::Alarm { cable, bits } => StopReason::Alarm { cable: index(cable), bits },
            R::GoalNotHeld { cable, sent, reported } => StopReason::GoalNotHeld { cable: index(cable), sent, reported },
            R::Tracking { error, limit } => StopReason::Tracking { error, limit },
            R::EstimateLost { seconds } => StopReason::EstimateLost { seconds },
            R::NoTensionEstimate => StopReason::NoTensionEstimate,
            R::Controller(e) => StopReason::Controller(CoreError::from(&e)),
        }
    }
}

impl Outcome {
    /// The session's outcome as the wire carries it; `servo_ids` name the servo of a lost bus (the
    /// core names its cable).
    pub fn of(o: &core_f32::session::Outcome, servo_ids: &[u8]) -> Outcome {
        use core_f32::session::{Interrupt, Outcome as O};
        match o {
            O::Completed => Outcome::Completed,
            O::Interrupted(Interrupt::Release) => Outcome::Released,
            O::Interrupted(_) => Outcome::Interrupted,
            O::SafetyStop(r) => Outcome::SafetyStop(StopReason::from(r)),
            O::LinkLost => Outcome::LinkLost,
            O::PlanUnderrun { needed } => Outcome::Underrun { needed: (*needed).min(u32::MAX as usize) as u32 },
            O::BusLost { cable } => Outcome::BusLost { servo: servo_ids.get(*cable).copied().unwrap_or(0) },
        }
    }
}

impl From<&core_f32::error::ModelError> for Fault {
    /// A robot that does not validate.
    fn from(e: &core_f32::error::ModelError) -> Fault {
        use core_f32::error::ModelError as E;
        let (cable, field, problem, value) = match *e {
            E::NotFinite { cable, field } => (cable, field, Problem::NotFinite, f32::NAN),
            E::NotPositive { cable, field, value, .. } => (cable, field, Problem::NotPositive, value),
            E::BoundsOrder { cable, lower, lower_value, .. } => (Some(cable), lower, Problem::BoundsOrder, lower_value),
            E::Direction { cable, value } => (Some(cable), "winch.direction", Problem::Direction, value as f32),
            E::CollinearAnchors => (None, "anchor", Problem::CollinearAnchors, f32::NAN),
            E::TooFewCables { cables, .. } => (None, "cables", Problem::OutOfRange, cables as f32),
            E::StepRange { cable, needed, .. } => (Some(cable), "length_max", Problem::StepRange, needed),
            E::PulleyAxis { cable } => (Some(cable), "pulley.axis", Problem::PulleyAxis, f32::NAN),
        };
        Fault::Invalid { cable: cable.map(index), field: Name::truncated(field), problem, value }
    }
}

impl From<&core_f32::control::ConfigError> for Fault {
    /// A configuration that does not validate.
    fn from(e: &core_f32::control::ConfigError) -> Fault {
        use core_f32::control::ConfigError as E;
        use core_f32::error::CoreError as C;
        let margin = |cable: Option<u8>, value| Fault::Invalid {
            cable,
            field: Name::truncated("tension_margin"),
            problem: Problem::TensionMargin,
            value,
        };
        match *e {
            E::Field { name, value } => {
                Fault::Invalid { cable: None, field: Name::truncated(name), problem: Problem::OutOfRange, value }
            }
            E::Limits(C::TensionMargin { cable, margin: m, .. }) => margin(Some(index(cable)), m),
            E::Limits(_) => margin(None, f32::NAN),
        }
    }
}
