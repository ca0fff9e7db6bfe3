//! Timing statistics per transaction kind, kept by the client bus (measured with the host clock).

use std::time::Duration;

use crate::instruction::InstructionCode;

/// Counters and durations of one transaction kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TransactionStats {
    /// Transactions started.
    pub count: u64,
    /// Transactions that ended in an error.
    pub failures: u64,
    /// Extra attempts (retries) made.
    pub retries: u64,
    /// Sum of durations (request written to reply decoded, including retries).
    pub total: Duration,
    /// Shortest duration.
    pub min: Option<Duration>,
    /// Longest duration.
    pub max: Duration,
    /// Last duration.
    pub last: Duration,
}

impl TransactionStats {
    /// Mean duration.
    pub fn mean(&self) -> Option<Duration> {
        (self.count > 0).then(|| self.total / self.count.min(u64::from(u32::MAX)) as u32)
    }

    fn record(&mut self, d: Duration, ok: bool, retries: u8) {
        self.count += 1;
        self.failures += u64::from(!ok);
        self.retries += u64::from(retries);
        self.total += d;
        self.min = Some(self.min.map_or(d, |m| m.min(d)));
        self.max = self.max.max(d);
        self.last = d;
    }
}

/// Statistics of every transaction kind; `cycle` is the combined sync write + sync read.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct BusStats {
    /// PING.
    pub ping: TransactionStats,
    /// READ.
    pub read: TransactionStats,
    /// WRITE and REG_WRITE.
    pub write: TransactionStats,
    /// SYNC_WRITE (no reply: time to write the frame).
    pub sync_write: TransactionStats,
    /// SYNC_READ including any READ fallback.
    pub sync_read: TransactionStats,
    /// One control cycle: SYNC_WRITE + SYNC_READ in one write.
    pub cycle: TransactionStats,
    /// Everything else (ACTION, RESET, factory reset, ...).
    pub other: TransactionStats,
    /// Servos read with READ because they did not answer SYNC_READ.
    pub fallback_reads: u64,
}

impl BusStats {
    /// Records one transaction.
    pub fn record(&mut self, kind: InstructionCode, cycle: bool, d: Duration, ok: bool, retries: u8) {
        let s = if cycle {
            &mut self.cycle
        } else {
            match kind {
                InstructionCode::Ping => &mut self.ping,
                InstructionCode::Read => &mut self.read,
                InstructionCode::Write | InstructionCode::RegWrite => &mut self.write,
                InstructionCode::SyncWrite => &mut self.sync_write,
                InstructionCode::SyncRead => &mut self.sync_read,
                _ => &mut self.other,
            }
        };
        s.record(d, ok, retries);
    }
}
