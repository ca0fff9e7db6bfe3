//! The simulated robot behind the virtual servo bus, shared by `--mock` runs and `mock-bus`.
//!
//! Servos 1-M (cables 1-M) are set up as on the real robot after `setup`: multi-turn mode (angle limits
//! 0/0, phase bit 4), return delay 0, at the baud rate asked for, torque on and holding: the state after
//! `setup` and `home`. Behind them stands the physical simulator [`Plant`] (its own platform mass,
//! elastic cables, SM30-like servos with their own position loops whose duty is the load reading, model
//! errors the controller does not know about, a random disturbance), homed at the start pose under the
//! planned pretension. A [`Probe`] reads the plant's truth for summaries and logs, never for the
//! controller.

use std::sync::{Arc, Mutex};

use cdpr_core::error::CoreError;
use cdpr_core::nalgebra::SVector;
use cdpr_core::sensing::LoadCalibration;
use cdpr_core::{MotionPattern, Robot};
use cdpr_servo::register;
use cdpr_servo::{ServoId, ServoPhysics, VirtualBus, VirtualServo};

use crate::plant::{Plant, PlantConfig};

/// Read access to the simulated plant's truth, for summaries and logs (never for the controller).
/// Sized at run time, so that a rig holds the plant of any robot type behind one object.
pub trait Probe: Send {
    /// The platform's true pose in the pattern's coordinates (the seed's x, y, phi).
    fn true_pose(&self) -> Option<Vec<f64>>;
    /// The true cable tensions, N, one per cable.
    fn tensions(&self) -> Option<Vec<f64>>;
    /// Hangs a known load on the platform, as a user hangs a calibration weight: `w` in the pattern's
    /// wrench coordinates (N; its moment is not simulated). Ignored if its size is not the pattern's.
    fn hang(&self, w: &[f64]);
    /// Each servo's true load calibration (what a perfect load calibration finds), for judging a
    /// calibration in simulation.
    fn true_calibration(&self) -> Option<Vec<LoadCalibration>>;
}

/// The virtual bus and a view of the plant behind it.
pub struct MockBus {
    /// Servos 1-M on the plant.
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
    /// The start pose has another number of coordinates than the robot's pattern.
    StartSize {
        /// Coordinates given.
        given: usize,
        /// The pattern's.
        needed: usize,
    },
}

impl std::fmt::Display for MockError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MockError::Baud(b) => write!(
                f,
                "{b} bit/s is not a Feetech baud rate (1000000, 500000, 250000, 128000, 115200, 76800, 57600, 38400)"
            ),
            MockError::Start(e) => write!(f, "the start pose of the simulated robot: {e}"),
            MockError::StartSize { given, needed } => {
                write!(f, "the start pose of the simulated robot has {given} coordinates; its pattern has {needed}")
            }
        }
    }
}

impl std::error::Error for MockError {}

/// Builds the simulated robot of `robot`'s type at `start` (its pattern's coordinates: the seed's x,
/// y, phi) on a bus at `baud`, with the plant `config`.
pub fn mock_bus<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    start: &[f64],
    baud: u32,
    config: PlantConfig,
) -> Result<MockBus, MockError> {
    let code = register::code_from_baud(baud).ok_or(MockError::Baud(baud))?;
    if start.len() != N {
        return Err(MockError::StartSize { given: start.len(), needed: N });
    }
    let plant = Plant::<M, P, N>::new(robot, config, SVector::from_column_slice(start)).map_err(MockError::Start)?;
    let shared = Arc::new(Mutex::new(plant));
    let physics: Box<dyn ServoPhysics> = Box::new(shared.clone());
    let servos = ServoId::of_cables::<M>()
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
struct PlantProbe<const M: usize, P: MotionPattern<N>, const N: usize>(Arc<Mutex<Plant<M, P, N>>>);

impl<const M: usize, P: MotionPattern<N>, const N: usize> Probe for PlantProbe<M, P, N> {
    fn true_pose(&self) -> Option<Vec<f64>> {
        self.0.lock().ok().map(|p| p.true_pose().iter().copied().collect())
    }
    fn tensions(&self) -> Option<Vec<f64>> {
        self.0.lock().ok().map(|p| p.tensions().iter().copied().collect())
    }
    fn true_calibration(&self) -> Option<Vec<LoadCalibration>> {
        self.0.lock().ok().map(|p| (0..M).map(|i| p.true_calibration(i)).collect())
    }
    fn hang(&self, w: &[f64]) {
        if let (Ok(mut p), true) = (self.0.lock(), w.len() == N) {
            p.hang(&SVector::from_column_slice(w));
        }
    }
}
