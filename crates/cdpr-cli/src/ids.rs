//! The servo IDs of the four cables: servo ID i drives cable i.

use cdpr_servo::ServoId;

/// Servo IDs 1..=4 drive cables 1..=4.
pub fn servo_ids() -> [ServoId; 4] {
    [1u8, 2, 3, 4].map(|i| ServoId::new(i).expect("1-4 are valid servo IDs"))
}
