//! Tension sensing without a force sensor: cable tension from each servo's own load (or current)
//! reading, through a per-servo calibration, and (std) the calibration fit from static holds.
//!
//! The present-load register is PWM duty in 0.1 % (feetech-protocol.md section 8), not torque. For a
//! DC motor behind the gear, duty d, supply V, winding resistance R, torque constant k_t and back-EMF
//! constant k_e (both at the output shaft) give the output torque `tau = k_t (d V - k_e omega) / R`.
//! The winch turns it into tension at the drum radius r, less the gear and drum friction, which opposes
//! the motion: `F = (tau - f sign(omega_in)) / r` (winding in, the motor also overcomes friction; paying
//! out, friction helps it hold). Per servo that is linear in the reading:
//!
//! `F = n (load - back_emf * speed) + offset - friction * sign(winding speed)`,
//!
//! with `n = k_t V / (1000 R r)` newtons per count. Every one of these numbers varies from servo to
//! servo, so [`fit`] estimates n, offset and friction from static holds at known poses, where the
//! robot's statics give the tensions (up to the internal force, which a known applied wrench or the
//! nominal gain fixes).
use crate::Real;
use nalgebra::SVector;

/// Calibration of one servo's tension reading.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LoadCalibration {
    /// Tension per load count (0.1 % duty), N. Its sign maps the servo's load sign to pulling.
    pub newton_per_count: Real,
    /// Tension at zero reading, N.
    pub offset: Real,
    /// Coulomb friction of gear and drum, referred to the cable, N.
    pub friction: Real,
    /// Load counts per servo step/s of speed taken by back-EMF.
    pub back_emf: Real,
    /// Speeds below this (steps/s) count as standing still (no friction term).
    pub still_speed: Real,
    /// +1 if positive servo speed winds the cable in, -1 if it pays out.
    pub winding: Real,
}

/// SM30 figures behind the nominal calibration (feetech-protocol.md section 8, all at 12 V): stall
/// 2.94 N m at 3.8 A gives R = 12 V / 3.8 A = 3.16 ohm; the stall-to-rated slope gives
/// k_t ~ 0.8 N m / A at the output. The nominal calibration uses only the two figures a user has,
/// the stall torque at full duty and the no-load speed: torque is linear in `duty - speed / no-load`.
pub mod sm30 {
    use crate::Real;

    /// Supply voltage, V.
    pub const SUPPLY: Real = 12.0;
    /// Winding resistance, ohm.
    pub const RESISTANCE: Real = 3.16;
    /// Torque constant at the output shaft, N m / A.
    pub const TORQUE_CONSTANT: Real = 0.8;
    /// Stall torque, N m.
    pub const STALL_TORQUE: Real = 2.94;
    /// Rated speed assumed for the SM30 at 12 V, rad/s (45 rpm; the maker publishes no figure).
    pub const MAX_SPEED: Real = 4.7;
}

impl LoadCalibration {
    /// The nominal calibration for an SM30 on a drum of effective radius `radius` (m); `direction` is
    /// the winch's direction (+1: increasing steps pay out).
    pub fn nominal(radius: Real, direction: i32) -> Self {
        // Full duty (1000 counts) at stall gives the stall torque at the drum radius.
        let n = sm30::STALL_TORQUE / (1000.0 * radius);
        // Back-EMF: at the no-load speed the whole duty goes to back-EMF; speed in steps/s.
        let steps_per_rad = 4096.0 / (2.0 * crate::consts::PI);
        let back_emf = 1000.0 / (sm30::MAX_SPEED * steps_per_rad);
        LoadCalibration {
            // Paying out (direction +1) means positive steps unwind: a cable pulling the drum towards
            // paying out is resisted by negative motor effort in the servo's sense.
            newton_per_count: -(direction as Real) * n,
            offset: 0.0,
            friction: 0.0,
            back_emf,
            still_speed: 5.0,
            winding: -(direction as Real),
        }
    }

    /// Tension, N, for a load reading (0.1 % duty, signed) and a speed reading (steps/s, signed).
    pub fn tension(&self, load: i32, speed: i32) -> Real {
        let speed = speed as Real;
        // Back-EMF takes part of the duty in the direction of motion (servo coordinates).
        let effort = load as Real - self.back_emf * speed;
        let moving_in = speed * self.winding;
        let friction = if moving_in.abs() < self.still_speed { 0.0 } else { self.friction * moving_in.signum() };
        self.newton_per_count * effort + self.offset - friction
    }
}

/// The tension sensor of a whole robot: one calibration per cable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TensionSensor<const M: usize> {
    /// Calibrations, by cable.
    pub servos: [LoadCalibration; M],
}

impl<const M: usize> TensionSensor<M> {
    /// Nominal calibrations from the robot's winches.
    pub fn nominal<P: crate::MotionPattern<N>, const N: usize>(robot: &crate::Robot<P, N, M>) -> Self {
        TensionSensor {
            servos: core::array::from_fn(|i| {
                let w = &robot.cable(i).winch;
                LoadCalibration::nominal(w.length_per_rev() / (2.0 * crate::consts::PI * w.gear_ratio), w.direction)
            }),
        }
    }

    /// Tensions, N, from each servo's load and speed readings.
    pub fn tensions(&self, loads: &[i32; M], speeds: &[i32; M]) -> SVector<Real, M> {
        SVector::from_fn(|i, _| self.servos[i].tension(loads[i], speeds[i]))
    }
}

#[cfg(feature = "std")]
pub use fit::{CalibrationError, Hold, fit, fit_motion};

#[cfg(feature = "std")]
mod fit {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    /// One hold: the platform held still (or moved at a steady speed) at a known pose with a known
    /// external wrench, the averaged servo loads and speeds, and the sense of each winch's friction.
    #[derive(Debug, Clone, PartialEq)]
    pub struct Hold<const N: usize, const M: usize> {
        /// Structure matrix at the hold pose.
        pub structure: nalgebra::SMatrix<Real, N, M>,
        /// Known external wrench on the platform, N and N m (0 when nothing is applied).
        pub wrench: SVector<Real, N>,
        /// Averaged load readings, counts.
        pub loads: [Real; M],
        /// +1 if the winch wound in (during a moving hold, or last before a still one), -1 if it paid
        /// out, 0 if unknown or both ways alike.
        pub approach: [Real; M],
        /// Averaged speed readings, steps/s (0 for a still hold): a steady sweep both ways at two
        /// speeds separates the back-EMF, which grows with speed, from the friction, which does not.
        pub speeds: [Real; M],
    }

    /// Why a calibration could not be fitted.
    #[derive(Debug, Clone, PartialEq)]
    pub enum CalibrationError {
        /// Fewer holds than the unknowns need.
        TooFewHolds {
            /// Holds given.
            holds: usize,
            /// Holds needed.
            needed: usize,
        },
        /// The holds do not determine the parameters (e.g. every hold at the same pose).
        Degenerate,
    }

    impl core::fmt::Display for CalibrationError {
        fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            match self {
                CalibrationError::TooFewHolds { holds, needed } => {
                    write!(f, "calibration needs at least {needed} static holds, got {holds}")
                }
                CalibrationError::Degenerate => {
                    write!(f, "the holds do not determine the calibration (poses too alike)")
                }
            }
        }
    }

    impl std::error::Error for CalibrationError {}

    /// Fits gain, offset, friction and back-EMF of every servo by linear least squares on the statics
    /// `A_k F_k + w_k = 0` of all holds. With no applied wrench the statics fix the tensions only up to
    /// a common scale, so the sum of the gains is held at the nominal sum, with weight `1 / prior`
    /// relative to the statics rows (e.g. `prior = 1e-3`); with known wrenches in the holds, a larger
    /// `prior` lets the data decide the scale.
    pub fn fit<const N: usize, const M: usize>(
        holds: &[Hold<N, M>],
        nominal: &TensionSensor<M>,
        prior: Real,
    ) -> Result<TensionSensor<M>, CalibrationError> {
        // Unknowns per servo: n_i, offset_i, friction_i; the loads are taken at rest or averaged over
        // motion both ways (`speeds` are not used here: see [`fit_motion`]).
        const U: usize = 3;
        let unknowns = U * M;
        let needed = unknowns.div_ceil(N).max(2);
        if holds.len() < needed {
            return Err(CalibrationError::TooFewHolds { holds: holds.len(), needed });
        }
        // A winch never approached from one side (loads averaged over motion both ways) has no friction
        // to fit: one more row holds its friction at the nominal value.
        let unseen: [bool; M] = core::array::from_fn(|i| holds.iter().all(|h| h.approach[i] == 0.0));
        let rows = holds.len() * N + 1 + unseen.iter().filter(|u| **u).count();
        let mut a = DMatrix::<Real>::zeros(rows, unknowns);
        let mut b = DVector::<Real>::zeros(rows);
        for (k, h) in holds.iter().enumerate() {
            for r in 0..N {
                let row = k * N + r;
                for i in 0..M {
                    let c = h.structure[(r, i)];
                    a[(row, U * i)] = c * h.loads[i];
                    a[(row, U * i + 1)] = c;
                    a[(row, U * i + 2)] = -c * h.approach[i];
                }
                b[row] = -h.wrench[r];
            }
        }
        // The statics alone admit F = 0 (all gains zero); one heavily weighted row holds the sum of
        // the gains at the nominal sum, which fixes the scale and leaves the ratios to the statics.
        let weight = prior.max(1e-12).recip() * a.iter().fold(0.0 as Real, |m, x| m.max(x.abs())).max(1.0);
        let last = holds.len() * N;
        for i in 0..M {
            a[(last, U * i)] = weight;
        }
        b[last] = weight * nominal.servos.iter().map(|s| s.newton_per_count).sum::<Real>();
        for (row, i) in (last + 1..).zip((0..M).filter(|&i| unseen[i])) {
            a[(row, U * i + 2)] = 1.0;
            b[row] = nominal.servos[i].friction;
        }
        let svd = a.svd(true, true);
        let smax = svd.singular_values.max();
        if svd.singular_values.iter().any(|s| *s < 1e-10 * smax) {
            return Err(CalibrationError::Degenerate);
        }
        let x = svd.solve(&b, 1e-12 * smax).map_err(|_| CalibrationError::Degenerate)?;
        let mut out = *nominal;
        for i in 0..M {
            out.servos[i].newton_per_count = x[U * i];
            out.servos[i].offset = x[U * i + 1];
            out.servos[i].friction = x[U * i + 2];
        }
        Ok(out)
    }

    /// Fits each servo's back-EMF and friction from moving holds (steady sweeps both ways at two or more
    /// speeds), with the gains and offsets of `sensor` (from [`fit`] on still holds) kept: the statics
    /// `A (n load + offset - c speed - friction sense) + w = 0` are linear in `c = n back_emf` and the
    /// friction. Keeping the gains keeps them free of the friction that grows with the motor's torque,
    /// which a constant friction term cannot follow while the drums turn.
    pub fn fit_motion<const N: usize, const M: usize>(
        holds: &[Hold<N, M>],
        sensor: &TensionSensor<M>,
    ) -> Result<TensionSensor<M>, CalibrationError> {
        let needed = (2 * M).div_ceil(N).max(4);
        if holds.len() < needed {
            return Err(CalibrationError::TooFewHolds { holds: holds.len(), needed });
        }
        let mut a = DMatrix::<Real>::zeros(holds.len() * N, 2 * M);
        let mut b = DVector::<Real>::zeros(holds.len() * N);
        for (k, h) in holds.iter().enumerate() {
            for r in 0..N {
                let row = k * N + r;
                let mut still = h.wrench[r];
                for i in 0..M {
                    let c = h.structure[(r, i)];
                    let s = &sensor.servos[i];
                    still += c * (s.newton_per_count * h.loads[i] + s.offset);
                    a[(row, 2 * i)] = c * h.speeds[i];
                    a[(row, 2 * i + 1)] = c * h.approach[i];
                }
                b[row] = still;
            }
        }
        let svd = a.svd(true, true);
        let smax = svd.singular_values.max();
        if !(smax > 0.0) || svd.singular_values.iter().any(|s| *s < 1e-8 * smax) {
            return Err(CalibrationError::Degenerate);
        }
        let x = svd.solve(&b, 1e-12 * smax).map_err(|_| CalibrationError::Degenerate)?;
        let mut out = *sensor;
        for i in 0..M {
            let n = out.servos[i].newton_per_count;
            if n != 0.0 {
                out.servos[i].back_emf = x[2 * i] / n;
            }
            out.servos[i].friction = x[2 * i + 1];
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nominal_gain_follows_the_motor_constants() {
        // 1 count = 0.1 % duty = 1/1000 of the 2.94 N m stall torque over 16.25 mm: 0.181 N.
        let c = LoadCalibration::nominal(0.01625, 1);
        assert!((c.newton_per_count.abs() - 0.181).abs() < 1e-3);
        // A still servo reading -100 counts (paying-out direction resisted) reads +18.1 N.
        assert!((c.tension(-100, 0) - 18.1).abs() < 0.1);
        // At the no-load speed (4.7 rad/s = 3064 steps/s) full duty is all back-EMF: no tension.
        assert!(c.tension(1000, 3064).abs() < 0.1 * 18.1);
    }

    #[test]
    fn friction_opposes_the_winding_direction() {
        let mut c = LoadCalibration::nominal(0.01625, 1);
        c.friction = 0.5;
        c.back_emf = 0.0;
        let still = c.tension(-50, 0);
        // Winding in (winding = -1 for direction +1, so negative speed): the motor also fights friction,
        // so the same effort means 0.5 N less tension; paying out, 0.5 N more.
        assert!((c.tension(-50, -100) - (still - 0.5)).abs() < 1e-12);
        assert!((c.tension(-50, 100) - (still + 0.5)).abs() < 1e-12);
    }

    #[test]
    fn moving_holds_give_back_the_back_emf_and_the_friction() {
        // Servos with a known calibration (gains and offsets as a still-hold fit found them), back-EMF
        // 4 % above nominal and 0.6 N of friction; sweeps both ways along x and y at 10 and 25 mm/s
        // through one pose, where the statics balance no external wrench. The loads each servo then
        // reports follow the calibration model exactly, so the fit must return its parameters to 1e-9
        // (only rounding: the statics are exact and the problem is well posed with two speeds).
        let robot = crate::seed::robot();
        let nominal = TensionSensor::nominal(&robot);
        let mut truth = nominal;
        for s in truth.servos.iter_mut() {
            s.back_emf *= 1.04;
            s.friction = 0.6;
        }
        let pose = crate::seed::circle_pose(1.0);
        let kin = crate::kinematics::inverse(&robot, &pose).unwrap();
        let f = crate::tension::exact(
            &kin.structure,
            &SVector::zeros(),
            robot.limits(),
            crate::tension::Choice::ClampedClosedForm,
        )
        .unwrap()
        .tensions;
        let mut holds = std::vec::Vec::new();
        for speed in [0.01, 0.025] {
            for dir in [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]] {
                let v = SVector::from([speed * dir[0], speed * dir[1], 0.0]);
                let cable_speed = kin.cable_speeds::<crate::PlanarPose>(&v);
                let mut loads = [0.0; 4];
                let mut speeds = [0.0; 4];
                let mut approach = [0.0; 4];
                for i in 0..4 {
                    let c = &truth.servos[i];
                    speeds[i] = robot.cable(i).winch.motor_speed(cable_speed[i]);
                    let moving_in = speeds[i] * c.winding;
                    approach[i] = moving_in.signum();
                    // Invert F = n (load - b speed) + offset - friction sense for the load.
                    loads[i] =
                        (f[i] - c.offset + c.friction * approach[i]) / c.newton_per_count + c.back_emf * speeds[i];
                }
                holds.push(Hold { structure: kin.structure, wrench: SVector::zeros(), loads, approach, speeds });
            }
        }
        let fitted = fit_motion(&holds, &nominal).unwrap();
        for i in 0..4 {
            let (a, b) = (fitted.servos[i], truth.servos[i]);
            assert!((a.back_emf / b.back_emf - 1.0).abs() < 1e-9, "servo {i}: {} vs {}", a.back_emf, b.back_emf);
            assert!((a.friction - b.friction).abs() < 1e-9, "servo {i}: {} vs {}", a.friction, b.friction);
        }
        // Too few sweeps: a typed error, not a guess.
        assert!(fit_motion(&holds[..2], &nominal).is_err());
    }
}
