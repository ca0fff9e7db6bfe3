//! Encoding one message into one frame: `COBS(postcard(message) ++ crc16_le) ++ 0x00`.
//!
//! The message is serialized straight into the caller's buffer through a postcard flavor that feeds
//! each byte to the CRC and to a streaming COBS encoder, so encoding needs no scratch buffer (on the
//! ATmega2560 every byte of stack counts).

use cobs::{EncoderState, PushResult};
use postcard::ser_flavors::Flavor;

use crate::checksum::{CRC_LEN, Crc16};
use crate::error::EncodeError;
use crate::message::Message;

/// Longest frame on the wire, delimiter included, of any message in either direction (the test
/// `largest_frames_fit` pins it). The firmware's receive buffer is sized for it: 160 bytes holds the
/// largest host message (the cycle's configuration with the platform's mass, inertia, centre of mass
/// and gravity, 150 B) and the telemetry with the measured and commanded steps and both tension
/// vectors (156 B at the longest varints).
pub const MAX_FRAME: usize = 160;

/// Bytes of a frame carrying `payload` postcard bytes, at most: COBS adds one byte per 254 (and one at
/// the start), plus the CRC and the delimiter.
pub const fn max_frame_len(payload: usize) -> usize {
    let n = payload + CRC_LEN;
    n + n / 254 + 1 + 1
}

/// Encodes `msg` as one complete frame (trailing 0x00 included) at the start of `buf`, and returns it.
/// A buffer of [`MAX_FRAME`] bytes always suffices.
pub fn encode<'b, M: Message>(msg: &M, buf: &'b mut [u8]) -> Result<&'b [u8], EncodeError> {
    // No second, counting pass for the exact size on failure: it would cost the Mega flash for a path
    // that a MAX_FRAME buffer never takes.
    let too_small = EncodeError::BufferTooSmall { needed: MAX_FRAME, available: buf.len() };
    let writer = FrameWriter::new(buf).ok_or(too_small)?;
    let len = postcard::serialize_with_flavor(msg, writer).map_err(|_| too_small)?;
    Ok(&buf[..len])
}

/// Encodes `msg` as one frame into a new vector (host convenience).
#[cfg(feature = "std")]
pub fn encode_to_vec<M: Message>(msg: &M) -> std::vec::Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    match encode(msg, &mut buf) {
        Ok(frame) => frame.to_vec(),
        // Every message of both directions fits MAX_FRAME (the test `largest_frames_fit`).
        Err(e) => unreachable!("{e}"),
    }
}

/// Writes `msg` as one frame to `w` with one `write_all` (host convenience).
#[cfg(feature = "std")]
pub fn write_message<M: Message, W: std::io::Write>(w: &mut W, msg: &M) -> std::io::Result<()> {
    w.write_all(&encode_to_vec(msg))
}

/// The postcard flavor: CRC over the message bytes, COBS into the buffer; `finalize` appends the CRC
/// (little-endian) through COBS and the delimiter, and returns the frame's length.
struct FrameWriter<'b> {
    buf: &'b mut [u8],
    /// Next free byte of `buf`.
    at: usize,
    cobs: EncoderState,
    crc: Crc16,
}

impl<'b> FrameWriter<'b> {
    fn new(buf: &'b mut [u8]) -> Option<Self> {
        // The COBS state machine expects one placeholder byte for the first code, already written.
        *buf.first_mut()? = 0;
        Some(FrameWriter { buf, at: 1, cobs: EncoderState::default(), crc: Crc16::new() })
    }

    fn put(&mut self, byte: u8) -> postcard::Result<()> {
        let slot = self.buf.get_mut(self.at).ok_or(postcard::Error::SerializeBufferFull)?;
        *slot = byte;
        self.at += 1;
        Ok(())
    }

    fn set(&mut self, index: usize, byte: u8) -> postcard::Result<()> {
        *self.buf.get_mut(index).ok_or(postcard::Error::SerializeBufferFull)? = byte;
        Ok(())
    }

    /// One byte through COBS (not the CRC).
    fn stuff(&mut self, byte: u8) -> postcard::Result<()> {
        match self.cobs.push(byte) {
            PushResult::AddSingle(b) => self.put(b),
            PushResult::ModifyFromStartAndSkip((index, code)) => {
                self.set(index, code)?;
                self.put(0)
            }
            PushResult::ModifyFromStartAndPushAndSkip((index, code, b)) => {
                self.set(index, code)?;
                self.put(b)?;
                self.put(0)
            }
        }
    }
}

impl Flavor for FrameWriter<'_> {
    type Output = usize;

    fn try_push(&mut self, byte: u8) -> postcard::Result<()> {
        self.crc.update(&[byte]);
        self.stuff(byte)
    }

    fn try_extend(&mut self, bytes: &[u8]) -> postcard::Result<()> {
        self.crc.update(bytes);
        bytes.iter().try_for_each(|&b| self.stuff(b))
    }

    fn finalize(self) -> postcard::Result<usize> {
        let mut this = self;
        let crc = core::mem::replace(&mut this.crc, Crc16::new()).finish();
        for b in crc.to_le_bytes() {
            this.stuff(b)?;
        }
        let (index, code) = this.cobs.clone().finalize();
        this.set(index, code)?;
        this.put(0)?;
        Ok(this.at)
    }
}
