//! `--port PATH | --mock` and `--baud` for the maintenance commands (`scan`, `setup`, `home`).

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
}

impl BusArgs {
    /// Opens the bus.
    pub fn open(&self, robot: &LoadedRobot) -> anyhow::Result<Rig> {
        let target = match &self.port {
            Some(p) => Target::Port(p.clone()),
            None => Target::Mock { realtime: false, start: robot.robot.centre_pose() },
        };
        Rig::open(&target, self.baud, &robot.robot)
    }
}
