//! `check circle | path FILE`: the pre-flight report of a trajectory without a bus: cable lengths,
//! planned tensions (holding the platform's weight where the file gives gravity), capacity margins and
//! motor speeds; `--json` for the data, `--svg` for the path over the wrench-feasible workspace map
//! (red where a sample fails). Exit 3 when a sample fails, as `run` would. `check circle` takes any
//! supported robot file; path files and the map are the seed type's.

use std::path::PathBuf;

use cdpr_core::nalgebra::SVector;
use cdpr_core::workspace::{WrenchBox, planar_grid};
use cdpr_core::{MotionPattern, PlanarPose, Robot, with_any_robot};
use clap::{Args, Subcommand};

use cdpr_core::control::ControlKind;
use cdpr_core::cycle::CycleConfig;
use cdpr_core::preflight::{self, Limits};
use cdpr_core::trajectory::plan::build;

use crate::args::limits::{PlanLimits, check_rate};
use crate::args::robot::{self as robot_arg, AnyLoaded};
use crate::args::shape::{CircleShape, PathShape};
use crate::exit;
use crate::plot::map::{Map, Overlay};

/// `check`'s trajectories.
#[derive(Subcommand, Debug)]
pub enum CheckCommand {
    /// The circle of `run circle`.
    Circle {
        #[command(flatten)]
        shape: CircleShape,
        #[command(flatten)]
        common: CheckCommon,
    },
    /// The path file of `run path`.
    Path {
        #[command(flatten)]
        shape: PathShape,
        #[command(flatten)]
        common: CheckCommon,
    },
}

/// Options shared by the checks (the same meaning as in `run`).
#[derive(Args, Debug)]
pub struct CheckCommon {
    /// Robot: `seed` (default), `seed-literal`, or a TOML description file.
    #[arg(long, value_name = "FILE")]
    pub robot: Option<String>,
    /// Include the ramp from this pose, X,Y[,PHI] (m, rad).
    #[arg(long, value_name = "X,Y[,PHI]", value_parser = crate::args::parse::pose, allow_hyphen_values = true)]
    pub from: Option<SVector<f64, 3>>,
    /// Control rate, Hz (the sampling of the check).
    #[arg(long, default_value_t = 200.0)]
    pub rate: f64,
    #[command(flatten)]
    pub plan: PlanLimits,
    /// Print the report as JSON, with every n-th sample's values (see --every).
    #[arg(long)]
    pub json: bool,
    /// Keep every n-th sample in the JSON report.
    #[arg(long, default_value_t = 10)]
    pub every: usize,
    /// Write a plot of the path over the frame.
    #[arg(long, value_name = "FILE.svg")]
    pub svg: Option<PathBuf>,
}

/// Runs `check`.
pub fn run(cmd: &CheckCommand) -> anyhow::Result<u8> {
    let c = match cmd {
        CheckCommand::Circle { common, .. } | CheckCommand::Path { common, .. } => common,
    };
    check_rate(c.rate)?;
    c.plan.validate()?;
    let any = robot_arg::load_any(c.robot.as_deref())?;
    if !any.is_seed_type() {
        if c.from.is_some() || c.svg.is_some() {
            return Err(exit::coded(
                exit::USAGE,
                format!(
                    "--from and --svg are the seed type's so far ({}); `workspace --robot FILE --circle` maps any robot",
                    any.name
                ),
            ));
        }
        return with_any_robot!(&any.robot, r => check_any(r, &any, cmd, c));
    }
    let (shape, timing) = match cmd {
        CheckCommand::Circle { shape, .. } => shape.build(c.plan.ramp())?,
        CheckCommand::Path { shape, .. } => shape.build(c.plan.ramp())?,
    };
    let loaded = robot_arg::load(c.robot.as_deref())?;
    let robot = &loaded.robot;
    let period = 1.0 / c.rate;
    let plan = build(robot, c.from.as_ref(), &shape, timing, c.plan.ramp(), period)
        .map_err(|e| exit::coded(exit::REFUSED, e.to_string()))?;
    // Judged for the default hybrid controller, whose corrections reach furthest, with the robot
    // file's platform as `run` uses it.
    let mut config = CycleConfig::new(ControlKind::Hybrid, period);
    config.platform = loaded.platform(c.plan.mass);
    let limits = Limits::of(robot, &config, c.plan.disturbance, c.plan.max_motor_speed);
    let keep = (c.json || c.svg.is_some()).then_some(if c.json { c.every.max(1) } else { 1 });
    let report = preflight::check(robot, &plan, &limits, keep);
    if let Some(path) = &c.svg {
        // The path over the wrench-feasible workspace at its first orientation, for the same disturbance.
        let (lo, hi) = (robot.frame_min(), robot.frame_max());
        let phi = plan.samples.first().map_or(0.0, |s| s.pose[2]);
        let required = WrenchBox::symmetric::<PlanarPose>(c.plan.disturbance, 0.0);
        let grid = planar_grid(robot, (lo.x, hi.x), (lo.y, hi.y), 80, 80, phi, &required);
        let mark = report
            .first_violation
            .as_ref()
            .map(|v| ([v.pose[0], v.pose[1]], format!("first failure: sample {}", v.sample)));
        let overlay = Overlay {
            name: shape.name().to_string(),
            points: report.per_sample.iter().map(|s| [s.pose[0], s.pose[1]]).collect(),
            feasible: report.per_sample.iter().map(|s| s.margin >= 0.0).collect(),
            mark,
        };
        let title = format!(
            "{}: {} on {} (min margin {:.2} N, +-{} N)",
            if report.ok { "ok" } else { "refused" },
            shape.name(),
            loaded.name,
            report.min_margin_n,
            c.plan.disturbance
        );
        let anchors = (0..4).map(|i| [robot.cable(i).anchor.x, robot.cable(i).anchor.y]).collect();
        let map = Map { title, xs: &grid.xs, ys: &grid.ys, margin: &grid.margin, anchors, overlay: Some(overlay) };
        std::fs::write(path, map.svg()?).map_err(|e| exit::coded(exit::ERROR, format!("{}: {e}", path.display())))?;
    }
    print(&report, shape.name(), &loaded.name, c)
}

/// `check circle` on a robot of another type: the circle on its pattern from its own start (no ramp),
/// judged for the hybrid controller with the file's platform.
fn check_any<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    loaded: &AnyLoaded,
    cmd: &CheckCommand,
    c: &CheckCommon,
) -> anyhow::Result<u8> {
    let period = 1.0 / c.rate;
    let (shape, name, timing): (Box<dyn cdpr_core::trajectory::Path<N>>, &'static str, _) = match cmd {
        CheckCommand::Circle { shape, .. } => {
            let (circle, timing) = shape.build_for(robot, c.plan.ramp())?;
            (Box::new(circle), "circle", timing)
        }
        CheckCommand::Path { shape, .. } => {
            let (path, timing) = shape.build_for::<P, N>(c.plan.ramp())?;
            (Box::new(path), "path", timing)
        }
    };
    let plan = cdpr_core::trajectory::plan::build_path(robot, None, &shape, name, timing, c.plan.ramp(), period)
        .map_err(|e| exit::coded(exit::REFUSED, e.to_string()))?;
    let platform = loaded.platform::<P, N>(c.plan.mass)?;
    let mut config = CycleConfig::new(ControlKind::Hybrid, period);
    config.platform = platform;
    let limits = Limits::of(robot, &config, c.plan.disturbance, c.plan.max_motor_speed);
    let report = preflight::check(robot, &plan, &limits, c.json.then_some(c.every.max(1)));
    print(&report, name, &loaded.name, c)
}

/// Prints the report (JSON or text) and gives the exit code: 3 when a sample fails.
fn print(report: &preflight::Report, shape: &str, robot: &str, c: &CheckCommon) -> anyhow::Result<u8> {
    if c.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        outln!("{} on {}: {} samples, {:.2} s", shape, robot, report.samples, report.duration_s);
        for (i, r) in report.lengths_m.iter().enumerate() {
            outln!("cable {} length   {:.4} .. {:.4} m", i + 1, r.min, r.max);
        }
        outln!("planned tension  {:.2} .. {:.2} N", report.tensions_n.min, report.tensions_n.max);
        outln!("capacity margin  {:.3} N minimum (+-{} N disturbance)", report.min_margin_n, c.plan.disturbance);
        outln!(
            "motor speed      {:.0} steps/s maximum (limit {:.0})",
            report.max_motor_speed,
            report.motor_speed_limit
        );
        match &report.first_violation {
            None => outln!("result           ok"),
            Some(v) => {
                outln!("result           refused: {} of {} samples fail; first: {v}", report.violations, report.samples)
            }
        }
    }
    Ok(if report.ok { exit::OK } else { exit::REFUSED })
}
