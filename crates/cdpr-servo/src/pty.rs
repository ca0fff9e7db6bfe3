//! A pseudo-terminal server: the virtual bus behind a pty, so any program can open it like a
//! USB-RS485 adapter (ref §9). One thread reads the master, feeds the bus, and writes the replies.

use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serialport::{SerialPort, TTYPort};

use crate::link::{Wire, wait_until};
use crate::virtual_bus::{InstructionStats, VirtualBus};

/// Options of [`PtyServer::start`].
#[derive(Clone, Debug, Default)]
pub struct PtyOptions {
    /// Also create a symlink at this path pointing to the pty (replacing an existing symlink; the CLI's
    /// `--link PATH`). Removed again by [`PtyServer::stop`].
    pub link: Option<PathBuf>,
    /// Pace replies as the wire would: 10 bit times per byte plus each servo's return delay (addr 7).
    pub emulate_wire: bool,
    /// Baud rate for the emulation; `None` = the bus's own (register 6 of the first servo).
    pub baud: Option<u32>,
}

/// A running pty server. Dropping it stops it too.
pub struct PtyServer {
    path: PathBuf,
    link: Option<PathBuf>,
    bus: Arc<Mutex<VirtualBus>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<io::Result<()>>>,
}

fn lock(bus: &Mutex<VirtualBus>) -> MutexGuard<'_, VirtualBus> {
    // A panic inside the bus would poison the lock; the bus state is still usable for inspection.
    bus.lock().unwrap_or_else(|p| p.into_inner())
}

impl PtyServer {
    /// Opens a pty pair, keeps the master (and a handle on the slave, so a client closing its end does
    /// not hang up the master with EIO, ref §9) and serves `bus` on it.
    pub fn start(bus: VirtualBus, options: PtyOptions) -> io::Result<PtyServer> {
        let (mut master, slave) = TTYPort::pair().map_err(io::Error::from)?;
        let path = PathBuf::from(slave.name().ok_or_else(|| io::Error::other("pty without a name"))?);
        // Short read timeout so the thread notices `stop` quickly.
        master.set_timeout(Duration::from_millis(10)).map_err(io::Error::from)?;
        if let Some(link) = &options.link {
            if std::fs::symlink_metadata(link).is_ok_and(|m| m.file_type().is_symlink()) {
                std::fs::remove_file(link)?;
            }
            std::os::unix::fs::symlink(&path, link)?;
        }
        let baud = options.baud.unwrap_or_else(|| bus.baud());
        let wire = Wire::new(options.emulate_wire.then_some(baud));
        let bus = Arc::new(Mutex::new(bus));
        let stop = Arc::new(AtomicBool::new(false));
        let (b, s) = (bus.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("cdpr-servo-pty".into())
            .spawn(move || serve(master, slave, b, s, wire))?;
        Ok(PtyServer { path, link: options.link, bus, stop, thread: Some(thread) })
    }

    /// The pty device a client opens (e.g. `/dev/pts/7`).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The symlink, if one was asked for.
    pub fn link(&self) -> Option<&Path> {
        self.link.as_deref()
    }

    /// Instruction counts so far.
    pub fn stats(&self) -> InstructionStats {
        lock(&self.bus).stats()
    }

    /// Runs `f` on the bus between two instructions (fault injection, inspection).
    pub fn with_bus<R>(&self, f: impl FnOnce(&mut VirtualBus) -> R) -> R {
        f(&mut lock(&self.bus))
    }

    /// Stops the thread, closes the pty (clients then see EIO / hang-up) and removes the symlink.
    pub fn stop(mut self) -> io::Result<()> {
        self.shutdown()
    }

    fn shutdown(&mut self) -> io::Result<()> {
        self.stop.store(true, Ordering::SeqCst);
        let r = match self.thread.take() {
            Some(t) => t.join().unwrap_or_else(|_| Err(io::Error::other("pty server thread panicked"))),
            None => Ok(()),
        };
        if let Some(link) = self.link.take() {
            let _ = std::fs::remove_file(link);
        }
        r
    }
}

impl Drop for PtyServer {
    fn drop(&mut self) {
        let _ = self.shutdown();
    }
}

fn serve(
    mut master: TTYPort,
    slave: TTYPort,
    bus: Arc<Mutex<VirtualBus>>,
    stop: Arc<AtomicBool>,
    mut wire: Wire,
) -> io::Result<()> {
    let epoch = Instant::now();
    let mut buf = [0u8; 1024];
    let mut replies = Vec::new();
    let mut out = Vec::new();
    while !stop.load(Ordering::SeqCst) {
        let n = match master.read(&mut buf) {
            Ok(0) => continue,
            Ok(n) => n,
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted
                ) =>
            {
                // Keep the plant on the clock while the client is quiet: otherwise its first request
                // after an idle second waits for a second of physics (~0.3 s of stepping) before the
                // servos answer, where real servos answer in a millisecond.
                lock(&bus).advance(epoch.elapsed().as_secs_f64());
                continue;
            }
            Err(_) => {
                // No client right now (we hold the slave, so this should not happen); do not spin.
                std::thread::sleep(Duration::from_millis(5));
                continue;
            }
        };
        let now = Instant::now();
        let end = wire.receive(now, n);
        {
            let mut b = lock(&bus);
            b.receive((end - epoch).as_secs_f64(), &buf[..n]);
            while let Some(t) = b.poll_transmit() {
                replies.push(t);
            }
        }
        // All replies to one instruction leave in one write once the last would have crossed the
        // wire: the client sees no byte early, and wakes once per transaction instead of once per
        // reply (a USB adapter also hands bytes over in chunks, ref §7).
        let mut done = None;
        out.clear();
        for t in replies.drain(..) {
            done = Some(wire.transmit(end, t.return_delay, t.late, t.bytes.len()));
            out.extend_from_slice(&t.bytes);
        }
        if let Some(done) = done {
            wait_until(done);
            match master.write_all(&out) {
                Ok(()) => {}
                // A client that stopped reading fills the pty; drop the reply like a bus nobody listens to.
                Err(e) if e.kind() == io::ErrorKind::TimedOut => {}
                Err(e) => return Err(e),
            }
        }
    }
    drop(slave);
    Ok(())
}
