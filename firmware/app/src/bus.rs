//! One servo-bus transaction per cycle on the board's half-duplex bus: the goals (SYNC_WRITE) and the
//! feedback (SYNC_READ) through cdpr-servo's transaction state machine (the one the host's bus runs
//! too, with its retry and its stale-reply rule); this module only moves its bytes.

use cdpr_core_f32::cycle::Reading;
use cdpr_servo::ServoId;
use cdpr_servo::transaction::{Failure, Step, Transaction, frame_len};

use crate::board::Board;

/// Servos on the bus.
pub const SERVOS: usize = 4;

/// How long the reads before a run wait for the servos, µs (see [`ServoBus::transact_patient`]).
pub const FIRST_READ_MARGIN_US: u32 = 250_000;
/// The bus's rate, bit/s.
const BAUD: u32 = 1_000_000;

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

/// The servo bus: the transaction of the servos in cable order.
pub struct ServoBus {
    /// Replies are 21 bytes; 64 hold one and the start of the next (the full 258-byte decoder would
    /// cost the Mega 194 bytes of its 8 KB).
    t: Transaction<SERVOS, 64>,
    /// Bytes the bus's receiver lost or got damaged since boot (wraps).
    lost: u32,
}

impl ServoBus {
    /// A bus with these servos, cable `i` on `ids[i]`.
    pub fn new(ids: [ServoId; SERVOS]) -> Self {
        ServoBus { t: Transaction::new(ids, BAUD, 0), lost: 0 }
    }

    /// The servo IDs.
    pub fn ids(&self) -> &[ServoId; SERVOS] {
        self.t.ids()
    }

    /// Bytes the bus's receiver lost or got damaged since boot (wraps): a reply they damaged fails
    /// its checksum, and the transaction retries or fails as it would on a silent servo.
    pub fn lost(&self) -> u32 {
        self.lost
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
        self.t.set_margin_us(margin_us);
        let mut frame = [0u8; frame_len(SERVOS)];
        let n = self.t.begin(board.micros(), goals, &mut frame).map_err(|(id, _)| BusFault::Goal(id))?;
        board.bus_send(&frame[..n]);
        loop {
            let mut chunk = [0u8; 16];
            let mut len = 0;
            while len < chunk.len() {
                match board.bus_read() {
                    Ok(Some(b)) => {
                        chunk[len] = b;
                        len += 1;
                    }
                    Ok(None) => break,
                    Err(lost) => self.lost = self.lost.wrapping_add(lost.bytes),
                }
            }
            self.t.push(&chunk[..len]);
            match self.t.poll(board.micros(), &mut frame) {
                Step::Wait { .. } => {}
                Step::Send { len } => board.bus_send(&frame[..len]),
                Step::Done => {
                    return Ok(self.t.feedback().map(|fb| Reading {
                        position: fb.position,
                        speed: fb.speed,
                        load: fb.load,
                        status: fb.status.bits(),
                        goal: fb.goal_position,
                    }));
                }
                Step::Failed(Failure::Silent(id)) => return Err(BusFault::Silent(id)),
                Step::Failed(Failure::Garbled(id)) => return Err(BusFault::Garbled(id)),
            }
        }
    }
}

// A SYNC_WRITE of four 6-byte blocks plus a SYNC_READ of four IDs fit the frame buffer.
const _: () = assert!(frame_len(SERVOS) <= cdpr_servo::packet::MAX_FRAME);
