//! `--robot FILE|seed|seed-literal`: the built-in seed robot by default, a description file otherwise.

use std::path::Path;

use cdpr_core::description::{self, Description};
use cdpr_core::{PlanarPose, SeedRobot};

use crate::exit;

/// A robot and the name it was loaded by (for logs and the summary).
pub struct LoadedRobot {
    /// The robot.
    pub robot: SeedRobot,
    /// `seed`, `seed-literal`, or the file path.
    pub name: String,
}

/// Loads `spec`: a built-in name (`seed`, `seed-literal`) or a TOML description file. A bad file exits
/// with [`exit::USAGE`]; the message names the file, the cable and the key (from cdpr-core).
pub fn load(spec: Option<&str>) -> anyhow::Result<LoadedRobot> {
    let name = spec.unwrap_or("seed");
    if let Some(robot) = description::builtin(name) {
        return Ok(LoadedRobot { robot, name: name.to_string() });
    }
    match Description::load::<PlanarPose, 3, 4>(Path::new(name)) {
        Ok(robot) => Ok(LoadedRobot { robot, name: name.to_string() }),
        Err(e) => Err(exit::coded(exit::USAGE, format!("robot description: {e}"))),
    }
}
