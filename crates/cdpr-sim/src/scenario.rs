//! The paper's experiments as runnable scenarios: the seed circle (Table 4), a curve near the workspace
//! edge (Table 5), and the static-hold calibration of the tension sensors, each through the one cycle.

use cdpr_core::SeedRobot;
use cdpr_core::control::ControlKind;
use cdpr_core::cycle::{Cycle, CycleConfig, PlanSample, Reading, Runner, RunnerConfig, SampledPlan, SetPoint};
use cdpr_core::error::CoreError;
use cdpr_core::fk::{FkSettings, pose_from_encoders};
use cdpr_core::kinematics::inverse;
use cdpr_core::nalgebra::{SVector, Vector3};
use cdpr_core::sensing::{Hold, TensionSensor, fit};
use cdpr_core::trajectory::{Circle, MotionLimits, ProfileKind, Trajectory, TrajectoryError};

use crate::plant::{Plant, PlantConfig};
use crate::run::{Record, run};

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
        if self.calibrate { calibrate(robot, &self.plant, self.period) } else { Ok(TensionSensor::nominal(robot)) }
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
        let located = locate(robot, &plant.readings()).map_err(ScenarioError::Core)?;
        let cycle = Cycle::new(robot, config, sensor, located).map_err(|e| ScenarioError::Config(e.to_string()))?;
        let mut runner =
            Runner::new(cycle, RunnerConfig::default()).map_err(|e| ScenarioError::Config(e.to_string()))?;
        run(robot, &mut plant, &plan, &mut runner).map_err(ScenarioError::Core)
    }
}

/// Where the platform is from the servos' first readings: forward kinematics of the encoder lengths
/// from the frame's centre (as `cdpr-cli run` locates the robot before it plans).
pub fn locate(robot: &SeedRobot, readings: &[Reading; 4]) -> Result<SVector<f64, 3>, CoreError> {
    let steps = readings.map(|r| r.position);
    let r = pose_from_encoders(robot, &steps, &SVector::zeros(), &robot.centre_pose(), &FkSettings::default())?;
    if r.converged { Ok(r.pose) } else { Err(CoreError::Singular { what: "forward kinematics of the encoders" }) }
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

/// Known forces of the calibration, N: none, and a 500 g weight (4.9 N) pulling along +x and +y over
/// a pulley at the frame's edge.
const HOLD_FORCES: [[f64; 2]; 3] = [[0.0, 0.0], [4.905, 0.0], [0.0, 4.905]];

/// Calibrates the tension sensors the way a user would on the real robot: hold the platform still
/// under tension control (no disturbance) at known poses with two pretension levels, with and without
/// a known weight pulling it, average each servo's load, and fit gain, offset and friction to the
/// statics (see [`cdpr_core::sensing::fit`]); the weights fix the scale that the statics alone leave
/// open. The moves and holds run through the same cycle as every run.
pub fn calibrate(robot: &SeedRobot, plant: &PlantConfig, period: f64) -> Result<TensionSensor<4>, ScenarioError> {
    let quiet = PlantConfig { disturbance: 0.0, ..*plant };
    let first = SVector::from([cdpr_core::seed::LOAD_HOLD_POSES[0][0], cdpr_core::seed::LOAD_HOLD_POSES[0][1], 0.0]);
    let mut p = Plant::new(robot, quiet, first).map_err(ScenarioError::Core)?;
    let nominal = TensionSensor::nominal(robot);
    let mut holds = Vec::new();
    let mut current = first;
    let cfg_err = |e: cdpr_core::control::ConfigError| ScenarioError::Calibration(e.to_string());
    let mut readings = p.readings();
    p.set_goals(&readings.map(|r| r.position));
    for level in [0.6, 1.4] {
        // Pretension level: scale the limits' mean, which sets the closed form's internal force.
        let mut cables = *robot.cables();
        for c in cables.iter_mut() {
            let mean = 0.5 * (c.f_min + c.f_max);
            (c.f_min, c.f_max) = (mean * level - 9.0 * level, mean * level + 9.0 * level);
            c.f_min = c.f_min.max(0.5);
        }
        let scaled = SeedRobot::new(cables).map_err(|e| ScenarioError::Calibration(e.to_string()))?;
        let mut config = CycleConfig::new(ControlKind::Tension, period);
        // Holding still at known poses: tracking is judged by the estimate, which calibration is for.
        config.supervision.tracking_limit = 0.05;
        let mut cycle = Cycle::new(&scaled, config, nominal, current).map_err(cfg_err)?;
        for (xy, force) in
            cdpr_core::seed::LOAD_HOLD_POSES.iter().flat_map(|xy| HOLD_FORCES.iter().map(move |f| (xy, f)))
        {
            let pose = SVector::from([xy[0], xy[1], 0.0]);
            let wrench = SVector::from([force[0], force[1], 0.0]);
            p.apply_force(Vector3::new(force[0], force[1], 0.0));
            // Move there in pose space (never by jumping the winches: redundant cables would fight)
            // with a smooth-step profile whose peak speed, 1.5 d / T, stays at 40 mm/s, half what the
            // servos can wind; then circle around the pose (2 mm at 1 Hz) and average the loads over
            // whole turns: every winch moves both ways equally often, so gear friction and the
            // stiction band cancel in the mean, as do back-EMF and the rotor's inertia.
            let (radius, turn) = (0.002, 1.0);
            let from = current;
            let to = pose + SVector::from([radius, 0.0, 0.0]);
            let distance = (to - from).fixed_rows::<2>(0).norm();
            let moves = ((1.5 * distance / 0.04).max(0.1) / period).round() as usize;
            let settle = (turn / period).round() as usize;
            let samples = (2.0 * turn / period).round() as usize;
            let mut sum = [0.0f64; 4];
            for k in 1..=moves + settle + samples {
                let target = if k <= moves {
                    let u = k as f64 / moves as f64;
                    from + (to - from) * (u * u * (3.0 - 2.0 * u))
                } else {
                    let phi = 2.0 * core::f64::consts::PI * (k - moves) as f64 * period / turn;
                    pose + SVector::from([radius * phi.cos(), radius * phi.sin(), 0.0])
                };
                let set = SetPoint { wrench, ..SetPoint::still(target) };
                let t = p.time() + period;
                let out = cycle.step(&scaled, t, &set, &readings);
                p.advance_to(t).map_err(ScenarioError::Core)?;
                if let Some(g) = out.goals {
                    p.set_goals_at(&g, &out.speeds);
                }
                readings = p.readings();
                if k > moves + settle {
                    for (i, r) in readings.iter().enumerate() {
                        sum[i] += r.load as f64;
                    }
                }
            }
            current = to;
            let kin = inverse(robot, &pose).map_err(ScenarioError::Core)?;
            holds.push(Hold {
                structure: kin.structure,
                wrench,
                loads: sum.map(|s| s / samples as f64),
                // Averaged over motion both ways: no friction side to fit.
                approach: [0.0; 4],
                speeds: [0.0; 4],
            });
        }
    }
    // The known weights fix the scale, so the nominal sum of gains is only a weak tie-breaker.
    fit(&holds, &nominal, 1e3).map_err(|e| ScenarioError::Calibration(e.to_string()))
}
