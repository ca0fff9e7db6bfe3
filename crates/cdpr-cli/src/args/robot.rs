//! `--robot FILE|seed|seed-literal`: the built-in seed robot by default, a description file otherwise,
//! with what the file adds to the geometry: the servos' load calibration and the platform's mass.

use std::path::Path;

use cdpr_core::description::{self, Description};
use cdpr_core::sensing::TensionSensor;
use cdpr_core::{PlanarPose, SeedRobot};

use crate::exit;

/// A robot and the name it was loaded by (for logs and the summary).
pub struct LoadedRobot {
    /// The robot.
    pub robot: SeedRobot,
    /// `seed`, `seed-literal`, or the file path.
    pub name: String,
    /// The description it came from (a built-in robot's own description for `seed`, `seed-literal`).
    pub description: Description,
    /// The servos' load calibration from the file, if every cable has one.
    pub sensor: Option<TensionSensor<4>>,
}

impl LoadedRobot {
    /// The tension sensor the controller uses: the file's calibration, else the SM30's nominal one.
    pub fn sensor_or_nominal(&self) -> TensionSensor<4> {
        self.sensor.unwrap_or_else(|| TensionSensor::nominal(&self.robot))
    }

    /// The platform's mass and inertia for the planned inertial wrench (kg, kg m^2): the file's
    /// `[platform]`, else `mass` (`--mass`) with the seed plate's inertia scaled to it.
    pub fn platform(&self, mass: f64) -> (f64, f64) {
        match &self.description.platform {
            Some(p) => (p.mass_kg, p.inertia_kg_m2),
            None => (mass, mass * cdpr_core::seed::PLATFORM_INERTIA / cdpr_core::seed::PLATFORM_MASS),
        }
    }

    /// The built-in robot a simulated plant is built on for this robot: `seed-literal` for the literal
    /// wiring, else `seed` (a calibrated or edited file describes the same machine, whose truth the
    /// simulator keeps).
    pub fn plant_base(&self) -> SeedRobot {
        if self.name == "seed-literal" { cdpr_core::seed::literal() } else { cdpr_core::seed::robot() }
    }
}

/// Loads `spec`: a built-in name (`seed`, `seed-literal`) or a TOML description file. A bad file exits
/// with [`exit::USAGE`]; the message names the file, the cable and the key (from cdpr-core).
pub fn load(spec: Option<&str>) -> anyhow::Result<LoadedRobot> {
    let name = spec.unwrap_or("seed");
    if let Some(robot) = description::builtin(name) {
        let description = Description::of(&robot, name);
        return Ok(LoadedRobot { robot, name: name.to_string(), description, sensor: None });
    }
    let path = Path::new(name);
    let robot = Description::load::<PlanarPose, 3, 4>(path)
        .map_err(|e| exit::coded(exit::USAGE, format!("robot description: {e}")))?;
    // It loaded, so it parses: the description carries what the robot model does not.
    let description =
        Description::from_path(path).map_err(|e| exit::coded(exit::USAGE, format!("robot description: {e}")))?;
    if let Some(p) = &description.platform {
        if !(p.mass_kg > 0.0 && p.mass_kg.is_finite() && p.inertia_kg_m2 > 0.0 && p.inertia_kg_m2.is_finite()) {
            return Err(exit::coded(
                exit::USAGE,
                format!("robot description: {name}: [platform] mass_kg and inertia_kg_m2 must be positive"),
            ));
        }
    }
    let sensor = description.sensor(&robot);
    if let Some(s) = &sensor {
        if let Some(i) = s.servos.iter().position(|c| {
            ![c.newton_per_count, c.offset, c.friction, c.back_emf].iter().all(|v| v.is_finite())
                || c.newton_per_count == 0.0
        }) {
            return Err(exit::coded(
                exit::USAGE,
                format!(
                    "robot description: {name}: cable {}: load calibration must be finite with a non-zero gain",
                    i + 1
                ),
            ));
        }
    }
    Ok(LoadedRobot { robot, name: name.to_string(), description, sensor })
}
