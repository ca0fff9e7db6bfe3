//! The paper's experiments as runnable scenarios: the seed circle (Table 4), a curve near the workspace
//! edge (Table 5), and the static-hold calibration of the tension sensors, each through the one cycle.

use cdpr_core::SeedRobot;
use cdpr_core::control::ControlKind;
use cdpr_core::cycle::{Cycle, CycleConfig};
use cdpr_core::error::CoreError;
use cdpr_core::sensing::TensionSensor;
use cdpr_core::session::load::{LoadPlan, calibrate_load};
use cdpr_core::session::station::{self, MoveLimits, Station};
use cdpr_core::session::{PlanSample, SampledPlan, Session, SessionConfig, locate};
use cdpr_core::trajectory::{Circle, MotionLimits, ProfileKind, Trajectory, TrajectoryError};

use crate::plant::{Plant, PlantConfig};
use crate::run::{PlantShell, Record, run};

/// Which curve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Curve {
    /// The seed circle of eq. 7: R = 350 mm about (-125, -110) mm.
    SeedCircle,
    /// A circle near the edge of the +-2 N wrench-feasible workspace: R = 470 mm about (-30, -50) mm,
    /// where the planned tension of one cable comes within a newton of f_min.
    Edge,
}

impl Curve {
    /// The path.
    pub fn circle(self) -> Circle {
        match self {
            Curve::SeedCircle => Circle::seed(),
            // Built from constants that are valid; see the module tests.
            Curve::Edge => Circle::new([-0.03, -0.05], 0.47, 0.0, 1, 1.0, 0.0).unwrap_or_else(|_| Circle::seed()),
        }
    }
}

/// A scenario: curve, timing, control period, plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scenario {
    /// The curve.
    pub curve: Curve,
    /// Path speed, acceleration and jerk limits.
    pub limits: MotionLimits,
    /// Control period, s.
    pub period: f64,
    /// The plant.
    pub plant: PlantConfig,
    /// Calibrate the tension sensors by static holds before a run (else the nominal calibration).
    pub calibrate: bool,
}

impl Scenario {
    /// Defaults: 50 mm/s (the SM30's 45 rpm on the 32 mm drum allows ~75 mm/s of cable, and on the seed
    /// circle |dL/ds| <= 1), 0.5 m/s^2, 5 m/s^3 (the CLI's defaults), 1 kHz, the seed plant, calibrated
    /// sensors.
    pub fn new(curve: Curve, plant: PlantConfig) -> Self {
        Scenario {
            curve,
            limits: MotionLimits { speed: 0.05, acceleration: 0.5, jerk: 5.0 },
            period: 1e-3,
            plant,
            calibrate: true,
        }
    }

    /// The plan: the curve from rest to rest at the control period.
    pub fn plan(&self) -> Result<SampledPlan<3>, TrajectoryError> {
        let traj = Trajectory::new(self.curve.circle(), ProfileKind::SCurve, &self.limits)?;
        let mut plan = SampledPlan::new(self.period);
        plan.push(
            "circle",
            traj.sampler(self.period)?.map(|s| PlanSample {
                pose: s.pose,
                velocity: s.velocity,
                acceleration: s.acceleration,
            }),
        );
        Ok(plan)
    }

    /// The sensor the controller uses: calibrated on the plant by static holds, or nominal.
    pub fn sensor(&self, robot: &SeedRobot) -> Result<TensionSensor<4>, ScenarioError> {
        if self.calibrate { calibrate(robot, &self.plant) } else { Ok(TensionSensor::nominal(robot)) }
    }

    /// Runs one controller with the default cycle on a fresh plant (same seed, so every controller
    /// meets the same plant and the same disturbance sequence).
    pub fn run(&self, robot: &SeedRobot, kind: ControlKind) -> Result<Record<4>, ScenarioError> {
        self.run_with(robot, CycleConfig::new(kind, self.period))
    }

    /// Runs the cycle `config` on a fresh plant, starting at rest at the curve's start.
    pub fn run_with(&self, robot: &SeedRobot, config: CycleConfig) -> Result<Record<4>, ScenarioError> {
        let plan = self.plan().map_err(ScenarioError::Trajectory)?;
        let start = plan.samples.first().map(|s| s.pose).unwrap_or_else(|| robot.centre_pose());
        let sensor = self.sensor(robot)?;
        let mut plant = Plant::new(robot, self.plant, start).map_err(ScenarioError::Core)?;
        let located =
            locate(robot, &plant.readings().map(|r| r.position)).map_err(|e| ScenarioError::Config(e.to_string()))?;
        let cycle = Cycle::new(robot, config, sensor, located).map_err(|e| ScenarioError::Config(e.to_string()))?;
        let mut session =
            Session::new(cycle, SessionConfig::default()).map_err(|e| ScenarioError::Config(e.to_string()))?;
        run(robot, &mut plant, &plan, &mut session).map_err(ScenarioError::Core)
    }
}

/// What stopped a scenario.
#[derive(Debug, Clone, PartialEq)]
pub enum ScenarioError {
    /// The trajectory could not be planned.
    Trajectory(TrajectoryError),
    /// The core refused an input (pose outside the frame, steps out of range, ...).
    Core(CoreError),
    /// The cycle's configuration was refused.
    Config(String),
    /// The sensor calibration failed.
    Calibration(String),
}

impl core::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ScenarioError::Trajectory(e) => write!(f, "trajectory: {e}"),
            ScenarioError::Core(e) => write!(f, "{e}"),
            ScenarioError::Config(e) => write!(f, "{e}"),
            ScenarioError::Calibration(e) => write!(f, "tension-sensor calibration: {e}"),
        }
    }
}

impl std::error::Error for ScenarioError {}

/// Calibrates the tension sensors the way a user does on the real robot, with the procedure
/// `cdpr-cli calibrate load` runs ([`cdpr_core::session::load::calibrate_load`] with a 0.5 kg weight),
/// on a quiet copy of the plant (no disturbance) that starts at the frame's centre as the CLI's mock
/// does: holds at known poses at two pretension levels, with and without the weight, and sweeps.
pub fn calibrate(robot: &SeedRobot, plant: &PlantConfig) -> Result<TensionSensor<4>, ScenarioError> {
    let quiet = PlantConfig { disturbance: 0.0, ..*plant };
    let start = robot.centre_pose();
    let mut p = Plant::new(robot, quiet, start).map_err(ScenarioError::Core)?;
    let nominal = TensionSensor::nominal(robot);
    let located =
        locate(robot, &p.readings().map(|r| r.position)).map_err(|e| ScenarioError::Calibration(e.to_string()))?;
    let cfg_err = |e: cdpr_core::control::ConfigError| ScenarioError::Calibration(e.to_string());
    let cycle = Cycle::new(robot, station::cycle_config(ControlKind::Hybrid), nominal, located).map_err(cfg_err)?;
    let session = Session::new(cycle, SessionConfig::default()).map_err(cfg_err)?;
    let t0 = p.time();
    let mut observe = |_: &cdpr_core::session::Observed<'_, 3, 4>, _: &Plant<4>| {};
    let mut shell = PlantShell::new(&mut p, None, &mut observe);
    let readings = shell.arm_here();
    let mut st =
        Station::new(robot, &mut shell, session, readings, located, t0, station::PERIOD, MoveLimits::CALIBRATION);
    let result = calibrate_load(&mut st, robot, &nominal, &LoadPlan::seed(0.5))
        .map_err(|e| ScenarioError::Calibration(e.to_string()))?;
    Ok(result.sensor)
}
