//! Instructions (PING, READ, WRITE, REG_WRITE, ACTION, SYNC_READ, SYNC_WRITE, RESET, ...): codes, typed
//! views and their encoders (ref §2).

use core::fmt;

use crate::error::{DecodeError, EncodeError};
use crate::id::ServoId;
use crate::packet::{InstructionPacket, encode_frame};

/// Instruction byte values (ref §2 table; CPP `INST.h`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum InstructionCode {
    /// 0x01: answered with an empty status, also when broadcast.
    Ping = 0x01,
    /// 0x02: read `len` bytes from `addr`.
    Read = 0x02,
    /// 0x03: write bytes at `addr`.
    Write = 0x03,
    /// 0x04: buffer a write until ACTION.
    RegWrite = 0x04,
    /// 0x05: run buffered writes.
    Action = 0x05,
    /// 0x06: parameter recovery (factory reset except ID). Not the turn-count reset.
    FactoryReset = 0x06,
    /// 0x08: restart (no reply).
    Restart = 0x08,
    /// 0x0A: status reset, clears the multi-turn count.
    Reset = 0x0A,
    /// 0x0B: position calibration (to the middle, or to a given position).
    Calibrate = 0x0B,
    /// 0x82: one status per listed ID, in list order.
    SyncRead = 0x82,
    /// 0x83: the same registers of several servos, no reply.
    SyncWrite = 0x83,
}

impl InstructionCode {
    /// Parses the raw byte.
    pub const fn from_u8(b: u8) -> Option<InstructionCode> {
        Some(match b {
            0x01 => Self::Ping,
            0x02 => Self::Read,
            0x03 => Self::Write,
            0x04 => Self::RegWrite,
            0x05 => Self::Action,
            0x06 => Self::FactoryReset,
            0x08 => Self::Restart,
            0x0A => Self::Reset,
            0x0B => Self::Calibrate,
            0x82 => Self::SyncRead,
            0x83 => Self::SyncWrite,
            _ => return None,
        })
    }

    /// Name as used in error messages and the SDKs.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Ping => "PING",
            Self::Read => "READ",
            Self::Write => "WRITE",
            Self::RegWrite => "REG_WRITE",
            Self::Action => "ACTION",
            Self::FactoryReset => "FACTORY_RESET",
            Self::Restart => "RESTART",
            Self::Reset => "RESET",
            Self::Calibrate => "CALIBRATE",
            Self::SyncRead => "SYNC_READ",
            Self::SyncWrite => "SYNC_WRITE",
        }
    }
}

impl fmt::Display for InstructionCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A typed instruction. Borrowed slices keep it allocation-free; it is both what the client encodes and
/// what the device side parses out of an [`InstructionPacket`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Instruction<'a> {
    /// PING.
    Ping,
    /// READ `length` bytes starting at `address`.
    Read {
        /// First register address.
        address: u8,
        /// Number of bytes.
        length: u8,
    },
    /// WRITE `data` starting at `address`.
    Write {
        /// First register address.
        address: u8,
        /// Bytes to write (little-endian words for 2-byte registers).
        data: &'a [u8],
    },
    /// REG_WRITE: like WRITE, but held until ACTION.
    RegWrite {
        /// First register address.
        address: u8,
        /// Bytes to buffer.
        data: &'a [u8],
    },
    /// ACTION.
    Action,
    /// 0x06 parameter recovery (factory reset except ID).
    FactoryReset,
    /// 0x08 restart.
    Restart,
    /// 0x0A RESET: clears the multi-turn count.
    Reset,
    /// 0x0B calibration: to the middle (`None`) or to a position.
    Calibrate(Option<u16>),
    /// SYNC_READ of `length` bytes at `address` from each ID in `ids` (raw ID bytes, in reply order).
    SyncRead {
        /// First register address.
        address: u8,
        /// Bytes per servo.
        length: u8,
        /// Raw ID bytes.
        ids: &'a [u8],
    },
    /// SYNC_WRITE of `length` bytes at `address`; `blocks` is `(id, d1…d_length)` repeated.
    SyncWrite {
        /// First register address.
        address: u8,
        /// Bytes per servo.
        length: u8,
        /// Interleaved ID + data blocks.
        blocks: &'a [u8],
    },
}

impl<'a> Instruction<'a> {
    /// The instruction byte.
    pub const fn code(&self) -> InstructionCode {
        match self {
            Self::Ping => InstructionCode::Ping,
            Self::Read { .. } => InstructionCode::Read,
            Self::Write { .. } => InstructionCode::Write,
            Self::RegWrite { .. } => InstructionCode::RegWrite,
            Self::Action => InstructionCode::Action,
            Self::FactoryReset => InstructionCode::FactoryReset,
            Self::Restart => InstructionCode::Restart,
            Self::Reset => InstructionCode::Reset,
            Self::Calibrate(_) => InstructionCode::Calibrate,
            Self::SyncRead { .. } => InstructionCode::SyncRead,
            Self::SyncWrite { .. } => InstructionCode::SyncWrite,
        }
    }

    /// Encodes the instruction addressed to `id` into `buf`, returning the frame length.
    pub fn encode(&self, id: ServoId, buf: &mut [u8]) -> Result<usize, EncodeError> {
        let code = self.code() as u8;
        let (a, b, rest): (Option<u8>, Option<u8>, &[u8]) = match *self {
            Self::Ping | Self::Action | Self::FactoryReset | Self::Restart | Self::Reset => (None, None, &[]),
            Self::Calibrate(None) => (None, None, &[]),
            Self::Calibrate(Some(p)) => {
                let [lo, hi] = p.to_le_bytes();
                (Some(lo), Some(hi), &[])
            }
            Self::Read { address, length } => (Some(address), Some(length), &[]),
            Self::Write { address, data } | Self::RegWrite { address, data } => (Some(address), None, data),
            Self::SyncRead { address, length, ids } => (Some(address), Some(length), ids),
            Self::SyncWrite { address, length, blocks } => {
                let block = length as usize + 1;
                if blocks.len() % block != 0 {
                    return Err(EncodeError::BadSyncBlocks { length, bytes: blocks.len() });
                }
                (Some(address), Some(length), blocks)
            }
        };
        let params = a.into_iter().chain(b).chain(rest.iter().copied());
        encode_frame(buf, id, code, params)
    }

    /// Parses a decoded instruction frame, checking the parameter count for each instruction (ref §2 table).
    pub fn parse(packet: &InstructionPacket<'a>) -> Result<Instruction<'a>, DecodeError> {
        let p = packet.params;
        let code = InstructionCode::from_u8(packet.instruction)
            .ok_or(DecodeError::UnknownInstruction { code: packet.instruction })?;
        let need = |n: usize| {
            if p.len() == n { Ok(()) } else { Err(DecodeError::BadParams { code: packet.instruction, len: p.len() }) }
        };
        let at_least = |n: usize| {
            if p.len() >= n { Ok(()) } else { Err(DecodeError::BadParams { code: packet.instruction, len: p.len() }) }
        };
        Ok(match code {
            InstructionCode::Ping => Self::Ping,
            InstructionCode::Action => Self::Action,
            InstructionCode::FactoryReset => Self::FactoryReset,
            InstructionCode::Restart => Self::Restart,
            InstructionCode::Reset => Self::Reset,
            InstructionCode::Calibrate => match p.len() {
                0 => Self::Calibrate(None),
                2 => Self::Calibrate(Some(u16::from_le_bytes([p[0], p[1]]))),
                _ => return Err(DecodeError::BadParams { code: packet.instruction, len: p.len() }),
            },
            InstructionCode::Read => {
                need(2)?;
                Self::Read { address: p[0], length: p[1] }
            }
            InstructionCode::Write => {
                at_least(2)?;
                Self::Write { address: p[0], data: &p[1..] }
            }
            InstructionCode::RegWrite => {
                at_least(2)?;
                Self::RegWrite { address: p[0], data: &p[1..] }
            }
            InstructionCode::SyncRead => {
                at_least(3)?;
                Self::SyncRead { address: p[0], length: p[1], ids: &p[2..] }
            }
            InstructionCode::SyncWrite => {
                at_least(2)?;
                let (address, length, blocks) = (p[0], p[1], &p[2..]);
                if blocks.is_empty() || blocks.len() % (length as usize + 1) != 0 {
                    return Err(DecodeError::BadParams { code: packet.instruction, len: p.len() });
                }
                Self::SyncWrite { address, length, blocks }
            }
        })
    }

    /// For SYNC_WRITE: the `(id, data)` blocks. Empty for every other instruction.
    pub fn sync_blocks(&self) -> impl Iterator<Item = (u8, &'a [u8])> + 'a {
        let (length, blocks): (usize, &'a [u8]) = match *self {
            Self::SyncWrite { length, blocks, .. } => (length as usize, blocks),
            _ => (0, &[]),
        };
        blocks.chunks_exact(length + 1).map(|c| (c[0], &c[1..]))
    }
}

/// Encodes a SYNC_WRITE to broadcast from `(id, data)` entries, each exactly `length` bytes (ref §2, §5 vector 17).
pub fn encode_sync_write<'e, I>(buf: &mut [u8], address: u8, length: u8, entries: I) -> Result<usize, EncodeError>
where
    I: IntoIterator<Item = (ServoId, &'e [u8])>,
{
    // Lengths are checked while the params stream out; a mismatch is remembered and reported after.
    let mut bad: Option<usize> = None;
    let body = entries.into_iter().flat_map(|(id, data)| {
        if data.len() != length as usize && bad.is_none() {
            bad = Some(data.len());
        }
        core::iter::once(id.get()).chain(data.iter().copied())
    });
    let params = [address, length].into_iter().chain(body);
    // `bad` is borrowed mutably by the closure; scope the encode so the borrow ends first.
    let result = encode_frame(buf, ServoId::BROADCAST, InstructionCode::SyncWrite as u8, params);
    if let Some(got) = bad {
        return Err(EncodeError::BadSyncBlocks { length, bytes: got });
    }
    result
}

/// Encodes a SYNC_READ to broadcast of `length` bytes at `address` from `ids` (ref §2, §5 vector 20).
pub fn encode_sync_read(buf: &mut [u8], address: u8, length: u8, ids: &[ServoId]) -> Result<usize, EncodeError> {
    let params = [address, length].into_iter().chain(ids.iter().map(|id| id.get()));
    encode_frame(buf, ServoId::BROADCAST, InstructionCode::SyncRead as u8, params)
}
