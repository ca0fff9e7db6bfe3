//! The client bus: requests over a [`Port`] with per-request deadlines, bounded retries, stale-input
//! discard and reply-ID checks (ref §1 receiver rules, §2, §6, §7).

use std::time::{Duration, Instant};

use crate::bus_error::{BusError, BusErrorKind, Request};
use crate::bus_stats::BusStats;
use crate::decoder::StatusDecoder;
use crate::error::DecodeError;
use crate::feedback::Feedback;
use crate::id::ServoId;
use crate::instruction::{Instruction, InstructionCode, encode_sync_write};
use crate::packet::{MAX_FRAME, OVERHEAD, StatusPacket};
use crate::port::{Port, is_closed_error};
use crate::register::{self, FEEDBACK_ADDRESS, FEEDBACK_LEN, PHASE_MULTI_TURN};
use crate::status::StatusFlags;
use crate::timing::transfer_time;
use crate::transaction::{Step, Transaction};

/// Bus settings. Deadlines are `transfer_time(request + replies, baud) + replies · return_delay +
/// latency_margin` (ref §6 pitfall 2: derive the timeout from the frame length plus an adapter margin).
#[derive(Clone, Copy, Debug)]
pub struct BusConfig {
    /// Bus baud rate in bit/s (used for deadlines only; the port is opened by the caller).
    pub baud: u32,
    /// Host/adapter latency allowed on top of the wire time. RS-FT found 20 ms lost no reply on a USB
    /// adapter at 1 Mbaud, 5 ms lost 1 in 449 (ref §6); with a tuned adapter 2–5 ms is usual.
    pub latency_margin: Duration,
    /// Expected return delay per reply (addr 7; 0 = minimum; STS ship with 500 µs, ref §2).
    pub return_delay: Duration,
    /// Extra attempts after a failed one (timeout, corrupt or foreign reply).
    pub retries: u8,
    /// Read servos that do not answer SYNC_READ with one READ each, and keep doing so (ref §2).
    pub sync_read_fallback: bool,
    /// Pause after each EEPROM write: the servo does not answer while storing (RS-FT waits 50 ms, ref §2).
    pub eeprom_settle: Duration,
}

impl Default for BusConfig {
    fn default() -> Self {
        BusConfig {
            baud: 1_000_000,
            latency_margin: Duration::from_millis(20),
            return_delay: Duration::from_micros(500),
            retries: 2,
            sync_read_fallback: true,
            eeprom_settle: Duration::from_millis(50),
        }
    }
}

/// A servo's answer: the value, and the alarm bits of its status byte (alarms are not bus errors).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Reply<T> {
    /// Replying servo.
    pub servo: ServoId,
    /// The request answered.
    pub request: Request,
    /// Decoded value.
    pub value: T,
    /// Status byte of the reply.
    pub alarms: StatusFlags,
}

impl<T> Reply<T> {
    /// The value, or an [`BusErrorKind::Alarm`] error naming the servo and request if any alarm bit is set.
    pub fn ok_if_no_alarm(self) -> Result<T, BusError> {
        if self.alarms.is_empty() {
            Ok(self.value)
        } else {
            Err(BusError { servo: self.servo, request: self.request, kind: BusErrorKind::Alarm(self.alarms) })
        }
    }
}

/// Goal of one servo in a sync write. Without speed or acceleration only position (42, L = 2) is
/// written; with speed the block 42–47 (pos, time 0, speed); with acceleration 41–47 (the SDK
/// `SyncWritePosEx` layout, ref §5 vector 8). Missing speed/acceleration then mean 0 = maximum.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Goal {
    /// Goal position, steps (multi-turn: ±32767).
    pub position: i32,
    /// Goal speed (register 46 units), `None` = leave as is (or 0 = max if others set it).
    pub speed: Option<i32>,
    /// Acceleration (register 41, 100 steps/s²), `None` = leave as is (or 0 = max if others set it).
    pub acceleration: Option<u8>,
}

/// Set of servo IDs without allocation (256 bits).
#[derive(Clone, Copy, Debug, Default)]
struct IdSet([u64; 4]);

impl IdSet {
    fn contains(&self, id: ServoId) -> bool {
        let i = id.get() as usize;
        self.0[i / 64] & (1 << (i % 64)) != 0
    }
    fn insert(&mut self, id: ServoId) {
        let i = id.get() as usize;
        self.0[i / 64] |= 1 << (i % 64);
    }
}

/// Result of [`Bus::collect`] when the port did not fail.
#[derive(Clone, Copy, Debug)]
struct Collected {
    /// The first expected servo (in list order) that did not answer before the deadline.
    silent: Option<ServoId>,
    /// The last frame the decoder rejected, for the timeout message.
    last_decode_error: Option<DecodeError>,
}

/// Outcome of one attempt of a unicast transaction.
enum Attempt {
    Done(StatusFlags),
    Failed(BusErrorKind),
}

/// The client side of the servo bus, generic over the byte stream.
pub struct Bus<P: Port> {
    port: P,
    config: BusConfig,
    decoder: StatusDecoder,
    tx: Vec<u8>,
    rx: [u8; 512],
    no_sync_read: IdSet,
    stats: BusStats,
}

impl<P: Port> Bus<P> {
    /// A bus over `port`.
    pub fn new(port: P, config: BusConfig) -> Self {
        Bus {
            port,
            config,
            decoder: StatusDecoder::new(),
            tx: Vec::with_capacity(2 * MAX_FRAME),
            rx: [0; 512],
            no_sync_read: IdSet::default(),
            stats: BusStats::default(),
        }
    }

    /// Settings.
    pub fn config(&self) -> &BusConfig {
        &self.config
    }

    /// Changes the settings.
    pub fn set_config(&mut self, config: BusConfig) {
        self.config = config;
    }

    /// Timing statistics so far.
    pub fn stats(&self) -> &BusStats {
        &self.stats
    }

    /// The port.
    pub fn port_mut(&mut self) -> &mut P {
        &mut self.port
    }

    /// Gives the port back.
    pub fn into_port(self) -> P {
        self.port
    }

    /// True once `id` has failed SYNC_READ and answered READ; it is then read with READ every cycle.
    pub fn uses_read_fallback(&self, id: ServoId) -> bool {
        self.no_sync_read.contains(id)
    }

    /// Forgets which servos were switched to the READ fallback, so the next cycle probes SYNC_READ again.
    pub fn reset_read_fallback(&mut self) {
        self.no_sync_read = IdSet::default();
    }

    fn deadline(&self, bytes: usize, replies: usize) -> Duration {
        transfer_time(bytes, self.config.baud) + self.config.return_delay * replies as u32 + self.config.latency_margin
    }

    fn encode(&mut self, id: ServoId, request: Request, ins: &Instruction<'_>) -> Result<(), BusError> {
        let mut buf = [0u8; MAX_FRAME];
        let n = ins.encode(id, &mut buf).map_err(|e| BusError { servo: id, request, kind: BusErrorKind::Encode(e) })?;
        self.tx.clear();
        self.tx.extend_from_slice(&buf[..n]);
        Ok(())
    }

    fn io_kind(e: std::io::Error) -> BusErrorKind {
        if is_closed_error(&e) { BusErrorKind::Closed(e) } else { BusErrorKind::Io(e) }
    }

    /// Discards stale input, then writes `self.tx` (ref §1 rule 7).
    fn send(&mut self) -> Result<(), BusErrorKind> {
        self.port.discard_input().map_err(Self::io_kind)?;
        self.decoder.reset();
        self.port.write_all(&self.tx).map_err(Self::io_kind)
    }

    /// One attempt: send `self.tx`, wait for one status from `id` with `data.len()` data bytes.
    fn attempt(&mut self, id: ServoId, data: &mut [u8], wait: Duration) -> Attempt {
        if let Err(k) = self.send() {
            return Attempt::Failed(k);
        }
        let mut flags = StatusFlags::NONE;
        let r = self.collect(&[id], data.len(), wait, |_, p| {
            data.copy_from_slice(p.params);
            flags = p.error;
        });
        match r {
            Ok(Collected { silent: None, .. }) => Attempt::Done(flags),
            Ok(Collected { silent: Some(_), last_decode_error }) => {
                Attempt::Failed(BusErrorKind::Timeout { waited: wait, retries: 0, last_decode_error })
            }
            Err(kind) => Attempt::Failed(kind),
        }
    }

    /// The one receive loop: reads until every servo of `expected` has sent one status with
    /// `data_len` data bytes, or `wait` has passed. Each accepted reply goes to `on_reply` with its
    /// index in `expected`; replies are accepted in any order, each ID at most once (ref §1 rule 6,
    /// §2). Another valid frame (a foreign ID, an ID already answered, the wrong data length) ends the
    /// attempt with [`BusErrorKind::WrongId`] / [`BusErrorKind::WrongLength`]: the bus is not what we
    /// think, so it is retried from a clean state. Garbage is skipped and the last decode error kept
    /// for the timeout message. Port errors end the loop at once. (SYNC_READ replies are the
    /// transaction's to collect: [`Bus::control_cycle`].)
    fn collect(
        &mut self,
        expected: &[ServoId],
        data_len: usize,
        wait: Duration,
        mut on_reply: impl FnMut(usize, &StatusPacket<'_>),
    ) -> Result<Collected, BusErrorKind> {
        let end = Instant::now() + wait;
        let mut last: Option<DecodeError> = None;
        let mut got = IdSet::default();
        let mut remaining = expected.len();
        let (mut off, mut len) = (0usize, 0usize);
        loop {
            while let Some(r) = self.decoder.poll() {
                let p = match r {
                    Err(e) => {
                        last = Some(e);
                        continue;
                    }
                    Ok(p) => p,
                };
                let index = expected.iter().position(|id| *id == p.id).filter(|_| !got.contains(p.id));
                match index {
                    None => return Err(BusErrorKind::WrongId { actual: p.id }),
                    Some(_) if p.params.len() != data_len => {
                        return Err(BusErrorKind::WrongLength { expected: data_len, actual: p.params.len() });
                    }
                    Some(i) => {
                        on_reply(i, &p);
                        got.insert(p.id);
                        remaining -= 1;
                        // Done as soon as the last reply is in: frames behind it belong to no one here.
                        if remaining == 0 {
                            return Ok(Collected { silent: None, last_decode_error: last });
                        }
                    }
                }
            }
            if remaining == 0 {
                return Ok(Collected { silent: None, last_decode_error: last });
            }
            // Bytes read but not yet pushed (the decoder takes at most one frame's worth at a time).
            if off < len {
                off += self.decoder.push(&self.rx[off..len]);
                continue;
            }
            let now = Instant::now();
            if now >= end {
                // Before giving up, look behind a false header that garbage may have left (see decoder).
                if self.decoder.abandon_partial() {
                    continue;
                }
                let silent = expected.iter().copied().find(|id| !got.contains(*id));
                return Ok(Collected { silent, last_decode_error: last });
            }
            len = self.port.read_timeout(&mut self.rx, end - now).map_err(Self::io_kind)?;
            off = 0;
        }
    }

    /// A unicast transaction with retries. `data` receives the reply's data (empty for writes).
    fn transact(
        &mut self,
        id: ServoId,
        request: Request,
        ins: Instruction<'_>,
        data: &mut [u8],
    ) -> Result<StatusFlags, BusError> {
        let started = Instant::now();
        self.encode(id, request, &ins)?;
        let wait = self.deadline(self.tx.len() + OVERHEAD + data.len(), 1);
        let mut retries = 0u8;
        let result = loop {
            match self.attempt(id, data, wait) {
                Attempt::Done(flags) => break Ok(flags),
                Attempt::Failed(kind @ (BusErrorKind::Closed(_) | BusErrorKind::Io(_))) => break Err(kind),
                Attempt::Failed(kind) if retries >= self.config.retries => {
                    break Err(match kind {
                        BusErrorKind::Timeout { waited, last_decode_error, .. } => {
                            BusErrorKind::Timeout { waited, retries, last_decode_error }
                        }
                        other => other,
                    });
                }
                Attempt::Failed(_) => retries += 1,
            }
        };
        self.stats.record(request.instruction, false, started.elapsed(), result.is_ok(), retries);
        result.map_err(|kind| BusError { servo: id, request, kind })
    }

    /// A broadcast or no-reply instruction: written once, nothing awaited.
    fn send_only(&mut self, id: ServoId, request: Request, ins: Instruction<'_>) -> Result<(), BusError> {
        let started = Instant::now();
        self.encode(id, request, &ins)?;
        let r = self.send();
        self.stats.record(request.instruction, false, started.elapsed(), r.is_ok(), 0);
        r.map_err(|kind| BusError { servo: id, request, kind })
    }

    /// PING. Broadcast PING is answered too, so it only works with one servo on the bus (ref §1).
    pub fn ping(&mut self, id: ServoId) -> Result<Reply<()>, BusError> {
        let request = Request::bare(InstructionCode::Ping);
        let alarms = self.transact(id, request, Instruction::Ping, &mut [])?;
        Ok(Reply { servo: id, request, value: (), alarms })
    }

    /// Pings each ID once, without retries, and returns those that answered (ref §6 pitfall 9: scan a
    /// configured list, not all 254 IDs). Port errors (closed, I/O) end the scan with an error.
    pub fn scan(&mut self, ids: impl IntoIterator<Item = ServoId>) -> Result<Vec<Reply<()>>, BusError> {
        let saved = self.config.retries;
        self.config.retries = 0;
        let mut found = Vec::new();
        let mut result = Ok(());
        for id in ids {
            match self.ping(id) {
                Ok(r) => found.push(r),
                Err(e) if e.is_timeout() || matches!(e.kind, BusErrorKind::WrongId { .. }) => {}
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
        }
        self.config.retries = saved;
        result.map(|()| found)
    }

    /// READ `out.len()` bytes at `address`.
    pub fn read(&mut self, id: ServoId, address: u8, out: &mut [u8]) -> Result<Reply<()>, BusError> {
        let len = u8::try_from(out.len()).unwrap_or(u8::MAX);
        let request = Request::at(InstructionCode::Read, address, len);
        if out.len() > 200 {
            return Err(BusError {
                servo: id,
                request,
                kind: BusErrorKind::InvalidArgument("read longer than 200 bytes"),
            });
        }
        let alarms = self.transact(id, request, Instruction::Read { address, length: len }, out)?;
        Ok(Reply { servo: id, request, value: (), alarms })
    }

    /// READ of one typed register, decoded with its encoding.
    pub fn read_register(&mut self, id: ServoId, reg: &register::Register) -> Result<Reply<i32>, BusError> {
        let mut b = [0u8; 2];
        let size = reg.size as usize;
        let r = self.read(id, reg.address, &mut b[..size])?;
        let value = reg.decode(&b[..size]).unwrap_or(0); // `b` holds `size` bytes, so decode succeeds
        Ok(Reply { servo: r.servo, request: r.request, value, alarms: r.alarms })
    }

    /// READ of the 15-byte feedback block at 56.
    pub fn read_feedback(&mut self, id: ServoId) -> Result<Reply<Feedback>, BusError> {
        let mut b = [0u8; Feedback::LEN];
        let r = self.read(id, FEEDBACK_ADDRESS, &mut b)?;
        let mut value = Feedback::decode(&b).unwrap_or_default(); // exactly 15 bytes
        value.status = value.status | r.alarms;
        Ok(Reply { servo: id, request: r.request, value, alarms: r.alarms })
    }

    /// WRITE `data` at `address`. To broadcast, nothing is awaited (no servo replies, ref §1).
    pub fn write(&mut self, id: ServoId, address: u8, data: &[u8]) -> Result<Reply<()>, BusError> {
        let request = Request::at(InstructionCode::Write, address, u8::try_from(data.len()).unwrap_or(u8::MAX));
        let ins = Instruction::Write { address, data };
        if id.is_broadcast() {
            self.send_only(id, request, ins)?;
            return Ok(Reply { servo: id, request, value: (), alarms: StatusFlags::NONE });
        }
        let alarms = self.transact(id, request, ins, &mut [])?;
        Ok(Reply { servo: id, request, value: (), alarms })
    }

    /// WRITE of one typed register.
    pub fn write_register(&mut self, id: ServoId, reg: &register::Register, value: i32) -> Result<Reply<()>, BusError> {
        let mut b = [0u8; 2];
        let request = Request::at(InstructionCode::Write, reg.address, reg.size);
        let n =
            reg.encode(value, &mut b).map_err(|e| BusError { servo: id, request, kind: BusErrorKind::Encode(e) })?;
        self.write(id, reg.address, &b[..n])
    }

    /// REG_WRITE: buffered until [`Bus::action`].
    pub fn reg_write(&mut self, id: ServoId, address: u8, data: &[u8]) -> Result<Reply<()>, BusError> {
        let request = Request::at(InstructionCode::RegWrite, address, u8::try_from(data.len()).unwrap_or(u8::MAX));
        let ins = Instruction::RegWrite { address, data };
        if id.is_broadcast() {
            self.send_only(id, request, ins)?;
            return Ok(Reply { servo: id, request, value: (), alarms: StatusFlags::NONE });
        }
        let alarms = self.transact(id, request, ins, &mut [])?;
        Ok(Reply { servo: id, request, value: (), alarms })
    }

    /// ACTION to broadcast: every servo runs its buffered REG_WRITE; no reply (ref §2).
    pub fn action(&mut self) -> Result<(), BusError> {
        self.send_only(ServoId::BROADCAST, Request::bare(InstructionCode::Action), Instruction::Action)
    }

    /// RESET (0x0A): clears the multi-turn count, keeps the single-turn angle (ref §4).
    pub fn reset_turns(&mut self, id: ServoId) -> Result<Reply<()>, BusError> {
        let request = Request::bare(InstructionCode::Reset);
        let alarms = self.transact(id, request, Instruction::Reset, &mut [])?;
        Ok(Reply { servo: id, request, value: (), alarms })
    }

    /// Parameter recovery (0x06): factory settings except the ID. Not the turn-count reset.
    pub fn factory_reset(&mut self, id: ServoId) -> Result<Reply<()>, BusError> {
        let request = Request::bare(InstructionCode::FactoryReset);
        let alarms = self.transact(id, request, Instruction::FactoryReset, &mut [])?;
        Ok(Reply { servo: id, request, value: (), alarms })
    }

    /// Torque on or off (register 40).
    pub fn set_torque(&mut self, id: ServoId, on: bool) -> Result<Reply<()>, BusError> {
        self.write(id, register::TORQUE_ENABLE.address, &[u8::from(on)])
    }

    /// EEPROM write that persists: Lock := 0, write, Lock := 1, with the settle pause after each
    /// EEPROM write (ref §2, §3 Lock). Alarm bits of the three replies are combined.
    pub fn write_eeprom(&mut self, id: ServoId, address: u8, data: &[u8]) -> Result<Reply<()>, BusError> {
        let a = self.write(id, register::LOCK.address, &[0])?.alarms;
        let r = self.write(id, address, data);
        std::thread::sleep(self.config.eeprom_settle);
        // Re-lock even if the write failed, so a half-done set-up does not leave EEPROM unlocked.
        let lock = self.write(id, register::LOCK.address, &[1]);
        let r = r?;
        let c = lock?.alarms;
        Ok(Reply { servo: id, request: r.request, value: (), alarms: a | r.alarms | c })
    }

    /// Multi-turn set-up: angle limits 9/11 := 0/0 and phase bit 4 set, persisted in EEPROM (ref §4).
    pub fn setup_multi_turn(&mut self, id: ServoId) -> Result<Reply<()>, BusError> {
        let phase = self.read_register(id, &register::PHASE)?;
        let phase_value = (phase.value as u8) | PHASE_MULTI_TURN;
        let a = self.write(id, register::LOCK.address, &[0])?.alarms;
        let limits = self.write(id, register::MIN_ANGLE_LIMIT.address, &[0, 0, 0, 0]);
        std::thread::sleep(self.config.eeprom_settle);
        let ph = limits.and_then(|_| self.write(id, register::PHASE.address, &[phase_value]));
        std::thread::sleep(self.config.eeprom_settle);
        let lock = self.write(id, register::LOCK.address, &[1]);
        let ph = ph?;
        let c = lock?.alarms;
        Ok(Reply { servo: id, request: ph.request, value: (), alarms: phase.alarms | a | ph.alarms | c })
    }

    /// SYNC_WRITE of `length` bytes at `address` to each `(id, data)`; no reply (ref §2).
    pub fn sync_write(&mut self, address: u8, length: u8, entries: &[(ServoId, &[u8])]) -> Result<(), BusError> {
        let started = Instant::now();
        let request = Request::at(InstructionCode::SyncWrite, address, length);
        let mut buf = [0u8; MAX_FRAME];
        let n = encode_sync_write(&mut buf, address, length, entries.iter().copied()).map_err(|e| BusError {
            servo: ServoId::BROADCAST,
            request,
            kind: BusErrorKind::Encode(e),
        })?;
        self.tx.clear();
        self.tx.extend_from_slice(&buf[..n]);
        let r = self.send();
        self.stats.record(InstructionCode::SyncWrite, false, started.elapsed(), r.is_ok(), 0);
        r.map_err(|kind| BusError { servo: ServoId::BROADCAST, request, kind })
    }

    /// Appends the SYNC_WRITE of goals to `self.tx` and returns its request.
    fn encode_goals(&mut self, goals: &[(ServoId, Goal)]) -> Result<Request, BusError> {
        let with_acc = goals.iter().any(|(_, g)| g.acceleration.is_some());
        let with_speed = with_acc || goals.iter().any(|(_, g)| g.speed.is_some());
        let (address, length) = match (with_acc, with_speed) {
            (true, _) => (register::ACCELERATION.address, 7u8),
            (false, true) => (register::GOAL_POSITION.address, 6u8),
            _ => (register::GOAL_POSITION.address, 2u8),
        };
        let request = Request::at(InstructionCode::SyncWrite, address, length);
        let mut blocks = [[0u8; 7]; 32];
        if goals.len() > blocks.len() {
            return Err(BusError {
                servo: ServoId::BROADCAST,
                request,
                kind: BusErrorKind::InvalidArgument("more than 32 goals"),
            });
        }
        for ((id, g), block) in goals.iter().zip(blocks.iter_mut()) {
            let enc = |reg: &register::Register, v: i32, out: &mut [u8]| {
                reg.encode(v, out).map_err(|e| BusError { servo: *id, request, kind: BusErrorKind::Encode(e) })
            };
            let mut at = 0;
            if with_acc {
                block[0] = g.acceleration.unwrap_or(0);
                at = 1;
            }
            enc(&register::GOAL_POSITION, g.position, &mut block[at..at + 2])?;
            if with_speed {
                // Goal time (44) stays 0: the SDKs write 0 there (ref §3).
                enc(&register::GOAL_SPEED, g.speed.unwrap_or(0), &mut block[at + 4..at + 6])?;
            }
        }
        let mut buf = [0u8; MAX_FRAME];
        let entries = goals.iter().zip(blocks.iter()).map(|((id, _), b)| (*id, &b[..length as usize]));
        let n = encode_sync_write(&mut buf, address, length, entries).map_err(|e| BusError {
            servo: ServoId::BROADCAST,
            request,
            kind: BusErrorKind::Encode(e),
        })?;
        self.tx.extend_from_slice(&buf[..n]);
        Ok(request)
    }

    /// SYNC_WRITE of goal positions (and speed and acceleration, see [`Goal`]).
    pub fn sync_write_goals(&mut self, goals: &[(ServoId, Goal)]) -> Result<(), BusError> {
        let started = Instant::now();
        self.tx.clear();
        let request = self.encode_goals(goals)?;
        let r = self.send();
        self.stats.record(InstructionCode::SyncWrite, false, started.elapsed(), r.is_ok(), 0);
        r.map_err(|kind| BusError { servo: ServoId::BROADCAST, request, kind })
    }

    /// SYNC_READ of every servo's feedback block, through the one transaction state machine (as
    /// [`Self::control_cycle`] without goals): one retry for servos not heard, then READ for them if
    /// [`BusConfig::sync_read_fallback`] is set (ref §2). Each `status` holds register 65 OR the
    /// reply's status byte.
    pub fn sync_read_feedback<const M: usize>(&mut self, ids: &[ServoId; M]) -> Result<[Feedback; M], BusError> {
        let mut t = Transaction::<M, 128>::new(*ids, self.config.baud, 0);
        self.drive(&mut t, None, false)
    }

    /// One control cycle through the sans-IO transaction `t` (cdpr-servo's one state machine, which
    /// the firmware runs too): the SYNC_WRITE of goal positions and speeds (if any) and the SYNC_READ
    /// of every servo's feedback block in one burst, one retry for servos not heard, and the
    /// stale-reply rule. Deadlines are the bytes' wire time plus [`BusConfig::return_delay`] per
    /// reply and [`BusConfig::latency_margin`]. A servo known to lack SYNC_READ, or one that answers
    /// neither attempt, is read with READ (ref §2) when [`BusConfig::sync_read_fallback`] is on.
    pub fn control_cycle<const M: usize, const B: usize>(
        &mut self,
        t: &mut Transaction<M, B>,
        goals: Option<(&[i32; M], &[i32; M])>,
    ) -> Result<[Feedback; M], BusError> {
        self.drive(t, goals, true)
    }

    /// Drives `t` over the port; `cycle` says which statistics it counts in.
    fn drive<const M: usize, const B: usize>(
        &mut self,
        t: &mut Transaction<M, B>,
        goals: Option<(&[i32; M], &[i32; M])>,
        cycle: bool,
    ) -> Result<[Feedback; M], BusError> {
        let started = Instant::now();
        let request = Request::at(InstructionCode::SyncRead, FEEDBACK_ADDRESS, FEEDBACK_LEN);
        let fail = |kind| BusError { servo: ServoId::BROADCAST, request, kind };
        let margin = self.config.return_delay * M as u32 + self.config.latency_margin;
        t.set_margin_us(margin.as_micros().min(u32::MAX as u128) as u32);
        let now = |since: Instant| since.elapsed().as_micros() as u32;
        let read: [bool; M] = core::array::from_fn(|i| !self.no_sync_read.contains(t.ids()[i]));
        let mut frame = [0u8; MAX_FRAME];
        let n = t.begin_reading(now(started), goals, &read, &mut frame).map_err(|(servo, e)| BusError {
            servo,
            request,
            kind: BusErrorKind::Encode(e),
        })?;
        self.tx.clear();
        self.tx.extend_from_slice(&frame[..n]);
        let retries0 = t.retries;
        let result = (|| {
            self.send().map_err(fail)?;
            loop {
                match t.poll(now(started), &mut frame) {
                    // A failure leaves the servos not heard for the READ fallback below.
                    Step::Done | Step::Failed(_) => break,
                    Step::Send { len } => {
                        self.tx.clear();
                        self.tx.extend_from_slice(&frame[..len]);
                        self.send().map_err(fail)?;
                    }
                    Step::Wait { until_us } => {
                        let left = Duration::from_micros(until_us.wrapping_sub(now(started)) as u64);
                        let k = self
                            .port
                            .read_timeout(&mut self.rx, left.min(Duration::from_millis(100)))
                            .map_err(|e| fail(Self::io_kind(e)))?;
                        t.push(&self.rx[..k]);
                    }
                }
            }
            let mut out = *t.feedback();
            for i in 0..M {
                if t.answered(i) && read[i] {
                    continue;
                }
                let id = t.ids()[i];
                if read[i] && !self.config.sync_read_fallback {
                    let waited = margin;
                    let kind = BusErrorKind::Timeout { waited, retries: 1, last_decode_error: None };
                    return Err(BusError { servo: id, request, kind });
                }
                // Read with READ from now on (ref §2): known to lack SYNC_READ, or silent to it twice.
                let r = self.read_feedback(id)?;
                self.no_sync_read.insert(id);
                self.stats.fallback_reads += 1;
                out[i] = r.value;
                out[i].status = out[i].status | r.alarms;
            }
            Ok(out)
        })();
        let retries = (t.retries - retries0).min(u8::MAX as u32) as u8;
        self.stats.record(InstructionCode::SyncRead, cycle, started.elapsed(), result.is_ok(), retries);
        result
    }
}
