//! Wire-time emulation, and in-process links that connect a client [`crate::Bus`] straight to a
//! [`VirtualBus`] without a pseudo-terminal: [`VirtualLink`] on the wall clock (paced at the baud rate
//! if asked), [`SimLink`] on simulated time. This is the thin layer that reads the clock.

use std::collections::VecDeque;
use std::io;
use std::time::{Duration, Instant};

use crate::port::Port;
use crate::timing::transfer_time;
use crate::virtual_bus::VirtualBus;

/// Sleeps until `t`: coarse `sleep` while far away, then spins, because `thread::sleep` overshoots by
/// tens of µs, which at 10 µs per byte would be visible in the 1 Mbit/s budget (ref §7).
pub fn wait_until(t: Instant) {
    const SPIN: Duration = Duration::from_micros(300);
    loop {
        let now = Instant::now();
        if now >= t {
            return;
        }
        let left = t - now;
        if left > SPIN + Duration::from_micros(100) {
            std::thread::sleep(left - SPIN);
        } else {
            std::hint::spin_loop();
        }
    }
}

/// A half-duplex wire at a baud rate: bytes take 10 bit times each and one frame at a time (ref §1).
#[derive(Clone, Copy, Debug)]
pub struct Wire {
    baud: Option<u32>,
    free_at: Option<Instant>,
}

impl Wire {
    /// A wire at `baud` bit/s, or an instant one with `None`.
    pub fn new(baud: Option<u32>) -> Self {
        Wire { baud, free_at: None }
    }

    fn bytes(&self, n: usize) -> Duration {
        self.baud.map_or(Duration::ZERO, |b| transfer_time(n, b))
    }

    /// `n` bytes seen at `now` (e.g. read from a pty): when their last byte has crossed the wire.
    pub fn receive(&mut self, now: Instant, n: usize) -> Instant {
        let start = self.free_at.map_or(now, |f| f.max(now));
        let end = start + self.bytes(n);
        self.free_at = Some(end);
        end
    }

    /// A reply of `n` bytes once the wire is free, after the return delay (only when emulating) and an
    /// injected lateness (always): when its last byte arrives.
    pub fn transmit(&mut self, now: Instant, return_delay: Duration, late: Duration, n: usize) -> Instant {
        let delay = if self.baud.is_some() { return_delay } else { Duration::ZERO };
        let start = self.free_at.map_or(now, |f| f.max(now)) + delay + late;
        let end = start + self.bytes(n);
        self.free_at = Some(end);
        end
    }
}

/// A [`Port`] that hands the client's bytes to a [`VirtualBus`] in the same thread and releases the
/// replies no earlier than the wire would (at the bus's baud rate, or instantly without emulation).
pub struct VirtualLink {
    bus: VirtualBus,
    wire: Wire,
    epoch: Instant,
    /// Reply bytes with the instant each one has fully arrived.
    rx: VecDeque<(Instant, u8)>,
}

impl VirtualLink {
    /// A link to `bus`; with `emulate_wire` bytes are paced at `bus.baud()` plus each return delay.
    pub fn new(bus: VirtualBus, emulate_wire: bool) -> Self {
        let baud = emulate_wire.then(|| bus.baud());
        VirtualLink { bus, wire: Wire::new(baud), epoch: Instant::now(), rx: VecDeque::new() }
    }

    /// The virtual bus.
    pub fn bus(&self) -> &VirtualBus {
        &self.bus
    }

    /// The virtual bus, mutably (fault injection, inspection).
    pub fn bus_mut(&mut self) -> &mut VirtualBus {
        &mut self.bus
    }
}

impl Port for VirtualLink {
    fn write_all(&mut self, bytes: &[u8]) -> io::Result<()> {
        let now = Instant::now();
        let end = self.wire.receive(now, bytes.len());
        // The servos act when the instruction's last byte has arrived.
        self.bus.receive((end - self.epoch).as_secs_f64(), bytes);
        while let Some(t) = self.bus.poll_transmit() {
            let last = self.wire.transmit(end, t.return_delay, t.late, t.bytes.len());
            let per = self.wire.bytes(1);
            let n = t.bytes.len() as u32;
            for (i, b) in t.bytes.into_iter().enumerate() {
                // Byte i is complete (n − 1 − i) byte times before the last one.
                self.rx.push_back((last - per * (n - 1 - i as u32), b));
            }
        }
        Ok(())
    }

    fn read_timeout(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        let deadline = Instant::now() + timeout;
        loop {
            let now = Instant::now();
            let mut n = 0;
            while n < buf.len() {
                match self.rx.front() {
                    Some(&(t, b)) if t <= now => {
                        buf[n] = b;
                        n += 1;
                        self.rx.pop_front();
                    }
                    _ => break,
                }
            }
            if n > 0 {
                return Ok(n);
            }
            match self.rx.front() {
                Some(&(t, _)) if t <= deadline => wait_until(t),
                // Nothing will arrive before the deadline: a silent servo costs the whole timeout.
                _ => {
                    wait_until(deadline);
                    return Ok(0);
                }
            }
        }
    }

    fn discard_input(&mut self) -> io::Result<()> {
        // Only bytes that have already arrived can be discarded; bytes still on the wire come later.
        let now = Instant::now();
        while self.rx.front().is_some_and(|&(t, _)| t <= now) {
            self.rx.pop_front();
        }
        Ok(())
    }
}

/// Simulated time in seconds, shared by the loop that moves it and the [`SimLink`] that stamps the
/// bytes it carries with it.
#[derive(Clone, Debug, Default)]
pub struct SimTime(std::sync::Arc<std::sync::atomic::AtomicU64>);

impl SimTime {
    /// Now, s.
    pub fn get(&self) -> f64 {
        f64::from_bits(self.0.load(std::sync::atomic::Ordering::SeqCst))
    }

    /// Moves the clock to `t`, s.
    pub fn set(&self, t: f64) {
        self.0.store(t.to_bits(), std::sync::atomic::Ordering::SeqCst);
    }
}

/// The virtual bus on simulated time: bytes arrive at once, and the servos act at the simulated
/// instant of [`SimTime`]. No wire time: a run on it goes as fast as the CPU allows.
pub struct SimLink {
    bus: VirtualBus,
    time: SimTime,
    rx: VecDeque<u8>,
}

impl SimLink {
    /// The link to `bus` on the clock `time`.
    pub fn new(bus: VirtualBus, time: SimTime) -> Self {
        SimLink { bus, time, rx: VecDeque::new() }
    }
}

impl Port for SimLink {
    fn write_all(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.bus.receive(self.time.get(), bytes);
        while let Some(t) = self.bus.poll_transmit() {
            self.rx.extend(t.bytes);
        }
        Ok(())
    }
    fn read_timeout(&mut self, buf: &mut [u8], _timeout: Duration) -> io::Result<usize> {
        let n = buf.len().min(self.rx.len());
        for (b, x) in buf.iter_mut().zip(self.rx.drain(..n)) {
            *b = x;
        }
        Ok(n)
    }
    fn discard_input(&mut self) -> io::Result<()> {
        self.rx.clear();
        Ok(())
    }
}
