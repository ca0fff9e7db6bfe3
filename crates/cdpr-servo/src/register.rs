//! The SMS_STS control table as typed registers: address, size, access, area and encoding (ref §3).

use crate::encoding::{sm_decode, sm_encode};
use crate::error::EncodeError;

/// Who may write a register.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    /// Read-only (identity, feedback).
    ReadOnly,
    /// Read/write.
    ReadWrite,
}

/// Where a register lives: EEPROM values persist only while Lock (55) = 0 (ref §3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Area {
    /// Factory identity and constants.
    Identity,
    /// EEPROM configuration.
    Eeprom,
    /// SRAM (lost at power-off).
    Sram,
}

/// How the raw bytes map to a value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// Unsigned little-endian.
    Unsigned,
    /// Sign-magnitude with the sign at this bit (15, 10 or 11).
    SignMagnitude(u8),
}

/// One entry of the control table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Register {
    /// Name (SDK style).
    pub name: &'static str,
    /// First address.
    pub address: u8,
    /// Size in bytes (1 or 2).
    pub size: u8,
    /// Access.
    pub access: Access,
    /// Area.
    pub area: Area,
    /// Encoding.
    pub encoding: Encoding,
}

impl Register {
    const fn new(name: &'static str, address: u8, size: u8, access: Access, area: Area, encoding: Encoding) -> Self {
        Register { name, address, size, access, area, encoding }
    }

    /// Decodes the register from its bytes (little-endian); `None` if `bytes` is shorter than the register.
    pub fn decode(&self, bytes: &[u8]) -> Option<i32> {
        let raw = match self.size {
            1 => u16::from(*bytes.first()?),
            _ => u16::from_le_bytes([*bytes.first()?, *bytes.get(1)?]),
        };
        Some(match self.encoding {
            Encoding::Unsigned => i32::from(raw),
            Encoding::SignMagnitude(b) => sm_decode(raw, b),
        })
    }

    /// Encodes `value` into `out[..size]`, returning the bytes used.
    pub fn encode(&self, value: i32, out: &mut [u8]) -> Result<usize, EncodeError> {
        let size = self.size as usize;
        if out.len() < size {
            return Err(EncodeError::BufferTooSmall { needed: size, available: out.len() });
        }
        let max = if size == 1 { 0xFF } else { 0xFFFF };
        let raw = match self.encoding {
            Encoding::Unsigned if (0..=max).contains(&value) => value as u16,
            Encoding::Unsigned => return Err(EncodeError::OutOfRange { value, min: 0, max }),
            Encoding::SignMagnitude(b) => sm_encode(value, b)?,
        };
        let [lo, hi] = raw.to_le_bytes();
        out[0] = lo;
        if size == 2 {
            out[1] = hi;
        }
        Ok(size)
    }
}

use Access::{ReadOnly as RO, ReadWrite as RW};
use Area::{Eeprom as E, Identity as I, Sram as S};
use Encoding::{SignMagnitude as Sm, Unsigned as U};

/// Firmware major version (0).
pub const FIRMWARE_MAJOR: Register = Register::new("Firmware_Major", 0, 1, RO, I, U);
/// Firmware minor version (1).
pub const FIRMWARE_MINOR: Register = Register::new("Firmware_Minor", 1, 1, RO, I, U);
/// Byte order: 0 = little-endian (2).
pub const END: Register = Register::new("End", 2, 1, RO, I, U);
/// Model number, LE word (3).
pub const MODEL: Register = Register::new("Model", 3, 2, RO, I, U);
/// ID (5).
pub const ID: Register = Register::new("ID", 5, 1, RW, E, U);
/// Baud code 0–7 (6), see [`baud_from_code`].
pub const BAUD: Register = Register::new("Baud_Rate", 6, 1, RW, E, U);
/// Return delay in 2 µs units (7, SMS; 1–49 act as 50).
pub const RETURN_DELAY: Register = Register::new("Return_Delay", 7, 1, RW, E, U);
/// Status return level 0/1 (8).
pub const STATUS_RETURN_LEVEL: Register = Register::new("Status_Return_Level", 8, 1, RW, E, U);
/// Minimum angle limit, steps (9); 0 with max 0 for multi-turn.
pub const MIN_ANGLE_LIMIT: Register = Register::new("Min_Angle_Limit", 9, 2, RW, E, U);
/// Maximum angle limit, steps (11).
pub const MAX_ANGLE_LIMIT: Register = Register::new("Max_Angle_Limit", 11, 2, RW, E, U);
/// Maximum temperature, °C (13).
pub const MAX_TEMPERATURE: Register = Register::new("Max_Temperature", 13, 1, RW, E, U);
/// Maximum input voltage, 0.1 V (14).
pub const MAX_VOLTAGE: Register = Register::new("Max_Voltage", 14, 1, RW, E, U);
/// Minimum input voltage, 0.1 V (15).
pub const MIN_VOLTAGE: Register = Register::new("Min_Voltage", 15, 1, RW, E, U);
/// Maximum torque, 0.1 % duty (16), copied to 48 at power-on.
pub const MAX_TORQUE: Register = Register::new("Max_Torque", 16, 2, RW, E, U);
/// Phase bit field (18); bit 4 = multi-turn feedback.
pub const PHASE: Register = Register::new("Phase", 18, 1, RW, E, U);
/// Unloading condition mask (19).
pub const UNLOADING_CONDITION: Register = Register::new("Unloading_Condition", 19, 1, RW, E, U);
/// LED alarm mask (20).
pub const LED_ALARM_CONDITION: Register = Register::new("LED_Alarm_Condition", 20, 1, RW, E, U);
/// Position P gain (21).
pub const P_COEFFICIENT: Register = Register::new("P_Coefficient", 21, 1, RW, E, U);
/// Position D gain (22).
pub const D_COEFFICIENT: Register = Register::new("D_Coefficient", 22, 1, RW, E, U);
/// Position I gain (23).
pub const I_COEFFICIENT: Register = Register::new("I_Coefficient", 23, 1, RW, E, U);
/// Minimum start-up torque, 0.1 % (24; the SDKs treat 24–25 as one word, ref §3).
pub const MINIMUM_STARTUP_FORCE: Register = Register::new("Minimum_Startup_Force", 24, 2, RW, E, U);
/// CW dead band, steps (26).
pub const CW_DEAD_ZONE: Register = Register::new("CW_Dead_Zone", 26, 1, RW, E, U);
/// CCW dead band, steps (27).
pub const CCW_DEAD_ZONE: Register = Register::new("CCW_Dead_Zone", 27, 1, RW, E, U);
/// Protection current, 6.5 mA (28).
pub const PROTECTION_CURRENT: Register = Register::new("Protection_Current", 28, 2, RW, E, U);
/// Angular resolution factor (30).
pub const ANGULAR_RESOLUTION: Register = Register::new("Angular_Resolution", 30, 1, RW, E, U);
/// Position offset, steps, sign at bit 11 (31).
pub const HOMING_OFFSET: Register = Register::new("Homing_Offset", 31, 2, RW, E, Sm(11));
/// Operating mode 0–3 (33).
pub const OPERATING_MODE: Register = Register::new("Operating_Mode", 33, 1, RW, E, U);
/// Holding torque after overload, % (34).
pub const PROTECTIVE_TORQUE: Register = Register::new("Protective_Torque", 34, 1, RW, E, U);
/// Overload protection time, 10 ms (35).
pub const PROTECTION_TIME: Register = Register::new("Protection_Time", 35, 1, RW, E, U);
/// Overload threshold, % (36).
pub const OVERLOAD_TORQUE: Register = Register::new("Overload_Torque", 36, 1, RW, E, U);
/// Speed-loop P gain (37).
pub const SPEED_P: Register = Register::new("Velocity_P", 37, 1, RW, E, U);
/// Over-current protection time, 10 ms (38).
pub const OVER_CURRENT_TIME: Register = Register::new("Over_Current_Protection_Time", 38, 1, RW, E, U);
/// Speed-loop I gain (39).
pub const SPEED_I: Register = Register::new("Velocity_I", 39, 1, RW, E, U);
/// Torque enable: 0 off, 1 on, 128 = current position becomes 2048 (40).
pub const TORQUE_ENABLE: Register = Register::new("Torque_Enable", 40, 1, RW, S, U);
/// Acceleration, 100 steps/s², 0 = maximum (41).
pub const ACCELERATION: Register = Register::new("Acceleration", 41, 1, RW, S, U);
/// Goal position, steps, sign at bit 15 (42).
pub const GOAL_POSITION: Register = Register::new("Goal_Position", 42, 2, RW, S, Sm(15));
/// Goal time / PWM output, 0.1 %, sign at bit 10 (44).
pub const GOAL_TIME: Register = Register::new("Goal_Time", 44, 2, RW, S, Sm(10));
/// Goal speed, sign at bit 15 (46); 0 = maximum.
pub const GOAL_SPEED: Register = Register::new("Goal_Speed", 46, 2, RW, S, Sm(15));
/// Torque limit, 0.1 % duty (48).
pub const TORQUE_LIMIT: Register = Register::new("Torque_Limit", 48, 2, RW, S, U);
/// EEPROM lock: 0 = EEPROM writes persist (55).
pub const LOCK: Register = Register::new("Lock", 55, 1, RW, S, U);
/// Present position, steps, sign at bit 15 (56).
pub const PRESENT_POSITION: Register = Register::new("Present_Position", 56, 2, RO, S, Sm(15));
/// Present speed, sign at bit 15 (58).
pub const PRESENT_SPEED: Register = Register::new("Present_Speed", 58, 2, RO, S, Sm(15));
/// Present load, 0.1 % PWM duty, sign at bit 10 (60).
pub const PRESENT_LOAD: Register = Register::new("Present_Load", 60, 2, RO, S, Sm(10));
/// Present voltage, 0.1 V (62).
pub const PRESENT_VOLTAGE: Register = Register::new("Present_Voltage", 62, 1, RO, S, U);
/// Present temperature, °C (63).
pub const PRESENT_TEMPERATURE: Register = Register::new("Present_Temperature", 63, 1, RO, S, U);
/// REG_WRITE pending flag (64).
pub const ASYNC_WRITE_FLAG: Register = Register::new("Async_Write_Flag", 64, 1, RO, S, U);
/// Servo status, the ERROR bits (65).
pub const STATUS: Register = Register::new("Status", 65, 1, RO, S, U);
/// Moving flag (66).
pub const MOVING: Register = Register::new("Moving", 66, 1, RO, S, U);
/// Current goal position, steps (67).
pub const PRESENT_GOAL: Register = Register::new("Present_Goal_Position", 67, 2, RO, S, Sm(15));
/// Present current, 6.5 mA, sign at bit 15 per CPP/RS-FT (69; unsigned in LR/RP, ref §3 uncertain).
pub const PRESENT_CURRENT: Register = Register::new("Present_Current", 69, 2, RO, S, Sm(15));

/// The whole table, in address order.
pub const TABLE: &[Register] = &[
    FIRMWARE_MAJOR,
    FIRMWARE_MINOR,
    END,
    MODEL,
    ID,
    BAUD,
    RETURN_DELAY,
    STATUS_RETURN_LEVEL,
    MIN_ANGLE_LIMIT,
    MAX_ANGLE_LIMIT,
    MAX_TEMPERATURE,
    MAX_VOLTAGE,
    MIN_VOLTAGE,
    MAX_TORQUE,
    PHASE,
    UNLOADING_CONDITION,
    LED_ALARM_CONDITION,
    P_COEFFICIENT,
    D_COEFFICIENT,
    I_COEFFICIENT,
    MINIMUM_STARTUP_FORCE,
    CW_DEAD_ZONE,
    CCW_DEAD_ZONE,
    PROTECTION_CURRENT,
    ANGULAR_RESOLUTION,
    HOMING_OFFSET,
    OPERATING_MODE,
    PROTECTIVE_TORQUE,
    PROTECTION_TIME,
    OVERLOAD_TORQUE,
    SPEED_P,
    OVER_CURRENT_TIME,
    SPEED_I,
    TORQUE_ENABLE,
    ACCELERATION,
    GOAL_POSITION,
    GOAL_TIME,
    GOAL_SPEED,
    TORQUE_LIMIT,
    LOCK,
    PRESENT_POSITION,
    PRESENT_SPEED,
    PRESENT_LOAD,
    PRESENT_VOLTAGE,
    PRESENT_TEMPERATURE,
    ASYNC_WRITE_FLAG,
    STATUS,
    MOVING,
    PRESENT_GOAL,
    PRESENT_CURRENT,
];

/// The register starting at `address`, if any.
pub fn by_address(address: u8) -> Option<&'static Register> {
    TABLE.iter().find(|r| r.address == address)
}

/// First EEPROM address (5) and one past the last (40): writes here need the lock handling (ref §3).
pub const EEPROM_RANGE: core::ops::Range<u8> = 5..40;
/// Start of the 15-byte feedback block (56..71, ref §3 "SRAM feedback").
pub const FEEDBACK_ADDRESS: u8 = 56;
/// Length of the feedback block.
pub const FEEDBACK_LEN: u8 = 15;
/// Phase bit 4: report the full multi-turn angle (ref §3 phase table, §4).
pub const PHASE_MULTI_TURN: u8 = 1 << 4;

/// Baud rate of a baud code 0–7 (Feetech's table; LeRobot and rustypot get 5–7 wrong, ref §3).
pub const fn baud_from_code(code: u8) -> Option<u32> {
    Some(match code {
        0 => 1_000_000,
        1 => 500_000,
        2 => 250_000,
        3 => 128_000,
        4 => 115_200,
        5 => 76_800,
        6 => 57_600,
        7 => 38_400,
        _ => return None,
    })
}

/// Baud code of a baud rate.
pub fn code_from_baud(baud: u32) -> Option<u8> {
    (0..8).find(|&c| baud_from_code(c) == Some(baud))
}

/// Return delay of register 7 in microseconds: 2 µs units, 0 = minimum, 1–49 act as 50 (ref §2).
pub const fn return_delay_us(raw: u8) -> u32 {
    match raw {
        0 => 0,
        1..=49 => 100,
        n => 2 * n as u32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_sorted_and_does_not_overlap() {
        for w in TABLE.windows(2) {
            assert!(w[0].address + w[0].size <= w[1].address, "{} overlaps {}", w[0].name, w[1].name);
        }
    }

    #[test]
    fn feedback_block_covers_56_to_70() {
        let last = PRESENT_CURRENT.address + PRESENT_CURRENT.size;
        assert_eq!(last - FEEDBACK_ADDRESS, FEEDBACK_LEN);
        assert_eq!(PRESENT_POSITION.address, FEEDBACK_ADDRESS);
    }

    #[test]
    fn baud_codes_5_to_7_follow_feetech() {
        assert_eq!(baud_from_code(5), Some(76_800));
        assert_eq!(baud_from_code(7), Some(38_400));
        assert_eq!(code_from_baud(1_000_000), Some(0));
        assert_eq!(baud_from_code(8), None);
    }

    #[test]
    fn goal_position_encodes_sign_magnitude() {
        let mut out = [0u8; 2];
        assert_eq!(GOAL_POSITION.encode(-1000, &mut out), Ok(2));
        assert_eq!(out, [0xE8, 0x83]); // ref §5 vector 6
        assert_eq!(PRESENT_LOAD.decode(&[0x32, 0x04]), Some(-50));
        assert!(ID.encode(256, &mut out).is_err());
    }

    #[test]
    fn return_delay_1_to_49_means_100_us() {
        assert_eq!(return_delay_us(0), 0);
        assert_eq!(return_delay_us(10), 100);
        assert_eq!(return_delay_us(250), 500);
    }
}
