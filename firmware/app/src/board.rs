//! What the application needs from a board: two byte streams (host link, servo bus) whose receivers
//! report what they lost, a periodic tick and its clocks, and optional diagnostics.

/// Bytes a receiver lost or got damaged since its last report: the UART overran or saw a framing
/// error, or the interrupt-fed ring was full. The bytes around the gap still arrive, and the frames'
/// checksums (the host link's CRC, a servo reply's checksum) refuse what the loss damaged; this says
/// why, so that a noisy line or a main loop too slow to drain its rings shows as what it is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Lost {
    /// Bytes lost or damaged since the last report (at least 1).
    pub bytes: u32,
}

/// Turns a receiver's running count of lost bytes, which wraps, into one [`Lost`] per new loss.
#[derive(Debug, Clone, Copy, Default)]
pub struct LossCount {
    seen: u32,
}

impl LossCount {
    /// Counting from zero.
    pub const fn new() -> Self {
        LossCount { seen: 0 }
    }

    /// `Err` with what `count` (the receiver's running count, wrapping at `2^bits`) gained since the
    /// last call, `Ok` if nothing.
    #[inline]
    pub fn check(&mut self, count: u32, bits: u32) -> Result<(), Lost> {
        let mask = if bits >= 32 { u32::MAX } else { (1u32 << bits) - 1 };
        let new = count.wrapping_sub(self.seen) & mask;
        self.seen = count;
        if new == 0 { Ok(()) } else { Err(Lost { bytes: new }) }
    }
}

/// A board the firmware runs on. Implementations buffer received bytes in interrupts (at 1 Mbit/s a
/// byte arrives every 10 µs), so that nothing is lost while the application computes.
///
/// The receivers are fallible ([`Lost`]); the transmitters are not: a UART's transmitter drains at its
/// baud rate with no flow control on these links, so a write can only wait, never fail.
pub trait Board {
    /// The board's name, reported to the host in the hello (e.g. `arduino-mega`).
    const NAME: &'static str = "unnamed";
    /// How long a servo's reply may take beyond its bytes' time on a 1 Mbit/s wire, µs: the servo's
    /// return delay (at most 0.5 ms as set up) plus what the board's links add (an emulator's
    /// serial ports add milliseconds).
    const REPLY_MARGIN_US: u32 = 3_000;

    // The host link.

    /// Next byte received from the host, if any (never blocks); [`Lost`] first if the receiver lost
    /// bytes since the last call.
    fn host_read(&mut self) -> Result<Option<u8>, Lost>;
    /// Sends bytes to the host; may block until they are in the UART.
    fn host_write(&mut self, bytes: &[u8]);

    // The servo bus.

    /// Sends one frame on the servo bus: drives the RS485 direction pin, writes every byte, waits
    /// until the last stop bit has left and releases the bus. Bytes received before are dropped.
    fn bus_send(&mut self, bytes: &[u8]);
    /// Next byte received on the servo bus, if any (never blocks); [`Lost`] first if the receiver
    /// lost bytes since the last call.
    fn bus_read(&mut self) -> Result<Option<u8>, Lost>;

    // The tick and its clocks.

    /// Waits for an interrupt (a received byte, a tick) where that is cheap and wakes at once;
    /// returns at once otherwise. In QEMU, a core that never sleeps starves the emulator's serial
    /// ports, which deliver bytes only when its main loop runs. Called only between cycles, where a
    /// byte or the tick always comes; never while waiting for a deadline with no timer armed.
    fn idle(&mut self) {}
    /// Microseconds since boot (wraps).
    fn micros(&self) -> u32;
    /// Sets the period of the tick, µs.
    fn set_period_us(&mut self, period_us: u32);
    /// Whether a tick came since the last call (never blocks, so that host bytes are taken while the
    /// application waits): `Some(missed)` with the ticks missed before it, `None` if none came yet.
    fn poll_tick(&mut self) -> Option<u32>;
    /// A free-running CPU cycle counter (wraps), to measure the cycle's compute time.
    fn cycles(&self) -> u32;
    /// CPU clock, Hz.
    fn cpu_hz(&self) -> u32;

    // Optional diagnostics.

    /// Bytes of stack never written since boot (stack painting), where the board can tell.
    fn stack_free(&self) -> Option<u32> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_loss_is_reported_once_and_across_the_counters_wrap() {
        let mut c = LossCount::new();
        assert_eq!(c.check(0, 8), Ok(()));
        assert_eq!(c.check(3, 8), Err(Lost { bytes: 3 }));
        assert_eq!(c.check(3, 8), Ok(()), "reported once");
        // A u8 counter wrapping from 250 to 4 lost 10 bytes, not 2^32 - 246.
        let _ = c.check(250, 8);
        assert_eq!(c.check(4, 8), Err(Lost { bytes: 10 }));
        let mut c = LossCount::new();
        let _ = c.check(u32::MAX - 1, 32);
        assert_eq!(c.check(1, 32), Err(Lost { bytes: 3 }));
    }
}
