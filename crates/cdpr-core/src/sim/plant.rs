//! The plant: platform, cables, winches and servos, integrated at a fixed step.

use nalgebra::{SVector, Vector3};

use super::rng::Rng;
use crate::PlanarRobot;
use crate::error::CoreError;
use crate::kinematics::{inverse, inverse_unchecked};
use crate::robot::Robot;
use crate::sensing::{TensionSensor, sm30};
use crate::tension::{Choice, exact};

/// Standard gravity, m/s^2, for table friction.
const GRAVITY: f64 = 9.81;

/// The servo's mechanics and loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoModel {
    /// Holding stiffness of the position loop at the output, N m / rad (full duty at ~50 steps of error).
    pub stiffness: f64,
    /// Torque saturation, N m.
    pub torque_max: f64,
    /// Speed limit, rad/s.
    pub speed_max: f64,
    /// Time constant with which the loop follows a goal step, s.
    pub time_constant: f64,
    /// Standard deviation of the load reading's noise, counts (0.1 % duty).
    pub load_noise: f64,
    /// Gear and drum friction, referred to the cable, N.
    pub friction: f64,
}

impl Default for ServoModel {
    fn default() -> Self {
        ServoModel {
            // 2.94 N m at 50 steps (0.0767 rad) of following error.
            stiffness: sm30::STALL_TORQUE / (50.0 * 2.0 * core::f64::consts::PI / 4096.0),
            torque_max: sm30::STALL_TORQUE,
            speed_max: sm30::MAX_SPEED,
            time_constant: 0.01,
            load_noise: 1.0,
            friction: 0.2,
        }
    }
}

/// Errors of the model that the controller does not know about.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelErrors {
    /// Distance of each true anchor from the model's, m, in a random in-plane direction.
    pub anchor_error: f64,
    /// Relative error of the true drum radius (0.002 = 0.2 % larger).
    pub drum_error: f64,
    /// Relative spread of the true load-to-tension gain (uniform in +-this).
    pub sensor_gain_error: f64,
    /// Spread of the true load offset, N (uniform in +-this).
    pub sensor_offset_error: f64,
}

impl ModelErrors {
    /// No errors at all.
    pub const NONE: ModelErrors =
        ModelErrors { anchor_error: 0.0, drum_error: 0.0, sensor_gain_error: 0.0, sensor_offset_error: 0.0 };
}

/// Everything physical about the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantConfig {
    /// Platform mass, kg.
    pub mass: f64,
    /// Platform inertia about z, kg m^2.
    pub inertia: f64,
    /// Table friction coefficient (Coulomb).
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
    /// How often a new disturbance is drawn, s (the control period in the paper).
    pub disturbance_period: f64,
    /// Integration step, s.
    pub step: f64,
    /// Seed of every random draw.
    pub seed: u64,
}

impl PlantConfig {
    /// The seed robot's plant with realistic unknown errors: anchors 2 mm off, drum 0.2 % large,
    /// load gains +-3 % and offsets +-0.2 N. Platform: the 100 x 100 mm acrylic plate with a pen,
    /// 0.1 kg; inertia m (a^2 + b^2) / 12.
    pub fn seed() -> Self {
        PlantConfig {
            mass: 0.1,
            inertia: 0.1 * (0.1f64.powi(2) * 2.0) / 12.0,
            friction: 0.15,
            viscous: 0.5,
            cable_damping: 5.0,
            ea: None,
            servo: ServoModel::default(),
            errors: ModelErrors {
                anchor_error: 0.002,
                drum_error: 0.002,
                sensor_gain_error: 0.03,
                sensor_offset_error: 0.2,
            },
            disturbance: 2.0,
            disturbance_period: 1e-3,
            step: 1e-4,
            seed: 0,
        }
    }

    /// The same plant with a perfect model: geometry, drum and load sensing exactly as the controller
    /// believes. What remains is physics: compliance, friction, servo lag, quantisation, disturbance.
    pub fn ideal() -> Self {
        PlantConfig { errors: ModelErrors::NONE, ..Self::seed() }
    }

    fn validate(&self) -> Result<(), CoreError> {
        let values = [
            self.mass,
            self.inertia,
            self.friction,
            self.viscous,
            self.cable_damping,
            self.disturbance,
            self.disturbance_period,
            self.step,
            self.servo.stiffness,
            self.servo.torque_max,
            self.servo.speed_max,
            self.servo.time_constant,
            self.servo.load_noise,
            self.servo.friction,
            self.errors.anchor_error,
            self.errors.drum_error,
            self.errors.sensor_gain_error,
            self.errors.sensor_offset_error,
            self.ea.unwrap_or(1.0),
        ];
        if !values.iter().all(|v| v.is_finite() && *v >= 0.0) {
            return Err(CoreError::NotFinite { what: "plant configuration (every value finite and >= 0)" });
        }
        if !(self.mass > 0.0 && self.inertia > 0.0 && self.step > 0.0 && self.servo.stiffness > 0.0) {
            return Err(CoreError::Singular { what: "plant configuration (mass, inertia, step and stiffness > 0)" });
        }
        Ok(())
    }
}

/// What one servo reports (the feedback block's fields the controller uses).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ServoReading {
    /// Present position, steps (multi-turn).
    pub position: i32,
    /// Present speed, steps/s.
    pub speed: i32,
    /// Present load, 0.1 % PWM duty, signed.
    pub load: i32,
    /// Present current, 6.5 mA units, signed.
    pub current: i32,
    /// True while the servo is slipping under more than its torque limit (an overload).
    pub overload: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Servo {
    goal: i32,
    torque_on: bool,
    reference: f64,
    position: f64,
    last_position: f64,
    speed: f64,
    slipping: bool,
}

/// The simulated robot.
#[derive(Debug, Clone)]
pub struct Plant<const M: usize> {
    config: PlantConfig,
    model: PlanarRobot<M>,
    truth: PlanarRobot<M>,
    sensor_truth: TensionSensor<M>,
    /// True rest length at `home_steps`, m, and the true length per step.
    rest_home: [f64; M],
    home_steps: [f64; M],
    per_step: [f64; M],
    servos: [Servo; M],
    pose: SVector<f64, 3>,
    velocity: SVector<f64, 3>,
    tensions: SVector<f64, M>,
    disturbance: Vector3<f64>,
    applied: Vector3<f64>,
    next_disturbance: f64,
    time: f64,
    rng: Rng,
}

impl<const M: usize> Plant<M> {
    /// A plant holding the platform at `start`, homed there: each cable carries the clamped
    /// closed-form tension of the model and each servo reads the model's steps for the matching rest
    /// length, as after the CLI's `home` with its pretension ramp.
    pub fn new(model: &PlanarRobot<M>, config: PlantConfig, start: SVector<f64, 3>) -> Result<Self, CoreError> {
        config.validate()?;
        let kin = inverse(model, &start)?;
        let f = exact(&kin.structure, &SVector::zeros(), model.limits(), Choice::ClampedClosedForm)
            .map(|r| r.tensions)
            .unwrap_or_else(|_| model.limits().mean());
        let rest: [f64; M] = core::array::from_fn(|i| kin.lengths[i] - kin.lengths[i] * f[i] / model.cable(i).ea);
        let mut steps = [0i32; M];
        for i in 0..M {
            steps[i] = model.cable(i).winch.steps(i, rest[i])?;
        }
        Self::homed(model, config, start, &steps, &f)
    }

    /// A plant at `start` whose servos read `steps` while each cable carries `tensions` (N).
    pub fn homed(
        model: &PlanarRobot<M>,
        config: PlantConfig,
        start: SVector<f64, 3>,
        steps: &[i32; M],
        tensions: &SVector<f64, M>,
    ) -> Result<Self, CoreError> {
        config.validate()?;
        let mut rng = Rng::new(config.seed);
        let mut cables = *model.cables();
        for c in cables.iter_mut() {
            let angle = rng.range(0.0, 2.0 * core::f64::consts::PI);
            c.anchor += Vector3::new(angle.cos(), angle.sin(), 0.0) * config.errors.anchor_error;
            if let Some(ea) = config.ea {
                c.ea = ea;
            }
        }
        let truth = Robot::new(cables).map_err(|_| CoreError::Singular { what: "true robot geometry" })?;
        let kin = inverse_unchecked(&truth, &start)?;
        let nominal = TensionSensor::nominal(model);
        let mut sensor_truth = nominal;
        for s in sensor_truth.servos.iter_mut() {
            s.newton_per_count *= 1.0 + rng.range(-1.0, 1.0) * config.errors.sensor_gain_error;
            s.offset = rng.range(-1.0, 1.0) * config.errors.sensor_offset_error;
            s.friction = config.servo.friction;
        }
        let mut plant = Plant {
            config,
            model: model.clone(),
            sensor_truth,
            rest_home: core::array::from_fn(|i| kin.lengths[i] * truth.cable(i).ea / (truth.cable(i).ea + tensions[i])),
            home_steps: core::array::from_fn(|i| steps[i] as f64),
            per_step: core::array::from_fn(|i| {
                let w = &model.cable(i).winch;
                w.direction as f64 * w.length_per_step() * (1.0 + config.errors.drum_error)
            }),
            truth,
            servos: core::array::from_fn(|i| Servo {
                goal: steps[i],
                torque_on: true,
                reference: steps[i] as f64,
                position: steps[i] as f64,
                last_position: steps[i] as f64,
                speed: 0.0,
                slipping: false,
            }),
            pose: start,
            velocity: SVector::zeros(),
            tensions: *tensions,
            disturbance: Vector3::zeros(),
            applied: Vector3::zeros(),
            next_disturbance: 0.0,
            time: 0.0,
            rng,
        };
        // Settle the servo compliance at the home tensions (no time passes).
        for i in 0..M {
            let deflection = plant.deflection_steps(i, tensions[i]);
            plant.servos[i].reference = steps[i] as f64 - deflection;
            plant.servos[i].position = steps[i] as f64;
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

    /// The platform's true pose (x, y, phi).
    pub fn true_pose(&self) -> SVector<f64, 3> {
        self.pose
    }

    /// The platform's true velocity.
    pub fn true_velocity(&self) -> SVector<f64, 3> {
        self.velocity
    }

    /// The cables' true tensions, N.
    pub fn tensions(&self) -> SVector<f64, M> {
        self.tensions
    }

    /// The true load calibration of each servo (what a perfect calibration would find).
    pub fn sensor_truth(&self) -> &TensionSensor<M> {
        &self.sensor_truth
    }

    /// The true robot (with the anchor errors).
    pub fn truth(&self) -> &PlanarRobot<M> {
        &self.truth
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

    /// Sets servo i's goal (steps) and torque.
    pub fn command(&mut self, i: usize, goal: i32, torque_on: bool) {
        self.servos[i].goal = goal;
        self.servos[i].torque_on = torque_on;
    }

    /// Sets every servo's goal.
    pub fn set_goals(&mut self, goals: &[i32; M]) {
        for (i, g) in goals.iter().enumerate() {
            self.servos[i].goal = *g;
        }
    }

    /// What servo i reports now. Draws the load noise, so each call is one reading.
    pub fn reading(&mut self, i: usize) -> ServoReading {
        let noise = self.rng.normal() * self.config.servo.load_noise;
        self.read(i, noise)
    }

    /// Servo i's reading with a given load noise (counts).
    fn read(&self, i: usize, noise: f64) -> ServoReading {
        let s = self.servos[i];
        let cal = &self.sensor_truth.servos[i];
        let speed = s.speed.round() as i32;
        // Invert the sensing model with the true calibration: the effort that holds this tension.
        let moving_in = s.speed * cal.winding;
        let friction = if moving_in.abs() < cal.still_speed { 0.0 } else { cal.friction * moving_in.signum() };
        let effort = (self.tensions[i] - cal.offset + friction) / cal.newton_per_count;
        let load =
            if s.torque_on { (effort + cal.back_emf * s.speed + noise).round().clamp(-1000.0, 1000.0) } else { 0.0 };
        // Phase current from the torque the effort produces (k_t), in 6.5 mA units.
        let torque = effort * cal.newton_per_count.abs() * self.radius(i);
        let current = (torque / sm30::TORQUE_CONSTANT / 0.0065).round() as i32;
        ServoReading { position: s.position.round() as i32, speed, load: load as i32, current, overload: s.slipping }
    }

    /// Readings of all servos.
    pub fn readings(&mut self) -> [ServoReading; M] {
        core::array::from_fn(|i| self.reading(i))
    }

    /// Advances the plant by `dt` seconds in fixed steps.
    pub fn advance(&mut self, dt: f64) -> Result<(), CoreError> {
        if !(dt >= 0.0) || !dt.is_finite() {
            return Err(CoreError::NotFinite { what: "time step" });
        }
        let end = self.time + dt;
        while self.time < end - 1e-12 {
            let h = self.config.step.min(end - self.time);
            self.integrate(h)?;
            self.time += h;
        }
        for s in self.servos.iter_mut() {
            if dt > 0.0 {
                s.speed = (s.position - s.last_position) / dt;
            }
            s.last_position = s.position;
        }
        Ok(())
    }

    /// Effective drum radius (helix-corrected) of the true winch, m.
    fn radius(&self, i: usize) -> f64 {
        let w = &self.model.cable(i).winch;
        w.length_per_rev() * (1.0 + self.config.errors.drum_error) / (2.0 * core::f64::consts::PI * w.gear_ratio)
    }

    /// Servo deflection under tension f, steps (towards paying out).
    fn deflection_steps(&self, i: usize, f: f64) -> f64 {
        let torque = (f * self.radius(i)).min(self.config.servo.torque_max);
        let w = &self.model.cable(i).winch;
        w.direction as f64 * torque / self.config.servo.stiffness * w.steps_per_rev as f64 * w.gear_ratio
            / (2.0 * core::f64::consts::PI)
    }

    fn integrate(&mut self, h: f64) -> Result<(), CoreError> {
        if self.time >= self.next_disturbance - 1e-12 {
            let magnitude = self.rng.range(0.0, self.config.disturbance);
            let angle = self.rng.range(0.0, 2.0 * core::f64::consts::PI);
            self.disturbance = Vector3::new(angle.cos(), angle.sin(), 0.0) * magnitude;
            self.next_disturbance += self.config.disturbance_period;
        }
        let kin = inverse_unchecked(&self.truth, &self.pose)?;
        let speeds = kin.cable_speeds::<crate::PlanarPose>(&self.velocity);
        let servo = self.config.servo;
        for i in 0..M {
            // Servo loop: the reference follows the goal with a time constant, within the speed limit.
            let w = &self.model.cable(i).winch;
            let steps_per_rad = w.steps_per_rev as f64 * w.gear_ratio / (2.0 * core::f64::consts::PI);
            let vmax = servo.speed_max * steps_per_rad;
            let r = self.radius(i);
            let s = &mut self.servos[i];
            if s.torque_on {
                let rate = ((s.goal as f64 - s.reference) / servo.time_constant).clamp(-vmax, vmax);
                s.reference += rate * h;
            }
            // Cable and servo compliance in series; tension from the previous step decides slipping.
            let ea = self.truth.cable(i).ea;
            let rest_ref = self.rest_home[i] + self.per_step[i] * (s.reference - self.home_steps[i]);
            let k_cable = ea / rest_ref;
            let k_servo = if s.torque_on { servo.stiffness / (r * r) } else { 0.0 };
            let stretch = kin.lengths[i] - rest_ref;
            let mut f = if k_servo > 0.0 { k_cable * stretch / (1.0 + k_cable / k_servo) } else { 0.0 };
            if f > 0.0 {
                f = (f + self.config.cable_damping * speeds[i]).max(0.0);
            } else {
                f = 0.0;
            }
            // Beyond the torque limit the servo cannot hold: it pays out at full speed.
            let torque_limit_tension = servo.torque_max / r;
            s.slipping = s.torque_on && f > torque_limit_tension;
            if s.slipping {
                f = torque_limit_tension;
                s.reference += w.direction as f64 * vmax * h;
            }
            self.tensions[i] = f;
            let deflection = if s.torque_on { f / k_servo.max(1e-300) } else { 0.0 };
            s.position = s.reference + w.direction as f64 * deflection / self.per_step[i].abs();
        }
        // Platform: cable wrench, disturbance, table friction (regularised Coulomb plus viscous).
        let cable = kin.structure * self.tensions;
        let (m, inertia) = (self.config.mass, self.config.inertia);
        let coulomb = self.config.friction * m * GRAVITY;
        let v = Vector3::new(self.velocity[0], self.velocity[1], 0.0);
        // 2 mm/s: below it, friction acts as a stiff viscous law instead of switching sign.
        let v_eps = 2e-3;
        let fr = -v * (coulomb / (v.norm_squared() + v_eps * v_eps).sqrt()) - v * self.config.viscous;
        // Rotation: the same friction spread over the plate, arm ~ its characteristic length.
        let ell = self.model.characteristic_length();
        let om = self.velocity[2];
        let w_eps = v_eps / ell;
        let mr = -om * coulomb * ell / (om * om + w_eps * w_eps).sqrt() - om * self.config.viscous * ell * ell;
        let acc = SVector::<f64, 3>::new(
            (cable[0] + self.disturbance.x + self.applied.x + fr.x) / m,
            (cable[1] + self.disturbance.y + self.applied.y + fr.y) / m,
            (cable[2] + mr) / inertia,
        );
        self.velocity += acc * h;
        self.pose += self.velocity * h;
        if !self.pose.iter().all(|x| x.is_finite()) {
            return Err(CoreError::NotFinite { what: "simulated pose (the integration diverged)" });
        }
        Ok(())
    }
}

/// The plant behind cdpr-servo's virtual bus: servo IDs 1..=M drive cables 1..=M.
impl<const M: usize> cdpr_servo::ServoPhysics for Plant<M> {
    fn advance(&mut self, now_s: f64, commands: &[cdpr_servo::ServoCommand]) {
        for c in commands {
            let i = c.id.get() as usize;
            if (1..=M).contains(&i) {
                self.command(i - 1, c.goal_position, c.torque_enabled);
            }
        }
        if now_s > self.time {
            // A diverged integration leaves the state as it was; the bus keeps answering.
            let _ = Plant::advance(self, now_s - self.time);
        }
    }

    fn state(&self, id: cdpr_servo::ServoId) -> Option<cdpr_servo::ServoState> {
        let i = id.get() as usize;
        if !(1..=M).contains(&i) {
            return None;
        }
        // `state` takes &self, so the reading here is noise-free; `reading` adds the noise.
        let r = self.read(i - 1, 0.0);
        let mut faults = cdpr_servo::StatusFlags::default();
        if r.overload {
            faults = cdpr_servo::StatusFlags::OVERLOAD;
        }
        Some(cdpr_servo::ServoState {
            position: r.position,
            speed: r.speed,
            load: r.load,
            current: r.current,
            voltage: (sm30::SUPPLY * 10.0) as u8,
            temperature: 35,
            faults,
        })
    }
}
