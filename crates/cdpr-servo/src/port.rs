//! The byte stream under the client bus: a tiny trait with a per-call read timeout, implemented for
//! serialport ports (pseudo-terminals, USB-RS485 adapters) and for any `Read + Write` stream; opening a
//! serial device, optionally with RS485 direction control by RTS for adapters without automatic
//! switching: RTS to transmit, write, drain (tcdrain), hold for a turnaround, RTS back to receive.
//!
//! Timing (ref §1, §2, §7): at 1 Mbit/s one 8N1 byte is 10 µs on the wire. A servo starts its reply
//! after its return delay (register 7, 2 µs units): STS servos ship with 250 (500 µs), `cdpr-cli setup`
//! writes 0, and then the reply may start a few µs after our last stop bit (the minimum is not
//! documented, ref §12). Our transmitter must be off by then, or it collides with the reply's first
//! byte. In Linux user space the RTS ioctl after `tcdrain` returns takes tens of µs (a system call, a
//! wake-up, on a USB adapter a control transfer on top), so **with return delay 0 an RTS-switched
//! adapter may lose the first reply byte**, and the decoder then misses the whole reply (a timeout and
//! a retry). With RTS direction control set the return delay to 100 µs or more: register 7 ≥ 50
//! (values 1–49 count as 50 anyway, ref §2), e.g. `cdpr-cli setup --return-delay-us 100`, and
//! `BusConfig::return_delay` to match. Where the kernel's own RS485 mode or an adapter with automatic
//! direction control is available, prefer it: it switches within a bit time.

use std::io::{self, Read, Write};
use std::time::{Duration, Instant};

use crate::timing::transfer_time;

/// What the [`crate::Bus`] needs from a byte stream.
pub trait Port {
    /// Writes every byte (one call per transaction, so SYNC_WRITE + SYNC_READ leave back to back, ref §7).
    fn write_all(&mut self, bytes: &[u8]) -> io::Result<()>;
    /// Reads what is available, waiting at most `timeout`; `Ok(0)` means nothing arrived in time.
    fn read_timeout(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize>;
    /// Discards bytes already received, so stale replies are not parsed as the next one (ref §6 pitfall 4).
    fn discard_input(&mut self) -> io::Result<()>;
}

/// True for errors that mean the other end is gone: EOF, hang-up, or EIO on a pty whose master closed
/// (serialport reports the latter as `ErrorKind::Other` with the text "I/O error", ref §9).
pub fn is_closed_error(e: &io::Error) -> bool {
    use io::ErrorKind::*;
    matches!(e.kind(), BrokenPipe | UnexpectedEof | ConnectionReset | ConnectionAborted | NotConnected)
        || e.raw_os_error() == Some(5) // EIO
        || (e.kind() == Other && e.to_string().contains("I/O error"))
}

fn map_read(r: io::Result<usize>) -> io::Result<usize> {
    match r {
        Ok(0) => Err(io::Error::new(io::ErrorKind::UnexpectedEof, "end of stream")),
        Ok(n) => Ok(n),
        Err(e) if matches!(e.kind(), io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock) => Ok(0),
        Err(e) if e.kind() == io::ErrorKind::Interrupted => Ok(0),
        Err(e) => Err(e),
    }
}

fn serial_read<S: serialport::SerialPort + ?Sized>(
    port: &mut S,
    buf: &mut [u8],
    timeout: Duration,
) -> io::Result<usize> {
    port.set_timeout(timeout).map_err(io::Error::from)?;
    map_read(port.read(buf))
}

impl Port for serialport::TTYPort {
    fn write_all(&mut self, bytes: &[u8]) -> io::Result<()> {
        Write::write_all(self, bytes)
    }
    fn read_timeout(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        serial_read(self, buf, timeout)
    }
    fn discard_input(&mut self) -> io::Result<()> {
        serialport::SerialPort::clear(self, serialport::ClearBuffer::Input).map_err(io::Error::from)
    }
}

impl Port for Box<dyn serialport::SerialPort> {
    fn write_all(&mut self, bytes: &[u8]) -> io::Result<()> {
        Write::write_all(self, bytes)
    }
    fn read_timeout(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        serial_read(self.as_mut(), buf, timeout)
    }
    fn discard_input(&mut self) -> io::Result<()> {
        self.clear(serialport::ClearBuffer::Input).map_err(io::Error::from)
    }
}

/// Any `Read + Write` stream as a [`Port`]. The stream's own read timeout applies (the `timeout`
/// argument is not enforced); `TimedOut`/`WouldBlock` count as "nothing yet"; discarding input is a no-op.
#[derive(Debug)]
pub struct StreamPort<S>(pub S);

impl<S: Read + Write> Port for StreamPort<S> {
    fn write_all(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.0.write_all(bytes)?;
        self.0.flush()
    }
    fn read_timeout(&mut self, buf: &mut [u8], _timeout: Duration) -> io::Result<usize> {
        map_read(self.0.read(buf))
    }
    fn discard_input(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// The line operations RTS direction control needs besides the [`Port`] itself; implemented for
/// `serialport::TTYPort`, and by test doubles that record the order of calls.
pub trait DirectionLine {
    /// Sets the RTS line to `level` (`true` = asserted, TIOCM_RTS set).
    fn set_rts(&mut self, level: bool) -> io::Result<()>;
    /// Returns once every written byte has left the UART (`tcdrain`).
    fn drain(&mut self) -> io::Result<()>;
    /// Waits `d` (the turnaround). Spins for short waits because `thread::sleep` overshoots by tens of
    /// µs, several byte times at 1 Mbit/s.
    fn wait(&mut self, d: Duration) {
        let until = Instant::now() + d;
        if d > Duration::from_millis(1) {
            std::thread::sleep(d - Duration::from_micros(200));
        }
        while Instant::now() < until {
            std::hint::spin_loop();
        }
    }
}

impl DirectionLine for serialport::TTYPort {
    fn set_rts(&mut self, level: bool) -> io::Result<()> {
        serialport::SerialPort::write_request_to_send(self, level).map_err(io::Error::from)
    }
    fn drain(&mut self) -> io::Result<()> {
        // serialport's `flush` on a TTYPort is `tcdrain` (retried on EINTR).
        Write::flush(self)
    }
}

/// RS485 direction control by RTS: the level that enables the transmitter, and how long to hold it
/// after `tcdrain` returns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RtsDirection {
    /// `true`: RTS asserted (TIOCM_RTS set) enables the transmitter; `false`: RTS cleared does. The
    /// UART pin is usually inverted (RTS# low when asserted), so which one an adapter needs depends on
    /// its wiring: if no servo answers, try the other.
    pub active_high: bool,
    /// Time the transmitter stays on after `tcdrain` returns, for UARTs whose drain ends when the FIFO
    /// is empty while the last byte is still shifting out. One byte time (10 µs at 1 Mbit/s) covers
    /// that; it adds to the time the servo's return delay must cover (see the module docs).
    pub turnaround: Duration,
}

impl RtsDirection {
    /// RTS direction control with a turnaround of one byte time at `baud` bit/s (10 µs at 1 Mbit/s).
    pub const fn one_byte(active_high: bool, baud: u32) -> RtsDirection {
        RtsDirection { active_high, turnaround: transfer_time(1, baud) }
    }
}

/// A [`Port`] that, with RTS direction control, drives RTS around every write: transmit level, write,
/// drain, turnaround, receive level. Without it writes pass straight through.
#[derive(Debug)]
pub struct RtsPort<P> {
    inner: P,
    direction: Option<RtsDirection>,
}

impl<P: DirectionLine> RtsPort<P> {
    /// Wraps `inner`; with `direction` RTS is set to its receive level at once, so that the bus is free
    /// for replies until the first write. Fails if the line cannot be set (e.g. ENOTTY on a pty, ref §9).
    pub fn new(mut inner: P, direction: Option<RtsDirection>) -> io::Result<Self> {
        if let Some(d) = direction {
            inner.set_rts(!d.active_high)?;
        }
        Ok(RtsPort { inner, direction })
    }

    /// The direction control in use.
    pub fn direction(&self) -> Option<RtsDirection> {
        self.direction
    }

    /// The wrapped port.
    pub fn get_mut(&mut self) -> &mut P {
        &mut self.inner
    }

    /// Gives the wrapped port back.
    pub fn into_inner(self) -> P {
        self.inner
    }
}

impl<P: Port + DirectionLine> Port for RtsPort<P> {
    fn write_all(&mut self, bytes: &[u8]) -> io::Result<()> {
        let Some(d) = self.direction else { return self.inner.write_all(bytes) };
        self.inner.set_rts(d.active_high)?;
        let sent = self.inner.write_all(bytes).and_then(|()| self.inner.drain());
        if sent.is_ok() && !d.turnaround.is_zero() {
            self.inner.wait(d.turnaround);
        }
        // Release even after a failed write: a transmitter left on would drown every reply on the bus.
        let released = self.inner.set_rts(!d.active_high);
        sent.and(released)
    }
    fn read_timeout(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        self.inner.read_timeout(buf, timeout)
    }
    fn discard_input(&mut self) -> io::Result<()> {
        self.inner.discard_input()
    }
}

/// Opens a serial device (USB-RS485 adapter or a pty path) as 8N1 at `baud`, exclusively (ref §9), for
/// adapters that switch direction by themselves. Same as [`open_serial_with`] with default options,
/// but returns the bare `TTYPort`.
pub fn open_serial(path: &str, baud: u32) -> io::Result<serialport::TTYPort> {
    serialport::new(path, baud)
        .data_bits(serialport::DataBits::Eight)
        .parity(serialport::Parity::None)
        .stop_bits(serialport::StopBits::One)
        .flow_control(serialport::FlowControl::None)
        .timeout(Duration::from_millis(10))
        .open_native()
        .map_err(io::Error::from)
}

/// How to open a serial port: see [`open_serial_with`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SerialOptions {
    /// Drive the RS485 transmitter by RTS ([`RtsDirection`]); `None` for adapters that switch by
    /// themselves (most USB-RS485 adapters with automatic direction control).
    pub rts_direction: Option<RtsDirection>,
}

/// Opens a serial device as [`open_serial`] does, then applies `options`. With RTS direction control
/// RTS is set to its receive level at once, so that the servos' replies are not blocked by our own
/// driver; a device without an RTS line (a pseudo-terminal answers ENOTTY, ref §9) fails here with an
/// error naming the port and RTS rather than at the first write.
pub fn open_serial_with(path: &str, baud: u32, options: &SerialOptions) -> io::Result<RtsPort<serialport::TTYPort>> {
    let port = open_serial(path, baud)?;
    RtsPort::new(port, options.rts_direction).map_err(|e| {
        io::Error::new(
            e.kind(),
            format!(
                "serial port {path}: cannot set RTS for RS485 direction control ({e}); the device has no \
                 RTS line (a pseudo-terminal?) or the driver refuses it: open it without RTS direction control"
            ),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What the fake port saw, in order.
    #[derive(Clone, Debug, PartialEq, Eq)]
    enum Call {
        Rts(bool),
        Write(Vec<u8>),
        Drain,
        Wait(Duration),
    }

    #[derive(Debug, Default)]
    struct Fake {
        calls: Vec<Call>,
        fail_write: bool,
        no_rts: bool,
    }

    impl Port for Fake {
        fn write_all(&mut self, bytes: &[u8]) -> io::Result<()> {
            self.calls.push(Call::Write(bytes.to_vec()));
            if self.fail_write { Err(io::Error::new(io::ErrorKind::BrokenPipe, "unplugged")) } else { Ok(()) }
        }
        fn read_timeout(&mut self, _buf: &mut [u8], _timeout: Duration) -> io::Result<usize> {
            Ok(0)
        }
        fn discard_input(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    impl DirectionLine for Fake {
        fn set_rts(&mut self, level: bool) -> io::Result<()> {
            if self.no_rts {
                return Err(io::Error::from_raw_os_error(25)); // ENOTTY, what a pty answers (ref §9)
            }
            self.calls.push(Call::Rts(level));
            Ok(())
        }
        fn drain(&mut self) -> io::Result<()> {
            self.calls.push(Call::Drain);
            Ok(())
        }
        fn wait(&mut self, d: Duration) {
            self.calls.push(Call::Wait(d));
        }
    }

    const PING: [u8; 6] = [0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB];

    #[test]
    fn write_is_rts_on_write_drain_turnaround_rts_off_in_that_order() {
        let d = RtsDirection::one_byte(true, 1_000_000);
        assert_eq!(d.turnaround, Duration::from_micros(10), "one 8N1 byte at 1 Mbit/s is 10 µs (ref §1)");
        let mut p = RtsPort::new(Fake::default(), Some(d)).expect("fake has RTS");
        p.write_all(&PING).expect("fake write");
        let want =
            [Call::Rts(false), Call::Rts(true), Call::Write(PING.to_vec()), Call::Drain, Call::Wait(d.turnaround)];
        assert_eq!(p.get_mut().calls[..5], want, "released at open, then on, write, drain, hold");
        assert_eq!(p.get_mut().calls[5..], [Call::Rts(false)]);
    }

    #[test]
    fn active_low_inverts_the_levels_and_zero_turnaround_does_not_wait() {
        let d = RtsDirection { active_high: false, turnaround: Duration::ZERO };
        let mut p = RtsPort::new(Fake::default(), Some(d)).expect("fake has RTS");
        p.write_all(&PING).expect("fake write");
        let want = [Call::Rts(true), Call::Rts(false), Call::Write(PING.to_vec()), Call::Drain, Call::Rts(true)];
        assert_eq!(p.into_inner().calls, want);
    }

    #[test]
    fn a_failed_write_still_releases_rts_and_reports_the_write_error() {
        let d = RtsDirection::one_byte(true, 1_000_000);
        let mut p = RtsPort::new(Fake { fail_write: true, ..Fake::default() }, Some(d)).expect("fake has RTS");
        let e = p.write_all(&PING).expect_err("write fails");
        assert_eq!(e.kind(), io::ErrorKind::BrokenPipe);
        assert_eq!(p.get_mut().calls.last(), Some(&Call::Rts(false)), "transmitter off after the failure");
        assert!(!p.get_mut().calls.contains(&Call::Drain));
    }

    #[test]
    fn without_direction_control_writes_pass_through_and_rts_is_untouched() {
        let mut p = RtsPort::new(Fake { no_rts: true, ..Fake::default() }, None).expect("RTS not needed");
        p.write_all(&PING).expect("fake write");
        assert_eq!(p.into_inner().calls, [Call::Write(PING.to_vec())]);
    }

    #[test]
    fn a_port_without_rts_fails_at_open_not_at_the_first_write() {
        let r = RtsPort::new(Fake { no_rts: true, ..Fake::default() }, Some(RtsDirection::one_byte(true, 1_000_000)));
        assert_eq!(r.expect_err("no RTS line").raw_os_error(), Some(25));
    }
}
