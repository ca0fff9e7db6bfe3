//! `simulate circle` on a robot file of any other type than the seed's: the file's own plant (its
//! platform, gravity and cables, with the unknown errors `--plant` and `--seed` draw) follows a circle
//! of `--radius` about `--center` (at height `--z` for spatial robots) through the same session.

use std::process::ExitCode;

use anyhow::Context as _;
use cdpr_core::cycle::{Cycle, CycleConfig};
use cdpr_core::platform::Platform;
use cdpr_core::session::{self, Session, SessionConfig};
use cdpr_core::trajectory::plan as plans;
use cdpr_core::trajectory::{Circle, Path, PatternCircle};
use cdpr_core::{MotionPattern, Robot, with_any_robot};
use cdpr_sim::{Plant, PlantConfig, run_plan};

use super::{CurveArg, Report, RobotInfo, SimulateArgs, kinds, print_json, print_table, report};
use crate::args::robot::AnyLoaded;
use crate::exit;

/// Runs `simulate` on `loaded`, a robot of another type than the seed's.
pub(super) fn run(args: &SimulateArgs, loaded: &AnyLoaded) -> anyhow::Result<ExitCode> {
    let t = loaded.robot.robot_type();
    let type_name = format!("{} with {} cables", t.pattern, t.cables);
    let refuse = |what: &str| {
        exit::coded(
            exit::USAGE,
            format!(
                "{what} runs the seed's type (planar-pose with 4 cables) so far; {} is {type_name}: \
                 `simulate circle` with --radius, --center and --z runs it",
                loaded.name
            ),
        )
    };
    if matches!(args.curve, CurveArg::Edge) {
        return Err(refuse("`simulate edge` (Table 5's curve)"));
    }
    if args.calibrate {
        return Err(refuse("--calibrate"));
    }
    if args.live.is_some() {
        return Err(refuse("--live"));
    }
    if args.out.is_some() {
        return Err(refuse("--out"));
    }
    let reports = with_any_robot!(&loaded.robot, r => simulate_robot(r, loaded, args))?;
    if !args.json {
        for r in &reports {
            print_table(r);
        }
    }
    print_json(args, &reports)?;
    Ok(ExitCode::SUCCESS)
}

/// Every controller `--control` asks for on a fresh plant of this robot.
fn simulate_robot<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    loaded: &AnyLoaded,
    args: &SimulateArgs,
) -> anyhow::Result<Vec<Report>> {
    let d = &loaded.description;
    let usage = |e: String| exit::coded(exit::USAGE, format!("{}: {e}", loaded.name));
    let turns = P::AXES.iter().any(|&a| a >= 3);
    let platform = d.platform_model::<P, N>().map_err(|e| usage(e.to_string()))?.unwrap_or_else(|| {
        // No [platform]: `--mass` on a table, turning (if it turns) like the seed's plate scaled to it.
        let inertia = if turns {
            args.plan.mass * cdpr_core::seed::PLATFORM_INERTIA / cdpr_core::seed::PLATFORM_MASS
        } else {
            0.0
        };
        Platform::on_table(args.plan.mass, inertia)
    });
    let sensor = d.sensor(robot).unwrap_or_else(|| cdpr_core::sensing::TensionSensor::nominal(robot));
    let errors = args.sim.plant(args.plan.disturbance);
    let plant_config = PlantConfig {
        errors: errors.errors,
        seed: errors.seed,
        disturbance: errors.disturbance,
        ..PlantConfig::for_platform(&platform)
    };

    // The circle's default centre: the middle of the file's frame where it gives one (a wall
    // plotter's region below its anchors), else the anchors' centroid: over a Hangprinter's low
    // anchors and at their mean height (not the middle of their bounding box, where its ceiling
    // cable would lean and the low ones pull down too steeply for f_max).
    let (lo, hi) = (robot.frame_min(), robot.frame_max());
    let mut centre = (lo + hi) * 0.5;
    if robot.layout().frame.is_none() {
        centre = robot.anchors().iter().sum::<cdpr_core::nalgebra::Vector3<f64>>() / M as f64;
    }
    if P::PLANAR && args.z.is_some() {
        return Err(usage("--z is the height of a spatial robot's circle; this robot is planar".into()));
    }
    let radius = args.radius.unwrap_or(0.25 * 0.5 * (hi.x - lo.x).min(hi.y - lo.y));
    let center = args.center.unwrap_or([centre.x, centre.y]);
    let z = args.z.unwrap_or(centre.z);
    let circle = Circle::new(center, radius, 0.0, 1, 1.0, 0.0).map_err(|e| usage(format!("circle: {e}")))?;
    let path = PatternCircle::<P>::new(circle, z).map_err(|e| usage(format!("circle: {e}")))?;
    let info = RobotInfo {
        robot: loaded.name.clone(),
        pattern: P::NAME,
        cables: M,
        radius_m: radius,
        center_m: center,
        z_m: (!P::PLANAR).then_some(z),
    };

    let period = 1.0 / args.rate;
    let mut reports = Vec::new();
    for kind in kinds(args.control) {
        let one = || -> anyhow::Result<Report> {
            let mut plant = Plant::new(robot, plant_config, Path::<N>::pose(&path, 0.0))
                .context("the start of the circle (inside the frame, with kinematics)")?;
            let located =
                session::locate(robot, &plant.readings().map(|r| r.position)).map_err(|e| anyhow::anyhow!("{e}"))?;
            let plan = plans::build_path(
                robot,
                Some(&located),
                path,
                "circle",
                args.plan.timing(args.speed),
                args.plan.ramp(),
                period,
            )
            .map_err(|e| exit::coded(exit::REFUSED, e.to_string()))?;
            let mut config = CycleConfig::new(kind, period);
            config.platform = platform;
            let cycle =
                Cycle::new(robot, config, sensor, located).map_err(|e| anyhow::anyhow!("controller settings: {e}"))?;
            let mut runner = Session::new(cycle, SessionConfig { stop_decel: args.stop_decel, ..Default::default() })
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            let cap = plan.samples.len() + (10.0 / period).ceil() as usize;
            let record = run_plan(robot, &mut plant, &plan, &mut runner, cap)?;
            let mut r = report(args, "circle", &circle, robot.limits(), kind, &record, &plan);
            r.robot = Some(info.clone());
            Ok(r)
        };
        reports.push(one().map_err(|e| anyhow::anyhow!("simulate {} on {}: {e:#}", kind.name(), loaded.name))?);
    }
    Ok(reports)
}
