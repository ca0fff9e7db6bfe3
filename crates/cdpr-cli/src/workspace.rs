//! `workspace`: the wrench-feasible workspace at one orientation on a grid over the frame, as CSV
//! (`x,y,margin,feasible`, m and N) and as an SVG map (green feasible, shaded by margin; grey not).

use std::fmt::Write as _;
use std::path::PathBuf;

use cdpr_core::PlanarPose;
use cdpr_core::workspace::{WrenchBox, planar_grid};
use clap::Args;

use crate::svg::Svg;
use crate::{exit, robot_arg};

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
}

/// Runs `workspace`.
pub fn run(a: &WorkspaceArgs) -> anyhow::Result<u8> {
    if a.nx < 2 || a.ny < 2 || a.nx * a.ny > 4_000_000 {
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
        let mut svg = Svg::new((lo.x, hi.x), (lo.y, hi.y), 600.0);
        let (dx, dy) = ((hi.x - lo.x) / (a.nx - 1) as f64, (hi.y - lo.y) / (a.ny - 1) as f64);
        let best = grid.margin.iter().copied().filter(|m| m.is_finite()).fold(0.0f64, f64::max).max(1e-9);
        for (iy, y) in grid.ys.iter().enumerate() {
            for (ix, x) in grid.xs.iter().enumerate() {
                let m = grid.margin[iy * a.nx + ix];
                let fill = if m >= 0.0 {
                    let u = (m / best).clamp(0.0, 1.0);
                    format!(
                        "rgb({},{},{})",
                        (200.0 - 160.0 * u) as u8,
                        (230.0 - 60.0 * u) as u8,
                        (200.0 - 160.0 * u) as u8
                    )
                } else {
                    "rgb(235,235,235)".to_string()
                };
                svg.cell(*x, *y, dx, dy, &fill);
            }
        }
        for i in 0..4 {
            let c = robot.cable(i);
            svg.dot(c.anchor.x, c.anchor.y, 4.0, "#333");
            svg.text(c.anchor.x, c.anchor.y, &format!("A{}", i + 1));
        }
        let title = format!(
            "{}: wrench-feasible workspace at phi = {} rad, +-{} N ({:.0} % of the frame)",
            loaded.name,
            a.phi,
            a.disturbance,
            grid.feasible_fraction() * 100.0
        );
        std::fs::write(p, svg.finish(&title)).map_err(|e| exit::coded(exit::ERROR, format!("{}: {e}", p.display())))?;
    }
    eprintln!("cdpr-cli: {:.1} % of the {}x{} grid is wrench-feasible", grid.feasible_fraction() * 100.0, a.nx, a.ny);
    Ok(exit::OK)
}
