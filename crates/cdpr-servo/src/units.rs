//! Unit conversions of register values (ref §3 "Encodings and units"). Pure arithmetic, `no_std`.

use core::f64::consts::TAU;

/// Steps per revolution of the 12-bit magnetic encoder (360°/4096 = 0.0879° per step).
pub const STEPS_PER_REV: f64 = 4096.0;
/// Present current unit: 6.5 mA per count (motor phase current, ref §3, §8).
pub const CURRENT_AMPS_PER_COUNT: f64 = 0.0065;
/// Speed unit when phase bit 2 is 0: 0.732 RPM per count (ref §3 phase table; **uncertain**, the SDKs
/// treat the value as steps/s).
pub const SPEED_RPM_PER_COUNT: f64 = 0.732;

/// Rounds half away from zero without `std` (`f64::round` is not in `core`), saturating at the i32 range.
fn round_i32(x: f64) -> i32 {
    if x.is_nan() {
        return 0;
    }
    let r = if x >= 0.0 { x + 0.5 } else { x - 0.5 };
    r as i32 // `as` saturates
}

/// Position steps to radians (multi-turn steps give multi-turn radians).
pub fn steps_to_rad(steps: i32) -> f64 {
    f64::from(steps) * TAU / STEPS_PER_REV
}

/// Radians to the nearest position step.
pub fn rad_to_steps(rad: f64) -> i32 {
    round_i32(rad * STEPS_PER_REV / TAU)
}

/// Speed register value read as steps/s (the SDK convention, FT-PROTO ex. 4) to rad/s.
pub fn speed_steps_to_rad_s(steps_per_s: i32) -> f64 {
    steps_to_rad(steps_per_s)
}

/// rad/s to the speed register value in steps/s.
pub fn rad_s_to_speed_steps(rad_s: f64) -> i32 {
    rad_to_steps(rad_s)
}

/// Speed register value in 0.732 RPM units (phase bit 2 = 0 per the memory table) to rad/s.
pub fn speed_counts_to_rad_s_rpm_unit(counts: i32) -> f64 {
    f64::from(counts) * SPEED_RPM_PER_COUNT * TAU / 60.0
}

/// Load register (0.1 % of PWM duty, ±1000) to a duty fraction −1…1. Duty, not torque (ref §8).
pub fn load_to_duty(load: i32) -> f64 {
    f64::from(load) / 1000.0
}

/// Duty fraction to the load/PWM register unit (0.1 %), clamped to ±1000.
pub fn duty_to_load(duty: f64) -> i32 {
    round_i32(duty * 1000.0).clamp(-1000, 1000)
}

/// Current register (6.5 mA counts) to amperes.
pub fn current_to_amps(counts: i32) -> f64 {
    f64::from(counts) * CURRENT_AMPS_PER_COUNT
}

/// Amperes to current counts (6.5 mA).
pub fn amps_to_current(amps: f64) -> i32 {
    round_i32(amps / CURRENT_AMPS_PER_COUNT)
}

/// Voltage register (0.1 V) to volts.
pub fn voltage_to_volts(raw: u8) -> f64 {
    f64::from(raw) / 10.0
}

/// Volts to the voltage register (0.1 V), clamped to 0–255.
pub fn volts_to_voltage(volts: f64) -> u8 {
    round_i32(volts * 10.0).clamp(0, 255) as u8
}

/// Temperature register to °C (the register is already in °C).
pub fn temperature_to_celsius(raw: u8) -> f64 {
    f64::from(raw)
}

/// Acceleration register (100 steps/s² per count) to rad/s².
pub fn acceleration_to_rad_s2(raw: u8) -> f64 {
    steps_to_rad(i32::from(raw) * 100)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_revolution_is_4096_steps() {
        assert_eq!(rad_to_steps(TAU), 4096);
        assert_eq!(rad_to_steps(-TAU / 2.0), -2048);
        // 0.0879° per step (ref §3): exact within float rounding of one multiplication.
        assert!((steps_to_rad(1).to_degrees() - 360.0 / 4096.0).abs() < 1e-12);
    }

    #[test]
    fn electrical_units() {
        assert_eq!(amps_to_current(0.0065 * 20.0), 20);
        assert!((current_to_amps(20) - 0.13).abs() < 1e-12); // float rounding only
        assert_eq!(volts_to_voltage(12.1), 121);
        assert_eq!(duty_to_load(-0.05), -50);
        assert_eq!(duty_to_load(3.0), 1000);
    }
}
