//! The winch: the exact map between cable length and multi-turn servo steps, both ways.
//!
//! The seed's drum rides on a fixed lead screw (Fig. 2): each revolution it turns once and advances one
//! pitch, so the exit point stays fixed and the wound length is exactly proportional to the angle,
//! `dL = theta * sqrt(r^2 + (p / 2 pi)^2)` with `r = (d_drum + d_cable) / 2` (cdpr-math.md section 8).
#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    reason = "`!(x > y)` is also true for NaN: that is how these checks refuse NaN, and why they are written so"
)]

use crate::Real;
use crate::consts::PI;

use crate::error::{CoreError, ModelError};
use crate::math::sqrt;

/// Largest magnitude of a multi-turn position in the SMS/STS registers (sign-magnitude, bit 15).
pub const MAX_STEPS: i32 = 32767;

/// One cable's winch: drum, lead screw, servo resolution, wiring direction and zero.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Winch {
    /// Drum diameter at the groove bottom, m.
    pub drum_diameter: Real,
    /// Cable diameter, m; the cable's centre line winds at radius (drum + cable) / 2.
    pub cable_diameter: Real,
    /// Lead-screw pitch, m per drum revolution.
    pub pitch: Real,
    /// Servo steps per servo revolution (4096 for the SM30's magnetic encoder).
    pub steps_per_rev: u32,
    /// Servo revolutions per drum revolution (1 for a drum on the servo horn).
    pub gear_ratio: Real,
    /// +1 if increasing steps pay cable out (lengthen it), -1 if they wind it in.
    pub direction: i32,
    /// Servo reading, steps, at which the cable has `reference_length`.
    pub zero_offset: i32,
    /// Cable length, m, at `zero_offset` steps; homing sets it.
    pub reference_length: Real,
}

impl Winch {
    /// Cable length wound per drum revolution, m (helix length, not just the circumference).
    pub fn length_per_rev(&self) -> Real {
        let r = 0.5 * (self.drum_diameter + self.cable_diameter);
        let lead = self.pitch / (2.0 * PI);
        2.0 * PI * sqrt(r * r + lead * lead)
    }

    /// Cable length per servo step, m.
    pub fn length_per_step(&self) -> Real {
        self.length_per_rev() / (self.steps_per_rev as Real * self.gear_ratio)
    }

    /// Servo speed, steps/s (signed), for a cable speed `cable_speed` in m/s (positive: paying out).
    pub fn motor_speed(&self, cable_speed: Real) -> Real {
        self.direction as Real * cable_speed / self.length_per_step()
    }

    /// Servo steps (not rounded) for a cable length `length` in m.
    pub fn steps_exact(&self, length: Real) -> Real {
        self.steps_exact_at(length, self.length_per_step())
    }

    /// Servo goal in whole steps for a cable length, or an error if it leaves the multi-turn range.
    /// The quantisation error is at most half a step (`length_per_step() / 2`).
    pub fn steps(&self, cable: usize, length: Real) -> Result<i32, CoreError> {
        self.steps_at(cable, length, self.length_per_step())
    }

    /// Cable length, m, for a servo reading in steps.
    pub fn length(&self, steps: i32) -> Real {
        self.length_exact(steps as Real)
    }

    /// Cable length, m, for a (possibly fractional) step count.
    pub fn length_exact(&self, steps: Real) -> Real {
        self.length_at(steps, self.length_per_step())
    }

    /// [`Self::steps_exact`] for this winch's `length_per_step` computed beforehand: the robot keeps
    /// it per cable ([`crate::Robot::winch_steps`]), because its square root and division cost ~2 000
    /// cycles a call on the ATmega2560, eight calls a control cycle.
    pub fn steps_exact_at(&self, length: Real, length_per_step: Real) -> Real {
        self.zero_offset as Real + self.direction as Real * (length - self.reference_length) / length_per_step
    }

    /// [`Self::steps`] for a `length_per_step` computed beforehand (see [`Self::steps_exact_at`]).
    pub fn steps_at(&self, cable: usize, length: Real, length_per_step: Real) -> Result<i32, CoreError> {
        if !length.is_finite() {
            return Err(CoreError::NotFinite { what: "cable length" });
        }
        let s = crate::math::round(self.steps_exact_at(length, length_per_step));
        if s.abs() > MAX_STEPS as Real {
            return Err(CoreError::StepsOutOfRange { cable, steps: s });
        }
        Ok(s as i32)
    }

    /// [`Self::length_exact`] for a `length_per_step` computed beforehand (see [`Self::steps_exact_at`]).
    pub fn length_at(&self, steps: Real, length_per_step: Real) -> Real {
        self.reference_length + self.direction as Real * (steps - self.zero_offset as Real) * length_per_step
    }

    /// Checks the winch parameters of cable `cable` and that lengths in `[l_min, l_max]` fit the
    /// servo's multi-turn range.
    pub fn validate(&self, cable: usize, l_min: Real, l_max: Real) -> Result<(), ModelError> {
        let c = Some(cable);
        for (field, v) in [
            ("drum_diameter", self.drum_diameter),
            ("cable_diameter", self.cable_diameter),
            ("pitch", self.pitch),
            ("gear_ratio", self.gear_ratio),
            ("reference_length", self.reference_length),
        ] {
            if !v.is_finite() {
                return Err(ModelError::NotFinite { cable: c, field });
            }
        }
        for (field, v, unit) in [
            ("drum_diameter", self.drum_diameter * 1e3, "mm"),
            ("gear_ratio", self.gear_ratio, ""),
            ("steps_per_rev", self.steps_per_rev as Real, ""),
        ] {
            if !(v > 0.0) {
                return Err(ModelError::NotPositive { cable: c, field, value: v, unit });
            }
        }
        for (field, v) in [("cable_diameter", self.cable_diameter), ("pitch", self.pitch)] {
            if v < 0.0 {
                return Err(ModelError::NotPositive { cable: c, field, value: v * 1e3, unit: "mm" });
            }
        }
        if self.direction != 1 && self.direction != -1 {
            return Err(ModelError::Direction { cable, value: self.direction });
        }
        for l in [l_min, l_max] {
            let s = self.steps_exact(l);
            if s.abs() > MAX_STEPS as Real {
                return Err(ModelError::StepRange { cable, needed: s, limit: MAX_STEPS });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drum(d: Real, p: Real) -> Winch {
        Winch {
            drum_diameter: d,
            cable_diameter: 0.0,
            pitch: p,
            steps_per_rev: 4096,
            gear_ratio: 1.0,
            direction: 1,
            zero_offset: 100,
            reference_length: 1.0,
        }
    }

    #[test]
    fn helix_length_per_turn_matches_the_reference() {
        // cdpr-math.md section 8: d = 40 mm, p = 2 mm gives 125.680 mm per turn (vs 125.664 flat).
        let w = drum(0.040, 0.002);
        assert!((w.length_per_rev() * 1e3 - 125.680).abs() < 5e-4); // the reference prints 3 decimals
    }

    #[test]
    fn steps_and_lengths_invert_each_other() {
        let mut w = drum(0.032, 0.001);
        for dir in [1, -1] {
            w.direction = dir;
            for s in [-30000, -1, 0, 100, 4096, 30000] {
                let l = w.length(s);
                assert_eq!(w.steps(0, l).unwrap(), s);
                // Exact inverse up to rounding of Real arithmetic (~1e-16 relative).
                assert!((w.steps_exact(l) - s as Real).abs() < 1e-9);
            }
        }
        w.direction = 1;
        // One drum revolution is 4096 steps and one helix length (to Real rounding of metre values).
        assert!((w.length(4196) - w.length(100) - w.length_per_rev()).abs() < 1e-14);
    }

    #[test]
    fn out_of_range_lengths_are_errors() {
        let w = drum(0.032, 0.001);
        assert!(matches!(w.steps(2, 10.0), Err(CoreError::StepsOutOfRange { cable: 2, .. })));
        assert!(matches!(w.steps(0, Real::NAN), Err(CoreError::NotFinite { .. })));
        assert!(matches!(w.validate(1, 0.2, 9.0), Err(ModelError::StepRange { cable: 1, .. })));
    }
}
