//! Controllers: position control, tension optimisation, and the seed's hybrid force-position loop.
//!
//! One [`Controller::step`] per control cycle; it is a pure function of the robot, the state the
//! caller owns (the controller value) and the cycle's input, and returns the commanded cable lengths and
//! winch steps. Signs and units follow cdpr-math.md section 7:
//! - statics `A f + w = 0`; `W_real = -A F_real` is the external wrench the measured tensions balance;
//! - to raise a tension, shorten the cable: `dL = -g_f (L / EA) (F_set - F_real)`;
//! - the deflection under a wrench error is `K^-1 (W_real - W_set)`, so the pose command is
//!   `X_new = X_set + g_x K^-1 (W_set - W_real)`.
//!
//! The three kinds:
//! - [`ControlKind::Position`]: IK of the set pose to winch steps, minus a constant pretension stretch
//!   fixed at the first cycle (homing), as a position-controlled robot is run in practice;
//! - [`ControlKind::Tension`] (the paper's ref. [12]): closed-form tensions for the planned wrench and
//!   the cable stretch they imply, `L_cmd = L - L F_set / EA`; no feedback;
//! - [`ControlKind::Hybrid`] (the paper's Fig. 4): tension optimisation plus the force loop and the
//!   position loop on measured tensions. The paper applies `dL` to each cycle's IK; we accumulate it
//!   (the correction persists from cycle to cycle), which gives the force loop integral action: applied
//!   once per cycle only, it would leave `(EA / L) e / (1 + g_f)` of tension error for a length error e.

use nalgebra::{SMatrix, SVector};

use crate::error::CoreError;
use crate::kinematics::{Kinematics, inverse_into, lengths};
use crate::pattern::MotionPattern;
use crate::robot::Robot;
use crate::stiffness::{cartesian, compliance_solve};
use crate::tension::{Choice, Limits, TensionStatus, closed_form, dykstra, exact_with_null, null_vector};

/// Which controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControlKind {
    /// Inverse kinematics only.
    Position,
    /// Closed-form tensions and stretch compensation, open loop.
    Tension,
    /// Tension optimisation plus force and position feedback from measured tensions.
    Hybrid,
}

impl ControlKind {
    /// The name used on the command line and in logs.
    pub fn name(self) -> &'static str {
        match self {
            ControlKind::Position => "position",
            ControlKind::Tension => "tension",
            ControlKind::Hybrid => "hybrid",
        }
    }

    /// Parses `position`, `tension` or `hybrid`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "position" => Some(ControlKind::Position),
            "tension" => Some(ControlKind::Tension),
            "hybrid" => Some(ControlKind::Hybrid),
            _ => None,
        }
    }
}

/// Gains and limits. Defaults are tuned on the simulator's seed plant at 1 kHz (see
/// docs/paper-reproduction.md); every value is in SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlConfig {
    /// Which controller.
    pub kind: ControlKind,
    /// Control period, s.
    pub period: f64,
    /// Planned tensions are kept this far inside [f_min, f_max], N (cdpr-math.md section 7).
    pub tension_margin: f64,
    /// Force-loop gain g_f per cycle: the fraction of `(L / EA) dF` applied each cycle.
    pub force_gain: f64,
    /// Position-loop gain g_x: the fraction of the compliance correction `K^-1 dW` applied.
    pub pose_gain: f64,
    /// Project the force error on the null space of A before turning it into lengths, so that the force
    /// loop changes only the internal force and never moves the platform (cdpr-math.md section 7).
    pub project_null_space: bool,
    /// Bound on the accumulated force-loop length correction per cable, m.
    pub max_length_correction: f64,
    /// Bound on the rate of the force-loop correction per cable, m/s.
    pub max_length_rate: f64,
    /// Bound on the position-loop correction of the position, m (rotations: this over the
    /// robot's characteristic length, rad).
    pub max_pose_correction: f64,
    /// Time constant of the first-order filter on measured tensions, s (0 = none).
    pub tension_filter: f64,
    /// A measured tension below this is slack, N.
    pub slack_tension: f64,
}

impl ControlConfig {
    /// Defaults for a controller kind at a control period.
    pub fn new(kind: ControlKind, period: f64) -> Self {
        ControlConfig {
            kind,
            period,
            tension_margin: 0.5,
            force_gain: 0.02,
            pose_gain: 1.0,
            project_null_space: true,
            max_length_correction: 0.005,
            max_length_rate: 0.01,
            max_pose_correction: 0.01,
            tension_filter: 0.01,
            slack_tension: 0.2,
        }
    }

    /// Checks that every value is finite and in range; names the first bad field.
    pub fn validate(&self) -> Result<(), &'static str> {
        let checks: [(&'static str, f64, bool); 9] = [
            ("period", self.period, self.period > 0.0),
            ("tension_margin", self.tension_margin, self.tension_margin >= 0.0),
            ("force_gain", self.force_gain, (0.0..=1.0).contains(&self.force_gain)),
            ("pose_gain", self.pose_gain, (0.0..=1.0).contains(&self.pose_gain)),
            ("max_length_correction", self.max_length_correction, self.max_length_correction >= 0.0),
            ("max_length_rate", self.max_length_rate, self.max_length_rate >= 0.0),
            ("max_pose_correction", self.max_pose_correction, self.max_pose_correction >= 0.0),
            ("tension_filter", self.tension_filter, self.tension_filter >= 0.0),
            ("slack_tension", self.slack_tension, self.slack_tension >= 0.0),
        ];
        for (name, v, ok) in checks {
            if !v.is_finite() || !ok {
                return Err(name);
            }
        }
        Ok(())
    }
}

/// What the controller gets each cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlInput<const N: usize, const M: usize> {
    /// Set pose X_set.
    pub pose_set: SVector<f64, N>,
    /// Planned external wrench W_set on the platform (N, N m), e.g. the inertial wrench `-M a`.
    pub wrench_set: SVector<f64, N>,
    /// Measured cable tensions F_real, N, if the robot senses them.
    pub tensions: Option<SVector<f64, M>>,
}

/// Per-cable flags as bit masks (bit i = cable i).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Flags {
    /// Measured tension below the slack threshold.
    pub slack: u32,
    /// Measured tension above f_max.
    pub over_tension: u32,
    /// The force-loop correction hit its magnitude bound.
    pub saturated: u32,
    /// The tension distribution for the set pose was not feasible (whole robot).
    pub infeasible: bool,
}

impl Flags {
    /// True if any flag is raised.
    pub fn any(&self) -> bool {
        self.slack != 0 || self.over_tension != 0 || self.saturated != 0 || self.infeasible
    }
}

/// The controller's output for one cycle.
#[must_use]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command<const N: usize, const M: usize> {
    /// Commanded cable (rest) lengths L_new, m.
    pub lengths: SVector<f64, M>,
    /// The same as winch goals, servo steps.
    pub steps: [i32; M],
    /// The pose the IK was evaluated at, X_new.
    pub pose_command: SVector<f64, N>,
    /// Planned tensions F_set, N.
    pub tensions_set: SVector<f64, M>,
    /// The (filtered) measured tensions used this cycle, N (zeros without measurement).
    pub tensions_used: SVector<f64, M>,
    /// Status of the tension distribution at the set pose.
    pub tension_status: TensionStatus,
    /// Slack, over-tension, saturation and infeasibility.
    pub flags: Flags,
}

/// A controller: configuration plus the memory it carries from cycle to cycle (owned by the caller).
#[derive(Debug, Clone, PartialEq)]
pub struct Controller<const M: usize> {
    config: ControlConfig,
    correction: SVector<f64, M>,
    filtered: Option<SVector<f64, M>>,
    pretension_stretch: Option<SVector<f64, M>>,
}

impl<const M: usize> Controller<M> {
    /// A controller in its initial state. Errors name the first invalid configuration field.
    pub fn new(config: ControlConfig) -> Result<Self, &'static str> {
        config.validate()?;
        Ok(Controller { config, correction: SVector::zeros(), filtered: None, pretension_stretch: None })
    }

    /// The configuration.
    pub fn config(&self) -> &ControlConfig {
        &self.config
    }

    /// The accumulated force-loop length correction, m.
    pub fn length_correction(&self) -> &SVector<f64, M> {
        &self.correction
    }

    /// Forgets all memory (corrections, filter, homing pretension).
    pub fn reset(&mut self) {
        self.correction = SVector::zeros();
        self.filtered = None;
        self.pretension_stretch = None;
    }

    /// One control cycle.
    pub fn step<P: MotionPattern<N>, const N: usize>(
        &mut self,
        robot: &Robot<P, N, M>,
        input: &ControlInput<N, M>,
    ) -> Result<Command<N, M>, CoreError> {
        if !input.wrench_set.iter().all(|x| x.is_finite()) {
            return Err(CoreError::NotFinite { what: "planned wrench" });
        }
        // IK into local storage: `inverse` would copy the result out once more (the hot path).
        let mut kin_set = Kinematics::zeros();
        inverse_into(robot, &input.pose_set, &mut kin_set)?;
        let limits = robot.limits().narrowed(self.config.tension_margin);
        let td = plan_tensions(&kin_set, &input.wrench_set, &limits);
        let f_set = td.0;
        let null = td.2;
        let mut flags = Flags { infeasible: td.1 != TensionStatus::Feasible, ..Flags::default() };
        let ea = robot.axial_stiffness();

        let measured = match input.tensions {
            Some(f) if f.iter().all(|x| x.is_finite()) => Some(self.filter(f)),
            Some(_) => return Err(CoreError::NotFinite { what: "measured tensions" }),
            None => None,
        };
        if let Some(f) = measured {
            for i in 0..M {
                if f[i] < self.config.slack_tension {
                    flags.slack |= 1 << i;
                }
                if f[i] > robot.cable(i).f_max {
                    flags.over_tension |= 1 << i;
                }
            }
        }

        let (pose_command, lengths) = match self.config.kind {
            ControlKind::Position => {
                // Homing fixes the pretension stretch once, at the first cycle's pose.
                let stretch = *self.pretension_stretch.get_or_insert_with(|| stretch(&kin_set.lengths, &f_set, &ea));
                (input.pose_set, kin_set.lengths - stretch)
            }
            ControlKind::Tension => (input.pose_set, kin_set.lengths - stretch(&kin_set.lengths, &f_set, &ea)),
            ControlKind::Hybrid => {
                let mut pose = input.pose_set;
                if let Some(f_real) = measured {
                    pose += self.pose_correction(robot, &kin_set, &f_set, &f_real, &input.wrench_set)?;
                    flags.saturated = self.force_loop(&kin_set, &f_set, &f_real, &ea, null.as_ref());
                }
                let l = if pose == input.pose_set { kin_set.lengths } else { lengths(robot, &pose)? };
                (pose, l - stretch(&l, &f_set, &ea) + self.correction)
            }
        };
        let mut steps = [0i32; M];
        for (i, s) in steps.iter_mut().enumerate() {
            *s = robot.cable(i).winch.steps(i, lengths[i])?;
        }
        Ok(Command {
            lengths,
            steps,
            pose_command,
            tensions_set: f_set,
            tensions_used: measured.unwrap_or_else(SVector::zeros),
            tension_status: td.1,
            flags,
        })
    }

    fn filter(&mut self, f: SVector<f64, M>) -> SVector<f64, M> {
        let tau = self.config.tension_filter;
        let alpha = if tau > 0.0 { self.config.period / (tau + self.config.period) } else { 1.0 };
        let y = match self.filtered {
            Some(prev) => prev + (f - prev) * alpha,
            None => f,
        };
        self.filtered = Some(y);
        y
    }

    /// Position loop: `dX = g_x K^-1 (W_set - W_real)` with `W_real = -A F_real`, bounded.
    fn pose_correction<P: MotionPattern<N>, const N: usize>(
        &self,
        robot: &Robot<P, N, M>,
        kin: &Kinematics<N, M>,
        f_set: &SVector<f64, M>,
        f_real: &SVector<f64, M>,
        w_set: &SVector<f64, N>,
    ) -> Result<SVector<f64, N>, CoreError> {
        let w_real = -(kin.structure * f_real);
        let k = cartesian(robot, kin, f_set).total();
        // A regularisation of 1e-9 of K's scale keeps the solve defined at near-singular poses.
        let eps = 1e-9 * k.diagonal().iter().fold(0.0f64, |m, d| m.max(d.abs()));
        let twist = compliance_solve(&k, &(w_set - w_real), eps)? * self.config.pose_gain;
        // Bound the correction: translations by max_pose_correction, rotations by it over the reach.
        let ell = robot.characteristic_length();
        let size =
            (0..N).fold(0.0f64, |m, i| m.max(if P::AXES[i] < 3 { twist[i].abs() } else { twist[i].abs() * ell }));
        let scale = if size > self.config.max_pose_correction { self.config.max_pose_correction / size } else { 1.0 };
        let twist = twist * scale;
        // The compliance gives a twist; pose coordinates differ from it only for Euler angles.
        let t = P::rate_map(&kin.pose);
        Ok(if t == SMatrix::<f64, N, N>::identity() { twist } else { crate::math::solve(&t, &twist).unwrap_or(twist) })
    }

    /// Force loop: accumulates `dL = -g_f (L / EA) dF`, rate- and magnitude-bounded; returns the
    /// saturation mask.
    fn force_loop<const N: usize>(
        &mut self,
        kin: &Kinematics<N, M>,
        f_set: &SVector<f64, M>,
        f_real: &SVector<f64, M>,
        ea: &SVector<f64, M>,
        null: Option<&SVector<f64, M>>,
    ) -> u32 {
        let mut df = f_set - f_real;
        if self.config.project_null_space {
            df = match null {
                Some(h) => h * h.dot(&df),
                None => project_null(&kin.structure, &df),
            };
        }
        let max_step = self.config.max_length_rate * self.config.period;
        let mut saturated = 0;
        for i in 0..M {
            let step = (-self.config.force_gain * kin.lengths[i] / ea[i] * df[i]).clamp(-max_step, max_step);
            let c = self.correction[i] + step;
            let bound = self.config.max_length_correction;
            if c.abs() > bound {
                saturated |= 1 << i;
            }
            self.correction[i] = c.clamp(-bound, bound);
        }
        saturated
    }
}

/// Planned tensions for the set pose: the clamped closed form for redundancy one (equal to the paper's
/// closed form wherever that is feasible), Dykstra towards the mean otherwise; with the null vector
/// when redundancy one gave one.
fn plan_tensions<const N: usize, const M: usize>(
    kin: &Kinematics<N, M>,
    w: &SVector<f64, N>,
    limits: &Limits<M>,
) -> (SVector<f64, M>, TensionStatus, Option<SVector<f64, M>>) {
    let (r, h) = match exact_with_null(&kin.structure, w, limits, Choice::ClampedClosedForm) {
        Ok(rh) => rh,
        Err(_) => (dykstra(&kin.structure, w, limits, &limits.mean(), &Default::default()), None),
    };
    if r.status == TensionStatus::RankDeficient {
        let cf = closed_form(&kin.structure, w, limits);
        return (cf.tensions, cf.status, None);
    }
    (r.tensions, r.status, h)
}

/// The stretch `L F / EA` each cable takes under tension F (cdpr-math.md section 6).
fn stretch<const M: usize>(l: &SVector<f64, M>, f: &SVector<f64, M>, ea: &SVector<f64, M>) -> SVector<f64, M> {
    SVector::from_fn(|i, _| l[i] * f[i] / ea[i])
}

/// The part of `df` in the null space of A: what lengths can change without moving the platform.
fn project_null<const N: usize, const M: usize>(a: &SMatrix<f64, N, M>, df: &SVector<f64, M>) -> SVector<f64, M> {
    if let Some(h) = null_vector(a) {
        return h * h.dot(df);
    }
    // General redundancy: df - A^+ A df.
    match crate::math::spd_solve(&(a * a.transpose()), &(a * df)) {
        Some(y) => df - a.transpose() * y,
        None => SVector::zeros(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::inverse;
    use crate::seed;
    use crate::stiffness::cable_stiffness;
    use crate::tension::exact;

    fn input(pose: SVector<f64, 3>, tensions: Option<SVector<f64, 4>>) -> ControlInput<3, 4> {
        ControlInput { pose_set: pose, wrench_set: SVector::zeros(), tensions }
    }

    #[test]
    fn position_control_is_inverse_kinematics_minus_the_homing_stretch() {
        let robot = seed::robot();
        let mut c = Controller::new(ControlConfig::new(ControlKind::Position, 1e-3)).unwrap();
        let p0 = seed::circle_pose(0.0);
        let first = c.step(&robot, &input(p0, None)).unwrap();
        let p1 = seed::circle_pose(0.5);
        let second = c.step(&robot, &input(p1, None)).unwrap();
        let (k0, k1) = (inverse(&robot, &p0).unwrap(), inverse(&robot, &p1).unwrap());
        // The stretch is fixed at homing, so length changes equal IK changes exactly (to rounding).
        assert!(((second.lengths - first.lengths) - (k1.lengths - k0.lengths)).abs().max() < 1e-12);
        // ... and it is the stretch of the planned tensions at the home pose: L F / EA ~ 1 mm here.
        let s = k0.lengths - first.lengths;
        assert!((0..4).all(|i| s[i] > 0.0 && s[i] < 3e-3));
    }

    #[test]
    fn tension_control_commands_the_rest_lengths_of_the_planned_tensions() {
        let robot = seed::robot();
        let mut c = Controller::new(ControlConfig::new(ControlKind::Tension, 1e-3)).unwrap();
        let p = seed::circle_pose(2.0);
        let cmd = c.step(&robot, &input(p, None)).unwrap();
        let k = inverse(&robot, &p).unwrap();
        // A cable of rest length L0 stretched to L carries EA (L - L0) / L0; with L0 = L - L F / EA that
        // is F / (1 - F / EA), i.e. F to a relative 1e-3 for F / EA ~ 1e-3.
        for i in 0..4 {
            let f = robot.cable(i).ea * (k.lengths[i] - cmd.lengths[i]) / cmd.lengths[i];
            assert!((f - cmd.tensions_set[i]).abs() < 2e-3 * cmd.tensions_set[i]);
            assert!(cmd.tensions_set[i] >= 1.5 - 1e-9 && cmd.tensions_set[i] <= 19.5 + 1e-9); // margin 0.5 N
        }
        assert_eq!(cmd.tension_status, TensionStatus::Feasible);
    }

    #[test]
    fn raising_a_tension_shortens_the_cable_and_leaves_the_platform_in_place() {
        let robot = seed::robot();
        let mut config = ControlConfig::new(ControlKind::Hybrid, 1e-3);
        config.tension_filter = 0.0;
        let mut c = Controller::new(config).unwrap();
        let p = seed::circle_pose(1.0);
        let plain = c.clone().step(&robot, &input(p, None)).unwrap();
        // Measured tensions below plan by a null-space pattern: the loop must shorten along h only.
        let k = inverse(&robot, &p).unwrap();
        let h = null_vector(&k.structure).unwrap();
        let measured = plain.tensions_set - h * 2.0;
        let cmd = c.step(&robot, &input(p, Some(measured))).unwrap();
        let dl = cmd.lengths - plain.lengths;
        for i in 0..4 {
            assert!(dl[i] < 0.0, "cable {i} must shorten, dL = {}", dl[i]);
        }
        // A balanced null-space error leaves W_real = W_set: no pose correction (to rounding).
        assert!((cmd.pose_command - p).abs().max() < 1e-12);
        // The length change is g_f L / EA dF, rate-bounded: 0.02 * ~1 m / 1e4 N * ~1 N = ~2 um.
        let ks = cable_stiffness(&robot, &k);
        for i in 0..4 {
            let expect = -0.02 * 2.0 * h[i] / ks[i];
            assert!((dl[i] - expect).abs() < 1e-12, "{} vs {expect}", dl[i]);
        }
    }

    #[test]
    fn a_measured_external_force_moves_the_command_against_the_deflection() {
        let robot = seed::robot();
        let mut config = ControlConfig::new(ControlKind::Hybrid, 1e-3);
        config.tension_filter = 0.0;
        let mut c = Controller::new(config).unwrap();
        let p = seed::circle_pose(0.0);
        let k = inverse(&robot, &p).unwrap();
        // Tensions balancing an external push of +1 N in x: A F = -w.
        let w_ext = SVector::from([1.0, 0.0, 0.0]);
        let f = exact(&k.structure, &w_ext, robot.limits(), Choice::ClampedClosedForm).unwrap().tensions;
        let cmd = c.step(&robot, &input(p, Some(f))).unwrap();
        // The push deflects the platform by +K^-1 w; the command pre-compensates by -K^-1 w.
        let f_set = cmd.tensions_set;
        let kk = cartesian(&robot, &k, &f_set).total();
        let expect = -compliance_solve(&kk, &w_ext, 0.0).unwrap();
        assert!((cmd.pose_command - p - expect).abs().max() < 1e-9);
        assert!(cmd.pose_command[0] < p[0]);
    }

    #[test]
    fn flags_and_bad_input() {
        let robot = seed::robot();
        let mut c = Controller::new(ControlConfig::new(ControlKind::Hybrid, 1e-3)).unwrap();
        let p = seed::circle_pose(0.0);
        let cmd = c.step(&robot, &input(p, Some(SVector::from([0.0, 5.0, 25.0, 5.0])))).unwrap();
        assert_eq!(cmd.flags.slack, 0b0001);
        assert_eq!(cmd.flags.over_tension, 0b0100);
        assert!(c.step(&robot, &input(p, Some(SVector::repeat(f64::NAN)))).is_err());
        assert!(c.step(&robot, &input(SVector::from([5.0, 0.0, 0.0]), None)).is_err());
        let mut bad = ControlConfig::new(ControlKind::Hybrid, 1e-3);
        bad.force_gain = 2.0;
        assert_eq!(Controller::<4>::new(bad).unwrap_err(), "force_gain");
    }
}
