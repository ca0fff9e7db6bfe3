//! `--robot FILE|seed|seed-literal`: the built-in seed robot by default, a description file otherwise,
//! with what the file adds to the geometry: the servos' load calibration and the platform's mass.

use std::path::Path;

use cdpr_core::any_robot::AnyRobot;
use cdpr_core::description::{self, Description};
use cdpr_core::platform::Platform;
use cdpr_core::sensing::TensionSensor;
use cdpr_core::{MotionPattern, PlanarPose, SeedRobot};
use cdpr_sim::PlantConfig;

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
    /// The file's `[platform]`, checked.
    pub platform: Option<Platform>,
}

impl LoadedRobot {
    /// The tension sensor the controller uses: the file's calibration, else the SM30's nominal one.
    pub fn sensor_or_nominal(&self) -> TensionSensor<4> {
        self.sensor.unwrap_or_else(|| TensionSensor::nominal(&self.robot))
    }

    /// The platform for the planned weight and inertial wrench: the file's `[platform]`, else `mass`
    /// (`--mass`, kg) on a table with the seed plate's inertia scaled to it.
    pub fn platform(&self, mass: f64) -> Platform {
        self.platform.unwrap_or_else(|| Platform::table_like_seed::<PlanarPose, 3>(mass))
    }

    /// The built-in robot a simulated plant is built on for this robot: `seed-literal` for the literal
    /// wiring, else `seed` (a calibrated or edited file describes the same machine, whose truth the
    /// simulator keeps).
    pub fn plant_base(&self) -> SeedRobot {
        seed_base(&self.name)
    }
}

/// The built-in robot whose truth the simulator keeps for a robot of the seed's type loaded as `name`.
fn seed_base(name: &str) -> SeedRobot {
    if name == "seed-literal" { cdpr_core::seed::literal() } else { cdpr_core::seed::robot() }
}

/// A robot of any supported type and the file it came from (for the commands that run every type).
pub struct AnyLoaded {
    /// The robot.
    pub robot: AnyRobot,
    /// `seed`, `seed-literal`, or the file path.
    pub name: String,
    /// The description it came from (a built-in robot's own description).
    pub description: Description,
}

impl AnyLoaded {
    /// True for the seed's type as the hardware commands run it: planar pose, 4 cables, on a table.
    pub fn is_seed_type(&self) -> bool {
        matches!(self.robot, AnyRobot::PlanarPose4(_))
            && !self.description.platform_model::<PlanarPose, 3>().is_ok_and(|p| p.is_some_and(|p| p.has_gravity()))
    }

    /// The platform for the planned weight and inertial wrench: the file's `[platform]`, else `mass`
    /// (`--mass`, kg) on a table, turning (where the pattern turns) like the seed's plate scaled to it.
    pub fn platform<P: MotionPattern<N>, const N: usize>(&self, mass: f64) -> anyhow::Result<Platform> {
        let file = self
            .description
            .platform_model::<P, N>()
            .map_err(|e| exit::coded(exit::USAGE, format!("robot description: {}", e.with_path(&self.name))))?;
        Ok(file.unwrap_or_else(|| Platform::table_like_seed::<P, N>(mass)))
    }

    /// The robot a simulated plant is built on: for the seed's type the built-in robot, as
    /// [`LoadedRobot::plant_base`]; any other type the file's own robot.
    pub fn plant_base(&self) -> AnyRobot {
        if self.is_seed_type() { seed_base(&self.name).into() } else { self.robot.clone() }
    }

    /// The simulated plant: `errors` (`SimArgs::plant`: the build errors, their seed, the disturbance)
    /// on the seed's plate for the seed's type, else on the file's platform (or `mass`, kg) made 15 %
    /// heavier with 25 % more inertia ([`PlantConfig::for_platform`]), under its gravity.
    pub fn plant_config<P: MotionPattern<N>, const N: usize>(
        &self,
        errors: PlantConfig,
        mass: f64,
    ) -> anyhow::Result<PlantConfig> {
        if self.is_seed_type() {
            return Ok(errors);
        }
        Ok(errors.on_platform(&self.platform::<P, N>(mass)?))
    }

    /// A pose from option `what`'s `given` coordinates (the pattern's, whose trailing angles may be
    /// left out: 0), else `default`.
    pub fn pose_from<P: MotionPattern<N>, const N: usize>(
        &self,
        what: &str,
        given: Option<&[f64]>,
        default: cdpr_core::nalgebra::SVector<f64, N>,
    ) -> anyhow::Result<Vec<f64>> {
        let Some(g) = given else { return Ok(default.iter().copied().collect()) };
        let positions = P::AXES.iter().filter(|&&a| a < 3).count();
        if g.len() < positions || g.len() > N {
            return Err(exit::coded(
                exit::USAGE,
                format!("{what} has {} coordinates; {} ({}) takes {positions} to {N}", g.len(), self.name, P::NAME),
            ));
        }
        let mut v = g.to_vec();
        v.resize(N, 0.0);
        Ok(v)
    }
}

/// Loads `spec` as [`load`] does, for any supported robot type; a file the core refuses exits with
/// [`exit::USAGE`] and the core's reason.
pub fn load_any(spec: Option<&str>) -> anyhow::Result<AnyLoaded> {
    let name = spec.unwrap_or("seed");
    if let Some(robot) = description::builtin(name) {
        let description = Description::of(&robot, name);
        return Ok(AnyLoaded { robot: robot.into(), name: name.to_string(), description });
    }
    let (description, robot) =
        AnyRobot::load(Path::new(name)).map_err(|e| exit::coded(exit::USAGE, format!("robot description: {e}")))?;
    Ok(AnyLoaded { robot, name: name.to_string(), description })
}

/// Loads `spec`: a built-in name (`seed`, `seed-literal`) or a TOML description file. A bad file exits
/// with [`exit::USAGE`]; the message names the file, the cable and the key (from cdpr-core).
pub fn load(spec: Option<&str>) -> anyhow::Result<LoadedRobot> {
    let AnyLoaded { robot: any, name, description } = load_any(spec)?;
    let name = name.as_str();
    let usage = |e: String| exit::coded(exit::USAGE, format!("robot description: {e}"));
    let t = any.robot_type();
    let AnyRobot::PlanarPose4(robot) = any else {
        return Err(usage(format!(
            "{name}: the file describes a {} robot with {} cables; this command runs planar-pose robots \
             with 4 cables so far (`run circle`, `mock-bus`, `report`, `simulate circle`, `check circle`, \
             `workspace`, `config` and Python's cdpr.Robot take every supported robot)",
            t.pattern, t.cables
        )));
    };
    let platform = description.platform_model::<PlanarPose, 3>().map_err(|e| usage(e.with_path(name).to_string()))?;
    if platform.is_some_and(|p| p.has_gravity()) {
        return Err(usage(format!(
            "{name}: [platform] gravity_m_s2: the hardware commands do not run a robot under gravity yet \
             (`simulate circle` and `check circle` do); a planar-pose robot with 4 cables runs here on a \
             horizontal table (remove the key)"
        )));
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
    Ok(LoadedRobot { robot, name: name.to_string(), description, sensor, platform })
}
