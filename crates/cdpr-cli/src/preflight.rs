//! The pre-flight check: every sample of a plan must be inside the frame, wrench-feasible for the
//! planned inertial wrench plus a disturbance box (+-2 N by default, the seed paper's disturbance),
//! within each cable's length range and the winch's multi-turn range, and no motor may exceed its
//! speed. `run` refuses a plan that fails (exit 3) before anything is written to the bus; `check`
//! prints the same report.

use cdpr_core::kinematics::inverse;
use cdpr_core::nalgebra::SVector;
use cdpr_core::tension::{Choice, Method, distribute};
use cdpr_core::workspace::{WrenchBox, feasibility};
use cdpr_core::{PlanarPose, SeedRobot};
use serde::Serialize;

use crate::traj::Plan;

/// Speed limit of a servo when nothing else is known, steps/s: the STS/SDK figure "0-3400 steps/s"
/// (ref §3); the SM30's no-load speed is not published.
pub const DEFAULT_MAX_MOTOR_SPEED: f64 = 3400.0;

/// What the check requires.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Disturbance force that must be balanced on each axis, N (moments: 0).
    pub disturbance: f64,
    /// Platform mass for the inertial wrench `-m a`, kg.
    pub mass: f64,
    /// Largest motor speed, steps/s.
    pub max_motor_speed: f64,
    /// How far the controller may move each cable's commanded rest length away from the planned one,
    /// m (its force- and position-loop correction bounds, see [`command_band`]).
    pub command_band: [f64; 4],
}

/// The largest change of each cable's command the controller `control` may make on top of the
/// stretch-compensated rest length: the force loop's bound plus what the position loop's bound can do
/// to the cable (a translation of `max_pose_correction` and a rotation of it over the reach, on an arm
/// as long as the attachment).
pub fn command_band(robot: &SeedRobot, control: &cdpr_core::control::ControlConfig) -> [f64; 4] {
    use cdpr_core::control::ControlKind;
    if control.kind != ControlKind::Hybrid {
        return [0.0; 4];
    }
    let ell = robot.characteristic_length();
    std::array::from_fn(|i| {
        let arm = robot.cable(i).attachment.norm();
        control.max_length_correction + control.max_pose_correction * (1.0 + arm / ell)
    })
}

/// Per-sample values (for `check --json` and its plot).
#[derive(Clone, Debug, Serialize)]
pub struct SampleReport {
    /// s.
    pub t: f64,
    /// Segment name.
    pub segment: &'static str,
    /// x, y (m), phi (rad).
    pub pose: [f64; 3],
    /// Cable lengths, m.
    pub lengths: [f64; 4],
    /// Planned tensions, N.
    pub tensions: [f64; 4],
    /// Capacity margin, N.
    pub margin: f64,
    /// Motor speeds, steps/s (signed).
    pub motor_speeds: [f64; 4],
}

/// The first failing sample and why.
#[derive(Clone, Debug, Serialize)]
pub struct Violation {
    /// Sample index in the plan.
    pub sample: usize,
    /// s.
    pub t: f64,
    /// Segment name.
    pub segment: &'static str,
    /// x, y (m), phi (rad).
    pub pose: [f64; 3],
    /// Why.
    pub reason: String,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "sample {} (t = {:.3} s, {}, x = {:.4} m, y = {:.4} m, phi = {:.4} rad): {}",
            self.sample, self.t, self.segment, self.pose[0], self.pose[1], self.pose[2], self.reason
        )
    }
}

/// Min and max of a quantity.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Range {
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Range {
    fn empty() -> Range {
        Range { min: f64::INFINITY, max: f64::NEG_INFINITY }
    }
    fn add(&mut self, x: f64) {
        self.min = self.min.min(x);
        self.max = self.max.max(x);
    }
}

/// The whole report.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// True when every sample passes.
    pub ok: bool,
    /// Number of samples.
    pub samples: usize,
    /// Duration, s.
    pub duration_s: f64,
    /// The first failing sample.
    pub first_violation: Option<Violation>,
    /// Number of failing samples.
    pub violations: usize,
    /// Cable length range per cable, m.
    pub lengths_m: [Range; 4],
    /// Planned tension range over all cables, N.
    pub tensions_n: Range,
    /// Smallest capacity margin, N.
    pub min_margin_n: f64,
    /// Largest motor speed magnitude, steps/s, and the limit.
    pub max_motor_speed: f64,
    /// The limit used, steps/s.
    pub motor_speed_limit: f64,
    /// Per-sample values (only kept when asked for).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub per_sample: Vec<SampleReport>,
}

/// Checks every sample of `plan`; `keep` keeps the per-sample values (every `keep`-th sample).
pub fn check(robot: &SeedRobot, plan: &Plan, limits: &Limits, keep: Option<usize>) -> Report {
    let mut report = Report {
        ok: true,
        samples: plan.samples.len(),
        duration_s: plan.duration(),
        first_violation: None,
        violations: 0,
        lengths_m: [Range::empty(); 4],
        tensions_n: Range::empty(),
        min_margin_n: f64::INFINITY,
        max_motor_speed: 0.0,
        motor_speed_limit: limits.max_motor_speed,
        per_sample: Vec::new(),
    };
    for (k, s) in plan.samples.iter().enumerate() {
        let pose = s.pose;
        let fail = |reason: String| Violation {
            sample: k,
            t: s.t,
            segment: plan.segment_of(k),
            pose: [pose[0], pose[1], pose[2]],
            reason,
        };
        let violation = match inverse(robot, &pose) {
            Err(e) => Some(fail(format!("no inverse kinematics ({e})"))),
            Ok(kin) => {
                let w_inertial: SVector<f64, 3> = -s.acc * limits.mass;
                let mut wbox = WrenchBox::symmetric::<PlanarPose>(limits.disturbance, 0.0);
                wbox.lower += w_inertial;
                wbox.upper += w_inertial;
                let feas = feasibility(robot, &kin, &wbox);
                report.min_margin_n = report.min_margin_n.min(feas.margin);
                let td = distribute(&kin, &w_inertial, robot.limits(), Method::Exact(Choice::ClampedClosedForm));
                let speeds = kin.cable_speeds::<PlanarPose>(&s.vel);
                let mut motor = [0.0; 4];
                let mut bad = None;
                for i in 0..4 {
                    let c = robot.cable(i);
                    let l = kin.lengths[i];
                    // What will be sent: the rest length under the planned tension, moved by at most
                    // the controller's corrections either way.
                    let rest = cdpr_core::stretch::rest_length(l, td.tensions[i], c.ea);
                    let band = limits.command_band[i];
                    let (lo, hi) = (rest - band, rest + band);
                    report.lengths_m[i].add(l);
                    report.tensions_n.add(td.tensions[i]);
                    motor[i] = c.winch.motor_speed(speeds[i]);
                    report.max_motor_speed = report.max_motor_speed.max(motor[i].abs());
                    if bad.is_some() {
                        continue;
                    }
                    if l < c.length_min || l > c.length_max {
                        bad = Some(format!(
                            "cable {} length {:.4} m outside its range [{:.3}, {:.3}] m",
                            i + 1,
                            l,
                            c.length_min,
                            c.length_max
                        ));
                    } else if lo < c.length_min || hi > c.length_max {
                        bad = Some(format!(
                            "cable {} command {:.4}-{:.4} m (rest length {:.4} m under {:.1} N, +-{:.1} mm of allowed \
                             corrections) outside its range [{:.3}, {:.3}] m",
                            i + 1,
                            lo,
                            hi,
                            rest,
                            td.tensions[i],
                            band * 1e3,
                            c.length_min,
                            c.length_max
                        ));
                    } else if let Some(e) = [lo, hi].iter().find_map(|&x| c.winch.steps(i, x).err()) {
                        bad = Some(format!("cable {}: commanded steps: {e}", i + 1));
                    } else if motor[i].abs() > limits.max_motor_speed {
                        bad = Some(format!(
                            "motor {} would turn at {:.0} steps/s, above its limit of {:.0} steps/s (slow down with --speed)",
                            i + 1,
                            motor[i].abs(),
                            limits.max_motor_speed
                        ));
                    }
                }
                if keep.is_some_and(|n| k % n.max(1) == 0 || k + 1 == plan.samples.len()) {
                    report.per_sample.push(SampleReport {
                        t: s.t,
                        segment: plan.segment_of(k),
                        pose: [pose[0], pose[1], pose[2]],
                        lengths: kin.lengths.into(),
                        tensions: td.tensions.into(),
                        margin: feas.margin,
                        motor_speeds: motor,
                    });
                }
                if !feas.feasible && bad.is_none() {
                    bad = Some(if feas.closure {
                        format!(
                            "outside the wrench-feasible workspace: capacity margin {:.3} N for +-{} N of disturbance within tensions [{}, {}] N",
                            feas.margin,
                            limits.disturbance,
                            robot.cable(0).f_min,
                            robot.cable(0).f_max
                        )
                    } else {
                        "outside the wrench-feasible workspace: not wrench-closure (no positive tensions balance the platform)".to_string()
                    });
                }
                bad.map(fail)
            }
        };
        if let Some(v) = violation {
            report.violations += 1;
            report.ok = false;
            if report.first_violation.is_none() {
                report.first_violation = Some(v);
            }
        }
    }
    report
}
