//! The simulated robot behind the virtual servo bus, shared by `--mock` runs and `mock-bus`.
//!
//! Servos 1-4 (cables 1-4) are set up as on the real robot after `setup`: multi-turn mode (angle limits
//! 0/0, phase bit 4), return delay 0, at the baud rate asked for, torque on and holding: the state after
//! `setup` and `home`. Behind them stands the physical simulator `cdpr_sim::Plant` (its own platform
//! mass, elastic cables, SM30-like servos with their own position loops whose duty is the load
//! reading, model errors the controller does not know about, a random disturbance), homed at the start
//! pose under the planned pretension. [`SimArgs`] chooses it as `simulate` does.

use std::sync::{Arc, Mutex};

use anyhow::Context as _;
use cdpr_core::SeedRobot;
use cdpr_core::nalgebra::SVector;
use cdpr_core::sensing::LoadCalibration;
use cdpr_servo::register::{self, PHASE_MULTI_TURN};
use cdpr_servo::{ServoPhysics, VirtualBus, VirtualServo};
use cdpr_sim::{Plant, PlantConfig};
use clap::{Args, ValueEnum};

use crate::ids::servo_ids;

/// The simulated plant's options (`run --mock`, `mock-bus`, `simulate`).
#[derive(Args, Debug, Clone)]
pub struct SimArgs {
    /// Seed of every random draw of the simulated plant (geometry, sensors, disturbance, noise).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Simulated plant: `seed` (anchors 2 mm off, drums 0.2 %, torque per duty +-3 %: errors the
    /// controller does not know) or `ideal` (its geometry and sensing as the controller believes).
    #[arg(long, value_enum, default_value = "seed")]
    pub plant: PlantArg,
}

/// The plant.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum PlantArg {
    /// Unknown errors as on a real build.
    Seed,
    /// A perfect geometry and sensing model.
    Ideal,
}

impl PlantArg {
    /// Name for summaries.
    pub fn name(self) -> &'static str {
        match self {
            PlantArg::Seed => "seed",
            PlantArg::Ideal => "ideal",
        }
    }
}

impl SimArgs {
    /// The plant configuration with the largest random disturbance `disturbance` (N).
    pub fn plant(&self, disturbance: f64) -> PlantConfig {
        let base = match self.plant {
            PlantArg::Seed => PlantConfig::seed(),
            PlantArg::Ideal => PlantConfig::ideal(),
        };
        PlantConfig { seed: self.seed, disturbance, ..base }
    }
}

/// Read access to the simulated plant's truth, for summaries and logs (never for the controller).
pub trait Probe: Send {
    /// The platform's true pose (x, y, phi).
    fn true_pose(&self) -> Option<SVector<f64, 3>>;
    /// The true cable tensions, N.
    fn tensions(&self) -> Option<SVector<f64, 4>>;
    /// Hangs a known force (N, in the plane) on the platform, as a user hangs a calibration weight.
    fn apply_force(&self, force: [f64; 2]);
    /// Each servo's true load calibration (what a perfect load calibration finds), for judging a
    /// calibration in simulation.
    fn true_calibration(&self) -> Option<[LoadCalibration; 4]>;
}

/// The virtual bus and a view of the plant behind it.
pub struct MockBus {
    /// Servos 1-4 on the plant.
    pub bus: VirtualBus,
    /// True pose and tensions of the plant.
    pub probe: Box<dyn Probe>,
}

/// The Feetech baud-rate code (register 6) of a rate, if it is one of the eight the servos support.
pub fn baud_code(baud: u32) -> Option<i32> {
    [1_000_000, 500_000, 250_000, 128_000, 115_200, 76_800, 57_600, 38_400]
        .iter()
        .position(|&b| b == baud)
        .map(|i| i as i32)
}

/// Builds the simulated robot at `start` (x, y, phi) on a bus at `baud`, with the plant `config`.
pub fn mock_bus(robot: &SeedRobot, start: &SVector<f64, 3>, baud: u32, config: PlantConfig) -> anyhow::Result<MockBus> {
    let code = baud_code(baud).with_context(|| {
        format!(
            "{baud} bit/s is not a Feetech baud rate (1000000, 500000, 250000, 128000, 115200, 76800, 57600, 38400)"
        )
    })?;
    let plant = Plant::new(robot, config, *start).context("the start pose of the simulated robot")?;
    let shared = Arc::new(Mutex::new(plant));
    let physics: Box<dyn ServoPhysics> = Box::new(shared.clone());
    let servos = servo_ids()
        .iter()
        .map(|&id| {
            let mut s = VirtualServo::new(id);
            s.set(&register::MIN_ANGLE_LIMIT, 0);
            s.set(&register::MAX_ANGLE_LIMIT, 0);
            let phase = s.get(&register::PHASE);
            s.set(&register::PHASE, phase | i32::from(PHASE_MULTI_TURN));
            s.set(&register::RETURN_DELAY, 0);
            s.set(&register::BAUD, code);
            // Holding where the plant is (multi-turn: register position = plant steps).
            let at = physics.state(id).map_or(0, |st| st.position);
            s.set(&register::GOAL_POSITION, at);
            s.set(&register::TORQUE_ENABLE, 1);
            s
        })
        .collect();
    let mut bus = VirtualBus::with_physics(servos, physics);
    // Load the plant's state into the registers before the first instruction.
    bus.advance(0.0);
    Ok(MockBus { bus, probe: Box::new(PlantProbe(shared)) })
}

/// The simulator's truth, read by the loop for the summary (never by the controller).
struct PlantProbe(Arc<Mutex<Plant<4>>>);

impl Probe for PlantProbe {
    fn true_pose(&self) -> Option<SVector<f64, 3>> {
        self.0.lock().ok().map(|p| p.true_pose())
    }
    fn tensions(&self) -> Option<SVector<f64, 4>> {
        self.0.lock().ok().map(|p| p.tensions())
    }
    fn true_calibration(&self) -> Option<[LoadCalibration; 4]> {
        self.0.lock().ok().map(|p| std::array::from_fn(|i| p.true_calibration(i)))
    }
    fn apply_force(&self, force: [f64; 2]) {
        if let Ok(mut p) = self.0.lock() {
            p.apply_force(cdpr_core::nalgebra::Vector3::new(force[0], force[1], 0.0));
        }
    }
}
