//! `calibrate sheet | geometry | load`: make a real robot as accurate as its build allows. One module
//! per step; each that moves the robot runs at a station of one session
//! (`cdpr_core::session::station`) on the bus, supervised from the first reading to the last.

mod geometry;
mod load;
mod prompt;
mod sheet;
mod targets;

use std::path::Path;

use cdpr_core::control::ControlKind;
use cdpr_core::cycle::Cycle;
use cdpr_core::description::Description;
use cdpr_core::nalgebra::SVector;
use cdpr_core::sensing::TensionSensor;
use cdpr_core::session::station::{self, MoveLimits, Station};
use cdpr_core::session::{self, Outcome, Session, SessionConfig};
use cdpr_host::rig::Rig;
use cdpr_host::shell::{self, BusCycle, BusShell, Hooks, reading};
use cdpr_servo::ServoId;
use clap::{Args, Subcommand};

use crate::args::bus::BusArgs;
use crate::args::robot::LoadedRobot;
use crate::args::sim::SimArgs;
use crate::exit;
use prompt::Prompt;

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
    #[arg(long, value_name = "X,Y[,PHI]", value_parser = crate::args::parse::pose, allow_hyphen_values = true)]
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
        self.bus.open_at(loaded, self.start_pose(loaded), Some(self.sim.plant(self.disturbance)))
    }

    /// The simulated platform's start pose.
    pub fn start_pose(&self, loaded: &LoadedRobot) -> SVector<f64, 3> {
        self.start.unwrap_or_else(|| loaded.robot.centre_pose())
    }
}

/// A calibration's station on the bus.
pub type BusStation<'a, 'b> = Station<'a, cdpr_core::PlanarPose, BusShell<'b, 3, 4>, 3, 4>;

/// The servos on a calibration's bus: servo ID i drives cable i.
pub fn ids() -> [ServoId; 4] {
    ServoId::of_cables::<4>()
}

/// The station of a calibration on `rig`: the servos read, the platform located and the servos armed
/// where they are, one session under `kind` control with `sensor`, at the robot's own pretension (as
/// `home` left it). On hardware a person is asked to hang weights through `prompt`. Runs `body` at
/// the station, then ends the session there; returns what `body` gave, or the outcome that stopped it.
pub fn with_station<T>(
    rig: &mut Rig,
    loaded: &LoadedRobot,
    kind: ControlKind,
    sensor: TensionSensor<4>,
    body: impl FnOnce(&mut BusStation<'_, '_>) -> Result<T, anyhow::Error>,
) -> anyhow::Result<T> {
    let robot = &loaded.robot;
    let ids = ids();
    let fb = shell::read(rig, &ids)
        .map_err(|e| exit::coded(exit::BUS, format!("cannot read the servos on {}: {e}", rig.label)))?;
    let start = session::locate(robot, &fb.map(|f| f.position))
        .map_err(|e| exit::coded(exit::REFUSED, format!("{e} (run `home` first)")))?;
    let mut readings = fb.map(|f| reading(&f));
    let hold = session::arm(&mut readings);
    shell::arm(rig, &ids, &hold).map_err(|e| {
        exit::coded(exit::BUS, format!("cannot enable the servos on {}: {e} (torque state unknown)", rig.label))
    })?;
    let mut config = station::cycle_config(kind);
    config.platform = loaded.platform(cdpr_core::seed::PLATFORM_MASS);
    let cycle = Cycle::new(robot, config, sensor, start).map_err(|e| exit::coded(exit::USAGE, e.to_string()))?;
    let session = Session::new(cycle, SessionConfig::default()).map_err(|e| exit::coded(exit::USAGE, e.to_string()))?;
    let interrupts = crate::signals::install()?;
    let notify = |msg: &str| eprintln!("cdpr-cli: {msg}");
    let mut request = crate::signals::requests(&interrupts, &notify);
    let mut observe = |_: &BusCycle<'_, 3, 4>| {};
    let simulated = rig.probe.is_some();
    let asker = (!simulated).then(Prompt::new);
    let mut ask = |w: Option<&SVector<f64, 3>>| -> bool {
        let Some(p) = &asker else { return true };
        match w {
            Some(w) => {
                let what = if w.norm() == 0.0 {
                    "remove the weight".to_string()
                } else if w[0].abs() > w[1].abs() {
                    format!("hang the weight ({:.2} N) pulling along {}x", w.norm(), if w[0] > 0.0 { "+" } else { "-" })
                } else {
                    format!("hang the weight ({:.2} N) pulling along {}y", w.norm(), if w[1] > 0.0 { "+" } else { "-" })
                };
                eprintln!("cdpr-cli: {what}, then press Enter (the robot holds meanwhile)");
                false
            }
            None => p.poll().is_some(),
        }
    };
    let t0 = rig.clock.now();
    let label = rig.label.clone();
    let mut sh = BusShell::new(
        rig,
        ids,
        station::PERIOD,
        Hooks { request: &mut request, observe: &mut observe, prompt: Some(&mut ask) },
    );
    let mut st = Station::new(robot, &mut sh, session, readings, start, t0, station::PERIOD, MoveLimits::CALIBRATION);
    let result = body(&mut st);
    let outcome = st.finish();
    let bus_error = sh.last_error.as_ref().map(|e| e.to_string());
    // A stop decides the error (a station error in `body` is that stop seen from inside).
    match (result, outcome) {
        (Ok(v), Outcome::Completed) => Ok(v),
        (Err(e), Outcome::Completed) => Err(e),
        (_, o) => Err(ended(&o, &ids, &label, bus_error.as_deref())),
    }
}

/// The error a station's stop ends a calibration with: the outcome's exit code and its message, and
/// what state the servos are left in.
pub fn ended(o: &Outcome, ids: &[ServoId], label: &str, bus_error: Option<&str>) -> anyhow::Error {
    let message = cdpr_host::run::outcome_message(o, ids, bus_error).unwrap_or_default();
    let servos = match o {
        Outcome::BusLost { .. } => {
            format!("the servos on {label} hold their last goals (torque on, if they still answer)")
        }
        Outcome::Interrupted(cdpr_core::session::Interrupt::Release) => "torque released".to_string(),
        _ => "the servos hold the platform where the stop ended (torque on)".to_string(),
    };
    exit::coded(exit::of_outcome(o), format!("the calibration stopped: {message}; {servos}"))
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
