//! The simulated robot behind the virtual servo bus, shared by `--mock` runs and `mock-bus`.
//!
//! Servos 1-4 (cables 1-4) are set up as on the real robot after `setup`: multi-turn mode (angle limits
//! 0/0, phase bit 4), return delay 0, at the baud rate asked for, torque on and holding: the state after
//! `setup` and `home`. The plant behind them is chosen in [`mock_physics`] alone: the physical
//! simulator `cdpr_core::sim::Plant` with `PlantConfig::seed()` (platform mass and friction, elastic
//! cables, SM30-like servos with compliance and load readings, model errors the controller does not
//! know about, a random disturbance below 2 N), homed at the start pose under the planned pretension.

use anyhow::Context as _;
use std::sync::{Arc, Mutex};

use cdpr_core::SeedRobot;
use cdpr_core::nalgebra::SVector;
use cdpr_core::sim::{Plant, PlantConfig};
use cdpr_servo::register::{self, PHASE_MULTI_TURN};
use cdpr_servo::{ServoPhysics, VirtualBus, VirtualServo};

use crate::rig::{Probe, servo_ids};

/// The virtual bus and, when the plant is the physical simulator, a view of it.
pub struct MockBus {
    /// Servos 1-4 on the plant.
    pub bus: VirtualBus,
    /// True pose and tensions of the plant, if it models them.
    pub probe: Option<Box<dyn Probe>>,
}

/// The Feetech baud-rate code (register 6) of a rate, if it is one of the eight the servos support.
pub fn baud_code(baud: u32) -> Option<i32> {
    [1_000_000, 500_000, 250_000, 128_000, 115_200, 76_800, 57_600, 38_400]
        .iter()
        .position(|&b| b == baud)
        .map(|i| i as i32)
}

/// Builds the simulated robot at `start` (x, y, phi) on a bus at `baud`.
pub fn mock_bus(robot: &SeedRobot, start: &SVector<f64, 3>, baud: u32) -> anyhow::Result<MockBus> {
    let code = baud_code(baud).with_context(|| {
        format!(
            "{baud} bit/s is not a Feetech baud rate (1000000, 500000, 250000, 128000, 115200, 76800, 57600, 38400)"
        )
    })?;
    let (physics, probe) = mock_physics(robot, start)?;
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
    Ok(MockBus { bus, probe })
}

/// The plant of the mock: the one function that decides what stands behind the virtual servos.
type PlantHandles = (Box<dyn ServoPhysics>, Option<Box<dyn Probe>>);

fn mock_physics(robot: &SeedRobot, start: &SVector<f64, 3>) -> anyhow::Result<PlantHandles> {
    let plant = Plant::new(robot, PlantConfig::seed(), *start).context("the start pose of the simulated robot")?;
    let shared = Arc::new(Mutex::new(plant));
    Ok((Box::new(shared.clone()), Some(Box::new(PlantProbe(shared)))))
}

/// The simulator's truth, read by the control loop for the summary (never by the controller).
struct PlantProbe(Arc<Mutex<Plant<4>>>);

impl Probe for PlantProbe {
    fn true_pose(&self) -> Option<SVector<f64, 3>> {
        self.0.lock().ok().map(|p| p.true_pose())
    }
    fn tensions(&self) -> Option<SVector<f64, 4>> {
        self.0.lock().ok().map(|p| p.tensions())
    }
}
