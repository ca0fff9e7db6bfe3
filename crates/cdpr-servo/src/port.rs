//! The byte stream under the client bus: a tiny trait with a per-call read timeout, implemented for
//! serialport ports (pseudo-terminals, USB-RS485 adapters) and for any `Read + Write` stream.

use std::io::{self, Read, Write};
use std::time::Duration;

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

/// Opens a serial device (USB-RS485 adapter or a pty path) as 8N1 at `baud`, exclusively (ref §9).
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
