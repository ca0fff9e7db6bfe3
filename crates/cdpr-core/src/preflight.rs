//! The pre-flight check (std): every sample of a plan must be inside the frame, wrench-feasible for the
//! planned inertial wrench plus a disturbance box, within each cable's length range and the winch's
//! multi-turn range for every command the controller may send, and no motor may exceed its speed. A
//! run is refused before anything reaches the bus when a sample fails; each failure is a typed
//! [`Problem`] naming the cable or motor and the numbers.

use crate::Real;
use std::string::ToString;
use std::vec::Vec;

use nalgebra::SVector;

use crate::control::{ControlConfig, ControlKind};
use crate::cycle::CycleConfig;
use crate::error::CoreError;
use crate::kinematics::inverse;
use crate::pattern::MotionPattern;
use crate::platform::Platform;
use crate::robot::Robot;
use crate::session::SampledPlan;
use crate::tension::{Choice, Method, distribute};
use crate::workspace::{WrenchBox, feasibility};

/// Speed limit of a servo when nothing else is known, steps/s: the STS/SDK figure "0-3400 steps/s"
/// (feetech-protocol.md section 3); the SM30's no-load speed is not published.
pub const DEFAULT_MAX_MOTOR_SPEED: Real = 3400.0;

/// What the check requires of every sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Limits<const M: usize> {
    /// Disturbance force that must be balanced on each translation axis, N (moments: 0).
    pub disturbance: Real,
    /// The platform whose weight and inertial wrench the cables must balance (the cycle's, from the
    /// robot file).
    pub platform: Platform,
    /// Largest motor speed, steps/s.
    pub max_motor_speed: Real,
    /// How far the controller may move each cable's commanded rest length away from the planned one,
    /// m, at rest (its force- and position-loop correction bounds, see [`command_band`]).
    pub command_band: [Real; M],
    /// How far ahead of the set pose the cycle commands, s (the servos' lag plus one period): a
    /// moving cable's command runs ahead by its speed times this.
    pub lead: Real,
}

impl<const M: usize> Limits<M> {
    /// The limits of the cycle `config` on `robot`, with a disturbance box of `disturbance` N and a
    /// motor speed limit.
    pub fn of<P: MotionPattern<N>, const N: usize>(
        robot: &Robot<P, N, M>,
        config: &CycleConfig,
        disturbance: Real,
        max_motor_speed: Real,
    ) -> Self {
        Limits {
            disturbance,
            platform: config.platform,
            max_motor_speed,
            command_band: command_band(robot, &config.control),
            lead: config.servo_lag + config.period,
        }
    }
}

/// The largest change of each cable's command the controller `control` may make on top of the
/// stretch-compensated rest length: the force loop's bound plus what the position loop's bound can do
/// to the cable. The position loop bounds each translation axis by `max_pose_correction` (and each
/// rotation by it over the reach), so the translation's norm reaches `sqrt(axes)` times it, and a
/// rotation moves an attachment `arm` by the rotation times the arm.
pub fn command_band<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    control: &ControlConfig,
) -> [Real; M] {
    if control.kind != ControlKind::Hybrid {
        return [0.0; M];
    }
    let ell = robot.characteristic_length();
    let translations = P::AXES.iter().filter(|&&a| a < 3).count() as Real;
    let rotations = P::AXES.iter().filter(|&&a| a >= 3).count() as Real;
    core::array::from_fn(|i| {
        let arm = robot.cable(i).attachment.norm();
        let c = control.max_pose_correction;
        control.max_length_correction
            + c * crate::math::sqrt(translations)
            + c / ell * crate::math::sqrt(rotations) * arm
    })
}

/// Why a sample fails, cables and motors counted from 1 in messages.
#[derive(Clone, Debug, PartialEq)]
pub enum Problem {
    /// No inverse kinematics at the pose (outside the frame, or a cable too short).
    NoKinematics(CoreError),
    /// A cable's geometric length is outside its range.
    Length {
        /// Cable index (0-based).
        cable: usize,
        /// Its length, m.
        length: Real,
        /// Its range, m.
        range: [Real; 2],
    },
    /// The commands the controller may send leave a cable's range.
    Command {
        /// Cable index (0-based).
        cable: usize,
        /// The command's range, m.
        command: [Real; 2],
        /// The rest length under the planned tension, m.
        rest: Real,
        /// The planned tension, N.
        tension: Real,
        /// The band of allowed corrections (and the lead), m.
        band: Real,
        /// The cable's range, m.
        range: [Real; 2],
    },
    /// A command's winch steps are out of the multi-turn range.
    Steps {
        /// Cable index (0-based).
        cable: usize,
        /// The winch's error.
        error: CoreError,
    },
    /// A motor would turn faster than its limit.
    MotorSpeed {
        /// Motor (cable) index (0-based).
        motor: usize,
        /// Its speed, steps/s.
        speed: Real,
        /// The limit, steps/s.
        limit: Real,
    },
    /// No tensions within the limits balance the planned wrench and the disturbance box.
    NotWrenchFeasible {
        /// The capacity margin, N (negative).
        margin: Real,
        /// The disturbance box, N.
        disturbance: Real,
        /// Cable 1's limits, N.
        limits: [Real; 2],
    },
    /// No positive tensions balance the platform at all (not wrench-closure).
    NotWrenchClosure,
}

impl core::fmt::Display for Problem {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Problem::NoKinematics(e) => write!(f, "no inverse kinematics ({e})"),
            Problem::Length { cable, length, range } => write!(
                f,
                "cable {} length {length:.4} m outside its range [{:.3}, {:.3}] m",
                cable + 1,
                range[0],
                range[1]
            ),
            Problem::Command { cable, command, rest, tension, band, range } => write!(
                f,
                "cable {} command {:.4}-{:.4} m (rest length {rest:.4} m under {tension:.1} N, +-{:.1} mm of allowed \
                 corrections and lead) outside its range [{:.3}, {:.3}] m",
                cable + 1,
                command[0],
                command[1],
                band * 1e3,
                range[0],
                range[1]
            ),
            Problem::Steps { cable, error } => write!(f, "cable {}: commanded steps: {error}", cable + 1),
            Problem::MotorSpeed { motor, speed, limit } => write!(
                f,
                "motor {} would turn at {speed:.0} steps/s, above its limit of {limit:.0} steps/s (slow down with --speed)",
                motor + 1
            ),
            Problem::NotWrenchFeasible { margin, disturbance, limits } => write!(
                f,
                "outside the wrench-feasible workspace: capacity margin {margin:.3} N for +-{disturbance} N of \
                 disturbance within tensions [{}, {}] N",
                limits[0], limits[1]
            ),
            Problem::NotWrenchClosure => write!(
                f,
                "outside the wrench-feasible workspace: not wrench-closure (no positive tensions balance the platform)"
            ),
        }
    }
}

impl Problem {
    /// A short name of the kind, for JSON.
    pub fn kind(&self) -> &'static str {
        match self {
            Problem::NoKinematics(_) => "no_kinematics",
            Problem::Length { .. } => "length",
            Problem::Command { .. } => "command",
            Problem::Steps { .. } => "steps",
            Problem::MotorSpeed { .. } => "motor_speed",
            Problem::NotWrenchFeasible { .. } => "not_wrench_feasible",
            Problem::NotWrenchClosure => "not_wrench_closure",
        }
    }
}

/// A failing sample and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Violation {
    /// Sample index in the plan.
    pub sample: usize,
    /// Its time, s.
    pub t: Real,
    /// Its segment's name.
    pub segment: &'static str,
    /// Its pose.
    pub pose: Vec<Real>,
    /// Why it fails.
    pub problem: Problem,
}

impl core::fmt::Display for Violation {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "sample {} (t = {:.3} s, {}, pose", self.sample, self.t, self.segment)?;
        for (i, x) in self.pose.iter().enumerate() {
            write!(f, "{}{x:.4}", if i == 0 { " " } else { ", " })?;
        }
        write!(f, "): {}", self.problem)
    }
}

impl serde::Serialize for Violation {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("Violation", 6)?;
        st.serialize_field("sample", &self.sample)?;
        st.serialize_field("t", &self.t)?;
        st.serialize_field("segment", self.segment)?;
        st.serialize_field("pose", &self.pose)?;
        st.serialize_field("kind", self.problem.kind())?;
        st.serialize_field("reason", &self.problem.to_string())?;
        st.end()
    }
}

/// Per-sample values (for `check --json` and its plot).
#[derive(Clone, Debug, serde::Serialize)]
pub struct SampleReport {
    /// s.
    pub t: Real,
    /// Segment name.
    pub segment: &'static str,
    /// Pose.
    pub pose: Vec<Real>,
    /// Cable lengths, m.
    pub lengths: Vec<Real>,
    /// Planned tensions, N.
    pub tensions: Vec<Real>,
    /// Capacity margin, N.
    pub margin: Real,
    /// Motor speeds, steps/s (signed).
    pub motor_speeds: Vec<Real>,
}

/// Min and max of a quantity.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Range {
    /// Smallest value.
    pub min: Real,
    /// Largest value.
    pub max: Real,
}

impl Range {
    fn empty() -> Range {
        Range { min: Real::INFINITY, max: Real::NEG_INFINITY }
    }
    fn add(&mut self, x: Real) {
        self.min = self.min.min(x);
        self.max = self.max.max(x);
    }
}

/// The whole report.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Report {
    /// True when every sample passes.
    pub ok: bool,
    /// Number of samples.
    pub samples: usize,
    /// Duration, s.
    pub duration_s: Real,
    /// The first failing sample.
    pub first_violation: Option<Violation>,
    /// Number of failing samples.
    pub violations: usize,
    /// Cable length range per cable, m.
    pub lengths_m: Vec<Range>,
    /// Planned tension range over all cables, N.
    pub tensions_n: Range,
    /// Smallest capacity margin, N.
    pub min_margin_n: Real,
    /// Largest motor speed magnitude, steps/s.
    pub max_motor_speed: Real,
    /// The limit used, steps/s.
    pub motor_speed_limit: Real,
    /// Per-sample values (only kept when asked for).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub per_sample: Vec<SampleReport>,
}

/// The problem of one sample (pose, rate and second rate), if any, and what it computed.
fn check_sample<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    pose: &SVector<Real, N>,
    vel: &SVector<Real, N>,
    acc: &SVector<Real, N>,
    limits: &Limits<M>,
    report: &mut Report,
) -> (Option<Problem>, Option<SampleReport>) {
    let kin = match inverse(robot, pose) {
        Ok(k) => k,
        Err(e) => return (Some(Problem::NoKinematics(e)), None),
    };
    let inertial = limits.platform.wrench::<P, N>(pose, acc);
    let mut wbox = WrenchBox::symmetric::<P>(limits.disturbance, 0.0);
    wbox.lower += inertial;
    wbox.upper += inertial;
    let feas = feasibility(robot, &kin, &wbox);
    report.min_margin_n = report.min_margin_n.min(feas.margin);
    let td = distribute(&kin, &inertial, robot.limits(), Method::Exact(Choice::ClampedClosedForm));
    let speeds = kin.cable_speeds::<P>(vel);
    let mut motor = [0.0 as Real; M];
    let mut bad = None;
    for i in 0..M {
        let c = robot.cable(i);
        let l = kin.lengths[i];
        // What will be sent: the rest length under the planned tension, led ahead by the cable's speed
        // over the lead, moved by at most the controller's corrections either way.
        let rest = crate::stretch::rest_length(l, td.tensions[i], c.ea);
        let band = limits.command_band[i] + speeds[i].abs() * limits.lead;
        let (lo, hi) = (rest - band, rest + band);
        report.lengths_m[i].add(l);
        report.tensions_n.add(td.tensions[i]);
        motor[i] = c.winch.motor_speed(speeds[i]);
        report.max_motor_speed = report.max_motor_speed.max(motor[i].abs());
        if bad.is_some() {
            continue;
        }
        let range = [c.length_min, c.length_max];
        if l < c.length_min || l > c.length_max {
            bad = Some(Problem::Length { cable: i, length: l, range });
        } else if lo < c.length_min || hi > c.length_max {
            bad = Some(Problem::Command { cable: i, command: [lo, hi], rest, tension: td.tensions[i], band, range });
        } else if let Some(error) = [lo, hi].iter().find_map(|&x| robot.winch_steps(i, x).err()) {
            bad = Some(Problem::Steps { cable: i, error });
        } else if motor[i].abs() > limits.max_motor_speed {
            bad = Some(Problem::MotorSpeed { motor: i, speed: motor[i].abs(), limit: limits.max_motor_speed });
        }
    }
    if !feas.feasible && bad.is_none() {
        bad = Some(if feas.closure {
            Problem::NotWrenchFeasible {
                margin: feas.margin,
                disturbance: limits.disturbance,
                limits: [robot.cable(0).f_min, robot.cable(0).f_max],
            }
        } else {
            Problem::NotWrenchClosure
        });
    }
    let sample = SampleReport {
        t: 0.0,
        segment: "",
        pose: pose.iter().copied().collect(),
        lengths: kin.lengths.iter().copied().collect(),
        tensions: td.tensions.iter().copied().collect(),
        margin: feas.margin,
        motor_speeds: motor.to_vec(),
    };
    (bad, Some(sample))
}

/// Checks every sample of `plan`; `keep` keeps the per-sample values of every `keep`-th sample.
pub fn check<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    plan: &SampledPlan<N>,
    limits: &Limits<M>,
    keep: Option<usize>,
) -> Report {
    let mut report = Report {
        ok: true,
        samples: plan.samples.len(),
        duration_s: plan.duration(),
        first_violation: None,
        violations: 0,
        lengths_m: std::vec![Range::empty(); M],
        tensions_n: Range::empty(),
        min_margin_n: Real::INFINITY,
        max_motor_speed: 0.0,
        motor_speed_limit: limits.max_motor_speed,
        per_sample: Vec::new(),
    };
    for (k, s) in plan.samples.iter().enumerate() {
        let t = plan.time_of(k);
        let segment = plan.segment_of(k);
        let (problem, sample) = check_sample(robot, &s.pose, &s.velocity, &s.acceleration, limits, &mut report);
        if let Some(mut sample) = sample {
            if keep.is_some_and(|n| k % n.max(1) == 0 || k + 1 == plan.samples.len()) {
                sample.t = t;
                sample.segment = segment;
                report.per_sample.push(sample);
            }
        }
        if let Some(problem) = problem {
            report.violations += 1;
            report.ok = false;
            if report.first_violation.is_none() {
                report.first_violation =
                    Some(Violation { sample: k, t, segment, pose: s.pose.iter().copied().collect(), problem });
            }
        }
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed;
    use crate::session::PlanSample;

    fn limits(kind: ControlKind) -> Limits<4> {
        let robot = seed::robot();
        let config = CycleConfig::new(kind, 5e-3);
        Limits::of(&robot, &config, 2.0, DEFAULT_MAX_MOTOR_SPEED)
    }

    fn plan_of(samples: &[PlanSample<3>]) -> SampledPlan<3> {
        let mut plan = SampledPlan::new(5e-3);
        plan.push("test", samples.iter().copied());
        plan
    }

    #[test]
    fn the_hybrid_band_bounds_the_translation_by_its_norm() {
        // Per axis the position loop may move x and y by 10 mm each: 14.1 mm along the diagonal, plus
        // the force loop's 5 mm and the rotation's 10 mm / reach times the arm (the attachment's
        // 70.7 mm over the same reach): 29.1 mm for every seed cable.
        let robot = seed::robot();
        let band = command_band(&robot, &crate::control::ControlConfig::new(ControlKind::Hybrid));
        let expect = 0.005 + 0.01 * (2.0 as Real).sqrt() + 0.01;
        for b in band {
            assert!((b - expect).abs() < 1e-12, "{b} vs {expect}");
        }
        // Open-loop controllers send the planned rest length itself.
        assert_eq!(command_band(&robot, &crate::control::ControlConfig::new(ControlKind::Tension)), [0.0; 4]);
    }

    /// The seed robot with cable 2's shortest length `below` m under its length at `pose`.
    fn short_cable_2(pose: &SVector<Real, 3>, below: Real) -> crate::SeedRobot {
        let robot = seed::robot();
        let l = inverse(&robot, pose).unwrap().lengths[1];
        let mut cables = *robot.cables();
        cables[1].length_min = l - below;
        Robot::new(cables).unwrap()
    }

    #[test]
    fn a_pose_near_a_cables_length_limit_fails_on_the_command_band() {
        // Cable 2 is 10 mm above its shortest length: the geometric length passes, the commands the
        // hybrid loop may send (29 mm either way) do not.
        let pose = seed::circle_pose(1.0);
        let robot = short_cable_2(&pose, 0.010);
        let plan = plan_of(&[PlanSample::still(pose)]);
        let r = check(&robot, &plan, &limits(ControlKind::Hybrid), None);
        let v = r.first_violation.expect("refused");
        assert!(matches!(v.problem, Problem::Command { cable: 1, .. }), "{v}");
        assert!(v.to_string().contains("cable 2 command"), "{v}");
        // Position control sends the rest length itself: the same sample passes.
        let r = check(&robot, &plan, &limits(ControlKind::Position), None);
        assert!(r.ok, "{:?}", r.first_violation);
    }

    #[test]
    fn a_moving_cable_is_checked_where_the_lead_puts_its_command() {
        // Cable 2 is 12 mm more above its shortest length than the band needs at rest; moving at 1 m/s
        // towards its anchor, the lead of 15 ms (10 ms lag + 5 ms period) puts its command 15 mm ahead.
        let pose = seed::circle_pose(1.0);
        let band = limits(ControlKind::Hybrid).command_band[1];
        let robot = short_cable_2(&pose, band + 0.012);
        let mut l = limits(ControlKind::Hybrid);
        l.max_motor_speed = 1e9;
        let still = plan_of(&[PlanSample::still(pose)]);
        assert!(check(&robot, &still, &l, None).ok);
        let (p, rot) = <crate::PlanarPose as crate::MotionPattern<3>>::placement(&pose);
        let towards = (robot.cable(1).anchor - p - rot * robot.cable(1).attachment).normalize();
        let v = SVector::<Real, 3>::from([towards.x, towards.y, 0.0]);
        let moving = plan_of(&[PlanSample { pose, velocity: v, acceleration: SVector::zeros() }]);
        let r = check(&robot, &moving, &l, None);
        assert!(matches!(r.first_violation.as_ref().map(|v| &v.problem), Some(Problem::Command { cable: 1, .. })));
    }

    #[test]
    fn a_winch_whose_range_leaves_the_multi_turn_range_is_refused_before_any_plan() {
        // Cable 3's winch with its zero 30 000 steps off would put its longest commands beyond the
        // servo's +-32767 steps. The robot itself refuses it (every length in [length_min, length_max]
        // must map inside the range), so a command that passes the pre-flight's length and command
        // checks is always inside the step range; the check's own step test is a guard behind them.
        let robot = seed::robot();
        let mut w = robot.cable(2).winch;
        w.zero_offset = 30_000;
        let e = robot.with_winch(2, w).unwrap_err();
        assert!(matches!(e, crate::ModelError::StepRange { cable: 2, .. }), "{e}");
        assert!(e.to_string().contains("cable 3"), "{e}");
    }

    #[test]
    fn the_inertial_wrench_weighs_rotation_by_the_inertia() {
        // A rotational acceleration of 1000 rad/s^2: with the plate's 1.67e-4 kg m^2 a 0.17 N m moment
        // (feasible); taken as a mass (0.1 kg) it would be a 100 N m moment.
        let robot = seed::robot();
        let pose = seed::circle_pose(1.0);
        let plan = plan_of(&[PlanSample {
            pose,
            velocity: SVector::zeros(),
            acceleration: SVector::from([0.0, 0.0, 1000.0]),
        }]);
        let r = check(&robot, &plan, &limits(ControlKind::Tension), None);
        assert!(r.ok, "{:?}", r.first_violation);
    }

    #[test]
    fn violations_serialise_with_their_kind_and_reason() {
        let v = Violation {
            sample: 7,
            t: 0.035,
            segment: "circle",
            pose: std::vec![0.1, 0.2, 0.0],
            problem: Problem::MotorSpeed { motor: 2, speed: 4000.0, limit: 3400.0 },
        };
        let text = v.to_string();
        assert!(text.starts_with("sample 7 (t = 0.035 s, circle, pose 0.1000, 0.2000, 0.0000): motor 3"), "{text}");
        let j = serde_json::to_value(&v).unwrap();
        assert_eq!(j["kind"], "motor_speed");
        assert_eq!(j["sample"], 7);
    }
}
