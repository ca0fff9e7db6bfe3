//! The one place that turns `--port`/`--mock` into a servo bus and a clock. Everything downstream
//! (the control loop, `scan`, `setup`, `home`) sees a [`Rig`] and never asks which kind it is.
//!
//! * `--port PATH`: a serial device (USB-RS485 adapter, or the pty of `cdpr-cli mock-bus`), the wall
//!   clock, and deadline sleeps.
//! * `--mock`: the virtual servo bus and the simulated plant in this process. By default on a
//!   **simulated clock**: each control period advances simulated time by exactly one period and the
//!   loop does not sleep, so a run goes as fast as the CPU allows; the plant sees the same instants a
//!   real-time run would, but no wire time, so bus statistics are host CPU time only. With
//!   `--realtime` the in-process link paces bytes at the baud rate (`cdpr_servo::link::VirtualLink`)
//!   and the loop runs on the wall clock like a real port.

use std::collections::VecDeque;
use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use cdpr_core::SeedRobot;
use cdpr_core::nalgebra::SVector;
use cdpr_servo::port::Port;
use cdpr_servo::port::SerialOptions;
use cdpr_servo::{Bus, BusConfig, VirtualBus};
use cdpr_sim::PlantConfig;

use crate::exit;
use crate::mock::{self, Probe};

/// Any byte stream the bus can run on (serial device, pty, in-process link, simulated link).
pub struct AnyPort(Box<dyn Port + Send>);

impl Port for AnyPort {
    fn write_all(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.0.write_all(bytes)
    }
    fn read_timeout(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        self.0.read_timeout(buf, timeout)
    }
    fn discard_input(&mut self) -> io::Result<()> {
        self.0.discard_input()
    }
}

/// The client bus every command uses.
pub type ServoBus = Bus<AnyPort>;

/// Time source of the control loop, in seconds from its start.
pub trait Clock: Send {
    /// Now, s.
    fn now(&self) -> f64;
    /// Waits until `t` (s); a simulated clock jumps there.
    fn sleep_until(&mut self, t: f64);
    /// Name for the summary: `wall` or `simulated`.
    fn name(&self) -> &'static str;
}

/// The wall clock (monotonic).
pub struct WallClock(Instant);

impl WallClock {
    /// Starts now.
    pub fn new() -> Self {
        WallClock(Instant::now())
    }
}

impl Clock for WallClock {
    fn now(&self) -> f64 {
        self.0.elapsed().as_secs_f64()
    }
    fn sleep_until(&mut self, t: f64) {
        if t.is_finite() && t > 0.0 {
            cdpr_servo::link::wait_until(self.0 + Duration::from_secs_f64(t));
        }
    }
    fn name(&self) -> &'static str {
        "wall"
    }
}

/// Simulated time shared by the loop (which moves it) and the simulated link (which stamps bytes).
#[derive(Clone, Default)]
pub struct SimTime(Arc<AtomicU64>);

impl SimTime {
    fn get(&self) -> f64 {
        f64::from_bits(self.0.load(Ordering::SeqCst))
    }
    fn set(&self, t: f64) {
        self.0.store(t.to_bits(), Ordering::SeqCst);
    }
}

/// The loop's view of [`SimTime`].
pub struct SimClock(SimTime);

impl Clock for SimClock {
    fn now(&self) -> f64 {
        self.0.get()
    }
    fn sleep_until(&mut self, t: f64) {
        if t > self.0.get() {
            self.0.set(t);
        }
    }
    fn name(&self) -> &'static str {
        "simulated"
    }
}

/// The virtual bus on simulated time: bytes arrive at once, the servos act at the simulated instant.
struct SimLink {
    bus: VirtualBus,
    time: SimTime,
    rx: VecDeque<u8>,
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

/// Where the servos are.
#[derive(Clone, Debug)]
pub enum Target {
    /// A serial device path, and how to open it (RS485 direction by RTS).
    Port(String, SerialOptions),
    /// The in-process simulator; `realtime` paces it with the wall clock and the wire.
    Mock {
        /// Wall clock and wire-time emulation instead of simulated time.
        realtime: bool,
        /// Where the simulated platform starts (x, y, phi).
        start: SVector<f64, 3>,
        /// The simulated plant.
        plant: Box<PlantConfig>,
    },
}

/// A bus, the clock the loop runs on, and (for the mock) a view of the plant.
pub struct Rig {
    /// The servo bus.
    pub bus: ServoBus,
    /// The loop's clock.
    pub clock: Box<dyn Clock>,
    /// Plant view for `--mock` runs.
    pub probe: Option<Box<dyn Probe>>,
    /// The baud rate (for wire-time estimates).
    pub baud: u32,
    /// `--port` path or `mock`.
    pub label: String,
}

/// Bus settings for a real port: deadlines from the wire time plus a USB margin (ref §6).
fn bus_config(baud: u32) -> BusConfig {
    BusConfig {
        baud,
        latency_margin: Duration::from_millis(20),
        return_delay: Duration::from_micros(500),
        ..BusConfig::default()
    }
}

impl Rig {
    /// Opens `target` at `baud`; `--mock` builds its plant on `plant_base` (the built-in robot whose
    /// truth the simulator keeps). A port that cannot be opened exits with [`exit::BUS`].
    pub fn open(target: &Target, baud: u32, plant_base: &SeedRobot) -> anyhow::Result<Rig> {
        match target {
            Target::Port(path, options) => {
                let mut config = bus_config(baud);
                let port: Box<dyn Port + Send> = if options.rts_direction.is_some() {
                    // An RTS-switched transmitter needs the servo to wait before it answers (ref §7).
                    config.return_delay = config.return_delay.max(Duration::from_micros(100));
                    Box::new(
                        cdpr_servo::port::open_serial_with(path, baud, options)
                            .map_err(|e| exit::coded(exit::BUS, format!("cannot open serial port {path}: {e}")))?,
                    )
                } else {
                    Box::new(
                        cdpr_servo::port::open_serial(path, baud)
                            .map_err(|e| exit::coded(exit::BUS, format!("cannot open serial port {path}: {e}")))?,
                    )
                };
                Ok(Rig {
                    bus: Bus::new(AnyPort(port), config),
                    clock: Box::new(WallClock::new()),
                    probe: None,
                    baud,
                    label: path.clone(),
                })
            }
            Target::Mock { realtime, start, plant } => {
                let m = mock::mock_bus(plant_base, start, baud, **plant).context("building the simulated robot")?;
                let (port, clock): (AnyPort, Box<dyn Clock>) = if *realtime {
                    (AnyPort(Box::new(cdpr_servo::link::VirtualLink::new(m.bus, true))), Box::new(WallClock::new()))
                } else {
                    let time = SimTime::default();
                    let link = SimLink { bus: m.bus, time: time.clone(), rx: VecDeque::new() };
                    (AnyPort(Box::new(link)), Box::new(SimClock(time)))
                };
                let mut config = bus_config(baud);
                config.return_delay = Duration::ZERO;
                config.latency_margin = Duration::from_millis(if *realtime { 5 } else { 0 });
                Ok(Rig { bus: Bus::new(port, config), clock, probe: Some(m.probe), baud, label: "mock".into() })
            }
        }
    }
}
