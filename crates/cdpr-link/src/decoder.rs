//! The receiving side: bytes in, one `Result<message, FrameError>` per 0x00-terminated frame out.
//!
//! The decoder buffers the COBS bytes of one frame (up to `N`), and at the delimiter decodes COBS in
//! place, checks the CRC and deserializes. It never allocates and never panics; after any error it is
//! ready for the next frame, so a receiver that joins a stream mid-frame, or a line that drops or
//! corrupts bytes, loses at most the frame concerned. Empty frames (0x00 0x00) are skipped silently,
//! so a sender may start with a 0x00 to flush a partial frame out of the receiver.

use core::marker::PhantomData;

use crate::checksum::{CRC_LEN, crc16};
use crate::error::{FrameError, MessageError};
use crate::frame::MAX_FRAME;
use crate::message::{Message, ToFirmware, ToHost};

/// The firmware's decoder (it receives [`ToFirmware`]), sized for the largest frame.
pub type FirmwareDecoder = Decoder<ToFirmware, MAX_FRAME>;
/// The host's decoder (it receives [`ToHost`]), sized for the largest frame.
pub type HostDecoder = Decoder<ToHost, MAX_FRAME>;

/// A frame decoder for messages `M`, buffering up to `N` bytes between delimiters (N + 2 bytes of
/// RAM with a 16-bit `usize`).
pub struct Decoder<M: Message, const N: usize = MAX_FRAME> {
    buf: [u8; N],
    len: usize,
    /// Dropping bytes until the next delimiter (the frame outgrew the buffer).
    discarding: bool,
    _message: PhantomData<fn() -> M>,
}

impl<M: Message, const N: usize> Default for Decoder<M, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<M: Message, const N: usize> Decoder<M, N> {
    /// An empty decoder.
    pub const fn new() -> Self {
        Decoder { buf: [0; N], len: 0, discarding: false, _message: PhantomData }
    }

    /// Bytes of an unfinished frame held.
    pub fn buffered(&self) -> usize {
        self.len
    }

    /// Forgets any unfinished frame (e.g. after a serial port error).
    pub fn reset(&mut self) {
        self.len = 0;
        self.discarding = false;
    }

    /// Takes one byte; returns a result when the byte ends a frame, or when it makes a frame overlong.
    pub fn push(&mut self, byte: u8) -> Option<Result<M, FrameError>> {
        if byte == 0 {
            let len = core::mem::take(&mut self.len);
            if core::mem::take(&mut self.discarding) || len == 0 {
                return None;
            }
            return Some(self.decode(len));
        }
        if self.discarding {
            return None;
        }
        match self.buf.get_mut(self.len) {
            Some(slot) => {
                *slot = byte;
                self.len += 1;
                None
            }
            None => {
                self.len = 0;
                self.discarding = true;
                Some(Err(FrameError::Overlong { capacity: N }))
            }
        }
    }

    /// Takes bytes from the front of `bytes` up to and including the first one that yields a result,
    /// and advances `bytes` past them; `None` once all of `bytes` is taken without a result.
    pub fn push_slice(&mut self, bytes: &mut &[u8]) -> Option<Result<M, FrameError>> {
        while let Some((&b, rest)) = bytes.split_first() {
            *bytes = rest;
            if let Some(r) = self.push(b) {
                return Some(r);
            }
        }
        None
    }

    /// Feeds all of `bytes`; the iterator yields each result as its frame ends. Bytes after the last
    /// delimiter stay buffered for the next call. Dropping the iterator early leaves the rest untaken.
    pub fn feed<'d, 'b>(&'d mut self, bytes: &'b [u8]) -> Feed<'d, 'b, M, N> {
        Feed { decoder: self, bytes }
    }

    fn decode(&mut self, len: usize) -> Result<M, FrameError> {
        // The buffer holds no zero byte (zeros end frames), so COBS decodes in place.
        let frame = &mut self.buf[..len];
        let n = cobs::decode_in_place(frame).map_err(|_| FrameError::Cobs)?;
        let decoded = frame.get(..n).ok_or(FrameError::Cobs)?;
        if n < 1 + CRC_LEN {
            return Err(FrameError::TooShort { len: n });
        }
        let (body, tail) = decoded.split_at(n - CRC_LEN);
        let received = u16::from_le_bytes([tail[0], tail[1]]);
        let computed = crc16(body);
        if computed != received {
            return Err(FrameError::Crc { computed, received });
        }
        match postcard::take_from_bytes::<M>(body) {
            Ok((msg, [])) => Ok(msg),
            Ok((_, rest)) => Err(FrameError::Message(MessageError::TrailingBytes { count: rest.len().min(255) as u8 })),
            Err(postcard::Error::DeserializeUnexpectedEnd) => Err(FrameError::Message(MessageError::Truncated)),
            Err(_) => Err(FrameError::Message(MessageError::Invalid)),
        }
    }
}

/// The results of [`Decoder::feed`].
pub struct Feed<'d, 'b, M: Message, const N: usize> {
    decoder: &'d mut Decoder<M, N>,
    bytes: &'b [u8],
}

impl<M: Message, const N: usize> Iterator for Feed<'_, '_, M, N> {
    type Item = Result<M, FrameError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.decoder.push_slice(&mut self.bytes)
    }
}
