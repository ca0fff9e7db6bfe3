//! Cable tensions from the servos' own feedback (load and speed), for the hybrid controller and the
//! slack / over-tension supervision: `cdpr_core::sensing::TensionSensor` with the nominal calibration
//! from the robot's winches (no per-servo calibration yet; the simulator's servos carry +-3 % gain and
//! +-0.2 N offset errors that this does not know).

use cdpr_core::SeedRobot;
use cdpr_core::nalgebra::SVector;
use cdpr_core::sensing::TensionSensor;
use cdpr_servo::Feedback;

/// Tension estimator for the four cables.
pub struct Sensor(TensionSensor<4>);

impl Sensor {
    /// The nominal estimator for `robot`.
    pub fn new(robot: &SeedRobot) -> Sensor {
        Sensor(TensionSensor::nominal(robot))
    }

    /// Tensions, N, from one cycle's feedback, or `None` when no estimate is available.
    pub fn estimate(&self, feedback: &[Feedback; 4]) -> Option<SVector<f64, 4>> {
        let loads = feedback.each_ref().map(|f| f.load);
        let speeds = feedback.each_ref().map(|f| f.speed);
        let t = self.0.tensions(&loads, &speeds);
        t.iter().all(|x| x.is_finite()).then_some(t)
    }
}
