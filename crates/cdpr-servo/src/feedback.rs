//! The 15-byte feedback block at address 56 (position … current), read once per control cycle (ref §3).

use crate::encoding::{sm_decode, sm_encode_saturating};
use crate::register::FEEDBACK_LEN;
use crate::status::StatusFlags;

/// Decoded registers 56–70.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Feedback {
    /// Present position, steps (56, SM bit 15; negative in multi-turn).
    pub position: i32,
    /// Present speed (58, SM bit 15), steps/s by the SDK convention.
    pub speed: i32,
    /// Present load, 0.1 % of PWM duty (60, SM bit 10).
    pub load: i32,
    /// Present voltage, 0.1 V (62).
    pub voltage: u8,
    /// Present temperature, °C (63).
    pub temperature: u8,
    /// REG_WRITE pending (64).
    pub async_write_pending: bool,
    /// Servo status register (65), the same bits as a reply's ERROR byte.
    pub status: StatusFlags,
    /// Moving flag (66).
    pub moving: bool,
    /// Current goal position, steps (67).
    pub goal_position: i32,
    /// Present current, 6.5 mA (69, SM bit 15 per CPP/RS-FT).
    pub current: i32,
}

impl Feedback {
    /// Size of the block in bytes.
    pub const LEN: usize = FEEDBACK_LEN as usize;

    /// Decodes the block; `None` unless `bytes` is exactly 15 bytes.
    pub fn decode(bytes: &[u8]) -> Option<Feedback> {
        let b: &[u8; 15] = bytes.try_into().ok()?;
        let w = |i: usize| u16::from_le_bytes([b[i], b[i + 1]]);
        Some(Feedback {
            position: sm_decode(w(0), 15),
            speed: sm_decode(w(2), 15),
            load: sm_decode(w(4), 10),
            voltage: b[6],
            temperature: b[7],
            async_write_pending: b[8] != 0,
            status: StatusFlags::from_bits(b[9]),
            moving: b[10] != 0,
            goal_position: sm_decode(w(11), 15),
            current: sm_decode(w(13), 15),
        })
    }

    /// Encodes the block (device side); out-of-range values saturate like a register would clip them.
    pub fn encode(&self) -> [u8; 15] {
        let mut b = [0u8; 15];
        let mut put = |i: usize, v: u16| b[i..i + 2].copy_from_slice(&v.to_le_bytes());
        put(0, sm_encode_saturating(self.position, 15));
        put(2, sm_encode_saturating(self.speed, 15));
        put(4, sm_encode_saturating(self.load, 10));
        put(11, sm_encode_saturating(self.goal_position, 15));
        put(13, sm_encode_saturating(self.current, 15));
        b[6] = self.voltage;
        b[7] = self.temperature;
        b[8] = u8::from(self.async_write_pending);
        b[9] = self.status.bits();
        b[10] = u8::from(self.moving);
        b
    }
}
