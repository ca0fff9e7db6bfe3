//! One servo-bus transaction per cycle: the goals (SYNC_WRITE) and the feedback (SYNC_READ), through
//! the sans-IO codec of `cdpr-servo`, on the board's half-duplex bus.

use cdpr_core_f32::cycle::Reading;
use cdpr_servo::instruction::{encode_sync_read, encode_sync_write};
use cdpr_servo::packet::MAX_FRAME;
use cdpr_servo::register::{FEEDBACK_ADDRESS, FEEDBACK_LEN, GOAL_POSITION, GOAL_SPEED};
use cdpr_servo::{Feedback, ServoId, SizedStatusDecoder};

use crate::board::Board;

/// Servos on the bus.
pub const SERVOS: usize = 4;

/// Bytes of one goal block: position (42-43), time (44-45, left 0 as the SDKs do), speed (46-47).
const GOAL_BLOCK: usize = 6;
/// A status frame's bytes besides its parameters: FF FF ID LEN ERR .. CHK.
const STATUS_OVERHEAD: usize = 6;
/// How long the reads before a run wait for the servos, µs (see [`ServoBus::transact_patient`]).
pub const FIRST_READ_MARGIN_US: u32 = 250_000;
/// Bit time at the bus's 1 Mbit/s, 10 bits per byte: µs per byte.
const BYTE_US: u32 = 10;

/// Why a transaction failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BusFault {
    /// This servo did not answer, after one retry: nothing came back.
    Silent(ServoId),
    /// Bytes came back but no valid reply from this servo (checksum, framing, or another length).
    Garbled(ServoId),
    /// A goal could not be encoded (out of the register's range): the servo it was for.
    Goal(ServoId),
}

/// Counters of the bus since boot.
#[derive(Debug, Clone, Copy, Default)]
pub struct BusStats {
    /// Transactions.
    pub transactions: u32,
    /// Replies that had to be asked for again.
    pub retries: u32,
    /// Bytes dropped while looking for frames (noise, collisions).
    pub discarded: u32,
}

/// The servo bus: the IDs in cable order and a reply decoder.
pub struct ServoBus {
    ids: [ServoId; SERVOS],
    /// Replies are 21 bytes; 64 hold one and the start of the next (the full 258-byte decoder would
    /// cost the Mega 194 bytes of its 8 KB).
    decoder: SizedStatusDecoder<64>,
    /// Counters.
    pub stats: BusStats,
}

impl ServoBus {
    /// A bus with these servos, cable `i` on `ids[i]`.
    pub fn new(ids: [ServoId; SERVOS]) -> Self {
        ServoBus { ids, decoder: SizedStatusDecoder::new(), stats: BusStats::default() }
    }

    /// The servo IDs.
    pub fn ids(&self) -> &[ServoId; SERVOS] {
        &self.ids
    }

    /// Sends the goals and goal speeds (if any) and reads every servo back, in one burst on the wire:
    /// the servos act on the SYNC_WRITE and answer the SYNC_READ in ID order.
    pub fn transact<B: Board>(
        &mut self,
        board: &mut B,
        goals: Option<(&[i32; SERVOS], &[i32; SERVOS])>,
    ) -> Result<[Reading; SERVOS], BusFault> {
        self.transact_within(board, goals, B::REPLY_MARGIN_US)
    }

    /// [`Self::transact`] for the reads before a run (arming, locating): the servos get
    /// [`FIRST_READ_MARGIN_US`] to answer. Real servos answer in a millisecond; a simulated bus that
    /// was idle for seconds first catches its physics up with the clock.
    pub fn transact_patient<B: Board>(&mut self, board: &mut B) -> Result<[Reading; SERVOS], BusFault> {
        self.transact_within(board, None, FIRST_READ_MARGIN_US)
    }

    fn transact_within<B: Board>(
        &mut self,
        board: &mut B,
        goals: Option<(&[i32; SERVOS], &[i32; SERVOS])>,
        margin_us: u32,
    ) -> Result<[Reading; SERVOS], BusFault> {
        self.stats.transactions = self.stats.transactions.wrapping_add(1);
        let mut frame = [0u8; 2 * 48];
        let mut n = 0;
        if let Some((positions, speeds)) = goals {
            let mut blocks = [[0u8; GOAL_BLOCK]; SERVOS];
            for i in 0..SERVOS {
                let b = &mut blocks[i];
                GOAL_POSITION.encode(positions[i], &mut b[0..2]).map_err(|_| BusFault::Goal(self.ids[i]))?;
                GOAL_SPEED.encode(speeds[i], &mut b[4..6]).map_err(|_| BusFault::Goal(self.ids[i]))?;
            }
            let entries = self.ids.iter().zip(blocks.iter()).map(|(id, b)| (*id, &b[..]));
            n = encode_sync_write(&mut frame, GOAL_POSITION.address, GOAL_BLOCK as u8, entries)
                .map_err(|_| BusFault::Goal(self.ids[0]))?;
        }
        let mut out = [Reading::default(); SERVOS];
        let mut got = [false; SERVOS];
        let sent = goals.map(|(g, _)| *g);
        let mut heard = 0usize;
        for attempt in 0..2 {
            let mut list = [ServoId::BROADCAST; SERVOS];
            let mut k = 0;
            for (id, _) in self.ids.iter().zip(got.iter()).filter(|(_, g)| !**g) {
                list[k] = *id;
                k += 1;
            }
            let m = encode_sync_read(&mut frame[n..], FEEDBACK_ADDRESS, FEEDBACK_LEN, &list[..k])
                .map_err(|_| BusFault::Silent(list[0]))?;
            self.decoder.reset();
            board.bus_send(&frame[..n + m]);
            n = 0;
            let wait = (k * (STATUS_OVERHEAD + Feedback::LEN)) as u32 * BYTE_US + margin_us;
            heard += self.collect(board, wait, sent.as_ref(), &mut out, &mut got);
            if got.iter().all(|g| *g) {
                return Ok(out);
            }
            if attempt == 0 {
                self.stats.retries = self.stats.retries.wrapping_add(1);
            }
        }
        let silent = (0..SERVOS).find(|&i| !got[i]).map_or(self.ids[0], |i| self.ids[i]);
        Err(if heard == 0 { BusFault::Silent(silent) } else { BusFault::Garbled(silent) })
    }

    /// Reads replies until every awaited servo has answered or `wait_us` has passed; returns the bytes
    /// received.
    ///
    /// A reply that reports another goal than the one just sent (`sent`) is taken only if no other
    /// comes: it is most likely a late answer to the previous request (an emulated bus can deliver one
    /// after the next request went out; a real one cannot), and if it is all there is, the supervisor
    /// sees the servo holding another goal, which is then a fault.
    fn collect<B: Board>(
        &mut self,
        board: &mut B,
        wait_us: u32,
        sent: Option<&[i32; SERVOS]>,
        out: &mut [Reading; SERVOS],
        got: &mut [bool; SERVOS],
    ) -> usize {
        let start = board.micros();
        let mut heard = 0;
        let mut fresh = [false; SERVOS];
        loop {
            let mut chunk = [0u8; 16];
            let mut len = 0;
            while len < chunk.len() {
                match board.bus_read() {
                    Some(b) => {
                        chunk[len] = b;
                        len += 1;
                    }
                    None => break,
                }
            }
            heard += len;
            let mut rest = &chunk[..len];
            while !rest.is_empty() {
                let taken = self.decoder.push(rest);
                rest = &rest[taken..];
                while let Some(frame) = self.decoder.poll() {
                    let Ok(packet) = frame else { continue };
                    let Some(i) = self.ids.iter().position(|id| *id == packet.id) else { continue };
                    if let Some(fb) = Feedback::decode(packet.params) {
                        let current = sent.is_none_or(|g| g[i] == fb.goal_position);
                        if current || !got[i] {
                            out[i] = Reading {
                                position: fb.position,
                                speed: fb.speed,
                                load: fb.load,
                                status: fb.status.bits() | packet.error.bits(),
                                goal: fb.goal_position,
                            };
                            got[i] = true;
                            fresh[i] |= current;
                        }
                    }
                }
            }
            if fresh.iter().all(|f| *f) || board.micros().wrapping_sub(start) > wait_us {
                self.stats.discarded = self.decoder.discarded() as u32;
                return heard;
            }
        }
    }
}

// A SYNC_WRITE of four 6-byte blocks plus a SYNC_READ of four IDs fit the frame buffer.
const _: () = assert!(8 + SERVOS * (1 + GOAL_BLOCK) + 8 + SERVOS <= 2 * 48 && 2 * 48 <= MAX_FRAME);
