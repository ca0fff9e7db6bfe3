//! `calibrate sheet | geometry | load`: make a real robot as accurate as its build allows. One module
//! per step; `station` holds the platform under tension control through the one control cycle.

mod geometry;
mod load;
mod sheet;
mod station;
mod targets;

use std::path::Path;

use cdpr_core::SeedRobot;
use cdpr_core::description::Description;
use cdpr_core::fk::{FkSettings, pose_from_encoders};
use cdpr_core::nalgebra::SVector;
use cdpr_servo::Feedback;
use clap::{Args, Subcommand};

use crate::bus_args::{BusArgs, serial_options};
use crate::exit;
use crate::ids::servo_ids;
use crate::mock::SimArgs;
use crate::rig::{Rig, Target};
use crate::robot_arg::LoadedRobot;

/// `calibrate`'s steps.
#[derive(Subcommand, Debug)]
pub enum CalibrateCommand {
    /// A 1:1 printable sheet of targets (SVG) and their coordinates (CSV).
    Sheet(sheet::SheetArgs),
    /// Fit anchors, drum scales and length offsets from encoder readings at known or free poses.
    Geometry(geometry::GeometryArgs),
    /// Fit each servo's load-to-tension gain, offset and friction from static holds with a known weight.
    Load(load::LoadArgs),
}

/// Runs a `calibrate` step.
pub fn run(c: &CalibrateCommand) -> anyhow::Result<u8> {
    match c {
        CalibrateCommand::Sheet(a) => sheet::run(a),
        CalibrateCommand::Geometry(a) => geometry::run(a),
        CalibrateCommand::Load(a) => load::run(a),
    }
}

/// Where the servos are, for the calibrations that move the robot.
#[derive(Args, Debug, Clone)]
pub struct BusTarget {
    #[command(flatten)]
    pub bus: BusArgs,
    /// With --mock: where the simulated platform rests at the start (default: the frame's centre).
    #[arg(long, value_name = "X,Y[,PHI]", value_parser = crate::traj::parse_pose, allow_hyphen_values = true)]
    pub start: Option<SVector<f64, 3>>,
    /// With --mock: the simulated plant's random disturbance, N (calibrate on a quiet robot: 0).
    #[arg(long, default_value_t = 0.0)]
    pub disturbance: f64,
    #[command(flatten)]
    pub sim: SimArgs,
}

impl BusTarget {
    /// Opens the bus (the mock's plant on the built-in robot with its seeded errors).
    pub fn open(&self, loaded: &LoadedRobot) -> anyhow::Result<Rig> {
        if !(self.disturbance >= 0.0 && self.disturbance.is_finite()) {
            return Err(exit::coded(exit::USAGE, "--disturbance must be finite and >= 0"));
        }
        let b = &self.bus;
        let target = match &b.port {
            Some(p) => Target::Port(p.clone(), serial_options(b.rts.as_deref(), b.baud)),
            None => Target::Mock {
                realtime: false,
                start: self.start_pose(loaded),
                plant: Box::new(self.sim.plant(self.disturbance)),
            },
        };
        Rig::open(&target, b.baud, &loaded.plant_base())
    }

    /// The simulated platform's start pose.
    pub fn start_pose(&self, loaded: &LoadedRobot) -> SVector<f64, 3> {
        self.start.unwrap_or_else(|| loaded.robot.centre_pose())
    }
}

/// Where the platform is: forward kinematics of the encoder lengths (as `run` locates it).
pub fn locate(rig: &mut Rig, robot: &SeedRobot) -> anyhow::Result<SVector<f64, 3>> {
    let ids = servo_ids();
    let mut fb = [Feedback::default(); 4];
    rig.bus
        .sync_read_feedback(&ids, &mut fb)
        .map_err(|e| exit::coded(exit::BUS, format!("cannot read the servos on {}: {e}", rig.label)))?;
    let steps = fb.map(|f| f.position);
    let r = pose_from_encoders(robot, &steps, &SVector::zeros(), &robot.centre_pose(), &FkSettings::default())
        .map_err(|e| exit::coded(exit::REFUSED, format!("cannot locate the platform: {e}")))?;
    if !r.converged {
        return Err(exit::coded(exit::REFUSED, "the encoder lengths fit no pose; run `home` first"));
    }
    Ok(r.pose)
}

/// Today's date (UTC) as YYYY-MM-DD, for the `[calibration]` records.
pub fn today() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = (secs / 86_400) as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

/// Writes a robot description file.
pub fn write_robot(d: &Description, path: &Path) -> std::io::Result<()> {
    std::fs::write(path, d.to_toml())
}

#[cfg(test)]
mod tests {
    #[test]
    fn today_is_a_date() {
        let d = super::today();
        assert_eq!(d.len(), 10, "{d}");
        assert!(d.starts_with("20") && &d[4..5] == "-" && &d[7..8] == "-", "{d}");
    }
}
