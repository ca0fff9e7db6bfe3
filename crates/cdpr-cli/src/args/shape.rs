//! The shapes `run` and `check` follow and their speed: the seed circle's options and a path file's.

use std::path::PathBuf;

use cdpr_core::trajectory::Circle;
use cdpr_core::trajectory::plan::{Shape, Timing};
use clap::Args;

use super::parse;
use crate::exit;

/// Path speeds a run may ask for, m/s: below 0.1 mm/s a plan of the seed circle would take hours of
/// samples; above 2 m/s no SM30 winch follows (its drum's 75 mm/s of cable is the real limit, which
/// the motors' speed cap then applies).
pub const SPEEDS: (f64, f64) = (1e-4, 2.0);

/// Refuses a path speed outside [`SPEEDS`], naming the flag.
pub fn check_speed(speed: f64) -> anyhow::Result<()> {
    if !(speed >= SPEEDS.0 && speed <= SPEEDS.1) {
        return Err(exit::coded(
            exit::USAGE,
            format!("--speed {speed} m/s is out of range: give {} to {} m/s", SPEEDS.0, SPEEDS.1),
        ));
    }
    Ok(())
}

/// The circle's geometry and speed (shared by `run circle` and `check circle`).
#[derive(Args, Debug, Clone)]
pub struct CircleShape {
    /// Radius R, m.
    #[arg(long, default_value_t = cdpr_core::seed::CIRCLE_RADIUS)]
    pub radius: f64,
    /// Centre x',y', m.
    #[arg(long, value_name = "X,Y", value_parser = parse::xy, default_value = "-0.125,-0.110", allow_hyphen_values = true)]
    pub center: [f64; 2],
    /// Number of turns (fractions allowed).
    #[arg(long, default_value_t = 1.0)]
    pub laps: f64,
    /// Path speed, m/s.
    #[arg(long, default_value_t = 0.05)]
    pub speed: f64,
    /// Start angle s, degrees.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub start_angle: f64,
    /// Turn clockwise.
    #[arg(long)]
    pub clockwise: bool,
}

impl CircleShape {
    /// The shape and its timing under the limits `lim` (whose speed this circle's `--speed` replaces).
    pub fn build(&self, lim: Timing) -> anyhow::Result<(Shape<3>, Timing)> {
        check_speed(self.speed)?;
        let dir = if self.clockwise { -1 } else { 1 };
        let circle = Circle::new(self.center, self.radius, self.start_angle.to_radians(), dir, self.laps, 0.0)
            .map_err(|e| exit::coded(exit::USAGE, format!("circle: {e}")))?;
        Ok((Shape::Circle(circle), Timing { speed: self.speed, ..lim }))
    }
}

/// A path file and its speed (shared by `run path` and `check path`).
#[derive(Args, Debug, Clone)]
pub struct PathShape {
    /// CSV (`.csv`: x,y[,phi] in m per row) or SVG path data / an SVG file (first `d` attribute).
    pub file: PathBuf,
    /// Metres per SVG user unit (0.001: the drawing is in mm). SVG's y axis is flipped.
    #[arg(long, default_value_t = 0.001)]
    pub svg_scale: f64,
    /// Offset added to the scaled SVG coordinates, X,Y in m.
    #[arg(long, value_name = "X,Y", value_parser = parse::xy, default_value = "0,0", allow_hyphen_values = true)]
    pub svg_offset: [f64; 2],
    /// Path speed, m/s.
    #[arg(long, default_value_t = 0.05)]
    pub speed: f64,
}

impl PathShape {
    /// The shape and its timing under the limits `lim` (whose speed this path's `--speed` replaces).
    pub fn build(&self, lim: Timing) -> anyhow::Result<(Shape<3>, Timing)> {
        check_speed(self.speed)?;
        let pts = parse::path_file(&self.file, self.svg_scale, self.svg_offset)?;
        Ok((Shape::Polyline(pts), Timing { speed: self.speed, ..lim }))
    }
}
