//! A register-accurate SMS_STS servo on the device side: control table, EEPROM lock, reply policy,
//! multi-turn position mapping and REG_WRITE/ACTION (ref §2, §3, §4, §11).

use std::time::Duration;

use crate::encoding::{sm_decode, sm_encode_saturating};
use crate::id::ServoId;
use crate::instruction::Instruction;
use crate::physics::{ServoCommand, ServoState};
use crate::register::{self, EEPROM_RANGE, PHASE_MULTI_TURN, return_delay_us};
use crate::status::StatusFlags;

/// Model word reported at 3/4. The SM30BL word is uncertain (ref §3, §12); 8 + 10·256 = 2568 is one of
/// the candidates from the Feetech model table.
pub const DEFAULT_MODEL: u16 = 2568;

/// What a servo does in answer to an instruction.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Response {
    /// No reply (broadcast, status level 0, SYNC_WRITE, ACTION, restart).
    Silent,
    /// A status packet with these data bytes (status byte from [`VirtualServo::status`]).
    Status(Vec<u8>),
}

/// One virtual servo: 256 bytes of registers, the EEPROM image that survives a power cycle, the turn
/// count, and the REG_WRITE buffer.
#[derive(Clone, Debug)]
pub struct VirtualServo {
    regs: [u8; 256],
    /// EEPROM image restored by [`VirtualServo::power_cycle`]; updated only while Lock = 0.
    persisted: [u8; 256],
    /// Plant steps that correspond to register position 0: the turn count the RESET clears (ref §4).
    turn_base: i32,
    /// Last plant position seen, for the mapping and RESET.
    plant_position: i32,
    reg_write: Option<(u8, Vec<u8>)>,
    sync_read_supported: bool,
    /// Alarm bits from the plant.
    faults: StatusFlags,
}

impl VirtualServo {
    /// A servo with `id` as `cdpr-cli setup` and `home` leave one on a cable robot: multi-turn mode
    /// (angle limits 0, the phase's multi-turn bit), return delay 0, torque on and holding `at` steps.
    pub fn homed(id: ServoId, at: i32) -> Self {
        let mut s = VirtualServo::new(id);
        s.set(&register::MIN_ANGLE_LIMIT, 0);
        s.set(&register::MAX_ANGLE_LIMIT, 0);
        let phase = s.get(&register::PHASE);
        s.set(&register::PHASE, phase | i32::from(PHASE_MULTI_TURN));
        s.set(&register::RETURN_DELAY, 0);
        s.set(&register::GOAL_POSITION, at);
        s.set(&register::TORQUE_ENABLE, 1);
        s
    }

    /// A servo with `id`, SMS factory defaults, baud code 0 (1 Mbit/s) and single-turn limits 0–4095.
    pub fn new(id: ServoId) -> Self {
        let mut r = [0u8; 256];
        let mut put = |reg: &register::Register, v: i32| {
            let a = reg.address as usize;
            let _ = reg.encode(v, &mut r[a..a + reg.size as usize]); // defaults are in range
        };
        put(&register::FIRMWARE_MAJOR, 2);
        put(&register::FIRMWARE_MINOR, 54);
        put(&register::END, 0);
        put(&register::MODEL, i32::from(DEFAULT_MODEL));
        put(&register::ID, i32::from(id.get()));
        put(&register::BAUD, 0);
        put(&register::RETURN_DELAY, 0);
        put(&register::STATUS_RETURN_LEVEL, 1);
        put(&register::MIN_ANGLE_LIMIT, 0);
        put(&register::MAX_ANGLE_LIMIT, 4095);
        put(&register::MAX_TEMPERATURE, 70);
        put(&register::MAX_VOLTAGE, 140);
        put(&register::MIN_VOLTAGE, 40);
        put(&register::MAX_TORQUE, 1000);
        put(&register::PHASE, 0);
        put(&register::UNLOADING_CONDITION, 0x2C);
        put(&register::LED_ALARM_CONDITION, 0x2F);
        put(&register::P_COEFFICIENT, 32);
        put(&register::D_COEFFICIENT, 32);
        put(&register::CW_DEAD_ZONE, 1);
        put(&register::CCW_DEAD_ZONE, 1);
        put(&register::PROTECTION_CURRENT, 511);
        put(&register::ANGULAR_RESOLUTION, 1);
        put(&register::PROTECTIVE_TORQUE, 20);
        put(&register::PROTECTION_TIME, 200);
        put(&register::OVERLOAD_TORQUE, 80);
        put(&register::OVER_CURRENT_TIME, 200);
        put(&register::TORQUE_LIMIT, 1000);
        put(&register::LOCK, 1);
        put(&register::PRESENT_VOLTAGE, 120);
        put(&register::PRESENT_TEMPERATURE, 30);
        let mut s = VirtualServo {
            regs: r,
            persisted: r,
            turn_base: 0,
            plant_position: 2048,
            reg_write: None,
            sync_read_supported: true,
            faults: StatusFlags::NONE,
        };
        s.set_word(register::PRESENT_POSITION.address, sm_encode_saturating(2048, 15));
        s.set_word(register::GOAL_POSITION.address, sm_encode_saturating(2048, 15));
        s.set_word(register::PRESENT_GOAL.address, sm_encode_saturating(2048, 15));
        s
    }

    /// Current ID (register 5; a WRITE to it takes effect at once).
    pub fn id(&self) -> ServoId {
        ServoId::new(self.regs[5]).unwrap_or(ServoId::BROADCAST)
    }

    /// All 256 register bytes.
    pub fn registers(&self) -> &[u8; 256] {
        &self.regs
    }

    /// A typed register's value.
    pub fn get(&self, reg: &register::Register) -> i32 {
        let a = reg.address as usize;
        reg.decode(&self.regs[a..a + reg.size as usize]).unwrap_or(0)
    }

    /// Sets a register directly (test set-up; bypasses access rules and the lock).
    pub fn set(&mut self, reg: &register::Register, value: i32) {
        let a = reg.address as usize;
        let _ = reg.encode(value, &mut self.regs[a..a + reg.size as usize]);
    }

    /// Makes the servo ignore SYNC_READ, like firmware without it (ref §2), to exercise the fallback.
    pub fn set_sync_read_supported(&mut self, yes: bool) {
        self.sync_read_supported = yes;
    }

    /// Whether the servo answers SYNC_READ.
    pub fn sync_read_supported(&self) -> bool {
        self.sync_read_supported
    }

    /// Baud rate of register 6 (1 Mbit/s for an invalid code).
    pub fn baud(&self) -> u32 {
        register::baud_from_code(self.regs[6]).unwrap_or(1_000_000)
    }

    /// Return delay of register 7 (2 µs units, 1–49 ⇒ 100 µs, ref §2).
    pub fn return_delay(&self) -> Duration {
        Duration::from_micros(u64::from(return_delay_us(self.regs[7])))
    }

    /// Status byte: plant faults plus `extra` (injected), bit 7 never set (ref §11).
    pub fn status(&self, extra: StatusFlags) -> StatusFlags {
        StatusFlags::from_bits((self.faults | extra).bits() & 0x7F)
    }

    /// True when angle limits are 0/0 and phase bit 4 is set: positions are full-angle, SM bit 15 (ref §4).
    pub fn multi_turn(&self) -> bool {
        self.get(&register::MIN_ANGLE_LIMIT) == 0
            && self.get(&register::MAX_ANGLE_LIMIT) == 0
            && self.regs[register::PHASE.address as usize] & PHASE_MULTI_TURN != 0
    }

    fn word(&self, a: u8) -> u16 {
        u16::from_le_bytes([self.regs[a as usize], self.regs[a as usize + 1]])
    }

    fn set_word(&mut self, a: u8, w: u16) {
        self.regs[a as usize..a as usize + 2].copy_from_slice(&w.to_le_bytes());
    }

    fn offset(&self) -> i32 {
        self.get(&register::HOMING_OFFSET)
    }

    /// Register position of a plant position: raw = plant − turn base − offset; single-turn wraps mod 4096.
    fn register_position(&self, plant: i32) -> i32 {
        let raw = plant.saturating_sub(self.turn_base).saturating_sub(self.offset());
        if self.multi_turn() { raw } else { raw.rem_euclid(4096) }
    }

    /// The goal the servo holds, in register units: in multi-turn mode the goal register as written;
    /// otherwise clamped to the angle limits 9/11, which keep it within one turn (0–4095). This is what
    /// register 67 (present goal) reports, so a controller comparing it with the goal it sent sees a
    /// goal the servo cannot reach.
    pub fn held_goal(&self) -> i32 {
        let goal_reg = sm_decode(self.word(register::GOAL_POSITION.address), 15);
        if self.multi_turn() {
            goal_reg
        } else {
            let lo = self.get(&register::MIN_ANGLE_LIMIT);
            let hi = self.get(&register::MAX_ANGLE_LIMIT).max(lo);
            goal_reg.clamp(lo, hi)
        }
    }

    fn refresh_present_goal(&mut self) {
        let g = self.held_goal();
        self.set_word(register::PRESENT_GOAL.address, sm_encode_saturating(g, 15));
    }

    /// The plant command from the registers.
    pub fn command(&self) -> ServoCommand {
        let g = self.held_goal();
        let goal = if self.multi_turn() {
            g.saturating_add(self.turn_base).saturating_add(self.offset())
        } else {
            // Single-turn: within the current turn, clamped to the angle limits (`held_goal`).
            let raw = self.plant_position.saturating_sub(self.turn_base).saturating_sub(self.offset());
            (raw - raw.rem_euclid(4096)).saturating_add(g).saturating_add(self.turn_base).saturating_add(self.offset())
        };
        ServoCommand {
            id: self.id(),
            torque_enabled: self.regs[register::TORQUE_ENABLE.address as usize] != 0,
            goal_position: goal,
            goal_speed: sm_decode(self.word(register::GOAL_SPEED.address), 15).abs(),
            acceleration: self.regs[register::ACCELERATION.address as usize],
            torque_limit: self.word(register::TORQUE_LIMIT.address),
        }
    }

    /// Copies a plant state into the feedback registers 56–70.
    pub fn apply_state(&mut self, s: &ServoState, injected: StatusFlags) {
        self.plant_position = s.position;
        self.faults = s.faults;
        let pos = self.register_position(s.position);
        self.set_word(56, sm_encode_saturating(pos, 15));
        self.set_word(58, sm_encode_saturating(s.speed, 15));
        self.set_word(60, sm_encode_saturating(s.load, 10));
        self.regs[62] = s.voltage;
        self.regs[63] = s.temperature;
        self.regs[64] = u8::from(self.reg_write.is_some());
        self.regs[65] = self.status(injected).bits();
        self.regs[66] = u8::from(s.speed != 0);
        self.refresh_present_goal();
        self.set_word(69, sm_encode_saturating(s.current, 15));
    }

    /// Restores the persisted EEPROM, clears SRAM state and the turn count, like power-off/on (ref §3, §4).
    pub fn power_cycle(&mut self) {
        let id_plant = self.plant_position;
        let sync = self.sync_read_supported;
        let mut fresh = VirtualServo::new(ServoId::new(self.persisted[5]).unwrap_or(ServoId::BROADCAST));
        let e = EEPROM_RANGE.start as usize..EEPROM_RANGE.end as usize;
        fresh.regs[e.clone()].copy_from_slice(&self.persisted[e.clone()]);
        fresh.persisted = self.persisted;
        fresh.plant_position = id_plant;
        // The turn count is lost: the current angle is within turn 0 again.
        fresh.turn_base = id_plant - id_plant.rem_euclid(4096);
        fresh.sync_read_supported = sync;
        *self = fresh;
    }

    /// Writes bytes as a WRITE would: read-only addresses are skipped; EEPROM bytes persist only while
    /// Lock = 0; a goal-position write turns torque on (STS3215 behaviour, ref §11).
    fn write_bytes(&mut self, address: u8, data: &[u8]) {
        for (i, &b) in data.iter().enumerate() {
            let Some(a) = (address as usize).checked_add(i).filter(|a| *a < 256) else { break };
            let writable = (5..56).contains(&a) || (71..80).contains(&a);
            // IDs are 0–253 (ref §1, §3 range); a servo never takes the broadcast ID or 0xFF.
            if !writable || (a == 5 && b > ServoId::MAX_UNICAST) {
                continue;
            }
            self.regs[a] = b;
            if (EEPROM_RANGE.start as usize..EEPROM_RANGE.end as usize).contains(&a) && self.regs[55] == 0 {
                self.persisted[a] = b;
            }
        }
        let end = address as usize + data.len();
        let touches =
            |r: &register::Register| (address as usize) < (r.address + r.size) as usize && end > r.address as usize;
        if touches(&register::GOAL_POSITION) && self.regs[40] == 0 {
            self.regs[40] = 1;
        }
        if touches(&register::TORQUE_ENABLE) && self.regs[40] == 128 {
            // 128: the current position becomes 2048 (ref §3 torque enable).
            self.turn_base = self.plant_position.saturating_sub(self.offset()).saturating_sub(2048);
            self.regs[40] = 1;
            self.set_word(56, 2048);
            self.set_word(42, 2048);
        }
        if touches(&register::GOAL_POSITION) || touches(&register::TORQUE_ENABLE) {
            self.refresh_present_goal();
        }
    }

    /// Bytes `address..address+length` (zero past the table end).
    pub fn read_bytes(&self, address: u8, length: u8) -> Vec<u8> {
        (0..length as usize).map(|i| self.regs.get(address as usize + i).copied().unwrap_or(0)).collect()
    }

    /// The reply to a WRITE, whether carried out or not (see `Fault::IgnoreGoalWrites`): an empty status
    /// to unicast at status level 1, nothing otherwise (ref §2).
    pub fn write_reply(&self, unicast: bool) -> Response {
        let level = self.regs[register::STATUS_RETURN_LEVEL.address as usize];
        if unicast && level >= 1 { Response::Status(Vec::new()) } else { Response::Silent }
    }

    /// Executes `ins`. `unicast` is false for instructions addressed to broadcast. Returns whether and
    /// what to reply, following the status return level (ref §2: level 0 replies only to READ and PING).
    pub fn execute(&mut self, ins: &Instruction<'_>, unicast: bool) -> Response {
        let level = self.regs[register::STATUS_RETURN_LEVEL.address as usize];
        let reply_empty = |always: bool| {
            if unicast && (level >= 1 || always) { Response::Status(Vec::new()) } else { Response::Silent }
        };
        match *ins {
            // Broadcast PING is answered (ref §1).
            Instruction::Ping => Response::Status(Vec::new()),
            Instruction::Read { address, length } => {
                if unicast {
                    Response::Status(self.read_bytes(address, length))
                } else {
                    Response::Silent
                }
            }
            Instruction::Write { address, data } => {
                self.write_bytes(address, data);
                reply_empty(false)
            }
            Instruction::RegWrite { address, data } => {
                self.reg_write = Some((address, data.to_vec()));
                self.regs[64] = 1;
                reply_empty(false)
            }
            Instruction::Action => {
                if let Some((a, d)) = self.reg_write.take() {
                    self.write_bytes(a, &d);
                }
                self.regs[64] = 0;
                reply_empty(false)
            }
            Instruction::Reset => {
                // Clears the turn count, keeps the single-turn angle; torque goes off (ref §4, ABBY).
                let raw = self.plant_position.saturating_sub(self.turn_base).saturating_sub(self.offset());
                self.turn_base = self.turn_base.saturating_add(raw - raw.rem_euclid(4096));
                let pos = self.register_position(self.plant_position);
                self.set_word(56, sm_encode_saturating(pos, 15));
                self.set_word(42, sm_encode_saturating(pos, 15));
                self.refresh_present_goal();
                self.regs[40] = 0;
                reply_empty(false)
            }
            Instruction::FactoryReset => {
                let id = self.regs[5];
                let fresh = VirtualServo::new(ServoId::new(id).unwrap_or(ServoId::BROADCAST));
                let e = EEPROM_RANGE.start as usize..EEPROM_RANGE.end as usize;
                self.regs[e.clone()].copy_from_slice(&fresh.regs[e.clone()]);
                self.persisted[e.clone()].copy_from_slice(&fresh.regs[e]);
                reply_empty(false)
            }
            Instruction::Calibrate(target) => {
                let to = target.map_or(2048, i32::from);
                self.turn_base = self.plant_position.saturating_sub(self.offset()).saturating_sub(to);
                reply_empty(false)
            }
            Instruction::Restart => {
                self.power_cycle();
                Response::Silent
            }
            // Handled per listed ID by the bus (ref §2); a servo never answers them on its own.
            Instruction::SyncRead { .. } | Instruction::SyncWrite { .. } => Response::Silent,
        }
    }

    /// This servo's part of a SYNC_WRITE.
    pub fn sync_write(&mut self, address: u8, data: &[u8]) {
        self.write_bytes(address, data);
    }

    /// This servo's reply to SYNC_READ (treated like READ at status level 0, ref §2 inferred).
    pub fn sync_read(&self, address: u8, length: u8) -> Option<Vec<u8>> {
        self.sync_read_supported.then(|| self.read_bytes(address, length))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn servo() -> VirtualServo {
        VirtualServo::new(ServoId::new(1).unwrap())
    }

    #[test]
    fn eeprom_write_persists_only_when_unlocked() {
        let mut s = servo();
        s.execute(&Instruction::Write { address: 13, data: &[60] }, true);
        s.power_cycle();
        assert_eq!(s.get(&register::MAX_TEMPERATURE), 70, "Lock = 1: lost at power-off");
        s.execute(&Instruction::Write { address: 55, data: &[0] }, true);
        s.execute(&Instruction::Write { address: 13, data: &[60] }, true);
        s.power_cycle();
        assert_eq!(s.get(&register::MAX_TEMPERATURE), 60, "Lock = 0: persisted");
    }

    #[test]
    fn status_level_0_answers_only_read_and_ping() {
        let mut s = servo();
        s.set(&register::STATUS_RETURN_LEVEL, 0);
        assert_eq!(s.execute(&Instruction::Write { address: 41, data: &[5] }, true), Response::Silent);
        assert_eq!(s.execute(&Instruction::Ping, true), Response::Status(vec![]));
        assert_eq!(s.execute(&Instruction::Read { address: 5, length: 1 }, true), Response::Status(vec![1]));
    }

    #[test]
    fn multi_turn_position_is_sign_magnitude_and_reset_clears_turns() {
        let mut s = servo();
        s.set(&register::MAX_ANGLE_LIMIT, 0);
        s.set(&register::PHASE, 16);
        let st = ServoState { position: -5000, ..Default::default() };
        s.apply_state(&st, StatusFlags::NONE);
        assert_eq!(s.get(&register::PRESENT_POSITION), -5000);
        assert_eq!(s.registers()[57] & 0x80, 0x80, "bit 15 carries the sign");
        s.execute(&Instruction::Reset, true);
        // −5000 mod 4096 = 3192: the single-turn angle is kept, the turns are gone (ref §4).
        assert_eq!(s.get(&register::PRESENT_POSITION), 3192);
        // Single-turn mode wraps instead.
        let mut t = servo();
        t.apply_state(&st, StatusFlags::NONE);
        assert_eq!(t.get(&register::PRESENT_POSITION), 3192);
    }

    #[test]
    fn goal_write_turns_torque_on_and_read_only_is_ignored() {
        let mut s = servo();
        s.execute(&Instruction::Write { address: 42, data: &[0, 8] }, true);
        assert_eq!(s.get(&register::TORQUE_ENABLE), 1);
        s.execute(&Instruction::Write { address: 3, data: &[0, 0] }, true);
        assert_eq!(s.get(&register::MODEL), i32::from(DEFAULT_MODEL));
    }

    #[test]
    fn present_goal_reports_the_goal_held_within_the_angle_limits() {
        // Single-turn, limits 0–4095: a goal of 5000 is held as 4095, a goal of −100 as 0.
        let mut s = servo();
        let sm = |v: i32| sm_encode_saturating(v, 15).to_le_bytes();
        s.execute(&Instruction::Write { address: 42, data: &sm(5000) }, true);
        assert_eq!(s.get(&register::GOAL_POSITION), 5000, "the goal register keeps what was written");
        assert_eq!(s.get(&register::PRESENT_GOAL), 4095, "register 67 reports the goal actually held");
        s.execute(&Instruction::Write { address: 42, data: &sm(-100) }, true);
        assert_eq!(s.get(&register::PRESENT_GOAL), 0);
        // Narrower limits 1000–3000 clamp too, also after the plant state is refreshed.
        s.set(&register::MIN_ANGLE_LIMIT, 1000);
        s.set(&register::MAX_ANGLE_LIMIT, 3000);
        s.execute(&Instruction::Write { address: 42, data: &sm(3500) }, true);
        s.apply_state(&ServoState { position: 2048, ..Default::default() }, StatusFlags::NONE);
        assert_eq!(s.get(&register::PRESENT_GOAL), 3000);
        assert_eq!(s.command().goal_position, 3000, "the plant is driven to the same held goal");
        // Multi-turn (limits 0/0, phase bit 4): the goal is held as written, sign-magnitude.
        let mut m = servo();
        m.set(&register::MAX_ANGLE_LIMIT, 0);
        m.set(&register::PHASE, i32::from(PHASE_MULTI_TURN));
        m.execute(&Instruction::Write { address: 42, data: &sm(-5000) }, true);
        assert_eq!(m.get(&register::PRESENT_GOAL), -5000);
    }
}
