//! (std) Waypoints from CSV: a header that states the units, then one waypoint per line.
//!
//! The header names the columns, each with its unit: `x_mm` or `x_m`, `y_mm` or `y_m`, and optionally
//! `phi_deg` or `phi_rad`, in any order, separated by commas. Blank lines and lines starting with `#`
//! are skipped. Errors name the line (from 1) and the column, e.g.
//! `line 7, column y_mm: "abc" is not a number`.

use nalgebra::SVector;

use super::error::ParseError;
use super::polyline::OwnedPolyline;
use crate::pattern::{PlanarPoint, PlanarPose};

/// Which pose coordinate a column holds and the factor that turns it into SI (m or rad).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Column {
    axis: usize,
    factor: f64,
}

fn column(name: &str) -> Option<Column> {
    Some(match name {
        "x_mm" => Column { axis: 0, factor: 1e-3 },
        "x_m" => Column { axis: 0, factor: 1.0 },
        "y_mm" => Column { axis: 1, factor: 1e-3 },
        "y_m" => Column { axis: 1, factor: 1.0 },
        "phi_deg" => Column { axis: 2, factor: core::f64::consts::PI / 180.0 },
        "phi_rad" => Column { axis: 2, factor: 1.0 },
        _ => return None,
    })
}

fn whole_line(line: usize, reason: String) -> ParseError {
    ParseError::Csv { line, column: String::new(), reason }
}

/// Reads planar poses `(x, y, phi)` (m, m, rad) from CSV text; phi is 0 when the file has no phi
/// column. Also returns whether it had one.
pub fn parse_poses(text: &str) -> Result<(Vec<SVector<f64, 3>>, bool), ParseError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim()));
    let mut lines = lines.by_ref().filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((header_line, header)) = lines.next() else {
        return Err(whole_line(1, "no header; expected e.g. x_mm,y_mm or x_m,y_m,phi_rad".into()));
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let mut columns = Vec::with_capacity(names.len());
    let mut seen = [false; 3];
    for name in &names {
        let c = column(name).ok_or_else(|| ParseError::Csv {
            line: header_line,
            column: (*name).into(),
            reason: "unknown column; expected x_mm or x_m, y_mm or y_m, and optionally phi_deg or phi_rad".into(),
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
    if !seen[0] || !seen[1] {
        let missing = if seen[0] { "y_mm or y_m" } else { "x_mm or x_m" };
        return Err(whole_line(header_line, format!("the header lacks a column {missing}")));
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
        let mut pose = SVector::<f64, 3>::zeros();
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
    Ok((poses, seen[2]))
}

/// Reads a planar-pose polyline (N = 3) from CSV text (see the module docs).
pub fn read_planar_pose(text: &str) -> Result<OwnedPolyline<3>, ParseError> {
    let (poses, _) = parse_poses(text)?;
    Ok(OwnedPolyline::new::<PlanarPose>(poses)?)
}

/// Reads a planar-point polyline (N = 2) from CSV text; a phi column is an error, since a point
/// platform cannot follow it.
pub fn read_planar_point(text: &str) -> Result<OwnedPolyline<2>, ParseError> {
    let (poses, has_phi) = parse_poses(text)?;
    if has_phi {
        return Err(whole_line(1, "a planar-point path cannot have an orientation column".into()));
    }
    Ok(OwnedPolyline::new::<PlanarPoint>(poses.iter().map(|p| SVector::from([p[0], p[1]])).collect())?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trajectory::{Path, TrajectoryError};

    #[test]
    fn reads_units_from_the_header() {
        let text = "# square, mm and degrees\nx_mm, y_mm, phi_deg\n0,0,0\n\n100,0,90\n100,50.5,90\n";
        let (p, phi) = parse_poses(text).unwrap();
        assert!(phi);
        assert_eq!(p.len(), 3);
        // 1e-3 and pi/180 factors: rounding only.
        assert!((p[2] - SVector::from([0.1, 0.0505, core::f64::consts::FRAC_PI_2])).norm() < 1e-15);
        let pl = read_planar_pose("y_m,x_m\r\n0,0\r\n0.3,0.4\r\n").unwrap();
        assert!((pl.length() - 0.5).abs() < 1e-15);
        assert_eq!(pl.pose(0.5), SVector::from([0.4, 0.3, 0.0])); // columns in any order
    }

    #[test]
    fn errors_name_the_line_and_column() {
        let e = parse_poses("x_mm,y_mm\n0,0\n1,2\n3,4\n5,6\n7,8\n1,abc\n").unwrap_err();
        assert_eq!(e.to_string(), "line 7, column y_mm: \"abc\" is not a number");
        let e = parse_poses("x_mm,y_mm\n0,0\n1\n").unwrap_err();
        assert_eq!(e.to_string(), "line 3: 1 fields, but the header has 2 columns");
        let e = parse_poses("x_mm,z_mm\n").unwrap_err();
        assert!(e.to_string().starts_with("line 1, column z_mm: unknown column"), "{e}");
        let e = parse_poses("x_mm,y_mm,x_m\n").unwrap_err();
        assert!(e.to_string().contains("column x_m: this coordinate appears twice"), "{e}");
        let e = parse_poses("x_mm,phi_deg\n").unwrap_err();
        assert!(e.to_string().contains("lacks a column y_mm or y_m"), "{e}");
        let e = parse_poses("x_m,y_m\n0,NaN\n").unwrap_err();
        assert_eq!(e.to_string(), "line 2, column y_m: \"NaN\" is not a finite number");
        assert!(parse_poses("").is_err());
        assert!(matches!(
            read_planar_pose("x_m,y_m\n0,0\n"),
            Err(ParseError::Path(TrajectoryError::TooFewPoints { points: 1 }))
        ));
        assert!(read_planar_point("x_m,y_m,phi_rad\n0,0,0\n1,0,0\n").is_err());
        assert!(read_planar_point("x_m,y_m\n0,0\n1,0\n").is_ok());
    }
}
