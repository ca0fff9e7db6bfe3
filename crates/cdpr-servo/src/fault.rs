//! Fault injection for the virtual bus, per servo: dropped, corrupted, late or alarmed replies, and goal
//! writes that never take effect.

use std::time::Duration;

use crate::id::ServoId;
use crate::status::StatusFlags;

/// One way a reply (or, for [`Fault::IgnoreGoalWrites`], a write) can go wrong.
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
    /// The servo silently ignores writes of its goal position: its block of a SYNC_WRITE, or a WRITE,
    /// touching address 42. That is what a lost SYNC_WRITE looks like: Goal Position (42) and the
    /// present goal the feedback block reports at 67 keep the old value. A WRITE is still answered as
    /// usual, so only comparing sent against reported goals shows it; REG_WRITE/ACTION are not affected.
    /// Counted per ignored write, not per reply.
    IgnoreGoalWrites,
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
        let replies = |a: &&mut Armed| a.servo == servo && a.remaining != Some(0) && a.fault != Fault::IgnoreGoalWrites;
        for a in self.armed.iter_mut().filter(replies) {
            match a.fault {
                Fault::DropReply => f.drop = true,
                Fault::BadChecksum => f.bad_checksum = true,
                Fault::LateReply(d) => f.late += d,
                Fault::ErrorBits(b) => f.error_bits = f.error_bits | b,
                Fault::IgnoreGoalWrites => {}
            }
            if let Some(n) = a.remaining.as_mut() {
                *n -= 1;
            }
        }
        self.armed.retain(|a| a.remaining != Some(0));
        f
    }

    /// Whether `servo` ignores this goal-position write ([`Fault::IgnoreGoalWrites`]), consuming one use.
    pub fn take_ignore_goal_write(&mut self, servo: ServoId) -> bool {
        let Some(a) = self
            .armed
            .iter_mut()
            .find(|a| a.servo == servo && a.fault == Fault::IgnoreGoalWrites && a.remaining != Some(0))
        else {
            return false;
        };
        if let Some(n) = a.remaining.as_mut() {
            *n -= 1;
        }
        self.armed.retain(|a| a.remaining != Some(0));
        true
    }

    /// Alarm bits armed on `servo` without consuming them (for register 65).
    pub fn error_bits(&self, servo: ServoId) -> StatusFlags {
        self.armed
            .iter()
            .filter(|a| a.servo == servo)
            .fold(StatusFlags::NONE, |acc, a| if let Fault::ErrorBits(b) = a.fault { acc | b } else { acc })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn id(n: u8) -> ServoId {
        ServoId::new(n).expect("valid id")
    }

    #[test]
    fn ignored_goal_writes_are_counted_per_write_and_do_not_touch_replies() {
        let mut plan = FaultPlan::default();
        plan.inject(id(1), Fault::IgnoreGoalWrites, Some(2));
        assert_eq!(plan.take(id(1)), ReplyFaults::default(), "replies are not affected and uses not consumed");
        assert!(!plan.take_ignore_goal_write(id(2)), "armed on servo 1 only");
        assert!(plan.take_ignore_goal_write(id(1)));
        assert!(plan.take_ignore_goal_write(id(1)));
        assert!(!plan.take_ignore_goal_write(id(1)), "two uses, then disarmed");
        plan.inject(id(1), Fault::IgnoreGoalWrites, None);
        assert!((0..100).all(|_| plan.take_ignore_goal_write(id(1))), "until cleared");
        plan.clear(Some(id(1)));
        assert!(!plan.take_ignore_goal_write(id(1)));
    }
}
