//! `home`: declares where the platform is now. Each cable's winch zero becomes its present encoder
//! reading at the rest length of the declared pose: the inverse-kinematics length minus the stretch
//! `L F / EA` of the tension the servo's load reports now (about zero for cables just taut). The homed
//! robot is written as a TOML description (`--out`, else stdout) for `run --robot`. Then the cables
//! are wound in, over `--ramp-s`, to the rest lengths of the planned pretension, so the platform ends
//! up held at the declared pose under tension. `--no-pretension` only computes and writes the file.
//!
//! The SMS multi-turn turn count is lost on power-off (ref §4): home again after a power cycle.

use std::path::PathBuf;

use anyhow::Context as _;
use cdpr_core::cycle::{ALARM_BITS, SupervisorConfig, alarm_names};
use cdpr_core::description::Description;
use cdpr_core::kinematics::inverse;
use cdpr_core::nalgebra::SVector;
use cdpr_core::sensing::TensionSensor;
use cdpr_core::stretch::rest_length;
use cdpr_core::tension::{Choice, Method, distribute};
use cdpr_servo::{Feedback, Goal, ServoId};
use clap::Args;

use crate::bus_args::BusArgs;
use crate::ids::servo_ids;
use crate::{exit, robot_arg, traj};

/// `home` options.
#[derive(Args, Debug)]
pub struct HomeArgs {
    #[command(flatten)]
    pub bus: BusArgs,
    /// Robot before homing: `seed` (default), `seed-literal`, or a description file.
    #[arg(long, value_name = "FILE")]
    pub robot: Option<String>,
    /// The platform's present pose, X,Y[,PHI] in m and rad.
    #[arg(long, value_name = "X,Y[,PHI]", value_parser = traj::parse_pose, allow_hyphen_values = true)]
    pub pose: SVector<f64, 3>,
    /// Write the homed robot description here (default: stdout).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Duration of the pretension ramp, s.
    #[arg(long, default_value_t = 2.0)]
    pub ramp_s: f64,
    /// Do not move: only compute and write the homed description.
    #[arg(long)]
    pub no_pretension: bool,
}

/// Runs `home`.
pub fn run(a: &HomeArgs) -> anyhow::Result<u8> {
    if !(a.ramp_s.is_finite() && a.ramp_s > 0.0) {
        return Err(exit::coded(exit::USAGE, format!("--ramp-s {} must be a positive number of seconds", a.ramp_s)));
    }
    let loaded = robot_arg::load(a.robot.as_deref())?;
    let kin = inverse(&loaded.robot, &a.pose).map_err(|e| exit::coded(exit::USAGE, format!("--pose: {e}")))?;
    let mut rig = a.bus.open(&loaded)?;
    let ids = servo_ids();
    let mut fb = [Feedback::default(); 4];
    rig.bus
        .sync_read_feedback(&ids, &mut fb)
        .map_err(|e| exit::coded(exit::BUS, format!("reading the servos: {e}")))?;
    // The cables' present tensions from the servo loads (about zero for cables just taut): the
    // encoder reading then stands for the rest length L - L F / EA, not for the geometric length.
    let sensor = TensionSensor::nominal(&loaded.robot);
    let estimate = |fb: &[Feedback; 4]| sensor.tensions(&fb.map(|f| f.load), &fb.map(|f| f.speed));
    let now = estimate(&fb);
    let f_now: [f64; 4] = std::array::from_fn(|i| if now[i].is_finite() { now[i].max(0.0) } else { 0.0 });
    // The servo's multi-turn register spans +-32767 steps (about 1.6 m of cable on the seed's drum);
    // where the homed zero shifts a cable's length range beyond it, the range is narrowed to fit.
    let mut cables = *loaded.robot.cables();
    for (i, c) in cables.iter_mut().enumerate() {
        c.winch.zero_offset = fb[i].position;
        c.winch.reference_length = rest_length(kin.lengths[i], f_now[i], c.ea);
        let margin = 100.0;
        let a = c.winch.length_exact(-(cdpr_core::winch::MAX_STEPS as f64) + margin);
        let b = c.winch.length_exact(cdpr_core::winch::MAX_STEPS as f64 - margin);
        let (lo, hi) = (a.min(b), a.max(b));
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
    let homed = cdpr_core::SeedRobot::new(cables).context("the homed robot")?;
    let name = format!("{} homed at ({:.4}, {:.4}, {:.4})", loaded.name, a.pose[0], a.pose[1], a.pose[2]);
    let text = Description::of(&homed, &name).to_toml();
    match &a.out {
        Some(p) => std::fs::write(p, &text).with_context(|| format!("writing {}", p.display()))?,
        None => out!("{text}"),
    }
    if a.no_pretension {
        return Ok(exit::OK);
    }
    // Pretension: wind in by the stretch of the planned tensions at the declared pose. Every target
    // must be reachable: a cable that cannot get its pretension is an error, not left where it is.
    let td = distribute(&kin, &SVector::zeros(), homed.limits(), Method::Exact(Choice::ClampedClosedForm));
    let mut target = [0i32; 4];
    for i in 0..4 {
        let c = homed.cable(i);
        let l = rest_length(kin.lengths[i], td.tensions[i], c.ea);
        target[i] = c.winch.steps(i, l).map_err(|e| {
            exit::coded(exit::REFUSED, format!("cable {}: the pretension target {l:.4} m is out of range: {e}", i + 1))
        })?;
    }
    let start: [i32; 4] = std::array::from_fn(|i| fb[i].position);
    let hold: [(ServoId, Goal); 4] = std::array::from_fn(|i| (ids[i], Goal { position: start[i], ..Goal::default() }));
    rig.bus.sync_write_goals(&hold).map_err(|e| exit::coded(exit::BUS, e.to_string()))?;
    for id in ids {
        rig.bus.set_torque(id, true).map_err(|e| exit::coded(exit::BUS, e.to_string()))?;
    }
    // The ramp is supervised like every run: signals, alarm bits and over-tension (the cycle's
    // thresholds), every step. A stop holds the servos where they are.
    let interrupts = crate::signals::install()?;
    let limits = SupervisorConfig::default();
    let n = (a.ramp_s * 50.0).ceil() as usize;
    let t0 = rig.clock.now();
    let mut goals = hold;
    for k in 0..=n {
        let f = k as f64 / n as f64;
        let stop = if interrupts.ints() > 0 || interrupts.terminated() {
            Some((exit::INTERRUPTED, "interrupted: the pretension ramp stopped; the servos hold".to_string()))
        } else if let Some((i, bits)) = fb.iter().enumerate().find_map(|(i, f)| {
            let b = f.status.bits() & ALARM_BITS;
            (b != 0).then_some((i, b))
        }) {
            let names: Vec<&str> = alarm_names(bits).collect();
            Some((exit::SAFETY, format!("servo {} (cable {}) reports {}", ids[i], i + 1, names.join(", "))))
        } else {
            let f_est = estimate(&fb);
            (0..4).find(|&i| !(f_est[i] <= homed.cable(i).f_max * limits.over_tension_factor)).map(|i| {
                (exit::SAFETY, format!("cable {} over-tension ({:.1} N) during the pretension ramp", i + 1, f_est[i]))
            })
        };
        if let Some((code, msg)) = stop {
            let here: [(ServoId, Goal); 4] =
                std::array::from_fn(|i| (ids[i], Goal { position: fb[i].position, ..Goal::default() }));
            let _ = rig.bus.sync_write_goals(&here);
            eprintln!("cdpr-cli: {msg}");
            return Ok(code);
        }
        for i in 0..4 {
            let p = start[i] as f64 + f * (target[i] - start[i]) as f64;
            goals[i].1 = Goal { position: p.round() as i32, ..Goal::default() };
        }
        rig.clock.sleep_until(t0 + k as f64 / 50.0);
        rig.bus.cycle(&goals, &ids, &mut fb).map_err(|e| exit::coded(exit::BUS, format!("pretension ramp: {e}")))?;
    }
    eprintln!(
        "cdpr-cli: homed at x = {:.4} m, y = {:.4} m, phi = {:.4} rad; pretension {:.1}-{:.1} N (wound in {:?} steps); holding",
        a.pose[0],
        a.pose[1],
        a.pose[2],
        td.tensions.min(),
        td.tensions.max(),
        std::array::from_fn::<i32, 4, _>(|i| start[i] - target[i])
    );
    Ok(exit::OK)
}
