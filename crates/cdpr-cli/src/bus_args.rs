//! `--port PATH | --mock` and `--baud` for the maintenance commands (`scan`, `setup`, `home`).

use cdpr_servo::port::{RtsDirection, SerialOptions};
use cdpr_sim::PlantConfig;
use clap::Args;

use crate::rig::{Rig, Target};
use crate::robot_arg::LoadedRobot;

/// Where the servos are.
#[derive(Args, Debug, Clone)]
pub struct BusArgs {
    /// Serial device (USB-RS485 adapter) or the pty of `mock-bus`.
    #[arg(long, value_name = "PATH", required_unless_present = "mock", conflicts_with = "mock")]
    pub port: Option<String>,
    /// The in-process simulated robot instead of a port.
    #[arg(long)]
    pub mock: bool,
    /// Bus baud rate, bit/s.
    #[arg(long, default_value_t = 1_000_000)]
    pub baud: u32,
    /// RS485 adapter without automatic direction switching: drive its transmitter by RTS (`high`:
    /// RTS asserted = transmit, `low`: cleared = transmit). Set the servos' return delay to at least
    /// 100 us (`setup`), as a released RTS takes tens of microseconds from user space.
    #[arg(long, value_name = "high|low", value_parser = ["high", "low"], conflicts_with = "mock")]
    pub rts: Option<String>,
}

/// The serial options for `--rts` at `baud`.
pub fn serial_options(rts: Option<&str>, baud: u32) -> SerialOptions {
    SerialOptions { rts_direction: rts.map(|v| RtsDirection::one_byte(v == "high", baud)) }
}

impl BusArgs {
    /// Opens the bus.
    pub fn open(&self, robot: &LoadedRobot) -> anyhow::Result<Rig> {
        let target = match &self.port {
            Some(p) => Target::Port(p.clone(), serial_options(self.rts.as_deref(), self.baud)),
            None => {
                Target::Mock { realtime: false, start: robot.robot.centre_pose(), plant: Box::new(PlantConfig::seed()) }
            }
        };
        Rig::open(&target, self.baud, &robot.plant_base())
    }
}
