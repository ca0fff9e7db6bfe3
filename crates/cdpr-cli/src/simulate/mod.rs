//! `simulate`: the paper's experiments on the physical simulator through the one control cycle, one
//! JSON summary per controller, and with `--out DIR` the CSV samples and the SVG plots (`plot`) of
//! Figs. 5 and 6 and of the error.
//!
//! The run is the one `run circle --mock` makes, without the bus: the plant (`cdpr_sim`) is built at
//! the trajectory's start with the same seed, the platform is located by forward kinematics of the
//! first readings, the plan is the same ramp and circle, and the same runner drives it at the same
//! instants; so both report the same true error. Robot files of other types run in [`any`].

mod any;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use cdpr_core::control::ControlKind;
use cdpr_core::cycle::{Cycle, CycleConfig};
use cdpr_core::nalgebra::SVector;
use cdpr_core::sensing::TensionSensor;
use cdpr_core::session::{self, Observed, SampledPlan, Session, SessionConfig};
use cdpr_core::trajectory::Circle;
use cdpr_core::trajectory::plan::{self as plans, Shape};
use cdpr_host::record::{Recorder, Truth};
use cdpr_sim::scenario::{Curve, calibrate};
use cdpr_sim::{Plant, Record, run_plan, run_plan_observed};
use clap::{Args, ValueEnum};
use serde::Serialize;

use crate::args::limits::{PlanLimits, check_rate};
use crate::args::robot as robot_arg;
use crate::args::shape::check_speed;
use crate::args::sim::SimArgs;
use crate::exit;
use crate::live::Live;
use crate::mcap_log::{Geometry, LogInfo, Logger};
use crate::plot::{self, Figure, Limit, PALETTE, Panel, Series};
use plotters::style::RGBColor;

/// Run the seed circle (Table 4) or a curve near the workspace edge (Table 5) in simulation.
#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// `circle`: the seed circle of eq. 7 (R = 350 mm about (-125, -110) mm); `edge`: R = 470 mm about
    /// (-30, -50) mm, close to the edge of the +-2 N wrench-feasible workspace.
    pub curve: CurveArg,
    /// Controller: position, tension (optimisation, open loop), hybrid, or all three in one run.
    #[arg(long, value_enum, default_value = "hybrid")]
    pub control: ControlArg,
    /// The simulated plant.
    #[command(flatten)]
    pub sim: SimArgs,
    /// Path speed, m/s.
    #[arg(long, default_value_t = 0.05)]
    pub speed: f64,
    /// Control rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// Calibrate the tension sensors by static holds with known weights on the plant first (else the
    /// nominal calibration from the SM30's data, as `run` uses).
    #[arg(long)]
    pub calibrate: bool,
    /// Deceleration of a controlled stop (a safety trigger), m/s^2.
    #[arg(long, default_value_t = 0.5)]
    pub stop_decel: f64,
    /// The controller's model: `seed`, `seed-literal` or a TOML description file (for example the
    /// output of `calibrate geometry`). Only the controller reads it: the simulated plant stays the
    /// built-in robot (`seed-literal` for the literal wiring, else `seed`) with the unknown errors
    /// that `--plant` and `--seed` draw, so a calibrated file is judged against the same truth.
    #[arg(long)]
    pub robot: Option<String>,
    /// Radius of the circle, m (default: the seed's curve; other robots a quarter of the frame's
    /// smaller half-width).
    #[arg(long)]
    pub radius: Option<f64>,
    /// Centre of the circle X,Y, m (default: the seed's curve; other robots the centre of the file's
    /// [frame], else the anchors' centroid).
    #[arg(long, value_name = "X,Y", value_parser = crate::args::parse::xy, allow_hyphen_values = true)]
    pub center: Option<[f64; 2]>,
    /// Height of the circle's horizontal plane, m, for spatial robots (default: the anchors' mean
    /// height).
    #[arg(long, allow_hyphen_values = true)]
    pub z: Option<f64>,
    /// Print JSON (one object, or an array for `--control all`) instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write samples (CSV) and plots (SVG) of lengths, tensions and error against s here.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Run in real time and serve the run log's channels live over the Foxglove WebSocket protocol
    /// on HOST:PORT (default 127.0.0.1:8765) while it goes on.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = crate::live::DEFAULT_ADDR)]
    pub live: Option<String>,
    #[command(flatten)]
    pub plan: PlanLimits,
}

/// The curve.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum CurveArg {
    /// The seed circle (Table 4).
    Circle,
    /// Near the workspace edge (Table 5).
    Edge,
}

/// The controller(s).
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum ControlArg {
    /// IK only.
    Position,
    /// Tension optimisation (closed form plus stretch compensation, open loop).
    Tension,
    /// The hybrid force-position loop.
    Hybrid,
    /// All three, on the same plant and disturbance sequence.
    All,
}

/// One row of Table 4's layout.
#[derive(Serialize, Debug)]
struct TableRow {
    s_deg: f64,
    dx_mm: f64,
    dy_mm: f64,
}

/// The JSON summary of one run.
#[derive(Serialize, Debug)]
struct Report {
    /// With `--calibrate`: the load calibration `calibrate load` would write for this plant (the same
    /// procedure, `cdpr_core::session::load`).
    #[serde(skip_serializing_if = "Option::is_none")]
    calibration: Option<Vec<ServoCalibration>>,
    /// A robot file of another type than the seed's: its name, pattern, cables and circle.
    #[serde(skip_serializing_if = "Option::is_none", flatten)]
    robot: Option<RobotInfo>,
    curve: &'static str,
    control: &'static str,
    plant: &'static str,
    seed: u64,
    disturbance_n: f64,
    rate_hz: f64,
    outcome: String,
    message: Option<String>,
    samples: usize,
    duration_s: f64,
    /// Over every cycle (ramp, circle, any stop), as `run` reports it.
    max_true_error_m: f64,
    rms_true_error_m: f64,
    /// Over the curve itself.
    max_error_mm: f64,
    rms_error_mm: f64,
    /// Largest distance of the cycle's pose estimate (FK of the encoders on the controller's model)
    /// from the true pose, over the curve, mm: the model's own error.
    max_estimate_error_mm: f64,
    tension_min_n: f64,
    tension_max_n: f64,
    tension_error_rms_n: f64,
    tension_error_max_n: f64,
    slack_samples: usize,
    over_limit_samples: usize,
    infeasible_samples: usize,
    saturated_samples: usize,
    table: Vec<TableRow>,
}

/// One servo's fitted load calibration (the keys of `calibrate load --json`).
#[derive(Serialize, Debug, Clone)]
struct ServoCalibration {
    servo: u8,
    newton_per_count: f64,
    offset_n: f64,
    friction_n: f64,
    back_emf_counts_per_step_s: f64,
}

/// What a run of another robot type reports about the robot and its circle.
#[derive(Serialize, Debug, Clone)]
struct RobotInfo {
    robot: String,
    pattern: &'static str,
    cables: usize,
    radius_m: f64,
    center_m: [f64; 2],
    /// The circle's height (spatial robots).
    #[serde(skip_serializing_if = "Option::is_none")]
    z_m: Option<f64>,
}

/// Table 4's angles, degrees.
const TABLE_ANGLES: [f64; 5] = [0.0, 72.0, 144.0, 216.0, 288.0];

/// Runs the subcommand.
pub fn run(args: &SimulateArgs) -> anyhow::Result<ExitCode> {
    check_speed(args.speed)?;
    check_rate(args.rate)?;
    if !(args.stop_decel > 0.0 && args.stop_decel.is_finite()) {
        return Err(exit::coded(exit::USAGE, format!("--stop-decel {} is out of range", args.stop_decel)));
    }
    args.plan.validate()?;
    let any = robot_arg::load_any(args.robot.as_deref())?;
    if !any.is_seed_type() {
        return any::run(args, &any);
    }
    if args.z.is_some() {
        return Err(exit::coded(exit::USAGE, "--z is the height of a spatial robot's circle; this robot is planar"));
    }
    let loaded = robot_arg::load(args.robot.as_deref())?;
    let robot = loaded.robot.clone();
    let base = loaded.plant_base();
    let curve = match args.curve {
        CurveArg::Circle => Curve::SeedCircle,
        CurveArg::Edge => Curve::Edge,
    };
    let circle = seed_circle(args, curve)?;
    let kinds = kinds(args.control);
    let plant = args.sim.plant(args.plan.disturbance);
    let sensor = if args.calibrate {
        calibrate(&robot, &plant).map_err(|e| anyhow::anyhow!("calibrating the tension sensors: {e}"))?
    } else {
        loaded.sensor_or_nominal()
    };
    let platform = loaded.platform(args.plan.mass);
    let shape = Shape::Circle(circle);
    let mut logger = match &args.live {
        Some(addr) => {
            let live = Live::start_for_log(addr)?;
            let c = circle;
            let len = cdpr_core::trajectory::Path::<3>::length(&c);
            let path = (0..=720)
                .map(|k| cdpr_core::trajectory::Path::<3>::pose(&c, len * k as f64 / 720.0))
                .map(|p| [p[0], p[1], 0.0])
                .collect();
            let info = LogInfo {
                robot: loaded.name.clone(),
                control: kinds.iter().map(|k| k.name()).collect::<Vec<_>>().join(","),
                rate_hz: args.rate,
                path,
                plan_samples: 0,
            };
            Some(Logger::start(None, Geometry::of(&robot), info, Some(live))?)
        }
        None => None,
    };
    let mut reports = Vec::new();
    for kind in kinds {
        if let Some(l) = logger.as_mut() {
            l.event(0.0, "info", format!("simulate {}: {} control", curve_name(curve), kind.name()));
        }
        let (record, plan) =
            simulate_one(args, (&robot, &base, platform), &shape, kind, plant, sensor, logger.as_mut())
                .map_err(|e| anyhow::anyhow!("simulate {}: {e:#}", kind.name()))?;
        let mut report = report(args, curve_name(curve), &circle, robot.limits(), kind, &record, &plan);
        if args.calibrate {
            report.calibration = Some(
                sensor
                    .servos
                    .iter()
                    .enumerate()
                    .map(|(i, c)| ServoCalibration {
                        servo: i as u8 + 1,
                        newton_per_count: c.newton_per_count,
                        offset_n: c.offset,
                        friction_n: c.friction,
                        back_emf_counts_per_step_s: c.back_emf,
                    })
                    .collect(),
            );
        }
        if let Some(dir) = &args.out {
            write_outputs(dir, &robot, kind, &circle, &record, &plan)
                .with_context(|| format!("writing {}", dir.display()))?;
        }
        if !args.json {
            print_table(&report);
        }
        reports.push(report);
    }
    print_json(args, &reports)?;
    Ok(ExitCode::SUCCESS)
}

/// The reports as JSON, one object for one controller, else an array.
fn print_json(args: &SimulateArgs, reports: &[Report]) -> anyhow::Result<()> {
    if args.json {
        let text = if reports.len() == 1 {
            serde_json::to_string_pretty(&reports[0])?
        } else {
            serde_json::to_string_pretty(&reports)?
        };
        outln!("{text}");
    }
    Ok(())
}

/// The controllers `--control` asks for.
fn kinds(c: ControlArg) -> Vec<ControlKind> {
    match c {
        ControlArg::Position => vec![ControlKind::Position],
        ControlArg::Tension => vec![ControlKind::Tension],
        ControlArg::Hybrid => vec![ControlKind::Hybrid],
        ControlArg::All => vec![ControlKind::Position, ControlKind::Tension, ControlKind::Hybrid],
    }
}

/// The seed's curve, or a circle of `--radius` about `--center` (each defaulting to the curve's).
fn seed_circle(args: &SimulateArgs, curve: Curve) -> anyhow::Result<Circle> {
    if args.radius.is_none() && args.center.is_none() {
        return Ok(curve.circle());
    }
    let c = curve.circle();
    Circle::new(args.center.unwrap_or(c.center()), args.radius.unwrap_or(c.radius()), 0.0, 1, 1.0, 0.0)
        .map_err(|e| exit::coded(exit::USAGE, format!("circle: {e}")))
}

/// One controller on a fresh plant: what `run circle --mock` does, in process.
fn simulate_one(
    args: &SimulateArgs,
    (robot, base, platform): (&cdpr_core::SeedRobot, &cdpr_core::SeedRobot, cdpr_core::platform::Platform),
    shape: &Shape<3>,
    kind: ControlKind,
    plant_config: cdpr_sim::PlantConfig,
    sensor: TensionSensor<4>,
    live: Option<&mut Logger>,
) -> anyhow::Result<(Record<4>, SampledPlan<3>)> {
    let period = 1.0 / args.rate;
    // The plant is the built-in robot with its seeded errors; `--robot` is only the controller's model.
    let mut plant = Plant::new(base, plant_config, shape.start()).context("the start pose of the simulated robot")?;
    let located = session::locate(robot, &plant.readings().map(|r| r.position)).map_err(|e| anyhow::anyhow!("{e}"))?;
    let timing = args.plan.timing(args.speed);
    let plan = plans::build(robot, Some(&located), shape, timing, args.plan.ramp(), period)
        .map_err(|e| exit::coded(exit::REFUSED, e.to_string()))?;
    let mut config = CycleConfig::new(kind, period);
    config.platform = platform;
    let cycle = Cycle::new(robot, config, sensor, located).map_err(|e| anyhow::anyhow!("controller settings: {e}"))?;
    let mut runner = Session::new(cycle, SessionConfig { stop_decel: args.stop_decel, ..Default::default() })
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let cap = plan.samples.len() + (10.0 / period).ceil() as usize;
    let record = match live {
        None => run_plan(robot, &mut plant, &plan, &mut runner, cap)?,
        Some(logger) => {
            let mut pace = Pace::new(robot, &plan, logger);
            run_plan_observed(robot, &mut plant, &plan, &mut runner, cap, &mut |c, p| pace.cycle(c, p))?
        }
    };
    Ok((record, plan))
}

/// Paces a simulated run to the wall clock and hands each cycle to the live view, as a run on the bus
/// hands its cycles to the log: the same record (`cdpr_host::record`), with the plant's truth; no bus
/// (bus time 0).
struct Pace<'a> {
    robot: &'a cdpr_core::SeedRobot,
    plan: &'a SampledPlan<3>,
    logger: &'a mut Logger,
    recorder: Recorder,
    start: Option<(Instant, f64)>,
}

impl<'a> Pace<'a> {
    fn new(robot: &'a cdpr_core::SeedRobot, plan: &'a SampledPlan<3>, logger: &'a mut Logger) -> Pace<'a> {
        Pace { robot, plan, logger, recorder: Recorder::new(), start: None }
    }

    fn cycle(&mut self, c: &Observed<'_, 3, 4>, plant: &Plant<4>) {
        let (wall0, t0) = *self.start.get_or_insert((Instant::now(), c.deadline));
        // Sleep to this cycle's wall-clock deadline; the lateness is the jitter.
        let deadline = wall0 + Duration::from_secs_f64((c.deadline - t0).max(0.0));
        let now = Instant::now();
        if deadline > now {
            std::thread::sleep(deadline - now);
        }
        let late = Instant::now().saturating_duration_since(deadline).as_secs_f64();
        let truth = Truth { pose: plant.true_pose(), tensions: plant.tensions() };
        let phase = cdpr_host::run::segment(self.plan, c.out);
        let paced = Observed { start: c.deadline + late, ..*c };
        self.logger.cycle(self.recorder.record(self.robot, &paced, phase, None, Some(truth)));
    }
}

fn curve_name(c: Curve) -> &'static str {
    match c {
        Curve::SeedCircle => "circle",
        Curve::Edge => "edge",
    }
}

/// The samples of the curve's segment.
fn curve_range<const M: usize, const N: usize>(plan: &SampledPlan<N>, rec: &Record<M, N>) -> std::ops::Range<usize> {
    let first = plan.segments.iter().find(|s| s.name != "ramp").map_or(0, |s| s.first) as f64;
    let from = rec.at_plan_index(first);
    from..rec.t.len()
}

fn report<const M: usize, const N: usize>(
    args: &SimulateArgs,
    curve: &'static str,
    circle: &Circle,
    limits: &cdpr_core::limits::Limits<M>,
    kind: ControlKind,
    rec: &Record<M, N>,
    plan: &SampledPlan<N>,
) -> Report {
    let all = rec.summary();
    let range = curve_range(plan, rec);
    let s = rec.summary_of(range.clone());
    let angle = angles(circle, rec);
    let table = TABLE_ANGLES
        .iter()
        .map(|&deg| {
            // 0 degrees is taken at the end of the lap, where the run is in its steady state (the start
            // is the homed pose itself).
            let target = if deg == 0.0 { 360.0 } else { deg };
            let k = range.clone().find(|&k| angle[k] >= target - 1e-9).unwrap_or(rec.t.len().saturating_sub(1));
            let e = rec.error(k);
            TableRow { s_deg: deg, dx_mm: e[0] * 1e3, dy_mm: e[1] * 1e3 }
        })
        .collect();
    let over_limit = outside_limits(rec, limits);
    let (outcome, message) = match rec.outcome {
        Some(o) => (
            o.name().to_string(),
            match o {
                cdpr_core::session::Outcome::SafetyStop(r) => Some(r.to_string()),
                o @ (cdpr_core::session::Outcome::BusLost { .. }
                | cdpr_core::session::Outcome::LinkLost
                | cdpr_core::session::Outcome::PlanUnderrun { .. }) => Some(o.to_string()),
                _ => None,
            },
        ),
        None => ("unfinished".to_string(), Some("the run did not end within its cycle cap".to_string())),
    };
    Report {
        calibration: None,
        robot: None,
        curve,
        control: kind.name(),
        plant: args.sim.plant.name(),
        seed: args.sim.seed,
        disturbance_n: args.plan.disturbance,
        rate_hz: args.rate,
        outcome,
        message,
        samples: s.samples,
        duration_s: rec.t.last().copied().unwrap_or(0.0),
        max_true_error_m: all.max_error,
        rms_true_error_m: all.rms_error,
        max_error_mm: s.max_error * 1e3,
        rms_error_mm: s.rms_error * 1e3,
        max_estimate_error_mm: range
            .clone()
            .map(|k| (rec.pose_est[k] - rec.pose_true[k]).rows(0, rec.positions.min(N)).norm())
            .fold(0.0, f64::max)
            * 1e3,
        tension_min_n: s.tension_min,
        tension_max_n: s.tension_max,
        tension_error_rms_n: s.tension_error_rms,
        tension_error_max_n: s.tension_error_max,
        slack_samples: s.slack_samples,
        over_limit_samples: over_limit,
        infeasible_samples: s.infeasible_samples,
        saturated_samples: s.saturated_samples,
        table,
    }
}

/// Samples whose true tensions leave the robot's [f_min, f_max].
fn outside_limits<const M: usize, const N: usize>(rec: &Record<M, N>, l: &cdpr_core::limits::Limits<M>) -> usize {
    rec.tensions.iter().filter(|f| (0..M).any(|i| f[i] > l.f_max[i] || f[i] < l.f_min[i])).count()
}

fn print_table(r: &Report) {
    outln!(
        "{} / {} control / {} plant: {} ({}), {} samples, error max {:.3} mm rms {:.3} mm, tensions [{:.2}, {:.2}] N, \
         estimate error rms {:.2} N, slack samples {}, outside [f_min, f_max] {}",
        r.curve,
        r.control,
        r.plant,
        r.outcome,
        r.message.as_deref().unwrap_or("-"),
        r.samples,
        r.max_error_mm,
        r.rms_error_mm,
        r.tension_min_n,
        r.tension_max_n,
        r.tension_error_rms_n,
        r.slack_samples,
        r.over_limit_samples
    );
    outln!("  s [deg]   dX [mm]   dY [mm]");
    for row in &r.table {
        outln!("  {:7.0} {:9.4} {:9.4}", row.s_deg, row.dx_mm, row.dy_mm);
    }
}

/// Angle along the circle of each sample's set pose, degrees from the circle's start, unwrapped.
fn angles<const M: usize, const N: usize>(circle: &Circle, rec: &Record<M, N>) -> Vec<f64> {
    let start = circle.angle(0.0);
    let p0: SVector<f64, 3> = cdpr_core::trajectory::Path::<3>::pose(circle, 0.0);
    let c = [p0[0] - circle.radius() * start.cos(), p0[1] - circle.radius() * start.sin()];
    let mut out = Vec::with_capacity(rec.t.len());
    let mut prev = 0.0f64;
    for p in &rec.pose_set {
        let raw = ((p[1] - c[1]).atan2(p[0] - c[0]) - start).to_degrees();
        // Unwrap against the previous sample: the circle turns less than 180 degrees per cycle.
        let mut a = raw.rem_euclid(360.0);
        while a - prev > 180.0 {
            a -= 360.0;
        }
        while prev - a > 180.0 {
            a += 360.0;
        }
        prev = a;
        out.push(a);
    }
    out
}

fn write_outputs(
    dir: &Path,
    robot: &cdpr_core::SeedRobot,
    kind: ControlKind,
    circle: &Circle,
    rec: &Record<4>,
    _plan: &SampledPlan<3>,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)?;
    let name = kind.name();
    let s = angles(circle, rec);
    let mut csv = String::from(
        "t_s,s_deg,x_set_mm,y_set_mm,x_mm,y_mm,error_mm,L1_mm,L2_mm,L3_mm,L4_mm,F1_n,F2_n,F3_n,F4_n,Fset1_n,Fset2_n,Fset3_n,Fset4_n,Fmeas1_n,Fmeas2_n,Fmeas3_n,Fmeas4_n\n",
    );
    for k in 0..rec.t.len() {
        let (ps, pt) = (rec.pose_set[k], rec.pose_true[k]);
        let _ = write!(
            csv,
            "{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.5}",
            rec.t[k],
            s[k],
            ps[0] * 1e3,
            ps[1] * 1e3,
            pt[0] * 1e3,
            pt[1] * 1e3,
            rec.error(k).norm() * 1e3
        );
        for v in rec.lengths[k].iter() {
            let _ = write!(csv, ",{:.4}", v * 1e3);
        }
        for f in [&rec.tensions[k], &rec.tensions_set[k], &rec.tensions_est[k]] {
            for v in f.iter() {
                let _ = write!(csv, ",{v:.4}");
            }
        }
        csv.push('\n');
    }
    std::fs::write(dir.join(format!("{name}.csv")), csv)?;
    let limits =
        |get: fn(&cdpr_core::robot::Cable) -> f64| -> Vec<f64> { (0..4).map(|i| get(robot.cable(i))).collect() };
    for (file, fig) in figures(
        name,
        &s,
        rec,
        &limits(|c| c.length_min),
        &limits(|c| c.length_max),
        &limits(|c| c.f_min),
        &limits(|c| c.f_max),
    ) {
        std::fs::write(dir.join(format!("{name}-{file}.svg")), fig.svg()?)?;
    }
    Ok(())
}

/// Figs. 5 and 6 and the error against s: lengths with their limits, true tensions with f_min and
/// f_max, error components with 0. Limits in m and N, per cable.
fn figures(
    name: &str,
    s: &[f64],
    rec: &Record<4>,
    l_min: &[f64],
    l_max: &[f64],
    f_min: &[f64],
    f_max: &[f64],
) -> Vec<(&'static str, Figure)> {
    // Plots are decimated to ~2000 points: enough for the eye, small files.
    let idx = plot::decimate(rec.t.len(), 2000);
    let line = |label: String, colour, get: &dyn Fn(usize) -> f64| {
        Series::new(label, idx.iter().map(|&k| (s[k], get(k))).collect(), colour)
    };
    let cables = |get: &dyn Fn(usize, usize) -> f64| -> Vec<Series> {
        (0..4).map(|i| line(format!("cable {}", i + 1), PALETTE[i], &|k| get(k, i))).collect()
    };
    let mm: Vec<f64> = l_min.iter().chain(l_max).map(|v| v * 1e3).collect();
    let grey = RGBColor(90, 90, 90);
    let lengths = Panel {
        caption: String::new(),
        x_label: "s [deg]".into(),
        y_label: "commanded length L [mm]".into(),
        series: cables(&|k, i| rec.lengths[k][i] * 1e3),
        limits: [plot::cable_limits("L_min", "mm", &mm[..4], grey), plot::cable_limits("L_max", "mm", &mm[4..], grey)]
            .concat(),
    };
    let tensions = Panel {
        caption: String::new(),
        x_label: "s [deg]".into(),
        y_label: "true tension F [N]".into(),
        series: cables(&|k, i| rec.tensions[k][i]),
        limits: [plot::cable_limits("f_min", "N", f_min, grey), plot::cable_limits("f_max", "N", f_max, grey)].concat(),
    };
    let error = Panel {
        caption: String::new(),
        x_label: "s [deg]".into(),
        y_label: "true position error [mm]".into(),
        series: vec![
            line("dX".into(), PALETTE[0], &|k| rec.error(k)[0] * 1e3),
            line("dY".into(), PALETTE[1], &|k| rec.error(k)[1] * 1e3),
            line("|e|".into(), RGBColor(0, 0, 0), &|k| rec.error(k).norm() * 1e3).width(2),
        ],
        limits: vec![Limit { name: "0 mm".into(), value: 0.0, colour: grey }],
    };
    vec![
        ("lengths", Figure::single(format!("Fig. 5: commanded cable lengths ({name} control)"), lengths)),
        ("tensions", Figure::single(format!("Fig. 6: true cable tensions ({name} control)"), tensions)),
        ("error", Figure::single(format!("Tracking error, true minus set pose ({name} control)"), error)),
    ]
}
