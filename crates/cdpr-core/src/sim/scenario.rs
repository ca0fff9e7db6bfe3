//! The paper's experiments as runnable scenarios: the seed circle (Table 4), a curve near the workspace
//! edge (Table 5), and the static-hold calibration of the tension sensors that the hybrid loop uses.

use nalgebra::SVector;

use super::plant::{Plant, PlantConfig};
use super::run::{Record, SetPoint, SimOptions, run};
use crate::SeedRobot;
use crate::control::{ControlConfig, ControlInput, ControlKind, Controller};
use crate::error::CoreError;
use crate::kinematics::inverse;
use crate::sensing::{Hold, TensionSensor, fit};
use crate::trajectory::{Circle, MotionLimits, Path, ProfileKind, Trajectory, TrajectoryError};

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
    /// Calibrate the tension sensors by static holds before a hybrid run (else use the nominal
    /// calibration).
    pub calibrate: bool,
}

impl Scenario {
    /// Defaults: 60 mm/s (the SM30's 45 rpm on the 32 mm drum allows ~80 mm/s of cable, and on the seed
    /// circle |dL/ds| <= 1), 0.2 m/s^2, 2 m/s^3, 1 kHz, the seed plant, calibrated sensors.
    pub fn new(curve: Curve, plant: PlantConfig) -> Self {
        Scenario {
            curve,
            limits: MotionLimits { speed: 0.06, acceleration: 0.2, jerk: 2.0 },
            period: 1e-3,
            plant,
            calibrate: true,
        }
    }

    /// The set-points of the curve at the control period.
    pub fn setpoints(&self) -> Result<Vec<SetPoint>, TrajectoryError> {
        let traj = Trajectory::new(self.curve.circle(), ProfileKind::SCurve, &self.limits)?;
        Ok(traj
            .sampler(self.period)?
            .map(|s| SetPoint { t: s.t, pose: s.pose, acceleration: s.acceleration, progress: s.s })
            .collect())
    }

    /// Runs one controller on a fresh plant (same seed, so every controller meets the same plant and
    /// the same disturbance sequence).
    pub fn run(&self, robot: &SeedRobot, kind: ControlKind) -> Result<Record<4>, ScenarioError> {
        let setpoints = self.setpoints().map_err(ScenarioError::Trajectory)?;
        let start = setpoints.first().map(|s| s.pose).unwrap_or_else(|| self.curve.circle().pose(0.0));
        let mut options = SimOptions::new(robot, ControlConfig::new(kind, self.period));
        if kind == ControlKind::Hybrid && self.calibrate {
            options.sensor = calibrate(robot, &self.plant, self.period)?;
        }
        let mut plant = Plant::new(robot, self.plant, start).map_err(ScenarioError::Core)?;
        run(robot, &mut plant, setpoints, &options).map_err(ScenarioError::Core)
    }
}

/// What stopped a scenario.
#[derive(Debug, Clone, PartialEq)]
pub enum ScenarioError {
    /// The trajectory could not be planned.
    Trajectory(TrajectoryError),
    /// The core refused an input (pose outside the frame, steps out of range, ...).
    Core(CoreError),
    /// The sensor calibration failed.
    Calibration(String),
}

impl core::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ScenarioError::Trajectory(e) => write!(f, "trajectory: {e}"),
            ScenarioError::Core(e) => write!(f, "{e}"),
            ScenarioError::Calibration(e) => write!(f, "tension-sensor calibration: {e}"),
        }
    }
}

impl std::error::Error for ScenarioError {}

/// Static-hold poses of the calibration: a 3 x 3 grid over the middle of the seed workspace.
const HOLD_POSES: [[f64; 2]; 9] = [
    [-0.30, -0.35],
    [-0.05, -0.35],
    [0.20, -0.35],
    [-0.30, -0.05],
    [-0.05, -0.05],
    [0.20, -0.05],
    [-0.30, 0.25],
    [-0.05, 0.25],
    [0.20, 0.25],
];

/// Known forces of the calibration, N: none, and a 100 g weight (0.98 N) pulling along +x and +y over
/// a pulley at the frame's edge.
const HOLD_FORCES: [[f64; 2]; 3] = [[0.0, 0.0], [0.981, 0.0], [0.0, 0.981]];

/// Calibrates the tension sensors the way a user would on the real robot: hold the platform still
/// (tension control, no disturbance) at known poses with two pretension levels, with and without a
/// known weight pulling it, average each servo's load, and fit gain, offset and friction to the statics
/// (see [`crate::sensing::fit`]); the weights fix the scale that the statics alone leave open.
pub fn calibrate(robot: &SeedRobot, plant: &PlantConfig, period: f64) -> Result<TensionSensor<4>, ScenarioError> {
    let quiet = PlantConfig { disturbance: 0.0, ..*plant };
    let first = SVector::from([HOLD_POSES[0][0], HOLD_POSES[0][1], 0.0]);
    let mut p = Plant::new(robot, quiet, first).map_err(ScenarioError::Core)?;
    let mut holds = Vec::new();
    let mut current = first;
    for level in [0.6, 1.4] {
        // Pretension level: scale the limits' mean, which sets the closed form's internal force.
        let mut cables = *robot.cables();
        for c in cables.iter_mut() {
            let mean = 0.5 * (c.f_min + c.f_max);
            (c.f_min, c.f_max) = (mean * level - 9.0 * level, mean * level + 9.0 * level);
            c.f_min = c.f_min.max(0.5);
        }
        let scaled = SeedRobot::new(cables).map_err(|e| ScenarioError::Calibration(e.to_string()))?;
        let mut controller = Controller::<4>::new(ControlConfig::new(ControlKind::Tension, period))
            .map_err(|e| ScenarioError::Calibration(e.to_string()))?;
        for (xy, force) in HOLD_POSES.iter().flat_map(|xy| HOLD_FORCES.iter().map(move |f| (xy, f))) {
            let pose = SVector::from([xy[0], xy[1], 0.0]);
            let wrench = SVector::from([force[0], force[1], 0.0]);
            p.apply_force(nalgebra::Vector3::new(force[0], force[1], 0.0));
            // Plan for the known load so the hold stays where it is meant to be.
            let input = ControlInput { pose_set: pose, wrench_set: wrench, tensions: None };
            let before = p.readings().map(|r| r.position);
            // Move there in pose space (never by jumping the winches: redundant cables would fight)
            // with a smooth-step profile whose peak speed, 1.5 d / T, stays at 40 mm/s, half what the
            // servos can wind; then let it settle for 0.5 s.
            let from = current;
            let distance = (pose - from).fixed_rows::<2>(0).norm();
            let moves = ((1.5 * distance / 0.04).max(0.1) / period).round() as usize;
            for k in 1..=moves + (0.5 / period).round() as usize {
                let u = (k.min(moves) as f64 / moves as f64).clamp(0.0, 1.0);
                let blend = u * u * (3.0 - 2.0 * u);
                let input = ControlInput { pose_set: from + (pose - from) * blend, ..input };
                let cmd = controller.step(&scaled, &input).map_err(ScenarioError::Core)?;
                p.set_goals(&cmd.steps);
                p.advance(period).map_err(ScenarioError::Core)?;
            }
            current = pose;
            let mut sum = [0.0f64; 4];
            let samples = (0.2 / period).round() as usize;
            for _ in 0..samples {
                p.advance(period).map_err(ScenarioError::Core)?;
                for (i, r) in p.readings().iter().enumerate() {
                    sum[i] += r.load as f64;
                }
            }
            let after = p.readings().map(|r| r.position);
            let kin = inverse(robot, &pose).map_err(ScenarioError::Core)?;
            holds.push(Hold {
                structure: kin.structure,
                wrench,
                loads: sum.map(|s| s / samples as f64),
                approach: core::array::from_fn(|i| {
                    // Positive steps pay out for direction +1: the winch wound in if steps fell.
                    let d = (after[i] - before[i]) as f64 * robot.cable(i).winch.direction as f64;
                    if d < 0.0 {
                        1.0
                    } else if d > 0.0 {
                        -1.0
                    } else {
                        0.0
                    }
                }),
            });
        }
    }
    // The known weights fix the scale, so the nominal sum of gains is only a weak tie-breaker.
    fit(&holds, &TensionSensor::nominal(robot), 1e3).map_err(|e| ScenarioError::Calibration(e.to_string()))
}
