//! The simulated robot behind the virtual servo bus, shared by `--mock` runs and `mock-bus`.
//!
//! Servos 1-4 (cables 1-4) are set up as on the real robot after `setup`: multi-turn mode (angle limits
//! 0/0, phase bit 4), return delay 0, at the baud rate asked for, torque on and holding: the state after
//! `setup` and `home`. Behind them stands the physical simulator [`Plant`] (its own platform mass,
//! elastic cables, SM30-like servos with their own position loops whose duty is the load reading, model
//! errors the controller does not know about, a random disturbance), homed at the start pose under the
//! planned pretension. A [`Probe`] reads the plant's truth for summaries and logs, never for the
//! controller.

use std::sync::{Arc, Mutex};

use cdpr_core::SeedRobot;
use cdpr_core::error::CoreError;
use cdpr_core::nalgebra::SVector;
use cdpr_core::sensing::LoadCalibration;
use cdpr_servo::register;
use cdpr_servo::{ServoId, ServoPhysics, VirtualBus, VirtualServo};

use crate::plant::{Plant, PlantConfig};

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

/// Why the simulated robot could not be built.
#[derive(Debug, Clone, PartialEq)]
pub enum MockError {
    /// Not one of the eight Feetech baud rates.
    Baud(u32),
    /// The plant refused its start pose (outside the frame, cables out of range).
    Start(CoreError),
}

impl std::fmt::Display for MockError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MockError::Baud(b) => write!(
                f,
                "{b} bit/s is not a Feetech baud rate (1000000, 500000, 250000, 128000, 115200, 76800, 57600, 38400)"
            ),
            MockError::Start(e) => write!(f, "the start pose of the simulated robot: {e}"),
        }
    }
}

impl std::error::Error for MockError {}

/// Builds the simulated robot at `start` (x, y, phi) on a bus at `baud`, with the plant `config`.
pub fn mock_bus(
    robot: &SeedRobot,
    start: &SVector<f64, 3>,
    baud: u32,
    config: PlantConfig,
) -> Result<MockBus, MockError> {
    let code = register::code_from_baud(baud).ok_or(MockError::Baud(baud))?;
    let plant = Plant::new(robot, config, *start).map_err(MockError::Start)?;
    let shared = Arc::new(Mutex::new(plant));
    let physics: Box<dyn ServoPhysics> = Box::new(shared.clone());
    let servos = ServoId::of_cables::<4>()
        .iter()
        .map(|&id| {
            // Holding where the plant is (multi-turn: register position = plant steps).
            let at = physics.state(id).map_or(0, |st| st.position);
            let mut s = VirtualServo::homed(id, at);
            s.set(&register::BAUD, i32::from(code));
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
