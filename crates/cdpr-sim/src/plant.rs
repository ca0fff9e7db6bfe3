//! The plant: platform, cables, winches and servos with their own position loops, integrated at a
//! fixed step. Nothing here is shared with the controller's model except the robot file it is built
//! from, and that only as the starting point of the errors the plant draws.
//!
//! The platform is a rigid body of any motion pattern: a point mass (planar or spatial point), a
//! body turning in the plane (planar pose) or in space (spatial pose, 6 DOF, its rotation integrated
//! as a quaternion so that no Euler-angle singularity reaches the physics). It moves under the cables,
//! gravity at its centre of mass, a random disturbance and friction: on a horizontal table (no
//! gravity in the file) Coulomb friction of the table; otherwise only viscous drag.

use cdpr_core::cycle::Reading;
use cdpr_core::error::CoreError;
use cdpr_core::kinematics::{Kinematics, inverse, inverse_placed_into, inverse_unchecked, inverse_unchecked_into};
use cdpr_core::nalgebra::{Matrix3, SVector, UnitQuaternion, Vector3};
use cdpr_core::pattern::{MotionPattern, PlanarPose};
use cdpr_core::platform::Platform;
use cdpr_core::robot::Robot;
use cdpr_core::sensing::LoadCalibration;
use cdpr_core::stretch::rest_length;
use cdpr_core::tension::{Choice, Method, distribute};

use crate::rng::Rng;

/// Standard gravity, m/s^2, for table friction.
const GRAVITY: f64 = 9.81;

/// One SM30-like servo: a DC motor behind a gearbox, driven by PWM from a proportional position loop.
///
/// The loop sets the duty `d = clamp(kp (goal - position) - kd speed, +-1000)` in 0.1 % (the load
/// register reports it), the motor gives `tau_m = g stall (d / 1000 - omega / omega_0)` at the output,
/// the gearbox loses `friction + load_friction |tau_m|` against the motion and holds up to
/// `stiction + load_friction |tau_m|` when still, and the cable pulls the drum towards paying out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoModel {
    /// Output torque at full duty and stall, N m (the SM30's 2.94 N m at 12 V).
    pub stall_torque: f64,
    /// No-load output speed at full duty, rad/s (45 rpm at 12 V).
    pub no_load_speed: f64,
    /// Rotor and gear inertia at the output shaft plus the drum, kg m^2 (a coreless rotor of ~5e-8 kg m^2
    /// behind ~220:1).
    pub inertia: f64,
    /// Proportional gain of the position loop, duty counts (0.1 %) per step of error (Feetech's default
    /// P = 32); with the back-EMF it gives a following lag of ~10 ms.
    pub kp: f64,
    /// Derivative gain, counts per step/s.
    pub kd: f64,
    /// Kinetic gear and drum friction referred to the cable, N.
    pub friction: f64,
    /// Static friction (stiction band) referred to the cable, N: a still drum holds up to this much
    /// unbalance, so the duty that holds a tension depends on the way the drum got there.
    pub stiction: f64,
    /// Friction proportional to the transmitted motor torque (1 - gear efficiency).
    pub load_friction: f64,
    /// Standard deviation of the load reading's noise, counts (0.1 % duty).
    pub load_noise: f64,
    /// Full duty lasting this long raises the overload alarm, s.
    pub overload_time: f64,
}

impl Default for ServoModel {
    fn default() -> Self {
        ServoModel {
            stall_torque: 2.94,
            no_load_speed: 4.7,
            inertia: 2.4e-3,
            kp: 32.0,
            kd: 0.0,
            friction: 0.2,
            stiction: 0.3,
            load_friction: 0.05,
            load_noise: 1.0,
            overload_time: 0.5,
        }
    }
}

/// Errors of the model that the controller does not know about.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelErrors {
    /// Distance of each true anchor from the model's, m, in a random direction (in the plane for
    /// planar robots).
    pub anchor_error: f64,
    /// Relative error of every true drum radius (0.002 = 0.2 % larger).
    pub drum_error: f64,
    /// Relative spread of each drum radius on top (uniform in +-this).
    pub drum_spread: f64,
    /// Relative spread of each servo's torque per duty (uniform in +-this): the load-gain error.
    pub load_gain_error: f64,
    /// Spread of each servo's duty offset, counts (uniform in +-this).
    pub duty_offset_error: f64,
    /// Relative spread of each servo's no-load speed (uniform in +-this).
    pub speed_error: f64,
}

impl ModelErrors {
    /// No errors at all.
    pub const NONE: ModelErrors = ModelErrors {
        anchor_error: 0.0,
        drum_error: 0.0,
        drum_spread: 0.0,
        load_gain_error: 0.0,
        duty_offset_error: 0.0,
        speed_error: 0.0,
    };
}

/// Everything physical about the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantConfig {
    /// Platform mass, kg.
    pub mass: f64,
    /// Platform inertia about its centre of mass in the platform frame, kg m^2 (a planar platform
    /// turns about z: its zz element).
    pub inertia: Matrix3<f64>,
    /// Centre of mass in the platform frame, m.
    pub center_of_mass: Vector3<f64>,
    /// Gravity in the world frame, m/s^2. Zero: the platform slides on a horizontal table, whose
    /// Coulomb friction then acts.
    pub gravity: Vector3<f64>,
    /// Table friction coefficient (Coulomb), on a table only.
    pub friction: f64,
    /// Viscous friction on translation, N s/m.
    pub viscous: f64,
    /// Cable damping while taut, N s/m.
    pub cable_damping: f64,
    /// Axial stiffness EA of the true cables, N, if it differs from the model's.
    pub ea: Option<f64>,
    /// Servos.
    pub servo: ServoModel,
    /// Unknown errors.
    pub errors: ModelErrors,
    /// Largest disturbance force, N.
    pub disturbance: f64,
    /// How often a new disturbance is drawn, s (a property of the plant, not of the control rate).
    pub disturbance_period: f64,
    /// Integration step, s.
    pub step: f64,
    /// Seed of every random draw.
    pub seed: u64,
}

impl PlantConfig {
    /// The seed robot's plant with realistic unknown errors: anchors 2 mm off, drums 0.2 % large plus
    /// +-0.1 % each,
    /// torque per duty +-3 %, duty offsets +-1 count, no-load speeds +-5 %. Platform: 0.115 kg (the
    /// plate, a pen and its holder; the robot file says 0.1 kg), inertia 25 % above the model's plate.
    pub fn seed() -> Self {
        PlantConfig {
            mass: 0.115,
            inertia: Matrix3::from_diagonal_element(1.25 * cdpr_core::seed::PLATFORM_INERTIA),
            center_of_mass: Vector3::zeros(),
            gravity: Vector3::zeros(),
            friction: 0.15,
            viscous: 0.5,
            cable_damping: 5.0,
            ea: None,
            servo: ServoModel::default(),
            errors: ModelErrors {
                anchor_error: 0.002,
                drum_error: 0.002,
                drum_spread: 0.001,
                load_gain_error: 0.03,
                duty_offset_error: 1.0,
                speed_error: 0.05,
            },
            disturbance: 2.0,
            disturbance_period: 1e-3,
            step: 1e-4,
            seed: 0,
        }
    }

    /// The same plant with a perfect geometry and sensing model: anchors, drums, torque per duty and
    /// speeds as the controller believes. What remains is physics: compliance, friction and stiction,
    /// the servo loops' lag, quantisation, noise, the platform's true mass, the disturbance.
    pub fn ideal() -> Self {
        PlantConfig { errors: ModelErrors::NONE, ..Self::seed() }
    }

    /// The seed's plant (its servos, errors, friction and disturbance) around the platform a robot
    /// file gives: 15 % heavier than the file says and with 25 % more inertia (a pen, a tool, cable
    /// ends the file leaves out), under the file's gravity at the file's centre of mass.
    pub fn for_platform(platform: &Platform) -> Self {
        PlantConfig {
            mass: 1.15 * platform.mass,
            inertia: platform.inertia * 1.25,
            center_of_mass: platform.center_of_mass,
            gravity: platform.gravity,
            ..Self::seed()
        }
    }

    /// This configuration's build errors, their seed and the disturbance on [`Self::for_platform`]'s
    /// platform: a robot file's plant with the errors of `SimArgs` or Python's `ideal`.
    pub fn on_platform(self, platform: &Platform) -> Self {
        PlantConfig {
            errors: self.errors,
            seed: self.seed,
            disturbance: self.disturbance,
            ..Self::for_platform(platform)
        }
    }

    /// True when the platform slides on a horizontal table (no gravity in its plane or space).
    pub fn on_table(&self) -> bool {
        !self.platform().has_gravity()
    }

    /// The true platform, as the planner's type (for the plant's own start and statics).
    fn platform(&self) -> Platform {
        Platform { mass: self.mass, inertia: self.inertia, center_of_mass: self.center_of_mass, gravity: self.gravity }
    }

    fn validate(&self) -> Result<(), CoreError> {
        let s = &self.servo;
        let e = &self.errors;
        if !self.inertia.iter().chain(self.center_of_mass.iter()).chain(self.gravity.iter()).all(|x| x.is_finite()) {
            return Err(CoreError::NotFinite { what: "plant configuration (inertia, centre of mass, gravity)" });
        }
        let values = [
            self.mass,
            self.inertia[(0, 0)],
            self.inertia[(1, 1)],
            self.inertia[(2, 2)],
            self.friction,
            self.viscous,
            self.cable_damping,
            self.disturbance,
            self.disturbance_period,
            self.step,
            s.stall_torque,
            s.no_load_speed,
            s.inertia,
            s.kp,
            s.kd,
            s.friction,
            s.stiction,
            s.load_friction,
            s.load_noise,
            s.overload_time,
            e.anchor_error,
            e.drum_error.abs(),
            e.drum_spread,
            e.load_gain_error,
            e.duty_offset_error,
            e.speed_error,
            self.ea.unwrap_or(1.0),
        ];
        if !values.iter().all(|v| v.is_finite() && *v >= 0.0) {
            return Err(CoreError::NotFinite { what: "plant configuration (every value finite and >= 0)" });
        }
        if !(self.mass > 0.0
            && self.step > 0.0
            && s.inertia > 0.0
            && s.stall_torque > 0.0
            && s.no_load_speed > 0.0
            && e.load_gain_error < 1.0
            && e.speed_error < 1.0)
        {
            return Err(CoreError::Singular {
                what: "plant configuration (masses, inertias, step, stall torque, speed > 0; spreads < 1)",
            });
        }
        Ok(())
    }
}

/// One servo's hidden state and its own parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Servo {
    goal: i32,
    /// Goal speed, steps/s (0: jump to the goal), and the reference the loop follows towards it.
    goal_speed: f64,
    reference: f64,
    torque_on: bool,
    /// Output shaft, steps (fractional) and steps/s.
    theta: f64,
    omega: f64,
    duty: f64,
    saturated_for: f64,
    /// The reading's speed over the last advance, steps/s, and the position it started from.
    speed: f64,
    theta_before: f64,
    noise: f64,
    /// This servo's torque per duty relative to nominal, duty offset (counts), no-load speed (rad/s).
    gain: f64,
    offset: f64,
    no_load: f64,
    /// Steps per radian of the output shaft, cable per step (signed by the direction), drum radius.
    steps_per_rad: f64,
    per_step: f64,
    radius: f64,
}

/// The simulated robot: `M` cables on a platform of motion pattern `P` (`N` pose coordinates); the
/// defaults are the seed's planar pose.
#[derive(Debug, Clone)]
pub struct Plant<const M: usize, P: MotionPattern<N> = PlanarPose, const N: usize = 3> {
    config: PlantConfig,
    truth: Robot<P, N, M>,
    direction: [f64; M],
    rest_home: [f64; M],
    home_steps: [f64; M],
    servos: [Servo; M],
    /// Pose coordinates (for a spatial pose the ZYZ angles are read from `attitude`).
    pose: SVector<f64, N>,
    /// Pose-coordinate rates; for a spatial pose the twist (v, omega) in world axes.
    velocity: SVector<f64, N>,
    /// A spatial pose's rotation, integrated directly.
    attitude: UnitQuaternion<f64>,
    tensions: SVector<f64, M>,
    disturbance: Vector3<f64>,
    applied: Vector3<f64>,
    next_disturbance: f64,
    time: f64,
    rng: Rng,
    /// A spatial pose's body-frame inverse inertia (the world one is `R I^-1 R^T`).
    inertia_inv: Matrix3<f64>,
    /// The cable geometry of the step, filled in place (for 8 cables in space it is a kilobyte).
    kin: Kinematics<N, M>,
}

/// The true cable geometry at `pose` into `out`: a spatial pose's from its integrated rotation `rot`
/// (the Euler angles in `pose` are only recorded), the other patterns' from their coordinates.
fn true_geometry<P: MotionPattern<N>, const N: usize, const M: usize>(
    truth: &Robot<P, N, M>,
    pose: &SVector<f64, N>,
    rot: &Matrix3<f64>,
    out: &mut Kinematics<N, M>,
) -> Result<(), CoreError> {
    if euler::<P, N>() {
        inverse_placed_into(truth, pose, &Vector3::new(pose[0], pose[1], pose[2]), rot, out)
    } else {
        inverse_unchecked_into(truth, pose, out)
    }
}

/// True for the spatial pose, whose pose coordinates are Euler angles the plant does not integrate.
fn euler<P: MotionPattern<N>, const N: usize>() -> bool {
    !P::IDENTITY_RATE_MAP
}

/// ZYZ Euler angles (alpha, beta, gamma) of a rotation, beta in [0, pi]; at beta = 0 (alpha and
/// gamma merge) gamma is 0.
pub fn zyz_angles(r: &Matrix3<f64>) -> (f64, f64, f64) {
    let sb = (r[(0, 2)] * r[(0, 2)] + r[(1, 2)] * r[(1, 2)]).sqrt();
    let beta = sb.atan2(r[(2, 2)]);
    if sb > 1e-12 {
        (r[(1, 2)].atan2(r[(0, 2)]), beta, r[(2, 1)].atan2(-r[(2, 0)]))
    } else {
        (r[(1, 0)].atan2(r[(0, 0)]), beta, 0.0)
    }
}

impl<const M: usize, P: MotionPattern<N>, const N: usize> Plant<M, P, N> {
    /// A plant holding the platform at `start` under the model's clamped closed-form tensions of the
    /// true weight. Its encoders were homed once, at the frame's centre, as the CLI's `home` does
    /// it: there each servo read the model's steps for the rest length of the planned pretension.
    /// Elsewhere the encoders read what the true drums and the true geometry give, so the model's
    /// forward kinematics of them is as far off as the unknown errors make it (never re-homed at the
    /// start, which would hide the error there).
    pub fn new(model: &Robot<P, N, M>, config: PlantConfig, start: SVector<f64, N>) -> Result<Self, CoreError> {
        Self::homed_at(model, config, model.centre_pose(), start)
    }

    /// [`Plant::new`] with the encoders homed at `home` instead of the frame's centre.
    pub fn homed_at(
        model: &Robot<P, N, M>,
        config: PlantConfig,
        home: SVector<f64, N>,
        start: SVector<f64, N>,
    ) -> Result<Self, CoreError> {
        config.validate()?;
        let weight = config.platform();
        let planned = |pose: &SVector<f64, N>| -> Result<SVector<f64, M>, CoreError> {
            let kin = inverse(model, pose)?;
            // The clamped closed form where the redundancy is one (the seed), else the general method
            // aiming at the same target (a wall plotter's unique tensions, an 8-cable robot's).
            let method = Method::Exact(Choice::ClampedClosedForm);
            Ok(distribute(&kin, &weight.weight::<P, N>(pose), model.limits(), method).tensions)
        };
        let kin_home = inverse(model, &home)?;
        let f_home = planned(&home)?;
        let mut steps = [0i32; M];
        for i in 0..M {
            steps[i] = model.cable(i).winch.steps(i, rest_length(kin_home.lengths[i], f_home[i], model.cable(i).ea))?;
        }
        let f_start = planned(&start)?;
        Self::homed(model, config, home, &steps, &f_home, start, &f_start)
    }

    /// A plant homed at `home` (its servos read `steps` there while each cable carried `home_tensions`),
    /// now at `start` with each cable carrying `tensions` (N).
    #[allow(clippy::too_many_arguments)]
    fn homed(
        model: &Robot<P, N, M>,
        config: PlantConfig,
        home: SVector<f64, N>,
        steps: &[i32; M],
        home_tensions: &SVector<f64, M>,
        start: SVector<f64, N>,
        tensions: &SVector<f64, M>,
    ) -> Result<Self, CoreError> {
        config.validate()?;
        let turns = P::AXES.iter().any(|&a| a >= 3);
        let inertia_ok =
            if P::PLANAR { config.inertia[(2, 2)] > 0.0 } else { config.inertia.symmetric_part().cholesky().is_some() };
        if turns && !inertia_ok {
            return Err(CoreError::Singular {
                what: "plant inertia (a turning platform needs a positive inertia: about z in the plane, positive definite in space)",
            });
        }
        let mut rng = Rng::new(config.seed);
        let mut cables = *model.cables();
        for c in cables.iter_mut() {
            let angle = rng.range(0.0, 2.0 * core::f64::consts::PI);
            let direction = if P::PLANAR {
                Vector3::new(angle.cos(), angle.sin(), 0.0)
            } else {
                let z = rng.range(-1.0, 1.0);
                let r = (1.0 - z * z).sqrt();
                Vector3::new(r * angle.cos(), r * angle.sin(), z)
            };
            c.anchor += direction * config.errors.anchor_error;
            if let Some(ea) = config.ea {
                c.ea = ea;
            }
        }
        let truth = Robot::with_layout(cables, model.layout())
            .map_err(|_| CoreError::Singular { what: "true robot geometry" })?;
        let kin_home = inverse_unchecked(&truth, &home)?;
        let kin = inverse_unchecked(&truth, &start)?;
        let e = config.errors;
        let servos: [Servo; M] = core::array::from_fn(|i| {
            let w = &model.cable(i).winch;
            let drum = 1.0 + e.drum_error + rng.range(-1.0, 1.0) * e.drum_spread;
            let gain = 1.0 + rng.range(-1.0, 1.0) * e.load_gain_error;
            let offset = rng.range(-1.0, 1.0) * e.duty_offset_error;
            let no_load = config.servo.no_load_speed * (1.0 + rng.range(-1.0, 1.0) * e.speed_error);
            let steps_per_rad = w.steps_per_rev as f64 * w.gear_ratio / (2.0 * core::f64::consts::PI);
            Servo {
                goal: steps[i],
                goal_speed: 0.0,
                reference: steps[i] as f64,
                torque_on: true,
                theta: steps[i] as f64,
                omega: 0.0,
                duty: 0.0,
                saturated_for: 0.0,
                speed: 0.0,
                theta_before: steps[i] as f64,
                noise: 0.0,
                gain,
                offset,
                no_load,
                steps_per_rad,
                per_step: w.direction as f64 * w.length_per_step() * drum,
                radius: w.length_per_rev() * drum / (2.0 * core::f64::consts::PI * w.gear_ratio),
            }
        });
        let mut plant = Plant {
            config,
            direction: core::array::from_fn(|i| model.cable(i).winch.direction as f64),
            rest_home: core::array::from_fn(|i| rest_length(kin_home.lengths[i], home_tensions[i], truth.cable(i).ea)),
            home_steps: core::array::from_fn(|i| steps[i] as f64),
            truth,
            servos,
            pose: start,
            velocity: SVector::zeros(),
            attitude: UnitQuaternion::from_matrix(&P::placement(&start).1),
            tensions: *tensions,
            disturbance: Vector3::zeros(),
            applied: Vector3::zeros(),
            next_disturbance: 0.0,
            time: 0.0,
            rng,
            inertia_inv: config.inertia.try_inverse().unwrap_or_else(Matrix3::zeros),
            kin: Kinematics::zeros(),
        };
        // At the start the drums stand where the true rest lengths under the start tensions put them
        // (the encoders counting from the homing), and the servo loops hold those tensions: each goal
        // sits as far ahead of the position as the duty that holds its tension needs.
        for i in 0..M {
            let rest = rest_length(kin.lengths[i], tensions[i], plant.truth.cable(i).ea);
            let s = &mut plant.servos[i];
            s.theta = plant.home_steps[i] + (rest - plant.rest_home[i]) / s.per_step;
            s.theta_before = s.theta;
        }
        for i in 0..M {
            let d = plant.holding_duty(i, tensions[i]);
            let s = &mut plant.servos[i];
            s.duty = d;
            s.goal = (s.theta + d / config.servo.kp.max(1e-9)).round() as i32;
            s.reference = s.goal as f64;
        }
        Ok(plant)
    }

    /// The plant's configuration.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The platform's true pose in the pattern's coordinates (the seed's x, y, phi). Truth: for
    /// records and tests, never for a controller.
    pub fn true_pose(&self) -> SVector<f64, N> {
        self.pose
    }

    /// The platform's true pose-coordinate rates; for a spatial pose the twist (v, omega), world axes.
    pub fn true_velocity(&self) -> SVector<f64, N> {
        self.velocity
    }

    /// The platform's true rotation (identity for point patterns).
    pub fn true_rotation(&self) -> Matrix3<f64> {
        if euler::<P, N>() { *self.attitude.to_rotation_matrix().matrix() } else { P::placement(&self.pose).1 }
    }

    /// The platform's true mechanical energy, J: kinetic (about the centre of mass), gravitational,
    /// and elastic in the taut cables, `EA (L - L0)^2 / (2 L0)` each (the drums' own is left out).
    pub fn energy(&self) -> Result<f64, CoreError> {
        let kin = self.kinematics()?;
        let c = &self.config;
        let (v, omega) = self.twist();
        let rot = self.true_rotation();
        let r = rot * c.center_of_mass;
        let v_c = v + omega.cross(&r);
        let inertia = rot * c.inertia * rot.transpose();
        let (position, _) = P::placement(&self.pose);
        let mut e = 0.5 * c.mass * v_c.norm_squared() + 0.5 * omega.dot(&(inertia * omega))
            - c.mass * c.gravity.dot(&(position + r));
        for i in 0..M {
            let rest = self.rest_length(i);
            let stretch = kin.lengths[i] - rest;
            if stretch > 0.0 {
                e += self.truth.cable(i).ea * stretch * stretch / (2.0 * rest);
            }
        }
        Ok(e)
    }

    /// The cables' true tensions, N.
    pub fn tensions(&self) -> SVector<f64, M> {
        self.tensions
    }

    /// The true robot (with the anchor errors).
    pub fn truth(&self) -> &Robot<P, N, M> {
        &self.truth
    }

    /// Servo i's true torque per duty relative to the nominal SM30 (what a load calibration should find).
    pub fn load_gain(&self, i: usize) -> f64 {
        self.servos[i].gain
    }

    /// The linear calibration that matches servo i's true motor at rest (what a perfect load
    /// calibration would find; the stiction band and the torque-proportional friction are beyond it).
    pub fn true_calibration(&self, i: usize) -> LoadCalibration {
        let s = &self.servos[i];
        let n = -self.direction[i] * s.gain * self.config.servo.stall_torque / (1000.0 * s.radius);
        LoadCalibration {
            newton_per_count: n,
            offset: -n * s.offset,
            friction: self.config.servo.friction,
            back_emf: 1000.0 / (s.no_load * s.steps_per_rad),
            still_speed: 5.0,
            winding: -self.direction[i],
        }
    }

    /// Servo i's true duty offset, counts.
    pub fn duty_offset(&self, i: usize) -> f64 {
        self.servos[i].offset
    }

    /// Servo i's true effective drum radius, m.
    pub fn drum_radius(&self, i: usize) -> f64 {
        self.servos[i].radius
    }

    /// The disturbance force in force now, N.
    pub fn disturbance(&self) -> Vector3<f64> {
        self.disturbance
    }

    /// Applies a known constant external force (N, in-plane) to the platform, e.g. a calibration
    /// weight hung over a pulley; it adds to the random disturbance.
    pub fn apply_force(&mut self, force: Vector3<f64>) {
        self.applied = force;
    }

    /// Hangs a load given in the pattern's wrench coordinates (what a calibration asks a person to
    /// place): its force components; a load's moment is not simulated.
    pub fn hang(&mut self, w: &SVector<f64, N>) {
        let mut f = Vector3::zeros();
        for (i, &a) in P::AXES.iter().enumerate() {
            if a < 3 {
                f[a] = w[i];
            }
        }
        self.apply_force(f);
    }

    /// Sets servo i's goal (steps), goal speed (steps/s, 0 = jump) and torque.
    pub fn command(&mut self, i: usize, goal: i32, speed: i32, torque_on: bool) {
        let s = &mut self.servos[i];
        s.goal = goal;
        s.goal_speed = speed.unsigned_abs() as f64;
        s.torque_on = torque_on;
    }

    /// Sets every servo's goal; each jumps there (goal speed 0).
    pub fn set_goals(&mut self, goals: &[i32; M]) {
        self.set_goals_at(goals, &[0; M]);
    }

    /// Sets every servo's goal and goal speed (steps/s, 0 = jump).
    pub fn set_goals_at(&mut self, goals: &[i32; M], speeds: &[i32; M]) {
        for i in 0..M {
            let s = &mut self.servos[i];
            s.goal = goals[i];
            s.goal_speed = speeds[i].unsigned_abs() as f64;
        }
    }

    /// What servo i reports now, as its registers would (the noise of this instant included).
    pub fn reading(&self, i: usize) -> ServoReading {
        let s = &self.servos[i];
        let load = if s.torque_on { (s.duty + s.noise).round().clamp(-1000.0, 1000.0) as i32 } else { 0 };
        // Phase current from the motor torque: stall current 1.8 A at the stall torque, 6.5 mA units.
        let torque = self.motor_torque(s, s.duty);
        let current = (torque / self.config.servo.stall_torque * 1.8 / 0.0065).round() as i32;
        ServoReading {
            reading: Reading {
                position: s.theta.round() as i32,
                speed: s.speed.round() as i32,
                load,
                status: if s.saturated_for >= self.config.servo.overload_time { 0x20 } else { 0 },
                goal: s.goal,
            },
            current,
        }
    }

    /// Readings of all servos, as the cycle takes them.
    pub fn readings(&self) -> [Reading; M] {
        core::array::from_fn(|i| self.reading(i).reading)
    }

    /// Advances the plant to time `t` (s); earlier times leave it as it is.
    pub fn advance_to(&mut self, t: f64) -> Result<(), CoreError> {
        if !t.is_finite() {
            return Err(CoreError::NotFinite { what: "simulated time" });
        }
        if t > self.time { self.advance(t - self.time) } else { Ok(()) }
    }

    /// Advances the plant by `dt` seconds in fixed steps; then the servos take one new reading (its
    /// speed over the interval, a new noise draw).
    pub fn advance(&mut self, dt: f64) -> Result<(), CoreError> {
        if !(dt >= 0.0) || !dt.is_finite() {
            return Err(CoreError::NotFinite { what: "time step" });
        }
        if dt == 0.0 {
            return Ok(());
        }
        let end = self.time + dt;
        while self.time < end - 1e-12 {
            let h = self.config.step.min(end - self.time);
            self.integrate(h)?;
            self.time += h;
        }
        self.time = end;
        if euler::<P, N>() {
            let (a, b, g) = zyz_angles(self.attitude.to_rotation_matrix().matrix());
            (self.pose[3], self.pose[4], self.pose[5]) = (a, b, g);
        }
        for s in self.servos.iter_mut() {
            s.speed = (s.theta - s.theta_before) / dt;
            s.theta_before = s.theta;
            s.noise = self.rng.normal() * self.config.servo.load_noise;
        }
        Ok(())
    }

    /// The duty that holds tension `f` on servo i at rest (no friction), counts.
    fn holding_duty(&self, i: usize, f: f64) -> f64 {
        let s = &self.servos[i];
        // tau_m = -direction F r balances the cable; tau_m = g stall (d - offset) / 1000 at rest.
        -self.direction[i] * f * s.radius / (s.gain * self.config.servo.stall_torque) * 1000.0 + s.offset
    }

    /// Motor torque at the output for duty `d` at the servo's present speed, N m.
    fn motor_torque(&self, s: &Servo, d: f64) -> f64 {
        if !s.torque_on {
            return 0.0;
        }
        let omega = s.omega / s.steps_per_rad;
        s.gain * self.config.servo.stall_torque * ((d - s.offset) / 1000.0 - omega / s.no_load)
    }

    /// Cable i's rest length, m: what the drum has paid out since the homing.
    fn rest_length(&self, i: usize) -> f64 {
        let s = &self.servos[i];
        self.rest_home[i] + s.per_step * (s.theta - self.home_steps[i])
    }

    /// The twist (v, omega) of the platform's origin in world axes.
    fn twist(&self) -> (Vector3<f64>, Vector3<f64>) {
        let (mut v, mut omega) = (Vector3::zeros(), Vector3::zeros());
        for (i, &a) in P::AXES.iter().enumerate() {
            if a < 3 { v[a] = self.velocity[i] } else { omega[a - 3] = self.velocity[i] }
        }
        (v, omega)
    }

    /// The true cable geometry now.
    fn kinematics(&self) -> Result<Kinematics<N, M>, CoreError> {
        let mut k = Kinematics::zeros();
        true_geometry(&self.truth, &self.pose, &self.true_rotation(), &mut k)?;
        Ok(k)
    }

    fn integrate(&mut self, h: f64) -> Result<(), CoreError> {
        if self.time >= self.next_disturbance - 1e-12 {
            let magnitude = self.rng.range(0.0, self.config.disturbance);
            let angle = self.rng.range(0.0, 2.0 * core::f64::consts::PI);
            let direction = if P::PLANAR {
                Vector3::new(angle.cos(), angle.sin(), 0.0)
            } else {
                let z = self.rng.range(-1.0, 1.0);
                let r = (1.0 - z * z).sqrt();
                Vector3::new(r * angle.cos(), r * angle.sin(), z)
            };
            self.disturbance = direction * magnitude;
            self.next_disturbance += self.config.disturbance_period.max(h);
        }
        // The rotation once a step (a spatial pose's from its quaternion; the planar ones' unused).
        let rot = if euler::<P, N>() { *self.attitude.to_rotation_matrix().matrix() } else { Matrix3::identity() };
        true_geometry(&self.truth, &self.pose, &rot, &mut self.kin)?;
        let kin = &self.kin;
        let speeds = if euler::<P, N>() {
            // The velocity is the twist itself, which the structure matrix's columns pair with.
            -(kin.structure.transpose() * self.velocity)
        } else {
            kin.cable_speeds::<P>(&self.velocity)
        };
        let sm = self.config.servo;
        for i in 0..M {
            // Cable: a unilateral spring on the rest length the drum has paid out, damped while taut.
            let s = self.servos[i];
            let rest = self.rest_home[i] + s.per_step * (s.theta - self.home_steps[i]);
            let ea = self.truth.cable(i).ea;
            let stretch = kin.lengths[i] - rest;
            let f = if stretch > 0.0 {
                (ea * stretch / rest + self.config.cable_damping * speeds[i]).max(0.0)
            } else {
                0.0
            };
            self.tensions[i] = f;

            // Servo: the reference moves to the goal at the goal speed (or jumps), the position loop
            // drives the motor, the gearbox adds friction and stiction, the cable pulls.
            let mut s = s;
            let gap = s.goal as f64 - s.reference;
            s.reference = if s.goal_speed > 0.0 {
                s.reference + gap.clamp(-s.goal_speed * h, s.goal_speed * h)
            } else {
                s.goal as f64
            };
            self.servos[i].reference = s.reference;
            let d = if s.torque_on {
                (sm.kp * (s.reference - s.theta) - sm.kd * s.omega).clamp(-1000.0, 1000.0)
            } else {
                0.0
            };
            let tau_m = self.motor_torque(&s, d);
            let tau = tau_m + self.direction[i] * f * s.radius;
            let r = s.radius;
            let kinetic = sm.friction * r + sm.load_friction * tau_m.abs();
            let stiction = sm.stiction.max(sm.friction) * r + sm.load_friction * tau_m.abs();
            let srv = &mut self.servos[i];
            srv.duty = d;
            srv.saturated_for = if d.abs() >= 1000.0 { srv.saturated_for + h } else { 0.0 };
            let omega = srv.omega / srv.steps_per_rad;
            // 1e-3 rad/s (0.65 steps/s): below it the drum counts as still and stiction may hold it.
            let still = omega.abs() < 1e-3;
            let new_omega = if still && tau.abs() <= stiction {
                0.0
            } else {
                let against = if still { tau.signum() } else { omega.signum() };
                let w = omega + h * (tau - against * kinetic) / sm.inertia;
                // Friction stops the drum; it does not reverse it.
                if !still && w.signum() != omega.signum() && (tau - against * kinetic).signum() != tau.signum() {
                    0.0
                } else {
                    w
                }
            };
            srv.omega = new_omega * srv.steps_per_rad;
            srv.theta += srv.omega * h;
        }

        // Platform: the cables' wrench about its origin, gravity at the centre of mass, disturbance,
        // friction (a table's regularised Coulomb plus viscous; off the table viscous only).
        let cable = kin.structure * self.tensions;
        let mut w6 = [0.0; 6];
        for (i, &a) in P::AXES.iter().enumerate() {
            w6[a] = cable[i];
        }
        let m = self.config.mass;
        let coulomb = if self.config.on_table() { self.config.friction * m * GRAVITY } else { 0.0 };
        let (v, omega) = self.twist();
        // 2 mm/s: below it, friction acts as a stiff viscous law instead of switching sign.
        let v_eps = 2e-3;
        let fr = -v * (coulomb / (v.norm_squared() + v_eps * v_eps).sqrt()) - v * self.config.viscous;
        // Rotation: the same friction spread over the plate, arm ~ its characteristic length.
        let ell = self.truth.characteristic_length();
        let w_eps = v_eps / ell;
        let mr = if P::PLANAR {
            let om = omega.z;
            Vector3::new(
                0.0,
                0.0,
                -om * coulomb * ell / (om * om + w_eps * w_eps).sqrt() - om * self.config.viscous * ell * ell,
            )
        } else {
            -omega * (coulomb * ell / (omega.norm_squared() + w_eps * w_eps).sqrt())
                - omega * (self.config.viscous * ell * ell)
        };
        let force = Vector3::new(w6[0], w6[1], w6[2]) + self.disturbance + self.applied + fr + self.config.gravity * m;
        let turns = P::AXES.iter().any(|&a| a >= 3);
        let (mut a_o, mut alpha) = (force / m, Vector3::zeros());
        if turns {
            // Newton-Euler about the centre of mass r = R c from the origin: the moments about the
            // origin less r x F, the gyroscopic term, then the origin's acceleration from the centre's.
            let rot = if euler::<P, N>() { rot } else { P::placement(&self.pose).1 };
            let r = rot * self.config.center_of_mass;
            let moment = Vector3::new(w6[3], w6[4], w6[5]) + mr + r.cross(&(self.config.gravity * m)) - r.cross(&force);
            if P::PLANAR {
                alpha.z = moment.z / self.config.inertia[(2, 2)];
            } else {
                // In the body frame: I_b^-1 (R^T (m - omega x I_w omega)), I_w omega = R I_b R^T omega.
                let omega_b = rot.transpose() * omega;
                let gyro = omega.cross(&(rot * (self.config.inertia * omega_b)));
                alpha = rot * (self.inertia_inv * (rot.transpose() * (moment - gyro)));
            }
            a_o -= alpha.cross(&r) + omega.cross(&omega.cross(&r));
        }
        let acc = SVector::<f64, N>::from_fn(|i, _| match P::AXES[i] {
            a @ 0..=2 => a_o[a],
            a => alpha[a - 3],
        });
        self.velocity += acc * h;
        if euler::<P, N>() {
            let (v, omega) = self.twist();
            for k in 0..3 {
                self.pose[k] += v[k] * h;
            }
            // The Euler angles are read from it once an advance (`sync_angles`): the physics uses the
            // quaternion alone.
            self.attitude = UnitQuaternion::from_scaled_axis(omega * h) * self.attitude;
        } else {
            self.pose += self.velocity * h;
        }
        if !self.pose.iter().all(|x| x.is_finite()) {
            return Err(CoreError::NotFinite { what: "simulated pose (the integration diverged)" });
        }
        Ok(())
    }
}

/// What one servo reports: the cycle's reading plus the phase current.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ServoReading {
    /// Position, speed, load, status and the goal held.
    pub reading: Reading,
    /// Present current, 6.5 mA units, signed.
    pub current: i32,
}

/// The plant behind cdpr-servo's virtual bus: servo IDs 1..=M drive cables 1..=M.
impl<const M: usize, P: MotionPattern<N>, const N: usize> cdpr_servo::ServoPhysics for Plant<M, P, N> {
    fn advance(&mut self, now_s: f64, commands: &[cdpr_servo::ServoCommand]) {
        // The commands are the registers in force since the last call.
        for c in commands {
            let i = c.id.get() as usize;
            if (1..=M).contains(&i) {
                self.command(i - 1, c.goal_position, c.goal_speed, c.torque_enabled);
            }
        }
        // A diverged integration leaves the state as it was; the bus keeps answering.
        let _ = self.advance_to(now_s);
    }

    fn state(&self, id: cdpr_servo::ServoId) -> Option<cdpr_servo::ServoState> {
        let i = id.get() as usize;
        if !(1..=M).contains(&i) {
            return None;
        }
        let r = self.reading(i - 1);
        Some(cdpr_servo::ServoState {
            position: r.reading.position,
            speed: r.reading.speed,
            load: r.reading.load,
            current: r.current,
            voltage: 120,
            temperature: 35,
            faults: cdpr_servo::StatusFlags::from_bits(r.reading.status),
        })
    }
}
