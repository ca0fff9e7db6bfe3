//! The one place that turns `--port` or `--mock` into a servo bus and a clock. Everything downstream
//! (a run, `scan`, `setup`, `home`, the calibrations) sees a [`Rig`] and never asks which kind it is.
//!
//! * [`Target::Port`]: a serial device (USB-RS485 adapter, or the pty of `cdpr-cli mock-bus`), the
//!   wall clock, and deadline sleeps.
//! * [`Target::Mock`]: the virtual servo bus and the simulated plant in this process. By default on a
//!   **simulated clock**: each control period advances simulated time by exactly one period and the
//!   loop does not sleep, so a run goes as fast as the CPU allows; the plant sees the same instants a
//!   real-time run would, but no wire time, so bus statistics are host CPU time only. With `realtime`
//!   the in-process link paces bytes at the baud rate and the loop runs on the wall clock like a real
//!   port.

use std::io;
use std::time::Duration;

use cdpr_core::any_robot::AnyRobot;
use cdpr_core::{MotionPattern, Robot, with_any_robot};
use cdpr_servo::link::{SimLink, SimTime, VirtualLink};
use cdpr_servo::port::{Port, SerialOptions};
use cdpr_servo::{Bus, BusConfig};
use cdpr_sim::PlantConfig;
use cdpr_sim::virtual_robot::{Probe, mock_bus};

use crate::clock::{Clock, SimClock, WallClock};
use crate::error::{HostError, Kind};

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

/// Where the servos are.
#[derive(Clone, Debug)]
pub enum Target {
    /// A serial device path, and how to open it (RS485 direction by RTS).
    Port(String, SerialOptions),
    /// The in-process simulator; `realtime` paces it with the wall clock and the wire.
    Mock {
        /// Wall clock and wire-time emulation instead of simulated time.
        realtime: bool,
        /// Where the simulated platform starts, in the robot pattern's coordinates (the seed's x, y, phi).
        start: Vec<f64>,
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
    /// [`Rig::open`] with the plant's robot of whichever type `plant_base` holds.
    pub fn open_any(target: &Target, baud: u32, plant_base: &AnyRobot) -> Result<Rig, HostError> {
        with_any_robot!(plant_base, r => Rig::open(target, baud, r))
    }

    /// Opens `target` at `baud`; a mock builds its plant on `plant_base` (the robot whose truth the
    /// simulator keeps), of any type. A port that cannot be opened is a [`Kind::Bus`] error.
    pub fn open<P: MotionPattern<N>, const N: usize, const M: usize>(
        target: &Target,
        baud: u32,
        plant_base: &Robot<P, N, M>,
    ) -> Result<Rig, HostError> {
        match target {
            Target::Port(path, options) => {
                let mut config = bus_config(baud);
                let cannot = |e: io::Error| HostError::bus(format!("cannot open serial port {path}: {e}"));
                let port: Box<dyn Port + Send> = if options.rts_direction.is_some() {
                    // An RTS-switched transmitter needs the servo to wait before it answers (ref §7).
                    config.return_delay = config.return_delay.max(Duration::from_micros(100));
                    Box::new(cdpr_servo::port::open_serial_with(path, baud, options).map_err(cannot)?)
                } else {
                    Box::new(cdpr_servo::port::open_serial(path, baud).map_err(cannot)?)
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
                let m = mock_bus(plant_base, start, baud, **plant)
                    .map_err(|e| HostError::new(Kind::Usage, format!("the simulated robot: {e}")))?;
                let (port, clock): (AnyPort, Box<dyn Clock>) = if *realtime {
                    (AnyPort(Box::new(VirtualLink::new(m.bus, true))), Box::new(WallClock::new()))
                } else {
                    let time = SimTime::default();
                    (AnyPort(Box::new(SimLink::new(m.bus, time.clone()))), Box::new(SimClock(time)))
                };
                let mut config = bus_config(baud);
                config.return_delay = Duration::ZERO;
                config.latency_margin = Duration::from_millis(if *realtime { 5 } else { 0 });
                Ok(Rig { bus: Bus::new(port, config), clock, probe: Some(m.probe), baud, label: "mock".into() })
            }
        }
    }
}
