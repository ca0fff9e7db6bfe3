//! Frames on the wire: `FF FF ID LEN INSTR|ERROR params CHK`, their encoder and the decoded views (ref §1).

use crate::checksum::Checksum;
use crate::error::EncodeError;
use crate::id::ServoId;
use crate::status::StatusFlags;

/// The two header bytes.
pub const HEADER: [u8; 2] = [0xFF, 0xFF];
/// Largest LEN accepted by default: PY2 rejects anything over 250 and the SDK buffers hold 250 bytes (ref §1).
pub const MAX_LEN: u8 = 250;
/// Largest number of parameter bytes in a frame (LEN − 2).
pub const MAX_PARAMS: usize = MAX_LEN as usize - 2;
/// Largest frame on the wire, header to checksum (LEN + 4).
pub const MAX_FRAME: usize = MAX_LEN as usize + 4;
/// Bytes of a frame around its parameters: header (2), ID, LEN, INSTR/ERROR, checksum.
pub const OVERHEAD: usize = 6;

/// An instruction frame as decoded by the device side. `params` borrows from the decoder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InstructionPacket<'a> {
    /// Addressed servo (may be broadcast).
    pub id: ServoId,
    /// Raw instruction byte; see [`crate::InstructionCode`].
    pub instruction: u8,
    /// Parameter bytes.
    pub params: &'a [u8],
}

/// A status (reply) frame as decoded by the client side. `params` borrows from the decoder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StatusPacket<'a> {
    /// Replying servo (never broadcast: the decoder rejects IDs above 0xFD).
    pub id: ServoId,
    /// The servo's alarm bits.
    pub error: StatusFlags,
    /// Data bytes (empty except for READ / SYNC_READ replies).
    pub params: &'a [u8],
}

/// Encodes one frame into `buf` with the given parameter bytes, returning its length.
///
/// `byte4` is the instruction code (instruction frames) or the status byte (status frames).
pub fn encode_frame<I>(buf: &mut [u8], id: ServoId, byte4: u8, params: I) -> Result<usize, EncodeError>
where
    I: IntoIterator<Item = u8>,
{
    if buf.len() < OVERHEAD {
        return Err(EncodeError::BufferTooSmall { needed: OVERHEAD, available: buf.len() });
    }
    let mut n = 0usize;
    for b in params {
        if n >= MAX_PARAMS {
            return Err(EncodeError::TooLong { params: n + 1, max: MAX_PARAMS });
        }
        let at = 5 + n;
        // The checksum slot must still fit after this parameter.
        if at + 1 >= buf.len() {
            return Err(EncodeError::BufferTooSmall { needed: at + 2, available: buf.len() });
        }
        buf[at] = b;
        n += 1;
    }
    let len = (n + 2) as u8; // LEN = params + 2 (ref §1); n ≤ 248 so this fits.
    buf[0] = 0xFF;
    buf[1] = 0xFF;
    buf[2] = id.get();
    buf[3] = len;
    buf[4] = byte4;
    let mut c = Checksum::default();
    buf[2..5 + n].iter().for_each(|&b| c.push(b));
    buf[5 + n] = c.finish();
    Ok(n + OVERHEAD)
}

/// Encodes a status frame (device side): `FF FF ID LEN ERROR data CHK`.
pub fn encode_status(buf: &mut [u8], id: ServoId, error: StatusFlags, data: &[u8]) -> Result<usize, EncodeError> {
    encode_frame(buf, id, error.bits(), data.iter().copied())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_reply_without_data_matches_ft_proto_ex1() {
        let mut buf = [0u8; 8];
        let id = ServoId::new(1).expect("1 is an ID");
        let n = encode_status(&mut buf, id, StatusFlags::NONE, &[]).expect("fits");
        assert_eq!(&buf[..n], &[0xFF, 0xFF, 0x01, 0x02, 0x00, 0xFC]);
    }

    #[test]
    fn small_buffer_is_an_error_not_a_panic() {
        let mut buf = [0u8; 6];
        let id = ServoId::new(1).expect("1 is an ID");
        assert!(matches!(
            encode_status(&mut buf, id, StatusFlags::NONE, &[1, 2]),
            Err(EncodeError::BufferTooSmall { .. })
        ));
        let mut big = [0u8; 400];
        assert!(matches!(
            encode_frame(&mut big, id, 3, core::iter::repeat_n(0u8, 249)),
            Err(EncodeError::TooLong { .. })
        ));
    }
}
