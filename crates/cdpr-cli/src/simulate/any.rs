//! `simulate circle` on a robot file of any other type than the seed's: the file's own plant (its
//! platform, gravity and cables, with the unknown errors `--plant` and `--seed` draw) follows a circle
//! of `--radius` about `--center` (at height `--z` for spatial robots) through the same session.

use std::process::ExitCode;

use anyhow::Context as _;
use cdpr_core::cycle::{Cycle, CycleConfig};
use cdpr_core::session::{self, Session, SessionConfig};
use cdpr_core::trajectory::Path;
use cdpr_core::trajectory::plan as plans;
use cdpr_core::{MotionPattern, Robot, with_any_robot};
use cdpr_sim::{Plant, run_plan};

use super::{CurveArg, Report, RobotInfo, SimulateArgs, kinds, print_json, print_table, report};
use crate::args::robot::AnyLoaded;
use crate::args::shape::pattern_circle;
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
    let platform = loaded.platform::<P, N>(args.plan.mass)?;
    let sensor = d.sensor(robot).unwrap_or_else(|| cdpr_core::sensing::TensionSensor::nominal(robot));
    let plant_config = loaded.plant_config::<P, N>(args.sim.plant(args.plan.disturbance), args.plan.mass)?;

    let path =
        pattern_circle(robot, args.center, args.radius, args.z, 0.0, 1, 1.0).map_err(|e| usage(format!("{e:#}")))?;
    let circle = *path.circle();
    let info = RobotInfo {
        robot: loaded.name.clone(),
        pattern: P::NAME,
        cables: M,
        radius_m: circle.radius(),
        center_m: circle.center(),
        z_m: (!P::PLANAR).then_some(path.z()),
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
