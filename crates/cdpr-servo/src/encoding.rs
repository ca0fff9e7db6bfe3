//! Sign-magnitude and little-endian word helpers: SMS/STS signed values are never two's complement
//! (ref summary 1, §3 "Encodings and units").

use crate::error::EncodeError;

/// Encodes `value` with its sign at `sign_bit` (15 for position and speed, 10 for load/PWM, 11 for offset).
///
/// Fails if |value| ≥ 2^sign_bit. −1000 at bit 15 is 0x83E8, never 0xFC18 (ref §6 pitfall 1).
pub const fn sm_encode(value: i32, sign_bit: u8) -> Result<u16, EncodeError> {
    let limit = 1i32 << sign_bit;
    if value <= -limit || value >= limit {
        return Err(EncodeError::OutOfRange { value, min: -(limit - 1), max: limit - 1 });
    }
    let mag = value.unsigned_abs() as u16;
    Ok(if value < 0 { mag | (1 << sign_bit) } else { mag })
}

/// Decodes a sign-magnitude word: magnitude = raw AND (2^b − 1), negated if bit b is set. Bits above
/// the sign bit are ignored.
pub const fn sm_decode(raw: u16, sign_bit: u8) -> i32 {
    let mag = (raw & ((1u16 << sign_bit) - 1)) as i32;
    if raw & (1 << sign_bit) != 0 { -mag } else { mag }
}

/// Saturating sign-magnitude encode: clamps into ±(2^b − 1) first (used by the virtual servo, whose
/// multi-turn position can outrun the register).
pub const fn sm_encode_saturating(value: i32, sign_bit: u8) -> u16 {
    let max = (1i32 << sign_bit) - 1;
    let v = if value > max {
        max
    } else if value < -max {
        -max
    } else {
        value
    };
    match sm_encode(v, sign_bit) {
        Ok(w) => w,
        Err(_) => 0, // unreachable: v is clamped into range
    }
}

/// Little-endian word from two bytes (SMS/STS are little-endian, ref §1).
pub const fn le_word(lo: u8, hi: u8) -> u16 {
    u16::from_le_bytes([lo, hi])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minus_1000_at_bit_15_is_0x83e8() {
        assert_eq!(sm_encode(-1000, 15), Ok(0x83E8));
        assert_eq!(sm_decode(0x83E8, 15), -1000);
        // The two's-complement anti-vector 0xFC18 reads as −31768 (ref §5 vector 6x).
        assert_eq!(sm_decode(0xFC18, 15), -31768);
    }

    #[test]
    fn load_sign_is_bit_10_and_offset_bit_11() {
        assert_eq!(sm_encode(-50, 10), Ok(0x0432));
        assert_eq!(sm_decode(0x0432, 10), -50);
        assert_eq!(sm_encode(-2047, 11), Ok(0x0FFF));
        assert!(sm_encode(2048, 11).is_err());
        assert_eq!(sm_encode_saturating(40_000, 15), 0x7FFF);
        assert_eq!(sm_encode_saturating(-40_000, 15), 0xFFFF);
    }
}
