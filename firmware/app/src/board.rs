//! What the application needs from a board: the host link, the servo bus, a periodic tick and clocks.

/// A board the firmware runs on. Implementations buffer received bytes in interrupts (at 1 Mbit/s a
/// byte arrives every 10 µs), so that nothing is lost while the application computes.
pub trait Board {
    /// The board's name, reported to the host in the hello (e.g. `arduino-mega`).
    const NAME: &'static str = "unnamed";
    /// How long a servo's reply may take beyond its bytes' time on a 1 Mbit/s wire, µs: the servo's
    /// return delay (at most 0.5 ms as set up) plus what the board's links add (an emulator's
    /// serial ports add milliseconds).
    const REPLY_MARGIN_US: u32 = 3_000;
    /// Waits for an interrupt (a received byte, a tick) where that is cheap and wakes at once;
    /// returns at once otherwise. In QEMU, a core that never sleeps starves the emulator's serial
    /// ports, which deliver bytes only when its main loop runs. Called only between cycles, where a
    /// byte or the tick always comes; never while waiting for a deadline with no timer armed.
    fn idle(&mut self) {}
    /// Next byte received from the host link, if any (never blocks).
    fn host_read(&mut self) -> Option<u8>;
    /// Sends bytes to the host; may block until they are in the UART.
    fn host_write(&mut self, bytes: &[u8]);
    /// Sends one frame on the servo bus: drives the RS485 direction pin, writes every byte, waits
    /// until the last stop bit has left and releases the bus. Bytes received before are dropped.
    fn bus_send(&mut self, bytes: &[u8]);
    /// Next byte received on the servo bus, if any (never blocks).
    fn bus_read(&mut self) -> Option<u8>;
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
    /// Bytes of stack never written since boot (stack painting), where the board can tell.
    fn stack_free(&self) -> Option<u32> {
        None
    }
}
