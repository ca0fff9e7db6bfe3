//! `home`: declares where the platform is now. Each cable's winch zero becomes its present encoder
//! reading at the rest length of the declared pose: the inverse-kinematics length minus the stretch
//! `L F / EA` of the tension the servo's load reports now (through the file's load calibration, else
//! the SM30's nominal one; about zero for cables just taut). The homed robot is written as a TOML
//! description (`--out`, else stdout) for `run --robot`, keeping what the file had besides the
//! winches (load calibration, platform, calibration records). Then a session on the homed robot
//! ramps the planned tension from nothing to the robot's own over `--ramp-s`, holding the declared
//! pose under tension control: supervised like every run (alarms, slack once a cable is planned
//! taut, over-tension, a lost estimate, goals not held; Ctrl-C stops the ramp and holds).
//! `--no-pretension` only computes and writes the file.
//!
//! The SMS multi-turn turn count is lost on power-off (ref §4): home again after a power cycle.

use std::cell::RefCell;
use std::path::PathBuf;

use anyhow::Context as _;
use cdpr_core::control::ControlKind;
use cdpr_core::cycle::{Cycle, CycleConfig};
use cdpr_core::description::Description;
use cdpr_core::kinematics::inverse;
use cdpr_core::nalgebra::SVector;
use cdpr_core::sensing::TensionSensor;
use cdpr_core::session::{self, Outcome, PlanSample, Pretension, Procedure, SampledPlan, Session, SessionConfig};
use cdpr_core::stretch::rest_length;
use cdpr_core::tension::{Choice, Method, distribute};
use cdpr_core::{MotionPattern, Robot, with_any_robot};
use cdpr_host::run::{RunHooks, follow};
use cdpr_host::shell::{self, reading};
use cdpr_servo::ServoId;
use cdpr_sim::PlantConfig;
use clap::Args;

use crate::args::bus::BusArgs;
use crate::args::robot::{self as robot_arg, AnyLoaded};
use crate::exit;

/// The longest pretension ramp, s.
const MAX_RAMP_S: f64 = 600.0;
/// Control rate of the ramp, Hz.
const RATE: f64 = 50.0;

/// `home` options.
#[derive(Args, Debug)]
pub struct HomeArgs {
    #[command(flatten)]
    pub bus: BusArgs,
    /// Robot before homing: `seed` (default), `seed-literal`, or a description file of any supported
    /// type.
    #[arg(long, value_name = "FILE")]
    pub robot: Option<String>,
    /// The platform's present pose in the robot pattern's coordinates, m and rad (the seed's
    /// X,Y[,PHI]; trailing angles left out are 0).
    #[arg(long, value_name = "X,Y[,...]", value_parser = crate::args::parse::coordinates, allow_hyphen_values = true)]
    pub pose: crate::args::parse::Coordinates,
    /// Write the homed robot description here (default: stdout).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Duration of the pretension ramp, s (at most 600).
    #[arg(long, default_value_t = 2.0)]
    pub ramp_s: f64,
    /// Do not move: only compute and write the homed description.
    #[arg(long)]
    pub no_pretension: bool,
}

/// Runs `home`.
pub fn run(a: &HomeArgs) -> anyhow::Result<u8> {
    if !(a.ramp_s.is_finite() && a.ramp_s > 0.0 && a.ramp_s <= MAX_RAMP_S) {
        return Err(exit::coded(
            exit::USAGE,
            format!("--ramp-s {} must be a positive number of seconds, at most {MAX_RAMP_S}", a.ramp_s),
        ));
    }
    let loaded = robot_arg::load_any(a.robot.as_deref())?;
    with_any_robot!(&loaded.robot, r => home(a, &loaded, r))
}

/// Homes `robot` at `--pose`, of any type.
fn home<P: MotionPattern<N>, const N: usize, const M: usize>(
    a: &HomeArgs,
    loaded: &AnyLoaded,
    robot: &Robot<P, N, M>,
) -> anyhow::Result<u8> {
    let pose = SVector::<f64, N>::from_column_slice(&loaded.pose_from::<P, N>(
        "--pose",
        Some(&a.pose.0),
        robot.centre_pose(),
    )?);
    let kin = inverse(robot, &pose).map_err(|e| exit::coded(exit::USAGE, format!("--pose: {e}")))?;
    let platform = loaded.platform::<P, N>(cdpr_core::seed::PLATFORM_MASS)?;
    let plant = loaded.plant_config::<P, N>(PlantConfig::seed(), cdpr_core::seed::PLATFORM_MASS)?;
    let mut rig = a.bus.open_any(loaded, pose.iter().copied().collect(), plant)?;
    let ids = ServoId::of_cables::<M>();
    let fb = shell::read(&mut rig, &ids).map_err(|e| exit::coded(exit::BUS, format!("reading the servos: {e}")))?;
    // The cables' present tensions from the servo loads (about zero for cables just taut): the
    // encoder reading then stands for the rest length L - L F / EA, not for the geometric length.
    let file_sensor = loaded.description.sensor(robot);
    let sensor = file_sensor.unwrap_or_else(|| TensionSensor::nominal(robot));
    let now = sensor.tensions(&fb.map(|f| f.load), &fb.map(|f| f.speed));
    let f_now: [f64; M] = std::array::from_fn(|i| if now[i].is_finite() { now[i].max(0.0) } else { 0.0 });
    // The servo's multi-turn register spans +-32767 steps (about 1.6 m of cable on the seed's drum);
    // where the homed zero shifts a cable's length range beyond it, the range is narrowed to fit.
    let mut cables = *robot.cables();
    for (i, c) in cables.iter_mut().enumerate() {
        c.winch.zero_offset = fb[i].position;
        c.winch.reference_length = rest_length(kin.lengths[i], f_now[i], c.ea);
        let margin = 100.0;
        let lo_hi = [
            c.winch.length_exact(-(cdpr_core::winch::MAX_STEPS as f64) + margin),
            c.winch.length_exact(cdpr_core::winch::MAX_STEPS as f64 - margin),
        ];
        let (lo, hi) = (lo_hi[0].min(lo_hi[1]), lo_hi[0].max(lo_hi[1]));
        if c.length_min < lo || c.length_max > hi {
            let (new_min, new_max) = (c.length_min.max(lo), c.length_max.min(hi));
            eprintln!(
                "cdpr-cli: cable {}: length range narrowed from [{:.3}, {:.3}] m to [{:.3}, {:.3}] m to fit the servo's multi-turn range from this zero (reset the turn count with `setup` and home again to recentre it)",
                i + 1,
                c.length_min,
                c.length_max,
                new_min,
                new_max
            );
            c.length_min = new_min;
            c.length_max = new_max;
        }
    }
    let homed = Robot::<P, N, M>::with_layout(cables, robot.layout()).context("the homed robot")?;
    let at: Vec<String> = pose.iter().map(|v| format!("{v:.4}")).collect();
    let name = format!("{} homed at ({})", loaded.name, at.join(", "));
    let mut d = Description::of(&homed, &name);
    d.platform = loaded.description.platform.clone();
    d.frame = loaded.description.frame.clone();
    d.calibration = loaded.description.calibration.clone();
    if let Some(s) = &file_sensor {
        d.set_sensor(s);
    }
    let text = d.to_toml();
    match &a.out {
        Some(p) => std::fs::write(p, &text).with_context(|| format!("writing {}", p.display()))?,
        None => out!("{text}"),
    }
    if a.no_pretension {
        return Ok(exit::OK);
    }
    // Every cable must reach its pretension: a target out of the winch's range is refused before
    // anything moves, with what to do about it.
    // Under gravity the cables already carry the weight: the targets are the tensions that hold it.
    let td =
        distribute(&kin, &platform.weight::<P, N>(&pose), homed.limits(), Method::Exact(Choice::ClampedClosedForm));
    for i in 0..M {
        let l = rest_length(kin.lengths[i], td.tensions[i], homed.cable(i).ea);
        homed.winch_steps(i, l).map_err(|e| {
            exit::coded(
                exit::REFUSED,
                format!(
                    "cable {}: the pretension target {l:.4} m is out of range ({e}); nothing moved. Check the pose \
                     given to --pose, or reset the turn count with `setup` and home again",
                    i + 1
                ),
            )
        })?;
    }

    // The ramp: one session on the homed robot, tension control, from no planned tension to the full.
    let period = 1.0 / RATE;
    let mut readings = fb.map(|f| reading(&f));
    let located = session::locate(&homed, &fb.map(|f| f.position))
        .map_err(|e| exit::coded(exit::REFUSED, format!("the homed robot: {e}")))?;
    let mut config = CycleConfig::new(ControlKind::Tension, period);
    config.platform = platform;
    let cycle = Cycle::new(&homed, config, sensor, located).map_err(|e| exit::coded(exit::USAGE, e.to_string()))?;
    let mut session =
        Session::new(cycle, SessionConfig::default()).map_err(|e| exit::coded(exit::USAGE, e.to_string()))?;
    // On a table the planned tension ramps up from nothing. A suspended platform hangs on its
    // cables already, and no lower level holds its weight: the ramp holds the robot's own level.
    let from = if platform.has_gravity() { 1.0 } else { 0.0 };
    session.begin(Procedure::follow().with_pretension(Pretension { from, to: 1.0, floor: 0.0 }));
    let mut plan = SampledPlan::new(period);
    plan.push("pretension", (0..=(a.ramp_s * RATE).ceil() as usize).map(|_| PlanSample::still(pose)));
    let hold = session::arm(&mut readings);
    shell::arm(&mut rig, &ids, &hold)
        .map_err(|e| exit::coded(exit::BUS, format!("cannot enable the servos: {e} (torque state unknown)")))?;
    let interrupts = crate::signals::install()?;
    let notes = RefCell::new(Vec::new());
    let notify = |m: &str| eprintln!("cdpr-cli: {m}");
    let mut request = crate::signals::requests(&interrupts, &notify);
    let mut record = |_: &cdpr_host::record::CycleRecord, _: f64| {};
    let mut event = |_: f64, _: &'static str, text: String| notes.borrow_mut().push(text);
    let done = follow(
        &mut rig,
        ids,
        &homed,
        &plan,
        &mut session,
        readings,
        RunHooks { request: &mut request, record: &mut record, event: &mut event },
    );
    for n in notes.borrow().iter() {
        eprintln!("cdpr-cli: {n}");
    }
    match done.outcome {
        Outcome::Completed => {
            eprintln!(
                "cdpr-cli: homed at {}; pretension {:.1}-{:.1} N; the servos hold it (torque on)",
                crate::args::parse::pose_words::<P, N>(&pose),
                done.stats.tension_desired_n.min,
                done.stats.tension_desired_n.max
            );
            Ok(exit::OK)
        }
        o => {
            let m = done.stats.message.unwrap_or_default();
            let servos = match o {
                Outcome::Interrupted(cdpr_core::session::Interrupt::Release) => "torque released",
                Outcome::BusLost { .. } => "the servos hold their last goals",
                _ => "the servos hold where the ramp stopped (torque on)",
            };
            eprintln!("cdpr-cli: the pretension ramp stopped: {m}; {servos}");
            Ok(exit::of_outcome(&o))
        }
    }
}
