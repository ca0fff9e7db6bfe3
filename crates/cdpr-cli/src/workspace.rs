//! `workspace`: the wrench-feasible workspace of any supported robot on a grid over the frame's x and y
//! (planar robots at one orientation; spatial ones on a horizontal slice at `--z`), the platform's
//! weight included where the file gives gravity, as CSV (`x,y,margin,feasible`, m and N), as an SVG map
//! (capacity margin with a colour bar, the infeasible region grey, the anchors, and the planned
//! trajectory with its infeasible samples red) and as a JSON summary.

use std::fmt::Write as _;
use std::path::PathBuf;

use cdpr_core::kinematics::inverse;
use cdpr_core::nalgebra::SVector;
use cdpr_core::platform::Platform;
use cdpr_core::trajectory::{Circle, PatternCircle};
use cdpr_core::workspace::{WrenchBox, axis_of, feasibility_with_weight, slice_grid};
use cdpr_core::{MotionPattern, PlanarPose, Robot, with_any_robot};
use clap::Args;

use crate::args::robot::{self as robot_arg, AnyLoaded};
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
    /// Platform orientation phi about the normal, rad (pose patterns).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub phi: f64,
    /// Height of the slice, m (spatial robots; default the middle of the frame).
    #[arg(long, allow_hyphen_values = true)]
    pub z: Option<f64>,
    /// Print a JSON summary (the robot, the slice, the feasible fraction) on stdout instead of the CSV.
    #[arg(long)]
    pub json: bool,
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
    /// Draw the seed circle (eq. 7: R = 350 mm about (-125, -110) mm) on the map (at the slice's height
    /// for spatial robots).
    #[arg(long, conflicts_with = "path")]
    pub circle: bool,
    /// Draw this path on the map: CSV (x,y[,phi] with units in the header) or SVG path data in mm
    /// (as `run path` reads it with its default `--svg-scale`); planar-pose robots.
    #[arg(long, value_name = "FILE")]
    pub path: Option<PathBuf>,
}

/// Runs `workspace`.
pub fn run(a: &WorkspaceArgs) -> anyhow::Result<u8> {
    // Checked: a product past usize would wrap in a release build and ask for a wrong-sized grid.
    if a.nx < 2 || a.ny < 2 || a.nx.checked_mul(a.ny).is_none_or(|n| n > 4_000_000) {
        return Err(exit::coded(exit::USAGE, "--nx and --ny must be at least 2 (and their product at most 4e6)"));
    }
    if !a.phi.is_finite() || a.z.is_some_and(|z| !z.is_finite()) || !(a.disturbance >= 0.0) {
        return Err(exit::coded(exit::USAGE, "--phi and --z must be finite, --disturbance finite and not negative"));
    }
    let loaded = robot_arg::load_any(a.robot.as_deref())?;
    with_any_robot!(&loaded.robot, r => map(r, &loaded, a))
}

/// The map of one robot type: the grid over the frame's x and y, the rest of the pose from the slice.
fn map<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    loaded: &AnyLoaded,
    a: &WorkspaceArgs,
) -> anyhow::Result<u8> {
    let usage = |m: String| exit::coded(exit::USAGE, m);
    let platform = loaded
        .description
        .platform_model::<P, N>()
        .map_err(|e| usage(format!("robot description: {}", e.with_path(&loaded.name))))?;
    // The weight counts wherever the file gives gravity: it is part of every wrench the cables hold.
    let weight = platform.as_ref().filter(|p| p.has_gravity());
    let (lo, hi) = (robot.frame_min(), robot.frame_max());
    let axis = axis_of::<P, N>;
    let mut rest = SVector::<f64, N>::zeros();
    let z = match (axis(2), a.z) {
        (Some(i), z) => {
            rest[i] = z.unwrap_or(0.5 * (lo.z + hi.z));
            Some(rest[i])
        }
        (None, Some(_)) => return Err(usage(format!("--z slices spatial robots; {} is planar", P::NAME))),
        (None, None) => None,
    };
    match axis(5) {
        Some(i) => rest[i] = a.phi,
        None if a.phi != 0.0 => return Err(usage(format!("--phi: a {} platform does not turn", P::NAME))),
        None => {}
    }
    let required = WrenchBox::symmetric::<P>(a.disturbance, 0.0);
    let grid = slice_grid(robot, (lo.x, hi.x), (lo.y, hi.y), a.nx, a.ny, &rest, &required, weight);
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
    match (&a.csv, &a.svg, a.json) {
        (Some(p), _, _) => {
            std::fs::write(p, &csv).map_err(|e| exit::coded(exit::ERROR, format!("{}: {e}", p.display())))?
        }
        (None, None, false) => out!("{csv}"),
        _ => {}
    }
    if let Some(p) = &a.svg {
        let overlay = match (a.circle, &a.path) {
            (true, _) => {
                let c = Circle::new(cdpr_core::seed::CIRCLE_CENTRE, cdpr_core::seed::CIRCLE_RADIUS, 0.0, 1, 1.0, a.phi)
                    .map_err(|e| anyhow::anyhow!("the seed circle: {e}"))?;
                let c = PatternCircle::<P>::new(c, z.unwrap_or(0.0))
                    .map_err(|e| anyhow::anyhow!("the seed circle: {e}"))?;
                Some(overlay(robot, "circle", &c, &required, weight))
            }
            (false, Some(file)) => {
                if P::NAME != <PlanarPose as MotionPattern<3>>::NAME {
                    return Err(usage(format!(
                        "--path files hold planar poses (x, y, phi); {} is {}",
                        loaded.name,
                        P::NAME
                    )));
                }
                let path = crate::args::parse::path_file(file, 0.001, [0.0, 0.0])?;
                let name = file.file_name().map_or("path".into(), |n| n.to_string_lossy().into_owned());
                // A planar pose's coordinates are the file's (x, y, phi).
                let poses = resample(&path, |q: SVector<f64, 3>| SVector::<f64, N>::from_fn(|i, _| q[i]));
                Some(judge(robot, &name, poses, &required, weight))
            }
            (false, None) => None,
        };
        let anchors = robot.anchors().iter().map(|p| [p.x, p.y]).collect();
        // A file by its name: a long path would run off the title.
        let shown = std::path::Path::new(&loaded.name)
            .file_name()
            .map_or(loaded.name.clone(), |n| n.to_string_lossy().into_owned());
        let pct = grid.feasible_fraction() * 100.0;
        let title = match (z, weight) {
            // A table robot's title, as the seed's has always been.
            (None, None) => format!(
                "{shown}: wrench-feasible workspace at phi = {} rad, +-{} N ({pct:.0} % of the frame)",
                a.phi, a.disturbance
            ),
            // Shorter, so that the slice and the weight fit the map's width.
            _ => {
                let turns = axis(5).is_some();
                let at = match z {
                    Some(z) if a.phi != 0.0 => format!(" at z = {z} m, phi = {} rad,", a.phi),
                    Some(z) => format!(" at z = {z} m,"),
                    None if turns => format!(" at phi = {} rad,", a.phi),
                    None => String::new(),
                };
                let w = if weight.is_some() { " and the weight" } else { "" };
                format!("{shown}: wrench-feasible{at} for +-{} N{w} ({pct:.0} %)", a.disturbance)
            }
        };
        let map = Map { title, xs: &grid.xs, ys: &grid.ys, margin: &grid.margin, anchors, overlay };
        let svg = map.svg()?;
        std::fs::write(p, svg).map_err(|e| exit::coded(exit::ERROR, format!("{}: {e}", p.display())))?;
        if let Some(o) = &map.overlay {
            let bad = o.feasible.iter().filter(|f| !**f).count();
            eprintln!("cdpr-cli: {}: {bad} of {} points are not wrench-feasible", o.name, o.feasible.len());
        }
    }
    if a.json {
        let summary = serde_json::json!({
            "robot": loaded.name,
            "pattern": P::NAME,
            "cables": M,
            "nx": a.nx,
            "ny": a.ny,
            "z_m": z,
            "phi_rad": a.phi,
            "disturbance_n": a.disturbance,
            "weight": weight.is_some(),
            "feasible_fraction": grid.feasible_fraction(),
        });
        outln!("{}", serde_json::to_string_pretty(&summary)?);
    }
    eprintln!("cdpr-cli: {:.1} % of the {}x{} grid is wrench-feasible", grid.feasible_fraction() * 100.0, a.nx, a.ny);
    Ok(exit::OK)
}

/// `path`'s poses at [`OVERLAY_POINTS`] + 1 points evenly spaced along its length, mapped to the
/// robot's coordinates by `to`.
fn resample<const K: usize, const N: usize>(
    path: &dyn cdpr_core::trajectory::Path<K>,
    to: impl Fn(SVector<f64, K>) -> SVector<f64, N>,
) -> Vec<SVector<f64, N>> {
    let len = path.length();
    (0..=OVERLAY_POINTS).map(|k| to(path.pose(len * k as f64 / OVERLAY_POINTS as f64))).collect()
}

/// The path's points, evenly spaced along its length, each judged for wrench feasibility at its own
/// pose (with its orientation) for the map's required wrench box.
fn overlay<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    name: &str,
    path: &dyn cdpr_core::trajectory::Path<N>,
    required: &WrenchBox<N>,
    weight: Option<&Platform>,
) -> Overlay {
    judge(robot, name, resample(path, |q| q), required, weight)
}

/// Each pose's wrench feasibility (with the weight, where it counts) and its x, y on the map.
fn judge<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    name: &str,
    poses: Vec<SVector<f64, N>>,
    required: &WrenchBox<N>,
    weight: Option<&Platform>,
) -> Overlay {
    let (ix, iy) = (axis_of::<P, N>(0), axis_of::<P, N>(1));
    let feasible = poses
        .iter()
        .map(|q| inverse(robot, q).is_ok_and(|kin| feasibility_with_weight(robot, &kin, required, weight).feasible))
        .collect();
    let points = poses.iter().map(|q| [ix.map_or(0.0, |i| q[i]), iy.map_or(0.0, |i| q[i])]).collect();
    Overlay { name: name.to_string(), points, feasible, mark: None }
}
