//! `run circle | path FILE | goto X Y [PHI]`: pre-flight check, ramp from the current pose, the real-time
//! loop, the summary. The same code drives a serial port, the pty of `mock-bus`, and `--mock`.

use std::io::IsTerminal as _;
use std::path::PathBuf;

use anyhow::Context as _;
use cdpr_core::control::ControlKind;
use cdpr_core::cycle::{Cycle, CycleConfig, Runner, RunnerConfig};
use cdpr_core::fk::{FkSettings, pose_from_encoders};
use cdpr_core::nalgebra::{SVector, Vector3};
use cdpr_core::trajectory::Circle;
use cdpr_servo::{Feedback, Goal};
use clap::{Args, Subcommand};
use serde::Serialize;

use crate::bus_args::serial_options;
use crate::control_loop::{self, LoopStats, Outcome};
use crate::exit;
use crate::firmware_run;
use crate::ids::servo_ids;
use crate::mcap_log::{LogInfo, LogStats, Logger};
use crate::mock::SimArgs;
use crate::plan_limits::PlanLimits;
use crate::preflight;
use crate::progress::Progress;
use crate::rig::{Rig, Target};
use crate::robot_arg;
use crate::traj::{self, Plan, Shape, Timing};

/// `run`'s trajectories.
#[derive(Subcommand, Debug)]
pub enum RunCommand {
    /// The seed paper's circle (eq. 7): X = R cos(s) + x', Y = R sin(s) + y'.
    Circle(CircleArgs),
    /// A path from a file: CSV rows `x,y[,phi]` in m, or SVG path data (M L H V C S Q T Z).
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
    /// Serial device of the USB-RS485 adapter, or the pty printed by `mock-bus`.
    #[arg(long, value_name = "PATH", required_unless_present = "mock", conflicts_with = "mock")]
    pub port: Option<String>,
    /// Run the virtual servo bus and the simulator in this process instead of a port.
    #[arg(long)]
    pub mock: bool,
    /// With --mock: run on the wall clock with wire-time emulation instead of simulated time.
    #[arg(long, requires = "mock")]
    pub realtime: bool,
    /// With --mock: where the simulated platform rests at the start, X,Y[,PHI] in m and rad
    /// (default: the trajectory's start; for `goto`, the centre of the frame).
    #[arg(long, value_name = "X,Y[,PHI]", value_parser = traj::parse_pose, allow_hyphen_values = true)]
    pub start: Option<SVector<f64, 3>>,
    /// Bus baud rate, bit/s.
    #[arg(long, default_value_t = 1_000_000)]
    pub baud: u32,
    /// RS485 adapter without automatic direction switching: drive its transmitter by RTS (`high`:
    /// RTS asserted = transmit, `low`: cleared = transmit); set the servos' return delay to >= 100 us.
    #[arg(long, value_name = "high|low", value_parser = ["high", "low"], conflicts_with = "mock")]
    pub rts: Option<String>,
    /// With --mock: the simulated plant (its seed and kind; its disturbance is --disturbance).
    #[command(flatten)]
    pub sim: SimArgs,
    /// Controller.
    #[arg(long, default_value = "hybrid", value_parser = ["position", "tension", "hybrid"])]
    pub control: String,
    /// Control rate, Hz.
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

/// The circle's geometry and speed (shared by `run circle` and `check circle`).
#[derive(Args, Debug, Clone)]
pub struct CircleShape {
    /// Radius R, m.
    #[arg(long, default_value_t = cdpr_core::seed::CIRCLE_RADIUS)]
    pub radius: f64,
    /// Centre x',y', m.
    #[arg(long, value_name = "X,Y", value_parser = traj::parse_xy, default_value = "-0.125,-0.110", allow_hyphen_values = true)]
    pub center: [f64; 2],
    /// Number of turns (fractions allowed).
    #[arg(long, default_value_t = 1.0)]
    pub laps: f64,
    /// Path speed, m/s.
    #[arg(long, default_value_t = 0.05)]
    pub speed: f64,
    /// Start angle s, degrees.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub start_angle: f64,
    /// Turn clockwise.
    #[arg(long)]
    pub clockwise: bool,
}

impl CircleShape {
    /// The shape and its timing under the limits `lim` (whose speed this circle's `--speed` replaces).
    pub fn build(&self, lim: Timing) -> anyhow::Result<(Shape, Timing)> {
        if self.speed.is_nan() || self.speed <= 0.0 {
            return Err(exit::coded(exit::USAGE, "--speed must be positive"));
        }
        let dir = if self.clockwise { -1 } else { 1 };
        let circle = Circle::new(self.center, self.radius, self.start_angle.to_radians(), dir, self.laps, 0.0)
            .map_err(|e| exit::coded(exit::USAGE, format!("circle: {e}")))?;
        Ok((Shape::Circle(circle), Timing { speed: self.speed, ..lim }))
    }
}

/// `run circle`.
#[derive(Args, Debug)]
pub struct CircleArgs {
    #[command(flatten)]
    pub shape: CircleShape,
    #[command(flatten)]
    pub common: Common,
}

/// A path file and its speed (shared by `run path` and `check path`).
#[derive(Args, Debug, Clone)]
pub struct PathShape {
    /// CSV (`.csv`: x,y[,phi] in m per row) or SVG path data / an SVG file (first `d` attribute).
    pub file: PathBuf,
    /// Metres per SVG user unit (0.001: the drawing is in mm). SVG's y axis is flipped.
    #[arg(long, default_value_t = 0.001)]
    pub svg_scale: f64,
    /// Offset added to the scaled SVG coordinates, X,Y in m.
    #[arg(long, value_name = "X,Y", value_parser = traj::parse_xy, default_value = "0,0", allow_hyphen_values = true)]
    pub svg_offset: [f64; 2],
    /// Path speed, m/s.
    #[arg(long, default_value_t = 0.05)]
    pub speed: f64,
}

impl PathShape {
    /// The shape and its timing under the limits `lim` (whose speed this path's `--speed` replaces).
    pub fn build(&self, lim: Timing) -> anyhow::Result<(Shape, Timing)> {
        if self.speed.is_nan() || self.speed <= 0.0 {
            return Err(exit::coded(exit::USAGE, "--speed must be positive"));
        }
        let pts = traj::read_path(&self.file, self.svg_scale, self.svg_offset)?;
        Ok((Shape::Polyline(pts), Timing { speed: self.speed, ..lim }))
    }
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
    /// x, m.
    #[arg(allow_hyphen_values = true)]
    pub x: f64,
    /// y, m.
    #[arg(allow_hyphen_values = true)]
    pub y: f64,
    /// phi, rad.
    #[arg(allow_hyphen_values = true)]
    pub phi: Option<f64>,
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
    start_pose: [f64; 3],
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

/// What to follow after the ramp.
enum Goal2 {
    Shape(Shape, Timing),
    Pose(Vector3<f64>, Timing),
}

/// Runs a `run` subcommand.
pub fn run(cmd: &RunCommand) -> anyhow::Result<u8> {
    let (common, goal) = match cmd {
        RunCommand::Circle(a) => {
            let (shape, timing) = a.shape.build(a.common.plan.ramp())?;
            (&a.common, Goal2::Shape(shape, timing))
        }
        RunCommand::Path(a) => {
            let (shape, timing) = a.shape.build(a.common.plan.ramp())?;
            (&a.common, Goal2::Shape(shape, timing))
        }
        RunCommand::Goto(a) => {
            (&a.common, Goal2::Pose(Vector3::new(a.x, a.y, a.phi.unwrap_or(0.0)), a.common.plan.timing(a.speed)))
        }
    };
    execute(common, goal)
}

fn execute(c: &Common, goal: Goal2) -> anyhow::Result<u8> {
    if !(c.rate > 0.0 && c.rate.is_finite() && c.stop_decel > 0.0) {
        return Err(exit::coded(exit::USAGE, "--rate and --stop-decel must be positive"));
    }
    c.plan.validate()?;
    let loaded = robot_arg::load(c.robot.as_deref())?;
    let robot = &loaded.robot;
    let kind = ControlKind::parse(&c.control).context("unknown controller")?;
    let period = 1.0 / c.rate;
    if !(c.plan.disturbance >= 0.0 && c.plan.disturbance.is_finite()) {
        return Err(exit::coded(exit::USAGE, "--disturbance must be finite and >= 0"));
    }
    if c.live.is_some() && c.mock && !c.realtime {
        return Err(exit::coded(
            exit::USAGE,
            "--live with --mock needs --realtime (simulated time runs far ahead of a viewer)",
        ));
    }
    if c.firmware {
        return firmware(c, &loaded, kind, period, &goal);
    }
    let target = match &c.port {
        Some(p) => Target::Port(p.clone(), serial_options(c.rts.as_deref(), c.baud)),
        None => {
            let start = c.start.unwrap_or_else(|| match &goal {
                Goal2::Shape(shape, _) => shape.start(),
                Goal2::Pose(..) => robot.centre_pose(),
            });
            Target::Mock { realtime: c.realtime, start, plant: Box::new(c.sim.plant(c.plan.disturbance)) }
        }
    };
    let mut rig = Rig::open(&target, c.baud, &loaded.plant_base())?;

    // Where the platform is now: FK on the encoder lengths (reading only; nothing is written yet).
    let ids = servo_ids();
    let mut fb = [Feedback::default(); 4];
    if let Err(e) = rig.bus.sync_read_feedback(&ids, &mut fb) {
        // No servo answers: the port may be cdpr firmware's host link (found by the hello). Not on an
        // RTS-switched RS485 adapter, which is a bus.
        if let Target::Port(path, options) = &target
            && options.rts_direction.is_none()
        {
            drop(rig);
            if !c.quiet {
                eprintln!("cdpr-cli: no servo answers on {path}; asking for cdpr firmware there (up to 6 s)");
            }
            if firmware_run::detect(path, c.link_baud)? {
                if !c.quiet {
                    eprintln!("cdpr-cli: cdpr firmware answers on {path}: running through it (as --firmware)");
                }
                return firmware(c, &loaded, kind, period, &goal);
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
    let steps: [i32; 4] = std::array::from_fn(|i| fb[i].position);
    let lengths = SVector::<f64, 4>::from_fn(|i, _| robot.cable(i).winch.length(steps[i]));
    let fk = pose_from_encoders(robot, &steps, &SVector::zeros(), &robot.centre_pose(), &FkSettings::default())
        .map_err(|e| {
            exit::coded(exit::REFUSED, format!("cannot locate the platform from the encoder lengths {lengths:?}: {e}"))
        })?;
    if !fk.converged {
        return Err(exit::coded(
            exit::REFUSED,
            format!(
                "the encoder lengths {:?} m do not fit any pose (FK residual {:.2} mm); run `home` first",
                lengths.as_slice(),
                fk.residual * 1e3
            ),
        ));
    }
    let current = fk.pose;

    // The plan: a ramp from here to the start, then the trajectory.
    let (name, plan) = plan_for(c, robot, &goal, &current, period)?;
    check_calibration(c, &loaded, kind)?;

    // Pre-flight: refuse before anything reaches the bus.
    let mut cycle_config = CycleConfig::new(kind, period);
    (cycle_config.mass, cycle_config.inertia) = loaded.platform(c.plan.mass);
    let report = preflight(c, robot, &cycle_config, &plan)?;

    // Log, signals, progress.
    let live = c.live.as_deref().map(crate::live::Live::start_for_log).transpose()?;
    let mut logger = match (&c.log, live) {
        (None, None) => None,
        (p, live) => {
            let path_xy = plan.path_xy();
            let info = LogInfo { robot: loaded.name.clone(), control: c.control.clone(), rate_hz: c.rate, path_xy };
            Some(Logger::start(p.as_deref(), robot, info, live)?)
        }
    };
    let interrupts = crate::signals::install()?;
    let mut progress = Progress::new(plan.samples.len(), c.quiet);
    if let Some(l) = logger.as_mut() {
        l.event(
            0.0,
            "info",
            format!(
                "{} on {} at {} Hz, {} control, {} samples",
                name,
                rig.label,
                c.rate,
                c.control,
                plan.samples.len()
            ),
        );
    }
    progress.note(&format!(
        "{} on {}: {} samples ({:.1} s at {} Hz), platform at x = {:.4} m, y = {:.4} m, phi = {:.4} rad",
        name,
        rig.label,
        plan.samples.len(),
        plan.duration(),
        c.rate,
        current[0],
        current[1],
        current[2]
    ));

    // Arm: hold the present positions, then torque on.
    let hold: [(cdpr_servo::ServoId, Goal); 4] =
        std::array::from_fn(|i| (ids[i], Goal { position: fb[i].position, ..Goal::default() }));
    let armed = rig
        .bus
        .sync_write_goals(&hold)
        .and_then(|_| ids.iter().try_for_each(|&id| rig.bus.set_torque(id, true).map(|_| ())));
    if let Err(e) = armed {
        let msg = format!("cannot enable the servos on {}: {e}", rig.label);
        if let Some(l) = logger.take() {
            l.finish()?;
        }
        return Err(exit::coded(exit::BUS, msg));
    }
    // The servos now hold their present positions: that is the goal they report from here on.
    for f in fb.iter_mut() {
        f.goal_position = f.position;
    }

    let cycle = Cycle::new(robot, cycle_config, loaded.sensor_or_nominal(), current)
        .map_err(|e| exit::coded(exit::USAGE, format!("controller settings: {e}")))?;
    let runner_config = RunnerConfig {
        stop_decel: c.stop_decel,
        hold_after_interrupt: std::io::stdin().is_terminal(),
        ..Default::default()
    };
    let mut runner = Runner::new(cycle, runner_config).map_err(|e| exit::coded(exit::USAGE, e.to_string()))?;
    let (outcome, stats) =
        control_loop::run(&mut rig, robot, &plan, &mut runner, logger.as_mut(), &mut progress, &interrupts, fb);
    progress.finish();
    // A log that cannot be finished does not hide the outcome: the summary says so and the exit code
    // stays the outcome's.
    let (log_stats, log_error) = crate::mcap_log::finish(logger.take());
    let summary = Summary {
        robot: loaded.name.clone(),
        control: c.control.clone(),
        port: rig.label.clone(),
        trajectory: name,
        start_pose: current.into(),
        preflight: PreflightSummary {
            min_margin_n: report.min_margin_n,
            max_motor_speed: report.max_motor_speed,
            tension_planned_n: [report.tensions_n.min, report.tensions_n.max],
        },
        stats,
        log: log_stats,
        log_error: log_error.clone(),
    };
    if c.json {
        outln!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_human(&summary);
    }
    if let Some(e) = &log_error {
        eprintln!("cdpr-cli: error: {e}");
    }
    let code = match &outcome {
        Outcome::Completed if log_error.is_some() => exit::ERROR,
        Outcome::Completed => exit::OK,
        Outcome::Interrupted { .. } => exit::INTERRUPTED,
        Outcome::SafetyStop(m) => {
            eprintln!("cdpr-cli: safety stop: {m}");
            exit::SAFETY
        }
        Outcome::BusLost(m) => {
            eprintln!("cdpr-cli: error: {m}; the run was stopped");
            exit::BUS
        }
    };
    Ok(code)
}

/// The plan from `current`: a ramp to the start, then the trajectory (or the move, for `goto`).
fn plan_for(
    c: &Common,
    robot: &cdpr_core::SeedRobot,
    goal: &Goal2,
    current: &Vector3<f64>,
    period: f64,
) -> anyhow::Result<(&'static str, Plan)> {
    let ramp_timing = c.plan.ramp();
    Ok(match goal {
        Goal2::Shape(shape, timing) => {
            (shape.name(), traj::build_plan(robot, Some(current), shape, *timing, ramp_timing, period)?)
        }
        Goal2::Pose(p, timing) => {
            let mut plan = Plan::new(period);
            plan.push("goto", traj::ramp(robot, current, p, *timing, period)?);
            if plan.samples.is_empty() {
                plan.push(
                    "hold",
                    vec![traj::Sample { t: 0.0, pose: *current, vel: Vector3::zeros(), acc: Vector3::zeros() }],
                );
            }
            ("goto", plan)
        }
    })
}

/// Hybrid control senses tension through the servos' loads: without a load calibration it runs on
/// the SM30's nominal figures (a few newtons off, docs/calibration.md).
fn check_calibration(c: &Common, loaded: &robot_arg::LoadedRobot, kind: ControlKind) -> anyhow::Result<()> {
    if kind == ControlKind::Hybrid && loaded.sensor.is_none() {
        let msg = format!(
            "{} has no load calibration: hybrid control runs on the SM30's nominal load-to-tension figures \
             (run `cdpr-cli calibrate load` to fit the servos)",
            loaded.name
        );
        if c.require_calibration {
            return Err(exit::coded(exit::REFUSED, format!("--require-calibration: {msg}")));
        }
        eprintln!("cdpr-cli: warning: {msg}");
    }
    Ok(())
}

/// Pre-flight: refuses a plan before anything reaches the bus.
fn preflight(
    c: &Common,
    robot: &cdpr_core::SeedRobot,
    config: &CycleConfig,
    plan: &Plan,
) -> anyhow::Result<preflight::Report> {
    let limits = c.plan.preflight(robot, &config.control);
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

/// `--firmware`: the same plan and checks, run by the firmware on its own bus.
fn firmware(
    c: &Common,
    loaded: &robot_arg::LoadedRobot,
    kind: ControlKind,
    period: f64,
    goal: &Goal2,
) -> anyhow::Result<u8> {
    let robot = &loaded.robot;
    check_calibration(c, loaded, kind)?;
    let mut config = CycleConfig::new(kind, period);
    (config.mass, config.inertia) = loaded.platform(c.plan.mass);
    let runner = RunnerConfig { stop_decel: c.stop_decel, hold_after_interrupt: false, ..Default::default() };
    let interrupts = crate::signals::install()?;
    let plan_period = firmware_run::PLAN_PERIOD.max(period);
    let checked = config;
    let plan_for = |current: &Vector3<f64>| {
        let (name, plan) = plan_for(c, robot, goal, current, plan_period)?;
        preflight(c, robot, &checked, &plan)?;
        Ok((name, plan))
    };
    let setup = firmware_run::Setup {
        loaded,
        config,
        runner,
        control: c.control.clone(),
        log: c.log.clone(),
        live: c.live.clone(),
        quiet: c.quiet,
    };
    let port = c.port.as_deref().unwrap_or_default();
    let firmware_run::Finished { ended, stats, plan, log, log_error } =
        firmware_run::execute(port, c.link_baud, setup, &plan_for, &interrupts)?;
    let start = plan.samples.first().map_or([0.0; 3], |s| s.pose.into());
    if c.json {
        let j = serde_json::json!({
            "robot": loaded.name, "control": c.control, "port": port, "start_pose": start,
            "firmware": stats, "log": log, "log_error": log_error,
        });
        outln!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        let s = &stats;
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
    Ok(match ended {
        firmware_run::Ended::Completed if log_error.is_some() => exit::ERROR,
        firmware_run::Ended::Completed => exit::OK,
        firmware_run::Ended::Interrupted => exit::INTERRUPTED,
        firmware_run::Ended::SafetyStop(m) => {
            eprintln!("cdpr-cli: safety stop: {m}");
            exit::SAFETY
        }
        firmware_run::Ended::Lost(m) => {
            eprintln!("cdpr-cli: error: {m}; the run was stopped");
            exit::BUS
        }
    })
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
