//! Poses, points and path files on the command line, in SI units (m, rad).

use std::path::Path;

use cdpr_core::nalgebra::SVector;
use cdpr_core::trajectory::{self as core_traj, OwnedPolyline};

use crate::exit;

/// Reads a path file: CSV (`.csv`, a header naming the columns with units, `x_mm`/`x_m`, `y_mm`/`y_m`,
/// optional `phi_deg`/`phi_rad`) or SVG path data (anything else: the `d` attribute's text, or an SVG
/// document whose first path is taken), `svg_scale` m per SVG unit, y flipped, `svg_offset` added.
/// Errors name the file and the line and column, or the SVG command. Bad files exit with [`exit::USAGE`].
pub fn path_file(path: &Path, svg_scale: f64, svg_offset: [f64; 2]) -> anyhow::Result<OwnedPolyline<3>> {
    let text =
        std::fs::read_to_string(path).map_err(|e| exit::coded(exit::USAGE, format!("{}: {e}", path.display())))?;
    let is_csv = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let r = if is_csv {
        core_traj::csv::read_planar_pose(&text)
    } else {
        let data = core_traj::svg::path_data(&text).unwrap_or(&text);
        let options = core_traj::svg::SvgOptions { scale: svg_scale, offset: svg_offset, ..Default::default() };
        core_traj::svg::read_planar_pose(data, &options, 0.0)
    };
    r.map_err(|e| exit::coded(exit::USAGE, format!("{}: {e}", path.display())))
}

/// Parses `X,Y` (m).
pub fn xy(s: &str) -> Result<[f64; 2], String> {
    let v: Vec<&str> = s.split(',').map(str::trim).collect();
    if v.len() != 2 {
        return Err(format!("expected X,Y in m, found `{s}`"));
    }
    let p = |t: &str| t.parse::<f64>().map_err(|e| format!("`{t}`: {e}"));
    Ok([p(v[0])?, p(v[1])?])
}

/// Parses `X,Y[,PHI]` (m, m, rad).
pub fn pose(s: &str) -> Result<SVector<f64, 3>, String> {
    let v: Vec<&str> = s.split(',').map(str::trim).collect();
    if !(2..=3).contains(&v.len()) {
        return Err(format!("expected X,Y[,PHI] in m and rad, found `{s}`"));
    }
    let p = |t: &str| t.parse::<f64>().map_err(|e| format!("`{t}`: {e}"));
    Ok(SVector::from([p(v[0])?, p(v[1])?, if v.len() == 3 { p(v[2])? } else { 0.0 }]))
}

/// A pose in a robot pattern's coordinates (m and rad), as one option value.
#[derive(Clone, Debug, PartialEq)]
pub struct Coordinates(pub Vec<f64>);

/// A pose in a robot pattern's coordinates: numbers separated by commas (m and rad), 1 to 6 of them.
pub fn coordinates(s: &str) -> Result<Coordinates, String> {
    let v = s
        .split(',')
        .map(|t| t.trim().parse::<f64>().map_err(|e| format!("`{}`: {e}", t.trim())))
        .collect::<Result<Vec<f64>, String>>()?;
    if v.is_empty() || v.len() > 6 || v.iter().any(|x| !x.is_finite()) {
        return Err(format!("expected 1 to 6 finite numbers separated by commas (m and rad), found `{s}`"));
    }
    Ok(Coordinates(v))
}

/// The pose in words, each coordinate with its name and unit (the seed's x, y, phi).
pub fn pose_words<P: cdpr_core::MotionPattern<N>, const N: usize>(
    pose: &cdpr_core::nalgebra::SVector<f64, N>,
) -> String {
    let spatial_angles = ["alpha", "beta", "gamma"];
    let mut angle = 0;
    P::AXES
        .iter()
        .zip(pose.iter())
        .map(|(&a, v)| {
            if a < 3 {
                format!("{} = {v:.4} m", ["x", "y", "z"][a])
            } else {
                let n = if P::PLANAR { "phi" } else { spatial_angles[angle.min(2)] };
                angle += 1;
                format!("{n} = {v:.4} rad")
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}
