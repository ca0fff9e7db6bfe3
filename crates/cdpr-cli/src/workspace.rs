//! `workspace`: the wrench-feasible workspace at one orientation on a grid over the frame, as CSV
//! (`x,y,margin,feasible`, m and N) and as an SVG map (capacity margin with a colour bar, the
//! infeasible region grey, the anchors, and the planned trajectory with its infeasible samples red).

use std::fmt::Write as _;
use std::path::PathBuf;

use cdpr_core::PlanarPose;
use cdpr_core::kinematics::inverse;
use cdpr_core::nalgebra::SVector;
use cdpr_core::trajectory::Circle;
use cdpr_core::workspace::{WrenchBox, feasibility, planar_grid};
use clap::Args;

use crate::args::robot as robot_arg;
use crate::exit;
use crate::plot::map::{Map, Overlay};

/// Points of the overlaid trajectory, evenly spaced along its arc length.
const OVERLAY_POINTS: usize = 720;

/// `workspace` options.
#[derive(Args, Debug)]
pub struct WorkspaceArgs {
    /// Robot: `seed` (default), `seed-literal`, or a TOML description file.
    #[arg(long, value_name = "FILE")]
    pub robot: Option<String>,
    /// Platform orientation phi, rad.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub phi: f64,
    /// Grid points along x.
    #[arg(long, default_value_t = 80)]
    pub nx: usize,
    /// Grid points along y.
    #[arg(long, default_value_t = 80)]
    pub ny: usize,
    /// Disturbance force that must be balanced, N.
    #[arg(long, default_value_t = 2.0)]
    pub disturbance: f64,
    /// Write the map as SVG.
    #[arg(long, value_name = "FILE.svg")]
    pub svg: Option<PathBuf>,
    /// Write the grid as CSV (default: stdout when no --svg is given).
    #[arg(long, value_name = "FILE.csv")]
    pub csv: Option<PathBuf>,
    /// Draw the seed circle (eq. 7: R = 350 mm about (-125, -110) mm) on the map.
    #[arg(long, conflicts_with = "path")]
    pub circle: bool,
    /// Draw this path on the map: CSV (x,y[,phi] with units in the header) or SVG path data in mm
    /// (as `run path` reads it with its default `--svg-scale`).
    #[arg(long, value_name = "FILE")]
    pub path: Option<PathBuf>,
}

/// Runs `workspace`.
pub fn run(a: &WorkspaceArgs) -> anyhow::Result<u8> {
    // Checked: a product past usize would wrap in a release build and ask for a wrong-sized grid.
    if a.nx < 2 || a.ny < 2 || a.nx.checked_mul(a.ny).is_none_or(|n| n > 4_000_000) {
        return Err(exit::coded(exit::USAGE, "--nx and --ny must be at least 2 (and their product at most 4e6)"));
    }
    let loaded = robot_arg::load(a.robot.as_deref())?;
    let robot = &loaded.robot;
    let (lo, hi) = (robot.frame_min(), robot.frame_max());
    let required = WrenchBox::symmetric::<PlanarPose>(a.disturbance, 0.0);
    let grid = planar_grid(robot, (lo.x, hi.x), (lo.y, hi.y), a.nx, a.ny, a.phi, &required);
    let mut csv = String::from("x,y,margin,feasible\n");
    for (iy, y) in grid.ys.iter().enumerate() {
        for (ix, x) in grid.xs.iter().enumerate() {
            let m = grid.margin[iy * a.nx + ix];
            let _ = writeln!(
                csv,
                "{x:.5},{y:.5},{},{}",
                if m.is_finite() { format!("{m:.4}") } else { "nan".into() },
                u8::from(m >= 0.0)
            );
        }
    }
    match (&a.csv, &a.svg) {
        (Some(p), _) => {
            std::fs::write(p, &csv).map_err(|e| exit::coded(exit::ERROR, format!("{}: {e}", p.display())))?
        }
        (None, None) => out!("{csv}"),
        (None, Some(_)) => {}
    }
    if let Some(p) = &a.svg {
        let overlay = match (a.circle, &a.path) {
            (true, _) => {
                let c = Circle::new(cdpr_core::seed::CIRCLE_CENTRE, cdpr_core::seed::CIRCLE_RADIUS, 0.0, 1, 1.0, a.phi)
                    .map_err(|e| anyhow::anyhow!("the seed circle: {e}"))?;
                Some(overlay(robot, "circle", &c, &required))
            }
            (false, Some(file)) => {
                let path = crate::args::parse::path_file(file, 0.001, [0.0, 0.0])?;
                let name = file.file_name().map_or("path".into(), |n| n.to_string_lossy().into_owned());
                Some(overlay(robot, &name, &path, &required))
            }
            (false, None) => None,
        };
        let anchors = (0..4).map(|i| [robot.cable(i).anchor.x, robot.cable(i).anchor.y]).collect();
        let title = format!(
            "{}: wrench-feasible workspace at phi = {} rad, +-{} N ({:.0} % of the frame)",
            loaded.name,
            a.phi,
            a.disturbance,
            grid.feasible_fraction() * 100.0
        );
        let map = Map { title, xs: &grid.xs, ys: &grid.ys, margin: &grid.margin, anchors, overlay };
        let svg = map.svg()?;
        std::fs::write(p, svg).map_err(|e| exit::coded(exit::ERROR, format!("{}: {e}", p.display())))?;
        if let Some(o) = &map.overlay {
            let bad = o.feasible.iter().filter(|f| !**f).count();
            eprintln!("cdpr-cli: {}: {bad} of {} points are not wrench-feasible", o.name, o.feasible.len());
        }
    }
    eprintln!("cdpr-cli: {:.1} % of the {}x{} grid is wrench-feasible", grid.feasible_fraction() * 100.0, a.nx, a.ny);
    Ok(exit::OK)
}

/// The path's points, evenly spaced along its length, each judged for wrench feasibility at its own
/// pose (with its orientation) for the map's required wrench box.
fn overlay(
    robot: &cdpr_core::SeedRobot,
    name: &str,
    path: &dyn cdpr_core::trajectory::Path<3>,
    required: &WrenchBox<3>,
) -> Overlay {
    let len = path.length();
    let poses: Vec<SVector<f64, 3>> =
        (0..=OVERLAY_POINTS).map(|k| path.pose(len * k as f64 / OVERLAY_POINTS as f64)).collect();
    let feasible =
        poses.iter().map(|q| inverse(robot, q).is_ok_and(|kin| feasibility(robot, &kin, required).feasible)).collect();
    Overlay { name: name.to_string(), points: poses.iter().map(|q| [q[0], q[1]]).collect(), feasible, mark: None }
}
