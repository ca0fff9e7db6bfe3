//! The simulated plant's options (`run --mock`, `mock-bus`, `simulate`, the calibrations with `--mock`).

use cdpr_sim::PlantConfig;
use clap::{Args, ValueEnum};

/// The simulated plant's options.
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
