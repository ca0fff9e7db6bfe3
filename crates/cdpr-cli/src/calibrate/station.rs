//! Holding the platform still at a pose under tension control, through the one control cycle on the
//! bus (a port or the mock), and averaging what the servos report: the data of every calibration.

use std::time::Duration;

use cdpr_core::SeedRobot;
use cdpr_core::control::ControlKind;
use cdpr_core::cycle::{Cycle, CycleConfig, Output, SetPoint};
use cdpr_core::nalgebra::SVector;
use cdpr_core::sensing::TensionSensor;
use cdpr_servo::{Feedback, Goal, ServoId};

use crate::control_loop::{describe, reading};
use crate::exit;
use crate::ids::servo_ids;
use crate::rig::Rig;
use crate::signals::Interrupts;

/// Control period of the calibration moves and holds, s.
const PERIOD: f64 = 0.005;
/// Peak speed of the moves between stations, m/s: slow, because the load reading's back-EMF share is
/// only as good as the nominal no-load speed (+-5 % of it is 1 N of estimate at this speed, where the
/// calibration tension is 2-5 N), and the supervisor judges slack by the estimate.
const MOVE_SPEED: f64 = 0.008;

/// What a hold measured, averaged over it.
#[derive(Clone, Copy, Debug)]
pub struct Averages {
    /// Encoder steps.
    pub steps: [f64; 4],
    /// Load readings, counts.
    pub loads: [f64; 4],
    /// Speed readings, steps/s.
    pub speeds: [f64; 4],
    /// Estimated tensions, N.
    pub tensions: SVector<f64, 4>,
    /// The largest |speed| reading during the hold, steps/s (stillness check).
    pub speed_max: i32,
    /// The smallest estimated tension during the hold, N (tautness check).
    pub tension_min: f64,
}

/// Sums of what the servos and the cycle report over a hold, averaged into [`Averages`].
struct Accumulator {
    steps: [f64; 4],
    loads: [f64; 4],
    speeds: [f64; 4],
    tensions: SVector<f64, 4>,
    speed_max: i32,
    tension_min: f64,
    n: usize,
}

impl Accumulator {
    fn new() -> Self {
        Accumulator {
            steps: [0.0; 4],
            loads: [0.0; 4],
            speeds: [0.0; 4],
            tensions: SVector::zeros(),
            speed_max: 0,
            tension_min: f64::INFINITY,
            n: 0,
        }
    }

    fn add(&mut self, fb: &[Feedback; 4], out: &Output<3, 4>) {
        for (i, f) in fb.iter().enumerate() {
            self.steps[i] += f.position as f64;
            self.loads[i] += f.load as f64;
            self.speeds[i] += f.speed as f64;
            self.speed_max = self.speed_max.max(f.speed.abs());
        }
        self.tensions += out.tensions_est;
        self.tension_min = self.tension_min.min(out.tensions_est.min());
        self.n += 1;
    }

    fn averages(&self) -> Averages {
        let m = self.n.max(1) as f64;
        Averages {
            steps: self.steps.map(|s| s / m),
            loads: self.loads.map(|l| l / m),
            speeds: self.speeds.map(|v| v / m),
            tensions: self.tensions / m,
            speed_max: self.speed_max,
            tension_min: self.tension_min,
        }
    }
}

/// The platform under tension control at a low set tension, driven cycle by cycle: open loop
/// (`ControlKind::Tension`: the drums stand still once there) or closed on the sensed tensions
/// (`ControlKind::Hybrid`: the tensions stay near the plan even on a geometry not yet calibrated, where
/// open loop leaves some cables newtons off it, but the force loop keeps the drums hunting).
pub struct Station<'a> {
    rig: &'a mut Rig,
    robot: SeedRobot,
    floor: f64,
    level: f64,
    config: CycleConfig,
    sensor: TensionSensor<4>,
    model: SeedRobot,
    cycle: Cycle<3, 4>,
    fb: [Feedback; 4],
    goals: [(ServoId, Goal); 4],
    ids: [ServoId; 4],
    t0: f64,
    k: u64,
    /// Where the last set-point put the platform (the model's pose).
    pub pose: SVector<f64, 3>,
    interrupts: &'a Interrupts,
}

/// `robot` with its tension limits scaled to a low set tension: the closed form then plans about
/// `level` times the limits' mean, and never below `floor` N (a tension the load reading resolves
/// above the supervisor's 0.5 N slack threshold: its errors are about half a newton at rest and up to
/// two while the drums turn, friction and the back-EMF share of the duty being modelled only nominally).
pub fn at_tension(robot: &SeedRobot, level: f64, floor: f64) -> anyhow::Result<SeedRobot> {
    let mut cables = *robot.cables();
    if level == 1.0 {
        return Ok(robot.clone());
    }
    for c in cables.iter_mut() {
        let mean = 0.5 * (c.f_min + c.f_max);
        let half = 0.5 * (c.f_max - c.f_min);
        (c.f_min, c.f_max) = ((mean - half) * level, (mean + half) * level);
        c.f_min = c.f_min.max(floor);
    }
    SeedRobot::new(cables).map_err(|e| exit::coded(exit::USAGE, format!("pretension level {level}: {e}")))
}

impl<'a> Station<'a> {
    /// Arms the servos where they are and starts tension control of `robot` at its own pretension
    /// (as `home` left it), with `sensor`, from the pose estimate `start`; [`Station::set_level`] then
    /// ramps the set tension down for the calibration. The supervisor keeps the cables' real limit.
    pub fn new(
        rig: &'a mut Rig,
        robot: &SeedRobot,
        kind: ControlKind,
        floor: f64,
        sensor: TensionSensor<4>,
        start: SVector<f64, 3>,
        interrupts: &'a Interrupts,
    ) -> anyhow::Result<Station<'a>> {
        let ids = servo_ids();
        let mut fb = [Feedback::default(); 4];
        rig.bus
            .sync_read_feedback(&ids, &mut fb)
            .map_err(|e| exit::coded(exit::BUS, format!("cannot read the servos on {}: {e}", rig.label)))?;
        let goals: [(ServoId, Goal); 4] =
            std::array::from_fn(|i| (ids[i], Goal { position: fb[i].position, ..Goal::default() }));
        rig.bus.sync_write_goals(&goals).map_err(|e| exit::coded(exit::BUS, e.to_string()))?;
        for id in ids {
            rig.bus.set_torque(id, true).map_err(|e| exit::coded(exit::BUS, e.to_string()))?;
        }
        for f in fb.iter_mut() {
            f.goal_position = f.position;
        }
        let mut config = CycleConfig::new(kind, PERIOD);
        // Calibration moves to where the model thinks the targets are; until it is calibrated the
        // estimate may be some millimetres off, so the tracking limit is wider here.
        config.supervision.tracking_limit = 0.03;
        // Before the load calibration the estimate swings by newtons while the drums start and stop
        // (friction, rotor inertia): a longer grace keeps those from reading as slack.
        config.supervision.grace = 0.3;
        let model = robot.clone();
        let cycle = Cycle::new(&model, config, sensor, start).map_err(|e| exit::coded(exit::USAGE, e.to_string()))?;
        let t0 = rig.clock.now();
        Ok(Station {
            rig,
            robot: robot.clone(),
            floor,
            level: 1.0,
            config,
            sensor,
            model,
            cycle,
            fb,
            goals,
            ids,
            t0,
            k: 0,
            pose: start,
            interrupts,
        })
    }

    /// Ramps the set tension to `level` of the robot's (see [`at_tension`]) over 2 s, holding the pose:
    /// a step would pay cable out or wind it in at once, and the drums' jerk reads as tension.
    pub fn set_level(&mut self, level: f64) -> anyhow::Result<()> {
        let (from, n) = (self.level, 20);
        for k in 1..=n {
            let l = from + (level - from) * k as f64 / n as f64;
            self.model = at_tension(&self.robot, l, if l < 1.0 { self.floor } else { 0.0 })?;
            let mut config = self.config;
            // The supervisor keeps the cables' real f_max, not the low-tension model's.
            let f_max = |r: &SeedRobot| (0..4).map(|i| r.cable(i).f_max).fold(f64::INFINITY, f64::min);
            config.supervision.over_tension_factor *= f_max(&self.robot) / f_max(&self.model);
            self.cycle = Cycle::new(&self.model, config, self.sensor, *self.cycle.pose_estimate())
                .map_err(|e| exit::coded(exit::USAGE, e.to_string()))?;
            let pose = self.pose;
            for _ in 0..(0.1 / PERIOD) as usize {
                let _ = self.step(&SetPoint::still(pose))?;
            }
        }
        self.level = level;
        Ok(())
    }

    /// The platform's true pose in a simulated run (`--mock`), as a user's eye sees it.
    pub fn true_pose(&self) -> Option<SVector<f64, 3>> {
        self.rig.probe.as_ref().and_then(|p| p.true_pose())
    }

    /// Hangs a known force on a simulated platform; `false` on hardware (the user hangs it).
    pub fn apply_force(&self, force: [f64; 2]) -> bool {
        match &self.rig.probe {
            Some(p) => {
                p.apply_force(force);
                true
            }
            None => false,
        }
    }

    /// One cycle at `set`; a supervisor stop or an interrupt ends the calibration with an error.
    pub fn step(&mut self, set: &SetPoint<3>) -> anyhow::Result<Output<3, 4>> {
        if self.interrupts.ints() > 0 || self.interrupts.terminated() {
            return Err(exit::coded(exit::INTERRUPTED, "interrupted: the calibration stopped; the servos hold"));
        }
        let deadline = self.t0 + self.k as f64 * PERIOD;
        self.rig.clock.sleep_until(deadline);
        let readings = self.fb.map(|f| reading(&f));
        let out = self.cycle.step(&self.model, deadline, set, &readings);
        if let Some(r) = out.stop {
            return Err(exit::coded(
                exit::SAFETY,
                format!("safety stop during the calibration: {}", describe(&r, &self.ids)),
            ));
        }
        if let Some(g) = out.goals {
            for i in 0..4 {
                self.goals[i].1 = Goal { position: g[i], speed: Some(out.speeds[i]), ..Goal::default() };
            }
        }
        self.rig
            .bus
            .cycle(&self.goals, &self.ids, &mut self.fb)
            .map_err(|e| exit::coded(exit::BUS, format!("bus error on {}: {e}", self.rig.label)))?;
        self.k += 1;
        self.pose = set.pose;
        Ok(out)
    }

    /// Moves in pose space to `to` with a smooth-step profile (peak speed 1.5 d / T at 40 mm/s), then
    /// holds it for `settle` s. Never by jumping the winches: redundant cables would fight.
    pub fn move_to(&mut self, to: SVector<f64, 3>, wrench: SVector<f64, 3>, settle: f64) -> anyhow::Result<()> {
        let from = self.pose;
        let d = (to - from).fixed_rows::<2>(0).norm().max((to[2] - from[2]).abs() * 0.1);
        let n = ((1.5 * d / MOVE_SPEED).max(0.1) / PERIOD).round() as usize;
        for k in 1..=n + (settle / PERIOD).round() as usize {
            let u = (k.min(n) as f64 / n as f64).clamp(0.0, 1.0);
            let pose = from + (to - from) * (u * u * (3.0 - 2.0 * u));
            let _ = self.step(&SetPoint { wrench, ..SetPoint::still(pose) })?;
        }
        Ok(())
    }

    /// Holds for `seconds` and averages. With `dither` (radius m, turn s) the platform circles the pose
    /// so that every winch moves both ways equally often: gear friction, stiction, back-EMF and the
    /// rotor's inertia cancel in the mean of the loads (the load calibration's holds).
    pub fn hold(
        &mut self,
        pose: SVector<f64, 3>,
        wrench: SVector<f64, 3>,
        seconds: f64,
        dither: Option<(f64, f64)>,
    ) -> anyhow::Result<Averages> {
        let n = (seconds / PERIOD).round().max(1.0) as usize;
        // A still hold freezes the hybrid loop's corrections: the drums then stand still while read.
        let freeze = dither.is_none();
        if freeze {
            // Let the force loop settle first (0.3 s is several of its time constants, 1/20 s).
            for _ in 0..(0.3 / PERIOD) as usize {
                let _ = self.step(&SetPoint { wrench, ..SetPoint::still(pose) })?;
            }
            self.cycle.freeze(true);
            for _ in 0..(0.2 / PERIOD) as usize {
                let _ = self.step(&SetPoint { wrench, ..SetPoint::still(pose) })?;
            }
        }
        let mut acc = Accumulator::new();
        for k in 0..n {
            let set = match dither {
                Some((r, turn)) => {
                    let phi = 2.0 * std::f64::consts::PI * k as f64 * PERIOD / turn;
                    pose + SVector::from([r * phi.cos() - r, r * phi.sin(), 0.0])
                }
                None => pose,
            };
            let out = self.step(&SetPoint { wrench, ..SetPoint::still(set) })?;
            acc.add(&self.fb, &out);
        }
        self.cycle.freeze(false);
        Ok(acc.averages())
    }

    /// Moves from `from` to `to` at the steady path speed `speed` (m/s; smooth ramps of 0.3 s at both
    /// ends) and averages the readings over the steady middle: a moving hold, whose loads carry the
    /// back-EMF and the friction of the motion.
    pub fn sweep(
        &mut self,
        from: SVector<f64, 3>,
        to: SVector<f64, 3>,
        speed: f64,
        wrench: SVector<f64, 3>,
    ) -> anyhow::Result<Averages> {
        self.move_to(from, wrench, 0.5)?;
        let d = (to - from).fixed_rows::<2>(0).norm();
        let ramp = 0.3;
        let total = d / speed + ramp;
        let n = (total / PERIOD).round() as usize;
        let mut acc = Accumulator::new();
        for k in 0..=n {
            // Distance along the sweep at time t of a trapezoid with ramps of `ramp` s.
            let t = k as f64 * PERIOD;
            let s = if t < ramp {
                0.5 * speed * t * t / ramp
            } else if t > total - ramp {
                let r = total - t;
                d - 0.5 * speed * r * r / ramp
            } else {
                speed * (t - 0.5 * ramp)
            };
            let pose = from + (to - from) * (s / d).clamp(0.0, 1.0);
            let out = self.step(&SetPoint { wrench, ..SetPoint::still(pose) })?;
            // The steady middle half, past the servos' lag.
            if t > 0.25 * total && t < 0.75 * total {
                acc.add(&self.fb, &out);
            }
        }
        Ok(acc.averages())
    }

    /// The supervised hold while the user does something (hangs a weight, reads a prompt): the loop
    /// keeps cycling until `done` returns true (polled every cycle).
    pub fn hold_until(&mut self, mut done: impl FnMut() -> bool) -> anyhow::Result<()> {
        let pose = self.pose;
        while !done() {
            let _ = self.step(&SetPoint::still(pose))?;
        }
        Ok(())
    }
}

/// A line typed on stdin, read off the control thread so the hold stays supervised meanwhile.
pub struct Prompt {
    rx: std::sync::mpsc::Receiver<String>,
}

impl Prompt {
    /// Starts reading lines.
    pub fn new() -> Prompt {
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut line = String::new();
            while std::io::stdin().read_line(&mut line).is_ok_and(|n| n > 0) {
                if tx.send(std::mem::take(&mut line)).is_err() {
                    break;
                }
            }
        });
        Prompt { rx }
    }

    /// The next line, if one was typed.
    pub fn poll(&self) -> Option<String> {
        self.rx.recv_timeout(Duration::ZERO).ok()
    }
}
