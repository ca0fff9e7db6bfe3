//! Incremental frame decoders: bytes in, packets or errors out, resynchronising after garbage (ref §1
//! receiver rules). [`StatusDecoder`] is the client side, [`InstructionDecoder`] the device side.

use crate::checksum::checksum;
use crate::error::DecodeError;
use crate::id::ServoId;
use crate::packet::{InstructionPacket, MAX_FRAME, MAX_LEN, StatusPacket};
use crate::status::StatusFlags;

#[derive(Clone, Copy, PartialEq, Eq)]
enum Side {
    Status,
    Instruction,
}

/// A frame found in the buffer: (id, byte4, params range end).
struct Found {
    id: u8,
    byte4: u8,
    size: usize,
}

/// The shared byte-scanning state machine.
#[derive(Clone)]
struct FrameDecoder<const N: usize> {
    buf: [u8; N],
    len: usize,
    /// Bytes to drop at the next poll: the frame or byte handed out by the previous poll.
    pending_drop: usize,
    max_len: u8,
    side: Side,
    discarded: u64,
}

impl<const N: usize> FrameDecoder<N> {
    const fn new(side: Side) -> Self {
        // A frame is LEN + 4 bytes: a smaller buffer takes only the frames that fit it.
        let fit = if N >= MAX_FRAME {
            MAX_LEN
        } else if N > 6 {
            (N - 4) as u8
        } else {
            2
        };
        FrameDecoder { buf: [0; N], len: 0, pending_drop: 0, max_len: fit, side, discarded: 0 }
    }

    fn drop_front(&mut self, n: usize) {
        let n = n.min(self.len);
        self.buf.copy_within(n..self.len, 0);
        self.len -= n;
    }

    fn push(&mut self, bytes: &[u8]) -> usize {
        let drop = core::mem::take(&mut self.pending_drop);
        self.drop_front(drop);
        let n = bytes.len().min(N - self.len);
        self.buf[self.len..self.len + n].copy_from_slice(&bytes[..n]);
        self.len += n;
        n
    }

    /// Finds the next frame or error. On `Some(Ok)` the frame occupies `buf[..size]` until the next call.
    fn poll(&mut self) -> Option<Result<Found, DecodeError>> {
        let drop = core::mem::take(&mut self.pending_drop);
        self.drop_front(drop);
        loop {
            // Rule 1: scan for FF FF; an FF after FF FF means we are one byte early (0xFF is no ID).
            let skip = match self.len {
                0 => return None,
                1 => usize::from(self.buf[0] != 0xFF),
                _ if self.buf[0] != 0xFF || self.buf[1] != 0xFF => 1,
                _ if self.len >= 3 && self.buf[2] == 0xFF => 1,
                _ => 0,
            };
            if skip > 0 {
                self.discarded += skip as u64;
                self.drop_front(skip);
                continue;
            }
            if self.len < 4 {
                return None;
            }
            let id = self.buf[2];
            let len = self.buf[3];
            // From here on a rejected frame drops only its first byte, so a real frame starting inside
            // it is still found (rule 5).
            let err = if self.side == Side::Status && id > ServoId::MAX_UNICAST {
                Some(DecodeError::BadId { id }) // rule 2
            } else if len < 2 || len > self.max_len {
                Some(DecodeError::BadLength { len, max: self.max_len }) // rule 3
            } else {
                None
            };
            if let Some(e) = err {
                self.pending_drop = 1;
                self.discarded += 1;
                return Some(Err(e));
            }
            if self.len < 5 {
                return None;
            }
            let byte4 = self.buf[4];
            if self.side == Side::Status && byte4 > 0x7F {
                self.pending_drop = 1;
                self.discarded += 1;
                return Some(Err(DecodeError::BadStatusByte { error: byte4 })); // rule 4
            }
            let size = len as usize + 4;
            if self.len < size {
                return None;
            }
            let expected = checksum(&self.buf[2..size - 1]);
            let actual = self.buf[size - 1];
            if expected != actual {
                self.pending_drop = 1;
                self.discarded += 1;
                return Some(Err(DecodeError::Checksum { expected, actual }));
            }
            self.pending_drop = size;
            return Some(Ok(Found { id, byte4, size }));
        }
    }

    fn params(&self, f: &Found) -> &[u8] {
        &self.buf[5..f.size - 1]
    }

    /// Gives up on a buffered incomplete frame by dropping its first byte, so a frame hidden behind a
    /// false header (garbage whose LEN promised more bytes than ever came) can still be found.
    fn abandon_partial(&mut self) -> bool {
        let drop = core::mem::take(&mut self.pending_drop);
        self.drop_front(drop);
        if self.len == 0 {
            return false;
        }
        self.drop_front(1);
        self.discarded += 1;
        true
    }

    fn reset(&mut self) {
        self.len = 0;
        self.pending_drop = 0;
    }
}

macro_rules! decoder_common {
    () => {
        /// Appends as many of `bytes` as fit and returns how many were taken; call [`Self::poll`] until it
        /// returns `None`, then push the rest. The buffer always has room for a frame after polling.
        pub fn push(&mut self, bytes: &[u8]) -> usize {
            self.0.push(bytes)
        }

        /// Lowers the LEN bound (default 250, ref §1 rule 3). Values below 2 are raised to 2, values
        /// above what the buffer holds are lowered to it.
        pub fn set_max_len(&mut self, max_len: u8) {
            let fit = self.0.buf.len().saturating_sub(4).min(MAX_LEN as usize) as u8;
            self.0.max_len = max_len.max(2).min(fit.max(2));
        }

        /// Bytes discarded so far while resynchronising (garbage and rejected frame starts).
        pub fn discarded(&self) -> u64 {
            self.0.discarded
        }

        /// Bytes buffered but not yet part of a complete frame.
        pub fn buffered(&self) -> usize {
            self.0.len - self.0.pending_drop.min(self.0.len)
        }

        /// At the end of input (a deadline): drops the first byte of an incomplete buffered frame and
        /// returns true if there was one; poll again afterwards. Repeat until it returns false to find
        /// frames that a false header in garbage was hiding.
        pub fn abandon_partial(&mut self) -> bool {
            self.0.abandon_partial()
        }

        /// Forgets all buffered bytes (stale input, ref §1 rule 7).
        pub fn reset(&mut self) {
            self.0.reset();
        }
    };
}

/// Client-side decoder of status (reply) frames, buffering up to `N` bytes: [`StatusDecoder`] holds any
/// frame; a smaller buffer (a microcontroller reading feedback replies of 21 bytes) takes frames of up
/// to `N` bytes and rejects longer ones as it would a LEN above the bound.
#[derive(Clone)]
pub struct SizedStatusDecoder<const N: usize>(FrameDecoder<N>);

/// The status decoder for any frame (LEN up to 250).
pub type StatusDecoder = SizedStatusDecoder<MAX_FRAME>;

impl<const N: usize> Default for SizedStatusDecoder<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> SizedStatusDecoder<N> {
    /// A decoder with the LEN bound of 250, or what fits `N` bytes.
    pub const fn new() -> Self {
        SizedStatusDecoder(FrameDecoder::new(Side::Status))
    }

    decoder_common!();

    /// The next status frame, rejected frame, or `None` when more bytes are needed.
    pub fn poll(&mut self) -> Option<Result<StatusPacket<'_>, DecodeError>> {
        match self.0.poll()? {
            Err(e) => Some(Err(e)),
            Ok(f) => {
                // Invariant from `poll`: status IDs are ≤ 0xFD here, so `unicast` is `Some`.
                let id = ServoId::unicast(f.id)?;
                Some(Ok(StatusPacket { id, error: StatusFlags::from_bits(f.byte4), params: self.0.params(&f) }))
            }
        }
    }
}

/// Device-side decoder of instruction frames (the virtual servo uses it).
#[derive(Clone)]
pub struct InstructionDecoder(FrameDecoder<MAX_FRAME>);

impl Default for InstructionDecoder {
    fn default() -> Self {
        Self::new()
    }
}

impl InstructionDecoder {
    /// A decoder with the default LEN bound of 250.
    pub const fn new() -> Self {
        InstructionDecoder(FrameDecoder::new(Side::Instruction))
    }

    decoder_common!();

    /// The next instruction frame, rejected frame, or `None` when more bytes are needed.
    pub fn poll(&mut self) -> Option<Result<InstructionPacket<'_>, DecodeError>> {
        match self.0.poll()? {
            Err(e) => Some(Err(e)),
            Ok(f) => {
                // Invariant: the scanner never accepts 0xFF as an ID byte.
                let id = ServoId::new(f.id)?;
                Some(Ok(InstructionPacket { id, instruction: f.byte4, params: self.0.params(&f) }))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec;

    fn statuses(bytes: &[u8]) -> (u32, u32) {
        let mut d = StatusDecoder::new();
        let (mut ok, mut err) = (0, 0);
        let mut rest = bytes;
        loop {
            let n = d.push(rest);
            rest = &rest[n..];
            while let Some(r) = d.poll() {
                if r.is_ok() { ok += 1 } else { err += 1 }
            }
            if rest.is_empty() {
                return (ok, err);
            }
        }
    }

    #[test]
    fn garbage_then_frame_resyncs() {
        let (ok, _) = statuses(&[0x00, 0xFF, 0x12, 0xFF, 0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC]);
        assert_eq!(ok, 1);
    }

    #[test]
    fn corrupted_frame_is_an_error_and_the_next_frame_is_found() {
        let mut bytes = vec![0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFD]; // checksum off by one
        bytes.extend_from_slice(&[0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC]);
        assert_eq!(statuses(&bytes), (1, 1));
    }

    #[test]
    fn frame_hidden_inside_a_bad_length_is_found() {
        // LEN 0xFB exceeds 250; the real frame right after must still decode (rule 5 resync).
        let mut bytes = vec![0xFF, 0xFF, 0x01, 0xFB];
        bytes.extend_from_slice(&[0xFF, 0xFF, 0x02, 0x02, 0x00, 0xFB]);
        assert_eq!(statuses(&bytes), (1, 1));
    }

    #[test]
    fn status_with_bit7_or_broadcast_id_is_rejected() {
        assert_eq!(statuses(&[0xFF, 0xFF, 0x01, 0x02, 0x80, 0x7C]).0, 0);
        assert_eq!(statuses(&[0xFF, 0xFF, 0xFE, 0x02, 0x00, 0xFF]).0, 0);
    }

    #[test]
    fn instruction_decoder_accepts_broadcast() {
        let mut d = InstructionDecoder::new();
        d.push(&[0xFF, 0xFF, 0xFE, 0x02, 0x05, 0xFA]);
        let p = d.poll().and_then(Result::ok).map(|p| (p.id, p.instruction));
        assert_eq!(p, Some((ServoId::BROADCAST, 0x05)));
    }

    #[test]
    fn a_small_decoder_takes_feedback_replies_and_refuses_longer_frames() {
        // A feedback reply: FF FF ID LEN=17 ERR, 15 bytes, checksum: 21 bytes, fits a 32-byte buffer.
        let mut reply = vec![0xFF, 0xFF, 0x01, 17, 0x00];
        reply.extend_from_slice(&[0x10; 15]);
        let sum: u32 = reply[2..].iter().map(|&b| b as u32).sum();
        reply.push(!(sum as u8));
        let mut d = SizedStatusDecoder::<32>::new();
        assert_eq!(d.push(&reply), reply.len());
        assert!(matches!(d.poll(), Some(Ok(p)) if p.params.len() == 15));
        // LEN 40 needs 44 bytes, more than the buffer: rejected like a LEN above the bound, and the
        // decoder finds the next frame that fits.
        let mut long = vec![0xFF, 0xFF, 0x01, 40, 0x00];
        long.extend_from_slice(&[0x00; 10]);
        let mut d = SizedStatusDecoder::<32>::new();
        d.push(&long);
        while let Some(r) = d.poll() {
            assert!(r.is_err(), "a frame longer than the buffer is never handed out");
        }
        d.push(&reply);
        let mut found = false;
        while let Some(r) = d.poll() {
            found |= r.is_ok();
        }
        assert!(found, "the reply after the long header decodes");
    }
}
