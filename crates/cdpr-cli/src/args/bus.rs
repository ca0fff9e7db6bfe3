//! `--port PATH | --mock`, `--baud` and `--rts`: where the servos are, for every command that talks to
//! them (`run`, `scan`, `setup`, `home`, the calibrations).

use cdpr_host::rig::{Rig, Target};
use cdpr_servo::port::{RtsDirection, SerialOptions};
use cdpr_sim::PlantConfig;
use clap::Args;

use super::robot::{AnyLoaded, LoadedRobot};
use crate::exit;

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
    /// Opens the bus: the port, or the mock's plant (`plant`, the seed plant if none) at the robot's
    /// frame centre.
    pub fn open(&self, robot: &LoadedRobot, plant: Option<PlantConfig>) -> anyhow::Result<Rig> {
        self.open_at(robot, robot.robot.centre_pose(), plant)
    }

    /// [`BusArgs::open`] with the mock's platform resting at `start`.
    pub fn open_at(
        &self,
        robot: &LoadedRobot,
        start: cdpr_core::nalgebra::SVector<f64, 3>,
        plant: Option<PlantConfig>,
    ) -> anyhow::Result<Rig> {
        let target = match &self.port {
            Some(p) => Target::Port(p.clone(), serial_options(self.rts.as_deref(), self.baud)),
            None => Target::Mock {
                realtime: false,
                start: start.iter().copied().collect(),
                plant: Box::new(plant.unwrap_or_else(PlantConfig::seed)),
            },
        };
        Rig::open(&target, self.baud, &robot.plant_base()).map_err(exit::host)
    }

    /// Opens the bus for a robot of any type: the port, or the mock's plant `plant` built on
    /// `loaded`'s plant base (`AnyLoaded::plant_base`) resting at `start` (the pattern's coordinates).
    pub fn open_any(&self, loaded: &AnyLoaded, start: Vec<f64>, plant: PlantConfig) -> anyhow::Result<Rig> {
        let target = match &self.port {
            Some(p) => Target::Port(p.clone(), serial_options(self.rts.as_deref(), self.baud)),
            None => Target::Mock { realtime: false, start, plant: Box::new(plant) },
        };
        Rig::open_any(&target, self.baud, &loaded.plant_base()).map_err(exit::host)
    }
}
