//! Fault injection for the virtual bus: dropped, corrupted, late or alarmed replies, per servo.

use std::time::Duration;

use crate::id::ServoId;
use crate::status::StatusFlags;

/// One way a reply can go wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    /// The servo executes the instruction but does not reply.
    DropReply,
    /// The reply's checksum byte is inverted.
    BadChecksum,
    /// The reply leaves this much later than the return delay says.
    LateReply(Duration),
    /// These alarm bits are set in the reply's status byte (and register 65).
    ErrorBits(StatusFlags),
}

/// A fault armed on a servo for a number of replies (`None` = until cleared).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Armed {
    servo: ServoId,
    fault: Fault,
    remaining: Option<u32>,
}

/// The faults armed on a virtual bus.
#[derive(Clone, Debug, Default)]
pub struct FaultPlan {
    armed: Vec<Armed>,
}

/// The faults that apply to one reply.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReplyFaults {
    /// Do not send.
    pub drop: bool,
    /// Corrupt the checksum.
    pub bad_checksum: bool,
    /// Extra delay.
    pub late: Duration,
    /// Extra alarm bits.
    pub error_bits: StatusFlags,
}

impl FaultPlan {
    /// Arms `fault` on `servo` for `times` replies (`None` = until [`FaultPlan::clear`]).
    pub fn inject(&mut self, servo: ServoId, fault: Fault, times: Option<u32>) {
        self.armed.push(Armed { servo, fault, remaining: times });
    }

    /// Disarms every fault of `servo` (or all faults with `None`).
    pub fn clear(&mut self, servo: Option<ServoId>) {
        self.armed.retain(|a| servo.is_some_and(|s| s != a.servo));
    }

    /// The faults for the next reply of `servo`, consuming one use of each counted fault.
    pub fn take(&mut self, servo: ServoId) -> ReplyFaults {
        let mut f = ReplyFaults::default();
        for a in self.armed.iter_mut().filter(|a| a.servo == servo && a.remaining != Some(0)) {
            match a.fault {
                Fault::DropReply => f.drop = true,
                Fault::BadChecksum => f.bad_checksum = true,
                Fault::LateReply(d) => f.late += d,
                Fault::ErrorBits(b) => f.error_bits = f.error_bits | b,
            }
            if let Some(n) = a.remaining.as_mut() {
                *n -= 1;
            }
        }
        self.armed.retain(|a| a.remaining != Some(0));
        f
    }

    /// Alarm bits armed on `servo` without consuming them (for register 65).
    pub fn error_bits(&self, servo: ServoId) -> StatusFlags {
        self.armed
            .iter()
            .filter(|a| a.servo == servo)
            .fold(StatusFlags::NONE, |acc, a| if let Fault::ErrorBits(b) = a.fault { acc | b } else { acc })
    }
}
