//! Robot description files (std): TOML through serde, units in the key names, unknown keys rejected.
//!
//! ```toml
//! name = "seed"
//! pattern = "planar-pose"          # planar-pose | planar-point | spatial-point | spatial-pose
//!
//! [defaults]                       # every [[cable]] takes these unless it sets the key itself
//! f_min_n = 1.0
//! f_max_n = 20.0
//! length_min_mm = 250.0
//! length_max_mm = 1850.0
//! ea_n = 10000.0
//! [defaults.winch]
//! drum_diameter_mm = 32.0
//! cable_diameter_mm = 0.5
//! pitch_mm = 1.0
//! steps_per_rev = 4096
//! gear_ratio = 1.0
//! direction = 1                    # +1: increasing steps pay cable out
//! # Every winch key is required, per cable or here, except cable_diameter_mm (0: wound on the drum's
//! # own radius).
//! zero_offset_steps = 0
//! reference_length_mm = 1050.0
//!
//! [[cable]]
//! anchor_mm = [590.0, -670.0]      # x, y (planar) or x, y, z
//! attachment_mm = [50.0, 50.0]
//! pulley = { radius_mm = 15.0, axis = [0.0, 0.0, 1.0] }   # optional swivelling exit pulley
//! # optional, written by `cdpr-cli calibrate load`: the servo's load reading to tension
//! load = { newton_per_count = -0.181, offset_n = 0.05, friction_n = 0.2, back_emf_counts_per_step_s = 0.326 }
//!
//! [platform]                       # optional: what the controller takes the platform to weigh
//! mass_kg = 0.1
//! inertia_kg_m2 = 0.000167         # planar pose: about the normal; spatial pose: [Ixx, Iyy, Izz]
//!                                  # (principal, platform frame) or a 3x3; point patterns: none
//! # center_of_mass_mm = [0.0, 0.0] # platform frame; default the origin
//! # gravity_m_s2 = [0.0, -9.81]    # [gx, gy] (planar) or [gx, gy, gz]; absent: a horizontal table
//!
//! [frame]                          # optional: the working box where the anchors do not span it
//! min_mm = [-600.0, -800.0]        # (a wall plotter's two anchors lie on one line)
//! max_mm = [600.0, 0.0]
//!
//! [calibration]                    # optional, written by `cdpr-cli calibrate`: how and when
//! geometry = { method = "sheet 3x3", date = "2026-12-15", residual_rms_mm = [0.02, 0.03, 0.02, 0.02] }
//! load = { method = "static holds with 0.5 kg", date = "2026-12-15" }
//! ```
//! Files use mm because the unit is written in every key; the model is SI.

use std::fmt;
use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::ModelError;
use crate::pattern::MotionPattern;
use crate::platform::Platform;
use crate::pulley::Pulley;
use crate::robot::{Cable, Layout, Robot};
use crate::winch::Winch;

/// What went wrong reading or building a robot description. The message names the file (when read
/// from one), the cable (counted from 1) and the key.
#[derive(Debug, Clone, PartialEq)]
pub enum DescriptionError {
    /// The file could not be read.
    Io {
        /// The file.
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// TOML syntax, a wrong type, or an unknown key (toml's message names the key and line).
    Parse {
        /// The file, if any.
        path: Option<String>,
        /// toml's message.
        message: String,
    },
    /// A key is set neither on the cable nor in `[defaults]`.
    Missing {
        /// The file, if any.
        path: Option<String>,
        /// Cable index, 0-based.
        cable: usize,
        /// The key.
        key: &'static str,
    },
    /// A point has the wrong number of coordinates.
    Dimension {
        /// The file, if any.
        path: Option<String>,
        /// Cable index, 0-based.
        cable: usize,
        /// The key.
        key: &'static str,
        /// Coordinates given.
        found: usize,
    },
    /// The file describes another motion pattern or number of cables than the caller builds.
    Shape {
        /// The file, if any.
        path: Option<String>,
        /// What the caller builds, e.g. "planar-pose with 4 cables".
        expected: String,
        /// What the file has.
        found: String,
    },
    /// A value outside the platform's or frame's keys' range, or of the wrong shape for the pattern.
    Invalid {
        /// The file, if any.
        path: Option<String>,
        /// The key, e.g. `platform.gravity_m_s2`.
        key: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// The values are read but do not make a valid robot.
    Model {
        /// The file, if any.
        path: Option<String>,
        /// The model's complaint.
        error: ModelError,
    },
}

impl DescriptionError {
    /// The same error naming file `p`.
    pub fn with_path(mut self, p: &str) -> Self {
        match &mut self {
            DescriptionError::Io { .. } => {}
            DescriptionError::Parse { path, .. }
            | DescriptionError::Missing { path, .. }
            | DescriptionError::Dimension { path, .. }
            | DescriptionError::Shape { path, .. }
            | DescriptionError::Invalid { path, .. }
            | DescriptionError::Model { path, .. } => *path = Some(p.to_string()),
        }
        self
    }
}

impl fmt::Display for DescriptionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let at = |f: &mut fmt::Formatter<'_>, p: &Option<String>| match p {
            Some(p) => write!(f, "{p}: "),
            None => Ok(()),
        };
        match self {
            DescriptionError::Io { path, message } => write!(f, "{path}: {message}"),
            DescriptionError::Parse { path, message } => {
                at(f, path)?;
                write!(f, "{}", message.trim_end())
            }
            DescriptionError::Missing { path, cable, key } => {
                at(f, path)?;
                match key.strip_prefix("winch.") {
                    Some(field) => write!(
                        f,
                        "cable {}: winch field `{field}` missing (give it per cable or in [defaults.winch])",
                        cable + 1
                    ),
                    None => {
                        write!(f, "cable {}: {key} is missing (set it in the [[cable]] or in [defaults])", cable + 1)
                    }
                }
            }
            DescriptionError::Dimension { path, cable, key, found } => {
                at(f, path)?;
                write!(f, "cable {}: {key} has {found} coordinates; expected 2 (x, y) or 3 (x, y, z)", cable + 1)
            }
            DescriptionError::Shape { path, expected, found } => {
                at(f, path)?;
                write!(f, "the file describes {found}, but {expected} is needed")
            }
            DescriptionError::Invalid { path, key, message } => {
                at(f, path)?;
                write!(f, "{key}: {message}")
            }
            DescriptionError::Model { path, error } => {
                at(f, path)?;
                write!(f, "{error}")
            }
        }
    }
}

impl std::error::Error for DescriptionError {}

/// A parsed robot description (the file's content, before validation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Description {
    /// A name for logs and plots.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Motion pattern name.
    pub pattern: String,
    /// Values every cable takes unless it sets them.
    #[serde(default)]
    pub defaults: CableDescription,
    /// The cables, in order.
    #[serde(rename = "cable")]
    pub cables: Vec<CableDescription>,
    /// The platform's mass and inertia as the controller takes them, and gravity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub platform: Option<PlatformDescription>,
    /// The working box, where the anchors do not span it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frame: Option<FrameDescription>,
    /// How the geometry and the load sensing were calibrated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<CalibrationDescription>,
}

/// The platform as the controller takes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformDescription {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Rotational inertia about the centre of mass, kg m^2: about the normal (planar pose), principal
    /// or full in the platform frame (spatial pose); none for point patterns.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia_kg_m2: Option<InertiaDescription>,
    /// Centre of mass in the platform frame, mm; the origin if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center_of_mass_mm: Option<Vec<f64>>,
    /// Gravity in the world frame, m/s^2: `[gx, gy]` for planar patterns (its component in the plane),
    /// `[gx, gy, gz]` for spatial ones; absent for a horizontal table.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity_m_s2: Option<Vec<f64>>,
}

/// `inertia_kg_m2`: a number (about the planar platform's normal), three principal moments, or a 3x3.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum InertiaDescription {
    /// About the normal of a planar platform.
    Scalar(f64),
    /// `[Ixx, Iyy, Izz]`, principal axes along the platform frame's.
    Principal([f64; 3]),
    /// A full symmetric 3x3 in the platform frame.
    Full([[f64; 3]; 3]),
}

/// The `[frame]` table: the box the platform works in, mm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameDescription {
    /// Lower corner, `[x, y]` or `[x, y, z]`, mm.
    pub min_mm: Vec<f64>,
    /// Upper corner, mm.
    pub max_mm: Vec<f64>,
}

/// One servo's load calibration (`cdpr_core::sensing::LoadCalibration`; the speed threshold and the
/// winding sense follow from the winch).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadDescription {
    /// Tension per load count (0.1 % duty), N; its sign maps the servo's load sign to pulling.
    pub newton_per_count: f64,
    /// Tension at zero reading, N.
    pub offset_n: f64,
    /// Coulomb friction of gear and drum referred to the cable, N.
    pub friction_n: f64,
    /// Load counts per servo step/s taken by back-EMF.
    pub back_emf_counts_per_step_s: f64,
}

/// A record of one calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationRecord {
    /// How it was done (e.g. `sheet 3x3`, `self 50`, `static holds with 0.5 kg`).
    pub method: String,
    /// When (ISO 8601 date, UTC).
    pub date: String,
    /// Per-cable residual RMS of the fit, mm (geometry).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub residual_rms_mm: Option<Vec<f64>>,
    /// Largest error on known points left out of the fit, mm (geometry).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub holdout_error_mm: Option<f64>,
    /// Samples used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub samples: Option<usize>,
}

/// The `[calibration]` table.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationDescription {
    /// The geometry calibration.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub geometry: Option<CalibrationRecord>,
    /// The load calibration.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load: Option<CalibrationRecord>,
}

/// One cable's keys; all optional so that `[defaults]` can supply them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct CableDescription {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub anchor_mm: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attachment_mm: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_min_n: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub f_max_n: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_min_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_max_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ea_n: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pulley: Option<PulleyDescription>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub winch: Option<WinchDescription>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load: Option<LoadDescription>,
}

/// A swivelling exit pulley.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PulleyDescription {
    /// Pulley radius, mm.
    pub radius_mm: f64,
    /// Swivel axis (any length), pointing along the incoming cable away from the winch.
    pub axis: [f64; 3],
}

/// Winch keys; all optional so that `[defaults.winch]` can supply them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct WinchDescription {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drum_diameter_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cable_diameter_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pitch_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps_per_rev: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gear_ratio: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction: Option<i32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zero_offset_steps: Option<i32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_length_mm: Option<f64>,
}

impl Description {
    /// Parses TOML text.
    pub fn from_toml(text: &str) -> Result<Self, DescriptionError> {
        toml::from_str(text).map_err(|e| DescriptionError::Parse { path: None, message: e.to_string() })
    }

    /// Reads and parses a file; errors carry its path.
    pub fn from_path(path: &Path) -> Result<Self, DescriptionError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| DescriptionError::Io { path: p.clone(), message: e.to_string() })?;
        Self::from_toml(&text).map_err(|e| e.with_path(&p))
    }

    /// The TOML text of this description.
    pub fn to_toml(&self) -> String {
        // Serialising plain data with string keys cannot fail.
        toml::to_string(self).unwrap_or_default()
    }

    /// Builds and validates the robot for motion pattern `P` with `M` cables.
    pub fn build<P: MotionPattern<N>, const N: usize, const M: usize>(
        &self,
    ) -> Result<Robot<P, N, M>, DescriptionError> {
        if self.pattern != P::NAME || self.cables.len() != M {
            return Err(DescriptionError::Shape {
                path: None,
                expected: format!("{} with {M} cables", P::NAME),
                found: format!("{} with {} cables", self.pattern, self.cables.len()),
            });
        }
        let mut cables = Vec::with_capacity(M);
        for (i, c) in self.cables.iter().enumerate() {
            cables.push(self.cable(i, c)?);
        }
        let cables: [Cable; M] = cables.try_into().map_err(|_| DescriptionError::Shape {
            path: None,
            expected: format!("{M} cables"),
            found: format!("{} cables", self.cables.len()),
        })?;
        let layout = self.layout::<P, N>()?;
        Robot::with_layout(cables, &layout).map_err(|error| DescriptionError::Model { path: None, error })
    }

    /// The frame box (`[frame]`) and whether gravity holds the platform (`[platform] gravity_m_s2`).
    pub fn layout<P: MotionPattern<N>, const N: usize>(&self) -> Result<Layout, DescriptionError> {
        let frame = match &self.frame {
            None => None,
            Some(f) => {
                let lo = vector::<P, N>(&f.min_mm, "frame.min_mm", 1e-3)?;
                let hi = vector::<P, N>(&f.max_mm, "frame.max_mm", 1e-3)?;
                Some((lo, hi))
            }
        };
        let suspended = self.platform_model::<P, N>()?.is_some_and(|p| p.has_gravity());
        Ok(Layout { frame, suspended })
    }

    /// The platform the file describes (`[platform]`), SI, checked against the pattern: mass positive,
    /// gravity and centre of mass with the pattern's coordinates, inertia only where the platform
    /// turns and then required.
    pub fn platform_model<P: MotionPattern<N>, const N: usize>(&self) -> Result<Option<Platform>, DescriptionError> {
        let Some(p) = &self.platform else { return Ok(None) };
        let invalid = |key, message: String| DescriptionError::Invalid { path: None, key, message };
        if !(p.mass_kg > 0.0 && p.mass_kg.is_finite()) {
            return Err(invalid("platform.mass_kg", format!("{} kg must be positive and finite", p.mass_kg)));
        }
        let gravity = match &p.gravity_m_s2 {
            None => Vector3::zeros(),
            Some(g) => vector::<P, N>(g, "platform.gravity_m_s2", 1.0)?,
        };
        let center_of_mass = match &p.center_of_mass_mm {
            None => Vector3::zeros(),
            Some(c) => vector::<P, N>(c, "platform.center_of_mass_mm", 1e-3)?,
        };
        let turns = P::AXES.iter().any(|&a| a >= 3);
        let inertia = match (&p.inertia_kg_m2, turns, P::PLANAR) {
            (None, false, _) => Matrix3::zeros(),
            (Some(_), false, _) => {
                return Err(invalid(
                    "platform.inertia_kg_m2",
                    format!("a {} platform does not turn: give mass_kg only", P::NAME),
                ));
            }
            (None, true, true) => {
                return Err(invalid("platform.inertia_kg_m2", "missing: the inertia about the normal, kg m^2".into()));
            }
            (None, true, false) => {
                return Err(invalid(
                    "platform.inertia_kg_m2",
                    "missing: [Ixx, Iyy, Izz] (principal, platform frame) or a 3x3, kg m^2".into(),
                ));
            }
            (Some(InertiaDescription::Scalar(i)), true, true) => Matrix3::from_diagonal(&Vector3::new(*i, *i, *i)),
            (Some(InertiaDescription::Principal(d)), true, false) => Matrix3::from_diagonal(&Vector3::from(*d)),
            (Some(InertiaDescription::Full(rows)), true, false) => Matrix3::from_fn(|i, j| rows[i][j]),
            (Some(_), true, true) => {
                return Err(invalid(
                    "platform.inertia_kg_m2",
                    "a planar platform takes one number, about its normal".into(),
                ));
            }
            (Some(InertiaDescription::Scalar(_)), true, false) => {
                return Err(invalid(
                    "platform.inertia_kg_m2",
                    "a spatial platform takes [Ixx, Iyy, Izz] or a 3x3, not one number".into(),
                ));
            }
        };
        if turns {
            let symmetric = (inertia - inertia.transpose()).abs().max() <= 1e-12 * inertia.abs().max();
            // Positive definite: its Cholesky factor exists. (For a planar platform only the normal's
            // moment is used, the diagonal repeats it.)
            if !inertia.iter().all(|x| x.is_finite()) || !symmetric || inertia.cholesky().is_none() {
                return Err(invalid(
                    "platform.inertia_kg_m2",
                    "must be finite, symmetric and positive definite (every moment positive)".into(),
                ));
            }
        }
        Ok(Some(Platform { mass: p.mass_kg, inertia, center_of_mass, gravity }))
    }

    /// Reads a file and builds the robot; every error names the file.
    pub fn load<P: MotionPattern<N>, const N: usize, const M: usize>(
        path: &Path,
    ) -> Result<Robot<P, N, M>, DescriptionError> {
        Self::read(path).map(|(_, robot)| robot)
    }

    /// Reads a file once and returns both the description (with what the robot model does not hold:
    /// load calibrations, platform, calibration records) and the robot; every error names the file.
    pub fn read<P: MotionPattern<N>, const N: usize, const M: usize>(
        path: &Path,
    ) -> Result<(Self, Robot<P, N, M>), DescriptionError> {
        let p = path.display().to_string();
        let d = Self::from_path(path)?;
        let robot = d.build().map_err(|e| e.with_path(&p))?;
        Ok((d, robot))
    }

    fn cable(&self, i: usize, c: &CableDescription) -> Result<Cable, DescriptionError> {
        let d = &self.defaults;
        let missing = |key| DescriptionError::Missing { path: None, cable: i, key };
        let num = |v: Option<f64>, dv: Option<f64>, key| v.or(dv).ok_or_else(|| missing(key));
        // Integer keys; a guessed step count or direction would drive the winch the wrong way or distance.
        fn int<T>(v: Option<T>, dv: Option<T>, err: impl FnOnce() -> DescriptionError) -> Result<T, DescriptionError> {
            v.or(dv).ok_or_else(err)
        }
        let point = |v: &Option<Vec<f64>>, dv: &Option<Vec<f64>>, key| -> Result<Vector3<f64>, DescriptionError> {
            let v = v.as_ref().or(dv.as_ref()).ok_or_else(|| missing(key))?;
            match v.as_slice() {
                [x, y] => Ok(Vector3::new(*x, *y, 0.0) * 1e-3),
                [x, y, z] => Ok(Vector3::new(*x, *y, *z) * 1e-3),
                _ => Err(DescriptionError::Dimension { path: None, cable: i, key, found: v.len() }),
            }
        };
        let empty = WinchDescription::default();
        let (w, dw) = (c.winch.as_ref().unwrap_or(&empty), d.winch.as_ref().unwrap_or(&empty));
        let winch = Winch {
            drum_diameter: num(w.drum_diameter_mm, dw.drum_diameter_mm, "winch.drum_diameter_mm")? * 1e-3,
            cable_diameter: w.cable_diameter_mm.or(dw.cable_diameter_mm).unwrap_or(0.0) * 1e-3,
            // Required, not defaulted: each one changes where a step count puts the cable (issue 9).
            pitch: num(w.pitch_mm, dw.pitch_mm, "winch.pitch_mm")? * 1e-3,
            steps_per_rev: int(w.steps_per_rev, dw.steps_per_rev, || missing("winch.steps_per_rev"))?,
            gear_ratio: num(w.gear_ratio, dw.gear_ratio, "winch.gear_ratio")?,
            direction: int(w.direction, dw.direction, || missing("winch.direction"))?,
            zero_offset: int(w.zero_offset_steps, dw.zero_offset_steps, || missing("winch.zero_offset_steps"))?,
            reference_length: num(w.reference_length_mm, dw.reference_length_mm, "winch.reference_length_mm")? * 1e-3,
        };
        let pulley = match c.pulley.as_ref().or(d.pulley.as_ref()) {
            None => None,
            Some(p) => Some(
                Pulley::with_axis(p.radius_mm * 1e-3, Vector3::from(p.axis))
                    .ok_or(DescriptionError::Model { path: None, error: ModelError::PulleyAxis { cable: i } })?,
            ),
        };
        Ok(Cable {
            anchor: point(&c.anchor_mm, &d.anchor_mm, "anchor_mm")?,
            attachment: point(&c.attachment_mm, &d.attachment_mm, "attachment_mm")?,
            pulley,
            f_min: num(c.f_min_n, d.f_min_n, "f_min_n")?,
            f_max: num(c.f_max_n, d.f_max_n, "f_max_n")?,
            length_min: num(c.length_min_mm, d.length_min_mm, "length_min_mm")? * 1e-3,
            length_max: num(c.length_max_mm, d.length_max_mm, "length_max_mm")? * 1e-3,
            ea: num(c.ea_n, d.ea_n, "ea_n")?,
            winch,
        })
    }

    /// The description of a robot: shared values in `[defaults]` (from cable 1), the rest per cable.
    pub fn of<P: MotionPattern<N>, const N: usize, const M: usize>(robot: &Robot<P, N, M>, name: &str) -> Self {
        let full: Vec<CableDescription> = robot.cables().iter().map(|c| describe::<P, N>(c)).collect();
        let mut defaults = full[0].clone();
        defaults.anchor_mm = None;
        defaults.attachment_mm = None;
        let cables = full.into_iter().map(|c| strip_defaults(c, &defaults)).collect();
        Description {
            name: Some(name.to_string()),
            pattern: P::NAME.to_string(),
            defaults,
            cables,
            platform: None,
            frame: robot.layout().frame.map(|(lo, hi)| FrameDescription {
                min_mm: coordinates::<P, N>(&lo),
                max_mm: coordinates::<P, N>(&hi),
            }),
            calibration: None,
        }
    }

    /// The tension sensor the file's load calibrations give, if every cable has one: each servo's
    /// nominal calibration (`TensionSensor::nominal`) with the file's gain, offset, friction and
    /// back-EMF.
    pub fn sensor<P: MotionPattern<N>, const N: usize, const M: usize>(
        &self,
        robot: &Robot<P, N, M>,
    ) -> Option<crate::sensing::TensionSensor<M>> {
        let mut sensor = crate::sensing::TensionSensor::nominal(robot);
        for (i, s) in sensor.servos.iter_mut().enumerate() {
            let l = self.cables.get(i)?.load.as_ref().or(self.defaults.load.as_ref())?;
            s.newton_per_count = l.newton_per_count;
            s.offset = l.offset_n;
            s.friction = l.friction_n;
            s.back_emf = l.back_emf_counts_per_step_s;
        }
        Some(sensor)
    }

    /// Sets every cable's load calibration from `sensor`.
    pub fn set_sensor<const M: usize>(&mut self, sensor: &crate::sensing::TensionSensor<M>) {
        for (c, s) in self.cables.iter_mut().zip(sensor.servos.iter()) {
            c.load = Some(LoadDescription {
                newton_per_count: s.newton_per_count,
                offset_n: s.offset,
                friction_n: s.friction,
                back_emf_counts_per_step_s: s.back_emf,
            });
        }
    }
}

/// A point or vector key with the pattern's coordinates (2 planar, 3 spatial), finite, scaled to SI.
fn vector<P: MotionPattern<N>, const N: usize>(
    v: &[f64],
    key: &'static str,
    scale: f64,
) -> Result<Vector3<f64>, DescriptionError> {
    let invalid = |message: String| DescriptionError::Invalid { path: None, key, message };
    let out = match (v, P::PLANAR) {
        ([x, y], true) => Vector3::new(*x, *y, 0.0),
        ([x, y, z], false) => Vector3::new(*x, *y, *z),
        _ => {
            let want = if P::PLANAR { "2 (x, y)" } else { "3 (x, y, z)" };
            return Err(invalid(format!("has {} values; a {} robot takes {want}", v.len(), P::NAME)));
        }
    };
    if !out.iter().all(|x| x.is_finite()) {
        return Err(invalid("must be finite".into()));
    }
    Ok(out * scale)
}

/// A point as the file writes it, mm: x, y for planar patterns, x, y, z for spatial ones.
fn coordinates<P: MotionPattern<N>, const N: usize>(v: &Vector3<f64>) -> Vec<f64> {
    if P::PLANAR { vec![mm(v.x), mm(v.y)] } else { vec![mm(v.x), mm(v.y), mm(v.z)] }
}

fn mm(v: f64) -> f64 {
    // Round to 1e-9 mm so that SI -> mm does not print 49.99999999999999.
    (v * 1e3 * 1e9).round() / 1e9
}

fn describe<P: MotionPattern<N>, const N: usize>(c: &Cable) -> CableDescription {
    let point = |v: &Vector3<f64>| {
        if P::PLANAR && v.z == 0.0 { vec![mm(v.x), mm(v.y)] } else { vec![mm(v.x), mm(v.y), mm(v.z)] }
    };
    let w = &c.winch;
    CableDescription {
        anchor_mm: Some(point(&c.anchor)),
        attachment_mm: Some(point(&c.attachment)),
        f_min_n: Some(c.f_min),
        f_max_n: Some(c.f_max),
        length_min_mm: Some(mm(c.length_min)),
        length_max_mm: Some(mm(c.length_max)),
        ea_n: Some(c.ea),
        pulley: c.pulley.map(|p| {
            let a = p.axis();
            PulleyDescription { radius_mm: mm(p.radius), axis: [a.x, a.y, a.z] }
        }),
        winch: Some(WinchDescription {
            drum_diameter_mm: Some(mm(w.drum_diameter)),
            cable_diameter_mm: Some(mm(w.cable_diameter)),
            pitch_mm: Some(mm(w.pitch)),
            steps_per_rev: Some(w.steps_per_rev),
            gear_ratio: Some(w.gear_ratio),
            direction: Some(w.direction),
            zero_offset_steps: Some(w.zero_offset),
            reference_length_mm: Some(mm(w.reference_length)),
        }),
        load: None,
    }
}

/// Drops every key whose value equals the default.
fn strip_defaults(mut c: CableDescription, d: &CableDescription) -> CableDescription {
    fn drop_eq<T: PartialEq>(v: &mut Option<T>, d: &Option<T>) {
        if v == d {
            *v = None;
        }
    }
    drop_eq(&mut c.f_min_n, &d.f_min_n);
    drop_eq(&mut c.f_max_n, &d.f_max_n);
    drop_eq(&mut c.length_min_mm, &d.length_min_mm);
    drop_eq(&mut c.length_max_mm, &d.length_max_mm);
    drop_eq(&mut c.ea_n, &d.ea_n);
    drop_eq(&mut c.pulley, &d.pulley);
    if let (Some(w), Some(dw)) = (c.winch.as_mut(), d.winch.as_ref()) {
        drop_eq(&mut w.drum_diameter_mm, &dw.drum_diameter_mm);
        drop_eq(&mut w.cable_diameter_mm, &dw.cable_diameter_mm);
        drop_eq(&mut w.pitch_mm, &dw.pitch_mm);
        drop_eq(&mut w.steps_per_rev, &dw.steps_per_rev);
        drop_eq(&mut w.gear_ratio, &dw.gear_ratio);
        drop_eq(&mut w.direction, &dw.direction);
        drop_eq(&mut w.zero_offset_steps, &dw.zero_offset_steps);
        drop_eq(&mut w.reference_length_mm, &dw.reference_length_mm);
    }
    if c.winch.as_ref() == Some(&WinchDescription::default()) {
        c.winch = None;
    }
    c
}

/// The bundled robots by name: `seed` (crossed wiring) and `seed-literal` (Table 3 as printed).
pub fn builtin(name: &str) -> Option<crate::SeedRobot> {
    match name {
        "seed" => Some(crate::seed::robot()),
        "seed-literal" => Some(crate::seed::literal()),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{PlanarPose, SeedRobot, seed};

    #[test]
    fn load_calibrations_platform_and_calibration_records_round_trip() {
        let robot = seed::robot();
        let mut d = Description::of(&robot, "calibrated");
        assert!(d.sensor(&robot).is_none(), "no load table: not calibrated");
        let mut sensor = crate::sensing::TensionSensor::nominal(&robot);
        sensor.servos[2].newton_per_count *= 1.03;
        sensor.servos[2].offset = 0.25;
        d.set_sensor(&sensor);
        d.platform = Some(PlatformDescription {
            mass_kg: 0.12,
            inertia_kg_m2: Some(InertiaDescription::Scalar(2e-4)),
            center_of_mass_mm: None,
            gravity_m_s2: None,
        });
        d.calibration = Some(CalibrationDescription {
            geometry: Some(CalibrationRecord {
                method: "sheet 3x3".into(),
                date: "2026-12-15".into(),
                residual_rms_mm: Some(vec![0.02; 4]),
                holdout_error_mm: Some(0.3),
                samples: Some(59),
            }),
            load: None,
        });
        let back = Description::from_toml(&d.to_toml()).unwrap();
        assert_eq!(back, d);
        let built: SeedRobot = back.build().unwrap();
        assert_eq!(back.sensor(&built), Some(sensor));
        // One cable without its table: the file does not count as load-calibrated.
        let mut partial = back.clone();
        partial.cables[1].load = None;
        assert!(partial.sensor(&built).is_none());
    }

    #[test]
    fn bundled_robots_round_trip_through_toml() {
        for (name, robot) in [("seed", seed::robot()), ("seed-literal", seed::literal())] {
            let text = Description::of(&robot, name).to_toml();
            let back: SeedRobot = Description::from_toml(&text).unwrap().build().unwrap();
            for (a, b) in robot.cables().iter().zip(back.cables()) {
                // mm rounding to 1e-9 mm changes SI values by at most 1e-12 m.
                assert!((a.anchor - b.anchor).norm() < 1e-12 && (a.attachment - b.attachment).norm() < 1e-12);
                assert_eq!(a.f_min, b.f_min);
                assert!((a.winch.length_per_step() - b.winch.length_per_step()).abs() < 1e-15);
            }
            assert!(text.contains("[defaults]") && text.contains("pattern = \"planar-pose\""));
        }
        // An independent value, not the writer's own: Table 3's A1 at (590, -670) mm and A4 at
        // (-940, -580) mm, as the file spells them.
        let text = Description::of(&seed::robot(), "seed").to_toml();
        assert!(
            text.contains("anchor_mm = [590.0, -670.0]") && text.contains("anchor_mm = [-940.0, -580.0]"),
            "{text}"
        );
    }

    fn err(text: &str) -> String {
        Description::from_toml(text).and_then(|d| d.build::<PlanarPose, 3, 4>()).unwrap_err().to_string()
    }

    fn seed_text() -> String {
        Description::of(&seed::robot(), "seed").to_toml()
    }

    #[test]
    fn errors_name_the_cable_and_the_key() {
        let bad = seed_text().replacen("[[cable]]", "[[cable]]\nf_min_n = 5.0\nf_max_n = 2.0", 3);
        let e = err(&bad);
        assert!(e.contains("cable 1: f_min 5 N is not below f_max 2 N"), "{e}");
        let unknown = seed_text().replace("ea_n =", "stiffness_n = 1.0\nea_n =");
        assert!(err(&unknown).contains("stiffness_n"), "{}", err(&unknown));
        let missing = seed_text().replace("ea_n = 10000.0\n", "");
        assert!(err(&missing).contains("cable 1: ea_n is missing"), "{}", err(&missing));
        let collinear = seed_text()
            .replace("[590.0, -670.0]", "[0.0, 0.0]")
            .replace("[670.0, 850.0]", "[100.0, 0.0]")
            .replace("[-590.0, 430.0]", "[200.0, 0.0]")
            .replace("[-940.0, -580.0]", "[300.0, 0.0]");
        assert!(err(&collinear).contains("anchors are collinear"), "{}", err(&collinear));
        let dims = seed_text().replace("[590.0, -670.0]", "[590.0]");
        assert!(err(&dims).contains("cable 1: anchor_mm has 1 coordinates"), "{}", err(&dims));
        let shape = seed_text().replace("planar-pose", "planar-point");
        assert!(err(&shape).contains("planar-point with 4 cables"), "{}", err(&shape));
        let steps = seed_text().replace("length_max_mm = 1850.0", "length_max_mm = 5000.0");
        assert!(err(&steps).contains("multi-turn limit"), "{}", err(&steps));
    }

    #[test]
    fn file_errors_carry_the_path() {
        let dir = std::env::temp_dir().join(format!("cdpr-desc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("robot.toml");
        std::fs::write(&path, seed_text().replacen("f_max_n = 20.0", "f_max_n = -3.0", 1)).unwrap();
        let e = Description::load::<PlanarPose, 3, 4>(&path).unwrap_err().to_string();
        assert!(e.starts_with(&path.display().to_string()) && e.contains("f_max"), "{e}");
        let e = Description::load::<PlanarPose, 3, 4>(&dir.join("absent.toml")).unwrap_err().to_string();
        assert!(e.contains("absent.toml"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_missing_winch_field_is_an_error_naming_the_cable_and_the_field() {
        // Cable 1 sets its direction itself; the others relied on [defaults.winch], which no longer has it.
        let text = seed_text().replace("direction = 1\n", "").replacen(
            "[[cable]]\n",
            "[[cable]]\nwinch = { direction = -1 }\n",
            1,
        );
        assert_eq!(err(&text), "cable 2: winch field `direction` missing (give it per cable or in [defaults.winch])");
        // Each field that decides where a step count puts the cable is required, none guessed.
        for (line, field) in [
            ("direction = 1\n", "direction"),
            ("steps_per_rev = 4096\n", "steps_per_rev"),
            ("gear_ratio = 1.0\n", "gear_ratio"),
            ("pitch_mm = 1.0\n", "pitch_mm"),
            ("zero_offset_steps = 0\n", "zero_offset_steps"),
        ] {
            let e = err(&seed_text().replace(line, ""));
            assert!(e.starts_with(&format!("cable 1: winch field `{field}` missing")), "{e}");
        }
    }

    #[test]
    fn a_per_cable_winch_field_overrides_the_default_and_survives_the_written_config() {
        let seed = seed::robot();
        let mut w = seed.cable(2).winch;
        w.direction = -1;
        let flipped = seed.with_winch(2, w).unwrap();
        let text = Description::of(&flipped, "flipped").to_toml();
        let back: SeedRobot = Description::from_toml(&text).unwrap().build().unwrap();
        // Directions are exact integers; every other winch field comes back to the mm rounding (1e-12 m).
        let dirs: Vec<i32> = back.cables().iter().map(|c| c.winch.direction).collect();
        assert_eq!(dirs, [1, 1, -1, 1]);
        for (a, b) in flipped.cables().iter().zip(back.cables()) {
            assert_eq!((a.winch.steps_per_rev, a.winch.zero_offset), (b.winch.steps_per_rev, b.winch.zero_offset));
            assert!((a.winch.pitch - b.winch.pitch).abs() < 1e-12 && a.winch.gear_ratio == b.winch.gear_ratio);
        }
        // The written file names every winch field, in [defaults.winch] or per cable.
        for key in ["drum_diameter_mm", "cable_diameter_mm", "pitch_mm", "steps_per_rev", "gear_ratio", "direction"] {
            assert!(text.contains(&format!("{key} = ")), "{key} missing from\n{text}");
        }
        assert!(text.contains("zero_offset_steps = ") && text.contains("reference_length_mm = "));
    }
}
