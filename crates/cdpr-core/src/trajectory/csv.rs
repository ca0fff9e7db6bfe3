//! (std) Waypoints from CSV: a header that states the units, then one waypoint per line.
//!
//! The header names the columns, each with its unit: `x_mm` or `x_m`, `y_mm` or `y_m`, and optionally
//! `phi_deg` or `phi_rad`, in any order, separated by commas ([`read`] for any motion pattern: `z`
//! too in space, and a spatial pose's ZYZ angles `alpha`, `beta`, `gamma`). Blank lines and lines
//! starting with `#` are skipped. Errors name the line (from 1) and the column, e.g.
//! `line 7, column y_mm: "abc" is not a number`.

use nalgebra::SVector;

use super::error::ParseError;
use super::polyline::OwnedPolyline;
use crate::pattern::{MotionPattern, PlanarPoint, PlanarPose};

/// Which pose coordinate a column holds and the factor that turns it into SI (m or rad).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Column {
    axis: usize,
    factor: f64,
}

fn whole_line(line: usize, reason: String) -> ParseError {
    ParseError::Csv { line, column: String::new(), reason }
}

/// The coordinates of pattern `P`'s poses by column name: (name, coordinate, an angle), the
/// positions first (required), then the angles (0 where a file leaves them out).
fn coordinates<P: MotionPattern<N>, const N: usize>() -> Vec<(&'static str, usize, bool)> {
    let spatial_angles = ["alpha", "beta", "gamma"];
    let mut angle = 0;
    P::AXES
        .iter()
        .enumerate()
        .map(|(i, &a)| {
            if a < 3 {
                (["x", "y", "z"][a], i, false)
            } else {
                let name = if P::PLANAR { "phi" } else { spatial_angles[angle.min(2)] };
                angle += 1;
                (name, i, true)
            }
        })
        .collect()
}

/// Reads a polyline of pattern `P`'s poses from CSV text: a column for each position coordinate
/// (`x`, `y`, and `z` in space; `_mm` or `_m`), and optionally each angle (`phi` in the plane,
/// `alpha`, `beta`, `gamma` for a spatial pose; `_deg` or `_rad`), in any order.
pub fn read<P: MotionPattern<N>, const N: usize>(text: &str) -> Result<OwnedPolyline<N>, ParseError> {
    Ok(OwnedPolyline::new::<P>(poses::<P, N>(text)?)?)
}

/// The waypoints of [`read`], in the file's order.
pub fn poses<P: MotionPattern<N>, const N: usize>(text: &str) -> Result<Vec<SVector<f64, N>>, ParseError> {
    let coords = coordinates::<P, N>();
    let expected = || {
        coords
            .iter()
            .map(|(n, _, angle)| if *angle { format!("{n}_deg or {n}_rad") } else { format!("{n}_mm or {n}_m") })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
    let mut lines = lines.by_ref().filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((header_line, header)) = lines.next() else {
        return Err(whole_line(1, format!("no header; expected the columns {} ({})", expected(), P::NAME)));
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let mut columns = Vec::with_capacity(names.len());
    let mut seen = [false; 6];
    for name in &names {
        let c = name.rsplit_once('_').and_then(|(stem, unit)| {
            let &(_, axis, angle) = coords.iter().find(|(n, _, _)| *n == stem)?;
            let factor = match (angle, unit) {
                (false, "mm") => 1e-3,
                (false, "m") => 1.0,
                (true, "deg") => core::f64::consts::PI / 180.0,
                (true, "rad") => 1.0,
                _ => return None,
            };
            Some(Column { axis, factor })
        });
        let c = c.ok_or_else(|| ParseError::Csv {
            line: header_line,
            column: (*name).into(),
            reason: format!("unknown column for a {} robot; expected {}", P::NAME, expected()),
        })?;
        if seen[c.axis] {
            return Err(ParseError::Csv {
                line: header_line,
                column: (*name).into(),
                reason: "this coordinate appears twice in the header".into(),
            });
        }
        seen[c.axis] = true;
        columns.push(c);
    }
    if let Some((n, _, _)) = coords.iter().find(|(_, i, angle)| !angle && !seen[*i]) {
        return Err(whole_line(header_line, format!("the header lacks a column {n}_mm or {n}_m")));
    }
    let mut poses = Vec::new();
    for (line, text) in lines {
        let fields: Vec<&str> = text.split(',').map(str::trim).collect();
        if fields.len() != names.len() {
            return Err(whole_line(
                line,
                format!("{} fields, but the header has {} columns", fields.len(), names.len()),
            ));
        }
        let mut pose = SVector::<f64, N>::zeros();
        for ((field, c), name) in fields.iter().zip(&columns).zip(&names) {
            let err = |reason: String| ParseError::Csv { line, column: (*name).into(), reason };
            let v: f64 = field.parse().map_err(|_| err(format!("\"{field}\" is not a number")))?;
            if !v.is_finite() {
                return Err(err(format!("\"{field}\" is not a finite number")));
            }
            pose[c.axis] = v * c.factor;
        }
        poses.push(pose);
    }
    Ok(poses)
}

/// Reads a planar-pose polyline (N = 3) from CSV text (see the module docs).
pub fn read_planar_pose(text: &str) -> Result<OwnedPolyline<3>, ParseError> {
    read::<PlanarPose, 3>(text)
}

/// Reads a planar-point polyline (N = 2) from CSV text; a phi column is an error, since a point
/// platform cannot follow it.
pub fn read_planar_point(text: &str) -> Result<OwnedPolyline<2>, ParseError> {
    read::<PlanarPoint, 2>(text)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::{Path, TrajectoryError};

    #[test]
    fn reads_units_from_the_header() {
        let text = "# square, mm and degrees\nx_mm, y_mm, phi_deg\n0,0,0\n\n100,0,90\n100,50.5,90\n";
        let p = poses::<PlanarPose, 3>(text).unwrap();
        assert_eq!(p.len(), 3);
        // 1e-3 and pi/180 factors: rounding only.
        assert!((p[2] - SVector::from([0.1, 0.0505, core::f64::consts::FRAC_PI_2])).norm() < 1e-15);
        let pl = read_planar_pose("y_m,x_m\r\n0,0\r\n0.3,0.4\r\n").unwrap();
        assert!((pl.length() - 0.5).abs() < 1e-15);
        assert_eq!(pl.pose(0.5), SVector::from([0.4, 0.3, 0.0])); // columns in any order
    }

    #[test]
    fn every_pattern_reads_its_own_columns() {
        use crate::pattern::{SpatialPoint, SpatialPose};
        // A spatial point: x, y and z in any order and unit; an angle is refused by name.
        let p = read::<SpatialPoint, 3>("z_m,x_mm,y_mm\n0.3,0,0\n0.3,100,0\n0.5,100,0\n").unwrap();
        // 0.1 m along x, then 0.2 m up: rounding of the mm factor only.
        assert!((p.length() - 0.3).abs() < 1e-15);
        assert!((p.pose(0.2) - SVector::from([0.1, 0.0, 0.4])).norm() < 1e-15);
        let e = read::<SpatialPoint, 3>("x_m,y_m,z_m,phi_rad\n").unwrap_err();
        assert!(e.to_string().contains("column phi_rad: unknown column for a spatial-point robot"), "{e}");
        let e = read::<SpatialPoint, 3>("x_m,y_m\n0,0,\n").unwrap_err();
        assert!(e.to_string().contains("lacks a column z_mm or z_m"), "{e}");
        // A spatial pose: the ZYZ angles, each optional (0 where left out).
        let q = read::<SpatialPose, 6>("x_m,y_m,z_m,beta_deg\n0,0,0.6,0\n0.1,0,0.6,90\n").unwrap();
        let end = q.pose(q.length());
        assert!((end - SVector::from([0.1, 0.0, 0.6, 0.0, core::f64::consts::FRAC_PI_2, 0.0])).norm() < 1e-15);
        // The planar readers are the same function.
        assert_eq!(read::<PlanarPose, 3>("x_m,y_m\n0,0\n1,0\n").unwrap().length(), 1.0);
    }

    #[test]
    fn errors_name_the_line_and_column() {
        let e = poses::<PlanarPose, 3>("x_mm,y_mm\n0,0\n1,2\n3,4\n5,6\n7,8\n1,abc\n").unwrap_err();
        assert_eq!(e.to_string(), "line 7, column y_mm: \"abc\" is not a number");
        let e = poses::<PlanarPose, 3>("x_mm,y_mm\n0,0\n1\n").unwrap_err();
        assert_eq!(e.to_string(), "line 3: 1 fields, but the header has 2 columns");
        let e = poses::<PlanarPose, 3>("x_mm,z_mm\n").unwrap_err();
        assert!(e.to_string().starts_with("line 1, column z_mm: unknown column"), "{e}");
        let e = poses::<PlanarPose, 3>("x_mm,y_mm,x_m\n").unwrap_err();
        assert!(e.to_string().contains("column x_m: this coordinate appears twice"), "{e}");
        let e = poses::<PlanarPose, 3>("x_mm,phi_deg\n").unwrap_err();
        assert!(e.to_string().contains("lacks a column y_mm or y_m"), "{e}");
        let e = poses::<PlanarPose, 3>("x_m,y_m\n0,NaN\n").unwrap_err();
        assert_eq!(e.to_string(), "line 2, column y_m: \"NaN\" is not a finite number");
        assert!(poses::<PlanarPose, 3>("").is_err());
        assert!(matches!(
            read_planar_pose("x_m,y_m\n0,0\n"),
            Err(ParseError::Path(TrajectoryError::TooFewPoints { points: 1 }))
        ));
        assert!(read_planar_point("x_m,y_m,phi_rad\n0,0,0\n1,0,0\n").is_err());
        assert!(read_planar_point("x_m,y_m\n0,0\n1,0\n").is_ok());
    }
}
