//! A virtual servo bus: several [`VirtualServo`]s on one byte stream, a [`ServoPhysics`] plant behind
//! them, fault injection and per-kind instruction counts. Sans-IO: bytes and time in, replies out.

use std::collections::VecDeque;
use std::time::Duration;

use crate::decoder::InstructionDecoder;
use crate::fault::{Fault, FaultPlan};
use crate::first_order::FirstOrderServos;
use crate::id::ServoId;
use crate::instruction::{Instruction, InstructionCode};
use crate::packet::{MAX_FRAME, encode_status};
use crate::physics::{ServoCommand, ServoPhysics};
use crate::register;
use crate::virtual_servo::{Response, VirtualServo};

/// Counts of what arrived on the bus, so tests can assert e.g. "no goal reached the bus".
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct InstructionStats {
    /// PING frames.
    pub ping: u64,
    /// READ frames.
    pub read: u64,
    /// WRITE frames.
    pub write: u64,
    /// REG_WRITE frames.
    pub reg_write: u64,
    /// ACTION frames.
    pub action: u64,
    /// SYNC_READ frames.
    pub sync_read: u64,
    /// SYNC_WRITE frames.
    pub sync_write: u64,
    /// RESET (0x0A) frames.
    pub reset: u64,
    /// Factory reset (0x06) frames.
    pub factory_reset: u64,
    /// Other known instructions (restart, calibrate).
    pub other: u64,
    /// Frames with an unknown instruction or wrong parameter count.
    pub invalid: u64,
    /// Goal positions written to a servo (per servo: WRITE/REG_WRITE/SYNC_WRITE blocks touching 42–43).
    pub goal_position_writes: u64,
    /// Rejected frames (checksum, length, ...).
    pub decode_errors: u64,
    /// Bytes received.
    pub bytes_in: u64,
    /// Status packets queued for sending.
    pub replies: u64,
}

/// One status packet to send, and how long after the end of the instruction it may start.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Transmit {
    /// Replying servo.
    pub servo: ServoId,
    /// The frame.
    pub bytes: Vec<u8>,
    /// Return delay (addr 7), counted from the end of the previous frame on the wire (ref §2, §7).
    pub return_delay: Duration,
    /// Injected lateness ([`Fault::LateReply`]), applied even without wire emulation.
    pub late: Duration,
}

/// Virtual servos sharing one bus.
pub struct VirtualBus {
    servos: Vec<VirtualServo>,
    physics: Box<dyn ServoPhysics>,
    decoder: InstructionDecoder,
    faults: FaultPlan,
    stats: InstructionStats,
    out: VecDeque<Transmit>,
    commands: Vec<ServoCommand>,
}

impl VirtualBus {
    /// Servos with these IDs (factory defaults) on the default first-order plant.
    pub fn new(ids: &[ServoId]) -> Self {
        Self::with_physics(ids.iter().map(|&id| VirtualServo::new(id)).collect(), Box::new(FirstOrderServos::default()))
    }

    /// Given servos on a given plant.
    pub fn with_physics(servos: Vec<VirtualServo>, physics: Box<dyn ServoPhysics>) -> Self {
        VirtualBus {
            servos,
            physics,
            decoder: InstructionDecoder::new(),
            faults: FaultPlan::default(),
            stats: InstructionStats::default(),
            out: VecDeque::new(),
            commands: Vec::new(),
        }
    }

    /// Baud rate of the first servo's register 6 (the bus runs at one rate).
    pub fn baud(&self) -> u32 {
        self.servos.first().map_or(1_000_000, VirtualServo::baud)
    }

    /// The servo currently answering to `id`.
    pub fn servo(&self, id: ServoId) -> Option<&VirtualServo> {
        self.servos.iter().find(|s| s.id() == id)
    }

    /// Mutable access to the servo answering to `id`.
    pub fn servo_mut(&mut self, id: ServoId) -> Option<&mut VirtualServo> {
        self.servos.iter_mut().find(|s| s.id() == id)
    }

    /// Every servo.
    pub fn servos(&self) -> &[VirtualServo] {
        &self.servos
    }

    /// The plant.
    pub fn physics_mut(&mut self) -> &mut dyn ServoPhysics {
        self.physics.as_mut()
    }

    /// Counts so far.
    pub fn stats(&self) -> InstructionStats {
        self.stats
    }

    /// Arms a fault on `servo` for `times` replies (`None` = until cleared).
    pub fn inject(&mut self, servo: ServoId, fault: Fault, times: Option<u32>) {
        self.faults.inject(servo, fault, times);
    }

    /// Disarms the faults of `servo`, or all with `None`.
    pub fn clear_faults(&mut self, servo: Option<ServoId>) {
        self.faults.clear(servo);
    }

    /// Advances the plant to `now_s` and refreshes every servo's feedback registers.
    pub fn advance(&mut self, now_s: f64) {
        self.commands.clear();
        self.commands.extend(self.servos.iter().map(VirtualServo::command));
        self.physics.advance(now_s, &self.commands);
        for s in &mut self.servos {
            let injected = self.faults.error_bits(s.id());
            if let Some(st) = self.physics.state(s.id()) {
                s.apply_state(&st, injected);
            }
        }
    }

    /// Bytes from the wire at time `now_s` (s, monotonic). Complete instructions are executed at once;
    /// their replies wait in [`VirtualBus::poll_transmit`].
    pub fn receive(&mut self, now_s: f64, bytes: &[u8]) {
        self.stats.bytes_in += bytes.len() as u64;
        let mut rest = bytes;
        let mut frame = [0u8; MAX_FRAME];
        loop {
            let n = self.decoder.push(rest);
            rest = &rest[n..];
            loop {
                // Copy the frame out so the decoder can be polled again while the servos run.
                let (id, code, len) = match self.decoder.poll() {
                    None => break,
                    Some(Err(_)) => {
                        self.stats.decode_errors += 1;
                        continue;
                    }
                    Some(Ok(p)) => {
                        frame[..p.params.len()].copy_from_slice(p.params);
                        (p.id, p.instruction, p.params.len())
                    }
                };
                let packet = crate::packet::InstructionPacket { id, instruction: code, params: &frame[..len] };
                match Instruction::parse(&packet) {
                    Ok(ins) => {
                        self.advance(now_s);
                        self.execute(id, &ins);
                    }
                    Err(_) => self.stats.invalid += 1,
                }
            }
            if rest.is_empty() {
                break;
            }
        }
    }

    /// The next status packet to send, in wire order.
    pub fn poll_transmit(&mut self) -> Option<Transmit> {
        self.out.pop_front()
    }

    fn count(&mut self, ins: &Instruction<'_>) {
        let s = &mut self.stats;
        match ins.code() {
            InstructionCode::Ping => s.ping += 1,
            InstructionCode::Read => s.read += 1,
            InstructionCode::Write => s.write += 1,
            InstructionCode::RegWrite => s.reg_write += 1,
            InstructionCode::Action => s.action += 1,
            InstructionCode::SyncRead => s.sync_read += 1,
            InstructionCode::SyncWrite => s.sync_write += 1,
            InstructionCode::Reset => s.reset += 1,
            InstructionCode::FactoryReset => s.factory_reset += 1,
            InstructionCode::Restart | InstructionCode::Calibrate => s.other += 1,
        }
    }

    fn touches_goal(address: u8, len: usize) -> bool {
        let g = register::GOAL_POSITION.address as usize;
        (address as usize) < g + 2 && address as usize + len > g
    }

    fn queue(&mut self, idx: usize, data: &[u8]) {
        let servo = &self.servos[idx];
        let id = servo.id();
        let f = self.faults.take(id);
        if f.drop {
            return;
        }
        let status = servo.status(f.error_bits);
        let mut buf = [0u8; MAX_FRAME];
        let Ok(n) = encode_status(&mut buf, id, status, data) else { return };
        if f.bad_checksum {
            buf[n - 1] = !buf[n - 1];
        }
        self.stats.replies += 1;
        self.out.push_back(Transmit {
            servo: id,
            bytes: buf[..n].to_vec(),
            return_delay: servo.return_delay(),
            late: f.late,
        });
    }

    fn execute(&mut self, target: ServoId, ins: &Instruction<'_>) {
        self.count(ins);
        match *ins {
            Instruction::SyncWrite { address, length, .. } => {
                for (raw, data) in ins.sync_blocks() {
                    let Some(id) = ServoId::new(raw) else { continue };
                    if Self::touches_goal(address, length as usize) {
                        self.stats.goal_position_writes += 1;
                    }
                    // A servo with `Fault::IgnoreGoalWrites` drops its whole block, as if the frame were lost.
                    if Self::touches_goal(address, length as usize) && self.faults.take_ignore_goal_write(id) {
                        continue;
                    }
                    if let Some(s) = self.servo_mut(id) {
                        s.sync_write(address, data);
                    }
                }
            }
            Instruction::SyncRead { address, length, ids } => {
                // One status per listed ID, in list order (ref §2).
                for &raw in ids {
                    let Some(i) = self.servos.iter().position(|s| s.id().get() == raw) else { continue };
                    if let Some(data) = self.servos[i].sync_read(address, length) {
                        self.queue(i, &data);
                    }
                }
            }
            _ => {
                if let Instruction::Write { address, data } | Instruction::RegWrite { address, data } = *ins {
                    if Self::touches_goal(address, data.len()) {
                        let n = if target.is_broadcast() { self.servos.len() } else { 1 };
                        self.stats.goal_position_writes += n as u64;
                    }
                }
                let goal_write =
                    matches!(*ins, Instruction::Write { address, data } if Self::touches_goal(address, data.len()));
                let unicast = !target.is_broadcast();
                for i in 0..self.servos.len() {
                    let id = self.servos[i].id();
                    if unicast && id != target {
                        continue;
                    }
                    let response = if goal_write && self.faults.take_ignore_goal_write(id) {
                        // Answered as usual but not carried out: only the registers show it.
                        self.servos[i].write_reply(unicast)
                    } else {
                        self.servos[i].execute(ins, unicast)
                    };
                    if let Response::Status(data) = response {
                        self.queue(i, &data);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::instruction::encode_sync_write;

    fn id(n: u8) -> ServoId {
        ServoId::new(n).expect("valid id")
    }

    fn goal(bus: &VirtualBus, n: u8) -> (i32, i32) {
        let s = bus.servo(id(n)).expect("servo on the bus");
        (s.get(&register::GOAL_POSITION), s.get(&register::PRESENT_GOAL))
    }

    #[test]
    fn a_servo_ignoring_goal_writes_keeps_and_reports_its_old_goal() {
        let mut bus = VirtualBus::new(&[id(1), id(2)]);
        bus.inject(id(1), Fault::IgnoreGoalWrites, None);
        let mut buf = [0u8; 64];
        let (a, b) = (1000i32.to_le_bytes(), 3000i32.to_le_bytes());
        let n = encode_sync_write(&mut buf, 42, 2, [(id(1), &a[..2]), (id(2), &b[..2])]).expect("encodes");
        bus.receive(0.0, &buf[..n]);
        bus.advance(0.01);
        // Register 67 (present goal) is what a supervisor compares with the goal it sent.
        assert_eq!(goal(&bus, 1), (2048, 2048), "servo 1 holds its power-on goal");
        assert_eq!(goal(&bus, 2), (3000, 3000), "servo 2 took the SYNC_WRITE");
        assert_eq!(bus.stats().goal_position_writes, 2, "both blocks reached the bus");

        // A WRITE to 42 is answered (empty status) but not carried out.
        let n = Instruction::Write { address: 42, data: &a[..2] }.encode(id(1), &mut buf).expect("encodes");
        bus.receive(0.02, &buf[..n]);
        let reply = bus.poll_transmit().expect("a WRITE is answered at status level 1");
        assert_eq!(reply.bytes, [0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC], "empty status, FT-PROTO ex. 4");
        assert_eq!(goal(&bus, 1), (2048, 2048));
        // Other writes still work.
        let n = Instruction::Write { address: 41, data: &[7] }.encode(id(1), &mut buf).expect("encodes");
        bus.receive(0.03, &buf[..n]);
        assert_eq!(bus.servo(id(1)).map(|s| s.get(&register::ACCELERATION)), Some(7));

        bus.clear_faults(Some(id(1)));
        let n = encode_sync_write(&mut buf, 42, 2, [(id(1), &a[..2])]).expect("encodes");
        bus.receive(0.04, &buf[..n]);
        bus.advance(0.05);
        assert_eq!(goal(&bus, 1), (1000, 1000), "cleared: goal writes take effect again");
    }
}
