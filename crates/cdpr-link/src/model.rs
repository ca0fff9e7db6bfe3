//! The robot as it travels to the firmware: one cable per message, one servo calibration per message.
//!
//! These mirror `cdpr_core::{Cable, Pulley, Winch}` and `cdpr_core::sensing::LoadCalibration` field for
//! field, with the same names and SI units, in `f32` (the firmware runs the core in single precision).
//! They are plain data: the firmware validates the assembled robot with the core's own checks at
//! [`crate::ToFirmware::Commit`].

use serde::{Deserialize, Serialize};

/// A swivelling exit pulley (`cdpr_core::Pulley`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pulley {
    /// Pulley radius, m.
    pub radius: f32,
    /// Orientation of the pulley frame in the world, a 3x3 rotation in column-major order (nalgebra's
    /// storage order: `frame[3 * c + r]` is row r of column c); column 2 is the swivel axis.
    pub frame: [f32; 9],
}

/// One cable's winch (`cdpr_core::Winch`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Winch {
    /// Drum diameter at the groove bottom, m.
    pub drum_diameter: f32,
    /// Cable diameter, m.
    pub cable_diameter: f32,
    /// Lead-screw pitch, m per drum revolution.
    pub pitch: f32,
    /// Servo steps per servo revolution (4096 for the SM30).
    pub steps_per_rev: u32,
    /// Servo revolutions per drum revolution.
    pub gear_ratio: f32,
    /// +1 if increasing steps pay cable out, -1 if they wind it in.
    pub direction: i32,
    /// Servo reading, steps, at which the cable has `reference_length`.
    pub zero_offset: i32,
    /// Cable length, m, at `zero_offset` steps.
    pub reference_length: f32,
}

/// One cable (`cdpr_core::Cable`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Cable {
    /// Anchor a_i on the frame, world frame, m.
    pub anchor: [f32; 3],
    /// Attachment b_i on the platform, platform frame, m.
    pub attachment: [f32; 3],
    /// Optional swivelling exit pulley.
    pub pulley: Option<Pulley>,
    /// Smallest allowed tension, N.
    pub f_min: f32,
    /// Largest allowed tension, N.
    pub f_max: f32,
    /// Shortest allowed length, m.
    pub length_min: f32,
    /// Longest allowed length, m.
    pub length_max: f32,
    /// Axial stiffness EA, N.
    pub ea: f32,
    /// The winch that winds this cable.
    pub winch: Winch,
}

/// Calibration of one servo's tension reading (`cdpr_core::sensing::LoadCalibration`):
/// `F = newton_per_count (load - back_emf speed) + offset - friction sign(winding speed)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoadCalibration {
    /// Tension per load count (0.1 % duty), N.
    pub newton_per_count: f32,
    /// Tension at zero reading, N.
    pub offset: f32,
    /// Coulomb friction of gear and drum, referred to the cable, N.
    pub friction: f32,
    /// Load counts per servo step/s of speed taken by back-EMF.
    pub back_emf: f32,
    /// Speeds below this (steps/s) count as standing still.
    pub still_speed: f32,
    /// +1 if positive servo speed winds the cable in, -1 if it pays out.
    pub winding: f32,
}
