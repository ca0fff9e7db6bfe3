//! Cable tensions from the servos' own feedback (load, current, speed), for the hybrid controller and
//! the slack / over-tension supervision. The one place to switch to `cdpr_core::sensing` when it lands;
//! until then no estimate is made (`None`): the hybrid controller then runs as tension optimisation
//! without feedback, and tension supervision is off (the summary reports `tension_estimated_n: null`).

use cdpr_core::SeedRobot;
use cdpr_core::nalgebra::SVector;
use cdpr_servo::Feedback;

/// Tension estimator for the four cables.
pub struct Sensor {
    _private: (),
}

impl Sensor {
    /// The nominal estimator for `robot`.
    pub fn new(_robot: &SeedRobot) -> Sensor {
        Sensor { _private: () }
    }

    /// Tensions, N, from one cycle's feedback, or `None` when no estimate is available.
    pub fn estimate(&self, _feedback: &[Feedback; 4]) -> Option<SVector<f64, 4>> {
        None
    }
}
