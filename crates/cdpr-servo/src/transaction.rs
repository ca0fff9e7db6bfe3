//! One control cycle's servo transaction as a sans-IO state machine (`no_std`): the goals out (a
//! SYNC_WRITE of goal position and speed) and every servo's feedback block back (a SYNC_READ), with
//! one retry for the servos not heard, and the stale-reply rule. The host's bus and the firmware both
//! run it; they only move its bytes and give it the time.
//!
//! The caller: [`Transaction::begin`] writes the frame to send; it sends it (driving its RS485
//! direction), then feeds every received byte to [`Transaction::push`] and asks [`Transaction::poll`]
//! with the time what to do: wait (until a deadline), send a retry frame, or take the readings or the
//! failure.
//!
//! The stale-reply rule: Feetech replies carry no sequence number, and a reply that arrives after the
//! next request went out (an emulated bus can deliver one; a real one cannot) would read as this
//! cycle's. A reply that reports another goal than the one just sent is therefore taken only if no
//! other comes from that servo before the deadline; if it is all there is, the cycle's supervisor sees
//! the servo holding another goal, which is a fault of its own after three cycles.

use crate::decoder::SizedStatusDecoder;
use crate::error::EncodeError;
use crate::feedback::Feedback;
use crate::id::ServoId;
use crate::instruction::{encode_sync_read, encode_sync_write};
use crate::packet::OVERHEAD;
use crate::register::{FEEDBACK_ADDRESS, FEEDBACK_LEN, GOAL_POSITION, GOAL_SPEED};
use crate::status::StatusFlags;

/// Bytes of one goal block: position (42-43), time (44-45, left 0 as the SDKs do), speed (46-47).
pub const GOAL_BLOCK: usize = 6;

/// Bytes a cycle's frame needs for `m` servos: the SYNC_WRITE of their goal blocks and the SYNC_READ.
pub const fn frame_len(m: usize) -> usize {
    (OVERHEAD + 2 + m * (1 + GOAL_BLOCK)) + (OVERHEAD + 2 + m)
}

/// Microseconds one byte takes on the wire at `baud` (10 bits per byte), rounded up.
pub const fn byte_us(baud: u32) -> u32 {
    10_000_000_u32.div_ceil(baud)
}

/// What the transaction asks of its caller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// Keep feeding bytes; the transaction gives up at this time (µs, the caller's clock, wrapping).
    Wait {
        /// The deadline.
        until_us: u32,
    },
    /// Send the first `len` bytes of the frame buffer (a SYNC_READ of the servos not heard yet).
    Send {
        /// Bytes to send.
        len: usize,
    },
    /// Every servo answered: the readings are ready.
    Done,
    /// A servo did not answer the retry either.
    Failed(Failure),
}

/// Why a transaction failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Failure {
    /// This servo (the first not heard) sent nothing valid: nothing at all came back from the bus.
    Silent(ServoId),
    /// Bytes came back but no valid reply from this servo (checksum, framing, another length).
    Garbled(ServoId),
}

impl Failure {
    /// The servo.
    pub fn servo(&self) -> ServoId {
        match *self {
            Failure::Silent(id) | Failure::Garbled(id) => id,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Idle,
    Waiting { until: u32, attempt: u8 },
    Done,
    Failed(Failure),
}

/// One cycle's transaction with `M` servos; `B` bytes of reply buffer (a feedback reply is 21 bytes:
/// 64 hold one and the start of the next).
#[derive(Clone)]
pub struct Transaction<const M: usize, const B: usize = 64> {
    ids: [ServoId; M],
    decoder: SizedStatusDecoder<B>,
    sent: Option<[i32; M]>,
    got: [bool; M],
    fresh: [bool; M],
    out: [Feedback; M],
    alarms: StatusFlags,
    heard: usize,
    margin_us: u32,
    byte_us: u32,
    state: State,
    /// Attempts that needed the retry, since the transaction was made.
    pub retries: u32,
    /// Replies taken that reported another goal than the one sent (late answers, seen once each).
    pub stale: u32,
}

impl<const M: usize, const B: usize> Transaction<M, B> {
    /// A transaction with servos `ids` (cable i on `ids[i]`) at `baud`, whose replies may take
    /// `margin_us` beyond their bytes' time (the servos' return delay plus the adapter's latency).
    pub fn new(ids: [ServoId; M], baud: u32, margin_us: u32) -> Self {
        Transaction {
            ids,
            decoder: SizedStatusDecoder::new(),
            sent: None,
            got: [false; M],
            fresh: [false; M],
            out: [Feedback::default(); M],
            alarms: StatusFlags::NONE,
            heard: 0,
            margin_us,
            byte_us: byte_us(baud.max(1)),
            state: State::Idle,
            retries: 0,
            stale: 0,
        }
    }

    /// The servo IDs.
    pub fn ids(&self) -> &[ServoId; M] {
        &self.ids
    }

    /// Sets how long replies may take beyond their bytes' time, µs.
    pub fn set_margin_us(&mut self, margin_us: u32) {
        self.margin_us = margin_us;
    }

    /// Starts a cycle at `now_us`: writes into `frame` the SYNC_WRITE of `goals` (positions and goal
    /// speeds, if any) followed by the SYNC_READ of every servo's feedback block; returns its length.
    /// Errors: a goal out of its register's range (the servo it was for), or a frame too short.
    pub fn begin(
        &mut self,
        now_us: u32,
        goals: Option<(&[i32; M], &[i32; M])>,
        frame: &mut [u8],
    ) -> Result<usize, (ServoId, EncodeError)> {
        self.begin_reading(now_us, goals, &[true; M], frame)
    }

    /// [`Transaction::begin`] with only the servos marked in `read` in the SYNC_READ: the others'
    /// feedback is the caller's to get (a servo known not to answer SYNC_READ is read with READ).
    pub fn begin_reading(
        &mut self,
        now_us: u32,
        goals: Option<(&[i32; M], &[i32; M])>,
        read: &[bool; M],
        frame: &mut [u8],
    ) -> Result<usize, (ServoId, EncodeError)> {
        let mut n = 0;
        if let Some((positions, speeds)) = goals {
            let mut blocks = [[0u8; GOAL_BLOCK]; M];
            for i in 0..M {
                let b = &mut blocks[i];
                GOAL_POSITION.encode(positions[i], &mut b[0..2]).map_err(|e| (self.ids[i], e))?;
                GOAL_SPEED.encode(speeds[i], &mut b[4..6]).map_err(|e| (self.ids[i], e))?;
            }
            let entries = self.ids.iter().zip(blocks.iter()).map(|(id, b)| (*id, &b[..]));
            n = encode_sync_write(frame, GOAL_POSITION.address, GOAL_BLOCK as u8, entries)
                .map_err(|e| (self.ids[0], e))?;
        }
        self.sent = goals.map(|(g, _)| *g);
        // The servos not read here count as answered: the caller reads them.
        self.got = read.map(|r| !r);
        self.fresh = self.got;
        self.alarms = StatusFlags::NONE;
        self.heard = 0;
        let mut list = [ServoId::BROADCAST; M];
        let mut k = 0;
        for (id, _) in self.ids.iter().zip(read.iter()).filter(|(_, r)| **r) {
            list[k] = *id;
            k += 1;
        }
        self.decoder.reset();
        if k == 0 {
            // Nothing to read: the SYNC_WRITE alone.
            self.state = State::Done;
            return Ok(n);
        }
        let m = encode_sync_read(&mut frame[n..], FEEDBACK_ADDRESS, FEEDBACK_LEN, &list[..k])
            .map_err(|e| (self.ids[0], e))?;
        self.state = State::Waiting { until: self.deadline(now_us, n + m, k), attempt: 0 };
        Ok(n + m)
    }

    /// Whether servo `i` answered (after [`Step::Done`] or [`Step::Failed`]).
    pub fn answered(&self, i: usize) -> bool {
        self.got.get(i).copied().unwrap_or(false)
    }

    /// When the replies to a frame of `sent` bytes from `replies` servos are due at the latest.
    fn deadline(&self, now_us: u32, sent: usize, replies: usize) -> u32 {
        let bytes = sent + replies * (OVERHEAD + Feedback::LEN);
        now_us.wrapping_add(bytes as u32 * self.byte_us).wrapping_add(self.margin_us)
    }

    /// Bytes received from the bus (any amount, any time).
    pub fn push(&mut self, mut bytes: &[u8]) {
        if !matches!(self.state, State::Waiting { .. }) {
            return;
        }
        self.heard += bytes.len();
        while !bytes.is_empty() {
            let taken = self.decoder.push(bytes);
            bytes = &bytes[taken..];
            while let Some(frame) = self.decoder.poll() {
                let Ok(packet) = frame else { continue };
                let Some(i) = self.ids.iter().position(|id| *id == packet.id) else { continue };
                let Some(mut fb) = Feedback::decode(packet.params) else { continue };
                let current = self.sent.is_none_or(|g| g[i] == fb.goal_position);
                // A reply reporting another goal than the one just sent is taken only if none came yet
                // (the stale-reply rule, see the module's doc).
                if current || !self.got[i] {
                    fb.status = fb.status | packet.error;
                    if !current {
                        self.stale += 1;
                    }
                    self.alarms = self.alarms | packet.error;
                    self.out[i] = fb;
                    self.got[i] = true;
                    self.fresh[i] |= current;
                }
            }
            if taken == 0 {
                break;
            }
        }
    }

    /// What to do at `now_us`; a retry's frame is written into `frame`.
    pub fn poll(&mut self, now_us: u32, frame: &mut [u8]) -> Step {
        match self.state {
            State::Idle => Step::Done,
            State::Done => Step::Done,
            State::Failed(f) => Step::Failed(f),
            State::Waiting { until, attempt } => {
                if self.fresh.iter().all(|f| *f) {
                    self.state = State::Done;
                    return Step::Done;
                }
                // Wrapping clocks: past the deadline once the difference is "negative".
                if (now_us.wrapping_sub(until) as i32) < 0 {
                    return Step::Wait { until_us: until };
                }
                if self.decoder.abandon_partial() {
                    // A false header left by garbage may hide a whole reply behind it.
                    self.push(&[]);
                    return self.poll(now_us, frame);
                }
                if self.got.iter().all(|g| *g) {
                    self.state = State::Done;
                    return Step::Done;
                }
                if attempt == 0 {
                    // One retry: a SYNC_READ of the servos not heard yet (the goals went out once).
                    self.retries = self.retries.wrapping_add(1);
                    let mut list = [ServoId::BROADCAST; M];
                    let mut k = 0;
                    for (id, _) in self.ids.iter().zip(self.got.iter()).filter(|(_, g)| !**g) {
                        list[k] = *id;
                        k += 1;
                    }
                    return match encode_sync_read(frame, FEEDBACK_ADDRESS, FEEDBACK_LEN, &list[..k]) {
                        Ok(len) => {
                            self.decoder.reset();
                            // What the retry hears is from the servos it asks: silent or garbled is theirs.
                            self.heard = 0;
                            self.state = State::Waiting { until: self.deadline(now_us, len, k), attempt: 1 };
                            Step::Send { len }
                        }
                        Err(_) => self.fail(),
                    };
                }
                self.fail()
            }
        }
    }

    fn fail(&mut self) -> Step {
        let silent = (0..M).find(|&i| !self.got[i]).map_or(self.ids[0], |i| self.ids[i]);
        let f = if self.heard == 0 { Failure::Silent(silent) } else { Failure::Garbled(silent) };
        self.state = State::Failed(f);
        Step::Failed(f)
    }

    /// The feedback of every servo, each with its reply's alarm bits in `status` (after [`Step::Done`]).
    pub fn feedback(&self) -> &[Feedback; M] {
        &self.out
    }

    /// The alarm bits any reply of the cycle carried.
    pub fn alarms(&self) -> StatusFlags {
        self.alarms
    }

    /// Whether servo `i`'s reply reported the goal just sent (false: a stale one was all it sent).
    pub fn fresh(&self, i: usize) -> bool {
        self.fresh.get(i).copied().unwrap_or(false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decoder::InstructionDecoder;
    use crate::instruction::Instruction;
    use crate::packet::MAX_FRAME;

    fn ids() -> [ServoId; 4] {
        ServoId::of_cables::<4>()
    }

    /// A feedback-block reply of servo `id` at position `p` reporting goal `goal`.
    fn reply(id: ServoId, p: i32, goal: i32, buf: &mut [u8]) -> usize {
        let fb = Feedback { position: p, goal_position: goal, ..Feedback::default() };
        crate::packet::encode_status(buf, id, StatusFlags::NONE, &fb.encode()).unwrap()
    }

    /// The instruction codes and (SYNC_READ) ID lists of the frames in `bytes`, as a servo reads them.
    fn frames(bytes: &[u8]) -> std::vec::Vec<(u8, std::vec::Vec<u8>)> {
        let mut d = InstructionDecoder::new();
        let mut out = std::vec::Vec::new();
        let mut rest = bytes;
        while !rest.is_empty() {
            let n = d.push(rest);
            rest = &rest[n..];
            while let Some(Ok(p)) = d.poll() {
                let ids = match Instruction::parse(&p) {
                    Ok(Instruction::SyncRead { ids, .. }) => ids.to_vec(),
                    _ => std::vec::Vec::new(),
                };
                out.push((p.instruction, ids));
            }
            if n == 0 {
                break;
            }
        }
        out
    }

    #[test]
    fn the_frame_is_the_sync_write_then_the_sync_read_and_replies_complete_it() {
        let mut t = Transaction::<4>::new(ids(), 1_000_000, 500);
        let mut frame = [0u8; MAX_FRAME];
        let goals = [100, 200, 300, 400];
        let n = t.begin(0, Some((&goals, &[5; 4])), &mut frame).unwrap();
        assert_eq!(n, frame_len(4));
        // A SYNC_WRITE (0x83) then a SYNC_READ (0x82) of servos 1-4, as the servos read them.
        assert_eq!(frames(&frame[..n]), [(0x83, vec![]), (0x82, vec![1, 2, 3, 4])]);
        // The replies are due after 132 bytes at 10 us each plus the 500 us margin; 2 us on, wait.
        assert_eq!(t.poll(2, &mut frame), Step::Wait { until_us: (n + 4 * 21) as u32 * 10 + 500 });
        let mut buf = [0u8; 64];
        for (i, id) in ids().iter().enumerate() {
            let k = reply(*id, 1000 + i as i32, goals[i], &mut buf);
            t.push(&buf[..k]);
        }
        assert_eq!(t.poll(3, &mut frame), Step::Done);
        assert_eq!(t.feedback()[2].position, 1002);
        assert_eq!(t.stale, 0);
    }

    #[test]
    fn a_stale_reply_is_taken_only_if_no_fresh_one_comes() {
        let mut t = Transaction::<4>::new(ids(), 1_000_000, 500);
        let mut frame = [0u8; MAX_FRAME];
        let goals = [100, 200, 300, 400];
        t.begin(0, Some((&goals, &[0; 4])), &mut frame).unwrap();
        let mut buf = [0u8; 64];
        // Servo 2 first sends last cycle's reply (goal 150), then this cycle's: the fresh one wins.
        for (id, p, g) in [(1u8, 1, 100), (2, 7, 150), (2, 2, 200), (3, 3, 300), (4, 4, 400)] {
            let k = reply(ServoId::new(id).unwrap(), p, g, &mut buf);
            t.push(&buf[..k]);
        }
        assert_eq!(t.poll(10, &mut frame), Step::Done);
        assert_eq!(t.feedback()[1].position, 2);
        // Another cycle where servo 3 only ever sends a stale reply: taken at the deadline, flagged.
        t.begin(0, Some((&goals, &[0; 4])), &mut frame).unwrap();
        for (id, p, g) in [(1u8, 1, 100), (2, 2, 200), (3, 9, 299), (4, 4, 400)] {
            let k = reply(ServoId::new(id).unwrap(), p, g, &mut buf);
            t.push(&buf[..k]);
        }
        assert!(matches!(t.poll(10, &mut frame), Step::Wait { .. }), "waits for a fresh reply");
        assert_eq!(t.poll(1_000_000, &mut frame), Step::Done);
        assert_eq!(t.feedback()[2].goal_position, 299);
        assert!(!t.fresh(2) && t.fresh(1));
    }

    #[test]
    fn a_silent_servo_gets_one_retry_then_fails_by_name() {
        let mut t = Transaction::<4>::new(ids(), 1_000_000, 500);
        let mut frame = [0u8; MAX_FRAME];
        let goals = [100, 200, 300, 400];
        t.begin(0, Some((&goals, &[0; 4])), &mut frame).unwrap();
        let mut buf = [0u8; 64];
        for (id, g) in [(1u8, 100), (2, 200), (4, 400)] {
            let k = reply(ServoId::new(id).unwrap(), 0, g, &mut buf);
            t.push(&buf[..k]);
        }
        // At the deadline: a SYNC_READ of servo 3 alone.
        let Step::Send { len } = t.poll(1_000_000, &mut frame) else { panic!("a retry") };
        assert_eq!(frames(&frame[..len]), [(0x82, vec![3])]);
        assert_eq!(t.retries, 1);
        // It stays silent through the retry: the transaction names it, silent (the others' bytes came
        // before the retry, which asked servo 3 alone).
        assert_eq!(t.poll(3_000_000, &mut frame), Step::Failed(Failure::Silent(ServoId::new(3).unwrap())));
        assert!(t.answered(0) && !t.answered(2));
        // A bus that sends nothing at all is silent.
        t.begin(0, None, &mut frame).unwrap();
        assert!(matches!(t.poll(1_000_000, &mut frame), Step::Send { .. }));
        assert_eq!(t.poll(2_000_000, &mut frame), Step::Failed(Failure::Silent(ServoId::new(1).unwrap())));
    }

    #[test]
    fn deadlines_survive_the_microsecond_clock_wrapping() {
        let mut t = Transaction::<4>::new(ids(), 1_000_000, 500);
        let mut frame = [0u8; MAX_FRAME];
        let start = u32::MAX - 100;
        t.begin(start, None, &mut frame).unwrap();
        // 100 us later the clock has wrapped; the deadline (over 1 ms on) is still ahead.
        assert!(matches!(t.poll(start.wrapping_add(200), &mut frame), Step::Wait { .. }));
        assert!(matches!(t.poll(start.wrapping_add(1_000_000), &mut frame), Step::Send { .. }));
    }
}
