//! The default plant: a first-order servo model (position follows goal with a time constant and a
//! speed limit, load proportional to the following error, outputs quantised to register integers).

use std::collections::BTreeMap;

use crate::id::ServoId;
use crate::physics::{ServoCommand, ServoPhysics, ServoState};
use crate::status::StatusFlags;

/// Parameters of [`FirstOrderServos`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FirstOrderParams {
    /// Time constant of position following the goal, s.
    pub time_constant_s: f64,
    /// Speed limit when the goal speed is 0 (maximum), steps/s.
    pub max_speed: f64,
    /// Load per step of following error, 0.1 % duty per step (saturates at ±1000 and the torque limit).
    pub load_per_step: f64,
    /// Phase current per unit load, 6.5 mA counts per 0.1 % duty.
    pub current_per_load: f64,
    /// Reported supply voltage, 0.1 V.
    pub voltage: u8,
    /// Reported temperature, °C.
    pub temperature: u8,
}

impl Default for FirstOrderParams {
    fn default() -> Self {
        FirstOrderParams {
            time_constant_s: 0.05,
            // 3400 steps/s: the STS/SDK figure "0–3400 steps/s" (ref §3 speed row).
            max_speed: 3400.0,
            load_per_step: 2.0,
            // 1000 (full duty) ≈ 3.8 A stall = 585 counts of 6.5 mA (ref §8 SM30 figures).
            current_per_load: 0.585,
            voltage: 120,
            temperature: 30,
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Plant {
    position: f64,
    speed: f64,
    load: f64,
}

/// Default plant: each servo's position follows its goal with a time constant, limited by goal speed
/// and acceleration; load is proportional to the following error; all outputs are quantised to
/// register integers. Servos appear at position 2048 on first use unless set with [`Self::set_position`].
#[derive(Clone, Debug)]
pub struct FirstOrderServos {
    params: FirstOrderParams,
    plants: BTreeMap<ServoId, Plant>,
    last_s: Option<f64>,
}

impl Default for FirstOrderServos {
    fn default() -> Self {
        Self::new(FirstOrderParams::default())
    }
}

impl FirstOrderServos {
    /// Integration step upper bound, s (Euler stays stable and accurate well below the time constant).
    const MAX_STEP_S: f64 = 0.0005;

    /// A model with `params`.
    pub fn new(params: FirstOrderParams) -> Self {
        FirstOrderServos { params, plants: BTreeMap::new(), last_s: None }
    }

    /// Places servo `id` at `steps` (absolute plant steps), at rest.
    pub fn set_position(&mut self, id: ServoId, steps: i32) {
        self.plants.insert(id, Plant { position: f64::from(steps), speed: 0.0, load: 0.0 });
    }

    fn step(p: &mut Plant, c: &ServoCommand, prm: &FirstOrderParams, dt: f64) {
        if !c.torque_enabled {
            p.speed = 0.0;
            p.load = 0.0;
            return;
        }
        let err = f64::from(c.goal_position) - p.position;
        let vmax = if c.goal_speed == 0 { prm.max_speed } else { f64::from(c.goal_speed.abs()).min(prm.max_speed) };
        let mut v = (err / prm.time_constant_s).clamp(-vmax, vmax);
        if c.acceleration > 0 {
            let dv = f64::from(c.acceleration) * 100.0 * dt;
            v = v.clamp(p.speed - dv, p.speed + dv);
        }
        // Never step past the goal.
        let dx = v * dt;
        p.position += if dx.abs() > err.abs() { err } else { dx };
        p.speed = v;
        let limit = f64::from(c.torque_limit.min(1000));
        p.load = (err * prm.load_per_step).clamp(-limit, limit);
    }
}

impl ServoPhysics for FirstOrderServos {
    fn advance(&mut self, now_s: f64, commands: &[ServoCommand]) {
        let dt_total = match self.last_s {
            Some(t) if now_s > t => now_s - t,
            _ => 0.0,
        };
        self.last_s = Some(self.last_s.map_or(now_s, |t| t.max(now_s)));
        let prm = self.params;
        for c in commands {
            let p = self.plants.entry(c.id).or_insert(Plant { position: 2048.0, speed: 0.0, load: 0.0 });
            if dt_total <= 0.0 {
                continue;
            }
            // Steps of at most 0.5 ms, but no more than 20 000 per call: a longer step is still
            // stable because `step` never moves past the goal (v·dt ≥ error lands on the goal).
            let steps = (dt_total / Self::MAX_STEP_S).ceil().clamp(1.0, 20_000.0);
            let dt = dt_total / steps;
            for _ in 0..(steps as u64) {
                Self::step(p, c, &prm, dt);
            }
        }
    }

    fn state(&self, id: ServoId) -> Option<ServoState> {
        let p = self.plants.get(&id)?;
        let q = |x: f64| x.round().clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32;
        let load = q(p.load);
        Some(ServoState {
            position: q(p.position),
            speed: q(p.speed),
            load,
            current: q(f64::from(load) * self.params.current_per_load),
            voltage: self.params.voltage,
            temperature: self.params.temperature,
            faults: StatusFlags::NONE,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(goal: i32, speed: i32) -> ServoCommand {
        ServoCommand {
            id: ServoId::new(1).unwrap(),
            torque_enabled: true,
            goal_position: goal,
            goal_speed: speed,
            acceleration: 0,
            torque_limit: 1000,
        }
    }

    #[test]
    fn position_settles_on_goal_and_respects_speed_limit() {
        let mut m = FirstOrderServos::default();
        let id = ServoId::new(1).unwrap();
        m.advance(0.0, &[cmd(3048, 500)]);
        m.advance(0.1, &[cmd(3048, 500)]);
        // 500 steps/s for 0.1 s moves at most 50 steps (+1 for rounding of the quantised output).
        let s = m.state(id).unwrap();
        assert!(s.position > 2048 && s.position <= 2048 + 51, "{}", s.position);
        assert!(s.load > 0, "load follows the error sign");
        m.advance(10.0, &[cmd(3048, 500)]);
        assert_eq!(m.state(id).unwrap().position, 3048);
    }

    #[test]
    fn torque_off_does_not_move() {
        let mut m = FirstOrderServos::default();
        let id = ServoId::new(1).unwrap();
        let mut c = cmd(0, 0);
        c.torque_enabled = false;
        m.advance(0.0, &[c]);
        m.advance(1.0, &[c]);
        assert_eq!(m.state(id).unwrap().position, 2048);
        assert_eq!(m.state(id).unwrap().load, 0);
    }
}
