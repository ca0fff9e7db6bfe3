//! `run circle | path FILE | goto X Y [PHI]`: locate, plan, pre-flight check, arm, the session on the
//! bus (a serial port, the pty of `mock-bus`, `--mock`) or on the firmware, the summary.
//!
//! This module parses and prints; the session (`cdpr_core::session`) runs the cycle, and
//! `cdpr_host::run` drives it on the bus.

use std::cell::RefCell;
use std::io::IsTerminal as _;
use std::path::PathBuf;

use anyhow::Context as _;
use cdpr_core::control::ControlKind;
use cdpr_core::cycle::{Cycle, CycleConfig};
use cdpr_core::nalgebra::SVector;
use cdpr_core::preflight::{self, Limits};
use cdpr_core::sensing::TensionSensor;
use cdpr_core::session::{self, SampledPlan, Session, SessionConfig};
use cdpr_core::trajectory::Path;
use cdpr_core::trajectory::plan::{self as plans, Shape, Timing};
use cdpr_core::{MotionPattern, PlanarPose, Robot, with_any_robot};
use cdpr_host::firmware;
use cdpr_host::rig::{Rig, Target};
use cdpr_host::run::{RunHooks, follow};
use cdpr_host::shell::{self, reading};
use cdpr_host::stats::LoopStats;
use cdpr_servo::ServoId;
use cdpr_sim::PlantConfig;
use clap::{Args, Subcommand};
use serde::Serialize;

use crate::args::bus::{BusArgs, serial_options};
use crate::args::limits::{PlanLimits, check_rate};
use crate::args::parse;
use crate::args::robot::{self as robot_arg, AnyLoaded, LoadedRobot};
use crate::args::shape::{CircleShape, PathShape, check_speed};
use crate::args::sim::SimArgs;
use crate::exit;
use crate::mcap_log::{Geometry, LogInfo, LogStats, Logger};
use crate::progress::Progress;

/// `run`'s trajectories.
#[derive(Subcommand, Debug)]
pub enum RunCommand {
    /// A circle: the seed paper's (eq. 7, X = R cos(s) + x', Y = R sin(s) + y') for the seed; any
    /// other robot its own default circle (`--radius`, `--center`, `--z`).
    Circle(CircleArgs),
    /// A path from a file: CSV with a header naming each column and its unit (`x_mm,y_mm[,phi_deg]`;
    /// spatial robots `z_mm` too), or for planar robots SVG path data (M L H V C S Q T Z).
    Path(PathArgs),
    /// A straight move to a pose.
    Goto(GotoArgs),
}

/// Where to run and how (shared by all trajectories).
#[derive(Args, Debug, Clone)]
pub struct Common {
    /// Robot: `seed` (default), `seed-literal`, or a TOML description file (see `config`).
    #[arg(long, value_name = "FILE")]
    pub robot: Option<String>,
    /// Where the servos are.
    #[command(flatten)]
    pub bus: BusArgs,
    /// With --mock: run on the wall clock with wire-time emulation instead of simulated time.
    #[arg(long, requires = "mock")]
    pub realtime: bool,
    /// With --mock: where the simulated platform rests at the start, in the robot pattern's
    /// coordinates, m and rad (the seed's X,Y[,PHI]; default: the trajectory's start; for `goto`, the
    /// centre of the frame).
    #[arg(long, value_name = "X,Y[,...]", value_parser = parse::coordinates, allow_hyphen_values = true)]
    pub start: Option<parse::Coordinates>,
    /// With --mock: the simulated plant (its seed and kind; its disturbance is --disturbance).
    #[command(flatten)]
    pub sim: SimArgs,
    /// Controller.
    #[arg(long, default_value = "hybrid", value_parser = ["position", "tension", "hybrid"])]
    pub control: String,
    /// Control rate, Hz (at most 5000).
    #[arg(long, default_value_t = 200.0)]
    pub rate: f64,
    /// Write an MCAP log (Foxglove; channels in docs/logs.md).
    #[arg(long, value_name = "FILE.mcap")]
    pub log: Option<PathBuf>,
    /// Serve the log's channels live over the Foxglove WebSocket protocol on HOST:PORT (default
    /// 127.0.0.1:8765) while the run goes on (with --mock: needs --realtime).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = crate::live::DEFAULT_ADDR)]
    pub live: Option<String>,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// No progress output on stderr.
    #[arg(long, short)]
    pub quiet: bool,
    #[command(flatten)]
    pub plan: PlanLimits,
    /// Refuse hybrid control on a robot file without a load calibration (else it warns).
    #[arg(long)]
    pub require_calibration: bool,
    /// Deceleration of a controlled stop (Ctrl-C, safety), m/s^2.
    #[arg(long, default_value_t = 0.5)]
    pub stop_decel: f64,
    /// The port is cdpr firmware's host link (an Arduino Mega or a Cortex-M running the cycle on its
    /// own servo bus): upload the robot, stream the plan, follow its telemetry. `--rate` is then the
    /// firmware's loop rate (the Mega's cycle allows 20 Hz, docs/firmware.md). Without it, a port on
    /// which no servo answers is asked for firmware by a hello.
    #[arg(long, requires = "port")]
    pub firmware: bool,
    /// Baud rate of the firmware's host link, bit/s (the Mega's USB serial runs at 500 000).
    #[arg(long, default_value_t = 500_000, requires = "port")]
    pub link_baud: u32,
}

/// `run circle`.
#[derive(Args, Debug)]
pub struct CircleArgs {
    #[command(flatten)]
    pub shape: CircleShape,
    #[command(flatten)]
    pub common: Common,
}

/// `run path FILE`.
#[derive(Args, Debug)]
pub struct PathArgs {
    #[command(flatten)]
    pub shape: PathShape,
    #[command(flatten)]
    pub common: Common,
}

/// `run goto X Y [PHI]`.
#[derive(Args, Debug)]
pub struct GotoArgs {
    /// The pose in the robot pattern's coordinates, m and rad: the seed's X Y [PHI]; a spatial
    /// robot's X Y Z [ALPHA BETA GAMMA]. Angles left out are 0.
    #[arg(allow_negative_numbers = true, num_args = 2..=6, required = true, value_name = "COORD")]
    pub pose: Vec<f64>,
    /// Speed, m/s.
    #[arg(long, default_value_t = 0.05)]
    pub speed: f64,
    #[command(flatten)]
    pub common: Common,
}

/// The summary printed at the end (`--json`: this object).
#[derive(Serialize)]
struct Summary {
    robot: String,
    control: String,
    port: String,
    trajectory: &'static str,
    start_pose: Vec<f64>,
    preflight: PreflightSummary,
    #[serde(flatten)]
    stats: LoopStats,
    log: Option<LogStats>,
    log_error: Option<String>,
}

#[derive(Serialize)]
struct PreflightSummary {
    min_margin_n: f64,
    max_motor_speed: f64,
    tension_planned_n: [f64; 2],
}

/// What to follow after the ramp from where the platform is.
enum Motion {
    /// A shape, after a ramp to its start.
    Follow {
        /// The shape.
        shape: Shape<3>,
        /// Its timing.
        timing: Timing,
    },
    /// A straight move to a pose.
    MoveTo {
        /// The pose.
        pose: SVector<f64, 3>,
        /// Its timing.
        timing: Timing,
    },
}

/// What a run of any robot type follows after the ramp from where the platform is: a shape (a
/// circle or a polyline behind the path trait, its name and timing), or a straight move to a pose.
enum AnyMotion<const N: usize> {
    Follow(Box<dyn Path<N>>, &'static str, Timing),
    MoveTo(SVector<f64, N>, Timing),
}

/// What every `run` settles before it touches a port: the robot, the controller, the cycle.
pub struct Prepared {
    /// The robot.
    pub loaded: LoadedRobot,
    /// Control period, s.
    pub period: f64,
    /// The cycle's configuration (the robot file's platform).
    pub config: CycleConfig,
}

/// Runs a `run` subcommand.
pub fn run(cmd: &RunCommand) -> anyhow::Result<u8> {
    let common = match cmd {
        RunCommand::Circle(a) => &a.common,
        RunCommand::Path(a) => &a.common,
        RunCommand::Goto(a) => &a.common,
    };
    check_common(common)?;
    let any = robot_arg::load_any(common.robot.as_deref())?;
    if !any.is_seed_type() {
        return run_any(cmd, common, &any);
    }
    let motion = match cmd {
        RunCommand::Circle(a) => {
            let (shape, timing) = a.shape.build(a.common.plan.ramp())?;
            Motion::Follow { shape, timing }
        }
        RunCommand::Path(a) => {
            let (shape, timing) = a.shape.build(a.common.plan.ramp())?;
            Motion::Follow { shape, timing }
        }
        RunCommand::Goto(a) => {
            check_speed(a.speed)?;
            let pose = SVector::from_column_slice(&any.pose_from::<PlanarPose, 3>(
                "run goto",
                Some(&a.pose),
                SVector::zeros(),
            )?);
            Motion::MoveTo { pose, timing: a.common.plan.timing(a.speed) }
        }
    };
    let p = prepare(common)?;
    if common.firmware {
        return firmware(common, &p, &motion);
    }
    let robot = &p.loaded.robot;
    let plant_base = p.loaded.plant_base();
    let default_start = match &motion {
        Motion::Follow { shape, .. } => shape.start(),
        Motion::MoveTo { .. } => robot.centre_pose(),
    };
    let start =
        any.pose_from::<PlanarPose, 3>("--start", common.start.as_ref().map(|s| s.0.as_slice()), default_start)?;
    let plan_from = |current: &SVector<f64, 3>| plan_for(common, robot, &motion, current, p.period);
    let through_firmware = || firmware(common, &p, &motion);
    on_bus(
        common,
        BusRun {
            robot,
            name: &p.loaded.name,
            config: p.config,
            sensor: p.loaded.sensor_or_nominal(),
            period: p.period,
            plant: (&plant_base, common.sim.plant(common.plan.disturbance), start),
            plan_for: &plan_from,
            firmware: Some(&through_firmware),
        },
    )
}

/// `run` on a robot of another type than the seed's: `run circle` (its own default circle, or
/// `--radius`, `--center`, `--z`), `run path FILE` (a CSV of the pattern's columns; SVG for planar
/// robots) or `run goto` (a pose in its coordinates) on the bus or the mock, whose plant is the
/// file's robot.
fn run_any(cmd: &RunCommand, c: &Common, any: &AnyLoaded) -> anyhow::Result<u8> {
    let t = any.robot.robot_type();
    if c.firmware {
        return Err(exit::coded(
            exit::USAGE,
            format!(
                "the firmware is built for the seed's type (planar-pose with 4 cables) so far; {} is {} with {} \
                 cables: run it on the servo bus (--port) or --mock",
                any.name, t.pattern, t.cables
            ),
        ));
    }
    with_any_robot!(&any.robot, r => follow_any(c, cmd, any, r))
}

/// `run circle`, `run path` or `run goto` on `robot`, of any type.
fn follow_any<P: MotionPattern<N>, const N: usize, const M: usize>(
    c: &Common,
    cmd: &RunCommand,
    any: &AnyLoaded,
    robot: &Robot<P, N, M>,
) -> anyhow::Result<u8> {
    let kind = ControlKind::parse(&c.control).context("unknown controller")?;
    let period = 1.0 / c.rate;
    let mut config = CycleConfig::new(kind, period);
    config.platform = any.platform::<P, N>(c.plan.mass)?;
    let sensor = any.description.sensor(robot);
    check_calibration(c, &any.name, sensor.is_some(), kind)?;
    let ramp = c.plan.ramp();
    // The shape: a circle (Copy) or a polyline behind the path trait, after a ramp from where the
    // platform is; or a straight move to a pose. The mock starts on the shape, or (goto) at the
    // centre of the robot's default circle.
    let motion: AnyMotion<N> = match cmd {
        RunCommand::Circle(a) => {
            let (circle, timing) = a.shape.build_for(robot, ramp)?;
            AnyMotion::Follow(Box::new(circle), "circle", timing)
        }
        RunCommand::Path(a) => {
            let (path, timing) = a.shape.build_for::<P, N>(ramp)?;
            AnyMotion::Follow(Box::new(path), "path", timing)
        }
        RunCommand::Goto(a) => {
            check_speed(a.speed)?;
            let to = SVector::<f64, N>::from_column_slice(&any.pose_from::<P, N>(
                "run goto",
                Some(&a.pose),
                robot.centre_pose(),
            )?);
            AnyMotion::MoveTo(to, c.plan.timing(a.speed))
        }
    };
    let plan_from = |current: &SVector<f64, N>| -> anyhow::Result<(&'static str, SampledPlan<N>)> {
        match &motion {
            AnyMotion::Follow(path, name, timing) => {
                let plan =
                    plans::build_path(robot, Some(current), path, name, *timing, ramp, period).map_err(refused)?;
                Ok((*name, plan))
            }
            AnyMotion::MoveTo(to, timing) => {
                Ok(("goto", plans::move_to(robot, current, to, *timing, period).map_err(refused)?))
            }
        }
    };
    // Where the robot works: its default circle's centre (a spatial robot's frame centre may lie
    // where no tensions hold it, up by its ceiling anchors).
    let (centre, _, height) = plans::default_circle(robot);
    let working: Vec<f64> = if P::PLANAR { centre.to_vec() } else { vec![centre[0], centre[1], height] };
    let working = SVector::from_column_slice(&any.pose_from::<P, N>(
        "the working centre",
        Some(&working),
        robot.centre_pose(),
    )?);
    let default_start = match &motion {
        AnyMotion::Follow(path, _, _) => path.pose(0.0),
        AnyMotion::MoveTo(..) => working,
    };
    let start = any.pose_from::<P, N>("--start", c.start.as_ref().map(|s| s.0.as_slice()), default_start)?;
    let plant = any.plant_config::<P, N>(c.sim.plant(c.plan.disturbance), c.plan.mass)?;
    on_bus(
        c,
        BusRun {
            robot,
            name: &any.name,
            config,
            sensor: sensor.unwrap_or_else(|| TensionSensor::nominal(robot)),
            period,
            plant: (robot, plant, start),
            plan_for: &plan_from,
            firmware: None,
        },
    )
}

/// A plan the planner refuses: a motor limit or a sampling problem is the arguments' (usage), the
/// rest the robot's (refused).
fn refused(e: plans::PlanError) -> anyhow::Error {
    match e {
        plans::PlanError::MotorLimit(_) | plans::PlanError::Sampling(_) => exit::coded(exit::USAGE, e.to_string()),
        _ => exit::coded(exit::REFUSED, e.to_string()),
    }
}

/// Checks the arguments every robot type shares.
fn check_common(c: &Common) -> anyhow::Result<()> {
    check_rate(c.rate)?;
    if !(c.stop_decel > 0.0 && c.stop_decel.is_finite()) {
        return Err(exit::coded(
            exit::USAGE,
            format!("--stop-decel {} must be a positive number of m/s^2", c.stop_decel),
        ));
    }
    c.plan.validate()?;
    if c.live.is_some() && c.bus.mock && !c.realtime {
        return Err(exit::coded(
            exit::USAGE,
            "--live with --mock needs --realtime (simulated time runs far ahead of a viewer)",
        ));
    }
    Ok(())
}

/// Loads the robot of the seed's type and settles its cycle.
fn prepare(c: &Common) -> anyhow::Result<Prepared> {
    let loaded = robot_arg::load(c.robot.as_deref())?;
    let kind = ControlKind::parse(&c.control).context("unknown controller")?;
    let period = 1.0 / c.rate;
    let mut config = CycleConfig::new(kind, period);
    config.platform = loaded.platform(c.plan.mass);
    check_calibration(c, &loaded.name, loaded.sensor.is_some(), kind)?;
    Ok(Prepared { loaded, period, config })
}

/// The plan from `current`: a ramp to the start, then the trajectory (or the move, for `goto`).
fn plan_for(
    c: &Common,
    robot: &cdpr_core::SeedRobot,
    motion: &Motion,
    current: &SVector<f64, 3>,
    period: f64,
) -> anyhow::Result<(&'static str, SampledPlan<3>)> {
    Ok(match motion {
        Motion::Follow { shape, timing } => {
            (shape.name(), plans::build(robot, Some(current), shape, *timing, c.plan.ramp(), period).map_err(refused)?)
        }
        Motion::MoveTo { pose, timing } => {
            ("goto", plans::move_to(robot, current, pose, *timing, period).map_err(refused)?)
        }
    })
}

/// Hybrid control senses tension through the servos' loads: without a load calibration it runs on
/// the SM30's nominal figures (a few newtons off, docs/calibration.md).
fn check_calibration(c: &Common, name: &str, calibrated: bool, kind: ControlKind) -> anyhow::Result<()> {
    if kind == ControlKind::Hybrid && !calibrated {
        let msg = format!(
            "{name} has no load calibration: hybrid control runs on the SM30's nominal load-to-tension figures \
             (run `cdpr-cli calibrate load` to fit the servos)"
        );
        if c.require_calibration {
            return Err(exit::coded(exit::REFUSED, format!("--require-calibration: {msg}")));
        }
        eprintln!("cdpr-cli: warning: {msg}");
    }
    Ok(())
}

/// Pre-flight: refuses a plan before anything reaches the bus.
fn preflight<P: MotionPattern<N>, const N: usize, const M: usize>(
    c: &Common,
    robot: &Robot<P, N, M>,
    config: &CycleConfig,
    plan: &SampledPlan<N>,
) -> anyhow::Result<preflight::Report> {
    let limits = Limits::of(robot, config, c.plan.disturbance, c.plan.max_motor_speed);
    let report = preflight::check(robot, plan, &limits, None);
    if let Some(v) = &report.first_violation {
        if c.json {
            let j = serde_json::json!({ "outcome": "refused", "message": v.to_string(), "first_violation": v, "violations": report.violations, "samples": report.samples });
            outln!("{}", serde_json::to_string_pretty(&j)?);
        }
        return Err(exit::coded(
            exit::REFUSED,
            format!(
                "refused by the pre-flight check ({} of {} samples fail); first: {v}",
                report.violations, report.samples
            ),
        ));
    }
    Ok(report)
}

/// The log (file, live view, or both) of a run of `plan` at `rate_hz` of robot `name` drawn as
/// `geometry`, if asked for.
pub fn start_logger<const N: usize>(
    c: &Common,
    name: &str,
    geometry: Geometry,
    plan: &SampledPlan<N>,
    rate_hz: f64,
) -> anyhow::Result<Option<Logger>> {
    let live = c.live.as_deref().map(crate::live::Live::start_for_log).transpose()?;
    Ok(match (&c.log, live) {
        (None, None) => None,
        (p, live) => {
            let info = LogInfo {
                robot: name.to_string(),
                control: c.control.clone(),
                rate_hz,
                path: geometry.path(plan),
                plan_samples: plan.samples.len(),
            };
            Some(Logger::start(p.as_deref(), geometry, info, live)?)
        }
    })
}

/// The plan from where the platform is (a ramp to the start, then the trajectory).
type PlanFrom<'a, const N: usize> = dyn Fn(&SVector<f64, N>) -> anyhow::Result<(&'static str, SampledPlan<N>)> + 'a;

/// What a run on the bus needs of its robot, of any type.
struct BusRun<'a, P: MotionPattern<N>, const N: usize, const M: usize> {
    /// The controller's robot.
    robot: &'a Robot<P, N, M>,
    /// Its name (`seed` or the file).
    name: &'a str,
    /// The cycle's configuration.
    config: CycleConfig,
    /// The controller's tension sensor.
    sensor: TensionSensor<M>,
    /// Control period, s.
    period: f64,
    /// `--mock`: the robot whose truth the simulated plant keeps, the plant, and where it starts.
    plant: (&'a Robot<P, N, M>, PlantConfig, Vec<f64>),
    /// The plan from where the platform is.
    plan_for: &'a PlanFrom<'a, N>,
    /// A port on which no servo answers may be cdpr firmware's link: the run through it, if this
    /// robot runs there.
    firmware: Option<&'a dyn Fn() -> anyhow::Result<u8>>,
}

/// The run on a bus: a serial port, the pty of `mock-bus`, or the in-process mock; any robot type.
fn on_bus<P: MotionPattern<N>, const N: usize, const M: usize>(
    c: &Common,
    b: BusRun<'_, P, N, M>,
) -> anyhow::Result<u8> {
    let robot = b.robot;
    let target = match &c.bus.port {
        Some(port) => Target::Port(port.clone(), serial_options(c.bus.rts.as_deref(), c.bus.baud)),
        None => Target::Mock { realtime: c.realtime, start: b.plant.2.clone(), plant: Box::new(b.plant.1) },
    };
    let mut rig = Rig::open(&target, c.bus.baud, b.plant.0).map_err(exit::host)?;
    let ids = ServoId::of_cables::<M>();

    // Where the platform is now: the session's locate on the encoders (reading only; nothing is written).
    let fb = match shell::read(&mut rig, &ids) {
        Ok(fb) => fb,
        Err(e) => {
            // No servo answers: the port may be cdpr firmware's host link (found by the hello). Not on
            // an RTS-switched RS485 adapter, which is a bus.
            if let (Target::Port(path, options), Some(through_firmware)) = (&target, b.firmware)
                && options.rts_direction.is_none()
            {
                drop(rig);
                if !c.quiet {
                    eprintln!("cdpr-cli: no servo answers on {path}; asking for cdpr firmware there (up to 6 s)");
                }
                if firmware::detect(path, c.link_baud).map_err(exit::host)? {
                    if !c.quiet {
                        eprintln!("cdpr-cli: cdpr firmware answers on {path}: running through it (as --firmware)");
                    }
                    return through_firmware();
                }
                return Err(exit::coded(
                    exit::BUS,
                    format!(
                        "cannot read the servos on {path}: {e}; nor does cdpr firmware answer a hello there at {} baud",
                        c.link_baud
                    ),
                ));
            }
            return Err(exit::coded(exit::BUS, format!("cannot read the servos on {}: {e}", rig.label)));
        }
    };
    let mut readings = fb.map(|f| reading(&f));
    let current = session::locate(robot, &fb.map(|f| f.position))
        .map_err(|e| exit::coded(exit::REFUSED, format!("{e} (`cdpr-cli home` declares where the platform is)")))?;

    // The plan: a ramp from here to the start, then the trajectory; refused before anything reaches the bus.
    let (name, plan) = (b.plan_for)(&current)?;
    let report = preflight(c, robot, &b.config, &plan)?;

    let logger = RefCell::new(start_logger(c, b.name, Geometry::of(robot), &plan, c.rate)?);
    let interrupts = crate::signals::install()?;
    let progress = RefCell::new(Progress::new(plan.samples.len(), c.quiet));
    let event = |t: f64, level: &'static str, text: String| {
        if let Some(l) = logger.borrow_mut().as_mut() {
            l.event(t, level, text);
        }
    };
    event(
        0.0,
        "info",
        format!("{name} on {} at {} Hz, {} control, {} samples", rig.label, c.rate, c.control, plan.samples.len()),
    );
    progress.borrow().note(&format!(
        "{} on {}: {} samples ({:.1} s at {} Hz), platform at {}",
        name,
        rig.label,
        plan.samples.len(),
        plan.duration(),
        c.rate,
        parse::pose_words::<P, N>(&current)
    ));

    // Arm: hold the present positions, then torque on.
    let hold = session::arm(&mut readings);
    if let Err(e) = shell::arm(&mut rig, &ids, &hold) {
        let msg = format!("cannot enable the servos on {}: {e} (torque state unknown)", rig.label);
        if let Some(l) = logger.borrow_mut().take() {
            l.finish()?;
        }
        return Err(exit::coded(exit::BUS, msg));
    }
    let cycle = Cycle::new(robot, b.config, b.sensor, current)
        .map_err(|e| exit::coded(exit::USAGE, format!("controller settings: {e}")))?;
    // On a terminal a Ctrl-C stops and holds until a second one releases the torque; elsewhere (a
    // script, a service) the run ends once stopped.
    let config = SessionConfig {
        stop_decel: c.stop_decel,
        hold_after_interrupt: std::io::stdin().is_terminal(),
        ..Default::default()
    };
    let mut session = Session::new(cycle, config).map_err(|e| exit::coded(exit::USAGE, e.to_string()))?;
    let notify = |msg: &str| {
        eprintln!("cdpr-cli: {msg}");
        event(0.0, "warning", msg.to_string());
    };
    let mut request = crate::signals::requests(&interrupts, &notify);
    let mut mean_period = b.period;
    let mut record = |r: &cdpr_host::record::CycleRecord, progress_k: f64| {
        // Live loop rate for the progress display: periods averaged over about 50 cycles.
        if r.period > 0.0 {
            mean_period += (r.period - mean_period) * 0.02;
        }
        let rate = if mean_period > 0.0 { 1.0 / mean_period } else { 0.0 };
        progress.borrow_mut().update(progress_k as usize, r.phase, rate, r.tracking_error);
        if let Some(l) = logger.borrow_mut().as_mut() {
            l.cycle(r.clone());
        }
    };
    let mut on_event = |t: f64, level: &'static str, text: String| {
        if level != "info" {
            eprintln!("cdpr-cli: {text}");
        }
        event(t, level, text);
    };
    let label = rig.label.clone();
    let done = follow(
        &mut rig,
        ids,
        robot,
        &plan,
        &mut session,
        readings,
        RunHooks { request: &mut request, record: &mut record, event: &mut on_event },
    );
    progress.borrow().finish();
    if let Some(l) = logger.borrow_mut().as_mut() {
        l.outcome(done.stats.duration_s, &done.outcome, done.stats.message.as_deref());
    }
    // A log that cannot be finished does not hide the outcome: the summary says so and the exit code
    // stays the outcome's.
    let (log_stats, log_error) = crate::mcap_log::finish(logger.borrow_mut().take());
    let summary = Summary {
        robot: b.name.to_string(),
        control: c.control.clone(),
        port: label,
        trajectory: name,
        start_pose: current.iter().copied().collect(),
        preflight: PreflightSummary {
            min_margin_n: report.min_margin_n,
            max_motor_speed: report.max_motor_speed,
            tension_planned_n: [report.tensions_n.min, report.tensions_n.max],
        },
        stats: done.stats,
        log: log_stats,
        log_error: log_error.clone(),
    };
    if c.json {
        outln!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_human(&summary);
    }
    Ok(exit::finish(&done.outcome, summary.stats.message.as_deref(), log_error.as_deref()))
}

/// `--firmware`: the same plan and checks, run by the firmware on its own bus.
fn firmware(c: &Common, p: &Prepared, motion: &Motion) -> anyhow::Result<u8> {
    let robot = &p.loaded.robot;
    let session = SessionConfig { stop_decel: c.stop_decel, hold_after_interrupt: false, ..Default::default() };
    let interrupts = crate::signals::install()?;
    let plan_period = firmware::PLAN_PERIOD.max(p.period);
    let logger: RefCell<Option<Logger>> = RefCell::new(None);
    let progress = RefCell::new(Progress::new(0, true));
    let port = c.bus.port.as_deref().unwrap_or_default();
    let mut plan_for = |current: &SVector<f64, 3>| -> anyhow::Result<(&'static str, SampledPlan<3>)> {
        let (name, plan) = plan_for(c, robot, motion, current, plan_period)?;
        preflight(c, robot, &p.config, &plan)?;
        Ok((name, plan))
    };
    let mut started_err = None;
    let mut started = |plan: &SampledPlan<3>, hello: &cdpr_link::HelloReply| {
        // The same channels as a host-driven run, filled from the telemetry: file, live view, or both.
        match start_logger(c, &p.loaded.name, Geometry::of(robot), plan, c.rate) {
            Ok(l) => *logger.borrow_mut() = l,
            Err(e) => started_err = Some(e),
        }
        let pr = Progress::new(plan.samples.len(), c.quiet);
        pr.note(&format!(
            "on {port} ({} at {:.0} MHz, firmware loop {} Hz): {} plan samples every {} ms",
            hello.board,
            hello.cpu_hz as f64 * 1e-6,
            c.rate,
            plan.samples.len(),
            plan.period * 1e3
        ));
        *progress.borrow_mut() = pr;
    };
    let notify = |msg: &str| eprintln!("cdpr-cli: {msg}");
    let mut request = crate::signals::requests(&interrupts, &notify);
    let mut record = |r: &cdpr_host::record::CycleRecord, k: f64| {
        let rate = if r.period > 0.0 { 1.0 / r.period } else { 0.0 };
        progress.borrow_mut().update(k as usize, r.phase, rate, r.tracking_error);
        if let Some(l) = logger.borrow_mut().as_mut() {
            l.cycle(r.clone());
        }
    };
    let mut event = |t: f64, level: &'static str, text: String| {
        progress.borrow().note(&text);
        if let Some(l) = logger.borrow_mut().as_mut() {
            l.event(t, level, text);
        }
    };
    let setup = firmware::Setup { robot, sensor: p.loaded.sensor_or_nominal(), config: p.config, session };
    let hooks = firmware::Hooks {
        plan_for: &mut plan_for,
        started: &mut started,
        request: &mut request,
        record: &mut record,
        event: &mut event,
    };
    let run = match firmware::execute(port, c.link_baud, setup, hooks) {
        Ok(r) => r,
        Err(firmware::Failed::Host(e)) => return Err(exit::host(e)),
        Err(firmware::Failed::Caller(e)) => return Err(e),
    };
    if let Some(e) = started_err {
        return Err(e);
    }
    progress.borrow().finish();
    if let Some(l) = logger.borrow_mut().as_mut() {
        l.outcome(run.stats.duration_s, &run.outcome, run.stats.message.as_deref());
    }
    let (log, log_error) = crate::mcap_log::finish(logger.borrow_mut().take());
    let start = run.plan.samples.first().map_or([0.0; 3], |s| s.pose.into());
    let s = &run.stats;
    if c.json {
        let j = serde_json::json!({
            "robot": p.loaded.name, "control": c.control, "port": port, "start_pose": start,
            "firmware": s, "log": log, "log_error": log_error,
        });
        outln!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        outln!("outcome           {}{}", s.outcome, s.message.as_ref().map_or(String::new(), |m| format!(" ({m})")));
        outln!("firmware          {} at {:.0} MHz on {port}", s.board, s.cpu_hz as f64 * 1e-6);
        outln!(
            "rate              {:.1} Hz achieved of {:.1} Hz, {} overruns",
            s.achieved_rate_hz,
            s.rate_hz,
            s.overruns
        );
        outln!(
            "compute           p50 {:.0} us, p99 {:.0} us, max {:.0} us per cycle on the microcontroller",
            s.compute_us.p50,
            s.compute_us.p99,
            s.compute_us.max
        );
        outln!(
            "bus, host link    p50 {:.0} us per transaction, p50 {:.0} us per telemetry frame",
            s.bus_us.p50,
            s.host_us.p50
        );
        if let Some(f) = s.min_stack_free {
            outln!("stack             {f} bytes never touched");
        }
        if s.rx_lost.host > 0 || s.rx_lost.bus > 0 {
            outln!(
                "bytes lost        {} from the host, {} on the servo bus (receiver overruns, framing errors)",
                s.rx_lost.host,
                s.rx_lost.bus
            );
        }
        outln!("tracking error    max {:.3} mm (FK on encoders, firmware)", s.max_tracking_error_m * 1e3);
        if let Some(t) = &s.tension_estimated_n {
            outln!("tension estimated {:.2} .. {:.2} N", t.min, t.max);
        }
        outln!("faults            {}", if s.faults.is_empty() { "none".to_string() } else { s.faults.join("; ") });
        if let Some(l) = &log {
            let total: u64 = l.messages.values().sum();
            outln!("log               {} ({} messages, {} dropped)", l.path, total, l.dropped);
        }
    }
    Ok(exit::finish(&run.outcome, s.message.as_deref(), log_error.as_deref()))
}

fn print_human(s: &Summary) {
    let l = &s.stats;
    outln!("outcome           {}{}", l.outcome, l.message.as_ref().map_or(String::new(), |m| format!(" ({m})")));
    outln!("trajectory        {} on {} ({}, {} control, {} clock)", s.trajectory, s.port, s.robot, s.control, l.clock);
    outln!(
        "samples           {} of {} planned, {:.2} s (wall {:.2} s)",
        l.samples,
        l.plan_samples,
        l.duration_s,
        l.wall_time_s
    );
    outln!("rate              {:.1} Hz achieved of {:.1} Hz", l.achieved_rate_hz, l.rate_hz);
    outln!(
        "jitter            p50 {:.0} us, p99 {:.0} us, max {:.0} us",
        l.jitter_us.p50,
        l.jitter_us.p99,
        l.jitter_us.max
    );
    if l.clock == "simulated" {
        outln!(
            "bus               simulated (no wire time; the wire would be {:.1} % busy), host time per cycle p50 {:.0} us, p99 {:.0} us",
            l.wire_utilisation * 100.0,
            l.bus_time_us.p50,
            l.bus_time_us.p99
        );
    } else {
        outln!(
            "bus               {:.1} % busy (wire {:.1} %), cycle p50 {:.0} us, p99 {:.0} us, {} retries, {} fallback reads",
            l.bus_utilisation * 100.0,
            l.wire_utilisation * 100.0,
            l.bus_time_us.p50,
            l.bus_time_us.p99,
            l.bus_retries,
            l.fallback_reads
        );
    }
    outln!(
        "compute           p50 {:.0} us, p99 {:.0} us per cycle (controller, FK, supervision)",
        l.compute_us.p50,
        l.compute_us.p99
    );
    if let Some(c) = l.cpu_us_per_cycle {
        outln!("cpu               {c:.1} us per cycle (control thread, including waiting spins)");
    }
    outln!(
        "tracking error    max {:.3} mm, rms {:.3} mm (FK on encoders)",
        l.max_tracking_error_m * 1e3,
        l.rms_tracking_error_m * 1e3
    );
    if let (Some(m), Some(r)) = (l.max_true_error_m, l.rms_true_error_m) {
        outln!("true error        max {:.3} mm, rms {:.3} mm (simulator)", m * 1e3, r * 1e3);
    }
    outln!("tension desired   {:.2} .. {:.2} N", l.tension_desired_n.min, l.tension_desired_n.max);
    match &l.tension_estimated_n {
        Some(t) => outln!("tension estimated {:.2} .. {:.2} N", t.min, t.max),
        None => outln!("tension estimated not sensed"),
    }
    outln!("slack samples     {}", l.slack_samples);
    outln!("faults            {}", if l.faults.is_empty() { "none".to_string() } else { l.faults.join("; ") });
    if let Some(e) = &s.log_error {
        outln!("log               NOT FINISHED: {e}");
    }
    if let Some(log) = &s.log {
        let total: u64 = log.messages.values().sum();
        outln!("log               {} ({} messages, {} dropped)", log.path, total, log.dropped);
    }
}
