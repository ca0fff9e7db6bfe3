//! The targets of the calibration sheet: a square grid over the wrench-feasible workspace, written to
//! and read from the CSV that `calibrate sheet` prints beside the SVG.

use std::path::Path;

use cdpr_core::kinematics::inverse;
use cdpr_core::nalgebra::SVector;
use cdpr_core::workspace::{WrenchBox, feasibility};
use cdpr_core::{PlanarPose, SeedRobot};

use crate::exit;

/// Span of the grid, m: 640 mm, as the prior study (issue 10) placed its 9 points.
pub const SPAN: f64 = 0.64;

/// Parses `NxM` (e.g. `3x3`).
pub fn parse_grid(s: &str) -> Result<(usize, usize), String> {
    let (a, b) = s.split_once(['x', 'X']).ok_or_else(|| format!("expected NxM (e.g. 3x3), found `{s}`"))?;
    let n = |t: &str| t.trim().parse::<usize>().ok().filter(|v| (2..=10).contains(v));
    match (n(a), n(b)) {
        (Some(a), Some(b)) => Ok((a, b)),
        _ => Err(format!("`{s}`: each of N and M must be 2 to 10")),
    }
}

/// The grid's targets (x, y in m, row by row from the bottom left), centred on the middle of the
/// wrench-feasible workspace (the centroid of its feasible cells at phi = 0 for +-2 N) and shrunk from
/// [`SPAN`] in 5 % steps until every target is wrench-feasible.
pub fn grid(robot: &SeedRobot, (nx, ny): (usize, usize)) -> anyhow::Result<Vec<[f64; 2]>> {
    let required = WrenchBox::symmetric::<PlanarPose>(2.0, 0.0);
    let c = workspace_centre(robot, &required);
    let mut span = SPAN;
    while span > 0.1 {
        let pts: Vec<[f64; 2]> = (0..ny)
            .flat_map(|j| {
                (0..nx).map(move |i| {
                    let u = |k: usize, n: usize| if n == 1 { 0.0 } else { k as f64 / (n - 1) as f64 - 0.5 };
                    [c[0] + span * u(i, nx), c[1] + span * u(j, ny)]
                })
            })
            .collect();
        let ok = pts.iter().all(|p| {
            inverse(robot, &SVector::from([p[0], p[1], 0.0])).is_ok_and(|k| {
                feasibility(robot, &k, &required).feasible
                    && (0..4).all(|i| (robot.cable(i).length_min..=robot.cable(i).length_max).contains(&k.lengths[i]))
            })
        });
        if ok {
            return Ok(pts);
        }
        span *= 0.95;
    }
    Err(exit::coded(exit::REFUSED, "no target grid of at least 100 mm fits the wrench-feasible workspace"))
}

/// The centroid of the wrench-feasible cells of a 41 x 41 grid over the frame (its centre if none).
pub fn workspace_centre(robot: &SeedRobot, required: &WrenchBox<3>) -> [f64; 2] {
    let (lo, hi) = (robot.frame_min(), robot.frame_max());
    let g = cdpr_core::workspace::planar_grid(robot, (lo.x, hi.x), (lo.y, hi.y), 41, 41, 0.0, required);
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
    for (iy, y) in g.ys.iter().enumerate() {
        for (ix, x) in g.xs.iter().enumerate() {
            if g.feasible(ix, iy) {
                sx += x;
                sy += y;
                n += 1;
            }
        }
    }
    if n == 0 {
        let c = robot.centre_pose();
        return [c[0], c[1]];
    }
    [sx / n as f64, sy / n as f64]
}

/// The CSV of targets: a header with units, then one `x_mm,y_mm` row per target.
pub fn to_csv(points: &[[f64; 2]]) -> String {
    let mut s =
        String::from("# cdpr calibration sheet targets, mm in the robot's frame; row k is target k+1\nx_mm,y_mm\n");
    for p in points {
        s.push_str(&format!("{:.3},{:.3}\n", p[0] * 1e3, p[1] * 1e3));
    }
    s
}

/// Reads a targets CSV; errors name the file and the line.
pub fn read_csv(path: &Path) -> anyhow::Result<Vec<[f64; 2]>> {
    let text =
        std::fs::read_to_string(path).map_err(|e| exit::coded(exit::USAGE, format!("{}: {e}", path.display())))?;
    let mut out = Vec::new();
    let mut header = false;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        if !header {
            if line.replace(' ', "") != "x_mm,y_mm" {
                return Err(exit::coded(
                    exit::USAGE,
                    format!("{}: line {}: expected the header `x_mm,y_mm`", path.display(), n + 1),
                ));
            }
            header = true;
            continue;
        }
        let v: Vec<Option<f64>> =
            line.split(',').map(|t| t.trim().parse::<f64>().ok().filter(|x| x.is_finite())).collect();
        match v.as_slice() {
            [Some(x), Some(y)] => out.push([x * 1e-3, y * 1e-3]),
            _ => {
                return Err(exit::coded(
                    exit::USAGE,
                    format!("{}: line {}: expected two numbers x_mm,y_mm", path.display(), n + 1),
                ));
            }
        }
    }
    if out.len() < 3 {
        return Err(exit::coded(
            exit::USAGE,
            format!("{}: {} targets; a sheet needs at least 3", path.display(), out.len()),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_seed_grid_spans_640_mm_and_round_trips_through_its_csv() {
        let robot = cdpr_core::seed::robot();
        let g = grid(&robot, (3, 3)).unwrap();
        assert_eq!(g.len(), 9);
        // The seed's +-2 N workspace holds the full 640 mm square about the frame's centre.
        assert!((g[8][0] - g[0][0] - SPAN).abs() < 1e-12 && (g[8][1] - g[0][1] - SPAN).abs() < 1e-12);
        let dir = std::env::temp_dir().join(format!("cdpr-targets-{}", std::process::id()));
        std::fs::write(&dir, to_csv(&g)).unwrap();
        let back = read_csv(&dir).unwrap();
        // Written to 1 um.
        assert!(back.iter().zip(&g).all(|(a, b)| (a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6));
        assert_eq!(parse_grid("4x3"), Ok((4, 3)));
        assert!(parse_grid("1x3").is_err() && parse_grid("3").is_err());
    }
}
