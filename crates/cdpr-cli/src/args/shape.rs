//! The shapes `run` and `check` follow and their speed: the seed circle's options and a path file's.

use std::path::PathBuf;

use cdpr_core::nalgebra::SVector;
use cdpr_core::trajectory::plan::{Shape, Timing, default_circle};
use cdpr_core::trajectory::{Circle, OwnedPolyline, PatternCircle, csv, svg};
use cdpr_core::{MotionPattern, Robot};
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

/// A circle of `radius` about `center` (each defaulting to the robot's `default_circle`) at
/// height `z` (spatial robots; a planar robot refuses it), on the robot's pattern, from angle `start`
/// (rad), turning `direction` (+1 counter-clockwise), for `laps` turns.
#[allow(clippy::too_many_arguments)]
pub fn pattern_circle<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    center: Option<[f64; 2]>,
    radius: Option<f64>,
    z: Option<f64>,
    start: f64,
    direction: i32,
    laps: f64,
) -> anyhow::Result<PatternCircle<P>> {
    if P::PLANAR && z.is_some() {
        return Err(exit::coded(exit::USAGE, "--z is the height of a spatial robot's circle; this robot is planar"));
    }
    let (c, r, h) = default_circle(robot);
    let circle = Circle::new(center.unwrap_or(c), radius.unwrap_or(r), start, direction, laps, 0.0)
        .map_err(|e| exit::coded(exit::USAGE, format!("circle: {e}")))?;
    PatternCircle::new(circle, z.unwrap_or(h)).map_err(|e| exit::coded(exit::USAGE, format!("circle: {e}")))
}

/// The circle's geometry and speed (shared by `run circle` and `check circle`).
#[derive(Args, Debug, Clone)]
pub struct CircleShape {
    /// Radius R, m (default: the seed's 0.35; other robots a quarter of the frame's smaller half-width).
    #[arg(long)]
    pub radius: Option<f64>,
    /// Centre x',y', m (default: the seed's -0.125,-0.110; other robots the centre of the file's
    /// [frame], else the anchors' centroid).
    #[arg(long, value_name = "X,Y", value_parser = parse::xy, allow_hyphen_values = true)]
    pub center: Option<[f64; 2]>,
    /// Height of the circle's horizontal plane, m, for spatial robots (default: the anchors' mean
    /// height).
    #[arg(long, allow_hyphen_values = true)]
    pub z: Option<f64>,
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
        if self.z.is_some() {
            return Err(exit::coded(
                exit::USAGE,
                "--z is the height of a spatial robot's circle; this robot is planar",
            ));
        }
        let dir = if self.clockwise { -1 } else { 1 };
        let center = self.center.unwrap_or(cdpr_core::seed::CIRCLE_CENTRE);
        let radius = self.radius.unwrap_or(cdpr_core::seed::CIRCLE_RADIUS);
        let circle = Circle::new(center, radius, self.start_angle.to_radians(), dir, self.laps, 0.0)
            .map_err(|e| exit::coded(exit::USAGE, format!("circle: {e}")))?;
        Ok((Shape::Circle(circle), Timing { speed: self.speed, ..lim }))
    }

    /// The circle on robot `robot`'s pattern (the defaults its own, `default_circle`) and its timing.
    pub fn build_for<P: MotionPattern<N>, const N: usize, const M: usize>(
        &self,
        robot: &Robot<P, N, M>,
        lim: Timing,
    ) -> anyhow::Result<(PatternCircle<P>, Timing)> {
        check_speed(self.speed)?;
        let dir = if self.clockwise { -1 } else { 1 };
        let circle =
            pattern_circle(robot, self.center, self.radius, self.z, self.start_angle.to_radians(), dir, self.laps)?;
        Ok((circle, Timing { speed: self.speed, ..lim }))
    }
}

/// A path file and its speed (shared by `run path` and `check path`).
#[derive(Args, Debug, Clone)]
pub struct PathShape {
    /// CSV (`.csv`: a header naming each column with its unit, `x_mm,y_mm[,phi_deg]`; spatial robots
    /// `z` too, a spatial pose `alpha`, `beta`, `gamma`) or, for planar robots, SVG path data / an SVG
    /// file (first `d` attribute).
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

    /// The path in the poses of pattern `P` and its timing: a CSV with the pattern's columns
    /// (`cdpr_core::trajectory::csv::read`), or for a planar robot SVG path data (its x and y).
    pub fn build_for<P: MotionPattern<N>, const N: usize>(
        &self,
        lim: Timing,
    ) -> anyhow::Result<(OwnedPolyline<N>, Timing)> {
        check_speed(self.speed)?;
        let file = &self.file;
        let text =
            std::fs::read_to_string(file).map_err(|e| exit::coded(exit::USAGE, format!("{}: {e}", file.display())))?;
        let bad = |e: String| exit::coded(exit::USAGE, format!("{}: {e}", file.display()));
        let is_csv = file.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
        let path = if is_csv {
            csv::read::<P, N>(&text).map_err(|e| bad(e.to_string()))?
        } else if P::PLANAR {
            let data = svg::path_data(&text).unwrap_or(&text);
            let options = svg::SvgOptions { scale: self.svg_scale, offset: self.svg_offset, ..Default::default() };
            let xy = svg::read_planar_point(data, &options).map_err(|e| bad(e.to_string()))?;
            // The drawing's x and y; a turning platform keeps its orientation 0.
            let points = xy.points().iter().map(|p| SVector::<f64, N>::from_fn(|i, _| if i < 2 { p[i] } else { 0.0 }));
            OwnedPolyline::new::<P>(points.collect()).map_err(|e| bad(e.to_string()))?
        } else {
            return Err(bad(format!(
                "SVG paths are planar; a {} robot reads a CSV file (.csv) with columns x, y and z",
                P::NAME
            )));
        };
        Ok((path, Timing { speed: self.speed, ..lim }))
    }
}
