//! `check circle | path FILE`: the pre-flight report of a trajectory without a bus: cable lengths,
//! planned tensions, capacity margins and motor speeds; `--json` for the data, `--svg` for a plot of
//! the path over the frame (red where a sample fails). Exit 3 when a sample fails, as `run` would.

use std::path::PathBuf;

use cdpr_core::nalgebra::SVector;
use clap::{Args, Subcommand};

use crate::plan_limits::PlanLimits;
use crate::preflight;
use crate::run::{CircleShape, PathShape};
use crate::svg::Svg;
use crate::traj;
use crate::traj::build_plan;
use crate::{exit, robot_arg};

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
    #[arg(long, value_name = "X,Y[,PHI]", value_parser = traj::parse_pose, allow_hyphen_values = true)]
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
    let (shape, timing, c) = match cmd {
        CheckCommand::Circle { shape, common } => {
            let (s, t) = shape.build(common.plan.ramp())?;
            (s, t, common)
        }
        CheckCommand::Path { shape, common } => {
            let (s, t) = shape.build(common.plan.ramp())?;
            (s, t, common)
        }
    };
    if !(c.rate > 0.0 && c.rate.is_finite()) {
        return Err(exit::coded(exit::USAGE, "--rate must be positive"));
    }
    c.plan.validate()?;
    let loaded = robot_arg::load(c.robot.as_deref())?;
    let robot = &loaded.robot;
    let period = 1.0 / c.rate;
    let plan = build_plan(robot, c.from.as_ref(), &shape, timing, c.plan.ramp(), period)?;
    // Judged for the default hybrid controller, whose corrections reach furthest.
    let control = cdpr_core::control::ControlConfig::new(cdpr_core::control::ControlKind::Hybrid);
    let limits = c.plan.preflight(robot, &control);
    let keep = (c.json || c.svg.is_some()).then_some(if c.json { c.every.max(1) } else { 1 });
    let report = preflight::check(robot, &plan, &limits, keep);
    if let Some(path) = &c.svg {
        let (lo, hi) = (robot.frame_min(), robot.frame_max());
        let mut svg = Svg::new((lo.x - 0.05, hi.x + 0.05), (lo.y - 0.05, hi.y + 0.05), 600.0);
        let anchors: Vec<[f64; 2]> =
            (0..=4).map(|i| [robot.cable(i % 4).anchor.x, robot.cable(i % 4).anchor.y]).collect();
        svg.polyline(&anchors, "#999", 1.0);
        for (i, a) in anchors.iter().take(4).enumerate() {
            svg.dot(a[0], a[1], 4.0, "#333");
            svg.text(a[0] + 0.01, a[1] + 0.01, &format!("A{}", i + 1));
        }
        let pts: Vec<[f64; 2]> = plan.samples.iter().map(|s| [s.pose[0], s.pose[1]]).collect();
        svg.polyline(&pts, "#2a6fdb", 2.0);
        for s in report.per_sample.iter().filter(|s| s.margin < 0.0) {
            svg.dot(s.pose[0], s.pose[1], 2.0, "#d62728");
        }
        if let Some(v) = &report.first_violation {
            svg.dot(v.pose[0], v.pose[1], 5.0, "#d62728");
            svg.text(v.pose[0] + 0.01, v.pose[1], &format!("first failure: sample {}", v.sample));
        }
        let title = format!(
            "{}: {} on {} (min margin {:.2} N)",
            if report.ok { "ok" } else { "refused" },
            shape.name(),
            loaded.name,
            report.min_margin_n
        );
        svg.text(lo.x - 0.04, hi.y + 0.03, &title);
        std::fs::write(path, svg.finish(&title))
            .map_err(|e| exit::coded(exit::ERROR, format!("{}: {e}", path.display())))?;
    }
    if c.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        outln!("{} on {}: {} samples, {:.2} s", shape.name(), loaded.name, report.samples, report.duration_s);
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
